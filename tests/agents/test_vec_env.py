"""ThreadedVecEnv and BatchedVecEnv: the environments step concurrently (BatchedVecEnv: their simulators in shared
kernel calls), and the vector is DummyVecEnv's on the same seeds."""

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

import sim
from agents.config import env_kwargs
from agents.vec_env import BatchedVecEnv, ThreadedVecEnv
from deploy_env import MAKE_ID

SCENE = sim.load_scene("booms_rotatable_hub").replace(**{"booms.particles": 12})


def _rollout(cls, n_envs: int, steps: int, check=None, vec_kwargs: dict | None = None) -> tuple:
    """Observations, rewards, dones and infos of a rollout with fixed random actions that ends episodes on the way
    (randomized parameters and imperfection draws differ per environment and episode); check(venv) runs before
    the vector is closed."""
    kw = env_kwargs(SCENE, True, max_releases=2, delay_max=0.2, settle_time=0.2)
    venv = make_vec_env(MAKE_ID, n_envs=n_envs, seed=11, env_kwargs=kw, vec_env_cls=cls, vec_env_kwargs=vec_kwargs)
    rng = np.random.default_rng(3)
    obs, rews, dones, infos = [venv.reset()], [], [], []
    for _ in range(steps):
        o, r, d, i = venv.step(rng.uniform(-1, 1, (n_envs, 2)).astype(np.float32))
        obs.append(o)
        rews.append(r)
        dones.append(d)
        infos.append(i)
    if check is not None:
        check(venv)
    venv.close()
    return np.array(obs), np.array(rews), np.array(dones), infos


def _batched_many_per_call(venv) -> None:
    """The batch ran the environments' segments together: on one core, while a call runs the other environments
    queue theirs, so there are more segments than kernel calls."""
    batch = venv._batch
    assert batch.segments > batch.calls > 0


@pytest.mark.parametrize("cls,check,vec_kwargs", [(ThreadedVecEnv, None, None),
                                                  (BatchedVecEnv, _batched_many_per_call, {"cores": 1}),
                                                  (BatchedVecEnv, None, None)],
                         ids=["threaded", "batched-1-core", "batched"])
def test_vector_is_dummy_vector_bit_for_bit(cls, check, vec_kwargs):
    """Same seeds and actions: every observation, reward, done flag, terminal observation and info value equal
    (Monitor's episode wall time aside): each environment owns its simulator and generator, and a batched
    simulator's segment is the same compiled kernel on the same arguments, so neither threads nor shared kernel
    calls change anything."""
    a = _rollout(DummyVecEnv, 3, 5)
    b = _rollout(cls, 3, 5, check, vec_kwargs)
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
    from agents.sb3 import evaluation_env

    kw = env_kwargs(SCENE, True, max_releases=2, delay_max=0.2, settle_time=0.2)
    venv = evaluation_env(kw, seed=0, episodes=3, gamma=0.99, envs=1)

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


class _ObsPolicy:
    """A deterministic policy whose actions depend on the (normalized) observation, for evaluate_policy."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.tanh(0.5 * obs[:, :2]).astype(np.float32), None


def test_an_evaluation_on_two_environments_plays_the_episodes_of_one():
    """Split over environments on threads, an evaluation plays every evaluation seed once: the per-episode
    returns and lengths of 3 episodes on 2 environments (blocks of 1 and 2 seeds) are those on one environment,
    bit for bit, at two evaluations in a row (restart)."""
    from stable_baselines3.common.evaluation import evaluate_policy

    from agents.sb3 import evaluation_blocks, evaluation_env, evaluation_seeds

    seeds = evaluation_seeds(0, 3)
    assert evaluation_blocks(seeds, 2) == [seeds[:1], seeds[1:]]
    assert [len(b) for b in evaluation_blocks(list(range(8)), 3)] == [2, 3, 3]
    kw = env_kwargs(SCENE, True, max_releases=2, delay_max=0.2, settle_time=0.2)
    results = {}
    for n in (1, 2):
        venv = evaluation_env(kw, seed=0, episodes=3, gamma=0.99, envs=n)
        assert venv.num_envs == n
        rounds = []
        for _ in range(2):
            venv.env_method("restart")
            rounds.append(evaluate_policy(_ObsPolicy(), venv, n_eval_episodes=3, return_episode_rewards=True))
        venv.close()
        results[n] = [sorted(zip(*r, strict=True)) for r in rounds]
    assert results[1][0] == results[1][1] == results[2][0] == results[2][1]
    assert len({r for r, _ in results[1][0]}) == 3  # three different draws
