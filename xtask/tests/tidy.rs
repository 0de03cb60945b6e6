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

#[test]
fn math_crates_do_no_io_and_stay_independent() {
    // robot-model and camera-model never depend on each other; the math crates never
    // touch files, TOML or the clock (only sim, cli and xtask do).
    for (krate, forbidden) in [
        ("robot-model", &["camera-model", "camera_model"][..]),
        (
            "camera-model",
            &["robot_model::", "robot-model = { workspace = true }"][..],
        ),
    ] {
        let manifest =
            std::fs::read_to_string(root().join("crates").join(krate).join("Cargo.toml")).unwrap();
        let deps = manifest.split("[dev-dependencies]").next().unwrap();
        for f in forbidden {
            assert!(!deps.contains(f), "{krate} depends on {f}");
        }
    }
    for krate in ["robot-model", "camera-model", "trajectory", "amca"] {
        let mut files = Vec::new();
        rust_files(&root().join("crates").join(krate).join("src"), &mut files);
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            for io in ["std::fs", "std::time", "println!", "toml::", "Instant::now"] {
                assert!(!text.contains(io), "{} uses {io}", f.display());
            }
        }
    }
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
