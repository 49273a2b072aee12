"""Residual policies: a learned feedback correction around an open-loop schedule.

The environment receives ``clip(reference + scale * a)``, where ``reference`` is the action the open-loop
schedule (a ScheduleAgent) takes in the current observation and ``a`` in [-1, 1] is the policy's. A policy that
outputs zero plays the schedule, so training starts from the best open-loop answer and can only gain by reacting
to what it observes (the hub rate and its history, the draw's actual releases); ``scale`` bounds how far it may
move from the schedule, in action units.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from sim.config.schedule import Schedule

from .base import EnvFacts
from .schedules import ScheduleAgent


def check_scale(scale: float) -> float:
    """The residual scale must lie in (0, 2] action units (2 spans the whole action range)."""
    if isinstance(scale, bool) or not isinstance(scale, int | float) or not 0.0 < scale <= 2.0:
        raise ValueError(f"residual scale = {scale!r}: a number in (0, 2] (action units)")
    return float(scale)


class Residual:
    """The reference action of a schedule plus a scaled correction, for a given observation."""

    def __init__(self, facts: EnvFacts, schedule: Schedule, scale: float):
        self.reference = ScheduleAgent(facts, schedule)
        self.schedule = schedule
        self.scale = check_scale(scale)

    def combine(self, obs: np.ndarray, correction: np.ndarray) -> np.ndarray:
        ref, _ = self.reference.predict(obs)
        return np.clip(ref + self.scale * np.asarray(correction, dtype=np.float64), -1.0, 1.0).astype(np.float32)

    def describe(self) -> dict:
        """What policy.json records so a policy is self-contained: the schedule's releases and the scale."""
        return {"name": self.schedule.name, "releases": [list(r) for r in self.schedule.releases],
                "scale": self.scale}

    @classmethod
    def from_description(cls, facts: EnvFacts, d: dict) -> Residual:
        releases = tuple((float(t), float(length)) for t, length in d["releases"])
        return cls(facts, Schedule(releases, str(d["name"])), float(d["scale"]))


class ResidualAction(gym.Wrapper):
    """Environment wrapper that turns a correction ``a`` into ``clip(reference(obs) + scale * a)``."""

    def __init__(self, env: gym.Env, schedule: Schedule, scale: float):
        super().__init__(env)
        self.residual = Residual(EnvFacts.of(env), schedule, scale)
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        out = self.env.step(self.residual.combine(self._obs, action))
        self._obs = out[0]
        return out
