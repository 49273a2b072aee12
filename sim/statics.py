"""Static equilibrium and small-vibration modes of the free particles, from the model's own force kernel.

Used for validation against beam theory (tip deflection P L^3 / 3 EI, cantilever frequencies) and by the
benchmarks; the hub is held fixed and velocities are zero, so dampers exert nothing.
"""

from __future__ import annotations

import math

import numpy as np

from .kernels import layout as L
from .kernels.boom import boom_forces
from .simulator import Simulator


def _free_index(sim: Simulator) -> tuple[np.ndarray, np.ndarray]:
    n = sim.model.n_particles
    b, i = np.nonzero(np.arange(n)[None, :] >= sim.free_start[:, None])
    return b, i


def free_forces(sim: Simulator, pos: np.ndarray | None = None) -> np.ndarray:
    """Force on every free degree of freedom (N) at positions pos (default: current), zero velocity."""
    m = sim.model
    pos = sim.pos if pos is None else pos
    F = np.zeros_like(pos)
    u = np.zeros_like(pos)
    ln = np.ones(pos.shape[:2])
    diag = np.zeros(L.N_DIAG)
    ct, st = math.cos(sim.hub[L.H_ANGLE]), math.sin(sim.hub[L.H_ANGLE])
    boom_forces(m.arrays, pos, np.zeros_like(pos), sim.free_start, ct, st, 0.0, F, u, ln, diag)
    b, i = _free_index(sim)
    return F[b, i].ravel()


def stiffness_matrix(sim: Simulator, rel_step: float = 1e-7) -> np.ndarray:
    """K = -dF/dx over the free DOFs by central differences (step rel_step * l0), N/m."""
    b, i = _free_index(sim)
    n_dof = 2 * len(b)
    h = rel_step * sim.model.element_length
    K = np.empty((n_dof, n_dof))
    for k in range(n_dof):
        p = sim.pos.copy()
        p[b[k // 2], i[k // 2], k % 2] += h
        fp = free_forces(sim, p)
        p[b[k // 2], i[k // 2], k % 2] -= 2 * h
        fm = free_forces(sim, p)
        K[:, k] = -(fp - fm) / (2 * h)
    return 0.5 * (K + K.T)


def solve_static(sim: Simulator, tol: float = 1e-12, max_iter: int = 50) -> int:
    """Newton iterations on the free positions until the update is below tol * boom length; returns the
    iterations used. (The force residual cannot go below EA * machine epsilon, ~3e-11 N here.)"""
    b, i = _free_index(sim)
    limit = tol * sim.scene.booms.length
    for it in range(1, max_iter + 1):
        dx = np.linalg.solve(stiffness_matrix(sim), free_forces(sim))
        sim.pos[b, i] += dx.reshape(-1, 2)
        if np.max(np.abs(dx)) < limit:
            return it
    raise RuntimeError(f"static solve did not converge in {max_iter} iterations (|dx| = {np.abs(dx).max():.3e})")


def natural_frequencies(sim: Simulator, count: int = 3) -> np.ndarray:
    """Lowest ``count`` natural frequencies of the free particles about the current state, Hz."""
    _, i = _free_index(sim)
    minv = 1.0 / np.sqrt(np.repeat(sim.model.mass[i], 2))
    A = minv[:, None] * stiffness_matrix(sim) * minv[None, :]
    w2 = np.linalg.eigvalsh(A)
    return np.sqrt(np.clip(w2[:count], 0.0, None)) / (2.0 * math.pi)
