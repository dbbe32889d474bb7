//! Every controller × every estimator on the simulated bench (the "true bench" plant, 1 µm
//! encoders, one-sample computation delay on), S1, steady window 10–20 s; with and without a
//! 20 N RMS random force per motor. Prints a Markdown table (errors in µm).
//!
//! `cargo run --release -p gantry-sim --example estimator_table [duration_s]`

use gantry_core::control::{
    Arscr, ArscrParams, Ccc, CccGains, Controller, Lqg, LqgParams, MasterSlave, Observed,
    ObservedParams, Pd, PdGains,
};
use gantry_core::estimator::{Estimator, EstimatorKind, EstimatorParams};
use gantry_core::params::PlantParams;
use gantry_core::ForceLimits;
use gantry_sim::{run_closed_loop, Disturbance, Metrics, SimConfig};

fn law(name: &str, lim: ForceLimits) -> Box<dyn Controller> {
    match name {
        "PD" => Box::new(Pd::new(PdGains::paper(), lim).unwrap()),
        "CCC" => Box::new(Ccc::new(CccGains::paper(), lim).unwrap()),
        "master-slave" => Box::new(MasterSlave::new(PdGains::paper(), lim).unwrap()),
        "RSCR" => Box::new(Arscr::rscr(ArscrParams::bench(), lim).unwrap()),
        _ => Box::new(Arscr::new(ArscrParams::bench(), lim).unwrap()),
    }
}

struct Boxed(Box<dyn Controller>);
impl Controller for Boxed {
    fn update(
        &mut self,
        t: f64,
        m: &gantry_core::control::Measurement,
        r: &gantry_core::trajectory::RefSample,
    ) -> gantry_core::control::Command {
        self.0.update(t, m, r)
    }
    fn reset(&mut self) {
        self.0.reset()
    }
    fn signals(&self) -> gantry_core::control::Signals {
        self.0.signals()
    }
    fn name(&self) -> &'static str {
        self.0.name()
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let duration_s: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(20.0);
    let t0 = duration_s / 2.0;
    let kalman = |f: f64| EstimatorKind::Kalman {
        force_noise_rms_n: f,
    };
    let dob = |f: f64| EstimatorKind::Disturbance { bandwidth_hz: f };
    // (label, estimator, cancel the disturbance estimate)
    let estimators: [(&str, Option<EstimatorKind>, bool); 6] = [
        ("sim low-pass 500 Hz", None, false),
        ("Kalman 20 N", Some(kalman(20.0)), false),
        ("Kalman 200 N", Some(kalman(200.0)), false),
        ("DOB 40 Hz, no cancel", Some(dob(40.0)), false),
        ("DOB 40 Hz + cancel", Some(dob(40.0)), true),
        ("DOB 150 Hz + cancel", Some(dob(150.0)), true),
    ];
    println!(
        "| disturbance | controller | estimator | ss e_s RMS | ss e_s max | ss e_x RMS | ss e_x max | u RMS (N) |"
    );
    println!("|---|---|---|---:|---:|---:|---:|---:|");
    for dist in [false, true] {
        let mut cfg = SimConfig {
            plant: PlantParams::paper_true_bench(),
            computation_delay: true,
            duration_s,
            ..SimConfig::default()
        };
        if dist {
            cfg.disturbance = [
                Disturbance::Random {
                    std_n: 20.0,
                    bandwidth_hz: 50.0,
                    seed: 1,
                },
                Disturbance::Random {
                    std_n: 20.0,
                    bandwidth_hz: 50.0,
                    seed: 2,
                },
            ];
        }
        let lim = cfg.limits;
        let mut rows: Vec<(String, String, Box<dyn Controller>)> = Vec::new();
        for name in ["PD", "CCC", "master-slave", "RSCR", "ARSCR"] {
            for (ename, kind, cancel) in &estimators {
                let c: Box<dyn Controller> = match kind {
                    None => law(name, lim),
                    Some(k) => {
                        let est = Estimator::new(
                            &PlantParams::paper(),
                            EstimatorParams {
                                kind: *k,
                                ts_s: cfg.ts_s,
                                ..EstimatorParams::default()
                            },
                        )?;
                        Box::new(Observed::new(
                            Boxed(law(name, lim)),
                            est,
                            lim,
                            ObservedParams {
                                delay: true,
                                compensate: *cancel,
                            },
                        )?)
                    }
                };
                rows.push((name.to_string(), ename.to_string(), c));
            }
        }
        rows.push((
            "LQG (not from the paper)".into(),
            "own Kalman + d".into(),
            Box::new(Lqg::new(LqgParams::bench(), lim)?),
        ));
        for (name, ename, mut c) in rows {
            let label = if dist { "20 N RMS" } else { "none" };
            match run_closed_loop(&cfg, c.as_mut()) {
                Ok(log) => {
                    let m = Metrics::compute(&log, t0, duration_s)?;
                    println!(
                        "| {label} | {name} | {ename} | {:.2} | {:.2} | {:.2} | {:.2} | {:.0} |",
                        m.e_s.rms * 1e6,
                        m.e_s.max_abs * 1e6,
                        m.e_x.rms * 1e6,
                        m.e_x.max_abs * 1e6,
                        m.u[0].rms.max(m.u[1].rms)
                    );
                }
                Err(e) => println!("| {label} | {name} | {ename} | diverged: {e} | | | | |"),
            }
        }
    }
    Ok(())
}
