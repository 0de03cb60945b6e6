//! `--set path=value`: override any scenario value by its TOML path.
//!
//! Paths are dotted keys with optional array indices: `gains.k_p[0]=8`,
//! `controller.mode=voltage`, `task.target=[480, 450]`. The value is read as a TOML value
//! and, if that fails, as a string. Overrides apply on top of the file merged over the
//! defaults, so any default value can be indexed.
//!
//! Paths and values are bounded ([`crate::input`]): at most 64 segments and 1024 bytes
//! of path, 64 KiB of value, 32 levels of nesting.

use crate::error::ScenarioError;
use toml::{Table, Value};

/// Splits `path=value` and applies it to `table` (a scenario in TOML form).
pub fn apply(table: &mut Table, spec: &str) -> Result<(), ScenarioError> {
    let err = |reason: String| ScenarioError::Override {
        spec: crate::input::excerpt(spec, crate::input::MESSAGE_EXCERPT_BYTES).into_owned(),
        reason,
    };
    let (path, raw) = spec
        .split_once('=')
        .ok_or_else(|| err("expected path=value".into()))?;
    crate::input::check_path(path.trim()).map_err(err)?;
    crate::input::check_value(raw.trim()).map_err(err)?;
    let value = parse_value(raw.trim());
    set_path(table, path.trim(), value).map_err(err)
}

/// Reads a TOML literal (`8`, `[1, 2]`, `true`, `"x"`), or a bare word as a string.
pub fn parse_value(raw: &str) -> Value {
    format!("v = {raw}")
        .parse::<Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(raw.to_string()))
}

/// Deep-merges `over` into `base` (tables merge, everything else replaces).
pub fn merge(base: &mut Table, over: Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(Value::Table(b)), Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Sets `value` at dotted `path` with optional `[i]` indices, creating tables as needed.
pub fn set_path(table: &mut Table, path: &str, value: Value) -> Result<(), String> {
    if path.is_empty() {
        return Err("empty path".into());
    }
    crate::input::check_path(path)?;
    let segments: Vec<&str> = path.split('.').collect();
    let mut current = table;
    for (i, seg) in segments.iter().enumerate() {
        let last = i + 1 == segments.len();
        let (name, index) = parse_segment(seg)?;
        if last {
            match index {
                None => {
                    current.insert(name.to_string(), value);
                }
                Some(idx) => {
                    let arr = current
                        .get_mut(name)
                        .and_then(Value::as_array_mut)
                        .ok_or_else(|| format!("`{name}` is not an array"))?;
                    let len = arr.len();
                    let slot = arr.get_mut(idx).ok_or_else(|| {
                        format!("index {idx} is out of range: `{name}` has {len} values")
                    })?;
                    *slot = value;
                }
            }
            return Ok(());
        }
        if index.is_some() {
            return Err(format!("`{seg}`: only the last segment may be indexed"));
        }
        let entry = current
            .entry(name.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        current = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{name}` is not a table"))?;
    }
    Ok(())
}

fn parse_segment(seg: &str) -> Result<(&str, Option<usize>), String> {
    match seg.split_once('[') {
        None if !seg.is_empty() => Ok((seg, None)),
        None => Err("empty key in path".into()),
        Some((name, rest)) => {
            let idx = rest
                .strip_suffix(']')
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| format!("`{seg}`: expected name[index]"))?;
            Ok((name, Some(idx)))
        }
    }
}
