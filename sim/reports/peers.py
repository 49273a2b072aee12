"""``python -m sim.bench peers``: the same straight cantilever (Table 1 boom, constant EI 0.0879 N m^2, 32
elements, no damping) in this simulator, MuJoCo 4 (1D flex: discrete elastic rod, ``discrete`` integrator) and
PyElastica (Cosserat rod, position Verlet), side by side. Needs the ``bench`` extra (mujoco, pyelastica).

Every model starts straight with the velocity field of the first clamped-free mode (tip 10 mm/s) and runs 2 s.
Reported: first-mode frequency from the zero crossings of the tip's lateral displacement (moving average over
2 ms first, so stiff high modes do not add crossings) against Euler-Bernoulli's 1.5730 Hz, the amplitude of the
last period over the first (1 = no numerical decay; there is no physical damping), and wall seconds per simulated
second. The peers clamp the whole first element (their documented way to clamp a rod); MuJoCo's edges are
inextensible (edge equality constraints), as its 1D elasticity has no stretching term.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..model.assemble import BETA1
from ..tables import markdown, write_atomic, write_csv

LENGTH, EI, RHO_A = 0.826, 0.0879, 3178.0 * 7.52e-6  # Table 1: m, N m^2, kg/m
ELEMENTS, T_END, V_TIP = 32, 2.0, 0.01
F_EXACT = BETA1**2 / (2.0 * math.pi * LENGTH**2) * math.sqrt(EI / RHO_A)  # 1.5730 Hz
E_BOOM = 0.0879 / 2.15e-12  # Pa: EI(0) / I (Table 1)


def mode_shape(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First clamped-free mode and its slope at arclengths s (m), normalized to 1 at the tip."""
    b = BETA1 / LENGTH
    sig = (math.cosh(BETA1) + math.cos(BETA1)) / (math.sinh(BETA1) + math.sin(BETA1))

    def w(x):
        return np.cosh(b * x) - np.cos(b * x) - sig * (np.sinh(b * x) - np.sin(b * x))

    tip = w(np.array(LENGTH))
    slope = b * (np.sinh(b * s) + np.sin(b * s) - sig * (np.cosh(b * s) - np.cos(b * s)))
    return w(s) / tip, slope / tip


def analyse(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(frequency Hz, amplitude of the last period / first period) of a tip history."""
    dt = float(t[1] - t[0])
    k = max(1, round(0.002 / dt))
    ys = np.convolve(y, np.ones(k) / k, mode="same") if k > 1 else y
    s = np.sign(ys)
    idx = np.nonzero((s[:-1] != s[1:]) & (t[:-1] > 0.01) & (t[1:] < t[-1] - 0.002 * (k > 1)))[0]
    tz = t[idx] - ys[idx] * dt / (ys[idx + 1] - ys[idx])
    freq = (len(tz) - 1) / (2.0 * (tz[-1] - tz[0])) if len(tz) > 2 else math.nan
    period = 1.0 / freq if freq == freq else 1.0 / F_EXACT
    first = np.max(np.abs(ys[t < period]))
    last = np.max(np.abs(ys[(t > t[-1] - period) & (t < t[-1] - 0.002)]))
    return freq, float(last / first)


def run_ours(stepper: str = "verlet", cfl: float = 0.9) -> dict:
    """This simulator: the bundled cantilever with 33 particles (32 elements), no tip load, no damping."""
    from ..simulator import Simulator

    sim = Simulator("cantilever", particles=ELEMENTS + 1, stepper=stepper,
                    **{"loads.tip_force": (0.0, 0.0), "run.cfl": cfl, "run.sample_dt": 2.5e-4})
    root, tip0 = sim.pos[0, 0].copy(), sim.pos[0, -1].copy()
    tangent = (tip0 - root) / np.linalg.norm(tip0 - root)
    normal = np.array([-tangent[1], tangent[0]])
    s = np.linalg.norm(sim.pos[0] - root, axis=1)
    vel = np.zeros_like(sim.vel)
    vel[0] = V_TIP * mode_shape(s)[0][:, None] * normal[None, :]
    sim.set_state(vel=vel)
    sim.advance(1e-3)  # compile / load the kernels before timing
    sim = Simulator("cantilever", particles=ELEMENTS + 1, stepper=stepper,
                    **{"loads.tip_force": (0.0, 0.0), "run.cfl": cfl, "run.sample_dt": 2.5e-4})
    sim.set_state(vel=vel)
    t0 = time.perf_counter()
    sim.advance(T_END)
    wall = time.perf_counter() - t0
    res = sim.results()
    y = (res.tip[:, 0] - tip0) @ normal
    return _row(f"this simulator, {stepper}", sim.dt, res.t, y, wall)


def run_mujoco(dt: float = 1e-3) -> dict:
    """MuJoCo 1D flex (discrete elastic rod), inextensible edges, first edge pinned, ``discrete`` integrator."""
    import mujoco

    radius = (4.0 * 2.15e-12 / math.pi) ** 0.25  # circle section with I = 2.15e-12 m^4
    xml = f"""<mujoco><option timestep="{dt}" integrator="discrete" solver="Newton" gravity="0 0 0">
      <flag contact="disable"/></option><worldbody>
      <flexcomp name="rod" type="grid" dim="1" count="{ELEMENTS + 1} 1 1" spacing="{LENGTH / ELEMENTS} 1 1"
        mass="{RHO_A * LENGTH}" radius="{radius}" pos="{LENGTH / 2} 0 0">
        <pin id="0 1"/><edge equality="true"/><elasticity young="{E_BOOM}" poisson="0.3"/>
      </flexcomp></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    x = np.linspace(0.0, LENGTH, ELEMENTS + 1)
    phi = mode_shape(x)[0]
    for k, body in enumerate(model.flex_vertbodyid[:model.nflexvert]):
        for j in np.nonzero(model.jnt_bodyid == body)[0]:
            if body and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE and abs(model.jnt_axis[j][1] - 1) < 1e-12:
                data.qvel[model.jnt_dofadr[j]] = V_TIP * phi[k]
    n = round(T_END / dt)
    t, y = np.arange(n + 1) * dt, np.zeros(n + 1)
    t0 = time.perf_counter()
    for i in range(n):
        mujoco.mj_step(model, data)
        y[i + 1] = data.flexvert_xpos[-1, 1]
    return _row(f"MuJoCo {mujoco.__version__} flex, discrete", dt, t, y, time.perf_counter() - t0)


def run_pyelastica(dt: float = 5e-7) -> dict:
    """PyElastica Cosserat rod (circle section with the boom's I, density for its rho A), first element fixed,
    position Verlet. Its shear-rotation mode (~3e6 rad/s for this thin stiff rod) limits the step to ~7e-7 s."""
    import elastica as ea

    radius = (4.0 * 2.15e-12 / math.pi) ** 0.25
    density = RHO_A / (math.pi * radius**2)

    class Rods(ea.BaseSystemCollection, ea.Constraints, ea.CallBacks):
        pass

    class Tip(ea.CallBackBaseClass):
        def __init__(self, every: int, store: list):
            super().__init__()
            self.every, self.store = every, store

        def make_callback(self, system, time, current_step):
            if current_step % self.every == 0:
                self.store.append((time, system.position_collection[1, -1]))

    rods = Rods()
    rod = ea.CosseratRod.straight_rod(ELEMENTS, np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]),
                                      LENGTH, radius, density, youngs_modulus=E_BOOM, shear_modulus=E_BOOM / 2.6)
    rods.append(rod)
    rods.constrain(rod).using(ea.OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,))
    store: list = []
    rods.collect_diagnostics(rod).using(Tip, every=max(1, round(2.5e-4 / dt)), store=store)
    rods.finalize()
    x = np.linspace(0.0, LENGTH, ELEMENTS + 1)
    rod.velocity_collection[1, :] = V_TIP * mode_shape(x)[0]
    centres = 0.5 * (x[1:] + x[:-1])
    spin = V_TIP * mode_shape(centres)[1]  # rotation rate about z of each element, in its material frame
    rod.omega_collection[:, :] = np.einsum("ijk,j->ik", rod.director_collection, np.array([0.0, 0.0, 1.0])) * spin
    t0 = time.perf_counter()
    ea.integrate(ea.PositionVerlet(), rods, T_END, round(T_END / dt), progress_bar=False)
    wall = time.perf_counter() - t0
    t, y = (np.array(v) for v in zip(*store, strict=True))
    return _row("PyElastica Cosserat rod, position Verlet", dt, t, y, wall)


def _row(name: str, dt: float, t: np.ndarray, y: np.ndarray, wall: float) -> dict:
    freq, keep = analyse(t, y)
    return {"model": name, "dt": dt, "frequency_hz": freq, "frequency_error": freq / F_EXACT - 1.0,
            "amplitude_kept": keep, "wall_per_sim_s": wall / T_END}


def peers(out: Path | None = Path("docs"), mujoco_dts=(1e-3, 2e-4), pyelastica_dt: float = 5e-7) -> list[dict]:
    """Run every model (the peers only when installed); print and write docs/peers.md and peers.csv."""
    from tqdm import tqdm

    jobs = [("verlet", run_ours, ("verlet",)), ("rattle", run_ours, ("rattle", 0.9))]
    missing = []
    try:
        import mujoco  # noqa: F401

        jobs += [(f"mujoco {dt}", run_mujoco, (dt,)) for dt in mujoco_dts]
    except ImportError:
        missing.append("mujoco")
    try:
        import elastica  # noqa: F401

        jobs.append(("pyelastica", run_pyelastica, (pyelastica_dt,)))
    except ImportError:
        missing.append("pyelastica")
    rows = [fn(*args) for _, fn, args in tqdm(jobs, desc="peers", leave=False)]
    lines = ["# Side by side with peers: straight cantilever", "",
             f"Table 1 boom, constant EI {EI} N m^2, {ELEMENTS} elements, no damping, first-mode velocity field "
             f"(tip {V_TIP * 1e3:.0f} mm/s), {T_END:g} s. Exact first mode {F_EXACT:.4f} Hz (Euler-Bernoulli). "
             "`python -m sim.bench peers` (install the `bench` extra for the peers).", "",
             markdown(["model", "dt [s]", "frequency [Hz]", "error", "amplitude kept after 2 s",
                       "wall s / simulated s"],
                      [[r["model"], f"{r['dt']:.2e}", f"{r['frequency_hz']:.4f}", f"{r['frequency_error']:+.2%}",
                        f"{r['amplitude_kept']:.4f}", f"{r['wall_per_sim_s']:.3f}"] for r in rows])]
    if missing:
        lines += ["", f"Not installed, skipped: {', '.join(missing)} (`pip install -e '.[bench]'`)."]
    lines += ["", "Why the errors differ: both peers clamp the whole first element, which shortens the cantilever by "
              "up to one element; this simulator clamps the root through a half-length hinge against the hub-fixed "
              "direction, which is second order in the element length (docs: the cantilever tests). The peers' "
              "frequencies also carry their mass lumping (MuJoCo spreads the mass evenly over all vertices). "
              "Amplitude kept below 1 is numerical dissipation: Verlet and RATTLE are symplectic and keep it.", ""]
    text = "\n".join(lines)
    print(text)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "peers.md", text)
        write_csv(out / "peers.csv", list(rows[0]), [list(r.values()) for r in rows])
    return rows
