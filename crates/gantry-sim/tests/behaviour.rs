//! The loop's mechanics: saturation, ZOH, delay, quantization, noise seeds, CSV, metrics,
//! configuration and table errors.

use gantry_core::control::{Pd, PdGains};
use gantry_core::trajectory::Trajectory;
use gantry_core::{ForceLimits, PlantParams};
use gantry_sim::{
    run_closed_loop, run_open_loop, Disturbance, EndEffectorMotion, ForceProfile, ForceTable,
    Metrics, MetricsError, OpenLoop, Sample, SimConfig, SimError, SimLog, CSV_HEADER,
};

fn pd(_cfg: &SimConfig) -> Pd {
    // The controller's own limit is the default (4000 N); the simulator's may be lower.
    Pd::new(PdGains::paper(), ForceLimits::default()).unwrap()
}

fn short(duration_s: f64) -> SimConfig {
    SimConfig {
        duration_s,
        ..SimConfig::default()
    }
}

#[test]
fn saturation_limits_the_applied_force() {
    let mut cfg = short(3.0);
    cfg.limits.peak_n = [60.0, 80.0];
    let log = run_closed_loop(&cfg, &mut pd(&cfg)).unwrap();
    let s = log.samples();
    assert!(s.iter().all(|s| s.u1.abs() <= 60.0 && s.u2.abs() <= 80.0));
    assert!(s.iter().any(|s| s.u1.abs() == 60.0), "motor 1 saturates");
    assert!(s.iter().any(|s| s.u1_unsat.abs() > 60.0));
    for s in s {
        assert_eq!(s.u1, s.u1_unsat.clamp(-60.0, 60.0));
    }
}

/// A frictionless symmetric plant with h ≡ 0: between samples the translation sees only the
/// held force, so `Δẋ = (u1 + u2)·Ts / (m1 + m2 + mb + mh)` exactly. A force that varied inside
/// the interval (the sine profile is not held by the plant) would break this.
#[test]
fn command_is_held_between_samples() {
    let plant = PlantParams {
        m2_kg: 32.0,
        viscous_n_s_per_m: [0.0; 2],
        coulomb_n: [0.0; 2],
        kl_n_per_m: 0.0,
        ..PlantParams::paper()
    };
    let cfg = SimConfig {
        plant,
        duration_s: 0.2,
        end_effector: EndEffectorMotion::Prescribed(Trajectory::Constant { position_m: 0.0 }),
        ..SimConfig::default()
    };
    let sine = ForceProfile::Sine {
        amplitude_n: 100.0,
        frequency_hz: 370.0,
        phase_rad: 0.3,
        offset_n: 0.0,
    };
    let ol = OpenLoop::Profiles([sine, sine]);
    let log = run_open_loop(&cfg, &ol).unwrap();
    let mx = 64.0 + plant.mb_kg + plant.mh_kg;
    for w in log.samples().windows(2) {
        assert_eq!(w[0].u1, sine.eval(w[0].t));
        let dv = 0.5 * ((w[1].v1 + w[1].v2) - (w[0].v1 + w[0].v2));
        let expect = (w[0].u1 + w[0].u2) * cfg.ts_s / mx;
        assert!(
            (dv - expect).abs() < 1e-14,
            "t = {}: {dv} vs {expect}",
            w[0].t
        );
    }
}

#[test]
fn one_sample_delay_applies_the_previous_command() {
    let mut cfg = short(1.0);
    cfg.computation_delay = true;
    let log = run_closed_loop(&cfg, &mut pd(&cfg)).unwrap();
    let s = log.samples();
    assert_eq!((s[0].u1, s[0].u2), (0.0, 0.0));
    for w in s.windows(2) {
        assert_eq!(w[1].u1, w[0].u1_unsat.clamp(-4000.0, 4000.0));
        assert_eq!(w[1].u2, w[0].u2_unsat.clamp(-4000.0, 4000.0));
    }
    // Open loop too: the delayed log is the undelayed one shifted by a sample.
    let step = ForceProfile::Step {
        t_s: 0.1,
        before_n: 0.0,
        after_n: 50.0,
    };
    let ol = OpenLoop::Profiles([step, ForceProfile::Zero]);
    cfg.computation_delay = false;
    let a = run_open_loop(&cfg, &ol).unwrap();
    cfg.computation_delay = true;
    let b = run_open_loop(&cfg, &ol).unwrap();
    for k in 1..a.len() {
        assert_eq!(b.samples[k].u1, a.samples[k - 1].u1);
    }
    assert_eq!(a.samples[200].u1, 50.0);
    assert_eq!(b.samples[200].u1, 0.0);
}

#[test]
fn measured_positions_are_multiples_of_the_resolution() {
    for q in [1e-6, 1e-5] {
        let mut cfg = short(2.0);
        cfg.sensors.resolution_m = q;
        let log = run_closed_loop(&cfg, &mut pd(&cfg)).unwrap();
        for s in log.samples() {
            for (m, x) in [(s.x1_meas, s.x1), (s.x2_meas, s.x2)] {
                let c = m / q;
                assert!((c - c.round()).abs() < 1e-6, "{m} is not a multiple of {q}");
                assert!((m - x).abs() <= 0.5 * q * (1.0 + 1e-9));
            }
        }
        // Not trivially zero: the stage moves tens of thousands of counts.
        assert!(log.samples().iter().any(|s| s.x1_meas.abs() > 1e4 * 1e-6));
    }
}

/// Bitwise equality of two logs (NaN-safe, unlike `==`).
fn same_bits(a: &SimLog, b: &SimLog) -> bool {
    a.len() == b.len()
        && a.samples().iter().zip(b.samples()).all(|(x, y)| {
            x.values()
                .iter()
                .zip(y.values())
                .all(|(p, q)| p.to_bits() == q.to_bits())
        })
}

#[test]
fn noise_is_reproducible_by_seed() {
    let mut cfg = short(1.0);
    cfg.sensors.noise_std_m = 2e-6;
    cfg.sensors.resolution_m = 0.0;
    cfg.sensors.noise_seed = 7;
    cfg.disturbance[1] = Disturbance::Random {
        std_n: 20.0,
        bandwidth_hz: 50.0,
        seed: 3,
    };
    let a = run_closed_loop(&cfg, &mut pd(&cfg)).unwrap();
    let b = run_closed_loop(&cfg, &mut pd(&cfg)).unwrap();
    assert!(same_bits(&a, &b), "same seeds, same run");
    let n = a.len() as f64;
    let var: f64 = a
        .samples()
        .iter()
        .map(|s| (s.x1_meas - s.x1).powi(2))
        .sum::<f64>()
        / n;
    assert!(
        (var.sqrt() / 2e-6 - 1.0).abs() < 0.05,
        "noise std {}",
        var.sqrt()
    );
    let d_std = (a.samples().iter().map(|s| s.d2 * s.d2).sum::<f64>() / n).sqrt();
    assert!(d_std > 10.0 && d_std < 30.0, "disturbance std {d_std}");
    cfg.sensors.noise_seed = 8;
    let c = run_closed_loop(&cfg, &mut pd(&cfg)).unwrap();
    assert_ne!(a.samples[10].x1_meas, c.samples[10].x1_meas);
}

#[test]
fn csv_has_header_and_one_row_per_sample() {
    let cfg = short(0.5);
    let log = run_closed_loop(&cfg, &mut pd(&cfg)).unwrap();
    assert_eq!(log.len(), 1001);
    let mut buf = Vec::new();
    log.write_csv(&mut buf).unwrap();
    let mut r = csv::Reader::from_reader(buf.as_slice());
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    // PD has no V, λ, ε or ξ̂: those columns are left out, the rest keep their order.
    let pd_columns: Vec<&str> = CSV_HEADER
        .iter()
        .copied()
        .filter(|c| {
            !c.starts_with("xi_hat") && !["lyapunov_j", "lambda_per_s", "epsilon_eff_w"].contains(c)
        })
        .collect();
    assert_eq!(header, pd_columns);
    for name in [
        "t_s",
        "x1_m",
        "x2_m",
        "x_m",
        "theta_rad",
        "h_m",
        "x_ref_m",
        "e_s_m",
        "e_x_m",
        "u1_n",
        "u2_n",
    ] {
        assert!(header.iter().any(|h| h == name), "missing {name}");
    }
    let rows: Vec<csv::StringRecord> = r.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), log.len());
    let last: f64 = rows[1000][0].parse().unwrap();
    assert_eq!(last, 0.5);
    let e_s: f64 = rows[700][10].parse().unwrap();
    assert_eq!(e_s, log.samples[700].e_s, "values round-trip exactly");
    assert_eq!(log.column("h").unwrap()[3], 0.1);
    assert_eq!(
        log.column("h_m").unwrap()[3],
        0.1,
        "new and legacy names both work"
    );
}

fn synthetic() -> SimLog {
    // e_x = 1 m for t < 0.5 s, then ±0.01 m; e_s = 0.004 m; u = (3, −4) N.
    let mut log = SimLog::with_capacity(1e-3, "synthetic", 1001);
    for k in 0..=1000 {
        let t = k as f64 * 1e-3;
        let a = if k < 500 {
            1.0
        } else if k % 2 == 0 {
            0.01
        } else {
            -0.01
        };
        log.samples.push(Sample {
            t,
            x1: a + 0.002,
            x2: a - 0.002,
            x_ref: 0.0,
            e_s: 0.004,
            e_x: a,
            u1: 3.0,
            u2: -4.0,
            ..Sample::default()
        });
    }
    log
}

#[test]
fn metrics_of_a_known_log() {
    let log = synthetic();
    let m = Metrics::compute(&log, 0.0, 1.0).unwrap();
    assert_eq!(m.n_samples, 1001);
    assert_eq!(m.e_x.max_abs, 1.0);
    let rms = ((500.0 + 501.0 * 1e-4) / 1001.0f64).sqrt();
    assert!((m.e_x.rms - rms).abs() < 1e-12);
    assert!((m.e_x.settling_time_s - 0.5).abs() < 1e-12);
    assert!((m.e_s.max_abs - 0.004).abs() < 1e-15);
    assert_eq!(
        m.e_s.settling_time_s, 0.0,
        "constant error is settled from the start"
    );
    assert!((m.e_motor[0].max_abs - 1.002).abs() < 1e-12);
    assert!((m.e_motor[1].max_abs - 0.998).abs() < 1e-12);
    assert_eq!((m.u[0].peak_abs, m.u[1].peak_abs), (3.0, 4.0));
    assert!((m.u[1].rms - 4.0).abs() < 1e-12);
    let late = Metrics::compute(&log, 0.6, 1.0).unwrap();
    assert_eq!(late.e_x.max_abs, 0.01);
    assert_eq!(late.n_samples, 401);
    for (t0, t1) in [
        (0.0, 1.5),
        (-0.1, 0.5),
        (0.5, 0.5),
        (0.7, 0.2),
        (f64::NAN, 1.0),
    ] {
        assert!(
            matches!(
                Metrics::compute(&log, t0, t1),
                Err(MetricsError::WindowOutsideRun { .. })
            ),
            "window [{t0}, {t1}]"
        );
    }
    assert_eq!(
        Metrics::whole_run(&SimLog::default()),
        Err(MetricsError::EmptyLog)
    );
}

fn config_field(cfg: SimConfig) -> String {
    let e = cfg.validate().unwrap_err();
    // simulate() refuses it the same way, before running.
    match run_open_loop(&cfg, &OpenLoop::Profiles([ForceProfile::Zero; 2])) {
        Err(SimError::Config(c)) => assert_eq!((&c.field, &c.reason), (&e.field, &e.reason)),
        other => panic!("expected a config error, got {other:?}"),
    }
    assert!(e.to_string().contains(&e.field));
    e.field
}

#[test]
fn invalid_config_names_the_field() {
    let d = SimConfig::default();
    d.validate().unwrap();
    assert_eq!(config_field(SimConfig { ts_s: 0.0, ..d }), "ts_s");
    assert_eq!(config_field(SimConfig { substeps: 0, ..d }), "substeps");
    assert_eq!(
        config_field(SimConfig {
            duration_s: 1e-5,
            ..d
        }),
        "duration_s"
    );
    // A run whose log would not fit in memory is refused before anything is allocated.
    assert_eq!(
        config_field(SimConfig {
            duration_s: 1e5,
            ..d
        }),
        "duration_s"
    );
    let mut c = d;
    c.plant.m1_kg = -3.0;
    assert_eq!(config_field(c), "plant.m1_kg");
    let mut c = d;
    c.limits.peak_n[1] = f64::NAN;
    assert_eq!(config_field(c), "limits.peak_n[1]");
    let mut c = d;
    c.sensors.resolution_m = -1e-6;
    let e = c.validate().unwrap_err();
    assert_eq!((e.field.as_str(), e.value), ("sensors.resolution_m", -1e-6));
    let mut c = d;
    c.sensors.velocity = gantry_sim::VelocityFilter::FirstOrder { cutoff_hz: 0.0 };
    assert_eq!(config_field(c), "sensors.velocity.cutoff_hz");
    let mut c = d;
    c.disturbance[1] = Disturbance::Random {
        std_n: 1.0,
        bandwidth_hz: -2.0,
        seed: 0,
    };
    assert_eq!(config_field(c), "disturbance[1].bandwidth_hz");
    let mut c = d;
    c.initial.skew_m = 0.5;
    assert_eq!(config_field(c), "initial.skew_m");
    let mut c = d;
    c.sanity.max_abs_velocity_mps = 0.0;
    assert_eq!(config_field(c), "sanity.max_abs_velocity_mps");
    let ol = OpenLoop::Profiles([
        ForceProfile::Zero,
        ForceProfile::Chirp {
            amplitude_n: 1.0,
            f0_hz: 1.0,
            f1_hz: 10.0,
            start_s: 0.0,
            duration_s: 0.0,
        },
    ]);
    match run_open_loop(&d, &ol) {
        Err(SimError::Config(e)) => assert_eq!(e.field, "open_loop[1].duration_s"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn force_table_interpolates_and_reports_bad_lines() {
    let src = "t,u1,u2\n0,0,10\n# comment\n1,100,-10\n2,100,0\n";
    let t = ForceTable::from_csv_reader(src.as_bytes(), "mem.csv").unwrap();
    assert_eq!(t.len(), 3);
    assert_eq!(t.eval(-1.0), [0.0, 10.0]);
    assert_eq!(t.eval(0.25), [25.0, 5.0]);
    assert_eq!(t.eval(1.5), [100.0, -5.0]);
    assert_eq!(t.eval(9.0), [100.0, 0.0]);

    let e =
        ForceTable::from_csv_reader("t,u1,u2\n0,0,0\n1,abc,0\n".as_bytes(), "bad.csv").unwrap_err();
    assert_eq!(
        (e.file.as_str(), e.line, e.value.as_str()),
        ("bad.csv", 3, "abc")
    );
    assert!(e.to_string().contains("bad.csv:3"), "{e}");
    let e =
        ForceTable::from_csv_reader("t,u1,u2\n0,0,0\n0,1,0\n".as_bytes(), "dup.csv").unwrap_err();
    assert_eq!(e.line, 3);
    let e = ForceTable::from_csv_reader("time,u1,u2\n0,0,0\n".as_bytes(), "h.csv").unwrap_err();
    assert_eq!(e.line, 1);
    let e = ForceTable::from_csv_reader("t,u1,u2\n0,0\n".as_bytes(), "short.csv").unwrap_err();
    assert_eq!(e.line, 2);
    let e = ForceTable::from_csv_reader("t,u1,u2\n0,0,inf\n".as_bytes(), "inf.csv").unwrap_err();
    assert_eq!((e.line, e.value.as_str()), (2, "inf"));
    let e = ForceTable::from_csv_path("/nonexistent/forces.csv").unwrap_err();
    assert!(e.file.contains("forces.csv"));

    // Open loop from a table: the applied force follows it at the samples.
    let cfg = short(1.0);
    let log = run_open_loop(&cfg, &OpenLoop::Table(t)).unwrap();
    assert_eq!(log.samples[1000].u1, 50.0, "t = 0.5 s");
    assert_eq!(log.controller, "open-loop");
}
