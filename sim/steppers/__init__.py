"""Time steppers: the registry of what each one is and which scenes it can run; ``auto`` (steppers/auto.py)
picks among them.

Every stepper is an explicit velocity Verlet kernel on a model built for it: ``kernels.verlet.verlet_run``
(``cyclic`` simulates one boom for all by six-fold symmetry, ``inextensible`` holds the chords at l0 by RATTLE
projections) or, with ``lanes``, ``kernels.lanes.verlet_lanes_run``: the same scheme and forces with the
booms as SIMD lanes, for scenes of booms and hub alone.
A new stepper is one spec here (and, if it needs a new kernel, that kernel); ``applies`` says in words why a
scene cannot run with it, and the Simulator refuses such a scene with a SceneError naming ``run.stepper``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..config.scene import Scene


def cyclic_obstacle(scene: Scene) -> str | None:
    """Why the scene is not n-fold cyclically symmetric (None when it is): every boom must be a rotated copy
    of boom 0 under the same loads and releases."""
    if scene.booms.count < 2:
        return "booms.count = 1 has no symmetry to use"
    if scene.membrane is not None:
        return "the membrane couples neighbouring booms (the reduction simulates one bare boom)"
    if not scene.imperfections.ideal:
        return "imperfections differ from boom to boom (use the ideal scene, or a full stepper)"
    if scene.contact.booms:
        return "contact.booms couples neighbouring booms (the reduction simulates one boom alone)"
    g = scene.loads.gravity
    if g[0] != 0.0 or g[1] != 0.0:
        return f"in-plane gravity loads.gravity = {g} breaks the symmetry"
    return None


@dataclass(frozen=True)
class StepperSpec:
    """One stepper: its name, what it is, and how its model is built."""

    name: str
    summary: str
    cyclic: bool = False  # one boom stands for all by cyclic symmetry (hub inertia and friction / n)
    inextensible: bool = False  # chords held at l0 (RATTLE): no axial spring, ~14x longer stable steps
    lanes: bool = False  # kernels/lanes.py: booms as SIMD lanes; booms and hub only

    def applies(self, scene: Scene) -> str | None:
        """Why this stepper cannot run ``scene``, or None when it can."""
        if self.cyclic and (why := cyclic_obstacle(scene)):
            return f"a stepper without cyclic reduction: {why}"
        if self.lanes and scene.membrane is not None:
            return "'verlet' for a scene with a membrane (the lane kernel carries booms and hub only)"
        if self.lanes and scene.contact.booms:
            return "'verlet' with contact.booms (the lane kernel has no boom-boom contact)"
        if self.inextensible and scene.membrane is not None:
            return "'verlet' or 'auto' for a scene with a membrane (the constrained steppers carry booms only)"
        return None


SPECS = (
    StepperSpec("verlet", "explicit velocity Verlet on every boom (the reference)"),
    StepperSpec("verlet_lanes", "the same explicit Verlet on every boom, the booms as SIMD lanes (booms and hub "
                "only)", lanes=True),
    StepperSpec("verlet_cyclic", "explicit velocity Verlet on one boom standing for all (ideal scenes only)",
                cyclic=True),
    StepperSpec("rattle", "velocity Verlet with inextensible chords (RATTLE) on every boom", inextensible=True),
    StepperSpec("rattle_cyclic", "RATTLE on one boom standing for all (ideal scenes only)", cyclic=True,
                inextensible=True),
)
REGISTRY = {s.name: s for s in SPECS}
NAMES = ("auto", *REGISTRY)  # what run.stepper accepts


def get(name: str) -> StepperSpec:
    """The spec of a stepper by name (not ``auto``: resolve it first with steppers.auto.resolve_stepper)."""
    return REGISTRY[name]
