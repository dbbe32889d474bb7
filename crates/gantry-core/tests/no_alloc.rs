//! `update()` of every controller, the LQG and every observed controller allocates nothing: a counting global allocator around the system one (fine here:
//! integration tests link `std`; the library itself is `no_std` without `alloc`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use gantry_core::control::{
    Arscr, ArscrParams, Ccc, CccGains, Controller, Lqg, LqgParams, MasterSlave, Measurement,
    Observed, ObservedParams, Pd, PdGains,
};
use gantry_core::estimator::{Estimator, EstimatorKind, EstimatorParams};
use gantry_core::trajectory::Trajectory;
use gantry_core::ForceLimits;
use gantry_core::PlantParams;

struct Counting;

thread_local! {
    // Only this thread's allocations count, in this thread's counter: the test harness and the
    // other test of this file allocate on their own threads.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn allocs() -> usize {
    ALLOCS.with(Cell::get)
}

fn note_alloc() {
    if COUNTING.with(Cell::get) {
        ALLOCS.with(|a| a.set(a.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note_alloc();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        note_alloc();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(c: &mut dyn Controller) -> usize {
    // Good samples, then garbage (rejection path), then good again.
    let xs = [0.0, 1e-6, 2e-6, f64::NAN, 1e300, f64::INFINITY, 3e-6, 4e-6];
    let before = allocs();
    COUNTING.with(|c| c.set(true));
    for k in 0..4000u32 {
        let t = f64::from(k) * 5e-4;
        let x = xs[(k as usize) % xs.len()];
        let m = Measurement {
            x_m: [x, x + 1e-6],
            v_mps: [1e-3, 0.0],
            h_m: 0.1,
            hd_mps: 0.0,
        };
        let r = Trajectory::S1.eval(t);
        let u = c.update(t, &m, &r);
        std::hint::black_box(u);
        std::hint::black_box(c.signals());
    }
    c.reset();
    COUNTING.with(|c| c.set(false));
    allocs() - before
}

#[test]
fn update_allocates_nothing() {
    let lim = ForceLimits::default();
    let mut pd = Pd::new(PdGains::paper(), lim).unwrap();
    let mut ccc = Ccc::new(
        CccGains {
            ki_n_per_m_s: [1e5, 1e5],
            ..CccGains::paper()
        },
        lim,
    )
    .unwrap();
    let mut ms = MasterSlave::new(PdGains::paper(), lim).unwrap();
    let mut rscr = Arscr::rscr(ArscrParams::bench(), lim).unwrap();
    let mut arscr = Arscr::new(ArscrParams::bench(), lim).unwrap();
    let cs: [&mut dyn Controller; 5] = [&mut pd, &mut ccc, &mut ms, &mut rscr, &mut arscr];
    for c in cs {
        let name = c.name();
        assert_eq!(allocations_during(c), 0, "{name} allocated");
    }
    // The counter works (so a zero above means something).
    let before = allocs();
    COUNTING.with(|c| c.set(true));
    std::hint::black_box(vec![1u8; 16]);
    COUNTING.with(|c| c.set(false));
    assert!(allocs() > before);
}

#[test]
fn lqg_and_observed_update_allocate_nothing() {
    let lim = ForceLimits::default();
    let mut lqg = Lqg::new(LqgParams::bench(), lim).unwrap();
    assert_eq!(allocations_during(&mut lqg), 0, "LQG allocated");
    for kind in [
        EstimatorKind::LowPass { cutoff_hz: 500.0 },
        EstimatorKind::Kalman {
            force_noise_rms_n: 20.0,
        },
        EstimatorKind::KalmanDisturbance {
            force_noise_rms_n: 20.0,
            drift_n_per_sqrt_s: 2e4,
        },
        EstimatorKind::Disturbance { bandwidth_hz: 40.0 },
    ] {
        let est = Estimator::new(
            &PlantParams::paper(),
            EstimatorParams {
                kind,
                ..EstimatorParams::default()
            },
        )
        .unwrap();
        let mut c = Observed::new(
            Arscr::new(ArscrParams::bench(), lim).unwrap(),
            est,
            lim,
            ObservedParams {
                delay: true,
                compensate: true,
            },
        )
        .unwrap();
        assert_eq!(allocations_during(&mut c), 0, "{kind:?} allocated");
    }
    // The counter works (so a zero above means something).
    let before = allocs();
    COUNTING.with(|c| c.set(true));
    std::hint::black_box(vec![1u8; 16]);
    COUNTING.with(|c| c.set(false));
    assert!(allocs() > before);
}
