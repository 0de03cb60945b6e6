//! # camera-model: the fixed camera of the AMCA paper
//!
//! A camera (UNIC UF-1000CL in the paper) looks at the arm's plane of motion with its
//! optical axis perpendicular to it, so depth Z is constant and the projection is affine
//! (spec 1.2, equations (3)–(5)):
//!
//! ```text
//! y = α_λ R_φ (x_R − O_C) + [u0; v0],   α_λ = α λ / (λ + Z)                  (3)
//! R_φ = [ cos φ , sin φ ;  sin φ , −cos φ ]     (R_φ⁻¹ = R_φᵀ = R_φ)            (4)
//! ẏ = α_λ R_φ J(q) q̇                                                          (5)
//! ```
//!
//! | symbol | identifier |
//! |---|---|
//! | α, λ, Z, φ, O_C, (u0, v0) | fields of [`CameraParams`] |
//! | α_λ | [`CameraParams::alpha_lambda`], [`ImageScaling::alpha_lambda`] |
//! | R_φ | [`rotation`], [`ImageScaling::r_phi`] |
//! | y = projection of x_R | [`Camera::project`] |
//! | x_R from y | [`Camera::unproject`] |
//! | ẏ from ẋ_R = J q̇ | [`ImageScaling::image_velocity`] |
//! | α_λ R_φ J | [`ImageScaling::image_jacobian`] |
//!
//! Every experiment has two cameras: the true one, which makes the image, and the
//! controller's calibrated belief of it. The controller needs only the linear part of the
//! projection, α_λ and φ ([`ImageScaling`]); a [`Calibration`] error turns the true
//! camera into the belief: `true_params.believed(&calibration)`.
//!
//! Projection calls are allocation-free and the crate builds `no_std` (default feature
//! `std` off).
//!
//! ## Example
//!
//! ```
//! use camera_model::CameraParams;
//! use nalgebra::Vector2;
//!
//! let camera = CameraParams::default().validate().unwrap();
//! let x = Vector2::new(0.15, 0.20);                 // where the optical axis meets the plane
//! assert_eq!(camera.project(&x), Vector2::new(512.0, 512.0)); // lands on the image centre
//! let y = Vector2::new(600.0, 400.0);
//! assert!((camera.project(&camera.unproject(&y)) - y).norm() < 1e-9);
//! ```
#![cfg_attr(not(feature = "std"), no_std)]

use core::fmt;
use nalgebra::{Matrix2, Vector2};

/// R_φ of (4): a reflection composed with a rotation by φ, so R_φ = R_φᵀ = R_φ⁻¹.
#[inline]
pub fn rotation(phi: f64) -> Matrix2<f64> {
    let (s, c) = libm::sincos(phi);
    Matrix2::new(c, s, s, -c)
}

/// Camera parameters as configured (spec 1.2; defaults from spec 3.1 and 3.2).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct CameraParams {
    /// α: metres-to-pixels conversion factor of the sensor, px/m (paper: 67 567).
    pub alpha: f64,
    /// λ: focal length, m (paper: 0.0085).
    pub lambda: f64,
    /// Z: distance from the lens to the plane of motion, m (ours: 1.0).
    pub z: f64,
    /// φ: rotation of the camera about its optical axis, rad (ours: 0).
    pub phi: f64,
    /// O_C: where the optical axis meets the plane of motion, in the robot frame, m
    /// (ours: (0.15, 0.20)).
    pub optical_center: [f64; 2],
    /// (u0, v0): the image centre, px (ours: (512, 512)).
    pub principal_point: [f64; 2],
    /// Sensor size in pixels (width, height) (ours: 1024 × 1024).
    pub resolution: [u32; 2],
    /// Frames per second (paper: 33).
    pub frame_rate: f64,
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            alpha: 67_567.0,
            lambda: 0.0085,
            z: 1.0,
            phi: 0.0,
            optical_center: [0.15, 0.20],
            principal_point: [512.0, 512.0],
            resolution: [1024, 1024],
            frame_rate: 33.0,
        }
    }
}

/// A camera parameter that failed validation.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is out of range.
    InvalidParameter {
        /// The field's name (`"lambda"`, `"optical_center[1]"`, …).
        name: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::InvalidParameter {
                name,
                value,
                reason,
            } => write!(f, "invalid camera parameter {name} = {value}: {reason}"),
        }
    }
}

impl core::error::Error for Error {}

impl CameraParams {
    /// α_λ = α λ / (λ + Z) of (3), px/m.
    #[inline]
    pub fn alpha_lambda(&self) -> f64 {
        self.alpha * self.lambda / (self.lambda + self.z)
    }

    /// Checks every field and calls `report(field, value, reason)` for each invalid one;
    /// returns the number of problems. α, λ, Z and the frame rate must be positive, every
    /// value finite, the resolution non-zero.
    pub fn check(&self, mut report: impl FnMut(&'static str, f64, &'static str)) -> usize {
        let mut n = 0;
        let mut bad = |name, value, reason| {
            n += 1;
            report(name, value, reason)
        };
        for (name, value) in [
            ("alpha", self.alpha),
            ("lambda", self.lambda),
            ("z", self.z),
            ("frame_rate", self.frame_rate),
        ] {
            if !value.is_finite() {
                bad(name, value, "must be finite");
            } else if value <= 0.0 {
                bad(name, value, "must be positive");
            }
        }
        for (name, value) in [
            ("phi", self.phi),
            ("optical_center[0]", self.optical_center[0]),
            ("optical_center[1]", self.optical_center[1]),
            ("principal_point[0]", self.principal_point[0]),
            ("principal_point[1]", self.principal_point[1]),
        ] {
            if !value.is_finite() {
                bad(name, value, "must be finite");
            }
        }
        for (name, value) in [
            ("resolution[0]", self.resolution[0]),
            ("resolution[1]", self.resolution[1]),
        ] {
            if value == 0 {
                bad(name, 0.0, "must be at least 1 pixel");
            }
        }
        n
    }

    /// Validates the parameters and builds the [`Camera`]; the first problem found is
    /// returned (use [`check`](Self::check) to see all of them).
    pub fn validate(&self) -> Result<Camera, Error> {
        let mut first = None;
        self.check(|name, value, reason| {
            first.get_or_insert(Error::InvalidParameter {
                name,
                value,
                reason,
            });
        });
        if let Some(e) = first {
            return Err(e);
        }
        Ok(Camera {
            scaling: ImageScaling::new(self.alpha_lambda(), self.phi),
            optical_center: Vector2::from(self.optical_center),
            principal_point: Vector2::from(self.principal_point),
            resolution: self.resolution,
        })
    }

    /// The controller's belief of this camera under a calibration error: α_λ scaled by
    /// `1 + alpha_lambda_error`, φ offset by `phi_error`. The belief is what a controller
    /// is given; the true camera keeps making the image.
    pub fn believed(&self, calibration: &Calibration) -> ImageScaling {
        ImageScaling::new(
            self.alpha_lambda() * (1.0 + calibration.alpha_lambda_error),
            self.phi + calibration.phi_error,
        )
    }
}

/// A calibration error: how the controller's belief of the camera differs from the truth.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Calibration {
    /// Relative error of the believed α_λ: belief = truth × (1 + this). 0.1 is +10 %.
    pub alpha_lambda_error: f64,
    /// Error of the believed φ, rad: belief = truth + this.
    pub phi_error: f64,
}

/// The linear part of the projection, α_λ R_φ: all of the camera the control law uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageScaling {
    /// α_λ = α λ / (λ + Z), px/m.
    pub alpha_lambda: f64,
    /// φ, rad.
    pub phi: f64,
    /// R_φ of (4), precomputed.
    pub r_phi: Matrix2<f64>,
}

impl ImageScaling {
    /// Builds the scaling from α_λ and φ.
    pub fn new(alpha_lambda: f64, phi: f64) -> Self {
        Self {
            alpha_lambda,
            phi,
            r_phi: rotation(phi),
        }
    }

    /// ẏ = α_λ R_φ ẋ_R of (5), where ẋ_R = J(q) q̇ (m/s → px/s).
    #[inline]
    pub fn image_velocity(&self, x_dot: &Vector2<f64>) -> Vector2<f64> {
        self.r_phi * x_dot * self.alpha_lambda
    }

    /// The image Jacobian α_λ R_φ J(q) (px/rad), so that ẏ = (α_λ R_φ J) q̇.
    #[inline]
    pub fn image_jacobian(&self, j: &Matrix2<f64>) -> Matrix2<f64> {
        self.r_phi * j * self.alpha_lambda
    }
}

/// A validated camera: the projection (3) and its inverse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// α_λ and R_φ.
    pub scaling: ImageScaling,
    /// O_C, m.
    pub optical_center: Vector2<f64>,
    /// (u0, v0), px.
    pub principal_point: Vector2<f64>,
    /// Sensor size (width, height), px.
    pub resolution: [u32; 2],
}

impl Camera {
    /// y = α_λ R_φ (x_R − O_C) + (u0, v0) of (3), px.
    #[inline]
    pub fn project(&self, x_r: &Vector2<f64>) -> Vector2<f64> {
        self.scaling.image_velocity(&(x_r - self.optical_center)) + self.principal_point
    }

    /// x_R = R_φ (y − (u0, v0)) / α_λ + O_C, the inverse of [`project`](Self::project)
    /// (R_φ⁻¹ = R_φ), m.
    #[inline]
    pub fn unproject(&self, y: &Vector2<f64>) -> Vector2<f64> {
        self.scaling.r_phi * (y - self.principal_point) / self.scaling.alpha_lambda
            + self.optical_center
    }

    /// Whether pixel `y` lies on the sensor: 0 ≤ y1 < width and 0 ≤ y2 < height.
    #[inline]
    pub fn contains(&self, y: &Vector2<f64>) -> bool {
        y[0] >= 0.0
            && y[1] >= 0.0
            && y[0] < f64::from(self.resolution[0])
            && y[1] < f64::from(self.resolution[1])
    }
}
