//! Degrees of freedom in NASTRAN's notation: a grid id and a component 1–6.

use crate::CmsError;
use std::fmt;

/// One nodal degree of freedom: `grid` and `component` 1..=6 = tx, ty, tz, rx, ry, rz
/// (NASTRAN's convention; translations in m, rotations in rad, global axes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Dof {
    /// Node (grid) id.
    pub grid: u64,
    /// Component 1..=6.
    pub component: u8,
}

impl Dof {
    /// A DOF; `component` must be in 1..=6 (checked by the functions that take user input).
    pub fn new(grid: u64, component: u8) -> Self {
        Dof { grid, component }
    }

    /// The six DOFs of a node, in component order.
    pub fn all_of(grid: u64) -> [Dof; 6] {
        [1, 2, 3, 4, 5, 6].map(|c| Dof::new(grid, c))
    }
}

impl fmt::Display for Dof {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.grid, self.component)
    }
}

/// The short name of a component: `tx ty tz rx ry rz`.
pub fn component_name(component: u8) -> &'static str {
    match component {
        1 => "tx",
        2 => "ty",
        3 => "tz",
        4 => "rx",
        5 => "ry",
        6 => "rz",
        _ => "invalid",
    }
}

/// A subset of the six components of a node, as NASTRAN writes it (`123`, `456`, `123456`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ComponentSet(u8);

impl ComponentSet {
    /// All six components.
    pub const ALL: ComponentSet = ComponentSet(0b11_1111);
    /// The three translations (a pinned joint, a strut end carrying forces only).
    pub const TRANSLATIONS: ComponentSet = ComponentSet(0b00_0111);
    /// The three rotations.
    pub const ROTATIONS: ComponentSet = ComponentSet(0b11_1000);

    /// Parses NASTRAN component notation: digits 1–6 in any order, each at most once
    /// (`0` alone is the empty set).
    ///
    /// # Errors
    /// [`CmsError::Parse`] (line 0) naming the offending text.
    ///
    /// ```
    /// use rotorvib_cms::ComponentSet;
    /// let s = ComponentSet::parse("135").unwrap();
    /// assert!(s.contains(1) && s.contains(3) && !s.contains(2));
    /// assert!(ComponentSet::parse("17").is_err());
    /// ```
    pub fn parse(text: &str) -> Result<ComponentSet, CmsError> {
        let t = text.trim();
        if t == "0" {
            return Ok(ComponentSet(0));
        }
        if t.is_empty() {
            return Err(CmsError::Parse {
                line: 0,
                reason: "empty component string".into(),
            });
        }
        let mut bits = 0u8;
        for ch in t.chars() {
            let d = match ch {
                '1'..='6' => ch as u8 - b'0',
                _ => {
                    return Err(CmsError::Parse {
                        line: 0,
                        reason: format!(
                            "component string `{t}` has `{ch}`; only digits 1-6 are allowed"
                        ),
                    });
                }
            };
            let bit = 1 << (d - 1);
            if bits & bit != 0 {
                return Err(CmsError::Parse {
                    line: 0,
                    reason: format!("component string `{t}` repeats {d}"),
                });
            }
            bits |= bit;
        }
        Ok(ComponentSet(bits))
    }

    /// Whether component `c` (1..=6) is in the set.
    pub fn contains(self, c: u8) -> bool {
        (1..=6).contains(&c) && self.0 & (1 << (c - 1)) != 0
    }

    /// The components in increasing order.
    pub fn components(self) -> Vec<u8> {
        (1..=6).filter(|&c| self.contains(c)).collect()
    }

    /// True for the empty set.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

impl fmt::Display for ComponentSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("0");
        }
        for c in self.components() {
            write!(f, "{c}")?;
        }
        Ok(())
    }
}

/// Parses a list of `grid components` lines in NASTRAN notation (`101 123456`) into DOFs,
/// in the order given, without repeats. Blank lines and text after `#` or `$` are ignored;
/// a line may hold several `grid components` pairs, separated by spaces or commas.
///
/// # Errors
/// [`CmsError::Parse`] with the 1-based line number for a bad grid id, a bad component
/// string or an odd number of fields.
///
/// ```
/// use rotorvib_cms::{parse_boundary, Dof};
/// let dofs = parse_boundary("101 123456\n# strut end, forces only\n205 123\n").unwrap();
/// assert_eq!(dofs.len(), 9);
/// assert_eq!(dofs[6], Dof::new(205, 1));
/// ```
pub fn parse_boundary(text: &str) -> Result<Vec<Dof>, CmsError> {
    let mut out = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = raw.split(['#', '$']).next().unwrap_or("");
        let fields: Vec<&str> = content
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        if fields.is_empty() {
            continue;
        }
        if !fields.len().is_multiple_of(2) {
            return Err(CmsError::Parse {
                line,
                reason: format!(
                    "expected `grid components` pairs, found {} fields",
                    fields.len()
                ),
            });
        }
        for pair in fields.chunks(2) {
            let grid: u64 = pair[0].parse().map_err(|_| CmsError::Parse {
                line,
                reason: format!("`{}` is not a grid id", pair[0]),
            })?;
            let set = ComponentSet::parse(pair[1]).map_err(|e| match e {
                CmsError::Parse { reason, .. } => CmsError::Parse { line, reason },
                other => other,
            })?;
            for c in set.components() {
                let d = Dof::new(grid, c);
                if seen.insert(d) {
                    out.push(d);
                }
            }
        }
    }
    Ok(out)
}

/// A node: id and position in global axes, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node {
    /// Grid id.
    pub id: u64,
    /// Position x, y, z, m.
    pub xyz_m: [f64; 3],
}

impl Node {
    /// A node at `xyz_m`.
    pub fn new(id: u64, xyz_m: [f64; 3]) -> Self {
        Node { id, xyz_m }
    }
}
