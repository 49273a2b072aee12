"""The boom-hub step with the boom as the SIMD lane: ``verlet_lanes_run``, the same velocity Verlet scheme and force
law as ``verlet.verlet_run`` on every boom, laid out so the compiler vectorizes across booms.

State inside a call is flat structure-of-arrays, ``X[i * n_booms + b]`` (particle i of boom b), and the force is
computed in passes of one flat loop each, branch-free (selects), which LLVM vectorizes four doubles at a time across
booms and rows alike: chords (axial spring and dashpot, eq. 1) and hinge moments (eq. 3) first, then each chord's
force ``T_j = f_j q_j + Q_j n_j`` with the shear ``Q_j = (M_{j+1} - M_j) / l_j`` (eq. 2), so a node's force is
``T_i - T_{i-1}`` (eq. 4). Riding particles are masked with selects, never multiplied by zero, so a value there cannot
leak a NaN. The state is copied to the ``(n_booms, n_particles, 2)`` arrays of the simulator at every sample, where
the energies and the guard of ``verlet_run`` are reused. Boom-only scenes: no membrane, no boom-boom contact (the
steppers' specs refuse those); the constrained flag means implicit axial chords (kernels/lanes_chords.py), never the
rigid chords of RATTLE, which run on the scalar loop. Rigid hub contact (the penalty's stiff limit) runs with either
chord law, and each impact is the held particle's alone (lanes_chords.hold_free, reflect_held), as in the penalty's
stiff limit where the contact is faster than the chords: with explicit chords in the step itself;
with implicit chords a step whose projection holds a particle on the hub is taken again from its start as explicit
sub-steps with the axial springs back among the forces, the sub-step run.cfl of their bound (model P_SUB_DT).
"""

from __future__ import annotations

import math

import numpy as np

from .angles import angle_finish, angle_split
from .axial import axial_power, axial_strain, axial_tension
from .bending import ei_at, ei_law, hinge_dashpot
from .boom import boom_energy
from .constraints import implicit_chord_law, kick_energy
from .damping import lateral_damping
from .hub_contact import hub_contact
from .jit import kernel
from .lanes_chords import (
    chord_scratch,
    held_particles,
    hold_free,
    old_chords,
    project_chords,
    reflect_held,
    restore_state,
    save_positions,
    save_state,
    store_multipliers,
)
from .layout import (
    CONSTRAINT_MAX_ITER,
    CONSTRAINT_TOL,
    D_BAD_BOOM,
    D_BAD_PARTICLE,
    D_FAIL_BOOM,
    D_FAIL_ITEM,
    D_POWER,
    D_SUB_STEPPED,
    DIVERGED_CONSTRAINT,
    DIVERGED_STRAIN,
    F_AXIAL_DAMPING,
    F_BENDING_DAMPING,
    F_CONSTRAINED,
    F_CONTACT,
    F_CONTACT_CONSTRAINT,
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
    P_C_BENDING,
    P_CONTACT_DELTA,
    P_EA,
    P_EI_REF,
    P_GX,
    P_GY,
    P_K_CONTACT,
    P_L0,
    P_STRAIN_LIMIT,
    P_SUB_DT,
    P_TAU_FRICTION,
)
from .ledger import close_sample, nonfinite_status
from .loads import gravity_force, load_power
from .verlet import hub_kick, place_fixed, store_hub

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
S_CROSS = 15  # chord x its velocity difference, l^2 times its angular rate (the hub rate for the clamp), shifted
N_S = 16
EXPLICIT, LONG_END, SUB_START, SUB_END = 0, 1, 2, 3  # phases of verlet_lanes_run's step


@kernel(inline=True)
def lane_forces(X, Y, VX, VY, FX, FY, K, S, bm, clamp, cdx, cdy, lo, cos_t, sin_t, omega, solved, out):
    """Forces on the free particles of every lane into FX, FY (exactly zero elsewhere); returns the hub torque,
    N m. out receives [chords beyond the strain limit (NaN counts), damper power W, power of
    gravity and tip forces W]. Arrays are flat,
    k = i * lanes + b; K holds the call's constants (K_* rows), S is a tuple of N_S scratch arrays (S_*
    order, (n + 1) * lanes long, as _scratch makes them; separate allocations, so LLVM can tell them apart);
    clamp[b] is lane b's clamp particle, cdx, cdy its clamp direction in the hub frame; rows from particle lo
    (the lowest clamp) on are evaluated; bm (structs.BoomArrays) gives the parameters, flags, EI law and tip
    forces.

    Same terms as kernels/boom.boom_forces: axial spring and dashpot, hinges with the root half-hinge against
    the hub-fixed clamp direction, lateral damping relative to the hub frame, hub contact, in-plane gravity,
    tip force. Each pass is one flat loop of selects, which LLVM vectorizes. solved: the chords' axial law is in
    the constraint solver (implicit chords), so the axial spring and dashpot are left out.
    """
    params, flags, tip_force = bm.params, bm.flags, bm.tip_force
    nb_lanes = cdx.shape[0]
    n = X.shape[0] // nb_lanes
    # unsigned flat indices: numba wraps negative signed indices with a select, which LLVM cannot vectorize
    nl = np.uint64(nb_lanes)
    ea = 0.0 if solved else params[P_EA]
    l0 = params[P_L0]
    inv_l0 = 1.0 / l0
    c_ax = params[P_C_AXIAL] if flags[F_AXIAL_DAMPING] != 0 and not solved else 0.0
    alpha = params[P_ALPHA_LAT]
    k_c = params[P_K_CONTACT]
    delta = params[P_CONTACT_DELTA]
    lref = params[P_EI_REF]
    limit = params[P_STRAIN_LIMIT]
    gx = params[P_GX]
    gy = params[P_GY]
    lat_damp = flags[F_LATERAL_DAMPING] != 0
    contact = flags[F_CONTACT] != 0
    gravity = flags[F_GRAVITY] != 0
    law = ei_law(bm.ei_table)
    bend_damp = flags[F_BENDING_DAMPING] != 0
    beta_ei = params[P_C_BENDING]
    act_ = K[K_ACT]
    free_ = K[K_FREE]
    ihl_ = K[K_IHL]
    sb_ = K[K_EI_SCALE]
    mass_ = K[K_MASS]
    rs_ = K[K_R_STOW]
    qx_, qy_, tx_, ty_, inv_, fax_, mom_, tinv_, bad_, pw_, pwl_, tq_, ex_, ey_, len_, cr_ = S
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
        idle = act_[k] == 0.0  # loaded whatever the strain: a load behind `or` stops LLVM from vectorizing
        bad_[k] = 0.0 if (abs(axial_strain(l, l0)) < limit) | idle else 1.0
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
        rate = (VX[k + nl] - VX[k]) * qx + (VY[k + nl] - VY[k]) * qy
        f = axial_tension(ea, axial_strain(l, l0), c_ax, rate)
        pw_[k] = axial_power(c_ax, rate) if act else 0.0
        qx_[k + nl] = qx
        qy_[k + nl] = qy
        inv_[k] = inv if act else 0.0
        fax_[k] = f if act else 0.0
        ihl = ihl_[k] * inv_l0
        m = sb_[k] * ei_at(law, abs(phi) * lref * ihl) * phi * ihl
        mom_[k] = m if act else 0.0
    if bend_damp:  # hinge dashpots, passes of their own: d(phi)/dt = rate of chord i - that of the one before
        for k in range(k0, k1):
            cr_[k + nl] = ex_[k + nl] * (VY[k + nl] - VY[k]) - ey_[k + nl] * (VX[k + nl] - VX[k])
        for b in range(nb_lanes):  # before the root chord: the clamp direction, turning at the hub's rate
            cr_[clamp[b] * nb_lanes + b] = omega
        for k in range(k0, k1):
            act = act_[k] != 0.0
            inv = inv_[k]
            pl = len_[k]
            md, pwb = hinge_dashpot(sb_[k] * beta_ei, cr_[k + nl] * inv * inv - cr_[k] / (pl * pl),
                                    ihl_[k] * inv_l0)
            mom_[k] += md if act else 0.0
            pw_[k] += pwb if act else 0.0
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
            dx, dy, pw, tq = lateral_damping(VX[k], VY[k], x, y, omega, qx_[k] + qx_[k + nl], qy_[k] + qy_[k + nl],
                                             tinv_[k], alpha * mi)
            fx += dx if free else 0.0
            fy += dy if free else 0.0
            tq_[k] = tq if free else 0.0
            pwl_[k] = pw if free else 0.0
        if gravity:
            gfx, gfy = gravity_force(mi, gx, gy)
            fx += gfx
            fy += gfy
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
            hits += 1.0 if (free_[k] != 0.0) & (r2 < rsi * rsi) & (r2 > 0.0) else 0.0
        if hits > 0.0:
            for k in range(k0, k2):
                cfx, cfy = hub_contact(X[k], Y[k], rs_[k], k_c, delta)
                FX[k] += cfx if free_[k] != 0.0 else 0.0
                FY[k] += cfy if free_[k] != 0.0 else 0.0
    if flags[F_TIP_FORCE] != 0:
        for b in range(nb_lanes):
            k = (n - 1) * nb_lanes + b
            FX[k] += tip_force[b, 0] if free_[k] != 0.0 else 0.0
            FY[k] += tip_force[b, 1] if free_[k] != 0.0 else 0.0
    p_ext = 0.0  # power of gravity and tip forces on the free particles, W
    if gravity or flags[F_TIP_FORCE] != 0:
        for k in range(k0 + nl, k2):
            gfx, gfy = gravity_force(mass_[k], gx, gy)
            pg = load_power(gfx, gfy, VX[k], VY[k]) if gravity else 0.0
            p_ext += pg if free_[k] != 0.0 else 0.0
        if flags[F_TIP_FORCE] != 0:
            for b in range(nb_lanes):
                k = (n - 1) * nb_lanes + b
                pt = load_power(tip_force[b, 0], tip_force[b, 1], VX[k], VY[k])
                p_ext += pt if free_[k] != 0.0 else 0.0
    out[0] = n_bad
    out[1] = power
    out[2] = p_ext
    return tau


@kernel(inline=True)
def to_lanes(a, nl, lx, ly):
    """(n_booms, n_particles, 2) -> two flat lane arrays lx, ly, k = i * nl + b."""
    nb, n = a.shape[0], a.shape[1]
    for b in range(nb):
        for i in range(n):
            lx[i * nl + b] = a[b, i, 0]
            ly[i * nl + b] = a[b, i, 1]


@kernel(inline=True)
def from_lanes(lx, ly, nl, a):
    """Flat lane arrays (k = i * nl + b) -> (n_booms, n_particles, 2)."""
    nb, n = a.shape[0], a.shape[1]
    for b in range(nb):
        for i in range(n):
            a[b, i, 0] = lx[i * nl + b]
            a[b, i, 1] = ly[i * nl + b]


@kernel(inline=True)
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


@kernel(inline=True)
def lane_constants(bm, free_start, h):
    """The per-call constant rows K (K_* layout) of the model arrays bm (structs.BoomArrays), clamp particles
    and their hub-frame directions per lane; h is half the step, s."""
    stow, clamp_dir, r_stow, mass, ei_boom = bm.stow, bm.clamp_dir, bm.r_stow, bm.mass, bm.ei_boom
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
def lane_boom_forces(bm, pos, vel, free_start, cos_t, sin_t, omega, F):
    """lane_forces on the arrays of kernels/boom.boom_forces (same meaning, F (n_booms, n_particles, 2) out,
    zero on riding particles): the lane kernel's forces where the reference's are defined.
    Returns the hub torque, N m."""
    nl, n = pos.shape[0], pos.shape[1]
    K, clamp, cdx, cdy = lane_constants(bm, free_start, 0.0)
    X, Y, VX, VY, FX, FY = lane_state(pos, vel, np.zeros_like(pos))
    S = _scratch(n, nl)
    out = np.zeros(3)
    tau = lane_forces(X, Y, VX, VY, FX, FY, K, S, bm, clamp, cdx, cdy, clamp.min(), cos_t, sin_t, omega,
                      bm.flags[F_CONSTRAINED] != 0, out)
    from_lanes(FX, FY, nl, F)
    return tau


@kernel(inline=True)
def _scratch(n, nl):
    """The N_S scratch arrays of lane_forces: separate allocations, zero but S_LEN (1) and S_TINV's tip row (1,
    the tip's tangent is one unit chord)."""
    size = (n + 1) * nl
    tinv = np.zeros(size)
    tinv[(n - 1) * nl:] = 1.0
    return (np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size),
            np.zeros(size), tinv, np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size),
            np.zeros(size), np.ones(size), np.zeros(size))


@kernel(inline=True)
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


@kernel(inline=True)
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


@kernel(inline=True)
def first_half(X, Y, VX, VY, FX, FY, rows, hk, dt, theta, omega, tau, hub_c):
    """Velocity Verlet's first half kick and drift of the free particles and the hub (hk: the half kicks dt / 2m,
    s/kg; tau: the hub torque at the start, N m). rows: the flat rows (first free, end, first and end of the placed
    ones); hub_c: (inertia kg m^2, friction torque N m, hub free, friction on). Returns (hub angle rad, rate rad/s,
    the friction's work J)."""
    kf, ke = rows[0], rows[1]
    inertia, tau_f, hub_free, friction = hub_c
    for k in range(kf, ke):
        VX[k] += hk[k] * FX[k]
        VY[k] += hk[k] * FY[k]
        X[k] += dt * VX[k]
        Y[k] += dt * VY[k]
    w_f = 0.0
    if hub_free:
        omega = hub_kick(omega, tau, 0.5 * dt, inertia, tau_f, friction)
        theta += dt * omega
        w_f = dt * tau_f * abs(omega) if friction else 0.0
    return theta, omega, w_f


@kernel(inline=True)
def verlet_lanes_run(bm, state, scratch, run, out):
    """``verlet_run`` for boom-only scenes with the booms as SIMD lanes: the same model arrays, state, scratch,
    stretch and samples (no membrane or boom contact), the same guard. With implicit axial chords (the
    constrained flag) the drift is followed by the chords' projection (lanes_chords.project_chords); a step whose
    projection holds a particle on the hub (rigid contact) is taken again from its start as explicit sub-steps
    (the explicit step with the axial springs, counted in diag[D_SUB_STEPPED]). Returns (status, steps done,
    samples written)."""
    pos, vel, free_start, hub, F, diag = state
    W, bvec = scratch.W, scratch.bvec
    dt, n_steps, stride, k0, e_ref, fresh = run
    out_t, out_hub, out_tip, out_e = out
    stow, params, flags = bm.stow, bm.params, bm.flags
    nb, n = pos.shape[0], pos.shape[1]
    nl = nb
    size = n * nl
    h = 0.5 * dt
    K, clamp, cdx, cdy = lane_constants(bm, free_start, h)
    S = _scratch(n, nl)
    X, Y, VX, VY, FX, FY = lane_state(pos, vel, F)
    hk = K[K_HALF_KICK]
    free_ = K[K_FREE]
    lo = clamp.min()
    i_free = lo + 1  # the lowest free particle
    hub_free = flags[F_HUB_FREE] != 0
    friction = flags[F_FRICTION] != 0
    chords = flags[F_CONSTRAINED] != 0
    rigid_contact = flags[F_CONTACT_CONSTRAINT] != 0
    k_chord, c_chord = implicit_chord_law(params, flags)
    C = chord_scratch(K[K_MASS], free_, W, clamp)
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
        tau = lane_forces(X, Y, VX, VY, FX, FY, K, S, bm, clamp, cdx, cdy, lo, ct, st, omega, chords, fout)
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
    rows = (kf, ke, k_place, k_place_end)
    hub_c = (inertia, tau_f, hub_free, friction)
    n_sub = 1
    if chords and rigid_contact and params[P_SUB_DT] > 0.0:
        n_sub = max(1, int(math.ceil(dt / params[P_SUB_DT] - 1e-9)))
    dt_e = dt / n_sub if chords else dt  # the explicit (sub-)step
    hk_e = hk * (1.0 / n_sub) if chords else hk
    for s in range(n_steps):
        omega_old = omega
        theta_old = theta
        # one pass of the phase loop below per force evaluation, so the force kernel is inlined once:
        # explicit steps (EXPLICIT, n of them), or the long step's end (LONG_END), or a long step that met the hub
        # taken again: the start's forces with the axial springs (SUB_START), n explicit sub-steps, the end's
        # forces without them (SUB_END)
        phase = EXPLICIT
        left = 1
        if chords:
            save_state(C, X, Y, VX, VY, lo, nl)
            theta, omega, w_f = first_half(X, Y, VX, VY, FX, FY, rows, hk, dt, theta, omega, tau, hub_c)
            old_chords(C, lo, nl)
            theta, omega_c, iters, w_chord = project_chords(C, X, Y, VX, VY, FX, FY, free_, K[K_R_STOW], K[K_STOW_X],
                                                            K[K_STOW_Y], clamp, lo, theta_old, theta, inertia,
                                                            hub_free, dt, bvec, CONSTRAINT_TOL, CONSTRAINT_MAX_ITER,
                                                            params[P_L0], rigid_contact, k_chord, c_chord)
            if iters < 0:
                status = DIVERGED_CONSTRAINT
                diag[D_FAIL_BOOM] = 0
                diag[D_FAIL_ITEM] = 0
                break
            if rigid_contact and held_particles(C, lo, nl) > 0.0:
                # the step meets the hub: taken again as explicit sub-steps with the axial springs, so each impact
                # is the held particle's alone, faster than the chords, as with explicit chords
                restore_state(C, X, Y, VX, VY, lo, nl)
                theta = theta_old
                omega = omega_old
                phase = SUB_START
                left = n_sub
                diag[D_SUB_STEPPED] += 1.0
            else:
                omega = omega_c if hub_free else omega
                w_diss += w_f + w_chord + (kick_energy(1.0 / inertia, inertia * (omega - omega_old), 0.0)
                                           if hub_free else 0.0)
                phase = LONG_END
        while True:
            n_held = 0.0
            if phase == EXPLICIT:
                if rigid_contact:
                    save_positions(C, X, Y, lo, nl)
                theta, omega, w_f = first_half(X, Y, VX, VY, FX, FY, rows, hk_e, dt_e, theta, omega, tau, hub_c)
                w_diss += w_f
                n_held = hold_free(C, X, Y, VX, VY, FX, FY, free_, K[K_R_STOW], lo, nl, dt_e) if rigid_contact else 0.0
            if hub_free:
                ct = math.cos(theta)
                st = math.sin(theta)
                _place_lanes(X, Y, VX, VY, K, k_place, k_place_end, ct, st, omega)
            solved = phase == LONG_END or phase == SUB_END
            tau = lane_forces(X, Y, VX, VY, FX, FY, K, S, bm, clamp, cdx, cdy, lo, ct, st, omega, solved, fout)
            if phase == EXPLICIT or phase == LONG_END:
                d = dt_e if phase == EXPLICIT else dt
                kick = hk_e if phase == EXPLICIT else hk
                w_diss += d * fout[1]
                w_ext += d * fout[2]
                for k in range(kf, ke):
                    VX[k] += kick[k] * FX[k]
                    VY[k] += kick[k] * FY[k]
                if phase == LONG_END:  # the second half kick's kick_energy m (dt F / 2m)^2 / 2, off the projection's
                    second = 0.0
                    for k in range(kf, ke):
                        second += 0.25 * dt * kick[k] * (FX[k] * FX[k] + FY[k] * FY[k]) if free_[k] != 0.0 else 0.0
                    w_diss -= second
                omega_kick = omega
                if hub_free:
                    omega = hub_kick(omega, tau, 0.5 * d, inertia, tau_f, friction)
                if hub_free and phase == LONG_END:
                    w_diss -= kick_energy(1.0 / inertia, inertia * (omega - omega_kick), 0.0)
                if n_held > 0.0:
                    reflect_held(C, X, Y, VX, VY, lo, nl)
            if phase == SUB_START:
                phase = EXPLICIT
            elif phase == EXPLICIT and left > 1:
                left -= 1
            elif phase == EXPLICIT and chords:
                phase = SUB_END
            else:
                break
        if hub_free:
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
            status = nonfinite_status(pos, vel, free_start, omega, -1, diag)
            if status != OK:
                break
            place_fixed(pos, vel, stow, free_start, ct, st, omega, False)
            boom_energy(bm, pos, vel, free_start, ct, st, omega, inertia, energies)
            status = close_sample(n_samples, (k0 + done) * dt, theta, omega, accel, pos, vel, free_start, energies,
                                  w_diss, w_ext, e_ref, params, diag, out_t, out_hub, out_tip, out_e)
            if status != OK:
                break
            n_samples += 1
    from_lanes(X, Y, nl, pos)
    from_lanes(VX, VY, nl, vel)
    from_lanes(FX, FY, nl, F)
    if status == OK:
        place_fixed(pos, vel, stow, free_start, ct, st, omega, False)  # the whole coil where the hub has it
    store_multipliers(C, W, clamp)
    diag[D_POWER] = fout[1]
    store_hub(hub, theta, omega, w_diss, w_ext, accel, tau)
    return status, done, n_samples

