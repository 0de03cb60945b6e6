//! Physical parameters of the arm and the base parameters they reduce to: θ ∈ R⁸ of
//! spec 1.1 and, with centres of mass off the link axes, θ ∈ R¹¹ of spec 7.

use crate::kinematics::Geometry;
use crate::{Error, Theta, ThetaGeneral};

/// Physical parameters of the two-link arm (CRS A465 joints 2 and 3).
///
/// Defaults are the spec's table 3.2: link lengths from the A465's kinematics, the rest
/// plausible assumed values (the paper does not publish them). Link i's centre of mass is
/// at (`lci`, `bi`) in its link frame (x along the link, y at +90° from it): on the link's
/// axis by default (`b1 = b2 = 0`, the arm of spec 1.1); rotor inertias are joint armature
/// on the link side.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct PhysicalParams {
    /// Length of link 1 (shoulder to elbow), m.
    pub l1: f64,
    /// Length of link 2 (elbow to the target centroid), m.
    pub l2: f64,
    /// Position of the centre of mass of link 1 along the link's axis from joint 1, m
    /// (negative: behind the joint, as on a counterweighted link).
    pub lc1: f64,
    /// Position of the centre of mass of link 2 along the link's axis from joint 2, m
    /// (negative: behind the joint).
    pub lc2: f64,
    /// Across-link offset of the centre of mass of link 1 from the link's axis (the line
    /// from joint 1 to joint 2), m: positive to the left of the axis, i.e. at +90° from it
    /// in the plane of motion, the side a positive q1 turns the link towards (spec 7's b1).
    /// 0 (the default): on the axis, the arm of spec 1.1.
    pub b1: f64,
    /// Across-link offset of the centre of mass of link 2 from the link's axis (from joint
    /// 2 to the target centroid), m, with the sign convention of `b1` (spec 7's b2).
    pub b2: f64,
    /// Mass of link 1, kg.
    pub m1: f64,
    /// Mass of link 2, kg.
    pub m2: f64,
    /// Inertia of link 1 about its centre of mass, kg·m².
    pub i1: f64,
    /// Inertia of link 2 about its centre of mass, kg·m².
    pub i2: f64,
    /// Rotor inertia of joint 1, reflected to the link side, kg·m².
    pub jm1: f64,
    /// Rotor inertia of joint 2, reflected to the link side, kg·m².
    pub jm2: f64,
    /// Viscous friction of joint 1, N·m·s/rad.
    pub d1: f64,
    /// Viscous friction of joint 2, N·m·s/rad.
    pub d2: f64,
    /// Gravitational acceleration, m/s² (acts along −y of the base frame).
    pub g0: f64,
}

impl Default for PhysicalParams {
    fn default() -> Self {
        Self {
            l1: 0.305,
            l2: 0.330,
            lc1: 0.152,
            lc2: 0.165,
            b1: 0.0,
            b2: 0.0,
            m1: 5.0,
            m2: 3.2,
            i1: 0.045,
            i2: 0.035,
            jm1: 0.30,
            jm2: 0.15,
            d1: 1.8,
            d2: 1.2,
            g0: 9.81,
        }
    }
}

// The default geometry is the default arm's; defined here, so kinematics needs no parameters.
impl Default for Geometry {
    fn default() -> Self {
        crate::PhysicalParams::default().geometry()
    }
}

impl PhysicalParams {
    /// The base parameters θ1 … θ8 of spec 1.1, with lc_i² replaced by lc_i² + b_i² as
    /// spec 7 has them (for b1 = b2 = 0, spec 1.1's θ bit for bit):
    ///
    /// | θ | expression |
    /// |---|---|
    /// | θ1 | m1 (lc1² + b1²) + m2 (l1² + lc2² + b2²) + I1 + I2 + Jm1 |
    /// | θ2 | m2 l1 lc2 |
    /// | θ3 | m2 (lc2² + b2²) + I2 |
    /// | θ4 | Jm2 |
    /// | θ5 | (m1 lc1 + m2 l1) g0 |
    /// | θ6 | m2 lc2 g0 |
    /// | θ7 | d1 |
    /// | θ8 | d2 |
    ///
    /// With b1 or b2 non-zero these are only part of the arm's dynamics: the rest is
    /// θ9 … θ11 of [`general_parameters`](Self::general_parameters).
    pub fn base_parameters(&self) -> Theta {
        let p = self;
        let mut theta = Theta::from([
            p.m1 * p.lc1 * p.lc1 + p.m2 * (p.l1 * p.l1 + p.lc2 * p.lc2) + p.i1 + p.i2 + p.jm1,
            p.m2 * p.l1 * p.lc2,
            p.m2 * p.lc2 * p.lc2 + p.i2,
            p.jm2,
            (p.m1 * p.lc1 + p.m2 * p.l1) * p.g0,
            p.m2 * p.lc2 * p.g0,
            p.d1,
            p.d2,
        ]);
        // The across-link terms, added only when present, so that an arm with its centres
        // of mass on the link axes has spec 1.1's θ to the last bit.
        if p.b1 != 0.0 || p.b2 != 0.0 {
            theta[0] += p.m1 * p.b1 * p.b1 + p.m2 * p.b2 * p.b2;
            theta[2] += p.m2 * p.b2 * p.b2;
        }
        theta
    }

    /// The base parameters θ ∈ R¹¹ of the arm with general centres of mass (spec 7):
    /// θ1 … θ8 of [`base_parameters`](Self::base_parameters), then
    ///
    /// | θ | expression |
    /// |---|---|
    /// | θ9 | m2 l1 b2 |
    /// | θ10 | m1 b1 g0 |
    /// | θ11 | m2 b2 g0 |
    ///
    /// θ9 … θ11 are 0 when b1 = b2 = 0.
    pub fn general_parameters(&self) -> ThetaGeneral {
        let p = self;
        let mut theta = ThetaGeneral::zeros();
        theta
            .fixed_rows_mut::<8>(0)
            .copy_from(&self.base_parameters());
        theta[8] = p.m2 * p.l1 * p.b2;
        theta[9] = p.m1 * p.b1 * p.g0;
        theta[10] = p.m2 * p.b2 * p.g0;
        theta
    }

    /// Whether a centre of mass lies off its link's axis (b1 or b2 non-zero): the arm then
    /// needs spec 7's model ([`general_parameters`](Self::general_parameters)).
    pub fn has_across_offsets(&self) -> bool {
        self.b1 != 0.0 || self.b2 != 0.0
    }

    /// The link lengths, which is all the kinematics (and the controller) needs.
    pub fn geometry(&self) -> Geometry {
        Geometry {
            l1: self.l1,
            l2: self.l2,
        }
    }

    /// The same arm carrying a point mass `mass` (kg) at the target centroid (l2 along
    /// link 2's axis from joint 2): link 2's mass, centre of mass (both of its coordinates)
    /// and inertia about it are combined by the parallel-axis theorem. `mass = 0` returns
    /// the arm unchanged.
    pub fn with_payload(&self, mass: f64) -> Self {
        if mass == 0.0 {
            return *self;
        }
        let m = self.m2 + mass;
        let lc = (self.m2 * self.lc2 + mass * self.l2) / m;
        let mut i = self.i2
            + self.m2 * (self.lc2 - lc) * (self.lc2 - lc)
            + mass * (self.l2 - lc) * (self.l2 - lc);
        let mut b = self.b2;
        if self.b2 != 0.0 {
            // The tip lies on the axis (across offset 0).
            b = self.m2 * self.b2 / m;
            i += self.m2 * (self.b2 - b) * (self.b2 - b) + mass * b * b;
        }
        Self {
            m2: m,
            lc2: lc,
            b2: b,
            i2: i,
            ..*self
        }
    }

    /// Checks every field and calls `report(field, value, reason)` for each invalid one, so
    /// a caller can collect all problems at once. Returns the number of problems.
    ///
    /// Lengths must be positive, masses, inertias, friction and gravity non-negative (the
    /// centres of mass may lie anywhere: lc1, lc2 of either sign — behind the joint, as a
    /// counterweighted link has it — and so the across-link offsets b1, b2), all values
    /// finite, and the inertia matrix positive definite for every q.
    pub fn check(&self, mut report: impl FnMut(&'static str, f64, &'static str)) -> usize {
        let mut n = 0;
        let mut bad = |name, value, reason| {
            n += 1;
            report(name, value, reason)
        };
        let p = self;
        // (name, value, sign): 1 positive, 0 non-negative, −1 either sign.
        let fields: [(&'static str, f64, i8); 15] = [
            ("l1", p.l1, 1),
            ("l2", p.l2, 1),
            ("lc1", p.lc1, -1),
            ("lc2", p.lc2, -1),
            ("b1", p.b1, -1),
            ("b2", p.b2, -1),
            ("m1", p.m1, 0),
            ("m2", p.m2, 0),
            ("i1", p.i1, 0),
            ("i2", p.i2, 0),
            ("jm1", p.jm1, 0),
            ("jm2", p.jm2, 0),
            ("d1", p.d1, 0),
            ("d2", p.d2, 0),
            ("g0", p.g0, 0),
        ];
        let mut all_ok = true;
        for (name, value, sign) in fields {
            if !value.is_finite() {
                bad(name, value, "must be finite");
                all_ok = false;
            } else if sign > 0 && value <= 0.0 {
                bad(name, value, "must be positive");
                all_ok = false;
            } else if sign >= 0 && value < 0.0 {
                bad(name, value, "must not be negative");
                all_ok = false;
            }
        }
        if all_ok {
            let (lo, _) = if p.has_across_offsets() {
                crate::general_inertia_bounds(&self.general_parameters())
            } else {
                crate::inertia_bounds(&self.base_parameters())
            };
            if !lo.is_finite() {
                bad(
                    "i1",
                    p.i1,
                    "the inertia matrix H(q) overflows: masses, inertias and lengths are too large",
                );
            } else if lo <= 0.0 {
                // H is singular for some q only when link 2 and rotor 2 carry no inertia
                // about the elbow (θ3 + θ4 = 0) or link 1 none about the shoulder.
                let (name, value) = if p.m2 * (p.lc2 * p.lc2 + p.b2 * p.b2) + p.i2 + p.jm2 <= 0.0 {
                    ("m2", p.m2)
                } else {
                    ("i1", p.i1)
                };
                bad(
                    name,
                    value,
                    "the inertia matrix H(q) is not positive definite for every q: give the link or its rotor some inertia",
                );
            }
        }
        n
    }

    /// [`check`](Self::check) that stops at the first problem and returns it as an
    /// [`Error::InvalidParameter`].
    pub fn validate(&self) -> Result<(), Error> {
        let mut first = None;
        self.check(|name, value, reason| {
            first.get_or_insert(Error::InvalidParameter {
                name,
                value,
                reason,
            });
        });
        first.map_or(Ok(()), Err)
    }
}
