//! Camera pipelines (what turns the true image of the target into the measured feature)
//! and the camera clock of spec 2.2 step 1 (frames on their own schedule, delivered after
//! a latency and held).

use crate::{MAX_LATENCY_FRAMES, SimError};
use nalgebra::Vector2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The true image of the target at a capture instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueImage {
    /// The true projection y of (3), px.
    pub y: Vector2<f64>,
    /// Its rate ẏ of (5), px/s (for exposure blur).
    pub y_dot: Vector2<f64>,
}

/// A camera pipeline: from the true image of frame `frame` captured at `t` to the measured
/// feature. Called once per frame, in order.
pub trait FramePipeline: Send + std::fmt::Debug {
    /// The feature the camera delivers for this frame, px, or why it could not.
    fn measure(&mut self, frame: u64, t: f64, truth: &TrueImage) -> Result<Vector2<f64>, SimError>;
}

/// The geometric pipeline (the default): the exact projection, plus optional Gaussian
/// pixel noise (seeded by the scenario's seed, drawn frame after frame) and rounding to
/// whole pixels.
#[derive(Debug, Clone)]
pub struct GeometricPipeline {
    pixel_sigma: f64,
    quantization: bool,
    rng: ChaCha8Rng,
}

impl GeometricPipeline {
    /// Noise σ (px), rounding, and the seed of the noise.
    pub fn new(pixel_sigma: f64, quantization: bool, seed: u64) -> Self {
        Self {
            pixel_sigma,
            quantization,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }
}

impl FramePipeline for GeometricPipeline {
    #[inline]
    fn measure(&mut self, _: u64, t: f64, truth: &TrueImage) -> Result<Vector2<f64>, SimError> {
        let mut y = truth.y;
        if self.pixel_sigma > 0.0 {
            for v in y.iter_mut() {
                let n: f64 = StandardNormal.sample(&mut self.rng);
                *v += self.pixel_sigma * n;
            }
        }
        if self.quantization {
            y = y.map(f64::round);
        }
        if !(y[0].is_finite() && y[1].is_finite()) {
            return Err(SimError::NonFinite {
                t,
                what: "measured image feature (pixel noise)",
                value: [y[0], y[1]],
            });
        }
        Ok(y)
    }
}

const RING: usize = MAX_LATENCY_FRAMES as usize + 1;

/// The camera's clock: frame n is due at the first control instant t_k ≥ n/f − 1e-9 s;
/// frames are delivered `latency` frames late and held in between.
#[derive(Debug)]
pub(crate) struct CameraClock {
    frame_rate: f64,
    latency: u64,
    frames: [(f64, Vector2<f64>); RING],
    count: u64,
    pipeline: Box<dyn FramePipeline>,
}

impl CameraClock {
    pub(crate) fn new(frame_rate: f64, latency: u32, pipeline: Box<dyn FramePipeline>) -> Self {
        Self {
            frame_rate,
            latency: u64::from(latency),
            frames: [(0.0, Vector2::zeros()); RING],
            count: 0,
            pipeline,
        }
    }

    /// Whether a frame is due at t (spec 2.2 step 1).
    #[inline]
    pub(crate) fn due(&self, t: f64) -> bool {
        t >= self.count as f64 / self.frame_rate - 1e-9
    }

    /// Captures the frame due at t.
    #[inline]
    pub(crate) fn capture(&mut self, t: f64, truth: &TrueImage) -> Result<(), SimError> {
        let y = self.pipeline.measure(self.count, t, truth)?;
        self.frames[(self.count % RING as u64) as usize] = (t, y);
        self.count += 1;
        Ok(())
    }

    /// The frame delivered now (capture time, y): captured `latency` frames ago (the first
    /// frame until that many exist).
    #[inline]
    pub(crate) fn delivered(&self) -> (f64, Vector2<f64>) {
        let newest = self.count - 1;
        let idx = newest.saturating_sub(self.latency);
        self.frames[(idx % RING as u64) as usize]
    }
}
