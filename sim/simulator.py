"""The Simulator: state of one run, advanced between events by the stepper; ``simulate`` runs a schedule."""

from __future__ import annotations

import math
import time

import numpy as np
from tqdm import tqdm

from . import steppers
from .config.scene import Scene, load_scene
from .config.schedule import ReleaseReport, Schedule, parse_schedule, particles_to_free
from .errors import SceneError, SimulationDiverged, is_real
from .kernels import layout as L
from .kernels.boom import boom_energy
from .kernels.constraints import N_W
from .kernels.contact import (
    boom_contact_energy,
    contact_tuple,
    membrane_boom_energy,
    membrane_hub_energy,
)
from .kernels.membrane import membrane_energy
from .kernels.structs import BoomState, Samples, Scratch, Stretch
from .model.assemble import Model, build_model
from .model.imperfections import ReleaseDelays
from .model.membrane import empty_tuple
from .results import Results
from .steppers.auto import resolve_stepper
from .steppers.calls import StepState, place_riding

MAX_STEPS = 2e9  # steps of one run: hours on the membrane scene at ~50 us a step
MAX_SAMPLES = 2e7  # samples of one run's history (5.5 h at 1 ms; ~2 GiB for six booms)


def time_or_length(name: str, value) -> float:
    """A finite real number (Python or numpy) as float, else a SceneError naming ``name``."""
    if not is_real(value):
        raise SceneError(name, repr(value), "a finite number (s or m)")
    return float(value)


def check_t_end(t_end) -> float | None:
    """A run's end time: None (the scene's) or a finite number > 0 s, as float; else a SceneError."""
    if t_end is not None and time_or_length("t_end", t_end) <= 0.0:
        raise SceneError("t_end", t_end, "> 0 s")
    return None if t_end is None else float(t_end)


class Simulator:
    """Step-by-step driver: ``advance(t)`` integrates to time t (s), ``release(length)`` frees length (m) at the
    tip side of every boom. The environment drives it; ``simulate`` runs a whole schedule."""

    def __init__(self, scene: Scene | str, **overrides):
        scene = load_scene(scene)
        if overrides:
            scene = scene.replace(**overrides)
        self.stepper = resolve_stepper(scene, simulate)
        spec = steppers.get(self.stepper)
        if why := spec.refuses(scene):
            raise SceneError("run.stepper", self.stepper, why)
        self._spec = spec
        self.scene = scene
        self.model: Model = build_model(scene, cyclic=spec.cyclic, inextensible=spec.inextensible,
                                        implicit_axial=spec.implicit_axial)
        m = self.model
        if scene.run.dt is not None:
            if scene.run.dt > scene.run.sample_dt:
                raise SceneError("run.dt", scene.run.dt, f"<= run.sample_dt = {scene.run.sample_dt:g} s (the "
                                 "samples lie on the step grid)")
            self.dt = scene.run.dt
            self.stride = max(1, round(scene.run.sample_dt / self.dt))
        else:  # the largest step within cfl * limit that divides sample_dt: samples at multiples of it
            self.stride = max(1, math.ceil(scene.run.sample_dt / (scene.run.cfl * m.stable_dt) - 1e-12))
            self.dt = scene.run.sample_dt / self.stride
        self.pos = m.stowed.copy()
        self.vel = np.zeros_like(self.pos)
        self.free_start = m.initial_free_start.copy()
        mm = m.membrane
        if mm is not None:
            self.membrane_pos = mm.stowed.copy()
            self._mfree = mm.free_mask(self.free_start, m.element_length)
            self._mem = mm.kernel_tuple(self.membrane_pos, np.zeros_like(mm.stowed), np.zeros_like(mm.stowed),
                                        self._mfree)
        else:
            self._mem = empty_tuple(m.n_booms)
        self._mdiag = np.zeros(L.N_MDIAG)
        self._con = contact_tuple(m.n_booms, m.n_particles, bool(m.flags[L.F_BOOM_CONTACT]),
                                  0 if mm is None else len(mm.mass), bool(m.flags[L.F_MEMBRANE_BOOMS]))
        self.membrane_snapshots: list[tuple[float, np.ndarray]] = []
        self.hub = np.zeros(L.N_HUB)
        self._fresh = True
        self.hub[L.H_INERTIA] = m.params[L.P_I_HUB] + self._riding_inertia()
        self.steps = 0
        self.wall_time = 0.0
        self.diverged: SimulationDiverged | None = None
        self._diag = np.zeros(L.N_DIAG)
        scratch = Scratch(np.zeros_like(self.pos), np.ones(self.pos.shape[:2]), np.zeros((*self.pos.shape[:2], N_W)),
                          np.zeros(self.pos.shape[0]))
        self._state = StepState(BoomState(self.pos, self.vel, self.free_start, self.hub, np.zeros_like(self.pos),
                                          self._diag), scratch, self._mem, self._mdiag, self._con)
        self._cum_length = 0.0
        self._commanded = int(m.n_particles - self.free_start.max())
        self._delays = ReleaseDelays(scene.imperfections, m.n_booms)
        self._pending: list[tuple[int, int, int]] = []  # (step, boom, free particles) of delayed releases
        self.releases: list[ReleaseReport] = []
        self.release_energy_jumps: list[float] = []  # per release command, J (all its booms' jumps)
        self.jump_events: list[tuple[float, float]] = []  # (time s, energy jump J) of every applied release
        self.snapshots: list[tuple[float, np.ndarray]] = []
        self._snap_pending = sorted(scene.run.snapshot_times)
        self._chunks: list[tuple] = []
        self._e_ref = 1e-12
        self._jump_total = 0.0
        self._record_sample()
        self._take_snapshots()

    # ----- state
    def _record_sample(self) -> None:
        """Append the current state as a sample (replacing a sample already taken at this time) and start the
        energy ledger from it: called at construction and when the state is set from outside."""
        e = self.energies()
        self._e_ref = max(self._e_ref, float(L.mechanical(e)))
        self._balance0 = float(L.balance(e, self._jump_total))
        sample = self._sample_now(e)
        if self._chunks and len(self._chunks[-1][0]) and self._chunks[-1][0][-1] == self.t:
            last = self._chunks.pop()
            if len(last[0]) > 1:
                self._chunks.append(tuple(a[:-1] for a in last))
        self._chunks.append(sample)

    def _sample_now(self, e: np.ndarray) -> tuple:
        """The current state as one sample chunk: (t, [angle, rate, accel], tips, energies e)."""
        hub = [[self.hub[L.H_ANGLE], self.hub[L.H_RATE], self.hub[L.H_ACCEL]]]
        return np.array([self.t]), np.array(hub), self.pos[:, -1][None].copy(), e[None].copy()

    @property
    def t(self) -> float:
        """Simulated time, s. Time lives on the fixed step grid k * dt, so a trajectory does not depend on
        how advance() calls split it; event times are rounded to the nearest step (|error| <= dt / 2)."""
        return self.steps * self.dt

    def _riding_inertia(self) -> float:
        r2 = np.sum(self.pos**2, axis=2)
        idx = np.arange(self.model.n_particles)[None, :] < self.free_start[:, None]
        inertia = float(np.sum(r2 * idx * self.model.mass[None, :]))
        mm = self.model.membrane
        if mm is not None:  # riding nodes sit at R(theta) stowed: their radius is the stowed one
            riding = self._mfree == 0
            inertia += float(np.sum(mm.mass[riding] * np.sum(mm.stowed[riding, :2] ** 2, axis=1)))
        return inertia

    def _place_riding(self) -> tuple[float, float]:
        """Riding particles and nodes where the hub carries them (steppers.calls.place_riding); (cos, sin) of the
        hub angle."""
        return place_riding(self.model, self._state)

    def energies(self) -> np.ndarray:
        """Current diagnostics (layout.E_* columns): energies J, angular momentum kg m^2/s, max strain."""
        m = self.model
        out = np.zeros(L.N_ENERGY)
        ct, st = self._place_riding()
        boom_energy(m.arrays, self.pos, self.vel, self.free_start, ct, st, self.hub[L.H_RATE], self.hub[L.H_INERTIA],
                    out)
        if m.flags[L.F_BOOM_CONTACT]:  # over every pair: the energy must not touch the candidate list
            out[L.E_CONTACT] += boom_contact_energy(self.pos, self.free_start, m.params, self._con, True)
        if m.membrane is not None:
            if m.flags[L.F_MEMBRANE_HUB]:
                out[L.E_CONTACT] += membrane_hub_energy(self._mem, m.params)
            if m.flags[L.F_MEMBRANE_BOOMS]:  # over every chord: the energy must not touch the candidate list
                out[L.E_CONTACT] += membrane_boom_energy(self._mem, self.pos, m.params, self._con, True)
            me = membrane_energy(self._mem, self.pos, np.zeros(4))
            out[L.E_KINETIC] += me[0]
            out[L.E_MEMBRANE] = me[1]
            out[L.E_ANGULAR_MOMENTUM] += me[2]
        out[L.E_DISSIPATED] = self.hub[L.H_DISSIPATED]
        out[L.E_EXTERNAL] = self.hub[L.H_EXTERNAL]
        return out

    def energy_terms(self) -> dict[str, float]:
        """energies() by name, with the unit in each name (layout.ENERGY_NAMES), for the whole system."""
        return dict(zip(L.ENERGY_NAMES, map(float, self.total_energies()), strict=True))

    @property
    def membrane_vel(self) -> np.ndarray:
        """(nodes, 3) velocities of the membrane nodes, m/s (riding ones move with the hub)."""
        if self.model.membrane is None:
            raise SceneError("membrane", None, "a scene with a [membrane] section")
        return self._mem[L.M_V]

    @property
    def membrane_free(self) -> np.ndarray:
        """(nodes,) bool: membrane nodes released from the hub (their boom is free under them)."""
        if self.model.membrane is None:
            raise SceneError("membrane", None, "a scene with a [membrane] section")
        return self._mfree.astype(bool)

    @property
    def hub_angle(self) -> float:
        """Hub rotation angle, rad (counter-clockwise positive)."""
        return float(self.hub[L.H_ANGLE])

    @property
    def hub_rate(self) -> float:
        """Hub angular rate, rad/s."""
        return float(self.hub[L.H_RATE])

    @property
    def hub_accel(self) -> float:
        """Hub angular acceleration over the last step, rad/s^2."""
        return float(self.hub[L.H_ACCEL])

    @property
    def sub_stepped(self) -> int:
        """How many steps so far met the hub with implicit chords and were taken again as explicit sub-steps
        (``implicit_axial`` with rigid contact; zero for every other stepper)."""
        return int(self._diag[L.D_SUB_STEPPED])

    def _expand(self, a: np.ndarray, boom_axis: int) -> np.ndarray:
        """Booms simulated by cyclic symmetry copied to all of them (rotations by 2 pi k / n)."""
        c = self.model.copies
        if c == 1:
            return a.copy()
        ang = 2.0 * np.pi * np.arange(c) / c
        rot = np.stack([np.stack([np.cos(ang), -np.sin(ang)], -1), np.stack([np.sin(ang), np.cos(ang)], -1)], -2)
        a = np.moveaxis(a, boom_axis, -2)  # (..., 1, 2) with the boom axis next to last
        out = np.einsum("kij,...j->...ki", rot, a[..., 0, :])
        return np.moveaxis(out, -2, boom_axis)

    def _scale_energy(self, e: np.ndarray) -> np.ndarray:
        e = e * self.model.copies
        e[..., L.E_MAX_STRAIN] /= self.model.copies
        return e

    @property
    def tip_positions(self) -> np.ndarray:
        """(n_booms, 2) tip positions, m."""
        return self._expand(self.pos[:, -1], 0)

    def positions(self) -> np.ndarray:
        """(n_booms, n_particles, 2) positions of every particle, m (riding ones on the hub)."""
        self._place_riding()
        return self._expand(self.pos, 0)

    def total_energies(self) -> np.ndarray:
        """Like energies(), for the whole system even when one boom stands for all by symmetry."""
        return self._scale_energy(self.energies())

    @property
    def free_particles(self) -> int:
        """Released particles per boom as commanded (a boom's own release lags by its delay, when the scene
        has release jitter: ``free_start`` holds what is applied)."""
        return self._commanded

    def set_state(self, pos: np.ndarray | None = None, vel: np.ndarray | None = None,
                  membrane_pos: np.ndarray | None = None, membrane_vel: np.ndarray | None = None) -> None:
        """Overwrite free-particle positions (m) and velocities (m/s), shapes (n_booms, n_particles, 2), and of the
        membrane's free nodes, shape (nodes, 3), e.g. to start from a static solution; riding particles and
        nodes are placed back on the hub. Every array is checked (shape, finite) before any is written."""
        if (membrane_pos is not None or membrane_vel is not None) and self.model.membrane is None:
            raise SceneError("membrane", None, "a scene with a [membrane] section to set membrane nodes")
        targets = (("pos", pos, self.pos), ("vel", vel, self.vel),
                   ("membrane_pos", membrane_pos, None if membrane_pos is None else self.membrane_pos),
                   ("membrane_vel", membrane_vel, None if membrane_vel is None else self._mem[L.M_V]))
        checked = []
        for name, value, into in targets:
            if value is None:
                continue
            try:
                arr = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                raise SceneError(f"set_state.{name}", type(value).__name__, "an array of numbers") from None
            if arr.shape != into.shape or not np.isfinite(arr).all():
                raise SceneError(f"set_state.{name}", f"shape {arr.shape}" + ("" if np.isfinite(arr).all() else
                                 ", not finite"), f"a finite array of shape {into.shape}")
            checked.append((arr, into))
        for arr, into in checked:
            into[:] = arr
        self._fresh = True
        self._record_sample()

    # ----- events
    def release(self, length: float) -> ReleaseReport:
        """Free the next ``length`` m of every boom, rounded so the cumulative released length is whole
        particles. Released particles keep the velocity they had riding with the hub."""
        if self.diverged is not None:
            raise self.diverged
        length = time_or_length("release.length", length)
        m = self.model
        remaining = (m.n_particles - 1) * m.element_length - self._cum_length
        if length < 0.0 or length > remaining + 0.5 * m.element_length:
            raise SceneError("release.length", length, f"in [0, {max(remaining, 0.0):.6g}] m (the boom length "
                             "not yet released, with half an element of rounding)")
        n_max = m.n_particles - 1
        before = self.free_particles
        self._cum_length += length
        target = particles_to_free(self._cum_length, m.element_length, n_max)
        self._commanded = max(before, target)
        jump = 0.0
        if target > before:
            delays = np.rint(self._delays.next() / self.dt).astype(np.int64)
            jump = self._free_booms(delays == 0, target)
            self._pending += [(self.steps + int(d), b, target) for b, d in enumerate(delays) if d > 0]
            self._pending.sort()
        applied = (target - before) * m.element_length
        rep = ReleaseReport(self.t, length, applied, target - before, target)
        self.releases.append(rep)
        self.release_energy_jumps.append(jump)
        return rep

    def _free_booms(self, booms: np.ndarray, target: int) -> float:
        """Free ``target`` particles on the booms selected by the mask; returns the energy jump (J) of the
        clamp discretization, which the ledger books at this time."""
        m = self.model
        new = np.minimum(self.free_start, m.n_particles - target)
        booms = booms & (new < self.free_start)
        if not booms.any():
            return 0.0
        e0 = float(L.mechanical(self.energies()))
        self._fresh = True
        self.free_start[booms] = new[booms]
        if m.membrane is not None:
            self._mfree[:] = m.membrane.free_mask(self.free_start, m.element_length)
        self.hub[L.H_INERTIA] = m.params[L.P_I_HUB] + self._riding_inertia()
        jump = float(L.mechanical(self.energies())) - e0
        self._jump_total += jump
        self.jump_events.append((self.t, jump))
        return jump

    def _apply_pending(self) -> None:
        """Delayed per-boom releases that are due at the current step."""
        while self._pending and self._pending[0][0] <= self.steps:
            _, b, target = self._pending.pop(0)
            mask = np.zeros(self.model.n_booms, dtype=bool)
            mask[b] = True
            jump = self._free_booms(mask, target)
            if self.releases:
                self.release_energy_jumps[-1] += jump

    def release_particles(self, count: int) -> ReleaseReport:
        """Free ``count`` more particles per boom (exact, no rounding)."""
        left = self.model.n_particles - 1 - self.free_particles
        if isinstance(count, bool) or not isinstance(count, int | np.integer) or not 0 <= count <= left:
            raise SceneError("release_particles.count", count, f"an integer in [0, {left}] (particles per boom "
                             "not yet released)")
        # the length that brings the cumulative released length to exactly free + count whole particles
        return self.release(count * self.model.element_length + (self.free_particles * self.model.element_length
                                                                  - self._cum_length))

    # ----- integration
    def advance(self, t_target: float) -> None:
        """Integrate to t_target (s), stopping at snapshot times on the way."""
        if self.diverged is not None:
            raise self.diverged
        t_target = time_or_length("advance.t_target", t_target)
        if t_target < self.t - 0.5 * self.dt:
            raise SceneError("advance.t_target", t_target, f">= current time {self.t}")
        self.check_size(t_target)
        while True:
            t_snap = self._snap_pending[0] if self._snap_pending else np.inf
            t_rel = self._pending[0][0] * self.dt if self._pending else np.inf
            t_next = min(t_snap, t_rel)
            if t_next > t_target + 1e-12:
                break
            self._advance_to(t_next)
            self._apply_pending()
            self._take_snapshots()
        self._advance_to(t_target)

    def check_size(self, t_target: float) -> None:
        """Refuse, before any work, a run to t_target (s) whose steps or sampled history are beyond MAX_STEPS or
        MAX_SAMPLES (days of computing, or a history larger than memory): a SceneError with the estimate."""
        steps = (t_target - self.t) / self.dt
        samples = self.t / self.sample_interval + steps / self.stride
        if steps > MAX_STEPS or samples > MAX_SAMPLES:
            per_sample = 8 * (self.model.n_booms * 2 * (2 if self.model.copies == 1 else 1) + L.N_ENERGY + 4)
            raise SceneError("run", f"{t_target - self.t:.4g} s at dt {self.dt:.3g} s",
                             f"at most {MAX_STEPS:.0e} steps and {MAX_SAMPLES:.0e} samples per run (this is "
                             f"{steps:.3g} steps, {samples:.3g} samples, ~{samples * per_sample / 2**30:.3g} GiB "
                             "of history): shorten t_end, or raise run.dt / run.sample_dt")

    def _take_snapshots(self) -> None:
        while self._snap_pending and self._snap_pending[0] <= self.t + 0.5 * self.dt:
            self._snap_pending.pop(0)
            self.snapshots.append((self.t, self.positions()))
            if self.model.membrane is not None:
                self.membrane_snapshots.append((self.t, self.membrane_pos.copy()))

    def _advance_to(self, t_target: float) -> None:
        n_steps = round((t_target - self.t) / self.dt)
        if n_steps <= 0:
            return
        m = self.model
        n_out = n_steps // self.stride + 1
        out_t = np.zeros(n_out)
        out_hub = np.zeros((n_out, 3))
        out_tip = np.zeros((n_out, m.n_booms, 2))
        out_e = np.zeros((n_out, L.N_ENERGY))
        if self._fresh:
            # the guard's budget: largest mechanical energy at any fresh start (initial state, releases)
            self._e_ref = max(self._e_ref, float(L.mechanical(self.energies())))
        else:
            self._place_riding()
        t0 = time.perf_counter()
        run = Stretch(float(self.dt), int(n_steps), int(self.stride), int(self.steps), float(self._e_ref),
                      bool(self._fresh))
        status, done, k = self._spec.call(m, self._state, run, Samples(out_t, out_hub, out_tip, out_e))
        self.wall_time += time.perf_counter() - t0
        self._fresh = False
        t_fail = (self.steps + done) * self.dt
        self.steps += done
        k = self._check_balance(out_t, out_e, k)
        self._chunks.append((out_t[:k], out_hub[:k], out_tip[:k], out_e[:k]))
        if self.diverged is not None:
            raise self.diverged
        if status != L.OK:
            self.diverged = self._divergence(status, t_fail, self.dt)
            raise self.diverged

    def _check_balance(self, out_t: np.ndarray, out_e: np.ndarray, k: int) -> int:
        """Samples kept (all, or those before the energy balance broke, which marks the run diverged)."""
        e = out_e[:k]
        if not k:
            return 0
        balance = L.balance(e, self._jump_total) - self._balance0
        budget = max(self._e_ref + max(float(e[-1, L.E_EXTERNAL]), 0.0), 1e-12)
        bad = np.nonzero(np.abs(balance) > self.scene.run.balance_limit * budget)[0]
        if len(bad):
            i = int(bad[0])
            self.diverged = SimulationDiverged(
                float(out_t[i]), "energy_balance", (0, 0),
                f"energy balance off by {abs(balance[i]) / budget:.0%} of the stored energy (limit "
                f"{self.scene.run.balance_limit:.0%}): the stepper is inaccurate here",
                f"The step was {self.dt:.3e} s against an estimated stable limit of {self.model.stable_dt:.3e} s: "
                "use a smaller run.dt (or run.cfl), or the explicit stepper `verlet`.")
            return i
        return k

    def _divergence(self, status: int, t_fail: float, dt: float) -> SimulationDiverged:
        b, i = int(self._diag[L.D_FAIL_BOOM]), int(self._diag[L.D_FAIL_ITEM])
        limit = self.model.stable_dt
        if status == L.DIVERGED_STRAIN:
            detail = f"axial strain beyond the limit {self.scene.run.strain_limit:g}"
        elif status == L.DIVERGED_NONFINITE:
            detail = "position or velocity is not finite" + (f" (membrane node {i})" if b < 0 else "")
        elif status == L.DIVERGED_CONSTRAINT:
            detail = f"the chord-length projection did not converge in {L.CONSTRAINT_MAX_ITER} iterations"
        elif status == L.DIVERGED_MEMBRANE:
            detail = f"membrane spring {i} stretched beyond the strain limit {self.scene.run.strain_limit:g}"
        else:
            detail = f"mechanical energy exceeded {self.scene.run.energy_limit:g} x its budget"
        advice = (f"The step was {dt:.3e} s against an estimated stable limit of {limit:.3e} s: use a smaller "
                  f"run.dt (or run.cfl < 1), or another stepper.")
        return SimulationDiverged(t_fail, L.TERM_NAMES[status], (b, i), detail, advice)

    def samples_since(self, t0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Samples with time > t0 (s): times, hub rates (rad/s), hub accelerations (rad/s^2). Every sample
        belongs to exactly one interval (t0, t1], so sums over consecutive intervals add up exactly."""
        parts = []
        for c in reversed(self._chunks):
            if not len(c[0]):
                continue
            parts.append(c)
            if c[0][0] <= t0 + 1e-12:
                break
        if not parts:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        t = np.concatenate([c[0] for c in reversed(parts)])
        hub = np.concatenate([c[1] for c in reversed(parts)])
        keep = t > t0 + 1e-12
        return t[keep], hub[keep, 1], hub[keep, 2]

    @property
    def sample_interval(self) -> float:
        """Spacing of the samples, s."""
        return self.stride * self.dt

    def results(self) -> Results:
        """Samples so far on the global grid (every stride steps), plus the current state when it falls
        between samples; only finite samples (a diverged run keeps those before the failure)."""
        chunks = list(self._chunks)
        last_t = next((float(c[0][-1]) for c in reversed(chunks) if len(c[0])), 0.0)
        if self.diverged is None and self.t > last_t + 1e-12:
            e = self.energies()
            chunks.append(self._sample_now(e))
        t, hub, tip, e = (np.concatenate(parts) for parts in zip(*chunks, strict=True))
        tip = self._expand(tip, 1)
        e = self._scale_energy(e)
        m = self.model
        jumps = [j * m.copies for j in self.release_energy_jumps]
        mm = m.membrane
        return Results(
            scene_name=self.scene.name, t=t, hub_angle=hub[:, 0], hub_rate=hub[:, 1], hub_accel=hub[:, 2], tip=tip,
            energy=e, releases=list(self.releases), release_energy_jumps=jumps, snapshots=list(self.snapshots),
            stepper=self.stepper, dt=self.dt, steps=self.steps, wall_time=self.wall_time,
            active_terms=m.active_terms, conserves_angular_momentum=m.conserves_angular_momentum,
            hub_inertia=self.scene.hub.inertia, membrane_snapshots=list(self.membrane_snapshots),
            membrane_triangles=None if mm is None else mm.mesh.triangles, membrane_info=self.membrane_info(),
            contact_info=self.contact_info(),
            jump_events=[(tj, j * m.copies) for tj, j in self.jump_events])

    def contact_info(self) -> dict | None:
        """Boom-boom, membrane-hub and membrane-boom contact so far: largest penetrations (m, and as a fraction of
        the boom thickness), contacts summed over steps, candidate-list rebuilds, armed membrane nodes; None when
        the scene has none of them."""
        m = self.model
        if not (m.flags[L.F_BOOM_CONTACT] or m.flags[L.F_MEMBRANE_HUB] or m.flags[L.F_MEMBRANE_BOOMS]):
            return None
        meta = self._con[L.C_META]
        t = self.scene.booms.thickness
        return {"boom_max_penetration_m": float(meta[L.CM_MAX_PEN]),
                "boom_max_penetration_of_thickness": float(meta[L.CM_MAX_PEN]) / t,
                "boom_contact_steps": int(meta[L.CM_CONTACTS]), "pair_list_rebuilds": int(meta[L.CM_REBUILDS]),
                "membrane_hub_max_penetration_m": float(meta[L.CM_MEM_PEN]),
                "membrane_hub_max_penetration_of_thickness": float(meta[L.CM_MEM_PEN]) / t,
                "membrane_hub_contact_steps": int(meta[L.CM_MEM_CONTACTS]),
                "membrane_boom_max_penetration_m": float(meta[L.CM_MB_PEN]),
                "membrane_boom_max_penetration_of_thickness": float(meta[L.CM_MB_PEN]) / t,
                "membrane_boom_contact_steps": int(meta[L.CM_MB_CONTACTS]),
                "membrane_nodes_armed": int(self._con[L.C_ARMED].sum()),
                "boom_contacts_by_particle": [int(c) for c in self._con[L.C_WHERE]]}

    def membrane_info(self) -> dict | None:
        """Counts, mass (kg) and the current radii (m) of the membrane: corners (mean, min) and the farthest node."""
        mm = self.model.membrane
        if mm is None:
            return None
        self._place_riding()
        r = np.hypot(self.membrane_pos[:, 0], self.membrane_pos[:, 1])
        corners = mm.corners
        particles, springs, triangles = mm.mesh.counts
        return {"particles": particles, "springs": springs, "triangles": triangles, "ties": len(mm.ties),
                "mass_kg": float(mm.mass.sum()), "outer_radius_m": self.scene.membrane.outer_radius,
                "corner_radius_mean_m": float(r[corners].mean()), "corner_radius_min_m": float(r[corners].min()),
                "max_radius_m": float(r.max()), "free_nodes": int(self._mfree.sum())}


def simulate(scene: Scene | str, schedule: Schedule | str | None = None, t_end: float | None = None,
             **overrides) -> Results:
    """Run a scene with a schedule (default: the scene's) to t_end (default: the scene's), s."""
    t_end = check_t_end(t_end)
    sim = Simulator(scene, **overrides)
    sched = parse_schedule(schedule, sim.scene.schedule)
    m = sim.model
    sched.validate(sim.scene.booms.length, m.element_length)
    t_end = sim.scene.run.t_end if t_end is None else t_end
    for t, length in sched.releases:
        if t > t_end:
            break
        sim.advance(t)
        sim.release(length)
    sim.advance(t_end)
    return sim.results()


def run_with_progress(scene, schedule, t_end: float, progress: bool = True, frame_dt: float | None = None):
    """Run a schedule with a progress bar over simulated time; returns (Simulator, Results). With frame_dt (s)
    the top-view state is also kept every frame_dt in ``sim.frames`` (for animations)."""
    sim = Simulator(scene)
    sim.frames = []
    sched = parse_schedule(schedule, sim.scene.schedule)
    sched.validate(sim.scene.booms.length, sim.model.element_length)
    events = [(t, s) for t, s in sched.releases if t <= t_end]
    chunk = max(frame_dt or max(t_end / 100.0, 1e-3), sim.dt)

    def keep_frame():
        if frame_dt:
            nodes = sim.membrane_pos.copy() if sim.model.membrane is not None else None
            sim.frames.append((sim.t, sim.hub_angle, sim.positions(), nodes))

    keep_frame()
    with tqdm(total=round(t_end, 6), unit="sim s", disable=not progress, leave=False) as bar:
        def go(target):
            while sim.t < target - 0.5 * sim.dt:
                sim.advance(min(target, sim.t + chunk))
                if sim.t >= len(sim.frames) * (frame_dt or np.inf) - 0.5 * sim.dt:
                    keep_frame()
                bar.n = round(sim.t, 6)
                bar.refresh()
        for t, s in events:
            go(t)
            sim.release(s)
        go(t_end)
    return sim, sim.results()
