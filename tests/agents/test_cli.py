"""The agents command line refuses out-of-range environment and cluster numbers before any work: exit code 2 and
one line naming the flag (property tests over the invalid ranges)."""

import contextlib
import io

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.cli import main
from tests.interrupt import interrupt

NEEDS = {"evaluate": ["--agents", "case_c"], "sweep": ["--schedules", "case_c"]}
OUT = {"optimize": "/tmp/stepwise-deploy-never-written/s.toml"}

bad_delay = st.one_of(st.floats(max_value=-1e-9), st.floats(min_value=1000.001), st.just(float("nan")),
                      st.just(float("inf")))
cases = st.one_of(
    st.tuples(st.sampled_from(["train", "evaluate", "optimize", "tune"]), st.just("--max-releases"),
              st.integers(max_value=0)),
    st.tuples(st.sampled_from(["train", "evaluate", "optimize"]), st.just("--delay-max"), bad_delay),
    st.tuples(st.just("sweep"), st.sampled_from(["--num-cpus", "--chunk"]), st.integers(max_value=0)),
    st.tuples(st.just("tune"), st.sampled_from(["--trials", "--num-cpus", "--episodes"]), st.integers(max_value=0)),
    st.tuples(st.just("tune"), st.sampled_from(["--draws", "--held-out"]), st.integers(min_value=-5, max_value=1)
              .filter(lambda v: v != 0)),
    st.tuples(st.just("train"), st.just("--rate-history"),
              st.one_of(st.integers(max_value=-1), st.integers(min_value=65))),
    st.tuples(st.just("train"), st.just("--control-interval"),
              st.one_of(st.floats(max_value=9.99e-4), st.floats(min_value=2.001), st.just(float("nan")))))


@settings(max_examples=40, deadline=None)
@given(cases)
def test_out_of_range_numbers_are_one_line_errors(case):
    cmd, flag, value = case
    out = OUT.get(cmd, "/tmp/stepwise-deploy-never-written/out")
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        assert main([cmd, *NEEDS.get(cmd, []), f"{flag}={value}", "--out", out]) == 2
    err = stderr.getvalue()
    assert flag in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_an_unknown_agent_late_in_the_list_stops_before_any_episode(tmp_path, capsys):
    """The agents are checked before the first one plays: nothing is written, the error names the agent."""
    out = tmp_path / "eval"
    assert main(["evaluate", "--agents", "case_c,equal,no_such_agent", "--out", str(out)]) == 2
    assert "no_such_agent" in capsys.readouterr().err
    assert not out.exists()
    assert main(["evaluate", "--agents", "case_c:extra", "--out", str(out)]) == 2
    assert "takes no ':' argument" in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "named"), [
    (["train", "--hyperparams", "/nonexistent/ppo.yaml", "--timesteps", "5"], "/nonexistent/ppo.yaml"),
    (["evaluate", "--agents", "case_c,ppo:/nonexistent/run"], "ppo:/nonexistent/run"),
    (["evaluate", "--agents", "case_c,equal", "--baseline", "case_b"], "--baseline"),
    (["sweep", "--schedules", "case_c,case_a", "--baseline", "case_b"], "--baseline"),
    (["evaluate", "--agents", " , "], "--agents"), (["evaluate", "--agents", "case_c,equal,case_c"], "case_c")])
def test_missing_files_and_absent_baselines_stop_before_any_work(tmp_path, capsys, argv, named):
    """A hyperparameter file or policy folder that is not there, or a baseline that is not compared: one error
    line naming it, nothing written."""
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err
    assert not out.exists()


def test_a_hyperparameter_file_without_the_trainer_keys_is_refused(tmp_path, capsys):
    path = tmp_path / "hp.yaml"
    path.write_text("learning_rate: 0.001\n")
    assert main(["train", "--hyperparams", str(path), "--timesteps", "5", "--out", str(tmp_path / "run")]) == 2
    assert "lacks n_envs" in capsys.readouterr().err


def test_evaluate_runs_on_the_stepper_it_is_given_and_says_so(tmp_path, coarse_scene, capsys):
    """--stepper sets the environment's stepper for every episode; the report names it in the environment and
    in the ``sim run`` command that reproduces the draws."""
    out = tmp_path / "eval"
    assert main(["evaluate", "--scene", coarse_scene, "--agents", "case_c", "--episodes", "1", "--stepper",
                 "verlet", "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "stepper=verlet" in report and "--stepper verlet --replicas 1" in report


def test_ctrl_c_stops_an_evaluation_at_once_with_one_line(tmp_path):
    """Ctrl-C twice during `agents evaluate`: exit 130 within 5 s, one line saying what was kept, no worker left,
    and no empty folder left behind."""
    out = tmp_path / "ev"
    end = interrupt(["agents", "evaluate", "--agents", "case_c,case_a", "--episodes", "8", "--out", str(out)],
                    (b" 1/8 ", b" 2/8 ", b" 3/8 "))
    assert end.seconds < 5.0 and end.rc == 130 and end.left == []
    assert b"interrupted: no report written" in end.err and b"Traceback" not in end.err, end.err[-800:]
    assert not out.exists()


@pytest.mark.parametrize("cmd", ["optimize", "train"])
def test_reference_model_puts_the_scenes_reference_fields_into_the_environment(cmd, tmp_path, coarse_scene,
                                                                               monkeypatch, capsys):
    """--reference-model gives the search and the trainer the reference fields of --scene (rigid hub contact,
    hinge dashpots), as the learning benchmark's environment has them; without it the scene is as it is."""
    from types import SimpleNamespace

    import agents.optimize
    import agents.sb3
    from sim.config.scene import load_scene
    from sim.reports.convergence import reference_fields_of

    seen = []

    def searched(kw, *args, **kwargs):
        seen.append(kw)
        return SimpleNamespace(text=lambda: "", schedule=SimpleNamespace(releases=()))

    def trained(kw, *args, **kwargs):
        seen.append(kw)
        return tmp_path

    monkeypatch.setattr(agents.optimize, "optimize", searched)
    monkeypatch.setattr(agents.sb3, "train", trained)
    want = reference_fields_of(load_scene(coarse_scene))
    assert want["hub.contact_model"] == "rigid"
    for flag in (["--reference-model"], []):
        assert main([cmd, "--scene", coarse_scene, *flag, "--out", str(tmp_path / cmd)]) == 0
    capsys.readouterr()
    assert seen[0]["scene_overrides"] == want and "scene_overrides" not in seen[1]
