//! The `[[fault]]` entries and the `[safety]` section of a scenario.
//!
//! ```toml
//! [safety]                  # wrap the controller in the skew supervisor (gantry_core::safety)
//! allowed_yaw_rad = 1e-3    # fault skew = allowed yaw · L_b; warning at half of it
//! trigger = "warning"       # stop on the warning limit (default) or only on the "fault" limit
//!
//! [[fault]]
//! kind = "drive-loss"       # drive-loss, force-limit, encoder-freeze, encoder-jump,
//! time_s = 2.0              # encoder-drop, payload-loss, collision, overrun
//! side = 2                  # motor 1 or 2
//! ```
//!
//! Errors name the entry and field (`fault[1].time_s`), so they are located in the file.

use gantry_core::safety::{SkewLimits, StopLimits, StopTrigger, SupervisorParams};
use gantry_sim::{Fault, FaultKind, FaultList};
use serde::Deserialize;

use super::{bad, FieldError};

/// One `[[fault]]` table.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultToml {
    /// What fails: `drive-loss`, `force-limit`, `encoder-freeze`, `encoder-jump`,
    /// `encoder-drop`, `payload-loss`, `collision`, `overrun`.
    pub kind: Option<String>,
    /// When it starts, s. Range: 0 ≤ t ≤ duration_s.
    pub time_s: Option<f64>,
    /// Motor 1 or 2 (drive, encoder and collision faults).
    pub side: Option<i64>,
    /// `force-limit`: fraction of the peak force left, [0, 1); `encoder-drop`: fraction of the
    /// counts lost, (0, 1].
    pub fraction: Option<f64>,
    /// `encoder-jump`: the jump, m.
    pub jump_m: Option<f64>,
    /// `payload-loss`: the mass that falls off, kg.
    pub mass_kg: Option<f64>,
    /// `collision`: the force on the carriage, N (positive along +x).
    pub force_n: Option<f64>,
    /// `collision`: how long it acts, s.
    pub duration_s: Option<f64>,
    /// `overrun`: how many samples the controller misses.
    pub samples: Option<i64>,
}

/// `[safety]`: the skew supervisor around the controller.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyToml {
    /// Off switch (default on when the section is present).
    pub enabled: Option<bool>,
    /// Allowed beam yaw, rad; sets all four limits (`SkewLimits::from_beam`). Default 1e-3.
    pub allowed_yaw_rad: Option<f64>,
    /// Warning limit on |x1 − x2|, m.
    pub warn_skew_m: Option<f64>,
    /// Fault limit on |x1 − x2|, m.
    pub fault_skew_m: Option<f64>,
    /// Warning limit on |ẋ1 − ẋ2|, m/s.
    pub warn_rate_mps: Option<f64>,
    /// Fault limit on |ẋ1 − ẋ2|, m/s.
    pub fault_rate_mps: Option<f64>,
    /// Hysteresis of the warning, fraction in [0, 1).
    pub hysteresis: Option<f64>,
    /// Deceleration of the controlled stop, m/s².
    pub stop_decel_mps2: Option<f64>,
    /// Jerk of the controlled stop, m/s³.
    pub stop_jerk_mps3: Option<f64>,
    /// `"warning"` (default) or `"fault"`: which limit starts the stop.
    pub trigger: Option<String>,
}

const KINDS: [&str; 8] = [
    "drive-loss",
    "force-limit",
    "encoder-freeze",
    "encoder-jump",
    "encoder-drop",
    "payload-loss",
    "collision",
    "overrun",
];

/// The fields each kind takes besides `kind` and `time_s`.
fn takes(kind: &str) -> &'static [&'static str] {
    match kind {
        "drive-loss" | "encoder-freeze" => &["side"],
        "force-limit" | "encoder-drop" => &["side", "fraction"],
        "encoder-jump" => &["side", "jump_m"],
        "payload-loss" => &["mass_kg"],
        "collision" => &["side", "force_n", "duration_s"],
        _ => &["samples"],
    }
}

/// Resolves the `[[fault]]` entries against the run (`duration_s`, s) and the end-effector
/// mass (`mh_kg`, kg).
pub fn resolve_faults(
    entries: &[FaultToml],
    duration_s: f64,
    mh_kg: f64,
) -> Result<FaultList, FieldError> {
    let mut list = FaultList::none();
    if entries.len() > gantry_sim::faults::MAX_FAULTS {
        return Err(FieldError {
            path: format!("fault[{}]", gantry_sim::faults::MAX_FAULTS),
            message: format!(
                "fault: {} entries, at most {} per run",
                entries.len(),
                gantry_sim::faults::MAX_FAULTS
            ),
        });
    }
    for (i, e) in entries.iter().enumerate() {
        let p = |f: &str| format!("fault[{i}].{f}");
        let kind = e.kind.as_deref().ok_or_else(|| FieldError {
            path: format!("fault[{i}]"),
            message: format!("fault[{i}] has no kind (one of: {})", KINDS.join(", ")),
        })?;
        if !KINDS.contains(&kind) {
            return Err(bad(
                p("kind"),
                format!("\"{kind}\""),
                format!("must be one of: {}", KINDS.join(", ")),
            ));
        }
        let given: [(&str, bool); 7] = [
            ("side", e.side.is_some()),
            ("fraction", e.fraction.is_some()),
            ("jump_m", e.jump_m.is_some()),
            ("mass_kg", e.mass_kg.is_some()),
            ("force_n", e.force_n.is_some()),
            ("duration_s", e.duration_s.is_some()),
            ("samples", e.samples.is_some()),
        ];
        let allowed = takes(kind);
        for (name, set) in given {
            if set && !allowed.contains(&name) {
                return Err(FieldError {
                    path: p(name),
                    message: format!(
                        "{} does not apply to fault kind \"{kind}\" (it takes: {})",
                        p(name),
                        allowed.join(", ")
                    ),
                });
            }
        }
        let need = |name: &str, v: Option<f64>| {
            v.ok_or_else(|| FieldError {
                path: format!("fault[{i}]"),
                message: format!("fault[{i}] (kind \"{kind}\") needs {name}"),
            })
        };
        let t_s = need("time_s", e.time_s)?;
        if !t_s.is_finite() {
            return Err(bad(p("time_s"), t_s, "must be finite"));
        }
        if t_s < 0.0 {
            return Err(bad(p("time_s"), t_s, "must be >= 0 s"));
        }
        if t_s > duration_s {
            return Err(bad(
                p("time_s"),
                t_s,
                format!("is beyond the end of the run (duration_s = {duration_s} s)"),
            ));
        }
        let side = || -> Result<usize, FieldError> {
            let s = e.side.ok_or_else(|| FieldError {
                path: format!("fault[{i}]"),
                message: format!("fault[{i}] (kind \"{kind}\") needs side (1 or 2)"),
            })?;
            match s {
                1 | 2 => Ok((s - 1) as usize),
                _ => Err(bad(p("side"), s, "must be 1 or 2 (the motor)")),
            }
        };
        let fk = match kind {
            "drive-loss" => FaultKind::DriveLoss { side: side()? },
            "encoder-freeze" => FaultKind::EncoderFreeze { side: side()? },
            "force-limit" => FaultKind::ForceLimit {
                side: side()?,
                fraction: need("fraction", e.fraction)?,
            },
            "encoder-drop" => FaultKind::EncoderDrop {
                side: side()?,
                fraction: need("fraction", e.fraction)?,
            },
            "encoder-jump" => FaultKind::EncoderJump {
                side: side()?,
                jump_m: need("jump_m", e.jump_m)?,
            },
            "payload-loss" => FaultKind::PayloadLoss {
                mass_kg: need("mass_kg", e.mass_kg)?,
            },
            "collision" => FaultKind::Collision {
                side: side()?,
                force_n: need("force_n", e.force_n)?,
                duration_s: need("duration_s", e.duration_s)?,
            },
            _ => {
                let n = e.samples.ok_or_else(|| FieldError {
                    path: format!("fault[{i}]"),
                    message: format!("fault[{i}] (kind \"overrun\") needs samples"),
                })?;
                if !(1..=10_000).contains(&n) {
                    return Err(bad(p("samples"), n, "must be in 1..=10000"));
                }
                FaultKind::Overrun { samples: n as u32 }
            }
        };
        let one = FaultList::from_slice(&[Fault { t_s, kind: fk }]).map_err(|e| FieldError {
            path: p("kind"),
            message: e.to_string(),
        })?;
        // The simulator's own checks, with the field renamed into this entry.
        one.validate(duration_s, mh_kg).map_err(|err| {
            let field = err.field.replacen("faults[0].", "", 1);
            bad(p(&field), err.value, err.reason)
        })?;
        list.push(Fault { t_s, kind: fk }).map_err(|e| FieldError {
            path: format!("fault[{i}]"),
            message: e.to_string(),
        })?;
    }
    Ok(list)
}

/// Resolves `[safety]`: `None` when absent or disabled. `lb_m` is the plant's motor distance.
pub fn resolve_safety(
    s: &Option<SafetyToml>,
    lb_m: f64,
    ts_s: f64,
) -> Result<Option<SupervisorParams>, FieldError> {
    let Some(s) = s else { return Ok(None) };
    if s.enabled == Some(false) {
        return Ok(None);
    }
    let yaw = s
        .allowed_yaw_rad
        .unwrap_or(gantry_core::safety::DEFAULT_ALLOWED_YAW_RAD);
    if !(yaw.is_finite() && yaw > 0.0 && yaw < 0.1) {
        return Err(bad(
            "safety.allowed_yaw_rad",
            yaw,
            "must be in (0, 0.1) rad",
        ));
    }
    let mut l = SkewLimits::from_beam(lb_m, yaw);
    macro_rules! set {
        ($($f:ident),*) => { $( if let Some(v) = s.$f { l.$f = v; } )* };
    }
    set!(
        warn_skew_m,
        fault_skew_m,
        warn_rate_mps,
        fault_rate_mps,
        hysteresis
    );
    let mut stop = StopLimits::default();
    if let Some(v) = s.stop_decel_mps2 {
        stop.decel_mps2 = v;
    }
    if let Some(v) = s.stop_jerk_mps3 {
        stop.jerk_mps3 = v;
    }
    let trigger = match s.trigger.as_deref() {
        None | Some("warning") => StopTrigger::Warning,
        Some("fault") => StopTrigger::Fault,
        Some(o) => {
            return Err(bad(
                "safety.trigger",
                format!("\"{o}\""),
                "must be \"warning\" or \"fault\"",
            ))
        }
    };
    let p = SupervisorParams {
        limits: l,
        stop,
        trigger,
        follow_error_m: 0.5 * l.warn_skew_m,
        ts_s,
    };
    p.validate().map_err(|e| {
        let field = match e.field {
            "decel_mps2" => "stop_decel_mps2",
            "jerk_mps3" => "stop_jerk_mps3",
            "follow_error_m" => "warn_skew_m",
            f => f,
        };
        bad(format!("safety.{field}"), e.value, e.reason)
    })?;
    Ok(Some(p))
}

/// A boxed controller as a sized [`gantry_core::control::Controller`], so the supervisor can
/// wrap whatever [`crate::run::build_controller`] builds.
pub struct Boxed(pub Box<dyn gantry_core::control::Controller + Send>);

impl gantry_core::control::Controller for Boxed {
    fn update(
        &mut self,
        t_s: f64,
        m: &gantry_core::control::Measurement,
        r: &gantry_core::trajectory::RefSample,
    ) -> gantry_core::control::Command {
        self.0.update(t_s, m, r)
    }
    fn reset(&mut self) {
        self.0.reset()
    }
    fn signals(&self) -> gantry_core::control::Signals {
        self.0.signals()
    }
    fn name(&self) -> &'static str {
        self.0.name()
    }
}
