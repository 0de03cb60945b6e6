//! Physical parameters of the arm and the base parameters θ ∈ R⁸ they reduce to.

use crate::kinematics::Geometry;
use crate::{Error, Theta};

/// Physical parameters of the two-link arm (CRS A465 joints 2 and 3).
///
/// Defaults are the spec's table 3.2: link lengths from the A465's kinematics, the rest
/// plausible assumed values (the paper does not publish them). Link centres of mass lie on
/// the link's x-axis; rotor inertias are joint armature on the link side.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct PhysicalParams {
    /// Length of link 1 (shoulder to elbow), m.
    pub l1: f64,
    /// Length of link 2 (elbow to the target centroid), m.
    pub l2: f64,
    /// Distance from joint 1 to the centre of mass of link 1, m.
    pub lc1: f64,
    /// Distance from joint 2 to the centre of mass of link 2, m.
    pub lc2: f64,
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
    /// The base parameters θ of spec 1.1:
    ///
    /// | θ | expression |
    /// |---|---|
    /// | θ1 | m1 lc1² + m2 (l1² + lc2²) + I1 + I2 + Jm1 |
    /// | θ2 | m2 l1 lc2 |
    /// | θ3 | m2 lc2² + I2 |
    /// | θ4 | Jm2 |
    /// | θ5 | (m1 lc1 + m2 l1) g0 |
    /// | θ6 | m2 lc2 g0 |
    /// | θ7 | d1 |
    /// | θ8 | d2 |
    pub fn base_parameters(&self) -> Theta {
        let p = self;
        Theta::from([
            p.m1 * p.lc1 * p.lc1 + p.m2 * (p.l1 * p.l1 + p.lc2 * p.lc2) + p.i1 + p.i2 + p.jm1,
            p.m2 * p.l1 * p.lc2,
            p.m2 * p.lc2 * p.lc2 + p.i2,
            p.jm2,
            (p.m1 * p.lc1 + p.m2 * p.l1) * p.g0,
            p.m2 * p.lc2 * p.g0,
            p.d1,
            p.d2,
        ])
    }

    /// The link lengths, which is all the kinematics (and the controller) needs.
    pub fn geometry(&self) -> Geometry {
        Geometry {
            l1: self.l1,
            l2: self.l2,
        }
    }

    /// The same arm carrying a point mass `mass` (kg) at the target centroid (distance l2
    /// from joint 2): link 2's mass, centre of mass and inertia about it are combined by
    /// the parallel-axis theorem. `mass = 0` returns the arm unchanged.
    pub fn with_payload(&self, mass: f64) -> Self {
        if mass == 0.0 {
            return *self;
        }
        let m = self.m2 + mass;
        let lc = (self.m2 * self.lc2 + mass * self.l2) / m;
        let i = self.i2
            + self.m2 * (self.lc2 - lc) * (self.lc2 - lc)
            + mass * (self.l2 - lc) * (self.l2 - lc);
        Self {
            m2: m,
            lc2: lc,
            i2: i,
            ..*self
        }
    }

    /// Checks every field and calls `report(field, value, reason)` for each invalid one, so
    /// a caller can collect all problems at once. Returns the number of problems.
    ///
    /// Lengths must be positive, masses, inertias, friction and gravity non-negative, all
    /// values finite, and the inertia matrix positive definite for every q.
    pub fn check(&self, mut report: impl FnMut(&'static str, f64, &'static str)) -> usize {
        let mut n = 0;
        let mut bad = |name, value, reason| {
            n += 1;
            report(name, value, reason)
        };
        let p = self;
        let fields: [(&'static str, f64, bool); 13] = [
            ("l1", p.l1, true),
            ("l2", p.l2, true),
            ("lc1", p.lc1, false),
            ("lc2", p.lc2, false),
            ("m1", p.m1, false),
            ("m2", p.m2, false),
            ("i1", p.i1, false),
            ("i2", p.i2, false),
            ("jm1", p.jm1, false),
            ("jm2", p.jm2, false),
            ("d1", p.d1, false),
            ("d2", p.d2, false),
            ("g0", p.g0, false),
        ];
        let mut all_ok = true;
        for (name, value, strictly_positive) in fields {
            if !value.is_finite() {
                bad(name, value, "must be finite");
                all_ok = false;
            } else if strictly_positive && value <= 0.0 {
                bad(name, value, "must be positive");
                all_ok = false;
            } else if value < 0.0 {
                bad(name, value, "must not be negative");
                all_ok = false;
            }
        }
        if all_ok {
            let (lo, _) = crate::inertia_bounds(&self.base_parameters());
            if !lo.is_finite() {
                bad(
                    "i1",
                    p.i1,
                    "the inertia matrix H(q) overflows: masses, inertias and lengths are too large",
                );
            } else if lo <= 0.0 {
                // H is singular for some q only when link 2 and rotor 2 carry no inertia
                // about the elbow (θ3 + θ4 = 0) or link 1 none about the shoulder.
                let (name, value) = if p.m2 * p.lc2 * p.lc2 + p.i2 + p.jm2 <= 0.0 {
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
