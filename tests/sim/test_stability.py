"""Fast subset of the stability suite: stable with bounded energy, or a clear error; never non-finite."""

import dataclasses

import pytest

from sim.reports.stability import CASES, run_case

FAST = {
    "everything released at t = 0": 0.3,
    "EA x1e4": 0.02,
    "zero damping": 0.3,
    "friction x1000 (hub sticks)": 0.3,
    "hub inertia x0.01": 0.3,
    "8 particles per boom": 0.5,
    "step 0.9x estimated limit": 0.2,
    "step 2x estimated limit": 0.2,
    "in-plane gravity 9.81 m/s^2": 0.2,
    "contact stiffness x100": 0.2,
}
BY_NAME = {c.name: c for c in CASES}


# The explicit stepper is stable within its step bound on every case; beyond it, and for the cyclic
# reduction of an asymmetric scene, the outcome is a clear stop. RATTLE may be stopped by the energy-balance guard
# (the measured laws make it gain energy): stable or stopped, never non-finite.
EXPECTED_VERLET = {"verlet_cyclic": {"step 2x estimated limit": "diverged", "in-plane gravity 9.81 m/s^2": "refused"},
                   "verlet_lanes": {"step 2x estimated limit": "diverged"}}
REFUSED = {"in-plane gravity 9.81 m/s^2"}


@pytest.mark.parametrize("name", sorted(FAST))
@pytest.mark.parametrize("stepper", ["verlet_cyclic", "verlet_lanes", "rattle_cyclic"])
def test_case_is_stable_or_fails_clearly(name, stepper):
    case = dataclasses.replace(BY_NAME[name], t_end=FAST[name])
    out = run_case(case, stepper)  # asserts finiteness of every output
    if stepper in EXPECTED_VERLET:
        assert out.status == EXPECTED_VERLET[stepper].get(name, "stable"), out.message
    else:
        assert (out.status == "refused") == (name in REFUSED), out.message
    if out.status == "stable":
        # bounded: within the guard's budget (1.5 x: releases add at most ~25 % through the clamp
        # discretization; anything beyond is numerical and stops the run)
        assert out.max_energy_ratio < 1.5
    elif out.status == "diverged":
        assert "diverged at t =" in out.message and "stable limit" in out.message
    else:
        assert "breaks the symmetry" in out.message, out.message


def test_twice_the_limit_diverges_and_below_it_does_not():
    assert run_case(dataclasses.replace(BY_NAME["step 2x estimated limit"], t_end=0.2),
                    "verlet_cyclic").status == "diverged"
    assert run_case(dataclasses.replace(BY_NAME["step 0.9x estimated limit"], t_end=0.2),
                    "verlet_cyclic").status == "stable"


@pytest.mark.parametrize("name", ["membrane thickness x0.1", "membrane E x10", "membrane step 1.1x estimated limit"])
def test_membrane_case_is_stable_or_fails_clearly(name):
    out = run_case(dataclasses.replace(BY_NAME[name], t_end=0.1), "verlet")
    if out.status == "stable":
        assert out.max_energy_ratio < 1.5
    else:
        assert out.status == "diverged" and "diverged at t =" in out.message, out.message
