//! Zero heap allocations per controller step and per plant step, counted by a global
//! allocator (a test of counts, not of time). The counter is per thread, so tests running
//! in parallel do not disturb each other.

// A global allocator is unsafe by nature; it only forwards to System and counts.
#![allow(unsafe_code)]

use amca::{Amca, Config, Controller, Measurement};
use nalgebra::{SVector, Vector2};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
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

#[test]
fn the_counter_counts() {
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 64]))) >= 1);
}

#[test]
fn controller_steps_do_not_allocate() {
    let cam = camera_model::CameraParams::default().validate().unwrap();
    let arm = robot_model::TwoLinkArm::default();
    let q = Vector2::new(0.5, 1.3);
    let y = cam.project(&arm.geometry.forward_kinematics(&q));
    let path = trajectory::Quintic::new(y, y + Vector2::new(-50.0, 80.0), 3.0).unwrap();
    for config in [
        Config::default(),
        Config {
            feature_prediction: true,
            velocity: amca::VelocitySource::FrameDifference,
            ..Config::default()
        },
    ] {
        let mut ctl = Controller::new(Amca::new(arm, config, SVector::<f64, 8>::zeros()).unwrap());
        let n = allocations_during(|| {
            for k in 0..2000u32 {
                let t = f64::from(k) * 1e-3;
                let m = Measurement {
                    t,
                    q,
                    qd: Vector2::new(0.01, 0.0),
                    y,
                    frame_time: (t * 33.0).floor() / 33.0,
                };
                std::hint::black_box(ctl.step(&m, &path.sample(t).into()).unwrap());
            }
        });
        assert_eq!(n, 0, "{n} allocations in 2000 controller steps");
    }
}

#[test]
fn plant_and_simulation_steps_do_not_allocate() {
    let theta = robot_model::PhysicalParams::default().base_parameters();
    let n = allocations_during(|| {
        for _ in 0..1000 {
            std::hint::black_box(
                robot_model::forward_dynamics(
                    &theta,
                    &Vector2::new(0.5, 1.3),
                    &Vector2::new(0.1, 0.2),
                    &Vector2::new(1.0, 2.0),
                )
                .unwrap(),
            );
        }
    });
    assert_eq!(n, 0);
    // A whole simulation step: camera, controller, RK4 plant, record.
    for overrides in [
        vec![],
        vec![
            "controller.mode=voltage".to_string(),
            "noise.pixel_sigma=0.5".into(),
            "rates.latency_frames=2".into(),
        ],
        vec!["controller.kind=pd-gravity".into()],
    ] {
        let sc = scenario::Scenario::from_toml_with("", &overrides).unwrap();
        let mut s = sc.simulation().unwrap();
        s.step().unwrap();
        let n = allocations_during(|| {
            for _ in 0..2000 {
                std::hint::black_box(s.step().unwrap());
            }
        });
        assert_eq!(
            n, 0,
            "{n} allocations in 2000 simulation steps with {overrides:?}"
        );
        // A whole run into a pre-sized series allocates only up front, not per step.
        let mut series = sim::Series::new(1, sc.steps() as usize);
        let n = allocations_during(|| {
            std::hint::black_box(scenario::run(&sc, &mut series));
        });
        assert!(n < 20, "{n} allocations in a whole run");
    }
}
