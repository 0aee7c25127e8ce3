//! [`write_run`]: every file of a run into a [`ResultWriter`]; the UFF records of a sweep.

use crate::{Error, Result, ResultWriter};
use rotorvib_assembly::run::{RunOutput, SweepData};
use rotorvib_io::{FunctionType, Uff58Axis, Uff58Record, UffDirection};
use rotorvib_ss::Quantity;

/// What [`write_run`] wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Written {
    /// The CSV tables.
    pub tables: usize,
    /// The SVG plots' file names.
    pub plots: Vec<String>,
    /// The UFF files.
    pub uff_files: usize,
}

/// Writes `summary.json`, one CSV table per analysis, the plots and one UFF file per sweep
/// into `w` (not yet committed). A cancellation is seen before each file.
///
/// # Errors
/// [`Error::Cancelled`]; [`Error::Duplicate`] when two outputs would share a file name;
/// [`Error::BadName`]; the writers' errors.
pub fn write_run(w: &mut ResultWriter, output: &RunOutput) -> Result<Written> {
    let json =
        serde_json::to_string_pretty(&output.summary).map_err(|e| Error::Json(e.to_string()))?;
    w.write(
        rotorvib_assembly::model::names::SUMMARY_FILE_NAME,
        (json + "\n").as_bytes(),
    )?;
    for (name, table) in &output.tables {
        let p = w.path(name)?;
        rotorvib_io::write_csv(p, table).map_err(Error::Io)?;
    }
    let plots = crate::plots::write_plots(w, &output.summary, &output.sweeps)?;
    for s in &output.sweeps {
        let p = w.path(&rotorvib_assembly::model::names::uff_file_name(&s.analysis))?;
        rotorvib_io::write_uff58(p, &uff_records(s)).map_err(Error::Io)?;
    }
    Ok(Written {
        tables: output.tables.len(),
        plots,
        uff_files: output.sweeps.len(),
    })
}

/// Keeps printable ASCII (UFF text fields), at most `max` characters.
fn ascii(s: &str, max: usize) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_graphic() || c == ' ' {
                c
            } else {
                '?'
            }
        })
        .take(max)
        .collect()
}

fn uff_ordinate(q: Quantity) -> Uff58Axis {
    let general = |label: &str, units: &str| Uff58Axis {
        data_type: 1,
        length_exp: 0,
        force_exp: 0,
        temperature_exp: 0,
        label: label.to_string(),
        units: units.to_string(),
    };
    match q {
        Quantity::Acceleration => Uff58Axis::acceleration_m_s2(),
        Quantity::Velocity => Uff58Axis::velocity_m_s(),
        Quantity::Displacement => Uff58Axis::displacement_m(),
        Quantity::Force => Uff58Axis::force_n(),
        Quantity::Moment => Uff58Axis::moment_n_m(),
        Quantity::Rotation => general("Rotation", "rad"),
        Quantity::AngularVelocity => general("Angular velocity", "rad/s"),
        Quantity::AngularAcceleration => general("Angular accel.", "rad/s^2"),
        Quantity::Signal => Uff58Axis::dimensionless(),
    }
}

fn uff_direction(axis: &str, q: Quantity) -> UffDirection {
    let rot = matches!(
        q,
        Quantity::Rotation | Quantity::AngularVelocity | Quantity::AngularAcceleration
    );
    match (axis, rot) {
        ("x", false) => UffDirection::PLUS_X,
        ("y", false) => UffDirection::PLUS_Y,
        ("z", false) => UffDirection::PLUS_Z,
        ("x", true) => UffDirection::PLUS_RX,
        ("y", true) => UffDirection::PLUS_RY,
        ("z", true) => UffDirection::PLUS_RZ,
        _ => UffDirection::SCALAR,
    }
}

/// One dataset-58 record per (configuration, load case, channel) of a sweep, in the order of
/// [`SweepData::curves`]: function type 0 (general: the response to the load case's forces, not
/// an FRF), response node = the channel's 1-based position in the sweep, reference node and
/// load-case number = the load case's 1-based position, version = the configuration's 1-based
/// position (1 = nominal); the ID lines name the analysis, channel, configuration and load case.
pub fn uff_records(s: &SweepData) -> Vec<Uff58Record> {
    let mut channels: Vec<&str> = Vec::new();
    let mut cases: Vec<&str> = Vec::new();
    let mut configs: Vec<&str> = Vec::new();
    for c in &s.curves {
        for (list, v) in [
            (&mut channels, &c.channel),
            (&mut cases, &c.load_case),
            (&mut configs, &c.devices),
        ] {
            if !list.contains(&v.as_str()) {
                list.push(v);
            }
        }
    }
    let pos = |list: &[&str], v: &str| list.iter().position(|x| *x == v).unwrap_or(0) + 1;
    s.curves
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let lc = pos(&cases, &c.load_case);
            Uff58Record {
                id_lines: [
                    ascii(
                        &format!(
                            "{}: {} / {} / {}",
                            s.analysis, c.channel, c.devices, c.load_case
                        ),
                        80,
                    ),
                    ascii(&format!("channel {}", c.channel), 80),
                    ascii(&format!("devices {}", c.devices), 80),
                    ascii(&format!("load case {}", c.load_case), 80),
                    ascii(&format!("rotorvib {}", env!("CARGO_PKG_VERSION")), 80),
                ],
                function_type: FunctionType::General,
                function_id: k as i32 + 1,
                version: pos(&configs, &c.devices) as i32,
                load_case: lc as i32,
                response_entity: "RESP".into(),
                response_node: pos(&channels, &c.channel) as i64,
                response_direction: uff_direction(&c.axis, c.quantity),
                reference_entity: "LOAD".into(),
                reference_node: lc as i64,
                reference_direction: UffDirection::SCALAR,
                abscissa: Uff58Axis::frequency_hz(),
                ordinate: uff_ordinate(c.quantity),
                denominator: Uff58Axis::none(),
                z_axis: Uff58Axis::none(),
                z_value: 0.0,
                freq_hz: s.freq_hz.clone(),
                values: c.values.clone(),
            }
        })
        .collect()
}
