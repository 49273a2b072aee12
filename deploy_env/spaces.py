"""The action of the environment and the one helper that maps actions to physics (the observation is in
observations.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Decision:
    """One decision in physical units: the fraction of the remaining boom to release and the delay (s)."""

    fraction: float
    delay: float


def map_action(action, delay_min: float, delay_max: float) -> Decision:
    """Box(-1, 1, (2,)) -> Decision. Out-of-range values are clipped; NaN or infinite values are errors.

    a[0] in [-1, 1] -> fraction of the remaining length in [0, 1] (at least one particle is released);
    a[1] in [-1, 1] -> delay in [delay_min, delay_max] s, linearly.
    """
    raw = np.asarray(action)
    if raw.shape != (2,):
        raise ValueError(f"action must have shape (2,), got {raw.shape}")
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"action must hold two real numbers, got dtype {raw.dtype}")
    a = raw.astype(np.float64)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {a.tolist()}")
    a = np.clip(a, -1.0, 1.0)
    fraction = 0.5 * (a[0] + 1.0)
    delay = delay_min + 0.5 * (a[1] + 1.0) * (delay_max - delay_min)
    return Decision(float(fraction), float(delay))


def tick_action(fraction: float, release: bool) -> np.ndarray:
    """The action that releases ``fraction`` of the remaining length now (release) or waits, with a control
    interval (a[1] > 0 releases; the inverse of map_action's fraction)."""
    return np.array([2.0 * fraction - 1.0, 1.0 if release else -1.0], dtype=np.float32)


def action_for(fraction: float, delay: float, delay_min: float, delay_max: float) -> np.ndarray:
    """Inverse of map_action (for schedules expressed in physical units)."""
    span = delay_max - delay_min
    a1 = -1.0 if span <= 0 else 2.0 * (delay - delay_min) / span - 1.0
    return np.array([2.0 * fraction - 1.0, a1], dtype=np.float32)


def particles_for(fraction: float, remaining: int) -> int:
    """Particles to release for a fraction of the remaining ones: rounded, at least one."""
    return int(min(remaining, max(1, math.floor(fraction * remaining + 0.5))))
