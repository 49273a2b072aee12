"""Benchmarks of the agents layer.

``python -m agents.bench sweep``: sweep throughput on Ray with 1 and 2 CPUs (evaluations and schedules per minute)
and its overhead against the same evaluations in one process; writes docs/sweep.md.
``python -m agents.bench vec``: decisions per second of the vector environments PPO can train on (DummyVecEnv,
SubprocVecEnv, ThreadedVecEnv, BatchedVecEnv), measured side by side on the same seeds and actions, the share of a
decision spent in the simulator's kernels, and one environment on one core (the evaluation and the closed-loop
environments, explicit and long step); writes docs/vec_env.md.
``python -m agents.bench learning``: the learning benchmark (agents/learning_bench.py); writes docs/learning.md."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from deploy_env.bench import GOAL_DECISIONS_PER_S
from sim.cliutil import Parser
from sim.config.scene import load_scene
from sim.reports.machine import machine
from sim.tables import markdown, write_atomic

from .config import env_kwargs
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


def _vec_classes() -> dict:
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from .vec_env import BatchedVecEnv, ThreadedVecEnv

    return {"DummyVecEnv": DummyVecEnv, "SubprocVecEnv": SubprocVecEnv, "ThreadedVecEnv": ThreadedVecEnv,
            "BatchedVecEnv": BatchedVecEnv}


def _vec_rate(cls, kw: dict, n_envs: int, steps: int, seed: int) -> float:
    """Decisions per second of ``steps`` vector steps (each n_envs decisions) after a warm-up step."""
    from stable_baselines3.common.env_util import make_vec_env

    from deploy_env import MAKE_ID
    from deploy_env.bench import vector_rate

    venv = make_vec_env(MAKE_ID, n_envs=n_envs, seed=seed, env_kwargs=kw, vec_env_cls=cls)
    venv.reset()
    rate = vector_rate(venv.step, n_envs, steps, seed)
    venv.close()
    return rate


def kernel_share(kw: dict, decisions: int, seed: int) -> float:
    """Fraction of a decision's wall time spent inside the stepping kernel (one environment, one thread)."""
    import numpy as np

    from deploy_env import StepwiseDeploymentEnv

    env = StepwiseDeploymentEnv(**kw)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    kernel = 0.0
    t0 = time.perf_counter()
    for _ in range(decisions):
        _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        if term or trunc:
            kernel += env.sim.wall_time
            env.reset()
    kernel += env.sim.wall_time
    return kernel / (time.perf_counter() - t0)


def bench_vec(kw: dict, n_envs: int, steps: int, rounds: int, seed: int = 0) -> list[dict]:
    """Decisions per second of each vector environment, best of ``rounds`` interleaved rounds."""
    from tqdm import tqdm

    classes = _vec_classes()
    best = dict.fromkeys(classes, 0.0)
    with tqdm(total=rounds * len(classes), desc="vector envs", leave=False) as bar:
        for _ in range(rounds):
            for name, cls in classes.items():
                best[name] = max(best[name], _vec_rate(cls, kw, n_envs, steps, seed))
                bar.update()
    cores = min(n_envs, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
    return [{"vec_env": name, "envs": n_envs, "decisions_per_s": r, "per_core": r / (1 if name == "DummyVecEnv"
             else cores), "vs_subproc": r / best["SubprocVecEnv"]} for name, r in best.items()]


def env_variants() -> list[tuple[str, str, dict]]:
    """(environment, stepping, arguments) of the single-environment rows: agents.config.EVAL_ENV and the 12-decision
    closed-loop environment, each on its scene as shipped (stepper auto) and on the converged reference (rigid hub
    contact, hinge dashpots) with the explicit step and with the long step."""
    from sim.reports.convergence import reference_scene

    envs = (("EVAL_ENV (3 decisions)", env_kwargs()),
            ("closed loop (12 decisions, +-20 %)", env_kwargs(None, True, max_releases=12, delay_max=0.25)))
    out = []
    for name, kw in envs:
        ref = reference_scene(kw["scene"])
        out += [(name, "scene as shipped, auto", {**kw, "stepper": "auto"}),
                (name, "reference, verlet_lanes", {**kw, "scene": ref, "stepper": "verlet_lanes"}),
                (name, "reference, implicit_axial", {**kw, "scene": ref, "stepper": "implicit_axial"})]
    return out


def bench_single(episodes: int, seed: int = 0) -> list[dict]:
    """Decisions per second of one environment in one thread (one core) over ``episodes`` whole episodes of random
    actions, for each of env_variants(), one after another."""
    from tqdm import tqdm

    from deploy_env.bench import bench

    rows = []
    for name, stepping, kw in tqdm(env_variants(), desc="environments", leave=False):
        kw = dict(kw)
        got = bench(kw.pop("scene"), episodes, kw.pop("stepper"), seed, **kw)
        rows.append({"env": name, "stepping": stepping, "stepper": got["stepper"], "decisions": got["decisions"],
                     "decisions_per_s": got["decisions_per_s"], "sim_s_per_wall_s": got["sim_s_per_wall_s"]})
    return rows


def build_parser() -> Parser:
    p = Parser(prog="python -m agents.bench", description="Benchmarks of the agents layer.")
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("sweep", help="Ray sweep throughput on 1 and 2 CPUs against one process (docs/sweep.md)")
    s.add_argument("--scene", default="booms_rotatable_hub", help="bundled scene name or TOML path")
    s.add_argument("--schedules", default=DEFAULT_GRID, help="as for agents sweep")
    s.add_argument("--replicas", type=int, default=4, help="imperfection draws per schedule")
    s.add_argument("--out", type=Path, default=Path("out/bench/sweep.md"),
                   help="report written (docs/sweep.md: the committed one)")
    v = sub.add_parser("vec", help="vector environments side by side (docs/vec_env.md)")
    v.add_argument("--envs", type=int, default=2, help="environments per vector")
    v.add_argument("--steps", type=int, default=12, help="vector steps per timing")
    v.add_argument("--rounds", type=int, default=2, help="interleaved rounds (best kept)")
    v.add_argument("--max-releases", type=int, default=12, help="decisions per episode")
    v.add_argument("--delay-max", type=float, default=0.25, help="longest delay before a release, s")
    v.add_argument("--episodes", type=int, default=4, help="episodes per single-environment row")
    v.add_argument("--out", type=Path, default=Path("out/bench/vec_env.md"),
                   help="report written (docs/vec_env.md: the committed one)")
    lb = sub.add_parser("learning", help="learners from scratch and residual, scored at fixed episode budgets on "
                        "common held-out draws against the best open-loop schedule (docs/learning.md)")
    from .learning import LEARNERS

    lb.add_argument("--learners", default=",".join(x.name for x in LEARNERS),
                    help="comma-separated, among the learners of agents/learning.py")
    lb.add_argument("--seeds", default="0,1,2", help="training seeds, comma-separated")
    lb.add_argument("--budgets", default="250,500,1000,2000,4000",
                    help="simulated episodes at which each run is snapshotted and scored, increasing")
    lb.add_argument("--draws", type=int, default=32, help="held-out draws every snapshot is scored on")
    lb.add_argument("--confirm", type=int, default=128,
                    help="fresh draws on which the closed-loop run with the best tail is confirmed (0: none)")
    lb.add_argument("--scene", default=None,
                    help="bundled scene name or TOML path instead of the reference scene (for quick checks)")
    lb.add_argument("--settle-time", type=float, default=2.0, help="simulated time after the last release, s")
    lb.add_argument("--workers", type=int, default=None, help="processes (default: one per core)")
    lb.add_argument("--out", type=Path, default=Path("out/bench/learning"),
                    help="folder of the runs, scores and report (docs/learning.md: the committed one)")
    lb.add_argument("--baselines", default=None,
                    help="comma-separated open-loop schedule files; every difference is paired with the best of "
                    "them on the held-out draws (default: the best ones found, agents.learning.OPEN_LOOP_BEST)")
    lb.add_argument("--report", default="learning",
                    help="file name of the report without suffix (NAME.md, .csv, .png in --out)")
    return p


def baseline_files(text: str, parser: Parser) -> tuple[Path, ...]:
    """The --baselines schedule files: each one loads, and their file names differ (the report names them so)."""
    from sim.config.schedule import load_schedule_file
    from sim.errors import SceneError

    files = tuple(Path(x.strip()) for x in str(text).split(",") if x.strip())
    if not files:
        parser.error(f"--baselines = {text!r}: a comma-separated list of schedule files")
    if len({f.name for f in files}) != len(files):
        parser.error(f"--baselines = {text!r}: file names must differ")
    for f in files:
        try:
            load_schedule_file(f)
        except (SceneError, OSError, ValueError) as exc:
            parser.error(f"--baselines {f}: {exc}")
    return files


def main_learning(args, parser: Parser) -> int:
    from .learning import OPEN_LOOP_BEST, closed_loop_env
    from .learning_bench import benchmark, learner_names, parse_list

    try:
        learners = parse_list(args.learners, "learners", learner_names())
        seeds = parse_list(args.seeds, "seeds")
        budgets = parse_list(args.budgets, "budgets")
    except ValueError as exc:
        parser.error(str(exc))
    if args.draws < 2:
        parser.error(f"--draws = {args.draws}: an integer >= 2 (paired CIs need two draws)")
    if args.confirm != 0 and args.confirm < 2:
        parser.error(f"--confirm = {args.confirm}: 0 (none) or an integer >= 2")
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers = {args.workers}: an integer >= 1")
    if not 0.0 <= args.settle_time <= 60.0:
        parser.error(f"--settle-time = {args.settle_time}: a time in [0, 60] s")
    if not args.report.replace("_", "").replace("-", "").isalnum():
        parser.error(f"--report = {args.report!r}: a file name of letters, digits, '_' and '-'")
    from sim.errors import SceneError

    try:
        env_kw = closed_loop_env(args.scene) | {"settle_time": args.settle_time}
    except (SceneError, OSError) as exc:
        parser.error(f"--scene {args.scene}: {exc}")
    baselines = OPEN_LOOP_BEST if args.baselines is None else baseline_files(args.baselines, parser)
    print(benchmark(args.out, learners, seeds, budgets, args.draws, args.workers, env_kw,
                    confirm_draws=args.confirm, report=args.report, baselines=baselines))
    print("wrote " + ", ".join(str(args.out / f"{args.report}.{x}") for x in ("md", "csv", "png")))
    return 0


def main_vec(args, parser: Parser) -> int:
    for name in ("envs", "steps", "rounds", "max_releases", "episodes"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} = {getattr(args, name)}: an integer >= 1")
    if not 0.0 < args.delay_max < 1e3:
        parser.error(f"--delay-max = {args.delay_max}: a delay in (0, 1000) s")
    kw = env_kwargs(None, True, max_releases=args.max_releases, delay_max=args.delay_max)
    share = kernel_share(kw, 2 * args.max_releases, 0)
    rows = bench_vec(kw, args.envs, args.steps, args.rounds)
    single = bench_single(args.episodes)
    lines = ["# Vector environments", "", f"Measured on {machine()}.", "",
             f"`python -m agents.bench vec`: {args.envs} environments of `{kw['scene']}` (full six-boom model, "
             f"imperfections and +-20 % randomization, {args.max_releases} decisions per episode, delays up to "
             f"{args.delay_max} s), random actions, {args.steps} vector steps per timing, best of {args.rounds} "
             "interleaved rounds; the four classes run the same seeds and actions. Per core divides by the cores "
             "the class uses (DummyVecEnv one, the others one per environment up to the cores present). "
             "BatchedVecEnv advances its environments' simulators together: whenever a core is free it runs the "
             "segments waiting (its share of them) in one lane-kernel call (sim/batch.py).", "",
             markdown(["vector env", "envs", "decisions / s", "per core", "vs SubprocVecEnv"],
                      [[r["vec_env"], r["envs"], f"{r['decisions_per_s']:.2f}", f"{r['per_core']:.2f}",
                        f"{r['vs_subproc']:.2f}x"] for r in rows]), "",
             f"Share of a decision's wall time inside the stepping kernel (one environment): {share:.1%}. The rest "
             "(building the episode's scene and simulator at reset, recording samples, the observation) is what a "
             "vector environment could still save by batching; the kernel time itself is the same for every class "
             "(BatchedVecEnv runs each simulator's segment through the same compiled kernel, so its results are "
             "DummyVecEnv's bit for bit), so no vector environment can beat SubprocVecEnv per core by more than "
             f"1 / kernel share = {1 / share:.2f}x. Stepping many environments inside one SIMD kernel (lanes across "
             "environments as well as booms) adds nothing measurable: the lane kernel already fills the vector "
             "units across booms and particles (docs/speed.md).", "",
             "## One environment on one core", "",
             f"`StepwiseDeploymentEnv` alone in one thread, {args.episodes} whole episodes of random actions per row, "
             "rows one after another: `agents.config.EVAL_ENV` (the evaluation environment: three decisions, delays "
             "up to 2 s, 2 s to settle) and the closed-loop environment above, each on its scene as shipped and on "
             "the converged reference (docs/convergence.md: rigid hub contact, hinge dashpots) with the explicit "
             f"step and with the long step (docs/long_step.md). The goal is {GOAL_DECISIONS_PER_S:g} decisions per "
             "second per core.", "",
             markdown(["environment", "stepping", "stepper", "decisions", "decisions / s (one core)",
                       "simulated s / wall s", f"goal {GOAL_DECISIONS_PER_S:g} / s"],
                      [[r["env"], r["stepping"], r["stepper"], r["decisions"], f"{r['decisions_per_s']:.2f}",
                        f"{r['sim_s_per_wall_s']:.2f}", "met" if r["decisions_per_s"] >= GOAL_DECISIONS_PER_S
                        else "not met"] for r in single])]
    text = "\n".join(lines) + "\n"
    print(text)
    write_atomic(args.out, text)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.cmd == "vec":
        return main_vec(args, parser)
    if args.cmd == "learning":
        return main_learning(args, parser)
    if args.replicas < 1:
        parser.error(f"--replicas = {args.replicas}: an integer >= 1")
    rows, n_sched, n_items = bench_sweep(args.scene, args.schedules, args.replicas)
    lines = ["# Sweep throughput (Ray)", "", f"Measured on {machine()}.", "",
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
