"""External loads on boom particles: in-plane gravity (m g) and a tip force, with the power they put in (W),
which the external-work ledger integrates. Every stepper's loop calls these.
"""

from __future__ import annotations

from .jit import kernel


@kernel(inline=True)
def gravity_force(mass, gx, gy):
    """(fx, fy) N of in-plane gravity (gx, gy) m/s^2 on a particle of mass kg."""
    return mass * gx, mass * gy


@kernel(inline=True)
def load_power(fx, fy, vx, vy):
    """Power of a force (fx, fy) N on a particle moving at (vx, vy) m/s, W."""
    return fx * vx + fy * vy
