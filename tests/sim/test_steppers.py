"""Steppers: the cyclic reduction is exact for symmetric scenes and refused otherwise; ``auto`` resolves."""

import numpy as np
import pytest

import sim
from sim.autostep import resolve_stepper


def test_cyclic_matches_full_stepper_before_round_off_grows():
    """Both integrate the same equations; the full six-boom run only differs by round-off, which the
    deployment amplifies (by ~e per 10 ms with the constant law). Over the first 50 ms they agree to 1e-6."""
    kw = {"booms.ei_law": "constant", "t_end": 0.05}
    full = sim.simulate("booms_rotatable_hub", stepper="verlet", **kw)
    cyc = sim.simulate("booms_rotatable_hub", stepper="verlet_cyclic", **kw)
    assert np.array_equal(full.t, cyc.t)
    scale = np.abs(full.hub_rate).max()
    assert np.max(np.abs(full.hub_rate - cyc.hub_rate)) < 1e-6 * scale
    assert np.max(np.abs(full.tip - cyc.tip)) < 1e-6
    assert cyc.energy[-1, 0] == pytest.approx(full.energy[-1, 0], rel=1e-6)


def test_cyclic_refused_for_asymmetric_scene():
    with pytest.raises(sim.SceneError, match="in-plane gravity"):
        sim.Simulator("booms_fixed_hub", stepper="verlet_cyclic", **{"loads.gravity": (1.0, 0.0, -9.81)})
    with pytest.raises(sim.SceneError, match="count = 1"):
        sim.Simulator("cantilever", stepper="verlet_cyclic")


def test_auto_picks_cyclic_only_when_exact():
    assert resolve_stepper(sim.load_scene("booms_rotatable_hub")) == "verlet_cyclic"
    assert resolve_stepper(sim.load_scene("cantilever")) == "verlet"
    tilted = sim.load_scene("booms_fixed_hub").replace(**{"loads.gravity": (0.5, 0.0, -9.81)})
    assert resolve_stepper(tilted) == "verlet"
    assert sim.simulate("booms_rotatable_hub", t_end=0.01).stepper == "verlet_cyclic"


def test_auto_with_tolerance_picks_the_fastest_stepper_that_meets_it():
    """Constant EI: RATTLE's first-step peak is within 1 % of the quarter-step reference, so a 5 % tolerance
    takes it. Paper law: RATTLE trips the energy guard and the explicit stepper's error sits at the floor of the
    ill-conditioned problem (several per cent): 50 % takes Verlet, 0.1 % is refused naming the field."""
    from sim.autostep import candidates, measured_errors

    const = sim.load_scene("booms_rotatable_hub").replace(**{"booms.ei_law": "constant", "run.tolerance": 0.05})
    errors = dict(measured_errors(const))
    assert errors["rattle_cyclic"] < 0.01 and resolve_stepper(const) == "rattle_cyclic"
    paper = sim.load_scene("booms_rotatable_hub").replace(**{"run.tolerance": 0.5})
    errors = dict(measured_errors(paper))
    assert errors["rattle_cyclic"] == float("inf") and resolve_stepper(paper) == "verlet_cyclic"
    with pytest.raises(sim.SceneError, match="run.tolerance"):
        resolve_stepper(paper.replace(**{"run.tolerance": 1e-3}))
    assert sim.Simulator(const).stepper == "rattle_cyclic"
    assert candidates(sim.load_scene("membrane_fixed_hub")) == ["verlet"]
