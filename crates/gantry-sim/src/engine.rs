//! The sampled-data loop: sensors and controller at `t_k = k·Ts`, command held (ZOH) and
//! optionally delayed one sample, plant integrated by RK4 sub-steps between samples.
//!
//! With every truth effect off ([`crate::truth::TruthConfig::is_off`]) this is the design
//! model's plant on the code path below; otherwise the run goes to the truth plant's loop
//! (`truth::plant`), which keeps the same order of operations.

use gantry_core::control::{Controller, Signals};
use gantry_core::model::{motor_from_beam, EndEffectorInput, PlantCoeffs, PlantInputs, PlantState};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;

use crate::config::{EndEffectorMotion, SimConfig};
use crate::error::{Divergence, SimError};
use crate::integrator::{rk4_step_with_k1, N_STATE};
use crate::log::{Sample, SimLog};
use crate::profile::{Disturbance, OpenLoop};
use crate::sensors::Sensors;
use crate::sink::{RunInfo, Sink};

/// What drives the motors.
pub enum Drive<'a> {
    /// Closed loop: the controller is reset, then updated once per sample.
    Closed(&'a mut dyn Controller),
    /// Open loop: given forces, sampled and held at each tick.
    Open(&'a OpenLoop),
}

/// Runs a closed-loop simulation: `ctrl` is reset, then sampled at `Ts` against the plant.
///
/// Returns the full log, or [`SimError::Diverged`] carrying the log up to the divergence.
pub fn run_closed_loop(cfg: &SimConfig, ctrl: &mut dyn Controller) -> Result<SimLog, SimError> {
    simulate(cfg, Drive::Closed(ctrl))
}

/// Runs an open-loop simulation with the given motor forces (saturated by `cfg.limits`).
pub fn run_open_loop(cfg: &SimConfig, forces: &OpenLoop) -> Result<SimLog, SimError> {
    simulate(cfg, Drive::Open(forces))
}

/// Held or continuous disturbance generator of one motor.
pub(crate) struct DistGen {
    kind: Disturbance,
    rng: Pcg64Mcg,
    a: f64,
    b: f64,
    y: f64,
}

impl DistGen {
    pub(crate) fn new(kind: Disturbance, ts_s: f64) -> Self {
        let (rng, a, b, y) = match kind {
            Disturbance::Random {
                std_n,
                bandwidth_hz,
                seed,
            } => {
                let a = (-2.0 * std::f64::consts::PI * bandwidth_hz * ts_s).exp();
                let mut rng = Pcg64Mcg::seed_from_u64(seed);
                let z: f64 = StandardNormal.sample(&mut rng);
                // AR(1) with stationary variance std²: y ← a·y + √(1−a²)·std·w.
                (rng, a, (1.0 - a * a).sqrt() * std_n, std_n * z)
            }
            _ => (Pcg64Mcg::seed_from_u64(0), 0.0, 0.0, 0.0),
        };
        Self { kind, rng, a, b, y }
    }

    #[inline]
    pub(crate) fn at(&self, t_s: f64) -> f64 {
        match self.kind {
            Disturbance::None => 0.0,
            Disturbance::Profile(p) => p.eval(t_s),
            Disturbance::Random { .. } => self.y,
        }
    }

    /// Moves the held random value to the next sample.
    #[inline]
    pub(crate) fn advance(&mut self) {
        if let Disturbance::Random { .. } = self.kind {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            self.y = self.a * self.y + self.b * z;
        }
    }
}

#[inline]
pub(crate) fn end_effector_at(ee: &EndEffectorMotion, t_s: f64) -> EndEffectorInput {
    match ee {
        EndEffectorMotion::Prescribed(tr) => {
            let r = tr.eval(t_s);
            EndEffectorInput::Prescribed {
                h_m: r.pos_m,
                hd_mps: r.vel_mps,
                hdd_mps2: r.acc_mps2,
            }
        }
        EndEffectorMotion::Force(p) => EndEffectorInput::Force {
            force_n: p.eval(t_s),
        },
    }
}

/// Flat-state derivative from the plant's accelerations (avoids a second solve).
#[inline]
fn derivative(pc: &PlantCoeffs, s: &[f64; N_STATE], inp: &PlantInputs) -> ([f64; N_STATE], f64) {
    let a = pc.accelerations(&PlantState::from_array(s), inp);
    let hd = match inp.end_effector {
        EndEffectorInput::Prescribed { hd_mps, .. } => hd_mps,
        EndEffectorInput::Force { .. } => s[5],
    };
    (
        [s[3], s[4], hd, a.qdd[0], a.qdd[1], a.qdd[2]],
        a.end_effector_force_n,
    )
}

pub(crate) const STATE_NAMES: [&str; N_STATE] = ["x", "theta", "h", "xd", "thetad", "hd"];

/// A divergence with an empty log: the samples went to the sink ([`simulate`] puts its
/// in-memory log back into the error).
pub(crate) fn diverged(signal: &'static str, t_s: f64, value: f64, limit: f64) -> SimError {
    SimError::Diverged(Box::new(Divergence {
        signal,
        t_s,
        value,
        limit,
        log: SimLog::default(),
    }))
}

/// Checks the state at a sample against non-finiteness and the sanity limits.
pub(crate) fn check_state(cfg: &SimConfig, s: &[f64; N_STATE]) -> Option<(&'static str, f64, f64)> {
    let lb = cfg.plant.lb_m;
    let sl = &cfg.sanity;
    // Fast path, every sample: all within limits (a NaN fails every `<=`, an infinity the
    // finiteness test), tested without branches; only a failing state goes through the named
    // checks below, which find the same first offender as before.
    let x = motor_from_beam(lb, s[0], s[1]);
    let v = motor_from_beam(lb, s[3], s[4]);
    let finite = s.iter().fold(true, |ok, v| ok & v.is_finite());
    let within = (x[0].abs() <= sl.max_abs_position_m)
        & (x[1].abs() <= sl.max_abs_position_m)
        & (s[1].abs() <= sl.max_abs_skew_m / lb)
        & (s[2].abs() <= sl.max_abs_h_m)
        & (v[0].abs() <= sl.max_abs_velocity_mps)
        & (v[1].abs() <= sl.max_abs_velocity_mps);
    if finite & within {
        return None;
    }
    for (v, name) in s.iter().zip(STATE_NAMES) {
        if !v.is_finite() {
            return Some((name, *v, f64::INFINITY));
        }
    }
    let checks = [
        ("x1", x[0], sl.max_abs_position_m),
        ("x2", x[1], sl.max_abs_position_m),
        ("theta", s[1], sl.max_abs_skew_m / lb),
        ("h", s[2], sl.max_abs_h_m),
        ("v1", v[0], sl.max_abs_velocity_mps),
        ("v2", v[1], sl.max_abs_velocity_mps),
    ];
    checks.into_iter().find(|&(_, val, lim)| val.abs() > lim)
}

/// Runs one simulation into the in-memory log. See [`run_closed_loop`] and [`run_open_loop`],
/// and [`simulate_into`] for the order of operations. A divergence carries the log up to it.
pub fn simulate(cfg: &SimConfig, drive: Drive<'_>) -> Result<SimLog, SimError> {
    let mut log = SimLog::default();
    match simulate_into(cfg, drive, &mut log) {
        Ok(()) => Ok(log),
        Err(SimError::Diverged(mut d)) => {
            d.log = log;
            Err(SimError::Diverged(d))
        }
        Err(e) => Err(e),
    }
}

/// Runs one simulation, handing each sample to `sink` as soon as it is computed (nothing is
/// kept here, so memory does not grow with the duration). On a divergence the sink has every
/// sample up to it, and the error's [`Divergence::log`] is empty.
///
/// The controller's signals are read only if `sink` needs them ([`Sink::needs_signals`]).
///
/// Per sample `k` (at `t_k = k·Ts`, computed from the integer `k`): impose `h(t_k)` if
/// prescribed; check the state; measure; compute the command (controller or open-loop
/// table); saturate; delay by one sample if configured; log; then integrate `substeps` RK4
/// steps over `[t_k, t_{k+1})` with the command held. Disturbance profiles and `h(t)` are
/// evaluated at every RK4 stage; random disturbances are held per sample.
pub fn simulate_into(
    cfg: &SimConfig,
    drive: Drive<'_>,
    sink: &mut dyn Sink,
) -> Result<(), SimError> {
    cfg.validate()?;
    if let Drive::Open(o) = &drive {
        o.validate()?;
    }
    if !cfg.truth.is_off() {
        return crate::truth::plant::simulate_truth(cfg, drive, sink);
    }
    let lb = cfg.plant.lb_m;
    let ts = cfg.ts_s;
    let n = cfg.n_intervals();
    let m = cfg.substeps;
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
    // Nobody reads the controller's signals: they are not asked for (ARSCR's V and λ).
    let want_signals = sink.needs_signals();
    let ic = &cfg.initial;
    let mut s: [f64; N_STATE] = [
        ic.x_m,
        ic.skew_m / lb,
        ic.h_m,
        ic.xd_mps,
        ic.skew_rate_mps / lb,
        ic.hd_mps,
    ];
    let mut sensors = Sensors::new(&cfg.sensors, ts);
    let mut dist = [
        DistGen::new(cfg.disturbance[0], ts),
        DistGen::new(cfg.disturbance[1], ts),
    ];
    let mut pending = [0.0; 2];
    let mut fault_rt = crate::faults::FaultRuntime::new();
    let mut held: ([f64; 2], Signals) = ([0.0; 2], Signals::default());
    // Without faults the hooks are the identity: skipped, and the plant's coefficients are
    // computed once.
    let no_faults = cfg.faults.is_empty();
    let plant_pc = PlantCoeffs::new(&cfg.plant);

    for k in 0..=n {
        let t = k as f64 * ts;
        // FAULT HOOK 1: plant parameters (payload loss).
        let fault_pc;
        let pc = if no_faults {
            &plant_pc
        } else {
            fault_pc = PlantCoeffs::new(&cfg.faults.params(t, cfg.plant));
            &fault_pc
        };
        let ee = end_effector_at(&cfg.end_effector, t);
        // A prescribed h(t) is re-imposed at every sample, so its integration drift never builds up.
        if let EndEffectorInput::Prescribed { h_m, hd_mps, .. } = ee {
            s[2] = h_m;
            s[5] = hd_mps;
        }
        if let Some((sig, v, lim)) = check_state(cfg, &s) {
            return Err(diverged(sig, t, v, lim));
        }
        let r = cfg.reference.eval(t);
        // FAULT HOOK 2: measurement after the sensor (encoder faults).
        let meas = sensors.measure(&s, lb);
        let meas = if no_faults {
            meas
        } else {
            fault_rt.measurement(&cfg.faults, t, ts, meas)
        };
        let (cmd, sig) = match &mut drive {
            // FAULT HOOK 3: sample schedule (a missed sample holds the last command).
            Drive::Closed(_) if !no_faults && cfg.faults.skips_update(t, ts) => held,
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
        // Only a fault's missed sample reads it back: without faults the copy is skipped.
        if !no_faults {
            held = (cmd, sig);
        }
        let sat = cfg.limits.clamp(cmd);
        let applied = if cfg.computation_delay {
            core::mem::replace(&mut pending, sat)
        } else {
            sat
        };
        // FAULT HOOK 4: force at the carriages (drive faults, collision).
        let applied = if no_faults {
            applied
        } else {
            cfg.faults.command(t, &cfg.limits, applied)
        };
        let d = [dist[0].at(t), dist[1].at(t)];
        let inp0 = PlantInputs {
            motor_force_n: applied,
            disturbance_n: d,
            end_effector: ee,
        };
        let (k1, f_h) = derivative(pc, &s, &inp0);
        for (v, name) in k1[3..].iter().zip(["xdd", "thetadd", "hdd"]) {
            if !v.is_finite() {
                return Err(diverged(name, t, *v, f64::INFINITY));
            }
        }
        let x = motor_from_beam(lb, s[0], s[1]);
        let v = motor_from_beam(lb, s[3], s[4]);
        sink.push(&Sample {
            t,
            x1: x[0],
            x2: x[1],
            x: s[0],
            theta: s[1],
            h: s[2],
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
            f_h,
            lyapunov: sig.lyapunov,
            lambda: sig.lambda_per_s,
            epsilon_eff: sig.epsilon_eff_w,
            xi_hat: sig.xi_hat,
            tool_defl: 0.0,
            eta_bend: 0.0,
            eta_tors: 0.0,
        });
        if k == n {
            break;
        }
        // The inputs at the last stage time: RK4's two midpoint stages share one time, and a
        // sub-step's last stage the next one's first, so 5 of the 8 stage times are distinct.
        let mut stage_t = t.to_bits();
        let mut stage_inp = inp0;
        let mut f = |tt: f64, y: &[f64; N_STATE]| {
            if tt.to_bits() != stage_t {
                stage_t = tt.to_bits();
                stage_inp = PlantInputs {
                    motor_force_n: applied,
                    disturbance_n: [dist[0].at(tt), dist[1].at(tt)],
                    end_effector: end_effector_at(&cfg.end_effector, tt),
                };
            }
            derivative(pc, y, &stage_inp).0
        };
        let mut k1_j = k1;
        for j in 0..m {
            let tj = t + f64::from(j) * h_sub;
            if j > 0 {
                k1_j = f(tj, &s);
            }
            s = rk4_step_with_k1(&mut f, tj, h_sub, &s, &k1_j);
            if let Some(bad) = s.iter().position(|v| !v.is_finite()) {
                let te = tj + h_sub;
                return Err(diverged(STATE_NAMES[bad], te, s[bad], f64::INFINITY));
            }
        }
        dist[0].advance();
        dist[1].advance();
    }
    Ok(())
}
