"""Time steppers. ``verlet``: explicit velocity Verlet (kick-drift-kick), symplectic for the conservative
part, all steps between two events inside one numba call with samples written in place.

The hub angle is a generalized coordinate: particles that are not released ride at R(theta) p_stowed and
their inertia is part of the hub's, so the mass matrix is constant and Verlet stays symplectic and conserves
the total angular momentum to round-off. Bearing friction is applied implicitly inside the hub kick (a
set-valued Coulomb law), which gives an exact stick phase with no chattering about zero rate.
"""

from __future__ import annotations

import math

import numpy as np

from .boom import boom_energy, boom_forces
from .constraints import implicit_chord_law, kick_energy, rattle_velocities, save_old, shake_positions
from .contact import (
    boom_contact_energy,
    boom_contact_forces,
    membrane_boom_energy,
    membrane_boom_forces,
    membrane_hub_energy,
    membrane_hub_forces,
    membrane_pairs_stale,
    pairs_stale,
    rebuild_membrane_pairs,
    rebuild_pairs,
)
from .jit import kernel
from .layout import (
    C_META,
    CM_MB_POWER,
    CM_POWER,
    CONSTRAINT_MAX_ITER,
    CONSTRAINT_TOL,
    D_BAD_BOOM,
    D_BAD_PARTICLE,
    D_FAIL_BOOM,
    D_FAIL_ITEM,
    D_POWER,
    DIVERGED_CONSTRAINT,
    DIVERGED_MEMBRANE,
    DIVERGED_STRAIN,
    E_ANGULAR_MOMENTUM,
    E_CONTACT,
    E_KINETIC,
    E_MEMBRANE,
    F_AXIAL_IMPLICIT,
    F_BOOM_CONTACT,
    F_CONSTRAINED,
    F_CONTACT_CONSTRAINT,
    F_FRICTION,
    F_GRAVITY,
    F_HUB_FREE,
    F_MEMBRANE,
    F_MEMBRANE_BOOMS,
    F_MEMBRANE_HUB,
    F_TIP_FORCE,
    H_ACCEL,
    H_ANGLE,
    H_DISSIPATED,
    H_EXTERNAL,
    H_INERTIA,
    H_RATE,
    H_TORQUE,
    MD_BAD,
    MD_EXTERNAL_POWER,
    MD_POWER,
    N_ENERGY,
    OK,
    P_GX,
    P_GY,
    P_L0,
    P_TAU_FRICTION,
)
from .ledger import close_sample, nonfinite_status
from .loads import gravity_force, load_power
from .membrane import first_nonfinite_node, membrane_energy, membrane_forces, membrane_kick, place_membrane


@kernel(inline=True)
def hub_kick(omega, tau, h, inertia, tau_friction, friction):
    """Half-kick of the hub rate with Coulomb friction treated implicitly (stick when |tau| <= tau_f)."""
    w = omega + h * tau / inertia
    if friction:
        dw = h * tau_friction / inertia
        if abs(w) <= dw:
            return 0.0
        w -= math.copysign(dw, w)
    return w


@kernel(inline=True)
def place_fixed(pos, vel, stow, free_start, cos_t, sin_t, omega, only_clamp):
    """Put riding particles at R(theta) p_stowed with velocity omega z x r (only the clamp if only_clamp)."""
    for b in range(pos.shape[0]):
        fs = free_start[b]
        lo = fs - 1 if only_clamp else 0
        for i in range(lo, fs):
            x = cos_t * stow[b, i, 0] - sin_t * stow[b, i, 1]
            y = sin_t * stow[b, i, 0] + cos_t * stow[b, i, 1]
            pos[b, i, 0] = x
            pos[b, i, 1] = y
            vel[b, i, 0] = -omega * y
            vel[b, i, 1] = omega * x


@kernel(strict=True)
def external_power(vel, free_start, mass, params, flags, tip_force):
    """Power of in-plane gravity and the tip forces on the free particles, W."""
    p = 0.0
    nb, n = vel.shape[0], vel.shape[1]
    if flags[F_GRAVITY] != 0:
        for b in range(nb):
            for i in range(free_start[b], n):
                fx, fy = gravity_force(mass[i], params[P_GX], params[P_GY])
                p += load_power(fx, fy, vel[b, i, 0], vel[b, i, 1])
    if flags[F_TIP_FORCE] != 0:
        for b in range(nb):
            if free_start[b] < n:
                p += load_power(tip_force[b, 0], tip_force[b, 1], vel[b, n - 1, 0], vel[b, n - 1, 1])
    return p


@kernel(inline=True)
def store_hub(hub, theta, omega, w_diss, w_ext, accel, tau):
    """The hub state a call hands to the next (layout H_*)."""
    hub[H_ANGLE] = theta
    hub[H_RATE] = omega
    hub[H_DISSIPATED] = w_diss
    hub[H_EXTERNAL] = w_ext
    hub[H_ACCEL] = accel
    hub[H_TORQUE] = tau


@kernel
def verlet_run(bm, state, scratch, mem, mdiag, con, run, out):
    """Advance the model arrays bm (structs.BoomArrays) and the state (structs.BoomState) by run.n_steps of size
    run.dt (s) from global step run.k0, sampling into out (structs.Samples) when the global step is a multiple of
    run.stride (so samples do not depend on how a run is split into calls); scratch: structs.Scratch.

    state.hub = [theta rad, omega rad/s, inertia_total kg m^2, dissipated work J, external work J, hub accel
    rad/s^2, torque on the hub N m] is updated in place. F and the torque carry over between calls (the
    dampers saw the half-step velocity), so a run split into calls is bit-identical to one call; run.fresh
    recomputes them (first call, after a release). With the constrained flag the drift is followed by the
    SHAKE projection and the second kick by the RATTLE velocity projection (W, bvec: scratch).
    With the membrane flag the membrane nodes in ``mem`` (membrane_forces) are kicked and drifted with the
    booms and their forces join the step (mdiag: scratch of 4). ``con`` is the contact state
    (kernels/contact.py): its candidate pairs are rebuilt on a fresh start and whenever they may be stale.
    Returns (status, steps done, samples written); on a non-OK status the state is the failing one and
    diag[4:6] name the boom and particle (boom -1: membrane node or spring). Samples are written only when finite.
    """
    pos, vel, free_start, hub, F, diag = state
    u, ln, W, bvec = scratch
    dt, n_steps, stride, k0, e_ref, fresh = run
    out_t, out_hub, out_tip, out_e = out
    stow, mass, params, flags, tip_force = bm.stow, bm.mass, bm.params, bm.flags, bm.tip_force
    n = pos.shape[1]
    hub_free = flags[F_HUB_FREE] != 0
    constrained = flags[F_CONSTRAINED] != 0
    rigid_contact = flags[F_CONTACT_CONSTRAINT] != 0
    compliant = flags[F_AXIAL_IMPLICIT] != 0
    k_chord, c_chord = implicit_chord_law(params, flags)
    membrane = flags[F_MEMBRANE] != 0
    bcontact = flags[F_BOOM_CONTACT] != 0
    mhub = flags[F_MEMBRANE_HUB] != 0
    mbooms = flags[F_MEMBRANE_BOOMS] != 0
    m_energy = np.zeros(4)
    l0 = params[P_L0]
    friction = flags[F_FRICTION] != 0
    tau_f = params[P_TAU_FRICTION]
    inv_m = 1.0 / mass
    theta = hub[H_ANGLE]
    omega = hub[H_RATE]
    inertia = hub[H_INERTIA]
    w_diss = hub[H_DISSIPATED]
    w_ext = hub[H_EXTERNAL]
    h = 0.5 * dt
    nb = pos.shape[0]
    energies = np.zeros(N_ENERGY)
    ct = math.cos(theta)
    st = math.sin(theta)
    if fresh:
        tau = boom_forces(bm, pos, vel, free_start, ct, st, omega, F, u, ln, diag)
        if bcontact:
            rebuild_pairs(pos, free_start, params, con)
            tau += boom_contact_forces(pos, vel, free_start, params, F, con)
        if membrane:
            tau += membrane_forces(mem, pos, vel, free_start, F, params, mdiag)
            if mhub:
                membrane_hub_forces(mem, params, con)
            if mbooms:
                rebuild_membrane_pairs(mem, pos, params, con, True)
                tau += membrane_boom_forces(mem, pos, vel, free_start, params, F, con)
    else:
        tau = hub[H_TORQUE]
    n_samples = 0
    status = OK
    accel = hub[H_ACCEL]
    done = 0
    for s in range(n_steps):
        omega_old = omega
        theta_old = theta
        if constrained:
            save_old(pos, free_start, W)
        for b in range(nb):
            for i in range(free_start[b], n):
                vel[b, i, 0] += h * F[b, i, 0] * inv_m[i]
                vel[b, i, 1] += h * F[b, i, 1] * inv_m[i]
                pos[b, i, 0] += dt * vel[b, i, 0]
                pos[b, i, 1] += dt * vel[b, i, 1]
        if membrane:
            membrane_kick(mem, h, dt)
        if hub_free:
            omega = hub_kick(omega, tau, h, inertia, tau_f, friction)
            theta += dt * omega
            ct = math.cos(theta)
            st = math.sin(theta)
            w_diss += dt * tau_f * abs(omega) if friction else 0.0
        if constrained:
            theta, omega_c, iters, w_chord = shake_positions(pos, vel, stow, free_start, inv_m, l0, theta_old,
                                                             theta, inertia, hub_free, dt, W, bvec, CONSTRAINT_TOL,
                                                             CONSTRAINT_MAX_ITER, bm.r_stow, rigid_contact, k_chord,
                                                             c_chord, F)
            w_diss += w_chord
            if compliant and hub_free:  # the hub's kick_energy from the step's start to the projection
                w_diss += kick_energy(1.0 / inertia, inertia * (omega_c - omega_old), 0.0)
            if iters < 0:
                status = DIVERGED_CONSTRAINT
                diag[D_FAIL_BOOM] = 0
                diag[D_FAIL_ITEM] = 0
                done = s
                break
            if hub_free:
                omega = omega_c
                ct = math.cos(theta)
                st = math.sin(theta)
        if hub_free:
            place_fixed(pos, vel, stow, free_start, ct, st, omega, not (bcontact or mbooms))  # contact sees the coil
            if membrane:
                place_membrane(mem, ct, st, omega)
        tau = boom_forces(bm, pos, vel, free_start, ct, st, omega, F, u, ln, diag)
        w_diss += dt * diag[D_POWER]
        w_ext += dt * external_power(vel, free_start, mass, params, flags, tip_force)
        if bcontact:
            if pairs_stale(pos, free_start, params, con):
                rebuild_pairs(pos, free_start, params, con)
            tau += boom_contact_forces(pos, vel, free_start, params, F, con)
            w_diss += dt * con[C_META][CM_POWER]
        if membrane:
            tau += membrane_forces(mem, pos, vel, free_start, F, params, mdiag)
            w_diss += dt * mdiag[MD_POWER]
            if mhub:
                w_diss += dt * membrane_hub_forces(mem, params, con)
            if mbooms:
                if membrane_pairs_stale(mem, pos, params, con):
                    rebuild_membrane_pairs(mem, pos, params, con, True)
                tau += membrane_boom_forces(mem, pos, vel, free_start, params, F, con)
                w_diss += dt * con[C_META][CM_MB_POWER]
            w_ext += dt * mdiag[MD_EXTERNAL_POWER]
            membrane_kick(mem, h, 0.0)
        for b in range(nb):
            for i in range(free_start[b], n):
                vel[b, i, 0] += h * F[b, i, 0] * inv_m[i]
                vel[b, i, 1] += h * F[b, i, 1] * inv_m[i]
                if compliant:  # the second half kick's kick_energy, off the projection's (constraints.py)
                    w_diss -= kick_energy(inv_m[i], h * F[b, i, 0], h * F[b, i, 1])
        omega_kick = omega
        if hub_free:
            omega = hub_kick(omega, tau, h, inertia, tau_f, friction)
            if compliant:
                w_diss -= kick_energy(1.0 / inertia, inertia * (omega - omega_kick), 0.0)
        if constrained and not compliant:
            omega = rattle_velocities(pos, vel, free_start, inv_m, omega, inertia, hub_free, W, bvec, rigid_contact)
        if hub_free:
            accel = (omega - omega_old) / dt
        done = s + 1
        if diag[D_BAD_PARTICLE] >= 0:
            status = DIVERGED_STRAIN
            diag[D_FAIL_BOOM] = diag[D_BAD_BOOM]
            diag[D_FAIL_ITEM] = diag[D_BAD_PARTICLE]
            break
        if membrane and mdiag[MD_BAD] >= 0:
            status = DIVERGED_MEMBRANE
            diag[D_FAIL_BOOM] = -1
            diag[D_FAIL_ITEM] = mdiag[MD_BAD]
            break
        if (k0 + done) % stride == 0:
            status = nonfinite_status(pos, vel, free_start, omega, first_nonfinite_node(mem) if membrane else -1,
                                      diag)
            if status != OK:
                break
            place_fixed(pos, vel, stow, free_start, ct, st, omega, False)
            boom_energy(bm, pos, vel, free_start, ct, st, omega, inertia, energies)
            if bcontact:
                energies[E_CONTACT] += boom_contact_energy(pos, free_start, params, con, False)
            if membrane:
                place_membrane(mem, ct, st, omega)
                membrane_energy(mem, pos, m_energy)
                if mhub:
                    energies[E_CONTACT] += membrane_hub_energy(mem, params)
                if mbooms:
                    energies[E_CONTACT] += membrane_boom_energy(mem, pos, params, con, False)
                energies[E_KINETIC] += m_energy[0]
                energies[E_MEMBRANE] = m_energy[1]
                energies[E_ANGULAR_MOMENTUM] += m_energy[2]
            status = close_sample(n_samples, (k0 + done) * dt, theta, omega, accel, pos, vel, free_start, energies,
                                  w_diss, w_ext, e_ref, params, diag, out_t, out_hub, out_tip, out_e)
            if status != OK:
                break
            n_samples += 1
    store_hub(hub, theta, omega, w_diss, w_ext, accel, tau)
    return status, done, n_samples
