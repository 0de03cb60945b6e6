//! Project automation behind `cargo xtask` (a plain workspace member, P3 of the style
//! guide): `reproduce` reruns the paper's study, redraws its figures and checks its claims;
//! `bench` runs the benchmarks briefly and prints their table; `studies` compares baselines and
//! maps robustness (docs/baselines.md, docs/robustness.md); `test` runs every test suite
//! (Rust, Python, Slurm, browser). Figures are drawn by the `figures` crate, the same code
//! as `amca plot`; `tuning` validates the discrete-time margins and the gain
//! rules (docs/tuning.md); `wheel` builds the Python package's wheel with maturin.

pub mod bench;
pub mod identification;
pub mod reproduce;
pub mod studies;
pub mod suites;
pub mod tuning;
pub mod vision;
pub mod vision_loop;
pub mod wheel;

/// A label of the reports' prose (`ρ_h`, `σ_r`) as a figure's: each `_` followed by one
/// character and then a non-letter is that character set as a subscript (`ρ_{h}`).
///
/// ```
/// assert_eq!(xtask::subscripted("ρ_h (predicted)"), "ρ_{h} (predicted)");
/// assert_eq!(xtask::subscripted("read noise σ_r"), "read noise σ_{r}");
/// assert_eq!(xtask::subscripted("run_ab"), "run_ab");
/// ```
pub fn subscripted(label: &str) -> String {
    let chars: Vec<char> = label.chars().collect();
    let mut out = String::with_capacity(label.len() + 8);
    let mut i = 0;
    while i < chars.len() {
        let single = chars[i] == '_'
            && chars
                .get(i + 1)
                .is_some_and(|c| *c != '{' && !c.is_whitespace())
            && chars.get(i + 2).is_none_or(|c| !c.is_alphanumeric());
        if single {
            out.push_str("_{");
            out.push(chars[i + 1]);
            out.push('}');
            i += 2;
        } else {
            out.push(chars[i]);
            i += 1;
        }
    }
    out
}

/// Draws `fig` (the figures crate renders bytes) and writes `<dir>/<name>.svg` and
/// `<dir>/<name>.png`, each atomically through `records`.
pub fn write_figure(fig: &figures::Figure, dir: &std::path::Path) -> Result<(), String> {
    // The reports' labels are written as prose (`K_p`, `y_d`): set them as subscripts.
    let mut fig = fig.clone();
    for p in &mut fig.panels {
        p.caption = subscripted(&p.caption);
        p.x_label = subscripted(&p.x_label);
        p.y_label = subscripted(&p.y_label);
        for l in &mut p.lines {
            l.label = subscripted(&l.label);
        }
        for h in &mut p.hlines {
            h.1 = subscripted(&h.1);
        }
    }
    for (name, bytes) in figures::render(&fig)?.files() {
        let path = dir.join(name);
        records::write_atomic(&path, bytes)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}
