//! `cargo xtask bench`: run the criterion benches briefly, count instructions per
//! controller step with callgrind (when valgrind is installed), print one table.

use std::process::Command;

/// One measured benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// Criterion's benchmark name.
    pub name: String,
    /// Lower bound, median estimate, upper bound of the time per iteration, in ns.
    pub ns: [f64; 3],
}

fn to_ns(value: &str, unit: &str) -> Option<f64> {
    let v: f64 = value.parse().ok()?;
    Some(match unit {
        "ps" => v * 1e-3,
        "ns" => v,
        "µs" | "us" => v * 1e3,
        "ms" => v * 1e6,
        "s" => v * 1e9,
        _ => return None,
    })
}

/// Parses criterion's text output: a `time: [lo mid hi]` line, named on the same line or
/// the line before.
pub fn parse_criterion(output: &str) -> Vec<Measured> {
    let mut out = Vec::new();
    let mut previous = "";
    for line in output.lines() {
        if let Some(pos) = line.find("time:") {
            let name = line[..pos].trim();
            let name = if name.is_empty() {
                previous.trim()
            } else {
                name
            };
            let inside = line[pos..]
                .split_once('[')
                .and_then(|(_, r)| r.split_once(']'))
                .map(|(i, _)| i);
            let toks: Vec<&str> = inside
                .map(|i| i.split_whitespace().collect())
                .unwrap_or_default();
            if toks.len() == 6 {
                let vals: Option<Vec<f64>> = (0..3)
                    .map(|k| to_ns(toks[2 * k], toks[2 * k + 1]))
                    .collect();
                if let Some(v) = vals {
                    out.push(Measured {
                        name: name.to_string(),
                        ns: [v[0], v[1], v[2]],
                    });
                }
            }
        }
        if !line.trim().is_empty() {
            previous = line;
        }
    }
    out
}

fn fmt_ns(ns: f64) -> String {
    if ns >= 1e6 {
        format!("{:.3} ms", ns / 1e6)
    } else if ns >= 1e3 {
        format!("{:.2} µs", ns / 1e3)
    } else {
        format!("{ns:.1} ns")
    }
}

/// Instructions per controller step: callgrind on the `step_loop` example at two step
/// counts, differenced, so start-up costs cancel. None without valgrind.
pub fn callgrind_per_step(root: &std::path::Path) -> Option<f64> {
    let status = Command::new("cargo")
        .args([
            "build",
            "--release",
            "-q",
            "-p",
            "amca",
            "--example",
            "step_loop",
        ])
        .current_dir(root)
        .status()
        .ok()?;
    if !status.success() {
        return None;
    }
    let exe = root.join("target/release/examples/step_loop");
    let count = |n: u32| -> Option<f64> {
        let out = Command::new("valgrind")
            .args(["--tool=callgrind", "--callgrind-out-file=/dev/null"])
            .arg(&exe)
            .arg(n.to_string())
            .output()
            .ok()?;
        let text = String::from_utf8_lossy(&out.stderr);
        text.lines()
            .find_map(|l| l.split("Collected :").nth(1))
            .and_then(|v| v.trim().parse().ok())
    };
    let (a, b) = (count(1_000)?, count(11_000)?);
    Some((b - a) / 10_000.0)
}

/// The machine's CPU model (from /proc/cpuinfo) and core count.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{cpu}, {cores} cores")
}

/// Runs every bench target briefly and returns the table as Markdown.
pub fn run(root: &std::path::Path) -> Result<String, String> {
    let targets = [
        ("robot-model", "dynamics"),
        ("amca", "step"),
        ("scenario", "paper_run"),
    ];
    let mut all = Vec::new();
    for (pkg, bench) in targets {
        println!("running cargo bench -p {pkg} --bench {bench} (brief) …");
        let out = Command::new("cargo")
            .args([
                "bench",
                "-q",
                "-p",
                pkg,
                "--bench",
                bench,
                "--",
                "--warm-up-time",
                "1",
                "--measurement-time",
                "3",
                "--noplot",
            ])
            .current_dir(root)
            .output()
            .map_err(|e| format!("cannot run cargo bench: {e}"))?;
        if !out.status.success() {
            return Err(format!(
                "cargo bench -p {pkg} failed:\n{}",
                String::from_utf8_lossy(&out.stderr)
            ));
        }
        all.extend(parse_criterion(&String::from_utf8_lossy(&out.stdout)));
    }
    let mut t = format!(
        "Machine: {}\n\n| benchmark | median | 95 % interval |\n|---|---|---|\n",
        machine()
    );
    for m in &all {
        t += &format!(
            "| {} | {} | {} – {} |\n",
            m.name,
            fmt_ns(m.ns[1]),
            fmt_ns(m.ns[0]),
            fmt_ns(m.ns[2])
        );
    }
    match callgrind_per_step(root) {
        Some(n) => {
            t += &format!("\nInstructions per controller step (callgrind, torque mode): {n:.0}\n")
        }
        None => t += "\n(valgrind not found: no instruction count)\n",
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_both_criterion_layouts() {
        let text = "camera-model/project   time:   [1.4735 ns 1.5111 ns 1.5540 ns]\n\
                    robot-model/mass_matrix H\n                        time:   [22.659 ns 24.813 ns 27.426 µs]\n\
                    sim/paper run, no recording\n   time:   [4.7711 ms 4.7896 ms 4.8098 ms]\n";
        let m = parse_criterion(text);
        assert_eq!(m.len(), 3);
        assert_eq!(m[0].name, "camera-model/project");
        assert_eq!(m[0].ns, [1.4735, 1.5111, 1.554]);
        assert_eq!(m[1].name, "robot-model/mass_matrix H");
        assert!((m[1].ns[2] - 27_426.0).abs() < 1e-6);
        assert!((m[2].ns[1] - 4.7896e6).abs() < 1e-3);
    }
}
