"""Batched stepping: tasks that each drive their own simulators (an environment's step, an ensemble replica) run
on threads, and the stretches of integration they ask for are gathered into kernel calls that advance several of
them at once (``kernels/batch.verlet_lanes_batch``), one call per core at a time.

``KernelBatch.map(fn, items)`` runs ``fn(item)`` for every item on a thread of its own. While a task runs, a
``Simulator`` on the lane kernel (``verlet_lanes``) does not step by itself: its segment (the arguments of its
kernel call) is queued with the batch and the thread waits. Each core has a thread that, whenever segments are
queued, takes its share of them (the queue split among the idle cores, longest first to the least loaded), lists
them and runs them in one kernel call; the tasks whose segments it ran go on to their next one. So a core never
idles while work waits, and the more tasks wait, the more segments a call carries. A task's Python code, the
events between segments and any exception are its own, exactly as if it ran alone, and each segment's arithmetic
is that of its own call, so results are those of running the tasks one after another, bit for bit.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba.typed import List

from .errors import Cancelled, Interrupted
from .kernels.batch import verlet_lanes_batch

_local = threading.local()

def current() -> KernelBatch | None:
    """The batch that the calling thread's simulators step through (None: they step by themselves)."""
    return getattr(_local, "batch", None)


class _Segment:
    """One simulator's pending kernel call and, once run, its result or error."""

    __slots__ = ("args", "result", "error", "done")

    def __init__(self, args: tuple):
        self.args = args
        self.result: tuple[int, int, int] | None = None
        self.error: BaseException | None = None
        self.done = False


class KernelBatch:
    """Runs tasks on threads and their simulators' segments in lane-kernel calls, one core each (module
    docstring).

    cores: kernel calls run side by side (default: the cores present)."""

    def __init__(self, cores: int | None = None):
        if cores is not None and (isinstance(cores, bool) or not isinstance(cores, int) or cores < 1):
            raise ValueError(f"cores = {cores!r}: an integer >= 1")
        self.cores = cores or os.cpu_count() or 1
        self._cv = threading.Condition()
        self._waiting: list[_Segment] = []
        self._idle = 0  # core threads waiting for segments
        self._closing = False
        self._cancelled = False
        self._core_threads: list[threading.Thread] = []
        self._pool: ThreadPoolExecutor | None = None
        self._threads = 0
        self.calls = 0  # kernel calls so far
        self.segments = 0  # segments run so far

    def _start(self, n: int) -> ThreadPoolExecutor:
        self._cancelled = False
        if not self._core_threads:
            self._closing = False
            self._core_threads = [threading.Thread(target=self._core_loop, name=f"kernel-batch-core-{j}",
                                                   daemon=True) for j in range(self.cores)]
            for t in self._core_threads:
                t.start()
        if self._pool is None or self._threads < n:
            if self._pool is not None:
                self._pool.shutdown()
            self._threads = n  # a thread per task: they block while their segments run
            self._pool = ThreadPoolExecutor(n, thread_name_prefix="kernel-batch-task")
        return self._pool

    def map(self, fn: Callable, items: Sequence, on_done: Callable[[], object] | None = None) -> list:
        """[fn(item) for item in items], the tasks on threads and their lane-kernel segments batched; the first
        exception a task raises is raised here once every task has ended. on_done() is called as each task
        finishes (a progress bar's update). Ctrl-C (KeyboardInterrupt here) cancels the batch: the queued
        segments are dropped, each running task stops when its kernel call returns, and Interrupted carries the
        results of the tasks that finished."""
        n = len(items)
        if n == 0:
            return []
        pool = self._start(n)
        results: list = [None] * n
        errors: list[BaseException | None] = [None] * n

        def task(i: int) -> None:
            _local.batch = self
            try:
                results[i] = fn(items[i])
                if on_done is not None:
                    on_done()
            except BaseException as exc:
                errors[i] = exc
            finally:
                _local.batch = None

        futures = [pool.submit(task, i) for i in range(n)]
        try:
            for f in futures:
                f.result()
        except KeyboardInterrupt:
            self._interrupt(futures)
            raise Interrupted([r if e is None else None for r, e in zip(results, errors, strict=True)]) from None
        for e in errors:
            if e is not None:
                raise e
        return results

    def _interrupt(self, futures: list) -> None:
        """Cancel the batch and wait for its tasks to end (a second Ctrl-C must not break the clean-up)."""
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            self.cancel()
            for f in futures:
                f.cancel()
            for f in futures:
                if not f.cancelled():
                    f.exception()
        finally:
            if main:
                signal.signal(signal.SIGINT, previous)

    def cancel(self) -> None:
        """Drop the queued segments (their tasks get Cancelled) and refuse new ones until the next map."""
        with self._cv:
            self._cancelled = True
            for seg in self._waiting:
                seg.error, seg.done = Cancelled("the batch was cancelled"), True
            self._waiting = []
            self._cv.notify_all()

    def run(self, args: tuple) -> tuple[int, int, int]:
        """Called by a simulator in a task's thread: queue its kernel call (verlet_lanes_run's arguments: model
        arrays, state, scratch, stretch, samples) and wait until a core has run it; returns (status, steps done, samples
        written)."""
        seg = _Segment(args)
        with self._cv:
            if self._cancelled:
                raise Cancelled("the batch was cancelled")
            self._waiting.append(seg)
            self._cv.notify_all()
            self._cv.wait_for(lambda: seg.done)
        if seg.error is not None:
            raise seg.error
        return seg.result

    def _take(self) -> list[_Segment]:
        """This core's share of the waiting segments (lock held): the waiting ones split among the idle cores,
        longest first to the least loaded, and the first share taken; the others stay for the other cores."""
        shares: list[list[_Segment]] = [[] for _ in range(max(1, min(self._idle, len(self._waiting))))]
        load = [0] * len(shares)
        for s in sorted(self._waiting, key=lambda s: -int(s.args[3].n_steps)):
            j = load.index(min(load))
            shares[j].append(s)
            load[j] += int(s.args[3].n_steps)
        mine = shares[0]
        self._waiting = [s for s in self._waiting if s not in mine]
        return mine

    def _core_loop(self) -> None:
        """One core: whenever segments wait, take a share and run it in one kernel call."""
        while True:
            with self._cv:
                self._idle += 1
                self._cv.wait_for(lambda: self._waiting or self._closing)
                if not self._waiting:
                    self._idle -= 1
                    return
                mine = self._take()
                self._idle -= 1
            try:
                _launch(mine)
            except BaseException as exc:
                for s in mine:
                    s.error = exc
            with self._cv:
                for s in mine:
                    s.done = True
                self.calls += 1
                self.segments += len(mine)
                self._cv.notify_all()

    def close(self) -> None:
        """Stop the core threads and the task threads (a later map starts them again)."""
        with self._cv:
            self._closing = True
            self._cv.notify_all()
        for t in self._core_threads:
            t.join()
        self._core_threads = []
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


def _launch(segments: list[_Segment]) -> None:
    """One verlet_lanes_batch call over the segments, each on its simulator's own arrays."""
    items = List()
    for seg in segments:
        items.append(seg.args)
    result = np.zeros((len(segments), 3), dtype=np.int64)
    verlet_lanes_batch(items, result)
    for r, seg in enumerate(segments):
        seg.result = (int(result[r, 0]), int(result[r, 1]), int(result[r, 2]))
