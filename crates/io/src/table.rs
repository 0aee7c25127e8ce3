//! CSV tables, written with full `f64` precision (RFC 4180 quoting).

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{IoError, Result};
use crate::text::write_text;

/// One cell of a [`CsvTable`].
#[derive(Debug, Clone, PartialEq)]
pub enum CsvCell {
    /// Text, quoted when it holds a comma, a quote or a line break.
    Text(String),
    /// A real number, written with the shortest decimal that reads back to the same bits.
    Real(f64),
    /// An integer.
    Int(i64),
}

/// A table with a header line: what [`write_csv`] writes.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTable {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, each with as many cells as the header.
    pub rows: Vec<Vec<CsvCell>>,
}

fn quote(out: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) || s.starts_with(' ') || s.ends_with(' ') {
        out.push('"');
        out.push_str(&s.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(s);
    }
}

/// Shortest round-trip decimal, positional for ordinary magnitudes and with an exponent
/// otherwise (Rust's `{}` would print 1e-300 with 300 zeros).
pub(crate) fn fmt_real(out: &mut String, v: f64) {
    let a = v.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        let _ = write!(out, "{v}");
    } else {
        let _ = write!(out, "{v:e}");
    }
}

impl CsvTable {
    /// A table with these column names and no rows.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        Self {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// The CSV text (`\n` line ends), `path` naming the file in messages.
    ///
    /// # Errors
    /// [`IoError::InvalidInput`] for a row whose length differs from the header's, or a
    /// non-finite real (NaN and infinities have no portable CSV spelling).
    ///
    /// ```
    /// use rotorvib_io::{CsvCell, CsvTable};
    /// let mut t = CsvTable::new(["omega_rad_s", "output"]);
    /// t.rows.push(vec![CsvCell::Real(0.1), CsvCell::Text("a,b".into())]);
    /// assert_eq!(t.to_csv_string(std::path::Path::new("t.csv")).unwrap(), "omega_rad_s,output\n0.1,\"a,b\"\n");
    /// ```
    pub fn to_csv_string(&self, path: &Path) -> Result<String> {
        let mut out = String::new();
        for (k, h) in self.header.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            quote(&mut out, h);
        }
        out.push('\n');
        for (r, row) in self.rows.iter().enumerate() {
            if row.len() != self.header.len() {
                return Err(IoError::InvalidInput {
                    path: path.to_path_buf(),
                    reason: format!(
                        "row {} has {} cells but the header has {} columns",
                        r + 1,
                        row.len(),
                        self.header.len()
                    ),
                });
            }
            for (k, cell) in row.iter().enumerate() {
                if k > 0 {
                    out.push(',');
                }
                match cell {
                    CsvCell::Text(s) => quote(&mut out, s),
                    CsvCell::Int(i) => {
                        let _ = write!(out, "{i}");
                    }
                    CsvCell::Real(v) => {
                        if !v.is_finite() {
                            return Err(IoError::InvalidInput {
                                path: path.to_path_buf(),
                                reason: format!(
                                    "row {}, column `{}` holds the non-finite value {v}",
                                    r + 1,
                                    self.header[k]
                                ),
                            });
                        }
                        fmt_real(&mut out, *v);
                    }
                }
            }
            out.push('\n');
        }
        Ok(out)
    }
}

/// Writes a CSV table (header line, then one line per row).
///
/// # Errors
/// As [`CsvTable::to_csv_string`], plus [`IoError::Write`].
pub fn write_csv(path: impl AsRef<Path>, table: &CsvTable) -> Result<()> {
    let path = path.as_ref();
    let text = table.to_csv_string(path)?;
    write_text(path, &text)
}
