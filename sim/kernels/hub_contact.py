"""Hub contact of a boom particle: a radial penalty pushing a free particle back out to its stowed radius r_stow
(the coil below it), C1 in the penetration (a quadratic onset over delta, then linear), so the symplectic
stepper keeps its energy accuracy through contact events. Boom-boom and membrane contact (kernels/contact.py)
use the same law.
"""

from __future__ import annotations

import math

from .jit import kernel


@kernel(inline=True)
def contact_force(k, delta, pen):
    """Penalty force (N) of stiffness k (N/m) at penetration pen >= 0 (m), ramped over delta (m)."""
    return 0.5 * k * pen * pen / delta if pen < delta else k * (pen - 0.5 * delta)


@kernel(inline=True)
def contact_energy(k, delta, pen):
    """Energy of contact_force integrated over the penetration, J."""
    if pen < delta:
        return k * pen * pen * pen / (6.0 * delta)
    return k * (0.5 * pen * pen - 0.5 * delta * pen + delta * delta / 6.0)


@kernel(inline=True)
def hub_contact(x, y, r_stow, k, delta):
    """(fx, fy) N on a particle at (x, y) m with stowed radius r_stow m: radial, zero outside r_stow (and at the
    axis, where the direction is undefined). Contact is rare: the square root and division only on a hit."""
    r2 = x * x + y * y
    if r2 < r_stow * r_stow and r2 > 0.0:
        r = math.sqrt(r2)
        fc = contact_force(k, delta, r_stow - r) / r
        return fc * x, fc * y
    return 0.0, 0.0
