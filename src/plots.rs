//! SVG figures of a [`Comparison`] in the style of the paper's Fig. 4: accuracy and attempts
//! scatters (model against human, one labelled point per level, identity line) and a grid of
//! cumulative solution curves. Native only: plotters is not a wasm dependency.

use crate::compare::{Comparison, CURVE_LEN};
use crate::fingerprint::ModelComparison;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct PlotError {
    pub path: String,
    pub message: String,
}

/// Writes `accuracy.svg`, `attempts.svg` and `curves.svg` into `dir` (created if missing) and
/// returns their paths.
pub fn write_all(cmp: &Comparison, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(dir).map_err(|e| PlotError { path: dir.display().to_string(), message: e.to_string() })?;
    let acc: Vec<_> =
        cmp.levels.iter().map(|(k, s)| (k.as_str(), 100.0 * s.human_accuracy, 100.0 * s.model_accuracy)).collect();
    let att: Vec<_> = cmp.levels.iter().map(|(k, s)| (k.as_str(), s.human_attempts, s.model_attempts)).collect();
    let max_att = att.iter().flat_map(|p| [p.1, p.2]).fold(10.0f64, f64::max).ceil();
    let paths = [dir.join("accuracy.svg"), dir.join("attempts.svg"), dir.join("curves.svg")];
    let title = |what: &str, r: Option<f64>| match r {
        Some(r) => format!("{what}: r = {r:.2}"),
        None => format!("{what}: r undefined"),
    };
    scatter(&paths[0], &title("Accuracy", cmp.accuracy.r), "Human accuracy (%)", "Model accuracy (%)", 100.0, &acc)?;
    scatter(&paths[1], &title("Attempts", cmp.attempts.r), "Human placements", "Model placements", max_att, &att)?;
    curves(&paths[2], cmp)?;
    Ok(paths.to_vec())
}

fn err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError { path: path.display().to_string(), message: e.to_string() }
}

/// `fingerprint.svg` in `dir`: model against reference, one labelled point per level, for the
/// solve rate, the first-placement solve rate, mean attempts and the share of exact repeats.
pub fn write_fingerprint(cmp: &ModelComparison, dir: &Path) -> Result<PathBuf, PlotError> {
    std::fs::create_dir_all(dir).map_err(|e| PlotError { path: dir.display().to_string(), message: e.to_string() })?;
    let path = dir.join("fingerprint.svg");
    let e = err(&path);
    let root = SVGBackend::new(&path, (1280, 1280)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let cells = root.split_evenly((2, 2));
    type Get = fn(&crate::fingerprint::LevelPrint) -> f64;
    let stats: [(&str, Get, f64); 4] = [
        ("solve", |p| p.solve, 1.0),
        ("first", |p| p.first, 1.0),
        ("attempts", |p| p.attempts, 10.0),
        ("repeat", |p| p.repeat, 1.0),
    ];
    for ((name, get, max), cell) in stats.iter().zip(&cells) {
        let pts: Vec<_> = cmp.levels.iter().map(|(k, [m, r])| (k.as_str(), get(r), get(m))).collect();
        let title = match cmp.fits.get(*name).and_then(|f| f.r) {
            Some(r) => format!("{name}: r = {r:.2}"),
            None => format!("{name}: r undefined"),
        };
        scatter_on(cell, &e, &title, "reference", "model", *max, &pts)?;
    }
    root.present().map_err(&e)?;
    drop(root);
    Ok(dir.join("fingerprint.svg"))
}

fn scatter(path: &Path, title: &str, xd: &str, yd: &str, max: f64, pts: &[(&str, f64, f64)]) -> Result<(), PlotError> {
    let e = err(path);
    let root = SVGBackend::new(path, (640, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    scatter_on(&root, &e, title, xd, yd, max, pts)?;
    root.present().map_err(&e)
}

fn scatter_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    e: &impl Fn(DrawingAreaErrorKind<DB::ErrorType>) -> PlotError,
    title: &str,
    xd: &str,
    yd: &str,
    max: f64,
    pts: &[(&str, f64, f64)],
) -> Result<(), PlotError> {
    let fmt = |v: &f64| if max <= 1.0 { format!("{v:.1}") } else { format!("{v:.0}") };
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 24))
        .margin(20)
        .margin_right(70)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..max, 0.0..max)
        .map_err(e)?;
    chart.configure_mesh().x_desc(xd).y_desc(yd).x_label_formatter(&fmt).y_label_formatter(&fmt).draw().map_err(e)?;
    chart.draw_series(LineSeries::new([(0.0, 0.0), (max, max)], BLACK.mix(0.4))).map_err(e)?;
    chart
        .draw_series(pts.iter().map(|&(name, x, y)| {
            EmptyElement::at((x, y))
                + Circle::new((0, 0), 4, BLUE.filled())
                + Text::new(name.to_string(), (5, -12), ("sans-serif", 11))
        }))
        .map_err(e)?;
    Ok(())
}

fn curves(path: &Path, cmp: &Comparison) -> Result<(), PlotError> {
    let e = err(path);
    let cols = 5usize;
    let rows = cmp.levels.len().div_ceil(cols).max(1);
    let root = SVGBackend::new(path, (cols as u32 * 240, rows as u32 * 200 + 40)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (top, body) = root.split_vertically(40);
    top.titled("Cumulative solution rate by placement (red: human, blue: model)", ("sans-serif", 20)).map_err(&e)?;
    let cells = body.split_evenly((rows, cols));
    for ((name, s), cell) in cmp.levels.iter().zip(&cells) {
        let mut chart = ChartBuilder::on(cell)
            .caption(name, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(22)
            .y_label_area_size(30)
            .build_cartesian_2d(0.0..CURVE_LEN as f64, 0.0..1.0)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_labels(6)
            .y_labels(3)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.1}"))
            .disable_mesh()
            .draw()
            .map_err(&e)?;
        // Start each curve at (0, 0): nobody has solved before the first placement.
        let line = |c: &[f64]| -> Vec<(f64, f64)> {
            std::iter::once((0.0, 0.0)).chain(c.iter().enumerate().map(|(k, &v)| ((k + 1) as f64, v))).collect()
        };
        chart.draw_series(LineSeries::new(line(&s.human_curve), RED.stroke_width(2))).map_err(&e)?;
        chart.draw_series(LineSeries::new(line(&s.model_curve), BLUE.stroke_width(2))).map_err(&e)?;
    }
    root.present().map_err(&e)
}
