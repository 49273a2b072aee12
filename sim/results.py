"""Time histories of a run (tip positions, hub angle and rate, energies), snapshots, and their files."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config.schedule import ReleaseReport
from .kernels import layout as L
from .tables import json_text, write_atomic
from .tables import write_csv as write_table


@dataclass
class Results:
    """Samples of one run. t (k,) s; hub_angle rad, hub_rate rad/s, hub_accel rad/s^2 (k,);
    tip (k, n_booms, 2) m; energy (k, layout.N_ENERGY) J (columns layout.E_*)."""

    scene_name: str
    t: np.ndarray
    hub_angle: np.ndarray
    hub_rate: np.ndarray
    hub_accel: np.ndarray
    tip: np.ndarray
    energy: np.ndarray
    releases: list[ReleaseReport] = field(default_factory=list)
    release_energy_jumps: list[float] = field(default_factory=list)
    snapshots: list[tuple[float, np.ndarray]] = field(default_factory=list)
    stepper: str = "verlet"
    dt: float = 0.0
    steps: int = 0
    wall_time: float = 0.0
    active_terms: tuple[str, ...] = ()
    conserves_angular_momentum: bool = False
    hub_inertia: float = 0.0  # bare hub, kg m^2 (the scale of the angular-momentum error)
    membrane_snapshots: list[tuple[float, np.ndarray]] = field(default_factory=list)  # (t, nodes (n, 3) m)
    membrane_triangles: np.ndarray | None = None  # (nt, 3) node indices; None without a membrane
    membrane_info: dict | None = None  # counts, mass and final radii of the membrane
    contact_info: dict | None = None  # Simulator.contact_info() at the end of the run
    jump_events: list[tuple[float, float]] = field(default_factory=list)  # (time s, J) of every applied release

    @property
    def tip_radius(self) -> np.ndarray:
        """(k, n_booms) distance of each tip from the hub axis, m."""
        return np.linalg.norm(self.tip, axis=2)

    @property
    def mechanical_energy(self) -> np.ndarray:
        return L.mechanical(self.energy)

    def energy_error(self) -> float:
        """Largest |E + W_dissipated - W_external - release jumps - E(0)| relative to the largest E."""
        jumps = np.zeros_like(self.t)
        for t, dj in self.jump_events:
            jumps[self.t > t + 1e-12] += dj  # the sample at the release instant is pre-release
        balance = L.balance(self.energy, jumps)
        scale = max(float(np.max(np.abs(self.mechanical_energy))), 1e-300)
        return float(np.max(np.abs(balance - balance[0])) / scale)

    def angular_momentum_error(self) -> float:
        """Largest |J - J(0)| relative to the largest |I_hub w| (meaningful without friction or loads;
        total J starts at zero, so it cannot scale itself)."""
        j = self.energy[:, L.E_ANGULAR_MOMENTUM]
        scale = max(self.hub_inertia * float(np.max(np.abs(self.hub_rate))), float(np.max(np.abs(j))), 1e-300)
        return float(np.max(np.abs(j - j[0])) / scale)

    def step_peaks(self) -> np.ndarray:
        """Peak |hub rate| (rad/s) within each release step: from a release to the next one or the end."""
        edges = [r.time for r in self.releases] + [float(self.t[-1]) + 1e-9]
        return np.array([np.max(np.abs(self.hub_rate[(self.t > a) & (self.t <= b)]), initial=0.0)
                         for a, b in zip(edges[:-1], edges[1:], strict=True)])

    def summary(self) -> dict:
        """What summary.json holds."""
        return {
            "scene": self.scene_name,
            "stepper": self.stepper,
            "dt": self.dt,
            "steps": self.steps,
            "wall_time_s": self.wall_time,
            "t_end": float(self.t[-1]),
            "active_terms": list(self.active_terms),
            "schedule": [
                {"time": r.time, "requested_length": r.requested_length, "applied_length": r.applied_length,
                 "rounding": r.rounding, "particles": r.particles, "free_particles": r.free_particles}
                for r in self.releases
            ],
            "release_energy_jumps_J": self.release_energy_jumps,
            "energy_error": self.energy_error(),
            "angular_momentum_error": self.angular_momentum_error(),
            "angular_momentum_conserved_by_physics": self.conserves_angular_momentum,
            "final_tip_radius_m": self.tip_radius[-1].tolist(),
            "peak_hub_rate_per_step_rad_s": self.step_peaks().tolist(),
            "rms_hub_rate_rad_s": float(np.sqrt(np.mean(self.hub_rate**2))),
            "final_hub_angle_rad": float(self.hub_angle[-1]),
            "max_abs_hub_rate_rad_s": float(np.max(np.abs(self.hub_rate))),
            **({"membrane": self.membrane_info} if self.membrane_info is not None else {}),
            **({"contact": self.contact_info} if self.contact_info is not None else {}),
        }

    def write_csv(self, path: Path) -> None:
        """history.csv: t, hub_angle, hub_rate, then tip_x_i, tip_y_i, tip_radius_i per boom."""
        nb = self.tip.shape[1]
        header = ["t", "hub_angle", "hub_rate"]
        for i in range(nb):
            header += [f"tip_x_{i}", f"tip_y_{i}", f"tip_radius_{i}"]
        radius = self.tip_radius
        cols = [self.t, self.hub_angle, self.hub_rate]
        for i in range(nb):
            cols += [self.tip[:, i, 0], self.tip[:, i, 1], radius[:, i]]
        data = np.column_stack(cols)
        write_table(Path(path), header, np.round(data, 10).tolist())

    def save(self, out_dir: Path) -> None:
        """Write history.csv and summary.json into out_dir."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        self.write_csv(out / "history.csv")
        write_atomic(out / "summary.json", json_text(self.summary()))
