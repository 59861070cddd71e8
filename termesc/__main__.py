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
    """Start the command line; Ctrl-C or SIGTERM while its modules load ends it quietly."""
    previous = {signum: signal.signal(signum, _stop_while_starting)
                for signum in (signal.SIGINT, signal.SIGTERM)}
    from termesc.cli import main

    for signum, handler in previous.items():
        signal.signal(signum, handler)
    main()


if __name__ == "__main__":
    run()
