"""Batched stepping: tasks that each drive their own simulators (an environment's step, an ensemble replica) run
on threads, and every stretch of integration they ask for is gathered into kernel calls that advance all of them
at once (``kernels/batch.verlet_lanes_batch``), one call per core.

``KernelBatch.map(fn, items)`` runs ``fn(item)`` for every item on a thread of its own. While a task runs, a
``Simulator`` on the lane kernel (``verlet_lanes``) does not step by itself: its segment (the arguments of its
kernel call) is handed to the batch and the thread waits. When every unfinished task is waiting, the batch
stacks the segments, splits them among the cores (longest first, each to the least loaded core) and runs one
kernel call per core; then the tasks go on to their next segment or finish. A task's Python code, the events
between segments and any exception are its own, exactly as if it ran alone, and each replica's arithmetic is
that of its own call, so results are those of running the tasks one after another, bit for bit.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .kernels.batch import verlet_lanes_batch

_local = threading.local()

# verlet_lanes_run's arguments: the array ones (stacked along a replica axis; the simulator's own arrays are
# written back where the kernel writes) and the scalar ones (gathered into arrays)
ARRAYS = ("pos", "vel", "stow", "clamp_dir", "r_stow", "mass", "free_start", "hub", "params", "flags", "ei_table",
          "ei_boom", "tip_force")
SCALARS = (("dt", np.float64), ("n_steps", np.int64), ("stride", np.int64), ("k0", np.int64),
           ("e_ref", np.float64), ("fresh", np.bool_))
OUTPUTS = ("F", "diag", "out_t", "out_hub", "out_tip", "out_e")
WRITTEN = ("pos", "vel", "hub", "F", "diag")  # inputs the kernel also updates


def current() -> KernelBatch | None:
    """The batch that the calling thread's simulators step through (None: they step by themselves)."""
    return getattr(_local, "batch", None)


class _Segment:
    """One simulator's pending kernel call and, once run, its result or error."""

    __slots__ = ("args", "result", "error", "done")

    def __init__(self, args: dict):
        self.args = args
        self.result: tuple[int, int, int] | None = None
        self.error: BaseException | None = None
        self.done = False


class KernelBatch:
    """Runs tasks on threads and their simulators' segments in one lane-kernel call per core (module docstring).

    cores: kernel calls run side by side per round (default: the cores present)."""

    def __init__(self, cores: int | None = None):
        if cores is not None and (isinstance(cores, bool) or not isinstance(cores, int) or cores < 1):
            raise ValueError(f"cores = {cores!r}: an integer >= 1")
        self.cores = cores or os.cpu_count() or 1
        self._cv = threading.Condition()
        self._waiting: list[_Segment] = []
        self._busy = 0
        self._pool: ThreadPoolExecutor | None = None
        self._threads = 0
        self.rounds = 0  # rounds of kernel calls so far
        self.segments = 0  # segments run so far

    def _ensure_pool(self, n: int) -> ThreadPoolExecutor:
        if self._pool is None or self._threads < n + self.cores:
            if self._pool is not None:
                self._pool.shutdown()
            self._threads = n + self.cores  # a thread per task (they block) and the kernel calls of a round
            self._pool = ThreadPoolExecutor(self._threads, thread_name_prefix="kernel-batch")
        return self._pool

    def map(self, fn: Callable, items: Sequence, on_done: Callable[[], object] | None = None) -> list:
        """[fn(item) for item in items], the tasks on threads and their lane-kernel segments batched; the first
        exception a task raises is raised here once every task has ended. on_done() is called as each task
        finishes (a progress bar's update)."""
        n = len(items)
        if n == 0:
            return []
        pool = self._ensure_pool(n)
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
                with self._cv:
                    self._busy -= 1
                    self._cv.notify_all()

        with self._cv:
            self._busy = n
        futures = [pool.submit(task, i) for i in range(n)]
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._busy == len(self._waiting))
                segments, self._waiting = self._waiting, []
            if not segments:
                break
            self._run_round(segments, pool)
            with self._cv:
                for s in segments:
                    s.done = True
                self._cv.notify_all()
        for f in futures:
            f.result()
        for e in errors:
            if e is not None:
                raise e
        return results

    def run(self, args: dict) -> tuple[int, int, int]:
        """Called by a simulator in a task's thread: queue its kernel call (verlet_lanes_run's arguments by
        name) and wait for the round that runs it; returns (status, steps done, samples written)."""
        seg = _Segment(args)
        with self._cv:
            self._waiting.append(seg)
            self._cv.notify_all()
            self._cv.wait_for(lambda: seg.done)
        if seg.error is not None:
            raise seg.error
        return seg.result

    def _run_round(self, segments: list[_Segment], pool: ThreadPoolExecutor) -> None:
        """The segments split among the cores (longest first to the least loaded) and run, one call per core."""
        groups: dict[tuple, list[_Segment]] = {}
        for s in segments:  # one stack per array shape (simulators of different scenes)
            groups.setdefault(tuple(np.shape(s.args[k]) for k in ARRAYS), []).append(s)
        calls: list[list[_Segment]] = []
        for group in groups.values():
            shares: list[list[_Segment]] = [[] for _ in range(min(self.cores, len(group)))]
            load = [0] * len(shares)
            for s in sorted(group, key=lambda s: -int(s.args["n_steps"])):
                j = load.index(min(load))
                shares[j].append(s)
                load[j] += int(s.args["n_steps"])
            calls += [sh for sh in shares if sh]
        for call, fut in [(c, pool.submit(_launch, c)) for c in calls]:
            try:
                fut.result()
            except BaseException as exc:
                for s in call:
                    s.error = exc
        self.rounds += 1
        self.segments += len(segments)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


def _launch(segments: list[_Segment]) -> None:
    """One verlet_lanes_batch call over the segments; results and written arrays go back to each simulator."""
    a = [s.args for s in segments]
    stacked = {k: np.stack([x[k] for x in a]) for k in ARRAYS}
    scalars = {k: np.array([x[k] for x in a], dtype=t) for k, t in SCALARS}
    n_out = max(len(x["out_t"]) for x in a)
    outs = {"F": np.stack([x["F"] for x in a]), "diag": np.stack([x["diag"] for x in a])}
    for k in ("out_t", "out_hub", "out_tip", "out_e"):
        outs[k] = np.zeros((len(a), n_out, *a[0][k].shape[1:]))
    result = np.zeros((len(a), 3), dtype=np.int64)
    verlet_lanes_batch(*(stacked[k] for k in ARRAYS), *(scalars[k] for k, _ in SCALARS),
                       *(outs[k] for k in OUTPUTS), result)
    for r, (x, s) in enumerate(zip(a, segments, strict=True)):
        for k in WRITTEN:
            x[k][...] = stacked[k][r] if k in stacked else outs[k][r]
        for k in ("out_t", "out_hub", "out_tip", "out_e"):
            x[k][...] = outs[k][r, : len(x[k])]
        s.result = (int(result[r, 0]), int(result[r, 1]), int(result[r, 2]))
