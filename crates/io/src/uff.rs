//! Universal File Format dataset 58, "function at nodal DOF": the records modal-test software
//! (LMS Test.Lab, ME'scope, pyuff, SDRC I-DEAS) reads frequency-response functions from.
//!
//! One record holds one function of one response/reference pair: a header of 11 fixed-format
//! lines, then the data. rotorvib writes complex double precision ordinates (type 6) against an
//! uneven abscissa in Hz, one point per line in `E13.5, 2E20.12`: 13 significant digits for the
//! ordinate, but only 6 for the abscissa, a limit of the format.

use std::fmt::Write as _;
use std::path::Path;

use faer::c64;

use crate::error::{IoError, Location, ParseErrorKind, Result};
use crate::op4::{fortran_e, parse_fortran_real};
use crate::text::{read_text, write_text};

/// The function type of record 6, field 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FunctionType {
    /// 0: general or unknown.
    General,
    /// 1: time response.
    TimeResponse,
    /// 2: auto-spectrum.
    AutoSpectrum,
    /// 3: cross-spectrum.
    CrossSpectrum,
    /// 4: frequency-response function.
    FrequencyResponse,
    /// 5: transmissibility.
    Transmissibility,
    /// 6: coherence.
    Coherence,
}

impl FunctionType {
    /// The dataset code.
    pub fn code(self) -> i32 {
        match self {
            FunctionType::General => 0,
            FunctionType::TimeResponse => 1,
            FunctionType::AutoSpectrum => 2,
            FunctionType::CrossSpectrum => 3,
            FunctionType::FrequencyResponse => 4,
            FunctionType::Transmissibility => 5,
            FunctionType::Coherence => 6,
        }
    }

    fn from_code(c: i64) -> Option<Self> {
        Some(match c {
            0 => FunctionType::General,
            1 => FunctionType::TimeResponse,
            2 => FunctionType::AutoSpectrum,
            3 => FunctionType::CrossSpectrum,
            4 => FunctionType::FrequencyResponse,
            5 => FunctionType::Transmissibility,
            6 => FunctionType::Coherence,
            _ => return None,
        })
    }
}

/// A response or reference direction (record 6): the code is 0 for a scalar point, ±1…±3 for
/// ±X, ±Y, ±Z and ±4…±6 for rotations about them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UffDirection(i8);

impl UffDirection {
    /// Scalar point (no direction).
    pub const SCALAR: Self = Self(0);
    /// +X translation.
    pub const PLUS_X: Self = Self(1);
    /// +Y translation.
    pub const PLUS_Y: Self = Self(2);
    /// +Z translation.
    pub const PLUS_Z: Self = Self(3);
    /// +X rotation.
    pub const PLUS_RX: Self = Self(4);
    /// +Y rotation.
    pub const PLUS_RY: Self = Self(5);
    /// +Z rotation.
    pub const PLUS_RZ: Self = Self(6);

    /// A direction from its code, `None` outside −6…6.
    pub fn from_code(code: i64) -> Option<Self> {
        (-6..=6).contains(&code).then_some(Self(code as i8))
    }

    /// The direction's code.
    pub fn code(self) -> i32 {
        self.0 as i32
    }
}

/// The data characteristics of one axis (records 8–11): the specific data type (0 unknown,
/// 1 general, 8 displacement, 9 reaction force, 11 velocity, 12 acceleration, 13 excitation
/// force, 17 time, 18 frequency, ...), the exponents of length, force and temperature in the
/// axis unit, and two labels of at most 20 characters.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Uff58Axis {
    /// Specific data type code.
    pub data_type: i32,
    /// Length unit exponent (1 for m, m/s, m/s²).
    pub length_exp: i32,
    /// Force unit exponent (1 for N).
    pub force_exp: i32,
    /// Temperature unit exponent.
    pub temperature_exp: i32,
    /// Axis label, e.g. `Frequency`.
    pub label: String,
    /// Units label, e.g. `Hz`.
    pub units: String,
}

impl Uff58Axis {
    fn new(data_type: i32, length_exp: i32, force_exp: i32, label: &str, units: &str) -> Self {
        Self {
            data_type,
            length_exp,
            force_exp,
            temperature_exp: 0,
            label: label.to_string(),
            units: units.to_string(),
        }
    }

    /// Frequency in Hz (type 18).
    pub fn frequency_hz() -> Self {
        Self::new(18, 0, 0, "Frequency", "Hz")
    }
    /// Displacement in m (type 8).
    pub fn displacement_m() -> Self {
        Self::new(8, 1, 0, "Displacement", "m")
    }
    /// Velocity in m/s (type 11).
    pub fn velocity_m_s() -> Self {
        Self::new(11, 1, 0, "Velocity", "m/s")
    }
    /// Acceleration in m/s² (type 12).
    pub fn acceleration_m_s2() -> Self {
        Self::new(12, 1, 0, "Acceleration", "m/s^2")
    }
    /// Excitation force in N (type 13).
    pub fn force_n() -> Self {
        Self::new(13, 0, 1, "Force", "N")
    }
    /// Excitation moment in N·m (type 13, length and force exponents 1).
    pub fn moment_n_m() -> Self {
        Self::new(13, 1, 1, "Moment", "N*m")
    }
    /// A dimensionless quantity (type 1), e.g. a transmissibility.
    pub fn dimensionless() -> Self {
        Self::new(1, 0, 0, "Ratio", "1")
    }
    /// No axis (type 0, labels `NONE`), for the z axis or an absent denominator.
    pub fn none() -> Self {
        Self::new(0, 0, 0, "NONE", "NONE")
    }
}

/// One dataset-58 record: a complex function of frequency for one response/reference pair.
#[derive(Debug, Clone, PartialEq)]
pub struct Uff58Record {
    /// ID lines 1–5 (record 1–5, 80 characters each): description, name, date, ...
    pub id_lines: [String; 5],
    /// Function type (4 for an FRF).
    pub function_type: FunctionType,
    /// Function identification number.
    pub function_id: i32,
    /// Version or sequence number.
    pub version: i32,
    /// Load case identification number.
    pub load_case: i32,
    /// Response entity name (≤ 10 characters, `NONE` if unused).
    pub response_entity: String,
    /// Response node.
    pub response_node: i64,
    /// Response direction.
    pub response_direction: UffDirection,
    /// Reference entity name (≤ 10 characters).
    pub reference_entity: String,
    /// Reference node.
    pub reference_node: i64,
    /// Reference direction.
    pub reference_direction: UffDirection,
    /// Abscissa characteristics (record 8).
    pub abscissa: Uff58Axis,
    /// Ordinate (numerator) characteristics (record 9).
    pub ordinate: Uff58Axis,
    /// Ordinate denominator characteristics (record 10).
    pub denominator: Uff58Axis,
    /// Z-axis characteristics (record 11).
    pub z_axis: Uff58Axis,
    /// Z-axis value (record 7, field 6).
    pub z_value: f64,
    /// Abscissa in Hz, one per value.
    pub freq_hz: Vec<f64>,
    /// Complex ordinate values.
    pub values: Vec<c64>,
}

fn check_text(what: &str, s: &str, max: usize) -> std::result::Result<(), String> {
    if !s.is_ascii() || s.contains(['\n', '\r']) || s.len() > max {
        return Err(format!(
            "{what} `{s}` must be one line of at most {max} ASCII characters"
        ));
    }
    Ok(())
}

fn check_record(r: &Uff58Record) -> std::result::Result<(), String> {
    for (k, l) in r.id_lines.iter().enumerate() {
        check_text(&format!("ID line {}", k + 1), l, 80)?;
    }
    for (what, s) in [
        ("response entity", &r.response_entity),
        ("reference entity", &r.reference_entity),
    ] {
        check_text(what, s, 10)?;
        if s.contains(' ') || s.is_empty() {
            return Err(format!(
                "{what} `{s}` must be a non-empty word without blanks"
            ));
        }
    }
    for (what, a) in [
        ("abscissa", &r.abscissa),
        ("ordinate", &r.ordinate),
        ("denominator", &r.denominator),
        ("z axis", &r.z_axis),
    ] {
        check_text(&format!("{what} label"), &a.label, 20)?;
        check_text(&format!("{what} units"), &a.units, 20)?;
    }
    for (what, n) in [
        ("response node", r.response_node),
        ("reference node", r.reference_node),
    ] {
        if !(-999_999_999..=9_999_999_999).contains(&n) {
            return Err(format!("{what} {n} does not fit the I10 field"));
        }
    }
    if r.freq_hz.len() != r.values.len() {
        return Err(format!(
            "{} frequencies but {} values",
            r.freq_hz.len(),
            r.values.len()
        ));
    }
    if r.values.is_empty() {
        return Err("a function needs at least one point".into());
    }
    for (k, (f, v)) in r.freq_hz.iter().zip(&r.values).enumerate() {
        if !f.is_finite() || !v.re.is_finite() || !v.im.is_finite() {
            return Err(format!(
                "point {} (f = {f} Hz, value {v}) is not finite",
                k + 1
            ));
        }
    }
    if !r.z_value.is_finite() {
        return Err("the z-axis value is not finite".into());
    }
    Ok(())
}

fn axis_line(out: &mut String, a: &Uff58Axis) {
    let _ = writeln!(
        out,
        "{:10}{:5}{:5}{:5} {:<20} {:<20}",
        a.data_type, a.length_exp, a.force_exp, a.temperature_exp, a.label, a.units
    );
}

/// Formats dataset-58 records as UFF text (the text [`write_uff58`] writes).
///
/// # Errors
/// As [`write_uff58`], without touching the file.
pub fn format_uff58(records: &[Uff58Record], path: &Path) -> Result<String> {
    let mut out = String::new();
    for (k, r) in records.iter().enumerate() {
        check_record(r).map_err(|reason| IoError::InvalidInput {
            path: path.to_path_buf(),
            reason: format!("UFF-58 record {}: {reason}", k + 1),
        })?;
        out.push_str("    -1\n    58\n");
        for l in &r.id_lines {
            let _ = writeln!(out, "{}", if l.is_empty() { "NONE" } else { l });
        }
        let _ = writeln!(
            out,
            "{:5}{:10}{:5}{:10} {:<10}{:10}{:4} {:<10}{:10}{:4}",
            r.function_type.code(),
            r.function_id,
            r.version,
            r.load_case,
            r.response_entity,
            r.response_node,
            r.response_direction.code(),
            r.reference_entity,
            r.reference_node,
            r.reference_direction.code()
        );
        let _ = writeln!(
            out,
            "{:10}{:10}{:10}{}{}{}",
            6,
            r.values.len(),
            0,
            fortran_e(0.0, 5, 13),
            fortran_e(0.0, 5, 13),
            fortran_e(r.z_value, 5, 13)
        );
        axis_line(&mut out, &r.abscissa);
        axis_line(&mut out, &r.ordinate);
        axis_line(&mut out, &r.denominator);
        axis_line(&mut out, &r.z_axis);
        for (f, v) in r.freq_hz.iter().zip(&r.values) {
            out.push_str(&fortran_e(*f, 5, 13));
            out.push_str(&fortran_e(v.re, 12, 20));
            out.push_str(&fortran_e(v.im, 12, 20));
            out.push('\n');
        }
        out.push_str("    -1\n");
    }
    Ok(out)
}

/// Writes complex functions as UFF dataset-58 records (ASCII, ordinate type 6: complex double,
/// uneven abscissa), one record per response/reference pair.
///
/// # Errors
/// [`IoError::InvalidInput`] naming the record for: text fields that are too long, not ASCII or
/// span lines, entity names with blanks, a node beyond I10, frequency and value counts that
/// differ, an empty function, a non-finite number; [`IoError::Write`].
///
/// ```
/// use rotorvib_io::*;
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("frf.uff");
/// let rec = Uff58Record {
///     id_lines: ["accelerance".into(), "".into(), "".into(), "".into(), "".into()],
///     function_type: FunctionType::FrequencyResponse, function_id: 1, version: 0, load_case: 0,
///     response_entity: "ckpt1".into(), response_node: 1, response_direction: UffDirection::PLUS_Z,
///     reference_entity: "hub".into(), reference_node: 100, reference_direction: UffDirection::PLUS_Z,
///     abscissa: Uff58Axis::frequency_hz(), ordinate: Uff58Axis::acceleration_m_s2(),
///     denominator: Uff58Axis::force_n(), z_axis: Uff58Axis::none(), z_value: 0.0,
///     freq_hz: vec![20.0, 25.0], values: vec![c64::new(1e-3, -2e-4), c64::new(3e-3, 1e-4)],
/// };
/// write_uff58(&p, &[rec.clone()]).unwrap();
/// assert_eq!(read_uff58(&p).unwrap()[0].values, rec.values);
/// ```
pub fn write_uff58(path: impl AsRef<Path>, records: &[Uff58Record]) -> Result<()> {
    let path = path.as_ref();
    let text = format_uff58(records, path)?;
    write_text(path, &text)
}

/// Reads the dataset-58 records of a UFF file (ASCII, ordinate types 5 and 6, even or uneven
/// abscissa); other datasets are skipped. Written for round-trip tests of [`write_uff58`].
///
/// # Errors
/// [`IoError::Read`], and [`IoError::Parse`] with the 1-based line for malformed headers,
/// numbers, unsupported ordinate types, or a record that ends early.
pub fn read_uff58(path: impl AsRef<Path>) -> Result<Vec<Uff58Record>> {
    let path = path.as_ref();
    let text = read_text(path)?;
    parse_uff58(&text, path)
}

fn fixed(line: &str, a: usize, b: usize) -> &str {
    let n = line.len();
    &line[a.min(n)..b.min(n)]
}

/// Parses UFF text; see [`read_uff58`].
///
/// # Errors
/// As [`read_uff58`].
pub fn parse_uff58(text: &str, path: &Path) -> Result<Vec<Uff58Record>> {
    // Fixed-column slicing needs ASCII: other characters (in ID lines of foreign files) become `?`.
    let owned: Vec<String> = text
        .lines()
        .map(|l| {
            l.chars()
                .map(|c| if c.is_ascii() { c } else { '?' })
                .collect()
        })
        .collect();
    let lines: Vec<&str> = owned.iter().map(String::as_str).collect();
    let err = |line: usize, kind: ParseErrorKind| IoError::Parse {
        path: path.to_path_buf(),
        location: Location::Line(line),
        matrix: None,
        kind,
    };
    let int = |ln: usize, s: &str, what: &'static str| -> Result<i64> {
        s.trim().parse::<i64>().map_err(|_| {
            err(
                ln,
                ParseErrorKind::NotANumber {
                    field: s.trim().to_string(),
                    what,
                },
            )
        })
    };
    let real = |ln: usize, s: &str| parse_fortran_real(s).map_err(|k| err(ln, k));
    let mut out = Vec::new();
    let mut k = 0usize;
    while k < lines.len() {
        if lines[k].trim() != "-1" {
            if lines[k].trim().is_empty() {
                k += 1;
                continue;
            }
            return Err(err(
                k + 1,
                ParseErrorKind::InvalidHeader {
                    reason: "expected the dataset delimiter `    -1`".into(),
                },
            ));
        }
        let Some(type_line) = lines.get(k + 1) else {
            return Err(err(
                k + 2,
                ParseErrorKind::Truncated {
                    what: "dataset number lines",
                    expected: 1,
                    found: 0,
                },
            ));
        };
        let ds = int(k + 2, fixed(type_line, 0, 6), "dataset number")?;
        if ds != 58 {
            // Skip to the closing delimiter.
            let mut e = k + 2;
            while e < lines.len() && lines[e].trim() != "-1" {
                e += 1;
            }
            k = e + 1;
            continue;
        }
        let h = k + 2; // 0-based index of ID line 1
        if lines.len() < h + 11 {
            return Err(err(
                lines.len() + 1,
                ParseErrorKind::Truncated {
                    what: "header lines of dataset 58",
                    expected: 11,
                    found: lines.len().saturating_sub(h),
                },
            ));
        }
        let id_lines: [String; 5] = std::array::from_fn(|i| lines[h + i].trim_end().to_string());
        let r6 = lines[h + 5];
        let l6 = h + 6;
        let ft = int(l6, fixed(r6, 0, 5), "function type")?;
        let function_type = FunctionType::from_code(ft).ok_or_else(|| {
            err(
                l6,
                ParseErrorKind::OutOfRange {
                    what: "function type",
                    value: ft,
                    allowed: "0–6",
                },
            )
        })?;
        let dir = |s: &str| -> Result<UffDirection> {
            let c = int(l6, s, "direction")?;
            UffDirection::from_code(c).ok_or_else(|| {
                err(
                    l6,
                    ParseErrorKind::OutOfRange {
                        what: "direction",
                        value: c,
                        allowed: "−6…6",
                    },
                )
            })
        };
        let r7 = lines[h + 6];
        let l7 = h + 7;
        let ord_type = int(l7, fixed(r7, 0, 10), "ordinate data type")?;
        let npts = int(l7, fixed(r7, 10, 20), "number of points")?;
        let spacing = int(l7, fixed(r7, 20, 30), "abscissa spacing")?;
        let xmin = real(l7, fixed(r7, 30, 43))?;
        let dx = real(l7, fixed(r7, 43, 56))?;
        let z_value = real(l7, fixed(r7, 56, 69))?;
        if ord_type != 5 && ord_type != 6 {
            return Err(err(
                l7,
                ParseErrorKind::Unsupported {
                    what: "ordinate data type (complex 5 or 6 expected)",
                    value: ord_type.to_string(),
                },
            ));
        }
        if npts < 0 {
            return Err(err(
                l7,
                ParseErrorKind::OutOfRange {
                    what: "number of points",
                    value: npts,
                    allowed: "≥ 0",
                },
            ));
        }
        let axis = |i: usize| -> Result<Uff58Axis> {
            let l = lines[h + 7 + i];
            let ln = h + 8 + i;
            Ok(Uff58Axis {
                data_type: int(ln, fixed(l, 0, 10), "data type")? as i32,
                length_exp: int(ln, fixed(l, 10, 15), "length exponent")? as i32,
                force_exp: int(ln, fixed(l, 15, 20), "force exponent")? as i32,
                temperature_exp: int(ln, fixed(l, 20, 25), "temperature exponent")? as i32,
                label: fixed(l, 26, 46).trim().to_string(),
                units: fixed(l, 47, 67).trim().to_string(),
            })
        };
        let (abscissa, ordinate, denominator, z_axis) = (axis(0)?, axis(1)?, axis(2)?, axis(3)?);
        // Data: fixed-width fields per line.
        let widths: &[usize] = match (ord_type, spacing) {
            (6, 0) => &[13, 20, 20],
            (6, _) => &[20, 20, 20, 20],
            (_, 0) => &[13, 13, 13, 13, 13, 13],
            _ => &[13, 13, 13, 13, 13, 13],
        };
        let per_point = if spacing == 0 { 3 } else { 2 };
        let need = (npts as usize).saturating_mul(per_point);
        // Capacity bounded by the text: a corrupt point count must not reserve gigabytes.
        let mut nums = Vec::with_capacity(need.min(text.len() / 8 + 1));
        let mut d = h + 11;
        while nums.len() < need {
            let Some(l) = lines.get(d) else {
                return Err(err(
                    d + 1,
                    ParseErrorKind::Truncated {
                        what: "numbers of the data",
                        expected: need,
                        found: nums.len(),
                    },
                ));
            };
            if l.trim() == "-1" {
                return Err(err(
                    d + 1,
                    ParseErrorKind::Truncated {
                        what: "numbers of the data",
                        expected: need,
                        found: nums.len(),
                    },
                ));
            }
            let mut a = 0;
            for &w in widths {
                if nums.len() == need {
                    break;
                }
                let f = fixed(l, a, a + w);
                a += w;
                if f.trim().is_empty() {
                    break;
                }
                nums.push(real(d + 1, f)?);
            }
            d += 1;
        }
        if lines.get(d).map(|l| l.trim()) != Some("-1") {
            return Err(err(
                d + 1,
                ParseErrorKind::ExtraData {
                    expected: npts as usize,
                },
            ));
        }
        let (mut freq_hz, mut values) = (Vec::new(), Vec::new());
        for (p, c) in nums.chunks_exact(per_point).enumerate() {
            if spacing == 0 {
                freq_hz.push(c[0]);
                values.push(c64::new(c[1], c[2]));
            } else {
                freq_hz.push(xmin + p as f64 * dx);
                values.push(c64::new(c[0], c[1]));
            }
        }
        out.push(Uff58Record {
            id_lines,
            function_type,
            function_id: int(l6, fixed(r6, 5, 15), "function id")? as i32,
            version: int(l6, fixed(r6, 15, 20), "version")? as i32,
            load_case: int(l6, fixed(r6, 20, 30), "load case")? as i32,
            response_entity: fixed(r6, 31, 41).trim().to_string(),
            response_node: int(l6, fixed(r6, 41, 51), "response node")?,
            response_direction: dir(fixed(r6, 51, 55))?,
            reference_entity: fixed(r6, 56, 66).trim().to_string(),
            reference_node: int(l6, fixed(r6, 66, 76), "reference node")?,
            reference_direction: dir(fixed(r6, 76, 80))?,
            abscissa,
            ordinate,
            denominator,
            z_axis,
            z_value,
            freq_hz,
            values,
        });
        k = d + 1;
    }
    Ok(out)
}
