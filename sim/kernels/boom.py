"""Numba force and energy kernels of the boom-hub system (paper Sec. 3.1, 3.3).

Shapes: pos, vel, F (n_booms, n_particles, 2) in m, m/s, N; unit chords u (n_booms, n_particles, 2) and
inverse chord lengths ln (n_booms, n_particles) are scratch. free_start[b] is the first free particle of boom b;
particle c = free_start[b] - 1 is the clamp: it rides with the hub and imposes the hub-fixed direction
clamp_dir[b, c] on the first free chord through a root half-hinge (length l0/2, stiffness 2 EI / l0), which
makes the clamp second order in l0. Only terms touching a free particle are evaluated: hinges and springs
entirely on the hub are internal to the rigid body and never computed in the force loop.

This is the scalar layout's loop; the per-element laws (axial.py, bending.py, damping.py, hub_contact.py,
loads.py, angles.py) are shared with the lane layout (lanes.py).
"""

from __future__ import annotations

import math

from .angles import angle_finish, angle_split, signed_angle
from .axial import axial_energy, axial_power, axial_strain, axial_tension
from .bending import ei_law, hinge_dashpot, hinge_energy, hinge_moment
from .damping import lateral_damping, tangent_inverse
from .hub_contact import contact_energy, hub_contact
from .jit import kernel
from .layout import (
    D_BAD_BOOM,
    D_BAD_PARTICLE,
    D_MAX_STRAIN,
    D_POWER,
    E_ANGULAR_MOMENTUM,
    E_AXIAL,
    E_BENDING,
    E_CONTACT,
    E_KINETIC,
    E_MAX_STRAIN,
    F_AXIAL_DAMPING,
    F_BENDING_DAMPING,
    F_CONSTRAINED,
    F_CONTACT,
    F_GRAVITY,
    F_HUB_FREE,
    F_LATERAL_DAMPING,
    F_TIP_FORCE,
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
)
from .loads import gravity_force


@kernel(inline=True)
def boom_forces(bm, pos, vel, free_start, cos_t, sin_t, omega, F, u, ln, diag):
    """Forces on the free particles and the clamp particles of the model arrays bm (structs.BoomArrays) at
    positions pos, velocities vel and hub rate omega; returns the torque on the hub (N m).

    bm.ei_boom (n_booms,) scales each boom's EI law (imperfections).
    diag receives [max |strain|, boom, particle of a strain beyond the limit (-1 if none), damping power W].
    bm.clamp_dir is in the hub frame and rotated here by the hub angle (cos_t, sin_t).
    """
    params, flags, clamp_dir, r_stow, mass = bm.params, bm.flags, bm.clamp_dir, bm.r_stow, bm.mass
    ei_boom, tip_force = bm.ei_boom, bm.tip_force
    solved = flags[F_CONSTRAINED] != 0  # the chords' axial law is in the constraint solver
    ea = 0.0 if solved else params[P_EA]
    l0 = params[P_L0]
    ax_damp = flags[F_AXIAL_DAMPING] != 0 and not solved
    c_ax = params[P_C_AXIAL]
    alpha = params[P_ALPHA_LAT]
    k_c = params[P_K_CONTACT]
    lref = params[P_EI_REF]
    strain_limit = params[P_STRAIN_LIMIT]
    delta = params[P_CONTACT_DELTA]
    gx = params[P_GX]
    gy = params[P_GY]
    law = ei_law(bm.ei_table)
    bend_damp = flags[F_BENDING_DAMPING] != 0
    beta_ei = params[P_C_BENDING]
    lat_damp = flags[F_LATERAL_DAMPING] != 0
    contact = flags[F_CONTACT] != 0
    gravity = flags[F_GRAVITY] != 0
    hub_free = flags[F_HUB_FREE] != 0
    nb, n = pos.shape[0], pos.shape[1]
    tau = 0.0
    max_strain = 0.0
    bad_b = -1
    bad_i = -1
    power = 0.0
    inv_l0 = 1.0 / l0
    inv_half = 2.0 / l0
    for b in range(nb):
        fs = free_start[b]
        if fs >= n:
            continue
        c = fs - 1
        sb = ei_boom[b]
        for i in range(c, n):
            F[b, i, 0] = 0.0
            F[b, i, 1] = 0.0
        # one pass over the chords: axial spring and dashpot of chord j (eq. 1), then the hinge at node j
        # between chords j-1 and j (eq. 3), whose shear (eq. 2) is assembled into the nodal forces (eq. 4).
        # The first hinge is the root half-hinge against the hub-fixed clamp direction (length l0/2).
        px = cos_t * clamp_dir[b, c, 0] - sin_t * clamp_dir[b, c, 1]
        py = sin_t * clamp_dir[b, c, 0] + cos_t * clamp_dir[b, c, 1]
        pinv = 0.0
        wprev = omega  # angular rate of the direction before chord j: the clamp's, turning with the hub
        for j in range(c, n - 1):
            ex = pos[b, j + 1, 0] - pos[b, j, 0]
            ey = pos[b, j + 1, 1] - pos[b, j, 1]
            l = math.sqrt(ex * ex + ey * ey)
            # the hinge angle from the unnormalized chord (atan2 is scale free) and one division for both 1 / l
            # and the angle's quotient: r = 1 / (dd l) makes 1 / l = dd r and nn / dd = nn l r
            sn = px * ey - py * ex
            cs = px * ex + py * ey
            nn, dd, swap, big = angle_split(sn, cs)
            r = 1.0 / (dd * l)
            inv = dd * r
            phi = angle_finish(nn * l * r, swap, big, sn, cs)
            qx = ex * inv
            qy = ey * inv
            u[b, j, 0] = qx
            u[b, j, 1] = qy
            ln[b, j] = inv
            strain = axial_strain(l, l0)
            a = abs(strain)
            if not a < strain_limit:
                if bad_i < 0:
                    bad_b = b
                    bad_i = j + 1
                a = strain_limit if a == a else math.inf
            if a > max_strain:
                max_strain = a
            if ax_damp:
                rate = (vel[b, j + 1, 0] - vel[b, j, 0]) * qx + (vel[b, j + 1, 1] - vel[b, j, 1]) * qy
                f = axial_tension(ea, strain, c_ax, rate)
                power += axial_power(c_ax, rate)
            else:
                f = axial_tension(ea, strain, 0.0, 0.0)
            inv_h = inv_half if j == c else inv_l0
            m = sb * hinge_moment(law, phi, inv_h, lref)
            if bend_damp:  # d(phi)/dt = rate of chord j - rate of the direction before it
                w = (qx * (vel[b, j + 1, 1] - vel[b, j, 1]) - qy * (vel[b, j + 1, 0] - vel[b, j, 0])) * inv
                md, pw = hinge_dashpot(sb * beta_ei, w - wprev, inv_h)
                m += md
                power += pw
                wprev = w
            if j == c:
                tau += m  # the clamp direction turns with the hub: d(phi)/d(theta) = -1
                g1 = 0.0
            else:
                g1 = m * pinv
            g2 = m * inv
            # -M grad(phi): grad wrt x_{j-1} = n_{j-1}/l_{j-1}, x_{j+1} = n_j/l_j, x_j = minus both; n = (-uy, ux)
            F[b, j, 0] += f * qx - g1 * py - g2 * qy
            F[b, j, 1] += f * qy + g1 * px + g2 * qx
            F[b, j + 1, 0] += g2 * qy - f * qx
            F[b, j + 1, 1] -= g2 * qx + f * qy
            if j > c:
                F[b, j - 1, 0] += g1 * py
                F[b, j - 1, 1] -= g1 * px
            px = qx
            py = qy
            pinv = inv
        for i in range(fs, n):
            mi = mass[i]
            x = pos[b, i, 0]
            y = pos[b, i, 1]
            if lat_damp:
                if i < n - 1:
                    tx = u[b, i - 1, 0] + u[b, i, 0]
                    ty = u[b, i - 1, 1] + u[b, i, 1]
                else:
                    tx = u[b, i - 1, 0]
                    ty = u[b, i - 1, 1]
                fx, fy, pw, tq = lateral_damping(vel[b, i, 0], vel[b, i, 1], x, y, omega, tx, ty,
                                                 tangent_inverse(tx * tx + ty * ty), alpha * mi)
                F[b, i, 0] += fx
                F[b, i, 1] += fy
                tau += tq
                power += pw
            if contact:
                fx, fy = hub_contact(x, y, r_stow[b, i], k_c, delta)
                F[b, i, 0] += fx
                F[b, i, 1] += fy
            if gravity:
                fx, fy = gravity_force(mi, gx, gy)
                F[b, i, 0] += fx
                F[b, i, 1] += fy
        if flags[F_TIP_FORCE] != 0 and fs <= n - 1:
            F[b, n - 1, 0] += tip_force[b, 0]
            F[b, n - 1, 1] += tip_force[b, 1]
        if hub_free:
            tau += pos[b, c, 0] * F[b, c, 1] - pos[b, c, 1] * F[b, c, 0]
    diag[D_MAX_STRAIN] = max_strain
    diag[D_BAD_BOOM] = bad_b
    diag[D_BAD_PARTICLE] = bad_i
    diag[D_POWER] = power
    return tau


@kernel(strict=True)
def boom_energy(bm, pos, vel, free_start, cos_t, sin_t, omega, inertia_total, out):
    """Kinetic, axial, bending (all hinges, constant stowed part included), contact energy (J), angular
    momentum (kg m^2/s) and max strain of the model arrays bm (structs.BoomArrays) into out (layout E_* columns).
    Fixed particles must be up to date."""
    params, flags, clamp_dir, r_stow, mass = bm.params, bm.flags, bm.clamp_dir, bm.r_stow, bm.mass
    ei_table, ei_boom = bm.ei_table, bm.ei_boom
    ea = params[P_EA]
    l0 = params[P_L0]
    lref = params[P_EI_REF]
    k_c = params[P_K_CONTACT]
    contact = flags[F_CONTACT] != 0
    nb, n = pos.shape[0], pos.shape[1]
    kin = 0.5 * inertia_total * omega * omega
    ang = inertia_total * omega
    e_ax = 0.0
    e_b = 0.0
    e_c = 0.0
    max_strain = 0.0
    for b in range(nb):
        fs = free_start[b]
        c = fs - 1
        e_b0 = e_b
        for i in range(fs, n):
            vx = vel[b, i, 0]
            vy = vel[b, i, 1]
            kin += 0.5 * mass[i] * (vx * vx + vy * vy)
            ang += mass[i] * (pos[b, i, 0] * vy - pos[b, i, 1] * vx)
            if contact:
                pen = r_stow[b, i] - math.sqrt(pos[b, i, 0] ** 2 + pos[b, i, 1] ** 2)
                if pen > 0.0:
                    e_c += contact_energy(k_c, params[P_CONTACT_DELTA], pen)
        for j in range(max(c, 0), n - 1):
            ex = pos[b, j + 1, 0] - pos[b, j, 0]
            ey = pos[b, j + 1, 1] - pos[b, j, 1]
            s = axial_strain(math.sqrt(ex * ex + ey * ey), l0)
            e_ax += axial_energy(ea, l0, s)
            if abs(s) > max_strain:
                max_strain = abs(s)
        for i in range(1, n - 1):
            ax = pos[b, i, 0] - pos[b, i - 1, 0]
            ay = pos[b, i, 1] - pos[b, i - 1, 1]
            bx = pos[b, i + 1, 0] - pos[b, i, 0]
            by = pos[b, i + 1, 1] - pos[b, i, 1]
            if i != c:
                phi = signed_angle(ax * by - ay * bx, ax * bx + ay * by)
                e_b += hinge_energy(ei_table, phi, l0, lref)
            else:
                dx = cos_t * clamp_dir[b, c, 0] - sin_t * clamp_dir[b, c, 1]
                dy = sin_t * clamp_dir[b, c, 0] + cos_t * clamp_dir[b, c, 1]
                phi_fixed = signed_angle(ax * dy - ay * dx, ax * dx + ay * dy)
                phi_free = signed_angle(dx * by - dy * bx, dx * bx + dy * by)
                e_b += hinge_energy(ei_table, phi_fixed, 0.5 * l0, lref)
                e_b += hinge_energy(ei_table, phi_free, 0.5 * l0, lref)
        if c == 0 and fs < n:
            dx = cos_t * clamp_dir[b, 0, 0] - sin_t * clamp_dir[b, 0, 1]
            dy = sin_t * clamp_dir[b, 0, 0] + cos_t * clamp_dir[b, 0, 1]
            bx = pos[b, 1, 0] - pos[b, 0, 0]
            by = pos[b, 1, 1] - pos[b, 0, 1]
            phi_free = signed_angle(dx * by - dy * bx, dx * bx + dy * by)
            e_b += hinge_energy(ei_table, phi_free, 0.5 * l0, lref)
        e_b = e_b0 + ei_boom[b] * (e_b - e_b0)
    out[E_KINETIC] = kin
    out[E_AXIAL] = e_ax
    out[E_BENDING] = e_b
    out[E_CONTACT] = e_c
    out[E_ANGULAR_MOMENTUM] = ang
    out[E_MAX_STRAIN] = max_strain
