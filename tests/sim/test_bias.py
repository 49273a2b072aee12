"""The ensemble-bias report's bookkeeping: each row against the base on its own model, and the detectable bias."""

from __future__ import annotations

import re

import pytest

from sim.reports.bias import CONFIGS, POWER_SE, REFERENCE, REFERENCE_MODEL, TOLERANCE, reading, reference_of


def test_each_row_is_compared_with_the_explicit_half_step_on_its_own_model():
    for cfg in CONFIGS:
        base = reference_of(cfg)
        assert base.reference_model == cfg.reference_model
        assert base.cfl == 0.45
    assert REFERENCE.stepper == "verlet" and REFERENCE_MODEL.stepper == "verlet_lanes"
    assert any(cfg.stepper == "implicit_axial" and cfg.reference_model for cfg in CONFIGS)


@pytest.mark.parametrize("se", [0.01, 0.5])
def test_the_detectable_bias_is_the_threshold_plus_the_power_margin(se):
    """A row of reference mean 10 rad/s: the test flags |d| > max(2 % of 10, 2 SE), and a bias POWER_SE standard
    errors beyond that threshold is flagged with 80 % power."""
    mean_ref, diff = 10.0, 0.1
    row = ["case_c", 1, "x", mean_ref + diff, 0.0, 0.0, diff, 0.0, 0.0, 32, 0, "unbiased", se]
    text = reading([row], {})
    got = float(re.search(r"detects a bias of ([0-9.]+) %", text).group(1))
    want = 100 * (max(TOLERANCE * mean_ref, 2 * se) + POWER_SE * se) / mean_ref
    assert got == pytest.approx(want, abs=0.05)
