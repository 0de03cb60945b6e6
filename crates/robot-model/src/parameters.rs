//! What each parameter of an arm model's θ is: its name, unit and meaning, one table per
//! model ([`ArmModel::PARAMETERS`](crate::ArmModel::PARAMETERS)); θ_k multiplies column k
//! of the model's regressor.

/// One parameter of an arm model's θ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Parameter {
    /// Its name (θ1 … as the paper numbers them; θv1 … for the voltage form).
    pub name: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// What it is, in the physical parameters (spec 1.1: m, l, lc, I, Jm, d, g0, k_a, F_c;
    /// spec 7: b).
    pub what: &'static str,
}

const fn p(name: &'static str, unit: &'static str, what: &'static str) -> Parameter {
    Parameter { name, unit, what }
}

/// θ of the two-link arm in torque mode (spec 1.1, the base parameters).
pub const THETA_PARAMETERS: [Parameter; 8] = [
    p("θ1", "kg·m²", "m1 lc1² + m2 (l1² + lc2²) + I1 + I2 + Jm1"),
    p("θ2", "kg·m²", "m2 l1 lc2"),
    p("θ3", "kg·m²", "m2 lc2² + I2"),
    p("θ4", "kg·m²", "Jm2"),
    p("θ5", "N·m", "(m1 lc1 + m2 l1) g0"),
    p("θ6", "N·m", "m2 lc2 g0"),
    p("θ7", "N·m·s/rad", "d1"),
    p("θ8", "N·m·s/rad", "d2"),
];

/// θ_v of the two-link arm in voltage mode (spec 2.1): [θ1, θ2, θ3, θ5, θ6, θ7]/k_a1 ++
/// [θ2, θ3, θ4, θ6, θ8]/k_a2.
pub const VOLTAGE_PARAMETERS: [Parameter; 11] = [
    p("θv1", "V·s²/rad", "θ1 / k_a1"),
    p("θv2", "V·s²/rad", "θ2 / k_a1"),
    p("θv3", "V·s²/rad", "θ3 / k_a1"),
    p("θv4", "V", "θ5 / k_a1"),
    p("θv5", "V", "θ6 / k_a1"),
    p("θv6", "V·s/rad", "θ7 / k_a1"),
    p("θv7", "V·s²/rad", "θ2 / k_a2"),
    p("θv8", "V·s²/rad", "θ3 / k_a2"),
    p("θv9", "V·s²/rad", "θ4 / k_a2"),
    p("θv10", "V", "θ6 / k_a2"),
    p("θv11", "V·s/rad", "θ8 / k_a2"),
];

/// θ of the two-link arm with general centres of mass (spec 7, torque mode): link i's
/// centre of mass at lci along the link and bi across it (positive at +90° from the axis).
pub const GENERAL_PARAMETERS: [Parameter; 11] = [
    p(
        "θ1",
        "kg·m²",
        "m1 (lc1² + b1²) + m2 (l1² + lc2² + b2²) + I1 + I2 + Jm1",
    ),
    THETA_PARAMETERS[1],
    p("θ3", "kg·m²", "m2 (lc2² + b2²) + I2"),
    THETA_PARAMETERS[3],
    THETA_PARAMETERS[4],
    THETA_PARAMETERS[5],
    THETA_PARAMETERS[6],
    THETA_PARAMETERS[7],
    p("θ9", "kg·m²", "m2 l1 b2"),
    p("θ10", "N·m", "m1 b1 g0"),
    p("θ11", "N·m", "m2 b2 g0"),
];

/// θ_c of the two-link arm with Coulomb friction (torque mode): θ ++ [F_c1, F_c2].
pub const COULOMB_PARAMETERS: [Parameter; 10] = [
    THETA_PARAMETERS[0],
    THETA_PARAMETERS[1],
    THETA_PARAMETERS[2],
    THETA_PARAMETERS[3],
    THETA_PARAMETERS[4],
    THETA_PARAMETERS[5],
    THETA_PARAMETERS[6],
    THETA_PARAMETERS[7],
    p("Fc1", "N·m", "Coulomb friction of joint 1: −F_c1 sign(q̇1)"),
    p("Fc2", "N·m", "Coulomb friction of joint 2: −F_c2 sign(q̇2)"),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        N_THETA, PhysicalParams, VOLTAGE_ROW1_COLUMNS, VOLTAGE_ROW2_COLUMNS, voltage_parameters,
    };
    use nalgebra::Vector2;

    #[test]
    fn each_table_describes_what_the_code_computes() {
        // θ: the meaning column is base_parameters' formula, checked on one arm.
        let a = PhysicalParams::default();
        let theta = a.base_parameters();
        let want = [
            a.m1 * a.lc1 * a.lc1 + a.m2 * (a.l1 * a.l1 + a.lc2 * a.lc2) + a.i1 + a.i2 + a.jm1,
            a.m2 * a.l1 * a.lc2,
            a.m2 * a.lc2 * a.lc2 + a.i2,
            a.jm2,
            (a.m1 * a.lc1 + a.m2 * a.l1) * a.g0,
            a.m2 * a.lc2 * a.g0,
            a.d1,
            a.d2,
        ];
        assert_eq!(theta.as_slice(), &want[..]);
        assert_eq!(THETA_PARAMETERS.len(), N_THETA);
        // θ of spec 7: the meaning column is general_parameters' formula, on an arm with
        // both centres of mass off their axes (one of each sign).
        let b = PhysicalParams {
            b1: -0.03,
            b2: 0.05,
            ..a
        };
        let tg = b.general_parameters();
        let want_g = [
            b.m1 * (b.lc1 * b.lc1 + b.b1 * b.b1)
                + b.m2 * (b.l1 * b.l1 + b.lc2 * b.lc2 + b.b2 * b.b2)
                + b.i1
                + b.i2
                + b.jm1,
            b.m2 * b.l1 * b.lc2,
            b.m2 * (b.lc2 * b.lc2 + b.b2 * b.b2) + b.i2,
            b.jm2,
            (b.m1 * b.lc1 + b.m2 * b.l1) * b.g0,
            b.m2 * b.lc2 * b.g0,
            b.d1,
            b.d2,
            b.m2 * b.l1 * b.b2,
            b.m1 * b.b1 * b.g0,
            b.m2 * b.b2 * b.g0,
        ];
        for (k, (got, want)) in tg.iter().zip(want_g).enumerate() {
            assert!(
                (got - want).abs() <= 1e-14 * want.abs().max(1.0),
                "θ{}",
                k + 1
            );
        }
        assert_eq!(GENERAL_PARAMETERS.len(), crate::N_THETA_GENERAL);
        for (k, p) in GENERAL_PARAMETERS.iter().enumerate() {
            assert_eq!(p.name, format!("θ{}", k + 1));
            if k < 8 {
                assert_eq!(p.unit, THETA_PARAMETERS[k].unit);
            }
        }
        // θ_v: "θk / k_ai" names exactly the columns voltage_parameters divides.
        let k_a = Vector2::new(4.0, 2.5);
        let tv = voltage_parameters(&theta, &k_a);
        let cols = VOLTAGE_ROW1_COLUMNS
            .iter()
            .map(|c| (c, 0))
            .chain(VOLTAGE_ROW2_COLUMNS.iter().map(|c| (c, 1)));
        for (k, (col, row)) in cols.enumerate() {
            let what = format!("θ{} / k_a{}", col + 1, row + 1);
            assert_eq!(VOLTAGE_PARAMETERS[k].what, what, "θv{}", k + 1);
            assert_eq!(tv[k], theta[*col] / k_a[row]);
        }
        // And the unit follows the column of Y: inertia, gravity or damping.
        let unit = |col: usize| match col {
            0..=3 => ("kg·m²", "V·s²/rad"),
            4 | 5 => ("N·m", "V"),
            _ => ("N·m·s/rad", "V·s/rad"),
        };
        for (k, col) in VOLTAGE_ROW1_COLUMNS
            .iter()
            .chain(VOLTAGE_ROW2_COLUMNS.iter())
            .enumerate()
        {
            assert_eq!(THETA_PARAMETERS[*col].unit, unit(*col).0);
            assert_eq!(VOLTAGE_PARAMETERS[k].unit, unit(*col).1);
        }
    }
}
