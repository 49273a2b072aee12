"""The reference: its parameters, the mechanisms behind the axial-stiffness and mesh effects, and statistical
tests that refining the converged parameters does not move the reference (docs/convergence.md)."""

import math

import numpy as np
import pytest

from sim import SceneError, load_scene
from sim.config.schedule import parse_schedule
from sim.ensembles import ensemble
from sim.kernels import layout as L
from sim.model.assemble import build_model
from sim.reports.convergence import (
    QUICK,
    STIFF_CONTACT,
    convergence_report,
    on_reference_grid,
    penalty_fields,
    reference_scene,
    spectra,
)
from sim.reports.hinge_damping import BETA
from sim.stats import paired_difference, t_quantile

SCENE = "booms_rotatable_hub"
DRAWS = {"replicas": 8, "seed": 3, "t_end": 2.5}
T_ALARM = t_quantile(0.997, DRAWS["replicas"] - 1)  # 0.3 % two-sided false-alarm rate per step (4.44 SE at 8)


def _steps(ens) -> np.ndarray:
    return ens.peaks()


def _unchanged(a, b) -> None:
    """Every per-step mean of a equals b's within max(2 %, T_ALARM SE of the paired difference)."""
    for k in range(b.shape[1]):
        d = paired_difference(a[:, k], b[:, k])
        assert abs(d.mean) <= max(0.02 * b[:, k].mean(), T_ALARM * d.se), (k, d)


def test_the_axial_spectrum_overlaps_the_bending_spectrum_only_below_ea_x3():
    """The drain's precondition (docs/convergence.md): at 32 particles the straight clamped boom's lowest axial
    mode lies inside the chain's bending spectrum at the physical EA and above it at EA x4 (the threshold the
    paper model shows between x2 and x4); at 64 particles the bending cutoff is (63/31)^2 higher."""
    plain, stiff = spectra(particles=(32,), factors=(1.0, 4.0))
    assert plain["axial_lowest"] < plain["bending_top"] < stiff["axial_lowest"]
    fine = spectra(particles=(64,), factors=(1.0,))[0]
    assert fine["bending_top"] / plain["bending_top"] == pytest.approx((63 / 31) ** 2, rel=0.02)


def test_reference_scene_fields():
    """Hinge dashpots at BETA and rigid hub contact (no penalty in the model, none in the step bound), at every
    mesh; everything else (EA, the step, the axial dashpot) the bundled scene's; a penalty row's stiffness is its
    factor x the default 24 EI_max / l0^3 of the mesh it is built on."""
    base = load_scene(SCENE)
    for n in (None, 63):
        ref = reference_scene(SCENE, n)
        plain = build_model(base if n is None else base.replace(**{"booms.particles": n}))
        model = build_model(ref)
        assert ref.booms.bending_damping_time == BETA
        assert ref.hub.contact_model == "rigid" and model.params[L.P_K_CONTACT] == 0.0
        assert "hub_contact_constraint" in model.active_terms and "hub_contact" not in model.active_terms
        assert ref.booms.axial_stiffening == 1.0 and ref.run.cfl == base.run.cfl
        pen = ref.replace(**dict(penalty_fields(ref, 4.0)))
        assert build_model(pen).params[L.P_K_CONTACT] == pytest.approx(4.0 * plain.params[L.P_K_CONTACT])
    with pytest.raises(SceneError, match="booms.axial_stiffening"):
        base.replace(**{"booms.axial_stiffening": 0.5})


def test_schedules_on_the_reference_grid_are_applied_exactly_by_nested_meshes():
    """Case C's releases rounded to whole 32-particle elements: the 63- and 125-particle meshes (62 and 124
    elements) apply exactly those lengths, while 64 particles applies its own rounding (what the mesh rows
    of docs/convergence.md remove). A release rounds the commanded length on the mesh whatever the motion, so the
    three are released 1 ms apart."""
    from sim.simulator import Simulator

    ref = reference_scene(SCENE)
    grid = on_reference_grid(ref, "case_c")
    assert [round(x / ref.booms.element_length, 9) for x in grid.lengths] == [13, 12, 6]
    for n, exact in ((32, True), (63, True), (125, True), (64, False)):
        sim = Simulator(ref.replace(**{"booms.particles": n}).ideal())
        for k, length in enumerate(grid.lengths):
            sim.advance(1e-3 * k)
            sim.release(length)
        applied = np.diff([0.0, *np.cumsum([r.applied_length for r in sim.releases])])
        assert np.allclose(applied, grid.lengths, atol=1e-9) == exact, (n, applied)
    with pytest.raises(SceneError, match="releases"):
        parse_schedule("0:0.3,1:0.001").on_grid(ref.booms.element_length, 31)


@pytest.mark.slow
def test_axial_stiffness_acts_only_through_the_axial_dashpot():
    """The mechanism (paper model, no hinge dashpots, case C, 8 draws): with the axial dashpot on, EA x4 lowers
    step 2 (measured
    -4.5 rad/s, -22 %, on 16 draws; sd of a paired difference about 3 rad/s, so SE 1.1 on 8): asserted one-sided
    at the 5 % level (1.89 SE), which such an effect passes about 98 % of the time; with the dashpot off,
    EA x4 changes nothing within max(2 %, 4.44 SE)."""
    on1 = _steps(ensemble(SCENE, "case_c", **DRAWS))
    on4 = _steps(ensemble(SCENE, "case_c", **DRAWS, **{"booms.axial_stiffening": 4.0}))
    d = paired_difference(on4[:, 1], on1[:, 1])
    assert d.mean < -t_quantile(0.90, DRAWS["replicas"] - 1) * d.se and d.mean < -0.05 * on1[:, 1].mean(), d
    off = {"booms.axial_damping_ratio": 0.0}
    _unchanged(_steps(ensemble(SCENE, "case_c", **DRAWS, **off, **{"booms.axial_stiffening": 4.0})),
               _steps(ensemble(SCENE, "case_c", **DRAWS, **off)))


@pytest.fixture(scope="module")
def reference_peaks():
    ref = reference_scene(SCENE)
    return ref, _steps(ensemble(ref, "case_c", **DRAWS))


@pytest.mark.slow
def test_the_reference_is_the_stiff_limit_of_the_penalty(reference_peaks):
    """The penalty on its stiff plateau (STIFF_CONTACT x the default) against the reference's rigid contact: every
    per-step mean within max(2 %, 4.44 SE) (8 draws detect about 10 % on the later steps; on the first step, whose
    spread is small, the 2 %: the penalty's 1-2 % wobble on its plateau, docs/convergence.md)."""
    ref, peaks = reference_peaks
    _unchanged(_steps(ensemble(ref, "case_c", **DRAWS, **dict(penalty_fields(ref, STIFF_CONTACT)))), peaks)


@pytest.mark.slow
def test_reference_does_not_move_with_a_stiffer_axial_chord(reference_peaks):
    """EA x4 on the reference (hinge dashpots): every per-step mean within max(2 %, 4.44 SE) (8 draws detect
    about 10 %, against the 17-26 % the same change makes on the paper model, which the previous test shows)."""
    ref, peaks = reference_peaks
    _unchanged(_steps(ensemble(ref, "case_c", **DRAWS, **{"booms.axial_stiffening": 4.0})), peaks)


@pytest.mark.slow
def test_a_nested_mesh_leaves_the_constant_law_unchanged():
    """The mesh mechanism's control: with the constant EI law (no softening) and the releases on the reference's
    grid, the nested 63-particle mesh changes no per-step mean beyond max(2 %, 4.44 SE) on 8 draws (measured on
    16: +0.6 / +0.7 / -0.2 %); the paper law's fold localisation is what moves (docs/convergence.md)."""
    ref = reference_scene(SCENE).replace(**{"booms.ei_law": "constant"})
    fine = reference_scene(SCENE, 63).replace(**{"booms.ei_law": "constant"})
    grid = on_reference_grid(ref, "case_c")
    _unchanged(_steps(ensemble(fine, grid, **DRAWS)), _steps(ensemble(ref, grid, **DRAWS)))


def test_convergence_report_quick(tmp_path):
    """The report's machinery on the coarse scene (8 particles per boom: its axial limit is 1) and 3 draws."""
    from dataclasses import replace

    from tests.agents.conftest import write_coarse_scene

    coarse = write_coarse_scene(tmp_path, particles=8)
    path = convergence_report(tmp_path, replace(QUICK, scene=coarse, spectra_particles=(8,)), progress=False)
    text = path.read_text()
    for section in ("## The reference", "## Does the reference move", "## What each refinement costs",
                    "### Axial stiffness", "### Hub contact", "### Mesh", "constant EI: 15 vs 8 particles"):
        assert section in text
    assert (tmp_path / "convergence.png").stat().st_size > 0
    assert "| 15 | verlet_lanes cfl 0.45 (explicit) |" in text  # the heavy mesh at its own cfl, the long step beside
    assert "| 15 | implicit_axial cfl 0.9 |" in text and "| 8 | implicit_axial cfl 0.9 |" in text
    rows = (tmp_path / "convergence.csv").read_text().splitlines()
    assert rows[0].startswith("parameter,variant,case,step,mean")
    params = {r.split(",")[0] for r in rows[1:]}
    assert {"reference", "mesh", "hub contact", "axial stiffness", "axial dashpot", "paper model"} <= params
    means = [float(r.split(",")[4]) for r in rows[1:]]
    assert all(math.isfinite(m) and m > 0 for m in means)
