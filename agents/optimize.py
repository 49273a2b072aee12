"""Black-box optimization of open-loop schedules with CMA-ES (the ``cma`` package), on a noisy objective.

The search space is the action sequence itself: max_releases x (length, delay) actions in [-1, 1], played
open loop, so every point is a valid schedule. Every episode is one imperfection draw, so the objective is
noisy: the candidates of one generation are scored on the same ``episodes`` draws (common random numbers: their
ranking is not decided by luck of the draw), the draws are new in every generation (no schedule is fitted to
a few realisations), and the objective is the mean or the CVaR (mean of the worst 20 %) of the episodes'
losses (minus returns). The result is the search distribution's final mean (not the luckiest candidate seen),
re-scored on ``rescore`` fresh draws that the search never saw; both numbers are reported. Episodes of a
generation run in worker processes (``sim.ensembles.parallel_map``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cma
import numpy as np
from tqdm import tqdm

from deploy_env import StepwiseDeploymentEnv, action_for
from sim.config.schedule import Schedule
from sim.ensembles import default_workers, parallel_map
from sim.errors import SceneError
from sim.model.imperfections import replica_seed
from sim.stats import Estimate, cvar, estimate

from .base import EnvFacts
from .schedules import ScheduleAgent, load_schedule_file, write_schedule_file

OBJECTIVES = ("mean", "cvar")
FRESH = 1_000_000  # draw numbers from here on are the re-scoring draws, disjoint from any generation's


def generation_seeds(seed: int, generation: int, episodes: int) -> list[int]:
    """Environment seeds (imperfection draws) of one generation: shared by its candidates, new each generation."""
    return [replica_seed(seed, generation * episodes + e) % 2**31 for e in range(episodes)]


def fresh_seeds(seed: int, n: int) -> list[int]:
    """Seeds of the re-scoring draws, never used by a generation."""
    return [replica_seed(seed, FRESH + e) % 2**31 for e in range(n)]


def objective(losses, kind: str) -> float:
    """Mean, or CVaR (mean of the worst 20 %), of episode losses."""
    return float(np.mean(losses)) if kind == "mean" else cvar(losses)


@dataclass(frozen=True)
class Optimized:
    """What ``optimize`` found: the schedule (as applied on the first fresh draw), the objective of the final
    search mean on the last generation's draws (what the search saw) and its returns on fresh draws."""

    schedule: Schedule
    objective: str
    search_score: float  # objective of the losses on the last generation's draws
    fresh_score: float  # the same objective on the fresh draws
    fresh_return: Estimate  # mean return on the fresh draws, with its CI
    evaluations: int
    generations: int

    def text(self) -> str:
        return (f"{self.objective} loss {self.search_score:.4f} on the search's last draws, {self.fresh_score:.4f} "
                f"on {self.fresh_return.n} fresh draws (mean return {self.fresh_return.text('.4f')}); "
                f"{self.evaluations} episodes in {self.generations} generations")


def _episode(env_kwargs: dict, actions: np.ndarray, seed: int) -> tuple[float, Schedule]:
    return play_actions(StepwiseDeploymentEnv(**env_kwargs), actions, seed)


def play_actions(env, actions: np.ndarray, seed: int) -> tuple[float, Schedule]:
    """Play an open-loop action sequence; return the episode return and the schedule as applied."""
    env.reset(seed=seed)
    total, done, k = 0.0, False, 0
    while not done:
        _, r, term, trunc, _ = env.step(actions[min(k, len(actions) - 1)].astype(np.float32))
        total += r
        done = term or trunc
        k += 1
    rel = tuple((round(rep.time, 9), rep.applied_length) for rep in env.unwrapped.sim.releases)
    return total, Schedule(rel, "cmaes")


def schedule_actions(schedule: Schedule, env) -> np.ndarray:
    """The action sequence that plays a schedule (fraction of what remains, delay since the last release)."""
    n, L = env.max_releases, env.scene.booms.length
    acts = np.zeros((n, 2))
    t_prev, released = 0.0, 0.0
    for k, (t, s) in enumerate(schedule.releases[:n]):
        acts[k] = action_for(min(1.0, s / max(L - released, 1e-12)), t - t_prev, env.delay_min, env.delay_max)
        t_prev, released = t, released + s
    return np.clip(acts, -1.0, 1.0)


def population(max_releases: int) -> int:
    """CMA-ES candidates per generation for max_releases x 2 actions (the cma package's default rule, at least 6)."""
    return max(6, 4 + int(3 * np.log(2 * max_releases)))


def check_search(budget: int, sigma0: float, episodes: int, kind: str) -> None:
    """SceneError naming the option of a CMA-ES search setting out of its range."""
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 2:
        raise SceneError("--budget", budget, "an integer >= 2 (episode evaluations)")
    if not (isinstance(sigma0, int | float) and math.isfinite(sigma0) and 0.0 < sigma0 <= 2.0):
        raise SceneError("--sigma", sigma0, "a step size in (0, 2] action units")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise SceneError("--episodes", episodes, "an integer >= 1 (imperfection draws)")
    if kind not in OBJECTIVES:
        raise SceneError("--objective", kind, f"one of {list(OBJECTIVES)}")


def cma_search(env_kwargs: dict, budget: int, seed: int = 0, episodes: int = 1, sigma0: float = 0.5,
               kind: str = "mean", start: Schedule | None = None, workers: int | None = None, progress: bool = True,
               on_generation=None) -> tuple[np.ndarray, int]:
    """CMA-ES over action sequences (from zero, or from the actions of ``start``) for whole generations of
    shared draws until ``budget`` episodes are spent; returns the search distribution's final mean (max_releases
    x 2 actions) and the generations run. ``on_generation(episodes_so_far, mean_actions)`` after each one."""
    check_search(budget, sigma0, episodes, kind)
    env = StepwiseDeploymentEnv(**env_kwargs)
    n = env.max_releases
    x0 = np.zeros(2 * n) if start is None else schedule_actions(start, env).ravel()
    popsize = population(n)
    es = cma.CMAEvolutionStrategy(x0, sigma0, {"seed": seed + 1, "bounds": [-1.0, 1.0], "verbose": -9,
                                               "popsize": popsize})
    workers = workers or default_workers(popsize * episodes)
    generations = max(1, -(-budget // (popsize * episodes)))  # whole generations
    g = 0
    with tqdm(total=generations * popsize * episodes, unit="episode", disable=not progress, leave=False,
              desc=f"cma-es ({popsize} x {episodes} draws per generation)") as bar:
        while g < generations and not es.stop():
            xs = es.ask()
            seeds = generation_seeds(seed, g, episodes)
            tasks = [(env_kwargs, np.asarray(x).reshape(n, 2), s) for x in xs for s in seeds]
            rets = np.array([r for r, _ in parallel_map(_episode, tasks, workers)]).reshape(len(xs), episodes)
            es.tell(xs, [objective(-r, kind) for r in rets])
            bar.update(len(tasks))
            bar.set_postfix(generation=g + 1, best=f"{-min(objective(-r, kind) for r in rets):.3f}")
            g += 1
            if on_generation is not None:
                on_generation(g * popsize * episodes, _mean(es, n))
    return _mean(es, n), g


def _mean(es, n: int) -> np.ndarray:
    """The search distribution's mean as max_releases x 2 actions inside the action box."""
    return np.clip(np.asarray(es.result.xfavorite), -1.0, 1.0).reshape(n, 2)


def optimize(env_kwargs: dict, budget: int = 60, seed: int = 0, episodes: int = 1, sigma0: float = 0.5,
             out: Path | None = None, progress: bool = True, start: Schedule | None = None, kind: str = "mean",
             rescore: int = 8, workers: int | None = None) -> Optimized:
    """CMA-ES over action sequences (cma_search) with ``budget`` episode evaluations in generations of shared
    draws; the final mean re-scored on its last generation's draws and on ``rescore`` fresh draws."""
    check_search(budget, sigma0, episodes, kind)
    if isinstance(rescore, bool) or not isinstance(rescore, int) or rescore < 1:
        raise SceneError("--rescore", rescore, "an integer >= 1 (imperfection draws)")
    mean, g = cma_search(env_kwargs, budget, seed, episodes, sigma0, kind, start, workers, progress)
    last = generation_seeds(seed, g - 1, episodes)
    fresh = fresh_seeds(seed, rescore)
    runs = parallel_map(_episode, [(env_kwargs, mean, s) for s in last + fresh],
                        workers or default_workers(episodes + rescore), "cma-es rescoring" if progress else None)
    search = np.array([r for r, _ in runs[:episodes]])
    fresh_ret = np.array([r for r, _ in runs[episodes:]])
    popsize = population(mean.shape[0])
    result = Optimized(runs[episodes][1], kind, objective(-search, kind), objective(-fresh_ret, kind),
                       estimate(fresh_ret), g * popsize * episodes + len(runs), g)
    if out is not None:
        write_schedule_file(Path(out), result.schedule, f"CMA-ES (seed {seed}): {result.text()}")
    return result


def cmaes_agent(facts: EnvFacts, schedule: Schedule) -> ScheduleAgent:
    """The optimized schedule as an agent."""
    return ScheduleAgent(facts, schedule, "cmaes")


def make_cmaes(ctx, arg):
    """Agent factory: the CMA-ES schedule in the work folder (optimized there first if missing)."""
    path = ctx.work_dir / "cmaes_schedule.toml"
    if not path.exists():
        if not ctx.env_kwargs:
            raise ValueError("cmaes needs the environment's arguments to optimize on")
        print(f"cmaes: optimizing a schedule ({ctx.cmaes_budget} episodes) into {path}", flush=True)
        optimize(ctx.env_kwargs, budget=ctx.cmaes_budget, seed=ctx.seed, out=path, progress=False, rescore=4)
    return cmaes_agent(ctx.facts, load_schedule_file(path))
