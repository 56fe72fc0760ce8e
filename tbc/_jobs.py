"""Jobs in spawned worker processes that are terminated, not waited for, when the caller stops early."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["run_jobs"]


def run_jobs(fn: Callable[[Any], Any], jobs: list, processes: int, *,
             one_job_per_process: bool = False) -> Iterator[Any]:
    """Yield ``fn(job)`` for every job as it finishes, ``processes`` at a time, in spawned processes.

    The workers are not daemonic (unlike ``multiprocessing.Pool``'s), so a job may start processes of its own
    (a ``collector="multiasync"`` training). When this generator is left early (an error, ``SystemExit`` from
    SIGTERM, Ctrl-C) the workers are terminated rather than waited for. ``fn`` must be importable by name
    (a module-level function).

    Example:
        >>> import math
        >>> from tbc._jobs import run_jobs
        >>> sorted(run_jobs(math.sqrt, [4.0, 9.0], 2))
        [2.0, 3.0]
    """
    import concurrent.futures as cf
    import multiprocessing as mp

    ex = cf.ProcessPoolExecutor(max(1, min(processes, len(jobs))), mp_context=mp.get_context("spawn"),
                                max_tasks_per_child=1 if one_job_per_process else None)
    try:
        futures = [ex.submit(fn, job) for job in jobs]
        for fut in cf.as_completed(futures):
            yield fut.result()
    except BaseException:
        workers = list(getattr(ex, "_processes", {}).values())  # the executor has no public way to kill them
        ex.shutdown(wait=False, cancel_futures=True)
        for proc in workers:
            proc.terminate()
        raise
    ex.shutdown(wait=True)
