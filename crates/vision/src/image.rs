//! Grey images stored as `u16` and rectangular regions of interest.

use crate::Error;

/// The largest image this crate accepts, in pixels (2²⁸: bounds every buffer before it is
/// allocated).
pub const MAX_PIXELS: u64 = 1 << 28;

/// A grey image of `bits` bits per pixel (1 ..= 16), row-major, one `u16` per pixel.
///
/// Pixel (i, j) is column i = u and row j = v, both from 0; it covers
/// [i − ½, i + ½] × [j − ½, j + ½] in image coordinates (spec 5.1), so its centre is (i, j).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    bits: u8,
    data: Vec<u16>,
}

impl Image {
    /// A black image (all zeros). Errors on zero or oversized dimensions, or bits ∉ 1 ..= 16.
    pub fn new(width: u32, height: u32, bits: u8) -> Result<Self, Error> {
        let n = check_size(width, height, bits)?;
        Ok(Self {
            width,
            height,
            bits,
            data: vec![0; n],
        })
    }

    /// An image from its pixels (row-major). Errors if `data.len() ≠ width · height` or a
    /// value exceeds 2^bits − 1.
    pub fn from_raw(width: u32, height: u32, bits: u8, data: Vec<u16>) -> Result<Self, Error> {
        let n = check_size(width, height, bits)?;
        if data.len() != n {
            return Err(Error::Invalid {
                field: "data",
                reason: format!("{} values for a {width} × {height} image", data.len()),
            });
        }
        let max = max_level(bits);
        if let Some(v) = data.iter().find(|&&v| v > max) {
            return Err(Error::Invalid {
                field: "data",
                reason: format!("value {v} exceeds 2^{bits} − 1 = {max}"),
            });
        }
        Ok(Self {
            width,
            height,
            bits,
            data,
        })
    }

    /// Width in pixels (columns, u).
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Height in pixels (rows, v).
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Bits per pixel.
    pub fn bits(&self) -> u8 {
        self.bits
    }
    /// The brightest level, 2^bits − 1.
    pub fn max_level(&self) -> u16 {
        max_level(self.bits)
    }
    /// The pixels, row-major.
    pub fn data(&self) -> &[u16] {
        &self.data
    }
    /// The pixels, row-major, mutable (values above [`max_level`](Self::max_level) are
    /// the caller's responsibility).
    pub fn data_mut(&mut self) -> &mut [u16] {
        &mut self.data
    }
    /// Pixel (i, j) = (column, row), or `None` outside the image.
    pub fn get(&self, i: u32, j: u32) -> Option<u16> {
        (i < self.width && j < self.height)
            .then(|| self.data[j as usize * self.width as usize + i as usize])
    }
    /// The whole image as a region.
    pub fn full(&self) -> Roi {
        Roi::new(0, 0, self.width, self.height)
    }
    /// Sets every pixel to `level` (clipped to the maximum level).
    pub fn fill(&mut self, level: u16) {
        let level = level.min(self.max_level());
        self.data.fill(level);
    }
}

/// 2^bits − 1 for bits in 1 ..= 16.
pub(crate) fn max_level(bits: u8) -> u16 {
    ((1u32 << bits.clamp(1, 16)) - 1) as u16
}

fn check_size(width: u32, height: u32, bits: u8) -> Result<usize, Error> {
    if !(1..=16).contains(&bits) {
        return Err(Error::Invalid {
            field: "bits",
            reason: format!("{bits} is not in 1 ..= 16"),
        });
    }
    let n = u64::from(width) * u64::from(height);
    if width == 0 || height == 0 || n > MAX_PIXELS {
        return Err(Error::Invalid {
            field: "size",
            reason: format!("{width} × {height} is empty or above {MAX_PIXELS} pixels"),
        });
    }
    usize::try_from(n).map_err(|_| Error::Invalid {
        field: "size",
        reason: format!("{width} × {height} does not fit in memory"),
    })
}

/// A rectangle of pixels: columns `u0 .. u0 + width`, rows `v0 .. v0 + height`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Roi {
    /// First column.
    pub u0: u32,
    /// First row.
    pub v0: u32,
    /// Number of columns.
    pub width: u32,
    /// Number of rows.
    pub height: u32,
}

impl Roi {
    /// Columns `u0 .. u0 + width`, rows `v0 .. v0 + height`.
    pub const fn new(u0: u32, v0: u32, width: u32, height: u32) -> Self {
        Self {
            u0,
            v0,
            width,
            height,
        }
    }
    /// One past the last column.
    pub fn u1(&self) -> u32 {
        self.u0.saturating_add(self.width)
    }
    /// One past the last row.
    pub fn v1(&self) -> u32 {
        self.v0.saturating_add(self.height)
    }
    /// No pixel.
    pub fn is_empty(&self) -> bool {
        self.width == 0 || self.height == 0
    }
    /// Number of pixels.
    pub fn area(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }
    /// Whether pixel (i, j) lies inside.
    pub fn contains(&self, i: u32, j: u32) -> bool {
        i >= self.u0 && i < self.u1() && j >= self.v0 && j < self.v1()
    }
    /// Grown by `m` pixels on every side, then clipped to a `width` × `height` image.
    pub fn grow_within(&self, m: u32, width: u32, height: u32) -> Self {
        let u0 = self.u0.saturating_sub(m);
        let v0 = self.v0.saturating_sub(m);
        let u1 = self.u1().saturating_add(m).min(width);
        let v1 = self.v1().saturating_add(m).min(height);
        Self::new(u0, v0, u1.saturating_sub(u0), v1.saturating_sub(v0))
    }
    /// Clipped to a `width` × `height` image.
    pub fn clip(&self, width: u32, height: u32) -> Self {
        self.grow_within(0, width, height)
    }
    /// The square of half-size `r` (pixels) around the point (u, v), clipped to the image.
    pub fn around(u: f64, v: f64, r: f64, width: u32, height: u32) -> Self {
        let lo = |c: f64, n: u32| (c - r).floor().clamp(0.0, f64::from(n)) as u32;
        let hi = |c: f64, n: u32| ((c + r).floor() + 1.0).clamp(0.0, f64::from(n)) as u32;
        let (u0, u1) = (lo(u, width), hi(u, width));
        let (v0, v1) = (lo(v, height), hi(v, height));
        Self::new(u0, v0, u1.saturating_sub(u0), v1.saturating_sub(v0))
    }
}
