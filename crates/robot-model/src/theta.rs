//! The base parameter vector θ ∈ R⁸ of the torque-mode model, the vocabulary of the
//! dynamics, the regressor and the physical parameters.

use nalgebra::SVector;

/// Number of base parameters θ of the torque-mode model (spec 1.1).
pub const N_THETA: usize = 8;

/// The base parameter vector θ ∈ R⁸ of spec 1.1 (the model is linear in it).
pub type Theta = SVector<f64, N_THETA>;

/// What no physical two-link arm has (torque-form θ, spec 1.1), one sentence each; empty
/// when θ is consistent: H(q) not positive definite for some q2 (H is affine in cos q2 and
/// its determinant concave in it, so the ends cos q2 = ±1 decide), θ2² > (θ1 − θ3) θ3
/// (m2 l1 lc2 against m2 l1² and m2 lc2²), a negative rotor inertia Jm2 or friction d1, d2,
/// or a value that is not finite.
#[cfg(feature = "std")]
pub fn consistency(theta: &Theta) -> std::vec::Vec<std::string::String> {
    use std::format;
    let mut out = std::vec::Vec::new();
    if let Some(k) = theta.iter().position(|v| !v.is_finite()) {
        out.push(format!("θ{} = {} is not finite", k + 1, theta[k]));
        return out;
    }
    let t = |k: usize| theta[k - 1];
    for c in [-1.0f64, 1.0] {
        let h11 = t(1) + 2.0 * t(2) * c;
        let h12 = t(3) + t(2) * c;
        let h22 = t(3) + t(4);
        let det = h11 * h22 - h12 * h12;
        if !(h11 > 0.0 && h22 > 0.0 && det > 0.0) {
            out.push(format!(
                "H is not positive definite at cos q2 = {c}: H11 = {h11:.4}, H22 = {h22:.4}, det = {det:.4e}"
            ));
        }
    }
    if t(2) * t(2) > (t(1) - t(3)) * t(3) {
        out.push(format!(
            "θ2² = {:.4e} exceeds (θ1 − θ3) θ3 = {:.4e}: no masses and lengths give it",
            t(2) * t(2),
            (t(1) - t(3)) * t(3)
        ));
    }
    for (k, what) in [
        (4, "rotor inertia Jm2"),
        (7, "friction d1"),
        (8, "friction d2"),
    ] {
        if t(k) < 0.0 {
            out.push(format!("θ{k} = {:.4e} < 0: a negative {what}", t(k)));
        }
    }
    out
}

/// θ of the arm carrying a point mass `mass` (kg) at distance l2 along link 2 (the target
/// centroid), from θ alone: θ1 += m (l1² + l2²), θ2 += m l1 l2, θ3 += m l2²,
/// θ5 += m l1 g0, θ6 += m l2 g0 — what [`PhysicalParams::with_payload`](crate::PhysicalParams::with_payload)
/// gives through the masses (tested equal).
pub fn theta_with_payload(theta: &Theta, l1: f64, l2: f64, mass: f64, g0: f64) -> Theta {
    let mut t = *theta;
    t[0] += mass * (l1 * l1 + l2 * l2);
    t[1] += mass * l1 * l2;
    t[2] += mass * l2 * l2;
    t[4] += mass * l1 * g0;
    t[5] += mass * l2 * g0;
    t
}
