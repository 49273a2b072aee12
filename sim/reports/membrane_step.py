"""The membrane scene on the long step: ``implicit_axial`` (the booms' axial springs and dashpots implicit, on the
scalar loop with the membrane's springs, ties and the penalty hub contact explicit) against explicit Verlet.

With the chords out of the bound, the step is set by the membrane's own springs and the ties (model.assemble, the
Gershgorin bound), about 1.4x the explicit step of the booms' axial chords. The rows are:
- explicit Verlet at half its step: the reference;
- explicit Verlet at the default cfl: what ``auto`` runs on a membrane scene;
- ``implicit_axial`` at the default cfl.

All three play the scene's schedule on the same imperfection draws and are compared by paired differences of the
per-step and worst-step peak |hub rate|. One run of the first draw per stepper gives the ledgers: the energy balance
and angular momentum errors and the kernel's wall time per step.
``python -m sim.bench membrane-step`` writes membrane_step.md and membrane_step.csv.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config.scene import load_scene
from ..model.imperfections import replica_seed
from ..simulator import run_with_progress
from ..stats import DETECTABLE_SE, estimate
from ..tables import markdown, write_atomic, write_csv
from .convergence import Run, Variant, _fmt_diff, _mean_cell, _paired, on_reference_grid, run_variant, worst
from .machine import machine


@dataclass(frozen=True)
class MembraneStepSettings:
    scene: str = "membrane_rotatable_hub"
    schedule: str = "paper"
    replicas: int = 16
    seed: int = 300
    t_end: float = 3.0


QUICK = MembraneStepSettings(replicas=2, t_end=0.15)
REFERENCE = Variant("reference", 1.0, "verlet cfl 0.45 (reference)", (("run.stepper", "verlet"), ("run.cfl", 0.45)))
EXPLICIT = Variant("explicit", 1.0, "verlet cfl 0.9 (auto)", (("run.stepper", "verlet"),))
LONG = Variant("long step", 1.0, "implicit_axial cfl 0.9", (("run.stepper", "implicit_axial"),))
VARIANTS = (REFERENCE, EXPLICIT, LONG)


def ensembles(s: MembraneStepSettings, cache: Path | None, progress: bool) -> dict[str, Run]:
    """Each variant's ensemble of the schedule on the same draws (kept in ``cache``)."""
    scene = load_scene(s.scene)
    return {v.label: run_variant(scene, v, s.schedule, s.replicas, s.seed, s.t_end, cache, progress)
            for v in VARIANTS}


def ledgers(s: MembraneStepSettings) -> dict[str, dict]:
    """One run of the first draw per stepper at the default cfl: step, steps, kernel wall time, energy balance
    error (share of the stored energy) and angular momentum error (relative)."""
    scene = load_scene(s.scene).with_seed(replica_seed(s.seed, 0))
    out = {}
    for v in (EXPLICIT, LONG):
        sim, res = run_with_progress(scene.replace(**v.overrides), on_reference_grid(scene, s.schedule), s.t_end,
                                     progress=False)
        out[v.label] = {"dt": sim.dt, "steps": sim.steps, "kernel_s": res.wall_time,
                        "energy_error": res.energy_error(),
                        "angular_momentum_error": res.angular_momentum_error()}
    return out


def report(out: Path, s: MembraneStepSettings = MembraneStepSettings(), progress: bool = True) -> Path:
    """Run the ensembles and the ledger runs, write membrane_step.md and membrane_step.csv into ``out``."""
    out = Path(out)
    runs = ensembles(s, out / "membrane_step_runs", progress)
    led = ledgers(s)
    ref = runs[REFERENCE.label]
    rows, csv_rows = [], []
    steps = ref.peaks.shape[1]
    for v in VARIANTS:
        got = runs[v.label]
        for k in range(steps + 1):
            name = f"step {k + 1}" if k < steps else "worst step"
            g = got.peaks[:, k] if k < steps else worst(got.peaks)
            r = ref.peaks[:, k] if k < steps else worst(ref.peaks)
            m = estimate(g[np.isfinite(g)])
            if v is REFERENCE:
                rows.append([v.label, name, _mean_cell(m), "reference", "-", "-"])
                csv_rows.append([v.label, name, m.mean, m.lo, m.hi, 0.0, 0.0, 0.0, 0.0, True])
                continue
            d = _paired(g, r)
            within = bool(abs(d.mean) <= 2.0 * d.se)
            ref_mean = float(np.nanmean(r))
            rows.append([v.label, name, _mean_cell(m), _fmt_diff(d, ref_mean), "yes" if within else "no",
                         f"{DETECTABLE_SE * d.se:.2f} ({100 * DETECTABLE_SE * d.se / ref_mean:.1f} %)"])
            csv_rows.append([v.label, name, m.mean, m.lo, m.hi, d.mean, d.lo, d.hi, d.se, within])
    write_csv(out / "membrane_step.csv", ["configuration", "step", "mean", "lo", "hi", "diff", "diff_lo", "diff_hi",
                                          "diff_se", "within_2se"], csv_rows)
    base = led[EXPLICIT.label]
    cost = [[label, f"{r['dt']:.3e}", r["steps"], f"{r['kernel_s']:.1f}", f"{1e6 * r['kernel_s'] / r['steps']:.1f}",
             f"{base['kernel_s'] / r['kernel_s']:.2f}x", f"{runs[label].wall:.0f}", f"{r['energy_error']:.2e}",
             f"{r['angular_momentum_error']:.1e}"] for label, r in led.items()]
    cost.append([REFERENCE.label, "", "", "", "", "", f"{ref.wall:.0f}", "", ""])
    long_rows = [r for r in csv_rows if r[0] == LONG.label and r[1] != "worst step"]
    n_ok = sum(r[9] for r in long_rows)
    off = [f"{r[1]} {100 * r[5] / (r[2] - r[5]):+.1f} % ({abs(r[5]) / r[8]:.1f} SE)" for r in long_rows if not r[9]]
    speedup = base["kernel_s"] / led[LONG.label]["kernel_s"]
    per_step = 1e6 * (led[LONG.label]["kernel_s"] / led[LONG.label]["steps"] - base["kernel_s"] / base["steps"])
    text = f"""# The membrane scene on the long step

Generated by `python -m sim.bench membrane-step --docs` on {machine()}: scene `{s.scene}` with its imperfections,
the `{s.schedule}` schedule, {s.t_end:g} s, {s.replicas} draws (seed {s.seed}), the same draws in every row.
`implicit_axial` takes the booms' axial springs and dashpots implicitly, one tridiagonal solve along each boom;
on a membrane scene it runs on the scalar loop (`kernels/verlet.py`), where the membrane's springs, ties and
dampers and the penalty hub contact stay explicit. Its step is then bounded by the membrane's springs and the ties
(the Gershgorin bound of `model/assemble.py`), no longer by the booms' axial chords. The reference is explicit
Verlet at half its step. A row is unbiased on a step when its paired difference to the reference lies within
2 SE; the last column is the bias the test detects at 5 % false alarms with 80 % power ({DETECTABLE_SE:g} SE).

## Bias

{markdown(["configuration", "step", "mean peak [rad/s] (95 % CI)", "paired difference to the reference (95 % CI)",
           "within 2 SE", "detects"], rows)}

## Cost and ledgers

One run of the first draw per stepper at the default cfl (kernel time alone, the two runs in turn on one core),
and the wall time of each whole ensemble (worker processes on every core, run in turn).

{markdown(["configuration", "dt [s]", "steps", "kernel [s]", "us / step", "speed vs verlet cfl 0.9",
           "ensemble wall [s]", "energy balance error", "angular momentum error"], cost)}

## Reading

- `implicit_axial` is within 2 SE of the reference on {n_ok} of {len(long_rows)} release steps{
    "" if not off else " (outside: " + ", ".join(off) + ")"}, and {speedup:.2f}x as fast as the explicit stepper
  `auto` runs here: its step is {led[LONG.label]['dt'] / base['dt']:.2f}x longer, and a step costs {per_step:+.1f} us
  more, the implicit solve beside the membrane's forces, which are most of a step (docs/speed.md).
- The membrane scene runs the paper's model (no hinge dashpots, penalty hub contact), whose statistics depend on how
  the booms' axial chords are treated: there the axial dashpot drains grid-scale bending, and a 4x stiffer EA moves
  steps 2 and 3 by about 20 % (docs/convergence.md). The implicit chords damp the axial mode themselves, so on this
  model they are a slightly different model, not only a longer step; on the converged reference (boom scenes) the
  hinge dashpots take that dependence out and the long step is unbiased (docs/long_step.md).
- The energy balance closes as it does for the explicit stepper: the implicit chords book the energy their
  backward-Euler treatment takes (`kernels/constraints.py`), and the total angular momentum of the frictionless hub
  in orbit stays zero to the Newton solve's tolerance.
- `auto` keeps explicit Verlet on membrane scenes (it takes the long step only where the step is at least 4x the
  explicit one, `steppers/auto.py`); `run.stepper = "implicit_axial"` gives this table's factor where its shift is
  acceptable.
"""
    write_atomic(out / "membrane_step.md", text)
    return out / "membrane_step.md"
