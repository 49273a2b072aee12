"""Scene parameters as frozen dataclasses, loaded from TOML and validated on construction.

Every numeric field declares its allowed range; a bad value raises SceneError naming the field, the value and
the range. Bundled scenes live in ``sim/scenes/*.toml`` and load by name.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SceneError
from .schedule import Schedule, parse_schedule, releases_from

SCENE_DIR = Path(__file__).parents[1] / "scenes"
INF = math.inf
NAME_MAX = 100  # characters of a scene name (it names output folders)


def _num(default, lo=-INF, hi=INF, lo_open=False, hi_open=False, integer=False):
    return field(default=default, metadata={"range": (lo, hi, lo_open, hi_open), "integer": integer})


# the values run.stepper takes: "auto" and every stepper of sim/steppers (which checks, when imported, that its
# registry is exactly this list)
STEPPER_NAMES = ("auto", "verlet", "verlet_lanes", "verlet_cyclic", "implicit_axial", "rattle", "rattle_cyclic")


def _choice(default, choices):
    return field(default=default, metadata={"choices": tuple(choices)})


def _range_text(lo, hi, lo_open, hi_open) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def _plain(value):
    """A numpy scalar as the Python number or bool it holds; anything else unchanged."""
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def _validate(obj, section: str) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        name = f"{section}.{f.name}"
        plain = _plain(value)
        if plain is not value:  # numpy scalars (np.int64(8), np.float32(0.1), np.bool_) are stored as Python's
            object.__setattr__(obj, f.name, plain)
            value = plain
        if "range" in f.metadata:
            lo, hi, lo_open, hi_open = f.metadata["range"]
            allowed = _range_text(lo, hi, lo_open, hi_open)
            if value is None:
                if f.default is None:  # None means "derive it" only where it is the default
                    continue
                raise SceneError(name, value, f"{'an integer' if f.metadata['integer'] else 'a number'} in "
                                 f"{allowed} (it has no default to derive)")
            if f.metadata["integer"]:
                if isinstance(value, bool) or not isinstance(value, int):
                    raise SceneError(name, value, f"an integer in {allowed}")
            elif isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise SceneError(name, value, f"a finite number in {allowed}")
            bad = (value <= lo if lo_open else value < lo) or (value >= hi if hi_open else value > hi)
            if bad:
                raise SceneError(name, value, allowed)
        elif "choices" in f.metadata and value not in f.metadata["choices"]:
            raise SceneError(name, value, f"one of {list(f.metadata['choices'])}")
        elif f.type == "bool" and not isinstance(value, bool):
            raise SceneError(name, value, "true or false (a TOML boolean, not a string or number)")


@dataclass(frozen=True)
class HubParams:
    """Central body (Table 1, Sec. 3.3). Lengths m, mass kg, inertia kg m^2, load N, stiffness N/m."""

    radius: float = _num(0.065, 0.0, 10.0, lo_open=True)
    mass: float = _num(1.2, 0.0, 1e6, lo_open=True)
    inertia: float = _num(2.05e-3, 0.0, 1e6, lo_open=True)
    rotatable: bool = False
    friction_coefficient: float = _num(0.001, 0.0, 10.0)
    friction_radius: float = _num(0.01, 0.0, 10.0)
    normal_load: float | None = _num(None, 0.0, 1e9)  # None: weight of the rotating assembly, |g_z| * mass
    contact: bool = True
    contact_stiffness: float | None = _num(None, 0.0, 1e12, lo_open=True)  # None: 24 EI_max / l0^3
    # penalty: a radial spring of contact_stiffness (every stepper); rigid: particles held on their stowed radius
    # with elastic impacts, the stiff limit (the lane kernel's steppers verlet_lanes and implicit_axial, and rattle)
    contact_model: str = _choice("penalty", ("penalty", "rigid"))

    def __post_init__(self):
        _validate(self, "hub")


@dataclass(frozen=True)
class BoomParams:
    """Booms (Table 1, Sec. 3.1, 4.2). SI units; E defaults to EI(0)/I = 0.0879 / 2.15e-12 Pa (eq. 7)."""

    count: int = _num(6, 1, 64, integer=True)
    length: float = _num(0.826, 0.0, 1000.0, lo_open=True)
    width: float = _num(0.016, 0.0, 10.0, lo_open=True)
    thickness: float = _num(0.0055, 0.0, 1.0, lo_open=True)
    density: float = _num(3178.0, 0.0, 1e5, lo_open=True)
    area: float = _num(7.52e-6, 0.0, 1.0, lo_open=True)
    second_moment: float = _num(2.15e-12, 0.0, 1.0, lo_open=True)
    youngs_modulus: float = _num(0.0879 / 2.15e-12, 0.0, 1e16, lo_open=True)
    particles: int = _num(32, 3, 4096, integer=True)
    ei_law: str = _choice("smooth", ("paper", "smooth", "constant"))
    ei_constant: float = _num(0.0879, 0.0, 1e9, lo_open=True)  # N m^2, used by the constant law
    ei_scale: float = _num(1.0, 0.0, 100.0, lo_open=True)  # multiplies the whole law (uncertainty studies)
    ei_floor: float | None = _num(None, 0.0, 3.48e-3, lo_open=True, hi_open=True)  # None: flattened section
    ei_reference_length: float = _num(0.826 / 31, 0.0, 100.0, lo_open=True)  # m, paper's element length
    damping_ratio: float = _num(0.035, 0.0, 10.0)  # first bending mode of the deployed cantilever
    axial_damping_ratio: float = _num(0.1, 0.0, 10.0)  # highest axial mode of the chain
    # hinge dashpots (Kelvin-Voigt material damping of bending), s: a bending mode of frequency omega gets the
    # damping ratio beta omega / 2 (1.85e-5 s: 0.1 at the 32-particle chain's highest bending mode, 9e-5 at the
    # first mode); a material property, so it stays when the mesh is refined. 0: the paper's model, none
    bending_damping_time: float = _num(0.0, 0.0, 1e-3)
    # numerical: the chords' axial stiffness is this times E A, toward the inextensible limit (docs/convergence.md);
    # the EI floor, boom-boom contact and the stowed geometry keep the physical E A
    axial_stiffening: float = _num(1.0, 1.0, 1e6)
    layout: str = _choice("spiral", ("spiral", "straight"))
    stowed_thickness: float | None = _num(None, 0.0, 1.0)  # None: thickness

    def __post_init__(self):
        _validate(self, "booms")

    @property
    def element_length(self) -> float:
        return self.length / (self.particles - 1)

    @property
    def flattened_ei(self) -> float:
        """EI of the fully flattened section, N m^2: two flat tapes of width w sharing the area A,
        2 E w (A / 2w)^3 / 12 = E A^3 / (48 w^2) (1.42e-3 for Table 1). The floor of the measured laws:
        a flattened lenticular boom cannot bend more easily than its tapes."""
        return self.youngs_modulus * self.area**3 / (48.0 * self.width**2)


@dataclass(frozen=True)
class MembraneParams:
    """Membrane (Table 3, Sec. 3.2, 5.2). SI units. An annular hexagon (one sector per boom) tied to the booms."""

    outer_radius: float = _num(0.844, 0.0, 1000.0, lo_open=True)
    thickness: float = _num(25e-6, 0.0, 0.01, lo_open=True)
    youngs_modulus: float = _num(3.1e9, 0.0, 1e13, lo_open=True)
    poisson_ratio: float = _num(0.34, 0.0, 0.5, hi_open=True)
    density: float = _num(1420.0, 0.0, 1e5, lo_open=True)
    rings: int = _num(20, 2, 80, integer=True)  # 20: 1386 particles, 4020 springs, 2634 triangles (Table 3)
    inner_segments: int = _num(2, 1, 100, integer=True)  # segments of each hub side
    buckling_alpha: float = _num(1.0, 0.0, 1e6)  # eq. 6; 1 = Euler buckling of a pinned strip
    damping_ratio: float = _num(0.1, 0.0, 10.0)  # of each spring with its two masses (numerical, unspecified)
    ties: int = _num(5, 1, 4096, integer=True)  # tie points per boom, evenly along it, the last at the tip
    tie_stiffness: float | None = _num(None, 0.0, 1e12, lo_open=True)  # N/m; None: E h
    stowed_height: float = _num(0.016, 0.0, 10.0, lo_open=True)  # m, height of the stowed roll (boom width)

    def __post_init__(self):
        _validate(self, "membrane")


@dataclass(frozen=True)
class LoadParams:
    """External loads: gravity (m/s^2, hub axis = z) and a force at every boom tip (N, in the boom's root
    frame: x along the deployed boom, y 90 degrees counter-clockwise), fixed in inertial space."""

    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tip_force: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        for name, vec, n in (("gravity", self.gravity, 3), ("tip_force", self.tip_force, 2)):
            finite = isinstance(vec, tuple | list) and all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in vec)
            if not finite or len(vec) != n:
                raise SceneError(f"loads.{name}", vec, f"{n} finite numbers")


@dataclass(frozen=True)
class ImperfectionParams:
    """Tolerances of one physical realisation, drawn per boom from ``seed`` (sim/model/imperfections.py); an ensemble
    gives each replica its own seed. All zero (the default): the paper's ideal, six-fold symmetric geometry.
    EI scale relative, phase rad, radius m, release delay s."""

    seed: int = _num(0, 0, 2**63 - 1, integer=True)
    ei_sd: float = _num(0.0, 0.0, 0.3)  # sd of each boom's relative EI scale (normal, clipped at 3 sd)
    phase_sd: float = _num(0.0, 0.0, 0.1)  # sd of each boom's stowed start angle on the hub, rad
    radius_sd: float = _num(0.0, 0.0, 1e-3)  # sd of each boom's stowed radius (winding looseness), m
    release_jitter: float = _num(0.0, 0.0, 0.1)  # scale of each boom's release delay (half-normal), s

    def __post_init__(self):
        _validate(self, "imperfections")

    @property
    def ideal(self) -> bool:
        return self.ei_sd == 0.0 and self.phase_sd == 0.0 and self.radius_sd == 0.0 and self.release_jitter == 0.0


@dataclass(frozen=True)
class ContactParams:
    """Contact beyond the paper's radial hub contact (sim/kernels/contact.py); off, a term costs nothing.
    Stiffness N/m (None: derived so the stable step barely changes), damping ratio of a contact, skin m."""

    booms: bool = False  # boom against boom, in the plane: chord segments as capsules of the boom thickness
    membrane_hub: bool = False  # free membrane nodes kept outside the hub cylinder
    membrane_booms: bool = False  # free membrane nodes kept out of the boom ribbons (thickness x width)
    boom_stiffness: float | None = _num(None, 0.0, 1e12, lo_open=True)  # None: EA / (8 l0)
    damping_ratio: float = _num(0.1, 0.0, 1.0)  # of the two-particle contact oscillator (restitution ~0.73)
    skin: float = _num(0.01, 0.0, 1.0, lo_open=True)  # candidate-pair margin: lists rebuilt after skin/2 motion

    def __post_init__(self):
        _validate(self, "contact")


@dataclass(frozen=True)
class RunParams:
    """Integration settings. Times s; dt None = derived from the stiffest active term."""

    t_end: float = _num(4.0, 0.0, 1e6, lo_open=True)
    stepper: str = _choice("auto", STEPPER_NAMES)
    dt: float | None = _num(None, 0.0, 1.0, lo_open=True)
    cfl: float = _num(0.9, 0.0, 4.0, lo_open=True)
    # auto only: accepted relative error of the first release step's peak |hub rate| (sim/steppers/auto.py);
    # None: the explicit reference stepper
    tolerance: float | None = _num(None, 0.0, 10.0, lo_open=True)
    sample_dt: float = _num(1e-3, 0.0, 10.0, lo_open=True)
    snapshot_times: tuple[float, ...] = ()
    strain_limit: float = _num(0.2, 0.0, 10.0, lo_open=True)
    # guard: mechanical energy may not exceed this multiple of its budget (initial energy, plus external
    # work); releases add at most ~25 % through the clamp discretization, more is numerical
    energy_limit: float = _num(1.5, 1.0, 1e6, lo_open=True)
    # guard: |E + W_dissipated - W_external - release jumps - E(0)| may not exceed this fraction of the energy
    # budget (explicit Verlet stays within 1 % damped, 8-12 % undamped with the discontinuous paper law)
    balance_limit: float = _num(0.25, 0.0, 1e6, lo_open=True)

    def __post_init__(self):
        _validate(self, "run")
        if not isinstance(self.snapshot_times, tuple | list):
            raise SceneError("run.snapshot_times", self.snapshot_times, "a list of times in s, e.g. [0.5, 1.0]")
        for k, t in enumerate(self.snapshot_times):
            if isinstance(t, bool) or not isinstance(t, int | float) or not 0.0 <= t < INF:
                raise SceneError(f"run.snapshot_times[{k}]", t, "a time >= 0 s (times after the end are not reached)")


@dataclass(frozen=True)
class Scene:
    """A complete scene: hub, booms, loads, run settings and the default release schedule."""

    name: str = "custom"
    description: str = ""
    hub: HubParams = field(default_factory=HubParams)
    booms: BoomParams = field(default_factory=BoomParams)
    loads: LoadParams = field(default_factory=LoadParams)
    run: RunParams = field(default_factory=RunParams)
    schedule: Schedule = field(default_factory=Schedule)
    membrane: MembraneParams | None = None  # None: booms only, no membrane arrays or terms
    imperfections: ImperfectionParams = field(default_factory=ImperfectionParams)
    contact: ContactParams = field(default_factory=ContactParams)

    def __post_init__(self):
        # the name becomes a folder name (out/NAME-<time>): printable, no path separators, not too long
        if not isinstance(self.name, str) or not 0 < len(self.name) <= NAME_MAX or not self.name.isprintable() \
                or any(c in self.name for c in "/\\") or self.name in (".", ".."):
            raise SceneError("name", self.name if not isinstance(self.name, str) or len(self.name) <= 80 else
                             f"{self.name[:40]!r}... ({len(self.name)} characters)",
                             f"1 to {NAME_MAX} printable characters without / or \\")
        if not isinstance(self.description, str):
            raise SceneError("description", self.description, "a string")
        for name in ("membrane_hub", "membrane_booms"):
            if getattr(self.contact, name) and self.membrane is None:
                raise SceneError(f"contact.{name}", True, "false for a scene without a [membrane] section")
        t_stow = self.booms.thickness if self.booms.stowed_thickness is None else self.booms.stowed_thickness
        if 3.0 * self.imperfections.radius_sd >= 0.5 * t_stow:
            raise SceneError("imperfections.radius_sd", self.imperfections.radius_sd,
                             f"< {t_stow / 6:.3g} m (3 sd within half the stowed thickness)")
        if self.membrane is not None and self.booms.layout != "spiral":
            raise SceneError("booms.layout", self.booms.layout, "'spiral' for a scene with a membrane")
        if self.booms.layout == "spiral":
            self.schedule.validate(self.booms.length, self.booms.element_length)
        elif self.schedule.releases:
            raise SceneError("schedule.releases", self.schedule.releases, "empty for layout 'straight'")

    def ideal(self) -> Scene:
        """The same scene without imperfections (the paper's symmetric geometry)."""
        return dataclasses.replace(self, imperfections=ImperfectionParams())

    def with_seed(self, seed: int) -> Scene:
        """The same scene with another imperfection seed (one replica of an ensemble)."""
        return dataclasses.replace(self, imperfections=dataclasses.replace(self.imperfections, seed=seed))

    def replace(self, **overrides: Any) -> Scene:
        """A copy with overrides given as ``section__field`` or ``section.field`` (or a short alias)."""
        sections: dict[str, dict[str, Any]] = {}
        top: dict[str, Any] = {}
        for key, value in overrides.items():
            key = ALIASES.get(key, key).replace("__", ".")
            if key == "schedule":
                top["schedule"] = parse_schedule(value)
                continue
            if "." not in key:
                raise SceneError(key, value, f"an override 'section.field' or one of {sorted(ALIASES)}")
            sec, name = key.split(".", 1)
            if sec not in SECTIONS or name not in {f.name for f in dataclasses.fields(SECTIONS[sec])}:
                raise SceneError(key, value, "a known 'section.field' of the scene")
            sections.setdefault(sec, {})[name] = value
        kwargs = {sec: dataclasses.replace(getattr(self, sec) or SECTIONS[sec](), **vals)
                  for sec, vals in sections.items()}
        return dataclasses.replace(self, **kwargs, **top)


SECTIONS = {"hub": HubParams, "booms": BoomParams, "loads": LoadParams, "run": RunParams,
            "membrane": MembraneParams, "imperfections": ImperfectionParams, "contact": ContactParams}
OPTIONAL_SECTIONS = ("membrane",)
ALIASES = {
    "particles": "booms.particles",
    "stepper": "run.stepper",
    "dt": "run.dt",
    "t_end": "run.t_end",
    "ei_law": "booms.ei_law",
    "rotatable": "hub.rotatable",
}


def _section(cls, data: dict, name: str):
    known = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in known:
            raise SceneError(f"{name}.{key}", data[key], f"a known key of [{name}]: {sorted(known)}")
    data = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    return cls(**data)


def scene_from_dict(data: dict, default_name: str = "custom") -> Scene:
    """Build a Scene from parsed TOML; unknown sections or keys are errors."""
    data = dict(data)
    allowed = {"name", "description", "schedule", *SECTIONS}
    for key in data:
        if key not in allowed:
            raise SceneError(key, data[key], f"a known top-level key: {sorted(allowed)}")
    kwargs: dict[str, Any] = {s: _section(cls, data.get(s, {}), s) for s, cls in SECTIONS.items()
                              if s not in OPTIONAL_SECTIONS or s in data}
    sched = data.get("schedule", {})
    for key in sched:
        if key not in ("name", "releases"):
            raise SceneError(f"schedule.{key}", sched[key], "'name' or 'releases'")
    if "releases" in sched:
        kwargs["schedule"] = Schedule(releases_from(sched["releases"], "schedule.releases"),
                                      str(sched.get("name", "custom")))
    elif "name" in sched:
        kwargs["schedule"] = parse_schedule(sched["name"])
    return Scene(name=data.get("name", default_name), description=data.get("description", ""), **kwargs)


def bundled_scenes() -> list[str]:
    """Names of the scenes shipped in sim/scenes."""
    return sorted(p.stem for p in SCENE_DIR.glob("*.toml"))


def load_scene(name_or_path: str | Path | Scene) -> Scene:
    """A bundled scene by name, or a scene TOML file by path."""
    if isinstance(name_or_path, Scene):
        return name_or_path
    if not isinstance(name_or_path, str | Path):
        raise SceneError("scene", repr(name_or_path), f"a Scene, a TOML file path or a bundled name in "
                         f"{bundled_scenes()}")
    path = Path(name_or_path)
    if not path.suffix and (SCENE_DIR / f"{name_or_path}.toml").exists():
        path = SCENE_DIR / f"{name_or_path}.toml"
    if not path.is_file():
        raise SceneError("scene", str(name_or_path), f"a TOML file or a bundled name in {bundled_scenes()}")
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError) as exc:
        raise SceneError("scene", str(name_or_path), f"a readable TOML file ({exc})") from exc
    if not data:  # an empty file would silently be the default scene
        raise SceneError("scene", str(name_or_path), "a scene file with at least one section (this one is empty)")
    return scene_from_dict(data, default_name=path.stem)
