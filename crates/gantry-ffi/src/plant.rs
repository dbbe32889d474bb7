//! The simulator's plant step behind a handle: the design-model plant of `gantry_sim` (truth
//! effects off, no disturbance) integrated over one sample by the same RK4 sub-steps in the
//! same order as `gantry_sim::simulate`, so a C loop built from these calls reproduces the
//! simulator's run bit for bit (`tests/abi.rs` checks it).

use gantry_core::model::PlantState;
use gantry_core::model::{accelerations, motor_from_beam, EndEffectorInput, PlantInputs};
use gantry_core::params::PlantParams;
use gantry_core::trajectory::Trajectory;
use gantry_sim::integrator::{rk4_step_with_k1, N_STATE};
use gantry_sim::{EndEffectorMotion, SimConfig};

use crate::{guarded, GantryStatus};

/// Opaque handle: the plant state and its sample counter.
pub struct GantryPlant {
    cfg: SimConfig,
    s: [f64; N_STATE],
    k: u64,
}

fn end_effector(cfg: &SimConfig, t_s: f64) -> EndEffectorInput {
    match &cfg.end_effector {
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

fn derivative(p: &PlantParams, s: &[f64; N_STATE], inp: &PlantInputs) -> [f64; N_STATE] {
    let a = accelerations(p, &PlantState::from_array(s), inp);
    let hd = match inp.end_effector {
        EndEffectorInput::Prescribed { hd_mps, .. } => hd_mps,
        EndEffectorInput::Force { .. } => s[5],
    };
    [s[3], s[4], hd, a.qdd[0], a.qdd[1], a.qdd[2]]
}

impl GantryPlant {
    /// The paper's bench (`SimConfig::default()`) at period `ts_s` with `substeps` RK4 steps
    /// per sample and the end-effector held at `h_m`, at rest at `x = 0`.
    pub fn paper(ts_s: f64, substeps: u32, h_m: f64) -> Result<Self, String> {
        let cfg = SimConfig {
            ts_s,
            substeps,
            end_effector: EndEffectorMotion::Prescribed(Trajectory::Constant { position_m: h_m }),
            ..SimConfig::default()
        };
        cfg.validate().map_err(|e| e.to_string())?;
        let ic = &cfg.initial;
        let lb = cfg.plant.lb_m;
        let s = [
            ic.x_m,
            ic.skew_m / lb,
            ic.h_m,
            ic.xd_mps,
            ic.skew_rate_mps / lb,
            ic.hd_mps,
        ];
        let mut p = Self { cfg, s, k: 0 };
        p.impose_h();
        Ok(p)
    }

    fn t_s(&self) -> f64 {
        self.k as f64 * self.cfg.ts_s
    }

    /// A prescribed `h(t)` is re-imposed at every sample, as the simulator does.
    fn impose_h(&mut self) {
        if let EndEffectorInput::Prescribed { h_m, hd_mps, .. } =
            end_effector(&self.cfg, self.t_s())
        {
            self.s[2] = h_m;
            self.s[5] = hd_mps;
        }
    }

    /// Motor positions `(x1, x2)`, m.
    pub fn motor_positions_m(&self) -> [f64; 2] {
        motor_from_beam(self.cfg.plant.lb_m, self.s[0], self.s[1])
    }

    /// Integrates one sample with `u_n` (N, saturated to the bench's limits) held; `false` when
    /// the state became non-finite (the state is then left as it was).
    pub fn advance(&mut self, u_n: [f64; 2]) -> bool {
        let applied = self.cfg.limits.clamp(u_n);
        let p = self.cfg.plant;
        let cfg = &self.cfg;
        let t = self.t_s();
        let m = cfg.substeps;
        let h_sub = cfg.ts_s / f64::from(m);
        let mut f = |tt: f64, y: &[f64; N_STATE]| {
            let inp = PlantInputs {
                motor_force_n: applied,
                disturbance_n: [0.0; 2],
                end_effector: end_effector(cfg, tt),
            };
            derivative(&p, y, &inp)
        };
        let mut s = self.s;
        for j in 0..m {
            let tj = t + f64::from(j) * h_sub;
            let k1 = f(tj, &s);
            s = rk4_step_with_k1(&mut f, tj, h_sub, &s, &k1);
        }
        if !s.iter().all(|v| v.is_finite()) {
            return false;
        }
        self.s = s;
        self.k += 1;
        self.impose_h();
        true
    }
}

/// Builds the paper's bench plant: period `ts_s` (s, > 0), `substeps` RK4 steps per sample
/// (≥ 1), end-effector held at `h_m` (m); at rest at `x = 0`, `t = 0`.
#[no_mangle]
pub unsafe extern "C" fn gantry_plant_new_paper(
    ts_s: f64,
    substeps: u32,
    h_m: f64,
    out: *mut *mut GantryPlant,
) -> GantryStatus {
    guarded(|| {
        if out.is_null() {
            return GantryStatus::NullPointer;
        }
        match GantryPlant::paper(ts_s, substeps, h_m) {
            // SAFETY: `out` checked non-null above.
            Ok(p) => unsafe { crate::emit(out, p) },
            Err(_) => GantryStatus::InvalidParameter,
        }
    })
}

/// Frees a plant handle (null is ignored).
#[no_mangle]
pub unsafe extern "C" fn gantry_plant_free(p: *mut GantryPlant) {
    let _ = guarded(|| {
        if !p.is_null() {
            // SAFETY: `p` came from `gantry_plant_new_paper` and is freed once (ABI contract).
            drop(unsafe { Box::from_raw(p) });
        }
        GantryStatus::Ok
    });
}

/// Writes the encoder counts of both motors, `round(x_i / resolution_m)` (`resolution_m` > 0,
/// m), to `counts` (2 values).
#[no_mangle]
pub unsafe extern "C" fn gantry_plant_counts(
    p: *const GantryPlant,
    resolution_m: f64,
    counts: *mut i64,
) -> GantryStatus {
    guarded(|| {
        if p.is_null() || counts.is_null() {
            return GantryStatus::NullPointer;
        }
        if !(resolution_m.is_finite() && resolution_m > 0.0) {
            return GantryStatus::InvalidParameter;
        }
        // SAFETY: non-null and valid per the ABI contract.
        let x = unsafe { &*p }.motor_positions_m();
        for (i, xi) in x.iter().enumerate() {
            // `as` saturates: no UB, no panic, for any value.
            let n = (xi / resolution_m).round() as i64;
            // SAFETY: i < 2, inside the caller's array.
            unsafe { *counts.add(i) = n };
        }
        GantryStatus::Ok
    })
}

/// Writes the true motor positions `(x1, x2)`, m, to `x_m` (2 values).
#[no_mangle]
pub unsafe extern "C" fn gantry_plant_motor_positions(
    p: *const GantryPlant,
    x_m: *mut f64,
) -> GantryStatus {
    guarded(|| {
        if p.is_null() || x_m.is_null() {
            return GantryStatus::NullPointer;
        }
        // SAFETY: non-null and valid per the ABI contract; `x_m` holds 2 doubles.
        let x = unsafe { &*p }.motor_positions_m();
        unsafe {
            *x_m = x[0];
            *x_m.add(1) = x[1];
        }
        GantryStatus::Ok
    })
}

/// Writes the plant state `(x m, θ rad, h m, ẋ m/s, θ̇ rad/s, ḣ m/s)` to `state` (6 values).
#[no_mangle]
pub unsafe extern "C" fn gantry_plant_state(
    p: *const GantryPlant,
    state: *mut f64,
) -> GantryStatus {
    guarded(|| {
        if p.is_null() || state.is_null() {
            return GantryStatus::NullPointer;
        }
        // SAFETY: non-null and valid per the ABI contract; `state` holds 6 doubles.
        let s = unsafe { &*p }.s;
        for (i, v) in s.iter().enumerate() {
            unsafe { *state.add(i) = *v };
        }
        GantryStatus::Ok
    })
}

/// Integrates one sample with the motor forces `u_n` (2 values, N) held. Returns
/// `FAULT_NON_FINITE` (state unchanged) if the plant diverged.
#[no_mangle]
pub unsafe extern "C" fn gantry_plant_advance(
    p: *mut GantryPlant,
    u_n: *const f64,
) -> GantryStatus {
    guarded(|| {
        if p.is_null() || u_n.is_null() {
            return GantryStatus::NullPointer;
        }
        // SAFETY: non-null and valid per the ABI contract; `u_n` holds 2 doubles.
        let (p, u) = unsafe { (&mut *p, [*u_n, *u_n.add(1)]) };
        if !u.iter().all(|v| v.is_finite()) {
            return GantryStatus::InvalidParameter;
        }
        if p.advance(u) {
            GantryStatus::Ok
        } else {
            GantryStatus::FaultNonFinite
        }
    })
}
