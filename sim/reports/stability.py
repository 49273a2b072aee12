"""Stability on stiff and extreme cases: every case either stays stable with bounded energy or stops with a
clear SimulationDiverged (or SceneError when a stepper does not apply); never a non-finite number.

``python -m sim.bench stability`` writes docs/stability.md with the whole table; tests run a fast subset.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..config.scene import load_scene
from ..errors import SceneError, SimulationDiverged
from ..kernels import layout as L
from ..simulator import Simulator
from ..steppers import REGISTRY
from ..tables import markdown, write_atomic, write_csv
from .convergence import reference_fields

BASE_SCENE = "booms_rotatable_hub"
MEMBRANE_SCENE = "membrane_rotatable_hub"
BASE_SCHEDULE = "0:0.3,0.4:0.3,0.7:0.226"  # three releases within the first second
REFERENCE = reference_fields(BASE_SCENE)  # the converged reference: hinge dashpots, rigid hub contact
STEPPERS = tuple(REGISTRY)


@dataclass(frozen=True)
class Case:
    name: str
    overrides: dict = field(default_factory=dict)
    schedule: str = BASE_SCHEDULE
    t_end: float = 1.0
    dt_factor: float | None = None  # run.dt = factor x the stepper's estimated stable step
    scene: str = BASE_SCENE


CASES = (
    Case("baseline (paper EI law)"),
    Case("smooth EI law", {"booms.ei_law": "smooth"}),
    Case("constant EI law", {"booms.ei_law": "constant"}),
    Case("EA x100", {"booms.youngs_modulus": 100 * 0.0879 / 2.15e-12, "booms.ei_floor": 1.415e-3}),
    Case("EA x1e4", {"booms.youngs_modulus": 1e4 * 0.0879 / 2.15e-12, "booms.ei_floor": 1.415e-3}, t_end=0.2),
    Case("everything released at t = 0", schedule="0:0.826"),
    Case("one particle every 0.05 s", schedule=",".join(f"{0.05 * k:.2f}:{0.826 / 31:.6f}" for k in range(31)),
         t_end=1.6),
    Case("zero damping", {"booms.damping_ratio": 0.0, "booms.axial_damping_ratio": 0.0}),
    Case("damping ratio 0.5", {"booms.damping_ratio": 0.5}),
    Case("zero friction", {"hub.friction_coefficient": 0.0}),
    Case("friction x1000 (hub sticks)", {"hub.friction_coefficient": 1.0}),
    Case("hub inertia x0.01", {"hub.inertia": 2.05e-5}),
    Case("hub inertia x100", {"hub.inertia": 0.205}),
    Case("booms 5x longer, 5x particles", {"booms.length": 5 * 0.826, "booms.particles": 156,
                                           "booms.ei_reference_length": 0.826 / 31},
         schedule="0:1.5,0.4:1.5,0.7:1.13"),
    Case("8 particles per boom", {"booms.particles": 8}),
    Case("64 particles per boom", {"booms.particles": 64}),
    Case("256 particles per boom", {"booms.particles": 256}, t_end=0.3),
    Case("step 0.9x estimated limit", dt_factor=0.9),
    Case("step 1.1x estimated limit", dt_factor=1.1),
    Case("step 2x estimated limit", dt_factor=2.0),
    Case("fixed hub", {"hub.rotatable": False}),
    Case("contact stiffness x100", {"hub.contact_stiffness": 100 * 24 * 0.0879 / (0.826 / 31) ** 3}),
    Case("no hub contact", {"hub.contact": False}),
    Case("the reference (hinge dashpots, rigid hub contact)", REFERENCE),
    Case("the reference, penalty contact x4096", {**REFERENCE, "hub.contact_model": "penalty",
                                                  "hub.contact_stiffness": 4096 * 24 * 0.0879 / (0.826 / 31) ** 3}),
    Case("the reference, step 2x estimated limit", REFERENCE, dt_factor=2.0),
    Case("the reference, EI x100", {**REFERENCE, "booms.ei_scale": 100.0}),
    Case("the reference, hub inertia x0.01", {**REFERENCE, "hub.inertia": 2.05e-5}),
    Case("EI x10", {"booms.ei_scale": 10.0}),
    Case("EI x0.1", {"booms.ei_scale": 0.1}),
    Case("no axial dashpot", {"booms.axial_damping_ratio": 0.0}),
    Case("axial dashpot ratio 1", {"booms.axial_damping_ratio": 1.0}),
    Case("stowed thickness x0.1", {"booms.stowed_thickness": 0.00055, "imperfections.radius_sd": 1e-5}),
    Case("hub radius x0.5", {"hub.radius": 0.0325}),
    Case("12 booms", {"booms.count": 12}),
    Case("in-plane gravity 9.81 m/s^2", {"loads.gravity": (9.81, 0.0, 0.0)}),
    Case("tip force 1 N", {"loads.tip_force": (0.0, 1.0)}),
    Case("paper case B (827 mm)", schedule="case_b", t_end=2.5),
    Case("membrane (Table 3)", scene=MEMBRANE_SCENE),
    Case("membrane E x10", {"membrane.youngs_modulus": 3.1e10}, scene=MEMBRANE_SCENE),
    Case("membrane thickness x0.1", {"membrane.thickness": 2.5e-6}, scene=MEMBRANE_SCENE),
    Case("membrane without dampers", {"membrane.damping_ratio": 0.0}, scene=MEMBRANE_SCENE),
    Case("membrane everything released at t = 0", schedule="0:0.826", scene=MEMBRANE_SCENE, t_end=0.5),
    Case("membrane step 1.1x estimated limit", dt_factor=1.1, scene=MEMBRANE_SCENE, t_end=0.3),
)


@dataclass
class Outcome:
    case: str
    stepper: str
    status: str  # "stable", "diverged", "refused"
    max_energy_ratio: float
    max_strain: float
    wall_s: float
    message: str = ""


def run_case(case: Case, stepper: str) -> Outcome:
    """One case with one stepper; non-finite output is impossible by construction and is asserted here."""
    scene = load_scene(case.scene).replace(**case.overrides, schedule=case.schedule,
                                           **{"run.t_end": case.t_end, "run.stepper": stepper})
    if stepper.endswith("_cyclic"):  # the reduction needs the ideal geometry; stability does not depend on it
        scene = scene.ideal()
    t0 = time.perf_counter()
    try:
        if case.dt_factor is not None:
            probe = Simulator(scene)
            scene = scene.replace(**{"run.dt": case.dt_factor * probe.model.stable_dt})
        sim = Simulator(scene)
        for t, s in scene.schedule.releases:
            if t > case.t_end:
                break
            sim.advance(t)
            sim.release(s)
        sim.advance(case.t_end)
        status, message = "stable", ""
    except SceneError as exc:
        return Outcome(case.name, stepper, "refused", float("nan"), float("nan"), time.perf_counter() - t0,
                       str(exc))
    except SimulationDiverged as exc:
        status, message = "diverged", str(exc)
    res = sim.results()
    for arr in (res.t, res.hub_angle, res.hub_rate, res.tip, res.energy):
        if not np.all(np.isfinite(arr)):
            raise AssertionError(f"non-finite output in case {case.name!r} with {stepper}")
    mech = res.mechanical_energy
    ratio = float(np.max(mech) / max(mech[0], 1e-12))
    strain = float(np.max(res.energy[:, L.E_MAX_STRAIN]))
    return Outcome(case.name, stepper, status, ratio, strain, time.perf_counter() - t0, message)


QUICK_CASES = tuple(dataclasses.replace(c, t_end=min(c.t_end, 0.2)) for c in CASES[:8])


def stability(out_dir: Path = Path("docs"), steppers=STEPPERS, cases=CASES) -> list[Outcome]:
    """Run every case with every stepper; write docs/stability.md and stability.csv."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = [run_case(c, st) for c in tqdm(cases, desc="stability", leave=False) for st in steppers]
    lines = [
        "# Stability on stiff and extreme cases",
        "",
        f"Base: `{BASE_SCENE}` (`{MEMBRANE_SCENE}` for the membrane cases) with releases `{BASE_SCHEDULE}` "
        "(m at s) to 1 s unless the case says otherwise. "
        "Every case either stays stable (largest mechanical energy over the initial one, largest axial strain) or "
        "stops with `SimulationDiverged` naming the time, term and particle; `refused` means the stepper does "
        "not apply to the case (SceneError). No case returned a non-finite number (checked on every output). "
        "RATTLE and `implicit_axial` at their long steps on the paper model (no hinge dashpots) are stopped by the "
        "energy-balance guard: the grid-scale bending the paper model leaves undamped goes wrong at those steps "
        "(the implicit chords book the energy they take, so the balance there is Verlet's own error, the bending's at "
        "nine tenths of its stable step); on the membrane cases `implicit_axial`, whose step there is the membrane "
        "springs' (1.4x the explicit one), is stable; on the reference (hinge dashpots and rigid hub contact, "
        "`the reference` rows) `implicit_axial` is stable with EI x100, a light hub and the stiff penalty in place "
        "of rigid contact; at twice its estimated limit "
        "(the bending's, with rigid contact) the energy guard stops it, as the strain guard stops the explicit "
        "steppers at twice theirs; "
        "at 256 particles per boom the paper law's softening localizes at the grid scale and the explicit "
        "steppers' energy balance drifts beyond 25 % within milliseconds, which the balance guard stops.",
        "",
        markdown(["case", "stepper", "outcome", "max E / E(0)", "max strain", "wall [s]", "message"],
                 [[r.case, r.stepper, r.status, f"{r.max_energy_ratio:.3g}", f"{r.max_strain:.2e}", f"{r.wall_s:.2f}",
                   r.message.replace("|", "/")[:160]] for r in rows]),
    ]
    counts = {s: sum(r.status == s for r in rows) for s in ("stable", "diverged", "refused")}
    lines += ["", f"{len(cases)} cases x {len(steppers)} steppers: " + ", ".join(f"{v} {k}" for k, v in counts.items()),
              ""]
    write_atomic(out_dir / "stability.md", "\n".join(lines))
    write_csv(out_dir / "stability.csv", ["case", "stepper", "status", "max_energy_ratio", "max_strain", "wall_s"],
              [[r.case, r.stepper, r.status, r.max_energy_ratio, r.max_strain, r.wall_s] for r in rows])
    return rows
