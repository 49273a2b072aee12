"""A Gymnasium vector environment whose step advances all its environments' simulators together.

``gymnasium.make_vec("deploy_env:StepwiseDeployment-v0", num_envs=8, vectorization_mode="vector_entry_point")``
makes a ``BatchedVectorEnv``: Gymnasium's ``SyncVectorEnv`` (its spaces, buffers, reset, attribute access and
next-step autoreset) whose ``step`` runs every sub-environment's step on a thread of its own and gathers the
stretches of integration they ask for into shared lane-kernel calls (``sim.batch.KernelBatch``, one call per
core at a time). Observations, rewards, terminations, truncations and infos are those of ``SyncVectorEnv`` on the
same seeds and actions, bit for bit, so any learner built on Gymnasium's ``VectorEnv`` (CleanRL, TorchRL, ...)
gets the batching without knowing of it.
"""

from __future__ import annotations

from copy import deepcopy
from functools import partial
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import concatenate, iterate

from sim.batch import KernelBatch

from .env import StepwiseDeploymentEnv


class BatchedVectorEnv(SyncVectorEnv):
    """``num_envs`` StepwiseDeploymentEnv(**env_kwargs) stepped together (module docstring).

    cores: kernel calls run side by side (default: the cores present); copy: return copies of the observation
    buffer (Gymnasium's default)."""

    def __init__(self, num_envs: int = 1, cores: int | None = None, copy: bool = True, **env_kwargs: Any):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r}: an integer >= 1")
        self._batch = KernelBatch(cores)
        super().__init__([partial(StepwiseDeploymentEnv, **env_kwargs) for _ in range(int(num_envs))], copy=copy,
                         autoreset_mode=AutoresetMode.NEXT_STEP)

    def _step_one(self, i: int, action) -> tuple:
        """Sub-environment i's step, or its reset when its episode ended at the last step (next-step autoreset:
        reward 0, neither terminated nor truncated)."""
        if self._autoreset_envs[i]:
            obs, info = self.envs[i].reset()
            return obs, 0.0, False, False, info
        return self.envs[i].step(action)

    def step(self, actions):
        acts = list(iterate(self.action_space, actions))
        results = self._batch.map(lambda i: self._step_one(i, acts[i]), range(self.num_envs))
        infos: dict[str, Any] = {}
        for i, (obs, rew, term, trunc, info) in enumerate(results):
            self._env_obs[i] = obs
            self._rewards[i], self._terminations[i], self._truncations[i] = rew, term, trunc
            infos = self._add_info(infos, info, i)
        self._observations = concatenate(self.single_observation_space, self._env_obs, self._observations)
        self._autoreset_envs = np.logical_or(self._terminations, self._truncations)
        obs = deepcopy(self._observations) if self.copy else self._observations
        return obs, np.copy(self._rewards), np.copy(self._terminations), np.copy(self._truncations), infos

    def close_extras(self, **kwargs: Any) -> None:
        self._batch.close()
        super().close_extras(**kwargs)
