//! The fault campaign: every fault type × fault time × speed on S1 and S2, for every controller
//! wrapped in the skew [`Supervisor`], on the realistic bench; per case the peak true skew
//! after the fault, whether it stayed under the fault limit, the stop reason and the stop
//! distance. At each (law, fault, reference) the worst time is rerun without the supervisor
//! for comparison.

use gantry_core::control::{
    AnyController, Arscr, ArscrParams, Ccc, CccGains, Lqg, LqgParams, MasterSlave, Pd, PdGains,
};
use gantry_core::params::PlantParams;
use gantry_core::safety::{Supervisor, SupervisorParams};
use gantry_core::trajectory::{RampedSine, Trajectory};
use gantry_sim::{run_closed_loop, Fault, FaultKind, FaultList, SimConfig, SimError, SimLog};
use rayon::prelude::*;

/// The controllers of the campaign, by name.
pub const LAWS: [&str; 6] = ["PD", "CCC", "MS", "RSCR", "ARSCR", "LQG"];

/// A controller of [`LAWS`] with its default (bench) gains and the given force limits.
pub fn law(i: usize, lim: gantry_core::ForceLimits) -> Result<AnyController, String> {
    let e = |e: gantry_core::ParamError| e.to_string();
    Ok(match i {
        0 => Pd::new(PdGains::paper(), lim).map_err(e)?.into(),
        1 => Ccc::new(CccGains::paper(), lim).map_err(e)?.into(),
        2 => MasterSlave::new(PdGains::paper(), lim).map_err(e)?.into(),
        3 => Arscr::rscr(ArscrParams::bench(), lim).map_err(e)?.into(),
        4 => Arscr::new(ArscrParams::bench(), lim).map_err(e)?.into(),
        _ => Lqg::new(LqgParams::default(), lim).map_err(e)?.into(),
    })
}

/// The injected faults of the campaign (side 0 is motor 1).
pub fn campaign_faults() -> Vec<FaultKind> {
    vec![
        FaultKind::DriveLoss { side: 1 },
        FaultKind::ForceLimit {
            side: 1,
            fraction: 0.02,
        },
        FaultKind::EncoderFreeze { side: 0 },
        FaultKind::EncoderJump {
            side: 0,
            jump_m: 5e-4,
        },
        FaultKind::EncoderDrop {
            side: 0,
            fraction: 0.5,
        },
        FaultKind::PayloadLoss { mass_kg: 2.0 },
        FaultKind::Collision {
            side: 0,
            force_n: -2000.0,
            duration_s: 0.05,
        },
        FaultKind::Overrun { samples: 20 },
    ]
}

/// A reference of the campaign: name, trajectory and the fault times tried (s).
#[derive(Clone, Debug)]
pub struct Speed {
    /// Label, e.g. `"S1"` or `"S1×0.5"`.
    pub name: String,
    /// The reference.
    pub reference: Trajectory,
    /// Fault times, s: a quarter period apart, after the fade-in.
    pub times_s: Vec<f64>,
}

/// S1 and S2 at full and half amplitude, with four fault times each (a quarter period apart:
/// peak speed and peak acceleration in both directions).
pub fn campaign_speeds() -> Vec<Speed> {
    let mut v = Vec::new();
    for (name, base) in [("S1", RampedSine::S1), ("S2", RampedSine::S2)] {
        for scale in [1.0, 0.5] {
            let period = 1.0 / base.frequency_hz;
            let t0 = 2.0;
            v.push(Speed {
                name: if scale == 1.0 {
                    name.to_string()
                } else {
                    format!("{name}×{scale}")
                },
                reference: Trajectory::Sine(RampedSine {
                    amplitude_m: base.amplitude_m * scale,
                    ..base
                }),
                times_s: (0..4).map(|k| t0 + f64::from(k) * period / 4.0).collect(),
            });
        }
    }
    v
}

/// The realistic bench on the true plant (what `gantry paper` runs on).
pub fn base_config() -> SimConfig {
    SimConfig {
        plant: PlantParams::paper_true_bench(),
        ..SimConfig::realistic()
    }
}

/// One case's outcome.
#[derive(Clone, Debug)]
pub struct CaseResult {
    /// Index into [`LAWS`].
    pub law: usize,
    /// The fault.
    pub fault: FaultKind,
    /// Speed label.
    pub speed: String,
    /// Fault time, s.
    pub t_fault_s: f64,
    /// Supervisor on?
    pub supervised: bool,
    /// Largest true `|x1 − x2|` from the fault to the end of the run, m.
    pub peak_skew_m: f64,
    /// Stop reason and time, s, if the supervisor stopped.
    pub stop: Option<(&'static str, f64)>,
    /// Distance the beam midpoint travelled after the trip, m (`NaN` without a stop).
    pub stop_distance_m: f64,
    /// The divergence message if the run was cut short.
    pub diverged: Option<String>,
}

/// Runs one case: the run lasts until `post_s` after the fault.
pub fn run_case(
    base: &SimConfig,
    law_i: usize,
    speed: &Speed,
    fault: FaultKind,
    t_fault_s: f64,
    sup: Option<SupervisorParams>,
    post_s: f64,
) -> Result<CaseResult, String> {
    run_case_log(base, law_i, speed, fault, t_fault_s, sup, post_s).map(|r| r.0)
}

/// [`run_case`] with the run's log.
pub fn run_case_log(
    base: &SimConfig,
    law_i: usize,
    speed: &Speed,
    fault: FaultKind,
    t_fault_s: f64,
    sup: Option<SupervisorParams>,
    post_s: f64,
) -> Result<(CaseResult, SimLog), String> {
    let mut cfg = *base;
    cfg.reference = speed.reference;
    cfg.duration_s = t_fault_s + post_s;
    cfg.faults = FaultList::from_slice(&[Fault {
        t_s: t_fault_s,
        kind: fault,
    }])
    .map_err(|e| e.to_string())?;
    let inner = law(law_i, cfg.limits)?;
    let (res, stop) = match sup {
        Some(p) => {
            let mut s = Supervisor::new(inner, p).map_err(|e| e.to_string())?;
            let r = run_closed_loop(&cfg, &mut s);
            let ev = s.stop_event().map(|e| (e.reason.as_str(), e.t_s));
            (r, ev)
        }
        None => {
            let mut c = inner;
            (run_closed_loop(&cfg, &mut c), None)
        }
    };
    let (log, diverged): (SimLog, Option<String>) = match res {
        Ok(l) => (l, None),
        Err(SimError::Diverged(d)) => {
            let msg = format!("{} = {:.3e} at t = {:.4} s", d.signal, d.value, d.t_s);
            (d.log, Some(msg))
        }
        Err(e) => return Err(e.to_string()),
    };
    let after = log.samples.iter().filter(|s| s.t >= t_fault_s);
    let peak = after.map(|s| s.e_s.abs()).fold(0.0, f64::max);
    let stop_distance_m = match stop {
        Some((_, t_trip)) => {
            let x0 = log
                .samples
                .iter()
                .find(|s| s.t >= t_trip)
                .map_or(f64::NAN, |s| s.x);
            log.samples
                .iter()
                .filter(|s| s.t >= t_trip)
                .map(|s| (s.x - x0).abs())
                .fold(0.0, f64::max)
        }
        None => f64::NAN,
    };
    Ok((
        CaseResult {
            law: law_i,
            fault,
            speed: speed.name.clone(),
            t_fault_s,
            supervised: sup.is_some(),
            peak_skew_m: if diverged.is_some() {
                peak.max(base.sanity.max_abs_skew_m)
            } else {
                peak
            },
            stop,
            stop_distance_m,
            diverged,
        },
        log,
    ))
}

/// The campaign's result: every supervised case, and the unsupervised rerun of each worst case.
#[derive(Clone, Debug)]
pub struct Campaign {
    /// Supervisor settings used.
    pub params: SupervisorParams,
    /// Every supervised case.
    pub cases: Vec<CaseResult>,
    /// Per (law, fault, speed): the worst supervised case and the same case unsupervised.
    pub worst: Vec<(CaseResult, CaseResult)>,
}

/// Runs the campaign over `speeds` (all of [`LAWS`] and [`campaign_faults`]); `post_s` is the
/// run length after the fault, s. `progress` is called after each case.
pub fn run_campaign(
    speeds: &[Speed],
    params: SupervisorParams,
    post_s: f64,
    progress: &(dyn Fn() + Sync),
) -> Result<Campaign, String> {
    let base = base_config();
    let faults = campaign_faults();
    let mut jobs = Vec::new();
    for (si, sp) in speeds.iter().enumerate() {
        for (fi, _) in faults.iter().enumerate() {
            for l in 0..LAWS.len() {
                for &t in &sp.times_s {
                    jobs.push((si, fi, l, t));
                }
            }
        }
    }
    let cases: Vec<CaseResult> = jobs
        .par_iter()
        .map(|&(si, fi, l, t)| {
            let r = run_case(&base, l, &speeds[si], faults[fi], t, Some(params), post_s);
            progress();
            r
        })
        .collect::<Result<_, _>>()?;
    let mut groups: Vec<&CaseResult> = Vec::new();
    for c in &cases {
        match groups
            .iter_mut()
            .find(|g| g.law == c.law && g.fault == c.fault && g.speed == c.speed)
        {
            Some(g) if c.peak_skew_m > g.peak_skew_m => *g = c,
            Some(_) => {}
            None => groups.push(c),
        }
    }
    let worst: Vec<(CaseResult, CaseResult)> = groups
        .par_iter()
        .map(|w| {
            let sp = speeds
                .iter()
                .find(|s| s.name == w.speed)
                .expect("speed of a case");
            let free = run_case(&base, w.law, sp, w.fault, w.t_fault_s, None, post_s);
            progress();
            free.map(|f| ((*w).clone(), f))
        })
        .collect::<Result<_, _>>()?;
    Ok(Campaign {
        params,
        cases,
        worst,
    })
}

fn um(v: f64) -> String {
    if v.is_finite() {
        format!("{:.1}", v * 1e6)
    } else {
        "–".to_string()
    }
}

impl Campaign {
    /// The worst-case table in Markdown: per fault and speed, each law's peak skew with and
    /// without the supervisor, whether the fault limit held, the stop reason and distance.
    pub fn table_md(&self) -> String {
        let lim = self.params.limits.fault_skew_m;
        let mut s = format!(
            "Fault limit {} µm, warning limit {} µm (stop on the warning).\n\n\
             | fault | speed | law | worst t (s) | peak skew, supervised (µm) | held | stop reason | stop distance (mm) | peak skew, unsupervised (µm) |\n\
             |---|---|---|---|---|---|---|---|---|\n",
            um(lim),
            um(self.params.limits.warn_skew_m)
        );
        for (w, f) in &self.worst {
            let held = w.peak_skew_m < lim && w.diverged.is_none();
            let over = if held {
                "yes".to_string()
            } else {
                format!("**no** (+{} µm)", um(w.peak_skew_m - lim))
            };
            let div = |c: &CaseResult| match &c.diverged {
                Some(d) => format!(" (diverged: {d})"),
                None => String::new(),
            };
            s += &format!(
                "| {} | {} | {} | {:.3} | {}{} | {} | {} | {} | {}{} |\n",
                w.fault.name(),
                w.speed,
                LAWS[w.law],
                w.t_fault_s,
                um(w.peak_skew_m),
                div(w),
                over,
                w.stop.map_or("none", |s| s.0),
                if w.stop_distance_m.is_finite() {
                    format!("{:.1}", w.stop_distance_m * 1e3)
                } else {
                    "–".to_string()
                },
                um(f.peak_skew_m),
                div(f),
            );
        }
        s
    }

    /// How many worst cases broke the fault limit, of how many.
    pub fn broken(&self) -> (usize, usize) {
        let lim = self.params.limits.fault_skew_m;
        let n = self
            .worst
            .iter()
            .filter(|(w, _)| !(w.peak_skew_m < lim && w.diverged.is_none()))
            .count();
        (n, self.worst.len())
    }
}

/// Every case as CSV.
pub fn cases_csv(c: &Campaign) -> String {
    let mut s = String::from(
        "law,fault,speed,t_fault_s,supervised,peak_skew_m,held,stop_reason,stop_t_s,stop_distance_m,diverged\n",
    );
    let lim = c.params.limits.fault_skew_m;
    let rows = c.cases.iter().chain(c.worst.iter().map(|w| &w.1));
    for r in rows {
        s += &format!(
            "{},{},{},{},{},{:e},{},{},{},{:e},\"{}\"\n",
            LAWS[r.law],
            r.fault.name(),
            r.speed,
            r.t_fault_s,
            r.supervised,
            r.peak_skew_m,
            r.peak_skew_m < lim && r.diverged.is_none(),
            r.stop.map_or("", |s| s.0),
            r.stop.map_or(f64::NAN, |s| s.1),
            r.stop_distance_m,
            r.diverged.clone().unwrap_or_default()
        );
    }
    s
}

/// Figures of one case: the true and measured skew against the limits, and the stop (position,
/// velocity and forces against the force limits).
pub fn case_figures(
    r: &CaseResult,
    log: &SimLog,
    p: &SupervisorParams,
    peak_n: f64,
    name: &str,
) -> Vec<crate::plot::Figure> {
    use crate::plot::{Figure, Panel, Series};
    use plotters::style::RGBColor;
    let blue = RGBColor(31, 119, 180);
    let orange = RGBColor(255, 127, 14);
    let red = RGBColor(214, 39, 40);
    let grey = RGBColor(120, 120, 120);
    let s = &log.samples;
    let t0 = (r.t_fault_s - 0.1).max(0.0);
    let t1 = s.last().map_or(t0 + 1.0, |x| x.t);
    let w: Vec<&gantry_sim::Sample> = s.iter().filter(|x| x.t >= t0).collect();
    let pts =
        |f: &dyn Fn(&gantry_sim::Sample) -> f64| w.iter().map(|x| (x.t, f(x))).collect::<Vec<_>>();
    let l = &p.limits;
    let title = format!(
        "{} on {}, {} at t = {:.3} s",
        LAWS[r.law],
        r.speed,
        r.fault.name(),
        r.t_fault_s
    );
    let mut skew = Panel::new(
        "Skew x1 − x2 against the monitor's limits",
        "t (s)",
        "x1 − x2",
    )
    .length()
    .x_fixed(t0, t1)
    .with(Series::line("true skew", blue, pts(&|x| x.e_s)).with_width(2))
    .with(Series::line(
        "measured skew",
        orange,
        pts(&|x| x.x1_meas - x.x2_meas),
    ))
    .with(Series::hline(
        "warning (stop)",
        grey,
        l.warn_skew_m,
        (t0, t1),
    ))
    .with(Series::hline("", grey, -l.warn_skew_m, (t0, t1)))
    .with(Series::hline("fault limit", red, l.fault_skew_m, (t0, t1)))
    .with(Series::hline("", red, -l.fault_skew_m, (t0, t1)))
    .mark(r.t_fault_s, "fault");
    if let Some((reason, t)) = r.stop {
        skew = skew.mark(t, format!("stop: {reason}"));
    }
    let mut pos = Panel::new("Beam position and reference", "t (s)", "x")
        .length()
        .x_fixed(t0, t1)
        .with(Series::line("x (midpoint)", blue, pts(&|x| x.x)).with_width(2))
        .with(Series::dashed(
            "x_d (caller's reference)",
            grey,
            pts(&|x| x.x_ref),
        ))
        .mark(r.t_fault_s, "fault");
    let mut vel = Panel::new("Carriage velocities", "t (s)", "velocity (m/s)")
        .x_fixed(t0, t1)
        .with(Series::line("v1", blue, pts(&|x| x.v1)))
        .with(Series::line("v2", orange, pts(&|x| x.v2)))
        .mark(r.t_fault_s, "fault");
    let mut force = Panel::new("Forces at the carriages", "t (s)", "force (N)")
        .x_fixed(t0, t1)
        .with(Series::line("u1", blue, pts(&|x| x.u1)))
        .with(Series::line("u2", orange, pts(&|x| x.u2)))
        .with(Series::hline("±peak", red, peak_n, (t0, t1)))
        .with(Series::hline("", red, -peak_n, (t0, t1)))
        .mark(r.t_fault_s, "fault");
    if let Some((_, t)) = r.stop {
        pos = pos.mark(t, "stop");
        vel = vel.mark(t, "stop");
        force = force.mark(t, "stop");
    }
    let note =
        format!(
        "Peak true skew after the fault {:.1} µm (fault limit {:.0} µm); stop distance {:.1} mm{}.",
        r.peak_skew_m * 1e6,
        l.fault_skew_m * 1e6,
        r.stop_distance_m * 1e3,
        r.diverged.as_ref().map_or(String::new(), |d| format!("; diverged: {d}"))
    );
    vec![
        Figure {
            name: format!("{name}_skew"),
            title: format!("Skew vs limits — {title}"),
            panels: vec![skew],
            columns: 1,
            panel_px: (900, 380),
            notes: vec![note.clone()],
        },
        Figure {
            name: format!("{name}_stop"),
            title: format!("Controlled stop — {title}"),
            panels: vec![pos, vel, force],
            columns: 1,
            panel_px: (900, 300),
            notes: vec![note],
        },
    ]
}

/// `gantry faults`: runs the campaign and writes `table.md`, `cases.csv` and figures of the
/// worst drive-loss cases into the output folder (default `out/faults`).
pub fn faults_cmd(
    out: Option<&std::path::Path>,
    force: bool,
    quick: bool,
    quiet: bool,
) -> Result<(), crate::diag::CliError> {
    use crate::outdir::{OutOptions, Owner, StagedDir};
    if let Some(o) = out {
        crate::outdir::check_out_path(o)?;
    }
    let default_location = out.is_none();
    let out = out.map_or_else(
        || std::path::PathBuf::from("out/faults"),
        |p| p.to_path_buf(),
    );
    let dir = StagedDir::prepare(
        &out,
        Owner {
            command: std::env::args().collect::<Vec<_>>().join(" "),
            source: "built-in:fault-campaign".to_string(),
        },
        OutOptions {
            force,
            default_location,
        },
    )?;
    let mut speeds = campaign_speeds();
    if quick {
        speeds.retain(|s| !s.name.contains('×'));
        for s in &mut speeds {
            s.times_s.truncate(2);
        }
    }
    let params = SupervisorParams::default();
    let n_cases: usize = speeds.iter().map(|s| s.times_s.len()).sum::<usize>()
        * campaign_faults().len()
        * LAWS.len();
    let n_worst = speeds.len() * campaign_faults().len() * LAWS.len();
    let pb = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new((n_cases + n_worst) as u64)
    };
    let t0 = std::time::Instant::now();
    let c = run_campaign(&speeds, params, POST_S, &|| pb.inc(1))
        .map_err(crate::diag::CliError::RunFailed)?;
    pb.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let (broken, total) = c.broken();
    let table = format!(
        "{}\n{broken} of {total} worst cases break the fault limit ({} cases in {wall:.0} s).\n",
        c.table_md(),
        c.cases.len() + c.worst.len()
    );
    dir.write("table.md", &table)?;
    dir.write("cases.csv", cases_csv(&c))?;
    // Figures: the worst drive-loss case of each law on S1.
    let base = base_config();
    for (w, _) in c
        .worst
        .iter()
        .filter(|(w, _)| matches!(w.fault, FaultKind::DriveLoss { .. }) && w.speed == "S1")
    {
        let sp = speeds.iter().find(|s| s.name == w.speed).expect("speed");
        let (r, log) = run_case_log(&base, w.law, sp, w.fault, w.t_fault_s, Some(params), POST_S)
            .map_err(crate::diag::CliError::RunFailed)?;
        let name = format!("drive_loss_s1_{}", LAWS[w.law].to_lowercase());
        for f in case_figures(&r, &log, &params, base.limits.peak_n[0], &name) {
            let svg = f.to_svg()?;
            dir.write(format!("figures/{}.svg", f.name), &svg)?;
            dir.with_file(format!("figures/{}.png", f.name), |p| f.write_png(p))?;
        }
    }
    let final_dir = dir.commit()?;
    crate::say::say(&format!("{table}Outputs in {}", final_dir.display()))
}

/// Run length after the fault, s.
pub const POST_S: f64 = 1.0;
