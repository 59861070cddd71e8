"""The cyclic garbage collector paused while large documents are built, written or read.

A plan of thousands of stages is millions of small lists and tuples; allocating them with the
collector running makes it walk every live object again and again (writing and reading the
cylinder's box plan, 48 MB of JSON, takes five times as long). Nothing built under the pause
makes reference cycles, so collecting afterwards loses nothing. Shared by the compiler, the
verifier and the simulator, which share no other code.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def gc_paused() -> Iterator[None]:
    """Pause the cyclic collector inside the block (nested pauses keep it paused).

    >>> import gc
    >>> with gc_paused():
    ...     gc.isenabled()
    False
    """
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()
