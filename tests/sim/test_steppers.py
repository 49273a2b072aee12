"""Steppers: the cyclic reduction is exact for symmetric scenes and refused otherwise; ``auto`` never assumes
the symmetry (the symmetric solution is unstable: docs/ensemble_bias.md)."""

import dataclasses

import numpy as np
import pytest

import sim
from sim.steppers.auto import candidates, measured_errors, resolve_stepper

IDEAL = sim.load_scene("booms_rotatable_hub").ideal()


def test_cyclic_matches_full_stepper_before_round_off_grows():
    """Both integrate the same equations; the full six-boom run only differs by round-off, which the
    deployment amplifies (by ~e per 10 ms with the constant law). Over the first 50 ms they agree to 1e-6."""
    kw = {"booms.ei_law": "constant", "t_end": 0.05}
    full = sim.simulate(IDEAL, stepper="verlet", **kw)
    cyc = sim.simulate(IDEAL, stepper="verlet_cyclic", **kw)
    assert np.array_equal(full.t, cyc.t)
    scale = np.abs(full.hub_rate).max()
    assert np.max(np.abs(full.hub_rate - cyc.hub_rate)) < 1e-6 * scale
    assert np.max(np.abs(full.tip - cyc.tip)) < 1e-6
    assert cyc.energy[-1, 0] == pytest.approx(full.energy[-1, 0], rel=1e-6)


def test_cyclic_refused_for_asymmetric_scene():
    fixed = sim.load_scene("booms_fixed_hub")
    with pytest.raises(sim.SceneError, match="in-plane gravity"):
        sim.Simulator(fixed.ideal(), stepper="verlet_cyclic", **{"loads.gravity": (1.0, 0.0, -9.81)})
    with pytest.raises(sim.SceneError, match="count = 1"):
        sim.Simulator("cantilever", stepper="verlet_cyclic")
    with pytest.raises(sim.SceneError, match="imperfections differ"):
        sim.Simulator(fixed, stepper="verlet_cyclic")


def test_auto_is_the_full_model_even_for_symmetric_scenes():
    """auto integrates every boom: the lane kernel for booms and hub alone, the reference kernel otherwise."""
    assert resolve_stepper(IDEAL) == "verlet_lanes"
    assert resolve_stepper(sim.load_scene("booms_rotatable_hub")) == "verlet_lanes"
    assert resolve_stepper(sim.load_scene("cantilever")) == "verlet_lanes"
    assert resolve_stepper(sim.load_scene("membrane_fixed_hub")) == "verlet"
    assert resolve_stepper(sim.load_scene("booms_rotatable_hub").replace(**{"contact.booms": True})) == "verlet"
    assert sim.simulate(IDEAL, t_end=0.01).stepper == "verlet_lanes"
    assert all(not c.endswith("_cyclic") for c in candidates(IDEAL))
    assert candidates(sim.load_scene("membrane_fixed_hub")) == ["implicit_axial", "verlet"]


def test_auto_takes_the_long_step_only_where_it_was_shown_unbiased_and_faster():
    """The reference's model (rigid hub contact and hinge dashpots): implicit_axial, its step 18x the explicit one;
    without the dashpots (the guard stops the long step there), with the penalty, or with a bending law 100x stiffer
    (the long step shortens to under 4x the explicit one, where it is slower): the explicit lane kernel."""
    from sim.reports.convergence import reference_fields

    ref = sim.load_scene("booms_rotatable_hub").replace(**reference_fields())
    assert resolve_stepper(ref) == "implicit_axial"
    assert resolve_stepper(ref.replace(**{"booms.bending_damping_time": 0.0})) == "verlet_lanes"
    assert resolve_stepper(ref.replace(**{"hub.contact_model": "penalty"})) == "verlet_lanes"
    assert resolve_stepper(ref.replace(**{"booms.ei_scale": 100.0})) == "verlet_lanes"
    assert sim.Simulator(ref).dt > 10 * sim.Simulator(ref, stepper="verlet_lanes").dt


def test_auto_with_tolerance_picks_the_fastest_stepper_that_meets_it():
    """Constant EI, ideal geometry: RATTLE's first-step peak is within 1 % of the quarter-step reference, so a 5 %
    tolerance takes it. With the scene's imperfections the booms move out of phase and RATTLE's chord projection
    fails (the guard stops it), so the next candidate that meets the tolerance is taken. Paper law: RATTLE trips
    the guard, and 0.1 % (below the ill-conditioned problem's error floor) is refused."""

    def first_within(scene):
        errors = measured_errors(scene, sim.simulate)
        return errors, next(name for name, err in errors if err <= scene.run.tolerance)

    const = IDEAL.replace(**{"booms.ei_law": "constant", "run.tolerance": 0.05})
    errors = dict(measured_errors(const, sim.simulate))
    assert errors["rattle"] < 0.01 and resolve_stepper(const, sim.simulate) == "rattle"
    imperfect = sim.load_scene("booms_rotatable_hub").replace(**{"booms.ei_law": "constant", "run.tolerance": 0.05})
    errors, first = first_within(imperfect)
    assert dict(errors)["rattle"] == float("inf") and [n for n, _ in errors] == candidates(imperfect)
    assert resolve_stepper(imperfect, sim.simulate) == first != "rattle"
    paper = sim.load_scene("booms_rotatable_hub").replace(**{"run.tolerance": 0.5})
    errors, first = first_within(paper)
    assert dict(errors)["rattle"] == float("inf") and resolve_stepper(paper, sim.simulate) == first
    with pytest.raises(sim.SceneError, match="run.tolerance"):
        resolve_stepper(paper.replace(**{"run.tolerance": 1e-3}), sim.simulate)
    assert sim.Simulator(const).stepper == "rattle"


def test_every_registered_stepper_says_which_scenes_it_cannot_run():
    from sim import steppers

    membrane = sim.load_scene("membrane_fixed_hub")
    for spec in steppers.SPECS:
        reason = spec.refuses(IDEAL)
        assert reason is None, (spec.name, reason)
        if spec.cyclic:
            assert "imperfections" in spec.refuses(sim.load_scene("booms_rotatable_hub"))
        if not spec.terms >= steppers.MEMBRANE_TERMS:
            assert spec.refuses(membrane)
            with pytest.raises(sim.SceneError, match="run.stepper"):
                sim.Simulator(membrane, stepper=spec.name)
    assert steppers.NAMES == ("auto", *steppers.REGISTRY)


SCENES = ("booms_fixed_hub", "booms_rotatable_hub", "cantilever", "membrane_fixed_hub", "membrane_rotatable_hub")
VARIANTS = {"as shipped": {}, "ideal": "ideal",
            "boom contact and loads": {"contact.booms": True, "loads.gravity": (0.3, 0.0, -9.81),
                                       "loads.tip_force": (0.1, 0.0)}}


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", SCENES)
def test_every_stepper_runs_every_bundled_scene_or_names_why_not(name, variant):
    """Every bundled scene (as shipped, ideal, with boom contact and loads) with every stepper: it runs a few
    steps with exactly the scene's terms (model.assemble.scene_terms), or the stepper refuses it with a
    SceneError naming run.stepper and either a term the scene needs or the symmetry it lacks."""
    from sim import steppers
    from sim.model.assemble import TERMS, scene_terms

    scene = sim.load_scene(name)
    scene = scene.ideal() if variant == "ideal" else scene.replace(**VARIANTS[variant])
    for spec in steppers.SPECS:
        s = scene.replace(**{"run.stepper": spec.name})
        terms = scene_terms(s, spec.inextensible)
        if spec.refuses(s) is None:
            assert set(terms) <= spec.terms, (spec.name, set(terms) - spec.terms)
            m = sim.Simulator(s)
            assert m.model.active_terms == terms
            m.advance(20 * m.dt)
            assert np.isfinite(m.pos).all()
        else:
            with pytest.raises(sim.SceneError, match="run.stepper") as err:
                sim.Simulator(s)
            text = str(err.value)
            assert "cyclic reduction" in text or any(repr(t) in text for t in TERMS), text


def test_a_term_no_stepper_carries_is_a_clear_error(monkeypatch):
    """A term the scene needs that no stepper declares: `auto` and every named stepper refuse the scene with a
    SceneError naming the term (never a traceback, never the term silently dropped)."""
    from sim import steppers

    for spec in steppers.SPECS:
        monkeypatch.setitem(steppers.REGISTRY, spec.name, dataclasses.replace(
            spec, terms=spec.terms - {"boom_lateral_damping"}))
    monkeypatch.setattr(steppers, "SPECS", tuple(steppers.REGISTRY.values()))
    for name in ("auto", *steppers.REGISTRY):
        with pytest.raises(sim.SceneError, match="boom_lateral_damping.*no stepper carries it"):
            sim.Simulator(sim.load_scene("booms_rotatable_hub").ideal(), stepper=name)
