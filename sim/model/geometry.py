"""Stowed and deployed geometry of the booms around the hub (hub frame, hub angle 0).

Stowed: boom k starts on the hub surface at polar angle 2*pi*k/n and winds counter-clockwise as an
Archimedean spiral r(psi) = R + t/2 + b*psi with pitch b = n*t/(2*pi): after 2*pi/n a boom reaches the start of
the next one and lies on top of it, so the radius grows by one stowed thickness t per boom passed (six
interleaved layers). Particles sit on the spiral at chord distance exactly l0, so the stowed state carries no
axial strain. The root leaves the hub tangentially (as the diagonals of the spiral fold, Fig. 1b).

Straight: the boom deployed along its root tangent, for validation scenes.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np


def _spiral_point(phase: float, r0: float, pitch: float, psi: float) -> np.ndarray:
    r = r0 + pitch * psi
    return np.array([r * math.cos(phase + psi), r * math.sin(phase + psi)])


def root_geometry(n_booms: int, hub_radius: float,
                  phase_offsets: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Root points on the hub surface and their CCW tangents, shapes (n, 2) and (n, 2); phase offsets (rad)
    turn each boom's root from its nominal angle 2 pi k / n."""
    phase = 2.0 * np.pi * np.arange(n_booms) / n_booms
    if phase_offsets is not None:
        phase = phase + phase_offsets
    roots = hub_radius * np.stack([np.cos(phase), np.sin(phase)], axis=1)
    tangents = np.stack([-np.sin(phase), np.cos(phase)], axis=1)
    return roots, tangents


def stowed_spiral(n_booms: int, n_particles: int, l0: float, hub_radius: float, thickness: float,
                  phase_offsets: np.ndarray | None = None, radius_offsets: np.ndarray | None = None) -> np.ndarray:
    """Particle positions of the wound booms, shape (n_booms, n_particles, 2), m.

    The centre line starts at radius R + t/2 (+ the boom's radius offset, m) and angle 2 pi k / n (+ its phase
    offset, rad); each next particle is found by bisection on the spiral parameter so that its chord to the
    previous one is l0 (to 1e-13 m), so imperfect stowage carries no axial prestress either. Cached:
    environments rebuild scenes at every reset.
    """
    zeros = (0.0,) * n_booms
    phases = zeros if phase_offsets is None else tuple(float(x) for x in phase_offsets)
    radii = zeros if radius_offsets is None else tuple(float(x) for x in radius_offsets)
    return _stowed_spiral(n_booms, n_particles, l0, hub_radius, thickness, phases, radii).copy()


@lru_cache(maxsize=64)
def _stowed_spiral(n_booms: int, n_particles: int, l0: float, hub_radius: float, thickness: float,
                   phases: tuple[float, ...], radii: tuple[float, ...]) -> np.ndarray:
    pitch = n_booms * thickness / (2.0 * np.pi)
    pos = np.empty((n_booms, n_particles, 2))
    for k in range(n_booms):
        r0 = hub_radius + 0.5 * thickness + radii[k]
        phase = 2.0 * np.pi * k / n_booms + phases[k]
        psi = 0.0
        pos[k, 0] = _spiral_point(phase, r0, pitch, 0.0)
        for i in range(1, n_particles):
            prev = pos[k, i - 1]
            lo, hi = psi, psi + 4.0 * l0 / r0
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if np.linalg.norm(_spiral_point(phase, r0, pitch, mid) - prev) < l0:
                    lo = mid
                else:
                    hi = mid
                if hi - lo < 1e-15:
                    break
            psi = 0.5 * (lo + hi)
            pos[k, i] = _spiral_point(phase, r0, pitch, psi)
    return pos


def straight_booms(n_booms: int, n_particles: int, l0: float, hub_radius: float) -> np.ndarray:
    """Booms deployed straight along their root tangents, shape (n_booms, n_particles, 2), m."""
    roots, tangents = root_geometry(n_booms, hub_radius)
    s = l0 * np.arange(n_particles)
    return roots[:, None, :] + s[None, :, None] * tangents[:, None, :]


def clamp_directions(pos: np.ndarray, hub_radius: float, phase_offsets: np.ndarray | None = None) -> np.ndarray:
    """Direction imposed at each particle when it is the clamp (root of the free part), shape like pos.

    Particle 0: the hub tangent (the boom leaves the hub tangentially). Particle c > 0: the bisector of the
    two stowed chords meeting at c, so a freshly released stowed boom starts with the correct root moment
    (half-hinge angle = half the chord angle) and no energy jump. The tip never clamps; it gets its chord.
    """
    n_booms = pos.shape[0]
    _, tangents = root_geometry(n_booms, hub_radius, phase_offsets)
    chords = np.diff(pos, axis=1)
    chords /= np.linalg.norm(chords, axis=2, keepdims=True)
    d = np.empty_like(pos)
    d[:, 0] = tangents
    bis = chords[:, :-1] + chords[:, 1:]
    d[:, 1:-1] = bis / np.linalg.norm(bis, axis=2, keepdims=True)
    d[:, -1] = chords[:, -1]
    return d
