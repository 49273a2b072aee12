"""Lateral (structural) damping of a boom particle: mass proportional, on the particle's velocity relative to the
hub frame with its part along the boom's tangent removed, so rigid rotation with the hub and axial sliding are not
damped and the term is internal (its torque on the hub balances the particle's). Every stepper's loop calls it.
"""

from __future__ import annotations

from .jit import kernel

DEGENERATE = 1e-24  # |t|^2 below which the tangent is undefined (folded back on itself): no projection


@kernel(inline=True)
def tangent_inverse(t2):
    """1 / |t|^2 of a tangent t of squared length t2 (1/m^2 or 1), 0 where it is degenerate."""
    return 1.0 / t2 if t2 > DEGENERATE else 0.0


@kernel(inline=True)
def lateral_damping(vx, vy, x, y, omega, tx, ty, t_inv, c):
    """(fx, fy) N, power W and torque on the hub N m of a particle at (x, y) m with velocity (vx, vy) m/s under
    damping c = alpha m (kg/s), tangent (tx, ty) with t_inv = tangent_inverse(|t|^2), hub rate omega rad/s."""
    rx = vx + omega * y
    ry = vy - omega * x
    vt = (rx * tx + ry * ty) * t_inv
    rx -= vt * tx
    ry -= vt * ty
    fx = -c * rx
    fy = -c * ry
    return fx, fy, c * (rx * rx + ry * ry), y * fx - x * fy
