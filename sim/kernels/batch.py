"""Many boom-hub simulators advanced in one kernel call: ``verlet_lanes_batch`` runs ``lanes.verlet_lanes_run``
on replica r of arrays stacked along a leading replica axis, each with its own step count, start step and step.

Every replica is the same compiled function on the same argument types as a simulator's own call, so a replica
advanced in a batch follows the trajectory it follows alone, bit for bit; the batch saves the per-call overhead
and lets one thread carry many replicas (sim/batch.py gives each core one such call).
"""

from __future__ import annotations

from .jit import kernel
from .lanes import verlet_lanes_run


@kernel
def verlet_lanes_batch(pos, vel, stow, clamp_dir, r_stow, mass, free_start, hub, params, flags, ei_table, ei_boom,
                       tip_force, dt, n_steps, stride, k0, e_ref, fresh, F, diag, out_t, out_hub, out_tip, out_e,
                       result):
    """verlet_lanes_run on every replica r: the arrays of its arguments with a leading replica axis (pos[r] is
    replica r's positions), the scalars as arrays (dt[r] s, n_steps[r], stride[r], k0[r], e_ref[r] J,
    fresh[r]); out_*[r] hold at least n_steps[r] // stride[r] + 1 samples. result[r] receives (status, steps
    done, samples written)."""
    for r in range(pos.shape[0]):
        status, done, k = verlet_lanes_run(
            pos[r], vel[r], stow[r], clamp_dir[r], r_stow[r], mass[r], free_start[r], hub[r], params[r], flags[r],
            ei_table[r], ei_boom[r], tip_force[r], dt[r], n_steps[r], stride[r], k0[r], e_ref[r], fresh[r], F[r],
            diag[r], out_t[r], out_hub[r], out_tip[r], out_e[r])
        result[r, 0] = status
        result[r, 1] = done
        result[r, 2] = k
