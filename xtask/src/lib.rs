//! Project automation behind `cargo xtask` (a plain workspace member, P3 of the style
//! guide): `reproduce` reruns the paper's study, redraws its figures and checks its claims;
//! `bench` runs the benchmarks briefly and prints their table; `studies` compares baselines and
//! maps robustness (docs/baselines.md, docs/robustness.md); `test` runs every test suite
//! (Rust, Python, Slurm, browser). Figures are drawn by the `figures` crate, the same code
//! as `amca plot`; `tuning` validates the discrete-time margins and the gain
//! rules (docs/tuning.md).

pub mod bench;
pub mod reproduce;
pub mod studies;
pub mod suites;
pub mod tuning;
pub mod vision;
pub mod vision_loop;

/// Draws `fig` (the figures crate renders bytes) and writes `<dir>/<name>.svg` and
/// `<dir>/<name>.png`, each atomically through `records`.
pub fn write_figure(fig: &figures::Figure, dir: &std::path::Path) -> Result<(), String> {
    for (name, bytes) in figures::render(fig)?.files() {
        let path = dir.join(name);
        records::write_atomic(&path, bytes)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}
