//! The ASCII (fixed-width Fortran fields) OP4 reader.

use super::*;

// ----- ASCII -----

pub(super) struct AsciiReader<'a> {
    pub(super) path: &'a Path,
    pub(super) lines: Vec<&'a str>,
    /// 0-based index of the next line to read.
    pub(super) next: usize,
    pub(super) name: Option<String>,
}

/// A Fortran `E`/`D` field: `1.5E+00`, `1.5D+00`, and `1.5-100` (the form Fortran writes when a
/// three-digit exponent leaves no room for the `E`).
pub(crate) fn parse_fortran_real(field: &str) -> std::result::Result<f64, ParseErrorKind> {
    let t = field.trim();
    let bad = || ParseErrorKind::NotANumber {
        field: t.to_string(),
        what: "real number",
    };
    if t.is_empty() {
        return Err(bad());
    }
    let mut s = t.replace(['D', 'd'], "E");
    let v = match s.parse::<f64>() {
        Ok(v) => v,
        Err(_) => {
            let pos = s
                .char_indices()
                .skip(1)
                .find(|&(k, c)| {
                    (c == '+' || c == '-') && !matches!(s.as_bytes()[k - 1], b'E' | b'e')
                })
                .map(|(k, _)| k)
                .ok_or_else(bad)?;
            s.insert(pos, 'E');
            s.parse::<f64>().map_err(|_| bad())?
        }
    };
    if !v.is_finite() {
        return Err(ParseErrorKind::NonFinite {
            field: t.to_string(),
        });
    }
    Ok(v)
}

fn parse_int_field(field: &str, what: &'static str) -> std::result::Result<i64, ParseErrorKind> {
    field
        .trim()
        .parse::<i64>()
        .map_err(|_| ParseErrorKind::NotANumber {
            field: field.trim().to_string(),
            what,
        })
}

/// Fixed-width field `[a, b)` of an ASCII line (shorter lines give a shorter or empty field).
fn fixed(line: &str, a: usize, b: usize) -> &str {
    let n = line.len();
    &line[a.min(n)..b.min(n)]
}

impl<'a> AsciiReader<'a> {
    fn err(&self, line: usize, kind: ParseErrorKind) -> IoError {
        IoError::Parse {
            path: self.path.to_path_buf(),
            location: Location::Line(line),
            matrix: self.name.clone(),
            kind,
        }
    }

    /// The next line and its 1-based number, or an error naming what was expected.
    fn line(&mut self, expecting: &'static str) -> Result<(usize, &'a str)> {
        match self.lines.get(self.next) {
            Some(l) => {
                self.next += 1;
                let l = l.trim_end_matches('\r');
                if !l.is_ascii() {
                    return Err(self.err(
                        self.next,
                        ParseErrorKind::NotANumber {
                            field: l.chars().take(80).collect(),
                            what: "ASCII OP4 line",
                        },
                    ));
                }
                Ok((self.next, l))
            }
            None => Err(self.err(
                self.next + 1,
                ParseErrorKind::Truncated {
                    what: expecting,
                    expected: 1,
                    found: 0,
                },
            )),
        }
    }

    pub(super) fn read_all(mut self) -> Result<Vec<Op4Matrix>> {
        let mut out = Vec::new();
        loop {
            // Blank lines between matrices and at the end are tolerated.
            while self.next < self.lines.len() && self.lines[self.next].trim().is_empty() {
                self.next += 1;
            }
            if self.next == self.lines.len() {
                if out.is_empty() {
                    return Err(self.err(1, ParseErrorKind::Empty));
                }
                return Ok(out);
            }
            self.name = None;
            out.push(self.read_matrix()?);
        }
    }

    /// Reads `n` real numbers, `perline` fixed-width fields of `numlen` characters to a line;
    /// with `single`, each is rounded to the `f32` the file stands for.
    fn values(&mut self, n: usize, fmt: (usize, usize, bool), out: &mut Vec<f64>) -> Result<()> {
        let (perline, numlen, single) = fmt;
        out.clear();
        while out.len() < n {
            let (ln, l) = self.line("lines of values")?;
            let want = perline.min(n - out.len());
            for k in 0..want {
                let f = fixed(l, k * numlen, (k + 1) * numlen);
                if f.trim().is_empty() {
                    return Err(self.err(
                        ln,
                        ParseErrorKind::FieldCount {
                            what: "values of this line",
                            expected: want,
                            found: k,
                        },
                    ));
                }
                let mut v = parse_fortran_real(f).map_err(|e| self.err(ln, e))?;
                if single {
                    v = v as f32 as f64;
                    if !v.is_finite() {
                        return Err(self.err(
                            ln,
                            ParseErrorKind::NonFinite {
                                field: f.trim().to_string(),
                            },
                        ));
                    }
                }
                out.push(v);
            }
            if !fixed(l, want * numlen, usize::MAX).trim().is_empty() {
                return Err(self.err(
                    ln,
                    ParseErrorKind::FieldCount {
                        what: "values of this line",
                        expected: want,
                        found: want + 1,
                    },
                ));
            }
        }
        Ok(())
    }

    fn read_matrix(&mut self) -> Result<Op4Matrix> {
        let (hl, head) = self.line("matrix header")?;
        let name: String = fixed(head, 32, 40).trim().to_string();
        self.name = Some(name.clone());
        let int = |a: usize, what: &'static str| parse_int_field(fixed(head, a, a + 8), what);
        let ncols = int(0, "column count").map_err(|e| self.err(hl, e))?;
        let nrows = int(8, "row count").map_err(|e| self.err(hl, e))?;
        let form = int(16, "form").map_err(|e| self.err(hl, e))?;
        let mtype = int(24, "matrix type").map_err(|e| self.err(hl, e))?;
        let h = check_header(ncols, nrows, form, mtype).map_err(|e| self.err(hl, e))?;
        let (perline, numlen) = parse_value_format(fixed(head, 40, usize::MAX))
            .map_err(|e| self.err(hl, e))?
            .unwrap_or((5, 16));
        let complex = h.mtype.is_complex();
        let single = !h.mtype.is_double();
        let wpr = if h.mtype.is_double() { 2 } else { 1 };
        let mut sink = Sink::new(h.mtype, h.nrows, h.ncols);
        let mut storage: Option<Op4Storage> = None;
        let mut last_col = 0i64;
        let mut buf = Vec::new();
        loop {
            let (cl, cline) = self.line("column header (or the end-of-matrix column)")?;
            let icol =
                parse_int_field(fixed(cline, 0, 8), "column index").map_err(|e| self.err(cl, e))?;
            let irow =
                parse_int_field(fixed(cline, 8, 16), "row index").map_err(|e| self.err(cl, e))?;
            let nw =
                parse_int_field(fixed(cline, 16, 24), "word count").map_err(|e| self.err(cl, e))?;
            if !fixed(cline, 24, usize::MAX).trim().is_empty() {
                return Err(self.err(
                    cl,
                    ParseErrorKind::FieldCount {
                        what: "column header `ICOL IROW NW` in I8 fields",
                        expected: 3,
                        found: 4,
                    },
                ));
            }
            if nw < 0 {
                return Err(self.err(
                    cl,
                    ParseErrorKind::OutOfRange {
                        what: "word count",
                        value: nw,
                        allowed: "≥ 0",
                    },
                ));
            }
            let end = check_col(icol, h.ncols).map_err(|e| self.err(cl, e))?;
            if end {
                // The end-of-matrix column carries `nw` dummy values (dense convention).
                if irow > 0 && nw > 0 {
                    self.values(nw as usize, (perline, numlen, single), &mut buf)?;
                }
                break;
            }
            check_col_order(icol, &mut last_col).map_err(|e| self.err(cl, e))?;
            let col = icol as usize - 1;
            let mut next_row = 0usize;
            if irow > 0 {
                storage.get_or_insert(Op4Storage::Dense);
                let n = nw as usize;
                if complex && !n.is_multiple_of(2) {
                    return Err(self.err(
                        cl,
                        ParseErrorKind::Inconsistent {
                            reason: format!("{n} reals cannot form complex (re, im) pairs"),
                        },
                    ));
                }
                let nvals = if complex { n / 2 } else { n };
                let row0 = check_rows(irow, nvals, h.nrows).map_err(|e| self.err(cl, e))?;
                self.values(n, (perline, numlen, single), &mut buf)?;
                sink.push(row0, col, &buf);
            } else if irow == 0 {
                let st = storage_of(h.bigmat_header, h.nrows);
                storage.get_or_insert(st);
                let mut left = nw;
                while left > 0 {
                    let (sl, sline) = self.line("string header")?;
                    let fields: Vec<&str> = sline.split_whitespace().collect();
                    let (l_words, row, header_words) = if st == Op4Storage::Bigmat {
                        if fields.len() != 2 {
                            return Err(self.err(
                                sl,
                                ParseErrorKind::FieldCount {
                                    what: "bigmat string header `L+1 ROW`",
                                    expected: 2,
                                    found: fields.len(),
                                },
                            ));
                        }
                        let a = parse_int_field(fields[0], "string length")
                            .map_err(|e| self.err(sl, e))?;
                        let r =
                            parse_int_field(fields[1], "row index").map_err(|e| self.err(sl, e))?;
                        (a.saturating_sub(1), r, 2)
                    } else {
                        if fields.len() != 1 {
                            return Err(self.err(
                                sl,
                                ParseErrorKind::FieldCount {
                                    what: "string header `(L+1)·65536 + ROW`",
                                    expected: 1,
                                    found: fields.len(),
                                },
                            ));
                        }
                        let is = parse_int_field(fields[0], "string header")
                            .map_err(|e| self.err(sl, e))?;
                        if is < 0 {
                            return Err(self.err(
                                sl,
                                ParseErrorKind::OutOfRange {
                                    what: "string header",
                                    value: is,
                                    allowed: "≥ 0",
                                },
                            ));
                        }
                        ((is >> 16) - 1, is & 0xFFFF, 1)
                    };
                    let n = words_to_reals(l_words, wpr, complex).map_err(|e| self.err(sl, e))?;
                    left = left.saturating_sub(l_words.saturating_add(header_words));
                    if left < 0 {
                        return Err(self.err(
                            sl,
                            ParseErrorKind::Inconsistent {
                                reason: format!(
                                    "a string of {l_words} words runs past the column's {nw} words"
                                ),
                            },
                        ));
                    }
                    let nvals = if complex { n / 2 } else { n };
                    let row0 = check_rows(row, nvals, h.nrows).map_err(|e| self.err(sl, e))?;
                    check_string_order(row0, &mut next_row, nvals).map_err(|e| self.err(sl, e))?;
                    self.values(n, (perline, numlen, single), &mut buf)?;
                    sink.push(row0, col, &buf);
                }
            } else {
                return Err(self.err(
                    cl,
                    ParseErrorKind::IndexOutOfRange {
                        what: "row",
                        index: irow,
                        max: h.nrows,
                    },
                ));
            }
        }
        Ok(Op4Matrix {
            name,
            form: h.form,
            mtype: h.mtype,
            storage: storage.unwrap_or(if h.bigmat_header {
                Op4Storage::Bigmat
            } else {
                Op4Storage::Dense
            }),
            data: sink.finish(),
        })
    }
}

/// The most values to a line an ASCII value format may declare.
const MAX_PER_LINE: usize = 100;
/// The widest value field an ASCII value format may declare.
const MAX_FIELD_WIDTH: usize = 100;

/// `1P,3E23.16` → `(3, 23)`; an empty format gives `None` (the caller's default).
pub(super) fn parse_value_format(
    fmt: &str,
) -> std::result::Result<Option<(usize, usize)>, ParseErrorKind> {
    let f = fmt.trim().to_ascii_uppercase();
    if f.is_empty() {
        return Ok(None);
    }
    let bad = || ParseErrorKind::Unsupported {
        what: "value format (expected e.g. `1P,3E23.16`)",
        value: fmt.trim().to_string(),
    };
    let f = f.strip_prefix("1P,").unwrap_or(&f);
    let p = f.find(['E', 'D']).ok_or_else(bad)?;
    let perline: usize = f[..p].parse().map_err(|_| bad())?;
    let numlen: usize = f[p + 1..]
        .split('.')
        .next()
        .unwrap_or("")
        .parse()
        .map_err(|_| bad())?;
    // A Fortran record line is at most a few hundred characters; the bounds also keep the field
    // positions `k * numlen` far from overflow.
    if perline == 0 || numlen == 0 || perline > MAX_PER_LINE || numlen > MAX_FIELD_WIDTH {
        return Err(ParseErrorKind::Unsupported {
            what: "value format (expected e.g. `1P,3E23.16`, at most 100 values of at most 100 characters to a line)",
            value: fmt.trim().to_string(),
        });
    }
    Ok(Some((perline, numlen)))
}
