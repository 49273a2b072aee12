"""Divergence guard: an unstable step stops with SimulationDiverged naming time, term, particle and advice,
and nothing non-finite is ever returned."""

import numpy as np
import pytest

import sim


def test_stable_step_bound_is_near_axial_limit():
    m = sim.build_model(sim.load_scene("booms_rotatable_hub"))
    # 2 / (2 sqrt(k/m)) for the axial chain alone is 7.43e-6 s; contact, bending and the dashpot lower it
    assert 5.5e-6 < m.stable_dt < 7.43e-6


@pytest.mark.parametrize("stepper", ["verlet", "verlet_lanes"])
@pytest.mark.parametrize("factor", [2.0, 1.1])
def test_step_beyond_limit_raises_clear_error(factor, stepper):
    m = sim.build_model(sim.load_scene("booms_rotatable_hub"))
    s = sim.Simulator("booms_rotatable_hub", dt=factor * m.stable_dt, stepper=stepper)
    s.release(0.826)
    with pytest.raises(sim.SimulationDiverged) as exc:
        s.advance(0.05)
    e = exc.value
    assert e.term in ("boom_axial", "state", "energy")
    assert "stable limit" in str(e) and "run.dt" in str(e)
    assert 0 <= e.particle[0] < 6 and 0 <= e.particle[1] < 32
    r = s.results()
    for arr in (r.t, r.hub_angle, r.hub_rate, r.tip, r.energy):
        assert np.all(np.isfinite(arr))
    with pytest.raises(sim.SimulationDiverged):
        s.advance(0.06)


@pytest.mark.parametrize("stepper", ["verlet", "verlet_lanes"])
def test_step_below_limit_stays_stable(stepper):
    m = sim.build_model(sim.load_scene("booms_rotatable_hub"))
    s = sim.Simulator("booms_rotatable_hub", dt=0.9 * m.stable_dt, stepper=stepper)
    s.release(0.826)
    s.advance(0.05)
    assert np.all(np.isfinite(s.pos))
