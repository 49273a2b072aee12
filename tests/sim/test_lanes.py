"""The lane kernel (kernels/lanes.py, stepper ``verlet_lanes``): the reference's scheme and forces with the booms
as SIMD lanes. It must give the reference's forces to round-off on any state, its trajectory until round-off
grows and its statistics on ensembles (its guard: tests/sim/test_guard.py, its golden summaries:
tests/sim/test_golden.py)."""

import dataclasses
import math

import numpy as np
import pytest

import sim
from sim import steppers
from sim.ensembles import ensemble
from sim.kernels import layout as L
from sim.kernels.angles import signed_angle
from sim.kernels.boom import boom_forces
from sim.kernels.lanes import lane_boom_forces
from sim.model.assemble import TERM_FLAGS
from sim.stats import paired_difference


def test_angle_matches_atan2_to_a_few_ulp():
    """The hinge angle of the lanes (a polynomial after two reductions) against libm's atan2: the bending
    energy, computed with the scalar angle, stays the force's potential to round-off."""
    rng = np.random.default_rng(0)
    s = np.concatenate([rng.normal(size=4000), rng.normal(size=1000) * 1e-6, [0.0, 1.0, -1.0, 0.0, 1e-300, 1.0]])
    c = np.concatenate([rng.normal(size=4000), rng.normal(size=1000), [1.0, 0.0, 0.0, -1.0, 1.0, 1.0]])
    for si, ci in zip(s, c, strict=True):
        ref = math.atan2(si, ci)
        assert abs(signed_angle(si, ci) - ref) <= 4 * np.spacing(max(abs(ref), 1e-300)), (si, ci)


def _bent_state(scene, free_start, seed):
    """A state far from equilibrium: free chords at random angles up to 2.5 rad (every branch of the EI law,
    some particles inside the hub's stowed radius) with strains of +-1 % and random velocities."""
    m = sim.build_model(scene)
    rng = np.random.default_rng(seed)
    pos = m.stowed.copy()
    vel = np.zeros_like(pos)
    for b, fs in enumerate(free_start):
        c = fs - 1
        d = m.clamp_dir[b, c].copy()
        for i in range(fs, m.n_particles):
            a = rng.uniform(-2.5, 2.5) if rng.random() < 0.3 else rng.normal(0.0, 0.1)
            d = np.array([math.cos(a) * d[0] - math.sin(a) * d[1], math.sin(a) * d[0] + math.cos(a) * d[1]])
            pos[b, i] = pos[b, i - 1] + m.element_length * (1 + rng.uniform(-0.01, 0.01)) * d
            vel[b, i] = rng.normal(0.0, 2.0, size=2)
    return m, pos, vel


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("variant", ["paper", "loads", "fixed_hub"])
def test_lane_forces_equal_the_reference_forces(variant, seed):
    """Booms at different release stages (one wholly stowed), in-plane gravity and tip forces, the hub free or
    fixed: every free particle's force and the hub torque agree with kernels/boom.boom_forces to 1e-12 of the
    largest force (they differ in the order of sums only)."""
    overrides = {"loads": {"loads.gravity": (0.7, -0.4, -9.81), "loads.tip_force": (0.3, -0.2)},
                 "fixed_hub": {"hub.rotatable": False}, "paper": {}}[variant]
    scene = sim.load_scene("booms_rotatable_hub").replace(**overrides)
    free_start = np.array([1, 5, 12, 20, 31, 32])
    m, pos, vel = _bent_state(scene, free_start, seed)
    theta, omega = 0.3 + seed, 2.0 - seed
    ct, st = math.cos(theta), math.sin(theta)
    f_ref = np.zeros_like(pos)
    tau_ref = boom_forces(m.arrays, pos, vel, free_start, ct, st, omega, f_ref, np.zeros_like(pos),
                          np.ones(pos.shape[:2]), np.zeros(L.N_DIAG))
    f = np.zeros_like(pos)
    tau = lane_boom_forces(m.arrays, pos, vel, free_start, ct, st, omega, f)
    scale = np.abs(f_ref).max()
    for b, fs in enumerate(free_start):
        assert np.all(np.abs(f[b, fs:] - f_ref[b, fs:]) <= 1e-12 * scale), b
        assert np.all(f[b, :fs] == 0.0)
    assert tau == pytest.approx(tau_ref, rel=1e-12, abs=1e-12 * scale * 0.1)
    r2 = (pos ** 2).sum(axis=2)
    assert any(np.any(r2[b, fs:] < m.r_stow[b, fs:] ** 2) for b, fs in enumerate(free_start)), "contact unexercised"


@pytest.mark.parametrize("name", ["booms_rotatable_hub", "booms_fixed_hub", "cantilever"])
def test_trajectory_equals_the_reference_until_round_off_grows(name):
    """20 ms from the first release (the measured law amplifies round-off by ~e per 1.1 ms, so a last-bit
    difference reaches ~1e-8): tips, hub and every energy column within 1e-6 of the reference's, same steps."""
    a = sim.simulate(name, stepper="verlet", t_end=0.02)
    b = sim.simulate(name, stepper="verlet_lanes", t_end=0.02)
    assert b.stepper == "verlet_lanes" and a.steps == b.steps and np.array_equal(a.t, b.t)
    assert np.abs(a.tip - b.tip).max() <= 1e-6 * np.abs(a.tip).max()
    assert np.abs(a.hub_rate - b.hub_rate).max() <= 1e-6 * max(np.abs(a.hub_rate).max(), 1e-9)
    assert np.abs(a.energy - b.energy).max() <= 1e-6 * np.abs(a.energy).max()


@pytest.mark.parametrize(("stepper", "contact"), [("verlet_lanes", "penalty"), ("verlet_lanes", "rigid"),
                                                   ("implicit_axial", "rigid")])
def test_a_run_split_into_calls_is_bit_identical(stepper, contact):
    """Forces (and the implicit chords' multipliers, the Newton iteration's warm start) carry over between kernel
    calls, so how advance() splits a run does not change one bit; with rigid hub contact, whose first steps hold
    particles on the hub."""
    over = {"hub.contact_model": contact}
    one = sim.Simulator("booms_rotatable_hub", stepper=stepper, **over)
    one.release(0.3)
    one.advance(0.03)
    many = sim.Simulator("booms_rotatable_hub", stepper=stepper, **over)
    many.release(0.3)
    for t in np.arange(0.001, 0.0305, 0.001):
        many.advance(float(t))
    assert np.array_equal(one.pos, many.pos) and np.array_equal(one.vel, many.vel)
    assert np.array_equal(one.hub, many.hub)


def _held(s: sim.Simulator) -> int:
    """Free particles on their stowed radius (within the projection's tolerance)."""
    return sum(int(np.sum(np.linalg.norm(s.pos[b, fs:], axis=1) <= s.model.r_stow[b, fs:] * (1 + 1e-9)))
               for b, fs in enumerate(s.free_start))


@pytest.mark.parametrize("contact", ["penalty"])
def test_implicit_chords_on_lanes_are_the_scalar_solver(contact):
    """implicit_axial's lane kernel (kernels/lanes_chords.py) against the scalar projection of
    kernels/constraints.py on the same scene, step by step for 150 steps from a release that wraps the booms onto
    the hub: both solve the same Newton system with the same iterates, so the free particles agree to round-off
    growth (measured: identical). With rigid contact the lanes take a step that meets the hub as explicit
    sub-steps (the next test), which the scalar loop does not carry."""
    from sim.reports.convergence import reference_scene
    from sim.steppers.calls import call_verlet

    scene = reference_scene("booms_rotatable_hub").replace(
        **{"run.stepper": "implicit_axial", "run.cfl": 0.25, "hub.contact_model": contact})
    lanes, scalar = sim.Simulator(scene), sim.Simulator(scene)
    scalar._spec = dataclasses.replace(scalar._spec, call=call_verlet)
    held = 0
    for s in (lanes, scalar):
        s.release(0.6)
    for _ in range(150):
        for s in (lanes, scalar):
            s.advance(s.t + s.dt)
        held += _held(lanes)
        free = (np.arange(lanes.pos.shape[1])[None, :] >= lanes.free_start[:, None])[..., None]  # riding: hub's
        assert np.where(free, np.abs(lanes.pos - scalar.pos), 0.0).max() <= 1e-12
    assert np.where(free, np.abs(lanes.vel - scalar.vel), 0.0).max() <= 1e-6 * np.abs(scalar.vel).max()
    assert abs(lanes.hub_rate - scalar.hub_rate) <= 1e-9 * abs(scalar.hub_rate)
    assert held > 0 or contact == "penalty"


def test_a_long_step_that_meets_the_hub_is_the_explicit_kernel_in_sub_steps():
    """implicit_axial with rigid contact: a step whose implicit projection holds a particle on the hub is taken
    again from its start as n explicit sub-steps with verlet_lanes' own law (axial springs explicit, each impact
    the particle's alone), so on those steps it is verlet_lanes at dt / n from the same state, to round-off (its
    half kicks are scaled, not recomputed: measured identical); the 20 ms from 30 ms after a release that wraps the
    booms onto the hub meet it on some steps and not on others, where the implicit chords move the particles by far
    more."""
    from sim.reports.convergence import reference_scene

    scene = reference_scene("booms_rotatable_hub").replace(
        **{"run.stepper": "implicit_axial", "run.cfl": 0.9, "imperfections.release_jitter": 0.0})
    a = sim.Simulator(scene)
    n = math.ceil(a.dt / a.model.params[L.P_SUB_DT] - 1e-9)
    b = sim.Simulator(scene.replace(**{"run.stepper": "verlet_lanes", "run.dt": a.dt / n}))
    assert n > 4 and b.dt == pytest.approx(a.dt / n, rel=1e-12)
    for s in (a, b):
        s.release(0.6)
    a.advance(0.03)  # the coil has left the hub and strikes it again
    b.advance(b.dt)
    assert np.array_equal(a.free_start, b.free_start)
    free = (np.arange(a.pos.shape[1])[None, :] >= a.free_start[:, None])[..., None]
    met, apart = [], []
    for _ in range(180):
        b.hub[:] = a.hub
        b.set_state(a.pos, a.vel)
        before = a.sub_stepped
        for s in (a, b):
            s.advance(s.t + a.dt)
        gap = np.where(free, np.abs(a.pos - b.pos), 0.0).max()
        (met if a.sub_stepped > before else apart).append(gap)
    assert met and apart
    assert max(met) <= 1e-12
    assert min(apart) > 1e3 * max(met)


def test_refused_where_it_has_no_kernel():
    with pytest.raises(sim.SceneError, match="membrane"):
        sim.Simulator("membrane_fixed_hub", stepper="verlet_lanes")
    with pytest.raises(sim.SceneError, match="contact.booms"):
        sim.Simulator("booms_rotatable_hub", stepper="verlet_lanes", **{"contact.booms": True})


def test_ensemble_statistics_equal_the_reference():
    """Chaos makes single trajectories of the two differ after ~40 ms, so their agreement is statistical: case C
    to 1 s (two releases) on 8 common draws; the per-step mean peaks agree within max(2 %, 3 SE of the paired
    difference)."""
    kw = {"replicas": 8, "seed": 11, "t_end": 1.0}
    lanes = ensemble("booms_rotatable_hub", "case_c", **kw, **{"run.stepper": "verlet_lanes"})
    ref = ensemble("booms_rotatable_hub", "case_c", **kw, **{"run.stepper": "verlet"})
    p, q = lanes.peaks(), ref.peaks()
    assert lanes.summary()["stepper"] == "verlet_lanes" and ref.summary()["stepper"] == "verlet"
    for k in range(p.shape[1]):
        d = paired_difference(p[:, k], q[:, k])
        assert abs(d.mean) <= max(0.02 * q[:, k].mean(), 3 * d.se), (k, d)


LANES = steppers.get("verlet_lanes")
BY_LAW = {"boom_axial": "EA", "boom_bending": "EI", "boom_root_clamp": "EI"}  # springs isolated by their law
IN_THE_HUB_KICK = {"bearing_friction"}  # not a force: the hub's half-kick (kernels/verlet.hub_kick), shared
IN_THE_STEP = {"hub_contact_constraint"}  # not a force: impulses of the step (lanes_chords.hold_free, reflect_held),
# checked by test_constraints' holding and angular-momentum test
TERMS_ON = {"loads.gravity": (0.7, -0.4, -9.81), "loads.tip_force": (0.3, -0.2),  # the paper scene has the rest
            "booms.bending_damping_time": 4e-5}


def _both_layouts(m, pos, vel, free_start, flags, params, theta, omega):
    ct, st = math.cos(theta), math.sin(theta)
    f_ref = np.zeros_like(pos)
    bm = m.arrays._replace(params=params, flags=flags)
    tau_ref = boom_forces(bm, pos, vel, free_start, ct, st, omega, f_ref, np.zeros_like(pos), np.ones(pos.shape[:2]),
                          np.zeros(L.N_DIAG))
    f = np.zeros_like(pos)
    tau = lane_boom_forces(bm, pos, vel, free_start, ct, st, omega, f)
    return f_ref, tau_ref, f, tau


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("term", sorted(LANES.terms - IN_THE_HUB_KICK - IN_THE_STEP))
def test_each_term_agrees_between_the_layouts(term, seed):
    """Every term the lane stepper declares, alone (every other flag off, EA or the EI law zeroed unless the term
    is that spring; the hub's rotation with the axial spring, whose clamp reaction it adds to the torque): its
    forces on the free particles and its hub torque in the lane layout equal the scalar layout's to 1e-12 of its
    own largest force, on random bent states with the booms at different release stages. A term declared for the
    lanes that this test cannot isolate fails it."""
    scene = sim.load_scene("booms_rotatable_hub").replace(**TERMS_ON)
    free_start = np.array([1, 5, 12, 20, 31, 32])
    m, pos, vel = _bent_state(scene, free_start, seed)
    assert term in TERM_FLAGS or term in BY_LAW, f"{term}: declared by verlet_lanes, but not isolated here"
    flags = m.flags.copy()
    for flag in TERM_FLAGS.values():
        flags[flag] = 0
    params = m.params.copy()
    if term in TERM_FLAGS:
        flags[TERM_FLAGS[term]] = 1
    if BY_LAW.get(term) != "EA" and term != "hub_rotation":  # the hub's rotation: the clamp's axial reaction
        params[L.P_EA] = 0.0
    if BY_LAW.get(term) != "EI":
        table = m.ei_table.copy()
        table[:, 1:] = 0.0
        m = dataclasses.replace(m, ei_table=table)
    f_ref, tau_ref, f, tau = _both_layouts(m, pos, vel, free_start, flags, params, 0.3 + seed, 2.0 - seed)
    scale = np.abs(f_ref).max()
    assert scale > 0.0, f"{term} exerts no force here: set what turns it on in TERMS_ON"
    for b, fs in enumerate(free_start):
        assert np.all(np.abs(f[b, fs:] - f_ref[b, fs:]) <= 1e-12 * scale), (term, b)
    assert abs(tau - tau_ref) <= 1e-12 * max(abs(tau_ref), scale * m.element_length), term
