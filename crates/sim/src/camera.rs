//! Camera pipelines (what turns the true image of the target into the measured feature)
//! and the camera clock of spec 2.2 step 1 (frames on their own schedule, delivered after
//! a latency and held).

use crate::SimError;
use nalgebra::Vector2;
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
            rng: crate::random::stream(seed, 0),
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

/// Largest camera latency the clock holds, in frames.
pub const MAX_LATENCY_FRAMES: u32 = 15;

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

/// One frame as the camera captured it: what `amca render` needs to draw it again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameRecord {
    /// The frame index n.
    pub frame: u64,
    /// Its capture time t_n, s.
    pub t: f64,
    /// The true image of the target at t_n.
    pub truth: TrueImage,
    /// The feature the pipeline measured (`None`: the frame failed, e.g. the target was lost).
    pub measured: Option<Vector2<f64>>,
}

/// A shared log of every `every`-th frame a run's camera captures (frames 0, N, 2N, …; the
/// last frame is also kept), filled by [`FrameLog::wrap`]ped pipelines; at most `max`
/// frames are kept (the caller bounds it before the run, from the scenario's duration).
#[derive(Debug, Clone)]
pub struct FrameLog {
    every: u64,
    max: usize,
    frames: std::sync::Arc<std::sync::Mutex<Vec<FrameRecord>>>,
}

impl FrameLog {
    /// A log of every `every`-th frame (at least 1), holding at most `max` frames.
    pub fn new(every: u64, max: usize) -> Self {
        Self {
            every: every.max(1),
            max,
            frames: std::sync::Arc::default(),
        }
    }

    /// `pipeline`, logging the frames it measures into this log.
    pub fn wrap(&self, pipeline: Box<dyn FramePipeline>) -> Box<dyn FramePipeline> {
        Box::new(Logged {
            inner: pipeline,
            log: self.clone(),
        })
    }

    /// The frames logged so far.
    pub fn frames(&self) -> Vec<FrameRecord> {
        self.frames.lock().map(|f| f.clone()).unwrap_or_default()
    }

    fn push(&self, r: FrameRecord) {
        if let Ok(mut f) = self.frames.lock() {
            // keep the latest frame at the end even when it is not an every-th one
            if let Some(last) = f.last()
                && last.frame % self.every != 0
            {
                f.pop();
            }
            if f.len() < self.max {
                f.push(r);
            }
        }
    }
}

#[derive(Debug)]
struct Logged {
    inner: Box<dyn FramePipeline>,
    log: FrameLog,
}

impl FramePipeline for Logged {
    fn measure(&mut self, frame: u64, t: f64, truth: &TrueImage) -> Result<Vector2<f64>, SimError> {
        let y = self.inner.measure(frame, t, truth);
        self.log.push(FrameRecord {
            frame,
            t,
            truth: *truth,
            measured: y.as_ref().ok().copied(),
        });
        y
    }
}
