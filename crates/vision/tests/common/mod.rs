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

/// A PNG chunk: length, type, data, CRC-32 (of type and data).
pub fn chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut crc: u32 = 0xffff_ffff;
    for &b in kind.iter().chain(data) {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    let mut out = (data.len() as u32).to_be_bytes().to_vec();
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    out.extend_from_slice(&(!crc).to_be_bytes());
    out
}

/// zlib of `raw` in one stored (uncompressed) block.
pub fn zlib_stored(raw: &[u8]) -> Vec<u8> {
    let (mut a, mut b) = (1u32, 0u32);
    for &x in raw {
        a = (a + u32::from(x)) % 65521;
        b = (b + a) % 65521;
    }
    let n = raw.len() as u16;
    let mut out = vec![0x78, 0x01, 0x01];
    out.extend_from_slice(&n.to_le_bytes());
    out.extend_from_slice(&(!n).to_le_bytes());
    out.extend_from_slice(raw);
    out.extend_from_slice(&((b << 16) | a).to_be_bytes());
    out
}

/// A PNG of `width` × `height` at `depth` bits and colour type `colour`, then `chunks`
/// (already framed by [`chunk`]) and IEND.
pub fn png_header(width: u32, height: u32, depth: u8, colour: u8, chunks: &[Vec<u8>]) -> Vec<u8> {
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[depth, colour, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    for c in chunks {
        png.extend_from_slice(c);
    }
    png.extend(chunk(b"IEND", &[]));
    png
}
