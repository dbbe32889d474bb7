//! `gantry tune`: every law tuned by the same procedure, under the same limits, for the
//! scenario's bench (`docs/TUNING.md`).
//!
//! Procedure, identical for every law:
//! 1. **Search** (argmin's particle swarm, seeded, candidates evaluated in parallel with rayon):
//!    a candidate costs one run per reference on the nominal bench; its cost is the objective
//!    plus a penalty per violated constraint ([`eval::penalised_cost`]). The scenario's own
//!    gains are one of the initial particles.
//! 2. **Verification**: the best nominal-feasible candidates, best first, in rounds of
//!    [`VERIFY_ROUND`], get the whole robustness set ([`eval::Variant`]); the best that meets
//!    every constraint is the result. If none does, the one with the smallest total violation
//!    is written and the report says so.

pub mod eval;
pub mod report;
pub mod space;

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::anyhow;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::particleswarm::{Particle, ParticleSwarm};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rand_xoshiro::rand_core::{RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

use crate::bench::Bench;
use crate::diag::{CliError, Diagnostic};
use crate::scenario::{load_str, ControllerKind, Overrides, Scenario};
use eval::{RunFigures, Variant, Weights};
use space::ParamDef;

/// First line of every file `gantry tune` writes: an existing file is only replaced when it
/// starts with this (a previous tune output), so user data is never overwritten.
pub const HEADER_MARK: &str = "# Tuned by gantry tune";

/// Particles of the swarm (one search iteration evaluates this many candidates in parallel).
pub const PARTICLES: usize = 8;

/// Candidates given the full robustness check per verification round.
pub const VERIFY_ROUND: usize = 4;

/// Default number of candidates of the search (nominal evaluations).
pub const DEFAULT_BUDGET: usize = 40;

/// Default number of candidates that may get the full robustness check.
pub const DEFAULT_VERIFY: usize = 8;

/// The options of `gantry tune`.
#[derive(Clone, Debug)]
pub struct TuneOptions {
    /// The scenario: its bench, limits, sensors, steady window and the starting gains.
    pub scenario: PathBuf,
    /// `pd`, `ccc`, `master_slave`, `rscr`, `arscr`, `lqg`, `all`, or `None` for the
    /// scenario's own controller.
    pub controller: Option<String>,
    /// Output file (one law) or folder (`all`).
    pub out: Option<PathBuf>,
    /// Candidates evaluated by the search (each = one nominal run per reference).
    pub budget: usize,
    /// Candidates that may get the full robustness check.
    pub verify: usize,
    /// Seed of the search.
    pub seed: u64,
    /// References, comma-separated (`s1,s2`).
    pub references: String,
    /// Objective weights `sync,track` (`1,1`).
    pub weights: Option<String>,
    /// Put the scenario on this bench first (as `gantry paper --bench`).
    pub bench: Option<Bench>,
    /// Replace the runs' length, s (the steady window becomes the second half).
    pub duration_s: Option<f64>,
    /// Worker threads (`None`: all cores).
    pub jobs: Option<usize>,
    /// No progress bar and no summary.
    pub quiet: bool,
}

/// Parses `--controller`: one law or `all`.
pub fn parse_laws(s: &str) -> Result<Vec<ControllerKind>, CliError> {
    if s == "all" {
        return Ok(space::LAWS.to_vec());
    }
    space::LAWS
        .iter()
        .find(|k| k.key() == s)
        .map(|k| vec![*k])
        .ok_or_else(|| {
            let keys: Vec<&str> = space::LAWS.iter().map(|k| k.key()).collect();
            CliError::BadOption(format!(
                "--controller {s:?}: not a law gantry tune can tune; use one of {} or all",
                keys.join(", ")
            ))
        })
}

/// Parses `--references`: a comma-separated list of `s1`, `s2` (no repeats).
pub fn parse_references(s: &str) -> Result<Vec<&'static str>, CliError> {
    let mut out: Vec<&'static str> = Vec::new();
    for part in s.split(',').map(str::trim) {
        let r = match part {
            "s1" => "s1",
            "s2" => "s2",
            other => {
                return Err(CliError::BadOption(format!(
                    "--references {s:?}: {other:?} is not a reference; use s1, s2 or s1,s2"
                )))
            }
        };
        if out.contains(&r) {
            return Err(CliError::BadOption(format!(
                "--references {s:?}: {r} is given twice"
            )));
        }
        out.push(r);
    }
    Ok(out)
}

/// Parses `--weights SYNC,TRACK`: two finite non-negative numbers, not both zero.
pub fn parse_weights(s: Option<&str>) -> Result<Weights, CliError> {
    let Some(s) = s else {
        return Ok(Weights::default());
    };
    let bad = |why: &str| CliError::BadOption(format!("--weights {s:?}: {why}"));
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        return Err(bad("expected two numbers SYNC,TRACK (e.g. 1,1)"));
    }
    let num = |p: &str| -> Result<f64, CliError> {
        p.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| bad(&format!("{p:?} is not a finite number >= 0")))
    };
    let w = Weights {
        sync: num(parts[0])?,
        track: num(parts[1])?,
    };
    if w.sync == 0.0 && w.track == 0.0 {
        return Err(bad("the weights must not both be 0"));
    }
    Ok(w)
}

/// Everything fixed for one law: the TOML the candidates are written into, per reference.
pub(crate) struct LawSetup {
    law: ControllerKind,
    space: &'static [ParamDef],
    /// The scenario with `[controller]` set to the law (the user's reference kept).
    table: toml::Table,
    /// The same, once per tuning reference.
    ref_tables: Vec<toml::Table>,
    file: String,
    stem: String,
    base_dir: PathBuf,
    start: Vec<f64>,
}

impl LawSetup {
    fn with_values(&self, t: &toml::Table, values: &[f64]) -> toml::Table {
        let mut t = t.clone();
        if let Some(c) = t.get_mut("controller").and_then(|c| c.as_table_mut()) {
            let sub = c
                .entry(self.law.key())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let Some(sub) = sub.as_table_mut() {
                space::write_values(sub, self.space, values);
            }
        }
        t
    }

    fn load(&self, t: &toml::Table) -> Result<Scenario, Box<Diagnostic>> {
        let text = toml::to_string(t).map_err(|e| {
            Box::new(Diagnostic::file_level(
                &self.file,
                format!("cannot write the candidate scenario: {e}"),
            ))
        })?;
        load_str(
            &self.file,
            &self.stem,
            &text,
            &self.base_dir,
            Overrides::default(),
        )
    }

    /// The candidate's scenario on each tuning reference.
    fn scenarios(&self, values: &[f64]) -> Result<Vec<Scenario>, String> {
        self.ref_tables
            .iter()
            .map(|t| self.load(&self.with_values(t, values)))
            .collect::<Result<_, _>>()
            .map_err(|d| d.message)
    }

    /// The runs `(reference index, variant)` of `values`, in parallel; a candidate the
    /// scenario rejects fails every run.
    fn runs(&self, values: &[f64], jobs: &[(usize, Variant)], pb: &ProgressBar) -> Vec<RunFigures> {
        let scs = match self.scenarios(values) {
            Ok(s) => s,
            Err(e) => {
                pb.inc(jobs.len() as u64);
                return rejected(&self.ref_tables, jobs, &e);
            }
        };
        jobs.par_iter()
            .map(|(i, v)| {
                let r = eval::run_variant(&scs[*i], *v);
                pb.inc(1);
                r
            })
            .collect()
    }

    /// The search's runs of a candidate: nominal on every reference, and the screened
    /// variants on the first.
    fn search_jobs(&self) -> Vec<(usize, Variant)> {
        let mut j: Vec<(usize, Variant)> = (0..self.ref_tables.len())
            .map(|i| (i, Variant::Nominal))
            .collect();
        j.extend(eval::SCREENED.iter().map(|v| (0, *v)));
        j
    }

    /// The verification's runs: every variant of `set` on every reference not yet run.
    fn verify_jobs(&self, set: &[Variant]) -> Vec<(usize, Variant)> {
        let done = self.search_jobs();
        let mut j = Vec::new();
        for i in 0..self.ref_tables.len() {
            for v in set {
                if !done.contains(&(i, *v)) {
                    j.push((i, *v));
                }
            }
        }
        j
    }
}

fn rejected(refs: &[toml::Table], jobs: &[(usize, Variant)], why: &str) -> Vec<RunFigures> {
    let mut out = Vec::new();
    for (i, v) in jobs {
        let reference = refs[*i]
            .get("reference")
            .and_then(|r| r.get("kind"))
            .and_then(|k| k.as_str())
            .unwrap_or("?")
            .to_uppercase();
        {
            out.push(RunFigures {
                reference: reference.clone(),
                variant: *v,
                failure: Some(format!("candidate rejected: {why}")),
                completed: 0.0,
                es_rms_m: f64::NAN,
                ex_rms_m: f64::NAN,
                peak_force_n: f64::NAN,
                at_limit_fraction: f64::NAN,
                rms_over_continuous: f64::NAN,
                chatter_rms_n: f64::NAN,
                chatter_budget_n: f64::NAN,
            });
        }
    }
    out
}

/// One evaluated candidate of the search.
#[derive(Clone, Debug)]
struct Record {
    values: Vec<f64>,
    cost: f64,
    runs: Vec<RunFigures>,
}

/// argmin's view of a law: the penalised nominal cost of a point in search coordinates.
struct SearchProblem<'a> {
    setup: &'a LawSetup,
    weights: Weights,
    pb: &'a ProgressBar,
    records: &'a Mutex<Vec<Record>>,
}

impl SearchProblem<'_> {
    fn evaluate(&self, x: &[f64]) -> f64 {
        let values: Vec<f64> = self
            .setup
            .space
            .iter()
            .zip(x)
            .map(|(d, &x)| d.decode(x))
            .collect();
        let runs = self.setup.runs(&values, &self.setup.search_jobs(), self.pb);
        let cost = eval::penalised_cost(&runs, self.weights);
        if let Ok(mut r) = self.records.lock() {
            r.push(Record { values, cost, runs });
        }
        cost
    }
}

impl CostFunction for SearchProblem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Self::Param) -> Result<Self::Output, argmin::core::Error> {
        Ok(self.evaluate(x))
    }
}

/// The result of tuning one law.
#[derive(Clone, Debug)]
pub struct LawResult {
    /// The law.
    pub law: ControllerKind,
    /// Its searched parameters.
    pub space: &'static [ParamDef],
    /// The scenario's own values (the starting point).
    pub start: Vec<f64>,
    /// Nominal runs of the starting point.
    pub start_runs: Vec<RunFigures>,
    /// The tuned values.
    pub values: Vec<f64>,
    /// Every run of the tuned values (nominal and robustness variants).
    pub runs: Vec<RunFigures>,
    /// Every constraint of the tuned values.
    pub checks: Vec<eval::Check>,
    /// Whether every constraint is met.
    pub met: bool,
    /// Candidates evaluated by the search.
    pub evaluations: usize,
    /// Candidates given the full robustness check.
    pub verified: usize,
    /// Swarm iterations after the initial population.
    pub iterations: u64,
    /// Simulation runs done for this law.
    pub runs_done: usize,
    /// Wall time, s.
    pub wall_s: f64,
    /// The tuned scenario file.
    pub scenario_text: String,
    /// The objective's weights.
    pub weights: Weights,
}

fn uniform(rng: &mut Xoshiro256PlusPlus) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

fn same(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// A verified candidate: met every constraint, its ranking key, values, runs and checks.
type Finalist = (bool, f64, Vec<f64>, Vec<RunFigures>, Vec<eval::Check>);

fn tune_law(setup: &LawSetup, opt: &Settings, pb: &ProgressBar) -> Result<LawResult, CliError> {
    let start_time = Instant::now();
    let dims = setup.space.len();
    let lo: Vec<f64> = setup.space.iter().map(|d| d.search_bounds().0).collect();
    let hi: Vec<f64> = setup.space.iter().map(|d| d.search_bounds().1).collect();
    let records = Mutex::new(Vec::<Record>::new());
    let problem = SearchProblem {
        setup,
        weights: opt.weights,
        pb,
        records: &records,
    };
    // The initial swarm: the scenario's own gains, then uniform points, all seeded.
    let n_particles = PARTICLES.min(opt.budget).max(1);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(opt.seed);
    let x0: Vec<f64> = setup
        .space
        .iter()
        .zip(&setup.start)
        .map(|(d, &v)| d.encode(v))
        .collect();
    let mut positions = vec![x0];
    let mut velocities = vec![vec![0.0; dims]];
    for _ in 1..n_particles {
        positions.push(
            (0..dims)
                .map(|i| lo[i] + uniform(&mut rng) * (hi[i] - lo[i]))
                .collect(),
        );
        velocities.push(
            (0..dims)
                .map(|i| 0.25 * (hi[i] - lo[i]) * (2.0 * uniform(&mut rng) - 1.0))
                .collect(),
        );
    }
    let costs: Vec<f64> = positions.par_iter().map(|x| problem.evaluate(x)).collect();
    let population: Vec<Particle<Vec<f64>, f64>> = positions
        .into_iter()
        .zip(velocities)
        .zip(costs)
        .map(|((x, v), c)| Particle::new(x, c, v))
        .collect();
    let planned = ((opt.budget.saturating_sub(n_particles)) / n_particles) as u64;
    let mut iterations = 0;
    if planned > 0 {
        let solver = ParticleSwarm::new((lo.clone(), hi.clone()), n_particles)
            .with_rng_generator(Xoshiro256PlusPlus::seed_from_u64(opt.seed ^ 0x9e37_79b9));
        iterations = Executor::new(problem, solver)
            .configure(|s| s.population(population).max_iters(planned))
            .run()
            .map_err(|e| CliError::RunFailed(format!("the search stopped: {e}")))
            .map(|r| r.state().get_iter())?;
    }
    let mut recs = records
        .into_inner()
        .map_err(|_| CliError::RunFailed("a candidate evaluation panicked".into()))?;
    let evaluations = recs.len();
    // The starting point's record (first of the initial population).
    let start_runs = recs
        .iter()
        .find(|r| same(&r.values, &setup.start_clamped()))
        .map(|r| r.runs.clone())
        .unwrap_or_default();
    // Best first; ties by the values, so the order does not depend on thread timing.
    recs.sort_by(|a, b| {
        a.cost.total_cmp(&b.cost).then_with(|| {
            a.values
                .iter()
                .zip(&b.values)
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        })
    });
    let mut unique: Vec<Record> = Vec::new();
    for r in recs {
        if !unique.iter().any(|u| same(&u.values, &r.values)) {
            unique.push(r);
        }
    }
    let feasible: Vec<&Record> = unique
        .iter()
        .filter(|r| {
            eval::checks(&r.runs, opt.weights)
                .iter()
                .all(eval::Check::met)
        })
        .collect();
    let pool: Vec<&Record> = if feasible.is_empty() {
        unique.iter().take(1).collect()
    } else {
        feasible.into_iter().take(opt.verify.max(1)).collect()
    };
    let scs0 = setup
        .scenarios(&setup.start_clamped())
        .map_err(|e| CliError::RunFailed(format!("{}: {e}", setup.file)))?;
    let verify_jobs = setup.verify_jobs(&Variant::set_for(&scs0[0]));
    let mut verified = 0usize;
    let mut best: Option<Finalist> = None;
    for round in pool.chunks(VERIFY_ROUND) {
        let results: Vec<Vec<RunFigures>> = round
            .par_iter()
            .map(|r| {
                let mut runs = r.runs.clone();
                runs.extend(setup.runs(&r.values, &verify_jobs, pb));
                runs
            })
            .collect();
        verified += round.len();
        for (r, runs) in round.iter().zip(results) {
            let cs = eval::checks(&runs, opt.weights);
            let met = cs.iter().all(eval::Check::met);
            let violation: f64 = cs.iter().map(eval::Check::violation).sum();
            // Met beats unmet; then the lower nominal cost (met) or the lower violation.
            let key = if met { r.cost } else { violation };
            let better = match &best {
                None => true,
                Some((bm, bk, ..)) => (met && !bm) || (met == *bm && key < *bk),
            };
            if better {
                best = Some((met, key, r.values.clone(), runs, cs));
            }
        }
        if best.as_ref().is_some_and(|b| b.0) {
            break;
        }
    }
    let (met, _, values, runs, checks) =
        best.ok_or_else(|| CliError::RunFailed("no candidate was evaluated".into()))?;
    let runs_done = evaluations * setup.search_jobs().len() + verified * verify_jobs.len();
    let mut res = LawResult {
        law: setup.law,
        space: setup.space,
        start: setup.start_clamped(),
        start_runs,
        values,
        runs,
        checks,
        met,
        evaluations,
        verified,
        iterations,
        runs_done,
        wall_s: start_time.elapsed().as_secs_f64(),
        scenario_text: String::new(),
        weights: opt.weights,
    };
    res.scenario_text = report::scenario_text(setup, &res, opt)?;
    Ok(res)
}

impl LawSetup {
    fn start_clamped(&self) -> Vec<f64> {
        self.space
            .iter()
            .zip(&self.start)
            .map(|(d, &v)| d.decode(d.encode(v)))
            .collect()
    }
}

/// The parsed options.
pub(crate) struct Settings {
    laws: Vec<ControllerKind>,
    references: Vec<&'static str>,
    weights: Weights,
    budget: usize,
    verify: usize,
    seed: u64,
    /// The command as a user would retype it (no `--out`, so outputs do not depend on where
    /// they are written).
    command: String,
    bench: Option<Bench>,
}

/// Largest `--budget` and `--verify` accepted.
pub const MAX_BUDGET: usize = 100_000;

fn settings(opt: &TuneOptions, own: ControllerKind) -> Result<Settings, CliError> {
    let laws = match &opt.controller {
        Some(s) => parse_laws(s)?,
        None => parse_laws(own.key()).map_err(|_| {
            CliError::BadOption(format!(
                "{}: controller.kind = {:?} has nothing to tune; pass --controller",
                opt.scenario.display(),
                own.key()
            ))
        })?,
    };
    let references = parse_references(&opt.references)?;
    let weights = parse_weights(opt.weights.as_deref())?;
    for (name, v) in [("--budget", opt.budget), ("--verify", opt.verify)] {
        if !(1..=MAX_BUDGET).contains(&v) {
            return Err(CliError::BadOption(format!(
                "{name} {v}: must be in 1..={MAX_BUDGET}"
            )));
        }
    }
    if let Some(d) = opt.duration_s {
        let max = crate::scenario::MAX_DURATION_S;
        if !(d.is_finite() && d > 0.0 && d <= max) {
            return Err(CliError::BadOption(format!(
                "--duration {d}: must be in (0, {max}] s"
            )));
        }
    }
    crate::app::check_jobs(opt.jobs)?;
    let mut command = format!(
        "gantry tune {} --controller {}",
        opt.scenario.display(),
        opt.controller.as_deref().unwrap_or(own.key())
    );
    if let Some(b) = opt.bench {
        command.push_str(&format!(" --bench {}", b.label()));
    }
    if let Some(d) = opt.duration_s {
        command.push_str(&format!(" --duration {d}"));
    }
    command.push_str(&format!(
        " --budget {} --verify {} --seed {} --references {} --weights {},{}",
        opt.budget,
        opt.verify,
        opt.seed,
        references.join(","),
        weights.sync,
        weights.track
    ));
    Ok(Settings {
        laws,
        references,
        weights,
        budget: opt.budget,
        verify: opt.verify,
        seed: opt.seed,
        command,
        bench: opt.bench,
    })
}

/// Puts the scenario's TOML on `bench` exactly as [`Bench::apply`] does to a loaded scenario.
fn apply_bench(t: &mut toml::Table, bench: Bench) {
    if bench != Bench::Realistic {
        return;
    }
    let mut truth = toml::Table::new();
    truth.insert("preset".into(), "realistic".into());
    t.insert("truth".into(), toml::Value::Table(truth));
    let sim = t
        .entry("sim")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let Some(sim) = sim.as_table_mut() {
        sim.insert("computation_delay".into(), true.into());
    }
    let sensors = t
        .entry("sensors")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let Some(s) = sensors.as_table_mut() {
        if s.get("ideal").and_then(|v| v.as_bool()) != Some(true) {
            s.insert(
                "noise_std_m".into(),
                toml::Value::Float(gantry_sim::REALISTIC_NOISE_STD_M),
            );
        }
    }
}

/// The scenario's table with `[controller]` holding `law` only (its preset, guard and own
/// sub-table kept; the other laws' sub-tables dropped).
fn law_table(src: &toml::Table, law: ControllerKind) -> toml::Table {
    let mut t = src.clone();
    let old = t
        .get("controller")
        .and_then(|c| c.as_table())
        .cloned()
        .unwrap_or_default();
    let mut c = toml::Table::new();
    c.insert("kind".into(), law.key().into());
    for key in ["preset", "guard", law.key()] {
        if let Some(v) = old.get(key) {
            c.insert(key.into(), v.clone());
        }
    }
    t.insert("controller".into(), toml::Value::Table(c));
    t
}

fn located(file: &str, e: impl std::fmt::Display) -> CliError {
    CliError::BadInput(Box::new(Diagnostic::file_level(file, e.to_string())))
}

/// The files one law's result goes to.
fn out_paths(opt: &TuneOptions, sc: &Scenario, s: &Settings) -> Vec<(ControllerKind, PathBuf)> {
    let stem = opt
        .scenario
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| sc.name.clone());
    if s.laws.len() == 1 && opt.controller.as_deref() != Some("all") {
        let p = opt.out.clone().unwrap_or_else(|| {
            PathBuf::from("out/tune").join(format!("{stem}-{}.toml", s.laws[0].key()))
        });
        vec![(s.laws[0], p)]
    } else {
        let dir = opt
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("out/tune").join(&stem));
        s.laws
            .iter()
            .map(|l| (*l, dir.join(format!("{}.toml", l.key()))))
            .collect()
    }
}

/// The report beside a tuned scenario file (`pd.toml` → `pd.md`).
pub fn report_path(scenario_file: &Path) -> PathBuf {
    scenario_file.with_extension("md")
}

/// Refuses to replace a file `gantry tune` did not write (exit code 2, nothing written).
fn check_replaceable(p: &Path) -> Result<(), CliError> {
    if p.is_dir() {
        return Err(CliError::BadOption(format!(
            "--out {}: is a folder; give a file (or --controller all for a folder)",
            p.display()
        )));
    }
    if p.exists() {
        let head = std::fs::read(p).unwrap_or_default();
        if !head.starts_with(HEADER_MARK.as_bytes()) {
            return Err(CliError::BadOption(format!(
                "{}: exists and was not written by gantry tune; not replaced (move it or \
                 choose another --out)",
                p.display()
            )));
        }
    }
    Ok(())
}

fn write_file(p: &Path, text: &str) -> Result<(), CliError> {
    if let Some(d) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d)
            .map_err(|e| CliError::Output(anyhow!("cannot create {}: {e}", d.display())))?;
    }
    gantry_campaign::write_atomic(p, text.as_bytes())
        .map_err(|e| CliError::Output(anyhow!("cannot write {}: {e}", p.display())))
}

fn progress(quiet: bool, len: u64) -> ProgressBar {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] {bar:32} {pos}/{len} runs, ETA {eta} {msg}",
    ) {
        pb.set_style(style);
    }
    pb
}

/// `gantry tune`: tunes the laws, writes each tuned scenario and its report, prints a summary.
/// Bad input (scenario, options, an output path holding someone else's file) is exit code 2
/// before anything runs or is written.
pub fn tune_cmd(opt: &TuneOptions) -> Result<(), CliError> {
    let results = tune(opt)?;
    if !opt.quiet {
        for (path, r) in &results {
            crate::say::say(&report::summary_line(r, path))?;
        }
    }
    let failed: Vec<&str> = results
        .iter()
        .filter(|(_, r)| !r.met)
        .map(|(_, r)| r.law.key())
        .collect();
    if !failed.is_empty() {
        return Err(CliError::RunFailed(format!(
            "no candidate met every constraint for: {} (the best found is written; see its \
             report)",
            failed.join(", ")
        )));
    }
    Ok(())
}

/// Tunes the laws of `opt` and writes their files; returns each result with its scenario path.
pub fn tune(opt: &TuneOptions) -> Result<Vec<(PathBuf, LawResult)>, CliError> {
    let file = opt.scenario.display().to_string();
    let sc = crate::scenario::load(&opt.scenario, Overrides::default())?;
    let s = settings(opt, sc.controller.kind())?;
    let mut table: toml::Table = toml::from_str(&sc.source).map_err(|e| located(&file, e))?;
    if let Some(b) = s.bench {
        apply_bench(&mut table, b);
    }
    if let Some(d) = opt.duration_s {
        table.insert("duration_s".into(), toml::Value::Float(d));
        let out = table
            .entry("output")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let Some(o) = out.as_table_mut() {
            o.insert(
                "steady_window_s".into(),
                toml::Value::Array(vec![toml::Value::Float(0.5 * d), toml::Value::Float(d)]),
            );
        }
    }
    let paths = out_paths(opt, &sc, &s);
    for (_, p) in &paths {
        check_replaceable(p)?;
        check_replaceable(&report_path(p))?;
    }
    let base_dir = opt
        .scenario
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let stem = opt
        .scenario
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scenario".into());
    // Every law's setup first: a scenario the chosen law rejects is bad input, found before
    // any run.
    let mut setups = Vec::new();
    for (law, _) in &paths {
        let space = space::space(*law).ok_or_else(|| {
            CliError::BadOption(format!("--controller {}: nothing to tune", law.key()))
        })?;
        let t = law_table(&table, *law);
        let ref_tables: Vec<toml::Table> = s
            .references
            .iter()
            .map(|r| {
                let mut t = t.clone();
                let mut rt = toml::Table::new();
                rt.insert("kind".into(), (*r).into());
                t.insert("reference".into(), toml::Value::Table(rt));
                t
            })
            .collect();
        let mut setup = LawSetup {
            law: *law,
            space,
            table: t,
            ref_tables,
            file: format!("{file} (controller.kind = \"{}\")", law.key()),
            stem: stem.clone(),
            base_dir: base_dir.clone(),
            start: Vec::new(),
        };
        let base = setup.load(&setup.table)?;
        setup.start = space::values_of(&base.controller, space);
        for t in &setup.ref_tables {
            let sc = setup.load(t)?;
            crate::run::preflight(&sc).map_err(|e| located(&setup.file, e))?;
        }
        setups.push(setup);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opt.jobs.unwrap_or(0))
        .build()
        .map_err(|e| CliError::Output(anyhow!("cannot start worker threads: {e}")))?;
    let n_refs = s.references.len() as u64;
    let n_search = n_refs + eval::SCREENED.len() as u64;
    let per_law = s.budget as u64 * n_search + s.verify as u64 * (5 * n_refs - n_search);
    let pb = progress(opt.quiet, per_law * setups.len() as u64);
    let mut out = Vec::new();
    for (setup, (_, path)) in setups.iter().zip(&paths) {
        pb.set_message(setup.law.label());
        let before = pb.position();
        let r = pool.install(|| tune_law(setup, &s, &pb))?;
        pb.set_position(before + per_law);
        write_file(path, &r.scenario_text)?;
        write_file(&report_path(path), &report::markdown(&r, &s))?;
        out.push((path.clone(), r));
    }
    pb.finish_and_clear();
    Ok(out)
}

/// Re-checks a stored tuned scenario: runs it on `references` under `variants` (nominal is
/// always included) and returns the runs and every constraint, exactly as the tuner judges a
/// candidate. `Err` when the file does not load (a located error).
pub fn recheck(
    path: &Path,
    references: &[&str],
    variants: &[Variant],
    weights: Weights,
) -> Result<(Vec<RunFigures>, Vec<eval::Check>), CliError> {
    let file = path.display().to_string();
    let sc = crate::scenario::load(path, Overrides::default())?;
    let table: toml::Table = toml::from_str(&sc.source).map_err(|e| located(&file, e))?;
    let mut jobs = Vec::new();
    for r in references {
        let mut t = table.clone();
        let mut rt = toml::Table::new();
        rt.insert("kind".into(), (*r).into());
        t.insert("reference".into(), toml::Value::Table(rt));
        let text = toml::to_string(&t).map_err(|e| located(&file, e))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let s = load_str(&file, &sc.name, &text, base, Overrides::default())?;
        for v in std::iter::once(Variant::Nominal).chain(variants.iter().copied()) {
            if !jobs.iter().any(|(a, b): &(Scenario, Variant)| {
                a.reference_label == s.reference_label && *b == v
            }) {
                jobs.push((s.clone(), v));
            }
        }
    }
    let runs: Vec<RunFigures> = jobs
        .par_iter()
        .map(|(s, v)| eval::run_variant(s, *v))
        .collect();
    let checks = eval::checks(&runs, weights);
    Ok((runs, checks))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny(dir: &Path, out: &str) -> TuneOptions {
        TuneOptions {
            scenario: dir.join("s1-pd.toml"),
            controller: Some("pd".into()),
            out: Some(dir.join(out)),
            budget: 3,
            verify: 1,
            seed: 5,
            references: "s1".into(),
            weights: None,
            bench: None,
            duration_s: Some(1.0),
            jobs: Some(2),
            quiet: true,
        }
    }

    fn scenario_dir() -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(
            d.path().join("s1-pd.toml"),
            include_str!("../../../../scenarios/paper/s1-pd.toml"),
        )
        .unwrap();
        d
    }

    #[test]
    fn same_seed_same_file_and_values_within_bounds() {
        let d = scenario_dir();
        let a = tune(&tiny(d.path(), "a.toml")).unwrap();
        let b = tune(&tiny(d.path(), "b.toml")).unwrap();
        let fa = std::fs::read(d.path().join("a.toml")).unwrap();
        let fb = std::fs::read(d.path().join("b.toml")).unwrap();
        assert_eq!(fa, fb);
        assert!(d.path().join("a.md").exists());
        let r = &a[0].1;
        assert_eq!(r.evaluations, 3);
        for (v, p) in r.values.iter().zip(r.space) {
            assert!(*v >= p.lo && *v <= p.hi, "{} = {v}", p.name);
        }
        assert_eq!(b[0].1.values, r.values);
        // The written file is a scenario that loads back to the tuned gains.
        let sc = crate::scenario::load(&d.path().join("a.toml"), Overrides::default()).unwrap();
        assert_eq!(space::values_of(&sc.controller, r.space), r.values);
        // A different seed searches elsewhere.
        let mut o = tiny(d.path(), "c.toml");
        o.seed = 6;
        o.budget = 4;
        let c = tune(&o).unwrap();
        assert_eq!(c[0].1.evaluations, 4);
    }

    #[test]
    fn a_bad_scenario_is_a_located_error_and_nothing_is_written() {
        let d = scenario_dir();
        std::fs::write(d.path().join("s1-pd.toml"), "[plant]\nm1_kg = -3\n").unwrap();
        let e = tune(&tiny(d.path(), "a.toml")).unwrap_err();
        assert_eq!(e.exit_code(), crate::diag::EXIT_BAD_INPUT);
        let m = e.to_string();
        assert!(
            m.contains("s1-pd.toml:2:") && m.contains("plant.m1_kg"),
            "{m}"
        );
        assert!(!d.path().join("a.toml").exists());
        let mut o = tiny(d.path(), "a.toml");
        o.controller = Some("pid".into());
        std::fs::write(d.path().join("s1-pd.toml"), "").unwrap();
        assert_eq!(
            tune(&o).unwrap_err().exit_code(),
            crate::diag::EXIT_BAD_INPUT
        );
        // A file gantry tune did not write is never replaced.
        std::fs::write(d.path().join("a.toml"), "mine").unwrap();
        let e = tune(&tiny(d.path(), "a.toml")).unwrap_err();
        assert!(e.to_string().contains("not written by gantry tune"), "{e}");
        assert_eq!(std::fs::read(d.path().join("a.toml")).unwrap(), b"mine");
    }

    #[test]
    fn a_bad_controller_is_named_with_the_choices() {
        let e = parse_laws("pid").unwrap_err();
        assert_eq!(e.exit_code(), crate::diag::EXIT_BAD_INPUT);
        let m = e.to_string();
        assert!(
            m.contains("--controller \"pid\"") && m.contains("master_slave"),
            "{m}"
        );
        assert!(parse_laws("open_loop").is_err());
        assert_eq!(parse_laws("all").unwrap().len(), 6);
        assert_eq!(parse_laws("lqg").unwrap(), vec![ControllerKind::Lqg]);
    }

    #[test]
    fn references_and_weights_are_checked() {
        assert_eq!(parse_references("s1,s2").unwrap(), vec!["s1", "s2"]);
        assert!(parse_references("s1,s1").is_err());
        assert!(parse_references("s3")
            .unwrap_err()
            .to_string()
            .contains("\"s3\""));
        assert_eq!(parse_weights(Some("2, 0.5")).unwrap().sync, 2.0);
        assert!(parse_weights(Some("0,0")).is_err());
        assert!(parse_weights(Some("1")).is_err());
        assert!(parse_weights(Some("nan,1")).is_err());
    }

    #[test]
    fn the_realistic_bench_in_toml_is_the_bench_of_gantry_paper() {
        let src = include_str!("../../../../scenarios/paper/s1-pd.toml");
        let dir = Path::new(".");
        let mut applied = load_str("a", "a", src, dir, Overrides::default()).unwrap();
        Bench::Realistic.apply(&mut applied);
        let mut t: toml::Table = toml::from_str(src).unwrap();
        apply_bench(&mut t, Bench::Realistic);
        let text = toml::to_string(&t).unwrap();
        let written = load_str("b", "b", &text, dir, Overrides::default()).unwrap();
        assert_eq!(written.sim, applied.sim);
        assert_eq!(written.controller, applied.controller);
    }
}
