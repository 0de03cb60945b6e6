//! Each typed cause of a lost target, and tracking going on after a loss.

mod common;
use common::*;
use vision::{Image, TrackError, Tracker, TrackerConfig, Weights};

const W: u32 = 160;

fn started(config: TrackerConfig, y: [f64; 2]) -> (vision::Renderer, Tracker) {
    let mut r = renderer(W, W, 6.0, |_| {});
    let img = frame(&mut r, 0, y);
    let mut t = Tracker::new(config, W, W).unwrap();
    t.start(&img, y).unwrap();
    (r, t)
}

#[test]
fn left_the_image() {
    let (mut r, mut t) = started(TrackerConfig::default(), [12.0, 80.0]);
    // ρ = 6: at u = 6 the disc ends on pixel 0's centre (coverage < ½, still inside);
    // at u = 5 it covers all of pixel 0 and runs past the border
    for (n, u) in [10.0, 8.0, 6.0, 5.0].into_iter().enumerate() {
        let res = t.track(&frame(&mut r, n as u64 + 1, [u, 80.0]));
        if u > 5.5 {
            res.unwrap();
        } else {
            assert!(matches!(res, Err(TrackError::LeftImage { .. })), "{res:?}");
            return;
        }
    }
    panic!("never left the image");
}

#[test]
fn left_the_region_without_a_wider_search() {
    let config = TrackerConfig {
        search_margin: Some(0),
        ..TrackerConfig::default()
    };
    let (mut r, mut t) = started(config, [50.0, 50.0]);
    let res = t.track(&frame(&mut r, 1, [100.0, 100.0]));
    assert!(matches!(res, Err(TrackError::LeftRegion { .. })), "{res:?}");
    assert_eq!(res.unwrap_err().name(), "left-region");
}

#[test]
fn left_the_wider_region_too() {
    let config = TrackerConfig {
        search_margin: Some(10),
        ..TrackerConfig::default()
    };
    let (mut r, mut t) = started(config, [30.0, 30.0]);
    let res = t.track(&frame(&mut r, 1, [130.0, 130.0]));
    assert!(matches!(res, Err(TrackError::LeftRegion { .. })), "{res:?}");
    // the wider search of the whole image finds it again, and says so
    let config = TrackerConfig {
        search_margin: None,
        ..TrackerConfig::default()
    };
    let (mut r, mut t) = started(config, [30.0, 30.0]);
    let b = t.track(&frame(&mut r, 1, [130.0, 130.0])).unwrap();
    assert!(b.recovered && error(&b, [130.0, 130.0]) < 0.01);
}

#[test]
fn area_changed() {
    let (_, mut t) = started(TrackerConfig::default(), [80.0, 80.0]);
    let mut big = renderer(W, W, 12.0, |_| {});
    let res = t.track(&frame(&mut big, 1, [80.0, 80.0]));
    assert!(
        matches!(res, Err(TrackError::AreaChanged { previous, current, .. }) if current > 3 * previous),
        "{res:?}"
    );
}

/// A filled ellipse of semi-axes (a, b) at (80, 80), level 220 on 30.
fn ellipse(a: f64, b: f64) -> Image {
    let mut img = Image::new(W, W, 8).unwrap();
    img.fill(30);
    let data = img.data_mut();
    for j in 0..W {
        for i in 0..W {
            let (x, y) = ((f64::from(i) - 80.0) / a, (f64::from(j) - 80.0) / b);
            if x * x + y * y <= 1.0 {
                data[(j * W + i) as usize] = 220;
            }
        }
    }
    img
}

#[test]
fn shape_changed() {
    let config = TrackerConfig {
        area_tolerance: f64::INFINITY,
        ..TrackerConfig::default()
    };
    let (_, mut t) = started(config, [80.0, 80.0]);
    // a 3:1 ellipse of about the disc's area
    let res = t.track(&ellipse(10.4, 3.46));
    assert!(
        matches!(res, Err(TrackError::ShapeChanged { current, .. }) if current < 0.4),
        "{res:?}"
    );
}

#[test]
fn nothing_above_the_threshold() {
    let (_, mut t) = started(TrackerConfig::default(), [80.0, 80.0]);
    let mut blank = Image::new(W, W, 8).unwrap();
    blank.fill(30);
    let res = t.track(&blank);
    assert!(
        matches!(res, Err(TrackError::NothingAboveThreshold { threshold }) if threshold == 125.0),
        "{res:?}"
    );
    let mut fresh = tracker(W, W, Weights::Binary);
    assert!(matches!(
        fresh.start(&blank, [1.0, 1.0]),
        Err(TrackError::NothingAboveThreshold { .. })
    ));
    assert!(matches!(
        fresh.start_largest(&blank),
        Err(TrackError::NothingAboveThreshold { .. })
    ));
}

#[test]
fn usage_errors_are_not_losses() {
    let mut t = tracker(W, W, Weights::Intensity);
    let img = Image::new(W, W, 8).unwrap();
    let e = t.track(&img).unwrap_err();
    assert_eq!(e, TrackError::NotStarted);
    assert!(!e.is_loss());
    let small = Image::new(10, 10, 8).unwrap();
    assert!(matches!(
        t.start(&small, [1.0, 1.0]),
        Err(TrackError::ImageSize { .. })
    ));
}

#[test]
fn tracking_goes_on_after_a_loss() {
    let (mut r, mut t) = started(TrackerConfig::default(), [80.0, 80.0]);
    let mut blank = Image::new(W, W, 8).unwrap();
    blank.fill(30);
    assert!(t.track(&blank).is_err());
    let b = t.track(&frame(&mut r, 2, [83.0, 78.0])).unwrap();
    assert!(error(&b, [83.0, 78.0]) < 0.01);
}

#[test]
fn a_dark_target_and_automatic_thresholds() {
    // dark disc on a bright background, Otsu's threshold, estimated background
    let mut r = renderer(W, W, 7.0, |c| {
        c.target_level = 40.0;
        c.background_level = 200.0;
        c.read_noise = 2.0;
    });
    let y = [70.3, 90.8];
    let img = frame(&mut r, 0, y);
    let config = TrackerConfig {
        threshold: vision::Threshold::Otsu { min_contrast: 20.0 },
        polarity: vision::Polarity::Dark,
        background: vision::Background::Estimate,
        ..TrackerConfig::default()
    };
    let mut t = Tracker::new(config, W, W).unwrap();
    let b = t.start_largest(&img).unwrap();
    assert!(error(&b, y) < 0.05, "error {}", error(&b, y));
    assert!(
        (b.threshold - 120.0).abs() < 30.0,
        "threshold {}",
        b.threshold
    );
    let b = t.track(&frame(&mut r, 1, [72.0, 89.0])).unwrap();
    assert!(error(&b, [72.0, 89.0]) < 0.05);
}
