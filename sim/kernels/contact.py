"""Contact beyond the paper's radial hub contact: boom against boom, membrane against the hub.

Booms (in the plane): every chord is a capsule of diameter ``gap`` (about the boom thickness); a particle of one
boom closer than ``gap`` to a chord of another is pushed out along the normal of the nearest point. Chords and
particles still wound on the hub count too (a boom released early swings into its neighbours' coil): they ride
with the hub (the stepping kernel keeps them placed when contact is on), so the force on them acts on the hub
as a torque; pairs in which everything rides are internal to the rigid body and skipped.

The energy of a pair is the C1 penalty of ``hub_contact.contact_force`` on the penetration gap - dist(p, segment); its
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

Membrane-booms (stiffness per node: its mass times ``P_K_MEMBRANE_BOOMS``, 1/s^2, so every node's contact
has the same frequency and the film's load, which grows with a node's area like its mass, meets a proportional
stiffness): a boom is a ribbon, in-plane half thickness ``P_MB_RADIUS`` around its chords and half width
``P_MB_HALF_WIDTH`` along the hub axis. A free node inside a ribbon is pushed out the shorter way: in the plane
along the normal of the nearest chord point (the chord's ends take the reaction, as for boom-boom contact), or
along the axis over the ribbon's edge (the reaction goes into the ribbon's out-of-plane stiffness, which the
in-plane boom model holds rigid). The energy is the penalty of the smaller penetration. The stowed fold lays the
film on the booms' centre lines, so a node takes part only once it has been seen clear of every ribbon at a
rebuild of its candidate list (it is "armed"): the film wound with a boom is not shot off it at the release.
"""

from __future__ import annotations

import math

import numpy as np

from .hub_contact import contact_energy, contact_force
from .jit import kernel
from .layout import (
    C_ARMED,
    C_MBREF,
    C_META,
    C_MPAIRS,
    C_MREF,
    C_PAIRS,
    C_REF,
    C_WHERE,
    CM_CONTACTS,
    CM_MAX_PEN,
    CM_MB_CONTACTS,
    CM_MB_N,
    CM_MB_PEN,
    CM_MB_POWER,
    CM_MB_REBUILDS,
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
    P_K_MEMBRANE_BOOMS,
    P_K_MEMBRANE_HUB,
    P_L0,
    P_MB_HALF_WIDTH,
    P_MB_RADIUS,
    P_SKIN,
    P_ZETA_CONTACT,
)


def contact_tuple(n_booms: int, n_particles: int, on: bool, n_nodes: int = 0, membrane_booms: bool = False) -> tuple:
    """Contact state for the kernels: pair capacity for every particle-chord pair of distinct booms when on, and
    for every node-chord pair with membrane-boom contact."""
    cap = n_booms * n_particles * (n_booms - 1) * n_particles if on else 0
    nm = n_nodes if membrane_booms else 0
    mcap = nm * n_booms * (n_particles - 1)
    return (np.zeros((cap, 4), dtype=np.int64), np.zeros(N_CMETA), np.zeros((n_booms, n_particles, 2)),
            np.zeros(n_particles), np.zeros((mcap, 3), dtype=np.int64), np.zeros((nm, 3)),
            np.zeros((n_booms if nm else 0, n_particles, 2)), np.zeros(nm, dtype=np.int64))


@kernel(strict=True)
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


@kernel(strict=True)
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


@kernel(inline=True)
def _damped_penalty(k, delta, c, pen, vn):
    """Normal force (N, positive apart) of the C1 penalty at penetration pen (m) with a dashpot c (N s/m) on the
    approach speed -vn, ramped in over delta so the force is continuous at first touch; and the dashpot's power, W."""
    ramp = min(pen / delta, 1.0)
    return contact_force(k, delta, pen) - c * ramp * vn, c * ramp * vn * vn


@kernel(inline=True)
def _react_on_chord(pos, F, free_start, b, j, t, fx, fy):
    """Minus the force (fx, fy) on chord (b, j) at parameter t, shared by its ends; returns the torque on the hub
    of the shares on riding ends (they move with the hub), N m."""
    tau = 0.0
    for e, w in ((j, 1.0 - t), (j + 1, t)):
        if e >= free_start[b]:
            F[b, e, 0] -= w * fx
            F[b, e, 1] -= w * fy
        else:
            tau -= w * (pos[b, e, 0] * fy - pos[b, e, 1] * fx)
    return tau


@kernel(strict=True)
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
        f, p = _damped_penalty(k, delta, cd, pen, vn)
        power += p
        fx = f * nx
        fy = f * ny
        # riding particles move with the hub: their share of the force acts on it
        if i >= free_start[a]:
            F[a, i, 0] += fx
            F[a, i, 1] += fy
        else:
            tau += pos[a, i, 0] * fy - pos[a, i, 1] * fx
        tau += _react_on_chord(pos, F, free_start, b, j, t, fx, fy)
        meta[CM_MAX_PEN] = max(meta[CM_MAX_PEN], pen)
        meta[CM_CONTACTS] += 1.0
        con[C_WHERE][i] += 1.0
    meta[CM_POWER] = power
    return tau


@kernel(strict=True)
def boom_contact_energy(pos, free_start, params, con, brute):
    """Penalty energy of the boom-boom pairs in contact, J: over the candidate list (which holds every pair in
    contact), or (``brute``) over every pair of distinct booms not wholly riding, which needs no up-to-date list
    and leaves it untouched."""
    gap = params[P_BOOM_GAP]
    k = params[P_K_BOOMS]
    delta = params[P_CONTACT_DELTA]
    e = 0.0
    if brute:
        nb, n = pos.shape[0], pos.shape[1]
        for a in range(nb):
            for i in range(n):
                for b in range(nb):
                    if b == a:
                        continue
                    for j in range(0 if i >= free_start[a] else max(free_start[b] - 1, 0), n - 1):
                        d2 = _nearest(pos, a, i, b, j)[3]
                        if d2 < gap * gap:
                            e += contact_energy(k, delta, gap - math.sqrt(d2))
        return e
    pairs = con[C_PAIRS]
    for q in range(int(con[C_META][CM_N])):
        _, _, _, d2 = _nearest(pos, pairs[q, 0], pairs[q, 1], pairs[q, 2], pairs[q, 3])
        if d2 < gap * gap:
            e += contact_energy(k, delta, gap - math.sqrt(d2))
    return e


@kernel(strict=True)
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


@kernel(strict=True)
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


@kernel(inline=True)
def _ribbon(pos, b, j, px, py, z, rc, hw):
    """Node (px, py, z) against chord (b, j)'s ribbon: parameter t, in-plane offset (dx, dy), distance d, in-plane
    and axial penetrations (negative: clear)."""
    x0 = pos[b, j, 0]
    y0 = pos[b, j, 1]
    ex = pos[b, j + 1, 0] - x0
    ey = pos[b, j + 1, 1] - y0
    t = min(max(((px - x0) * ex + (py - y0) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
    dx = px - (x0 + t * ex)
    dy = py - (y0 + t * ey)
    d = math.sqrt(dx * dx + dy * dy)
    return t, dx, dy, d, rc - d, hw - abs(z)


@kernel(strict=True)
def rebuild_membrane_pairs(mem, pos, params, con, arm):
    """Candidate (node, boom, chord) pairs of free nodes within the ribbon + skin of the chord (and of the band along
    the axis); with ``arm``, a free node clear of every ribbon is armed."""
    x = mem[M_X]
    free = mem[M_FREE]
    pairs = con[C_MPAIRS]
    meta = con[C_META]
    mref = con[C_MREF]
    bref = con[C_MBREF]
    armed = con[C_ARMED]
    rc = params[P_MB_RADIUS]
    hw = params[P_MB_HALF_WIDTH]
    skin = params[P_SKIN]
    nb, n = pos.shape[0], pos.shape[1]
    r = 0.55 * params[P_L0] + rc + skin
    lo = np.empty((nb, 2))
    hi = np.empty((nb, 2))
    for b in range(nb):
        for d in range(2):
            lo[b, d] = math.inf
            hi[b, d] = -math.inf
        for i in range(n):
            for d in range(2):
                lo[b, d] = min(lo[b, d], pos[b, i, d])
                hi[b, d] = max(hi[b, d], pos[b, i, d])
                bref[b, i, d] = pos[b, i, d]
    k = 0
    for node in range(x.shape[0]):
        for d in range(3):
            mref[node, d] = x[node, d]
        if free[node] == 0:
            continue
        px = x[node, 0]
        py = x[node, 1]
        z = x[node, 2]
        inside = False
        if abs(z) < hw + skin:
            for b in range(nb):
                if (px < lo[b, 0] - r or px > hi[b, 0] + r or py < lo[b, 1] - r or py > hi[b, 1] + r):
                    continue
                for j in range(n - 1):
                    mx = 0.5 * (pos[b, j, 0] + pos[b, j + 1, 0]) - px
                    my = 0.5 * (pos[b, j, 1] + pos[b, j + 1, 1]) - py
                    if mx * mx + my * my >= r * r:
                        continue
                    pen_d, pen_z = _ribbon(pos, b, j, px, py, z, rc, hw)[4:]
                    inside = inside or (pen_d > 0.0 and pen_z > 0.0)
                    if pen_d > -skin:  # within the ribbon + skin of the chord itself
                        pairs[k, 0] = node
                        pairs[k, 1] = b
                        pairs[k, 2] = j
                        k += 1
        if arm and not inside:
            armed[node] = 1
    meta[CM_MB_N] = k
    meta[CM_MB_REBUILDS] += 1


@kernel(strict=True)
def membrane_pairs_stale(mem, pos, params, con):
    """True when a free node or a boom particle moved more than skin/2 since the last membrane-boom rebuild (a
    branch-free maximum: the loops vectorize)."""
    x = mem[M_X]
    free = mem[M_FREE]
    mref = con[C_MREF]
    bref = con[C_MBREF]
    worst = 0.0
    for node in range(x.shape[0]):
        d2 = ((x[node, 0] - mref[node, 0]) ** 2 + (x[node, 1] - mref[node, 1]) ** 2
              + (x[node, 2] - mref[node, 2]) ** 2)
        worst = max(worst, d2 * free[node])
    for b in range(pos.shape[0]):
        for i in range(pos.shape[1]):
            worst = max(worst, (pos[b, i, 0] - bref[b, i, 0]) ** 2 + (pos[b, i, 1] - bref[b, i, 1]) ** 2)
    return worst > 0.25 * params[P_SKIN] * params[P_SKIN]


@kernel(strict=True)
def membrane_boom_forces(mem, pos, vel, free_start, params, F, con):
    """Push armed free nodes out of the boom ribbons (node forces into mem's F, the in-plane reaction into F of
    free boom particles); returns the torque on the hub of the reaction on riding particles, N m. Damper power
    and counters into con[C_META]."""
    x = mem[M_X]
    v = mem[M_V]
    fm = mem[M_F]
    mass = mem[M_MASS]
    pairs = con[C_MPAIRS]
    meta = con[C_META]
    armed = con[C_ARMED]
    rc = params[P_MB_RADIUS]
    hw = params[P_MB_HALF_WIDTH]
    kappa = params[P_K_MEMBRANE_BOOMS]
    delta = params[P_CONTACT_DELTA]
    zeta = params[P_ZETA_CONTACT]
    tau = 0.0
    power = 0.0
    r0 = 0.6 * params[P_L0] + rc  # half a chord at the strain limit 0.2, plus the ribbon: nearer pairs only
    for q in range(int(meta[CM_MB_N])):
        node, b, j = pairs[q, 0], pairs[q, 1], pairs[q, 2]
        z = x[node, 2]
        if armed[node] == 0 or abs(z) >= hw:
            continue
        mx = 0.5 * (pos[b, j, 0] + pos[b, j + 1, 0]) - x[node, 0]
        my = 0.5 * (pos[b, j, 1] + pos[b, j + 1, 1]) - x[node, 1]
        if mx * mx + my * my >= r0 * r0:
            continue
        t, dx, dy, d, pen_d, pen_z = _ribbon(pos, b, j, x[node, 0], x[node, 1], z, rc, hw)
        if pen_d <= 0.0 or pen_z <= 0.0:
            continue
        k = kappa * mass[node]
        c = 2.0 * zeta * k / math.sqrt(kappa)
        if pen_d <= pen_z and d > 0.0:
            nx = dx / d
            ny = dy / d
            vn = ((v[node, 0] - (1.0 - t) * vel[b, j, 0] - t * vel[b, j + 1, 0]) * nx
                  + (v[node, 1] - (1.0 - t) * vel[b, j, 1] - t * vel[b, j + 1, 1]) * ny)
            f, p = _damped_penalty(k, delta, c, pen_d, vn)
            power += p
            fx = f * nx
            fy = f * ny
            fm[node, 0] += fx
            fm[node, 1] += fy
            tau += _react_on_chord(pos, F, free_start, b, j, t, fx, fy)
            pen = pen_d
        else:
            sz = 1.0 if z >= 0.0 else -1.0
            vz = v[node, 2] * sz
            f, p = _damped_penalty(k, delta, c, pen_z, vz)
            power += p
            fm[node, 2] += f * sz
            pen = pen_z
        meta[CM_MB_PEN] = max(meta[CM_MB_PEN], pen)
        meta[CM_MB_CONTACTS] += 1.0
    meta[CM_MB_POWER] = power
    return tau


@kernel(strict=True)
def membrane_boom_energy(mem, pos, params, con, brute):
    """Penalty energy of armed nodes inside boom ribbons, J: over the candidate list, or (``brute``) over every
    chord, which needs no up-to-date list."""
    x = mem[M_X]
    free = mem[M_FREE]
    mass = mem[M_MASS]
    armed = con[C_ARMED]
    pairs = con[C_MPAIRS]
    rc = params[P_MB_RADIUS]
    hw = params[P_MB_HALF_WIDTH]
    kappa = params[P_K_MEMBRANE_BOOMS]
    delta = params[P_CONTACT_DELTA]
    nb, n = pos.shape[0], pos.shape[1]
    e = 0.0
    if brute:
        for node in range(x.shape[0]):
            if free[node] == 0 or armed[node] == 0 or abs(x[node, 2]) >= hw:
                continue
            for b in range(nb):
                for j in range(n - 1):
                    pen_d, pen_z = _ribbon(pos, b, j, x[node, 0], x[node, 1], x[node, 2], rc, hw)[4:]
                    if pen_d > 0.0 and pen_z > 0.0:
                        e += contact_energy(kappa * mass[node], delta, min(pen_d, pen_z))
        return e
    for q in range(int(con[C_META][CM_MB_N])):
        node, b, j = pairs[q, 0], pairs[q, 1], pairs[q, 2]
        if armed[node] == 0:
            continue
        pen_d, pen_z = _ribbon(pos, b, j, x[node, 0], x[node, 1], x[node, 2], rc, hw)[4:]
        if pen_d > 0.0 and pen_z > 0.0:
            e += contact_energy(kappa * mass[node], delta, min(pen_d, pen_z))
    return e
