"""The Gymnasium vector entry point: ``make_vec(..., vectorization_mode="vector_entry_point")`` steps its
environments in shared kernel calls and gives exactly what ``SyncVectorEnv`` gives on the same seeds."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence

import deploy_env  # noqa: F401  (registers the environment)
import sim
from deploy_env.vector import BatchedVectorEnv

KW = {"scene": sim.load_scene("booms_rotatable_hub").replace(**{"booms.particles": 8}), "max_releases": 2,
      "settle_time": 0.2, "delay_max": 0.3}


def _pair(n: int):
    a = gym.make_vec("deploy_env:StepwiseDeployment-v0", num_envs=n, vectorization_mode="vector_entry_point", **KW)
    b = gym.make_vec("deploy_env:StepwiseDeployment-v0", num_envs=n, vectorization_mode="sync", **KW)
    return a, b


def test_the_vector_entry_point_matches_sync_vector_env_bit_for_bit_across_autoresets():
    """Seven steps of three environments (two episodes each, so next-step autoresets happen) from a seed list:
    every observation, reward, termination, truncation and info equal to SyncVectorEnv's; and the steps' stretches
    of integration were gathered into fewer kernel calls than there were stretches."""
    a, b = _pair(3)
    assert isinstance(a, BatchedVectorEnv)
    assert data_equivalence(a.reset(seed=[5, 9, 11]), b.reset(seed=[5, 9, 11]))
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(7):
        act = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        ra, rb = a.step(act), b.step(act)
        assert all(data_equivalence(x, y) for x, y in zip(ra, rb, strict=True))
        ended += int(ra[2].sum() + ra[3].sum())
    assert ended >= 3  # the run crossed episode ends
    assert a._batch.segments > a._batch.calls > 0
    mask = np.array([True, False, True])
    assert data_equivalence(a.reset(seed=1, options={"reset_mask": mask}),
                            b.reset(seed=1, options={"reset_mask": mask.copy()}))
    a.close()
    b.close()


@pytest.mark.parametrize("n", [0, -1, 2.0, True])
def test_a_bad_environment_count_is_refused(n):
    with pytest.raises(ValueError, match="num_envs"):
        BatchedVectorEnv(n, **KW)


def test_the_vector_benchmark_times_both_modes_on_the_same_work():
    """deploy_env.bench --vector: one row per mode and round, positive rates (the ratio is the benchmark's to
    report, not a test's to assert)."""
    from deploy_env.bench import vector_bench

    rows = vector_bench(2, rounds=1, steps=1)
    assert [r["mode"] for r in rows] == ["sync", "vector_entry_point"] and all(r["decisions_per_s"] > 0 for r in rows)
