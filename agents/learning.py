"""The learners of the learning benchmark and how they are scored.

Every learner (LEARNERS, one row each) trains on the same environment (``closed_loop_env()``: 12 decisions,
imperfections and +-20 % parameters, the converged reference model) for the largest of the budgets, counted in
simulated episodes, and leaves a snapshot at each budget: a policy (policy.npz, as the PPO trainer exports) or an
open-loop action sequence. Snapshots are scored afterwards on held-out draws that are the same for every
learner, seed and budget (common random numbers), so two snapshots differ only by what they decide.

A learner's run is one process on one core; its wall time counts training and simulation from the first episode
(the kernels are compiled before). Hyperparameters are YAML files beside this module (``LEARNERS``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from deploy_env import MAKE_ID, StepwiseDeploymentEnv
from sim.config.schedule import Schedule, load_schedule_file
from sim.model.imperfections import replica_seed
from sim.tables import write_atomic

from .base import Agent, EnvFacts
from .config import env_kwargs
from .optimize import cma_search, generation_seeds, objective, play_actions

HERE = Path(__file__).parent
BEST_SCHEDULE = HERE.parent / "examples" / "best_schedule.toml"  # CMA-ES's; the residual learner corrects it
# the open-loop schedules found (CMA-ES; PPO; an earlier SAC policy's decisions of held-out episode 0, the best of
# its episodes 0-7 on the held-out draws, and that one polished by CMA-ES): the benchmark pairs every difference with
# the best of them on its draws
OPEN_LOOP_BEST = tuple(HERE.parent / "examples" / f for f in (
    "best_schedule.toml", "ppo_open_loop.toml", "sac_open_loop.toml", "sac_best_replay.toml",
    "sac_best_polished.toml"))
HELD_OUT_SEED = 7000  # env seed HELD_OUT_SEED + k and imperfection draw replica_seed(HELD_OUT_SEED, k)
CONFIRM_SEED = 9000  # the confirmation draws, disjoint from the held-out ones
DEFAULT_BUDGETS = (250, 500, 1000, 2000, 4000)


def closed_loop_env(scene: str | None = None) -> dict:
    """The benchmark's environment: the shipped closed-loop policy's (12 decisions, delays up to 0.25 s,
    imperfections and +-20 % randomization) on the converged reference model (rigid hub contact, hinge dashpots;
    docs/convergence.md), where ``auto`` takes the long step (docs/long_step.md). With ``scene`` (a bundled name
    or TOML path, for quick checks): the same decisions on that scene as it is, SceneError when it does not load."""
    if scene is not None:
        from sim.config.scene import load_scene

        load_scene(scene)
        return env_kwargs(scene, True, max_releases=12, delay_max=0.25)
    from sim.reports.convergence import reference_fields

    return env_kwargs(None, True, max_releases=12, delay_max=0.25, scene_overrides=reference_fields())


def held_out(n: int, base: int = HELD_OUT_SEED) -> list[tuple[int, int]]:
    """(env seed, imperfection draw) of the n held-out episodes every snapshot is scored on (base CONFIRM_SEED:
    the fresh draws that confirm the run chosen on them)."""
    return [(base + k, replica_seed(base, k)) for k in range(n)]


class ActionsAgent(Agent):
    """Plays a fixed action sequence open loop: action k at decision k (the last one repeated); with a control
    interval, action k at the k-th interval's decision."""

    name = "actions"

    def __init__(self, facts: EnvFacts, actions: np.ndarray, name: str = "actions"):
        super().__init__(facts)
        self.actions = np.clip(np.asarray(actions, dtype=np.float64).reshape(-1, 2), -1.0, 1.0)
        self.name = name

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim == 2:
            return np.stack([self.predict(o)[0] for o in obs]), state
        dt = self.facts.control_interval
        k = self.decision_index(obs) if dt is None else int(round(self.sim_time(obs) / dt))
        return self.actions[min(k, len(self.actions) - 1)].astype(np.float32), state


class Snapshots:
    """The snapshots of one run as they are taken: each budget once, in order, with the wall time since start."""

    def __init__(self, budgets: tuple[int, ...], folder: Path):
        self.budgets, self.folder, self.taken = tuple(budgets), Path(folder), []
        self.t0 = time.perf_counter()

    @property
    def done(self) -> bool:
        return len(self.taken) == len(self.budgets)

    def due(self, episodes: int) -> list[int]:
        """The budgets reached at ``episodes`` and not yet taken."""
        return [b for b in self.budgets[len(self.taken):] if episodes >= b]

    def take(self, budget: int, **what) -> None:
        self.taken.append({"episodes": int(budget), "wall_s": time.perf_counter() - self.t0, **what})

    def fill(self, **what) -> None:
        """A search that stopped early (converged) keeps its last answer for the budgets left."""
        for b in self.budgets[len(self.taken):]:
            self.take(b, **what)


def _sb3_run(algorithm: str, env_kw: dict, snaps: Snapshots, seed: int, settings: dict,
             residual: tuple[Schedule, float] | None = None) -> None:
    """Train a stable-baselines3 algorithm (sb3.ALGORITHMS: ppo or sac) under VecNormalize on DummyVecEnv (one
    core) until every budget's snapshot is exported; episodes are counted as the environments finish them."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from .sb3 import algorithm_class, check_hyperparams, export_policy, one_thread_per_worker, quiet, split_hyperparams

    one_thread_per_worker()
    algo = algorithm_class(algorithm)
    check_hyperparams(settings, f"{algorithm} settings", algo)
    own, policy_kwargs, hp = split_hyperparams(settings)
    wrap, described = {}, None
    if residual is not None:
        from .residual import ResidualAction

        wrap = {"wrapper_class": ResidualAction, "wrapper_kwargs": {"schedule": residual[0], "scale": residual[1]}}
    venv = make_vec_env(MAKE_ID, n_envs=int(own["n_envs"]), seed=seed, env_kwargs=env_kw, vec_env_cls=DummyVecEnv,
                        **wrap)
    if residual is not None:
        described = venv.envs[0].residual.describe()
    norm_reward = bool(own.get("norm_reward", True))
    venv = VecNormalize(venv, gamma=hp.get("gamma", 0.99), norm_obs=True, norm_reward=norm_reward)
    model = quiet(algo(own["policy"], venv, seed=seed, verbose=0, policy_kwargs=policy_kwargs, **hp))

    class Budgets(BaseCallback):
        def _on_training_start(self) -> None:
            self.episodes = 0
            snaps.t0 = time.perf_counter()

        def _on_step(self) -> bool:
            self.episodes += sum("episode" in info for info in self.locals.get("infos", []))
            for b in snaps.due(self.episodes):
                rel = f"episodes_{b}/policy.npz"
                export_policy(self.model, self.model.get_vec_normalize_env(), snaps.folder / rel, env_kw, described)
                snaps.take(b, policy=rel)
            return not snaps.done

    try:
        model.learn(total_timesteps=10**9, callback=Budgets(), progress_bar=False)
    finally:
        venv.close()


def run_ppo(env_kw: dict, snaps: Snapshots, seed: int, settings: dict) -> None:
    """PPO from scratch (stable-baselines3)."""
    _sb3_run("ppo", env_kw, snaps, seed, settings)


def run_sac(env_kw: dict, snaps: Snapshots, seed: int, settings: dict) -> None:
    """SAC from scratch (stable-baselines3): off-policy, replaying every decision it has seen."""
    _sb3_run("sac", env_kw, snaps, seed, settings)


def run_residual(env_kw: dict, snaps: Snapshots, seed: int, settings: dict) -> None:
    """PPO (or the ``residual_algorithm`` option's) learning a correction of ``residual_scale`` action units
    around the schedule file ``residual_on`` in examples/ (default: the best CMA-ES schedule)."""
    from .residual import check_scale

    hp = dict(settings)
    scale = check_scale(hp.pop("residual_scale"))
    on = HERE.parent / "examples" / hp.pop("residual_on", BEST_SCHEDULE.name)
    _sb3_run(hp.pop("residual_algorithm", "ppo"), env_kw, snaps, seed, hp, (load_schedule_file(on), scale))


def run_cmaes(env_kw: dict, snaps: Snapshots, seed: int, settings: dict) -> None:
    """CMA-ES over open-loop action sequences from zero (agents/optimize.py): the search mean at each budget."""
    def on_generation(spent: int, mean: np.ndarray) -> None:
        for b in snaps.due(spent):
            snaps.take(b, actions=mean.tolist())

    mean, _ = cma_search(env_kw, max(snaps.budgets), seed, int(settings["episodes"]), float(settings["sigma0"]),
                         str(settings["objective"]), workers=1, progress=False, on_generation=on_generation)
    snaps.fill(actions=mean.tolist())


def run_random(env_kw: dict, snaps: Snapshots, seed: int, settings: dict) -> None:
    """Random search: uniform action sequences, each scored on the same ``episodes`` draws; the best so far."""
    episodes, kind = int(settings["episodes"]), str(settings["objective"])
    env = StepwiseDeploymentEnv(**env_kw)
    rng = np.random.default_rng(seed)
    draws = generation_seeds(seed, 0, episodes)
    best, best_loss, spent = None, np.inf, 0
    while not snaps.done:
        x = rng.uniform(-1.0, 1.0, (env.max_releases, 2))
        loss = objective([-play_actions(env, x, s)[0] for s in draws], kind)
        spent += episodes
        if loss < best_loss:
            best, best_loss = x, loss
        for b in snaps.due(spent):
            snaps.take(b, actions=best.tolist())


@dataclass(frozen=True)
class Learner:
    """One learner of the benchmark: its runner ``run(env_kwargs, snapshots, seed, settings)``, its settings
    file and options added to it, arguments it adds to the environment (what it observes; never the physics, so
    its draws stay the others'), whether it learns from scratch (no schedule inside it, no warm start) and
    whether it reacts to what it observes (closed loop) or plays a fixed sequence."""

    name: str
    run: Callable[[dict, Snapshots, int, dict], None]
    settings: str
    summary: str
    from_scratch: bool
    closed_loop: bool
    options: tuple[tuple[str, object], ...] = ()
    env_options: tuple[tuple[str, object], ...] = ()


LEARNERS = (
    Learner("ppo", run_ppo, "ppo_closed_loop.yaml", "PPO from scratch", True, True),
    Learner("sac", run_sac, "sac.yaml", "SAC from scratch", True, True),
    Learner("sac_history", run_sac, "sac.yaml", "SAC from scratch observing also the hub rate's last 80 ms (16 "
            "samples 5 ms apart)", True, True, (), (("rate_history", 16),)),
    Learner("sac_interval", run_sac, "sac.yaml", "SAC from scratch deciding every 50 ms whether to release now "
            "(the environment's control_interval: about 60 decisions an episode, the hub seen at each)", True, True,
            (("learning_starts", 1000),), (("control_interval", 0.05),)),
    Learner("residual_ppo", run_residual, "ppo_residual.yaml", "PPO correcting examples/best_schedule.toml by "
            "up to 0.5 action units (+-62 ms of delay)", False, True, (("residual_scale", 0.5),)),
    Learner("residual_narrow", run_residual, "ppo_residual.yaml", "the same, up to 0.15 action units (+-19 ms, "
            "the shipped policy's range)", False, True, (("residual_scale", 0.15),)),
    Learner("residual_history", run_residual, "ppo_residual.yaml", "residual_ppo observing also the hub rate's "
            "last 80 ms (16 samples 5 ms apart: its phase and period)", False, True, (("residual_scale", 0.5),),
            (("rate_history", 16),)),
    Learner("residual_sac", run_residual, "sac.yaml", "SAC correcting examples/sac_best_replay.toml (the best replay "
            "of an earlier SAC policy) by up to 0.3 action units (+-37 ms of delay)", False, True,
            (("residual_scale", 0.3), ("residual_on", "sac_best_replay.toml"), ("residual_algorithm", "sac"))),
    Learner("cmaes", run_cmaes, "search.yaml", "CMA-ES over open-loop schedules, from zero", True, False),
    Learner("random", run_random, "search.yaml", "random search over open-loop schedules (the floor)", True, False),
)
BY_NAME = {x.name: x for x in LEARNERS}


def settings_of(learner: Learner) -> dict:
    """The learner's settings: the whole YAML file (for the open-loop searches the file's section named after the
    learner) with the learner's options."""
    from .sb3 import read_yaml

    hp = read_yaml(HERE / learner.settings, str(HERE / learner.settings))
    if learner.name in hp and isinstance(hp[learner.name], dict):
        hp = dict(hp[learner.name])
    return hp | dict(learner.options)


def run_job(name: str, env_kw: dict, budgets: tuple[int, ...], seed: int, folder: Path,
            settings: dict | None = None) -> dict:
    """One learner and training seed, with its own settings or those given: its snapshots in
    ``folder/result.json`` (kept and returned as it is when it already holds this run: same learner, seed,
    budgets, environment and settings)."""
    learner = BY_NAME[name]
    settings = settings_of(learner) if settings is None else dict(settings)
    env_kw = env_kw | dict(learner.env_options)
    folder = Path(folder)
    path = folder / "result.json"
    key = {"learner": name, "seed": seed, "budgets": list(budgets), "env_kwargs": env_kw, "settings": settings}
    if path.exists():
        old = json.loads(path.read_text())
        if {k: old.get(k) for k in key} == json.loads(json.dumps(key)):
            return old
    folder.mkdir(parents=True, exist_ok=True)
    warm = StepwiseDeploymentEnv(**env_kw)  # compile or load the kernels before the clock starts
    warm.reset(seed=0)
    warm.step(np.zeros(2, np.float32))
    snaps = Snapshots(budgets, folder)
    learner.run(env_kw, snaps, seed, settings)
    text = json.dumps({**key, "snapshots": snaps.taken}, indent=1)
    write_atomic(path, text)
    return json.loads(text)  # as a later call reads it back (tuples become lists)


def snapshot_agent(snapshot: dict, folder: Path, facts: EnvFacts) -> Agent:
    """The agent of a snapshot: its exported policy or its action sequence."""
    if "policy" in snapshot:
        from .sb3 import PolicyAgent

        return PolicyAgent(facts, Path(folder) / snapshot["policy"])
    return ActionsAgent(facts, np.array(snapshot["actions"]))
