"""The Python API refuses what it cannot honour as asked with a SceneError that names the argument, before any
work, and accepts numpy scalars where it accepts Python numbers."""

import math

import numpy as np
import pytest

import sim
from sim import SceneError, Simulator, simulate

COARSE = {"booms.particles": 8}


@pytest.mark.parametrize("scene", [None, 3, {"hub": {}}, 2.5])
def test_simulate_refuses_what_is_not_a_scene(scene):
    with pytest.raises(SceneError, match="scene"):
        simulate(scene, t_end=0.01)


@pytest.mark.parametrize("t_end", ["0.1", math.nan, math.inf, -1.0, 0.0, True])
def test_simulate_refuses_a_bad_end_time_before_running(t_end):
    with pytest.raises(SceneError, match="t_end"):
        simulate("booms_rotatable_hub", "case_c", t_end, **COARSE)


@pytest.mark.parametrize("target", ["1", math.nan, [1.0], True])
def test_advance_refuses_what_is_not_a_time(target):
    s = Simulator("booms_rotatable_hub", **COARSE)
    with pytest.raises(SceneError, match="advance.t_target"):
        s.advance(target)


def test_release_refuses_more_than_the_boom_and_non_integer_particle_counts():
    s = Simulator("booms_rotatable_hub", **COARSE)
    with pytest.raises(SceneError, match="release.length"):
        s.release(10.0)  # a 0.826 m boom
    with pytest.raises(SceneError, match="release_particles.count"):
        s.release_particles(1.5)
    with pytest.raises(SceneError, match="release_particles.count"):
        s.release_particles(8)  # 7 free particles per boom at most beside the clamp
    assert s.release_particles(np.int64(2)).particles == 2
    s.release(0.826 - 2 * s.model.element_length)  # the rest, exactly
    assert s.free_particles == 7


def test_numpy_scalars_are_accepted_as_scene_values():
    scene = sim.load_scene("booms_rotatable_hub").replace(**{"booms.particles": np.int64(8), "run.cfl": np.float32(0.5),
                                                              "hub.rotatable": np.bool_(True)})
    assert type(scene.booms.particles) is int and type(scene.run.cfl) is float and scene.hub.rotatable is True
    Simulator(scene).advance(np.float64(0.01))


@pytest.mark.parametrize("t_end", ["x", math.nan, -1.0])
def test_ensemble_refuses_a_bad_end_time_before_any_replica(t_end):
    with pytest.raises(SceneError, match="t_end"):
        sim.ensemble("booms_rotatable_hub", "case_c", replicas=2, t_end=t_end, **COARSE)


def test_an_empty_scene_file_is_refused(tmp_path):
    (tmp_path / "empty.toml").write_text("")
    with pytest.raises(SceneError, match="empty"):
        sim.load_scene(tmp_path / "empty.toml")


@pytest.mark.parametrize("fields, t_end", [({"run.dt": 1e-12}, 1.0), ({}, 1e6)])
def test_runs_of_days_or_of_a_history_beyond_memory_are_refused_before_the_work(fields, t_end):
    """3e11 steps at dt 1e-12 s, or a million simulated seconds of samples: a SceneError with the estimate, at
    once."""
    s = Simulator("booms_rotatable_hub", **COARSE, **fields)
    with pytest.raises(SceneError, match="steps"):
        s.advance(t_end)
    assert s.steps == 0


@pytest.mark.parametrize("bad", ["shape", "nan", "text"])
def test_set_state_refuses_a_wrong_shape_or_a_non_finite_state_and_writes_nothing(bad):
    """A state the integration cannot start from (NaN, the wrong shape, not numbers) is refused naming the
    argument; the other array given in the same call is not written either."""
    s = Simulator("booms_rotatable_hub", **COARSE)
    before = s.vel.copy()
    pos = {"shape": np.zeros(3), "nan": np.full_like(s.pos, np.nan), "text": "here"}[bad]
    with pytest.raises(SceneError, match="set_state.pos"):
        s.set_state(pos=pos, vel=before + 1.0)
    assert np.array_equal(s.vel, before)


def test_none_is_refused_where_a_field_has_nothing_to_derive():
    """None means "derive it" (the contact penalty from the mesh); for a field without such a default it is an
    error naming the field, not a TypeError later."""
    base = sim.load_scene("booms_rotatable_hub")
    assert base.replace(**{"hub.contact_stiffness": None}).hub.contact_stiffness is None
    with pytest.raises(SceneError, match="booms.particles"):
        base.replace(**{"booms.particles": None})


def test_ensemble_takes_numpy_integers_for_its_counts():
    ens = sim.ensemble("booms_rotatable_hub", "case_c", replicas=np.int64(2), seed=np.int64(3),
                       workers=np.int64(1), t_end=0.02, **COARSE)
    assert len(ens.runs) == 2
