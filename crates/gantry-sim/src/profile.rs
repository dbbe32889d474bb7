//! Force profiles (open-loop inputs, end-effector force, deterministic disturbances), force
//! tables read from CSV, and disturbance models.

use std::f64::consts::PI;
use std::path::Path;

use crate::error::{ConfigError, TableError};

/// A force as a function of time, N. Evaluated at any time (sub-steps included).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum ForceProfile {
    /// No force.
    #[default]
    Zero,
    /// A constant force, N.
    Constant {
        /// Force, N.
        force_n: f64,
    },
    /// `before_n` until `t_s`, `after_n` from `t_s` on (inclusive).
    Step {
        /// Step time, s.
        t_s: f64,
        /// Force before the step, N.
        before_n: f64,
        /// Force from the step on, N.
        after_n: f64,
    },
    /// `offset + A·sin(2πf·t + φ)`.
    Sine {
        /// Amplitude `A`, N.
        amplitude_n: f64,
        /// Frequency `f`, Hz. Range: ≥ 0.
        frequency_hz: f64,
        /// Phase `φ`, rad.
        phase_rad: f64,
        /// Offset, N.
        offset_n: f64,
    },
    /// Linear chirp `A·sin(2π(f0·τ + (f1 − f0)·τ²/(2T)))`, `τ = t − start`, for
    /// `0 ≤ τ ≤ T`; zero outside. The identification experiment's usual input.
    Chirp {
        /// Amplitude `A`, N.
        amplitude_n: f64,
        /// Start frequency `f0`, Hz. Range: ≥ 0.
        f0_hz: f64,
        /// End frequency `f1`, Hz. Range: ≥ 0.
        f1_hz: f64,
        /// Start time, s.
        start_s: f64,
        /// Sweep duration `T`, s. Range: > 0.
        duration_s: f64,
    },
}

impl ForceProfile {
    /// Force at time `t_s`, N.
    #[inline]
    pub fn eval(&self, t_s: f64) -> f64 {
        match *self {
            Self::Zero => 0.0,
            Self::Constant { force_n } => force_n,
            Self::Step {
                t_s: ts,
                before_n,
                after_n,
            } => {
                if t_s >= ts {
                    after_n
                } else {
                    before_n
                }
            }
            Self::Sine {
                amplitude_n,
                frequency_hz,
                phase_rad,
                offset_n,
            } => offset_n + amplitude_n * (2.0 * PI * frequency_hz * t_s + phase_rad).sin(),
            Self::Chirp {
                amplitude_n,
                f0_hz,
                f1_hz,
                start_s,
                duration_s,
            } => {
                let tau = t_s - start_s;
                if !(0.0..=duration_s).contains(&tau) {
                    return 0.0;
                }
                let k = (f1_hz - f0_hz) / duration_s;
                amplitude_n * (2.0 * PI * (f0_hz * tau + 0.5 * k * tau * tau)).sin()
            }
        }
    }

    /// Checks the profile's numbers; `field` is the dotted path used in the error.
    pub fn validate(&self, field: &str) -> Result<(), ConfigError> {
        let f = |name: &str, v: f64| -> Result<(), ConfigError> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ConfigError::new(
                    format!("{field}.{name}"),
                    v,
                    "must be finite",
                ))
            }
        };
        let nn = |name: &str, v: f64| -> Result<(), ConfigError> {
            f(name, v)?;
            if v < 0.0 {
                Err(ConfigError::new(
                    format!("{field}.{name}"),
                    v,
                    "must be >= 0",
                ))
            } else {
                Ok(())
            }
        };
        match *self {
            Self::Zero => Ok(()),
            Self::Constant { force_n } => f("force_n", force_n),
            Self::Step {
                t_s,
                before_n,
                after_n,
            } => {
                f("t_s", t_s)?;
                f("before_n", before_n)?;
                f("after_n", after_n)
            }
            Self::Sine {
                amplitude_n,
                frequency_hz,
                phase_rad,
                offset_n,
            } => {
                f("amplitude_n", amplitude_n)?;
                nn("frequency_hz", frequency_hz)?;
                f("phase_rad", phase_rad)?;
                f("offset_n", offset_n)
            }
            Self::Chirp {
                amplitude_n,
                f0_hz,
                f1_hz,
                start_s,
                duration_s,
            } => {
                f("amplitude_n", amplitude_n)?;
                nn("f0_hz", f0_hz)?;
                nn("f1_hz", f1_hz)?;
                f("start_s", start_s)?;
                nn("duration_s", duration_s)?;
                if duration_s == 0.0 {
                    return Err(ConfigError::new(
                        format!("{field}.duration_s"),
                        duration_s,
                        "must be > 0",
                    ));
                }
                Ok(())
            }
        }
    }
}

/// A table of motor forces `(t, u1, u2)` (s, N, N), linearly interpolated, held constant
/// before the first and after the last row.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceTable {
    t_s: Vec<f64>,
    u_n: Vec<[f64; 2]>,
}

impl ForceTable {
    /// A table from rows `(t, u1, u2)`; times must be finite and strictly increasing, forces
    /// finite, at least one row. `source` names the data in errors (line = row index + 1).
    pub fn from_rows(rows: &[(f64, f64, f64)], source: &str) -> Result<Self, TableError> {
        let mut t_s = Vec::with_capacity(rows.len());
        let mut u_n = Vec::with_capacity(rows.len());
        for (i, &(t, u1, u2)) in rows.iter().enumerate() {
            let line = i as u64 + 1;
            push_row(&mut t_s, &mut u_n, t, u1, u2, source, line)?;
        }
        Self::finish(t_s, u_n, source)
    }

    /// Reads a CSV file with a header row and columns `t, u1, u2` (s, N, N; `#` starts a
    /// comment line). Errors name the file, the 1-based line and the offending value.
    pub fn from_csv_path(path: impl AsRef<Path>) -> Result<Self, TableError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|e| TableError {
            file: name.clone(),
            line: 0,
            value: String::new(),
            reason: format!("cannot open: {e}"),
        })?;
        Self::from_csv_reader(file, &name)
    }

    /// Like [`ForceTable::from_csv_path`] from any reader; `source` names it in errors.
    pub fn from_csv_reader(rdr: impl std::io::Read, source: &str) -> Result<Self, TableError> {
        let mut r = csv::ReaderBuilder::new()
            .has_headers(true)
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .from_reader(rdr);
        let err = |line: u64, value: &str, reason: String| TableError {
            file: source.to_string(),
            line,
            value: value.to_string(),
            reason,
        };
        let headers = r
            .headers()
            .map_err(|e| err(1, "", format!("cannot read header: {e}")))?
            .clone();
        let names: Vec<&str> = headers.iter().collect();
        if names.len() != 3 || names[0] != "t" || names[1] != "u1" || names[2] != "u2" {
            return Err(err(1, &names.join(","), "header must be `t,u1,u2`".into()));
        }
        let mut t_s = Vec::new();
        let mut u_n = Vec::new();
        let mut rec = csv::StringRecord::new();
        loop {
            match r.read_record(&mut rec) {
                Ok(false) => break,
                Ok(true) => {}
                Err(e) => {
                    let line = e.position().map_or(0, |p| p.line());
                    return Err(err(line, "", format!("malformed CSV: {e}")));
                }
            }
            let line = rec.position().map_or(0, |p| p.line());
            if rec.len() != 3 {
                let joined = rec.iter().collect::<Vec<_>>().join(",");
                return Err(err(
                    line,
                    &joined,
                    format!("expected 3 fields, found {}", rec.len()),
                ));
            }
            let mut v = [0.0; 3];
            for (j, (slot, col)) in v.iter_mut().zip(["t", "u1", "u2"]).enumerate() {
                let s = &rec[j];
                *slot = s
                    .parse::<f64>()
                    .map_err(|_| err(line, s, format!("column {col}: not a number")))?;
            }
            push_row(&mut t_s, &mut u_n, v[0], v[1], v[2], source, line)?;
        }
        Self::finish(t_s, u_n, source)
    }

    fn finish(t_s: Vec<f64>, u_n: Vec<[f64; 2]>, source: &str) -> Result<Self, TableError> {
        if t_s.is_empty() {
            return Err(TableError {
                file: source.to_string(),
                line: 0,
                value: String::new(),
                reason: "the table has no rows".into(),
            });
        }
        Ok(Self { t_s, u_n })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Always false: a table has at least one row.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Forces `(u1, u2)` at `t_s`, N: linear interpolation, held at the ends.
    pub fn eval(&self, t_s: f64) -> [f64; 2] {
        let n = self.t_s.len();
        if n == 0 {
            return [0.0; 2];
        }
        if t_s <= self.t_s[0] {
            return self.u_n[0];
        }
        if t_s >= self.t_s[n - 1] {
            return self.u_n[n - 1];
        }
        // First index with t > t_s; 1 ≤ i ≤ n − 1 here.
        let i = self.t_s.partition_point(|&t| t <= t_s);
        let (t0, t1) = (self.t_s[i - 1], self.t_s[i]);
        let a = (t_s - t0) / (t1 - t0);
        let (u0, u1) = (self.u_n[i - 1], self.u_n[i]);
        [u0[0] + a * (u1[0] - u0[0]), u0[1] + a * (u1[1] - u0[1])]
    }
}

fn push_row(
    t_s: &mut Vec<f64>,
    u_n: &mut Vec<[f64; 2]>,
    t: f64,
    u1: f64,
    u2: f64,
    source: &str,
    line: u64,
) -> Result<(), TableError> {
    let err = |v: f64, reason: &str| TableError {
        file: source.to_string(),
        line,
        value: v.to_string(),
        reason: reason.to_string(),
    };
    for (v, col) in [(t, "t"), (u1, "u1"), (u2, "u2")] {
        if !v.is_finite() {
            return Err(err(v, &format!("column {col}: must be finite")));
        }
    }
    if let Some(&last) = t_s.last() {
        if t <= last {
            return Err(err(t, "column t: times must be strictly increasing"));
        }
    }
    t_s.push(t);
    u_n.push([u1, u2]);
    Ok(())
}

/// The open-loop drive: what forces the two motors get (before saturation).
///
/// The forces are sampled at each `Ts` tick and held (ZOH), as a DAC on the bench would.
#[derive(Clone, Debug, PartialEq)]
pub enum OpenLoop {
    /// One profile per motor.
    Profiles([ForceProfile; 2]),
    /// A `t, u1, u2` table.
    Table(ForceTable),
}

impl OpenLoop {
    /// Forces `(u1, u2)` at `t_s`, N.
    pub fn eval(&self, t_s: f64) -> [f64; 2] {
        match self {
            Self::Profiles(p) => [p[0].eval(t_s), p[1].eval(t_s)],
            Self::Table(t) => t.eval(t_s),
        }
    }

    /// Checks the profiles (tables are checked when built).
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self {
            Self::Profiles(p) => {
                p[0].validate("open_loop[0]")?;
                p[1].validate("open_loop[1]")
            }
            Self::Table(_) => Ok(()),
        }
    }
}

/// An additive disturbance force on one motor, N (enters as `F_i = u_i − f_i − d_i`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Disturbance {
    /// No disturbance.
    #[default]
    None,
    /// A deterministic force profile, evaluated at every RK4 stage.
    Profile(ForceProfile),
    /// Gaussian noise, first-order low-passed to `bandwidth_hz`, generated at the sample rate
    /// and held over each sample (so the integrator never sees a discontinuity inside a step).
    /// Stationary from the first sample: its standard deviation is `std_n` at all times.
    Random {
        /// Standard deviation, N. Range: ≥ 0.
        std_n: f64,
        /// Cut-off of the first-order shaping filter, Hz. Range: > 0.
        bandwidth_hz: f64,
        /// Seed of the generator; equal seeds give equal runs.
        seed: u64,
    },
}

impl Disturbance {
    /// Checks the numbers; `field` is the dotted path used in the error.
    pub fn validate(&self, field: &str) -> Result<(), ConfigError> {
        match *self {
            Self::None => Ok(()),
            Self::Profile(p) => p.validate(field),
            Self::Random {
                std_n,
                bandwidth_hz,
                ..
            } => {
                if !std_n.is_finite() || std_n < 0.0 {
                    return Err(ConfigError::new(
                        format!("{field}.std_n"),
                        std_n,
                        "must be finite and >= 0",
                    ));
                }
                if !bandwidth_hz.is_finite() || bandwidth_hz <= 0.0 {
                    return Err(ConfigError::new(
                        format!("{field}.bandwidth_hz"),
                        bandwidth_hz,
                        "must be finite and > 0",
                    ));
                }
                Ok(())
            }
        }
    }
}
