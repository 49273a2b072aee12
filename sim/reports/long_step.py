"""The long step against the converged reference: bias and cost of the steppers that take the axial mode out of
the step (``implicit_axial``: axial springs and dashpots implicit per boom; rigid hub contact), on the statistics.

Every row is an ensemble of cases A-C and the best schedule on the reference (sim.reports.convergence:
hinge dashpots, rigid hub contact, 32 particles) on the same imperfection draws; the reference of the comparison
is the explicit stepper at half its step. A row is unbiased on a step when its paired difference to the
reference is within 2 SE; the test detects a bias of about 2.8 SE at 5 % false alarms and 80 % power, which the
table states per row. ``python -m sim.bench long-step`` writes long_step.md and long_step.csv.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..kernels import layout as L
from ..model.assemble import build_model
from ..model.imperfections import replica_seed
from ..simulator import run_with_progress
from ..stats import DETECTABLE_SE, estimate, paired_difference
from ..tables import markdown, write_atomic, write_csv
from .convergence import (
    BEST,
    CASES,
    STIFF_CONTACT,
    Settings,
    Study,
    Variant,
    _fmt_diff,
    _mean_cell,
    _paired,
    default_contact,
    on_reference_grid,
    penalty_fields,
    reference_scene,
    run_variant,
    worst,
)
from .convergence import step_of as convergence_step

NO_CONTACT_BASE = "verlet_lanes cfl 0.45, no hub contact"
AS_RUN = "verlet_lanes cfl 0.9 (the reference as run)"


@dataclass(frozen=True)
class LongStepSettings:
    scene: str = "booms_rotatable_hub"
    replicas: int = 32
    seed: int = 200
    t_end: float = 3.0
    cfl: tuple[float, ...] = (0.1, 0.25, 0.5, 0.9)  # of the rigid-contact rows
    sweep: tuple[float, ...] = (0.25, 1.0, 4.0, 16.0, 64.0, 256.0, 1024.0, 4096.0, 16384.0)  # hub contact x default
    confirm_replicas: int = 128  # fresh draws of the case with most hub contact, the long step at the last cfl
    confirm_seed: int = 1000


QUICK = LongStepSettings(replicas=2, t_end=1.2, cfl=(0.9,), sweep=(1.0, 64.0), confirm_replicas=2)
CONFIRM_CASE = "case_a"  # its small first release keeps the most particles on the hub, where the contact rule acts


def variants(s: LongStepSettings) -> list[Variant]:
    """The half-step reference, the explicit default step (the reference as run), the explicit stepper with the
    contact penalty on its stiff plateau (what the reference's rigid contact is the limit of), and the long-step
    stepper at each cfl; then the same without hub contact."""
    scene = reference_scene(s.scene)
    out = [Variant("reference", 1.0, "reference", (("run.cfl", 0.45),)),
           Variant("explicit", 1.0, AS_RUN, ()),
           Variant("contact limit", STIFF_CONTACT, f"verlet_lanes cfl 0.9, penalty contact x{STIFF_CONTACT:g}",
                   penalty_fields(scene, STIFF_CONTACT))]
    for cfl in s.cfl:
        out.append(Variant("long step", cfl, f"implicit_axial cfl {cfl:g}",
                           (("run.stepper", "implicit_axial"), ("run.cfl", cfl))))
    off = (("hub.contact", False),)
    out.append(Variant("no contact", 1.0, NO_CONTACT_BASE, off + (("run.cfl", 0.45),)))
    out.append(Variant("no contact", 0.9, "implicit_axial cfl 0.9, no hub contact",
                       off + (("run.stepper", "implicit_axial"), ("run.cfl", 0.9))))
    return out


def run(s: LongStepSettings, cache: Path | None, progress: bool = True) -> Study:
    scene = reference_scene(s.scene)
    conv = Settings(scene=s.scene, replicas=s.replicas, seed=s.seed, t_end=s.t_end)
    study = Study(conv, scene, variants(s))
    for v in study.variants:
        for sched in study.schedules(v):
            study.runs[(v.label, sched)] = run_variant(scene, v, sched, s.replicas, s.seed, s.t_end, cache, progress)
    return study


def step_of(scene, v: Variant) -> float:
    return convergence_step(scene.replace(**v.overrides))


SWEEP_CASES = ("case_a", "case_b")  # the steps that move with the contact (case C's first step barely does)


def contact_sweep(s: LongStepSettings, cache: Path | None, progress: bool) -> list[list]:
    """The first release step of cases A and B against the hub contact penalty (explicit stepper, 16 draws, to the
    second release), against the reference's rigid contact: how the penalty reaches its limit. Rows: case,
    factor, contact frequency sqrt(k / m) rad/s, first-step peaks, paired difference to the rigid contact's, its
    mean."""
    scene = reference_scene(s.scene)
    plain = default_contact(scene)
    m_e = float(build_model(scene).mass[1])
    rows = []
    for case in SWEEP_CASES:
        t1 = on_reference_grid(scene, case).releases[1][0]  # the first step ends at the second release
        rigid = Variant("contact sweep", math.inf, "rigid contact", ())
        base = run_variant(scene, rigid, case, min(16, s.replicas), s.seed, min(t1, s.t_end), cache,
                           progress).peaks[:, 0]
        for f in s.sweep:
            v = Variant("contact sweep", f, f"contact x{f:g}", penalty_fields(scene, f))
            got = run_variant(scene, v, case, min(16, s.replicas), s.seed, min(t1, s.t_end), cache, progress)
            rows.append([case, f, math.sqrt(f * plain / m_e), got.peaks[:, 0]])
        for r in rows:
            if r[0] == case:
                r += [paired_difference(r[3], base), float(np.mean(base))]
    return rows


def limit_routes(s: LongStepSettings, cache: Path | None, progress: bool) -> list[list]:
    """The first release step of cases A and B on the sweep's draws (16, to the second release), reached several
    ways against the explicit stepper at the stiffest penalty but one of the sweep: the stiffest penalty (cfl 0.45,
    its own step); implicit_axial at the same penalty (cfl 0.9: the contact bounds its step, so the impacts are
    resolved while the backward-Euler chords damp the axial mode); rigid contact with explicit chords (the
    reference) at its step and half of it; rigid contact on the long step as its step shrinks. Rows: case, label,
    step s, first-step peaks, paired difference to the base, its mean."""
    scene = reference_scene(s.scene)
    stiff, stiffer = s.sweep[-2], s.sweep[-1]
    routes = [Variant("contact sweep", stiff, f"contact x{stiff:g}", penalty_fields(scene, stiff)),  # the sweep's
              Variant("stiff limit", stiffer, f"verlet_lanes cfl 0.45, contact x{stiffer:g}",
                      penalty_fields(scene, stiffer) + (("run.cfl", 0.45),)),
              Variant("stiff limit", stiff, f"implicit_axial cfl 0.9, contact x{stiff:g}",
                      penalty_fields(scene, stiff) + (("run.stepper", "implicit_axial"), ("run.cfl", 0.9))),
              Variant("contact sweep", math.inf, "rigid contact", ()),  # the sweep's base: its cached ensemble
              Variant("stiff limit", 0.45, "verlet_lanes cfl 0.45, rigid contact", (("run.cfl", 0.45),))]
    routes += [Variant("stiff limit", c, f"implicit_axial cfl {c:g}, rigid contact",
                       (("run.stepper", "implicit_axial"), ("run.cfl", c))) for c in s.cfl]
    names = {0: f"verlet_lanes, contact x{stiff:g} (base)", 3: "verlet_lanes cfl 0.9, rigid contact (the reference)"}
    rows = []
    for case in SWEEP_CASES:
        t1 = on_reference_grid(scene, case).releases[1][0]
        base = None
        for i, v in enumerate(routes):
            got = run_variant(scene, v, case, min(16, s.replicas), s.seed, min(t1, s.t_end), cache, progress)
            p1 = got.peaks[:, 0]
            diff = None if base is None else paired_difference(p1, base)
            base = p1 if base is None else base
            rows.append([case, names.get(i, v.label), step_of(scene, v), p1, diff, float(np.mean(base))])
    return rows


def confirm(s: LongStepSettings, cache: Path | None, progress: bool) -> list[list]:
    """CONFIRM_CASE on confirm_replicas fresh draws (confirm_seed): the long step at the last cfl against the
    half-step reference, paired, so a bias below what the study's draws resolve (about 2 %) is decided. Rows:
    step, reference mean, long-step mean, paired difference, the bias it detects (2.8 SE)."""
    scene = reference_scene(s.scene)
    ref_v, long_v = (v for v in variants(s) if v.label in ("reference", f"implicit_axial cfl {s.cfl[-1]:g}"))
    ref, got = (run_variant(scene, v, CONFIRM_CASE, s.confirm_replicas, s.confirm_seed, s.t_end, cache,
                            progress).peaks for v in (ref_v, long_v))
    rows = []
    for k in range(ref.shape[1]):
        d = _paired(got[:, k], ref[:, k])
        m = float(np.nanmean(ref[:, k]))
        rows.append([k + 1, _mean_cell(estimate(ref[:, k])), _mean_cell(estimate(got[:, k])), _fmt_diff(d, m),
                     f"{DETECTABLE_SE * d.se:.2f} ({100 * DETECTABLE_SE * d.se / m:.1f} %)"])
    return rows


def compare_rows(study: Study, base: str, labels: list[str]) -> tuple[list[list], list[list]]:
    """Per variant in labels, case and step: mean, paired difference to the variant ``base``, within 2 SE, the
    bias the test detects (2.8 SE); markdown rows and CSV rows."""
    steps = {v.label: step_of(study.scene, v) for v in study.variants if v.label in labels}
    rows, csv_rows = [], []
    for r in study.rows(base):
        label, d, m = r["variant"].label, r["diff"], r["mean"]
        if label not in labels:
            continue
        head = [label, f"{steps[label]:.3g}", r["case"], r["step"], _mean_cell(m)]
        if d is None:
            rows.append(head + ["-", "-", "-"])
            continue
        ref_mean = r["ref_mean"]
        rows.append(head + [_fmt_diff(d, ref_mean), "yes" if r["within"] else "no",
                            f"{DETECTABLE_SE * d.se:.2f} ({100 * DETECTABLE_SE * d.se / ref_mean:.1f} %)"])
        csv_rows.append([base, label, steps[label], r["case"], r["step"], m.mean, d.mean, d.lo, d.hi, d.se,
                         r["within"]])
    return rows, csv_rows


def gain_of(study: Study, label: str) -> np.ndarray:
    """Per draw, the best schedule's worst-step peak less case C's (rad/s) under one variant (NaN where either
    diverged)."""
    s = study.settings
    return worst(study.runs[(label, s.best)].peaks) - worst(study.runs[(label, s.cases[-1])].peaks)


def sub_stepped_share(s: LongStepSettings) -> list[list]:
    """The share of implicit_axial's long steps that met the hub and ran again as explicit sub-steps, per cfl and
    schedule, on the ensembles' first draw: what rigid contact costs the long step. Rows: cfl, schedule, steps,
    sub-stepped steps, sub-steps per step."""
    scene = reference_scene(s.scene).with_seed(replica_seed(s.seed, 0))
    rows = []
    for cfl in s.cfl:
        run_scene = scene.replace(**{"run.stepper": "implicit_axial", "run.cfl": cfl})
        for name in (*CASES, BEST):
            sim, _ = run_with_progress(run_scene, on_reference_grid(scene, name), s.t_end, progress=False)
            rows.append([cfl, name, sim.steps, sim.sub_stepped,
                         math.ceil(sim.dt / sim.model.params[L.P_SUB_DT] - 1e-9)])
    return rows


def report(out: Path, s: LongStepSettings = LongStepSettings(), progress: bool = True) -> Path:
    out = Path(out)
    cache = out / "long_step_runs"
    study = run(s, cache, progress)
    sweep = contact_sweep(s, cache, progress)
    routes = limit_routes(s, cache, progress)
    confirm_rows = confirm(s, cache, progress)
    ref_wall = study.cost(study.variants[1])[0]
    share_rows = [[f"{cfl:g}", name, str(n), str(k), f"{100 * k / n:.1f} %", str(sub)]
                  for cfl, name, n, k, sub in sub_stepped_share(s)]
    head = ["variant", "dt [s]", "case", "step", "mean peak [rad/s] (95 % CI)",
            "paired difference [rad/s] (95 % CI)", "within 2 SE", "detectable bias (2.8 SE)"]
    with_contact = [v.label for v in study.variants if v.parameter != "no contact"]
    rows, csv_rows = compare_rows(study, "reference", with_contact)
    rows3, csv3 = compare_rows(study, NO_CONTACT_BASE, [v.label for v in study.variants if v.parameter == "no contact"])
    best_head = ["variant", "best schedule worst-step peak [rad/s]", "case C worst-step peak",
                 "paired difference best - case C [rad/s] (95 % CI)", "that difference against the reference's",
                 "wall s per ensemble (both cores)", "vs verlet_lanes cfl 0.9"]
    best = []
    gains = {v.label: gain_of(study, v.label) for v in study.variants if (v.label, study.settings.best) in study.runs}
    for b in study.best_rows():
        v = b["variant"]
        wall = study.cost(v)[0]
        base = NO_CONTACT_BASE if v.parameter == "no contact" else "reference"
        vs_ref = "-" if v.label == base else _fmt_diff(_paired(gains[v.label], gains[base]), abs(b["diff"].mean))
        best.append([v.label, _mean_cell(b["best"]), _mean_cell(b["case"]), _fmt_diff(b["diff"], b["case_mean"]),
                     vs_ref, f"{wall:.1f}", f"{ref_wall / wall:.2f}x"])
    best_sched = study.settings.best
    per_step = []
    for v in study.variants:
        got = study.runs.get((v.label, best_sched))
        if got is not None:
            means = np.nanmean(got.peaks, axis=0)
            worst_at = np.bincount(np.nanargmax(np.where(np.isfinite(got.peaks), got.peaks, -np.inf), axis=1),
                                   minlength=got.peaks.shape[1])
            per_step.append([v.label, " / ".join(f"{m:.2f}" for m in means),
                             " / ".join(str(int(c)) for c in worst_at)])
    sweep_head = ["case", "hub contact (x default)", "contact sqrt(k/m) [rad/s]", "step 1 mean [rad/s] (95 % CI)",
                  "paired difference to rigid contact (the reference)"]
    sweep_rows = [[c, f"x{f:g}", f"{w:.3g}", _mean_cell(estimate(p1)), _fmt_diff(d, m)]
                  for c, f, w, p1, d, m in sweep]
    route_head = ["case", "route", "dt [s]", "step 1 mean [rad/s] (95 % CI)", "paired difference to the base"]
    route_rows = [[c, lab, f"{dt:.3g}", _mean_cell(estimate(p1)), "-" if d is None else _fmt_diff(d, m)]
                  for c, lab, dt, p1, d, m in routes]
    count = {}
    for r in csv_rows + csv3:
        count.setdefault((r[0], r[1]), []).append(r[10])
    reading = "\n".join(f"- {lab} against {base}: within 2 SE on {sum(ok)} of {len(ok)} case-steps."
                         for (base, lab), ok in count.items())
    model = build_model(study.scene)
    omega_ax = 2.0 * math.sqrt(model.params[L.P_EA] / model.params[L.P_L0] / float(model.mass[1]))
    for case in SWEEP_CASES:
        mine = [r for r in sweep if r[0] == case]
        low = min(mine, key=lambda r: float(np.mean(r[3])))
        stiff = [r for r in mine if r[1] >= s.sweep[-2]]
        rel = [100 * r[4].mean / r[5] for r in stiff]
        reading += (f"\n- {case}, first step: lowest at x{low[1]:g} (contact frequency {low[2]:.3g} rad/s, against the "
                    f"axial chain mode's {omega_ax:.3g} rad/s); on the stiff side (x{s.sweep[-2]:g}, x{s.sweep[-1]:g}) "
                    f"{', '.join(f'{x:+.1f}' for x in rel)} % from the reference's rigid contact.")
    write_csv(out / "long_step.csv", ["base", "variant", "dt_s", "case", "step", "mean", "diff", "diff_lo",
                                      "diff_hi", "diff_se", "within_2se"], csv_rows + csv3)
    text = f"""# The long step against the converged reference

Generated by `python -m sim.bench long-step --out docs`: the reference of docs/convergence.md (scene `{s.scene}`,
hinge dashpots, rigid hub contact, 32 particles) with its imperfections, cases A-C and
the best schedule on the reference's grid, {s.replicas} common draws (seed {s.seed}), {s.t_end:g} s, per-step peak
|hub rate|. The comparison's reference is the explicit stepper (`verlet_lanes`) at half its step (cfl 0.45).
`implicit_axial` solves the axial springs and dashpots implicitly per boom (E A kept); with rigid hub contact its
step is bounded by the bending alone, and a step whose projection holds a particle on the hub is taken again from
its start as explicit sub-steps with the axial springs (each `run.cfl` of their bound), so every impact is the
explicit stepper's, the particle's alone. The penalty row is the explicit stepper with the contact penalty on its
stiff plateau ({STIFF_CONTACT:g}x its default), what rigid contact is the limit of, with its step bounded by the
contact.
Wall times are this machine's, both cores, one ensemble per schedule, run one after another. A row is within
sampling error when |difference| < 2 SE; the smallest bias the test detects (5 % false alarms, 80 % power) is
2.8 SE, stated per row.

## Per-step means against the half-step reference

{markdown(head, rows)}
{CONFIRM_CASE} on {s.confirm_replicas} fresh draws (seed {s.confirm_seed}), where the study's draws resolve only
about 4 %: `implicit_axial` cfl {s.cfl[-1]:g} against the same reference, paired:

{markdown(["step", "reference [rad/s] (95 % CI)", f"implicit_axial cfl {s.cfl[-1]:g}",
           "paired difference [rad/s] (95 % CI)", "detectable bias (2.8 SE)"], confirm_rows)}
## Without hub contact

The same model with `hub.contact = false`: what the long step does to everything but the contact (the bending at
its step, the hinge dashpots, the implicit axial springs), against the explicit stepper at half its step:

{markdown(head, rows3)}
## The best schedule against case C, and the cost

{markdown(best_head, best)}
The best schedule's per-step means (its eleven releases) and on how many draws each step is the worst: a long step
that holds the paper's three large releases can still move one small release's peak.

{markdown(["variant", "per-step mean peak [rad/s]", "draws on which the step is the worst"], per_step)}

What the sub-steps cost: the share of `implicit_axial`'s steps that met the hub, on the first draw
(`Simulator.sub_stepped`), and the explicit sub-steps each of them takes:

{markdown(["cfl", "schedule", "steps", "sub-stepped", "share", "sub-steps per step"], share_rows)}
## The contact penalty and its rigid limit

The first release step of cases A and B (the steps that move with the contact) against the hub contact penalty,
explicit stepper, {min(16, s.replicas)} draws, to the second release, each paired with the reference's rigid contact
on the same draws:

{markdown(sweep_head, sweep_rows)}
## The stiff limit, several ways

The first step of cases A and B on the sweep's draws against the explicit stepper at x{s.sweep[-2]:g}: a 4x
stiffer penalty at half the step; `implicit_axial` at the same penalty (the contact bounds its step, so the impacts
are resolved, while its backward-Euler chords damp the axial mode: what the implicit axial springs alone change);
rigid contact with explicit chords (the reference) at its step and half of it; rigid contact on the long step as
its step shrinks (does the rigid rule converge to the penalty's limit, and how large is its step's own bias):

{markdown(route_head, route_rows)}
## Reading

{reading}
"""
    write_atomic(out / "long_step.md", text)
    return out / "long_step.md"
