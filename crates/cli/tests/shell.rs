//! `amca --version` (the commit), `amca completions` and `amca man`: checked with the
//! shells and tools at hand, and without groff.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn amca(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_amca"))
        .args(args)
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-shell-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The commands `amca --help` lists (help excluded), in its order.
fn commands() -> Vec<String> {
    let help = stdout(&amca(&["--help"]));
    let list = help
        .split("Commands:\n")
        .nth(1)
        .expect("--help lists the commands");
    let names: Vec<String> = list
        .lines()
        .take_while(|l| l.starts_with("  "))
        .filter(|l| l.as_bytes().get(2).is_some_and(|b| *b != b' '))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|n| n != "help")
        .collect();
    assert!(names.len() >= 15, "{names:?}");
    for n in ["run", "check", "drive", "completions", "man"] {
        assert!(names.iter().any(|c| c == n), "{n} missing from {names:?}");
    }
    names
}

fn have(tool: &str) -> bool {
    Command::new(tool)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok()
}

#[test]
fn version_names_the_commit_it_was_built_from() {
    let o = amca(&["--version"]);
    assert!(o.status.success());
    let line = stdout(&o);
    let line = line.trim();
    let version = env!("CARGO_PKG_VERSION");
    assert!(line.starts_with(&format!("amca {version} (")), "{line}");
    let head = Command::new("git")
        .args(["-C", env!("CARGO_MANIFEST_DIR"), "rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| stdout(&o).trim().to_string());
    match head {
        // Built in a clone: the commit in full (the build script reruns when HEAD moves).
        Some(head) if std::env::var_os("AMCA_COMMIT").is_none() => {
            assert!(head.bytes().all(|b| b.is_ascii_hexdigit()), "{head}");
            assert_eq!(line, format!("amca {version} (commit {head})"));
        }
        // No git (a tarball): a hex commit from .cargo_vcs_info.json, or none.
        _ => {
            let inner = &line[line.find('(').unwrap() + 1..line.len() - 1];
            assert!(
                inner == "unknown commit"
                    || inner
                        .strip_prefix("commit ")
                        .is_some_and(|c| c.bytes().all(|b| b.is_ascii_hexdigit())),
                "{line}"
            );
        }
    }
}

#[test]
fn completion_scripts_parse_and_name_every_command() {
    let names = commands();
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let o = amca(&["completions", shell]);
        assert!(o.status.success(), "{shell}");
        let script = stdout(&o);
        for n in &names {
            assert!(script.contains(n.as_str()), "{shell}: {n} missing");
        }
        // Syntax-checked by the shell itself where it is installed (bash always is here).
        let check = match shell {
            "bash" | "zsh" => Some(vec!["-n"]),
            "fish" => Some(vec!["--no-execute"]),
            _ => None,
        };
        if let Some(flags) = check
            && (shell == "bash" || have(shell))
        {
            let dir = tmp(&format!("completions-{shell}"));
            let file = dir.join("amca.completion");
            std::fs::write(&file, &script).unwrap();
            let o = Command::new(shell).args(flags).arg(&file).output().unwrap();
            assert!(
                o.status.success(),
                "{shell} rejects the script: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
    }
    let o = amca(&["completions", "tcsh"]);
    assert_eq!(o.status.code(), Some(2), "an unknown shell is bad input");
}

#[test]
fn bash_completion_completes_the_commands() {
    // Load the script into bash and ask it, as the shell would on `amca <TAB>`.
    let script = stdout(&amca(&["completions", "bash"]));
    let dir = tmp("bash-complete");
    let file = dir.join("amca.bash");
    std::fs::write(&file, script).unwrap();
    let probe = format!(
        "source '{}'; COMP_WORDS=(amca ''); COMP_CWORD=1; COMP_LINE='amca '; COMP_POINT=5; _amca amca '' amca; printf '%s\\n' \"${{COMPREPLY[@]}}\"",
        file.display()
    );
    let o = Command::new("bash").args(["-c", &probe]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let offered = stdout(&o);
    for n in commands() {
        assert!(
            offered.lines().any(|l| l == n),
            "{n} not offered: {offered}"
        );
    }
}

#[test]
fn man_pages_have_a_title_and_one_page_per_command() {
    let dir = tmp("man");
    let o = amca(&["man", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let names = commands();
    let top = std::fs::read_to_string(dir.join("amca.1")).unwrap();
    let th = |page: &str| {
        page.lines().find(|l| l.starts_with(".TH ")).map(|l| {
            l.split_whitespace()
                .skip(1)
                .take(2)
                .collect::<Vec<_>>()
                .join(" ")
        })
    };
    assert_eq!(th(&top).as_deref(), Some("amca 1"));
    assert!(top.contains(".SH NAME") && top.contains(".SH SYNOPSIS"));
    assert!(top.contains(env!("CARGO_PKG_VERSION")));
    let subcommands = top
        .split(".SH SUBCOMMANDS")
        .nth(1)
        .expect("a SUBCOMMANDS section");
    for n in &names {
        // roff escapes each hyphen of a name: virtual\-robot
        let roff = n.replace('-', "\\-");
        assert!(
            subcommands.contains(&format!("amca\\-{roff}(1)")),
            "{n} not in amca.1"
        );
        let page = std::fs::read_to_string(dir.join(format!("amca-{n}.1")))
            .unwrap_or_else(|e| panic!("amca-{n}.1: {e}"));
        assert_eq!(th(&page), Some(format!("amca-{n} 1")), "amca-{n}.1");
        assert!(page.contains(".SH SYNOPSIS"), "amca-{n}.1");
        assert!(
            page.contains(&format!("amca {roff}")),
            "amca-{n}.1's synopsis"
        );
    }
    let pages = std::fs::read_dir(&dir).unwrap().count();
    assert_eq!(
        pages,
        names.len() + 1,
        "amca.1 and one page per command, nothing else"
    );
    // Rendered by man itself where it is installed (man -l reads a file).
    if have("man") && have("groff") {
        let o = Command::new("man")
            .arg("-l")
            .arg(dir.join("amca-run.1"))
            .env("MANPAGER", "cat")
            .env("MANWIDTH", "80")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(stdout(&o).contains("SYNOPSIS"));
    }
    // A folder that cannot be made is exit code 4.
    let file = dir.join("amca.1");
    let o = amca(&["man", file.join("sub").to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(4),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
