"""``python -m sim run`` writes the history, the summary and the figures."""

import csv
import json
import os
import signal
from pathlib import Path

import pytest

from sim.cli import main
from tests.interrupt import interrupt


def test_run_writes_files(tmp_path):
    out = tmp_path / "run"
    rc = main(["run", "booms_rotatable_hub", "--schedule", "0:0.2,0.1:0.2", "--t-end", "0.2", "--particles",
               "12", "--out", str(out), "--quiet"])
    assert rc == 0
    header = next(csv.reader((out / "history.csv").open()))
    assert header[:3] == ["t", "hub_angle", "hub_rate"]
    assert {f"tip_x_{i}" for i in range(6)} | {f"tip_radius_{i}" for i in range(6)} <= set(header)
    summary = json.loads((out / "summary.json").read_text())
    for key in ("scene", "schedule", "stepper", "dt", "steps", "wall_time_s", "energy_error",
                "angular_momentum_error"):
        assert key in summary
    assert [r["particles"] for r in summary["schedule"]] == [3, 2]  # l0 = 75.1 mm: 2.66 -> 3, 5.33 -> 5
    for fig in ("tip_radius.png", "hub.png"):
        assert (out / fig).stat().st_size > 1000


def test_bad_input_exit_code(tmp_path, capsys):
    assert main(["run", "booms_fixed_hub", "--schedule", "1:0.1,0.5:0.1", "--out", str(tmp_path)]) == 2
    assert "schedule.releases[1].time" in capsys.readouterr().err
    assert main(["run", "booms_fixed_hub", "--batched", "--out", str(tmp_path / "b")]) == 2
    assert "--batched" in capsys.readouterr().err


def test_schedule_file_is_evaluated(tmp_path):
    sched = tmp_path / "mine.toml"
    sched.write_text('name = "mine"\nreleases = [[0.0, 0.3], [0.5, 0.526]]\n')
    out = tmp_path / "run"
    assert main(["run", "booms_rotatable_hub", "--schedule", str(sched), "--t-end", "0.8", "--out", str(out),
                 "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [r["time"] for r in summary["schedule"]] == [0.0, 0.5]
    peaks = summary["peak_hub_rate_per_step_rad_s"]
    assert len(peaks) == 2 and all(p > 0 for p in peaks)


def test_bundled_example_schedule_file_parses():
    from pathlib import Path

    import sim

    s = sim.parse_schedule(Path(__file__).parents[2] / "examples" / "schedule_even.toml")
    assert s.name == "even_thirds" and len(s.releases) == 3
    s.validate(0.826, 0.826 / 31)


def test_membrane_run_with_animation(tmp_path):
    """The membrane scene through the CLI: summary with the membrane's numbers, snapshots, and a GIF."""
    from PIL import Image

    out = tmp_path / "mem"
    assert main(["run", "membrane_fixed_hub", "--t-end", "0.06", "--animate", "--speed", "0.1", "--out", str(out),
                 "--quiet", "--set", "run.snapshot_times=[0.0, 0.05]"]) == 0
    info = json.loads((out / "summary.json").read_text())["membrane"]
    assert (info["particles"], info["springs"], info["triangles"]) == (1386, 4020, 2634)
    assert info["free_nodes"] > 0  # the first release freed the outer wraps
    with Image.open(out / "deployment.gif") as gif:
        assert gif.n_frames >= 10  # 0.06 s at 0.1 simulated s per GIF second, 20 frames/s
    assert (out / "snapshots.png").stat().st_size > 1000


def test_a_step_longer_than_the_sample_interval_is_refused_not_looped(tmp_path, capsys):
    """A requested dt of 0.1 s with 1 ms samples used to round every chunk to zero steps and loop forever;
    dt 1.0 s wrote a zero-step result. Both are refused naming run.dt and the sample interval."""
    for dt, t_end in (("0.1", "4.0"), ("1.0", "0.05")):
        rc = main(["run", "booms_rotatable_hub", "--particles", "8", "--set", f"run.dt={dt}", "--t-end", t_end,
                   "--out", str(tmp_path), "--quiet"])
        err = capsys.readouterr().err
        assert rc == 2 and "run.dt" in err and "sample_dt" in err


def test_set_values_are_toml_and_typed(tmp_path, capsys):
    """`--set hub.contact=False` (Python spelling) and `booms.ei_law=nope` are one-line errors naming the
    field; TOML values (`false`, lists, strings) are taken as such."""
    from sim.cli import parse_value

    assert parse_value("false") is False and parse_value("[0, 0, -9.81]") == [0, 0, -9.81]
    assert parse_value('"paper"') == "paper" and parse_value("paper") == "paper" and parse_value("2e-3") == 2e-3
    for item, field in (("hub.contact=False", "hub.contact"), ("booms.ei_law=nope", "booms.ei_law"),
                        ("hub.rotatable=1", "hub.rotatable")):
        assert main(["run", "booms_rotatable_hub", "--set", item, "--out", str(tmp_path), "--quiet"]) == 2
        assert field in capsys.readouterr().err


def test_run_folders_never_mix(tmp_path, capsys):
    """A second run into a non-empty --out is refused (naming --out and --force) before any work; --force
    replaces the result files; without --out every run gets a new folder; a file in the way is refused."""
    out = tmp_path / "run"
    args = ["run", "booms_rotatable_hub", "--t-end", "0.02", "--particles", "8", "--quiet"]
    assert main([*args, "--out", str(out)]) == 0
    (out / "notes.txt").write_text("mine")
    assert main([*args, "--out", str(out)]) == 2
    assert "--out" in capsys.readouterr().err
    assert main([*args, "--out", str(out), "--force"]) == 0
    assert (out / "notes.txt").read_text() == "mine" and (out / "summary.json").exists()
    (tmp_path / "afile").write_text("x")
    assert main([*args, "--out", str(tmp_path / "afile")]) == 2



def test_runs_without_out_in_the_same_second_get_their_own_folders(tmp_path, monkeypatch):
    from sim.cliutil import output_dir

    monkeypatch.chdir(tmp_path)
    a, b = output_dir(None, "s"), output_dir(None, "s")
    assert a != b and a.parent == b.parent and a.is_dir() and b.is_dir()


def test_a_failed_run_leaves_the_old_results_and_an_unwritable_out_is_refused_first(tmp_path, capsys):
    """--force replaces the results only when the new run succeeds (a diverged run, exit 3, keeps the old ones);
    an --out below a file is one line and exit 2 before any simulation; result files are readable by others
    (0644 under umask 022), like the figures."""
    out = tmp_path / "run"
    args = ["run", "booms_rotatable_hub", "--t-end", "0.02", "--particles", "8", "--quiet"]
    old = os.umask(0o022)
    try:
        assert main([*args, "--out", str(out)]) == 0
    finally:
        os.umask(old)
    assert (out / "summary.json").stat().st_mode & 0o777 == 0o644
    before = (out / "summary.json").read_text()
    assert main([*args, "--out", str(out), "--force", "--set", "run.cfl=3.5"]) == 3
    assert (out / "summary.json").read_text() == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # the staged folder is gone
    (tmp_path / "afile").write_text("x")
    capsys.readouterr()
    assert main([*args, "--out", str(tmp_path / "afile" / "sub")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and len(err.strip().splitlines()) == 1


def test_two_runs_into_one_folder_never_mix(tmp_path):
    """The second run to finish into a folder another run has filled meanwhile is refused and keeps its files."""
    from sim.cliutil import StagedOutput
    from sim.errors import SceneError

    final = tmp_path / "same"
    first, second = StagedOutput(final, False), StagedOutput(final, False)
    (first.dir / "summary.json").write_text("first")
    (second.dir / "summary.json").write_text("second")
    first.commit()
    with pytest.raises(SceneError, match="another run"):
        second.commit()
    assert (final / "summary.json").read_text() == "first"
    assert (second.dir / "summary.json").read_text() == "second"


def test_ctrl_c_twice_stops_an_ensemble_at_once_and_keeps_its_finished_replicas(tmp_path):
    """Ctrl-C (twice) during an 8-replica ensemble: exit within 5 s with code 130, no worker left behind, and the
    replicas that had finished written (ensemble.csv, summary.json), with one line saying so."""
    out = tmp_path / "ens"
    end = interrupt(["sim", "run", "booms_rotatable_hub", "--replicas", "8", "--t-end", "4", "--out", str(out)],
                    (b" 2/8 ", b" 3/8 ", b" 4/8 "))
    assert end.seconds < 5.0 and end.rc in (130, -signal.SIGINT) and end.left == []
    assert b"interrupted: kept the" in end.err, end.err[-500:]
    rows = (out / "ensemble.csv").read_text().splitlines()[1:]
    assert 2 <= len(rows) < 8 and all(r.endswith(",ok") for r in rows)


def test_ctrl_c_twice_stops_a_batched_ensemble_at_once(tmp_path):
    """The same for --batched (the replicas as threads of one process, advanced together): Ctrl-C twice while
    the batch runs ends it within 5 s, code 130, one line, no thread or process left holding the exit."""
    end = interrupt(["sim", "run", "booms_rotatable_hub", "--replicas", "8", "--t-end", "20", "--batched", "--out",
                     str(tmp_path / "ens")], b" 0/8 ", settle=3.0)
    assert end.seconds < 5.0 and end.rc in (130, -signal.SIGINT) and end.left == []
    assert b"interrupted:" in end.err and b"Traceback" not in end.err, end.err[-800:]


def test_ctrl_c_stops_a_single_run_with_one_line_and_no_folder(tmp_path):
    """Ctrl-C during one run: exit 130 at once, one line (a run's folder is moved into place only when it
    completes, so nothing half-written is left)."""
    out = tmp_path / "one"
    end = interrupt(["sim", "run", "booms_rotatable_hub", "--t-end", "30", "--out", str(out)], b"sim s", times=1,
                    settle=1.0)
    assert end.seconds < 5.0 and end.rc == 130 and end.left == []
    assert b"interrupted: nothing written" in end.err and b"Traceback" not in end.err, end.err[-800:]
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_compare_refuses_a_baseline_it_does_not_compare(capsys):
    rc = main(["compare", "booms_rotatable_hub", "--schedules", "case_c,case_a", "--baseline", "case_b",
               "--replicas", "2", "--quiet"])
    assert rc == 2 and "baseline" in capsys.readouterr().err
    rc = main(["compare", "booms_rotatable_hub", "--schedules", "case_c,case_a,case_c", "--replicas", "2", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "--schedules" in err and "case_c" in err  # a schedule named twice is not compared once


def test_an_ensemble_names_the_files_where_they_end_up(tmp_path, capsys):
    """The run writes into a staged folder and moves it into place: the line that says what it wrote names the
    final folder, not the staged one."""
    out = tmp_path / "ens"
    assert main(["run", "booms_rotatable_hub", "--set", "booms.particles=8", "--replicas", "2", "--t-end", "0.3",
                 "--quiet", "--out", str(out)]) == 0
    wrote = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("wrote ")][0]
    files = [Path(p) for p in wrote[len("wrote "):].split(", ")]
    assert files and all(p.parent == out and p.exists() for p in files), wrote


@pytest.mark.parametrize("flags", [["--fps", "0"], ["--fps", "-5"], ["--speed", "0"], ["--speed", "1e-7"],
                                   ["--speed", "nan"]])
def test_animation_flags_that_cannot_make_a_gif_are_refused_first(tmp_path, capsys, flags):
    rc = main(["run", "booms_rotatable_hub", "--animate", *flags, "--t-end", "0.1", "--quiet",
               "--out", str(tmp_path / "a")])
    err = capsys.readouterr().err
    assert rc == 2 and flags[0] in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "a").exists()
