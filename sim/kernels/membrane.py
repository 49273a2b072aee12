"""Numba kernels of the membrane (paper Sec. 3.2): springs of eq. 5 with the buckling law of eq. 6, dampers
parallel to the springs, tie springs to the booms, gravity; energies and the placement of riding nodes.

The membrane data travel as one tuple ``mem`` (see ``membrane_model.MembraneModel.kernel_tuple``):
(x (n, 3) m, v (n, 3) m/s, F (n, 3) N, stowed (n, 3) m, mass (n,) kg, free (n,) int64 0/1, edges (ne, 2),
k (ne,) N/m, rest (ne,) m, l_cr (ne,) m, c (ne,) N s/m, ties (nt, 3) [node, boom, particle], tie_k (nt,) N/m,
tie_rest (nt,) m). A node that is not free rides with the hub at R(theta) stowed; forces on it act on the hub.
Booms stay in their plane: a tie's force on a boom particle keeps only its in-plane part (the out-of-plane part
is carried by the boom's out-of-plane stiffness, which the planar boom model does not resolve; it does no work).
"""

from __future__ import annotations

import math

from .jit import kernel
from .layout import (
    M_C,
    M_EDGES,
    M_F,
    M_FREE,
    M_K,
    M_LCR,
    M_MASS,
    M_REST,
    M_STOWED,
    M_TIE_K,
    M_TIE_REST,
    M_TIES,
    M_V,
    M_X,
    MD_BAD,
    MD_EXTERNAL_POWER,
    MD_POWER,
    MD_WORST,
    P_GX,
    P_GY,
    P_GZ,
    P_STRAIN_LIMIT,
)


@kernel(inline=True)
def spring_force(k, rest, l_cr, l):
    """Eq. 5 spring with the buckling cap of eq. 6: k (l - L) above l_cr, k (l_cr - L) below (N, + = tension)."""
    return k * (max(l, l_cr) - rest)


@kernel(inline=True)
def spring_energy(k, rest, l_cr, l):
    """Energy whose derivative is spring_force (J): quadratic above l_cr, linear below."""
    if l >= l_cr:
        return 0.5 * k * (l - rest) ** 2
    return 0.5 * k * (l_cr - rest) ** 2 + k * (l_cr - rest) * (l - l_cr)


@kernel(inline=True)
def place_membrane(mem, cos_t, sin_t, omega):
    """Riding nodes at R(theta) stowed with velocity omega z x r."""
    x, v, _, stow, _, free = mem[M_X], mem[M_V], mem[M_F], mem[M_STOWED], mem[M_MASS], mem[M_FREE]
    for i in range(x.shape[0]):
        if free[i] == 0:
            px = cos_t * stow[i, 0] - sin_t * stow[i, 1]
            py = sin_t * stow[i, 0] + cos_t * stow[i, 1]
            x[i, 0] = px
            x[i, 1] = py
            x[i, 2] = stow[i, 2]
            v[i, 0] = -omega * py
            v[i, 1] = omega * px
            v[i, 2] = 0.0


@kernel(inline=True)
def membrane_kick(mem, h, drift_dt):
    """v += h F / m on free nodes, then x += drift_dt v (drift_dt = 0: kick only)."""
    x, v, f, mass, free = mem[M_X], mem[M_V], mem[M_F], mem[M_MASS], mem[M_FREE]
    for i in range(x.shape[0]):
        if free[i] != 0:
            s = h / mass[i]
            for c in range(3):
                v[i, c] += s * f[i, c]
                x[i, c] += drift_dt * v[i, c]


@kernel(strict=True)
def membrane_forces(mem, pos, vel, free_start, F, params, diag):
    """Add membrane forces into mem's F (free nodes) and tie forces into the boom forces F (free particles).
    Returns the torque on the hub (N m) of forces on riding nodes and particles. diag receives [max tensile
    strain, first edge beyond the strain limit (-1), damping power W, gravity power W]."""
    x, v, fm, mass, free = mem[M_X], mem[M_V], mem[M_F], mem[M_MASS], mem[M_FREE]
    edges, k, rest, l_cr, c = mem[M_EDGES], mem[M_K], mem[M_REST], mem[M_LCR], mem[M_C]
    ties, tie_k, tie_rest = mem[M_TIES], mem[M_TIE_K], mem[M_TIE_REST]
    limit = params[P_STRAIN_LIMIT]
    gx, gy, gz = params[P_GX], params[P_GY], params[P_GZ]
    gravity = gx != 0.0 or gy != 0.0 or gz != 0.0
    n = x.shape[0]
    for i in range(n):
        fm[i, 0] = 0.0
        fm[i, 1] = 0.0
        fm[i, 2] = 0.0
    tau = 0.0
    power = 0.0
    worst = 0.0
    bad = -1
    for e in range(edges.shape[0]):
        a = edges[e, 0]
        b = edges[e, 1]
        if free[a] == 0 and free[b] == 0:
            continue  # internal to the rigid hub
        dx = x[b, 0] - x[a, 0]
        dy = x[b, 1] - x[a, 1]
        dz = x[b, 2] - x[a, 2]
        l = math.sqrt(dx * dx + dy * dy + dz * dz)
        inv = 1.0 / l
        dx *= inv
        dy *= inv
        dz *= inv
        strain = (l - rest[e]) / rest[e]
        if strain > worst:
            worst = strain
        if not strain < limit and bad < 0:
            bad = e
        dv = (v[b, 0] - v[a, 0]) * dx + (v[b, 1] - v[a, 1]) * dy + (v[b, 2] - v[a, 2]) * dz
        f = spring_force(k[e], rest[e], l_cr[e], l) + c[e] * dv
        power += c[e] * dv * dv
        fm[a, 0] += f * dx
        fm[a, 1] += f * dy
        fm[a, 2] += f * dz
        fm[b, 0] -= f * dx
        fm[b, 1] -= f * dy
        fm[b, 2] -= f * dz
    for t in range(ties.shape[0]):
        i = ties[t, 0]
        bb = ties[t, 1]
        p = ties[t, 2]
        if p < free_start[bb]:
            continue  # node and particle ride together on the hub, at the same place (folding.py)
        dx = pos[bb, p, 0] - x[i, 0]
        dy = pos[bb, p, 1] - x[i, 1]
        dz = -x[i, 2]
        l = math.sqrt(dx * dx + dy * dy + dz * dz)
        if l <= tie_rest[t]:
            continue  # a slack tie carries no force
        f = tie_k[t] * (l - tie_rest[t]) / l
        fm[i, 0] += f * dx
        fm[i, 1] += f * dy
        fm[i, 2] += f * dz
        F[bb, p, 0] -= f * dx
        F[bb, p, 1] -= f * dy
    gpower = 0.0
    for i in range(n):
        if free[i] == 0:
            tau += x[i, 0] * fm[i, 1] - x[i, 1] * fm[i, 0]
        elif gravity:
            m = mass[i]
            fm[i, 0] += m * gx
            fm[i, 1] += m * gy
            fm[i, 2] += m * gz
            gpower += m * (gx * v[i, 0] + gy * v[i, 1] + gz * v[i, 2])
    diag[MD_WORST] = worst
    diag[MD_BAD] = bad
    diag[MD_POWER] = power
    diag[MD_EXTERNAL_POWER] = gpower
    return tau


@kernel(strict=True)
def membrane_energy(mem, pos, out):
    """out = [kinetic energy of free nodes J, strain energy of springs and ties J, angular momentum of free
    nodes kg m^2/s, max tensile strain]. Riding nodes' kinetic energy is in the hub's (their inertia is)."""
    x, v, mass, free = mem[M_X], mem[M_V], mem[M_MASS], mem[M_FREE]
    edges, k, rest, l_cr = mem[M_EDGES], mem[M_K], mem[M_REST], mem[M_LCR]
    ties, tie_k, tie_rest = mem[M_TIES], mem[M_TIE_K], mem[M_TIE_REST]
    kin = 0.0
    ang = 0.0
    for i in range(x.shape[0]):
        if free[i] != 0:
            kin += 0.5 * mass[i] * (v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
            ang += mass[i] * (x[i, 0] * v[i, 1] - x[i, 1] * v[i, 0])
    stored = 0.0
    worst = 0.0
    for e in range(edges.shape[0]):
        a = edges[e, 0]
        b = edges[e, 1]
        l = math.sqrt((x[b, 0] - x[a, 0]) ** 2 + (x[b, 1] - x[a, 1]) ** 2 + (x[b, 2] - x[a, 2]) ** 2)
        stored += spring_energy(k[e], rest[e], l_cr[e], l)
        worst = max(worst, (l - rest[e]) / rest[e])
    for t in range(ties.shape[0]):
        i = ties[t, 0]
        l = math.sqrt((pos[ties[t, 1], ties[t, 2], 0] - x[i, 0]) ** 2 + (pos[ties[t, 1], ties[t, 2], 1] - x[i, 1]) ** 2
                      + x[i, 2] ** 2)
        if l > tie_rest[t]:
            stored += 0.5 * tie_k[t] * (l - tie_rest[t]) ** 2
    out[0] = kin
    out[1] = stored
    out[2] = ang
    out[3] = worst
    return out


@kernel(strict=True)
def first_nonfinite_node(mem):
    """Index of the first free node with a non-finite position or velocity (-1 if none)."""
    x, v, free = mem[M_X], mem[M_V], mem[M_FREE]
    for i in range(x.shape[0]):
        if free[i] != 0:
            for c in range(3):
                if not (math.isfinite(x[i, c]) and math.isfinite(v[i, c])):
                    return i
    return -1
