"""One evaluation path: a schedule evaluated as an agent episode and as a simulator ensemble replica gives the
same per-step peaks (same draws, same measure, same end time), and the release count comes from the file."""

import numpy as np
import pytest

import sim
from agents import schedules
from agents.base import EnvFacts
from agents.cli import main
from agents.config import env_kwargs
from agents.evaluate import run_episode
from deploy_env import StepwiseDeploymentEnv
from sim.config.schedule import Schedule
from sim.model.imperfections import replica_seed

SETTLE = 0.3
SCHEDULE = Schedule(((0.0, 0.215), (0.6, 0.34), (1.0, 0.271)), "short")


def test_agent_episode_and_ensemble_replica_agree():
    """Episode k with imperfection draw replica_seed(0, k) is replica k of sim.ensemble(seed=0) run to the
    episode's end (last release + settle time): the per-step peaks agree to round-off (the env's float32 actions
    land the releases on the same steps; the runs differ only in how the integration is split into calls,
    which is bit-identical)."""
    kw = env_kwargs(settle_time=SETTLE)
    env = StepwiseDeploymentEnv(**kw)
    agent = schedules.ScheduleAgent(EnvFacts.of(env), SCHEDULE, "short")
    ens = sim.ensemble(kw["scene"], SCHEDULE, replicas=2, seed=0, workers=1, t_end=SCHEDULE.releases[-1][0] + SETTLE)
    for k, run in enumerate(ens.runs):
        ep = run_episode(env, agent, seed=k, imperfection_seed=replica_seed(0, k))
        assert np.asarray(ep.step_peaks) == pytest.approx(run.step_peaks, rel=1e-9)


def test_reset_option_is_validated():
    env = StepwiseDeploymentEnv(**env_kwargs(settle_time=SETTLE))
    for bad in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError, match="imperfection_seed"):
            env.reset(seed=0, options={"imperfection_seed": bad})
    with pytest.raises(ValueError, match="only option"):
        env.reset(seed=0, options={"unknown": 1})


def test_release_count_comes_from_the_schedule_file(tmp_path, capsys):
    path = tmp_path / "four.toml"
    path.write_text("releases = [[0.0, 0.2], [0.3, 0.2], [0.6, 0.2], [0.9, 0.226]]\n")
    out = tmp_path / "rep"
    assert main(["evaluate", "--agents", f"file:{path}", "--episodes", "1", "--out", str(out)]) == 0
    header = (out / "report.csv").read_text().splitlines()[0].split(",")
    assert [c for c in header if c.startswith("peak_step_")] == [f"peak_step_{i}" for i in range(1, 5)]
