"""Executors of a sweep: inline, local processes, or a Dask distributed cluster.

Part of :mod:`resilient.sweep`. Every executor takes the same
list of picklable tasks and a module-level function ``fn(task) -> result``
and yields ``(index, result)`` pairs as tasks finish, in completion order.
Results never depend on the executor: each task carries its runs' seeds.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

__all__ = ["default_workers", "execute", "DaskUnavailableError"]

logger = logging.getLogger("resilient.sweep")


class DaskUnavailableError(ImportError):
    """Raised when ``--dask`` is asked for but dask.distributed is not installed."""


def default_workers() -> int:
    """Return the number of CPU cores this process may use (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS/Windows
        return max(1, os.cpu_count() or 1)


def _inline(tasks: Sequence[Any], fn: Callable[[Any], Any]) -> Iterator[tuple[int, Any]]:
    for i, task in enumerate(tasks):
        yield i, fn(task)


def _exit_with_parent(parent: int, period_s: float = 1.0) -> None:
    """Worker initializer: exit when the driver dies (a SIGKILLed sweep must not leave orphans)."""
    import threading

    def watch() -> None:
        while True:
            time.sleep(period_s)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="sweep-parent-watch", daemon=True).start()


#: Environment variables that size the BLAS thread pools of numpy's backends.
_BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _processes(tasks: Sequence[Any], fn: Callable[[Any], Any], workers: int) -> Iterator[tuple[int, Any]]:
    # "spawn" is the safe start method whatever threads the parent runs (tqdm's
    # monitor, BLAS pools) and is what macOS and Windows use anyway.
    ctx = multiprocessing.get_context("spawn")
    # One BLAS thread per worker: K workers on K cores must not each start a
    # BLAS pool (oversubscription). Children read these at spawn, which happens
    # on submit, so they stay set while this generator runs.
    saved = {name: os.environ.get(name) for name in _BLAS_THREAD_VARIABLES}
    for name in _BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_exit_with_parent, initargs=(os.getpid(),)
    )
    try:
        # Keep a bounded window of tasks in flight so an interrupted sweep has
        # little queued work to throw away and memory stays flat.
        window = 2 * workers
        pending: dict[Future, int] = {}
        queue = iter(enumerate(tasks))
        for i, task in queue:
            pending[pool.submit(fn, task)] = i
            if len(pending) >= window:
                break
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                i = pending.pop(fut)
                result = fut.result()
                nxt = next(queue, None)
                if nxt is not None:
                    pending[pool.submit(fn, nxt[1])] = nxt[0]
                yield i, result
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _require_dask() -> None:
    try:
        import dask.distributed  # noqa: F401
    except ImportError as exc:
        raise DaskUnavailableError(
            "dask: --dask needs dask.distributed, which is not installed; "
            "install the optional extra: pip install 'resilient-robotarium[dask]'"
        ) from exc


@contextlib.contextmanager
def _dask_client(address: str, workers: int):
    from dask.distributed import Client, LocalCluster

    if address == "local":
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.WARNING,
        )
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
            cluster.close()
    else:
        client = Client(address)
        try:
            yield client
        finally:
            client.close()


def _dask(tasks: Sequence[Any], fn: Callable[[Any], Any], address: str, workers: int) -> Iterator[tuple[int, Any]]:
    with _dask_client(address, workers) as client:
        from dask.distributed import as_completed

        logger.info("dask: %s", client)
        index: dict[str, int] = {}
        futures = []
        for i, task in enumerate(tasks):
            # pure=False: the function is deterministic, but two equal tasks
            # must still both run if a caller asks for them.
            fut = client.submit(fn, task, pure=False, retries=2)
            index[fut.key] = i
            futures.append(fut)
        try:
            for fut in as_completed(futures):
                result = fut.result()
                i = index[fut.key]
                fut.release()
                yield i, result
        finally:
            client.cancel([f for f in futures if not f.done()])


def execute(
    tasks: Sequence[Any],
    fn: Callable[[Any], Any],
    *,
    workers: int,
    dask: str | None = None,
) -> Iterator[tuple[int, Any]]:
    """Run ``fn`` on every task and yield ``(index, result)`` as tasks finish.

    Parameters
    ----------
    tasks : sequence
        Picklable task descriptions.
    fn : callable
        A module-level (picklable) function of one task.
    workers : int
        Worker processes; 1 runs the tasks in this process (no pool), which is
        also the easiest way to profile. With ``dask="local"`` the number of
        workers of the ``LocalCluster``; ignored for a remote scheduler.
    dask : str, optional
        ``None`` for local processes, ``"local"`` for a Dask ``LocalCluster``,
        or the address of a running Dask scheduler (``tcp://host:8786``).

    Raises
    ------
    DaskUnavailableError
        If ``dask`` is given and dask.distributed cannot be imported.
    """
    if dask is not None:
        _require_dask()  # fail before any work starts, not at the first result
        return _dask(tasks, fn, dask, workers)
    if workers <= 1 or len(tasks) <= 1:
        return _inline(tasks, fn)
    return _processes(tasks, fn, min(workers, len(tasks)))
