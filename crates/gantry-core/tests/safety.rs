//! Skew monitor, stop profile and supervisor (`gantry_core::safety`): the monitor trips at its
//! limits and not below, the hysteresis holds, the stop profile respects its limits and ends at
//! rest, and nothing panics or leaves its force limits on any input.

use gantry_core::control::{Controller, Measurement, Pd, PdGains};
use gantry_core::safety::{
    SkewLimits, SkewMonitor, SkewStatus, StopLimits, StopProfile, StopReason, Supervisor,
    SupervisorParams, SupervisorState,
};
use gantry_core::trajectory::RefSample;
use gantry_core::ForceLimits;
use proptest::prelude::*;

#[test]
fn monitor_trips_at_the_fault_limit_and_not_below() {
    let l = SkewLimits::default();
    for sign in [1.0, -1.0] {
        let mut m = SkewMonitor::new(l);
        let below = l.fault_skew_m * (1.0 - 1e-12);
        assert_eq!(m.step(sign * below, 0.0), SkewStatus::Warning);
        assert_eq!(m.step(sign * l.fault_skew_m, 0.0), SkewStatus::Fault);
        // Latched: back to zero skew stays a fault until reset.
        assert_eq!(m.step(0.0, 0.0), SkewStatus::Fault);
        m.reset();
        assert_eq!(m.step(0.0, 0.0), SkewStatus::Normal);
    }
}

#[test]
fn monitor_warns_at_the_warning_limit_and_not_below() {
    let l = SkewLimits::default();
    let mut m = SkewMonitor::new(l);
    let below = l.warn_skew_m * (1.0 - 1e-12);
    assert_eq!(m.step(below, 0.0), SkewStatus::Normal);
    assert_eq!(m.step(l.warn_skew_m, 0.0), SkewStatus::Warning);
}

#[test]
fn monitor_rate_limits_trip_at_the_limit_and_not_below() {
    let l = SkewLimits::default();
    let mut m = SkewMonitor::new(l);
    assert_eq!(m.step(0.0, l.warn_rate_mps * 0.999), SkewStatus::Normal);
    assert_eq!(m.step(0.0, -l.warn_rate_mps), SkewStatus::Warning);
    assert_eq!(m.step(0.0, l.fault_rate_mps * 0.999), SkewStatus::Warning);
    assert_eq!(m.step(0.0, -l.fault_rate_mps), SkewStatus::Fault);
}

#[test]
fn warning_clears_only_below_the_hysteresis_band() {
    let l = SkewLimits::default();
    let mut m = SkewMonitor::new(l);
    assert_eq!(m.step(l.warn_skew_m, 0.0), SkewStatus::Warning);
    let band = (1.0 - l.hysteresis) * l.warn_skew_m;
    assert_eq!(m.step(band * 1.001, 0.0), SkewStatus::Warning);
    assert_eq!(m.step(band * 0.999, 0.0), SkewStatus::Normal);
}

#[test]
fn non_finite_input_is_a_fault() {
    for (s, r) in [
        (f64::NAN, 0.0),
        (0.0, f64::INFINITY),
        (f64::NEG_INFINITY, 0.0),
    ] {
        let mut m = SkewMonitor::new(SkewLimits::default());
        assert_eq!(m.step(s, r), SkewStatus::Fault);
    }
}

#[test]
fn default_limits_come_from_the_allowed_yaw() {
    let l = SkewLimits::default();
    assert!((l.fault_skew_m - 1.6e-3).abs() < 1e-15);
    assert!((l.warn_skew_m - 0.8e-3).abs() < 1e-15);
    assert!((l.fault_rate_mps - 0.64).abs() < 1e-12);
    assert!((l.fault_torque_nm(0.8, 9500.0) - 19.0).abs() < 1e-9);
    let t = SkewLimits::from_racking_torque(0.8, 9500.0, 19.0);
    assert!((t.fault_skew_m - l.fault_skew_m).abs() < 1e-15);
    assert!(l.validate().is_ok());
    let bad = SkewLimits {
        warn_skew_m: 2.0 * l.fault_skew_m,
        ..l
    };
    assert_eq!(bad.validate().unwrap_err().field, "warn_skew_m");
}

/// Runs a profile to rest; returns the samples (t, x, v, a).
fn run_profile(lim: StopLimits, x: f64, v: f64, a: f64, dt: f64) -> Vec<(f64, f64, f64, f64)> {
    let mut p = StopProfile::new(lim, x, v, a);
    let mut out = vec![(0.0, x, v, a)];
    for k in 1..200_000 {
        let r = p.advance(dt);
        out.push((k as f64 * dt, r.pos_m, r.vel_mps, r.acc_mps2));
        if p.is_done() {
            break;
        }
    }
    out
}

#[test]
fn stop_profile_reaches_rest_within_its_limits() {
    let lim = StopLimits::default();
    let dt = 5e-4;
    for (v0, a0) in [
        (0.63, 0.0),
        (-0.63, 2.0),
        (0.5, 6.3),
        (0.5, -6.3),
        (1e-6, 0.0),
        (2.0, -9.0),
    ] {
        let s = run_profile(lim, 0.1, v0, a0, dt);
        let last = s.last().unwrap();
        assert_eq!(
            (last.2, last.3),
            (0.0, 0.0),
            "ends at rest from ({v0}, {a0})"
        );
        let dir = v0.signum();
        for w in s.windows(2) {
            let (a, b) = (w[0], w[1]);
            // Never reverses, never decelerates harder than the limit, jerk within the limit.
            assert!(dir * b.2 >= -1e-12, "v reversed from ({v0}, {a0}): {b:?}");
            assert!(b.3.abs() <= lim.decel_mps2.max(a0.abs()) * (1.0 + 1e-9));
            let jerk = (b.3 - a.3).abs() / dt;
            assert!(
                jerk <= lim.jerk_mps3 * (1.0 + 1e-6) || b.3 == 0.0 && b.2 == 0.0,
                "jerk {jerk} from ({v0}, {a0}) at {b:?}"
            );
            assert!(dir * (b.1 - a.1) >= -1e-12, "moved backwards");
        }
    }
}

#[test]
fn stop_profile_distance_matches_the_closed_form() {
    // From v0 at a = 0: build-up to −A in A/J, hold, ramp out: the distance of the ideal
    // trapezoidal-acceleration stop is v0²/(2A) + v0·A/(2J).
    let lim = StopLimits::default();
    let v0 = 0.6;
    let s = run_profile(lim, 0.0, v0, 0.0, 5e-4);
    let d = s.last().unwrap().1;
    let ideal = v0 * v0 / (2.0 * lim.decel_mps2) + v0 * lim.decel_mps2 / (2.0 * lim.jerk_mps3);
    assert!((d - ideal).abs() < 2e-4 * ideal.max(1e-3), "{d} vs {ideal}");
}

fn pd() -> Pd {
    Pd::new(PdGains::paper(), ForceLimits::default()).unwrap()
}

#[test]
fn supervisor_stops_on_the_warning_and_records_why() {
    let p = SupervisorParams::default();
    let mut s = Supervisor::new(pd(), p).unwrap();
    let r = RefSample {
        pos_m: 0.0,
        vel_mps: 0.5,
        acc_mps2: 0.0,
    };
    let mut m = Measurement::default();
    s.update(0.0, &m, &r);
    assert_eq!(s.state(), SupervisorState::Normal);
    // A skew rate at the warning limit (no skew yet, so no side to follow).
    m.v_mps = [0.5 + p.limits.warn_rate_mps, 0.5];
    s.update(5e-4, &m, &r);
    assert_eq!(s.state(), SupervisorState::Stopping);
    let e = *s.stop_event().unwrap();
    assert_eq!(e.reason, StopReason::SkewRateLimit(SkewStatus::Warning));
    assert_eq!(e.reason.as_str(), "skew-rate-warning");
    assert!(e.follow.is_none());
    assert_eq!(e.t_s, 5e-4);
    // The profile brings the reference to rest; the supervisor then reports Stopped.
    let mut t = 5e-4;
    for _ in 0..10_000 {
        t += 5e-4;
        s.update(t, &Measurement::default(), &r);
    }
    assert_eq!(s.state(), SupervisorState::Stopped);
    assert!(s.stop_event().unwrap().rest_t_s.is_finite());
    s.reset();
    assert_eq!(s.state(), SupervisorState::Normal);
    assert!(s.stop_event().is_none());
}

#[test]
fn a_skewed_side_off_the_stop_reference_is_followed() {
    let p = SupervisorParams::default();
    let mut s = Supervisor::new(pd(), p).unwrap();
    let r = RefSample {
        pos_m: 0.0,
        vel_mps: 0.5,
        acc_mps2: 0.0,
    };
    s.update(0.0, &Measurement::default(), &r);
    // Motor 1 is the warning skew ahead of the reference and of motor 2, and moving on.
    let m = Measurement {
        x_m: [p.limits.warn_skew_m, 0.0],
        v_mps: [0.5, 0.5],
        ..Measurement::default()
    };
    s.update(5e-4, &m, &r);
    let e = *s.stop_event().unwrap();
    assert_eq!(e.reason, StopReason::SkewLimit(SkewStatus::Warning));
    assert_eq!(e.follow.map(|f| f.0), Some(0));
}

#[test]
fn external_stop_request_is_recorded() {
    let mut s = Supervisor::new(pd(), SupervisorParams::default()).unwrap();
    s.request_stop();
    s.update(0.0, &Measurement::default(), &RefSample::default());
    assert_eq!(s.stop_event().unwrap().reason, StopReason::External);
}

#[test]
fn invalid_parameters_name_the_field() {
    let p = SupervisorParams {
        follow_error_m: -1.0,
        ..SupervisorParams::default()
    };
    assert_eq!(
        Supervisor::new(pd(), p).unwrap_err().field,
        "follow_error_m"
    );
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e3..1e3f64,
        -1e-3..1e-3f64,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(1e300),
    ]
}

proptest! {
    #[test]
    fn supervisor_output_is_finite_and_limited(
        xs in proptest::collection::vec((any_f64(), any_f64(), any_f64(), any_f64(), any_f64(), any_f64()), 1..60),
        dts in proptest::collection::vec(any_f64(), 60),
    ) {
        let lim = ForceLimits::default();
        let mut s = Supervisor::new(pd(), SupervisorParams::default()).unwrap();
        let mut t = 0.0;
        for (k, (x1, x2, v1, v2, r, rv)) in xs.into_iter().enumerate() {
            t += if dts[k].is_finite() { dts[k].abs().min(1.0) } else { 5e-4 };
            let m = Measurement { x_m: [x1, x2], v_mps: [v1, v2], h_m: 0.1, hd_mps: 0.0 };
            let rf = RefSample { pos_m: r, vel_mps: rv, acc_mps2: 0.0 };
            let u = s.update(if k == 3 { dts[0] } else { t }, &m, &rf).u_n;
            for (ui, peak) in u.iter().zip(lim.peak_n) {
                prop_assert!(ui.is_finite() && ui.abs() <= peak);
            }
        }
    }

    #[test]
    fn stop_profile_is_finite_and_terminates(
        x in any_f64(), v in any_f64(), a in any_f64(), dt in any_f64(),
    ) {
        let mut p = StopProfile::new(StopLimits::default(), x, v, a);
        for _ in 0..100_000 {
            let r = p.advance(if dt.is_finite() && dt > 0.0 { dt.min(1.0) } else { dt });
            prop_assert!(r.pos_m.is_finite() && r.vel_mps.is_finite() && r.acc_mps2.is_finite());
            if p.is_done() { break; }
        }
        if dt.is_finite() && dt >= 1e-4 && v.abs() < 10.0 && a.abs() < 10.0 {
            prop_assert!(p.is_done());
        }
    }
}
