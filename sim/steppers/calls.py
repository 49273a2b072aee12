"""How a stepper calls its kernel: the arrays of a run's state (``StepState``, owned by the Simulator and updated
in place), one stretch of steps between events (``Segment``), and one function per kernel that runs a segment of
a model on a state. A stepper's spec names its call; the Simulator never chooses a kernel itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import batch
from ..kernels.lanes import verlet_lanes_run
from ..kernels.verlet import verlet_run
from ..model.assemble import Model

Outcome = tuple[int, int, int]  # (status, steps done, samples written)


@dataclass(frozen=True)
class StepState:
    """The arrays a kernel advances in place: positions m, velocities m/s (n_booms, n_particles, 2), first free
    particle per boom, hub state (layout H_*), carried forces N, unit chords and inverse lengths (scratch),
    diagnostics (layout D_*), constraint scratch, membrane tuple (layout M_*) and its diagnostics, contact state
    (layout C_*)."""

    pos: np.ndarray
    vel: np.ndarray
    free_start: np.ndarray
    hub: np.ndarray
    F: np.ndarray
    u: np.ndarray
    ln: np.ndarray
    diag: np.ndarray
    W: np.ndarray
    bvec: np.ndarray
    mem: tuple
    mdiag: np.ndarray
    con: tuple


@dataclass(frozen=True)
class Segment:
    """n_steps of dt (s) from global step k0, sampled every stride steps into out_* (time s, hub angle/rate/accel,
    tips m, energy columns); e_ref is the guard's energy budget (J); fresh: recompute the carried forces."""

    dt: float
    n_steps: int
    stride: int
    k0: int
    e_ref: float
    fresh: bool
    out_t: np.ndarray
    out_hub: np.ndarray
    out_tip: np.ndarray
    out_e: np.ndarray


def call_verlet(m: Model, s: StepState, seg: Segment) -> Outcome:
    """kernels/verlet.verlet_run: every term, scalar layout (RATTLE when the model is inextensible)."""
    return verlet_run(s.pos, s.vel, m.stowed, m.clamp_dir, m.r_stow, m.mass, s.free_start, s.hub, m.params, m.flags,
                      m.ei_table, m.ei_boom, m.tip_force, seg.dt, seg.n_steps, seg.stride, seg.k0, seg.e_ref,
                      seg.fresh, s.F, s.u, s.ln, s.diag, s.W, s.bvec, s.mem, s.mdiag, s.con, seg.out_t, seg.out_hub,
                      seg.out_tip, seg.out_e)


def call_lanes(m: Model, s: StepState, seg: Segment) -> Outcome:
    """kernels/lanes.verlet_lanes_run: booms and hub, the booms as SIMD lanes; inside ``batch.KernelBatch.map``
    the segment runs batched with the other tasks' segments."""
    args = dict(pos=s.pos, vel=s.vel, stow=m.stowed, clamp_dir=m.clamp_dir, r_stow=m.r_stow, mass=m.mass,
                free_start=s.free_start, hub=s.hub, params=m.params, flags=m.flags, ei_table=m.ei_table,
                ei_boom=m.ei_boom, tip_force=m.tip_force, dt=seg.dt, n_steps=seg.n_steps, stride=seg.stride,
                k0=seg.k0, e_ref=seg.e_ref, fresh=seg.fresh, F=s.F, diag=s.diag, out_t=seg.out_t,
                out_hub=seg.out_hub, out_tip=seg.out_tip, out_e=seg.out_e)
    shared = batch.current()
    return shared.run(args) if shared is not None else verlet_lanes_run(**args)
