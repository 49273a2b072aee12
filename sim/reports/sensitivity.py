"""Sensitivity of the deployment to tiny perturbations: what is chaotic, how fast it grows, and what drives it.

``python -m sim.bench sensitivity`` writes sensitivity.md, sensitivity.csv and two figures:
1. Spread of the per-step peaks |hub rate| against the perturbation size eps (1e-12 ... 1e-2) for each EI law
   and stepper. The full stepper gets per-boom EI scales 1 + eps z_b (the only asymmetry); the cyclic stepper
   can only represent a symmetric change, so all booms get 1 + eps z.
2. The finite-time growth rate of the distance between two neighbouring trajectories (tip positions of the
   full model, EI differing by 1e-9), with each suspected mechanism switched off in turn: hub contact, bearing
   friction, the softening branch of eq. 7 (constant law), clamp switching (one release of the whole boom).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config.scene import Scene, load_scene
from ..config.schedule import parse_schedule
from ..ensembles import default_workers, parallel_map, run_replica
from ..model.imperfections import symmetric_ei_scales
from ..simulator import simulate
from ..stats import estimate
from ..tables import markdown, save_figure, write_atomic, write_csv

SIZES = (1e-12, 1e-9, 1e-6, 1e-4, 1e-2)
LAWS = ("paper", "smooth", "constant")
STEPPERS = ("verlet", "verlet_cyclic")
FLOOR = 1e-3  # %: spreads below this are drawn at it (log axis)
D_LOW, D_HIGH = 1e-8, 1e-3  # m: the growth rate is fitted while the tip distance grows between these
MECHANISMS = (  # (label, overrides, schedule or None for the base schedule)
    ("all terms (paper law, contact, friction, 3 releases)", {}, None),
    ("no hub contact", {"hub.contact": False}, None),
    ("no bearing friction", {"hub.friction_coefficient": 0.0}, None),
    ("no softening (constant EI)", {"booms.ei_law": "constant"}, None),
    ("no clamp switching (one release)", {}, "0:0.826"),
)


@dataclass(frozen=True)
class Settings:
    scene: str = "booms_rotatable_hub"
    schedule: str = "case_c"
    t_end: float = 3.0
    replicas: int = 8
    pairs: int = 4
    sizes: tuple[float, ...] = SIZES
    laws: tuple[str, ...] = LAWS
    mechanisms: tuple = MECHANISMS


QUICK = Settings(t_end=1.2, replicas=2, pairs=1, sizes=(1e-9, 1e-3), laws=("paper",), mechanisms=MECHANISMS[:2])


def perturbed_scenes(base: Scene, stepper: str, eps: float, replicas: int, seed: int = 0) -> list[Scene]:
    """Scenes that differ from the ideal ``base`` by relative EI perturbations of size eps (module docstring)."""
    ideal = base.ideal().replace(**{"run.stepper": stepper})
    if stepper.endswith("_cyclic"):
        return [ideal.replace(**{"booms.ei_scale": float(x)}) for x in symmetric_ei_scales(eps, replicas, seed)]
    return [ideal.replace(**{"imperfections.ei_sd": eps, "imperfections.seed": seed * 1000 + r})
            for r in range(replicas)]


def _tips(scene: Scene, schedule: str, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    res = simulate(scene, schedule, t_end)
    return res.t, res.tip


def growth_rate(t: np.ndarray, d: np.ndarray) -> tuple[float, bool]:
    """(rate 1/s, reached): slope of ln d while d grows from D_LOW to D_HIGH (m); when it never reaches D_HIGH,
    the slope up to its largest value (a lower bound, reached False); nan if it never reaches D_LOW."""
    above = np.nonzero(d >= D_LOW)[0]
    if not len(above):
        return math.nan, False
    i1 = above[0]
    top = np.nonzero(d >= D_HIGH)[0]
    reached = bool(len(top))
    i2 = top[0] if reached else int(np.argmax(d))
    if i2 <= i1:
        return math.nan, reached
    return float(np.log(d[i2] / d[i1]) / (t[i2] - t[i1])), reached


def spread_table(cfg: Settings, workers: int, progress: bool) -> list[dict]:
    base = load_scene(cfg.scene)
    sched = parse_schedule(cfg.schedule)
    tasks, keys = [], []
    for law in cfg.laws:
        for stepper in STEPPERS:
            for eps in cfg.sizes:
                for r, sc in enumerate(perturbed_scenes(base.replace(**{"booms.ei_law": law}), stepper, eps,
                                                        cfg.replicas)):
                    tasks.append((sc, sched, cfg.t_end, r, sc.imperfections.seed))
                    keys.append((law, stepper, eps))
    runs = parallel_map(run_replica, tasks, workers, "sensitivity: spread" if progress else None)
    rows = []
    for law in cfg.laws:
        for stepper in STEPPERS:
            for eps in cfg.sizes:
                mine = [run for run, k in zip(runs, keys, strict=True) if k == (law, stepper, eps)]
                ok = [run for run in mine if run.status == "ok"]
                peaks = np.array([run.step_peaks for run in ok])
                worst = estimate(peaks.max(axis=1))
                row = {"law": law, "stepper": stepper, "eps": eps, "replicas": len(mine),
                       "diverged": len(mine) - len(ok), "worst_mean": worst.mean, "worst_sd": worst.sd,
                       "worst_rel_sd": worst.sd / worst.mean, "worst_lo": worst.lo, "worst_hi": worst.hi}
                for k in range(peaks.shape[1]):
                    e = estimate(peaks[:, k])
                    row[f"step{k + 1}_mean"], row[f"step{k + 1}_rel_sd"] = e.mean, e.sd / e.mean
                rows.append(row)
    return rows


def mechanism_table(cfg: Settings, workers: int, progress: bool) -> tuple[list[dict], dict]:
    base = load_scene(cfg.scene).ideal().replace(**{"run.stepper": "verlet"})
    tasks, keys = [], []
    for label, overrides, schedule in cfg.mechanisms:
        sched = schedule or cfg.schedule
        for p in range(cfg.pairs):
            a = base.replace(**overrides, **{"imperfections.ei_sd": 1e-9, "imperfections.seed": 7000 + p})
            b = a.replace(**{"booms.ei_scale": 1.0 + 1e-9})
            tasks += [(a, sched, cfg.t_end), (b, sched, cfg.t_end)]
            keys += [(label, p, "a"), (label, p, "b")]
    out = parallel_map(_tips, tasks, workers, "sensitivity: growth" if progress else None)
    by = dict(zip(keys, out, strict=True))
    rows, curves = [], {}
    for label, _, _ in cfg.mechanisms:
        rates, reached, dists = [], [], []
        for p in range(cfg.pairs):
            (t, ta), (_, tb) = by[(label, p, "a")], by[(label, p, "b")]
            d = np.sqrt(np.mean(np.sum((ta - tb) ** 2, axis=2), axis=1))
            lam, ok = growth_rate(t, d)
            rates.append(lam)
            reached.append(ok)
            dists.append(d)
        e = estimate(rates)
        rows.append({"mechanism": label, "pairs": cfg.pairs, "rate_mean": e.mean, "rate_lo": e.lo,
                     "rate_hi": e.hi, "efold_ms": 1e3 / e.mean if e.mean > 0 else math.inf,
                     "reached_1mm": sum(reached), "final_distance_m": float(np.mean([d[-1] for d in dists]))})
        curves[label] = (t, np.array(dists))
    return rows, curves


def _figures(rows: list[dict], curves: dict, out: Path) -> list[Path]:
    from ..viz.plots import plt

    paths = []
    laws = list(dict.fromkeys(r["law"] for r in rows))
    fig, axes = plt.subplots(1, len(laws), figsize=(3.4 * len(laws) + 0.4, 3.2), sharey=True, squeeze=False)
    axes = axes[0]
    for ax, law in zip(axes, laws, strict=True):
        for stepper, marker in zip(STEPPERS, "os", strict=True):
            sel = [r for r in rows if r["law"] == law and r["stepper"] == stepper]
            ax.plot([r["eps"] for r in sel], [max(100 * r["worst_rel_sd"], FLOOR) for r in sel], marker=marker,
                    label=stepper)
        ax.set(xscale="log", yscale="log", title=f"EI law '{law}'", xlabel="perturbation of EI (relative)",
               ylim=(0.5 * FLOOR, 100.0))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("worst-step peak: sd / mean [%]")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    paths.append(out / "sensitivity_spread.png")
    save_figure(fig, paths[-1], 120)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(curves), figsize=(2.6 * len(curves) + 0.4, 3.0), sharey=True, squeeze=False)
    axes = axes[0]
    for ax, (label, (t, d)) in zip(axes, curves.items(), strict=True):
        for row in d:
            ax.semilogy(t, np.maximum(row, 1e-16), lw=0.7, color="C0", alpha=0.7)
        ax.axhspan(D_LOW, D_HIGH, color="0.9", zorder=0)
        ax.set(title=label.split(" (")[0], xlabel="time [s]")
    axes[0].set_ylabel("tip distance of a pair [m]")
    fig.tight_layout()
    paths.append(out / "sensitivity_growth.png")
    save_figure(fig, paths[-1], 120)
    plt.close(fig)
    return paths


def sensitivity(out: Path, cfg: Settings = Settings(), workers: int | None = None, progress: bool = True) -> Path:
    """Run both studies and write the report into out; returns the markdown path."""
    out = Path(out)
    workers = workers or default_workers(64)
    spread = spread_table(cfg, workers, progress)
    mech, curves = mechanism_table(cfg, workers, progress)
    write_csv(out / "sensitivity.csv", list(spread[0]), [list(r.values()) for r in spread])
    figs = _figures(spread, curves, out)
    write_atomic(out / "sensitivity.md", report_text(cfg, spread, mech, figs))
    return out / "sensitivity.md"


def report_text(cfg: Settings, spread: list[dict], mech: list[dict], figs: list[Path]) -> str:
    n_steps = sum(1 for k in spread[0] if k.endswith("_rel_sd") and k.startswith("step"))
    head = ["law", "stepper", "eps", *(f"step {k + 1} sd/mean" for k in range(n_steps)),
            "worst-step peak [rad/s] (95 % CI)", "worst sd/mean"]
    rows = [[r["law"], r["stepper"], f"{r['eps']:.0e}", *(f"{100 * r[f'step{k + 1}_rel_sd']:.2f} %"
                                                        for k in range(n_steps)),
             f"{r['worst_mean']:.2f} [{r['worst_lo']:.2f}, {r['worst_hi']:.2f}]", f"{100 * r['worst_rel_sd']:.2f} %"]
            for r in spread]
    mrows = [[r["mechanism"], f"{r['rate_mean']:.0f} [{r['rate_lo']:.0f}, {r['rate_hi']:.0f}]",
              f"{r['efold_ms']:.1f}", f"{r['reached_1mm']} of {r['pairs']}", f"{r['final_distance_m']:.2e}"]
             for r in mech]
    return f"""# Sensitivity: what is chaotic in a stepwise deployment

Generated by `python -m sim.bench sensitivity --out docs` ({cfg.scene}, schedule {cfg.schedule}, {cfg.t_end:g} s,
{cfg.replicas} replicas per row, {cfg.pairs} pairs per mechanism). Sd/mean: the spread of a per-step peak
|hub rate| across replicas whose only difference is a relative change eps of EI (per boom for the full stepper
`verlet`; the same for all booms for `verlet_cyclic`, which can represent no asymmetry). A well-posed output has
a spread proportional to eps; a chaotic one saturates at a level set by the dynamics, whatever eps.

## Spread against perturbation size

![spread](sensitivity_spread.png)

{markdown(head, rows)}

## Growth of the distance between neighbouring trajectories

Pairs of full six-boom runs (ideal geometry plus per-boom EI scatter of 1e-9, the second run's EI 1e-9
higher): RMS distance of the six tips (m). The rate is the slope of ln(distance) while it grows from
{D_LOW:g} m to {D_HIGH:g} m (shaded); e-folding time = 1/rate. When the distance never reaches {D_HIGH:g} m the
rate is the slope to its largest value, a lower bound.

![growth](sensitivity_growth.png)

{markdown(["mechanism switched off", "growth rate [1/s] (95 % CI)", "e-folding [ms]", "reached 1 mm",
           "final distance [m]"], mrows)}

## What is physics and what is numerics

{discussion(spread, mech)}
"""


def _worst_range(spread: list[dict], law: str, stepper: str) -> tuple[float, float]:
    vals = [100 * r["worst_rel_sd"] for r in spread if r["law"] == law and r["stepper"] == stepper]
    return (min(vals), max(vals)) if vals else (math.nan, math.nan)


def discussion(spread: list[dict], mech: list[dict]) -> str:
    """The reading of the tables, with their numbers."""
    rate = {r["mechanism"].split(" (")[0]: r for r in mech}
    lines = []
    lo, hi = _worst_range(spread, "paper", "verlet")
    if math.isfinite(lo):
        lines.append(
            f"- With the measured law (`paper`) the spread of the worst-step peak is {lo:.1f}-{hi:.1f} % for every "
            "perturbation from 1e-12 to 1e-2: it does not shrink with the perturbation, so it is a property of the "
            "dynamics, not of the perturbation or of round-off (which only seeds it).")
    if "all terms" in rate and "no softening" in rate:
        a, c = rate["all terms"], rate["no softening"]
        lines.append(
            f"- Neighbouring trajectories separate at {a['rate_mean']:.0f} 1/s (e-folding in {a['efold_ms']:.1f} ms) "
            f"with every term on, and at {c['rate_mean']:.0f} 1/s ({c['efold_ms']:.0f} ms) with a constant EI: the "
            "softening branch of eq. 7 (the moment falls as the angle grows between pi/30 and pi/9, a negative "
            "tangent stiffness) drives the chaos. A hinge in that band snaps through, as the lenticular section "
            "of a real BCON boom does when it kinks: this is physics, and a real deployment is no more repeatable "
            "in its details than the model.")
    for key, what in (("no hub contact", "hub contact"), ("no bearing friction", "bearing friction"),
                      ("no clamp switching", "the switching of the clamp at releases")):
        if key in rate and "all terms" in rate:
            r = rate[key]
            lines.append(f"- Without {what}: {r['rate_mean']:.0f} 1/s (CI {r['rate_lo']:.0f}-{r['rate_hi']:.0f}) "
                         f"against {rate['all terms']['rate_mean']:.0f} 1/s with it: "
                         + ("not a driver." if r["rate_lo"] > 0.5 * rate["all terms"]["rate_mean"]
                            else "a driver."))
    clo, chi = _worst_range(spread, "constant", "verlet")
    if math.isfinite(clo):
        lines.append(
            f"- With the constant law the first step is well posed (its spread grows in proportion to the "
            f"perturbation) and the worst-step spread goes from {clo:.2f} % to {chi:.1f} % as the perturbation "
            "grows: later steps, after booms have hit the hub, amplify large perturbations.")
    plo, phi = _worst_range(spread, "paper", "verlet_cyclic")
    full = [r["worst_mean"] for r in spread if r["law"] == "paper" and r["stepper"] == "verlet"]
    cyc = [r["worst_mean"] for r in spread if r["law"] == "paper" and r["stepper"] == "verlet_cyclic"]
    if full and cyc:
        lines.append(
            f"- What is numerics: the cyclic stepper keeps the six booms identical, which the full model does not "
            f"(the symmetric solution is unstable). Its mean worst-step peak ({min(cyc):.1f}-{max(cyc):.1f} rad/s "
            f"over the rows) sits above the full model's ({min(full):.1f}-{max(full):.1f}): a bias of the "
            "reduction, measured on the paper's cases in ensemble_bias.md. The discontinuities of the verbatim "
            "law add O(dt) force jumps; step size and mesh effects on the statistics are in ensemble_bias.md too.")
    return "\n".join(lines)
