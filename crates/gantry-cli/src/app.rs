//! The subcommands: `paper`, `run`, `check`, `example`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::diag::{CliError, Diagnostic};
use crate::figures;
use crate::outdir::{OutOptions, Owner, StagedDir};
use crate::plot::Figure;
use crate::report::{self, RenderedFigure, ReportInput};
use crate::run::{self, RunResult};
use crate::say::{note, say};
use crate::scenario::{self, Overrides, Scenario};

/// The fully commented example scenario printed by `gantry example`.
pub const EXAMPLE: &str = include_str!("example.toml");

/// The paper's eight runs, built in (the same files as `scenarios/paper/`).
pub const PAPER_SCENARIOS: [(&str, &str); 8] = [
    (
        "s1-pd.toml",
        include_str!("../../../scenarios/paper/s1-pd.toml"),
    ),
    (
        "s1-ccc.toml",
        include_str!("../../../scenarios/paper/s1-ccc.toml"),
    ),
    (
        "s1-rscr.toml",
        include_str!("../../../scenarios/paper/s1-rscr.toml"),
    ),
    (
        "s1-arscr.toml",
        include_str!("../../../scenarios/paper/s1-arscr.toml"),
    ),
    (
        "s2-pd.toml",
        include_str!("../../../scenarios/paper/s2-pd.toml"),
    ),
    (
        "s2-ccc.toml",
        include_str!("../../../scenarios/paper/s2-ccc.toml"),
    ),
    (
        "s2-rscr.toml",
        include_str!("../../../scenarios/paper/s2-rscr.toml"),
    ),
    (
        "s2-arscr.toml",
        include_str!("../../../scenarios/paper/s2-arscr.toml"),
    ),
];

/// Default output folder of `gantry paper`.
pub const DEFAULT_PAPER_OUT: &str = "out/paper";

/// Options shared by the commands that run something.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output folder (`None`: the command's default).
    pub out: Option<PathBuf>,
    /// Worker threads (`None`: all cores).
    pub jobs: Option<usize>,
    /// No progress bar, no notes.
    pub quiet: bool,
    /// Overrides applied to every scenario.
    pub overrides: Overrides,
    /// `--force`: write even where the output folder holds something gantry did not write; the
    /// old folder is kept beside the new one, never deleted.
    pub force: bool,
    /// Bench of `gantry paper` (ignored by the other commands).
    pub bench: crate::bench::Bench,
    /// Format of the full-rate logs (`--log-format`).
    pub log_format: LogFormat,
}

/// Format of the full-rate run logs (`--log-format`); columns and units in docs/LOGS.md.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    /// CSV, one row per sample, shortest round-trip numbers.
    #[default]
    Csv,
    /// Parquet: the CSV's columns as doubles, zstd, bounded row groups, units in the metadata.
    Parquet,
    /// No log file (tables, figures and report only).
    None,
}

impl LogFormat {
    /// File extension of the format.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Csv | Self::None => "csv",
            Self::Parquet => "parquet",
        }
    }
}

/// Most worker threads `--jobs` accepts.
pub const MAX_JOBS: usize = 256;

/// Memory one run holds until its outputs are written, bytes, whatever its duration: the logs
/// stream to disk while it runs (`gantry_sim::Sink`), the figures keep a min/max pair per bucket
/// (2 × 2000 rows of 304 B, and their columns), the metrics a few sums and at most
/// `7 × 2 × 4096` settling candidates of 24 B. Rounded up (docs/PERFORMANCE.md has the
/// measured peaks).
pub const MEMORY_BYTES_PER_RUN: u64 = 8_000_000;
/// Disk a CSV log row takes at most in practice, bytes (the paper's logs average 503 B).
pub const CSV_BYTES_PER_ROW: u64 = 560;
/// Disk a Parquet log row takes at most in practice, bytes (the paper's logs average 152 B).
pub const PARQUET_BYTES_PER_ROW: u64 = 200;
/// Disk the figures, tables and report of one run take at most in practice, bytes.
pub const FIGURE_BYTES_PER_RUN: u64 = 8_000_000;

/// A progress bar on stderr, hidden when quiet or not a terminal.
pub fn progress(quiet: bool, len: u64) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) =
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:32} {pos}/{len} {msg}")
    {
        pb.set_style(style);
    }
    pb
}

/// The worker pool of `--jobs` (all cores when `None`).
pub fn pool(jobs: Option<usize>) -> Result<rayon::ThreadPool, CliError> {
    check_jobs(jobs)?;
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(|e| CliError::Output(anyhow!("cannot start worker threads: {e}")))
}

/// `--jobs` must be in `1..=MAX_JOBS` (exit code 2 otherwise).
pub fn check_jobs(jobs: Option<usize>) -> Result<(), CliError> {
    match jobs {
        Some(0) => Err(CliError::BadOption("--jobs 0: must be at least 1".into())),
        Some(n) if n > MAX_JOBS => Err(CliError::BadOption(format!(
            "--jobs {n}: at most {MAX_JOBS} worker threads (this machine has {} cores; more \
             threads than cores only cost memory)",
            std::thread::available_parallelism().map_or(1, |n| n.get())
        ))),
        _ => Ok(()),
    }
}

/// `--duration` must be in `(0, MAX_DURATION_S]` (exit code 2, named as the option).
pub fn check_overrides(ov: &Overrides) -> Result<(), CliError> {
    if let Some(d) = ov.duration_s {
        let max = scenario::MAX_DURATION_S;
        if !(d.is_finite() && d > 0.0 && d <= max) {
            return Err(CliError::BadOption(format!(
                "--duration {d}: must be in (0, {max}] s"
            )));
        }
    }
    Ok(())
}

/// Bytes as people read them (`1.2 GB`).
fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.0} kB", b / 1e3)
    }
}

/// Environment variable that caps the memory gantry plans for, MB (for containers whose
/// `/proc/meminfo` shows the host's memory, and for tests).
pub const MEMORY_BUDGET_ENV: &str = "GANTRY_MEMORY_BUDGET_MB";

/// Memory gantry may plan for, bytes: the kernel's `MemAvailable` (Linux), capped by
/// [`MEMORY_BUDGET_ENV`] when set; `None` when neither is known.
fn available_memory() -> Option<u64> {
    let budget = std::env::var(MEMORY_BUDGET_ENV)
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .map(|mb| mb.saturating_mul(1_000_000));
    let kernel = kernel_available_memory();
    match (budget, kernel) {
        (Some(b), Some(k)) => Some(b.min(k)),
        (b, k) => b.or(k),
    }
}

fn kernel_available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Disk the outputs of `scenarios` need, bytes: each run's figures, tables and report, and its
/// log in `format` when the scenario writes one (`output.csv`; none with [`LogFormat::None`]).
pub fn disk_estimate(scenarios: &[&Scenario], format: LogFormat) -> u64 {
    let per_row = match format {
        LogFormat::Csv => CSV_BYTES_PER_ROW,
        LogFormat::Parquet => PARQUET_BYTES_PER_ROW,
        LogFormat::None => 0,
    };
    scenarios
        .iter()
        .map(|s| {
            let n = s.sim.n_intervals() + 1;
            let rows = if s.output.csv {
                n / u64::from(s.output.csv_every.max(1)) + 1
            } else {
                0
            };
            rows.saturating_mul(per_row) + FIGURE_BYTES_PER_RUN
        })
        .fold(0, u64::saturating_add)
}

/// Refuses up front (exit code 2) a set of runs whose memory or disk needs, estimated from the
/// sample counts, exceed what this machine has free (logs counted as CSV; see
/// [`check_resources_for`]).
pub fn check_resources(scenarios: &[&Scenario], out: &Path) -> Result<(), CliError> {
    check_resources_for(scenarios, out, LogFormat::Csv)
}

/// [`check_resources`] with the logs written in `format` (none for [`LogFormat::None`]).
pub fn check_resources_for(
    scenarios: &[&Scenario],
    out: &Path,
    format: LogFormat,
) -> Result<(), CliError> {
    let samples: Vec<u64> = scenarios.iter().map(|s| s.sim.n_intervals() + 1).collect();
    let total: u64 = samples.iter().sum();
    let mem = (scenarios.len() as u64).saturating_mul(MEMORY_BYTES_PER_RUN);
    if let Some(avail) = available_memory() {
        if mem > avail / 10 * 9 {
            return Err(CliError::BadOption(format!(
                "the run(s) would need about {} of memory ({} run(s), ~{} per run, {} samples \
                 in all), and this machine has {} available. Run fewer at once",
                human_bytes(mem),
                scenarios.len(),
                human_bytes(MEMORY_BYTES_PER_RUN),
                total,
                human_bytes(avail)
            )));
        }
    }
    let disk = disk_estimate(scenarios, format);
    let mut probe = out.to_path_buf();
    while !probe.exists() {
        match probe.parent() {
            Some(p) if !p.as_os_str().is_empty() => probe = p.to_path_buf(),
            _ => {
                probe = PathBuf::from(".");
                break;
            }
        }
    }
    if let Ok(free) = fs4::available_space(&probe) {
        if disk > free {
            let logs = match format {
                LogFormat::Csv => format!("CSV logs ~{CSV_BYTES_PER_ROW} B per row"),
                LogFormat::Parquet => format!("Parquet logs ~{PARQUET_BYTES_PER_ROW} B per row"),
                LogFormat::None => "no logs".to_string(),
            };
            return Err(CliError::BadOption(format!(
                "the outputs would need about {} of disk ({} run(s); {logs}), and {} has {} \
                 free. Thin the logs (output.csv_every), turn them off (output.csv = false or \
                 --log-format none), shorten the runs, or choose another --out",
                human_bytes(disk),
                scenarios.len(),
                probe.display(),
                human_bytes(free)
            )));
        }
    }
    Ok(())
}

fn print_notes(sc: &Scenario, quiet: bool) {
    if !quiet {
        for n in &sc.notes {
            note(&format!("{}: {n}", sc.file));
        }
    }
}

/// The command line as typed (for reports and manifests).
pub fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

/// Prepares the output folder before any work; prints what was cleaned up.
pub fn prepare_out(
    out: &Path,
    source: String,
    default_location: bool,
    opt: &RunOptions,
) -> Result<StagedDir, CliError> {
    let dir = StagedDir::prepare(
        out,
        Owner {
            command: command_line(),
            source,
        },
        OutOptions {
            force: opt.force,
            default_location,
        },
    )?;
    if !opt.quiet {
        for n in dir.notes() {
            note(n);
        }
    }
    Ok(dir)
}

/// Renders figures in parallel: SVG into memory and file, PNG to file. The largest figures
/// (most pixels) are started first and handed out one at a time, so no thread is left with a
/// large figure at the end while the other idles; the result is in the order of `figs`.
pub fn render_all(
    figs: &[Figure],
    dir: &StagedDir,
    pb: &ProgressBar,
) -> anyhow::Result<Vec<RenderedFigure>> {
    let mut order: Vec<usize> = (0..figs.len()).collect();
    order.sort_by_key(|&i| {
        let (w, h) = figs[i].size_px();
        std::cmp::Reverse(u64::from(w) * u64::from(h))
    });
    let mut done: Vec<(usize, RenderedFigure)> = order
        .par_iter()
        .with_max_len(1)
        .map(|&i| {
            let f = &figs[i];
            pb.set_message(format!("figure {}", f.name));
            let svg = f.to_svg()?;
            dir.write(format!("figures/{}.svg", f.name), &svg)?;
            // The PNG from the same SVG text (not drawn a second time).
            dir.with_file(format!("figures/{}.png", f.name), |png| {
                crate::plot::write_png_file(&svg, png).map_err(|e| anyhow!("{}: {e}", f.name))
            })?;
            pb.inc(1);
            Ok((
                i,
                RenderedFigure {
                    title: f.title.clone(),
                    name: f.name.clone(),
                    svg,
                },
            ))
        })
        .collect::<anyhow::Result<_>>()?;
    done.sort_by_key(|(i, _)| *i);
    Ok(done.into_iter().map(|(_, r)| r).collect())
}

/// Runs `sc`, streaming its full-rate log to `rel` (every `csv_every`-th sample) in the staging
/// folder as it runs; `rel` without extension, the format's is added. `None`: no log file.
pub fn run_logged(
    dir: &StagedDir,
    rel: Option<&str>,
    sc: &Scenario,
    format: LogFormat,
) -> anyhow::Result<Result<RunResult, String>> {
    let every = u64::from(sc.output.csv_every.max(1));
    let Some(rel) = rel.filter(|_| format != LogFormat::None) else {
        return Ok(run::run(sc));
    };
    let rel = format!("{rel}.{}", format.extension());
    let (file, path) = dir.with_file(&rel, |p| {
        let f =
            std::fs::File::create(p).with_context(|| format!("cannot write {}", p.display()))?;
        Ok((f, p.to_path_buf()))
    })?;
    let cannot = || format!("cannot write {}", path.display());
    match format {
        LogFormat::Csv | LogFormat::None => {
            let mut sink = gantry_sim::Every::new(gantry_sim::CsvSink::new(file), every);
            let r = run::run_into(sc, &mut sink);
            sink.inner.finish().with_context(cannot)?;
            Ok(r)
        }
        LogFormat::Parquet => {
            let mut sink = gantry_sim::Every::new(gantry_sim::ParquetSink::new(file), every);
            let r = run::run_into(sc, &mut sink);
            sink.inner.finish().with_context(cannot)?;
            Ok(r)
        }
    }
}

/// The divergence messages of the runs as one run-failed error, `None` when none diverged.
pub fn run_failed(results: &[&RunResult]) -> Option<CliError> {
    let msgs: Vec<&str> = results
        .iter()
        .filter_map(|r| r.divergence.as_deref())
        .collect();
    if msgs.is_empty() {
        None
    } else {
        Some(CliError::RunFailed(msgs.join("\n")))
    }
}

/// `gantry paper`: the paper's experiment in two tables (gains as printed, fairly tuned) with
/// their verdicts, figures and report, or its Monte Carlo campaign ([`crate::paper`]).
pub fn paper(opt: &RunOptions, args: &crate::paper::PaperArgs) -> Result<(), CliError> {
    crate::paper::paper(opt, args)
}

/// `gantry run`: one scenario file.
pub fn run_file(path: &Path, opt: &RunOptions) -> Result<(), CliError> {
    check_jobs(opt.jobs)?;
    check_overrides(&opt.overrides)?;
    if let Some(out) = &opt.out {
        crate::outdir::check_out_path(out)?;
    }
    let sc = scenario::load(path, opt.overrides)?;
    print_notes(&sc, opt.quiet);
    let default_location = opt.out.is_none();
    let out = opt
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&sc.name));
    crate::run::preflight(&sc).map_err(|e| {
        CliError::from(Diagnostic::file_level(
            &sc.file,
            format!("rejected by the simulator: {e}"),
        ))
    })?;
    check_resources_for(&[&sc], &out, opt.log_format)?;
    let source = std::fs::canonicalize(path)
        .unwrap_or_else(|_| path.to_path_buf())
        .display()
        .to_string();
    let dir = prepare_out(&out, source, default_location, opt)?;
    let pool = pool(opt.jobs)?;
    let figs_n = 4u64;
    let pb = progress(opt.quiet, 1 + figs_n);
    pb.set_message(format!("simulating {}", sc.name));
    let log_rel = sc.output.csv.then_some("log");
    let r = run_logged(&dir, log_rel, &sc, opt.log_format)?.map_err(|e| {
        CliError::from(Diagnostic::file_level(
            &sc.file,
            format!("rejected by the simulator: {e}"),
        ))
    })?;
    pb.inc(1);
    let figs = if sc.output.figures {
        figures::for_single_run(&r)
    } else {
        Vec::new()
    };
    pb.set_length(1 + figs.len() as u64);
    let refs = [&r];
    let rendered = pool.install(|| render_all(&figs, &dir, &pb))?;
    dir.write("scenario.toml", &sc.source)?;
    let table = report::text_table(&refs);
    dir.write("table.md", report::markdown_table(&refs))?;
    dir.write("table.csv", report::csv_table(&refs)?)?;
    if sc.output.report {
        let cmd = command_line();
        let html = report::html(&ReportInput {
            title: &format!("gantry — {}", sc.name),
            command: &cmd,
            runs: &refs,
            claims: &[],
            figures: &rendered,
            notes: &[],
            sections: &[],
        });
        dir.write("report.html", html)?;
    }
    let final_dir = dir.commit()?;
    pb.finish_and_clear();
    say(&format!("{table}{}", report::table_note(false).trim_end()))?;
    let abs = crate::paper::absolute(&final_dir);
    say(&format!("Outputs in {}", abs.display()))?;
    if sc.output.report {
        say(&format!("Report: {}", abs.join("report.html").display()))?;
    }
    match run_failed(&refs) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// `gantry check`: validates scenario files without running them.
pub fn check(paths: &[PathBuf], quiet: bool) -> Result<(), CliError> {
    for p in paths {
        let sc = scenario::load(p, Overrides::default())?;
        print_notes(&sc, quiet);
        crate::run::preflight(&sc).map_err(|e| {
            CliError::from(Diagnostic::file_level(
                &sc.file,
                format!("rejected by the simulator: {e}"),
            ))
        })?;
        say(&format!(
            "ok: {}: {} on {}, {} s at Ts = {} s ({} samples), steady window [{}, {}] s",
            sc.file,
            sc.controller.kind().label(),
            sc.reference_label,
            sc.sim.duration_s,
            sc.sim.ts_s,
            sc.sim.n_intervals() + 1,
            sc.steady_window_s.0,
            sc.steady_window_s.1
        ))?;
    }
    Ok(())
}

/// `gantry example`: prints the commented example scenario.
pub fn example() -> Result<(), CliError> {
    say(EXAMPLE.trim_end_matches('\n'))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper bench's `--duration 600 --log-format none` case was refused: "the outputs
    /// would need about 8.2 GB of disk (12 run(s); CSV logs ...)" — the logs it does not write
    /// were counted as CSV.
    #[test]
    fn paper_600_s_without_logs_needs_no_log_disk() {
        let ov = Overrides {
            duration_s: Some(600.0),
        };
        let sc = scenario::load_str("s1", "s1", PAPER_SCENARIOS[3].1, Path::new("."), ov).unwrap();
        assert!(sc.output.csv);
        let runs = vec![&sc; 12];
        assert_eq!(
            disk_estimate(&runs, LogFormat::None),
            12 * FIGURE_BYTES_PER_RUN
        );
        let csv = disk_estimate(&runs, LogFormat::Csv);
        let parquet = disk_estimate(&runs, LogFormat::Parquet);
        assert!(csv > 8_000_000_000, "{csv}");
        assert!(
            parquet < csv / 2 && parquet > 12 * FIGURE_BYTES_PER_RUN,
            "{parquet}"
        );
    }
}
