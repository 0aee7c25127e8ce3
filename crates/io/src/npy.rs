//! NumPy `.npy` files (format version 1.0): little-endian `float64` (`<f8`) and `complex128`
//! (`<c16`) arrays in C order, for results too large for text (a frequency response of
//! F × p × m complex values). Written as a stream, read back with the header checked against
//! the file's size before anything is allocated.

use std::io::Write;
use std::path::Path;

use crate::error::{IoError, Result};

/// The header of a C-ordered little-endian array of `descr` with `shape`, padded so that the
/// data starts at a multiple of 64 bytes.
fn header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {dims}, }}");
    let unpadded = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    dict.push('\n');
    let mut out = Vec::with_capacity(10 + dict.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

fn count_mismatch(shape: &[usize], given: usize) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!(
            "shape {shape:?} holds {} values, {given} given",
            shape.iter().product::<usize>()
        ),
    )
}

/// Writes a `complex128` array of `shape` (C order) from `(re, im)` pairs.
///
/// # Errors
/// [`std::io::ErrorKind::InvalidInput`] when the number of values differs from the shape's;
/// the I/O error of the write.
pub fn write_npy_complex<W: Write>(
    out: &mut W,
    shape: &[usize],
    values: impl ExactSizeIterator<Item = (f64, f64)>,
) -> std::io::Result<()> {
    if values.len() != shape.iter().product::<usize>() {
        return Err(count_mismatch(shape, values.len()));
    }
    out.write_all(&header("<c16", shape))?;
    let mut buf = Vec::with_capacity(1 << 16);
    for (re, im) in values {
        buf.extend_from_slice(&re.to_le_bytes());
        buf.extend_from_slice(&im.to_le_bytes());
        if buf.len() >= (1 << 16) - 16 {
            out.write_all(&buf)?;
            buf.clear();
        }
    }
    out.write_all(&buf)
}

/// Writes a `float64` array of `shape` (C order).
///
/// # Errors
/// As [`write_npy_complex`].
pub fn write_npy_real<W: Write>(
    out: &mut W,
    shape: &[usize],
    values: &[f64],
) -> std::io::Result<()> {
    if values.len() != shape.iter().product::<usize>() {
        return Err(count_mismatch(shape, values.len()));
    }
    out.write_all(&header("<f8", shape))?;
    let mut buf = Vec::with_capacity(8 * values.len());
    for v in values {
        buf.extend_from_slice(&v.to_le_bytes());
    }
    out.write_all(&buf)
}

/// An array read by [`read_npy`].
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// The shape (C order).
    pub shape: Vec<usize>,
    /// Whether the values are complex (`<c16`); real (`<f8`) otherwise.
    pub complex: bool,
    /// The values in C order; complex ones as interleaved `re, im`.
    pub data: Vec<f64>,
}

/// Reads a `.npy` file of `<f8` or `<c16` values in C order (the files rotorvib writes).
///
/// # Errors
/// [`IoError::InvalidInput`] naming the file for a bad magic string, version, header, data type,
/// Fortran order, or a size that does not match the shape; [`IoError::Read`]-like errors from
/// the file system.
pub fn read_npy(path: impl AsRef<Path>) -> Result<NpyArray> {
    let path = path.as_ref();
    let bad = |reason: String| IoError::InvalidInput {
        path: path.to_path_buf(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| bad(format!("cannot read the file: {e}")))?;
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not a NumPy .npy file (bad magic string)".into()));
    }
    if bytes[6] != 1 {
        return Err(bad(format!(
            "npy format version {}.{} is not supported (1.0 is)",
            bytes[6], bytes[7]
        )));
    }
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let text = bytes
        .get(10..10 + hlen)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| bad("the header is truncated or not ASCII".into()))?;
    let field = |key: &str| -> Option<&str> {
        let at = text.find(&format!("'{key}':"))? + key.len() + 3;
        Some(text[at..].trim_start())
    };
    let descr = field("descr").ok_or_else(|| bad("the header has no 'descr'".into()))?;
    let complex = if descr.starts_with("'<c16'") {
        true
    } else if descr.starts_with("'<f8'") {
        false
    } else {
        return Err(bad(format!(
            "data type {} is not '<f8' or '<c16'",
            descr.split(',').next().unwrap_or("")
        )));
    };
    if !field("fortran_order").is_some_and(|f| f.starts_with("False")) {
        return Err(bad(
            "only C-ordered arrays (fortran_order False) are read".into()
        ));
    }
    let shape_text = field("shape").ok_or_else(|| bad("the header has no 'shape'".into()))?;
    let close = shape_text
        .find(')')
        .ok_or_else(|| bad("the shape is not a tuple".into()))?;
    let shape: Vec<usize> = shape_text[1..close]
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| bad(format!("shape entry '{s}' is not a size")))
        })
        .collect::<Result<_>>()?;
    let item = if complex { 16 } else { 8 };
    let count = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .and_then(|c| c.checked_mul(item))
        .ok_or_else(|| bad(format!("shape {shape:?} overflows")))?;
    let data = &bytes[10 + hlen..];
    if data.len() != count {
        return Err(bad(format!(
            "shape {shape:?} needs {count} bytes of data, the file holds {}",
            data.len()
        )));
    }
    let data = data
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("eight bytes")))
        .collect();
    Ok(NpyArray {
        shape,
        complex,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn complex_array_reads_back_with_its_shape() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.npy");
        let vals: Vec<(f64, f64)> = (0..24)
            .map(|k| (k as f64 * 0.5, -1.0 / (k as f64 + 1.0)))
            .collect();
        let mut f = std::fs::File::create(&path).unwrap();
        write_npy_complex(&mut f, &[2, 3, 4], vals.iter().copied()).unwrap();
        drop(f);
        let bytes = std::fs::read(&path).unwrap();
        // The data starts on a 64-byte boundary, as NumPy writes it.
        let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        assert_eq!(bytes.len(), 10 + hlen + 24 * 16);
        let a = read_npy(&path).unwrap();
        assert_eq!(a.shape, vec![2, 3, 4]);
        assert!(a.complex);
        for (k, &(re, im)) in vals.iter().enumerate() {
            assert_eq!(a.data[2 * k], re);
            assert_eq!(a.data[2 * k + 1], im);
        }
    }

    #[test]
    fn real_vector_and_bad_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.npy");
        let mut f = std::fs::File::create(&path).unwrap();
        write_npy_real(&mut f, &[3], &[1.0, 2.5, 1e-300]).unwrap();
        drop(f);
        let a = read_npy(&path).unwrap();
        assert_eq!(
            (a.shape.clone(), a.complex, a.data.clone()),
            (vec![3], false, vec![1.0, 2.5, 1e-300])
        );
        // A truncated file is refused with the sizes named.
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 8]).unwrap();
        let e = read_npy(&path).unwrap_err().to_string();
        assert!(e.contains("needs 24 bytes") && e.contains("w.npy"), "{e}");
        assert!(write_npy_real(&mut Vec::new(), &[2], &[1.0]).is_err());
    }
}
