//! The histogram plot of a design study: PI of its samples in equal bins.

use crate::plots::{FAMILY, SET_COLOURS, register};
use plotters::prelude::*;
use rotorvib_assembly::study::StudySummary;
use std::path::Path;

/// The title of a study's histogram plot.
pub fn study_plot_title(name: &str, study: &StudySummary) -> String {
    format!(
        "{name}: PI of {} samples ({}, {})",
        study.rows,
        study.plan.method.name(),
        study.plan.analysis
    )
}

/// A bar per bin of `study.histogram` (PI, percent, on x; samples on y), with the PI = 0 line
/// and, where the study gives one, the PI limit.
///
/// # Errors
/// The drawing backend's error, in words.
pub fn study_histogram(path: &Path, title: &str, study: &StudySummary) -> Result<(), String> {
    register()?;
    let h = &study.histogram;
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let (lo, hi) = (h.edges[0], h.edges[h.edges.len() - 1]);
    let top = h.counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
    let root = SVGBackend::new(path, (800, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FAMILY, 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(56)
        .build_cartesian_2d(lo..hi, 0f64..top)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_desc("PI, % (J/J0 - 1)")
        .y_desc(format!("samples (of {})", study.rows))
        .label_style((FAMILY, 13))
        .draw()
        .map_err(|e| err(&e))?;
    let bars = h.counts.iter().enumerate().map(|(k, &c)| {
        Rectangle::new(
            [(h.edges[k], 0.0), (h.edges[k + 1], c as f64)],
            SET_COLOURS[0].mix(0.7).filled(),
        )
    });
    chart.draw_series(bars).map_err(|e| err(&e))?;
    let mut marks = vec![(0.0, BLACK)];
    if let Some(l) = study.plan.pi_limit_percent {
        marks.push((l, SET_COLOURS[1]));
    }
    for (x, colour) in marks {
        if x >= lo && x <= hi {
            chart
                .draw_series(LineSeries::new(
                    [(x, 0.0), (x, top)],
                    colour.stroke_width(2),
                ))
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
