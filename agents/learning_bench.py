"""The learning benchmark (``python -m agents.bench learning``): every learner of agents/learning.py, several
training seeds each, scored at fixed budgets of simulated episodes on the same held-out draws against the best
open-loop schedule; writes learning.md, learning.csv and learning.png.

Runs are cached in ``OUT/runs/<learner>/seed_<s>/`` (result.json and the exported policies) and their scores in
``scores.json`` beside them, so an interrupted benchmark resumes where it stopped and a report can be rewritten
without training again.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from deploy_env import StepwiseDeploymentEnv
from sim.config.schedule import load_schedule_file
from sim.ensembles import default_workers, parallel_map
from sim.stats import Estimate, cvar, estimate, paired_cvar_difference, paired_difference
from sim.tables import markdown, save_figure, write_atomic, write_csv

from .base import Agent, EnvFacts
from .evaluate import run_episode
from .learning import BY_NAME, CONFIRM_SEED, HELD_OUT_SEED, LEARNERS, OPEN_LOOP_BEST, held_out, run_job, snapshot_agent
from .schedules import ScheduleAgent, played_schedule

GOAL_WITHIN = 0.05  # goal 1: the upper end of the paired CI below +5 % of the best schedule's mean
GOAL_TAIL_DRAWS = 128  # goal 2 is judged on at least this many held-out draws
GOAL_REPLAY_LOSS = 0.5  # goal 3: replaying one episode's decisions open loop keeps at most half of the gain
REPLAYS = 8  # the confirmation replays its first REPLAYS episodes' decisions, each on every draw: the share kept
# depends on which episode is replayed, so goal 3 is judged there on the mean share over them


def score_episode(env_kw: dict, agent: Agent, seed: int, draw: int) -> tuple[float, list[list[float]]]:
    """Worst-step peak |hub rate| (rad/s) of one held-out episode and its releases as applied (time s, length m)."""
    ep = run_episode(StepwiseDeploymentEnv(**env_kw), agent, seed, draw)
    return ep.peak, [[float(r.time), float(r.applied_length)] for r in ep.results.releases]


def score_agents(env_kw: dict | list[dict], agents: list[Agent], draws: int, workers: int,
                 label: str | None, base: int = HELD_OUT_SEED) -> list[dict]:
    """Each agent on the held-out draws (the same for every agent; ``base`` CONFIRM_SEED: the confirmation
    draws), in its environment (one for all, or one per agent: they may observe differently, never simulate
    differently): {"peaks": [...], "releases": [...]}."""
    envs = env_kw if isinstance(env_kw, list) else [env_kw] * len(agents)
    tasks = [(e, a, s, d) for e, a in zip(envs, agents, strict=True) for s, d in held_out(draws, base)]
    got = parallel_map(score_episode, tasks, workers, label)
    return [{"peaks": [p for p, _ in got[i * draws:(i + 1) * draws]],
             "releases": [r for _, r in got[i * draws:(i + 1) * draws]]} for i in range(len(agents))]


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:16]


def scored_runs(results: list[dict], folders: list[Path], env_kw: dict, draws: int, workers: int,
                out: Path, progress: bool, baselines: tuple[Path, ...] = OPEN_LOOP_BEST
                ) -> tuple[dict[str, dict], list[list[dict]]]:
    """The scores on the held-out draws of each open-loop schedule file of ``baselines`` (by file name) and of
    every run's snapshots, from out/scores.json where it holds them for the same runs and draws, else played (and
    stored)."""
    path = out / "scores.json"
    cache = json.loads(path.read_text()) if path.exists() else {}
    want, agents, envs, facts = [], [], [], {}

    def need(key: str, env: dict, make) -> str:
        if key not in cache and key not in want:
            e = _digest(env)
            if e not in facts:
                facts[e] = EnvFacts.of(StepwiseDeploymentEnv(**env))
            want.append(key)
            agents.append(make(facts[e]))
            envs.append(env)
        return key

    base_keys = {}
    for f in baselines:
        sched = load_schedule_file(f)
        base_keys[f.name] = need(_digest({"schedule": sched.releases, "env": env_kw, "draws": draws}), env_kw,
                                 lambda facts, s=sched, n=f.stem: ScheduleAgent(facts, s, n))
    keys = [[need(_digest({"run": res, "snap": snap, "draws": draws}), res["env_kwargs"],
                  lambda facts, s=snap, d=folder: snapshot_agent(s, d, facts)) for snap in res["snapshots"]]
            for res, folder in zip(results, folders, strict=True)]
    if agents:
        for k, s in zip(want, score_agents(envs, agents, draws, workers, "scoring" if progress else None),
                        strict=True):
            cache[k] = s
        write_atomic(path, json.dumps(cache))
    return {n: cache[k] for n, k in base_keys.items()}, [[cache[k] for k in row] for row in keys]


def replayed(env_kw: dict, releases: list[list[float]], draws: int, workers: int,
             base: int = HELD_OUT_SEED) -> list[float]:
    """The worst-step peaks of one episode's decisions (its releases as applied) replayed open loop on the
    held-out draws (``base`` as for score_agents): what a closed-loop policy keeps without its feedback."""
    facts = EnvFacts.of(StepwiseDeploymentEnv(**env_kw))
    sched = played_schedule(releases, "replayed")
    return score_agents(env_kw, [ScheduleAgent(facts, sched)], draws, workers, None, base)[0]["peaks"]


def confirm(run: dict, folder: Path, schedule: Path, draws: int, workers: int, out: Path,
            progress: bool) -> dict:
    """The run's last snapshot, the schedule and the decisions of the snapshot's first REPLAYS episodes, each
    replayed open loop, on ``draws`` confirmation draws (CONFIRM_SEED, never used to choose anything); cached in
    out/scores.json, the policy's part apart from the schedule's (a new baseline replays only itself). The
    schedule plays on the benchmark's environment (without what the learner adds to it, such as a control
    interval), the replays on the learner's own."""
    env_kw = run["env_kwargs"]
    own = dict(BY_NAME[run["learner"]].env_options)
    base_kw = {k: v for k, v in env_kw.items() if k not in own}
    sched = load_schedule_file(schedule)

    def play_policy() -> dict:
        facts = EnvFacts.of(StepwiseDeploymentEnv(**env_kw))
        pol = score_agents(env_kw, [snapshot_agent(run["snapshots"][-1], folder, facts)], draws, workers,
                           "confirming" if progress else None, CONFIRM_SEED)[0]
        return {"policy": pol, "replays": [replayed(env_kw, pol["releases"][j], draws, workers, CONFIRM_SEED)
                                           for j in range(min(REPLAYS, draws))]}

    got = cached(out, {"confirm": run, "draws": draws, "replays": REPLAYS}, play_policy)
    peaks = cached(out, {"schedule": sched.releases, "env": base_kw, "draws": draws, "seed": CONFIRM_SEED},
                   lambda: score_agents(base_kw, [ScheduleAgent(EnvFacts.of(StepwiseDeploymentEnv(**base_kw)),
                                                                sched)],
                                        draws, workers, None, CONFIRM_SEED)[0]["peaks"])
    return got | {"schedule": peaks}


def cached(out: Path, key: dict, make):
    """make()'s result stored in out/scores.json under the digest of key (computed once)."""
    path = out / "scores.json"
    cache = json.loads(path.read_text()) if path.exists() else {}
    k = _digest(key)
    if k not in cache:
        cache[k] = make()
        write_atomic(path, json.dumps(cache))
    return cache[k]


@dataclass(frozen=True)
class Point:
    """One learner at one budget: seed means of the worst-step peak, the pooled paired difference to the best
    schedule (per draw, the seeds' mean minus the schedule), the mean wall time to reach the budget."""

    learner: str
    episodes: int
    seed_means: np.ndarray
    pooled: Estimate  # of the seeds' per-draw mean minus the best schedule, rad/s
    wall_s: float

    @property
    def band(self) -> Estimate:
        return estimate(self.seed_means)


def curve_points(name: str, runs: list[dict], scores: list[list[dict]], base: np.ndarray) -> list[Point]:
    """A learner's points, one per budget, over its seeds (runs and scores in the same order)."""
    pts = []
    for j, snap in enumerate(runs[0]["snapshots"]):
        peaks = np.array([s[j]["peaks"] for s in scores])  # seeds x draws
        pts.append(Point(name, snap["episodes"], peaks.mean(axis=1), paired_difference(peaks.mean(axis=0), base),
                         float(np.mean([r["snapshots"][j]["wall_s"] for r in runs]))))
    return pts


def _pct(e: Estimate, ref: float) -> str:
    return f"{100 * e.mean / ref:+.1f} % [{100 * e.lo / ref:+.1f}, {100 * e.hi / ref:+.1f}]"


def spread(releases: list[list[list[float]]]) -> tuple[float, float]:
    """sd across draws of the k-th release's time (ms) and length (mm), averaged over the k two draws or more
    have: zero for an open-loop schedule, larger the more a policy reacts."""
    n = max(len(r) for r in releases)
    sd_t, sd_l = [], []
    for k in range(n):
        t = [r[k][0] for r in releases if len(r) > k]
        ln = [r[k][1] for r in releases if len(r) > k]
        if len(t) >= 2:
            sd_t.append(np.std(t, ddof=1))
            sd_l.append(np.std(ln, ddof=1))
    return (1e3 * float(np.mean(sd_t)), 1e3 * float(np.mean(sd_l))) if sd_t else (0.0, 0.0)


def figure(points: dict[str, list[Point]], base: Estimate, path: Path) -> Path:
    """Small multiples, one column per learner: mean worst-step peak with its 95 % CI band over seeds against
    episodes (top) and against wall time on one core (bottom); the best schedule's CI as a grey band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    names = list(points)
    fig, axes = plt.subplots(2, len(names), figsize=(3.0 * len(names), 5.6), sharey=True, squeeze=False,
                             constrained_layout=True)
    for c, name in enumerate(names):
        pts = points[name]
        bands = [p.band for p in pts]
        mid = np.array([b.mean for b in bands])
        lo = np.array([b.lo if np.isfinite(b.lo) else b.mean for b in bands])
        hi = np.array([b.hi if np.isfinite(b.hi) else b.mean for b in bands])
        for r, x in enumerate((np.array([p.episodes for p in pts]), np.array([p.wall_s for p in pts]))):
            ax = axes[r, c]
            ax.axhspan(base.lo, base.hi, color="0.8", label="best schedule (95 % CI)")
            ax.fill_between(x, lo, hi, alpha=0.3, color="tab:blue", label="95 % CI over seeds")
            ax.plot(x, mid, "o-", color="tab:blue", ms=3, label="mean over seeds")
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.set_xlabel("episodes" if r == 0 else "wall time on one core [s]")
            if r == 0:
                ax.set_title(name)
                ax.set_xticks(x, [str(int(v)) for v in x], fontsize=7)
            if c == 0:
                ax.set_ylabel("worst-step peak |hub rate| [rad/s]")
    axes[0, 0].legend(fontsize=7)
    save_figure(fig, path, 110)
    plt.close(fig)
    return path


def benchmark(out: Path, learners: tuple[str, ...], seeds: tuple[int, ...], budgets: tuple[int, ...], draws: int,
              workers: int | None, env_kw: dict, progress: bool = True, confirm_draws: int = GOAL_TAIL_DRAWS,
              report: str = "learning", baselines: tuple[Path, ...] = OPEN_LOOP_BEST) -> str:
    """Train (or reuse) every learner x seed, score every snapshot, confirm the closed-loop run with the best tail
    on ``confirm_draws`` fresh draws (0: not), write REPORT.md / .csv / .png into out; returns the markdown. Every
    difference is paired with the best on the held-out draws of the open-loop schedule files ``baselines``."""
    from sim.reports.machine import machine

    out = Path(out)
    workers = workers or default_workers(len(learners) * len(seeds))
    tasks = [(name, env_kw, budgets, seed, out / "runs" / name / f"seed_{seed}") for name in learners
             for seed in seeds]
    results = parallel_map(run_job, tasks, workers, "learner runs" if progress else None)
    schedules, scores = scored_runs(results, [t[4] for t in tasks], env_kw, draws, workers, out, progress,
                                    tuple(baselines))
    files = {Path(f).name: Path(f) for f in baselines}
    best_name = min(schedules, key=lambda n: np.mean(schedules[n]["peaks"]))
    base = np.array(schedules[best_name]["peaks"])
    ref = float(base.mean())
    by = {name: [i for i, t in enumerate(tasks) if t[0] == name] for name in learners}
    points = {n: curve_points(n, [results[i] for i in ix], [scores[i] for i in ix], base) for n, ix in by.items()}

    csv_rows = [[p.learner, p.episodes, len(p.seed_means), p.band.mean, p.band.lo, p.band.hi, p.pooled.mean,
                 p.pooled.lo, p.pooled.hi, 100 * p.pooled.mean / ref, p.wall_s] for pts in points.values()
                for p in pts]
    write_csv(out / f"{report}.csv", ["learner", "episodes", "seeds", "peak_mean", "peak_ci_lo", "peak_ci_hi",
                                     "diff_mean", "diff_ci_lo", "diff_ci_hi", "diff_pct", "wall_s"], csv_rows)
    curve_md = markdown(["learner", "episodes", "mean worst-step peak over seeds [rad/s] (95 % CI over seeds)",
                         "paired difference to the best schedule (pooled seeds, 95 % CI over draws)",
                         "wall time to the budget, one core [s]"],
                        [[p.learner, p.episodes, f"{p.band.mean:.2f} [{p.band.lo:.2f}, {p.band.hi:.2f}]",
                          _pct(p.pooled, ref), f"{p.wall_s:.0f}"] for pts in points.values() for p in pts])

    final_rows, goal1, tails, feedback = [], [], [], []
    for name, ix in by.items():
        learner = BY_NAME[name]
        for i in ix:
            last = scores[i][-1]
            peaks = np.array(last["peaks"])
            d = paired_difference(peaks, base)
            cd = paired_cvar_difference(peaks, base, 0.2)
            row = [name, tasks[i][3], estimate(peaks).text(".2f"), _pct(d, ref), _pct(cd, cvar(base, 0.2)),
                   f"{results[i]['snapshots'][-1]['wall_s']:.0f}"]
            if learner.closed_loop:
                sd_t, sd_l = spread(last["releases"])
                env_i = results[i]["env_kwargs"]
                rep = np.array(cached(out, {"replay": last["releases"][0], "env": env_i, "draws": draws},
                                      lambda e=env_i, r=last["releases"][0]: replayed(e, r, draws, workers)))
                share = kept_share(rep, base, d)
                row += [f"{sd_t:.1f} ms, {sd_l:.1f} mm", f"{share:.0%}" if np.isfinite(share) else
                        "no significant gain"]
                feedback.append((name, tasks[i][3], sd_t, sd_l, share, d))
            else:
                row += ["0 (open loop)", "-"]
            final_rows.append(row)
            tails.append((name, tasks[i][3], cd, learner.closed_loop))
        if learner.from_scratch:
            hit = next((p for p in points[name] if p.pooled.hi < GOAL_WITHIN * ref), None)
            goal1.append((name, hit, points[name][-1]))

    title = "Learning benchmark" + ("" if report == "learning" else f": {', '.join(learners)}")
    lines = [f"# {title}", "", f"Measured on {machine()}.", "",
             f"`python -m agents.bench learning`: {_count(len(learners), 'learner')} x "
             f"{_count(len(seeds), 'training seed')} on the "
             "closed-loop environment (12 decisions, delays up to 0.25 s, a new imperfection draw and +-20 % "
             "damping, friction, EI and hub inertia every episode) on the converged reference model (rigid hub "
             "contact, hinge dashpots; docs/convergence.md) with the long step `auto` takes there "
             "(docs/long_step.md). Each run trains for "
             f"{max(budgets)} simulated episodes on one core and leaves a snapshot at {', '.join(map(str, budgets))} "
             f"episodes; every snapshot plays the same {draws} held-out draws (common random numbers for every "
             f"learner, seed and budget), as do the {len(schedules)} best open-loop schedules found before ("
             + "; ".join(f"`{shown_path(files[n])}`: {estimate(v['peaks']).text('.2f')} rad/s"
                         for n, v in schedules.items())
             + f"). The best of them on these draws, `{shown_path(files[best_name])}`, is the best schedule every "
             "difference is paired with, draw by draw (chosen on the same draws, so it is if anything a little "
             "low: the learners' differences are not flattered). The pooled difference averages the seeds' peaks "
             "per draw first, so its CI is over draws.", "",
             markdown(["learner", "what", "from scratch", "closed loop", "settings"],
                      [[x.name, x.summary, "yes" if x.from_scratch else "no", "yes" if x.closed_loop else "no",
                        f"agents/{x.settings}"] for x in LEARNERS if x.name in learners]), "",
             f"![learning curves]({report}.png)", "",
             "## Learning curves", "", curve_md, "",
             f"## At {max(budgets)} episodes", "",
             "Per training seed: the mean worst-step peak (95 % CI over draws), its paired difference to the best "
             "schedule, the CVaR 20 % difference (paired bootstrap CI), and for closed-loop policies the spread "
             "of their decisions across draws (sd of each release's time and length, averaged over releases) and "
             "the share of the gain kept when held-out episode 0's decisions are replayed open loop on all draws.",
             "", markdown(["learner", "seed", "worst-step peak [rad/s]", "difference to best schedule",
                           "CVaR 20 % difference", "wall [s]", "decision spread", "gain kept open loop"],
                          final_rows), "",
             "## Goals", ""]
    for name, hit, last in goal1:
        lines.append(f"- Goal 1 ({name}, from scratch): " + (
            f"met at {hit.episodes} episodes ({_pct(hit.pooled, ref)})" if hit else
            f"not met within {max(budgets)} episodes (at {last.episodes}: {_pct(last.pooled, ref)})"))
    best_tail = min((t for t in tails if t[3]), key=lambda t: t[2].hi, default=None)
    if best_tail is not None:
        name, seed, cd, _ = best_tail
        lines.append(f"- Goal 2 (closed loop beats the best schedule on CVaR 20 %, significant on >= "
                     f"{GOAL_TAIL_DRAWS} draws): the best of the {sum(t[3] for t in tails)} closed-loop runs above "
                     f"on these draws is {name} seed {seed}, {_pct(cd, cvar(base, 0.2))} on {draws} draws; chosen "
                     "on them, so it is judged on the confirmation draws below.")
    for name, seed, sd_t, sd_l, share, d in feedback:
        ok = np.isfinite(share) and share <= GOAL_REPLAY_LOSS and d.hi < 0
        lines.append(f"- Goal 3 ({name} seed {seed}): decisions spread {sd_t:.1f} ms / {sd_l:.1f} mm across draws; "
                     + (f"open-loop replay keeps {share:.0%} of its gain: " if np.isfinite(share) else
                        "no significant gain over the best schedule to keep: ") + ("met" if ok else "not met"))
    if best_tail is not None and confirm_draws >= 2:
        lines += ["", *confirmation(best_tail[0], best_tail[1], tasks, results, out,
                                    files[best_name], confirm_draws,
                                    workers, progress)]
    text = "\n".join(lines) + "\n"
    write_atomic(out / f"{report}.md", text)
    figure(points, estimate(base), out / f"{report}.png")
    return text


def confirmation(name: str, seed: int, tasks: list[tuple], results: list[dict], out: Path, schedule: Path,
                 draws: int, workers: int, progress: bool) -> list[str]:
    """The confirmation section: the chosen run against the best schedule (its file) on fresh draws (goals 2
    and 3)."""
    i = next(k for k, t in enumerate(tasks) if t[0] == name and t[3] == seed)
    got = confirm(results[i], tasks[i][4], schedule, draws, workers, out, progress)
    pol, sched = np.array(got["policy"]["peaks"]), np.array(got["schedule"])
    d, cd = paired_difference(pol, sched), paired_cvar_difference(pol, sched, 0.2)
    sd_t, sd_l = spread(got["policy"]["releases"])
    ref, ref_tail = float(sched.mean()), cvar(sched, 0.2)
    replays = [paired_difference(np.array(r), sched) for r in got["replays"]]
    shares = np.array([kept_share(np.array(r), sched, d) for r in got["replays"]])
    met2 = cd.hi < 0 and draws >= GOAL_TAIL_DRAWS
    met3 = d.hi < 0 and float(np.mean(shares)) <= GOAL_REPLAY_LOSS
    kept = (f"{np.mean(shares):.0%} on average (sd {np.std(shares, ddof=1) if len(shares) > 1 else 0.0:.0%} "
            f"across the replays; from {np.min(shares):.0%} to {np.max(shares):.0%})" if d.hi < 0 else
            "- (no significant gain)")
    return [f"## Confirmation on {draws} fresh draws", "",
            f"{name} seed {seed} at {results[i]['snapshots'][-1]['episodes']} episodes (the closed-loop run with the "
            f"best tail above) against `{shown_path(schedule)}` on {draws} draws no run was chosen on (env seeds "
            f"{CONFIRM_SEED} + k), and the policy's decisions in each of the first {len(replays)} of these episodes "
            "replayed open loop on all of them (the share of the gain a replay keeps: its paired difference to the "
            "schedule over the policy's; which episode is replayed moves it, so the goal takes the mean over the "
            "replays).", "",
            markdown(["measure", "value"],
                     [["policy worst-step peak [rad/s]", estimate(pol).text(".2f")],
                      [f"`{schedule.name}` worst-step peak [rad/s]", estimate(sched).text(".2f")],
                      ["paired difference (mean)", _pct(d, ref)],
                      ["paired difference (CVaR 20 %, bootstrap CI)", _pct(cd, ref_tail)],
                      ["decision spread across draws (sd of release time, length)", f"{sd_t:.1f} ms, {sd_l:.1f} mm"]]
                     + [[f"episode {j}'s decisions replayed, against the schedule (mean)", _pct(dr, ref)]
                        for j, dr in enumerate(replays)]
                     + [["share of the gain the replays keep", kept]]),
            "",
            f"- Goal 2: {'met' if met2 else 'not met'} (CVaR 20 % {_pct(cd, ref_tail)} on {draws} draws).",
            f"- Goal 3: {'met' if met3 else 'not met'} (decisions spread {sd_t:.1f} ms / {sd_l:.1f} mm; "
            + (f"replays keep {kept} of the gain" if d.hi < 0 else "no significant gain over the schedule to keep")
            + f"; at most {GOAL_REPLAY_LOSS:.0%} kept on average is the goal)."]


def kept_share(replay: np.ndarray, base: np.ndarray, d: Estimate) -> float:
    """The share of a policy's gain over the schedule (d: its paired difference, policy - schedule) that a replay
    of its decisions keeps (replay and base: peaks on the same draws); NaN when the gain is not significant, since
    a share of a gain within noise is noise."""
    return float(np.mean(base - replay)) / -d.mean if d.hi < 0 else float("nan")


def _count(n: int, what: str) -> str:
    return f"{n} {what}" + ("" if n == 1 else "s")


def shown_path(path: Path) -> str:
    """A schedule file as a report names it: relative to the repository when it is inside it."""
    path = Path(path).resolve()
    root = Path(__file__).resolve().parents[1]
    return path.relative_to(root).as_posix() if path.is_relative_to(root) else str(path)


def parse_list(text: str, what: str, known: tuple[str, ...] | None = None) -> tuple:
    """A comma-separated list of integers (known None) or of names among ``known``; ValueError naming it."""
    items = [x.strip() for x in str(text).split(",") if x.strip()]
    if not items:
        raise ValueError(f"--{what} = {text!r}: a comma-separated list")
    if known is not None:
        if bad := [x for x in items if x not in known]:
            raise ValueError(f"--{what}: {', '.join(bad)} unknown; known: {', '.join(known)}")
        return tuple(items)
    try:
        nums = tuple(int(x) for x in items)
    except ValueError:
        raise ValueError(f"--{what} = {text!r}: comma-separated integers") from None
    if what == "budgets" and (min(nums) < 1 or list(nums) != sorted(set(nums))):
        raise ValueError(f"--budgets = {text!r}: increasing integers >= 1 (episodes)")
    if what == "seeds" and (min(nums) < 0 or len(set(nums)) != len(nums)):
        raise ValueError(f"--seeds = {text!r}: distinct integers >= 0")
    return nums


def learner_names() -> tuple[str, ...]:
    return tuple(x.name for x in LEARNERS)
