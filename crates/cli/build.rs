//! The commit `amca --version` prints: `AMCA_VERSION` = "0.1.0 (commit <hex>)".
//!
//! Found, in order: the `AMCA_COMMIT` environment variable (a packager's override); the
//! `.cargo_vcs_info.json` that `cargo package` writes into a crates.io tarball; `git
//! rev-parse HEAD` in a clone or worktree. Without any of them (a tarball without that
//! file, no git): "unknown commit". Cargo reruns this script only when HEAD, the branch it
//! points to, or packed-refs change (the files that exist: a path that does not exist would
//! make every build dirty), so a build with no new commit stays fresh.

use std::path::Path;
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=AMCA_COMMIT");
    let dir = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
    let dir = Path::new(&dir);
    let commit = std::env::var("AMCA_COMMIT")
        .ok()
        .filter(|c| is_hex(c))
        .or_else(|| vcs_info(dir))
        .or_else(|| git_commit(dir));
    let version = env!("CARGO_PKG_VERSION");
    let version = match commit {
        Some(c) => format!("{version} (commit {c})"),
        None => format!("{version} (unknown commit)"),
    };
    println!("cargo:rustc-env=AMCA_VERSION={version}");
}

fn is_hex(s: &str) -> bool {
    (7..=64).contains(&s.len()) && s.bytes().all(|b| b.is_ascii_hexdigit())
}

/// `{"git": {"sha1": "…"}}` of a packaged crate.
fn vcs_info(dir: &Path) -> Option<String> {
    let path = dir.join(".cargo_vcs_info.json");
    let text = std::fs::read_to_string(&path).ok()?;
    println!("cargo:rerun-if-changed={}", path.display());
    let rest = &text[text.find("\"sha1\"")? + 6..];
    let start = rest.find('"')? + 1;
    let sha = &rest[start..start + rest[start..].find('"')?];
    is_hex(sha).then(|| sha.to_string())
}

fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(args)
        .output()
        .ok()?;
    let text = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (out.status.success() && !text.is_empty()).then_some(text)
}

/// HEAD's commit, and the files to watch: HEAD, the branch's loose ref, packed-refs
/// (worktrees keep HEAD in their own git folder and the refs in the common one:
/// `--git-path` resolves both).
fn git_commit(dir: &Path) -> Option<String> {
    let commit = git(dir, &["rev-parse", "HEAD"]).filter(|c| is_hex(c))?;
    let mut watch = vec!["HEAD".to_string(), "packed-refs".to_string()];
    if let Some(branch) = git(dir, &["symbolic-ref", "-q", "HEAD"]) {
        watch.push(branch);
    }
    for name in watch {
        // Relative to `dir` (the `-C`) unless absolute.
        if let Some(path) = git(dir, &["rev-parse", "--git-path", &name]).map(|p| dir.join(p))
            && path.is_file()
        {
            println!("cargo:rerun-if-changed={}", path.display());
        }
    }
    Some(commit)
}
