//! What the identification tests share: the reference arm, its multisine reference, the
//! RK4 step of their simulated plants, a closed-loop log of them, reading a log back and
//! the errors against θ.
#![allow(dead_code)] // each test file uses its own part

use identify::{Columns, Log};
use nalgebra::Vector2;
use robot_model::{
    COULOMB_SIGN_WIDTH, PhysicalParams, Theta, forward_dynamics, regressor, smooth_sign,
};

/// The reference arm's θ.
pub fn theta() -> Theta {
    PhysicalParams::default().base_parameters()
}

/// Five harmonics of `base` Hz on each joint around q = (0.5, 1.3), amplitude `amp` rad
/// (1.2 `amp` on joint 2).
pub fn multisine(t: f64, base: f64, amp: f64) -> [f64; 2] {
    let w = 2.0 * std::f64::consts::PI * base;
    let mut r = [0.5, 1.3];
    for k in 1..=5 {
        let kf = k as f64;
        r[0] += amp / kf * (kf * w * t + 0.3 * kf).sin();
        r[1] += 1.2 * amp / kf * (kf * w * t + 1.1 * kf).cos();
    }
    r
}

/// `substeps` classical RK4 steps of `dt` of q̈ = `f`(q, q̇) (the command held).
pub fn rk4(
    q: &mut Vector2<f64>,
    qd: &mut Vector2<f64>,
    dt: f64,
    substeps: usize,
    f: impl Fn(&Vector2<f64>, &Vector2<f64>) -> Vector2<f64>,
) {
    for _ in 0..substeps {
        let (q0, v0) = (*q, *qd);
        let k1 = (v0, f(&q0, &v0));
        let k2 = (
            v0 + 0.5 * dt * k1.1,
            f(&(q0 + 0.5 * dt * k1.0), &(v0 + 0.5 * dt * k1.1)),
        );
        let k3 = (
            v0 + 0.5 * dt * k2.1,
            f(&(q0 + 0.5 * dt * k2.0), &(v0 + 0.5 * dt * k2.1)),
        );
        let k4 = (v0 + dt * k3.1, f(&(q0 + dt * k3.0), &(v0 + dt * k3.1)));
        *q += dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        *qd += dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
    }
}

/// The logs' sample step, s.
pub const H: f64 = 1e-3;

/// A closed-loop log's CSV (t, q1, q2, u1, u2): the reference arm under a joint PD law on
/// `reference` (volts clamped to ±20, τ = `k_a` V), RK4 with 4 substeps and the command
/// held over each step of [`H`]. `counts`: encoder counts per turn (0: exact angles, and
/// the law's velocity is then the true one; else the encoders' difference over one step, a
/// common, noisy, velocity estimate). `f_c`: Coulomb friction F_c tanh(q̇/ε) in the plant
/// (ε = robot_model::COULOMB_SIGN_WIDTH); `gravity`: the law compensates g(q) =
/// Y(q, 0, 0, 0) θ, so that the arm starts at rest on the reference instead of sagging.
pub fn closed_loop_log(
    seconds: f64,
    counts: u64,
    k_a: [f64; 2],
    f_c: Option<[f64; 2]>,
    gravity: bool,
    reference: impl Fn(f64) -> [f64; 2],
) -> String {
    let th = theta();
    let per_rad = counts as f64 / (2.0 * std::f64::consts::PI);
    let enc = |q: Vector2<f64>| {
        if counts == 0 {
            q
        } else {
            q.map(|v| (v * per_rad).round() / per_rad)
        }
    };
    let (mut q, mut qd) = (Vector2::from(reference(0.0)), Vector2::zeros());
    let mut prev = enc(q);
    let mut s = String::from("t,q1,q2,u1,u2\n");
    let steps = (seconds / H).round() as usize;
    for k in 0..steps {
        let t = k as f64 * H;
        let e = enc(q);
        let v = if counts == 0 { qd } else { (e - prev) / H };
        prev = e;
        let r = Vector2::from(reference(t));
        let pd = Vector2::new(40.0, 25.0).component_mul(&(r - e))
            - Vector2::new(4.0, 2.0).component_mul(&v);
        let u = if gravity {
            let z = Vector2::zeros();
            let g = regressor(&e, &z, &z, &z) * th;
            pd + Vector2::new(g[0] / k_a[0], g[1] / k_a[1])
        } else {
            pd
        }
        .map(|v| v.clamp(-20.0, 20.0));
        s += &format!("{t},{},{},{},{}\n", e[0], e[1], u[0], u[1]);
        let tau = Vector2::new(k_a[0] * u[0], k_a[1] * u[1]);
        match f_c {
            // H q̈ + C q̇ + D q̇ + g + F_c tanh(q̇/ε) = τ.
            Some(f_c) => {
                let f_c = Vector2::from(f_c);
                let f = |q: &Vector2<f64>, qd: &Vector2<f64>| {
                    let friction =
                        f_c.component_mul(&qd.map(|v| smooth_sign(v, COULOMB_SIGN_WIDTH)));
                    forward_dynamics(&th, q, qd, &(tau - friction)).unwrap()
                };
                rk4(&mut q, &mut qd, H / 4.0, 4, f);
            }
            None => {
                let f = |q: &Vector2<f64>, qd: &Vector2<f64>| {
                    forward_dynamics(&th, q, qd, &tau).unwrap()
                };
                rk4(&mut q, &mut qd, H / 4.0, 4, f);
            }
        }
    }
    s
}

/// A log's CSV text, read back as `sim.csv`.
pub fn read(text: &str) -> Log {
    Log::from_csv("sim.csv", text.as_bytes(), &Columns::default()).unwrap()
}

/// Relative errors against the truth.
pub fn errors(got: &[f64], truth: &[f64]) -> Vec<f64> {
    got.iter()
        .zip(truth)
        .map(|(g, t)| (g - t).abs() / t.abs())
        .collect()
}

pub fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}
