//! The per-sample log (one `Copy` row per sample) and its columns: names with units, the
//! legacy unit-less names, which a controller may not have (`docs/LOGS.md` lists them).

use std::io::Write;
use std::path::Path;

use gantry_core::params::XI_NAMES;

use crate::csv_sink::CsvSink;
use crate::sink::{RunInfo, Sink};

/// One logged sample at `t = k·Ts`: the true state at the sample, what the controller measured,
/// and the command applied on `[t_k, t_{k+1})`. All SI.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Time `t = k·Ts`, s.
    pub t: f64,
    /// True position of motor 1, m.
    pub x1: f64,
    /// True position of motor 2, m.
    pub x2: f64,
    /// True beam midpoint `x = (x1 + x2)/2`, m.
    pub x: f64,
    /// True beam rotation `θ = (x2 − x1)/L_b`, rad.
    pub theta: f64,
    /// End-effector offset along the beam, m.
    pub h: f64,
    /// True velocity of motor 1, m/s.
    pub v1: f64,
    /// True velocity of motor 2, m/s.
    pub v2: f64,
    /// Reference `x_d(t)`, m.
    pub x_ref: f64,
    /// Reference velocity `ẋ_d(t)`, m/s.
    pub v_ref: f64,
    /// Synchronous error `e_s = x1 − x2` (true), m.
    pub e_s: f64,
    /// Tracking error `e_x = (x1 + x2)/2 − x_d` (true), m.
    pub e_x: f64,
    /// Force applied to motor 1 on `[t_k, t_{k+1})` (held, delayed, saturated), N.
    pub u1: f64,
    /// Force applied to motor 2 on `[t_k, t_{k+1})`, N.
    pub u2: f64,
    /// Measured position of motor 1 (quantized, noisy), m.
    pub x1_meas: f64,
    /// Measured position of motor 2, m.
    pub x2_meas: f64,
    /// Velocity estimate of motor 1 given to the controller, m/s.
    pub v1_est: f64,
    /// Velocity estimate of motor 2, m/s.
    pub v2_est: f64,
    /// Motor 1 command before saturation computed at this sample (controller's `u_unsat`,
    /// or the open-loop force), N; NaN if the controller does not report it.
    pub u1_unsat: f64,
    /// Motor 2 command before saturation, N.
    pub u2_unsat: f64,
    /// Disturbance force on motor 1 at the sample, N.
    pub d1: f64,
    /// Disturbance force on motor 2 at the sample, N.
    pub d2: f64,
    /// Force along the beam on the end-effector at the sample, N (the force the ideal Y axis
    /// exerts when `h(t)` is prescribed).
    pub f_h: f64,
    /// Controller's Lyapunov function `V`, NaN if it has none.
    pub lyapunov: f64,
    /// Controller's decay rate `λ`, 1/s; NaN if it has none.
    pub lambda: f64,
    /// ARSCR/RSCR effective `ε` of inequality (27) with the capped robust gain, W; NaN if the
    /// controller has none.
    pub epsilon_eff: f64,
    /// Controller's parameter estimate `ξ̂` (units of `XI_UNITS`); NaN if it has none.
    pub xi_hat: [f64; 9],
    /// Tool point's x deflection from the beam modes, `Σφ_j(h)·η_j`, m (0 on a rigid beam).
    pub tool_defl: f64,
    /// Bending mode coordinate `η_b` (mid-span x deflection), m; 0 when the mode is off.
    pub eta_bend: f64,
    /// Torsion mode coordinate `η_t` (tool-point x deflection at mid-span), m; 0 when off.
    pub eta_tors: f64,
}

/// Number of log columns.
pub const N_COLUMNS: usize = 39;

/// One log column: its name (with its unit), the unit-less name earlier versions wrote, its
/// unit, whether a controller may not have it, and what it is. `docs/LOGS.md` lists the same.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Column {
    /// Name in the header, ending in its unit (`x1_m`, `u1_n`).
    pub name: &'static str,
    /// Name in logs written before the units were added (`x1`, `u1`); still accepted on reading.
    pub legacy: &'static str,
    /// Unit, as written in the Parquet field metadata and in `docs/LOGS.md`.
    pub unit: &'static str,
    /// A controller signal that not every controller has: left out of a log whose first sample
    /// has it NaN.
    pub optional: bool,
}

const fn col(name: &'static str, legacy: &'static str, unit: &'static str) -> Column {
    Column {
        name,
        legacy,
        unit,
        optional: false,
    }
}

const fn opt(name: &'static str, legacy: &'static str, unit: &'static str) -> Column {
    Column {
        name,
        legacy,
        unit,
        optional: true,
    }
}

/// Every log column, in column order ([`Sample::values`]).
pub const COLUMNS: [Column; N_COLUMNS] = [
    col("t_s", "t", "s"),
    col("x1_m", "x1", "m"),
    col("x2_m", "x2", "m"),
    col("x_m", "x", "m"),
    col("theta_rad", "theta", "rad"),
    col("h_m", "h", "m"),
    col("v1_mps", "v1", "m/s"),
    col("v2_mps", "v2", "m/s"),
    col("x_ref_m", "x_ref", "m"),
    col("v_ref_mps", "v_ref", "m/s"),
    col("e_s_m", "e_s", "m"),
    col("e_x_m", "e_x", "m"),
    col("u1_n", "u1", "N"),
    col("u2_n", "u2", "N"),
    col("x1_meas_m", "x1_meas", "m"),
    col("x2_meas_m", "x2_meas", "m"),
    col("v1_est_mps", "v1_est", "m/s"),
    col("v2_est_mps", "v2_est", "m/s"),
    opt("u1_unsat_n", "u1_unsat", "N"),
    opt("u2_unsat_n", "u2_unsat", "N"),
    col("d1_n", "d1", "N"),
    col("d2_n", "d2", "N"),
    col("f_h_n", "f_h", "N"),
    opt("lyapunov_j", "lyapunov", "J"),
    opt("lambda_per_s", "lambda", "1/s"),
    opt("epsilon_eff_w", "epsilon_eff", "W"),
    opt("xi_hat_m1_kg", "xi_hat_m1", "kg"),
    opt("xi_hat_m2_kg", "xi_hat_m2", "kg"),
    opt("xi_hat_mb_kg", "xi_hat_mb", "kg"),
    opt("xi_hat_mh_kg", "xi_hat_mh", "kg"),
    opt("xi_hat_B1_nspm", "xi_hat_B1", "N·s/m"),
    opt("xi_hat_B2_nspm", "xi_hat_B2", "N·s/m"),
    opt("xi_hat_A1_n", "xi_hat_A1", "N"),
    opt("xi_hat_A2_n", "xi_hat_A2", "N"),
    opt("xi_hat_kr_nmprad", "xi_hat_kr", "N·m/rad"),
    col("e_tool_m", "e_tool", "m"),
    col("tool_defl_m", "tool_defl", "m"),
    col("eta_bend_m", "eta_bend", "m"),
    col("eta_tors_m", "eta_tors", "m"),
];

/// Header names, in column order (every column; a log leaves out the optional ones its
/// controller does not have).
pub const CSV_HEADER: [&str; N_COLUMNS] = {
    let mut h = [""; N_COLUMNS];
    let mut i = 0;
    while i < N_COLUMNS {
        h[i] = COLUMNS[i].name;
        i += 1;
    }
    h
};

/// The unit-less header of logs written by earlier versions, in the same order.
pub const LEGACY_HEADER: [&str; N_COLUMNS] = {
    let mut h = [""; N_COLUMNS];
    let mut i = 0;
    while i < N_COLUMNS {
        h[i] = COLUMNS[i].legacy;
        i += 1;
    }
    h
};

/// Index of a column by its name, new (`x1_m`) or legacy (`x1`).
pub fn column_index(name: &str) -> Option<usize> {
    COLUMNS
        .iter()
        .position(|c| c.name == name || c.legacy == name)
}

/// Which columns a log carries, as a bit set over [`COLUMNS`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ColumnSet(u64);

impl ColumnSet {
    /// Every column.
    pub const ALL: Self = Self((1u64 << N_COLUMNS) - 1);

    /// Every column, except the optional ones that are NaN in `first` (the controller does not
    /// have them: PD, CCC and master-slave have no `V`, `λ`, `ε` or `ξ̂`).
    pub fn for_first_sample(first: &Sample) -> Self {
        let v = first.values();
        let mut bits = Self::ALL.0;
        for (i, c) in COLUMNS.iter().enumerate() {
            if c.optional && v[i].is_nan() {
                bits &= !(1u64 << i);
            }
        }
        Self(bits)
    }

    /// Whether column `i` (index into [`COLUMNS`]) is in the set.
    pub fn contains(self, i: usize) -> bool {
        i < N_COLUMNS && self.0 & (1u64 << i) != 0
    }

    /// Indices of the columns in the set, in column order.
    pub fn indices(self) -> impl Iterator<Item = usize> {
        (0..N_COLUMNS).filter(move |&i| self.contains(i))
    }
}

// The header's ξ̂ names follow the core's XI_NAMES.
const _: () = assert!(XI_NAMES.len() == 9);

impl Sample {
    /// The fields that come from `Controller::signals()`: NaN in every sample of a run whose
    /// sinks all say they do not read them ([`crate::sink::Sink::needs_signals`]).
    pub const SIGNAL_FIELDS: [&'static str; 6] = [
        "u1_unsat",
        "u2_unsat",
        "lyapunov",
        "lambda",
        "epsilon_eff",
        "xi_hat",
    ];

    /// The row's values in [`CSV_HEADER`] order.
    pub fn values(&self) -> [f64; N_COLUMNS] {
        let x = &self.xi_hat;
        [
            self.t,
            self.x1,
            self.x2,
            self.x,
            self.theta,
            self.h,
            self.v1,
            self.v2,
            self.x_ref,
            self.v_ref,
            self.e_s,
            self.e_x,
            self.u1,
            self.u2,
            self.x1_meas,
            self.x2_meas,
            self.v1_est,
            self.v2_est,
            self.u1_unsat,
            self.u2_unsat,
            self.d1,
            self.d2,
            self.f_h,
            self.lyapunov,
            self.lambda,
            self.epsilon_eff,
            x[0],
            x[1],
            x[2],
            x[3],
            x[4],
            x[5],
            x[6],
            x[7],
            x[8],
            self.tool_error(),
            self.tool_defl,
            self.eta_bend,
            self.eta_tors,
        ]
    }

    /// The sample whose [`Sample::values`] are `v` (`e_tool`, index 35, is derived and not read).
    pub fn from_values(v: &[f64; N_COLUMNS]) -> Self {
        let mut xi_hat = [0.0; 9];
        xi_hat.copy_from_slice(&v[26..35]);
        Self {
            t: v[0],
            x1: v[1],
            x2: v[2],
            x: v[3],
            theta: v[4],
            h: v[5],
            v1: v[6],
            v2: v[7],
            x_ref: v[8],
            v_ref: v[9],
            e_s: v[10],
            e_x: v[11],
            u1: v[12],
            u2: v[13],
            x1_meas: v[14],
            x2_meas: v[15],
            v1_est: v[16],
            v2_est: v[17],
            u1_unsat: v[18],
            u2_unsat: v[19],
            d1: v[20],
            d2: v[21],
            f_h: v[22],
            lyapunov: v[23],
            lambda: v[24],
            epsilon_eff: v[25],
            xi_hat,
            tool_defl: v[36],
            eta_bend: v[37],
            eta_tors: v[38],
        }
    }

    /// Tool-point error in x, `x + h·sinθ + tool_defl − x_d` (true), m: where the end-effector's
    /// tool is, against where the reference puts it (on the beam's midline at `x_d`).
    pub fn tool_error(&self) -> f64 {
        self.x + self.h * self.theta.sin() + self.tool_defl - self.x_ref
    }

    /// Motor tracking errors `x_i − x_d` (true), m.
    pub fn motor_errors(&self) -> [f64; 2] {
        [self.x1 - self.x_ref, self.x2 - self.x_ref]
    }
}

/// The log of a run: samples in time order, plus what produced them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimLog {
    /// Sample period, s.
    pub ts_s: f64,
    /// Name of the controller (`Controller::name`), or `"open-loop"`.
    pub controller: &'static str,
    /// The samples, `samples[k].t = k·Ts`.
    pub samples: Vec<Sample>,
}

impl SimLog {
    /// An empty log with room for `capacity` samples (no reallocation while running).
    pub fn with_capacity(ts_s: f64, controller: &'static str, capacity: usize) -> Self {
        Self {
            ts_s,
            controller,
            samples: Vec::with_capacity(capacity),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True when nothing was logged.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The samples.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// One column by its name ([`CSV_HEADER`] or the legacy name), or `None` for an unknown name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = column_index(name)?;
        Some(self.samples.iter().map(|s| s.values()[j]).collect())
    }

    /// Writes the log as CSV through [`crate::csv_sink::CsvSink`] (header of unit-named
    /// columns, the controller's absent columns left out, shortest round-trip numbers).
    pub fn write_csv<W: Write>(&self, w: W) -> std::io::Result<()> {
        let mut sink = CsvSink::new(w);
        sink.start(&RunInfo {
            ts_s: self.ts_s,
            controller: self.controller,
            planned_samples: self.samples.len() as u64,
        });
        for s in &self.samples {
            sink.push(s);
        }
        sink.finish().map(|_| ())
    }

    /// Writes the log as CSV to a file (created or truncated).
    pub fn write_csv_path(&self, path: impl AsRef<Path>) -> std::io::Result<()> {
        self.write_csv(std::fs::File::create(path)?)
    }
}
