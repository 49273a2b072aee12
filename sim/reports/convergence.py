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
from ..config.schedule import parse_schedule
from ..ensembles import ensemble
from ..kernels import layout as L
from ..kernels.bending import ei_max
from ..model.assemble import build_model
from ..stats import Estimate, estimate, paired_difference
from ..tables import json_text, markdown, save_figure, write_atomic, write_csv

CASES = ("case_a", "case_b", "case_c")
BEST = "examples/best_schedule.toml"  # the best open-loop schedule found (docs/results.md)
Z_ACCEPT = 2.0  # a refinement changes nothing when |paired difference| < 2 SE of that difference


@dataclass(frozen=True)
class Variant:
    """One ensemble configuration: the reference with some scene fields changed."""

    parameter: str  # the numerical parameter this row refines ("reference" for the reference itself)
    factor: float  # its value relative to the reference's (1: the reference's value); the dashpot rows: the ratio
    label: str
    fields: tuple[tuple[str, object], ...] = ()
    schedules: tuple[str, ...] | None = None  # None: the study's
    replicas: int | None = None  # None: the study's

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
    particles: tuple[int, ...] = (16, 32, 64)
    contact: tuple[float, ...] = (0.25, 4.0)
    axial: tuple[float, ...] = (4.0,)
    step: tuple[float, ...] = (0.5,)
    dashpot: tuple[float, ...] = (0.0, 0.2)  # axial dashpot ratios at the chain's top axial mode (reference 0.1)
    heavy_particles: int = 64  # meshes at or above this run case C and the best schedule only, on heavy_replicas
    heavy_replicas: int = 8
    mechanism_replicas: int = 16  # the rows beyond the acceptance's (contact / 4, step, dashpot): case C only
    energy_draws: int = 3
    spectra_particles: tuple[int, ...] = (32, 64, 128)
    sweep_factors: tuple[float, ...] = (1.0, 16.0, 64.0, 256.0, 1024.0)  # hub contact x the paper model's penalty
    sweep_case: str = "case_a"  # its first release is the shortest (220 mm): the highest axial modes
    sweep_t_end: float = 1.0  # s: the first step only


QUICK = Settings(cases=("case_c",), best="0:0.4,0.3:0.426", replicas=3, t_end=1.2, particles=(8, 16), contact=(4.0,),
                 axial=(4.0,), step=(), dashpot=(0.0,), heavy_particles=16, heavy_replicas=2, mechanism_replicas=2,
                 energy_draws=1, spectra_particles=(16, 32), sweep_factors=(1.0, 256.0), sweep_t_end=0.5)


CONTACT_FACTOR = 1024.0  # reference hub contact penalty: 1024 x the default 24 EI_max / l0^3, above the axial modes
AXIAL_MARGIN = 2.5  # reference axial stiffening: the lowest axial mode at 2.5 x the chain's highest bending mode
PAPER = "paper model"


def limit_stiffening(scene: Scene) -> float:
    """Axial stiffening that puts the booms' lowest axial mode (clamped-free rod, (pi/2) sqrt(EA / rho A) / L)
    at AXIAL_MARGIN times the chain's highest bending mode (4 sqrt(EI_max / (m l0^3)), the Gershgorin bound of
    the hinge stencil): above the 1:1 and 2:1 resonances through which the axial dashpot damps grid-scale bending
    (docs/convergence.md). 15.7 at 32 particles, 1 at 16, 251 at 64: it grows as l0^-4."""
    bm = scene.booms
    model = build_model(scene.replace(**{"booms.axial_stiffening": 1.0}))
    m_e = bm.density * bm.area * bm.element_length
    w_cut = 4.0 * math.sqrt(ei_max(model.ei_table) * float(model.ei_boom.max()) / (m_e * bm.element_length**3))
    w_axial = 0.5 * math.pi * math.sqrt(bm.youngs_modulus / bm.density) / bm.length
    return max(1.0, (AXIAL_MARGIN * w_cut / w_axial) ** 2)


def reference_scene(scene: Scene | str, particles: int | None = None) -> Scene:
    """The converged reference of a boom scene: hub contact at CONTACT_FACTOR x its default penalty and the
    chords' axial stiffness in its inextensible limit (limit_stiffening), at ``particles`` per boom (default:
    the scene's). The same as ``--set hub.contact_stiffness=K --set booms.axial_stiffening=S``."""
    base = load_scene(scene)
    if particles is not None:
        base = base.replace(**{"booms.particles": particles})
    plain = base.replace(**{"hub.contact_stiffness": None, "booms.axial_stiffening": 1.0})
    k = float(build_model(plain).params[L.P_K_CONTACT])
    fields = {"booms.axial_stiffening": limit_stiffening(plain)}
    if k > 0.0:
        fields["hub.contact_stiffness"] = CONTACT_FACTOR * k
    return base.replace(**fields)


def reference_values(scene: Scene) -> dict[str, float]:
    """The numerical parameters of a scene as built: contact penalty N/m, axial stiffening, cfl, particles, axial
    dashpot ratio."""
    model = build_model(scene)
    bm = scene.booms
    return {"contact_stiffness": float(model.params[L.P_K_CONTACT]), "axial_stiffening": bm.axial_stiffening,
            "cfl": scene.run.cfl, "particles": bm.particles, "axial_damping_ratio": bm.axial_damping_ratio}


def variants(scene: Scene, s: Settings) -> list[Variant]:
    """The reference (``scene``, already the reference) and every refinement of s around it, each as absolute
    scene fields. A mesh row is the reference rebuilt at that mesh (its contact and axial limit follow the
    element length); the paper-model row is the bundled scene's own numerical parameters."""
    ref = reference_values(scene)
    heavy = (s.cases[-1],) + ((s.best,) if s.best else ())
    out = [Variant("reference", 1.0, "reference")]
    for n in s.particles:  # the finest meshes: case C only
        if n == ref["particles"]:
            continue
        r = reference_values(reference_scene(load_scene(s.scene), n))
        big = n >= s.heavy_particles
        out.append(Variant("mesh", n / ref["particles"], f"{n} particles (EA x{r['axial_stiffening']:.3g})",
                           (("booms.particles", n), ("hub.contact_stiffness", r["contact_stiffness"]),
                            ("booms.axial_stiffening", r["axial_stiffening"])),
                           heavy[:1] if big else None, s.heavy_replicas if big else None))
    for f in s.contact:
        out.append(Variant("hub contact", f, f"hub contact x{f:g}",
                           (("hub.contact_stiffness", f * ref["contact_stiffness"]),),
                           None if f == 4.0 else heavy[:1], None if f == 4.0 else s.mechanism_replicas))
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
                       (("hub.contact_stiffness", plain.hub.contact_stiffness),
                        ("booms.axial_stiffening", plain.booms.axial_stiffening))))
    return out


def mechanism_variants(scene: Scene, s: Settings) -> list[Variant]:
    """The 2 x 2 experiment that decides the axial-stiffness mechanism, on the paper model (physical EA, default
    contact), case C: the axial dashpot on (0.1) and off, at EA x1 and x4."""
    plain = load_scene(s.scene)
    out = []
    for ratio in (0.1, 0.0):
        for f in (1.0, 4.0):
            out.append(Variant("mechanism", f, f"dashpot {ratio:g}, EA x{f:g}",
                               (("hub.contact_stiffness", plain.hub.contact_stiffness),
                                ("booms.axial_stiffening", f), ("booms.axial_damping_ratio", ratio)),
                               (s.cases[-1],), s.mechanism_replicas))
    return out


@dataclass
class Run:
    """Peaks (replicas, steps) rad/s of one variant and schedule, NaN rows for diverged replicas, and wall s."""

    peaks: np.ndarray
    wall: float


def run_variant(scene: Scene, v: Variant, schedule: str, replicas: int, seed: int, t_end: float,
                cache: Path | None, progress: bool) -> Run:
    """One ensemble, kept in ``cache`` (the file name hashes everything the numbers depend on), so an interrupted
    report resumes where it stopped."""
    sched_text = Path(schedule).read_text() if Path(schedule).is_file() else schedule
    key = hashlib.sha256(repr((v.fields, sched_text, replicas, seed, t_end, repr(scene))).encode()).hexdigest()[:16]
    path = None if cache is None else Path(cache) / f"{key}.json"
    if path is not None and path.exists():
        got = json.loads(path.read_text())
        return Run(np.array(got["peaks"], dtype=float), got["wall"])
    ens = ensemble(scene, schedule, replicas=replicas, seed=seed, t_end=t_end,
                   progress=progress, **v.overrides)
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

    def rows(self) -> list[dict]:
        """Per variant, case and step: the mean, the paired difference to the reference and the verdict."""
        out = []
        for v in self.variants:
            for case in self.settings.cases:
                if (v.label, case) not in self.runs:
                    continue
                got, ref = self.runs[(v.label, case)].peaks, self.runs[("reference", case)].peaks
                for k in range(ref.shape[1]):
                    m = estimate(got[:, k])
                    d = _paired(got[:, k], ref[:, k]) if v.parameter != "reference" else None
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

    def cost(self, v: Variant) -> tuple[float, float]:
        """Wall seconds of the variant's ensembles per schedule and per replica (mean over its schedules)."""
        walls = [self.runs[(v.label, sc)].wall for sc in self.schedules(v) if (v.label, sc) in self.runs]
        reps = v.replicas or self.settings.replicas
        return float(np.mean(walls)), float(np.mean(walls)) / reps


def run_study(s: Settings, cache: Path | None = None, progress: bool = True) -> Study:
    """Every ensemble of the report, the cheap rows first (an interrupted report resumes from ``cache``)."""
    scene = reference_scene(s.scene)
    vs = variants(scene, s) + mechanism_variants(scene, s)
    study = Study(s, scene, vs)
    order = sorted(vs, key=lambda v: (v.parameter == "mesh" and v.factor > 1, v.parameter == "mechanism"))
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
    """Step 1 of sweep_case (mechanism_replicas draws, sweep_t_end s) against the hub contact penalty (factors of
    the paper model's), at the reference's axial stiffening and at 4x it: a penalty whose contact frequency
    sqrt(k / m) meets the released part's lowest axial mode ((pi/2) sqrt(EA / rho A) / l, l its free length)
    moves the peak; one far above or below it does not."""
    scene = reference_scene(s.scene)
    plain = float(build_model(load_scene(s.scene)).params[L.P_K_CONTACT])
    bm = scene.booms
    m_e = bm.density * bm.area * bm.element_length
    first = parse_schedule(s.sweep_case).releases[0][1]  # the first release's length, m
    out = []
    for stiff in (bm.axial_stiffening, 4.0 * bm.axial_stiffening):
        w_axial = 0.5 * math.pi * math.sqrt(stiff * bm.youngs_modulus / bm.density) / first
        for f in s.sweep_factors:
            v = Variant("contact sweep", f, f"contact x{f:g}, EA x{stiff:.3g}",
                        (("hub.contact_stiffness", f * plain), ("booms.axial_stiffening", stiff)))
            run = run_variant(scene, v, s.sweep_case, s.mechanism_replicas, s.seed, s.sweep_t_end, cache, progress)
            out.append({"stiffening": stiff, "factor": f, "contact_w": math.sqrt(f * plain / m_e),
                        "axial_w": w_axial, "step1": estimate(run.peaks[:, 0])})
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
    return [v.factor for v in vs], [f"x{v.factor:g}" for v in vs], "log", "factor on the reference's value"


def _figure(study: Study, path: Path) -> None:
    """Small multiples: one column per parameter; top row case C's per-step means (one colour per step) with 95 %
    CI bars, the reference marked by a dotted line; bottom row the best schedule's paired difference to case C
    (%)."""
    from ..viz.plots import plt

    s = study.settings
    params = [p for p in dict.fromkeys(v.parameter for v in study.variants) if p not in ("reference", "mechanism")]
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
        if v.parameter in ("reference", "mechanism"):
            continue
        d = r["diff"]
        verdict = "no change" if r["within"] else "moves"
        out.append([v.parameter, v.label, r["case"], r["step"], _mean_cell(r["mean"]), _fmt_diff(d, r["ref_mean"]),
                    verdict, f"{2.8 * d.se:.2f} ({100 * 2.8 * d.se / r['ref_mean']:.0f} %)", r["mean"].n])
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


def richardson(study: Study) -> list[list]:
    """Per step of the last case: the means at the meshes run (coarse to fine) and, with three meshes in ratio 2,
    the observed order and the order-p extrapolation (Richardson), rad/s."""
    case = study.settings.cases[-1]
    ms = sorted([v for v in study.variants if v.parameter in ("mesh", "reference")], key=lambda v: v.factor)
    ms = [v for v in ms if (v.label, case) in study.runs]
    out = []
    k_steps = study.runs[("reference", case)].peaks.shape[1]
    for k in range(k_steps):
        means = [float(np.nanmean(study.runs[(v.label, case)].peaks[:, k])) for v in ms]
        row = [k + 1, *[f"{m:.2f}" for m in means]]
        if len(means) >= 3:
            d1, d2 = means[-2] - means[-3], means[-1] - means[-2]
            p = math.log2(abs(d1 / d2)) if d2 != 0 and d1 != 0 and d1 * d2 > 0 else math.nan
            row += [f"{p:.1f}" if math.isfinite(p) else "no monotone sequence",
                    f"{means[-1] + d2 / (2**p - 1):.2f}" if math.isfinite(p) and p > 0 else "-"]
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
        dt = build_model(sc).stable_dt * sc.run.cfl
        cost.append([v.parameter, v.label, f"{dt:.2e}", f"{per_ens:.1f}", f"{per_rep:.2f}",
                     f"{per_rep / ref_wall:.2f}x", v.replicas or s.replicas, len(study.schedules(v))])
    spec = spectra(particles=s.spectra_particles)
    spec_rows = [[r["particles"], f"x{r['factor']:g}", f"{r['axial_lowest']:.0f}", f"{r['bending_top']:.0f}",
                  f"{r['axial_lowest'] / r['bending_top']:.2f}", r["bending_above"]] for r in spec]
    energy = energy_diagnostic(s)
    sweep = contact_sweep(s, out / "convergence_runs", progress)
    sweep_rows = [[f"x{r['factor']:g}", f"{r['stiffening']:.3g}", f"{r['contact_w']:.3g}", f"{r['axial_w']:.3g}",
                   _mean_cell(r["step1"])] for r in sweep]
    energy_rows = [[f"{r['dashpot']:g}", f"x{r['factor']:g}", f"{1e3 * r['axial_J']:.2f}", f"{r['kinetic_J']:.3f}",
                    f"{r['dissipated_J']:.2f}"] for r in energy]
    _figure(study, out / "convergence.png")
    rich = richardson(study)
    ref = reference_values(study.scene)
    text = _TEXT.format(
        machine=machine(), scene=s.scene, cases=", ".join(s.cases), best=s.best, replicas=s.replicas, seed=s.seed,
        t_end=s.t_end, k=ref["contact_stiffness"], stiff=ref["axial_stiffening"], factor=CONTACT_FACTOR,
        margin=AXIAL_MARGIN,
        reference=markdown(["case", "step", "mean peak [rad/s] (95 % CI)", "replicas"], ref_rows),
        acceptance=markdown(head, rows),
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
        sweep=markdown(["hub contact (x paper model)", "EA stiffening", "contact sqrt(k/m) [rad/s]",
                        "lowest axial mode of the first release [rad/s]", f"{s.sweep_case} step 1 peak [rad/s]"],
                       sweep_rows), sweep_case=s.sweep_case,
        mesh=markdown(rich[0], rich[1:]), mech_replicas=s.mechanism_replicas, draws=s.energy_draws, z=Z_ACCEPT)
    write_atomic(out / "convergence.md", text)
    return out / "convergence.md"


_TEXT = """# Convergence of the reference: do the statistics move with numerical parameters?

Generated by `python -m sim.bench convergence --docs` on {machine}. Scene `{scene}` with its imperfections,
schedules {cases} and the best schedule (`{best}`), {t_end:g} s, {replicas} imperfection draws (seed {seed}) unless
a row says otherwise; every row runs the same draws (common random numbers), so each difference is paired replica
by replica. A parameter has converged when refining it changes no per-step mean by {z:g} standard errors of the
paired difference or more; "detectable effect" is the true change such a test finds 80 % of the time (2.8 SE).

## The reference

The bundled scenes keep the paper's model (32 particles, the booms' physical EA, hub contact 24 EI_max / l0^3).
The reference changes two numerical parameters (`sim.reports.convergence.reference_scene`). It removes the
largest effect (the axial dashpot's drain, up to 30 % on the later steps); the acceptance table below shows what
still moves, so it is the best reference this model affords, not yet a converged one:

| parameter | paper model | reference | why (section) |
|---|---|---|---|
| hub contact penalty | 24 EI_max / l0^3 (1.1e5 N/m at 32 particles) | {factor:g} x that ({k:.3g} N/m) | "Hub contact" |
| chords' axial stiffness | E A | {stiff:.3g} E A: axial modes >= {margin:g} x bending | "Axial stiffness" |
| mesh | 32 particles | 32 particles; 2x moves step 1 (see "Mesh"): not converged | "Mesh" |
| step, axial dashpot | cfl 0.9, ratio 0.1 | the same (see the acceptance table) | table below |

```sh
python -m sim run {scene} --replicas 32 --set hub.contact_stiffness={k!r} --set booms.axial_stiffening={stiff!r}
```

![convergence](convergence.png)

{reference}

## Does the reference move when a parameter is refined?

{acceptance}

## The best schedule against case C, under each variant

{best_table}

## What each refinement costs

Wall time of the variant's ensembles on this machine (both cores), per replica relative to the reference's; dt is
the explicit step (cfl x the stable bound). The axial limit costs its square root in the step: 4x at 32
particles, and 16x more at 64, where the chain's bending cutoff is 4x higher (the limit grows as l0^-4).

{cost}

## Mechanisms

### Axial stiffness: the axial dashpot drains grid-scale bending through a spectral overlap

Today's steps 2 and 3 fall by 17-26 % when EA is made 4x stiffer, with nothing from x1 to x2 and a plateau from
x4 to x16. The experiment that decides it switches the axial dashpot (ratio 0.1 at the chain's top axial mode, a
numerical damper) off, on the paper model, case C, {mech_replicas} draws:

{mech}

With the dashpot on, EA x4 lowers steps 2 and 3; with it off, EA x4 changes nothing, and switching the dashpot off
at the physical EA gives what EA x4 gives with it. So the axial stiffness acts only through the dashpot. It can act
only where an axial mode shares its frequency with bending modes: the spectra of a straight clamped boom, from the
model's own stiffness matrix (a mode is axial when most of its kinetic energy lies along the boom):

{spectra}

At 32 particles the lowest axial mode (6.8e3 rad/s, 1.1 kHz) lies inside the chain's bending spectrum, whose top is
the grid's zigzag mode (1.08e4 rad/s, where the discrete spectrum bunches); from EA x3 on it lies above it, and no
bending mode shares a frequency with an axial one: the threshold between x2 and x4. At 64 particles the bending
cutoff is 4x higher, so the threshold moves to EA x16-x64 (measured while building this report: EA x4 -1.5 / -1.5
rad/s on steps 2 / 3, EA x64 -6.5 / -4.0, 16 draws). What the drain does, single runs of case C ({draws} draws):

{energy}

With the dashpot on, the stiffer booms dissipate less by 2 s and keep more kinetic energy; with it off, the axial
modes hold tens of times more vibration energy (a quasi-static stretch would hold less, not more) and the
dissipation falls by about 2 J of ~4: that energy is what the dashpot drains from the bending modes. Without the
dashpot the axial modes keep it, and explicit Verlet's energy ledger drifts (13 % by 3 s at 32 particles; at 64
particles the guard stops the run at 0.65 s).

Which is physics: the dashpot is numerical (its ratio is set on the chain's top axial mode, and its equivalent
material viscosity c l0 vanishes as the mesh is refined), and the modes it reaches are the grid's highest bending
modes. So the drain is discretization, and the answer without it is the one a converged model must give: the
axial stiffness in its inextensible limit (the axial modes above the bending spectrum, where the dashpot still
quiets the chords' own rattle and touches nothing else). That is the reference's `booms.axial_stiffening`; a
stepper with inextensible chords (RATTLE) is the same limit without the cost.

### Hub contact: the first step's peak against the penalty

Today's first step follows the penalty (+-5-7 % per factor 4). The sweep ({sweep_case}, whose first release is the
shortest, {mech_replicas} draws, step 1 only), at the reference's axial stiffening and at 4x it:

{sweep}

The peak rises from the default penalty to a maximum near 16-64x and falls back at 256x and beyond, where 256x and
1024x agree within a few per cent: the stiff-contact limit exists. The bump does not move when the axial modes
move up 2x (the second half of the table), so it is not a resonance with the axial modes, as first supposed; what
sets it is still open (a candidate to test next: the regime of the contact law's quadratic onset, which ramps the
force over 10 % of the stowed thickness, against the penetration, which shrinks as the penalty grows). The
reference takes {factor:g}x the default, in the stiff limit; it shortens the explicit step by 7 % and would bound a
long step with inextensible chords at about 5e-6 s, so a long-step stepper wants contact as a constraint (an
impact law) rather than a penalty. On the reference, a further 4x still moves some later steps by 4-7 % (the
acceptance table): the later steps are not converged in the penalty at this resolution.

### Mesh

The reference at 16, 32 and 64 particles (each with its own contact penalty and axial limit), case C:

{mesh}

Step 1 moves with the mesh, and the axial limit at 64 particles costs about 100x the paper model's replica: the
mesh's convergence is what the long step has to make affordable. Until then, the mesh is the reference's open
numerical parameter, and its size is this table's difference.
"""
