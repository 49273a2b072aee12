"""Sweeps: every schedule on K imperfection draws, evaluated as Ray tasks, streamed into a results table.

Without an address a local Ray instance sized to the machine is started (the embedded default); with one, the
sweep joins that cluster (the package must be installed on its nodes). Each finished task's rows are appended
to ``results.csv`` at once (flushed and synced), keyed by ``schedule#draw``; a rerun into the same folder skips
every key already there, so an interrupted sweep resumes with nothing lost or counted twice. Ray retries a task
whose worker died; the driver writes a key only once. At the end ``summary.csv``/``summary.md`` rank the
schedules by the mean of their worst-step peak over the draws, with its 95 % CI, sd, CVaR 20 % and the paired
difference to a baseline schedule, and ``results.parquet`` is written when pyarrow is present.

Draw d of every schedule is imperfection draw ``replica_seed(0, d)`` (replica d of ``sim run --replicas`` and
episode d of ``agents evaluate``: common random numbers across schedules and tools), with env seed d; with
``randomized`` also +-20 % of damping, friction, EI and hub inertia (agents.config.RANDOMIZE_20).
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.config.schedule import Schedule, load_schedule_file, parse_schedule, releases_from
from sim.errors import SceneError
from sim.stats import cvar, estimate, paired_difference
from sim.tables import markdown, write_atomic, write_csv

from .config import DEFAULT_BASELINE, EVAL_ENV, RANDOMIZE_20, resolve_baseline
from .parallel import start_ray

COLUMNS = ("key", "schedule", "draw", "status", "return", "peak", "step_peaks", "rms_hub_rate",
           "deployment_time_s", "final_hub_angle_rad", "releases", "worker_pid", "wall_s")
STATUSES = ("ok", "diverged")
MIN_LAST_LENGTH = 0.01  # m: a grid point whose remainder is shorter is not a schedule of that many releases


# ----- what to evaluate
def grid_schedules(spec: str, boom_length: float) -> list[Schedule]:
    """``l1=lo:hi:n,l2=...,gap=lo:hi:n``: releases of l1, l2, ... m every ``gap`` s from t = 0, the last one
    releasing the remainder; every combination whose remainder is at least MIN_LAST_LENGTH."""
    axes: dict[str, np.ndarray] = {}
    for part in spec.split(","):
        name, _, rng = part.partition("=")
        try:
            lo, hi, n = rng.split(":")
            axes[name.strip()] = np.linspace(float(lo), float(hi), int(n))
        except ValueError as exc:
            raise SceneError("schedules", part, "grid entries 'name=lo:hi:n' (l1, l2, ..., gap)") from exc
    lengths = sorted((k for k in axes if k.startswith("l")), key=lambda k: int(k[1:]))
    if "gap" not in axes or not lengths or set(axes) != {*lengths, "gap"}:
        raise SceneError("schedules", spec, "a grid over l1, l2, ... (m) and gap (s)")
    out = []
    for combo in itertools.product(*(axes[k] for k in lengths), axes["gap"]):
        *ls, gap = combo
        last = boom_length - sum(ls)
        if last < MIN_LAST_LENGTH or min(ls) <= 0.0:
            continue
        name = ",".join(f"{k}={v:.3f}" for k, v in zip(lengths, ls, strict=True)) + f",gap={gap:.2f}"
        out.append(Schedule(tuple((k * gap, s) for k, s in enumerate([*ls, last])), name))
    return out


def schedule_set(spec: str, boom_length: float, element_length: float) -> list[Schedule]:
    """Schedules from ``grid:...``, a folder of schedule files, a TOML file (one schedule, or many as
    ``[[schedules]]`` tables with name and releases), or comma-separated names / 't:len' strings."""
    import tomllib

    if spec.startswith("grid:"):
        found = grid_schedules(spec[5:], boom_length)
    elif Path(spec).is_dir():
        found = [load_schedule_file(p) for p in sorted(Path(spec).glob("*.toml"))]
    elif spec.endswith(".toml"):
        with Path(spec).open("rb") as fh:
            data = tomllib.load(fh)
        if "schedules" in data:
            found = [Schedule(releases_from(d.get("releases"), f"{spec}: schedules[{i}].releases"),
                              str(d.get("name", f"s{i}")))
                     for i, d in enumerate(data["schedules"])]
        else:
            found = [load_schedule_file(spec)]
    else:
        found = [parse_schedule(part.strip()) for part in spec.split(";" if ":" in spec else ",") if part.strip()]
    if not found:
        raise SceneError("schedules", spec, "at least one schedule")
    names: dict[str, int] = {}
    unique = []
    for s in found:  # keys must be unique: a repeated name gets a suffix
        k = names.get(s.name, 0)
        names[s.name] = k + 1
        unique.append(s if k == 0 else Schedule(s.releases, f"{s.name}~{k}"))
    for s in unique:
        s.validate(boom_length, element_length)
    return unique


@dataclass(frozen=True)
class Item:
    key: str
    schedule: Schedule
    draw: int
    randomized: bool


def configuration_digest(scene) -> str:
    """A hash of everything besides the schedule and draw that determines a row: the scene as loaded (after
    overrides), the evaluation environment and its randomization, the stepper, the package version and the
    kernel sources. Rows carry it in their key, so a table can never mix two configurations."""
    from importlib.metadata import PackageNotFoundError, version

    from sim.config.scene import load_scene
    from sim.kernels.jit import kernel_source_digest

    try:
        pkg = version("stepwise-deploy")
    except PackageNotFoundError:
        pkg = "unknown"
    text = json.dumps({"scene": repr(load_scene(scene)), "env": EVAL_ENV, "randomize": RANDOMIZE_20,
                       "version": pkg, "kernels": kernel_source_digest()}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def work_items(schedules: list[Schedule], draws: int, digest: str = "", randomized: bool = False) -> list[Item]:
    """Every schedule x draw (at least one draw); keys are ``name#draw@<hash>``, the hash over the configuration
    digest, the schedule's releases and whether the draw is randomized."""
    items = []
    for s in schedules:
        for d in range(max(draws, 1)):
            h = hashlib.sha256(json.dumps([digest, s.releases, d, randomized]).encode()).hexdigest()[:12]
            items.append(Item(f"{s.name}#{d}@{h}", s, d, randomized))
    return items


def env_for(scene, schedule: Schedule, randomized: bool) -> dict:
    """Environment arguments that let a schedule play exactly: as many decisions as releases, delays up to its
    longest gap, the evaluation environment otherwise."""
    gaps = np.diff([0.0, *[t for t, _ in schedule.releases]])
    kw = dict(EVAL_ENV, scene=scene, max_releases=max(1, len(schedule.releases)),
              delay_max=max(EVAL_ENV["delay_max"], float(gaps.max(initial=0.0)) * 1.001))
    if randomized:
        kw["randomize"] = dict(RANDOMIZE_20)
    return kw


def evaluate_items(scene, items: list[Item]) -> list[dict]:
    """Rows of COLUMNS for the items (runs in a Ray worker or in-process)."""
    from deploy_env import StepwiseDeploymentEnv
    from sim.errors import SimulationDiverged
    from sim.model.imperfections import replica_seed

    from .base import EnvFacts
    from .evaluate import run_episode
    from .schedules import ScheduleAgent

    rows, envs = [], {}
    for it in items:
        t0 = time.perf_counter()
        kw = env_for(scene, it.schedule, it.randomized)
        key = json.dumps({k: v for k, v in kw.items() if k != "scene"}, sort_keys=True, default=str)
        if key not in envs:
            envs[key] = StepwiseDeploymentEnv(**kw)
        env = envs[key]
        row = {"key": it.key, "schedule": it.schedule.name, "draw": it.draw, "worker_pid": os.getpid()}
        try:
            ep = run_episode(env, ScheduleAgent(EnvFacts.of(env), it.schedule), seed=it.draw,
                             imperfection_seed=replica_seed(0, it.draw))
            applied = [(round(r.time, 6), round(r.applied_length, 6)) for r in env.unwrapped.sim.releases]
            row |= {"status": "ok", "return": ep.ret, "peak": ep.peak,
                    "step_peaks": " ".join(f"{p:.4f}" for p in ep.step_peaks), "rms_hub_rate": ep.rms,
                    "deployment_time_s": ep.deploy_time, "final_hub_angle_rad": ep.final_angle,
                    "releases": json.dumps(applied)}
        except SimulationDiverged as exc:
            row |= {"status": "diverged", "return": math.nan, "peak": math.nan, "step_peaks": "",
                    "rms_hub_rate": math.nan, "deployment_time_s": math.nan, "final_hub_angle_rad": math.nan,
                    "releases": json.dumps(str(exc)[:200])}
        row["wall_s"] = time.perf_counter() - t0
        rows.append(row)
    return rows


# ----- where results go
class ResultTable:
    """An append-only CSV of COLUMNS keyed by ``key``; rows are complete lines, flushed and synced."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.rows: dict[str, dict] = {}
        if self.path.exists():
            self._load()
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(",".join(COLUMNS) + "\n")

    def _load(self) -> None:
        text = self.path.read_text()
        lines = text.splitlines()
        header = ",".join(COLUMNS)
        body = lines[1:] if lines and lines[0] == header else lines  # a deleted header loses no rows
        kept, bad = [], []
        for k, line in enumerate(body):
            row = next(csv.DictReader(io.StringIO(line), fieldnames=COLUMNS), None)
            complete = line.strip() and (k < len(body) - 1 or text.endswith("\n"))
            ok = (row is not None and complete and None not in row.values() and None not in row
                  and row["key"] and row["status"] in STATUSES and row["key"] not in self.rows)
            if ok and row["status"] == "ok":
                try:
                    ok = all(math.isfinite(float(row[c])) for c in ("return", "peak"))
                except ValueError:
                    ok = False
            if ok:
                self.rows[row["key"]] = row
                kept.append(row)
            elif line.strip():
                bad.append(line)
        if bad:  # cut by an interruption, a duplicate, or garbage: kept aside, never silently used or lost
            side = self.path.with_name(self.path.stem + ".quarantine.csv")
            with side.open("a") as fh:
                fh.write("\n".join(bad) + "\n")
            warnings.warn(f"{len(bad)} malformed row(s) of {self.path} moved to {side}", stacklevel=2)
        if bad or body is lines:
            self._write_all(kept)

    def _write_all(self, rows: list[dict]) -> None:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(buf.getvalue())
        tmp.replace(self.path)

    def append(self, rows: list[dict]) -> list[dict]:
        """Append the rows whose key is new; returns them."""
        new = [r for r in rows if r["key"] not in self.rows]
        if not new:
            return []
        buf = io.StringIO()
        csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n").writerows(new)
        with self.path.open("a") as fh:
            fh.write(buf.getvalue())
            fh.flush()
            os.fsync(fh.fileno())
        for r in new:
            self.rows[r["key"]] = {k: str(v) for k, v in r.items()}
        return new


# ----- the sweep
@dataclass
class SweepResult:
    out: Path
    items: int
    evaluated: int  # in this call (the rest was already in the table)
    wall_s: float
    ray_start_s: float


def sweep(scene: str, schedules: str, draws: int, out: Path, address: str | None = None,
          num_cpus: int | None = None, chunk: int = 1, progress: bool = True,
          on_rows: Callable[[list[dict]], None] | None = None, randomized: bool = False,
          baseline: str | None = None) -> SweepResult:
    """Evaluate every schedule x draw as Ray tasks of ``chunk`` items; resume from out/results.csv. Differences
    are paired against ``baseline`` (config.resolve_baseline: one given must be in the set)."""
    from tqdm import tqdm

    from sim.config.scene import load_scene

    from .sb3 import warm_kernels

    t_start = time.perf_counter()
    out = Path(out)
    booms = load_scene(scene).booms
    digest = configuration_digest(scene)
    scheds = schedule_set(schedules, booms.length, booms.element_length)
    baseline = resolve_baseline(baseline, [s.name for s in scheds], "the schedules")
    items = work_items(scheds, draws, digest, randomized)
    table = ResultTable(out / "results.csv")
    mine = {it.key for it in items}
    foreign = [k for k in table.rows if k not in mine]
    if foreign:
        raise SceneError("--out", str(out), f"a new folder: its results.csv holds {len(foreign)} row(s) of another "
                         f"scene, randomization, schedule set or code version (e.g. {foreign[0]}); a sweep "
                         "resumes only the same configuration")
    todo = [it for it in items if it.key not in table.rows]
    evaluated, ray_start = 0, 0.0
    if todo:
        import ray

        warm_kernels(env_for(scene, todo[0].schedule, todo[0].randomized))  # workers load the numba cache
        t0 = time.perf_counter()
        started = start_ray(address, num_cpus)
        ray_start = time.perf_counter() - t0
        pending: dict = {}
        try:
            task = ray.remote(num_cpus=1, max_retries=3)(evaluate_items)
            chunks = [todo[i:i + chunk] for i in range(0, len(todo), chunk)]
            pending = {task.remote(scene, c): (c, 0) for c in chunks}
            with tqdm(total=len(items), initial=len(items) - len(todo), desc="sweep", unit="eval",
                      disable=not progress) as bar:
                while pending:
                    done, _ = ray.wait(list(pending), num_returns=1)
                    ref = done[0]
                    c, attempt = pending.pop(ref)
                    try:
                        rows = ray.get(ref)
                    except ray.exceptions.RayError:
                        if attempt >= 2:
                            raise
                        pending[task.remote(scene, c)] = (c, attempt + 1)  # beyond Ray's own retries
                        continue
                    new = table.append(rows)
                    evaluated += len(new)
                    bar.update(len(new))
                    if on_rows is not None:
                        on_rows(new)
        finally:
            for ref in pending:  # interrupted: stop what is still queued or running
                ray.cancel(ref, force=True)
            if started:
                ray.shutdown()
    write_summary(table, out, baseline)
    return SweepResult(out, len(items), evaluated, time.perf_counter() - t_start, ray_start)


def write_summary(table: ResultTable, out: Path, baseline: str = DEFAULT_BASELINE) -> list[dict]:
    """Per schedule over its draws: the worst-step peak's mean, sd, 95 % CI, CVaR 20 % and worst, the mean
    return, and the paired difference to ``baseline`` (when it is in the table) over the draws both finished;
    summary.csv, summary.md, results.parquet."""
    by: dict[str, dict[int, dict]] = {}
    for r in table.rows.values():
        by.setdefault(r["schedule"], {})[int(r["draw"])] = r
    base = {d: float(r["peak"]) for d, r in by.get(baseline, {}).items() if r["status"] == "ok"}
    rows = []
    for name, rs in by.items():
        ok = {d: r for d, r in rs.items() if r["status"] == "ok"}
        peaks = np.array([float(r["peak"]) for r in ok.values()])
        est = estimate(peaks)
        row = {"schedule": name, "draws": len(rs), "diverged": len(rs) - len(ok), "peak_mean": est.mean,
               "peak_sd": est.sd, "peak_lo": est.lo, "peak_hi": est.hi, "peak_cvar20": cvar(peaks),
               "peak_worst": float(peaks.max()) if len(peaks) else math.nan,
               "return_mean": float(np.mean([float(r["return"]) for r in ok.values()])) if ok else math.nan,
               "diff_mean": math.nan, "diff_lo": math.nan, "diff_hi": math.nan, "diff_text": ""}
        common = sorted(set(ok) & set(base))
        if name != baseline and len(common) >= 2:
            d = paired_difference([float(ok[k]["peak"]) for k in common], [base[k] for k in common])
            row |= {"diff_mean": d.mean, "diff_lo": d.lo, "diff_hi": d.hi,
                    "diff_text": d.difference_text(float(np.mean([base[k] for k in common])))}
        rows.append(row)
    rows.sort(key=lambda r: (r["diverged"] > 0, r["peak_mean"]))
    cols = list(rows[0]) if rows else ["schedule"]
    write_csv(out / "summary.csv", cols, [[r[c] for c in cols] for r in rows])
    table_md = markdown(["schedule", "draws", "diverged", "worst-step peak: mean +- sd [95 % CI]", "CVaR 20 %",
                         "worst", "return mean", f"vs {baseline} (paired)"],
                        [[r["schedule"], r["draws"], r["diverged"],
                          f"{r['peak_mean']:.3f} +- {r['peak_sd']:.3f} [{r['peak_lo']:.3f}, {r['peak_hi']:.3f}]",
                          f"{r['peak_cvar20']:.3f}", f"{r['peak_worst']:.3f}", f"{r['return_mean']:.3f}",
                          r["diff_text"]] for r in rows[:50]])
    lines = ["# Sweep summary", "", f"{len(table.rows)} evaluations of {len(rows)} schedules on the same imperfection "
             "draws, ranked by the mean worst-step peak |hub rate| (rad/s); differences to the baseline are paired "
             "over the draws, with their 95 % CI.", "", table_md]
    write_atomic(out / "summary.md", "\n".join(lines) + "\n")
    try:
        import pyarrow as pa
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq

        opts = pacsv.ConvertOptions(column_types={c: pa.string() for c in ("key", "schedule", "step_peaks",
                                                                         "releases", "status")})
        pq.write_table(pacsv.read_csv(table.path, convert_options=opts), out / "results.parquet")
    except ImportError:
        pass
    return rows
