"""The agents by name: one explicit table (``AGENTS``) of factories, summaries and whether a spec may carry an
argument. Adding an agent is its class or function in its module, a ``make_*`` factory there, and one row here;
the evaluation, the demo and the command line find it by name. A spec is ``name`` or ``name:ARG``
(``ppo:runs/ppo``, ``file:schedule.toml``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from . import heuristics, optimize, sb3, schedules
from .base import Agent, AgentSpecError, Context

Factory = Callable[[Context, str | None], Agent]


@dataclass(frozen=True)
class Entry:
    """One agent: its name, its factory ``fn(ctx, arg) -> Agent`` (arg: the text after ``name:``, None without
    one), a one-line summary, and whether it takes an argument."""

    name: str
    factory: Factory
    summary: str
    takes_arg: bool = False


AGENTS = (
    *(Entry(n, partial(schedules.make_named, name=n), f"the paper's schedule {n!r} (Tables 2 and 4)")
      for n in schedules.NAMED),
    Entry("equal", schedules.make_equal, "equal lengths 1 s apart"),
    Entry("one_shot", schedules.make_one_shot, "everything at t = 0"),
    Entry("front_loaded", schedules.make_front_loaded, "halving lengths 1 s apart"),
    Entry("random", schedules.make_random, "a seeded random schedule (a floor)"),
    Entry("file", schedules.make_file, "a schedule file: file:PATH.toml", takes_arg=True),
    Entry("settle_then_release", heuristics.make_settle_then_release, "wait for the vibration to decay, then release"),
    Entry("zv_shaper", heuristics.make_zv_shaper, "zero-vibration input shaper on the hub's period"),
    Entry("cmaes", optimize.make_cmaes, "the CMA-ES schedule in the work folder (optimized there first if missing)"),
    Entry("ppo", sb3.make_ppo, "a PPO policy: the shipped one, or ppo:DIR (policy.npz + policy.json)",
          takes_arg=True),
    Entry("sac", sb3.make_sac, "a SAC policy: the shipped one (closed loop on the reference model), or sac:DIR",
          takes_arg=True),
)
REGISTRY = {e.name: e for e in AGENTS}
if len(REGISTRY) != len(AGENTS):
    raise RuntimeError("agents/registry.py: an agent name appears twice in AGENTS")

__all__ = ["AGENTS", "REGISTRY", "AgentSpecError", "Context", "Entry", "check", "known", "make"]


def check(spec: str) -> None:
    """AgentSpecError for a spec whose name is unknown or whose ':' argument its agent does not take: what
    make would refuse, found before any episode is played."""
    name, sep, arg = spec.partition(":")
    if name not in REGISTRY:
        raise AgentSpecError(f"unknown agent {spec!r}; known: {', '.join(sorted(REGISTRY))}")
    if sep and not REGISTRY[name].takes_arg:
        raise AgentSpecError(f"agent {name!r} takes no ':' argument, got {arg!r}")


def make(spec: str, ctx: Context) -> Agent:
    """The agent of a spec (module docstring); AgentSpecError naming the known agents for an unknown name."""
    check(spec)
    name, sep, arg = spec.partition(":")
    return REGISTRY[name].factory(ctx, arg if sep else None)


def known() -> dict[str, str]:
    """Name -> one-line summary of every registered agent."""
    return {name: e.summary for name, e in sorted(REGISTRY.items())}
