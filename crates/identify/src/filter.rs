//! The zero-phase low-pass filter and the differences that give q̇ and q̈ from encoder
//! samples (spec 8): a second-order Butterworth section run forward and backward
//! (`filtfilt`: magnitude |H|², no phase, so q, q̈ and τ filtered alike stay aligned), the
//! ends extended by odd reflection so the edges start near steady state.

/// A second-order Butterworth low-pass biquad at `cutoff` Hz for samples at `rate` Hz
/// (bilinear transform, pre-warped): `[b0, b1, b2, a1, a2]` of
/// y_n = b0 x_n + b1 x_{n−1} + b2 x_{n−2} − a1 y_{n−1} − a2 y_{n−2}.
pub fn butterworth2(cutoff: f64, rate: f64) -> [f64; 5] {
    let k = (std::f64::consts::PI * cutoff / rate).tan();
    let r2 = std::f64::consts::SQRT_2;
    let norm = 1.0 / (1.0 + r2 * k + k * k);
    let b0 = k * k * norm;
    [
        b0,
        2.0 * b0,
        b0,
        2.0 * (k * k - 1.0) * norm,
        (1.0 - r2 * k + k * k) * norm,
    ]
}

/// One causal pass of the biquad over `x` in place, its state started at rest on `x[0]`
/// (the filter's DC gain is 1, so a constant passes unchanged).
fn pass(c: &[f64; 5], x: &mut [f64]) {
    let Some(&x0) = x.first() else { return };
    let (mut x1, mut x2, mut y1, mut y2) = (x0, x0, x0, x0);
    for v in x.iter_mut() {
        let xn = *v;
        let yn = c[0] * xn + c[1] * x1 + c[2] * x2 - c[3] * y1 - c[4] * y2;
        (x2, x1, y2, y1) = (x1, xn, y1, yn);
        *v = yn;
    }
}

/// How many samples each end is extended by (and how many the regression then drops):
/// three time constants of the filter, 3 rate / cutoff rounded up (a rate read from
/// sampled times, 1000.0000001 Hz, counts as 1000), at most n − 1.
pub fn edge(cutoff: f64, rate: f64, n: usize) -> usize {
    ((3.0 * rate / cutoff * (1.0 - 1e-9)).ceil() as usize).min(n.saturating_sub(1))
}

/// `x` low-passed at `cutoff` Hz with zero phase (forward and backward; a Butterworth of
/// order 2 run twice: −6 dB at the cutoff).
pub fn filtfilt(x: &[f64], cutoff: f64, rate: f64) -> Vec<f64> {
    let n = x.len();
    if n < 3 {
        return x.to_vec();
    }
    let c = butterworth2(cutoff, rate);
    let pad = edge(cutoff, rate, n);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    ext.extend((1..=pad).rev().map(|i| 2.0 * x[0] - x[i]));
    ext.extend_from_slice(x);
    ext.extend((1..=pad).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
    pass(&c, &mut ext);
    ext.reverse();
    pass(&c, &mut ext);
    ext.reverse();
    ext[pad..pad + n].to_vec()
}

/// First and second derivatives of samples `x` at step `h` by central differences (one-
/// sided at the two ends, which the regression drops anyway).
pub fn derivatives(x: &[f64], h: f64) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    let mut d1 = vec![0.0; n];
    let mut d2 = vec![0.0; n];
    if n < 3 {
        return (d1, d2);
    }
    for k in 1..n - 1 {
        d1[k] = (x[k + 1] - x[k - 1]) / (2.0 * h);
        d2[k] = (x[k + 1] - 2.0 * x[k] + x[k - 1]) / (h * h);
    }
    d1[0] = (x[1] - x[0]) / h;
    d1[n - 1] = (x[n - 1] - x[n - 2]) / h;
    d2[0] = d2[1];
    d2[n - 1] = d2[n - 2];
    (d1, d2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(f: f64, rate: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| (2.0 * std::f64::consts::PI * f * k as f64 / rate).sin())
            .collect()
    }

    /// The amplitude of `y` over its middle half, against a unit sine.
    fn amplitude(y: &[f64]) -> f64 {
        let n = y.len();
        y[n / 4..3 * n / 4]
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
    }

    #[test]
    fn a_constant_passes_unchanged_and_the_ends_hold_no_transient() {
        let y = filtfilt(&[3.5; 500], 20.0, 1000.0);
        assert!(y.iter().all(|v| (v - 3.5).abs() < 1e-12));
        // A ramp (odd reflection continues it) comes out a ramp, ends included.
        let ramp: Vec<f64> = (0..2000).map(|k| 0.01 * k as f64).collect();
        let y = filtfilt(&ramp, 20.0, 1000.0);
        let worst = y
            .iter()
            .zip(&ramp)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(worst < 1e-6, "{worst}");
    }

    /// Twice a Butterworth of order 2: |H(f)|² = 1 / (1 + Ω⁴) with the bilinear
    /// transform's frequency Ω = tan(π f / f_s) / tan(π f_c / f_s), and no phase: −6 dB at
    /// the cutoff, about 1/17 an octave above.
    #[test]
    fn the_gain_is_the_squared_butterworth_and_the_phase_is_zero() {
        let (rate, fc, n) = (1000.0, 20.0, 20_000);
        let pi = std::f64::consts::PI;
        for f in [1.0, 20.0, 40.0, 80.0] {
            let omega: f64 = (pi * f / rate).tan() / (pi * fc / rate).tan();
            let want = 1.0 / (1.0 + omega.powi(4));
            let x = sine(f, rate, n);
            let y = filtfilt(&x, fc, rate);
            let got = amplitude(&y);
            assert!(
                (got - want).abs() < 0.01 * want,
                "{f} Hz: {got} against {want}"
            );
            // Zero phase: y is x scaled, sample by sample.
            let worst = x[n / 4..3 * n / 4]
                .iter()
                .zip(&y[n / 4..3 * n / 4])
                .fold(0.0f64, |m, (a, b)| m.max((want * a - b).abs()));
            assert!(worst < 0.01, "{f} Hz: {worst}");
        }
    }

    #[test]
    fn differences_of_a_sine_are_its_derivatives() {
        let h = 1e-3;
        let x: Vec<f64> = (0..1000).map(|k| (3.0 * k as f64 * h).sin()).collect();
        let (d1, d2) = derivatives(&x, h);
        for k in 1..999 {
            let t = k as f64 * h;
            assert!((d1[k] - 3.0 * (3.0 * t).cos()).abs() < 1e-5);
            assert!((d2[k] + 9.0 * (3.0 * t).sin()).abs() < 1e-4);
        }
    }
}
