//! The binary (Fortran unformatted, either byte order) OP4 reader.

use super::*;

// ----- binary -----

pub(super) struct BinReader<'a> {
    pub(super) path: &'a Path,
    pub(super) buf: &'a [u8],
    pub(super) pos: usize,
    pub(super) record: usize,
    pub(super) endian: Endian,
    /// Bytes per integer and per word: 4, or 8 for files written with 64-bit integers.
    pub(super) word: usize,
}

struct Record<'a> {
    loc: Location,
    data: &'a [u8],
}

impl<'a> BinReader<'a> {
    fn err(&self, loc: Location, matrix: Option<&str>, kind: ParseErrorKind) -> IoError {
        IoError::Parse {
            path: self.path.to_path_buf(),
            location: loc,
            matrix: matrix.map(str::to_string),
            kind,
        }
    }

    fn i32_at(&self, b: &[u8]) -> i32 {
        let a = [b[0], b[1], b[2], b[3]];
        match self.endian {
            Endian::Little => i32::from_le_bytes(a),
            Endian::Big => i32::from_be_bytes(a),
        }
    }

    fn int(&self, b: &[u8]) -> i64 {
        if self.word == 4 {
            self.i32_at(b) as i64
        } else {
            let a: [u8; 8] = b[..8].try_into().expect("slice of 8 bytes");
            match self.endian {
                Endian::Little => i64::from_le_bytes(a),
                Endian::Big => i64::from_be_bytes(a),
            }
        }
    }

    fn real(&self, b: &[u8], bytes: usize) -> f64 {
        if bytes == 4 {
            let a = [b[0], b[1], b[2], b[3]];
            (match self.endian {
                Endian::Little => f32::from_le_bytes(a),
                Endian::Big => f32::from_be_bytes(a),
            }) as f64
        } else {
            let a: [u8; 8] = b[..8].try_into().expect("slice of 8 bytes");
            match self.endian {
                Endian::Little => f64::from_le_bytes(a),
                Endian::Big => f64::from_be_bytes(a),
            }
        }
    }

    /// The next record, or `None` at the end of the file.
    fn next_record(&mut self, matrix: Option<&str>) -> Result<Option<Record<'a>>> {
        if self.pos == self.buf.len() {
            return Ok(None);
        }
        self.record += 1;
        let loc = Location::Record {
            index: self.record,
            offset: self.pos as u64,
        };
        let rest = self.buf.len() - self.pos;
        if rest < 4 {
            return Err(self.err(
                loc,
                matrix,
                ParseErrorKind::Truncated {
                    what: "bytes of the record length marker",
                    expected: 4,
                    found: rest,
                },
            ));
        }
        let len = self.i32_at(&self.buf[self.pos..]) as i64;
        if len < 0 {
            return Err(self.err(
                loc,
                matrix,
                ParseErrorKind::Inconsistent {
                    reason: format!("negative record length {len}"),
                },
            ));
        }
        let len = len as usize;
        if rest < 8 + len {
            return Err(self.err(
                loc,
                matrix,
                ParseErrorKind::Truncated {
                    what: "bytes of the record (with its markers)",
                    expected: len + 8,
                    found: rest,
                },
            ));
        }
        let data = &self.buf[self.pos + 4..self.pos + 4 + len];
        let trailing = self.i32_at(&self.buf[self.pos + 4 + len..]) as i64;
        if trailing != len as i64 {
            return Err(self.err(
                loc,
                matrix,
                ParseErrorKind::RecordMarkerMismatch {
                    leading: len as i64,
                    trailing,
                },
            ));
        }
        self.pos += 8 + len;
        Ok(Some(Record { loc, data }))
    }

    pub(super) fn read_all(mut self) -> Result<Vec<Op4Matrix>> {
        let mut out = Vec::new();
        while let Some(rec) = self.next_record(None)? {
            out.push(self.read_matrix(rec)?);
        }
        Ok(out)
    }

    fn read_matrix(&mut self, head: Record<'a>) -> Result<Op4Matrix> {
        let w = self.word;
        if head.data.len() != 6 * w {
            return Err(self.err(
                head.loc,
                None,
                ParseErrorKind::Inconsistent {
                    reason: format!(
                        "a matrix header record holds {} bytes (4 integers and an 8-character name), found {}",
                        6 * w,
                        head.data.len()
                    ),
                },
            ));
        }
        let d = head.data;
        let (ncols, nrows, form, mtype) = (
            self.int(&d[0..]),
            self.int(&d[w..]),
            self.int(&d[2 * w..]),
            self.int(&d[3 * w..]),
        );
        let raw_name = &d[4 * w..6 * w];
        let name: String = String::from_utf8_lossy(raw_name)
            .chars()
            .filter(|c| *c != '\0' && !c.is_whitespace())
            .collect();
        let h = check_header(ncols, nrows, form, mtype)
            .map_err(|k| self.err(head.loc, Some(&name), k))?;
        let complex = h.mtype.is_complex();
        // Bytes per real number, and words per real number.
        let rbytes = if h.mtype.is_double() || w == 8 { 8 } else { 4 };
        let wpr = rbytes / w;
        let mut sink = Sink::new(h.mtype, h.nrows, h.ncols);
        let mut storage: Option<Op4Storage> = None;
        let mut last_col = 0i64;
        let mut buf: Vec<f64> = Vec::new();
        loop {
            let Some(rec) = self.next_record(Some(&name))? else {
                return Err(self.err(
                    Location::Record {
                        index: self.record + 1,
                        offset: self.pos as u64,
                    },
                    Some(&name),
                    ParseErrorKind::Inconsistent {
                        reason: "file ends before the end-of-matrix column record".into(),
                    },
                ));
            };
            let e = |k: ParseErrorKind| self.err(rec.loc, Some(&name), k);
            let d = rec.data;
            if d.len() < 3 * w {
                return Err(e(ParseErrorKind::Truncated {
                    what: "bytes of the column header",
                    expected: 3 * w,
                    found: d.len(),
                }));
            }
            let (icol, irow, nw) = (self.int(d), self.int(&d[w..]), self.int(&d[2 * w..]));
            if nw < 0 || Some((d.len() - 3 * w) as u64) != (nw as u64).checked_mul(w as u64) {
                return Err(e(ParseErrorKind::Inconsistent {
                    reason: format!(
                        "column record declares {nw} words but holds {} bytes after its header",
                        d.len() - 3 * w
                    ),
                }));
            }
            if check_col(icol, h.ncols).map_err(e)? {
                break;
            }
            check_col_order(icol, &mut last_col).map_err(e)?;
            let col = icol as usize - 1;
            let body = &d[3 * w..];
            let mut next_row = 0usize;
            if irow > 0 {
                storage.get_or_insert(Op4Storage::Dense);
                let n = words_to_reals(nw, wpr, complex).map_err(e)?;
                let nvals = if complex { n / 2 } else { n };
                let row0 = check_rows(irow, nvals, h.nrows).map_err(e)?;
                buf.clear();
                for k in 0..n {
                    buf.push(self.real(&body[k * rbytes..], rbytes));
                }
                check_finite(&buf).map_err(e)?;
                sink.push(row0, col, &buf);
            } else if irow == 0 {
                let st = storage_of(h.bigmat_header, h.nrows);
                storage.get_or_insert(st);
                let mut off = 0usize;
                let mut left = nw;
                while left > 0 {
                    let (l_words, row, header_words) = if st == Op4Storage::Bigmat {
                        if body.len() < off + 2 * w {
                            return Err(e(ParseErrorKind::Inconsistent {
                                reason: "a bigmat string header runs past the record".into(),
                            }));
                        }
                        let a = self.int(&body[off..]);
                        let r = self.int(&body[off + w..]);
                        off += 2 * w;
                        (a.saturating_sub(1), r, 2)
                    } else {
                        let is = self.int(&body[off..]);
                        off += w;
                        ((is >> 16) - 1, is & 0xFFFF, 1)
                    };
                    let n = words_to_reals(l_words, wpr, complex).map_err(e)?;
                    left = left.saturating_sub(l_words.saturating_add(header_words));
                    if left < 0 || off + n * rbytes > body.len() {
                        return Err(e(ParseErrorKind::Inconsistent {
                            reason: format!(
                                "a string of {l_words} words at row {row} runs past the column's {nw} words"
                            ),
                        }));
                    }
                    let nvals = if complex { n / 2 } else { n };
                    let row0 = check_rows(row, nvals, h.nrows).map_err(e)?;
                    check_string_order(row0, &mut next_row, nvals).map_err(e)?;
                    buf.clear();
                    for k in 0..n {
                        buf.push(self.real(&body[off + k * rbytes..], rbytes));
                    }
                    off += n * rbytes;
                    check_finite(&buf).map_err(e)?;
                    sink.push(row0, col, &buf);
                }
            } else {
                return Err(e(ParseErrorKind::IndexOutOfRange {
                    what: "row",
                    index: irow,
                    max: h.nrows,
                }));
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

fn check_finite(vals: &[f64]) -> std::result::Result<(), ParseErrorKind> {
    match vals.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(ParseErrorKind::NonFinite {
            field: format!("{v}"),
        }),
        None => Ok(()),
    }
}
