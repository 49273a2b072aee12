"""Membrane (paper Sec. 3.2, 5.2, Table 3): mesh counts, mass, eq. 5 patch test, eq. 6 buckling, forces as the
gradient of the energy, the stowed state, and the full scene with the paper schedule."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sim
from sim.kernels import layout as L
from sim.kernels.membrane import membrane_energy, membrane_forces, spring_energy, spring_force
from sim.model.membrane_mesh import annular_polygon, buckling_length, lumped_masses
from sim.reports.membrane import patch_test

E, NU, H, RHO = 3.1e9, 0.34, 25e-6, 1420.0
TABLE3 = (1386, 4008, 2622)


@pytest.fixture(scope="module")
def fixed_sim():
    return sim.Simulator(sim.load_scene("membrane_fixed_hub").ideal())


def test_default_mesh_is_table3(fixed_sim):
    """Table 3 lists 1386 particles, 4008 springs and 2622 elements; ours: same particles, +0.3 % / +0.5 %."""
    particles, springs, triangles = fixed_sim.model.membrane.mesh.counts
    assert particles == TABLE3[0]
    assert abs(springs / TABLE3[1] - 1) < 0.01 and abs(triangles / TABLE3[2] - 1) < 0.01


@settings(max_examples=15, deadline=None)
@given(rings=st.integers(6, 40), inner=st.integers(1, 4), sectors=st.integers(3, 8))
def test_annulus_euler_characteristic_and_orientation(rings, inner, sectors):
    mesh = annular_polygon(sectors, 0.065, 0.844, rings, (), inner)
    particles, springs, triangles = mesh.counts
    assert particles - springs + triangles == 0  # an annulus
    a = mesh.points[mesh.triangles]
    area = 0.5 * ((a[:, 1, 0] - a[:, 0, 0]) * (a[:, 2, 1] - a[:, 0, 1])
                  - (a[:, 1, 1] - a[:, 0, 1]) * (a[:, 2, 0] - a[:, 0, 0]))
    assert np.all(area > 0.0)  # no folded or degenerate triangle


def test_fold_lines_are_edges(fixed_sim):
    """The six diagonals (rolled with the booms) and the rings (pleats) are chains of mesh edges."""
    mesh = fixed_sim.model.membrane.mesh
    rings = mesh.ring.max()
    assert np.sum(mesh.fold == 1) == 6 * rings  # one diagonal edge per ring interval per boom
    per_ring = np.bincount(mesh.ring)
    ring_edges = np.bincount(mesh.ring[mesh.edges[mesh.fold == 2, 0]], minlength=rings + 1)
    assert np.array_equal(ring_edges, per_ring)  # each ring is a closed loop: as many edges as nodes


def test_mass_is_rho_h_area(fixed_sim):
    """Area of the annular hexagon: corners at 844 mm minus the hub hexagon of inradius 65 mm."""
    mm = fixed_sim.model.membrane
    area = 1.5 * math.sqrt(3.0) * 0.844**2 - 2.0 * math.sqrt(3.0) * 0.065**2
    assert abs(mm.mass.sum() / (RHO * H * area) - 1.0) < 1e-12
    assert abs(lumped_masses(mm.mesh, RHO, H).sum() / (RHO * H * mm.mesh.area) - 1.0) < 1e-12


def test_patch_test_youngs_modulus_and_poisson_ratio():
    """Unit square, 20 columns of near-equilateral triangles (the elements the hexagon mesh has). Eq. 5 keeps E
    (to 0.2 % here); a central-force triangular lattice has nu = 1/3 whatever its springs, 2 % below 0.34, and
    the half elements at the free edges add about 1 %: hence 5 % on both."""
    youngs, poisson = patch_test(20)
    assert abs(youngs / E - 1.0) < 0.05
    assert abs(poisson / NU - 1.0) < 0.05


def test_buckling_cap_eq6():
    k, rest, alpha = 6.7e4, 0.04, 1.0
    l_cr = float(buckling_length(np.array([rest]), H, alpha)[0])
    assert l_cr == pytest.approx(rest - alpha * math.pi**2 * H**2 / (12 * rest), rel=1e-15)
    cap = k * (l_cr - rest)
    for l in np.linspace(0.2 * l_cr, l_cr, 7):
        assert spring_force(k, rest, l_cr, l) == cap  # constant below l_cr: no compressive stiffness
    assert spring_force(k, rest, l_cr, rest * 1.001) == pytest.approx(k * 0.001 * rest, rel=1e-12)
    for l in (0.5 * l_cr, l_cr * (1 - 1e-6), rest, 1.01 * rest):  # the force is the energy's derivative
        h = 1e-10
        de = (spring_energy(k, rest, l_cr, l + h) - spring_energy(k, rest, l_cr, l - h)) / (2 * h)
        assert de == pytest.approx(spring_force(k, rest, l_cr, l), rel=1e-5, abs=1e-9)


def test_forces_are_minus_energy_gradient(fixed_sim):
    """Random 3D state of the whole membrane (every node free) tied to perturbed booms: finite differences."""
    s = sim.Simulator("membrane_fixed_hub", **{"membrane.damping_ratio": 0.0})
    mm = s.model.membrane
    rng = np.random.default_rng(3)
    x = mm.mesh.points @ np.eye(2, 3) + 0.002 * rng.standard_normal((len(mm.mass), 3))
    pos = s.pos + 0.001 * rng.standard_normal(s.pos.shape)
    for i, b, p in mm.ties:  # stretch the ties past their slack
        pos[b, p] = x[i, :2] + 1.5 * mm.tie_rest[0] * np.array([1.0, 0.0])
    free = np.ones(len(mm.mass), dtype=np.int64)
    fm = np.zeros_like(x)
    mem = mm.kernel_tuple(x, np.zeros_like(x), fm, free)
    F = np.zeros_like(pos)
    membrane_forces(mem, pos, np.zeros_like(pos), np.zeros(s.model.n_booms, dtype=np.int64), F, s.model.params,
                    np.zeros(4))

    def energy():
        return membrane_energy(mem, pos, np.zeros(4))[1]

    h = 1e-7
    for node in list(rng.choice(len(x), 6, replace=False)) + [int(mm.ties[0, 0])]:
        for c in range(3):
            x[node, c] += h
            ep = energy()
            x[node, c] -= 2 * h
            em = energy()
            x[node, c] += h
            assert fm[node, c] == pytest.approx(-(ep - em) / (2 * h), rel=1e-4, abs=1e-6)
    b, p = mm.ties[0, 1], mm.ties[0, 2]
    for c in range(2):
        pos[b, p, c] += h
        ep = energy()
        pos[b, p, c] -= 2 * h
        em = energy()
        pos[b, p, c] += h
        assert F[b, p, c] == pytest.approx(-(ep - em) / (2 * h), rel=1e-4)


def test_stowed_state(fixed_sim):
    """No spring longer than its natural length (so no tension), every node in the stowed envelope, ties on
    their boom particles, everything at rest and riding on the hub until released."""
    s, mm = fixed_sim, fixed_sim.model.membrane
    x = mm.stowed
    length = np.linalg.norm(x[mm.edges[:, 0]] - x[mm.edges[:, 1]], axis=1)
    assert np.max(length / mm.rest) <= 1.0 + 1e-12
    tension = mm.k * (np.maximum(length, mm.l_cr) - mm.rest)
    assert np.all(tension <= 0.0)
    r = np.hypot(x[:, 0], x[:, 1])
    r_max = np.linalg.norm(s.model.stowed, axis=2).max() + 0.5 * s.scene.booms.thickness
    assert r.max() <= r_max + 1e-12
    assert np.all(r[mm.mesh.ring > 0] >= s.scene.hub.radius - 1e-12)
    assert np.abs(x[:, 2]).max() <= 0.5 * s.scene.membrane.stowed_height + 1e-12
    for node, b, p in mm.ties:
        assert np.linalg.norm(x[node, :2] - s.model.stowed[b, p]) < 1e-12 and x[node, 2] == 0.0
    assert not s.membrane_free.any() and not np.any(s.membrane_vel)
    assert len(mm.ties) == 30  # five per boom, the last at the tip
    assert set(mm.ties[:, 2]) == {6, 12, 19, 25, 31}


def test_release_frees_membrane_with_its_boom():
    s = sim.Simulator("membrane_fixed_hub")
    mm = s.model.membrane
    s.release(0.215)
    free = s.membrane_free
    l0 = s.model.element_length
    assert np.all(mm.release_arclength[free] >= s.free_start[0] * l0 - 1e-9)
    assert np.all(mm.release_arclength[~free] < s.free_start[0] * l0)
    for node, b, p in mm.ties:  # a tie node goes with its particle
        assert free[node] == (p >= s.free_start[b])
    assert not free[mm.mesh.ring == 0].any()  # the hub side stays fastened


def test_stepper_choice_with_membrane():
    """auto keeps explicit Verlet (the long step is 1.4x, under its 4x threshold); implicit_axial runs a membrane
    on the scalar loop, and refuses one with rigid hub contact (carried on its lanes only), naming both terms."""
    assert sim.Simulator("membrane_fixed_hub").stepper == "verlet"
    for stepper in ("verlet_cyclic", "rattle", "rattle_cyclic", "verlet_lanes"):
        with pytest.raises(sim.SceneError, match="run.stepper"):
            sim.Simulator("membrane_fixed_hub", stepper=stepper)
    with pytest.raises(sim.SceneError, match="'hub_contact_constraint'.*together with 'membrane_springs'"):
        sim.Simulator("membrane_fixed_hub", stepper="implicit_axial", **{"hub.contact_model": "rigid"})


def test_implicit_axial_runs_the_membrane_with_its_springs_bounding_the_step():
    """implicit_axial on the membrane scene, frictionless hub in orbit: its step is the membrane's bound (springs
    and ties, Gershgorin) at the scene's cfl, longer than the explicit one set by the booms' axial chords; the
    total angular momentum stays zero to 1e-9 (the implicit chords are internal forces, solved to 1e-12 in length)
    and the energy ledger closes within 2 % (the implicit springs' work is booked: k dl^2 / 2 per chord and step);
    the booms keep their axial stretch (E A kept: the strain of the explicit run's order, not rigid chords')."""
    from sim.kernels.layout import E_MAX_STRAIN

    imp = sim.Simulator("membrane_rotatable_hub", stepper="implicit_axial")
    exp = sim.Simulator("membrane_rotatable_hub")
    assert imp.model.omega_max == imp.model.membrane.omega_max  # the springs' row, not a boom's
    assert 0.97 * imp.scene.run.cfl * imp.model.stable_dt <= imp.dt <= imp.scene.run.cfl * imp.model.stable_dt
    assert imp.dt > 1.3 * exp.dt
    res = sim.simulate("membrane_rotatable_hub", t_end=0.7, stepper="implicit_axial")
    ref = sim.simulate("membrane_rotatable_hub", t_end=0.7)
    assert res.angular_momentum_error() < 1e-9
    assert res.energy_error() < 0.02
    assert np.max(np.abs(res.hub_rate)) > 1.0
    s_imp, s_exp = res.energy[:, E_MAX_STRAIN].max(), ref.energy[:, E_MAX_STRAIN].max()
    assert 0.1 * s_exp < s_imp < 2 * s_exp


def test_outer_radius_must_reach_beyond_the_booms():
    with pytest.raises(sim.SceneError, match="membrane.outer_radius"):
        sim.Simulator("membrane_fixed_hub", **{"membrane.outer_radius": 0.8})


def test_angular_momentum_conserved_with_membrane():
    """Frictionless hub in orbit: releases, ties and membrane springs are internal, J stays zero."""
    res = sim.simulate("membrane_rotatable_hub", t_end=0.7)
    assert res.angular_momentum_error() < 1e-9
    assert res.energy_error() < 0.01
    assert np.max(np.abs(res.hub_rate)) > 1.0  # the hub does turn


@pytest.mark.slow
def test_membrane_scene_deploys():
    """Paper schedule, fixed hub (Figs. 19-20): no divergence, corners beyond 90 % of the outer radius 0.7 s after
    the last release (2.3 s; the tips first reach full radius near 2.9 s, docs/membrane.md), and the start of
    step 3 shrinks the tip radius (Fig. 19 n), as it does without a membrane. (The paper finds the drop severer
    with the membrane; here it is 69 mm against 77 mm: reported, not asserted.) docs/membrane.md runs on to 4 s."""
    s = sim.Simulator("membrane_fixed_hub")
    for t, length in s.scene.schedule.releases:
        s.advance(t)
        s.release(length)
    s.advance(3.0)
    res = s.results()
    info = res.summary()["membrane"]
    assert info["corner_radius_mean_m"] > 0.9 * 0.844
    assert res.energy_error() < 0.02
    bare = sim.simulate("booms_fixed_hub", t_end=3.0)

    def shrink(r):
        r_mean = r.tip_radius.mean(axis=1)
        before = r_mean[np.searchsorted(r.t, 2.3)]
        return before - r_mean[(r.t > 2.3) & (r.t < 2.6)].min()

    assert shrink(res) > 0.03 and shrink(bare) > 0.03
    assert np.all(res.energy[:, L.E_MEMBRANE] >= 0.0)


def test_ties_start_slack_on_imperfect_booms():
    """The fold is laid on the nominal stowage; with the booms' stowage tolerances (3 sd = 15 mrad of phase,
    0.3 mm of radius) every tie still starts shorter than its natural length: no force at rest."""
    s = sim.Simulator(sim.load_scene("membrane_fixed_hub").replace(**{"imperfections.phase_sd": 0.015}))
    mm = s.model.membrane
    d = np.linalg.norm(mm.stowed[mm.ties[:, 0], :2] - s.model.stowed[mm.ties[:, 1], mm.ties[:, 2]], axis=1)
    assert np.all(d < mm.tie_rest) and d.max() > 1e-4


def test_membrane_is_built_once_per_geometry_and_state_can_be_set():
    """Environments redraw stiffness and damping at every reset: the membrane (mesh, fold, ties) depends on
    neither and is reused; set_state writes free membrane nodes and refuses a scene without a membrane."""
    ideal = sim.load_scene("membrane_fixed_hub").ideal()
    a = sim.Simulator(ideal)
    b = sim.Simulator(ideal, **{"booms.ei_scale": 1.1, "booms.damping_ratio": 0.04})
    assert a.model.membrane is b.model.membrane
    assert sim.Simulator(ideal, **{"membrane.rings": 12}).model.membrane is not a.model.membrane
    assert sim.Simulator("membrane_fixed_hub").model.membrane is a.model.membrane  # imperfect booms, same film
    b.release(0.215)
    b.advance(0.005)
    a.release(0.215)
    a.set_state(membrane_pos=b.membrane_pos, membrane_vel=b.membrane_vel)
    assert np.array_equal(a.membrane_pos, b.membrane_pos)
    with pytest.raises(sim.SceneError, match="membrane"):
        sim.Simulator("booms_fixed_hub").set_state(membrane_pos=b.membrane_pos)
