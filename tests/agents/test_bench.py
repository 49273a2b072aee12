"""agents.bench's single-environment rows: every variant builds the environment it names and steps it on the
stepper it names; bad numbers are one-line errors."""

import numpy as np
import pytest

from agents import bench
from deploy_env import StepwiseDeploymentEnv


def test_every_single_environment_row_runs_on_the_stepper_it_names():
    """Six rows (two environments x three steppings); each resets and takes one decision with a finite
    observation, on the stepper its label names (auto resolves to the explicit lane kernel on the shipped scene)."""
    rows = bench.env_variants()
    assert len(rows) == 6 and len({(env, stepping) for env, stepping, _ in rows}) == 6
    for _, stepping, kw in rows:
        env = StepwiseDeploymentEnv(**kw)
        obs, _ = env.reset(seed=0)
        obs, _, _, _, _ = env.step(np.zeros(2, dtype=np.float32))
        assert np.isfinite(obs).all()
        assert env.sim.stepper == (stepping.split(", ")[1] if stepping.startswith("reference") else "verlet_lanes")
        if stepping.startswith("reference"):
            assert env.sim.scene.hub.contact_model == "rigid"


@pytest.mark.parametrize("argv", [["vec", "--episodes", "0"], ["vec", "--delay-max", "-1"]])
def test_bad_numbers_are_one_line_errors(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        bench.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) >= 1 and "--" in err[-1]
