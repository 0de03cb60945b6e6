//! `amca run --mcap` and `amca drive --mcap`, read back with the `mcap` crate: the topics
//! and counts of docs/mcap.md, and every value equal to run.csv's, bit for bit.

use base64::Engine as _;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{amca, scenario, stderr};

fn tmp(name: &str) -> PathBuf {
    common::tmp(&format!("mcap-{name}"))
}

/// run.csv: the header and each row's cells (None: empty).
fn read_csv(dir: &Path) -> (Vec<String>, Vec<Vec<Option<f64>>>) {
    let text = std::fs::read_to_string(dir.join("run.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|c| (!c.is_empty()).then(|| c.parse::<f64>().unwrap()))
                .collect()
        })
        .collect();
    (header, rows)
}

/// The same value: bit for bit, or both "no value" (an empty cell or NaN is JSON null).
fn same(csv: Option<f64>, json: &serde_json::Value, what: &str) {
    match (csv.filter(|x| x.is_finite()), json.as_f64()) {
        (None, None) => assert!(json.is_null(), "{what}: {json}"),
        (Some(a), Some(b)) => assert_eq!(a.to_bits(), b.to_bits(), "{what}: {a} vs {b}"),
        (a, _) => panic!("{what}: run.csv {a:?}, MCAP {json}"),
    }
}

/// What a log holds, checked against its run folder: the message count per topic.
fn check_log(file: &Path, run: &Path) -> BTreeMap<String, usize> {
    let bytes = std::fs::read(file).unwrap();
    let (header, rows) = read_csv(run);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut schemas = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(m.channel.message_encoding, "json");
        assert_eq!(schema.encoding, "jsonschema");
        schemas.insert(topic.clone(), schema.name.clone());
        let k = *counts.get(&topic).unwrap_or(&0);
        *counts.entry(topic.clone()).or_default() += 1;
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        assert_eq!(m.log_time, m.publish_time);
        if topic == "/camera/image" {
            assert_eq!(v["format"], "png");
            assert_eq!(v["frame_id"], "camera");
            let png = base64::engine::general_purpose::STANDARD
                .decode(v["data"].as_str().unwrap())
                .unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "a PNG");
            continue;
        }
        if topic == "/verdict" {
            let summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap())
                    .unwrap();
            let mut verdict = summary["verdict"].clone();
            verdict["t"] = v["t"].clone();
            assert_eq!(v, verdict);
            let last = rows.last().unwrap()[0].unwrap();
            assert_eq!(m.log_time, (last * 1e9).round() as u64);
            continue;
        }
        let row = &rows[k];
        let t = row[0].unwrap();
        assert_eq!(
            m.log_time,
            (t * 1e9).round() as u64,
            "{topic} row {k}: log time"
        );
        let stamp = |s: &serde_json::Value| {
            s["sec"].as_u64().unwrap() * 1_000_000_000 + s["nsec"].as_u64().unwrap()
        };
        match topic.as_str() {
            "/joint_states" => {
                assert_eq!(stamp(&v["timestamp"]), m.log_time);
                for i in 0..2 {
                    let j = &v["joints"][i];
                    assert_eq!(j["name"], format!("joint{}", i + 1));
                    same(row[col(&format!("q{}", i + 1))], &j["position"], "q");
                    same(row[col(&format!("qd{}", i + 1))], &j["velocity"], "qd");
                    same(row[col(&format!("tau{}", i + 1))], &j["effort"], "tau");
                }
            }
            "/tf" => {
                let tf = v["transforms"].as_array().unwrap();
                assert_eq!(tf.len(), 3);
                for (f, q) in tf.iter().zip(["q1", "q2"]) {
                    assert_eq!(stamp(&f["timestamp"]), m.log_time);
                    let half = 0.5 * row[col(q)].unwrap();
                    same(Some(half.sin()), &f["rotation"]["z"], "rotation z");
                    same(Some(half.cos()), &f["rotation"]["w"], "rotation w");
                }
                assert_eq!(tf[2]["child_frame_id"], "target");
            }
            _ => {
                assert!(schema.name.starts_with("amca."), "{topic}");
                let fields = v.as_object().unwrap();
                assert!(
                    fields.len() >= 2 && fields.contains_key("t"),
                    "{topic}: {v}"
                );
                for (name, value) in fields {
                    same(row[col(name)], value, &format!("{topic} {name} row {k}"));
                }
            }
        }
    }
    // Every run.csv column is in the log (`t` in every amca.* message).
    let carried: Vec<&str> = vec![
        "t", "q1", "q2", "qd1", "qd2", "y1", "y2", "yd1", "yd2", "e1", "e2", "u1", "u2", "tau1",
        "tau2", "yt1", "yt2", "sat1", "sat2", "frame", "lyapunov",
    ];
    for c in &header {
        assert!(
            carried.contains(&c.as_str()) || c.starts_with("theta"),
            "{c} not checked"
        );
    }
    // The metadata: the resolved scenario and the summary of the folder.
    let mut metadata = BTreeMap::new();
    for r in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let mcap::records::Record::Metadata(m) = r.unwrap() {
            metadata.insert(m.name.clone(), m.metadata.clone());
        }
    }
    assert_eq!(
        metadata["scenario"]["scenario.toml"],
        std::fs::read_to_string(run.join("scenario.toml")).unwrap()
    );
    let summary: serde_json::Value =
        serde_json::from_str(&metadata["summary"]["summary.json"]).unwrap();
    let folder: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["verdict"], folder["verdict"]);
    assert_eq!(summary["final_abs_error"], folder["final_abs_error"]);
    assert!(metadata["amca"]["log_time"].contains("ns"));
    // The summary section agrees with what was read.
    let stats = mcap::Summary::read(&bytes).unwrap().unwrap().stats.unwrap();
    assert_eq!(
        stats.message_count,
        counts.values().sum::<usize>() as u64,
        "{counts:?}"
    );
    for (topic, schema) in [
        ("/joint_states", "foxglove.JointStates"),
        ("/tf", "foxglove.FrameTransforms"),
        ("/feature", "amca.Feature"),
        ("/verdict", "amca.Verdict"),
    ] {
        assert_eq!(schemas[topic], schema);
    }
    for topic in [
        "/joint_states",
        "/tf",
        "/feature",
        "/desired",
        "/command",
        "/adaptation",
    ] {
        assert_eq!(counts[topic], rows.len(), "{topic}: one message per row");
    }
    assert_eq!(counts["/verdict"], 1);
    counts
}

/// `amca run --out RUN scenarios/NAME ARGS…` (`args`: NAME, then ARGS).
fn amca_run(run: &Path, args: &[&str]) -> Output {
    let name = scenario(args[0]);
    let mut all = vec!["run", "--out", run.to_str().unwrap(), &name];
    all.extend_from_slice(&args[1..]);
    amca(&all)
}

/// [`amca_run`] for 0.1 s: (exit code, stderr).
fn short_run(run: &Path, args: &[&str]) -> (Option<i32>, String) {
    let mut all = args.to_vec();
    all.extend_from_slice(&["--set", "task.duration=0.1"]);
    let o = amca_run(run, &all);
    (o.status.code(), stderr(&o))
}

#[test]
fn run_mcap_holds_run_csv_bit_for_bit() {
    let d = tmp("paper");
    let file = d.join("logs/paper.mcap");
    let run = d.join("run");
    let mcap = file.to_str().unwrap();
    let o = amca_run(
        &run,
        &["paper.toml", "--mcap", mcap, "--set", "record.decimation=3"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let counts = check_log(&file, &run);
    assert_eq!(counts["/feature/truth"], counts["/feature"]);
    assert!(
        !counts.contains_key("/camera/image"),
        "no frames without the image pipeline"
    );
    assert_eq!(counts["/feature"], 3334, "10 000 steps, every 3rd");
    assert_eq!(counts.len(), 8, "{counts:?}");
    // No temporary is left beside it.
    let names: Vec<_> = std::fs::read_dir(d.join("logs"))
        .unwrap()
        .flatten()
        .collect();
    assert_eq!(names.len(), 1);
}

#[test]
fn run_mcap_of_the_image_pipeline_holds_every_nth_frame() {
    let d = tmp("image");
    let file = d.join("image.mcap");
    let run = d.join("run");
    let mcap = file.to_str().unwrap();
    let o = amca_run(
        &run,
        &[
            "paper-image.toml",
            "--mcap",
            mcap,
            "--mcap-every",
            "4",
            "--set",
            "task.duration=1",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let counts = check_log(&file, &run);
    // 33 Hz for 1 s: frames 0…33 captured (the first at t = 0); kept 0, 4, …, 32 and the last.
    let (header, rows) = read_csv(&run);
    let dt = rows[1][0].unwrap() - rows[0][0].unwrap();
    let duration = rows.last().unwrap()[0].unwrap() + dt;
    let captured = (duration * 33.0).round() as usize;
    let kept = counts["/camera/image"];
    assert!(
        (captured.div_ceil(4)..=captured.div_ceil(4) + 1).contains(&kept),
        "{kept} frames kept of {captured} captured ({} columns)",
        header.len()
    );
}

#[test]
fn a_bad_mcap_path_is_refused_before_the_run_and_leaves_no_file() {
    let d = tmp("bad");
    let paper = "paper.toml";
    let path = |name: &str| d.join(name).to_str().unwrap().to_string();
    std::fs::create_dir_all(d.join("taken.mcap")).unwrap();
    std::fs::write(d.join("file"), "").unwrap();
    let run = d.join("run");
    for (mcap, code, says) in [
        // a folder at the name, a file where its folder should be: the output (exit 4)
        (path("taken.mcap"), 4, "taken.mcap is a folder"),
        (path("file/x.mcap"), 4, "cannot create the folder"),
        // a file of the run's own folder: bad input (exit 2)
        (path("run/run.csv"), 2, "the run's folder writes that file"),
        (
            path("run/complete.json"),
            2,
            "the run's folder writes that file",
        ),
    ] {
        let (got, err) = short_run(&run, &[paper, "--mcap", &mcap]);
        assert_eq!(got, Some(code), "{mcap}: {err}");
        assert!(err.contains(&format!("--mcap {mcap}")), "{mcap}: {err}");
        assert!(err.contains(says), "{mcap}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!run.exists(), "{mcap}: refused before the run");
    }
    // --mcap-every without --mcap, or 0: bad input (exit 2)
    let image = "paper-image.toml";
    let (got, err) = short_run(&run, &[image, "--mcap-every", "3"]);
    assert_eq!(got, Some(2), "{err}");
    assert!(err.contains("--mcap <FILE>"), "{err}");
    let (got, err) = short_run(
        &run,
        &[image, "--mcap", &path("x.mcap"), "--mcap-every", "0"],
    );
    assert_eq!(got, Some(2), "{err}");
    assert!(err.contains("--mcap-every 0"), "{err}");
    assert!(!d.join("x.mcap").exists() && !run.exists());
    // A missing folder is created, as --out's is; only the log is left in it.
    let (got, err) = short_run(&run, &[paper, "--mcap", &path("new/folder/x.mcap")]);
    assert_eq!(got, Some(0), "{err}");
    let names: Vec<_> = std::fs::read_dir(d.join("new/folder"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["x.mcap"]);
    let mut entries: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    entries.sort();
    assert_eq!(
        entries,
        ["file", "new", "run", "taken.mcap"],
        "no temporary left"
    );
}

#[test]
fn drive_mcap_holds_the_robot_record_without_truth() {
    let addr = {
        let s = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        s.local_addr().unwrap().to_string()
    };
    let _robot = common::virtual_robot(&[
        &scenario("paper.toml"),
        "--listen",
        &addr,
        "--idle-timeout",
        "3",
        "--set",
        "runtime.robot_timeout_periods=100",
    ]);
    let d = tmp("drive");
    let file = d.join("robot.mcap");
    let run = d.join("run");
    let o = amca(&[
        "drive",
        &scenario("paper.toml"),
        "--robot",
        &addr,
        "--duration",
        "0.5",
        "--set",
        "runtime.hardware_timeout_periods=50",
        "--out",
        run.to_str().unwrap(),
        "--mcap",
        file.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let counts = check_log(&file, &run);
    assert!(!counts.contains_key("/feature/truth"), "{counts:?}");
    assert_eq!(counts.len(), 7, "{counts:?}");
}
