//! The resolved scenario as commented TOML: the default file (`amca scenario`) with the
//! scenario's values set into it, so every comment and unit stays beside its value.
//!
//! What `amca check` prints and `amca run` writes as `scenario.toml`. A value equal to the
//! default keeps the default's text; a changed value is written in shortest round-trip
//! form (`0.1` stays `0.1`), keeping the line's comment; a key the default does not have
//! (`task.target`) is added; a default key the scenario drops (`task.target_offset` when
//! `target` is given) is removed. The text loads back to the same scenario.
//!
//! ```
//! let file = scenario::ScenarioFile::from_toml_with("", &["gains.k_p[0]=8.5".into()]).unwrap();
//! let text = scenario::resolved::to_commented_toml(&file);
//! assert!(text.contains("k_p = [8.5, 7.0]"));
//! assert!(text.contains("alpha = 67567.0               # px/m [paper]"));
//! assert_eq!(scenario::ScenarioFile::from_toml_with(&text, &[]).unwrap(), file);
//! ```

use crate::scenario::{DEFAULT_SCENARIO_TOML, ScenarioFile};
use toml_edit::{DocumentMut, Item, Table, Value};

/// The scenario `file` written into the commented default (see the module docs).
pub fn to_commented_toml(file: &ScenarioFile) -> String {
    let Ok(resolved) = toml::Table::try_from(file) else {
        return toml::to_string(file).unwrap_or_default();
    };
    let Ok(mut doc) = DEFAULT_SCENARIO_TOML.parse::<DocumentMut>() else {
        return toml::to_string(file).unwrap_or_default();
    };
    merge_table(doc.as_table_mut(), &resolved);
    doc.to_string()
}

/// Sets every value of `resolved` into `doc`, keeping decor; removes keys `resolved` lacks.
fn merge_table(doc: &mut Table, resolved: &toml::Table) {
    let stale: Vec<String> = doc
        .iter()
        .filter(|(k, _)| !resolved.contains_key(*k))
        .map(|(k, _)| k.to_string())
        .collect();
    for k in stale {
        doc.remove(&k);
    }
    for (key, value) in resolved {
        match (doc.get_mut(key), value) {
            (Some(Item::Table(t)), toml::Value::Table(r)) => merge_table(t, r),
            (Some(Item::Value(old)), v) => {
                if !same(old, v)
                    && let Some(mut new) = to_edit_value(v)
                {
                    *new.decor_mut() = old.decor().clone();
                    *old = new;
                }
            }
            (None, toml::Value::Table(r)) => {
                let mut t = Table::new();
                merge_table(&mut t, r);
                doc.insert(key, Item::Table(t));
            }
            (_, v) => {
                if let Some(new) = to_edit_value(v) {
                    doc.insert(key, Item::Value(new));
                }
            }
        }
    }
}

/// Whether the default's `old` already says `v` (so its text is kept as written).
fn same(old: &Value, v: &toml::Value) -> bool {
    format!("v = {}", old.to_string().trim())
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .is_some_and(|o| &o == v)
}

/// `v` as a toml_edit value, formatted by the toml crate (shortest round-trip floats).
fn to_edit_value(v: &toml::Value) -> Option<Value> {
    let text = match v {
        toml::Value::Table(_) => return None,
        v => v.to_string(),
    };
    text.parse::<Value>().ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ScenarioFile;

    #[test]
    fn the_default_resolves_to_the_default_text() {
        let file = ScenarioFile::from_toml_with("", &[]).unwrap();
        assert_eq!(to_commented_toml(&file), DEFAULT_SCENARIO_TOML);
    }

    #[test]
    fn changed_values_keep_their_comments_and_load_back() {
        let file = ScenarioFile::from_toml_with(
            "[task]\ntarget = [480.0, 450.0]\n[camera]\nz = 1.1\n",
            &[
                "controller.mode=voltage".into(),
                "noise.pixel_sigma=0.1".into(),
            ],
        )
        .unwrap();
        let text = to_commented_toml(&file);
        assert!(
            text.contains("z = 1.1                       # m [ours]"),
            "{text}"
        );
        assert!(text.contains("mode = \"voltage\""), "{text}");
        assert!(text.contains("pixel_sigma = 0.1"), "{text}");
        assert!(text.contains("target = [480.0, 450.0]"), "{text}");
        assert!(!text.contains("target_offset"), "{text}");
        assert_eq!(ScenarioFile::from_toml_with(&text, &[]).unwrap(), file);
        crate::Scenario::build(&file).unwrap();
    }
}
