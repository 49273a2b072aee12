"""Compare release schedules on ensembles: every schedule on the same imperfection draws (common random numbers),
each one's worst-step peak |hub rate| with its 95 % CI and CVaR, and its paired difference to a baseline.

``python -m sim compare SCENE --schedules case_a,case_b,case_c,FILE.toml --baseline case_c --replicas 16``
writes compare.md, compare.csv and compare.png (ranked, with CI whiskers) into ``--out``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config.scene import Scene, load_scene
from .config.schedule import parse_schedule
from .ensembles import Ensemble, ensemble
from .errors import SceneError
from .stats import cvar, estimate, paired_difference
from .tables import markdown, save_figure, write_atomic, write_csv


@dataclass
class Comparison:
    """Ensembles of several schedules on the same draws, and the baseline's name."""

    scene: Scene
    names: list[str]
    ensembles: list[Ensemble]
    baseline: str

    def rows(self) -> list[dict]:
        """One dict per schedule, ranked by mean worst-step peak: estimates in rad/s, difference to the baseline
        (paired over replicas that finished in both)."""
        def worst_peaks(ens: Ensemble) -> np.ndarray:  # NaN for a diverged replica, so replicas stay paired
            return np.array([r.worst_peak if r.status == "ok" else np.nan for r in ens.runs])

        ref = worst_peaks(self.ensembles[self.names.index(self.baseline)])
        out = []
        for name, ens in zip(self.names, self.ensembles, strict=True):
            worst = worst_peaks(ens)
            ok = np.isfinite(worst) & np.isfinite(ref)
            diff = paired_difference(worst[ok], ref[ok]) if name != self.baseline else None
            last = max((t for t, _ in ens.schedule.releases if t <= ens.t_end), default=0.0)
            rms = estimate([r.rms_hub_rate for r in ens.ok])
            out.append({"name": _label(name), "releases": len(ens.schedule.releases), "last_release_s": last,
                        "worst": estimate(worst), "cvar20": cvar(worst, 0.2), "rms": rms, "diff": diff,
                        "ref_mean": float(np.nanmean(ref[ok])) if ok.any() else np.nan,
                        "diverged": int(np.sum(~np.isfinite(worst)))})
        return sorted(out, key=lambda r: r["worst"].mean)

    def save(self, out: Path) -> list[Path]:
        out = Path(out)
        rows = self.rows()
        k = len(self.ensembles[0].runs)

        def diff_text(r):
            return "baseline" if r["diff"] is None else r["diff"].difference_text(r["ref_mean"])

        head = ["schedule", "releases", "last release [s]", "worst-step peak [rad/s] mean +- sd [95 % CI]",
                "CVaR 20 % [rad/s]", "rms hub rate [rad/s]", f"paired difference to {_label(self.baseline)} [rad/s]"]
        table = [[r["name"], r["releases"], f"{r['last_release_s']:.2f}", r["worst"].text(".2f"),
                  f"{r['cvar20']:.2f}", f"{r['rms'].mean:.2f}", diff_text(r)] for r in rows]
        e0 = self.ensembles[0]
        md = (f"# Schedules compared on {k} imperfection draws\n\nScene `{self.scene.name}`, {e0.t_end:g} s, "
              f"stepper `{e0.summary()['stepper']}`, seed {e0.seed}: every schedule ran on the same {k} draws "
              "(common random numbers), so the difference to the baseline is paired replica by replica. "
              "A difference is significant when its 95 % CI excludes zero. CVaR 20 %: mean of the worst fifth "
              "of the replicas.\n\n![compare](compare.png)\n\n" + markdown(head, table) + "\n")
        csv_rows = [[r["name"], r["releases"], r["last_release_s"], r["worst"].mean, r["worst"].sd, r["worst"].lo,
                     r["worst"].hi, r["cvar20"], r["rms"].mean,
                     *((r["diff"].mean, r["diff"].lo, r["diff"].hi) if r["diff"] else (0.0, 0.0, 0.0)),
                     r["worst"].n, r["diverged"]] for r in rows]
        paths = [write_atomic(out / "compare.md", md),
                 write_csv(out / "compare.csv", ["schedule", "releases", "last_release_s", "worst_mean", "worst_sd",
                                                 "worst_ci_lo", "worst_ci_hi", "worst_cvar20", "rms_mean", "diff_mean",
                                                 "diff_ci_lo", "diff_ci_hi", "replicas", "diverged"], csv_rows)]
        paths.append(_figure(rows, self.baseline, out / "compare.png"))
        return paths


def _label(spec: str) -> str:
    """How a schedule is named in tables: a file by its name, anything else as given."""
    return Path(spec).name if spec.endswith(".toml") else spec


def _figure(rows: list[dict], baseline: str, path: Path) -> Path:
    from .viz.plots import plt

    fig, ax = plt.subplots(figsize=(7, 0.45 * len(rows) + 1.4))
    y = np.arange(len(rows))[::-1]
    for yi, r in zip(y, rows, strict=True):
        e = r["worst"]
        color = "0.4" if r["name"] == baseline else "C0"
        ax.errorbar(e.mean, yi, xerr=[[e.mean - e.lo], [e.hi - e.mean]], fmt="o", color=color, capsize=3)
    ax.set_yticks(y, [r["name"] for r in rows], fontsize=8)
    ax.set_xlabel("worst-step peak |hub rate| [rad/s], mean and 95 % CI")
    ax.set_title(f"{rows[0]['worst'].n} draws each, the same for every schedule; grey: the baseline", fontsize=9)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, 120)
    plt.close(fig)
    return Path(path)


def compare(scene: Scene | str, schedules: list[str], baseline: str | None = None, replicas: int = 16,
            seed: int = 0, workers: int | None = None, t_end: float | None = None, progress: bool = False,
            **overrides) -> Comparison:
    """Ensembles of every schedule (names, 't:len,...' strings or TOML files) on the same draws."""
    scene = load_scene(scene)
    if not schedules:
        raise SceneError("schedules", schedules, "at least one schedule")
    baseline = schedules[0] if baseline is None else baseline
    if baseline not in schedules:
        raise SceneError("baseline", baseline, f"one of the compared schedules {list(schedules)} (add it to them)")
    names = list(dict.fromkeys(schedules))
    for name in names:
        parse_schedule(name)  # fail before any work
    ens = [ensemble(scene, name, replicas, seed, workers, t_end, progress, **overrides) for name in names]
    return Comparison(scene, names, ens, baseline)
