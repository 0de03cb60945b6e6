//! The exact pixel coverage A(i, j) of spec 5.1 against two independent computations:
//! numerical integration along x and supersampling, and its sum against π ρ².

use proptest::prelude::*;
use vision::coverage::{disc_rect_area, pixel_coverage};

/// ∫ over the pixel's x-range of the length of the disc's chord inside the pixel's
/// y-range: composite Simpson with 20 000 intervals on each piece between the chord's ends
/// x = c_x ± ρ, where the integrand has a square-root singularity that the substitution
/// x = end ∓ u² removes (plain Simpson across it is only accurate to ≈ √ρ · step^1.5, ≈ 1e-6
/// at ρ = 15).
fn numeric(cx: f64, cy: f64, r: f64, i: f64, j: f64) -> f64 {
    let (x0, x1, y0, y1) = (i - 0.5, i + 0.5, j - 0.5, j + 0.5);
    let chord = |x: f64| {
        let d = r * r - (x - cx) * (x - cx);
        if d <= 0.0 {
            return 0.0;
        }
        let h = d.sqrt();
        ((cy + h).min(y1) - (cy - h).max(y0)).max(0.0)
    };
    let simpson = |f: &dyn Fn(f64) -> f64, a: f64, b: f64| {
        let n = 20_000;
        let step = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for k in 1..n {
            s += f(a + k as f64 * step) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * step / 3.0
    };
    let (left, right) = (cx - r, cx + r);
    let a = x0.max(left);
    let b = x1.min(right);
    if a >= b {
        return 0.0;
    }
    let mid = 0.5 * (a + b);
    // [a, mid]: singular at a if a is the chord's left end; [mid, b]: at b if it is the right
    let lower = if a == left {
        simpson(&|u: f64| chord(a + u * u) * 2.0 * u, 0.0, (mid - a).sqrt())
    } else {
        simpson(&chord, a, mid)
    };
    let upper = if b == right {
        simpson(&|u: f64| chord(b - u * u) * 2.0 * u, 0.0, (b - mid).sqrt())
    } else {
        simpson(&chord, mid, b)
    };
    lower + upper
}

/// 64 × 64 samples per pixel: error ≤ (perimeter inside the pixel ≤ 4 px) / 64 of a pixel.
fn supersampled(cx: f64, cy: f64, r: f64, i: f64, j: f64) -> f64 {
    let n = 64;
    let mut inside = 0;
    for a in 0..n {
        for b in 0..n {
            let x = i - 0.5 + (a as f64 + 0.5) / n as f64;
            let y = j - 0.5 + (b as f64 + 0.5) / n as f64;
            if (x - cx).powi(2) + (y - cy).powi(2) <= r * r {
                inside += 1;
            }
        }
    }
    f64::from(inside) / f64::from(n * n)
}

proptest! {
    #[test]
    fn coverage_matches_numerical_integration(
        cx in -1.0f64..1.0, cy in -1.0f64..1.0, r in 0.05f64..25.0,
        fi in -1.2f64..1.2, fj in -1.2f64..1.2,
    ) {
        // pixels across the whole disc, most of them on or near its edge
        let (i, j) = ((fi * (r + 1.0)).round(), (fj * (r + 1.0)).round());
        let a = pixel_coverage(cx, cy, r, i, j);
        let n = numeric(cx, cy, r, i, j);
        prop_assert!((a - n).abs() < 1e-8, "A = {a}, numeric = {n}");
        let s = supersampled(cx, cy, r, i, j);
        prop_assert!((a - s).abs() <= 4.0 / 64.0, "A = {a}, supersampled = {s}");
        prop_assert!((0.0..=1.0).contains(&a));
    }

    #[test]
    fn coverage_sums_to_the_disc_area(cx in 0.0f64..1.0, cy in 0.0f64..1.0, r in 0.1f64..40.0) {
        let reach = r.ceil() as i32 + 2;
        let mut sum = 0.0;
        for j in -reach..=reach {
            for i in -reach..=reach {
                sum += pixel_coverage(cx, cy, r, f64::from(i), f64::from(j));
            }
        }
        let area = std::f64::consts::PI * r * r;
        // rounding of the four-corner sums: ≈ ρ² ε per pixel, ≈ 8ρ pixels on the edge
        prop_assert!((sum - area).abs() < 1e-9 * area.max(1.0), "sum {sum}, πρ² {area}");
    }

    #[test]
    fn rectangles_add_up(cx in -3.0f64..3.0, cy in -3.0f64..3.0, r in 0.1f64..6.0,
                         x0 in -8.0f64..8.0, w in 0.0f64..8.0, y0 in -8.0f64..8.0, h in 0.0f64..8.0,
                         t in 0.0f64..1.0) {
        // area is additive: split the rectangle at x0 + t w
        let whole = disc_rect_area(cx, cy, r, x0, x0 + w, y0, y0 + h);
        let xm = x0 + t * w;
        let parts = disc_rect_area(cx, cy, r, x0, xm, y0, y0 + h)
            + disc_rect_area(cx, cy, r, xm, x0 + w, y0, y0 + h);
        prop_assert!((whole - parts).abs() < 1e-11, "{whole} vs {parts}");
    }
}

#[test]
fn whole_pixels_and_empty_pixels() {
    assert_eq!(pixel_coverage(0.0, 0.0, 10.0, 0.0, 0.0), 1.0);
    assert_eq!(pixel_coverage(0.0, 0.0, 10.0, 12.0, 0.0), 0.0);
    // a disc of radius ½ centred in a pixel lies inside it
    let a = pixel_coverage(3.0, 4.0, 0.5, 3.0, 4.0);
    assert!((a - std::f64::consts::PI / 4.0).abs() < 1e-15);
}
