//! Figures: a small declarative description ([`Figure`] → [`Panel`] → [`Series`]) rendered
//! identically to SVG (for the HTML report) and PNG (with the embedded DejaVu Sans font, so text
//! renders on a machine without system fonts).
//!
//! Long logs are reduced for plotting with [`decimate_minmax`], which keeps each bucket's
//! minimum and maximum, so peaks survive and a 40 000-sample run draws as ~2 000 points.

use std::ops::Range;
use std::path::Path;
use std::sync::Once;

use anyhow::{anyhow, Result};
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor;

/// DejaVu Sans, embedded so PNG text needs no system font (licence in `assets/`).
pub static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

static FONT_INIT: Once = Once::new();

/// Registers the embedded font as `sans-serif` for plotters (idempotent).
pub fn register_fonts() {
    FONT_INIT.call_once(|| {
        // The embedded font is a valid TTF; a failure would only disable PNG text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, DEJAVU_SANS);
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, DEJAVU_SANS);
    });
}

/// How a line is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    /// A solid line.
    Solid,
    /// A dashed line (references, true values, bounds).
    Dashed,
}

/// One curve of a panel.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend label (empty: not in the legend).
    pub label: String,
    /// Line colour.
    pub color: RGBColor,
    /// Solid or dashed.
    pub dash: Dash,
    /// Line width, px.
    pub width: u32,
    /// The points `(x, y)` in the panel's units.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A solid series of width 1 px.
    pub fn line(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            color,
            dash: Dash::Solid,
            width: 1,
            points,
        }
    }

    /// A dashed series of width 2 px.
    pub fn dashed(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self {
            dash: Dash::Dashed,
            width: 2,
            ..Self::line(label, color, points)
        }
    }

    /// The same series with another width.
    pub fn with_width(mut self, width: u32) -> Self {
        self.width = width;
        self
    }
}

/// One set of axes.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Caption above the axes.
    pub title: String,
    /// x-axis label with unit, e.g. `"t (s)"`.
    pub x_label: String,
    /// y-axis label with unit, e.g. `"e_s (µm)"`.
    pub y_label: String,
    /// Logarithmic y axis (non-positive values are dropped).
    pub log_y: bool,
    /// The curves.
    pub series: Vec<Series>,
}

impl Panel {
    /// A linear panel with no series yet.
    pub fn new(title: impl Into<String>, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            log_y: false,
            series: Vec::new(),
        }
    }

    /// The same panel with a logarithmic y axis.
    pub fn log(mut self) -> Self {
        self.log_y = true;
        self
    }

    /// Adds a series.
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
}

/// A figure: a title and a grid of panels, filled row by row.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File stem, e.g. `"fig05_s1_pd"`.
    pub name: String,
    /// Title drawn at the top.
    pub title: String,
    /// The panels.
    pub panels: Vec<Panel>,
    /// Number of panel columns.
    pub columns: usize,
    /// Size of one panel, px.
    pub panel_px: (u32, u32),
}

impl Figure {
    /// Overall size in pixels.
    pub fn size_px(&self) -> (u32, u32) {
        let cols = self.columns.max(1);
        let rows = self.panels.len().div_ceil(cols).max(1);
        (
            self.panel_px.0 * cols as u32,
            self.panel_px.1 * rows as u32 + TITLE_PX,
        )
    }

    /// Renders to an SVG document.
    pub fn to_svg(&self) -> Result<String> {
        register_fonts();
        let mut s = String::new();
        {
            let root = SVGBackend::with_string(&mut s, self.size_px()).into_drawing_area();
            self.draw(&root)?;
            root.present()
                .map_err(|e| anyhow!("SVG rendering failed: {e}"))?;
        }
        Ok(s)
    }

    /// Renders to a PNG file.
    pub fn write_png(&self, path: &Path) -> Result<()> {
        register_fonts();
        let root = BitMapBackend::new(path, self.size_px()).into_drawing_area();
        self.draw(&root)?;
        root.present()
            .map_err(|e| anyhow!("PNG rendering of {} failed: {e}", path.display()))?;
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing {}: {e}", self.name);
        root.fill(&WHITE).map_err(err)?;
        let (w, _) = self.size_px();
        let (top, body) = root.split_vertically(TITLE_PX);
        top.draw(&Text::new(
            self.title.clone(),
            (w as i32 / 2, 8),
            ("sans-serif", 22)
                .into_font()
                .color(&BLACK)
                .pos(text_anchor::Pos::new(
                    text_anchor::HPos::Center,
                    text_anchor::VPos::Top,
                )),
        ))
        .map_err(err)?;
        let cols = self.columns.max(1);
        let rows = self.panels.len().div_ceil(cols).max(1);
        let areas = body.split_evenly((rows, cols));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            draw_panel(area, panel).map_err(|e| anyhow!("{}: {e}", self.name))?;
        }
        Ok(())
    }
}

/// Height of the figure title band, px.
const TITLE_PX: u32 = 40;

fn data_ranges(p: &Panel) -> (Range<f64>, Range<f64>) {
    let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
    let mut yr = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &p.series {
        for &(x, y) in &s.points {
            if !x.is_finite() || !y.is_finite() || (p.log_y && y <= 0.0) {
                continue;
            }
            xr = (xr.0.min(x), xr.1.max(x));
            yr = (yr.0.min(y), yr.1.max(y));
        }
    }
    if !xr.0.is_finite() {
        xr = (0.0, 1.0);
    }
    if xr.1 <= xr.0 {
        xr.1 = xr.0 + 1.0;
    }
    if !yr.0.is_finite() {
        yr = if p.log_y { (1.0, 10.0) } else { (-1.0, 1.0) };
    }
    let yr = if p.log_y {
        let (lo, hi) = if yr.1 <= yr.0 * 1.01 {
            (yr.0 / 2.0, yr.1 * 2.0)
        } else {
            (yr.0, yr.1)
        };
        (lo / 1.3)..(hi * 1.3)
    } else {
        let span = yr.1 - yr.0;
        let pad = if span > 0.0 {
            0.06 * span
        } else {
            0.5 * yr.0.abs().max(1.0)
        };
        (yr.0 - pad)..(yr.1 + pad)
    };
    (xr.0..xr.1, yr)
}

/// Formats an axis value with up to four significant digits and no trailing noise.
pub fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.1e}");
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<()> {
    let (xr, yr) = data_ranges(p);
    let mut b = ChartBuilder::on(area);
    b.caption(&p.title, ("sans-serif", 17))
        .margin(8)
        .margin_right(18)
        .x_label_area_size(42)
        .y_label_area_size(78);
    if p.log_y {
        let chart = b
            .build_cartesian_2d(xr, yr.log_scale())
            .map_err(|e| anyhow!("{e}"))?;
        finish_chart(chart, p)
    } else {
        let chart = b.build_cartesian_2d(xr, yr).map_err(|e| anyhow!("{e}"))?;
        finish_chart(chart, p)
    }
}

fn finish_chart<'a, DB, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, Y>>,
    p: &Panel,
) -> Result<()>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_labels(8)
        .y_labels(6)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(246, 246, 246))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()
        .map_err(err)?;
    let mut labelled = false;
    for s in &p.series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!p.log_y || *y > 0.0))
            .collect();
        let style = ShapeStyle::from(&s.color).stroke_width(s.width);
        let color = s.color;
        let width = s.width;
        let anno = match s.dash {
            Dash::Solid => chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(err)?,
            Dash::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                .map_err(err)?,
        };
        if !s.label.is_empty() {
            labelled = true;
            anno.label(s.label.as_str()).legend(move |(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 22, y)],
                    ShapeStyle::from(&color).stroke_width(width.max(2)),
                )
            });
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.7))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Reduces `(x, y)` to at most about `2·buckets` points: for each of `buckets` equal slices of
/// the samples it keeps the minimum and the maximum, in time order, so peaks stay visible.
pub fn decimate_minmax(x: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n <= 2 * buckets.max(1) {
        return x.iter().copied().zip(y.iter().copied()).take(n).collect();
    }
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for b in 0..buckets {
        let (i0, i1) = (b * n / buckets, ((b + 1) * n / buckets).min(n));
        if i0 >= i1 {
            continue;
        }
        let (mut imin, mut imax) = (i0, i0);
        for i in i0..i1 {
            if y[i] < y[imin] {
                imin = i;
            }
            if y[i] > y[imax] {
                imax = i;
            }
        }
        let (a, c) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push((x[a], y[a]));
        if c != a {
            out.push((x[c], y[c]));
        }
    }
    out
}

/// The running maximum of `|y|` over consecutive windows of `window` samples, as a step-free
/// curve `(window centre time, max |y|)`: an error's envelope, for log-scale comparisons.
pub fn envelope(x: &[f64], y: &[f64], window: usize) -> Vec<(f64, f64)> {
    let w = window.max(1);
    x.chunks(w)
        .zip(y.chunks(w))
        .map(|(xs, ys)| {
            let m = ys.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            (xs[xs.len() / 2], m)
        })
        .collect()
}

/// Scales a slice by `k` (for unit conversion to µm, mm).
pub fn scaled(v: &[f64], k: f64) -> Vec<f64> {
    v.iter().map(|x| x * k).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_extremes() {
        let x: Vec<f64> = (0..40_000).map(|i| i as f64 * 5e-4).collect();
        let mut y: Vec<f64> = x.iter().map(|t| t.sin()).collect();
        y[12_345] = 42.0;
        let d = decimate_minmax(&x, &y, 800);
        assert!(d.len() <= 1600);
        assert!(d.iter().any(|p| p.1 == 42.0));
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(0.30000000000000004), "0.3");
        assert_eq!(tick(1500.0), "1500");
        assert_eq!(tick(-12.5), "-12.5");
        assert_eq!(tick(2.5e-6), "2.5e-6");
    }

    #[test]
    fn renders_svg_and_png_with_text() {
        let fig = Figure {
            name: "t".into(),
            title: "A test figure".into(),
            panels: vec![
                Panel::new("errors", "t (s)", "e_s (µm)").with(Series::line(
                    "PD",
                    RGBColor(31, 119, 180),
                    vec![(0.0, 1.0), (1.0, -1.0)],
                )),
                Panel::new("log", "t (s)", "|e| (µm)")
                    .log()
                    .with(Series::dashed(
                        "bound",
                        BLACK,
                        vec![(0.0, 1.0), (1.0, 100.0)],
                    )),
            ],
            columns: 1,
            panel_px: (400, 250),
        };
        let svg = fig.to_svg().unwrap();
        assert!(svg.contains("<svg") && svg.contains("e_s (µm)") && svg.contains("PD"));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.png");
        fig.write_png(&p).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
    }
}
