//! The LQG's guaranteed margins (issue 17) and its robustness check against the plant variants
//! of the fair tuning (`gantry tune`: masses ±20 % with friction ×2 / ×0.5, one extra sample
//! of delay, the beam modes −20 % in frequency; `crates/gantry-cli/src/tune/eval.rs`), on the
//! linear mode loops (`Lqg::mode_open_loop`): per mode, stable or not, and the margins left.
//!
//! The plant is the realistic bench's (Table 2, the LQG's own design model, plus the beam's
//! bending and torsion modes of `BeamModes::derived()`). A beam mode enters a mode loop as a
//! flexible coordinate coupled through the kinetic energy of `truth/beam_modes.rs`
//! (`(γ_j + mh·φ)·ẋ·η̇_j + mh·φ·h·θ̇·η̇_j`; the encoders, on the nodes, do not see `η`); the
//! coupling between the common and differential modes is left out, as in the design.
//!
//! `cargo run --release -p gantry-sim --example lqg_variants [bandwidth_hz ...]`

use gantry_core::control::lqg::{ModePlant, PlantMatrix, PlantRow, PlantVector};
use gantry_core::control::margins::LoopMargins;
use gantry_core::control::{Lqg, LqgParams};
use gantry_core::estimator::design_modes;
use gantry_core::{ForceLimits, PlantParams};
use gantry_sim::truth::beam_modes::{mode_shape, BeamMode, BeamModes};
use nalgebra::{Matrix3, Vector3};

/// Mode `j`'s plant: the rigid mode of `plant` at `h_m`, coupled to the beam modes `beam`.
fn mode_plant(plant: &PlantParams, beam: &BeamModes, h_m: f64, j: usize, ts_s: f64) -> ModePlant {
    let rigid = design_modes(plant, h_m)[j];
    if beam.is_off() {
        return ModePlant::rigid(&rigid, ts_s).expect("rigid mode");
    }
    let phi = mode_shape(h_m, plant.lb_m);
    let mh = plant.mh_kg;
    // Generalized coordinates (y, η_bending, η_torsion); an absent mode is a stiff, light,
    // uncoupled coordinate that the input does not reach.
    let mut m = Matrix3::zeros();
    let mut k = Matrix3::zeros();
    let mut d = Matrix3::zeros();
    m[(0, 0)] = rigid.inertia;
    k[(0, 0)] = rigid.stiffness;
    d[(0, 0)] = rigid.damping;
    let modes: [Option<BeamMode>; 2] = beam.modes();
    for (i, bm) in modes.iter().enumerate() {
        let r = i + 1;
        match bm {
            Some(b) => {
                let mj = b.modal_mass_kg + mh * phi * phi;
                m[(r, r)] = mj;
                let c = if j == 0 {
                    b.coupling_kg + mh * phi
                } else {
                    mh * phi * h_m
                };
                m[(0, r)] = c;
                m[(r, 0)] = c;
                k[(r, r)] = b.stiffness_n_per_m;
                d[(r, r)] = 2.0 * b.damping_ratio * (b.stiffness_n_per_m * mj).sqrt();
            }
            None => {
                m[(r, r)] = 1.0;
                k[(r, r)] = 1.0;
                d[(r, r)] = 2.0;
            }
        }
    }
    if modes[0].is_some() && modes[1].is_some() {
        m[(1, 2)] = mh * phi * phi;
        m[(2, 1)] = mh * phi * phi;
    }
    let mi = m.try_inverse().expect("mass matrix invertible");
    let (mk, md, mb) = (mi * k, mi * d, mi * Vector3::new(1.0, 0.0, 0.0));
    let mut a = PlantMatrix::zeros();
    let mut b = PlantVector::zeros();
    for r in 0..3 {
        a[(2 * r, 2 * r + 1)] = 1.0;
        for c in 0..3 {
            a[(2 * r + 1, 2 * c)] = -mk[(r, c)];
            a[(2 * r + 1, 2 * c + 1)] = -md[(r, c)];
        }
        b[2 * r + 1] = mb[r];
    }
    let mut cy = PlantRow::zeros();
    cy[0] = 1.0;
    ModePlant::from_continuous(&a, &b, &cy, ts_s).expect("sampled plant")
}

fn cell(stable: bool, m: Option<LoopMargins>) -> String {
    match (stable, m) {
        (false, _) => "**unstable**".into(),
        (true, None) => "stable (margins not computed)".into(),
        (true, Some(m)) => format!(
            "stable: GM [{:.2}, {:.2}], PM {:.0}° at {:.0} Hz, DM {:.2} ms",
            m.gain_down,
            m.gain_up,
            m.phase_deg,
            m.crossover_hz,
            m.delay_s * 1e3
        ),
    }
}

fn main() {
    let bws: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().expect("a bandwidth in Hz"))
        .collect();
    let bws = if bws.is_empty() {
        vec![40.0, 120.0]
    } else {
        bws
    };
    let table2 = PlantParams::paper();
    let off = |mass: f64, friction: f64| PlantParams {
        m1_kg: table2.m1_kg * mass,
        m2_kg: table2.m2_kg * mass,
        mb_kg: table2.mb_kg * mass,
        mh_kg: table2.mh_kg * mass,
        viscous_n_s_per_m: table2.viscous_n_s_per_m.map(|b| b * friction),
        coulomb_n: table2.coulomb_n.map(|c| c * friction),
        ..table2
    };
    let beam = BeamModes::derived();
    let mut soft = beam;
    for m in [&mut soft.bending, &mut soft.torsion].into_iter().flatten() {
        m.stiffness_n_per_m *= 0.8 * 0.8;
    }
    let none = BeamModes::default();
    let variants: [(&str, PlantParams, BeamModes, usize); 7] = [
        ("nominal, rigid (the design model)", table2, none, 0),
        ("+1 sample delay, rigid", table2, none, 1),
        ("masses +20 %, friction ×2, rigid", off(1.2, 2.0), none, 0),
        ("masses −20 %, friction ×0.5, rigid", off(0.8, 0.5), none, 0),
        ("beam modes (realistic bench)", table2, beam, 0),
        ("beam modes −20 % in frequency", table2, soft, 0),
        ("beam modes, +1 sample delay", table2, beam, 1),
    ];
    if let (Some(b), Some(t)) = (beam.bending, beam.torsion) {
        println!(
            "Beam modes at h = 0.1 m: bending {:.0} Hz, torsion {:.0} Hz (carriages held).\n",
            b.frequency_hz(table2.mh_kg, 0.1, table2.lb_m),
            t.frequency_hz(table2.mh_kg, 0.1, table2.lb_m)
        );
    }
    for bw in bws {
        let c = Lqg::new(
            LqgParams {
                bandwidth_hz: [bw, bw],
                ..LqgParams::bench()
            },
            ForceLimits::default(),
        )
        .expect("LQG design");
        let p = *c.params();
        println!(
            "LQG {bw} Hz (delay in the model, h_design = {} m):\n",
            p.h_design_m
        );
        println!("| plant variant | x mode | θ mode |");
        println!("|---|---|---|");
        for (label, plant, beam, extra) in &variants {
            let cells: Vec<String> = (0..2)
                .map(|j| {
                    let mp = mode_plant(plant, beam, p.h_design_m, j, p.ts_s);
                    let ol = c.mode_open_loop(j, &mp, *extra).expect("open loop");
                    let stable = ol.is_stable(1.0);
                    cell(stable, stable.then(|| ol.margins().ok()).flatten())
                })
                .collect();
            println!("| {label} | {} | {} |", cells[0], cells[1]);
        }
        println!();
    }
}
