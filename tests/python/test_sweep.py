"""`amca.sweep` against the CLI's runs.csv."""

import csv
import math
import subprocess

import pytest

import amca

SWEEP = """
base = "{base}"
set = ["task.duration=1", "gains.k_p=[1e-3, 1e-3]", "amplifier.v_max=1e9", "robot.d1=0", "robot.d2=0"]

[[variant]]
name = "amca"
set = []

[[variant]]
name = "fixed"
set = ["controller.kind=fixed"]

[[vary]]
path = "gains.gamma"
values = [30.0, 1e7]
"""


def same(a, b_text):
    """A typed amca.sweep value against the runs.csv text of the same cell."""
    if isinstance(a, bool):
        return str(a).lower() == b_text
    if isinstance(a, float) and math.isnan(a):
        return b_text == ""
    if isinstance(a, (int, float)):
        return a == float(b_text)
    if a is None:
        return b_text == ""
    return str(a) == b_text


def test_sweep_rows_equal_the_cli_runs_csv(cli, root, tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP.format(base=(root / "scenarios/paper.toml").as_posix()))
    out = tmp_path / "out"
    subprocess.run(
        [str(cli), "sweep", str(path), "--out", str(out), "--jobs", "2"],
        check=True, capture_output=True, timeout=600,
    )
    with open(out / "runs.csv", newline="") as f:
        expected = list(csv.DictReader(f))
    rows = amca.sweep(path, jobs=1, as_frame=False)
    assert len(rows) == len(expected) == 4
    # Variants outer, axis inner: (amca, 30), (amca, 1e7), (fixed, 30), (fixed, 1e7).
    assert [r["variant"] for r in rows] == ["amca", "amca", "fixed", "fixed"]
    assert [r["status"] for r in rows] == ["ok", "failed", "ok", "ok"]
    for got, want in zip(rows, expected):
        assert list(got) == list(want)
        for k in want:
            assert same(got[k], want[k]), (k, got[k], want[k])
    assert rows[1]["failure_cause"] == "joint-speed"
    assert rows[0]["failure_cause"] is None and rows[0]["claims_hold"] in (True, False)


def test_sweep_as_a_data_frame(root, tmp_path):
    pd = pytest.importorskip("pandas")
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP.format(base=(root / "scenarios/paper.toml").as_posix()))
    df = amca.sweep(path)
    assert isinstance(df, pd.DataFrame) and len(df) == 4


def test_a_bad_sweep_is_a_scenario_error(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[[vary]]\npath = "gains.gamma"\nvalues = [-1.0]\nbogus = 2\n')
    with pytest.raises(amca.ScenarioError):
        amca.sweep(path)


ARRAY_AND_INVALID = """
base = "{base}"
seed = 3
samples = 4
set = ["task.duration=0.5", "task.t_f=0.4"]

[[vary]]
path = "gains.k_p"
values = [3, [5, 8]]

[[vary]]
path = "noise.pixel_sigma"
normal = [0.0, 0.5]
"""


def test_rows_equal_runs_csv_by_name_with_an_array_path_and_invalid_runs(cli, root, tmp_path):
    # An array path has one runs.csv column per element; a negative draw of pixel_sigma
    # makes an invalid run (seed 3: runs 2, 5, 6 and 7). Every key is runs.csv's column.
    path = tmp_path / "sweep.toml"
    path.write_text(ARRAY_AND_INVALID.format(base=(root / "scenarios/paper.toml").as_posix()))
    out = tmp_path / "out"
    subprocess.run(
        [str(cli), "sweep", str(path), "--out", str(out), "--jobs", "2"],
        check=True, capture_output=True, timeout=600,
    )
    with open(out / "runs.csv", newline="") as f:
        reader = csv.DictReader(f)
        header = list(reader.fieldnames)
        expected = list(reader)
    rows = amca.sweep(path, jobs=2, as_frame=False)
    assert len(rows) == len(expected) == 8
    assert header[:4] == ["run", "gains.k_p[0]", "gains.k_p[1]", "noise.pixel_sigma"]
    for got, want in zip(rows, expected):
        assert list(got) == header
        for k in header:
            assert same(got[k], want[k]), (got["run"], k, got[k], want[k])
    assert [r["gains.k_p[1]"] for r in rows] == [3] * 4 + [8] * 4
    invalid = [r for r in rows if r["status"] == "invalid"]
    assert [r["run"] for r in invalid] == [2, 5, 6, 7]
    for r in invalid:
        assert "noise.pixel_sigma" in r["failure_cause"]
        assert r["claims_hold"] is False
        assert r["verdict"] == "fail" and r["verdict_failed"] == "invalid"
        assert math.isnan(r["max_e1"]) and math.isnan(r["settling_time"])
    for r in rows:
        if r["status"] != "invalid":
            assert r["verdict"] in ("pass", "fail")
            assert (r["verdict_failed"] is None) == (r["verdict"] == "pass")
