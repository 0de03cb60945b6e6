//! Zero heap allocations per frame after set-up (rendering and tracking), counted by a
//! global allocator: a test of counts, not of time. The counter is per thread. Also: the
//! largest single allocation while a file is refused for its size (feature `io`).

// A global allocator is unsafe by nature; it only forwards to System and counts.
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use vision::{Background, Pipeline, RenderConfig, Threshold, TrackerConfig, Weights};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn count(size: usize) {
    ALLOCATIONS.with(|c| c.set(c.get() + 1));
    LARGEST.with(|c| c.set(c.get().max(size)));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count(new_size);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

/// The largest single allocation `f` makes.
fn largest_allocation_during(f: impl FnOnce()) -> usize {
    LARGEST.with(|c| c.set(0));
    f();
    LARGEST.with(Cell::get)
}

#[test]
fn the_counter_counts() {
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 64]))) >= 1);
}

#[test]
fn frames_do_not_allocate() {
    let render = RenderConfig {
        width: 320,
        height: 240,
        radius: 7.0,
        exposure: 0.005,
        defocus: 0.7,
        gain: 4.0,
        read_noise: 3.0,
        seed: 5,
        ..RenderConfig::default()
    };
    for track in [
        TrackerConfig {
            halo: 4,
            ..TrackerConfig::default()
        },
        TrackerConfig {
            threshold: Threshold::Otsu { min_contrast: 20.0 },
            background: Background::Estimate,
            weights: Weights::Binary,
            search_margin: None,
            ..TrackerConfig::default()
        },
    ] {
        let mut p = Pipeline::new(render, track).unwrap();
        let path = |n: u64| {
            let t = n as f64 / 33.0;
            (
                [160.0 + 100.0 * t.sin(), 120.0 + 80.0 * (0.7 * t).cos()],
                [100.0 * t.cos(), -56.0 * (0.7 * t).sin()],
            )
        };
        let (y, y_dot) = path(0);
        p.measure(0, y, y_dot).unwrap(); // set-up: the first frame starts the tracker
        let n = allocations_during(|| {
            for k in 1..300 {
                let (y, y_dot) = path(k);
                std::hint::black_box(p.measure(k, y, y_dot).unwrap());
            }
            // a loss on the way allocates nothing either
            let _ = std::hint::black_box(p.measure(300, [-100.0, -100.0], [0.0, 0.0]));
        });
        assert_eq!(n, 0, "{n} allocations in 300 frames");
    }
}

#[cfg(feature = "io")]
#[test]
fn a_frame_too_large_is_refused_before_it_is_allocated() {
    use std::path::Path;
    use vision::io::{IoErrorKind, ReadLimits, decode_image};
    assert!(largest_allocation_during(|| drop(std::hint::black_box(vec![1u8; 5000]))) >= 5000);
    // 16384 × 16384 RGBA16 (2 GiB decoded) and 16000 × 16000 RGB16 (1.5 GB): headers only
    let idat = common::chunk(b"IDAT", &common::zlib_stored(&[]));
    let png = common::png_header(16384, 16384, 16, 6, &[idat]);
    for bytes in [&png[..], b"P6 16000 16000 65535 "] {
        let largest = largest_allocation_during(|| {
            let e = decode_image(Path::new("huge"), bytes, &ReadLimits::default()).unwrap_err();
            assert_eq!(e.kind, IoErrorKind::FrameTooLarge, "{e}");
        });
        assert!(largest < 1 << 20, "an allocation of {largest} bytes");
    }
}
