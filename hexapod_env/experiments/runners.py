"""Job runners for evaluation grids: in this process, in a local process pool, or on Ray.

Every runner maps a picklable function over a list of picklable items and returns the
results in item order, whatever order they finished in, so that a grid gives the same rows
(and the same files) on one core, on a pool and on a Ray cluster. A job that raises does
not stop the grid: it becomes a :class:`TaskFailure` and the other jobs go on. ``on_result``
sees each result as soon as it arrives, so callers can write it to disk before the grid ends.

On Ray (:class:`RayRunner`), each job is a task with ``num_cpus=1``; a worker process that
dies mid-task (killed, out of memory, node lost) is retried up to ``max_retries`` times by
Ray itself. Exceptions raised by the job are not retried: the jobs are deterministic, so a
second try would raise the same error.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from tqdm import tqdm

OnResult = Callable[[int, Any], None]


@dataclass(frozen=True)
class TaskFailure:
    """A job that raised (or whose worker died more often than the retries allow).

    Attributes:
        index: Position of the job in the item list.
        item: ``repr`` of the job.
        error: The exception, with its traceback where one is available.
    """

    index: int
    item: str
    error: str


class _Guarded:
    """``fn`` wrapped so that an exception comes back as a value (picklable for a pool)."""

    def __init__(self, fn: Callable):
        self.fn = fn

    def __call__(self, indexed: tuple[int, Any]) -> tuple[int, bool, Any]:
        i, item = indexed
        try:
            return i, True, self.fn(item)
        except Exception:  # noqa: BLE001 - reported as a TaskFailure, never swallowed
            return i, False, traceback.format_exc()


def _collect(
    n: int, stream, items: Sequence, on_result: OnResult | None, desc: str, progress: bool
) -> tuple[list, list[TaskFailure]]:
    results: list = [None] * n
    failures: list[TaskFailure] = []
    for i, ok, value in tqdm(stream, total=n, desc=desc, disable=not progress):
        if ok:
            results[i] = value
            if on_result is not None:
                on_result(i, value)
        else:
            failures.append(TaskFailure(i, repr(items[i]), str(value)))
    failures.sort(key=lambda f: f.index)
    return results, failures


class _Runner:
    """What every runner shares: ``map`` over the (index, ok, value) stream of ``_stream``."""

    def map(
        self,
        fn: Callable,
        items: Sequence,
        *,
        desc: str = "jobs",
        progress: bool = True,
        on_result: OnResult | None = None,
    ) -> tuple[list, list[TaskFailure]]:
        """Run ``fn`` on every item; returns (results in item order, failures)."""
        stream = self._stream(fn, items)
        return _collect(len(items), stream, items, on_result, desc, progress)

    def _stream(self, fn: Callable, items: Sequence):
        raise NotImplementedError


class LocalRunner(_Runner):
    """Jobs in this process (``workers == 1``) or in a forked process pool.

    A worker process that dies (a crash in native code, a kill) breaks the pool: every job
    not yet finished is reported as failed, the finished ones are kept, and the grid never
    hangs. Nothing is retried (use :class:`RayRunner` for retries). On Ctrl-C the workers
    end quietly and the main process gets the ``KeyboardInterrupt``.

    A context manager too (doing nothing), so that callers treat every runner alike.

    Args:
        workers: Processes (>= 1).
    """

    def __init__(self, workers: int = 1):
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers

    def __enter__(self) -> LocalRunner:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def _stream(self, fn: Callable, items: Sequence):
        guarded = _Guarded(fn)
        indexed = list(enumerate(items))
        if self.workers == 1 or len(items) <= 1:
            yield from map(guarded, indexed)
            return
        context = mp.get_context("fork")
        # Where this process ignores SIGINT (a job started in the background), so do the
        # workers, which inherit that; else Ctrl-C ends them quietly.
        quiet = None if signal.getsignal(signal.SIGINT) is signal.SIG_IGN else _quiet_on_ctrl_c
        with ProcessPoolExecutor(self.workers, context, initializer=quiet) as pool:
            try:
                yield from _pool_stream({pool.submit(guarded, x): x[0] for x in indexed})
            except KeyboardInterrupt:  # the jobs not started yet are dropped, not run
                pool.shutdown(wait=False, cancel_futures=True)
                raise


def _quiet_on_ctrl_c() -> None:
    """In each pool worker: SIGINT ends the worker without a traceback (the default action),
    so that a Ctrl-C, which reaches the whole process group, is reported once, by the main
    process."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class RayRunner(_Runner):
    """Jobs as Ray tasks, on a local Ray instance or on a running cluster.

    Use it as a context manager: it connects on entry (starting a local instance with
    ``workers`` CPUs unless ``address`` is given) and shuts down on exit only what it started.

    Args:
        address: Address of a running cluster (``"auto"``, ``"ray://host:10001"`` or
            ``"host:6379"``); None starts a local instance.
        workers: CPUs of the local instance (ignored with ``address``; None: all cores).
        max_retries: Times Ray re-runs a task whose worker process died.
    """

    def __init__(self, address: str | None = None, workers: int | None = None, max_retries=3):
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        if max_retries < 0:
            raise ValueError(f"max_retries must be >= 0, got {max_retries}")
        self.address, self.workers, self.max_retries = address, workers, max_retries
        self._started = False

    def __enter__(self) -> RayRunner:
        import ray

        if not ray.is_initialized():
            if self.address:
                ray.init(address=self.address, log_to_driver=False)
            else:
                ray.init(num_cpus=self.workers, include_dashboard=False, log_to_driver=False)
            self._started = True
        return self

    def __exit__(self, *exc) -> None:
        import ray

        if self._started:
            ray.shutdown()
            self._started = False

    def _stream(self, fn: Callable, items: Sequence):
        import ray

        if not ray.is_initialized():
            raise RuntimeError("RayRunner.map needs an open runner: use `with RayRunner(...)`")
        task = ray.remote(num_cpus=1, max_retries=self.max_retries, retry_exceptions=False)(fn)
        yield from _ray_stream({task.remote(item): i for i, item in enumerate(items)})


def _pool_stream(futures: dict):
    """(index, ok, value) per job as they finish; a dead worker fails its jobs, never hangs."""
    for future in as_completed(futures):
        try:
            yield future.result()
        except BrokenProcessPool as e:  # a worker process died (crash, abort, killed)
            yield futures[future], False, f"worker process died: {e!r}"


def _ray_stream(refs: dict):
    """(index, ok, value) for each task, in the order they finish."""
    import ray

    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        ref = done[0]
        try:
            yield refs[ref], True, ray.get(ref)
        except Exception as e:  # noqa: BLE001 - task error or worker lost after retries
            yield refs[ref], False, f"{type(e).__name__}: {e}"


def make_runner(ray: bool, address: str | None, workers: int):
    """The runner a command line asks for: Ray (local or at ``address``) or local processes."""
    if ray or address:
        return RayRunner(address=address, workers=workers)
    return LocalRunner(workers)


__all__ = ["LocalRunner", "RayRunner", "TaskFailure", "make_runner"]
