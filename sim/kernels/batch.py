"""Many boom-hub simulators advanced in one kernel call: ``verlet_lanes_batch`` runs ``lanes.verlet_lanes_run`` on
every item of a typed list of (BoomArrays, BoomState, Scratch, Stretch, Samples), each simulator's own arrays, in place.

Every item is the same compiled function on the same argument types as a simulator's own call, so a simulator
advanced in a batch follows the trajectory it follows alone, bit for bit; the batch saves the per-call overhead
and lets one thread carry many simulators (sim/batch.py gives each core one such call).
"""

from __future__ import annotations

from .jit import kernel
from .lanes import verlet_lanes_run


@kernel
def verlet_lanes_batch(items, result):
    """verlet_lanes_run on every item r = (model arrays, state, scratch, stretch, samples); result[r] receives
    (status, steps done, samples written)."""
    for r in range(len(items)):
        bm, state, scratch, run, out = items[r]
        status, done, k = verlet_lanes_run(bm, state, scratch, run, out)
        result[r, 0] = status
        result[r, 1] = done
        result[r, 2] = k
