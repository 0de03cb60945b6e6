//! Render then track: the camera of a simulated visual servo (spec 5.2, "frame due →
//! render → track → y").

use crate::{
    Background, Blob, Error, Image, RenderConfig, Renderer, Roi, Threshold, TrackError, Tracker,
    TrackerConfig,
};

/// A [`Renderer`] and a [`Tracker`] sharing one frame buffer. The tracker starts at the
/// true projection of the first frame (an operator's click); every frame renders only what
/// the tracker reads (see [`measure`](Self::measure)), and the whole sensor only to start
/// where a window cannot be used or to classify a loss.
#[derive(Debug, Clone)]
pub struct Pipeline {
    renderer: Renderer,
    tracker: Tracker,
    image: Image,
}

impl Pipeline {
    /// Both halves, validated, with their buffers.
    pub fn new(render: RenderConfig, track: TrackerConfig) -> Result<Self, Error> {
        let renderer = Renderer::new(render)?;
        let tracker = Tracker::new(track, render.width, render.height)?;
        let image = renderer.new_image();
        Ok(Self {
            renderer,
            tracker,
            image,
        })
    }

    /// Frame `frame` of the disc at `y` (px) moving at `y_dot` (px/s) at the end of the
    /// exposure: rendered and tracked.
    ///
    /// Only what the tracker reads is rendered, widening on demand: the region of interest
    /// (for the first frame, a window around `y` as large as the tracker's search region);
    /// when the target is not wholly inside it, the search region; when it is not there
    /// either, the whole sensor (to tell a loss's causes apart). Every pixel's value is
    /// fixed by (seed, frame, pixel), so the result is what rendering the whole frame and
    /// calling [`Tracker::track`] would give.
    pub fn measure(
        &mut self,
        frame: u64,
        y: [f64; 2],
        y_dot: [f64; 2],
    ) -> Result<Blob, TrackError> {
        let full = self.image.full();
        let invalid = |_| TrackError::LeftImage { centroid: y };
        if self.tracker.last().is_none() {
            let config = self.tracker.config();
            let rc = self.renderer.config();
            // Starting inside a window gives what `start` gives on the whole frame only when
            // nothing the tracker takes from its region depends on the region's size: a
            // fixed threshold and a known background (Otsu's threshold and the estimated
            // background come from the region's pixels).
            let window_start = matches!(config.threshold, Threshold::Fixed(_))
                && matches!(config.background, Background::Level(_));
            // The blob reaches at most ρ + the exposure's streak + the defocus kernel (+1
            // for partly covered pixels) from y; the window holds it, its halo rings and a
            // margin, so that neither is cut by the window's edge.
            let streak = y_dot[0].hypot(y_dot[1]) * rc.exposure;
            let reach = rc.radius
                + if streak.is_finite() { streak } else { 0.0 }
                + rc.kernel_radius() as f64
                + 2.0
                + f64::from(config.halo)
                + f64::from(config.margin)
                + f64::from(config.search_margin.unwrap_or(0));
            let window = Roi::around(y[0], y[1], reach, full.width, full.height);
            if window_start && window != full && !window.is_empty() {
                self.renderer
                    .render(frame, y, y_dot, window, &mut self.image)
                    .map_err(invalid)?;
                if let Ok(blob) = self.tracker.start_within(&self.image, window, y) {
                    return Ok(blob);
                }
            }
            self.renderer
                .render(frame, y, y_dot, full, &mut self.image)
                .map_err(invalid)?;
            return self.tracker.start(&self.image, y);
        }
        let roi = self.tracker.region_of_interest();
        self.renderer
            .render(frame, y, y_dot, roi, &mut self.image)
            .map_err(invalid)?;
        match self.tracker.track_roi(&self.image) {
            Err(TrackError::LeftRegion { .. }) => {}
            other => return other,
        }
        let region = self.tracker.next_search_region();
        if region != roi {
            self.renderer
                .render(frame, y, y_dot, region, &mut self.image)
                .map_err(invalid)?;
        }
        match self.tracker.track(&self.image) {
            Err(TrackError::LeftRegion { .. } | TrackError::NothingAboveThreshold { .. })
                if region != full =>
            {
                // pixels outside the region are stale: render them to tell the causes apart
                self.renderer
                    .render(frame, y, y_dot, full, &mut self.image)
                    .map_err(invalid)?;
                self.tracker.track(&self.image)
            }
            other => other,
        }
    }

    /// The last frame (only the region rendered for it is current).
    pub fn image(&self) -> &Image {
        &self.image
    }
    /// The renderer.
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }
    /// The tracker.
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }
}
