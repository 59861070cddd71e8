"""``python -m termesc``, and the ``termesc`` command's entry point (:func:`run`)."""

from __future__ import annotations

import os
import signal


def _stop_while_starting(signum: int, frame: object) -> None:
    # nothing is open yet: one line and the documented exit code, no traceback
    what = "interrupted" if signum == signal.SIGINT else "terminated (SIGTERM)"
    os.write(2, f"termesc: {what}\n".encode())
    os._exit(130)


def run() -> None:
    """Start the command line; Ctrl-C or SIGTERM while its modules load, or after the command
    ended while the interpreter shuts down, ends it quietly (the command itself installs the
    handlers that let outputs be cleaned up)."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _stop_while_starting)
    from termesc.cli import main

    main()


if __name__ == "__main__":
    run()
