"""Contact beyond the paper's radial hub contact: boom against boom, membrane against the hub.

Booms (in the plane): every chord is a capsule of diameter ``gap`` (about the boom thickness); a particle of one
boom closer than ``gap`` to a chord of another is pushed out along the normal of the nearest point. Chords and
particles still wound on the hub count too (a boom released early swings into its neighbours' coil): they ride
with the hub (the stepping kernel keeps them placed when contact is on), so the force on them acts on the hub
as a torque; pairs in which everything rides are internal to the rigid body and skipped.

The energy of a pair is the C1 penalty of ``boom.contact_force`` on the penetration gap - dist(p, segment); its
force on the particle is +f n and on the chord's ends -(1-t) f n and -t f n (t the
nearest point's parameter): exactly minus the gradient (the nearest point is a minimum over t), central
through the contact point, so it conserves angular momentum. In 2D the distance between two chords that do not
cross is always attained at an end of one of them, so particle-chord pairs cover chord-chord contact. A dashpot
on the normal relative velocity, ramped in with the penetration, dissipates (booked as damper power).

Broad phase: candidate pairs within gap + skin of the chord's bounding circle, rebuilt when any particle has
moved more than skin/2 since the last rebuild or a release changed the free parts (a Verlet
list: no pair can come into contact between rebuilds). Pairs of booms whose bounding boxes do not meet are
skipped in the rebuild.

Membrane-hub: a free node inside the hub radius is pushed radially out with the same penalty law and a
radial dashpot; the force is radial, so it exerts no torque on the hub.
"""

from __future__ import annotations

import math

import numpy as np

from .boom import contact_energy, contact_force
from .jit import kernel
from .layout import (
    C_META,
    C_PAIRS,
    C_REF,
    C_WHERE,
    CM_CONTACTS,
    CM_MAX_PEN,
    CM_MEM_CONTACTS,
    CM_MEM_PEN,
    CM_N,
    CM_POWER,
    CM_REBUILDS,
    M_F,
    M_FREE,
    M_MASS,
    M_V,
    M_X,
    N_CMETA,
    P_BOOM_GAP,
    P_C_BOOMS,
    P_CONTACT_DELTA,
    P_HUB_RADIUS,
    P_K_BOOMS,
    P_K_MEMBRANE_HUB,
    P_L0,
    P_SKIN,
    P_ZETA_CONTACT,
)


def contact_tuple(n_booms: int, n_particles: int, on: bool) -> tuple:
    """Contact state for the kernels: pair capacity for every particle-chord pair of distinct booms when on."""
    cap = n_booms * n_particles * (n_booms - 1) * n_particles if on else 0
    return (np.zeros((cap, 4), dtype=np.int64), np.zeros(N_CMETA), np.zeros((n_booms, n_particles, 2)),
            np.zeros(n_particles))


@kernel
def rebuild_pairs(pos, free_start, params, con):
    """Candidate particle-chord pairs of distinct booms within gap + skin (bounding circle of the chord), not
    all riding."""
    pairs = con[C_PAIRS]
    meta = con[C_META]
    ref = con[C_REF]
    nb, n = pos.shape[0], pos.shape[1]
    reach = params[P_BOOM_GAP] + params[P_SKIN]
    half = 0.55 * params[P_L0]  # half a chord, with 10 % for axial strain
    lo = np.empty((nb, 2))
    hi = np.empty((nb, 2))
    for b in range(nb):
        lo[b, 0] = lo[b, 1] = math.inf
        hi[b, 0] = hi[b, 1] = -math.inf
        for i in range(n):
            for d in range(2):
                lo[b, d] = min(lo[b, d], pos[b, i, d])
                hi[b, d] = max(hi[b, d], pos[b, i, d])
            ref[b, i, 0] = pos[b, i, 0]
            ref[b, i, 1] = pos[b, i, 1]
    k = 0
    for a in range(nb):
        fa = free_start[a]
        for b in range(nb):
            fb = free_start[b]
            if a == b or (fa >= n and fb >= n):
                continue
            if (lo[a, 0] > hi[b, 0] + reach or lo[b, 0] > hi[a, 0] + reach
                    or lo[a, 1] > hi[b, 1] + reach or lo[b, 1] > hi[a, 1] + reach):
                continue
            for i in range(n):
                px = pos[a, i, 0]
                py = pos[a, i, 1]
                # a riding particle meets only chords with a free end
                for j in range(0 if i >= fa else max(fb - 1, 0), n - 1):
                    mx = 0.5 * (pos[b, j, 0] + pos[b, j + 1, 0]) - px
                    my = 0.5 * (pos[b, j, 1] + pos[b, j + 1, 1]) - py
                    r = half + reach
                    if mx * mx + my * my < r * r:
                        pairs[k, 0] = a
                        pairs[k, 1] = i
                        pairs[k, 2] = b
                        pairs[k, 3] = j
                        k += 1
    meta[CM_N] = k
    meta[CM_REBUILDS] += 1


@kernel
def pairs_stale(pos, free_start, params, con):
    """True when some particle moved more than skin/2 since the last rebuild (riding ones turn with the hub)."""
    ref = con[C_REF]
    lim = 0.25 * params[P_SKIN] * params[P_SKIN]
    nb, n = pos.shape[0], pos.shape[1]
    for b in range(nb):
        for i in range(n):
            dx = pos[b, i, 0] - ref[b, i, 0]
            dy = pos[b, i, 1] - ref[b, i, 1]
            if dx * dx + dy * dy > lim:
                return True
    return False


@kernel(inline=True)
def _nearest(pos, a, i, b, j):
    """Nearest point of chord (b, j) to particle (a, i): parameter t, offset (dx, dy) = p - c, distance^2."""
    px = pos[a, i, 0]
    py = pos[a, i, 1]
    x0 = pos[b, j, 0]
    y0 = pos[b, j, 1]
    ex = pos[b, j + 1, 0] - x0
    ey = pos[b, j + 1, 1] - y0
    t = ((px - x0) * ex + (py - y0) * ey) / (ex * ex + ey * ey)
    t = min(max(t, 0.0), 1.0)
    dx = px - (x0 + t * ex)
    dy = py - (y0 + t * ey)
    return t, dx, dy, dx * dx + dy * dy


@kernel
def boom_contact_forces(pos, vel, free_start, params, F, con):
    """Add boom-boom contact forces to F of free particles; returns the torque on the hub of the forces on
    riding particles (clamps and the coil), N m. Damper power and counters into con[C_META]."""
    pairs = con[C_PAIRS]
    meta = con[C_META]
    gap = params[P_BOOM_GAP]
    k = params[P_K_BOOMS]
    cd = params[P_C_BOOMS]
    delta = params[P_CONTACT_DELTA]
    tau = 0.0
    power = 0.0
    for q in range(int(meta[CM_N])):
        a, i, b, j = pairs[q, 0], pairs[q, 1], pairs[q, 2], pairs[q, 3]
        t, dx, dy, d2 = _nearest(pos, a, i, b, j)
        if d2 >= gap * gap or d2 <= 0.0:
            continue
        d = math.sqrt(d2)
        pen = gap - d
        nx = dx / d
        ny = dy / d
        vn = ((vel[a, i, 0] - (1.0 - t) * vel[b, j, 0] - t * vel[b, j + 1, 0]) * nx
              + (vel[a, i, 1] - (1.0 - t) * vel[b, j, 1] - t * vel[b, j + 1, 1]) * ny)
        ramp = min(pen / delta, 1.0)
        f = contact_force(k, delta, pen) - cd * ramp * vn
        power += cd * ramp * vn * vn
        fx = f * nx
        fy = f * ny
        # riding particles move with the hub: their share of the force acts on it
        if i >= free_start[a]:
            F[a, i, 0] += fx
            F[a, i, 1] += fy
        else:
            tau += pos[a, i, 0] * fy - pos[a, i, 1] * fx
        for e, w in ((j, 1.0 - t), (j + 1, t)):
            if e >= free_start[b]:
                F[b, e, 0] -= w * fx
                F[b, e, 1] -= w * fy
            else:
                tau -= w * (pos[b, e, 0] * fy - pos[b, e, 1] * fx)
        meta[CM_MAX_PEN] = max(meta[CM_MAX_PEN], pen)
        meta[CM_CONTACTS] += 1.0
        con[C_WHERE][i] += 1.0
    meta[CM_POWER] = power
    return tau


@kernel
def boom_contact_energy(pos, params, con):
    """Penalty energy of the boom-boom pairs in contact, J (the candidate list holds every pair in contact)."""
    pairs = con[C_PAIRS]
    gap = params[P_BOOM_GAP]
    e = 0.0
    for q in range(int(con[C_META][CM_N])):
        _, _, _, d2 = _nearest(pos, pairs[q, 0], pairs[q, 1], pairs[q, 2], pairs[q, 3])
        if d2 < gap * gap:
            e += contact_energy(params[P_K_BOOMS], params[P_CONTACT_DELTA], gap - math.sqrt(d2))
    return e


@kernel
def membrane_hub_forces(mem, params, con):
    """Push free membrane nodes inside the hub radius out radially (adds to the node forces); returns the
    damper power, W. Largest penetration and contact count into con[C_META]."""
    meta = con[C_META]
    x = mem[M_X]
    v = mem[M_V]
    f = mem[M_F]
    free = mem[M_FREE]
    mass = mem[M_MASS]
    rh = params[P_HUB_RADIUS]
    k = params[P_K_MEMBRANE_HUB]
    delta = params[P_CONTACT_DELTA]
    zeta = params[P_ZETA_CONTACT]
    power = 0.0
    for i in range(x.shape[0]):
        if free[i] == 0:
            continue
        r2 = x[i, 0] ** 2 + x[i, 1] ** 2
        if r2 >= rh * rh or r2 <= 0.0:
            continue
        r = math.sqrt(r2)
        pen = rh - r
        ux = x[i, 0] / r
        uy = x[i, 1] / r
        vr = v[i, 0] * ux + v[i, 1] * uy
        c = 2.0 * zeta * math.sqrt(k * mass[i]) * min(pen / delta, 1.0)
        fr = contact_force(k, delta, pen) - c * vr
        power += c * vr * vr
        f[i, 0] += fr * ux
        f[i, 1] += fr * uy
        meta[CM_MEM_PEN] = max(meta[CM_MEM_PEN], pen)
        meta[CM_MEM_CONTACTS] += 1.0
    return power


@kernel
def membrane_hub_energy(mem, params):
    """Penalty energy of membrane nodes inside the hub radius, J."""
    x = mem[M_X]
    free = mem[M_FREE]
    rh = params[P_HUB_RADIUS]
    e = 0.0
    for i in range(x.shape[0]):
        if free[i] != 0:
            r = math.sqrt(x[i, 0] ** 2 + x[i, 1] ** 2)
            if r < rh:
                e += contact_energy(params[P_K_MEMBRANE_HUB], params[P_CONTACT_DELTA], rh - r)
    return e
