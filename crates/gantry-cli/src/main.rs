//! `gantry`: model, simulate and control H-type (dual-drive) gantry stages.
//!
//! Exit codes: 0 success, 1 a run failed (diverged; the log up to the divergence is written)
//! or the outputs could not be written, 2 bad input (scenario or option; nothing is written).

// The doc comments below are clap's `--help` text, written for a terminal (`out/<name>`), not HTML.
#![allow(rustdoc::invalid_html_tags)]

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use gantry_cli::app::{self, LogFormat, RunOptions};
use gantry_cli::bench::Bench;
use gantry_cli::diag::{CliError, EXIT_OK};
use gantry_cli::say::complain;
use gantry_cli::scenario::Overrides;

/// Model, simulate and control H-type (dual-drive) gantry stages.
///
/// Start with `gantry paper`: it reproduces the experiment of the ARSCR paper (PD, CCC, RSCR
/// and ARSCR on the references S1 and S2) on the built-in bench and writes a table, figures
/// and an HTML report. `gantry example` prints a scenario file with every field explained.
///
/// Exit codes: 0 success; 1 a run failed (it diverged: the message says what and when, and the
/// log up to that point is written) or outputs could not be written; 2 bad input (missing or
/// invalid scenario, bad option: nothing is written).
#[derive(Debug, Parser)]
#[command(name = "gantry", version, about, long_about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the paper's experiment: six laws on S1 and S2 (20 s each), as printed and tuned.
    ///
    /// PD, CCC, RSCR, ARSCR (scenarios/paper/*.toml, built in), master-slave and LQG (not in
    /// the paper), each with the gains as printed (table 1) and with the tuned gains of
    /// scenarios/tuned/<bench>/<law>.toml (table 2), execute in parallel. Prints the
    /// comparison tables (max and RMS of e_s and e_x over the whole run and the steady-state
    /// window [10, 20] s, peak force, settling time) and a verdict on the paper's claims
    /// computed from it. Writes into the output folder: report.html (self-contained),
    /// table.md, table.csv, table.txt, logs/<run>.csv (or .parquet), figures/*.svg and *.png,
    /// scenarios/.
    /// The folder appears complete or not at all. An existing folder is replaced only when it
    /// is a previous gantry output holding nothing else (see --force).
    Paper {
        /// Output folder [default: out/paper].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Write even where the output folder holds files gantry did not write: the old folder
        /// is kept beside the new one as DIR.replaced-UNIXTIME, never deleted.
        #[arg(long)]
        force: bool,
        /// Worker threads for runs and figures [default: all cores].
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
        /// No progress bar (it is also hidden when stderr is not a terminal).
        #[arg(long, short = 'q')]
        quiet: bool,
        /// Shorten (or lengthen) every run to this many seconds, for a quick look; the
        /// steady-state window becomes the second half of the run.
        #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
        duration: Option<f64>,
        /// The simulated bench: `realistic` (every truth-plant effect on, the one-sample delay
        /// and encoder noise on) or `ideal` (the controllers' own model structure).
        #[arg(long, value_enum, default_value_t = Bench::Realistic)]
        bench: Bench,
        /// Folder of the fairly tuned gains, <bench>/<law>.toml for the six laws (written by
        /// `gantry tune`) [default: scenarios/tuned here, else the repository's].
        #[arg(long, value_name = "DIR")]
        tuned: Option<PathBuf>,
        /// Instead of the tables: the robust verdict over N draws of the plant (the six tuned
        /// laws on S1 and S2 per draw; ranges in docs/ASSUMPTIONS.md). Writes
        /// monte_carlo.csv, a summary, a figure and report.html [default out: out/paper-mc].
        #[arg(long, value_name = "N")]
        monte_carlo: Option<u64>,
        /// Seed of the Monte Carlo draws.
        #[arg(long, value_name = "S", default_value_t = gantry_cli::montecarlo::DEFAULT_SEED, requires = "monte_carlo")]
        seed: u64,
        /// Print every column of the tables (the default fits 100 columns).
        #[arg(long)]
        wide: bool,
        /// Format of the full-rate logs: `csv`, `parquet` or `none` (columns and units: docs/LOGS.md).
        #[arg(long, value_enum, default_value_t = LogFormat::Csv)]
        log_format: LogFormat,
    },
    /// Re-plot saved logs: one panel per signal, the runs overlaid in their controllers' colours.
    ///
    /// Reads gantry's logs (CSV or Parquet; columns and units in docs/LOGS.md, current or
    /// legacy names); the controller, and so the colour, comes from a Parquet log's metadata,
    /// else from the file name (paper-s1-arscr.csv, or the folder of a log.csv). Writes one figure, .svg or .png by the extension of --out
    /// [default: out/plot.png], replacing that file whole. Exit code 2 on a missing or bad log,
    /// an unknown signal or an empty time window (nothing is written).
    Plot {
        /// The logs.
        #[arg(required = true)]
        logs: Vec<PathBuf>,
        /// Signals to plot, comma-separated column names with or without unit suffix
        /// [default: e_s,e_x,u1,u2].
        #[arg(long, value_name = "LIST")]
        signals: Option<String>,
        /// Start of the time window, s [default: the first sample].
        #[arg(long, value_name = "T0", allow_negative_numbers = true)]
        from: Option<f64>,
        /// End of the time window, s [default: the last sample].
        #[arg(long, value_name = "T1", allow_negative_numbers = true)]
        to: Option<f64>,
        /// The figure file, .svg or .png [default: out/plot.png].
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// No closing line.
        #[arg(long, short = 'q')]
        quiet: bool,
    },
    /// Run several scenario files side by side: the comparison table, overlays and report.
    ///
    /// What `gantry paper` writes for the paper's runs, for any scenarios: the comparison table
    /// (and the verdict on the paper's claims when a reference has PD, CCC, RSCR and ARSCR),
    /// one figure per run, the overlays per reference (error envelopes, forces, estimates,
    /// V(t)), logs/<name>.csv, scenarios/ and report.html [default out: out/compare].
    Compare {
        /// The scenario files (TOML); runs on one reference are overlaid.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Output folder [default: out/compare]. An existing folder is replaced only when it
        /// is a previous gantry output holding nothing else (see --force).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Write even where the output folder holds files gantry did not write: the old folder
        /// is kept beside the new one as DIR.replaced-UNIXTIME, never deleted.
        #[arg(long)]
        force: bool,
        /// Worker threads for runs and figures [default: all cores].
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
        /// No progress bar and no notes.
        #[arg(long, short = 'q')]
        quiet: bool,
        /// Replace every scenario's duration_s, s.
        #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Print every column of the table (the default fits 100 columns).
        #[arg(long)]
        wide: bool,
        /// Format of the full-rate logs: `csv`, `parquet` or `none` (columns and units: docs/LOGS.md).
        #[arg(long, value_enum, default_value_t = LogFormat::Csv)]
        log_format: LogFormat,
    },
    /// Run one scenario file and write its log, table, figures and report.
    ///
    /// Writes into the output folder (default out/<scenario name>): log.csv, table.md,
    /// table.csv, figures/*.svg and *.png, report.html and a copy of the scenario. Exit code 1
    /// if the run diverges (the log up to the divergence is still written).
    Run {
        /// The scenario file (TOML; see `gantry example`).
        scenario: PathBuf,
        /// Output folder [default: out/<scenario name>]. An existing folder is replaced only
        /// when it is a previous gantry output holding nothing else (see --force).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Write even where the output folder holds files gantry did not write: the old folder
        /// is kept beside the new one as DIR.replaced-UNIXTIME, never deleted.
        #[arg(long)]
        force: bool,
        /// No progress bar and no notes.
        #[arg(long, short = 'q')]
        quiet: bool,
        /// Replace the scenario's duration_s, s.
        #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Worker threads for the figures [default: all cores].
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
        /// Format of the full-rate logs: `csv`, `parquet` or `none` (columns and units: docs/LOGS.md).
        #[arg(long, value_enum, default_value_t = LogFormat::Csv)]
        log_format: LogFormat,
    },
    /// Validate scenario files without running them.
    ///
    /// Prints one line per valid file; the first invalid one stops with a message naming the
    /// file, line, column, field and value (exit code 2).
    Check {
        /// Scenario files (TOML).
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// No notes.
        #[arg(long, short = 'q')]
        quiet: bool,
    },
    /// Identify the nine parameters ξ of a machine from its log.
    ///
    /// Reads a CSV log (gantry's own log by default, or any CSV with --columns), estimates
    /// m1, m2, mb, mh, B1, B2, A1, A2, kr by least squares on the design regressor with standard
    /// errors, 95 % intervals, the condition number and an identifiability verdict per parameter,
    /// and the frequency response of the common and differential modes. Writes identified.toml
    /// (a scenario with ξ0, ξmin, ξmax for ARSCR), report.md, estimates.csv and
    /// figures/validation.svg, figures/bode.svg (and .png). Exit code 2 on a bad log (nothing written).
    Identify {
        /// The log (CSV with a header row).
        log: PathBuf,
        /// Column mapping, key=column pairs: time, x1, x2 (encoder positions, m), u1, u2 (motor
        /// forces, N), h (end-effector offset, m; h=none if absent). Default: gantry's log,
        /// time=t,x1=x1_meas,x2=x2_meas,u1=u1,u2=u2,h=h.
        #[arg(long, value_name = "MAP")]
        columns: Option<String>,
        /// Output folder [default: out/identify-<log name>].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Cut-off of the zero-phase low-pass, Hz [default: 40].
        #[arg(long, value_name = "HZ")]
        cutoff: Option<f64>,
        /// Motor distance L_b, m [default: 0.8].
        #[arg(long, value_name = "M")]
        lb: Option<f64>,
        /// Also fit the width of the Coulomb feature tanh(v/w) (a 1-D nonlinear search).
        #[arg(long)]
        fit_coulomb_width: bool,
        /// No summary on stdout.
        #[arg(long, short = 'q')]
        quiet: bool,
    },
    /// Run a campaign: a sweep file's grid × Monte Carlo draws × base scenarios × controllers.
    ///
    /// Writes one table, a row per run (index, swept values, status, metrics), as
    /// DIR/results.csv and DIR/results.parquet, figures (DIR/figures/sweep_errors.svg/.png:
    /// e_s and e_x distributions per controller; sweep_sensitivity_FIELD: the objective against
    /// each swept field) and DIR/sensitivity.csv/.md (fields ranked by Spearman's ρ); or with
    /// --shard the slice's DIR/shard-IIII-of-NNNN.csv and .parquet for `gantry merge`. With --emit-slurm,
    /// writes Slurm job scripts instead (docs/cluster/).
    Sweep {
        /// The sweep file (TOML; see docs/cluster/README.md).
        sweep: PathBuf,
        /// Run one slice: I/N (runs with index % N == I), slurm (SLURM_ARRAY_TASK_ID and
        /// SLURM_ARRAY_TASK_COUNT) or k8s (JOB_COMPLETION_INDEX and GANTRY_SHARD_COUNT).
        #[arg(long, value_name = "I/N|slurm|k8s")]
        shard: Option<String>,
        /// Results folder [default: out/<sweep name>].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Worker threads [default: SLURM_CPUS_PER_TASK, else all cores]; with --emit-slurm the
        /// CPUs per task [default: 4].
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
        /// No progress bar and no summary.
        #[arg(long, short = 'q')]
        quiet: bool,
        /// Write DIR/sweep.sbatch, merge.sbatch and submit-slurm.sh instead of running.
        #[arg(long)]
        emit_slurm: bool,
        /// With --emit-slurm: the number of shards (array tasks) [default: min(runs, 10)].
        #[arg(long, value_name = "N", requires = "emit_slurm")]
        array: Option<usize>,
        /// Write the tables only: no figures and no sensitivity.csv (very large campaigns).
        #[arg(long)]
        no_figures: bool,
    },
    /// Merge the shard files of a campaign into one table, refusing an incomplete or mixed set.
    ///
    /// Writes FILE (results.csv) and results.parquet beside it, and the same figures and
    /// sensitivity.csv/.md as an unsharded `gantry sweep` into FILE's folder.
    Merge {
        /// Folders holding shard-*-of-*.csv or .parquet files (or the files themselves; a
        /// shard present as both is read from its CSV).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The table to write [default: <first DIR>/results.csv].
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// No summary.
        #[arg(long, short = 'q')]
        quiet: bool,
        /// Write the tables only: no figures and no sensitivity.csv.
        #[arg(long)]
        no_figures: bool,
    },
    /// Home and square the gantry from the scenario's initial (racked) state.
    ///
    /// One home switch per side (`[homing]`: switch positions, tolerance, home position,
    /// search speed): each side stops at its switch, then both move by the stored offsets.
    /// Writes summary.txt, homing.csv and figures/homing.svg|png (default out/<name>-home).
    Home {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Output folder [default: out/<scenario name>-home].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Write even where the output folder holds files gantry did not write (the old
        /// folder is kept as DIR.replaced-UNIXTIME).
        #[arg(long)]
        force: bool,
        /// No notes.
        #[arg(long, short = 'q')]
        quiet: bool,
    },
    /// The fault campaign: every injected fault × fault time × speed (S1, S2 at full and half
    /// amplitude) for every controller under the skew supervisor, on the realistic bench.
    ///
    /// Writes table.md (the worst time per law, fault and speed, with and without the
    /// supervisor), cases.csv (every case) and figures (skew vs limits, the stop profile)
    /// [default: out/faults].
    Faults {
        /// Output folder [default: out/faults].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Write even where the output folder holds files gantry did not write.
        #[arg(long)]
        force: bool,
        /// Only S1 and S2 at full amplitude, two fault times each (a quick look).
        #[arg(long)]
        quick: bool,
        /// No progress bar.
        #[arg(long, short = 'q')]
        quiet: bool,
    },
    /// Tune a law (or all six) for the scenario's bench by one procedure (docs/TUNING.md).
    ///
    /// Objective: the sum over the references of the steady-window RMS of e_s and e_x
    /// (--weights). Constraints, the same for every law: no divergence, time at the force limit,
    /// RMS force within the continuous rating, a chatter budget, and under every robustness
    /// variant (one extra sample of delay, masses ±20 % with friction ×2/×0.5, beam modes −20 %
    /// in frequency) the same limits and at most 3× the nominal objective. Writes the tuned
    /// scenario (FILE, or DIR/<law>.toml with --controller all) and a Markdown report beside it.
    /// Exit code 1 if a law meets not every constraint (its best candidate is still written).
    Tune {
        /// The scenario: bench, limits, sensors, steady window and starting gains.
        scenario: PathBuf,
        /// pd, ccc, master_slave, rscr, arscr, lqg or all [default: the scenario's].
        #[arg(long, value_name = "KIND")]
        controller: Option<String>,
        /// Output file, or folder with --controller all [default: out/tune/<scenario>-<law>.toml
        /// or out/tune/<scenario>/]. Only files gantry tune wrote are replaced.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Candidates the search evaluates (each one nominal run per reference).
        #[arg(long, value_name = "N", default_value_t = gantry_cli::tune::DEFAULT_BUDGET)]
        budget: usize,
        /// Best candidates that may get the full robustness check.
        #[arg(long, value_name = "N", default_value_t = gantry_cli::tune::DEFAULT_VERIFY)]
        verify: usize,
        /// Seed of the search (same seed, same output file).
        #[arg(long, value_name = "S", default_value_t = 1)]
        seed: u64,
        /// References of the objective, comma-separated.
        #[arg(long, value_name = "LIST", default_value = "s1,s2")]
        references: String,
        /// Weights SYNC,TRACK of RMS e_s and RMS e_x in the objective [default: 1,1].
        #[arg(long, value_name = "WS,WX")]
        weights: Option<String>,
        /// Put the scenario on this bench first, as `gantry paper --bench` [default: as in the
        /// scenario].
        #[arg(long, value_enum)]
        bench: Option<Bench>,
        /// Shorten every run to this many seconds (steady window: its second half).
        #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Worker threads [default: all cores].
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
        /// No progress bar and no summary.
        #[arg(long, short = 'q')]
        quiet: bool,
    },
    /// Print a fully commented scenario with every field, its unit and default.
    ///
    /// The output is itself a valid scenario: `gantry example > my.toml && gantry run my.toml`.
    Example {
        /// Print an identification experiment instead (for `gantry identify`): closed-loop-sine
        /// (the default), open-loop-skew-chirp; `list` names them with what each excites.
        #[arg(long, value_name = "NAME", num_args = 0..=1, default_missing_value = "closed-loop-sine")]
        identification: Option<String>,
    },
}

/// Fixes glibc's mmap threshold at 1 MB and its trim threshold at 4 MB. By default glibc raises
/// the mmap threshold to the largest block freed so far (up to 32 MB), after which the figures'
/// multi-MB pixmaps are carved from the heap arenas and their pages stay resident: `gantry
/// paper` peaked 7-9 MB higher, and higher with a longer `--duration`. Fixing it also fixes the
/// trim threshold at 128 kB, which made the Parquet sinks' zstd buffers fault back in at every
/// column chunk (+0.3 s of system time), hence 4 MB (docs/PERFORMANCE.md).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn fix_mmap_threshold() {
    // SAFETY: mallopt only sets allocator parameters; called before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 4 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn fix_mmap_threshold() {}

fn main() -> ExitCode {
    fix_mmap_threshold();
    gantry_cli::outdir::install_signal_cleanup();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Paper {
            out,
            force,
            jobs,
            quiet,
            duration,
            bench,
            tuned,
            monte_carlo,
            seed,
            wide,
            log_format,
        } => app::paper(
            &RunOptions {
                out,
                force,
                jobs,
                quiet,
                overrides: Overrides {
                    duration_s: duration,
                },
                bench,
                log_format,
            },
            &gantry_cli::paper::PaperArgs {
                tuned_dir: tuned,
                monte_carlo,
                seed,
                wide,
            },
        ),
        Command::Run {
            scenario,
            out,
            force,
            quiet,
            duration,
            jobs,
            log_format,
        } => app::run_file(
            &scenario,
            &RunOptions {
                out,
                force,
                jobs,
                quiet,
                overrides: Overrides {
                    duration_s: duration,
                },
                bench: Bench::Ideal,
                log_format,
            },
        ),
        Command::Plot {
            logs,
            signals,
            from,
            to,
            out,
            quiet,
        } => gantry_cli::plotlogs::plot_cmd(&gantry_cli::plotlogs::PlotArgs {
            logs,
            signals,
            from_s: from,
            to_s: to,
            out,
            quiet,
        }),
        Command::Compare {
            scenarios,
            out,
            force,
            jobs,
            quiet,
            duration,
            wide,
            log_format,
        } => gantry_cli::compare::compare(
            &scenarios,
            &RunOptions {
                out,
                force,
                jobs,
                quiet,
                overrides: Overrides {
                    duration_s: duration,
                },
                bench: Bench::Ideal,
                log_format,
            },
            &gantry_cli::compare::CompareArgs { wide },
        ),
        Command::Check { scenarios, quiet } => app::check(&scenarios, quiet),
        Command::Identify {
            log,
            columns,
            out,
            cutoff,
            lb,
            fit_coulomb_width,
            quiet,
        } => gantry_cli::identify::identify(&gantry_cli::identify::IdentifyOptions {
            log,
            columns,
            out,
            cutoff_hz: cutoff,
            lb_m: lb,
            fit_coulomb_width,
            quiet,
        }),
        Command::Example { identification } => match identification {
            Some(name) => gantry_cli::identify::example(&name),
            None => app::example(),
        },
        Command::Home {
            scenario,
            out,
            force,
            quiet,
        } => gantry_cli::homing::home_file(&scenario, out.as_deref(), force, quiet),
        Command::Faults {
            out,
            force,
            quick,
            quiet,
        } => gantry_cli::fault_campaign::faults_cmd(out.as_deref(), force, quick, quiet),
        Command::Sweep {
            sweep,
            shard,
            out,
            jobs,
            quiet,
            emit_slurm,
            array,
            no_figures,
        } => gantry_cli::campaign::sweep_cmd(
            &sweep,
            &gantry_cli::campaign::SweepArgs {
                shard,
                out,
                jobs,
                quiet,
                emit_slurm,
                array,
                no_figures,
            },
        ),
        Command::Tune {
            scenario,
            controller,
            out,
            budget,
            verify,
            seed,
            references,
            weights,
            bench,
            duration,
            jobs,
            quiet,
        } => gantry_cli::tune::tune_cmd(&gantry_cli::tune::TuneOptions {
            scenario,
            controller,
            out,
            budget,
            verify,
            seed,
            references,
            weights,
            bench,
            duration_s: duration,
            jobs,
            quiet,
        }),
        Command::Merge {
            dirs,
            out,
            quiet,
            no_figures,
        } => gantry_cli::campaign::merge_cmd(&dirs, out.as_deref(), quiet, !no_figures),
    };
    match result {
        Ok(()) => ExitCode::from(EXIT_OK),
        Err(e) => {
            report_error(&e);
            ExitCode::from(e.exit_code())
        }
    }
}

fn report_error(e: &CliError) {
    match e {
        CliError::BrokenPipe => {}
        CliError::Output(err) => complain(&format!("error: {err:#}")),
        other => complain(&format!("error: {other}")),
    }
}
