"""Packaging: sim and deploy_env install without the agents' heavy dependencies; sim imports none of them."""

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_core_dependencies_leave_torch_and_sb3_to_the_agents_extra():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = " ".join(project["dependencies"])
    for heavy in ("torch", "stable-baselines3", "cma", "ray"):
        assert heavy not in core
    agents = " ".join(project["optional-dependencies"]["agents"])
    assert "torch==2.13.0" in agents and "stable-baselines3" in agents


def test_sim_imports_no_gymnasium_torch_or_sb3():
    code = ("import sys, sim, sim.ensembles, sim.cli, sim.bench; "
            "bad = [m for m in ('gymnasium', 'torch', 'stable_baselines3', 'cma', 'ray') if m in sys.modules];"
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == ""
