//! Physical plausibility of a scenario, checked at load time.
//!
//! The simulator accepts any finite value; a user who writes `m1_kg = 1e300`, an end-effector
//! 100 m out on a 0.8 m beam or a 1e300 Hz sine means something else, and a run would fail at
//! t = 0 with a NaN, or worse, report nonsense with exit code 0. These ranges are deliberately
//! wide (about three decades beyond any real H-gantry) so that they only catch mistakes; each
//! message names the field, the value and the range. Ranges are listed in `docs/ASSUMPTIONS.md`.

use gantry_core::params::PlantParams;
use gantry_core::trajectory::Trajectory;
use gantry_sim::{Disturbance, EndEffectorMotion, ForceProfile, SimConfig};

use super::{bad, FieldError};

/// Largest plausible force anywhere in a scenario (peak force, profiles, disturbances), N.
pub const MAX_FORCE_N: f64 = 1e6;
/// Plausible sample periods, s.
pub const TS_RANGE_S: (f64, f64) = (1e-7, 0.1);
/// Samples a trajectory is checked at over the run.
const TRAJECTORY_PROBES: u32 = 4001;

/// A range bound as people write it (`1e-7`, `0.1`, `100000`).
fn short(v: f64) -> String {
    let a = v.abs();
    if v != 0.0 && !(1e-3..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Requires `lo <= v <= hi` (`v` is finite already).
pub(super) fn within(path: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), FieldError> {
    if !v.is_finite() {
        return Err(bad(path, v, "must be finite"));
    }
    if v < lo || v > hi {
        return Err(bad(
            path,
            v,
            format!(
                "is not plausible: expected {} to {} {unit}",
                short(lo),
                short(hi)
            ),
        ));
    }
    Ok(())
}

/// Plant parameters within physical ranges (they are positive already).
pub(super) fn plant(p: &PlantParams) -> Result<(), FieldError> {
    for (f, v) in [
        ("m1_kg", p.m1_kg),
        ("m2_kg", p.m2_kg),
        ("mb_kg", p.mb_kg),
        ("mh_kg", p.mh_kg),
    ] {
        within(&format!("plant.{f}"), v, 1e-3, 1e5, "kg")?;
    }
    for i in 0..2 {
        within(
            &format!("plant.viscous_n_s_per_m[{i}]"),
            p.viscous_n_s_per_m[i],
            0.0,
            1e6,
            "N·s/m",
        )?;
        within(
            &format!("plant.coulomb_n[{i}]"),
            p.coulomb_n[i],
            0.0,
            MAX_FORCE_N,
            "N",
        )?;
    }
    within("plant.kr_nm_per_rad", p.kr_nm_per_rad, 0.0, 1e10, "N·m/rad")?;
    within("plant.kl_n_per_m", p.kl_n_per_m, 0.0, 1e13, "N/m")?;
    within("plant.lb_m", p.lb_m, 0.01, 50.0, "m")?;
    within(
        "plant.friction_width_mps",
        p.friction_width_mps,
        1e-9,
        10.0,
        "m/s",
    )?;
    Ok(())
}

/// Checks a trajectory over the whole run: finite position, velocity and acceleration, and the
/// position within `±limit_m`. `main_field` is the field to blame for an excursion.
fn trajectory(
    path: &str,
    tr: &Trajectory,
    duration_s: f64,
    limit_m: f64,
    limit_what: &str,
) -> Result<(), FieldError> {
    let main_field = match tr {
        Trajectory::Constant { .. } => "position_m",
        Trajectory::Sine(_) => "amplitude_m",
        Trajectory::PointToPoint(_) => "distance_m",
    };
    if let Trajectory::Sine(s) = tr {
        if s.offset_m.abs() > limit_m {
            return Err(bad(
                format!("{path}.offset_m"),
                s.offset_m,
                format!("lies outside {limit_what} (±{limit_m} m)"),
            ));
        }
        if s.offset_m.abs() + s.amplitude_m.abs() > limit_m {
            return Err(bad(
                format!("{path}.amplitude_m"),
                s.amplitude_m,
                format!(
                    "takes the motion outside {limit_what} (|offset| + |amplitude| must be at \
                     most {limit_m} m)"
                ),
            ));
        }
    }
    if let Trajectory::Constant { position_m } = tr {
        if position_m.abs() > limit_m {
            return Err(bad(
                format!("{path}.position_m"),
                position_m,
                format!("lies outside {limit_what} (±{limit_m} m)"),
            ));
        }
    }
    let mut worst = 0.0f64;
    for k in 0..TRAJECTORY_PROBES {
        let t = duration_s * f64::from(k) / f64::from(TRAJECTORY_PROBES - 1);
        let r = tr.eval(t);
        for (what, v) in [
            ("position", r.pos_m),
            ("velocity", r.vel_mps),
            ("acceleration", r.acc_mps2),
        ] {
            if !v.is_finite() {
                return Err(FieldError {
                    path: format!("{path}.{main_field}"),
                    message: format!(
                        "[{path}] gives a non-finite {what} ({v}) at t = {t:.4} s; check its \
                         values"
                    ),
                });
            }
        }
        worst = worst.max(r.pos_m.abs());
    }
    if worst > limit_m {
        return Err(FieldError {
            path: format!("{path}.{main_field}"),
            message: format!("[{path}] reaches ±{worst:.4} m, outside {limit_what} (±{limit_m} m)"),
        });
    }
    Ok(())
}

fn force_profile(path: &str, p: &ForceProfile, nyquist_hz: f64) -> Result<(), FieldError> {
    let f = |name: &str| format!("{path}.{name}");
    match *p {
        ForceProfile::Zero => Ok(()),
        ForceProfile::Constant { force_n } => {
            within(&f("force_n"), force_n, -MAX_FORCE_N, MAX_FORCE_N, "N")
        }
        ForceProfile::Step {
            before_n, after_n, ..
        } => {
            within(&f("before_n"), before_n, -MAX_FORCE_N, MAX_FORCE_N, "N")?;
            within(&f("after_n"), after_n, -MAX_FORCE_N, MAX_FORCE_N, "N")
        }
        ForceProfile::Sine {
            amplitude_n,
            frequency_hz,
            offset_n,
            ..
        } => {
            within(
                &f("amplitude_n"),
                amplitude_n,
                -MAX_FORCE_N,
                MAX_FORCE_N,
                "N",
            )?;
            within(&f("offset_n"), offset_n, -MAX_FORCE_N, MAX_FORCE_N, "N")?;
            nyquist(&f("frequency_hz"), frequency_hz, nyquist_hz)
        }
        ForceProfile::Chirp {
            amplitude_n,
            f0_hz,
            f1_hz,
            ..
        } => {
            within(
                &f("amplitude_n"),
                amplitude_n,
                -MAX_FORCE_N,
                MAX_FORCE_N,
                "N",
            )?;
            nyquist(&f("f0_hz"), f0_hz, nyquist_hz)?;
            nyquist(&f("f1_hz"), f1_hz, nyquist_hz)
        }
    }
}

fn nyquist(path: &str, f_hz: f64, nyquist_hz: f64) -> Result<(), FieldError> {
    if f_hz.is_finite() && f_hz.abs() <= nyquist_hz {
        Ok(())
    } else {
        Err(bad(
            path,
            f_hz,
            format!(
                "must be at most the Nyquist frequency 1/(2·sim.ts_s) = {nyquist_hz} Hz (a \
                 sampled loop cannot follow faster signals)"
            ),
        ))
    }
}

/// Cross-field plausibility of the resolved simulator configuration.
pub(super) fn sim(cfg: &SimConfig) -> Result<(), FieldError> {
    let nyq = 0.5 / cfg.ts_s;
    let sl = &cfg.sanity;
    for i in 0..2 {
        within(
            &format!("actuators.peak_force_n[{i}]"),
            cfg.limits.peak_n[i],
            1e-3,
            MAX_FORCE_N,
            "N",
        )?;
        within(
            &format!("actuators.continuous_force_n[{i}]"),
            cfg.limits.continuous_n[i],
            1e-3,
            MAX_FORCE_N,
            "N",
        )?;
    }
    let s = &cfg.sensors;
    within("sensors.resolution_m", s.resolution_m, 0.0, 1e-2, "m")?;
    within("sensors.noise_std_m", s.noise_std_m, 0.0, 1e-2, "m")?;
    if let gantry_sim::VelocityFilter::FirstOrder { cutoff_hz } = s.velocity {
        within("sensors.velocity_cutoff_hz", cutoff_hz, 1e-3, 1e7, "Hz")?;
    }
    if let Trajectory::Sine(r) = &cfg.reference {
        nyquist("reference.frequency_hz", r.frequency_hz, nyq)?;
    }
    trajectory(
        "reference",
        &cfg.reference,
        cfg.duration_s,
        sl.max_abs_position_m,
        "the stroke sanity.max_abs_position_m",
    )?;
    let half_beam = 0.5 * cfg.plant.lb_m;
    let beam = format!("the beam (plant.lb_m / 2 = {half_beam} m from its middle)");
    match &cfg.end_effector {
        EndEffectorMotion::Prescribed(tr) => {
            if let Trajectory::Sine(r) = tr {
                nyquist("end_effector.frequency_hz", r.frequency_hz, nyq)?;
            }
            trajectory(
                "end_effector",
                tr,
                cfg.duration_s,
                half_beam.min(sl.max_abs_h_m),
                &beam,
            )?;
        }
        EndEffectorMotion::Force(p) => {
            force_profile("end_effector.force", p, nyq)?;
            if cfg.initial.h_m.abs() > half_beam {
                return Err(bad(
                    "initial.h_m",
                    cfg.initial.h_m,
                    format!("lies outside {beam}"),
                ));
            }
        }
    }
    for (i, d) in cfg.disturbance.iter().enumerate() {
        let path = format!("disturbance.motor{}", i + 1);
        match d {
            Disturbance::Profile(p) => force_profile(&path, p, nyq)?,
            Disturbance::Random {
                std_n,
                bandwidth_hz,
                ..
            } => {
                within(&format!("{path}.std_n"), *std_n, 0.0, MAX_FORCE_N, "N")?;
                nyquist(&format!("{path}.bandwidth_hz"), *bandwidth_hz, nyq)?;
            }
            Disturbance::None => {}
        }
    }
    let ic = &cfg.initial;
    if ic.x_m.abs() > sl.max_abs_position_m {
        return Err(bad(
            "initial.x_m",
            ic.x_m,
            format!(
                "lies outside the stroke sanity.max_abs_position_m = {} m",
                sl.max_abs_position_m
            ),
        ));
    }
    for (f, v) in [("xd_mps", ic.xd_mps), ("skew_rate_mps", ic.skew_rate_mps)] {
        if v.abs() > sl.max_abs_velocity_mps {
            return Err(bad(
                format!("initial.{f}"),
                v,
                format!(
                    "exceeds sanity.max_abs_velocity_mps = {} m/s",
                    sl.max_abs_velocity_mps
                ),
            ));
        }
    }
    Ok(())
}
