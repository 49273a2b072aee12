"""Hyperparameter search with Ray Tune on the learning benchmark's objective: every trial trains one learner of
agents/learning.py (PPO, SAC, the residual PPO, CMA-ES, random search) for a budget of simulated episodes with
a sampled configuration, and is scored by its snapshot's mean worst-step peak |hub rate| on tuning draws that
are the same for every trial (common random numbers) and disjoint from the benchmark's held-out and
confirmation draws. Every trial trains with the same seed, so trials differ only by their configuration.

The learner's own settings are trial 0, so the search reports whether it beat them. The best and the default
are then re-scored, paired, on held-out draws no trial was chosen on (the best of many trials on the tuning
draws is flattered by its selection). The best configuration is written as the learner's YAML, which
``agents train --hyperparams`` and the benchmark read.

The spaces follow rl-zoo3's samplers (hyperparams_opt.sample_ppo_params / sample_sac_params), with rollout
lengths, buffer sizes and learning starts scaled to this environment's episodes of about a dozen decisions.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import yaml

from sim.stats import estimate, paired_difference
from sim.tables import markdown, write_atomic, write_csv

from .learning import (
    BY_NAME,
    HELD_OUT_SEED,
    run_cmaes,
    run_job,
    run_ppo,
    run_random,
    run_residual,
    run_sac,
    settings_of,
)

TUNE_SEED = 8000  # the tuning draws: env seed TUNE_SEED + k (held-out: 7000 + k, confirmation: 9000 + k)
NET_ARCH = {"tiny": [64], "small": [64, 64], "medium": [256, 256]}


def ppo_space() -> dict:
    """rl-zoo3's PPO space in Ray Tune's sampling primitives, rollouts scaled to short episodes."""
    from ray import tune

    return {
        "n_steps": tune.choice([16, 32, 64, 128, 256]),
        "batch_size": tune.choice([8, 16, 32, 64, 128]),
        "gamma": tune.choice([0.9, 0.95, 0.98, 0.99, 0.995, 0.999]),
        "learning_rate": tune.loguniform(1e-5, 1e-2),
        "ent_coef": tune.loguniform(1e-8, 0.1),
        "clip_range": tune.choice([0.1, 0.2, 0.3, 0.4]),
        "n_epochs": tune.choice([1, 5, 10, 20]),
        "gae_lambda": tune.choice([0.8, 0.9, 0.92, 0.95, 0.98, 0.99, 1.0]),
        "max_grad_norm": tune.choice([0.3, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 2.0, 5.0]),
        "vf_coef": tune.uniform(0.0, 1.0),
        "net_arch": tune.choice(sorted(NET_ARCH)),
        "log_std_init": tune.uniform(-4.0, 1.0),
    }


def sac_space() -> dict:
    """rl-zoo3's SAC space; learning starts of 0-50 episodes (12 decisions each), buffers of 10^3-10^5 decisions."""
    from ray import tune

    return {
        "gamma": tune.choice([0.9, 0.95, 0.98, 0.99, 0.995]),
        "learning_rate": tune.loguniform(1e-5, 1e-2),
        "batch_size": tune.choice([32, 64, 128, 256, 512]),
        "buffer_size": tune.choice([1000, 10000, 100000]),
        "learning_starts": tune.choice([0, 120, 240, 600]),
        "train_freq": tune.choice([1, 4, 12]),
        "tau": tune.choice([0.001, 0.005, 0.01, 0.02, 0.05]),
        "net_arch": tune.choice(sorted(NET_ARCH)),
    }


def cmaes_space() -> dict:
    """CMA-ES's initial step (action units), draws per candidate and objective."""
    from ray import tune

    return {"sigma0": tune.uniform(0.1, 1.0), "episodes": tune.choice([1, 2, 4]),
            "objective": tune.choice(["mean", "cvar"])}


def random_space() -> dict:
    """Random search's shared draws per candidate."""
    from ray import tune

    return {"episodes": tune.choice([1, 2, 4, 8])}


SPACES: dict[Callable, Callable[[], dict]] = {run_ppo: ppo_space, run_residual: ppo_space, run_sac: sac_space,
                                              run_cmaes: cmaes_space, run_random: random_space}


def settings_with(base: dict, config: dict) -> dict:
    """The learner's settings with a trial's sample in them: network names as layer widths, integers kept
    integers, and a PPO batch no larger than its rollout."""
    hp = dict(base)
    hp.update(config)
    if isinstance(hp.get("net_arch"), str):
        hp["net_arch"] = NET_ARCH[hp["net_arch"]]
    for k in ("n_steps", "batch_size", "n_epochs", "buffer_size", "learning_starts", "train_freq", "episodes"):
        if k in hp:
            hp[k] = int(hp[k])
    if "n_steps" in hp and "batch_size" in hp:
        hp["batch_size"] = min(hp["batch_size"], hp["n_steps"] * int(hp.get("n_envs", 1)))
    return hp


def score_snapshot(result: dict, folder: Path, draws: int, base: int) -> list[float]:
    """Worst-step peaks (rad/s) of a run's last snapshot on ``draws`` common draws from seed ``base``."""
    from deploy_env import StepwiseDeploymentEnv

    from .base import EnvFacts
    from .learning import snapshot_agent
    from .learning_bench import score_agents

    env_kw = result["env_kwargs"]
    agent = snapshot_agent(result["snapshots"][-1], folder, EnvFacts.of(StepwiseDeploymentEnv(**env_kw)))
    return score_agents(env_kw, [agent], draws, 1, None, base)[0]["peaks"]


def _trial(config: dict, learner: str, env_kw: dict, episodes: int, draws: int, seed: int, base: dict) -> None:
    from ray import tune

    folder = Path(tune.get_context().get_trial_dir()) / "run"
    result = run_job(learner, env_kw, (episodes,), seed, folder, settings_with(base, config))
    peaks = score_snapshot(result, folder, draws, TUNE_SEED)
    tune.report({"peak": float(np.mean(peaks)), "peaks": peaks, "folder": str(folder)})


def tune_learner(learner: str, env_kw: dict, trials: int, episodes: int, draws: int, out: Path,
                 address: str | None = None, num_cpus: int | None = None, space: dict | None = None,
                 seed: int = 0, held_out_draws: int = 32) -> Path:
    """Run the learner's settings and ``trials - 1`` sampled configurations for ``episodes`` simulated episodes
    each; write out/best_<learner>.yaml, out/trials.csv and out/tune.md; returns the YAML."""
    from ray import tune

    from .parallel import ray_session
    from .sb3 import one_thread_per_worker, warm_kernels

    row = BY_NAME[learner]
    base = settings_of(row)
    space = space if space is not None else SPACES[row.run]()
    print(f"tuning {learner}: {trials} trials of {episodes} episodes each (the first its own settings), scored "
          f"on {draws} common draws, into {out} (compiling the kernels, then starting Ray)", flush=True)
    one_thread_per_worker()
    warm_kernels(env_kw)
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    sampled = [k for k, v in space.items() if isinstance(v, tune.search.sample.Domain) and k in base]
    default = {k: next((n for n, w in NET_ARCH.items() if w == base[k]), base[k]) if k == "net_arch" else base[k]
               for k in sampled}
    with ray_session(address, num_cpus):
        trainable = tune.with_parameters(_trial, learner=learner, env_kw=env_kw, episodes=episodes, draws=draws,
                                         seed=seed, base=base)
        search = tune.search.BasicVariantGenerator(random_state=seed, points_to_evaluate=[default])
        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": 1}), param_space=space,
            tune_config=tune.TuneConfig(metric="peak", mode="min", num_samples=trials, search_alg=search),
            run_config=tune.RunConfig(name=f"{learner}_tune", storage_path=str(out / "ray_results"), verbose=0),
        )
        grid = tuner.fit()
    results = sorted(grid, key=lambda r: r.path)
    first = next(r for r in results if all(r.config.get(k) == v for k, v in default.items()))
    keys = sorted(space)
    rows = []
    for res in results:
        peak = res.metrics.get("peak", math.nan) if res.metrics else math.nan
        rows.append({**{k: res.config.get(k) for k in keys}, "peak": peak, "default": res is first,
                     "best": False, "error": "" if res.error is None else str(res.error).splitlines()[0][:200]})
    best = min((r for r in results if r.metrics and "peak" in r.metrics), key=lambda r: r.metrics["peak"])
    rows[results.index(best)]["best"] = True
    write_csv(out / "trials.csv", list(rows[0]), [list(r.values()) for r in rows])
    hp = settings_with(base, best.config)
    path = out / f"best_{learner}.yaml"
    header = (f"# Best of {trials} Ray Tune trials ({episodes} episodes each, training seed {seed}) of {learner}: "
              f"mean worst-step peak {best.metrics['peak']:.3f} rad/s on {draws} tuning draws\n")
    write_atomic(path, header + yaml.safe_dump({k: v for k, v in hp.items() if k not in dict(row.options)},
                                               sort_keys=False))
    held = None
    if best is not first and best.metrics and first.metrics and held_out_draws >= 2:
        held = tuple(np.array(held_out_scores(r, held_out_draws)) for r in (best, first))
    write_atomic(out / "tune.md", report(learner, episodes, draws, seed, rows, keys, best, first, held))
    return path


def report(learner: str, episodes: int, draws: int, seed: int, rows: list[dict], keys: list[str], best, first,
           held: tuple[np.ndarray, np.ndarray] | None) -> str:
    """tune.md: every trial on the tuning draws, then the best and the learner's own settings re-scored, paired,
    on held-out draws no trial was chosen on (held: their peaks there)."""
    from sim.reports.machine import machine

    def peak(r) -> str:
        return estimate(r.metrics["peaks"]).text(".2f") if r.metrics and "peaks" in r.metrics else "failed"

    table = markdown([*keys, "worst-step peak on the tuning draws [rad/s]", "trial"],
                     [[_fmt(r[k]) for k in keys] + [f"{r['peak']:.2f}" if np.isfinite(r["peak"]) else "failed",
                                                    ", ".join(w for w, on in (("own settings", r["default"]),
                                                                              ("best", r["best"])) if on)]
                      for r in rows])
    lines = [f"# Tuning {learner}", "", f"Measured on {machine()}.", "",
             f"`python -m agents tune --learner {learner}`: {len(rows)} configurations, the learner's own settings "
             f"first, each trained with seed {seed} for {episodes} simulated episodes and scored on the same "
             f"{draws} tuning draws (env seeds {TUNE_SEED} + k).", "", table, ""]
    if best is first:
        lines += [f"The own settings are the best of the {len(rows)} on the tuning draws ({peak(first)} rad/s): "
                  "they stay."]
    elif held is not None:
        b, d = held
        diff = paired_difference(b, d)
        lines += [f"Best on the tuning draws: {peak(best)} rad/s, against {peak(first)} for the own settings. "
                  f"Re-scored on {len(b)} held-out draws (env seeds {HELD_OUT_SEED} + k, the learning "
                  f"benchmark's), paired: best {estimate(b).text('.2f')}, own settings {estimate(d).text('.2f')}, "
                  f"difference {diff.mean:+.2f} [{diff.lo:+.2f}, {diff.hi:+.2f}] rad/s "
                  f"({100 * diff.mean / np.mean(d):+.1f} %)."]
    lines[-1] += " One training seed: a difference between configurations here also holds that seed's luck."
    return "\n".join(lines) + "\n"


def held_out_scores(result, draws: int) -> list[float]:
    """A finished trial's snapshot re-scored on the held-out draws."""
    import json

    folder = Path(result.metrics["folder"])
    return score_snapshot(json.loads((folder / "result.json").read_text()), folder, draws, HELD_OUT_SEED)


def _fmt(v) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)
