//! `amca render SCENARIO [--frames DIR] [--out RUN_DIR]`: the frames the camera saw during a
//! run, as PNG, beside the run.

use crate::Failure;
use clap::Args;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use vision::Renderer;

/// The most frames one `amca render` writes (raise `--every` for more).
pub const MAX_RENDERED_FRAMES: u64 = 20_000;

/// The most bytes of frames (uncompressed) one `amca render` writes without
/// `--allow-large-output`.
pub const MAX_RENDERED_BYTES: u64 = 4_000_000_000;

/// Arguments of `amca render`.
#[derive(Args)]
pub struct RenderArgs {
    /// The scenario file (TOML). With `camera.pipeline = "image"` these are the frames the
    /// tracker measured; with the geometric pipeline, the frames a camera described by
    /// `[target]` and `[image]` would have seen along the same run.
    scenario: PathBuf,
    /// Folder for the frames: frame-NNNNNN.png (frame index n), and frames.csv written
    /// last (frame,t,file,u_true,v_true,u,v,status). Default: RUN_DIR/frames. A folder
    /// that holds anything is replaced only with --force.
    #[arg(long, value_name = "DIR")]
    frames: Option<PathBuf>,
    /// Keep every N-th frame (frames 0, N, 2N, … and the last one).
    #[arg(long, value_name = "N", default_value_t = 1)]
    every: u64,
    /// Where the run itself goes (run.csv, summary.json, scenario.toml). Default: a new
    /// folder runs/<scenario>-<n> each time; a folder that holds anything is replaced
    /// only with --force.
    #[arg(long, value_name = "RUN_DIR")]
    out: Option<PathBuf>,
    /// Replace the run in a non-empty --out and the frames in a non-empty --frames.
    #[arg(long)]
    force: bool,
    /// Override a scenario value by its TOML path, e.g. --set target.radius=0.015.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Write more than 4 GB of frames (uncompressed size).
    #[arg(long)]
    allow_large_output: bool,
}

/// Runs `amca render`.
pub fn render(args: &RenderArgs) -> Result<(), Failure> {
    if args.every == 0 {
        return Err(Failure::input("--every 0: must be at least 1"));
    }
    let (file, scenario) = crate::load(&args.scenario, &args.set)?;
    let settings = *scenario.image_settings().ok_or_else(|| {
        // the same check with the image pipeline on names the fields
        let mut set = args.set.clone();
        set.push("camera.pipeline=\"image\"".into());
        let why = match scenario::Scenario::load(&args.scenario, &set) {
            Err(e) => format!(":\n{e}"),
            Ok(_) => String::new(),
        };
        Failure::input(format!(
            "{}: its [target] and [image] sections do not describe a frame this camera can form{why}",
            args.scenario.display(),
        ))
    })?;
    // Bound the output before anything runs.
    let captured = (scenario.duration() * scenario.frame_rate())
        .ceil()
        .max(1.0) as u64;
    let kept = captured.div_ceil(args.every) + 1;
    if kept > MAX_RENDERED_FRAMES {
        return Err(Failure::input(format!(
            "{kept} frames would be written (at most {MAX_RENDERED_FRAMES}): use --every {} or more",
            captured.div_ceil(MAX_RENDERED_FRAMES - 1)
        )));
    }
    let r = settings.render;
    let bytes_per_frame = u64::from(r.width) * u64::from(r.height) * if r.bits > 8 { 2 } else { 1 };
    if !args.allow_large_output && kept * bytes_per_frame > MAX_RENDERED_BYTES {
        return Err(Failure::input(format!(
            "{kept} frames of {} × {} px are {:.1} GB uncompressed (at most {:.0} GB without --allow-large-output): raise --every",
            r.width,
            r.height,
            (kept * bytes_per_frame) as f64 / 1e9,
            MAX_RENDERED_BYTES as f64 / 1e9
        )));
    }
    // An explicit frames folder is checked before the run folder is claimed.
    if let Some(dir) = &args.frames
        && crate::rundir::occupied(dir)
        && !args.force
    {
        return Err(Failure::input(format!(
            "{} exists and is not empty: pass --force to replace its frames, or choose another --frames (without --frames they go in the run's folder, RUN_DIR/frames)",
            dir.display()
        )));
    }
    let run_dir = crate::rundir::output_folder(args.out.as_deref(), args.force, &args.scenario)?;
    let frames_dir = args
        .frames
        .clone()
        .unwrap_or_else(|| run_dir.join("frames"));
    let log = sim::FrameLog::new(args.every, kept as usize);
    let options = study::RunOptions {
        file: Some(&file),
        frame_log: Some(&log),
        ..study::RunOptions::default()
    };
    let outcome =
        study::run_to_dir_with(&scenario, &run_dir, &options, |_, _| {}).map_err(|e| match e {
            study::OutputError::TooLarge { .. } => Failure::input(e),
            e => Failure::output(e),
        })?;
    let frames = log.frames();
    write_frames(&frames_dir, &settings, &frames)?;
    crate::out(&format!(
        "{} frames of {} × {} px ({} bits) in {}; frames.csv beside them; the run in {} ({})\n",
        frames.len(),
        r.width,
        r.height,
        r.bits,
        frames_dir.display(),
        run_dir.display(),
        outcome.summary.status
    ))?;
    match outcome.error {
        None => Ok(()),
        Some(e) => Err(Failure::simulation(format!(
            "the simulation failed ({} frames rendered up to it): {e}",
            frames.len()
        ))),
    }
}

/// Renders each logged frame over the whole sensor (the pixels the tracker read are the
/// same: every pixel is fixed by the seed, the frame index and its position) and writes
/// the PNGs, then frames.csv last. The folder is locked while written.
fn write_frames(
    dir: &Path,
    settings: &scenario::ImageSettings,
    frames: &[sim::FrameRecord],
) -> Result<(), Failure> {
    let lock = records::OutputDir::lock(dir).map_err(Failure::output)?;
    let index = dir.join("frames.csv");
    // an index left by an earlier render must not vouch for these frames
    match std::fs::remove_file(&index) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(Failure::output(format!(
                "cannot remove {}: {e}",
                index.display()
            )));
        }
        _ => {}
    }
    // nor may frames of an earlier render stay beside these ones
    let entries = std::fs::read_dir(dir)
        .map_err(|e| Failure::output(format!("cannot list {}: {e}", dir.display())))?;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if is_frame_file(&name) {
            std::fs::remove_file(entry.path()).map_err(|e| {
                Failure::output(format!("cannot remove {}: {e}", entry.path().display()))
            })?;
        }
    }
    let mut renderer = Renderer::new(settings.render).map_err(Failure::input)?;
    let mut image = renderer.new_image();
    let mut csv = crate::frame_tables::header(crate::frame_tables::FRAMES_CSV) + "\n";
    for f in frames {
        let name = format!("frame-{:06}.png", f.frame);
        let y = [f.truth.y[0], f.truth.y[1]];
        let y_dot = [f.truth.y_dot[0], f.truth.y_dot[1]];
        renderer
            .render(f.frame, y, y_dot, image.full(), &mut image)
            .map_err(|e| Failure::simulation(format!("frame {}: {e}", f.frame)))?;
        vision::io::write_png(&dir.join(&name), &image)
            .map_err(|e| Failure::output(format!("cannot write {e}")))?;
        let (u, v, status) = match f.measured {
            Some(m) => (num(m[0]), num(m[1]), "ok"),
            None => (String::new(), String::new(), "failed"),
        };
        let _ = writeln!(
            csv,
            "{},{},{name},{},{},{u},{v},{status}",
            f.frame,
            num(f.t),
            num(y[0]),
            num(y[1]),
        );
    }
    records::write_atomic(&index, csv.as_bytes())
        .map_err(|e| Failure::output(format!("cannot write {}: {e}", index.display())))?;
    drop(lock);
    Ok(())
}

/// `x` in shortest round-trip form (as run.csv writes it).
fn num(x: f64) -> String {
    let mut bytes = Vec::with_capacity(24);
    sim::shortest::push(&mut bytes, x);
    String::from_utf8(bytes).unwrap_or_default()
}

/// Whether `name` is a frame this command writes: `frame-` six or more digits `.png`.
fn is_frame_file(name: &str) -> bool {
    name.strip_prefix("frame-")
        .and_then(|r| r.strip_suffix(".png"))
        .is_some_and(|d| d.len() >= 6 && d.bytes().all(|b| b.is_ascii_digit()))
}
