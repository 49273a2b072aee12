"""The learning benchmark's mechanics (agents/learning.py, agents/learning_bench.py): every learner trains on
the coarse scene, leaves a snapshot per budget that loads and plays; scoring uses the same draws for every
agent, so two identical agents tie exactly; runs are cached; bad options are one-line errors."""

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents import bench, learning_bench
from agents.base import EnvFacts
from agents.learning import (
    BY_NAME,
    LEARNERS,
    OPEN_LOOP_BEST,
    ActionsAgent,
    closed_loop_env,
    held_out,
    run_job,
    snapshot_agent,
)
from agents.learning_bench import REPLAYS, benchmark, parse_list, score_agents, score_episode, shown_path
from agents.optimize import play_actions
from deploy_env import StepwiseDeploymentEnv
from sim.errors import SceneError

BUDGETS = (8, 24)


@pytest.fixture(scope="module")
def loop_env(coarse_scene) -> dict:
    """The benchmark's closed-loop environment (12 decisions, +-20 %) on the coarse scene, 0.3 s to settle."""
    return closed_loop_env(coarse_scene) | {"settle_time": 0.3}


def test_the_benchmark_environment_is_the_reference_on_the_long_step():
    env = StepwiseDeploymentEnv(**closed_loop_env())
    env.reset(seed=0)
    assert env.sim.scene.hub.contact_model == "rigid" and env.sim.stepper == "implicit_axial"
    assert env.max_releases == 12 and env.randomize


@pytest.mark.parametrize("name", [x.name for x in LEARNERS])
def test_each_learner_leaves_a_snapshot_per_budget_that_loads_and_plays(name, loop_env, tmp_path, monkeypatch,
                                                                     sb3_temp):
    """Each learner trains (SAC from its 16th decision on, so it takes gradient steps here), leaves one snapshot
    per budget, and the last one loads and plays two held-out episodes."""
    import agents.learning as learning

    own = learning.settings_of
    monkeypatch.setattr(learning, "settings_of",
                        lambda x: own(x) | ({"learning_starts": 16} if x.settings == "sac.yaml" else {}))
    result = run_job(name, loop_env, BUDGETS, 0, tmp_path / name)
    assert not list(sb3_temp.glob("SB3-*")), "stable-baselines3 logged into the temp directory"
    snaps = result["snapshots"]
    assert [s["episodes"] for s in snaps] == list(BUDGETS)
    assert all(s["wall_s"] >= 0 for s in snaps) and snaps[0]["wall_s"] <= snaps[1]["wall_s"]
    assert json.loads((tmp_path / name / "result.json").read_text())["snapshots"] == snaps
    env_kw = result["env_kwargs"]
    assert env_kw == json.loads(json.dumps(loop_env | dict(BY_NAME[name].env_options)))
    agent = snapshot_agent(snaps[-1], tmp_path / name, EnvFacts.of(StepwiseDeploymentEnv(**env_kw)))
    assert ("policy" in snaps[-1]) == BY_NAME[name].closed_loop
    if BY_NAME[name].env_options:  # a policy that observes or decides otherwise refuses the environment without it
        with pytest.raises(SceneError, match="rate_history|control_interval"):
            snapshot_agent(snaps[-1], tmp_path / name, EnvFacts.of(StepwiseDeploymentEnv(**loop_env)))
    (got,) = score_agents(env_kw, [agent], 2, 1, None)
    assert len(got["peaks"]) == 2 and np.all(np.isfinite(got["peaks"])) and min(got["peaks"]) > 0
    assert all(rel for rel in got["releases"])


def test_a_finished_run_is_reused_not_trained_again(loop_env, tmp_path, monkeypatch):
    first = run_job("random", loop_env, BUDGETS, 3, tmp_path)
    def refuse(*args):
        raise AssertionError("trained again")

    import agents.learning as learning

    monkeypatch.setattr(learning, "BY_NAME", {**learning.BY_NAME, "random": learning.Learner(
        "random", refuse, "search.yaml", "", True, False)})
    assert learning.run_job("random", loop_env, BUDGETS, 3, tmp_path) == first
    with pytest.raises(AssertionError, match="trained again"):
        learning.run_job("random", loop_env, (8, 16), 3, tmp_path)  # other budgets: another run


def test_identical_agents_tie_exactly_on_the_common_draws(loop_env):
    """Scoring plays every agent on the same held-out draws: two copies of one action sequence get the same peaks
    bit for bit, and another sequence gets other peaks on those draws."""
    facts = EnvFacts.of(StepwiseDeploymentEnv(**loop_env))
    acts = np.random.default_rng(1).uniform(-1, 1, (12, 2))
    a, b, c = score_agents(loop_env, [ActionsAgent(facts, acts), ActionsAgent(facts, acts.copy()),
                                      ActionsAgent(facts, -acts)], 3, 1, None)
    assert a["peaks"] == b["peaks"] and a["releases"] == b["releases"]
    assert a["peaks"] != c["peaks"]


def test_an_action_sequence_agent_plays_the_sequence_open_loop(loop_env):
    """ActionsAgent on the environment gives the return of playing the same actions directly (play_actions)."""
    acts = np.random.default_rng(2).uniform(-1, 1, (12, 2))
    env = StepwiseDeploymentEnv(**loop_env)
    direct, _ = play_actions(env, acts, 5)
    agent = ActionsAgent(EnvFacts.of(env), acts)
    obs, _ = env.reset(seed=5)
    total, done = 0.0, False
    while not done:
        obs, r, term, trunc, _ = env.step(agent.predict(obs)[0])
        total, done = total + r, term or trunc
    assert total == direct


def test_benchmark_report_names_every_learner_and_goal(loop_env, tmp_path, monkeypatch):
    names = ("ppo", "cmaes", "random")
    text = benchmark(tmp_path, names, (0, 1), BUDGETS, 3, 1, loop_env, progress=False, confirm_draws=4)
    for name in names:
        assert f"| {name} | {BUDGETS[-1]} |" in text
    for name in ("ppo", "cmaes", "random"):
        assert f"Goal 1 ({name}" in text
    assert "## Confirmation on 4 fresh draws" in text and "- Goal 2: " in text and "- Goal 3: " in text
    n_rep = min(REPLAYS, 4)  # a replay per confirmation episode, up to REPLAYS
    assert [f"| episode {j}'s decisions replayed" in text for j in range(n_rep + 1)] == [True] * n_rep + [False]
    assert (tmp_path / "learning.png").stat().st_size > 0
    rows = (tmp_path / "learning.csv").read_text().splitlines()
    assert len(rows) == 1 + len(names) * len(BUDGETS)
    again = benchmark(tmp_path, names, (0, 1), BUDGETS, 3, 1, loop_env, progress=False, confirm_draws=4)
    assert again.split("## Learning curves")[1] == text.split("## Learning curves")[1]  # from the caches

    # another baseline: only its own episodes play; the policies' scores and confirmation come from the caches
    other = next(f for f in OPEN_LOOP_BEST if f"against `{shown_path(f)}` on 4 draws" not in text)
    monkeypatch.setattr(learning_bench, "snapshot_agent", None)
    moved = benchmark(tmp_path, names, (0, 1), BUDGETS, 3, 1, loop_env, progress=False, confirm_draws=4,
                      baselines=(other,))
    assert f"against `{shown_path(other)}` on 4 draws" in moved


@pytest.mark.parametrize("argv", [["learning", "--budgets", "10,5"], ["learning", "--budgets", "x"],
                                  ["learning", "--learners", "ppo,nope"], ["learning", "--seeds", "1,1"],
                                  ["learning", "--draws", "1"], ["learning", "--scene", "no_such_scene"],
                                  ["learning", "--confirm", "1"], ["learning", "--baselines", "no_such.toml"],
                                  ["learning", "--baselines", "examples/sac_open_loop.toml,sac_open_loop.toml"],
                                  ["learning", "--baselines", ","]])
def test_bad_benchmark_options_are_one_line_errors(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        bench.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "--" in err[-1]


@settings(max_examples=50, deadline=None)
@given(st.lists(st.integers(-5, 10_000), min_size=1, max_size=6))
def test_budgets_are_accepted_exactly_when_increasing_and_positive(nums):
    text = ",".join(map(str, nums))
    ok = min(nums) >= 1 and nums == sorted(set(nums))
    if ok:
        assert parse_list(text, "budgets") == tuple(nums)
    else:
        with pytest.raises(ValueError, match="--budgets"):
            parse_list(text, "budgets")


def test_a_replayed_episode_merges_releases_made_at_one_time(loop_env):
    """Two decisions at the same time (no delay between them) replay as one release of their summed length."""
    from agents.learning_bench import replayed

    peaks = replayed(loop_env, [[0.0, 0.1], [0.0, 0.1], [0.2, 0.2]], 2, 1)
    same = replayed(loop_env, [[0.0, 0.2], [0.2, 0.2]], 2, 1)
    assert peaks == same and all(np.isfinite(peaks))


def test_the_shipped_sac_policy_plays_in_its_environment():
    """The shipped SAC policy is the benchmark's (reference model, 12 decisions): it loads from plain arrays,
    acts inside the action box, and the evaluation command takes its environment from policy.json."""
    from agents.cli import _environment_of
    from agents.sb3 import PolicyAgent, policy_environment, shipped_policy

    path = shipped_policy("booms_rotatable_hub", "sac")
    kw = policy_environment(path)
    assert kw["scene_overrides"]["hub.contact_model"] == "rigid" and kw["max_releases"] == 12
    n, delay_max, extra = _environment_of(["sac"], "booms_rotatable_hub")
    assert (n, delay_max) == (12, kw["delay_max"]) and extra == {"scene_overrides": kw["scene_overrides"]}
    env = StepwiseDeploymentEnv(**{k: kw[k] for k in ("scene", "max_releases", "delay_min", "delay_max",
                                                      "settle_time", "scene_overrides")})
    agent = PolicyAgent(EnvFacts.of(env), path)
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs)
    assert agent.output == "tanh" and action.shape == (2,) and np.all(np.abs(action) < 1)


def test_an_exported_sac_actor_acts_as_stable_baselines3s(loop_env, tmp_path, sb3_temp):
    """A SAC snapshot played from its plain arrays gives the deterministic action SB3's own actor gives on the
    same normalized observation (ReLU layers, tanh squash), to float32 rounding."""
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.sb3 import PolicyAgent, export_policy, quiet
    from deploy_env import MAKE_ID

    venv = VecNormalize(make_vec_env(MAKE_ID, n_envs=1, seed=0, env_kwargs=loop_env, vec_env_cls=DummyVecEnv),
                        norm_reward=False)
    model = quiet(SAC("MlpPolicy", venv, seed=0, learning_starts=8, batch_size=8,
                      policy_kwargs={"net_arch": [16, 16]}))
    model.learn(24)
    assert not list(sb3_temp.glob("SB3-*")), "stable-baselines3 logged into the temp directory"
    export_policy(model, venv, tmp_path / "policy.npz", loop_env)
    agent = PolicyAgent(EnvFacts.of(StepwiseDeploymentEnv(**loop_env)), tmp_path / "policy.npz")
    for obs in np.random.default_rng(0).normal(size=(5, venv.observation_space.shape[0])).astype(np.float32):
        norm = venv.normalize_obs(obs)
        with torch.no_grad():
            ref = model.policy.actor(torch.as_tensor(norm[None]), deterministic=True).numpy()[0]
        assert np.allclose(agent.predict(obs)[0], ref, atol=1e-5)


@pytest.mark.parametrize(("file", "episode"), [("sac_open_loop.toml", 0), ("sac_best_replay.toml", 7)])
def test_the_open_loop_replay_schedules_are_the_earlier_sac_policys_held_out_episodes(file, episode):
    """examples/sac_open_loop.toml holds the releases of the SAC policy shipped before (seed 2 at 2000 episodes,
    kept in tests/agents/data) in held-out episode 0 and examples/sac_best_replay.toml those of episode 7 (merged
    as the replay merges them), to the files' six decimals."""
    from agents.sb3 import PolicyAgent, policy_environment
    from agents.schedules import played_schedule
    from sim.config.schedule import load_schedule_file

    path = Path(__file__).parent / "data" / "sac_seed2_2000" / "policy.npz"
    kw = policy_environment(path)
    agent = PolicyAgent(EnvFacts.of(StepwiseDeploymentEnv(**kw)), path)
    seed, draw = held_out(episode + 1)[episode]
    _, releases = score_episode(kw, agent, seed, draw)
    got = played_schedule(releases, "replayed").releases
    want = load_schedule_file(Path(__file__).parents[2] / "examples" / file).releases
    assert len(got) == len(want) == 12
    assert np.allclose(np.array(got), np.array(want), atol=1e-6)
