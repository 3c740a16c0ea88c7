"""``python -m seawatch.cli``: the same as the ``seawatch`` command."""

from seawatch.cli import main

main()
