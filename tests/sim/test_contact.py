"""Boom-boom and membrane-hub contact: exact gradients, no net force or torque, bounded interpenetration, and
the energy and angular-momentum balances of whole runs with contact."""

import math

import numpy as np
import pytest

import sim
from sim.errors import SceneError
from sim.kernels import layout as L
from sim.kernels.contact import (
    boom_contact_energy,
    boom_contact_forces,
    contact_tuple,
    membrane_boom_energy,
    membrane_boom_forces,
    membrane_hub_energy,
    membrane_hub_forces,
    rebuild_membrane_pairs,
    rebuild_pairs,
)
from sim.model.assemble import build_model

BOOMS_ON = {"contact.booms": True}


@pytest.fixture(scope="module")
def model():
    return build_model(sim.load_scene("booms_rotatable_hub").replace(**BOOMS_ON))


def _two_chords(gap, offset):
    """Boom 1's particle 1 at ``offset`` from the middle of boom 0's chord 0-1 (3 particles per boom)."""
    pos = np.zeros((2, 3, 2))
    pos[0, :, 0] = [0.0, 0.02, 0.04]
    pos[1, :, 0] = [-0.05, 0.01, 0.05]
    pos[1, :, 1] = [0.03, offset, 0.03]
    return pos


def _forces(pos, vel, params, con, riding=0):
    """Contact forces with the first ``riding`` particles of each boom on the hub; (F, torque on the hub)."""
    fs = np.full(2, riding, dtype=np.int64)
    F = np.zeros_like(pos)
    rebuild_pairs(pos, fs, params, con)
    tau = boom_contact_forces(pos, vel, fs, params, F, con)
    return F, tau


def test_boom_contact_force_is_minus_the_energy_gradient(model):
    params = model.params.copy()
    gap = params[L.P_BOOM_GAP]
    pos = _two_chords(gap, 0.6 * gap)
    con = contact_tuple(2, 3, True)
    F, _ = _forces(pos, np.zeros_like(pos), params, con)
    assert con[L.C_META][L.CM_N] > 0
    fs0 = np.zeros(2, dtype=np.int64)
    assert boom_contact_energy(pos, fs0, params, con, True) == pytest.approx(
        boom_contact_energy(pos, fs0, params, con, False), rel=1e-14)  # the list holds every pair in contact
    h = 1e-8
    for b, i, d in [(1, 1, 0), (1, 1, 1), (0, 0, 1), (0, 1, 1), (0, 1, 0)]:
        up, dn = pos.copy(), pos.copy()
        up[b, i, d] += h
        dn[b, i, d] -= h
        e_up = boom_contact_energy(up, fs0, params, con, True)
        grad = (e_up - boom_contact_energy(dn, fs0, params, con, True)) / (2 * h)
        # central difference of a C2-in-the-bulk energy: error ~ h^2 f'''; 1e-6 of the force scale
        assert F[b, i, d] == pytest.approx(-grad, rel=1e-6, abs=1e-6 * np.abs(F).max())


def test_boom_contact_has_no_net_force_or_torque(model):
    """All free: forces sum to zero and so do their torques. With the first particle of each boom riding on the
    hub, the torque its share exerts on the hub closes the balance."""
    rng = np.random.default_rng(3)
    params = model.params.copy()
    gap = params[L.P_BOOM_GAP]
    for _ in range(20):
        pos = _two_chords(gap, rng.uniform(0.1, 0.8) * gap) + rng.normal(0, 0.05 * gap, (2, 3, 2))
        vel = rng.normal(0, 1.0, (2, 3, 2))
        F, tau = _forces(pos, vel, params, contact_tuple(2, 3, True))
        scale = np.abs(F).max()
        assert scale > 0 and tau == 0.0
        assert np.abs(F.sum(axis=(0, 1))).max() < 1e-12 * scale
        torque = np.sum(pos[..., 0] * F[..., 1] - pos[..., 1] * F[..., 0])
        assert abs(torque) < 1e-12 * scale
        F1, tau1 = _forces(pos, vel, params, contact_tuple(2, 3, True), riding=1)
        assert np.all(F1[:, 0] == 0.0)
        torque1 = np.sum(pos[..., 0] * F1[..., 1] - pos[..., 1] * F1[..., 0])
        assert abs(torque1 + tau1) < 1e-12 * scale * 0.1


def test_pressed_booms_stay_apart(model):
    """A particle of one boom thrown at 15 m/s (a tip's speed at the bundled runs' largest hub rate, ~20 rad/s x
    0.8 m) at another boom's chord that does not give way penetrates less than 10 % of the boom thickness:
    v sqrt(m / k) = 0.32 mm plus the softer quadratic onset (measured 0.47 mm, 8.5 %)."""
    params = model.params.copy()
    gap = params[L.P_BOOM_GAP]
    m = model.mass[1]
    pos = _two_chords(gap, gap * 1.05)
    vel = np.zeros_like(pos)
    vel[1, 1, 1] = -15.0
    con = contact_tuple(2, 3, True)
    dt = 0.5 * model.stable_dt
    deepest = 0.0
    F, _ = _forces(pos, vel, params, con)
    for _ in range(4000):  # velocity Verlet of the moving particle against the fixed chord
        vel[1, 1] += 0.5 * dt * F[1, 1] / m
        pos[1, 1] += dt * vel[1, 1]
        F, _ = _forces(pos, vel, params, con)
        vel[1, 1] += 0.5 * dt * F[1, 1] / m
        deepest = max(deepest, con[L.C_META][L.CM_MAX_PEN])
        if vel[1, 1, 1] > 0 and pos[1, 1, 1] > gap * 1.05:
            break
    assert 0.0 < deepest < 0.1 * model.scene.booms.thickness
    assert vel[1, 1, 1] > 0  # bounced
    # damped impact: the rebound speed is below the impact speed, and not absorbed completely
    assert 0.3 * 15.0 < vel[1, 1, 1] < 15.0


def test_boom_contact_run_balances_energy_and_angular_momentum():
    """No friction or damping (contact dashpot off too), constant EI: booms touch, yet the total angular momentum
    is conserved to round-off and the energy error stays within test_conservation's 2 % bound for Verlet
    (measured 0.5 %): the contact force is conservative and central."""
    conservative = {"hub.friction_coefficient": 0.0, "booms.damping_ratio": 0.0, "booms.axial_damping_ratio": 0.0,
                    "booms.ei_law": "constant", "contact.damping_ratio": 0.0}
    s = sim.load_scene("booms_rotatable_hub").replace(**BOOMS_ON, **conservative)
    x = sim.Simulator(s)
    for t, length in s.schedule.releases:
        x.advance(t)
        x.release(length)
    x.advance(2.6)
    res = x.results()
    assert x.contact_info()["boom_contact_steps"] > 0
    assert res.angular_momentum_error() <= 1e-9
    assert res.energy_error() < 2e-2


def test_contact_run_does_not_depend_on_how_it_is_split():
    """With every contact on, one advance() call and thirty give the same trajectory to the last bit: the
    candidate lists and the arming change only inside the kernel, never through energies() or a call boundary."""
    s = sim.load_scene("booms_rotatable_hub").replace(**BOOMS_ON)
    one, many = sim.Simulator(s), sim.Simulator(s)
    for x in (one, many):
        x.release(0.4)
    one.advance(0.3)
    for k in range(1, 31):
        many.advance(0.01 * k)
        many.energies()
    assert np.array_equal(one.pos, many.pos) and one.hub_rate == many.hub_rate
    assert one.contact_info()["boom_contact_steps"] > 0
    assert one.results().summary()["contact"]["boom_max_penetration_of_thickness"] < 0.1  # in summary.json


def test_contact_terms_listed_and_cyclic_refused():
    s = sim.load_scene("booms_rotatable_hub").ideal()
    assert "boom_contact" not in build_model(s).active_terms
    assert "boom_contact" in build_model(s.replace(**BOOMS_ON)).active_terms
    with pytest.raises(SceneError, match="contact.booms"):
        sim.Simulator(s.replace(**BOOMS_ON, **{"run.stepper": "verlet_cyclic"}))
    with pytest.raises(SceneError, match="contact.membrane_hub"):
        s.replace(**{"contact.membrane_hub": True})


def test_stowed_coil_starts_out_of_contact():
    """The contact gap leaves the discretized stowage (chords inside the coil's arcs) free of contact for any
    draw of the stowage tolerances."""
    base = sim.load_scene("booms_rotatable_hub").replace(**BOOMS_ON)
    for seed in range(10):
        m = build_model(base.with_seed(seed))
        pos = m.stowed
        fs = np.zeros(m.n_booms, dtype=np.int64)  # every particle and chord taking part
        con = contact_tuple(m.n_booms, m.n_particles, True)
        rebuild_pairs(pos, fs, m.params, con)
        assert boom_contact_energy(pos, fs, m.params, con, False) == 0.0
        assert boom_contact_energy(pos, fs, m.params, con, True) == 0.0


def test_membrane_node_driven_into_the_hub_stays_out():
    """A free membrane node thrown at the hub at 5 m/s is pushed back out; its force is radial and is minus the
    gradient of the contact energy."""
    s = sim.load_scene("membrane_rotatable_hub").replace(**{"contact.membrane_hub": True})
    m = build_model(s)
    params = m.params
    rh = s.hub.radius
    mass = np.array([m.membrane.mass.min()])
    x = np.array([[rh * 1.001, 0.0, 0.0]])
    v = np.array([[-5.0, 0.0, 0.0]])
    f = np.zeros_like(x)
    mem = (x, v, f, x.copy(), mass, np.ones(1, dtype=np.int64))
    con = contact_tuple(1, 1, False)
    dt = 0.5 * m.stable_dt
    deepest = 0.0
    for _ in range(20000):
        f[:] = 0.0
        membrane_hub_forces(mem, params, con)
        v += 0.5 * dt * f / mass[:, None]
        x += dt * v
        f[:] = 0.0
        membrane_hub_forces(mem, params, con)
        v += 0.5 * dt * f / mass[:, None]
        deepest = max(deepest, rh - math.hypot(x[0, 0], x[0, 1]))
        if v[0, 0] > 0 and x[0, 0] > rh:
            break
    assert v[0, 0] > 0 and x[0, 0] > rh
    assert 0.0 < deepest < 0.1 * s.booms.thickness
    # gradient check at a penetrating position
    x[:] = [[0.9 * rh, 0.3 * rh, 0.01]]
    f[:] = 0.0
    v[:] = 0.0
    membrane_hub_forces(mem, params, con)
    h = 1e-9
    for d in range(3):
        up, dn = x.copy(), x.copy()
        up[0, d] += h
        dn[0, d] -= h
        grad = (membrane_hub_energy((up,) + mem[1:], params) - membrane_hub_energy((dn,) + mem[1:], params)) / (2 * h)
        assert f[0, d] == pytest.approx(-grad, rel=1e-5, abs=1e-6 * np.abs(f).max())


def _ribbon_setup(node_xyz, armed=True):
    """One boom of three particles along x (chords 0-1, 1-2), one membrane node; the contact state of the pair."""
    s = sim.load_scene("membrane_rotatable_hub").replace(**{"contact.membrane_booms": True})
    m = build_model(s)
    pos = np.zeros((1, 3, 2))
    pos[0, :, 0] = [0.3, 0.32, 0.34]
    x = np.array([node_xyz], dtype=float)
    mem = (x, np.zeros_like(x), np.zeros_like(x), x.copy(), np.array([m.membrane.mass.mean()]),
           np.ones(1, dtype=np.int64))
    con = contact_tuple(1, 3, False, 1, True)
    con[L.C_ARMED][0] = int(armed)
    return s, m, pos, mem, con


@pytest.mark.parametrize("node", [(0.311, 0.0015, 0.002), (0.325, -0.001, 0.0075)])
def test_membrane_boom_force_is_minus_the_energy_gradient(node):
    """In the plane (node beside the chord) and along the axis (node just inside the ribbon's edge): the force is
    minus the gradient of the penalty energy of the smaller penetration."""
    s, m, pos, mem, con = _ribbon_setup(node)
    params = m.params
    rebuild_membrane_pairs(mem, pos, params, con, False)
    F = np.zeros_like(pos)
    membrane_boom_forces(mem, pos, np.zeros_like(pos), np.zeros(1, dtype=np.int64), params, F, con)
    f = mem[L.M_F][0]
    assert np.abs(f).max() > 0
    h = 1e-9
    for d in range(3):
        up, dn = mem[0].copy(), mem[0].copy()
        up[0, d] += h
        dn[0, d] -= h
        e_up = membrane_boom_energy((up,) + mem[1:], pos, params, con, True)
        e_dn = membrane_boom_energy((dn,) + mem[1:], pos, params, con, True)
        assert f[d] == pytest.approx(-(e_up - e_dn) / (2 * h), rel=1e-5, abs=1e-6 * np.abs(f).max())
    if abs(node[2]) < 0.005:  # in-plane contact: the chord's ends take the reaction, the sum is zero
        assert np.abs(F[0].sum(axis=0) + f[:2]).max() < 1e-12 * np.abs(f).max()


def test_membrane_node_thrown_at_a_boom_stays_out():
    """An armed node thrown at 5 m/s at a boom ribbon (in the plane) comes back out, less than 10 % of the boom
    thickness deep; a node that starts inside a ribbon is not armed at a rebuild and feels no force."""
    s, m, pos, mem, con = _ribbon_setup((0.31, 0.006, 0.0))
    params = m.params
    x, v, f, mass = mem[0], mem[1], mem[2], mem[4]
    v[0, 1] = -5.0
    dt = 0.5 * m.stable_dt
    deepest = 0.0
    fs = np.zeros(1, dtype=np.int64)
    for _ in range(40000):
        f[:] = 0.0
        rebuild_membrane_pairs(mem, pos, params, con, False)
        membrane_boom_forces(mem, pos, np.zeros_like(pos), fs, params, np.zeros_like(pos), con)
        v += 0.5 * dt * f / mass[:, None]
        x += dt * v
        f[:] = 0.0
        membrane_boom_forces(mem, pos, np.zeros_like(pos), fs, params, np.zeros_like(pos), con)
        v += 0.5 * dt * f / mass[:, None]
        deepest = max(deepest, con[L.C_META][L.CM_MB_PEN])
        if v[0, 1] > 0 and x[0, 1] > 0.006:
            break
    assert v[0, 1] > 0 and x[0, 1] > params[L.P_MB_RADIUS]
    assert 0.0 < deepest < 0.1 * s.booms.thickness
    _, _, pos, mem, con = _ribbon_setup((0.31, 0.001, 0.0), armed=False)
    rebuild_membrane_pairs(mem, pos, params, con, True)
    assert con[L.C_ARMED][0] == 0
    membrane_boom_forces(mem, pos, np.zeros_like(pos), fs, params, np.zeros_like(pos), con)
    assert np.all(mem[2] == 0.0)
    mem[0][0, 1] = 0.02  # clear of the ribbon: armed at the next rebuild
    rebuild_membrane_pairs(mem, pos, params, con, True)
    assert con[L.C_ARMED][0] == 1
