"""Vibration costs of the hub over a step's samples. Integrals use one rectangle per sample so that the sum
over consecutive steps equals the integral over the whole run, however it was split."""

from __future__ import annotations

import numpy as np

COSTS = ("rms", "peak", "acceleration")
# The reward of a step is the sum of these named terms, each reported as info["reward_<name>"]:
# vibration = -vibration_weight * vibration_cost, time = -time_penalty * simulated seconds of the step,
# divergence = -divergence_penalty on the step whose integration diverged (else 0).
REWARD_TERMS = ("vibration", "time", "divergence")


def reward_terms(vibration_weight: float, cost: float, time_penalty: float, interval: float,
                 divergence_penalty: float, diverged: bool) -> dict[str, float]:
    """The weighted terms of one step's reward (REWARD_TERMS order)."""
    return {"vibration": -vibration_weight * cost, "time": -time_penalty * interval,
            "divergence": -divergence_penalty if diverged else 0.0}


def vibration_cost(cost: str, rate: np.ndarray, accel: np.ndarray, sample_dt: float, peak_before: float) -> float:
    """Cost of one step (>= 0).

    rms: integral of rate^2, (rad/s)^2 s. acceleration: integral of accel^2, (rad/s^2)^2 s.
    peak: the increase of the running maximum of |rate| (rad/s), so the episode's total is its largest
    |hub rate| (the paper's Fig. 21 measure) and stays additive over steps.
    """
    if cost == "rms":
        return float(np.sum(rate * rate) * sample_dt)
    if cost == "acceleration":
        return float(np.sum(accel * accel) * sample_dt)
    if cost == "peak":
        peak = float(np.max(np.abs(rate), initial=0.0))
        return max(0.0, peak - peak_before)
    raise ValueError(f"unknown cost {cost!r}; choose one of {COSTS}")
