//! The truth plant's dynamics and its sampled-data loop.
//!
//! State `y = (x, θ, h, ẋ, θ̇, ḣ, η_b, η_t, η̇_b, η̇_t)`. Per derivative evaluation the
//! accelerations solve the coupled system `M_aug·z + Gᵀμ = rhs`, `G·z = g` ([`super::solve`]:
//! Cholesky of `M_aug` and the Schur complement of the constraints): `M_aug`
//! is the core's 3×3 mass matrix bordered by the two modes ([`super::beam_modes`]), the rows of
//! `G` are the active constraints — `ḧ` prescribed (multiplier `−F_h`) and, for each stuck
//! motor `i`, `ẍ_i = 0` (multiplier: the friction force holding it). Between events the
//! right-hand side is smooth: a slipping motor's friction uses its stored direction of motion,
//! and a zero crossing of its velocity inside a sub-step is located (Illinois regula falsi on
//! the RK4 step length), the motor stopped there, and stick/slip decided from the holding
//! force.

use gantry_core::control::Signals;
use std::cell::Cell;

use gantry_core::model::{friction_n, mass_matrix_and_bias_forces, motor_from_beam};
use gantry_core::params::PlantParams;
use nalgebra::Vector3;

use super::beam_modes::mode_shape;
use super::friction::{FrictionModel, StictionParams};
use super::solve::{self, Augmented};
use super::TruthConfig;
use crate::config::{EndEffectorMotion, SimConfig};
use crate::engine::{check_state, diverged, end_effector_at, DistGen, Drive, STATE_NAMES};
use crate::error::SimError;
use crate::log::Sample;
use crate::profile::Disturbance;
use crate::sensors::Sensors;
use crate::sink::{RunInfo, Sink};
use gantry_core::model::EndEffectorInput;

/// Length of the truth state.
pub(crate) const NT: usize = 10;

/// Most stick–slip events located inside one RK4 sub-step; beyond it the sub-step is taken as is
/// (never reached in the scenarios: a guard against Zeno chattering).
const MAX_EVENTS_PER_SUBSTEP: u32 = 16;

/// A located crossing is accepted when the motor's speed there is below this, m/s.
const EVENT_SPEED_TOL_MPS: f64 = 1e-11;

/// Everything held over one sample interval, plus the stick state.
pub(crate) struct Ctx<'a> {
    pub p: PlantParams,
    pub truth: &'a TruthConfig,
    pub ee: &'a EndEffectorMotion,
    pub dist: &'a [DistGen; 2],
    /// Base acceleration held over the interval, m/s².
    pub base_mps2: f64,
    /// Held command, N.
    pub u: [f64; 2],
    /// Lagged force at the interval start, N.
    pub f0: [f64; 2],
    pub t_k: f64,
    /// `1/τ` of the current loop, 1/s (`None`: no lag).
    pub inv_tau: Option<f64>,
    pub stiction: Option<StictionParams>,
    pub stuck: [bool; 2],
    /// Direction of motion `±1` of a slipping motor (kept across `v = 0`).
    pub dir: [f64; 2],
    /// How the augmented system is solved.
    pub solver: Solver,
    /// The terms that depend on time only, at the last time evaluated (RK4's midpoint stages
    /// share a time, and so do a sub-step's end and the next one's start).
    pub time_memo: Cell<Option<TimeTerms>>,
    /// The terms that depend on `h` only, at the last `h` evaluated (`h` is held or prescribed
    /// in most runs).
    pub modal_memo: Cell<Option<ModalTerms>>,
}

/// How [`Ctx::eval`] solves the augmented system.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Solver {
    /// Cholesky of the mass block and the Schur complement of the stuck constraints
    /// ([`solve::structured`]).
    Structured,
    /// The dense 8×8 LU of before issue 10, the reference of the tests.
    #[cfg(test)]
    DenseLu,
}

/// The inputs of an evaluation that depend on time only (computed once per distinct time;
/// the same expressions, so the same bits, as computing them at every evaluation).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TimeTerms {
    /// The time they are of, s.
    t: f64,
    /// The end-effector's prescribed motion or force at `t`.
    eei: EndEffectorInput,
    /// Lagged commands, N.
    f_lag: [f64; 2],
    /// Motor disturbances `d_i(t)`, N (without the cable drag, which depends on position).
    dist_n: [f64; 2],
}

/// The modes' terms that depend on the end-effector offset `h` only.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ModalTerms {
    /// The offset they are of, m.
    h: f64,
    /// Mode shape `φ(h)`.
    phi: f64,
    /// `m_j + mh·φ²`, kg (0 for a mode that is off).
    mjj: [f64; 2],
    /// Damping `2ζ_j·√(k_j·(m_j + mh·φ²))`, N·s/m (0 for a mode that is off).
    damping: [f64; 2],
}

/// One evaluation of the dynamics.
pub(crate) struct Eval {
    pub d: [f64; NT],
    /// Force along the beam on the end-effector, N.
    pub f_h: f64,
    /// Friction forces, N (the holding force of a stuck motor).
    pub friction: [f64; 2],
}

impl<'a> Ctx<'a> {
    /// Lagged command at time `t`: `u + (F0 − u)·e^(−(t − t_k)/τ)`.
    #[inline]
    pub fn f_lag(&self, t: f64) -> [f64; 2] {
        match self.inv_tau {
            Some(a) => {
                let e = (-(t - self.t_k) * a).exp();
                [
                    self.u[0] + (self.f0[0] - self.u[0]) * e,
                    self.u[1] + (self.f0[1] - self.u[1]) * e,
                ]
            }
            None => self.u,
        }
    }

    /// [`TimeTerms`] at `t`, from the memo when `t` is the last time asked for.
    #[inline]
    fn time_terms(&self, t: f64) -> TimeTerms {
        if let Some(tt) = self.time_memo.get() {
            if tt.t.to_bits() == t.to_bits() {
                return tt;
            }
        }
        let tt = TimeTerms {
            t,
            eei: end_effector_at(self.ee, t),
            f_lag: self.f_lag(t),
            dist_n: [self.dist[0].at(t), self.dist[1].at(t)],
        };
        self.time_memo.set(Some(tt));
        tt
    }

    /// [`ModalTerms`] at `h`, from the memo when `h` is the last offset asked for.
    #[inline]
    fn modal_terms(&self, h: f64) -> ModalTerms {
        if let Some(mt) = self.modal_memo.get() {
            if mt.h.to_bits() == h.to_bits() {
                return mt;
            }
        }
        let phi = mode_shape(h, self.p.lb_m);
        let mh = self.p.mh_kg;
        let mut mjj = [0.0; 2];
        let mut damping = [0.0; 2];
        for (j, mode) in self.truth.beam.modes().iter().enumerate() {
            if let Some(md) = mode {
                mjj[j] = md.modal_mass_kg + mh * phi * phi;
                damping[j] = 2.0 * md.damping_ratio * (md.stiffness_n_per_m * mjj[j]).sqrt();
            }
        }
        let mt = ModalTerms {
            h,
            phi,
            mjj,
            damping,
        };
        self.modal_memo.set(Some(mt));
        mt
    }

    /// Derivative and forces at `(t, y)` with the current stick flags.
    pub fn eval(&self, t: f64, y: &[f64; NT]) -> Eval {
        let p = &self.p;
        let lb = p.lb_m;
        let l = 0.5 * lb;
        let tt = self.time_terms(t);
        let eei = tt.eei;
        let (h, hd, hdd) = match eei {
            EndEffectorInput::Prescribed {
                h_m,
                hd_mps,
                hdd_mps2,
            } => (h_m, hd_mps, Some(hdd_mps2)),
            EndEffectorInput::Force { .. } => (y[2], y[5], None),
        };
        let q = Vector3::new(y[0], y[1], h);
        let qd = Vector3::new(y[3], y[4], hd);
        let x = motor_from_beam(lb, y[0], y[1]);
        let v = motor_from_beam(lb, y[3], y[4]);
        let f_lag = tt.f_lag;
        let drive = &self.truth.drive;
        let mut net = [0.0; 2];
        let mut friction = [0.0; 2];
        let smooth = match self.stiction {
            None => friction_n(p, v),
            Some(_) => [0.0; 2],
        };
        let cable = self.truth.disturbances.cable;
        for i in 0..2 {
            let mut d = tt.dist_n[i];
            if i == 0 {
                if let Some(c) = &cable {
                    d += c.at(x[0]);
                }
            }
            let fr = match &self.stiction {
                None => smooth[i],
                Some(_) if self.stuck[i] => 0.0,
                Some(s) => s.slip_n(p.coulomb_n[i], p.viscous_n_s_per_m[i], self.dir[i], v[i]),
            };
            friction[i] = fr;
            net[i] = drive.force_n(i, f_lag[i], x[i]) - fr - d;
        }
        let (m3, c3) = mass_matrix_and_bias_forces(p, &q, &qd);
        let mut m = [[0.0; 5]; 5];
        let mut b = [0.0; 5];
        for r in 0..3 {
            for c in 0..3 {
                m[r][c] = m3[(r, c)];
            }
        }
        b[0] = net[0] + net[1] - c3[0];
        b[1] = l * (net[1] - net[0]) - c3[1];
        b[2] = -c3[2];
        if let EndEffectorInput::Force { force_n } = eei {
            b[2] += force_n;
        }
        let mt = self.modal_terms(h);
        let mh = p.mh_kg;
        let phi = mt.phi;
        let modes = self.truth.beam.modes();
        for (j, mode) in modes.iter().enumerate() {
            let r = 3 + j;
            match mode {
                Some(md) => {
                    m[r][r] = mt.mjj[j];
                    m[0][r] = md.coupling_kg + mh * phi;
                    m[r][0] = m[0][r];
                    m[1][r] = mh * phi * h;
                    m[r][1] = m[1][r];
                    b[r] = -md.stiffness_n_per_m * y[6 + j] - mt.damping[j] * y[8 + j];
                }
                None => m[r][r] = 1.0,
            }
        }
        if modes[0].is_some() && modes[1].is_some() {
            m[3][4] = mh * phi * phi;
            m[4][3] = m[3][4];
        }
        if self.base_mps2 != 0.0 {
            for r in 0..5 {
                b[r] -= self.base_mps2 * m[r][0];
            }
        }
        // Constraints: h prescribed (multiplier −F_h) and each stuck motor (multiplier: the
        // holding friction force); see `super::solve`.
        let sys = Augmented {
            m,
            b,
            hdd_mps2: hdd,
            stuck: self.stuck,
            half_lb_m: l,
        };
        let z = match self.solver {
            Solver::Structured => solve::structured(&sys),
            #[cfg(test)]
            Solver::DenseLu => solve::dense_lu(&sys),
        }
        .unwrap_or([f64::NAN; 8]);
        for i in 0..2 {
            if self.stuck[i] {
                friction[i] = z[6 + i];
            }
        }
        let f_h = match eei {
            EndEffectorInput::Force { force_n } => force_n,
            EndEffectorInput::Prescribed { .. } => -z[5],
        };
        Eval {
            d: [y[3], y[4], hd, z[0], z[1], z[2], y[8], y[9], z[3], z[4]],
            f_h,
            friction,
        }
    }

    /// One RK4 step of length `h_s` from `(t, y)` with the current flags.
    fn rk4(&self, t: f64, h_s: f64, y: &[f64; NT]) -> [f64; NT] {
        let k1 = self.eval(t, y).d;
        let half = 0.5 * h_s;
        let k2 = self.eval(t + half, &axpy(y, half, &k1)).d;
        let k3 = self.eval(t + half, &axpy(y, half, &k2)).d;
        let k4 = self.eval(t + h_s, &axpy(y, h_s, &k3)).d;
        let mut out = [0.0; NT];
        let w = h_s / 6.0;
        for i in 0..NT {
            out[i] = y[i] + w * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        out
    }

    /// Releases stuck motors whose holding force exceeds the breakaway force (the largest
    /// excess first, then the other is re-checked with the first one slipping).
    fn release(&mut self, t: f64, y: &[f64; NT]) {
        let Some(s) = self.stiction else { return };
        for _ in 0..2 {
            if !self.stuck[0] && !self.stuck[1] {
                return;
            }
            let e = self.eval(t, y);
            let mut best: Option<(usize, f64)> = None;
            for i in 0..2 {
                if self.stuck[i] {
                    let fs = s.breakaway_n(self.p.coulomb_n[i]);
                    let excess = e.friction[i].abs() - fs;
                    if excess > 0.0 && best.is_none_or(|(_, b)| excess > b) {
                        best = Some((i, excess));
                    }
                }
            }
            match best {
                Some((i, _)) => {
                    self.stuck[i] = false;
                    self.dir[i] = if e.friction[i] > 0.0 { 1.0 } else { -1.0 };
                }
                None => return,
            }
        }
    }

    /// Event function of motor `i` after a step `tau` from `(t, y)` ending in `yy`: for a
    /// slipping motor its velocity along its direction of motion, for a stuck one the margin
    /// `F_s − |holding force|`. Non-negative while no event has happened.
    fn event_value(&self, t: f64, tau: f64, yy: &[f64; NT], i: usize, hold: Option<f64>) -> f64 {
        let lb = self.p.lb_m;
        if self.stuck[i] {
            let fs = match &self.stiction {
                Some(s) => s.breakaway_n(self.p.coulomb_n[i]),
                None => f64::INFINITY,
            };
            let f = match hold {
                Some(f) => f,
                None => self.eval(t + tau, yy).friction[i],
            };
            fs - f.abs()
        } else {
            motor_from_beam(lb, yy[3], yy[4])[i] * self.dir[i]
        }
    }

    /// Advances `y` over one sub-step `[t0, t1]`, locating stick–slip events: a slipping motor's
    /// velocity reaching 0 (it stops; it sticks unless the holding force exceeds breakaway) and
    /// a stuck motor's holding force reaching `F_s` (it breaks away).
    pub fn substep(&mut self, t0: f64, t1: f64, y: &mut [f64; NT]) {
        let lb = self.p.lb_m;
        let mut t = t0;
        let mut events = 0;
        loop {
            self.release(t, y);
            let h = t1 - t;
            let y1 = self.rk4(t, h, y);
            if self.stiction.is_none() || events >= MAX_EVENTS_PER_SUBSTEP {
                *y = y1;
                return;
            }
            let hold_end = if self.stuck[0] || self.stuck[1] {
                Some(self.eval(t1, &y1).friction)
            } else {
                None
            };
            let fired: [bool; 2] =
                [0, 1].map(|i| self.event_value(t, h, &y1, i, hold_end.map(|f| f[i])) <= 0.0);
            if !fired[0] && !fired[1] {
                *y = y1;
                return;
            }
            let mut best: Option<(f64, usize)> = None;
            for (i, &c) in fired.iter().enumerate() {
                if c {
                    let tau = self.locate(t, y, h, i);
                    if best.is_none_or(|(b, _)| tau < b) {
                        best = Some((tau, i));
                    }
                }
            }
            let Some((tau, i)) = best else {
                *y = y1;
                return;
            };
            *y = self.rk4(t, tau, y);
            if self.stuck[i] {
                let f = self.eval(t + tau, y).friction[i];
                self.stuck[i] = false;
                self.dir[i] = if f > 0.0 { 1.0 } else { -1.0 };
            } else {
                stop_motor(lb, y, i);
                self.stuck[i] = true;
            }
            t += tau;
            events += 1;
            if t1 - t <= 1e-15 * t1.abs().max(1.0) {
                return;
            }
        }
    }

    /// Step length in `(0, h]` at which motor `i`'s event function reaches 0 (Illinois
    /// method; `g(0) ≥ 0 ≥ g(h)`). Returns the bracket end on the fired side.
    fn locate(&self, t: f64, y: &[f64; NT], h: f64, i: usize) -> f64 {
        let g = |tau: f64| {
            let yy = self.rk4(t, tau, y);
            self.event_value(t, tau, &yy, i, None)
        };
        let tol = if self.stuck[i] {
            1e-9
        } else {
            EVENT_SPEED_TOL_MPS
        };
        let (mut a, mut ga) = (0.0, g(0.0).max(0.0));
        let (mut b, mut gb) = (h, g(h));
        let mut side = 0i8;
        for _ in 0..60 {
            if gb.abs() < tol || (b - a) < 1e-14 {
                break;
            }
            let c = if ga - gb > 0.0 {
                b - gb * (b - a) / (gb - ga)
            } else {
                0.5 * (a + b)
            };
            let c = if c > a && c < b { c } else { 0.5 * (a + b) };
            let gc = g(c);
            if gc > 0.0 {
                a = c;
                ga = gc;
                if side == -1 {
                    gb *= 0.5;
                }
                side = -1;
            } else {
                b = c;
                gb = gc;
                if side == 1 {
                    ga *= 0.5;
                }
                side = 1;
            }
        }
        b
    }
}

/// Sets motor `i`'s velocity to exactly 0, keeping the other motor's velocity.
fn stop_motor(lb: f64, y: &mut [f64; NT], i: usize) {
    let mut v = motor_from_beam(lb, y[3], y[4]);
    v[i] = 0.0;
    y[3] = 0.5 * (v[0] + v[1]);
    y[4] = (v[1] - v[0]) / lb;
}

#[inline(always)]
fn axpy(y: &[f64; NT], a: f64, k: &[f64; NT]) -> [f64; NT] {
    let mut out = [0.0; NT];
    for i in 0..NT {
        out[i] = y[i] + a * k[i];
    }
    out
}

/// Tool-point x deflection from the modes at end-effector offset `h_m`, m.
#[inline]
pub(crate) fn tool_deflection_m(truth: &TruthConfig, lb_m: f64, h_m: f64, y: &[f64; NT]) -> f64 {
    let phi = mode_shape(h_m, lb_m);
    let mut d = 0.0;
    let modes = truth.beam.modes();
    for (j, m) in modes.iter().enumerate() {
        if m.is_some() {
            d += phi * y[6 + j];
        }
    }
    d
}

/// The sampled-data loop on the truth plant (see [`crate::engine::simulate`] for the order of
/// operations per sample; the same order is kept here).
pub(crate) fn simulate_truth(
    cfg: &SimConfig,
    drive: Drive<'_>,
    sink: &mut dyn Sink,
) -> Result<(), SimError> {
    simulate_truth_with(cfg, drive, sink, Solver::Structured)
}

/// [`simulate_truth`] with the augmented system solved by `solver` (the tests compare solves).
fn simulate_truth_with(
    cfg: &SimConfig,
    drive: Drive<'_>,
    sink: &mut dyn Sink,
    solver: Solver,
) -> Result<(), SimError> {
    let truth = &cfg.truth;
    let p0 = cfg.plant;
    let lb = p0.lb_m;
    let ts = cfg.ts_s;
    let n = cfg.n_intervals();
    let ic = &cfg.initial;
    let h0 = match &cfg.end_effector {
        EndEffectorMotion::Prescribed(tr) => tr.eval(0.0).pos_m,
        EndEffectorMotion::Force(_) => ic.h_m,
    };
    let m = truth.substeps_for(cfg.substeps, ts, p0.mh_kg, h0, lb);
    let h_sub = ts / f64::from(m);
    let mut drive = drive;
    let name = match &mut drive {
        Drive::Closed(c) => {
            c.reset();
            c.name()
        }
        Drive::Open(_) => "open-loop",
    };
    sink.start(&RunInfo {
        ts_s: ts,
        controller: name,
        planned_samples: n + 1,
    });
    let mut y = [0.0; NT];
    y[..6].copy_from_slice(&[
        ic.x_m,
        ic.skew_m / lb,
        ic.h_m,
        ic.xd_mps,
        ic.skew_rate_mps / lb,
        ic.hd_mps,
    ]);
    let mut sensors = Sensors::new(&cfg.sensors, ts).with_interpolation(truth.interpolation);
    let mut dist = [
        DistGen::new(cfg.disturbance[0], ts),
        DistGen::new(cfg.disturbance[1], ts),
    ];
    let mut base = DistGen::new(
        match truth.disturbances.base {
            Some(b) => Disturbance::Random {
                std_n: b.std_mps2,
                bandwidth_hz: b.bandwidth_hz,
                seed: b.seed,
            },
            None => Disturbance::None,
        },
        ts,
    );
    let stiction = match truth.friction {
        FrictionModel::Stiction(s) => Some(s),
        FrictionModel::Smooth => None,
    };
    let v_init = motor_from_beam(lb, y[3], y[4]);
    let mut stuck = [false; 2];
    let mut dir = [1.0; 2];
    for i in 0..2 {
        stuck[i] = stiction.is_some() && v_init[i] == 0.0;
        dir[i] = if v_init[i] < 0.0 { -1.0 } else { 1.0 };
    }
    let inv_tau = truth
        .drive
        .current_bandwidth_hz
        .map(|f| 2.0 * std::f64::consts::PI * f);
    let mut f_lag = [0.0; 2];
    let mut pending = [0.0; 2];
    let mut fault_rt = crate::faults::FaultRuntime::new();
    let mut held: ([f64; 2], Signals) = ([0.0; 2], Signals::default());
    // Nobody reads the controller's signals: they are not asked for (as in the ideal engine).
    let want_signals = sink.needs_signals();

    for k in 0..=n {
        let t = k as f64 * ts;
        // FAULT HOOK 1: plant parameters (payload loss).
        let mut p = cfg.faults.params(t, p0);
        if let Some(pc) = truth.disturbances.payload {
            if t >= pc.t_s {
                p.mh_kg += pc.delta_kg;
            }
        }
        let ee = end_effector_at(&cfg.end_effector, t);
        if let EndEffectorInput::Prescribed { h_m, hd_mps, .. } = ee {
            y[2] = h_m;
            y[5] = hd_mps;
        }
        let mut s6 = [0.0; 6];
        s6.copy_from_slice(&y[..6]);
        if let Some((sig, v, lim)) = check_state(cfg, &s6) {
            return Err(diverged(sig, t, v, lim));
        }
        for (j, name) in ["eta_bend", "eta_tors", "eta_bend_rate", "eta_tors_rate"]
            .into_iter()
            .enumerate()
        {
            let v = y[6 + j];
            if !v.is_finite() {
                return Err(diverged(name, t, v, f64::INFINITY));
            }
        }
        let r = cfg.reference.eval(t);
        // FAULT HOOK 2: measurement after the sensor (encoder faults).
        let meas = fault_rt.measurement(&cfg.faults, t, ts, sensors.measure(&s6, lb));
        let (cmd, sig) = match &mut drive {
            // FAULT HOOK 3: sample schedule (a missed sample holds the last command).
            Drive::Closed(_) if cfg.faults.skips_update(t, ts) => held,
            Drive::Closed(c) => {
                let u = c.update(t, &meas, &r).u_n;
                if want_signals {
                    (u, c.signals())
                } else {
                    (u, Signals::default())
                }
            }
            Drive::Open(o) => {
                let u = o.eval(t);
                let sig = Signals {
                    u_unsat_n: u,
                    ..Signals::default()
                };
                (u, sig)
            }
        };
        for (i, name) in ["u1", "u2"].into_iter().enumerate() {
            if !cmd[i].is_finite() {
                return Err(diverged(name, t, cmd[i], f64::INFINITY));
            }
        }
        held = (cmd, sig);
        let sat = cfg.limits.clamp(cmd);
        let applied = if cfg.computation_delay {
            core::mem::replace(&mut pending, sat)
        } else {
            sat
        };
        // FAULT HOOK 4: force at the carriages (drive faults, collision).
        let applied = cfg.faults.command(t, &cfg.limits, applied);
        let mut ctx = Ctx {
            p,
            truth,
            ee: &cfg.end_effector,
            dist: &dist,
            base_mps2: base.at(t),
            u: applied,
            f0: f_lag,
            t_k: t,
            inv_tau,
            stiction,
            stuck,
            dir,
            solver,
            time_memo: Cell::new(None),
            modal_memo: Cell::new(None),
        };
        ctx.release(t, &y);
        let e0 = ctx.eval(t, &y);
        for (v, name) in e0.d[3..6].iter().zip(["xdd", "thetadd", "hdd"]) {
            if !v.is_finite() {
                return Err(diverged(name, t, *v, f64::INFINITY));
            }
        }
        let x = motor_from_beam(lb, y[0], y[1]);
        let v = motor_from_beam(lb, y[3], y[4]);
        let d = [dist[0].at(t), dist[1].at(t)];
        let defl = tool_deflection_m(truth, lb, y[2], &y);
        sink.push(&Sample {
            t,
            x1: x[0],
            x2: x[1],
            x: y[0],
            theta: y[1],
            h: y[2],
            v1: v[0],
            v2: v[1],
            x_ref: r.pos_m,
            v_ref: r.vel_mps,
            e_s: x[0] - x[1],
            e_x: 0.5 * (x[0] + x[1]) - r.pos_m,
            u1: applied[0],
            u2: applied[1],
            x1_meas: meas.x_m[0],
            x2_meas: meas.x_m[1],
            v1_est: meas.v_mps[0],
            v2_est: meas.v_mps[1],
            u1_unsat: sig.u_unsat_n[0],
            u2_unsat: sig.u_unsat_n[1],
            d1: d[0],
            d2: d[1],
            f_h: e0.f_h,
            lyapunov: sig.lyapunov,
            lambda: sig.lambda_per_s,
            epsilon_eff: sig.epsilon_eff_w,
            xi_hat: sig.xi_hat,
            tool_defl: defl,
            eta_bend: y[6],
            eta_tors: y[7],
        });
        if k == n {
            break;
        }
        for j in 0..m {
            let t0 = t + f64::from(j) * h_sub;
            let t1 = if j + 1 == m {
                (k + 1) as f64 * ts
            } else {
                t + f64::from(j + 1) * h_sub
            };
            ctx.substep(t0, t1, &mut y);
            if let Some(bad) = y.iter().position(|v| !v.is_finite()) {
                let name = if bad < 6 { STATE_NAMES[bad] } else { "eta" };
                return Err(diverged(name, t1, y[bad], f64::INFINITY));
            }
        }
        f_lag = ctx.f_lag((k + 1) as f64 * ts);
        stuck = ctx.stuck;
        dir = ctx.dir;
        dist[0].advance();
        dist[1].advance();
        base.advance();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::truth::{BeamMode, BeamModes};
    use gantry_core::trajectory::Trajectory;

    /// Mechanical energy of the truth state with the end-effector held at `h` (ḣ = 0):
    /// `½ẏᵀM_aug ẏ + ½kr·θ² + tensile + ½Σk_j·η_j²`, rebuilt here from the documented energy
    /// (not from `Ctx::eval`).
    fn energy(p: &PlantParams, modes: &BeamModes, y: &[f64; NT]) -> f64 {
        let st = gantry_core::model::PlantState::from_array(&[y[0], y[1], y[2], y[3], y[4], 0.0]);
        let mut e = gantry_core::model::energy(p, &st);
        let phi = mode_shape(y[2], p.lb_m);
        let (xd, thd) = (y[3], y[4]);
        let mut defl_rate = 0.0;
        for (j, m) in modes.modes().iter().enumerate() {
            if let Some(m) = m {
                let etad = y[8 + j];
                e += 0.5 * m.modal_mass_kg * etad * etad + m.coupling_kg * xd * etad;
                e += 0.5 * m.stiffness_n_per_m * y[6 + j] * y[6 + j];
                defl_rate += phi * etad;
            }
        }
        // End-effector: ½mh·(v_x + Σφη̇)² − ½mh·v_x², small-angle v_x = ẋ + h·θ̇.
        let vx = xd + y[2] * thd;
        e += p.mh_kg * (vx * defl_rate + 0.5 * defl_rate * defl_rate);
        e
    }

    /// Returns (E0, E1, modal part of E0, bending zero crossings).
    fn run(damping: f64, moving: bool) -> (f64, f64, f64, i32) {
        let mut p = PlantParams::paper();
        p.coulomb_n = [0.0; 2];
        p.viscous_n_s_per_m = [0.0; 2];
        let d = BeamModes::derived();
        let with = |m: Option<BeamMode>| {
            m.map(|m| BeamMode {
                damping_ratio: damping,
                ..m
            })
        };
        let truth = TruthConfig {
            beam: BeamModes {
                bending: with(d.bending),
                torsion: with(d.torsion),
            },
            ..TruthConfig::default()
        };
        let ee = EndEffectorMotion::Prescribed(Trajectory::Constant { position_m: 0.1 });
        let dist = [
            DistGen::new(Disturbance::None, 5e-4),
            DistGen::new(Disturbance::None, 5e-4),
        ];
        let mut ctx = Ctx {
            p,
            truth: &truth,
            ee: &ee,
            dist: &dist,
            base_mps2: 0.0,
            u: [0.0; 2],
            f0: [0.0; 2],
            t_k: 0.0,
            inv_tau: None,
            stiction: None,
            stuck: [false; 2],
            dir: [1.0; 2],
            solver: Solver::Structured,
            time_memo: Cell::new(None),
            modal_memo: Cell::new(None),
        };
        let mut y = [0.0; NT];
        y[2] = 0.1;
        y[6] = 2e-6; // bending deflected
        y[7] = -1e-6; // torsion deflected
        if moving {
            y[3] = 0.05; // beam moving
            y[4] = 1e-3; // and turning
            y[9] = 1e-3; // torsion moving
        }
        let e0 = energy(&p, &truth.beam, &y);
        let mut rigid = y;
        for v in &mut rigid[6..] {
            *v = 0.0;
        }
        let modal0 = e0 - energy(&p, &truth.beam, &rigid);
        let h = 2e-5;
        let mut sign_changes = 0;
        let mut prev = y[6];
        for k in 0..5000 {
            ctx.substep(k as f64 * h, (k + 1) as f64 * h, &mut y);
            if y[6] * prev < 0.0 {
                sign_changes += 1;
            }
            prev = y[6];
        }
        let e1 = energy(&p, &truth.beam, &y);
        (e0, e1, modal0, sign_changes)
    }

    /// With damping off the modal system conserves the documented energy (0.1 s, ~28 bending
    /// and ~70 torsion periods); with 2 % damping the energy decays. Fails if a coupling entry
    /// of `M_aug` is missing or mis-signed (measured: dropping the end-effector's `mh·φ` term
    /// from the x coupling gives a drift of 7.6e-3 instead of 6.8e-8), or if damping is ignored.
    #[test]
    fn modal_energy_conserved_without_damping_and_decays_with_it() {
        let (e0, e1, _, crossings) = run(0.0, true);
        let drift = (e1 - e0).abs() / e0;
        println!("undamped: E0 = {e0:.6e} J, E1 = {e1:.6e} J, drift {drift:.2e}, {crossings} zero crossings");
        assert!(drift < 1e-6, "drift {drift:e}");
        assert!(crossings > 20, "the bending mode did not oscillate");
        let (d0, d1, modal0, _) = run(0.02, false);
        let lost = (d0 - d1) / modal0;
        println!(
            "damped: E0 = {d0:.6e} J, E1 = {d1:.6e} J, modal part {modal0:.3e} J, lost {lost:.2}"
        );
        // Starting from rest, the modes' energy goes into damping, apart from what the coupling
        // leaves in the undamped rigid yaw mode (kr).
        assert!(lost > 0.5 && lost <= 1.0 + 1e-6, "lost {lost}");
    }

    // ---- The structured solve against the dense 8×8 LU it replaced (issue 10). ----

    use crate::profile::ForceProfile;
    use gantry_core::trajectory::RampedSine;
    use proptest::prelude::*;

    /// Largest normwise relative difference `max_k |a_k − b_k| / max_k |b_k|` (0 when `b` is 0).
    fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        if scale == 0.0 {
            diff
        } else {
            diff / scale
        }
    }

    /// One evaluation of the realistic truth plant with both solves: the largest difference of
    /// the accelerations `(ẍ, θ̈, ḧ, η̈_b, η̈_t)` relative to their scale (see below), and the
    /// normwise relative difference of the forces `(F_h, f_1, f_2)`.
    #[allow(clippy::too_many_arguments)]
    fn eval_both(
        y: [f64; NT],
        t: f64,
        stuck: [bool; 2],
        modes: u8,
        prescribed: bool,
        u: [f64; 2],
        base_mps2: f64,
    ) -> (f64, f64) {
        let mut truth = TruthConfig::realistic();
        let d = BeamModes::derived();
        truth.beam = BeamModes {
            bending: if modes & 1 != 0 { d.bending } else { None },
            torsion: if modes & 2 != 0 { d.torsion } else { None },
        };
        let ee = if prescribed {
            EndEffectorMotion::Prescribed(Trajectory::Sine(RampedSine {
                amplitude_m: 0.3,
                frequency_hz: 1.7,
                phase_rad: 0.4,
                ramp_s: 0.0,
                offset_m: 0.05,
            }))
        } else {
            EndEffectorMotion::Force(ForceProfile::Constant { force_n: 37.0 })
        };
        let dist = [
            DistGen::new(Disturbance::None, 5e-4),
            DistGen::new(Disturbance::None, 5e-4),
        ];
        let FrictionModel::Stiction(s) = truth.friction else {
            unreachable!("the realistic truth plant has stiction")
        };
        let ctx = |solver, stuck| Ctx {
            p: PlantParams::paper_true_bench(),
            truth: &truth,
            ee: &ee,
            dist: &dist,
            base_mps2,
            u,
            f0: [0.5 * u[0], -0.3 * u[1]],
            t_k: t - 1e-4,
            inv_tau: Some(2.0 * std::f64::consts::PI * 1000.0),
            stiction: Some(s),
            stuck,
            dir: [1.0, -1.0],
            solver,
            time_memo: Cell::new(None),
            modal_memo: Cell::new(None),
        };
        let a = ctx(Solver::Structured, stuck).eval(t, &y);
        let b = ctx(Solver::DenseLu, stuck).eval(t, &y);
        let acc = |e: &Eval| [e.d[3], e.d[4], e.d[5], e.d[8], e.d[9]];
        let forces = |e: &Eval| [e.f_h, e.friction[0], e.friction[1]];
        assert!(acc(&b).iter().all(|v| v.is_finite()), "dense LU failed");
        // Scale of the accelerations: the larger of the solution's and of the accelerations
        // the same forces give with no motor stuck. With both motors stuck ẍ = θ̈ = 0 exactly
        // and a prescribed ḧ can be small, so the solution alone can be far smaller than the
        // terms its round-off comes from (measured: |ẍ|, |θ̈| ≈ 1e-11 m/s² from both solves,
        // against ḧ = 0.1 m/s²).
        let free = ctx(Solver::DenseLu, [false; 2]).eval(t, &y);
        let scale = acc(&b)
            .iter()
            .chain(&acc(&free))
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = acc(&a)
            .iter()
            .zip(&acc(&b))
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        (diff / scale, rel_diff(&forces(&a), &forces(&b)))
    }

    fn state() -> impl Strategy<Value = [f64; NT]> {
        (
            (-0.5..0.5f64, -0.3..0.3f64, -0.5..0.5f64),
            (-1.0..1.0f64, -2.0..2.0f64, -1.0..1.0f64),
            (-1e-4..1e-4f64, -1e-4..1e-4f64, -0.1..0.1f64, -0.1..0.1f64),
        )
            .prop_map(|((x, th, h), (xd, thd, hd), (eb, et, ebd, etd))| {
                [x, th, h, xd, thd, hd, eb, et, ebd, etd]
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        /// Per evaluation, over random states, end-effector offsets, velocities, modes,
        /// constraint activity (h prescribed or force-driven, 0–2 stuck motors), commands and
        /// base accelerations: the structured solve gives the dense LU's accelerations and
        /// constraint forces to 1e-10 (relative, see `eval_both`; the largest measured is
        /// printed by `structured_solve_largest_difference_from_dense_lu`).
        #[test]
        fn structured_solve_matches_dense_lu_per_evaluation(
            y in state(),
            t in 0.0..5.0f64,
            stuck in (any::<bool>(), any::<bool>()),
            modes in 0u8..4,
            prescribed in any::<bool>(),
            u in (-500.0..500.0f64, -500.0..500.0f64),
            base in -0.1..0.1f64,
        ) {
            let (da, df) = eval_both(y, t, [stuck.0, stuck.1], modes, prescribed, [u.0, u.1], base);
            prop_assert!(da <= 1e-10, "accelerations differ by {da:e} (relative)");
            prop_assert!(df <= 1e-10, "constraint forces differ by {df:e} (relative)");
        }
    }

    /// A deterministic sweep of the same comparison that prints the largest difference seen (the
    /// figure quoted in `docs/PERFORMANCE.md`) and bounds it tighter: 1e-13.
    #[test]
    fn structured_solve_largest_difference_from_dense_lu() {
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move |lo: f64, hi: f64| {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            lo + (hi - lo) * ((rng >> 11) as f64 / (1u64 << 53) as f64)
        };
        let (mut worst_a, mut worst_f) = (0.0f64, 0.0f64);
        for k in 0..4000u32 {
            let y = [
                next(-0.5, 0.5),
                next(-0.3, 0.3),
                next(-0.5, 0.5),
                next(-1.0, 1.0),
                next(-2.0, 2.0),
                next(-1.0, 1.0),
                next(-1e-4, 1e-4),
                next(-1e-4, 1e-4),
                next(-0.1, 0.1),
                next(-0.1, 0.1),
            ];
            let stuck = [k & 1 != 0, k & 2 != 0];
            let modes = ((k >> 2) & 3) as u8;
            let prescribed = k & 16 != 0;
            let u = [next(-500.0, 500.0), next(-500.0, 500.0)];
            let (da, df) = eval_both(
                y,
                next(0.0, 5.0),
                stuck,
                modes,
                prescribed,
                u,
                next(-0.1, 0.1),
            );
            worst_a = worst_a.max(da);
            worst_f = worst_f.max(df);
        }
        println!("largest relative difference, accelerations {worst_a:e}, forces {worst_f:e}");
        assert!(
            worst_a <= 1e-13 && worst_f <= 1e-13,
            "{worst_a:e}, {worst_f:e}"
        );
    }

    /// A singular or non-finite system gives non-finite accelerations (which stop a run with a
    /// located "diverged" error), never a panic; an indefinite mass block is refused.
    #[test]
    fn structured_solve_refuses_singular_and_non_finite_systems() {
        let mut m = [[0.0; 5]; 5];
        for (r, row) in m.iter_mut().enumerate() {
            row[r] = 1.0;
        }
        let ok = solve::Augmented {
            m,
            b: [1.0, 2.0, 3.0, 4.0, 5.0],
            hdd_mps2: None,
            stuck: [true, true],
            half_lb_m: 0.4,
        };
        assert!(solve::structured(&ok).is_some());
        let mut singular = ok;
        singular.m[3][3] = 0.0;
        assert!(solve::structured(&singular).is_none());
        let mut indefinite = ok;
        indefinite.m[0][1] = 2.0;
        indefinite.m[1][0] = 2.0;
        assert!(solve::structured(&indefinite).is_none());
        let mut degenerate = ok;
        degenerate.half_lb_m = 0.0; // both stuck constraints the same row: S singular
        assert!(solve::structured(&degenerate).is_none());
        let mut nan = ok;
        nan.m[2][2] = f64::NAN;
        assert!(solve::structured(&nan).is_none());
        let mut nan_rhs = ok;
        nan_rhs.b[0] = f64::NAN;
        let z = solve::structured(&nan_rhs).unwrap_or([f64::NAN; 8]);
        assert!(z[0].is_nan());
    }

    /// RMS and largest `|e_s|`, `|e_x|` of a run, m.
    #[derive(Debug, Default)]
    struct Errors {
        n: usize,
        sum_es2: f64,
        sum_ex2: f64,
        max_es: f64,
        max_ex: f64,
        last: Option<Sample>,
    }

    impl Sink for Errors {
        fn push(&mut self, s: &Sample) {
            self.n += 1;
            self.sum_es2 += s.e_s * s.e_s;
            self.sum_ex2 += s.e_x * s.e_x;
            self.max_es = self.max_es.max(s.e_s.abs());
            self.max_ex = self.max_ex.max(s.e_x.abs());
            self.last = Some(*s);
        }
    }

    impl Errors {
        fn figures(&self) -> [f64; 4] {
            let n = self.n as f64;
            [
                (self.sum_es2 / n).sqrt(),
                self.max_es,
                (self.sum_ex2 / n).sqrt(),
                self.max_ex,
            ]
        }
    }

    /// A 2 s run of the realistic bench (`gantry paper --bench realistic`'s plant, ARSCR, S1)
    /// with both solves. The per-evaluation differences (≤ 1e-14 relative) are amplified by the
    /// closed loop only where a difference moves a 1 µm encoder count or a stick–slip decision,
    /// so the trajectories are not equal to the bit; what is asserted is that the run's metrics
    /// (RMS and largest e_s, e_x) agree to 1 % of each metric plus 0.1 µm (a tenth of an
    /// encoder count), and the final states to 1 µm. Measured: see the printed line and
    /// `docs/PERFORMANCE.md`.
    #[test]
    fn realistic_run_metrics_agree_between_structured_solve_and_dense_lu() {
        use gantry_core::control::{AnyController, Arscr, ArscrParams};
        let cfg = SimConfig {
            plant: PlantParams::paper_true_bench(),
            duration_s: 2.0,
            ..SimConfig::realistic()
        };
        cfg.validate().expect("the realistic bench is valid");
        let run = |solver| {
            let mut c: AnyController = Arscr::new(ArscrParams::bench(), cfg.limits)
                .expect("ARSCR bench parameters")
                .into();
            let mut e = Errors::default();
            simulate_truth_with(&cfg, Drive::Closed(&mut c), &mut e, solver)
                .expect("the realistic run completes");
            e
        };
        let a = run(Solver::Structured);
        let b = run(Solver::DenseLu);
        assert_eq!(a.n, b.n);
        let (fa, fb) = (a.figures(), b.figures());
        let names = ["rms e_s", "max e_s", "rms e_x", "max e_x"];
        for k in 0..4 {
            let d = (fa[k] - fb[k]).abs();
            println!(
                "{}: structured {:.6e} m, dense LU {:.6e} m, difference {:.3e} m ({:.3e} relative)",
                names[k],
                fa[k],
                fb[k],
                d,
                d / fb[k]
            );
            assert!(d <= 0.01 * fb[k] + 1e-7, "{} differs by {d:e} m", names[k]);
        }
        let (la, lb) = (a.last.expect("samples"), b.last.expect("samples"));
        for (name, x, y) in [("x1", la.x1, lb.x1), ("x2", la.x2, lb.x2)] {
            println!("final {name}: difference {:.3e} m", (x - y).abs());
            assert!(
                (x - y).abs() <= 1e-6,
                "final {name} differs by {:e} m",
                (x - y).abs()
            );
        }
    }

    /// A realistic run driven unstable (negative damping, no force limit) stops with a located
    /// `diverged` error naming a signal and a time inside the run — with the structured solve
    /// in the loop as the states grow, and no panic.
    #[test]
    fn realistic_run_driven_unstable_stops_with_a_located_divergence() {
        use gantry_core::control::{Command, Controller, Measurement};
        use gantry_core::trajectory::RefSample;
        struct NegativeDamping;
        impl Controller for NegativeDamping {
            fn update(&mut self, _t: f64, m: &Measurement, _r: &RefSample) -> Command {
                Command {
                    u_n: [2e4 * m.v_mps[0], 2e4 * m.v_mps[1]],
                }
            }
            fn reset(&mut self) {}
            fn signals(&self) -> Signals {
                Signals::default()
            }
            fn name(&self) -> &'static str {
                "negative-damping"
            }
        }
        let mut cfg = SimConfig {
            duration_s: 5.0,
            ..SimConfig::realistic()
        };
        cfg.limits.peak_n = [1e12; 2];
        cfg.initial.xd_mps = 0.1;
        cfg.validate().expect("valid configuration");
        let mut c = NegativeDamping;
        let mut e = Errors::default();
        match simulate_truth_with(&cfg, Drive::Closed(&mut c), &mut e, Solver::Structured) {
            Err(SimError::Diverged(d)) => {
                println!("diverged: {} = {:e} at {} s", d.signal, d.value, d.t_s);
                assert!(!d.signal.is_empty());
                assert!(d.t_s > 0.0 && d.t_s < cfg.duration_s, "at {} s", d.t_s);
                assert!(e.n > 0, "samples before the divergence were handed on");
            }
            Err(other) => panic!("expected a divergence, got {other}"),
            Ok(()) => panic!("expected a divergence, the run finished"),
        }
    }
}
