"""The ledgers and the guard, written once for every stepper's loop: the mechanical energy of a sample, the
check for non-finite state, the energy-overrun guard, and the sample record (time, hub, tips, energy columns).
"""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .layout import (
    D_FAIL_BOOM,
    D_FAIL_ITEM,
    DIVERGED_ENERGY,
    DIVERGED_NONFINITE,
    E_DISSIPATED,
    E_EXTERNAL,
    MECHANICAL,
    N_ENERGY,
    OK,
    P_ENERGY_LIMIT,
)


@kernel(inline=True)
def mechanical_sum(e):
    """Kinetic plus stored energy of one energy row (layout.MECHANICAL columns), J."""
    s = 0.0
    for j in MECHANICAL:
        s += e[j]
    return s


@kernel(strict=True)
def first_nonfinite(pos, vel, free_start):
    """(boom, particle) of the first free particle with a non-finite position or velocity, (-1, -1) if none."""
    nb, n = pos.shape[0], pos.shape[1]
    for b in range(nb):
        for i in range(free_start[b], n):
            if not (np.isfinite(pos[b, i, 0]) and np.isfinite(pos[b, i, 1])
                    and np.isfinite(vel[b, i, 0]) and np.isfinite(vel[b, i, 1])):
                return b, i
    return -1, -1


@kernel(strict=True)
def nonfinite_status(pos, vel, free_start, omega, node, diag):
    """DIVERGED_NONFINITE naming the boom and particle in diag (boom -1 and the node: membrane node ``node`` >= 0)
    when the state is not finite, else OK."""
    bb, ii = first_nonfinite(pos, vel, free_start)
    if bb < 0 and node < 0 and np.isfinite(omega):
        return OK
    diag[D_FAIL_BOOM] = max(bb, 0) if node < 0 else -1
    diag[D_FAIL_ITEM] = max(ii, 0) if node < 0 else node
    return DIVERGED_NONFINITE


@kernel(strict=True)
def flag_fastest(vel, free_start, diag):
    """Name the fastest free particle in diag (D_FAIL_BOOM, D_FAIL_ITEM): where an energy overrun points."""
    vmax = -1.0
    for b in range(vel.shape[0]):
        for i in range(free_start[b], vel.shape[1]):
            v2 = vel[b, i, 0] ** 2 + vel[b, i, 1] ** 2
            if v2 > vmax:
                vmax = v2
                diag[D_FAIL_BOOM] = b
                diag[D_FAIL_ITEM] = i


@kernel(strict=True)
def write_sample(k, t, theta, omega, accel, pos, energies, out_t, out_hub, out_tip, out_e):
    """Sample k: time s, hub angle rad, rate rad/s, acceleration rad/s^2, tip positions m, energy columns."""
    n = pos.shape[1]
    out_t[k] = t
    out_hub[k, 0] = theta
    out_hub[k, 1] = omega
    out_hub[k, 2] = accel
    for b in range(pos.shape[0]):
        out_tip[k, b, 0] = pos[b, n - 1, 0]
        out_tip[k, b, 1] = pos[b, n - 1, 1]
    for j in range(N_ENERGY):
        out_e[k, j] = energies[j]


@kernel(strict=True)
def close_sample(k, t, theta, omega, accel, pos, vel, free_start, energies, w_diss, w_ext, e_ref, params, diag,
                 out_t, out_hub, out_tip, out_e):
    """Book the dissipated and external work (J) into a sample's energies, apply the energy guard (mechanical
    energy beyond P_ENERGY_LIMIT x its budget e_ref + external work: DIVERGED_ENERGY, the fastest particle named)
    and write sample k; returns the status."""
    energies[E_DISSIPATED] = w_diss
    energies[E_EXTERNAL] = w_ext
    if mechanical_sum(energies) > params[P_ENERGY_LIMIT] * (e_ref + max(w_ext, 0.0)) + 1e-12:
        flag_fastest(vel, free_start, diag)
        return DIVERGED_ENERGY
    write_sample(k, t, theta, omega, accel, pos, energies, out_t, out_hub, out_tip, out_e)
    return OK
