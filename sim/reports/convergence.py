"""Convergence of the reference: do the ensemble statistics move when a numerical parameter is refined?

Every decision the project reports is a difference of ensemble means of per-step peak |hub rate|, so the
reference model is converged when refining any numerical parameter (mesh, hub contact penalty, axial stiffness,
axial dashpot, step) moves those means by less than their sampling error. ``python -m sim.bench convergence``
runs, for each parameter, ensembles of cases A-C and the best schedule on the same imperfection draws (common
random numbers) around the bundled scene, and writes convergence.md, convergence.csv and convergence.png: per-step
means with 95 % CIs, the paired difference of every variant to the reference, the best schedule's paired
difference to case C under each variant, the wall time of each ensemble, and the mechanism experiments
(``mechanisms``): the axial and bending spectra of the deployed boom, and what the axial dashpot dissipates.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config.scene import Scene, load_scene
from ..config.schedule import Schedule, parse_schedule
from ..ensembles import ensemble
from ..kernels import layout as L
from ..model.assemble import build_model
from ..stats import DETECTABLE_SE, Estimate, estimate, paired_difference
from ..tables import json_text, markdown, save_figure, write_atomic, write_csv
from .hinge_damping import BETA

CASES = ("case_a", "case_b", "case_c")
BEST = "examples/best_schedule.toml"  # the best open-loop schedule found (docs/results.md)
Z_ACCEPT = 2.0  # a refinement changes nothing when |paired difference| < 2 SE of that difference
MIN_ORDER = 0.5  # Richardson extrapolates only when each doubling shrinks the change by 2^0.5 or more


@dataclass(frozen=True)
class Variant:
    """One ensemble configuration: the reference with some scene fields changed."""

    parameter: str  # the numerical parameter this row refines ("reference" for the reference itself)
    factor: float  # its value relative to the reference's (1: the reference's value); the dashpot rows: the ratio
    label: str
    fields: tuple[tuple[str, object], ...] = ()
    schedules: tuple[str, ...] | None = None  # None: the study's
    replicas: int | None = None  # None: the study's
    own_rounding: bool = False  # run the schedules as given (rounded on this mesh), not on the reference's grid

    @property
    def overrides(self) -> dict:
        return dict(self.fields)


@dataclass(frozen=True)
class Settings:
    """What the report runs: scene, schedules, draws and the refinement factors of each parameter."""

    scene: str = "booms_rotatable_hub"
    cases: tuple[str, ...] = CASES
    best: str | None = BEST
    replicas: int = 32
    seed: int = 200
    t_end: float = 3.0
    particles: tuple[int, ...] = (16, 63, 125)  # 63 and 125: nested in 32 (62 and 124 elements), the same releases
    contact: tuple[float, ...] = (64.0, 4096.0)  # penalty contact, x the default: the former reference, the stiff side
    axial: tuple[float, ...] = (4.0,)
    step: tuple[float, ...] = (0.5,)
    dashpot: tuple[float, ...] = (0.0, 0.2)  # axial dashpot ratios at the chain's top axial mode (reference 0.1)
    heavy_particles: int = 125  # meshes at or above this run case C and the best schedule only, on heavy_replicas
    heavy_replicas: int = 8
    heavy_cfl: float = 0.45  # meshes at or above heavy_particles: at cfl 0.9 the energy guard stops rigid contact
    mechanism_replicas: int = 16  # the rows beyond the acceptance's (contact / 4, step, dashpot): case C only
    energy_draws: int = 3
    spectra_particles: tuple[int, ...] = (32, 64, 128)
    sweep_factors: tuple[float, ...] = (1.0, 4.0, 16.0, 64.0, 256.0, 1024.0, 4096.0)  # penalty x its default
    mesh_mechanism: tuple[int, int] = (63, 64)  # nested and not: the rounding of the releases, and the EI law
    long_step_cfl: tuple[float, ...] = (0.9,)  # implicit_axial at the reference mesh and each nested one


QUICK = Settings(cases=("case_c",), best="0:0.4,0.3:0.426", replicas=3, t_end=1.2, particles=(15,), contact=(64.0,),
                 axial=(4.0,), step=(), dashpot=(0.0,), heavy_particles=15, heavy_replicas=2, mechanism_replicas=2,
                 energy_draws=1, spectra_particles=(16, 32), sweep_factors=(1.0, 256.0), mesh_mechanism=(15, 16))


FORMER_CONTACT = 64.0  # the former reference's penalty, x the default 24 EI_max / l0^3: the bottom of a dip
STIFF_CONTACT = 4096.0  # the penalty on its stiff plateau, x the default: what rigid contact is the limit of
PAPER = "paper model"
LONG_STEP = "long step"
MECHANISMS = ("mechanism", "mesh mechanism", LONG_STEP)  # experiment rows: neither refinements nor panels


def default_contact(scene: Scene) -> float:
    """The scene's default hub contact penalty as built, N/m (24 EI_max / l0^3 at its mesh; 0 without contact),
    whichever contact model the scene runs."""
    plain = scene.replace(**{"hub.contact_stiffness": None, "hub.contact_model": "penalty"})
    return float(build_model(plain).params[L.P_K_CONTACT])


def penalty_fields(scene: Scene, factor: float) -> tuple[tuple[str, object], ...]:
    """The scene fields of penalty hub contact at ``factor`` x the scene's default penalty."""
    return ("hub.contact_model", "penalty"), ("hub.contact_stiffness", factor * default_contact(scene))


def reference_scene(scene: Scene | str, particles: int | None = None) -> Scene:
    """The reference of a boom scene: hinge dashpots (``booms.bending_damping_time`` = BETA, the grid-scale
    bending damped by a mesh-independent material constant, which takes the axial stiffness out of the answer)
    and rigid hub contact (``hub.contact_model = "rigid"``, the stiff limit of the penalty, which leaves no
    contact stiffness to converge), at ``particles`` per boom (default: the scene's), run by the explicit stepper
    (``verlet_lanes``: on this model ``auto`` would take the long step, which the reports measure against it).
    The same as ``--set booms.bending_damping_time=BETA --set hub.contact_model=rigid --stepper verlet_lanes``."""
    base = load_scene(scene)
    if particles is not None:
        base = base.replace(**{"booms.particles": particles})
    return base.replace(**reference_fields_of(base), **{"run.stepper": "verlet_lanes"})


def reference_fields_of(scene: Scene) -> dict:
    """The scene fields that make the reference of a boom scene (for ``Scene.replace`` or ``--set``)."""
    fields: dict = {"booms.bending_damping_time": BETA}
    if scene.hub.contact:
        fields["hub.contact_model"] = "rigid"
    return fields


def reference_fields(scene_name: str = "booms_rotatable_hub") -> dict:
    """The scene fields that make the reference of a bundled boom scene (for ``Scene.replace`` or ``--set``)."""
    return reference_fields_of(load_scene(scene_name))


def on_reference_grid(scene: Scene, schedule: str | Schedule) -> Schedule:
    """The schedule as the reference mesh applies it (Schedule.on_grid): the releases every nested mesh then
    applies exactly."""
    bm = scene.booms
    return parse_schedule(schedule).on_grid(bm.element_length, bm.particles - 1)


def reference_values(scene: Scene) -> dict[str, float]:
    """The numerical parameters of a scene as built: contact penalty N/m (0 with rigid contact), axial stiffening,
    cfl, particles, axial dashpot ratio."""
    model = build_model(scene)
    bm = scene.booms
    return {"contact_stiffness": float(model.params[L.P_K_CONTACT]), "axial_stiffening": bm.axial_stiffening,
            "cfl": scene.run.cfl, "particles": bm.particles, "axial_damping_ratio": bm.axial_damping_ratio,
            "bending_damping_time": bm.bending_damping_time}


def variants(scene: Scene, s: Settings) -> list[Variant]:
    """The reference (``scene``, already the reference) and every refinement of s around it, each as absolute
    scene fields. A mesh row is the reference rebuilt at that mesh; a hub-contact row replaces the rigid contact by
    the penalty at a factor of its default; the paper-model row is the bundled scene's own numerical parameters (no
    hinge dashpots, the default contact penalty)."""
    ref = reference_values(scene)
    heavy = (s.cases[-1],) + ((s.best,) if s.best else ())
    out = [Variant("reference", 1.0, "reference")]
    for n in s.particles:
        if n == ref["particles"]:
            continue
        nested = (n - 1) % (ref["particles"] - 1) == 0
        big = n >= s.heavy_particles
        out.append(Variant("mesh", n / ref["particles"], f"{n} particles" + ("" if nested else " (not nested)"),
                           (("booms.particles", n),) + ((("run.cfl", s.heavy_cfl),) if big else ()),
                           heavy if big else None, s.heavy_replicas if big else None))
    for f in s.contact:
        out.append(Variant("hub contact", f, f"penalty contact x{f:g}", penalty_fields(scene, f)))
    for f in s.axial:
        out.append(Variant("axial stiffness", f, f"EA x{f:g}",
                           (("booms.axial_stiffening", max(1.0, f * ref["axial_stiffening"])),),
                           None if f == 4.0 else heavy[:1], None if f == 4.0 else s.mechanism_replicas))
    for f in s.step:
        out.append(Variant("step", f, f"step x{f:g}", (("run.cfl", f * ref["cfl"]),), heavy[:1],
                           s.mechanism_replicas))
    for r in s.dashpot:
        out.append(Variant("axial dashpot", r, f"axial dashpot {r:g}", (("booms.axial_damping_ratio", r),),
                           heavy[:1], s.mechanism_replicas))
    plain = load_scene(s.scene)
    out.append(Variant("paper model", 1.0, PAPER,
                       (("hub.contact_model", plain.hub.contact_model),
                        ("hub.contact_stiffness", plain.hub.contact_stiffness),
                        ("booms.bending_damping_time", plain.booms.bending_damping_time))))
    return out


def mechanism_variants(scene: Scene, s: Settings) -> list[Variant]:
    """The experiments that decide the mechanisms, case C, mechanism_replicas draws: (1) the axial dashpot on
    (0.1) and off at EA x1 and x4, on the paper model (no hinge dashpots, default contact); (2) the mesh: the
    finer, not nested mesh with the releases rounded on its own grid (against the nested one, the rounding), and
    the constant EI law at the reference mesh and the nested one (a law without the softening of eq. 7)."""
    plain = load_scene(s.scene)
    paper = (("hub.contact_model", plain.hub.contact_model), ("hub.contact_stiffness", plain.hub.contact_stiffness),
             ("booms.bending_damping_time", 0.0))
    out = []
    for ratio in (0.1, 0.0):
        for f in (1.0, 4.0):
            out.append(Variant("mechanism", f, f"dashpot {ratio:g}, EA x{f:g}",
                               paper + (("booms.axial_stiffening", f), ("booms.axial_damping_ratio", ratio)),
                               (s.cases[-1],), s.mechanism_replicas))
    n_ref = scene.booms.particles
    nested, own = s.mesh_mechanism

    def mesh(n: int) -> tuple:
        return (("booms.particles", n),)

    out.append(Variant("mesh mechanism", own / n_ref, f"{own} particles, own rounding", mesh(own), (s.cases[-1],),
                       s.mechanism_replicas, own_rounding=True))
    for n in (n_ref, nested):
        out.append(Variant("mesh mechanism", n / n_ref, f"constant EI, {n} particles",
                           (("booms.ei_law", "constant"), *(mesh(n) if n != n_ref else ())), (s.cases[-1],),
                           s.mechanism_replicas))
    return out


def step_of(scene: Scene) -> float:
    """The step a scene runs with, s: its stepper's (cfl x that stepper's stable bound, or run.dt)."""
    from ..simulator import Simulator

    return Simulator(scene).dt


def nested_meshes(s: Settings, n_ref: int) -> tuple[int, ...]:
    """The reference mesh and the finer meshes of s nested in it (the same releases)."""
    return (n_ref,) + tuple(n for n in s.particles if n > n_ref and (n - 1) % (n_ref - 1) == 0)


def long_step_variants(scene: Scene, s: Settings) -> list[Variant]:
    """implicit_axial (rigid contact, its step bounded by the bending, which scales as l0^2) at each cfl of s on
    the reference mesh and each nested one: case C and the best schedule on the first mechanism_replicas draws
    (heavy_replicas from heavy_particles on, those of the mesh's explicit rows), beside the explicit rows of the
    same mesh (the error, and the cost, of the long step as the mesh refines)."""
    n_ref = scene.booms.particles
    heavy = (s.cases[-1],) + ((s.best,) if s.best else ())
    return [Variant(LONG_STEP, cfl, f"implicit_axial cfl {cfl:g}, {n} particles",
                    ((("booms.particles", n),) if n != n_ref else ()) + (("run.stepper", "implicit_axial"),
                                                                         ("run.cfl", cfl)),
                    heavy, s.heavy_replicas if n >= s.heavy_particles and n != n_ref else s.mechanism_replicas)
            for n in nested_meshes(s, n_ref) for cfl in s.long_step_cfl]


def code_digest() -> str:
    """A hash of the code an ensemble's numbers depend on (kernels, model, steppers, scene config, simulator and
    ensembles), so a report's cache of ensembles does not outlive a change to the physics or the integrator."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    paths = [p for d in ("kernels", "model", "steppers", "config") for p in sorted((root / d).rglob("*.py"))]
    for path in paths + [root / "simulator.py", root / "ensembles.py"]:
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


@dataclass
class Run:
    """Peaks (replicas, steps) rad/s of one variant and schedule, NaN rows for diverged replicas, and wall s."""

    peaks: np.ndarray
    wall: float


def run_variant(scene: Scene, v: Variant, schedule: str, replicas: int, seed: int, t_end: float,
                cache: Path | None, progress: bool) -> Run:
    """One ensemble of ``schedule`` on the reference's grid (on_reference_grid; as given when the variant says
    own_rounding), kept in ``cache`` (the file name hashes everything the numbers depend on, the code included), so
    an interrupted report resumes where it stopped."""
    sched = parse_schedule(schedule) if v.own_rounding else on_reference_grid(scene, schedule)
    key = hashlib.sha256(repr((v.fields, sched.releases, replicas, seed, t_end, repr(scene),
                               code_digest())).encode()).hexdigest()[:16]
    path = None if cache is None else Path(cache) / f"{key}.json"
    if path is not None and path.exists():
        got = json.loads(path.read_text())
        return Run(np.array(got["peaks"], dtype=float), got["wall"])
    ens = ensemble(scene, sched, replicas=replicas, seed=seed, t_end=t_end, progress=progress, **v.overrides)
    steps = max((len(r.step_peaks) for r in ens.ok), default=0)
    peaks = np.array([r.step_peaks if r.status == "ok" else np.full(steps, np.nan) for r in ens.runs])
    run = Run(peaks.reshape(replicas, steps), ens.wall_time)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, json_text({"peaks": run.peaks.tolist(), "wall": run.wall}))  # NaN as null
    return run


def _paired(a: np.ndarray, b: np.ndarray) -> Estimate:
    n = min(len(a), len(b))
    ok = np.isfinite(a[:n]) & np.isfinite(b[:n])
    return paired_difference(a[:n][ok], b[:n][ok])


def worst(peaks: np.ndarray) -> np.ndarray:
    """Worst-step peak of each replica (NaN for a diverged one)."""
    return np.where(np.isfinite(peaks).all(axis=1), np.nanmax(np.where(np.isfinite(peaks), peaks, -np.inf), axis=1),
                    np.nan)


@dataclass
class Study:
    """Every ensemble of the report: runs[(variant label, schedule)]."""

    settings: Settings
    scene: Scene
    variants: list[Variant]
    runs: dict[tuple[str, str], Run] = field(default_factory=dict)

    def schedules(self, v: Variant) -> tuple[str, ...]:
        s = self.settings
        return v.schedules or (s.cases + ((s.best,) if s.best else ()))

    def rows(self, base: str = "reference") -> list[dict]:
        """Per variant, case and step: the mean, the paired difference to the variant labelled ``base`` and the
        verdict (None for the base itself)."""
        out = []
        for v in self.variants:
            for case in self.settings.cases:
                if (v.label, case) not in self.runs:
                    continue
                got, ref = self.runs[(v.label, case)].peaks, self.runs[(base, case)].peaks
                for k in range(ref.shape[1]):
                    m = estimate(got[:, k])
                    d = _paired(got[:, k], ref[:, k]) if v.label != base else None
                    within = None if d is None else bool(abs(d.mean) < Z_ACCEPT * d.se)
                    out.append({"variant": v, "case": case, "step": k + 1, "mean": m, "diff": d, "within": within,
                                "ref_mean": float(np.nanmean(ref[:, k]))})
        return out

    def best_rows(self) -> list[dict]:
        """Per variant: the best schedule's worst-step peak against case C's on the same draws."""
        s = self.settings
        if not s.best:
            return []
        out = []
        for v in self.variants:
            if (v.label, s.best) not in self.runs:
                continue
            b, c = worst(self.runs[(v.label, s.best)].peaks), worst(self.runs[(v.label, s.cases[-1])].peaks)
            n = min(len(b), len(c))
            out.append({"variant": v, "best": estimate(b), "case": estimate(c), "diff": _paired(b[:n], c[:n]),
                        "case_mean": float(np.nanmean(c[:n]))})
        return out

    def case_rows(self) -> list[dict]:
        """Per variant that ran every case: each case's worst-step peak and its paired difference to the last
        case (case C), the paper's ranking of its three schedules."""
        cs = self.settings.cases
        out = []
        for v in self.variants:
            if not all((v.label, c) in self.runs for c in cs):
                continue
            w = {c: worst(self.runs[(v.label, c)].peaks) for c in cs}
            out.append({"variant": v, "worst": {c: estimate(w[c]) for c in cs},
                        "diff": {c: _paired(w[c], w[cs[-1]]) for c in cs[:-1]},
                        "base_mean": float(np.nanmean(w[cs[-1]]))})
        return out

    def cost(self, v: Variant) -> tuple[float, float]:
        """Wall seconds of the variant's ensembles per schedule and per replica (mean over its schedules)."""
        walls = [self.runs[(v.label, sc)].wall for sc in self.schedules(v) if (v.label, sc) in self.runs]
        reps = v.replicas or self.settings.replicas
        return float(np.mean(walls)), float(np.mean(walls)) / reps


def run_study(s: Settings, cache: Path | None = None, progress: bool = True) -> Study:
    """Every ensemble of the report, the cheap rows first (an interrupted report resumes from ``cache``)."""
    scene = reference_scene(s.scene)
    vs = variants(scene, s) + mechanism_variants(scene, s) + long_step_variants(scene, s)
    study = Study(s, scene, vs)
    order = sorted(vs, key=lambda v: (v.parameter == "mesh" and v.factor > 1, v.parameter in MECHANISMS))
    for v in order:
        for sched in study.schedules(v):
            study.runs[(v.label, sched)] = run_variant(scene, v, sched, v.replicas or s.replicas, s.seed, s.t_end,
                                                       cache, progress)
    return study


def spectra(scene_name: str = "cantilever", particles=(32, 64, 128), factors=(1.0, 2.0, 4.0, 16.0, 64.0),
            ei: float = 0.0879) -> list[dict]:
    """Lowest axial and highest bending natural frequency (rad/s) of a straight clamped boom, from the model's own
    stiffness matrix (statics.stiffness_matrix), for each mesh and axial-stiffness factor. A mode is axial when
    more than half its kinetic energy lies along the boom. The chain's bending spectrum ends at ~4 sqrt(EI / (m
    l0^3)); the continuum's does not end."""
    from ..simulator import Simulator
    from ..statics import _free_index, stiffness_matrix

    base = load_scene(scene_name)
    out = []
    for n in particles:
        for f in factors:
            sim = Simulator(base, **{"booms.axial_stiffening": f, "booms.particles": n, "booms.ei_constant": ei,
                                     "loads.tip_force": [0.0, 0.0]})
            _, i = _free_index(sim)
            m = np.repeat(sim.model.mass[i], 2)
            w2, vec = np.linalg.eigh(stiffness_matrix(sim) / np.sqrt(np.outer(m, m)))
            vec = vec / np.sqrt(m)[:, None]
            p = sim.pos[0]
            d = (p[-1] - p[sim.free_start[0] - 1]) / np.linalg.norm(p[-1] - p[sim.free_start[0] - 1])
            axial = (vec[0::2] * d[0] + vec[1::2] * d[1]) ** 2
            frac = (m[0::2, None] * axial).sum(0) / (m[:, None] * vec**2).sum(0)
            w = np.sqrt(np.clip(w2, 0.0, None))
            wa, wb = w[frac > 0.5], w[frac <= 0.5]
            out.append({"particles": n, "factor": f, "axial_lowest": float(wa.min()), "bending_top": float(wb.max()),
                        "bending_above": int((wb > wa.min()).sum()), "bending_modes": len(wb)})
    return out


def contact_sweep(s: Settings, cache: Path | None, progress: bool) -> list[dict]:
    """Case C's per-step means on the reference (mechanism_replicas draws) against the hub contact penalty, in
    factors of the default 24 EI_max / l0^3, with the contact frequency sqrt(k / m) of one particle (rad/s): where
    the answer stops moving as the contact stiffens, toward the rigid contact of the reference."""
    scene = reference_scene(s.scene)
    plain = default_contact(scene)
    bm = scene.booms
    m_e = bm.density * bm.area * bm.element_length
    out = []
    for f in s.sweep_factors:
        v = Variant("contact sweep", f, f"contact x{f:g}", penalty_fields(scene, f))
        run = run_variant(scene, v, s.cases[-1], s.mechanism_replicas, s.seed, s.t_end, cache, progress)
        out.append({"factor": f, "contact_w": math.sqrt(f * plain / m_e),
                    "steps": [estimate(run.peaks[:, k]) for k in range(run.peaks.shape[1])]})
    return out


def energy_diagnostic(s: Settings, window: tuple[float, float] = (1.0, 2.0)) -> list[dict]:
    """Single runs of case C (energy_draws draws): the mean axial strain energy over the second step's window
    (J), the energy dissipated by the window's end (J) and the mean kinetic energy (J), with the axial dashpot on
    (0.1) and off at EA x1 and x4. A quasi-static axial energy falls as 1/EA; a resonant one does not."""
    from ..model.imperfections import replica_seed
    from ..simulator import simulate

    scene = load_scene(s.scene)
    out = []
    for ratio in (0.1, 0.0):
        for f in (1.0, 4.0):
            ax, diss, kin = [], [], []
            for r in range(s.energy_draws):
                sc = scene.replace(**{"booms.axial_damping_ratio": ratio, "booms.axial_stiffening": f})
                res = simulate(sc.with_seed(replica_seed(s.seed, r)), s.cases[-1], min(s.t_end, window[1] + 0.01))
                w = (res.t > window[0]) & (res.t <= window[1])
                ax.append(res.energy[w, L.E_AXIAL].mean())
                kin.append(res.energy[w, L.E_KINETIC].mean())
                diss.append(res.energy[w, L.E_DISSIPATED][-1])
            out.append({"dashpot": ratio, "factor": f, "axial_J": float(np.mean(ax)), "kinetic_J": float(np.mean(kin)),
                        "dissipated_J": float(np.mean(diss))})
    return out


def _fmt_diff(d: Estimate | None, ref: float) -> str:
    if d is None:
        return "reference"
    return f"{d.mean:+.2f} [{d.lo:+.2f}, {d.hi:+.2f}] ({100 * d.mean / ref:+.1f} %, {abs(d.mean) / d.se:.1f} SE)"


def _axis(study: Study, p: str, vs: list[Variant]) -> tuple[list[float], list[str], str, str]:
    """x positions, tick labels, scale and x label of one parameter's panel."""
    ref = reference_values(study.scene)
    if p == "mesh":
        xs = [v.factor * ref["particles"] for v in vs]
        return xs, [f"{x:g}" for x in xs], "log", "particles per boom"
    if p == "axial dashpot":
        xs = [v.factor if v.parameter == p else ref["axial_damping_ratio"] for v in vs]
        return xs, [f"{x:g}" for x in xs], "linear", "ratio at the top axial mode"
    if p == "paper model":
        return list(range(len(vs))), [v.label for v in vs], "linear", ""
    if p == "hub contact":  # the reference's rigid contact to the right of the stiffest penalty
        top = 4.0 * max(v.factor for v in vs if v.parameter == p)
        xs = [v.factor if v.parameter == p else top for v in vs]
        return xs, [f"x{v.factor:g}" if v.parameter == p else "rigid" for v in vs], "log", "penalty x its default"
    return [v.factor for v in vs], [f"x{v.factor:g}" for v in vs], "log", "factor on the reference's value"


def _figure(study: Study, path: Path) -> None:
    """Small multiples: one column per parameter; top row case C's per-step means (one colour per step) with 95 %
    CI bars, the reference marked by a dotted line; bottom row the best schedule's paired difference to case C
    (%)."""
    from ..viz.plots import plt

    s = study.settings
    params = [p for p in dict.fromkeys(v.parameter for v in study.variants) if p != "reference" and p not in MECHANISMS]
    best = {r["variant"].label: r for r in study.best_rows()}
    case = s.cases[-1]
    fig, axes = plt.subplots(2, len(params), figsize=(3.0 * len(params), 5.6), squeeze=False, sharey="row")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ref_peaks = study.runs[("reference", case)].peaks
    for j, p in enumerate(params):
        others = [v for v in study.variants if v.parameter == p and (v.label, case) in study.runs]
        vs = [study.variants[0]] + others
        xs, ticks, scale, xlabel = _axis(study, p, vs)
        order = np.argsort(xs) if p != "paper model" else np.arange(len(vs))
        vs, xs, ticks = [vs[i] for i in order], [xs[i] for i in order], [ticks[i] for i in order]
        x_ref = xs[[v.parameter for v in vs].index("reference")]
        for row in (0, 1):
            ax = axes[row, j]
            ax.axvline(x_ref, color="0.6", lw=0.8, ls=":")
            ax.set(xscale=scale, xticks=xs, xticklabels=ticks)
            ax.minorticks_off()
            ax.grid(alpha=0.3)
            if p == "paper model":
                ax.set_xlim(-0.5, len(vs) - 0.5)
        for k in range(ref_peaks.shape[1]):
            ests = [estimate(study.runs[(v.label, case)].peaks[:, k]) for v in vs]
            axes[0, j].errorbar(xs, [e.mean for e in ests], yerr=[[e.mean - e.lo for e in ests],
                                                                  [e.hi - e.mean for e in ests]],
                                fmt="o-", ms=4, capsize=3, color=colours[k % len(colours)], label=f"step {k + 1}")
        axes[0, j].set_title(p)
        pts = [(x, best[v.label]) for x, v in zip(xs, vs, strict=True) if v.label in best]
        if pts:
            cm = [r["case_mean"] for _, r in pts]
            mid = [100 * r["diff"].mean / c for (_, r), c in zip(pts, cm, strict=True)]
            lo = [100 * r["diff"].lo / c for (_, r), c in zip(pts, cm, strict=True)]
            hi = [100 * r["diff"].hi / c for (_, r), c in zip(pts, cm, strict=True)]
            axes[1, j].errorbar([x for x, _ in pts], mid, yerr=[np.subtract(mid, lo), np.subtract(hi, mid)],
                                fmt="s-", ms=4, capsize=3, color="k")
        axes[1, j].set_xlabel(xlabel)
    axes[0, 0].set_ylabel(f"{case} peak |hub rate| [rad/s]\n(mean, 95 % CI)")
    axes[1, 0].set_ylabel("best schedule vs case C [%]\n(paired, 95 % CI)")
    axes[0, 0].legend(fontsize=7, frameon=False)
    fig.tight_layout()
    save_figure(fig, path, 120)
    plt.close(fig)


def _mean_cell(e: Estimate) -> str:
    return f"{e.mean:.2f} [{e.lo:.2f}, {e.hi:.2f}]"


def acceptance_rows(study: Study) -> list[list]:
    """Markdown rows of the acceptance table: every variant against the reference, per case and step."""
    out = []
    for r in study.rows():
        v = r["variant"]
        if v.parameter == "reference" or v.parameter in MECHANISMS:
            continue
        d = r["diff"]
        verdict = "no change" if r["within"] else "moves"
        out.append([v.parameter, v.label, r["case"], r["step"], _mean_cell(r["mean"]), _fmt_diff(d, r["ref_mean"]),
                    verdict, f"{DETECTABLE_SE * d.se:.2f} ({100 * DETECTABLE_SE * d.se / r['ref_mean']:.0f} %)",
                    r["mean"].n])
    return out


def mechanism_rows(study: Study) -> list[list]:
    """The 2 x 2 experiment: EA x4 against EA x1 on the same draws, with the dashpot on and off, per step."""
    case = study.settings.cases[-1]
    out = []
    for ratio in (0.1, 0.0):
        lo, hi = study.runs[(f"dashpot {ratio:g}, EA x1", case)], study.runs[(f"dashpot {ratio:g}, EA x4", case)]
        for k in range(lo.peaks.shape[1]):
            d = _paired(hi.peaks[:, k], lo.peaks[:, k])
            ref = float(np.nanmean(lo.peaks[:, k]))
            out.append([f"{ratio:g}", k + 1, _mean_cell(estimate(lo.peaks[:, k])), _mean_cell(estimate(hi.peaks[:, k])),
                        _fmt_diff(d, ref)])
    off = [study.runs[(f"dashpot 0, EA x{f:g}", case)] for f in (1.0,)]
    on = study.runs[("dashpot 0.1, EA x1", case)]
    for k in range(on.peaks.shape[1]):
        d = _paired(off[0].peaks[:, k], on.peaks[:, k])
        out.append(["0 vs 0.1 at EA x1", k + 1, _mean_cell(estimate(on.peaks[:, k])),
                    _mean_cell(estimate(off[0].peaks[:, k])), _fmt_diff(d, float(np.nanmean(on.peaks[:, k])))])
    return out


def mesh_mechanism_rows(study: Study) -> list[list]:
    """The mesh experiment, case C, per step: the reference mesh against the nested finer mesh (same releases),
    the not-nested one with its own rounding of the releases, and the constant EI law on both nested meshes."""
    s = study.settings
    case = s.cases[-1]
    nested, own = s.mesh_mechanism
    n_ref = study.scene.booms.particles
    pairs = [(f"paper EI law (eq. 7): {nested} vs {n_ref} particles, the same releases", f"{nested} particles",
              "reference"),
             (f"paper EI law: {own} particles (releases rounded on its grid) vs {nested} (the reference's)",
              f"{own} particles, own rounding", f"{nested} particles"),
             (f"constant EI: {nested} vs {n_ref} particles, the same releases", f"constant EI, {nested} particles",
              f"constant EI, {n_ref} particles")]
    out = []
    for what, a, b in pairs:
        if (a, case) not in study.runs or (b, case) not in study.runs:
            continue
        pa, pb = study.runs[(a, case)].peaks, study.runs[(b, case)].peaks
        for k in range(pb.shape[1]):
            d = _paired(pa[:, k], pb[:, k])
            out.append([what, k + 1, _mean_cell(estimate(pb[:, k])), _mean_cell(estimate(pa[:, k])),
                        _fmt_diff(d, float(np.nanmean(pb[:, k]))), d.n])
    return out


def long_step_rows(study: Study) -> list[list]:
    """Per mesh: the explicit stepper's row (the reference, or the mesh row) and each long-step row on the same
    first draws (mechanism_replicas, or the fewer the mesh's rows ran): dt, case C's per-step means, the long
    step's paired difference to the explicit one per step, the best schedule's paired difference to case C, and the
    wall time per ensemble of mechanism_replicas draws."""
    s = study.settings
    case, n_ref = s.cases[-1], study.scene.booms.particles
    reps = s.mechanism_replicas
    by_mesh: dict[int, list[Variant]] = {}
    for v in study.variants:
        if v.parameter == LONG_STEP:
            by_mesh.setdefault(int(v.overrides.get("booms.particles", n_ref)), []).append(v)
    out = []
    for n, longs in by_mesh.items():
        explicit = next(v for v in study.variants if (v.parameter == "reference" and n == n_ref)
                        or (v.parameter == "mesh" and v.overrides.get("booms.particles") == n))
        base = study.runs[(explicit.label, case)].peaks[:reps]
        for v in (explicit, *longs):
            got = study.runs[(v.label, case)].peaks[:reps]
            sc = study.scene.replace(**v.overrides) if v.fields else study.scene
            dt = step_of(sc)
            means = " / ".join(f"{np.nanmean(got[:, k]):.2f}" for k in range(got.shape[1]))
            diffs = "-" if v is explicit else "; ".join(
                _fmt_diff(_paired(got[:, k], base[:, k]), float(np.nanmean(base[:, k]))) for k in range(got.shape[1]))
            if s.best and (v.label, s.best) in study.runs:
                b = worst(study.runs[(v.label, s.best)].peaks[:reps])
                c = worst(got)
                best = _fmt_diff(_paired(b, c), float(np.nanmean(c)))
            else:
                best = "-"
            wall = study.cost(v)[1] * reps
            cfl = dict(explicit.fields).get("run.cfl", study.scene.run.cfl)
            name = f"verlet_lanes cfl {cfl:g} (explicit)" if v is explicit else v.label.split(",")[0]
            out.append([n, name, f"{dt:.3g}", means, diffs, best, f"{wall:.1f}"])
    return out


def richardson(study: Study) -> list[list]:
    """Per step of the last case: the means at the nested meshes run (coarse to fine; the same releases on each)
    and, with three meshes in ratio 2, the observed order and the order-p extrapolation (Richardson), rad/s."""
    case = study.settings.cases[-1]
    ms = sorted([v for v in study.variants if v.parameter == "reference" or (v.parameter == "mesh" and "not nested"
                                                                            not in v.label)], key=lambda v: v.factor)
    ms = [v for v in ms if (v.label, case) in study.runs]
    out = []
    k_steps = study.runs[("reference", case)].peaks.shape[1]
    for k in range(k_steps):
        means = [float(np.nanmean(study.runs[(v.label, case)].peaks[:, k])) for v in ms]
        row = [k + 1, *[f"{m:.2f}" for m in means]]
        if len(means) >= 3:
            d1, d2 = means[-2] - means[-3], means[-1] - means[-2]
            p = math.log2(abs(d1 / d2)) if d2 != 0 and d1 != 0 and d1 * d2 > 0 else math.nan
            converging = math.isfinite(p) and p >= MIN_ORDER  # below it the differences do not shrink: no limit
            row += [f"{p:.1f}" if math.isfinite(p) else "no monotone sequence",
                    f"{means[-1] + d2 / (2**p - 1):.2f}" if converging else "- (no convergence)"]
        else:
            row += ["-", "-"]
        out.append(row)
    return [["step", *[v.label for v in ms], "observed order", "extrapolated [rad/s]"]] + out


def convergence_report(out: Path, s: Settings = Settings(), progress: bool = True) -> Path:
    """Run the study (cached under out/convergence_runs), the spectra and the energy diagnostic; write
    convergence.md, convergence.csv and convergence.png into out."""
    from .machine import machine

    out = Path(out)
    study = run_study(s, out / "convergence_runs", progress)
    head = ["parameter", "variant", "case", "step", "mean peak [rad/s] (95 % CI)",
            "paired difference to the reference [rad/s] (95 % CI, |d| / SE)", f"within {Z_ACCEPT:g} SE",
            "detectable effect (2.8 SE)", "replicas"]
    rows = acceptance_rows(study)
    csv_rows = [[r["variant"].parameter, r["variant"].label, r["case"], r["step"], r["mean"].mean, r["mean"].lo,
                 r["mean"].hi, *((r["diff"].mean, r["diff"].lo, r["diff"].hi, r["diff"].se) if r["diff"] else
                                  (0.0, 0.0, 0.0, 0.0)), r["mean"].n] for r in study.rows()]
    write_csv(out / "convergence.csv", ["parameter", "variant", "case", "step", "mean", "lo", "hi", "diff",
                                        "diff_lo", "diff_hi", "diff_se", "replicas"], csv_rows)
    ref_rows = [[r["case"], r["step"], _mean_cell(r["mean"]), r["mean"].n] for r in study.rows()
                if r["variant"].parameter == "reference"]
    best = [[r["variant"].parameter, r["variant"].label, _mean_cell(r["best"]), _mean_cell(r["case"]),
             _fmt_diff(r["diff"], r["case_mean"]), r["best"].n] for r in study.best_rows()]
    cost = []
    ref_wall = study.cost(study.variants[0])[1]
    for v in study.variants:
        per_ens, per_rep = study.cost(v)
        sc = study.scene.replace(**v.overrides) if v.fields else study.scene
        dt = step_of(sc)
        cost.append([v.parameter, v.label, f"{dt:.2e}", f"{per_ens:.1f}", f"{per_rep:.2f}",
                     f"{per_rep / ref_wall:.2f}x", v.replicas or s.replicas, len(study.schedules(v))])
    spec = spectra(particles=s.spectra_particles)
    spec_rows = [[r["particles"], f"x{r['factor']:g}", f"{r['axial_lowest']:.0f}", f"{r['bending_top']:.0f}",
                  f"{r['axial_lowest'] / r['bending_top']:.2f}", r["bending_above"]] for r in spec]
    energy = energy_diagnostic(s)
    sweep = contact_sweep(s, out / "convergence_runs", progress)
    sweep_rows = [[f"x{r['factor']:g}", f"{r['contact_w']:.3g}", *(_mean_cell(e) for e in r["steps"])]
                  for r in sweep]
    energy_rows = [[f"{r['dashpot']:g}", f"x{r['factor']:g}", f"{1e3 * r['axial_J']:.2f}", f"{r['kinetic_J']:.3f}",
                    f"{r['dissipated_J']:.2f}"] for r in energy]
    _figure(study, out / "convergence.png")
    rich = richardson(study)
    ref = reference_values(study.scene)
    text = _TEXT.format(
        machine=machine(), scene=s.scene, cases=", ".join(s.cases), best=s.best, replicas=s.replicas, seed=s.seed,
        t_end=s.t_end, beta=ref["bending_damping_time"], stiff=STIFF_CONTACT, former=FORMER_CONTACT,
        reference=markdown(["case", "step", "mean peak [rad/s] (95 % CI)", "replicas"], ref_rows),
        acceptance=markdown(head, rows),
        cases_table=markdown(["parameter", "variant", *(f"{c} worst-step peak [rad/s]" for c in s.cases),
                              *(f"{c} - {s.cases[-1]} (paired, 95 % CI)" for c in s.cases[:-1])],
                             [[r["variant"].parameter, r["variant"].label,
                               *(_mean_cell(r["worst"][c]) for c in s.cases),
                               *(_fmt_diff(r["diff"][c], r["base_mean"]) for c in s.cases[:-1])]
                              for r in study.case_rows()]) if len(s.cases) > 1 else "",
        best_table=markdown(["parameter", "variant", "best schedule worst-step peak [rad/s]", "case C worst-step peak",
                       "paired difference best - case C [rad/s] (95 % CI)", "replicas"], best) if best else "",
        cost=markdown(["parameter", "variant", "dt [s]", "wall s per ensemble", "wall s per replica",
                       "per replica vs reference", "replicas", "schedules"], cost),
        mech=markdown(["axial dashpot ratio", "step", "EA x1 mean [rad/s]", "EA x4 (or dashpot off) mean",
                       "paired difference [rad/s] (95 % CI)"], mechanism_rows(study)),
        spectra=markdown(["particles", "EA", "lowest axial [rad/s]", "highest bending [rad/s]", "ratio",
                          "bending modes above the lowest axial"], spec_rows),
        energy=markdown(["axial dashpot", "EA", "mean axial energy, second step [mJ]", "mean kinetic energy [J]",
                         "dissipated by 2 s [J]"], energy_rows),
        sweep=markdown(["hub contact (x default)", "contact sqrt(k/m) [rad/s]",
                        *(f"step {k + 1} mean [rad/s]" for k in range(len(sweep[0]["steps"])))], sweep_rows),
        mesh_mech=markdown(["comparison (first vs second)", "step", "second mean [rad/s]", "first mean [rad/s]",
                            "paired difference first - second [rad/s] (95 % CI)", "replicas"],
                           mesh_mechanism_rows(study)),
        mesh=markdown(rich[0], rich[1:]), mech_replicas=s.mechanism_replicas, draws=s.energy_draws, z=Z_ACCEPT,
        long_step=markdown(["particles", "stepper", "dt [s]", f"{s.cases[-1]} per-step means [rad/s]",
                            "paired difference to the explicit stepper, per step [rad/s] (95 % CI)",
                            "best - case C [rad/s] (95 % CI)", f"wall s per {s.mechanism_replicas}-draw ensemble"],
                           long_step_rows(study)), heavy_p=s.heavy_particles, heavy_cfl=s.heavy_cfl,
        heavy_replicas=s.heavy_replicas)
    write_atomic(out / "convergence.md", text)
    return out / "convergence.md"


_TEXT = """# Convergence of the reference: do the statistics move with numerical parameters?

Generated by `python -m sim.bench convergence --docs` on {machine}. Scene `{scene}` with its imperfections,
schedules {cases} and the best schedule (`{best}`), {t_end:g} s, {replicas} imperfection draws (seed {seed}) unless
a row says otherwise; every row runs the same draws (common random numbers), so each difference is paired replica
by replica. Every row runs the schedules as the reference mesh applies them (each cumulative length rounded to
whole elements of 26.6 mm, `Schedule.on_grid`), so a finer nested mesh (63, 125 particles: 62, 124 elements)
runs the same releases. A parameter has converged when refining it changes no per-step mean by {z:g} standard
errors of the paired difference or more; "detectable effect" is the true change such a test finds 80 % of the
time (2.8 SE).

## The reference

The bundled scenes keep the paper's model (32 particles, no hinge dashpots, hub contact 24 EI_max / l0^3). The
reference (`sim.reports.convergence.reference_scene`) changes two parameters:

| parameter | paper model | reference | why (section) |
|---|---|---|---|
| hinge dashpots (`booms.bending_damping_time`) | 0 | {beta:.3g} s (zeta 0.1 at the top mode) | "Axial stiffness" |
| hub contact | penalty 24 EI_max / l0^3 (1.1e5 N/m at 32 particles) | rigid, the stiff limit | "Hub contact" |
| mesh | 32 particles | 32 particles: the mesh eq. 7 was measured on (its fold length) | "Mesh" |
| axial stiffness, step, axial dashpot | E A, cfl 0.9, ratio 0.1 | the same (the acceptance table) | table below |

```sh
python -m sim run {scene} --replicas 32 --set booms.bending_damping_time={beta!r} --set hub.contact_model=rigid
```

![convergence](convergence.png)

{reference}

## Does the reference move when a parameter is refined?

{acceptance}

## The best schedule against case C, under each variant

{best_table}

## The paper's cases against case C, under each variant

The worst-step peak of each case (the largest of its three steps, per draw) and its paired difference to case
C: the paper's ranking of its three schedules (Sec. 5.3 finds C the best).

{cases_table}

## What each refinement costs

Wall time of the variant's ensembles on this machine (both cores), per replica relative to the reference's; dt is
the step (cfl x the stepper's stable bound, which counts the hinge dashpots and, on the penalty rows, the contact
penalty; rigid contact does not bound it, and the long step's bound is the bending's alone).

{cost}

## Error against run time: the long step at each mesh

`implicit_axial` (the axial springs implicit per boom, rigid contact: its step bounded by the bending alone) beside
the explicit stepper at the reference mesh and the nested finer one, case C and the best schedule on the first
{mech_replicas} draws of each mesh's explicit rows. The bending bound scales as l0^2 and the axial one as l0, so
the long step gains on the explicit one as the mesh refines while a step of it costs a few explicit steps (the
projection); its bias is docs/long_step.md's subject at the reference mesh:

{long_step}

From {heavy_p} particles on, the explicit mesh rows run at cfl {heavy_cfl:g}: at the reference's cfl 0.9 the energy
guard stops the explicit stepper with rigid contact there (the balance off by 25 % after about 2 s, on 16 of 16 draws
of the best schedule; at cfl {heavy_cfl:g} it runs), where the penalty's own bound had kept the former reference's step
at about half of it. The long step keeps its cfl 0.9 there (its balance books the energy its implicit chords take,
so it measures Verlet's own error), on the {heavy_replicas} draws of the explicit row, its wall time scaled to
{mech_replicas} draws.

## Mechanisms

### Axial stiffness: the axial dashpot drains grid-scale bending through a spectral overlap

On the paper model, steps 2 and 3 fall by about 20 % when EA is made 4x stiffer, with nothing from x1 to x2 and
a plateau from x4 to x16. The experiment that decides it switches the axial dashpot (ratio 0.1 at the chain's top
axial mode, a numerical damper) off, on the paper model, case C, {mech_replicas} draws:

{mech}

With the dashpot on, EA x4 lowers steps 2 and 3; with it off, EA x4 changes nothing, and switching the dashpot off
at the physical EA gives what EA x4 gives with it. So the axial stiffness acts only through the dashpot. It can act
only where an axial mode shares its frequency with bending modes: the spectra of a straight clamped boom, from the
model's own stiffness matrix (a mode is axial when most of its kinetic energy lies along the boom):

{spectra}

At 32 particles the lowest axial mode lies inside the chain's bending spectrum, whose top is the grid's zigzag
mode; from EA x3 on it lies above it, and no bending mode shares a frequency with an axial one: the threshold
between x2 and x4. What the drain does, single runs of case C on the paper model ({draws} draws):

{energy}

With the dashpot on, the stiffer booms dissipate less and keep more kinetic energy; with it off, the axial modes
hold tens of times more vibration energy (a quasi-static stretch would hold less, not more): that energy is what
the dashpot drains from the bending modes.

Which is physics: the axial dashpot is numerical (its ratio is set on the chain's top axial mode), and the modes
it reaches are the grid's highest bending modes, which the paper model leaves undamped otherwise (its lateral
damping is mass-proportional: zeta falls as 1/omega). So the paper model's answer depends on how the grid-scale
bending is damped, and it gets that damping only by accident of its axial discretization. The reference damps it
explicitly: a dashpot on every hinge's angle rate, stiffness proportional (Kelvin-Voigt material damping), so a
bending mode of frequency omega gets a damping ratio beta omega / 2 with a material constant beta that stays
when the mesh is refined. At beta = {beta:.3g} s the hub rate's band (below 20 Hz) gets at most 0.006, against the
0.035 of the lateral damping; the grid's top mode gets 0.1. With it the axial stiffness leaves the answer
without stiffening the booms, so at the paper model's cost (the acceptance table's EA x4 rows: a few per cent at
most, where the paper model moved by 20 %). The dashpots are a modelling choice the paper's measured law does not
fix (how much the laminate damps bending at kHz), and they change the answer: the paper-model rows. The earlier
reference, EA stiffened 16x to its inextensible limit, removed the same drain at 4.5x the cost. What EA x4 still
moves on the reference, case A's first step by a few per cent, is the booms' real axial compliance, not the
drain: measured while building this report (case A, first step, 16 draws), EA x2 / x4 / x16 raise it by +3.1 /
+3.8 / +4.3 %, saturating toward the inextensible limit, and the same with the axial dashpot off (+3.4 % at x4;
the dashpot off alone +0.7 %, not significant). The physical EA is the model's, so the reference keeps it.

### Hub contact: the penalty against its rigid limit

A penalty contact has a stiffness that is numerical: the boom roots touch a hard hub. Swept on the reference's
draws (case C, {mech_replicas} draws, the penalty in factors of the default 24 EI_max / l0^3):

{sweep}

Case C's first step rises by a few per cent from the default penalty to 16x and then wobbles by 1-2 % per factor
4 without a trend; on cases A and B, swept further (docs/long_step.md), the first step has a dip near 64x, where
the contact frequency nears the axial chain mode (2.7e5 rad/s), and a plateau from {stiff:g}x on, where a further
factor 4 changes it by about a per cent. The former reference sat in that dip ({former:g}x): the acceptance
table's penalty rows show what it cost. The reference therefore takes the limit itself: rigid contact
(kernels/lanes_chords.py, `hold_free` and `reflect_held`), a particle that would end a drift inside its stowed
radius is put back on it by a radial impulse and leaves with the reflection of its radial approach velocity (zero
when a steady force presses it on the hub). With the explicit chords resolved by the step, each impact is the
particle's alone, as in the penalty's stiff limit where the contact is faster than the chords. It conserves
angular momentum (the impulses are radial), leaves no stiffness to converge, and does not bound the step: the
reference's step is the axial chords' alone (the cost table). docs/long_step.md checks
that it is the penalty's limit on the first steps of cases A and B, and at half its step.

### Mesh: the rounding of the releases, and the softening of eq. 7

A release frees whole particles, so a model applies each release length rounded to its element length (26.6 mm
at 32 particles): two meshes that are not nested run different schedules (at 64 particles case C's releases are
341 / 328 / 157 mm, at 32 they are 346 / 320 / 160 mm), and a step's peak follows its release's length and the
phase of the hub's oscillation when it comes. The experiment, case C, {mech_replicas} draws:

{mesh_mech}

The rounding alone moves the means by a few per cent (the second comparison), which the grid-aligned schedules
remove from every mesh row. With the constant EI law the nested mesh then changes nothing beyond about a per cent:
the model converges with the mesh when its law does not soften. With the paper's law (eq. 7) the means still fall
with the mesh. Eq. 7 softens: EI drops 4x at pi/30 and the moment EI(phi) phi falls between pi/30 and pi/9, so a bend
localises into a fold, and a fold's length in the model is a whole number of elements. The paper measured eq. 7
as a function of the hinge angle of its 32-particle model, so the law describes folds one element (26.6 mm)
long; evaluated on curvature at a finer mesh (`booms.ei_reference_length`) it lets folds shorter than that form,
and their moment-rotation relation is not the measured one. That is physics the law does not contain (a
tape-spring fold has a length of its own, of the order of its cross-section's radius), not a discretization error
that refinement removes: the softening law is only defined at its reference length. The reference therefore stays
at 32 particles. The nested-mesh sequence below (the same releases) shows what refining with the pointwise law
does: the first step falls by about the same amount at each doubling, so there is no limit to extrapolate to, as
a localising law gives. What remains open is a fold-length regularization (a non-local curvature over
`ei_reference_length`, with a fold length measured on the boom) that would let the mesh converge to the measured
fold; until then the mesh is the model's, not a numerical, parameter, and the size of its effect is this table:

{mesh}
"""
