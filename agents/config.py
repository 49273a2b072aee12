"""The environment configuration every agent is trained and evaluated on, so their numbers compare."""

from __future__ import annotations

EVAL_ENV = {
    "scene": "booms_rotatable_hub",
    "max_releases": 3,
    "delay_min": 0.0,  # the paper's schedules release at t = 0
    "delay_max": 2.0,
    "settle_time": 2.0,
    "cost": "peak",  # the paper's Fig. 21 measure: the return is minus the largest |hub rate|
    "time_penalty": 0.5,  # rad/s per simulated second: a faster deployment is worth a little vibration
}
RANDOMIZE_20 = {"damping": (0.8, 1.2), "friction": (0.8, 1.2), "ei_scale": (0.8, 1.2), "hub_inertia": (0.8, 1.2)}


def env_kwargs(scene: str | None = None, randomize: bool = False, **extra) -> dict:
    """EVAL_ENV with the scene replaced and, with randomize, +-20 % parameter draws at every reset."""
    kw = dict(EVAL_ENV)
    if scene is not None:
        kw["scene"] = scene
    if randomize:
        kw["randomize"] = dict(RANDOMIZE_20)
    kw.update(extra)
    return kw
