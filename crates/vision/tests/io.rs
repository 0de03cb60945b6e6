//! PNG and PGM reading and writing round-trip (feature `io`).
#![cfg(feature = "io")]

mod common;

use common::{chunk, png_header, zlib_stored};
use proptest::prelude::*;
use std::io::Read;
use std::path::{Path, PathBuf};
use vision::Image;
use vision::io::{
    IoErrorKind, ReadLimits, decode_image, read_image, read_image_with, write_pgm, write_png,
};

fn dir(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("vision-io-{name}"));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ramp(w: u32, h: u32, bits: u8) -> Image {
    let max = (1u32 << bits) - 1;
    let data = (0..w * h)
        .map(|k| ((k * 7919) % (max + 1)) as u16)
        .collect();
    Image::from_raw(w, h, bits, data).unwrap()
}

#[test]
fn round_trips() {
    let d = dir("rt");
    for (bits, png_bits) in [(8, 8), (12, 16), (16, 16)] {
        let img = ramp(13, 7, bits);
        let p = d.join(format!("a{bits}.png"));
        write_png(&p, &img).unwrap();
        let back = read_image(&p).unwrap();
        assert_eq!(back.bits(), png_bits);
        assert_eq!(back.data(), img.data());
        let p = d.join(format!("a{bits}.pgm"));
        write_pgm(&p, &img).unwrap();
        let back = read_image(&p).unwrap();
        assert_eq!(back, img);
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn ascii_and_colour_netpbm() {
    let d = dir("pnm");
    let p = d.join("a.pgm");
    std::fs::write(&p, "P2\n# comment\n3 2\n1000\n0 1 2\n3 999 1000\n").unwrap();
    let img = read_image(&p).unwrap();
    assert_eq!((img.width(), img.height(), img.bits()), (3, 2, 10));
    assert_eq!(img.data(), &[0, 1, 2, 3, 999, 1000]);
    let p = d.join("a.ppm");
    std::fs::write(&p, "P3 2 1 255 255 0 0 0 0 255\n").unwrap();
    assert_eq!(read_image(&p).unwrap().data(), &[76, 29]);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_files_name_themselves() {
    let d = dir("bad");
    let cases: [(&str, &[u8]); 5] = [
        ("empty.png", b""),
        ("text.png", b"hello"),
        ("trunc.pgm", b"P5 4 4 255 \x01\x02"),
        ("zero.pgm", b"P5 0 4 255 "),
        ("broken.png", b"\x89PNG\r\n\x1a\nxxxx"),
    ];
    for (name, bytes) in cases {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        let e = read_image(&p).unwrap_err();
        assert!(e.to_string().contains(name), "{e}");
    }
    let e = read_image(&d.join("missing.png")).unwrap_err();
    assert!(e.to_string().contains("missing.png"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn an_animated_png_whose_first_frame_is_smaller_is_an_error_not_a_panic() {
    // IHDR 4 × 4 grey, then acTL and an fcTL of 1 × 1 before IDAT: the decoder's first
    // frame is 1 × 1, smaller than the image (issue #23: index out of bounds).
    let d = dir("apng");
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&4u32.to_be_bytes());
    ihdr.extend_from_slice(&4u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 0, 0, 0, 0]);
    let mut actl = 1u32.to_be_bytes().to_vec();
    actl.extend_from_slice(&0u32.to_be_bytes());
    let mut fctl = 0u32.to_be_bytes().to_vec(); // sequence
    fctl.extend_from_slice(&1u32.to_be_bytes()); // width
    fctl.extend_from_slice(&1u32.to_be_bytes()); // height
    fctl.extend_from_slice(&0u32.to_be_bytes()); // x
    fctl.extend_from_slice(&0u32.to_be_bytes()); // y
    fctl.extend_from_slice(&[0, 1, 0, 1, 0, 0]); // delay 1/1, dispose, blend
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    png.extend(chunk(b"acTL", &actl));
    png.extend(chunk(b"fcTL", &fctl));
    png.extend(chunk(b"IDAT", &zlib_stored(&[0, 200])));
    png.extend(chunk(b"IEND", &[]));
    let p = d.join("apng.png");
    std::fs::write(&p, &png).unwrap();
    let e = read_image(&p).unwrap_err().to_string();
    assert!(e.contains("apng.png"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_palette_of_257_entries_with_transparency_is_an_error_not_a_panic() {
    // Issue #23: a PLTE of 257 entries plus tRNS made the PNG decoder panic.
    let d = dir("palette");
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&2u32.to_be_bytes());
    ihdr.extend_from_slice(&1u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 3, 0, 0, 0]); // 8-bit indexed
    let plte: Vec<u8> = (0..257 * 3).map(|k| (k % 251) as u8).collect();
    let trns = vec![128u8; 257];
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    png.extend(chunk(b"PLTE", &plte));
    png.extend(chunk(b"tRNS", &trns));
    png.extend(chunk(b"IDAT", &zlib_stored(&[0, 0, 255])));
    png.extend(chunk(b"IEND", &[]));
    let p = d.join("palette.png");
    std::fs::write(&p, &png).unwrap();
    let r = std::panic::catch_unwind(|| read_image(&p));
    let e = r.expect("read_image panicked").unwrap_err().to_string();
    assert!(
        e.contains("palette.png") && e.contains("257 colours"),
        "{e}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bytes_decode_as_the_file_does() {
    let d = dir("bytes");
    let img = ramp(9, 5, 12);
    for name in ["b.png", "b.pgm"] {
        let p = d.join(name);
        if name.ends_with("png") {
            write_png(&p, &img).unwrap();
        } else {
            write_pgm(&p, &img).unwrap();
        }
        let bytes = std::fs::read(&p).unwrap();
        let from_bytes = decode_image(Path::new(name), &bytes[..], &ReadLimits::default());
        assert_eq!(from_bytes.unwrap(), read_image(&p).unwrap());
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_png_whose_header_claims_16384_squared_rgba16_is_refused_before_decoding() {
    // 74 bytes: IHDR 16384 × 16384, 16-bit RGBA (8 bytes a pixel: 2 GiB decoded), one
    // empty IDAT. Before the bound, reading such a 2 MB file took 2.6 GB.
    let png = png_header(16384, 16384, 16, 6, &[chunk(b"IDAT", &zlib_stored(&[]))]);
    let e = decode_image(Path::new("huge.png"), &png[..], &ReadLimits::default()).unwrap_err();
    assert_eq!(e.kind, IoErrorKind::FrameTooLarge, "{e}");
    let text = e.to_string();
    for part in [
        "huge.png",
        "16384 × 16384",
        "4 channels of 2 bytes",
        "2147483648",
        "1073741824",
    ] {
        assert!(text.contains(part), "{text} lacks {part}");
    }
}

#[test]
fn the_frame_bound_counts_channels_and_sample_bytes() {
    let d = dir("frame-bound");
    let img = ramp(10, 10, 16);
    let p = d.join("a.png");
    write_png(&p, &img).unwrap();
    // 10 × 10 grey of 2 bytes: 200 bytes
    let at = |frame_bytes| read_image_with(&p, &ReadLimits { frame_bytes });
    assert!(at(200).is_ok());
    assert_eq!(at(199).unwrap_err().kind, IoErrorKind::FrameTooLarge);
    // a binary PPM whose header claims 16 000 × 16 000 RGB of 16 bits (1.5 GB): refused
    // with no pixel read
    let e = decode_image(
        Path::new("big.ppm"),
        &b"P6 16000 16000 65535 "[..],
        &ReadLimits::default(),
    )
    .unwrap_err();
    assert_eq!(e.kind, IoErrorKind::FrameTooLarge, "{e}");
    assert!(
        e.to_string()
            .contains("16000 × 16000 px, 3 channels of 2 bytes"),
        "{e}"
    );
    let e = decode_image(
        Path::new("p.pgm"),
        &b"P5 70000 70000 255 "[..],
        &ReadLimits::default(),
    );
    assert_eq!(e.unwrap_err().kind, IoErrorKind::TooManyPixels);
    std::fs::remove_dir_all(&d).unwrap();
}

/// An endless input (its `count` says how many bytes were taken from it).
struct Endless<'a> {
    head: &'a [u8],
    fill: u8,
    count: u64,
}

impl Read for Endless<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        for (k, b) in buf.iter_mut().enumerate() {
            *b = self
                .head
                .get((self.count + k as u64) as usize)
                .copied()
                .unwrap_or(self.fill);
        }
        self.count += buf.len() as u64;
        Ok(buf.len())
    }
}

#[test]
fn an_endless_input_is_read_to_the_file_bound_plus_one_byte() {
    let limits = ReadLimits { frame_bytes: 100 };
    let bound = limits.file_bytes();
    assert_eq!(bound, 400 + vision::io::FILE_SLACK_BYTES);
    // an ASCII PGM whose samples never come (whitespace forever), a binary PGM with a
    // comment that never ends, a PNG of a 2 GiB ancillary chunk (which the decoder's own
    // bound, the frame's + the slack, stops first)
    let mut png = png_header(10, 10, 8, 0, &[]);
    png.truncate(8 + 25); // the signature and IHDR
    png.extend_from_slice(b"\x7f\xff\xff\xffzzzz"); // a 2 GiB ancillary chunk
    let heads: [(&[u8], u8); 3] = [(b"P2 10 10 255\n", b' '), (b"P5 10 10 #", b'x'), (&png, 0)];
    for (head, fill) in heads {
        let mut input = Endless {
            head,
            fill,
            count: 0,
        };
        let e = decode_image(Path::new("endless"), &mut input, &limits).unwrap_err();
        assert!(e.kind.is_too_large(), "{e}");
        if head[0] == b'P' {
            assert_eq!(e.kind, IoErrorKind::FileTooLarge, "{e}");
            assert!(
                e.to_string().contains(&format!("more than {bound} bytes")),
                "{e}"
            );
        }
        assert!(input.count <= bound + 1, "read {} bytes", input.count);
    }
}

/// A valid 8-bit PNG, 16-bit PNG, binary PGM and ASCII PPM of a small ramp (made once).
fn seeds() -> &'static [Vec<u8>] {
    static SEEDS: std::sync::OnceLock<Vec<Vec<u8>>> = std::sync::OnceLock::new();
    SEEDS.get_or_init(make_seeds)
}

fn make_seeds() -> Vec<Vec<u8>> {
    let d = dir("seeds");
    let mut out = Vec::new();
    for (bits, name) in [(8, "a.png"), (16, "b.png"), (12, "c.pgm")] {
        let p = d.join(name);
        let img = ramp(7, 5, bits);
        if name.ends_with("png") {
            write_png(&p, &img).unwrap();
        } else {
            write_pgm(&p, &img).unwrap();
        }
        out.push(std::fs::read(&p).unwrap());
    }
    out.push(b"P3 2 2 255\n255 0 0 0 255 0\n0 0 255 9 9 9\n".to_vec());
    std::fs::remove_dir_all(&d).unwrap();
    out
}

proptest! {
    /// Any bytes, and valid files with bytes changed or cut short: decoding returns (an
    /// image or an error), never panics, and an image it returns fits the bound.
    #[test]
    fn decoding_damaged_files_returns(
        which in 0usize..4,
        edits in proptest::collection::vec((any::<u16>(), any::<u8>()), 0..6),
        cut in any::<u16>(),
        noise in proptest::collection::vec(any::<u8>(), 0..64),
    ) {
        let mut bytes = seeds()[which].clone();
        for (at, value) in edits {
            let k = usize::from(at) % bytes.len();
            bytes[k] = value;
        }
        bytes.truncate(usize::from(cut) % (bytes.len() + 1));
        let limits = ReadLimits { frame_bytes: 4096 };
        for input in [&bytes[..], &noise[..]] {
            if let Ok(img) = decode_image(Path::new("p"), input, &limits) {
                prop_assert!(u64::from(img.width()) * u64::from(img.height()) <= 4096);
            }
        }
    }
}
