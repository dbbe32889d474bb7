//! Fault injection: drive, encoder, payload, collision and timing faults, each starting at a
//! given time, applied to a run through four hooks of the sampled-data loop (marked
//! `FAULT HOOK` in `engine.rs` and `truth/plant.rs`):
//!
//! 1. the plant parameters of the sample ([`FaultList::params`]: a payload falling off);
//! 2. the measurement after the sensor ([`FaultRuntime::measurement`]: encoder faults);
//! 3. the sample schedule ([`FaultList::skips_update`]: a computation overrun holds the last
//!    command instead of updating the controller);
//! 4. the command after saturation, before the plant ([`FaultList::command`]: drive faults and
//!    a collision-like force step).
//!
//! The list is fixed-size ([`MAX_FAULTS`]) so [`crate::SimConfig`] stays `Copy`.

use gantry_core::control::Measurement;
use gantry_core::params::{ForceLimits, PlantParams};

use crate::error::ConfigError;

/// Most faults in one run.
pub const MAX_FAULTS: usize = 8;

/// One fault's effect. `side` is 0 for motor 1, 1 for motor 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultKind {
    /// The drive of `side` stops producing force (0 N from the fault on).
    DriveLoss {
        /// Motor index, 0 or 1.
        side: usize,
    },
    /// The drive of `side` delivers at most `fraction` of its peak force.
    ForceLimit {
        /// Motor index, 0 or 1.
        side: usize,
        /// Fraction of the peak force still available. Range: 0 ≤ f < 1.
        fraction: f64,
    },
    /// The encoder of `side` freezes: its position reading stays at the value of the fault's
    /// sample, its velocity estimate reads 0.
    EncoderFreeze {
        /// Motor index, 0 or 1.
        side: usize,
    },
    /// The encoder of `side` jumps by `jump_m` and keeps the offset; the velocity estimate sees
    /// the step once, as a backward difference would (`jump/Ts` on one sample).
    EncoderJump {
        /// Motor index, 0 or 1.
        side: usize,
        /// Offset added to the reading, m. Range: finite, non-zero, |jump| ≤ 1 m.
        jump_m: f64,
    },
    /// The encoder of `side` drops a fraction of its counts: from the fault on, the reading
    /// advances by `(1 − fraction)` of the true motion, and so does the velocity estimate.
    EncoderDrop {
        /// Fraction of the counts lost. Range: 0 < f ≤ 1.
        fraction: f64,
        /// Motor index, 0 or 1.
        side: usize,
    },
    /// The payload falls off the end-effector: `mh` drops by `mass_kg`.
    PayloadLoss {
        /// Mass lost, kg. Range: 0 < m < `mh`.
        mass_kg: f64,
    },
    /// A collision-like force step on `side`: `force_n` acts on the carriage (positive along
    /// +x) for `duration_s`. It adds to the motor force the plant sees (the logged `u_i` is the
    /// net force at the carriage).
    Collision {
        /// Motor index, 0 or 1.
        side: usize,
        /// Force, N. Range: finite, non-zero, |F| ≤ 10⁵ N.
        force_n: f64,
        /// How long it acts, s. Range: > 0.
        duration_s: f64,
    },
    /// The controller misses `samples` consecutive samples (a computation overrun): the last
    /// command is held on them.
    Overrun {
        /// Samples missed. Range: 1 ..= 10 000.
        samples: u32,
    },
}

impl FaultKind {
    /// A short stable name (the scenario's `kind`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::DriveLoss { .. } => "drive-loss",
            Self::ForceLimit { .. } => "force-limit",
            Self::EncoderFreeze { .. } => "encoder-freeze",
            Self::EncoderJump { .. } => "encoder-jump",
            Self::EncoderDrop { .. } => "encoder-drop",
            Self::PayloadLoss { .. } => "payload-loss",
            Self::Collision { .. } => "collision",
            Self::Overrun { .. } => "overrun",
        }
    }

    fn side(&self) -> Option<usize> {
        match *self {
            Self::DriveLoss { side }
            | Self::ForceLimit { side, .. }
            | Self::EncoderFreeze { side }
            | Self::EncoderJump { side, .. }
            | Self::EncoderDrop { side, .. }
            | Self::Collision { side, .. } => Some(side),
            Self::PayloadLoss { .. } | Self::Overrun { .. } => None,
        }
    }
}

/// A fault and the time it starts, s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// Start time, s. Range: 0 ≤ t ≤ the run's duration.
    pub t_s: f64,
    /// What happens.
    pub kind: FaultKind,
}

/// Up to [`MAX_FAULTS`] faults of one run. Default: none.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FaultList {
    items: [Option<Fault>; MAX_FAULTS],
}

impl FaultList {
    /// No faults.
    pub const fn none() -> Self {
        Self {
            items: [None; MAX_FAULTS],
        }
    }

    /// A list of the given faults; an error when there are more than [`MAX_FAULTS`].
    pub fn from_slice(faults: &[Fault]) -> Result<Self, ConfigError> {
        let mut l = Self::none();
        for f in faults {
            l.push(*f)?;
        }
        Ok(l)
    }

    /// Adds a fault; an error when the list is full.
    pub fn push(&mut self, f: Fault) -> Result<(), ConfigError> {
        match self.items.iter_mut().find(|s| s.is_none()) {
            Some(slot) => {
                *slot = Some(f);
                Ok(())
            }
            None => Err(ConfigError::new(
                "faults",
                (MAX_FAULTS + 1) as f64,
                format!("at most {MAX_FAULTS} faults per run"),
            )),
        }
    }

    /// The faults, in insertion order.
    pub fn iter(&self) -> impl Iterator<Item = &Fault> {
        self.items.iter().flatten()
    }

    /// True when there is no fault.
    pub fn is_empty(&self) -> bool {
        self.iter().next().is_none()
    }

    /// Checks every fault against the run (`duration_s`) and the plant's `mh` (kg); the error
    /// names `faults[i].field` and the value.
    pub fn validate(&self, duration_s: f64, mh_kg: f64) -> Result<(), ConfigError> {
        for (i, f) in self.iter().enumerate() {
            let field = |name: &str| format!("faults[{i}].{name}");
            if !f.t_s.is_finite() {
                return Err(ConfigError::new(field("time_s"), f.t_s, "must be finite"));
            }
            if f.t_s < 0.0 {
                return Err(ConfigError::new(field("time_s"), f.t_s, "must be ≥ 0"));
            }
            if f.t_s > duration_s {
                return Err(ConfigError::new(
                    field("time_s"),
                    f.t_s,
                    format!("is beyond the run's duration ({duration_s} s)"),
                ));
            }
            if let Some(side) = f.kind.side() {
                if side > 1 {
                    return Err(ConfigError::new(
                        field("side"),
                        side as f64,
                        "must be 1 or 2",
                    ));
                }
            }
            let bad = |name: &str, v: f64, rule: &str| Err(ConfigError::new(field(name), v, rule));
            match f.kind {
                FaultKind::ForceLimit { fraction, .. }
                    if !(fraction.is_finite() && (0.0..1.0).contains(&fraction)) =>
                {
                    return bad("fraction", fraction, "must be in [0, 1)");
                }
                FaultKind::EncoderDrop { fraction, .. }
                    if !(fraction.is_finite() && fraction > 0.0 && fraction <= 1.0) =>
                {
                    return bad("fraction", fraction, "must be in (0, 1]");
                }
                FaultKind::EncoderJump { jump_m, .. }
                    if !(jump_m.is_finite() && jump_m != 0.0 && jump_m.abs() <= 1.0) =>
                {
                    return bad("jump_m", jump_m, "must be finite, non-zero and within ±1 m");
                }
                FaultKind::PayloadLoss { mass_kg }
                    if !(mass_kg.is_finite() && mass_kg > 0.0 && mass_kg < mh_kg) =>
                {
                    return bad(
                        "mass_kg",
                        mass_kg,
                        &format!("must be > 0 and below the end-effector mass ({mh_kg} kg)"),
                    );
                }
                FaultKind::Collision {
                    force_n,
                    duration_s: d,
                    ..
                } => {
                    if !(force_n.is_finite() && force_n != 0.0 && force_n.abs() <= 1e5) {
                        return bad(
                            "force_n",
                            force_n,
                            "must be finite, non-zero, within ±1e5 N",
                        );
                    }
                    if !(d.is_finite() && d > 0.0) {
                        return bad("duration_s", d, "must be > 0");
                    }
                }
                FaultKind::Overrun { samples } if samples == 0 || samples > 10_000 => {
                    return bad("samples", f64::from(samples), "must be in 1..=10000");
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// FAULT HOOK 1 — the plant parameters at sample time `t_s`.
    pub fn params(&self, t_s: f64, p: PlantParams) -> PlantParams {
        let mut p = p;
        for f in self.iter() {
            if let FaultKind::PayloadLoss { mass_kg } = f.kind {
                if t_s >= f.t_s {
                    p.mh_kg = (p.mh_kg - mass_kg).max(1e-6);
                }
            }
        }
        p
    }

    /// FAULT HOOK 3 — true when the controller misses the sample at `t_s` (period `ts_s`).
    pub fn skips_update(&self, t_s: f64, ts_s: f64) -> bool {
        self.iter().any(|f| match f.kind {
            FaultKind::Overrun { samples } => {
                // Samples k with t_fault ≤ t_k < t_fault + samples·Ts (half a period of slack
                // for the float sample times).
                let d = t_s - f.t_s;
                d > -0.5 * ts_s && d < (f64::from(samples) - 0.5) * ts_s
            }
            _ => false,
        })
    }

    /// FAULT HOOK 4 — the force each carriage receives, from the saturated command `u` (N).
    pub fn command(&self, t_s: f64, limits: &ForceLimits, u: [f64; 2]) -> [f64; 2] {
        let mut u = u;
        for f in self.iter() {
            if t_s < f.t_s {
                continue;
            }
            match f.kind {
                FaultKind::DriveLoss { side } if side < 2 => u[side] = 0.0,
                FaultKind::ForceLimit { side, fraction } if side < 2 => {
                    let m = fraction * limits.peak_n[side];
                    u[side] = u[side].clamp(-m, m);
                }
                _ => {}
            }
        }
        for f in self.iter() {
            if let FaultKind::Collision {
                side,
                force_n,
                duration_s,
            } = f.kind
            {
                if side < 2 && t_s >= f.t_s && t_s < f.t_s + duration_s {
                    u[side] += force_n;
                }
            }
        }
        u
    }
}

/// The state encoder faults need during a run (the frozen reading, the reading at the start of
/// a count drop).
#[derive(Clone, Copy, Debug, Default)]
pub struct FaultRuntime {
    anchor: [[Option<f64>; 2]; MAX_FAULTS],
}

impl FaultRuntime {
    /// Fresh state for a run.
    pub fn new() -> Self {
        Self::default()
    }

    /// FAULT HOOK 2 — the measurement the controller receives at `t_s`, from the sensor's `m`.
    pub fn measurement(
        &mut self,
        faults: &FaultList,
        t_s: f64,
        ts_s: f64,
        m: Measurement,
    ) -> Measurement {
        let mut m = m;
        for (j, f) in faults.iter().enumerate() {
            if t_s < f.t_s {
                continue;
            }
            let first = t_s - f.t_s < ts_s * (1.0 - 1e-9);
            match f.kind {
                FaultKind::EncoderFreeze { side } if side < 2 => {
                    let x0 = *self.anchor[j][side].get_or_insert(m.x_m[side]);
                    m.x_m[side] = x0;
                    m.v_mps[side] = 0.0;
                }
                FaultKind::EncoderJump { side, jump_m } if side < 2 => {
                    m.x_m[side] += jump_m;
                    if first {
                        m.v_mps[side] += jump_m / ts_s;
                    }
                }
                FaultKind::EncoderDrop { side, fraction } if side < 2 => {
                    let x0 = *self.anchor[j][side].get_or_insert(m.x_m[side]);
                    m.x_m[side] = x0 + (1.0 - fraction) * (m.x_m[side] - x0);
                    m.v_mps[side] *= 1.0 - fraction;
                }
                _ => {}
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(kind: FaultKind, t_s: f64) -> FaultList {
        FaultList::from_slice(&[Fault { t_s, kind }]).unwrap()
    }

    #[test]
    fn drive_loss_zeroes_one_side_from_its_time() {
        let l = one(FaultKind::DriveLoss { side: 1 }, 1.0);
        let lim = ForceLimits::default();
        assert_eq!(l.command(0.999, &lim, [5.0, 7.0]), [5.0, 7.0]);
        assert_eq!(l.command(1.0, &lim, [5.0, 7.0]), [5.0, 0.0]);
    }

    #[test]
    fn overrun_skips_exactly_its_samples() {
        let ts = 5e-4;
        let l = one(FaultKind::Overrun { samples: 3 }, 10.0 * ts);
        let skipped: Vec<u32> = (0..20)
            .filter(|&k| l.skips_update(f64::from(k) * ts, ts))
            .collect();
        assert_eq!(skipped, vec![10, 11, 12]);
    }

    #[test]
    fn encoder_freeze_holds_the_reading() {
        let l = one(FaultKind::EncoderFreeze { side: 0 }, 0.0);
        let mut rt = FaultRuntime::new();
        let m = |x: f64| Measurement {
            x_m: [x, x],
            v_mps: [1.0, 1.0],
            ..Measurement::default()
        };
        let a = rt.measurement(&l, 0.0, 1e-3, m(0.1));
        let b = rt.measurement(&l, 1e-3, 1e-3, m(0.2));
        assert_eq!(
            (a.x_m[0], b.x_m[0], b.x_m[1], b.v_mps[0]),
            (0.1, 0.1, 0.2, 0.0)
        );
    }

    #[test]
    fn bad_times_and_values_name_the_field() {
        let e = one(FaultKind::DriveLoss { side: 0 }, -1.0).validate(2.0, 2.14);
        assert_eq!(e.unwrap_err().field, "faults[0].time_s");
        let e = one(FaultKind::DriveLoss { side: 0 }, 3.0).validate(2.0, 2.14);
        assert!(e.unwrap_err().reason.contains("beyond"));
        let e = one(FaultKind::PayloadLoss { mass_kg: 5.0 }, 1.0).validate(2.0, 2.14);
        assert_eq!(e.unwrap_err().field, "faults[0].mass_kg");
    }
}
