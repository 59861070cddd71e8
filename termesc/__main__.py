"""``python -m termesc``."""

from termesc.cli import main

main()
