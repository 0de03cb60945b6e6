//! `cargo xtask vision`: how the target's size, the sensor's noise and bit depth and the
//! exposure affect the tracked centroid (spec 5); writes `docs/vision.md` and its figures.
//!
//! Every point is the RMS (and max) of |y_meas − y| over the same 400 random sub-pixel
//! positions (common random numbers across the swept values), for binary and
//! intensity-weighted moments.

use crate::write_figure;
use figures::{Figure, Legend, Line, Panel, Stroke, colors};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use vision::{RenderConfig, Renderer, Tracker, TrackerConfig, Weights};

/// Positions per point.
const POSITIONS: usize = 400;
/// Sensor of the studies: large enough for the largest disc and streak.
const SIZE: u32 = 160;

/// Deterministic uniform draws in [0, 1) (a 64-bit LCG, high bits).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// RMS and max centroid error, px.
#[derive(Debug, Clone, Copy, Default)]
struct Stat {
    rms: f64,
    max: f64,
}

/// One configuration's errors for both weightings; `reference` maps (y, ẏ) to the
/// position the centroid is compared with.
fn measure(
    config: RenderConfig,
    halo: u32,
    y_dot: [f64; 2],
    reference: impl Fn([f64; 2], [f64; 2]) -> [f64; 2],
) -> Result<[Stat; 2], String> {
    let mut r = Renderer::new(config).map_err(|e| e.to_string())?;
    let mut img = r.new_image();
    let mut rng = Lcg(0x5eed);
    let mut out = [Stat::default(); 2];
    let mut sq = [0.0; 2];
    let levels = (config.target_level, config.background_level);
    for k in 0..POSITIONS {
        let c = f64::from(SIZE) / 2.0;
        let y = [c + rng.next() - 0.5, c + rng.next() - 0.5];
        r.render(k as u64, y, y_dot, img.full(), &mut img)
            .map_err(|e| e.to_string())?;
        let truth = reference(y, y_dot);
        for (w, weights) in [Weights::Binary, Weights::Intensity]
            .into_iter()
            .enumerate()
        {
            let tc = TrackerConfig {
                weights,
                halo,
                ..TrackerConfig::for_levels(levels.0, levels.1)
            };
            let mut t = Tracker::new(tc, SIZE, SIZE).map_err(|e| e.to_string())?;
            let b = t
                .start(&img, y)
                .map_err(|e| format!("{config:?}: frame {k}: {e}"))?;
            let e = (b.centroid[0] - truth[0]).hypot(b.centroid[1] - truth[1]);
            sq[w] += e * e;
            out[w].max = out[w].max.max(e);
        }
    }
    for w in 0..2 {
        out[w].rms = (sq[w] / POSITIONS as f64).sqrt();
    }
    Ok(out)
}

fn base() -> RenderConfig {
    RenderConfig {
        width: SIZE,
        height: SIZE,
        seed: 17,
        ..RenderConfig::default()
    }
}

fn still(y: [f64; 2], _: [f64; 2]) -> [f64; 2] {
    y
}

/// A study: its name, swept values and each value's [binary, intensity] errors.
struct Study {
    id: &'static str,
    title: &'static str,
    x_label: &'static str,
    values: Vec<f64>,
    stats: Vec<[Stat; 2]>,
    /// Extra series (label, values), e.g. the error to the end-of-exposure position.
    extra: Vec<(String, Vec<f64>)>,
    log_y: bool,
}

fn by_radius() -> Result<Study, String> {
    let values = vec![
        2.0, 3.0, 4.0, 5.0, 5.695, 7.0, 8.0, 10.0, 12.0, 16.0, 20.0, 25.0, 30.0,
    ];
    let stats = values
        .iter()
        .map(|&radius| measure(RenderConfig { radius, ..base() }, 1, [0.0; 2], still))
        .collect::<Result<_, _>>()?;
    Ok(Study {
        id: "radius",
        title: "centroid error against the disc's radius (8 bits, no noise)",
        x_label: "radius ρ (px)",
        values,
        stats,
        extra: vec![],
        log_y: true,
    })
}

fn by_noise() -> Result<Study, String> {
    let values = vec![0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0];
    let stats = values
        .iter()
        .map(|&read_noise| {
            measure(
                RenderConfig {
                    read_noise,
                    ..base()
                },
                1,
                [0.0; 2],
                still,
            )
        })
        .collect::<Result<_, _>>()?;
    Ok(Study {
        id: "noise",
        title: "centroid error against read noise (ρ = 5.695 px, 8 bits, I_t − I_b = 190)",
        x_label: "read noise σ_r (grey levels)",
        values,
        stats,
        extra: vec![],
        log_y: false,
    })
}

fn by_bits() -> Result<Study, String> {
    let values = vec![2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 16.0];
    let stats = values
        .iter()
        .map(|&b| {
            // the same scene: levels at 220/255 and 30/255 of full scale
            let full = f64::from((1u32 << b as u32) - 1);
            let config = RenderConfig {
                bits: b as u8,
                target_level: 220.0 / 255.0 * full,
                background_level: 30.0 / 255.0 * full,
                ..base()
            };
            measure(config, 1, [0.0; 2], still)
        })
        .collect::<Result<_, _>>()?;
    Ok(Study {
        id: "bits",
        title: "centroid error against bit depth (ρ = 5.695 px, no noise)",
        x_label: "bits per pixel",
        values,
        stats,
        extra: vec![],
        log_y: true,
    })
}

fn by_exposure() -> Result<Study, String> {
    let speed = 300.0;
    let y_dot = [speed * 0.8, speed * 0.6];
    let values_ms = vec![0.0, 1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0];
    let mut stats = vec![];
    let mut end = vec![];
    for &ms in &values_ms {
        let exposure = ms * 1e-3;
        let config = RenderConfig { exposure, ..base() };
        let halo = 2 + (speed * exposure / 2.0).ceil() as u32;
        stats.push(measure(config, halo, y_dot, |y, v| {
            [y[0] - v[0] * exposure / 2.0, y[1] - v[1] * exposure / 2.0]
        })?);
        end.push(measure(config, halo, y_dot, still)?[1].rms);
    }
    Ok(Study {
        id: "exposure",
        title: "centroid error against exposure (ρ = 5.695 px, |ẏ| = 300 px/s)",
        x_label: "exposure T_e (ms)",
        values: values_ms,
        stats,
        extra: vec![("intensity, to y(t_n) (RMS)".into(), end)],
        log_y: true,
    })
}

fn figure(s: &Study, dir: &Path) -> Result<(), String> {
    let tf = |v: f64| if s.log_y { v.max(1e-6).log10() } else { v };
    let series = |w: usize, pick: fn(&Stat) -> f64| -> Vec<(f64, f64)> {
        s.values
            .iter()
            .zip(&s.stats)
            .map(|(&x, st)| (x, tf(pick(&st[w]))))
            .collect()
    };
    let mut lines = vec![];
    for (w, name, color) in [
        (0, "binary", colors::VERMILLION),
        (1, "intensity", colors::BLUE),
    ] {
        lines.push(Line {
            label: format!("{name}, RMS"),
            points: series(w, |st| st.rms),
            color,
            stroke: Stroke::Solid,
            width: 2,
        });
        lines.push(Line {
            label: format!("{name}, max"),
            points: series(w, |st| st.max),
            color,
            stroke: Stroke::Dashed,
            width: 1,
        });
    }
    for (label, ys) in &s.extra {
        lines.push(Line {
            label: label.clone(),
            points: s.values.iter().zip(ys).map(|(&x, &y)| (x, tf(y))).collect(),
            color: colors::GREEN,
            stroke: Stroke::Dotted,
            width: 2,
        });
    }
    let (y_label, hline) = if s.log_y {
        (
            "log10 of |y_meas − y| (px)",
            (tf(0.01), "0.01 px".to_string()),
        )
    } else {
        ("|y_meas − y| (px)", (0.05, "0.05 px".to_string()))
    };
    write_figure(
        &Figure {
            name: format!("vision-{}", s.id),
            size: (1000, 600),
            panels: vec![Panel {
                caption: s.title.into(),
                x_label: crate::subscripted(s.x_label),
                y_label: y_label.into(),
                lines,
                hlines: vec![hline],
                invert_y: false,
                equal_aspect: false,
                x_range: None,
                log_y: false,
                legend: Legend::default(),
            }],
        },
        dir,
    )
    .map(|_| ())
}

fn table(s: &Study) -> String {
    let mut t = format!(
        "| {} | binary RMS | binary max | intensity RMS | intensity max |",
        s.x_label
    );
    for (label, _) in &s.extra {
        let _ = write!(t, " {label} |");
    }
    t += "\n|---|---|---|---|---|";
    for _ in &s.extra {
        t += "---|";
    }
    t += "\n";
    for (k, (&x, st)) in s.values.iter().zip(&s.stats).enumerate() {
        let _ = write!(
            t,
            "| {x} | {:.4} | {:.4} | {:.4} | {:.4} |",
            st[0].rms, st[0].max, st[1].rms, st[1].max
        );
        for (_, ys) in &s.extra {
            let _ = write!(t, " {:.4} |", ys[k]);
        }
        t += "\n";
    }
    t
}

const INTRO: &str = "\
# What the camera sees: the tracked centroid

*Generated by `cargo xtask vision` (crates `vision` and `xtask/src/vision.rs`); do not edit by hand.*

Spec section 5 replaces the exact projection y of (3) by what a camera and a blob tracker
measure: a disc of radius ρ = α_λ r_t px centred at y is rendered with exact pixel coverage
(`vision::coverage`), averaged over the exposure [t_n − T_e, t_n], optionally defocused,
with shot noise (variance I/g_e) and read noise (σ_r), clipped and rounded to the sensor's
bits; the tracker (`vision::Tracker`, the role of ViSP's `vpDot2`) thresholds at
T = (I_t + I_b)/2, takes the 8-connected component containing the last centroid and
returns its centroid with binary (w = 1) or intensity (w = max(I − I_b, 0), on the
component and a rim of `halo` pixels) weights. The centre of the top-left pixel is (0, 0).

Each row below is the RMS and the max of |y_meas − y| over the same 400 random sub-pixel
positions; defaults are the spec's (I_t = 220, I_b = 30, 8 bits, ρ = 5.695 px: a 1 cm
target seen by the default camera, α_λ = 569.5 px/m).

## Findings

";

/// Runs the studies into `out` (`docs/`): `vision.md` and `figures/vision-*.{svg,png}`.
pub fn run(out: &Path) -> Result<Vec<PathBuf>, String> {
    let fig_dir = out.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(|e| e.to_string())?;
    let studies = [by_radius()?, by_noise()?, by_bits()?, by_exposure()?];
    let mut md = INTRO.to_string();
    let find = |id: &str| studies.iter().find(|s| s.id == id);
    if let Some(s) = find("radius") {
        let at = |r: f64| s.values.iter().position(|&v| v == r).map(|k| s.stats[k]);
        if let (Some(r4), Some(r20)) = (at(4.0), at(20.0)) {
            let _ = writeln!(
                md,
                "- Without noise the error is pixel quantisation (and 8-bit rounding) alone. Intensity \
                 weights: RMS {:.4} px at ρ = 4, {:.4} px at ρ = 20 (max {:.4} px over ρ ∈ [4, 20] \
                 in the table); binary weights are {:.0}–{:.0}× worse: RMS {:.3} px at ρ = 4, {:.3} px at ρ = 20.",
                r4[1].rms,
                r20[1].rms,
                s.values
                    .iter()
                    .zip(&s.stats)
                    .filter(|(v, _)| (4.0..=20.0).contains(*v))
                    .map(|(_, st)| st[1].max)
                    .fold(0.0, f64::max),
                (r20[0].rms / r20[1].rms).min(r4[0].rms / r4[1].rms),
                (r20[0].rms / r20[1].rms).max(r4[0].rms / r4[1].rms),
                r4[0].rms,
                r20[0].rms
            );
        }
    }
    if let Some(s) = find("noise")
        && let Some(k) = s.values.iter().position(|&v| v == 3.0)
    {
        {
            let _ = writeln!(
                md,
                "- Read noise σ_r = 3 grey levels: intensity RMS {:.4} px (max {:.4} px), binary RMS {:.4} px; \
                 the intensity error grows about linearly with σ_r, the binary one is dominated by quantisation \
                 until σ_r is a sizeable share of I_t − I_b.",
                s.stats[k][1].rms, s.stats[k][1].max, s.stats[k][0].rms
            );
        }
    }
    if let Some(s) = find("bits")
        && let (Some(k4), Some(k8)) = (
            s.values.iter().position(|&v| v == 4.0),
            s.values.iter().position(|&v| v == 8.0),
        )
    {
        {
            let _ = writeln!(
                md,
                "- Bit depth (no noise): intensity RMS {:.4} px at 4 bits, {:.4} px at 8 bits; beyond 8 bits \
                 the error is the pixel-quantisation floor. Binary weights ignore grey levels and do not improve.",
                s.stats[k4][1].rms, s.stats[k8][1].rms
            );
        }
    }
    if let Some(s) = find("exposure") {
        let last = s.values.len() - 1;
        let _ = writeln!(
            md,
            "- Exposure (spec 5.3): against y(t_n − T_e/2) the intensity error stays at the quantisation floor \
             (RMS {:.4} px at T_e = {} ms), while against y(t_n) it is the latency |ẏ| T_e/2 \
             ({:.3} px at {} ms): the exposure acts as a delay of T_e/2. The intensity halo grows with the \
             streak (2 + ⌈|ẏ| T_e/2⌉ rings); binary weights stay at their quantisation level.",
            s.stats[last][1].rms, s.values[last], s.extra[0].1[last], s.values[last]
        );
    }
    md += "\n";
    for s in &studies {
        figure(s, &fig_dir)?;
        let _ = write!(
            md,
            "## {}\n\n![{}](figures/vision-{}.svg)\n\n*{} ([PNG](figures/vision-{}.png))*\n\n{}\n",
            capitalise(s.title),
            s.title,
            s.id,
            if s.log_y {
                "Solid: RMS; dashed: max over 400 positions; log scale."
            } else {
                "Solid: RMS; dashed: max over 400 positions."
            },
            s.id,
            table(s)
        );
    }
    md += &crate::vision_loop::section(&fig_dir)?;
    md += "## Using it\n\n\
        - In code: `vision::Renderer` and `vision::Tracker`, or `vision::Pipeline` (render the region \
        the tracker reads, then track; a loss is a `vision::TrackError`: left-image, left-region, \
        area-changed, shape-changed, nothing-above-threshold); in the simulator, `sim::ImagePipeline` \
        is that pipeline as a `FramePipeline` (a loss stops the run as `target-lost`).\n\
        - In a scenario: `camera.pipeline = \"image\"` with the `[target]` (r_t, I_t, I_b) and `[image]` \
        (bits, exposure, defocus, gain, read noise, threshold, weights, margins, tolerances) sections; \
        `amca scenario` prints them with their defaults, `scenarios/paper-image.toml` is an example.\n\
        - `amca render SCENARIO [--every N] [--frames DIR] [--out RUN_DIR]` runs the scenario and writes \
        the frames its camera saw as PNG, with `frames.csv` (frame, t, file, true and measured centroid), \
        in `RUN_DIR/frames` (default: a new run folder `runs/<scenario>-<n>`); `amca track` on those PNGs finds the loop's centroids again.\n\
        - On files: `amca track FRAME... [--seed U,V] [--weights binary|intensity] [--threshold T] [--halo N] \
        [--max-frame-bytes N] [--stop-on-error] [--out FILE]` writes `index,file,u,v,area,status`. Each file \
        is read once, front to back, so pipes and FIFOs work (`amca track /dev/stdin`); a frame's decoded \
        size from its header (width × height × channels × bytes per sample) above `--max-frame-bytes` \
        (1 GiB) is refused before it is allocated, and no file is read beyond 4 × that + 1 MiB. A frame \
        that cannot be read is a row with status `unreadable`, `too-large` or `size-differs` (empty \
        values), the others are tracked, and the exit code is 2; `--stop-on-error` stops at the first \
        such frame instead, with no CSV.\n\
        - Halo: with intensity weights and motion blur or defocus, use `halo` ≈ 2 + |ẏ| T_e/2 + 3σ_b px \
        so the soft rim is counted.\n";
    let path = out.join("vision.md");
    records::write_atomic(&path, md.as_bytes()).map_err(|e| e.to_string())?;
    Ok(vec![path])
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}
