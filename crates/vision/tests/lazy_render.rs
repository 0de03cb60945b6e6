//! The pipeline renders only what the tracker reads (the region of interest, widening on
//! demand). That must change nothing: frame for frame, it gives exactly what rendering the
//! whole sensor and tracking in it gives — the same blob, bit for bit, or the same error —
//! including jumps out of the region of interest, out of the search region and out of the
//! image, with noise, blur and defocus, and with the tracker's settings varied (Otsu's
//! threshold, an estimated background, binary weights, small margins, no or an unbounded
//! wider search, more halo rings).

use proptest::prelude::*;
use vision::{
    Background, Pipeline, RenderConfig, Renderer, Threshold, TrackError, Tracker, TrackerConfig,
    Weights,
};

/// The reference: every frame rendered over the whole sensor, then `start` or `track`.
struct Full {
    renderer: Renderer,
    tracker: Tracker,
    image: vision::Image,
}

impl Full {
    fn new(render: RenderConfig, track: TrackerConfig) -> Self {
        let renderer = Renderer::new(render).unwrap();
        let image = renderer.new_image();
        Self {
            renderer,
            tracker: Tracker::new(track, render.width, render.height).unwrap(),
            image,
        }
    }
    fn measure(
        &mut self,
        n: u64,
        y: [f64; 2],
        y_dot: [f64; 2],
    ) -> Result<vision::Blob, TrackError> {
        let full = self.image.full();
        if self
            .renderer
            .render(n, y, y_dot, full, &mut self.image)
            .is_err()
        {
            return Err(TrackError::LeftImage { centroid: y });
        }
        if self.tracker.last().is_none() {
            self.tracker.start(&self.image, y)
        } else {
            self.tracker.track(&self.image)
        }
    }
}

fn config(radius: f64, noise: bool, exposure: f64, defocus: f64, seed: u64) -> RenderConfig {
    RenderConfig {
        width: 320,
        height: 240,
        radius,
        read_noise: if noise { 3.0 } else { 0.0 },
        gain: if noise { 8.0 } else { 0.0 },
        exposure,
        defocus,
        seed,
        ..RenderConfig::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn rendering_only_what_is_read_changes_nothing(
        radius in 2.0f64..14.0,
        noise in any::<bool>(),
        exposure in prop_oneof![Just(0.0), 0.0f64..0.02],
        defocus in prop_oneof![Just(0.0), 0.0f64..1.5],
        seed in any::<u64>(),
        settings in any::<u8>(),
        start in (40.0f64..280.0, 40.0f64..200.0),
        steps in proptest::collection::vec((-30.0f64..30.0, -30.0f64..30.0, 0u8..10), 1..40),
    ) {
        let render = config(radius, noise, exposure, defocus, seed);
        let base = TrackerConfig::default();
        let track = TrackerConfig {
            halo: 1 + (3.0 * defocus).ceil() as u32 + u32::from(settings % 3 == 2),
            threshold: if settings % 4 == 1 {
                Threshold::Otsu { min_contrast: 20.0 }
            } else {
                base.threshold
            },
            background: if settings % 5 == 3 { Background::Estimate } else { base.background },
            weights: if settings % 7 == 4 { Weights::Binary } else { base.weights },
            margin: [8, 2, 3, 12][usize::from(settings % 4)],
            search_margin: [Some(64), Some(0), None, Some(5)][usize::from(settings / 4 % 4)],
            ..base
        };
        let mut lazy = Pipeline::new(render, track).unwrap();
        let mut full = Full::new(render, track);
        let mut y = [start.0, start.1];
        for (n, (du, dv, kind)) in steps.into_iter().enumerate() {
            // mostly small moves; sometimes a jump past the region of interest or the
            // search region (and out of the image)
            let scale = match kind { 0 => 4.0, 1 => 10.0, _ => 0.3 };
            let y_dot = [du * scale * 33.0, dv * scale * 33.0];
            y = [y[0] + du * scale, y[1] + dv * scale];
            let a = lazy.measure(n as u64, y, y_dot);
            let b = full.measure(n as u64, y, y_dot);
            // compared as printed: every f64 in shortest round-trip form, NaN equal to NaN
            prop_assert_eq!(format!("{a:?}"), format!("{b:?}"), "frame {} at ({}, {})", n, y[0], y[1]);
            if a.is_err() {
                break;
            }
        }
    }
}
