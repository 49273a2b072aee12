"""Ensembles: one scene and schedule run on K replicas that differ by their seeded imperfections.

Replica r runs with the imperfection seed ``replica_seed(seed, r)``, a function of the two only, so the
ensemble is the same whatever the number of workers and one replica reruns alone from its seed. Replicas run in
worker processes: they are independent runs of seconds each, so processes use both cores with no shared state
and no locking. Workers are forked where the platform can (they inherit the compiled kernels, start in
milliseconds and need no ``if __name__ == "__main__"`` guard in a user's script), else spawned (they load the
kernels from numba's disk cache, compiled once in the parent). The workers are started before the progress bar,
so no thread of this process is forked. ``batched=True`` runs the replicas in this process instead, on threads,
their simulators advanced together by ``sim.batch.KernelBatch`` (shared kernel calls, one core each), with the
same results.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing as mp
import os
import signal
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .config.scene import Scene, load_scene
from .config.schedule import Schedule, parse_schedule
from .errors import Interrupted, SceneError, SimulationDiverged
from .model.imperfections import replica_seed
from .simulator import Simulator, check_t_end, simulate
from .stats import cvar, estimate
from .tables import json_text, write_atomic, write_csv


@dataclass(frozen=True)
class ReplicaRun:
    """What one replica gives. Peaks rad/s, radius m, angle rad; t, hub_rate and tip_radius_mean are the
    sampled histories (s, rad/s, m) for the band figures."""

    replica: int
    seed: int
    status: str  # "ok", or "diverged" (message says where and why)
    message: str
    step_peaks: np.ndarray
    final_tip_radius_mean: float
    final_hub_angle: float
    rms_hub_rate: float
    t: np.ndarray
    hub_rate: np.ndarray
    tip_radius_mean: np.ndarray
    stepper: str

    @property
    def worst_peak(self) -> float:
        return float(self.step_peaks.max()) if len(self.step_peaks) else math.nan


def run_replica(scene: Scene, schedule: Schedule, t_end: float, replica: int, seed: int) -> ReplicaRun:
    """Run one replica (a worker's task); a divergence is recorded, never silent and never NaN."""
    s = scene.with_seed(seed)
    try:
        res = simulate(s, schedule, t_end)
    except SimulationDiverged as exc:
        empty = np.zeros(0)
        return ReplicaRun(replica, seed, "diverged", str(exc), empty, math.nan, math.nan, math.nan,
                          empty, empty, empty, scene.run.stepper)
    radius = res.tip_radius.mean(axis=1)
    return ReplicaRun(replica, seed, "ok", "", res.step_peaks(), float(radius[-1]), float(res.hub_angle[-1]),
                      float(np.sqrt(np.mean(res.hub_rate**2))), res.t, res.hub_rate, radius, res.stepper)


def _context():
    return mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")


def default_workers(replicas: int) -> int:
    return max(1, min(replicas, os.cpu_count() or 1))


def check_workers(workers: int | None, name: str = "workers") -> None:
    """None (one per core) or an integer >= 1, else a SceneError naming ``name``."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int | np.integer)
                                or workers < 1):
        raise SceneError(name, workers, "an integer >= 1")


@dataclass
class Ensemble:
    """The replicas of one scene and schedule (in replica order) and their statistics."""

    scene: Scene
    schedule: Schedule
    t_end: float
    seed: int
    runs: list[ReplicaRun]
    workers: int
    wall_time: float

    @property
    def ok(self) -> list[ReplicaRun]:
        return [r for r in self.runs if r.status == "ok"]

    @property
    def n_steps(self) -> int:
        return max((len(r.step_peaks) for r in self.ok), default=0)

    def peaks(self) -> np.ndarray:
        """(replicas that finished, steps) peak |hub rate| per release step, rad/s."""
        return np.array([r.step_peaks for r in self.ok]).reshape(len(self.ok), self.n_steps)

    def worst_peaks(self) -> np.ndarray:
        return np.array([r.worst_peak for r in self.ok])

    def summary(self) -> dict:
        """The statistics that summary.json holds under "ensemble" (units in "units")."""
        peaks = self.peaks()
        per_step = [estimate(peaks[:, k]) for k in range(peaks.shape[1])]
        worst = estimate(self.worst_peaks())
        radius = estimate([r.final_tip_radius_mean for r in self.ok])
        angle = estimate([r.final_hub_angle for r in self.ok])
        rms = estimate([r.rms_hub_rate for r in self.ok])
        return {
            "scene": self.scene.name,
            "schedule": [list(p) for p in self.schedule.releases],
            "t_end": self.t_end,
            "stepper": self.ok[0].stepper if self.ok else self.scene.run.stepper,
            "replicas": len(self.runs),
            "finished": len(self.ok),
            "diverged": len(self.runs) - len(self.ok),
            "seed": self.seed,
            "imperfections": dataclasses.asdict(self.scene.imperfections),
            "peak_per_step_mean": [e.mean for e in per_step],
            "peak_per_step_sd": [e.sd for e in per_step],
            "peak_per_step_ci95": [[e.lo, e.hi] for e in per_step],
            "worst_peak_mean": worst.mean,
            "worst_peak_sd": worst.sd,
            "worst_peak_ci95": [worst.lo, worst.hi],
            "worst_peak_cvar20": cvar(self.worst_peaks(), 0.2),
            "rms_hub_rate_mean": rms.mean,
            "rms_hub_rate_ci95": [rms.lo, rms.hi],
            "final_tip_radius_mean": radius.mean,
            "final_tip_radius_sd": radius.sd,
            "final_tip_radius_ci95": [radius.lo, radius.hi],
            "final_hub_angle_mean": angle.mean,
            "final_hub_angle_sd": angle.sd,
            "final_hub_angle_ci95": [angle.lo, angle.hi],
            "workers": self.workers,
            "wall_time_s": self.wall_time,
            "units": {"peak": "rad/s", "radius": "m", "angle": "rad", "time": "s"},
        }

    def table(self) -> tuple[list[str], list[list]]:
        """Header and rows of ensemble.csv: one row per replica (NaN cells for a diverged one)."""
        n = self.n_steps
        header = ["replica", "seed", *(f"peak_step_{k + 1}" for k in range(n)), "worst_peak",
                  "final_tip_radius_mean", "final_hub_angle", "rms_hub_rate", "status"]
        rows = []
        for r in self.runs:
            peaks = list(r.step_peaks) + [math.nan] * (n - len(r.step_peaks))
            rows.append([r.replica, r.seed, *map(float, peaks), r.worst_peak, r.final_tip_radius_mean,
                         r.final_hub_angle, r.rms_hub_rate, r.status])
        return header, rows

    def band(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Common time grid (s) and the (replicas, samples) hub rate (rad/s) and mean tip radius (m)."""
        k = min(len(r.t) for r in self.ok)
        return self.ok[0].t[:k], np.array([r.hub_rate[:k] for r in self.ok]), \
            np.array([r.tip_radius_mean[:k] for r in self.ok])

    def save(self, out: Path) -> list[Path]:
        """ensemble.csv, summary.json (key "ensemble") and the band figure into out; returns the paths."""
        from .viz.plots import plot_ensemble

        out = Path(out)
        header, rows = self.table()
        paths = [write_csv(out / "ensemble.csv", header, rows)]
        failures = [{"replica": r.replica, "seed": r.seed, "message": r.message} for r in self.runs if r.message]
        text = json_text({"ensemble": self.summary(), "diverged_replicas": failures})
        paths.append(write_atomic(out / "summary.json", text))
        if self.ok:
            paths.append(plot_ensemble(self, out / "hub_rate_band.png"))
        return paths


def ensemble(scene: Scene | str, schedule: Schedule | str | None = None, replicas: int = 16, seed: int = 0,
             workers: int | None = None, t_end: float | None = None, progress: bool = False,
             batched: bool = False, **overrides) -> Ensemble:
    """Run ``replicas`` imperfection draws of a scene with a schedule (default: the scene's) to t_end (s).

    workers: processes (default: one per core, at most one per replica); 1 runs in this process. batched: all
    replicas in this process instead, their simulators advanced together by sim.batch.KernelBatch, one kernel
    call per worker (core) at a time. The result depends on neither. The scene must have imperfections (an
    ideal scene gives identical replicas)."""
    scene = load_scene(scene)
    if overrides:
        scene = scene.replace(**overrides)
    replicas = int(replicas) if isinstance(replicas, np.integer) else replicas
    seed = int(seed) if isinstance(seed, np.integer) else seed
    if isinstance(replicas, bool) or not isinstance(replicas, int) or replicas < 1:
        raise SceneError("replicas", replicas, "an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise SceneError("seed", seed, "an integer in [0, 2^63)")
    check_workers(workers)
    if scene.imperfections.ideal:
        raise SceneError("imperfections", "all zero", "a nonzero tolerance for an ensemble (ideal replicas are "
                         "identical runs); the bundled scenes have [imperfections]")
    sched = parse_schedule(schedule, scene.schedule)
    t_end = check_t_end(t_end)
    t_end = scene.run.t_end if t_end is None else t_end
    probe = Simulator(scene)  # validates the scene and schedule, and compiles or loads the kernels here
    sched.validate(probe.scene.booms.length, probe.model.element_length)
    probe.advance(probe.dt * 2)
    seeds = [replica_seed(seed, r) for r in range(replicas)]
    workers = default_workers(replicas) if workers is None else min(int(workers), replicas)
    if not isinstance(batched, bool):
        raise SceneError("batched", batched, "true or false")
    tasks = [(scene, sched, t_end, r, s) for r, s in enumerate(seeds)]
    label = f"{scene.name} x{replicas}" if progress else None
    t0 = time.perf_counter()
    try:
        runs = batched_map(run_replica, tasks, workers, label) if batched else parallel_map(run_replica, tasks,
                                                                                             workers, label)
    except Interrupted as exc:
        done = [r for r in exc.results if r is not None]
        exc.ensemble = Ensemble(scene, sched, t_end, seed, done, workers, time.perf_counter() - t0) if done else None
        raise
    return Ensemble(scene, sched, t_end, seed, runs, workers, time.perf_counter() - t0)


def _ignore_sigint() -> None:  # workers leave Ctrl-C to the parent, which ends them
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def parallel_map(fn, tasks: list[tuple], workers: int, progress: str | None = None) -> list:
    """[fn(*task) for task in tasks] on ``workers`` processes (1: in this process), in task order, with a
    progress bar labelled ``progress`` (None: no bar). fn must be a module-level function. Ctrl-C ends the
    workers at once (they ignore it; the parent terminates them) and raises Interrupted with the finished
    results."""
    out: list = [None] * len(tasks)
    if workers > 1:  # compile (or load) the kernels once here: forked workers inherit them
        warm = Simulator(load_scene("booms_rotatable_hub").ideal())
        warm.advance(2 * warm.dt)
    bar = dict(total=len(tasks), unit="run", desc=progress, disable=progress is None)
    if workers == 1:
        with tqdm(**bar) as b:
            try:
                for k, task in enumerate(tasks):
                    out[k] = fn(*task)
                    b.update()
            except KeyboardInterrupt:
                raise Interrupted(out) from None
        return out
    previous = _interrupt_once()  # a second Ctrl-C, however soon, must not skip the clean-up below
    try:
        pool = ProcessPoolExecutor(workers, mp_context=_context(), initializer=_ignore_sigint)
        try:
            futures = {pool.submit(fn, *task): k for k, task in enumerate(tasks)}
            with tqdm(**bar) as b:
                for fut in as_completed(futures):
                    out[futures[fut]] = fut.result()
                    b.update()
        except KeyboardInterrupt:
            _terminate(pool)
            raise Interrupted(out) from None
        except BaseException:
            _terminate(pool)
            raise
        pool.shutdown()
    finally:
        if previous is not _UNCHANGED:
            signal.signal(signal.SIGINT, signal.default_int_handler if previous is None else previous)
    return out


_UNCHANGED = object()  # _interrupt_once changed no handler


def _interrupt_once():
    """In the main thread: make the next SIGINT raise KeyboardInterrupt and every later one do nothing (until the
    returned previous handler is put back), so a quick second Ctrl-C cannot interrupt the workers' clean-up.
    Elsewhere (signals reach only the main thread): _UNCHANGED, nothing changed."""
    if threading.current_thread() is not threading.main_thread():
        return _UNCHANGED
    hit = []

    def once(signum, frame):
        if not hit:
            hit.append(signum)
            raise KeyboardInterrupt

    return signal.signal(signal.SIGINT, once)


def _terminate(pool: ProcessPoolExecutor) -> None:
    """End a pool's workers now (queued tasks cancelled, running ones killed) and wait for them to exit."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()
    for proc in procs:
        proc.join(timeout=5.0)
        if proc.is_alive():
            proc.kill()
            proc.join()


def batched_map(fn, tasks: list[tuple], cores: int, progress: str | None = None) -> list:
    """[fn(*task) for task in tasks] in this process, the tasks on threads and their simulators advanced together
    (sim.batch.KernelBatch, ``cores`` kernel calls at a time), with a progress bar labelled ``progress``. Ctrl-C
    cancels the batch (each task stops at the end of its kernel call) and raises Interrupted with the finished
    results."""
    from .batch import KernelBatch

    batch = KernelBatch(cores)
    try:
        with tqdm(total=len(tasks), unit="run", desc=progress, disable=progress is None) as bar:
            return batch.map(lambda task: fn(*task), tasks, on_done=bar.update)
    finally:
        batch.close()
