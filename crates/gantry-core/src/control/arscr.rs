//! ARSCR — adaptive robust synchronous control on the rigid-assumed model (Section 3) — and
//! RSCR, the same law with the adaptation switched off (the estimate held at `ξ0`).
//!
//! # The law (paper equations, errata 7–11 of `DESIGN.md` applied)
//!
//! Beam coordinates from the encoders: `y1 = x_θ = P·x_L = ((x1+x2)/2, (x2−x1)/L_b)`,
//! `y2 = P·ẋ_L`; reference `x_θd = (x_d, 0)`.
//!
//! ```text
//! z1 = x_θ − x_θd                                   (15)
//! z2 = ż1 + K1·z1 = y2 − y2eq,   y2eq = ẏ1d − K1·z1
//! a  = ẏ2eq = ÿ1d − K1·(y2 − ẏ1d)                   (erratum 7)
//! Ξᵀ = regressor(y1, y2, a, h, ḣ)                   (2×9, crate::design::regressor)
//! v_a  = Ξᵀ·ξ̂                                       (24)
//! v_s1 = −K2·z2                                     (25)
//! v_s2,i = −g_i·z2,i,  g_i = min(h_i²/(2ε), cap_i)  (28, element-wise, erratum 11)
//! h_i  = ‖Ξ_i‖·‖ξ_M‖ + δ_d,i,  ξ_M = ξmax − ξmin    (Appendix A)
//! v = v_a + v_s1 + v_s2,   u = Pᵀ·v, then ±peak saturation   (23, erratum 9)
//! ξ̂̇ = Proj(Γ·τ),  τ = −Ξ·z2                        (20, 30)
//! ```
//!
//! `Ξ_i` is the i-th column of `Ξ` (9×2), i.e. the i-th row of the regressor.
//!
//! **Sign of the adaptation, re-derived.** With the model `Ξᵀ(a = ẏ2)·ξ = v − d` one gets
//! `M·ż2 = v − Ξᵀξ − d` (16), so with `v_a = Ξᵀξ̂`:
//! `M·ż2 = Ξᵀξ̃ − K2·z2 + v_s2 − d`, `ξ̃ = ξ̂ − ξ`. For
//! `V_θ = ½z1ᵀMz1 + ½z2ᵀMz2 + ½ξ̃ᵀΓ⁻¹ξ̃`,
//! `V̇_θ = −zᵀΛ2z + z2ᵀ(v_s2 − d) + z2ᵀΞᵀξ̃ + ξ̃ᵀΓ⁻¹ξ̂̇`, and the cross term cancels iff
//! `ξ̂̇ = −Γ·Ξ·z2`, i.e. `τ = −Ξz2` (30). Intuition: a mass estimate too low leaves the
//! acceleration under-compensated, `z2` lags (negative while `a > 0`), and `−γ·a·z2 > 0`
//! raises the estimate. A unit test and `tests/controllers.rs` check this direction.
//!
//! **Discrete time.** The law is evaluated once per sample `Ts`, its command held (ZOH); the
//! adaptation is a forward-Euler step through [`BoxProjection::step`], which keeps `ξ̂` inside
//! `[ξmin, ξmax]` for any input. The state-dependent gain `h_i²/(2ε)` grows without bound with
//! the regressor (‖ξ_M‖ ≈ 7 000 is dominated by `kr`), while a sampled loop
//! `M·ż2 = −G·z2` held over `Ts` has the per-sample pole `1 − Ts·G/M`: stable only for
//! `Ts·G/M < 2`, and the bench's velocity estimate (finite difference + low-pass) adds lag that
//! shrinks that limit. So the total `z2` gain is capped:
//! `K2,i + g_i ≤ κ·M_ii(ξmin, h)/Ts`, with `κ =` [`ArscrParams::loop_gain_cap`]. Using the masses
//! of `ξmin` makes the cap hold for every plant inside the bounds. With the gain capped,
//! inequality (27) still holds with `ε_eff = Σ h_i²/(4·g_i) ≥ ε` (reported in
//! [`Signals::epsilon_eff_w`]): the robust term keeps `z2ᵀv_s2 ≤ 0` (26) and Theorem 1's bound
//! holds with `ε_eff` in place of `ε`.
//!
//! **Saturation.** While a motor command saturates, the error is not caused by the parameter
//! error, so (by default) the adaptation is frozen for that sample
//! ([`ArscrParams::freeze_adaptation_when_saturated`]).
//!
//! **Reported.** `V = ½z1ᵀM̂z1 + ½z2ᵀM̂z2` (29) and `λ = 2σmin(Λ2)/σmax(M̂)` (Theorem 1) with
//! `M̂ = M(ξ̂, h)`, the controller's current estimate of the mass matrix (the true `M` is unknown
//! to the controller; a test recomputes both with the true `M` from `z1`, `z2`). `Λ2` is
//! symmetrised: `zᵀΛ2z` only sees its symmetric part. `λ` depends on `M̂` alone (with `K1`,
//! `K2`). Only logging needs `V` and `λ`: they are computed when [`Controller::signals`] is
//! read, not by `update()`; `λ` is recomputed only when `M̂` changes, by Newton from the last
//! value (Weyl's bound gives a start left of the new root); it agrees with [`theorem1_lambda`] to 1e-9
//! relative (`tests/equivalence.rs` measures 4e-13). The robust-gain caps, which depend on `h`
//! only, are likewise kept while `h` does not change.
//!
//! **Bad measurements.** See [`super::guard`]: a rejected sample touches no state (no NaN can
//! reach `ξ̂`) and returns the last good command, then zero.

use core::sync::atomic::{AtomicBool, AtomicU32, Ordering};

use nalgebra::{Matrix2, Matrix4, Vector2};

use super::guard::{GuardParams, MeasurementGuard};
use super::projection::BoxProjection;
use super::{
    limit, rejected_signals, tracking_signals_at, Command, Controller, Measurement, Signals,
};
use crate::design::{self, DesignSignals, Xi};
use crate::error::ParamError;
use crate::model::beam_from_motor;
use crate::params::{finite, non_negative, positive, ForceLimits, PAPER_XI};
use crate::trajectory::RefSample;

/// Printed bounds `ξmax` of Section 4.2 (units of [`crate::params::XI_UNITS`]).
pub const PAPER_XI_MAX: [f64; 9] = [35.0, 35.0, 5.0, 3.0, 100.0, 100.0, 450.0, 450.0, 15_000.0];
/// Printed bounds `ξmin` of Section 4.2 (units of [`crate::params::XI_UNITS`]).
pub const PAPER_XI_MIN: [f64; 9] = [25.0, 25.0, 4.0, 1.5, 40.0, 40.0, 20.0, 20.0, 8_000.0];
/// Printed adaptation rates `Γ = diag(1,…,1, 10000)` (erratum 8), in SI units of
/// `ξ_j`-unit² per (W·s) — see [`ArscrParams::gamma`].
pub const PAPER_GAMMA: [f64; 9] = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 10_000.0];

const GAMMA_F: [&str; 9] = [
    "gamma[0]", "gamma[1]", "gamma[2]", "gamma[3]", "gamma[4]", "gamma[5]", "gamma[6]", "gamma[7]",
    "gamma[8]",
];
const XI_MIN_F: [&str; 9] = [
    "xi_min[0]",
    "xi_min[1]",
    "xi_min[2]",
    "xi_min[3]",
    "xi_min[4]",
    "xi_min[5]",
    "xi_min[6]",
    "xi_min[7]",
    "xi_min[8]",
];
const XI_MAX_F: [&str; 9] = [
    "xi_max[0]",
    "xi_max[1]",
    "xi_max[2]",
    "xi_max[3]",
    "xi_max[4]",
    "xi_max[5]",
    "xi_max[6]",
    "xi_max[7]",
    "xi_max[8]",
];
const XI0_F: [&str; 9] = [
    "xi0[0]", "xi0[1]", "xi0[2]", "xi0[3]", "xi0[4]", "xi0[5]", "xi0[6]", "xi0[7]", "xi0[8]",
];

/// Parameters of ARSCR / RSCR. All SI; `ξ`-shaped arrays follow [`crate::params::XI_NAMES`].
///
/// Two presets: [`ArscrParams::bench`] (the default: the paper's `K1`, `K2`, bounds and `ξ0`,
/// with the values the paper does not give — and an adaptation rate that does something in SI
/// units — chosen for the simulated bench, see `docs/CONTROLLERS.md`) and
/// [`ArscrParams::paper_as_printed`] (every printed number literally in SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArscrParams {
    /// Sampling period `Ts`, s: the Euler step of the adaptation and the discrete-time gain
    /// cap. Default 0.5e-3 (Section 4.1). Range: > 0.
    pub ts_s: f64,
    /// Motor distance `L_b` the controller assumes, m. Default 0.8 (as the plant default).
    /// Range: > 0.
    pub lb_m: f64,
    /// Velocity scale of the Coulomb sign in the regressor, m/s (`sign(v) ≈ tanh(v/w)`).
    /// Default 5e-3: a few times the noise of a 1 µm encoder's filtered finite difference, so the
    /// friction feedforward does not chatter at standstill. Range: ≥ 0 (0 = exact sign).
    pub sign_width_mps: f64,
    /// `K1 = diag(k11, k12)`, 1/s. Default (200, 180) (Section 4.2). Range: ≥ 0.
    pub k1_per_s: [f64; 2],
    /// `K2 = diag(k21, k22)` in (N·s/m, N·m·s/rad). Default (300, 200) (Section 4.2, read in
    /// SI). Range: ≥ 0.
    pub k2: [f64; 2],
    /// Adaptation rates `Γ = diag(γ1..γ9)`: `ξ̂̇_j = −γ_j·(Ξ·z2)_j`, so `γ_j` has units of
    /// `ξ_j`² per joule. Default: see [`ArscrParams::bench`]. Range: ≥ 0.
    pub gamma: [f64; 9],
    /// Lower bounds `ξmin`. Default [`PAPER_XI_MIN`]. Range: finite, ≤ `xi_max`.
    pub xi_min: [f64; 9],
    /// Upper bounds `ξmax`. Default [`PAPER_XI_MAX`]. Range: finite.
    pub xi_max: [f64; 9],
    /// Initial estimate `ξ0` (RSCR's constant estimate). Default Table 2 ([`PAPER_XI`]).
    /// Range: inside `[xi_min, xi_max]`.
    pub xi0: [f64; 9],
    /// `ε` of (27), (28), W (the bound `V̇ ≤ −λV + ε`). Not in the paper; default 0.08 — see
    /// [`ArscrParams::bench`]. Range: > 0.
    pub epsilon_w: f64,
    /// `δ_d`, the bound on the lumped uncertainty `|d|` (18), in (N, N·m). Not in the paper;
    /// default (100, 40). Range: ≥ 0.
    pub delta_d: [f64; 2],
    /// `κ`, the largest per-sample loop gain `Ts·(K2,i + g_i)/M_ii(ξmin)` the robust feedback may
    /// reach, dimensionless. Default 0.5. Range: (0, 2) (2 is the ZOH stability limit without
    /// any measurement lag).
    pub loop_gain_cap: f64,
    /// `true` for ARSCR, `false` for RSCR (estimate held at `ξ0`).
    pub adaptation: bool,
    /// Freeze the adaptation on samples where a motor command saturates. Default `true`.
    pub freeze_adaptation_when_saturated: bool,
}

impl Default for ArscrParams {
    fn default() -> Self {
        Self::bench()
    }
}

impl ArscrParams {
    /// The preset for the simulated paper bench (0.5 ms, 1 µm encoders, 4000 N): the printed
    /// `K1`, `K2`, `ξmin`, `ξmax`, `ξ0`, plus (reasons and the sweeps behind them in
    /// `docs/CONTROLLERS.md`):
    ///
    /// - `Γ = diag(2e4, 2e4, 2e4, 2e4, 1e5, 1e5, 2e5, 2e5, 1e4)`: with the printed
    ///   `Γ = diag(1,…,1, 1e4)` read in SI the estimates move by ~1e-3 of their unit per second
    ///   (`z2` is mm/s), i.e. not at all in 20 s. These rates make the friction estimates settle
    ///   within ~2 s on S1 and S2; 3× more gains little and lets estimates wander to the bounds,
    ///   3× less is visibly slower. `kr` keeps the printed 1e4 (θ is ~1e-5 rad: not excitable).
    /// - `δ_d = (100 N, 40 N·m)`: cogging, cable forces and friction-model error the model does
    ///   not have. `ε = 0.08 W`: just under the largest `ε` (≈ 0.09 W) for which the robust gain
    ///   `δ²/(2ε)` is already at its discrete-time cap at standstill. Otherwise the gain would
    ///   drop at every velocity reversal (where the regressor's Coulomb entries vanish), exactly
    ///   when the friction flips; the sweeps show the stiffest stable loop tracks best.
    /// - `κ = 0.5`: stable with margin also with a one-sample computation delay (κ = 1 is
    ///   slightly better without delay but limit-cycles with it); since `M ≥ M(ξmin)`, the true
    ///   per-sample loop gain is ≤ 0.5.
    /// - `sign_width_mps = 5e-3`, adaptation on, frozen while saturated.
    pub const fn bench() -> Self {
        Self {
            ts_s: 0.5e-3,
            lb_m: 0.8,
            sign_width_mps: 5e-3,
            k1_per_s: [200.0, 180.0],
            k2: [300.0, 200.0],
            gamma: [2e4, 2e4, 2e4, 2e4, 1e5, 1e5, 2e5, 2e5, 1e4],
            xi_min: PAPER_XI_MIN,
            xi_max: PAPER_XI_MAX,
            xi0: PAPER_XI,
            epsilon_w: 0.08,
            delta_d: [100.0, 40.0],
            loop_gain_cap: 0.5,
            adaptation: true,
            freeze_adaptation_when_saturated: true,
        }
    }

    /// Every number Section 4.2 prints, literally in SI (`Γ = diag(1,…,1, 1e4)`), with the
    /// unprinted `ε`, `δ_d`, `κ`, sign width and `L_b` of [`ArscrParams::bench`].
    pub const fn paper_as_printed() -> Self {
        Self {
            gamma: PAPER_GAMMA,
            ..Self::bench()
        }
    }

    /// The same parameters as RSCR (adaptation off).
    pub const fn rscr(self) -> Self {
        Self {
            adaptation: false,
            ..self
        }
    }

    /// Checks every field; the error names the first offending field and its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("ts_s", self.ts_s)?;
        positive("lb_m", self.lb_m)?;
        non_negative("sign_width_mps", self.sign_width_mps)?;
        non_negative("k1_per_s[0]", self.k1_per_s[0])?;
        non_negative("k1_per_s[1]", self.k1_per_s[1])?;
        non_negative("k2[0]", self.k2[0])?;
        non_negative("k2[1]", self.k2[1])?;
        for j in 0..9 {
            non_negative(GAMMA_F[j], self.gamma[j])?;
            finite(XI_MIN_F[j], self.xi_min[j])?;
            finite(XI_MAX_F[j], self.xi_max[j])?;
            finite(XI0_F[j], self.xi0[j])?;
            if self.xi_min[j] > self.xi_max[j] {
                return Err(ParamError::new(
                    XI_MIN_F[j],
                    self.xi_min[j],
                    "must be <= xi_max of the same entry",
                ));
            }
            if self.xi0[j] < self.xi_min[j] || self.xi0[j] > self.xi_max[j] {
                return Err(ParamError::new(
                    XI0_F[j],
                    self.xi0[j],
                    "must lie within [xi_min, xi_max]",
                ));
            }
        }
        // The masses of ξmin set the gain cap and must give a positive mass matrix.
        for (name, v) in XI_MIN_F.iter().zip(&self.xi_min).take(4) {
            positive(name, *v)?;
        }
        positive("epsilon_w", self.epsilon_w)?;
        non_negative("delta_d[0]", self.delta_d[0])?;
        non_negative("delta_d[1]", self.delta_d[1])?;
        positive("loop_gain_cap", self.loop_gain_cap)?;
        if self.loop_gain_cap >= 2.0 {
            return Err(ParamError::new(
                "loop_gain_cap",
                self.loop_gain_cap,
                "must be < 2 (discrete-time stability limit)",
            ));
        }
        Ok(())
    }
}

/// ARSCR, or RSCR with [`ArscrParams::adaptation`] `= false`. See the module docs.
///
/// Not `Copy`: the memo of `λ` is filled lazily by [`Controller::signals`] (atomics, so the
/// controller stays `Sync`).
#[derive(Clone, Debug)]
pub struct Arscr {
    p: ArscrParams,
    limits: ForceLimits,
    guard: MeasurementGuard,
    proj: BoxProjection<9>,
    xi_hat: [f64; 9],
    /// `‖ξmax − ξmin‖` in mixed ξ units.
    xi_m_norm: f64,
    /// Robust-gain cap of the `x` row, `max(κ·M11(ξmin)/Ts − K2,1, 0)` (independent of `h`).
    cap_x: f64,
    /// The `θ` row's cap and the `h` (m) it is for (it depends on `h` only).
    cap_theta: CapMemo,
    /// Theorem 1's `λ`, computed when the signals are read ([`Controller::signals`]), not by
    /// `update()`: only logging needs it.
    lambda: SharedLambdaMemo,
    /// What the last `update()` computed that the signals are made of.
    last: Last,
}

/// The raw values of the last sample; [`Controller::signals`] builds the [`Signals`] (with the
/// Lyapunov value and `λ`) from them, so `update()` does not pay for what only logging reads.
#[derive(Clone, Copy, Debug)]
enum Last {
    /// No sample since construction or `reset()`.
    None,
    /// The measurement was rejected; the fallback command, N.
    Rejected([f64; 2]),
    /// A tracking sample.
    Tracked(Tracked),
}

/// The values of one accepted sample the signals need.
#[derive(Clone, Copy, Debug)]
struct Tracked {
    z1: Vector2<f64>,
    z2: Vector2<f64>,
    /// The masses `(m1, m2, mb, mh)` of `ξ̂` before this sample's adaptation step, kg, and
    /// `h`, m: `M̂ = M(ξ̂, h)` is built from them when the signals are read.
    masses: [f64; 4],
    h_m: f64,
    g: [f64; 2],
    eps_eff: f64,
    /// Unsaturated command, N.
    u: [f64; 2],
    /// Measured motor positions and the reference position, m (for the tracking errors).
    x_m: [f64; 2],
    pos_m: f64,
}

/// The `θ` row's robust-gain cap for one `h`, kept while `h` does not change.
#[derive(Clone, Copy, Debug)]
struct CapMemo {
    /// End-effector offset the cap is for, m; NaN before the first sample.
    h_m: f64,
    /// The cap, N·m·s/rad.
    cap: f64,
}

/// `max(κ·M_ii(ξmin, h)/Ts − K2,i, 0)`: the discrete-time cap on the robust gain of row `i`.
#[inline]
fn gain_cap(p: &ArscrParams, m_ii: f64, i: usize) -> f64 {
    (p.loop_gain_cap * m_ii / p.ts_s - p.k2[i]).max(0.0)
}

impl Arscr {
    /// ARSCR or RSCR (per `p.adaptation`) with validated parameters and limits.
    pub fn new(p: ArscrParams, limits: ForceLimits) -> Result<Self, ParamError> {
        p.validate()?;
        limits.validate()?;
        let proj = BoxProjection::new(p.xi_min, p.xi_max)?;
        let mut s = 0.0;
        for j in 0..9 {
            let d = p.xi_max[j] - p.xi_min[j];
            s += d * d;
        }
        // M11(ξmin) does not depend on h: its cap is computed once.
        let m_min = design::mass_matrix(&Xi::from_row_slice(&p.xi_min), p.lb_m, 0.0);
        Ok(Self {
            p,
            limits,
            guard: MeasurementGuard::default(),
            proj,
            xi_hat: p.xi0,
            xi_m_norm: libm::sqrt(s),
            cap_x: gain_cap(&p, m_min[(0, 0)], 0),
            cap_theta: CapMemo {
                h_m: f64::NAN,
                cap: f64::NAN,
            },
            lambda: SharedLambdaMemo::new(LambdaMemo::EMPTY),
            last: Last::None,
        })
    }

    /// RSCR: the same law with the adaptation off, the estimate held at `p.xi0`.
    pub fn rscr(p: ArscrParams, limits: ForceLimits) -> Result<Self, ParamError> {
        Self::new(p.rscr(), limits)
    }

    /// The same controller with other measurement-guard thresholds.
    pub fn with_guard(mut self, g: GuardParams) -> Result<Self, ParamError> {
        self.guard = MeasurementGuard::new(g)?;
        Ok(self)
    }

    /// The parameters in use.
    pub fn params(&self) -> &ArscrParams {
        &self.p
    }

    /// The current estimate `ξ̂` (units of [`crate::params::XI_UNITS`]).
    pub fn xi_hat(&self) -> [f64; 9] {
        self.xi_hat
    }

    /// `‖ξ_M‖ = ‖ξmax − ξmin‖`, the bound on `‖ξ̃‖` used in `h_i`.
    pub fn xi_m_norm(&self) -> f64 {
        self.xi_m_norm
    }
}

/// The symmetric part of Theorem 1's `Λ2 = [[M·K1, −M/2], [−M/2, K2]]` (only it enters
/// `zᵀΛ2z`), for a mass matrix `M` and gains `K1` (1/s), `K2`.
pub fn lambda2_symmetric(m: &Matrix2<f64>, k1: [f64; 2], k2: [f64; 2]) -> Matrix4<f64> {
    // sym(M·K1)_ij = M_ij·(k1_i + k1_j)/2; off-diagonal block −M/2; K2 block diagonal.
    let a01 = m[(0, 1)] * 0.5 * (k1[0] + k1[1]);
    #[rustfmt::skip]
    let s = Matrix4::new(
        m[(0, 0)] * k1[0], a01,               -0.5 * m[(0, 0)], -0.5 * m[(0, 1)],
        a01,               m[(1, 1)] * k1[1], -0.5 * m[(1, 0)], -0.5 * m[(1, 1)],
        -0.5 * m[(0, 0)],  -0.5 * m[(1, 0)],  k2[0],            0.0,
        -0.5 * m[(0, 1)],  -0.5 * m[(1, 1)],  0.0,              k2[1],
    );
    s
}

/// `λ = 2σmin(sym Λ2)/σmax(M)` of Theorem 1 for a mass matrix `M` and gains `K1`, `K2`
/// (1/s). Negative when `Λ2` is not positive definite.
pub fn theorem1_lambda(m: &Matrix2<f64>, k1: [f64; 2], k2: [f64; 2]) -> f64 {
    let smin = min_eig_sym4(&lambda2_symmetric(m, k1, k2));
    let mmax = max_eig_sym2(m);
    if mmax > 0.0 {
        2.0 * smin / mmax
    } else {
        f64::NAN
    }
}

/// Largest eigenvalue of a symmetric 2×2 matrix.
pub fn max_eig_sym2(m: &Matrix2<f64>) -> f64 {
    let (a, b, d) = (m[(0, 0)], 0.5 * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
    let mean = 0.5 * (a + d);
    let r = libm::hypot(0.5 * (a - d), b);
    mean + r
}

/// Smallest eigenvalue of a symmetric 4×4 matrix, allocation-free and branch-light: Newton's
/// method on the characteristic polynomial from a Gershgorin lower bound. For a polynomial with
/// only real roots Newton started left of the smallest root converges to it monotonically.
pub fn min_eig_sym4(s: &Matrix4<f64>) -> f64 {
    let s2 = s * s;
    let p1 = s.trace();
    let p2 = s2.trace();
    let p3 = (s2 * s).trace();
    // det(μI − S) = μ⁴ + c3μ³ + c2μ² + c1μ + c0.
    let c3 = -p1;
    let c2 = 0.5 * (p1 * p1 - p2);
    let c1 = -(p1 * p1 * p1 - 3.0 * p1 * p2 + 2.0 * p3) / 6.0;
    let c0 = s.determinant();
    let mut lo = f64::INFINITY;
    let mut scale = 0.0f64;
    for i in 0..4 {
        let mut r = 0.0;
        for j in 0..4 {
            if j != i {
                r += s[(i, j)].abs();
            }
        }
        lo = lo.min(s[(i, i)] - r);
        scale = scale.max(s[(i, i)].abs() + r);
    }
    if !lo.is_finite() || !scale.is_finite() {
        return f64::NAN;
    }
    smallest_root_from_left([c3, c2, c1, c0], lo, scale)
}

/// The smallest root of `μ⁴ + c3μ³ + c2μ² + c1μ + c0` (all roots real) by Newton's method
/// from `start`, a point left of it; stops when a step is below `1e-14·scale` or would go
/// backwards (rounding near the root), after 60 steps at most.
#[inline]
fn smallest_root_from_left(c: [f64; 4], start: f64, scale: f64) -> f64 {
    let [c3, c2, c1, c0] = c;
    let mut mu = start;
    for _ in 0..60 {
        let f = (((mu + c3) * mu + c2) * mu + c1) * mu + c0;
        let df = ((4.0 * mu + 3.0 * c3) * mu + 2.0 * c2) * mu + c1;
        if df == 0.0 || !df.is_finite() {
            break;
        }
        let step = f / df;
        let next = mu - step;
        // Monotone from the left: never step backwards (rounding near the root).
        if next.partial_cmp(&mu) != Some(core::cmp::Ordering::Greater) {
            break;
        }
        let moved = next - mu;
        mu = next;
        if moved <= 1e-14 * scale {
            break;
        }
    }
    mu
}

/// Theorem 1's `λ` kept between samples: recomputed only when `M̂` changes, by Newton from a
/// start next to the last `σmin(sym Λ2)`.
///
/// `sym Λ2 = [[A, B], [B, K2]]` with `A = sym(M̂·K1)`, `B = −M̂/2`; its characteristic
/// polynomial is written out from the principal minors (no 4×4 products). By Weyl's
/// inequality the smallest eigenvalue moves by at most `‖ΔΛ2‖_F` when `M̂` changes, so
/// `σmin_prev − ‖ΔΛ2‖_F` (less a rounding margin) is left of the new root and Newton's
/// monotone convergence holds: two or three steps instead of tens from the Gershgorin bound.
#[derive(Clone, Copy, Debug)]
struct LambdaMemo {
    /// `(M̂00, M̂01, M̂11)` the values are for; NaN before the first computation.
    key: [f64; 3],
    /// `σmin(sym Λ2)` at `key`.
    smin: f64,
    /// `λ` at `key`, 1/s.
    lambda: f64,
}

impl LambdaMemo {
    const EMPTY: Self = Self {
        key: [f64::NAN; 3],
        smin: f64::NAN,
        lambda: f64::NAN,
    };

    /// `λ = 2σmin(sym Λ2)/σmax(M̂)` for `M̂`, gains `K1` (1/s) and `K2`; see [`theorem1_lambda`].
    fn lambda(&mut self, m: &Matrix2<f64>, k1: [f64; 2], k2: [f64; 2]) -> f64 {
        let key = [m[(0, 0)], m[(0, 1)], m[(1, 1)]];
        if key == self.key {
            return self.lambda;
        }
        // Entries of sym Λ2 (the same as lambda2_symmetric, with M̂ symmetric).
        let (m00, m01, m11) = (key[0], key[1], key[2]);
        let a = m00 * k1[0];
        let b = m01 * 0.5 * (k1[0] + k1[1]);
        let c = m11 * k1[1];
        let (p, q, r) = (-0.5 * m00, -0.5 * m01, -0.5 * m11);
        let (d0, d1) = (k2[0], k2[1]);
        // Principal minors: E1 = trace, E2 = Σ 2×2, E3 = Σ 3×3, E4 = det.
        let e1 = a + c + d0 + d1;
        let e2 = (a * c - b * b)
            + (a * d0 - p * p)
            + (a * d1 - q * q)
            + (c * d0 - q * q)
            + (c * d1 - r * r)
            + d0 * d1;
        let e3 = (a * c * d0 + 2.0 * b * p * q - a * q * q - c * p * p - d0 * b * b)
            + (a * c * d1 + 2.0 * b * q * r - a * r * r - c * q * q - d1 * b * b)
            + (a * d0 * d1 - d1 * p * p - d0 * q * q)
            + (c * d0 * d1 - d1 * q * q - d0 * r * r);
        // det by 2×2 minors of rows (0, 1) and rows (2, 3); rows are
        // (a, b, p, q), (b, c, q, r), (p, q, d0, 0), (q, r, 0, d1).
        let s0 = a * c - b * b;
        let s1 = a * q - b * p;
        let s2 = a * r - b * q;
        let s3 = b * q - c * p;
        let s4 = b * r - c * q;
        let s5 = p * r - q * q;
        let t5 = d0 * d1;
        let t4 = q * d1;
        let t3 = -r * d0;
        let t2 = p * d1;
        let t1 = -q * d0;
        let t0 = p * r - q * q;
        let e4 = s0 * t5 - s1 * t4 + s2 * t3 + s3 * t2 - s4 * t1 + s5 * t0;
        // Gershgorin: a lower bound and the scale of the matrix.
        let rows = [
            (a, b.abs() + p.abs() + q.abs()),
            (c, b.abs() + q.abs() + r.abs()),
            (d0, p.abs() + q.abs()),
            (d1, q.abs() + r.abs()),
        ];
        let mut lo = f64::INFINITY;
        let mut scale = 0.0f64;
        for (diag, radius) in rows {
            lo = lo.min(diag - radius);
            scale = scale.max(diag.abs() + radius);
        }
        let mut start = lo;
        if self.smin.is_finite() {
            let (o00, o01, o11) = (self.key[0], self.key[1], self.key[2]);
            let (da, db, dc) = (
                a - o00 * k1[0],
                b - o01 * 0.5 * (k1[0] + k1[1]),
                c - o11 * k1[1],
            );
            let (dp, dq, dr) = (0.5 * (o00 - m00), 0.5 * (o01 - m01), 0.5 * (o11 - m11));
            let dfro = libm::sqrt(
                da * da + 2.0 * db * db + dc * dc + 2.0 * (dp * dp + 2.0 * dq * dq + dr * dr),
            );
            let warm = self.smin - dfro - 1e-12 * scale;
            if warm > start {
                start = warm;
            }
        }
        let smin = if lo.is_finite() && scale.is_finite() {
            smallest_root_from_left([-e1, e2, -e3, e4], start, scale)
        } else {
            f64::NAN
        };
        let mmax = max_eig_sym2(m);
        let lambda = if mmax > 0.0 {
            2.0 * smin / mmax
        } else {
            f64::NAN
        };
        *self = Self { key, smin, lambda };
        lambda
    }
}

/// An `f64` in two `AtomicU32` (Cortex-M4 has no 64-bit atomics), accessed under
/// [`SharedLambdaMemo`]'s flag.
#[derive(Debug)]
struct AtomicF64 {
    hi: AtomicU32,
    lo: AtomicU32,
}

impl AtomicF64 {
    const fn new(v: f64) -> Self {
        let b = v.to_bits();
        Self {
            hi: AtomicU32::new((b >> 32) as u32),
            lo: AtomicU32::new(b as u32),
        }
    }

    fn load(&self) -> f64 {
        let hi = u64::from(self.hi.load(Ordering::Relaxed));
        let lo = u64::from(self.lo.load(Ordering::Relaxed));
        f64::from_bits((hi << 32) | lo)
    }

    fn store(&self, v: f64) {
        let b = v.to_bits();
        self.hi.store((b >> 32) as u32, Ordering::Relaxed);
        self.lo.store(b as u32, Ordering::Relaxed);
    }
}

/// [`LambdaMemo`] updated from `&self` ([`Controller::signals`]) without `unsafe` and without
/// losing `Sync`: a try-lock flag guards the fields. Uncontended (always, when one thread reads
/// the signals) it is the plain memo; a reader that finds it busy computes `λ` from the
/// Gershgorin start instead (the same value to the tolerance of [`theorem1_lambda`]).
#[derive(Debug)]
struct SharedLambdaMemo {
    busy: AtomicBool,
    key: [AtomicF64; 3],
    smin: AtomicF64,
    lambda: AtomicF64,
}

impl SharedLambdaMemo {
    const fn new(m: LambdaMemo) -> Self {
        Self {
            busy: AtomicBool::new(false),
            key: [
                AtomicF64::new(m.key[0]),
                AtomicF64::new(m.key[1]),
                AtomicF64::new(m.key[2]),
            ],
            smin: AtomicF64::new(m.smin),
            lambda: AtomicF64::new(m.lambda),
        }
    }

    /// The memo's fields; only with the flag held.
    fn load(&self) -> LambdaMemo {
        LambdaMemo {
            key: [self.key[0].load(), self.key[1].load(), self.key[2].load()],
            smin: self.smin.load(),
            lambda: self.lambda.load(),
        }
    }

    /// Stores the fields; only with the flag held.
    fn store(&self, m: &LambdaMemo) {
        for (a, v) in self.key.iter().zip(m.key) {
            a.store(v);
        }
        self.smin.store(m.smin);
        self.lambda.store(m.lambda);
    }

    /// [`LambdaMemo::lambda`] through the shared memo.
    fn lambda(&self, m: &Matrix2<f64>, k1: [f64; 2], k2: [f64; 2]) -> f64 {
        if self
            .busy
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .is_ok()
        {
            let mut memo = self.load();
            let l = memo.lambda(m, k1, k2);
            self.store(&memo);
            self.busy.store(false, Ordering::Release);
            l
        } else {
            let mut cold = LambdaMemo::EMPTY;
            cold.lambda(m, k1, k2)
        }
    }
}

impl Clone for SharedLambdaMemo {
    /// A copy of the memo (an empty one if another thread holds it at this instant: the
    /// clone's next `λ` then starts from the Gershgorin bound).
    fn clone(&self) -> Self {
        if self
            .busy
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .is_ok()
        {
            let m = self.load();
            self.busy.store(false, Ordering::Release);
            Self::new(m)
        } else {
            Self::new(LambdaMemo::EMPTY)
        }
    }
}

impl Controller for Arscr {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        self.update_with_period(t_s, self.p.ts_s, m, r)
    }

    /// The adaptation's Euler step is the measured period (clamped by
    /// [`super::clamp_period`]); the discrete-time gain cap keeps the nominal `Ts`.
    fn update_with_period(
        &mut self,
        t_s: f64,
        period_s: f64,
        m: &Measurement,
        r: &RefSample,
    ) -> Command {
        if !self.guard.check(t_s, m, r) {
            let u = self.guard.fallback();
            self.last = Last::Rejected(u);
            return Command { u_n: u };
        }
        let p = &self.p;
        let lb = p.lb_m;
        let [x, th] = beam_from_motor(lb, m.x_m[0], m.x_m[1]);
        let [xd, thd] = beam_from_motor(lb, m.v_mps[0], m.v_mps[1]);
        let (k1, k2) = (p.k1_per_s, p.k2);
        let z1 = Vector2::new(x - r.pos_m, th);
        let z1d = Vector2::new(xd - r.vel_mps, thd);
        let z2 = Vector2::new(z1d[0] + k1[0] * z1[0], z1d[1] + k1[1] * z1[1]);
        // ẏ2eq = ÿ1d − K1·(y2 − ẏ1d)  (erratum 7)
        let a = Vector2::new(r.acc_mps2 - k1[0] * z1d[0], -k1[1] * z1d[1]);
        let ds = DesignSignals {
            y1: Vector2::new(x, th),
            y2: Vector2::new(xd, thd),
            a,
            h_m: m.h_m,
            hd_mps: m.hd_mps,
        };
        let phi = design::regressor(lb, p.sign_width_mps, &ds);
        let xi_hat = Xi::from_row_slice(&self.xi_hat);
        let va = phi * xi_hat;
        // Robust gains with the discrete-time cap (masses of ξmin: worst case in the bounds).
        if m.h_m != self.cap_theta.h_m {
            let m_min = design::mass_matrix(&Xi::from_row_slice(&p.xi_min), lb, m.h_m);
            self.cap_theta = CapMemo {
                h_m: m.h_m,
                cap: gain_cap(p, m_min[(1, 1)], 1),
            };
        }
        let caps = [self.cap_x, self.cap_theta.cap];
        let mut g = [0.0; 2];
        let mut eps_eff = 0.0;
        for i in 0..2 {
            let row_norm = phi.row(i).norm();
            let h = row_norm * self.xi_m_norm + p.delta_d[i];
            let cap = caps[i];
            let g_unc = h * h / (2.0 * p.epsilon_w);
            // `f64::min` returns `cap` for a NaN or infinite `g_unc` (h·h ≥ 0): the same as
            // testing finiteness first.
            g[i] = g_unc.min(cap);
            eps_eff += if g[i] > 0.0 {
                h * h / (4.0 * g[i])
            } else if h > 0.0 {
                f64::INFINITY
            } else {
                0.0
            };
        }
        let v = Vector2::new(
            va[0] - (k2[0] + g[0]) * z2[0],
            va[1] - (k2[1] + g[1]) * z2[1],
        );
        let u = design::motor_forces_from_v(lb, v);
        let u_n = limit(&self.limits, u);
        let saturated = u_n != u;
        // The masses of this sample's ξ̂ (before its adaptation step): `signals()` builds M̂
        // from them for the Lyapunov value and λ.
        let masses = [xi_hat[0], xi_hat[1], xi_hat[2], xi_hat[3]];
        // Adaptation ξ̂̇ = Proj(Γτ), τ = −Ξ·z2 = −(Ξᵀ)ᵀ·z2.
        if p.adaptation && !(saturated && p.freeze_adaptation_when_saturated) {
            let tau = -(phi.transpose() * z2);
            let mut rate = [0.0; 9];
            for j in 0..9 {
                rate[j] = p.gamma[j] * tau[j];
            }
            self.proj.step(
                &mut self.xi_hat,
                &rate,
                super::clamp_period(period_s, p.ts_s),
            );
        }
        self.last = Last::Tracked(Tracked {
            z1,
            z2,
            masses,
            h_m: m.h_m,
            g,
            eps_eff,
            u,
            x_m: m.x_m,
            pos_m: r.pos_m,
        });
        self.guard.record_command(u_n);
        Command { u_n }
    }

    fn reset(&mut self) {
        self.xi_hat = self.p.xi0;
        self.guard.reset();
        // The memo of λ warm-starts from its last value: forgotten, so that a run after reset()
        // is bit-identical to a run of a new controller.
        self.lambda = SharedLambdaMemo::new(LambdaMemo::EMPTY);
        self.last = Last::None;
    }

    /// Builds the signals of the last sample, with `V` (29) and Theorem 1's `λ` for that
    /// sample's `M̂`. `λ` is computed here, not in `update()`: its memo (warm start from the
    /// last value read) advances only when the signals are read. Read after every `update()`,
    /// as the simulator does, the values are those `update()` computed before, bit for bit;
    /// read less often, `λ` still agrees with [`theorem1_lambda`] to the same tolerance
    /// (the warm start is valid from any earlier `M̂`).
    fn signals(&self) -> Signals {
        match &self.last {
            Last::None => Signals::default(),
            Last::Rejected(u) => Signals {
                xi_hat: self.xi_hat,
                ..rejected_signals(*u)
            },
            Last::Tracked(t) => {
                let mut xi = Xi::zeros();
                xi.as_mut_slice()[..4].copy_from_slice(&t.masses);
                let m_hat = design::mass_matrix(&xi, self.p.lb_m, t.h_m);
                let (z1, z2) = (t.z1, t.z2);
                let lyap = 0.5 * z1.dot(&(m_hat * z1)) + 0.5 * z2.dot(&(m_hat * z2));
                // λ changes only with M̂ (ξ̂'s masses and h): kept, and warm-started when it
                // moves.
                let lambda = self.lambda.lambda(&m_hat, self.p.k1_per_s, self.p.k2);
                Signals {
                    z1: [z1[0], z1[1]],
                    z2: [z2[0], z2[1]],
                    xi_hat: self.xi_hat,
                    lyapunov: lyap,
                    lambda_per_s: lambda,
                    robust_gain: t.g,
                    epsilon_eff_w: t.eps_eff,
                    ..tracking_signals_at(t.x_m, t.pos_m, t.u)
                }
            }
        }
    }

    fn name(&self) -> &'static str {
        if self.p.adaptation {
            "ARSCR"
        } else {
            "RSCR"
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_eig_matches_known_values() {
        let s = Matrix4::from_diagonal(&nalgebra::Vector4::new(5.0, 2.0, 9.0, 3.0));
        assert!((min_eig_sym4(&s) - 2.0).abs() < 1e-12);
        #[rustfmt::skip]
        let s = Matrix4::new(
            4.0, 1.0, 0.5, 0.0,
            1.0, 3.0, 0.2, 0.1,
            0.5, 0.2, 2.0, 0.3,
            0.0, 0.1, 0.3, 1.0,
        );
        let e = s.symmetric_eigenvalues();
        let want = e.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!((min_eig_sym4(&s) - want).abs() < 1e-10);
    }

    #[test]
    fn lambda_of_the_paper_gains() {
        let m = design::mass_matrix(&Xi::from_row_slice(&PAPER_XI), 0.8, 0.1);
        let (k1, k2) = ([200.0, 180.0], [300.0, 200.0]);
        let lam = theorem1_lambda(&m, k1, k2);
        // Reference: nalgebra's eigen-solver on the same symmetrised Λ2.
        let smin = lambda2_symmetric(&m, k1, k2)
            .symmetric_eigenvalues()
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let mmax = m
            .symmetric_eigenvalues()
            .iter()
            .cloned()
            .fold(0.0, f64::max);
        assert!((lam - 2.0 * smin / mmax).abs() < 1e-9 * lam);
        assert!(lam > 5.0 && lam < 7.0, "λ = {lam}");
    }

    #[test]
    fn adaptation_moves_the_right_way() {
        // Accelerating (ẍ_d > 0) with the stage lagging (z2 < 0, as when the mass is
        // under-estimated): the mass estimates must go up; with v > 0 and z2 < 0 the friction
        // estimates must go up too.
        let mut c = Arscr::new(ArscrParams::bench(), ForceLimits::default()).unwrap();
        let xi0 = c.xi_hat();
        let r = RefSample {
            pos_m: 0.0,
            vel_mps: 0.1,
            acc_mps2: 2.0,
        };
        let m = Measurement {
            x_m: [-1e-6, -1e-6],
            v_mps: [0.099, 0.099],
            ..Default::default()
        };
        c.update(0.0, &m, &r);
        let xi = c.xi_hat();
        assert!(c.signals().z2[0] < 0.0);
        for j in [0, 1, 2, 3, 4, 5, 6, 7] {
            assert!(xi[j] > xi0[j], "entry {j}: {} !> {}", xi[j], xi0[j]);
        }
        // RSCR holds its estimate.
        let mut r_c = Arscr::rscr(ArscrParams::bench(), ForceLimits::default()).unwrap();
        r_c.update(0.0, &m, &r);
        assert_eq!(r_c.xi_hat(), xi0);
        assert_eq!(r_c.name(), "RSCR");
    }

    /// `λ` is computed when the signals are read: reading them twice gives the same value,
    /// reading them only every 97th sample gives the same signals (λ within the tolerance of
    /// `theorem1_lambda`, everything else to the bit) as reading them every sample, and the
    /// controller stays `Send + Sync` (the memo is atomics, not a `Cell`).
    #[test]
    fn lambda_is_computed_when_signals_are_read_and_agrees_however_often() {
        fn send_sync<T: Send + Sync>() {}
        send_sync::<Arscr>();
        let lim = ForceLimits::default();
        let mut every = Arscr::new(ArscrParams::bench(), lim).unwrap();
        let mut sparse = every.clone();
        let mut lambdas = 0;
        let mut last = f64::NAN;
        for k in 0..3000u32 {
            let t = 2.0 + f64::from(k) * 5e-4;
            let r = crate::trajectory::Trajectory::S1.eval(t);
            let e = 5e-6 * libm::sin(37.0 * t);
            let m = Measurement {
                x_m: [r.pos_m + e, r.pos_m - e],
                v_mps: [r.vel_mps + 1e-3, r.vel_mps - 1e-3],
                h_m: 0.1,
                hd_mps: 0.0,
            };
            assert_eq!(every.update(t, &m, &r), sparse.update(t, &m, &r));
            let a = every.signals();
            assert_eq!(
                a.lambda_per_s.to_bits(),
                every.signals().lambda_per_s.to_bits()
            );
            if a.lambda_per_s.to_bits() != last.to_bits() {
                lambdas += 1;
                last = a.lambda_per_s;
            }
            if k % 97 == 0 {
                let b = sparse.signals();
                let rel = (b.lambda_per_s - a.lambda_per_s).abs() / a.lambda_per_s.abs();
                assert!(
                    rel <= 1e-9,
                    "sample {k}: λ {} vs {}",
                    b.lambda_per_s,
                    a.lambda_per_s
                );
                assert_eq!(
                    Signals {
                        lambda_per_s: 0.0,
                        ..b
                    },
                    Signals {
                        lambda_per_s: 0.0,
                        ..a
                    },
                    "sample {k}"
                );
            }
        }
        // The masses adapt, so λ moved: the memo was exercised, not just returned.
        assert!(lambdas > 100, "λ took {lambdas} values");
    }

    #[test]
    fn validation_names_fields() {
        let mut p = ArscrParams::bench();
        p.xi_min[2] = 6.0;
        assert_eq!(p.validate().unwrap_err().field, "xi_min[2]");
        let mut p = ArscrParams::bench();
        p.xi0[7] = 1000.0;
        assert_eq!(p.validate().unwrap_err().field, "xi0[7]");
        let p = ArscrParams {
            epsilon_w: 0.0,
            ..ArscrParams::bench()
        };
        assert_eq!(p.validate().unwrap_err().field, "epsilon_w");
    }
}
