"""Every command answers --help; every flag has help that names its default and choices; bad input is one line
with exit code 2; a benchmark run changes nothing tracked."""

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from sim.cliutil import iter_actions

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = [["sim"], ["sim", "run"], ["sim", "compare"], ["sim.bench"], ["sim.bench", "membrane"],
            ["sim.bench", "peers"], ["sim.bench", "bias"], ["sim.bench", "sensitivity"], ["sim.bench", "speed"],
            ["sim.bench", "contact"], ["sim.bench", "stability"], ["sim.bench", "work-precision"],
            ["deploy_env.bench"], ["agents"], ["agents", "sweep"], ["agents", "tune"], ["agents.bench"],
            ["agents.bench", "sweep"], ["agents.bench", "vec"], ["agents.bench", "learning"]]
PARSERS = ["sim.cli", "sim.bench", "agents.cli", "agents.bench", "deploy_env.bench"]


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_help(command):
    out = subprocess.run([sys.executable, "-m", *command, "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "usage" in out.stdout.lower()


@pytest.mark.parametrize("module", PARSERS)
def test_every_flag_has_help_with_its_default_and_choices(module):
    parser = importlib.import_module(module).build_parser()
    for sub, action in iter_actions(parser):
        if action.dest == "help":
            continue
        assert action.help, f"{sub.prog} {action.option_strings or action.dest} has no help"
        text = sub.format_help()
        if action.option_strings and action.default not in (None, False):
            flat = "".join(text.split())  # help wraps long values anywhere
            assert f"default:{action.default}".replace(" ", "") in flat, (sub.prog, action.option_strings)
        for choice in action.choices or ():
            assert str(choice) in text


@pytest.mark.parametrize("argv", [["sim", "run", "booms_rotatable_hub", "--particles", "many", "--out", "OUT"],
                                  ["sim", "run", "no_such_scene", "--out", "OUT"],
                                  ["sim", "run", "booms_rotatable_hub", "--set", "hub.contact=False", "--out", "OUT"],
                                  ["sim", "run", "booms_rotatable_hub", "--stepper", "euler", "--out", "OUT"],
                                  ["sim", "run", "booms_rotatable_hub", "--replicas", "2", "--workers", "0", "--out",
                                   "OUT"],
                                  ["sim.bench", "bias", "--replicas", "0", "--out", "OUT"],
                                  ["sim.bench", "sensitivity", "--workers", "0", "--out", "OUT"],
                                  ["sim.bench", "contact", "--seed", "-1", "--out", "OUT"],
                                  ["deploy_env.bench", "--scenes", "booms_rotatable_hub,no_such_scene"],
                                  ["deploy_env.bench", "--episodes", "0"], ["deploy_env.bench", "--vector", "0"],
                                  ["agents.bench", "sweep", "--replicas", "0", "--out", "OUT"]])
def test_bad_input_is_one_line_and_exit_code_2(argv, tmp_path):
    argv = [str(tmp_path) if a == "OUT" else a for a in argv]
    out = subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert "unrecognized arguments" not in out.stderr, out.stderr


def test_a_benchmark_run_leaves_the_repository_unchanged(tmp_path):
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    before = subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True, text=True).stdout
    out = subprocess.run([sys.executable, "-m", "sim.bench", "sensitivity", "--replicas", "2", "--pairs", "2",
                          "--quick"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    after = subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True, text=True).stdout
    assert after == before
