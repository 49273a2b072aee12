"""``python -m sim.bench membrane``: the membrane scene of the paper (Sec. 5.2, Figs. 19-20) into docs/membrane.md
with figures and a GIF, the patch test of eq. 5, and error against run time of the explicit stepper."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ..model.membrane_mesh import rectangle, spring_constants
from ..results import Results
from ..simulator import simulate
from ..tables import markdown, save_figure, write_atomic, write_csv
from .workprecision import compare

TABLE3 = {"particles": 1386, "springs": 4008, "triangles": 2622}
WP_SCENE, WP_T_END, WP_CFL, WP_REF_CFL = "membrane_rotatable_hub", 1.0, (0.9, 0.45), 0.225


def patch_test(columns: int = 20, youngs: float = 3.1e9, poisson: float = 0.34, thickness: float = 25e-6,
               strain: float = 1e-4) -> tuple[float, float]:
    """Effective (E Pa, nu) of a unit square patch of the generator's near-equilateral triangles, stretched by
    ``strain``: left edge held at x = 0, right edge at x = strain, both free in y (a linear static solve)."""
    mesh = rectangle(1.0, 1.0, columns)
    k = spring_constants(mesh, youngs, poisson, thickness)
    p = mesh.points
    n = len(p)
    K = np.zeros((2 * n, 2 * n))
    for (a, b), ke in zip(mesh.edges, k, strict=True):
        u = (p[b] - p[a]) / np.linalg.norm(p[b] - p[a])
        kk = ke * np.outer(u, u)
        for i, j, sgn in ((a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)):
            K[2 * i:2 * i + 2, 2 * j:2 * j + 2] += sgn * kk
    left, right = np.isclose(p[:, 0], 0.0), np.isclose(p[:, 0], 1.0)
    fixed = {2 * i: 0.0 for i in np.nonzero(left)[0]} | {2 * i: strain for i in np.nonzero(right)[0]}
    fixed[2 * np.nonzero(left)[0][0] + 1] = 0.0  # no rigid drift in y
    idx = np.array(sorted(fixed))
    val = np.array([fixed[i] for i in idx])
    free = np.setdiff1d(np.arange(2 * n), idx)
    u = np.zeros(2 * n)
    u[idx] = val
    u[free] = np.linalg.solve(K[np.ix_(free, free)], -K[np.ix_(free, idx)] @ val)
    force = (K @ u)[2 * np.nonzero(right)[0]].sum()
    inner = (p[:, 0] > 0.3) & (p[:, 0] < 0.7)  # lateral strain away from the held ends
    slope = np.polyfit(p[inner, 1], u[2 * np.nonzero(inner)[0] + 1], 1)[0]
    return force / thickness / strain, -slope / strain


def shrink_after(res: Results, t_release: float = 2.3, window: float = 0.3) -> float:
    """Drop of the mean tip radius right after a release (m): Fig. 19 (n)."""
    r = res.tip_radius.mean(axis=1)
    before = r[np.searchsorted(res.t, t_release)]
    return float(before - r[(res.t > t_release) & (res.t < t_release + window)].min())


def _compare_figure(mem: Results, bare: Results, path: Path) -> Path:
    from ..viz.plots import plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for rep in mem.releases:
        ax.axvline(rep.time, color="0.8", lw=0.8, zorder=0)
    ax.plot(bare.t, bare.tip_radius.mean(axis=1), lw=1.0, color="0.5", label="booms only")
    ax.plot(mem.t, mem.tip_radius.mean(axis=1), lw=1.0, color="C0", label="with membrane")
    ax.set(xlabel="time [s]", ylabel="mean tip radius [m]", title="fixed hub, paper schedule (Figs. 13 and 20)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, 120)
    plt.close(fig)
    return path


def membrane_report(out_dir: Path = Path("docs"), gif: bool = True) -> dict:
    """Run the scenes, write docs/membrane.md, membrane.csv and docs/membrane/ figures; returns the numbers."""
    from ..simulator import run_with_progress
    from ..viz.plots import animate, plot_all

    out_dir.mkdir(parents=True, exist_ok=True)
    fig_dir = out_dir / "membrane"
    fig_dir.mkdir(exist_ok=True)
    sim, mem = run_with_progress("membrane_fixed_hub", None, 4.0, True, 0.1 if gif else None)
    plot_all(mem, sim.scene.hub.radius, fig_dir)
    if gif:
        animate(sim.frames, sim.model.membrane.mesh.triangles, sim.scene.hub.radius, fig_dir / "deployment.gif",
                "membrane_fixed_hub", fps=5, dpi=60)
    (fig_dir / "summary.json").write_text(json.dumps(mem.summary(), indent=2))
    bare = simulate("booms_fixed_hub")
    _compare_figure(mem, bare, fig_dir / "tip_radius_vs_booms.png")
    youngs, poisson = patch_test()

    rows = []
    ref = simulate(WP_SCENE, t_end=WP_T_END, **{"run.cfl": WP_REF_CFL})
    first_end = ref.releases[1].time if len(ref.releases) > 1 else WP_T_END
    for cfl in WP_CFL:
        t0 = time.perf_counter()
        res = simulate(WP_SCENE, t_end=WP_T_END, **{"run.cfl": cfl})
        wall = time.perf_counter() - t0
        short, first, whole, peaks, angle, radius = compare(ref, res, first_end)
        rows.append({"cfl": cfl, "dt": res.dt, "wall_s": wall, "kernel_s": res.wall_time, "err_0_0.1s": short,
                     "err_first_step": first, "err_whole": whole, "err_peaks": peaks, "err_final_angle": angle,
                     "err_final_radius": radius})
    write_csv(out_dir / "membrane.csv", list(rows[0]), [list(r.values()) for r in rows])

    info = mem.summary()["membrane"]
    text = [
        "# Membrane deployed by six booms (paper Sec. 5.2, Table 3, Figs. 18-20)",
        "",
        "`python -m sim.bench membrane` regenerates this page, `docs/membrane.csv` and `docs/membrane/`.",
        "",
        "## Model",
        f"- Mesh (`sim/model/membrane_mesh.py`): {info['particles']} particles, {info['springs']} springs, "
        f"{info['triangles']} triangles (Table 3: {TABLE3['particles']}, {TABLE3['springs']}, "
        f"{TABLE3['triangles']}); particles - springs + triangles = 0. Fold lines as mesh edges: the six "
        "diagonals (extensions of the hub hexagon's sides, along the booms) and the rings parallel to the cut "
        "periphery.",
        f"- Mass {info['mass_kg'] * 1e3:.2f} g = rho h (area of the 844 mm hexagon minus the hub hexagon).",
        f"- Patch test of eq. 5 (unit square, 20 columns of near-equilateral triangles, 1e-4 strain): "
        f"E = {youngs / 1e9:.4f} GPa ({youngs / 3.1e9 - 1:+.2%}), nu = {poisson:.4f} ({poisson / 0.34 - 1:+.2%}); "
        "a central-force triangular lattice has nu = 1/3 whatever its spring constants.",
        f"- {info['ties']} ties (five per boom, the last at the tip): tension-only cords as long as the tie "
        "node's distance from its boom particle in the flat deployed design (15.7 mm), stiffness E h.",
        "- Stowed state (`sim/model/folding.py`): diagonals rolled with the booms, the rest projected so that no "
        "spring is longer than its natural length; nodes ride on the hub until the boom under them is released.",
        "",
        "## Deployment, fixed hub, paper schedule",
        f"- Runs to 4 s without divergence: {mem.steps} steps of {mem.dt:.3e} s in {mem.wall_time:.1f} s of "
        f"kernel time ({1e6 * mem.wall_time / mem.steps:.1f} us per step; docs/speed.md has where it goes). Energy "
        f"balance error {mem.energy_error():.2e}.",
        f"- At 4 s the corners are at {info['corner_radius_mean_m'] * 1e3:.1f} mm on average "
        f"({info['corner_radius_mean_m'] / info['outer_radius_m']:.1%} of the 844 mm outer radius; minimum "
        f"{info['corner_radius_min_m'] * 1e3:.1f} mm); mean tip radius {mem.tip_radius[-1].mean() * 1e3:.1f} mm "
        f"(booms only: {bare.tip_radius[-1].mean() * 1e3:.1f} mm).",
        f"- The start of step 3 shrinks the mean tip radius by {shrink_after(mem) * 1e3:.0f} mm with the membrane and "
        f"{shrink_after(bare) * 1e3:.0f} mm without (Fig. 19 n). The paper finds the drop severer with the membrane; "
        "this model does not reproduce that.",
        "",
        "![snapshots](membrane/snapshots.png)",
        "",
        "![tip radius](membrane/tip_radius.png) ![with and without membrane](membrane/tip_radius_vs_booms.png)",
        "",
        "Animation: `membrane/deployment.gif` (one frame every 0.1 s, at 0.5x speed; "
        "`python -m sim run membrane_fixed_hub --animate` makes one of any run).",
        "",
        f"## Error against run time ({WP_SCENE}, 0-{WP_T_END:g} s, explicit Verlet)",
        f"Reference: the same stepper at a quarter of its stable step (cfl {WP_REF_CFL}). Relative L2 errors of "
        "hub rate and tip radii (max of the two) and of what the reward uses (peak hub rate per release step).",
        "",
        markdown(["cfl", "dt [s]", "wall [s]", "0-0.1 s", "first step", "whole run", "step peaks", "final radius"],
                 [[r["cfl"], f"{r['dt']:.3e}", f"{r['wall_s']:.1f}", f"{r['err_0_0.1s']:.2e}",
                   f"{r['err_first_step']:.2e}", f"{r['err_whole']:.2e}", f"{r['err_peaks']:.2e}",
                   f"{r['err_final_radius']:.2e}"] for r in rows]),
    ]
    text += ["", "As for the boom scenes (docs/work_precision.md), the measured bending law makes trajectories "
             "sensitive beyond the first tens of milliseconds; the statistics converge, the wiggles do not.", ""]
    write_atomic(out_dir / "membrane.md", "\n".join(text))
    return {"youngs": youngs, "poisson": poisson, "rows": rows, "info": info}
