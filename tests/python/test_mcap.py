"""MCAP logs (docs/mcap.md) read back with the `mcap` package from PyPI: `amca run --mcap`
(geometric and image pipeline) and `Run.to_mcap` hold every value of run.csv, bit for bit,
with the message counts per topic that docs/mcap.md documents."""

import base64
import json
import math
import struct
import tomllib

import numpy as np
import pytest
from mcap.reader import make_reader

import amca
from test_run import cli_run

# docs/mcap.md: one message per run.csv row on each of these topics...
ROW_TOPICS = [
    "/joint_states",
    "/tf",
    "/feature",
    "/feature/truth",
    "/desired",
    "/command",
    "/adaptation",
]
# ...and the run.csv fields each `amca.*` topic carries (besides `t`).
FIELDS = {
    "/feature": ["y", "frame"],
    "/feature/truth": ["yt"],
    "/desired": ["yd", "e"],
    "/command": ["u", "sat"],
    "/adaptation": ["theta", "lyapunov"],
}


def read_mcap(path):
    """(messages by topic in file order as (message, schema name, JSON), metadata by name,
    the summary section)."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        by_topic = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert channel.message_encoding == "json", channel.topic
            assert schema.encoding == "jsonschema", channel.topic
            assert json.loads(schema.data)["title"] == schema.name
            decoded = json.loads(message.data)
            by_topic.setdefault(channel.topic, []).append((message, schema.name, decoded))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        summary = reader.get_summary()
    return by_topic, metadata, summary


def bits(x):
    return struct.pack("<d", x)


def same(expected, value, what):
    """run.csv's value (NaN: an empty cell) and the log's: bit for bit, or both none."""
    if math.isnan(expected):
        assert value is None, f"{what}: {value!r}, run.csv has no value"
    else:
        assert value is not None, f"{what}: null, run.csv {expected!r}"
        assert bits(float(value)) == bits(expected), f"{what}: {value!r} vs {expected!r}"


def columns_of(header, field):
    """run.csv's columns of `field` (`y` → y1, y2; `theta` → theta1…; `frame` → frame)."""
    if field in header:
        return [field]
    return [h for h in header if h.startswith(field) and h[len(field) :].isdigit()]


def log_time(t):
    """docs/mcap.md: round(t · 10⁹) ns."""
    return math.floor(t * 1e9 + 0.5)


def check_log(path, header, cols, summary, scenario_toml, producer, truth=True):
    """Checks a log against a run's columns (run.csv's, or a Run's) and summary; returns the
    message counts per topic and the messages."""
    by_topic, metadata, stats = read_mcap(path)
    rows = len(cols["t"])
    t = cols["t"]
    counts = {topic: len(ms) for topic, ms in by_topic.items()}

    # Counts, as docs/mcap.md documents them.
    for topic in ROW_TOPICS:
        if topic == "/feature/truth" and not truth:
            assert topic not in counts
            continue
        assert counts[topic] == rows, f"{topic}: one message per run.csv row"
    assert counts["/verdict"] == 1
    assert stats.statistics.message_count == sum(counts.values())
    by_id = {c.id: c.topic for c in stats.channels.values()}
    assert {by_id[k]: n for k, n in stats.statistics.channel_message_counts.items()} == counts

    # Every run.csv column is carried somewhere.
    carried = {"t", "q1", "q2", "qd1", "qd2", "tau1", "tau2"}
    for fields in FIELDS.values():
        for f in fields:
            carried.update(columns_of(header, f))
    assert carried == set(header), set(header) ^ carried

    for topic in ROW_TOPICS:
        for k, (m, schema, v) in enumerate(by_topic.get(topic, [])):
            assert m.log_time == m.publish_time == log_time(t[k]), f"{topic} row {k}"
            if topic in FIELDS:
                assert schema.startswith("amca.")
                names = ["t"] + [c for f in FIELDS[topic] for c in columns_of(header, f)]
                assert sorted(v) == sorted(names), topic
                for name in names:
                    same(cols[name][k], v[name], f"{topic} {name} row {k}")
            elif topic == "/joint_states":
                assert schema == "foxglove.JointStates"
                stamp = v["timestamp"]["sec"] * 1_000_000_000 + v["timestamp"]["nsec"]
                assert stamp == m.log_time
                for i, j in enumerate(v["joints"]):
                    assert j["name"] == f"joint{i + 1}"
                    same(cols[f"q{i + 1}"][k], j["position"], f"q{i + 1} row {k}")
                    same(cols[f"qd{i + 1}"][k], j["velocity"], f"qd{i + 1} row {k}")
                    same(cols[f"tau{i + 1}"][k], j.get("effort"), f"tau{i + 1} row {k}")
            elif topic == "/tf":
                assert schema == "foxglove.FrameTransforms"
                tf = v["transforms"]
                frames = [(f["parent_frame_id"], f["child_frame_id"]) for f in tf]
                assert frames == [("base", "link1"), ("link1", "link2"), ("link2", "target")]
                for f, q in zip(tf, ["q1", "q2"]):
                    half = 0.5 * cols[q][k]
                    assert math.isclose(f["rotation"]["z"], math.sin(half), rel_tol=1e-15)
                    assert math.isclose(f["rotation"]["w"], math.cos(half), rel_tol=1e-15)

    # The verdict: summary.json's, at the last row's time.
    (m, schema, verdict), = by_topic["/verdict"]
    assert schema == "amca.Verdict"
    assert m.log_time == log_time(t[-1])
    assert verdict.pop("t") == pytest.approx(t[-1], abs=1e-9)
    assert verdict == summary["verdict"]

    # The metadata: the resolved scenario, the summary, the writer.
    assert metadata["scenario"]["scenario.toml"] == scenario_toml
    logged = json.loads(metadata["summary"]["summary.json"])
    strip = lambda s: {k: v for k, v in s.items() if k != "wall_time"}
    assert strip(logged) == strip(summary)
    assert metadata["amca"]["producer"] == producer
    assert metadata["amca"]["version"] == amca.__version__
    return counts, by_topic


def test_run_mcap_holds_run_csv(cli, root, tmp_path):
    log = tmp_path / "logs" / "paper.mcap"
    code, header, cols, summary = cli_run(
        cli, root, tmp_path / "run", root / "scenarios/paper.toml", "record.decimation=3",
        extra=["--mcap", str(log)],
    )
    assert code == 0
    resolved = (tmp_path / "run" / "scenario.toml").read_text()
    counts, _ = check_log(log, header, cols, summary, resolved, "amca run")
    assert counts["/feature"] == 3334  # 10 000 steps, every 3rd
    assert "/camera/image" not in counts  # the geometric pipeline has no frames
    assert sorted(counts) == sorted(ROW_TOPICS + ["/verdict"])
    assert [p.name for p in log.parent.iterdir()] == ["paper.mcap"]  # no temporary left


def test_run_mcap_of_the_image_pipeline_holds_every_nth_frame(cli, root, tmp_path):
    log = tmp_path / "image.mcap"
    every = 4
    code, header, cols, summary = cli_run(
        cli, root, tmp_path / "run", root / "scenarios/paper-image.toml", "task.duration=1",
        extra=["--mcap", str(log), "--mcap-every", str(every)],
    )
    assert code == 0
    resolved = (tmp_path / "run" / "scenario.toml").read_text()
    counts, by_topic = check_log(log, header, cols, summary, resolved, "amca run")
    resolved_toml = tomllib.loads(resolved)
    camera = resolved_toml["camera"]
    rate = camera["frame_rate"]
    period = resolved_toml["rates"]["control_period"]
    images = by_topic["/camera/image"]
    assert counts["/camera/image"] == len(images) >= 3
    # docs/mcap.md: frames n = 0, N, 2N, … and the last, at the frame's capture time n / rate.
    frames = []
    for m, schema, v in images:
        assert schema == "foxglove.CompressedImage"
        assert v["format"] == "png" and v["frame_id"] == "camera"
        stamp = v["timestamp"]["sec"] * 1_000_000_000 + v["timestamp"]["nsec"]
        assert stamp == m.log_time == m.publish_time
        # captured at the first control instant at or after n / rate
        t_n = m.log_time * 1e-9
        n = math.floor((t_n + 1e-9) * rate)
        assert n / rate <= t_n + 1e-9 < n / rate + period, "at its capture time"
        assert np.any(np.abs(cols["t"] - t_n) < 1e-9), "at a control instant"
        frames.append(n)
        png = base64.b64decode(v["data"])
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        width, height = struct.unpack(">II", png[16:24])  # IHDR
        assert [width, height] == camera["resolution"]
    assert frames[:-1] == list(range(0, every * (len(frames) - 1), every))
    assert frames[-1] > frames[-2]
    # the last frame is the last one captured within the run
    assert frames[-1] / rate <= cols["t"][-1] < (frames[-1] + 1) / rate + period


def test_run_to_mcap_is_the_cli_log(cli, root, tmp_path):
    sets = {"record.decimation": 7, "controller.mode": "voltage", "task.duration": 4.0}
    run = amca.run(root / "scenarios/paper.toml", sets)
    assert run.ok
    py_log = tmp_path / "py.mcap"
    run.to_mcap(py_log)
    cli_log = tmp_path / "cli.mcap"
    code, header, cols, summary = cli_run(
        cli, root, tmp_path / "run", root / "scenarios/paper.toml",
        *[f"{k}={v}" for k, v in sets.items()],
        extra=["--mcap", str(cli_log)],
    )
    assert code == 0
    resolved = (tmp_path / "run" / "scenario.toml").read_text()
    # Run.to_mcap holds the Run's values (its columns are run.csv's) ...
    counts, py = check_log(
        py_log, run.columns, run.to_dict(), run.summary, resolved, "amca.Run.to_mcap"
    )
    assert "theta11" in run.columns and counts["/feature"] == len(run)
    # ... and is, message for message, the CLI's log.
    _, from_cli = check_log(cli_log, header, cols, summary, resolved, "amca run")
    assert py.keys() == from_cli.keys()
    for topic in py:
        assert [m.data for m, _, _ in py[topic]] == [m.data for m, _, _ in from_cli[topic]], topic


def test_to_mcap_errors(tmp_path):
    run = amca.run("", {"task.duration": 0.05})
    missing = tmp_path / "no" / "such" / "folder" / "x.mcap"
    with pytest.raises(OSError, match="x.mcap"):
        run.to_mcap(missing)
    assert not (tmp_path / "no").exists()
    (tmp_path / "taken.mcap").mkdir()
    with pytest.raises(OSError, match="taken.mcap"):
        run.to_mcap(tmp_path / "taken.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.mcap"], "no temporary left"
    bare = amca.Run(run.columns, [run[c] for c in run.columns], run.summary, None)
    with pytest.raises(ValueError, match="no resolved scenario"):
        bare.to_mcap(tmp_path / "bare.mcap")
    nan_t = amca.Run(
        run.columns,
        [np.full(len(run), np.nan) if c == "t" else run[c] for c in run.columns],
        run.summary,
        None,
        run._scenario,
    )
    with pytest.raises(OSError, match="log time"):
        nan_t.to_mcap(tmp_path / "nan.mcap")
    assert not (tmp_path / "nan.mcap").exists()
