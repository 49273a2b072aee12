"""The boom-hub step with the boom as the SIMD lane: ``verlet_lanes_run``, the same velocity Verlet scheme and force
law as ``verlet.verlet_run`` on every boom, laid out so the compiler vectorizes across booms.

State inside a call is flat structure-of-arrays, ``X[i * n_booms + b]`` (particle i of boom b), and the force is
computed in passes of one flat loop each, branch-free (selects), which LLVM vectorizes four doubles at a time across
booms and rows alike: chords (axial spring and dashpot, eq. 1) and hinge moments (eq. 3) first, then each chord's
force ``T_j = f_j q_j + Q_j n_j`` with the shear ``Q_j = (M_{j+1} - M_j) / l_j`` (eq. 2), so a node's force is
``T_i - T_{i-1}`` (eq. 4). Riding particles are masked with selects, never multiplied by zero, so a value there cannot
leak a NaN. The state is copied to the ``(n_booms, n_particles, 2)`` arrays of the simulator at every sample, where
the energies and the guard of ``verlet_run`` are reused. Boom-only scenes: no membrane, no boom-boom contact, no
constraints (the stepper's spec refuses those).
"""

from __future__ import annotations

import math

import numpy as np

from .boom import boom_energy
from .jit import kernel
from .layout import (
    D_BAD_BOOM,
    D_BAD_PARTICLE,
    D_FAIL_BOOM,
    D_FAIL_ITEM,
    D_POWER,
    DIVERGED_ENERGY,
    DIVERGED_NONFINITE,
    DIVERGED_STRAIN,
    E_AXIAL,
    E_BENDING,
    E_CONTACT,
    E_DISSIPATED,
    E_EXTERNAL,
    E_KINETIC,
    F_AXIAL_DAMPING,
    F_CONTACT,
    F_FRICTION,
    F_GRAVITY,
    F_HUB_FREE,
    F_LATERAL_DAMPING,
    F_TIP_FORCE,
    H_ACCEL,
    H_ANGLE,
    H_DISSIPATED,
    H_EXTERNAL,
    H_INERTIA,
    H_RATE,
    H_TORQUE,
    N_ENERGY,
    OK,
    P_ALPHA_LAT,
    P_C_AXIAL,
    P_CONTACT_DELTA,
    P_EA,
    P_EI_REF,
    P_ENERGY_LIMIT,
    P_GX,
    P_GY,
    P_K_CONTACT,
    P_L0,
    P_STRAIN_LIMIT,
    P_TAU_FRICTION,
)
from .verlet import _first_nonfinite, flag_fastest, hub_kick, place_fixed, store_hub, write_sample

TABLE_ROWS = 4  # EI laws are evaluated branch-free on a table padded to this many rows

_T3P8 = 0.41421356237309504880  # tan(pi / 8)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)


# atan(x) = x P(x^2) on |x| <= tan(pi/8): least-squares fit at 200 Chebyshev nodes, in 50-digit arithmetic, of
# atan(sqrt z) / sqrt z on [0, tan(pi/8)^2]; 2.3e-16 relative error in double (about one ulp, like libm).
_ATAN_P = (1.0, -0.3333333333332858, 0.19999999998882076, -0.14285714182978565, 0.11111106255995819,
           -0.09090774712795827, 0.07689975128569665, -0.06640410811535268, 0.056892235017660546,
           -0.043504452574300106, 0.021163217481242648)
_P0, _P1, _P2, _P3, _P4, _P5, _P6, _P7, _P8, _P9, _P10 = _ATAN_P


@kernel(inline=True)
def angle_split(s, c):
    """The reduction of atan2(s, c): (nn, dd, swap, big) with atan2 = angle_finish(nn / dd, ...), |nn / dd| <=
    tan(pi/8); split so a caller can share one division among several quotients. dd > 0."""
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
    """atan2(s, c) from the reduced quotient x = nn / dd of angle_split: a polynomial, then the octant."""
    z = x * x
    p = _P10
    p = p * z + _P9
    p = p * z + _P8
    p = p * z + _P7
    p = p * z + _P6
    p = p * z + _P5
    p = p * z + _P4
    p = p * z + _P3
    p = p * z + _P2
    p = p * z + _P1
    p = p * z + _P0
    r = x * p
    r = (0.25 * math.pi + (r + 0.5 * _MOREBITS)) if big else r
    r = (0.5 * math.pi - r + _MOREBITS) if swap else r
    r = math.pi - r if c < 0.0 else r
    return -r if s < 0.0 else r


@kernel(inline=True)
def angle_lanes(s, c):
    """atan2(s, c) in (-pi, pi] without branches (selects only, one division), so a loop over lanes vectorizes.
    |s|, |c| are ordered so the ratio lies in [0, 1], reduced once more about tan(pi/8), then a polynomial."""
    nn, dd, swap, big = angle_split(s, c)
    return angle_finish(nn / dd, swap, big, s, c)


def padded_table(table: np.ndarray) -> np.ndarray:
    """An EI branch table (kernels/bending.py) padded to TABLE_ROWS rows with rows that never start."""
    if table.shape[0] > TABLE_ROWS:
        raise ValueError(f"an EI law of {table.shape[0]} branches; the lane kernel takes at most {TABLE_ROWS}")
    out = np.empty((TABLE_ROWS, 4))
    out[: table.shape[0]] = table
    for k in range(table.shape[0], TABLE_ROWS):
        out[k] = table[-1]
        out[k, 0] = np.inf
    return out


@kernel(inline=True)
def _ei_lanes(x, x1, x2, x3, a0, b0, c0, a1, b1, c1, a2, b2, c2, a3, b3, c3):
    """EI(x) of a TABLE_ROWS-row table (row r: EI = a_r + b_r x + c_r x^2 from x_r on; x_0 = 0), N m^2.
    Rows ascend, so overwriting in order leaves the last row that started: selects, no nesting."""
    e = a0 + x * (b0 + x * c0)
    e = a1 + x * (b1 + x * c1) if x >= x1 else e
    e = a2 + x * (b2 + x * c2) if x >= x2 else e
    return a3 + x * (b3 + x * c3) if x >= x3 else e


# Rows of the per-call constant masks and coefficients, each of n_particles * lanes values (k = i * lanes + b):
K_ACT = 0  # chord i (from particle i to i + 1) is evaluated: i >= clamp of lane b
K_FREE = 1  # particle i is free
K_IHL = 2  # l0 / hinge length of hinge i: 2 at the root half-hinge, 1 elsewhere
K_EI_SCALE = 3  # the lane's EI scale (imperfections)
K_MASS = 4  # particle mass, kg
K_HALF_KICK = 5  # dt / (2 m) on free particles, 0 elsewhere, s/kg
K_R_STOW = 6  # stowed radius: hub contact below it, m
K_STOW_X = 7  # stowed position in the hub frame, m
K_STOW_Y = 8
N_K = 9
# Rows of the per-step scratch: chords are shifted by one lane row (chord i at (i + 1) * lanes + b) so the row
# before the root chord holds the rotated clamp direction and the row after the tip chord stays zero.
S_QX = 0  # unit chord, shifted
S_QY = 1
S_TX = 2  # chord force T_i, shifted
S_TY = 3
S_INV = 4  # 1 / chord length (0 where not evaluated), 1/m
S_FAX = 5  # axial force, N
S_MOM = 6  # hinge moment M_i (0 where not evaluated, and at the tip), N m
S_TINV = 7  # 1 / |q_{i-1} + q_i|^2, the lateral damping's tangent at particle i (1 at the tip: t = q_{n-2})
# Per-element terms of the call's sums (summed in a loop of their own: a reduction inside a pass stops LLVM
# from vectorizing it well)
S_BAD = 8  # 1 where chord i is beyond the strain limit (or not finite)
S_POWER = 9  # damper power of chord i, W
S_POWER_LAT = 10  # lateral damper power at particle i, W
S_TORQUE = 11  # torque on the hub of the lateral damping at particle i, N m
S_EX = 12  # chord vector (the clamp direction, unit, before the root chord), shifted, m
S_EY = 13
S_LEN = 14  # chord length (1 for the clamp direction), shifted, m
N_S = 15


@kernel
def lane_forces(X, Y, VX, VY, FX, FY, K, S, params, flags, table, tip_force, clamp, cdx, cdy, lo, cos_t, sin_t,
                omega, out):
    """Forces on the free particles of every lane into FX, FY (exactly zero elsewhere); returns the hub torque,
    N m. out receives [chords beyond the strain limit (NaN counts), damper power W, power of
    gravity and tip forces W]. Arrays are flat,
    k = i * lanes + b; K holds the call's constants (K_* rows), S is a tuple of N_S scratch arrays (S_*
    order, (n + 1) * lanes long, as _scratch makes them; separate allocations, so LLVM can tell them apart);
    clamp[b] is lane b's clamp particle, cdx, cdy its clamp direction in the hub frame; rows from particle lo
    (the lowest clamp) on are evaluated.

    Same terms as kernels/boom.boom_forces: axial spring and dashpot, hinges with the root half-hinge against
    the hub-fixed clamp direction, lateral damping relative to the hub frame, hub contact, in-plane gravity,
    tip force. Each pass is one flat loop of selects, which LLVM vectorizes.
    """
    nb_lanes = cdx.shape[0]
    n = X.shape[0] // nb_lanes
    # unsigned flat indices: numba wraps negative signed indices with a select, which LLVM cannot vectorize
    nl = np.uint64(nb_lanes)
    ea = params[P_EA]
    l0 = params[P_L0]
    inv_l0 = 1.0 / l0
    c_ax = params[P_C_AXIAL]
    alpha = params[P_ALPHA_LAT]
    k_c = params[P_K_CONTACT]
    delta = params[P_CONTACT_DELTA]
    lref = params[P_EI_REF]
    limit = params[P_STRAIN_LIMIT]
    gx = params[P_GX]
    gy = params[P_GY]
    ax_damp = flags[F_AXIAL_DAMPING] != 0
    lat_damp = flags[F_LATERAL_DAMPING] != 0
    contact = flags[F_CONTACT] != 0
    gravity = flags[F_GRAVITY] != 0
    x1, x2, x3 = table[1, 0], table[2, 0], table[3, 0]
    a0, b0, c0 = table[0, 1], table[0, 2], table[0, 3]
    a1, b1, c1 = table[1, 1], table[1, 2], table[1, 3]
    a2, b2, c2 = table[2, 1], table[2, 2], table[2, 3]
    a3, b3, c3 = table[3, 1], table[3, 2], table[3, 3]
    act_ = K[K_ACT]
    free_ = K[K_FREE]
    ihl_ = K[K_IHL]
    sb_ = K[K_EI_SCALE]
    mass_ = K[K_MASS]
    rs_ = K[K_R_STOW]
    qx_, qy_, tx_, ty_, inv_, fax_, mom_, tinv_, bad_, pw_, pwl_, tq_, ex_, ey_, len_ = S
    k0 = np.uint64(lo) * nl
    k1 = np.uint64(n - 1) * nl
    k2 = np.uint64(n) * nl
    # chords: vector and length, and the strain check (eq. 1)
    for k in range(k0, k1):
        ex = X[k + nl] - X[k]
        ey = Y[k + nl] - Y[k]
        l = math.sqrt(ex * ex + ey * ey)
        ex_[k + nl] = ex
        ey_[k + nl] = ey
        len_[k + nl] = l
        bad_[k] = 0.0 if (abs(l - l0) * inv_l0 < limit or act_[k] == 0.0) else 1.0
    for b in range(nb_lanes):  # the direction before the root chord: the clamp's (unit), turning with the hub
        kc = clamp[b] * nb_lanes + b
        ex_[kc] = cos_t * cdx[b] - sin_t * cdy[b]
        ey_[kc] = sin_t * cdx[b] + cos_t * cdy[b]
        len_[kc] = 1.0
    # chord i: unit vector, axial spring and dashpot (eq. 1); hinge at particle i between chord i - 1 (or the
    # clamp direction) and chord i (eq. 3, EI law eq. 7). One division gives 1 / l_i, the angle's quotient and
    # 1 / |q_{i-1} + q_i|^2 of the lateral damping's tangent: with w = l_{i-1} l_i (1 + cos phi),
    # r = 1 / (dd w l_i) makes 1 / l_i = dd w r, nn / dd = nn w l_i r and 1 / (2 + 2 cos phi) = l_{i-1} l_i^2 dd r / 2
    for k in range(k0, k1):
        px = ex_[k]
        py = ey_[k]
        pl = len_[k]
        ex = ex_[k + nl]
        ey = ey_[k + nl]
        l = len_[k + nl]
        act = act_[k] != 0.0
        sn = px * ey - py * ex
        cs = px * ex + py * ey
        nn, dd, swap, big = angle_split(sn, cs)
        w = pl * l + cs
        ok = w > 5e-25 * pl * l
        w = w if ok else 1.0
        r = 1.0 / (dd * w * l)
        inv = dd * w * r
        phi = angle_finish(nn * w * l * r, swap, big, sn, cs)
        tinv_[k] = 0.5 * pl * l * l * dd * r if ok else 0.0
        qx = ex * inv
        qy = ey * inv
        f = ea * (l - l0) * inv_l0
        if ax_damp:
            dv = (VX[k + nl] - VX[k]) * qx + (VY[k + nl] - VY[k]) * qy
            f += c_ax * dv
            pw_[k] = c_ax * dv * dv if act else 0.0
        qx_[k + nl] = qx
        qy_[k + nl] = qy
        inv_[k] = inv if act else 0.0
        fax_[k] = f if act else 0.0
        ihl = ihl_[k] * inv_l0
        ei = _ei_lanes(abs(phi) * lref * ihl, x1, x2, x3, a0, b0, c0, a1, b1, c1, a2, b2, c2, a3, b3, c3)
        m = sb_[k] * ei * phi * ihl
        mom_[k] = m if act else 0.0
    # chord forces T_i = f_i q_i + Q_i (q_iy, -q_ix), shear Q_i = (M_{i+1} - M_i) / l_i (eq. 2)
    for k in range(k0, k1):
        sh = (mom_[k + nl] - mom_[k]) * inv_[k]
        qx = qx_[k + nl]
        qy = qy_[k + nl]
        f = fax_[k]
        act = act_[k] != 0.0
        tx_[k + nl] = f * qx + sh * qy if act else 0.0
        ty_[k + nl] = f * qy - sh * qx if act else 0.0
    # particles: F_i = T_i - T_{i-1} (eq. 4), then the terms acting on one particle
    for k in range(k0, k2):
        fx = tx_[k + nl] - tx_[k]
        fy = ty_[k + nl] - ty_[k]
        x = X[k]
        y = Y[k]
        free = free_[k] != 0.0
        mi = mass_[k]
        if lat_damp:
            # velocity relative to the hub frame, lateral part only: internal, no torque on rigid rotation
            tgx = qx_[k] + qx_[k + nl]
            tgy = qy_[k] + qy_[k + nl]
            vx = VX[k] + omega * y
            vy = VY[k] - omega * x
            vt = (vx * tgx + vy * tgy) * tinv_[k]
            vx -= vt * tgx
            vy -= vt * tgy
            dx = -alpha * mi * vx if free else 0.0
            dy = -alpha * mi * vy if free else 0.0
            fx += dx
            fy += dy
            tq_[k] = y * dx - x * dy
            pwl_[k] = alpha * mi * (vx * vx + vy * vy) if free else 0.0
        if gravity:
            fx += mi * gx
            fy += mi * gy
        FX[k] = fx if free else 0.0
        FY[k] = fy if free else 0.0
    n_bad = 0.0
    power = 0.0
    tau = 0.0
    for k in range(k0, k2):
        n_bad += bad_[k]
        power += pw_[k] + pwl_[k]
        tau += tq_[k]
    for b in range(nb_lanes):  # the root half-hinge (d(phi)/d(theta) = -1) and the clamp's force
        kc = clamp[b] * nb_lanes + b
        tau += mom_[kc]
        if flags[F_HUB_FREE] != 0:
            tau += X[kc] * (ty_[kc + nb_lanes] - ty_[kc]) - Y[kc] * (tx_[kc + nb_lanes] - tx_[kc])
    if contact:
        # hub contact is rare: a cheap pass counts the free particles inside their stowed radius first
        hits = 0.0
        for k in range(k0, k2):
            r2 = X[k] * X[k] + Y[k] * Y[k]
            rsi = rs_[k]
            hits += 1.0 if (free_[k] != 0.0 and r2 < rsi * rsi and r2 > 0.0) else 0.0
        if hits > 0.0:
            for k in range(k0, k2):
                x = X[k]
                y = Y[k]
                r2 = x * x + y * y
                rsi = rs_[k]
                hit = free_[k] != 0.0 and r2 < rsi * rsi and r2 > 0.0
                r = math.sqrt(r2) if hit else 1.0
                pen = rsi - r
                fc = (0.5 * k_c * pen * pen / delta if pen < delta else k_c * (pen - 0.5 * delta)) / r
                FX[k] += fc * x if hit else 0.0
                FY[k] += fc * y if hit else 0.0
    if flags[F_TIP_FORCE] != 0:
        for b in range(nb_lanes):
            k = (n - 1) * nb_lanes + b
            FX[k] += tip_force[b, 0] if free_[k] != 0.0 else 0.0
            FY[k] += tip_force[b, 1] if free_[k] != 0.0 else 0.0
    p_ext = 0.0  # power of gravity and tip forces on the free particles, W
    if gravity or flags[F_TIP_FORCE] != 0:
        for k in range(k0 + nl, k2):
            pg = mass_[k] * (gx * VX[k] + gy * VY[k]) if gravity else 0.0
            p_ext += pg if free_[k] != 0.0 else 0.0
        if flags[F_TIP_FORCE] != 0:
            for b in range(nb_lanes):
                k = (n - 1) * nb_lanes + b
                p_ext += tip_force[b, 0] * VX[k] + tip_force[b, 1] * VY[k] if free_[k] != 0.0 else 0.0
    out[0] = n_bad
    out[1] = power
    out[2] = p_ext
    return tau


@kernel
def to_lanes(a, nl, lx, ly):
    """(n_booms, n_particles, 2) -> two flat lane arrays lx, ly, k = i * nl + b."""
    nb, n = a.shape[0], a.shape[1]
    for b in range(nb):
        for i in range(n):
            lx[i * nl + b] = a[b, i, 0]
            ly[i * nl + b] = a[b, i, 1]


@kernel
def from_lanes(lx, ly, nl, a):
    """Flat lane arrays (k = i * nl + b) -> (n_booms, n_particles, 2)."""
    nb, n = a.shape[0], a.shape[1]
    for b in range(nb):
        for i in range(n):
            a[b, i, 0] = lx[i * nl + b]
            a[b, i, 1] = ly[i * nl + b]


@kernel
def lane_state(pos, vel, F):
    """Flat lane copies (X, Y, VX, VY, FX, FY) of (n_booms, n_particles, 2) positions, velocities and forces."""
    nl = pos.shape[0]
    size = pos.shape[1] * nl
    X, Y, VX, VY = np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size)
    FX, FY = np.zeros(size), np.zeros(size)
    to_lanes(pos, nl, X, Y)
    to_lanes(vel, nl, VX, VY)
    to_lanes(F, nl, FX, FY)
    return X, Y, VX, VY, FX, FY


@kernel
def lane_constants(stow, clamp_dir, r_stow, mass, free_start, ei_boom, h):
    """The per-call constant rows K (K_* layout), clamp particles and their hub-frame directions per lane;
    h is half the step, s."""
    nl, n = stow.shape[0], stow.shape[1]
    K = np.zeros((N_K, n * nl))
    clamp = np.empty(nl, dtype=np.int64)
    cdx = np.empty(nl)
    cdy = np.empty(nl)
    for b in range(nl):
        fs = free_start[b]
        c = fs - 1
        clamp[b] = c
        cdx[b] = clamp_dir[b, c, 0]
        cdy[b] = clamp_dir[b, c, 1]
        for i in range(n):
            k = i * nl + b
            K[K_ACT, k] = 1.0 if i >= c else 0.0
            K[K_FREE, k] = 1.0 if i >= fs else 0.0
            K[K_IHL, k] = 2.0 if i == c else 1.0
            K[K_EI_SCALE, k] = ei_boom[b]
            K[K_MASS, k] = mass[i]
            K[K_HALF_KICK, k] = h / mass[i] if i >= fs else 0.0
            K[K_R_STOW, k] = r_stow[b, i]
            K[K_STOW_X, k] = stow[b, i, 0]
            K[K_STOW_Y, k] = stow[b, i, 1]
    return K, clamp, cdx, cdy


@kernel
def lane_boom_forces(pos, vel, free_start, clamp_dir, r_stow, stow, mass, params, flags, table, ei_boom, tip_force,
                     cos_t, sin_t, omega, F):
    """lane_forces on the arrays of kernels/boom.boom_forces (same meaning, F (n_booms, n_particles, 2) out,
    zero on riding particles; table padded): the lane kernel's forces where the reference's are defined.
    Returns the hub torque, N m."""
    nl, n = pos.shape[0], pos.shape[1]
    K, clamp, cdx, cdy = lane_constants(stow, clamp_dir, r_stow, mass, free_start, ei_boom, 0.0)
    X, Y, VX, VY, FX, FY = lane_state(pos, vel, np.zeros_like(pos))
    S = _scratch(n, nl)
    out = np.zeros(3)
    tau = lane_forces(X, Y, VX, VY, FX, FY, K, S, params, flags, table, tip_force, clamp, cdx, cdy, clamp.min(),
                      cos_t, sin_t, omega, out)
    from_lanes(FX, FY, nl, F)
    return tau


@kernel
def _scratch(n, nl):
    """The N_S scratch arrays of lane_forces: separate allocations, zero but S_LEN (1) and S_TINV's tip row (1,
    the tip's tangent is one unit chord)."""
    size = (n + 1) * nl
    tinv = np.zeros(size)
    tinv[(n - 1) * nl:] = 1.0
    return (np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size),
            np.zeros(size), tinv, np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size),
            np.zeros(size), np.ones(size))


@kernel
def _first_bad_chord(X, Y, clamp, nb, l0, limit):
    """(boom, particle) of the first chord beyond the strain limit, in the order of boom_forces."""
    nl = clamp.shape[0]
    n = X.shape[0] // nl
    for b in range(nb):
        for j in range(clamp[b], n - 1):
            ex = X[(j + 1) * nl + b] - X[j * nl + b]
            ey = Y[(j + 1) * nl + b] - Y[j * nl + b]
            if not abs((math.sqrt(ex * ex + ey * ey) - l0) / l0) < limit:
                return b, j + 1
    return -1, -1


@kernel
def _place_lanes(X, Y, VX, VY, K, k_lo, k_hi, cos_t, sin_t, omega):
    """Riding particles of flat indices k_lo..k_hi - 1 (the clamps among them) at R(theta) p_stowed, velocity
    omega z x r."""
    free_ = K[K_FREE]
    sx_ = K[K_STOW_X]
    sy_ = K[K_STOW_Y]
    for k in range(k_lo, k_hi):
        ride = free_[k] == 0.0
        x = cos_t * sx_[k] - sin_t * sy_[k]
        y = sin_t * sx_[k] + cos_t * sy_[k]
        X[k] = x if ride else X[k]
        Y[k] = y if ride else Y[k]
        VX[k] = -omega * y if ride else VX[k]
        VY[k] = omega * x if ride else VY[k]


@kernel
def verlet_lanes_run(pos, vel, stow, clamp_dir, r_stow, mass, free_start, hub, params, flags, ei_table, ei_boom,
                     tip_force, dt, n_steps, stride, k0, e_ref, fresh, F, diag, out_t, out_hub, out_tip, out_e):
    """``verlet_run`` for boom-only scenes with the booms as SIMD lanes: the same arguments (without the
    membrane, contact and constraint scratch), state in and out, samples and guard; ei_table padded by
    padded_table. Returns (status, steps done, samples written)."""
    nb, n = pos.shape[0], pos.shape[1]
    nl = nb
    size = n * nl
    h = 0.5 * dt
    K, clamp, cdx, cdy = lane_constants(stow, clamp_dir, r_stow, mass, free_start, ei_boom, h)
    S = _scratch(n, nl)
    X, Y, VX, VY, FX, FY = lane_state(pos, vel, F)
    hk = K[K_HALF_KICK]
    free_ = K[K_FREE]
    lo = clamp.min()
    i_free = lo + 1  # the lowest free particle
    hub_free = flags[F_HUB_FREE] != 0
    friction = flags[F_FRICTION] != 0
    tau_f = params[P_TAU_FRICTION]
    theta = hub[H_ANGLE]
    omega = hub[H_RATE]
    inertia = hub[H_INERTIA]
    w_diss = hub[H_DISSIPATED]
    w_ext = hub[H_EXTERNAL]
    ct = math.cos(theta)
    st = math.sin(theta)
    for k in range(size):  # carried forces on riding particles are not kicked
        FX[k] = FX[k] if free_[k] != 0.0 else 0.0
        FY[k] = FY[k] if free_[k] != 0.0 else 0.0
    energies = np.zeros(N_ENERGY)
    fout = np.zeros(3)
    diag[D_BAD_BOOM] = -1
    diag[D_BAD_PARTICLE] = -1
    if fresh:
        tau = lane_forces(X, Y, VX, VY, FX, FY, K, S, params, flags, ei_table, tip_force, clamp, cdx, cdy, lo,
                          ct, st, omega, fout)
    else:
        tau = hub[H_TORQUE]
    n_samples = 0
    status = OK
    accel = hub[H_ACCEL]
    done = 0
    kf = np.uint64(i_free * nl)
    ke = np.uint64(size)
    k_place = np.uint64(lo * nl)
    k_place_end = np.uint64((clamp.max() + 1) * nl)  # rows up to the highest clamp
    for s in range(n_steps):
        omega_old = omega
        for k in range(kf, ke):
            VX[k] += hk[k] * FX[k]
            VY[k] += hk[k] * FY[k]
            X[k] += dt * VX[k]
            Y[k] += dt * VY[k]
        if hub_free:
            omega = hub_kick(omega, tau, h, inertia, tau_f, friction)
            theta += dt * omega
            ct = math.cos(theta)
            st = math.sin(theta)
            w_diss += dt * tau_f * abs(omega) if friction else 0.0
            _place_lanes(X, Y, VX, VY, K, k_place, k_place_end, ct, st, omega)
        tau = lane_forces(X, Y, VX, VY, FX, FY, K, S, params, flags, ei_table, tip_force, clamp, cdx, cdy, lo,
                          ct, st, omega, fout)
        w_diss += dt * fout[1]
        w_ext += dt * fout[2]
        for k in range(kf, ke):
            VX[k] += hk[k] * FX[k]
            VY[k] += hk[k] * FY[k]
        if hub_free:
            omega = hub_kick(omega, tau, h, inertia, tau_f, friction)
            accel = (omega - omega_old) / dt
        done = s + 1
        if fout[0] > 0.0:
            status = DIVERGED_STRAIN
            bb, ii = _first_bad_chord(X, Y, clamp, nb, params[P_L0], params[P_STRAIN_LIMIT])
            diag[D_FAIL_BOOM] = bb
            diag[D_FAIL_ITEM] = ii
            diag[D_BAD_BOOM] = bb
            diag[D_BAD_PARTICLE] = ii
            break
        if (k0 + done) % stride == 0:
            from_lanes(X, Y, nl, pos)
            from_lanes(VX, VY, nl, vel)
            bb, ii = _first_nonfinite(pos, vel, free_start)
            if bb >= 0 or not np.isfinite(omega):
                status = DIVERGED_NONFINITE
                diag[D_FAIL_BOOM] = max(bb, 0)
                diag[D_FAIL_ITEM] = max(ii, 0)
                break
            place_fixed(pos, vel, stow, free_start, ct, st, omega, False)
            boom_energy(pos, vel, free_start, clamp_dir, r_stow, mass, params, flags, ei_table, ei_boom,
                        ct, st, omega, inertia, energies)
            energies[E_DISSIPATED] = w_diss
            energies[E_EXTERNAL] = w_ext
            mech = energies[E_KINETIC] + energies[E_AXIAL] + energies[E_BENDING] + energies[E_CONTACT]
            if mech > params[P_ENERGY_LIMIT] * (e_ref + max(w_ext, 0.0)) + 1e-12:
                status = DIVERGED_ENERGY
                flag_fastest(vel, free_start, diag)
                break
            write_sample(n_samples, (k0 + done) * dt, theta, omega, accel, pos, energies, out_t, out_hub, out_tip,
                         out_e)
            n_samples += 1
    from_lanes(X, Y, nl, pos)
    from_lanes(VX, VY, nl, vel)
    from_lanes(FX, FY, nl, F)
    if status == OK:
        place_fixed(pos, vel, stow, free_start, ct, st, omega, False)  # the whole coil where the hub has it
    diag[D_POWER] = fout[1]
    store_hub(hub, theta, omega, w_diss, w_ext, accel, tau)
    return status, done, n_samples
