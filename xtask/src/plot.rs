//! Figures with plotters: grids of line plots and heat maps, written as PNG and SVG.
//!
//! Text is drawn with the embedded DejaVu Sans font (`assets/DejaVuSans.ttf`, license in
//! `assets/DejaVuSans-LICENSE.txt`) through plotters' `ab_glyph` feature, so no system font
//! library is needed.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// Colour of observed (training) data.
pub const OBSERVED: RGBColor = RGBColor(31, 90, 200);
/// Colour of the model's output.
pub const MODEL: RGBColor = RGBColor(210, 30, 30);
/// Further colours for plots with more series (green, orange, purple, grey).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 90, 200),
    RGBColor(210, 30, 30),
    RGBColor(40, 150, 60),
    RGBColor(230, 140, 20),
    RGBColor(130, 60, 170),
    RGBColor(110, 110, 110),
];

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Registers the embedded font as `sans-serif` (once per process).
fn register_font() {
    REGISTER.call_once(|| {
        // The font is a valid TTF shipped with the crate; failure would be a build defect.
        if plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            eprintln!("xtask: warning: the embedded font could not be registered");
        }
    });
}

/// One line of a line plot.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates (same length as `x`).
    pub y: Vec<f64>,
    /// Line colour.
    pub color: RGBColor,
    /// Line width in pixels.
    pub width: u32,
}

impl Series {
    /// A series over x = 0, 1, 2, ... .
    pub fn indexed(label: impl Into<String>, y: Vec<f64>, color: RGBColor) -> Self {
        let x = (0..y.len()).map(|i| i as f64).collect();
        Series {
            label: label.into(),
            x,
            y,
            color,
            width: 2,
        }
    }

    /// A series with explicit abscissae.
    pub fn xy(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, color: RGBColor) -> Self {
        Series {
            label: label.into(),
            x,
            y,
            color,
            width: 2,
        }
    }
}

/// A line plot: several series on shared axes.
#[derive(Clone, Debug, Default)]
pub struct LinePlot {
    /// Caption above the plot.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Vertical marker lines (e.g. the end of the training data), with their colour.
    pub vlines: Vec<f64>,
    /// Horizontal marker lines (e.g. a tolerance band).
    pub hlines: Vec<f64>,
}

/// A matrix drawn as coloured cells with its numbers.
#[derive(Clone, Debug, Default)]
pub struct HeatMap {
    /// Caption above the map.
    pub title: String,
    /// Row labels (top to bottom).
    pub rows: Vec<String>,
    /// Column labels (left to right).
    pub cols: Vec<String>,
    /// Row-major values, `rows.len() * cols.len()`.
    pub values: Vec<f64>,
    /// Label under the columns (e.g. "to part r").
    pub x_label: String,
    /// Label beside the rows (e.g. "from part m").
    pub y_label: String,
}

/// A panel of a figure grid.
#[derive(Clone, Debug)]
pub enum Panel {
    /// A line plot.
    Lines(LinePlot),
    /// A heat map.
    Heat(HeatMap),
    /// Nothing (an empty cell of the grid).
    Empty,
}

/// A figure: a title and a grid of panels, row-major.
#[derive(Clone, Debug)]
pub struct Figure {
    /// Title across the top.
    pub title: String,
    /// Number of grid columns (rows follow from the panel count).
    pub columns: usize,
    /// The panels, row-major.
    pub panels: Vec<Panel>,
    /// Size of one panel in pixels (width, height).
    pub panel_size: (u32, u32),
}

impl Figure {
    /// Writes `<stem>.png` and `<stem>.svg`; returns both paths.
    pub fn save(&self, stem: &Path) -> Result<Vec<PathBuf>, String> {
        register_font();
        let columns = self.columns.max(1);
        let rows = self.panels.len().div_ceil(columns).max(1);
        let title_h = if self.title.is_empty() { 0 } else { 40 };
        let size = (
            self.panel_size.0 * columns as u32,
            self.panel_size.1 * rows as u32 + title_h,
        );
        let png = stem.with_extension("png");
        let svg = stem.with_extension("svg");
        {
            let root = BitMapBackend::new(&png, size).into_drawing_area();
            self.draw(&root, rows, columns, title_h)
                .map_err(|e| format!("drawing {}: {e}", png.display()))?;
            root.present()
                .map_err(|e| format!("writing {}: {e:?}", png.display()))?;
        }
        {
            let root = SVGBackend::new(&svg, size).into_drawing_area();
            self.draw(&root, rows, columns, title_h)
                .map_err(|e| format!("drawing {}: {e}", svg.display()))?;
            root.present()
                .map_err(|e| format!("writing {}: {e:?}", svg.display()))?;
        }
        Ok(vec![png, svg])
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        rows: usize,
        columns: usize,
        title_h: u32,
    ) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let body = if title_h > 0 {
            let (top, body) = root.split_vertically(title_h);
            top.titled(&self.title, ("sans-serif", 24)).map_err(err)?;
            body
        } else {
            root.clone()
        };
        let cells = body.split_evenly((rows, columns));
        for (panel, cell) in self.panels.iter().zip(cells.iter()) {
            match panel {
                Panel::Lines(p) => draw_lines(cell, p)?,
                Panel::Heat(h) => draw_heat(cell, h)?,
                Panel::Empty => {}
            }
        }
        Ok(())
    }
}

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Range of the finite values, widened a little (and made non-empty).
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn draw_lines<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plot: &LinePlot,
) -> Result<(), String> {
    let (x0, x1) = padded_range(plot.series.iter().flat_map(|s| s.x.iter().copied()));
    let (y0, y1) = padded_range(
        plot.series
            .iter()
            .flat_map(|s| s.y.iter().copied())
            .chain(plot.hlines.iter().copied()),
    );
    let mut chart = ChartBuilder::on(area)
        .caption(&plot.title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE.mix(0.0))
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .x_desc(&plot.x_label)
        .y_desc(&plot.y_label)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    for &v in &plot.vlines {
        chart
            .draw_series(LineSeries::new(
                [(v, y0), (v, y1)],
                BLACK.mix(0.4).stroke_width(1),
            ))
            .map_err(err)?;
    }
    for &h in &plot.hlines {
        chart
            .draw_series(LineSeries::new(
                [(x0, h), (x1, h)],
                BLACK.mix(0.4).stroke_width(1),
            ))
            .map_err(err)?;
    }
    let mut any_label = false;
    for s in &plot.series {
        let color = s.color;
        let style = color.stroke_width(s.width);
        let points: Vec<(f64, f64)> =
            s.x.iter()
                .zip(&s.y)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(&x, &y)| (x, y))
                .collect();
        let drawn = chart
            .draw_series(LineSeries::new(points, style))
            .map_err(err)?;
        if !s.label.is_empty() {
            any_label = true;
            drawn.label(&s.label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 12))
            .position(legend_corner(plot, (x0, x1), (y0, y1)))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// The corner of a line plot whose outer 40 % × 40 % holds the fewest data points, so that the
/// legend hides as little as it can (upper right on a tie).
fn legend_corner(plot: &LinePlot, x: (f64, f64), y: (f64, f64)) -> SeriesLabelPosition {
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let fraction = |v: f64, (lo, hi): (f64, f64)| (v - lo) / (hi - lo);
    let in_corner = |px: f64, py: f64, right: bool, upper: bool| {
        let (fx, fy) = (fraction(px, x), fraction(py, y));
        (if right { fx >= 0.6 } else { fx <= 0.4 }) && (if upper { fy >= 0.6 } else { fy <= 0.4 })
    };
    let mut best = (usize::MAX, SeriesLabelPosition::UpperRight);
    for (position, right, upper) in corners {
        let count = plot
            .series
            .iter()
            .flat_map(|s| s.x.iter().zip(&s.y))
            .filter(|(px, py)| px.is_finite() && py.is_finite())
            .filter(|(px, py)| in_corner(**px, **py, right, upper))
            .count();
        if count < best.0 {
            best = (count, position);
        }
    }
    best.1
}

/// Colour of a heat-map cell: white (low) to dark blue (high) on a log scale between the
/// matrix's smallest and largest positive values.
fn heat_color(value: f64, lo: f64, hi: f64) -> RGBColor {
    let t = if value > 0.0 && hi > lo {
        ((value.ln() - lo.ln()) / (hi.ln() - lo.ln())).clamp(0.0, 1.0)
    } else if value > 0.0 {
        1.0
    } else {
        0.0
    };
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(lerp(247.0, 8.0), lerp(251.0, 48.0), lerp(255.0, 107.0))
}

/// A tick label: at most two decimals, no trailing zeros, no negative zero.
fn tick(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// Formats a number with about three significant digits.
pub fn format_number(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if a == 0.0 {
        "0".to_string()
    } else if !(1e-3..1e4).contains(&a) {
        format!("{v:.2e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

fn draw_heat<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    map: &HeatMap,
) -> Result<(), String> {
    let (nr, nc) = (map.rows.len(), map.cols.len());
    if nr == 0 || nc == 0 || map.values.len() != nr * nc {
        return Err(format!(
            "heat map `{}`: {} values for {nr}×{nc} cells",
            map.title,
            map.values.len()
        ));
    }
    let positive = map.values.iter().copied().filter(|v| *v > 0.0);
    let lo = positive.clone().fold(f64::INFINITY, f64::min);
    let hi = positive.fold(0.0, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(&map.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..nc as f64, 0.0..nr as f64)
        .map_err(err)?;
    let cols = map.cols.clone();
    let rows = map.rows.clone();
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(nc * 2 + 1)
        .y_labels(nr * 2 + 1)
        .x_label_formatter(&|x| label_at(&cols, *x, false))
        .y_label_formatter(&|y| label_at(&rows, *y, true))
        .x_desc(&map.x_label)
        .y_desc(&map.y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    for i in 0..nr {
        for j in 0..nc {
            let v = map.values[i * nc + j];
            // Row 0 at the top.
            let y_top = (nr - i) as f64;
            let color = heat_color(v, lo, hi);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(j as f64, y_top), (j as f64 + 1.0, y_top - 1.0)],
                    color.filled(),
                )))
                .map_err(err)?;
            let luminance =
                0.299 * color.0 as f64 + 0.587 * color.1 as f64 + 0.114 * color.2 as f64;
            let text_color = if luminance < 128.0 { WHITE } else { BLACK };
            let style = TextStyle::from(("sans-serif", 16).into_font())
                .color(&text_color)
                .pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Center,
                ));
            chart
                .draw_series(std::iter::once(Text::new(
                    format_number(v),
                    (j as f64 + 0.5, y_top - 0.5),
                    style,
                )))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// The label for a tick at `x` if it falls on a cell centre (k + 0.5), else empty.
fn label_at(labels: &[String], x: f64, from_top: bool) -> String {
    let k = (x - 0.5).round();
    if (x - 0.5 - k).abs() > 1e-6 || k < 0.0 || k as usize >= labels.len() {
        return String::new();
    }
    let k = k as usize;
    let idx = if from_top { labels.len() - 1 - k } else { k };
    labels[idx].clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heat_colour_runs_from_white_to_dark_on_a_log_scale() {
        assert_eq!(heat_color(1.0, 1.0, 100.0), RGBColor(247, 251, 255));
        assert_eq!(heat_color(100.0, 1.0, 100.0), RGBColor(8, 48, 107));
        // Geometric midpoint maps to the colour midpoint.
        let mid = heat_color(10.0, 1.0, 100.0);
        assert_eq!(mid.0, ((247.0 + 8.0) / 2.0_f64).round() as u8);
    }

    #[test]
    fn cell_labels_appear_only_at_cell_centres() {
        let labels = vec!["a".to_string(), "b".to_string()];
        assert_eq!(label_at(&labels, 0.5, false), "a");
        assert_eq!(label_at(&labels, 1.5, false), "b");
        assert_eq!(label_at(&labels, 1.0, false), "");
        // Rows are drawn from the top: the lowest centre is the last row.
        assert_eq!(label_at(&labels, 0.5, true), "b");
    }

    #[test]
    fn numbers_keep_three_significant_digits() {
        assert_eq!(format_number(1.23456), "1.23");
        assert_eq!(format_number(0.012345), "0.012");
        assert_eq!(format_number(123.4), "123");
        assert_eq!(format_number(2.5e-5), "2.50e-5");
        assert_eq!(tick(-0.001), "0");
        assert_eq!(tick(2.50), "2.5");
        assert_eq!(tick(10.0), "10");
    }

    #[test]
    fn figure_writes_a_png_and_an_svg_with_text() {
        let dir = std::env::temp_dir().join(format!("xtask-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let y: Vec<f64> = (0..50).map(|i| (i as f64 * 0.2).sin()).collect();
        let fig = Figure {
            title: "test figure".into(),
            columns: 2,
            panel_size: (300, 240),
            panels: vec![
                Panel::Lines(LinePlot {
                    title: "sine".into(),
                    series: vec![Series::indexed("observed", y.clone(), OBSERVED)],
                    vlines: vec![25.0],
                    ..Default::default()
                }),
                Panel::Heat(HeatMap {
                    title: "matrix".into(),
                    rows: vec!["A".into(), "B".into()],
                    cols: vec!["A".into(), "B".into()],
                    values: vec![1.0, 0.01, 0.5, 1.0],
                    ..Default::default()
                }),
            ],
        };
        let paths = fig.save(&dir.join("fig")).unwrap();
        let png = std::fs::read(&paths[0]).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(&paths[1]).unwrap();
        assert!(svg.contains("<svg") && svg.contains("0.010") && svg.contains("sine"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
