"""ThreadedVecEnv: the environments step concurrently, and the vector is DummyVecEnv's on the same seeds."""

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

import sim
from agents.config import env_kwargs
from agents.vec_env import ThreadedVecEnv
from deploy_env import MAKE_ID

SCENE = sim.load_scene("booms_rotatable_hub").replace(**{"booms.particles": 12})


def _rollout(cls, n_envs: int, steps: int) -> tuple:
    """Observations, rewards, dones and infos of a rollout with fixed random actions that ends episodes on the way
    (randomized parameters and imperfection draws differ per environment and episode)."""
    kw = env_kwargs(SCENE, True, max_releases=2, delay_max=0.2, settle_time=0.2)
    venv = make_vec_env(MAKE_ID, n_envs=n_envs, seed=11, env_kwargs=kw, vec_env_cls=cls)
    rng = np.random.default_rng(3)
    obs, rews, dones, infos = [venv.reset()], [], [], []
    for _ in range(steps):
        o, r, d, i = venv.step(rng.uniform(-1, 1, (n_envs, 2)).astype(np.float32))
        obs.append(o)
        rews.append(r)
        dones.append(d)
        infos.append(i)
    venv.close()
    return np.array(obs), np.array(rews), np.array(dones), infos


def test_threaded_vector_is_dummy_vector_bit_for_bit():
    """Same seeds and actions: every observation, reward, done flag, terminal observation and info value equal
    (Monitor's episode wall time aside)
    (each environment owns its simulator and generator, so running them on threads changes nothing)."""
    a = _rollout(DummyVecEnv, 3, 5)
    b = _rollout(ThreadedVecEnv, 3, 5)
    assert a[2].any(), "the rollout must end episodes to test the auto-reset"
    for x, y in zip(a[:3], b[:3], strict=True):
        np.testing.assert_array_equal(x, y)
    for step_a, step_b in zip(a[3], b[3], strict=True):
        for ia, ib in zip(step_a, step_b, strict=True):
            assert ia.keys() == ib.keys()
            for key in ia:
                if key == "episode":  # Monitor's record: return and length equal, "t" is wall-clock time
                    assert (ia[key]["r"], ia[key]["l"]) == (ib[key]["r"], ib[key]["l"])
                else:
                    np.testing.assert_array_equal(np.asarray(ia[key]), np.asarray(ib[key]))


def test_thread_count_is_validated():
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="threads"):
            ThreadedVecEnv([], threads=bad)


def test_every_evaluation_of_a_training_meets_the_same_draws():
    """The evaluation environment's k-th episode is the same imperfection and parameter draw at every evaluation
    (restart), and its episodes differ from one another."""
    from agents.ppo import evaluation_env

    kw = env_kwargs(SCENE, True, max_releases=2, delay_max=0.2, settle_time=0.2)
    venv = evaluation_env(kw, seed=0, episodes=3, gamma=0.99)

    def round_of_scenes() -> list:
        venv.env_method("restart")
        scenes = []
        for _ in range(4):  # as evaluate_policy: one reset more than episodes (the auto-reset after the last)
            venv.reset()
            scenes.append(venv.get_attr("scene")[0])
        return scenes[:3]

    first, second = round_of_scenes(), round_of_scenes()
    venv.close()
    assert first == second
    assert len({s.imperfections.seed for s in first}) == 3 and len({s.hub.inertia for s in first}) == 3
