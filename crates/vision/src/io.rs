//! Reading and writing frames as PNG or PGM/PPM (feature `io`): the edge, not the core.
//!
//! Reading accepts PNG (grey, grey + alpha, RGB, RGBA, palette; 1 to 16 bits) and the
//! Netpbm formats P2/P5 (grey) and P3/P6 (colour). Colour becomes grey by the Rec. 601
//! luma (0.299 R + 0.587 G + 0.114 B, rounded); alpha is ignored. Bit depth: 8 for PNGs of
//! up to 8 bits, 16 for 16-bit PNGs, ⌈log2(maxval + 1)⌉ for Netpbm. Writing is atomic (a
//! temporary file beside the target, then a rename).
//!
//! Every input is read once, front to back, through a bounded reader, whatever it is (a
//! file, a pipe, a FIFO, `/dev/stdin`): the format is told from its first bytes, and at
//! most [`ReadLimits::file_bytes`] + 1 bytes are ever read. Before the decoded frame is
//! allocated, its size from the header — width × height × channels × bytes per sample —
//! is checked against [`ReadLimits::frame_bytes`] (1 GiB by default). Netpbm is decoded
//! a row at a time, so reading a frame holds the grey image (2 bytes a pixel) and one row;
//! PNG also holds the decoded frame.

use crate::{Image, MAX_PIXELS};
use std::fmt;
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// The default bound on one decoded frame, bytes: 1 GiB.
pub const DEFAULT_MAX_FRAME_BYTES: u64 = 1 << 30;

/// Bytes a file may hold beyond 4 × [`ReadLimits::frame_bytes`]: headers, comments and
/// metadata chunks.
pub const FILE_SLACK_BYTES: u64 = 1 << 20;

/// What reading one frame may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// The most bytes of one decoded frame, width × height × channels × bytes per sample
    /// as its header gives them (a PNG's channels and samples after palette and low-bit
    /// expansion: a 16-bit RGBA pixel is 8 bytes, an 8-bit grey one 1). A larger frame is
    /// [`IoErrorKind::FrameTooLarge`] before it is allocated.
    pub frame_bytes: u64,
}

impl Default for ReadLimits {
    fn default() -> Self {
        Self {
            frame_bytes: DEFAULT_MAX_FRAME_BYTES,
        }
    }
}

impl ReadLimits {
    /// The most bytes read from one file: 4 × [`Self::frame_bytes`] +
    /// [`FILE_SLACK_BYTES`] (an ASCII Netpbm file spends up to 4 characters on a sample
    /// byte, "255 "; a PNG is rarely larger than its decoded frame). One byte more is
    /// [`IoErrorKind::FileTooLarge`].
    pub fn file_bytes(&self) -> u64 {
        self.frame_bytes
            .saturating_mul(4)
            .saturating_add(FILE_SLACK_BYTES)
    }
}

/// Why a file could not be read or written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum IoErrorKind {
    /// The operating system's error: the file cannot be opened, read or written.
    Io,
    /// Not a PNG or Netpbm file, or a malformed, truncated or unsupported one.
    Format,
    /// More than [`MAX_PIXELS`] pixels.
    TooManyPixels,
    /// The decoded frame would exceed [`ReadLimits::frame_bytes`] (or a PNG decoder's
    /// own buffers, its chunks, that bound + [`FILE_SLACK_BYTES`]).
    FrameTooLarge,
    /// The input holds more than [`ReadLimits::file_bytes`] bytes.
    FileTooLarge,
}

impl IoErrorKind {
    /// Whether the input exceeds a size bound (pixels, frame bytes or file bytes).
    pub fn is_too_large(self) -> bool {
        matches!(
            self,
            Self::TooManyPixels | Self::FrameTooLarge | Self::FileTooLarge
        )
    }
}

/// A file that could not be read or written, and why.
#[derive(Debug)]
pub struct IoError {
    /// The file.
    pub path: PathBuf,
    /// What kind of failure.
    pub kind: IoErrorKind,
    /// What went wrong.
    pub reason: String,
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.reason)
    }
}

impl std::error::Error for IoError {}

fn error(path: &Path, kind: IoErrorKind, reason: impl fmt::Display) -> IoError {
    IoError {
        path: path.to_path_buf(),
        kind,
        reason: reason.to_string(),
    }
}

fn err(path: &Path, reason: impl fmt::Display) -> IoError {
    error(path, IoErrorKind::Format, reason)
}

fn os_err(path: &Path, e: std::io::Error) -> IoError {
    error(path, IoErrorKind::Io, e)
}

/// Reads a PNG or Netpbm file (chosen by its first bytes, not its name) as a grey image,
/// within the default [`ReadLimits`].
pub fn read_image(path: &Path) -> Result<Image, IoError> {
    read_image_with(path, &ReadLimits::default())
}

/// [`read_image`] within `limits`. The file is opened once and read front to back, so a
/// pipe, a FIFO or `/dev/stdin` is read as a regular file is, and as far only.
pub fn read_image_with(path: &Path, limits: &ReadLimits) -> Result<Image, IoError> {
    let file = File::open(path).map_err(|e| os_err(path, e))?;
    decode_image(path, file, limits)
}

/// Decodes the PNG or Netpbm image that `input` holds (its first bytes tell which),
/// reading at most `limits.file_bytes() + 1` bytes of it; `name` names it in errors.
pub fn decode_image(name: &Path, input: impl Read, limits: &ReadLimits) -> Result<Image, IoError> {
    let mut input = Bounded {
        inner: input,
        left: limits.file_bytes(),
        exceeded: false,
    };
    let result = decode_bounded(name, &mut input, limits);
    match result {
        Err(_) if input.exceeded => Err(error(
            name,
            IoErrorKind::FileTooLarge,
            format_args!(
                "more than {} bytes (4 × the {} bytes a frame may decode to, + {FILE_SLACK_BYTES})",
                limits.file_bytes(),
                limits.frame_bytes
            ),
        )),
        r => r,
    }
}

fn decode_bounded<R: Read>(
    path: &Path,
    input: &mut Bounded<R>,
    limits: &ReadLimits,
) -> Result<Image, IoError> {
    let mut magic = [0u8; 8];
    let n = read_up_to(input, &mut magic).map_err(|e| os_err(path, e))?;
    if n == 0 {
        return Err(err(path, "the file is empty"));
    }
    let whole = BufReader::new((&magic[..n]).chain(input));
    if magic[..n].starts_with(b"\x89PNG") {
        read_png(path, whole, limits)
    } else if n >= 2 && magic[0] == b'P' && matches!(magic[1], b'2' | b'3' | b'5' | b'6') {
        read_pnm(path, whole, limits)
    } else {
        Err(err(path, "neither a PNG nor a PGM/PPM file"))
    }
}

/// A reader that yields at most `left` bytes, and records whether the input held more
/// (it reads one byte beyond `left` to know).
struct Bounded<R> {
    inner: R,
    left: u64,
    exceeded: bool,
}

impl<R: Read> Read for Bounded<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        if self.left == 0 {
            let mut one = [0u8; 1];
            return match self.inner.read(&mut one)? {
                0 => Ok(0),
                _ => {
                    self.exceeded = true;
                    Err(std::io::Error::other("the input exceeds its size bound"))
                }
            };
        }
        let most = buf
            .len()
            .min(usize::try_from(self.left).unwrap_or(usize::MAX));
        let k = self.inner.read(&mut buf[..most])?;
        self.left -= k as u64;
        Ok(k)
    }
}

fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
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
    if w.saturating_mul(h) > MAX_PIXELS || w > u64::from(u32::MAX) || h > u64::from(u32::MAX) {
        return Err(error(
            path,
            IoErrorKind::TooManyPixels,
            format!("{w} × {h} is above the limit of {MAX_PIXELS} pixels"),
        ));
    }
    Ok((w as u32, h as u32))
}

/// The decoded frame's bytes, w × h × channels × bytes per sample, against the bound.
fn check_frame(
    path: &Path,
    (w, h): (u32, u32),
    channels: usize,
    sample_bytes: usize,
    limits: &ReadLimits,
) -> Result<(), IoError> {
    let bytes = u128::from(w) * u128::from(h) * channels as u128 * sample_bytes as u128;
    if bytes > u128::from(limits.frame_bytes) {
        let plural = if channels == 1 { "" } else { "s" };
        return Err(error(
            path,
            IoErrorKind::FrameTooLarge,
            format_args!(
                "{w} × {h} px, {channels} channel{plural} of {sample_bytes} byte{}: {bytes} bytes decoded, above the bound of {} bytes a frame",
                if sample_bytes == 1 { "" } else { "s" },
                limits.frame_bytes
            ),
        ));
    }
    Ok(())
}

fn png_err(path: &Path, e: png::DecodingError, limits: &ReadLimits) -> IoError {
    match e {
        png::DecodingError::IoError(e) => os_err(path, e),
        png::DecodingError::LimitsExceeded => error(
            path,
            IoErrorKind::FrameTooLarge,
            format_args!(
                "its chunks need more than {} bytes of memory (the bound of {} bytes a frame, + {FILE_SLACK_BYTES})",
                limits.frame_bytes.saturating_add(FILE_SLACK_BYTES),
                limits.frame_bytes
            ),
        ),
        e => err(path, e),
    }
}

fn read_png(path: &Path, input: impl BufRead, limits: &ReadLimits) -> Result<Image, IoError> {
    // The decoder's own buffers (chunks, metadata, rows) within the frame bound and the
    // slack; the frame buffer below is checked against the bound before it is made.
    let own = limits.frame_bytes.saturating_add(FILE_SLACK_BYTES);
    let mut decoder = png::Decoder::new_with_limits(
        input,
        png::Limits {
            bytes: usize::try_from(own).unwrap_or(usize::MAX),
        },
    );
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(|e| png_err(path, e, limits))?;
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
    let (out_color, out_depth) = reader.output_color_type();
    let out_sample = if out_depth == png::BitDepth::Sixteen {
        2
    } else {
        1
    };
    check_frame(path, (w, h), out_color.samples(), out_sample, limits)?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| png_err(path, e, limits))?;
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

/// The next byte of `r` without consuming it (`None` at the end).
fn peek(r: &mut impl BufRead) -> std::io::Result<Option<u8>> {
    loop {
        match r.fill_buf() {
            Ok(b) => return Ok(b.first().copied()),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}

/// A Netpbm token: a number of at most 12 digits after whitespace and `#` comments
/// (`None` when there is none, or it is longer).
fn token(r: &mut impl BufRead) -> std::io::Result<Option<u64>> {
    loop {
        match peek(r)? {
            Some(b) if b.is_ascii_whitespace() => r.consume(1),
            Some(b'#') => {
                while let Some(b) = peek(r)? {
                    r.consume(1);
                    if b == b'\n' {
                        break;
                    }
                }
            }
            _ => break,
        }
    }
    let mut value = 0u64;
    let mut digits = 0;
    while let Some(b) = peek(r)? {
        if !b.is_ascii_digit() {
            break;
        }
        r.consume(1);
        digits += 1;
        if digits > 12 {
            return Ok(None);
        }
        value = 10 * value + u64::from(b - b'0');
    }
    Ok((digits > 0).then_some(value))
}

fn read_pnm(path: &Path, mut input: impl BufRead, limits: &ReadLimits) -> Result<Image, IoError> {
    let mut magic = [0u8; 2];
    input.read_exact(&mut magic).map_err(|e| os_err(path, e))?;
    let kind = magic[1];
    let mut field = |name: &str| {
        token(&mut input)
            .map_err(|e| os_err(path, e))?
            .ok_or_else(|| err(path, format!("bad or missing {name} in the header")))
    };
    let w = field("width")?;
    let h = field("height")?;
    let maxval = field("maxval")?;
    if !(1..=65535).contains(&maxval) {
        return Err(err(path, format!("maxval {maxval} is not in 1 ..= 65535")));
    }
    let (w, h) = check_dims(path, w, h)?;
    let channels = if matches!(kind, b'3' | b'6') { 3 } else { 1 };
    let wide = maxval > 255;
    check_frame(path, (w, h), channels, if wide { 2 } else { 1 }, limits)?;
    let n = w as usize * h as usize;
    let bits = (16 - (maxval as u16).leading_zeros()) as u8;
    let mut data: Vec<u16> = Vec::with_capacity(n);
    let mut pixel = [0u32; 3];
    let push = |data: &mut Vec<u16>, px: &[u32]| {
        if let Some(v) = px.iter().find(|&&v| u64::from(v) > maxval) {
            return Err(err(path, format!("sample {v} exceeds maxval {maxval}")));
        }
        data.push(if channels == 3 {
            luma(px[0], px[1], px[2])
        } else {
            px[0] as u16
        });
        Ok(())
    };
    if matches!(kind, b'5' | b'6') {
        // the single whitespace after maxval
        let mut one = [0u8; 1];
        input
            .read_exact(&mut one)
            .map_err(|_| err(path, "truncated: no pixels after the header"))?;
        let sample = if wide { 2 } else { 1 };
        let mut row = vec![0u8; w as usize * channels * sample];
        for j in 0..h {
            input.read_exact(&mut row).map_err(|e| match e.kind() {
                std::io::ErrorKind::UnexpectedEof => err(
                    path,
                    format_args!(
                        "truncated: {} bytes of pixels expected, the file ends in row {j}",
                        n * channels * sample
                    ),
                ),
                _ => os_err(path, e),
            })?;
            for px in row.chunks_exact(channels * sample) {
                for (c, s) in px.chunks_exact(sample).enumerate() {
                    pixel[c] = if wide {
                        u32::from(u16::from_be_bytes([s[0], s[1]]))
                    } else {
                        u32::from(s[0])
                    };
                }
                push(&mut data, &pixel[..channels])?;
            }
        }
    } else {
        for k in 0..n {
            for (c, p) in pixel.iter_mut().enumerate().take(channels) {
                let v = token(&mut input)
                    .map_err(|e| os_err(path, e))?
                    .ok_or_else(|| {
                        err(
                            path,
                            format!("sample {} is missing or not a number", k * channels + c),
                        )
                    })?;
                *p = v.min(u64::from(u32::MAX)) as u32;
            }
            push(&mut data, &pixel[..channels])?;
        }
    }
    Image::from_raw(w, h, bits, data).map_err(|e| err(path, e))
}

/// Writes a grey PNG: 8-bit for images of up to 8 bits, else 16-bit (levels unscaled).
pub fn write_png(path: &Path, image: &Image) -> Result<(), IoError> {
    records::write_atomic_with(path, |out| encode_png(image, out)).map_err(|e| err(path, e))
}

/// The PNG of [`write_png`], into `out` (e.g. a buffer: an MCAP log's `CompressedImage`).
pub fn encode_png(image: &Image, out: &mut dyn std::io::Write) -> std::io::Result<()> {
    {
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
    }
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
