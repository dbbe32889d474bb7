//! `gantry paper`: the paper's experiment with six laws (the paper's four, master-slave and LQG,
//! the last two not in the paper's experiment) on S1 and S2, in two tables — the gains as
//! printed (in our reading) and every law fairly tuned on the same bench
//! (`scenarios/tuned/<bench>/<law>.toml`) — each with the verdict on the paper's claims.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::app::{self, RunOptions};
use crate::bench::Bench;
use crate::diag::{CliError, Diagnostic};
use crate::figures;
use crate::html::Section;
use crate::plot::Figure;
use crate::report::{self, esc, ReportInput};
use crate::run::{run, RunResult};
use crate::say::{complain, say};
use crate::scenario::{self, ControllerKind, Overrides, Scenario};
use crate::tuned::{self, Tuned, LAWS};

/// Options of `gantry paper` beyond [`RunOptions`].
#[derive(Clone, Debug, Default)]
pub struct PaperArgs {
    /// Folder of the tuned gains (`<bench>/<law>.toml`); `None`: [`tuned::default_dir`].
    pub tuned_dir: Option<PathBuf>,
    /// `--monte-carlo N`: run the robust verdict over N plant draws instead of the tables.
    pub monte_carlo: Option<u64>,
    /// `--seed S` of the Monte Carlo draws.
    pub seed: u64,
    /// `--wide`: every column in the terminal table.
    pub wide: bool,
}

/// The `[controller]` of the LQG run "as printed": LQG is not in the paper, so its reference
/// gains are those of `scenarios/lqg-s1-delay.toml` (40 Hz bandwidth).
const LQG_SCENARIO: &str = include_str!("../../../scenarios/lqg-s1-delay.toml");

/// Which reference a table row is on, as in the built-in file names (`s1`, `s2`).
pub const REFERENCES: [&str; 2] = ["s1", "s2"];

fn paper_source(reference: &str, law: &str) -> Option<&'static str> {
    let file = format!("{reference}-{law}.toml");
    app::PAPER_SCENARIOS
        .iter()
        .find(|(f, _)| *f == file)
        .map(|(_, s)| *s)
}

/// The `[controller]` table of `law` with the gains as printed: the paper's scenario for the
/// paper's four, master-slave with its `bench` preset, LQG from `scenarios/lqg-s1-delay.toml`.
pub fn printed_controller(law: &str) -> toml::Table {
    let from = |src: &str| -> toml::Table {
        toml::from_str::<toml::Table>(src)
            .ok()
            .and_then(|d| d.get("controller").and_then(|c| c.as_table()).cloned())
            .unwrap_or_default()
    };
    match (law, paper_source("s1", law)) {
        ("lqg", _) => from(LQG_SCENARIO),
        (_, Some(src)) => from(src),
        _ => {
            let mut t = toml::Table::new();
            t.insert("kind".into(), toml::Value::String(law.into()));
            t.insert("preset".into(), toml::Value::String("bench".into()));
            t
        }
    }
}

/// A complete scenario text: the paper's scenario of `reference` (`s1`/`s2`) with `controller`
/// as its `[controller]` and the bench written in (so the file reproduces the run alone).
pub fn compose(
    reference: &str,
    name: &str,
    description: &str,
    controller: &toml::Table,
    bench: Bench,
) -> String {
    use toml::Value;
    let src = paper_source(reference, "pd").unwrap_or(app::PAPER_SCENARIOS[0].1);
    let mut doc: toml::Table = toml::from_str(src).unwrap_or_default();
    doc.insert("name".into(), Value::String(name.into()));
    doc.insert("description".into(), Value::String(description.into()));
    doc.insert("controller".into(), Value::Table(controller.clone()));
    if bench == Bench::Realistic {
        let mut section = |key: &str, field: &str, v: Value| {
            let t = doc
                .entry(key.to_string())
                .or_insert_with(|| Value::Table(toml::Table::new()));
            if let Value::Table(t) = t {
                t.insert(field.into(), v);
            }
        };
        section("sim", "computation_delay", Value::Boolean(true));
        section(
            "sensors",
            "noise_std_m",
            Value::Float(gantry_sim::REALISTIC_NOISE_STD_M),
        );
        section("truth", "preset", Value::String("realistic".into()));
    }
    let body = toml::to_string(&doc).unwrap_or_default();
    format!(
        "# {name}: written by `gantry paper` ({} bench); runs alone with `gantry run`.\n{body}",
        bench.label()
    )
}

/// One row of a paper table: its scenario and whether it belongs to the tuned table.
#[derive(Clone, Debug)]
pub struct PaperRun {
    /// The loaded scenario.
    pub scenario: Scenario,
    /// Part of the tuned table.
    pub tuned: bool,
    /// File name in the output's `scenarios/`.
    pub file: String,
}

/// The scenarios of both tables (printed first, then tuned; S1 then S2, laws in [`LAWS`]
/// order), loaded and validated.
pub fn scenarios(
    bench: Bench,
    tuned: &[Tuned],
    ov: Overrides,
) -> Result<Vec<PaperRun>, Box<Diagnostic>> {
    let mut out = Vec::new();
    for is_tuned in [false, true] {
        for rf in REFERENCES {
            for law in LAWS {
                let (prefix, ctrl, what) = if is_tuned {
                    let t = tuned.iter().find(|t| t.law == law).ok_or_else(|| {
                        Box::new(Diagnostic::file_level(
                            tuned::TUNED_DIR,
                            format!("no tuned gains for {law}"),
                        ))
                    })?;
                    (
                        "tuned",
                        t.controller.clone(),
                        format!("tuned gains from {}", t.file),
                    )
                } else {
                    ("paper", printed_controller(law), "gains as printed".into())
                };
                let name = format!("{prefix}-{rf}-{law}");
                let label = law_label(law);
                let text = compose(
                    rf,
                    &name,
                    &format!("{label} on {}, {what}.", rf.to_uppercase()),
                    &ctrl,
                    bench,
                );
                let file = format!("{name}.toml");
                let shown = format!("{file} (composed by gantry paper)");
                let sc = scenario::load_str(&shown, &name, &text, Path::new("."), ov)?;
                out.push(PaperRun {
                    scenario: sc,
                    tuned: is_tuned,
                    file,
                });
            }
        }
    }
    Ok(out)
}

fn law_label(law: &str) -> &'static str {
    match law {
        "pd" => "PD",
        "ccc" => "CCC",
        "master_slave" => "Master-slave",
        "rscr" => "RSCR",
        "arscr" => "ARSCR",
        _ => "LQG (not in paper)",
    }
}

/// Whether two composed scenario texts differ only in their `name`, `description` and header
/// comment.
fn same_but_name(a: &str, b: &str) -> bool {
    let parse = |s: &str| {
        toml::from_str::<toml::Table>(s).ok().map(|mut t| {
            t.remove("name");
            t.remove("description");
            t
        })
    };
    matches!((parse(a), parse(b)), (Some(x), Some(y)) if x == y)
}

/// Drops a run's log and trace (the tuned table needs its metrics only).
fn strip(r: &mut RunResult) {
    r.log.samples = Vec::new();
    r.trace = crate::trace::Trace::default();
    r.epsilon_eff_w = Vec::new();
}

fn figures_of(printed: &[&RunResult]) -> Vec<Figure> {
    let fig_no = |rf: &str, k: ControllerKind| -> Option<(&'static str, &'static str)> {
        use ControllerKind::*;
        Some(match (rf, k) {
            ("S1", Pd) => ("fig05", "5"),
            ("S1", Ccc) => ("fig06", "6"),
            ("S1", Rscr) => ("fig07", "7"),
            ("S1", Arscr) => ("fig08", "8"),
            ("S2", Pd) => ("fig09", "9"),
            ("S2", Ccc) => ("fig10", "10"),
            ("S2", Rscr) => ("fig10b", "–"),
            ("S2", Arscr) => ("fig11", "11"),
            _ => return None,
        })
    };
    let mut figs: Vec<Figure> = vec![figures::references(printed, "fig04_references")];
    for r in printed {
        let k = r.scenario.controller.kind();
        let rf = r.scenario.reference_label.as_str();
        let law = r
            .scenario
            .name
            .rsplit('-')
            .next()
            .unwrap_or("run")
            .to_string();
        let (stem, cf) = match fig_no(rf, k) {
            Some((stem, no)) if no != "–" => (stem.to_string(), format!("cf. paper Fig. {no}")),
            Some((stem, _)) => (stem.to_string(), "not in the paper".to_string()),
            None => ("run".to_string(), "not in the paper".to_string()),
        };
        figs.push(figures::run_overview(
            r,
            &format!("{stem}_{}_{law}", rf.to_lowercase()),
            &format!("{} on {rf} — e_x, e_s ({cf})", report::controller_label(k)),
        ));
    }
    for (rf, no) in [("S1", "12"), ("S2", "13")] {
        let set: Vec<&RunResult> = printed
            .iter()
            .copied()
            .filter(|r| r.scenario.reference_label == rf)
            .collect();
        let l = rf.to_lowercase();
        figs.extend(figures::reference_overlays(
            &set,
            rf,
            &format!("{rf}: the six controllers compared (gains as printed)"),
            (
                &format!("fig{no}_forces_{l}"),
                &format!("Control forces on {rf} (cf. paper Fig. {no})"),
            ),
        ));
    }
    figs
}

/// The absolute form of `p` (for the line that says where the report is).
pub fn absolute(p: &Path) -> PathBuf {
    std::fs::canonicalize(p)
        .or_else(|_| std::path::absolute(p))
        .unwrap_or_else(|_| p.to_path_buf())
}

/// `gantry paper`: both tables, both verdicts, figures and report; or, with
/// [`PaperArgs::monte_carlo`], the Monte Carlo campaign ([`crate::montecarlo`]).
pub fn paper(opt: &RunOptions, args: &PaperArgs) -> Result<(), CliError> {
    app::check_jobs(opt.jobs)?;
    app::check_overrides(&opt.overrides)?;
    let tuned_dir = args.tuned_dir.clone().unwrap_or_else(tuned::default_dir);
    let tuned = tuned::load_all(&tuned_dir, opt.bench)?;
    let warning = tuned::provisional_warning(&tuned);
    if let Some(n) = args.monte_carlo {
        return crate::montecarlo::run_paper_mc(opt, args, n, &tuned, warning.as_deref());
    }
    let default_location = opt.out.is_none();
    let out = opt
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(app::DEFAULT_PAPER_OUT));
    crate::outdir::check_out_path(&out)?;
    let runs = scenarios(opt.bench, &tuned, opt.overrides)?;
    let printed_sc: Vec<&Scenario> = runs
        .iter()
        .filter(|r| !r.tuned)
        .map(|r| &r.scenario)
        .collect();
    app::check_resources_for(&printed_sc, &out, opt.log_format)?;
    if let Some(w) = &warning {
        complain(&format!("warning: {w}"));
    }
    let dir = app::prepare_out(
        &out,
        "the built-in paper experiment (gantry paper)".into(),
        default_location,
        opt,
    )?;
    let pool = app::pool(opt.jobs)?;
    let n_figs = 27u64;
    let pb = app::progress(opt.quiet, runs.len() as u64 + n_figs);
    pb.set_message("simulating");
    // A tuned run whose scenario equals a printed one but for its name (a placeholder file,
    // or a law whose tuning kept the printed gains) is not simulated twice: the simulator is
    // deterministic, so it takes the printed run's result.
    let same_as: Vec<Option<usize>> = runs
        .iter()
        .map(|pr| {
            pr.tuned
                .then(|| {
                    runs.iter().position(|p| {
                        !p.tuned && same_but_name(&p.scenario.source, &pr.scenario.source)
                    })
                })
                .flatten()
        })
        .collect();
    let mut results: Vec<Option<RunResult>> = pool
        .install(|| {
            runs.par_iter()
                .zip(&same_as)
                .map(|(pr, same)| {
                    if same.is_some() {
                        return Ok(None);
                    }
                    // The printed runs stream their full-rate logs while they run; the tuned
                    // table needs metrics only.
                    let r = if pr.tuned {
                        let mut r = run(&pr.scenario)?;
                        strip(&mut r);
                        r
                    } else {
                        let rel = format!("logs/{}", pr.scenario.name);
                        let mut r = app::run_logged(&dir, Some(&rel), &pr.scenario, opt.log_format)
                            .map_err(|e| format!("{e:#}"))??;
                        // The figures read the trace; the thinned rows it was built from
                        // (1.2 MB a run) are not needed again.
                        r.log.samples = Vec::new();
                        r
                    };
                    pb.inc(1);
                    Ok(Some(r))
                })
                .collect::<Result<Vec<_>, String>>()
        })
        .map_err(|e| CliError::RunFailed(format!("a paper run was rejected: {e}")))?;
    for (i, same) in same_as.iter().enumerate() {
        if let Some(j) = *same {
            let mut r = results[j]
                .clone()
                .ok_or_else(|| CliError::Output(anyhow::anyhow!("run {j} has no result")))?;
            strip(&mut r);
            r.scenario = runs[i].scenario.clone();
            results[i] = Some(r);
            pb.inc(1);
        }
    }
    let results: Vec<RunResult> = results.into_iter().flatten().collect();
    let printed: Vec<&RunResult> = results
        .iter()
        .zip(&runs)
        .filter(|(_, p)| !p.tuned)
        .map(|(r, _)| r)
        .collect();
    let tuned_runs: Vec<&RunResult> = results
        .iter()
        .zip(&runs)
        .filter(|(_, p)| p.tuned)
        .map(|(r, _)| r)
        .collect();
    let figs = figures_of(&printed);
    pb.set_length(runs.len() as u64 + figs.len() as u64);
    let rendered = pool.install(|| app::render_all(&figs, &dir, &pb))?;
    for pr in &runs {
        dir.write(format!("scenarios/{}", pr.file), &pr.scenario.source)?;
    }
    let window = results
        .first()
        .map_or((0.0, 0.0), |r| r.metrics.steady_window_s);
    let claims_p = report::verdict(&printed);
    let claims_t = report::verdict(&tuned_runs);
    let lqg_p = report::lqg_vs_arscr(&printed);
    let lqg_t = report::lqg_vs_arscr(&tuned_runs);
    let verdict_p = report::verdict_text_with(&claims_p, &lqg_p, window);
    let verdict_t = report::verdict_text_with(&claims_t, &lqg_t, window);
    let title_p = format!(
        "Table 1 — the paper's gains as printed (our reading), {} bench",
        opt.bench.label()
    );
    let title_t = format!(
        "Table 2 — every law fairly tuned on the {b} bench ({}/{b}/){}",
        tuned::TUNED_DIR,
        if warning.is_some() {
            " — PROVISIONAL"
        } else {
            ""
        },
        b = opt.bench.label(),
    );
    dir.write("table.md", report::markdown_table(&printed))?;
    dir.write("table.csv", report::csv_table(&printed)?)?;
    dir.write("table-tuned.md", report::markdown_table(&tuned_runs))?;
    dir.write("table-tuned.csv", report::csv_table(&tuned_runs)?)?;
    dir.write(
        "table.txt",
        format!(
            "{title_p}\n{}{}\n{verdict_p}\n{title_t}\n{}\n{verdict_t}",
            report::text_table_wide(&printed),
            report::TABLE_NOTE,
            report::text_table_wide(&tuned_runs),
        ),
    )?;
    let cmd = app::command_line();
    let mut notes = vec![
        "The runs of Section 4.2 — PD, CCC, RSCR and ARSCR on S1 and S2 for 20 s each — and two \
         laws that are not in the paper's experiment: master-slave (named in its introduction) \
         and LQG (not in the paper at all), on the simulated bench (1 µm encoders, Ts = 0.5 ms, \
         ±4000 N). The plant is the documented 'true bench' (PlantParams::paper_true_bench); \
         the controllers' model values and ARSCR's ξ0 are Table 2. The paper's claims are \
         judged among the paper's four laws; LQG is compared with ARSCR separately."
            .to_string(),
        format!(
            "Bench: {} (--bench realistic|ideal; realistic adds stiction and Stribeck friction, \
             beam modes, ripple, cogging, current-loop lag, force-constant tolerance, cable drag, \
             base vibration, a payload change at 12 s, encoder interpolation error and noise, \
             and the one-sample computation delay; see docs/ASSUMPTIONS.md).",
            opt.bench.label()
        ),
    ];
    if let Some(w) = &warning {
        notes.push(format!("WARNING: {w}"));
    }
    let lines_html = |lines: &[String]| -> String {
        let items: String = lines
            .iter()
            .map(|l| format!("<li>{}</li>", esc(l)))
            .collect();
        format!("<ul>{items}</ul>\n")
    };
    let sections = vec![
        Section {
            id: "lqg".into(),
            title: "LQG (not in paper) against ARSCR, gains as printed".into(),
            body: lines_html(&lqg_p),
        },
        Section {
            id: "tuned".into(),
            title: title_t.clone(),
            body: format!(
                "{}<p>Every law with the gains of <code>{}</code> (only their \
                 <code>[controller]</code> section; bench and references as above).</p>\n{}\
                 <h3>Verdict on the paper's claims, tuned gains</h3>\n{}{}",
                warning
                    .as_ref()
                    .map(|w| format!("<p class=\"no\">WARNING: {}</p>\n", esc(w)))
                    .unwrap_or_default(),
                esc(&tuned_dir.join(opt.bench.label()).display().to_string()),
                report::table_html(&tuned_runs),
                report::verdict_html(&claims_t),
                lines_html(&lqg_t)
            ),
        },
    ];
    let html = report::html(&ReportInput {
        title: "gantry — the paper's experiment (six laws on S1 and S2, as printed and tuned)",
        command: &cmd,
        runs: &printed,
        claims: &claims_p,
        figures: &rendered,
        notes: &notes,
        sections: &sections,
    });
    dir.write("report.html", html)?;
    let final_dir = dir.commit()?;
    pb.finish_and_clear();
    let table = |runs: &[&RunResult]| {
        if args.wide {
            report::text_table_wide(runs)
        } else {
            report::text_table(runs)
        }
    };
    say(&format!(
        "Bench: {} (--bench realistic|ideal)",
        opt.bench.label()
    ))?;
    say(&format!("{title_p}\n{}", table(&printed)))?;
    say(&verdict_p)?;
    say(&format!("{title_t}\n{}", table(&tuned_runs)))?;
    say(&verdict_t)?;
    say(report::table_note(args.wide).trim_end())?;
    let abs = absolute(&final_dir);
    say(&report::wrap(
        &format!(
            "Outputs in {}: table.md, table-tuned.md (and .csv, table.txt), {}figures/, \
             scenarios/",
            abs.display(),
            if opt.log_format == app::LogFormat::None {
                ""
            } else {
                "logs/, "
            }
        ),
        report::TERMINAL_COLUMNS,
    ))?;
    say(&format!("Report: {}", abs.join("report.html").display()))?;
    match app::run_failed(&printed) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn composed_realistic_scenario_equals_the_bench_applied() {
        for law in LAWS {
            let text = compose("s1", "x", "d", &printed_controller(law), Bench::Realistic);
            let sc =
                scenario::load_str("x", "x", &text, Path::new("."), Overrides::default()).unwrap();
            let ideal = compose("s1", "x", "d", &printed_controller(law), Bench::Ideal);
            let mut base =
                scenario::load_str("x", "x", &ideal, Path::new("."), Overrides::default()).unwrap();
            Bench::Realistic.apply(&mut base);
            assert_eq!(format!("{:?}", sc.sim), format!("{:?}", base.sim), "{law}");
            assert_eq!(
                sc.controller.kind().label(),
                law_label(law).split(' ').next().unwrap()
            );
        }
    }

    #[test]
    fn both_tables_have_six_laws_on_two_references() {
        let tuned = tuned::load_all(&tuned::default_dir(), Bench::Ideal).unwrap();
        let runs = scenarios(Bench::Ideal, &tuned, Overrides::default()).unwrap();
        assert_eq!(runs.len(), 24);
        assert_eq!(runs.iter().filter(|r| r.tuned).count(), 12);
        let names: Vec<&str> = runs.iter().map(|r| r.scenario.name.as_str()).collect();
        assert!(names.contains(&"paper-s2-lqg") && names.contains(&"tuned-s1-master_slave"));
        // The printed paper laws keep the paper's scenario gains.
        let pd = runs
            .iter()
            .find(|r| r.scenario.name == "paper-s1-pd")
            .unwrap();
        let built_in = scenario::load_str(
            "p",
            "p",
            paper_source("s1", "pd").unwrap(),
            Path::new("."),
            Overrides::default(),
        )
        .unwrap();
        assert_eq!(
            format!("{:?}", pd.scenario.controller),
            format!("{:?}", built_in.controller)
        );
    }
}
