"""Benchmarks: ``python -m sim.bench speed`` (wall seconds per simulated second and us per step).

Speed targets are reported here as numbers and ratios, never asserted in timed tests.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm

from .cliutil import Parser
from .config.scene import load_scene
from .config.schedule import parse_schedule
from .reports.convergence import FORMER_CONTACT, STIFF_CONTACT, default_contact, reference_fields, reference_scene
from .reports.machine import machine
from .simulator import Simulator
from .tables import markdown, write_atomic

SMOOTH = {"booms.ei_law": "smooth"}


def speed_cases() -> tuple:
    """The full speed table's rows: (case: its first word is the scene, stepper, schedule, simulated s, scene
    overrides); the reference rows take their fields from sim.reports.convergence (built here, not at import)."""
    ref = reference_fields()
    k0 = default_contact(reference_scene("booms_rotatable_hub"))
    stiff = {**ref, "hub.contact_model": "penalty", "hub.contact_stiffness": STIFF_CONTACT * k0}
    former = {**ref, "hub.contact_model": "penalty", "hub.contact_stiffness": FORMER_CONTACT * k0}
    return (
        ("booms_fixed_hub", "verlet", "paper", 4.0, {}),
        ("booms_rotatable_hub", "verlet", "paper", 4.0, {}),
        ("booms_rotatable_hub (all released at 0)", "verlet", "0:0.826", 1.0, {}),
        ("booms_fixed_hub", "verlet_lanes", "paper", 4.0, {}),
        ("booms_rotatable_hub", "verlet_lanes", "paper", 4.0, {}),
        ("booms_rotatable_hub (all released at 0)", "verlet_lanes", "0:0.826", 1.0, {}),
        ("booms_fixed_hub", "verlet_cyclic", "paper", 4.0, {}),
        ("booms_rotatable_hub", "verlet_cyclic", "paper", 4.0, {}),
        ("booms_rotatable_hub (smooth law)", "verlet", "paper", 4.0, SMOOTH),
        ("booms_rotatable_hub (smooth law)", "rattle", "paper", 4.0, {**SMOOTH, "run.cfl": 0.5}),
        ("booms_rotatable_hub (reference, penalty x4096)", "verlet", "paper", 4.0, stiff),
        ("booms_rotatable_hub (reference, penalty x4096)", "verlet_lanes", "paper", 4.0, stiff),
        ("booms_rotatable_hub (reference)", "verlet_lanes", "paper", 4.0, ref),
        ("booms_rotatable_hub (reference)", "implicit_axial", "paper", 4.0, ref),
        ("booms_rotatable_hub (reference, cfl 0.5)", "implicit_axial", "paper", 4.0, {**ref, "run.cfl": 0.5}),
        ("booms_rotatable_hub (reference, cfl 0.1)", "implicit_axial", "paper", 4.0, {**ref, "run.cfl": 0.1}),
        ("booms_rotatable_hub (reference, penalty x64)", "verlet", "paper", 4.0, former),
        ("booms_rotatable_hub (reference, penalty x64)", "implicit_axial", "paper", 4.0, former),
        ("cantilever", "verlet", None, 2.0, {}),
        ("cantilever", "verlet_lanes", None, 2.0, {}),
        ("membrane_fixed_hub", "verlet", "paper", 4.0, {}),
        ("membrane_rotatable_hub", "verlet", "paper", 4.0, {}),
    )


QUICK_CASES = (  # --quick: the paper scene's explicit steppers over 0.2 s, everything released at 0
    ("booms_rotatable_hub (all released at 0)", "verlet", "0:0.826", 0.2, {}),
    ("booms_rotatable_hub (all released at 0)", "verlet_lanes", "0:0.826", 0.2, {}),
    ("booms_rotatable_hub (all released at 0)", "verlet_cyclic", "0:0.826", 0.2, {}),
)


def _run_once(scene, stepper: str, schedule: str | None, t_end: float) -> tuple[float, Simulator]:
    """Wall seconds of one run of the scene to t_end with the schedule's releases, and its simulator."""
    sim = Simulator(scene, stepper=stepper)
    sched = parse_schedule(schedule, sim.scene.schedule)
    t0 = time.perf_counter()
    for t, s in sched.releases:
        sim.advance(t)
        sim.release(s)
    sim.advance(t_end)
    return time.perf_counter() - t0, sim


def _time_cases(cases: Sequence[tuple], repeats: int = 3, progress: str | None = None) -> list[dict]:
    """Best of ``repeats`` rounds for every case (scene name, stepper, schedule, simulated s, scene overrides; two
    rounds for the membrane scenes, a minute a run), kernels compiled or loaded from the cache beforehand. A round runs
    every case once, so the runs a ratio divides are taken side by side in each round: a slow phase of a shared
    host slows both sides of a ratio, not one."""
    scenes = []
    for scene_name, stepper, _, _, fields in cases:
        scene = load_scene(scene_name.split(" ")[0]).replace(**(fields or {}))
        if stepper.endswith("_cyclic"):  # the reduction runs the ideal geometry only
            scene = scene.ideal()
        Simulator(scene, stepper=stepper).advance(1e-4)
        scenes.append(scene)
    rounds = [[k for k, c in enumerate(cases) if r < 2 or not c[0].startswith("membrane")] for r in range(repeats)]
    best: dict[int, tuple[float, Simulator]] = {}
    with tqdm(total=sum(map(len, rounds)), desc=progress, disable=progress is None, leave=False) as bar:
        for ks in rounds:
            for k in ks:
                wall, sim = _run_once(scenes[k], cases[k][1], cases[k][2], cases[k][3])
                if k not in best or wall < best[k][0]:
                    best[k] = (wall, sim)
                bar.update()
    rows = []
    for k, (scene_name, stepper, _, t_end, _) in enumerate(cases):
        wall, sim = best[k]
        rows.append({"case": scene_name, "stepper": stepper, "ran": sim.stepper, "sim_s": t_end, "steps": sim.steps,
                     "dt": sim.dt, "wall_s": wall, "wall_per_sim_s": wall / t_end,
                     "us_per_step": 1e6 * sim.wall_time / sim.steps,
                     "particles": sim.model.n_booms * sim.model.n_particles * sim.model.copies
                     + (0 if sim.model.membrane is None else len(sim.model.membrane.mass))})
    return rows


SPEED_NOTE = """\
Best of three rounds (two for the membrane scenes), each round running every row once, so the two sides of a
ratio are timed side by side in every round; kernels compiled beforehand; wall time of the stepping kernel only.
"vs verlet" divides the wall time of the explicit `verlet` row of the same case, measured in the same run
(above 1: faster). `verlet_lanes` is the same scheme and forces as `verlet` with the booms as SIMD lanes
(kernels/lanes.py), unbiased by construction (docs/ensemble_bias.md); a 4 s run of it is a different realization
of the chaotic deployment, so its step count is the same and its trajectory is not. `rattle` runs the `smooth` law
at cfl 0.5: on the measured `paper` law the guard stops it (its moment jumps make the long step's energy error
exceed the 25 % limit), so it is timed against `verlet` on the same smooth law, which is a different model from
the paper's. The reference rows run `sim.reports.convergence.reference_scene` (hinge dashpots, rigid hub contact)
with the paper's releases. `verlet` does not carry rigid contact, so those rows are divided by `verlet` on the
penalty's stiff plateau ("penalty x4096", 4096x its default), which rigid contact is the limit of; `verlet_lanes`
on the reference is the reference as the reports run it (its step the axial chords'), and `implicit_axial` there
has its step bounded by the bending alone, a step that meets the hub taken again as explicit sub-steps
(docs/long_step.md has the bias at each cfl and the share of those steps). The "penalty x64" rows are
the former reference, whose penalty bounds `implicit_axial`'s step. `implicit_axial` runs on the lane kernel
(kernels/lanes_chords.py), about 2x its scalar solver measured side by side. The membrane scenes
skip springs whose two ends still ride on the hub, so a step costs less early in the deployment than at the end
(the next table has the end).
"""

QUICK_NOTE = (" A quick run (`--quick`): three steppers on 0.2 s of the paper scene, the membrane, ensemble and lane "
              "tables from short runs; the ratios are rough, and the tables' notes describe the full run.")


def speed(out: Path | None = None, quick: bool = False, baseline: Path | None = None) -> list[dict]:
    """Time every speed case (best of three rounds, kernels compiled beforehand), where a membrane step goes, the
    ensembles over workers and the booms per kernel call; print and optionally write the tables. ``quick``: the
    same tables from short runs (a check of the command and a first look at a machine, seconds). ``baseline``: an
    older checkout whose paper-scene `verlet` the reference's long step is timed against (speed_goal). Returns the
    rows of the first table."""
    goal = "" if baseline is None else speed_goal(baseline, 1 if quick else 3)[1]
    rows = _time_cases(QUICK_CASES if quick else speed_cases(), progress="speed")
    reference = {r["case"]: r["wall_s"] for r in rows if r["stepper"] == "verlet"}

    def base(case: str) -> float:  # a rigid-contact row (verlet does not carry it): the penalty's stiff plateau
        return reference.get(case) or reference[case.split(" (")[0] + " (reference, penalty x4096)"]

    text = markdown(["case", "stepper", "particles", "dt [s]", "steps", "wall [s]", "wall s / sim s", "us / step",
                     "vs verlet"],
                    [[r["case"], r["stepper"], r["particles"], f"{r['dt']:.3e}", r["steps"], f"{r['wall_s']:.2f}",
                      f"{r['wall_per_sim_s']:.3f}", f"{r['us_per_step']:.2f}",
                      f"{base(r['case']) / r['wall_s']:.2f}x"]
                     for r in rows])
    scaling = ensemble_scaling(replicas=2, t_end=0.2) if quick else ensemble_scaling()
    ens_text = markdown(["what", "how", "processes or cores", "replicas", "wall [s]", "replicas / s",
                         "vs 1 worker"],
                        [[r["what"], r["how"], r["workers"], r["replicas"], f"{r['wall_s']:.2f}",
                          f"{r['replicas_per_s']:.3f}", f"{r['speedup']:.2f}x"] for r in scaling])
    lanes = lane_scaling(t_end=0.02) if quick else lane_scaling()
    lane_text = markdown(["booms per call", "ns per boom-step", "vs 6 booms"],
                         [[r["booms"], f"{r['ns_per_boom_step']:.0f}", f"{r['vs_first']:.2f}x"] for r in lanes])
    mp = membrane_parts(t_run=0.005, calls=50) if quick else membrane_parts()
    mem_text = markdown(["part", "us / step", "share of the step"],
                        [["whole step", f"{mp['step_us']:.1f}", "100 %"],
                         [f"membrane forces ({mp['active']} of {mp['springs']} springs active, "
                          f"{mp['ns_per_spring']:.1f} ns each)", f"{mp['force_us']:.1f}",
                          f"{100 * mp['force_us'] / mp['step_us']:.0f} %"],
                         ["booms, kicks, riding nodes, contact", f"{mp['step_us'] - mp['force_us']:.1f}",
                          f"{100 * (1 - mp['force_us'] / mp['step_us']):.0f} %"]])
    mem_text += "\n\n" + markdown(
        ["step limit", "frequency bound [rad/s]", "step [s]", "wall s / sim s vs today"],
        [["the scene (boom chords and ties, today's step)", f"{mp['omega']:.3g}", f"{mp['dt']:.3g}", "1.00x"],
         ["the membrane's springs alone", f"{mp['omega_membrane']:.3g}", f"{mp['dt_membrane']:.3g}", ""],
         ["two rates: membrane every second step (at most)", "", f"{mp['dt_two_rate']:.3g}",
          f"{mp['two_rate_gain']:.2f}x"]])
    print(text + "\n\n" + mem_text + "\n\n" + ens_text + "\n\n" + lane_text + ("\n\n" + goal if goal else ""))
    if out is not None:
        head = "# Speed\n\nMeasured on " + machine() + "." + (QUICK_NOTE if quick else "") + "\n\n"
        write_atomic(out, head + text + "\n\n" + SPEED_NOTE
                     + "\n## Where a membrane step goes\n\n" + mem_text + "\n\n" + MEMBRANE_NOTE
                     + "\n## Ensembles over worker processes and batched\n\n" + ens_text + "\n\n" + ENSEMBLE_NOTE
                     + "\n## Booms per kernel call\n\n" + lane_text + "\n\n" + LANE_NOTE
                     + ("" if not goal else f"\n## Against {baseline.name}\n\n{goal}\n\n{GOAL_NOTE}"))
    return rows


GOAL_NOTE = """\
The speed goal's pair, timed in turn in fresh interpreters (best of three rounds per side, kernels compiled
beforehand): the paper scene (`booms_rotatable_hub`, penalty hub contact) to 4 s with the paper's releases on the
`verlet` stepper of an older checkout, through the public API (`python -m sim.bench speed --baseline PATH`, PATH a
worktree of that commit), and here the same scene on `verlet` and the converged reference
(`sim.reports.convergence.reference_scene`: hinge dashpots, rigid hub contact) on `auto`, which takes the long
step there (`implicit_axial`: the axial chords implicit, the step bounded by the bending, a step that meets the hub
taken again as explicit sub-steps; docs/long_step.md has its bias). The reference is the model the reports
answer with; the paper scene's penalty contact is the one it converged from (docs/convergence.md)."""

LANE_COUNTS = (6, 12, 24)  # booms per kernel call of the lane-count table

_ROUND = """import json, sys
from sim.bench import _time_cases
cases = [tuple(c) for c in json.loads(sys.argv[1])]
print(json.dumps(_time_cases(cases, repeats=1)))
"""


def _round_in(tree: Path, cases: Sequence[tuple]) -> list[dict]:
    """One round of the speed cases in a fresh interpreter whose ``sim`` is the checkout at ``tree``."""
    done = subprocess.run([sys.executable, "-c", _ROUND, json.dumps(cases)], cwd=tree, capture_output=True,
                          text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"the speed round in {tree} failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


# The speed goal's baseline in an older checkout: the paper scene with the paper's releases to 4 s on its `verlet`,
# through the public API every checkout has (Simulator, the scene's schedule, advance, release)
_BASELINE_ROUND = """import json, time
from sim.simulator import Simulator
def run():
    sim = Simulator("booms_rotatable_hub", stepper="verlet")
    t0 = time.perf_counter()
    for t, s in sim.scene.schedule.releases:
        sim.advance(t)
        sim.release(s)
    sim.advance(4.0)
    return time.perf_counter() - t0
run()
print(json.dumps(run()))
"""


def goal_cases() -> tuple:
    """The cases timed here against the baseline: the paper scene's `verlet` and the reference as `auto` runs it
    (the long step), both with the paper's releases to 4 s."""
    return (("booms_rotatable_hub", "verlet", "paper", 4.0, {}),
            ("booms_rotatable_hub (reference)", "auto", "paper", 4.0, reference_fields()))


def speed_goal(baseline: Path, rounds: int = 3) -> tuple[list[dict], str]:
    """The paper scene's `verlet` in the checkout at ``baseline`` (an older commit) and goal_cases() here, one round
    each in turn (the order alternating), best of ``rounds`` per side; returns the rows and their table."""
    here = Path(__file__).resolve().parent.parent
    there, mine = math.inf, None
    for r in tqdm(range(rounds), desc="goal rounds", leave=False):
        for side in (("there", "here") if r % 2 == 0 else ("here", "there")):
            if side == "there":
                done = subprocess.run([sys.executable, "-c", _BASELINE_ROUND], cwd=baseline, capture_output=True,
                                      text=True, check=False)
                if done.returncode != 0:
                    raise RuntimeError(f"the baseline round in {baseline} failed: "
                                       f"{done.stderr.strip().splitlines()[-1:]}")
                there = min(there, float(done.stdout.strip().splitlines()[-1]))
            else:
                rows = _round_in(here, goal_cases())
                mine = rows if mine is None else [a if a["wall_s"] <= b["wall_s"] else b
                                                  for a, b in zip(mine, rows, strict=True)]
    table = [[f"booms_rotatable_hub, verlet, in {baseline.name}", f"{there:.3f}", "1.00x"]]
    table += [[f"{r['case']}, {r['stepper']}{'' if r['ran'] == r['stepper'] else ' (' + r['ran'] + ')'}, here "
               f"({r['steps']} steps of {r['dt']:.3g} s)", f"{r['wall_s']:.3f}",
               f"{there / r['wall_s']:.2f}x"] for r in mine]
    return mine, markdown(["run (paper releases, 4 s)", "wall [s]", f"vs {baseline.name}'s verlet"], table)


def speed_against(other: Path, out: Path | None = None, rounds: int = 3, quick: bool = False) -> list[dict]:
    """The speed cases timed in this checkout and in the checkout at ``other`` (e.g. a worktree of the previous
    commit), one round each in turn (the order alternating), best of ``rounds`` per side: a refactor's speed as a
    ratio measured side by side. Writes speed_against.md into ``out`` when given; returns the rows."""
    here = Path(__file__).resolve().parent.parent
    cases = QUICK_CASES if quick else speed_cases()
    best: dict[str, list[dict]] = {}
    for r in tqdm(range(rounds), desc="rounds", leave=False):
        for side, tree in ((("here", here), ("other", other)) if r % 2 == 0 else (("other", other), ("here", here))):
            rows = _round_in(tree, cases)
            best[side] = rows if side not in best else [a if a["wall_s"] <= b["wall_s"] else b
                                                        for a, b in zip(best[side], rows, strict=True)]
    rows = [{"case": a["case"], "stepper": a["stepper"], "steps": a["steps"], "us_per_step": a["us_per_step"],
             "other_us_per_step": b["us_per_step"], "ratio": b["us_per_step"] / a["us_per_step"]}
            for a, b in zip(best["here"], best["other"], strict=True)]
    text = markdown(["case", "stepper", "steps", "us / step here", f"us / step in {other.name}",
                     "speed here vs there"],
                    [[r["case"], r["stepper"], r["steps"], f"{r['us_per_step']:.2f}", f"{r['other_us_per_step']:.2f}",
                      f"{r['ratio']:.3f}x"] for r in rows])
    print(text)
    if out is not None:
        write_atomic(out, f"# Speed against {other}\n\nMeasured on {machine()}: best of {rounds} rounds per side, "
                     "each round a fresh interpreter running every case once, the two checkouts in turn. Above 1: "
                     "this checkout is faster.\n\n" + text + "\n")
    return rows


def lane_scaling(counts: tuple[int, ...] = LANE_COUNTS, t_end: float = 0.3) -> list[dict]:
    """Cost per boom-step of ``verlet_lanes`` with ``counts`` booms in one call (the paper scene with more booms,
    all released at 0): what putting several systems' booms into one call could save at most, since the per-step
    work that does not grow with the lanes is all it shares."""
    cases = [("booms_rotatable_hub", "verlet_lanes", "0:0.826", t_end, {"booms.count": nb}) for nb in counts]
    rows = [{"booms": nb, "ns_per_boom_step": 1e3 * r["us_per_step"] / nb}
            for nb, r in zip(counts, _time_cases(cases, progress="booms per call"), strict=True)]
    base = rows[0]["ns_per_boom_step"]
    for r in rows:
        r["vs_first"] = base / r["ns_per_boom_step"]
    return rows


LANE_NOTE = """\
The lane kernel's cost per boom and step when one call carries 6, 12 or 24 booms (the paper scene with more
booms, everything released at 0, 0.3 s; best of three rounds). A call of R six-boom systems would have 6 R lanes,
so the last column bounds what batching systems (replicas of an ensemble, environments of a vector) into one call can
gain per core: the per-step work that does not grow with the lanes is all they would share, and each system
would still need its own hub, sums, guard and samples. A batch (`sim.batch.KernelBatch`: ensembles with
`batched=True`, `agents.vec_env.BatchedVecEnv`) therefore gives each core one kernel call that steps its share of
the systems one after another (`kernels/batch.py`), each in its own lanes, rather than widening the lanes.
"""


def membrane_parts(scene: str = "membrane_rotatable_hub", t_run: float = 0.02, calls: int = 500,
                   rounds: int = 10) -> dict:
    """Where a membrane step goes once every boom and node is free (everything released at 0): the step, the
    membrane force kernel alone (springs, ties, gravity; called from Python) and its cost per active spring. The
    steps and the calls alternate in ``rounds`` slices, so a slow phase of a shared host slows both."""
    from .kernels import layout as L
    from .kernels.membrane import membrane_forces

    sim = Simulator(scene)
    sim.release(sim.model.element_length * (sim.model.n_particles - 1))
    sim.advance(0.01)  # past the release delays
    m, mem = sim.model, sim._mem
    free, edges = mem[L.M_FREE], mem[L.M_EDGES]
    active = int(((free[edges[:, 0]] != 0) | (free[edges[:, 1]] != 0)).sum())
    force, diag = sim.pos * 0.0, sim._mdiag.copy()
    membrane_forces(mem, sim.pos, sim.vel, sim.free_start, force, m.params, diag)  # load the kernel
    w0, n0, force_s = sim.wall_time, sim.steps, 0.0
    per_round = max(1, calls // rounds)
    for _ in range(rounds):
        sim.advance(sim.t + t_run / rounds)
        t0 = time.perf_counter()
        for _ in range(per_round):
            membrane_forces(mem, sim.pos, sim.vel, sim.free_start, force, m.params, diag)
        force_s += time.perf_counter() - t0
    step_us = 1e6 * (sim.wall_time - w0) / (sim.steps - n0)
    force_us = 1e6 * force_s / (per_round * rounds)
    # the step the membrane alone would allow (same cfl, its own frequency bound), and the most a two-rate
    # scheme could gain: the membrane's forces every second step, on a step short enough for both
    dt_membrane = sim.dt * m.omega_max / m.membrane.omega_max
    dt_fast = min(sim.dt, 0.5 * dt_membrane)
    force_part = min(force_us, step_us)  # short noisy runs can time the call above the step
    two_rate = (step_us / sim.dt) / ((step_us - force_part) / dt_fast + force_part / (2.0 * dt_fast))
    return {"step_us": step_us, "force_us": force_us, "active": active, "springs": len(edges),
            "nodes": int(free.sum()), "ns_per_spring": 1e3 * force_us / active, "dt": sim.dt,
            "omega": m.omega_max, "omega_membrane": m.membrane.omega_max, "dt_membrane": dt_membrane,
            "dt_two_rate": dt_fast, "two_rate_gain": two_rate}


MEMBRANE_NOTE = """\
The membrane scene with every boom particle and membrane node free, the end state of a deployment: microseconds
per step of the whole step and of the membrane force kernel alone (`kernels/membrane.py`, called on that state
from Python, a few microseconds of call included), the steps and the calls taken in alternating slices. Each
active spring gathers the positions and velocities of two nodes at irregular indices, pays a square root and a
division, and scatters its force into both nodes, so consecutive springs write to overlapping nodes: the loop
stays scalar, and the membrane's cost is its spring count times the per-spring cost.

The second table bounds what stepping the membrane less often could save. The step is set by the booms' axial
chords (and the ties on them); the membrane's springs alone have a frequency bound (Gershgorin, like the step
itself) that allows a step about 1.5x longer. An integer ratio of steps (the membrane's forces every second boom
step, impulse multiple time stepping) then needs a boom step short enough that two of them fit the membrane's
limit, and the last row is the wall time per simulated second that would give at this table's costs, before any
bias check: a ceiling, not a stepper this code has.
"""


ENSEMBLE_MODES = (  # (how, workers or cores, what: the scene and stepper)
    ("processes", 1, "paper scene, auto"),
    ("processes", 2, "paper scene, auto"),
    ("batched", 2, "paper scene, auto"),
    ("batched", 2, "reference, implicit_axial, rigid contact"),
)


def ensemble_scaling(replicas: int = 16, t_end: float = 4.0) -> list[dict]:
    """Replicas per second of a paper-scene ensemble on 1 and 2 worker processes and batched on 2 cores in this
    process, and of the reference with the long step batched on 2 cores, measured side by side in one run (worker
    start-up included: it is part of what a user waits for)."""
    from .ensembles import ensemble

    long_step = {"run.stepper": "implicit_axial"}
    rows = []
    for _ in range(2):  # interleaved: a slow phase of a shared machine hits every mode
        for how, n, what in ENSEMBLE_MODES:
            ref = what.startswith("reference")
            scene = reference_scene("booms_rotatable_hub") if ref else "booms_rotatable_hub"
            ens = ensemble(scene, "paper", replicas=replicas, workers=n, t_end=t_end, batched=how == "batched",
                           **(long_step if ref else {}))
            rows.append({"how": how, "workers": n, "what": what, "replicas": replicas, "wall_s": ens.wall_time})
    best = {m: min(r["wall_s"] for r in rows if (r["how"], r["workers"], r["what"]) == m) for m in ENSEMBLE_MODES}
    base = best[ENSEMBLE_MODES[0]]
    return [{"how": m[0], "workers": m[1], "what": m[2], "replicas": replicas, "wall_s": best[m],
             "replicas_per_s": replicas / best[m], "speedup": base / best[m]} for m in ENSEMBLE_MODES]


ENSEMBLE_NOTE = """\
An ensemble of the paper scene (`auto`: full six-boom explicit Verlet on the lane kernel, paper schedule, 4 s,
imperfections of the scene file): wall time of `sim.ensemble(...)` including the worker processes' start, best
of two interleaved runs each. `batched` runs the replicas in one process on threads, their simulators advanced
together by `sim.batch.KernelBatch` in shared kernel calls, one core each (`sim.ensemble(..., batched=True)`,
`python -m sim run ... --replicas K --batched`): the same results, bit for bit, with no worker processes. The
last row is the long step: the reference (hinge dashpots and rigid hub contact, sim.reports.convergence) with
`implicit_axial` at cfl 0.9, its step bounded by the bending alone and a step that meets the hub taken as explicit
sub-steps (docs/long_step.md has its bias), batched the same way; "vs 1 worker" divides the first row's wall time.
"""


def _report_out(parser, quick: str | None = None) -> None:
    parser.add_argument("--out", type=Path, default=Path("out/bench"), help="report folder")
    parser.add_argument("--docs", action="store_true", help="write into docs/: regenerate the committed report")
    if quick:
        parser.add_argument("--quick", action="store_true", help=quick)


def build_parser() -> Parser:
    p = Parser(prog="python -m sim.bench", description="Benchmarks of the simulator.")
    sub = p.add_subparsers(dest="cmd", required=True)
    sp = sub.add_parser("speed", help="wall seconds per simulated second of the bundled scenes")
    _report_out(sp, "short runs of every table: seconds, rough ratios")
    sp.add_argument("--against", type=Path, help="another checkout (a worktree of an earlier commit): time its "
                    "speed cases and this one's in turn and write speed_against.md with the ratios")
    sp.add_argument("--rounds", type=int, default=3, help="rounds per side with --against")
    sp.add_argument("--baseline", type=Path, help="an older checkout (a worktree of the commit the speed goal is "
                    "set against): time its paper-scene verlet and the reference's long step here in turn, a "
                    "section of speed.md")
    wp = sub.add_parser("work-precision", help="error against run time of every stepper (docs/work_precision.md)")
    wp.add_argument("--scene", default="booms_rotatable_hub",
                    help="scene; a membrane scene runs the membrane report's section")
    wp.add_argument("--laws", default="constant,paper,smooth", help="EI laws, comma-separated")
    _report_out(wp, "the constant law, two steppers, 8 and 16 particles: minutes, not an hour")
    mb = sub.add_parser("membrane", help="membrane scene, patch test, error vs run time (docs/membrane.md)")
    _report_out(mb)
    mb.add_argument("--no-gif", action="store_true", help="skip the animation")
    pr = sub.add_parser("peers", help="straight cantilever here, in MuJoCo and in PyElastica (docs/peers.md)")
    _report_out(pr)
    se = sub.add_parser("sensitivity", help="spread of the peaks against perturbation size, growth rate of "
                        "neighbouring trajectories, mechanisms (sensitivity.md)")
    _report_out(se, "a small version (one law, two sizes, 1.2 s): a smoke test")
    se.add_argument("--replicas", type=int, default=8, help="replicas per row")
    se.add_argument("--pairs", type=int, default=4, help="trajectory pairs per mechanism")
    se.add_argument("--workers", type=int, help="processes (default: one per core)")
    bi = sub.add_parser("bias", help="ensemble bias of steppers, steps and meshes against the fine-step reference "
                        "(ensemble_bias.md)")
    _report_out(bi, "only auto and the cyclic stepper, 8 replicas")
    bi.add_argument("--replicas", type=int, default=16, help="replicas per ensemble")
    bi.add_argument("--seed", type=int, default=0, help="seed of the draws")
    co = sub.add_parser("contact", help="boom-boom and membrane-hub contact on ensembles (docs/contact.md)")
    _report_out(co, "3 draws for 2.8 s: a smoke test")
    co.add_argument("--replicas", type=int, default=8, help="draws per case")
    co.add_argument("--seed", type=int, default=0, help="seed of the draws")
    co.add_argument("--workers", type=int, help="processes (default: one per core)")
    ls = sub.add_parser("long-step", help="the implicit-axial long step and rigid hub contact against the converged "
                        "reference: bias per step, best vs case C, cost (docs/long_step.md)")
    _report_out(ls, "3 draws for 1.2 s: a smoke test")
    ls.add_argument("--replicas", type=int, default=32, help="draws per ensemble")
    ms = sub.add_parser("membrane-step", help="the membrane scene on the long step (implicit_axial) against "
                        "explicit Verlet: bias per step, cost, ledgers (docs/membrane_step.md)")
    _report_out(ms, "2 draws for 0.15 s: a smoke test")
    ms.add_argument("--replicas", type=int, default=16, help="draws per ensemble")
    ms.add_argument("--seed", type=int, default=300, help="seed of the draws")
    cv = sub.add_parser("convergence", help="does the reference move with mesh, contact penalty, axial stiffness, "
                        "step, axial dashpot: ensembles, mechanisms, cost (docs/convergence.md)")
    _report_out(cv, "case C and a two-release schedule on 3 draws for 1.2 s, a 15-particle mesh row: a smoke test")
    cv.add_argument("--replicas", type=int, default=32, help="draws of the acceptance rows")
    cv.add_argument("--seed", type=int, default=200, help="seed of the draws")
    hd = sub.add_parser("hinge-damping", help="hinge dashpots: does the answer stop moving with EA, mesh and "
                        "contact, and does RATTLE run the measured law (hinge_damping.md)")
    _report_out(hd, "3 draws for 1.2 s, 48 particles: a smoke test")
    hd.add_argument("--replicas", type=int, default=16, help="draws per ensemble")
    hd.add_argument("--seed", type=int, default=200, help="seed of the draws")
    stb = sub.add_parser("stability", help="stiff and extreme cases x steppers (docs/stability.md)")
    _report_out(stb, "eight cases for 0.2 s with the two explicit steppers")
    return p


def _check_args(args, parser: Parser) -> None:
    """Counts, seeds and worker numbers checked before any work: one line and exit code 2 when one is out of
    range. The reports' statistics (spreads, CIs) need two draws at least."""
    from .ensembles import check_workers
    from .errors import SceneError

    replicas, pairs = getattr(args, "replicas", None), getattr(args, "pairs", None)
    if replicas is not None and replicas < 2:
        parser.error(f"--replicas = {replicas}: an integer >= 2 (a spread needs two draws)")
    if pairs is not None and pairs < 1:
        parser.error(f"--pairs = {pairs}: an integer >= 1")
    for name in ("against", "baseline"):
        tree = getattr(args, name, None)
        if tree is not None and not (tree / "sim" / "simulator.py").is_file():
            parser.error(f"--{name} = {str(tree)!r}: a checkout of this project (a folder with sim/simulator.py)")
    if getattr(args, "rounds", 1) < 1:
        parser.error(f"--rounds = {args.rounds}: an integer >= 1")
    seed = getattr(args, "seed", None)
    if seed is not None and not 0 <= seed < 2**63:
        parser.error(f"--seed = {seed}: an integer in [0, 2^63)")
    try:
        check_workers(getattr(args, "workers", None), "--workers")
    except SceneError as exc:
        parser.error(str(exc))


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _check_args(args, parser)
    if getattr(args, "docs", False):
        args.out = Path("docs")
    if args.cmd == "sensitivity":
        from .reports.sensitivity import QUICK, Settings, sensitivity

        cfg = QUICK if args.quick else Settings(replicas=args.replicas, pairs=args.pairs)
        path = sensitivity(args.out, cfg, args.workers, progress=not args.quick)
        print(f"wrote {path}, sensitivity.csv and two figures")
    if args.cmd == "bias":
        from .reports.bias import CONFIGS, QUICK, bias_report

        path = bias_report(args.out, 8 if args.quick else args.replicas, args.seed,
                           configs=QUICK if args.quick else CONFIGS)
        print(f"wrote {path}, ensemble_bias.csv and ensemble_bias.png")
    if args.cmd == "long-step":
        from .reports.long_step import QUICK, LongStepSettings, report

        path = report(args.out, QUICK if args.quick else LongStepSettings(replicas=args.replicas),
                      progress=not args.quick)
        print(f"wrote {path} and long_step.csv")
    if args.cmd == "membrane-step":
        from .reports.membrane_step import QUICK, MembraneStepSettings, report

        path = report(args.out, QUICK if args.quick else MembraneStepSettings(replicas=args.replicas, seed=args.seed),
                      progress=not args.quick)
        print(f"wrote {path} and membrane_step.csv")
    if args.cmd == "convergence":
        from dataclasses import replace

        from .reports.convergence import QUICK, Settings, convergence_report

        cfg = QUICK if args.quick else replace(Settings(), replicas=args.replicas, seed=args.seed)
        path = convergence_report(args.out, cfg, progress=not args.quick)
        print(f"wrote {path}, convergence.csv and convergence.png")
    if args.cmd == "hinge-damping":
        from dataclasses import replace

        from .reports.hinge_damping import QUICK, Settings, hinge_damping_report

        cfg = QUICK if args.quick else replace(Settings(), replicas=args.replicas, seed=args.seed)
        path = hinge_damping_report(args.out, cfg, progress=not args.quick)
        print(f"wrote {path} and hinge_damping.csv")
    if args.cmd == "contact":
        from .reports.contact import contact_report

        path = contact_report(args.out, 3 if args.quick else args.replicas, args.seed, 2.8 if args.quick else 4.0,
                              args.workers)
        print(f"wrote {path} and contact.csv")
    if args.cmd == "stability":
        from .reports.stability import QUICK_CASES, stability

        rows = stability(args.out, *(((("verlet", "verlet_cyclic")), QUICK_CASES) if args.quick else ()))
        print(f"wrote {args.out / 'stability.md'} ({len(rows)} runs)")
    if args.cmd == "peers":
        from .reports.peers import peers

        peers(args.out)
    if args.cmd == "membrane":
        from .reports.membrane import membrane_report

        membrane_report(args.out, gif=not args.no_gif)
        print(f"wrote {args.out / 'membrane.md'}, membrane.csv and {args.out / 'membrane'}/")
    if args.cmd == "speed" and args.against is not None:
        speed_against(args.against, args.out / "speed_against.md", args.rounds, args.quick)
        print(f"wrote {args.out / 'speed_against.md'}")
    elif args.cmd == "speed":
        speed(args.out / "speed.md", quick=args.quick, baseline=args.baseline)
        print(f"wrote {args.out / 'speed.md'}")
    elif args.cmd == "work-precision" and load_scene(args.scene).membrane is not None:
        from .reports.membrane import membrane_report

        membrane_report(args.out, gif=False)  # its error-against-run-time section covers the membrane scene
        print(f"membrane scene: wrote {args.out / 'membrane.md'} (section 'Error against run time') and membrane.csv")
    elif args.cmd == "work-precision":
        from .reports.workprecision import QUICK_SWEEP, work_precision

        if args.quick:
            work_precision(args.scene, ("constant",), args.out, (8, 16), 32, QUICK_SWEEP)
        else:
            work_precision(args.scene, tuple(args.laws.split(",")), args.out)
        print(f"wrote {args.out / 'work_precision.md'}, work_precision.csv, work_precision.png, "
              "work_precision_particles.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
