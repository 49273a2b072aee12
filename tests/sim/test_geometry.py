"""Stowed spiral: exact chords, one thickness per boom passed, roots tangential on the hub surface."""

import numpy as np
import pytest

from sim.model.geometry import clamp_directions, stowed_spiral, straight_booms


def test_stowed_chords_are_natural_length():
    pos = stowed_spiral(6, 32, 0.826 / 31, 0.065, 0.0055)
    chords = np.linalg.norm(np.diff(pos, axis=1), axis=2)
    assert np.max(np.abs(chords - 0.826 / 31)) < 1e-12


def test_spiral_layers_grow_by_thickness():
    t = 0.0055
    pos = stowed_spiral(6, 32, 0.826 / 31, 0.065, t)
    r = np.linalg.norm(pos, axis=2)
    assert r[:, 0] == pytest.approx(0.065 + t / 2)
    ang = np.unwrap(np.arctan2(pos[0, :, 1], pos[0, :, 0]))
    # Archimedean spiral: dr/dpsi = n t / (2 pi), so one thickness per 60 degrees
    slope = np.polyfit(ang - ang[0], r[0], 1)[0]
    assert slope == pytest.approx(6 * t / (2 * np.pi), rel=1e-9)
    # all six booms are the same spiral rotated by 60 degrees
    rot = np.array([[0.5, -np.sqrt(3) / 2], [np.sqrt(3) / 2, 0.5]])
    assert np.allclose(pos[1], pos[0] @ rot.T, atol=1e-12)


def test_clamp_directions_unit_and_tangential_root():
    pos = stowed_spiral(6, 32, 0.826 / 31, 0.065, 0.0055)
    d = clamp_directions(pos, 0.065)
    assert np.allclose(np.linalg.norm(d, axis=2), 1.0)
    radial = pos[:, 0] / np.linalg.norm(pos[:, 0], axis=1, keepdims=True)
    assert np.allclose(np.sum(d[:, 0] * radial, axis=1), 0.0)


def test_straight_boom_tip_radius():
    pos = straight_booms(6, 32, 0.826 / 31, 0.065)
    assert np.linalg.norm(pos[:, -1], axis=1) == pytest.approx(np.hypot(0.065, 0.826))
