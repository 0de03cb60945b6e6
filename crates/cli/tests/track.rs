//! `amca track` end to end: frames written as PNG/PGM/PPM to a temporary folder, the real
//! binary run on them.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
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
        // --stop-on-error: stop at it, no CSV (the behaviour before per-frame rows)
        let o = amca(&["track", &s(&paths[0]), &s(bad), "--stop-on-error"]);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&s(bad)), "{err}");
        assert!(o.stdout.is_empty(), "no partial CSV on stdout");
        // by default: a row for each, the status says why, exit code 2 after every row
        let o = amca(&["track", &s(&paths[0]), &s(bad), &s(&paths[0])]);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(&s(bad)) && err.contains("1 of 3 frames"),
            "{err}"
        );
        let rows = rows(&String::from_utf8(o.stdout).unwrap());
        assert_eq!(rows.len(), 3);
        assert_eq!(
            rows[1][1..],
            [s(bad), "".into(), "".into(), "".into(), "unreadable".into()]
        );
        assert_eq!((rows[0][5].as_str(), rows[2][5].as_str()), ("ok", "ok"));
    }
    let o = amca(&["track", &s(&paths[0]), "--seed", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--seed"));
}

#[test]
fn a_truncated_frame_among_many_is_a_row_and_the_others_are_tracked() {
    let dir = tmp("truncated");
    let (mut paths, truth) = frames(&dir, 8, 6);
    // frame 2 (a PNG) cut in half, frame 3 (a PGM) too; frame 0 unreadable: the first
    // frame read (1) is the reference; a frame of another size is a row too
    for k in [2, 3] {
        let bytes = std::fs::read(&paths[k]).unwrap();
        std::fs::write(&paths[k], &bytes[..bytes.len() / 2]).unwrap();
    }
    std::fs::write(&paths[0], b"P5 120 90").unwrap();
    let small = dir.join("small.pgm");
    write_pgm(&small, &Image::new(60, 45, 8).unwrap()).unwrap();
    paths.push(small.clone());
    let out = dir.join("track.csv");
    let mut args = vec!["track".to_string(), "--out".into(), s(&out)];
    args.extend(paths.iter().map(|p| s(p)));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = amca(&args);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    for k in [0, 2, 3] {
        assert!(
            err.contains(&format!(
                "warning: frame {k}: cannot read frame {}",
                s(&paths[k])
            )),
            "{err}"
        );
    }
    assert!(
        err.contains("60 × 45 px, the first frame") && err.contains("4 of 7 frames"),
        "{err}"
    );
    let rows = rows(&std::fs::read_to_string(&out).unwrap());
    let status: Vec<&str> = rows.iter().map(|r| r[5].as_str()).collect();
    assert_eq!(
        status,
        [
            "unreadable",
            "ok",
            "unreadable",
            "unreadable",
            "ok",
            "ok",
            "size-differs"
        ]
    );
    for k in [1, 4, 5] {
        let u: f64 = rows[k][2].parse().unwrap();
        assert!((u - truth[k][0]).abs() < 0.05, "{:?}", rows[k]);
    }
    // --stop-on-error: the first failing frame ends the command, naming it; no CSV
    let _ = std::fs::remove_file(&out);
    let mut stop = args.clone();
    stop.push("--stop-on-error");
    let o = amca(&stop);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&s(&paths[0])) && !err.contains("warning"),
        "{err}"
    );
    assert!(!out.exists());
}

/// `amca track ARGS... /dev/stdin` with `input` written to its standard input.
fn amca_on_stdin(args: &[&str], input: Vec<u8>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_amca"))
        .args(args)
        .arg("/dev/stdin")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // amca may stop reading before the end (a bound): a broken pipe here is expected
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&input);
    });
    let o = child.wait_with_output().unwrap();
    writer.join().unwrap();
    o
}

#[test]
fn frames_from_a_pipe_are_read_once_and_within_the_bounds() {
    let dir = tmp("pipe");
    let (paths, _) = frames(&dir, 16, 2); // f0.png, f1.pgm
    for p in &paths {
        let from_file = amca(&["track", &s(p)]);
        assert!(from_file.status.success());
        let o = amca_on_stdin(&["track"], std::fs::read(p).unwrap());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (piped, filed) = (
            rows(&String::from_utf8(o.stdout).unwrap()),
            rows(&String::from_utf8(from_file.stdout).unwrap()),
        );
        assert_eq!(piped[0][1], "/dev/stdin");
        assert_eq!(piped[0][2..], filed[0][2..]);
    }
    // An endless ASCII PGM (whitespace where samples should be), 2 MiB of it through the
    // pipe: read to the file bound, 4 × --max-frame-bytes + 1 MiB, then refused.
    let mut endless = b"P2 8 8 255\n".to_vec();
    endless.resize(2 << 20, b' ');
    let o = amca_on_stdin(&["track", "--max-frame-bytes", "64"], endless);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("/dev/stdin: more than 1048832 bytes") && err.contains("--max-frame-bytes 64"),
        "{err}"
    );
    let rows = rows(&String::from_utf8(o.stdout).unwrap());
    assert_eq!(rows[0][5], "too-large");
}

/// A PNG chunk: length, type, data, CRC-32 of type and data.
fn chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut crc: u32 = 0xffff_ffff;
    for &b in kind.iter().chain(data) {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = (crc >> 1) ^ (0xedb8_8320 & (crc & 1).wrapping_neg());
        }
    }
    let mut out = (data.len() as u32).to_be_bytes().to_vec();
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    out.extend_from_slice(&(!crc).to_be_bytes());
    out
}

#[test]
fn a_frame_whose_header_claims_too_many_bytes_is_refused_before_decoding() {
    let dir = tmp("huge");
    // 57 bytes claiming 16384 × 16384 RGBA of 16 bits (2 GiB decoded; a 2 MB file of that
    // size took 2.6 GB and 23 s before the bound)
    let mut ihdr = 16384u32.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&16384u32.to_be_bytes());
    ihdr.extend_from_slice(&[16, 6, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    png.extend(chunk(b"IDAT", &[0x78, 0x01, 0x03, 0x00]));
    png.extend(chunk(b"IEND", &[]));
    let huge = dir.join("huge.png");
    std::fs::write(&huge, &png).unwrap();
    let (paths, _) = frames(&dir, 8, 1);
    let o = amca(&["track", &s(&paths[0]), &s(&huge)]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    for part in [
        s(&huge).as_str(),
        "16384 × 16384 px, 4 channels of 2 bytes",
        "--max-frame-bytes 1073741824",
    ] {
        assert!(err.contains(part), "{err} lacks {part}");
    }
    assert_eq!(
        rows(&String::from_utf8(o.stdout).unwrap())[1][5],
        "too-large"
    );
    // the flag sets the bound: a 120 × 90 8-bit frame is 10 800 bytes
    let at = |bytes: &str| amca(&["track", &s(&paths[0]), "--max-frame-bytes", bytes]);
    assert!(at("10800").status.success());
    let o = at("10799");
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("10800 bytes decoded, above the bound of 10799")
    );
    assert_eq!(
        at("0").status.code(),
        Some(2),
        "a bound of 0 is a usage error"
    );
}
