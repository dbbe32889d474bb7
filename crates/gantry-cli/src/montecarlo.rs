//! `gantry paper --monte-carlo N`: the robust verdict. The paper's comparison (the six tuned
//! laws on S1 and S2) repeated over N draws of the plant from documented ranges
//! (`docs/ASSUMPTIONS.md`), paired (draw k is the same plant for every law). It is a
//! `gantry-campaign` sweep: the composed base scenarios and the sweep file are written into the
//! output folder (so `gantry sweep` re-runs it), runs keep their metrics only (no logs), and
//! the summary — median and 5–95 % range of the steady-state e_s and e_x RMS per controller,
//! and the fraction of draws in which each of the paper's claims holds — is computed from the
//! table.

use std::fmt::Write as _;
use std::path::PathBuf;

use gantry_campaign::exec::{self, RunOptions as CampaignRun};
use gantry_campaign::{CampaignError, Engine, Outcome, Problem, ScenarioText, Status, Sweep};
use gantry_core::params::PlantParams;

use crate::app::{self, RunOptions};
use crate::bench::Bench;
use crate::diag::CliError;
use crate::figures::controller_color;
use crate::html::Section;
use crate::paper::{self, PaperArgs, REFERENCES};
use crate::plot::{Figure, Panel, Series};
use crate::report::{self, esc, ReportInput, TERMINAL_COLUMNS};
use crate::run::{preflight, run_for_metrics};
use crate::say::{complain, say};
use crate::scenario::ControllerKind;
use crate::tuned::{Tuned, LAWS};

/// Most draws `--monte-carlo` accepts (each draw is twelve runs).
pub const MAX_DRAWS: u64 = 100_000;
/// Default `--seed`.
pub const DEFAULT_SEED: u64 = 2026;
/// Default output folder of the campaign.
pub const DEFAULT_MC_OUT: &str = "out/paper-mc";

/// The drawn fields and their distributions on every bench, as sweep-file entries: masses
/// (log-normal around the true bench, σ = 0.1), friction (uniform ±33 % viscous, ±33 %
/// Coulomb), torsional stiffness (normal, 10 %), the end-effector's position along the beam.
pub const PLANT_FIELDS: [(&str, &str); 10] = [
    (
        "plant.m1_kg",
        "{ dist = \"log_normal\", median = 32.0, sigma = 0.1 }",
    ),
    (
        "plant.m2_kg",
        "{ dist = \"log_normal\", median = 28.0, sigma = 0.1 }",
    ),
    (
        "plant.mb_kg",
        "{ dist = \"log_normal\", median = 4.46, sigma = 0.1 }",
    ),
    (
        "plant.mh_kg",
        "{ dist = \"uniform\", low = 1.5, high = 3.0 }",
    ),
    (
        "plant.viscous_n_s_per_m[0]",
        "{ dist = \"uniform\", low = 60.0, high = 120.0 }",
    ),
    (
        "plant.viscous_n_s_per_m[1]",
        "{ dist = \"uniform\", low = 57.0, high = 113.0 }",
    ),
    (
        "plant.coulomb_n[0]",
        "{ dist = \"uniform\", low = 120.0, high = 240.0 }",
    ),
    (
        "plant.coulomb_n[1]",
        "{ dist = \"uniform\", low = 73.0, high = 147.0 }",
    ),
    (
        "plant.kr_nm_per_rad",
        "{ dist = \"normal\", mean = 9500.0, std = 950.0 }",
    ),
    (
        "end_effector.position_m",
        "{ dist = \"uniform\", low = -0.3, high = 0.3 }",
    ),
];

/// The fields drawn on the realistic bench only: the payload added at 12 s, the current loop's
/// bandwidth (its lag; the one-sample computation delay itself is a switch and stays on) and
/// the encoder noise.
pub const REALISTIC_FIELDS: [(&str, &str); 3] = [
    (
        "truth.disturbances.payload.delta_kg",
        "{ dist = \"uniform\", low = 0.0, high = 1.0 }",
    ),
    (
        "truth.drive.current_bandwidth_hz",
        "{ dist = \"uniform\", low = 600.0, high = 1500.0 }",
    ),
    (
        "sensors.noise_std_m",
        "{ dist = \"uniform\", low = 0.05e-6, high = 0.2e-6 }",
    ),
];

/// Metric columns of the campaign table (SI units in the names); `limit_cycle` is 1 when the
/// run's status is a limit cycle, else 0.
pub const METRICS: [&str; 9] = [
    "ss_e_s_rms_m",
    "ss_e_x_rms_m",
    "e_s_max_m",
    "e_x_max_m",
    "ss_tool_rms_m",
    "peak_force_n",
    "at_limit_fraction",
    "chatter_rms_n",
    "limit_cycle",
];

/// Loads a campaign run's scenario and runs it, keeping its metrics only (the log and trace
/// are dropped before the next run starts, so memory does not grow with the number of draws).
#[derive(Clone, Copy, Debug, Default)]
pub struct PaperEngine;

fn problem(message: String) -> Problem {
    Problem {
        field: None,
        message,
        span: None,
    }
}

use crate::campaign::load;

impl Engine for PaperEngine {
    fn metric_columns(&self) -> Vec<String> {
        METRICS.iter().map(|s| s.to_string()).collect()
    }

    fn check(&self, t: &ScenarioText<'_>) -> Result<(), Problem> {
        preflight(&load(t)?).map_err(problem)
    }

    fn run(&self, t: &ScenarioText<'_>) -> Result<Outcome, Problem> {
        let sc = load(t)?;
        let r = run_for_metrics(&sc).map_err(problem)?;
        let m = &r.metrics;
        let st = |f: &dyn Fn(&gantry_sim::Metrics) -> f64| m.steady.map_or(f64::NAN, |s| f(&s));
        let wh = |f: &dyn Fn(&gantry_sim::Metrics) -> f64| m.whole.map_or(f64::NAN, |s| f(&s));
        let limit_cycle = m.whole.is_some_and(|w| {
            r.divergence.is_none() && w.status(false, &sc.sim.limits).label() == "limit cycle"
        });
        Ok(Outcome {
            status: if r.divergence.is_some() {
                Status::Diverged
            } else {
                Status::Ok
            },
            diverged_at_s: r.diverged_at_s,
            metrics: vec![
                m.es_steady().rms,
                m.ex_steady().rms,
                m.es_whole().max_abs,
                m.ex_whole().max_abs,
                st(&|s| s.e_tool.rms),
                m.peak_force_n(),
                wh(&|s| s.u[0].at_limit_fraction.max(s.u[1].at_limit_fraction)),
                wh(&|s| s.u[0].chatter_rms.max(s.u[1].chatter_rms)),
                f64::from(u8::from(limit_cycle)),
            ],
        })
    }
}

/// `--monte-carlo N` must be in `1..=MAX_DRAWS` (exit code 2, named as the option).
pub fn check_draws(n: u64) -> Result<(), CliError> {
    if n == 0 || n > MAX_DRAWS {
        return Err(CliError::BadOption(format!(
            "--monte-carlo {n}: the number of plant draws must be in 1..={MAX_DRAWS} (each draw \
             is {} runs)",
            LAWS.len() * REFERENCES.len()
        )));
    }
    Ok(())
}

/// A base scenario of the campaign: the composed paper scenario with the friction arrays
/// written out (so the sweep can draw their elements).
fn base_text(rf: &str, t: &Tuned, bench: Bench) -> String {
    let name = format!("mc-{rf}-{}", t.law);
    let text = paper::compose(
        rf,
        &name,
        &format!(
            "{} on {}, tuned gains from {}; the Monte Carlo base of gantry paper.",
            report::controller_label(kind_of(t.law)),
            rf.to_uppercase(),
            t.file
        ),
        &t.controller,
        bench,
    );
    let mut doc: toml::Table = toml::from_str(&text).unwrap_or_default();
    let p = PlantParams::paper_true_bench();
    let arr = |v: [f64; 2]| toml::Value::Array(v.iter().map(|x| toml::Value::Float(*x)).collect());
    if let Some(toml::Value::Table(plant)) = doc.get_mut("plant") {
        plant.insert("viscous_n_s_per_m".into(), arr(p.viscous_n_s_per_m));
        plant.insert("coulomb_n".into(), arr(p.coulomb_n));
    }
    format!(
        "# {name}: written by `gantry paper --monte-carlo` ({} bench).\n{}",
        bench.label(),
        toml::to_string(&doc).unwrap_or_default()
    )
}

fn kind_of(law: &str) -> ControllerKind {
    match law {
        "pd" => ControllerKind::Pd,
        "ccc" => ControllerKind::Ccc,
        "master_slave" => ControllerKind::MasterSlave,
        "rscr" => ControllerKind::Rscr,
        "arscr" => ControllerKind::Arscr,
        _ => ControllerKind::Lqg,
    }
}

/// The sweep file of the campaign: the twelve bases (S1 then S2, laws in [`LAWS`] order) and
/// the drawn fields of `bench`.
pub fn sweep_text(bench: Bench, draws: u64, seed: u64, duration_s: Option<f64>) -> String {
    let mut s = String::from(
        "# The robust verdict of `gantry paper --monte-carlo`: the six tuned laws on S1 and S2\n\
         # over sampled plants (ranges: docs/ASSUMPTIONS.md). Re-run with `gantry sweep` on this\n\
         # file (it keeps the metrics of gantry sweep, not those of monte_carlo.csv).\n",
    );
    let _ = writeln!(s, "name = \"paper-monte-carlo-{}\"", bench.label());
    let bases: Vec<String> = REFERENCES
        .iter()
        .flat_map(|rf| {
            LAWS.iter()
                .map(move |l| format!("\"scenarios/mc-{rf}-{l}.toml\""))
        })
        .collect();
    let _ = writeln!(s, "base = [{}]", bases.join(", "));
    if let Some(d) = duration_s {
        let _ = writeln!(s, "duration_s = {d:?}");
    }
    let _ = writeln!(
        s,
        "\n[monte_carlo]\ndraws = {draws}\nseed = {seed}\n\n[monte_carlo.fields]"
    );
    let extra: &[(&str, &str)] = if bench == Bench::Realistic {
        &REALISTIC_FIELDS
    } else {
        &[]
    };
    for (f, d) in PLANT_FIELDS.iter().chain(extra) {
        let _ = writeln!(s, "\"{f}\" = {d}");
    }
    s
}

/// Steady-state RMS errors of one law on one reference over the draws, m (`+∞` for a run
/// that diverged or failed, so it counts as worst).
#[derive(Clone, Debug, Default)]
pub struct LawDraws {
    /// `e_s` RMS per draw, m.
    pub es: Vec<f64>,
    /// `e_x` RMS per draw, m.
    pub ex: Vec<f64>,
    /// Runs that diverged or failed.
    pub diverged: usize,
    /// Runs that ended in a limit cycle.
    pub limit_cycles: usize,
}

/// Quantile `q` in `[0, 1]` of `v` (linear interpolation between order statistics; `+∞`
/// values sort last); NaN when `v` is empty.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (s.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    let frac = pos - lo as f64;
    if lo == hi || s[hi] == s[lo] {
        s[lo]
    } else if !s[hi].is_finite() {
        // Nearest rank next to a diverged run (interpolating towards +∞ would give +∞).
        if frac < 0.5 {
            s[lo]
        } else {
            s[hi]
        }
    } else {
        s[lo] + (s[hi] - s[lo]) * (pos - lo as f64)
    }
}

/// The campaign's result: per reference and law the draws' errors, and per reference the
/// number of draws in which each claim held and LQG beat ARSCR.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Number of draws.
    pub draws: usize,
    /// `[reference][law]`, laws in [`LAWS`] order.
    pub laws: Vec<Vec<LawDraws>>,
    /// `[reference][claim]`: draws in which claim ([`report::CLAIMS`]) holds.
    pub claims: Vec<[usize; 3]>,
    /// `[reference]`: draws with LQG below ARSCR in `e_s`, in `e_x`.
    pub lqg_better: Vec<[usize; 2]>,
}

/// Builds the summary from the campaign table (rows in run order: base slowest, draw fastest).
pub fn summarize(table: &gantry_campaign::Table, draws: usize) -> Result<Summary, String> {
    let col = |name: &str| {
        table
            .columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| format!("campaign table has no column {name}"))
    };
    let (c_status, c_es, c_ex, c_lc) = (
        col("status")?,
        col("ss_e_s_rms_m")?,
        col("ss_e_x_rms_m")?,
        col("limit_cycle")?,
    );
    let mut laws = vec![vec![LawDraws::default(); LAWS.len()]; REFERENCES.len()];
    for (i, cells) in &table.rows {
        let base = i / draws.max(1);
        let (rf, law) = (base / LAWS.len(), base % LAWS.len());
        let Some(slot) = laws.get_mut(rf).and_then(|l| l.get_mut(law)) else {
            return Err(format!("run {i} is outside the campaign's bases"));
        };
        let num = |c: usize| cells.get(c).and_then(|s| s.parse::<f64>().ok());
        let ok = cells.get(c_status).is_some_and(|s| s == "ok");
        let val = |c| match num(c) {
            Some(v) if ok && v.is_finite() => v,
            _ => f64::INFINITY,
        };
        if !ok {
            slot.diverged += 1;
        }
        if num(c_lc) == Some(1.0) {
            slot.limit_cycles += 1;
        }
        slot.es.push(val(c_es));
        slot.ex.push(val(c_ex));
    }
    let idx = |l: &str| LAWS.iter().position(|x| *x == l).unwrap_or(0);
    let four = [idx("pd"), idx("ccc"), idx("rscr"), idx("arscr")];
    let (lqg, arscr) = (idx("lqg"), idx("arscr"));
    let mut claims = Vec::new();
    let mut lqg_better = Vec::new();
    for per_law in &laws {
        let mut held = [0usize; 3];
        let mut better = [0usize; 2];
        for k in 0..draws {
            let get = |l: usize, es: bool| {
                let v = if es { &per_law[l].es } else { &per_law[l].ex };
                v.get(k).copied().unwrap_or(f64::INFINITY)
            };
            let h = report::claims_hold(four.map(|l| get(l, true)), four.map(|l| get(l, false)));
            for (n, ok) in held.iter_mut().zip(h) {
                *n += usize::from(ok);
            }
            better[0] += usize::from(get(lqg, true) < get(arscr, true));
            better[1] += usize::from(get(lqg, false) < get(arscr, false));
        }
        claims.push(held);
        lqg_better.push(better);
    }
    Ok(Summary {
        draws,
        laws,
        claims,
        lqg_better,
    })
}

fn um(v: f64) -> String {
    if v == f64::INFINITY {
        "diverged".into()
    } else if !v.is_finite() {
        "–".into()
    } else {
        let u = v * 1e6;
        if u >= 100.0 {
            format!("{u:.0}")
        } else if u >= 10.0 {
            format!("{u:.1}")
        } else {
            format!("{u:.2}")
        }
    }
}

fn range(v: &[f64]) -> (String, String, String) {
    (
        um(quantile(v, 0.5)),
        um(quantile(v, 0.05)),
        um(quantile(v, 0.95)),
    )
}

/// The summary table as Markdown (median and 5–95 % range of the steady-state RMS errors in
/// µm, diverged and limit-cycle counts).
pub fn summary_markdown(s: &Summary) -> String {
    let mut out = String::from(
        "| reference | controller | ss e_s RMS median (µm) | ss e_s RMS 5–95 % (µm) | ss e_x RMS \
         median (µm) | ss e_x RMS 5–95 % (µm) | diverged | limit cycle |\n\
         |---|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for (rf, per_law) in REFERENCES.iter().zip(&s.laws) {
        for (law, d) in LAWS.iter().zip(per_law) {
            let (em, e5, e95) = range(&d.es);
            let (xm, x5, x95) = range(&d.ex);
            let _ = writeln!(
                out,
                "| {} | {} | {em} | {e5} – {e95} | {xm} | {x5} – {x95} | {}/{n} | {}/{n} |",
                rf.to_uppercase(),
                report::controller_label(kind_of(law)),
                d.diverged,
                d.limit_cycles,
                n = s.draws
            );
        }
    }
    out
}

/// The claims as Markdown: per reference, the fraction of draws in which each holds, and how
/// often LQG (not in the paper) is below ARSCR.
pub fn claims_markdown(s: &Summary) -> String {
    let mut out = String::from("| reference | claim | holds in |\n|---|---|---:|\n");
    let pct = |k: usize| 100.0 * k as f64 / s.draws.max(1) as f64;
    for (i, rf) in REFERENCES.iter().enumerate() {
        for (c, k) in report::CLAIMS.iter().zip(s.claims[i]) {
            let _ = writeln!(
                out,
                "| {} | {c} | {k}/{} ({:.0} %) |",
                rf.to_uppercase(),
                s.draws,
                pct(k)
            );
        }
        let [a, b] = s.lqg_better[i];
        let _ = writeln!(
            out,
            "| {} | not a claim: LQG (not in paper) below ARSCR in e_s / e_x | {a}/{n} ({:.0} \
             %) / {b}/{n} ({:.0} %) |",
            rf.to_uppercase(),
            pct(a),
            pct(b),
            n = s.draws
        );
    }
    out
}

/// The summary as CSV (µm; `inf` for diverged quantiles).
pub fn summary_csv(s: &Summary) -> Result<String, String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let e = |e: csv::Error| e.to_string();
    w.write_record([
        "reference",
        "controller",
        "draws",
        "ss_es_rms_median_um",
        "ss_es_rms_p05_um",
        "ss_es_rms_p95_um",
        "ss_ex_rms_median_um",
        "ss_ex_rms_p05_um",
        "ss_ex_rms_p95_um",
        "diverged",
        "limit_cycle",
    ])
    .map_err(e)?;
    for (rf, per_law) in REFERENCES.iter().zip(&s.laws) {
        for (law, d) in LAWS.iter().zip(per_law) {
            let q = |v: &[f64], p| format!("{}", quantile(v, p) * 1e6);
            w.write_record([
                rf.to_uppercase(),
                report::controller_label(kind_of(law)).to_string(),
                s.draws.to_string(),
                q(&d.es, 0.5),
                q(&d.es, 0.05),
                q(&d.es, 0.95),
                q(&d.ex, 0.5),
                q(&d.ex, 0.05),
                q(&d.ex, 0.95),
                d.diverged.to_string(),
                d.limit_cycles.to_string(),
            ])
            .map_err(e)?;
        }
    }
    String::from_utf8(w.into_inner().map_err(|e| e.to_string())?).map_err(|e| e.to_string())
}

/// The terminal summary, at most [`TERMINAL_COLUMNS`] wide.
pub fn summary_text(s: &Summary) -> String {
    let mut rows = Vec::new();
    for (rf, per_law) in REFERENCES.iter().zip(&s.laws) {
        for (law, d) in LAWS.iter().zip(per_law) {
            let (em, e5, e95) = range(&d.es);
            let (xm, x5, x95) = range(&d.ex);
            rows.push([
                rf.to_uppercase(),
                report::controller_label(kind_of(law)).to_string(),
                em,
                format!("{e5} – {e95}"),
                xm,
                format!("{x5} – {x95}"),
                format!("{}", d.diverged),
            ]);
        }
    }
    let heads = [
        "ref",
        "controller",
        "e_s med",
        "e_s 5–95 %",
        "e_x med",
        "e_x 5–95 %",
        "diverged",
    ];
    let mut w: Vec<usize> = heads.iter().map(|h| h.chars().count()).collect();
    for r in &rows {
        for (i, c) in r.iter().enumerate() {
            w[i] = w[i].max(c.chars().count());
        }
    }
    let mut out = String::new();
    let line = |cells: &[String], out: &mut String| {
        let mut l = String::new();
        for (i, c) in cells.iter().enumerate() {
            let pad = " ".repeat(w[i] - c.chars().count());
            if i < 2 {
                let _ = write!(l, "{c}{pad}  ");
            } else {
                let _ = write!(l, "{pad}{c}  ");
            }
        }
        out.push_str(l.trim_end());
        out.push('\n');
    };
    line(&heads.map(String::from), &mut out);
    out.push_str(&"-".repeat(w.iter().sum::<usize>() + 2 * (w.len() - 1)));
    out.push('\n');
    for r in &rows {
        line(r, &mut out);
    }
    let _ = writeln!(
        out,
        "Steady-state RMS errors in µm over {} draws of the plant (median, 5–95 % range).",
        s.draws
    );
    let _ = writeln!(
        out,
        "Fraction of draws in which each of the paper's claims holds:"
    );
    let pct = |k: usize| 100.0 * k as f64 / s.draws.max(1) as f64;
    for (i, rf) in REFERENCES.iter().enumerate() {
        for (c, k) in report::CLAIMS.iter().zip(s.claims[i]) {
            let _ = writeln!(
                out,
                "  {:<3} {c:<50} {k:>6}/{} ({:.0} %)",
                rf.to_uppercase(),
                s.draws,
                pct(k)
            );
        }
        let [a, b] = s.lqg_better[i];
        let line = format!(
            "{:<3} not a claim: LQG (not in paper) below ARSCR in e_s in {a}/{n} draws ({:.0} \
             %), in e_x in {b}/{n} ({:.0} %)",
            rf.to_uppercase(),
            pct(a),
            pct(b),
            n = s.draws
        );
        for (i, l) in report::wrap(&line, TERMINAL_COLUMNS - 6)
            .lines()
            .enumerate()
        {
            let _ = writeln!(out, "{}{l}", if i == 0 { "  " } else { "      " });
        }
    }
    out
}

/// The figure: per reference and error, each law's quantile function (the inverse CDF: the
/// sorted errors of its draws against the fraction of draws), log scale.
pub fn figure(s: &Summary, name: &str) -> Figure {
    let mut panels = Vec::new();
    for (rf, per_law) in REFERENCES.iter().zip(&s.laws) {
        for (what, es) in [("e_s", true), ("e_x", false)] {
            let mut p = Panel::new(
                format!("{} — steady-state {what} RMS", rf.to_uppercase()),
                "fraction of draws",
                &format!("ss {what} RMS (µm)"),
            )
            .log()
            .x_fixed(0.0, 1.0);
            for (law, d) in LAWS.iter().zip(per_law) {
                let mut v: Vec<f64> = if es { d.es.clone() } else { d.ex.clone() };
                v.sort_by(f64::total_cmp);
                let n = v.len().max(1) as f64;
                let pts: Vec<(f64, f64)> = v
                    .iter()
                    .enumerate()
                    .filter(|(_, x)| x.is_finite() && **x > 0.0)
                    .map(|(i, x)| ((i as f64 + 0.5) / n, x * 1e6))
                    .collect();
                if !pts.is_empty() {
                    let k = kind_of(law);
                    p = p.with(Series::line(
                        report::controller_label(k),
                        controller_color(k),
                        pts,
                    ));
                }
            }
            panels.push(p);
        }
    }
    Figure::new(
        name,
        format!(
            "Monte Carlo: steady-state errors over {} plant draws (quantile functions)",
            s.draws
        ),
        panels,
        2,
        (560, 340),
    )
    .note(
        "Each curve is one controller's sorted steady-state RMS error over the draws (the \
         inverse CDF): its value at 0.5 is the median; lower is better. Diverged runs are left \
         out of the curve and counted in the summary table.",
    )
}

fn cli_error(e: CampaignError) -> CliError {
    match e {
        CampaignError::BadInput(l) => CliError::BadInput(Box::new(crate::campaign::diagnostic(*l))),
        CampaignError::BadOption(m) => CliError::BadOption(m),
        CampaignError::Output(m) => CliError::Output(anyhow::anyhow!(m)),
    }
}

/// Runs the campaign of `gantry paper --monte-carlo N` and writes `monte_carlo.csv` (a row per
/// run with the drawn values and metrics), the summary (`monte_carlo_summary.md`, `.csv`), the
/// figure, the sweep file and its bases, and `report.html`.
pub fn run_paper_mc(
    opt: &RunOptions,
    args: &PaperArgs,
    n: u64,
    tuned: &[Tuned],
    warning: Option<&str>,
) -> Result<(), CliError> {
    check_draws(n)?;
    let default_location = opt.out.is_none();
    let out = opt
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_MC_OUT));
    crate::outdir::check_out_path(&out)?;
    if let Some(w) = warning {
        complain(&format!("warning: {w}"));
    }
    let dir = app::prepare_out(
        &out,
        "the built-in Monte Carlo campaign (gantry paper --monte-carlo)".into(),
        default_location,
        opt,
    )?;
    for rf in REFERENCES {
        for t in tuned {
            dir.write(
                format!("scenarios/mc-{rf}-{}.toml", t.law),
                base_text(rf, t, opt.bench),
            )?;
        }
    }
    let sweep_src = sweep_text(opt.bench, n, args.seed, opt.overrides.duration_s);
    let sweep_path = dir.write("monte_carlo.sweep.toml", &sweep_src)?;
    let sweep = Sweep::load(&sweep_path).map_err(|l| cli_error(CampaignError::BadInput(l)))?;
    let jobs = opt.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    let t0 = std::time::Instant::now();
    let table = exec::run_campaign(
        &sweep,
        &PaperEngine,
        &CampaignRun {
            shard: None,
            jobs,
            progress: !opt.quiet,
        },
    )
    .map_err(cli_error)?;
    let wall_s = t0.elapsed().as_secs_f64();
    let summary =
        summarize(&table, n as usize).map_err(|e| CliError::Output(anyhow::anyhow!(e)))?;
    dir.write(
        "monte_carlo.csv",
        table
            .to_csv()
            .map_err(|e| CliError::Output(anyhow::anyhow!(e)))?,
    )?;
    let md = format!(
        "{}\n{}",
        summary_markdown(&summary),
        claims_markdown(&summary)
    );
    dir.write("monte_carlo_summary.md", &md)?;
    dir.write(
        "monte_carlo_summary.csv",
        summary_csv(&summary).map_err(|e| CliError::Output(anyhow::anyhow!(e)))?,
    )?;
    let fig = figure(&summary, "monte_carlo");
    let rendered = app::render_all(
        std::slice::from_ref(&fig),
        &dir,
        &indicatif::ProgressBar::hidden(),
    )?;
    let fields: Vec<String> = PLANT_FIELDS
        .iter()
        .chain(if opt.bench == Bench::Realistic {
            &REALISTIC_FIELDS[..]
        } else {
            &[]
        })
        .map(|(f, d)| format!("<li><code>{}</code> = <code>{}</code></li>", esc(f), esc(d)))
        .collect();
    let md_html = |t: &str| format!("<pre>{}</pre>\n", esc(t));
    let mut notes = vec![format!(
        "The six laws with the tuned gains of scenarios/tuned/{b}/ on S1 and S2, on the {b} \
         bench, over {n} draws of the plant (seed {}); draw k is the same plant for every law. \
         Runs keep their metrics only. {} runs in {wall_s:.1} s on {jobs} threads.",
        args.seed,
        table.rows.len(),
        b = opt.bench.label()
    )];
    if let Some(w) = warning {
        notes.push(format!("WARNING: {w}"));
    }
    let sections = vec![
        Section {
            id: "summary".into(),
            title: "Steady-state errors per controller".into(),
            body: md_html(&summary_markdown(&summary)),
        },
        Section {
            id: "claims".into(),
            title: "How often the paper's claims hold".into(),
            body: md_html(&claims_markdown(&summary)),
        },
        Section {
            id: "draws".into(),
            title: "Drawn fields".into(),
            body: format!(
                "<ul>{}</ul><p>Sweep file: <code>monte_carlo.sweep.toml</code>; a row per run \
                 in <code>monte_carlo.csv</code>.</p>\n",
                fields.join("")
            ),
        },
    ];
    let cmd = app::command_line();
    let html = report::page(&ReportInput {
        title: "gantry — the paper's comparison over sampled plants (Monte Carlo)",
        command: &cmd,
        runs: &[],
        claims: &[],
        figures: &rendered,
        notes: &notes,
        sections: &sections,
    });
    dir.write("report.html", html)?;
    let final_dir = dir.commit()?;
    let abs = paper::absolute(&final_dir);
    say(&format!(
        "Bench: {} · {n} plant draws × {} runs · seed {}",
        opt.bench.label(),
        LAWS.len() * REFERENCES.len(),
        args.seed
    ))?;
    say(summary_text(&summary).trim_end())?;
    say(&report::wrap(
        &format!(
            "Outputs in {}: monte_carlo.csv, monte_carlo_summary.md (and .csv), \
             figures/monte_carlo.svg and .png, monte_carlo.sweep.toml, scenarios/",
            abs.display()
        ),
        TERMINAL_COLUMNS,
    ))?;
    say(&format!("Report: {}", abs.join("report.html").display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_and_infinity_sorts_last() {
        let v = [3.0, 1.0, 2.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert!((quantile(&v, 0.05) - 1.2).abs() < 1e-12);
        assert_eq!(quantile(&[1.0, f64::INFINITY], 1.0), f64::INFINITY);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn draws_out_of_range_are_refused() {
        for n in [0, MAX_DRAWS + 1] {
            let e = check_draws(n).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            assert!(e.to_string().contains(&format!("--monte-carlo {n}")), "{e}");
        }
        assert!(check_draws(1).is_ok());
    }

    #[test]
    fn summary_counts_claims_per_draw() {
        // Two draws; per base (S1 pd, ccc, ms, rscr, arscr, lqg, then S2 ...) e_s and e_x.
        let cols: Vec<String> = ["run", "base", "draw", "status", "diverged_at_s"]
            .iter()
            .map(|s| s.to_string())
            .chain(METRICS.iter().map(|s| s.to_string()))
            .collect();
        let mut rows = Vec::new();
        // e_s, e_x per law: pd, ccc, master_slave, rscr, arscr, lqg.
        let good = [
            (100.0, 300.0),
            (40.0, 310.0),
            (90.0, 90.0),
            (20.0, 20.0),
            (1.0, 3.0),
            (0.5, 5.0),
        ];
        for i in 0..24 {
            let (base, draw) = (i / 2, i % 2);
            let law = base % 6;
            let (es, ex) = good[law];
            // Draw 1: ARSCR diverges on S1.
            let diverged = draw == 1 && base == 4;
            let mut c = vec![
                i.to_string(),
                format!("b{base}"),
                draw.to_string(),
                if diverged { "diverged" } else { "ok" }.to_string(),
                String::new(),
            ];
            c.push(format!("{}", es * 1e-6));
            c.push(format!("{}", ex * 1e-6));
            c.extend(["0"; 7].iter().map(|s| s.to_string()));
            rows.push((i, c));
        }
        let t = gantry_campaign::Table {
            columns: cols,
            rows,
        };
        let s = summarize(&t, 2).unwrap();
        assert_eq!(
            s.claims[0],
            [2, 2, 1],
            "S1: ARSCR's claim fails in the diverged draw"
        );
        assert_eq!(s.claims[1], [2, 2, 2]);
        assert_eq!(s.lqg_better[1], [2, 0], "LQG below ARSCR in e_s only");
        assert_eq!(s.laws[0][4].diverged, 1);
        assert_eq!(s.laws[0][4].es[1], f64::INFINITY);
        let text = summary_text(&s);
        assert!(
            text.lines().all(|l| l.chars().count() <= TERMINAL_COLUMNS),
            "{text}"
        );
        assert!(text.contains("LQG (not in paper)"));
        assert!(summary_markdown(&s).contains("| S1 | ARSCR | diverged | 1.00 – diverged |"));
    }
}
