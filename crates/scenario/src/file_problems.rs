//! Every problem of a file as written, at once, each at its own key.
//!
//! serde stops at the first error. To name every unknown key and every value of the wrong
//! type in one attempt, the file's table is deserialized again and again, the offending key
//! taken out each time (at most [`MAX_PROBLEMS`] rounds). The schema stays the types'
//! (`deny_unknown_fields` and their field types): nothing here lists keys of its own.
//! Each problem is then placed in the text by the spans of toml's own parse, a caret under
//! the key (an unknown one) or the value (a wrong type) — not under its section header —
//! and an unknown key is given its nearest valid names ([`unknown_field`]).
//!
//! ```
//! let e = scenario::Scenario::from_toml("[gains]\nkp = 1.0\n[task]\nqzero = [0.0, 0.0]\n")
//!     .unwrap_err()
//!     .to_string();
//! assert!(e.starts_with("2 problems in the file"), "{e}");
//! assert!(e.contains("line 2, column 1: gains.kp: unknown field `kp`, did you mean `k_p`?"), "{e}");
//! assert!(e.contains("line 4, column 1: task.qzero: unknown field `qzero`"), "{e}");
//! ```

use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};
use toml::{Spanned, Table, Value};

/// Most problems collected from one file (the rest are counted).
pub const MAX_PROBLEMS: usize = 32;
/// How much of a key list a message quotes, bytes (cut after a whole key).
pub const KEY_LIST_BYTES: usize = 240;

/// One problem: the key path it concerns and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Problem {
    /// Table keys from the root to the key at fault.
    pub path: Vec<String>,
    /// What is wrong, without the path.
    pub message: String,
    /// An unknown key (the caret goes under the key; otherwise under its value).
    pub unknown: bool,
}

/// `text` read as `T` (a sweep file), bounded first ([`crate::input::check_text`]); when it
/// fails, every problem of it at once, each at its line.
pub fn from_str<T: DeserializeOwned>(text: &str) -> Result<T, crate::ScenarioError> {
    crate::input::check_text(text)?;
    toml::from_str(text).map_err(|e| {
        let found = text.parse::<Table>().ok().map(|t| problems::<T>(&t));
        match found.and_then(|(p, more)| render(&p, more, Some(text))) {
            Some(message) => crate::ScenarioError::Parse { message },
            None => crate::input::parse_error(e),
        }
    })
}

/// The problems of `user` as the type `T` reads it, in the order serde meets them, and
/// whether there were more than [`MAX_PROBLEMS`]. Empty when `T` reads it, or when the
/// first error names no key that could be taken out (then the caller's own error stands).
pub(crate) fn problems<T: DeserializeOwned>(user: &Table) -> (Vec<Problem>, bool) {
    let mut table = user.clone();
    let mut out: Vec<Problem> = Vec::new();
    // More than are shown, so that the first MAX_PROBLEMS in the file's order are among
    // them (serde meets keys in its own order).
    let collect = 4 * MAX_PROBLEMS;
    loop {
        let Err(e) = T::deserialize(Value::Table(table.clone())) else {
            return (out, false);
        };
        let Some(p) = problem(&e) else {
            return (out, false);
        };
        // A required key taken out for its wrong type is not also missing.
        if p.message.starts_with("missing field") {
            return (out, false);
        }
        if out.len() == collect {
            return (out, true);
        }
        if !remove(&mut table, &p.path) {
            out.push(p);
            return (out, false);
        }
        out.push(p);
    }
}

/// The problem a (span-less) deserialization error names: `path: message` as
/// [`crate::input`] writes it, an unknown field one key deeper than its table.
fn problem(e: &toml::de::Error) -> Option<Problem> {
    let shown = crate::input::path_and_message(e);
    let (path, message) = match shown.split_once(": ") {
        Some((p, m)) if !p.is_empty() && p.bytes().all(is_path_byte) => (p, m),
        _ => ("", shown.as_str()),
    };
    let mut path: Vec<String> = if path.is_empty() {
        Vec::new()
    } else {
        path.split('.').map(str::to_string).collect()
    };
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let (name, tail) = rest.split_once('`')?;
        let keys = backticked(tail);
        path.push(name.to_string());
        return Some(Problem {
            message: unknown_field(name, &keys, &section_name(&path[..path.len() - 1])),
            path,
            unknown: true,
        });
    }
    // A key in an array (`a[0]`) cannot be taken out on its own.
    if path.is_empty() || path.iter().any(|s| s.contains('[')) {
        return None;
    }
    Some(Problem {
        path,
        message: message.to_string(),
        unknown: false,
    })
}

fn is_path_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.' | b'[' | b']')
}

/// `[gains]`, or "the file" at the root.
fn section_name(path: &[String]) -> String {
    if path.is_empty() {
        "the file".to_string()
    } else {
        format!("[{}]", path.join("."))
    }
}

/// The names in backticks of serde's "expected one of `a`, `b`" list.
fn backticked(s: &str) -> Vec<&str> {
    s.split('`').skip(1).step_by(2).collect()
}

/// Takes the key at `path` out of `table`; false when it is not there.
fn remove(table: &mut Table, path: &[String]) -> bool {
    let Some((last, parents)) = path.split_last() else {
        return false;
    };
    let mut t = table;
    for p in parents {
        match t.get_mut(p).and_then(Value::as_table_mut) {
            Some(next) => t = next,
            None => return false,
        }
    }
    t.remove(last).is_some()
}

/// "unknown field `kp`, did you mean `k_p`? (\[gains\] has `k`, `k_p`, …)": the valid keys
/// nearest to `name` (the same spelling but for case, `_` and `-`, or within an edit
/// distance of a third of the key), then the list, cut after a whole key at
/// [`KEY_LIST_BYTES`] with the count of the rest.
pub fn unknown_field(name: &str, keys: &[&str], section: &str) -> String {
    let norm = |s: &str| s.to_ascii_lowercase().replace(['_', '-'], "");
    let mut near: Vec<(usize, &str)> = keys
        .iter()
        .map(|k| {
            let d = if norm(k) == norm(name) {
                0
            } else {
                edit_distance(k, name)
            };
            (d, *k)
        })
        .filter(|(d, k)| *d <= 2.max(k.len() / 3))
        .collect();
    near.sort();
    let mut m = format!("unknown field `{name}`");
    if let Some((_, k)) = near.first() {
        m.push_str(&format!(", did you mean `{k}`?"));
    }
    if !keys.is_empty() {
        m.push_str(&format!(
            " ({section} has {})",
            key_list(keys, KEY_LIST_BYTES)
        ));
    }
    m
}

/// `` `a`, `b`, `c` `` cut after the last whole key within `max` bytes: `` `a`, … (2 more) ``.
pub fn key_list(keys: &[&str], max: usize) -> String {
    let mut out = String::new();
    for (i, k) in keys.iter().enumerate() {
        let item = format!("`{k}`");
        if i > 0 && out.len() + 2 + item.len() > max {
            out.push_str(&format!(", … ({} more)", keys.len() - i));
            return out;
        }
        if i > 0 {
            out.push_str(", ");
        }
        out.push_str(&item);
    }
    out
}

/// Levenshtein distance (the keys are short).
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// The problems as one message: with `text`, each at its line and column with the line
/// quoted and a caret under the key or value (toml's own layout); without (a table built in
/// code, a Python dict), each by its path.
/// With `text`, `None` when no problem can be placed in it (then toml's own spanned error,
/// with its line, says more).
pub(crate) fn render(problems: &[Problem], more: bool, text: Option<&str>) -> Option<String> {
    let doc = text.and_then(|t| DeTable::parse(t).ok().map(|d| (t, d)));
    let mut out = String::new();
    // In the file's order (serde meets keys in its own), those it cannot place last.
    let mut placed: Vec<(Option<std::ops::Range<usize>>, &Problem)> = problems
        .iter()
        .map(|p| {
            let span = doc
                .as_ref()
                .and_then(|(_, d)| locate(d.get_ref(), &p.path, p.unknown));
            (span, p)
        })
        .collect();
    placed.sort_by_key(|(span, _)| span.as_ref().map_or(usize::MAX, |s| s.start));
    if text.is_some() && placed.iter().all(|(span, _)| span.is_none()) {
        return None;
    }
    let more = more || placed.len() > MAX_PROBLEMS;
    placed.truncate(MAX_PROBLEMS);
    let n = placed.len();
    if n > 1 || more {
        let plus = if more { " or more" } else { "" };
        out.push_str(&format!("{n}{plus} problems in the file:\n"));
    }
    for (i, (span, p)) in placed.into_iter().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        let path = p.path.join(".");
        let message = crate::input::clip_lines(&p.message, 2 * KEY_LIST_BYTES);
        match (span, &doc) {
            (Some(span), Some((t, _))) => {
                let (line, col, quoted) = line_of(t, span.start);
                out.push_str(&format!("line {line}, column {col}: {path}: {message}\n"));
                let width = line.to_string().len();
                let quoted = crate::input::excerpt(quoted, crate::input::MESSAGE_EXCERPT_BYTES);
                let width_of = |s: &str| s.chars().count();
                let carets = t
                    .get(span.clone())
                    .map_or(1, width_of)
                    .min(width_of(&quoted).saturating_sub(col - 1))
                    .max(1);
                out.push_str(&format!("{:width$} |\n", ""));
                out.push_str(&format!("{line} | {quoted}\n"));
                out.push_str(&format!(
                    "{:width$} | {}{}",
                    "",
                    " ".repeat(col - 1),
                    "^".repeat(carets)
                ));
            }
            _ => out.push_str(&format!("{path}: {message}")),
        }
    }
    Some(out)
}

/// The span of the key (or its value) at `path` in the parsed document.
fn locate(doc: &DeTable<'_>, path: &[String], key: bool) -> Option<std::ops::Range<usize>> {
    let (last, parents) = path.split_last()?;
    let mut t = doc;
    for p in parents {
        match entry(t, p)?.1.get_ref() {
            DeValue::Table(next) => t = next,
            _ => return None,
        }
    }
    let (k, v) = entry(t, last)?;
    Some(if key { k.span() } else { v.span() })
}

type Entry<'a, 'i> = (
    &'a Spanned<toml::de::DeString<'i>>,
    &'a Spanned<DeValue<'i>>,
);

fn entry<'a, 'i>(t: &'a DeTable<'i>, name: &str) -> Option<Entry<'a, 'i>> {
    t.iter().find(|(k, _)| k.get_ref().as_ref() == name)
}

/// The 1-based line and column (in characters) of byte `at`, and that line's text.
fn line_of(text: &str, at: usize) -> (usize, usize, &str) {
    let at = at.min(text.len());
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let end = text[at..].find('\n').map_or(text.len(), |i| at + i);
    let line = text[..start].matches('\n').count() + 1;
    let col = text[start..at].chars().count() + 1;
    (line, col, text[start..end].trim_end_matches('\r'))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ScenarioFile;

    fn message(text: &str) -> String {
        ScenarioFile::from_toml_with(text, &[])
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn every_unknown_key_is_named_in_file_order_each_with_its_caret() {
        let text = "seed = 1\n[robot]\nl9 = 1.0\n[gains]\n\nkp = 1.0\nk_p = \"x\"\n[gainz]\n";
        let m = message(text);
        assert!(m.starts_with("4 problems in the file:\n"), "{m}");
        // [robot] is read as a table (PhysicalParams plus payload): its key has its own line.
        assert!(
            m.contains("line 3, column 1: robot.l9: unknown field `l9`, did you mean `l1`?"),
            "{m}"
        );
        assert!(m.contains("3 | l9 = 1.0\n  | ^^\n"), "{m}");
        assert!(m.contains("line 6, column 1: gains.kp:"), "{m}");
        assert!(
            m.contains("line 7, column 7: gains.k_p: invalid type"),
            "{m}"
        );
        assert!(m.contains("7 | k_p = \"x\"\n  |       ^^^"), "{m}");
        assert!(
            m.contains("gainz: unknown field `gainz`, did you mean `gains`?"),
            "{m}"
        );
        let at = |k: &str| m.find(k).unwrap();
        assert!(at("robot.l9") < at("gains.kp") && at("gains.kp") < at("gains.k_p:"));
        assert!(at("gains.k_p:") < at("gainz:"));
    }

    #[test]
    fn key_lists_are_cut_after_a_whole_key() {
        let keys: Vec<String> = (0..100).map(|i| format!("key_{i:03}")).collect();
        let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
        let l = key_list(&keys, 40);
        assert_eq!(l, "`key_000`, `key_001`, `key_002`, … (97 more)");
        assert!(
            unknown_field("zzz", &keys[..2], "[x]").ends_with("([x] has `key_000`, `key_001`)")
        );
        // A list of the scenario's sections fits whole.
        let m = message("[gainz]\n");
        assert!(m.contains("`runtime`)"), "{m}");
    }

    #[test]
    fn without_text_each_problem_is_named_by_its_path() {
        let user: Table = "[gains]\nkp = 1.0\n[task]\nq0 = \"x\"\n".parse().unwrap();
        let (p, more) = problems::<ScenarioFile>(&user);
        assert!(!more);
        let m = render(&p, more, None).unwrap();
        assert!(
            m.contains("gains.kp: unknown field `kp`, did you mean `k_p`?"),
            "{m}"
        );
        assert!(m.contains("task.q0: invalid type"), "{m}");
        assert!(!m.contains("line"), "{m}");
    }

    #[test]
    fn a_flood_of_unknown_keys_is_bounded_and_the_first_in_the_file_are_shown() {
        let text: String = (0..100).map(|i| format!("x{i} = 1\n")).collect();
        let m = message(&text);
        assert!(
            m.starts_with("32 or more problems in the file:"),
            "{}",
            &m[..80]
        );
        assert!(m.len() < 64 * 1024);
        let text: String = (0..40).map(|i| format!("x{i} = 1\n")).collect();
        let m = message(&text);
        for line in 1..=32 {
            assert!(
                m.contains(&format!("line {line}, column 1: x{}:", line - 1)),
                "{m}"
            );
        }
    }

    /// A problem inside an array of tables cannot be placed by key path: toml's own error,
    /// with its line, stands (a sweep's `[[vary]]`).
    #[test]
    fn a_problem_inside_an_array_of_tables_keeps_tomls_line() {
        #[derive(Debug, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Vary {
            path: String,
        }
        #[derive(Debug, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Sweep {
            vary: Vec<Vary>,
        }
        let e = from_str::<Sweep>("[[vary]]\npath = \"a\"\n[[vary]]\npath = 5\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 4, column 8"), "{e}");
        // Unicode keys: one caret per character.
        let m = message("[gains]\n\"ключ\" = 1\n");
        assert!(m.contains("\n  | ^^^^^^"), "{m}");
    }
}
