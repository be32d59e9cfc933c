"""``python -m studio.cli``: the ``hstudio`` command."""

from . import main

main()
