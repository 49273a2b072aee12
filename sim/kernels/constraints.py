"""Inextensible booms: RATTLE projections that keep every free chord at length l0 (Andersen 1983).

Positions (SHAKE half): after the drift, corrections along the old chords s_j move particle j by
+mu_j s_j / m_j and j+1 by -mu_j s_j / m_{j+1}; the clamp particle rides with the hub, so the first chord's
multiplier turns the hub by mu q / I (q = (x_clamp x s)_z). Newton iterations on mu solve one tridiagonal
system per boom plus a rank-one coupling of all booms through the hub (Sherman-Morrison). Velocities (RATTLE
half): the same structure, linear, removes the chord-wise relative velocity. Constraint forces are central
and the hub takes the clamp's reaction, so angular momentum is conserved.

Rigid hub contact (the limit of the penalty of hub_contact.py as its stiffness grows; the inextensible steppers
hold it so that neither stiff term bounds their step): a free particle that would end a drift inside its stowed
radius r_stow is put back on that circle along its radial direction at the start of the step (a radial impulse at
the old position: no torque about the axis, so SHAKE still conserves angular momentum), which makes the
particle's position an oblique projection of the unconstrained one and keeps every boom's Newton system
tridiagonal. The velocity half then holds a contacting particle's radial velocity at the reflection of its
approach velocity (elastic, as the conservative penalty is in the stiff limit; zero for a particle resting on the
hub, pressed by a steady force) while the chord rates vanish (rigid chords) or keep their values from before the
impact (compliant chords).

Compliant chords (the implicit axial springs and dashpots): the same Newton system with each chord's residual
|d| - l0 + (c dt (l0 - |s|) - mu |s|) / K, K = k dt^2 + c dt, so mu |s| / dt^2 is the chord's tension T at the end of
the step (backward Euler on the axial law: the stretch under load is exact and the axial mode is damped). The
energy the scheme takes is booked as dissipated work, exactly but for the trapezoid error the explicit forces have
in Verlet anyway: per chord, what the implicit spring and the dashpot drop, (k / 2 + c / dt) dl^2 (chord_work), less
what the impulse along the old chord misses when the chord turns in the step, T (|d| - s.d / |s|) (turn_work); per
particle and for the hub, the kinetic energy of the velocity change from the step's start to the projection less
that of the second half kick (kick_energy: the end-of-step impulse acts with the velocity after it, not the mean).

Scratch W has shape (n_booms, n_particles, N_W); slots below.
"""

from __future__ import annotations

import math

from .jit import kernel
from .layout import F_AXIAL_DAMPING, F_AXIAL_IMPLICIT, P_C_AXIAL, P_EA, P_L0

W_XOLD, W_YOLD = 0, 1  # positions before the drift
W_SX, W_SY = 2, 3  # old chord vectors
W_MU = 4  # accumulated position multipliers
W_DIAG, W_UP, W_LO, W_RHS, W_A = 5, 6, 7, 8, 9  # system rows; W_A: rank-one column (clamp row only)
W_Y, W_Z, W_CP = 10, 11, 12  # solutions of T y = rhs and T z = a; Thomas coefficients
W_NX, W_NY, W_VN = 13, 14, 15  # radial unit vector at the start of the step; radial approach velocity m/s
W_ACT = 16  # 1 while the particle is held on its stowed radius (rigid hub contact)
W_VK = 17  # the radial part of this step's first kick, m/s
W_LS = 18  # old chord length |s|, m (compliant chords)
N_W = 19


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


@kernel(inline=True)
def _qdot(W, pos, b, i, dx, dy, sx, sy):
    """d . Q_i s, where Q_i = I - n p^T / (n . p) is the derivative of particle i's held position p (on its stowed
    radius, reached along the step's initial radial n) by its unconstrained one; d . s for a free particle."""
    if W[b, i, W_ACT] == 0.0:
        return dx * sx + dy * sy
    return held_dot(dx, dy, sx, sy, W[b, i, W_NX], W[b, i, W_NY], pos[b, i, 0], pos[b, i, 1])


@kernel(inline=True)
def held_dot(dx, dy, sx, sy, nx, ny, px, py):
    """d . Q s with Q = I - n p^T / (n . p): how a particle held at p on its stowed radius (reached along the
    radial n) moves when its unconstrained position moves by s."""
    return dx * sx + dy * sy - (dx * nx + dy * ny) * (px * sx + py * sy) / (nx * px + ny * py)


@kernel(inline=True)
def hold_on_radius(ux, uy, nx, ny, rs):
    """(x, y, held) of a particle whose unconstrained position u ends inside its stowed radius rs (m): put back on
    that circle along the step's initial radial n (u + lam n, lam >= 0), held 1.0; else u itself, held 0.0 (also
    when n is zero: a particle on the axis). Branch-free, so the lane kernel vectorizes it."""
    uu = ux * ux + uy * uy
    un = ux * nx + uy * ny
    inside = uu < rs * rs and (nx != 0.0 or ny != 0.0)
    lam = -un + math.sqrt(max(un * un - uu + rs * rs, 0.0))
    return (ux + lam * nx if inside else ux), (uy + lam * ny if inside else uy), (1.0 if inside else 0.0)


@kernel(inline=True)
def impact_velocity(vn, vk):
    """The radial velocity (m/s) a held particle leaves with, from its radial velocity after this step's first kick
    vn and that kick's radial part vk: the reflection of its approach when it was approaching faster than the kick
    pushes it in (vn - vk, its radial velocity at the end of the last step, below min(vk, 0)), else zero (resting)."""
    return -min(vn, 0.0) if vn - vk < min(vk, 0.0) else 0.0


@kernel(inline=True)
def implicit_chord_law(params, flags):
    """(k N/m, c N s/m) of the chords the solver holds as implicit springs and dashpots; (0, 0) for rigid chords."""
    if flags[F_AXIAL_IMPLICIT] == 0:
        return 0.0, 0.0
    return params[P_EA] / params[P_L0], (params[P_C_AXIAL] if flags[F_AXIAL_DAMPING] != 0 else 0.0)


@kernel(inline=True)
def compliant_residual(ld, l0, ls, mu, c_dt, big_k):
    """The residual in length of an implicit chord, m: |d| - l0 + (c dt (l0 - |s|) - mu |s|) / K with K = k dt^2 +
    c dt (backward Euler on the axial spring and dashpot: zero when mu |s| / dt^2 is the end-of-step tension)."""
    return ld - l0 + (c_dt * (l0 - ls) - mu * ls) / big_k


@kernel(inline=True)
def chord_work(dl, k_ax, c_ax, dt):
    """Work an implicit chord dissipates in a step where its length changes by dl (m), J: its dashpot's and what
    the implicit spring drops, T_{n+1} dl - dE = k dl^2 / 2."""
    return (0.5 * k_ax + c_ax / dt) * dl * dl


@kernel(inline=True)
def turn_work(mu, ls, ld, s_dot_d, dt):
    """Work a chord's end-of-step tension T = mu |s| / dt^2, acting along its old direction s, does not do on its
    ends when the chord turns in the step: T (|d| - s.d / |s|) J (ls = |s|, ld = |d| m, s_dot_d m^2)."""
    return mu * (ls * ld - s_dot_d) / (dt * dt)


@kernel(inline=True)
def kick_energy(inv_m, px, py):
    """p^2 inv_m / 2, J: the kinetic energy of a velocity change p inv_m (p N s: m times the change) of a
    particle of inverse mass inv_m (1/kg; the hub: 1 / I and I times its rate's change)."""
    return 0.5 * inv_m * (px * px + py * py)


@kernel(inline=True)
def _radial(pos, b, i):
    """Unit vector from the hub axis to particle i of boom b."""
    r = math.sqrt(pos[b, i, 0] ** 2 + pos[b, i, 1] ** 2)
    return pos[b, i, 0] / r, pos[b, i, 1] / r


@kernel(inline=True)
def _pdot(W, pos, b, i, dx, dy, sx, sy):
    """d . P_i s, where P_i = I - m m^T removes the radial (m) part of a held particle's velocity change; d . s
    for a free particle."""
    ds = dx * sx + dy * sy
    if W[b, i, W_ACT] == 0.0:
        return ds
    mx, my = _radial(pos, b, i)
    return ds - (dx * mx + dy * my) * (sx * mx + sy * my)


@kernel(inline=True)
def _hold(W, b, i, ux, uy, rs):
    """Where particle i goes from its unconstrained position u: u itself when it is outside r_stow (W_ACT 0), else
    u + lam n on the circle of radius rs, lam >= 0 along the step's initial radial n (W_ACT 1)."""
    x, y, held = hold_on_radius(ux, uy, W[b, i, W_NX], W[b, i, W_NY], rs)
    W[b, i, W_ACT] = held
    return x, y


@kernel(inline=True)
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


@kernel(inline=True)
def save_old(pos, free_start, W):
    """Keep the pre-drift positions (clamp included) for the SHAKE projection."""
    nb, n = pos.shape[0], pos.shape[1]
    for b in range(nb):
        for i in range(free_start[b] - 1, n):
            W[b, i, W_XOLD] = pos[b, i, 0]
            W[b, i, W_YOLD] = pos[b, i, 1]


@kernel(strict=True)
def shake_positions(pos, vel, stow, free_start, inv_m, l0, theta_old, theta, inertia, hub_free, dt, W,
                    b_vec, tol, max_iter, r_stow, contact, k_ax, c_ax, F):
    """Project the drifted free positions (and the hub angle) onto the chord law, with rigid hub contact when
    ``contact`` (particles held on r_stow, m; F, the forces of this step's first kick, N, tell a resting particle
    from an impact); set the half-step velocities to the projected displacement / dt.
    Chords: rigid (|chord| = l0) when k_ax = 0, else springs of stiffness k_ax (N/m) with dashpot c_ax (N s/m)
    taken implicitly: the multiplier of chord j is dt^2 times its tension at the end of the step, mu |s| =
    k_ax dt^2 (|d| - l0) + c_ax dt (|d| - |s|), so the slow stretch keeps E A and the axial mode leaves the step's
    bound. Returns (hub angle, hub rate, iterations, work the compliant chords take J: chord_work less turn_work
    per chord, and each free particle's kick_energy from the step's start to the projection; the caller takes
    off the second half kick's and books the hub's); iterations < 0 means no convergence."""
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
            if k_ax > 0.0:
                W[b, j, W_LS] = math.sqrt(W[b, j, W_SX] ** 2 + W[b, j, W_SY] ** 2)
            # W_MU keeps the previous step's multipliers: a warm start (zero for chords freed since)
        for i in range(c + 1, n):
            W[b, i, W_ACT] = 0.0
            if contact:
                r = math.sqrt(W[b, i, W_XOLD] ** 2 + W[b, i, W_YOLD] ** 2)
                W[b, i, W_NX] = W[b, i, W_XOLD] / r if r > 0.0 else 0.0
                W[b, i, W_NY] = W[b, i, W_YOLD] / r if r > 0.0 else 0.0
                W[b, i, W_VN] = W[b, i, W_NX] * vel[b, i, 0] + W[b, i, W_NY] * vel[b, i, 1]
                W[b, i, W_VK] = 0.5 * dt * inv_m[i] * (W[b, i, W_NX] * F[b, i, 0] + W[b, i, W_NY] * F[b, i, 1])
        xc = ct_o * stow[b, c, 0] - st_o * stow[b, c, 1]
        yc = st_o * stow[b, c, 0] + ct_o * stow[b, c, 1]
        b_vec[b] = xc * W[b, c, W_SY] - yc * W[b, c, W_SX]  # q_b
    theta_star = theta
    l02 = l0 * l0
    compliant = k_ax > 0.0
    big_k = k_ax * dt * dt + c_ax * dt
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
                ux = W[b, i, W_XOLD] + dt * vel[b, i, 0] + inv_m[i] * cx
                uy = W[b, i, W_YOLD] + dt * vel[b, i, 1] + inv_m[i] * cy
                if contact:
                    ux, uy = _hold(W, b, i, ux, uy, r_stow[b, i])
                pos[b, i, 0] = ux
                pos[b, i, 1] = uy
            for j in range(c, n - 1):
                dx = pos[b, j + 1, 0] - pos[b, j, 0]
                dy = pos[b, j + 1, 1] - pos[b, j, 1]
                sig = dx * dx + dy * dy - l02
                sx, sy = W[b, j, W_SX], W[b, j, W_SY]
                if compliant:  # residual in length: |d| - l0 + c dt (l0 - |s|) / K - mu |s| / K
                    ld = math.sqrt(dx * dx + dy * dy)
                    ls = W[b, j, W_LS]
                    g = compliant_residual(ld, l0, ls, W[b, j, W_MU], c_ax * dt, big_k)
                    if abs(g) * (ld + l0) > worst:
                        worst = abs(g) * (ld + l0)
                elif abs(sig) > worst:
                    worst = abs(sig)
                wj = inv_m[j] if j > c else 0.0
                wk = inv_m[j + 1]
                W[b, j, W_RHS] = -sig
                diag = wk * _qdot(W, pos, b, j + 1, dx, dy, sx, sy)
                if j > c:
                    diag += wj * _qdot(W, pos, b, j, dx, dy, sx, sy)
                W[b, j, W_DIAG] = -2.0 * diag
                W[b, j, W_UP] = 0.0
                if j + 1 < n - 1:
                    W[b, j, W_UP] = 2.0 * wk * _qdot(W, pos, b, j + 1, dx, dy, W[b, j + 1, W_SX], W[b, j + 1, W_SY])
                W[b, j, W_LO] = 0.0
                if j > c:
                    W[b, j, W_LO] = 2.0 * wj * _qdot(W, pos, b, j, dx, dy, W[b, j - 1, W_SX], W[b, j - 1, W_SY])
                W[b, j, W_A] = 0.0
                if compliant:  # d|d| = d(sig) / (2 |d|)
                    f = 0.5 / ld
                    W[b, j, W_RHS] = -g
                    W[b, j, W_DIAG] = f * W[b, j, W_DIAG] - ls / big_k
                    W[b, j, W_UP] *= f
                    W[b, j, W_LO] *= f
            if hub_free:
                dx = pos[b, c + 1, 0] - xc
                dy = pos[b, c + 1, 1] - yc
                W[b, c, W_A] = -2.0 * (xc * dy - yc * dx) / inertia
                if compliant:
                    W[b, c, W_A] *= 0.5 / math.sqrt(dx * dx + dy * dy)
        if worst < tol * l02:
            break
        if it == max_iter:
            return theta, 0.0, -1, 0.0
        _solve(W, free_start, b_vec, hub_free)
        for b in range(nb):
            for j in range(free_start[b] - 1, n - 1):
                W[b, j, W_MU] += W[b, j, W_Y]
    work = 0.0
    h = 0.5 * dt
    for b in range(nb):
        for i in range(free_start[b], n):
            ux = (pos[b, i, 0] - W[b, i, W_XOLD]) / dt
            uy = (pos[b, i, 1] - W[b, i, W_YOLD]) / dt
            if compliant:  # m (v+ - v_n): the projection's change and the first half kick's h F
                m = 1.0 / inv_m[i]
                work += kick_energy(inv_m[i], m * (ux - vel[b, i, 0]) + h * F[b, i, 0],
                                    m * (uy - vel[b, i, 1]) + h * F[b, i, 1])
            vel[b, i, 0] = ux
            vel[b, i, 1] = uy
        if compliant:  # the dashpot's work and what the implicit spring drops, less what the turn misses
            for j in range(free_start[b] - 1, n - 1):
                dx = pos[b, j + 1, 0] - pos[b, j, 0]
                dy = pos[b, j + 1, 1] - pos[b, j, 1]
                ld = math.sqrt(dx * dx + dy * dy)
                ls = W[b, j, W_LS]
                work += chord_work(ld - ls, k_ax, c_ax, dt) - turn_work(W[b, j, W_MU], ls, ld, W[b, j, W_SX] * dx
                                                                        + W[b, j, W_SY] * dy, dt)
    return th, (th - theta_old) / dt, it, work


@kernel(inline=True)
def reflect_held(pos, vel, free_start, W):
    """A particle SHAKE held on its stowed radius leaves with the reflection of its radial approach velocity
    (elastic rigid contact), unless it is resting: when it was not approaching faster than this step's own kick
    pushes it in (a steady force pressing it on the hub), it stays with zero radial velocity, as a particle pressed
    into a stiff conservative penalty sits at the bottom of its well instead of bouncing once per step. Returns
    the number of held particles."""
    nb, n = pos.shape[0], pos.shape[1]
    held = 0
    for b in range(nb):
        for i in range(free_start[b], n):
            if W[b, i, W_ACT] != 0.0:
                held += 1
                mx, my = _radial(pos, b, i)
                vn = mx * vel[b, i, 0] + my * vel[b, i, 1]
                target = impact_velocity(W[b, i, W_VN], W[b, i, W_VK])
                vel[b, i, 0] += (target - vn) * mx
                vel[b, i, 1] += (target - vn) * my
    return held


@kernel(inline=True)
def _chord_rate(W, vel, b, j, c, omega, xc, yc):
    """d_j . (v_{j+1} - v_j), the clamp moving with the hub rate omega (W_SX, W_SY: the current chords)."""
    if j == c:
        vjx = -omega * yc
        vjy = omega * xc
    else:
        vjx = vel[b, j, 0]
        vjy = vel[b, j, 1]
    return W[b, j, W_SX] * (vel[b, j + 1, 0] - vjx) + W[b, j, W_SY] * (vel[b, j + 1, 1] - vjy)


@kernel(strict=True)
def rattle_velocities(pos, vel, free_start, inv_m, omega, inertia, hub_free, W, b_vec, contact):
    """Remove the chord-wise relative velocities (v_{j+1} - v_j) . d_j = 0 of rigid chords, the clamp moving with
    the hub rate; with ``contact``, a particle SHAKE held on its stowed radius leaves with the reflection of its
    radial approach velocity (the chord impulses act on it tangentially only). Returns the corrected hub rate."""
    nb, n = pos.shape[0], pos.shape[1]
    for b in range(nb):
        c = free_start[b] - 1
        for j in range(max(c, 0), n - 1):
            W[b, j, W_SX] = pos[b, j + 1, 0] - pos[b, j, 0]
            W[b, j, W_SY] = pos[b, j + 1, 1] - pos[b, j, 1]
    if contact:
        reflect_held(pos, vel, free_start, W)
    for b in range(nb):
        c = free_start[b] - 1
        if c >= n - 1:
            continue
        xc = pos[b, c, 0]
        yc = pos[b, c, 1]
        q = xc * W[b, c, W_SY] - yc * W[b, c, W_SX]
        b_vec[b] = q
        for j in range(c, n - 1):
            dx = W[b, j, W_SX]
            dy = W[b, j, W_SY]
            g = _chord_rate(W, vel, b, j, c, omega, xc, yc)
            wj = inv_m[j] if j > c else 0.0
            wk = inv_m[j + 1]
            W[b, j, W_RHS] = -g
            diag = wk * _pdot(W, pos, b, j + 1, dx, dy, dx, dy)
            if j > c:
                diag += wj * _pdot(W, pos, b, j, dx, dy, dx, dy)
            W[b, j, W_DIAG] = -diag
            W[b, j, W_UP] = (wk * _pdot(W, pos, b, j + 1, dx, dy, W[b, j + 1, W_SX], W[b, j + 1, W_SY])
                             if j + 1 < n - 1 else 0.0)
            W[b, j, W_LO] = wj * _pdot(W, pos, b, j, dx, dy, W[b, j - 1, W_SX], W[b, j - 1, W_SY]) if j > c else 0.0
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
                _impulse(W, pos, vel, b, j, nu * inv_m[j] * W[b, j, W_SX], nu * inv_m[j] * W[b, j, W_SY])
            _impulse(W, pos, vel, b, j + 1, -nu * inv_m[j + 1] * W[b, j, W_SX], -nu * inv_m[j + 1] * W[b, j, W_SY])
        dw += W[b, c, W_Y] * b_vec[b] / inertia
    return omega + dw if hub_free else omega


@kernel(inline=True)
def _impulse(W, pos, vel, b, i, dvx, dvy):
    """Add the velocity change (dvx, dvy) m/s to particle i, less its radial part when it is held on r_stow."""
    if W[b, i, W_ACT] != 0.0:
        mx, my = _radial(pos, b, i)
        dn = dvx * mx + dvy * my
        dvx -= dn * mx
        dvy -= dn * my
    vel[b, i, 0] += dvx
    vel[b, i, 1] += dvy
