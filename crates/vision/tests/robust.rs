//! Arbitrary images and settings never make the tracker or the renderer panic.

use proptest::prelude::*;
use vision::{
    Background, Image, Polarity, RenderConfig, Renderer, Roi, Threshold, Tracker, TrackerConfig,
    Weights,
};

fn config() -> impl Strategy<Value = TrackerConfig> {
    (
        prop_oneof![
            (-10.0f64..70000.0).prop_map(Threshold::Fixed),
            (0.0f64..50.0).prop_map(|c| Threshold::Otsu { min_contrast: c }),
        ],
        any::<bool>(),
        any::<bool>(),
        prop_oneof![
            Just(Background::Estimate),
            (-5.0f64..300.0).prop_map(Background::Level)
        ],
        0u32..6,
        prop_oneof![Just(None), (0u32..20).prop_map(Some)],
        0u32..4,
        0.0f64..2.0,
        0.0f64..1.0,
    )
        .prop_map(
            |(threshold, dark, binary, background, margin, search_margin, halo, at, st)| {
                TrackerConfig {
                    threshold,
                    polarity: if dark {
                        Polarity::Dark
                    } else {
                        Polarity::Bright
                    },
                    weights: if binary {
                        Weights::Binary
                    } else {
                        Weights::Intensity
                    },
                    background,
                    margin,
                    search_margin,
                    halo,
                    area_tolerance: at,
                    shape_tolerance: st,
                }
            },
        )
}

fn images(w: u32, h: u32, bits: u8) -> impl Strategy<Value = Vec<Image>> {
    let n = (w * h) as usize;
    let max = (1u32 << bits) - 1;
    prop::collection::vec(
        prop::collection::vec(
            prop_oneof![Just(0u16), Just(max as u16), 0u16..=(max as u16)],
            n,
        ),
        1..4,
    )
    .prop_map(move |frames| {
        frames
            .into_iter()
            .map(|d| Image::from_raw(w, h, bits, d).unwrap())
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn the_tracker_never_panics(
        (frames, config, seed) in (1u32..24, 1u32..24, 1u8..=16).prop_flat_map(|(w, h, bits)| {
            (images(w, h, bits), config(), (-5.0f64..30.0, -5.0f64..30.0))
        })
    ) {
        let (w, h) = (frames[0].width(), frames[0].height());
        let mut t = Tracker::new(config, w, h).unwrap();
        let _ = t.start(&frames[0], [seed.0, seed.1]);
        let _ = t.start(&frames[0], [f64::NAN, f64::INFINITY]);
        let _ = t.start_largest(&frames[0]);
        for f in &frames {
            if let Ok(b) = t.track(f) {
                prop_assert!(b.centroid.iter().all(|c| c.is_finite()));
                prop_assert!(b.area >= 1);
            }
        }
    }

    #[test]
    fn the_renderer_never_panics(
        w in 1u32..40, h in 1u32..40, bits in 0u8..20,
        radius in prop_oneof![Just(f64::NAN), Just(0.0), -1.0f64..100.0],
        levels in (-100.0f64..70000.0, -100.0f64..70000.0),
        exposure in prop_oneof![Just(f64::INFINITY), 0.0f64..0.1],
        defocus in -1.0f64..3.0, noise in 0.0f64..50.0,
        y in (-1e3f64..1e3, -1e3f64..1e3), y_dot in (-1e5f64..1e5, -1e5f64..1e5),
        region in (0u32..45, 0u32..45, 0u32..45, 0u32..45),
    ) {
        let config = RenderConfig {
            width: w, height: h, bits, radius,
            target_level: levels.0, background_level: levels.1,
            exposure, defocus, read_noise: noise, gain: noise,
            ..RenderConfig::default()
        };
        if let Ok(mut r) = Renderer::new(config) {
            let mut img = r.new_image();
            let region = Roi::new(region.0, region.1, region.2, region.3);
            let _ = r.render(0, [y.0, y.1], [y_dot.0, y_dot.1], region, &mut img);
            let _ = r.render(1, [f64::NAN, 0.0], [0.0, 0.0], img.full(), &mut img);
            prop_assert!(img.data().iter().all(|&v| v <= img.max_level()));
        }
    }
}
