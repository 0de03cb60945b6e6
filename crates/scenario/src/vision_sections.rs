//! `camera.pipeline`, `[target]` and `[image]`: how frames become the measured feature
//! (spec 5). The geometric pipeline (the default) is the exact projection (3) with the
//! optional pixel noise of `[noise]`; the image pipeline renders each frame of the target
//! disc (spec 5.1) and tracks its centroid (spec 5.2).

use crate::report::Report;
use camera_model::CameraParams;
use serde::{Deserialize, Serialize};
use vision::{Background, Polarity, RenderConfig, Threshold, TrackerConfig, Weights};

/// Which pipeline turns the true image into the measured feature.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PipelineKind {
    /// The exact projection (3), plus `[noise]` pixel noise and rounding (the default).
    #[default]
    Geometric,
    /// Rendered frames of the `[target]` disc as `[image]` describes the sensor, tracked.
    Image,
}

/// `[camera]`: the true camera (the fields of [`CameraParams`], written flat in the table)
/// plus `pipeline`.
///
/// Read through a TOML table, as `[robot]` is: `pipeline` is taken out and the rest
/// deserialized as [`CameraParams`], which rejects unknown keys.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(try_from = "toml::Table", into = "toml::Table")]
pub struct CameraSection {
    /// The camera's geometry and rate.
    pub params: CameraParams,
    /// How frames are measured (default geometric).
    pub pipeline: PipelineKind,
}

impl std::ops::Deref for CameraSection {
    type Target = CameraParams;
    fn deref(&self) -> &CameraParams {
        &self.params
    }
}

impl std::ops::DerefMut for CameraSection {
    fn deref_mut(&mut self) -> &mut CameraParams {
        &mut self.params
    }
}

impl TryFrom<toml::Table> for CameraSection {
    type Error = String;

    fn try_from(mut table: toml::Table) -> Result<Self, String> {
        let pipeline = match table.remove("pipeline") {
            None => PipelineKind::default(),
            Some(toml::Value::String(s)) => match s.as_str() {
                "geometric" => PipelineKind::Geometric,
                "image" => PipelineKind::Image,
                other => {
                    return Err(format!(
                        "camera.pipeline: unknown pipeline `{}`, expected `geometric` or `image`",
                        crate::input::excerpt(other, 64)
                    ));
                }
            },
            Some(other) => {
                return Err(format!(
                    "camera.pipeline: expected a string (`geometric` or `image`), found {}",
                    other.type_str()
                ));
            }
        };
        let params = CameraParams::deserialize(toml::Value::Table(table))
            .map_err(|e| crate::input::section_error("camera", &e, &["pipeline"]))?;
        Ok(Self { params, pipeline })
    }
}

impl From<CameraSection> for toml::Table {
    fn from(c: CameraSection) -> Self {
        let mut table = toml::Table::try_from(c.params).unwrap_or_default();
        let name = match c.pipeline {
            PipelineKind::Geometric => "geometric",
            PipelineKind::Image => "image",
        };
        table.insert("pipeline".into(), toml::Value::String(name.into()));
        table
    }
}

/// `[target]`: the disc on the end-effector (spec 5.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TargetSection {
    /// r_t: the disc's radius, m (default 0.01); it images to ρ = α_λ r_t px.
    pub radius: f64,
    /// I_t: the target's grey level (default 220).
    pub level: f64,
    /// I_b: the background's grey level (default 30).
    pub background: f64,
}

impl Default for TargetSection {
    fn default() -> Self {
        Self {
            radius: 0.01,
            level: 220.0,
            background: 30.0,
        }
    }
}

/// How the tracker's threshold is chosen: `"midpoint"` ((I_t + I_b)/2, spec 5.2), `"otsu"`
/// (from the region's histogram every frame) or a grey level.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(try_from = "toml::Value", into = "toml::Value")]
pub enum ThresholdSpec {
    /// T = (I_t + I_b)/2 (the default).
    #[default]
    Midpoint,
    /// Otsu's threshold of the search region, every frame.
    Otsu,
    /// A fixed grey level.
    Level(f64),
}

impl TryFrom<toml::Value> for ThresholdSpec {
    type Error = String;
    fn try_from(v: toml::Value) -> Result<Self, String> {
        match v {
            toml::Value::String(s) if s == "midpoint" => Ok(Self::Midpoint),
            toml::Value::String(s) if s == "otsu" => Ok(Self::Otsu),
            toml::Value::Float(x) => Ok(Self::Level(x)),
            toml::Value::Integer(x) => Ok(Self::Level(x as f64)),
            other => Err(format!(
                "image.threshold: expected `midpoint`, `otsu` or a grey level, found {}",
                match &other {
                    toml::Value::String(s) => format!("`{}`", crate::input::excerpt(s, 64)),
                    v => v.type_str().to_string(),
                }
            )),
        }
    }
}

impl From<ThresholdSpec> for toml::Value {
    fn from(t: ThresholdSpec) -> Self {
        match t {
            ThresholdSpec::Midpoint => toml::Value::String("midpoint".into()),
            ThresholdSpec::Otsu => toml::Value::String("otsu".into()),
            ThresholdSpec::Level(x) => toml::Value::Float(x),
        }
    }
}

/// Moment weights of the tracker (spec 5.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum WeightsSpec {
    /// w = max(I − I_b, 0) on the component and its halo (the default).
    #[default]
    Intensity,
    /// w = 1 on the component (what a blob tracker computes).
    Binary,
}

/// `[image]`: the sensor's recording of the target (spec 5.1) and the tracker (spec 5.2).
/// Used when `camera.pipeline = "image"` (and by `amca render`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImageSection {
    /// Bits per pixel, 1–16 (default 8).
    pub bits: u8,
    /// T_e: exposure time, s (default 0: instantaneous); at most one frame period.
    pub exposure: f64,
    /// Largest travel of the disc between sub-exposure samples, px (default 1/8).
    pub exposure_step: f64,
    /// σ_b: Gaussian defocus, px (default 0).
    pub defocus: f64,
    /// g_e: electrons per grey level; shot noise has variance I/g_e (default 0: none).
    pub gain: f64,
    /// σ_r: read noise, grey levels (default 0).
    pub read_noise: f64,
    /// The tracker's threshold (default `"midpoint"`).
    pub threshold: ThresholdSpec,
    /// With `threshold = "otsu"`: the smallest contrast of the two classes that counts as
    /// a target, grey levels (default 20).
    pub otsu_min_contrast: f64,
    /// Moment weights (default `"intensity"`).
    pub weights: WeightsSpec,
    /// I_b of intensity weights: known (`target.background`, the default) or estimated
    /// from the search region's border every frame.
    pub estimate_background: bool,
    /// The region of interest: the last blob's bounding box grown by this many px (default 8).
    pub margin: u32,
    /// The wider search when the target is not in the region: the region grown by this
    /// many px (default 64; 0: no wider search).
    pub search_margin: u32,
    /// Rings of pixels around the component that intensity weights include (default 1).
    pub halo: u32,
    /// Largest relative change of the blob's area between frames (default 0.5).
    pub area_tolerance: f64,
    /// Largest change of the blob's axis ratio between frames (default 0.3).
    pub shape_tolerance: f64,
}

impl Default for ImageSection {
    fn default() -> Self {
        let t = TrackerConfig::default();
        let r = RenderConfig::default();
        Self {
            bits: r.bits,
            exposure: r.exposure,
            exposure_step: r.exposure_step,
            defocus: r.defocus,
            gain: r.gain,
            read_noise: r.read_noise,
            threshold: ThresholdSpec::Midpoint,
            otsu_min_contrast: 20.0,
            weights: WeightsSpec::Intensity,
            estimate_background: false,
            margin: t.margin,
            search_margin: t.search_margin.unwrap_or(0),
            halo: t.halo,
            area_tolerance: t.area_tolerance,
            shape_tolerance: t.shape_tolerance,
        }
    }
}

/// The largest margin or search margin, px.
const MAX_MARGIN: u32 = 4096;

/// The smallest margin of the region of interest, px.
const MIN_MARGIN: u32 = 2;

/// The largest sensor the image pipeline renders, pixels (4096 × 4096: its buffers take
/// ≈ 24 bytes a pixel, 400 MB).
pub const MAX_IMAGE_PIXELS: u64 = 1 << 24;

/// The most rings of halo (the tracker's limit).
const MAX_HALO: u32 = 64;

/// The smallest disc the tracker is asked to follow, px of radius.
pub const MIN_TARGET_RADIUS_PX: f64 = 1.0;

/// The renderer's and the tracker's settings of a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageSettings {
    /// What the sensor records.
    pub render: RenderConfig,
    /// How the feature is extracted.
    pub track: TrackerConfig,
}

/// Validates `[target]` and `[image]` for a camera of `resolution` px seeing the disc at
/// `alpha_lambda` px/m and `frame_rate` Hz (when those are valid), reporting every bad
/// field under its path, and builds the renderer's and tracker's settings.
pub(crate) fn build_image_settings(
    target: &TargetSection,
    image: &ImageSection,
    camera: Option<(&CameraParams, f64)>,
    seed: u64,
    r: &mut Report,
) -> Option<ImageSettings> {
    let before = r.count();
    let bits_ok = (1..=16).contains(&image.bits);
    if !bits_ok {
        r.section("image")
            .bad("bits", format_args!("{}: must be 1 to 16", image.bits));
    }
    let max = if bits_ok {
        f64::from(((1u32 << image.bits) - 1) as u16)
    } else {
        f64::from(u16::MAX)
    };
    {
        let mut rt = r.section("target");
        rt.positive("radius", target.radius);
        for (key, v) in [("level", target.level), ("background", target.background)] {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                rt.bad(
                    key,
                    format_args!(
                        "{v}: must be a grey level in [0, {max}] (image.bits = {})",
                        image.bits
                    ),
                );
            }
        }
        if target.level.is_finite()
            && target.background.is_finite()
            && (target.level - target.background).abs() < 1.0
        {
            rt.bad(
                "level",
                format_args!(
                    "{} is within one grey level of target.background = {}: the target cannot be seen",
                    target.level, target.background
                ),
            );
        }
    }
    let mut ri = r.section("image");
    ri.non_negative("exposure", image.exposure);
    ri.positive("exposure_step", image.exposure_step);
    if ri.non_negative("defocus", image.defocus) && image.defocus > 64.0 {
        ri.bad(
            "defocus",
            format_args!("{} px: at most 64 px", image.defocus),
        );
    }
    ri.non_negative("gain", image.gain);
    ri.non_negative("read_noise", image.read_noise);
    if image.read_noise.is_finite() && image.read_noise > max {
        ri.bad(
            "read_noise",
            format_args!(
                "{}: more than the image's whole range ({max})",
                image.read_noise
            ),
        );
    }
    if let ThresholdSpec::Level(t) = image.threshold
        && !(t.is_finite() && (0.0..=max).contains(&t))
    {
        ri.bad(
            "threshold",
            format_args!("{t}: must be a grey level in [0, {max}]"),
        );
    }
    ri.non_negative("otsu_min_contrast", image.otsu_min_contrast);
    for (key, v) in [
        ("margin", image.margin),
        ("search_margin", image.search_margin),
    ] {
        if v > MAX_MARGIN {
            ri.bad(key, format_args!("{v} px: at most {MAX_MARGIN} px"));
        }
    }
    if image.margin < MIN_MARGIN {
        ri.bad(
            "margin",
            format_args!(
                "{} px: at least {MIN_MARGIN} px, so that the region of interest holds the blob with a ring around it (a blob that touches the region's edge is searched for again every frame)",
                image.margin
            ),
        );
    }
    if image.halo > MAX_HALO {
        ri.bad(
            "halo",
            format_args!("{} rings: at most {MAX_HALO}", image.halo),
        );
    }
    for (key, v) in [
        ("area_tolerance", image.area_tolerance),
        ("shape_tolerance", image.shape_tolerance),
    ] {
        if v.is_nan() || v < 0.0 {
            ri.bad(key, format_args!("{v}: must be ≥ 0 (inf for no check)"));
        }
    }
    let (params, alpha_lambda) = camera?;
    let pixels = u64::from(params.resolution[0]) * u64::from(params.resolution[1]);
    if pixels > MAX_IMAGE_PIXELS {
        r.section("camera").bad(
            "resolution",
            format_args!(
                "{} × {} px is more than the {MAX_IMAGE_PIXELS} pixels (4096 × 4096) the image pipeline renders",
                params.resolution[0], params.resolution[1]
            ),
        );
        return None;
    }
    let rho = alpha_lambda * target.radius;
    let side = f64::from(params.resolution[0].min(params.resolution[1]));
    if target.radius.is_finite() && target.radius > 0.0 && rho.is_finite() {
        if rho < MIN_TARGET_RADIUS_PX {
            r.section("target").bad(
                "radius",
                format_args!(
                    "{} m images to ρ = α_λ r_t = {rho:.3} px: at least {MIN_TARGET_RADIUS_PX} px",
                    target.radius
                ),
            );
        } else if rho > side / 4.0 {
            r.section("target").bad(
                "radius",
                format_args!(
                    "{} m images to ρ = α_λ r_t = {rho:.1} px: more than a quarter of the {side} px sensor",
                    target.radius
                ),
            );
        }
    }
    if params.frame_rate.is_finite()
        && params.frame_rate > 0.0
        && image.exposure.is_finite()
        && image.exposure > 1.0 / params.frame_rate
    {
        r.section("image").bad(
            "exposure",
            format_args!(
                "{} s is longer than a frame period (1/camera.frame_rate = {} s)",
                image.exposure,
                1.0 / params.frame_rate
            ),
        );
    }
    if r.count() > before {
        return None;
    }
    let render = RenderConfig {
        width: params.resolution[0],
        height: params.resolution[1],
        bits: image.bits,
        radius: rho,
        target_level: target.level,
        background_level: target.background,
        exposure: image.exposure,
        defocus: image.defocus,
        gain: image.gain,
        read_noise: image.read_noise,
        seed,
        exposure_step: image.exposure_step,
    };
    let track = TrackerConfig {
        threshold: match image.threshold {
            ThresholdSpec::Midpoint => Threshold::Fixed(0.5 * (target.level + target.background)),
            ThresholdSpec::Otsu => Threshold::Otsu {
                min_contrast: image.otsu_min_contrast,
            },
            ThresholdSpec::Level(t) => Threshold::Fixed(t),
        },
        polarity: if target.level >= target.background {
            Polarity::Bright
        } else {
            Polarity::Dark
        },
        weights: match image.weights {
            WeightsSpec::Intensity => Weights::Intensity,
            WeightsSpec::Binary => Weights::Binary,
        },
        background: if image.estimate_background {
            Background::Estimate
        } else {
            Background::Level(target.background)
        },
        margin: image.margin,
        search_margin: Some(image.search_margin),
        halo: image.halo,
        area_tolerance: image.area_tolerance,
        shape_tolerance: image.shape_tolerance,
    };
    // Whatever the renderer still refuses is reported here (the tracker's settings are
    // all checked above; building either would allocate its frame buffers).
    if let Err(e) = render.validate() {
        r.section("image").bad("", e);
        return None;
    }
    Some(ImageSettings { render, track })
}
