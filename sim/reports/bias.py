"""Ensemble bias of the fast paths against the reference: the accuracy measure of a chaotic deployment.

Single trajectories of the measured EI laws are not reproducible (docs/sensitivity.md), so a stepper, step or
mesh is accurate when the statistics of its ensemble agree with the reference ensemble's within their sampling
error. Reference: full six-boom explicit Verlet at half the default step (cfl 0.45), 32 particles per boom.
Every configuration runs the same imperfection draws (common random numbers) and is compared by the paired
difference of its per-step mean peaks |hub rate|; the cyclic stepper cannot carry per-boom imperfections, so its
ensemble perturbs the EI of all booms alike (same relative sd) and is compared unpaired (Welch).
``python -m sim.bench bias`` writes ensemble_bias.md, ensemble_bias.csv and ensemble_bias.png.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config.scene import load_scene
from ..config.schedule import parse_schedule
from ..ensembles import default_workers, ensemble, parallel_map, run_replica
from ..stats import Estimate, estimate, paired_difference, welch_difference
from ..tables import markdown, write_atomic, write_csv

TOLERANCE = 0.02  # relative bias accepted when the sampling error is smaller than this


@dataclass(frozen=True)
class Config:
    label: str
    stepper: str = "verlet"
    cfl: float = 0.9
    particles: int = 32
    cases: tuple[str, ...] = ("case_a", "case_b", "case_c")
    replicas: int | None = None  # None: the study's


REFERENCE = Config("reference: verlet cfl 0.45", cfl=0.45)
CONFIGS = (
    Config("auto (verlet cfl 0.9)"),
    Config("verlet_cyclic cfl 0.9", stepper="verlet_cyclic"),
    Config("rattle cfl 0.6", stepper="rattle", cfl=0.6),
    Config("verlet cfl 0.9, 64 particles", particles=64),
    Config("verlet cfl 0.9, 128 particles", particles=128, cases=("case_c",), replicas=8),
)
QUICK = (CONFIGS[0], CONFIGS[1])


def _peaks_full(cfg: Config, case: str, replicas: int, seed: int, t_end: float, scene: str,
                progress: bool) -> np.ndarray:
    ens = ensemble(scene, case, replicas=replicas, seed=seed, t_end=t_end, progress=progress,
                   **{"run.stepper": cfg.stepper, "run.cfl": cfg.cfl, "booms.particles": cfg.particles})
    rows = [r.step_peaks if r.status == "ok" else np.full(3, np.nan) for r in ens.runs]
    return np.array(rows)


def _peaks_cyclic(cfg: Config, case: str, replicas: int, seed: int, t_end: float, scene: str,
                  progress: bool) -> np.ndarray:
    base = load_scene(scene)
    sd = base.imperfections.ei_sd
    ideal = base.ideal().replace(**{"run.stepper": cfg.stepper, "run.cfl": cfg.cfl,
                                    "booms.particles": cfg.particles})
    z = np.clip(np.random.default_rng(seed).standard_normal(replicas), -3, 3)
    sched = parse_schedule(case)
    tasks = [(ideal.replace(**{"booms.ei_scale": 1.0 + sd * float(x)}), sched, t_end, r, 0)
             for r, x in enumerate(z)]
    runs = parallel_map(run_replica, tasks, default_workers(replicas), f"{cfg.label} {case}" if progress else None)
    return np.array([r.step_peaks if r.status == "ok" else np.full(3, np.nan) for r in runs])


def peaks(cfg: Config, case: str, replicas: int, seed: int, t_end: float, scene: str, progress: bool,
          cache: Path | None = None) -> np.ndarray:
    """(replicas, steps) peaks of one configuration and case; kept in ``cache`` (a folder) so an interrupted
    report resumes where it stopped (the file name holds everything the numbers depend on)."""
    n = cfg.replicas or replicas
    key = hashlib.sha256(repr((cfg, case, n, seed, t_end, repr(load_scene(scene)))).encode()).hexdigest()[:16]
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
    refs = {case: peaks(REFERENCE, case, replicas, seed, t_end, scene, progress, cache) for case in cases}
    rows, csv_rows, plot = [], [], {}
    for case in cases:
        ref = refs[case]
        plot.setdefault(case, []).append((REFERENCE.label, [estimate(ref[:, k]) for k in range(ref.shape[1])]))
        for k in range(ref.shape[1]):
            e = estimate(ref[:, k])
            rows.append([case, k + 1, REFERENCE.label, f"{e.mean:.2f} [{e.lo:.2f}, {e.hi:.2f}]", "", "",
                         f"{len(ref)}"])
            csv_rows.append([case, k + 1, REFERENCE.label, e.mean, e.lo, e.hi, 0.0, 0.0, 0.0, len(ref), 0, "ref"])
        for cfg in configs:
            if case not in cfg.cases:
                continue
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
                                 verdict])
    header = ["case", "step", "configuration", "mean peak [rad/s] (95 % CI)",
              "difference to reference [rad/s] (95 % CI)", f"within max({100 * TOLERANCE:g} %, 2 SE)",
              "replicas"]
    write_csv(out / "ensemble_bias.csv", ["case", "step", "configuration", "mean", "lo", "hi", "diff", "diff_lo",
                                          "diff_hi", "replicas", "diverged", "verdict"], csv_rows)
    _figure(plot, out / "ensemble_bias.png")
    write_atomic(out / "ensemble_bias.md", _text(markdown(header, rows), replicas, seed, t_end, scene))
    return out / "ensemble_bias.md"


def _figure(plot: dict, path: Path) -> None:
    from ..viz.plots import plt

    fig, axes = plt.subplots(1, len(plot), figsize=(4.2 * len(plot), 3.6), sharey=True, squeeze=False)
    for ax, (case, series) in zip(axes[0], plot.items(), strict=True):
        for j, (label, ests) in enumerate(series):
            x = np.arange(1, len(ests) + 1) + 0.1 * (j - len(series) / 2)
            y = [e.mean for e in ests]
            err = [[e.mean - e.lo for e in ests], [e.hi - e.mean for e in ests]]
            ax.errorbar(x, y, yerr=err, fmt="o", ms=4, capsize=3, label=label)
        ax.set(title=case, xlabel="release step", xticks=[1, 2, 3])
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("peak |hub rate| [rad/s], mean and 95 % CI")
    axes[0, -1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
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
discretization's effect on the statistics, not a stepper's error.

![bias](ensemble_bias.png)

{table}
"""
