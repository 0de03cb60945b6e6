//! Image formation of spec 5.1: the target disc, exposure averaging (motion blur),
//! defocus, shot and read noise, clipping and rounding.

use crate::Error;
use crate::coverage::{Edge, pixel_coverage_edges};
use crate::image::{Image, Roi, max_level};
use std::sync::OnceLock;

/// The most sub-exposure samples a frame is averaged over (bounds the work of a frame).
pub const MAX_EXPOSURE_SAMPLES: u32 = 4096;

/// What the sensor sees and how it records it (spec 5.1). Defaults are the spec's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderConfig {
    /// Sensor width, px (default 1024).
    pub width: u32,
    /// Sensor height, px (default 1024).
    pub height: u32,
    /// Bits per pixel, 1 ..= 16 (default 8).
    pub bits: u8,
    /// ρ = α_λ r_t: the disc's radius in the image, px (default 5.695: r_t = 1 cm seen by
    /// the default camera, α_λ = 569.5 px/m).
    pub radius: f64,
    /// I_t: the target's grey level (default 220).
    pub target_level: f64,
    /// I_b: the background's grey level (default 30).
    pub background_level: f64,
    /// T_e: exposure time, s (default 0: instantaneous). Frame n integrates [t_n − T_e, t_n].
    pub exposure: f64,
    /// σ_b: Gaussian defocus blur, px (default 0: none).
    pub defocus: f64,
    /// g_e: electrons per grey level; shot noise has variance I / g_e (default 0: no shot noise).
    pub gain: f64,
    /// σ_r: read noise, grey levels (default 0).
    pub read_noise: f64,
    /// Seed of the noise; pixel noise is a hash of (seed, frame, pixel) (see [`Renderer`]).
    pub seed: u64,
    /// Largest travel of the disc between two sub-exposure samples, px (default 1/8: keeps
    /// every pixel's blurred coverage within 1/256 of a pixel, `tests/exposure.rs`).
    pub exposure_step: f64,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            width: 1024,
            height: 1024,
            bits: 8,
            radius: 5.695,
            target_level: 220.0,
            background_level: 30.0,
            exposure: 0.0,
            defocus: 0.0,
            gain: 0.0,
            read_noise: 0.0,
            seed: 0,
            exposure_step: 1.0 / 8.0,
        }
    }
}

impl RenderConfig {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |field: &'static str, reason: String| Err(Error::Invalid { field, reason });
        // sizes, bits
        Image::new(1, 1, self.bits)?;
        if self.width == 0
            || self.height == 0
            || u64::from(self.width) * u64::from(self.height) > crate::image::MAX_PIXELS
        {
            return bad(
                "width/height",
                format!("{} × {} is empty or too large", self.width, self.height),
            );
        }
        let finite_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return bad(
                "radius",
                format!("{} is not a positive number", self.radius),
            );
        }
        for (field, v) in [
            ("target_level", self.target_level),
            ("background_level", self.background_level),
        ] {
            if !v.is_finite() {
                return bad(field, format!("{v} is not finite"));
            }
        }
        for (field, v) in [
            ("exposure", self.exposure),
            ("gain", self.gain),
            ("read_noise", self.read_noise),
        ] {
            if !finite_nonneg(v) {
                return bad(field, format!("{v} is not a finite number ≥ 0"));
            }
        }
        if !(finite_nonneg(self.defocus) && self.defocus <= 64.0) {
            return bad("defocus", format!("{} is not in [0, 64] px", self.defocus));
        }
        if !(self.exposure_step.is_finite() && self.exposure_step > 0.0) {
            return bad(
                "exposure_step",
                format!("{} is not a positive number", self.exposure_step),
            );
        }
        Ok(())
    }

    /// Radius of the defocus kernel, px: ⌈4 σ_b⌉.
    pub fn kernel_radius(&self) -> usize {
        (4.0 * self.defocus).ceil() as usize
    }

    /// The number of sub-exposure samples for an image velocity (px/s):
    /// ⌈|ẏ| T_e / step⌉, at least 1, at most [`MAX_EXPOSURE_SAMPLES`].
    pub fn exposure_samples(&self, y_dot: [f64; 2]) -> u32 {
        let travel = y_dot[0].hypot(y_dot[1]) * self.exposure;
        let n = (travel / self.exposure_step).ceil();
        if n.is_finite() {
            n.clamp(1.0, f64::from(MAX_EXPOSURE_SAMPLES)) as u32
        } else {
            1
        }
    }
}

/// Renders frames (spec 5.1) into an [`Image`], reusing its buffers: no allocation per frame.
///
/// Frame n of a disc centred at `y` at t_n moving at the constant image velocity `y_dot`:
///
/// ```text
/// I(i, j) = I_b + (I_t − I_b) · Ā(i, j),   Ā = (1/N) Σ_k A(i, j; y − ẏ T_e (1 − (k + ½)/N))
/// ```
///
/// (the midpoint rule over [t_n − T_e, t_n], N from [`RenderConfig::exposure_samples`]), then
/// the defocus kernel (a sampled Gaussian normalised to sum 1), then Gaussian noise of
/// variance I/g_e + σ_r², clipping to [0, 2^bits − 1] and rounding to the nearest level.
///
/// Noise: pixel p = j·width + i of frame n takes the 16 bits at lane p mod 4 of the 64-bit
/// word `noise_word(frame_key(seed, n), ⌊p/4⌋)` — SplitMix64's output function of a
/// pseudorandom key per (seed, frame) plus the block's index times SplitMix64's increment:
/// a counter-based generator, so any pixel is drawn without the ones before it — and maps
/// them through the standard normal's quantile function (the
/// quantiles of 65 536 equiprobable bins, tails cut at 4.3 σ, rescaled to unit variance;
/// see [`normal_quantiles`]). Each pixel's noise is therefore fixed by (seed, frame,
/// pixel): a region rendered alone has the same bits as in the full frame.
#[derive(Debug, Clone)]
pub struct Renderer {
    config: RenderConfig,
    kernel: Vec<f64>,
    coverage: Vec<f64>,
    scratch: Vec<f64>,
    /// One sample's column and row edges (see [`Edge`]).
    edges_u: Vec<Edge>,
    edges_v: Vec<Edge>,
    /// A noisy background pixel's level for each 16-bit draw (empty without noise).
    background: Vec<u16>,
    /// The same for a pixel wholly inside the target (coverage 1).
    inside: Vec<u16>,
}

/// Φ⁻¹((k + ½)/65 536) for k = 0 … 65 535, rescaled so the table has unit variance: the
/// renderer's Gaussian variates (computed once per process).
pub fn normal_quantiles() -> &'static [f32] {
    static TABLE: OnceLock<Vec<f32>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let n = 1usize << 16;
        let z: Vec<f64> = (0..n)
            .map(|k| inverse_normal_cdf((k as f64 + 0.5) / n as f64))
            .collect();
        let var = z.iter().map(|v| v * v).sum::<f64>() / n as f64;
        let s = 1.0 / var.sqrt();
        z.iter().map(|v| (v * s) as f32).collect()
    })
}

/// Φ⁻¹(p) for 0 < p < 1: Acklam's rational approximation refined by one Halley step on
/// erfc (error ≈ 1e-15).
pub fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let p_low = 0.02425;
    let x = if p < p_low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - p_low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    // Halley step: e = Φ(x) − p
    let e = 0.5 * libm::erfc(-x / std::f64::consts::SQRT_2) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (0.5 * x * x).exp();
    x - u / (1.0 + 0.5 * x * u)
}

/// The level a noisy pixel of ideal level `ideal` takes for each of the 65 536 draws
/// (empty without noise): the same arithmetic as [`Renderer::render`]'s per-pixel path,
/// tabulated once for the two levels most pixels have — the background (coverage 0) and
/// the target's inside (coverage 1).
fn noisy_levels(c: &RenderConfig, ideal: f64) -> Vec<u16> {
    let shot = if c.gain > 0.0 { 1.0 / c.gain } else { 0.0 };
    if shot == 0.0 && c.read_noise == 0.0 {
        return Vec::new();
    }
    let max = f64::from(max_level(c.bits));
    let var_r = c.read_noise * c.read_noise;
    let std = (ideal.max(0.0) * shot + var_r).sqrt();
    normal_quantiles()
        .iter()
        .map(|&z| quantise(ideal + std * f64::from(z), max))
        .collect()
}

/// I_b + (I_t − I_b) A: a pixel's level before noise, for coverage A.
#[inline(always)]
fn ideal_level(c: &RenderConfig, a: f64) -> f64 {
    c.background_level + (c.target_level - c.background_level) * a
}

/// Clipping to [0, max] and rounding: v ≥ 0 after the clamp, so ⌊v + ½⌋ (the cast
/// truncates) rounds half up; cheaper than f64::round, a library call on baseline x86-64.
#[inline(always)]
fn quantise(v: f64, max: f64) -> u16 {
    (v.clamp(0.0, max) + 0.5) as u16
}

/// SplitMix64's golden-ratio increment (odd).
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function (Stafford's mix 13): a bijection of u64 whose outputs for
/// consecutive inputs pass BigCrush.
#[inline(always)]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The key of frame `frame` of noise `seed`: a pseudorandom 64-bit value per (seed, frame).
#[inline]
fn frame_key(seed: u64, frame: u64) -> u64 {
    mix64(mix64(seed ^ 0x5EED_0FF1_A3E5) ^ frame.wrapping_mul(GAMMA).wrapping_add(GAMMA))
}

/// 64 random bits for pixels 4b … 4b + 3 of the frame whose key is `key`: SplitMix64's
/// b-th output from the state `key`.
#[inline(always)]
pub(crate) fn noise_word(key: u64, block: u64) -> u64 {
    mix64(key.wrapping_add(block.wrapping_add(1).wrapping_mul(GAMMA)))
}

/// Consecutive pixels' standard normal variates: 16 bits each from [`noise_word`].
struct Normals {
    key: u64,
    table: &'static [f32],
    block: u64,
    word: u64,
    lane: u32,
}

impl Normals {
    /// Positioned at pixel index `p` (= j·width + i) of the frame with key `key`.
    fn at(key: u64, table: &'static [f32], p: u64) -> Self {
        let block = p / 4;
        Self {
            key,
            table,
            block,
            word: noise_word(key, block),
            lane: (p % 4) as u32,
        }
    }
    /// The next pixel's 16 random bits.
    #[inline(always)]
    fn next_bits(&mut self) -> usize {
        if self.lane == 4 {
            self.block += 1;
            self.word = noise_word(self.key, self.block);
            self.lane = 0;
        }
        let k = (self.word >> (16 * self.lane)) as u16;
        self.lane += 1;
        usize::from(k)
    }
    /// Fills consecutive pixels with `lut[bits]`, four pixels per 64-bit draw.
    fn fill(&mut self, px: &mut [u16], lut: &[u16; 1 << 16]) {
        let mut k = 0;
        while self.lane < 4 && k < px.len() {
            px[k] = lut[self.next_bits()];
            k += 1;
        }
        let mut chunks = px[k..].chunks_exact_mut(4);
        for c in &mut chunks {
            self.block += 1;
            let w = noise_word(self.key, self.block);
            c[0] = lut[usize::from(w as u16)];
            c[1] = lut[usize::from((w >> 16) as u16)];
            c[2] = lut[usize::from((w >> 32) as u16)];
            c[3] = lut[usize::from((w >> 48) as u16)];
        }
        for p in chunks.into_remainder() {
            *p = lut[self.next_bits()];
        }
    }
    /// The next pixel's standard normal variate.
    #[inline(always)]
    fn next(&mut self) -> f64 {
        let k = self.next_bits();
        f64::from(self.table[k])
    }
}

/// The pixels whose coverage a frame computed: columns `i0 .. i0 + width`, rows
/// `j0 .. j0 + height` (may extend beyond the sensor by the defocus kernel's radius).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Window {
    i0: i64,
    j0: i64,
    width: usize,
    height: usize,
}

impl Renderer {
    /// Validates the configuration and allocates every buffer a frame needs.
    pub fn new(config: RenderConfig) -> Result<Self, Error> {
        config.validate()?;
        let k = config.kernel_radius();
        let mut kernel: Vec<f64> = (0..=2 * k)
            .map(|d| {
                let x = d as f64 - k as f64;
                if config.defocus > 0.0 {
                    (-0.5 * x * x / (config.defocus * config.defocus)).exp()
                } else {
                    1.0
                }
            })
            .collect();
        let sum: f64 = kernel.iter().sum();
        kernel.iter_mut().for_each(|w| *w /= sum);
        let n = (config.width as usize + 2 * k) * (config.height as usize + 2 * k);
        Ok(Self {
            config,
            kernel,
            coverage: vec![0.0; n],
            scratch: if k > 0 { vec![0.0; n] } else { Vec::new() },
            edges_u: vec![Edge::default(); config.width as usize + 2 * k + 2],
            edges_v: vec![Edge::default(); config.height as usize + 2 * k + 2],
            background: noisy_levels(&config, ideal_level(&config, 0.0)),
            inside: noisy_levels(&config, ideal_level(&config, 1.0)),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &RenderConfig {
        &self.config
    }

    /// A black image of the sensor's size and depth, to render into.
    pub fn new_image(&self) -> Image {
        // validated sizes: cannot fail
        Image::new(self.config.width, self.config.height, self.config.bits)
            .unwrap_or_else(|_| unreachable!("validated in Renderer::new"))
    }

    /// Renders frame `frame` over `region` of `out` (pixels outside it are left as they
    /// are): the disc centred at `y` = (u, v) px at the end of the exposure, moving at
    /// `y_dot` px/s.
    pub fn render(
        &mut self,
        frame: u64,
        y: [f64; 2],
        y_dot: [f64; 2],
        region: Roi,
        out: &mut Image,
    ) -> Result<(), Error> {
        let c = &self.config;
        if out.width() != c.width || out.height() != c.height || out.bits() != c.bits {
            return Err(Error::Invalid {
                field: "image",
                reason: format!(
                    "{} × {} at {} bits, the sensor is {} × {} at {} bits",
                    out.width(),
                    out.height(),
                    out.bits(),
                    c.width,
                    c.height,
                    c.bits
                ),
            });
        }
        if region.is_empty() || region.u1() > c.width || region.v1() > c.height {
            return Err(Error::Invalid {
                field: "region",
                reason: format!("{region:?} is empty or leaves the sensor"),
            });
        }
        if !(y.iter().chain(&y_dot).all(|v| v.is_finite())) {
            return Err(Error::Invalid {
                field: "y",
                reason: format!("position {y:?} or velocity {y_dot:?} is not finite"),
            });
        }
        let window = self.accumulate(y, y_dot, region);
        if self.config.defocus > 0.0 {
            self.blur(window);
        }
        self.write(frame, window, region, out);
        Ok(())
    }

    /// Ā over the window that can hold coverage inside `region` (plus the kernel's reach).
    fn accumulate(&mut self, y: [f64; 2], y_dot: [f64; 2], region: Roi) -> Window {
        let c = self.config;
        let r = c.radius;
        let k = c.kernel_radius() as i64;
        let n = c.exposure_samples(y_dot);
        let centre = |s: u32| {
            let back = c.exposure * (1.0 - (f64::from(s) + 0.5) / f64::from(n));
            [y[0] - y_dot[0] * back, y[1] - y_dot[1] * back]
        };
        let (a, b) = (centre(0), centre(n - 1));
        let span = |lo: f64, hi: f64, r0: i64, r1: i64| -> (i64, i64) {
            // pixels touching [lo − ρ, hi + ρ], grown by k, within [r0 − k, r1 + k)
            let p0 = ((lo - r - 0.5).floor().max(-1e15) as i64 - k).max(r0 - k);
            let p1 = ((hi + r + 0.5).ceil().min(1e15) as i64 + 1 + k).min(r1 + k);
            (p0, p1)
        };
        let (i0, i1) = span(
            a[0].min(b[0]),
            a[0].max(b[0]),
            i64::from(region.u0),
            i64::from(region.u1()),
        );
        let (j0, j1) = span(
            a[1].min(b[1]),
            a[1].max(b[1]),
            i64::from(region.v0),
            i64::from(region.v1()),
        );
        if i1 <= i0 || j1 <= j0 {
            return Window::default();
        }
        let w = Window {
            i0,
            j0,
            width: (i1 - i0) as usize,
            height: (j1 - j0) as usize,
        };
        let cov = &mut self.coverage[..w.width * w.height];
        cov.fill(0.0);
        let weight = 1.0 / f64::from(n);
        for s in 0..n {
            let [cx, cy] = centre(s);
            // this sample's pixels, inside the window
            let q0 = ((cx - r - 0.5).floor() as i64).max(i0);
            let q1 = ((cx + r + 0.5).ceil() as i64 + 1).min(i1);
            let p0 = ((cy - r - 0.5).floor() as i64).max(j0);
            let p1 = ((cy + r + 0.5).ceil() as i64 + 1).min(j1);
            if q1 <= q0 || p1 <= p0 {
                continue;
            }
            // edges i ± ½ and j ± ½ of this sample's pixels, as pixel_coverage forms them
            let eu = &mut self.edges_u[..(q1 - q0) as usize + 1];
            for (e, i) in eu.iter_mut().zip(q0..) {
                *e = Edge::new(i as f64 - 0.5 - cx, r);
            }
            let ev = &mut self.edges_v[..(p1 - p0) as usize + 1];
            for (e, j) in ev.iter_mut().zip(p0..) {
                *e = Edge::new(j as f64 - 0.5 - cy, r);
            }
            for (jj, ey) in ev.windows(2).enumerate() {
                let row = (p0 - j0) as usize * w.width + jj * w.width + (q0 - i0) as usize;
                for (ii, ex) in eu.windows(2).enumerate() {
                    let a = pixel_coverage_edges(&ex[0], &ex[1], &ey[0], &ey[1], r);
                    cov[row + ii] += weight * a;
                }
            }
        }
        w
    }

    /// Separable convolution of the window with the defocus kernel (zero outside it).
    fn blur(&mut self, w: Window) {
        let k = self.config.kernel_radius();
        let (ww, wh) = (w.width, w.height);
        let cov = &mut self.coverage[..ww * wh];
        let tmp = &mut self.scratch[..ww * wh];
        for j in 0..wh {
            let row = &cov[j * ww..(j + 1) * ww];
            for i in 0..ww {
                let lo = i.saturating_sub(k);
                let hi = (i + k + 1).min(ww);
                let mut s = 0.0;
                for (x, v) in row[lo..hi].iter().enumerate() {
                    s += self.kernel[lo + x + k - i] * v;
                }
                tmp[j * ww + i] = s;
            }
        }
        for i in 0..ww {
            for j in 0..wh {
                let lo = j.saturating_sub(k);
                let hi = (j + k + 1).min(wh);
                let mut s = 0.0;
                for y in lo..hi {
                    s += self.kernel[y + k - j] * tmp[y * ww + i];
                }
                cov[j * ww + i] = s;
            }
        }
    }

    /// Noise, clipping and rounding of `region`.
    fn write(&mut self, frame: u64, w: Window, region: Roi, out: &mut Image) {
        let c = self.config;
        let max = f64::from(max_level(c.bits));
        let (i_t, i_b) = (c.target_level, c.background_level);
        let shot = if c.gain > 0.0 { 1.0 / c.gain } else { 0.0 };
        let noisy = shot > 0.0 || c.read_noise > 0.0;
        let var_r = c.read_noise * c.read_noise;
        let quantise = |v: f64| quantise(v, max);
        let bg = quantise(i_b);
        let key = frame_key(c.seed, frame);
        let table = normal_quantiles();
        let width = out.width() as usize;
        let data = out.data_mut();
        for j in region.v0..region.v1() {
            let row = &mut data[j as usize * width..(j as usize + 1) * width];
            let jj = i64::from(j) - w.j0;
            let in_rows = jj >= 0 && (jj as usize) < w.height;
            // the window's columns clipped to the region
            let (a0, a1) = if in_rows {
                let a0 = w.i0.clamp(i64::from(region.u0), i64::from(region.u1())) as u32;
                let a1 =
                    (w.i0 + w.width as i64).clamp(i64::from(a0), i64::from(region.u1())) as u32;
                (a0, a1)
            } else {
                (region.u1(), region.u1())
            };
            let p0 = u64::from(j) * width as u64 + u64::from(region.u0);
            let mut normals = noisy.then(|| Normals::at(key, table, p0));
            let lut: Option<&[u16; 1 << 16]> = self.background.as_slice().try_into().ok();
            let background = |px: &mut [u16], normals: &mut Option<Normals>| match (normals, lut) {
                (Some(n), Some(lut)) => n.fill(px, lut),
                _ => px.fill(bg),
            };
            background(&mut row[region.u0 as usize..a0 as usize], &mut normals);
            if a1 > a0 {
                let cov_row = &self.coverage[jj as usize * w.width..(jj as usize + 1) * w.width];
                let off = (i64::from(a0) - w.i0) as usize;
                let inside: Option<&[u16; 1 << 16]> = self.inside.as_slice().try_into().ok();
                for (x, p) in row[a0 as usize..a1 as usize].iter_mut().enumerate() {
                    let a = cov_row[off + x];
                    *p = match (normals.as_mut(), lut, inside) {
                        // the two common levels from their tables: the same bits as below
                        (Some(n), Some(lut), _) if a == 0.0 => lut[n.next_bits()],
                        (Some(n), _, Some(inside)) if a == 1.0 => inside[n.next_bits()],
                        (Some(n), _, _) => {
                            let ideal = i_b + (i_t - i_b) * a;
                            quantise(ideal + (ideal.max(0.0) * shot + var_r).sqrt() * n.next())
                        }
                        (None, _, _) => quantise(i_b + (i_t - i_b) * a),
                    };
                }
            }
            background(&mut row[a1 as usize..region.u1() as usize], &mut normals);
        }
    }
}
