"""Batch planning: a dataset x robots x scenes x modes x seeds, resumable, with a report.

``tasks`` (the task list, one task's row and plan), ``executors`` (where tasks run: this process,
the local worker pool, Ray), ``report`` (the self-contained HTML page). The CLI is ``cli.batch``."""
