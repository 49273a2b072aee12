"""The paper's boom scenes (Tables 1-2) run to 4 s: final radius, overshoot after each release, hub sense."""

import numpy as np
import pytest

import sim
from sim.kernels import layout as L

STRAIGHT_TIP_RADIUS = np.hypot(0.065 + 0.0055 / 2, 0.826)  # tangential root at R + t/2: 0.8288 m


# The paper's ideal (symmetric) geometry: these are checks of the model against the paper's statements about
# settled and sign-definite quantities, not statistics of the chaotic peaks (tests/sim/test_ensemble.py).
FIXED = sim.load_scene("booms_fixed_hub").ideal()
ROTATABLE = sim.load_scene("booms_rotatable_hub").ideal()


@pytest.fixture(scope="module")
def fixed():
    return sim.simulate(FIXED)


@pytest.fixture(scope="module")
def rotatable():
    return sim.simulate(ROTATABLE)


def _last_period(r, t_end):
    # one period of the first mode (1.57 Hz) before t_end: the deployed booms still ring
    return (r.t > t_end - 1 / 1.573) & (r.t <= t_end + 1e-9)


def test_rotatable_final_tip_radius(rotatable):
    r = rotatable
    assert r.t[-1] == pytest.approx(4.0)
    assert np.all(np.isfinite(r.tip))
    assert np.mean(r.tip_radius[_last_period(r, 4.0)]) == pytest.approx(STRAIGHT_TIP_RADIUS, rel=0.02)


def test_fixed_final_tip_radius(fixed):
    """At 4 s the fixed-hub booms still ring after the third release (zeta = 0.035 decays with a 2.9 s time
    constant, so 1.7 s after it the ringing keeps 56 % of its amplitude): the radius swings by 10-15 % below
    straight and a few per cent above, and the mean over the last period, shortened by the ringing, is a chaotic
    output (the six booms ring out of phase in the full model; -2 to -5 % on builds that differ in the last bit):
    it is only bounded, within 10 %. Let run to 8 s (14 % of the amplitude left), the mean over the last period is
    within 0.5 % of the straight boom."""
    r = fixed
    assert np.mean(r.tip_radius[_last_period(r, 4.0)]) == pytest.approx(STRAIGHT_TIP_RADIUS, rel=0.10)
    long = sim.simulate(FIXED, t_end=8.0)
    assert np.mean(long.tip_radius[_last_period(long, 8.0)]) == pytest.approx(STRAIGHT_TIP_RADIUS, rel=0.005)


def test_schedule_rounding_reported(fixed):
    reps = fixed.releases
    assert [rp.particles for rp in reps] == [8, 13, 10]
    assert sum(rp.particles for rp in reps) == 31
    assert abs(sum(rp.rounding for rp in reps)) < 0.5 * 0.826 / 31


def test_fixed_hub_overshoots_after_each_release(fixed):
    """After each release the mean tip radius passes above the level it settles at before the next step."""
    r = fixed
    radius = r.tip_radius.mean(axis=1)
    ends = [rp.time for rp in r.releases[1:]] + [4.0]
    for rp, end in zip(r.releases, ends, strict=True):
        window = (r.t > rp.time) & (r.t <= end)
        settled = np.mean(radius[(r.t > end - 0.2) & (r.t <= end)])
        assert radius[window].max() > settled * 1.03
    assert np.all(r.hub_angle == 0.0)


def test_rotatable_hub_turns_against_unrolling(rotatable):
    """Booms unroll clockwise (their angular momentum is negative); the hub turns counter-clockwise."""
    r = rotatable
    j = r.energy[:, L.E_ANGULAR_MOMENTUM]
    hub_share = (2.05e-3) * r.hub_rate
    first = (r.t > 0) & (r.t < 0.05)
    booms_share = j[first] - hub_share[first]  # the rest of J: booms (free and riding)
    assert np.mean(booms_share) < 0
    assert np.mean(r.hub_rate[first]) > 0
    assert r.hub_angle[-1] > 0
