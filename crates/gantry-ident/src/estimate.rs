//! Linear least squares on the design regressor, with honest uncertainty and an
//! identifiability check.
//!
//! The model is the control-design model of `gantry_core::design` written in motor forces:
//! `u = Pᵀ·Φ(y1, y2, a, h, ḣ)·ξ`, two rows (motor 1, motor 2) per sample, linear in
//! `ξ = (m1, m2, mb, mh, B1, B2, A1, A2, kr)`. Positions, forces and the end-effector offset are
//! filtered by the same zero-phase Butterworth low-pass; velocities and accelerations are central
//! differences of the filtered positions; the Coulomb columns are `tanh(v/w)` of the filtered
//! velocity, filtered again (so they match the filtered forces). The filter's transients are
//! trimmed and the rows decimated to about five times the cut-off (the filtered rows carry no
//! more information).
//!
//! **Uncertainty.** Columns are scaled to unit norm and the problem is solved by SVD. The
//! covariance is the heteroskedasticity-and-autocorrelation-consistent (Newey–West, Bartlett
//! weights) sandwich `(XᵀX)⁻¹·S·(XᵀX)⁻¹` over the per-sample scores `g_k = Σ_rows Xᵀe`: the
//! residuals of filtered data are coloured, and the textbook `σ²(XᵀX)⁻¹` would understate the
//! errors. A leave-one-block-out jackknife over eight contiguous blocks gives a second standard
//! error that also sees model error varying along the record; each parameter gets the larger.
//! Last, the fit is repeated with the filter's cut-off at 70 %: the processing (filter,
//! differences, Coulomb feature) leaves a small deterministic error that no noise statistic
//! sees, and how far the estimate moves with the cut-off is added to the standard error in
//! quadrature. Intervals are ±1.96 standard errors (95 %).
//!
//! **Identifiability.** A parameter whose 95 % interval half-width exceeds
//! [`IdentOptions::max_rel_half_width`] of its scale `max(|ξ̂|, |prior|)` — or whose column lies
//! in the regressor's numerical null space, or whose estimate is not physical (a mass ≤ 0, a
//! friction or stiffness clearly < 0) — is not estimated: it is fixed to its prior, flagged with
//! the reason and the excitation that would determine it, and the others are re-estimated
//! conditional on it (worst first, one at a time).

// Loops over the nine entries of ξ index several parallel arrays.
#![allow(clippy::needless_range_loop)]

use gantry_core::control::arscr::{PAPER_XI_MAX, PAPER_XI_MIN};
use gantry_core::design::{regressor, DesignSignals};
use gantry_core::params::{PAPER_XI, XI_NAMES, XI_UNITS};
use nalgebra::{DMatrix, DVector, Vector2};

use crate::data::Dataset;
use crate::error::IdentError;
use crate::filter::{derivatives, filtfilt, Butterworth};

/// Two-sided 95 % normal quantile.
pub const Z95: f64 = 1.959_964;

/// Two-sided 99.9 % normal quantile, used for the ARSCR bounds ([`XiBounds`]).
pub const Z_BOUNDS: f64 = 3.290_527;

/// Smallest relative half-width of the ARSCR bounds around an identified value.
pub const BOUNDS_REL_FLOOR: f64 = 0.10;

/// Default cut-off of the zero-phase low-pass, Hz.
pub const DEFAULT_CUTOFF_HZ: f64 = 40.0;

/// Default width of the rows left out around a standstill, in periods of the cut-off
/// ([`IdentOptions::standstill_guard_periods`]).
pub const DEFAULT_STANDSTILL_GUARD_PERIODS: f64 = 2.0;

/// Default largest relative 95 % half-width for a parameter to count as identified.
pub const DEFAULT_MAX_REL_HALF_WIDTH: f64 = 0.2;

/// What to assume for a parameter the data do not determine, and the ARSCR bounds to keep for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prior {
    /// Prior value of each entry of ξ (SI, units of `XI_UNITS`). Default Table 2.
    pub xi0: [f64; 9],
    /// Prior lower bounds. Default the paper's `ξmin`.
    pub xi_min: [f64; 9],
    /// Prior upper bounds. Default the paper's `ξmax`.
    pub xi_max: [f64; 9],
}

impl Default for Prior {
    fn default() -> Self {
        Self {
            xi0: PAPER_XI,
            xi_min: PAPER_XI_MIN,
            xi_max: PAPER_XI_MAX,
        }
    }
}

/// Options of [`identify`]. Every default is listed in `docs/ASSUMPTIONS.md`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdentOptions {
    /// Motor distance `L_b`, m. Default 0.8. Range: > 0.
    pub lb_m: f64,
    /// Cut-off of the zero-phase Butterworth low-pass, Hz (per pass, −3 dB). Default
    /// [`DEFAULT_CUTOFF_HZ`]: above the bandwidth of the identification inputs (≤ 30 Hz), far
    /// below where 1 µm quantization differentiated twice dominates. Range: (0, 0.45·fs).
    pub cutoff_hz: f64,
    /// Order of the Butterworth low-pass per pass (even, 2..=8). Default 4.
    pub filter_order: usize,
    /// Velocity scale `w` of the Coulomb feature `tanh(v/w)`, m/s. Default 1e-3 (the simulator's
    /// friction width). Range: > 0. See [`IdentOptions::fit_sign_width`].
    pub sign_width_mps: f64,
    /// Fit `w` too, by the nonlinear step of [`identify`] (golden-section search of the residual
    /// over `log10 w ∈ [−4, −1]`, the linear problem re-solved at each `w`). Default false.
    pub fit_sign_width: bool,
    /// End-effector offset used when the log has no `h` column, m. Default 0.1.
    pub h_m: f64,
    /// The logged force `u_k` is held over `[t_k, t_(k+1))` (zero-order hold, as gantry's log and
    /// a drive's DAC): the regression then uses `(u_(k−1) + u_k)/2` at `t_k`, which the central
    /// difference of the positions sees (a half-sample shift, 14 N at 30 Hz and 300 N if
    /// ignored). Default true; false for a log of forces measured at the sample instants.
    pub zoh_forces: bool,
    /// Samples within `1/f_c` of a moment where either motor is slower than this are left out,
    /// m/s: at a standstill friction sticks (any force within ±A), which the sign feature
    /// cannot model. Default 0.005 (5 mm/s, five times the Coulomb width). Range: ≥ 0 (0 keeps
    /// every sample).
    pub min_speed_mps: f64,
    /// How far around a standstill rows are left out, in periods of the cut-off `1/f_c`.
    /// Default [`DEFAULT_STANDSTILL_GUARD_PERIODS`]: at a reversal the friction step turns the
    /// acceleration by `2A/m`, and the zero-phase filter moves the filtered velocity's zero
    /// crossing by a fraction of a millisecond; the sign feature's step lands there, and the
    /// filter spreads that misplaced step over about `2/f_c`. With one period the ideal bench's
    /// m2 came out +0.02 % off, outside its ±0.01 % interval, in every seed. Range: ≥ 0.
    pub standstill_guard_periods: f64,
    /// Estimate a constant force offset per motor with ξ (cable carrier, gravity on a tilted
    /// axis, a drive's zero offset), as two nuisance columns that are projected out of the
    /// regression (per-motor means removed) and reported in [`Identification::force_offset_n`].
    /// Default true: without it an 8 N offset (the realistic bench's cable drag) went into the
    /// residual and the intervals. False: the model has no offsets.
    pub fit_force_offsets: bool,
    /// Prior values and bounds for parameters the data cannot determine.
    pub prior: Prior,
    /// Largest relative 95 % half-width `1.96·SE/max(|ξ̂|, |prior|)` for a parameter to be
    /// reported as identified. Default [`DEFAULT_MAX_REL_HALF_WIDTH`]. Range: > 0.
    pub max_rel_half_width: f64,
}

impl Default for IdentOptions {
    fn default() -> Self {
        Self {
            lb_m: 0.8,
            cutoff_hz: DEFAULT_CUTOFF_HZ,
            filter_order: 4,
            sign_width_mps: 1e-3,
            fit_sign_width: false,
            h_m: 0.1,
            zoh_forces: true,
            min_speed_mps: 0.005,
            standstill_guard_periods: DEFAULT_STANDSTILL_GUARD_PERIODS,
            fit_force_offsets: true,
            prior: Prior::default(),
            max_rel_half_width: DEFAULT_MAX_REL_HALF_WIDTH,
        }
    }
}

impl IdentOptions {
    /// Checks every option; the error names it and its value.
    pub fn validate(&self) -> Result<(), IdentError> {
        let pos = |f: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(IdentError::option(f, v, "must be finite and > 0"))
            }
        };
        pos("lb_m", self.lb_m)?;
        pos("cutoff_hz", self.cutoff_hz)?;
        pos("sign_width_mps", self.sign_width_mps)?;
        pos("max_rel_half_width", self.max_rel_half_width)?;
        if !(self.min_speed_mps.is_finite() && self.min_speed_mps >= 0.0) {
            return Err(IdentError::option(
                "min_speed_mps",
                self.min_speed_mps,
                "must be finite and >= 0",
            ));
        }
        if !(self.standstill_guard_periods.is_finite() && self.standstill_guard_periods >= 0.0) {
            return Err(IdentError::option(
                "standstill_guard_periods",
                self.standstill_guard_periods,
                "must be finite and >= 0",
            ));
        }
        if !self.h_m.is_finite() {
            return Err(IdentError::option("h_m", self.h_m, "must be finite"));
        }
        for j in 0..9 {
            let p = &self.prior;
            if !(p.xi_min[j].is_finite() && p.xi_max[j].is_finite() && p.xi0[j].is_finite())
                || p.xi_min[j] > p.xi0[j]
                || p.xi0[j] > p.xi_max[j]
            {
                return Err(IdentError::option(
                    "prior",
                    format!(
                        "{}: {} <= {} <= {}",
                        XI_NAMES[j], p.xi_min[j], p.xi0[j], p.xi_max[j]
                    ),
                    "needs finite xi_min <= xi0 <= xi_max",
                ));
            }
        }
        Ok(())
    }
}

/// What each parameter needs to be excited, for the report of an unidentified one.
pub const EXCITATION_HINTS: [&str; 9] = [
    "accelerate the motors with unequal forces (common and differential chirps)",
    "accelerate the motors with unequal forces (common and differential chirps)",
    "accelerate the skew (differential) mode, which tells mb from m1 + m2: add a differential \
     chirp to the loop's forces (u1 − d, u2 + d; gantry_ident::SkewDither, \
     docs/IDENTIFICATION.md), and move the end-effector (with h constant the four masses give \
     only three mass-matrix entries)",
    "move the end-effector along the beam while the motors accelerate (mh is told from mb only \
     by h changing)",
    "move motor 1 at several speeds in both directions (strokes long enough to reach them)",
    "move motor 2 at several speeds in both directions (strokes long enough to reach them)",
    "velocity reversals of motor 1 at several speeds (a low-frequency chirp or sines)",
    "velocity reversals of motor 2 at several speeds (a low-frequency chirp or sines)",
    "a skew (differential-mode) excitation, u1 ≠ u2 (a differential chirp added to the loop's \
     forces, gantry_ident::SkewDither), so that θ moves",
];

/// Whether a parameter was estimated from the data.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Estimated: the value is the least-squares estimate.
    Estimated,
    /// Not determined by the data: the value is the prior.
    FixedToPrior {
        /// Why (e.g. "95 % interval ±340 % of the value").
        reason: String,
        /// The excitation that would determine it.
        hint: &'static str,
    },
}

/// One parameter's result.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamEstimate {
    /// Name (`XI_NAMES`).
    pub name: &'static str,
    /// Unit (`XI_UNITS`).
    pub unit: &'static str,
    /// The estimate, or the prior when fixed.
    pub value: f64,
    /// Standard error, in the unit (for a fixed parameter: when it was last estimated; ∞ when
    /// its column is in the numerical null space).
    pub std_err: f64,
    /// 95 % confidence interval `value ± 1.96·SE` (for a fixed parameter, around its last
    /// estimate).
    pub ci95: [f64; 2],
    /// `1.96·SE / max(|estimate|, |prior|)`.
    pub rel_half_width: f64,
    /// Estimated or fixed.
    pub status: Status,
}

impl ParamEstimate {
    /// True when estimated from the data.
    pub fn is_estimated(&self) -> bool {
        self.status == Status::Estimated
    }
}

/// ARSCR's `ξ0`, `ξmin`, `ξmax` from the identification.
///
/// Rule, per parameter: identified → `ξ0 = ξ̂`, `ξmin,max = ξ̂ ∓ max(3.29·SE, 10 %·|ξ̂|)`
/// (the 99.9 % interval, widened to ±10 % for what the standard error cannot see: the real
/// machine's friction drifting with temperature and load, cables, the model's small-angle form),
/// then clipped to the physical range (masses ≥ 50 % of ξ̂, friction and stiffness ≥ 0);
/// not identified → the prior's `ξ0`, `ξmin`, `ξmax`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct XiBounds {
    /// Initial estimate.
    pub xi0: [f64; 9],
    /// Lower bounds.
    pub xi_min: [f64; 9],
    /// Upper bounds.
    pub xi_max: [f64; 9],
}

/// The regression rows (decimated), with the time of each pair of rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Regression {
    /// Time of each kept sample, s.
    pub t_s: Vec<f64>,
    /// The `2n × 9` regressor in motor forces (rows: motor 1, motor 2 of each sample), N per unit
    /// of ξ.
    pub x: DMatrix<f64>,
    /// The filtered motor forces, N (same row order).
    pub y: DVector<f64>,
    /// Sample rate of the kept rows, Hz.
    pub fs_hz: f64,
    /// Decimation factor applied after filtering.
    pub decimation: usize,
    /// The per-motor force offsets are projected out of the fit
    /// ([`IdentOptions::fit_force_offsets`]).
    pub offsets: bool,
}

impl Regression {
    /// Per-motor means of the forces and of each column (rows of motor 1, of motor 2): what the
    /// offset projection removes.
    fn means(&self) -> ([f64; 2], [[f64; 9]; 2]) {
        let n = (self.y.len() / 2).max(1) as f64;
        let mut my = [0.0; 2];
        let mut mx = [[0.0; 9]; 2];
        for r in 0..self.y.len() {
            my[r % 2] += self.y[r] / n;
            for j in 0..9 {
                mx[r % 2][j] += self.x[(r, j)] / n;
            }
        }
        (my, mx)
    }

    /// The force offsets `mean(u_m) − mean(X_m)·ξ` of motor 1 and 2 at `xi`, N (zero when the
    /// offsets are not fitted).
    pub fn offsets_at(&self, xi: &[f64; 9]) -> [f64; 2] {
        if !self.offsets {
            return [0.0; 2];
        }
        let (my, mx) = self.means();
        core::array::from_fn(|m| my[m] - (0..9).map(|j| mx[m][j] * xi[j]).sum::<f64>())
    }

    /// The regression with the per-motor means removed when the offsets are fitted (the
    /// Frisch–Waugh projection: least squares on it gives ξ of the fit with offset columns).
    fn projected(&self) -> Regression {
        let mut r = self.clone();
        if self.offsets {
            let (my, mx) = self.means();
            for row in 0..r.y.len() {
                r.y[row] -= my[row % 2];
                for j in 0..9 {
                    r.x[(row, j)] -= mx[row % 2][j];
                }
            }
        }
        r
    }
}

/// The result of [`identify`].
#[derive(Clone, Debug, PartialEq)]
pub struct Identification {
    /// The nine parameters, in ξ order.
    pub params: Vec<ParamEstimate>,
    /// Condition number of the column-scaled regressor with all nine parameters (∞ when rank
    /// deficient).
    pub condition_number: f64,
    /// Condition number of the column-scaled regressor of the estimated parameters only.
    pub condition_number_estimated: f64,
    /// Singular values of the column-scaled nine-column regressor, largest first.
    pub singular_values: Vec<f64>,
    /// RMS of the force residual of motor 1 and 2, N.
    pub rms_residual_n: [f64; 2],
    /// RMS of the filtered motor forces, N.
    pub rms_force_n: [f64; 2],
    /// Fraction of the force variance explained, `1 − SS_res/SS_tot`.
    pub r_squared: f64,
    /// Lag of the Newey–West covariance, in kept samples.
    pub hac_lag: usize,
    /// The Coulomb feature's width used, m/s (fitted when asked).
    pub sign_width_mps: f64,
    /// Constant force offset of motor 1 and 2, N, estimated with ξ (zero when
    /// [`IdentOptions::fit_force_offsets`] is off): the force the motors spend on something the
    /// model does not have (a cable carrier's mean pull, gravity on a tilted axis, a drive's
    /// zero offset).
    pub force_offset_n: [f64; 2],
    /// The regression the estimate came from.
    pub regression: Regression,
    /// Predicted forces `X·ξ`, N (same rows as `regression.y`).
    pub predicted_n: Vec<f64>,
    /// ARSCR initial estimate and bounds from the intervals.
    pub bounds: XiBounds,
}

impl Identification {
    /// The identified parameter vector (priors where fixed).
    pub fn xi(&self) -> [f64; 9] {
        core::array::from_fn(|j| self.params[j].value)
    }

    /// Names of the parameters that were not estimated.
    pub fn unidentified(&self) -> Vec<&'static str> {
        self.params
            .iter()
            .filter(|p| !p.is_estimated())
            .map(|p| p.name)
            .collect()
    }
}

/// Builds the regression from a data set (see the module doc).
pub fn build_regression(
    data: &Dataset,
    opt: &IdentOptions,
    sign_width_mps: f64,
) -> Result<Regression, IdentError> {
    opt.validate()?;
    let fs = data.fs_hz();
    let ts = data.ts_s;
    let filt = Butterworth::lowpass(opt.filter_order, opt.cutoff_hz, fs)?;
    let pad = (3.0 * fs / opt.cutoff_hz).ceil() as usize;
    let n = data.len();
    let decimation = ((fs / (5.0 * opt.cutoff_hz)).floor() as usize).max(1);
    let kept = n.saturating_sub(2 * pad + 2) / decimation;
    let min_kept = 50;
    if kept < min_kept {
        return Err(IdentError::log(
            &data.source,
            0,
            "",
            "",
            format!(
                "too short: {n} samples ({:.3} s); the zero-phase filter at {} Hz drops {} \
                 samples at each end and needs {} more; log at least {:.2} s",
                n as f64 * ts,
                opt.cutoff_hz,
                pad + 1,
                min_kept * decimation,
                (2 * pad + 2 + min_kept * decimation) as f64 * ts
            ),
        ));
    }
    let lb = opt.lb_m;
    let l = 0.5 * lb;
    let x1 = filtfilt(&filt, &data.x1_m, pad);
    let x2 = filtfilt(&filt, &data.x2_m, pad);
    // A held force u_k acts on [t_k, t_k+1): the central difference at t_k sees the mean of
    // u_(k−1) and u_k (exact for a mass under a zero-order hold).
    let held = |u: &[f64]| -> Vec<f64> {
        if !opt.zoh_forces {
            return u.to_vec();
        }
        (0..u.len())
            .map(|k| {
                if k == 0 {
                    u[0]
                } else {
                    0.5 * (u[k - 1] + u[k])
                }
            })
            .collect()
    };
    let u1 = filtfilt(&filt, &held(&data.u1_n), pad);
    let u2 = filtfilt(&filt, &held(&data.u2_n), pad);
    let h = match &data.h_m {
        Some(h) => filtfilt(&filt, h, pad),
        None => vec![opt.h_m; n],
    };
    let (v1, a1) = derivatives(&x1, ts);
    let (v2, a2) = derivatives(&x2, ts);
    let (hd, _) = derivatives(&h, ts);
    let sign = |v: &[f64]| -> Vec<f64> {
        let s = coulomb_feature(v, sign_width_mps);
        filtfilt(&filt, &s, pad)
    };
    let (s1, s2) = (sign(&v1), sign(&v2));
    // Rows near a standstill are dropped: there the friction is a sticking force anywhere in
    // ±A that no sign feature of a filtered velocity reproduces, and the filter spreads it over
    // ±1/f_c around the stop.
    let guard = (opt.standstill_guard_periods * fs / opt.cutoff_hz).ceil() as usize;
    let slow: Vec<usize> = (0..n)
        .map(|k| usize::from(v1[k].abs() < opt.min_speed_mps || v2[k].abs() < opt.min_speed_mps))
        .collect();
    let mut cum = vec![0usize; n + 1];
    for k in 0..n {
        cum[k + 1] = cum[k] + slow[k];
    }
    let near_stop = |k: usize| cum[(k + guard + 1).min(n)] > cum[k.saturating_sub(guard)];
    let idx: Vec<usize> = (pad + 1..n - pad - 1)
        .step_by(decimation)
        .filter(|&k| !near_stop(k))
        .collect();
    if idx.len() < min_kept {
        return Err(IdentError::log(
            &data.source,
            0,
            "",
            "",
            format!(
                "no excitation: only {} of {kept} usable samples move both motors faster than \
                 {} m/s (the rest is near a standstill, where friction is not modelled); move \
                 the stage more (see scenarios/identification/)",
                idx.len(),
                opt.min_speed_mps
            ),
        ));
    }
    let mut x = DMatrix::zeros(2 * idx.len(), 9);
    let mut y = DVector::zeros(2 * idx.len());
    let mut t_s = Vec::with_capacity(idx.len());
    for (r, &k) in idx.iter().enumerate() {
        let s = DesignSignals {
            y1: Vector2::new(0.5 * (x1[k] + x2[k]), (x2[k] - x1[k]) / lb),
            y2: Vector2::new(0.5 * (v1[k] + v2[k]), (v2[k] - v1[k]) / lb),
            a: Vector2::new(0.5 * (a1[k] + a2[k]), (a2[k] - a1[k]) / lb),
            h_m: h[k],
            hd_mps: hd[k],
        };
        let mut phi = regressor(lb, sign_width_mps, &s);
        // Coulomb columns: the filtered feature, to match the filtered forces.
        phi[(0, 6)] = s1[k];
        phi[(1, 6)] = -l * s1[k];
        phi[(0, 7)] = s2[k];
        phi[(1, 7)] = l * s2[k];
        // Motor forces u = Pᵀ·(x force, θ torque): u1 = F/2 − τ/L_b, u2 = F/2 + τ/L_b.
        for j in 0..9 {
            x[(2 * r, j)] = 0.5 * phi[(0, j)] - phi[(1, j)] / lb;
            x[(2 * r + 1, j)] = 0.5 * phi[(0, j)] + phi[(1, j)] / lb;
        }
        y[2 * r] = u1[k];
        y[2 * r + 1] = u2[k];
        t_s.push(data.t_s[k]);
    }
    Ok(Regression {
        t_s,
        x,
        y,
        fs_hz: fs / decimation as f64,
        decimation,
        offsets: opt.fit_force_offsets,
    })
}

/// Sub-samples per sample interval of [`coulomb_feature`].
const COULOMB_SUBSAMPLES: usize = 16;

/// The Coulomb feature at each sample as the central difference of the positions sees it: the
/// triangle-weighted mean over `[t_(k−1), t_(k+1)]` of `tanh(v(t)/w)`, with `v` linear between
/// samples. A reversal's friction step (2A within ~0.1 ms at w = 1 mm/s) then lands where it
/// happened between two samples, not at the nearest sample (a half-sample misplacement of a
/// 360 N step leaves ~2 N RMS of residual on the paper's bench).
pub fn coulomb_feature(v: &[f64], width_mps: f64) -> Vec<f64> {
    let n = v.len();
    let m = COULOMB_SUBSAMPLES;
    let sg = |x: f64| (x / width_mps).tanh();
    // Mean of tanh over the first and the second half of each triangle: the rising half over
    // [t_(k−1), t_k] weighted by τ, the falling half over [t_k, t_(k+1)] by (1 − τ).
    let interval = |a: f64, b: f64, rising: bool| -> f64 {
        let mut acc = 0.0;
        for i in 0..m {
            let tau = (i as f64 + 0.5) / m as f64;
            let w = if rising { tau } else { 1.0 - tau };
            acc += w * sg(a + (b - a) * tau);
        }
        2.0 * acc / m as f64
    };
    (0..n)
        .map(|k| {
            if k == 0 || k + 1 >= n {
                return sg(v[k]);
            }
            0.5 * (interval(v[k - 1], v[k], true) + interval(v[k], v[k + 1], false))
        })
        .collect()
}

/// A least-squares fit of the columns `free` with the others fixed.
struct Fit {
    xi: [f64; 9],
    se: [f64; 9],
    rss: f64,
    singular_values: Vec<f64>,
    /// Per free column: true when it loads a numerically null direction.
    in_null: [bool; 9],
}

const RANK_TOL: f64 = 1e-10;

/// Cut-off ratio of the processing-sensitivity fit (see [`identify`]).
pub const SENSITIVITY_CUTOFF_RATIO: f64 = 0.7;

/// Blocks of the leave-one-block-out jackknife.
const JACKKNIFE_BLOCKS: usize = 8;

fn hac_lag(n: usize, fs_hz: f64, cutoff_hz: f64) -> usize {
    let nw = (4.0 * (n as f64 / 100.0).powf(2.0 / 9.0)).floor() as usize;
    let band = (2.0 * fs_hz / cutoff_hz).ceil() as usize;
    nw.max(band).min(n / 4).max(1)
}

fn fit(reg: &Regression, free: &[usize], fixed: &[f64; 9], lag: usize, jackknife: bool) -> Fit {
    let projected = reg.projected();
    let reg = &projected;
    let rows = reg.x.nrows();
    let p = free.len();
    if p == 0 || rows == 0 {
        let rss = (&reg.y - &reg.x * DVector::from_column_slice(fixed)).norm_squared();
        return Fit {
            xi: *fixed,
            se: [f64::INFINITY; 9],
            rss,
            singular_values: Vec::new(),
            in_null: [true; 9],
        };
    }
    let mut target = reg.y.clone();
    for j in (0..9).filter(|j| !free.contains(j)) {
        target -= reg.x.column(j) * fixed[j];
    }
    let mut xs = DMatrix::zeros(rows, p);
    let mut scale = vec![1.0; p];
    for (c, &j) in free.iter().enumerate() {
        let col = reg.x.column(j);
        let nrm = col.norm();
        scale[c] = if nrm > 0.0 && nrm.is_finite() {
            1.0 / nrm
        } else {
            1.0
        };
        xs.set_column(c, &(col * scale[c]));
    }
    let svd = xs.clone().svd(true, true);
    let sv: Vec<f64> = svd.singular_values.iter().copied().collect();
    let smax = sv.iter().copied().fold(0.0, f64::max);
    let (Some(u), Some(vt)) = (svd.u.as_ref(), svd.v_t.as_ref()) else {
        return Fit {
            xi: *fixed,
            se: [f64::INFINITY; 9],
            rss: f64::INFINITY,
            singular_values: sv,
            in_null: [true; 9],
        };
    };
    let keep: Vec<bool> = sv.iter().map(|&s| s > RANK_TOL * smax).collect();
    // β = V Σ⁺ Uᵀ y on the kept singular directions.
    let uty = u.transpose() * &target;
    let mut beta = DVector::zeros(p);
    for k in 0..sv.len() {
        if keep[k] {
            beta += vt.row(k).transpose() * (uty[k] / sv[k]);
        }
    }
    let resid = &target - &xs * &beta;
    let rss = resid.norm_squared();
    // (XᵀX)⁺ = V Σ⁻² Vᵀ on the kept directions.
    let mut xtx_inv: DMatrix<f64> = DMatrix::zeros(p, p);
    for k in 0..sv.len() {
        if keep[k] {
            let v = vt.row(k).transpose();
            xtx_inv += &v * v.transpose() / (sv[k] * sv[k]);
        }
    }
    // Scores per sample (two rows each) and the Bartlett-weighted long-run covariance.
    let n = rows / 2;
    let mut g: DMatrix<f64> = DMatrix::zeros(p, n);
    for t in 0..n {
        for r in [2 * t, 2 * t + 1] {
            for c in 0..p {
                g[(c, t)] += xs[(r, c)] * resid[r];
            }
        }
    }
    let mut s: DMatrix<f64> = &g * g.transpose();
    for l in 1..=lag.min(n.saturating_sub(1)) {
        let w = 1.0 - l as f64 / (lag as f64 + 1.0);
        let a = g.columns(l, n - l);
        let b = g.columns(0, n - l);
        let gl: DMatrix<f64> = a * b.transpose();
        s += (&gl + gl.transpose()) * w;
    }
    let dof = if n > p {
        n as f64 / (n - p) as f64
    } else {
        1.0
    };
    let cov: DMatrix<f64> = &xtx_inv * s * &xtx_inv * dof;
    let mut xi = *fixed;
    let mut se = [0.0f64; 9];
    let mut in_null = [false; 9];
    for (c, &j) in free.iter().enumerate() {
        xi[j] = beta[c] * scale[c];
        se[j] = cov[(c, c)].max(0.0).sqrt() * scale[c];
        for k in 0..sv.len() {
            if !keep[k] && vt[(k, c)].abs() > 1e-3 {
                in_null[j] = true;
            }
        }
        if in_null[j] || !se[j].is_finite() {
            se[j] = f64::INFINITY;
        }
    }
    // Leave-one-block-out jackknife over contiguous blocks: it sees model error that changes
    // along the record (which the sandwich, built on the residuals, cannot); the larger wins.
    if jackknife && n >= 2 * JACKKNIFE_BLOCKS * p.max(1) {
        let mut est = Vec::with_capacity(JACKKNIFE_BLOCKS);
        for b in 0..JACKKNIFE_BLOCKS {
            let (lo, hi) = (b * n / JACKKNIFE_BLOCKS, (b + 1) * n / JACKKNIFE_BLOCKS);
            let keep_rows: Vec<usize> = (0..rows).filter(|&r| r / 2 < lo || r / 2 >= hi).collect();
            let xb = xs.select_rows(keep_rows.iter());
            let yb = target.select_rows(keep_rows.iter());
            let Ok(beta_b) = xb.svd(true, true).solve(&yb, RANK_TOL) else {
                continue;
            };
            est.push(beta_b);
        }
        let nb = est.len() as f64;
        if est.len() >= 2 {
            for (c, &j) in free.iter().enumerate() {
                let mean = est.iter().map(|e| e[c]).sum::<f64>() / nb;
                let var = est.iter().map(|e| (e[c] - mean).powi(2)).sum::<f64>() * (nb - 1.0) / nb;
                let se_j = var.sqrt() * scale[c];
                if se_j > se[j] {
                    se[j] = se_j;
                }
            }
        }
    }
    Fit {
        xi,
        se,
        rss,
        singular_values: sv,
        in_null,
    }
}

fn condition(sv: &[f64]) -> f64 {
    let max = sv.iter().copied().fold(0.0, f64::max);
    let min = sv.iter().copied().fold(f64::INFINITY, f64::min);
    if min > RANK_TOL * max {
        max / min
    } else {
        f64::INFINITY
    }
}

/// Minimises the residual of the full linear fit over the Coulomb width `w` (golden section on
/// `log10 w ∈ [−4, −1]`, 30 evaluations): the documented nonlinear step.
fn fit_width(data: &Dataset, opt: &IdentOptions) -> Result<f64, IdentError> {
    let all: Vec<usize> = (0..9).collect();
    let rss = |lw: f64| -> Result<f64, IdentError> {
        let reg = build_regression(data, opt, 10f64.powf(lw))?;
        Ok(fit(&reg, &all, &opt.prior.xi0, 1, false).rss)
    };
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (-4.0, -1.0);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (rss(c)?, rss(d)?);
    for _ in 0..30 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = rss(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = rss(d)?;
        }
    }
    Ok(10f64.powf(0.5 * (a + b)))
}

fn not_physical(j: usize, xi: f64, se: f64) -> bool {
    if j < 4 {
        xi <= 0.0
    } else {
        xi + Z95 * se < 0.0
    }
}

/// Identifies ξ from a data set: regression, least squares, uncertainty, identifiability,
/// bounds (see the module doc).
pub fn identify(data: &Dataset, opt: &IdentOptions) -> Result<Identification, IdentError> {
    opt.validate()?;
    let w = if opt.fit_sign_width {
        fit_width(data, opt)?
    } else {
        opt.sign_width_mps
    };
    let reg = build_regression(data, opt, w)?;
    let n = reg.t_s.len();
    let lag = hac_lag(n, reg.fs_hz, opt.cutoff_hz);
    let prior = &opt.prior;
    let all: Vec<usize> = (0..9).collect();
    let full = fit(&reg, &all, &prior.xi0, lag, true);
    let mut free = all.clone();
    let mut reasons: [Option<String>; 9] = Default::default();
    let mut last_est = full.xi;
    let mut last_se = full.se;
    let mut cur = full;
    loop {
        let scale = |j: usize| {
            cur.xi[j]
                .abs()
                .max(prior.xi0[j].abs())
                .max(f64::MIN_POSITIVE)
        };
        let rel = |j: usize| Z95 * cur.se[j] / scale(j);
        for &j in &free {
            last_est[j] = cur.xi[j];
            last_se[j] = cur.se[j];
        }
        // The worst offender first: a null-space column, then a non-physical estimate, then the
        // widest interval.
        let worst = free
            .iter()
            .copied()
            .map(|j| {
                let key = if cur.in_null[j] {
                    (3, f64::INFINITY)
                } else if not_physical(j, cur.xi[j], cur.se[j]) {
                    (2, rel(j))
                } else if rel(j) > opt.max_rel_half_width {
                    (1, rel(j))
                } else {
                    (0, rel(j))
                };
                (j, key)
            })
            .max_by(|a, b| a.1 .0.cmp(&b.1 .0).then(a.1 .1.total_cmp(&b.1 .1)));
        let Some((j, (class, r))) = worst else { break };
        if class == 0 {
            break;
        }
        reasons[j] = Some(match class {
            3 => "its column is in the regressor's null space: the data cannot tell it from \
                  the other parameters"
                .to_string(),
            2 => format!(
                "the estimate {:.4} {} is not physical",
                cur.xi[j], XI_UNITS[j]
            ),
            _ => format!(
                "95 % interval ±{:.0} % of its scale, above the {:.0} % limit",
                r * 100.0,
                opt.max_rel_half_width * 100.0
            ),
        });
        free.retain(|&f| f != j);
        if free.is_empty() {
            break;
        }
        cur = fit(&reg, &free, &prior.xi0, lag, true);
    }
    let final_fit = if free.is_empty() {
        fit(&reg, &[], &prior.xi0, lag, false)
    } else {
        cur
    };
    // Processing sensitivity: the same fit with the cut-off at 70 %. The filter, the differences
    // and the Coulomb feature leave a small deterministic error that no noise statistic sees;
    // how much the estimate moves with the cut-off measures it, and it is added in quadrature.
    let mut final_fit = final_fit;
    if !free.is_empty() {
        let low = IdentOptions {
            cutoff_hz: SENSITIVITY_CUTOFF_RATIO * opt.cutoff_hz,
            ..*opt
        };
        if let Ok(reg_low) = build_regression(data, &low, w) {
            let alt = fit(&reg_low, &free, &prior.xi0, 1, false);
            for &j in &free {
                let d = alt.xi[j] - final_fit.xi[j];
                if d.is_finite() {
                    final_fit.se[j] = final_fit.se[j].hypot(d);
                }
            }
        }
    }
    let mut params = Vec::with_capacity(9);
    for j in 0..9 {
        let (value, se, status) = match &reasons[j] {
            None => (final_fit.xi[j], final_fit.se[j], Status::Estimated),
            Some(r) => (
                prior.xi0[j],
                last_se[j],
                Status::FixedToPrior {
                    reason: r.clone(),
                    hint: EXCITATION_HINTS[j],
                },
            ),
        };
        let centre = if reasons[j].is_some() {
            last_est[j]
        } else {
            value
        };
        let scale = centre.abs().max(prior.xi0[j].abs()).max(f64::MIN_POSITIVE);
        params.push(ParamEstimate {
            name: XI_NAMES[j],
            unit: XI_UNITS[j],
            value,
            std_err: se,
            ci95: [centre - Z95 * se, centre + Z95 * se],
            rel_half_width: Z95 * se / scale,
            status,
        });
    }
    let xi: [f64; 9] = core::array::from_fn(|j| params[j].value);
    let offsets = reg.offsets_at(&xi);
    let mut pred = &reg.x * DVector::from_column_slice(&xi);
    for (r, p) in pred.iter_mut().enumerate() {
        *p += offsets[r % 2];
    }
    let resid = &reg.y - &pred;
    let half = |v: &DVector<f64>, m: usize| -> f64 {
        let s: f64 = v.iter().skip(m).step_by(2).map(|x| x * x).sum();
        (s / n as f64).sqrt()
    };
    let mean = reg.y.mean();
    let ss_tot: f64 = reg.y.iter().map(|v| (v - mean).powi(2)).sum();
    let r_squared = 1.0 - resid.norm_squared() / ss_tot.max(f64::MIN_POSITIVE);
    let est_sv = if free.is_empty() {
        Vec::new()
    } else {
        fit(&reg, &free, &prior.xi0, 1, false).singular_values
    };
    let bounds = xi_bounds(&params, prior);
    let full_sv = fit(&reg, &all, &prior.xi0, 1, false).singular_values;
    Ok(Identification {
        condition_number: condition(&full_sv),
        condition_number_estimated: condition(&est_sv),
        singular_values: full_sv,
        rms_residual_n: [half(&resid, 0), half(&resid, 1)],
        rms_force_n: [half(&reg.y, 0), half(&reg.y, 1)],
        r_squared,
        hac_lag: lag,
        sign_width_mps: w,
        force_offset_n: offsets,
        predicted_n: pred.iter().copied().collect(),
        regression: reg,
        params,
        bounds,
    })
}

/// ARSCR's `ξ0`, `ξmin`, `ξmax` by the rule of [`XiBounds`].
pub fn xi_bounds(params: &[ParamEstimate], prior: &Prior) -> XiBounds {
    let mut b = XiBounds {
        xi0: prior.xi0,
        xi_min: prior.xi_min,
        xi_max: prior.xi_max,
    };
    for (j, p) in params.iter().enumerate().take(9) {
        if !p.is_estimated() {
            continue;
        }
        let half = (Z_BOUNDS * p.std_err).max(BOUNDS_REL_FLOOR * p.value.abs());
        let floor = if j < 4 { 0.5 * p.value } else { 0.0 };
        let xi0 = p.value.max(floor);
        b.xi0[j] = xi0;
        b.xi_min[j] = (p.value - half).max(floor).min(xi0);
        b.xi_max[j] = (p.value + half).max(xi0);
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(j: usize, value: f64, se: f64) -> ParamEstimate {
        ParamEstimate {
            name: XI_NAMES[j],
            unit: XI_UNITS[j],
            value,
            std_err: se,
            ci95: [value - Z95 * se, value + Z95 * se],
            rel_half_width: Z95 * se / value.abs(),
            status: Status::Estimated,
        }
    }

    #[test]
    fn bounds_follow_the_documented_rule() {
        let prior = Prior::default();
        let mut p: Vec<ParamEstimate> = (0..9).map(|j| est(j, prior.xi0[j], 0.0)).collect();
        // A1: small SE → the ±10 % floor; A2: large SE → ±3.29·SE.
        p[6] = est(6, 200.0, 1.0);
        p[7] = est(7, 100.0, 10.0);
        // m1: an interval reaching below 50 % of the estimate is clipped there.
        p[0] = est(0, 30.0, 6.0);
        // kr: not identified → the prior's bounds.
        p[8].status = Status::FixedToPrior {
            reason: "test".into(),
            hint: EXCITATION_HINTS[8],
        };
        let b = xi_bounds(&p, &prior);
        assert!((b.xi_min[6] - 180.0).abs() < 1e-9 && (b.xi_max[6] - 220.0).abs() < 1e-9);
        assert!((b.xi_min[7] - (100.0 - 32.90527)).abs() < 1e-9);
        assert!(
            (b.xi_min[0] - 15.0).abs() < 1e-9 && (b.xi_max[0] - (30.0 + 19.743162)).abs() < 1e-6
        );
        assert_eq!(
            (b.xi0[8], b.xi_min[8], b.xi_max[8]),
            (prior.xi0[8], prior.xi_min[8], prior.xi_max[8])
        );
        for j in 0..9 {
            assert!(b.xi_min[j] <= b.xi0[j] && b.xi0[j] <= b.xi_max[j]);
        }
    }

    #[test]
    fn bad_options_are_named() {
        let o = IdentOptions {
            cutoff_hz: -1.0,
            ..IdentOptions::default()
        };
        assert!(o
            .validate()
            .unwrap_err()
            .to_string()
            .contains("cutoff_hz = -1"));
        let mut o = IdentOptions::default();
        o.prior.xi0[3] = 10.0;
        let e = o.validate().unwrap_err().to_string();
        assert!(e.contains("mh"), "{e}");
    }
}
