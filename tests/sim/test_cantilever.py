"""Straight clamped cantilever (Table 1 boom, constant EI = 0.0879 N m^2) against Euler-Bernoulli theory."""

import math

import numpy as np
import pytest

import sim
from sim.statics import natural_frequencies, solve_static

EI = 0.0879
L = 0.826
F_ANALYTIC = 1.5730  # Hz, 1.8751^2 sqrt(EI / (rho A L^4)) / (2 pi) with Table 1 values


def _lateral_tip(s):
    # boom 0 root tangent is +y; its lateral (root-frame y) direction is -x
    return -(s.pos[0, -1, 0] - s.model.stowed[0, -1, 0])


def test_analytic_reference_value():
    rho_a = 3178 * 7.52e-6
    f = 1.8751040687**2 * math.sqrt(EI / (rho_a * L**4)) / (2 * math.pi)
    assert f == pytest.approx(F_ANALYTIC, abs=5e-5)


def test_static_tip_deflection():
    """P L^3 / 3 EI within 0.5 %; the half-hinge clamp predicts an error of 1/(2 n^2) = 0.05 % at n = 31."""
    s = sim.Simulator("cantilever")
    solve_static(s)
    P = 1e-3
    expected = P * L**3 / (3 * EI)
    assert _lateral_tip(s) == pytest.approx(expected, rel=5e-3)
    assert _lateral_tip(s) / expected - 1 == pytest.approx(1 / (2 * 31**2), abs=1e-4)


def test_first_frequency_and_second_order_convergence():
    errs = {n: natural_frequencies(sim.Simulator("cantilever", particles=n), 1)[0] / F_ANALYTIC - 1
            for n in (16, 32, 64)}
    assert abs(errs[32]) < 5e-3
    order_1 = math.log2(abs(errs[16]) / abs(errs[32]))
    order_2 = math.log2(abs(errs[32]) / abs(errs[64]))
    # second order in element length: halving l0 divides the error by ~4 (measured 4.2 and 3.8)
    assert order_1 > 1.8 and order_2 > 1.8


def _released_from_static(**overrides):
    """Cantilever deflected statically by the tip force, then released with the force removed."""
    loaded = sim.Simulator("cantilever", **overrides)
    solve_static(loaded)
    free = sim.Simulator("cantilever", **{"loads.tip_force": (0.0, 0.0), **overrides})
    free.set_state(pos=loaded.pos)
    return free


def _zero_crossings(t, y):
    idx = np.nonzero(np.signbit(y[1:]) != np.signbit(y[:-1]))[0]
    return t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])


@pytest.mark.slow
def test_integrated_frequency_matches_modal_frequency():
    s = _released_from_static(**{"run.sample_dt": 2e-4})
    s.advance(2.0)
    r = s.results()
    y = -(r.tip[:, 0, 0] - s.model.stowed[0, -1, 0])
    zc = _zero_crossings(r.t, y)
    period = 2 * np.mean(np.diff(zc))
    f_modal = natural_frequencies(sim.Simulator("cantilever"), 1)[0]
    # Verlet's phase error (omega dt)^2/24 is 1e-10 here; the tolerance covers the mixing of higher modes
    # in the zero crossings (the static shape is 97 % first mode).
    assert 1 / period == pytest.approx(f_modal, rel=1e-3)
    assert 1 / period == pytest.approx(F_ANALYTIC, rel=5e-3)


@pytest.mark.slow
def test_damping_ratio_by_logarithmic_decrement():
    """Half-cycle amplitudes (largest |y| between zero crossings) decay as exp(-zeta omega t); the slope of
    ln A against t over 5 cycles gives zeta. The first half cycle is skipped: the higher modes in the static
    shape decay faster there."""
    s = _released_from_static(**{"booms.damping_ratio": 0.035, "booms.axial_damping_ratio": 0.1,
                                 "run.sample_dt": 2e-4})
    s.advance(3.4)
    r = s.results()
    y = -(r.tip[:, 0, 0] - s.model.stowed[0, -1, 0])
    zc = _zero_crossings(r.t, y)
    amps, times = [], []
    for a, b in zip(zc[:-1], zc[1:], strict=True):
        w = (r.t > a) & (r.t < b)
        k = np.argmax(np.abs(y[w]))
        amps.append(abs(y[w][k]))
        times.append(r.t[w][k])
    slope = np.polyfit(times[1:], np.log(amps[1:]), 1)[0]
    omega_d = math.pi / np.mean(np.diff(zc))
    zeta = -slope / math.hypot(omega_d, slope)
    # the calibration is analytic (alpha = 2 zeta omega_1); 5 % covers the discrete omega_1 (-0.09 %) and
    # the residual higher-mode content of the amplitudes
    assert len(amps) >= 9
    assert zeta == pytest.approx(0.035, rel=0.05)
