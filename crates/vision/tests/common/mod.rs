//! Shared helpers of the vision tests.
#![allow(dead_code)]

use vision::{Blob, Image, RenderConfig, Renderer, Tracker, TrackerConfig, Weights};

/// A renderer of a `w` × `h` sensor, disc of radius `radius`, other settings from `f`.
pub fn renderer(w: u32, h: u32, radius: f64, f: impl FnOnce(&mut RenderConfig)) -> Renderer {
    let mut c = RenderConfig {
        width: w,
        height: h,
        radius,
        ..RenderConfig::default()
    };
    f(&mut c);
    Renderer::new(c).unwrap()
}

/// Renders one frame of a still disc at `y` over the whole sensor.
pub fn frame(r: &mut Renderer, n: u64, y: [f64; 2]) -> Image {
    let mut img = r.new_image();
    r.render(n, y, [0.0, 0.0], img.full(), &mut img).unwrap();
    img
}

/// A tracker for the default levels and the given weights.
pub fn tracker(w: u32, h: u32, weights: Weights) -> Tracker {
    Tracker::new(
        TrackerConfig {
            weights,
            ..TrackerConfig::default()
        },
        w,
        h,
    )
    .unwrap()
}

/// |centroid − y|, px.
pub fn error(b: &Blob, y: [f64; 2]) -> f64 {
    (b.centroid[0] - y[0]).hypot(b.centroid[1] - y[1])
}
