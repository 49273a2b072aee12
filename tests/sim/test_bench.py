"""The speed benchmark's command writes every table it documents (a quick run: the numbers are not checked,
timings belong to the benchmark, not to tests)."""

import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.bench import QUICK_CASES, main, membrane_parts, speed


def test_quick_speed_run_writes_every_table(tmp_path):
    out = tmp_path / "speed.md"
    rows = speed(out, quick=True)
    text = out.read_text()
    assert text.startswith("# Speed\n\nMeasured on ")
    for heading in ("## Where a membrane step goes", "## Ensembles over worker processes", "## Booms per kernel call"):
        assert heading in text
    assert [(r["case"], r["stepper"]) for r in rows] == [(c[0], c[1]) for c in QUICK_CASES]
    # every ratio is to the verlet row of the same case, so that row reads 1.00x
    verlet_rows = [line for line in text.splitlines() if line.startswith("| booms") and "| verlet |" in line]
    assert len(verlet_rows) == 1 and verlet_rows[0].endswith("| 1.00x |")
    assert len(re.findall(r"^\| (6|12|24) \| \d+ \| [\d.]+x \|$", text, flags=re.M)) == 3


def test_membrane_parts_count_the_springs_of_free_nodes():
    """Released whole, the membrane rides on the hub only where it is fixed to it: nearly every spring is
    active."""
    r = membrane_parts(t_run=0.002, calls=4, rounds=2)
    assert 0.9 * r["springs"] < r["active"] <= r["springs"]
    # the membrane's springs are softer than the boom chords that set the step (bounds 1.8e5 and 2.7e5 rad/s),
    # so a membrane-only step is longer, and two of the shortened two-rate steps fit inside it
    assert r["omega_membrane"] < r["omega"] and r["dt_membrane"] > r["dt"]
    assert 2.0 * r["dt_two_rate"] <= r["dt_membrane"] * (1 + 1e-12) and r["dt_two_rate"] <= r["dt"]


@settings(max_examples=25, deadline=None)
@given(st.one_of(
    st.tuples(st.sampled_from(["bias", "sensitivity", "contact"]), st.just("--replicas"),
              st.integers(max_value=1)),
    st.tuples(st.sampled_from(["sensitivity", "contact"]), st.just("--workers"), st.integers(max_value=0)),
    st.tuples(st.sampled_from(["bias", "contact"]), st.just("--seed"),
              st.one_of(st.integers(max_value=-1), st.integers(min_value=2**63))),
    st.tuples(st.just("sensitivity"), st.just("--pairs"), st.integers(max_value=0))))
def test_out_of_range_counts_stop_before_any_work(case):
    """A count, worker number or seed out of range is exit code 2 before a simulator is built."""
    cmd, flag, value = case
    with pytest.raises(SystemExit) as stop:
        main([cmd, flag, str(value), "--out", "/nonexistent/never-written"])
    assert stop.value.code == 2


@pytest.mark.parametrize("args", [["--against", "/nonexistent/checkout"], ["--against", "sim"],
                                  ["--against", ".", "--rounds", "0"], ["--baseline", "/nonexistent/checkout"],
                                  ["--baseline", "sim"]])
def test_speed_against_refuses_what_is_not_a_checkout(args):
    """--against and --baseline name a checkout of this project (a folder with sim/simulator.py) and --rounds is
    >= 1: else one line and exit code 2 before any timing."""
    with pytest.raises(SystemExit) as stop:
        main(["speed", *args, "--out", "/nonexistent/never-written"])
    assert stop.value.code == 2
