"""Bending stiffness laws EI(phi) of eq. 7 and their energy integrals.

A law is a table of branches ``[x_start, c0, c1, c2]`` (x = |phi_ref| in rad, ascending x_start, the first 0):
on each branch EI(x) = c0 + c1 x + c2 x^2 (N m^2). The hinge energy needs G(x) = int_0^x EI(s) s ds, which is
exact on polynomial branches, so the bending force is exactly minus the gradient of the stored energy even
for the discontinuous law.

Every table has TABLE_ROWS rows (shorter laws are padded with rows that never start, x_start = inf), so one
branch-free evaluation (``ei_at`` on the coefficients ``ei_law`` unpacks) serves the scalar and the lane loops.

Laws: ``paper`` (eq. 7 verbatim, jumps at pi/30 and pi/9), ``smooth`` (continuous and monotone through the
same anchor values 0.0879 at pi/30, 3.8e-3 at pi/9, then the paper's linear branch) and ``constant``.
Both measured laws are floored at a positive EI so the linear branch never reaches zero (it would at
|phi| ~ 2.6 rad); scenes floor it at the flattened section's EI = E A^3 / (48 w^2) = 1.42e-3 N m^2 (reached at
1.77 rad), which removes the falling moment that otherwise folds the root of a boom permanently.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel

X1 = math.pi / 30.0
X2 = math.pi / 9.0
EI_SMALL = 0.0879  # N m^2, eq. 7 for |phi| < pi/30
EI_KNEE = 3.8e-3  # N m^2, eq. 7 linear branch at pi/9
EI_SLOPE = 1.68e-3  # N m^2 per rad, eq. 7 linear branch
EI_QUAD_A = 0.307  # eq. 7 quadratic branch
EI_QUAD_B = 3.48e-3

LAWS = ("paper", "smooth", "constant")
TABLE_ROWS = 4  # branches of the longest law (paper and smooth: eq. 7's three and the floor)


def _linear_and_floor(floor: float) -> list[list[float]]:
    """Eq. 7 linear branch from pi/9, then the floor where it would fall below it."""
    rows = [[X2, EI_KNEE + EI_SLOPE * X2, -EI_SLOPE, 0.0]]
    x_floor = X2 + (EI_KNEE - floor) / EI_SLOPE
    rows.append([x_floor, floor, 0.0, 0.0])
    return rows


def padded(rows: list[list[float]]) -> np.ndarray:
    """A branch table of TABLE_ROWS rows: ``rows`` then copies of the last with x_start = inf (never start)."""
    if len(rows) > TABLE_ROWS:
        raise ValueError(f"an EI law of {len(rows)} branches; the kernels take at most {TABLE_ROWS}")
    out = np.array(rows + [rows[-1]] * (TABLE_ROWS - len(rows)), dtype=float)
    out[len(rows):, 0] = np.inf
    return out


def law_table(law: str, ei_constant: float = EI_SMALL, floor: float = 1e-4) -> np.ndarray:
    """Branch table of the named law (see module docstring), shape (TABLE_ROWS, 4)."""
    if law == "constant":
        return padded([[0.0, ei_constant, 0.0, 0.0]])
    if not 0.0 < floor < EI_QUAD_B:
        raise ValueError(f"EI floor {floor} must lie in (0, {EI_QUAD_B}) N m^2")
    if law == "paper":
        a, p, b = EI_QUAD_A, X2, EI_QUAD_B
    elif law == "smooth":
        a, p, b = (EI_SMALL - EI_KNEE) / (X2 - X1) ** 2, X2, EI_KNEE
    else:
        raise ValueError(f"unknown EI law {law!r}; choose one of {LAWS}")
    rows = [[0.0, EI_SMALL, 0.0, 0.0], [X1, a * p * p + b, -2.0 * a * p, a]]
    return padded(rows + _linear_and_floor(floor))


@kernel(inline=True)
def ei_law(table):
    """The coefficients of a TABLE_ROWS-row table as one tuple (x1, x2, x3, a0, b0, c0, ..., a3, b3, c3), which
    a loop keeps in registers: row r holds EI = a_r + b_r x + c_r x^2 from x_r on (x_0 = 0)."""
    return (table[1, 0], table[2, 0], table[3, 0], table[0, 1], table[0, 2], table[0, 3], table[1, 1],
            table[1, 2], table[1, 3], table[2, 1], table[2, 2], table[2, 3], table[3, 1], table[3, 2], table[3, 3])


@kernel(inline=True)
def ei_at(law, x):
    """EI at |phi_ref| = x of the coefficients ``law`` (ei_law), N m^2: the branch x lies on (rows ascend). Its
    branches hold nothing but arithmetic, so in a lane loop the compiler turns them into selects."""
    x1, x2, x3, a0, b0, c0, a1, b1, c1, a2, b2, c2, a3, b3, c3 = law
    if x < x1:
        return a0 + x * (b0 + x * c0)
    if x < x2:
        return a1 + x * (b1 + x * c1)
    if x < x3:
        return a2 + x * (b2 + x * c2)
    return a3 + x * (b3 + x * c3)


@kernel
def ei_value(table, x):
    """EI at |phi_ref| = x of a branch table, N m^2."""
    return ei_at(ei_law(table), x)


@kernel(inline=True)
def _g_poly(c0, c1, c2, x):
    x2 = x * x
    return x2 * (0.5 * c0 + x * (c1 / 3.0 + 0.25 * c2 * x))


@kernel(strict=True)
def ei_energy_integral(table, x):
    """G(x) = int_0^x EI(s) s ds, J m^0 per (rad^2 N m^2) scale; x = |phi_ref|."""
    g = 0.0
    n = table.shape[0]
    for k in range(n):
        a = table[k, 0]
        if x <= a:
            break
        b = x if k == n - 1 else min(x, table[k + 1, 0])
        c0, c1, c2 = table[k, 1], table[k, 2], table[k, 3]
        g += _g_poly(c0, c1, c2, b) - _g_poly(c0, c1, c2, a)
    return g


@kernel(inline=True)
def hinge_moment(law, phi, inv_hinge_len, ref_len):
    """Bending moment of a hinge of length 1 / inv_hinge_len (m) at angle phi (eq. 3), N m, for the coefficients
    ``law`` (ei_law). The law is evaluated on curvature: phi_ref = phi * ref_len / hinge_len."""
    x = abs(phi) * ref_len * inv_hinge_len
    return ei_at(law, x) * phi * inv_hinge_len


@kernel(inline=True)
def hinge_dashpot(beta_ei, rate, inv_hinge_len):
    """Moment (N m) and dissipated power (W) of a hinge's material (Kelvin-Voigt) damping at hinge angle rate
    ``rate`` rad/s: c = beta EI0 / hinge_len, stiffness proportional, so a bending mode of frequency omega gets a
    damping ratio beta omega / 2 (beta_ei = beta EI0, N m^2 s)."""
    c = beta_ei * inv_hinge_len
    return c * rate, c * rate * rate


@kernel
def hinge_moment_of(table, phi, hinge_len, ref_len):
    """hinge_moment of a branch table and a hinge length (m), N m (for callers outside the loops)."""
    return hinge_moment(ei_law(table), phi, 1.0 / hinge_len, ref_len)


@kernel(strict=True)
def hinge_energy(table, phi, hinge_len, ref_len):
    """Stored energy of a hinge, J: (hinge_len / ref_len^2) * G(|phi| ref_len / hinge_len)."""
    x = abs(phi) * ref_len / hinge_len
    return hinge_len / (ref_len * ref_len) * ei_energy_integral(table, x)


def ei_max(table: np.ndarray) -> float:
    """Largest EI the law takes (bounds the bending stiffness for the stable-step estimate), N m^2."""
    xs = np.concatenate([table[:, 0], table[1:, 0] - 1e-12, [10.0]])
    return float(max(ei_value(table, float(x)) for x in xs if 0.0 <= x < np.inf))
