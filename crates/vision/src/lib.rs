//! # vision: what the camera sees
//!
//! Spec section 5: the image side of the visual servo. [`Renderer`] forms frames of the
//! target — a disc of radius ρ = α_λ r_t px centred at the projection y of (3) — and
//! [`Tracker`] extracts its centroid from them, as a real camera and blob tracker would:
//!
//! ```text
//! I(i, j) = I_b + (I_t − I_b) · A(i, j)                          (spec 5.1)
//! y_meas  = Σ w(i, j) (i, j) / Σ w(i, j)                          (spec 5.2)
//! ```
//!
//! A(i, j) is the exact fraction of pixel (i, j) inside the disc ([`coverage`]), averaged
//! over the exposure [t_n − T_e, t_n] (motion blur), optionally blurred by a Gaussian of
//! σ_b px, then shot noise (variance I/g_e), read noise (σ_r), clipping to
//! [0, 2^bits − 1] and rounding. Pixel (i, j) covers [i − ½, i + ½] × [j − ½, j + ½]: the
//! centre of the top-left pixel is (0, 0).
//!
//! | symbol | identifier |
//! |---|---|
//! | ρ, I_t, I_b, T_e, σ_b, g_e, σ_r, bits | fields of [`RenderConfig`] |
//! | A(i, j) | [`coverage::pixel_coverage`] |
//! | T, w (binary or intensity) | [`TrackerConfig::threshold`], [`Weights`] |
//! | y_meas, m00, μ20, μ11, μ02 | fields of [`Blob`] |
//!
//! The tracker plays the role of ViSP's `vpDot2`: a threshold ((I_t + I_b)/2 by default,
//! or Otsu's from the region's histogram), the 8-connected component containing the last
//! centroid (or the one nearest to it), binary or intensity-weighted moments, a region of
//! interest that follows the target with a margin and a wider search when it is not there.
//! Losing the target is a typed [`TrackError`].
//!
//! Both types allocate their buffers once, when they are made; rendering and tracking a
//! frame allocate nothing. The core reads no file and no clock; PNG/PGM reading and
//! writing live in [`io`] behind the `io` feature.
//!
//! ## Example
//!
//! ```
//! use vision::{RenderConfig, Renderer, Tracker, TrackerConfig};
//!
//! let config = RenderConfig { width: 128, height: 96, radius: 6.0, ..RenderConfig::default() };
//! let mut renderer = Renderer::new(config).unwrap();
//! let mut image = renderer.new_image();
//! let y = [40.3, 50.7];
//! renderer.render(0, y, [0.0, 0.0], image.full(), &mut image).unwrap();
//!
//! let mut tracker = Tracker::new(TrackerConfig::default(), 128, 96).unwrap();
//! let blob = tracker.start(&image, [40.0, 51.0]).unwrap();
//! assert!((blob.centroid[0] - y[0]).abs() < 0.01 && (blob.centroid[1] - y[1]).abs() < 0.01);
//!
//! // the disc moves; the tracker follows it inside its region of interest
//! renderer.render(1, [42.0, 49.5], [0.0, 0.0], image.full(), &mut image).unwrap();
//! let blob = tracker.track(&image).unwrap();
//! assert!((blob.centroid[0] - 42.0).abs() < 0.01);
//! ```

pub mod coverage;
mod image;
#[cfg(feature = "io")]
pub mod io;
mod pipeline;
mod render;
mod track;

pub use image::{Image, MAX_PIXELS, Roi};
pub use pipeline::Pipeline;
pub use render::{
    MAX_EXPOSURE_SAMPLES, RenderConfig, Renderer, inverse_normal_cdf, normal_quantiles,
};
pub use track::{
    Background, Blob, Polarity, Threshold, TrackError, Tracker, TrackerConfig, Weights,
    otsu_threshold,
};

use core::fmt;

/// A bad setting or argument, naming the field.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Error {
    /// `field` has a value that cannot be used.
    Invalid {
        /// The field or argument.
        field: &'static str,
        /// Why.
        reason: String,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Invalid { field, reason } => write!(f, "{field}: {reason}"),
        }
    }
}

impl std::error::Error for Error {}
