"""Vectors of deployment environments in one process, stepped concurrently on threads (``ThreadedVecEnv``) or
with their simulators advanced together in shared kernel calls (``BatchedVecEnv``, what training uses); and
CommonDraws, the wrapper that gives every evaluation of a training run the same episodes.

``ThreadedVecEnv`` is stable-baselines3's ``DummyVecEnv`` (same buffers, auto-reset, ``terminal_observation``,
seeding, ``get_attr``/``env_method``) whose ``step_wait`` runs the environments' steps at the same time on a
thread pool. The simulator's kernels release the GIL, and a decision spends nearly all of its time inside them
(``python -m deploy_env.bench vec`` measures the share), so the threads use every core without the worker
processes, pickling and pipes of ``SubprocVecEnv``. Each environment keeps its own simulator and random
generator, so the observations, rewards and infos are those of ``DummyVecEnv`` on the same seeds, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from copy import deepcopy

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn


class CommonDraws(gym.Wrapper):
    """An environment whose k-th reset after restart() is reset(seed=seeds[k % len(seeds)]): every round of
    episodes meets the same imperfection and parameter draws (common random numbers), so rounds that score a
    changing policy differ by the policy only. A seed passed to reset is ignored (the list decides)."""

    def __init__(self, env: gym.Env, seeds: list[int]):
        if not seeds:
            raise ValueError("seeds: at least one episode seed")
        super().__init__(env)
        self.seeds = [int(s) for s in seeds]
        self.k = 0

    def restart(self) -> None:
        """The next reset takes the first seed again."""
        self.k = 0

    def use_seeds(self, seeds: list[int]) -> None:
        """Play these seeds from now on (from the first): one environment's share of an evaluation's episodes."""
        if not seeds:
            raise ValueError("seeds: at least one episode seed")
        self.seeds = [int(s) for s in seeds]
        self.k = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        draw = self.seeds[self.k % len(self.seeds)]
        self.k += 1
        return self.env.reset(seed=draw, options=options)


class ThreadedVecEnv(DummyVecEnv):
    """``DummyVecEnv`` whose environments step concurrently on ``threads`` threads (default: one per environment;
    with more environments than cores the operating system shares the cores, as it does SubprocVecEnv's processes,
    which balances steps of unequal length better than a pool of one thread per core)."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]], threads: int | None = None):
        if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
            raise ValueError(f"threads = {threads!r}: an integer >= 1")
        super().__init__(env_fns)
        self.threads = self.num_envs if threads is None else threads
        self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="deploy-env") if self.threads > 1 else None

    def _step_one(self, k: int) -> tuple:
        obs, rew, terminated, truncated, info = self.envs[k].step(self.actions[k])
        info["TimeLimit.truncated"] = truncated and not terminated
        done = terminated or truncated
        reset_info = None
        if done:
            info["terminal_observation"] = obs
            obs, reset_info = self.envs[k].reset()
        return obs, rew, done, info, reset_info

    def _step_all(self) -> list[tuple]:
        ks = range(self.num_envs)
        step = self._step_one
        return list(self._pool.map(step, ks)) if self._pool is not None else [step(k) for k in ks]

    def step_wait(self) -> VecEnvStepReturn:
        results = self._step_all()
        for k, (obs, rew, done, info, reset_info) in enumerate(results):
            self.buf_rews[k] = rew
            self.buf_dones[k] = done
            self.buf_infos[k] = info
            if reset_info is not None:
                self.reset_infos[k] = reset_info
            self._save_obs(k, obs)
        return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), deepcopy(self.buf_infos)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        super().close()


class BatchedVecEnv(ThreadedVecEnv):
    """``DummyVecEnv`` whose step advances the simulators of all its environments together: each environment's step
    (wrappers, release, observation, auto-reset) runs on a thread of its own, and every stretch of integration the
    steps ask for is gathered by ``sim.batch.KernelBatch`` into lane-kernel calls, each core running the segments
    waiting when it is free (``kernels/batch.py``). Observations, rewards and infos are those of ``DummyVecEnv`` on
    the same seeds, bit for bit. The lane kernel (``verlet_lanes``, which ``auto`` picks) runs booms and hub only; a
    simulator on another stepper steps by itself on its environment's thread, as in ``ThreadedVecEnv``.

    cores: kernel calls run side by side (default: the cores present)."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]], cores: int | None = None):
        from sim.batch import KernelBatch

        self._batch = KernelBatch(cores)
        super().__init__(env_fns, threads=1)

    def _step_all(self) -> list[tuple]:
        return self._batch.map(self._step_one, range(self.num_envs))

    def close(self) -> None:
        self._batch.close()
        super().close()


VEC_ENVS = {"batched": BatchedVecEnv, "threaded": ThreadedVecEnv}  # what a training's ``vec_env`` key names
