//! # rt: the AMCA servo on a robot, in real time
//!
//! A [`Hardware`] trait (encoders, the camera's latest feature with its capture time, the
//! amplifier command, fault counters), a [`Runner`] that calls a scenario's law
//! ([`scenario::DynServo`]) at a fixed period on absolute deadlines start + k h (no
//! accumulated drift; sleep, then a short spin), real-time scheduling, memory locking and
//! CPU pinning when the process is allowed to ([`RealtimeSetup`] records what was
//! granted), the safety limits and watchdogs of a `[runtime]` section
//! ([`scenario::RuntimeSection`]) in a core without I/O ([`core`], driven on a [`Clock`]:
//! tests run it on a [`VirtualClock`]), timing statistics in constant memory ([`Timing`]),
//! an authenticated UDP protocol ([`protocol`], a shared [`Key`]) with its controller side
//! ([`UdpRobot`]) and a virtual robot ([`virtual_robot::serve`]) that integrates the
//! scenario's true plant in real time and stops on its own when its controller goes quiet.
//!
//! ## Example
//!
//! ```no_run
//! use std::net::UdpSocket;
//! let scenario = scenario::Scenario::from_toml("").unwrap();
//! let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
//! let addr = socket.local_addr().unwrap();
//! let sc = scenario.clone();
//! std::thread::spawn(move || {
//!     let pipeline = Box::new(sim::GeometricPipeline::new(0.0, false, 0));
//!     rt::virtual_robot::serve(&sc, &socket, pipeline, &Default::default())
//! });
//! let mut robot = rt::UdpRobot::connect(addr, rt::Key::LOOPBACK).unwrap();
//! let mut servo = scenario.servo().unwrap();
//! let report = rt::Runner::new(scenario.runtime().clone(), &scenario, 1.0).run(&mut robot, servo.as_mut());
//! assert!(report.stop.is_none());
//! println!("{}", report.timing.table());
//! ```

mod config;
pub mod core;
mod hardware;
mod key;
mod os;
pub mod protocol;
mod runner;
pub mod signals;
mod timing;
mod udp;
pub mod virtual_robot;

pub use config::Loaded;
pub use core::{MAX_RECORDED_STEPS, SafetyStop, StopCause};
pub use hardware::{FaultCounters, Frame, Hardware, HardwareError, Joints};
pub use key::{Key, KeyError};
pub use os::{RealtimeSetup, make_normal, make_realtime};
pub use runner::{Clock, MonotonicClock, RunReport, Runner, VirtualClock, sleep_until};
pub use timing::{Histogram, Stats, Timing};
pub use udp::{LinkError, UdpRobot, allowed_without_key};
