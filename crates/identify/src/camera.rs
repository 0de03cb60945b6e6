//! The camera from the arm's own log (spec 8): y = α_λ R_φ (x_R − O_C) + c (§1.2, R_φ =
//! [cos φ, sin φ; sin φ, −cos φ]) is linear in a = α_λ cos φ, b = α_λ sin φ and the offset
//! d = c − α_λ R_φ O_C:
//!
//! ```text
//! y1 = a x1 + b x2 + d1,   y2 = b x1 − a x2 + d2,   x = f_R(q; l1, l2)
//! ```
//!
//! so (q, y) pairs at the frame instants with known link lengths give α_λ, φ and d, and
//! with the principal point c given, O_C = R_φ (c − d) / α_λ: the offset is what the image
//! determines, O_C only through c. α_λ and the lengths trade a common scale; with
//! `free_l2` the fit keeps l1 and finds l2 (x splits into the two links' terms, six
//! unknowns). Standard deviations come from the least-squares covariance, through the
//! map's Jacobian.
//!
//! **Radial distortion** (optional, [`CameraOptions::distortion`]): one coefficient k1,
//!
//! ```text
//! y = c + (1 + k1 r²) (ỹ − c),   r = ‖ỹ − c‖ in px,   ỹ = α_λ R_φ (x_R − O_C) + c
//! ```
//!
//! ỹ the ideal (undistorted) projection: r is measured from the principal point c in
//! *pixels*, so k1 is in px⁻² (k1 r² is the relative stretch at radius r: k1 = 10⁻⁷ px⁻²
//! moves a point 500 px out by 2.5 %, 12.5 px). With it the fit is nonlinear: Gauss–Newton
//! from the undistorted fit (k1 = 0), analytic Jacobian, column-scaled; the standard
//! deviations come from its covariance as above. k1 needs frames at several distances from
//! c. The simulator's camera has no distortion (and the camera model cannot carry one):
//! this is for real cameras.

use crate::log::{LogError, check_time, read_columns};
use nalgebra::{DMatrix, DVector};

/// (q, y) pairs: each frame's feature with the joint angles at its capture.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePairs {
    /// The log's name.
    pub name: String,
    /// q at each frame's capture, rad.
    pub q: Vec<[f64; 2]>,
    /// The frame's feature y, px.
    pub y: Vec<[f64; 2]>,
}

/// The pairs of a run.csv-like log (`t`, `q1`, `q2`, `y1`, `y2`, `frame`): `frame` is 1
/// at the control step a frame was captured, and `y` there is the frame captured
/// `latency_frames` frames earlier (the camera's latency; y is held in between).
pub fn frame_pairs(name: &str, bytes: &[u8], latency_frames: u32) -> Result<FramePairs, LogError> {
    let names = ["t", "q1", "q2", "y1", "y2", "frame"];
    let (cols, _, lines) = read_columns(
        name,
        bytes,
        &names,
        "the frames are read by run.csv's column names",
    )?;
    check_time(name, &cols[0], &lines, "t")?;
    let frames: Vec<usize> = (0..cols[0].len()).filter(|&k| cols[5][k] != 0.0).collect();
    let lag = latency_frames as usize;
    let mut pairs = FramePairs {
        name: name.to_string(),
        q: Vec::new(),
        y: Vec::new(),
    };
    for j in lag..frames.len() {
        let (now, captured) = (frames[j], frames[j - lag]);
        pairs.q.push([cols[1][captured], cols[2][captured]]);
        pairs.y.push([cols[3][now], cols[4][now]]);
    }
    Ok(pairs)
}

/// [`frame_pairs`] of the log file at `path` (read by [`crate::log::read_bounded`]).
pub fn read_frame_pairs(
    path: &std::path::Path,
    latency_frames: u32,
) -> Result<FramePairs, LogError> {
    let bytes = crate::log::read_bounded(path)?;
    frame_pairs(&path.display().to_string(), &bytes, latency_frames)
}

/// What the fit knows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraOptions {
    /// Link lengths l1, l2, m (l2 a starting value with `free_l2`).
    pub lengths: [f64; 2],
    /// The principal point c = (u0, v0), px.
    pub principal_point: [f64; 2],
    /// Keep l1 and find l2 too.
    pub free_l2: bool,
    /// Fit one radial-distortion coefficient k1 too (off: k1 = 0, the linear fit).
    pub distortion: bool,
}

/// The camera the pairs determine.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraFit {
    /// α_λ, px/m.
    pub alpha_lambda: f64,
    /// φ, rad.
    pub phi: f64,
    /// O_C, m (given the principal point).
    pub optical_center: [f64; 2],
    /// The offset d = c − α_λ R_φ O_C, px: what the image determines.
    pub offset: [f64; 2],
    /// l2, m (fitted with `free_l2`, else as given).
    pub l2: f64,
    /// One standard deviation of α_λ, φ, O_C1, O_C2 and l2 (0 when given).
    pub std: [f64; 5],
    /// The radial-distortion coefficient k1, px⁻² (r from the principal point in px), when
    /// fitted.
    pub k1: Option<f64>,
    /// Its standard deviation, px⁻², when fitted.
    pub k1_std: Option<f64>,
    /// Residual RMS per image axis, px.
    pub residual_rms_px: [f64; 2],
    /// Frames used.
    pub frames: usize,
}

/// α_λ, φ and O_C from `pairs` (at least 10 frames, the arm having moved).
pub fn calibrate(pairs: &[FramePairs], o: &CameraOptions) -> Result<CameraFit, crate::Error> {
    let (mut q, mut y) = (Vec::new(), Vec::new());
    for p in pairs {
        q.extend_from_slice(&p.q);
        y.extend_from_slice(&p.y);
    }
    let n = q.len();
    if n < 10 {
        return Err(crate::Error::TooShort {
            rows: n,
            needed: 10,
        });
    }
    let [l1, l2] = o.lengths;
    let np = if o.free_l2 { 6 } else { 4 };
    // Rows: per frame, axis 1 then axis 2.
    let a = DMatrix::from_fn(2 * n, np, |r, c| {
        let [q1, q2] = q[r / 2];
        let (c1, s1, c12, s12) = (q1.cos(), q1.sin(), (q1 + q2).cos(), (q1 + q2).sin());
        let axis = r % 2;
        if o.free_l2 {
            // p = [A1, B1, A2, B2, d1, d2] with A_i = a l_i, B_i = b l_i.
            match (axis, c) {
                (0, 0) => c1,
                (0, 1) => s1,
                (0, 2) => c12,
                (0, 3) => s12,
                (1, 0) => -s1,
                (1, 1) => c1,
                (1, 2) => -s12,
                (1, 3) => c12,
                (0, 4) | (1, 5) => 1.0,
                _ => 0.0,
            }
        } else {
            let (x1, x2) = (l1 * c1 + l2 * c12, l1 * s1 + l2 * s12);
            match (axis, c) {
                (0, 0) => x1,
                (0, 1) => x2,
                (1, 0) => -x2,
                (1, 1) => x1,
                (0, 2) | (1, 3) => 1.0,
                _ => 0.0,
            }
        }
    });
    let b = DVector::from_fn(2 * n, |r, _| y[r / 2][r % 2]);
    let svd = a.clone().svd(true, true);
    let sv = &svd.singular_values;
    if sv.min() <= 1e-9 * sv.max() {
        return Err(crate::Error::NotIdentifiable {
            parameters: vec!["α_λ, φ, O_C".into()],
            why: "the frames do not see the arm move".into(),
        });
    }
    let mut p = svd
        .solve(&b, 1e-12)
        .map_err(|e| crate::Error::Options(e.to_string()))?;
    let (r, cov, k1) = if o.distortion {
        let (p_d, k1, k1_var, r, cov) = distorted(&a, &b, &p, o.principal_point)?;
        p = p_d;
        (r, cov, Some((k1, k1_var.max(0.0).sqrt())))
    } else {
        let r = &b - &a * &p;
        let ss: f64 = r.iter().map(|v| v * v).sum();
        let sigma2 = ss / (2 * n - np).max(1) as f64;
        let ata_inv = (a.transpose() * &a)
            .try_inverse()
            .ok_or_else(|| crate::Error::Options("the normal equations are singular".into()))?;
        (r, ata_inv * sigma2, None)
    };
    let mut ss = [0.0; 2];
    for (k, v) in r.iter().enumerate() {
        ss[k % 2] += v * v;
    }
    let residual_rms_px = ss.map(|s| (s / n as f64).sqrt());
    let c = o.principal_point;
    // p → (α_λ, φ, O_C1, O_C2, l2, d1, d2).
    let out = |p: &DVector<f64>| -> [f64; 7] {
        let (ra, rb, l2v, d) = if o.free_l2 {
            let (ra, rb) = (p[0] / l1, p[1] / l1);
            let l2v = l1 * (p[2] * p[2] + p[3] * p[3]).sqrt() / (p[0] * p[0] + p[1] * p[1]).sqrt();
            (ra, rb, l2v, [p[4], p[5]])
        } else {
            (p[0], p[1], l2, [p[2], p[3]])
        };
        let al = (ra * ra + rb * rb).sqrt();
        let phi = rb.atan2(ra);
        let (e1, e2) = (c[0] - d[0], c[1] - d[1]);
        // O = R_φ (c − d) / α_λ, R_φ = [cos, sin; sin, −cos] = [a, b; b, −a] / α_λ.
        let o1 = (ra * e1 + rb * e2) / (al * al);
        let o2 = (rb * e1 - ra * e2) / (al * al);
        [al, phi, o1, o2, l2v, d[0], d[1]]
    };
    let v = out(&p);
    // Standard deviations through the map's Jacobian (central differences).
    let mut jac = DMatrix::zeros(5, np);
    for k in 0..np {
        let h = 1e-7 * p[k].abs().max(1e-3);
        let (mut pp, mut pm) = (p.clone(), p.clone());
        pp[k] += h;
        pm[k] -= h;
        let (fp, fm) = (out(&pp), out(&pm));
        for i in 0..5 {
            jac[(i, k)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    let cov_out = &jac * cov * jac.transpose();
    let std = [0, 1, 2, 3, 4].map(|i| cov_out[(i, i)].max(0.0).sqrt());
    Ok(CameraFit {
        alpha_lambda: v[0],
        phi: v[1],
        optical_center: [v[2], v[3]],
        offset: [v[5], v[6]],
        l2: v[4],
        std,
        k1: k1.map(|k| k.0),
        k1_std: k1.map(|k| k.1),
        residual_rms_px,
        frames: n,
    })
}

/// Most Gauss–Newton iterations of the distorted fit.
const DISTORTION_ITERATIONS: usize = 50;

/// The fit with one radial coefficient: y − c = (1 + k1 ‖e‖²) e with e = A p − c (per frame,
/// the ideal offset from the principal point), by Gauss–Newton from the linear fit `p0`
/// (k1 = 0). Returns p, k1, k1's variance, the residual and p's covariance.
#[allow(clippy::type_complexity)]
fn distorted(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    p0: &DVector<f64>,
    c: [f64; 2],
) -> Result<(DVector<f64>, f64, f64, DVector<f64>, DMatrix<f64>), crate::Error> {
    let (m, np) = a.shape();
    let n = m / 2;
    let mut x = p0.clone().insert_row(np, 0.0);
    // Residual and Jacobian at x = (p, k1).
    let eval = |x: &DVector<f64>, jac: Option<&mut DMatrix<f64>>| -> DVector<f64> {
        let p = x.rows(0, np);
        let k1 = x[np];
        let e_all = a * p;
        let mut r = DVector::zeros(m);
        let mut jac = jac;
        for f in 0..n {
            let e = [e_all[2 * f] - c[0], e_all[2 * f + 1] - c[1]];
            let rr = e[0] * e[0] + e[1] * e[1];
            let g = 1.0 + k1 * rr;
            for i in 0..2 {
                r[2 * f + i] = b[2 * f + i] - c[i] - g * e[i];
            }
            if let Some(j) = jac.as_deref_mut() {
                // ∂(g e_i)/∂e_l = g δ_il + 2 k1 e_i e_l; ∂e_l/∂p = A's row (2f + l).
                for col in 0..np {
                    let de = [a[(2 * f, col)], a[(2 * f + 1, col)]];
                    for i in 0..2 {
                        let d = g * de[i] + 2.0 * k1 * e[i] * (e[0] * de[0] + e[1] * de[1]);
                        j[(2 * f + i, col)] = -d;
                    }
                }
                for i in 0..2 {
                    j[(2 * f + i, np)] = -rr * e[i];
                }
            }
        }
        r
    };
    // k1 stretches by r²: frames at (nearly) one radius cannot tell it from α_λ.
    let e0 = a * p0;
    let rr: Vec<f64> = (0..n)
        .map(|f| (e0[2 * f] - c[0]).powi(2) + (e0[2 * f + 1] - c[1]).powi(2))
        .collect();
    let mean = rr.iter().sum::<f64>() / n.max(1) as f64;
    let spread = (rr.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n.max(1) as f64).sqrt();
    if spread.is_nan() || spread <= 0.01 * mean {
        return Err(crate::Error::NotIdentifiable {
            parameters: vec!["k1 (radial distortion)".into()],
            why: format!(
                "the frames lie at nearly one distance from the principal point (r² spread {:.2} % of its mean), where k1 only rescales α_λ: move the arm across the image",
                100.0 * spread / mean.max(1e-300)
            ),
        });
    }
    let mut jac = DMatrix::zeros(m, np + 1);
    let mut r = eval(&x, Some(&mut jac));
    let mut cost = r.norm_squared();
    for _ in 0..DISTORTION_ITERATIONS {
        let scale: Vec<f64> = (0..=np).map(|j| jac.column(j).norm().max(1e-300)).collect();
        let js = DMatrix::from_fn(m, np + 1, |i, j| jac[(i, j)] / scale[j]);
        let svd = js.clone().svd(true, true);
        let sv = &svd.singular_values;
        if sv.min() <= 1e-9 * sv.max() {
            return Err(crate::Error::NotIdentifiable {
                parameters: vec!["k1 (radial distortion)".into()],
                why: "the frames lie at one distance from the principal point, where k1 only rescales α_λ: move the arm across the image".into(),
            });
        }
        let dx = svd
            .solve(&(-&r), 1e-14)
            .map_err(|e| crate::Error::Options(e.to_string()))?;
        let step = DVector::from_fn(np + 1, |j, _| dx[j] / scale[j]);
        let trial = &x + &step;
        let rt = eval(&trial, None);
        let ct = rt.norm_squared();
        if !(ct.is_finite() && ct <= cost) {
            break;
        }
        x = trial;
        r = eval(&x, Some(&mut jac));
        let small =
            (0..=np).all(|j| (step[j] * scale[j]).abs() <= 1e-10 * (1.0 + (x[j] * scale[j]).abs()));
        let done = small || cost - ct <= 1e-14 * cost.max(1e-300);
        cost = ct;
        if done {
            break;
        }
    }
    let sigma2 = cost / (m - np - 1).max(1) as f64;
    let cov = (jac.transpose() * &jac)
        .try_inverse()
        .ok_or_else(|| crate::Error::Options("the normal equations are singular".into()))?
        * sigma2;
    let k1 = x[np];
    let k1_var = cov[(np, np)];
    let p = x.rows(0, np).into_owned();
    let cov_p = cov.view((0, 0), (np, np)).into_owned();
    Ok((p, k1, k1_var, r, cov_p))
}

/// The fit as `amca calibrate --json` prints it and Python's `amca.calibrate` returns it:
/// `alpha_lambda` (px/m), `phi` (rad), `optical_center` (m), `offset` (px), `l2` (m),
/// `k1` (px⁻², null unless fitted), `std` of each, `residual_rms_px`, `frames`.
pub fn to_json(fit: &CameraFit) -> serde_json::Value {
    serde_json::json!({
        "alpha_lambda": fit.alpha_lambda,
        "phi": fit.phi,
        "optical_center": fit.optical_center,
        "offset": fit.offset,
        "l2": fit.l2,
        "k1": fit.k1,
        "std": {
            "alpha_lambda": fit.std[0],
            "phi": fit.std[1],
            "optical_center": [fit.std[2], fit.std[3]],
            "l2": fit.std[4],
            "k1": fit.k1_std,
        },
        "residual_rms_px": fit.residual_rms_px,
        "frames": fit.frames,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The projection of spec §1.2, written here from the formula.
    fn project(q: [f64; 2], l: [f64; 2], al: f64, phi: f64, o: [f64; 2], c: [f64; 2]) -> [f64; 2] {
        let x1 = l[0] * q[0].cos() + l[1] * (q[0] + q[1]).cos() - o[0];
        let x2 = l[0] * q[0].sin() + l[1] * (q[0] + q[1]).sin() - o[1];
        let (co, si) = (phi.cos(), phi.sin());
        [
            al * (co * x1 + si * x2) + c[0],
            al * (si * x1 - co * x2) + c[1],
        ]
    }

    #[test]
    fn exact_pairs_give_the_camera_back_and_l2_when_freed() {
        let (l, al, phi, o, c) = ([0.45, 0.35], 620.0, 0.07, [0.12, -0.31], [512.0, 384.0]);
        let mut pairs = FramePairs {
            name: "x".into(),
            q: Vec::new(),
            y: Vec::new(),
        };
        for k in 0..200 {
            let t = k as f64 * 0.03;
            let q = [0.5 + 0.4 * (0.7 * t).sin(), 1.3 + 0.5 * (1.1 * t).cos()];
            // A tenth of a pixel of deterministic "noise".
            let y = project(q, l, al, phi, o, c);
            let wiggle = 0.1 * ((k * 7919) % 13) as f64 / 13.0 - 0.05;
            pairs.q.push(q);
            pairs.y.push([y[0] + wiggle, y[1] - wiggle]);
        }
        for free_l2 in [false, true] {
            let fit = calibrate(
                std::slice::from_ref(&pairs),
                &CameraOptions {
                    lengths: [l[0], if free_l2 { 0.3 } else { l[1] }],
                    principal_point: c,
                    free_l2,
                    distortion: false,
                },
            )
            .unwrap();
            assert!((fit.alpha_lambda - al).abs() < 0.0005 * al, "{fit:?}");
            assert!((fit.phi - phi).abs() < 0.02f64.to_radians(), "{fit:?}");
            assert!((fit.optical_center[0] - o[0]).abs() < 5e-4, "{fit:?}");
            assert!((fit.optical_center[1] - o[1]).abs() < 5e-4, "{fit:?}");
            assert!((fit.l2 - l[1]).abs() < 1e-3, "{fit:?}");
            assert!(fit.residual_rms_px[0] < 0.1 && fit.std[0] > 0.0);
        }
    }

    /// Pairs of the arm through `project`, with k1's radial stretch about `c` and a tenth of
    /// a pixel of deterministic "noise".
    fn pairs_with(
        k1: f64,
        l: [f64; 2],
        cam: (f64, f64, [f64; 2], [f64; 2]),
        q_of: impl Fn(f64) -> [f64; 2],
    ) -> FramePairs {
        let (al, phi, o, c) = cam;
        let mut pairs = FramePairs {
            name: "x".into(),
            q: Vec::new(),
            y: Vec::new(),
        };
        for k in 0..300 {
            let q = q_of(k as f64 * 0.03);
            let y = project(q, l, al, phi, o, c);
            let e = [y[0] - c[0], y[1] - c[1]];
            let g = 1.0 + k1 * (e[0] * e[0] + e[1] * e[1]);
            let wiggle = 0.1 * ((k * 7919) % 13) as f64 / 13.0 - 0.05;
            pairs.q.push(q);
            pairs
                .y
                .push([c[0] + g * e[0] + wiggle, c[1] + g * e[1] - wiggle]);
        }
        pairs
    }

    const L: [f64; 2] = [0.45, 0.35];
    const CAM: (f64, f64, [f64; 2], [f64; 2]) = (620.0, 0.07, [0.12, -0.31], [512.0, 384.0]);

    fn sweep(t: f64) -> [f64; 2] {
        [0.5 + 0.9 * (0.7 * t).sin(), 1.3 + 0.8 * (1.1 * t).cos()]
    }

    fn fit(pairs: &FramePairs, distortion: bool) -> Result<CameraFit, crate::Error> {
        calibrate(
            std::slice::from_ref(pairs),
            &CameraOptions {
                lengths: L,
                principal_point: CAM.3,
                free_l2: false,
                distortion,
            },
        )
    }

    #[test]
    fn a_known_radial_distortion_is_recovered_with_the_camera() {
        let (al, phi, o, _) = CAM;
        let k1 = 2e-7;
        let pairs = pairs_with(k1, L, CAM, sweep);
        let got = fit(&pairs, true).unwrap();
        let (k, ks) = (got.k1.unwrap(), got.k1_std.unwrap());
        assert!(
            (k - k1).abs() < 0.01 * k1 && ks > 0.0 && ks < 0.01 * k1,
            "{got:?}"
        );
        assert!((got.alpha_lambda - al).abs() < 0.0005 * al, "{got:?}");
        assert!((got.phi - phi).abs() < 0.02f64.to_radians(), "{got:?}");
        assert!((got.optical_center[0] - o[0]).abs() < 5e-4, "{got:?}");
        assert!((got.optical_center[1] - o[1]).abs() < 5e-4, "{got:?}");
        assert!(
            got.residual_rms_px[0] < 0.1 && got.residual_rms_px[1] < 0.1,
            "{got:?}"
        );
        // Without k1 the same frames leave pixels of residual: the distortion shows.
        let plain = fit(&pairs, false).unwrap();
        assert!(
            plain.k1.is_none() && plain.residual_rms_px[0] > 1.0,
            "{plain:?}"
        );
    }

    #[test]
    fn no_distortion_gives_k1_near_zero_and_the_same_camera() {
        let pairs = pairs_with(0.0, L, CAM, sweep);
        let with = fit(&pairs, true).unwrap();
        let without = fit(&pairs, false).unwrap();
        let (k, ks) = (with.k1.unwrap(), with.k1_std.unwrap());
        assert!(k.abs() < 4.0 * ks && k.abs() < 1e-9, "{with:?}");
        assert!((with.alpha_lambda - without.alpha_lambda).abs() < 1e-4 * without.alpha_lambda);
        assert!((with.phi - without.phi).abs() < 1e-5);
        for i in 0..2 {
            assert!((with.optical_center[i] - without.optical_center[i]).abs() < 1e-5);
            assert!((with.residual_rms_px[i] - without.residual_rms_px[i]).abs() < 1e-3);
        }
        assert_eq!(without.k1_std, None);
    }

    /// Frames all at one distance from the principal point (the base imaged at c, the elbow
    /// held) cannot tell k1 from α_λ: the error names k1.
    #[test]
    fn frames_at_one_radius_do_not_determine_k1() {
        let (al, phi, _, c) = CAM;
        let pairs = pairs_with(0.0, L, (al, phi, [0.0, 0.0], c), |t| {
            [(0.7 * t).sin() * 1.5, 1.3]
        });
        let e = calibrate(
            std::slice::from_ref(&pairs),
            &CameraOptions {
                lengths: L,
                principal_point: c,
                free_l2: false,
                distortion: true,
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("k1"), "{e}");
    }
}
