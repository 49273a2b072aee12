"""How a stepper calls its kernel: the arrays a run advances (``StepState``, owned by the Simulator and updated in
place), and one function per kernel that runs a stretch of steps of a model on a state, writing its samples. A
stepper's spec names its call; the Simulator never chooses a kernel itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import batch
from ..errors import SceneError
from ..kernels import layout as L
from ..kernels.lanes import verlet_lanes_run
from ..kernels.membrane import place_membrane
from ..kernels.structs import BoomState, Samples, Scratch, Stretch
from ..kernels.verlet import place_fixed, verlet_run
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
    """kernels/verlet.verlet_run: every term, scalar layout (RATTLE when the model is inextensible). Implicit axial
    chords with rigid hub contact run on the lanes only (kernels/lanes.verlet_lanes_run takes a step that meets
    the hub as explicit sub-steps)."""
    flags = m.arrays.flags
    if flags[L.F_AXIAL_IMPLICIT] and flags[L.F_CONTACT_CONSTRAINT]:
        raise SceneError("run.stepper", "implicit_axial", "implicit axial chords with rigid hub contact run on the "
                         "lane kernel (kernels/lanes.py), not on the scalar loop")
    return verlet_run(m.arrays, s.boom, s.scratch, s.mem, s.mdiag, s.con, run, out)


def call_lanes(m: Model, s: StepState, run: Stretch, out: Samples) -> Outcome:
    """kernels/lanes.verlet_lanes_run: booms and hub, the booms as SIMD lanes; inside ``batch.KernelBatch.map``
    the stretch runs batched with the other tasks' stretches."""
    args = (m.arrays, s.boom, s.scratch, run, out)
    shared = batch.current()
    return shared.run(args) if shared is not None else verlet_lanes_run(*args)


def call_implicit(m: Model, s: StepState, run: Stretch, out: Samples) -> Outcome:
    """``implicit_axial``: booms and hub on the lanes (call_lanes); a model with a membrane or boom contact, which
    the lanes do not carry, on the scalar loop's compliant chords (call_verlet; penalty hub contact only, which
    the stepper's spec enforces)."""
    if m.membrane is not None or m.arrays.flags[L.F_BOOM_CONTACT]:
        return call_verlet(m, s, run, out)
    return call_lanes(m, s, run, out)


def place_riding(m: Model, s: StepState) -> tuple[float, float]:
    """Put the riding particles and membrane nodes where the hub carries them, R(theta) stowed with velocity
    omega z x r (between calls the kernels keep only the clamps up to date); returns (cos, sin) of the hub
    angle."""
    hub = s.boom.hub
    ct, st = math.cos(hub[L.H_ANGLE]), math.sin(hub[L.H_ANGLE])
    place_fixed(s.boom.pos, s.boom.vel, m.stowed, s.boom.free_start, ct, st, hub[L.H_RATE], False)
    if m.membrane is not None:
        place_membrane(s.mem, ct, st, hub[L.H_RATE])
    return ct, st
