//! Fast shortest round-trip formatting of f64, byte-identical to Rust's `{}` (Display).
//!
//! `run.csv` is written with this instead of `write!(…, "{}", x)`: the digits come from
//! [`zmij`] (Schubfach: the shortest digit string that parses back to the same f64, the
//! closest to it among those), laid out as Display lays them out: no exponent, `1` for
//! 1.0, `0.0000001` for 1e-7, `-0` for −0.0, `NaN`, `inf`, `-inf`. A property test checks
//! the bytes against Display over random bit patterns.
//!
//! ```
//! let mut buf = Vec::new();
//! for x in [1.0, -0.5, 1e-7, 1e21, 0.1 + 0.2, f64::NAN] {
//!     buf.clear();
//!     sim::shortest::push(&mut buf, x);
//!     assert_eq!(std::str::from_utf8(&buf).unwrap(), x.to_string());
//! }
//! ```

/// Appends `x` to `out` exactly as `format!("{x}")` would.
#[inline]
pub fn push(out: &mut Vec<u8>, x: f64) {
    if !x.is_finite() {
        out.extend_from_slice(if x.is_nan() {
            b"NaN"
        } else if x > 0.0 {
            b"inf"
        } else {
            b"-inf"
        });
        return;
    }
    if x.is_sign_negative() {
        out.push(b'-');
    }
    if x == 0.0 {
        out.push(b'0');
        return;
    }
    let mut buf = zmij::Buffer::new();
    let s = buf.format_finite(x.abs()).as_bytes();
    // Fast path, 1e-5 ≤ |x| < 1e15: zmij writes the shortest digits r in fixed notation,
    // `12.34`, `0.001234` or `1234.0`, which is Display's but for the `.0` of an integer.
    // The point's place follows from |x| without scanning: r rounds to |x|, and rounding
    // is monotonic, so r < 10^k exactly when |x| < 10^k (exact in f64 for k ≤ 15).
    let ax = x.abs();
    if (1e-5..1e15).contains(&ax) {
        let dot = if ax < 1.0 {
            1
        } else {
            let mut k = 1;
            while k < POW10.len() && ax >= POW10[k] {
                k += 1;
            }
            k
        };
        if s.get(dot) == Some(&b'.') {
            let frac = s.len() - dot - 1;
            let (body, q) = if frac == 1 && s[dot + 1] == b'0' {
                let int = &s[..dot];
                let zeros = int.iter().rev().take_while(|&&c| c == b'0').count();
                (int, zeros as i32)
            } else {
                (s, -(frac as i32))
            };
            if !maybe_tie(x, q) {
                out.extend_from_slice(body);
                return;
            }
        }
    }
    push_laid_out(out, x, s);
}

/// 10^k, k = 0..15, exact in f64.
const POW10: [f64; 16] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// Whether `x` (≠ 0, finite) could lie exactly halfway between two shortest candidates
/// whose last digit has weight 10^q: zmij rounds such a tie to even, Display up. With
/// x = m·2^e (m odd), x·2 = (2d + 1)·10^q needs e = q − 1; only then does Display itself
/// decide (rare: never for a value with 17 significant digits near 1).
#[inline]
fn maybe_tie(x: f64, q: i32) -> bool {
    let bits = x.abs().to_bits();
    let (m, e) = match bits >> 52 {
        0 => (bits, -1074),
        be => ((bits & ((1 << 52) - 1)) | (1 << 52), be as i32 - 1075),
    };
    e + m.trailing_zeros() as i32 == q - 1
}

/// The general path: re-lays zmij's digits (`d.ddd`, `d.ddde±x`) out as Display does.
#[cold]
fn push_laid_out(out: &mut Vec<u8>, x: f64, s: &[u8]) {
    // s is `digits[.digits][e[+-]exp]`: collect the significant digits and where the
    // decimal point falls (value = 0.d1 d2 … dn × 10^point).
    let (mantissa, exp) = match s.iter().position(|&c| c == b'e') {
        Some(i) => (&s[..i], parse_exp(&s[i + 1..])),
        None => (s, 0),
    };
    let mut digits = [0u8; 32];
    let mut n = 0usize;
    let mut point: i32 = 0;
    let mut seen_point = false;
    let mut leading = true;
    for &c in mantissa {
        if c == b'.' {
            seen_point = true;
            continue;
        }
        if leading && c == b'0' {
            if seen_point {
                point -= 1;
            }
            continue;
        }
        leading = false;
        if n < digits.len() {
            digits[n] = c;
            n += 1;
        }
        if !seen_point {
            point += 1;
        }
    }
    while n > 0 && digits[n - 1] == b'0' {
        n -= 1;
    }
    let point = point + exp;
    let digits = &digits[..n];
    if maybe_tie(x, point - n as i32) {
        use std::io::Write;
        let _ = write!(out, "{}", x.abs());
        return;
    }
    if point <= 0 {
        out.extend_from_slice(b"0.");
        out.resize(out.len() + (-point) as usize, b'0');
        out.extend_from_slice(digits);
    } else if (point as usize) < n {
        let p = point as usize;
        out.extend_from_slice(&digits[..p]);
        out.push(b'.');
        out.extend_from_slice(&digits[p..]);
    } else {
        out.extend_from_slice(digits);
        out.resize(out.len() + point as usize - n, b'0');
    }
}

fn parse_exp(s: &[u8]) -> i32 {
    let (neg, digits) = match s.first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    let v = digits
        .iter()
        .fold(0i32, |acc, &d| acc * 10 + i32::from(d - b'0'));
    if neg { -v } else { v }
}

#[cfg(test)]
mod tests {
    use super::push;
    use proptest::prelude::*;

    fn shown(x: f64) -> String {
        let mut b = Vec::new();
        push(&mut b, x);
        String::from_utf8(b).unwrap()
    }

    #[test]
    fn edge_values_match_display() {
        let mut xs = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.3,
            1e-7,
            1.5e-7,
            1e15,
            1e16,
            1e17,
            1e21,
            1e22,
            123456789012345680.0,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            f64::EPSILON,
            5e-324,
            -5e-324,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.16104000000000002,
            9007199254740993.0,
            2f64.powi(-1074),
            2f64.powi(1023),
        ];
        for p in [1e-5, 1.0, 10.0, 100.0, 1e14, 1e15] {
            let mut v = p;
            for _ in 0..50 {
                xs.push(v);
                v = f64::from_bits(v.to_bits() - 1);
            }
            let mut v = p;
            for _ in 0..50 {
                xs.push(v);
                v = f64::from_bits(v.to_bits() + 1);
            }
        }
        for e in -325..=308 {
            xs.push(10f64.powi(e));
            xs.push(-1.2345678901234567 * 10f64.powi(e));
            xs.push(9.999999999999999 * 10f64.powi(e));
        }
        // Ties between two shortest candidates (zmij rounds them to even, Display up).
        xs.push(f64::from_bits(14055368843317027170)); // −1080200693556268.25 (Display: …268.3)
        for k in 0..2000u64 {
            let big = (1u64 << 52) + k * 7919;
            xs.push(big as f64 / 4.0);
            xs.push(big as f64 / 2.0);
            xs.push(big as f64 * 8.0);
        }
        for x in xs {
            assert_eq!(shown(x), x.to_string(), "{x:e}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(100_000))]
        #[test]
        fn random_bit_patterns_match_display(bits in any::<u64>()) {
            let x = f64::from_bits(bits);
            prop_assert_eq!(shown(x), x.to_string());
        }

        #[test]
        fn simulation_sized_values_match_display(x in -1e4f64..1e4) {
            prop_assert_eq!(shown(x), x.to_string());
        }
    }
}
