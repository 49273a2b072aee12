"""Golden summaries of the bundled scenes: a change that is meant to keep the physics (a refactor, a faster kernel)
must reproduce them; the lane kernel (``verlet_lanes``) must reproduce the reference's (``verlet``). Horizons are
short (20 ms of boom scenes, 10 ms with the membrane) because the measured EI law amplifies round-off by ~e per
1.1 ms (docs/sensitivity.md): over 20 ms a last-bit difference of another compiler or CPU grows to ~1e-8, far below the
1e-6 tolerance, while any change of the equations moves the numbers by far more.
Regenerate with ``python tests/sim/test_golden.py`` after a deliberate change, and say why.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import sim

GOLDEN = Path(__file__).with_name("golden.json")
CASES = [(name, variant, stepper) for name in sim.bundled_scenes() for variant in ("ideal", "imperfect")
         for stepper in ("verlet", "verlet_cyclic", "verlet_lanes")
         if not (stepper == "verlet_cyclic" and (variant == "imperfect" or name.startswith(("membrane", "cant"))))
         and not (stepper == "verlet_lanes" and name.startswith("membrane"))
         and not (variant == "imperfect" and name == "cantilever")]
SAME_GOLDEN = {"verlet_lanes": "verlet"}  # one scheme, two kernels: one golden summary


def summarize(name: str, variant: str, stepper: str) -> dict:
    scene = sim.load_scene(name)
    scene = scene.ideal() if variant == "ideal" else scene
    r = sim.simulate(scene, stepper=stepper, t_end=0.01 if name.startswith("membrane") else 0.02)
    return {"tip": r.tip[-1].ravel().tolist(), "hub": [float(r.hub_angle[-1]), float(r.hub_rate[-1])],
            "energy": r.energy[-1].tolist(), "steps": r.steps}


@pytest.mark.parametrize("case", CASES, ids=lambda c: "/".join(c))
def test_bundled_scene_matches_its_golden_summary(case):
    name, variant, stepper = case
    golden = json.loads(GOLDEN.read_text())["/".join((name, variant, SAME_GOLDEN.get(stepper, stepper)))]
    got = summarize(*case)
    assert got["steps"] == golden["steps"]
    for key in ("tip", "hub", "energy"):
        a, b = np.array(got[key]), np.array(golden[key])
        scale = np.maximum(np.abs(b), 1e-6 * np.max(np.abs(b)) + 1e-300)
        assert np.all(np.abs(a - b) <= 1e-6 * scale), (key, np.max(np.abs(a - b) / scale))


if __name__ == "__main__":
    GOLDEN.write_text(json.dumps({"/".join(c): summarize(*c) for c in CASES if c[2] not in SAME_GOLDEN}, indent=1)
                      + "\n")
    print(f"wrote {GOLDEN} ({len(CASES)} cases)", file=sys.stderr)
