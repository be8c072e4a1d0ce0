//! PNG figures of a prediction or a sweep (the paper's figs. 9–13 as plots a user can look at):
//! maximum height and mean vertical velocity of the levitated dust against time, and the
//! levitated count per height band at snapshot instants. The font is embedded (DejaVu Sans), so
//! plotting needs nothing installed.

use std::path::Path;
use std::sync::Once;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::predict::Prediction;

const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn font() {
    REGISTER.call_once(|| {
        // The embedded font is valid; if registration fails plots simply lack text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

type PlotResult = Result<(), Box<dyn std::error::Error>>;

const COLOURS: [RGBColor; 12] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(0, 0, 128),
    RGBColor(0, 0, 0),
];

type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws each series as a labelled line in the palette's colours.
fn draw_lines(chart: &mut Chart<'_, '_>, series: &[Series]) -> PlotResult {
    for (i, s) in series.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(2)))?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    Ok(())
}

/// One curve: label and (x, y) points.
pub struct Series {
    /// Legend.
    pub label: String,
    /// Points.
    pub points: Vec<(f64, f64)>,
}

/// A line chart of several series.
pub fn lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> PlotResult {
    font();
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in series {
        for &(x, y) in &s.points {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 26))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 16))
        .draw()?;
    draw_lines(&mut chart, series)?;
    if series.len() > 1 || series.first().is_some_and(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// Count per height band as step curves (count on x, height on y, as the paper draws them).
pub fn histograms(path: &Path, title: &str, series: &[Series]) -> PlotResult {
    lines(
        path,
        title,
        "levitated grains per band",
        "height above surface (mm)",
        series,
    )
}

/// The three figures of one prediction, into `dir`.
pub fn prediction_figures(dir: &Path, p: &Prediction, label: &str) -> PlotResult {
    let t = &p.time_s;
    lines(
        &dir.join("max_height.png"),
        &format!("Maximum height of levitated dust ({label})"),
        "time after first contact (s)",
        "max height (mm)",
        &[Series {
            label: String::new(),
            points: t
                .iter()
                .zip(&p.max_height_series_m)
                .map(|(a, b)| (*a, b * 1e3))
                .collect(),
        }],
    )?;
    lines(
        &dir.join("mean_vz.png"),
        &format!("Mean vertical velocity of levitated dust ({label})"),
        "time after first contact (s)",
        "mean vz (m/s)",
        &[Series {
            label: String::new(),
            points: t
                .iter()
                .zip(&p.mean_vz_mps)
                .map(|(a, b)| (*a, *b))
                .collect(),
        }],
    )?;
    lines(
        &dir.join("levitated_count.png"),
        &format!("Levitated grains ({label})"),
        "time after first contact (s)",
        "grains",
        &[Series {
            label: String::new(),
            points: t
                .iter()
                .zip(&p.levitated_count)
                .map(|(a, b)| (*a, *b as f64))
                .collect(),
        }],
    )?;
    histograms(
        &dir.join("count_vs_height.png"),
        &format!("Levitated grains per height band ({label})"),
        &p.snapshots
            .iter()
            .enumerate()
            .map(|(i, h)| Series {
                label: if i + 1 == p.snapshots.len() {
                    format!("t = {:.3} s (peak count)", h.time_s)
                } else {
                    format!("t = {:.3} s", h.time_s)
                },
                points: step_points(h),
            })
            .collect::<Vec<_>>(),
    )
}

/// A histogram as a step curve (count, height in mm).
pub fn step_points(h: &crate::stats::Histogram) -> Vec<(f64, f64)> {
    let mut pts = Vec::new();
    for (b, c) in h.band_bottom_m.iter().zip(&h.count) {
        pts.push((*c as f64, b * 1e3));
        pts.push((*c as f64, (b + h.band_m) * 1e3));
    }
    pts
}

/// A stress–strain figure: deviator (kPa) against axial strain (%) for each run, with the lab
/// curve's reference points drawn as circles.
pub fn stress_strain(
    path: &Path,
    title: &str,
    runs: &[Series],
    lab_label: &str,
    lab_points: &[[f64; 2]],
) -> PlotResult {
    font();
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let all = runs
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .chain(lab_points.iter().map(|p| (100.0 * p[0], p[1])));
    let (mut x1, mut y0, mut y1) = (0.0f64, 0.0f64, 1.0f64);
    for (x, y) in all {
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 26))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x1.max(1e-3) * 1.02, y0..y1 * 1.1)?;
    chart
        .configure_mesh()
        .x_desc("axial strain, %")
        .y_desc("deviator stress, kPa")
        .label_style(("sans-serif", 16))
        .draw()?;
    draw_lines(&mut chart, runs)?;
    if !lab_points.is_empty() {
        chart
            .draw_series(
                lab_points
                    .iter()
                    .map(|p| Circle::new((100.0 * p[0], p[1]), 6, BLACK.filled())),
            )?
            .label(lab_label.to_string())
            .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .draw()?;
    root.present()?;
    Ok(())
}
