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
