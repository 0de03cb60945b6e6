//! `amca track FRAME...`: the blob tracker of spec 5.2 on image files.
//!
//! Each file is read once through `vision::io`'s bounded reader (so a pipe or FIFO reads
//! as a file does, within the same bounds), its decoded size checked against
//! `--max-frame-bytes` before it is allocated. A frame that cannot be read, or has another
//! size than the first frame read, is a row whose status says so ([`Status`]), and the
//! command exits with code 2 after writing every row; `--stop-on-error` stops at the first
//! such frame instead, with no CSV.

use crate::Failure;
use clap::{Args, ValueEnum};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use vision::io::{IoError, IoErrorKind, ReadLimits, read_image_with};
use vision::{
    Background, Blob, Image, Polarity, Threshold, TrackError, Tracker, TrackerConfig, Weights,
};

/// Arguments of `amca track`.
#[derive(Args)]
pub struct TrackArgs {
    /// Image files (PNG, or PGM/PPM; 8 or 16 bit; colour is converted to grey), tracked
    /// in the order given. Pipes and FIFOs are read as files are (`/dev/stdin`).
    #[arg(required = true, value_name = "FRAME")]
    frames: Vec<PathBuf>,
    /// Start at the blob containing (or nearest to) pixel U,V of the first frame read (the
    /// centre of the top-left pixel is 0,0). Default: that frame's largest blob that
    /// differs from the level of the image's border.
    #[arg(long, value_name = "U,V")]
    seed: Option<String>,
    /// Moment weights: binary (w = 1 on the blob) or intensity (w = |I − I_b| on the blob
    /// and its rim).
    #[arg(long, value_enum, default_value_t = WeightsArg::Intensity)]
    weights: WeightsArg,
    /// Rings of pixels around the blob that intensity weights include (about
    /// 2 + |ẏ| T_e/2 + 3σ_b px for blurred frames).
    #[arg(long, value_name = "N", default_value_t = 1)]
    halo: u32,
    /// Threshold, grey levels of the files. Default: Otsu's threshold of the first frame
    /// read.
    #[arg(long, value_name = "T")]
    threshold: Option<f64>,
    /// The most bytes one decoded frame may take, width × height × channels × bytes per
    /// sample from its header (a 16-bit RGBA pixel is 8 bytes), checked before it is
    /// allocated (the default is 1 GiB); a file may hold at most 4 × this + 1 MiB.
    #[arg(long, value_name = "BYTES", default_value_t = vision::io::DEFAULT_MAX_FRAME_BYTES,
          value_parser = clap::value_parser!(u64).range(1..))]
    max_frame_bytes: u64,
    /// Stop at the first frame that cannot be read or differs in size from the first
    /// (exit code 2, no CSV). Default: such a frame is a row whose status says why, the
    /// others are tracked, and the exit code is 2 once every row is written.
    #[arg(long)]
    stop_on_error: bool,
    /// Write the CSV here (atomically) instead of to standard output.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
enum WeightsArg {
    Binary,
    Intensity,
}

fn parse_seed(text: &str) -> Result<[f64; 2], Failure> {
    let bad = || Failure::input(format!("--seed {text}: expected two numbers U,V"));
    let (u, v) = text.split_once(',').ok_or_else(bad)?;
    let u: f64 = u.trim().parse().map_err(|_| bad())?;
    let v: f64 = v.trim().parse().map_err(|_| bad())?;
    if !(u.is_finite() && v.is_finite()) {
        return Err(bad());
    }
    Ok([u, v])
}

/// What became of one frame: its row's `status` (frame_tables::TRACK_CSV).
#[derive(Debug)]
enum Status {
    /// Tracked.
    Ok(Blob),
    /// Read, but the tracker lost the target (its [`TrackError::name`]).
    Lost(TrackError),
    /// Not read: the file cannot be opened or read, or is no image it can decode.
    Unreadable,
    /// Not read: above a size bound (`--max-frame-bytes`, or the pixel limit).
    TooLarge,
    /// Read, but not the size of the first frame read.
    SizeDiffers,
}

impl Status {
    /// The statuses that are not a tracker's, in the order `--help` lists them.
    const NOT_TRACKED: [&'static str; 3] = ["unreadable", "too-large", "size-differs"];

    fn name(&self) -> &'static str {
        match self {
            Self::Ok(_) => "ok",
            Self::Lost(e) => e.name(),
            Self::Unreadable => Self::NOT_TRACKED[0],
            Self::TooLarge => Self::NOT_TRACKED[1],
            Self::SizeDiffers => Self::NOT_TRACKED[2],
        }
    }
}

/// A frame that could not be used, as the error message says it.
fn read_failure(e: &IoError, limits: &ReadLimits) -> String {
    let hint = match e.kind {
        IoErrorKind::FrameTooLarge | IoErrorKind::FileTooLarge => format!(
            " (--max-frame-bytes {}: raise it to read this frame)",
            limits.frame_bytes
        ),
        _ => String::new(),
    };
    format!("cannot read frame {e}{hint}")
}

/// The first frame read: what the others are tracked against.
struct Reference {
    path: PathBuf,
    width: u32,
    height: u32,
}

/// The threshold, polarity and tracker `args` and the first frame read give.
fn set_up(args: &TrackArgs, path: &Path, first: &Image) -> Result<Tracker, Failure> {
    let border = border_median(first);
    let threshold = match args.threshold {
        Some(t) => t,
        None => vision::otsu_threshold(first, first.full()).ok_or_else(|| {
            Failure::input(format!(
                "{}: one grey level only, no blob to track (give --threshold)",
                path.display()
            ))
        })?,
    };
    let polarity = if border < threshold {
        Polarity::Bright
    } else {
        Polarity::Dark
    };
    let config = TrackerConfig {
        threshold: Threshold::Fixed(threshold),
        polarity,
        weights: match args.weights {
            WeightsArg::Binary => Weights::Binary,
            WeightsArg::Intensity => Weights::Intensity,
        },
        background: Background::Level(border),
        search_margin: None,
        halo: args.halo,
        ..TrackerConfig::default()
    };
    Tracker::new(config, first.width(), first.height())
        .map_err(|e| Failure::input(format!("{}: {e}", path.display())))
}

/// The median of the image's outermost pixels.
fn border_median(img: &Image) -> f64 {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let d = img.data();
    let mut border: Vec<u16> = Vec::with_capacity(2 * (w + h));
    for j in 0..h {
        if j == 0 || j + 1 == h {
            border.extend_from_slice(&d[j * w..(j + 1) * w]);
        } else {
            border.push(d[j * w]);
            if w > 1 {
                border.push(d[j * w + w - 1]);
            }
        }
    }
    let mid = border.len() / 2;
    let (_, m, _) = border.select_nth_unstable(mid);
    f64::from(*m)
}

/// A CSV field: quoted when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Runs `amca track`.
pub fn track(args: &TrackArgs) -> Result<(), Failure> {
    let seed = args.seed.as_deref().map(parse_seed).transpose()?;
    if let Some(t) = args.threshold
        && !t.is_finite()
    {
        return Err(Failure::input(format!(
            "--threshold {t}: not a finite number"
        )));
    }
    let limits = ReadLimits {
        frame_bytes: args.max_frame_bytes,
    };
    let mut tracker: Option<(Tracker, Reference)> = None;
    // frames that could not be used (each named by a warning as it comes)
    let mut failed = 0usize;
    let mut csv = crate::frame_tables::header(crate::frame_tables::TRACK_CSV) + "\n";
    for (n, path) in args.frames.iter().enumerate() {
        let status = match read_image_with(path, &limits) {
            Err(e) => {
                let message = read_failure(&e, &limits);
                if args.stop_on_error {
                    return Err(Failure::input(message));
                }
                eprintln!("warning: frame {n}: {message}");
                failed += 1;
                if e.kind.is_too_large() {
                    Status::TooLarge
                } else {
                    Status::Unreadable
                }
            }
            Ok(img) => {
                if tracker.is_none() {
                    let t = set_up(args, path, &img)?;
                    let reference = Reference {
                        path: path.clone(),
                        width: img.width(),
                        height: img.height(),
                    };
                    tracker = Some((t, reference));
                }
                let (t, first) = tracker.as_mut().expect("set up above");
                if (img.width(), img.height()) != (first.width, first.height) {
                    let message = format!(
                        "{}: {} × {} px, the first frame {} is {} × {}",
                        path.display(),
                        img.width(),
                        img.height(),
                        first.path.display(),
                        first.width,
                        first.height
                    );
                    if args.stop_on_error {
                        return Err(Failure::input(message));
                    }
                    eprintln!("warning: frame {n}: {message}");
                    failed += 1;
                    Status::SizeDiffers
                } else {
                    let result = match (t.last(), seed) {
                        (Some(_), _) => t.track(&img),
                        (None, Some(s)) => t.start(&img, s),
                        (None, None) => t.start_largest(&img),
                    };
                    match result {
                        Ok(b) => Status::Ok(b),
                        Err(e) => Status::Lost(e),
                    }
                }
            }
        };
        let file = csv_field(&path.display().to_string());
        // writing to a String cannot fail
        let _ = match &status {
            Status::Ok(b) => writeln!(
                csv,
                "{n},{file},{:.4},{:.4},{},ok",
                b.centroid[0], b.centroid[1], b.area
            ),
            other => writeln!(csv, "{n},{file},,,,{}", other.name()),
        };
    }
    match &args.out {
        Some(out) => records::write_atomic(out, csv.as_bytes())
            .map_err(|e| Failure::output(format!("cannot write {}: {e}", out.display())))?,
        None => crate::out(&csv)?,
    }
    if failed == 0 {
        return Ok(());
    }
    Err(Failure::input(format!(
        "{failed} of {} frames not tracked: their rows' status is unreadable, too-large or size-differs (--stop-on-error stops at the first)",
        args.frames.len()
    )))
}

#[cfg(test)]
mod tests {
    use super::Status;
    use crate::frame_tables::TRACK_CSV;

    #[test]
    fn the_status_column_names_every_status() {
        let status = TRACK_CSV.iter().find(|c| c.name == "status").unwrap();
        for name in Status::NOT_TRACKED {
            assert!(
                status.what.contains(name),
                "{name} is not in {:?}",
                status.what
            );
        }
        for e in [
            vision::TrackError::LeftImage { centroid: [0.0; 2] },
            vision::TrackError::LeftRegion {
                region: vision::Roi::default(),
            },
            vision::TrackError::AreaChanged {
                previous: 1,
                current: 2,
                tolerance: 0.5,
            },
            vision::TrackError::ShapeChanged {
                previous: 1.0,
                current: 2.0,
                tolerance: 0.5,
            },
            vision::TrackError::NothingAboveThreshold { threshold: 1.0 },
        ] {
            assert!(status.what.contains(Status::Lost(e).name()));
        }
    }
}
