"""``python -m hotcold``: the command line."""

from hotcold.cli import main

main()
