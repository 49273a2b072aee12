"""Residual policies: a zero correction plays the schedule exactly; corrections are scaled and clipped."""

import numpy as np
import pytest

from agents.base import EnvFacts
from agents.config import env_kwargs
from agents.evaluate import run_episode
from agents.residual import Residual, ResidualAction, check_scale
from agents.schedules import ScheduleAgent
from deploy_env import StepwiseDeploymentEnv
from sim.config.schedule import Schedule

SCHEDULE = Schedule(((0.0, 0.2), (0.15, 0.3), (0.3, 0.326)), "three")
KW = env_kwargs(max_releases=4, delay_max=0.25, settle_time=0.3)


def test_zero_correction_plays_the_schedule():
    """Through the wrapper, an all-zero policy gives the schedule agent's episode: the same step peaks to
    round-off (the same actions reach the same environment on the same draw)."""
    env = StepwiseDeploymentEnv(**KW)
    ref = run_episode(env, ScheduleAgent(EnvFacts.of(env), SCHEDULE), seed=0, imperfection_seed=7)
    wrapped = ResidualAction(StepwiseDeploymentEnv(**KW), SCHEDULE, 0.3)
    wrapped.reset(seed=0, options={"imperfection_seed": 7})
    done = False
    while not done:
        _, _, term, trunc, _ = wrapped.step(np.zeros(2, np.float32))
        done = term or trunc
    peaks = wrapped.unwrapped.sim.results().step_peaks()
    assert peaks == pytest.approx(ref.step_peaks, rel=1e-12)


def test_correction_is_scaled_and_clipped():
    env = StepwiseDeploymentEnv(**KW)
    facts = EnvFacts.of(env)
    obs, _ = env.reset(seed=0)
    res = Residual(facts, SCHEDULE, 0.5)
    base = res.combine(obs, np.zeros(2))
    assert res.combine(obs, np.array([0.2, -0.2])) == pytest.approx(np.clip(base + [0.1, -0.1], -1, 1), abs=1e-6)
    assert np.all(np.abs(res.combine(obs, np.array([5.0, -5.0]))) <= 1.0)
    again = Residual.from_description(facts, res.describe())
    assert again.combine(obs, np.array([0.3, 0.1])) == pytest.approx(res.combine(obs, np.array([0.3, 0.1])))


@pytest.mark.parametrize("bad", [0.0, -0.1, 2.5, True, "0.3", float("nan")])
def test_scale_is_validated(bad):
    with pytest.raises(ValueError, match="residual scale"):
        check_scale(bad)
