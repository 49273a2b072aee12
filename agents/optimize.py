"""Black-box optimization of open-loop schedules with CMA-ES (the ``cma`` package).

The search space is the action sequence itself: max_releases x (length, delay) actions in [-1, 1], played
open loop, so every point is a valid schedule. Objective: minus the mean episode return over ``episodes``
draws (one without randomization: the environment is deterministic). The best schedule is saved as a
schedule file in physical units (times and lengths as the simulator applied them).
"""

from __future__ import annotations

import math
from pathlib import Path

import cma
import numpy as np
from tqdm import tqdm

from deploy_env import StepwiseDeploymentEnv, action_for
from sim.config.schedule import Schedule
from sim.errors import SceneError

from .base import EnvFacts
from .registry import register
from .schedules import ScheduleAgent, load_schedule_file, write_schedule_file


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


def optimize(env_kwargs: dict, budget: int = 60, seed: int = 0, episodes: int = 1, sigma0: float = 0.5,
             out: Path | None = None, progress: bool = True, start: Schedule | None = None) -> tuple[Schedule, float]:
    """CMA-ES over action sequences (from zero, or from the actions of ``start``); returns (best schedule as
    applied, its mean return)."""
    env = StepwiseDeploymentEnv(**env_kwargs)
    n = env.max_releases
    x0 = np.zeros(2 * n) if start is None else schedule_actions(start, env).ravel()
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 2:
        raise SceneError("--budget", budget, "an integer >= 2 (episode evaluations)")
    if not (isinstance(sigma0, int | float) and math.isfinite(sigma0) and 0.0 < sigma0 <= 2.0):
        raise SceneError("--sigma", sigma0, "a step size in (0, 2] action units")
    popsize = max(6, 4 + int(3 * np.log(2 * n)))
    es = cma.CMAEvolutionStrategy(x0, sigma0, {"seed": seed + 1, "bounds": [-1.0, 1.0], "maxfevals": budget,
                                               "verbose": -9, "popsize": popsize})
    best = (-np.inf, None)
    total = -(-budget // popsize) * popsize  # whole generations: the budget rounded up to the population
    with tqdm(total=total * episodes, desc=f"cma-es ({popsize} per generation)", unit="episode",
              disable=not progress, leave=False) as bar:
        while not es.stop() and es.countevals < budget:
            xs = es.ask()
            losses = []
            for x in xs:
                acts = np.asarray(x).reshape(n, 2)
                rets = [play_actions(env, acts, seed + e)[0] for e in range(episodes)]
                ret = float(np.mean(rets))
                losses.append(-ret)
                if ret > best[0]:
                    best = (ret, acts.copy())
                bar.update(episodes)
                bar.set_postfix(best=f"{best[0]:.3f}")
            es.tell(xs, losses)
    ret, sched = play_actions(env, best[1], seed)
    if out is not None:
        write_schedule_file(Path(out), sched, f"CMA-ES best of {es.countevals} evaluations (seed {seed}); "
                            f"episode return {best[0]:.4f}")
    return sched, best[0]


def cmaes_agent(facts: EnvFacts, schedule: Schedule) -> ScheduleAgent:
    """The optimized schedule as an agent."""
    return ScheduleAgent(facts, schedule, "cmaes")


@register("cmaes", "the CMA-ES schedule in the work folder (optimized there first if missing)")
def _cmaes(ctx, arg):
    path = ctx.work_dir / "cmaes_schedule.toml"
    if not path.exists():
        if not ctx.env_kwargs:
            raise ValueError("cmaes needs the environment's arguments to optimize on")
        print(f"cmaes: optimizing a schedule ({ctx.cmaes_budget} episodes) into {path}", flush=True)
        optimize(ctx.env_kwargs, budget=ctx.cmaes_budget, seed=ctx.seed, out=path, progress=False)
    return cmaes_agent(ctx.facts, load_schedule_file(path))
