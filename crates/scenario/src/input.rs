//! Bounds on every input string, checked before anything is parsed or allocated from it.
//!
//! A scenario or sweep file is at most [`MAX_FILE_BYTES`] (16 MiB) and nests tables and
//! arrays at most [`MAX_NESTING`] deep; a `--set` path has at most [`MAX_PATH_SEGMENTS`]
//! segments and [`MAX_PATH_BYTES`] bytes, its value at most [`MAX_VALUE_BYTES`]. Messages
//! quote input through [`excerpt`], so a 10 MB value is never echoed back in full.
//!
//! ```
//! assert!(scenario::input::check_text("a = [[1]]").is_ok());
//! let deep = format!("a = {}{}", "[".repeat(1000), "]".repeat(1000));
//! assert!(scenario::input::check_text(&deep).is_err());
//! assert_eq!(scenario::input::excerpt(&"x".repeat(100), 4), "xxxx… (100 bytes)");
//! ```

use crate::error::ScenarioError;
use std::borrow::Cow;
use std::io::Read;
use std::path::Path;

/// Largest scenario or sweep file, bytes (16 MiB).
pub const MAX_FILE_BYTES: u64 = 16 << 20;
/// Deepest nesting of tables, inline tables and arrays in a file or value (the scenario
/// format needs 3; the TOML parser itself stops near 80).
pub const MAX_NESTING: usize = 32;
/// Most segments of a `--set` / `vary.path` path (`a.b[0]` has 2).
pub const MAX_PATH_SEGMENTS: usize = 64;
/// Longest `--set` / `vary.path` path, bytes.
pub const MAX_PATH_BYTES: usize = 1024;
/// Longest `--set` value, bytes (64 KiB).
pub const MAX_VALUE_BYTES: usize = 64 << 10;
/// How much of an input string a message quotes, bytes.
pub const MESSAGE_EXCERPT_BYTES: usize = 200;

/// `s` cut to at most `max` bytes (at a character boundary) with `… (N bytes)` appended
/// when it was cut.
pub fn excerpt(s: &str, max: usize) -> Cow<'_, str> {
    if s.len() <= max {
        return Cow::Borrowed(s);
    }
    let mut end = max;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    Cow::Owned(format!("{}… ({} bytes)", &s[..end], s.len()))
}

/// Reads a scenario or sweep file, refusing one above [`MAX_FILE_BYTES`] before reading
/// it, and checks its nesting ([`check_text`]).
pub fn read_file(path: &Path) -> Result<String, ScenarioError> {
    let io = |source| ScenarioError::Io {
        path: path.to_path_buf(),
        source,
    };
    if path.is_dir() {
        // A run folder holds its resolved scenario; say which file was meant.
        let inside = path.join("scenario.toml");
        let hint = if inside.is_file() {
            format!(
                "a directory; the run's resolved scenario is {}",
                inside.display()
            )
        } else {
            "a directory, not a scenario file (TOML)".to_string()
        };
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            hint,
        )));
    }
    let file = std::fs::File::open(path).map_err(io)?;
    let too_big = |n: u64| ScenarioError::Parse {
        message: format!(
            "{}: {n} bytes is more than the {MAX_FILE_BYTES} bytes (16 MiB) a scenario or sweep file may have",
            path.display()
        ),
    };
    if let Ok(meta) = file.metadata()
        && meta.is_file()
        && meta.len() > MAX_FILE_BYTES
    {
        return Err(too_big(meta.len()));
    }
    // Bounded also when the length is unknown (a pipe, /dev/zero).
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(too_big(bytes.len() as u64));
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        ))
    })?;
    check_text(&text)?;
    Ok(text)
}

/// Checks the size and nesting depth of TOML text before it is parsed: at most
/// [`MAX_FILE_BYTES`] bytes and [`MAX_NESTING`] levels of `[`/`{` outside strings and
/// comments, and no key path (`a.b.c = …`, `[a.b.c]`) longer than [`MAX_PATH_SEGMENTS`].
pub fn check_text(text: &str) -> Result<(), ScenarioError> {
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(ScenarioError::Parse {
            message: format!(
                "{} bytes is more than the {MAX_FILE_BYTES} bytes (16 MiB) a scenario may have",
                text.len()
            ),
        });
    }
    check_nesting(text, true).map_err(|message| ScenarioError::Parse { message })
}

/// A parse error whose message quotes at most [`MESSAGE_EXCERPT_BYTES`] of any line; one
/// without a line (from a table, after overrides) names its TOML path first,
/// `robot.l1: invalid type …`, instead of toml's trailing ``in `robot` ``.
pub fn parse_error(e: toml::de::Error) -> ScenarioError {
    let message = if e.span().is_some() {
        e.to_string()
    } else {
        path_and_message(&e)
    };
    ScenarioError::Parse {
        message: clip_lines(message.trim_end(), MESSAGE_EXCERPT_BYTES),
    }
}

/// `path: message` of an error without a span (toml prints ``message\nin `path` ``).
pub(crate) fn path_and_message(e: &toml::de::Error) -> String {
    let shown = e.to_string();
    let path = shown
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix("in `").and_then(|l| l.strip_suffix('`')));
    let message = e.message().trim_end();
    match path {
        Some(p)
            if message.starts_with(&format!("{p}.")) || message.starts_with(&format!("{p}:")) =>
        {
            message.to_string()
        }
        Some(p) => format!("{p}: {message}"),
        None => message.to_string(),
    }
}

/// The message of an error inside the table `section` read as one value (as `[robot]`
/// is): one path, `robot.l1: …`; `extra_keys` are added to an unknown-field list.
pub fn section_error(section: &str, e: &toml::de::Error, extra_keys: &[&str]) -> String {
    let mut message = path_and_message(e);
    if message.starts_with("unknown field") {
        for k in extra_keys {
            message.push_str(&format!(", `{k}`"));
        }
    }
    format!("{section}.{message}")
        .replacen(
            &format!("{section}.unknown"),
            &format!("{section}: unknown"),
            1,
        )
        .replacen(
            &format!("{section}.invalid"),
            &format!("{section}: invalid"),
            1,
        )
}

/// Every line of `message` cut with [`excerpt`] to `max` bytes.
pub fn clip_lines(message: &str, max: usize) -> String {
    let mut out = String::with_capacity(message.len().min(4096));
    for (i, line) in message.lines().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        out.push_str(&excerpt(line, max));
    }
    out
}

/// The nesting scan of [`check_text`]: a small lexer that skips strings and comments.
fn check_nesting(text: &str, starts_with_key: bool) -> Result<(), String> {
    let b = text.as_bytes();
    let mut depth = 0usize;
    // The open brackets (bounded by MAX_NESTING): `,` starts a key only in an inline table.
    let mut open = [0u8; MAX_NESTING + 1];
    let mut line = 1usize;
    // Dots in the key part of the current line (before `=`, or in a `[table]` header).
    let mut dots = 0usize;
    let mut in_key = starts_with_key;
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        match c {
            b'\n' => {
                line += 1;
                if depth == 0 {
                    in_key = true;
                    dots = 0;
                }
            }
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'"' | b'\'' => {
                let triple = b.get(i..i + 3) == Some(&[c, c, c][..]);
                if triple {
                    i += 3;
                    while i < b.len() && b.get(i..i + 3) != Some(&[c, c, c][..]) {
                        if b[i] == b'\n' {
                            line += 1;
                        }
                        if c == b'"' && b[i] == b'\\' {
                            i += 1;
                        }
                        i += 1;
                    }
                    i += 3;
                } else {
                    i += 1;
                    while i < b.len() && b[i] != c && b[i] != b'\n' {
                        if c == b'"' && b[i] == b'\\' {
                            i += 1;
                        }
                        i += 1;
                    }
                    i += 1;
                }
                continue;
            }
            // `[table]` / `[[array]]` headers at the start of a line are keys.
            b'[' | b'{' if !(in_key && depth == 0 && c == b'[') => {
                if depth >= MAX_NESTING {
                    return Err(format!(
                        "line {line}: tables and arrays nested more than {MAX_NESTING} deep"
                    ));
                }
                open[depth] = c;
                depth += 1;
                in_key = c == b'{';
                dots = 0;
            }
            b']' | b'}' => depth = depth.saturating_sub(1),
            b'=' => in_key = false,
            b',' if depth > 0 && open[depth - 1] == b'{' => {
                in_key = true;
                dots = 0;
            }
            b'.' if in_key => {
                dots += 1;
                if dots >= MAX_PATH_SEGMENTS {
                    return Err(format!(
                        "line {line}: a key with more than {MAX_PATH_SEGMENTS} dotted parts"
                    ));
                }
            }
            _ => {}
        }
        i += 1;
    }
    Ok(())
}

/// Checks a `--set` / `vary.path` path: at most [`MAX_PATH_BYTES`] bytes and
/// [`MAX_PATH_SEGMENTS`] segments.
pub fn check_path(path: &str) -> Result<(), String> {
    if path.len() > MAX_PATH_BYTES {
        return Err(format!(
            "the path is {} bytes long; at most {MAX_PATH_BYTES} are accepted",
            path.len()
        ));
    }
    let segments = path.split('.').count();
    if segments > MAX_PATH_SEGMENTS {
        return Err(format!(
            "the path has {segments} segments; at most {MAX_PATH_SEGMENTS} are accepted"
        ));
    }
    Ok(())
}

/// Checks a `--set` value: at most [`MAX_VALUE_BYTES`] bytes and [`MAX_NESTING`] deep.
pub fn check_value(raw: &str) -> Result<(), String> {
    if raw.len() > MAX_VALUE_BYTES {
        return Err(format!(
            "the value is {} bytes long; at most {MAX_VALUE_BYTES} are accepted",
            raw.len()
        ));
    }
    check_nesting(raw, false).map_err(|m| m.replace("line 1: ", ""))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nesting_skips_strings_comments_and_headers() {
        let deep = "[".repeat(40);
        assert!(check_text(&format!("a = \"{deep}\"\n# {deep}\nb = '{deep}'")).is_ok());
        assert!(check_text(&format!("a = \"\"\"\n{deep}\n\"\"\"")).is_ok());
        assert!(check_text("[[a.b]]\nx = [[1, 2], [3]]\n[c]\ny = {z = [1]}").is_ok());
        assert!(check_text(&format!("a = {}", "[".repeat(33))).is_err());
        assert!(check_text(&format!("a = {}", "{b=".repeat(33))).is_err());
        let dotted = "a.".repeat(70) + "a = 1";
        assert!(check_text(&dotted).is_err());
        assert!(check_text(&format!("[{}a]", "a.".repeat(70))).is_err());
        // A dotted value (a float) is not a key.
        assert!(check_text(&format!("a = [{}]", "1.5, ".repeat(100))).is_ok());
    }

    #[test]
    fn excerpt_cuts_at_a_char_boundary() {
        assert_eq!(excerpt("abc", 3), "abc");
        assert_eq!(excerpt("ééé", 3), "é… (6 bytes)");
    }

    #[test]
    fn paths_and_values_are_bounded() {
        assert!(check_path("a.b[0]").is_ok());
        assert!(check_path(&"a.".repeat(64)).is_err());
        assert!(check_path(&"a".repeat(2000)).is_err());
        assert!(check_value(&"1".repeat(70_000)).is_err());
        assert!(check_value("[1, 2]").is_ok());
    }
}
