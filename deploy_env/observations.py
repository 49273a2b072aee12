"""The observation: one spec list of named terms, each a function of a snapshot of the episode and a scale.

The same list builds the observation from the live simulator and, after a divergence, from the last finite
sample, so the two can never disagree on the order or the scaling. Adding a term is one line here (and the
class docstring's table, which a test compares with this list).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

RATE_SCALE = 10.0  # rad/s: hub rates of the paper's rotatable scene peak at ~20 rad/s
ACCEL_SCALE = 1000.0  # rad/s^2
OBS_BOUND = 100.0  # observations are clipped to [-100, 100]
HISTORY_SPACING = 0.005  # s between the lagged hub-rate samples of the optional rate history
MAX_RATE_HISTORY = 64


@dataclass(frozen=True)
class Snapshot:
    """What the observation sees, in SI units: hub angle rad, rate rad/s, acceleration rad/s^2, time s, tip radii
    m, elastic energy J, the episode's bookkeeping, and the hub rate's recent history (peak and rms over the
    previous step, peak so far; rad/s), which lets a policy react to how the last release went."""

    hub_angle: float
    hub_rate: float
    hub_accel: float
    t: float
    tip_radii: np.ndarray
    elastic: float
    released_fraction: float
    time_budget: float
    releases_left: float
    boom_length: float
    stowed_elastic: float
    last_action: np.ndarray
    step_peak_rate: float = 0.0
    step_rms_rate: float = 0.0
    episode_peak_rate: float = 0.0


@dataclass(frozen=True)
class ObsTerm:
    name: str
    value: Callable[[Snapshot], float]
    meaning: str


OBSERVATION = (
    ObsTerm("hub_angle", lambda s: s.hub_angle / math.pi, "hub rotation angle / pi"),
    ObsTerm("hub_rate", lambda s: s.hub_rate / RATE_SCALE, f"hub angular rate / {RATE_SCALE:g} rad/s"),
    ObsTerm("hub_accel", lambda s: s.hub_accel / ACCEL_SCALE, f"hub angular acceleration / {ACCEL_SCALE:g} rad/s^2"),
    ObsTerm("released_fraction", lambda s: s.released_fraction, "released particles / releasable particles"),
    ObsTerm("time_used", lambda s: s.t / s.time_budget, "simulated time / time budget"),
    ObsTerm("time_left", lambda s: max(0.0, 1.0 - s.t / s.time_budget), "1 - time_used, at least 0"),
    ObsTerm("releases_left", lambda s: s.releases_left, "decisions left / max_releases"),
    ObsTerm("tip_radius_mean", lambda s: float(s.tip_radii.mean()) / s.boom_length, "mean tip radius / boom length"),
    ObsTerm("tip_radius_spread", lambda s: float(s.tip_radii.std()) / s.boom_length,
            "standard deviation of tip radii / boom length"),
    ObsTerm("elastic_energy", lambda s: s.elastic / s.stowed_elastic, "stored elastic energy / stowed elastic energy"),
    ObsTerm("last_length_action", lambda s: float(s.last_action[0]), "previous a[0] (0 at reset)"),
    ObsTerm("last_delay_action", lambda s: float(s.last_action[1]), "previous a[1] (0 at reset)"),
    ObsTerm("step_peak_rate", lambda s: s.step_peak_rate / RATE_SCALE,
            f"largest hub rate magnitude during the previous step / {RATE_SCALE:g} rad/s (0 at reset)"),
    ObsTerm("step_rms_rate", lambda s: s.step_rms_rate / RATE_SCALE,
            f"rms hub rate during the previous step / {RATE_SCALE:g} rad/s (0 at reset)"),
    ObsTerm("episode_peak_rate", lambda s: s.episode_peak_rate / RATE_SCALE,
            f"largest hub rate magnitude so far in the episode / {RATE_SCALE:g} rad/s"),
)
OBS_NAMES = tuple(term.name for term in OBSERVATION)


def observe(snap: Snapshot) -> np.ndarray:
    """The observation vector of a snapshot: every term in order, float32, clipped to +-OBS_BOUND."""
    obs = np.array([term.value(snap) for term in OBSERVATION], dtype=np.float32)
    return np.clip(obs, -OBS_BOUND, OBS_BOUND)


def rate_history(t_now: float, times: np.ndarray, rates: np.ndarray, n: int) -> np.ndarray:
    """The hub rate at t_now - k * HISTORY_SPACING, k = 1..n (linear between samples; 0 before t = 0 and before
    the first sample), / RATE_SCALE, float32: a short waveform of the hub before the decision, from which a policy
    can read the phase and the period of its oscillation."""
    if n == 0:
        return np.zeros(0, np.float32)
    lags = t_now - HISTORY_SPACING * np.arange(1, n + 1)
    keep = np.isfinite(rates)
    t, r = np.concatenate([[0.0], times[keep]]), np.concatenate([[0.0], rates[keep]])
    vals = np.where(lags >= 0.0, np.interp(lags, t, r, left=0.0), 0.0) / RATE_SCALE
    return np.clip(vals, -OBS_BOUND, OBS_BOUND).astype(np.float32)


def history_names(n: int) -> tuple[str, ...]:
    """Names of the n rate-history terms, appended after OBS_NAMES."""
    return tuple(f"hub_rate_lag_{k}" for k in range(1, n + 1))


def docstring_table() -> str:
    """The observation table of the environment's docstring."""
    rows = [f"    | {k} | {t.name} | {t.meaning} |" for k, t in enumerate(OBSERVATION)]
    return "\n".join(["    | index | name | meaning |", "    |---|---|---|", *rows])
