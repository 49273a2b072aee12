"""Stowed state of the membrane, derived from the fold pattern of ``membrane_mesh`` (hub frame, angle 0).

Method (a kinematic construction, not a simulation of folding):
1. The diagonals are rolled up with the booms (Fig. 1b): a ray node at distance d from its hub vertex goes onto
   the stowed centre line of its boom (the polyline through the stowed particles) at arclength
   s = d + s_hub/2 - offset, where offset = D + s_hub/2 - L puts the corner on the boom tip. Tie nodes therefore
   sit exactly on their boom particles. Along a polyline the straight distance never exceeds the arclength, so no
   diagonal spring is longer than its natural length.
2. Ring 0 (the hub side) is fastened to the hub and keeps its flat position.
3. A node between two diagonals starts on the arc between the two stowed ray nodes of its ring (same radius,
   polar angle interpolated across the sector), lifted out of the plane by alternating mountain / valley rings
   (the pleats parallel to the periphery), then a projection (position-based, Gauss-Seidel over the springs)
   shortens every spring that is still too long to (1 - margin) of its natural length and keeps the node inside
   the stowed envelope: hub radius <= r <= outer radius of the wound booms, |z| <= half the stowed height.

Approximations: the membrane has no thickness and is not kept from crossing itself or the booms; the excess
length of the pleats that the real fold stacks into layers is held as compressed springs, which the buckling law
(eq. 6) carries at their tiny critical force, so the stowed membrane is tension-free and (held on the hub) at
rest. References: Guest & Pellegrino, "Inextensional wrapping of flat membranes" (1992) for the wrapping-fold
geometry; the paper's Fig. 1b for which lines are rolled with the booms.
"""

from __future__ import annotations

import math

import numpy as np

from ..kernels.jit import kernel
from .membrane_mesh import Mesh

PBD_ITERATIONS = 4000
STOW_MARGIN = 1e-6  # stowed springs end at most (1 - margin) of their natural length


def polyline_point(line: np.ndarray, spacing: float, s: float) -> np.ndarray:
    """Point at arclength s (m) along a polyline of equal segments ``spacing``, continued straight past its ends."""
    n = len(line)
    i = min(max(int(math.floor(s / spacing)), 0), n - 2)
    f = s / spacing - i
    return line[i] + f * (line[i + 1] - line[i])


@kernel
def _relax(x, pinned, edges, rest, r_min, r_max, z_max, iterations):
    """Project node positions x (n, 3) so that every spring with a movable end is at most rest long and free
    nodes stay in the envelope; returns the largest remaining ratio length / rest of those springs."""
    worst = 0.0
    for _ in range(iterations):
        worst = 0.0
        for e in range(edges.shape[0]):
            a = edges[e, 0]
            b = edges[e, 1]
            dx = x[b, 0] - x[a, 0]
            dy = x[b, 1] - x[a, 1]
            dz = x[b, 2] - x[a, 2]
            wa = 0.0 if pinned[a] else 1.0
            wb = 0.0 if pinned[b] else 1.0
            if wa + wb == 0.0:
                continue  # fixed by the construction, checked by the caller
            l = math.sqrt(dx * dx + dy * dy + dz * dz)
            ratio = l / rest[e]
            if ratio > worst:
                worst = ratio
            if ratio <= 1.0:
                continue
            c = (l - rest[e]) / (l * (wa + wb))
            x[a, 0] += wa * c * dx
            x[a, 1] += wa * c * dy
            x[a, 2] += wa * c * dz
            x[b, 0] -= wb * c * dx
            x[b, 1] -= wb * c * dy
            x[b, 2] -= wb * c * dz
        for i in range(x.shape[0]):
            if pinned[i]:
                continue
            r = math.sqrt(x[i, 0] ** 2 + x[i, 1] ** 2)
            if r < r_min:
                x[i, 0] *= r_min / r
                x[i, 1] *= r_min / r
            elif r > r_max:
                x[i, 0] *= r_max / r
                x[i, 1] *= r_max / r
            if x[i, 2] > z_max:
                x[i, 2] = z_max
            elif x[i, 2] < -z_max:
                x[i, 2] = -z_max
        if worst <= 1.0:
            break
    return worst


def stow(mesh: Mesh, booms: np.ndarray, element_length: float, side: float, offset: float, hub_radius: float,
         r_max: float, half_height: float) -> np.ndarray:
    """Stowed node positions (n, 3), m. booms: stowed particles of every boom (n_booms, n_particles, 2), whose
    chords are all element_length; side: hub polygon side s_hub; offset: see the module docstring."""
    n_sectors = booms.shape[0]
    x = np.zeros((len(mesh.points), 3))
    on_ray = mesh.across == 0.0
    pinned = on_ray | (mesh.ring == 0)
    ray_pos = {}
    for k in range(n_sectors):
        for d in np.unique(mesh.ray_distance[mesh.sector == k]):
            ray_pos[k, d] = polyline_point(booms[k], element_length, d + 0.5 * side - offset)
    for i, (p, k, d, v, j) in enumerate(zip(mesh.points, mesh.sector, mesh.ray_distance, mesh.across, mesh.ring,
                                            strict=True)):
        if j == 0:
            x[i, :2] = p
            continue
        a = ray_pos[k, d]
        if v == 0.0:
            x[i, :2] = a
            continue
        b = ray_pos[(k + 1) % n_sectors, d]
        ra, rb = np.hypot(*a), np.hypot(*b)
        ta = math.atan2(a[1], a[0])
        tb = ta + (math.atan2(b[1], b[0]) - ta) % (2.0 * math.pi)
        r, t = (1.0 - v) * ra + v * rb, (1.0 - v) * ta + v * tb
        pleat = half_height * (1.0 if j % 2 else -1.0) * math.sin(math.pi * v)
        x[i] = (r * math.cos(t), r * math.sin(t), pleat)
    natural = np.linalg.norm(mesh.points[mesh.edges[:, 0]] - mesh.points[mesh.edges[:, 1]], axis=1)
    _relax(x, pinned, mesh.edges, (1.0 - STOW_MARGIN) * natural, hub_radius, r_max, half_height, PBD_ITERATIONS)
    stretch = float(np.max(np.linalg.norm(x[mesh.edges[:, 0]] - x[mesh.edges[:, 1]], axis=1) / natural)) - 1.0
    if stretch > 1e-12:
        raise ValueError(f"the fold does not stow this mesh: a spring stays {stretch:.2e} too long")
    return x
