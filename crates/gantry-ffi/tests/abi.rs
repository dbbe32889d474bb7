//! The C ABI from Rust: the S1 ARSCR loop built from the extern functions alone reproduces the
//! simulator's run bit for bit; null pointers and bad parameters give status codes.

use std::ptr;

use gantry_core::control::{Arscr, ArscrParams};
use gantry_ffi::*;
use gantry_sim::{run_closed_loop, SimConfig};

const TS: f64 = 5e-4;

/// The loop of `examples/c/s1_arscr.c`, through the ABI: (u1, u2, x1, x2) per sample.
fn abi_loop(duration_s: f64) -> Vec<[f64; 4]> {
    let n = (duration_s / TS).round() as u64;
    let mut out = Vec::new();
    unsafe {
        let mut lc = GantryLifecycleParams {
            max_skew_m: 0.0,
            max_rejected_samples: 0,
            bumpless_tau_s: 0.0,
        };
        assert_eq!(gantry_lifecycle_params_default(&mut lc), GantryStatus::Ok);
        lc.bumpless_tau_s = 0.0; // the simulator starts the controller without a fade
        let mut ap = std::mem::zeroed::<GantryArscrParams>();
        assert_eq!(gantry_arscr_params_default(&mut ap), GantryStatus::Ok);
        let mut c = ptr::null_mut();
        assert_eq!(
            gantry_controller_new_arscr(&ap, &lc, &mut c),
            GantryStatus::Ok
        );
        let mut enc = ptr::null_mut();
        assert_eq!(
            gantry_encoder_new(1e-6, TS, 500.0, &mut enc),
            GantryStatus::Ok
        );
        let mut plant = ptr::null_mut();
        assert_eq!(
            gantry_plant_new_paper(TS, gantry_sim::DEFAULT_SUBSTEPS, 0.1, &mut plant),
            GantryStatus::Ok
        );
        let mut m = GantryMeasurement::default();
        let mut counts = [0i64; 2];
        let mut x = [0.0; 2];
        let mut u = [0.0; 2];
        let mut r = GantryReference::default();
        for k in 0..=n {
            let t = k as f64 * TS;
            assert_eq!(
                gantry_plant_counts(plant, 1e-6, counts.as_mut_ptr()),
                GantryStatus::Ok
            );
            assert_eq!(
                gantry_encoder_measure(enc, counts.as_ptr(), TS, 0.1, 0.0, &mut m),
                GantryStatus::Ok
            );
            if k == 0 {
                assert_eq!(
                    gantry_controller_activate(c, &m, u.as_ptr()),
                    GantryStatus::Ok
                );
            }
            assert_eq!(gantry_reference_s1(t, &mut r), GantryStatus::Ok);
            let st = gantry_controller_step(c, t, TS, &m, &r, u.as_mut_ptr());
            assert_eq!(st, GantryStatus::Ok, "sample {k}");
            assert_eq!(
                gantry_plant_motor_positions(plant, x.as_mut_ptr()),
                GantryStatus::Ok
            );
            out.push([u[0], u[1], x[0], x[1]]);
            if k == n {
                break;
            }
            assert_eq!(gantry_plant_advance(plant, u.as_ptr()), GantryStatus::Ok);
        }
        gantry_controller_free(c);
        gantry_encoder_free(enc);
        gantry_plant_free(plant);
    }
    out
}

#[test]
fn s1_arscr_through_the_abi_is_bit_identical_to_the_simulator() {
    let d = 2.0;
    let got = abi_loop(d);
    let cfg = SimConfig {
        duration_s: d,
        ..SimConfig::default()
    };
    let mut c = Arscr::new(ArscrParams::bench(), cfg.limits).unwrap();
    let log = run_closed_loop(&cfg, &mut c).unwrap();
    assert_eq!(got.len(), log.samples.len());
    for (k, (g, s)) in got.iter().zip(&log.samples).enumerate() {
        let want = [s.u1, s.u2, s.x1, s.x2];
        for j in 0..4 {
            assert_eq!(g[j].to_bits(), want[j].to_bits(), "sample {k}, column {j}");
        }
    }
    // The run does something: S1 moves by over 0.1 m and is tracked to under 0.1 mm.
    let max_ref = log
        .samples
        .iter()
        .map(|s| s.x_ref.abs())
        .fold(0.0, f64::max);
    let max_err = log
        .samples
        .iter()
        .map(|s| (s.x1 - s.x_ref).abs())
        .fold(0.0, f64::max);
    assert!(
        max_ref > 0.1 && max_err < 1e-4,
        "max |x_ref| {max_ref}, max |e1| {max_err}"
    );
}

#[test]
fn null_pointers_and_bad_parameters_give_status_codes() {
    unsafe {
        let mut c = ptr::null_mut();
        assert_eq!(
            gantry_controller_new(GantryControllerKind::Pd, ptr::null(), ptr::null_mut()),
            GantryStatus::NullPointer
        );
        for kind in [
            GantryControllerKind::Pd,
            GantryControllerKind::Ccc,
            GantryControllerKind::MasterSlave,
            GantryControllerKind::Rscr,
            GantryControllerKind::Arscr,
            GantryControllerKind::Lqg,
        ] {
            assert_eq!(
                gantry_controller_new(kind, ptr::null(), &mut c),
                GantryStatus::Ok
            );
            let m = GantryMeasurement::default();
            let r = GantryReference::default();
            let mut u = [1.0; 2];
            assert_eq!(
                gantry_controller_step(c, 0.0, TS, &m, &r, u.as_mut_ptr()),
                GantryStatus::Inactive
            );
            assert_eq!(u, [0.0; 2]);
            assert_eq!(
                gantry_controller_activate(c, &m, u.as_ptr()),
                GantryStatus::Ok
            );
            assert_eq!(
                gantry_controller_step(c, 0.0, f64::NAN, &m, &r, u.as_mut_ptr()),
                GantryStatus::FaultPeriod
            );
            assert_eq!(
                gantry_controller_step(c, 0.0, TS, ptr::null(), &r, u.as_mut_ptr()),
                GantryStatus::NullPointer
            );
            assert_eq!(gantry_controller_deactivate(c), GantryStatus::Inactive);
            gantry_controller_free(c);
        }
        let mut ap = std::mem::zeroed::<GantryArscrParams>();
        gantry_arscr_params_default(&mut ap);
        ap.epsilon_w = -1.0;
        assert_eq!(
            gantry_controller_new_arscr(&ap, ptr::null(), &mut c),
            GantryStatus::InvalidParameter
        );
        let mut e = ptr::null_mut();
        assert_eq!(
            gantry_encoder_new(0.0, TS, 500.0, &mut e),
            GantryStatus::InvalidParameter
        );
        let mut p = ptr::null_mut();
        assert_eq!(
            gantry_plant_new_paper(-1.0, 4, 0.1, &mut p),
            GantryStatus::InvalidParameter
        );
        gantry_controller_free(ptr::null_mut());
        assert_eq!(
            gantry_controller_deactivate(ptr::null_mut()),
            GantryStatus::NullPointer
        );
    }
}
