//! Gain margins of the LQG's linear mode loops (plant inertia scaled by `1/g`, i.e. an input
//! gain `g` on the inertial part), and whether the design passes the robustness check over
//! ARSCR's parameter box, for a few bandwidths.
//!
//! `cargo run --release -p gantry-core --example lqg_margins`

use gantry_core::control::{ArscrParams, Lqg, LqgParams};
use gantry_core::estimator::{design_modes, ModeParams};
use gantry_core::linalg::is_schur_stable;
use gantry_core::{ForceLimits, PlantParams};

/// Largest (or smallest) input gain in `g ∈ [lo, hi]` (bisection on a log scale) for which the
/// loop of mode `j` stays stable, starting from the stable `g = 1`.
fn margin(c: &Lqg, j: usize, nominal: &ModeParams, up: bool) -> f64 {
    let stable = |g: f64| {
        let m = ModeParams {
            inertia: nominal.inertia / g,
            ..*nominal
        };
        c.mode_closed_loop(j, &m)
            .map(|cl| is_schur_stable(&cl))
            .unwrap_or(false)
    };
    let (mut good, mut bad) = if up { (1.0, 100.0) } else { (1.0, 0.001) };
    if stable(bad) {
        return bad;
    }
    for _ in 0..60 {
        let mid = (good * bad).sqrt();
        if stable(mid) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    good
}

fn main() {
    let modes = design_modes(&PlantParams::paper(), 0.1);
    let box_ = ArscrParams::bench();
    println!("| bandwidth (Hz) | x mode gain margin | θ mode gain margin | ARSCR's ξ box |");
    println!("|---:|---|---|---|");
    for bw in [20.0, 40.0, 80.0, 120.0, 160.0] {
        let c = Lqg::new(
            LqgParams {
                bandwidth_hz: [bw, bw],
                ..LqgParams::bench()
            },
            ForceLimits::default(),
        )
        .expect("design");
        let gm: Vec<String> = (0..2)
            .map(|j| {
                let lo = margin(&c, j, &modes[j], false);
                let hi = margin(&c, j, &modes[j], true);
                format!("[{lo:.3}, {hi:.2}]")
            })
            .collect();
        let ok = match c.check_robust(&box_.xi_min, &box_.xi_max) {
            Ok(()) => "stable at all 128 corners".to_string(),
            Err(e) => format!("fails: {e}"),
        };
        println!("| {bw} | {} | {} | {ok} |", gm[0], gm[1]);
    }
}
