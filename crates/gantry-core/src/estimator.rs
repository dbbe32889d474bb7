//! State and disturbance estimators on the common (`x`) and differential (`θ`) modes.
//!
//! Three estimators share one interface, [`Estimator::step`]: encoder positions and the motor
//! forces **applied** over the last sample in, position, velocity and (where there is one) the
//! lumped disturbance force out. Equations, tuning rules and units are in `docs/ESTIMATORS.md`.
//!
//! - [`EstimatorKind::Difference`] / [`EstimatorKind::LowPass`]: the baseline, the backward
//!   difference of the encoder positions, optionally through a first-order low-pass (the same
//!   formula as the simulator's sensor chain).
//! - [`EstimatorKind::Kalman`]: a steady-state Kalman filter on `(y, ẏ)` per mode, with the
//!   commanded forces as input, white force noise as process noise and the encoder quantization
//!   (`LSB²/12` per encoder) as measurement noise; gains from the DARE at configure time.
//! - [`EstimatorKind::Disturbance`]: an extended-state (disturbance) observer on `(y, ẏ, d)`
//!   per mode, `d` the lumped force on the mode; its three poles sit at `e^(−2π·f_o·Ts)`, so
//!   `f_o` is the bandwidth of the disturbance estimate.
//!
//! Mode model (one per mode `j`, the diagonal of the control-design model at `h = h_design`):
//! `J_j·ÿ_j + b_j·ẏ_j + k_j·y_j = v_j − c_j + d_j` with `J = (M₁₁, M₂₂)`,
//! `b = (B1 + B2, (B1 + B2)·L_b²/4)`, `k = (0, kr)`, `v = P⁻ᵀu` the mode forces of the motor
//! forces, `c = P⁻ᵀ(A ⊙ S(v̂_motor))` the design Coulomb friction at the estimated motor
//! velocities (optional) and `d` everything else (for the Kalman filter: white noise). The
//! off-diagonal terms of `M` and `P⁻ᵀBP⁻¹` (5 % coupling at `h = 0.1 m`) are left to `d`.

use nalgebra::{Matrix2, Matrix3, SMatrix, Vector2, Vector3};

use crate::design::{mass_matrix, motor_forces_from_v, v_from_motor_forces, Xi};
use crate::error::ParamError;
use crate::linalg::{self, place_observer_real, zoh};
use crate::model::{beam_from_motor, motor_from_beam, smooth_sign};
use crate::params::{finite, non_negative, positive, PlantParams};

/// Which estimator, with its tuning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EstimatorKind {
    /// Backward difference `(x_k − x_{k−1})/Ts` (0 on the first sample).
    Difference,
    /// Backward difference, then `v ← v + α(v_fd − v)`, `α = 1 − e^(−2π·f_c·Ts)`.
    LowPass {
        /// Cut-off `f_c`, Hz. Range: > 0. The simulator's default is 500 Hz.
        cutoff_hz: f64,
    },
    /// Steady-state Kalman filter on `(y, ẏ)` of each mode.
    Kalman {
        /// RMS of the unknown force on each motor, N, white and held per sample (process
        /// noise). Larger trusts the encoder more (higher bandwidth). Default 20 N. Range: > 0.
        force_noise_rms_n: f64,
    },
    /// Steady-state Kalman filter on `(y, ẏ, d)` of each mode: the lumped force `d` is a random
    /// walk. This is the estimator of the [`crate::control::Lqg`] controller.
    KalmanDisturbance {
        /// RMS of the white force on each motor, N, held per sample. Default 20 N. Range: > 0.
        force_noise_rms_n: f64,
        /// Drift of the lumped force on each motor, N/√s: the random walk's increment per
        /// sample has RMS `drift·√Ts`. Larger tracks disturbances faster. Default 2e4 N/√s.
        /// Range: > 0.
        drift_n_per_sqrt_s: f64,
    },
    /// Extended-state observer on `(y, ẏ, d)` of each mode, triple pole at `f_o`.
    Disturbance {
        /// Observer bandwidth `f_o`, Hz: every pole at `e^(−2π·f_o·Ts)`. Default 40 Hz.
        /// Range: > 0 and `< 1/(2π·Ts)` (poles on the positive real axis).
        bandwidth_hz: f64,
    },
}

/// Configuration of an [`Estimator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorParams {
    /// The estimator and its tuning.
    pub kind: EstimatorKind,
    /// Sample period `Ts`, s. Default 5e-4. Range: > 0.
    pub ts_s: f64,
    /// Encoder resolution (one LSB), m: measurement noise variance `LSB²/12` per encoder.
    /// Default 1e-6. Range: > 0 (used by the Kalman filter only).
    pub resolution_m: f64,
    /// End-effector offset at which the mode inertias are taken, m. Default 0.1 (the bench's
    /// default `h`). Range: finite.
    pub h_design_m: f64,
    /// Subtract the design model's Coulomb friction (smooth sign, at the estimated motor
    /// velocities) from the input of the model-based estimators. Default true.
    pub coulomb_in_model: bool,
}

impl Default for EstimatorParams {
    fn default() -> Self {
        Self {
            kind: EstimatorKind::Disturbance { bandwidth_hz: 40.0 },
            ts_s: 5e-4,
            resolution_m: 1e-6,
            h_design_m: 0.1,
            coulomb_in_model: true,
        }
    }
}

impl EstimatorParams {
    /// Checks every field; the error names the field and its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("ts_s", self.ts_s)?;
        positive("resolution_m", self.resolution_m)?;
        finite("h_design_m", self.h_design_m)?;
        match self.kind {
            EstimatorKind::Difference => {}
            EstimatorKind::LowPass { cutoff_hz } => positive("cutoff_hz", cutoff_hz)?,
            EstimatorKind::Kalman { force_noise_rms_n } => {
                positive("force_noise_rms_n", force_noise_rms_n)?
            }
            EstimatorKind::KalmanDisturbance {
                force_noise_rms_n,
                drift_n_per_sqrt_s,
            } => {
                positive("force_noise_rms_n", force_noise_rms_n)?;
                positive("drift_n_per_sqrt_s", drift_n_per_sqrt_s)?;
            }
            EstimatorKind::Disturbance { bandwidth_hz } => {
                positive("bandwidth_hz", bandwidth_hz)?;
                let nyq = 1.0 / (2.0 * core::f64::consts::PI * self.ts_s);
                if bandwidth_hz >= nyq {
                    return Err(ParamError::new(
                        "bandwidth_hz",
                        bandwidth_hz,
                        "must be < 1/(2π·ts_s)",
                    ));
                }
            }
        }
        Ok(())
    }
}

/// What an estimator returns for one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate {
    /// Estimated motor positions `(x1, x2)`, m.
    pub x_m: [f64; 2],
    /// Estimated motor velocities `(ẋ1, ẋ2)`, m/s.
    pub v_mps: [f64; 2],
    /// Estimated lumped disturbance as motor forces `(d1, d2)`, N, acting on the plant (a
    /// controller cancels it by adding `−d`); zero for estimators without a disturbance state.
    pub disturbance_n: [f64; 2],
}

/// One mode of the design model: `J·ÿ + b·ẏ + k·y = f`, in the mode's units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeParams {
    /// Inertia `J`: kg (common mode), kg·m² (differential mode).
    pub inertia: f64,
    /// Damping `b`: N·s/m, N·m·s/rad.
    pub damping: f64,
    /// Stiffness `k`: N/m, N·m/rad.
    pub stiffness: f64,
}

/// The two modes of the design model of `plant` at end-effector offset `h_m`: the diagonal of
/// `M(h)`, of `P⁻ᵀBP⁻¹` and of `K = diag(0, kr)`.
pub fn design_modes(plant: &PlantParams, h_m: f64) -> [ModeParams; 2] {
    let xi = Xi::from_row_slice(&plant.xi());
    let m = mass_matrix(&xi, plant.lb_m, h_m);
    let l = 0.5 * plant.lb_m;
    let bsum = plant.viscous_n_s_per_m[0] + plant.viscous_n_s_per_m[1];
    [
        ModeParams {
            inertia: m[(0, 0)],
            damping: bsum,
            stiffness: 0.0,
        },
        ModeParams {
            inertia: m[(1, 1)],
            damping: bsum * l * l,
            stiffness: plant.kr_nm_per_rad,
        },
    ]
}

/// Exact ZOH model of one mode with a constant-force state: states `(y, ẏ, d)`, input `f`.
/// Returns `(Φ, Γ)`.
pub fn mode_model(mp: &ModeParams, ts_s: f64) -> Result<(Matrix3<f64>, Vector3<f64>), ParamError> {
    positive("inertia", mp.inertia)?;
    non_negative("damping", mp.damping)?;
    non_negative("stiffness", mp.stiffness)?;
    positive("ts_s", ts_s)?;
    let j = mp.inertia;
    #[rustfmt::skip]
    let a = Matrix3::new(
        0.0, 1.0, 0.0,
        -mp.stiffness / j, -mp.damping / j, 1.0 / j,
        0.0, 0.0, 0.0,
    );
    let b = Vector3::new(0.0, 1.0 / j, 0.0);
    zoh::<3, 1, 4>(&a, &b, ts_s).map_err(|e| ParamError::new("inertia", j, e.reason()))
}

/// Typical sizes of the states `(y, ẏ, d)` of a mode with encoder step `q_y` (m or rad): one
/// count, one count per sample, the force that moves one count in one sample. Used to scale
/// the configure-time computations.
pub(crate) fn mode_scales(mp: &ModeParams, q_y: f64, ts_s: f64) -> Vector3<f64> {
    Vector3::new(q_y, q_y / ts_s, mp.inertia * q_y / (ts_s * ts_s))
}

/// One mode's observer in "current" form: predict `x⁻ = Φx̂ + Γf`, correct
/// `x̂ = x⁻ + M·(y − x⁻₀)`. The error obeys `e⁻ₖ₊₁ = Φ(I − MC)e⁻ₖ`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeObserver {
    phi: Matrix3<f64>,
    gamma: Vector3<f64>,
    gain: Vector3<f64>,
    x: Vector3<f64>,
    started: bool,
}

impl ModeObserver {
    /// An observer with the given model and correction gain `M` (states `(y, ẏ, d)`).
    pub fn new(phi: Matrix3<f64>, gamma: Vector3<f64>, gain: Vector3<f64>) -> Self {
        Self {
            phi,
            gamma,
            gain,
            x: Vector3::zeros(),
            started: false,
        }
    }

    /// The Kalman gain (`d` not estimated, `M₂ = 0`) for white force noise of variance
    /// `force_var` (mode units²) held per sample and measurement variance `meas_var`.
    pub fn kalman(
        phi: &Matrix3<f64>,
        gamma: &Vector3<f64>,
        force_var: f64,
        meas_var: f64,
        scales: &Vector3<f64>,
    ) -> Result<Vector3<f64>, linalg::LinalgError> {
        let p2: Matrix2<f64> = phi.fixed_view::<2, 2>(0, 0).into_owned();
        let g2: Vector2<f64> = gamma.fixed_view::<2, 1>(0, 0).into_owned();
        let c = SMatrix::<f64, 1, 2>::new(1.0, 0.0);
        let qw = g2 * g2.transpose() * force_var;
        let rv = SMatrix::<f64, 1, 1>::new(meas_var);
        // Dual DARE: predicted covariance P⁻ (units of the state squared).
        let sx = Vector2::new(1.0 / scales[0], 1.0 / scales[1]);
        let su = SMatrix::<f64, 1, 1>::new(1.0 / scales[0]);
        let sol = linalg::dare_scaled(&p2.transpose(), &c.transpose(), &qw, &rv, &sx, &su)?;
        let s = (c * sol.p * c.transpose())[(0, 0)] + meas_var;
        let m = sol.p * c.transpose() / s;
        Ok(Vector3::new(m[0], m[1], 0.0))
    }

    /// The Kalman gain on all three states for process noise covariance `qw` (per sample, state
    /// units²) and measurement variance `meas_var`.
    pub fn kalman3(
        phi: &Matrix3<f64>,
        qw: &Matrix3<f64>,
        meas_var: f64,
        scales: &Vector3<f64>,
    ) -> Result<Vector3<f64>, linalg::LinalgError> {
        let c = SMatrix::<f64, 1, 3>::new(1.0, 0.0, 0.0);
        let rv = SMatrix::<f64, 1, 1>::new(meas_var);
        let sx = scales.map(|v| 1.0 / v);
        let su = SMatrix::<f64, 1, 1>::new(1.0 / scales[0]);
        let sol = linalg::dare_scaled(&phi.transpose(), &c.transpose(), qw, &rv, &sx, &su)?;
        let s = (c * sol.p * c.transpose())[(0, 0)] + meas_var;
        Ok(sol.p * c.transpose() / s)
    }

    /// The extended-state gain placing all three error poles at `z_pole`: Ackermann on the
    /// scaled `(Φ, C)` gives `L`, and the current-form gain is `M = Φ⁻¹L`.
    pub fn disturbance(
        phi: &Matrix3<f64>,
        z_pole: f64,
        scales: &Vector3<f64>,
    ) -> Result<Vector3<f64>, linalg::LinalgError> {
        let s = Matrix3::from_diagonal(scales);
        let s_inv = Matrix3::from_diagonal(&scales.map(|v| 1.0 / v));
        let phi_s = s_inv * phi * s;
        let c_s = SMatrix::<f64, 1, 3>::new(scales[0], 0.0, 0.0);
        let l_s = place_observer_real(&phi_s, &c_s, z_pole)?;
        let phi_s_inv = phi_s.try_inverse().ok_or(linalg::LinalgError::Singular)?;
        Ok(s * (phi_s_inv * l_s))
    }

    /// The observer's model `(Φ, Γ)` on `(y, ẏ, d)`.
    pub fn model(&self) -> (Matrix3<f64>, Vector3<f64>) {
        (self.phi, self.gamma)
    }

    /// The correction gain `M`.
    pub fn gain(&self) -> Vector3<f64> {
        self.gain
    }

    /// The error transition `Φ(I − MC)` (its eigenvalues are the observer's poles).
    pub fn error_matrix(&self) -> Matrix3<f64> {
        let c = SMatrix::<f64, 1, 3>::new(1.0, 0.0, 0.0);
        self.phi * (Matrix3::identity() - self.gain * c)
    }

    /// Current estimate `(y, ẏ, d)`.
    pub fn state(&self) -> Vector3<f64> {
        self.x
    }

    /// Forgets the estimate; the next measurement starts it at rest.
    pub fn reset(&mut self) {
        self.x = Vector3::zeros();
        self.started = false;
    }

    /// One sample: `f` the mode force applied over the last interval, `y` the measured mode
    /// position. A non-finite `y` skips the correction, a non-finite `f` counts as 0; if the
    /// estimate ever becomes non-finite it restarts from `y` at rest.
    pub fn step(&mut self, y: f64, f: f64) -> Vector3<f64> {
        let f = if f.is_finite() { f } else { 0.0 };
        if !self.started {
            if y.is_finite() {
                self.x = Vector3::new(y, 0.0, 0.0);
                self.started = true;
            }
            return self.x;
        }
        let pred = self.phi * self.x + self.gamma * f;
        let next = if y.is_finite() {
            pred + self.gain * (y - pred[0])
        } else {
            pred
        };
        if next.iter().all(|v| v.is_finite()) {
            self.x = next;
        } else if y.is_finite() {
            self.x = Vector3::new(y, 0.0, 0.0);
        } else {
            self.reset();
        }
        self.x
    }
}

// Boxing the larger variant would need `alloc`; the size difference is accepted.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
enum Inner {
    Diff(DiffVelocity),
    Model { obs: [ModeObserver; 2], has_d: bool },
}

/// An estimator of the motor velocities (and, for [`EstimatorKind::Disturbance`], of the lumped
/// disturbance) from the encoder positions and the applied forces. No allocation, no panic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimator {
    p: EstimatorParams,
    lb_m: f64,
    coulomb_n: [f64; 2],
    sign_width_mps: f64,
    inner: Inner,
    last: Estimate,
}

impl Estimator {
    /// An estimator for the design plant `design` (the controller's model, not the truth).
    pub fn new(design: &PlantParams, p: EstimatorParams) -> Result<Self, ParamError> {
        design.validate()?;
        p.validate()?;
        let ts = p.ts_s;
        let inner = match p.kind {
            EstimatorKind::Difference => Inner::Diff(DiffVelocity::new(ts, None)?),
            EstimatorKind::LowPass { cutoff_hz } => {
                Inner::Diff(DiffVelocity::new(ts, Some(cutoff_hz))?)
            }
            EstimatorKind::Kalman { force_noise_rms_n } => {
                let modes = design_modes(design, p.h_design_m);
                let l = 0.5 * design.lb_m;
                let q = p.resolution_m;
                // Mode measurement variances: x = (x1+x2)/2, θ = (x2−x1)/L_b.
                let meas_var = [
                    q * q / 24.0,
                    2.0 * q * q / 12.0 / (design.lb_m * design.lb_m),
                ];
                // Mode force variances: F1+F2 and ℓ(F2 − F1) of independent motor forces.
                let s2 = force_noise_rms_n * force_noise_rms_n;
                let force_var = [2.0 * s2, 2.0 * l * l * s2];
                let qy = [q, q / design.lb_m];
                let mut obs =
                    [ModeObserver::new(Matrix3::zeros(), Vector3::zeros(), Vector3::zeros()); 2];
                for j in 0..2 {
                    let (phi, gamma) = mode_model(&modes[j], ts)?;
                    let sc = mode_scales(&modes[j], qy[j], ts);
                    let gain = ModeObserver::kalman(&phi, &gamma, force_var[j], meas_var[j], &sc)
                        .map_err(|e| {
                        ParamError::new("force_noise_rms_n", force_noise_rms_n, e.reason())
                    })?;
                    obs[j] = ModeObserver::new(phi, gamma, gain);
                }
                Inner::Model { obs, has_d: false }
            }
            EstimatorKind::KalmanDisturbance {
                force_noise_rms_n,
                drift_n_per_sqrt_s,
            } => {
                let obs = kalman_disturbance_observers(
                    design,
                    &p,
                    force_noise_rms_n,
                    drift_n_per_sqrt_s,
                )?;
                Inner::Model { obs, has_d: true }
            }
            EstimatorKind::Disturbance { bandwidth_hz } => {
                let modes = design_modes(design, p.h_design_m);
                let z = libm::exp(-2.0 * core::f64::consts::PI * bandwidth_hz * ts);
                let qy = [p.resolution_m, p.resolution_m / design.lb_m];
                let mut obs =
                    [ModeObserver::new(Matrix3::zeros(), Vector3::zeros(), Vector3::zeros()); 2];
                for j in 0..2 {
                    let (phi, gamma) = mode_model(&modes[j], ts)?;
                    let sc = mode_scales(&modes[j], qy[j], ts);
                    let gain = ModeObserver::disturbance(&phi, z, &sc)
                        .map_err(|e| ParamError::new("bandwidth_hz", bandwidth_hz, e.reason()))?;
                    obs[j] = ModeObserver::new(phi, gamma, gain);
                }
                Inner::Model { obs, has_d: true }
            }
        };
        Ok(Self {
            p,
            lb_m: design.lb_m,
            coulomb_n: design.coulomb_n,
            sign_width_mps: design.friction_width_mps,
            inner,
            last: Estimate::default(),
        })
    }

    /// The configuration in use.
    pub fn params(&self) -> &EstimatorParams {
        &self.p
    }

    /// The mode observers (common, differential) of a model-based estimator.
    pub fn mode_observers(&self) -> Option<&[ModeObserver; 2]> {
        match &self.inner {
            Inner::Model { obs, .. } => Some(obs),
            Inner::Diff(_) => None,
        }
    }

    /// True when the estimator has a disturbance state.
    pub fn has_disturbance(&self) -> bool {
        matches!(self.inner, Inner::Model { has_d: true, .. })
    }

    /// The last estimate.
    pub fn last(&self) -> Estimate {
        self.last
    }

    /// Forgets all history.
    pub fn reset(&mut self) {
        match &mut self.inner {
            Inner::Diff(d) => d.reset(),
            Inner::Model { obs, .. } => obs.iter_mut().for_each(ModeObserver::reset),
        }
        self.last = Estimate::default();
    }

    /// One sample: encoder positions `x_m` (m) at `t_k` and the motor forces `u_applied_n` (N)
    /// that acted over `[t_{k−1}, t_k)`. Non-finite inputs never reach the output: a non-finite
    /// position is skipped (the model predicts on), a non-finite force counts as 0 N.
    pub fn step(&mut self, x_m: [f64; 2], u_applied_n: [f64; 2]) -> Estimate {
        self.step_with_period(x_m, u_applied_n, self.p.ts_s)
    }

    /// [`Estimator::step`] with the measured period `period_s` (s) since the last sample. The
    /// difference/low-pass estimators divide by it and recompute their filter coefficient for
    /// it (clamped by [`crate::control::clamp_period`]); the model-based ones keep the
    /// configure-time `Φ(Ts)` (a ZOH per sample would cost a matrix exponential), so a period
    /// error enters them as model error. `period_s = ts_s` is bit-identical to `step`.
    pub fn step_with_period(
        &mut self,
        x_m: [f64; 2],
        u_applied_n: [f64; 2],
        period_s: f64,
    ) -> Estimate {
        let est = match &mut self.inner {
            Inner::Diff(d) => {
                let v = d.step_with_period(x_m, period_s);
                Estimate {
                    x_m: d.last_position().unwrap_or([0.0; 2]),
                    v_mps: v,
                    disturbance_n: [0.0; 2],
                }
            }
            Inner::Model { obs, has_d } => {
                let y = beam_from_motor(self.lb_m, x_m[0], x_m[1]);
                let mut f = v_from_motor_forces(self.lb_m, u_applied_n);
                if self.p.coulomb_in_model {
                    // Design Coulomb friction at the velocities estimated for the last interval.
                    let s0 = obs[0].state();
                    let s1 = obs[1].state();
                    let vm = motor_from_beam(self.lb_m, s0[1], s1[1]);
                    let fc = [
                        self.coulomb_n[0] * smooth_sign(vm[0], self.sign_width_mps),
                        self.coulomb_n[1] * smooth_sign(vm[1], self.sign_width_mps),
                    ];
                    f -= v_from_motor_forces(self.lb_m, fc);
                }
                let a = obs[0].step(y[0], f[0]);
                let b = obs[1].step(y[1], f[1]);
                let d = if *has_d {
                    motor_forces_from_v(self.lb_m, Vector2::new(a[2], b[2]))
                } else {
                    [0.0; 2]
                };
                Estimate {
                    x_m: motor_from_beam(self.lb_m, a[0], b[0]),
                    v_mps: motor_from_beam(self.lb_m, a[1], b[1]),
                    disturbance_n: d,
                }
            }
        };
        let clean = |v: [f64; 2]| v.map(|e| if e.is_finite() { e } else { 0.0 });
        self.last = Estimate {
            x_m: clean(est.x_m),
            v_mps: clean(est.v_mps),
            disturbance_n: clean(est.disturbance_n),
        };
        self.last
    }
}

/// The baseline velocity estimate of both motors: backward difference of the encoder
/// positions, optionally through the first-order low-pass `v ← v + α(v_fd − v)`,
/// `α = 1 − e^(−2π·f_c·Δt)`. The simulator's sensor chain uses this filter, so a real loop and
/// the simulator compute the same velocities from the same readings. No plant model needed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiffVelocity {
    ts_s: f64,
    cutoff_hz: Option<f64>,
    /// `α` at the nominal `ts_s` (1 for the pure difference).
    alpha: f64,
    prev: Option<[f64; 2]>,
    v_mps: [f64; 2],
}

impl Default for DiffVelocity {
    /// The pure difference at the bench's 0.5 ms.
    fn default() -> Self {
        Self {
            ts_s: 5e-4,
            cutoff_hz: None,
            alpha: 1.0,
            prev: None,
            v_mps: [0.0; 2],
        }
    }
}

impl DiffVelocity {
    /// A filter at nominal period `ts_s` (s, > 0) with low-pass cut-off `cutoff_hz` (Hz, > 0),
    /// or the pure difference for `None`. The first estimate is 0 m/s.
    pub fn new(ts_s: f64, cutoff_hz: Option<f64>) -> Result<Self, ParamError> {
        positive("ts_s", ts_s)?;
        if let Some(fc) = cutoff_hz {
            positive("cutoff_hz", fc)?;
        }
        Ok(Self {
            ts_s,
            cutoff_hz,
            alpha: Self::alpha_for(cutoff_hz, ts_s),
            prev: None,
            v_mps: [0.0; 2],
        })
    }

    fn alpha_for(cutoff_hz: Option<f64>, dt_s: f64) -> f64 {
        match cutoff_hz {
            None => 1.0,
            Some(fc) => 1.0 - libm::exp(-2.0 * core::f64::consts::PI * fc * dt_s),
        }
    }

    /// One sample at the nominal period.
    pub fn step(&mut self, x_m: [f64; 2]) -> [f64; 2] {
        self.step_with_period(x_m, self.ts_s)
    }

    /// One sample, `period_s` (s) after the last: the difference divides by the clamped
    /// period and `α` is recomputed for it. A non-finite position skips the sample (the
    /// estimate is held); a non-finite result restarts the estimate at 0 m/s.
    pub fn step_with_period(&mut self, x_m: [f64; 2], period_s: f64) -> [f64; 2] {
        if !x_m.iter().all(|x| x.is_finite()) {
            return self.v_mps;
        }
        if let Some(pv) = self.prev {
            let dt = crate::control::clamp_period(period_s, self.ts_s);
            let alpha = if dt == self.ts_s {
                self.alpha
            } else {
                Self::alpha_for(self.cutoff_hz, dt)
            };
            for i in 0..2 {
                let fd = (x_m[i] - pv[i]) / dt;
                let nv = self.v_mps[i] + alpha * (fd - self.v_mps[i]);
                self.v_mps[i] = if nv.is_finite() { nv } else { 0.0 };
            }
        }
        self.prev = Some(x_m);
        self.v_mps
    }

    /// The last velocity estimate, m/s.
    pub fn velocity(&self) -> [f64; 2] {
        self.v_mps
    }

    /// The last accepted position, m (`None` before the first finite sample).
    pub fn last_position(&self) -> Option<[f64; 2]> {
        self.prev
    }

    /// Starts from `x_m` at rest (no difference across the gap): used when a loop is enabled
    /// from the current reading.
    pub fn prime(&mut self, x_m: [f64; 2]) {
        self.v_mps = [0.0; 2];
        self.prev = if x_m.iter().all(|x| x.is_finite()) {
            Some(x_m)
        } else {
            None
        };
    }

    /// Forgets all history.
    pub fn reset(&mut self) {
        self.prev = None;
        self.v_mps = [0.0; 2];
    }
}

/// Raw encoder counts in, the controller's [`crate::control::Measurement`] out: counts times
/// the resolution give the positions, a [`DiffVelocity`] gives the velocities. The end-effector
/// axis (`h`, `ḣ`) is passed through. Fixed size, no allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderPipeline {
    resolution_m: [f64; 2],
    offset_m: [f64; 2],
    vel: DiffVelocity,
}

impl EncoderPipeline {
    /// A pipeline for encoders of `resolution_m` (m per count, > 0, per motor) whose count 0 is
    /// at `offset_m` (m, finite), with the velocity filter `vel`.
    pub fn new(
        resolution_m: [f64; 2],
        offset_m: [f64; 2],
        vel: DiffVelocity,
    ) -> Result<Self, ParamError> {
        positive("resolution_m[0]", resolution_m[0])?;
        positive("resolution_m[1]", resolution_m[1])?;
        finite("offset_m[0]", offset_m[0])?;
        finite("offset_m[1]", offset_m[1])?;
        Ok(Self {
            resolution_m,
            offset_m,
            vel,
        })
    }

    /// Positions, m, of the counts.
    pub fn positions_m(&self, counts: [i64; 2]) -> [f64; 2] {
        [
            self.offset_m[0] + counts[0] as f64 * self.resolution_m[0],
            self.offset_m[1] + counts[1] as f64 * self.resolution_m[1],
        ]
    }

    /// One sample `period_s` (s) after the last: counts of both encoders, the end-effector's
    /// `h_m` (m) and `hd_mps` (m/s).
    pub fn measure(
        &mut self,
        counts: [i64; 2],
        period_s: f64,
        h_m: f64,
        hd_mps: f64,
    ) -> crate::control::Measurement {
        let x_m = self.positions_m(counts);
        let v_mps = self.vel.step_with_period(x_m, period_s);
        crate::control::Measurement {
            x_m,
            v_mps,
            h_m,
            hd_mps,
        }
    }

    /// The velocity filter (e.g. to [`DiffVelocity::prime`] it on activation).
    pub fn velocity_filter_mut(&mut self) -> &mut DiffVelocity {
        &mut self.vel
    }

    /// Forgets all history.
    pub fn reset(&mut self) {
        self.vel.reset();
    }
}

/// Mode measurement variances of `(x, θ)` for encoder step `q` (m): `q²/24` and
/// `2·(q²/12)/L_b²` (m², rad²).
fn mode_meas_var(q: f64, lb_m: f64) -> [f64; 2] {
    [q * q / 24.0, 2.0 * q * q / 12.0 / (lb_m * lb_m)]
}

/// The two observers of [`EstimatorKind::KalmanDisturbance`].
fn kalman_disturbance_observers(
    design: &PlantParams,
    p: &EstimatorParams,
    force_noise_rms_n: f64,
    drift_n_per_sqrt_s: f64,
) -> Result<[ModeObserver; 2], ParamError> {
    let modes = design_modes(design, p.h_design_m);
    let l = 0.5 * design.lb_m;
    let q = p.resolution_m;
    let meas_var = mode_meas_var(q, design.lb_m);
    // Independent motor forces F1, F2 map to F1 + F2 (N) and ℓ(F2 − F1) (N·m).
    let mode_gain2 = [2.0, 2.0 * l * l];
    let s2 = force_noise_rms_n * force_noise_rms_n;
    let w2 = drift_n_per_sqrt_s * drift_n_per_sqrt_s * p.ts_s;
    let qy = [q, q / design.lb_m];
    let mut obs = [ModeObserver::new(Matrix3::zeros(), Vector3::zeros(), Vector3::zeros()); 2];
    for j in 0..2 {
        let (phi, gamma) = mode_model(&modes[j], p.ts_s)?;
        let mut qw = gamma * gamma.transpose() * (s2 * mode_gain2[j]);
        qw[(2, 2)] += w2 * mode_gain2[j];
        let sc = mode_scales(&modes[j], qy[j], p.ts_s);
        let gain = ModeObserver::kalman3(&phi, &qw, meas_var[j], &sc)
            .map_err(|e| ParamError::new("drift_n_per_sqrt_s", drift_n_per_sqrt_s, e.reason()))?;
        obs[j] = ModeObserver::new(phi, gamma, gain);
    }
    Ok(obs)
}
