//! The `gantry sweep` and `gantry merge` commands: this crate's scenario loading and running
//! as a [`gantry_campaign::Engine`], and the thin command functions around the campaign
//! library (which holds the sweep, shard, merge and Slurm logic).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use gantry_campaign::exec::{self, RunOptions};
use gantry_campaign::shard::{jobs_from, Shard};
use gantry_campaign::slurm::SlurmPlan;
use gantry_campaign::{
    CampaignError, Engine, Located, Outcome, Problem, ScenarioText, Status, Sweep, Table,
};

use crate::diag::{CliError, Diagnostic};
use crate::run::{preflight, run_for_metrics};
use crate::say::say;
use crate::scenario::{load_str, Overrides, Scenario};
use crate::sweepfig;

/// The metric columns of a campaign table, SI units in the names: maximum and RMS of the
/// synchronous error `e_s` and the tracking error `e_x` over the whole run and over the
/// steady-state window (`ss_`), peak and RMS motor force, settling time.
pub const METRIC_COLUMNS: [&str; 11] = [
    "e_s_max_m",
    "e_s_rms_m",
    "e_x_max_m",
    "e_x_rms_m",
    "ss_e_s_max_m",
    "ss_e_s_rms_m",
    "ss_e_x_max_m",
    "ss_e_x_rms_m",
    "peak_force_n",
    "rms_force_n",
    "settle_s",
];

/// Scenarios loaded with [`load_str`] and run with [`run_for_metrics`], keeping only the metrics.
#[derive(Clone, Copy, Debug, Default)]
pub struct CliEngine;

/// Loads a campaign's scenario text with its duration override; errors become located problems.
pub(crate) fn load(t: &ScenarioText<'_>) -> Result<Scenario, Problem> {
    let ov = Overrides {
        duration_s: t.duration_s,
    };
    load_str(t.file, t.default_name, t.src, t.base_dir, ov).map_err(|d| Problem {
        field: d.field,
        message: d.message,
        span: d.span,
    })
}

impl Engine for CliEngine {
    fn metric_columns(&self) -> Vec<String> {
        METRIC_COLUMNS.iter().map(|s| s.to_string()).collect()
    }

    fn check(&self, t: &ScenarioText<'_>) -> Result<(), Problem> {
        let sc = load(t)?;
        preflight(&sc).map_err(|message| Problem {
            field: None,
            message,
            span: None,
        })
    }

    fn run(&self, t: &ScenarioText<'_>) -> Result<Outcome, Problem> {
        let sc = load(t)?;
        let r = run_for_metrics(&sc).map_err(|message| Problem {
            field: None,
            message,
            span: None,
        })?;
        let m = &r.metrics;
        let (es, ex, ss_es, ss_ex) = (m.es_whole(), m.ex_whole(), m.es_steady(), m.ex_steady());
        Ok(Outcome {
            status: if r.divergence.is_some() {
                Status::Diverged
            } else {
                Status::Ok
            },
            diverged_at_s: r.diverged_at_s,
            metrics: vec![
                es.max_abs,
                es.rms,
                ex.max_abs,
                ex.rms,
                ss_es.max_abs,
                ss_es.rms,
                ss_ex.max_abs,
                ss_ex.rms,
                m.peak_force_n(),
                m.rms_force_n(),
                m.settle_s(),
            ],
        })
        // `r` (log and trace) is dropped here: a campaign keeps metrics only.
    }
}

/// Renders a campaign's located problem like a scenario diagnostic.
pub fn diagnostic(l: Located) -> Diagnostic {
    Diagnostic {
        file: l.file,
        span: l.span,
        field: l.field,
        message: l.message,
        help: l.help,
        source: l.source,
    }
}

fn cli_error(e: CampaignError) -> CliError {
    match e {
        CampaignError::BadInput(l) => CliError::BadInput(Box::new(diagnostic(*l))),
        CampaignError::BadOption(m) => CliError::BadOption(m),
        CampaignError::Output(m) => CliError::Output(anyhow!(m)),
    }
}

/// Options of `gantry sweep`.
#[derive(Clone, Debug, Default)]
pub struct SweepArgs {
    /// `--shard I/N | slurm | k8s`.
    pub shard: Option<String>,
    /// `--out DIR` (default `out/<sweep name>`).
    pub out: Option<PathBuf>,
    /// `--jobs N`.
    pub jobs: Option<usize>,
    /// `--quiet`.
    pub quiet: bool,
    /// `--emit-slurm`: write job scripts instead of running.
    pub emit_slurm: bool,
    /// `--array N`: number of shards of the emitted job array.
    pub array: Option<usize>,
    /// `--no-figures`: write the tables only.
    pub no_figures: bool,
}

fn env_var(k: &str) -> Option<String> {
    std::env::var(k).ok()
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// `gantry sweep`: runs a campaign (or one shard), or writes its Slurm job scripts.
pub fn sweep_cmd(path: &Path, a: &SweepArgs) -> Result<(), CliError> {
    let sweep = Sweep::load(path).map_err(|l| cli_error(CampaignError::BadInput(l)))?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&sweep.name));
    let engine = CliEngine;
    let jobs = jobs_from(a.jobs, &env_var).map_err(cli_error)?;
    if a.emit_slurm {
        if a.shard.is_some() {
            return Err(CliError::BadOption(
                "--emit-slurm and --shard: the job script chooses the shards".into(),
            ));
        }
        let array = a.array.unwrap_or_else(|| sweep.run_count().clamp(1, 10));
        Shard::new(0, array, &format!("--array {array}")).map_err(cli_error)?;
        let mut plan = SlurmPlan {
            name: format!("gantry-{}", sweep.name),
            gantry: absolute(&std::env::current_exe().map_err(|e| anyhow!(e))?)
                .display()
                .to_string(),
            sweep: absolute(path).display().to_string(),
            out: absolute(&out).display().to_string(),
            array,
            cpus: a.jobs.unwrap_or(4),
            total_runs: sweep.run_count(),
            pilot_run_s: 0.0,
        };
        plan.check(&out).map_err(cli_error)?;
        sweep.check_all(&engine).map_err(|l| cli_error(l.into()))?;
        for i in sweep.pilot_indices() {
            let t0 = Instant::now();
            sweep
                .engine_run(&engine, &sweep.point(i))
                .map_err(|l| cli_error(l.into()))?;
            plan.pilot_run_s = plan.pilot_run_s.max(t0.elapsed().as_secs_f64());
        }
        plan.write(&out).map_err(cli_error)?;
        let msg = format!(
            "wrote {d}/sweep.sbatch, {d}/merge.sbatch, {d}/submit-slurm.sh: {} runs in {array} \
             shards, {} CPUs each, time limit {} (slowest pilot run {:.3} s)\nsubmit with: bash \
             {d}/submit-slurm.sh   (the table appears as {d}/results.csv)",
            plan.total_runs,
            plan.cpus,
            plan.time_limit(),
            plan.pilot_run_s,
            d = out.display()
        );
        return say(&msg);
    }
    let shard = a
        .shard
        .as_deref()
        .map(|s| Shard::parse(s, &env_var))
        .transpose()
        .map_err(cli_error)?;
    exec::check_output(&out, shard).map_err(cli_error)?;
    // A shard's rows are a slice: figures come from the merged table.
    let figures = shard.is_none() && !a.no_figures;
    if figures {
        sweepfig::check_outputs(&out).map_err(cli_error)?;
    }
    let t0 = Instant::now();
    let table = exec::run_campaign(
        &sweep,
        &engine,
        &RunOptions {
            shard,
            jobs,
            progress: !a.quiet,
        },
    )
    .map_err(cli_error)?;
    let wall_s = t0.elapsed().as_secs_f64();
    if figures {
        write_figures(&out, &table, &sweep.name, a.quiet)?;
    }
    let written = exec::write_output(&out, &sweep, shard, &table).map_err(cli_error)?;
    if !a.quiet {
        let (n, ok, div, err) = exec::summary(&table);
        let msg = format!(
            "{n} runs ({ok} ok, {div} diverged, {err} error) in {wall_s:.1} s on {jobs} threads → {}",
            written.display()
        );
        say(&msg)?;
    }
    Ok(())
}

/// Draws the figures and the sensitivity ranking of `table` into `dir` ([`sweepfig`]) and says
/// what was written and what was skipped (unless `quiet`).
pub fn write_figures(dir: &Path, table: &Table, name: &str, quiet: bool) -> Result<(), CliError> {
    let f = sweepfig::build(table, name).map_err(|e| CliError::Output(anyhow!(e)))?;
    let files = sweepfig::write(dir, &f, name).map_err(cli_error)?;
    if !quiet {
        let figs = f.figures.len();
        let mut msg = format!(
            "{figs} figure{} (SVG and PNG) in {}, fields ranked in {}",
            if figs == 1 { "" } else { "s" },
            dir.join(sweepfig::FIGURES_DIR).display(),
            files
                .iter()
                .find(|p| p.ends_with(sweepfig::SENSITIVITY_CSV))
                .map_or_else(String::new, |p| p.display().to_string())
        );
        for s in &f.skipped {
            msg.push_str(&format!("\nskipped: {s}"));
        }
        say(&msg)?;
    }
    Ok(())
}

/// `gantry merge`: combines shard files into one table (default `<first DIR>/results.csv`) and,
/// with `figures`, writes the same figures as an unsharded run into the table's folder.
pub fn merge_cmd(
    inputs: &[PathBuf],
    out: Option<&Path>,
    quiet: bool,
    figures: bool,
) -> Result<(), CliError> {
    let (h, table) = gantry_campaign::merge_dirs(inputs).map_err(cli_error)?;
    let out = match out {
        Some(o) => o.to_path_buf(),
        None => {
            let first = &inputs[0];
            let dir = if first.is_dir() {
                first.clone()
            } else {
                first.parent().map(Path::to_path_buf).unwrap_or_default()
            };
            dir.join(exec::RESULTS_FILE)
        }
    };
    if out.exists() && !std::fs::read(&out).is_ok_and(|b| b.starts_with(b"run,")) {
        return Err(CliError::BadOption(format!(
            "--out {}: exists and is not a table gantry wrote; move it away or choose another",
            out.display()
        )));
    }
    let pq = exec::parquet_beside(&out);
    exec::check_parquet_output(&pq).map_err(cli_error)?;
    let dir = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    if figures {
        sweepfig::check_outputs(&dir).map_err(cli_error)?;
    }
    std::fs::create_dir_all(&dir).map_err(|e| anyhow!("cannot create {}: {e}", dir.display()))?;
    if figures {
        write_figures(&dir, &table, &h.sweep, quiet)?;
    }
    exec::write_parquet(&pq, &table).map_err(cli_error)?;
    let bytes = table.to_csv().map_err(|e| anyhow!(e))?;
    gantry_campaign::write_atomic(&out, &bytes)
        .map_err(|e| anyhow!("cannot write {}: {e}", out.display()))?;
    if !quiet {
        let msg = format!(
            "merged {} shards of sweep {} ({} runs) → {} (and {})",
            h.shard.count,
            h.sweep,
            table.rows.len(),
            out.display(),
            pq.display()
        );
        say(&msg)?;
    }
    Ok(())
}
