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
    /// Parses `text`: a header line, then rows of the same width, comma-separated, with
    /// RFC 4180 quoting (a field in double quotes may hold commas, line breaks and doubled
    /// quotes `""`; its text is kept as written, unquoted cells are trimmed). A line
    /// without a quote is split on commas directly. Bounded by the input's size.
    pub fn parse(text: &str) -> Result<Self, TableError> {
        let mut records = Records::new(text);
        let mut cells: Vec<String> = Vec::new();
        let header = loop {
            match records.next() {
                None => {
                    return Err(TableError {
                        line: 0,
                        reason: "empty file (no header line)".into(),
                    });
                }
                Some((_, r, _)) if r.trim().is_empty() => {}
                Some(record) => break record,
            }
        };
        let names: Vec<String> = if header.2 {
            split_quoted(header.1, header.0, &mut cells)?;
            std::mem::take(&mut cells)
        } else {
            header.1.split(',').map(|s| s.trim().to_string()).collect()
        };
        let mut index = HashMap::with_capacity(names.len());
        for (k, n) in names.iter().enumerate() {
            if index.insert(n.clone(), k).is_some() {
                return Err(TableError {
                    line: header.0,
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
        let too_many = |line: usize| TableError {
            line,
            reason: format!("more than the header's {} cells", names.len()),
        };
        for (line, record, quoted) in records {
            if record.trim().is_empty() {
                continue;
            }
            let mut n = 0;
            if quoted {
                split_quoted(record, line, &mut cells)?;
                if cells.len() > names.len() {
                    return Err(too_many(line));
                }
                for (k, cell) in cells.iter().enumerate() {
                    push_cell(&mut columns[k], &mut texts[k], cell);
                }
                n = cells.len();
            } else {
                for (k, cell) in record.split(',').enumerate() {
                    if k >= names.len() {
                        return Err(too_many(line));
                    }
                    push_cell(&mut columns[k], &mut texts[k], cell.trim());
                    n = k + 1;
                }
            }
            if n != names.len() {
                return Err(TableError {
                    line,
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

/// Appends a cell to its column: the number, or NaN and the cell's text.
#[inline]
fn push_cell(column: &mut Vec<f64>, text: &mut Vec<String>, cell: &str) {
    let v = cell.parse::<f64>().unwrap_or(f64::NAN);
    if v.is_nan() && !cell.eq_ignore_ascii_case("nan") {
        text.resize(column.len(), String::new());
        text.push(cell.to_string());
    }
    column.push(v);
}

/// The records of a CSV text with the 1-based line each starts on and whether it holds a
/// quote: its lines (`\n` or `\r\n`), except that a line break inside a quoted field
/// continues the record. A record's quote count is odd exactly while a quoted field is open
/// (RFC 4180: quotes appear only around fields and doubled inside them); an unclosed quote
/// runs to the end.
struct Records<'a> {
    rest: &'a str,
    line: usize,
    /// Whether the text holds a quote at all (else no line is searched for one).
    quotes: bool,
}

impl<'a> Records<'a> {
    fn new(text: &'a str) -> Self {
        Self {
            rest: text,
            line: 0,
            quotes: text.contains('"'),
        }
    }
}

impl<'a> Iterator for Records<'a> {
    type Item = (usize, &'a str, bool);

    fn next(&mut self) -> Option<(usize, &'a str, bool)> {
        if self.rest.is_empty() {
            return None;
        }
        let text = self.rest;
        let first = self.line + 1;
        let mut end = 0;
        let mut open = false;
        let mut quoted = false;
        loop {
            let piece = &text[end..];
            let nl = piece.find('\n');
            let line = &piece[..nl.unwrap_or(piece.len())];
            self.line += 1;
            if self.quotes && line.contains('"') {
                quoted = true;
                open ^= line.bytes().filter(|&b| b == b'"').count() % 2 == 1;
            }
            match nl {
                Some(i) if open => end += i + 1,
                Some(i) => {
                    self.rest = &piece[i + 1..];
                    end += i;
                    break;
                }
                None => {
                    self.rest = "";
                    end = text.len();
                    break;
                }
            }
        }
        let record = &text[..end];
        Some((first, record.strip_suffix('\r').unwrap_or(record), quoted))
    }
}

/// Splits a record holding quotes into `cells` (cleared first): unquoted cells trimmed,
/// quoted ones unquoted (`""` is one quote) and kept as written. Spaces around a quoted
/// field are allowed; anything else beside its quotes, or a quote left open, is an error.
fn split_quoted(record: &str, line: usize, cells: &mut Vec<String>) -> Result<(), TableError> {
    let bad = |reason: &str| TableError {
        line,
        reason: reason.into(),
    };
    cells.clear();
    let mut rest = record;
    loop {
        let field = rest.trim_start_matches([' ', '\t']);
        if let Some(quoted) = field.strip_prefix('"') {
            let mut cell = String::new();
            let mut chunk = quoted;
            let after = loop {
                let Some(q) = chunk.find('"') else {
                    return Err(bad("a quoted field is not closed"));
                };
                cell.push_str(&chunk[..q]);
                if chunk[q + 1..].starts_with('"') {
                    cell.push('"');
                    chunk = &chunk[q + 2..];
                } else {
                    break &chunk[q + 1..];
                }
            };
            cells.push(cell);
            let after = after.trim_start_matches([' ', '\t', '\r']);
            match after.strip_prefix(',') {
                Some(next) => rest = next,
                None if after.is_empty() => return Ok(()),
                None => return Err(bad("text after a quoted field's closing quote")),
            }
        } else {
            let (cell, next) = match field.find(',') {
                Some(c) => (&field[..c], Some(&field[c + 1..])),
                None => (field, None),
            };
            if cell.contains('"') {
                return Err(bad(
                    "a quote inside an unquoted field (quote the whole field)",
                ));
            }
            cells.push(cell.trim().to_string());
            match next {
                Some(next) => rest = next,
                None => return Ok(()),
            }
        }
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

    #[test]
    fn quoted_fields_hold_commas_quotes_and_line_breaks() {
        let t = Table::parse(
            "name,\"k_p, k_d\",note\r\n\
             \"a, b\",1.5,\"say \"\"hi\"\"\"\r\n\
             plain, 2 ,\"two\nlines\"\n\
             \"3\",\"4\", \"\" \n",
        )
        .unwrap();
        assert_eq!(t.names(), ["name", "k_p, k_d", "note"]);
        assert_eq!(t.rows(), 3);
        assert_eq!(t.text("name", 0), "a, b");
        assert_eq!(t.text("note", 0), "say \"hi\"");
        assert_eq!(t.text("name", 1), "plain");
        assert_eq!(t.text("note", 1), "two\nlines");
        let k = t.col("k_p, k_d").unwrap();
        assert_eq!((k[0], k[1], k[2]), (1.5, 2.0, 4.0));
        assert_eq!(t.col("name").unwrap()[2], 3.0);
        assert_eq!(t.text("note", 2), "");
        // Line numbers count the physical lines: the row after a two-line field is line 4.
        let e = Table::parse("a,b\n\"x\ny\",1\n2\n").unwrap_err();
        assert_eq!(e.line, 4);
        let e = Table::parse("a,b\n1,\"open\n").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.reason.contains("not closed"), "{e}");
        let e = Table::parse("a,b\n1,\"x\"y\n").unwrap_err();
        assert!(e.reason.contains("closing quote"), "{e}");
        let e = Table::parse("a,b\n1,x\"y\"\n").unwrap_err();
        assert!(e.reason.contains("unquoted"), "{e}");
        let e = Table::parse("a,b\n\"1\",\"2\",\"3\"\n").unwrap_err();
        assert!(e.reason.contains("more than"), "{e}");
    }

    #[test]
    fn plain_and_quoted_rows_read_alike() {
        let plain = Table::parse("t,y\n0,1.5\n0.001,-2e-3\nnan,x\n").unwrap();
        let quoted =
            Table::parse("\"t\",\"y\"\n\"0\",1.5\n0.001,\"-2e-3\"\n\"nan\",\"x\"\n").unwrap();
        assert_eq!(plain.names(), quoted.names());
        assert_eq!(plain.text("y", 2), quoted.text("y", 2));
        for name in ["t", "y"] {
            let (a, b) = (plain.col(name).unwrap(), quoted.col(name).unwrap());
            assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }
}
