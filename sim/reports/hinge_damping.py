"""Hinge dashpots (``booms.bending_damping_time``, Kelvin-Voigt material damping of bending): do they make the
answer stop moving with the numerical parameters, and do they let the inextensible long step (RATTLE) run the
measured EI law?

``python -m sim.bench hinge-damping`` runs case C on common imperfection draws, on the bundled paper model and on
the same model with hinge dashpots, each with the axial stiffness x4, twice the particles and the hub contact
penalty x4, and the dashpot model with RATTLE at two steps; it writes hinge_damping.md and hinge_damping.csv:
per-step means, the paired difference of each variant to its base with 95 % CIs, and the wall time of each
ensemble. The convergence report (convergence.py) explains why the paper model moves with EA: its axial dashpot
drains grid-scale bending through the axial-bending overlap of the spectrum, so the answer depends on how the
grid's highest bending modes are damped. Hinge dashpots damp them directly, with a mesh-independent material
constant (a mode of frequency omega gets zeta = beta omega / 2).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..config.scene import load_scene
from ..ensembles import ensemble
from ..kernels import layout as L
from ..model.assemble import build_model
from ..stats import Estimate, estimate, paired_difference
from ..tables import markdown, write_atomic, write_csv

BETA = 1.85e-5  # s: damping ratio 0.1 at the 32-particle chain's highest bending mode, 9e-5 at the first mode


@dataclass(frozen=True)
class Settings:
    """The study's scene, schedule, draws and end time (s)."""

    scene: str = "booms_rotatable_hub"
    schedule: str = "case_c"
    replicas: int = 16
    seed: int = 200
    t_end: float = 3.0
    particles: int = 64  # the refined mesh
    beta: float = BETA


QUICK = Settings(replicas=3, t_end=1.2, particles=48)


def variants(s: Settings) -> list[tuple[str, str, dict]]:
    """(label, base label, scene overrides) of every ensemble; base '' for the two bases."""
    k_contact = float(build_model(load_scene(s.scene)).params[L.P_K_CONTACT])
    out = []
    for base, extra in (("paper model", {}), ("hinge dashpots", {"booms.bending_damping_time": s.beta})):
        out.append((base, "", extra))
        out.append((f"{base}: EA x4", base, {**extra, "booms.axial_stiffening": 4.0}))
        out.append((f"{base}: {s.particles} particles", base, {**extra, "booms.particles": s.particles}))
        out.append((f"{base}: contact x4", base, {**extra, "hub.contact_stiffness": 4.0 * k_contact}))
    for cfl in (0.25, 0.5):
        out.append((f"hinge dashpots: RATTLE, cfl {cfl}", "hinge dashpots",
                    {"booms.bending_damping_time": s.beta, "run.stepper": "rattle", "run.cfl": cfl}))
    return out


def _cell(e: Estimate, ref: float | None = None) -> str:
    pct = f" ({100 * e.mean / ref:+.1f} %)" if ref else ""
    return f"{e.mean:+.2f} [{e.lo:+.2f}, {e.hi:+.2f}]{pct}"


def hinge_damping_report(out: Path, s: Settings = Settings(), progress: bool = True) -> Path:
    """Run the study (module docstring) and write hinge_damping.md and .csv into ``out``; returns the .md path."""
    runs: dict[str, tuple[np.ndarray, float]] = {}
    vs = variants(s)
    for label, _, fields in tqdm(vs, desc="hinge damping", disable=not progress, leave=False):
        ens = ensemble(s.scene, s.schedule, replicas=s.replicas, seed=s.seed, t_end=s.t_end, **fields)
        runs[label] = (ens.peaks(), ens.wall_time)
    steps = runs[vs[0][0]][0].shape[1]
    head = ["ensemble", *(f"step {k + 1} mean [rad/s]" for k in range(steps)),
            *(f"step {k + 1}: paired difference to its base" for k in range(steps)), "finished", "wall [s]"]
    rows, csv_rows = [], []
    for label, base, _ in vs:
        p, wall = runs[label]
        ok = np.isfinite(p).all(axis=1)
        means = [estimate(p[ok, k]) for k in range(steps)]
        diffs: list[Estimate | None] = [None] * steps
        if base:
            q = runs[base][0]
            both = ok & np.isfinite(q).all(axis=1)
            diffs = [paired_difference(p[both, k], q[both, k]) for k in range(steps)]
        rows.append([label, *(f"{m.mean:.2f} +- {m.se:.2f}" for m in means),
                     *("-" if d is None else _cell(d, runs[base][0][:, k].mean()) for k, d in enumerate(diffs)),
                     f"{ok.sum()}/{len(p)}", f"{wall:.0f}"])
        csv_rows.append([label, base, *(m.mean for m in means), *(m.se for m in means),
                         *(x for d in diffs for x in ((np.nan, np.nan) if d is None else (d.mean, d.se))),
                         int(ok.sum()), wall])
    write_csv(out / "hinge_damping.csv",
              ["ensemble", "base", *(f"step{k + 1}_mean" for k in range(steps)),
               *(f"step{k + 1}_se" for k in range(steps)),
               *(f"step{k + 1}_{x}" for k in range(steps) for x in ("diff", "diff_se")), "finished", "wall_s"],
              csv_rows)
    text = (f"# Hinge dashpots and the reference\n\n`{s.schedule}` on `{s.scene}`, {s.replicas} common imperfection "
            f"draws (seed {s.seed}), {s.t_end:g} s, per-step peak |hub rate|; paired differences with 95 % CIs "
            f"(Student t) and their size relative to the base's mean. Hinge dashpots: beta = {s.beta:.3g} s "
            "(`booms.bending_damping_time`). Explicit rows run `auto` (the lane kernel), RATTLE rows the "
            "inextensible stepper. Written by `python -m sim.bench hinge-damping`.\n\n"
            + markdown(head, rows) + "\n")
    path = out / "hinge_damping.md"
    write_atomic(path, text)
    return path
