//! A diverging run stops with the signal, the time and the value, and keeps its log.

use gantry_core::control::{Command, Controller, Measurement, Pd, PdGains, Signals};
use gantry_core::trajectory::RefSample;
use gantry_core::ForceLimits;
use gantry_sim::{run_closed_loop, InitialConditions, SimConfig, SimError};

/// Pushes each motor along its own velocity: negative damping, the run must blow up.
struct NegativeDamping(f64);

impl Controller for NegativeDamping {
    fn update(&mut self, _t: f64, m: &Measurement, _r: &RefSample) -> Command {
        Command {
            u_n: [self.0 * m.v_mps[0], self.0 * m.v_mps[1]],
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

/// Returns NaN on motor 2 from `t = 0.1 s` on.
struct NanAfter;

impl Controller for NanAfter {
    fn update(&mut self, t: f64, _m: &Measurement, _r: &RefSample) -> Command {
        Command {
            u_n: [0.0, if t >= 0.1 { f64::NAN } else { 0.0 }],
        }
    }
    fn reset(&mut self) {}
    fn signals(&self) -> Signals {
        Signals::default()
    }
    fn name(&self) -> &'static str {
        "nan"
    }
}

fn unwrap_divergence(r: Result<gantry_sim::SimLog, SimError>) -> Box<gantry_sim::Divergence> {
    match r {
        Err(SimError::Diverged(d)) => d,
        Err(e) => panic!("expected divergence, got {e}"),
        Ok(_) => panic!("expected divergence, run finished"),
    }
}

#[test]
fn negative_damping_diverges_in_velocity() {
    let cfg = SimConfig {
        limits: ForceLimits {
            peak_n: [1e9; 2],
            ..ForceLimits::default()
        },
        initial: InitialConditions {
            xd_mps: 0.1,
            ..InitialConditions::default()
        },
        duration_s: 5.0,
        ..SimConfig::default()
    };
    let r = run_closed_loop(&cfg, &mut NegativeDamping(2e4));
    let d = unwrap_divergence(r);
    assert!(d.signal == "v1" || d.signal == "v2", "signal {}", d.signal);
    assert!(d.value.abs() > 20.0 && d.limit == 20.0);
    let last = d.log.samples().last().unwrap();
    assert!(d.t_s > 0.0 && d.t_s < 5.0);
    assert!(
        (d.t_s - (last.t + cfg.ts_s)).abs() < 1e-12,
        "detected at the sample after the last logged one"
    );
    let msg = SimError::Diverged(d).to_string();
    assert!(msg.contains("v1") || msg.contains("v2"), "{msg}");
}

#[test]
fn absurd_gain_diverges_and_keeps_the_log() {
    // kP far beyond the discrete-time stability limit (≈ 4m/Ts² ≈ 5e8 N/m), no saturation.
    let limits = ForceLimits {
        peak_n: [1e15; 2],
        ..ForceLimits::default()
    };
    let gains = PdGains {
        kp_n_per_m: [1e10, 1e10],
        kd_n_s_per_m: [0.0, 0.0],
    };
    let cfg = SimConfig {
        limits,
        ..SimConfig::default()
    };
    let mut pd = Pd::new(gains, limits).unwrap();
    let d = unwrap_divergence(run_closed_loop(&cfg, &mut pd));
    assert!(
        ["x1", "x2", "theta", "v1", "v2"].contains(&d.signal),
        "signal {}",
        d.signal
    );
    assert!(!d.log.is_empty());
    assert!(d.t_s < 1.0, "diverged at {} s", d.t_s);
    assert!(d.log.samples().iter().all(|s| s.t < d.t_s));
}

#[test]
fn non_finite_command_is_named() {
    let cfg = SimConfig::default();
    let d = unwrap_divergence(run_closed_loop(&cfg, &mut NanAfter));
    assert_eq!(d.signal, "u2");
    assert!((d.t_s - 0.1).abs() < 1e-12);
    assert!(d.value.is_nan());
    assert_eq!(d.log.len(), 200, "samples 0..0.1 s logged");
}

#[test]
fn skew_beyond_the_limit_is_reported_as_theta() {
    // One motor pushed, the other held: the beam rotates until the skew limit.
    struct Twist;
    impl Controller for Twist {
        fn update(&mut self, _t: f64, _m: &Measurement, _r: &RefSample) -> Command {
            Command { u_n: [0.0, 3000.0] }
        }
        fn reset(&mut self) {}
        fn signals(&self) -> Signals {
            Signals::default()
        }
        fn name(&self) -> &'static str {
            "twist"
        }
    }
    let cfg = SimConfig::default();
    let d = unwrap_divergence(run_closed_loop(&cfg, &mut Twist));
    assert_eq!(d.signal, "theta");
    assert!((d.limit - 0.02 / 0.8).abs() < 1e-15);
    assert!(d.value > d.limit);
}
