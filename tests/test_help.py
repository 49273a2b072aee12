"""Every command answers --help."""

import subprocess
import sys

import pytest


@pytest.mark.parametrize("module", ["sim", "sim.bench", "deploy_env.bench", "agents"])
def test_help(module):
    out = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "usage" in out.stdout.lower()
