//! CSV tables, written with full `f64` precision (RFC 4180 quoting).

use std::fmt::Write as _;
use std::io::Write as _;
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

/// Shortest round-trip decimal (Ryū), positional for ordinary magnitudes and with an exponent
/// otherwise (`1e-300`, not 300 zeros); whole numbers without a trailing `.0`. The caller checks
/// finiteness.
pub(crate) fn fmt_real(out: &mut String, v: f64) {
    let mut buf = ryu::Buffer::new();
    out.push_str(trim_real(buf.format_finite(v)));
}

/// `v` is finite: a non-finite value has no CSV spelling.
fn finite(v: f64) -> std::io::Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("the non-finite value {v} has no CSV spelling"),
        ))
    }
}

fn trim_real(s: &str) -> &str {
    s.strip_suffix(".0").unwrap_or(s)
}

/// A buffered CSV writer that streams rows to `W` (a file, a pipe), formatting reals as
/// [`CsvCell::Real`] does: for tables too large to hold as a [`CsvTable`] (a frequency response
/// of millions of rows). Each row is assembled in a reused line buffer and written in one call.
///
/// ```
/// use rotorvib_io::CsvWriter;
/// let mut w = CsvWriter::new(Vec::new(), ["omega_rad_s", "output", "re"]).unwrap();
/// w.real(6.25).unwrap();
/// w.text("y1");
/// w.real(-1.5e-12).unwrap();
/// w.end_row().unwrap();
/// assert_eq!(String::from_utf8(w.finish().unwrap()).unwrap(), "omega_rad_s,output,re\n6.25,y1,-1.5e-12\n");
/// ```
#[derive(Debug)]
pub struct CsvWriter<W: std::io::Write> {
    out: std::io::BufWriter<W>,
    line: String,
    cells: usize,
    columns: usize,
}

impl<W: std::io::Write> CsvWriter<W> {
    /// A writer with this header (written at once).
    ///
    /// # Errors
    /// The I/O error of the header.
    pub fn new<S: AsRef<str>>(
        out: W,
        header: impl IntoIterator<Item = S>,
    ) -> std::io::Result<Self> {
        let mut w = CsvWriter {
            out: std::io::BufWriter::with_capacity(1 << 20, out),
            line: String::with_capacity(256),
            cells: 0,
            columns: 0,
        };
        for h in header {
            w.text(h.as_ref());
        }
        w.columns = w.cells;
        w.end_row()?;
        Ok(w)
    }

    fn sep(&mut self) {
        if self.cells > 0 {
            self.line.push(',');
        }
        self.cells += 1;
    }

    /// A text cell (quoted when needed).
    pub fn text(&mut self, s: &str) {
        self.sep();
        quote(&mut self.line, s);
    }

    /// A real cell.
    ///
    /// # Errors
    /// [`std::io::ErrorKind::InvalidData`] for a non-finite value.
    pub fn real(&mut self, v: f64) -> std::io::Result<()> {
        finite(v)?;
        self.sep();
        fmt_real(&mut self.line, v);
        Ok(())
    }

    /// Ends the row.
    ///
    /// # Errors
    /// [`std::io::ErrorKind::InvalidData`] for a row whose length differs from the header's;
    /// the I/O error of the write.
    pub fn end_row(&mut self) -> std::io::Result<()> {
        if self.columns > 0 && self.cells != self.columns {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "a row has {} cells but the header has {} columns",
                    self.cells, self.columns
                ),
            ));
        }
        self.line.push('\n');
        self.out.write_all(self.line.as_bytes())?;
        self.line.clear();
        self.cells = 0;
        Ok(())
    }

    /// An empty block of rows with this writer's columns, to be formatted elsewhere (on another
    /// thread) and then written by [`CsvWriter::append`].
    pub fn block(&self) -> CsvRows {
        CsvRows {
            text: String::new(),
            cells: 0,
            columns: self.columns,
        }
    }

    /// Writes a block of complete rows made by [`CsvWriter::block`].
    ///
    /// # Errors
    /// [`std::io::ErrorKind::InvalidData`] for a block of another table or with an unfinished
    /// row; the I/O error of the write.
    pub fn append(&mut self, block: &CsvRows) -> std::io::Result<()> {
        if block.columns != self.columns || block.cells != 0 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "a block of rows does not match the table or ends in an unfinished row",
            ));
        }
        self.out.write_all(block.text.as_bytes())
    }

    /// Flushes and returns the destination.
    ///
    /// # Errors
    /// The I/O error of the flush.
    pub fn finish(self) -> std::io::Result<W> {
        self.out.into_inner().map_err(|e| e.into_error())
    }
}

/// Rows of a [`CsvWriter`]'s table formatted in memory, cell by cell as the writer does: large
/// tables are formatted in blocks in parallel and written in order.
#[derive(Debug, Clone)]
pub struct CsvRows {
    text: String,
    cells: usize,
    columns: usize,
}

/// One CSV cell in its final spelling, for [`CsvRows::cell`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CsvCellText(String);

impl CsvCellText {
    /// A text cell (quoted when needed).
    pub fn text(s: &str) -> Self {
        let mut t = String::new();
        quote(&mut t, s);
        CsvCellText(t)
    }

    /// A real cell.
    ///
    /// # Errors
    /// [`std::io::ErrorKind::InvalidData`] for a non-finite value.
    pub fn real(v: f64) -> std::io::Result<Self> {
        finite(v)?;
        let mut t = String::new();
        fmt_real(&mut t, v);
        Ok(CsvCellText(t))
    }
}

impl CsvRows {
    fn sep(&mut self) {
        if self.cells > 0 {
            self.text.push(',');
        }
        self.cells += 1;
    }

    /// A text cell (quoted when needed).
    pub fn text(&mut self, s: &str) {
        self.sep();
        quote(&mut self.text, s);
    }

    /// A real cell.
    ///
    /// # Errors
    /// [`std::io::ErrorKind::InvalidData`] for a non-finite value.
    pub fn real(&mut self, v: f64) -> std::io::Result<()> {
        finite(v)?;
        self.sep();
        fmt_real(&mut self.text, v);
        Ok(())
    }

    /// Ends the row.
    ///
    /// # Errors
    /// [`std::io::ErrorKind::InvalidData`] for a row whose length differs from the header's.
    pub fn end_row(&mut self) -> std::io::Result<()> {
        if self.cells != self.columns {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "a row has {} cells but the header has {} columns",
                    self.cells, self.columns
                ),
            ));
        }
        self.text.push('\n');
        self.cells = 0;
        Ok(())
    }

    /// A cell formatted once by [`CsvCellText::text`] or [`CsvCellText::real`] (a frequency or a
    /// channel name repeated on many rows).
    pub fn cell(&mut self, c: &CsvCellText) {
        self.sep();
        self.text.push_str(&c.0);
    }

    /// Empties the block (keeping its memory) for the next rows.
    pub fn clear(&mut self) {
        self.text.clear();
        self.cells = 0;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reals_round_trip_and_read_as_numbers() {
        let mut rng = 0x1234_5678_9abc_def0u64;
        for _ in 0..20_000 {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let v = f64::from_bits(rng);
            if !v.is_finite() {
                continue;
            }
            let mut s = String::new();
            fmt_real(&mut s, v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
        }
        for (v, text) in [
            (1.0, "1"),
            (0.1, "0.1"),
            (-2.5e-300, "-2.5e-300"),
            (0.0, "0"),
        ] {
            let mut s = String::new();
            fmt_real(&mut s, v);
            assert_eq!(s, text);
        }
    }

    #[test]
    fn a_row_of_the_wrong_length_is_refused() {
        let mut w = CsvWriter::new(Vec::new(), ["a", "b"]).unwrap();
        w.text("x");
        assert!(w.end_row().is_err());
    }
}
