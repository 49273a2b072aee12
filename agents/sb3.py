"""Schedule policies with stable-baselines3 (PPO, SAC): training (BatchedVecEnv, VecNormalize, evaluation and
checkpoint callbacks, resume), export to plain weights, and a pickle-free policy agent.

A policy shared with users is ``policy.npz`` (weights and normalization statistics as arrays, loaded with
allow_pickle=False) plus ``policy.json`` (architecture and environment arguments). Checkpoints (zip/pkl) are
only for resuming; they are loaded only when manifest.json, written by this module, lists their sha256.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import warnings
import zipfile
from pathlib import Path

import numpy as np
import yaml

from deploy_env import MAKE_ID
from sim.config.schedule import Schedule
from sim.errors import SceneError, is_real
from sim.tables import save_figure, write_atomic

from .base import Agent, AgentSpecError, EnvFacts

HYPERPARAMS = Path(__file__).with_name("ppo.yaml")
ALGORITHMS = {"ppo": ("PPO", "ppo.yaml"), "sac": ("SAC", "sac.yaml")}  # name: (stable-baselines3 class, YAML)
HERE = Path(__file__).parent
SHIPPED = HERE / "policies"


TRAINER_KEYS = ("n_envs", "eval_freq", "eval_episodes", "checkpoint_freq", "net_arch", "log_std_init", "policy")
DEFAULT_VEC_ENV = "batched"  # optional trainer key vec_env: a name of agents/vec_env.VEC_ENVS (same rollouts)


def quiet(model):
    """The model logs nowhere (it trains with verbose=0): left without a logger, stable-baselines3 makes an empty
    folder in the temp directory at every learn()."""
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(None, []))
    return model


def read_yaml(path: Path, where: str) -> dict:
    """A YAML file holding a mapping; TrainingError starting with ``where`` when it cannot be read or holds
    something else."""
    try:
        hp = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise TrainingError(f"{where}: not a readable YAML file ({exc})") from exc
    if not isinstance(hp, dict):
        raise TrainingError(f"{where}: a mapping of hyperparameters, got {type(hp).__name__}")
    return hp


def split_hyperparams(hp: dict) -> tuple[dict, dict, dict]:
    """(the trainer's own keys, the policy's keyword arguments (net_arch, log_std_init), the algorithm's
    arguments) of checked hyperparameters."""
    own = {k: hp[k] for k in (*TRAINER_KEYS, "vec_env", "norm_reward") if k in hp}
    policy_kwargs = {"net_arch": own["net_arch"]} if "net_arch" in own else {}
    if "log_std_init" in own:
        policy_kwargs["log_std_init"] = float(own["log_std_init"])
    return own, policy_kwargs, {k: v for k, v in hp.items() if k not in own}


def algorithm_class(name: str):
    """The stable-baselines3 class of an ALGORITHMS name; TrainingError naming the choices."""
    if name not in ALGORITHMS:
        raise TrainingError(f"--algorithm = {name!r}: one of {', '.join(ALGORITHMS)}")
    import stable_baselines3

    return getattr(stable_baselines3, ALGORITHMS[name][0])


def load_hyperparams(path: Path | None = None, algorithm: str = "ppo") -> dict:
    """The hyperparameters of a YAML file (default the algorithm's, agents/ppo.yaml or agents/sac.yaml);
    TrainingError naming the file when it cannot be read, lacks one of the trainer's own keys (TRAINER_KEYS; the
    rest go to the algorithm) or holds a key or value the algorithm does not take."""
    default = HYPERPARAMS.with_name(ALGORITHMS[algorithm][1]) if algorithm in ALGORITHMS else HYPERPARAMS
    path = Path(path or default)
    hp = read_yaml(path, f"--hyperparams {path}")
    missing = [k for k in TRAINER_KEYS if k not in hp]
    if missing:
        raise TrainingError(f"--hyperparams {path}: lacks {', '.join(missing)} (see agents/{default.name})")
    check_hyperparams(hp, f"--hyperparams {path}", algorithm_class(algorithm))
    return hp


POSITIVE_INTS = ("n_envs", "n_steps", "batch_size", "n_epochs", "eval_freq", "eval_episodes", "checkpoint_freq",
                 "buffer_size", "train_freq", "gradient_steps")
NON_NEGATIVE_INTS = ("learning_starts",)
POSITIVE_REALS = ("learning_rate", "clip_range", "max_grad_norm")
UNIT_REALS = ("gamma", "gae_lambda", "tau")  # (0, 1]
NON_NEGATIVE_REALS = ("vf_coef",)


def check_hyperparams(hp: dict, where: str = "hyperparameters", algorithm=None) -> None:
    """Every key known (the trainer's, vec_env, norm_reward, or an argument of the stable-baselines3 algorithm,
    default PPO) and every value of the type and range it needs; a TrainingError naming the key, before any
    folder is made or model built."""
    import inspect

    if algorithm is None:
        from stable_baselines3 import PPO as algorithm

    own = set(TRAINER_KEYS) | {"vec_env", "norm_reward"}
    known = own | (set(inspect.signature(algorithm.__init__).parameters) - {"self", "env"})
    if unknown := sorted(set(hp) - known):
        raise TrainingError(f"{where}: unknown keys {unknown} (the trainer's {sorted(own)}, or arguments of "
                            f"stable_baselines3.{algorithm.__name__})")
    if "norm_reward" in hp and not isinstance(hp["norm_reward"], bool):
        raise TrainingError(f"{where}: norm_reward = {hp['norm_reward']!r}: true or false")

    for key, ok, need in [*((k, lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1,
                             "an integer >= 1") for k in POSITIVE_INTS),
                          *((k, lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 0,
                             "an integer >= 0") for k in NON_NEGATIVE_INTS),
                          *((k, lambda v: is_real(v) and v > 0, "a number > 0") for k in POSITIVE_REALS),
                          *((k, lambda v: is_real(v) and 0 < v <= 1, "a number in (0, 1]") for k in UNIT_REALS),
                          *((k, lambda v: is_real(v) and v >= 0, "a number >= 0") for k in NON_NEGATIVE_REALS),
                          ("ent_coef", lambda v: (is_real(v) and v >= 0) or (isinstance(v, str) and re.fullmatch(
                              r"auto(_\d+(\.\d*)?)?", v) is not None), "a number >= 0, or 'auto' / 'auto_X' (SAC)"),
                          ("log_std_init", is_real, "a finite number"),
                          ("net_arch", lambda v: isinstance(v, list) and v and all(
                              isinstance(x, int) and not isinstance(x, bool) and x >= 1 for x in v),
                           "a list of layer widths (integers >= 1)"),
                          ("policy", lambda v: v == "MlpPolicy", "MlpPolicy")]:
        if key in hp and not ok(hp[key]):
            raise TrainingError(f"{where}: {key} = {hp[key]!r}: {need}")


def one_thread_per_worker() -> None:
    """One BLAS/OpenMP/numba/torch thread per process (set before workers start, inherited)."""
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    import torch

    torch.set_num_threads(1)


def warm_kernels(env_kwargs: dict) -> None:
    """Compile (or load from the cache) every kernel in the parent, so workers start without compiling."""
    from deploy_env import StepwiseDeploymentEnv

    env = StepwiseDeploymentEnv(**env_kwargs)
    env.reset(seed=0)
    env.step(np.zeros(2, np.float32))


# ----- provenance of the files this module writes
def _sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class TrainingError(RuntimeError):
    """A training run that cannot start or resume as asked; the message says why and what to do."""


def _manifest(out: Path) -> dict:
    p = out / "manifest.json"
    if not p.exists():
        return {"files": {}}
    try:
        m = json.loads(p.read_text())
        if not isinstance(m.get("files"), dict):
            raise ValueError("no 'files' table")
        return m
    except (ValueError, AttributeError) as exc:
        raise TrainingError(f"{p} is unreadable ({exc}): the trainer writes it atomically, so it was changed by "
                            "hand; remove the run folder or train into a new --out") from exc


def _record(out: Path, *paths: Path, **facts) -> None:
    """Add files this module has just written (with their sha256) and facts (e.g. final_steps) to the manifest,
    atomically."""
    m = _manifest(out)
    for p in paths:
        if Path(p).exists():
            m["files"][str(Path(p).relative_to(out))] = _sha(p)
    m.update(facts)
    write_atomic(out / "manifest.json", json.dumps(m, indent=1))


def _trusted(out: Path, path: Path) -> bool:
    rel = str(Path(path).relative_to(out))
    return _manifest(out)["files"].get(rel) == _sha(path)


def _checkpoint_files(out: Path, steps: int) -> tuple[Path, Path]:
    d = out / "checkpoints"
    return d / f"rl_model_{steps}_steps.zip", d / f"rl_model_vecnormalize_{steps}_steps.pkl"


def replay_buffer_file(model_zip: Path) -> Path:
    """The replay buffer saved beside an off-policy model: final/replay_buffer.pkl, or the one
    stable-baselines3's CheckpointCallback writes beside a checkpoint."""
    model_zip = Path(model_zip)
    steps = re.findall(r"rl_model_(\d+)_steps", model_zip.name)
    return model_zip.with_name(f"rl_model_replay_buffer_{steps[0]}_steps.pkl" if steps else "replay_buffer.pkl")


def latest_checkpoint(out: Path) -> tuple[Path, Path] | None:
    """(model zip, vecnormalize pkl) of the newest checkpoint the trainer wrote (listed in the manifest with its
    sha256); other files in out/checkpoints are ignored with a warning."""
    listed = _manifest(out)["files"]
    best, steps = None, -1
    for z in (out / "checkpoints").glob("rl_model_*_steps.zip"):
        found = re.findall(r"rl_model_(\d+)_steps", z.name)
        if not found:
            continue
        n = int(found[0])
        zp, pkl = _checkpoint_files(out, n)
        if not all(str(f.relative_to(out)) in listed and f.exists() and _trusted(out, f) for f in (zp, pkl)):
            warnings.warn(f"ignoring {z}: not written by this trainer (not in {out / 'manifest.json'} with its "
                          "sha256)", stacklevel=2)
            continue
        if n > steps:
            best, steps = (zp, pkl), n
    return best


def resume_point(out: Path) -> tuple[Path, Path, int, str] | None:
    """The newest state the trainer saved: (model zip, vecnormalize pkl, steps, what) from the final model or
    the newest trusted checkpoint, whichever has more steps, the final model on a tie (a checkpoint's replay
    buffer is saved before its step's transition is stored); None when there is none."""
    m = _manifest(out)
    options = []
    final = (out / "final" / "model.zip", out / "final" / "vecnormalize.pkl")
    if "final_steps" in m and all(f.exists() and _trusted(out, f) for f in final):
        options.append((*final, int(m["final_steps"]), "final model"))
    ck = latest_checkpoint(out)
    if ck is not None:
        options.append((*ck, int(re.findall(r"_(\d+)_steps", ck[0].name)[0]), "checkpoint"))
    return max(options, key=lambda o: o[2]) if options else None


def load_sb3(out: Path, zip_path: Path, pkl_path: Path, venv, trust_foreign: bool = False,
             algorithm: str = "ppo"):
    """Load a model zip (of the algorithm, ALGORITHMS) and VecNormalize pkl for resuming; refused unless this
    module wrote them."""
    from stable_baselines3.common.vec_env import VecNormalize

    for p in (zip_path, pkl_path):
        if not trust_foreign and not _trusted(out, p):
            raise PermissionError(f"{p} is not listed with its sha256 in {out / 'manifest.json'}: refusing to "
                                  "unpickle a file this project did not write (pass trust_foreign=True to override)")
    venv = VecNormalize.load(str(pkl_path), venv)
    return algorithm_class(algorithm).load(str(zip_path), env=venv), venv


def evaluation_seeds(seed: int, episodes: int) -> list[int]:
    """The episode seeds every evaluation of a training run uses: replica_seed(seed + 1000, k), k < episodes."""
    from sim.ensembles import replica_seed

    return [replica_seed(seed + 1000, k) for k in range(episodes)]


def _common_draws(env, seeds: list[int], inner=None, inner_kwargs: dict | None = None):
    """make_vec_env's wrapper for the evaluation environment: the training's own wrapper (if any), then
    CommonDraws."""
    from .vec_env import CommonDraws

    return CommonDraws(env if inner is None else inner(env, **(inner_kwargs or {})), seeds)


def evaluation_blocks(seeds: list[int], n_envs: int) -> list[list[int]]:
    """The evaluation seeds split into one contiguous block per environment, block i as long as the number of
    episodes stable-baselines3's evaluate_policy asks of environment i ((episodes + i) // n_envs), so the
    environments together play every seed once."""
    blocks, start = [], 0
    for i in range(n_envs):
        size = (len(seeds) + i) // n_envs
        blocks.append(seeds[start:start + size])
        start += size
    return blocks


def evaluation_env(env_kwargs: dict, seed: int, episodes: int, gamma: float, wrap: dict | None = None,
                   envs: int | None = None):
    """The training's evaluation environments: ``envs`` of them (default one per core, at most ``episodes``) on
    threads, under VecNormalize in evaluation mode, whose episodes of every evaluation are reset(seed=s) for each
    s of evaluation_seeds(seed, episodes) once (same imperfections and randomized parameters each time; each
    environment plays its block of evaluation_blocks). With common draws the evaluations differ only by the policy,
    so best/ is the policy that scored best on the same episodes, not the one that met the easiest draws."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from sim.ensembles import default_workers

    from .vec_env import ThreadedVecEnv

    wrap = wrap or {}
    seeds = evaluation_seeds(seed, episodes)
    n = default_workers(episodes) if envs is None else max(1, min(envs, episodes))
    kwargs = {"seeds": seeds, "inner": wrap.get("wrapper_class"), "inner_kwargs": wrap.get("wrapper_kwargs")}
    venv = make_vec_env(MAKE_ID, n_envs=n, seed=seed + 1000, env_kwargs=env_kwargs, wrapper_class=_common_draws,
                        wrapper_kwargs=kwargs, vec_env_cls=ThreadedVecEnv)
    for i, block in enumerate(evaluation_blocks(seeds, n)):
        venv.env_method("use_seeds", block, indices=[i])
    return VecNormalize(venv, training=False, norm_reward=False, gamma=gamma)


def train(env_kwargs: dict, timesteps: int, out: Path, hyper: dict | None = None, resume: bool = False,
          seed: int = 0, progress: bool = True, residual: tuple[Schedule, float] | None = None,
          algorithm: str = "ppo") -> Path:
    """Train (or resume) a policy with PPO or SAC (ALGORITHMS); writes checkpoints (SAC's with its replay
    buffer, so a resumed run goes on from what it had seen), best/, final/, policy.npz; returns out.

    residual = (schedule, scale): the policy learns a correction around the schedule (agents/residual.py);
    pass the same one when resuming."""
    one_thread_per_worker()
    algo = algorithm_class(algorithm)
    off_policy = algorithm == "sac"
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from .vec_env import VEC_ENVS

    hp = dict(load_hyperparams(algorithm=algorithm) if hyper is None else hyper)
    check_hyperparams(hp, algorithm=algo)
    if isinstance(timesteps, bool) or not isinstance(timesteps, int) or timesteps < 1:
        raise TrainingError(f"--timesteps = {timesteps!r}: an integer >= 1 (decisions to train on)")
    own, policy_kwargs, hp = split_hyperparams(hp)
    vec_name = own.get("vec_env", DEFAULT_VEC_ENV)
    if not isinstance(vec_name, str) or vec_name not in VEC_ENVS:
        raise TrainingError(f"vec_env = {vec_name!r} (hyperparameters): one of {', '.join(VEC_ENVS)}")
    out = Path(out)
    if progress:
        print(f"training {algo.__name__} on {env_kwargs.get('scene')} for {timesteps} decisions into {out} "
              f"({own.get('n_envs')} environments, {vec_name}; compiling or loading the kernels first)", flush=True)
    warm_kernels(env_kwargs)
    n_envs = int(own["n_envs"])
    eval_freq = int(own["eval_freq"])
    eval_episodes = int(own["eval_episodes"])
    ckpt_freq = int(own["checkpoint_freq"])
    wrap = {}
    if residual is not None:
        from .residual import ResidualAction, check_scale

        wrap = {"wrapper_class": ResidualAction,
                "wrapper_kwargs": {"schedule": residual[0], "scale": check_scale(residual[1])}}
    venv = make_vec_env(MAKE_ID, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs,
                        vec_env_cls=VEC_ENVS[vec_name], **wrap)
    eval_env = evaluation_env(env_kwargs, seed, eval_episodes, hp["gamma"], wrap)
    described = venv.envs[0].residual.describe() if residual is not None else None
    start = resume_point(out) if resume else None
    if resume and start is None:
        raise TrainingError(f"--resume: {out} holds no model this trainer saved (final/ or checkpoints/ listed in "
                            "manifest.json); train without --resume first")
    if start is not None and (was := _manifest(out).get("algorithm", "ppo")) != algorithm:
        raise TrainingError(f"--resume: {out} holds a {was} run; resume it with --algorithm {was}")
    if start is not None and start[2] >= timesteps:
        raise TrainingError(f"--resume: the {start[3]} in {out} has {start[2]} steps already; ask for more "
                            f"--timesteps than that (got {timesteps})")
    ckpt = start[:2] if start is not None else None
    if start is not None:
        print(f"resuming from the {start[3]} at {start[2]} steps ({start[0]})")
    try:
        import tensorboard  # noqa: F401

        tb = str(out / "tb")
    except ImportError:
        tb = None
    if ckpt is not None:
        model, venv = load_sb3(out, *ckpt, venv, algorithm=algorithm)
        done = model.num_timesteps
        if off_policy:
            buffer = replay_buffer_file(ckpt[0])
            if not (buffer.exists() and _trusted(out, buffer)):
                raise TrainingError(f"--resume: {buffer} (the replay buffer of {ckpt[0].name}) is missing or not "
                                    "listed with its sha256 in manifest.json; train into a new --out")
            model.load_replay_buffer(str(buffer))
    else:
        venv = VecNormalize(venv, gamma=hp["gamma"], norm_obs=True, norm_reward=bool(own.get("norm_reward", True)))
        model = algo(own["policy"], venv, seed=seed, verbose=0, tensorboard_log=tb, policy_kwargs=policy_kwargs,
                     **hp)
        done = 0

    class CommonDrawEval(EvalCallback):
        """EvalCallback whose every evaluation starts at the first of the evaluation seeds."""

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.env_method("restart")
            return super()._on_step()

    class SaveNormalization(BaseCallback):
        def _on_step(self) -> bool:
            path = out / "best" / "vecnormalize.pkl"
            self.model.get_vec_normalize_env().save(str(path))
            _record(out, path, out / "best" / "best_model.zip")
            return True

    class RecordCheckpoints(BaseCallback):
        """Lists the checkpoint the CheckpointCallback just wrote (it runs right after it), and nothing else."""

        def _on_step(self) -> bool:
            files = [f for f in _checkpoint_files(out, self.num_timesteps) if f.exists()]
            files += [b for b in [replay_buffer_file(files[0])] if b.exists()] if files else []
            listed = _manifest(out)["files"]
            if files and any(str(f.relative_to(out)) not in listed for f in files):
                _record(out, *files)
            return True

    class LogEpisodes(BaseCallback):
        """Appends every finished training episode (decisions so far, return, length, worst-step peak |hub rate|
        rad/s) to episodes.csv: the learning curve, one row per episode, kept across resumes."""

        def _on_training_start(self) -> None:
            self.path = out / "episodes.csv"
            self.peaks = np.zeros(n_envs)
            if not self.path.exists():
                self.path.write_text("timesteps,episode_return,length,peak_hub_rate\n")

        def _on_step(self) -> bool:
            rows = []
            for k, info in enumerate(self.locals.get("infos", [])):
                self.peaks[k] = max(self.peaks[k], float(info.get("peak_hub_rate", 0.0)))
                ep = info.get("episode")
                if ep is not None:
                    rows.append(f"{self.num_timesteps},{ep['r']:.6g},{ep['l']},{self.peaks[k]:.6g}\n")
                    self.peaks[k] = 0.0
            if rows:
                with self.path.open("a") as fh:
                    fh.writelines(rows)
            return True

    class ProgressBar(BaseCallback):
        """Decisions trained so far, never beyond the total (SB3's own bar counts whole rollouts past it)."""

        def _on_training_start(self) -> None:
            from tqdm import tqdm

            self.bar = tqdm(total=timesteps, initial=min(done, timesteps), unit="decision", desc=algorithm)

        def _on_step(self) -> bool:
            self.bar.n = min(self.num_timesteps, timesteps)
            self.bar.refresh()
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    if tb is None:
        quiet(model)
    (out / "checkpoints").mkdir(parents=True, exist_ok=True)  # only once the model is built: a refused run leaves none
    _record(out, algorithm=algorithm)
    callbacks = [*([ProgressBar()] if progress else []), LogEpisodes(),
        CheckpointCallback(max(1, ckpt_freq // n_envs), str(out / "checkpoints"), name_prefix="rl_model",
                           save_vecnormalize=True, save_replay_buffer=off_policy),
        RecordCheckpoints(),
        CommonDrawEval(eval_env, best_model_save_path=str(out / "best"), log_path=str(out / "eval"),
                       eval_freq=max(1, eval_freq // n_envs), n_eval_episodes=eval_episodes, deterministic=True,
                       callback_on_new_best=SaveNormalization(), verbose=0),
    ]
    try:
        model.learn(total_timesteps=max(0, timesteps - done), callback=callbacks, progress_bar=False,
                    reset_num_timesteps=ckpt is None)
        (out / "final").mkdir(parents=True, exist_ok=True)
        model.save(str(out / "final" / "model"))
        venv.save(str(out / "final" / "vecnormalize.pkl"))
        buffers = []
        if off_policy:
            buffers = [replay_buffer_file(out / "final" / "model.zip")]
            model.save_replay_buffer(str(buffers[0]))
        _record(out, out / "final" / "model.zip", out / "final" / "vecnormalize.pkl", *buffers,
                final_steps=int(model.num_timesteps))
        best_zip = out / "best" / "best_model.zip"
        if best_zip.exists() and (out / "best" / "vecnormalize.pkl").exists():
            best_model, best_norm = load_sb3(out, best_zip, out / "best" / "vecnormalize.pkl", venv,
                                             algorithm=algorithm)
            export_policy(best_model, best_norm, out / "policy.npz", env_kwargs, described)
        else:
            export_policy(model, venv, out / "policy.npz", env_kwargs, described)
        plot_learning_curve(out)
    finally:
        venv.close()
        eval_env.close()
    return out


def plot_learning_curve(out: Path) -> Path | None:
    """learning_curve.png: training episodes' returns (points and a running mean over 50) and the evaluations'
    mean with their spread (deterministic policy, the same draws at every evaluation) against decisions trained."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    eps = out / "episodes.csv"
    ev = out / "eval" / "evaluations.npz"
    if not eps.exists() and not ev.exists():
        return None
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    if eps.exists():
        data = np.genfromtxt(eps, delimiter=",", names=True, ndmin=1)
        if data.size:
            ax.plot(data["timesteps"], data["episode_return"], ".", ms=2, alpha=0.3, color="tab:blue",
                    label="training episode")
            k = min(50, data.size)
            run = np.convolve(data["episode_return"], np.ones(k) / k, mode="valid")
            ax.plot(data["timesteps"][k - 1:], run, color="tab:blue", label=f"running mean of {k}")
    if ev.exists():
        with np.load(ev) as z:
            t, r = z["timesteps"], z["results"]
        ax.fill_between(t, r.min(axis=1), r.max(axis=1), color="tab:orange", alpha=0.25, label="evaluation range")
        ax.plot(t, r.mean(axis=1), "o-", color="tab:orange", label="evaluation mean")
    ax.set(xlabel="decisions trained", ylabel="episode return", title="PPO learning curve")
    ax.legend(fontsize=8)
    path = out / "learning_curve.png"
    save_figure(fig, path, 120)
    plt.close(fig)
    return path


def relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0)


ACTIVATIONS = {"tanh": np.tanh, "relu": relu}
OUTPUTS = ("clip", "tanh")  # PPO's Gaussian mean is clipped to the action box; SAC's is squashed by tanh


def _actor(model) -> tuple[list, object, str, str]:
    """The deterministic actor of a stable-baselines3 model: (hidden linear layers, output layer, activation
    name, output map). PPO: mlp_extractor.policy_net and action_net, clipped; SAC: actor.latent_pi and actor.mu,
    squashed by tanh."""
    import torch.nn as nn

    pol = model.policy
    if hasattr(pol, "actor") and hasattr(pol.actor, "mu"):
        hidden, head, output = pol.actor.latent_pi, pol.actor.mu, "tanh"
    else:
        hidden, head, output = pol.mlp_extractor.policy_net, pol.action_net, "clip"
    names = {type(m).__name__.lower() for m in hidden if not isinstance(m, nn.Linear)}
    if len(names) > 1 or not names <= set(ACTIVATIONS):
        raise TrainingError(f"the actor's activations {sorted(names)}: one of {sorted(ACTIVATIONS)} throughout")
    return [m for m in hidden if isinstance(m, nn.Linear)], head, names.pop() if names else "tanh", output


def export_policy(model, vecnorm, path: Path, env_kwargs: dict, residual: dict | None = None) -> Path:
    """Plain weights of the deterministic actor (PPO's or SAC's) and the observation normalization (and, for a
    residual policy, the schedule it corrects and the scale, Residual.describe())."""
    hidden, head, activation, output = _actor(model)
    arrays = {}
    for i, layer in enumerate(hidden):
        arrays[f"w{i}"] = layer.weight.detach().cpu().numpy()
        arrays[f"b{i}"] = layer.bias.detach().cpu().numpy()
    arrays["w_out"] = head.weight.detach().cpu().numpy()
    arrays["b_out"] = head.bias.detach().cpu().numpy()
    arrays["obs_mean"] = vecnorm.obs_rms.mean.astype(np.float64)
    arrays["obs_var"] = vecnorm.obs_rms.var.astype(np.float64)
    arrays["clip_obs"] = np.array(vecnorm.clip_obs, dtype=np.float64)
    arrays["epsilon"] = np.array(vecnorm.epsilon, dtype=np.float64)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)  # an interruption leaves the old policy or the new one
    meta = {"format": "stepwise-deploy policy v1", "hidden_layers": len(hidden), "activation": activation,
            "output": output, "algorithm": type(model).__name__, "env_kwargs": env_kwargs,
            "num_timesteps": int(model.num_timesteps)}
    if residual is not None:
        meta["residual"] = residual
    write_atomic(path.with_suffix(".json"), json.dumps(meta, indent=1))
    return path


class PolicyAgent(Agent):
    """A trained policy from policy.npz: normalized observation -> MLP (policy.json's activation) -> mean action,
    clipped (PPO) or squashed by tanh (SAC); for a residual policy added, scaled, to its schedule's action."""

    name = "ppo"

    def __init__(self, facts: EnvFacts, path: Path):
        super().__init__(facts)
        path = Path(path)
        if path.is_dir():
            path = path / "policy.npz"
        try:
            with np.load(path, allow_pickle=False) as z:
                self.arrays = {k: z[k] for k in z.files}
            self.meta = json.loads(policy_meta_path(path).read_text())
            self.n_hidden = int(self.meta["hidden_layers"])
            self.activation = self.meta.get("activation", "tanh")
            if self.activation not in ACTIVATIONS:
                raise ValueError(f"activation {self.activation!r} is not one of {sorted(ACTIVATIONS)}")
            self.output = self.meta.get("output", "clip")
            if self.output not in OUTPUTS:
                raise ValueError(f"output {self.output!r} is not one of {OUTPUTS}")
        except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile) as exc:
            raise AgentSpecError(f"ppo:{path.parent}: no policy this trainer exported there (policy.npz and "
                                 f"policy.json; {exc})") from exc
        self._check_arrays(path)
        self._check_environment(path)
        self.residual = None
        if "residual" in self.meta:
            from .residual import Residual

            self.residual = Residual.from_description(facts, self.meta["residual"])

    def _check_arrays(self, path: Path) -> None:
        """The network as exported: every array there, shapes that chain from the observation to the two actions,
        every value finite, the environment it was trained in recorded (an AgentSpecError naming what is wrong)."""
        a, n = self.arrays, self.n_hidden
        need = ["obs_mean", "obs_var", "epsilon", "clip_obs", "w_out", "b_out",
                *(f"{w}{i}" for i in range(n) for w in ("w", "b"))]
        if missing := [k for k in need if k not in a]:
            raise AgentSpecError(f"ppo:{path.parent}: policy.npz lacks {missing}")
        width = a["obs_mean"].shape
        shapes_ok = a["obs_var"].shape == width and len(width) == 1
        for i in range(n):
            shapes_ok &= a[f"w{i}"].ndim == 2 and a[f"w{i}"].shape[1:] == width[-1:] \
                and a[f"b{i}"].shape == a[f"w{i}"].shape[:1]
            width = a[f"w{i}"].shape[:1] if a[f"w{i}"].ndim == 2 else width
        shapes_ok &= a["w_out"].shape == (2, width[0]) and a["b_out"].shape == (2,)
        if not shapes_ok:
            raise AgentSpecError(f"ppo:{path.parent}: policy.npz holds arrays whose shapes do not chain "
                                 f"({ {k: v.shape for k, v in a.items()} }): it was not exported by this trainer")
        if not all(np.all(np.isfinite(v)) for v in a.values() if np.issubdtype(v.dtype, np.number)):
            raise AgentSpecError(f"ppo:{path.parent}: policy.npz holds non-finite weights")
        if not isinstance(self.meta.get("env_kwargs"), dict):
            raise AgentSpecError(f"ppo:{path.parent}: policy.json lacks env_kwargs (the environment it was trained "
                                 "in)")

    def _check_environment(self, path: Path) -> None:
        """Refuse an environment whose observations or actions the policy would misread: another observation
        vector, or decisions, delay range or time budget other than the ones it was trained on."""
        from deploy_env.observations import OBS_NAMES

        kw, f = policy_environment(path), self.facts
        n_obs, trained_history = self.arrays["obs_mean"].shape[0], int(kw.get("rate_history", 0))
        if n_obs != len(OBS_NAMES) + trained_history:
            raise SceneError(f"policy {path}", f"{n_obs} observations",
                             f"{len(OBS_NAMES) + trained_history} (the environment's observation changed since it "
                             "was trained; train it again)")
        if f.rate_history != trained_history:
            raise SceneError(f"policy {path}", f"rate_history = {f.rate_history}",
                             f"{trained_history}, the rate history it was trained with")
        interval = kw.get("control_interval")
        if f.control_interval != interval:
            raise SceneError(f"policy {path}", f"control_interval = {f.control_interval}",
                             f"{interval}, the decisions it was trained to make (None: the next delay; a number: "
                             "release now or wait, every that many s)")
        trained = (kw["max_releases"], kw["delay_min"], kw["delay_max"], kw["settle_time"])
        budget = kw["max_releases"] * kw["delay_max"] + kw["settle_time"]
        here = (f.max_releases, f.delay_min, f.delay_max)
        if here != trained[:3] or not math.isclose(f.time_budget, budget):
            raise SceneError(f"policy {path}", f"max_releases, delay_min, delay_max = {here}",
                             f"{trained[:3]} with settle_time {trained[3]} s, the environment it was trained in "
                             f"(evaluate with --max-releases {trained[0]} --delay-max {trained[2]})")

    def act(self, obs: np.ndarray) -> np.ndarray:
        a = self.arrays
        x = np.clip((obs - a["obs_mean"]) / np.sqrt(a["obs_var"] + a["epsilon"]), -a["clip_obs"], a["clip_obs"])
        for i in range(self.n_hidden):
            x = ACTIVATIONS[self.activation](a[f"w{i}"] @ x + a[f"b{i}"])
        head = a["w_out"] @ x + a["b_out"]
        act = np.tanh(head) if self.output == "tanh" else np.clip(head, -1.0, 1.0)
        return act if self.residual is None else self.residual.combine(obs, act).astype(np.float64)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim == 2:
            return np.stack([self.act(o) for o in obs]).astype(np.float32), state
        return self.act(obs).astype(np.float32), state


def policy_meta_path(path: Path) -> Path:
    """policy.json of a policy given as its folder or its policy.npz."""
    path = Path(path)
    return path / "policy.json" if path.is_dir() else path.with_suffix(".json")


def policy_environment(path: Path) -> dict:
    """The environment arguments a policy was trained with (policy.json), the defaults filled in."""
    import inspect

    from deploy_env import StepwiseDeploymentEnv

    meta = json.loads(policy_meta_path(path).read_text())
    defaults = {k: v.default for k, v in inspect.signature(StepwiseDeploymentEnv.__init__).parameters.items()
                if v.default is not inspect.Parameter.empty}
    return defaults | meta["env_kwargs"]


SHIPPED_KINDS = ("ppo", "sac")  # the residual PPO policy (the scene's folder) and the SAC one (<scene>_sac)


def shipped_policy(scene: str, kind: str = "ppo") -> Path:
    """The policy of a kind (SHIPPED_KINDS) shipped in the repository for a scene."""
    return SHIPPED / (scene if kind == "ppo" else f"{scene}_{kind}") / "policy.npz"


def make_ppo(ctx, arg):
    """Agent factory: the shipped residual PPO policy of the scene, or ppo:DIR."""
    return PolicyAgent(ctx.facts, Path(arg) if arg else shipped_policy(ctx.scene.name))


def make_sac(ctx, arg):
    """Agent factory: the shipped SAC policy of the scene (the learning benchmark's best), or sac:DIR."""
    return PolicyAgent(ctx.facts, Path(arg) if arg else shipped_policy(ctx.scene.name, "sac"))
