"""Signed angle between two directions, faster than libm atan2 (16 ns here; this ~5 ns).

atan follows Moshier's Cephes reduction (octants at tan(3 pi/8) and 0.66, then a rational approximation in
x^2), accurate to a few ulp. Bending energy and force both use it, so forces stay the exact gradient.
"""

from __future__ import annotations

import math

from .jit import kernel

_T3P8 = 2.41421356237309504880  # tan(3 pi / 8)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)


@kernel(inline=True)
def _atan_pos(x):
    """atan(x) for x >= 0."""
    if x > _T3P8:
        y = 0.5 * math.pi
        flag = 2
        x = -1.0 / x
    elif x > 0.66:
        y = 0.25 * math.pi
        flag = 1
        x = (x - 1.0) / (x + 1.0)
    else:
        y = 0.0
        flag = 0
    z = x * x
    p = (((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z - 7.500855792314704667340e1) * z
         - 1.228866684490136173410e2) * z - 6.485021904942025371773e1
    q = ((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z + 4.328810604912902668951e2) * z
         + 4.853903996359136964868e2) * z + 1.945506571482613964425e2
    z = x * z * p / q + x
    if flag == 2:
        z += _MOREBITS
    elif flag == 1:
        z += 0.5 * _MOREBITS
    return y + z


@kernel(inline=True)
def signed_angle(s, c):
    """atan2(s, c): the angle whose sine and cosine are proportional to s and c, in (-pi, pi]."""
    if c > 0.0:
        a = _atan_pos(abs(s) / c)
    elif c < 0.0:
        a = math.pi - _atan_pos(abs(s) / -c)
    else:
        a = 0.5 * math.pi if s != 0.0 else 0.0
    return a if s >= 0.0 else -a
