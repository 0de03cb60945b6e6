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
