//! A numeric CSV table read by header names (`run.csv`, `runs.csv`): columns may be added
//! or reordered without breaking a reader.

use std::collections::HashMap;

/// Bad table text: which line and why.
#[derive(Debug, Clone, PartialEq)]
pub struct TableError {
    /// 1-based line number (0: the whole file).
    pub line: usize,
    /// What is wrong.
    pub reason: String,
}

impl std::fmt::Display for TableError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.line == 0 {
            write!(f, "{}", self.reason)
        } else {
            write!(f, "line {}: {}", self.line, self.reason)
        }
    }
}

impl std::error::Error for TableError {}

/// A CSV file held by column. Numeric cells parse as `f64`; a cell that does not (a
/// name, a status) is kept as text and reads as NaN.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    names: Vec<String>,
    index: HashMap<String, usize>,
    columns: Vec<Vec<f64>>,
    text: Vec<Vec<String>>,
}

impl Table {
    /// Parses `text` (a header line, then rows of the same width; no quoting: the
    /// project's CSVs hold numbers and plain names). Bounded by the input's size.
    pub fn parse(text: &str) -> Result<Self, TableError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, header)) = lines.next() else {
            return Err(TableError {
                line: 0,
                reason: "empty file (no header line)".into(),
            });
        };
        let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
        let mut index = HashMap::with_capacity(names.len());
        for (k, n) in names.iter().enumerate() {
            if index.insert(n.clone(), k).is_some() {
                return Err(TableError {
                    line: 1,
                    reason: format!("column `{n}` appears twice"),
                });
            }
        }
        let rows_hint = text.len() / (names.len() * 4).max(1);
        let mut columns: Vec<Vec<f64>> = names
            .iter()
            .map(|_| Vec::with_capacity(rows_hint))
            .collect();
        let mut texts: Vec<Vec<String>> = vec![Vec::new(); names.len()];
        for (i, line) in lines {
            let mut n = 0;
            for (k, cell) in line.split(',').enumerate() {
                if k >= names.len() {
                    return Err(TableError {
                        line: i + 1,
                        reason: format!("more than the header's {} cells", names.len()),
                    });
                }
                let cell = cell.trim();
                let v = cell.parse::<f64>().unwrap_or(f64::NAN);
                if v.is_nan() && !cell.eq_ignore_ascii_case("nan") {
                    let t = &mut texts[k];
                    t.resize(columns[k].len(), String::new());
                    t.push(cell.to_string());
                }
                columns[k].push(v);
                n = k + 1;
            }
            if n != names.len() {
                return Err(TableError {
                    line: i + 1,
                    reason: format!("{n} cells, the header has {}", names.len()),
                });
            }
        }
        for (t, c) in texts.iter_mut().zip(&columns) {
            if !t.is_empty() {
                t.resize(c.len(), String::new());
            }
        }
        Ok(Self {
            names,
            index,
            columns,
            text: texts,
        })
    }

    /// Column names, in file order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Number of data rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// A column by name.
    pub fn col(&self, name: &str) -> Option<&[f64]> {
        self.index.get(name).map(|&k| self.columns[k].as_slice())
    }

    /// A column by name, or an error naming it.
    pub fn require(&self, name: &str) -> Result<&[f64], TableError> {
        self.col(name).ok_or_else(|| TableError {
            line: 1,
            reason: format!("no column `{name}` in the header"),
        })
    }

    /// The text of a cell that is not a number (empty for numeric cells or unknown columns).
    pub fn text(&self, name: &str, row: usize) -> &str {
        self.index
            .get(name)
            .and_then(|&k| self.text[k].get(row))
            .map_or("", String::as_str)
    }

    /// Whether a column holds any non-numeric text (a name or status column).
    pub fn is_text(&self, name: &str) -> bool {
        self.index
            .get(name)
            .is_some_and(|&k| self.text[k].iter().any(|s| !s.is_empty()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_by_name_in_any_order() {
        let t = Table::parse("b,a,name\n1,2,x\n3,4.5,y\n").unwrap();
        assert_eq!(t.rows(), 2);
        assert_eq!(t.col("a"), Some(&[2.0, 4.5][..]));
        assert_eq!(t.col("b"), Some(&[1.0, 3.0][..]));
        assert!(t.col("c").is_none());
        assert!(t.is_text("name") && !t.is_text("a"));
        assert_eq!(t.text("name", 1), "y");
        assert!(t.require("zz").unwrap_err().to_string().contains("`zz`"));
    }

    #[test]
    fn ragged_rows_and_empty_files_are_errors_with_the_line() {
        let e = Table::parse("a,b\n1,2\n3\n").unwrap_err();
        assert_eq!(e.line, 3);
        let e = Table::parse("a,b\n1,2,3\n").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(Table::parse("").is_err());
        assert!(
            Table::parse("a,a\n1,2\n")
                .unwrap_err()
                .reason
                .contains("twice")
        );
    }
}
