"""Gymnasium environment over ``sim``: choose the next release length and time, penalize hub vibration.

Importing the package registers ``StepwiseDeployment-v0``, so ``gymnasium.make(
"deploy_env:StepwiseDeployment-v0", **kwargs)`` works in any process, SubprocVecEnv workers included.
"""

from gymnasium.envs.registration import register, registry

from .env import StepwiseDeploymentEnv
from .observations import OBS_NAMES
from .spaces import Decision, action_for, map_action

ENV_ID = "StepwiseDeployment-v0"
MAKE_ID = f"deploy_env:{ENV_ID}"  # the module prefix makes gymnasium import (and register) it in any process
if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="deploy_env.env:StepwiseDeploymentEnv")

__all__ = ["ENV_ID", "MAKE_ID", "OBS_NAMES", "Decision", "StepwiseDeploymentEnv", "action_for", "map_action"]
