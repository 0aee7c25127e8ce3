//! DOF maps: which NASTRAN grid and component each matrix row stands for.
//!
//! An OP4 file carries no DOF numbering, so NASTRAN users bring it alongside as a CSV
//! `grid,component` file, one line per matrix row in row order (component 1–3 translations
//! T1–T3, 4–6 rotations R1–R3).

use std::collections::HashMap;
use std::path::Path;

use crate::error::{IoError, Location, ParseErrorKind, Result};
use crate::text::read_text;

/// Parses the text of a DOF-map CSV; `path` names the file in messages.
///
/// Accepted: an optional header line whose first field is `grid` (any case); blank lines and
/// lines starting with `#`; blanks around fields. Each data line is `grid,component` with a
/// grid id ≥ 1 and a component 1–6. Rejected, with the 1-based line: a wrong number of fields,
/// a non-integer field, a grid id < 1, a component outside 1–6, a (grid, component) pair given
/// twice (the message names the first line), and a file without any DOF.
///
/// # Errors
/// [`IoError::Parse`].
///
/// ```
/// use std::path::Path;
/// let map = rotorvib_io::parse_dof_map("grid,component\n101,1\n101,3\n", Path::new("map.csv")).unwrap();
/// assert_eq!(map, vec![(101, 1), (101, 3)]);
/// ```
pub fn parse_dof_map(text: &str, path: &Path) -> Result<Vec<(u64, u8)>> {
    let err = |line: usize, kind: ParseErrorKind| IoError::Parse {
        path: path.to_path_buf(),
        location: Location::Line(line),
        matrix: None,
        kind,
    };
    let mut out = Vec::new();
    let mut seen: HashMap<(u64, u8), usize> = HashMap::new();
    let mut first_data = true;
    for (k, raw) in text.lines().enumerate() {
        let ln = k + 1;
        let t = raw.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = t.split(',').map(str::trim).collect();
        if first_data && fields[0].eq_ignore_ascii_case("grid") {
            first_data = false;
            continue;
        }
        first_data = false;
        if fields.len() != 2 {
            return Err(err(
                ln,
                ParseErrorKind::FieldCount {
                    what: "`grid,component`",
                    expected: 2,
                    found: fields.len(),
                },
            ));
        }
        let grid: i64 = fields[0].parse().map_err(|_| {
            err(
                ln,
                ParseErrorKind::NotANumber {
                    field: fields[0].to_string(),
                    what: "grid id (an integer)",
                },
            )
        })?;
        if grid < 1 {
            return Err(err(
                ln,
                ParseErrorKind::OutOfRange {
                    what: "grid id",
                    value: grid,
                    allowed: "≥ 1",
                },
            ));
        }
        let comp: i64 = fields[1].parse().map_err(|_| {
            err(
                ln,
                ParseErrorKind::NotANumber {
                    field: fields[1].to_string(),
                    what: "component (an integer 1–6)",
                },
            )
        })?;
        if !(1..=6).contains(&comp) {
            return Err(err(
                ln,
                ParseErrorKind::OutOfRange {
                    what: "component",
                    value: comp,
                    allowed: "1–6: T1, T2, T3, R1, R2, R3",
                },
            ));
        }
        let key = (grid as u64, comp as u8);
        if let Some(&first) = seen.get(&key) {
            return Err(err(
                ln,
                ParseErrorKind::Duplicate {
                    what: format!("DOF grid {grid} component {comp}"),
                    first_line: first,
                },
            ));
        }
        seen.insert(key, ln);
        out.push(key);
    }
    if out.is_empty() {
        return Err(err(text.lines().count().max(1), ParseErrorKind::Empty));
    }
    Ok(out)
}

/// Reads a DOF-map CSV (see [`parse_dof_map`]): one `(grid, component)` per matrix row, in order.
///
/// # Errors
/// [`IoError::Read`] if the file cannot be read, [`IoError::Parse`] with the 1-based line.
pub fn read_dof_map(path: impl AsRef<Path>) -> Result<Vec<(u64, u8)>> {
    let path = path.as_ref();
    let text = read_text(path)?;
    parse_dof_map(&text, path)
}
