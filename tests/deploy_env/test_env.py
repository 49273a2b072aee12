"""The deployment environment: API checks, determinism, additivity of the return, agreement with sim."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import deploy_env
import sim
from deploy_env import StepwiseDeploymentEnv, action_for
from deploy_env.observations import OBS_NAMES
from deploy_env.spaces import map_action, particles_for

FAST = {"settle_time": 0.5, "delay_max": 0.6}


@pytest.mark.parametrize("scene", ["booms_rotatable_hub", "booms_fixed_hub"])
def test_checkers_pass_without_warnings(scene):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("deploy_env:StepwiseDeployment-v0", scene=scene, render_mode="rgb_array",
                           **FAST).unwrapped)
        sb3_check_env(StepwiseDeploymentEnv(scene=scene, **FAST), warn=True)


def test_checkers_pass_on_the_ticking_environment():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("deploy_env:StepwiseDeployment-v0", control_interval=0.05, **FAST).unwrapped)
        sb3_check_env(StepwiseDeploymentEnv(control_interval=0.05, **FAST), warn=True)


def _rollout(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info))
        if term or trunc:
            break
    return out


def _same(a, b):
    if isinstance(a, tuple):
        return all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    return a == b


def test_same_seed_same_actions_identical():
    kw = {"randomize": {"damping": (0.8, 1.2), "ei_scale": (0.8, 1.2), "hub_inertia": (0.8, 1.2),
                        "friction": (0.5, 2.0)}, **FAST}
    acts = [np.array([-0.4, 0.3], np.float32), np.array([0.2, -1.0], np.float32), np.zeros(2, np.float32)]
    a = _rollout(StepwiseDeploymentEnv(**kw), acts, seed=3)
    b = _rollout(StepwiseDeploymentEnv(**kw), acts, seed=3)
    assert all(_same(x, y) for x, y in zip(a, b, strict=True))
    e3, e4 = StepwiseDeploymentEnv(**kw), StepwiseDeploymentEnv(**kw)
    e3.reset(seed=3)
    e4.reset(seed=4)
    assert e3.scene.booms.damping_ratio != e4.scene.booms.damping_ratio


def test_pickle_roundtrip_mid_episode():
    env = StepwiseDeploymentEnv(**FAST)
    env.reset(seed=0)
    env.step(np.array([-0.5, 0.0], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    a = env.step(np.array([0.0, 0.0], np.float32))
    b = clone.step(np.array([0.0, 0.0], np.float32))
    assert _same(a, b)


def test_subproc_vec_env_rollout():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env("deploy_env:StepwiseDeployment-v0", n_envs=2, vec_env_cls=SubprocVecEnv,
                        env_kwargs=FAST, seed=0)
    try:
        venv.reset()
        for _ in range(4):
            obs, rewards, dones, infos = venv.step(np.zeros((2, 2), np.float32))
            assert obs.shape == (2, len(OBS_NAMES)) and np.all(np.isfinite(obs)) and np.all(np.isfinite(rewards))
    finally:
        venv.close()


@pytest.mark.parametrize("cost", ["rms", "acceleration", "peak"])
def test_return_is_integral_over_whole_deployment(cost):
    """The episode return equals the cost of the same deployment simulated in one piece with sim."""
    env = StepwiseDeploymentEnv(cost=cost, time_penalty=0.3, **FAST)
    env.reset(seed=0)
    total, counts, done = 0.0, [], False
    while not done:
        obs, r, term, trunc, info = env.step(np.array([-0.3, 0.1], np.float32))
        total += r
        counts.append(info["released_particles"])
        done = term or trunc
    s = sim.Simulator(env.scene)
    for n, rep in zip(counts, env.sim.releases, strict=True):
        s.advance(rep.time)
        s.release_particles(n)
    s.advance(env.sim.t)
    times, rate, accel = s.samples_since(0.0)
    dt = s.sample_interval
    expected = {"rms": np.sum(rate**2) * dt, "acceleration": np.sum(accel**2) * dt,
                "peak": np.max(np.abs(rate))}[cost]
    assert np.array_equal(s.results().hub_rate, env.sim.results().hub_rate)
    assert total == pytest.approx(-expected - 0.3 * env.sim.t, rel=1e-12, abs=1e-12)


def test_paper_schedule_through_env_reproduces_simulate():
    env = StepwiseDeploymentEnv(delay_min=0.0, delay_max=2.0, settle_time=4.0 - 2.3)
    env.reset(seed=0)
    assert env.scene.imperfections.seed != sim.load_scene("booms_rotatable_hub").imperfections.seed
    ref = sim.simulate(env.scene, schedule="paper")  # the episode's own realisation
    for rep in ref.releases:
        remaining = env._n_releasable - env.sim.free_particles
        frac = rep.particles / remaining
        env.step(action_for(frac, rep.time - env.sim.t, 0.0, 2.0))
    got = env.sim.results()
    assert [r.particles for r in env.sim.releases] == [r.particles for r in ref.releases]
    assert np.array_equal(got.t, ref.t)
    assert np.array_equal(got.hub_rate, ref.hub_rate)
    assert np.array_equal(got.tip, ref.tip)


def test_invalid_actions():
    env = StepwiseDeploymentEnv(**FAST)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0], np.float32))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, np.inf], np.float32))
    d = map_action(np.array([5.0, -7.0]), 0.1, 2.0)
    assert d.fraction == 1.0 and d.delay == 0.1
    assert particles_for(0.0, 10) == 1 and particles_for(1.0, 10) == 10


def test_divergence_truncates_with_penalty():
    scene = sim.load_scene("booms_rotatable_hub").replace(**{"run.dt": 3e-5})
    env = StepwiseDeploymentEnv(scene=scene, stepper="verlet", divergence_penalty=50.0, **FAST)
    env.reset(seed=0)
    obs, r, term, trunc, info = env.step(np.array([1.0, -1.0], np.float32))
    if not trunc:
        obs, r, term, trunc, info = env.step(np.array([1.0, -1.0], np.float32))
    assert trunc and not term and info["diverged"]
    assert "diverged" in info["error"] and info["reward_divergence"] == -50.0
    assert np.all(np.isfinite(obs)) and np.isfinite(r)


def test_render_rgb_array():
    env = StepwiseDeploymentEnv(render_mode="rgb_array", **FAST)
    env.reset(seed=0)
    env.step(np.array([0.0, 0.0], np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 5  # something is drawn
    assert StepwiseDeploymentEnv.metadata["render_fps"] > 0


def test_last_decision_releases_the_rest_and_terminates():
    env = StepwiseDeploymentEnv(max_releases=2, **FAST)
    env.reset(seed=0)
    _, _, term, _, info = env.step(np.array([-1.0, -1.0], np.float32))
    assert not term and info["released_particles"] == 1
    _, _, term, _, info = env.step(np.array([-1.0, -1.0], np.float32))
    assert term and info["released_particles"] == 30
    assert info["sim_time"] == pytest.approx(0.1 + 0.1 + 0.5, abs=1e-5)
    with pytest.raises(RuntimeError):
        env.step(np.zeros(2, np.float32))


def test_registered_on_import():
    assert deploy_env.ENV_ID in gym.registry


def test_bad_kwargs():
    with pytest.raises(ValueError, match="cost"):
        StepwiseDeploymentEnv(cost="loud")
    with pytest.raises(ValueError, match="randomize"):
        StepwiseDeploymentEnv(randomize={"colour": (1, 2)})
    with pytest.raises(ValueError, match="delay"):
        StepwiseDeploymentEnv(delay_min=2.0, delay_max=1.0)


def test_membrane_scene_episode():
    """The environment drives a membrane scene too (explicit Verlet, the membrane's nodes ride and release with
    the booms); a short episode gives finite observations and a negative return."""
    env = StepwiseDeploymentEnv(scene="membrane_rotatable_hub", max_releases=3, delay_min=0.0, delay_max=0.2,
                                settle_time=0.1)
    obs, _ = env.reset(seed=0)
    assert env.unwrapped.sim.stepper == "verlet" and env.unwrapped.sim.model.membrane is not None
    total, done = 0.0, False
    while not done:
        obs, r, term, trunc, info = env.step(np.array([-0.3, -1.0], np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        total += r
        done = term or trunc
    assert term and not trunc and total < 0.0
    assert env.unwrapped.sim.free_particles == env.unwrapped.sim.model.n_particles - 1


def test_observation_table_and_reward_terms_follow_their_spec_lists():
    """The docstring's observation table is the spec list's; every reward term is in info and they sum."""
    from deploy_env.observations import OBSERVATION, docstring_table
    from deploy_env.rewards import REWARD_TERMS

    assert docstring_table() in StepwiseDeploymentEnv.__doc__
    env = StepwiseDeploymentEnv(max_releases=2, settle_time=0.2)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (len(OBSERVATION),)
    _, reward, *_, info = env.step(np.array([0.0, -1.0], dtype=np.float32))
    assert reward == pytest.approx(sum(info[f"reward_{n}"] for n in REWARD_TERMS), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("bad", [np.zeros((2, 1)), np.array([1j, 0]), np.array(["0", "0"]), np.zeros(3), [0.1]])
def test_actions_must_be_two_real_numbers(bad):
    env = StepwiseDeploymentEnv(max_releases=2, settle_time=0.1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must"):
        env.step(bad)


@pytest.mark.parametrize("kw", [{"vibration_weight": float("nan")}, {"time_penalty": -1.0},
                                {"divergence_penalty": float("inf")}, {"vibration_weight": True}])
def test_reward_weights_are_validated(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        StepwiseDeploymentEnv(**kw)


def test_no_step_after_the_episode_ended_and_a_step_longer_than_the_samples_is_refused():
    env = StepwiseDeploymentEnv(max_releases=1, settle_time=0.05, delay_max=0.1)
    env.reset(seed=0)
    *_, terminated, truncated, _ = env.step(np.array([1.0, -1.0], dtype=np.float32))
    assert terminated or truncated
    with pytest.raises(RuntimeError, match="ended"):
        env.step(np.array([0.0, 0.0], dtype=np.float32))
    env = StepwiseDeploymentEnv(scene=sim.load_scene("booms_rotatable_hub").replace(**{"run.dt": 1.0}))
    with pytest.raises(sim.SceneError, match="run.dt"):
        env.reset(seed=0)


@settings(max_examples=60, deadline=None)
@given(action=st.one_of(
    hnp.arrays(dtype=st.sampled_from([np.float32, np.float64, np.int64, np.complex128, np.bool_]),
               shape=st.sampled_from([(2,), (1,), (3,), (2, 1), ()]),
               elements=None),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=3),
    st.text(max_size=3)))
def test_any_action_is_a_documented_error_or_a_finite_step(action):
    env = _PROPERTY_ENV
    env.reset(seed=0)
    try:
        obs, reward, *_ = env.step(action)
    except ValueError as exc:
        assert "action must" in str(exc)
    else:
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)


_PROPERTY_ENV = StepwiseDeploymentEnv(scene=sim.load_scene("booms_rotatable_hub").replace(**{"booms.particles": 8}),
                                      max_releases=2, delay_min=0.0, delay_max=0.05, settle_time=0.05)


def test_history_terms_see_the_previous_step():
    """step_peak_rate is the step's own peak (info["peak_hub_rate"]), the rms lies between 0 and it, and the
    episode peak is the running maximum over the steps."""
    from deploy_env.observations import RATE_SCALE

    env = StepwiseDeploymentEnv(**FAST)
    obs, _ = env.reset(seed=0)
    k = {name: OBS_NAMES.index(name) for name in ("step_peak_rate", "step_rms_rate", "episode_peak_rate")}
    assert all(obs[i] == 0.0 for i in k.values())
    running = 0.0
    for a in ([-0.6, -1.0], [-0.6, 0.0], [0.0, 0.0]):  # release at once, then wait 0.3 s twice
        obs, _, _, _, info = env.step(np.array(a, np.float32))
        running = max(running, info["peak_hub_rate"])
        assert obs[k["step_peak_rate"]] == pytest.approx(info["peak_hub_rate"] / RATE_SCALE, rel=1e-6)
        assert 0.0 <= obs[k["step_rms_rate"]] <= obs[k["step_peak_rate"]]
        assert obs[k["episode_peak_rate"]] == pytest.approx(running / RATE_SCALE, rel=1e-6)
    assert obs[k["step_rms_rate"]] > 0.0


def test_history_of_a_step_without_samples_is_zero():
    """A release with no delay covers no sample: its history terms are 0 (like its info["peak_hub_rate"]), not
    the values of the step before."""
    env = StepwiseDeploymentEnv(scene=sim.load_scene("booms_rotatable_hub").replace(**{"booms.particles": 8}),
                                max_releases=4, delay_min=0.0, delay_max=0.05, settle_time=0.05)
    env.reset(seed=0)
    k = [OBS_NAMES.index(name) for name in ("step_peak_rate", "step_rms_rate")]
    env.step(np.array([-0.6, 1.0], np.float32))  # wait 0.05 s, then release part
    obs, _, _, _, info = env.step(np.array([-0.6, 1.0], np.float32))  # the booms move during this wait
    assert info["dt"] > 0.0 and obs[k[0]] > 0.0 and obs[k[1]] > 0.0
    obs, _, _, _, info = env.step(np.array([-0.6, -1.0], np.float32))  # no delay, not the last release
    assert info["dt"] == 0.0 and info["peak_hub_rate"] == 0.0
    assert obs[k[0]] == 0.0 and obs[k[1]] == 0.0


@pytest.mark.parametrize("kw, match", [
    ({"max_releases": True}, "max_releases"), ({"max_releases": 2.0}, "max_releases"),
    ({"settle_time": "1"}, "settle_time"), ({"settle_time": 1e4}, "settle_time"),
    ({"delay_max": 1e4}, "delay_max"), ({"delay_max": "1"}, "delay"),
    ({"randomize": {"damping": (1.0, float("inf"))}}, "randomize"), ({"randomize": {"damping": 2.0}}, "randomize"),
    ({"randomize": [("damping", (0.8, 1.2))]}, "randomize"),
    ({"scene": "cantilever"}, "nothing stowed to release"),
    ({"rate_history": True}, "rate_history"), ({"rate_history": 2.0}, "rate_history"),
    ({"rate_history": -1}, "rate_history"), ({"rate_history": 65}, "rate_history"),
    ({"scene_overrides": ["hub.contact_model"]}, "scene_overrides"),
    ({"scene_overrides": {"hub.contact_model": "glue"}}, "contact_model"),
    ({"control_interval": 0.0}, "control_interval"), ({"control_interval": 5.0}, "control_interval"),
    ({"control_interval": "0.02"}, "control_interval"), ({"control_interval": True}, "control_interval"),
    ({"control_interval": float("nan")}, "control_interval"),
])
def test_constructor_refuses_what_it_cannot_honour(kw, match):
    """A bool is not a count, a string not a time, an infinite range not a draw, and a wait of hours per decision
    is refused at construction rather than run."""
    with pytest.raises(ValueError, match=match):
        StepwiseDeploymentEnv(**kw)


def test_numpy_integer_counts_and_reset_options_are_checked():
    env = StepwiseDeploymentEnv(max_releases=np.int64(2), settle_time=0.1)
    assert env.max_releases == 2 and type(env.max_releases) is int
    with pytest.raises(ValueError, match="reset options"):
        env.reset(options=[1])


def test_rate_history_is_the_hub_rate_before_the_decision():
    """With rate_history = n the observation ends with the hub rate at 5, 10, ... 5n ms before the decision
    (/ 10 rad/s), read from the run's own samples; zeros before t = 0; the checkers pass on the longer space;
    and the named terms before it are those of the environment without it, the same episode."""
    from deploy_env.observations import HISTORY_SPACING, OBS_NAMES, RATE_SCALE

    kw = {**FAST, "max_releases": 4, "delay_max": 0.25, "delay_min": 0.1}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("deploy_env:StepwiseDeployment-v0", rate_history=8, **kw).unwrapped)
    env, plain = StepwiseDeploymentEnv(rate_history=8, **kw), StepwiseDeploymentEnv(**kw)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (len(OBS_NAMES) + 8,) and not obs[len(OBS_NAMES):].any()
    plain.reset(seed=3)
    action = np.array([-0.6, 0.0], np.float32)
    for _ in range(2):
        obs, *_ = env.step(action)
        ref, *_ = plain.step(action)
    assert np.array_equal(obs[:len(OBS_NAMES)], ref)
    r = env.sim.results()
    lags = env.sim.t - HISTORY_SPACING * np.arange(1, 9)
    expect = np.interp(lags, r.t, r.hub_rate) / RATE_SCALE
    assert np.allclose(obs[len(OBS_NAMES):], expect, rtol=1e-5, atol=1e-7) and np.abs(expect).max() > 1e-3


def test_scene_overrides_set_scene_fields():
    env = StepwiseDeploymentEnv(scene_overrides={"hub.contact_model": "rigid", "run.stepper": "verlet"},
                                stepper="auto", **FAST)
    env.reset(seed=0)
    assert env.sim.scene.hub.contact_model == "rigid" and env.scene.run.stepper == "auto"


TICK = {"control_interval": 0.02, "max_releases": 3, "delay_max": 0.2, "settle_time": 0.3}


def test_control_interval_waits_or_releases_at_each_tick_and_always_ends():
    """With a control interval every step is one interval: a[1] <= 0 waits, a[1] > 0 releases a[0]'s fraction at
    the decision; the release window (max_releases * delay_max) forces the rest out, the settle follows in that
    step, and the reward still sums to minus the whole run's worst peak (the cost is additive over steps)."""
    env = StepwiseDeploymentEnv(cost="peak", **TICK)
    env.reset(seed=1)
    wait = np.array([0.0, -1.0], np.float32)
    _, _, term, _, info = env.step(wait)
    assert not term and info["released_particles"] == 0 and info["dt"] == pytest.approx(0.02)
    _, _, _, _, info = env.step(np.array([-0.5, 0.5], np.float32))  # a quarter of what remains, now
    assert info["released_particles"] == particles_for(0.25, env._n_releasable)
    assert env.sim.releases[0].time == pytest.approx(0.02) and info["dt"] == pytest.approx(0.02)
    total, steps, term = 0.0, 2, False
    while not term:
        _, r, term, trunc, info = env.step(wait)  # never asks: the window releases the rest
        total += r
        steps += 1
        assert not trunc
    assert env.sim.free_particles == env._n_releasable and len(env.sim.releases) == 2
    assert env.sim.releases[-1].time == pytest.approx(0.6, abs=0.021)
    assert env.sim.t == pytest.approx(env.sim.releases[-1].time + 0.3)
    assert steps == pytest.approx(0.6 / 0.02 + 1, abs=1)


def test_control_interval_replays_a_schedule_on_its_ticks():
    """A schedule agent on the ticking environment releases on the tick nearest each release time, so a
    schedule on the tick grid is played exactly: the same releases as the delay-choosing environment's."""
    from agents.base import EnvFacts
    from agents.evaluate import run_episode
    from agents.schedules import ScheduleAgent
    from sim.config.schedule import Schedule

    sched = Schedule(((0.04, 0.2), (0.3, 0.3), (0.5, 0.326)), "on the grid")
    got = {}
    for kw in ({}, {"control_interval": 0.02}):
        env = StepwiseDeploymentEnv(**{**TICK, **kw})
        agent = ScheduleAgent(EnvFacts.of(env), sched)
        run_episode(env, agent, seed=4, imperfection_seed=7)
        got[bool(kw)] = [(round(r.time, 9), r.particles) for r in env.sim.releases]
    assert got[True] == got[False] and len(got[True]) == 3
