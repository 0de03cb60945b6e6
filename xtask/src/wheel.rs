//! `cargo xtask wheel`: the `amca` Python package (crates/python) as one abi3 wheel in
//! `dist/`, built by maturin (`maturin build --release --out dist -m crates/python/Cargo.toml`).
//!
//! maturin is run as `PY -m maturin`, PY being `--python PATH` or the project-local venv
//! `target/python-venv` that tests/python/run.sh creates. The platform tag: when the
//! `ziglang` package is importable by PY, maturin links with zig against glibc 2.17
//! (`--zig --compatibility manylinux2014`), so the wheel installs on any x86-64 Linux with
//! glibc 2.17 or later, whichever glibc built it; otherwise maturin's default, the lowest
//! manylinux tag the built library's glibc symbols allow (on Debian 12's glibc 2.36:
//! `manylinux_2_35`), which older systems' pip refuses. Zig builds for an explicit target,
//! so cargo keeps that build in `<target dir>/x86_64-unknown-linux-gnu/` and compiles the
//! dependencies there once more, beside the host build of the CLI.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// The platform tag asked of maturin when zig links the wheel.
pub const ZIG_COMPATIBILITY: &str = "manylinux2014";

/// What `cargo xtask wheel` built.
#[derive(Debug)]
pub struct Wheel {
    /// The wheel file (`dist/amca-<version>-<python tag>-<abi tag>-<platform tag>.whl`).
    pub path: PathBuf,
    /// Its tags, `<python>-<abi>-<platform>` (`cp39-abi3-manylinux_2_17_x86_64...`).
    pub tags: String,
    /// Whether zig linked it (see the module docs).
    pub zig: bool,
    /// Size in bytes.
    pub bytes: u64,
    /// Wall-clock seconds of the maturin build.
    pub seconds: f64,
}

/// The Python that runs maturin when `--python` is not given: the venv of tests/python/run.sh.
pub fn default_python(root: &Path) -> PathBuf {
    root.join("target/python-venv/bin/python")
}

/// Builds the wheel into `root/dist` with `python`'s maturin (module docs). Older
/// `dist/amca-*.whl` files are removed first, so that dist holds exactly the one built.
pub fn build(root: &Path, python: &Path) -> Result<Wheel, String> {
    if !python.exists() {
        return Err(format!(
            "no Python at {} to run maturin: `bash tests/python/run.sh` creates the project \
             venv target/python-venv with maturin and ziglang, or name a Python that has \
             maturin with `cargo xtask wheel --python PATH`",
            python.display()
        ));
    }
    let version = Command::new(python)
        .args(["-m", "maturin", "--version"])
        .output()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    if !version.status.success() {
        return Err(format!(
            "maturin is not installed for {py}: `{py} -m pip install maturin ziglang` if it is \
             a venv's (not a system Python), or `bash tests/python/run.sh`, which creates the \
             project venv target/python-venv with both",
            py = python.display()
        ));
    }
    let zig = Command::new(python)
        .args(["-c", "import ziglang"])
        .output()
        .is_ok_and(|o| o.status.success());

    let dist = root.join("dist");
    std::fs::create_dir_all(&dist).map_err(|e| format!("cannot create {}: {e}", dist.display()))?;
    for old in amca_wheels(&dist)? {
        std::fs::remove_file(&old)
            .map_err(|e| format!("cannot remove the old wheel {}: {e}", old.display()))?;
        println!("removed the old wheel {}", old.display());
    }

    let mut cmd = Command::new(python);
    cmd.args(["-m", "maturin", "build", "--release", "--out"])
        .arg(&dist)
        .arg("-m")
        .arg(root.join("crates/python/Cargo.toml"))
        .arg("--interpreter")
        .arg(python)
        .current_dir(root);
    if zig {
        cmd.args(["--zig", "--compatibility", ZIG_COMPATIBILITY]);
        // maturin runs zig as `python3 -m ziglang` from PATH: make that the python given.
        if let Some(bin) = python.parent() {
            let path = std::env::var_os("PATH").unwrap_or_default();
            let joined = std::env::join_paths(
                std::iter::once(bin.to_path_buf()).chain(std::env::split_paths(&path)),
            )
            .map_err(|e| format!("cannot put {} on PATH: {e}", bin.display()))?;
            cmd.env("PATH", joined);
        }
    }
    println!(
        "==> {} ({}){}",
        describe(&cmd),
        String::from_utf8_lossy(&version.stdout).trim(),
        if zig {
            ", linked by zig (ziglang is installed)"
        } else {
            ", the tag this machine's glibc gives (no ziglang for this Python)"
        }
    );
    let start = Instant::now();
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run maturin: {e}"))?;
    let seconds = start.elapsed().as_secs_f64();
    if !status.success() {
        return Err(format!(
            "maturin build failed ({status}); its output is above"
        ));
    }
    let path = match amca_wheels(&dist)?.as_slice() {
        [one] => one.clone(),
        [] => {
            return Err(format!(
                "maturin succeeded but left no amca-*.whl in {}",
                dist.display()
            ));
        }
        many => {
            return Err(format!(
                "{} wheels in {} after the build: {many:?}",
                many.len(),
                dist.display()
            ));
        }
    };
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let tags = wheel_tags(&name).ok_or_else(|| format!("{name} is not a wheel file name"))?;
    let bytes = std::fs::metadata(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?
        .len();
    Ok(Wheel {
        tags: tags.to_string(),
        path,
        zig,
        bytes,
        seconds,
    })
}

/// The `amca-*.whl` files in `dist`, sorted.
fn amca_wheels(dist: &Path) -> Result<Vec<PathBuf>, String> {
    let entries =
        std::fs::read_dir(dist).map_err(|e| format!("cannot read {}: {e}", dist.display()))?;
    let mut found: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("amca-") && n.ends_with(".whl"))
        })
        .collect();
    found.sort();
    Ok(found)
}

/// The tags of a wheel file name (PEP 427: `name-version[-build]-python-abi-platform.whl`):
/// `python-abi-platform`.
pub fn wheel_tags(file_name: &str) -> Option<&str> {
    let stem = file_name.strip_suffix(".whl")?;
    let parts: Vec<&str> = stem.split('-').collect();
    if parts.len() < 5 {
        return None;
    }
    let python_at = parts.len() - 3;
    let offset = parts[..python_at]
        .iter()
        .map(|p| p.len() + 1)
        .sum::<usize>();
    Some(&stem[offset..])
}

/// A command as one shell-like line, for the log.
fn describe(cmd: &Command) -> String {
    std::iter::once(cmd.get_program())
        .chain(cmd.get_args())
        .map(|a| a.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tags_are_the_last_three_fields() {
        assert_eq!(
            wheel_tags("amca-0.1.0-cp39-abi3-manylinux_2_17_x86_64.manylinux2014_x86_64.whl"),
            Some("cp39-abi3-manylinux_2_17_x86_64.manylinux2014_x86_64")
        );
        assert_eq!(
            wheel_tags("amca-0.1.0-1-cp39-abi3-linux_x86_64.whl"),
            Some("cp39-abi3-linux_x86_64")
        );
        assert_eq!(wheel_tags("amca-0.1.0.tar.gz"), None);
        assert_eq!(wheel_tags("amca-cp39-abi3.whl"), None);
    }
}
