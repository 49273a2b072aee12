"""``python -m deploy_env.bench``: decisions per second and simulated seconds per wall second per scene."""

from __future__ import annotations

import time

import numpy as np
from tqdm import tqdm

from sim.cliutil import Parser
from sim.config.scene import load_scene
from sim.errors import SceneError
from sim.steppers import NAMES as STEPPERS
from sim.tables import markdown

from .env import StepwiseDeploymentEnv

GOAL_DECISIONS_PER_S = 10.0  # target on the full model, rotatable-hub boom scene, one core


def bench(scene: str, episodes: int, stepper: str, seed: int = 0) -> dict:
    """Random actions over whole episodes (kernels compiled before the timing)."""
    env = StepwiseDeploymentEnv(scene=scene, stepper=stepper)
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


def build_parser() -> Parser:
    p = Parser(prog="python -m deploy_env.bench", description="Environment throughput.")
    p.add_argument("--scenes", default="booms_rotatable_hub,booms_fixed_hub", help="comma-separated scenes")
    p.add_argument("--episodes", type=int, default=5, help="episodes per scene")
    p.add_argument("--stepper", default="auto", choices=STEPPERS, help="sim stepper")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes = {args.episodes}: an integer >= 1")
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
