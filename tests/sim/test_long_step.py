"""The long step (implicit_axial): unbiased against the explicit stepper on the reference (rigid hub contact, in
both), on a short ensemble; the report (docs/long_step.md) writes every row."""

import numpy as np
import pytest

from sim.ensembles import ensemble
from sim.reports.convergence import on_reference_grid, reference_scene
from sim.reports.long_step import CONFIRM_CASE, QUICK, report, variants
from sim.stats import paired_difference, t_quantile

DRAWS = {"replicas": 8, "seed": 3, "t_end": 2.5}
T_ALARM = t_quantile(0.997, DRAWS["replicas"] - 1)  # 0.3 % two-sided false-alarm rate per step (4.44 SE at 8)
FIRST = {"replicas": 16, "seed": 3, "t_end": 1.0}  # case A's first step, where the impacts decide the peak
T_FIRST = t_quantile(0.997, FIRST["replicas"] - 1)  # 3.54 SE at 16


def _within(got: np.ndarray, base: np.ndarray, t: float) -> None:
    assert np.isfinite(got).all()
    for k in range(base.shape[1]):
        d = paired_difference(got[:, k], base[:, k])
        assert abs(d.mean) <= max(0.02 * base[:, k].mean(), t * d.se), (k, d)


@pytest.mark.slow
def test_implicit_axial_is_unbiased_on_the_reference():
    """On the reference, common draws: every per-step mean of implicit_axial (cfl 0.9, its step bounded by the
    bending alone, 18x the explicit one) within max(2 %, the Student quantile of a 0.3 % false alarm times the SE of
    the paired difference) of verlet_lanes': case C on 8 draws, and case A's first step on 16, where the impacts
    decide the peak (a long step that took the impacts inside its implicit chords put it 3.5 % high, 0.28 rad/s,
    about 4.5 SE at 16 draws)."""
    scene = reference_scene("booms_rotatable_hub")
    for sched, draws, t in ((on_reference_grid(scene, "case_c"), DRAWS, T_ALARM),
                            (on_reference_grid(scene, "case_a"), FIRST, T_FIRST)):
        base = ensemble(scene, sched, **draws).peaks()
        _within(ensemble(scene, sched, **draws, **{"run.stepper": "implicit_axial"}).peaks(), base, t)


def test_report_writes_every_row(tmp_path):
    """The report on 2 draws for 1.2 s: a row per variant, case and step in the per-step tables, one per variant in
    the best-schedule table, the sweep for cases A and B."""
    text = report(tmp_path, QUICK, progress=False).read_text()
    for v in variants(QUICK):
        assert text.count(f"| {v.label} |") >= 3 * 2 + 1  # 3 cases x 2 steps (1.2 s), and the best-schedule row
    for case in ("case_a", "case_b"):
        assert sum(line.startswith(f"| {case} | x") for line in text.splitlines()) == len(QUICK.sweep)
    assert (tmp_path / "long_step.csv").read_text().count("\n") > 1
    confirm = text.split(f"{CONFIRM_CASE} on {QUICK.confirm_replicas} fresh draws")[1].split("## ")[0]
    assert sum(line.startswith(("| 1 |", "| 2 |")) for line in confirm.splitlines()) == 2  # case A's steps to 1.2 s
