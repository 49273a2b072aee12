"""Assemble the membrane of a scene: mesh, spring constants (eq. 5), buckling lengths (eq. 6), masses, dampers,
ties to the booms, the stowed state and the release rule. Built only for scenes with a [membrane] section."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..config.scene import MembraneParams, Scene
from ..errors import SceneError
from .folding import stow
from .membrane_mesh import (
    Mesh,
    annular_polygon,
    buckling_length,
    lumped_masses,
    sector_frame,
    spring_constants,
)


@dataclass(frozen=True)
class MembraneModel:
    """Arrays of the membrane in the hub frame. Nodes (n,), springs (ne,), ties (nt,)."""

    mesh: Mesh
    stowed: np.ndarray  # (n, 3) m
    mass: np.ndarray  # (n,) kg
    edges: np.ndarray  # (ne, 2) int64
    k: np.ndarray  # (ne,) N/m
    rest: np.ndarray  # (ne,) natural lengths, m
    l_cr: np.ndarray  # (ne,) buckling lengths, m
    c: np.ndarray  # (ne,) dashpots, N s/m
    release_arclength: np.ndarray  # (n,) a node is free once the boom is free from this arclength on, m
    ties: np.ndarray  # (nt, 3) int64 [node, boom, particle]
    tie_k: np.ndarray  # (nt,) N/m
    tie_rest: np.ndarray  # (nt,) m
    omega_max: float  # Gershgorin bound of the membrane rows, rad/s
    damping_rate_max: float  # 1/s
    tie_row: float  # what the ties add to the omega^2 bound of a tied boom particle, 1/s^2

    @property
    def corners(self) -> np.ndarray:
        """Indices of the corner nodes (outermost ring on the rays)."""
        m = self.mesh
        return np.nonzero((m.ring == m.ring.max()) & (m.across == 0.0))[0]

    def free_mask(self, free_start: np.ndarray, element_length: float) -> np.ndarray:
        """(n,) int64: 1 for nodes whose boom is free from their arclength on (boom particles i >= free_start)."""
        fs = free_start[self.mesh.sector]
        return (self.release_arclength >= fs * element_length - 1e-9).astype(np.int64)

    def kernel_tuple(self, x: np.ndarray, v: np.ndarray, f: np.ndarray, free: np.ndarray) -> tuple:
        """The ``mem`` tuple the kernels take (membrane_forces module docstring)."""
        return (x, v, f, self.stowed, self.mass, free, self.edges, self.k, self.rest, self.l_cr, self.c,
                self.ties, self.tie_k, self.tie_rest)


def empty_tuple(n_booms: int) -> tuple:
    """A ``mem`` tuple without nodes: boom-only scenes pass it so one compiled kernel serves both."""
    z3 = np.zeros((0, 3))
    z = np.zeros(0)
    zi = np.zeros(0, dtype=np.int64)
    return (z3, z3.copy(), z3.copy(), z3.copy(), z, zi, np.zeros((0, 2), dtype=np.int64), z, z, z, z,
            np.zeros((0, 3), dtype=np.int64), z, z)


def tie_particles(n_particles: int, ties: int) -> np.ndarray:
    """Boom particles carrying the ties: evenly along the boom, the last at the tip (never the root)."""
    idx = np.rint(np.arange(1, ties + 1) * (n_particles - 1) / ties).astype(np.int64)
    return np.unique(idx[idx > 0])


def build_membrane(scene: Scene, booms: np.ndarray, element_length: float, boom_particle_mass: float,
                   boom_stowed_thickness: float) -> MembraneModel:
    """The membrane of ``scene`` tied to booms stowed at ``booms`` (n_booms, n_particles, 2), m. Cached on what
    it depends on (an environment rebuilds its scene at every reset); the arrays are shared: do not modify."""
    booms = np.ascontiguousarray(booms, dtype=np.float64)
    return _build(scene.membrane, scene.hub.radius, scene.booms.length, booms.tobytes(), booms.shape,
                  element_length, boom_particle_mass, boom_stowed_thickness)


@lru_cache(maxsize=8)
def _build(mp: MembraneParams, r_in: float, boom_length: float, booms_bytes: bytes, shape: tuple[int, ...],
           element_length: float, boom_particle_mass: float, boom_stowed_thickness: float) -> MembraneModel:
    booms = np.frombuffer(booms_bytes, dtype=np.float64).reshape(shape)
    nb, n = booms.shape[:2]
    _, tangents, side, ray = sector_frame(nb, r_in, mp.outer_radius)
    offset = ray + 0.5 * side - boom_length
    if offset <= 0.0:
        need = math.hypot(r_in, boom_length + 0.5 * side)
        raise SceneError("membrane.outer_radius", mp.outer_radius,
                         f"> {need:.4f} m: the corners must lie beyond the deployed boom tips")
    tied = tie_particles(n, mp.ties)
    tie_d = tied * element_length - 0.5 * side + offset
    keep = tie_d > 0.0
    tied, tie_d = tied[keep], tie_d[keep]
    try:
        mesh = annular_polygon(nb, r_in, mp.outer_radius, mp.rings, tuple(tie_d), mp.inner_segments)
    except ValueError as exc:
        raise SceneError("membrane.rings", mp.rings, f">= {len(tie_d) + 1} (one ring per tie): {exc}") from exc
    k = spring_constants(mesh, mp.youngs_modulus, mp.poisson_ratio, mp.thickness)
    if np.any(k <= 0.0):
        raise SceneError("membrane.rings", mp.rings, "a mesh whose eq. 5 springs are all positive (finer rings)")
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    rest = np.linalg.norm(mesh.points[a] - mesh.points[b], axis=1)
    l_cr = buckling_length(rest, mp.thickness, mp.buckling_alpha)
    mass = lumped_masses(mesh, mp.density, mp.thickness)
    mu = mass[a] * mass[b] / (mass[a] + mass[b])
    c = 2.0 * mp.damping_ratio * np.sqrt(k * mu)

    r_max = float(np.linalg.norm(booms, axis=2).max()) + 0.5 * boom_stowed_thickness
    try:
        stowed = stow(mesh, booms, element_length, side, offset, r_in, r_max, 0.5 * mp.stowed_height)
    except ValueError as exc:
        raise SceneError("membrane", "fold", f"a membrane the spiral fold can stow: {exc}") from exc

    release = np.where(mesh.ring == 0, -np.inf, mesh.ray_distance + 0.5 * side - offset)  # ring 0: never
    ties, tie_rest = [], []
    roots = (r_in + 0.5 * boom_stowed_thickness) * np.stack(
        [np.cos(2 * np.pi * np.arange(nb) / nb), np.sin(2 * np.pi * np.arange(nb) / nb)], axis=1)
    for kb in range(nb):
        for p, d in zip(tied, tie_d, strict=True):
            node = np.nonzero((mesh.sector == kb) & (mesh.across == 0.0) & np.isclose(mesh.ray_distance, d,
                                                                                      atol=1e-12))[0]
            ties.append((int(node[0]), kb, int(p)))
            deployed = roots[kb] + p * element_length * tangents[kb]
            tie_rest.append(float(np.linalg.norm(mesh.points[node[0]] - deployed)))
    ties = np.array(ties, dtype=np.int64)
    k_tie = mp.tie_stiffness if mp.tie_stiffness is not None else mp.youngs_modulus * mp.thickness
    tie_k = np.full(len(ties), k_tie)

    row_k = np.zeros(len(mass))
    row_c = np.zeros(len(mass))
    for end in (a, b):
        np.add.at(row_k, end, 2.0 * k)
        np.add.at(row_c, end, 2.0 * c)
    np.add.at(row_k, ties[:, 0], 2.0 * tie_k)
    omega = math.sqrt(float(np.max(row_k / mass)))
    return MembraneModel(mesh, stowed, mass, mesh.edges.astype(np.int64), k, rest, l_cr, c, release, ties,
                         tie_k, np.array(tie_rest), omega, float(np.max(row_c / mass)),
                         2.0 * k_tie / boom_particle_mass)
