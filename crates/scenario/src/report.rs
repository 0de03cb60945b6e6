//! A reporter of invalid values whose TOML paths compose by nesting: a section validates
//! itself under `report.section("gains")` and names its fields relative to itself, so no
//! table of path strings exists anywhere.

use std::fmt::{self, Display};

/// One invalid value: its TOML path and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Issue {
    /// TOML path, e.g. `gains.k_p[0]`.
    pub path: String,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for Issue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.reason)
    }
}

/// Collects [`Issue`]s under a path prefix.
#[derive(Debug)]
pub struct Report<'a> {
    prefix: String,
    issues: &'a mut Vec<Issue>,
}

impl<'a> Report<'a> {
    /// A reporter at the root of a file.
    pub fn root(issues: &'a mut Vec<Issue>) -> Self {
        Self {
            prefix: String::new(),
            issues,
        }
    }

    /// Issues reported so far (in the whole file).
    pub fn count(&self) -> usize {
        self.issues.len()
    }

    /// A reporter for the table `key` inside this one.
    pub fn section(&mut self, key: &str) -> Report<'_> {
        Report {
            prefix: self.join(key),
            issues: self.issues,
        }
    }

    fn join(&self, key: &str) -> String {
        match (self.prefix.is_empty(), key.is_empty()) {
            (true, _) => key.to_string(),
            (false, true) => self.prefix.clone(),
            (false, false) => format!("{}.{key}", self.prefix),
        }
    }

    /// `key` (relative to this section, `""` for the section itself, `k_p[0]` for an
    /// element) is invalid.
    pub fn bad(&mut self, key: &str, reason: impl Display) {
        let path = self.join(key);
        self.issues.push(Issue {
            path,
            reason: reason.to_string(),
        });
    }

    /// Element `i` of the array `key` is invalid.
    pub fn bad_at(&mut self, key: &str, i: usize, reason: impl Display) {
        self.bad(&format!("{key}[{i}]"), reason);
    }

    /// Reports `key` unless `v` is finite and positive.
    pub fn positive(&mut self, key: &str, v: f64) -> bool {
        let ok = v.is_finite() && v > 0.0;
        if !ok {
            self.bad(key, format_args!("{v}: must be positive and finite"));
        }
        ok
    }

    /// Reports `key` unless `v` is finite and not negative.
    pub fn non_negative(&mut self, key: &str, v: f64) -> bool {
        let ok = v.is_finite() && v >= 0.0;
        if !ok {
            self.bad(key, format_args!("{v}: must be finite and non-negative"));
        }
        ok
    }

    /// Reports `key` unless `v` is finite.
    pub fn finite(&mut self, key: &str, v: f64) -> bool {
        let ok = v.is_finite();
        if !ok {
            self.bad(key, format_args!("{v}: must be finite"));
        }
        ok
    }

    /// [`positive`](Self::positive) for each element of the array `key`.
    pub fn positive_each(&mut self, key: &str, v: &[f64]) -> bool {
        let mut ok = true;
        for (i, x) in v.iter().enumerate() {
            if !(x.is_finite() && *x > 0.0) {
                self.bad_at(key, i, format_args!("{x}: must be positive and finite"));
                ok = false;
            }
        }
        ok
    }

    /// [`non_negative`](Self::non_negative) for each element of the array `key`.
    pub fn non_negative_each(&mut self, key: &str, v: &[f64]) -> bool {
        let mut ok = true;
        for (i, x) in v.iter().enumerate() {
            if !(x.is_finite() && *x >= 0.0) {
                self.bad_at(key, i, format_args!("{x}: must be finite and non-negative"));
                ok = false;
            }
        }
        ok
    }

    /// [`finite`](Self::finite) for each element of the array `key`.
    pub fn finite_each(&mut self, key: &str, v: &[f64]) -> bool {
        let mut ok = true;
        for (i, x) in v.iter().enumerate() {
            if !x.is_finite() {
                self.bad_at(key, i, format_args!("{x}: must be finite"));
                ok = false;
            }
        }
        ok
    }

    /// Forwards the `(field, value, reason)` reports of a math crate's `check` (fields
    /// relative to this section).
    pub fn forward(&mut self) -> impl FnMut(&'static str, f64, &'static str) + '_ {
        move |name, value, reason| self.bad(name, format_args!("{value}: {reason}"))
    }
}
