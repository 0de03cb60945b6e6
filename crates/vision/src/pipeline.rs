//! Render then track: the camera of a simulated visual servo (spec 5.2, "frame due →
//! render → track → y").

use crate::{Blob, Error, Image, RenderConfig, Renderer, Roi, TrackError, Tracker, TrackerConfig};

/// A [`Renderer`] and a [`Tracker`] sharing one frame buffer. The first frame is rendered
/// over the whole sensor and the tracker starts at the true projection (an operator's
/// click); later frames render only the region the tracker reads
/// ([`Tracker::next_search_region`]), and the whole sensor again to classify a loss.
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
            let reach = self.renderer.config().radius
                + f64::from(config.margin)
                + f64::from(config.search_margin.unwrap_or(0))
                + f64::from(config.halo)
                + self.renderer.config().kernel_radius() as f64;
            let window = Roi::around(y[0], y[1], reach, full.width, full.height);
            if window != full && !window.is_empty() {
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
