"""Where ``termesc batch`` runs its jobs: a local process pool, or a Dask distributed cluster.

Both take the per-design function (:func:`termesc.batch.run_job`) and yield its results as the
jobs finish; neither writes a file. Only :mod:`termesc.batch` uses them.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Callable, Iterator
from typing import Any

from termesc.batch_jobs import Job, JobResult
from termesc.errors import EXIT_INTERNAL, UsageError


def _ignore_sigint() -> None:
    # Ctrl-C reaches the whole process group; the parent alone decides how to stop.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


JobFunction = Callable[[Job], JobResult]


def _lost(job: Job, why: str) -> JobResult:
    return JobResult(job.rel_path, "error", code="E700", exit_code=EXIT_INTERNAL,
                     reason=f"internal error: {why} while compiling this design")


class LocalExecutor:
    """A process pool (forkserver, so no state leaks in from the parent).

    At most ``jobs`` designs are in the pool at once, so that if a worker process dies (killed,
    out of memory, a crash in native code) the designs it may have been running are known: each
    is then run again alone in a fresh pool, the one that kills its worker again is reported as
    an error, and the rest of the batch goes on.
    """

    def __init__(self, jobs: int, job_function: JobFunction) -> None:
        import concurrent.futures
        import multiprocessing

        self._cf = concurrent.futures
        method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() \
            else "spawn"
        self._context = multiprocessing.get_context(method)
        self._jobs = jobs
        self._function = job_function
        self._pool = self._new_pool(jobs)
        self._window: dict[Any, Job] = {}

    def _new_pool(self, workers: int) -> Any:
        return self._cf.ProcessPoolExecutor(max_workers=workers, mp_context=self._context,
                                            initializer=_ignore_sigint)

    def run(self, jobs: list[Job]) -> Iterator[JobResult]:
        broken_pool = self._cf.process.BrokenProcessPool
        queue = list(reversed(jobs))
        while queue or self._window:
            broken = False
            while queue and len(self._window) < self._jobs:
                try:
                    future = self._pool.submit(self._function, queue[-1])
                except broken_pool:  # a worker died since the last wait
                    broken = True
                    break
                self._window[future] = queue.pop()
            if broken:
                done = {f for f in self._window if f.done()}
            else:
                done = self._cf.wait(list(self._window),
                                     return_when=self._cf.FIRST_COMPLETED)[0]
            for future in done:
                job = self._window.pop(future)
                try:
                    result: JobResult = future.result()
                except broken_pool:
                    broken = True
                    self._window[future] = job  # a suspect: see below
                    continue
                except Exception as exc:  # e.g. a result that cannot be sent back
                    result = _lost(job, f"{type(exc).__name__}: {exc}")
                yield result
            if broken:
                suspects = list(self._window.values())
                self._window.clear()
                self._pool.shutdown(wait=True, cancel_futures=True)
                for job in suspects:
                    yield self._alone(job)
                self._pool = self._new_pool(self._jobs)

    def _alone(self, job: Job) -> JobResult:
        # the solo pool is the current pool, so that stop() can end it on Ctrl-C
        self._pool = self._new_pool(1)
        future = self._pool.submit(self._function, job)
        self._window = {future: job}
        try:
            result: JobResult = future.result()
        except self._cf.process.BrokenProcessPool:
            result = _lost(job, "the worker process died (killed, out of memory, or a crash)")
        except Exception as exc:
            result = _lost(job, f"{type(exc).__name__}: {exc}")
        self._window = {}
        self._pool.shutdown(wait=True)
        return result

    def stop(self) -> None:
        for future in self._window:
            future.cancel()
        # Workers write nothing but temp files of their own, so they may simply be stopped.
        # ProcessPoolExecutor has no public way to stop a running job before Python 3.14
        # (terminate_workers); the process table is the documented-in-source fallback.
        terminate = getattr(self._pool, "terminate_workers", None)
        if callable(terminate):
            terminate()
        else:
            for proc in list(getattr(self._pool, "_processes", {}).values()):
                with contextlib.suppress(Exception):
                    proc.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        self._pool.shutdown(wait=True)


#: Seconds to wait for a Dask scheduler before giving up (a refused port fails at once).
CONNECT_TIMEOUT_S = 10.0
#: How often the local cluster reruns a design whose worker died on it before giving it up
#: (Dask's own default): the other designs that were on a dying worker are rerun too, and must
#: not be given up for a neighbour's fault.
ALLOWED_FAILURES = 3


class DaskExecutor:
    """A dask.distributed client: on ``scheduler`` if given, else on a loopback LocalCluster."""

    def __init__(self, jobs: int, scheduler: str | None, job_function: JobFunction,
                 connect_timeout_s: float = CONNECT_TIMEOUT_S,
                 worker_memory: str | None = None) -> None:
        import importlib

        self._function = job_function

        try:
            # typed as Any: distributed's annotations are partial, and this is its one boundary
            distributed: Any = importlib.import_module("distributed")
        except ImportError as exc:
            raise UsageError("E504", "the dask executor needs dask.distributed: install "
                                     "termesc's dask extra (pip install '.[dask]' in a "
                                     "termesc checkout)") from exc
        self._distributed = distributed
        self._cluster: Any = None
        try:
            if scheduler:
                self._client = distributed.Client(scheduler, timeout=connect_timeout_s)
            else:
                import logging

                import dask

                # the nanny ends a worker past its memory limit; the scheduler then gives the
                # design to another worker, and gives it up after ALLOWED_FAILURES retries
                with dask.config.set({"distributed.scheduler.allowed-failures":
                                      ALLOWED_FAILURES}):
                    self._cluster = distributed.LocalCluster(
                        n_workers=jobs, threads_per_worker=1, processes=True,
                        host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR,
                        memory_limit=worker_memory or "auto")
                self._client = distributed.Client(self._cluster)
        except (OSError, TimeoutError) as exc:
            self.close()
            raise UsageError("E505", f"cannot reach the Dask scheduler at "
                                     f"{scheduler or 'a local cluster'} within "
                                     f"{connect_timeout_s:g} s (--connect-timeout): "
                                     f"{exc}") from exc
        self._futures: list[Any] = []

    def run(self, jobs: list[Job]) -> Iterator[JobResult]:
        by_key: dict[str, Job] = {}
        for job in jobs:
            future = self._client.submit(self._function, job, pure=False)
            by_key[future.key] = job
            self._futures.append(future)
        for future in self._distributed.as_completed(self._futures):
            try:
                result: JobResult = future.result()
            except Exception as exc:  # a worker died on it again and again (KilledWorker)
                result = _lost(by_key[future.key], _cluster_failure(exc))
            yield result

    def stop(self) -> None:
        with contextlib.suppress(Exception):
            self._client.cancel(self._futures, force=True)
        self.close()

    def close(self) -> None:
        client = getattr(self, "_client", None)
        if client is not None:
            with contextlib.suppress(Exception):
                client.close()
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()


def _cluster_failure(exc: BaseException) -> str:
    """Why the cluster gave a design up, in words for the manifest."""
    if type(exc).__name__ == "KilledWorker":
        return ("the Dask worker running it died each time it was tried (past its memory "
                "limit, killed, or a crash)")
    return f"{type(exc).__name__} on the cluster"


def make_executor(name: str, jobs: int, scheduler: str | None, job_function: JobFunction,
                  connect_timeout_s: float = CONNECT_TIMEOUT_S,
                  worker_memory: str | None = None) -> LocalExecutor | DaskExecutor:
    """The executor named ``name``; ``job_function`` is the per-design function it runs."""
    if name == "local":
        if scheduler:
            raise UsageError("E503", "--scheduler needs --executor dask")
        if worker_memory:
            raise UsageError("E503", "--worker-memory needs --executor dask")
        return LocalExecutor(jobs, job_function)
    if name == "dask":
        if not connect_timeout_s > 0:
            raise UsageError("E503", "--connect-timeout must be a positive number of seconds")
        return DaskExecutor(jobs, scheduler, job_function, connect_timeout_s, worker_memory)
    raise UsageError("E503", f"unknown executor {name!r}: choose local or dask")
