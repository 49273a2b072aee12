"""One evaluation loop for every agent: episode metrics, a report (markdown + CSV) and figures."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from deploy_env import StepwiseDeploymentEnv
from sim.ensembles import check_workers, default_workers, parallel_map
from sim.model.imperfections import replica_seed
from sim.results import Results
from sim.stats import cvar, estimate, paired_cvar_difference, paired_difference
from sim.tables import markdown, write_atomic, write_csv

from . import registry
from .base import Agent, EnvFacts
from .config import resolve_baseline
from .registry import Context, make

DEFAULT_AGENTS = "paper,case_a,case_b,case_c,equal,front_loaded,settle_then_release,zv_shaper,cmaes"


@dataclass
class Episode:
    ret: float
    step_peaks: list[float]
    rms: float
    deploy_time: float
    final_angle: float
    results: Results | None = None

    @property
    def peak(self) -> float:
        return max(self.step_peaks) if self.step_peaks else 0.0


@dataclass
class AgentReport:
    name: str
    episodes: list[Episode] = field(default_factory=list)

    def stat(self, attr: str, how: str) -> float:
        vals = [getattr(e, attr) for e in self.episodes]
        return float({"mean": np.mean, "max": np.max, "min": np.min}[how](vals))


def make_agent(spec: str, env, facts: EnvFacts, work_dir: Path, seed: int = 0, cmaes_budget: int = 40,
               env_kwargs: dict | None = None) -> Agent:
    """An agent from its spec through the registry (agents/registry.py): a named or hand-made schedule, a
    heuristic, ``cmaes``, ``ppo`` / ``ppo:DIR`` or ``file:PATH``."""
    ctx = Context(facts, env.unwrapped.scene, Path(work_dir), seed, cmaes_budget, dict(env_kwargs or {}))
    return make(spec, ctx)


def run_episode(env, agent: Agent, seed: int, imperfection_seed: int | None = None) -> Episode:
    """One episode from env seed ``seed`` (and imperfection draw ``imperfection_seed``, default: from the seed)."""
    obs, _ = env.reset(seed=seed, options=None if imperfection_seed is None else
                       {"imperfection_seed": int(imperfection_seed)})
    total, done = 0.0, False
    while not done:
        action, _ = agent.predict(obs, deterministic=True)
        obs, r, term, trunc, info = env.step(action)
        total += r
        done = term or trunc
    sim = env.unwrapped.sim
    res = sim.results()
    return Episode(total, res.step_peaks().tolist(), float(np.sqrt(np.mean(res.hub_rate**2))),
                   float(sim.releases[-1].time) if sim.releases else 0.0, float(res.hub_angle[-1]), res)


def _episode_task(env_kwargs: dict, agent: Agent, seed: int, imperfection_seed: int) -> Episode:
    """One episode in a fresh environment (a worker's task): every agent resets its own state at an episode's
    first decision, so this equals the episode played in a long-lived environment."""
    return run_episode(StepwiseDeploymentEnv(**env_kwargs), agent, seed, imperfection_seed)


def report_name(spec: str) -> str:
    """The name an agent's rows carry in a report (and a baseline is given by): a file:, ppo: or sac: spec whole, else
    the agent's name without its argument."""
    return spec if spec.startswith(("file:", "ppo:", "sac:")) else spec.split(":")[0]


def evaluate(env_kwargs: dict, agent_specs: list[str], episodes: int = 1, out: Path = Path("out/eval"),
             seed: int = 0, progress: bool = True, cmaes_budget: int = 40,
             baseline: str | None = None, workers: int | None = None) -> list[AgentReport]:
    """Every agent on the same episodes: episode k has env seed seed + k and imperfection draw
    ``replica_seed(seed, k)``, the draw of replica k of ``sim run SCENE --replicas K --seed seed`` (the same
    booms for every agent and in both tools); writes report.md (with CIs and paired differences to ``baseline``
    when there are two episodes or more), report.csv, statistics.csv and figures. An agent's episodes run on
    ``workers`` processes (default: one per core), with the same results as on one."""
    check_workers(workers)
    for spec in agent_specs:
        registry.check(spec)
    baseline = resolve_baseline(baseline, [report_name(s) for s in agent_specs], "the agents")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = StepwiseDeploymentEnv(**env_kwargs)
    facts = EnvFacts.of(env)
    workers = workers or default_workers(episodes)
    reports = []
    for spec in tqdm(agent_specs, desc="agents", disable=not progress, leave=False):
        agent = make_agent(spec, env, facts, out, seed, cmaes_budget, env_kwargs)
        rep = AgentReport(report_name(spec))
        tasks = [(env_kwargs, agent, seed + k, replica_seed(seed, k)) for k in range(episodes)]
        rep.episodes = parallel_map(_episode_task, tasks, workers, rep.name if progress else None)
        reports.append(rep)
    write_report(reports, env_kwargs, episodes, out, baseline, seed)
    plot_report(reports, out)
    write_played(reports, out / "played")
    return reports


def write_played(reports: list[AgentReport], folder: Path) -> list[Path]:
    """Each agent's decisions in its first episode as a schedule file (``played/<agent>.toml``): replayed open
    loop (``file:``) on the same draws, it tells what a closed-loop agent gains by reacting."""
    from .schedules import played_schedule, write_schedule_file

    paths = []
    for r in reports:
        res = r.episodes[0].results
        if res is None or not res.releases:
            continue
        slug = re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(r.name.split(":", 1)[-1]).stem if ":" in r.name else r.name)
        sched = played_schedule(res.releases, f"played_{slug}")
        paths.append(write_schedule_file(folder / f"{slug}.toml", sched,
                                         f"The decisions agent {r.name} made in its first episode, as applied."))
    return paths


def statistics(reports: list[AgentReport], baseline: str) -> list[dict]:
    """Per agent: the worst-step peak's mean, sd, 95 % CI and CVaR 20 % over the episodes, and its paired
    differences (mean, and CVaR with a paired bootstrap CI) to the baseline agent (None when the baseline is
    absent or is this agent)."""
    base = next((r for r in reports if r.name == baseline), None)
    base_worst = np.array([e.peak for e in base.episodes]) if base is not None else None
    base_mean = float(base_worst.mean()) if base is not None else float("nan")
    base_cvar = cvar(base_worst, 0.2) if base is not None else float("nan")
    rows = []
    for r in reports:
        worst = np.array([e.peak for e in r.episodes])
        diff = cvar_diff = None
        if base is not None and r is not base and len(base_worst) == len(worst):
            diff = paired_difference(worst, base_worst)
            cvar_diff = paired_cvar_difference(worst, base_worst, 0.2)
        rows.append({"agent": r.name, "worst": estimate(worst), "cvar20": cvar(worst, 0.2), "diff": diff,
                     "cvar_diff": cvar_diff, "base_mean": base_mean, "base_cvar": base_cvar})
    return sorted(rows, key=lambda x: x["worst"].mean)


BASE_COLUMNS = ("agent", "episodes", "return_mean", "return_worst", "peak_mean", "peak_worst")
TAIL_COLUMNS = ("peak_per_step", "rms_hub_rate", "deployment_time_s", "final_hub_angle_rad")


def columns(n_steps: int) -> tuple[str, ...]:
    """report.csv's columns for schedules of up to n_steps release steps."""
    return (*BASE_COLUMNS, *(f"peak_step_{i + 1}" for i in range(n_steps)), *TAIL_COLUMNS)


def _row(rep: AgentReport, n_steps: int) -> dict:
    steps = [[e.step_peaks[i] if i < len(e.step_peaks) else 0.0 for e in rep.episodes] for i in range(n_steps)]
    return {"agent": rep.name, "episodes": len(rep.episodes), "return_mean": rep.stat("ret", "mean"),
            "return_worst": rep.stat("ret", "min"), "peak_mean": rep.stat("peak", "mean"),
            "peak_worst": rep.stat("peak", "max"),
            **{f"peak_step_{i + 1}": float(np.mean(steps[i])) for i in range(n_steps)},
            "peak_per_step": " ".join(f"{p:.2f}" for p in rep.episodes[0].step_peaks),  # every step, episode 1
            "rms_hub_rate": rep.stat("rms", "mean"), "deployment_time_s": rep.stat("deploy_time", "mean"),
            "final_hub_angle_rad": rep.stat("final_angle", "mean")}


def decision_spread(rep: AgentReport) -> tuple[float, float, float]:
    """(mean number of releases, sd of the k-th release's time s, sd of its length m) across the episodes, the
    sds averaged over k (releases that at least two episodes have). An open-loop schedule makes the same
    decisions in every draw (0, 0); a closed-loop policy that reacts to what it observes does not."""
    rels = [e.results.releases if e.results is not None else [] for e in rep.episodes]
    n = max((len(r) for r in rels), default=0)
    sd_t, sd_l = [], []
    for k in range(n):
        t = [r[k].time for r in rels if len(r) > k]
        ln = [r[k].applied_length for r in rels if len(r) > k]
        if len(t) >= 2:
            sd_t.append(float(np.std(t, ddof=1)))
            sd_l.append(float(np.std(ln, ddof=1)))
    count = float(np.mean([len(r) for r in rels])) if rels else 0.0
    return count, float(np.mean(sd_t)) if sd_t else 0.0, float(np.mean(sd_l)) if sd_l else 0.0


def _statistics_section(reports: list[AgentReport], baseline: str, out: Path) -> list[str]:
    stats = statistics(reports, baseline)
    write_csv(out / "statistics.csv", ["agent", "episodes", "worst_mean", "worst_sd", "worst_ci_lo", "worst_ci_hi",
                                       "worst_cvar20", "diff_mean", "diff_ci_lo", "diff_ci_hi", "cvar_diff",
                                       "cvar_diff_ci_lo", "cvar_diff_ci_hi"],
              [[x["agent"], x["worst"].n, x["worst"].mean, x["worst"].sd, x["worst"].lo, x["worst"].hi, x["cvar20"],
                *((x["diff"].mean, x["diff"].lo, x["diff"].hi) if x["diff"] else (0.0, 0.0, 0.0)),
                *((x["cvar_diff"].mean, x["cvar_diff"].lo, x["cvar_diff"].hi) if x["cvar_diff"] else (0.0, 0.0, 0.0))]
               for x in stats])

    def diff_text(x, key="diff", reference="base_mean"):
        if x[key] is None:
            return "baseline" if x["agent"] == baseline else ""
        return x[key].difference_text(x[reference])

    table = markdown(["agent", "worst-step peak [rad/s] mean +- sd [95 % CI]", "CVaR 20 % [rad/s]",
                      f"paired difference to {baseline} [rad/s]", "paired CVaR difference [rad/s]"],
                     [[x["agent"], x["worst"].text(".2f"), f"{x['cvar20']:.2f}", diff_text(x),
                       diff_text(x, "cvar_diff", "base_cvar")] for x in stats])
    n_steps = max(len(e.step_peaks) for r in reports for e in r.episodes)
    per_step = markdown(["agent", *(f"step {k + 1}" for k in range(n_steps))],
                        [[r.name, *(_step_estimate(r, k) for k in range(n_steps))] for r in reports])
    spreads = [(r.name, *decision_spread(r)) for r in reports]
    spread = markdown(["agent", "releases (mean)", "sd of a release's time [ms]", "sd of its length [mm]"],
                      [[name, f"{c:.1f}", f"{1e3 * t:.1f}", f"{1e3 * ln:.1f}"] for name, c, t, ln in spreads])
    return ["", f"## Statistics over the {len(reports[0].episodes)} episodes", "",
            "Each episode is one imperfection draw of the scene, the same draws for every agent, so the differences "
            "are paired. A difference is significant when its 95 % CI excludes zero (Student t for the mean, a paired "
            "bootstrap for the CVaR, the mean of the worst 20 %).", "", table, "",
            "Peak |hub rate| of each step, mean [95 % CI] over the episodes that have that step (rad/s):", "",
            per_step, "",
            "Decisions across the episodes: an open-loop schedule makes the same ones in every draw (spread 0); a "
            "policy that reacts to what it observes varies them (sd of the k-th release's time and length over the "
            "episodes, averaged over k):", "", spread]


def _step_estimate(rep: AgentReport, k: int) -> str:
    vals = [e.step_peaks[k] for e in rep.episodes if k < len(e.step_peaks)]
    if not vals:
        return ""
    e = estimate(vals)
    return f"{e.mean:.2f} [{e.lo:.2f}, {e.hi:.2f}]"


def write_report(reports: list[AgentReport], env_kwargs: dict, episodes: int, out: Path,
                 baseline: str = "case_c", seed: int = 0) -> None:
    n = max(len(e.step_peaks) for r in reports for e in r.episodes)
    rows = [_row(r, n) for r in reports]
    cols = columns(n)
    write_csv(out / "report.csv", cols, [[row[c] for c in cols] for row in rows])
    write_csv(out / "episodes.csv", ["agent", "episode", "imperfection_seed", "worst_peak", "return", "deploy_time_s"],
              [[r.name, k, replica_seed(seed, k), e.peak, e.ret, e.deploy_time] for r in reports
               for k, e in enumerate(r.episodes)])
    head = ["agent", "return (mean)", "return (worst)", "peak (mean)", "peak (worst)",
            *(f"step {i + 1}" for i in range(n)), "rms rate", "deploy time [s]", "final angle [rad]"]
    table = [[r["agent"], f"{r['return_mean']:.3f}", f"{r['return_worst']:.3f}", f"{r['peak_mean']:.2f}",
              f"{r['peak_worst']:.2f}", *(f"{r[f'peak_step_{i + 1}']:.2f}" for i in range(n)),
              f"{r['rms_hub_rate']:.2f}", f"{r['deployment_time_s']:.2f}", f"{r['final_hub_angle_rad']:.2f}"]
             for r in rows]
    stepper = env_kwargs.get("stepper", "auto")
    stepper_flag = "" if stepper == "auto" else f" --stepper {stepper}"
    lines = [f"# Evaluation on `{env_kwargs['scene']}`", "",
             f"Environment: {', '.join(f'{k}={v}' for k, v in env_kwargs.items() if k != 'scene')}; "
             f"{episodes} episode(s) per agent" + (" with parameter randomization" if "randomize" in env_kwargs
                                                   else "") + ". Peaks are |hub rate| in rad/s.", "",
             f"Draws: episode k is imperfection draw `replica_seed({seed}, k)`, replica k of `python -m sim run "
             f"{env_kwargs['scene']}{stepper_flag} --replicas {episodes} --seed {seed}`: the same booms in both "
             "tools, and the "
             "same per-step peaks for the same schedule, except that an episode ends `settle_time` after the last "
             "release where `sim run` ends at the scene's `run.t_end` (the last step's window differs when "
             "they differ).", "",
             markdown(head, table)]
    if episodes >= 2:
        lines += _statistics_section(reports, baseline, out)
    lines += ["", "![hub rate](hub_rate.png)", "", "![tip radius](tip_radius.png)", "", "![schedules](schedules.png)",
              ""]
    write_atomic(out / "report.md", "\n".join(lines))


def plot_report(reports: list[AgentReport], out: Path) -> None:
    """Hub rate (cf. Fig. 21), mean tip radius and the schedule of every agent's first episode, one small panel
    per agent (sim.viz.plots.small_multiples)."""
    from sim.viz.plots import small_multiples

    res = [(r.name, r.episodes[0].results) for r in reports]
    marks = [[rep.time for rep in x.releases] for _, x in res]
    small_multiples([(n, x.t, x.hub_rate) for n, x in res], "hub rate [rad/s]",
                    "hub angular rate by agent, first episode (cf. Fig. 21)", out / "hub_rate.png", marks=marks)
    small_multiples([(n, x.t, x.tip_radius.mean(axis=1)) for n, x in res], "mean tip radius [m]",
                    "mean tip radius by agent, first episode", out / "tip_radius.png", marks=marks)

    def staircase(x):
        t = np.array([0.0] + [rep.time for rep in x.releases] + [float(x.t[-1])])
        cum = np.concatenate([[0.0], np.cumsum([rep.applied_length for rep in x.releases])])
        return t, np.append(cum, cum[-1])

    small_multiples([(n, *staircase(x)) for n, x in res], "released length [m]", "schedules as applied",
                    out / "schedules.png", step=True)
