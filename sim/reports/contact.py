"""docs/contact.md: how often and where booms meet, what contact does to the per-step peaks and to the
step-3 shrink of the tip radius, with and without the membrane, and what it costs.

Every configuration runs the same imperfection draws (common random numbers); effects are paired differences
with 95 % CIs. Cost is the ratio of stepping-kernel time per simulated second, contact on to off, over the same
draws (both runs of a pair in the same worker, one after the other).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config.scene import load_scene
from ..ensembles import default_workers, parallel_map
from ..errors import SimulationDiverged
from ..model.imperfections import replica_seed
from ..simulator import simulate
from ..stats import estimate, paired_difference, welch_difference
from ..tables import markdown, write_atomic, write_csv
from .membrane import shrink_after

SHRINK_RELEASE = 2.3  # s: the paper schedule's third release


@dataclass(frozen=True)
class Case:
    label: str
    scene: str
    contact: dict  # overrides of the contact-on run


CASES = (
    Case("booms, boom-boom contact", "booms_rotatable_hub", {"contact.booms": True}),
    Case("membrane, all contacts", "membrane_rotatable_hub",
         {"contact.booms": True, "contact.membrane_hub": True, "contact.membrane_booms": True}),
)


OTHER_SCENES = (  # bundled scenes outside CASES: interpenetration only (a fixed hub has no rate to compare)
    ("booms_fixed_hub", {"contact.booms": True}),
    ("membrane_fixed_hub", {"contact.booms": True, "contact.membrane_hub": True, "contact.membrane_booms": True}),
    ("cantilever", {"contact.booms": True}),
)


def _penetration(scene_name: str, overrides: dict, seed: int, t_end: float) -> tuple[float, float]:
    """Largest boom-boom, membrane-hub and membrane-boom interpenetration of one run, fractions of the boom
    thickness."""
    scene = load_scene(scene_name).replace(**overrides)
    if not scene.imperfections.ideal:
        scene = scene.with_seed(seed)
    info = simulate(scene, t_end=min(t_end, scene.run.t_end)).contact_info
    return (info["boom_max_penetration_of_thickness"], info["membrane_hub_max_penetration_of_thickness"],
            info["membrane_boom_max_penetration_of_thickness"])


def _run(scene_name: str, overrides: dict, seed: int, t_end: float) -> dict:
    """One replica with and without contact: peaks, step-3 shrink, contact counters, kernel seconds."""
    base = load_scene(scene_name).with_seed(seed)
    out = {}
    for key, ov in (("off", {}), ("on", overrides)):
        try:
            res = simulate(base.replace(**ov) if ov else base, t_end=t_end)
        except SimulationDiverged as exc:
            out[key] = {"error": str(exc)}
            continue
        out[key] = {"peaks": res.step_peaks(), "shrink": shrink_after(res, SHRINK_RELEASE), "wall": res.wall_time,
                    "steps": res.steps, "contact": res.contact_info}
    return out


def contact_report(out: Path, replicas: int = 8, seed: int = 0, t_end: float = 4.0, workers: int | None = None,
                   cases: tuple[Case, ...] = CASES) -> Path:
    """Run every case on ``replicas`` draws, write contact.md and contact.csv into out."""
    out.mkdir(parents=True, exist_ok=True)
    seeds = [replica_seed(seed, r) for r in range(replicas)]
    csv_rows, sections, shrink_rows, cost_rows = [], [], [], []
    shrinks: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for case in cases:
        runs = parallel_map(_run, [(case.scene, case.contact, s, t_end) for s in seeds],
                            workers or default_workers(replicas), f"contact: {case.label}")
        ok = [r for r in runs if "peaks" in r["off"] and "peaks" in r["on"]]
        failed = len(runs) - len(ok)
        off = np.array([r["off"]["peaks"] for r in ok])
        on = np.array([r["on"]["peaks"] for r in ok])
        rows = []
        for k in range(off.shape[1]):
            d = paired_difference(on[:, k], off[:, k])
            ref = estimate(off[:, k])
            rows.append([f"step {k + 1}", estimate(off[:, k]).text(".2f"), estimate(on[:, k]).text(".2f"),
                         d.difference_text(ref.mean)])
            csv_rows.append([case.label, f"step {k + 1}", "peak_rad_s", ref.mean, ref.lo, ref.hi,
                             estimate(on[:, k]).mean, d.mean, d.lo, d.hi])
        s_off = np.array([r["off"]["shrink"] for r in ok]) * 1e3
        s_on = np.array([r["on"]["shrink"] for r in ok]) * 1e3
        ds = paired_difference(s_on, s_off)
        shrink_rows.append([case.scene, estimate(s_off).text(".1f"), estimate(s_on).text(".1f"),
                            ds.difference_text(float(np.mean(s_off)))])
        csv_rows.append([case.label, "step 3", "shrink_mm", float(np.mean(s_off)), estimate(s_off).lo,
                         estimate(s_off).hi, float(np.mean(s_on)), ds.mean, ds.lo, ds.hi])
        info = [r["on"]["contact"] for r in ok]
        steps_on = np.array([r["on"]["steps"] for r in ok])
        boom_frac = np.array([i["boom_contact_steps"] for i in info]) / steps_on
        pen = np.array([i["boom_max_penetration_of_thickness"] for i in info])
        mpen = np.array([i["membrane_hub_max_penetration_of_thickness"] for i in info])
        mem_frac = np.array([i["membrane_hub_contact_steps"] for i in info]) / steps_on
        bpen = np.array([i["membrane_boom_max_penetration_of_thickness"] for i in info])
        b_frac = np.array([i["membrane_boom_contact_steps"] for i in info]) / steps_on
        armed = np.array([i["membrane_nodes_armed"] for i in info])
        where = np.sum([i["boom_contacts_by_particle"] for i in info], axis=0)
        n = len(where)
        thirds = [where[: n // 3].sum(), where[n // 3: 2 * n // 3].sum(), where[2 * n // 3:].sum()]
        total = max(sum(thirds), 1)
        cost = np.array([r["on"]["wall"] / r["off"]["wall"] for r in ok])
        shrinks[case.scene] = (s_off, s_on)
        cost_rows.append([case.label, f"{np.mean(cost):.2f}x (range {cost.min():.2f}-{cost.max():.2f})",
                          f"{ok[0]['off']['steps'] / t_end:.0f} -> {ok[0]['on']['steps'] / t_end:.0f}"])
        sections.append(
            f"### {case.label} (`{case.scene}`, {len(ok)} draws{f', {failed} diverged' if failed else ''})\n\n"
            + markdown(["step", "peak, contact off [rad/s]", "peak, contact on [rad/s]", "on - off (paired)"], rows)
            + "\n\n"
            + (f"- Particle-chord contacts per 100 steps: {np.mean(boom_frac) * 100:.2f} (mean over draws; range "
            f"{boom_frac.min() * 100:.2f}-{boom_frac.max() * 100:.2f}). Where, by the touching particle's place "
            f"along its boom (root third / middle third / tip third): {100 * thirds[0] / total:.0f} / "
            f"{100 * thirds[1] / total:.0f} / {100 * thirds[2] / total:.0f} %.\n"
               if case.contact.get("contact.booms") else "")
            + (f"- Largest boom-boom interpenetration {pen.max() * 100:.1f} % of the boom thickness (worst draw)"
               + (": above 10 %, booms pressed hard together (mostly at the tips) overcome the penalty on some "
                  "draws; treat this case's effects as provisional.\n" if pen.max() > 0.1 else ".\n")
               if case.contact.get("contact.booms") else "")
            + (f"- Largest membrane-hub interpenetration {mpen.max() * 100:.1f} % of the boom thickness (worst draw); "
               f"node contacts per 100 steps {np.mean(mem_frac) * 100:.1f}.\n"
               if case.contact.get("contact.membrane_hub") else "")
            + (f"- Largest membrane-boom interpenetration {bpen.max() * 100:.1f} % of the boom thickness (worst draw); "
               f"node-ribbon contacts per step {np.mean(b_frac):.1f} (the film lies against the booms); "
               f"{np.mean(armed):.0f} nodes armed by the end (mean over draws).\n"
               if case.contact.get("contact.membrane_booms") else ""))
    write_csv(out / "contact.csv", ["case", "step", "measure", "off_mean", "off_lo", "off_hi", "on_mean", "diff",
                                    "diff_lo", "diff_hi"], csv_rows)
    others = []
    for name, ov in OTHER_SCENES:
        draws = seeds[: min(3, len(seeds))]
        pens = parallel_map(_penetration, [(name, ov, s_, t_end) for s_ in draws], workers or default_workers(
            len(draws)), f"contact: {name}")
        others.append([name, ", ".join(k.split(".")[1] for k in ov), len(draws),
                       *(f"{max(p[k] for p in pens) * 100:.1f} %" for k in range(3))])
    membrane_vs_booms, diffs = [], []
    if {"membrane_rotatable_hub", "booms_rotatable_hub"} <= set(shrinks):
        for k, label in enumerate(("contact off", "contact on")):
            d = welch_difference(shrinks["membrane_rotatable_hub"][k], shrinks["booms_rotatable_hub"][k])
            diffs.append(d)
            membrane_vs_booms.append([label, d.difference_text(float(np.mean(shrinks["booms_rotatable_hub"][k])))])
    if diffs:
        agrees = diffs[1].lo > 0
        membrane_vs_booms_verdict = (
            f"With contact the difference is {diffs[1].mean:+.1f} mm (without, {diffs[0].mean:+.1f} mm): the model "
            + ("agrees with the paper's statement." if agrees else
               "still shrinks less with the membrane, so contact is not what the model misses here."))
    else:
        membrane_vs_booms_verdict = ""
    text = _text(sections, shrink_rows, membrane_vs_booms, membrane_vs_booms_verdict, cost_rows, others, replicas,
                 seed, t_end)
    return write_atomic(out / "contact.md", text)


def _text(sections, shrink_rows, membrane_vs_booms, verdict, cost_rows, others, replicas, seed, t_end) -> str:
    other = markdown(["scene", "contact on", "draws", "largest boom-boom", "largest membrane-hub",
                      "largest membrane-boom"], others)
    shrink = markdown(["scene", "shrink, contact off [mm]", "shrink, contact on [mm]", "on - off (paired)"],
                      shrink_rows)
    versus = markdown(["", "membrane - booms only [mm] (Welch)"], membrane_vs_booms) if membrane_vs_booms else ""
    cost = markdown(["case", "kernel time, on / off", "steps per simulated s, off -> on"], cost_rows)
    return f"""# Contact: boom against boom, membrane against the hub

`python -m sim.bench contact` ({replicas} imperfection draws from seed {seed}, paper schedule, {t_end:g} s; each
draw run with contact off and on). Values are mean +- sd [95 % CI of the mean]; differences are paired over the
same draws, with their CI and whether it excludes zero.

## The model (`[contact]` in a scene file; all off by default)

- `booms = true`: every chord is a capsule; a particle of one boom nearer than the contact gap to a chord of
  another is pushed out along the normal of the nearest point, with the C1 penalty of the hub contact
  (stiffness EA / (8 l0) unless `boom_stiffness` is set) and a dashpot on the normal relative velocity
  (`damping_ratio`, 0.1). The force is minus the gradient of the penalty energy and central through the
  contact point: the energy ledger and angular momentum hold (tests/sim/test_contact.py). The gap is the boom
  thickness less the sagitta of a chord on the innermost coil layer and the stowage-radius tolerance, so the
  discretized coil starts out of contact. Candidate pairs come from a Verlet list (`skin`, 10 mm) rebuilt when a
  particle has moved half the skin or a release frees new chords. Chords and particles still wound on the hub
  take part (a boom released a few ms before its neighbour swings into the neighbour's coil); their share of a
  contact force turns the hub.
- `membrane_hub = true`: a free membrane node inside the hub radius is pushed radially out (stiffness 1/16 of the
  stiffest membrane row, so the step does not change); radial, so no torque on the hub.
- `membrane_booms = true`: a boom is a ribbon (half the thickness in the plane, half the 16 mm width along the
  axis); a free node inside is pushed out the shorter way, in the plane (the chord's ends take the reaction) or
  over the ribbon's edge along the axis. Stiffness per node: its mass times 1/10 of the stiffest membrane row's
  omega^2, so the step barely changes and the film's load, which grows with a node's area like its mass, meets a
  proportional stiffness. The stowed fold lays the film on the booms' centre lines (1321 of the 1386 nodes start
  inside a ribbon), so a node takes part once a rebuild of its candidate list has seen it clear of every ribbon
  ("armed"): the film wound with a boom is not shot off it at the release.
- Not built: the membrane against itself (the folds' self-contact needs a broad phase over ~4000 springs, the
  expensive part of any cloth model).

## Effect on the per-step peaks, and where booms meet

{chr(10).join(sections)}
## Interpenetration in the other bundled scenes

Largest interpenetration over the draws, as a fraction of the boom thickness (the two rotatable scenes are
above; the goal is at most 10 %):

{other}

## The step-3 shrink of the tip radius, with and without the membrane

Drop of the mean tip radius in the 0.3 s after the third release ({SHRINK_RELEASE} s), Fig. 19 (n) of the paper:

{shrink}

The paper finds the drop severer with the membrane. Membrane scene against the bare booms, same draws:

{versus}

A positive difference whose CI excludes zero would agree with the paper. {verdict}

## Cost

Stepping-kernel time of the contact-on run over the contact-off run of the same draw (the on-run also takes
smaller steps: the contact stiffness enters the stable-step bound):

{cost}
"""
