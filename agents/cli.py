"""``python -m agents {evaluate,optimize,train,sweep,tune,demo}``."""

from __future__ import annotations

import math
import os
import signal
import sys
from pathlib import Path

from deploy_env.env import MIN_CONTROL_INTERVAL
from deploy_env.observations import MAX_RATE_HISTORY
from sim.cliutil import Parser, check_unique
from sim.ensembles import check_workers
from sim.errors import SceneError
from sim.steppers import NAMES as STEPPERS

from .config import env_kwargs
from .evaluate import DEFAULT_AGENTS, evaluate
from .parallel import RayUnavailable
from .registry import AgentSpecError
from .sb3 import ALGORITHMS, TrainingError


def _print_table(out: Path) -> None:
    print((out / "report.md").read_text().split("![")[0].rstrip())
    print(f"\nwrote {out / 'report.md'}, {out / 'report.csv'}, {out / 'hub_rate.png'}, {out / 'tip_radius.png'}, "
          f"{out / 'schedules.png'}")


EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
DEMO_SCHEDULES = ("case_c", "case_a", "case_b", "paper", *(str(EXAMPLES / f) for f in (
    "best_schedule.toml", "ppo_open_loop.toml")))
DEMO_REPLICAS = 8
DEMO_AGENT_DRAWS = 3
DEMO_POLICY_DRAWS = 16
DEMO_CMAES_BUDGET = 18  # episodes of the short CMA-ES search in part 2: two generations of nine


def add_reference_model(parser, verb: str) -> None:
    """The --reference-model flag of the commands that train or search on an environment."""
    parser.add_argument("--reference-model", action="store_true",
                        help=f"{verb} on the converged reference model of --scene (rigid hub contact, hinge "
                             "dashpots; docs/convergence.md), as the learning benchmark and the shipped SAC policy do")


def reference_model(args) -> dict:
    """The env_kwargs the --reference-model flag adds: the scene's reference fields as overrides."""
    if not args.reference_model:
        return {}
    from sim.reports.convergence import reference_fields

    return {"scene_overrides": reference_fields(args.scene)}


def build_parser() -> Parser:
    p = Parser(prog="python -m agents", description="Schedules, optimizers and PPO agents for "
                                "stepwise deployment, and their evaluation.")
    sub = p.add_subparsers(dest="cmd", required=True)
    e = sub.add_parser("evaluate", help="evaluate agents on one environment; writes report.md/csv and figures")
    e.add_argument("--scene", default="booms_rotatable_hub", help="bundled scene name or TOML path")
    e.add_argument("--max-releases", type=int, default=None,
                   help="decisions per episode (default: a ppo or sac agent's training value, else the most "
                   "releases of any file: agent, at least 3)")
    e.add_argument("--delay-max", type=float, default=None,
                   help="longest delay before a release, s (default: a ppo or sac agent's training value, else 2.0)")
    e.add_argument("--agents", default=DEFAULT_AGENTS, help="comma-separated agents; also "
                   "one_shot, random, ppo (the shipped policy), ppo:DIR, sac (the shipped SAC policy), sac:DIR, "
                   "file:SCHEDULE.toml")
    e.add_argument("--episodes", "--replicas", type=int, default=8, dest="episodes",
                   help="episodes per agent, each one imperfection draw (the same draws for every agent)")
    e.add_argument("--baseline", help="agent the others are compared with, paired (default: case_c when it plays)")
    e.add_argument("--seed", type=int, default=0, help="episode k is imperfection draw replica_seed(seed, k) "
                   "and env seed seed + k: another seed, fresh draws")
    e.add_argument("--randomize", action="store_true", help="+-20 %% damping, friction, EI and hub inertia")
    e.add_argument("--cmaes-budget", type=int, default=40, help="evaluations if cmaes must optimize first")
    e.add_argument("--workers", type=int, help="processes for an agent's episodes (default: one per core)")
    e.add_argument("--stepper", choices=STEPPERS, help="the scene's run.stepper for every episode, e.g. verlet, "
                   "the reference (default: the scene's, auto)")
    e.add_argument("--out", type=Path, default=Path("out/eval"), help="folder for report.md, report.csv and figures")
    o = sub.add_parser("optimize", help="CMA-ES over open-loop schedules; writes the best as a schedule file")
    o.add_argument("--scene", default="booms_rotatable_hub", help="bundled scene name or TOML path")
    o.add_argument("--max-releases", type=int, default=3, help="decisions per episode")
    o.add_argument("--delay-max", type=float, default=2.0, help="longest delay before a release, s")
    o.add_argument("--budget", type=int, default=200, help="episode evaluations")
    o.add_argument("--seed", type=int, default=0, help="seed of CMA-ES")
    o.add_argument("--episodes", type=int, default=4, help="imperfection draws per generation, shared by its "
                   "candidates and new in every generation")
    o.add_argument("--objective", default="mean", choices=("mean", "cvar"),
                   help="mean of the episode losses, or their CVaR (mean of the worst 20 %%)")
    o.add_argument("--rescore", type=int, default=16, help="fresh draws the final schedule is re-scored on")
    o.add_argument("--randomize", action="store_true", help="+-20 %% damping, friction, EI and hub inertia")
    o.add_argument("--out", type=Path, default=Path("out/cmaes_schedule.toml"), help="schedule file written")
    o.add_argument("--start", type=Path, help="schedule file to start the search from (warm start)")
    o.add_argument("--sigma", type=float, default=0.5, help="initial step size in action units")
    add_reference_model(o, "search")
    t = sub.add_parser("train", help="train a PPO schedule policy (stable-baselines3)")
    t.add_argument("--scene", default="booms_rotatable_hub", help="bundled scene name or TOML path")
    t.add_argument("--max-releases", type=int, default=3, help="decisions per episode")
    t.add_argument("--delay-max", type=float, default=2.0, help="longest delay before a release, s")
    t.add_argument("--timesteps", type=int, default=12000, help="decisions to train on")
    t.add_argument("--out", type=Path, default=Path("runs/ppo"),
                   help="run folder: checkpoints, policy.npz, policy.json")
    t.add_argument("--resume", action="store_true", help="continue from the last checkpoint in --out")
    t.add_argument("--algorithm", default="ppo", choices=tuple(ALGORITHMS),
                   help="stable-baselines3 learner: ppo (on-policy) or sac (off-policy, replays every decision)")
    t.add_argument("--hyperparams", type=Path,
                   help="YAML of hyperparameters (default: agents/ppo.yaml or agents/sac.yaml)")
    add_reference_model(t, "train")
    t.add_argument("--rate-history", type=int, default=0,
                   help="also observe the hub rate at 5, 10, ..., 5N ms before each decision (0-64)")
    t.add_argument("--control-interval", type=float, metavar="SECONDS",
                   help="decide every SECONDS of simulated time whether to release now (at least 0.001, at most "
                        "--delay-max) instead of choosing each release's delay")
    t.add_argument("--randomize", action="store_true", help="train under +-20 %% parameter randomization")
    t.add_argument("--seed", type=int, default=0, help="seed of the training")
    t.add_argument("--residual-on", type=Path, metavar="SCHEDULE.toml",
                   help="learn a correction around this open-loop schedule instead of the whole action")
    t.add_argument("--residual-scale", type=float, default=0.3,
                   help="largest correction, in action units (with --residual-on)")
    sw = sub.add_parser("sweep", help="every schedule under N parameter draws as Ray tasks; resumable table")
    sw.add_argument("--scene", default="booms_rotatable_hub", help="bundled scene name or TOML path")
    sw.add_argument("--schedules", required=True, metavar="FILE_OR_GRID",
                    help="a schedule TOML (one, or many as [[schedules]]), a folder of them, names 'paper,case_c', "
                    "'t:len,...;t:len,...', or a grid 'grid:l1=0.1:0.4:4,l2=0.1:0.4:4,gap=0.4:1.6:4' (m, s)")
    sw.add_argument("--replicas", type=int, default=8, help="imperfection draws per schedule (the same for all)")
    sw.add_argument("--randomize", action="store_true", help="also +-20 %% damping, friction, EI, hub inertia")
    sw.add_argument("--baseline", help="schedule the others are compared with, paired (default: case_c when it "
                    "is in the set)")
    sw.add_argument("--address", help="join this Ray cluster (default: start a local instance)")
    sw.add_argument("--num-cpus", type=int, help="CPUs of the local instance (default: all)")
    sw.add_argument("--chunk", type=int, default=1, help="evaluations per Ray task")
    sw.add_argument("--out", type=Path, default=Path("out/sweep"), help="results.csv, summary.md/csv here")
    tu = sub.add_parser("tune", help="hyperparameter search with Ray Tune for a learner of the learning benchmark, "
                        "on its objective; writes the best as YAML and tune.md")
    from .learning import LEARNERS

    tu.add_argument("--learner", default="sac", choices=[x.name for x in LEARNERS],
                    help="the learning benchmark's learner to tune (docs/learning.md)")
    tu.add_argument("--scene", default=None, help="bundled scene name or TOML path instead of the benchmark's "
                    "reference model (for quick checks)")
    tu.add_argument("--max-releases", type=int, default=12, help="decisions per episode")
    tu.add_argument("--trials", type=int, default=8, help="configurations, the learner's own settings first")
    tu.add_argument("--episodes", type=int, default=250, help="simulated episodes each trial trains for")
    tu.add_argument("--draws", type=int, default=16, help="tuning draws every trial is scored on (the same for all)")
    tu.add_argument("--held-out", type=int, default=32,
                    help="held-out draws the best and the own settings are re-scored on, paired (0: none)")
    tu.add_argument("--address", help="join this Ray cluster (default: start a local instance)")
    tu.add_argument("--num-cpus", type=int, help="CPUs of the local instance (default: all)")
    tu.add_argument("--seed", type=int, default=0, help="seed of the search and of every trial's training")
    tu.add_argument("--out", type=Path, default=Path("runs/tune"), help="best_<learner>.yaml, trials.csv, tune.md")
    d = sub.add_parser("demo", help="the main job: the paper's schedules on ensembles, every agent once, "
                       "the shipped SAC policy against the best schedule")
    d.add_argument("--out", type=Path, default=Path("out"), help="the demo writes into OUT/demo")
    return p


def main(argv: list[str] | None = None) -> int:
    """Run a command; a user error (bad scene, schedule, agent spec, unreachable cluster) is one line on stderr
    and exit code 2."""
    args = build_parser().parse_args(argv)
    out = getattr(args, "out", None)
    existed = out is not None and Path(out).exists()
    try:
        return _run(args)
    except (SceneError, AgentSpecError, RayUnavailable, TrainingError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the first Ctrl-C is being honoured
        if out is not None and not existed and Path(out).is_dir() and not any(Path(out).iterdir()):
            Path(out).rmdir()
        print(f"interrupted: {INTERRUPTED.get(args.cmd, 'stopped')}".replace("OUT", str(out)), file=sys.stderr)
        return 130


INTERRUPTED = {  # what an interrupted command leaves, per command
    "evaluate": "no report written (it is written once every agent has played)",
    "train": "the checkpoints saved so far are in OUT/checkpoints; continue with --resume",
    "optimize": "no schedule written (it is written when the search ends)",
    "sweep": "the rows evaluated so far are in OUT/results.csv; the same command evaluates the rest",
    "tune": "no trials.csv or best_ppo.yaml written (they are written when the search ends)",
    "demo": "stopped after the parts printed above",
}


def _check_out(path: Path, is_file: bool = False) -> None:
    """Refuse an --out that cannot take the result before any work is done (SceneError naming --out)."""
    path = Path(path)
    if is_file and path.is_dir():
        raise SceneError("--out", str(path), "a file path (this is a folder)")
    if not is_file and path.exists() and not path.is_dir():
        raise SceneError("--out", str(path), "a folder (this is a file)")
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise SceneError("--out", str(path), f"a path under a writable folder ({parent} is not)")


POLICY_ENV_KEYS = ("rate_history", "scene_overrides", "control_interval")  # its observation, model, clock


def _environment_of(specs: list[str], scene: str) -> tuple[int, float, dict]:
    """Decisions per episode, longest delay and further environment arguments an evaluation of these agents
    defaults to: those of the first PPO policy among them (with its rate history, scene overrides and control
    interval), else the most releases of any schedule file (at least 3), 2 s and none."""
    from sim.config.schedule import load_schedule_file

    from .sb3 import SHIPPED_KINDS, policy_environment, policy_meta_path, shipped_policy

    for spec in specs:
        name, _, arg = spec.partition(":")
        if name in SHIPPED_KINDS:
            path = Path(arg) if arg else shipped_policy(Path(scene).stem, name)
            if not policy_meta_path(path).exists():
                raise AgentSpecError(f"{spec}: no policy.json in {path} (a folder `agents train` wrote)")
            kw = policy_environment(path)
            extra = {k: kw[k] for k in POLICY_ENV_KEYS if kw.get(k)}
            return int(kw["max_releases"]), float(kw["delay_max"]), extra
    files = [load_schedule_file(Path(a[5:])) for a in specs if a.startswith("file:")]
    return max([3, *(len(f.releases) for f in files)]), 2.0, {}


def _check_flags(args) -> None:
    """The environment's and the cluster's numbers, checked before any work (SceneError naming the flag): the
    environment would refuse them only once built, Ray would start with them."""
    counts = {"max_releases": "decisions per episode", "num_cpus": "CPUs", "chunk": "evaluations per task",
              "trials": "configurations"}
    for name, what in counts.items():
        v = getattr(args, name, None)
        if v is not None and v < 1:
            raise SceneError("--" + name.replace("_", "-"), v, f"an integer >= 1 ({what})")
    delay = getattr(args, "delay_max", None)
    if delay is not None and not (math.isfinite(delay) and 0.0 <= delay <= 1e3):
        raise SceneError("--delay-max", delay, "a delay in [0, 1000] s")
    history = getattr(args, "rate_history", None)
    if history is not None and not 0 <= history <= MAX_RATE_HISTORY:
        raise SceneError("--rate-history", history, f"an integer in [0, {MAX_RATE_HISTORY}] (hub-rate samples)")
    tick = getattr(args, "control_interval", None)
    if tick is not None:
        if not (math.isfinite(tick) and MIN_CONTROL_INTERVAL <= tick <= delay):  # train's --delay-max
            raise SceneError("--control-interval", tick, f"a time in [{MIN_CONTROL_INTERVAL:g}, --delay-max = "
                             f"{delay:g}] s")
        if getattr(args, "residual_on", None) is not None:
            raise SceneError("--control-interval", tick, "not with --residual-on (a residual corrects a schedule's "
                             "delays, which a ticking environment does not take)")


def _run(args) -> int:
    _check_flags(args)
    if hasattr(args, "out"):
        _check_out(args.out, is_file=args.cmd == "optimize")
    if args.cmd == "evaluate":
        specs = [a.strip() for a in args.agents.split(",") if a.strip()]
        if not specs:
            raise SceneError("--agents", args.agents, "at least one agent name (see --help)")
        check_unique("--agents", args.agents, specs, "agent")
        n_rel, delay_max, extra = _environment_of(specs, args.scene)
        n_rel = args.max_releases if args.max_releases is not None else n_rel
        delay_max = args.delay_max if args.delay_max is not None else delay_max
        kw = env_kwargs(args.scene, args.randomize, max_releases=n_rel, delay_max=delay_max, **extra)
        if args.stepper is not None:
            kw["stepper"] = args.stepper
        if isinstance(args.episodes, int) and args.episodes < 1:
            raise SceneError("--episodes", args.episodes, "an integer >= 1")
        if isinstance(args.seed, bool) or not 0 <= args.seed < 2**31:
            raise SceneError("--seed", args.seed, "an integer in [0, 2^31)")
        check_workers(args.workers, "--workers")
        evaluate(kw, specs, args.episodes, args.out, seed=args.seed,
                 cmaes_budget=args.cmaes_budget, baseline=args.baseline, workers=args.workers)
        _print_table(args.out)
    elif args.cmd == "optimize":
        from .optimize import optimize

        kw = env_kwargs(args.scene, args.randomize, max_releases=args.max_releases, delay_max=args.delay_max,
                        **reference_model(args))
        from sim.config.schedule import load_schedule_file

        start = load_schedule_file(args.start) if args.start else None
        res = optimize(kw, args.budget, args.seed, args.episodes, args.sigma, args.out, start=start,
                       kind=args.objective, rescore=args.rescore)
        print(f"{res.text()}\nreleases {res.schedule.releases}\nwrote {args.out}")
    elif args.cmd == "train":
        from .sb3 import load_hyperparams, train

        extra = {"rate_history": args.rate_history}
        if args.control_interval is not None:
            extra["control_interval"] = args.control_interval
        extra |= reference_model(args)
        kw = env_kwargs(args.scene, args.randomize, max_releases=args.max_releases, delay_max=args.delay_max,
                        **extra)
        residual = None
        if args.residual_on is not None:
            from sim.config.schedule import load_schedule_file

            from .residual import check_scale

            try:
                scale = check_scale(args.residual_scale)
            except ValueError as exc:
                raise SceneError("--residual-scale", args.residual_scale, "(0, 2] action units") from exc
            residual = (load_schedule_file(args.residual_on), scale)
        out = train(kw, args.timesteps, args.out, load_hyperparams(args.hyperparams, args.algorithm),
                    resume=args.resume, seed=args.seed, residual=residual, algorithm=args.algorithm)
        print(f"wrote {out / 'policy.npz'} (weights and normalization; evaluate with --agents "
              f"{args.algorithm}:{out})")
    elif args.cmd == "sweep":
        from .sweep import sweep

        if isinstance(args.replicas, int) and args.replicas < 1:
            raise SceneError("--replicas", args.replicas, "an integer >= 1")
        r = sweep(args.scene, args.schedules, args.replicas, args.out, args.address, args.num_cpus, args.chunk,
                  randomized=args.randomize, baseline=args.baseline)
        print((args.out / "summary.md").read_text().rstrip())
        print(f"{r.evaluated} evaluated now, {r.items - r.evaluated} already in {args.out / 'results.csv'}; "
              f"{r.wall_s:.1f} s; wrote {args.out / 'summary.md'}, summary.csv")
    elif args.cmd == "tune":
        from .learning import closed_loop_env
        from .tune import tune_learner

        for flag, v, low in (("--episodes", args.episodes, 1), ("--draws", args.draws, 2)):
            if v < low:
                raise SceneError(flag, v, f"an integer >= {low}")
        if args.held_out != 0 and args.held_out < 2:
            raise SceneError("--held-out", args.held_out, "0 (none) or an integer >= 2 (paired CIs)")
        kw = closed_loop_env(args.scene) | {"max_releases": args.max_releases}
        path = tune_learner(args.learner, kw, args.trials, args.episodes, args.draws, args.out, args.address,
                            args.num_cpus, seed=args.seed, held_out_draws=args.held_out)
        print((args.out / "tune.md").read_text().rstrip())
        print(f"wrote {path}, {args.out / 'trials.csv'} and {args.out / 'tune.md'}")
    elif args.cmd == "demo":
        from sim.compare import compare

        out = args.out / "demo"
        print(f"1/3: the paper's schedules and the shipped ones on {DEMO_REPLICAS} imperfection draws (ensembles)")
        cmp = compare("booms_rotatable_hub", list(DEMO_SCHEDULES), "case_c", DEMO_REPLICAS, progress=True)
        cmp.save(out / "compare")
        print((out / "compare" / "compare.md").read_text().split("![compare](compare.png)")[1].strip())
        print(f"\n2/3: every open-loop agent (the paper's, heuristics, CMA-ES) on the same {DEMO_AGENT_DRAWS} "
              "imperfection draws: a look at the agents, too few draws to rank them (rank schedules with "
              "`python -m sim compare`)")
        evaluate(env_kwargs("booms_rotatable_hub"), DEFAULT_AGENTS.split(","), DEMO_AGENT_DRAWS, out,
                 cmaes_budget=DEMO_CMAES_BUDGET)
        _print_table(out)
        from .sb3 import policy_environment, shipped_policy

        kw = policy_environment(shipped_policy("booms_rotatable_hub", "sac"))
        print(f"\n3/3: the shipped closed-loop SAC policy (seed 2 of the learning benchmark at 4000 episodes, "
              "docs/learning_sac4000.md) against the best open-loop schedule found (the best of an earlier SAC "
              "policy's decisions replayed open loop, polished by CMA-ES), that replay, episode 0's replay and "
              "the earlier best, paired on "
              f"{DEMO_POLICY_DRAWS} draws of imperfections and +-20 % parameters on the converged reference model "
              f"({kw['max_releases']} decisions, delays up to {kw['delay_max']} s)")
        best = f"file:{EXAMPLES / 'sac_best_polished.toml'}"
        evaluate(kw, [f"file:{EXAMPLES / f}" for f in ("ppo_open_loop.toml", "sac_open_loop.toml",
                                                       "sac_best_replay.toml")] + [best, "sac"],
                 DEMO_POLICY_DRAWS, out / "policy", baseline=best)
        _print_table(out / "policy")
        print(f"wrote {out / 'compare'}/compare.md (ensembles, CIs), {out}/report.md and {out}/policy/report.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
