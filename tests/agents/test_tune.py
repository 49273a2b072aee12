"""agents tune: trials of a learning-benchmark learner on common tuning draws, its own settings first, the best
written as a YAML the trainer reads and re-scored against the own settings on held-out draws."""

import csv

import pytest

from agents.learning import BY_NAME, HELD_OUT_SEED, settings_of
from agents.sb3 import load_hyperparams
from agents.tune import NET_ARCH, TUNE_SEED, settings_with, tune_learner
from tests.agents.test_learning import loop_env  # noqa: F401  (fixture)


def test_a_sample_becomes_settings_the_learner_takes():
    """Network names become widths, integer keys stay integers, a PPO batch never exceeds its rollout."""
    base = settings_of(BY_NAME["ppo"])
    hp = settings_with(base, {"n_steps": 16, "batch_size": 128.0, "net_arch": "tiny"})
    assert hp["net_arch"] == NET_ARCH["tiny"] and hp["batch_size"] == 16 * base["n_envs"]
    assert isinstance(hp["batch_size"], int) and hp["gamma"] == base["gamma"]
    assert settings_with(base, {})["batch_size"] == base["batch_size"]


def test_the_tuning_draws_are_neither_the_held_out_nor_the_confirmation_draws():
    from agents.learning import CONFIRM_SEED

    spans = sorted((s, s + 1000) for s in (TUNE_SEED, HELD_OUT_SEED, CONFIRM_SEED))
    assert all(a[1] <= b[0] for a, b in zip(spans, spans[1:], strict=False))


@pytest.mark.slow
def test_a_tiny_sac_search_writes_a_yaml_the_trainer_reads(local_ray, loop_env, tmp_path):  # noqa: F811
    from ray import tune

    space = {"learning_rate": tune.loguniform(1e-4, 1e-3), "learning_starts": 6, "batch_size": 8,
             "net_arch": "tiny"}
    path = tune_learner("sac", loop_env, trials=2, episodes=2, draws=2, out=tmp_path, space=space,
                        held_out_draws=2)
    hp = load_hyperparams(path, "sac")  # complete: agents train --algorithm sac needs nothing else
    assert hp["net_arch"] == [64] and hp["learning_starts"] == 6 and hp["batch_size"] == 8
    with (tmp_path / "trials.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and [r["default"] for r in rows].count("True") == 1
    assert [r["best"] for r in rows].count("True") == 1
    own = next(r for r in rows if r["default"] == "True")
    assert float(own["learning_rate"]) == settings_of(BY_NAME["sac"])["learning_rate"]
    assert all(float(r["peak"]) > 0 for r in rows)
    text = (tmp_path / "tune.md").read_text()
    assert "own settings" in text
    assert ("they stay" in text) == (own["best"] == "True")  # else the best is re-scored on held-out draws
    assert ("held-out draws" in text) == (own["best"] != "True")


def test_a_better_configuration_is_re_scored_against_the_own_settings_on_held_out_draws():
    """When a sampled configuration wins, tune.md gives its paired difference to the own settings on the held-out
    draws: the difference of the two arrays of peaks, draw by draw."""
    from types import SimpleNamespace

    import numpy as np

    from agents.tune import report

    best = SimpleNamespace(metrics={"peaks": [10.0, 11.0]})
    own = SimpleNamespace(metrics={"peaks": [12.0, 13.0]})
    rows = [{"lr": 3e-4, "peak": 12.5, "default": True, "best": False},
            {"lr": 1e-3, "peak": 10.5, "default": False, "best": True}]
    text = report("sac", 4, 2, 0, rows, ["lr"], best, own, (np.array([10.0, 12.0, 11.0]), np.array([11.0, 13.0,
                                                                                                      12.0])))
    assert "difference -1.00 [-1.00, -1.00] rad/s" in text and "| 0.001 | 10.50 | best |" in text
