//! `amca scenario --from-urdf`: examples/urdf/planar_arm.urdf imported, checked, tuned and
//! run; every malformed chain exits 2 with what is wrong and where.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn amca(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_amca"))
        .args(args)
        .output()
        .unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// `amca scenario --from-urdf URDF --joints JOINTS EXTRA...`.
fn import(urdf: &Path, joints: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "scenario",
        "--from-urdf",
        urdf.to_str().unwrap(),
        "--joints",
        joints,
    ];
    args.extend(extra);
    amca(&args)
}

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/urdf/planar_arm.urdf")
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-urdf-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_example_arm_imports_checks_tunes_and_runs() {
    let dir = tmp("example");
    let scenario = dir.join("arm.toml");
    let urdf = example();
    let o = import(
        &urdf,
        "shoulder,elbow",
        &[
            "--lock",
            "wrist=0.3",
            "--out",
            scenario.to_str().unwrap(),
            "--json",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(json["model"], "two-link-general");
    assert_eq!(json["q_sign"], serde_json::json!([1.0, 1.0]));
    assert_eq!(json["q_offset"].as_array().unwrap().len(), 2);
    assert_eq!(json["tip"], "tool");
    assert_eq!(
        json["bodies"][1],
        serde_json::json!(["forearm", "hand", "tool"])
    );
    // The locked wrist at 0.3 rad turns the hand and tool: link 2 ends off the forearm's
    // axis, so q_offset[1] is not 0.
    assert!(json["q_offset"][1].as_f64().unwrap().abs() > 1e-3, "{json}");
    let written = std::fs::read_to_string(&scenario).unwrap();
    assert!(
        written.starts_with("# Imported from URDF robot 'planar_arm'"),
        "{written}"
    );
    assert!(
        written.contains("model = \"two-link-general\""),
        "{written}"
    );
    let check = amca(&["check", scenario.to_str().unwrap()]);
    assert_eq!(check.status.code(), Some(0), "{}", text(&check.stderr));
    // The model of the imported arm has spec 7's eleven parameters.
    let m = amca(&[
        "model",
        "--q",
        "0.4,0.9",
        "--qd",
        "0,0",
        "--scenario",
        scenario.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(m.status.code(), Some(0), "{}", text(&m.stderr));
    let m: serde_json::Value = serde_json::from_slice(&m.stdout).unwrap();
    assert_eq!(m["theta"].as_array().unwrap().len(), 11);
    let tuned = dir.join("tuned.toml");
    let t = amca(&[
        "tune",
        scenario.to_str().unwrap(),
        "--out",
        tuned.to_str().unwrap(),
    ]);
    assert_eq!(t.status.code(), Some(0), "{}", text(&t.stderr));
    let run = dir.join("run");
    let r = amca(&[
        "run",
        tuned.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--strict",
    ]);
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}{}",
        text(&r.stdout),
        text(&r.stderr)
    );
}

/// The example URDF with `from` replaced by `to`, imported with `extra` arguments.
fn import_edited(name: &str, from: &str, to: &str, extra: &[&str]) -> Output {
    let original = std::fs::read_to_string(example()).unwrap();
    assert!(original.contains(from), "{from}");
    let dir = tmp(name);
    let path = dir.join("arm.urdf");
    std::fs::write(&path, original.replace(from, to)).unwrap();
    import(&path, "shoulder,elbow", extra)
}

fn refused(o: &Output, what: &str) {
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("arm.urdf") && err.contains(what), "{err}");
}

#[test]
fn a_prismatic_joint_exits_2() {
    let o = import_edited(
        "prismatic",
        r#"<joint name="elbow" type="revolute">"#,
        r#"<joint name="elbow" type="prismatic">"#,
        &[],
    );
    refused(&o, "joint 'elbow' is prismatic");
}

#[test]
fn axes_that_are_not_parallel_exit_2() {
    let o = import_edited(
        "tilted",
        r#"<origin xyz="0.25 0 0" rpy="0 0 0"/>"#,
        r#"<origin xyz="0.25 0 0" rpy="0.01 0 0"/>"#,
        &[],
    );
    refused(
        &o,
        "the axes of joints 'shoulder' and 'elbow' are not parallel",
    );
}

#[test]
fn gravity_along_the_axes_exits_2() {
    let o = import_edited("gravity", "", "", &["--gravity", "0,-9.81,0"]);
    refused(&o, "along the joints' axes");
}

#[test]
fn a_missing_inertial_exits_2() {
    // The forearm, hand and tool without mass: the elbow moves none.
    let original = std::fs::read_to_string(example()).unwrap();
    let start = original.find(r#"<link name="forearm">"#).unwrap();
    let end = original.find(r#"<link name="tool"/>"#).unwrap();
    let edited = format!(
        "{}<link name=\"forearm\"/>\n  <link name=\"hand\"/>\n  {}",
        &original[..start],
        &original[end..]
    );
    let dir = tmp("inertial");
    let path = dir.join("arm.urdf");
    std::fs::write(&path, edited).unwrap();
    let o = import(&path, "shoulder,elbow", &[]);
    refused(&o, "joint 'elbow' moves no mass");
}

#[test]
fn a_chain_that_does_not_exist_exits_2() {
    let o = import_edited("chain", "", "", &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let urdf = example();
    let o = import(&urdf, "elbow,shoulder", &[]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no chain from joint 'elbow' to joint 'shoulder'"),
        "{err}"
    );
    let o = import(&urdf, "hip,knee", &["--lock", "ankle=1"]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for what in ["no joint 'hip'", "no joint 'knee'", "--lock ankle"] {
        assert!(err.contains(what), "{what}: {err}");
    }
}

#[test]
fn not_a_urdf_and_bad_options_exit_2() {
    let dir = tmp("garbage");
    let path = dir.join("arm.urdf");
    std::fs::write(&path, "<robot name=\"x\"><link").unwrap();
    let o = import(&path, "a,b", &[]);
    refused(&o, "not a URDF");
    let urdf = example();
    let o = amca(&["scenario", "--from-urdf", urdf.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("--joints"), "{}", text(&o.stderr));
    let o = amca(&["scenario", "--joints", "a,b"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    // Without --from-urdf it is the default scenario, as before.
    let o = amca(&["scenario"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(text(&o.stdout).starts_with("# The reference experiment"));
}
