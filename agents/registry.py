"""The registry of agents by name: each module that defines an agent registers its factory here, so adding an
agent is one class (or function) in one module and one ``@register`` line; the evaluation, the demo and the
command line find it by name. A spec is ``name`` or ``name:ARG`` (``ppo:runs/ppo``, ``file:schedule.toml``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .base import Agent, EnvFacts


@dataclass(frozen=True)
class Context:
    """What a factory may use: the environment's facts and scene, a work folder, a seed, the CMA-ES budget and
    the environment's arguments (to optimize on)."""

    facts: EnvFacts
    scene: object
    work_dir: Path
    seed: int = 0
    cmaes_budget: int = 40
    env_kwargs: dict = field(default_factory=dict)


class AgentSpecError(ValueError):
    """An agent spec that names no registered agent, or gives an argument to one that takes none."""


Factory = Callable[[Context, str | None], Agent]
REGISTRY: dict[str, tuple[Factory, str]] = {}
TAKES_ARG: dict[str, bool] = {}


def register(name: str, summary: str, takes_arg: bool = False):
    """Decorator: register ``fn(ctx, arg) -> Agent`` under ``name`` (``arg`` is the text after ``name:``, None
    when the spec has none; check and make refuse one for an agent registered with takes_arg=False)."""

    def wrap(fn: Factory) -> Factory:
        if name in REGISTRY:
            raise ValueError(f"agent {name!r} registered twice")
        REGISTRY[name] = (fn, summary)
        TAKES_ARG[name] = takes_arg
        return fn

    return wrap


def check(spec: str) -> None:
    """AgentSpecError for a spec whose name is unknown or whose ':' argument its agent does not take: what
    make would refuse, found before any episode is played."""
    from . import heuristics, optimize, ppo, schedules  # noqa: F401  (their @register lines fill REGISTRY)

    name, sep, arg = spec.partition(":")
    if name not in REGISTRY:
        raise AgentSpecError(f"unknown agent {spec!r}; known: {', '.join(sorted(REGISTRY))}")
    if sep and not TAKES_ARG[name]:
        raise AgentSpecError(f"agent {name!r} takes no ':' argument, got {arg!r}")


def make(spec: str, ctx: Context) -> Agent:
    """The agent of a spec (module docstring); AgentSpecError naming the known agents for an unknown name."""
    check(spec)
    name, sep, arg = spec.partition(":")
    return REGISTRY[name][0](ctx, arg if sep else None)


def known() -> dict[str, str]:
    """Name -> one-line summary of every registered agent."""
    from . import heuristics, optimize, ppo, schedules  # noqa: F401

    return {name: summary for name, (_, summary) in sorted(REGISTRY.items())}
