//! Invariants of the tree, checked by `cargo test` (P4 of the style guide).

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let p = entry.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n != "target") {
                rust_files(&p, out);
            }
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

fn all_rust_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for d in ["crates", "xtask", "tests"] {
        rust_files(&root().join(d), &mut files);
    }
    files
}

#[test]
fn every_lib_rs_opens_with_crate_docs() {
    let mut libs = 0;
    for f in all_rust_files() {
        if f.file_name().is_some_and(|n| n == "lib.rs") {
            libs += 1;
            let text = std::fs::read_to_string(&f).unwrap();
            assert!(
                text.starts_with("//!"),
                "{} does not open with //! docs",
                f.display()
            );
        }
    }
    assert!(libs >= 6);
}

#[test]
fn no_should_panic_and_no_stubs() {
    // Tests check for errors, they do not expect panics; nothing is left unimplemented.
    let banned = [
        concat!("#[should", "_panic"),
        concat!("todo", "!("),
        concat!("unimplemented", "!("),
    ];
    for f in all_rust_files() {
        let text = std::fs::read_to_string(&f).unwrap();
        for b in banned {
            assert!(!text.contains(b), "{} contains {b}", f.display());
        }
    }
}

#[test]
fn every_reproduced_figure_has_its_scenario_files() {
    for (_, file) in xtask::reproduce::SCENARIOS {
        assert!(root().join(file).is_file(), "{file} missing");
    }
    assert_eq!(xtask::reproduce::FIGURES.len(), 9);
}

/// The workspace's packages and their normal (non-dev) dependencies, read from
/// `cargo metadata` — structured data, never a spelling of a manifest line.
fn normal_dependencies() -> Vec<(String, Vec<String>)> {
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(root())
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("metadata is JSON");
    v["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .map(|p| {
            let deps = p["dependencies"]
                .as_array()
                .expect("dependencies")
                .iter()
                .filter(|d| d["kind"].is_null()) // null = normal; "dev", "build" otherwise
                .map(|d| d["name"].as_str().unwrap_or_default().to_string())
                .collect();
            (p["name"].as_str().unwrap_or_default().to_string(), deps)
        })
        .collect()
}

#[test]
fn math_crates_do_no_io_and_stay_independent() {
    // robot-model and camera-model never depend on each other; the math crates depend on
    // no I/O, parsing or Python crate; they never touch files, TOML or the clock.
    let packages = normal_dependencies();
    let deps_of = |krate: &str| -> &Vec<String> {
        &packages
            .iter()
            .find(|(n, _)| n == krate)
            .unwrap_or_else(|| panic!("{krate} is not a workspace package"))
            .1
    };
    for (krate, forbidden) in [
        ("robot-model", "camera-model"),
        ("camera-model", "robot-model"),
    ] {
        assert!(
            !deps_of(krate).iter().any(|d| d == forbidden),
            "{krate} depends on {forbidden}"
        );
    }
    for krate in ["robot-model", "camera-model", "trajectory", "amca"] {
        for d in deps_of(krate) {
            assert!(
                [
                    "nalgebra",
                    "libm",
                    "serde",
                    "robot-model",
                    "camera-model",
                    "trajectory"
                ]
                .contains(&d.as_str()),
                "math crate {krate} depends on {d}"
            );
        }
        let mut files = Vec::new();
        rust_files(&root().join("crates").join(krate).join("src"), &mut files);
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            for io in ["std::fs", "std::time", "println!", "toml::", "Instant::now"] {
                assert!(!text.contains(io), "{} uses {io}", f.display());
            }
        }
    }
    // The check can fail: a package that is not in the workspace is caught above, and
    // sim does depend on amca.
    assert!(deps_of("sim").iter().any(|d| d == "amca"));
}

#[test]
fn the_figures_crate_renders_bytes_and_writes_no_file() {
    // Its callers write the SVG/PNG bytes through records (docs/architecture.md, figures).
    let mut files = Vec::new();
    rust_files(&root().join("crates/figures/src"), &mut files);
    assert!(!files.is_empty());
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for io in ["std::fs", "std::path", "File::", "temp_dir"] {
            assert!(!text.contains(io), "{} uses {io}", f.display());
        }
    }
}

#[test]
fn no_glob_re_exports_hide_the_graph() {
    for f in all_rust_files() {
        let text = std::fs::read_to_string(&f).unwrap();
        for (i, line) in text.lines().enumerate() {
            let l = line.trim_start();
            assert!(
                !(l.starts_with("pub use") && l.trim_end().ends_with("::*;")),
                "{}:{}: `{l}` re-exports a glob; name the items",
                f.display(),
                i + 1
            );
        }
    }
}

#[test]
fn the_crate_graph_of_docs_architecture_holds() {
    // docs/architecture.md, "Crate graph": tuning depends on the math crates only (sim and
    // scenario are its dev-dependencies); sim is the loop only (the math crates and vision:
    // no scenario, study, records, TOML or file crate); scenario builds on sim and tuning
    // but not on study or records; records and figures depend on no workspace crate;
    // vision depends on none but records (its io feature).
    let packages = normal_dependencies();
    let all_deps_of = |krate: &str| -> Vec<&str> {
        packages
            .iter()
            .find(|(n, _)| n == krate)
            .unwrap_or_else(|| panic!("{krate} is not a workspace package"))
            .1
            .iter()
            .map(String::as_str)
            .collect()
    };
    for d in ["toml", "toml_edit", "tempfile", "csv", "records", "rayon"] {
        assert!(
            !all_deps_of("sim").contains(&d),
            "sim depends on {d}: docs/architecture.md says the loop knows no files or TOML"
        );
    }
    let workspace: Vec<&str> = packages.iter().map(|(n, _)| n.as_str()).collect();
    let deps_of = |krate: &str| -> Vec<&str> {
        packages
            .iter()
            .find(|(n, _)| n == krate)
            .unwrap_or_else(|| panic!("{krate} is not a workspace package"))
            .1
            .iter()
            .map(String::as_str)
            .filter(|d| workspace.contains(d))
            .collect()
    };
    for (krate, allowed) in [
        (
            "tuning",
            &["robot-model", "camera-model", "trajectory", "amca"][..],
        ),
        ("records", &[][..]),
        (
            "sim",
            &[
                "robot-model",
                "camera-model",
                "trajectory",
                "amca",
                "vision",
            ][..],
        ),
        (
            "scenario",
            &[
                "robot-model",
                "camera-model",
                "trajectory",
                "amca",
                "vision",
                "sim",
                "tuning",
            ][..],
        ),
        ("figures", &[][..]),
        ("vision", &["records"][..]),
        ("identify", &["robot-model"][..]),
        ("mcap-log", &["sim", "records", "robot-model"][..]),
        (
            "urdf-arm",
            &["robot-model", "camera-model", "tuning", "scenario"][..],
        ),
    ] {
        for d in deps_of(krate) {
            assert!(
                allowed.contains(&d),
                "{krate} depends on {d}: docs/architecture.md says only {allowed:?}"
            );
        }
    }
    // The check can fail: study depends on records, scenario on sim, tuning on amca.
    assert!(deps_of("study").contains(&"records"));
    assert!(deps_of("scenario").contains(&"sim"));
    assert!(all_deps_of("scenario").contains(&"toml"));
    assert!(deps_of("tuning").contains(&"amca"));
}

#[test]
fn every_figure_a_doc_links_exists() {
    // The committed studies and report link SVG and PNG figures under docs/figures/.
    for doc in ["reproduction.md", "baselines.md", "robustness.md"] {
        let text = std::fs::read_to_string(root().join("docs").join(doc))
            .unwrap_or_else(|_| panic!("docs/{doc} missing"));
        let mut links = 0;
        for part in text.split("(figures/").skip(1) {
            let name = part.split(')').next().unwrap();
            assert!(
                root().join("docs/figures").join(name).is_file(),
                "docs/{doc} links missing figures/{name}"
            );
            links += 1;
        }
        assert!(links > 0, "docs/{doc} shows no figure");
    }
}

/// The suites find the binaries they build where cargo puts them (tests/target-dir.sh:
/// `cargo metadata`'s target directory), never at a hard-coded target/release: with
/// CARGO_TARGET_DIR set (a shared target folder) that path does not exist (issue #24).
#[test]
fn suites_find_binaries_through_the_target_directory_cargo_reports() {
    for suite in ["python", "slurm", "browser"] {
        let path = root().join(format!("tests/{suite}/run.sh"));
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            !text.contains("target/release/amca"),
            "{}: use $(bash tests/target-dir.sh)/release/amca",
            path.display()
        );
        assert!(text.contains("tests/target-dir.sh"), "{}", path.display());
    }
    let o = std::process::Command::new("bash")
        .arg(root().join("tests/target-dir.sh"))
        .env("CARGO_TARGET_DIR", "/tmp/a-shared-target")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim(),
        "/tmp/a-shared-target"
    );
}
