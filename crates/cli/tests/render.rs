//! `amca render` and `camera.pipeline = "image"` end to end: the real binary on the
//! repository's `scenarios/paper-image.toml`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary, run from a folder of this file's own: a render without --out writes
/// runs/<scenario>-<n> there, never in the checkout.
fn amca(args: &[&str]) -> Output {
    let cwd = Path::new(env!("CARGO_TARGET_TMPDIR")).join("amca-render-cwd");
    std::fs::create_dir_all(&cwd).unwrap();
    amca_in(&cwd, args)
}

fn amca_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_amca"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-render-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn scenario(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
        .display()
        .to_string()
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    // Every row has a field per column of the header (frame_tables::FRAMES_CSV).
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{r:?}");
    }
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap()
}

#[test]
fn render_writes_every_frame_the_loop_measured_and_the_tracker_finds_them_again() {
    let dir = tmp("paper");
    let o = amca(&[
        "render",
        &scenario("paper-image.toml"),
        "--frames",
        &s(&dir),
        "--out",
        &s(&dir.join("run")),
        "--set",
        "task.duration=0.5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // 0.5 s at 33 Hz: frames 0 … 16
    let (h, frames) = csv(&dir.join("frames.csv"));
    assert_eq!(
        h,
        ["frame", "t", "file", "u_true", "v_true", "u", "v", "status"]
    );
    assert_eq!(frames.len(), 17);
    for (n, f) in frames.iter().enumerate() {
        assert_eq!(f[0], n.to_string());
        assert_eq!(f[7], "ok");
        assert!(dir.join(&f[2]).is_file(), "{}", f[2]);
    }
    // The run beside them: its received feature at each frame instant is the measured one.
    assert!(dir.join("run/complete.json").is_file());
    let (rh, rows) = csv(&dir.join("run/run.csv"));
    let (fc, y1, y2) = (col(&rh, "frame"), col(&rh, "y1"), col(&rh, "y2"));
    let measured: Vec<(&str, &str)> = rows
        .iter()
        .filter(|r| r[fc] == "1")
        .map(|r| (r[y1].as_str(), r[y2].as_str()))
        .collect();
    assert_eq!(measured.len(), frames.len());
    for (m, f) in measured.iter().zip(&frames) {
        assert_eq!(*m, (f[5].as_str(), f[6].as_str()), "frame {}", f[0]);
    }
    // `amca track` on the PNGs finds the same centroids (it prints 4 decimals): the
    // pixels the loop's tracker read are the pixels written.
    let mut args: Vec<String> = vec!["track".into()];
    args.extend(frames.iter().map(|f| s(&dir.join(&f[2]))));
    args.extend([
        "--seed".into(),
        format!("{},{}", frames[0][3], frames[0][4]),
        "--threshold".into(),
        "125".into(),
        // paper-image.toml's image.halo
        "--halo".into(),
        "1".into(),
    ]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = amca(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    for (line, f) in text.lines().skip(1).zip(&frames) {
        let t: Vec<&str> = line.split(',').collect();
        for (a, b) in [(t[2], &f[5]), (t[3], &f[6])] {
            let (a, b): (f64, f64) = (a.parse().unwrap(), b.parse().unwrap());
            assert!((a - b).abs() <= 5e-5, "frame {}: {a} vs {b}", f[0]);
        }
    }
}

#[test]
fn render_keeps_every_nth_frame_and_the_last() {
    let dir = tmp("every");
    let o = amca(&[
        "render",
        &scenario("paper-image.toml"),
        "--frames",
        &s(&dir),
        "--every",
        "5",
        "--out",
        &s(&tmp("every-run")),
        "--set",
        "task.duration=0.5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, frames) = csv(&dir.join("frames.csv"));
    let kept: Vec<&str> = frames.iter().map(|f| f[0].as_str()).collect();
    assert_eq!(kept, ["0", "5", "10", "15", "16"]);
    // a second render into the same folders (--force) leaves only its own frames
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let o = amca(&[
        "render",
        &scenario("paper-image.toml"),
        "--force",
        "--frames",
        &s(&dir),
        "--every",
        "8",
        "--out",
        &s(&tmp("every-run")),
        "--set",
        "task.duration=0.5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut pngs: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".png"))
        .collect();
    pngs.sort();
    assert_eq!(
        pngs,
        ["frame-000000.png", "frame-000008.png", "frame-000016.png"]
    );
    assert!(dir.join("notes.txt").is_file(), "other files are kept");
}

#[test]
fn render_refuses_bad_arguments_before_running() {
    let dir = tmp("bad");
    let o = amca(&[
        "render",
        &scenario("paper-image.toml"),
        "--frames",
        &s(&dir),
        "--every",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = amca(&[
        "render",
        &scenario("paper-image.toml"),
        "--frames",
        &s(&dir),
        "--set",
        "task.duration=10000",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--every"), "{}", stderr(&o));
    assert!(!dir.exists(), "nothing is written before the checks");
}

#[test]
fn image_pipeline_settings_are_checked_and_every_bad_field_is_named() {
    let o = amca(&[
        "check",
        &scenario("paper-image.toml"),
        "--set",
        "target.radius=-0.01",
        "--set",
        "image.bits=20",
        "--set",
        "image.threshold=\"median\"",
        "--set",
        "noise.pixel_sigma=0.5",
        "--set",
        "image.exposure=0.5",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    // a value that does not parse is reported alone (serde stops at it) ...
    assert!(e.contains("image.threshold"), "{e}");
    let o = amca(&[
        "check",
        &scenario("paper-image.toml"),
        "--set",
        "target.radius=-0.01",
        "--set",
        "image.bits=20",
        "--set",
        "noise.pixel_sigma=0.5",
        "--set",
        "image.exposure=0.5",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    // ... the others all at once
    for path in [
        "target.radius",
        "image.bits",
        "noise.pixel_sigma",
        "image.exposure",
    ] {
        assert!(e.contains(path), "{path} not named in:\n{e}");
    }
    // render on a geometric scenario whose [target] does not fit: the fields are named,
    // with the user's --set kept
    let o = amca(&[
        "render",
        &scenario("paper.toml"),
        "--frames",
        &s(&tmp("bad-target")),
        "--set",
        "target.radius=0.0001",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("target.radius"), "{}", stderr(&o));
    let o = amca(&[
        "check",
        &scenario("paper.toml"),
        "--set",
        "image.margin=1",
        "--set",
        "camera.pipeline=image",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("image.margin"), "{}", stderr(&o));
    let o = amca(&[
        "check",
        &scenario("paper.toml"),
        "--set",
        "camera.resolution=[20000,20000]",
        "--set",
        "camera.principal_point=[10000,10000]",
        "--set",
        "camera.pipeline=image",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("camera.resolution"), "{}", stderr(&o));
    let o = amca(&[
        "check",
        &scenario("paper.toml"),
        "--set",
        "camera.pipeline=\"pixels\"",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("camera.pipeline"), "{}", stderr(&o));
}

#[test]
fn a_lost_target_stops_the_run_with_its_time_and_cause_and_keeps_the_record() {
    let dir = tmp("lost");
    // no area change tolerated: with sensor noise the blob's area changes at once
    let o = amca(&[
        "run",
        &scenario("paper-image.toml"),
        "--out",
        &s(&dir),
        "--set",
        "image.area_tolerance=0",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["failure_cause"], "target-lost", "{summary}");
    assert!(dir.join("run.csv").is_file());
    assert!(stderr(&o).contains("frame"), "{}", stderr(&o));
}

/// Issue #24: without --out each render gets a new folder, runs/<scenario>-<n>, with its
/// frames in it; an explicit folder that holds anything is replaced only with --force.
#[test]
fn render_without_out_writes_a_new_folder_each_time_and_replaces_only_with_force() {
    let cwd = tmp("default-folders");
    std::fs::create_dir_all(&cwd).unwrap();
    let args = ["render", &scenario("paper-image.toml"), "--every", "8"];
    let quick = ["--set", "task.duration=0.2"];
    for n in 1..=2 {
        let o = amca_in(&cwd, &[&args[..], &quick[..]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        let run = cwd.join(format!("runs/paper-image-{n}"));
        assert!(run.join("complete.json").is_file(), "{}", run.display());
        assert!(run.join("frames/frames.csv").is_file());
    }
    let frames = cwd.join("runs/paper-image-1/frames");
    let frames = s(&frames);
    let again = [&args[..], &quick[..], &["--frames", frames.as_str()][..]].concat();
    let o = amca_in(&cwd, &again);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert!(
        !cwd.join("runs/paper-image-3").exists(),
        "nothing claimed on a refusal"
    );
    let o = amca_in(&cwd, &[&again[..], &["--force"][..]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&cwd);
}
