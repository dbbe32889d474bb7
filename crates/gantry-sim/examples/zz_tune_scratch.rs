use gantry_core::control::*;
use gantry_core::params::PlantParams;
use gantry_core::trajectory::Trajectory;
use gantry_sim::*;

fn run(name: &str, c: &mut dyn Controller, traj: Trajectory, plant: PlantParams) {
    let cfg = SimConfig {
        plant,
        reference: traj,
        computation_delay: std::env::var("DELAY").is_ok(),
        ..SimConfig::default()
    };
    match run_closed_loop(&cfg, c) {
        Ok(log) => {
            let w = Metrics::whole_run(&log).unwrap();
            let s = Metrics::compute(&log, 15.0, 20.0).unwrap();
            let last = log.samples().last().unwrap();
            println!("{name:8} whole es {:9.2e}/{:9.2e} ex {:9.2e}/{:9.2e} | ss es {:9.2e}/{:9.2e} ex {:9.2e}/{:9.2e} urms {:6.0} xi {:?}",
                w.e_s.max_abs, w.e_s.rms, w.e_x.max_abs, w.e_x.rms, s.e_s.max_abs, s.e_s.rms, s.e_x.max_abs, s.e_x.rms, s.u[0].rms,
                last.xi_hat.iter().map(|v| (v*10.0).round()/10.0).collect::<Vec<_>>());
        }
        Err(e) => println!("{name}: {e}"),
    }
}

fn main() {
    if std::env::var("SW").is_ok() {
        sweeps();
        return;
    }
    if std::env::var("ENV").is_ok() {
        envelope();
        return;
    }
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let kappa = args.first().copied().unwrap_or(0.5);
    let gs = args.get(1).copied().unwrap_or(1.0);
    let lim = gantry_core::ForceLimits::default();
    let plant = PlantParams::paper_true_bench();
    for (tn, traj) in [("S1", Trajectory::S1), ("S2", Trajectory::S2)] {
        println!("--- {tn} kappa {kappa} gamma scale {gs}");
        run(
            "PD",
            &mut Pd::new(PdGains::paper(), lim).unwrap(),
            traj,
            plant,
        );
        run(
            "CCC",
            &mut Ccc::new(CccGains::paper(), lim).unwrap(),
            traj,
            plant,
        );
        let mut p = ArscrParams::bench();
        p.loop_gain_cap = kappa;
        for g in p.gamma.iter_mut() {
            *g *= gs;
        }
        run("RSCR", &mut Arscr::rscr(p, lim).unwrap(), traj, plant);
        run("ARSCR", &mut Arscr::new(p, lim).unwrap(), traj, plant);
    }
}
#[allow(dead_code)]
pub fn envelope() {
    let lim = gantry_core::ForceLimits::default();
    for traj in [Trajectory::S1, Trajectory::S2] {
        let cfg = SimConfig {
            plant: PlantParams::paper_true_bench(),
            reference: traj,
            ..SimConfig::default()
        };
        let mut c = Arscr::new(ArscrParams::bench(), lim).unwrap();
        let log = run_closed_loop(&cfg, &mut c).unwrap();
        for s in 0..20 {
            let m = Metrics::compute(&log, s as f64, s as f64 + 1.0).unwrap();
            print!("{:.1}/{:.1} ", m.e_s.max_abs * 1e6, m.e_x.max_abs * 1e6);
        }
        println!();
    }
}
#[allow(dead_code)]
pub fn sweeps() {
    let lim = gantry_core::ForceLimits::default();
    let plant = PlantParams::paper_true_bench();
    for b in [0.0, 0.4, 0.8, 1.2, 1.6] {
        let g = CccGains {
            beta: b,
            ..CccGains::paper()
        };
        run(
            &format!("b{b}"),
            &mut Ccc::new(g, lim).unwrap(),
            Trajectory::S1,
            plant,
        );
    }
    for s in [2.0, 5.0, 10.0] {
        let g = PdGains {
            kp_n_per_m: [6e5 * s, 5e5 * s],
            ..PdGains::paper()
        };
        run(
            &format!("kp{s}"),
            &mut Pd::new(g, lim).unwrap(),
            Trajectory::S1,
            plant,
        );
    }
}
