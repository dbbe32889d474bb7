//! The figures of a run or of the paper experiment, built as [`Figure`] descriptions.
//!
//! Units: time in s on axes fixed to `[0, T]`; positions and errors are given to the plot in
//! metres and drawn in the unit their magnitude calls for (nm … m, see
//! [`crate::plot::length_unit`]); forces in N. Each controller keeps its colour in every figure
//! ([`controller_color`]); a grid of force panels shares one y scale.

use gantry_core::params::{XI_NAMES, XI_UNITS};
use gantry_sim::profile::{Disturbance, ForceProfile};
use plotters::style::RGBColor;

use crate::plot::{decimate_minmax, envelope, Dash, Figure, Panel, Series};
use crate::run::RunResult;
use crate::scenario::{ControllerKind, ControllerSpec};
use crate::trace::fraction_within;

/// Points per series after decimation (min and max per bucket: twice this many buckets' worth).
const BUCKETS: usize = 900;
/// Length of the zoomed tail panels, s.
const TAIL_S: f64 = 2.0;
/// Two curves "coincide" when they differ by at most this fraction of the first one's peak.
const COINCIDE: f64 = 0.02;

/// The colour of a controller, the same in every figure.
pub fn controller_color(k: ControllerKind) -> RGBColor {
    match k {
        ControllerKind::Pd => RGBColor(31, 119, 180),
        ControllerKind::Ccc => RGBColor(255, 127, 14),
        ControllerKind::MasterSlave => RGBColor(148, 103, 189),
        ControllerKind::Rscr => RGBColor(44, 160, 44),
        ControllerKind::Arscr => RGBColor(214, 39, 40),
        ControllerKind::OpenLoop => RGBColor(140, 86, 75),
        ControllerKind::Lqg => RGBColor(23, 190, 207),
    }
}

/// The colour as CSS `#rrggbb`.
pub fn css_color(k: ControllerKind) -> String {
    let RGBColor(r, g, b) = controller_color(k);
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// A darker shade (the second motor's force, drawn dashed over the first's).
fn darker(c: RGBColor) -> RGBColor {
    let mix = |v: u8| (u16::from(v) * 5 / 10) as u8;
    RGBColor(mix(c.0), mix(c.1), mix(c.2))
}

const BLACK: RGBColor = RGBColor(0, 0, 0);
const GREY: RGBColor = RGBColor(130, 130, 130);
const SAT_RED: RGBColor = RGBColor(180, 30, 30);
const DIST: [RGBColor; 2] = [RGBColor(0, 150, 136), RGBColor(120, 60, 160)];

fn pts(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    decimate_minmax(t, y, BUCKETS)
}

fn kind(r: &RunResult) -> ControllerKind {
    r.scenario.controller.kind()
}

/// The run's time span `[0, T]`: the scenario's duration (the axis stays `[0, T]` for a run
/// that stopped early, so the stop is visible).
fn span(r: &RunResult) -> (f64, f64) {
    let t1 = r.scenario.sim.duration_s;
    if t1.is_finite() && t1 > 0.0 {
        (0.0, t1)
    } else {
        (0.0, r.trace.t_s.last().copied().unwrap_or(1.0).max(1e-9))
    }
}

fn common_span(runs: &[&RunResult]) -> (f64, f64) {
    let t1 = runs.iter().map(|r| span(r).1).fold(0.0, f64::max);
    (0.0, if t1 > 0.0 { t1 } else { 1.0 })
}

/// The legend names of runs drawn together: the controller's, with the scenario's name added
/// where two runs of one controller meet (`gantry compare` of two PD tunings).
pub fn run_labels(runs: &[&RunResult]) -> Vec<String> {
    runs.iter()
        .map(|r| {
            let l = crate::report::controller_label(kind(r));
            if runs.iter().filter(|q| kind(q) == kind(r)).count() > 1 {
                format!("{l} · {}", r.scenario.name)
            } else {
                l.to_string()
            }
        })
        .collect()
}

/// Each run's colour: its controller's, a darker shade for every second run of one controller.
fn run_colors(runs: &[&RunResult]) -> Vec<RGBColor> {
    (0..runs.len())
        .map(|i| {
            let c = controller_color(kind(runs[i]));
            let before = runs[..i]
                .iter()
                .filter(|q| kind(q) == kind(runs[i]))
                .count();
            if before % 2 == 1 {
                darker(c)
            } else {
                c
            }
        })
        .collect()
}

/// Index of the first sample at or after `t`.
fn from(r: &RunResult, t: f64) -> usize {
    r.trace.t_s.partition_point(|&s| s < t)
}

/// A name as a file stem: ASCII letters and digits lower-cased, anything else `_`.
pub fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect()
}

/// The step times of a run's deterministic disturbances, with a label each.
fn disturbance_steps(r: &RunResult) -> Vec<(f64, String)> {
    let mut out: Vec<(f64, String)> = Vec::new();
    for (i, d) in r.scenario.sim.disturbance.iter().enumerate() {
        if let Disturbance::Profile(ForceProfile::Step { t_s, .. }) = d {
            match out.iter_mut().find(|(t, _)| t == t_s) {
                Some(m) => m.1 = "d1, d2 step".into(),
                None => out.push((*t_s, format!("d{} step", i + 1))),
            }
        }
    }
    out
}

fn with_markers(mut p: Panel, marks: &[(f64, String)]) -> Panel {
    for (t, l) in marks {
        p = p.mark(*t, l.clone());
    }
    p
}

/// Tracking and synchronous error of one run (the paper's Figs. 5–11); an open-loop run shows
/// the motor positions instead of a tracking error it has no reference for.
pub fn run_overview(r: &RunResult, name: &str, title: &str) -> Figure {
    let tr = &r.trace;
    let c = controller_color(kind(r));
    let (t0, t1) = span(r);
    let marks = disturbance_steps(r);
    let first = if kind(r) == ControllerKind::OpenLoop {
        Panel::new(
            "motor positions x1 (solid), x2 (dashed)",
            "t (s)",
            "position",
        )
        .with(Series::line("x1", c, pts(&tr.t_s, &tr.x1_m)).with_width(2))
        .with(Series::dashed("x2", darker(c), pts(&tr.t_s, &tr.x2_m)))
    } else {
        Panel::new("tracking error e_x = (x1 + x2)/2 − x_d", "t (s)", "e_x").with(Series::line(
            "",
            c,
            pts(&tr.t_s, &tr.e_x_m),
        ))
    };
    let sync = Panel::new("synchronous error e_s = x1 − x2", "t (s)", "e_s").with(Series::line(
        "",
        c,
        pts(&tr.t_s, &tr.e_s_m),
    ));
    let panels = [first, sync]
        .into_iter()
        .map(|p| with_markers(p.length().x_fixed(t0, t1), &marks))
        .collect();
    Figure::new(name, title, panels, 1, (1000, 300))
}

/// The reference trajectories of the runs (the paper's Fig. 4), one series per distinct label.
pub fn references(runs: &[&RunResult], name: &str) -> Figure {
    let (t0, t1) = common_span(runs);
    let mut p = Panel::new("reference inputs", "t (s)", "x_d")
        .length()
        .x_fixed(t0, t1);
    let colors = [BLACK, RGBColor(0, 114, 178), GREY, RGBColor(204, 121, 167)];
    let mut seen: Vec<&str> = Vec::new();
    for r in runs {
        let l = r.scenario.reference_label.as_str();
        if seen.contains(&l) {
            continue;
        }
        let col = colors[seen.len() % colors.len()];
        seen.push(l);
        p = p.with(Series::line(l, col, pts(&r.trace.t_s, &r.trace.x_ref_m)).with_width(2));
    }
    Figure::new(
        name,
        "Reference inputs (cf. paper Fig. 4)",
        vec![p],
        1,
        (1000, 380),
    )
}

/// The deterministic disturbance forces of a run at its sample times (random ones are not
/// reproduced here: `None` for them and for no disturbance).
fn disturbance_series(r: &RunResult) -> [Option<Vec<f64>>; 2] {
    let d = &r.scenario.sim.disturbance;
    let eval = |d: &Disturbance| match d {
        Disturbance::Profile(p) => Some(r.trace.t_s.iter().map(|&t| p.eval(t)).collect()),
        _ => None,
    };
    [eval(&d[0]), eval(&d[1])]
}

/// True when the reference has many cycles in the run (S2's 40), so a zoom is needed.
fn many_cycles(r: &RunResult) -> bool {
    let x = &r.trace.x_ref_m;
    if x.is_empty() {
        return false;
    }
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let crossings = x
        .windows(2)
        .filter(|w| (w[0] - mean) * (w[1] - mean) < 0.0)
        .count();
    crossings > 20
}

/// Forces `u1`, `u2` of each run, one panel per run, every panel on one y scale, with the
/// saturation (±peak) and continuous-rating lines and any deterministic disturbance (the
/// paper's Figs. 12–13). A reference with many cycles adds a panel of the last 2 s per run.
pub fn forces(runs: &[&RunResult], name: &str, title: &str) -> Figure {
    let (t0, t1) = common_span(runs);
    let zoom = runs.iter().any(|r| many_cycles(r));
    let mut peak = f64::INFINITY;
    let mut cont = f64::INFINITY;
    let mut max_abs: f64 = 0.0;
    for r in runs {
        let l = &r.scenario.sim.limits;
        peak = peak.min(l.peak_n[0].min(l.peak_n[1]));
        cont = cont.min(l.continuous_n[0].min(l.continuous_n[1]));
        for v in r.trace.u1_n.iter().chain(&r.trace.u2_n) {
            if v.is_finite() {
                max_abs = max_abs.max(v.abs());
            }
        }
        for d in disturbance_series(r).into_iter().flatten() {
            max_abs = d
                .iter()
                .filter(|v| v.is_finite())
                .fold(max_abs, |m, v| m.max(v.abs()));
        }
    }
    let show_cont = cont.is_finite();
    let show_peak = peak.is_finite() && max_abs >= 0.8 * peak;
    let top = if show_peak {
        peak
    } else if show_cont {
        max_abs.max(cont)
    } else {
        max_abs.max(1.0)
    } * 1.08;
    let mut panels = Vec::new();
    for ((r, name), c) in runs.iter().zip(run_labels(runs)).zip(run_colors(runs)) {
        let tr = &r.trace;
        let dist = disturbance_series(r);
        let marks = disturbance_steps(r);
        let make = |title: String, a: usize, x0: f64, x1: f64| {
            let t = &tr.t_s[a.min(tr.t_s.len())..];
            let cut = |v: &[f64]| v[a.min(v.len())..].to_vec();
            let mut p = Panel::new(title, "t (s)", "force (N)")
                .x_fixed(x0, x1)
                .y_fixed(-top, top);
            if show_cont {
                p = p
                    .with(Series::hline("±cont.", GREY, cont, (x0, x1)))
                    .with(Series::hline("", GREY, -cont, (x0, x1)));
            }
            if show_peak {
                p = p
                    .with(Series::hline("±peak", SAT_RED, peak, (x0, x1)))
                    .with(Series::hline("", SAT_RED, -peak, (x0, x1)));
            }
            for (i, d) in dist.iter().enumerate() {
                if let Some(d) = d {
                    p = p.with(
                        Series::line(format!("d{}", i + 1), DIST[i], pts(t, &cut(d))).with_width(2),
                    );
                }
            }
            p = p
                .with(Series::line("u1", c, pts(t, &cut(&tr.u1_n))).with_width(2))
                .with(Series::dashed("u2", darker(c), pts(t, &cut(&tr.u2_n))).with_width(1));
            with_markers(p, &marks)
        };
        let label = format!("{name} on {}", r.scenario.reference_label);
        panels.push(make(label.clone(), 0, t0, t1));
        if zoom {
            let a = from(r, t1 - TAIL_S);
            panels.push(make(
                format!("{label}, last {TAIL_S} s"),
                a,
                t1 - TAIL_S,
                t1,
            ));
        }
    }
    let columns = if panels.len() > 1 { 2 } else { 1 };
    let mut f = Figure::new(
        name,
        title,
        panels,
        columns,
        if columns == 2 {
            (760, 320)
        } else {
            (1000, 360)
        },
    );
    let mut note = String::from("All panels share one force scale.");
    if show_cont {
        note.push_str(&format!(" ±cont.: continuous rating {cont} N."));
    }
    if show_peak {
        note.push_str(&format!(" ±peak: saturation {peak} N."));
    } else if peak.is_finite() {
        note.push_str(&format!(
            " Saturation ±{peak} N lies outside the axis (|u| ≤ {max_abs:.0} N)."
        ));
    }
    f = f.note(note);
    if runs.iter().any(|r| {
        r.scenario
            .sim
            .disturbance
            .iter()
            .any(|d| matches!(d, Disturbance::Random { .. }))
    }) {
        f = f.note("The random disturbance is not drawn (it is generated inside the simulator).");
    }
    f
}

/// `(x, y)` of a series interpolated at `x` (samples sorted by `x`).
fn value_at(p: &[(f64, f64)], x: f64) -> Option<f64> {
    let i = p.partition_point(|q| q.0 < x);
    match (i.checked_sub(1).and_then(|j| p.get(j)), p.get(i)) {
        (Some(a), Some(b)) if b.0 > a.0 => Some(a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0)),
        (_, Some(b)) => Some(b.1),
        (Some(a), None) => Some(a.1),
        _ => None,
    }
}

/// True when curve `b` lies within [`COINCIDE`] of `a`'s peak everywhere `a` is sampled.
fn coincide(a: &[(f64, f64)], b: &[(f64, f64)]) -> bool {
    let peak = a.iter().fold(0.0_f64, |m, p| m.max(p.1.abs()));
    if a.is_empty() || b.is_empty() || peak <= 0.0 {
        return false;
    }
    a.iter()
        .all(|&(x, y)| value_at(b, x).is_some_and(|v| (v - y).abs() <= COINCIDE * peak))
}

/// A labelled curve: `(label, colour, points)`.
pub(crate) type Curve = (String, RGBColor, Vec<(f64, f64)>);

/// Adds `(label, colour, points)` curves to `p`; one that coincides with an earlier curve is
/// drawn dashed on top and says so in its label. Returns the coincidences, for a note.
pub(crate) fn add_distinct(
    mut p: Panel,
    curves: Vec<Curve>,
    width: u32,
) -> (Panel, Vec<(String, String)>) {
    let mut same = Vec::new();
    let mut drawn: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (label, color, points) in curves {
        let twin = drawn
            .iter()
            .find(|(_, q)| coincide(q, &points))
            .map(|(l, _)| l.clone());
        let s = match &twin {
            Some(t) => {
                same.push((label.clone(), t.clone()));
                Series::line(format!("{label} (≈ {t}, dashed)"), color, points.clone())
                    .with_dash(Dash::Dashed)
                    .with_width(2)
            }
            None => Series::line(label.clone(), color, points.clone()).with_width(width),
        };
        p = p.with(s);
        drawn.push((label, points));
    }
    (p, same)
}

/// Overlay of the controllers on one reference: error envelopes (log scale) over the whole run
/// and the raw errors over the last two seconds. A curve that coincides with another (within
/// 2 % of its peak) is dashed and named in a note.
pub fn comparison(runs: &[&RunResult], name: &str, title: &str) -> Figure {
    let (t0, t1) = common_span(runs);
    let mut env_s = Vec::new();
    let mut env_x = Vec::new();
    let mut tail_s = Vec::new();
    let mut tail_x = Vec::new();
    for ((r, l), c) in runs.iter().zip(run_labels(runs)).zip(run_colors(runs)) {
        let tr = &r.trace;
        // 0.25 s windows, in rows of the thinned trace (about two rows per bucket).
        let row_s = match (tr.t_s.first(), tr.t_s.last()) {
            (Some(a), Some(b)) if tr.len() > 1 && b > a => (b - a) / (tr.len() - 1) as f64,
            _ => r.scenario.sim.ts_s,
        };
        let w = (0.25 / row_s).round().max(1.0) as usize;
        env_s.push((l.clone(), c, envelope(&tr.t_s, &tr.e_s_m, w)));
        env_x.push((l.clone(), c, envelope(&tr.t_s, &tr.e_x_m, w)));
        let i0 = from(r, t1 - TAIL_S);
        tail_s.push((
            l.clone(),
            c,
            pts(&tr.t_s[i0..], &tr.e_s_m[i0.min(tr.e_s_m.len())..]),
        ));
        tail_x.push((
            l,
            c,
            pts(&tr.t_s[i0..], &tr.e_x_m[i0.min(tr.e_x_m.len())..]),
        ));
    }
    let mut notes = Vec::new();
    let mut panel = |title: &str, y: &str, log: bool, tail: bool, curves, what: &str| {
        let mut p = Panel::new(title, "t (s)", y).length();
        p = if tail {
            p.x_fixed(t1 - TAIL_S, t1)
        } else {
            p.x_fixed(t0, t1)
        };
        if log {
            p = p.log();
        }
        let (p, same) = add_distinct(p, curves, 2);
        for (a, b) in same {
            let n = format!(
                "{a}'s {what} coincides with {b}'s (within 2 % of the peak): drawn dashed."
            );
            if !notes.contains(&n) {
                notes.push(n);
            }
        }
        p
    };
    let panels = vec![
        panel(
            "|e_s| envelope (max per 0.25 s)",
            "|e_s|",
            true,
            false,
            env_s,
            "e_s",
        ),
        panel(
            "|e_x| envelope (max per 0.25 s)",
            "|e_x|",
            true,
            false,
            env_x,
            "e_x",
        ),
        panel("e_s, last 2 s", "e_s", false, true, tail_s, "e_s"),
        panel("e_x, last 2 s", "e_x", false, true, tail_x, "e_x"),
    ];
    let mut f = Figure::new(name, title, panels, 2, (760, 340));
    for n in notes {
        f = f.note(n);
    }
    f
}

/// Whether an estimate has settled: `None` when it has, else why not. Over the last 10 % of
/// the run it must not end at a bound (within 0.2 % of the bound range), not drift (its mean
/// differs from the preceding 10 %'s by more than 0.5 % of the bound range) and not swing over
/// more than 20 % of the bound range.
fn not_converged(y: &[f64], t: &[f64], lo: f64, hi: f64) -> Option<String> {
    let (Some(&last), Some(&t_end)) = (y.last(), t.last()) else {
        return None;
    };
    let span = (hi - lo).abs().max(f64::MIN_POSITIVE);
    if (last - lo).abs() <= 0.002 * span {
        return Some("ends at its lower bound".into());
    }
    if (hi - last).abs() <= 0.002 * span {
        return Some("ends at its upper bound".into());
    }
    let n = y.len().min(t.len());
    let i9 = t[..n].partition_point(|&s| s < 0.9 * t_end).min(n - 1);
    let i8 = t[..n].partition_point(|&s| s < 0.8 * t_end).min(i9);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let tail = &y[i9..n];
    let (mn, mx) = tail
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    if mx - mn > 0.2 * span {
        return Some(format!(
            "swings over {:.0} % of its bound range",
            100.0 * (mx - mn) / span
        ));
    }
    if i8 < i9 {
        let drift = mean(tail) - mean(&y[i8..i9]);
        if drift.abs() > 0.005 * span {
            return Some(format!(
                "still drifting ({:+.1} % of its bound range over the last 10 %)",
                100.0 * drift / span
            ));
        }
    }
    None
}

/// Parameter estimates `ξ̂(t)` against the plant's true values and the bounds `[ξmin, ξmax]`,
/// each panel flagged "not converged" when its estimate still moves over the last 10 % of the
/// run or ends at a bound. `None` when the run has no estimate.
pub fn estimates(r: &RunResult, name: &str, title: &str) -> Option<Figure> {
    let tr = &r.trace;
    if tr.xi_hat.is_empty() {
        return None;
    }
    let (lo, hi) = match &r.scenario.controller {
        ControllerSpec::Arscr(p) | ControllerSpec::Rscr(p) => (p.xi_min, p.xi_max),
        _ => return None,
    };
    let truth = r.scenario.sim.plant.xi();
    let c = controller_color(kind(r));
    let (t0, t1) = span(r);
    let n = tr.xi_hat.len().min(tr.t_s.len());
    let t = &tr.t_s[..n];
    let mut flagged = Vec::new();
    let panels = (0..9)
        .map(|j| {
            let y: Vec<f64> = tr.xi_hat[..n].iter().map(|x| x[j]).collect();
            let flag = not_converged(&y, t, lo[j], hi[j]);
            let mut title = format!("{} ({})", XI_NAMES[j], XI_UNITS[j]);
            if let Some(why) = &flag {
                title.push_str(" — NOT CONVERGED");
                flagged.push(format!("{} {why}", XI_NAMES[j]));
            }
            // Bounds first, the estimate last and thick, so no dashed line breaks it up.
            Panel::new(title, "t (s)", XI_UNITS[j])
                .x_fixed(t0, t1)
                .with(Series::hline("bounds", GREY, lo[j], (t0, t1)))
                .with(Series::hline("", GREY, hi[j], (t0, t1)))
                .with(Series::hline("true", BLACK, truth[j], (t0, t1)).with_width(2))
                .with(Series::line("estimate", c, pts(t, &y)).with_width(3))
        })
        .collect();
    let mut f = Figure::new(name, title, panels, 3, (520, 280));
    if !flagged.is_empty() {
        f = f.note(format!("Not converged: {}.", flagged.join("; ")));
    }
    Some(f)
}

/// `V(t)` of each run that reports it, against Theorem 1's bound
/// `V(0)·e^(−λt) + (ε/λ)(1 − e^(−λt))` with the controller's nominal `ε` and the run's smallest
/// `λ`, and against the sample-wise bound with the controller's effective `ε(t)` (its robust
/// gain is capped in discrete time, see `gantry_core::control::arscr`). `None` when no run has `V`.
pub fn lyapunov(runs: &[&RunResult], name: &str, title: &str) -> Option<Figure> {
    let mut notes = Vec::new();
    let labels = run_labels(runs);
    let colors = run_colors(runs);
    let panels: Vec<Panel> = runs
        .iter()
        .zip(labels.iter().zip(colors))
        .filter(|(r, _)| !r.trace.lyapunov.is_empty())
        .map(|(r, (label, c))| {
            let tr = &r.trace;
            let (t0, t1) = span(r);
            let eps = match &r.scenario.controller {
                ControllerSpec::Arscr(p) | ControllerSpec::Rscr(p) => p.epsilon_w,
                _ => f64::NAN,
            };
            let bound = tr.lyapunov_bound(eps);
            let varying = tr.lyapunov_bound_varying(&r.epsilon_eff_w);
            let lam = tr
                .lambda_per_s
                .iter()
                .copied()
                .filter(|l| l.is_finite() && *l > 0.0)
                .fold(f64::INFINITY, f64::min);
            let within = fraction_within(&tr.lyapunov, &bound);
            let tail_v = tr
                .lyapunov
                .iter()
                .rev()
                .take(tr.len() / 10 + 1)
                .fold(0.0, |m: f64, v| m.max(*v));
            if lam.is_finite() && eps.is_finite() && tail_v > 0.0 {
                let floor = eps / lam;
                notes.push(format!(
                    "{}: the bound settles at ε/λ = {} (ε = {eps} W, smallest λ = {lam:.3} 1/s); \
                     V's largest value over the last 10 % is {}, {:.1} decades lower: ε is the \
                     worst-case robust-term allowance of inequality (27), not the residual the \
                     run actually has.",
                    label,
                    crate::plot::sci(floor),
                    crate::plot::sci(tail_v),
                    (floor / tail_v).log10()
                ));
            }
            let mut p = Panel::new(
                format!(
                    "{}: V(t) ≤ bound (λ = {:.2} 1/s, ε = {} W) at {:.1} % of plotted points",
                    label,
                    lam,
                    eps,
                    100.0 * within
                ),
                "t (s)",
                "V (J, kg·m²; log)",
            )
            .log()
            .x_fixed(t0, t1)
            .with(Series::line("V(t)", c, pts(&tr.t_s, &tr.lyapunov)).with_width(2));
            if !bound.is_empty() {
                p = p.with(Series::dashed(
                    "Theorem 1 bound (nominal ε)",
                    BLACK,
                    pts(&tr.t_s, &bound),
                ));
            }
            if !varying.is_empty() {
                p = p.with(Series::dashed(
                    "bound with ε_eff(t)",
                    GREY,
                    pts(&tr.t_s, &varying),
                ));
            }
            p
        })
        .collect();
    if panels.is_empty() {
        return None;
    }
    let mut f = Figure::new(name, title, panels, 1, (1000, 330)).note(
        "V = ½z1ᵀMz1 + ½z2ᵀMz2 (Eq. 29) with z1 in m, z2 in m/s, M in kg: the z2 term is in J, \
         the z1 term in kg·m² (the paper mixes them); bound: e^(−λt)V(0) + (ε/λ)(1 − e^(−λt)).",
    );
    for n in notes {
        f = f.note(n);
    }
    Some(f)
}

/// The overlays of the runs on one reference (labelled `rf`): the errors compared (when there
/// are two runs or more), the forces (`forces_fig`: file stem and title, which `gantry paper`
/// numbers after the paper's figures), ARSCR's estimates and V(t) against the Theorem-1 bound.
/// `gantry paper` and `gantry compare` both build their overlays here.
pub fn reference_overlays(
    set: &[&RunResult],
    rf: &str,
    compare_title: &str,
    forces_fig: (&str, &str),
) -> Vec<Figure> {
    let l = slug(rf);
    let mut figs = Vec::new();
    if set.len() > 1 {
        figs.push(comparison(set, &format!("compare_{l}"), compare_title));
    }
    figs.push(forces(set, forces_fig.0, forces_fig.1));
    if let Some(a) = set.iter().find(|r| kind(r) == ControllerKind::Arscr) {
        if let Some(f) = estimates(
            a,
            &format!("estimates_{l}"),
            &format!("ARSCR parameter estimates on {rf} vs true bench values and bounds"),
        ) {
            figs.push(f);
        }
    }
    if let Some(f) = lyapunov(
        set,
        &format!("lyapunov_{l}"),
        &format!("V(t) against the Theorem-1 bound on {rf}"),
    ) {
        figs.push(f);
    }
    figs
}

/// The figures of a single `gantry run`.
pub fn for_single_run(r: &RunResult) -> Vec<Figure> {
    let n = slug(&r.scenario.name);
    let label = crate::report::controller_label(kind(r));
    let mut figs = vec![
        run_overview(
            r,
            &format!("{n}_overview"),
            &format!(
                "{} · {label} · {}",
                r.scenario.name, r.scenario.reference_label
            ),
        ),
        forces(
            &[r],
            &format!("{n}_forces"),
            &format!("Motor forces · {label} · {}", r.scenario.reference_label),
        ),
    ];
    if let Some(f) = estimates(
        r,
        &format!("{n}_estimates"),
        &format!("Parameter estimates of ξ · {label}"),
    ) {
        figs.push(f);
    }
    if let Some(f) = lyapunov(
        &[r],
        &format!("{n}_lyapunov"),
        &format!("Lyapunov function · {label}"),
    ) {
        figs.push(f);
    }
    figs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coinciding_curves_are_detected() {
        let a: Vec<(f64, f64)> = (0..100)
            .map(|i| (i as f64, (i as f64 * 0.1).sin()))
            .collect();
        let b: Vec<(f64, f64)> = a.iter().map(|p| (p.0, p.1 * 1.01)).collect();
        let c: Vec<(f64, f64)> = a.iter().map(|p| (p.0, p.1 * 0.5)).collect();
        assert!(coincide(&a, &b));
        assert!(!coincide(&a, &c));
        let (p, same) = add_distinct(
            Panel::new("t", "t", "y"),
            vec![
                ("PD".into(), BLACK, a),
                ("CCC".into(), GREY, b),
                ("RSCR".into(), GREY, c),
            ],
            2,
        );
        assert_eq!(same, vec![("CCC".to_string(), "PD".to_string())]);
        assert_eq!(p.series[1].dash, Dash::Dashed);
        assert!(p.series[1].label.contains("≈ PD"));
        assert_eq!(p.series[2].dash, Dash::Solid);
    }

    #[test]
    fn convergence_flag() {
        let t: Vec<f64> = (0..=1000).map(|i| i as f64 * 0.02).collect();
        // Settled, with a small ripple: converged.
        let settled: Vec<f64> = t
            .iter()
            .map(|s| 5.0 + 2.0 * (-s).exp() + 0.05 * (10.0 * s).sin())
            .collect();
        assert_eq!(not_converged(&settled, &t, 0.0, 10.0), None);
        let ramp: Vec<f64> = t.iter().map(|s| 1.0 + 0.2 * s).collect();
        assert!(not_converged(&ramp, &t, 0.0, 10.0)
            .unwrap()
            .starts_with("still drifting (+4.0 %"));
        let swing: Vec<f64> = t.iter().map(|s| 5.0 + 3.0 * (10.0 * s).sin()).collect();
        assert!(not_converged(&swing, &t, 0.0, 10.0)
            .unwrap()
            .starts_with("swings over"));
        let at_hi: Vec<f64> = t.iter().map(|s| (5.0 + s).min(10.0)).collect();
        assert_eq!(
            not_converged(&at_hi, &t, 0.0, 10.0).as_deref(),
            Some("ends at its upper bound")
        );
        assert_eq!(not_converged(&[], &[], 0.0, 1.0), None);
    }
}
