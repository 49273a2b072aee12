"""The kernels' arguments as a few named structures (namedtuples, which numba passes as structs of arrays at no
cost): a new array is added to one of these and to where it is built, not to every kernel's argument list.

``BoomArrays``: a model's constant arrays (model/assemble.py builds them): stowed positions m, clamp directions,
stowed radii m, masses kg, the parameter and flag vectors (layout P_*, F_*), the EI branch table, per-boom EI
scales, tip forces N. ``BoomState``: what a run advances in place: positions m, velocities m/s, first free particle
per boom, hub state (layout H_*), carried forces N, diagnostics (layout D_*). ``Scratch``: the scalar loop's work
arrays (unit chords, inverse lengths, constraint rows and right-hand side). ``Stretch``: one kernel call's steps
(dt s, steps, sample stride, global first step, the guard's energy budget J, whether the carried forces are
stale). ``Samples``: where a call writes its samples (time s, hub angle/rate/accel, tips m, energy columns).
"""

from __future__ import annotations

from collections import namedtuple

BoomArrays = namedtuple("BoomArrays", ["stow", "clamp_dir", "r_stow", "mass", "params", "flags", "ei_table",
                                       "ei_boom", "tip_force"])
BoomState = namedtuple("BoomState", ["pos", "vel", "free_start", "hub", "F", "diag"])
Scratch = namedtuple("Scratch", ["u", "ln", "W", "bvec"])
Stretch = namedtuple("Stretch", ["dt", "n_steps", "stride", "k0", "e_ref", "fresh"])
Samples = namedtuple("Samples", ["t", "hub", "tip", "e"])
