//! SVG plots of a run: N_b/rev ratio bar charts (the paper's Figs. 5–6, 14–17) and sweep curves
//! (Figs. 9–12).
//!
//! Drawn with plotters' SVG backend and the DejaVu Sans font bundled in `assets/` (registered
//! with `register_font`, so no system font or library is needed at run time). Text is emitted as
//! SVG `<text>` elements; the font is used to lay it out.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, register_font};
use rotorvib_assembly::model::names::plot_file_name;
use rotorvib_assembly::run::{HarmonicRecord, SweepData};
use rotorvib_ss::Quantity;
use std::collections::BTreeSet;
use std::path::Path;

/// A drawing error, said in words.
type Result<T, E = String> = std::result::Result<T, E>;
use std::sync::OnceLock;

/// DejaVu Sans (Bitstream Vera licence, see assets/DejaVuSans-LICENSE.txt).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family every plot uses.
pub(crate) const FAMILY: &str = "sans-serif";

/// One colour per configuration, in order; the nominal plant of a sweep is always black.
pub const SET_COLOURS: [RGBColor; 8] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x17, 0xbe, 0xcf),
];

pub(crate) fn register() -> Result<()> {
    static OK: OnceLock<bool> = OnceLock::new();
    if *OK.get_or_init(|| register_font(FAMILY, FontStyle::Normal, FONT).is_ok()) {
        Ok(())
    } else {
        Err("the bundled font assets/DejaVuSans.ttf is not a valid font".to_string())
    }
}

fn plot_err<E: std::fmt::Display>(what: &Path) -> impl FnOnce(E) -> String + '_ {
    move |e| format!("{}: {e}", what.display())
}

/// The ratios of a harmonic chart span more than a decade: use a logarithmic axis.
pub fn wants_log_scale(ratios: &[f64]) -> bool {
    let pos = ratios.iter().copied().filter(|r| *r > 0.0 && r.is_finite());
    let (lo, hi) = pos.fold((f64::INFINITY, 0.0f64), |(lo, hi), r| {
        (lo.min(r), hi.max(r))
    });
    hi > 0.0 && hi / lo > 10.0
}

/// A bar chart of with/without ratios of one load case: x = sensors ordered by axis (x, y, z,
/// then others, stable within an axis), one bar per device set (`records`, all of one load
/// case, in order). Bars are drawn set by set, each set's bars in that sensor order.
pub fn harmonic_chart(path: &Path, title: &str, records: &[&HarmonicRecord]) -> Result<()> {
    register()?;
    let Some(first) = records.first() else {
        return Ok(());
    };
    let order = sensor_order(first);
    let n_s = order.len();
    let n_sets = records.len();
    let all: Vec<f64> = records
        .iter()
        .flat_map(|r| r.sensors.iter().filter_map(|s| s.ratio))
        .collect();
    let log = wants_log_scale(&all);
    let pos: Vec<f64> = all.iter().copied().filter(|r| *r > 0.0).collect();
    let hi = pos.iter().copied().fold(1.0f64, f64::max);
    let lo = pos.iter().copied().fold(1.0f64, f64::min);
    let width = (220 + 70 * n_s * n_sets.max(2) / 2).clamp(640, 2000) as u32;
    let root = SVGBackend::new(path, (width, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err(path))?;
    let x_range = 0f64..n_s as f64;
    let group = 0.8 / n_sets as f64;
    let labels: Vec<String> = order
        .iter()
        .map(|&i| format!("{} ({})", first.sensors[i].channel, first.sensors[i].axis))
        .collect();
    let bars = |r: &HarmonicRecord, k: usize| -> Vec<(f64, f64, f64)> {
        order
            .iter()
            .enumerate()
            .filter_map(|(j, &si)| {
                let v = r.sensors.get(si)?.ratio?;
                let x0 = j as f64 + 0.1 + group * k as f64;
                Some((x0, x0 + group, v))
            })
            .collect()
    };
    let set_name = |r: &HarmonicRecord| {
        if r.devices.is_empty() {
            "nominal".to_string()
        } else {
            r.devices.join("+")
        }
    };
    let x_desc = "sensor (axis)";
    let y_desc = "ratio with / without devices at N_b/rev";
    macro_rules! draw {
        ($chart:expr, $base:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .y_label_formatter(&|v: &f64| {
                    if log {
                        format!("{v:.0e}")
                    } else {
                        format!("{v:.2}")
                    }
                })
                .x_desc(x_desc)
                .y_desc(y_desc)
                .label_style((FAMILY, 13))
                .draw()
                .map_err(plot_err(path))?;
            let label_style =
                TextStyle::from((FAMILY, 12).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
            for (j, l) in labels.iter().enumerate() {
                let (px, py) = chart.backend_coord(&(j as f64 + 0.5, $base));
                root.draw(&Text::new(l.clone(), (px, py + 6), label_style.clone()))
                    .map_err(plot_err(path))?;
            }
            chart
                .draw_series(LineSeries::new(
                    [(0.0, 1.0), (n_s as f64, 1.0)],
                    BLACK.stroke_width(1),
                ))
                .map_err(plot_err(path))?;
            for (k, r) in records.iter().enumerate() {
                let colour = SET_COLOURS[k % SET_COLOURS.len()];
                chart
                    .draw_series(
                        bars(r, k).into_iter().map(|(x0, x1, v)| {
                            Rectangle::new([(x0, $base), (x1, v)], colour.filled())
                        }),
                    )
                    .map_err(plot_err(path))?
                    .label(set_name(r))
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font((FAMILY, 13))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(plot_err(path))?;
        }};
    }
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(title, (FAMILY, 18))
        .margin(12)
        .x_label_area_size(46)
        .y_label_area_size(80);
    if log {
        let y0 = lo / 2.0;
        let chart = builder
            .build_cartesian_2d(x_range, (y0..hi * 2.0).log_scale())
            .map_err(plot_err(path))?;
        draw!(chart, y0);
    } else {
        let chart = builder
            .build_cartesian_2d(x_range, 0.0..hi * 1.15)
            .map_err(plot_err(path))?;
        draw!(chart, 0.0);
    }
    root.present().map_err(plot_err(path))?;
    Ok(())
}

/// Sensor indices of a record ordered by axis x, y, z, then the others (stable).
pub fn sensor_order(r: &HarmonicRecord) -> Vec<usize> {
    let rank = |a: &str| match a {
        "x" => 0,
        "y" => 1,
        "z" => 2,
        _ => 3,
    };
    let mut order: Vec<usize> = (0..r.sensors.len()).collect();
    order.sort_by_key(|&i| rank(&r.sensors[i].axis));
    order
}

fn unit_label(q: Quantity) -> &'static str {
    match q {
        Quantity::Force => "N",
        Quantity::Moment => "N·m",
        Quantity::Displacement => "m",
        Quantity::Velocity => "m/s",
        Quantity::Acceleration => "m/s²",
        Quantity::Rotation => "rad",
        Quantity::AngularVelocity => "rad/s",
        Quantity::AngularAcceleration => "rad/s²",
        Quantity::Signal => "1",
    }
}

/// Curves of |response| versus frequency (log–log) for one load case of a sweep: one panel per
/// channel, the nominal configuration in black and each device set in its colour; a dashed
/// vertical line at N_b/rev.
pub fn sweep_chart(
    path: &Path,
    title: &str,
    data: &SweepData,
    load_case: &str,
    nb_per_rev_hz: f64,
) -> Result<()> {
    register()?;
    let mut channels: Vec<&str> = Vec::new();
    let mut configs: Vec<&str> = Vec::new();
    for c in data.curves.iter().filter(|c| c.load_case == load_case) {
        if !channels.contains(&c.channel.as_str()) {
            channels.push(&c.channel);
        }
        if !configs.contains(&c.devices.as_str()) {
            configs.push(&c.devices);
        }
    }
    if channels.is_empty() || data.freq_hz.is_empty() {
        return Ok(());
    }
    let panel_h = 300u32;
    let root =
        SVGBackend::new(path, (820, 40 + panel_h * channels.len() as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err(path))?;
    let root = root.titled(title, (FAMILY, 18)).map_err(plot_err(path))?;
    let panels = root.split_evenly((channels.len(), 1));
    let f_lo = data.freq_hz[0];
    let f_hi = *data.freq_hz.last().unwrap_or(&f_lo);
    let f_hi = if f_hi > f_lo { f_hi } else { f_lo * 1.01 };
    for (panel, ch) in panels.iter().zip(&channels) {
        sweep_panel(
            panel,
            path,
            data,
            load_case,
            ch,
            &configs,
            (f_lo, f_hi),
            nb_per_rev_hz,
        )?;
    }
    root.present().map_err(plot_err(path))?;
    Ok(())
}

fn sweep_panel(
    panel: &DrawingArea<SVGBackend<'_>, Shift>,
    path: &Path,
    data: &SweepData,
    load_case: &str,
    channel: &str,
    configs: &[&str],
    (f_lo, f_hi): (f64, f64),
    nb_per_rev_hz: f64,
) -> Result<()> {
    let curves: Vec<_> = data
        .curves
        .iter()
        .filter(|c| c.load_case == load_case && c.channel == channel)
        .collect();
    let mags = curves
        .iter()
        .flat_map(|c| c.values.iter().map(|v| v.norm()))
        .filter(|m| *m > 0.0 && m.is_finite());
    let (lo, hi) = mags.fold((f64::INFINITY, 0.0f64), |(lo, hi), m| {
        (lo.min(m), hi.max(m))
    });
    let (lo, hi) = if hi > 0.0 {
        (lo / 2.0, hi * 2.0)
    } else {
        (1e-12, 1.0)
    };
    let unit = curves.first().map_or("1", |c| unit_label(c.quantity));
    let mut chart = ChartBuilder::on(panel)
        .margin(10)
        .margin_right(28)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d((f_lo..f_hi).log_scale(), (lo..hi).log_scale())
        .map_err(plot_err(path))?;
    chart
        .configure_mesh()
        .x_desc("frequency (Hz)")
        .y_desc(format!("|{channel}| ({unit})"))
        .y_label_formatter(&|v| format!("{v:.1e}"))
        .label_style((FAMILY, 12))
        .draw()
        .map_err(plot_err(path))?;
    if nb_per_rev_hz > f_lo && nb_per_rev_hz < f_hi {
        chart
            .draw_series(DashedLineSeries::new(
                [(nb_per_rev_hz, lo), (nb_per_rev_hz, hi)],
                6,
                4,
                RGBColor(0x80, 0x80, 0x80).stroke_width(1),
            ))
            .map_err(plot_err(path))?
            .label(format!("N_b/rev = {nb_per_rev_hz:.2} Hz"))
            .legend(|(x, y)| {
                PathElement::new(
                    [(x, y), (x + 16, y)],
                    RGBColor(0x80, 0x80, 0x80).stroke_width(1),
                )
            });
    }
    // Later curves are drawn thinner so that coinciding curves stay visible.
    let mut k_set = 0u32;
    for cfg in configs {
        let (colour, width) = if *cfg == "nominal" {
            (BLACK, 4)
        } else {
            let c = SET_COLOURS[k_set as usize % SET_COLOURS.len()];
            k_set += 1;
            (c, 4u32.saturating_sub(k_set).max(1))
        };
        let Some(c) = curves.iter().find(|c| c.devices == *cfg) else {
            continue;
        };
        let points = data
            .freq_hz
            .iter()
            .zip(&c.values)
            .map(|(f, v)| (*f, v.norm()))
            .filter(|(_, m)| *m > 0.0 && m.is_finite());
        chart
            .draw_series(LineSeries::new(points, colour.stroke_width(width)))
            .map_err(plot_err(path))?
            .label(cfg.to_string())
            .legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(width))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FAMILY, 12))
        .position(SeriesLabelPosition::LowerLeft)
        .draw()
        .map_err(plot_err(path))?;
    Ok(())
}

/// Every plot of a run: `<analysis>-<load_case>.svg` for each harmonic analysis (bar chart) and
/// each sweep (curves). Returns the file names written.
pub(crate) fn write_plots(
    w: &mut crate::ResultWriter,
    summary: &rotorvib_assembly::Summary,
    sweeps: &[SweepData],
) -> crate::Result<Vec<String>> {
    let plot = |name: &str| {
        let name = name.to_string();
        move |reason: String| crate::Error::Plot { name, reason }
    };
    let mut written = Vec::new();
    for a in &summary.analyses {
        if let Some(records) = &a.records {
            let cases: BTreeSet<&str> = records.iter().map(|r| r.load_case.as_str()).collect();
            for lc in cases {
                let rs: Vec<&HarmonicRecord> =
                    records.iter().filter(|r| r.load_case == lc).collect();
                let name = plot_file_name(&a.name, lc);
                let title = format!(
                    "{}: {lc}, N_b/rev = {:.2} Hz",
                    a.name,
                    rs.first().map_or(0.0, |r| r.freq_hz)
                );
                let p = w.path(&name)?;
                harmonic_chart(&p, &title, &rs).map_err(plot(&name))?;
                written.push(name);
            }
        }
    }
    for a in &summary.analyses {
        if let Some(study) = &a.study {
            let title = crate::histogram::study_plot_title(&a.name, study);
            let p = w.path(&study.plot)?;
            crate::histogram::study_histogram(&p, &title, study).map_err(plot(&study.plot))?;
            written.push(study.plot.clone());
        }
    }
    for s in sweeps {
        let mut cases: Vec<&str> = Vec::new();
        for c in &s.curves {
            if !cases.contains(&c.load_case.as_str()) {
                cases.push(&c.load_case);
            }
        }
        for lc in cases {
            let name = plot_file_name(&s.analysis, lc);
            let title = format!("{}: {lc}", s.analysis);
            let p = w.path(&name)?;
            sweep_chart(&p, &title, s, lc, summary.rotor.nb_per_rev_hz).map_err(plot(&name))?;
            written.push(name);
        }
    }
    Ok(written)
}
