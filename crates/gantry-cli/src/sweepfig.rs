//! Figures and the sensitivity ranking of a campaign table (`gantry sweep`, `gantry merge`).
//!
//! Everything here is a pure function of the [`Table`] (and the sweep's name), so a merged
//! table gives byte-identical figures to the unsharded run. What is drawn:
//!
//! - `sweep_errors[_<base>]`: per base scenario, one panel per steady-state error metric the
//!   table has (`ss_e_s_rms_m`, `ss_e_x_rms_m`, `ss_e_s_max_m`, `ss_e_x_max_m`), one curve per
//!   controller: its **quantile function** (the empirical CDF with its axes swapped: sorted
//!   values against the fraction of runs), in µm, log axis when the values span more than two
//!   decades. The fraction counts every run of the group, so a controller whose runs failed or
//!   diverged has a curve that stops short of 1, and the notes give the count.
//! - `sweep_sensitivity[_<base>]`: one panel per swept field, the objective ([`objective_um`])
//!   against the field's value per controller: a scatter for Monte Carlo fields, the median
//!   with dashed 5 % and 95 % lines for grid fields.
//! - [`Sensitivity`] rows (written as `sensitivity.csv` and `sensitivity.md`): per base,
//!   controller and field, Spearman's ρ between the field's value and the objective, ranked by
//!   |ρ|.
//!
//! Cost is bounded: a series holds at most [`MAX_POINTS`] points (evenly spaced order
//! statistics for a quantile function, every k-th run in run order for a scatter), so a
//! million-run campaign draws as fast as a ten-thousand-run one.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use gantry_campaign::{CampaignError, Table};
use plotters::style::RGBColor;
use rayon::prelude::*;

use crate::figures::{add_distinct, controller_color, slug, Curve};
use crate::montecarlo::quantile;
use crate::plot::{Dash, Figure, Panel, Series};
use crate::report::controller_label;
use crate::scenario::ControllerKind;
use crate::tune::eval::Weights;

/// Most points per series (per controller and panel); larger groups are subsampled
/// deterministically.
pub const MAX_POINTS: usize = 2000;

/// A panel gets a log axis when its largest value exceeds its smallest by more than this.
pub const LOG_SPAN: f64 = 100.0;

/// The folder (inside the campaign's output folder) the figures go to.
pub const FIGURES_DIR: &str = "figures";

/// The ranking as CSV, beside the table.
pub const SENSITIVITY_CSV: &str = "sensitivity.csv";

/// The ranking as Markdown, beside the table.
pub const SENSITIVITY_MD: &str = "sensitivity.md";

/// Header row of [`SENSITIVITY_CSV`] (also how an existing file is recognised as ours).
pub const SENSITIVITY_HEADER: &str =
    "base,controller,field,kind,runs,failed,spearman_rho,abs_rho_rank";

/// The error metrics drawn as distributions, with their panel titles.
pub const DISTRIBUTION_METRICS: [(&str, &str); 4] = [
    ("ss_e_s_rms_m", "steady-state e_s RMS"),
    ("ss_e_x_rms_m", "steady-state e_x RMS"),
    ("ss_e_s_max_m", "steady-state max |e_s|"),
    ("ss_e_x_max_m", "steady-state max |e_x|"),
];

/// Value columns that are not swept fields.
const NOT_FIELDS: [&str; 4] = ["run", "base", "controller", "draw"];

/// The objective of one run, µm: the tuner's, `w_s·RMS e_s + w_x·RMS e_x` over the steady
/// window with its default weights (1, 1); `+∞` when the run failed or a value is not finite.
pub fn objective_um(ok: bool, ss_es_rms_m: f64, ss_ex_rms_m: f64) -> f64 {
    let w = Weights::default();
    let j = 1e6 * (w.sync * ss_es_rms_m + w.track * ss_ex_rms_m);
    if ok && j.is_finite() {
        j
    } else {
        f64::INFINITY
    }
}

/// How a swept field got its values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKind {
    /// A `[grid]` axis.
    Grid,
    /// A `[monte_carlo.fields]` draw.
    MonteCarlo,
}

impl FieldKind {
    /// The word in `sensitivity.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Grid => "grid",
            Self::MonteCarlo => "monte_carlo",
        }
    }
}

/// One row of the ranking: how strongly one field orders one controller's objective.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensitivity {
    /// The base scenario.
    pub base: String,
    /// The controller (`-` when the sweep does not list controllers).
    pub controller: String,
    /// The field's path.
    pub field: String,
    /// Grid or Monte Carlo.
    pub kind: FieldKind,
    /// Runs of this base and controller.
    pub runs: usize,
    /// Of those, runs that failed or diverged (ranked as the worst objective).
    pub failed: usize,
    /// Spearman's rank correlation of the field's value with the objective; `None` when it is
    /// undefined (fewer than 3 runs, a constant field or objective, a non-numeric field).
    pub rho: Option<f64>,
    /// 1 for the field with the largest |ρ| of this base and controller; `None` with `rho`.
    pub rank: Option<usize>,
    /// Why `rho` is undefined, when it is.
    pub why: Option<String>,
}

/// Everything drawn from a table: the figures, the ranking, and what was skipped and why.
#[derive(Clone, Debug)]
pub struct SweepFigures {
    /// The figures (names without extension).
    pub figures: Vec<Figure>,
    /// The ranking, grouped by base and controller (first-appearance order), by rank inside.
    pub sensitivity: Vec<Sensitivity>,
    /// One sentence per figure or part not drawn, saying why.
    pub skipped: Vec<String>,
}

/// Average ranks (1-based) of `v`, ties sharing their mean rank; `+∞` sorts last.
pub fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i + 1;
        while j < idx.len() && v[idx[j]] == v[idx[i]] {
            j += 1;
        }
        let mean = (i + j + 1) as f64 / 2.0;
        for &k in &idx[i..j] {
            r[k] = mean;
        }
        i = j;
    }
    r
}

/// Spearman's ρ of `x` and `y` (the Pearson correlation of their average ranks); `None` for
/// fewer than 3 pairs or when either is constant. NaN values are not allowed (callers map a
/// failed run to `+∞`).
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len().min(y.len());
    if n < 3 {
        return None;
    }
    let (rx, ry) = (ranks(&x[..n]), ranks(&y[..n]));
    let mean = (n as f64 + 1.0) / 2.0;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        let (da, db) = (a - mean, b - mean);
        sxy += da * db;
        sxx += da * da;
        syy += db * db;
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return None;
    }
    Some((sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

/// At most `max` elements of `v`, evenly spaced, keeping the first and the last.
fn subsample<T: Clone>(v: &[T], max: usize) -> Vec<T> {
    let n = v.len();
    if n <= max || max < 2 {
        return v.to_vec();
    }
    (0..max)
        .map(|i| v[i * (n - 1) / (max - 1)].clone())
        .collect()
}

/// A swept field's column and values.
struct Field {
    path: String,
    kind: FieldKind,
    col: usize,
    /// Levels in first-appearance order when a value is not a number (a categorical axis).
    levels: Option<Vec<String>>,
}

impl Field {
    /// The field's value in `cells` as a number (a categorical level's index).
    fn value(&self, cells: &[String]) -> f64 {
        let c = cells.get(self.col).map_or("", String::as_str);
        match &self.levels {
            Some(l) => l.iter().position(|x| x == c).map_or(f64::NAN, |i| i as f64),
            None => c.parse().unwrap_or(f64::NAN),
        }
    }
}

/// One controller's runs of one base.
struct Group<'a> {
    controller: String,
    rows: Vec<&'a [String]>,
}

fn controller_style(name: &str, i: usize) -> (String, RGBColor) {
    const OTHERS: [RGBColor; 4] = [
        RGBColor(60, 60, 60),
        RGBColor(188, 189, 34),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
    ];
    match ControllerKind::ALL.iter().find(|k| k.key() == name) {
        Some(&k) => (controller_label(k).to_string(), controller_color(k)),
        None if name == "-" => ("base controller".into(), OTHERS[0]),
        None => (name.to_string(), OTHERS[i % OTHERS.len()]),
    }
}

/// True when the finite positive values span more than [`LOG_SPAN`] and none is ≤ 0.
fn wants_log(values: impl Iterator<Item = f64>) -> bool {
    let (mut lo, mut hi, mut nonpos) = (f64::INFINITY, f64::NEG_INFINITY, false);
    for v in values.filter(|v| v.is_finite()) {
        nonpos |= v <= 0.0;
        lo = lo.min(v);
        hi = hi.max(v);
    }
    !nonpos && lo.is_finite() && hi / lo > LOG_SPAN
}

fn fig_name(stem: &str, base: &str, several: bool) -> String {
    if several {
        format!("{stem}_{}", slug(base))
    } else {
        stem.to_string()
    }
}

/// Builds the figures and the ranking of `table` (the campaign `name` titles the figures).
/// Errors only when the table lacks the columns every campaign table has (`status`).
pub fn build(table: &Table, name: &str) -> Result<SweepFigures, String> {
    let col = |c: &str| table.columns.iter().position(|x| x == c);
    let status = col("status").ok_or("the table has no `status` column")?;
    let base_col = col("base");
    let ctrl_col = col("controller");
    let draw_col = col("draw");
    let mut skipped = Vec::new();
    let mut fields: Vec<Field> = Vec::new();
    for (i, c) in table.columns[..status].iter().enumerate() {
        if NOT_FIELDS.contains(&c.as_str()) {
            continue;
        }
        let kind = if draw_col.is_some_and(|d| i > d) {
            FieldKind::MonteCarlo
        } else {
            FieldKind::Grid
        };
        let numeric = table.rows.iter().all(|(_, r)| {
            r.get(i)
                .is_some_and(|v| v.parse::<f64>().is_ok_and(f64::is_finite))
        });
        let levels = (!numeric).then(|| {
            let mut l: Vec<String> = Vec::new();
            for (_, r) in &table.rows {
                let v = r.get(i).cloned().unwrap_or_default();
                if !l.contains(&v) {
                    l.push(v);
                }
            }
            l
        });
        fields.push(Field {
            path: c.clone(),
            kind,
            col: i,
            levels,
        });
    }
    // Bases and controllers in order of first appearance (run order).
    let mut bases: Vec<(String, Vec<Group<'_>>)> = Vec::new();
    for (_, r) in &table.rows {
        let get = |c: Option<usize>| {
            c.and_then(|c| r.get(c))
                .cloned()
                .unwrap_or_else(|| "-".into())
        };
        let (b, k) = (get(base_col), get(ctrl_col));
        let bi = match bases.iter().position(|(x, _)| *x == b) {
            Some(i) => i,
            None => {
                bases.push((b, Vec::new()));
                bases.len() - 1
            }
        };
        let groups = &mut bases[bi].1;
        match groups.iter_mut().find(|g| g.controller == k) {
            Some(g) => g.rows.push(r),
            None => groups.push(Group {
                controller: k,
                rows: vec![r],
            }),
        }
    }
    if table.rows.is_empty() {
        skipped.push("every figure: the table has no runs".into());
    }
    let ok = |r: &[String]| r.get(status).is_some_and(|s| s == "ok");
    let metric = |r: &[String], c: usize| -> f64 {
        match r.get(c).and_then(|v| v.parse::<f64>().ok()) {
            Some(v) if ok(r) && v.is_finite() => v,
            _ => f64::INFINITY,
        }
    };
    let (es_col, ex_col) = (col("ss_e_s_rms_m"), col("ss_e_x_rms_m"));
    let objective = |r: &[String]| match (es_col, ex_col) {
        (Some(a), Some(b)) => objective_um(ok(r), metric(r, a), metric(r, b)),
        _ => f64::INFINITY,
    };
    let several = bases.len() > 1;
    let mut figures = Vec::new();
    let mut sensitivity = Vec::new();
    for (base, groups) in &bases {
        let failed: Vec<usize> = groups
            .iter()
            .map(|g| g.rows.iter().filter(|r| !ok(r)).count())
            .collect();
        let styles: Vec<(String, RGBColor)> = groups
            .iter()
            .enumerate()
            .map(|(i, g)| controller_style(&g.controller, i))
            .collect();
        let failed_note = {
            let parts: Vec<String> = groups
                .iter()
                .zip(&failed)
                .zip(&styles)
                .filter(|((_, f), _)| **f > 0)
                .map(|((g, f), (label, _))| format!("{label} {f} of {}", g.rows.len()))
                .collect();
            if parts.is_empty() {
                format!("Every run completed ({}).", table_runs(groups))
            } else {
                format!(
                    "Failed or diverged runs (not drawn; they rank as the worst objective): {}.",
                    parts.join(", ")
                )
            }
        };
        let all_failed = failed.iter().sum::<usize>() == table_runs(groups);
        let where_ = if several {
            format!(" of base {base}")
        } else {
            String::new()
        };
        // Distributions.
        let metrics: Vec<(usize, &str)> = DISTRIBUTION_METRICS
            .iter()
            .filter_map(|(c, t)| col(c).map(|i| (i, *t)))
            .collect();
        if metrics.is_empty() {
            skipped.push(format!(
                "error distributions{where_}: the table has none of the columns {}",
                DISTRIBUTION_METRICS.map(|m| m.0).join(", ")
            ));
        } else if all_failed {
            skipped.push(format!(
                "error distributions{where_}: every run failed or diverged ({} runs)",
                table_runs(groups)
            ));
        } else {
            let mut panels = Vec::new();
            let mut coinciding = Vec::new();
            for (c, title) in &metrics {
                let per: Vec<Vec<f64>> = groups
                    .iter()
                    .map(|g| {
                        let mut v: Vec<f64> = g
                            .rows
                            .iter()
                            .map(|r| metric(r, *c) * 1e6)
                            .filter(|v| v.is_finite())
                            .collect();
                        v.sort_by(f64::total_cmp);
                        v
                    })
                    .collect();
                let log = wants_log(per.iter().flatten().copied());
                let mut p = Panel::new(*title, "fraction of runs", &format!("{title} (µm)"))
                    .x_fixed(0.0, 1.0);
                if log {
                    p = p.log();
                }
                let mut curves: Vec<Curve> = Vec::new();
                for ((g, v), (label, color)) in groups.iter().zip(&per).zip(&styles) {
                    let n = g.rows.len() as f64;
                    let pts: Vec<(f64, f64)> = v
                        .iter()
                        .enumerate()
                        .map(|(i, x)| ((i as f64 + 0.5) / n, *x))
                        .collect();
                    let pts = subsample(&pts, MAX_POINTS);
                    match pts.len() {
                        0 => {}
                        1 => p = p.with(Series::points(label.clone(), *color, pts)),
                        _ => curves.push((label.clone(), *color, pts)),
                    }
                }
                let (p, same) = add_distinct(p, curves, 2);
                for (a, b) in same {
                    coinciding.push(format!("{title}: {a} ≈ {b}"));
                }
                panels.push(p);
            }
            let mut fig = Figure::new(
                fig_name("sweep_errors", base, several),
                format!("{name}{where_}: distribution of the errors over the runs"),
                panels,
                2,
                (560, 340),
            )
            .note(
                "Each curve is one controller's quantile function (its sorted values against \
                 the fraction of its runs; the value at 0.5 is the median); lower is better.",
            )
            .note(failed_note.clone());
            if !coinciding.is_empty() {
                fig = fig.note(format!(
                    "Within 2 % of each other, the second drawn dashed on top: {}.",
                    coinciding.join("; ")
                ));
            }
            figures.push(fig);
        }
        // Sensitivity.
        let objs: Vec<Vec<f64>> = groups
            .iter()
            .map(|g| g.rows.iter().map(|r| objective(r)).collect())
            .collect();
        for ((g, obj), f_count) in groups.iter().zip(&objs).zip(&failed) {
            let mut rows: Vec<Sensitivity> = fields
                .iter()
                .map(|f| {
                    let (rho, why) = if f.levels.is_some() {
                        (None, Some("not a number (a categorical axis)".to_string()))
                    } else if es_col.is_none() || ex_col.is_none() {
                        (None, Some("no ss_e_s_rms_m / ss_e_x_rms_m columns".into()))
                    } else {
                        let x: Vec<f64> = g.rows.iter().map(|r| f.value(r)).collect();
                        match spearman(&x, obj) {
                            Some(r) => (Some(r), None),
                            None if g.rows.len() < 3 => {
                                (None, Some(format!("{} runs (3 needed)", g.rows.len())))
                            }
                            None => (None, Some("the field or the objective is constant".into())),
                        }
                    };
                    Sensitivity {
                        base: base.clone(),
                        controller: g.controller.clone(),
                        field: f.path.clone(),
                        kind: f.kind,
                        runs: g.rows.len(),
                        failed: *f_count,
                        rho,
                        rank: None,
                        why,
                    }
                })
                .collect();
            rows.sort_by(|a, b| match (a.rho, b.rho) {
                (Some(x), Some(y)) => y.abs().total_cmp(&x.abs()),
                (Some(_), None) => std::cmp::Ordering::Less,
                (None, Some(_)) => std::cmp::Ordering::Greater,
                (None, None) => std::cmp::Ordering::Equal,
            });
            let mut k = 0;
            for r in &mut rows {
                if r.rho.is_some() {
                    k += 1;
                    r.rank = Some(k);
                }
            }
            sensitivity.extend(rows);
        }
        if fields.is_empty() {
            skipped.push(format!(
                "sensitivity figure{where_}: the sweep has no swept field"
            ));
        } else if table_runs(groups) < 2 {
            skipped.push(format!(
                "sensitivity figure{where_}: one run, nothing to compare"
            ));
        } else if all_failed || es_col.is_none() || ex_col.is_none() {
            skipped.push(format!(
                "sensitivity figure{where_}: no run has an objective (every run failed, or \
                 the table has no ss_e_s_rms_m / ss_e_x_rms_m)"
            ));
        } else {
            for f in &fields {
                let mut panels = Vec::new();
                for ((g, obj), (label, color)) in groups.iter().zip(&objs).zip(&styles) {
                    let pairs: Vec<(f64, f64)> = g
                        .rows
                        .iter()
                        .zip(obj)
                        .map(|(r, o)| (f.value(r), *o))
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .collect();
                    let x_label = match &f.levels {
                        Some(_) => format!("{} (level)", f.path),
                        None => f.path.clone(),
                    };
                    let rho = sensitivity
                        .iter()
                        .find(|r| {
                            r.base == *base && r.controller == g.controller && r.field == f.path
                        })
                        .and_then(|r| r.rho);
                    let title = match rho {
                        Some(r) => format!("{label} (Spearman ρ = {r:+.2})"),
                        None => label.clone(),
                    };
                    let mut p = Panel::new(title, &x_label, "objective (µm)");
                    if wants_log(pairs.iter().map(|(_, y)| *y)) {
                        p = p.log();
                    }
                    // 3 % of room on each side, so the extreme dots are not cut by the axes.
                    let (x0, x1) = pairs
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, (x, _)| {
                            (a.0.min(*x), a.1.max(*x))
                        });
                    if x1 > x0 {
                        let pad = 0.03 * (x1 - x0);
                        p = p.x_fixed(x0 - pad, x1 + pad);
                    }
                    match f.kind {
                        FieldKind::MonteCarlo => {
                            p = p.with(Series::points("", *color, subsample(&pairs, MAX_POINTS)));
                        }
                        FieldKind::Grid => {
                            let mut by: BTreeMap<u64, (f64, Vec<f64>)> = BTreeMap::new();
                            for (x, y) in &pairs {
                                by.entry(ordered_key(*x))
                                    .or_insert((*x, Vec::new()))
                                    .1
                                    .push(*y);
                            }
                            let q = |qq: f64| -> Vec<(f64, f64)> {
                                by.values().map(|(x, ys)| (*x, quantile(ys, qq))).collect()
                            };
                            let med = q(0.5);
                            p = p.with(if med.len() < 2 {
                                Series::points("median", *color, med)
                            } else {
                                Series::line("median", *color, med).with_width(2)
                            });
                            let several_per_level = by.values().any(|(_, ys)| ys.len() > 1);
                            for (qq, l) in [(0.05, "5 % and 95 %"), (0.95, "")] {
                                let band = q(qq);
                                if several_per_level && band.len() >= 2 {
                                    p = p.with(
                                        Series::line(l, *color, band)
                                            .with_dash(Dash::Dashed)
                                            .with_width(1),
                                    );
                                }
                            }
                        }
                    }
                    panels.push(p);
                }
                let mut fig = Figure::new(
                    fig_name(
                        &format!("sweep_sensitivity_{}", slug(&f.path)),
                        base,
                        several,
                    ),
                    format!(
                        "{name}{where_}: objective against {} ({})",
                        f.path,
                        f.kind.as_str().replace('_', " ")
                    ),
                    panels,
                    groups.len().clamp(1, 3),
                    (440, 320),
                )
                .note(format!(
                    "Objective = RMS e_s + RMS e_x over the steady window, µm (the tuner's, \
                     weights 1, 1), per controller. {} Spearman's ρ of every field: \
                     sensitivity.csv.",
                    match f.kind {
                        FieldKind::MonteCarlo => format!(
                            "One dot per run (at most {MAX_POINTS} per controller: evenly \
                             spaced in run order)."
                        ),
                        FieldKind::Grid => "The median over the runs at each value; dashed: \
                                            the 5 % and 95 % quantiles."
                            .to_string(),
                    }
                ))
                .note(failed_note.clone());
                if let Some(l) = &f.levels {
                    let list: Vec<String> = l
                        .iter()
                        .enumerate()
                        .map(|(i, v)| format!("{i} = {v}"))
                        .collect();
                    fig = fig.note(format!("Levels: {}.", list.join(", ")));
                }
                figures.push(fig);
            }
        }
    }
    Ok(SweepFigures {
        figures,
        sensitivity,
        skipped,
    })
}

fn table_runs(groups: &[Group<'_>]) -> usize {
    groups.iter().map(|g| g.rows.len()).sum()
}

/// A key whose unsigned order is the numeric order of finite `x`.
fn ordered_key(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b | (1 << 63)
    }
}

fn rho_cell(r: &Sensitivity) -> String {
    r.rho.map_or_else(String::new, |v| format!("{v:.4}"))
}

/// The ranking as CSV (header [`SENSITIVITY_HEADER`]; ρ with 4 decimals, empty when
/// undefined).
pub fn sensitivity_csv(rows: &[Sensitivity]) -> Result<String, String> {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    w.write_record(SENSITIVITY_HEADER.split(','))
        .map_err(|e| e.to_string())?;
    for r in rows {
        w.write_record([
            r.base.clone(),
            r.controller.clone(),
            r.field.clone(),
            r.kind.as_str().into(),
            r.runs.to_string(),
            r.failed.to_string(),
            rho_cell(r),
            r.rank.map_or_else(String::new, |k| k.to_string()),
        ])
        .map_err(|e| e.to_string())?;
    }
    String::from_utf8(w.into_inner().map_err(|e| e.to_string())?).map_err(|e| e.to_string())
}

/// The ranking as Markdown, with the objective's definition and why a ρ is undefined.
pub fn sensitivity_markdown(rows: &[Sensitivity], name: &str) -> String {
    let mut out = format!(
        "# {name}: sensitivity of the objective to each swept field\n\n\
         Objective = RMS e_s + RMS e_x over the steady window (µm; the tuner's, weights 1, 1); \
         a failed or diverged run counts as the worst. ρ = Spearman's rank correlation of the \
         field's value with the objective over the runs of one base and controller; fields \
         ranked by |ρ|.\n\n\
         | base | controller | rank | field | kind | ρ | runs | failed |\n\
         |---|---|---:|---|---|---:|---:|---:|\n"
    );
    for r in rows {
        let rho = match (&r.rho, &r.why) {
            (Some(v), _) => format!("{v:+.3}"),
            (None, Some(w)) => format!("– ({w})"),
            (None, None) => "–".into(),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | `{}` | {} | {rho} | {} | {} |",
            r.base,
            r.controller,
            r.rank.map_or_else(|| "–".into(), |k| k.to_string()),
            r.field,
            r.kind.as_str(),
            r.runs,
            r.failed
        );
    }
    if rows.is_empty() {
        out.push_str("\n(no swept field: nothing to rank)\n");
    }
    out
}

/// Refuses, before a campaign runs, outputs that are in the way: `DIR/figures` that is not a
/// folder, or a `sensitivity.csv`/`.md` gantry did not write.
pub fn check_outputs(dir: &Path) -> Result<(), CampaignError> {
    let refuse = |p: &Path, what: &str| {
        CampaignError::BadOption(format!(
            "{} exists and is not {what}; move it away or choose another --out",
            p.display()
        ))
    };
    let figs = dir.join(FIGURES_DIR);
    if std::fs::symlink_metadata(&figs).is_ok() && !figs.is_dir() {
        return Err(refuse(&figs, "a folder"));
    }
    let csv = dir.join(SENSITIVITY_CSV);
    if std::fs::symlink_metadata(&csv).is_ok()
        && !std::fs::read(&csv).is_ok_and(|b| b.starts_with(SENSITIVITY_HEADER.as_bytes()))
    {
        return Err(refuse(&csv, "a table gantry wrote"));
    }
    let md = dir.join(SENSITIVITY_MD);
    if std::fs::symlink_metadata(&md).is_ok()
        && !std::fs::read(&md).is_ok_and(|b| b.starts_with(b"# ") && contains(&b, b"sensitivity"))
    {
        return Err(refuse(&md, "a ranking gantry wrote"));
    }
    Ok(())
}

fn contains(h: &[u8], n: &[u8]) -> bool {
    h.windows(n.len()).any(|w| w == n)
}

/// Whether `bytes` are an image a figure may replace (SVG text or a PNG).
fn is_image(bytes: &[u8]) -> bool {
    bytes.starts_with(b"\x89PNG") || bytes.starts_with(b"<svg") || bytes.starts_with(b"<?xml")
}

/// Renders every figure (SVG and PNG, in parallel) and writes them into `DIR/figures/`, and
/// the ranking as `DIR/sensitivity.csv` and `.md`; returns the files written. Everything is
/// rendered before the first file is written, and each file is written atomically; an
/// existing file of the same name is replaced only if it is an image (or our ranking).
pub fn write(dir: &Path, f: &SweepFigures, name: &str) -> Result<Vec<PathBuf>, CampaignError> {
    let out = |e: String| CampaignError::Output(e);
    check_outputs(dir)?;
    let rendered: Vec<(String, String, Vec<u8>)> = f
        .figures
        .par_iter()
        .map(|fig| {
            let svg = fig.to_svg().map_err(|e| e.to_string())?;
            let png = crate::plot::svg_to_png(&svg).map_err(|e| format!("{}: {e}", fig.name))?;
            Ok((fig.name.clone(), svg, png))
        })
        .collect::<Result<_, String>>()
        .map_err(out)?;
    let figs = dir.join(FIGURES_DIR);
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    for (n, svg, png) in rendered {
        files.push((figs.join(format!("{n}.svg")), svg.into_bytes()));
        files.push((figs.join(format!("{n}.png")), png));
    }
    for (p, _) in &files {
        if std::fs::symlink_metadata(p).is_ok() && !std::fs::read(p).is_ok_and(|b| is_image(&b)) {
            return Err(CampaignError::BadOption(format!(
                "{} exists and is not an image; move it away or choose another --out",
                p.display()
            )));
        }
    }
    files.push((
        dir.join(SENSITIVITY_CSV),
        sensitivity_csv(&f.sensitivity).map_err(out)?.into_bytes(),
    ));
    files.push((
        dir.join(SENSITIVITY_MD),
        sensitivity_markdown(&f.sensitivity, name).into_bytes(),
    ));
    std::fs::create_dir_all(&figs)
        .map_err(|e| out(format!("cannot create {}: {e}", figs.display())))?;
    for (p, bytes) in &files {
        gantry_campaign::write_atomic(p, bytes)
            .map_err(|e| out(format!("cannot write {}: {e}", p.display())))?;
    }
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranks_share_ties_and_put_infinity_last() {
        assert_eq!(
            ranks(&[3.0, 1.0, f64::INFINITY, 1.0]),
            vec![3.0, 1.5, 4.0, 1.5]
        );
    }

    #[test]
    fn spearman_is_one_for_a_monotone_map_and_undefined_when_constant() {
        let x: Vec<f64> = (0..20).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|v| (v * 0.3).exp()).collect();
        assert!((spearman(&x, &y).unwrap() - 1.0).abs() < 1e-12);
        let neg: Vec<f64> = y.iter().map(|v| -v).collect();
        assert!((spearman(&x, &neg).unwrap() + 1.0).abs() < 1e-12);
        assert_eq!(spearman(&x, &[2.0; 20]), None);
        assert_eq!(spearman(&x[..2], &y[..2]), None);
    }

    #[test]
    fn subsample_is_bounded_and_keeps_the_ends() {
        let v: Vec<usize> = (0..10_001).collect();
        let s = subsample(&v, 2000);
        assert_eq!(s.len(), 2000);
        assert_eq!((s[0], s[1999]), (0, 10_000));
        assert!(s.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn ordered_key_orders_numbers() {
        let v = [-3.0, -0.5, 0.0, 0.25, 7.0];
        assert!(v.windows(2).all(|w| ordered_key(w[0]) < ordered_key(w[1])));
    }
}
