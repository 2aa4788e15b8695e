"""``python -m amgcs.cli``."""

from amgcs.cli import main

main()
