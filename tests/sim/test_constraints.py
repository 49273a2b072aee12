"""The constraint solver (kernels/constraints.py): rigid hub contact (a particle that would end a drift inside its
stowed radius is held on it, an impact is elastic, no torque about the axis appears), rigid chords at l0, and
compliant chords whose multipliers are the implicit tension of the axial spring and dashpot."""

import numpy as np
import pytest

import sim
from sim.kernels.constraints import N_W, W_ACT, W_VN, rattle_velocities, save_old, shake_positions
from sim.reports.convergence import FORMER_CONTACT, on_reference_grid, penalty_fields, reference_scene

L0 = 0.1
R_STOW = 1.0


def chain(vx2: float):
    """One boom: the clamp at (1, 0) on a fixed hub, three free particles on the tangent x = 1 (outside the
    stowed radius 1 m), the middle one moving inward at vx2 m/s."""
    pos = np.array([[[1.0, 0.0], [1.0, L0], [1.0, 2 * L0], [1.0, 3 * L0]]])
    vel = np.zeros_like(pos)
    vel[0, 2, 0] = vx2
    stow = pos.copy()
    free_start = np.array([1])
    inv_m = np.array([1.0, 1.0, 1.0, 2.0])
    r_stow = np.full((1, 4), R_STOW)
    return pos, vel, stow, free_start, inv_m, r_stow


def project(pos, vel, stow, free_start, inv_m, r_stow, contact, dt=0.01, k_ax=0.0, c_ax=0.0):
    W = np.zeros((1, 4, N_W))
    save_old(pos, free_start, W)
    pos[0, 1:] += dt * vel[0, 1:]
    _, _, iters, _ = shake_positions(pos, vel, stow, free_start, inv_m, L0, 0.0, 0.0, 1.0, False, dt, W,
                                     np.zeros(1), 1e-12, 30, r_stow, contact, k_ax, c_ax, np.zeros_like(pos))
    return W, iters


def test_a_penetrating_particle_is_held_on_its_stowed_radius_with_the_chords_at_l0():
    pos, vel, stow, fs, inv_m, r_stow = chain(-5.0)  # drifts to x = 0.95: r = 0.97 < 1 without contact
    W, iters = project(pos, vel, stow, fs, inv_m, r_stow, True)
    assert iters > 0
    chords = np.linalg.norm(np.diff(pos[0], axis=0), axis=1)
    assert np.allclose(chords, L0, rtol=1e-11)
    radii = np.linalg.norm(pos[0, 1:], axis=1)
    assert W[0, 2, W_ACT] == 1.0 and radii[1] == pytest.approx(R_STOW, rel=1e-12)
    assert np.all(radii >= R_STOW * (1 - 1e-12))
    free = chain(-5.0)
    project(*free, False)
    assert np.linalg.norm(free[0][0, 2]) < 0.99  # the same step without contact ends inside


def test_compliant_chords_carry_the_implicit_tension_of_spring_and_dashpot():
    """k_ax > 0: at convergence each chord's multiplier is dt^2 times its tension at the end of the step,
    mu |s| = k dt^2 (|d| - l0) + c dt (|d| - |s|), with |s| the chord at the start (SHAKE's definition of mu)."""
    from sim.kernels.constraints import W_MU, W_SX, W_SY

    pos, vel, stow, fs, inv_m, r_stow = chain(0.0)
    vel[0, 3, 1] = 2.0  # the tip pulls away along the boom
    k, c, dt = 50.0, 0.3, 0.01
    W, iters = project(pos, vel, stow, fs, inv_m, r_stow, False, dt=dt, k_ax=k, c_ax=c)
    assert iters > 0
    d = np.linalg.norm(np.diff(pos[0], axis=0), axis=1)
    s = np.hypot(W[0, :3, W_SX], W[0, :3, W_SY])
    tension = k * (d - L0) + c * (d - s) / dt
    assert np.allclose(W[0, :3, W_MU] * s, dt**2 * tension, rtol=1e-8, atol=1e-15)
    assert np.all(d > L0)  # stretched, not held at l0


def test_a_particle_resting_on_the_hub_does_not_bounce():
    """Held, with its whole approach velocity from this step's own kick (it ended the last step at rest on the hub,
    pressed by a steady force): it leaves with zero radial velocity. Approaching faster than one kick: reflected."""
    from sim.kernels.constraints import W_VK, reflect_held

    pos, _, _, fs, _, _ = chain(0.0)
    pos[0, 2] = [np.sqrt(R_STOW**2 - 0.19**2), 0.19]
    n = pos[0, 2] / np.linalg.norm(pos[0, 2])
    for approach, kick, leaves in ((-0.1, -0.1, 0.0), (-0.5, -0.1, 0.5)):
        vel = np.zeros_like(pos)
        vel[0, 2] = approach * n
        W = np.zeros((1, 4, N_W))
        W[0, 2, W_ACT], W[0, 2, W_VN], W[0, 2, W_VK] = 1.0, approach, kick
        assert reflect_held(pos, vel, fs, W) == 1
        assert float(n @ vel[0, 2]) == pytest.approx(leaves, abs=1e-15)


def test_contact_changes_nothing_when_no_particle_reaches_the_hub():
    a, b = chain(+5.0), chain(+5.0)  # moving outward
    Wa, _ = project(*a, True)
    project(*b, False)
    assert not Wa[0, :, W_ACT].any()
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_an_impact_reflects_the_radial_velocity_and_keeps_the_kinetic_energy():
    """Velocity half with the middle particle on the hub (its radial approach velocity v_n < 0): the rigid chords'
    rates vanish and the particle leaves at -v_n; every impulse is a constraint impulse G^T mu with G v' = -G v, so
    the kinetic energy is unchanged (to round-off)."""
    pos, _, _, fs, inv_m, _ = chain(0.0)
    pos[0, 2] = [np.sqrt(R_STOW**2 - 0.19**2), 0.19]  # on the circle, 0.19 m round from the clamp
    pos[0, 3] = pos[0, 2] + [0.0, L0]
    pos[0, 1] = _point_at(pos[0, 0], pos[0, 2])
    # a rigid rotation about the clamp at 3 rad/s: every chord rate is zero
    rel = pos[0] - pos[0, 0]
    vel = (3.0 * np.stack([-rel[:, 1], rel[:, 0]], axis=1))[None]
    vel[0, 0] = 0.0
    n = pos[0, 2] / np.linalg.norm(pos[0, 2])
    vn = float(n @ vel[0, 2])
    assert vn < 0.0  # approaching the hub
    W = np.zeros((1, 4, N_W))
    W[0, 2, W_ACT] = 1.0
    W[0, 2, W_VN] = vn
    m = 1.0 / inv_m
    ke0 = 0.5 * np.sum(m[1:, None] * vel[0, 1:] ** 2)
    rattle_velocities(pos, vel, fs, inv_m, 0.0, 1.0, False, W, np.zeros(1), True)
    d = np.diff(pos[0], axis=0)
    rates = np.einsum("ij,ij->i", d, np.diff(vel[0], axis=0))
    assert np.max(np.abs(rates)) < 1e-12
    assert float(n @ vel[0, 2]) == pytest.approx(-vn, rel=1e-12)
    assert 0.5 * np.sum(m[1:, None] * vel[0, 1:] ** 2) == pytest.approx(ke0, rel=1e-12)


def _point_at(a, b):
    """The point at distance L0 from both a and b (|a - b| < 2 L0), the one farther from the hub axis."""
    mid, half = 0.5 * (a + b), 0.5 * np.linalg.norm(b - a)
    off = np.sqrt(L0**2 - half**2) * np.array([-(b - a)[1], (b - a)[0]]) / (2 * half)
    return max(mid + off, mid - off, key=np.linalg.norm)


@pytest.mark.parametrize("stepper", ["rattle", "implicit_axial", "verlet_lanes"])
def test_rigid_contact_holds_every_particle_outside_the_hub_and_conserves_angular_momentum(stepper):
    """The reference (hinge dashpots, paper EI law) with rigid contact and a frictionless hub, case C to 1 s, checked
    every 10 ms: no free particle inside its stowed radius (beyond the projection's 1e-9), some held on it (the
    first step wraps the booms onto the hub), and the total angular momentum kept to 1e-9 of the hub's: every
    constraint impulse is central or radial (verlet_lanes: explicit chords, each impact the particle's alone)."""
    scene = reference_scene("booms_rotatable_hub").replace(
        **{"hub.friction_coefficient": 0.0, "hub.contact_model": "rigid", "run.stepper": stepper, "run.cfl": 0.5})
    s = sim.Simulator(scene)
    assert "hub_contact_constraint" in s.model.active_terms and "hub_contact" not in s.model.active_terms
    releases = dict(on_reference_grid(scene, "case_c").releases)
    r_stow = s.model.r_stow
    held = 0
    for t in sorted({round(0.01 * k, 9) for k in range(100)} | set(releases)):
        s.advance(t)
        if t in releases:
            s.release(releases[t])
        for b in range(s.pos.shape[0]):
            fs = s.free_start[b]
            r = np.linalg.norm(s.pos[b, fs:], axis=1)
            assert np.all(r >= r_stow[b, fs:] * (1 - 1e-9))
            held += int(np.sum(r <= r_stow[b, fs:] * (1 + 1e-9)))
    assert held > 0
    assert s.results().angular_momentum_error() <= 1e-9


def test_implicit_axial_keeps_the_stretch_and_angular_momentum_with_penalty_contact():
    """implicit_axial on the reference with penalty contact (the former reference's 64x), frictionless hub, case C's
    first step: angular momentum to 1e-9, the chords stretched (E A kept: the strain is of the explicit run's order,
    not the 1e-9 of rigid chords), and its step free of the axial bound (longer than the explicit one)."""
    ref = reference_scene("booms_rotatable_hub")
    scene = ref.replace(**{"hub.friction_coefficient": 0.0, **dict(penalty_fields(ref, FORMER_CONTACT))})
    sched = on_reference_grid(scene, "case_c")
    imp = sim.simulate(scene, sched, t_end=0.5, stepper="implicit_axial")
    exp = sim.simulate(scene, sched, t_end=0.5, stepper="verlet_lanes")
    from sim.kernels.layout import E_MAX_STRAIN

    assert imp.angular_momentum_error() <= 1e-9
    assert sim.Simulator(scene, stepper="implicit_axial").dt > 2 * sim.Simulator(scene, stepper="verlet_lanes").dt
    s_imp, s_exp = imp.energy[:, E_MAX_STRAIN].max(), exp.energy[:, E_MAX_STRAIN].max()
    assert 0.1 * s_exp < s_imp < 2 * s_exp


def _ledger(scene, **fields):
    """(energy balance error, dissipated work J, mechanical energy drop J, initial energy J) of a run of the paper
    schedule."""
    from sim.kernels import layout as L

    res = sim.simulate(scene.replace(**fields), "paper", t_end=0.5)
    jumps = sum(dj for t, dj in res.jump_events if t < res.t[-1])
    drop = res.mechanical_energy[0] - res.mechanical_energy[-1] + jumps
    return res.energy_error(), res.energy[-1, L.E_DISSIPATED], drop, res.mechanical_energy[0]


@pytest.mark.parametrize("contact_booms", [False, True])  # the lane kernel's projection, the scalar loop's
def test_the_implicit_chords_book_the_energy_they_take(contact_booms):
    """Without any damper and with constant EI the implicit chords are the only sink: backward Euler damps the
    axial mode, and at the explicit stepper's step that takes 8 % of the stowed energy within 0.5 s. The booked work
    (each chord's (k / 2 + c / dt) dl^2 less its turn work, each particle's and the hub's kick energy from the
    step's start to the projection less the second half kick's) closes the balance as closely as the explicit
    stepper's own (its Verlet error, 0.3 % here), on the lanes and on the scalar loop (boom contact)."""
    scene = sim.load_scene("booms_rotatable_hub").replace(**{
        "booms.ei_law": "constant", "booms.damping_ratio": 0.0, "booms.axial_damping_ratio": 0.0,
        "contact.booms": contact_booms, "run.balance_limit": 10.0})
    explicit = "verlet" if contact_booms else "verlet_lanes"
    dt = sim.Simulator(scene, stepper=explicit).dt
    err_e = _ledger(scene, stepper=explicit)[0]
    err_i, booked, drop, e0 = _ledger(scene, stepper="implicit_axial", **{"run.dt": dt})
    assert drop > 0.05 * e0
    assert booked == pytest.approx(drop, rel=0.02)
    assert err_i <= max(err_e, 1e-3)
