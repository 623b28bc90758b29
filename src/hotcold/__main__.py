"""``python -m hotcold`` and the ``hotcold`` console script: the command line."""

import sys


def main() -> None:
    """Load the command line and run it; Ctrl-C while it loads exits 130 in one line (the
    command line's own handlers, :mod:`hotcold.cli.signals`, are not installed yet)."""
    try:
        from hotcold.cli import main as run_command_line
    except KeyboardInterrupt:
        from hotcold._interrupt import forget_unhandled_interrupt

        sys.stderr.write("hotcold: interrupted (while starting: nothing was done)\n")
        forget_unhandled_interrupt()
        raise SystemExit(130) from None
    run_command_line()


if __name__ == "__main__":
    main()
