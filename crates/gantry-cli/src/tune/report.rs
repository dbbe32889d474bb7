//! What `gantry tune` writes: the tuned scenario (a normal scenario file with a header saying
//! how it was made) and the Markdown report beside it.

use std::fmt::Write as _;
use std::path::Path;

use super::eval::{objective_of, Variant};
use super::{LawResult, LawSetup, Settings, HEADER_MARK};
use crate::diag::CliError;
use crate::run::human;

/// Today's date (UTC) as `YYYY-MM-DD`, from the system clock (days since 1970 to a civil date,
/// H. Hinnant's algorithm).
pub fn utc_date() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

/// The tuned scenario file: the scenario as tuned with the tuned values in its
/// `[controller.<law>]`, after a header comment. Checked to load back to the same controller.
pub(crate) fn scenario_text(
    setup: &LawSetup,
    r: &LawResult,
    s: &Settings,
) -> Result<String, CliError> {
    let mut t = setup.with_values(&setup.table, &r.values);
    let nominal = objective_of(&r.runs, Variant::Nominal, s.weights);
    t.insert("name".into(), format!("tuned-{}", r.law.key()).into());
    t.insert(
        "description".into(),
        format!(
            "{} with gains from gantry tune ({}; objective {} µm over {}).",
            r.law.label(),
            if r.met {
                "every constraint met"
            } else {
                "NOT every constraint met"
            },
            human(nominal),
            s.references.join("+").to_uppercase()
        )
        .into(),
    );
    let body = toml::to_string(&t)
        .map_err(|e| CliError::RunFailed(format!("cannot write the tuned scenario: {e}")))?;
    let back = setup
        .load(&t)
        .map_err(|d| CliError::RunFailed(format!("the tuned scenario does not load: {d}")))?;
    let tuned = setup
        .load(&setup.with_values(&setup.table, &r.values))
        .map_err(|d| CliError::RunFailed(format!("the tuned scenario does not load: {d}")))?;
    if back.controller != tuned.controller {
        return Err(CliError::RunFailed(
            "the written scenario does not reproduce the tuned controller".into(),
        ));
    }
    let not = if r.met { "" } else { "NOT " };
    let mut h = String::new();
    let _ = writeln!(
        h,
        "{HEADER_MARK} {} (gantry {}), {} UTC.",
        r.law.label(),
        env!("CARGO_PKG_VERSION"),
        utc_date()
    );
    let _ = writeln!(h, "# Command: {}", s.command);
    let _ = writeln!(
        h,
        "# Seed {}, budget {} candidates ({} evaluated, {} verified on the robustness set).",
        s.seed, s.budget, r.evaluations, r.verified
    );
    let _ = writeln!(
        h,
        "# Objective: sum over {} of ({}·RMS e_s + {}·RMS e_x) in the steady window = {} µm.",
        s.references.join(", ").to_uppercase(),
        s.weights.sync,
        s.weights.track,
        human(nominal)
    );
    let _ = writeln!(
        h,
        "# Every constraint {not}met (see the report beside this file; procedure in \
         docs/TUNING.md)."
    );
    if r.law == crate::scenario::ControllerKind::Lqg {
        let _ = writeln!(h, "# LQG is not from the paper.");
    }
    Ok(format!("{h}\n{body}"))
}

fn num(v: f64) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        human(v)
    }
}

/// The Markdown report of one law.
pub(crate) fn markdown(r: &LawResult, s: &Settings) -> String {
    let w = s.weights;
    let nominal = objective_of(&r.runs, Variant::Nominal, w);
    let start = objective_of(&r.start_runs, Variant::Nominal, w);
    let mut m = String::new();
    let _ = writeln!(m, "{HEADER_MARK}: {}\n", r.law.label());
    if r.law == crate::scenario::ControllerKind::Lqg {
        let _ = writeln!(m, "LQG is **not from the paper** (docs/CONTROLLERS.md).\n");
    }
    let _ = writeln!(m, "Command: `{}`\n", s.command);
    let verdict = if r.met {
        "**Every constraint is met**, nominal and under every robustness variant.".to_string()
    } else {
        let n = r.checks.iter().filter(|c| !c.met()).count();
        format!(
            "**NOT every constraint is met**: {n} check(s) fail for the best candidate found \
             (listed below). The gains are written anyway so they can be inspected; do not use \
             them as a tuned law."
        )
    };
    let _ = writeln!(m, "{verdict}\n");
    let _ = writeln!(
        m,
        "Objective (sum over {} of {}·RMS e_s + {}·RMS e_x, steady window, nominal bench): \
         **{} µm** (the scenario's own gains: {} µm{}).\n",
        s.references.join(", ").to_uppercase(),
        w.sync,
        w.track,
        num(nominal),
        num(start),
        if r.start_runs.is_empty() {
            ""
        } else if super::eval::checks(&r.start_runs, w)
            .iter()
            .all(super::eval::Check::met)
        {
            ", feasible on the search's runs"
        } else {
            ", infeasible on the search's runs"
        }
    );
    let _ = writeln!(
        m,
        "Search: particle swarm ({} particles), seed {}, {} candidates evaluated ({} swarm \
         iterations after the initial population), {} verified on the robustness set, {} \
         simulation runs, wall time {:.1} s.\n",
        super::PARTICLES.min(s.budget),
        s.seed,
        r.evaluations,
        r.iterations,
        r.verified,
        r.runs_done,
        r.wall_s
    );
    let _ = writeln!(m, "## Parameters\n");
    let _ = writeln!(
        m,
        "| parameter | unit | lower bound | upper bound | scale | start | tuned |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|");
    for (i, d) in r.space.iter().enumerate() {
        let _ = writeln!(
            m,
            "| `{}` | {} | {} | {} | {} | {} | {} |",
            d.name,
            d.unit,
            human(d.lo),
            human(d.hi),
            if d.log { "log" } else { "linear" },
            num(r.start[i]),
            num(r.values[i])
        );
    }
    let _ = writeln!(m, "\n## Constraints\n");
    let _ = writeln!(
        m,
        "| constraint | case | value | limit | margin | unit | met |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|");
    for c in &r.checks {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} |",
            c.name,
            c.case,
            num(c.value),
            num(c.limit),
            num(c.margin()),
            c.unit,
            if c.met() { "yes" } else { "**no**" }
        );
    }
    let _ = writeln!(m, "\n## Runs\n");
    let _ = writeln!(
        m,
        "| reference | variant | e_s RMS (µm) | e_x RMS (µm) | peak force (N) | at limit (%) | \
         RMS/continuous | chatter (N) | failure |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|");
    for x in &r.runs {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            x.reference,
            x.variant.label(),
            num(1e6 * x.es_rms_m),
            num(1e6 * x.ex_rms_m),
            num(x.peak_force_n),
            num(100.0 * x.at_limit_fraction),
            num(x.rms_over_continuous),
            num(x.chatter_rms_n),
            x.failure.as_deref().unwrap_or("")
        );
    }
    m
}

/// One line per law for the terminal.
pub(crate) fn summary_line(r: &LawResult, path: &Path) -> String {
    let worst = r
        .checks
        .iter()
        .filter(|c| c.limit > 0.0)
        .map(|c| (c.margin() / c.limit, c))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let margin = worst.map_or(String::new(), |(rel, c)| {
        format!(
            "; tightest: {} ({}) {:.0} % margin",
            c.name,
            c.case,
            100.0 * rel
        )
    });
    format!(
        "{:<12} {} objective {} µm, {}{margin}, {:.0} s → {}",
        r.law.label(),
        if r.met { "ok " } else { "NOT MET" },
        num(objective_of(&r.runs, Variant::Nominal, r.weights)),
        if r.met {
            "every constraint met"
        } else {
            "constraints NOT all met"
        },
        r.wall_s,
        path.display()
    )
}
