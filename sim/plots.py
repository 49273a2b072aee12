"""Figures in the paper's style: tip radius (Figs. 13, 15, 20), hub angle and rate (Figs. 16, 17) and top-view
snapshots (Figs. 12, 14). Uses matplotlib's Agg backend so it works without a display."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .results import Results  # noqa: E402


def _releases(ax, res: Results) -> None:
    for rep in res.releases:
        ax.axvline(rep.time, color="0.8", lw=0.8, zorder=0)


def plot_tip_radius(res: Results, path: Path) -> Path:
    """Radius of every boom tip against time (m)."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    _releases(ax, res)
    r = res.tip_radius
    for i in range(r.shape[1]):
        ax.plot(res.t, r[:, i] * 1e3, lw=0.8, label=f"boom {i}")
    ax.set(xlabel="time [s]", ylabel="tip radius [mm]", title=f"{res.scene_name}: radius of tip ends")
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_hub(res: Results, path: Path) -> Path:
    """Hub rotation angle (deg) and angular velocity (deg/s) against time."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    for ax in (a1, a2):
        _releases(ax, res)
    a1.plot(res.t, np.degrees(res.hub_angle), lw=0.9)
    a1.set(ylabel="rotation angle [deg]", title=f"{res.scene_name}: central body")
    a2.plot(res.t, np.degrees(res.hub_rate), lw=0.9)
    a2.set(xlabel="time [s]", ylabel="angular velocity [deg/s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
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


def plot_snapshots(res: Results, hub_radius: float, path: Path, extent: float | None = None) -> Path | None:
    """Top views at the snapshot times on a grid of panels; None when there are no snapshots."""
    if not res.snapshots:
        return None
    k = len(res.snapshots)
    cols = min(5, k)
    rows = int(np.ceil(k / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.4 * cols, 2.4 * rows), squeeze=False)
    if extent is None:
        extent = 1.05 * max(float(np.abs(p).max()) for _, p in res.snapshots)
    for ax, (t, pos) in zip(axes.flat, res.snapshots, strict=False):
        angle = float(np.interp(t, res.t, res.hub_angle))
        draw_top_view(ax, pos, hub_radius, angle)
        ax.set_xlim(-extent, extent)
        ax.set_ylim(-extent, extent)
        ax.set_title(f"{t:.2f} s", fontsize=8)
    for ax in list(axes.flat)[k:]:
        ax.axis("off")
    fig.suptitle(f"{res.scene_name}: top view", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_all(res: Results, hub_radius: float, out_dir: Path) -> list[Path]:
    """All figures of one run into out_dir; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [plot_tip_radius(res, out / "tip_radius.png"), plot_hub(res, out / "hub.png")]
    snap = plot_snapshots(res, hub_radius, out / "snapshots.png")
    return paths + ([snap] if snap else [])
