//! `--mcap FILE` of `amca run` and `amca drive`: the run as one MCAP log (crate
//! `mcap-log`, topics in docs/mcap.md), written atomically beside the run's folder.

use crate::Failure;
use mcap_log::{McapLog, Source};
use records::AtomicFile;
use std::path::{Path, PathBuf};

/// `amca run`'s MCAP options.
#[derive(clap::Args)]
pub struct RunMcap {
    /// Also write the run as one MCAP log (for Foxglove; topics in docs/mcap.md): joint
    /// state, the feature and its truth, y_d, the command, θ̂, the verdict, the resolved
    /// scenario; with camera.pipeline = "image", the frames. Written atomically.
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
    /// With --mcap and the image pipeline: keep every N-th camera frame (frames 0, N, 2N,
    /// … and the last one) as a PNG image.
    #[arg(long, value_name = "N", default_value_t = 10, requires = "mcap")]
    pub mcap_every: u64,
}

/// The files a run's folder holds: `--mcap` may not be one of them.
const RUN_FILES: [&str; 4] = [
    "run.csv",
    "summary.json",
    "scenario.toml",
    records::MARKER_FILE,
];

/// `--mcap PATH` could not be written (exit code 4).
pub fn failed(path: &Path, e: impl std::fmt::Display) -> Failure {
    Failure::output(format!("--mcap {}: cannot write it: {e}", path.display()))
}

/// Starts the log at `path` (nothing appears there until [`commit`]), before the run: a
/// missing folder is created; a path the run's folder `out` writes, a folder, or a place
/// that cannot hold a file is refused now.
pub fn create(
    path: &Path,
    out: &Path,
    file: &scenario::ScenarioFile,
    sc: &scenario::Scenario,
    producer: &str,
    truth: bool,
    images: bool,
) -> Result<McapLog<AtomicFile>, Failure> {
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    if let Some(name) = path.file_name()
        && RUN_FILES.iter().any(|f| name == *f)
        && absolute(parent.unwrap_or(Path::new("."))) == absolute(out)
    {
        return Err(Failure::input(format!(
            "--mcap {}: the run's folder writes that file; choose another name",
            path.display()
        )));
    }
    if let Some(parent) = parent {
        std::fs::create_dir_all(parent).map_err(|e| {
            Failure::output(format!(
                "--mcap {}: cannot create the folder {}: {e}",
                path.display(),
                parent.display()
            ))
        })?;
    }
    let resolved = scenario::resolved::to_commented_toml(file);
    let source = Source {
        producer,
        scenario_toml: &resolved,
        geometry: sc.geometry(),
        n_theta: sc.n_theta(),
        truth,
        images,
    };
    McapLog::create(path, &source).map_err(|e| failed(path, e))
}

/// The frame log of `amca run --mcap` with the image pipeline, bounded as `amca render`
/// bounds its frames; None without the image pipeline.
pub fn frame_log(sc: &scenario::Scenario, every: u64) -> Result<Option<sim::FrameLog>, Failure> {
    if every == 0 {
        return Err(Failure::input("--mcap-every 0: must be at least 1"));
    }
    if sc.pipeline_kind() != scenario::PipelineKind::Image || sc.image_settings().is_none() {
        return Ok(None);
    }
    let captured = (sc.duration() * sc.frame_rate()).ceil().max(1.0) as u64;
    let kept = captured.div_ceil(every) + 1;
    let max = crate::render::MAX_RENDERED_FRAMES;
    if kept > max {
        return Err(Failure::input(format!(
            "--mcap would hold {kept} frames (at most {max}): use --mcap-every {} or more",
            captured.div_ceil(max - 1)
        )));
    }
    Ok(Some(sim::FrameLog::new(every, kept as usize)))
}

/// Renders each logged frame over the whole sensor (the pixels the tracker read, as `amca
/// render` draws them) and adds it to the log as PNG. Returns the count.
pub fn add_frames(
    log: &mut McapLog<AtomicFile>,
    log_path: &Path,
    sc: &scenario::Scenario,
    frames: &[sim::FrameRecord],
) -> Result<usize, Failure> {
    let Some(settings) = sc.image_settings() else {
        return Ok(0);
    };
    let mut renderer = vision::Renderer::new(settings.render).map_err(Failure::input)?;
    let mut image = renderer.new_image();
    let mut png = Vec::new();
    for f in frames {
        let y = [f.truth.y[0], f.truth.y[1]];
        let y_dot = [f.truth.y_dot[0], f.truth.y_dot[1]];
        renderer
            .render(f.frame, y, y_dot, image.full(), &mut image)
            .map_err(|e| Failure::simulation(format!("frame {}: {e}", f.frame)))?;
        png.clear();
        vision::io::encode_png(&image, &mut png).map_err(Failure::output)?;
        log.image(f.frame, f.t, &png)
            .map_err(|e| failed(log_path, e))?;
    }
    Ok(frames.len())
}

/// Ends the log (the verdict, the metadata) and renames it into place; `error`: the first
/// error of its recorder during the run, if any (then nothing is written).
pub fn commit(
    log: McapLog<AtomicFile>,
    path: &Path,
    summary: &serde_json::Value,
    error: Option<mcap_log::McapLogError>,
) -> Result<(), Failure> {
    if let Some(e) = error {
        return Err(failed(path, e));
    }
    let rows = log.rows();
    log.commit(summary).map_err(|e| failed(path, e))?;
    let bytes = std::fs::metadata(path).map_or(0, |m| m.len());
    say!("wrote {} ({rows} rows, {bytes} bytes)", path.display());
    Ok(())
}
