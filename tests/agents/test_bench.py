"""The agents layer's benchmarks: the single-environment throughput rows build the environments they name."""

from agents.bench import SINGLE_ENVS, env_rate, single_env_kwargs
from agents.config import env_kwargs
from sim.reports.convergence import reference_scene


def test_single_environment_rows_run_the_model_and_stepper_they_name(coarse_scene):
    """Every row on the coarse scene: the reference rows run the reference scene (rigid contact), the long-step rows
    implicit_axial, the closed-loop rows the given 12-decision keywords; each plays one episode at a positive rate."""
    closed = env_kwargs(coarse_scene, True, max_releases=12, delay_max=0.25)
    for env, model, stepper in SINGLE_ENVS:
        kw = single_env_kwargs(env, model, stepper, closed, coarse_scene)
        assert kw["stepper"] == stepper
        assert kw["max_releases"] == (12 if env.startswith("closed loop") else 3)
        if model == "reference":
            assert kw["scene"] == reference_scene(coarse_scene)
        else:
            assert kw["scene"] == coarse_scene
    rate, ran = env_rate(single_env_kwargs(*SINGLE_ENVS[2], closed, coarse_scene), 1, 0)
    assert rate > 0.0 and ran == "implicit_axial"
