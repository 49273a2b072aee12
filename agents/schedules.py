"""Open-loop schedules as agents: the paper's (Tables 2 and 4), hand-made families, random, and any schedule
file. A schedule is (time s, length m) pairs; the agent turns the next pair into (fraction of what remains,
delay from now)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim.config.schedule import NAMED, Schedule, load_schedule_file
from sim.errors import SceneError
from sim.tables import write_atomic

from .base import Agent, EnvFacts


class ScheduleAgent(Agent):
    """Plays a Schedule; the last decision releases the rest whatever the schedule says (the env does)."""

    def __init__(self, facts: EnvFacts, schedule: Schedule, name: str | None = None):
        super().__init__(facts)
        if not schedule.releases:
            raise SceneError(f"schedule {schedule.name!r}: releases", [], "at least one [time_s, length_m] pair")
        schedule.validate(facts.boom_length, facts.boom_length / facts.releasable)
        if len(schedule.releases) > facts.max_releases:
            raise SceneError(f"schedule {schedule.name!r}: releases", len(schedule.releases),
                             f"at most {facts.max_releases} (the environment's max_releases; set --max-releases)")
        self.schedule = schedule
        self.name = name or schedule.name

    def decide(self, obs):
        k = min(self.decision_index(obs), len(self.schedule.releases) - 1)
        t, length = self.schedule.releases[k]
        remaining = max(self.remaining_length(obs), 1e-12)
        return length / remaining, t - self.sim_time(obs)


def equal(facts: EnvFacts, n: int | None = None, delay: float = 1.0) -> ScheduleAgent:
    """n equal lengths, one every ``delay`` s from t = 0."""
    n = n or facts.max_releases
    s = facts.boom_length / n
    return ScheduleAgent(facts, Schedule(tuple((k * delay, s) for k in range(n)), "equal"))


def one_shot(facts: EnvFacts) -> ScheduleAgent:
    """Everything at t = 0."""
    return ScheduleAgent(facts, Schedule(((0.0, facts.boom_length),), "one_shot"))


def front_loaded(facts: EnvFacts, ratio: float = 0.5, delay: float = 1.0) -> ScheduleAgent:
    """Lengths in a geometric series (1, ratio, ratio^2, ...), longest first."""
    n = facts.max_releases
    w = ratio ** np.arange(n)
    lengths = facts.boom_length * w / w.sum()
    return ScheduleAgent(facts, Schedule(tuple((k * delay, float(s)) for k, s in enumerate(lengths)),
                                         "front_loaded"))


def random_schedule(facts: EnvFacts, seed: int = 0) -> ScheduleAgent:
    """Random lengths (Dirichlet) and delays (uniform in the env's range), seeded."""
    rng = np.random.default_rng(seed)
    n = facts.max_releases
    lengths = facts.boom_length * rng.dirichlet(np.ones(n))
    times = rng.uniform(facts.delay_min, facts.delay_max, n).cumsum()
    return ScheduleAgent(facts, Schedule(tuple(zip(times.tolist(), lengths.tolist(), strict=True)), "random"))


def named(facts: EnvFacts, name: str) -> ScheduleAgent:
    """The paper's schedules: paper (Table 2), case_a, case_b, case_c (Table 4)."""
    return ScheduleAgent(facts, Schedule(NAMED[name], name))


def from_file(facts: EnvFacts, path: str | Path) -> ScheduleAgent:
    """A schedule TOML file (``releases = [[time_s, length_m], ...]``)."""
    return ScheduleAgent(facts, load_schedule_file(path))


def played_schedule(releases, name: str) -> Schedule:
    """The schedule of releases as applied ((time s, length m) pairs or ReleaseReports): decisions made at one
    time (no delay between them) become one release of their summed length, as the schedule format needs."""
    merged: list[list[float]] = []
    for r in releases:
        t, s = (r.time, r.applied_length) if hasattr(r, "applied_length") else r
        if merged and t <= merged[-1][0] + 1e-9:
            merged[-1][1] += float(s)
        else:
            merged.append([float(t), float(s)])
    return Schedule(tuple((t, s) for t, s in merged), name)


def write_schedule_file(path: Path, schedule: Schedule, comment: str = "") -> Path:
    """Write a schedule as TOML that from_file and ``python -m sim run --schedule`` read."""
    lines = [f"# {line}" for line in comment.splitlines()] + [f'name = "{schedule.name}"', "releases = ["]
    lines += [f"  [{t:.6f}, {s:.6f}]," for t, s in schedule.releases] + ["]", ""]
    write_atomic(path, "\n".join(lines))
    return path


def make_named(ctx, arg, name: str):
    """Agent factory: the paper's schedule ``name``."""
    return named(ctx.facts, name)


def make_equal(ctx, arg):
    """Agent factory: equal lengths 1 s apart."""
    return equal(ctx.facts)


def make_one_shot(ctx, arg):
    """Agent factory: everything at t = 0."""
    return one_shot(ctx.facts)


def make_front_loaded(ctx, arg):
    """Agent factory: halving lengths 1 s apart."""
    return front_loaded(ctx.facts)


def make_random(ctx, arg):
    """Agent factory: a seeded random schedule."""
    return random_schedule(ctx.facts, ctx.seed)


def make_file(ctx, arg):
    """Agent factory: the schedule file ``arg``."""
    return from_file(ctx.facts, arg)
