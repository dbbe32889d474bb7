//! Probe: cost and step-size accuracy of the realistic bench (PD, S1/S2, ideal sensors).
//! `cargo run --release -p gantry-sim --example truth_probe -- [seconds]`
use std::time::Instant;

use gantry_core::control::{Pd, PdGains};
use gantry_core::trajectory::Trajectory;
use gantry_sim::{run_closed_loop, SensorConfig, SimConfig};

fn main() {
    let dur: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20.0);
    let variant = std::env::args().nth(2).unwrap_or_default();
    for (name, tr) in [("S1", Trajectory::S1), ("S2", Trajectory::S2)] {
        let mut base = SimConfig {
            reference: tr,
            duration_s: dur,
            ..SimConfig::realistic()
        };
        let sub: u32 = std::env::args()
            .nth(3)
            .and_then(|s| s.parse().ok())
            .unwrap_or(2);
        base.substeps = sub;
        match variant.as_str() {
            "nostick" => base.truth.friction = gantry_sim::truth::FrictionModel::Smooth,
            "nomodes" => base.truth.beam = Default::default(),
            "stickonly" => {
                base.truth = gantry_sim::TruthConfig {
                    friction: base.truth.friction,
                    ..Default::default()
                }
            }
            "modesonly" => {
                base.truth = gantry_sim::TruthConfig {
                    beam: base.truth.beam,
                    ..Default::default()
                }
            }
            _ => {}
        }
        let m = base
            .truth
            .substeps_for(base.substeps, base.ts_s, base.plant.mh_kg, 0.1, 0.8);
        let mut pd = Pd::new(PdGains::paper(), base.limits).unwrap();
        let t0 = Instant::now();
        let a = run_closed_loop(&base, &mut pd).unwrap();
        let cost = t0.elapsed().as_secs_f64();
        let ideal = SimConfig {
            sensors: SensorConfig::ideal(),
            ..base
        };
        let a2 = run_closed_loop(&ideal, &mut pd).unwrap();
        let fine = SimConfig {
            substeps: 10 * m,
            ..ideal
        };
        let b = run_closed_loop(&fine, &mut pd).unwrap();
        let d = a2
            .samples()
            .iter()
            .zip(b.samples())
            .map(|(a, b)| (a.x1 - b.x1).abs().max((a.x2 - b.x2).abs()))
            .fold(0.0, f64::max);
        let es = a.samples().iter().map(|s| s.e_s.abs()).fold(0.0, f64::max);
        println!("{name}: substeps {m}, realistic run {cost:.3} s for {dur} s; ideal-sensor max|dx| vs 10x = {d:.3e} m; max|e_s| {es:.3e}");
    }
}
