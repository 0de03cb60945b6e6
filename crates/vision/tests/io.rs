//! PNG and PGM reading and writing round-trip (feature `io`).
#![cfg(feature = "io")]

use std::path::PathBuf;
use vision::Image;
use vision::io::{read_image, write_pgm, write_png};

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

/// A PNG chunk: length, type, data, CRC-32 (of type and data).
fn chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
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
fn zlib_stored(raw: &[u8]) -> Vec<u8> {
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
