//! `amca track FRAME...`: the blob tracker of spec 5.2 on image files.

use crate::Failure;
use clap::{Args, ValueEnum};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use vision::io::read_image;
use vision::{Background, Image, Polarity, Threshold, Tracker, TrackerConfig, Weights};

/// Arguments of `amca track`.
#[derive(Args)]
pub struct TrackArgs {
    /// Image files (PNG, or PGM/PPM; 8 or 16 bit; colour is converted to grey), tracked
    /// in the order given.
    #[arg(required = true, value_name = "FRAME")]
    frames: Vec<PathBuf>,
    /// Start at the blob containing (or nearest to) pixel U,V of the first frame (the
    /// centre of the top-left pixel is 0,0). Default: the first frame's largest blob that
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
    /// Threshold, grey levels of the files. Default: Otsu's threshold of the first frame.
    #[arg(long, value_name = "T")]
    threshold: Option<f64>,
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

fn load(path: &Path) -> Result<Image, Failure> {
    read_image(path).map_err(|e| Failure::input(format!("cannot read frame {e}")))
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
    let first_path = &args.frames[0];
    let first = load(first_path)?;
    let border = border_median(&first);
    let threshold = match args.threshold {
        Some(t) => t,
        None => vision::otsu_threshold(&first, first.full()).ok_or_else(|| {
            Failure::input(format!(
                "{}: one grey level only, no blob to track (give --threshold)",
                first_path.display()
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
    let mut tracker = Tracker::new(config, first.width(), first.height())
        .map_err(|e| Failure::input(format!("{}: {e}", first_path.display())))?;
    let mut csv = crate::frame_tables::header(crate::frame_tables::TRACK_CSV) + "\n";
    for (n, path) in args.frames.iter().enumerate() {
        let img = if n == 0 { first.clone() } else { load(path)? };
        if (img.width(), img.height()) != (first.width(), first.height()) {
            return Err(Failure::input(format!(
                "{}: {} × {} px, the first frame {} is {} × {}",
                path.display(),
                img.width(),
                img.height(),
                first_path.display(),
                first.width(),
                first.height()
            )));
        }
        let result = match (tracker.last(), seed) {
            (Some(_), _) => tracker.track(&img),
            (None, Some(s)) => tracker.start(&img, s),
            (None, None) => tracker.start_largest(&img),
        };
        let file = csv_field(&path.display().to_string());
        // writing to a String cannot fail
        let _ = match result {
            Ok(b) => writeln!(
                csv,
                "{n},{file},{:.4},{:.4},{},ok",
                b.centroid[0], b.centroid[1], b.area
            ),
            Err(e) => writeln!(csv, "{n},{file},,,,{}", e.name()),
        };
    }
    match &args.out {
        Some(out) => records::write_atomic(out, csv.as_bytes())
            .map_err(|e| Failure::output(format!("cannot write {}: {e}", out.display())))?,
        None => print!("{csv}"),
    }
    Ok(())
}
