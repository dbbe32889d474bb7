//! The figures of a run or of the paper experiment, built as [`Figure`] descriptions.
//!
//! Units: time in s, positions in mm, errors in µm, forces in N. Each controller keeps its
//! colour in every figure ([`controller_color`]).

use gantry_core::params::{XI_NAMES, XI_UNITS};
use plotters::style::RGBColor;

use crate::plot::{decimate_minmax, envelope, scaled, Figure, Panel, Series};
use crate::run::RunResult;
use crate::scenario::{ControllerKind, ControllerSpec};
use crate::trace::fraction_within;

/// Points per series after decimation (min and max per bucket: twice this many buckets' worth).
const BUCKETS: usize = 900;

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

/// A lighter shade (for the second motor's force).
fn lighter(c: RGBColor) -> RGBColor {
    let mix = |v: u8| ((u16::from(v) + 2 * 255) / 3) as u8;
    RGBColor(mix(c.0), mix(c.1), mix(c.2))
}

const BLACK: RGBColor = RGBColor(0, 0, 0);
const GREY: RGBColor = RGBColor(130, 130, 130);

fn pts(t: &[f64], y: &[f64], k: f64) -> Vec<(f64, f64)> {
    decimate_minmax(t, &scaled(y, k), BUCKETS)
}

fn kind(r: &RunResult) -> ControllerKind {
    r.scenario.controller.kind()
}

fn slug(s: &str) -> String {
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

/// `x` with `x_d`, `e_s` and `e_x` of one run (the paper's Figs. 5–11).
pub fn run_overview(r: &RunResult, name: &str, title: &str) -> Figure {
    let tr = &r.trace;
    let c = controller_color(kind(r));
    let label = kind(r).label();
    let mut x_panel = Panel::new("position", "t (s)", "x (mm)")
        .with(Series::dashed(
            "x_d reference",
            BLACK,
            pts(&tr.t_s, &tr.x_ref_m, 1e3),
        ))
        .with(Series::line(format!("x ({label})"), c, pts(&tr.t_s, &tr.x_m, 1e3)).with_width(2));
    if kind(r) == ControllerKind::OpenLoop {
        x_panel = Panel::new("motor positions", "t (s)", "position (mm)")
            .with(Series::line("x1", c, pts(&tr.t_s, &tr.x1_m, 1e3)).with_width(2))
            .with(Series::line("x2", lighter(c), pts(&tr.t_s, &tr.x2_m, 1e3)).with_width(2));
    }
    Figure {
        name: name.to_string(),
        title: title.to_string(),
        panels: vec![
            x_panel,
            Panel::new("synchronous error e_s = x1 − x2", "t (s)", "e_s (µm)").with(Series::line(
                label,
                c,
                pts(&tr.t_s, &tr.e_s_m, 1e6),
            )),
            Panel::new(
                "tracking error e_x = (x1 + x2)/2 − x_d",
                "t (s)",
                "e_x (µm)",
            )
            .with(Series::line(label, c, pts(&tr.t_s, &tr.e_x_m, 1e6))),
        ],
        columns: 1,
        panel_px: (1000, 300),
    }
}

/// The reference trajectories of the runs (the paper's Fig. 4), one series per distinct label.
pub fn references(runs: &[&RunResult], name: &str) -> Figure {
    let mut p = Panel::new("reference inputs", "t (s)", "x_d (mm)");
    let colors = [BLACK, RGBColor(0, 114, 178), GREY, RGBColor(204, 121, 167)];
    let mut seen: Vec<&str> = Vec::new();
    for r in runs {
        let l = r.scenario.reference_label.as_str();
        if seen.contains(&l) {
            continue;
        }
        let col = colors[seen.len() % colors.len()];
        seen.push(l);
        p = p.with(Series::line(l, col, pts(&r.trace.t_s, &r.trace.x_ref_m, 1e3)).with_width(2));
    }
    Figure {
        name: name.to_string(),
        title: "Reference inputs (cf. paper Fig. 4)".into(),
        panels: vec![p],
        columns: 1,
        panel_px: (1000, 380),
    }
}

/// Forces `u1`, `u2` of each run, one panel per run (the paper's Figs. 12–13).
pub fn forces(runs: &[&RunResult], name: &str, title: &str) -> Figure {
    let panels = runs
        .iter()
        .map(|r| {
            let c = controller_color(kind(r));
            let tr = &r.trace;
            Panel::new(kind(r).label(), "t (s)", "force (N)")
                .with(Series::line("u1", c, pts(&tr.t_s, &tr.u1_n, 1.0)))
                .with(Series::line("u2", lighter(c), pts(&tr.t_s, &tr.u2_n, 1.0)))
        })
        .collect::<Vec<_>>();
    let columns = if panels.len() > 1 { 2 } else { 1 };
    Figure {
        name: name.to_string(),
        title: title.to_string(),
        panels,
        columns,
        panel_px: if columns == 2 {
            (700, 320)
        } else {
            (1000, 360)
        },
    }
}

/// Overlay of the controllers on one reference: error envelopes (log scale) over the whole run
/// and the raw errors over the last two seconds.
pub fn comparison(runs: &[&RunResult], name: &str, title: &str) -> Figure {
    let mut env_s = Panel::new(
        "|e_s| envelope (max per 0.25 s)",
        "t (s)",
        "|e_s| (µm, log)",
    )
    .log();
    let mut env_x = Panel::new(
        "|e_x| envelope (max per 0.25 s)",
        "t (s)",
        "|e_x| (µm, log)",
    )
    .log();
    let mut tail_s = Panel::new("e_s, last 2 s", "t (s)", "e_s (µm)");
    let mut tail_x = Panel::new("e_x, last 2 s", "t (s)", "e_x (µm)");
    for r in runs {
        let tr = &r.trace;
        let c = controller_color(kind(r));
        let l = kind(r).label();
        let w = (0.25 / r.scenario.sim.ts_s).round().max(1.0) as usize;
        env_s = env_s
            .with(Series::line(l, c, envelope(&tr.t_s, &scaled(&tr.e_s_m, 1e6), w)).with_width(2));
        env_x = env_x
            .with(Series::line(l, c, envelope(&tr.t_s, &scaled(&tr.e_x_m, 1e6), w)).with_width(2));
        let t_end = tr.t_s.last().copied().unwrap_or(0.0);
        let i0 = tr.t_s.partition_point(|&t| t < t_end - 2.0);
        tail_s = tail_s.with(Series::line(l, c, pts(&tr.t_s[i0..], &tr.e_s_m[i0..], 1e6)));
        tail_x = tail_x.with(Series::line(l, c, pts(&tr.t_s[i0..], &tr.e_x_m[i0..], 1e6)));
    }
    Figure {
        name: name.to_string(),
        title: title.to_string(),
        panels: vec![env_s, env_x, tail_s, tail_x],
        columns: 2,
        panel_px: (700, 340),
    }
}

/// Parameter estimates `ξ̂(t)` against the plant's true values and the bounds `[ξmin, ξmax]`.
/// `None` when the run has no estimate.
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
    let (t0, t1) = (
        tr.t_s.first().copied().unwrap_or(0.0),
        tr.t_s.last().copied().unwrap_or(1.0),
    );
    let panels = (0..9)
        .map(|j| {
            let y: Vec<f64> = tr.xi_hat.iter().map(|x| x[j]).collect();
            Panel::new(
                format!("{} ({})", XI_NAMES[j], XI_UNITS[j]),
                "t (s)",
                XI_UNITS[j],
            )
            .with(Series::line("estimate", c, pts(&tr.t_s, &y, 1.0)).with_width(2))
            .with(Series::dashed(
                "true",
                BLACK,
                vec![(t0, truth[j]), (t1, truth[j])],
            ))
            .with(Series::dashed("bounds", GREY, vec![(t0, lo[j]), (t1, lo[j])]).with_width(1))
            .with(Series::dashed("", GREY, vec![(t0, hi[j]), (t1, hi[j])]).with_width(1))
        })
        .collect();
    Some(Figure {
        name: name.to_string(),
        title: title.to_string(),
        panels,
        columns: 3,
        panel_px: (480, 280),
    })
}

/// `V(t)` of each run that reports it, against Theorem 1's bound
/// `V(0)·e^(−λt) + (ε/λ)(1 − e^(−λt))` with the controller's nominal `ε` and the run's smallest
/// `λ`, and against the sample-wise bound with the controller's effective `ε(t)` (its robust
/// gain is capped in discrete time, see `gantry_core::control::arscr`). `None` when no run has `V`.
pub fn lyapunov(runs: &[&RunResult], name: &str, title: &str) -> Option<Figure> {
    let panels: Vec<Panel> = runs
        .iter()
        .filter(|r| !r.trace.lyapunov.is_empty())
        .map(|r| {
            let tr = &r.trace;
            let c = controller_color(kind(r));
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
            let mut p = Panel::new(
                format!(
                    "{}: V(t) ≤ bound (λ = {:.2} 1/s, ε = {} W) at {:.1} % of samples",
                    kind(r).label(),
                    lam,
                    eps,
                    100.0 * within
                ),
                "t (s)",
                "V (SI: z1 in m, z2 in m/s; log)",
            )
            .log()
            .with(Series::line("V(t)", c, pts(&tr.t_s, &tr.lyapunov, 1.0)));
            if !bound.is_empty() {
                p = p.with(Series::dashed(
                    "Theorem 1: e^(−λt)V(0) + (ε/λ)(1 − e^(−λt))",
                    BLACK,
                    pts(&tr.t_s, &bound, 1.0),
                ));
            }
            if !varying.is_empty() {
                p = p.with(Series::dashed(
                    "same with ε_eff(t) of the capped robust gain",
                    GREY,
                    pts(&tr.t_s, &varying, 1.0),
                ));
            }
            p
        })
        .collect();
    if panels.is_empty() {
        return None;
    }
    Some(Figure {
        name: name.to_string(),
        title: title.to_string(),
        panels,
        columns: 1,
        panel_px: (1000, 330),
    })
}

/// The figures of a single `gantry run`.
pub fn for_single_run(r: &RunResult) -> Vec<Figure> {
    let n = slug(&r.scenario.name);
    let label = kind(r).label();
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
