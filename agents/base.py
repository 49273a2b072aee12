"""The agent interface: ``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``,
as stable-baselines3's policies answer, so one evaluation loop serves every agent."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from deploy_env.observations import OBS_NAMES
from deploy_env.spaces import action_for, tick_action

I_RELEASED = OBS_NAMES.index("released_fraction")
I_TIME = OBS_NAMES.index("time_used")
I_LEFT = OBS_NAMES.index("releases_left")
I_RATE = OBS_NAMES.index("hub_rate")


@dataclass(frozen=True)
class EnvFacts:
    """What an agent needs to turn physical decisions into actions (from the environment's arguments)."""

    delay_min: float
    delay_max: float
    time_budget: float
    max_releases: int
    boom_length: float
    releasable: int  # particles per boom that can be released
    first_mode: float  # first bending frequency of the deployed boom, rad/s (the model's analytic value)
    damping_ratio: float  # of that mode
    rate_history: int = 0  # lagged hub-rate samples after the observation's named terms
    control_interval: float | None = None  # s: the environment decides every interval (release now or wait)

    @classmethod
    def of(cls, env) -> EnvFacts:
        e = env.unwrapped
        if e.sim is None:
            e.reset()
        return cls(e.delay_min, e.delay_max, e.time_budget, e.max_releases, e.scene.booms.length,
                   e.sim.model.n_particles - 1, e.sim.model.first_mode, e.scene.booms.damping_ratio,
                   e.rate_history, e.control_interval)


class Agent:
    """Base class: subclasses implement ``decide(obs) -> (fraction of remaining, delay s)``. On an environment with a
    control interval the agent releases at the decision nearest the time it wants (its delay within half an
    interval), and waits otherwise."""

    name = "agent"

    def __init__(self, facts: EnvFacts):
        self.facts = facts

    def decide(self, obs: np.ndarray) -> tuple[float, float]:
        raise NotImplementedError

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim == 2:  # vectorized call
            acts = np.stack([self.predict(o, state, episode_start, deterministic)[0] for o in obs])
            return acts, state
        fraction, delay = self.decide(obs)
        f = self.facts
        if f.control_interval is not None:
            return tick_action(min(max(fraction, 0.0), 1.0), delay <= 0.5 * f.control_interval), state
        delay = min(max(delay, f.delay_min), f.delay_max)
        return action_for(min(max(fraction, 0.0), 1.0), delay, f.delay_min, f.delay_max), state

    # helpers on the observation
    def sim_time(self, obs) -> float:
        return float(obs[I_TIME]) * self.facts.time_budget

    def decision_index(self, obs) -> int:
        return int(round(self.facts.max_releases * (1.0 - float(obs[I_LEFT]))))

    def remaining_length(self, obs) -> float:
        return (1.0 - float(obs[I_RELEASED])) * self.facts.boom_length


@dataclass(frozen=True)
class Context:
    """What an agent factory (agents/registry.py) may use: the environment's facts and scene, a work folder, a
    seed, the CMA-ES budget and the environment's arguments (to optimize on)."""

    facts: EnvFacts
    scene: object
    work_dir: Path
    seed: int = 0
    cmaes_budget: int = 40
    env_kwargs: dict = field(default_factory=dict)


class AgentSpecError(ValueError):
    """An agent spec that names no registered agent, gives an argument to one that takes none, or points at a
    policy that cannot be used."""
