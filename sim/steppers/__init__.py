"""Time steppers: the registry of what each one is, which kernel it calls and which terms that kernel carries;
``auto`` (steppers/auto.py) picks among them.

Every stepper is an explicit velocity Verlet kernel on a model built for it: ``kernels.verlet.verlet_run``
(``cyclic`` simulates one boom for all by six-fold symmetry, ``inextensible`` holds the chords at l0 by RATTLE
projections) or ``kernels.lanes.verlet_lanes_run``, the same scheme and term laws with the booms as SIMD lanes.
A stepper declares the terms (model.assemble.TERMS) its kernels implement (``apart``: two groups its two kernels
carry, one each, as ``implicit_axial`` runs rigid hub contact on the lanes and a membrane on the scalar loop);
``refuses`` names the first term a scene needs that the stepper does not carry (or the two it carries apart, or the
symmetry it lacks), and the Simulator refuses such a scene with a SceneError naming ``run.stepper``: a term missing
from a kernel is an error, never missing physics.
A new stepper is one spec here (its call in calls.py, and a name in config.scene.STEPPER_NAMES).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..config.scene import STEPPER_NAMES, Scene
from ..model.assemble import TERMS, scene_terms
from ..model.symmetry import cyclic_obstacle
from .calls import call_implicit, call_lanes, call_verlet

BOOM_TERMS = frozenset({"boom_axial", "boom_bending", "boom_root_clamp", "boom_axial_damping", "boom_lateral_damping",
                        "boom_bending_damping", "hub_contact", "hub_rotation", "bearing_friction", "gravity",
                        "tip_force"})
SOLVED_TERMS = BOOM_TERMS | {"hub_contact_constraint"}  # the lane kernel's and the constraint solver's: rigid contact
INEXTENSIBLE_TERMS = SOLVED_TERMS - {"boom_axial", "boom_axial_damping"} | {"boom_axial_constraint"}
MEMBRANE_TERMS = frozenset({"membrane_springs", "membrane_buckling", "membrane_damping", "membrane_ties",
                            "membrane_hub_contact", "membrane_boom_contact"})
SCALAR_TERMS = MEMBRANE_TERMS | {"boom_contact"}  # carried by the scalar loop (kernels/verlet.py) alone


@dataclass(frozen=True)
class StepperSpec:
    """One stepper: its name, what it is, the kernel call that runs it, the terms that kernel carries, and how
    its model is built."""

    name: str
    summary: str
    call: Callable
    terms: frozenset[str]
    cyclic: bool = False  # one boom stands for all by cyclic symmetry (hub inertia and friction / n)
    inextensible: bool = False  # chords held at l0 (RATTLE): no axial spring, ~14x longer stable steps
    implicit_axial: bool = False  # axial springs and dashpots solved implicitly per boom: E A kept, long steps
    apart: tuple[frozenset[str], frozenset[str]] | None = None  # terms its two kernels carry, one group each

    @property
    def solved_chords(self) -> bool:
        """The chords and hub contact are in the constraint solver (the long-step steppers)."""
        return self.inextensible or self.implicit_axial

    def missing(self, scene: Scene) -> str | None:
        """The first term the scene needs that this stepper does not carry, or None."""
        return next((t for t in scene_terms(scene, self.inextensible) if t not in self.terms), None)

    def clash(self, scene: Scene) -> tuple[str, str] | None:
        """Two terms the scene needs that this stepper carries on different kernels (``apart``), or None."""
        if self.apart is None:
            return None
        needed = scene_terms(scene, self.inextensible)
        one, other = ([t for t in needed if t in group] for group in self.apart)
        return (one[0], other[0]) if one and other else None

    def carries(self, scene: Scene) -> bool:
        """Every term the scene needs, on one of this stepper's kernels."""
        return self.missing(scene) is None and self.clash(scene) is None

    def refuses(self, scene: Scene) -> str | None:
        """Why this stepper cannot run ``scene`` (the stepper to use instead, the term or symmetry that stands in
        the way), or None when it can."""
        if self.cyclic and (why := cyclic_obstacle(scene)):
            return f"a stepper without cyclic reduction: {why}"
        if term := self.missing(scene):
            return (f"a stepper that carries the term {term!r} (on by {TERMS[term]}), which '{self.name}' does not: "
                    + _instead(scene, "no stepper carries it yet (leave it out)"))
        if pair := self.clash(scene):
            one, other = pair
            return (f"a stepper that carries the term {one!r} (on by {TERMS[one]}) together with {other!r} (on by "
                    f"{TERMS[other]}): '{self.name}' runs the first on its lane kernel and the second on the scalar "
                    "loop: " + _instead(scene, "no stepper carries both yet (leave one out)"))
        return None


def _instead(scene: Scene, none: str) -> str:
    """The stepper to name instead (the first full one that carries the scene, explicit first), or ``none``."""
    name = next((s.name for s in sorted(SPECS, key=lambda s: s.solved_chords) if not s.cyclic and s.carries(scene)),
                None)
    return f"e.g. '{name}'" if name else none


SPECS = (
    StepperSpec("verlet", "explicit velocity Verlet on every boom (the reference)", call_verlet,
                BOOM_TERMS | MEMBRANE_TERMS | {"boom_contact"}),
    StepperSpec("verlet_lanes", "the same explicit Verlet on every boom, the booms as SIMD lanes (booms and hub "
                "only; rigid hub contact as well)", call_lanes, SOLVED_TERMS),
    StepperSpec("verlet_cyclic", "explicit velocity Verlet on one boom standing for all (ideal scenes only)",
                call_verlet, BOOM_TERMS, cyclic=True),
    StepperSpec("implicit_axial", "velocity Verlet on every boom with the axial springs and dashpots implicit "
                "(one tridiagonal solve along each boom): the axial mode leaves the step. Booms and hub run on the "
                "SIMD lanes, where rigid hub contact is carried (a step that meets the hub runs as explicit "
                "sub-steps); a membrane or boom contact on the scalar loop, with the penalty hub contact",
                call_implicit, SOLVED_TERMS | SCALAR_TERMS, implicit_axial=True,
                apart=(frozenset({"hub_contact_constraint"}), SCALAR_TERMS)),
    StepperSpec("rattle", "velocity Verlet with inextensible chords (RATTLE) on every boom", call_verlet,
                INEXTENSIBLE_TERMS | {"boom_contact"}, inextensible=True),
    StepperSpec("rattle_cyclic", "RATTLE on one boom standing for all (ideal scenes only)", call_verlet,
                INEXTENSIBLE_TERMS, cyclic=True, inextensible=True),
)
REGISTRY = {s.name: s for s in SPECS}
NAMES = ("auto", *REGISTRY)  # what run.stepper accepts
if NAMES != STEPPER_NAMES:
    raise RuntimeError(f"config.scene.STEPPER_NAMES {STEPPER_NAMES} must list 'auto' and the registered steppers "
                       f"{NAMES}")


def get(name: str) -> StepperSpec:
    """The spec of a stepper by name (not ``auto``: resolve it first with steppers.auto.resolve_stepper)."""
    return REGISTRY[name]
