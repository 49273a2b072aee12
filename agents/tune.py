"""PPO hyperparameter search with Ray Tune: every trial is a stable-baselines3 training run (agents.ppo.train)
scored by the deterministic return of its final policy; the best configuration is written as the YAML that
``python -m agents train --hyperparams`` reads.

The search space follows rl-zoo3's sampler for PPO (learning rate, n_steps, batch size, gamma, GAE lambda, clip
range, entropy and value coefficients, epochs, gradient clipping, network size, initial log std), with n_steps
scaled down to this environment's short episodes (a few decisions each).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import yaml

from .ppo import load_hyperparams

NET_ARCH = {"tiny": [64], "small": [64, 64], "medium": [256, 256]}


def search_space() -> dict:
    """rl-zoo3's PPO space (hyperparams_opt.sample_ppo_params) in Ray Tune's sampling primitives."""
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


def hyperparams_of(config: dict, base: dict | None = None) -> dict:
    """The train command's hyperparameters: the base YAML with a trial's sample in it (one env per trial, so
    a trial needs one CPU; batch size at most the rollout)."""
    hp = dict(load_hyperparams() if base is None else base)
    hp.update({k: v for k, v in config.items() if k != "net_arch"})
    if "net_arch" in config:
        hp["net_arch"] = NET_ARCH.get(config["net_arch"], config["net_arch"])
    hp["n_envs"] = 1
    hp["batch_size"] = int(min(hp["batch_size"], hp["n_steps"] * hp["n_envs"]))
    for k in ("n_steps", "batch_size", "n_epochs"):
        hp[k] = int(hp[k])
    return hp


def _trial(config: dict, env_kwargs: dict, timesteps: int, eval_episodes: int, base: dict) -> None:
    from ray import tune

    from deploy_env import StepwiseDeploymentEnv

    from .base import EnvFacts
    from .evaluate import run_episode
    from .ppo import PolicyAgent, train

    out = Path(tune.get_context().get_trial_dir()) / "ppo"
    hp = hyperparams_of(config, base)
    hp["eval_freq"] = hp["checkpoint_freq"] = max(timesteps, 1)  # no intermediate evaluation in short trials
    train(env_kwargs, timesteps, out, hp, progress=False)
    env = StepwiseDeploymentEnv(**env_kwargs)
    agent = PolicyAgent(EnvFacts.of(env), out)
    rets = [run_episode(env, agent, seed=k).ret for k in range(eval_episodes)]
    tune.report({"return": sum(rets) / len(rets)})


def tune_ppo(env_kwargs: dict, trials: int, timesteps: int, out: Path, address: str | None = None,
             num_cpus: int | None = None, space: dict | None = None, eval_episodes: int = 1,
             seed: int = 0) -> Path:
    """Run ``trials`` sampled configurations; write out/best_ppo.yaml and out/trials.csv; returns the YAML."""
    from ray import tune

    from .parallel import ray_session
    from .ppo import one_thread_per_worker, warm_kernels

    print(f"tuning PPO: {trials} trials of {timesteps} decisions each into {out} (compiling the kernels, then "
          "starting Ray; each trial reports when it ends)", flush=True)
    one_thread_per_worker()
    warm_kernels(env_kwargs)
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    base = load_hyperparams()
    with ray_session(address, num_cpus):
        trainable = tune.with_parameters(_trial, env_kwargs=env_kwargs, timesteps=timesteps,
                                         eval_episodes=eval_episodes, base=base)
        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": 1}),
            param_space=space if space is not None else search_space(),
            tune_config=tune.TuneConfig(metric="return", mode="max", num_samples=trials,
                                        search_alg=tune.search.BasicVariantGenerator(random_state=seed)),
            run_config=tune.RunConfig(name="ppo_tune", storage_path=str(out / "ray_results"), verbose=0),
        )
        grid = tuner.fit()
    rows = []
    for res in grid:
        ret = res.metrics.get("return", math.nan) if res.metrics else math.nan
        rows.append({**{k: res.config.get(k) for k in sorted(res.config)}, "return": ret,
                     "error": "" if res.error is None else str(res.error)[:200]})
    with (out / "trials.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    best = grid.get_best_result(metric="return", mode="max")
    hp = hyperparams_of(best.config, base)
    hp["n_envs"] = base["n_envs"]  # train with the usual workers
    path = out / "best_ppo.yaml"
    scene = getattr(env_kwargs["scene"], "name", env_kwargs["scene"])
    header = (f"# Best of {trials} Ray Tune trials ({timesteps} decisions each) on {scene}: "
              f"return {best.metrics['return']:.4f}\n")
    path.write_text(header + yaml.safe_dump(hp, sort_keys=False))
    return path
