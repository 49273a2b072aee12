"""How a stepper calls its kernel: the arrays a run advances (``StepState``, owned by the Simulator and updated in
place), and one function per kernel that runs a stretch of steps of a model on a state, writing its samples. A
stepper's spec names its call; the Simulator never chooses a kernel itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import batch
from ..kernels.lanes import verlet_lanes_run
from ..kernels.structs import BoomState, Samples, Scratch, Stretch
from ..kernels.verlet import verlet_run
from ..model.assemble import Model

Outcome = tuple[int, int, int]  # (status, steps done, samples written)


@dataclass(frozen=True)
class StepState:
    """What a kernel advances in place: the booms and hub (kernels/structs.BoomState), the scalar loop's scratch,
    the membrane tuple (layout M_*) and its diagnostics, the contact state (layout C_*)."""

    boom: BoomState
    scratch: Scratch
    mem: tuple
    mdiag: np.ndarray
    con: tuple


def call_verlet(m: Model, s: StepState, run: Stretch, out: Samples) -> Outcome:
    """kernels/verlet.verlet_run: every term, scalar layout (RATTLE when the model is inextensible)."""
    return verlet_run(m.arrays, s.boom, s.scratch, s.mem, s.mdiag, s.con, run, out)


def call_lanes(m: Model, s: StepState, run: Stretch, out: Samples) -> Outcome:
    """kernels/lanes.verlet_lanes_run: booms and hub, the booms as SIMD lanes; inside ``batch.KernelBatch.map``
    the stretch runs batched with the other tasks' stretches."""
    args = (m.arrays, s.boom, run, out)
    shared = batch.current()
    return shared.run(args) if shared is not None else verlet_lanes_run(*args)
