"""Closed-loop hand-made rules: settle-then-release and a zero-vibration input shaper."""

from __future__ import annotations

import math

import numpy as np

from deploy_env.observations import RATE_SCALE

from .base import I_RATE, Agent, EnvFacts


class SettleThenRelease(Agent):
    """Wait for the vibration a release causes to decay below ``threshold`` rad/s, within the time budget.

    Decisions come right after a release, before the hub has reacted, so the agent predicts the amplitude the
    release just excited as ``gain`` x released length (rad/s per m; ~50-70 for the paper's boom, from the
    paper-schedule run) plus the observed residual, and its decay as exp(-zeta omega_1 t) with the deployed
    cantilever's first mode (zeta and omega_1 from the scene unless given): delay = ln(A / threshold) /
    (zeta omega_1), clipped to the environment's range.
    Lengths: an equal share of what remains over the releases left.
    """

    name = "settle_then_release"

    def __init__(self, facts: EnvFacts, threshold: float = 2.0, gain: float = 60.0, zeta: float | None = None,
                 omega1: float | None = None):
        super().__init__(facts)
        zeta = facts.damping_ratio if zeta is None else zeta
        omega1 = facts.first_mode if omega1 is None else omega1
        self.threshold, self.gain, self.rate_decay = threshold, gain, zeta * omega1
        self._released_before = 0.0

    def decide(self, obs):
        k = self.decision_index(obs)
        left = self.facts.max_releases - k
        remaining = self.remaining_length(obs)
        if k == 0:
            self._released_before = 0.0
            return 1.0 / left, 0.0
        just_released = self.facts.boom_length - remaining - self._released_before
        self._released_before = self.facts.boom_length - remaining
        amplitude = self.gain * just_released + abs(float(obs[I_RATE])) * RATE_SCALE
        delay = max(0.0, math.log(max(amplitude, 1e-12) / self.threshold)) / self.rate_decay
        return 1.0 / left, delay


def hub_period(scene, length: float, horizon: float = 2.0) -> float:
    """Dominant period (s) of the hub rate after releasing ``length`` m of every boom from the stowed state:
    the spectral peak of a probe run (the environment's own stepper)."""
    from sim import Simulator

    s = Simulator(scene)
    s.release(length)
    s.advance(horizon)
    r = s.results()
    w = r.hub_rate - r.hub_rate.mean()
    spec = np.abs(np.fft.rfft(w * np.hanning(len(w))))
    freqs = np.fft.rfftfreq(len(w), d=float(np.mean(np.diff(r.t))))
    k = 1 + int(np.argmax(spec[1:]))
    return 1.0 / float(freqs[k])


class ZeroVibrationShaper(Agent):
    """Input shaping (Singer & Seering's zero-vibration shaper) applied to the release sequence.

    The first release of ``first_length`` excites the hub's dominant oscillation; releasing the same length
    half a period later excites it again in anti-phase and cancels much of it. The period is measured once
    from the scene (hub_period: a probe run of the first release). The rest is released ``final_delay`` s
    later. The unrolling is not linear, so cancellation is partial; the optimizer and PPO must beat this.
    """

    name = "zv_shaper"

    def __init__(self, facts: EnvFacts, scene, first_length: float = 0.15, final_delay: float = 0.5):
        super().__init__(facts)
        self.first_length, self.final_delay = first_length, final_delay
        self.half_period = 0.5 * hub_period(scene, first_length)

    def decide(self, obs):
        k = self.decision_index(obs)
        remaining = max(self.remaining_length(obs), 1e-12)
        if k == 0:
            return self.first_length / remaining, 0.0
        if k == 1:
            return self.first_length / remaining, self.half_period
        return 1.0, self.final_delay


def make_settle_then_release(ctx, arg):
    """Agent factory: wait for the vibration to decay, then release."""
    return SettleThenRelease(ctx.facts)


def make_zv_shaper(ctx, arg):
    """Agent factory: the zero-vibration input shaper on the hub's period."""
    return ZeroVibrationShaper(ctx.facts, ctx.scene)
