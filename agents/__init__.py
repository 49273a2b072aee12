"""Ways of choosing a release schedule (open-loop schedules, heuristics, CMA-ES, PPO) and their evaluation.
Every agent answers ``predict(obs, deterministic=True) -> (action, state)`` like stable-baselines3."""

from .base import Agent, EnvFacts
from .config import EVAL_ENV, env_kwargs

__all__ = ["EVAL_ENV", "Agent", "EnvFacts", "env_kwargs"]
