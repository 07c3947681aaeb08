"""``python -m swmr`` runs the command line."""

from swmr.cli import main

main()
