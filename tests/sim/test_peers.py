"""The peers bench's measurement (frequency and decay from a tip history) and this simulator's row of it."""

import math

import numpy as np
import pytest

from sim.reports.peers import F_EXACT, analyse, mode_shape, run_ours


def test_analyse_recovers_a_known_sine():
    t = np.arange(0.0, 2.0, 2.5e-4)
    y = 0.01 * np.exp(-0.05 * t) * np.sin(2 * math.pi * 1.5 * t) + 1e-5 * np.sin(2 * math.pi * 900 * t)
    freq, kept = analyse(t, y)
    assert freq == pytest.approx(1.5, rel=2e-4)  # the 900 Hz ripple is filtered out
    assert kept == pytest.approx(math.exp(-0.05 * (2.0 - 1 / 1.5)), rel=0.02)


def test_mode_shape_is_clamped_and_unit_at_the_tip():
    w, dw = mode_shape(np.array([0.0, 0.826]))
    assert w[0] == 0.0 and dw[0] == 0.0 and w[1] == pytest.approx(1.0)


def test_our_cantilever_meets_the_peer_goal():
    """Goal of the peers bench: <= 0.2 % frequency error and <= 1 % decay; RATTLE (inextensible chords) runs
    far beyond the explicit limit at the constant EI of this case."""
    row = run_ours("rattle")
    assert abs(row["frequency_error"]) < 0.002 and row["amplitude_kept"] > 0.99
    assert row["frequency_hz"] == pytest.approx(F_EXACT, rel=0.002)
