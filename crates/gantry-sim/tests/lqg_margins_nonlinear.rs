//! Issue 17: the LQG's guaranteed gain margins (`Lqg::margins`, linear, per mode, on the
//! design model with the one-sample delay) confirmed by the nonlinear simulator. The plant is
//! the LQG's own design model (Table 2: Coulomb friction, mode coupling, 1 µm encoders, force
//! limits, the one-sample delay on) on S1, and the gain of one mode's plant input is scaled by
//! `g` (a wrapper multiplying that mode's force after the controller, which keeps its own
//! memory of what it sent): 20 % inside either gain margin (upper and lower) the simulator
//! calls the run ok and its error does not grow (inside the upper one, about as accurate as at
//! `g = 1`); 20 % outside, a limit cycle, a divergence or an oscillation 100× the nominal error.

use gantry_core::control::{Command, Controller, Lqg, LqgParams, Measurement, Signals};
use gantry_core::design::{motor_forces_from_v, v_from_motor_forces};
use gantry_core::trajectory::RefSample;
use gantry_core::PlantParams;
use gantry_sim::{run_closed_loop, Metrics, RunStatus, SimConfig};

/// Scales mode `j`'s force (0: common `x`, 1: differential `θ`) by `g` after the controller.
struct ModeGain {
    inner: Lqg,
    lb_m: f64,
    j: usize,
    g: f64,
}

impl Controller for ModeGain {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        let u = self.inner.update(t_s, m, r).u_n;
        let mut v = v_from_motor_forces(self.lb_m, u);
        v[self.j] *= self.g;
        Command {
            u_n: motor_forces_from_v(self.lb_m, v),
        }
    }
    fn reset(&mut self) {
        self.inner.reset();
    }
    fn signals(&self) -> Signals {
        self.inner.signals()
    }
    fn name(&self) -> &'static str {
        "LQG with a mode gain"
    }
}

const DURATION_S: f64 = 3.0;

/// What a run gives over its last second: the simulator's verdict (`RunStatus`: diverged,
/// limit cycle, …, ok), the error of mode `j` (`e_x` or `e_s`) RMS in m, its growth (that RMS
/// over the one of the second before), and the larger force chatter in N.
fn run(j: usize, g: f64) -> (RunStatus, f64, f64, f64) {
    let cfg = SimConfig {
        plant: PlantParams::paper(),
        computation_delay: true,
        duration_s: DURATION_S,
        ..SimConfig::default()
    };
    let inner = Lqg::new(LqgParams::bench(), cfg.limits).unwrap();
    let mut c = ModeGain {
        inner,
        lb_m: cfg.plant.lb_m,
        j,
        g,
    };
    match run_closed_loop(&cfg, &mut c) {
        Ok(log) => {
            let m = Metrics::compute(&log, DURATION_S - 1.0, DURATION_S).unwrap();
            let before = Metrics::compute(&log, DURATION_S - 2.0, DURATION_S - 1.0).unwrap();
            let e = [m.e_x.rms, m.e_s.rms][j];
            (
                m.status(false, &cfg.limits),
                e,
                e / [before.e_x.rms, before.e_s.rms][j],
                m.u[0].chatter_rms.max(m.u[1].chatter_rms),
            )
        }
        Err(_) => (RunStatus::Diverged, f64::INFINITY, f64::NAN, f64::INFINITY),
    }
}

#[test]
fn the_nonlinear_loop_is_stable_inside_the_gain_margins_and_not_outside() {
    let c = Lqg::new(LqgParams::bench(), Default::default()).unwrap();
    let margins = c.margins().unwrap();
    for (j, m) in margins.iter().enumerate() {
        let nominal = run(j, 1.0);
        assert_eq!(nominal.0, RunStatus::Ok, "mode {j} nominal: {nominal:?}");
        for (label, g, stable) in [
            ("0.8·GM_up", 0.8 * m.gain_up, true),
            ("1.2·GM_up", 1.2 * m.gain_up, false),
            ("1.2·GM_down", 1.2 * m.gain_down, true),
            ("0.8·GM_down", 0.8 * m.gain_down, false),
        ] {
            let r = run(j, g);
            eprintln!(
                "mode {j}: {label} = {g:.3}: {:?}, last-second error RMS {:.3e} m (nominal \
                 {:.3e}), growth ×{:.2} per second, chatter {:.0} N",
                r.0, r.1, nominal.1, r.2, r.3
            );
            if stable {
                assert_eq!(r.0, RunStatus::Ok, "mode {j}, {label}: {r:?}");
                assert!(r.2 < 1.5, "mode {j}, {label}: error grows: {r:?}");
                // Near the upper margin the loop is stiffer: as accurate as nominal. Near the
                // lower one it is 5× softer than designed, so it tracks worse but stays stable.
                if g > 1.0 {
                    assert!(r.1 < 5.0 * nominal.1, "mode {j}, {label}: {r:?}");
                }
            } else {
                // Unstable: stopped, a limit cycle by the simulator's chatter test (the 414 Hz
                // oscillation above the upper margin), or a sustained oscillation 100× the
                // nominal error (the 36 Hz one below the lower margin: too slow for the
                // chatter test, bounded by the force limits).
                assert!(
                    matches!(r.0, RunStatus::Diverged | RunStatus::LimitCycle)
                        || r.1 > 100.0 * nominal.1,
                    "mode {j}, {label}: {r:?}"
                );
            }
        }
    }
}
