"""Imperfections and ensembles: seeded draws, reproducibility over worker counts, statistics, the auto path's
ensemble bias against the fine-step reference."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sim
from sim.ensembles import ensemble, run_replica
from sim.kernels import layout as L
from sim.model.imperfections import ReleaseDelays, draw_booms, replica_seed
from sim.stats import estimate, paired_cvar_difference, paired_difference, t_quantile
from sim.tables import csv_text

SCENE = sim.load_scene("booms_rotatable_hub")


def test_t_quantiles_match_the_tables():
    """Two-sided 95 % points of Student's t (any statistics table): dof 1, 2, 7, 15, 30."""
    for dof, t in ((1, 12.7062), (2, 4.3027), (7, 2.3646), (15, 2.1314), (30, 2.0423)):
        assert t_quantile(0.95, dof) == pytest.approx(t, abs=1e-4)


def test_ci_covers_the_true_mean_95_percent_of_the_time():
    """3000 samples of 8 normals: the coverage is a binomial proportion with sd sqrt(.95 .05 / 3000) = 0.4 %;
    3 sd either side."""
    rng = np.random.default_rng(1)
    hits = sum(est.lo <= 2.0 <= est.hi for est in (estimate(rng.normal(2.0, 0.5, 8)) for _ in range(3000)))
    assert abs(hits / 3000 - 0.95) < 3 * math.sqrt(0.95 * 0.05 / 3000)


def test_paired_difference_removes_the_common_part():
    rng = np.random.default_rng(2)
    common = rng.normal(10.0, 3.0, 16)
    a, b = common + 0.5 + rng.normal(0, 0.05, 16), common + rng.normal(0, 0.05, 16)
    d = paired_difference(a, b)
    assert d.lo < 0.5 < d.hi and d.hi - d.lo < 0.2  # unpaired, the CI would be ~3 wide
    with pytest.raises(ValueError, match="equal shapes"):
        paired_difference(a, b[:3])


def test_paired_cvar_difference():
    """A pure shift moves CVaR by exactly the shift, with a zero-width CI; with independent noise on a common part
    the bootstrap CI covers the true shift (0.5: equal distributions shifted) in 300 trials at about its level.
    The percentile bootstrap of a tail mean of 7 of 32 samples under-covers a little, so the band is 0.85-0.99 (the
    binomial sd of the proportion at 300 trials is 1.3 %)."""
    rng = np.random.default_rng(4)
    b = rng.normal(10.0, 2.0, 32)
    d = paired_cvar_difference(b + 0.5, b, resamples=2000)
    assert d.mean == pytest.approx(0.5) and d.lo == pytest.approx(0.5) and d.hi == pytest.approx(0.5)
    hits = 0
    for _ in range(300):
        common = rng.normal(10.0, 2.0, 32)
        a, b = common + 0.5 + rng.normal(0, 0.5, 32), common + rng.normal(0, 0.5, 32)
        e = paired_cvar_difference(a, b, resamples=2000, seed=int(rng.integers(1 << 30)))
        hits += e.lo <= 0.5 <= e.hi
    assert 0.85 <= hits / 300 <= 0.99
    with pytest.raises(ValueError, match="equal 1-d shapes"):
        paired_cvar_difference(a, b[:3])


def test_draws_depend_on_the_seed_only_and_each_magnitude_scales_its_own_normals():
    imp = SCENE.imperfections
    a, b = draw_booms(imp, 6), draw_booms(imp, 6)
    assert np.array_equal(a.ei_scale, b.ei_scale) and not a.ideal
    other = draw_booms(SCENE.with_seed(1).imperfections, 6)
    assert not np.array_equal(a.phase, other.phase)
    no_ei = draw_booms(SCENE.replace(**{"imperfections.ei_sd": 0.0}).imperfections, 6)
    assert np.all(no_ei.ei_scale == 1.0) and np.array_equal(no_ei.phase, a.phase)
    assert np.all(np.abs(a.ei_scale - 1.0) <= 3 * imp.ei_sd + 1e-15)  # clipped at 3 sd
    d = ReleaseDelays(imp, 6)
    first, second = d.next(), d.next()
    assert np.all(first >= 0.0) and np.all(first <= 3 * imp.release_jitter) and not np.array_equal(first, second)
    assert draw_booms(SCENE.ideal().imperfections, 6).ideal


def test_replica_seeds_do_not_depend_on_the_ensemble_size():
    assert [replica_seed(7, r) for r in range(3)] == [replica_seed(7, r) for r in range(5)][:3]
    assert len({replica_seed(7, r) for r in range(100)}) == 100
    assert all(0 <= replica_seed(s, 0) < 2**63 for s in (0, 1, 2**63 - 1))


def test_imperfect_model_is_asymmetric_and_the_ideal_one_symmetric():
    m = sim.build_model(SCENE)
    assert np.ptp(m.ei_boom) > 0.0
    r = np.linalg.norm(m.stowed, axis=2)
    assert np.ptp(r[:, 0]) > 0.0  # radius offsets
    ideal = sim.build_model(SCENE.ideal())
    assert np.all(ideal.ei_boom == 1.0)
    assert np.ptp(np.linalg.norm(ideal.stowed, axis=2)[:, 0]) < 1e-15
    # stowage offsets keep the chords at exactly l0: no axial prestress at rest
    chords = np.linalg.norm(np.diff(m.stowed, axis=1), axis=2)
    assert np.max(np.abs(chords / m.element_length - 1.0)) < 1e-10


def test_release_jitter_frees_booms_at_their_own_times_and_keeps_angular_momentum():
    """Frictionless, undamped, in orbit: a staggered release is internal, total angular momentum stays 0."""
    s = sim.Simulator(SCENE, **{"hub.friction_coefficient": 0.0, "loads.gravity": (0.0, 0.0, 0.0),
                                "booms.damping_ratio": 0.0, "imperfections.release_jitter": 0.005})
    s.release(0.2)
    free = []
    for k in range(1, 21):
        s.advance(k * 1e-3)
        free.append(s.model.n_particles - s.free_start.copy())
    free = np.array(free)
    assert s.free_particles == free[-1].max() and np.all(free[-1] == free[-1][0])  # all released by 20 ms
    first_time = np.argmax(free > 0, axis=0)
    assert len(set(first_time.tolist())) > 1  # at different times
    res = s.results()
    j = res.energy[:, L.E_ANGULAR_MOMENTUM]
    assert np.max(np.abs(j)) < 1e-9 * s.scene.hub.inertia * np.max(np.abs(res.hub_rate))
    assert res.energy_error() < 0.02  # release jumps booked at each boom's own time


@settings(max_examples=60, deadline=None)
@given(field=st.sampled_from(["seed", "ei_sd", "phase_sd", "radius_sd", "release_jitter"]),
       value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 2**64), st.booleans(),
                       st.text(max_size=4)))
def test_imperfection_fields_are_validated(field, value):
    try:
        scene = SCENE.replace(**{f"imperfections.{field}": value})
    except sim.SceneError as exc:
        assert f"imperfections.{field}" in str(exc) and "allowed" in str(exc)
    else:
        got = getattr(scene.imperfections, field)
        assert not isinstance(got, bool) and math.isfinite(got) and got >= 0


def test_ensemble_is_reproducible_whatever_the_worker_count(tmp_path):
    kw = {"replicas": 3, "seed": 11, "t_end": 0.4}
    one = ensemble(SCENE, "paper", workers=1, **kw)
    two = ensemble(SCENE, "paper", workers=2, **kw)
    batched = ensemble(SCENE, "paper", workers=2, batched=True, **kw)
    assert csv_text(*one.table()) == csv_text(*two.table()) == csv_text(*batched.table())
    other = ensemble(SCENE, "paper", workers=2, **{**kw, "seed": 12})
    assert csv_text(*other.table()) != csv_text(*one.table())
    alone = run_replica(SCENE, one.schedule, 0.4, 1, one.runs[1].seed)  # one replica reruns from its seed
    assert np.array_equal(alone.step_peaks, one.runs[1].step_peaks)
    paths = two.save(tmp_path)
    assert {p.name for p in paths} == {"ensemble.csv", "summary.json", "hub_rate_band.png"}


def test_ensemble_refuses_ideal_scenes_and_bad_arguments():
    with pytest.raises(sim.SceneError, match="imperfections"):
        ensemble(SCENE.ideal(), replicas=2)
    for kw, field in (({"replicas": 0}, "replicas"), ({"seed": -1}, "seed"), ({"workers": 0}, "workers"),
                      ({"batched": "yes"}, "batched")):
        with pytest.raises(sim.SceneError, match=field):
            ensemble(SCENE, **kw)


def test_cli_writes_the_ensemble_files(tmp_path):
    out = tmp_path / "ens"
    proc = subprocess.run([sys.executable, "-m", "sim", "run", "booms_rotatable_hub", "--schedule", "case_c",
                           "--replicas", "2", "--t-end", "1.2", "--quiet", "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    import json

    summary = json.loads((out / "summary.json").read_text())["ensemble"]
    for key in ("replicas", "seed", "peak_per_step_mean", "peak_per_step_sd", "peak_per_step_ci95",
                "worst_peak_mean", "worst_peak_sd", "worst_peak_ci95", "final_tip_radius_mean",
                "final_hub_angle_mean"):
        assert key in summary
    assert summary["replicas"] == 2 and len(summary["peak_per_step_ci95"]) == 2
    header = (out / "ensemble.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["replica", "seed", "peak_step_1", "peak_step_2", "worst_peak"]


@pytest.mark.slow
def test_auto_is_unbiased_against_the_fine_step_reference():
    """The deployment is chaotic, so only statistics are defined: case C, 8 replicas to 2.5 s, the default path
    (auto = full Verlet on the lane kernel at cfl 0.9) against the reference kernel at half its step, on the same
    draws. Every per-step mean agrees within max(2 %, t SE of the paired difference), t the Student quantile of a
    0.3 % two-sided false-alarm rate per step for 7 degrees of freedom (4.44; 3 SE would be 2 %). With 8 draws
    this catches a bias of roughly 12 % or more (the cyclic stepper's is 23 % on step 2, ensemble_bias.md); the
    default step's smaller effect on this step, +4 % on 32 draws (README, Steppers), needs more draws than a test
    affords."""
    kw = {"replicas": 8, "seed": 3, "t_end": 2.5}
    fast = ensemble(SCENE, "case_c", **kw)
    ref = ensemble(SCENE, "case_c", **kw, **{"run.cfl": 0.45, "run.stepper": "verlet"})
    assert fast.summary()["stepper"] == "verlet_lanes"
    t = t_quantile(0.997, kw["replicas"] - 1)
    for k in range(3):
        d = paired_difference(fast.peaks()[:, k], ref.peaks()[:, k])
        assert abs(d.mean) <= max(0.02 * ref.peaks()[:, k].mean(), t * d.se), (k, d)


def test_one_replica_summary_is_standard_json(tmp_path):
    """One replica has no spread: its sd and CI are not numbers, and summary.json holds null there (standard
    JSON), never NaN or Infinity."""
    ens = ensemble(SCENE, "0:0.4", replicas=1, seed=1, t_end=0.2, **{"booms.particles": 8})
    ens.save(tmp_path)

    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")

    summary = json.loads((tmp_path / "summary.json").read_text(), parse_constant=refuse)["ensemble"]
    assert summary["replicas"] == 1 and summary["worst_peak_sd"] is None
    assert summary["worst_peak_mean"] > 0
