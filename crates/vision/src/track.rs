//! The blob tracker of spec 5.2, in the role of ViSP's `vpDot2`.

use crate::image::{Image, Roi};
use core::fmt;

/// How pixels are weighted in the moments (spec 5.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Weights {
    /// w = 1 on the component's pixels (what a blob tracker computes).
    Binary,
    /// w = max(I − I_b, 0) (bright target; max(I_b − I, 0) for a dark one) on the
    /// component and its halo, so partly covered edge pixels count by their coverage.
    #[default]
    Intensity,
}

/// Whether the target is brighter or darker than the background.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Polarity {
    /// Target pixels are at or above the threshold.
    #[default]
    Bright,
    /// Target pixels are at or below the threshold.
    Dark,
}

/// How the threshold T is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Threshold {
    /// A fixed grey level, e.g. (I_t + I_b)/2 (spec 5.2's default, see
    /// [`TrackerConfig::for_levels`]).
    Fixed(f64),
    /// Otsu's threshold of the region's histogram (256 bins), recomputed every frame; a
    /// region whose two classes differ by less than `min_contrast` grey levels holds no target.
    Otsu {
        /// Smallest difference of the class means that counts as a target, grey levels.
        min_contrast: f64,
    },
}

/// The background level I_b of intensity weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Background {
    /// Known, grey levels.
    Level(f64),
    /// The mean of the search region's outermost pixels, every frame.
    Estimate,
}

/// The tracker's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    /// The threshold T (default: fixed at (220 + 30)/2 = 125, spec 5.2).
    pub threshold: Threshold,
    /// Bright (default) or dark target.
    pub polarity: Polarity,
    /// Moment weights (default intensity).
    pub weights: Weights,
    /// I_b for intensity weights (default 30, spec 5.1).
    pub background: Background,
    /// The region of interest is the last blob's bounding box grown by this many px (default 8).
    pub margin: u32,
    /// When the target is not in the region: the region grown by this many px is searched
    /// (`None`: the whole image; `Some(0)`: no wider search). Default `Some(64)`.
    pub search_margin: Option<u32>,
    /// Rings of pixels around the component that intensity weights include (default 1; use
    /// about 1 + 3σ_b with defocus).
    pub halo: u32,
    /// Largest relative change of the area between frames, |A/A_prev − 1| (default 0.5).
    pub area_tolerance: f64,
    /// Largest change of the axis ratio √(λ_min/λ_max) of the second moments between
    /// frames (default 0.3).
    pub shape_tolerance: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self::for_levels(220.0, 30.0)
    }
}

impl TrackerConfig {
    /// The spec's tracker for a target at `target` on a background at `background` grey
    /// levels: T = (I_t + I_b)/2, polarity from their order, I_b known.
    pub fn for_levels(target: f64, background: f64) -> Self {
        Self {
            threshold: Threshold::Fixed(0.5 * (target + background)),
            polarity: if target >= background {
                Polarity::Bright
            } else {
                Polarity::Dark
            },
            weights: Weights::Intensity,
            background: Background::Level(background),
            margin: 8,
            search_margin: Some(64),
            halo: 1,
            area_tolerance: 0.5,
            shape_tolerance: 0.3,
        }
    }
}

/// A tracked blob: its moments and where it was found. Coordinates follow spec 5.1 (the
/// centre of the top-left pixel is (0, 0)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// The centroid (u, v) by the configured weights, px.
    pub centroid: [f64; 2],
    /// The binary centroid (w = 1 on the component), px (always computed).
    pub binary_centroid: [f64; 2],
    /// Pixels in the component (the binary m00).
    pub area: u32,
    /// Σ w (m00 of the configured weights).
    pub mass: f64,
    /// Central second moments μ20, μ11, μ02 divided by m00 (configured weights), px².
    pub second_moments: [f64; 3],
    /// Bounding box of the component.
    pub bbox: Roi,
    /// The threshold used, grey levels.
    pub threshold: f64,
    /// Found by the wider search (it had left the region of interest).
    pub recovered: bool,
}

impl Blob {
    /// Semi-axes (major, minor) of the ellipse with the same second moments, px: 2√λ.
    pub fn axes(&self) -> (f64, f64) {
        let (l1, l2) = eigen(self.second_moments);
        (2.0 * l1.max(0.0).sqrt(), 2.0 * l2.max(0.0).sqrt())
    }
    /// √(λ_min / λ_max) ∈ [0, 1] of the second moments (1 for a disc).
    pub fn axis_ratio(&self) -> f64 {
        let (l1, l2) = eigen(self.second_moments);
        if l1 <= 0.0 {
            1.0
        } else {
            (l2.max(0.0) / l1).sqrt()
        }
    }
}

fn eigen([m20, m11, m02]: [f64; 3]) -> (f64, f64) {
    let mean = 0.5 * (m20 + m02);
    let d = (0.25 * (m20 - m02) * (m20 - m02) + m11 * m11).sqrt();
    (mean + d, mean - d)
}

/// Why a frame gave no centroid. The first five are losses of the target; tracking can
/// go on with the next frame from the last blob found.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum TrackError {
    /// The component touches the image border (the target is partly or wholly outside).
    LeftImage {
        /// Where the cut component's centroid lies, px.
        centroid: [f64; 2],
    },
    /// Pixels above the threshold exist, but none within the searched region, or the
    /// component reaches past it.
    LeftRegion {
        /// The region searched last.
        region: Roi,
    },
    /// The area changed by more than the tolerance since the last frame.
    AreaChanged {
        /// The last frame's area, px.
        previous: u32,
        /// This frame's, px.
        current: u32,
        /// The relative tolerance.
        tolerance: f64,
    },
    /// The axis ratio changed by more than the tolerance since the last frame.
    ShapeChanged {
        /// The last frame's axis ratio.
        previous: f64,
        /// This frame's.
        current: f64,
        /// The tolerance.
        tolerance: f64,
    },
    /// No pixel of the image is at or beyond the threshold.
    NothingAboveThreshold {
        /// The threshold, grey levels.
        threshold: f64,
    },
    /// The image's size differs from the one the tracker was set up for.
    ImageSize {
        /// Expected (width, height).
        expected: (u32, u32),
        /// Found.
        found: (u32, u32),
    },
    /// `track` before a successful `start`.
    NotStarted,
}

impl TrackError {
    /// A short kebab-case name (CSV status, records).
    pub fn name(&self) -> &'static str {
        match self {
            Self::LeftImage { .. } => "left-image",
            Self::LeftRegion { .. } => "left-region",
            Self::AreaChanged { .. } => "area-changed",
            Self::ShapeChanged { .. } => "shape-changed",
            Self::NothingAboveThreshold { .. } => "nothing-above-threshold",
            Self::ImageSize { .. } => "image-size",
            Self::NotStarted => "not-started",
        }
    }
    /// Whether this is a loss of the target (not a usage error).
    pub fn is_loss(&self) -> bool {
        !matches!(self, Self::ImageSize { .. } | Self::NotStarted)
    }
}

impl fmt::Display for TrackError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::LeftImage { centroid } => write!(
                f,
                "the target left the image (cut by the border near ({:.1}, {:.1}) px)",
                centroid[0], centroid[1]
            ),
            Self::LeftRegion { region } => write!(
                f,
                "the target left the region of interest (columns {}..{}, rows {}..{})",
                region.u0,
                region.u1(),
                region.v0,
                region.v1()
            ),
            Self::AreaChanged {
                previous,
                current,
                tolerance,
            } => write!(
                f,
                "the target's area changed from {previous} to {current} px (tolerance {:.0} %)",
                tolerance * 100.0
            ),
            Self::ShapeChanged {
                previous,
                current,
                tolerance,
            } => write!(
                f,
                "the target's axis ratio changed from {previous:.3} to {current:.3} (tolerance {tolerance})"
            ),
            Self::NothingAboveThreshold { threshold } => {
                write!(f, "no pixel beyond the threshold {threshold:.1}")
            }
            Self::ImageSize { expected, found } => write!(
                f,
                "a {} × {} image, the tracker was set up for {} × {}",
                found.0, found.1, expected.0, expected.1
            ),
            Self::NotStarted => write!(f, "the tracker has not found a target yet"),
        }
    }
}

impl std::error::Error for TrackError {}

/// Pixels of the foreground: levels `lo ..= hi`.
#[derive(Debug, Clone, Copy)]
struct Band {
    lo: u16,
    hi: u16,
    threshold: f64,
}

impl Band {
    fn new(threshold: f64, polarity: Polarity) -> Self {
        let (lo, hi) = match polarity {
            Polarity::Bright => (clamp_level(threshold.ceil()), u16::MAX),
            Polarity::Dark => (0, clamp_level(threshold.floor())),
        };
        // a threshold outside the levels selects nothing
        let empty = match polarity {
            Polarity::Bright => threshold > 65535.0,
            Polarity::Dark => threshold < 0.0,
        };
        if empty || threshold.is_nan() {
            Self {
                lo: 1,
                hi: 0,
                threshold,
            }
        } else {
            Self { lo, hi, threshold }
        }
    }
    #[inline(always)]
    fn fg(&self, v: u16) -> bool {
        v >= self.lo && v <= self.hi
    }
}

fn clamp_level(v: f64) -> u16 {
    v.clamp(0.0, 65535.0) as u16
}

/// The result of one flood fill.
#[derive(Debug, Clone, Copy)]
struct Fill {
    n: usize,
    runs: usize,
    halo_start: usize,
    touches_image: bool,
    touches_window: bool,
    bbox: Roi,
    // binary moments about the seed pixel (exact integers)
    m: [i64; 6],
    origin: (i64, i64),
}

/// The tracker: set up once for an image size, then [`start`](Self::start) on a seed and
/// [`track`](Self::track) frame after frame. Its buffers (a mark per pixel, a pixel list,
/// a histogram) are allocated in [`new`](Self::new); frames allocate nothing.
#[derive(Debug, Clone)]
pub struct Tracker {
    config: TrackerConfig,
    width: u32,
    height: u32,
    marks: Vec<u32>,
    list: Vec<u32>,
    runs: Vec<[u32; 3]>,
    histogram: Vec<u32>,
    epoch: u32,
    last: Option<Blob>,
}

impl Tracker {
    /// A tracker for `width` × `height` images. Errors on an empty or oversized image or a
    /// bad setting.
    pub fn new(config: TrackerConfig, width: u32, height: u32) -> Result<Self, crate::Error> {
        let bad =
            |field: &'static str, reason: String| Err(crate::Error::Invalid { field, reason });
        let n = u64::from(width) * u64::from(height);
        if n == 0 || n > crate::image::MAX_PIXELS {
            return bad("size", format!("{width} × {height} is empty or too large"));
        }
        match config.threshold {
            Threshold::Fixed(t) if !t.is_finite() => {
                return bad("threshold", format!("{t} is not finite"));
            }
            Threshold::Otsu { min_contrast } if min_contrast.is_nan() || min_contrast < 0.0 => {
                return bad("min_contrast", format!("{min_contrast} is not ≥ 0"));
            }
            _ => {}
        }
        if let Background::Level(b) = config.background
            && !b.is_finite()
        {
            return bad("background", format!("{b} is not finite"));
        }
        for (field, v) in [
            ("area_tolerance", config.area_tolerance),
            ("shape_tolerance", config.shape_tolerance),
        ] {
            if v.is_nan() || v < 0.0 {
                return bad(field, format!("{v} is not ≥ 0 (use infinity for no check)"));
            }
        }
        if config.halo > 64 {
            return bad("halo", format!("{} rings is more than 64", config.halo));
        }
        let n = n as usize;
        Ok(Self {
            config,
            width,
            height,
            marks: vec![0; n],
            list: vec![0; n],
            // a row holds at most ⌈width/2⌉ maximal runs
            runs: vec![[0; 3]; (width as usize).div_ceil(2) * height as usize],
            histogram: vec![0; 256],
            epoch: 0,
            last: None,
        })
    }

    /// The settings.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// The last blob found (tracking continues from it after a loss).
    pub fn last(&self) -> Option<&Blob> {
        self.last.as_ref()
    }

    /// Forgets the target.
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// The region the next [`track`](Self::track) reads at most: the region of interest
    /// grown by the search margin (the whole image before a start or with
    /// `search_margin = None`).
    pub fn next_search_region(&self) -> Roi {
        let full = Roi::new(0, 0, self.width, self.height);
        match (self.last, self.config.search_margin) {
            (Some(b), Some(s)) => b.bbox.grow_within(
                self.config.margin.saturating_add(s),
                self.width,
                self.height,
            ),
            _ => full,
        }
    }

    /// The region of interest the next [`track`](Self::track) reads first: the last blob's
    /// bounding box grown by the margin (the whole image before a start).
    pub fn region_of_interest(&self) -> Roi {
        match self.last {
            Some(b) => b
                .bbox
                .grow_within(self.config.margin, self.width, self.height),
            None => Roi::new(0, 0, self.width, self.height),
        }
    }

    /// Finds the target whose component contains `seed` = (u, v) px, or the component
    /// nearest to it, anywhere in the image. No area or shape check.
    pub fn start(&mut self, image: &Image, seed: [f64; 2]) -> Result<Blob, TrackError> {
        self.check_size(image)?;
        let full = image.full();
        let blob = self.locate(image, full, full, seed, None, true)?;
        self.last = Some(blob);
        Ok(blob)
    }

    /// [`start`](Self::start) reading only `region` (the caller may have rendered only it):
    /// the component nearest `seed` inside `region`, refused with
    /// [`TrackError::LeftRegion`] when there is none or it reaches the region's edge.
    /// Where it succeeds with a fixed threshold and a known background it finds what
    /// `start` would from the same pixels, provided `region` also holds the blob's halo
    /// rings (Otsu's threshold and the estimated background come from `region`'s pixels
    /// instead of the image's).
    pub fn start_within(
        &mut self,
        image: &Image,
        region: Roi,
        seed: [f64; 2],
    ) -> Result<Blob, TrackError> {
        self.check_size(image)?;
        let region = region.clip(self.width, self.height);
        let blob = self.locate(image, region, region, seed, None, false)?;
        self.last = Some(blob);
        Ok(blob)
    }

    /// [`track`](Self::track) reading only the [region of
    /// interest](Self::region_of_interest) (the caller may have rendered only it): no wider
    /// search; a target not wholly inside it is [`TrackError::LeftRegion`], and no pixel
    /// outside it is read. Where it succeeds it finds what `track` would.
    pub fn track_roi(&mut self, image: &Image) -> Result<Blob, TrackError> {
        self.check_size(image)?;
        let prev = self.last.ok_or(TrackError::NotStarted)?;
        let roi = self.region_of_interest();
        let blob = self.locate(image, roi, roi, prev.centroid, Some(&prev), false)?;
        self.last = Some(blob);
        Ok(blob)
    }

    /// Finds the largest component on the threshold's foreground side anywhere in the image
    /// (preferring those that do not touch the border) and starts on it.
    pub fn start_largest(&mut self, image: &Image) -> Result<Blob, TrackError> {
        self.check_size(image)?;
        let full = image.full();
        let band = self
            .band(image, full)
            .ok_or(TrackError::NothingAboveThreshold {
                threshold: f64::NAN,
            })?;
        let epoch = self.next_epoch();
        let w = self.width as usize;
        let mut best: Option<(bool, usize, u32)> = None; // (inside, size, seed)
        let data = image.data();
        for (p, &v) in data.iter().enumerate() {
            if band.fg(v) && self.marks[p] != 2 * epoch {
                let f = self.fill(image, full, band, p as u32, epoch);
                let key = (!f.touches_image, f.n, p as u32);
                if best.is_none_or(|b| (key.0, key.1) > (b.0, b.1)) {
                    best = Some(key);
                }
            }
        }
        let Some((_, _, seed)) = best else {
            return Err(TrackError::NothingAboveThreshold {
                threshold: band.threshold,
            });
        };
        let seed = [(seed as usize % w) as f64, (seed as usize / w) as f64];
        self.start(image, seed)
    }

    /// Tracks the target into a new frame: the component nearest the last centroid inside
    /// the region of interest (the last bounding box grown by the margin), then in the wider
    /// search region; checks area and shape against the last blob.
    pub fn track(&mut self, image: &Image) -> Result<Blob, TrackError> {
        self.check_size(image)?;
        let prev = self.last.ok_or(TrackError::NotStarted)?;
        let roi = prev
            .bbox
            .grow_within(self.config.margin, self.width, self.height);
        let wide = match self.config.search_margin {
            None => image.full(),
            Some(s) => roi.grow_within(s, self.width, self.height),
        };
        let blob = self.locate(image, roi, wide, prev.centroid, Some(&prev), true)?;
        self.last = Some(blob);
        Ok(blob)
    }

    fn check_size(&self, image: &Image) -> Result<(), TrackError> {
        if image.width() != self.width || image.height() != self.height {
            return Err(TrackError::ImageSize {
                expected: (self.width, self.height),
                found: (image.width(), image.height()),
            });
        }
        Ok(())
    }

    fn next_epoch(&mut self) -> u32 {
        if self.epoch >= (u32::MAX >> 1) - 1 {
            self.marks.fill(0);
            self.epoch = 0;
        }
        self.epoch += 1;
        self.epoch
    }

    /// The foreground band in `region`.
    fn band(&mut self, image: &Image, region: Roi) -> Option<Band> {
        match self.config.threshold {
            Threshold::Fixed(t) => Some(Band::new(t, self.config.polarity)),
            Threshold::Otsu { min_contrast } => {
                otsu(image, region, &mut self.histogram, min_contrast)
                    .map(|t| Band::new(t, self.config.polarity))
            }
        }
    }

    /// The band in `window` and its foreground pixel nearest `point`.
    fn seed_in(&mut self, image: &Image, window: Roi, point: [f64; 2]) -> Option<(Band, u32)> {
        let band = self.band(image, window)?;
        nearest_fg(image, window, band, point).map(|p| (band, p))
    }

    fn locate(
        &mut self,
        image: &Image,
        roi: Roi,
        wide: Roi,
        point: [f64; 2],
        prev: Option<&Blob>,
        classify: bool,
    ) -> Result<Blob, TrackError> {
        let mut window = roi;
        let mut recovered = false;
        let mut found = self.seed_in(image, window, point);
        if found.is_none() && wide != roi {
            window = wide;
            found = self.seed_in(image, window, point);
            recovered = true;
        }
        if found.is_none() && !classify {
            // only `window` may be read: the caller widens the search
            return Err(TrackError::LeftRegion { region: window });
        }
        let Some((mut band, mut seed)) = found else {
            let full = image.full();
            return Err(match self.seed_in(image, full, point) {
                Some(_) => TrackError::LeftRegion { region: window },
                None => TrackError::NothingAboveThreshold {
                    threshold: match self.band(image, full) {
                        Some(b) => b.threshold,
                        None => f64::NAN,
                    },
                },
            });
        };
        let mut epoch = self.next_epoch();
        let mut fill = self.fill(image, window, band, seed, epoch);
        if fill.touches_window && !fill.touches_image && window != wide {
            // reaching past the region of interest: measure it in the wider region
            window = wide;
            if let Some((b, s)) = self.seed_in(image, window, point) {
                (band, seed) = (b, s);
            }
            epoch = self.next_epoch();
            fill = self.fill(image, window, band, seed, epoch);
        }
        let binary = fill.binary_centroid();
        if fill.touches_image {
            return Err(TrackError::LeftImage { centroid: binary });
        }
        if fill.touches_window {
            return Err(TrackError::LeftRegion { region: window });
        }
        let mut blob = Blob {
            centroid: binary,
            binary_centroid: binary,
            area: fill.n as u32,
            mass: fill.n as f64,
            second_moments: fill.binary_second(),
            bbox: fill.bbox,
            threshold: band.threshold,
            recovered,
        };
        if let Some(p) = prev {
            let change = f64::from(blob.area) / f64::from(p.area.max(1)) - 1.0;
            if change.abs() > self.config.area_tolerance {
                return Err(TrackError::AreaChanged {
                    previous: p.area,
                    current: blob.area,
                    tolerance: self.config.area_tolerance,
                });
            }
            let (r0, r1) = (p.axis_ratio(), blob.axis_ratio());
            if (r1 - r0).abs() > self.config.shape_tolerance {
                return Err(TrackError::ShapeChanged {
                    previous: r0,
                    current: r1,
                    tolerance: self.config.shape_tolerance,
                });
            }
        }
        if self.config.weights == Weights::Intensity {
            let back = if self.config.halo == 0 {
                self.list.len()
            } else {
                self.grow_halo(window, fill, epoch)
            };
            let i_b = match self.config.background {
                Background::Level(b) => b,
                Background::Estimate => perimeter_mean(image, window),
            };
            if let Some((c, mass, second)) = self.intensity_moments(image, fill, back, i_b) {
                blob.centroid = c;
                blob.mass = mass;
                blob.second_moments = second;
            }
        }
        Ok(blob)
    }

    /// Scan-line fill (8-connected) of the foreground component holding `seed`, within
    /// `window`: the component as maximal runs of a row (in `runs`), its binary moments in
    /// closed form per run, and the first halo ring (the background neighbours) at the back
    /// of `list`.
    fn fill(&mut self, image: &Image, window: Roi, band: Band, seed: u32, epoch: u32) -> Fill {
        let comp = 2 * epoch;
        let halo = comp + 1;
        let w = self.width as usize;
        let data = image.data();
        let (u0, v0) = (window.u0 as usize, window.v0 as usize);
        let (u1, v1) = (window.u1() as usize, window.v1() as usize);
        let (iw, ih) = (self.width as usize, self.height as usize);
        let (si, sj) = (seed as usize % w, seed as usize / w);
        let marks = &mut self.marks[..];
        let runs = &mut self.runs[..];
        let list = &mut self.list[..];
        let mut back = list.len();
        let (a, b) = extend(marks, data, band, comp, sj * w, si, u0, u1);
        runs[0] = [sj as u32, a as u32, b as u32];
        let (mut head, mut n_runs, mut n) = (0usize, 1usize, 0usize);
        let mut m = [0i64; 6];
        let (mut bi0, mut bi1, mut bj0, mut bj1) = (usize::MAX, 0, usize::MAX, 0);
        let (mut touches_image, mut touches_window) = (false, false);
        while head < n_runs {
            let [j, a, b] = runs[head].map(|v| v as usize);
            head += 1;
            // moments of the run x = a − si ..= b − si on row y = j − sj, exactly
            let len = (b - a + 1) as i64;
            let (xa, y) = (a as i64 - si as i64, j as i64 - sj as i64);
            let sx = len * xa + len * (len - 1) / 2;
            let sxx = len * xa * xa + xa * len * (len - 1) + (len - 1) * len * (2 * len - 1) / 6;
            m[0] += len;
            m[1] += sx;
            m[2] += len * y;
            m[3] += sxx;
            m[4] += y * sx;
            m[5] += len * y * y;
            n += len as usize;
            bi0 = bi0.min(a);
            bi1 = bi1.max(b);
            bj0 = bj0.min(j);
            bj1 = bj1.max(j);
            touches_image |= a == 0 || j == 0 || b + 1 == iw || j + 1 == ih;
            touches_window |= a == u0 || j == v0 || b + 1 == u1 || j + 1 == v1;
            // the run's ends are background (runs are maximal)
            let row = j * w;
            for q in [
                (a > u0).then(|| row + a - 1),
                (b + 1 < u1).then(|| row + b + 1),
            ]
            .into_iter()
            .flatten()
            {
                if marks[q] != halo && marks[q] != comp {
                    marks[q] = halo;
                    back -= 1;
                    list[back] = q as u32;
                }
            }
            // the rows above and below, over a − 1 ..= b + 1
            let lo = a.saturating_sub(1).max(u0);
            let hi = (b + 1).min(u1 - 1);
            for nj in [j.checked_sub(1), Some(j + 1)].into_iter().flatten() {
                if nj < v0 || nj >= v1 {
                    continue;
                }
                let row = nj * w;
                let mut i = lo;
                while i <= hi {
                    let q = row + i;
                    let mk = marks[q];
                    if mk == comp || mk == halo {
                        i += 1;
                    } else if band.fg(data[q]) {
                        let (na, nb) = extend(marks, data, band, comp, row, i, u0, u1);
                        runs[n_runs] = [nj as u32, na as u32, nb as u32];
                        n_runs += 1;
                        i = nb + 1;
                    } else {
                        marks[q] = halo;
                        back -= 1;
                        list[back] = q as u32;
                        i += 1;
                    }
                }
            }
        }
        Fill {
            n,
            runs: n_runs,
            halo_start: back,
            touches_image,
            touches_window,
            bbox: Roi::new(
                bi0 as u32,
                bj0 as u32,
                (bi1 + 1 - bi0) as u32,
                (bj1 + 1 - bj0) as u32,
            ),
            m,
            origin: (si as i64, sj as i64),
        }
    }

    /// Adds `halo − 1` more rings (within `window`) to the first one `fill` collected.
    fn grow_halo(&mut self, window: Roi, fill: Fill, epoch: u32) -> usize {
        let halo = 2 * epoch + 1;
        let comp = 2 * epoch;
        let w = self.width as usize;
        let mut ring = (fill.halo_start, self.list.len());
        let mut back = fill.halo_start;
        for _ in 1..self.config.halo {
            for k in ring.0..ring.1 {
                let p = self.list[k] as usize;
                let (i, j) = ((p % w) as isize, (p / w) as isize);
                for (di, dj) in NEIGHBOURS {
                    let (ni, nj) = (i + di, j + dj);
                    if ni < 0 || nj < 0 || !window.contains(ni as u32, nj as u32) {
                        continue;
                    }
                    let q = nj as usize * w + ni as usize;
                    if self.marks[q] == comp || self.marks[q] == halo {
                        continue;
                    }
                    self.marks[q] = halo;
                    back -= 1;
                    self.list[back] = q as u32;
                }
            }
            ring = (back, ring.0);
        }
        back
    }

    /// Intensity-weighted m00, centroid and central second moments over the component and
    /// every halo pixel (`list[back ..]`).
    fn intensity_moments(
        &self,
        image: &Image,
        fill: Fill,
        back: usize,
        i_b: f64,
    ) -> Option<([f64; 2], f64, [f64; 3])> {
        let w = self.width as usize;
        let data = image.data();
        let polarity = self.config.polarity;
        let (si, sj) = fill.origin;
        let mut s = [0f64; 6];
        let weight = |v: u16| {
            let v = f64::from(v);
            match polarity {
                Polarity::Bright => v - i_b,
                Polarity::Dark => i_b - v,
            }
        };
        let mut add = |wt: f64, x: f64, y: f64| {
            if wt > 0.0 {
                s[0] += wt;
                s[1] += wt * x;
                s[2] += wt * y;
                s[3] += wt * x * x;
                s[4] += wt * x * y;
                s[5] += wt * y * y;
            }
        };
        for &[j, a, b] in &self.runs[..fill.runs] {
            let row = j as usize * w;
            let y = f64::from(j) - sj as f64;
            for i in a..=b {
                add(weight(data[row + i as usize]), f64::from(i) - si as f64, y);
            }
        }
        for &p in &self.list[back..] {
            let p = p as usize;
            add(
                weight(data[p]),
                (p % w) as f64 - si as f64,
                (p / w) as f64 - sj as f64,
            );
        }
        if s[0] <= 0.0 {
            return None;
        }
        let (cx, cy) = (s[1] / s[0], s[2] / s[0]);
        Some((
            [si as f64 + cx, sj as f64 + cy],
            s[0],
            [
                s[3] / s[0] - cx * cx,
                s[4] / s[0] - cx * cy,
                s[5] / s[0] - cy * cy,
            ],
        ))
    }
}

/// Marks and returns the maximal run of unmarked foreground pixels through column `i` of the
/// row starting at index `row`, within columns `u0 .. u1`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn extend(
    marks: &mut [u32],
    data: &[u16],
    band: Band,
    comp: u32,
    row: usize,
    i: usize,
    u0: usize,
    u1: usize,
) -> (usize, usize) {
    let mut a = i;
    while a > u0 && band.fg(data[row + a - 1]) && marks[row + a - 1] != comp {
        a -= 1;
    }
    let mut b = i;
    while b + 1 < u1 && band.fg(data[row + b + 1]) && marks[row + b + 1] != comp {
        b += 1;
    }
    marks[row + a..=row + b].fill(comp);
    (a, b)
}

const NEIGHBOURS: [(isize, isize); 8] = [
    (-1, -1),
    (0, -1),
    (1, -1),
    (-1, 0),
    (1, 0),
    (-1, 1),
    (0, 1),
    (1, 1),
];

impl Fill {
    fn binary_centroid(&self) -> [f64; 2] {
        let m00 = self.m[0] as f64;
        [
            self.origin.0 as f64 + self.m[1] as f64 / m00,
            self.origin.1 as f64 + self.m[2] as f64 / m00,
        ]
    }
    fn binary_second(&self) -> [f64; 3] {
        let m00 = self.m[0] as f64;
        let (cx, cy) = (self.m[1] as f64 / m00, self.m[2] as f64 / m00);
        [
            self.m[3] as f64 / m00 - cx * cx,
            self.m[4] as f64 / m00 - cx * cy,
            self.m[5] as f64 / m00 - cy * cy,
        ]
    }
}

/// The foreground pixel of `window` nearest to `point` (the pixel under it first).
fn nearest_fg(image: &Image, window: Roi, band: Band, point: [f64; 2]) -> Option<u32> {
    if window.is_empty() {
        return None;
    }
    let w = image.width() as usize;
    let data = image.data();
    let (pi, pj) = (point[0].round(), point[1].round());
    if pi >= f64::from(window.u0)
        && pj >= f64::from(window.v0)
        && pi < f64::from(window.u1())
        && pj < f64::from(window.v1())
    {
        let p = pj as usize * w + pi as usize;
        if band.fg(data[p]) {
            return Some(p as u32);
        }
    }
    let mut best: Option<(f64, usize)> = None;
    for j in window.v0..window.v1() {
        let row = j as usize * w;
        let dy = f64::from(j) - point[1];
        for i in window.u0..window.u1() {
            let p = row + i as usize;
            if band.fg(data[p]) {
                let dx = f64::from(i) - point[0];
                let d = dx * dx + dy * dy;
                if best.is_none_or(|b| d < b.0) {
                    best = Some((d, p));
                }
            }
        }
    }
    best.map(|b| b.1 as u32)
}

/// The mean of the window's outermost pixels.
fn perimeter_mean(image: &Image, window: Roi) -> f64 {
    let w = image.width() as usize;
    let data = image.data();
    let (mut s, mut n) = (0f64, 0u64);
    for j in window.v0..window.v1() {
        let edge_row = j == window.v0 || j + 1 == window.v1();
        let row = j as usize * w;
        if edge_row {
            for i in window.u0..window.u1() {
                s += f64::from(data[row + i as usize]);
                n += 1;
            }
        } else {
            s += f64::from(data[row + window.u0 as usize]);
            n += 1;
            if window.width > 1 {
                s += f64::from(data[row + window.u1() as usize - 1]);
                n += 1;
            }
        }
    }
    if n == 0 { 0.0 } else { s / n as f64 }
}

/// Otsu's threshold of `region` of `image` (256 bins of its levels), grey levels: half a
/// level below the upper class's first level, or `None` if the region holds one level only.
/// For set-up (it allocates a histogram); the tracker's per-frame Otsu reuses its own.
pub fn otsu_threshold(image: &Image, region: Roi) -> Option<f64> {
    otsu(
        image,
        region.clip(image.width(), image.height()),
        &mut [0; 256],
        0.0,
    )
}

/// Otsu's threshold over `region` (256 bins of the image's levels): half a level below the
/// upper class's first level, or `None` if the class means differ by less than `min_contrast`.
pub(crate) fn otsu(
    image: &Image,
    region: Roi,
    histogram: &mut [u32],
    min_contrast: f64,
) -> Option<f64> {
    histogram.fill(0);
    let bits = image.bits();
    let shift = bits.saturating_sub(8);
    let up = 8u8.saturating_sub(bits);
    let w = image.width() as usize;
    let data = image.data();
    for j in region.v0..region.v1() {
        let row = j as usize * w;
        for &v in &data[row + region.u0 as usize..row + region.u1() as usize] {
            histogram[usize::from((v >> shift) << up).min(255)] += 1;
        }
    }
    let total: f64 = histogram.iter().map(|&c| f64::from(c)).sum();
    if total == 0.0 {
        return None;
    }
    let sum_all: f64 = histogram
        .iter()
        .enumerate()
        .map(|(k, &c)| k as f64 * f64::from(c))
        .sum();
    let (mut w0, mut sum0) = (0f64, 0f64);
    let mut best: Option<(f64, usize, f64)> = None; // (between-class variance, k, contrast)
    for (k, &c) in histogram.iter().enumerate().take(255) {
        w0 += f64::from(c);
        sum0 += k as f64 * f64::from(c);
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (mu0, mu1) = (sum0 / w0, (sum_all - sum0) / w1);
        let var = w0 * w1 * (mu0 - mu1) * (mu0 - mu1);
        if best.is_none_or(|b| var > b.0) {
            best = Some((var, k, mu1 - mu0));
        }
    }
    let (_, k, contrast) = best?;
    // bin k+1 starts the upper class; back to levels
    let scale = f64::from(1u32 << shift) / f64::from(1u32 << up);
    if contrast * scale < min_contrast {
        return None;
    }
    // half a level below the upper class's first level: bright ≥ T and dark ≤ T split there
    Some((k as f64 + 1.0) * scale - 0.5)
}
