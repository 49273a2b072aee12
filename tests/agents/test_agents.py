"""Agents: each runs an episode, schedule files round-trip, policies load without pickle, foreign pickles are
refused, a tiny PPO run trains/saves/resumes/evaluates, and reports carry their columns."""

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest

from agents import heuristics, schedules
from agents.base import EnvFacts
from agents.config import env_kwargs
from agents.evaluate import columns, evaluate, make_agent, run_episode
from agents.optimize import fresh_seeds, generation_seeds, optimize
from agents.sb3 import (
    PolicyAgent,
    TrainingError,
    latest_checkpoint,
    load_hyperparams,
    load_sb3,
    policy_environment,
    resume_point,
    shipped_policy,
    train,
)
from deploy_env import StepwiseDeploymentEnv
from sim.config.schedule import Schedule
from sim.errors import SceneError

FAST_ENV = env_kwargs(settle_time=0.3)


@pytest.fixture(scope="module")
def env():
    return StepwiseDeploymentEnv(**FAST_ENV)


@pytest.mark.parametrize("spec", ["paper", "case_a", "case_b", "case_c", "equal", "one_shot", "front_loaded",
                                  "random", "settle_then_release", "zv_shaper"])
def test_each_agent_runs_an_episode(env, spec, tmp_path):
    facts = EnvFacts.of(env)
    ep = run_episode(env, make_agent(spec, env, facts, tmp_path), seed=0)
    assert np.isfinite(ep.ret) and ep.ret < 0
    assert env.unwrapped.sim.free_particles == 31  # the boom is fully deployed
    assert all(np.isfinite(ep.step_peaks))


def test_paper_schedules_play_exactly(env):
    facts = EnvFacts.of(env)
    run_episode(env, schedules.named(facts, "paper"), seed=0)
    reps = env.unwrapped.sim.releases
    assert [round(r.time, 4) for r in reps] == [0.0, 0.6, 2.3]
    assert [r.particles for r in reps] == [8, 13, 10]


def test_schedule_file_roundtrip(tmp_path, env):
    s = Schedule(((0.0, 0.3), (0.75, 0.25), (1.5, 0.276)), "mine")
    path = schedules.write_schedule_file(tmp_path / "mine.toml", s, "a test")
    agent = schedules.from_file(EnvFacts.of(env), path)
    assert agent.schedule.releases == s.releases and agent.name == "mine"
    run_episode(env, agent, seed=0)
    assert [round(r.time, 4) for r in env.unwrapped.sim.releases] == [0.0, 0.75, 1.5]


def test_agents_answer_like_sb3(env):
    facts = EnvFacts.of(env)
    obs, _ = env.reset(seed=0)
    for agent in (schedules.equal(facts), heuristics.SettleThenRelease(facts)):
        action, state = agent.predict(obs, deterministic=True)
        assert action.shape == (2,) and action.dtype == np.float32 and state is None
        batch, _ = agent.predict(np.stack([obs, obs]))
        assert batch.shape == (2, 2)


def test_cmaes_saves_a_schedule_that_replays_to_its_fresh_score(tmp_path, coarse_env):
    """The file holds the final search mean; replayed on the fresh draws it gives the re-scored returns, and
    those draws are none of the generations' (the search never saw them)."""
    res = optimize(coarse_env, budget=12, seed=0, out=tmp_path / "best.toml", progress=False, rescore=2, workers=1)
    assert (tmp_path / "best.toml").exists() and len(res.schedule.releases) >= 1
    assert res.generations == 2 and res.fresh_return.n == 2
    agent = schedules.from_file(EnvFacts.of(StepwiseDeploymentEnv(**coarse_env)), tmp_path / "best.toml")
    env = StepwiseDeploymentEnv(**coarse_env)
    fresh = fresh_seeds(0, 2)
    replay = [run_episode(env, agent, s).ret for s in fresh]
    assert np.mean(replay) == pytest.approx(res.fresh_return.mean, abs=1e-6)
    seen = {s for g in range(res.generations) for s in generation_seeds(0, g, 1)}
    assert not seen & set(fresh)
    assert generation_seeds(0, 0, 1) != generation_seeds(0, 1, 1)  # new draws every generation


@pytest.mark.slow
def test_tiny_ppo_trains_saves_resumes_and_evaluates(tmp_path, coarse_env, sb3_temp):
    hp = load_hyperparams()
    hp.update(n_steps=16, batch_size=16, eval_freq=32, checkpoint_freq=32)
    out = tmp_path / "ppo"
    train(coarse_env, 64, out, hyper=hp, progress=False)
    first = latest_checkpoint(out)
    # a file the trainer did not write, dropped among the checkpoints, is never hashed nor resumed from
    foreign_zip, foreign_pkl = (out / "checkpoints" / "rl_model_999_steps.zip",
                                out / "checkpoints" / "rl_model_vecnormalize_999_steps.pkl")
    foreign_zip.write_bytes(first[0].read_bytes())
    foreign_pkl.write_bytes(first[1].read_bytes())
    with pytest.warns(UserWarning, match="not written by this trainer"):
        point = resume_point(out)
    assert point[2] >= 64 and "999" not in point[0].name
    with pytest.warns(UserWarning, match="not written by this trainer"):
        train(coarse_env, 128, out, hyper=hp, resume=True, progress=False)
    manifest = json.loads((out / "manifest.json").read_text())
    assert "checkpoints/rl_model_999_steps.zip" not in manifest["files"] and manifest["final_steps"] >= 128
    with pytest.warns(UserWarning):
        assert latest_checkpoint(out)[0] != first[0]
    assert json.loads((out / "policy.json").read_text())["num_timesteps"] >= 64
    curve = np.genfromtxt(out / "episodes.csv", delimiter=",", names=True, ndmin=1)
    assert curve.size >= 64 // 3 and np.all(np.diff(curve["timesteps"]) >= 0)  # 3-decision episodes, both runs
    assert np.all(curve["peak_hub_rate"] > 0) and np.all(curve["length"] >= 1)
    assert (out / "learning_curve.png").stat().st_size > 1000
    with np.load(out / "policy.npz", allow_pickle=False) as z:
        assert {"w0", "b0", "w_out", "obs_mean", "obs_var"} <= set(z.files)
    assert json.loads((out / "policy.json").read_text())["format"].startswith("stepwise-deploy policy")
    env = StepwiseDeploymentEnv(**coarse_env)
    ep = run_episode(env, PolicyAgent(EnvFacts.of(env), out), 0)
    assert np.isfinite(ep.ret)
    assert not list(sb3_temp.glob("SB3-*")), "stable-baselines3 logged into the temp directory"
    # a checkpoint not listed in the manifest (or altered) is refused
    with pytest.warns(UserWarning, match="not written by this trainer"):
        zip_path, pkl_path = latest_checkpoint(out)
    pkl_path.write_bytes(pkl_path.read_bytes() + b"\0")
    from stable_baselines3.common.env_util import make_vec_env

    with pytest.raises(PermissionError, match="refusing to unpickle"):
        load_sb3(out, zip_path, pkl_path, make_vec_env("deploy_env:StepwiseDeployment-v0", 1, env_kwargs=coarse_env))
    (out / "manifest.json").write_text('{"files": {"final/model.zip": "ab')  # half-written by hand
    with pytest.raises(TrainingError, match="unreadable"):
        resume_point(out)


@pytest.mark.parametrize("argv", [["train", "--residual-on", "examples/best_schedule.toml", "--residual-scale", "5"],
                                  ["evaluate", "--agents", "case_c", "--seed", "-1"],
                                  ["evaluate", "--agents", "case_c", "--workers", "0"],
                                  ["train", "--algorithm", "sac", "--rate-history", "65"]])
def test_bad_training_and_evaluation_settings_are_one_line_errors(tmp_path, capsys, argv):
    from agents.cli import main

    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert argv[-2] in err and "Traceback" not in err


@pytest.mark.slow
def test_resume_from_a_run_that_saved_only_its_final_model(tmp_path, coarse_env):
    """A run shorter than the checkpoint interval leaves only final/: --resume continues from it (its step
    count from the manifest); asking for no more steps than it has, or for zero steps, is a clear error."""
    hp = load_hyperparams()
    hp.update(n_steps=16, batch_size=16, eval_freq=10_000, checkpoint_freq=10_000)
    out = tmp_path / "ppo"
    with pytest.raises(TrainingError, match="timesteps"):
        train(coarse_env, 0, out, hyper=hp, progress=False)
    with pytest.raises(TrainingError, match="holds no model"):
        train(coarse_env, 32, out, hyper=hp, resume=True, progress=False)
    train(coarse_env, 32, out, hyper=hp, progress=False)
    assert latest_checkpoint(out) is None and resume_point(out)[3] == "final model"
    with pytest.raises(TrainingError, match="steps already"):
        train(coarse_env, 16, out, hyper=hp, resume=True, progress=False)
    train(coarse_env, 64, out, hyper=hp, resume=True, progress=False)
    assert json.loads((out / "manifest.json").read_text())["final_steps"] >= 64


@pytest.mark.slow
def test_tiny_sac_trains_resumes_with_its_replay_buffer_and_evaluates(tmp_path, coarse_env):
    """agents train --algorithm sac: checkpoints carry the replay buffer, so a resumed run holds every
    transition of both runs (one environment: the buffer's size is the number of decisions); a SAC run is not
    resumed as PPO; the exported actor plays."""
    from stable_baselines3.common.save_util import load_from_pkl

    hp = load_hyperparams(algorithm="sac")
    hp.update(learning_starts=6, batch_size=8, eval_freq=12, checkpoint_freq=12, buffer_size=1000)
    out = tmp_path / "sac"
    train(coarse_env, 24, out, hyper=hp, progress=False, algorithm="sac")
    files = json.loads((out / "manifest.json").read_text())["files"]
    assert "checkpoints/rl_model_replay_buffer_12_steps.pkl" in files and "final/replay_buffer.pkl" in files
    with pytest.raises(TrainingError, match="holds a sac run"):
        train(coarse_env, 48, out, hyper=load_hyperparams(), resume=True, progress=False)
    train(coarse_env, 48, out, hyper=hp, resume=True, progress=False, algorithm="sac")
    assert load_from_pkl(out / "final" / "replay_buffer.pkl").size() == 48
    meta = json.loads((out / "policy.json").read_text())
    assert meta["algorithm"] == "SAC" and meta["output"] == "tanh"
    env = StepwiseDeploymentEnv(**coarse_env)
    assert np.isfinite(run_episode(env, PolicyAgent(EnvFacts.of(env), out), 0).ret)


def test_shipped_policy_loads_without_pickle_and_only_in_its_environment():
    """The shipped policy acts in the environment it was trained in (policy.json) and is refused, with the flags
    to pass, in one whose decisions or delay range would make it misread its observations."""
    path = shipped_policy("booms_rotatable_hub")
    assert path.exists() and path.with_name("policy.json").exists()
    kw = policy_environment(path)
    env = StepwiseDeploymentEnv(**env_kwargs(max_releases=kw["max_releases"], delay_max=kw["delay_max"],
                                             settle_time=kw["settle_time"]))
    agent = PolicyAgent(EnvFacts.of(env), path)
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs)
    assert action.shape == (2,) and np.all(np.abs(action) <= 1)
    other = StepwiseDeploymentEnv(**env_kwargs(max_releases=kw["max_releases"] + 1, delay_max=kw["delay_max"]))
    with pytest.raises(SceneError, match=f"--max-releases {kw['max_releases']} --delay-max {kw['delay_max']}"):
        PolicyAgent(EnvFacts.of(other), path)


def test_report_files_have_the_columns(tmp_path):
    evaluate(FAST_ENV, ["paper", "case_c", "equal"], episodes=1, out=tmp_path, progress=False)
    header = next(csv.reader((tmp_path / "report.csv").open()))
    assert tuple(header) == columns(3)
    text = (tmp_path / "report.md").read_text()
    assert "| paper |" in text and "| case_c |" in text
    for fig in ("hub_rate.png", "tip_radius.png", "schedules.png"):
        assert (tmp_path / fig).stat().st_size > 1000


def test_randomized_evaluation_reports_worst_case(tmp_path):
    kw = env_kwargs(randomize=True, settle_time=0.3)
    reps = evaluate(kw, ["equal"], episodes=2, out=tmp_path, progress=False)
    rets = [e.ret for e in reps[0].episodes]
    assert rets[0] != rets[1]  # different draws
    assert reps[0].stat("ret", "min") == min(rets)


def test_report_columns_follow_the_number_of_releases(tmp_path):
    """A 4-release schedule file gets four step columns (the number of steps comes from the episodes)."""
    sched = tmp_path / "four.toml"
    sched.write_text("releases = [[0.0, 0.2], [0.3, 0.2], [0.6, 0.2], [0.9, 0.226]]\n")
    kw = dict(FAST_ENV, max_releases=4)
    evaluate(kw, [f"file:{sched}"], episodes=1, out=tmp_path / "rep", progress=False)
    header = next(csv.reader((tmp_path / "rep" / "report.csv").open()))
    assert [h for h in header if h.startswith("peak_step_")] == [f"peak_step_{i}" for i in range(1, 5)]


def test_registry_knows_every_default_agent_and_refuses_unknown_ones(tmp_path):
    from agents.evaluate import DEFAULT_AGENTS
    from agents.registry import known

    names = known()
    assert set(DEFAULT_AGENTS.split(",")) <= set(names) and all(names.values())
    env = StepwiseDeploymentEnv(**FAST_ENV)
    with pytest.raises(ValueError, match="unknown agent 'nope'"):
        make_agent("nope", env, EnvFacts.of(env), tmp_path)
    with pytest.raises(ValueError, match="takes no"):
        make_agent("equal:3", env, EnvFacts.of(env), tmp_path)


@pytest.mark.parametrize("releases", ["[[-0.5, 0.2]]", "[[0.0, 2.0]]", "[]", "[[0.0]]"])
def test_bad_schedule_files_are_one_line_errors(tmp_path, capsys, releases):
    from agents.cli import main

    path = tmp_path / "bad.toml"
    path.write_text(f"releases = {releases}\n")
    assert main(["evaluate", "--agents", f"file:{path}", "--out", str(tmp_path / "rep")]) == 2
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert "Traceback" not in err and len(errors) == 1 and "releases" in errors[0]


@pytest.mark.parametrize("argv", [["--budget", "0"], ["--sigma", "0"], ["--sigma", "nan"], ["--episodes", "0"],
                                  ["--rescore", "0"]])
def test_bad_optimizer_settings_are_one_line_errors(tmp_path, capsys, argv):
    from agents.cli import main

    assert main(["optimize", *argv, "--out", str(tmp_path / "s.toml")]) == 2
    assert argv[0] in capsys.readouterr().err


@pytest.mark.slow
def test_training_killed_mid_run_resumes_from_its_last_checkpoint(tmp_path, coarse_env):
    """SIGKILL a training process once it has listed a checkpoint; --resume continues from that checkpoint (and
    says so), and the run ends with the asked-for steps."""
    import signal
    import subprocess
    import sys
    import time

    import yaml

    hp = load_hyperparams() | {"n_steps": 16, "batch_size": 16, "checkpoint_freq": 32, "eval_freq": 100_000}
    (tmp_path / "hp.yaml").write_text(yaml.safe_dump(hp))
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "agents", "train", "--scene", coarse_env["scene"], "--hyperparams",
           str(tmp_path / "hp.yaml"), "--out", str(out)]
    proc = subprocess.Popen([*cmd, "--timesteps", "100000"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.time() + 240
        while time.time() < deadline:
            manifest = out / "manifest.json"
            if manifest.exists() and any("checkpoints/" in k for k in json.loads(manifest.read_text())["files"]):
                break
            time.sleep(0.5)
        else:
            raise AssertionError("no checkpoint within 240 s")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    point = resume_point(out)
    assert point is not None and point[3] == "checkpoint"
    done = subprocess.run([*cmd, "--timesteps", str(point[2] + 32), "--resume"], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert f"resuming from the checkpoint at {point[2]} steps" in done.stdout
    assert json.loads((out / "manifest.json").read_text())["final_steps"] >= point[2] + 32


def test_evaluation_over_draws_reports_cis_and_paired_differences(tmp_path):
    """Two agents on the same three draws: the report has each agent's CI and the paired difference to the
    baseline; the same schedule twice differs by exactly zero (common random numbers)."""
    sched = tmp_path / "c.toml"
    sched.write_text("releases = [[0.0, 0.342], [1.0, 0.326], [2.0, 0.158]]\n")  # case C, as a file
    reps = evaluate(FAST_ENV, ["case_c", f"file:{sched}"], episodes=3, out=tmp_path / "rep", progress=False)
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "## Statistics over the 3 episodes" in text and "paired difference to case_c" in text
    from agents.evaluate import statistics
    from sim.stats import estimate

    step1 = estimate([e.step_peaks[0] for e in reps[0].episodes])
    assert f"{step1.mean:.2f} [{step1.lo:.2f}, {step1.hi:.2f}]" in text  # per-step CI table

    rows = {r["agent"]: r for r in statistics(reps, "case_c")}
    d = rows[f"file:{sched}"]["diff"]
    assert d.mean == 0.0 and d.sd == 0.0
    c = rows[f"file:{sched}"]["cvar_diff"]  # the same schedule as case C: identical episodes, zero CVaR difference
    assert (c.mean, c.lo, c.hi) == (0.0, 0.0, 0.0)
    assert len({e.peak for e in reps[0].episodes}) == 3  # three different draws
    header = (tmp_path / "rep" / "statistics.csv").read_text().splitlines()[0]
    assert header.startswith("agent,episodes,worst_mean")
    per_episode = (tmp_path / "rep" / "episodes.csv").read_text().splitlines()
    assert len(per_episode) == 1 + 3 * len(reps) and per_episode[0].startswith("agent,episode,imperfection_seed")


def test_decision_spread_is_zero_open_loop_and_positive_for_a_reacting_agent(tmp_path):
    """case C makes the same decisions on every draw; an agent whose delay follows the observed peak of the
    previous step (which differs from draw to draw) spreads its release times."""
    from agents.base import Agent
    from agents.evaluate import AgentReport, decision_spread
    from deploy_env.observations import OBS_NAMES

    class Reacting(Agent):
        def decide(self, obs):
            return 0.3, 0.05 + 0.1 * float(obs[OBS_NAMES.index("step_peak_rate")])

    reps = evaluate(FAST_ENV, ["case_c"], episodes=2, out=tmp_path, progress=False)
    assert decision_spread(reps[0]) == (3.0, 0.0, 0.0)
    assert "sd of a release's time" in (tmp_path / "report.md").read_text()
    env = StepwiseDeploymentEnv(**FAST_ENV)
    agent = Reacting(EnvFacts.of(env))
    rep = AgentReport("reacting", [run_episode(env, agent, k, 1000 + k) for k in range(2)])
    assert decision_spread(rep)[1] > 0.0


def test_episodes_on_two_workers_equal_the_serial_episodes(tmp_path, coarse_env):
    """evaluate plays an agent's episodes in worker processes, each in a fresh environment; they equal, bit for
    bit, the episodes played one after another in one environment, for a schedule and for a heuristic that keeps
    state between its decisions."""
    from sim.model.imperfections import replica_seed

    specs = ["case_c", "settle_then_release"]
    reps = evaluate(coarse_env, specs, episodes=3, out=tmp_path, progress=False, workers=2)
    env = StepwiseDeploymentEnv(**coarse_env)
    for spec, rep in zip(specs, reps, strict=True):
        agent = make_agent(spec, env, EnvFacts.of(env), tmp_path)
        serial = [run_episode(env, agent, k, replica_seed(0, k)) for k in range(3)]
        assert [e.ret for e in rep.episodes] == [e.ret for e in serial]
        assert [e.step_peaks for e in rep.episodes] == [e.step_peaks for e in serial]
    with pytest.raises(SceneError, match="workers"):
        evaluate(coarse_env, ["case_c"], episodes=1, out=tmp_path, progress=False, workers=0)


def test_training_on_the_batched_vector_is_training_on_threads(tmp_path, coarse_env):
    """PPO from the same seed on BatchedVecEnv and on ThreadedVecEnv: the rollouts are the same bit for bit, so
    the trained weights are identical; an unknown vec_env is a TrainingError naming the choices."""
    hp = load_hyperparams()
    hp.update(n_steps=16, batch_size=16, eval_freq=10_000, checkpoint_freq=10_000)
    weights = {}
    for name in ("batched", "threaded"):
        train(coarse_env, 32, tmp_path / name, hyper={**hp, "vec_env": name}, progress=False)
        with np.load(tmp_path / name / "policy.npz", allow_pickle=False) as z:
            weights[name] = {k: z[k] for k in z.files}
    assert weights["batched"].keys() == weights["threaded"].keys()
    for k in weights["batched"]:
        np.testing.assert_array_equal(weights["batched"][k], weights["threaded"][k])
    with pytest.raises(TrainingError, match="batched, threaded"):
        train(coarse_env, 32, tmp_path / "bad", hyper={**hp, "vec_env": "subproc"}, progress=False)


def _corrupt(tmp_path, how: str) -> Path:
    """A copy of the shipped policy damaged one way."""
    import shutil

    src = shipped_policy("booms_rotatable_hub")
    dst = tmp_path / how
    dst.mkdir()
    shutil.copy(src, dst / "policy.npz")
    shutil.copy(src.with_name("policy.json"), dst / "policy.json")
    if how == "truncated_json":
        text = (dst / "policy.json").read_text()
        (dst / "policy.json").write_text(text[: len(text) // 2])
    elif how == "truncated_npz":
        data = (dst / "policy.npz").read_bytes()
        (dst / "policy.npz").write_bytes(data[: len(data) // 2])
    elif how in ("wrong_shape", "nan_weight", "missing_obs_mean"):
        with np.load(dst / "policy.npz") as z:
            arrays = {k: z[k] for k in z.files}
        if how == "wrong_shape":
            arrays["w0"] = arrays["w0"][:, :-1]
        elif how == "nan_weight":
            arrays["w_out"] = arrays["w_out"].copy()
            arrays["w_out"][0, 0] = np.nan
        else:
            del arrays["obs_mean"]
        np.savez(dst / "policy.npz", **arrays)
    elif how == "missing_env_kwargs":
        meta = json.loads((dst / "policy.json").read_text())
        del meta["env_kwargs"]
        (dst / "policy.json").write_text(json.dumps(meta))
    return dst


@pytest.mark.parametrize("how", ["truncated_json", "truncated_npz", "wrong_shape", "nan_weight", "missing_obs_mean",
                                 "missing_env_kwargs"])
def test_a_damaged_policy_is_refused_when_it_is_loaded(tmp_path, how):
    """Validated on load, with one error naming the folder: never a traceback in the middle of an episode."""
    from agents.registry import AgentSpecError

    kw = policy_environment(shipped_policy("booms_rotatable_hub"))
    env = StepwiseDeploymentEnv(**env_kwargs(max_releases=kw["max_releases"], delay_max=kw["delay_max"],
                                             settle_time=kw["settle_time"]))
    with pytest.raises((AgentSpecError, SceneError), match="ppo:|policy"):
        PolicyAgent(EnvFacts.of(env), _corrupt(tmp_path, how))


@pytest.mark.parametrize("change, match", [({"learning_rate": "fast"}, "learning_rate"),
                                           ({"speed": 2}, "unknown keys"), ({"n_envs": -1}, "n_envs"),
                                           ({"gamma": 1.5}, "gamma"), ({"net_arch": [64, 0]}, "net_arch")])
def test_bad_hyperparameters_are_refused_before_any_folder_is_made(tmp_path, coarse_env, change, match):
    hp = {**load_hyperparams(), **change}
    out = tmp_path / "run"
    with pytest.raises(TrainingError, match=match):
        train(coarse_env, 16, out, hyper=hp, progress=False)
    assert not out.exists()
    with pytest.raises(TrainingError, match="timesteps"):
        train(coarse_env, 0, out, progress=False)
    assert not out.exists()
