//! Human-readable descriptions, with units, of the simulator's settings (references, forces,
//! disturbances, sensors), for the report and the gain tables: never Rust's `Debug` form.

use gantry_core::trajectory::Trajectory;
use gantry_sim::{Disturbance, ForceProfile};
use gantry_sim::{EndEffectorMotion, SensorConfig, VelocityFilter};

/// A number without float noise: up to 6 significant digits, trailing zeros dropped.
pub fn num(v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-4..1e7).contains(&a) {
        let s = format!("{v:.4e}");
        return match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
            None => s,
        };
    }
    let decimals = (5 - a.log10().floor() as i32).clamp(0, 10) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `value unit`, e.g. `0.5 ms`-free plain SI: `num(v) + " " + unit`.
pub fn with_unit(v: f64, unit: &str) -> String {
    format!("{} {unit}", num(v))
}

/// A force profile, e.g. `step from 0 N to 200 N at 10 s`.
pub fn force_profile(p: &ForceProfile) -> String {
    match *p {
        ForceProfile::Zero => "0 N".into(),
        ForceProfile::Constant { force_n } => format!("constant {}", with_unit(force_n, "N")),
        ForceProfile::Step {
            t_s,
            before_n,
            after_n,
        } => format!(
            "step from {} to {} at {}",
            with_unit(before_n, "N"),
            with_unit(after_n, "N"),
            with_unit(t_s, "s")
        ),
        ForceProfile::Sine {
            amplitude_n,
            frequency_hz,
            phase_rad,
            offset_n,
        } => format!(
            "{} + {}·sin(2π·{}·t + {})",
            with_unit(offset_n, "N"),
            with_unit(amplitude_n, "N"),
            with_unit(frequency_hz, "Hz"),
            with_unit(phase_rad, "rad")
        ),
        ForceProfile::Chirp {
            amplitude_n,
            f0_hz,
            f1_hz,
            start_s,
            duration_s,
        } => format!(
            "chirp of {} from {} to {}, starting at {} for {}",
            with_unit(amplitude_n, "N"),
            with_unit(f0_hz, "Hz"),
            with_unit(f1_hz, "Hz"),
            with_unit(start_s, "s"),
            with_unit(duration_s, "s")
        ),
    }
}

/// A disturbance force on one motor.
pub fn disturbance(d: &Disturbance) -> String {
    match d {
        Disturbance::None => "none".into(),
        Disturbance::Profile(p) => force_profile(p),
        Disturbance::Random {
            std_n,
            bandwidth_hz,
            seed,
        } => format!(
            "random, σ = {}, low-passed at {}, seed {seed}",
            with_unit(*std_n, "N"),
            with_unit(*bandwidth_hz, "Hz")
        ),
    }
}

/// The disturbances of both motors: `none`, or one clause per motor.
pub fn disturbances(d: &[Disturbance; 2]) -> String {
    if d.iter().all(|x| matches!(x, Disturbance::None)) {
        return "none".into();
    }
    format!(
        "motor 1: {}; motor 2: {}",
        disturbance(&d[0]),
        disturbance(&d[1])
    )
}

/// A reference trajectory, e.g. `0.2 m·sin(2π·0.5 Hz·t + 0 rad)·(1 − e^(−t²/(2·1 s²)))`.
pub fn trajectory(t: &Trajectory) -> String {
    match t {
        Trajectory::Constant { position_m } => format!("constant {}", with_unit(*position_m, "m")),
        Trajectory::Sine(s) => {
            let mut out = format!(
                "{} + {}·sin(2π·{}·t + {})",
                with_unit(s.offset_m, "m"),
                with_unit(s.amplitude_m, "m"),
                with_unit(s.frequency_hz, "Hz"),
                with_unit(s.phase_rad, "rad")
            );
            if s.ramp_s > 0.0 {
                out.push_str(&format!(
                    ", ramped in by 1 − e^(−t²/(2τ²)), τ = {}",
                    with_unit(s.ramp_s, "s")
                ));
            }
            out
        }
        Trajectory::PointToPoint(p) => format!(
            "jerk-limited move from {} to {} lasting {}",
            with_unit(t.eval(0.0).pos_m, "m"),
            with_unit(t.eval(f64::MAX / 4.0).pos_m, "m"),
            with_unit(p.duration_s(), "s")
        ),
    }
}

/// The end-effector's motion along the beam.
pub fn end_effector(e: &EndEffectorMotion) -> String {
    match e {
        EndEffectorMotion::Prescribed(Trajectory::Constant { position_m }) => {
            format!("held at h = {} (prescribed)", with_unit(*position_m, "m"))
        }
        EndEffectorMotion::Prescribed(t) => format!("prescribed h(t) = {}", trajectory(t)),
        EndEffectorMotion::Force(p) => format!("driven by a force {}", force_profile(p)),
    }
}

/// The velocity estimate.
pub fn velocity(v: &VelocityFilter) -> String {
    match v {
        VelocityFilter::Difference => "backward difference of the measured positions".into(),
        VelocityFilter::FirstOrder { cutoff_hz } => format!(
            "backward difference, first-order low-pass at {}",
            with_unit(*cutoff_hz, "Hz")
        ),
    }
}

/// The position sensors and the velocity estimate in one line.
pub fn sensors(s: &SensorConfig) -> String {
    if s.ideal {
        return "ideal (true positions and velocities)".into();
    }
    let enc = if s.resolution_m > 0.0 {
        format!("encoders of {}", with_unit(s.resolution_m * 1e6, "µm"))
    } else {
        "no quantization".into()
    };
    let noise = if s.noise_std_m > 0.0 {
        format!(
            ", noise σ = {} (seed {})",
            with_unit(s.noise_std_m * 1e6, "µm"),
            s.noise_seed
        )
    } else {
        ", no noise".into()
    };
    format!("{enc}{noise}; velocity: {}", velocity(&s.velocity))
}

/// A per-motor pair: one value when equal, else both.
pub fn pair(v: [f64; 2], unit: &str) -> String {
    if v[0] == v[1] {
        format!("{} (each)", with_unit(v[0], unit))
    } else {
        format!("{} / {}", with_unit(v[0], unit), with_unit(v[1], unit))
    }
}

/// A yes/no flag.
pub fn yes_no(b: bool) -> String {
    if b { "yes" } else { "no" }.into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_debug_forms() {
        let all = [
            velocity(&VelocityFilter::FirstOrder { cutoff_hz: 500.0 }),
            end_effector(&EndEffectorMotion::default()),
            disturbances(&[Disturbance::None, Disturbance::None]),
            disturbances(&[
                Disturbance::Profile(ForceProfile::Step {
                    t_s: 10.0,
                    before_n: 0.0,
                    after_n: 200.0,
                }),
                Disturbance::Random {
                    std_n: 5.0,
                    bandwidth_hz: 50.0,
                    seed: 3,
                },
            ]),
            trajectory(&Trajectory::S1),
            sensors(&SensorConfig::default()),
        ];
        for s in &all {
            for bad in [
                "{",
                "}",
                "Some(",
                "None",
                "(Constant",
                "FirstOrder",
                "Prescribed(",
            ] {
                assert!(!s.contains(bad), "{bad} in {s}");
            }
        }
        assert_eq!(
            all[0],
            "backward difference, first-order low-pass at 500 Hz"
        );
        assert_eq!(all[1], "held at h = 0.1 m (prescribed)");
        assert_eq!(all[2], "none");
        assert!(all[3].starts_with("motor 1: step from 0 N to 200 N at 10 s; motor 2: random"));
        assert!(all[5].starts_with("encoders of 1 µm"), "{}", all[5]);
        assert_eq!(num(0.30000000000000004), "0.3");
        assert_eq!(num(600000.0), "600000");
        assert_eq!(num(1e-9), "1e-9");
        assert_eq!(pair([2.0, 3.5], "N"), "2 N / 3.5 N");
    }
}
