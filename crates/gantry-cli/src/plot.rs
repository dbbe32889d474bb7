//! Figures: a small declarative description ([`Figure`] → [`Panel`] → [`Series`]) rendered by
//! plotters to SVG; the PNG is rasterised from that same SVG by resvg (anti-aliased, with the
//! embedded DejaVu Sans font loaded into usvg's font database), so both files show the same
//! picture on a machine without system fonts.
//!
//! Layout rules every figure gets: legends sit in a band beside (or, for long labels, below) the
//! plotting area, never on the data, with swatches drawn in the series' own dash style, and only
//! when a panel has two or more labelled series; a panel may fix its x range (time axes
//! `[0, T]`) and its y range (a grid sharing one scale); a length panel ([`Panel::length`])
//! takes its series in metres and picks nm, µm, mm or m from the data ([`length_unit`]); a log
//! axis writes all its tick labels in one style ([`log_ticks_scientific`]).
//!
//! Long logs are reduced for plotting with [`decimate_minmax`], which keeps each bucket's
//! minimum and maximum, so peaks survive and a 40 000-sample run draws as ~2 000 points.

use std::ops::Range;
use std::sync::Once;

use anyhow::{anyhow, Result};
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor;

/// DejaVu Sans, embedded so text renders without a system font (licence in `assets/`).
pub static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

static FONT_INIT: Once = Once::new();

/// Registers the embedded font as `sans-serif` for plotters' text measurement (idempotent).
pub fn register_fonts() {
    FONT_INIT.call_once(|| {
        // The embedded font is a valid TTF; a failure would only make label sizes approximate.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, DEJAVU_SANS);
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, DEJAVU_SANS);
    });
}

/// How a line is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    /// A solid line.
    Solid,
    /// A dashed line (references, true values, bounds, coinciding curves).
    Dashed,
    /// No line: a filled dot of radius `width` px per point (a scatter).
    Points,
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
    /// The points `(x, y)` in the panel's units (metres for a [`Panel::length`] panel).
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

    /// A scatter: a dot of radius 2 px per point, no line.
    pub fn points(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self {
            dash: Dash::Points,
            width: 2,
            ..Self::line(label, color, points)
        }
    }

    /// A dashed horizontal line at `y` over `[x0, x1]`.
    pub fn hline(label: impl Into<String>, color: RGBColor, y: f64, (x0, x1): (f64, f64)) -> Self {
        Self::dashed(label, color, vec![(x0, y), (x1, y)]).with_width(1)
    }

    /// The same series with another width.
    pub fn with_width(mut self, width: u32) -> Self {
        self.width = width;
        self
    }

    /// The same series dashed.
    pub fn with_dash(mut self, dash: Dash) -> Self {
        self.dash = dash;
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
    /// y-axis label with unit, e.g. `"force (N)"`; for a length panel the quantity only
    /// (`"e_x"`), the unit is appended when rendering.
    pub y_label: String,
    /// Logarithmic y axis (non-positive values are dropped).
    pub log_y: bool,
    /// The series are lengths in metres, drawn in the unit [`length_unit`] picks.
    pub length: bool,
    /// Fixed x range (e.g. `[0, T]` for time axes); `None`: the data's extent.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range in the series' units (metres for a length panel); `None`: the data's.
    pub y_range: Option<(f64, f64)>,
    /// Vertical marker lines `(x, label)`, e.g. the time of a disturbance step.
    pub markers: Vec<(f64, String)>,
    /// The curves, drawn in order (the last on top).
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
            length: false,
            x_range: None,
            y_range: None,
            markers: Vec::new(),
            series: Vec::new(),
        }
    }

    /// The same panel with a logarithmic y axis.
    pub fn log(mut self) -> Self {
        self.log_y = true;
        self
    }

    /// The same panel taking its series in metres and choosing the display unit from them.
    pub fn length(mut self) -> Self {
        self.length = true;
        self
    }

    /// The same panel with the x axis fixed to `[x0, x1]` (ignored unless `x0 < x1`, finite).
    pub fn x_fixed(mut self, x0: f64, x1: f64) -> Self {
        self.x_range = Some((x0, x1));
        self
    }

    /// The same panel with the y axis fixed to `[y0, y1]` (ignored unless `y0 < y1`, finite).
    pub fn y_fixed(mut self, y0: f64, y1: f64) -> Self {
        self.y_range = Some((y0, y1));
        self
    }

    /// Adds a vertical marker line at `x`.
    pub fn mark(mut self, x: f64, label: impl Into<String>) -> Self {
        self.markers.push((x, label.into()));
        self
    }

    /// Adds a series.
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// The series' finite y extent `(min, max)` (positive values only on a log panel).
    pub fn y_extent(&self) -> Option<(f64, f64)> {
        let mut r = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &self.series {
            for &(x, y) in &s.points {
                if x.is_finite() && y.is_finite() && (!self.log_y || y > 0.0) {
                    r = (r.0.min(y), r.1.max(y));
                }
            }
        }
        r.0.is_finite().then_some(r)
    }

    fn legend_entries(&self) -> Vec<&Series> {
        let e: Vec<&Series> = self.series.iter().filter(|s| !s.label.is_empty()).collect();
        // A one-entry legend says nothing the panel title does not.
        if e.len() < 2 {
            Vec::new()
        } else {
            e
        }
    }
}

/// A figure: a title, a grid of panels filled row by row, and notes printed under the grid.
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
    /// Size of one panel, px (legend bands included).
    pub panel_px: (u32, u32),
    /// Lines of explanation drawn under the panels (and repeated in the report's caption).
    pub notes: Vec<String>,
}

/// Pixel rectangle `[x0, x1) × [y0, y1)` in figure coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// Left edge, px.
    pub x0: i32,
    /// Top edge, px.
    pub y0: i32,
    /// Right edge, px.
    pub x1: i32,
    /// Bottom edge, px.
    pub y1: i32,
}

impl Rect {
    /// True when the two rectangles share any pixel.
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// True when `o` lies inside `self`.
    pub fn contains(&self, o: &Rect) -> bool {
        o.x0 >= self.x0 && o.x1 <= self.x1 && o.y0 >= self.y0 && o.y1 <= self.y1
    }
}

/// Where a panel's parts ended up when it was drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct PanelLayout {
    /// The panel's cell in the grid.
    pub cell: Rect,
    /// The plotting area (inside the axes).
    pub plot: Rect,
    /// The legend box, if the panel has a legend.
    pub legend: Option<Rect>,
    /// The x range drawn.
    pub x_range: (f64, f64),
    /// The y-axis label as drawn (with the chosen unit).
    pub y_label: String,
}

/// Height of the figure title band, px.
const TITLE_PX: u32 = 40;
/// Height of one note line, px.
const NOTE_PX: u32 = 20;
/// Note font size, px.
const NOTE_FONT: u32 = 14;
/// Legend font size, px.
const LEGEND_FONT: u32 = 14;
/// Legend row height, px.
const LEGEND_ROW: i32 = 20;
/// Swatch length, px.
const SWATCH: i32 = 28;
/// A legend band to the right may take at most this share of the panel width.
const MAX_RIGHT_SHARE: f64 = 0.3;

/// Width of `s` at `px` font size in DejaVu Sans, px: a slight over-estimate (0.62 em per
/// character; DejaVu Sans averages about 0.55 em), so a legend box never clips its text.
pub fn text_width_px(s: &str, px: u32) -> i32 {
    (s.chars().count() as f64 * 0.62 * f64::from(px)).ceil() as i32
}

/// Where a panel's legend goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LegendPlacement {
    /// No legend (fewer than two labelled series).
    None,
    /// A band of this width (px) to the right of the plotting area.
    Right(u32),
    /// A band of this height (px) below the axes, entries in rows.
    Below(u32),
}

/// The legend band of `p` in a cell of `w × h` px: to the right when the longest label fits
/// in 30 % of the width, otherwise below, wrapped into as many rows as needed.
pub fn legend_placement(p: &Panel, w: u32, _h: u32) -> LegendPlacement {
    let entries = p.legend_entries();
    if entries.is_empty() {
        return LegendPlacement::None;
    }
    let widest = entries
        .iter()
        .map(|s| entry_width(&s.label))
        .max()
        .unwrap_or(0);
    // Box: 6 px inset + the entry + 12 px padding; 8 px to the cell's edge.
    let band = (widest + 26) as u32;
    if f64::from(band) <= MAX_RIGHT_SHARE * f64::from(w) {
        LegendPlacement::Right(band)
    } else {
        let rows = below_rows(&entries, w as i32 - 16);
        LegendPlacement::Below((rows.len() as i32 * LEGEND_ROW + 14) as u32)
    }
}

fn entry_width(label: &str) -> i32 {
    SWATCH + 8 + text_width_px(label, LEGEND_FONT) + 10
}

/// Entries of a below-legend grouped into rows that fit `width` px.
fn below_rows<'a>(entries: &[&'a Series], width: i32) -> Vec<Vec<&'a Series>> {
    let mut rows: Vec<Vec<&Series>> = Vec::new();
    let mut used = 0;
    for s in entries {
        let w = entry_width(&s.label) + 12;
        match rows.last_mut() {
            Some(r) if used + w <= width => {
                r.push(s);
                used += w;
            }
            _ => {
                rows.push(vec![s]);
                used = w;
            }
        }
    }
    rows
}

/// A length unit for display: its name and the factor from metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LengthUnit {
    /// Symbol, e.g. `"µm"`.
    pub symbol: &'static str,
    /// Display value per metre, e.g. `1e6`.
    pub per_m: f64,
}

/// The unit that shows `max_abs_m` (the largest |value|, m) with 1 to 999 before the point:
/// m from 1 m, mm from 1 mm, µm from 1 µm, nm below (and for zero or non-finite input, µm).
pub fn length_unit(max_abs_m: f64) -> LengthUnit {
    let a = max_abs_m.abs();
    let (symbol, per_m) = if !a.is_finite() || a == 0.0 {
        ("µm", 1e6)
    } else if a >= 1.0 {
        ("m", 1.0)
    } else if a >= 1e-3 {
        ("mm", 1e3)
    } else if a >= 1e-6 {
        ("µm", 1e6)
    } else {
        ("nm", 1e9)
    };
    LengthUnit { symbol, per_m }
}

impl Figure {
    /// A figure with no notes.
    pub fn new(
        name: impl Into<String>,
        title: impl Into<String>,
        panels: Vec<Panel>,
        columns: usize,
        panel_px: (u32, u32),
    ) -> Self {
        Self {
            name: name.into(),
            title: title.into(),
            panels,
            columns,
            panel_px,
            notes: Vec::new(),
        }
    }

    /// The same figure with a note line under the panels.
    pub fn note(mut self, line: impl Into<String>) -> Self {
        self.notes.push(line.into());
        self
    }

    /// The notes broken into lines that fit the figure's width.
    pub fn note_lines(&self) -> Vec<String> {
        let width = self.panel_px.0.max(1) * self.columns.max(1) as u32;
        let max = (width as i32 - 24).max(100);
        let mut out = Vec::new();
        for n in &self.notes {
            let mut line = String::new();
            for word in n.split_whitespace() {
                let cand = if line.is_empty() {
                    word.to_string()
                } else {
                    format!("{line} {word}")
                };
                if !line.is_empty() && text_width_px(&cand, NOTE_FONT) > max {
                    out.push(std::mem::replace(&mut line, word.to_string()));
                } else {
                    line = cand;
                }
            }
            if !line.is_empty() {
                out.push(line);
            }
        }
        out
    }

    /// Overall size in pixels.
    pub fn size_px(&self) -> (u32, u32) {
        let cols = self.columns.max(1);
        let rows = self.panels.len().div_ceil(cols).max(1);
        let lines = self.note_lines().len() as u32;
        let notes = if lines == 0 { 0 } else { NOTE_PX * lines + 10 };
        (
            self.panel_px.0.max(1) * cols as u32,
            self.panel_px.1.max(1) * rows as u32 + TITLE_PX + notes,
        )
    }

    /// Renders to an SVG document.
    pub fn to_svg(&self) -> Result<String> {
        Ok(self.to_svg_with_layout()?.0)
    }

    /// Renders to an SVG document and reports where each panel's parts were drawn.
    pub fn to_svg_with_layout(&self) -> Result<(String, Vec<PanelLayout>)> {
        let (s, layout) = self.to_svg_raw(Dashes::Native)?;
        Ok((merge_polylines(&s), layout))
    }

    /// The SVG as plotters writes it (dashed series as `dashes` says), before
    /// [`merge_polylines`].
    fn to_svg_raw(&self, dashes: Dashes) -> Result<(String, Vec<PanelLayout>)> {
        register_fonts();
        let mut s = String::new();
        let layout;
        {
            let root = SVGBackend::with_string(&mut s, self.size_px()).into_drawing_area();
            layout = self.draw(&root, dashes)?;
            root.present()
                .map_err(|e| anyhow!("SVG rendering failed: {e}"))?;
        }
        Ok((s, layout))
    }

    /// Renders to PNG bytes: the SVG of [`Figure::to_svg`] rasterised by [`svg_to_png`].
    pub fn to_png(&self) -> Result<Vec<u8>> {
        svg_to_png(&self.to_svg()?).map_err(|e| anyhow!("{}: {e}", self.name))
    }

    /// Renders to a PNG file (see [`Figure::to_png`]).
    pub fn write_png(&self, path: &std::path::Path) -> Result<()> {
        write_png_file(&self.to_svg()?, path).map_err(|e| anyhow!("{}: {e}", self.name))
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        dashes: Dashes,
    ) -> Result<Vec<PanelLayout>> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing {}: {e}", self.name);
        root.fill(&WHITE).map_err(err)?;
        let (w, _) = self.size_px();
        let (top, rest) = root.split_vertically(TITLE_PX);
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
        let grid_h = self.panel_px.1.max(1) * rows as u32;
        let (body, notes) = rest.split_vertically(grid_h);
        for (i, n) in self.note_lines().into_iter().enumerate() {
            notes
                .draw(&Text::new(
                    n,
                    (12, 6 + i as i32 * NOTE_PX as i32),
                    ("sans-serif", NOTE_FONT)
                        .into_font()
                        .color(&RGBColor(60, 60, 60)),
                ))
                .map_err(err)?;
        }
        let areas = body.split_evenly((rows, cols));
        let mut out = Vec::with_capacity(self.panels.len());
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            out.push(draw_panel(area, panel, dashes).map_err(|e| anyhow!("{}: {e}", self.name))?);
        }
        Ok(out)
    }
}

/// Rasterises an SVG document to PNG bytes with resvg: anti-aliased, its `sans-serif` text set
/// in the embedded DejaVu Sans (no system font is looked up).
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    svg_to_png_into(svg, &mut out)?;
    Ok(out)
}

/// [`svg_to_png`] written to `out` as it is encoded: the figure is rasterised in horizontal
/// bands of at most [`MAX_BAND_ROWS`] rows into one reused pixmap, and each band's rows are
/// converted and compressed as they come, so a tall figure holds one band's pixels, not the
/// whole image (the S2 force figure was a 12 MB pixmap).
pub fn svg_to_png_into<W: std::io::Write>(svg: &str, out: W) -> Result<()> {
    use resvg::{tiny_skia, usvg};
    let opt = usvg::Options {
        font_family: "DejaVu Sans".into(),
        fontdb: font_db(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| anyhow!("parsing the SVG: {e}"))?;
    let size = tree.size().to_int_size();
    let (w, h) = (size.width(), size.height());
    // Equal bands, so that a figure just over the limit is not drawn twice for a few rows.
    let bands = h.div_ceil(MAX_BAND_ROWS).max(1);
    let band_h = h.div_ceil(bands).max(1);
    let permit = RasterPermit::acquire(u64::from(w) * u64::from(band_h) * 4);
    let mut pixmap = tiny_skia::Pixmap::new(w, band_h)
        .ok_or_else(|| anyhow!("empty or oversized image {w}×{h}"))?;
    let png = |e: png::EncodingError| anyhow!("encoding the PNG: {e}");
    let mut enc = png::Encoder::new(out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    let mut wr = enc.write_header().map_err(png)?;
    {
        let mut rows = wr.stream_writer().map_err(png)?;
        let mut row = Vec::with_capacity(w as usize * 3);
        for b in 0..bands {
            let y0 = b * band_h;
            let n = band_h.min(h - y0);
            pixmap.fill(tiny_skia::Color::WHITE);
            resvg::render(
                &tree,
                tiny_skia::Transform::from_translate(0.0, -(y0 as f32)),
                &mut pixmap.as_mut(),
            );
            write_rgb_rows(&pixmap, n, &mut rows, &mut row)
                .map_err(|e| anyhow!("encoding the PNG: {e}"))?;
        }
        rows.finish()
            .map_err(|e| anyhow!("encoding the PNG: {e}"))?;
    }
    wr.finish().map_err(png)?;
    // The pixmap is freed before its share of the budget is given back.
    drop(pixmap);
    drop(permit);
    Ok(())
}

/// Tallest band a figure is rasterised in, px (see [`svg_to_png_into`]): the widest figures are
/// 1 560 px, so a band's pixmap is at most 6.9 MB; the 1 030-row force figure is one band.
pub const MAX_BAND_ROWS: u32 = 1100;

/// Writes the first `n` rows of `pixmap` as 8-bit RGB (composited onto white) to `out`.
fn write_rgb_rows<W: std::io::Write>(
    pixmap: &resvg::tiny_skia::Pixmap,
    n: u32,
    out: &mut W,
    row: &mut Vec<u8>,
) -> std::io::Result<()> {
    let width = pixmap.width() as usize;
    for line in pixmap.pixels().chunks(width.max(1)).take(n as usize) {
        row.clear();
        for p in line {
            if p.alpha() == 255 {
                // Opaque (every pixel of a figure on white): premultiplied is the colour.
                row.extend_from_slice(&[p.red(), p.green(), p.blue()]);
                continue;
            }
            let c = p.demultiply();
            let a = u16::from(c.alpha());
            // Over white: c·a + 255·(1 − a), exact for a = 255.
            let over = |v: u8| ((u16::from(v) * a + 255 * (255 - a) + 127) / 255) as u8;
            row.extend_from_slice(&[over(c.red()), over(c.green()), over(c.blue())]);
        }
        out.write_all(row)?;
    }
    Ok(())
}

/// Rasterises `svg` into a PNG file at `path` (streamed through a buffer, see
/// [`svg_to_png_into`]).
pub fn write_png_file(svg: &str, path: &std::path::Path) -> Result<()> {
    use std::io::Write as _;
    let cannot = |e: &dyn std::fmt::Display| anyhow!("writing {}: {e}", path.display());
    let f = std::fs::File::create(path).map_err(|e| cannot(&e))?;
    let mut w = std::io::BufWriter::with_capacity(1 << 16, f);
    svg_to_png_into(svg, &mut w)?;
    w.flush().map_err(|e| cannot(&e))
}

/// usvg's font database with the embedded DejaVu Sans as `sans-serif`, built once and shared by
/// every figure (it used to be rebuilt, with a copy of the font, per figure).
fn font_db() -> std::sync::Arc<resvg::usvg::fontdb::Database> {
    use resvg::usvg::fontdb;
    static DB: std::sync::OnceLock<std::sync::Arc<fontdb::Database>> = std::sync::OnceLock::new();
    DB.get_or_init(|| {
        let mut db = fontdb::Database::new();
        db.load_font_source(fontdb::Source::Binary(std::sync::Arc::new(DEJAVU_SANS)));
        db.set_sans_serif_family("DejaVu Sans");
        std::sync::Arc::new(db)
    })
    .clone()
}

/// Pixmap bytes (4 per pixel) that may be rasterised at once across threads: a figure waits
/// while others hold the budget (a band larger than the budget runs alone). Two of the largest
/// bands ([`MAX_BAND_ROWS`] rows of the widest figure, 6.9 MB) fit, so `-j 2` never waits;
/// more threads do not multiply the figures' memory.
pub const RASTER_BUDGET_BYTES: u64 = 14_000_000;

/// The pixmap bytes being rasterised now (see [`RASTER_BUDGET_BYTES`]).
static RASTER_USED: std::sync::Mutex<u64> = std::sync::Mutex::new(0);
static RASTER_FREED: std::sync::Condvar = std::sync::Condvar::new();

/// A share of [`RASTER_BUDGET_BYTES`], given back when dropped.
struct RasterPermit(u64);

impl RasterPermit {
    /// Waits until `bytes` fit in the budget (or nothing else is being rasterised).
    fn acquire(bytes: u64) -> Self {
        // A poisoned lock only means another figure panicked; the count is still right.
        let mut used = RASTER_USED.lock().unwrap_or_else(|e| e.into_inner());
        while *used > 0 && *used + bytes > RASTER_BUDGET_BYTES {
            used = RASTER_FREED.wait(used).unwrap_or_else(|e| e.into_inner());
        }
        *used += bytes;
        Self(bytes)
    }
}

impl Drop for RasterPermit {
    fn drop(&mut self) {
        let mut used = RASTER_USED.lock().unwrap_or_else(|e| e.into_inner());
        *used = used.saturating_sub(self.0);
        RASTER_FREED.notify_all();
    }
}

/// Encodes a pixmap as an 8-bit RGB PNG into `out`, row by row, with the `png` crate's fast
/// setting (fdeflate): much cheaper than tiny-skia's default-compression RGBA encoder (miniz),
/// for files about 2.3 times larger (measured in docs/PERFORMANCE.md). The figures are drawn on
/// a white background, so every pixel is opaque and no alpha channel is needed; a translucent
/// pixel (not produced here) is composited onto white.
pub fn encode_png<W: std::io::Write>(pixmap: &resvg::tiny_skia::Pixmap, out: W) -> Result<()> {
    use std::io::Write as _;
    let mut enc = png::Encoder::new(out, pixmap.width(), pixmap.height());
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    let mut w = enc.write_header()?;
    {
        let mut rows = w.stream_writer()?;
        let mut row = Vec::with_capacity(pixmap.width() as usize * 3);
        write_rgb_rows(pixmap, pixmap.height(), &mut rows, &mut row)?;
        rows.flush()?;
        rows.finish()?;
    }
    w.finish()?;
    Ok(())
}

fn valid_range(r: Option<(f64, f64)>) -> Option<(f64, f64)> {
    r.filter(|(a, b)| a.is_finite() && b.is_finite() && a < b)
}

/// The ranges a panel is drawn with, in display units (`k` = display units per series unit).
fn data_ranges(p: &Panel, k: f64) -> (Range<f64>, Range<f64>) {
    let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &p.series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() && (!p.log_y || y > 0.0) {
                xr = (xr.0.min(x), xr.1.max(x));
            }
        }
    }
    if let Some(r) = valid_range(p.x_range) {
        xr = r;
    }
    if !xr.0.is_finite() {
        xr = (0.0, 1.0);
    }
    if xr.1 <= xr.0 {
        xr.1 = xr.0 + 1.0;
    }
    if let Some((a, b)) = valid_range(p.y_range) {
        let (a, b) = (a * k, b * k);
        if !p.log_y {
            return (xr.0..xr.1, a..b);
        }
        if a > 0.0 && b.is_finite() {
            return (xr.0..xr.1, a.max(b * 1e-15)..b);
        }
    }
    let yr = match p.y_extent() {
        Some((a, b)) => (a * k, b * k),
        None if p.log_y => (1.0, 10.0),
        None => (-1.0, 1.0),
    };
    let yr = if p.log_y {
        let (lo, hi) = if yr.1 <= yr.0 * 1.01 {
            (yr.0 / 2.0, yr.1 * 2.0)
        } else {
            (yr.0, yr.1)
        };
        // At most 15 decades, finite: plotters' log-axis key points never end on a range that
        // reaches subnormal numbers or infinity (a stopped supervised run's V(t) did that).
        let hi = (hi * 1.3).min(1e300);
        let lo = (lo / 1.3).max(hi * 1e-15);
        lo..hi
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
        return sci(v);
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Scientific notation without noise: `1e-4`, `2.5e3`.
pub fn sci(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let s = format!("{v:.1e}");
    match s.split_once('e') {
        Some((m, e)) => {
            let m = m.trim_end_matches('0').trim_end_matches('.');
            format!("{m}e{e}")
        }
        None => s,
    }
}

/// True when a log axis over `[lo, hi]` writes its ticks in scientific notation: when any
/// decade it spans lies outside `[0.01, 10 000]`, so every label of the axis has one style.
pub fn log_ticks_scientific(lo: f64, hi: f64) -> bool {
    !(lo >= 0.01 && hi <= 1e4)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    dashes: Dashes,
) -> Result<PanelLayout> {
    let (w, h) = area.dim_in_pixel();
    let (ax0, ay0) = area.get_base_pixel();
    let cell = Rect {
        x0: ax0,
        y0: ay0,
        x1: ax0 + w as i32,
        y1: ay0 + h as i32,
    };
    let unit = p.length.then(|| {
        let m = p.y_extent().map_or(0.0, |(a, b)| a.abs().max(b.abs()));
        length_unit(m)
    });
    let k = unit.map_or(1.0, |u| u.per_m);
    let y_label = match unit {
        Some(u) if p.log_y => format!("{} ({}, log)", p.y_label, u.symbol),
        Some(u) => format!("{} ({})", p.y_label, u.symbol),
        None => p.y_label.clone(),
    };
    let placement = legend_placement(p, w, h);
    let (chart_area, legend_area) = match placement {
        LegendPlacement::None => (area.clone(), None),
        LegendPlacement::Right(b) => {
            let (a, l) = area.split_horizontally(w.saturating_sub(b));
            (a, Some(l))
        }
        LegendPlacement::Below(b) => {
            let (a, l) = area.split_vertically(h.saturating_sub(b));
            (a, Some(l))
        }
    };
    let (xr, yr) = data_ranges(p, k);
    let x_range = (xr.start, xr.end);
    let mut b = ChartBuilder::on(&chart_area);
    b.caption(&p.title, ("sans-serif", 17))
        .margin(8)
        .margin_right(18)
        .x_label_area_size(42)
        .y_label_area_size(78);
    let plot = if p.log_y {
        let sci_ticks = log_ticks_scientific(yr.start, yr.end);
        let chart = b
            .build_cartesian_2d(xr, yr.log_scale())
            .map_err(|e| anyhow!("{e}"))?;
        finish_chart(chart, p, k, &y_label, sci_ticks, dashes)?
    } else {
        let chart = b.build_cartesian_2d(xr, yr).map_err(|e| anyhow!("{e}"))?;
        finish_chart(chart, p, k, &y_label, false, dashes)?
    };
    let legend = match legend_area {
        Some(la) => Some(draw_legend(&la, p, placement, &plot)?),
        None => None,
    };
    Ok(PanelLayout {
        cell,
        plot,
        legend,
        x_range,
        y_label,
    })
}

/// How dashed series are written into the SVG.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Dashes {
    /// One `<polyline>` per series with `stroke-dasharray`: the SVG (and the DOM usvg builds
    /// from it) holds the thinned points only, however long the dashed path is — a noisy
    /// dashed force curve used to become thousands of elements, more with a longer run.
    Native,
    /// Every dash its own element, as plotters' `DashedLineSeries` writes them (the old
    /// rendering, kept to check that the native dashes draw the same picture).
    #[cfg_attr(not(test), allow(dead_code))]
    Elements,
}

/// Dash length of a dashed series, px.
const DASH_ON_PX: u32 = 8;
/// Gap between the dashes of a dashed series, px.
const DASH_OFF_PX: u32 = 5;

/// The opacity that marks a plotters polyline as a dashed series (an exact binary fraction,
/// printed as [`DASH_TAG`]; no other figure element uses it): [`merge_polylines`] replaces it by
/// an opaque stroke with `stroke-dasharray`.
const DASH_ALPHA: f64 = 0.998046875;
/// [`DASH_ALPHA`] as plotters' SVG backend writes it.
const DASH_TAG: &str = "<polyline fill=\"none\" opacity=\"0.998046875\" ";
/// What [`DASH_TAG`] becomes.
const DASH_NATIVE: &str = "<polyline fill=\"none\" opacity=\"1\" stroke-dasharray=\"8 5\" ";

/// The style of a natively dashed series: its colour tagged with [`DASH_ALPHA`].
fn dash_tagged(color: RGBColor, width: u32) -> ShapeStyle {
    let RGBColor(r, g, b) = color;
    ShapeStyle::from(&RGBAColor(r, g, b, DASH_ALPHA)).stroke_width(width)
}

fn stroke(color: RGBColor, width: u32) -> ShapeStyle {
    ShapeStyle::from(&color).stroke_width(width)
}

/// Draws the legend box in its band; returns its rectangle in figure pixels.
fn draw_legend<DB: DrawingBackend>(
    la: &DrawingArea<DB, Shift>,
    p: &Panel,
    placement: LegendPlacement,
    plot: &Rect,
) -> Result<Rect> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("legend: {e}");
    let entries = p.legend_entries();
    let (bx, by) = la.get_base_pixel();
    let (lw, _) = la.dim_in_pixel();
    // Rows of entries, and the box's top-left corner in band coordinates.
    let (rows, x0, y0) = match placement {
        LegendPlacement::Right(_) => (
            entries.iter().map(|s| vec![*s]).collect::<Vec<_>>(),
            6,
            (plot.y0 - by).max(0),
        ),
        _ => (below_rows(&entries, lw as i32 - 16), 8, 4),
    };
    let width = rows
        .iter()
        .map(|r| r.iter().map(|s| entry_width(&s.label) + 12).sum::<i32>())
        .max()
        .unwrap_or(0);
    let height = rows.len() as i32 * LEGEND_ROW + 8;
    let boxr = [(x0, y0), (x0 + width, y0 + height)];
    la.draw(&Rectangle::new(boxr, WHITE.filled()))
        .map_err(err)?;
    la.draw(&Rectangle::new(boxr, RGBColor(170, 170, 170)))
        .map_err(err)?;
    for (ri, row) in rows.iter().enumerate() {
        let cy = y0 + 4 + ri as i32 * LEGEND_ROW + LEGEND_ROW / 2;
        let mut cx = x0 + 8;
        for s in row {
            let st = stroke(s.color, s.width.max(2));
            match s.dash {
                Dash::Solid => la
                    .draw(&PathElement::new(vec![(cx, cy), (cx + SWATCH, cy)], st))
                    .map_err(err)?,
                Dash::Dashed => {
                    // The same 8-on/5-off pattern as the curve.
                    let mut a = cx;
                    while a < cx + SWATCH {
                        let b = (a + 8).min(cx + SWATCH);
                        la.draw(&PathElement::new(vec![(a, cy), (b, cy)], st))
                            .map_err(err)?;
                        a += 13;
                    }
                }
                Dash::Points => la
                    .draw(&Circle::new(
                        (cx + SWATCH / 2, cy),
                        s.width.max(2) + 1,
                        s.color.filled(),
                    ))
                    .map_err(err)?,
            }
            la.draw(&Text::new(
                s.label.clone(),
                (cx + SWATCH + 8, cy),
                ("sans-serif", LEGEND_FONT)
                    .into_font()
                    .color(&BLACK)
                    .pos(text_anchor::Pos::new(
                        text_anchor::HPos::Left,
                        text_anchor::VPos::Center,
                    )),
            ))
            .map_err(err)?;
            cx += entry_width(&s.label) + 12;
        }
    }
    Ok(Rect {
        x0: bx + x0,
        y0: by + y0,
        x1: bx + x0 + width,
        y1: by + y0 + height,
    })
}

fn finish_chart<'a, DB, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, Y>>,
    p: &Panel,
    k: f64,
    y_label: &str,
    sci_ticks: bool,
    dashes: Dashes,
) -> Result<Rect>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
    let y_fmt = |v: &f64| if sci_ticks { sci(*v) } else { tick(*v) };
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(y_label)
        .x_labels(8)
        .y_labels(6)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(246, 246, 246))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()
        .map_err(err)?;
    let (yr0, yr1) = {
        let r = chart.y_range();
        (r.start, r.end)
    };
    for (x, label) in &p.markers {
        if !x.is_finite() {
            continue;
        }
        let st = stroke(RGBColor(120, 120, 120), 1);
        chart
            .draw_series(DashedLineSeries::new(vec![(*x, yr0), (*x, yr1)], 4, 4, st))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (*x, yr1),
                ("sans-serif", 13)
                    .into_font()
                    .color(&RGBColor(80, 80, 80))
                    .pos(text_anchor::Pos::new(
                        text_anchor::HPos::Left,
                        text_anchor::VPos::Top,
                    )),
            )))
            .map_err(err)?;
    }
    for s in &p.series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .map(|&(x, y)| (x, y * k))
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!p.log_y || *y > 0.0))
            .collect();
        // Only the points that change the drawn polyline at the panel's resolution (see
        // `pixel_thin`): the SVG and its PNG hold a few points per pixel column at most.
        // A natively dashed line is one polyline, so it is thinned like a solid one (the dash
        // pattern then runs along the thinned path: the same look, a bounded SVG).
        let native = s.dash == Dash::Dashed && dashes == Dashes::Native;
        let px: Vec<(i32, i32)> = pts.iter().map(|p| chart.backend_coord(p)).collect();
        let pts: Vec<(f64, f64)> = pixel_thin(&px, s.dash == Dash::Solid || native)
            .into_iter()
            .map(|i| pts[i])
            .collect();
        let style = stroke(s.color, s.width);
        match s.dash {
            Dash::Solid => chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(err)?,
            Dash::Dashed if native => chart
                .draw_series(LineSeries::new(pts, dash_tagged(s.color, s.width)))
                .map_err(err)?,
            Dash::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, DASH_ON_PX, DASH_OFF_PX, style))
                .map_err(err)?,
            Dash::Points => chart
                .draw_series(
                    pts.into_iter()
                        .map(|p| Circle::new(p, s.width.max(1), s.color.filled())),
                )
                .map_err(err)?,
        };
    }
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    Ok(Rect {
        x0: xs.start,
        y0: ys.start,
        x1: xs.end,
        y1: ys.end,
    })
}

/// The indices of the points of a polyline (given in the backend's pixels) that draw the same
/// picture: consecutive repeats of a pixel and middle points of straight runs (same direction)
/// are dropped, which leaves the drawn geometry, and so a dash pattern along it, unchanged;
/// for a `solid` line, each run of points in one pixel column is further reduced to its first,
/// lowest, highest and last point (in their order), which covers the same pixels — the
/// envelope of a noisy signal survives to the pixel, while a 40 000-sample log no longer puts
/// dozens of points in every column.
pub fn pixel_thin(px: &[(i32, i32)], solid: bool) -> Vec<usize> {
    let mut cand: Vec<usize> = Vec::with_capacity(px.len().min(4096));
    let mut i = 0;
    while i < px.len() {
        let x = px[i].0;
        let mut j = i;
        let (mut lo, mut hi) = (i, i);
        while j < px.len() && px[j].0 == x {
            if px[j].1 < px[lo].1 {
                lo = j;
            }
            if px[j].1 > px[hi].1 {
                hi = j;
            }
            j += 1;
            if !solid {
                break;
            }
        }
        let last = j - 1;
        let mut keep = [i, lo, hi, last];
        keep.sort_unstable();
        for k in keep {
            if cand.last() != Some(&k) {
                cand.push(k);
            }
        }
        i = j;
    }
    let mut out: Vec<usize> = Vec::with_capacity(cand.len());
    for k in cand {
        if out.last().is_some_and(|&l| px[l] == px[k]) {
            continue;
        }
        // Drop the previous kept point when it lies on the segment from the one before it to
        // this one, in the same direction (a straight run: no visible vertex there).
        if let [.., a, b] = out[..] {
            let (ax, ay) = (i64::from(px[a].0), i64::from(px[a].1));
            let (bx, by) = (i64::from(px[b].0), i64::from(px[b].1));
            let (cx, cy) = (i64::from(px[k].0), i64::from(px[k].1));
            let (ux, uy, vx, vy) = (bx - ax, by - ay, cx - bx, cy - by);
            if ux * vy - uy * vx == 0 && ux * vx + uy * vy > 0 {
                out.pop();
            }
        }
        out.push(k);
    }
    out
}

/// Fewest consecutive same-style `<polyline>` elements [`merge_polylines`] joins: the dashes
/// of a curve, not the few pieces of a legend swatch.
pub const MERGE_MIN: usize = 16;

/// `(style attributes, points)` of a plotters `<polyline fill="none" …/>` line.
fn split_polyline(line: &str) -> Option<(&str, &str)> {
    let body = line
        .strip_prefix("<polyline fill=\"none\" ")?
        .strip_suffix("\"/>")?;
    let at = body.find(" points=\"")?;
    Some((&body[..at], &body[at + " points=\"".len()..]))
}

/// Joins each run of at least [`MERGE_MIN`] consecutive `<polyline>` elements of one style
/// (plotters writes every dash of a dashed curve as its own element) into one `<path>` with a
/// subpath per polyline: the same strokes, so the same picture, in a fraction of the text and
/// of the DOM that usvg builds to rasterise it (a noisy dashed force curve had thousands); and
/// turns the tagged polyline of a dashed series (drawn natively dashed) into an opaque one with
/// `stroke-dasharray` (the 8-on/5-off pattern of the legend swatches).
pub fn merge_polylines(svg: &str) -> String {
    // Lines are read lazily and the output grows as needed: the input can be several MB (a
    // noisy dashed curve), the output is a fraction of it.
    let mut out = String::with_capacity(svg.len().min(1 << 20));
    let mut lines = svg.split_inclusive('\n').peekable();
    let mut run: Vec<&str> = Vec::new();
    while let Some(line) = lines.next() {
        if let Some(rest) = line.strip_prefix(DASH_TAG) {
            out.push_str(DASH_NATIVE);
            out.push_str(rest);
            continue;
        }
        let Some((style, _)) = split_polyline(line.trim_end_matches('\n')) else {
            out.push_str(line);
            continue;
        };
        run.clear();
        run.push(line);
        while let Some(next) = lines
            .next_if(|l| split_polyline(l.trim_end_matches('\n')).is_some_and(|(s, _)| s == style))
        {
            run.push(next);
        }
        if run.len() < MERGE_MIN {
            run.iter().for_each(|l| out.push_str(l));
            continue;
        }
        out.push_str("<path fill=\"none\" ");
        out.push_str(style);
        out.push_str(" d=\"");
        for l in &run {
            if let Some((_, pts)) = split_polyline(l.trim_end_matches('\n')) {
                let pts = pts.trim();
                if !pts.is_empty() {
                    out.push('M');
                    out.push_str(pts);
                }
            }
        }
        out.push_str("\"/>\n");
    }
    out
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

/// The maximum of `|y|` over consecutive windows of `window` samples, as a curve
/// `(window centre time, max |y|)`: an error's envelope, for log-scale comparisons. A partial
/// last window is replaced by the full window ending at the last sample, so the curve does not
/// dip at the end merely because its last window holds fewer samples.
pub fn envelope(x: &[f64], y: &[f64], window: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    let w = window.max(1).min(n.max(1));
    let mut starts: Vec<usize> = (0..n / w).map(|i| i * w).collect();
    if n % w != 0 && n >= w {
        starts.push(n - w);
    }
    starts
        .into_iter()
        .map(|i0| {
            let ys = &y[i0..i0 + w];
            let m = ys.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            (x[i0 + w / 2], m)
        })
        .collect()
}

/// Scales a slice by `k` (for unit conversion).
pub fn scaled(v: &[f64], k: f64) -> Vec<f64> {
    v.iter().map(|x| x * k).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const BLUE: RGBColor = RGBColor(31, 119, 180);

    /// The trimmed contents of the SVG's `<text>` elements.
    fn texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let a = t.find('>')?;
                let b = t.find("</text>")?;
                Some(t[a + 1..b].trim().to_string())
            })
            .collect()
    }

    fn has(svg: &str, s: &str) -> bool {
        texts(svg).iter().any(|t| t == s)
    }
    const ORANGE: RGBColor = RGBColor(255, 127, 14);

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

    /// A deterministic noisy signal (a force with sensor noise, as on the realistic bench).
    fn noisy(n: usize) -> Vec<(f64, f64)> {
        let mut z: u64 = 0x9e37_79b9_7f4a_7c15;
        (0..n)
            .map(|i| {
                z = z.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                let r = (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                let t = i as f64 * 5e-4;
                (t, 300.0 * (t * 3.0).sin() + 150.0 * r)
            })
            .collect()
    }

    /// A polyline stroked by tiny-skia (anti-aliased, as resvg draws it), on white.
    fn stroked(px: &[(i32, i32)], width: f32) -> resvg::tiny_skia::Pixmap {
        use resvg::tiny_skia::{Paint, PathBuilder, Pixmap, Stroke, Transform};
        let mut pm = Pixmap::new(700, 300).unwrap();
        pm.fill(resvg::tiny_skia::Color::WHITE);
        let mut pb = PathBuilder::new();
        pb.move_to(px[0].0 as f32, px[0].1 as f32);
        for p in &px[1..] {
            pb.line_to(p.0 as f32, p.1 as f32);
        }
        let path = pb.finish().unwrap();
        let mut paint = Paint::default();
        paint.set_color_rgba8(31, 119, 180, 255);
        let st = Stroke {
            width,
            ..Stroke::default()
        };
        pm.stroke_path(&path, &paint, &st, Transform::identity(), None);
        pm
    }

    /// Pixels whose colour differs by more than a quarter of the range.
    fn differing(a: &resvg::tiny_skia::Pixmap, b: &resvg::tiny_skia::Pixmap) -> usize {
        a.pixels()
            .iter()
            .zip(b.pixels())
            .filter(|(p, q)| {
                let d = |x: u8, y: u8| x.abs_diff(y);
                d(p.red(), q.red())
                    .max(d(p.green(), q.green()))
                    .max(d(p.blue(), q.blue()))
                    > 64
            })
            .count()
    }

    #[test]
    fn pixel_thinning_keeps_what_a_line_covers() {
        // 40 000 noisy samples over 650 px columns and 250 px rows.
        let px: Vec<(i32, i32)> = noisy(40_000)
            .iter()
            .map(|&(t, y)| ((t * 32.5) as i32, (125.0 - y * 0.25) as i32))
            .collect();
        let keep = pixel_thin(&px, true);
        let thin: Vec<(i32, i32)> = keep.iter().map(|&i| px[i]).collect();
        assert!(keep.windows(2).all(|w| w[0] < w[1]));
        assert!(thin.len() <= 4 * 651, "{}", thin.len());
        // The same picture at 1 and 2 px, but for the shape of the stroke's joins at the
        // column extremes (the original turns back there dozens of times per column, the
        // thinned line once): measured 459 of 210 000 pixels at 1 px (0.22 %).
        for w in [1.0, 2.0] {
            let (a, b) = (stroked(&px, w), stroked(&thin, w));
            let n = differing(&a, &b);
            assert!(n * 200 < a.pixels().len(), "width {w}: {n} pixels differ");
        }
        // A dashed line keeps its geometry: the same path length, the same corners.
        let len = |p: &[(i32, i32)]| -> f64 {
            p.windows(2)
                .map(|w| f64::from(w[1].0 - w[0].0).hypot(f64::from(w[1].1 - w[0].1)))
                .sum()
        };
        let dashed: Vec<(i32, i32)> = pixel_thin(&px, false).iter().map(|&i| px[i]).collect();
        assert!((len(&dashed) - len(&px)).abs() < 1e-6 * len(&px));
        // A straight line needs its two ends only; repeats go.
        let line: Vec<(i32, i32)> = (0..100).map(|i| (i / 3, 2 * (i / 3))).collect();
        assert_eq!(pixel_thin(&line, true), vec![0, 99]);
        assert_eq!(pixel_thin(&[], true), Vec::<usize>::new());
        assert_eq!(pixel_thin(&[(1, 1)], false), vec![0]);
    }

    /// A figure taller than [`MAX_BAND_ROWS`] is rasterised in bands: the same pixels as one
    /// pixmap of the whole figure.
    #[test]
    fn banded_rasterisation_draws_the_same_pixels() {
        let panel = |i: usize| {
            Panel::new(format!("panel {i}"), "t (s)", "force (N)")
                .x_fixed(0.0, 2.0)
                .with(Series::dashed("u2", ORANGE, noisy(4000)))
                .with(Series::line("u1", BLUE, noisy(4000)).with_width(2))
        };
        let fig = Figure::new("tall", "bands", (0..4).map(panel).collect(), 1, (600, 300));
        let svg = fig.to_svg().unwrap();
        let (w, h) = fig.size_px();
        assert!(h > MAX_BAND_ROWS && h <= 2 * MAX_BAND_ROWS, "{h}");
        let banded = resvg::tiny_skia::Pixmap::decode_png(&svg_to_png(&svg).unwrap()).unwrap();
        // The whole figure in one pixmap, as before.
        let opt = resvg::usvg::Options {
            font_family: "DejaVu Sans".into(),
            fontdb: font_db(),
            ..resvg::usvg::Options::default()
        };
        let tree = resvg::usvg::Tree::from_str(&svg, &opt).unwrap();
        let mut whole = resvg::tiny_skia::Pixmap::new(w, h).unwrap();
        whole.fill(resvg::tiny_skia::Color::WHITE);
        resvg::render(
            &tree,
            resvg::tiny_skia::Transform::identity(),
            &mut whole.as_mut(),
        );
        let whole = resvg::tiny_skia::Pixmap::decode_png(&{
            let mut v = Vec::new();
            encode_png(&whole, &mut v).unwrap();
            v
        })
        .unwrap();
        assert_eq!((banded.width(), banded.height()), (w, h));
        let differ = banded
            .pixels()
            .iter()
            .zip(whole.pixels())
            .filter(|(a, b)| a != b)
            .count();
        assert!(
            differ * 10_000 < whole.pixels().len(),
            "{differ} pixels differ"
        );
    }

    /// Issue 10: `gantry paper`'s memory grew with `--duration` because a noisy dashed force
    /// curve (a wider min/max envelope per pixel column in a longer run) became ever more dash
    /// elements. Natively dashed, its SVG is bounded by the pixel columns.
    #[test]
    fn dashed_noisy_curve_svg_does_not_grow_with_its_envelope() {
        let fig = |noise: f64| {
            let pts: Vec<(f64, f64)> = noisy(8000)
                .into_iter()
                .map(|(t, y)| {
                    (
                        t,
                        300.0 * (t * 3.0).sin() + (y - 300.0 * (t * 3.0).sin()) * noise,
                    )
                })
                .collect();
            Figure::new(
                "d",
                "dashes",
                vec![Panel::new("f", "t (s)", "force (N)")
                    .x_fixed(0.0, 4.0)
                    .y_fixed(-2000.0, 2000.0)
                    .with(Series::dashed("u2", ORANGE, pts))],
                1,
                (600, 300),
            )
        };
        let (narrow, wide) = (fig(1.0), fig(8.0));
        let (a, b) = (narrow.to_svg().unwrap(), wide.to_svg().unwrap());
        assert_eq!(a.matches("stroke-dasharray=\"8 5\"").count(), 1);
        assert_eq!(b.matches("stroke-dasharray=\"8 5\"").count(), 1);
        assert!(!a.contains("0.998046875") && !b.contains("0.998046875"));
        assert!(
            b.len() < a.len() * 3 / 2,
            "{} vs {} bytes",
            b.len(),
            a.len()
        );
        // Dash by dash, the wide envelope's SVG is several times larger.
        let elements = |f: &Figure| f.to_svg_raw(Dashes::Elements).unwrap().0.len();
        assert!(elements(&wide) > 3 * elements(&narrow));
        assert!(elements(&wide) > 4 * b.len());
        // The same picture as the dash-by-dash rendering, up to the dash phase along the
        // thinned path.
        let decode =
            |svg: &str| resvg::tiny_skia::Pixmap::decode_png(&svg_to_png(svg).unwrap()).unwrap();
        for f in [&narrow, &wide] {
            let old = decode(&merge_polylines(&f.to_svg_raw(Dashes::Elements).unwrap().0));
            let new = decode(&f.to_svg().unwrap());
            let inked = |p: &resvg::tiny_skia::Pixmap| {
                p.pixels().iter().filter(|q| q.green() < 200).count() as f64
            };
            let n = differing(&old, &new);
            eprintln!(
                "{n} of {} pixels differ; ink {} vs {}",
                old.pixels().len(),
                inked(&old),
                inked(&new)
            );
            assert!(n * 100 < old.pixels().len(), "{n} pixels differ");
            assert!((inked(&new) / inked(&old) - 1.0).abs() < 0.1);
        }
    }

    #[test]
    fn merged_dash_polylines_draw_the_same_picture() {
        let fig = Figure::new(
            "m",
            "dashes",
            vec![Panel::new("f", "t (s)", "force (N)")
                .x_fixed(0.0, 2.0)
                .with(Series::dashed("u2", ORANGE, noisy(4000)))
                .with(Series::line("u1", BLUE, noisy(4000)))],
            1,
            (600, 300),
        );
        let (raw, _) = fig.to_svg_raw(Dashes::Elements).unwrap();
        let merged = merge_polylines(&raw);
        let count = |s: &str| s.matches("<polyline").count();
        assert!(count(&raw) > 500, "{}", count(&raw));
        assert!(count(&merged) < 100, "{}", count(&merged));
        assert!(
            merged.len() < raw.len() / 2,
            "{} vs {}",
            merged.len(),
            raw.len()
        );
        let decode =
            |svg: &str| resvg::tiny_skia::Pixmap::decode_png(&svg_to_png(svg).unwrap()).unwrap();
        let (a, b) = (decode(&raw), decode(&merged));
        assert_eq!((a.width(), a.height()), (b.width(), b.height()));
        // Anti-aliasing may differ where dashes overlap (one path instead of two strokes).
        let differ = differing(&a, &b);
        assert!(differ * 1000 < a.pixels().len(), "{differ} pixels differ");
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(0.30000000000000004), "0.3");
        assert_eq!(tick(1500.0), "1500");
        assert_eq!(tick(-12.5), "-12.5");
        assert_eq!(tick(2.5e-6), "2.5e-6");
        assert_eq!(sci(1e-4), "1e-4");
        assert_eq!(sci(100.0), "1e2");
        assert_eq!(sci(2.5e3), "2.5e3");
    }

    #[test]
    fn log_axis_ticks_have_one_style() {
        // The Lyapunov panel's mix `100, 1, 0.01, 1.0e-4`: one axis, one style.
        assert!(log_ticks_scientific(1e-5, 300.0));
        assert!(!log_ticks_scientific(0.02, 5000.0));
        let labels: Vec<String> = [100.0, 1.0, 0.01, 1e-4].iter().map(|v| sci(*v)).collect();
        assert_eq!(labels, ["1e2", "1e0", "1e-2", "1e-4"]);
        let fig = Figure::new(
            "log",
            "log",
            vec![Panel::new("V", "t (s)", "V (J)").log().with(Series::line(
                "",
                BLUE,
                vec![(0.0, 1e-5), (1.0, 300.0)],
            ))],
            1,
            (500, 300),
        );
        let svg = fig.to_svg().unwrap();
        let t = texts(&svg);
        assert!(has(&svg, "1e-3") && has(&svg, "1e1"), "{t:?}");
        assert!(
            !has(&svg, "10") && !has(&svg, "0.001") && !has(&svg, "0.1"),
            "{t:?}"
        );
    }

    /// `gantry run scenarios/fault-drive-loss.toml` hung in plotters' log-axis key points: the
    /// stopped supervised run's V(t) reached subnormal values, a log range of ~330 decades.
    #[test]
    fn fault_drive_loss_run_hung_on_a_log_axis() {
        let fig = Figure::new(
            "log",
            "log",
            vec![Panel::new("V", "t (s)", "V (J)").log().with(Series::line(
                "",
                BLUE,
                vec![(0.0, 1e-320), (0.5, 1e-200), (1.0, 1e10)],
            ))],
            1,
            (500, 300),
        );
        // It returns (the bug was that it never did), with log tick labels on the kept decades.
        let svg = fig.to_svg().unwrap();
        let t = texts(&svg);
        assert!(t.iter().any(|l| l.starts_with("1e")), "{t:?}");
    }

    #[test]
    fn length_unit_follows_the_data() {
        assert_eq!(length_unit(46e-3).symbol, "mm"); // the chirp run's 46 000 µm
        assert_eq!(length_unit(2.5e-4).symbol, "µm");
        assert_eq!(length_unit(3e-6).symbol, "µm");
        assert_eq!(length_unit(5e-10).symbol, "nm");
        assert_eq!(length_unit(2.0).symbol, "m");
        assert_eq!(length_unit(-0.5).symbol, "mm");
        assert_eq!(length_unit(f64::NAN).symbol, "µm");
        let fig = Figure::new(
            "u",
            "u",
            vec![Panel::new("e_x", "t (s)", "e_x")
                .length()
                .with(Series::line("", BLUE, vec![(0.0, 0.0), (1.0, 0.046)]))],
            1,
            (500, 300),
        );
        let (svg, lay) = fig.to_svg_with_layout().unwrap();
        assert_eq!(lay[0].y_label, "e_x (mm)");
        assert!(svg.contains("e_x (mm)"));
        // 46 mm is drawn as 46, not 46 000 or 0.046.
        assert!(has(&svg, "40"), "{:?}", texts(&svg));
        assert!(!has(&svg, "40000"));
    }

    #[test]
    fn time_axes_are_fixed_to_the_run() {
        // Data from 0.3 s to 19.2 s on an axis fixed to [0, 20]: both ends are ticks.
        let pts: Vec<(f64, f64)> = (3..=192).map(|i| (i as f64 * 0.1, 1.0)).collect();
        let fig = Figure::new(
            "t",
            "t",
            vec![Panel::new("a", "t (s)", "y")
                .x_fixed(0.0, 20.0)
                .with(Series::line("", BLUE, pts))],
            1,
            (600, 300),
        );
        let (svg, lay) = fig.to_svg_with_layout().unwrap();
        assert_eq!(lay[0].x_range, (0.0, 20.0));
        assert!(has(&svg, "0") && has(&svg, "20"), "{:?}", texts(&svg));
        // An invalid fixed range falls back to the data.
        let p = Panel::new("a", "t", "y")
            .x_fixed(5.0, 5.0)
            .with(Series::line("", BLUE, vec![(1.0, 0.0), (2.0, 1.0)]));
        assert_eq!(data_ranges(&p, 1.0).0, 1.0..2.0);
    }

    #[test]
    fn envelope_has_no_partial_last_bucket() {
        // 20 s at 0.5 ms, windows of 0.3 s: 40 001 samples, not a multiple of 600.
        let x: Vec<f64> = (0..=40_000).map(|i| i as f64 * 5e-4).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|t| (2.0 * std::f64::consts::PI * 5.0 * t).sin())
            .collect();
        let e = envelope(&x, &y, 600);
        assert!(e.iter().all(|p| p.1 > 0.99), "{:?}", e.last());
        assert!((e.last().unwrap().0 - 19.85).abs() < 0.01);
        assert!(e.windows(2).all(|w| w[0].0 < w[1].0));
        assert!(envelope(&[], &[], 10).is_empty());
        assert_eq!(envelope(&[0.0, 1.0], &[1.0, -3.0], 10), vec![(1.0, 3.0)]);
    }

    fn two_series_panel(label_a: &str, label_b: &str) -> Panel {
        Panel::new("errors", "t (s)", "e_s")
            .length()
            .x_fixed(0.0, 1.0)
            .with(Series::line(label_a, BLUE, vec![(0.0, 1e-6), (1.0, -1e-6)]))
            .with(Series::dashed(
                label_b,
                ORANGE,
                vec![(0.0, -2e-6), (1.0, 2e-6)],
            ))
    }

    #[test]
    fn legends_sit_outside_the_data() {
        let long = "Theorem 1: e^(−λt)V(0) + (ε/λ)(1 − e^(−λt)) with the smallest λ";
        let fig = Figure::new(
            "leg",
            "legends",
            vec![
                two_series_panel("PD", "CCC"),
                two_series_panel("V(t)", long),
                Panel::new("one", "t (s)", "y").with(Series::line("only", BLUE, vec![(0.0, 1.0)])),
            ],
            1,
            (900, 320),
        );
        let (svg, lay) = fig.to_svg_with_layout().unwrap();
        let (w, h) = fig.size_px();
        let whole = Rect {
            x0: 0,
            y0: 0,
            x1: w as i32,
            y1: h as i32,
        };
        for l in &lay[..2] {
            let lg = l.legend.expect("two labelled series get a legend");
            assert!(!lg.overlaps(&l.plot), "{lg:?} covers {:?}", l.plot);
            assert!(l.cell.contains(&lg), "{lg:?} outside {:?}", l.cell);
            assert!(whole.contains(&lg));
        }
        // Short labels go to the right, a long one below.
        assert!(lay[0].legend.unwrap().x0 >= lay[0].plot.x1);
        assert!(lay[1].legend.unwrap().y0 >= lay[1].plot.y1);
        // No one-entry legend.
        assert!(lay[2].legend.is_none());
        // Dashed series get a dashed swatch: several short path pieces in the orange.
        let orange_paths = svg.matches("stroke=\"#FF7F0E\"").count();
        assert!(orange_paths >= 3, "{orange_paths}");
        assert!(has(&svg, "CCC") && has(&svg, "PD"));
    }

    #[test]
    fn renders_svg_and_png_with_text() {
        let fig = Figure::new(
            "t",
            "A test figure",
            vec![
                two_series_panel("PD", "CCC"),
                Panel::new("log", "t (s)", "|e| (µm)")
                    .log()
                    .with(Series::dashed(
                        "bound",
                        BLACK,
                        vec![(0.0, 1.0), (1.0, 100.0)],
                    )),
            ],
            1,
            (400, 250),
        )
        .note("a note under the panels");
        let svg = fig.to_svg().unwrap();
        assert!(svg.contains("<svg") && svg.contains("e_s (µm)") && svg.contains("PD"));
        assert!(svg.contains("a note under the panels"));
        let long = fig.clone().note("word ".repeat(200));
        let lines = long.note_lines();
        assert!(lines.len() > 3, "{lines:?}");
        assert!(lines
            .iter()
            .all(|l| text_width_px(l, NOTE_FONT) <= 400 - 24));
        assert_eq!(
            long.size_px().1,
            fig.size_px().1 + NOTE_PX * (lines.len() as u32 - 1)
        );
        let png = fig.to_png().unwrap();
        assert_eq!(&png[1..4], b"PNG");
        // Same size as the SVG, anti-aliased (grey levels beyond the few line colours), and
        // with text drawn (the title row is not blank).
        let (w, h) = fig.size_px();
        assert_eq!(
            &png[16..24],
            &[&w.to_be_bytes()[..], &h.to_be_bytes()[..]].concat()[..]
        );
        let img = {
            use resvg::tiny_skia::Pixmap;
            Pixmap::decode_png(&png).unwrap()
        };
        let px = img.pixels();
        let title_dark = (0..40 * w as usize).filter(|&i| px[i].red() < 128).count();
        assert!(title_dark > 50, "{title_dark}");
        let mut greys = std::collections::BTreeSet::new();
        for p in px {
            if p.red() == p.green() && p.green() == p.blue() {
                greys.insert(p.red());
            }
        }
        assert!(greys.len() > 30, "{}", greys.len());
        assert!(svg_to_png("not an svg").is_err());
    }
}
