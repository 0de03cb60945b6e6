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

/// What the area formula needs of one pixel edge at signed offset `d` from the disc's
/// centre: m = min(|d|, ρ), h(m), c = √(ρ² − m²) and h(c). A row of pixels shares its
/// column edges and a column its row edges, so a frame evaluates the transcendental
/// functions once per edge instead of eight times per edge pixel.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Edge {
    d: f64,
    m: f64,
    h: f64,
    c: f64,
    hc: f64,
}

impl Edge {
    /// The edge at signed offset `d` from the centre of a disc of radius `r`.
    #[inline]
    pub(crate) fn new(d: f64, r: f64) -> Self {
        let m = d.abs().min(r);
        let c = (r * r - m * m).max(0.0).sqrt();
        Self {
            d,
            m,
            h: h(m, r),
            c,
            hc: h(c, r),
        }
    }
}

/// [`quadrant`] from tabulated edges: the same operations on the same values.
#[inline]
fn quadrant_edges(x: &Edge, y: &Edge, r2: f64) -> f64 {
    if x.m * x.m + y.m * y.m <= r2 {
        return x.m * y.m;
    }
    y.m * y.c + x.h - y.hc
}

/// [`signed`] from tabulated edges.
#[inline]
fn signed_edges(x: &Edge, y: &Edge, r2: f64) -> f64 {
    let s = quadrant_edges(x, y, r2);
    if (x.d < 0.0) != (y.d < 0.0) { -s } else { s }
}

/// [`pixel_coverage`] of the pixel between column edges `x0`, `x1` and row edges `y0`, `y1`
/// (made by [`Edge::new`] for the same disc): bit for bit the same value.
#[inline]
pub(crate) fn pixel_coverage_edges(x0: &Edge, x1: &Edge, y0: &Edge, y1: &Edge, r: f64) -> f64 {
    let r2 = r * r;
    let nx = x0.d.max(-x1.d).max(0.0);
    let ny = y0.d.max(-y1.d).max(0.0);
    if nx * nx + ny * ny >= r2 {
        return 0.0;
    }
    let fx = x0.d.abs().max(x1.d.abs());
    let fy = y0.d.abs().max(y1.d.abs());
    if fx * fx + fy * fy <= r2 {
        return 1.0;
    }
    let a = signed_edges(x1, y1, r2) - signed_edges(x0, y1, r2) - signed_edges(x1, y0, r2)
        + signed_edges(x0, y0, r2);
    a.clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 4096, ..ProptestConfig::default() })]
        /// The tabulated form is the direct one, bit for bit (edge pixels included).
        #[test]
        fn tabulated_edges_give_the_same_bits(
            cx in -50.0f64..50.0, cy in -50.0f64..50.0, r in 0.3f64..30.0,
            di in -32i32..32, dj in -32i32..32,
        ) {
            let (i, j) = ((cx.round() as i32 + di) as f64, (cy.round() as i32 + dj) as f64);
            let direct = pixel_coverage(cx, cy, r, i, j);
            let e = |d: f64| Edge::new(d, r);
            let tab = pixel_coverage_edges(
                &e(i - 0.5 - cx), &e(i + 0.5 - cx), &e(j - 0.5 - cy), &e(j + 0.5 - cy), r,
            );
            prop_assert_eq!(direct.to_bits(), tab.to_bits());
        }
    }
}
