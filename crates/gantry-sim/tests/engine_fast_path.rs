//! The engine skips the fault hooks when there are no faults and shares the stage inputs of
//! RK4 stages at the same time (issue 10, speed). A run with an inert fault goes through every
//! hook at every sample; its log must be the fault-free run's log to the bit — with the
//! end-effector moving (a jerk-limited move of `h`) and a disturbance profile, so that the
//! stage inputs change within a sample.

use gantry_core::control::{Arscr, ArscrParams};
use gantry_core::trajectory::{PointToPoint, Trajectory};
use gantry_core::PlantParams;
use gantry_sim::{
    run_closed_loop, Disturbance, EndEffectorMotion, Fault, FaultKind, FaultList, ForceProfile,
    SimConfig, SimLog,
};

fn run(faults: FaultList) -> SimLog {
    let mv = PointToPoint::new(-0.2, 0.4, 0.1, 0.5, 5.0, 200.0).unwrap();
    let cfg = SimConfig {
        plant: PlantParams::paper_true_bench(),
        duration_s: 1.0,
        end_effector: EndEffectorMotion::Prescribed(Trajectory::PointToPoint(mv)),
        disturbance: [
            Disturbance::Profile(ForceProfile::Sine {
                amplitude_n: 20.0,
                frequency_hz: 7.0,
                phase_rad: 0.3,
                offset_n: 0.0,
            }),
            Disturbance::None,
        ],
        faults,
        ..SimConfig::default()
    };
    let mut c = Arscr::new(ArscrParams::bench(), cfg.limits).unwrap();
    run_closed_loop(&cfg, &mut c).unwrap()
}

#[test]
fn engine_without_faults_logs_what_the_hooked_path_logs() {
    // A force limit at 99.9 % of the peak from t = 0 (the commands stay below it, asserted
    // below): every hook runs at every sample, none changes anything.
    let inert = FaultList::from_slice(&[Fault {
        t_s: 0.0,
        kind: FaultKind::ForceLimit {
            side: 0,
            fraction: 0.999,
        },
    }])
    .unwrap();
    let (a, b) = (run(FaultList::none()), run(inert));
    assert_eq!(a.len(), 2001);
    assert_eq!(a.len(), b.len());
    let h: Vec<f64> = a.samples().iter().map(|s| s.h).collect();
    assert!(
        h[0] < -0.19 && h[2000] > 0.19,
        "the end-effector did not move"
    );
    let peak = SimConfig::default().limits.peak_n[0];
    let u_max = a.samples().iter().map(|s| s.u1.abs()).fold(0.0, f64::max);
    assert!(
        u_max < 0.999 * peak,
        "|u1| reached {u_max} N: the fault would act"
    );
    for (k, (x, y)) in a.samples().iter().zip(b.samples()).enumerate() {
        assert_eq!(format!("{x:?}"), format!("{y:?}"), "sample {k}");
    }
}
