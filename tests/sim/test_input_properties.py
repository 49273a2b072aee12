"""Property tests: whatever a user throws at the entry points (scene files, --set strings, schedule strings),
the answer is a documented SceneError naming what is wrong, or a valid object; never another exception."""

import copy
import tomllib

from hypothesis import given, settings
from hypothesis import strategies as st

import sim
from sim.cli import parse_value
from sim.config.scene import SCENE_DIR, SECTIONS, scene_from_dict
from sim.config.schedule import parse_schedule

BASE = tomllib.loads((SCENE_DIR / "booms_rotatable_hub.toml").read_text())
FIELDS = sorted(f"{sec}.{name}" for sec, cls in SECTIONS.items() for name in cls.__dataclass_fields__)
VALUES = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20), st.floats(allow_nan=True),
                   st.text(max_size=6), st.lists(st.floats(-10, 10), max_size=4),
                   st.lists(st.lists(st.floats(-1, 3), min_size=2, max_size=2), max_size=4),
                   st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


def _documented(exc: sim.SceneError) -> bool:
    return "is invalid: allowed" in str(exc) and bool(exc.field)


@settings(max_examples=150, deadline=None)
@given(field=st.sampled_from(FIELDS + ["schedule.releases", "schedule.name", "bogus.key", "hub.bogus"]),
       value=VALUES)
def test_scene_files_with_any_field_value(field, value):
    data = copy.deepcopy(BASE)
    sec, name = field.split(".")
    if value is None:
        data.get(sec, {}).pop(name, None)
    else:
        data.setdefault(sec, {})[name] = value
    try:
        scene = scene_from_dict(data)
    except sim.SceneError as exc:
        assert _documented(exc), exc
    else:
        assert isinstance(scene, sim.Scene)


@settings(max_examples=150, deadline=None)
@given(field=st.sampled_from(FIELDS), text=st.text(alphabet="0123456789.-e[],\"' truefalsnTFx", max_size=12))
def test_set_strings(field, text):
    try:
        value = parse_value(text)
        scene = sim.load_scene("booms_rotatable_hub").replace(**{field: tuple(value) if isinstance(value, list)
                                                                  else value})
    except sim.SceneError as exc:
        assert _documented(exc), exc
    else:
        assert isinstance(scene, sim.Scene)


@settings(max_examples=150, deadline=None)
@given(text=st.one_of(st.text(alphabet="0123456789.:,-e naic_bp", max_size=24), st.text(max_size=10),
                      st.integers(), st.just("missing.toml")))
def test_schedule_strings(text):
    try:
        schedule = parse_schedule(text)
        schedule.validate(0.826, 0.826 / 31)
    except sim.SceneError as exc:
        assert _documented(exc), exc
    else:
        assert all(t >= 0 and s > 0 for t, s in schedule.releases)
