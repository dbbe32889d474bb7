//! The LQG's guaranteed margins (issue 17): the frequency-sweep margins of each mode's loop
//! (broken at the plant input, design model, one-sample delay) agree with the closed loop's
//! eigenvalues — stable just inside each margin, unstable just outside — and a pure delay
//! shorter than the delay margin keeps the loop stable.

use gantry_core::control::lqg::{ModePlant, MAX_EXTRA_DELAY};
use gantry_core::control::{Lqg, LqgParams};
use gantry_core::estimator::design_modes;
use gantry_core::ForceLimits;

fn lqg(bw: f64, delay: bool) -> Lqg {
    Lqg::new(
        LqgParams {
            bandwidth_hz: [bw, bw],
            delay,
            ..LqgParams::bench()
        },
        ForceLimits::default(),
    )
    .unwrap()
}

#[test]
fn gain_margins_bracket_the_closed_loops_stability() {
    for (bw, delay) in [(40.0, true), (120.0, true), (40.0, false)] {
        let c = lqg(bw, delay);
        let p = c.params();
        let modes = design_modes(&p.design, p.h_design_m);
        let m = c.margins().unwrap();
        for j in 0..2 {
            let ol = c
                .mode_open_loop(j, &ModePlant::rigid(&modes[j], p.ts_s).unwrap(), 0)
                .unwrap();
            let mj = m[j];
            let at = format!("{bw} Hz, delay {delay}, mode {j}: {mj:?}");
            eprintln!("{at}");
            assert!(ol.is_stable(1.0), "{at}");
            assert!(mj.gain_up > 1.1 && mj.gain_up.is_finite(), "{at}");
            assert!(mj.gain_down < 0.9 && mj.gain_down > 0.0, "{at}");
            assert!(mj.phase_deg > 20.0 && mj.phase_deg < 90.0, "{at}");
            assert!(mj.delay_s > 0.0 && mj.crossover_hz > 0.0, "{at}");
            assert!(ol.is_stable(0.98 * mj.gain_up), "{at}");
            assert!(!ol.is_stable(1.02 * mj.gain_up), "{at}");
            assert!(ol.is_stable(1.02 * mj.gain_down), "{at}");
            assert!(!ol.is_stable(0.98 * mj.gain_down), "{at}");
        }
    }
}

#[test]
fn the_delay_margin_predicts_which_extra_delays_are_tolerated() {
    for bw in [20.0, 40.0, 120.0, 250.0] {
        let c = lqg(bw, true);
        let p = c.params();
        let modes = design_modes(&p.design, p.h_design_m);
        let m = c.margins().unwrap();
        for j in 0..2 {
            let plant = ModePlant::rigid(&modes[j], p.ts_s).unwrap();
            for n in 1..=MAX_EXTRA_DELAY {
                let stable = c.mode_open_loop(j, &plant, n).unwrap().is_stable(1.0);
                let tau = n as f64 * p.ts_s;
                if tau < 0.95 * m[j].delay_s {
                    assert!(stable, "{bw} Hz, mode {j}, {n} extra: {:?}", m[j]);
                }
                if tau > 1.05 * m[j].delay_s {
                    assert!(!stable, "{bw} Hz, mode {j}, {n} extra: {:?}", m[j]);
                }
            }
        }
    }
}

#[test]
fn more_extra_delay_than_supported_is_an_error() {
    let c = lqg(40.0, true);
    let p = c.params();
    let modes = design_modes(&p.design, p.h_design_m);
    let plant = ModePlant::rigid(&modes[0], p.ts_s).unwrap();
    let e = c
        .mode_open_loop(0, &plant, MAX_EXTRA_DELAY + 1)
        .unwrap_err();
    assert!(e.to_string().contains("extra_delay"), "{e}");
}
