"""Hinge dashpots (booms.bending_damping_time): on ensembles they take the axial stiffness out of the answer
and let the inextensible stepper (RATTLE) run the measured EI law at 3.7x the explicit step without bias
(docs/hinge_damping.md); the study's command writes every row."""

import numpy as np
import pytest

from sim.ensembles import ensemble
from sim.reports.hinge_damping import BETA, Settings, hinge_damping_report, variants
from sim.stats import paired_difference, t_quantile

SCENE = "booms_rotatable_hub"
DRAWS = {"replicas": 8, "seed": 3, "t_end": 2.5}
T_ALARM = t_quantile(0.997, DRAWS["replicas"] - 1)  # 0.3 % two-sided false-alarm rate per step (4.44 SE at 8)
DAMPED = {"booms.ei_law": "paper", "booms.bending_damping_time": BETA}


def _unchanged(peaks, base):
    """Every per-step mean within max(2 %, T_ALARM SE of the paired difference) of the base's."""
    for k in range(base.shape[1]):
        d = paired_difference(peaks[:, k], base[:, k])
        assert abs(d.mean) <= max(0.02 * base[:, k].mean(), T_ALARM * d.se), (k, d)


@pytest.fixture(scope="module")
def damped_peaks():
    return ensemble(SCENE, "case_c", **DRAWS, **DAMPED).peaks()


@pytest.mark.slow
def test_with_hinge_dashpots_the_axial_stiffness_leaves_the_answer(damped_peaks):
    """EA x4 with hinge dashpots: every per-step mean within max(2 %, 4.44 SE) on 8 draws (they detect about 10 %;
    the same change moves the paper model's later steps by 20 %, docs/hinge_damping.md)."""
    _unchanged(ensemble(SCENE, "case_c", **DRAWS, **DAMPED, **{"booms.axial_stiffening": 4.0}).peaks(),
               damped_peaks)


@pytest.mark.slow
def test_with_hinge_dashpots_rattle_runs_the_measured_law_unbiased(damped_peaks):
    """RATTLE (inextensible chords) at cfl 0.25, 3.7x the explicit step, on the paper's EI law: every replica
    finishes and every per-step mean is within max(2 %, 4.44 SE) of the explicit stepper's (without the dashpots
    the energy guard stops it, docs/work_precision.md)."""
    peaks = ensemble(SCENE, "case_c", **DRAWS, **DAMPED, **{"run.stepper": "rattle", "run.cfl": 0.25}).peaks()
    assert np.isfinite(peaks).all()
    _unchanged(peaks, damped_peaks)


def test_study_writes_every_row(tmp_path):
    """The study on 2 draws for 0.6 s (one release step) at 40 particles: every variant finishes, with a row in
    the table and the CSV."""
    s = Settings(replicas=2, t_end=0.6, particles=40)
    text = hinge_damping_report(tmp_path, s, progress=False).read_text()
    labels = [v[0] for v in variants(s)]
    for label in labels:
        assert f"| {label} |" in text
    assert text.count("| 2/2 |") == len(labels)
    rows = (tmp_path / "hinge_damping.csv").read_text().splitlines()
    assert len(rows) == len(labels) + 1
