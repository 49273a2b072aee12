"""Scenes: bundled files load, active terms per scene, validation errors name the field, value and range."""

import os
import tomllib

import pytest
from hypothesis import given
from hypothesis import strategies as st

import sim
from sim.config.scene import SCENE_DIR, scene_from_dict
from sim.config.schedule import parse_schedule
from sim.kernels import layout as L

ACTIVE = {
    "booms_fixed_hub": ("boom_axial", "boom_bending", "boom_root_clamp", "boom_axial_damping",
                        "boom_lateral_damping", "hub_contact"),
    "booms_rotatable_hub": ("boom_axial", "boom_bending", "boom_root_clamp", "boom_axial_damping",
                            "boom_lateral_damping", "hub_contact", "hub_rotation", "bearing_friction"),
    "cantilever": ("boom_axial", "boom_bending", "boom_root_clamp", "tip_force"),
    "membrane_fixed_hub": ("boom_axial", "boom_bending", "boom_root_clamp", "boom_axial_damping",
                           "boom_lateral_damping", "hub_contact", "membrane_springs", "membrane_buckling",
                           "membrane_damping", "membrane_ties"),
    "membrane_rotatable_hub": ("boom_axial", "boom_bending", "boom_root_clamp", "boom_axial_damping",
                               "boom_lateral_damping", "hub_contact", "hub_rotation", "membrane_springs",
                               "membrane_buckling", "membrane_damping", "membrane_ties"),
}


@pytest.mark.parametrize("name", sorted(ACTIVE))
def test_active_terms_of_bundled_scenes(name):
    assert sim.build_model(sim.load_scene(name)).active_terms == ACTIVE[name]


def test_every_bundled_scene_is_listed_here():
    assert set(sim.bundled_scenes()) == set(ACTIVE)


@pytest.mark.parametrize("name", ["booms_fixed_hub", "booms_rotatable_hub", "cantilever"])
def test_boom_scenes_build_no_membrane(name):
    m = sim.build_model(sim.load_scene(name))
    assert m.membrane is None and not m.flags[L.F_MEMBRANE]
    assert not any(t.startswith("membrane") for t in m.active_terms)


def test_zero_friction_and_orbit_drop_friction():
    s = sim.load_scene("booms_rotatable_hub")
    orbit = s.replace(**{"loads.gravity": (0.0, 0.0, 0.0)})
    assert "bearing_friction" not in sim.build_model(orbit).active_terms
    assert "bearing_friction" not in sim.build_model(s.replace(**{"hub.friction_coefficient": 0.0})).active_terms


def test_friction_torque_from_weight():
    m = sim.build_model(sim.load_scene("booms_rotatable_hub"))
    weight = 9.81 * (1.2 + 6 * 3178 * 7.52e-6 * 0.826)
    from sim.kernels import layout as L
    assert m.params[L.P_TAU_FRICTION] == pytest.approx(0.001 * weight * 0.01)


def _base():
    with (SCENE_DIR / "booms_fixed_hub.toml").open("rb") as fh:
        return tomllib.load(fh)


def test_unknown_keys_are_errors():
    d = _base()
    d["booms"]["colour"] = "red"
    with pytest.raises(sim.SceneError, match="booms.colour"):
        scene_from_dict(d)
    d = _base()
    d["extra"] = {}
    with pytest.raises(sim.SceneError, match="extra"):
        scene_from_dict(d)


@given(field=st.sampled_from(["length", "width", "thickness", "density", "area", "second_moment",
                              "youngs_modulus"]), value=st.floats(-1e3, 0.0))
def test_non_positive_sizes_rejected(field, value):
    d = _base()
    d["booms"][field] = value
    with pytest.raises(sim.SceneError) as exc:
        scene_from_dict(d)
    assert f"booms.{field}" in str(exc.value) and "(0" in str(exc.value)


@given(n=st.integers(-5, 2))
def test_particles_below_three_rejected(n):
    d = _base()
    d["booms"]["particles"] = n
    with pytest.raises(sim.SceneError, match=r"booms.particles = .* \[3, 4096\]"):
        scene_from_dict(d)


@given(times=st.lists(st.floats(0.0, 5.0), min_size=2, max_size=5))
def test_schedule_times_must_increase(times):
    d = _base()
    d["schedule"] = {"releases": [[t, 0.1] for t in times]}
    increasing = all(b > a for a, b in zip(times, times[1:], strict=False))
    if increasing:
        scene_from_dict(d)
    else:
        with pytest.raises(sim.SceneError, match="schedule.releases"):
            scene_from_dict(d)


@given(lengths=st.lists(st.floats(0.01, 0.6), min_size=1, max_size=4))
def test_schedule_lengths_within_boom(lengths):
    d = _base()
    d["schedule"] = {"releases": [[float(k), s] for k, s in enumerate(lengths)]}
    if sum(lengths) > 0.826 + 0.5 * 0.826 / 31:
        with pytest.raises(sim.SceneError, match="sum of lengths"):
            scene_from_dict(d)
    else:
        scene_from_dict(d)


def test_paper_case_b_sums_to_827mm_and_is_accepted():
    assert sum(s for _, s in sim.NAMED_SCHEDULES["case_b"]) == pytest.approx(0.827)
    sim.load_scene("booms_fixed_hub").replace(schedule="case_b")


def test_named_schedules():
    assert sim.parse_schedule("paper").releases == ((0.0, 0.215), (0.6, 0.340), (2.3, 0.271))
    assert sim.parse_schedule("case_c").times.tolist() == [0.0, 1.0, 2.0]
    assert sim.parse_schedule("0:0.1, 0.5:0.2").releases == ((0.0, 0.1), (0.5, 0.2))
    with pytest.raises(sim.SceneError, match="schedule"):
        sim.parse_schedule("soon")


def test_overrides_and_bad_override():
    s = sim.load_scene("booms_fixed_hub").replace(particles=16, **{"hub.rotatable": True})
    assert s.booms.particles == 16 and s.hub.rotatable
    with pytest.raises(sim.SceneError, match="booms.nope"):
        sim.load_scene("booms_fixed_hub").replace(**{"booms.nope": 1})
    with pytest.raises(sim.SceneError, match="run.stepper"):
        sim.load_scene("booms_fixed_hub").replace(stepper="magic")


def test_unknown_scene_name():
    with pytest.raises(sim.SceneError, match="bundled name"):
        sim.load_scene("no_such_scene")


@given(field=st.sampled_from(["outer_radius", "thickness", "youngs_modulus", "density"]),
       value=st.floats(-1e3, 0.0))
def test_membrane_non_positive_sizes_rejected(field, value):
    """A [membrane] section is validated like the others: the error names membrane.<field>, value and range."""
    with (SCENE_DIR / "membrane_fixed_hub.toml").open("rb") as fh:
        d = tomllib.load(fh)
    d["membrane"][field] = value
    with pytest.raises(sim.SceneError, match=f"membrane.{field}") as exc:
        scene_from_dict(d)
    assert "(0" in exc.value.allowed


@given(nu=st.one_of(st.floats(0.5, 10.0), st.floats(-10.0, -1e-9)))
def test_membrane_poisson_ratio_range(nu):
    with pytest.raises(sim.SceneError, match="membrane.poisson_ratio"):
        sim.load_scene("membrane_fixed_hub").replace(**{"membrane.poisson_ratio": nu})


def test_a_folder_or_a_malformed_file_as_a_scene_is_a_scene_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[hub\nradius = ")
    for path in (tmp_path, bad):
        with pytest.raises(sim.SceneError, match="scene"):
            sim.load_scene(path)


@pytest.mark.parametrize("text, field", [
    ("relases = [[0.0, 0.4]]\n", "unknown keys"),
    ("releases = [[0.0, 0.4]]\nspeed = 2\n", "unknown keys"),
    ("releases = [[0.0, 0.4]]\n[schedule]\nreleases = [[0.0, 0.2]]\n", "beside [schedule]"),
    ("releases = []\n", "releases"),
    ("name = 3\nreleases = [[0.0, 0.4]]\n", "name"),
])
def test_schedule_files_refuse_what_they_would_ignore(tmp_path, text, field):
    """A schedule file holds releases (and a name) only: a misspelt or extra key, releases in two places or
    none at all is refused with the field named, never silently ignored."""
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(sim.SceneError, match=field.replace("[", r"\[").replace("]", r"\]")):
        parse_schedule(str(path))


def test_empty_schedule_string_and_a_pipe_are_refused(tmp_path):
    with pytest.raises(sim.SceneError, match="empty schedule"):
        parse_schedule("  ")
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    with pytest.raises(sim.SceneError, match="regular schedule TOML file"):
        parse_schedule(str(fifo))


@pytest.mark.parametrize("name", ["a" * 300, "a\x00b", "x/y", "..", "", 3])
def test_scene_names_that_cannot_name_a_folder_are_refused(tmp_path, name):
    """The name becomes the output folder's name: a too long one, a control character or a path separator is
    refused when the scene is read, not after the run."""
    import dataclasses

    with pytest.raises(sim.SceneError, match="name"):
        dataclasses.replace(sim.load_scene("booms_rotatable_hub"), name=name)
