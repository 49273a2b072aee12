"""Figures in the paper's style: tip radius (Figs. 13, 15, 20), hub angle and rate (Figs. 16, 17), top-view
snapshots (Figs. 12, 14, 19, with the membrane) and a GIF of the deployment. Uses matplotlib's Agg backend so
it works without a display."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..results import Results  # noqa: E402
from ..tables import atomic_target, save_figure  # noqa: E402


def _releases(ax, res: Results) -> None:
    for rep in res.releases:
        ax.axvline(rep.time, color="0.8", lw=0.8, zorder=0)


def plot_tip_radius(res: Results, path: Path) -> Path:
    """Radius of every boom tip (thin) and their mean (thick) against time, m."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    _releases(ax, res)
    r = res.tip_radius
    if r.shape[1] > 1 and np.ptp(r, axis=1).max() > 1e-9:
        ax.plot(res.t, r, lw=0.5, color="0.6")
        ax.plot([], [], lw=0.5, color="0.6", label=f"each of {r.shape[1]} booms")
        ax.plot(res.t, r.mean(axis=1), lw=1.2, color="C0", label="mean")
        ax.legend(fontsize=7)
    else:  # one boom, or all alike (the ideal symmetric scene): one curve, no legend
        ax.plot(res.t, r[:, 0], lw=1.0, color="C0")
    ax.set(xlabel="time [s]", ylabel="tip radius [m]", title=f"{res.scene_name}: radius of tip ends")
    fig.tight_layout()
    save_figure(fig, path, 120)
    plt.close(fig)
    return Path(path)


def plot_hub(res: Results, path: Path) -> Path:
    """Hub rotation angle (rad) and angular velocity (rad/s) against time."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    for ax in (a1, a2):
        _releases(ax, res)
    a1.plot(res.t, res.hub_angle, lw=0.9)
    a1.set(ylabel="rotation angle [rad]", title=f"{res.scene_name}: central body")
    a2.plot(res.t, res.hub_rate, lw=0.9)
    a2.set(xlabel="time [s]", ylabel="angular velocity [rad/s]")
    fig.tight_layout()
    save_figure(fig, path, 120)
    plt.close(fig)
    return Path(path)


def draw_top_view(ax, pos: np.ndarray, hub_radius: float, hub_angle: float = 0.0, membrane=None) -> None:
    """Hub circle with a mark at its angle, booms as polylines, on one axes (m)."""
    th = np.linspace(0, 2 * np.pi, 90)
    ax.fill(hub_radius * np.cos(th), hub_radius * np.sin(th), color="0.85", zorder=1)
    ax.plot([0, hub_radius * np.cos(hub_angle)], [0, hub_radius * np.sin(hub_angle)], color="0.4", lw=0.8)
    if membrane is not None:
        membrane(ax)
    for b in range(pos.shape[0]):
        ax.plot(pos[b, :, 0], pos[b, :, 1], "-", lw=1.2, color=f"C{b % 10}", zorder=3)
        ax.plot(pos[b, -1, 0], pos[b, -1, 1], "o", ms=2.5, color=f"C{b % 10}", zorder=4)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def membrane_layer(nodes: np.ndarray, triangles: np.ndarray):
    """A draw_top_view membrane callback: the film's triangles seen from above (shade = height z)."""
    from matplotlib.collections import PolyCollection

    def draw(ax):
        z = nodes[triangles, 2].mean(axis=1)
        span = max(float(np.abs(z).max()), 1e-6)
        shade = 0.5 + 0.35 * z / span
        polys = PolyCollection(nodes[triangles, :2], facecolors=plt.cm.Blues(shade), edgecolors="0.35",
                               linewidths=0.1, alpha=0.55, zorder=2)
        ax.add_collection(polys)

    return draw


def _membrane_at(res: Results, t: float):
    for tm, nodes in res.membrane_snapshots:
        if abs(tm - t) < 1e-9 and res.membrane_triangles is not None:
            return membrane_layer(nodes, res.membrane_triangles)
    return None


def scale_bar(ax, extent: float) -> None:
    """A bar of a round length (m) in the lower left of a top view spanning [-extent, extent]."""
    length = 10 ** np.floor(np.log10(0.6 * extent))
    length *= 5 if 5 * length <= 0.6 * extent else 2 if 2 * length <= 0.6 * extent else 1
    x0, y0 = -0.9 * extent, -0.88 * extent
    ax.plot([x0, x0 + length], [y0, y0], color="k", lw=2, solid_capstyle="butt")
    ax.text(x0 + 0.5 * length, y0 + 0.04 * extent, f"{length:g} m", ha="center", va="bottom", fontsize=6)


def plot_snapshots(res: Results, hub_radius: float, path: Path, extent: float | None = None) -> Path | None:
    """Top views at the snapshot times on a grid of panels (with the membrane when the scene has one);
    None when there are no snapshots."""
    if not res.snapshots:
        return None
    k = len(res.snapshots)
    cols = min(5, k)
    rows = int(np.ceil(k / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.4 * cols, 2.4 * rows), squeeze=False)
    if extent is None:
        extent = 1.05 * max(float(np.abs(p).max()) for _, p in res.snapshots)
        if res.membrane_snapshots:
            extent = max(extent, 1.05 * max(float(np.abs(x[:, :2]).max()) for _, x in res.membrane_snapshots))
    for ax, (t, pos) in zip(axes.flat, res.snapshots, strict=False):
        angle = float(np.interp(t, res.t, res.hub_angle))
        draw_top_view(ax, pos, hub_radius, angle, _membrane_at(res, t))
        ax.set_xlim(-extent, extent)
        ax.set_ylim(-extent, extent)
        ax.set_title(f"{t:.2f} s", fontsize=8)
        scale_bar(ax, extent)
    for ax in list(axes.flat)[k:]:
        ax.axis("off")
    fig.suptitle(f"{res.scene_name}: top view", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, 120)
    plt.close(fig)
    return Path(path)


def animate(frames: list[tuple[float, float, np.ndarray, np.ndarray | None]], triangles: np.ndarray | None,
            hub_radius: float, path: Path, title: str = "", fps: int = 25, dpi: int = 80) -> Path:
    """GIF of top views. frames: (t s, hub angle rad, boom positions (n_booms, n, 2), membrane nodes or None)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    extent = 1.05 * max(max(float(np.abs(p).max()), 0.0 if x is None else float(np.abs(x[:, :2]).max()))
                        for _, _, p, x in frames)
    fig, ax = plt.subplots(figsize=(4, 4))

    def draw(k):
        ax.clear()
        t, angle, pos, nodes = frames[k]
        layer = membrane_layer(nodes, triangles) if nodes is not None and triangles is not None else None
        draw_top_view(ax, pos, hub_radius, angle, layer)
        ax.set_xlim(-extent, extent)
        ax.set_ylim(-extent, extent)
        ax.set_title(f"{title}  t = {t:.2f} s", fontsize=9)

    anim = FuncAnimation(fig, draw, frames=len(frames))
    with atomic_target(path) as tmp:
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)
    return Path(path)


def plot_all(res: Results, hub_radius: float, out_dir: Path) -> list[Path]:
    """All figures of one run into out_dir; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [plot_tip_radius(res, out / "tip_radius.png"), plot_hub(res, out / "hub.png")]
    snap = plot_snapshots(res, hub_radius, out / "snapshots.png")
    return paths + ([snap] if snap else [])


def plot_ensemble(ens, path: Path) -> Path:
    """Hub rate (rad/s) and mean tip radius (m) of an ensemble: the mean, a band of +-1 sd and the 5-95 %
    envelope of the replicas, with the release times (Fig. 21's measure with its spread)."""
    t, rate, radius = ens.band()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for ax, y, label in ((a1, rate, "hub angular rate [rad/s]"), (a2, radius, "mean tip radius [m]")):
        for rel_t, _ in ens.schedule.releases:
            if rel_t <= ens.t_end:
                ax.axvline(rel_t, color="0.75", lw=0.8, zorder=0)
        lo, hi = np.percentile(y, [5, 95], axis=0)
        mean, sd = y.mean(axis=0), y.std(axis=0, ddof=1) if len(y) > 1 else np.zeros(y.shape[1])
        ax.fill_between(t, lo, hi, color="C0", alpha=0.15, lw=0, label="5-95 % of replicas")
        ax.fill_between(t, mean - sd, mean + sd, color="C0", alpha=0.35, lw=0, label="mean +- 1 sd")
        ax.plot(t, mean, color="C0", lw=1.0, label="mean")
        ax.set_ylabel(label)
    s = ens.summary()
    a1.set_title(f"{ens.scene.name}: {s['finished']} replicas (seed {ens.seed}); worst-step peak "
                 f"{s['worst_peak_mean']:.2f} rad/s, 95 % CI [{s['worst_peak_ci95'][0]:.2f}, "
                 f"{s['worst_peak_ci95'][1]:.2f}]", fontsize=9)
    a1.legend(fontsize=7, loc="upper right")
    a2.set_xlabel("time [s]")
    fig.tight_layout()
    save_figure(fig, path, 120)
    plt.close(fig)
    return Path(path)


def small_multiples(panels: list[tuple[str, np.ndarray, np.ndarray]], ylabel: str, title: str, path: Path,
                    xlabel: str = "time [s]", step: bool = False, marks: list[list[float]] | None = None) -> Path:
    """One small panel per curve (label, x, y) on shared axes, instead of many overlaid lines; ``marks``: vertical
    lines per panel (e.g. release times), ``step``: draw as a staircase."""
    k = len(panels)
    cols = min(4, k)
    rows = -(-k // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols + 0.6, 1.9 * rows + 0.7), sharex=True, sharey=True,
                             squeeze=False)
    for j, (ax, (label, x, y)) in enumerate(zip(axes.flat, panels, strict=False)):
        for t in (marks[j] if marks else []):
            ax.axvline(t, color="0.8", lw=0.6, zorder=0)
        (ax.step if step else ax.plot)(x, y, lw=0.8, color="C0", **({"where": "post"} if step else {}))
        ax.set_title(label, fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[k:]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel(xlabel, fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel(ylabel, fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, 110)
    plt.close(fig)
    return Path(path)
