//! The per-sample log (one `Copy` row per sample, preallocated) and its CSV writer.

use std::io::Write;
use std::path::Path;

use gantry_core::params::XI_NAMES;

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

/// Number of CSV columns.
pub const N_COLUMNS: usize = 39;

/// CSV header names, in column order (`xi_hat_<name>` for the nine `ξ̂` entries).
pub const CSV_HEADER: [&str; N_COLUMNS] = [
    "t",
    "x1",
    "x2",
    "x",
    "theta",
    "h",
    "v1",
    "v2",
    "x_ref",
    "v_ref",
    "e_s",
    "e_x",
    "u1",
    "u2",
    "x1_meas",
    "x2_meas",
    "v1_est",
    "v2_est",
    "u1_unsat",
    "u2_unsat",
    "d1",
    "d2",
    "f_h",
    "lyapunov",
    "lambda",
    "epsilon_eff",
    "xi_hat_m1",
    "xi_hat_m2",
    "xi_hat_mb",
    "xi_hat_mh",
    "xi_hat_B1",
    "xi_hat_B2",
    "xi_hat_A1",
    "xi_hat_A2",
    "xi_hat_kr",
    "e_tool",
    "tool_defl",
    "eta_bend",
    "eta_tors",
];

// The header's ξ̂ names follow the core's XI_NAMES.
const _: () = assert!(XI_NAMES.len() == 9);

impl Sample {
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

    /// One column by its [`CSV_HEADER`] name, or `None` for an unknown name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = CSV_HEADER.iter().position(|&c| c == name)?;
        Some(self.samples.iter().map(|s| s.values()[j]).collect())
    }

    /// Writes the log as CSV (header [`CSV_HEADER`], one row per sample, shortest round-trip
    /// decimal form of each `f64`).
    pub fn write_csv<W: Write>(&self, w: W) -> Result<(), csv::Error> {
        let mut wtr = csv::WriterBuilder::new().from_writer(w);
        wtr.write_record(CSV_HEADER)?;
        let mut buf = String::with_capacity(32);
        for s in &self.samples {
            for v in s.values() {
                buf.clear();
                use std::fmt::Write as _;
                // Writing to a String cannot fail.
                let _ = write!(buf, "{v}");
                wtr.write_field(buf.as_bytes())?;
            }
            wtr.write_record(None::<&[u8]>)?;
        }
        wtr.flush()?;
        Ok(())
    }

    /// Writes the log as CSV to a file (created or truncated).
    pub fn write_csv_path(&self, path: impl AsRef<Path>) -> Result<(), csv::Error> {
        let f = std::fs::File::create(path)?;
        self.write_csv(std::io::BufWriter::new(f))
    }
}
