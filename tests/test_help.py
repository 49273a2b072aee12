"""Every command answers --help."""

import subprocess
import sys

import pytest

COMMANDS = [["sim"], ["sim", "run"], ["sim.bench"], ["sim.bench", "membrane"], ["sim.bench", "peers"],
            ["deploy_env.bench"], ["agents"], ["agents", "sweep"], ["agents", "tune"], ["agents.bench"],
            ["agents.bench", "sweep"]]


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_help(command):
    out = subprocess.run([sys.executable, "-m", *command, "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "usage" in out.stdout.lower()
