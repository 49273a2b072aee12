"""The signed angle between two directions, atan2(s, c) in (-pi, pi]: the one implementation every kernel uses
(scalar loops and lane loops alike), so bending energy and force share it and forces stay the exact gradient.

Branch-free (selects only, one division), so a loop over lanes vectorizes: |s|, |c| are ordered so the ratio lies
in [0, 1], reduced once more about tan(pi/8), then an odd polynomial; about one ulp, like libm, at a third of its
cost. ``angle_split`` / ``angle_finish`` expose the reduction so a caller can share one division among several
quotients (kernels/lanes.py does).
"""

from __future__ import annotations

import math

from .jit import kernel

_T3P8 = 0.41421356237309504880  # tan(pi / 8)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)

# atan(x) = x P(x^2) on |x| <= tan(pi/8): least-squares fit at 200 Chebyshev nodes, in 50-digit arithmetic, of
# atan(sqrt z) / sqrt z on [0, tan(pi/8)^2]; 2.3e-16 relative error in double.
_P0, _P1, _P2, _P3, _P4, _P5, _P6, _P7, _P8, _P9, _P10 = (
    1.0, -0.3333333333332858, 0.19999999998882076, -0.14285714182978565, 0.11111106255995819,
    -0.09090774712795827, 0.07689975128569665, -0.06640410811535268, 0.056892235017660546,
    -0.043504452574300106, 0.021163217481242648)


@kernel(inline=True)
def angle_split(s, c):
    """The reduction of atan2(s, c): (nn, dd, swap, big) with atan2 = angle_finish(nn / dd, ...), |nn / dd| <=
    tan(pi/8), dd > 0."""
    a_s = abs(s)
    a_c = abs(c)
    swap = a_s > a_c
    num = a_c if swap else a_s
    den = a_s if swap else a_c
    big = num > _T3P8 * den
    nn = num - den if big else num
    dd = num + den if big else den
    dd = dd if dd > 0.0 else 1.0
    return nn, dd, swap, big


@kernel(inline=True)
def angle_finish(x, swap, big, s, c):
    """atan2(s, c) from the reduced quotient x = nn / dd of angle_split: the polynomial, then the octant."""
    z = x * x
    # Estrin's scheme: the same polynomial in five dependent steps instead of eleven (a scalar loop waits on it)
    z2 = z * z
    z4 = z2 * z2
    r0 = (_P0 + _P1 * z) + (_P2 + _P3 * z) * z2
    r1 = (_P4 + _P5 * z) + (_P6 + _P7 * z) * z2
    r2 = (_P8 + _P9 * z) + _P10 * z2
    p = (r0 + r1 * z4) + r2 * (z4 * z4)
    r = x * p
    r = (0.25 * math.pi + (r + 0.5 * _MOREBITS)) if big else r
    r = (0.5 * math.pi - r + _MOREBITS) if swap else r
    r = math.pi - r if c < 0.0 else r
    return -r if s < 0.0 else r


@kernel(inline=True)
def signed_angle(s, c):
    """atan2(s, c): the angle whose sine and cosine are proportional to s and c, in (-pi, pi]."""
    nn, dd, swap, big = angle_split(s, c)
    return angle_finish(nn / dd, swap, big, s, c)
