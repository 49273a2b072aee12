"""The implicit axial chords of ``constraints.shake_positions`` (compliant chords) on the lane layout of
kernels/lanes.py: the same Newton iteration on the chords' backward-Euler law, with rigid hub contact held the
same way, the booms as SIMD lanes.

Particle rows are flat, k = i * lanes + b; chord rows are shifted by one lane row (chord j of boom b at
(j + 1) * lanes + b), so the chord before the root chord and the chord after the tip exist and stay zero, and
every pass runs over all lanes with selects instead of branches. Each boom's tridiagonal system is solved by
Thomas with the lanes innermost (the rows below a lane's clamp are the identity), and the hub couples the booms by
the same rank-one term as ``constraints._solve`` (Sherman-Morrison). A projection that holds a particle on the hub
tells kernels/lanes.py to take the step again as explicit sub-steps, whose impacts are the held particles' own
(hold_free, reflect_held). The chord and contact laws (hold_on_radius, impact_velocity, compliant_residual,
chord_work) are constraints.py's.
Helpers called per element take numbers, not the scratch: the loops stay vectorizable.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from .constraints import (
    W_MU,
    chord_work,
    compliant_residual,
    hold_on_radius,
    impact_velocity,
    kick_energy,
    turn_work,
)
from .jit import kernel

# The solver's scratch, each row (n_particles + 1) * lanes long, its own allocation: chord rows (shifted) first.
Chords = namedtuple("Chords", [
    "sx", "sy",  # old chord vectors, m (the current ones in the velocity half)
    "ls",  # old chord length, m
    "mu",  # accumulated multipliers: dt^2 times the chord's end-of-step tension over its old length, kg
    "diag", "up", "low", "rhs", "a",  # the system's rows; a: the hub's column (root chords)
    "y", "z", "cp", "ib",  # solutions for rhs and a; Thomas coefficients and inverse pivots
    "act",  # 1 on the chords the solver holds (from the clamp to the tip)
    "err",  # the residual's size per chord, m^2
    "xo", "yo",  # particle rows: positions before the drift, m
    "vxo", "vyo",  # velocities at the start of the step, m/s (a long step taken again as explicit sub-steps)
    "nx", "ny",  # radial unit at the start of the step (at the end, in reflect_held)
    "vn", "vk",  # radial approach velocity and the radial part of this step's first kick, m/s
    "held",  # 1 while the particle is held on its stowed radius
    "hx", "hy",  # a held particle's radial at the start of the step (zero unless held)
    "qx", "qy",  # a held particle's position over (its radial . position), 1/m (zero unless held)
    "inv_m",  # 1 / mass on free particles, 0 elsewhere, 1/kg
])


@kernel(inline=True)
def chord_scratch(mass, free, W, clamp):
    """The solver's scratch (Chords, separate allocations): the multipliers loaded from the scalar scratch W
    (constraints.W_MU, kept between calls as the Newton iteration's warm start), the mask of the solved chords and
    the inverse masses (mass kg and free 0/1: flat lane rows)."""
    nl, n = W.shape[0], W.shape[1]
    size = (n + 1) * nl
    C = Chords(np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size),
               np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size),
               np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size),
               np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size),
               np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size))
    act, mu, inv_m = C.act, C.mu, C.inv_m
    for b in range(nl):
        for j in range(clamp[b], n - 1):
            act[(j + 1) * nl + b] = 1.0
            mu[(j + 1) * nl + b] = W[b, j, W_MU]
    for k in range(n * nl):
        inv_m[k] = 1.0 / mass[k] if free[k] != 0.0 else 0.0
    return C


@kernel(inline=True)
def store_multipliers(C, W, clamp):
    """The multipliers back into the scalar scratch W: the next call starts where this one stopped, so a run
    split into calls is the run in one call."""
    nl, n = W.shape[0], W.shape[1]
    mu = C.mu
    for b in range(nl):
        for j in range(clamp[b], n - 1):
            W[b, j, W_MU] = mu[(j + 1) * nl + b]


@kernel(inline=True)
def save_positions(C, X, Y, lo, nl):
    """The positions before the drift, rows from the lowest clamp on."""
    xo, yo = C.xo, C.yo
    for k in range(np.uint64(lo * nl), np.uint64(X.shape[0])):
        xo[k] = X[k]
        yo[k] = Y[k]


@kernel(inline=True)
def _copy_rows(x, y, vx, vy, to_x, to_y, to_vx, to_vy, lo, nl):
    """Four flat rows into four others, from the lowest clamp's row on."""
    for k in range(np.uint64(lo * nl), np.uint64(x.shape[0])):
        to_x[k] = x[k]
        to_y[k] = y[k]
        to_vx[k] = vx[k]
        to_vy[k] = vy[k]


@kernel(inline=True)
def save_state(C, X, Y, VX, VY, lo, nl):
    """The positions and velocities at the start of the step, rows from the lowest clamp on."""
    _copy_rows(X, Y, VX, VY, C.xo, C.yo, C.vxo, C.vyo, lo, nl)


@kernel(inline=True)
def restore_state(C, X, Y, VX, VY, lo, nl):
    """Back to the state save_state kept."""
    _copy_rows(C.xo, C.yo, C.vxo, C.vyo, X, Y, VX, VY, lo, nl)


@kernel(inline=True)
def old_chords(C, lo, nl):
    """The chords before the drift (from the saved positions) and their lengths."""
    xo, yo, act = C.xo, C.yo, C.act
    sx_, sy_, ls_ = C.sx, C.sy, C.ls
    u = np.uint64(nl)
    k_lo = np.uint64(lo * nl)
    k_end = np.uint64(xo.shape[0] - nl)
    for k in range(k_lo, k_end - u):
        a = act[k + u] != 0.0
        sx = xo[k + u] - xo[k]
        sy = yo[k + u] - yo[k]
        sx_[k + u] = sx if a else 0.0
        sy_[k + u] = sy if a else 0.0
        ls_[k + u] = math.sqrt(sx * sx + sy * sy) if a else 0.0


@kernel(inline=True)
def radial_start(C, VX, VY, FX, FY, lo, nl, dt):
    """Each particle's radial at the start of the step (from the saved positions), its radial velocity after the
    first kick and the radial part of that kick (FX, FY: the step's first forces), which tell a resting particle
    from an impact. Call after the first kick."""
    xo, yo = C.xo, C.yo
    nx_, ny_, vn_, vk_, im_ = C.nx, C.ny, C.vn, C.vk, C.inv_m
    for k in range(np.uint64(lo * nl), np.uint64(VX.shape[0])):
        r = math.sqrt(xo[k] * xo[k] + yo[k] * yo[k])
        inv = 1.0 / r if r > 0.0 else 0.0
        nx = xo[k] * inv
        ny = yo[k] * inv
        nx_[k] = nx
        ny_[k] = ny
        vn_[k] = nx * VX[k] + ny * VY[k]
        vk_[k] = 0.5 * dt * im_[k] * (nx * FX[k] + ny * FY[k])


@kernel(inline=True)
def inside_count(X, Y, free_, rs_, lo, nl):
    """How many free particles are inside their stowed radius (rs_, m)."""
    hits = 0.0
    for k in range(np.uint64(lo * nl), np.uint64(X.shape[0])):
        hits += 1.0 if (free_[k] != 0.0) & (X[k] * X[k] + Y[k] * Y[k] < rs_[k] * rs_[k]) else 0.0
    return hits


@kernel(inline=True)
def hold_free(C, X, Y, VX, VY, FX, FY, free_, rs_, lo, nl, dt):
    """Rigid hub contact with explicit chords, the position half (after the drift; FX, FY: the step's first forces):
    a free particle whose drift ends inside its stowed radius (rs_, m) is put back on it along the step's initial
    radial (constraints.hold_on_radius, radials from radial_start), and its half-step velocity moves by the same
    displacement / dt, a radial impulse at its old position (no torque about the axis). The particle alone takes
    the impulse: with the chords resolved by the step, the impact is faster than they are, as in the stiff limit
    of the penalty. Returns how many particles it holds."""
    nx_, ny_, held_ = C.nx, C.ny, C.held
    k_lo = np.uint64(lo * nl)
    k_end = np.uint64(X.shape[0])
    if inside_count(X, Y, free_, rs_, lo, nl) == 0.0:  # a cheap pass first: contact is rare
        for k in range(k_lo, k_end):
            held_[k] = 0.0
        return 0.0
    radial_start(C, VX, VY, FX, FY, lo, nl, dt)
    count = 0.0
    for k in range(k_lo, k_end):
        ux = X[k]
        uy = Y[k]
        x, y, held = hold_on_radius(ux, uy, nx_[k], ny_[k], rs_[k])
        h = (held != 0.0) & (free_[k] != 0.0)
        held_[k] = 1.0 if h else 0.0
        count += 1.0 if h else 0.0
        VX[k] += (x - ux) / dt if h else 0.0
        VY[k] += (y - uy) / dt if h else 0.0
        X[k] = x if h else ux
        Y[k] = y if h else uy
    return count


@kernel(inline=True)
def reflect_held(C, X, Y, VX, VY, lo, nl):
    """The velocity half of an impact on the held particles: each leaves with the reflection of its radial approach
    velocity, zero when it rests (constraints.impact_velocity, see constraints.reflect_held); C.nx, C.ny receive the
    radial at the end of the step (zero unless held). With explicit chords this is the whole velocity half."""
    held_, mx_, my_, vn_, vk_ = C.held, C.nx, C.ny, C.vn, C.vk
    for k in range(np.uint64(lo * nl), np.uint64(X.shape[0])):
        r = math.sqrt(X[k] * X[k] + Y[k] * Y[k])
        held = held_[k] != 0.0
        mx = X[k] / r if held else 0.0
        my = Y[k] / r if held else 0.0
        mx_[k] = mx
        my_[k] = my
        vn = mx * VX[k] + my * VY[k]
        target = impact_velocity(vn_[k], vk_[k])
        VX[k] += (target - vn) * mx if held else 0.0
        VY[k] += (target - vn) * my if held else 0.0


@kernel(inline=True)
def _bounds(clamp, lo, X):
    """(lanes, particles per lane, one lane row, and the unsigned flat bounds: the lowest clamp's row, the end of the
    chords' first particles, the end of the particles) of the flat lane array X."""
    nl = clamp.shape[0]
    n = X.shape[0] // nl
    return nl, n, np.uint64(nl), np.uint64(lo * nl), np.uint64((n - 1) * nl), np.uint64(n * nl)


@kernel(inline=True)
def _moved(dx, dy, sx, sy, hx, hy, qx, qy):
    """d . Q s, Q = I - n p^T / (n . p) for a held particle (constraints.held_dot with h = n and q = p / (n . p)),
    d . s for a free one (h = q = 0)."""
    return dx * sx + dy * sy - (dx * hx + dy * hy) * (qx * sx + qy * sy)


@kernel(inline=True)
def _thomas(C, lo, n, nl, hub_free):
    """Every lane's tridiagonal system (C.low, C.diag, C.up) for C.rhs into C.y and, when the hub is free, for C.a
    into C.z; rows from the lowest clamp's chord, the lanes innermost. C.ib keeps the inverse pivots."""
    diag, up, low, rhs, a = C.diag, C.up, C.low, C.rhs, C.a
    y, z, cp, ib = C.y, C.z, C.cp, C.ib
    r0 = (lo + 1) * nl
    for b in range(nl):
        r = r0 + b
        inv = 1.0 / diag[r]
        ib[r] = inv
        y[r] = rhs[r] * inv
        z[r] = a[r] * inv if hub_free else 0.0
    for j in range(lo + 1, n - 1):
        for b in range(nl):
            r = (j + 1) * nl + b
            c = up[r - nl] * ib[r - nl]
            cp[r] = c
            inv = 1.0 / (diag[r] - low[r] * c)
            ib[r] = inv
            y[r] = (rhs[r] - low[r] * y[r - nl]) * inv
            z[r] = (a[r] - low[r] * z[r - nl]) * inv if hub_free else 0.0
    for j in range(n - 3, lo - 1, -1):
        for b in range(nl):
            r = (j + 1) * nl + b
            y[r] -= cp[r + nl] * y[r + nl]
            z[r] -= cp[r + nl] * z[r + nl]


@kernel(inline=True)
def _solve(C, clamp, lo, n, bvec, hub_free):
    """(T + a b^T) x = rhs into C.y: T every lane's tridiagonal rows, a (C.a) and b (bvec, one per lane) nonzero
    only at the root chords, the hub's coupling of the booms (Sherman-Morrison, as constraints._solve)."""
    nl = clamp.shape[0]
    y, z = C.y, C.z
    _thomas(C, lo, n, nl, hub_free)
    if hub_free:
        s1 = 0.0
        s2 = 0.0
        for b in range(nl):
            r = (clamp[b] + 1) * nl + b
            s1 += bvec[b] * y[r]
            s2 += bvec[b] * z[r]
        if s1 != 0.0:
            f = s1 / (1.0 + s2)
            for r in range((lo + 1) * nl, n * nl):
                y[r] -= f * z[r]


@kernel(inline=True)
def _row(pjx, pjy, pkx, pky, sx, sy, s_next_x, s_next_y, s_prev_x, s_prev_y, ls, mu, wj, wk, hjx, hjy, qjx, qjy,
         hkx, hky, qkx, qky, l0, c_dt, big_k):
    """One chord's residual size (m^2) and its row of the Newton system in length (d|d| = d(sig) / (2 |d|)): the
    chord from particle j at pj to k at pk (m), its old vector s and its neighbours' (zero where none), old length
    ls, multiplier mu, inverse masses wj, wk (zero at the clamp), and for each end the (h, q) pairs of _moved.
    Returns (size, rhs, diagonal, upper, lower)."""
    dx = pkx - pjx
    dy = pky - pjy
    ld = math.sqrt(dx * dx + dy * dy)
    inv = 1.0 / ld
    g = compliant_residual(ld, l0, ls, mu, c_dt, big_k)
    dg = wk * _moved(dx, dy, sx, sy, hkx, hky, qkx, qky) + wj * _moved(dx, dy, sx, sy, hjx, hjy, qjx, qjy)
    dup = wk * _moved(dx, dy, s_next_x, s_next_y, hkx, hky, qkx, qky)
    dlo = wj * _moved(dx, dy, s_prev_x, s_prev_y, hjx, hjy, qjx, qjy)
    return abs(g) * (ld + l0), -g, -dg * inv - ls / big_k, dup * inv, dlo * inv


@kernel(inline=True)
def _rows(C, X, Y, lo, l0, c_dt, big_k, hub_free, inertia, clamp, holding):
    """The Newton system's rows (C.rhs, diag, up, low and the hub's column C.a) and each chord's residual size
    (C.err, m^2) at the positions X, Y (_row per chord); ``holding``: some particle is held (its (h, q) pairs in C),
    else they are all zero (a literal at each call, so the loop without them is compiled on its own)."""
    nl, n, u, k_lo, k_ch, k_end = _bounds(clamp, lo, X)
    act, im_, sx_, sy_, ls_, mu = C.act, C.inv_m, C.sx, C.sy, C.ls, C.mu
    err, rhs, diag, up, low, acol = C.err, C.rhs, C.diag, C.up, C.low, C.a
    hx_, hy_, qx_, qy_ = C.hx, C.hy, C.qx, C.qy
    for k in range(k_lo, k_ch):
        r = k + u
        hjx, hjy, qjx, qjy = (hx_[k], hy_[k], qx_[k], qy_[k]) if holding else (0.0, 0.0, 0.0, 0.0)
        hkx, hky, qkx, qky = (hx_[r], hy_[r], qx_[r], qy_[r]) if holding else (0.0, 0.0, 0.0, 0.0)
        e, g, dia, upp, lwr = _row(X[k], Y[k], X[r], Y[r], sx_[r], sy_[r], sx_[r + u], sy_[r + u], sx_[k], sy_[k],
                                   ls_[r], mu[r], im_[k], im_[r], hjx, hjy, qjx, qjy, hkx, hky, qkx, qky, l0, c_dt,
                                   big_k)
        a = act[r] != 0.0
        err[r] = e if a else 0.0
        rhs[r] = g if a else 0.0
        diag[r] = dia if a else 1.0
        up[r] = upp if a else 0.0
        low[r] = lwr if a else 0.0
        acol[r] = 0.0
    if hub_free:  # the root chords: the hub turns with their multipliers (a lane loop of its own, so the one above
        # has no per-element condition)
        for b in range(nl):
            if clamp[b] < n - 1:
                k = clamp[b] * nl + b
                r = k + nl
                dx = X[r] - X[k]
                dy = Y[r] - Y[k]
                acol[r] = -(X[k] * dy - Y[k] * dx) / (math.sqrt(dx * dx + dy * dy) * inertia)


@kernel(inline=True)
def _update_bound(C, X, Y, clamp, lo, bvec, inertia, hub_free):
    """A bound (m^2) on every chord's residual size (_row's |g| (|d| + l0)) after the Newton update C.y, with no
    particle held: the free positions are linear in the multipliers and the Newton step is exact for them, so a
    chord's new residual is the curvature of its length alone, between 0 and |delta|^2 / (2 (|d| - |delta|)) for
    the update's change delta of the chord vector; its size is then |delta|^2 to first order in |delta| / l0 and
    the strain. delta is bounded by |dx| + |dy| of the free ends' moves plus the largest clamp radius times the
    hub's turn."""
    nl, n, u, k_lo, k_ch, k_end = _bounds(clamp, lo, X)
    y, sx_, sy_, im_, act, bound = C.y, C.sx, C.sy, C.inv_m, C.act, C.err
    turn = 0.0
    if hub_free:
        dth = 0.0
        rc = 0.0
        for b in range(nl):
            kc = clamp[b] * nl + b
            dth += y[kc + nl] * bvec[b]
            rc = max(rc, math.sqrt(X[kc] * X[kc] + Y[kc] * Y[kc]))
        turn = rc * abs(dth) / inertia
    for k in range(k_lo, k_ch):
        r = k + u
        ex = im_[k + u] * (y[r + u] * sx_[r + u] - y[r] * sx_[r]) - im_[k] * (y[r] * sx_[r] - y[k] * sx_[k])
        ey = im_[k + u] * (y[r + u] * sy_[r + u] - y[r] * sy_[r]) - im_[k] * (y[r] * sy_[r] - y[k] * sy_[k])
        e = abs(ex) + abs(ey) + turn
        bound[r] = e * e if act[r] != 0.0 else 0.0
    worst = 0.0
    for r in range(k_lo + u, k_ch + u):
        worst = max(worst, bound[r])
    return worst


@kernel(inline=True)
def project_chords(C, X, Y, VX, VY, FX, FY, free_, rs_, stx, sty, clamp, lo, theta_old, theta, inertia, hub_free, dt,
                   bvec, tol, max_iter, l0, contact, k_ax, c_ax):
    """``constraints.shake_positions`` with compliant chords on the lanes: project the drifted free positions (and
    the hub angle) onto the chords' implicit law (springs k_ax N/m, dashpots c_ax N s/m), with rigid hub contact
    when ``contact``; set the half-step velocities to the projected displacement / dt. Flat lane rows: FX, FY the
    step's first forces (N, for radial_start), free_ (0/1), the stowed radii rs_ (m) and the stowed positions stx,
    sty in the hub frame (m). bvec (one per lane) receives each boom's hub coupling. Returns (hub angle rad, hub
    rate rad/s, iterations, work the chords take J: chord_work less turn_work of each chord and the particles'
    kick_energy from the step's start to the projection; the caller takes off the second half kick's and books
    the hub's); iterations < 0 means no convergence."""
    nl, n, u, k_lo, k_ch, k_end = _bounds(clamp, lo, X)
    xo, yo, act, im_ = C.xo, C.yo, C.act, C.inv_m
    sx_, sy_, ls_, mu = C.sx, C.sy, C.ls, C.mu
    y, err = C.y, C.err
    nx_, ny_, held_, hx_, hy_, qx_, qy_ = C.nx, C.ny, C.held, C.hx, C.hy, C.qx, C.qy
    for b in range(nl):  # q_b: the old clamp x the old root chord (zero for a boom with no free chord)
        kc = clamp[b] * nl + b
        bvec[b] = xo[kc] * sy_[kc + nl] - yo[kc] * sx_[kc + nl]
    c_dt = c_ax * dt
    big_k = k_ax * dt * dt + c_dt
    th = theta
    it = 0
    radials = False  # the radials of radial_start are computed
    stale = contact  # the held rows may hold the last step's values
    accept = False  # the last update is known to meet the tolerance
    for it in range(1, max_iter + 1):
        dth = 0.0
        if hub_free:
            for b in range(nl):
                dth += mu[(clamp[b] + 1) * nl + b] * bvec[b]
        th = theta + dth / inertia
        ct = math.cos(th)
        st = math.sin(th)
        for b in range(nl):
            kc = clamp[b] * nl + b
            X[kc] = ct * stx[kc] - st * sty[kc]
            Y[kc] = st * stx[kc] + ct * sty[kc]
        # the drifted positions (xo + dt v) plus the multipliers' corrections along the old chords
        inside = 0.0
        for k in range(k_lo + u, k_end):
            free = free_[k] != 0.0
            ux = xo[k] + dt * VX[k] + im_[k] * (mu[k + u] * sx_[k + u] - mu[k] * sx_[k])
            uy = yo[k] + dt * VY[k] + im_[k] * (mu[k + u] * sy_[k + u] - mu[k] * sy_[k])
            X[k] = ux if free else X[k]
            Y[k] = uy if free else Y[k]
            inside += 1.0 if free & (ux * ux + uy * uy < rs_[k] * rs_[k]) else 0.0
        holding = contact and inside > 0.0
        if holding:  # contact is rare: the radials and the holds only on an iteration with a particle inside
            if not radials:
                radial_start(C, VX, VY, FX, FY, lo, nl, dt)
                radials = True
            for k in range(k_lo + u, k_end):
                ux, uy, held = hold_on_radius(X[k], Y[k], nx_[k], ny_[k], rs_[k])
                h = (held != 0.0) & (free_[k] != 0.0)
                held_[k] = 1.0 if h else 0.0
                inv_np = 1.0 / (nx_[k] * ux + ny_[k] * uy)
                hx_[k] = nx_[k] if h else 0.0
                hy_[k] = ny_[k] if h else 0.0
                qx_[k] = ux * inv_np if h else 0.0
                qy_[k] = uy * inv_np if h else 0.0
                X[k] = ux if h else X[k]
                Y[k] = uy if h else Y[k]
            stale = True
        elif stale:  # no particle held: the (h, q) pairs of _moved are zero
            for k in range(k_lo + u, k_end):
                held_[k] = 0.0
                hx_[k] = 0.0
                hy_[k] = 0.0
                qx_[k] = 0.0
                qy_[k] = 0.0
            stale = False
        if accept and not holding:  # the last update's remainder (_update_bound) is within the tolerance
            break
        if holding:
            _rows(C, X, Y, lo, l0, c_dt, big_k, hub_free, inertia, clamp, True)
        else:
            _rows(C, X, Y, lo, l0, c_dt, big_k, hub_free, inertia, clamp, False)
        worst = 0.0
        for r in range(k_lo + u, k_ch + u):
            worst = max(worst, err[r])
        if worst < tol * l0 * l0:
            break
        if it == max_iter:
            return theta, 0.0, -1, 0.0
        _solve(C, clamp, lo, n, bvec, hub_free)
        for r in range(k_lo + u, k_ch + u):
            mu[r] += y[r]
        accept = not holding and _update_bound(C, X, Y, clamp, lo, bvec, inertia, hub_free) < 0.5 * tol * l0 * l0
    work = 0.0
    for k in range(k_lo + u, k_end):  # m (v+ - v_n) = the first half kick's dt F_n / 2 + the chords' impulse
        free = free_[k] != 0.0
        work += kick_energy(im_[k], 0.5 * dt * FX[k] + (mu[k + u] * sx_[k + u] - mu[k] * sx_[k]) / dt,
                            0.5 * dt * FY[k] + (mu[k + u] * sy_[k + u] - mu[k] * sy_[k]) / dt)
        VX[k] = (X[k] - xo[k]) / dt if free else VX[k]
        VY[k] = (Y[k] - yo[k]) / dt if free else VY[k]
    for k in range(k_lo, k_ch):  # the dashpots' work and what the implicit springs drop, less what the turn misses
        dx = X[k + u] - X[k]
        dy = Y[k + u] - Y[k]
        ld = math.sqrt(dx * dx + dy * dy)
        w = chord_work(ld - ls_[k + u], k_ax, c_ax, dt) - turn_work(mu[k + u], ls_[k + u], ld, sx_[k + u] * dx
                                                                    + sy_[k + u] * dy, dt)
        err[k + u] = w if act[k + u] != 0.0 else 0.0
    for r in range(k_lo + u, k_ch + u):
        work += err[r]
    return th, (th - theta_old) / dt, it, work


@kernel(inline=True)
def held_particles(C, lo, nl):
    """How many particles the last projection holds on the hub."""
    held_ = C.held
    count = 0.0
    for k in range(np.uint64(lo * nl), np.uint64(held_.shape[0])):
        count += held_[k]
    return count
