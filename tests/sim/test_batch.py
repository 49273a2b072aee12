"""KernelBatch: simulators driven from several tasks advance in shared kernel calls and give the results they give
alone, bit for bit; a task's divergence or error stays its own."""

import numpy as np
import pytest

import sim
from sim.batch import KernelBatch
from sim.errors import SimulationDiverged
from sim.model.imperfections import replica_seed

# small and short, with the scene's imperfections: per-boom release delays split the segments at different times
SCENE = sim.load_scene("booms_rotatable_hub").replace(**{"booms.particles": 12, "run.t_end": 0.6,
                                                         "run.snapshot_times": [0.25]})
SCHEDULE = [(0.05, 0.25), (0.3, 0.5)]
SCHEDULE_TEXT = ",".join(f"{t}:{length}" for t, length in SCHEDULE)


def _run(seed: int, scene: sim.Scene = SCENE):
    """A replica's results and end state, or the divergence it raised."""
    s = sim.Simulator(scene.with_seed(seed))
    try:
        for t, length in SCHEDULE:
            s.advance(t)
            s.release(length)
        s.advance(SCENE.run.t_end)
    except SimulationDiverged as exc:
        return exc
    r = s.results()
    return s.stepper, r.t, r.hub_rate, r.tip_radius, r.energy, s.pos.copy(), s.vel.copy(), len(s.snapshots)


SEEDS = [replica_seed(5, r) for r in range(5)]


def test_batched_replicas_are_the_replicas_run_alone():
    """Five imperfection draws (different release delays, so different segment boundaries), batched on two cores
    and on one: every sample and the end state equal the sequential runs exactly, and on one core segments of
    several replicas shared calls."""
    alone = [_run(s) for s in SEEDS]
    assert alone[0][0] == "verlet_lanes"
    for cores in (2, 1):
        kb = KernelBatch(cores)
        batched = kb.map(_run, SEEDS)
        kb.close()
        if cores == 1:  # while the one core runs a call, the other replicas queue their segments
            assert kb.segments > kb.calls
        for a, b in zip(alone, batched, strict=True):
            assert a[0] == b[0] and a[-1] == b[-1] == 1
            for x, y in zip(a[1:-1], b[1:-1], strict=True):
                np.testing.assert_array_equal(x, y)


def test_batched_implicit_chords_are_the_replicas_run_alone():
    """implicit_axial with rigid hub contact batched on one core: its multipliers, the Newton iteration's warm
    start, are each simulator's own, so every sample and the end state equal the runs alone."""
    scene = SCENE.replace(**{"run.stepper": "implicit_axial", "hub.contact_model": "rigid", "run.cfl": 0.25})
    alone = [_run(s, scene) for s in SEEDS[:3]]
    kb = KernelBatch(1)
    batched = kb.map(lambda seed: _run(seed, scene), SEEDS[:3])
    kb.close()
    assert kb.segments > kb.calls
    for a, b in zip(alone, batched, strict=True):
        assert a[0] == b[0] == "implicit_axial"
        for x, y in zip(a[1:], b[1:], strict=True):
            np.testing.assert_array_equal(x, y)


def test_a_divergence_stays_with_its_replica():
    """One replica with a step 3x beyond its stable limit diverges (the guard, never NaN); the others' results
    are their runs alone."""
    bad = SCENE.replace(**{"run.cfl": 3.0})

    def task(k: int):
        if k == 1:
            s = sim.Simulator(bad.with_seed(SEEDS[k]))
            s.release(0.8)
            try:
                s.advance(0.3)
            except SimulationDiverged as exc:
                return exc
            return None
        return _run(SEEDS[k])

    kb = KernelBatch(2)
    out = kb.map(task, range(3))
    kb.close()
    assert isinstance(out[1], SimulationDiverged)
    for k in (0, 2):
        np.testing.assert_array_equal(out[k][2], _run(SEEDS[k])[2])


def test_an_error_in_a_task_is_raised_once_all_have_ended():
    """A task's exception reaches the caller after the other tasks finished (no deadlock, nothing lost)."""
    done = []

    def task(k: int):
        if k == 0:
            raise RuntimeError("task 0 failed")
        done.append(_run(SEEDS[k]))
        return k

    kb = KernelBatch(2)
    with pytest.raises(RuntimeError, match="task 0 failed"):
        kb.map(task, range(3))
    assert len(done) == 2
    assert kb.map(lambda k: k * 2, [1, 2]) == [2, 4]  # usable again
    kb.close()


def test_a_simulator_off_the_lane_kernel_steps_by_itself():
    """A scene on the reference ``verlet`` inside a batch runs its own kernel and gives its own results."""
    ref = SCENE.replace(**{"run.stepper": "verlet"}).with_seed(SEEDS[0])

    def task(k: int):
        return sim.simulate(ref if k == 0 else SCENE.with_seed(SEEDS[k]), SCHEDULE_TEXT).hub_rate

    kb = KernelBatch(2)
    out = kb.map(task, range(2))
    kb.close()
    np.testing.assert_array_equal(out[0], sim.simulate(ref, SCHEDULE_TEXT).hub_rate)
    np.testing.assert_array_equal(out[1], sim.simulate(SCENE.with_seed(SEEDS[1]), SCHEDULE_TEXT).hub_rate)


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "2"])
def test_core_count_is_validated(bad):
    with pytest.raises(ValueError, match="cores"):
        KernelBatch(bad)
