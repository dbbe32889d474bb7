//! Where the ideal bench's small m2 bias comes from: the same experiment with one processing or
//! plant setting changed at a time, m1/m2/mh/B/A errors printed.
//!
//! `cargo run --release -p gantry-ident --example m2_bias`

use gantry_core::control::{Pd, PdGains};
use gantry_core::params::PlantParams;
use gantry_ident::{identify, IdentOptions};
use gantry_sim::{run_closed_loop, EndEffectorMotion, SimConfig};

#[path = "../tests/common/mod.rs"]
mod common;

fn main() {
    let base_cfg = || {
        let mut c = SimConfig {
            plant: PlantParams::paper_true_bench(),
            duration_s: 10.0,
            reference: common::sine(0.15, 1.0, 0.5),
            end_effector: EndEffectorMotion::Prescribed(common::sine(0.15, 0.7, 0.0)),
            ..SimConfig::default()
        };
        c.sensors.noise_std_m = 2e-7;
        c.sensors.noise_seed = 100;
        c
    };
    let o = IdentOptions::default();
    let mut cases: Vec<(String, SimConfig, IdentOptions)> =
        vec![("baseline".to_string(), base_cfg(), o)];
    let mut c = base_cfg();
    c.sensors.ideal = true;
    cases.push(("true positions".to_string(), c, o));
    let mut c = base_cfg();
    c.sensors.ideal = true;
    c.substeps *= 8;
    cases.push(("true positions, 8x substeps".to_string(), c, o));
    for f in [20.0, 80.0, 150.0] {
        let mut c = base_cfg();
        c.sensors.ideal = true;
        cases.push((
            format!("true pos, cutoff {f}"),
            c,
            IdentOptions { cutoff_hz: f, ..o },
        ));
    }
    for v in [0.02, 0.05] {
        let mut c = base_cfg();
        c.sensors.ideal = true;
        cases.push((
            format!("true pos, min speed {} mm/s", v * 1e3),
            c,
            IdentOptions {
                min_speed_mps: v,
                ..o
            },
        ));
    }
    let mut c = base_cfg();
    c.sensors.ideal = true;
    c.plant.mh_kg = 1e-3;
    cases.push(("true pos, mh ~ 0".to_string(), c, o));
    let mut c = base_cfg();
    c.sensors.ideal = true;
    c.plant.coulomb_n = [1e-3, 1e-3];
    cases.push(("true pos, A ~ 0".to_string(), c, o));
    let mut c = base_cfg();
    c.sensors.ideal = true;
    c.plant.kl_n_per_m = 0.0;
    cases.push(("true pos, kL = 0".to_string(), c, o));
    let mut c = base_cfg();
    c.sensors.ideal = true;
    c.plant.friction_width_mps = 1e-4;
    cases.push((
        "true pos, plant width 0.1 mm/s".to_string(),
        c,
        IdentOptions {
            sign_width_mps: 1e-4,
            ..o
        },
    ));
    for (name, cfg, opt) in cases {
        let truth = cfg.plant.xi();
        let mut pd = Pd::new(PdGains::paper(), cfg.limits).unwrap();
        let log = run_closed_loop(&cfg, &mut pd).unwrap();
        let id = identify(&common::dataset(&log), &opt).unwrap();
        let e: Vec<String> = [0usize, 1, 3, 4, 5, 6, 7, 8]
            .iter()
            .map(|&j| {
                let p = &id.params[j];
                format!(
                    "{} {:+.4}±{:.4}",
                    p.name,
                    (p.value - truth[j]) / truth[j] * 100.0,
                    p.rel_half_width * 100.0
                )
            })
            .collect();
        println!(
            "{name:30} {} | mb {:?}",
            e.join("  "),
            id.params[2].is_estimated()
        );
    }
}
