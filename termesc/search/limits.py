"""The limits a compilation keeps: its time limit, whatever an engine does, and the memory at hand.

:func:`hard_time_limit` stops the work of the calling thread once the time is up, even inside an
engine that does not look at the clock (it raises :class:`TimeLimitReached` from a SIGALRM
timer, so only in the main thread and only while nothing else uses that timer; elsewhere the
engines' own deadlines are all there is). :func:`check_memory` refuses a structure whose
compilation would need more memory than the machine has free, before any work starts.

>>> import time
>>> with hard_time_limit(0.05) as armed:
...     try:
...         time.sleep(1)
...     except TimeLimitReached:
...         print("stopped", armed)
stopped True
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

from termesc.errors import SearchGaveUp

#: Peak memory of a compilation per site (search, verification of the result, its JSON text),
#: measured on 1000 x 1000 structures with some margin: 1.75 GB for a million flat sites
#: (docs/performance.md).
BYTES_PER_SITE = 2_000
#: Memory of the interpreter, numpy, ortools and the loaded structure before any search.
BASE_BYTES = 200_000_000


class TimeLimitReached(BaseException):
    """The time limit ran out. A BaseException, so that no engine's ``except Exception`` can
    swallow it on its way to :func:`~termesc.search.compile_structure`."""


def _raise_time_limit(signum: int, frame: FrameType | None) -> None:
    raise TimeLimitReached


@contextlib.contextmanager
def hard_time_limit(seconds: float) -> Iterator[bool]:
    """Raise :class:`TimeLimitReached` in this thread after ``seconds``; yields whether the
    timer could be set (the main thread, on a system with ``setitimer``, with SIGALRM free)."""
    usable = (hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
              and signal.getsignal(signal.SIGALRM) in (signal.SIG_DFL, None)
              and signal.getitimer(signal.ITIMER_REAL)[0] == 0)
    if not usable:
        yield False
        return
    previous = signal.signal(signal.SIGALRM, _raise_time_limit)
    signal.setitimer(signal.ITIMER_REAL, max(seconds, 0.001))
    try:
        yield True
    finally:
        # the timer may fire while it is being stopped: stop it again until it stays stopped
        _stop_timer()
        signal.signal(signal.SIGALRM, previous)


def _stop_timer() -> None:
    """Stop the SIGALRM timer, again where it fires while being stopped."""
    while True:
        try:
            signal.setitimer(signal.ITIMER_REAL, 0)
            return
        except TimeLimitReached:
            continue


@contextlib.contextmanager
def time_cut(seconds: float) -> Iterator[list[bool]]:
    """Inside :func:`hard_time_limit`, stop the work of the block after ``seconds`` (sooner
    than the whole limit), and on leaving it set the whole limit's timer again for the time
    it has left. Yields a list whose one item says, after the block, whether the cut stopped
    it. Outside an armed hard limit (or where the whole limit comes first) it does nothing.

    >>> import time
    >>> with hard_time_limit(5.0):
    ...     with time_cut(0.05) as cut:
    ...         time.sleep(1)
    ...     print("cut", cut[0], signal.getitimer(signal.ITIMER_REAL)[0] > 3)
    cut True True
    """
    cut = [False]
    armed = (hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
             and signal.getsignal(signal.SIGALRM) is _raise_time_limit)
    remaining = signal.getitimer(signal.ITIMER_REAL)[0] if armed else 0.0
    if remaining <= max(seconds, 0.0):
        yield cut
        return
    started = time.monotonic()
    signal.setitimer(signal.ITIMER_REAL, max(seconds, 0.001))
    try:
        yield cut
    except TimeLimitReached:
        cut[0] = True
    finally:
        _stop_timer()
        signal.setitimer(signal.ITIMER_REAL,
                         max(remaining - (time.monotonic() - started), 0.001))


def needed_bytes(sites: int) -> int:
    """The memory a compilation of ``sites`` sites is expected to need at its peak.

    >>> needed_bytes(1_000_000) // 10**9
    2
    """
    return BASE_BYTES + BYTES_PER_SITE * sites


def _meminfo_available() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _cgroup_available() -> int | None:
    """What the control group this process runs in still allows (cgroup v2), if limited."""
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit == "max":
            return None
        used = int(Path("/sys/fs/cgroup/memory.current").read_text().strip())
        return max(0, int(limit) - used)
    except (OSError, ValueError):
        return None


def _address_space_available() -> int | None:
    try:
        import resource
    except ImportError:
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    return None if soft == resource.RLIM_INFINITY else int(soft)


def available_bytes() -> int | None:
    """Memory this process can still use: the least of the free memory, the control group's
    limit and the address-space limit; None when none of them can be read."""
    found = [v for v in (_meminfo_available(), _cgroup_available(), _address_space_available())
             if v is not None]
    if not found and hasattr(os, "sysconf"):
        with contextlib.suppress(ValueError, OSError):
            found.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    return min(found) if found else None


def check_memory(sites: int, available: int | None = None) -> None:
    """:class:`~termesc.errors.SearchGaveUp` (E530) when compiling ``sites`` sites would need
    more memory than is available (``available`` defaults to :func:`available_bytes`)."""
    free = available_bytes() if available is None else available
    need = needed_bytes(sites)
    if free is not None and need > free:
        raise SearchGaveUp(
            "E530", f"the structure has {sites:,} sites: compiling it needs about "
            f"{need / 1e9:.1f} GB of memory, and {free / 1e9:.1f} GB is free; refused before "
            "any work (split the design, or run it on a machine with more memory)",
            details={"needed_bytes": need, "available_bytes": free})
