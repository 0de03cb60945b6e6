//! The image pipeline of spec 5 as a [`FramePipeline`]: frame due → render → track → y.

use crate::SimError;
use crate::camera::{FramePipeline, TrueImage};
use nalgebra::Vector2;
use vision::{Pipeline, RenderConfig, TrackerConfig};

/// Renders each frame from the true projection and image velocity (exposure blur, defocus,
/// noise seeded by the render configuration's seed and the frame index) and tracks the
/// target's centroid in it (`vision::Pipeline`: only the region the tracker reads is
/// rendered). A lost target is [`SimError::TargetLost`] with the tracker's cause.
#[derive(Debug, Clone)]
pub struct ImagePipeline {
    pipeline: Pipeline,
}

impl ImagePipeline {
    /// The renderer's and the tracker's settings (validated here).
    pub fn new(render: RenderConfig, track: TrackerConfig) -> Result<Self, vision::Error> {
        Ok(Self {
            pipeline: Pipeline::new(render, track)?,
        })
    }

    /// The last frame (only the region rendered for it is current).
    pub fn image(&self) -> &vision::Image {
        self.pipeline.image()
    }
}

impl FramePipeline for ImagePipeline {
    fn measure(&mut self, frame: u64, t: f64, truth: &TrueImage) -> Result<Vector2<f64>, SimError> {
        let y = [truth.y[0], truth.y[1]];
        let y_dot = [truth.y_dot[0], truth.y_dot[1]];
        match self.pipeline.measure(frame, y, y_dot) {
            Ok(b) => Ok(Vector2::new(b.centroid[0], b.centroid[1])),
            Err(source) => Err(SimError::TargetLost { t, frame, source }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measures_the_centroid_and_reports_a_loss_with_its_time() {
        let render = RenderConfig {
            read_noise: 3.0,
            seed: 1,
            ..RenderConfig::default()
        };
        let mut p = ImagePipeline::new(render, TrackerConfig::default()).unwrap();
        for n in 0..50u64 {
            let t = n as f64 / 33.0;
            let truth = TrueImage {
                y: Vector2::new(400.0 + 60.0 * t, 500.0 - 30.0 * t),
                y_dot: Vector2::new(60.0, -30.0),
            };
            let y = p.measure(n, t, &truth).unwrap();
            assert!((y - truth.y).norm() < 0.05, "frame {n}: {y} vs {}", truth.y);
        }
        let gone = TrueImage {
            y: Vector2::new(-50.0, -50.0),
            y_dot: Vector2::zeros(),
        };
        let e = p.measure(50, 1.5, &gone).unwrap_err();
        assert_eq!(e.cause(), crate::FailureCause::TargetLost);
        assert_eq!(e.time(), 1.5);
        assert!(e.to_string().contains("frame 50"), "{e}");
    }
}
