"""Ensemble bias of the fast paths against the reference: the accuracy measure of a chaotic deployment.

Single trajectories of the measured EI laws are not reproducible (docs/sensitivity.md), so a stepper, step or
mesh is accurate when the statistics of its ensemble agree with the reference ensemble's within their sampling
error. Reference: full six-boom explicit Verlet at half the default step (cfl 0.45), 32 particles per boom.
Every configuration runs the same imperfection draws (common random numbers) and is compared by the paired
difference of its per-step mean peaks |hub rate|; the cyclic stepper cannot carry per-boom imperfections, so its
ensemble perturbs the EI of all booms alike (same relative sd) and is compared unpaired (Welch). Rows on the
converged reference model (hinge dashpots, rigid hub contact: reports.convergence.reference_scene), where ``auto``
takes the long step, are compared with that model's explicit stepper at half the default step.
``python -m sim.bench bias`` writes ensemble_bias.md, ensemble_bias.csv and ensemble_bias.png.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config.scene import load_scene
from ..config.schedule import parse_schedule
from ..ensembles import default_workers, ensemble, parallel_map, run_replica
from ..model.imperfections import symmetric_ei_scales
from ..stats import Estimate, estimate, paired_difference, welch_difference
from ..tables import markdown, save_figure, write_atomic, write_csv
from .convergence import code_digest, reference_scene

TOLERANCE = 0.02  # relative bias accepted when the sampling error is smaller than this
POWER_SE = 0.84  # a bias this many SE beyond the test's threshold fails it with 80 % power (normal quantile)


@dataclass(frozen=True)
class Config:
    label: str
    stepper: str = "verlet"
    cfl: float = 0.9
    particles: int = 32
    cases: tuple[str, ...] = ("case_a", "case_b", "case_c")
    replicas: int | None = None  # None: the study's
    youngs_scale: float = 1.0  # booms.youngs_modulus x this: axial stiffness scaling (longer stable steps)
    reference_model: bool = False  # on reports.convergence.reference_scene, against REFERENCE_MODEL


REFERENCE = Config("reference: verlet cfl 0.45", cfl=0.45)
REFERENCE_MODEL = Config("reference model: verlet_lanes cfl 0.45", stepper="verlet_lanes", cfl=0.45, replicas=32,
                         reference_model=True)


CONFIGS = (
    Config("verlet cfl 0.9"),
    Config("auto (verlet_lanes cfl 0.9)", stepper="verlet_lanes"),
    Config("verlet_cyclic cfl 0.9", stepper="verlet_cyclic"),
    Config("rattle cfl 0.6", stepper="rattle", cfl=0.6),
    Config("verlet cfl 0.9, 64 particles", particles=64),
    Config("verlet cfl 0.9, 128 particles", particles=128, cases=("case_c",), replicas=8),
    Config("verlet_lanes cfl 0.9, E x0.1 (3.1x step)", stepper="verlet_lanes", youngs_scale=0.1),
    Config("reference model: verlet_lanes cfl 0.9", stepper="verlet_lanes", replicas=32, reference_model=True),
    Config("reference model: implicit_axial cfl 0.9 (auto)", stepper="implicit_axial", replicas=32,
           reference_model=True),
)
QUICK = (CONFIGS[1], CONFIGS[2])


def reference_of(cfg: Config) -> Config:
    """The configuration a row is compared with: the explicit stepper at half the step on the row's model."""
    return REFERENCE_MODEL if cfg.reference_model else REFERENCE


def _peaks_full(cfg: Config, case: str, replicas: int, seed: int, t_end: float, scene: str,
                progress: bool) -> np.ndarray:
    fields = {"run.stepper": cfg.stepper, "run.cfl": cfg.cfl, "booms.particles": cfg.particles}
    if cfg.youngs_scale != 1.0:
        fields["booms.youngs_modulus"] = cfg.youngs_scale * load_scene(scene).booms.youngs_modulus
    model = reference_scene(scene) if cfg.reference_model else load_scene(scene)
    ens = ensemble(model, case, replicas=replicas, seed=seed, t_end=t_end, progress=progress, **fields)
    rows = [r.step_peaks if r.status == "ok" else np.full(3, np.nan) for r in ens.runs]
    return np.array(rows)


def _peaks_cyclic(cfg: Config, case: str, replicas: int, seed: int, t_end: float, scene: str,
                  progress: bool) -> np.ndarray:
    base = load_scene(scene)
    sd = base.imperfections.ei_sd
    ideal = base.ideal().replace(**{"run.stepper": cfg.stepper, "run.cfl": cfg.cfl,
                                    "booms.particles": cfg.particles})
    sched = parse_schedule(case)
    tasks = [(ideal.replace(**{"booms.ei_scale": float(x)}), sched, t_end, r, 0)
             for r, x in enumerate(symmetric_ei_scales(sd, replicas, seed))]
    runs = parallel_map(run_replica, tasks, default_workers(replicas), f"{cfg.label} {case}" if progress else None)
    return np.array([r.step_peaks if r.status == "ok" else np.full(3, np.nan) for r in runs])


def peaks(cfg: Config, case: str, replicas: int, seed: int, t_end: float, scene: str, progress: bool,
          cache: Path | None = None) -> np.ndarray:
    """(replicas, steps) peaks of one configuration and case; kept in ``cache`` (a folder) so an interrupted
    report resumes where it stopped (the file name holds everything the numbers depend on)."""
    n = cfg.replicas or replicas
    key = hashlib.sha256(repr((cfg, case, n, seed, t_end, repr(load_scene(scene)), code_digest())).encode()
                         ).hexdigest()[:16]
    path = None if cache is None else Path(cache) / f"{case}-{key}.npy"
    if path is not None and path.exists():
        return np.load(path)
    fn = _peaks_cyclic if cfg.stepper.endswith("_cyclic") else _peaks_full
    got = fn(cfg, case, n, seed, t_end, scene, progress)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.save(path, got)
    return got


def compare(cfg: Config, got: np.ndarray, ref: np.ndarray) -> list[tuple[Estimate, Estimate, bool]]:
    """Per step: (the config's mean, its difference to the reference, within max(2 %, 2 SE))."""
    out = []
    paired = not cfg.stepper.endswith("_cyclic")
    n = min(len(got), len(ref))  # replica r has the same draws in every full-model ensemble of the same seed
    for k in range(ref.shape[1]):
        g, r = got[:, k], ref[:, k]
        ok = np.isfinite(g[:n]) & np.isfinite(r[:n])
        if paired and ok.sum() >= 2:
            g, r = g[:n][ok], r[:n][ok]
            d = paired_difference(g, r)
        elif np.isfinite(g).sum() >= 2:
            d = welch_difference(g, r)
        else:
            out.append((estimate(g), Estimate(np.nan, np.nan, 0, np.nan, np.nan), False))
            continue
        out.append((estimate(g), d, abs(d.mean) <= max(TOLERANCE * float(np.nanmean(r)), 2.0 * d.se)))
    return out


def bias_report(out: Path, replicas: int = 16, seed: int = 0, t_end: float = 3.0,
                scene: str = "booms_rotatable_hub", configs=CONFIGS, progress: bool = True) -> Path:
    out = Path(out)
    cases = sorted({c for cfg in configs for c in cfg.cases})
    cache = out / "ensemble_bias_runs"
    bases = list(dict.fromkeys(reference_of(cfg) for cfg in configs))
    rows, csv_rows, plot = [], [], {}
    for case in cases:
        refs = {}
        for base in bases:
            ref = refs[base] = peaks(base, case, replicas, seed, t_end, scene, progress, cache)
            plot.setdefault(case, []).append((base.label, [estimate(ref[:, k]) for k in range(ref.shape[1])]))
            for k in range(ref.shape[1]):
                e = estimate(ref[:, k])
                rows.append([case, k + 1, base.label, f"{e.mean:.2f} [{e.lo:.2f}, {e.hi:.2f}]", "", "",
                             f"{len(ref)}"])
                csv_rows.append([case, k + 1, base.label, e.mean, e.lo, e.hi, 0.0, 0.0, 0.0, len(ref), 0, "ref",
                                 0.0])
        for cfg in configs:
            if case not in cfg.cases:
                continue
            ref = refs[reference_of(cfg)]
            got = peaks(cfg, case, replicas, seed, t_end, scene, progress, cache)
            n_div = int(np.sum(~np.isfinite(got).all(axis=1)))
            res = compare(cfg, got, ref)
            plot[case].append((cfg.label, [m for m, _, _ in res]))
            for k, (m, d, ok) in enumerate(res):
                rel = d.mean / np.nanmean(ref[:, k])
                verdict = "unbiased" if ok else ("biased" if np.isfinite(d.mean) else "no result")
                rows.append([case, k + 1, cfg.label, f"{m.mean:.2f} [{m.lo:.2f}, {m.hi:.2f}]",
                             f"{d.mean:+.2f} [{d.lo:+.2f}, {d.hi:+.2f}] ({100 * rel:+.1f} %)", verdict,
                             f"{m.n}" + (f" ({n_div} diverged)" if n_div else "")])
                csv_rows.append([case, k + 1, cfg.label, m.mean, m.lo, m.hi, d.mean, d.lo, d.hi, m.n, n_div,
                                 verdict, d.se])
    header = ["case", "step", "configuration", "mean peak [rad/s] (95 % CI)",
              "difference to reference [rad/s] (95 % CI)", f"within max({100 * TOLERANCE:g} %, 2 SE)",
              "replicas"]
    write_csv(out / "ensemble_bias.csv", ["case", "step", "configuration", "mean", "lo", "hi", "diff", "diff_lo",
                                          "diff_hi", "replicas", "diverged", "verdict", "diff_se"], csv_rows)
    _figure(plot, out / "ensemble_bias.png")
    text = _text(markdown(header, rows), replicas, seed, t_end, scene) + "\n" + reading(csv_rows, plot)
    write_atomic(out / "ensemble_bias.md", text)
    return out / "ensemble_bias.md"


def reading(csv_rows: list[list], plot: dict) -> str:
    """What the table says, in numbers: steps unbiased per configuration, and the mesh's convergence."""
    lines = ["## Reading", ""]
    labels = list(dict.fromkeys(r[2] for r in csv_rows if r[11] != "ref"))
    for label in labels:
        mine = [r for r in csv_rows if r[2] == label]
        ok = sum(r[11] == "unbiased" for r in mine)
        div = max((r[10] for r in mine), default=0)
        rel = [100 * r[6] / (r[3] - r[6]) for r in mine if np.isfinite(r[6]) and r[3] != r[6]]
        span = f"; differences {min(rel):+.1f} to {max(rel):+.1f} %" if rel else ""
        sens = [100 * (max(TOLERANCE * (r[3] - r[6]), 2.0 * r[12]) + POWER_SE * r[12]) / (r[3] - r[6])
                for r in mine if np.isfinite(r[12]) and r[3] != r[6]]
        span += (f"; it detects a bias of {float(np.median(sens)):.1f} % with 80 % power (median over the "
                 "case-steps)" if sens else "")
        lines.append(f"- {label}: unbiased on {ok} of {len(mine)} case-steps{span}"
                     + (f"; {div} of its replicas diverged (the guard stopped them)" if div else "") + ".")
    for case, series in plot.items():
        by = dict(series)
        keys = [k for k in by if "particles" in k]
        ref = by.get(REFERENCE.label)
        if ref is None or len(keys) < 2:
            continue
        m64, m128 = by[keys[0]], by[keys[1]]
        d1 = [100 * (b.mean - a.mean) / a.mean for a, b in zip(ref, m64, strict=True)]
        d2 = [100 * (b.mean - a.mean) / a.mean for a, b in zip(m64, m128, strict=True)]
        lim = [c.mean + (c.mean - b.mean) / 3.0 for b, c in zip(m64, m128, strict=True)]
        ratio = float(np.sum(np.abs(d2)) / max(np.sum(np.abs(d1)), 1e-300))
        lines.append(
            f"- Mesh, {case}: 32 -> 64 particles moves the per-step means by "
            f"{', '.join(f'{x:+.1f}' for x in d1)} %, 64 -> 128 by {', '.join(f'{x:+.1f}' for x in d2)} %: "
            f"the second differences are {ratio:.0%} of the first (order {np.log2(1 / ratio):.1f}), so the "
            f"statistics converge, toward about {', '.join(f'{x:.1f}' for x in lim)} rad/s (Richardson with "
            "order 2). The paper's 32-particle "
            "model is the reference of every other row; its discretization is a modelling error of its own, of the "
            "size of the first differences.")
    return "\n".join(lines) + "\n"


def figure_from_csv(csv_path: Path, path: Path) -> None:
    """Redraw the figure from ensemble_bias.csv (its means and CIs), without running the ensembles again."""
    import csv

    plot: dict = {}
    with open(csv_path) as fh:
        for r in csv.DictReader(fh):
            series = plot.setdefault(r["case"], {}).setdefault(r["configuration"], {})
            series[int(r["step"])] = Estimate(float(r["mean"]), math.nan, int(r["replicas"]), float(r["lo"]),
                                              float(r["hi"]))
    _figure({case: [(label, [by[k] for k in sorted(by)]) for label, by in s.items()] for case, s in plot.items()},
            path)


def _figure(plot: dict, path: Path) -> None:
    """One panel per case; one colour per configuration, the same in every panel."""
    from ..viz.plots import plt

    fig, axes = plt.subplots(1, len(plot), figsize=(4.2 * len(plot), 3.6), sharey=True, squeeze=False)
    labels = list(dict.fromkeys(label for series in plot.values() for label, _ in series))
    cmap = plt.get_cmap("tab10" if len(labels) <= 10 else "tab20")
    colour = {label: cmap(k) for k, label in enumerate(labels)}  # one colour per series across the panels
    for ax, (case, series) in zip(axes[0], plot.items(), strict=True):
        for label, ests in series:
            j = labels.index(label)
            x = np.arange(1, len(ests) + 1) + 0.08 * (j - len(labels) / 2)
            y = [e.mean for e in ests]
            err = [[e.mean - e.lo for e in ests], [e.hi - e.mean for e in ests]]
            ax.errorbar(x, y, yerr=err, fmt="o", ms=4, capsize=3, label=label, color=colour[label])
        ax.set(title=case, xlabel="release step", xticks=[1, 2, 3])
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("peak |hub rate| [rad/s] (mean, 95 % CI)")
    legend = {}
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(lab, h)
    fig.legend(list(legend.values()), list(legend), loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    save_figure(fig, path, 120)
    plt.close(fig)


def _text(table: str, replicas: int, seed: int, t_end: float, scene: str) -> str:
    return f"""# Ensemble bias: which fast path gives the reference's statistics

Generated by `python -m sim.bench bias --out docs`: scene `{scene}` with its imperfections (per-boom EI sd 3 %,
stowage phase 5 mrad and radius 0.1 mm, release delays 2 ms), the paper's cases A-C (Table 4), {t_end:g} s,
{replicas} replicas (seed {seed}) unless the row says otherwise. The reference is the full six-boom explicit
Verlet at half the default step (cfl 0.45, 32 particles per boom). A configuration is unbiased on a step when the
difference of its mean peak |hub rate| to the reference's is within max({100 * TOLERANCE:g} % of the mean, 2
standard errors of the difference); paired over the same draws for full-model configurations, Welch for the
cyclic stepper (which cannot carry per-boom imperfections: its replicas scale the EI of all booms alike). Rows
with more particles compare a finer mesh with the 32-particle reference: their difference is the
discretization's effect on the statistics, not a stepper's error. `verlet_lanes` (what `auto` runs for booms and
hub) is the reference's scheme and forces on the lane kernel: its trajectories leave the reference's within ~40 ms
by the growth of round-off alone, so this comparison is the only one that can say it is the same model. The `E x0.1`
row scales the booms' axial stiffness down tenfold, a common way to lengthen an explicit step (here 3.1x): it is
a different model, and this table is where it shows whether the answer changes. The "reference model" rows run
the converged reference (hinge dashpots and rigid hub contact, docs/convergence.md) on 32 draws, where `auto`
takes the long step (`implicit_axial`, whose steps that meet the hub are taken as explicit sub-steps): they are
compared with that model's explicit stepper at half the default step, `verlet_lanes` cfl 0.45 (the scalar
`verlet` has no rigid contact).

![bias](ensemble_bias.png)

{table}
"""
