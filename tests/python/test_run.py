"""`amca.run` against the CLI's run.csv and summary.json, bit for bit."""

import csv
import json
import math
import subprocess
import threading

import numpy as np
import pytest

import amca


def cli_run(cli, root, tmp_path, scenario, *sets, extra=()):
    """Runs `amca run` into tmp_path (`extra`: further arguments); returns (exit code,
    header, columns, summary)."""
    args = [str(cli), "run", str(scenario), "--out", str(tmp_path), *extra]
    for s in sets:
        args += ["--set", s]
    proc = subprocess.run(args, cwd=root, capture_output=True, text=True, timeout=600)
    with open(tmp_path / "run.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    # float() of the CLI's shortest round-trip text is the exact f64 it wrote.
    # An empty cell (a column the run does not have) is NaN, as in Python's Run.
    num = lambda x: float(x) if x != "" else float("nan")
    cols = {name: np.array([num(r[i]) for r in body]) for i, name in enumerate(header)}
    with open(tmp_path / "summary.json") as f:
        summary = json.load(f)
    return proc.returncode, header, cols, summary


def assert_same_run(run, header, cols, summary):
    assert run.columns == header
    for name in header:
        a, b = run[name], cols[name]
        assert a.dtype == np.float64 and a.shape == b.shape, name
        # Bit for bit: equal as integers of the same 64 bits (NaN-safe, -0.0-strict).
        assert np.array_equal(a.view(np.int64), b.view(np.int64)), name
    strip = lambda s: {k: v for k, v in s.items() if k != "wall_time"}
    assert strip(run.summary) == strip(summary)


def test_paper_run_equals_the_cli_bit_for_bit(cli, root, tmp_path):
    code, header, cols, summary = cli_run(cli, root, tmp_path, root / "scenarios/paper.toml")
    assert code == 0
    run = amca.run(root / "scenarios/paper.toml")
    assert run.ok and run.error is None
    assert len(run) == 10_000
    assert_same_run(run, header, cols, summary)


def test_overrides_as_dict_list_and_cli_agree(cli, root, tmp_path):
    sets = ["controller.mode=voltage", "record.decimation=7", "noise.pixel_sigma=0.5", "seed=4"]
    code, header, cols, summary = cli_run(cli, root, tmp_path, root / "scenarios/paper.toml", *sets)
    assert code == 0
    assert header.count("theta11") == 1  # voltage mode: 11 parameters
    by_dict = amca.run(
        str(root / "scenarios/paper.toml"),
        {"controller.mode": "voltage", "record.decimation": 7, "noise.pixel_sigma": 0.5, "seed": 4},
    )
    by_list = amca.run(root / "scenarios/paper.toml", sets)
    assert_same_run(by_dict, header, cols, summary)
    assert_same_run(by_list, header, cols, summary)


def test_toml_text_and_dict_scenarios_equal_the_file(root):
    text = (root / "scenarios/paper.toml").read_text()
    from_file = amca.run(root / "scenarios/paper.toml")
    from_text = amca.run(text)
    from_dict = amca.run(amca.check(root / "scenarios/paper.toml"))
    default = amca.run()  # the paper scenario is the default one
    for other in (from_text, from_dict, default):
        for name in from_file.columns:
            assert np.array_equal(from_file[name], other[name]), name


def test_a_diverged_run_keeps_its_partial_record_like_the_cli(cli, root, tmp_path):
    sets = [
        "gains.gamma=1e7",
        "gains.k_p=[1e-3, 1e-3]",
        "amplifier.v_max=1e9",
        "robot.d1=0",
        "robot.d2=0",
    ]
    code, header, cols, summary = cli_run(cli, root, tmp_path, root / "scenarios/paper.toml", *sets)
    assert code == 1
    run = amca.run(root / "scenarios/paper.toml", sets)
    assert not run.ok
    assert run.summary["status"] == "failed"
    assert run.summary["failure_cause"] == "joint-speed"
    assert run.summary["failure"] and run.error
    assert 0 < len(run) == run.summary["steps"] < 10_000
    assert_same_run(run, header, cols, summary)


def test_run_columns_are_read_only_numpy_arrays():
    run = amca.run("", {"task.duration": 0.5})
    assert len(run) == 500
    t = run["t"]
    assert isinstance(t, np.ndarray) and t.ndim == 1 and not t.flags.writeable
    assert t[1] == 0.001 and "t" in run and list(run) == run.columns
    with pytest.raises(KeyError, match="not a column"):
        run["nope"]
    with pytest.raises(ValueError):
        t[0] = 1.0


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    run = amca.run("", {"task.duration": 0.1})
    df = run.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == run.columns


def test_runs_in_threads_give_identical_results():
    # The GIL is released during the simulation; concurrent runs must not interfere.
    results = [None] * 4

    def work(i):
        results[i] = amca.run("", {"task.duration": 2.0, "noise.pixel_sigma": 0.3, "seed": 9})

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for r in results[1:]:
        assert np.array_equal(r["e1"], results[0]["e1"])
        assert math.isfinite(r.summary["rms_error"])


def test_the_image_pipeline_from_python_is_the_cli_run(cli, root, tmp_path):
    """`camera.pipeline = "image"`: rendered frames, tracked, bit for bit the CLI's run."""
    scenario = root / "scenarios" / "paper-image.toml"
    sets = {"task.duration": 1.0}
    code, header, cols, summary = cli_run(cli, root, tmp_path, scenario, "task.duration=1.0")
    assert code == 0
    run = amca.run(scenario, sets)
    assert_same_run(run, header, cols, summary)
    # the measured feature is the tracker's, not the exact projection
    frames = run["frame"] == 1
    assert np.any(run["y1"][frames] != run["yt1"][frames])
    assert np.max(np.abs(run["y1"][frames] - run["yt1"][frames])) < 0.5


def test_a_lost_target_is_a_failed_run_with_its_cause(root):
    run = amca.run(root / "scenarios" / "paper-image.toml", {"image.area_tolerance": 0.0})
    assert run.summary["status"] != "ok"
    assert run.summary["failure_cause"] == "target-lost"
    assert len(run["t"]) > 0


def test_the_verdict_is_the_cli_one_and_the_repr_shows_it(cli, root, tmp_path):
    # The README's broken example (100 Hz camera, K_p = 9) fails on saturation and chatter.
    sets = ["camera.frame_rate=100", "gains.k_p=[9,9]"]
    code, header, cols, summary = cli_run(cli, root, tmp_path, root / "scenarios/paper.toml", *sets)
    assert code == 0
    run = amca.run(root / "scenarios/paper.toml", sets)
    assert run.verdict == summary["verdict"]
    assert run.passed is False and run.ok
    assert run.verdict["failed"] == ["saturation", "chatter"]
    assert "verdict fail (saturation, chatter)" in repr(run)
    checks = {c["criterion"]: c for c in run.verdict["checks"]}
    assert checks["chatter"]["measured"] > checks["chatter"]["threshold"]
    assert checks["chatter"]["holds"] is False and checks["reached"]["holds"] is True
    paper = amca.run(root / "scenarios/paper.toml")
    assert paper.passed and "verdict pass" in repr(paper)


def test_the_lyapunov_column(cli, root, tmp_path):
    run = amca.run(root / "scenarios/paper.toml")
    v = run["lyapunov"]
    assert np.all(np.isfinite(v)) and v[-1] < v[0]
    code, header, cols, summary = cli_run(cli, root, tmp_path, root / "scenarios/paper.toml")
    assert header[-1] == "lyapunov"
    assert np.array_equal(v.view(np.int64), cols["lyapunov"].view(np.int64))
    # No such V in voltage mode: empty in run.csv, NaN here.
    volt = amca.run(root / "scenarios/paper.toml", {"controller.mode": "voltage", "task.duration": 0.5})
    assert np.all(np.isnan(volt["lyapunov"]))


def test_a_run_too_large_for_memory_is_refused_before_it_allocates():
    # 1e6 s at 1 kHz: 1e9 rows; refused at once, with the decimation that fits.
    with pytest.raises(ValueError, match="record.decimation="):
        amca.run(None, {"task.duration": 1e6})


def test_overrides_nested_beyond_a_files_depth_are_an_error_not_a_crash():
    deep = 1.0
    for _ in range(30000):
        deep = [deep]
    with pytest.raises(amca.ScenarioError, match="nested deeper"):
        amca.run(None, {"gains.k_p": deep})
    table = 1.0
    for _ in range(10000):
        table = {"a": table}
    with pytest.raises(amca.ScenarioError, match="nested deeper"):
        amca.run(None, {"gains": table})

    class Endless:
        def tolist(self):
            return Endless()

    with pytest.raises(amca.ScenarioError, match="nested deeper"):
        amca.run(None, {"gains.k_p": Endless()})
