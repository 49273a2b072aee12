"""Release schedules: (time, length) pairs, the paper's named schedules, parsing and rounding to particles."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import SceneError

# Table 2 (experiment) and Table 4 (cases A-C, steps one second apart); lengths in m.
NAMED = {
    "paper": ((0.0, 0.215), (0.6, 0.340), (2.3, 0.271)),
    "case_a": ((0.0, 0.220), (1.0, 0.209), (2.0, 0.397)),
    "case_b": ((0.0, 0.430), (1.0, 0.214), (2.0, 0.183)),
    "case_c": ((0.0, 0.342), (1.0, 0.326), (2.0, 0.158)),
}


SCHEDULE_KEYS = frozenset({"name", "releases"})  # what a schedule file may hold


@dataclass(frozen=True)
class Schedule:
    """Releases as (time s, length m) pairs; every release frees that length at the tip side of every boom."""

    releases: tuple[tuple[float, float], ...] = ()
    name: str = "custom"

    @property
    def times(self) -> np.ndarray:
        return np.array([t for t, _ in self.releases], dtype=float)

    @property
    def lengths(self) -> np.ndarray:
        return np.array([s for _, s in self.releases], dtype=float)

    def on_grid(self, element_length: float, n_free_max: int) -> Schedule:
        """The releases as a model of that element length (m) applies them: each cumulative length rounded to
        whole elements (particles_to_free). A mesh nested in it (element length / 2, / 4) applies these lengths
        exactly, so a mesh study compares one physical schedule, not each mesh's rounding of it. A SceneError if
        a release rounds to no element (the model would skip it)."""
        out, done, total = [], 0, 0.0
        for k, (t, s) in enumerate(self.releases):
            total += s
            n = particles_to_free(total, element_length, n_free_max)
            if n <= done:
                raise SceneError(f"schedule.releases[{k}].length", s, f"at least one element "
                                 f"({element_length:.6g} m) after rounding")
            out.append((t, (n - done) * element_length))
            done = n
        return Schedule(tuple(out), self.name)

    def validate(self, boom_length: float, element_length: float) -> None:
        """Times non-negative and strictly increasing, lengths positive, total within the boom.

        The total may exceed the boom by less than half an element (it rounds to the whole boom): the
        paper's case B sums to 827 mm on an 826 mm boom.
        """
        prev = -np.inf
        total = 0.0
        for k, (t, s) in enumerate(self.releases):
            if not np.isfinite(t) or t < 0.0 or t <= prev:
                raise SceneError(f"schedule.releases[{k}].time", t, f"finite, >= 0 and > {prev} (increasing)")
            if not np.isfinite(s) or s <= 0.0:
                raise SceneError(f"schedule.releases[{k}].length", s, "> 0 m")
            prev, total = t, total + s
        limit = boom_length + 0.5 * element_length
        if total > limit:
            raise SceneError("schedule.releases (sum of lengths)", round(total, 9), f"<= {limit:.6g} m")


def releases_from(value, where: str) -> tuple[tuple[float, float], ...]:
    """The one parser of a release list ``[[time_s, length_m], ...]`` from TOML (scene files, schedule files,
    sweep tables); ``where`` names the field in the error."""
    ok = isinstance(value, list | tuple) and all(
        isinstance(p, list | tuple) and len(p) == 2
        and all(isinstance(x, int | float) and not isinstance(x, bool) for x in p) for p in value)
    if not ok:
        raise SceneError(where, value, "a list of [time_s, length_m] pairs of numbers")
    return tuple((float(t), float(s)) for t, s in value)


def load_schedule_file(path: str | Path) -> Schedule:
    """A schedule file: TOML with ``releases = [[time_s, length_m], ...]`` (top level or under [schedule])."""
    path = Path(path)
    if path.exists() and not path.is_file():  # a pipe or a device would block the read forever
        raise SceneError("schedule", str(path), "a regular schedule TOML file (not a pipe, device or folder)")
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError) as exc:
        raise SceneError("schedule", str(path), f"a readable schedule TOML file ({exc})") from exc
    if "schedule" in data:
        if set(data) - {"schedule"}:
            raise SceneError(f"{path}: top-level keys beside [schedule]", sorted(set(data) - {"schedule"}),
                             "none: the releases go either at the top or under [schedule], not both")
        data = data["schedule"]
    if not isinstance(data, dict):
        raise SceneError(f"{path}: schedule", data, "a table with releases = [[time_s, length_m], ...]")
    if unknown := sorted(set(data) - SCHEDULE_KEYS):
        raise SceneError(f"{path}: unknown keys", unknown, f"only {sorted(SCHEDULE_KEYS)}")
    if "releases" not in data:
        raise SceneError(f"{path}: releases", None, "a list of [time_s, length_m] pairs")
    name = data.get("name", path.stem)
    if not isinstance(name, str):
        raise SceneError(f"{path}: name", name, "a string")
    releases = releases_from(data["releases"], f"{path}: releases")
    if not releases:
        raise SceneError(f"{path}: releases", [], "at least one [time_s, length_m] release")
    return Schedule(releases, name)


def parse_schedule(spec: str | Path | Schedule | None, default: Schedule | None = None) -> Schedule:
    """A Schedule from a name (``paper``, ``case_a``...), a ``"t:len,t:len"`` string (s:m), a schedule TOML
    file, or a Schedule."""
    if spec is None:
        return default if default is not None else Schedule()
    if isinstance(spec, Schedule):
        return spec
    if not isinstance(spec, str | Path):
        raise SceneError("schedule", spec, "a name, a 't:len,...' string or a schedule .toml file")
    if isinstance(spec, Path) or str(spec).strip().endswith(".toml"):
        return load_schedule_file(spec)
    key = spec.strip()
    if not key:
        raise SceneError("schedule", spec, f"a name in {sorted(NAMED)}, 't:len,t:len,...' in s:m or a .toml file "
                         "(an empty schedule releases nothing)")
    if key in NAMED:
        return Schedule(NAMED[key], key)
    pairs = []
    for item in filter(None, (p.strip() for p in key.split(","))):
        try:
            t, s = item.split(":")
            pairs.append((float(t), float(s)))
        except ValueError as exc:
            raise SceneError("schedule", spec, f"a name in {sorted(NAMED)}, 't:len,t:len,...' in s:m or a .toml "
                             "file") from exc
    return Schedule(tuple(pairs), "custom")


@dataclass(frozen=True)
class ReleaseReport:
    """How one release was applied: lengths in m, particles per boom."""

    time: float
    requested_length: float
    applied_length: float
    particles: int
    free_particles: int

    @property
    def rounding(self) -> float:
        """Applied minus requested length, m."""
        return self.applied_length - self.requested_length


def particles_to_free(cumulative_length: float, element_length: float, n_free_max: int) -> int:
    """Cumulative released particles per boom for a cumulative length (rounded, so errors never add up)."""
    return int(min(n_free_max, max(0, round(cumulative_length / element_length))))
