"""Where a campaign's runs execute: this process, local processes, or dask.distributed.

Every executor maps a picklable function over tasks and yields the results as
they complete (:meth:`Executor.imap_unordered`); the runner does not know which
one it has. :func:`executor_for` turns the command line's ``--workers`` and
``--scheduler`` into one.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol, runtime_checkable

from ..exceptions import ParameterError, UvmsError
from ..interrupts import check as _interrupt_check

__all__ = [
    "DaskExecutor",
    "Executor",
    "LocalExecutor",
    "SerialExecutor",
    "WorkerError",
    "executor_for",
]


class WorkerError(UvmsError, RuntimeError):
    """A worker process died under a run (killed, out of memory): one line, no traceback."""


def _ignore_sigint() -> None:
    """Pool initializer: SIGINT is the parent's to honour (it stops between runs)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _submit_ignoring_sigint(
    pool: ProcessPoolExecutor, fn: Callable[[Any], Any], task: Any
) -> Future[Any]:
    """``pool.submit``, with SIGINT ignored while it may spawn a worker.

    A spawned interpreter inherits an ignored SIGINT and then never installs
    its ``KeyboardInterrupt`` handler, so a Ctrl-C that reaches the process
    group while a worker is still starting cannot kill it (the initializer
    covers the rest of its life). The parent's handler is put back at once:
    the window is the few milliseconds of ``submit``.
    """
    if threading.current_thread() is not threading.main_thread():
        return pool.submit(fn, task)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        return pool.submit(fn, task)
    finally:
        signal.signal(signal.SIGINT, previous)


@runtime_checkable
class Executor(Protocol):
    """Runs ``fn(task)`` for each task; yields the results in completion order."""

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """The results of ``fn`` on ``tasks``, each as soon as it is done."""
        ...

    def close(self) -> None:
        """Release the workers."""
        ...


class SerialExecutor:
    """One task after the other in this process (a debugger sees the runs)."""

    workers = 1

    def imap_unordered(  # noqa: D102
        self, fn: Callable[[Any], Any], tasks: Iterable[Any]
    ) -> Iterator[Any]:
        for task in tasks:
            yield fn(task)

    def warm_up(self, fn: Callable[[Any], Any], task: Any) -> list[Any]:
        """``fn(task)`` once in this process: its result in a list."""
        return [fn(task)]

    def close(self) -> None:  # noqa: D102
        return None


class LocalExecutor:
    """``workers`` local processes (:class:`concurrent.futures.ProcessPoolExecutor`, spawned).

    At most ``2 × workers`` tasks are in flight, so that a campaign of many
    runs does not queue them all at once.
    """

    def __init__(self, workers: int | None = None) -> None:
        n = (os.cpu_count() or 1) if workers is None else workers
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ParameterError("workers", f"expected an integer >= 1, got {workers!r}")
        self.workers = n
        self._pool: ProcessPoolExecutor | None = None

    def _get(self) -> ProcessPoolExecutor:
        if self._pool is None:
            ctx = multiprocessing.get_context("spawn")  # no fork of a threaded parent
            self._pool = ProcessPoolExecutor(
                self.workers, mp_context=ctx, initializer=_ignore_sigint
            )
        return self._pool

    def imap_unordered(  # noqa: D102
        self, fn: Callable[[Any], Any], tasks: Iterable[Any]
    ) -> Iterator[Any]:
        pool = self._get()
        pending: set[Future[Any]] = set()
        it = iter(tasks)
        limit = 2 * self.workers
        exhausted = False
        while True:
            while not exhausted and len(pending) < limit:
                try:
                    task = next(it)
                except StopIteration:
                    exhausted = True
                else:
                    pending.add(_submit_ignoring_sigint(pool, fn, task))
            if not pending:
                return
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                try:
                    result = f.result()
                except BrokenProcessPool:
                    pool.shutdown(wait=False, cancel_futures=True)  # unusable now
                    self._pool = None
                    _interrupt_check()  # the cause was a Ctrl-C: exit 130, not an error
                    raise WorkerError(
                        "workers: a worker process ended abruptly under a run (killed or "
                        "out of memory?); the finished runs are kept"
                    ) from None
                yield result

    def warm_up(self, fn: Callable[[Any], Any], task: Any) -> list[Any]:
        """``fn(task)`` once per worker slot: starts every process (imports, kernels).

        ``workers`` copies are in flight at once, so each spawned process takes
        one (a process is spawned whenever no idle one is free); the results in
        completion order.
        """
        return list(self.imap_unordered(fn, [task] * self.workers))

    def close(self) -> None:  # noqa: D102
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """A dask.distributed scheduler: an address (``tcp://host:8786``) or ``local:W``.

    ``local:W`` starts a :class:`distributed.LocalCluster` of W single-threaded
    worker processes, closed with the executor.
    """

    def __init__(self, address: str) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - a dependency
            raise ParameterError("scheduler", f"dask.distributed is not installed: {exc}") from None
        self.address = address
        self._cluster = None
        if address.startswith("local:"):
            n = address.partition(":")[2]
            if not n.isdigit() or int(n) < 1:
                raise ParameterError(
                    "scheduler", f"local:W needs W an integer >= 1, got {address!r}"
                )
            self.workers = int(n)
            self._cluster = LocalCluster(
                n_workers=self.workers, threads_per_worker=1, processes=True,
                dashboard_address=None,
            )  # fmt: skip
            self._client = Client(self._cluster)
            # its workers are this process group's: a Ctrl-C is the parent's to honour
            # (one still starting can print a traceback; the parent exits 130 all the same)
            self._client.run(_ignore_sigint)
        else:
            try:
                self._client = Client(address, timeout="20s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise ParameterError("scheduler", f"cannot reach {address!r}: {exc}") from None
            self.workers = max(1, len(self._client.scheduler_info().get("workers", {})))

    def imap_unordered(  # noqa: D102
        self, fn: Callable[[Any], Any], tasks: Iterable[Any]
    ) -> Iterator[Any]:
        from distributed import as_completed

        futures = [self._client.submit(fn, t, pure=False) for t in tasks]
        for f in as_completed(futures):
            yield f.result()

    def warm_up(self, fn: Callable[[Any], Any], task: Any) -> list[Any]:
        """``fn(task)`` once on *every* worker (pinned to it), before a timed campaign.

        The scheduler may give short tasks all to one worker; pinning each copy
        to a worker's address makes every worker import the package and load
        the kernels. The results in the workers' order.
        """
        workers = sorted(self._client.scheduler_info()["workers"])
        futures = [
            self._client.submit(fn, task, pure=False, workers=[w], allow_other_workers=False)
            for w in workers
        ]
        return self._client.gather(futures)

    def close(self) -> None:  # noqa: D102
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def executor_for(workers: int | None = None, scheduler: str | None = None) -> Executor:
    """``--scheduler`` (dask) if given, else ``--workers`` local processes (1: this process)."""
    if scheduler:
        return DaskExecutor(scheduler)
    if workers == 1:
        return SerialExecutor()
    return LocalExecutor(workers)
