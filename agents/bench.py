"""``python -m agents.bench sweep``: sweep throughput on Ray with 1 and 2 CPUs (evaluations and schedules per
minute) and its overhead against the same evaluations in one process; writes docs/sweep.md."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from sim.cliutil import Parser
from sim.config.scene import load_scene
from sim.tables import markdown, write_atomic

from .sweep import evaluate_items, schedule_set, sweep, work_items

DEFAULT_GRID = "grid:l1=0.15:0.35:3,l2=0.2:0.4:2,gap=0.6:1.2:2"


def bench_sweep(scene: str, schedules: str, draws: int, cpus: tuple[int, ...] = (1, 2)) -> tuple[list[dict], int, int]:
    """One in-process pass, then one Ray sweep per CPU count into a fresh folder (kernels cached first)."""
    booms = load_scene(scene).booms
    scheds = schedule_set(schedules, booms.length, booms.element_length)
    items = work_items(scheds, draws)
    evaluate_items(scene, items[:1])  # compile / load the kernels
    t0 = time.perf_counter()
    evaluate_items(scene, items)
    base = time.perf_counter() - t0
    rows = [{"mode": "one process, no Ray", "cpus": 1, "wall_s": base, "ray_start_s": 0.0}]
    for n in cpus:
        with tempfile.TemporaryDirectory() as tmp:
            r = sweep(scene, schedules, draws, Path(tmp), num_cpus=n, progress=False)
        rows.append({"mode": f"Ray, local, {n} CPU", "cpus": n, "wall_s": r.wall_s, "ray_start_s": r.ray_start_s})
    for r in rows:
        work = r["wall_s"] - r["ray_start_s"]
        r |= {"evals_per_min": 60 * len(items) / r["wall_s"], "schedules_per_min": 60 * len(scheds) / r["wall_s"],
              "evals_per_min_after_start": 60 * len(items) / work, "overhead_vs_one_process": work / base - 1.0}
    return rows, len(scheds), len(items)


def build_parser() -> Parser:
    p = Parser(prog="python -m agents.bench", description="Benchmarks of the agents layer.")
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("sweep", help="Ray sweep throughput on 1 and 2 CPUs against one process (docs/sweep.md)")
    s.add_argument("--scene", default="booms_rotatable_hub", help="bundled scene name or TOML path")
    s.add_argument("--schedules", default=DEFAULT_GRID, help="as for agents sweep")
    s.add_argument("--replicas", type=int, default=4, help="imperfection draws per schedule")
    s.add_argument("--out", type=Path, default=Path("out/bench/sweep.md"),
                   help="report written (docs/sweep.md: the committed one)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    rows, n_sched, n_items = bench_sweep(args.scene, args.schedules, args.replicas)
    lines = ["# Sweep throughput (Ray)", "",
             f"`python -m agents.bench sweep`: {n_sched} schedules x {args.replicas} imperfection draws = {n_items} "
             f"episode evaluations on `{args.scene}` (`{args.schedules}`). Wall time includes starting the local Ray "
             "instance; the overhead compares the time after start-up with the same evaluations in one process. It is "
             "mostly each worker's one-time start (importing sim, gymnasium and numba and loading the cached kernels, "
             "about 1-2 s per worker), so it shrinks as a sweep grows.", "",
             markdown(["mode", "CPUs", "wall [s]", "Ray start [s]", "evaluations / min", "schedules / min",
                       "evaluations / min after start", "overhead vs one process"],
                      [[r["mode"], r["cpus"], f"{r['wall_s']:.1f}", f"{r['ray_start_s']:.1f}",
                        f"{r['evals_per_min']:.1f}", f"{r['schedules_per_min']:.1f}",
                        f"{r['evals_per_min_after_start']:.1f}", f"{r['overhead_vs_one_process']:+.1%}"]
                       for r in rows])]
    text = "\n".join(lines) + "\n"
    print(text)
    write_atomic(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
