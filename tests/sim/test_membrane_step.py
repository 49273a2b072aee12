"""The membrane-step report (docs/membrane_step.md) on 2 draws for 0.15 s: a row per configuration and step (the
worst step too), the ledgers of both steppers, and the long step's row compared with the reference on the same
draws."""

import csv

from sim.reports.membrane_step import QUICK, VARIANTS, report


def test_report_writes_every_row(tmp_path):
    text = report(tmp_path, QUICK, progress=False).read_text()
    for v in VARIANTS:
        assert text.count(f"| {v.label} | step 1 |") == 1
        assert text.count(f"| {v.label} | worst step |") == 1
    rows = list(csv.DictReader((tmp_path / "membrane_step.csv").open()))
    assert len(rows) == 2 * len(VARIANTS)
    long = [r for r in rows if r["configuration"] == VARIANTS[-1].label]
    assert all(float(r["diff_lo"]) <= float(r["diff"]) <= float(r["diff_hi"]) for r in long)
    assert "| implicit_axial cfl 0.9 | 8.0" in text  # its step, the membrane's bound (8.06e-6 s), in the ledgers
