//! The frame decoder on arbitrary bytes (`vision::io::decode_image`: PNG, PGM/PPM, told
//! from the first bytes, within a frame bound), then the tracker on what it decodes, set
//! up as `amca track` sets it up and in the other ways a scenario can: it returns, never
//! panics, aborts or hangs; a blob it reports lies in the image.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use vision::io::{ReadLimits, decode_image};
use vision::{Background, Polarity, Threshold, Tracker, TrackerConfig, Weights};

/// 256 KiB a frame: every input stays small and fast (the bound is part of what is
/// fuzzed: a header above it is refused before anything is allocated).
const FRAME_BYTES: u64 = 1 << 18;

fuzz_target!(|data: &[u8]| {
    let limits = ReadLimits {
        frame_bytes: FRAME_BYTES,
    };
    let Ok(img) = decode_image(Path::new("input"), data, &limits) else {
        return;
    };
    let (w, h) = (img.width(), img.height());
    // every decoded pixel took at least a byte of the frame
    assert!(u64::from(w) * u64::from(h) <= FRAME_BYTES);
    assert!(img.data().iter().all(|&v| v <= img.max_level()));
    let otsu = vision::otsu_threshold(&img, img.full());
    let mid = f64::from(img.max_level()) / 2.0;
    let configs = [
        // amca track: a fixed threshold (Otsu's of the frame), the border's level
        TrackerConfig {
            threshold: Threshold::Fixed(otsu.unwrap_or(mid)),
            polarity: Polarity::Bright,
            weights: Weights::Intensity,
            background: Background::Level(f64::from(img.data()[0])),
            search_margin: None,
            halo: 2,
            ..TrackerConfig::default()
        },
        TrackerConfig {
            threshold: Threshold::Otsu { min_contrast: 1.0 },
            polarity: Polarity::Dark,
            weights: Weights::Binary,
            background: Background::Estimate,
            ..TrackerConfig::default()
        },
    ];
    for config in configs {
        let Ok(mut tracker) = Tracker::new(config, w, h) else {
            continue;
        };
        let first = tracker.start_largest(&img);
        let again = tracker.track(&img);
        let seeded = tracker.start(&img, [f64::from(w) / 2.0, f64::from(h) / 2.0]);
        for blob in [first, again, seeded].into_iter().flatten() {
            let [u, v] = blob.centroid;
            assert!(
                (-0.5..=f64::from(w) - 0.5).contains(&u)
                    && (-0.5..=f64::from(h) - 0.5).contains(&v),
                "centroid ({u}, {v}) outside {w} × {h}"
            );
            assert!(u64::from(blob.area) <= u64::from(w) * u64::from(h));
        }
    }
});
