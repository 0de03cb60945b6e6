//! What the loop records at one control instant: [`StepRecord`] (with θ̂ of any length,
//! [`ThetaHat`]).

/// Parameters a [`ThetaHat`] holds without allocating (the arm models here have 8 to 11).
pub const INLINE_THETA: usize = 12;

/// θ̂ of one step, of any length: inline up to [`INLINE_THETA`] values (no allocation),
/// on the heap beyond.
#[derive(Clone)]
pub struct ThetaHat(ThetaRepr);

/// Equal when the values are (whatever a shorter [`ThetaHat::set`] left in the inline
/// buffer beyond them).
impl PartialEq for ThetaHat {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

#[derive(Clone)]
enum ThetaRepr {
    Inline([f64; INLINE_THETA], usize),
    Heap(Vec<f64>),
}

impl ThetaHat {
    /// A copy of `values`.
    #[inline]
    pub fn from_slice(values: &[f64]) -> Self {
        if values.len() <= INLINE_THETA {
            let mut a = [0.0; INLINE_THETA];
            a[..values.len()].copy_from_slice(values);
            ThetaHat(ThetaRepr::Inline(a, values.len()))
        } else {
            ThetaHat(ThetaRepr::Heap(values.to_vec()))
        }
    }

    /// Sets the values to `values` (in place when they fit inline: no allocation).
    #[inline]
    pub fn set(&mut self, values: &[f64]) {
        match &mut self.0 {
            ThetaRepr::Inline(a, n) if values.len() <= INLINE_THETA => {
                a[..values.len()].copy_from_slice(values);
                *n = values.len();
            }
            ThetaRepr::Heap(v) => {
                v.clear();
                v.extend_from_slice(values);
            }
            _ => *self = Self::from_slice(values),
        }
    }

    /// The values.
    #[inline]
    pub fn as_slice(&self) -> &[f64] {
        match &self.0 {
            ThetaRepr::Inline(a, n) => &a[..*n],
            ThetaRepr::Heap(v) => v,
        }
    }
}

impl Default for ThetaHat {
    fn default() -> Self {
        ThetaHat(ThetaRepr::Inline([0.0; INLINE_THETA], 0))
    }
}

impl std::fmt::Debug for ThetaHat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.as_slice().fmt(f)
    }
}

impl std::ops::Deref for ThetaHat {
    type Target = [f64];
    #[inline]
    fn deref(&self) -> &[f64] {
        self.as_slice()
    }
}

/// Everything recorded at one control instant t_k (before the plant moves on).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepRecord {
    /// t_k, s.
    pub t: f64,
    /// True joint positions, rad.
    pub q: [f64; 2],
    /// True joint velocities, rad/s.
    pub qd: [f64; 2],
    /// The image feature the controller received (held frame), px.
    pub y: [f64; 2],
    /// The true projection of f_R(q(t_k)), px.
    pub y_true: [f64; 2],
    /// y_d(t_k), px.
    pub y_d: [f64; 2],
    /// e = y − y_d of the received frame, px.
    pub e: [f64; 2],
    /// Commanded volts after saturation, V.
    pub u: [f64; 2],
    /// Whether each axis saturated.
    pub saturated: [bool; 2],
    /// The torque applied to the plant at t_k (amplifier plus disturbances), N·m.
    pub tau: [f64; 2],
    /// θ̂ used by this step's command (every parameter of the law).
    pub theta_hat: ThetaHat,
    /// Whether a new frame arrived at this instant.
    pub new_frame: bool,
    /// The Lyapunov function V = ½ s_rᵀ H s_r + ½ θ̃ᵀ Γ⁻¹ θ̃ of spec (44) with the true H
    /// and θ, J (None where the law has none: the baselines, voltage mode, no adaptation).
    pub lyapunov: Option<f64>,
}

impl StepRecord {
    /// A record whose truth columns (y_true, τ) are NaN and the rest zero or empty: the
    /// base of a robot's records (`amca drive`), where the truth is not seen.
    pub fn without_truth() -> Self {
        Self {
            y_true: [f64::NAN; 2],
            tau: [f64::NAN; 2],
            ..Self::default()
        }
    }

    /// θ̂ as a slice.
    #[inline]
    pub fn theta(&self) -> &[f64] {
        self.theta_hat.as_slice()
    }
}
