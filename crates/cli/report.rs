//! The terminal table of `rotorvib run`: the run's typed report
//! ([`rotorvib_assembly::run::ReportItem`]) as a vibration engineer reads it, one line per
//! harmonic record, per tuning and per analysis of the other kinds, columns aligned however long
//! the names, numbers with the few significant digits a reader compares, and each level with its
//! unit beside the ratio.

use rotorvib_assembly::diag::num;
use rotorvib_assembly::run::ReportItem;
use rotorvib_assembly::run::report::{BandLine, ControlLine, FeedbackLine, HarmonicLine};

/// `x` with `digits` significant digits: plain decimals from 10⁻³ to 10⁵, scientific notation
/// beyond.
pub fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        let mag = a.log10().floor() as i64;
        let decimals = (digits as i64 - 1 - mag).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.prec$e}", prec = digits.saturating_sub(1))
    }
}

/// `n` with its noun in the singular or the plural: "1 load case", "2 load cases".
pub fn counted(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

fn stability(s: &rotorvib_assembly::run::StabilitySummary) -> String {
    match (s.stable, s.max_floquet_multiplier) {
        (true, Some(mu)) => format!("stable (Floquet |μ|max {mu:.4})"),
        (true, None) => match s.min_damping_ratio {
            Some(z) => format!("stable (ζmin {z:.4})"),
            None => "stable".into(),
        },
        (false, _) => format!(
            "UNSTABLE ({})",
            counted(s.unstable_poles.len(), "pole", "poles")
        ),
    }
}

fn worst(h: &HarmonicLine) -> String {
    match &h.worst {
        Some(w) => format!(
            "{} ×{} ({} {}, nominal {})",
            w.channel,
            sig(w.ratio, 3),
            sig(w.with_devices, 3),
            w.quantity.unit(),
            sig(w.nominal, 3)
        ),
        None => "-".into(),
    }
}

/// Pads every cell of a column to the column's width (in characters), the last column left
/// as it is.
fn aligned(rows: &[Vec<String>]) -> Vec<String> {
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0);
    let width: Vec<usize> = (0..cols)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    rows.iter()
        .map(|r| {
            let mut line = String::new();
            for (c, cell) in r.iter().enumerate() {
                if c + 1 == r.len() {
                    line.push_str(cell);
                } else {
                    line.push_str(cell);
                    let pad = width[c] - cell.chars().count();
                    line.extend(std::iter::repeat_n(' ', pad + 2));
                }
            }
            line
        })
        .collect()
}

fn band(b: &BandLine) -> Vec<String> {
    let (over, lo, hi) = &b.over;
    let (pi, at) = b.worst_pi_percent;
    let text = if over == "rpm" {
        format!(
            "rpm {}–{} ({}): worst PI {pi:+.2} % at {} rpm",
            num(*lo),
            num(*hi),
            counted(b.points, "speed", "speeds"),
            num(at)
        )
    } else {
        format!(
            "{over} {}–{} ({}): worst PI {pi:+.2} % at {over} = {}",
            num(*lo),
            num(*hi),
            counted(b.points, "value", "values"),
            num(at)
        )
    };
    vec![
        b.analysis.clone(),
        b.load_case.clone(),
        b.device_set.clone(),
        text,
    ]
}

/// A harmonic-control configuration: the passive devices joined by `+` (`nominal` for none)
/// with `active(N)` for N actuators in use, PI, the optimal force amplitudes, and a flag when
/// one exceeds its actuator's limit.
fn control(c: &ControlLine) -> Vec<String> {
    let mut parts = c.devices.clone();
    if !c.actuators.is_empty() {
        parts.push(format!("active({})", c.actuators.len()));
    }
    let label = if parts.is_empty() {
        "nominal".to_string()
    } else {
        parts.join("+")
    };
    let mut figures = format!("PI {:+.2} %", c.pi_percent);
    if let Some(f) = &c.forces_n {
        let forces: Vec<String> = f.iter().map(|x| format!("{x:.0}")).collect();
        figures.push_str(&format!("  forces {} N", forces.join("/")));
    }
    if c.limits_exceeded {
        figures.push_str("  LIMIT EXCEEDED");
    }
    vec![c.analysis.clone(), c.load_case.clone(), label, figures]
}

fn feedback(f: &FeedbackLine) -> Vec<String> {
    let mut parts = f.devices.clone();
    if !f.controllers.is_empty() {
        parts.push(format!("K({})", f.controllers.join(",")));
    }
    let label = if parts.is_empty() {
        "nominal".to_string()
    } else {
        parts.join("+")
    };
    let mut figures = format!("PI {:+.2} %", f.pi_percent);
    if !f.unstable_poles.is_empty() {
        let poles: Vec<String> = f
            .unstable_poles
            .iter()
            .map(|p| format!("{:.4}{:+.4}j", p[0], p[1]))
            .collect();
        figures.push_str(&format!("  UNSTABLE: poles {} rad/s", poles.join(", ")));
    }
    vec![f.analysis.clone(), f.load_case.clone(), label, figures]
}

/// The report's lines: each harmonic record, rpm and parameter line in aligned columns
/// (analysis, load case, device set, then the figures), the other analyses with the analysis
/// column aligned to the same width, warnings where they arose.
pub fn report_lines(items: &[ReportItem]) -> Vec<String> {
    // Rows are built first and aligned together so that every column lines up.
    enum Row {
        Cells(Vec<String>),
        Wide(String, String),
        Warning(String),
    }
    let mut rows = Vec::new();
    for item in items {
        rows.push(match item {
            ReportItem::Warning { analysis, message } => Row::Warning(match analysis {
                Some(a) => format!("warning: {a}: {message}"),
                None => format!("warning: {message}"),
            }),
            ReportItem::OnBound {
                analysis,
                device,
                parameter,
                side,
                bound,
            } => Row::Warning(format!(
                "warning: {analysis}: {device}.{parameter} ended on its {side} bound {}: the optimum may lie beyond it; widen the bounds",
                num(*bound)
            )),
            ReportItem::WorseAtNominal {
                analysis,
                device_set,
                load_case,
                pi_percent,
            } => Row::Warning(format!(
                "warning: {analysis}: at the nominal rotor speed the tuned set '{device_set}' is worse than no device on load case '{load_case}' (PI {pi_percent:+.2} %)"
            )),
            ReportItem::Harmonic(h) => Row::Cells(vec![
                h.analysis.clone(),
                h.load_case.clone(),
                h.device_set.clone(),
                format!("worst {}", worst(h)),
                format!(
                    "mean ×{}",
                    h.mean_ratio.map_or("-".into(), |m| sig(m, 3))
                ),
                format!("PI {:+.2} %", h.pi_percent),
                format!("added {:.1} kg", h.added_mass_kg),
                stability(&h.stability),
            ]),
            ReportItem::Rpm(b) => Row::Cells(band(b)),
            ReportItem::Parameter(b) => Row::Cells(band(b)),
            ReportItem::Sweep(s) => Row::Wide(
                s.analysis.clone(),
                format!(
                    "sweep {}–{} Hz, {}{}",
                    num(s.freq_hz.0),
                    num(s.freq_hz.1),
                    counted(s.points, "point", "points"),
                    match &s.largest {
                        Some(p) => format!(
                            "; largest peak {} {} {} at {} Hz ({}, {})",
                            p.channel,
                            sig(p.value, 3),
                            p.quantity.unit(),
                            sig(p.at_hz, 4),
                            p.devices,
                            p.load_case
                        ),
                        None => String::new(),
                    }
                ),
            ),
            ReportItem::Stability(s) => Row::Wide(
                s.analysis.clone(),
                format!(
                    "stability: {}{}; {} (below {} Hz){} apart",
                    if s.stable {
                        "stable".to_string()
                    } else {
                        format!("UNSTABLE ({})", counted(s.unstable, "pole", "poles"))
                    },
                    match s.least_damped {
                        Some((z, Some(f))) => format!(", ζmin {z:.4} at {} Hz", sig(f, 4)),
                        Some((z, None)) => format!(", ζmin {z:.4}"),
                        None => String::new(),
                    },
                    counted(s.rigid_body.0, "rigid-body pole", "rigid-body poles"),
                    num(s.rigid_body.1),
                    if s.flight > 0 {
                        format!(" and {}", counted(s.flight, "flight pole", "flight poles"))
                    } else {
                        String::new()
                    }
                ),
            ),
            ReportItem::Tuning(t) => Row::Wide(
                t.analysis.clone(),
                format!(
                    "{} {}: {}{}, PI {:+.2} % (start {:+.2} %), added {:.1} kg; {}",
                    t.kind,
                    t.device_set,
                    counted(t.evaluations.0, "evaluation", "evaluations"),
                    if t.evaluations.1 > 0 {
                        format!(" ({} failed)", t.evaluations.1)
                    } else {
                        String::new()
                    },
                    t.pi_percent.0,
                    t.pi_percent.1,
                    t.added_mass_kg,
                    t.parameters
                        .iter()
                        .map(|p| format!("{}.{} = {} {}", p.device, p.name, sig(p.value, 5), p.unit))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ),
            ReportItem::Control(c) => Row::Cells(control(c)),
            ReportItem::Feedback(f) => Row::Cells(feedback(f)),
            ReportItem::Study(s) => Row::Wide(
                s.analysis.clone(),
                format!(
                    "{} {}..{} of {} ({}, {}): PI mean {:+.2} %, p5 {:+.2} %, p95 {:+.2} %, P(PI > 0) {:.3}, {} unstable",
                    counted(s.rows, "sample", "samples"),
                    s.first_sample,
                    s.first_sample + s.rows,
                    s.samples,
                    s.method,
                    s.evaluated,
                    s.pi_percent.0,
                    s.pi_percent.1,
                    s.pi_percent.2,
                    s.probability_pi_positive,
                    s.unstable
                ),
            ),
            ReportItem::StructurePlant(s) => Row::Warning(structure_lines(s).join("\n")),
            ReportItem::Modes(m) => Row::Wide(
                m.analysis.clone(),
                format!(
                    "modes: {}",
                    m.models
                        .iter()
                        .map(|(model, n, rigid, first)| format!(
                            "{model} {} ({} rigid){}",
                            counted(*n, "mode", "modes"),
                            rigid,
                            first.map_or(String::new(), |f| format!(
                                ", first elastic {} Hz",
                                sig(f, 4)
                            ))
                        ))
                        .collect::<Vec<_>>()
                        .join("; ")
                ),
            ),
        });
    }
    let cells: Vec<Vec<String>> = rows
        .iter()
        .filter_map(|r| match r {
            Row::Cells(c) => Some(c.clone()),
            _ => None,
        })
        .collect();
    let mut table = aligned(&cells).into_iter();
    let name_width = rows
        .iter()
        .filter_map(|r| match r {
            Row::Cells(c) => c.first().map(|s| s.chars().count()),
            Row::Wide(a, _) => Some(a.chars().count()),
            Row::Warning(_) => None,
        })
        .max()
        .unwrap_or(0);
    rows.iter()
        .map(|r| match r {
            Row::Cells(_) => table.next().unwrap_or_default(),
            Row::Wide(a, rest) => {
                let pad = name_width.saturating_sub(a.chars().count());
                format!("{a}{}  {rest}", " ".repeat(pad))
            }
            Row::Warning(w) => w.clone(),
        })
        .collect()
}

/// A structure plant's export: modes kept, residual pseudo-modes, whether a full modal damping
/// matrix was formed, and the truncation error at each checked frequency.
fn structure_lines(s: &rotorvib_assembly::structure::ExportSummary) -> Vec<String> {
    let mut lines = vec![format!(
        "structure plant: {}{}{}",
        counted(s.modes, "mode", "modes"),
        if s.residual_pseudo_modes > 0 {
            format!(
                " + {}",
                counted(
                    s.residual_pseudo_modes,
                    "residual pseudo-mode",
                    "residual pseudo-modes"
                )
            )
        } else {
            String::new()
        },
        if s.damping_matrix {
            ", full modal damping matrix (discrete dampers)"
        } else {
            ""
        }
    )];
    for t in &s.truncation_error {
        lines.push(format!(
            "structure plant: truncation error at {} Hz against the full model: {:.3e} (largest entry {:.3e})",
            sig(t.freq_hz, 6),
            t.rel_error,
            t.max_entry_rel_error
        ));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits_read_as_meant() {
        assert_eq!(sig(0.0018234, 3), "0.00182");
        assert_eq!(sig(1.3241, 3), "1.32");
        assert_eq!(sig(61590.0, 5), "61590");
        assert_eq!(sig(2.5e7, 3), "2.50e7");
        assert_eq!(sig(297.0, 6), "297.000");
    }

    #[test]
    fn columns_line_up_for_long_names() {
        let rows = vec![
            vec!["a".to_string(), "x".into(), "end".into()],
            vec![
                "a-very-long-analysis-name".to_string(),
                "y".into(),
                "end".into(),
            ],
        ];
        let lines = aligned(&rows);
        let at = |l: &str| l.find("end").unwrap();
        assert_eq!(at(&lines[0]), at(&lines[1]));
    }

    #[test]
    fn control_lines_name_the_configuration_and_flag_a_limit() {
        let line = |devices: Vec<&str>, actuators: usize, forces: Option<Vec<f64>>, over| {
            ReportItem::Control(ControlLine {
                analysis: "ctl".into(),
                load_case: "hub".into(),
                devices: devices.into_iter().map(String::from).collect(),
                actuators: (0..actuators).map(|k| format!("a{k}")).collect(),
                pi_percent: -42.126,
                forces_n: forces,
                limits_exceeded: over,
            })
        };
        let lines = report_lines(&[
            line(vec![], 0, None, false),
            line(vec!["msa1", "msa2"], 2, Some(vec![120.4, 7.6]), true),
        ]);
        assert_eq!(lines[0], "ctl  hub  nominal              PI -42.13 %");
        assert_eq!(
            lines[1],
            "ctl  hub  msa1+msa2+active(2)  PI -42.13 %  forces 120/8 N  LIMIT EXCEEDED"
        );
    }

    #[test]
    fn nouns_agree_with_their_count() {
        assert_eq!(counted(1, "UFF file", "UFF files"), "1 UFF file");
        assert_eq!(counted(2, "load case", "load cases"), "2 load cases");
    }
}
