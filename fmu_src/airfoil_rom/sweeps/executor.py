"""Where the points of a sweep run: this process, a local process pool, or a Dask cluster.

:func:`iter_results` yields ``(index, fn(item))`` as points finish, in any order;
:func:`parallel_map` is ``[fn(item) for item in items]`` in the items' order. Both run on

* this process (``workers <= 1``, no scheduler);
* a :class:`concurrent.futures.ProcessPoolExecutor` of ``workers`` processes;
* a Dask ``LocalCluster`` on loopback (``scheduler="local"``, ``workers`` single-threaded
  worker processes);
* an existing Dask distributed cluster (``scheduler="tcp://host:8786"``): its workers need
  ``airfoil_rom`` installed, as the functions are sent by reference.

A point's result does not depend on where it runs when ``fn`` is deterministic and
single-threaded (the sweep's point functions limit BLAS to one thread, :mod:`airfoil_rom._blas`).

Lost workers: a worker process that dies mid-point (killed, out of memory) breaks a process
pool; the pool is replaced and the points not yet finished are submitted again, up to
:data:`POOL_RESTARTS` times. On Dask the scheduler itself reschedules the points of a lost
worker (``distributed.scheduler.allowed-failures``, 3 by default, after which the point fails
with ``KilledWorker``), and the nanny starts a new worker process.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

__all__ = ["POOL_RESTARTS", "SchedulerError", "check_scheduler", "iter_results", "parallel_map"]

#: times a broken process pool (one of its processes died) is replaced before the sweep stops
POOL_RESTARTS = 3
#: seconds to wait for a Dask scheduler's answer
CONNECT_TIMEOUT = 10


class SchedulerError(ValueError):
    """The Dask scheduler is not an address, or cannot be reached (a bad input: CLI exit code 2)."""


def _serial(fn, pending):
    for i, item in pending:
        yield i, fn(item)


def _pool(fn, pending, workers):
    todo = dict(pending)
    restarts = 0
    while todo:
        ex = ProcessPoolExecutor(max_workers=min(workers, len(todo)))
        clean = False
        try:
            futures = {ex.submit(fn, item): i for i, item in todo.items()}
            running = set(futures)
            while running:
                done, running = wait(running, return_when=FIRST_COMPLETED)
                for f in sorted(done, key=futures.get):
                    i = futures[f]
                    r = f.result()  # BrokenProcessPool if a worker died
                    del todo[i]
                    yield i, r
            clean = True
        except BrokenProcessPool as exc:
            # points that finished before the loss are kept; the rest run on a new pool
            for f, i in sorted(futures.items(), key=lambda x: x[1]):
                if i in todo and f.done() and not f.cancelled() and f.exception() is None:
                    del todo[i]
                    yield i, f.result()
            restarts += 1
            if restarts > POOL_RESTARTS:
                raise RuntimeError(
                    f"worker processes died {restarts} times ({exc}); {len(todo)} point(s) not computed"
                ) from None
            print(
                f"airfoil-rom: a worker process died; {len(todo)} point(s) resubmitted to a new pool",
                file=sys.stderr,
                flush=True,
            )
        finally:
            ex.shutdown(wait=clean, cancel_futures=not clean)


def _client(scheduler: str, workers: int):
    """(client, cluster or None) for ``"local"`` or a scheduler address."""
    from distributed import Client, LocalCluster

    if scheduler == "local":
        cluster = LocalCluster(
            n_workers=max(1, workers),
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=":0",  # a free port: never a clash with a running cluster's 8787
            silence_logs=logging.ERROR,
        )
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT), None
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None


def check_scheduler(scheduler: str | None) -> None:
    """SchedulerError (one line) unless ``scheduler`` is None, ``"local"`` or a reachable address."""
    if scheduler is None or scheduler == "local":
        return
    if "://" not in scheduler:
        raise SchedulerError(
            f"scheduler {scheduler!r}: 'local' or the address of a Dask scheduler, e.g. tcp://host:8786"
        )
    client, _ = _client(scheduler, 0)
    client.close()


def _dask(fn, pending, workers, scheduler):
    from distributed import as_completed

    client, cluster = _client(scheduler, workers)
    try:
        index = [i for i, _ in pending]
        futures = client.map(fn, [item for _, item in pending], pure=False)
        where = {f.key: i for f, i in zip(futures, index, strict=True)}
        for f in as_completed(futures):
            r = f.result()
            yield where[f.key], r
            f.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def iter_results(
    fn: Callable,
    items: Sequence,
    workers: int = 1,
    scheduler: str | None = None,
    indices: Sequence[int] | None = None,
) -> Iterator[tuple[int, object]]:
    """``(i, fn(items[i]))`` for every i of ``indices`` (default: all), as the points finish.

    ``scheduler``: None - this process (``workers <= 1``) or a process pool of ``workers``;
    ``"local"`` - a Dask LocalCluster of ``workers`` processes on loopback; otherwise the
    address of a Dask scheduler. Closing the iterator early (an interrupted sweep) cancels
    the points not started.
    """
    idx = range(len(items)) if indices is None else indices
    pending = [(i, items[i]) for i in idx]
    if not pending:
        return iter(())
    if scheduler is not None:
        return _dask(fn, pending, workers, scheduler)
    if workers <= 1:
        return _serial(fn, pending)
    return _pool(fn, pending, workers)


def parallel_map(
    fn: Callable,
    items: Sequence,
    workers: int = 2,
    scheduler: str | None = None,
    desc: str = "sweep",
    progress: bool = True,
) -> list:
    """``[fn(item) for item in items]`` on :func:`iter_results`, order kept, with a tqdm bar."""
    from tqdm.auto import tqdm

    items = list(items)
    out = [None] * len(items)
    with tqdm(total=len(items), desc=desc, disable=not progress, file=sys.stderr) as bar:
        for i, r in iter_results(fn, items, workers=workers, scheduler=scheduler):
            out[i] = r
            bar.update()
    return out
