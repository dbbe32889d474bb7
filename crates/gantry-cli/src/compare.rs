//! `gantry compare A.toml B.toml ...`: runs several scenario files side by side and writes what
//! `gantry paper` writes for the paper's runs — the comparison table (and the verdict on the
//! paper's claims when a reference has PD, CCC, RSCR and ARSCR), per-run figures, the overlays
//! per reference ([`figures::reference_overlays`], shared with `paper`), the logs and the report.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::app::{self, RunOptions};
use crate::diag::{CliError, Diagnostic};
use crate::figures;
use crate::html::Section;
use crate::plot::Figure;
use crate::report::{self, esc, ReportInput};
use crate::run::RunResult;
use crate::say::{note, say};
use crate::scenario::{self, ControllerKind, Scenario};

/// Default output folder of `gantry compare`.
pub const DEFAULT_COMPARE_OUT: &str = "out/compare";

/// Options of `gantry compare` beyond [`RunOptions`].
#[derive(Clone, Debug, Default)]
pub struct CompareArgs {
    /// `--wide`: every column in the terminal table.
    pub wide: bool,
}

/// Names that are unique among the scenarios: a name met again gets `-2`, `-3`, … (the same
/// file given twice, or two files with one `name`), so logs and figures never overwrite each
/// other.
pub fn unique_names(names: &[&str]) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(names.len());
    for n in names {
        let base = if n.is_empty() { "run" } else { n };
        let mut cand = base.to_string();
        let mut k = 2;
        while out.contains(&cand) {
            cand = format!("{base}-{k}");
            k += 1;
        }
        out.push(cand);
    }
    out
}

/// Loads and checks every scenario (the first bad one stops with its located diagnostic),
/// renamed to [`unique_names`].
pub fn load_all(paths: &[PathBuf], opt: &RunOptions) -> Result<Vec<Scenario>, CliError> {
    let mut scs = Vec::with_capacity(paths.len());
    for p in paths {
        let sc = scenario::load(p, opt.overrides)?;
        crate::run::preflight(&sc).map_err(|e| {
            CliError::from(Diagnostic::file_level(
                &sc.file,
                format!("rejected by the simulator: {e}"),
            ))
        })?;
        if !opt.quiet {
            for n in &sc.notes {
                note(&format!("{}: {n}", sc.file));
            }
        }
        scs.push(sc);
    }
    let names: Vec<&str> = scs.iter().map(|s| s.name.as_str()).collect();
    let unique = unique_names(&names);
    for (sc, n) in scs.iter_mut().zip(unique) {
        sc.name = n;
    }
    Ok(scs)
}

/// The figures of a comparison: the references, one overview per run, and the overlays of
/// every reference (in order of first appearance).
pub fn figures_of(runs: &[&RunResult]) -> Vec<Figure> {
    let mut figs = Vec::new();
    if runs
        .iter()
        .any(|r| r.scenario.controller.kind() != ControllerKind::OpenLoop)
    {
        figs.push(figures::references(runs, "references"));
    }
    for r in runs {
        let label = report::controller_label(r.scenario.controller.kind());
        figs.push(figures::run_overview(
            r,
            &format!("run_{}", figures::slug(&r.scenario.name)),
            &format!(
                "{} · {label} · {}",
                r.scenario.name, r.scenario.reference_label
            ),
        ));
    }
    let mut refs: Vec<&str> = Vec::new();
    for r in runs {
        if !refs.contains(&r.scenario.reference_label.as_str()) {
            refs.push(&r.scenario.reference_label);
        }
    }
    for rf in refs {
        let set: Vec<&RunResult> = runs
            .iter()
            .copied()
            .filter(|r| r.scenario.reference_label == rf)
            .collect();
        let l = figures::slug(rf);
        figs.extend(figures::reference_overlays(
            &set,
            rf,
            &format!("{rf}: {} runs compared", set.len()),
            (&format!("forces_{l}"), &format!("Control forces on {rf}")),
        ));
    }
    figs
}

/// `gantry compare`: runs the scenario files (in parallel, logs streamed to `logs/`), then
/// writes table.md/.csv/.txt, figures/, scenarios/ and report.html into one output folder
/// that appears complete or not at all.
pub fn compare(paths: &[PathBuf], opt: &RunOptions, args: &CompareArgs) -> Result<(), CliError> {
    app::check_jobs(opt.jobs)?;
    app::check_overrides(&opt.overrides)?;
    if paths.is_empty() {
        return Err(CliError::BadOption(
            "gantry compare needs at least one scenario file".into(),
        ));
    }
    if let Some(out) = &opt.out {
        crate::outdir::check_out_path(out)?;
    }
    let scs = load_all(paths, opt)?;
    let default_location = opt.out.is_none();
    let out = opt
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_COMPARE_OUT));
    let refs_sc: Vec<&Scenario> = scs.iter().collect();
    app::check_resources(&refs_sc, &out)?;
    let source = paths
        .iter()
        .map(|p| absolute_display(p))
        .collect::<Vec<_>>()
        .join(", ");
    let dir = app::prepare_out(&out, source, default_location, opt)?;
    let pool = app::pool(opt.jobs)?;
    let pb = app::progress(opt.quiet, scs.len() as u64);
    pb.set_message("simulating");
    let results: Vec<RunResult> = pool
        .install(|| {
            scs.par_iter()
                .map(|sc| {
                    let rel = format!("logs/{}", sc.name);
                    let rel = sc.output.csv.then_some(rel.as_str());
                    let r = app::run_logged(&dir, rel, sc, opt.log_format)
                        .map_err(|e| format!("{e:#}"))?
                        .map_err(|e| format!("{}: {e}", sc.file))?;
                    pb.inc(1);
                    Ok(r)
                })
                .collect::<Result<Vec<_>, String>>()
        })
        .map_err(|e| CliError::RunFailed(format!("a run was rejected: {e}")))?;
    let runs: Vec<&RunResult> = results.iter().collect();
    let figs = figures_of(&runs);
    pb.set_length(scs.len() as u64 + figs.len() as u64);
    let rendered = pool.install(|| app::render_all(&figs, &dir, &pb))?;
    for sc in &scs {
        dir.write(format!("scenarios/{}.toml", sc.name), &sc.source)?;
    }
    let window = results
        .first()
        .map_or((0.0, 0.0), |r| r.metrics.steady_window_s);
    let claims = report::verdict(&runs);
    let lqg = report::lqg_vs_arscr(&runs);
    let verdict = report::verdict_text_with(&claims, &lqg, window);
    dir.write("table.md", report::markdown_table(&runs))?;
    dir.write("table.csv", report::csv_table(&runs)?)?;
    dir.write(
        "table.txt",
        format!(
            "{}{}{}",
            report::text_table_wide(&runs),
            report::TABLE_NOTE,
            if claims.is_empty() { "" } else { &verdict }
        ),
    )?;
    let cmd = app::command_line();
    let notes = vec![format!(
        "{} scenario files run side by side: {}.",
        scs.len(),
        scs.iter()
            .map(|s| s.file.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    )];
    let mut sections = Vec::new();
    if !lqg.is_empty() {
        let items: String = lqg.iter().map(|l| format!("<li>{}</li>", esc(l))).collect();
        sections.push(Section {
            id: "lqg".into(),
            title: "LQG (not in paper) against ARSCR".into(),
            body: format!("<ul>{items}</ul>\n"),
        });
    }
    let title = format!("gantry — {} runs compared", scs.len());
    let html = report::html(&ReportInput {
        title: &title,
        command: &cmd,
        runs: &runs,
        claims: &claims,
        figures: &rendered,
        notes: &notes,
        sections: &sections,
    });
    dir.write("report.html", html)?;
    let final_dir = dir.commit()?;
    pb.finish_and_clear();
    let table = if args.wide {
        report::text_table_wide(&runs)
    } else {
        report::text_table(&runs)
    };
    say(&table)?;
    if !claims.is_empty() {
        say(&verdict)?;
    }
    say(report::table_note(args.wide).trim_end())?;
    let abs = crate::paper::absolute(&final_dir);
    say(&report::wrap(
        &format!(
            "Outputs in {}: table.md (and .csv, table.txt), logs/, figures/, scenarios/",
            abs.display()
        ),
        report::TERMINAL_COLUMNS,
    ))?;
    say(&format!("Report: {}", abs.join("report.html").display()))?;
    match app::run_failed(&runs) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

fn absolute_display(p: &Path) -> String {
    crate::paper::absolute(p).display().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_names_get_a_suffix() {
        assert_eq!(
            unique_names(&["a", "b", "a", "a", ""]),
            ["a", "b", "a-2", "a-3", "run"]
        );
        assert_eq!(unique_names(&["x-2", "x", "x"]), ["x-2", "x", "x-3"]);
    }
}
