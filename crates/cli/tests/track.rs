//! `amca track` end to end: frames written as PNG/PGM/PPM to a temporary folder, the real
//! binary run on them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use vision::io::{write_pgm, write_png};
use vision::{Image, RenderConfig, Renderer};

fn amca(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_amca"))
        .args(args)
        .output()
        .unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-track-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// Frames of a disc (ρ = 7 px, read noise 2) along a line; returns paths and true centres.
fn frames(dir: &Path, bits: u8, n: usize) -> (Vec<PathBuf>, Vec<[f64; 2]>) {
    let scale = f64::from(1u32 << (bits - 8));
    let config = RenderConfig {
        width: 120,
        height: 90,
        bits,
        radius: 7.0,
        target_level: 220.0 * scale,
        background_level: 30.0 * scale,
        read_noise: 2.0 * scale,
        seed: 9,
        ..RenderConfig::default()
    };
    let mut r = Renderer::new(config).unwrap();
    let mut img = r.new_image();
    let (mut paths, mut truth) = (vec![], vec![]);
    for k in 0..n {
        let y = [30.3 + 4.1 * k as f64, 40.6 + 1.7 * k as f64];
        r.render(k as u64, y, [0.0, 0.0], img.full(), &mut img)
            .unwrap();
        let p = dir.join(format!("f{k}.{}", if k % 2 == 0 { "png" } else { "pgm" }));
        if k % 2 == 0 {
            write_png(&p, &img).unwrap();
        } else {
            write_pgm(&p, &img).unwrap();
        }
        paths.push(p);
        truth.push(y);
    }
    (paths, truth)
}

fn rows(csv: &str) -> Vec<Vec<String>> {
    let header = csv.lines().next().unwrap_or_default().split(',').count();
    let rows: Vec<Vec<String>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    // Every row has a field per column of the header (frame_tables::TRACK_CSV).
    for r in &rows {
        assert_eq!(r.len(), header, "{r:?}");
    }
    rows
}

#[test]
fn tracks_png_and_pgm_frames_of_8_and_16_bits() {
    for bits in [8, 16] {
        let dir = tmp(&format!("ok{bits}"));
        let (paths, truth) = frames(&dir, bits, 6);
        let mut args = vec!["track".to_string()];
        args.extend(paths.iter().map(|p| s(p)));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = amca(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let out = String::from_utf8(o.stdout).unwrap();
        assert!(out.starts_with("index,file,u,v,area,status\n"), "{out}");
        let rows = rows(&out);
        assert_eq!(rows.len(), 6);
        for (k, (row, y)) in rows.iter().zip(&truth).enumerate() {
            assert_eq!(row[0], k.to_string());
            assert_eq!(row[1], s(&paths[k]));
            assert_eq!(row[5], "ok");
            let (u, v): (f64, f64) = (row[2].parse().unwrap(), row[3].parse().unwrap());
            assert!(
                (u - y[0]).abs() < 0.05 && (v - y[1]).abs() < 0.05,
                "{row:?} vs {y:?}"
            );
            let area: u32 = row[4].parse().unwrap();
            assert!((130..=180).contains(&area), "area {area}");
        }
    }
}

#[test]
fn seed_binary_weights_threshold_and_out_file() {
    let dir = tmp("opts");
    let (paths, truth) = frames(&dir, 8, 3);
    let out = dir.join("track.csv");
    let o = amca(&[
        "track",
        &s(&paths[0]),
        &s(&paths[1]),
        &s(&paths[2]),
        "--seed",
        "30,41",
        "--weights",
        "binary",
        "--threshold",
        "100",
        "--out",
        &s(&out),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stdout.is_empty());
    let rows = rows(&std::fs::read_to_string(&out).unwrap());
    for (row, y) in rows.iter().zip(&truth) {
        let u: f64 = row[2].parse().unwrap();
        assert!((u - y[0]).abs() < 0.3, "binary: {row:?} vs {y:?}");
    }
}

#[test]
fn a_lost_target_gives_a_row_and_tracking_goes_on() {
    let dir = tmp("lost");
    let (paths, truth) = frames(&dir, 8, 3);
    let mut blank = Image::new(120, 90, 8).unwrap();
    blank.fill(30);
    let empty = dir.join("blank.png");
    write_png(&empty, &blank).unwrap();
    let o = amca(&["track", &s(&paths[0]), &s(&empty), &s(&paths[1])]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = rows(&String::from_utf8(o.stdout).unwrap());
    assert_eq!(rows[1][2..], ["", "", "", "nothing-above-threshold"]);
    assert_eq!(rows[2][5], "ok");
    let u: f64 = rows[2][2].parse().unwrap();
    assert!((u - truth[1][0]).abs() < 0.05);
}

#[test]
fn colour_frames_become_grey() {
    let dir = tmp("colour");
    // a 40 × 30 P6 frame: a red-ish square on a dark background
    let (w, h) = (40usize, 30usize);
    let mut bytes = format!("P6\n{w} {h}\n255\n").into_bytes();
    for j in 0..h {
        for i in 0..w {
            let inside = (10..16).contains(&i) && (12..18).contains(&j);
            bytes.extend_from_slice(if inside {
                &[250, 200, 180]
            } else {
                &[20, 30, 25]
            });
        }
    }
    let p = dir.join("c.ppm");
    std::fs::write(&p, bytes).unwrap();
    let o = amca(&["track", &s(&p)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = rows(&String::from_utf8(o.stdout).unwrap());
    assert_eq!(rows[0][2..], ["12.5000", "14.5000", "36", "ok"]);
}

#[test]
fn unreadable_or_empty_files_name_themselves_and_exit_2() {
    let dir = tmp("bad");
    let (paths, _) = frames(&dir, 8, 1);
    let empty = dir.join("empty.png");
    std::fs::write(&empty, b"").unwrap();
    let missing = dir.join("missing.pgm");
    for bad in [&empty, &missing] {
        let o = amca(&["track", &s(&paths[0]), &s(bad)]);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&s(bad)), "{err}");
        assert!(o.stdout.is_empty(), "no partial CSV on stdout");
    }
    let o = amca(&["track", &s(&paths[0]), "--seed", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--seed"));
}
