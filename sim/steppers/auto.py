"""What ``stepper = "auto"`` runs.

Without ``run.tolerance``: the explicit velocity Verlet on every boom, as ``verlet_lanes`` (the booms as SIMD lanes,
2.6x faster on the paper scene in docs/speed.md) where it applies (booms and hub alone, with either hub contact
model), else ``verlet``, the reference. The long step (``implicit_axial``) where it was shown unbiased and stable:
booms and hub with rigid hub contact and hinge dashpots (the converged reference's model: on 32 draws its per-step
means of cases A-C and the best schedule's gain over case C lie within 2 SE of the explicit stepper at half its step,
docs/long_step.md; without the dashpots the guard stops it, docs/stability.md), and only while its step is at least
LONG_STEP_MIN_RATIO times the explicit one (a stiffer bending law shortens it, and each of its steps costs about four
explicit ones).
The two explicit ones are one scheme with the same forces; they differ in the order of floating-point sums only, and
their ensembles agree within the sampling error (docs/ensemble_bias.md). Never the cyclic reduction: it is exact
only on the six-fold symmetric solution, which is unstable after the first release, and on ensembles its later-step
peaks are biased high by far more than their sampling error (docs/ensemble_bias.md). The cyclic steppers stay
available by name for what they are exact for.

With ``run.tolerance`` (accepted relative error of the peak |hub rate| of the first release step, the measure the
environment's reward uses; with a fixed hub, of the peak tip radius): the fastest applicable stepper whose error on
this scene meets it. The error of each candidate is measured, not assumed: the scene is run to the second release
(at most 1 s) with the candidate and with the reference at a quarter of its step, and the first step's peaks are
compared. Candidates from the fastest: RATTLE (inextensible booms, ~14x longer steps; not with a membrane), the
implicit axial springs (``implicit_axial``), then explicit Verlet (``verlet_lanes``, then ``verlet``), all on every
boom. Runs that trip a guard do not qualify. When none meets the tolerance, a SceneError names the smallest error
measured: with the measured bending laws (eq. 7) the trajectories are ill-conditioned and the errors of all steppers
have a floor of a few per cent (docs/work_precision.md). Results are cached per scene.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from ..config.scene import Scene
from ..errors import SceneError, SimulationDiverged
from ..model.assemble import build_model
from . import REGISTRY

Run = Callable[[Scene], object]  # runs a scene to its t_end and returns its Results (sim.simulate)

QUARTER = 0.25  # the reference runs at a quarter of the candidate's cfl
HORIZON = 1.0  # s: calibration ends at the second release or here


REFERENCE = "verlet"  # with rigid hub contact, which verlet does not carry: the same scheme on the lanes
REFERENCE_RIGID = "verlet_lanes"
DEFAULT = ("verlet_lanes", "verlet", "implicit_axial")  # without run.tolerance: the first that applies
LONG_STEP = "implicit_axial"
LONG_STEP_MIN_RATIO = 4.0  # its step over the explicit one, below which it is not faster (docs/stability.md, EI x100)
# never a cyclic stepper: its ensembles are biased
FASTEST_FIRST = ("rattle", "implicit_axial", "verlet_lanes", "verlet")


def long_step_applies(scene: Scene) -> bool:
    """Whether ``auto`` takes the long step for the scene (module docstring)."""
    if scene.hub.contact_model != "rigid" or scene.booms.bending_damping_time <= 0.0:
        return False
    if REGISTRY[LONG_STEP].refuses(scene) is not None or REGISTRY["verlet_lanes"].refuses(scene) is not None:
        return False
    long_dt = build_model(scene, implicit_axial=True).stable_dt
    return long_dt >= LONG_STEP_MIN_RATIO * build_model(scene).stable_dt


def candidates(scene: Scene) -> list[str]:
    """Steppers ``auto`` may pick for the scene, fastest first."""
    return [name for name in FASTEST_FIRST if REGISTRY[name].refuses(scene) is None]


def _calibration_scene(scene: Scene) -> tuple[Scene, float]:
    rel = scene.schedule.releases
    t_end = min(HORIZON, rel[1][0] if len(rel) > 1 else HORIZON, scene.run.t_end)
    return scene.replace(**{"run.t_end": t_end, "run.tolerance": None, "run.snapshot_times": ()}), t_end


def _first_peak(scene: Scene, stepper: str, cfl: float, run: Run) -> float | None:
    """Peak |hub rate| (rad/s) of the first release step, or with a fixed hub the peak mean tip radius (m)."""
    try:
        res = run(scene.replace(**{"run.stepper": stepper, "run.cfl": cfl}))
    except (SimulationDiverged, SceneError):
        return None
    if not scene.hub.rotatable:
        return float(res.tip_radius.mean(axis=1).max())
    peaks = res.step_peaks()
    return float(peaks[0]) if len(peaks) else float(abs(res.hub_rate).max())


_MEASURED: dict[str, tuple[tuple[str, float], ...]] = {}  # scene (without its name) -> errors


def _measure(scene: Scene, run: Run) -> tuple[tuple[str, float], ...]:
    base, _ = _calibration_scene(scene)
    reference = REFERENCE if REGISTRY[REFERENCE].refuses(scene) is None else REFERENCE_RIGID
    ref = _first_peak(base, reference, QUARTER * scene.run.cfl, run)
    if ref is None or ref <= 0.0:
        raise SceneError("run.tolerance", scene.run.tolerance,
                         "None for this scene: its reference run has no peak to compare (nothing moves)")
    out = []
    for stepper in candidates(scene):
        peak = _first_peak(base, stepper, scene.run.cfl, run)
        out.append((stepper, float("inf") if peak is None else abs(peak - ref) / ref))
    return tuple(out)


def measured_errors(scene: Scene, run: Run) -> list[tuple[str, float]]:
    """(stepper, relative error of the first release step's peak |hub rate|) for every candidate, fastest first
    (inf: the candidate tripped a guard), measured with ``run`` (sim.simulate). Measured once per scene (its
    name and description aside)."""
    key = repr(dataclasses.replace(scene, name="key", description=""))
    if key not in _MEASURED:
        _MEASURED[key] = _measure(scene, run)
    return list(_MEASURED[key])


def resolve_stepper(scene: Scene, run: Run | None = None) -> str:
    """The stepper a scene runs with (module docstring); ``run`` (sim.simulate) is needed to measure the
    candidates when the scene asks for ``run.tolerance``."""
    if scene.run.stepper != "auto":
        return scene.run.stepper
    if scene.run.tolerance is None:
        if long_step_applies(scene):
            return LONG_STEP
        name = next((name for name in DEFAULT if REGISTRY[name].refuses(scene) is None), None)
        if name is None:
            raise SceneError("run.stepper", "auto", REGISTRY[REFERENCE].refuses(scene))
        return name
    if run is None:
        raise ValueError("resolve_stepper needs run=sim.simulate to measure the steppers for run.tolerance")
    errors = measured_errors(scene, run)
    for stepper, err in errors:
        if err <= scene.run.tolerance:
            return stepper
    best = min(err for _, err in errors)
    raise SceneError("run.tolerance", scene.run.tolerance,
                     f">= {best:.3g}, the smallest error of any stepper on this scene's first release step "
                     f"({', '.join(f'{s} {e:.3g}' for s, e in errors)}; docs/ensemble_bias.md explains the floor)")
