"""Inextensible booms: RATTLE projections that keep every free chord at length l0 (Andersen 1983).

Positions (SHAKE half): after the drift, corrections along the old chords s_j move particle j by
+mu_j s_j / m_j and j+1 by -mu_j s_j / m_{j+1}; the clamp particle rides with the hub, so the first chord's
multiplier turns the hub by mu q / I (q = (x_clamp x s)_z). Newton iterations on mu solve one tridiagonal
system per boom plus a rank-one coupling of all booms through the hub (Sherman-Morrison). Velocities (RATTLE
half): the same structure, linear, removes the chord-wise relative velocity. Constraint forces are central
and the hub takes the clamp's reaction, so angular momentum is conserved.

Scratch W has shape (n_booms, n_particles, N_W); slots below.
"""

from __future__ import annotations

import math

from .jit import kernel

W_XOLD, W_YOLD = 0, 1  # positions before the drift
W_SX, W_SY = 2, 3  # old chord vectors
W_MU = 4  # accumulated position multipliers
W_DIAG, W_UP, W_LO, W_RHS, W_A = 5, 6, 7, 8, 9  # system rows; W_A: rank-one column (clamp row only)
W_Y, W_Z, W_CP = 10, 11, 12  # solutions of T y = rhs and T z = a; Thomas coefficients
N_W = 13


@kernel(inline=True)
def _thomas(W, b, lo, hi, rhs_slot, out_slot):
    """Solve rows lo..hi of boom b's tridiagonal system (W_LO, W_DIAG, W_UP) for the rhs slot."""
    beta = W[b, lo, W_DIAG]
    W[b, lo, out_slot] = W[b, lo, rhs_slot] / beta
    for j in range(lo + 1, hi + 1):
        W[b, j, W_CP] = W[b, j - 1, W_UP] / beta
        beta = W[b, j, W_DIAG] - W[b, j, W_LO] * W[b, j, W_CP]
        W[b, j, out_slot] = (W[b, j, rhs_slot] - W[b, j, W_LO] * W[b, j - 1, out_slot]) / beta
    for j in range(hi - 1, lo - 1, -1):
        W[b, j, out_slot] -= W[b, j + 1, W_CP] * W[b, j + 1, out_slot]


@kernel
def _solve(W, free_start, b_vec, hub_free):
    """(T + a b^T) x = rhs, T tridiagonal per boom, a (slot W_A) and b_vec nonzero only at clamp rows;
    the solution goes to slot W_Y."""
    nb, n = W.shape[0], W.shape[1]
    s1 = 0.0
    s2 = 0.0
    for b in range(nb):
        c = free_start[b] - 1
        if c >= n - 1:
            continue
        _thomas(W, b, c, n - 2, W_RHS, W_Y)
        if hub_free:
            _thomas(W, b, c, n - 2, W_A, W_Z)
            s1 += b_vec[b] * W[b, c, W_Y]
            s2 += b_vec[b] * W[b, c, W_Z]
    if hub_free and s1 != 0.0:
        f = s1 / (1.0 + s2)
        for b in range(nb):
            for j in range(free_start[b] - 1, n - 1):
                W[b, j, W_Y] -= f * W[b, j, W_Z]


@kernel
def save_old(pos, free_start, W):
    """Keep the pre-drift positions (clamp included) for the SHAKE projection."""
    nb, n = pos.shape[0], pos.shape[1]
    for b in range(nb):
        for i in range(free_start[b] - 1, n):
            W[b, i, W_XOLD] = pos[b, i, 0]
            W[b, i, W_YOLD] = pos[b, i, 1]


@kernel
def shake_positions(pos, vel, stow, free_start, inv_m, l0, theta_old, theta, inertia, hub_free, dt, W,
                    b_vec, tol, max_iter):
    """Project the drifted free positions (and the hub angle) onto |chord| = l0; set the half-step
    velocities to the projected displacement / dt. Returns (hub angle, hub rate, iterations); iterations
    < 0 means no convergence."""
    nb, n = pos.shape[0], pos.shape[1]
    ct_o = math.cos(theta_old)
    st_o = math.sin(theta_old)
    for b in range(nb):
        c = free_start[b] - 1
        if c >= n - 1:
            continue
        for j in range(c, n - 1):
            W[b, j, W_SX] = W[b, j + 1, W_XOLD] - W[b, j, W_XOLD]
            W[b, j, W_SY] = W[b, j + 1, W_YOLD] - W[b, j, W_YOLD]
            # W_MU keeps the previous step's multipliers: a warm start (zero for chords freed since)
        xc = ct_o * stow[b, c, 0] - st_o * stow[b, c, 1]
        yc = st_o * stow[b, c, 0] + ct_o * stow[b, c, 1]
        b_vec[b] = xc * W[b, c, W_SY] - yc * W[b, c, W_SX]  # q_b
    theta_star = theta
    l02 = l0 * l0
    it = 0
    for it in range(1, max_iter + 1):
        dth = 0.0
        if hub_free:
            for b in range(nb):
                if free_start[b] - 1 < n - 1:
                    dth += W[b, free_start[b] - 1, W_MU] * b_vec[b] / inertia
        th = theta_star + dth
        ct = math.cos(th)
        st = math.sin(th)
        worst = 0.0
        for b in range(nb):
            c = free_start[b] - 1
            if c >= n - 1:
                continue
            xc = ct * stow[b, c, 0] - st * stow[b, c, 1]
            yc = st * stow[b, c, 0] + ct * stow[b, c, 1]
            pos[b, c, 0] = xc
            pos[b, c, 1] = yc
            # current positions from the drifted ones (vel * dt) plus the multiplier corrections
            for i in range(c + 1, n):
                cx = 0.0
                cy = 0.0
                if i < n - 1:
                    cx += W[b, i, W_MU] * W[b, i, W_SX]
                    cy += W[b, i, W_MU] * W[b, i, W_SY]
                cx -= W[b, i - 1, W_MU] * W[b, i - 1, W_SX]
                cy -= W[b, i - 1, W_MU] * W[b, i - 1, W_SY]
                pos[b, i, 0] = W[b, i, W_XOLD] + dt * vel[b, i, 0] + inv_m[i] * cx
                pos[b, i, 1] = W[b, i, W_YOLD] + dt * vel[b, i, 1] + inv_m[i] * cy
            for j in range(c, n - 1):
                dx = pos[b, j + 1, 0] - pos[b, j, 0]
                dy = pos[b, j + 1, 1] - pos[b, j, 1]
                sig = dx * dx + dy * dy - l02
                if abs(sig) > worst:
                    worst = abs(sig)
                wj = inv_m[j] if j > c else 0.0
                wk = inv_m[j + 1]
                W[b, j, W_RHS] = -sig
                W[b, j, W_DIAG] = -2.0 * (wj + wk) * (dx * W[b, j, W_SX] + dy * W[b, j, W_SY])
                W[b, j, W_UP] = 0.0
                if j + 1 < n - 1:
                    W[b, j, W_UP] = 2.0 * wk * (dx * W[b, j + 1, W_SX] + dy * W[b, j + 1, W_SY])
                W[b, j, W_LO] = 0.0
                if j > c:
                    W[b, j, W_LO] = 2.0 * wj * (dx * W[b, j - 1, W_SX] + dy * W[b, j - 1, W_SY])
                W[b, j, W_A] = 0.0
            if hub_free:
                dx = pos[b, c + 1, 0] - xc
                dy = pos[b, c + 1, 1] - yc
                W[b, c, W_A] = -2.0 * (xc * dy - yc * dx) / inertia
        if worst < tol * l02:
            break
        if it == max_iter:
            return theta, 0.0, -1
        _solve(W, free_start, b_vec, hub_free)
        for b in range(nb):
            for j in range(free_start[b] - 1, n - 1):
                W[b, j, W_MU] += W[b, j, W_Y]
    for b in range(nb):
        for i in range(free_start[b], n):
            vel[b, i, 0] = (pos[b, i, 0] - W[b, i, W_XOLD]) / dt
            vel[b, i, 1] = (pos[b, i, 1] - W[b, i, W_YOLD]) / dt
    return th, (th - theta_old) / dt, it


@kernel
def rattle_velocities(pos, vel, free_start, inv_m, omega, inertia, hub_free, W, b_vec):
    """Remove the chord-wise relative velocities (v_{j+1} - v_j) . d_j = 0, the clamp moving with the hub
    rate; returns the corrected hub rate."""
    nb, n = pos.shape[0], pos.shape[1]
    for b in range(nb):
        c = free_start[b] - 1
        if c >= n - 1:
            continue
        for j in range(c, n - 1):
            W[b, j, W_SX] = pos[b, j + 1, 0] - pos[b, j, 0]
            W[b, j, W_SY] = pos[b, j + 1, 1] - pos[b, j, 1]
        xc = pos[b, c, 0]
        yc = pos[b, c, 1]
        q = xc * W[b, c, W_SY] - yc * W[b, c, W_SX]
        b_vec[b] = q
        for j in range(c, n - 1):
            dx = W[b, j, W_SX]
            dy = W[b, j, W_SY]
            if j == c:
                vjx = -omega * yc
                vjy = omega * xc
            else:
                vjx = vel[b, j, 0]
                vjy = vel[b, j, 1]
            g = dx * (vel[b, j + 1, 0] - vjx) + dy * (vel[b, j + 1, 1] - vjy)
            wj = inv_m[j] if j > c else 0.0
            wk = inv_m[j + 1]
            W[b, j, W_RHS] = -g
            W[b, j, W_DIAG] = -(wj + wk) * (dx * dx + dy * dy)
            W[b, j, W_UP] = wk * (dx * W[b, j + 1, W_SX] + dy * W[b, j + 1, W_SY]) if j + 1 < n - 1 else 0.0
            W[b, j, W_LO] = wj * (dx * W[b, j - 1, W_SX] + dy * W[b, j - 1, W_SY]) if j > c else 0.0
            W[b, j, W_A] = 0.0
        if hub_free:
            W[b, c, W_A] = -q / inertia
    _solve(W, free_start, b_vec, hub_free)
    dw = 0.0
    for b in range(nb):
        c = free_start[b] - 1
        if c >= n - 1:
            continue
        for j in range(c, n - 1):
            nu = W[b, j, W_Y]
            if j > c:
                vel[b, j, 0] += nu * inv_m[j] * W[b, j, W_SX]
                vel[b, j, 1] += nu * inv_m[j] * W[b, j, W_SY]
            vel[b, j + 1, 0] -= nu * inv_m[j + 1] * W[b, j, W_SX]
            vel[b, j + 1, 1] -= nu * inv_m[j + 1] * W[b, j, W_SY]
        dw += W[b, c, W_Y] * b_vec[b] / inertia
    return omega + dw if hub_free else omega
