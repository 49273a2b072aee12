"""Gymnasium environment over ``sim``: choose the next release length and time, penalize hub vibration.

Importing the package registers ``StepwiseDeployment-v0``, so ``gymnasium.make(
"deploy_env:StepwiseDeployment-v0", **kwargs)`` works in any process, SubprocVecEnv workers included, and
``gymnasium.make_vec(..., num_envs=8, vectorization_mode="vector_entry_point")`` makes the batched vector
environment (``vector.BatchedVectorEnv``: the simulators of all environments advanced in shared kernel calls).
"""

from gymnasium.envs.registration import register, registry

from .env import StepwiseDeploymentEnv
from .observations import OBS_NAMES
from .spaces import Decision, action_for, map_action

ENV_ID = "StepwiseDeployment-v0"
MAKE_ID = f"deploy_env:{ENV_ID}"  # the module prefix makes gymnasium import (and register) it in any process
if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="deploy_env.env:StepwiseDeploymentEnv",
             vector_entry_point="deploy_env.vector:BatchedVectorEnv")

__all__ = ["ENV_ID", "MAKE_ID", "OBS_NAMES", "Decision", "StepwiseDeploymentEnv", "action_for", "map_action"]
