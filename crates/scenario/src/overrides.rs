//! `--set path=value`: override any scenario value by its TOML path.
//!
//! Paths are dotted keys with optional array indices: `gains.k_p[0]=8`,
//! `controller.mode=voltage`, `task.target=[480, 450]`. The value is read as a TOML value
//! and, if that fails, as a string. Overrides apply on top of the file merged over the
//! defaults, so any default value can be indexed. A number given for an array of numbers
//! (`gains.k_p=7`) is set in every element, as sweeps apply a scalar; an unknown key under
//! an index (`gains.kp[0]=8`) is named with the nearest known keys.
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
                    // A scalar into an array of numbers: every element.
                    let width = match current.get(name) {
                        Some(Value::Array(old)) if !old.is_empty() && old.iter().all(is_number) => {
                            Some(old.len())
                        }
                        _ => None,
                    };
                    current.insert(name.to_string(), widen(value, width));
                }
                Some(idx) => {
                    if !current.contains_key(name) {
                        let section = match &segments[..i] {
                            [] => "the file".to_string(),
                            parents => format!("[{}]", parents.join(".")),
                        };
                        return Err(unknown(name, current, &section));
                    }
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

/// A number repeated `width` times for an array path (the one rule for `--set` and sweep
/// axes: a scalar applies to every element); anything else, or no width, as it is.
pub fn widen(v: Value, width: Option<usize>) -> Value {
    match (width, v) {
        (Some(n), v @ (Value::Float(_) | Value::Integer(_))) => Value::Array(vec![v; n]),
        (_, v) => v,
    }
}

fn is_number(v: &Value) -> bool {
    matches!(v, Value::Integer(_) | Value::Float(_))
}

/// "unknown field `kp`, did you mean `k_p`? (… has …)" — the one wording of an unknown key
/// ([`crate::file_problems::unknown_field`]), with the keys of `table` (`section`'s).
fn unknown(name: &str, table: &Table, section: &str) -> String {
    let keys: Vec<&str> = table.keys().map(String::as_str).collect();
    crate::file_problems::unknown_field(name, &keys, section)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn gains() -> Table {
        "[gains]\nk_p = [1.0, 2.0]\nk = 3.0\nname = \"x\"\n"
            .parse::<Table>()
            .unwrap()
    }

    #[test]
    fn a_scalar_is_set_in_every_element_of_an_array_of_numbers() {
        let mut t = gains();
        apply(&mut t, "gains.k_p=7").unwrap();
        assert_eq!(t["gains"]["k_p"], Value::Array(vec![Value::Integer(7); 2]));
        apply(&mut t, "gains.k=5").unwrap();
        assert_eq!(
            t["gains"]["k"],
            Value::Integer(5),
            "a scalar stays a scalar"
        );
        apply(&mut t, "gains.k_p=[8, 9]").unwrap();
        assert_eq!(t["gains"]["k_p"][1], Value::Integer(9));
    }

    #[test]
    fn an_unknown_key_under_an_index_is_named_with_the_nearest_known_one() {
        let mut t = gains();
        let e = apply(&mut t, "gains.kp[0]=8").unwrap_err().to_string();
        assert!(e.contains("unknown field `kp`, did you mean `k_p`?"), "{e}");
        let e = apply(&mut t, "gains.zzzzzz[0]=8").unwrap_err().to_string();
        assert!(
            e.contains("unknown field `zzzzzz` ([gains] has `k`, `k_p`, `name`)"),
            "{e}"
        );
        assert_eq!(crate::file_problems::edit_distance("kitten", "sitting"), 3);
    }
}
