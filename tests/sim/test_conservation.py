"""Free hub, no friction, no damping: angular momentum is conserved through the releases and energy stays
within a bounded band."""

import numpy as np
import pytest

import sim
from sim.kernels import layout as L

CONSERVATIVE = {"hub.friction_coefficient": 0.0, "booms.damping_ratio": 0.0, "booms.axial_damping_ratio": 0.0}


@pytest.fixture(scope="module")
def conservative_run():
    return sim.simulate("booms_rotatable_hub", t_end=2.6, **CONSERVATIVE, **{"booms.ei_law": "constant"})


def test_active_terms_of_conservative_scene(conservative_run):
    assert conservative_run.active_terms == ("boom_axial", "boom_bending", "boom_root_clamp", "hub_contact",
                                             "hub_rotation")


def test_angular_momentum_conserved_through_releases(conservative_run):
    r = conservative_run
    j = r.energy[:, L.E_ANGULAR_MOMENTUM]  # total J starts at 0; scale by the hub's largest |I w|
    i_w = np.max(np.abs(2.05e-3 * r.hub_rate))
    assert len(r.releases) == 3
    assert np.max(np.abs(j - j[0])) <= 1e-9 * i_w
    assert r.angular_momentum_error() <= 1e-9


def test_energy_bounded(conservative_run):
    """Velocity Verlet conserves a modified energy: the error is bounded, O((omega dt)^2) on the fast axial
    and contact modes that carry a little energy. Bound: 2 % of the mechanical energy (measured 0.6 % with
    the cyclic and 1.1 % with the full stepper), after removing the release jumps of the clamp
    discretization, which are reported separately. (The discontinuous `paper` law makes it 8-12 %: the force
    jumps at pi/30 and pi/9 cost O(dt) at every crossing; see docs/stability.md.)"""
    r = conservative_run
    assert r.energy_error() < 2e-2
    assert abs(r.release_energy_jumps[0]) < 1e-12  # releasing from the stowed state is energy-continuous


def test_energy_error_second_order_in_dt():
    """A quarter of the step divides the energy error by ~16 on a single release (no clamp-node changes);
    measured 15.7, bound 8 (order > 1.5)."""
    errs = []
    for dt in (4e-6, 1e-6):
        r = sim.simulate("booms_rotatable_hub", schedule="0:0.215", t_end=0.3, dt=dt, **CONSERVATIVE,
                         **{"booms.ei_law": "constant", "hub.contact": False})
        errs.append(r.energy_error())
    assert errs[0] / errs[1] > 8.0
