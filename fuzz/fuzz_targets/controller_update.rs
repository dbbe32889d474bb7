//! Arbitrary bytes → one of the five controllers (with a valid preset from `gantry_core`, the
//! default measurement guard or fuzzed valid thresholds, default or fuzzed valid force limits)
//! and a sequence of measurements, references and sample times with any `f64` (NaN, ±∞, huge,
//! subnormal). Every command must be finite and inside the force limits; nothing may panic.
#![no_main]

use std::hint::black_box;

use arbitrary::Arbitrary;
use gantry_core::control::{
    AnyController, Arscr, ArscrParams, Ccc, CccGains, Controller, GuardParams, MasterSlave,
    Measurement, Pd, PdGains,
};
use gantry_core::params::ForceLimits;
use gantry_core::trajectory::RefSample;
use libfuzzer_sys::fuzz_target;

/// Nominal sample period, s.
const TS: f64 = 0.5e-3;

/// Values that sit on the edges of the guard and of floating point.
const SPECIAL: [f64; 24] = [
    0.0,
    -0.0,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::MAX,
    f64::MIN,
    f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    f64::EPSILON,
    1e300,
    -1e300,
    1e-300,
    10.0,
    10.000_000_000_000_002,
    -10.0,
    0.01,
    0.010_000_000_000_000_002,
    1e-5,
    1e154,
    4000.0,
    1e15,
    -1e15,
];

/// A fuzzed number: raw bits, a plausible small value (µm / µm/s steps) or an edge value.
#[derive(Arbitrary, Clone, Copy, Debug)]
enum Val {
    Raw(f64),
    Micro(i32),
    Milli(i16),
    Special(u8),
}

impl Val {
    fn get(self) -> f64 {
        match self {
            Self::Raw(v) => v,
            Self::Micro(i) => f64::from(i) * 1e-6,
            Self::Milli(i) => f64::from(i) * 1e-3,
            Self::Special(i) => SPECIAL[usize::from(i) % SPECIAL.len()],
        }
    }
}

#[derive(Arbitrary, Debug)]
enum Kind {
    Pd,
    Ccc,
    MasterSlave,
    Rscr,
    Arscr,
}

#[derive(Arbitrary, Debug)]
enum Time {
    /// One nominal sample after the previous time.
    Next,
    /// A fuzzed step after the previous time.
    Step(Val),
    /// The same time again.
    Same,
    /// Any time at all.
    Abs(Val),
}

#[derive(Arbitrary, Debug)]
struct Step {
    time: Time,
    x: [Val; 2],
    v: [Val; 2],
    h: Val,
    hd: Val,
    r: [Val; 3],
    reset: u8,
}

#[derive(Arbitrary, Debug)]
struct Input {
    kind: Kind,
    /// `true`: the "paper as printed" preset instead of the bench one.
    printed: bool,
    /// Other guard thresholds (kept only when valid): lets wild values reach the laws.
    guard: Option<([Val; 5], u8)>,
    /// Other force limits (kept only when valid).
    peak: Option<[Val; 2]>,
    steps: Vec<Step>,
}

fn build(input: &Input) -> (AnyController, ForceLimits) {
    let mut limits = ForceLimits::default();
    if let Some(p) = input.peak {
        let l = ForceLimits {
            peak_n: [p[0].get(), p[1].get()],
            ..limits
        };
        if l.validate().is_ok() {
            limits = l;
        }
    }
    let pd = if input.printed {
        PdGains::paper_as_printed_si()
    } else {
        PdGains::paper()
    };
    let ccc = if input.printed {
        CccGains::paper_as_printed()
    } else {
        CccGains::paper()
    };
    let arscr = if input.printed {
        ArscrParams::paper_as_printed()
    } else {
        ArscrParams::bench()
    };
    let guard = input.guard.map(|(g, hold)| GuardParams {
        max_abs_position_m: g[0].get(),
        max_skew_m: g[1].get(),
        max_speed_mps: g[2].get(),
        max_accel_mps2: g[3].get(),
        jump_tolerance_m: g[4].get(),
        hold_samples: u32::from(hold % 8),
    });
    let guard = guard.filter(|g| g.validate().is_ok());
    // Valid presets and limits: construction must succeed.
    let c: AnyController = match input.kind {
        Kind::Pd => {
            let c = Pd::new(pd, limits).expect("valid PD preset");
            match guard {
                Some(g) => c.with_guard(g).expect("validated guard").into(),
                None => c.into(),
            }
        }
        Kind::Ccc => {
            let c = Ccc::new(ccc, limits).expect("valid CCC preset");
            match guard {
                Some(g) => c.with_guard(g).expect("validated guard").into(),
                None => c.into(),
            }
        }
        Kind::MasterSlave => {
            let c = MasterSlave::new(pd, limits).expect("valid master-slave preset");
            match guard {
                Some(g) => c.with_guard(g).expect("validated guard").into(),
                None => c.into(),
            }
        }
        Kind::Rscr | Kind::Arscr => {
            let p = if matches!(input.kind, Kind::Rscr) {
                arscr.rscr()
            } else {
                arscr
            };
            let c = Arscr::new(p, limits).expect("valid ARSCR preset");
            match guard {
                Some(g) => c.with_guard(g).expect("validated guard").into(),
                None => c.into(),
            }
        }
    };
    (c, limits)
}

fuzz_target!(|input: Input| {
    let (mut c, limits) = build(&input);
    black_box(c.name());
    let mut t = 0.0f64;
    for (k, s) in input.steps.iter().take(512).enumerate() {
        t = match s.time {
            Time::Next => t + TS,
            Time::Step(d) => t + d.get(),
            Time::Same => t,
            Time::Abs(v) => v.get(),
        };
        let m = Measurement {
            x_m: [s.x[0].get(), s.x[1].get()],
            v_mps: [s.v[0].get(), s.v[1].get()],
            h_m: s.h.get(),
            hd_mps: s.hd.get(),
        };
        let r = RefSample {
            pos_m: s.r[0].get(),
            vel_mps: s.r[1].get(),
            acc_mps2: s.r[2].get(),
        };
        let cmd = c.update(t, &m, &r);
        for i in 0..2 {
            let u = cmd.u_n[i];
            assert!(
                u.is_finite() && u.abs() <= limits.peak_n[i],
                "step {k}: {} command u{} = {u} with limit {} (t = {t}, m = {m:?}, r = {r:?})",
                c.name(),
                i + 1,
                limits.peak_n[i]
            );
        }
        black_box(c.signals());
        if s.reset == 0xA5 {
            c.reset();
        }
    }
});
