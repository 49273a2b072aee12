"""``python -m deploy_env.bench``: decisions per second and simulated seconds per wall second per scene; with
``--vector N``, Gymnasium's ``SyncVectorEnv`` against the batched vector entry point on N environments, timed in
alternating rounds (side by side on a shared machine)."""

from __future__ import annotations

import time

import numpy as np
from tqdm import tqdm

from sim.cliutil import Parser
from sim.config.scene import Scene, load_scene
from sim.errors import SceneError
from sim.steppers import NAMES as STEPPERS
from sim.tables import markdown

from .env import StepwiseDeploymentEnv

GOAL_DECISIONS_PER_S = 10.0  # target on the full model, rotatable-hub boom scene, one core


def bench(scene: str | Scene, episodes: int, stepper: str, seed: int = 0, **env_kw) -> dict:
    """Random actions over whole episodes (kernels compiled before the timing); env_kw: the environment's other
    arguments."""
    env = StepwiseDeploymentEnv(scene=scene, stepper=stepper, **env_kw)
    env.reset(seed=seed)
    env.step(env.action_space.sample())
    rng = np.random.default_rng(seed)
    decisions, sim_time = 0, 0.0
    t0 = time.perf_counter()
    for ep in range(episodes):
        env.reset(seed=seed + ep)
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            decisions += 1
            done = term or trunc
        sim_time += env.sim.t
    wall = time.perf_counter() - t0
    return {"scene": scene, "stepper": env.sim.stepper, "decisions": decisions, "wall_s": wall,
            "decisions_per_s": decisions / wall, "sim_s_per_wall_s": sim_time / wall}


def vector_bench(num_envs: int, rounds: int, steps: int = 12, seed: int = 0) -> list[dict]:
    """Decisions per second of ``make_vec(..., vectorization_mode=m)`` for m = sync and vector_entry_point, each
    round timing both on the same seeds and actions after a warm-up step; one row per mode and round."""
    import gymnasium as gym

    from . import MAKE_ID

    rows = []
    for r in range(rounds):
        for mode in ("sync", "vector_entry_point"):
            envs = gym.make_vec(MAKE_ID, num_envs=num_envs, vectorization_mode=mode)
            envs.reset(seed=seed)
            rate = vector_rate(envs.step, num_envs, steps, seed)
            envs.close()
            rows.append({"round": r + 1, "mode": mode, "decisions_per_s": rate})
    return rows


def vector_rate(step, num_envs: int, steps: int, seed: int) -> float:
    """Decisions per second of ``steps`` calls of a reset vector environment's ``step`` (each num_envs
    decisions) on seeded random actions, after one warm-up step (any vector API: Gymnasium's or SB3's)."""
    rng = np.random.default_rng(seed)
    step(rng.uniform(-1, 1, (num_envs, 2)).astype(np.float32))
    t0 = time.perf_counter()
    for _ in range(steps):
        step(rng.uniform(-1, 1, (num_envs, 2)).astype(np.float32))
    return steps * num_envs / (time.perf_counter() - t0)


def build_parser() -> Parser:
    p = Parser(prog="python -m deploy_env.bench", description="Environment throughput.")
    p.add_argument("--scenes", default="booms_rotatable_hub,booms_fixed_hub", help="comma-separated scenes")
    p.add_argument("--episodes", type=int, default=5, help="episodes per scene")
    p.add_argument("--stepper", default="auto", choices=STEPPERS, help="sim stepper")
    p.add_argument("--vector", type=int, metavar="N",
                   help="instead: SyncVectorEnv against the batched vector entry point on N environments")
    p.add_argument("--rounds", type=int, default=2, help="alternating rounds of the --vector comparison")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes = {args.episodes}: an integer >= 1")
    if args.vector is not None:
        if args.vector < 1 or args.rounds < 1:
            parser.error(f"--vector = {args.vector}, --rounds = {args.rounds}: integers >= 1")
        rows = vector_bench(args.vector, args.rounds)
        sync = np.mean([r["decisions_per_s"] for r in rows if r["mode"] == "sync"])
        print(markdown(["round", "vectorization_mode", "decisions / s"],
                       [[r["round"], r["mode"], f"{r['decisions_per_s']:.2f}"] for r in rows]))
        batched = np.mean([r["decisions_per_s"] for r in rows if r["mode"] != "sync"])
        print(f"vector_entry_point / sync: {batched / sync:.2f}x ({args.vector} environments, the default one)")
        return 0
    scenes = args.scenes.split(",")
    for scene in scenes:  # every name checked before any work
        try:
            load_scene(scene)
        except SceneError as exc:
            parser.error(f"--scenes: {exc}")
    rows = [bench(scene, args.episodes, args.stepper) for scene in tqdm(scenes, leave=False)]
    print(markdown(["scene", "stepper", "decisions", "wall [s]", "decisions / s", "sim s / wall s"],
                   [[r["scene"], r["stepper"], r["decisions"], f"{r['wall_s']:.2f}", f"{r['decisions_per_s']:.2f}",
                     f"{r['sim_s_per_wall_s']:.2f}"] for r in rows]))
    print(f"goal: >= {GOAL_DECISIONS_PER_S} decisions per second per core on booms_rotatable_hub")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
