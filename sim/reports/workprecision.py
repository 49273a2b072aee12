"""Work-precision: error against run time for every stepper over step sizes, and over particles per boom.

Error measures (against a reference, interpolation-free: every automatic step divides the sample interval, so
all runs sample at the same times):
- relative L2 over time of the hub rate and of the tip radii, over the first release step and the whole run;
- the relative error of the peak |hub rate| of every release step (what the environment's reward uses), of
  the final hub angle and of the final mean tip radius.
The measured EI laws (eq. 7) soften: between ~0.15 and ~0.3 rad the moment falls as the angle grows, so a
hinge passing through that band has negative stiffness and amplifies any difference at a rate near the top
bending frequency. Trajectories of the `paper` and `smooth` laws are therefore reproducible only in their
statistics (peaks, settled angle and radius), not wiggle by wiggle; the `constant` law is well posed and shows
the integrators' own convergence. The report says so next to the numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..config.scene import load_scene
from ..errors import SimulationDiverged
from ..results import Results
from ..simulator import simulate
from ..tables import markdown, save_figure, write_atomic, write_csv
from .machine import machine

REFERENCE = ("verlet_cyclic", 0.225)  # explicit stepper at a quarter of its stable step (cfl 0.9 / 4)
QUICK_SWEEP = {"verlet_cyclic": (0.9,), "rattle_cyclic": (0.4,)}
SWEEP = {  # stepper -> cfl values
    "verlet": (0.9, 0.45),
    "verlet_lanes": (0.9, 0.45),
    "verlet_cyclic": (0.9, 0.45),
    "rattle_cyclic": (0.9, 0.6, 0.4, 0.25, 0.1),
    "rattle": (0.6, 0.25),
}


@dataclass
class Point:
    law: str
    stepper: str
    cfl: float
    particles: int
    dt: float
    wall_s: float
    err_short: float  # hub rate and tip radius, 0-SHORT s (max of the two)
    err_first: float  # 0 to the second release
    err_all: float  # whole run
    err_peaks: float
    err_angle: float
    err_radius: float
    status: str


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)) / max(np.sqrt(np.mean(b**2)), 1e-300))


def _on(ref: Results, res: Results) -> np.ndarray:
    """Indices of res samples at the reference's times (both sample at multiples of sample_dt)."""
    idx = np.searchsorted(res.t, ref.t - 1e-9)
    idx = np.clip(idx, 0, len(res.t) - 1)
    if np.max(np.abs(res.t[idx] - ref.t)) > 1e-9:
        raise ValueError("runs do not share sample times; use automatic steps with one sample_dt")
    return idx


SHORT = 0.1  # s: the short horizon
MEMBRANE_LINE = ("The membrane scene has its error against run time in `docs/membrane.md` (`python -m sim.bench "
                 "work-precision --scene membrane_rotatable_hub`); `stepper = \"auto\"` with `run.tolerance` uses "
                 "the error of the first release step's peak (the `peaks` measure on one step) to choose a "
                 "stepper (`sim/steppers/auto.py`).")


def compare(ref: Results, res: Results, first_end: float) -> tuple[float, ...]:
    """(short, first step, whole run, peaks, final angle, final radius) relative errors."""
    idx = _on(ref, res)
    rate, tip = res.hub_rate[idx], res.tip_radius[idx]

    def window(mask):
        return max(_rel(rate[mask], ref.hub_rate[mask]), _rel(tip[mask], ref.tip_radius[mask]))

    pr, pm = ref.step_peaks(), res.step_peaks()
    angle_scale = max(abs(float(ref.hub_angle[-1])), 1e-12) if np.any(ref.hub_angle != 0) else 1.0
    return (window(ref.t <= SHORT), window(ref.t <= first_end), window(ref.t > -1.0),
            float(np.max(np.abs(pm - pr) / np.maximum(np.abs(pr), 1e-12))) if np.any(pr > 0) else 0.0,
            abs(float(res.hub_angle[idx][-1] - ref.hub_angle[-1])) / angle_scale,
            abs(float(res.tip_radius[idx][-1].mean() / ref.tip_radius[-1].mean() - 1.0)))


def run_point(scene: str, law: str, stepper: str, cfl: float, particles: int, ref: Results, first_end: float,
              repeats: int = 2) -> Point:
    best = None
    for _ in range(repeats):
        try:
            res = simulate(scene, stepper=stepper, **{"booms.ei_law": law, "run.cfl": cfl,
                                                     "booms.particles": particles})
        except SimulationDiverged as exc:
            return Point(law, stepper, cfl, particles, float("nan"), float("nan"), *(6 * [float("nan")]),
                         f"diverged at {exc.time:.3f} s ({exc.term})")
        if best is None or res.wall_time < best.wall_time:
            best = res
    errs = compare(ref, best, first_end)
    return Point(law, stepper, cfl, particles, best.dt, best.wall_time, *errs, "ok")


def work_precision(scene: str = "booms_rotatable_hub", laws=("constant", "paper", "smooth"),
                   out_dir: Path = Path("docs"),
                   particles_sweep=(8, 16, 32, 64), particles_ref: int = 128, sweep: dict | None = None) -> list[Point]:
    """Run the sweeps, write docs/work_precision.md, work_precision.csv and two figures; returns points."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    name = scene
    scene = load_scene(scene).ideal()  # trajectory error: the ideal geometry, where the cyclic reduction is exact
    points: list[Point] = []
    jobs = [(law, st, cfl) for law in laws for st, cfls in (sweep or SWEEP).items() for cfl in cfls]
    refs = {}
    bar = tqdm(total=len(jobs) + len(laws) * (len(particles_sweep) + 1), desc="work-precision", leave=False)
    for law in laws:
        refs[law] = simulate(scene, stepper=REFERENCE[0], **{"booms.ei_law": law, "run.cfl": REFERENCE[1]})
        bar.update()
    first_end = refs[laws[0]].releases[1].time if len(refs[laws[0]].releases) > 1 else refs[laws[0]].t[-1]
    for law, st, cfl in jobs:
        points.append(run_point(scene, law, st, cfl, 32, refs[law], first_end))
        bar.update()
    # over particles per boom: each resolution against a fine mesh, same stepper at a quarter step
    space: list[Point] = []
    for law in laws:
        fine = simulate(scene, stepper="verlet_cyclic", **{"booms.ei_law": law, "run.cfl": REFERENCE[1],
                                                          "booms.particles": particles_ref})
        for n in particles_sweep:
            for st, cfl in (("verlet_cyclic", 0.9), ("rattle_cyclic", 0.4)):
                space.append(run_point(scene, law, st, cfl, n, fine, first_end, repeats=1))
            bar.update()
    bar.close()
    _write(points, space, refs, name, first_end, particles_ref, out_dir, plt)
    return points + space


def _style(ax, ylabel: str, title: str) -> None:
    from matplotlib.ticker import NullFormatter

    ax.set(xlabel="wall time for 4 s [s]", ylabel=ylabel, title=title)
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.legend(fontsize=7)


def _write(points, space, refs, scene, first_end, particles_ref, out_dir, plt) -> None:
    fields = list(Point.__dataclass_fields__)
    write_csv(out_dir / "work_precision.csv", ["sweep", *fields],
              [[kind, *[getattr(p, f) for f in fields]] for kind, pts in (("dt", points), ("particles", space))
               for p in pts])
    laws = sorted({p.law for p in points})
    fig, axes = plt.subplots(2, len(laws), figsize=(4.5 * len(laws), 7.5), squeeze=False)
    for k, law in enumerate(laws):
        for j, (attr, label) in enumerate((("err_short", f"trajectory, 0-{SHORT:g} s"),
                                           ("err_peaks", "peak |hub rate| per step"))):
            ax = axes[j, k]
            for st in SWEEP:
                pts = [p for p in points if p.law == law and p.stepper == st and p.status == "ok"]
                if pts:
                    ax.loglog([p.wall_s for p in pts], [max(getattr(p, attr), 1e-16) for p in pts], "o-",
                              label=st)
            ax.axhline(0.01, color="0.7", lw=0.8, ls="--")
            ax.axvline(0.2, color="0.7", lw=0.8, ls=":")
            _style(ax, "relative error", f"{law} EI: {label}")
    fig.tight_layout()
    save_figure(fig, out_dir / "work_precision.png", 110)
    plt.close(fig)
    fig, axes = plt.subplots(1, len(laws), figsize=(5 * len(laws), 4), squeeze=False)
    for k, law in enumerate(laws):
        ax = axes[0, k]
        for st in ("verlet_cyclic", "rattle_cyclic"):
            pts = [p for p in space if p.law == law and p.stepper == st and p.status == "ok"]
            ax.loglog([p.wall_s for p in pts], [p.err_short for p in pts], "o-", label=st)
            for p in pts:
                ax.annotate(str(p.particles), (p.wall_s, p.err_short), fontsize=7)
        _style(ax, f"relative error vs {particles_ref} particles", f"{law} EI: over particles per boom (0-{SHORT:g} s)")
    fig.tight_layout()
    save_figure(fig, out_dir / "work_precision_particles.png", 110)
    plt.close(fig)
    lines = [
        "# Work-precision: error against run time",
        "",
        "**Trajectory error is defined only for the well-posed `constant` law**: with the measured laws the "
        "deployment is chaotic and steppers are judged by the bias of their ensemble statistics, in "
        "`ensemble_bias.md` (`python -m sim.bench bias`); error against run time on those statistics, for every "
        "numerical parameter of the model (mesh, contact penalty, axial stiffness, step), is `convergence.md` "
        "(`python -m sim.bench convergence`). This report runs the ideal (symmetric) geometry.",
        "",
        f"Scene `{scene}`, paper schedule (Table 2), 4 s, 32 particles per boom unless stated. Reference: the "
        f"explicit velocity Verlet stepper (`{REFERENCE[0]}`, exact under the scene's six-fold symmetry) at a "
        f"quarter of its stable step (cfl {REFERENCE[1]}). Wall time is the integration time of one 4-s run "
        f"on one core (best of two), kernels compiled beforehand, measured on {machine()}. Errors are relative "
        "L2 over time "
        f"(`first`: the first release step, 0-{first_end:g} s; `all`: 0-4 s) of the hub rate and of the six tip "
        "radii, and the largest relative error of the peak |hub rate| of a release step (the reward's measure).",
        "",
        "**Sensitivity.** The measured laws (`paper`, `smooth`) soften: between ~0.15 and ~0.3 rad the "
        "moment falls as the bending angle grows, and the stowed hinges (0.23-0.38 rad) unroll through that "
        "band. A hinge there has negative stiffness and amplifies any difference (round-off, step size) at a "
        "rate near the top bending frequency, so two runs agree only in their statistics: per-step peaks, "
        "final hub angle and radius. Their trajectory errors saturate at O(1) within tens of milliseconds for "
        "every stepper, the reference's own half step included. The `constant` law is well posed and "
        "shows the integrators' convergence. The discontinuous `paper` law also adds O(dt) force jumps at "
        "pi/30 and pi/9.",
        "",
        MEMBRANE_LINE,
        "",
        markdown(["law", "stepper", "cfl", "dt [s]", "wall [s]", f"0-{SHORT:g} s", "first step", "all", "peaks",
                  "final angle", "final radius", "status"],
                 [[p.law, p.stepper, p.cfl, f"{p.dt:.3g}", f"{p.wall_s:.3f}", f"{p.err_short:.2e}",
                   f"{p.err_first:.2e}", f"{p.err_all:.2e}", f"{p.err_peaks:.2e}", f"{p.err_angle:.2e}",
                   f"{p.err_radius:.2e}", p.status]
                  for p in points]),
    ]
    lines += ["", f"## Over particles per boom (against {particles_ref} particles)", "",
              markdown(["law", "stepper", "particles", "dt [s]", "wall [s]", f"0-{SHORT:g} s", "peaks",
                        "final angle", "final radius"],
                       [[p.law, p.stepper, p.particles, f"{p.dt:.3g}", f"{p.wall_s:.3f}", f"{p.err_short:.2e}",
                         f"{p.err_peaks:.2e}", f"{p.err_angle:.2e}", f"{p.err_radius:.2e}"] for p in space])]
    lines += ["", "![error against wall time](work_precision.png)", "",
              "![error over particles per boom](work_precision_particles.png)", ""]
    write_atomic(out_dir / "work_precision.md", "\n".join(lines))
