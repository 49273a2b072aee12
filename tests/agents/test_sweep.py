"""Sweeps on a real local Ray instance (loopback, 2 CPUs): results complete and not duplicated when a worker
is killed mid-sweep or the sweep is interrupted and resumed; schedule grids; a tiny Ray Tune run."""

import os
import signal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sim
from agents.sweep import (
    COLUMNS,
    ResultTable,
    configuration_digest,
    grid_schedules,
    schedule_set,
    sweep,
    work_items,
)

ray = pytest.importorskip("ray")
L_BOOM = 0.826
SCHEDULES = "paper;0:0.413,1.0:0.413;0:0.3,0.8:0.3,1.6:0.226"


@settings(max_examples=20, deadline=None)
@given(n1=st.integers(1, 4), n2=st.integers(1, 4), gaps=st.integers(1, 3))
def test_grid_schedules_release_the_whole_boom(n1, n2, gaps):
    scheds = grid_schedules(f"l1=0.1:0.4:{n1},l2=0.05:0.35:{n2},gap=0.3:1.2:{gaps}", L_BOOM)
    assert len({s.name for s in scheds}) == len(scheds)
    for s in scheds:
        times = [t for t, _ in s.releases]
        assert times[0] == 0.0 and np.all(np.diff(times) > 0)
        assert sum(length for _, length in s.releases) == pytest.approx(L_BOOM, abs=1e-12)
        assert min(length for _, length in s.releases) >= 0.01


def test_schedule_set_forms(tmp_path):
    (tmp_path / "a.toml").write_text("releases = [[0.0, 0.4], [1.0, 0.426]]\n")
    many = tmp_path / "many.toml"
    many.write_text('[[schedules]]\nname = "x"\nreleases = [[0.0, 0.826]]\n[[schedules]]\nname = "x"\n'
                    "releases = [[0.0, 0.3], [0.5, 0.526]]\n")
    assert [s.name for s in schedule_set(str(tmp_path / "a.toml"), L_BOOM, L_BOOM / 31)] == ["a"]
    assert [s.name for s in schedule_set(str(many), L_BOOM, L_BOOM / 31)] == ["x", "x~1"]  # keys stay unique
    assert len(schedule_set("paper,case_a,case_c", L_BOOM, L_BOOM / 31)) == 3
    assert len(schedule_set(SCHEDULES, L_BOOM, L_BOOM / 31)) == 3
    with pytest.raises(sim.SceneError, match="schedules"):
        schedule_set("grid:l1=0.1:0.2:2", L_BOOM, L_BOOM / 31)
    with pytest.raises(sim.SceneError):
        schedule_set("0:0.5,1:0.5", L_BOOM, L_BOOM / 31)  # more than the boom


def test_result_table_drops_a_cut_line_and_duplicates(tmp_path):
    path = tmp_path / "results.csv"
    t = ResultTable(path)
    row = {c: "1" for c in COLUMNS} | {"key": "a#0", "status": "ok"}
    t.append([row, row | {"key": "b#0"}])
    assert t.append([row]) == []  # already there
    with path.open("a") as fh:
        fh.write("c#0,c,0,ok,-1.0")  # an interrupted write
    with pytest.warns(UserWarning, match="malformed"):
        again = ResultTable(path)
    assert set(again.rows) == {"a#0", "b#0"}
    assert path.read_text().count("\n") == 3
    assert "c#0,c,0,ok,-1.0" in (tmp_path / "results.quarantine.csv").read_text()


def test_result_table_quarantines_garbage_and_survives_a_deleted_header(tmp_path):
    path = tmp_path / "results.csv"
    t = ResultTable(path)
    row = {c: "1" for c in COLUMNS} | {"key": "a#0", "status": "ok"}
    t.append([row, row | {"key": "b#0", "return": "garbage"}])  # complete-looking, but not a number
    with pytest.warns(UserWarning, match="1 malformed"):
        assert set(ResultTable(path).rows) == {"a#0"}
    path.write_text("\n".join(path.read_text().splitlines()[1:]) + "\n")  # header deleted by hand
    assert set(ResultTable(path).rows) == {"a#0"}
    assert path.read_text().splitlines()[0] == ",".join(COLUMNS)


def test_sweep_refuses_to_resume_another_configuration(tmp_path):
    """Rows are keyed by a hash of everything that determines them: rerunning into the same folder with another
    scene (or randomization, schedules, code) is refused before any work, naming --out."""
    assert configuration_digest("booms_rotatable_hub") != configuration_digest("booms_fixed_hub")
    a = work_items(schedule_set(SCHEDULES, L_BOOM, L_BOOM / 31), 2, configuration_digest("booms_rotatable_hub"))
    b = work_items(schedule_set(SCHEDULES, L_BOOM, L_BOOM / 31), 2, configuration_digest("booms_fixed_hub"))
    assert not {i.key for i in a} & {i.key for i in b}
    t = ResultTable(tmp_path / "results.csv")
    t.append([{c: "1" for c in COLUMNS} | {"key": a[0].key, "status": "ok"}])
    with pytest.raises(sim.SceneError, match="--out"):
        sweep("booms_fixed_hub", SCHEDULES, 2, tmp_path, progress=False)


def _keys(out):
    rows = ResultTable(out / "results.csv").rows
    return rows, [r["key"] for r in rows.values()]


def test_sweep_survives_a_killed_worker(local_ray, tmp_path, coarse_scene):
    """A mechanism, not a number of the physics: the coarse scene."""
    killed = []

    def kill_first_worker(rows):
        if not killed and rows:
            pid = int(rows[0]["worker_pid"])  # that worker now runs the next queued task
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    res = sweep(coarse_scene, SCHEDULES, 2, tmp_path, progress=False, on_rows=kill_first_worker)
    rows, keys = _keys(tmp_path)
    booms = sim.load_scene(coarse_scene).booms
    expected = {it.key for it in work_items(schedule_set(SCHEDULES, L_BOOM, booms.element_length), 2,
                                            configuration_digest(coarse_scene))}
    assert killed and set(keys) == expected and len(keys) == len(expected) == 6
    assert res.evaluated == 6
    assert all(r["status"] == "ok" for r in rows.values())
    assert (tmp_path / "summary.md").exists() and (tmp_path / "results.parquet").exists()
    lines = (tmp_path / "results.csv").read_text().strip().split("\n")
    assert len(lines) == 7  # header + one line per evaluation, none twice


def test_interrupted_sweep_resumes_without_loss_or_repeats(local_ray, tmp_path, coarse_scene):
    """A mechanism, not a number of the physics: the coarse scene."""

    class Stop(Exception):
        pass

    def interrupt(rows):
        raise Stop

    with pytest.raises(Stop):
        sweep(coarse_scene, SCHEDULES, 2, tmp_path, progress=False, on_rows=interrupt)
    first, keys = _keys(tmp_path)
    assert 1 <= len(keys) < 6
    res = sweep(coarse_scene, SCHEDULES, 2, tmp_path, progress=False)
    rows, keys = _keys(tmp_path)
    assert len(keys) == len(set(keys)) == 6 and res.evaluated == 6 - len(first)
    for k, r in first.items():  # finished work was kept, not redone
        assert rows[k] == r
    ref = {r["key"].split("@")[0]: float(r["peak"]) for r in rows.values()}
    assert ref["paper#0"] != ref["paper#1"]  # the draws differ


def test_sweep_joins_a_running_cluster(local_ray, tmp_path):
    """--address joins an existing Ray instance (here the test's own, through its GCS address) instead of
    starting one; the command line path end to end."""
    import subprocess
    import sys

    address = ray.get_runtime_context().gcs_address
    out = subprocess.run([sys.executable, "-m", "agents", "sweep", "--schedules", "case_c", "--replicas", "1",
                          "--address", address, "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    rows, keys = _keys(tmp_path)
    assert [k.split("@")[0] for k in keys] == ["case_c#0"] and rows[keys[0]]["status"] == "ok"
    assert "1 evaluated now" in out.stdout


def test_summary_gives_cis_cvar_and_paired_differences(tmp_path):
    """Two schedules on the same four draws: the summary's mean, CI and CVaR are sim.stats' on the peaks, and the
    difference to the baseline is paired over the draws (a constant offset has a zero-width CI)."""
    from agents.sweep import write_summary
    from sim.stats import cvar, estimate

    base = [20.0, 22.0, 19.0, 25.0]
    rows = []
    for name, peaks in (("case_c", base), ("better", [p - 3.0 for p in base])):
        for d, p in enumerate(peaks):
            rows.append({c: "" for c in COLUMNS} | {"key": f"{name}#{d}@x", "schedule": name, "draw": str(d),
                                                     "status": "ok", "peak": str(p), "return": str(-p)})
    table = ResultTable(tmp_path / "results.csv")
    table.append(rows)
    out = {r["schedule"]: r for r in write_summary(table, tmp_path, "case_c")}
    e = estimate(base)
    assert out["case_c"]["peak_mean"] == pytest.approx(e.mean) and out["case_c"]["peak_lo"] == pytest.approx(e.lo)
    assert out["case_c"]["peak_cvar20"] == pytest.approx(cvar(base))
    assert out["better"]["diff_mean"] == pytest.approx(-3.0)
    assert out["better"]["diff_lo"] == pytest.approx(-3.0) and out["better"]["diff_hi"] == pytest.approx(-3.0)
    assert "-3.00 [-3.00, -3.00]" in (tmp_path / "summary.md").read_text()
