//! LQG (H2-optimal) regulator with feedforward on the common and differential modes.
//! **Not from the paper**: a modern model-based baseline (issue 17).
//!
//! Per mode `j` (`x`, then `θ`) of the design model `J·ÿ + b·ẏ + k·y = v − c + d`
//! (`crate::estimator` module docs):
//!
//! - **estimator**: the steady-state Kalman filter of
//!   [`EstimatorKind::KalmanDisturbance`] on `(y, ẏ, d)`, fed with the force that acted over the
//!   last interval (the command of one or two samples ago, depending on the delay);
//! - **regulator**: LQR on `z = (e_y, e_ẏ, v_fb,prev)` with the one-sample delay in its model
//!   (`z_{k+1} = [[Φ₂, Γ₂], [0, 0]]·z_k + [0, 0, 1]ᵀ·v_fb,k`; without the delay the last column
//!   moves into the input), cost `Σ (e_y/e_ref)² + (v_fb/v_ref)²` with `v_ref/e_ref = J·ω_c²`,
//!   `ω_c = 2π·f_c`: on a double integrator the continuous optimum is the Butterworth pair at
//!   `ω_c` (`s² + √2·ω_c·s + ω_c²`), so `f_c` ([`LqgParams::bandwidth_hz`]) is the loop's
//!   bandwidth in Hz;
//! - **disturbance cancellation** `−d̂` (integral action: a constant force leaves no error);
//! - **feedforward** on the reference at the time the command acts:
//!   `v_ff = M(h)·(ẍ_d, 0) + P⁻ᵀBP⁻¹·(ẋ_d, 0) + P⁻ᵀ(A ⊙ S(P⁻¹(ẋ_d, 0)))` (mass, viscous,
//!   Coulomb with the design model's smooth sign).
//!
//! The command is `v = v_ff − K·z − d̂`, `u = Pᵀv`, limited. Both Riccati equations are solved at
//! configure time in the core ([`crate::linalg::dare`], bounded doubling, no allocation), so the
//! C/embedded front ends can re-tune on the target; `update()` is a few 3×3 products.

use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

use super::guard::{GuardParams, MeasurementGuard};
use super::margins::{loop_margins, LoopMargins};
use super::{limit, rejected_signals, tracking_signals, Command, Controller, Measurement, Signals};
use crate::design::{mass_matrix, motor_forces_from_v, p_inv, v_from_motor_forces, Xi};
use crate::error::ParamError;
use crate::estimator::{
    design_modes, mode_model, Estimator, EstimatorKind, EstimatorParams, ModeParams,
};
use crate::linalg;
use crate::model::smooth_sign;
use crate::params::{positive, ForceLimits, PlantParams};
use crate::trajectory::RefSample;

/// Tuning of the [`Lqg`] controller (physical weights).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqgParams {
    /// The controller's design model (what it knows of the plant). Default: Table 2
    /// ([`PlantParams::paper`]).
    pub design: PlantParams,
    /// Sample period `Ts`, s. Default 5e-4. Range: > 0.
    pub ts_s: f64,
    /// Regulator bandwidth `f_c` of the common and differential modes, Hz (the Butterworth
    /// pole radius of the LQR cost, see the module docs). Default (40, 40). Range: > 0 and
    /// `< 1/(2π·ts_s)`.
    pub bandwidth_hz: [f64; 2],
    /// Process noise of the Kalman filter: RMS white force per motor, N. Default 20.
    pub force_noise_rms_n: f64,
    /// Drift of the lumped disturbance per motor, N/√s (Kalman random walk). Default 2e4.
    pub drift_n_per_sqrt_s: f64,
    /// Encoder resolution, m (measurement noise `LSB²/12`). Default 1e-6.
    pub resolution_m: f64,
    /// End-effector offset at which the mode inertias are taken, m. Default 0.1.
    pub h_design_m: f64,
    /// The plant applies each command one sample late; the delay is then in the regulator's
    /// and the estimator's models. Default true.
    pub delay: bool,
    /// Apply the feedforward `v_ff`. Default true.
    pub feedforward: bool,
}

impl Default for LqgParams {
    fn default() -> Self {
        Self::bench()
    }
}

impl LqgParams {
    /// The preset used on the simulated bench (see `docs/ASSUMPTIONS.md`).
    pub const fn bench() -> Self {
        Self {
            design: PlantParams::paper(),
            ts_s: 5e-4,
            bandwidth_hz: [40.0, 40.0],
            force_noise_rms_n: 20.0,
            drift_n_per_sqrt_s: 2e4,
            resolution_m: 1e-6,
            h_design_m: 0.1,
            delay: true,
            feedforward: true,
        }
    }

    /// Checks every field; the error names the field and its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.design.validate()?;
        positive("ts_s", self.ts_s)?;
        let nyq = 1.0 / (2.0 * core::f64::consts::PI * self.ts_s);
        for (i, f) in self.bandwidth_hz.iter().enumerate() {
            let field = ["bandwidth_hz[0]", "bandwidth_hz[1]"][i];
            positive(field, *f)?;
            if *f >= nyq {
                return Err(ParamError::new(field, *f, "must be < 1/(2π·ts_s)"));
            }
        }
        self.estimator_params().validate()
    }

    fn estimator_params(&self) -> EstimatorParams {
        EstimatorParams {
            kind: EstimatorKind::KalmanDisturbance {
                force_noise_rms_n: self.force_noise_rms_n,
                drift_n_per_sqrt_s: self.drift_n_per_sqrt_s,
            },
            ts_s: self.ts_s,
            resolution_m: self.resolution_m,
            h_design_m: self.h_design_m,
            coulomb_in_model: true,
        }
    }
}

/// The regulator of one mode: model, gain and closed loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeRegulator {
    /// Augmented model `A` on `(e_y, e_ẏ, v_fb,prev)`.
    pub a: Matrix3<f64>,
    /// Augmented input `B`.
    pub b: Vector3<f64>,
    /// LQR gain `K` (`v_fb = −K·z`), in (N/m, N·s/m, 1) or (N·m/rad, N·m·s/rad, 1).
    pub k: SMatrix<f64, 1, 3>,
    /// Relative residual of the regulator's DARE.
    pub dare_residual: f64,
}

impl ModeRegulator {
    /// The closed-loop transition `A − B·K`.
    pub fn closed_loop(&self) -> Matrix3<f64> {
        self.a - self.b * self.k
    }
}

fn regulator(
    mp: &ModeParams,
    ts_s: f64,
    bandwidth_hz: f64,
    e_ref: f64,
    delay: bool,
    field: &'static str,
) -> Result<ModeRegulator, ParamError> {
    let (phi, gamma) = mode_model(mp, ts_s)?;
    let mut a = Matrix3::zeros();
    a.fixed_view_mut::<2, 2>(0, 0)
        .copy_from(&phi.fixed_view::<2, 2>(0, 0));
    let g2 = Vector2::new(gamma[0], gamma[1]);
    let mut b = Vector3::zeros();
    if delay {
        a[(0, 2)] = g2[0];
        a[(1, 2)] = g2[1];
        b[2] = 1.0;
    } else {
        b[0] = g2[0];
        b[1] = g2[1];
        b[2] = 1.0;
    }
    let w = 2.0 * core::f64::consts::PI * bandwidth_hz;
    let v_ref = mp.inertia * w * w * e_ref;
    let q = Matrix3::from_diagonal(&Vector3::new(1.0 / (e_ref * e_ref), 0.0, 0.0));
    let r = SMatrix::<f64, 1, 1>::new(1.0 / (v_ref * v_ref));
    let sx = Vector3::new(e_ref, e_ref * w, v_ref);
    let su = SMatrix::<f64, 1, 1>::new(v_ref);
    let sol = linalg::dare_scaled(&a, &b, &q, &r, &sx, &su)
        .map_err(|e| ParamError::new(field, bandwidth_hz, e.reason()))?;
    let k = linalg::lqr_gain(&a, &b, &r, &sol.p)
        .map_err(|e| ParamError::new(field, bandwidth_hz, e.reason()))?;
    Ok(ModeRegulator {
        a,
        b,
        k,
        dare_residual: sol.residual,
    })
}

/// Most extra samples of delay [`Lqg::mode_open_loop`] can put between controller and plant
/// (beyond the one the design knows of).
pub const MAX_EXTRA_DELAY: usize = 2;

/// States of a [`ModePlant`]: the rigid mode and up to two flexible coordinates.
pub const PLANT_STATES: usize = 6;

/// States of [`ModeOpenLoop`]: plant [`PLANT_STATES`], delay line 1 + [`MAX_EXTRA_DELAY`],
/// controller 6.
pub const OPEN_LOOP_STATES: usize = PLANT_STATES + 1 + MAX_EXTRA_DELAY + 6;

/// Transition of a [`ModePlant`].
pub type PlantMatrix = SMatrix<f64, PLANT_STATES, PLANT_STATES>;
/// Input of a [`ModePlant`].
pub type PlantVector = SVector<f64, PLANT_STATES>;
/// Output row of a [`ModePlant`].
pub type PlantRow = SMatrix<f64, 1, PLANT_STATES>;

/// The plant side of one mode's loop, sampled: `s⁺ = Φ·s + Γ·f`, `y = C·s`, with up to
/// [`PLANT_STATES`] states (a rigid mode uses two, `(y, ẏ)`; each flexible coordinate adds
/// `(η, η̇)`), `f` the mode force (N or N·m) and `y` what the encoders see of the mode (m or
/// rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModePlant {
    /// Transition `Φ`.
    pub phi: PlantMatrix,
    /// Input `Γ`.
    pub gamma: PlantVector,
    /// Output `C`.
    pub c: PlantRow,
}

impl ModePlant {
    /// The rigid mode `J·ÿ + b·ẏ + k·y = f` (exact ZOH; states `(y, ẏ)`, the others unused).
    pub fn rigid(mp: &ModeParams, ts_s: f64) -> Result<Self, ParamError> {
        let (phi3, gamma3) = mode_model(mp, ts_s)?;
        let mut phi = PlantMatrix::zeros();
        phi.fixed_view_mut::<2, 2>(0, 0)
            .copy_from(&phi3.fixed_view::<2, 2>(0, 0));
        let mut gamma = PlantVector::zeros();
        gamma[0] = gamma3[0];
        gamma[1] = gamma3[1];
        let mut c = PlantRow::zeros();
        c[0] = 1.0;
        Ok(Self { phi, gamma, c })
    }

    /// A continuous model `ṡ = A·s + B·f`, `y = C·s`, sampled with a ZOH over `ts_s` (e.g. a
    /// rigid mode coupled to beam modes: `s = (y, ẏ, η₁, η̇₁, η₂, η̇₂)`).
    pub fn from_continuous(
        a: &PlantMatrix,
        b: &PlantVector,
        c: &PlantRow,
        ts_s: f64,
    ) -> Result<Self, ParamError> {
        positive("ts_s", ts_s)?;
        let (phi, gamma) = linalg::zoh::<PLANT_STATES, 1, { PLANT_STATES + 1 }>(a, b, ts_s)
            .map_err(|e| ParamError::new("ts_s", ts_s, e.reason()))?;
        Ok(Self {
            phi,
            gamma: gamma.column(0).into_owned(),
            c: *c,
        })
    }
}

/// One mode's loop broken at the plant input (module `margins`): `x⁺ = A·x + b·w`, controller
/// output `u = c_u·x`, states scaled to counts and to the force that moves one count per sample.
/// The loop transfer in the negative-feedback convention is `L = −c_u·(zI − A)⁻¹·b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeOpenLoop {
    /// Transition on (plant 6, delay line 3, estimate `x̂_{k−1}` 3, `u_{k−1}`, `u_{k−2}`,
    /// `v_fb,k−1`).
    pub a: SMatrix<f64, OPEN_LOOP_STATES, OPEN_LOOP_STATES>,
    /// Input: the force `w` put into the plant's delay line.
    pub b: SVector<f64, OPEN_LOOP_STATES>,
    /// Output: the controller's command `u` (`w = u` closes the loop).
    pub c_u: SMatrix<f64, 1, OPEN_LOOP_STATES>,
    /// Sample period, s.
    pub ts_s: f64,
}

impl ModeOpenLoop {
    /// The closed loop `A + b·c_u` scaled by the plant gain `g` (`w = g·u`).
    pub fn closed_loop(&self, g: f64) -> SMatrix<f64, OPEN_LOOP_STATES, OPEN_LOOP_STATES> {
        self.a + self.b * self.c_u * g
    }

    /// Whether the loop with plant gain `g` is Schur-stable ([`linalg::is_schur_stable`]).
    pub fn is_stable(&self, g: f64) -> bool {
        linalg::is_schur_stable(&self.closed_loop(g))
    }

    /// The gain, phase and delay margins of the loop ([`loop_margins`]). Meaningful when the
    /// loop is stable at `g = 1`.
    pub fn margins(&self) -> Result<LoopMargins, ParamError> {
        loop_margins(&self.a, &self.b, &(-self.c_u), 0.0, self.ts_s)
            .map_err(|e| ParamError::new("margins", self.ts_s, e.reason()))
    }
}

/// The LQG controller (module docs). Not from the paper.
#[derive(Clone, Copy, Debug)]
pub struct Lqg {
    p: LqgParams,
    limits: ForceLimits,
    guard: MeasurementGuard,
    est: Estimator,
    reg: [ModeRegulator; 2],
    xi: Xi,
    /// Motor forces sent at `t_{k−1}` and `t_{k−2}`, N.
    sent: [[f64; 2]; 2],
    /// Feedback part `v_fb` (mode units) of the last command as sent (after limiting).
    fb_prev: [f64; 2],
    sig: Signals,
}

impl Lqg {
    /// Designs the controller: both DAREs per mode, gains stored.
    pub fn new(p: LqgParams, limits: ForceLimits) -> Result<Self, ParamError> {
        p.validate()?;
        limits.validate()?;
        let est = Estimator::new(&p.design, p.estimator_params())?;
        let modes = design_modes(&p.design, p.h_design_m);
        let q = p.resolution_m;
        let reg = [
            regulator(
                &modes[0],
                p.ts_s,
                p.bandwidth_hz[0],
                q,
                p.delay,
                "bandwidth_hz[0]",
            )?,
            regulator(
                &modes[1],
                p.ts_s,
                p.bandwidth_hz[1],
                q / p.design.lb_m,
                p.delay,
                "bandwidth_hz[1]",
            )?,
        ];
        Ok(Self {
            p,
            limits,
            guard: MeasurementGuard::default(),
            est,
            reg,
            xi: Xi::from_row_slice(&p.design.xi()),
            sent: [[0.0; 2]; 2],
            fb_prev: [0.0; 2],
            sig: Signals::default(),
        })
    }

    /// The same controller with other measurement-guard thresholds.
    pub fn with_guard(mut self, g: GuardParams) -> Result<Self, ParamError> {
        self.guard = MeasurementGuard::new(g)?;
        Ok(self)
    }

    /// The tuning in use.
    pub fn params(&self) -> &LqgParams {
        &self.p
    }

    /// The regulators of the common and differential modes.
    pub fn regulators(&self) -> &[ModeRegulator; 2] {
        &self.reg
    }

    /// The estimator (its mode observers hold the Kalman gains).
    pub fn estimator(&self) -> &Estimator {
        &self.est
    }

    /// The linear closed loop of mode `j` (0: `x`, 1: `θ`) when the plant's mode is `truth`
    /// instead of the design's: plant `(y, ẏ)`, the estimator, the regulator and the delay,
    /// without saturation, friction or feedforward (they do not enter the error dynamics of a
    /// linear mode). State `(y, ẏ, x̂_{k−1}, f_{k−1}, u_{k−1}, v_fb,k−1)`, scaled to counts and
    /// to the force that moves one count per sample. Its spectral radius decides stability.
    pub fn mode_closed_loop(
        &self,
        j: usize,
        truth: &ModeParams,
    ) -> Result<SMatrix<f64, 8, 8>, ParamError> {
        let j = j.min(1);
        let (phi_p, gamma_p) = mode_model(truth, self.p.ts_s)?;
        let Some(obs) = self.est.mode_observers() else {
            return Err(ParamError::new(
                "mode",
                j as f64,
                "no model-based estimator",
            ));
        };
        let (phi, gamma) = obs[j].model();
        let m = obs[j].gain();
        let k = self.reg[j].k;
        let delay = self.p.delay;
        let modes = design_modes(&self.p.design, self.p.h_design_m);
        let q = if j == 0 {
            self.p.resolution_m
        } else {
            self.p.resolution_m / self.p.design.lb_m
        };
        let ts = self.p.ts_s;
        let f_unit = modes[j].inertia * q / (ts * ts);
        let units = [q, q / ts, q, q / ts, f_unit, f_unit, f_unit, f_unit];
        let step = |x: &[f64; 8]| -> [f64; 8] {
            let s = Vector2::new(x[0], x[1]);
            let xh_prev = Vector3::new(x[2], x[3], x[4]);
            let (a_prev, u_prev, fb_prev) = (x[5], x[6], x[7]);
            let pred = phi * xh_prev + gamma * a_prev;
            let xh = pred + m * (s[0] - pred[0]);
            let fb = -(k * Vector3::new(xh[0], xh[1], fb_prev))[(0, 0)];
            let u = fb - xh[2];
            let a = if delay { u_prev } else { u };
            let s_next = phi_p * Vector3::new(s[0], s[1], 0.0) + gamma_p * a;
            [s_next[0], s_next[1], xh[0], xh[1], xh[2], a, u, fb]
        };
        let mut cl = SMatrix::<f64, 8, 8>::zeros();
        for c in 0..8 {
            let mut e = [0.0; 8];
            e[c] = units[c];
            let col = step(&e);
            for r in 0..8 {
                cl[(r, c)] = col[r] / units[r];
            }
        }
        Ok(cl)
    }

    /// Mode `j`'s loop (0: `x`, 1: `θ`) broken at the plant input, with `plant` in place of
    /// the design's mode and `extra_delay` samples of delay (at most [`MAX_EXTRA_DELAY`]) the
    /// design does not know of: plant, delay line, the estimator, the regulator, the `−d̂`
    /// cancellation and the controller's own memory of its commands, without saturation,
    /// friction or feedforward (they do not enter a linear mode's error dynamics).
    pub fn mode_open_loop(
        &self,
        j: usize,
        plant: &ModePlant,
        extra_delay: usize,
    ) -> Result<ModeOpenLoop, ParamError> {
        const N: usize = OPEN_LOOP_STATES;
        if extra_delay > MAX_EXTRA_DELAY {
            return Err(ParamError::new(
                "extra_delay",
                extra_delay as f64,
                "at most MAX_EXTRA_DELAY (2) samples",
            ));
        }
        let j = j.min(1);
        let Some(obs) = self.est.mode_observers() else {
            return Err(ParamError::new(
                "mode",
                j as f64,
                "no model-based estimator",
            ));
        };
        let (phi, gamma) = obs[j].model();
        let m = obs[j].gain();
        let k = self.reg[j].k;
        let delay = self.p.delay;
        let total_delay = usize::from(delay) + extra_delay;
        let modes = design_modes(&self.p.design, self.p.h_design_m);
        let q = if j == 0 {
            self.p.resolution_m
        } else {
            self.p.resolution_m / self.p.design.lb_m
        };
        let ts = self.p.ts_s;
        let f = modes[j].inertia * q / (ts * ts);
        const P: usize = PLANT_STATES;
        let units = [
            q,
            q / ts,
            q,
            q / ts,
            q,
            q / ts,
            f,
            f,
            f,
            q,
            q / ts,
            f,
            f,
            f,
            f,
        ];
        // x = (s[6], line[3], x̂[3], u1, u2, fb); returns (x⁺, u).
        let step = |x: &[f64; N], w: f64| -> ([f64; N], f64) {
            let s = PlantVector::from_fn(|r, _| x[r]);
            let line = [x[P], x[P + 1], x[P + 2]];
            let xh_prev = Vector3::new(x[P + 3], x[P + 4], x[P + 5]);
            let (u1, u2, fb_prev) = (x[P + 6], x[P + 7], x[P + 8]);
            // Controller at t_k: it measures y_k and feeds its estimator the force it believes
            // acted over the last interval (its own command of one or two samples ago).
            let y = (plant.c * s)[(0, 0)];
            let applied = if delay { u2 } else { u1 };
            let pred = phi * xh_prev + gamma * applied;
            let xh = pred + m * (y - pred[0]);
            let fb = -(k * Vector3::new(xh[0], xh[1], fb_prev))[(0, 0)];
            let u = fb - xh[2];
            // Plant over [t_k, t_k+1): the broken input w, `total_delay` samples late.
            let force = if total_delay == 0 {
                w
            } else {
                line[total_delay - 1]
            };
            let s_next = plant.phi * s + plant.gamma * force;
            let mut out = [0.0; N];
            out[..P].copy_from_slice(s_next.as_slice());
            out[P..].copy_from_slice(&[w, line[0], line[1], xh[0], xh[1], xh[2], u, u1, fb]);
            (out, u)
        };
        let mut a = SMatrix::<f64, N, N>::zeros();
        let mut c_u = SMatrix::<f64, 1, N>::zeros();
        for col in 0..N {
            let mut e = [0.0; N];
            e[col] = units[col];
            let (next, u) = step(&e, 0.0);
            for r in 0..N {
                a[(r, col)] = next[r] / units[r];
            }
            c_u[(0, col)] = u / f;
        }
        let (next, _) = step(&[0.0; N], f);
        let b = SVector::<f64, N>::from_fn(|r, _| next[r] / units[r]);
        if !(a
            .iter()
            .chain(b.iter())
            .chain(c_u.iter())
            .all(|v| v.is_finite()))
        {
            return Err(ParamError::new(
                "mode",
                j as f64,
                "open loop has non-finite entries",
            ));
        }
        Ok(ModeOpenLoop {
            a,
            b,
            c_u,
            ts_s: ts,
        })
    }

    /// The guaranteed margins of the design: per mode (`x`, `θ`), the gain, phase and delay
    /// margins of the loop broken at the plant input, on the design model's rigid mode with the
    /// delay the design knows of ([`Self::mode_open_loop`], [`ModeOpenLoop::margins`]).
    pub fn margins(&self) -> Result<[LoopMargins; 2], ParamError> {
        let modes = design_modes(&self.p.design, self.p.h_design_m);
        let one = |j: usize| -> Result<LoopMargins, ParamError> {
            let plant = ModePlant::rigid(&modes[j], self.p.ts_s)?;
            self.mode_open_loop(j, &plant, 0)?.margins()
        };
        Ok([one(0)?, one(1)?])
    }

    /// Checks that the linear closed loop of both modes stays Schur-stable for every corner of
    /// the box `ξ ∈ [xi_min, xi_max]` (Table 2 order: masses, viscous, Coulomb, kr; the Coulomb
    /// entries do not enter the linear modes), each mode's inertia, damping and stiffness taken
    /// from the corner at `h_design_m`. Returns the first corner that fails as an error naming
    /// the parameter set (`value` is the corner's index, bit `i` set = `xi_max[i]`).
    pub fn check_robust(&self, xi_min: &[f64; 9], xi_max: &[f64; 9]) -> Result<(), ParamError> {
        for i in 0..9 {
            if !(xi_min[i].is_finite() && xi_max[i].is_finite()) || xi_min[i] > xi_max[i] {
                return Err(ParamError::new(
                    "xi_min",
                    xi_min[i],
                    "must be finite and <= xi_max",
                ));
            }
        }
        // Coulomb (indices 6, 7) does not enter: 2⁷ corners.
        let idx = [0usize, 1, 2, 3, 4, 5, 8];
        for corner in 0u32..(1 << idx.len()) {
            let mut xi = *xi_min;
            for (b, &i) in idx.iter().enumerate() {
                if corner & (1 << b) != 0 {
                    xi[i] = xi_max[i];
                }
            }
            let truth = self.p.design.with_xi(&xi);
            truth.validate()?;
            let modes = design_modes(&truth, self.p.h_design_m);
            for (j, mode) in modes.iter().enumerate() {
                let cl = self.mode_closed_loop(j, mode)?;
                if !linalg::is_schur_stable(&cl) {
                    return Err(ParamError::new(
                        ["xi corner (x mode)", "xi corner (θ mode)"][j],
                        f64::from(corner),
                        "closed loop unstable at this corner of [xi_min, xi_max]",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Feedforward mode forces `(v_x, v_θ)` (N, N·m) for the reference `r` at offset `h_m`.
    pub fn feedforward(&self, r: &RefSample, h_m: f64) -> Vector2<f64> {
        let d = &self.p.design;
        let m = mass_matrix(&self.xi, d.lb_m, h_m);
        let pinv = p_inv(d.lb_m);
        let y2 = Vector2::new(r.vel_mps, 0.0);
        let vm = pinv * y2;
        let b = nalgebra::Matrix2::new(d.viscous_n_s_per_m[0], 0.0, 0.0, d.viscous_n_s_per_m[1]);
        let coul = Vector2::new(
            d.coulomb_n[0] * smooth_sign(vm[0], d.friction_width_mps),
            d.coulomb_n[1] * smooth_sign(vm[1], d.friction_width_mps),
        );
        m * Vector2::new(r.acc_mps2, 0.0) + pinv.transpose() * (b * vm + coul)
    }
}

impl Controller for Lqg {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        if !self.guard.check(t_s, m, r) {
            let u = self.guard.fallback();
            self.sig = rejected_signals(u);
            self.sent = [u, self.sent[0]];
            self.fb_prev = [0.0; 2];
            return Command { u_n: u };
        }
        let applied = if self.p.delay {
            self.sent[1]
        } else {
            self.sent[0]
        };
        self.est.step(m.x_m, applied);
        let Some(obs) = self.est.mode_observers() else {
            // Unreachable by construction (the estimator is model-based); stop safely.
            return Command { u_n: [0.0; 2] };
        };
        let s = [obs[0].state(), obs[1].state()];
        // The reference when the command acts (one sample later with the delay).
        let ts = self.p.ts_s;
        let r_act = if self.p.delay {
            RefSample {
                pos_m: r.pos_m + r.vel_mps * ts + 0.5 * r.acc_mps2 * ts * ts,
                vel_mps: r.vel_mps + r.acc_mps2 * ts,
                acc_mps2: r.acc_mps2,
            }
        } else {
            *r
        };
        let ff = if self.p.feedforward {
            self.feedforward(&r_act, m.h_m)
        } else {
            Vector2::zeros()
        };
        let yd = [(r.pos_m, r.vel_mps), (0.0, 0.0)];
        let mut fb = [0.0; 2];
        let mut v = Vector2::zeros();
        for j in 0..2 {
            let z = Vector3::new(s[j][0] - yd[j].0, s[j][1] - yd[j].1, self.fb_prev[j]);
            fb[j] = -(self.reg[j].k * z)[(0, 0)];
            v[j] = ff[j] + fb[j] - s[j][2];
        }
        let u_unsat = motor_forces_from_v(self.p.design.lb_m, v);
        self.sig = tracking_signals(m, r, u_unsat);
        let u = limit(&self.limits, u_unsat);
        // What the regulator's delay state must hold: the feedback part actually sent.
        let v_sent = v_from_motor_forces(self.p.design.lb_m, u);
        for j in 0..2 {
            let f = v_sent[j] - ff[j] + s[j][2];
            self.fb_prev[j] = if f.is_finite() { f } else { 0.0 };
        }
        self.sent = [u, self.sent[0]];
        self.guard.record_command(u);
        Command { u_n: u }
    }

    fn reset(&mut self) {
        self.guard.reset();
        self.est.reset();
        self.sent = [[0.0; 2]; 2];
        self.fb_prev = [0.0; 2];
        self.sig = Signals::default();
    }

    fn signals(&self) -> Signals {
        self.sig
    }

    fn name(&self) -> &'static str {
        "LQG"
    }
}
