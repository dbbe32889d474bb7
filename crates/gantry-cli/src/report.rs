//! The comparison table (text for the terminal, Markdown, CSV) and the verdict on the paper's
//! claims computed from the numbers; the HTML report is in [`crate::html`] (re-exported here).

use std::fmt::Write as _;

use crate::run::RunResult;
use crate::scenario::ControllerKind;

/// A claim "improves" when the steady-state RMS error drops below this fraction of PD's.
pub const IMPROVES_BELOW: f64 = 0.8;
/// "Little effect": the ratio to PD stays within `[1/LITTLE_EFFECT, LITTLE_EFFECT]`.
pub const LITTLE_EFFECT: f64 = 1.25;

/// Printed under the text table: what the columns mean.
pub const TABLE_NOTE: &str =
    "Errors are true plant values unless marked \"meas\" (as the encoders read them): \
e_s = x1 − x2, e_x = (x1 + x2)/2 − x_d, e1/e2 = x_i − x_d, tool = tool-point x error (beam \
rotation and deflection included); \"ss\" = steady-state window. ‡ = below one encoder count \
(the encoders cannot resolve it). settle = time from which |e_s| and |e_x| both stay within \
10 µm to the end (never: they do not). Forces over the whole run: RMS/cont = RMS force over the \
continuous rating (worse motor), at limit = share of samples at the peak force, chatter = RMS of \
the sample-to-sample force change. status: diverged, limit cycle (chatter > 10 % of the peak \
limit), over continuous rating (RMS/cont > 1), saturating (> 0.1 % of samples at the limit), \
else ok.\n";

/// Column headers of the table, with units.
pub const HEADERS: [&str; 23] = [
    "run",
    "reference",
    "controller",
    "e_s max (µm)",
    "e_s RMS (µm)",
    "e_x max (µm)",
    "e_x RMS (µm)",
    "ss e_s max (µm)",
    "ss e_s RMS (µm)",
    "ss e_x max (µm)",
    "ss e_x RMS (µm)",
    "ss e_s RMS meas (µm)",
    "ss e_x RMS meas (µm)",
    "ss e1 RMS (µm)",
    "ss e2 RMS (µm)",
    "ss tool max (µm)",
    "ss tool RMS (µm)",
    "peak |u| (N)",
    "RMS/cont",
    "at limit (%)",
    "chatter (N)",
    "settle (s)",
    "status",
];

/// Machine-friendly CSV header names (SI-derived units in the names).
pub const CSV_HEADERS: [&str; 26] = [
    "run",
    "reference",
    "controller",
    "es_max_um",
    "es_rms_um",
    "ex_max_um",
    "ex_rms_um",
    "ss_t0_s",
    "ss_t1_s",
    "ss_es_max_um",
    "ss_es_rms_um",
    "ss_ex_max_um",
    "ss_ex_rms_um",
    "ss_es_rms_meas_um",
    "ss_ex_rms_meas_um",
    "ss_e1_rms_um",
    "ss_e2_rms_um",
    "ss_tool_max_um",
    "ss_tool_rms_um",
    "peak_force_n",
    "rms_over_continuous",
    "at_limit_fraction",
    "chatter_rms_n",
    "settle_s",
    "encoder_count_um",
    "status",
];

fn um(v: f64) -> String {
    if !v.is_finite() {
        "–".into()
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn num(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        "–".into()
    }
}

/// An error in µm with the `‡` mark when it is below one encoder count `count_um` (µm).
fn um_c(v: f64, count_um: f64) -> String {
    let s = um(v);
    if v.is_finite() && count_um > 0.0 && v.abs() < count_um * (1.0 - 1e-9) {
        format!("{s}‡")
    } else {
        s
    }
}

/// One encoder count of the run's sensors, µm (0 for ideal sensors or no quantization).
fn count_um(r: &RunResult) -> f64 {
    let s = &r.scenario.sim.sensors;
    if s.ideal {
        0.0
    } else {
        s.resolution_m * 1e6
    }
}

/// One table row as display strings (errors in µm).
pub fn row(r: &RunResult) -> Vec<String> {
    let m = &r.metrics;
    let c = count_um(r);
    let st = m.steady;
    let ss = |f: &dyn Fn(&gantry_sim::Metrics) -> f64| st.map_or(f64::NAN, |m| f(&m) * 1e6);
    let wh = m.whole;
    vec![
        r.scenario.name.clone(),
        r.scenario.reference_label.clone(),
        controller_label(r.scenario.controller.kind()).to_string(),
        um_c(m.es_whole().max_abs * 1e6, c),
        um_c(m.es_whole().rms * 1e6, c),
        um_c(m.ex_whole().max_abs * 1e6, c),
        um_c(m.ex_whole().rms * 1e6, c),
        um_c(m.es_steady().max_abs * 1e6, c),
        um_c(m.es_steady().rms * 1e6, c),
        um_c(m.ex_steady().max_abs * 1e6, c),
        um_c(m.ex_steady().rms * 1e6, c),
        um_c(ss(&|m| m.e_s_meas.rms), c),
        um_c(ss(&|m| m.e_x_meas.rms), c),
        um_c(ss(&|m| m.e_motor[0].rms), c),
        um_c(ss(&|m| m.e_motor[1].rms), c),
        um_c(ss(&|m| m.e_tool.max_abs), c),
        um_c(ss(&|m| m.e_tool.rms), c),
        num(m.peak_force_n(), 0),
        num(
            wh.map_or(f64::NAN, |m| {
                m.u[0].rms_over_continuous.max(m.u[1].rms_over_continuous)
            }),
            2,
        ),
        num(
            wh.map_or(f64::NAN, |m| {
                100.0 * m.u[0].at_limit_fraction.max(m.u[1].at_limit_fraction)
            }),
            1,
        ),
        num(
            wh.map_or(f64::NAN, |m| m.u[0].chatter_rms.max(m.u[1].chatter_rms)),
            0,
        ),
        settle_text(r),
        status(r),
    ]
}

/// Settle time of `e_s` and `e_x` together in the 10 µm band: the later of the two, `never`
/// when either leaves the band at the end of the run.
fn settle_text(r: &RunResult) -> String {
    match r.metrics.whole {
        None => "–".into(),
        Some(m) => match (m.e_s.settle_s, m.e_x.settle_s) {
            (Some(a), Some(b)) => format!("{:.2}", a.max(b)),
            _ => "never".into(),
        },
    }
}

fn status(r: &RunResult) -> String {
    match (&r.divergence, r.diverged_at_s) {
        (Some(_), Some(t)) => format!("diverged at {t:.4} s"),
        (Some(_), None) => "diverged".into(),
        _ => r.metrics.whole.map_or("–".to_string(), |m| {
            m.status(false, &r.scenario.sim.limits).label().to_string()
        }),
    }
}

/// The controller's name in tables and verdicts; LQG is marked as not from the paper.
pub fn controller_label(k: ControllerKind) -> &'static str {
    match k {
        ControllerKind::Lqg => "LQG (not in paper)",
        other => other.label(),
    }
}

/// Width the terminal table, its footnote and the verdict fit in by default, characters.
pub const TERMINAL_COLUMNS: usize = 100;

/// Columns of the compact terminal table: indices into [`HEADERS`]/[`row`], and their short
/// headers (errors in µm, force in N, as the line under the table says).
const COMPACT: [(usize, &str); 8] = [
    (1, "ref"),
    (2, "controller"),
    (8, "ss e_s RMS"),
    (10, "ss e_x RMS"),
    (3, "e_s max"),
    (5, "e_x max"),
    (17, "peak |u|"),
    (22, "status"),
];

/// Printed under the compact table.
pub const COMPACT_NOTE: &str = "Errors in µm (ss = steady-state window), peak |u| in N; \
--wide prints every column (table.md and table.csv have them all). ";

fn aligned(headers: &[String], rows: &[Vec<String>], left: &[bool]) -> String {
    let mut w: Vec<usize> = headers.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (i, c) in r.iter().enumerate() {
            w[i] = w[i].max(c.chars().count());
        }
    }
    let mut s = String::new();
    let line = |cells: &[String], s: &mut String| {
        let mut l = String::new();
        for (i, c) in cells.iter().enumerate() {
            let pad = w[i] - c.chars().count();
            if left[i] {
                let _ = write!(l, "{c}{}", " ".repeat(pad));
            } else {
                let _ = write!(l, "{}{c}", " ".repeat(pad));
            }
            if i + 1 < cells.len() {
                l.push_str("  ");
            }
        }
        s.push_str(l.trim_end());
        s.push('\n');
    };
    line(headers, &mut s);
    let total: usize = w.iter().sum::<usize>() + 2 * (w.len() - 1);
    s.push_str(&"-".repeat(total));
    s.push('\n');
    for r in rows {
        line(r, &mut s);
    }
    s
}

/// The compact table for the terminal: reference, controller, the steady and maximum errors,
/// peak force and status, fitting [`TERMINAL_COLUMNS`] for the paper's runs.
pub fn text_table(runs: &[&RunResult]) -> String {
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            let full = row(r);
            COMPACT.iter().map(|(i, _)| full[*i].clone()).collect()
        })
        .collect();
    let heads: Vec<String> = COMPACT.iter().map(|(_, h)| h.to_string()).collect();
    let left: Vec<bool> = COMPACT
        .iter()
        .map(|(i, _)| *i < 3 || *i == HEADERS.len() - 1)
        .collect();
    aligned(&heads, &rows, &left)
}

/// Every column as aligned plain text (`--wide`, and `table.txt`).
pub fn text_table_wide(runs: &[&RunResult]) -> String {
    let rows: Vec<Vec<String>> = runs.iter().map(|r| row(r)).collect();
    let heads: Vec<String> = HEADERS.iter().map(|h| h.to_string()).collect();
    let left: Vec<bool> = (0..HEADERS.len())
        .map(|i| i < 3 || i == HEADERS.len() - 1)
        .collect();
    aligned(&heads, &rows, &left)
}

/// `text` re-flowed into lines of at most `width` characters (words longer than that stay
/// whole); paragraphs (`\n`) are kept.
pub fn wrap(text: &str, width: usize) -> String {
    let mut out = String::new();
    for para in text.split('\n') {
        let mut line = String::new();
        for word in para.split_whitespace() {
            let (n, m) = (line.chars().count(), word.chars().count());
            if n > 0 && n + 1 + m > width {
                out.push_str(&line);
                out.push('\n');
                line.clear();
            }
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
        out.push_str(&line);
        out.push('\n');
    }
    out.pop();
    out
}

/// The footnote of the terminal table, wrapped to [`TERMINAL_COLUMNS`].
pub fn table_note(wide: bool) -> String {
    let text = if wide {
        TABLE_NOTE.to_string()
    } else {
        format!("{COMPACT_NOTE}{TABLE_NOTE}")
    };
    let mut s = wrap(text.trim_end(), TERMINAL_COLUMNS);
    s.push('\n');
    s
}

/// The table as Markdown.
pub fn markdown_table(runs: &[&RunResult]) -> String {
    let cell = |c: &str| c.replace('|', "\\|");
    let mut s = String::new();
    let heads: Vec<String> = HEADERS.iter().map(|h| cell(h)).collect();
    let _ = writeln!(s, "| {} |", heads.join(" | "));
    let align: Vec<&str> = (0..HEADERS.len())
        .map(|i| if (3..22).contains(&i) { "---:" } else { "---" })
        .collect();
    let _ = writeln!(s, "|{}|", align.join("|"));
    for r in runs {
        let cells: Vec<String> = row(r).iter().map(|c| cell(c)).collect();
        let _ = writeln!(s, "| {} |", cells.join(" | "));
    }
    s
}

/// The table as CSV (errors in µm, full precision).
pub fn csv_table(runs: &[&RunResult]) -> anyhow::Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(CSV_HEADERS)?;
    for r in runs {
        let m = &r.metrics;
        let f = |v: f64| format!("{v}");
        let st = m.steady;
        let ss = |g: &dyn Fn(&gantry_sim::Metrics) -> f64| st.map_or(f64::NAN, |m| g(&m) * 1e6);
        let wh = m.whole;
        let wf = |g: &dyn Fn(&gantry_sim::Metrics) -> f64| wh.map_or(f64::NAN, |m| g(&m));
        let settle = match wh {
            Some(m) => match (m.e_s.settle_s, m.e_x.settle_s) {
                (Some(a), Some(b)) => f(a.max(b)),
                _ => "never".into(),
            },
            None => "".into(),
        };
        w.write_record([
            r.scenario.name.clone(),
            r.scenario.reference_label.clone(),
            controller_label(r.scenario.controller.kind()).to_string(),
            f(m.es_whole().max_abs * 1e6),
            f(m.es_whole().rms * 1e6),
            f(m.ex_whole().max_abs * 1e6),
            f(m.ex_whole().rms * 1e6),
            f(m.steady_window_s.0),
            f(m.steady_window_s.1),
            f(m.es_steady().max_abs * 1e6),
            f(m.es_steady().rms * 1e6),
            f(m.ex_steady().max_abs * 1e6),
            f(m.ex_steady().rms * 1e6),
            f(ss(&|m| m.e_s_meas.rms)),
            f(ss(&|m| m.e_x_meas.rms)),
            f(ss(&|m| m.e_motor[0].rms)),
            f(ss(&|m| m.e_motor[1].rms)),
            f(ss(&|m| m.e_tool.max_abs)),
            f(ss(&|m| m.e_tool.rms)),
            f(m.peak_force_n()),
            f(wf(&|m| {
                m.u[0].rms_over_continuous.max(m.u[1].rms_over_continuous)
            })),
            f(wf(&|m| {
                m.u[0].at_limit_fraction.max(m.u[1].at_limit_fraction)
            })),
            f(wf(&|m| m.u[0].chatter_rms.max(m.u[1].chatter_rms))),
            settle,
            f(count_um(r)),
            status(r),
        ])?;
    }
    Ok(String::from_utf8(w.into_inner()?)?)
}

/// One checked claim.
#[derive(Clone, Debug, PartialEq)]
pub struct Claim {
    /// The reference it was checked on.
    pub reference: String,
    /// The claim, in words.
    pub claim: String,
    /// Whether the numbers support it.
    pub holds: bool,
    /// The numbers behind the decision.
    pub evidence: String,
}

fn find<'a>(runs: &[&'a RunResult], reference: &str, k: ControllerKind) -> Option<&'a RunResult> {
    runs.iter()
        .copied()
        .find(|r| r.scenario.reference_label == reference && r.scenario.controller.kind() == k)
}

/// The paper's three claims, in words, in the order of [`claims_hold`].
pub const CLAIMS: [&str; 3] = [
    "CCC improves synchronisation but not tracking",
    "RSCR improves both synchronisation and tracking",
    "ARSCR is best after adaptation",
];

/// Whether each of the paper's claims ([`CLAIMS`]) holds for steady-state RMS errors `es`,
/// `ex` of PD, CCC, RSCR, ARSCR (in that order; any unit). A non-finite error (a diverged run)
/// makes every claim that needs it to be small fail.
pub fn claims_hold(es: [f64; 4], ex: [f64; 4]) -> [bool; 3] {
    let [pd, ccc, rscr, arscr] = [0, 1, 2, 3];
    let finite = |i: usize| es[i].is_finite() && ex[i].is_finite();
    let (cs, cx) = (es[ccc] / es[pd], ex[ccc] / ex[pd]);
    let (rs, rx) = (es[rscr] / es[pd], ex[rscr] / ex[pd]);
    let best = |v: &[f64; 4]| v[pd].min(v[ccc]).min(v[rscr]);
    [
        finite(ccc) && cs < IMPROVES_BELOW && (1.0 / LITTLE_EFFECT..=LITTLE_EFFECT).contains(&cx),
        finite(rscr) && rs < IMPROVES_BELOW && rx < IMPROVES_BELOW,
        finite(arscr) && es[arscr] < best(&es) && ex[arscr] < best(&ex),
    ]
}

/// Checks the paper's three claims on every reference that has the four controllers, from the
/// steady-state RMS errors: CCC improves synchronisation (`e_s` below [`IMPROVES_BELOW`]× PD) but
/// not tracking (`e_x` within [`LITTLE_EFFECT`]× of PD either way); RSCR improves both; ARSCR
/// has the lowest `e_s` and `e_x` of the four.
pub fn verdict(runs: &[&RunResult]) -> Vec<Claim> {
    let mut refs: Vec<String> = Vec::new();
    for r in runs {
        if !refs.contains(&r.scenario.reference_label) {
            refs.push(r.scenario.reference_label.clone());
        }
    }
    let mut out = Vec::new();
    for rf in refs {
        let get = |k| find(runs, &rf, k);
        let (Some(pd), Some(ccc), Some(rscr), Some(arscr)) = (
            get(ControllerKind::Pd),
            get(ControllerKind::Ccc),
            get(ControllerKind::Rscr),
            get(ControllerKind::Arscr),
        ) else {
            continue;
        };
        let es = |r: &RunResult| r.metrics.es_steady().rms;
        let ex = |r: &RunResult| r.metrics.ex_steady().rms;
        let four = [pd, ccc, rscr, arscr];
        let holds = claims_hold(four.map(es), four.map(ex));
        let (cs, cx) = (es(ccc) / es(pd), ex(ccc) / ex(pd));
        out.push(Claim {
            reference: rf.clone(),
            claim: CLAIMS[0].into(),
            holds: holds[0],
            evidence: format!("vs PD: e_s RMS ×{cs:.2}, e_x RMS ×{cx:.2}"),
        });
        let (rs, rx) = (es(rscr) / es(pd), ex(rscr) / ex(pd));
        out.push(Claim {
            reference: rf.clone(),
            claim: CLAIMS[1].into(),
            holds: holds[1],
            evidence: format!("vs PD: e_s RMS ×{rs:.2}, e_x RMS ×{rx:.2}"),
        });
        let others = [pd, ccc, rscr];
        let best_s = others.iter().map(|r| es(r)).fold(f64::INFINITY, f64::min);
        let best_x = others.iter().map(|r| ex(r)).fold(f64::INFINITY, f64::min);
        out.push(Claim {
            reference: rf.clone(),
            claim: CLAIMS[2].into(),
            holds: holds[2],
            evidence: format!(
                "ARSCR e_s RMS {} µm vs best other {} µm; e_x RMS {} µm vs best other {} µm",
                um(es(arscr) * 1e6),
                um(best_s * 1e6),
                um(ex(arscr) * 1e6),
                um(best_x * 1e6)
            ),
        });
    }
    out
}

/// How LQG (not from the paper) compares with ARSCR on each reference that has both, from the
/// steady-state RMS errors: one line per reference, ratios LQG / ARSCR (below 1: LQG better).
pub fn lqg_vs_arscr(runs: &[&RunResult]) -> Vec<String> {
    let mut refs: Vec<String> = Vec::new();
    for r in runs {
        if !refs.contains(&r.scenario.reference_label) {
            refs.push(r.scenario.reference_label.clone());
        }
    }
    let word = |ratio: f64| {
        if !ratio.is_finite() {
            "undefined"
        } else if ratio < 1.0 / LITTLE_EFFECT {
            "better"
        } else if ratio > LITTLE_EFFECT {
            "worse"
        } else {
            "about equal"
        }
    };
    let mut out = Vec::new();
    for rf in refs {
        let (Some(l), Some(a)) = (
            find(runs, &rf, ControllerKind::Lqg),
            find(runs, &rf, ControllerKind::Arscr),
        ) else {
            continue;
        };
        let s = l.metrics.es_steady().rms / a.metrics.es_steady().rms;
        let x = l.metrics.ex_steady().rms / a.metrics.ex_steady().rms;
        out.push(format!(
            "{rf}  LQG (not in paper) vs ARSCR: e_s RMS ×{s:.2} ({}), e_x RMS ×{x:.2} ({}); \
             LQG {} / {} µm, ARSCR {} / {} µm",
            word(s),
            word(x),
            um(l.metrics.es_steady().rms * 1e6),
            um(l.metrics.ex_steady().rms * 1e6),
            um(a.metrics.es_steady().rms * 1e6),
            um(a.metrics.ex_steady().rms * 1e6),
        ));
    }
    out
}

/// The verdict as text lines, at most [`TERMINAL_COLUMNS`] wide: each claim on one line, its
/// evidence indented below.
pub fn verdict_text(claims: &[Claim], window: (f64, f64)) -> String {
    verdict_text_with(claims, &[], window)
}

/// [`verdict_text`] followed by the LQG comparison lines `lqg` (from [`lqg_vs_arscr`]).
pub fn verdict_text_with(claims: &[Claim], lqg: &[String], window: (f64, f64)) -> String {
    let mut s = format!(
        "Verdict on the paper's claims (steady-state RMS over [{}, {}] s):\n",
        window.0, window.1
    );
    for c in claims {
        let _ = writeln!(
            s,
            "  {:<3} {:<50} {}",
            c.reference,
            c.claim,
            if c.holds { "HOLDS" } else { "DOES NOT HOLD" },
        );
        let ev = wrap(&c.evidence, TERMINAL_COLUMNS - 6);
        for l in ev.lines() {
            let _ = writeln!(s, "      {l}");
        }
    }
    if !lqg.is_empty() {
        s.push_str("Not a claim of the paper (LQG is not in the paper):\n");
        for l in lqg {
            for (i, w) in wrap(l, TERMINAL_COLUMNS - 6).lines().enumerate() {
                let _ = writeln!(s, "{}{w}", if i == 0 { "  " } else { "      " });
            }
        }
    }
    s
}

pub use crate::html::{
    esc, html, page, table_html, verdict_html, RenderedFigure, ReportInput, Section,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::RunMetrics;
    use crate::run::trace_of;
    use crate::scenario::{load_str, Overrides};
    use gantry_sim::{Sample, SimLog};
    use std::path::Path;

    /// A run of `kind` on S1 whose errors are the constants `es`, `ex` (m).
    fn fake(kind: &str, es: f64, ex: f64) -> RunResult {
        let src = format!("duration_s = 1\ncontroller.kind = \"{kind}\"\n");
        let sc = load_str("t.toml", kind, &src, Path::new("."), Overrides::default()).unwrap();
        let mut log = SimLog::with_capacity(0.01, "fake", 101);
        for k in 0..=100 {
            log.samples.push(Sample {
                t: k as f64 * 0.01,
                e_s: es,
                e_x: ex,
                ..Sample::default()
            });
        }
        RunResult {
            metrics: RunMetrics::compute(&log, sc.steady_window_s),
            trace: trace_of(&log),
            scenario: sc,
            log,
            epsilon_eff_w: Vec::new(),
            divergence: None,
            diverged_at_s: None,
            wall_s: 0.0,
        }
    }

    #[test]
    fn verdict_follows_the_numbers() {
        let runs = [
            fake("pd", 100e-6, 300e-6),
            fake("ccc", 40e-6, 310e-6),
            fake("rscr", 20e-6, 20e-6),
            fake("arscr", 1e-6, 3e-6),
        ];
        let refs: Vec<&RunResult> = runs.iter().collect();
        let v = verdict(&refs);
        assert_eq!(v.len(), 3);
        assert!(v.iter().all(|c| c.holds && c.reference == "S1"), "{v:?}");
        assert!(v[0].evidence.contains("×0.40"), "{}", v[0].evidence);

        // CCC that also halves tracking, RSCR worse than PD on sync, ARSCR not best on e_x.
        let runs = [
            fake("pd", 100e-6, 300e-6),
            fake("ccc", 40e-6, 150e-6),
            fake("rscr", 120e-6, 20e-6),
            fake("arscr", 1e-6, 30e-6),
        ];
        let refs: Vec<&RunResult> = runs.iter().collect();
        let v = verdict(&refs);
        assert!(v.iter().all(|c| !c.holds), "{v:?}");
        let text = verdict_text(&v, (0.5, 1.0));
        assert_eq!(text.matches("DOES NOT HOLD").count(), 3, "{text}");

        // Without all four controllers there is nothing to judge.
        assert!(verdict(&refs[..3]).is_empty());
    }

    #[test]
    fn terminal_table_fits_100_columns_for_the_paper_runs() {
        let mut runs = Vec::new();
        for rf in ["s1", "s2"] {
            for law in crate::tuned::LAWS {
                let mut r = fake(law, 123.456e-6, 1234.5e-6);
                r.scenario.name = format!("paper-{rf}-{law}");
                r.scenario.reference_label = rf.to_uppercase();
                r.divergence = (law == "ccc").then(|| "x diverged".to_string());
                r.diverged_at_s = (law == "ccc").then_some(12.3456);
                runs.push(r);
            }
        }
        let refs: Vec<&RunResult> = runs.iter().collect();
        let t = text_table(&refs);
        for l in t.lines() {
            assert!(
                l.chars().count() <= TERMINAL_COLUMNS,
                "{} chars: {l}",
                l.chars().count()
            );
        }
        assert_eq!(t.lines().count(), 2 + 12, "{t}");
        assert!(
            t.contains("LQG (not in paper)") && t.contains("diverged at 12.3456 s"),
            "{t}"
        );
        // --wide keeps every column; Markdown too.
        let wide = text_table_wide(&refs);
        assert!(HEADERS
            .iter()
            .all(|h| wide.lines().next().unwrap().contains(h)));
        assert!(wide.lines().next().unwrap().chars().count() > TERMINAL_COLUMNS);
        assert!(markdown_table(&refs).contains("| paper-s2-lqg | S2 | LQG (not in paper) |"));
        for note in [table_note(false), table_note(true)] {
            assert!(
                note.lines().all(|l| l.chars().count() <= TERMINAL_COLUMNS),
                "{note}"
            );
            assert!(note.contains("settle"), "{note}");
        }
        // The verdict of either table and the LQG line fit too.
        let v = verdict(&refs);
        assert_eq!(v.len(), 6, "three claims on S1 and S2");
        let lqg = lqg_vs_arscr(&refs);
        assert_eq!(lqg.len(), 2);
        assert!(lqg[0].contains("×1.00 (about equal)"), "{}", lqg[0]);
        let text = verdict_text_with(&v, &lqg, (10.0, 20.0));
        assert!(
            text.lines().all(|l| l.chars().count() <= TERMINAL_COLUMNS),
            "{text}"
        );
        assert_eq!(text.matches("HOLD").count(), 6, "{text}");
    }

    #[test]
    fn wrap_keeps_words_and_width() {
        let w = wrap("aaa bbb ccc\nddd", 7);
        assert_eq!(w, "aaa bbb\nccc\nddd");
        assert_eq!(
            wrap("averyveryverylongword x", 5),
            "averyveryverylongword\nx"
        );
    }

    #[test]
    fn tables_have_a_row_per_run() {
        let runs = [fake("pd", 1e-6, 2e-6), fake("arscr", 0.5e-6, 1e-6)];
        let refs: Vec<&RunResult> = runs.iter().collect();
        let md = markdown_table(&refs);
        assert_eq!(md.lines().count(), 4);
        assert!(md.contains("peak \\|u\\| (N)"), "{md}");
        for line in md.lines() {
            let unescaped = line.replace("\\|", "").matches('|').count();
            assert_eq!(unescaped, HEADERS.len() + 1, "{line}");
        }
        assert!(
            md.contains("| pd | S1 | PD | 1.00 | 1.00 | 2.00 | 2.00 |"),
            "{md}"
        );
        let csv = csv_table(&refs).unwrap();
        assert_eq!(csv.lines().count(), 3);
        let txt = text_table(&refs);
        assert!(txt.lines().all(|l| !l.is_empty()));
        let html = html(&ReportInput {
            title: "t <&>",
            command: "gantry",
            runs: &refs,
            claims: &[],
            figures: &[],
            notes: &[],
            sections: &[],
        });
        assert!(html.contains("t &lt;&amp;&gt;"));
        assert!(html.contains("No reference has all four controllers"));
    }
}
