"""The kernels' compiled code: a run is the same bits whatever the process compiled or loaded before it."""

import ast
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# Runs the lanes stepper for 0.6 s (a release and its impacts, where the chaos has made any last-bit difference
# visible) and prints a hash of the hub rate and tips; with "callee-first" it first calls the stepper's force
# kernel from Python, which loads that kernel's own compiled copy before the stepper's.
SCRIPT = """
import hashlib, sys
import numpy as np
import sim
from sim.kernels import lanes
scene = sim.load_scene("booms_rotatable_hub")
if sys.argv[1] == "callee-first":
    m = sim.build_model(scene)
    pos, free_start = m.stowed.copy(), np.ones(m.n_booms, dtype=np.int64)
    K, clamp, cdx, cdy = lanes.lane_constants(m.arrays, free_start, 0.0)
    X, Y, VX, VY, FX, FY = lanes.lane_state(pos, np.zeros_like(pos), np.zeros_like(pos))
    S = lanes._scratch(m.n_particles, m.n_booms)
    lanes.lane_forces(X, Y, VX, VY, FX, FY, K, S, m.arrays, clamp, cdx, cdy, clamp.min(), 1.0, 0.0, 0.0,
                      False, np.zeros(3))
r = sim.simulate(scene, stepper="verlet_lanes", t_end=0.6)
print(hashlib.sha256(r.hub_rate.tobytes() + r.tip.tobytes()).hexdigest())
"""


def _run(mode: str) -> str:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", SCRIPT, mode], env=env, cwd=ROOT, capture_output=True, text=True,
                         check=True, timeout=600)
    return out.stdout.strip()


def test_a_trajectory_does_not_depend_on_what_was_compiled_or_loaded_first():
    """Three processes on the suite's kernel cache (the first compiles when the cache is empty), the last after
    calling a callee kernel directly: bit-identical hub rates and tips (sim/kernels/jit.py: with the callee
    compiled on its own, the caller reached either its linked copy or the separate one, and they rounded
    differently)."""
    first = _run("plain")
    assert _run("plain") == first
    assert _run("callee-first") == first


def test_every_kernel_called_by_a_kernel_is_inline_or_strict():
    """The structural half of the test above: a kernel that another kernel calls is declared inline or strict
    (no fast-math), so no caller depends on which compiled copy of it a process reached first."""
    defs = {}
    for path in (ROOT / "sim").rglob("*.py"):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef):
                for dec in node.decorator_list:
                    text = ast.unparse(dec)
                    if text.startswith("kernel"):
                        defs[node.name] = (path.relative_to(ROOT), "inline=True" in text or "strict=True" in text,
                                           node)
    assert len(defs) > 50, "the scan found the kernels"
    offenders = set()
    for caller, (_, _, node) in defs.items():
        for call in ast.walk(node):
            if isinstance(call, ast.Call):
                f = call.func
                name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
                if name in defs and not defs[name][1]:
                    offenders.add(f"{defs[name][0]}:{name} (called by {caller})")
    assert not offenders, sorted(offenders)
