"""The serving side, shared by the REST API and the 3D studio: the data folder (``store``, with
``uploads`` and ``bundles``), the plan job pool (``jobs``) and its worker processes (``workers``),
the stages a running plan announces (``progress``), the services built once per process
(``services``), and the launcher of both servers (``launch``). Nothing here speaks HTTP."""
