//! Exact area of a disc inside an axis-aligned pixel (spec 5.1, A(i, j)).
//!
//! With the disc centred at the origin, S(x, y) = ∫₀ˣ∫₀ʸ χ_disc dY dX (signed integrals)
//! is odd in x and in y, and for x, y ≥ 0 equals the area of the disc inside [0, x] × [0, y]:
//!
//! ```text
//! S(x, y) = x y                                     if x² + y² ≤ ρ²  (x, y clamped to ρ)
//!         = y x_c + H(x) − H(x_c),  x_c = √(ρ² − y²)   otherwise
//! H(X)    = ½ (X √(ρ² − X²) + ρ² asin(X/ρ))             (∫ √(ρ² − X²) dX)
//! ```
//!
//! The area inside the rectangle [x0, x1] × [y0, y1] is then
//! S(x1, y1) − S(x0, y1) − S(x1, y0) + S(x0, y0): exact up to rounding (≈ ρ² · 1e-16).

/// ½ (X √(ρ² − X²) + ρ² asin(X/ρ)) for 0 ≤ X ≤ ρ.
#[inline]
fn h(x: f64, r: f64) -> f64 {
    let r2 = r * r;
    0.5 * (x * (r2 - x * x).max(0.0).sqrt() + r2 * libm::asin((x / r).min(1.0)))
}

/// S(x, y) for x, y ≥ 0: the disc's area (radius `r`, centre at the origin) inside [0, x] × [0, y].
#[inline]
fn quadrant(x: f64, y: f64, r: f64) -> f64 {
    let x = x.min(r);
    let y = y.min(r);
    if x * x + y * y <= r * r {
        return x * y;
    }
    let x_c = (r * r - y * y).max(0.0).sqrt();
    y * x_c + h(x, r) - h(x_c, r)
}

/// Signed S(x, y) (odd in each argument).
#[inline]
fn signed(x: f64, y: f64, r: f64) -> f64 {
    let s = quadrant(x.abs(), y.abs(), r);
    if (x < 0.0) != (y < 0.0) { -s } else { s }
}

/// Area of the disc of radius `r` centred at (`cx`, `cy`) inside the rectangle
/// [x0, x1] × [y0, y1] (x0 ≤ x1, y0 ≤ y1). Exact up to rounding.
pub fn disc_rect_area(cx: f64, cy: f64, r: f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    if r <= 0.0 {
        return 0.0;
    }
    let (x0, x1, y0, y1) = (x0 - cx, x1 - cx, y0 - cy, y1 - cy);
    let a = signed(x1, y1, r) - signed(x0, y1, r) - signed(x1, y0, r) + signed(x0, y0, r);
    a.clamp(0.0, (x1 - x0) * (y1 - y0))
}

/// A(i, j): the fraction of pixel (i, j) — the square [i − ½, i + ½] × [j − ½, j + ½] —
/// inside the disc of radius `r` centred at (`cx`, `cy`) (spec 5.1). Pixels entirely
/// inside or outside are decided without transcendental functions.
#[inline]
pub fn pixel_coverage(cx: f64, cy: f64, r: f64, i: f64, j: f64) -> f64 {
    let (x0, x1) = (i - 0.5 - cx, i + 0.5 - cx);
    let (y0, y1) = (j - 0.5 - cy, j + 0.5 - cy);
    let r2 = r * r;
    // nearest and farthest points of the square from the centre
    let nx = x0.max(-x1).max(0.0);
    let ny = y0.max(-y1).max(0.0);
    if nx * nx + ny * ny >= r2 {
        return 0.0;
    }
    let fx = x0.abs().max(x1.abs());
    let fy = y0.abs().max(y1.abs());
    if fx * fx + fy * fy <= r2 {
        return 1.0;
    }
    let a = signed(x1, y1, r) - signed(x0, y1, r) - signed(x1, y0, r) + signed(x0, y0, r);
    a.clamp(0.0, 1.0)
}
