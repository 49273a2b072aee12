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


DEFAULT_BASELINE = "case_c"  # the paper's best schedule, what comparisons are paired against


def resolve_baseline(baseline: str | None, names: list[str], what: str) -> str:
    """The baseline of a comparison: one given must be among the names compared (SceneError naming --baseline);
    none given is DEFAULT_BASELINE, used only when it is there."""
    if baseline is None:
        return DEFAULT_BASELINE
    if baseline not in names:
        from sim.errors import SceneError

        raise SceneError("--baseline", baseline, f"one of {what}: {', '.join(names)}")
    return baseline


def env_kwargs(scene: str | None = None, randomize: bool = False, **extra) -> dict:
    """EVAL_ENV with the scene replaced and, with randomize, +-20 % parameter draws at every reset."""
    kw = dict(EVAL_ENV)
    if scene is not None:
        kw["scene"] = scene
    if randomize:
        kw["randomize"] = dict(RANDOMIZE_20)
    kw.update(extra)
    return kw
