//! Reading and writing frames as PNG or PGM/PPM (feature `io`): the edge, not the core.
//!
//! Reading accepts PNG (grey, grey + alpha, RGB, RGBA, palette; 1 to 16 bits) and the
//! Netpbm formats P2/P5 (grey) and P3/P6 (colour). Colour becomes grey by the Rec. 601
//! luma (0.299 R + 0.587 G + 0.114 B, rounded); alpha is ignored. Bit depth: 8 for PNGs of
//! up to 8 bits, 16 for 16-bit PNGs, ⌈log2(maxval + 1)⌉ for Netpbm. Writing is atomic (a
//! temporary file beside the target, then a rename).

use crate::{Image, MAX_PIXELS};
use std::fmt;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

/// A file that could not be read or written, and why.
#[derive(Debug)]
pub struct IoError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong.
    pub reason: String,
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.reason)
    }
}

impl std::error::Error for IoError {}

fn err(path: &Path, reason: impl fmt::Display) -> IoError {
    IoError {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    }
}

/// Reads a PNG or Netpbm file (chosen by its first bytes, not its name) as a grey image.
pub fn read_image(path: &Path) -> Result<Image, IoError> {
    let mut file = File::open(path).map_err(|e| err(path, e))?;
    let mut magic = [0u8; 8];
    let n = read_up_to(&mut file, &mut magic).map_err(|e| err(path, e))?;
    if n == 0 {
        return Err(err(path, "the file is empty"));
    }
    let file = File::open(path).map_err(|e| err(path, e))?;
    if magic[..n].starts_with(b"\x89PNG") {
        read_png(path, file)
    } else if n >= 2 && magic[0] == b'P' && matches!(magic[1], b'2' | b'3' | b'5' | b'6') {
        read_pnm(path, file)
    } else {
        Err(err(path, "neither a PNG nor a PGM/PPM file"))
    }
}

fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

fn luma(r: u32, g: u32, b: u32) -> u16 {
    ((299 * r + 587 * g + 114 * b + 500) / 1000) as u16
}

fn check_dims(path: &Path, w: u64, h: u64) -> Result<(u32, u32), IoError> {
    if w == 0 || h == 0 {
        return Err(err(path, format!("the image is empty ({w} × {h})")));
    }
    if w * h > MAX_PIXELS || w > u64::from(u32::MAX) || h > u64::from(u32::MAX) {
        return Err(err(
            path,
            format!("{w} × {h} is above the limit of {MAX_PIXELS} pixels"),
        ));
    }
    Ok((w as u32, h as u32))
}

fn read_png(path: &Path, file: File) -> Result<Image, IoError> {
    let mut decoder = png::Decoder::new_with_limits(
        BufReader::new(file),
        png::Limits {
            bytes: 8 * MAX_PIXELS as usize,
        },
    );
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(|e| err(path, e))?;
    let (w, h) = {
        let info = reader.info();
        // A palette the format does not allow (more entries than the bit depth can index,
        // or more transparency entries than colours) is refused here: the decoder's
        // palette expansion would panic on it.
        if info.color_type == png::ColorType::Indexed {
            let colours = info.palette.as_ref().map_or(0, |p| p.len() / 3);
            let most = 1usize << (info.bit_depth as u8).min(8);
            let alphas = info.trns.as_ref().map_or(0, |t| t.len());
            if info.palette.as_ref().is_some_and(|p| p.len() % 3 != 0)
                || colours > most
                || alphas > colours
            {
                return Err(err(
                    path,
                    format_args!(
                        "its palette has {colours} colours and {alphas} transparency entries; at most {most} colours at {} bits, and no more transparency entries than colours",
                        info.bit_depth as u8
                    ),
                ));
            }
        }
        check_dims(path, u64::from(info.width), u64::from(info.height))?
    };
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buf).map_err(|e| err(path, e))?;
    // An animated PNG's first frame may be smaller than the image (an fcTL before IDAT):
    // only whole-image frames are read.
    if (frame.width, frame.height) != (w, h) {
        return Err(err(
            path,
            format_args!(
                "its first frame is {} × {} px, the image {w} × {h} px (an animated PNG): not supported",
                frame.width, frame.height
            ),
        ));
    }
    let (color, depth) = (frame.color_type, frame.bit_depth);
    let bytes = &buf[..frame.buffer_size().min(buf.len())];
    let sixteen = depth == png::BitDepth::Sixteen;
    let channels = match color {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err(err(path, "palette not expanded")),
    };
    let sample = |k: usize| -> u32 {
        if sixteen {
            u32::from(u16::from_be_bytes([bytes[2 * k], bytes[2 * k + 1]]))
        } else {
            u32::from(bytes[k])
        }
    };
    let n = w as usize * h as usize;
    let line = frame.line_size;
    let per_sample = if sixteen { 2 } else { 1 };
    // Every sample the loop below reads lies inside the decoded frame.
    let needed = (h as usize).saturating_sub(1) * line + w as usize * channels * per_sample;
    if n > 0 && bytes.len() < needed {
        return Err(err(
            path,
            format_args!(
                "the decoded frame has {} bytes, {needed} are needed",
                bytes.len()
            ),
        ));
    }
    let mut data = Vec::with_capacity(n);
    for j in 0..h as usize {
        let row = j * line / per_sample;
        for i in 0..w as usize {
            let k = row + i * channels;
            data.push(if channels >= 3 {
                luma(sample(k), sample(k + 1), sample(k + 2))
            } else {
                sample(k) as u16
            });
        }
    }
    Image::from_raw(w, h, if sixteen { 16 } else { 8 }, data).map_err(|e| err(path, e))
}

/// A Netpbm header token reader (whitespace and `#` comments).
fn token(bytes: &[u8], pos: &mut usize) -> Option<u64> {
    loop {
        while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        if *pos < bytes.len() && bytes[*pos] == b'#' {
            while *pos < bytes.len() && bytes[*pos] != b'\n' {
                *pos += 1;
            }
        } else {
            break;
        }
    }
    let start = *pos;
    while *pos < bytes.len() && bytes[*pos].is_ascii_digit() {
        *pos += 1;
    }
    if *pos == start || *pos - start > 12 {
        return None;
    }
    std::str::from_utf8(&bytes[start..*pos]).ok()?.parse().ok()
}

fn read_pnm(path: &Path, file: File) -> Result<Image, IoError> {
    let len = file.metadata().map_err(|e| err(path, e))?.len();
    if len > 16 * MAX_PIXELS {
        return Err(err(path, format!("{len} bytes is too large")));
    }
    let mut bytes = Vec::new();
    BufReader::new(file)
        .read_to_end(&mut bytes)
        .map_err(|e| err(path, e))?;
    let kind = bytes[1];
    let mut pos = 2;
    let field = |name: &str, pos: &mut usize| {
        token(&bytes, pos).ok_or_else(|| err(path, format!("bad or missing {name} in the header")))
    };
    let w = field("width", &mut pos)?;
    let h = field("height", &mut pos)?;
    let maxval = field("maxval", &mut pos)?;
    if !(1..=65535).contains(&maxval) {
        return Err(err(path, format!("maxval {maxval} is not in 1 ..= 65535")));
    }
    let (w, h) = check_dims(path, w, h)?;
    let channels = if matches!(kind, b'3' | b'6') { 3 } else { 1 };
    let n = w as usize * h as usize;
    let bits = (16 - (maxval as u16).leading_zeros()) as u8;
    let mut samples: Vec<u32> = Vec::with_capacity(n * channels);
    if matches!(kind, b'5' | b'6') {
        pos += 1; // the single whitespace after maxval
        let wide = maxval > 255;
        let need = n * channels * if wide { 2 } else { 1 };
        let body = bytes
            .get(pos..pos + need)
            .ok_or_else(|| err(path, format!("truncated: {need} bytes of pixels expected")))?;
        if wide {
            samples.extend(
                body.chunks_exact(2)
                    .map(|c| u32::from(u16::from_be_bytes([c[0], c[1]]))),
            );
        } else {
            samples.extend(body.iter().map(|&b| u32::from(b)));
        }
    } else {
        for k in 0..n * channels {
            let v = token(&bytes, &mut pos)
                .ok_or_else(|| err(path, format!("sample {k} is missing or not a number")))?;
            samples.push(v.min(u64::from(u32::MAX)) as u32);
        }
    }
    if let Some(v) = samples.iter().find(|&&v| u64::from(v) > maxval) {
        return Err(err(path, format!("sample {v} exceeds maxval {maxval}")));
    }
    let data: Vec<u16> = if channels == 3 {
        samples
            .chunks_exact(3)
            .map(|c| luma(c[0], c[1], c[2]))
            .collect()
    } else {
        samples.iter().map(|&v| v as u16).collect()
    };
    Image::from_raw(w, h, bits, data).map_err(|e| err(path, e))
}

/// Writes a grey PNG: 8-bit for images of up to 8 bits, else 16-bit (levels unscaled).
pub fn write_png(path: &Path, image: &Image) -> Result<(), IoError> {
    records::write_atomic_with(path, |out| {
        let mut enc = png::Encoder::new(out, image.width(), image.height());
        enc.set_color(png::ColorType::Grayscale);
        let wide = image.bits() > 8;
        enc.set_depth(if wide {
            png::BitDepth::Sixteen
        } else {
            png::BitDepth::Eight
        });
        let mut w = enc.write_header().map_err(std::io::Error::other)?;
        let bytes: Vec<u8> = if wide {
            image.data().iter().flat_map(|v| v.to_be_bytes()).collect()
        } else {
            image.data().iter().map(|&v| v as u8).collect()
        };
        w.write_image_data(&bytes).map_err(std::io::Error::other)?;
        w.finish().map_err(std::io::Error::other)
    })
    .map_err(|e| err(path, e))
}

/// Writes a binary PGM (P5) with maxval 2^bits − 1, atomically (records::write_atomic_with:
/// an exclusive temporary, never through a planted symlink, synced, renamed).
pub fn write_pgm(path: &Path, image: &Image) -> Result<(), IoError> {
    records::write_atomic_with(path, |out| {
        write!(
            out,
            "P5\n{} {}\n{}\n",
            image.width(),
            image.height(),
            image.max_level()
        )?;
        if image.max_level() > 255 {
            let bytes: Vec<u8> = image.data().iter().flat_map(|v| v.to_be_bytes()).collect();
            out.write_all(&bytes)
        } else {
            let bytes: Vec<u8> = image.data().iter().map(|&v| v as u8).collect();
            out.write_all(&bytes)
        }
    })
    .map_err(|e| err(path, e))
}
