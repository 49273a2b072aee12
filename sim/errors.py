"""Exceptions raised by the simulator."""

from __future__ import annotations

import math

import numpy as np


def is_real(x) -> bool:
    """A finite real number, Python's or numpy's (a bool is not a number here)."""
    return not isinstance(x, bool | np.bool_) and isinstance(x, int | float | np.integer | np.floating) \
        and math.isfinite(x)


class SceneError(ValueError):
    """A scene or schedule value is invalid; the message names the field, its value and the allowed range."""

    def __init__(self, field: str, value: object, allowed: str):
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(f"{field} = {value!r} is invalid: allowed {allowed}")


class SimulationDiverged(RuntimeError):
    """The integration became unstable; raised before any non-finite value is returned.

    Attributes name the simulated time (s), the term that tripped the guard, the particle (boom, index) and
    what to change; boom -1 means the membrane (node or spring index).
    """

    def __init__(self, time: float, term: str, particle: tuple[int, int], detail: str, advice: str):
        self.time, self.term, self.particle, self.detail, self.advice = time, term, particle, detail, advice
        where = (f"membrane item {particle[1]}" if particle[0] < 0
                 else f"boom {particle[0]}, particle {particle[1]}")
        super().__init__(f"simulation diverged at t = {time:.6g} s in term '{term}' at {where}: {detail}. {advice}")


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during a parallel or batched map or an ensemble. ``results``: the map's results in task order, None
    where a task had not finished; ``ensemble``: the finished replicas as an Ensemble (set by ``ensemble``), or
    None."""

    def __init__(self, results: list, ensemble=None):
        super().__init__("interrupted")
        self.results = results
        self.ensemble = ensemble


class Cancelled(Exception):
    """Raised in a batched task when its batch was cancelled (Ctrl-C in the thread that waits for the batch)."""
