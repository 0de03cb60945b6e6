//! `amca view RUN_DIR... [--out FILE]`: one self-contained HTML page (data, script and
//! styles inline; no network) to look at runs in a browser — the arm moving in its plane
//! with the camera's field of view, the camera image, time plots with a cursor, play,
//! pause, speed and scrub, several runs overlaid — or, for a sweep folder (`runs.csv` +
//! `summary.md`), a scatter / heat map of a figure of merit against the varied values.
//!
//! The page's template, script and styles are `assets/view/*`, embedded at build time.
//! Series are decimated for display (`--max-points` per run); run.csv keeps everything.

use crate::Failure;
use crate::rundir::{RunDir, load_all, output_failure};
use figures::Table;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const TEMPLATE: &str = include_str!("../assets/view/page.html");
const SCRIPT: &str = include_str!("../assets/view/viewer.js");
const STYLE: &str = include_str!("../assets/view/viewer.css");

/// Largest page written (the budget for the paper run is 5 MB).
pub const MAX_PAGE_BYTES: usize = 64 << 20;

/// Arguments of `amca view`.
#[derive(clap::Args)]
pub struct ViewArgs {
    /// Run folders (run.csv + summary.json), or one sweep folder (runs.csv + summary.md).
    #[arg(required = true, value_name = "RUN_DIR")]
    dirs: Vec<PathBuf>,
    /// The HTML file to write (default: DIR/view.html for one folder, view.html otherwise).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Samples per run kept for display (evenly spaced; the last is always kept).
    #[arg(long, default_value_t = 2500, value_parser = clap::value_parser!(u32).range(10..=200_000))]
    max_points: u32,
}

/// A number for the page: 7 significant digits, trailing zeros dropped; NaN/inf → null.
fn num(out: &mut String, v: f64) {
    if !v.is_finite() {
        out.push_str("null");
        return;
    }
    if v == 0.0 {
        out.push('0');
        return;
    }
    let mag = v.abs().log10().floor() as i32;
    let decimals = (6 - mag).clamp(0, 12) as usize;
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        &s
    };
    out.push_str(if s == "-0" { "0" } else { s });
}

fn array(out: &mut String, vals: impl IntoIterator<Item = f64>) {
    out.push('[');
    for (k, v) in vals.into_iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        num(out, v);
    }
    out.push(']');
}

fn string(out: &mut String, s: &str) {
    // serde_json escapes quotes, backslashes and control characters.
    out.push_str(&serde_json::Value::String(s.to_string()).to_string());
}

/// Indices kept for display: every `step`-th row and the last.
fn kept(n: usize, max: usize) -> Vec<usize> {
    let step = n.div_ceil(max.max(1)).max(1);
    let mut idx: Vec<usize> = (0..n).step_by(step).collect();
    if n > 0 && idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    idx
}

/// Frame instants: the times at which the received frame (y1, y2) changed, at full
/// resolution; at most `max` of them (then evenly thinned), with whether they were thinned.
fn frame_instants(t: &[f64], y1: &[f64], y2: &[f64], max: usize) -> (Vec<usize>, bool) {
    let mut f = Vec::new();
    for k in 1..t.len().min(y1.len()).min(y2.len()) {
        if y1[k] != y1[k - 1] || y2[k] != y2[k - 1] {
            f.push(k);
        }
    }
    if f.len() > max {
        let step = f.len().div_ceil(max);
        (f.into_iter().step_by(step).collect(), true)
    } else {
        (f, false)
    }
}

const PALETTE: [&str; 8] = [
    "#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#8c5628", "#787878",
];

fn run_json(out: &mut String, r: &RunDir, k: usize, max: usize) -> Result<(), Failure> {
    let tb = &r.table;
    let csv = r.dir.join("run.csv");
    let col = |n: &str| {
        tb.require(n)
            .map_err(|e| Failure::input(format!("{}: {e}", csv.display())))
    };
    let t = col("t")?;
    let idx = kept(t.len(), max);
    let m = &r.meta;
    out.push_str("{\"label\":");
    string(out, &r.label);
    let _ = write!(out, ",\"color\":\"{}\"", PALETTE[k % PALETTE.len()]);
    out.push_str(",\"dir\":");
    string(out, &r.dir.display().to_string());
    out.push_str(",\"meta\":{\"v_max\":");
    num(out, m.v_max);
    out.push_str(",\"l\":");
    array(out, m.lengths);
    out.push_str(",\"al\":");
    num(out, m.alpha_lambda);
    out.push_str(",\"phi\":");
    num(out, m.phi);
    out.push_str(",\"oc\":");
    array(out, m.optical_center);
    out.push_str(",\"pp\":");
    array(out, m.principal_point);
    out.push_str(",\"res\":");
    array(out, m.resolution.map(f64::from));
    out.push_str(",\"frame_rate\":");
    num(out, m.frame_rate);
    out.push_str(",\"target\":");
    array(out, m.target);
    out.push_str(",\"t_f\":");
    num(out, m.t_f);
    out.push_str(",\"duration\":");
    num(out, r.duration());
    out.push_str(",\"r_t\":");
    num(out, m.target_radius);
    let _ = write!(out, ",\"from_file\":{}}}", m.from_file);
    out.push_str(",\"true_theta\":");
    array(out, r.vec("true_theta"));
    out.push_str(",\"status\":");
    string(out, &r.text("status"));
    out.push_str(",\"failure\":");
    string(out, &r.text("failure"));
    verdict_json(out, r.verdict().as_ref());
    parameters_json(out, &r.summary);
    // The series, decimated.
    let y1 = col("y1")?;
    let y2 = col("y2")?;
    let yt1 = tb.col("yt1").unwrap_or(y1);
    let yt2 = tb.col("yt2").unwrap_or(y2);
    let mut named: Vec<(&str, &[f64])> = vec![("t", t)];
    for n in ["q1", "q2"] {
        named.push((n, col(n)?));
    }
    named.push(("y1", y1));
    named.push(("y2", y2));
    named.push(("yt1", yt1));
    named.push(("yt2", yt2));
    for n in ["yd1", "yd2", "e1", "e2", "u1", "u2"] {
        named.push((n, col(n)?));
    }
    out.push_str(",\"s\":{");
    for (j, (n, c)) in named.iter().enumerate() {
        if j > 0 {
            out.push(',');
        }
        let _ = write!(out, "\"{n}\":");
        array(
            out,
            idx.iter().map(|&i| c.get(i).copied().unwrap_or(f64::NAN)),
        );
    }
    out.push_str("},\"th\":[");
    let mut j = 1;
    while let Some(c) = tb.col(&format!("theta{j}")) {
        if j > 1 {
            out.push(',');
        }
        array(out, idx.iter().map(|&i| c[i]));
        j += 1;
    }
    out.push(']');
    let (frames, thinned) = frame_instants(t, y1, y2, 4 * max);
    out.push_str(",\"frames\":{\"t\":");
    array(out, frames.iter().map(|&i| t[i]));
    out.push_str(",\"y1\":");
    array(out, frames.iter().map(|&i| y1[i]));
    out.push_str(",\"y2\":");
    array(out, frames.iter().map(|&i| y2[i]));
    let _ = write!(out, ",\"thinned\":{thinned}}}");
    out.push('}');
    Ok(())
}

/// `"verdict"`: summary.json's task verdict as `sim::Verdict` reads it — pass, the failed
/// criteria, their sentences, the settling time and every check with what it measures, its
/// unit and the direction of its threshold (all from `sim::Criterion`); `null` without one.
fn verdict_json(out: &mut String, v: Option<&sim::Verdict>) {
    let Some(v) = v else {
        out.push_str(",\"verdict\":null");
        return;
    };
    let _ = write!(out, ",\"verdict\":{{\"pass\":{},\"failed\":[", v.pass);
    for (i, c) in v.failed.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        string(out, c.as_str());
    }
    out.push_str("],\"warnings\":[");
    for (i, w) in v.warnings.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        string(out, w);
    }
    out.push_str("],\"settling_time\":");
    num(out, v.settling_time.unwrap_or(f64::NAN));
    out.push_str(",\"checks\":[");
    for (i, c) in v.checks.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        let k = c.criterion;
        out.push_str("{\"criterion\":");
        string(out, k.as_str());
        out.push_str(",\"measures\":");
        string(out, k.measures());
        out.push_str(",\"unit\":");
        string(out, k.unit());
        let _ = write!(out, ",\"at_least\":{},\"holds\":{}", k.at_least(), c.holds);
        out.push_str(",\"measured\":");
        num(out, c.measured);
        out.push_str(",\"threshold\":");
        num(out, c.threshold);
        out.push('}');
    }
    out.push_str("]}");
}

/// `"parameters"`: what each θ̂ column is, from summary.json's `parameters` (column, name,
/// unit, what; every writer of summary.json adds it); `[]` when absent, a field that is
/// not text as `""`.
fn parameters_json(out: &mut String, summary: &serde_json::Value) {
    out.push_str(",\"parameters\":[");
    let list = summary
        .get("parameters")
        .and_then(serde_json::Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or_default();
    for (i, p) in list.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        for (j, key) in ["column", "name", "unit", "what"].into_iter().enumerate() {
            out.push(if j == 0 { '{' } else { ',' });
            let _ = write!(out, "\"{key}\":");
            string(
                out,
                p.get(key).and_then(serde_json::Value::as_str).unwrap_or(""),
            );
        }
        out.push('}');
    }
    out.push(']');
}

/// The page's data for run folders.
pub fn runs_data(runs: &[RunDir], max: usize) -> Result<String, Failure> {
    let mut out = String::from("{\"kind\":\"runs\",\"runs\":[");
    for (k, r) in runs.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        run_json(&mut out, r, k, max)?;
    }
    out.push_str("]}");
    Ok(out)
}

/// Whether a runs.csv column is a result (the run index or a [`study::runs_csv::FIGURES`]
/// entry), not a varied value.
fn is_result(name: &str) -> bool {
    name == "run" || study::runs_csv::FIGURES.iter().any(|f| f.name == name)
}

/// The page's data for a sweep folder.
pub fn sweep_data(dir: &Path) -> Result<String, Failure> {
    let path = dir.join("runs.csv");
    let len = std::fs::metadata(&path)
        .map_err(|e| Failure::input(format!("cannot read {}: {e}", path.display())))?
        .len();
    if len > crate::rundir::MAX_CSV_BYTES {
        return Err(Failure::input(format!("{}: too large", path.display())));
    }
    let text = std::fs::read_to_string(&path)
        .map_err(|e| Failure::input(format!("cannot read {}: {e}", path.display())))?;
    let tb = Table::parse(&text).map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
    let title = std::fs::read_to_string(dir.join("summary.md"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with('#'))
                .map(|l| l.trim_start_matches('#').trim().to_string())
        })
        .unwrap_or_else(|| dir.display().to_string());
    let mut out = String::from("{\"kind\":\"sweep\",\"title\":");
    string(&mut out, &title);
    out.push_str(",\"n\":");
    num(&mut out, tb.rows() as f64);
    out.push_str(",\"varied\":[");
    let varied: Vec<&String> = tb.names().iter().filter(|n| !is_result(n)).collect();
    for (k, n) in varied.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        string(&mut out, n);
    }
    out.push_str("],\"cols\":{");
    for (k, n) in tb.names().iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        string(&mut out, n);
        out.push(':');
        let kind = study::runs_csv::FIGURES
            .iter()
            .find(|f| f.name == n)
            .map(|f| f.kind);
        if kind == Some(study::runs_csv::Kind::Bool) {
            // true / false as 1 / 0, so it can be drawn.
            array(
                &mut out,
                (0..tb.rows()).map(|i| match tb.text(n, i) {
                    "true" => 1.0,
                    "false" => 0.0,
                    _ => f64::NAN,
                }),
            );
        } else if tb.is_text(n) {
            out.push('[');
            for i in 0..tb.rows() {
                if i > 0 {
                    out.push(',');
                }
                string(&mut out, tb.text(n, i));
            }
            out.push(']');
        } else {
            let c = tb.col(n).unwrap_or(&[]);
            array(&mut out, c.iter().copied());
        }
    }
    out.push_str("}}");
    Ok(out)
}

/// Text for an HTML text node or attribute: every character that could start markup or end
/// an attribute escaped.
fn escape_html(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// JSON for a `<script type="application/json">` element: `<`, `>` and `&` (which occur in
/// JSON only inside strings) as `\u003c`, `\u003e`, `\u0026`, so that no string of a run —
/// a folder name, a status, a variant — can end the element (`</script>`), open a comment
/// (`<!--`) or form markup; the JSON parses to the same value.
fn json_for_script(data: &str) -> String {
    let mut out = String::with_capacity(data.len());
    for c in data.chars() {
        match c {
            '<' => out.push_str("\\u003c"),
            '>' => out.push_str("\\u003e"),
            '&' => out.push_str("\\u0026"),
            c => out.push(c),
        }
    }
    out
}

/// The page: the template with the title (HTML-escaped), the styles, the data (JSON inside a
/// `<script type="application/json">`, see [`json_for_script`]) and the script, filled in one
/// pass over the template — text put in is never searched for placeholders again.
pub fn page(title: &str, data: &str) -> String {
    let title = escape_html(title);
    let data = json_for_script(data);
    let fills: [(&str, &str); 4] = [
        ("{{TITLE}}", &title),
        ("/*{{STYLE}}*/", STYLE),
        ("{{DATA}}", &data),
        ("/*{{SCRIPT}}*/", SCRIPT),
    ];
    let mut out = String::with_capacity(TEMPLATE.len() + data.len() + STYLE.len() + SCRIPT.len());
    let mut rest = TEMPLATE;
    while let Some((at, marker, fill)) = fills
        .iter()
        .filter_map(|(m, f)| rest.find(m).map(|at| (at, *m, *f)))
        .min_by_key(|(at, _, _)| *at)
    {
        out.push_str(&rest[..at]);
        out.push_str(fill);
        rest = &rest[at + marker.len()..];
    }
    out.push_str(rest);
    out
}

/// Writes the page.
pub fn view(args: &ViewArgs) -> Result<(), Failure> {
    let sweep = args.dirs.iter().any(|d| d.join("runs.csv").is_file());
    let (title, data) = if sweep {
        let [dir] = args.dirs.as_slice() else {
            return Err(Failure::input(
                "a sweep folder (with runs.csv) is viewed on its own: give one folder",
            ));
        };
        (format!("amca sweep: {}", dir.display()), sweep_data(dir)?)
    } else {
        let runs = load_all(&args.dirs)?;
        let names: Vec<&str> = runs.iter().map(|r| r.label.as_str()).collect();
        (
            format!("amca run: {}", names.join(", ")),
            runs_data(&runs, args.max_points as usize)?,
        )
    };
    let html = page(&title, &data);
    if html.len() > MAX_PAGE_BYTES {
        return Err(Failure::input(format!(
            "the page would be {} bytes; lower --max-points",
            html.len()
        )));
    }
    let out = match (&args.out, args.dirs.as_slice()) {
        (Some(o), _) => o.clone(),
        (None, [one]) => one.join("view.html"),
        (None, _) => PathBuf::from("view.html"),
    };
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| output_failure(format!("cannot create {}: {e}", parent.display())))?;
    }
    records::write_atomic(&out, html.as_bytes())
        .map_err(|e| output_failure(format!("cannot write {}: {e}", out.display())))?;
    say!(
        "wrote {} ({:.2} MB); open it in a browser",
        out.display(),
        html.len() as f64 / 1e6
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_exact_enough() {
        let mut s = String::new();
        for v in [
            0.0,
            1.0,
            -2.5,
            536.123456789,
            1.2345678e-7,
            f64::NAN,
            -0.0000001,
        ] {
            num(&mut s, v);
            s.push(' ');
        }
        assert_eq!(s, "0 1 -2.5 536.1235 0.000000123457 null -0.0000001 ");
        // 7 significant digits for values of order one: q to 1e-6 rad.
        let mut s = String::new();
        num(&mut s, 1.23456789);
        assert_eq!(s, "1.234568");
    }

    #[test]
    fn decimation_keeps_the_ends_and_bounds_the_count() {
        let k = kept(10001, 2500);
        assert_eq!(k.first(), Some(&0));
        assert_eq!(k.last(), Some(&10000));
        assert!(k.len() <= 2501);
        assert!(k.contains(&5000));
        assert_eq!(kept(5, 2500), vec![0, 1, 2, 3, 4]);
    }

    #[test]
    fn frames_are_where_the_received_image_changes() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y1 = [1.0, 1.0, 2.0, 2.0, 3.0];
        let y2 = [0.0; 5];
        assert_eq!(frame_instants(&t, &y1, &y2, 10), (vec![2, 4], false));
    }

    #[test]
    fn no_string_of_a_run_enters_markup_or_a_placeholder() {
        // A folder named after a placeholder and a tag, data with a comment opener: the
        // title is text, the data JSON appears once and holds no `<`.
        let data = "{\"label\":\"<!--<script>\",\"x\":\"{{TITLE}}\"}";
        let html = page("{{DATA}}<img src=x onerror=alert(1)>", data);
        assert!(!html.contains("<img"), "{html}");
        assert!(!html.contains("<!--<script>"));
        assert_eq!(html.matches("\\u003c!--\\u003cscript\\u003e").count(), 1);
        assert!(html.contains("<title>{{DATA}}&lt;img src=x onerror=alert(1)&gt;</title>"));
        // The data is still the same JSON.
        let start = html.find("id=\"amca-data\">").unwrap() + "id=\"amca-data\">".len();
        let end = start + html[start..].find("</script>").unwrap();
        let v: serde_json::Value = serde_json::from_str(&html[start..end]).unwrap();
        assert_eq!(v["label"], "<!--<script>");
        assert_eq!(v["x"], "{{TITLE}}");
    }

    /// A two-row run folder, loaded, with `summary` as its summary.json.
    fn run_with(summary: serde_json::Value) -> RunDir {
        let csv = "t,q1,q2,y1,y2,yd1,yd2,e1,e2,u1,u2,theta1,theta2\n\
                   0,0.1,1.2,500,400,500,400,0,0,0,0,0,0\n\
                   0.001,0.1,1.2,500,400,500,400,0,0,1,-1,0.01,0.02\n";
        RunDir {
            dir: PathBuf::from("some/run"),
            label: "run".into(),
            table: Table::parse(csv).unwrap(),
            summary,
            meta: crate::rundir::Meta {
                from_file: true,
                v_max: 10.0,
                lengths: [0.305, 0.33],
                alpha_lambda: 574.3,
                phi: 0.0,
                optical_center: [0.15, 0.2],
                principal_point: [512.0, 512.0],
                resolution: [1024, 1024],
                frame_rate: 33.0,
                target: [460.0, 480.0],
                t_f: 3.0,
                duration: 0.001,
                target_radius: 0.01,
            },
        }
    }

    fn data_of(r: &RunDir) -> serde_json::Value {
        let Ok(data) = runs_data(std::slice::from_ref(r), 100) else {
            panic!("runs_data failed");
        };
        serde_json::from_str(&data).unwrap()
    }

    #[test]
    fn the_page_gets_the_parameters_and_the_verdict_of_summary_json() {
        // A verdict as `amca run` writes it (the reached criterion failed), and what each
        // θ̂ column is.
        let verdict = sim::Verdict {
            pass: false,
            failed: vec![sim::Criterion::Reached],
            warnings: vec![
                "target not reached: the final distance to y_f is 5.000 px (tolerance 1 px)".into(),
            ],
            checks: vec![
                sim::Check {
                    criterion: sim::Criterion::Reached,
                    measured: 5.0,
                    threshold: 1.0,
                    holds: false,
                },
                sim::Check {
                    criterion: sim::Criterion::Finished,
                    measured: 0.001,
                    threshold: 0.001,
                    holds: true,
                },
            ],
            settling_time: None,
            criteria: sim::VerdictCriteria::default(),
        };
        let summary = serde_json::json!({
            "status": "ok",
            "verdict": verdict,
            "parameters": [
                {"column": "theta1", "name": "θ1", "unit": "kg·m²", "what": "m1 lc1² + …"},
                {"column": "theta2", "name": "<b>θ2</b>", "unit": 7, "what": "m2 l1 lc2"},
            ],
        });
        let v = data_of(&run_with(summary));
        let run = &v["runs"][0];
        let p = &run["parameters"];
        assert_eq!(p.as_array().unwrap().len(), 2);
        assert_eq!(p[0]["column"], "theta1");
        assert_eq!(p[0]["name"], "θ1");
        assert_eq!(p[0]["unit"], "kg·m²");
        assert_eq!(p[1]["name"], "<b>θ2</b>");
        assert_eq!(p[1]["unit"], "", "a unit that is not text");
        let vd = &run["verdict"];
        assert_eq!(vd["pass"], false);
        assert_eq!(vd["failed"], serde_json::json!(["reached"]));
        assert_eq!(vd["warnings"][0], verdict.warnings[0].as_str());
        assert!(vd["settling_time"].is_null());
        let c = &vd["checks"];
        assert_eq!(c.as_array().unwrap().len(), 2);
        // What each check measures, its unit and its direction come from sim::Criterion.
        assert_eq!(c[0]["criterion"], "reached");
        assert_eq!(c[0]["measures"], sim::Criterion::Reached.measures());
        assert_eq!(c[0]["unit"], "px");
        assert_eq!(c[0]["at_least"], false);
        assert_eq!(c[0]["holds"], false);
        assert_eq!(c[0]["measured"], 5.0);
        assert_eq!(c[0]["threshold"], 1.0);
        assert_eq!(c[1]["criterion"], "finished");
        assert_eq!(c[1]["at_least"], true);
        assert_eq!(c[1]["holds"], true);
        // θ̂ columns as run.csv has them.
        assert_eq!(run["th"].as_array().unwrap().len(), 2);
    }

    #[test]
    fn a_summary_without_verdict_or_parameters_gives_null_and_none() {
        let v = data_of(&run_with(serde_json::json!({"status": "ok"})));
        assert!(v["runs"][0]["verdict"].is_null());
        assert_eq!(v["runs"][0]["parameters"], serde_json::json!([]));
        // A verdict of another layout is not a verdict.
        let v = data_of(&run_with(serde_json::json!({"verdict": "pass"})));
        assert!(v["runs"][0]["verdict"].is_null());
    }

    #[test]
    fn the_page_is_self_contained_and_its_data_cannot_close_the_script() {
        let html = page("a <b>", "{\"label\":\"</script><x>\"}");
        assert!(html.contains("a &lt;b&gt;"));
        assert!(!html.contains("</script><x>"));
        assert!(!html.contains("http://") && !html.contains("https://"));
        assert!(!html.contains("{{"));
    }
}
