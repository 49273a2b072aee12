"""The converged reference: its numerical parameters, the mechanism behind the axial-stiffness effect, and
statistical tests that refining the converged parameters does not move the reference (docs/convergence.md)."""

import math

import numpy as np
import pytest

from sim import SceneError, load_scene
from sim.ensembles import ensemble
from sim.kernels import layout as L
from sim.model.assemble import build_model
from sim.reports.convergence import (
    CONTACT_FACTOR,
    QUICK,
    convergence_report,
    limit_stiffening,
    reference_scene,
    spectra,
)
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


def test_reference_puts_the_axial_spectrum_above_the_bending_spectrum():
    """The axial limit is defined by the model's own spectrum: with the reference's stiffening the lowest axial
    mode of the straight clamped boom is 2.5x its highest bending mode (the formulas are the continuum rod's
    first mode and the Gershgorin bound of the hinge stencil, both within 1 % of the eigenvalues at 32 particles),
    and without it the two spectra overlap (the drain of docs/convergence.md)."""
    s = limit_stiffening(load_scene(SCENE))
    assert 10.0 < s < 30.0
    stiffest = 0.0879 * float(build_model(load_scene(SCENE)).ei_boom.max())  # the limit is set on the stiffest boom
    plain, stiff = spectra(particles=(32,), factors=(1.0, s), ei=stiffest)
    assert plain["axial_lowest"] < plain["bending_top"]
    assert stiff["axial_lowest"] / stiff["bending_top"] == pytest.approx(2.5, rel=0.02)
    # the limit grows as l0^-4: the bending cutoff goes as 1/l0^2, the axial mode as sqrt(EA)
    s64 = limit_stiffening(load_scene(SCENE).replace(**{"booms.particles": 64}))
    assert s64 / s == pytest.approx((63 / 31) ** 4, rel=0.01)


def test_reference_scene_fields():
    ref = reference_scene(SCENE)
    plain = build_model(load_scene(SCENE))
    assert ref.hub.contact_stiffness == pytest.approx(CONTACT_FACTOR * plain.params[L.P_K_CONTACT])
    assert build_model(ref).params[L.P_EA] == pytest.approx(ref.booms.axial_stiffening * plain.params[L.P_EA])
    # the stiffening is numerical: the EI floor (flattened section) and boom-boom contact keep the physical EA
    assert ref.booms.flattened_ei == load_scene(SCENE).booms.flattened_ei
    with_contact = {"contact.booms": True}
    assert build_model(ref.replace(**with_contact)).params[L.P_K_BOOMS] == pytest.approx(
        build_model(load_scene(SCENE).replace(**with_contact)).params[L.P_K_BOOMS])
    with pytest.raises(SceneError, match="booms.axial_stiffening"):
        load_scene(SCENE).replace(**{"booms.axial_stiffening": 0.5})


@pytest.mark.slow
def test_axial_stiffness_acts_only_through_the_axial_dashpot():
    """The mechanism (paper model, case C, 8 draws): with the axial dashpot on, EA x4 lowers step 2 (measured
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
def test_reference_does_not_move_with_a_stiffer_hub_contact(reference_peaks):
    """Hub contact x4 on the reference: every per-step mean within max(2 %, 4.44 SE) (8 draws detect about 10 %;
    docs/convergence.md's 32 draws resolve the 4-7 % that still move on some later steps)."""
    ref, peaks = reference_peaks
    k = ref.hub.contact_stiffness
    _unchanged(_steps(ensemble(ref, "case_c", **DRAWS, **{"hub.contact_stiffness": 4.0 * k})), peaks)


@pytest.mark.slow
def test_reference_does_not_move_with_a_stiffer_axial_limit(reference_peaks):
    """EA x4 beyond the reference's axial limit: every per-step mean within max(2 %, 4.44 SE) (8 draws detect
    about 10 %, against the 17-26 % the same change makes on the paper model)."""
    ref, peaks = reference_peaks
    s = ref.booms.axial_stiffening
    _unchanged(_steps(ensemble(ref, "case_c", **DRAWS, **{"booms.axial_stiffening": 4.0 * s})), peaks)


def test_convergence_report_quick(tmp_path):
    """The report's machinery on the coarse scene (8 particles per boom: its axial limit is 1) and 3 draws."""
    from dataclasses import replace

    from tests.agents.conftest import write_coarse_scene

    coarse = write_coarse_scene(tmp_path, particles=8)
    path = convergence_report(tmp_path, replace(QUICK, scene=coarse, spectra_particles=(8,)), progress=False)
    text = path.read_text()
    for section in ("## The reference", "## Does the reference move", "## What each refinement costs",
                    "### Axial stiffness", "### Hub contact", "### Mesh"):
        assert section in text
    assert (tmp_path / "convergence.png").stat().st_size > 0
    rows = (tmp_path / "convergence.csv").read_text().splitlines()
    assert rows[0].startswith("parameter,variant,case,step,mean")
    params = {r.split(",")[0] for r in rows[1:]}
    assert {"reference", "mesh", "hub contact", "axial stiffness", "axial dashpot", "paper model"} <= params
    means = [float(r.split(",")[4]) for r in rows[1:]]
    assert all(math.isfinite(m) and m > 0 for m in means)
