//! The controlled stop in closed loop, and the fault hooks of the engine.
//!
//! - a stop requested mid-motion on S1 is bumpless (no force step beyond the loop's normal
//!   sample-to-sample change), stays inside the force limits unsaturated, keeps the skew small
//!   and ends at rest;
//! - each engine hook does what its fault says (drive loss, overrun, encoder freeze), on the
//!   design-model loop and on the truth-plant loop.

use gantry_core::control::{Ccc, CccGains, Command, Controller, Measurement, Pd, PdGains, Signals};
use gantry_core::safety::{Supervisor, SupervisorParams, SupervisorState};
use gantry_core::trajectory::RefSample;
use gantry_sim::{run_closed_loop, Fault, FaultKind, FaultList, SimConfig, SimLog};

/// A supervisor that is asked to stop at `t_stop_s` (as a drive's fault signal would).
struct StopAt<C: Controller> {
    sup: Supervisor<C>,
    t_stop_s: f64,
}

impl<C: Controller> Controller for StopAt<C> {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        if t_s >= self.t_stop_s {
            self.sup.request_stop();
        }
        self.sup.update(t_s, m, r)
    }
    fn reset(&mut self) {
        self.sup.reset()
    }
    fn signals(&self) -> Signals {
        self.sup.signals()
    }
    fn name(&self) -> &'static str {
        "stop-at"
    }
}

fn max_du(log: &SimLog, t0: f64, t1: f64) -> f64 {
    log.samples
        .windows(2)
        .filter(|w| w[1].t >= t0 && w[1].t <= t1)
        .map(|w| (w[1].u1 - w[0].u1).abs().max((w[1].u2 - w[0].u2).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn requested_stop_is_bumpless_within_force_limits_and_ends_at_rest() {
    // S1 at 2.0 s runs at about its peak speed (0.6 m/s).
    let t_stop = 2.0;
    let cfg = SimConfig {
        plant: gantry_core::PlantParams::paper_true_bench(),
        duration_s: 3.0,
        ..SimConfig::default()
    };
    for law in ["PD", "CCC"] {
        let inner: gantry_core::control::AnyController = match law {
            "PD" => Pd::new(PdGains::paper(), cfg.limits).unwrap().into(),
            _ => Ccc::new(CccGains::paper(), cfg.limits).unwrap().into(),
        };
        let mut c = StopAt {
            sup: Supervisor::new(inner, SupervisorParams::default()).unwrap(),
            t_stop_s: t_stop,
        };
        let log = run_closed_loop(&cfg, &mut c).unwrap();
        let before = max_du(&log, t_stop - 0.5, t_stop - 0.001);
        let at = max_du(&log, t_stop - 0.001, t_stop + 0.01);
        assert!(
            at <= 1.5 * before + 5.0,
            "{law}: force step at the stop {at} N vs {before} N per sample before"
        );
        let ev = *c.sup.stop_event().unwrap();
        assert_eq!(ev.reason.as_str(), "external");
        assert_eq!(c.sup.state(), SupervisorState::Stopped, "{law}");
        let stop: Vec<_> = log.samples.iter().filter(|s| s.t >= t_stop).collect();
        for s in &stop {
            // Unsaturated: the stop needs less than the motors' peak force.
            assert!(
                s.u1_unsat.abs() < cfg.limits.peak_n[0],
                "{law}: {}",
                s.u1_unsat
            );
            assert!(
                s.u2_unsat.abs() < cfg.limits.peak_n[1],
                "{law}: {}",
                s.u2_unsat
            );
            assert!(s.e_s.abs() < 0.5 * SupervisorParams::default().limits.warn_skew_m);
        }
        let last = stop.last().unwrap();
        assert!(
            last.v1.abs() < 1e-3 && last.v2.abs() < 1e-3,
            "{law}: not at rest"
        );
        // The beam stops within the profile's distance (~0.6²/20 + 0.6·10/1000 ≈ 2.4 cm) of
        // where the stop began, plus the tracking error.
        let x0 = stop[0].x;
        assert!(
            (last.x - x0).abs() < 0.03,
            "{law}: stop distance {}",
            last.x - x0
        );
    }
}

fn with_fault(kind: FaultKind, t_s: f64, realistic: bool) -> SimConfig {
    let base = if realistic {
        SimConfig::realistic()
    } else {
        SimConfig::default()
    };
    SimConfig {
        duration_s: 0.6,
        faults: FaultList::from_slice(&[Fault { t_s, kind }]).unwrap(),
        ..base
    }
}

#[test]
fn drive_loss_hook_gives_zero_force_from_its_time_on_both_loops() {
    for realistic in [false, true] {
        let cfg = with_fault(FaultKind::DriveLoss { side: 1 }, 0.3, realistic);
        let mut pd = Pd::new(PdGains::paper(), cfg.limits).unwrap();
        let log = run_closed_loop(&cfg, &mut pd).unwrap();
        assert!(log
            .samples
            .iter()
            .filter(|s| s.t >= 0.3)
            .all(|s| s.u2 == 0.0));
        assert!(log.samples.iter().any(|s| s.t < 0.3 && s.u2 != 0.0));
    }
}

#[test]
fn overrun_hook_holds_the_command_on_the_missed_samples() {
    for realistic in [false, true] {
        let ts = SimConfig::default().ts_s;
        let t_f = 0.3;
        let cfg = with_fault(FaultKind::Overrun { samples: 10 }, t_f, realistic);
        let mut pd = Pd::new(PdGains::paper(), cfg.limits).unwrap();
        let log = run_closed_loop(&cfg, &mut pd).unwrap();
        let k0 = (t_f / ts).round() as usize;
        let held = &log.samples[k0 - 1..k0 + 10];
        let u: Vec<f64> = held.iter().map(|s| s.u1_unsat).collect();
        assert!(u.iter().all(|&x| x == u[0]), "{realistic}: {u:?}");
        assert_ne!(log.samples[k0 + 10].u1_unsat, u[0]);
    }
}

#[test]
fn encoder_freeze_hook_holds_the_reading() {
    let cfg = with_fault(FaultKind::EncoderFreeze { side: 0 }, 0.2, true);
    let mut pd = Pd::new(PdGains::paper(), cfg.limits).unwrap();
    // PD pushes the carriage whose reading froze until the beam racks past the simulator's
    // limit (the runaway the fault campaign reports): the log up to there is enough.
    let log = match run_closed_loop(&cfg, &mut pd) {
        Ok(l) => l,
        Err(gantry_sim::SimError::Diverged(d)) => d.log,
        Err(e) => panic!("{e}"),
    };
    let frozen: Vec<f64> = log
        .samples
        .iter()
        .filter(|s| s.t >= 0.2)
        .map(|s| s.x1_meas)
        .collect();
    assert!(frozen.iter().all(|&x| x == frozen[0]));
    // ... while the carriage itself moves on.
    let moved = log.samples.iter().filter(|s| s.t >= 0.2).map(|s| s.x1);
    let (lo, hi) = moved.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    assert!(hi - lo > 1e-4);
}

#[test]
fn fault_times_beyond_the_run_are_rejected_by_the_config() {
    let cfg = with_fault(FaultKind::DriveLoss { side: 0 }, 5.0, false);
    let e = cfg.validate().unwrap_err();
    assert_eq!(e.field, "faults[0].time_s");
}
