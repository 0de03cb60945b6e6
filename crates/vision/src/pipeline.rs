//! Render then track: the camera of a simulated visual servo (spec 5.2, "frame due →
//! render → track → y").

use crate::{Blob, Error, Image, RenderConfig, Renderer, TrackError, Tracker, TrackerConfig};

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
    pub fn measure(
        &mut self,
        frame: u64,
        y: [f64; 2],
        y_dot: [f64; 2],
    ) -> Result<Blob, TrackError> {
        let full = self.image.full();
        let invalid = |_| TrackError::LeftImage { centroid: y };
        if self.tracker.last().is_none() {
            self.renderer
                .render(frame, y, y_dot, full, &mut self.image)
                .map_err(invalid)?;
            return self.tracker.start(&self.image, y);
        }
        let region = self.tracker.next_search_region();
        self.renderer
            .render(frame, y, y_dot, region, &mut self.image)
            .map_err(invalid)?;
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
