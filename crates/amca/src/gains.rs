//! The controller's gains (spec section 2; the paper's values, spec 3.1, as defaults).

/// Gains of the AMCA law. Matrix gains are diagonal and stored as their diagonals.
///
/// Defaults are the paper's: k = 1, K_γ = 0.090 I, Λ_y = 5 I, Γ = 30 I, K_p = 7 I,
/// K_β = 0.25 I.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Gains {
    /// k > 0: decay rate of s_d = s(0) e^{−kt} (12), 1/s.
    pub k: f64,
    /// diag K_γ > 0: weight of σ in ẏ_r (9).
    pub k_gamma: [f64; 2],
    /// diag Λ_y > 0: position-error weight of s (10), 1/s.
    pub lambda_y: [f64; 2],
    /// Γ = γ I > 0: adaptation gain of θ̂̇ (23). A scalar: the paper uses 30 I.
    pub gamma: f64,
    /// diag K_p > 0: feedback gain of (22) (N·m·s/px per metre of Jᵀ in torque mode, volts
    /// in voltage mode).
    pub k_p: [f64; 2],
    /// diag K_β > 0: linear weight in σ̇ = K_β s1 + sign(s1) (15).
    pub k_beta: [f64; 2],
}

impl Default for Gains {
    fn default() -> Self {
        Self {
            k: 1.0,
            k_gamma: [0.090; 2],
            lambda_y: [5.0; 2],
            gamma: 30.0,
            k_p: [7.0; 2],
            k_beta: [0.25; 2],
        }
    }
}

impl Gains {
    /// Calls `report(field, value, reason)` for every gain that is not positive and finite;
    /// returns the number of problems. Field names are `k`, `k_gamma[0]`, … .
    ///
    /// With `allow_zero_sliding` (baselines only), K_γ and K_β may be zero: that removes
    /// the second-order sliding terms. With `allow_zero_gamma`, Γ may be zero (adaptation
    /// off).
    pub fn check(
        &self,
        allow_zero_sliding: bool,
        allow_zero_gamma: bool,
        mut report: impl FnMut(&'static str, f64, &'static str),
    ) -> usize {
        let mut n = 0;
        let mut check = |name: &'static str, value: f64, zero_ok: bool| {
            if !value.is_finite() {
                n += 1;
                report(name, value, "must be finite");
            } else if value < 0.0 || (value == 0.0 && !zero_ok) {
                n += 1;
                report(
                    name,
                    value,
                    if zero_ok {
                        "must not be negative"
                    } else {
                        "must be positive"
                    },
                );
            }
        };
        check("k", self.k, false);
        check("k_gamma[0]", self.k_gamma[0], allow_zero_sliding);
        check("k_gamma[1]", self.k_gamma[1], allow_zero_sliding);
        check("lambda_y[0]", self.lambda_y[0], false);
        check("lambda_y[1]", self.lambda_y[1], false);
        check("gamma", self.gamma, allow_zero_gamma);
        check("k_p[0]", self.k_p[0], false);
        check("k_p[1]", self.k_p[1], false);
        check("k_beta[0]", self.k_beta[0], allow_zero_sliding);
        check("k_beta[1]", self.k_beta[1], allow_zero_sliding);
        n
    }
}
