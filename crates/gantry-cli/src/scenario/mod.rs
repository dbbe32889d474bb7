//! Scenario files: loading, validation with located errors, and the mapping onto the
//! simulator's [`SimConfig`] and the controllers' parameter structs.
//!
//! A scenario is TOML ([`schema`]); every field has a default, so the smallest scenario is
//! empty (ARSCR on the paper's S1 for 20 s). `gantry example` prints the reference with every
//! field, its unit and default. Errors name the file, line and column of the offending value (or
//! of its table when the value came from a default), the field and the value, and suggest the
//! closest key for a misspelling.

pub mod estimation;
pub mod faults;
pub mod plausible;
pub mod schema;
pub mod truth;

use std::fmt::Display;
use std::path::{Path, PathBuf};

use gantry_core::control::{ArscrParams, CccGains, GuardParams, LqgParams, PdGains};
use gantry_core::params::{ForceLimits, PlantParams};
use gantry_core::trajectory::{PointToPoint, RampedSine, Trajectory};
use gantry_sim::{
    ConfigError, Disturbance, EndEffectorMotion, ForceProfile, ForceTable, InitialConditions,
    OpenLoop, SanityLimits, SensorConfig, SimConfig, VelocityFilter,
};

use crate::diag::Diagnostic;
use crate::locate::{keys_at, locate};
use crate::suggest::hint_for;
use schema::*;
pub use schema::{ControllerKind, GainPreset, PlantPreset};

/// Longest run a scenario may ask for, s.
pub const MAX_DURATION_S: f64 = 3600.0;

/// The controller of a scenario with its final parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerSpec {
    /// Independent PD per motor.
    Pd(PdGains),
    /// Cross-coupled control.
    Ccc(CccGains),
    /// Master-slave PD (index 0 master, 1 slave).
    MasterSlave(PdGains),
    /// RSCR (`adaptation = false`).
    Rscr(ArscrParams),
    /// ARSCR.
    Arscr(ArscrParams),
    /// Open-loop forces.
    OpenLoop(OpenLoop),
    /// LQG with feedforward (not from the paper).
    Lqg(LqgParams),
}

impl ControllerSpec {
    /// The controller's kind.
    pub fn kind(&self) -> ControllerKind {
        match self {
            Self::Pd(_) => ControllerKind::Pd,
            Self::Ccc(_) => ControllerKind::Ccc,
            Self::MasterSlave(_) => ControllerKind::MasterSlave,
            Self::Rscr(_) => ControllerKind::Rscr,
            Self::Arscr(_) => ControllerKind::Arscr,
            Self::OpenLoop(_) => ControllerKind::OpenLoop,
            Self::Lqg(_) => ControllerKind::Lqg,
        }
    }

    /// Every gain and parameter as `(name with unit, value)` rows, for the report.
    pub fn gain_rows(&self) -> Vec<(String, String)> {
        let a2 = |v: [f64; 2]| format!("({}, {})", v[0], v[1]);
        let a9 = |v: [f64; 9]| {
            let s: Vec<String> = v.iter().map(|x| x.to_string()).collect();
            format!("({})", s.join(", "))
        };
        match self {
            Self::Lqg(p) => estimation::lqg_rows(p),
            Self::Pd(g) | Self::MasterSlave(g) => vec![
                ("kP (N/m)".into(), a2(g.kp_n_per_m)),
                ("kD (N·s/m)".into(), a2(g.kd_n_s_per_m)),
            ],
            Self::Ccc(g) => vec![
                ("K_P (N/m)".into(), a2(g.kp_n_per_m)),
                ("K_I (N/(m·s))".into(), a2(g.ki_n_per_m_s)),
                ("K_D (N·s/m)".into(), a2(g.kd_n_s_per_m)),
                ("β (–)".into(), g.beta.to_string()),
            ],
            Self::Rscr(p) | Self::Arscr(p) => {
                let mut rows = vec![
                    ("K1 (1/s)".into(), a2(p.k1_per_s)),
                    ("K2 (N·s/m, N·m·s/rad)".into(), a2(p.k2)),
                ];
                if p.adaptation {
                    rows.push(("Γ (diag)".into(), a9(p.gamma)));
                }
                rows.extend([
                    ("ξmin".into(), a9(p.xi_min)),
                    ("ξmax".into(), a9(p.xi_max)),
                    ("ξ0".into(), a9(p.xi0)),
                    ("ε (W)".into(), p.epsilon_w.to_string()),
                    ("δ_d (N, N·m)".into(), a2(p.delta_d)),
                    ("κ loop-gain cap (–)".into(), p.loop_gain_cap.to_string()),
                    ("sign width (m/s)".into(), p.sign_width_mps.to_string()),
                    ("L_b assumed (m)".into(), p.lb_m.to_string()),
                ]);
                if p.adaptation {
                    rows.push((
                        "freeze adaptation when saturated".into(),
                        p.freeze_adaptation_when_saturated.to_string(),
                    ));
                }
                rows
            }
            Self::OpenLoop(o) => match o {
                OpenLoop::Profiles(p) => vec![
                    (
                        "motor 1 force".into(),
                        crate::describe::force_profile(&p[0]),
                    ),
                    (
                        "motor 2 force".into(),
                        crate::describe::force_profile(&p[1]),
                    ),
                ],
                OpenLoop::Table(t) => vec![("force table rows".into(), t.len().to_string())],
            },
        }
    }
}

/// The measurement-guard thresholds as `(name with unit, value)` rows, for the report.
pub fn guard_rows(g: &GuardParams) -> Vec<(String, String)> {
    vec![
        (
            "guard: max |x_i|, |h| (m)".into(),
            g.max_abs_position_m.to_string(),
        ),
        (
            "guard: max skew |x1 − x2| (m)".into(),
            g.max_skew_m.to_string(),
        ),
        (
            "guard: max |ẋ_i|, |ḣ| (m/s)".into(),
            g.max_speed_mps.to_string(),
        ),
        (
            "guard: max acceleration (m/s²)".into(),
            g.max_accel_mps2.to_string(),
        ),
        (
            "guard: jump tolerance (m)".into(),
            g.jump_tolerance_m.to_string(),
        ),
        ("guard: hold samples (–)".into(), g.hold_samples.to_string()),
    ]
}

/// Which outputs to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OutputOptions {
    /// The per-sample CSV log.
    pub csv: bool,
    /// Keep every N-th sample in the CSV log (≥ 1).
    pub csv_every: u32,
    /// Figures as SVG and PNG.
    pub figures: bool,
    /// The HTML report.
    pub report: bool,
}

/// A validated scenario, ready to run.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Name (for titles and output folders).
    pub name: String,
    /// Free text.
    pub description: String,
    /// The file as named by the user (or `built-in:…`).
    pub file: String,
    /// The file's text.
    pub source: String,
    /// The simulator configuration.
    pub sim: SimConfig,
    /// The controller and its parameters.
    pub controller: ControllerSpec,
    /// Thresholds of the controller's measurement guard (`[controller.guard]` over
    /// `GuardParams::default()`); `None` for open loop, which has no guard.
    pub guard: Option<GuardParams>,
    /// The estimator in front of the controller (`[estimator]`), if any.
    pub estimator: Option<estimation::EstimatorSpec>,
    /// Short name of the reference, e.g. `"S1"`.
    pub reference_label: String,
    /// Steady-state window of the metrics, s.
    pub steady_window_s: (f64, f64),
    /// Outputs to write.
    pub output: OutputOptions,
    /// Remarks for the user (ignored tables, overrides), printed as notes.
    pub notes: Vec<String>,
    /// The skew supervisor around the controller (`[safety]`), if on.
    pub safety: Option<gantry_core::safety::SupervisorParams>,
    /// Homing settings (`[homing]`), if given.
    pub homing: Option<crate::homing::HomingParams>,
}

impl Scenario {
    /// Every controller setting as `(name with unit, value)` rows, for the report: the gains
    /// ([`ControllerSpec::gain_rows`]) followed by the measurement-guard thresholds.
    pub fn controller_rows(&self) -> Vec<(String, String)> {
        let mut rows = self.controller.gain_rows();
        if let Some(g) = &self.guard {
            rows.extend(guard_rows(g));
        }
        if let Some(e) = &self.estimator {
            rows.extend(estimation::estimator_rows(e));
        }
        rows
    }
}

/// Command-line overrides applied while resolving.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Replaces `duration_s`, s.
    pub duration_s: Option<f64>,
}

/// A field that failed validation: its dotted path and the full message (with the value).
#[derive(Clone, Debug, PartialEq)]
pub struct FieldError {
    /// Dotted path, e.g. `controller.arscr.xi_min[2]`.
    pub path: String,
    /// The message, e.g. `controller.arscr.xi_min[2] = 6: must be <= xi_max[2] = 5`.
    pub message: String,
}

fn bad(path: impl Into<String>, value: impl Display, reason: impl Display) -> FieldError {
    let path = path.into();
    // Numbers as people write them: `1e300`, not three hundred digits.
    let mut value = value.to_string();
    if value.len() > 12 {
        if let Ok(x) = value.parse::<f64>() {
            value = format!("{x:e}");
        }
    }
    FieldError {
        message: format!("{path} = {value}: {reason}"),
        path,
    }
}

fn from_param(prefix: &str, e: gantry_core::ParamError) -> FieldError {
    bad(format!("{prefix}.{}", e.field), e.value, e.reason)
}

/// Maps a simulator config path (`limits.peak_n[0]`) to the scenario's (`actuators.peak_force_n[0]`).
fn sim_path_to_scenario(field: &str) -> String {
    let pairs = [
        ("limits.peak_n", "actuators.peak_force_n"),
        ("limits.continuous_n", "actuators.continuous_force_n"),
        ("sensors.velocity.cutoff_hz", "sensors.velocity_cutoff_hz"),
        ("disturbance[0]", "disturbance.motor1"),
        ("disturbance[1]", "disturbance.motor2"),
        ("open_loop[0]", "controller.open_loop.motor1"),
        ("open_loop[1]", "controller.open_loop.motor2"),
        ("ts_s", "sim.ts_s"),
        ("substeps", "sim.substeps"),
    ];
    for (from, to) in pairs {
        if let Some(rest) = field.strip_prefix(from) {
            return format!("{to}{rest}");
        }
    }
    field.to_string()
}

fn from_config(e: ConfigError) -> FieldError {
    bad(sim_path_to_scenario(&e.field), e.value, e.reason)
}

fn finite(path: &str, v: f64) -> Result<f64, FieldError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad(path, v, "must be finite"))
    }
}

fn non_negative(path: &str, v: f64) -> Result<f64, FieldError> {
    finite(path, v)?;
    if v < 0.0 {
        Err(bad(path, v, "must be >= 0"))
    } else {
        Ok(v)
    }
}

/// Checks that the table at `path` only holds `kind` and the keys of its kind.
fn check_kind_keys(
    src: &str,
    path: &str,
    what: &str,
    kind: &str,
    allowed: &[&str],
) -> Result<(), FieldError> {
    for (key, _) in keys_at(src, path) {
        if key != "kind" && !allowed.contains(&key.as_str()) {
            let takes = if allowed.is_empty() {
                "it takes no other fields".to_string()
            } else {
                format!("it takes: {}", allowed.join(", "))
            };
            return Err(FieldError {
                path: format!("{path}.{key}"),
                message: format!("{path}.{key} does not apply to {what} kind \"{kind}\" ({takes})"),
            });
        }
    }
    Ok(())
}

/// Loads and validates a scenario file.
pub fn load(path: &Path, ov: Overrides) -> Result<Scenario, Box<Diagnostic>> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| {
        Box::new(Diagnostic::file_level(
            &file,
            format!("cannot read scenario file: {e}"),
        ))
    })?;
    let src = String::from_utf8(bytes).map_err(|e| {
        Box::new(Diagnostic::file_level(
            &file,
            format!("scenario file is not valid UTF-8: {e}"),
        ))
    })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scenario".into());
    load_str(&file, &stem, &src, &base, ov)
}

/// Loads and validates scenario text; `file` names it in messages, `default_name` is used when
/// it has no `name`, relative paths in it are resolved against `base_dir`.
pub fn load_str(
    file: &str,
    default_name: &str,
    src: &str,
    base_dir: &Path,
    ov: Overrides,
) -> Result<Scenario, Box<Diagnostic>> {
    let parsed: ScenarioFile = toml::from_str(src).map_err(|e| {
        let message = e.message().trim().to_string();
        // Name the field for type and value errors (unknown keys name themselves).
        let field = e
            .span()
            .filter(|_| message.starts_with("invalid"))
            .and_then(|s| crate::locate::path_at(src, s.start));
        Box::new(Diagnostic {
            file: file.to_string(),
            span: e.span(),
            field,
            help: hint_for(&message),
            message,
            source: src.to_string(),
        })
    })?;
    resolve(&parsed, src, default_name, base_dir, ov)
        .map(|(mut sc, _)| {
            sc.file = file.to_string();
            sc.source = src.to_string();
            sc
        })
        .map_err(|fe| {
            let located = locate(src, &fe.path);
            let mut message = fe.message;
            let span = match located {
                Some(l) if l.exact => Some(l.span),
                Some(l) => {
                    message.push_str(" (the value is a default; the table is shown)");
                    Some(l.span)
                }
                None => {
                    message.push_str(" (the value is a default, not written in the file)");
                    None
                }
            };
            Box::new(Diagnostic {
                file: file.to_string(),
                span,
                field: Some(fe.path),
                message,
                help: None,
                source: src.to_string(),
            })
        })
}

fn resolve_plant(p: &PlantToml) -> Result<PlantParams, FieldError> {
    let mut plant = match p.preset.unwrap_or_default() {
        PlantPreset::Paper => PlantParams::paper(),
        PlantPreset::PaperTrueBench => PlantParams::paper_true_bench(),
    };
    macro_rules! set {
        ($($f:ident),*) => { $( if let Some(v) = p.$f { plant.$f = v; } )* };
    }
    set!(
        m1_kg,
        m2_kg,
        mb_kg,
        mh_kg,
        viscous_n_s_per_m,
        coulomb_n,
        kr_nm_per_rad,
        kl_n_per_m,
        lb_m,
        friction_width_mps
    );
    plant.validate().map_err(|e| from_param("plant", e))?;
    plausible::plant(&plant)?;
    Ok(plant)
}

const SINE_KEYS: [&str; 5] = [
    "amplitude_m",
    "frequency_hz",
    "phase_rad",
    "ramp_s",
    "offset_m",
];
const P2P_KEYS: [&str; 6] = [
    "start_m",
    "distance_m",
    "start_time_s",
    "v_max_mps",
    "a_max_mps2",
    "j_max_mps3",
];

/// The trajectory fields shared by `[reference]` and `[end_effector]`.
struct TrajFields {
    amplitude_m: Option<f64>,
    frequency_hz: Option<f64>,
    phase_rad: Option<f64>,
    ramp_s: Option<f64>,
    offset_m: Option<f64>,
    position_m: Option<f64>,
    start_m: Option<f64>,
    distance_m: Option<f64>,
    start_time_s: Option<f64>,
    v_max_mps: Option<f64>,
    a_max_mps2: Option<f64>,
    j_max_mps3: Option<f64>,
}

fn sine(path: &str, t: &TrajFields, default_amp: f64) -> Result<Trajectory, FieldError> {
    let amplitude_m = finite(
        &format!("{path}.amplitude_m"),
        t.amplitude_m.unwrap_or(default_amp),
    )?;
    let frequency_hz = non_negative(
        &format!("{path}.frequency_hz"),
        t.frequency_hz.unwrap_or(1.0),
    )?;
    let phase_rad = finite(&format!("{path}.phase_rad"), t.phase_rad.unwrap_or(0.0))?;
    let ramp_s = non_negative(&format!("{path}.ramp_s"), t.ramp_s.unwrap_or(1.0))?;
    let offset_m = finite(&format!("{path}.offset_m"), t.offset_m.unwrap_or(0.0))?;
    Ok(Trajectory::Sine(RampedSine {
        amplitude_m,
        frequency_hz,
        phase_rad,
        ramp_s,
        offset_m,
    }))
}

fn p2p(path: &str, t: &TrajFields, default_start: f64) -> Result<Trajectory, FieldError> {
    let p = PointToPoint::new(
        t.start_m.unwrap_or(default_start),
        t.distance_m.unwrap_or(0.2),
        t.start_time_s.unwrap_or(0.5),
        t.v_max_mps.unwrap_or(0.5),
        t.a_max_mps2.unwrap_or(5.0),
        t.j_max_mps3.unwrap_or(100.0),
    )
    .map_err(|e| from_param(path, e))?;
    Ok(Trajectory::PointToPoint(p))
}

fn resolve_reference(src: &str, r: &TrajectoryToml) -> Result<(Trajectory, String), FieldError> {
    let kind = r.kind.unwrap_or(TrajectoryKind::S1);
    let t = TrajFields {
        amplitude_m: r.amplitude_m,
        frequency_hz: r.frequency_hz,
        phase_rad: r.phase_rad,
        ramp_s: r.ramp_s,
        offset_m: r.offset_m,
        position_m: r.position_m,
        start_m: r.start_m,
        distance_m: r.distance_m,
        start_time_s: r.start_time_s,
        v_max_mps: r.v_max_mps,
        a_max_mps2: r.a_max_mps2,
        j_max_mps3: r.j_max_mps3,
    };
    let (name, keys): (&str, &[&str]) = match kind {
        TrajectoryKind::S1 => ("s1", &[]),
        TrajectoryKind::S2 => ("s2", &[]),
        TrajectoryKind::Sine => ("sine", &SINE_KEYS),
        TrajectoryKind::Constant => ("constant", &["position_m"]),
        TrajectoryKind::PointToPoint => ("point_to_point", &P2P_KEYS),
    };
    check_kind_keys(src, "reference", "reference", name, keys)?;
    Ok(match kind {
        TrajectoryKind::S1 => (Trajectory::S1, "S1".into()),
        TrajectoryKind::S2 => (Trajectory::S2, "S2".into()),
        TrajectoryKind::Sine => {
            let tr = sine("reference", &t, 0.1)?;
            let label = match tr {
                Trajectory::Sine(s) => format!("sine {} m, {} Hz", s.amplitude_m, s.frequency_hz),
                _ => "sine".to_string(),
            };
            (tr, label)
        }
        TrajectoryKind::Constant => {
            let p = finite("reference.position_m", t.position_m.unwrap_or(0.0))?;
            (
                Trajectory::Constant { position_m: p },
                format!("constant {p} m"),
            )
        }
        TrajectoryKind::PointToPoint => {
            let tr = p2p("reference", &t, 0.0)?;
            (
                tr,
                format!("point-to-point {} m", t.distance_m.unwrap_or(0.2)),
            )
        }
    })
}

const STEP_KEYS: [&str; 3] = ["t_s", "before_n", "after_n"];
const FSINE_KEYS: [&str; 4] = ["amplitude_n", "frequency_hz", "phase_rad", "offset_n"];
const CHIRP_KEYS: [&str; 5] = ["amplitude_n", "f0_hz", "f1_hz", "start_s", "duration_s"];
const RANDOM_KEYS: [&str; 3] = ["std_n", "bandwidth_hz", "seed"];

/// Resolves a force profile table at `path`; `allow_random` for disturbances.
fn resolve_profile(
    src: &str,
    path: &str,
    p: &ProfileToml,
    allow_random: bool,
    duration_s: f64,
) -> Result<Disturbance, FieldError> {
    let Some(kind) = p.kind else {
        let kinds = if allow_random {
            "none, constant, step, sine, chirp, random"
        } else {
            "none, constant, step, sine, chirp"
        };
        return Err(FieldError {
            path: path.to_string(),
            message: format!("{path}.kind is missing (one of: {kinds})"),
        });
    };
    let (name, keys): (&str, &[&str]) = match kind {
        ProfileKind::None => ("none", &[]),
        ProfileKind::Constant => ("constant", &["force_n"]),
        ProfileKind::Step => ("step", &STEP_KEYS),
        ProfileKind::Sine => ("sine", &FSINE_KEYS),
        ProfileKind::Chirp => ("chirp", &CHIRP_KEYS),
        ProfileKind::Random => ("random", &RANDOM_KEYS),
    };
    if kind == ProfileKind::Random && !allow_random {
        return Err(FieldError {
            path: format!("{path}.kind"),
            message: format!(
                "{path}.kind = \"random\": random forces are only available as disturbances"
            ),
        });
    }
    check_kind_keys(src, path, "force profile", name, keys)?;
    let fp = match kind {
        ProfileKind::None => ForceProfile::Zero,
        ProfileKind::Constant => ForceProfile::Constant {
            force_n: p.force_n.unwrap_or(50.0),
        },
        ProfileKind::Step => ForceProfile::Step {
            t_s: p.t_s.unwrap_or(1.0),
            before_n: p.before_n.unwrap_or(0.0),
            after_n: p.after_n.unwrap_or(50.0),
        },
        ProfileKind::Sine => ForceProfile::Sine {
            amplitude_n: p.amplitude_n.unwrap_or(50.0),
            frequency_hz: p.frequency_hz.unwrap_or(1.0),
            phase_rad: p.phase_rad.unwrap_or(0.0),
            offset_n: p.offset_n.unwrap_or(0.0),
        },
        ProfileKind::Chirp => ForceProfile::Chirp {
            amplitude_n: p.amplitude_n.unwrap_or(100.0),
            f0_hz: p.f0_hz.unwrap_or(0.5),
            f1_hz: p.f1_hz.unwrap_or(20.0),
            start_s: p.start_s.unwrap_or(0.0),
            duration_s: p.duration_s.unwrap_or(duration_s),
        },
        ProfileKind::Random => {
            let d = Disturbance::Random {
                std_n: p.std_n.unwrap_or(10.0),
                bandwidth_hz: p.bandwidth_hz.unwrap_or(50.0),
                seed: p.seed.unwrap_or(0),
            };
            d.validate(path)
                .map_err(|e| bad(e.field, e.value, e.reason))?;
            return Ok(d);
        }
    };
    fp.validate(path)
        .map_err(|e| bad(e.field, e.value, e.reason))?;
    Ok(Disturbance::Profile(fp))
}

fn as_force_profile(d: Disturbance) -> ForceProfile {
    match d {
        Disturbance::Profile(p) => p,
        _ => ForceProfile::Zero,
    }
}

fn resolve_end_effector(
    src: &str,
    e: &EndEffectorToml,
    duration_s: f64,
) -> Result<EndEffectorMotion, FieldError> {
    let kind = e.kind.unwrap_or(EndEffectorKind::Constant);
    let t = TrajFields {
        amplitude_m: e.amplitude_m,
        frequency_hz: e.frequency_hz,
        phase_rad: e.phase_rad,
        ramp_s: e.ramp_s,
        offset_m: e.offset_m,
        position_m: e.position_m,
        start_m: e.start_m,
        distance_m: e.distance_m,
        start_time_s: e.start_time_s,
        v_max_mps: e.v_max_mps,
        a_max_mps2: e.a_max_mps2,
        j_max_mps3: e.j_max_mps3,
    };
    let (name, keys): (&str, &[&str]) = match kind {
        EndEffectorKind::Constant => ("constant", &["position_m"]),
        EndEffectorKind::Sine => ("sine", &SINE_KEYS),
        EndEffectorKind::PointToPoint => ("point_to_point", &P2P_KEYS),
        EndEffectorKind::Force => ("force", &["force"]),
    };
    check_kind_keys(src, "end_effector", "end-effector", name, keys)?;
    Ok(match kind {
        EndEffectorKind::Constant => EndEffectorMotion::Prescribed(Trajectory::Constant {
            position_m: finite(
                "end_effector.position_m",
                t.position_m.unwrap_or(gantry_sim::DEFAULT_H_M),
            )?,
        }),
        EndEffectorKind::Sine => {
            let mut tf = t;
            if tf.offset_m.is_none() {
                tf.offset_m = Some(0.0);
            }
            EndEffectorMotion::Prescribed(sine("end_effector", &tf, 0.2)?)
        }
        EndEffectorKind::PointToPoint => {
            EndEffectorMotion::Prescribed(p2p("end_effector", &t, gantry_sim::DEFAULT_H_M)?)
        }
        EndEffectorKind::Force => {
            let p = e.force.clone().unwrap_or(ProfileToml {
                kind: Some(ProfileKind::None),
                ..ProfileToml::default()
            });
            let d = resolve_profile(src, "end_effector.force", &p, false, duration_s)?;
            EndEffectorMotion::Force(as_force_profile(d))
        }
    })
}

/// Resolves `[controller.guard]` for the selected `kind`: `None` for open loop (a note says a
/// guard table is unused, as for the gain tables of other kinds), else the defaults overridden
/// by the table and validated.
fn resolve_guard(
    c: &ControllerToml,
    kind: ControllerKind,
    notes: &mut Vec<String>,
) -> Result<Option<GuardParams>, FieldError> {
    if kind == ControllerKind::OpenLoop {
        if c.guard.is_some() {
            notes.push(format!(
                "[controller.guard] is not used: controller.kind = \"{}\" has no measurement \
                 guard",
                kind.key()
            ));
        }
        return Ok(None);
    }
    let mut g = GuardParams::default();
    if let Some(t) = &c.guard {
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = t.$f { g.$f = v; } )* };
        }
        set!(
            max_abs_position_m,
            max_skew_m,
            max_speed_mps,
            max_accel_mps2,
            jump_tolerance_m,
            hold_samples
        );
    }
    g.validate()
        .map_err(|e| from_param("controller.guard", e))?;
    Ok(Some(g))
}

fn resolve_controller(
    src: &str,
    c: &ControllerToml,
    plant: &PlantParams,
    ts_s: f64,
    base_dir: &Path,
    duration_s: f64,
    notes: &mut Vec<String>,
) -> Result<ControllerSpec, FieldError> {
    let kind = c.kind.unwrap_or_default();
    let preset = c.preset.unwrap_or_default();
    for other in ControllerKind::ALL {
        let present = match other {
            ControllerKind::Pd => c.pd.is_some(),
            ControllerKind::Ccc => c.ccc.is_some(),
            ControllerKind::MasterSlave => c.master_slave.is_some(),
            ControllerKind::Rscr => c.rscr.is_some(),
            ControllerKind::Arscr => c.arscr.is_some(),
            ControllerKind::OpenLoop => c.open_loop.is_some(),
            ControllerKind::Lqg => c.lqg.is_some(),
        };
        if present && other != kind {
            notes.push(format!(
                "[controller.{}] is not used: controller.kind = \"{}\"",
                other.key(),
                kind.key()
            ));
        }
    }
    let pd_gains = |t: &Option<PdToml>, path: &str| -> Result<PdGains, FieldError> {
        let mut g = match preset {
            GainPreset::Bench => PdGains::paper(),
            GainPreset::PaperAsPrinted => PdGains::paper_as_printed_si(),
        };
        if let Some(t) = t {
            if let Some(v) = t.kp_n_per_m {
                g.kp_n_per_m = v;
            }
            if let Some(v) = t.kd_n_s_per_m {
                g.kd_n_s_per_m = v;
            }
        }
        g.validate().map_err(|e| from_param(path, e))?;
        Ok(g)
    };
    let arscr_base = || {
        let mut p = match preset {
            GainPreset::Bench => ArscrParams::bench(),
            GainPreset::PaperAsPrinted => ArscrParams::paper_as_printed(),
        };
        p.ts_s = ts_s;
        p.lb_m = plant.lb_m;
        p
    };
    let check_bounds = |path: &str,
                        xi_min: [f64; 9],
                        xi_max: [f64; 9],
                        xi0: [f64; 9],
                        min_set: bool|
     -> Result<(), FieldError> {
        let names = gantry_core::params::XI_NAMES;
        for j in 0..9 {
            if xi_min[j].is_finite() && xi_max[j].is_finite() && xi_min[j] > xi_max[j] {
                let (field, other) = if min_set {
                    ("xi_min", format!("xi_max[{j}] = {}", xi_max[j]))
                } else {
                    ("xi_max", format!("xi_min[{j}] = {}", xi_min[j]))
                };
                let v = if min_set { xi_min[j] } else { xi_max[j] };
                return Err(bad(
                    format!("{path}.{field}[{j}]"),
                    v,
                    format!(
                        "ξmin must not exceed ξmax for {} (the other bound is {other})",
                        names[j]
                    ),
                ));
            }
            if xi0[j].is_finite() && (xi0[j] < xi_min[j] || xi0[j] > xi_max[j]) {
                return Err(bad(
                    format!("{path}.xi0[{j}]"),
                    xi0[j],
                    format!(
                        "the initial estimate of {} must lie within [ξmin, ξmax] = [{}, {}]",
                        names[j], xi_min[j], xi_max[j]
                    ),
                ));
            }
        }
        Ok(())
    };
    Ok(match kind {
        ControllerKind::Lqg => {
            ControllerSpec::Lqg(estimation::resolve_lqg(&c.lqg, plant, ts_s, None)?)
        }
        ControllerKind::Pd => ControllerSpec::Pd(pd_gains(&c.pd, "controller.pd")?),
        ControllerKind::MasterSlave => {
            ControllerSpec::MasterSlave(pd_gains(&c.master_slave, "controller.master_slave")?)
        }
        ControllerKind::Ccc => {
            let mut g = match preset {
                GainPreset::Bench => CccGains::paper(),
                GainPreset::PaperAsPrinted => CccGains::paper_as_printed(),
            };
            g.ts_s = ts_s;
            if let Some(t) = &c.ccc {
                if let Some(v) = t.kp_n_per_m {
                    g.kp_n_per_m = v;
                }
                if let Some(v) = t.ki_n_per_m_s {
                    g.ki_n_per_m_s = v;
                }
                if let Some(v) = t.kd_n_s_per_m {
                    g.kd_n_s_per_m = v;
                }
                if let Some(v) = t.beta {
                    g.beta = v;
                }
            }
            g.validate().map_err(|e| from_param("controller.ccc", e))?;
            ControllerSpec::Ccc(g)
        }
        ControllerKind::Rscr => {
            let mut p = arscr_base().rscr();
            let mut min_set = false;
            if let Some(t) = &c.rscr {
                macro_rules! set {
                    ($($f:ident),*) => { $( if let Some(v) = t.$f { p.$f = v; } )* };
                }
                set!(
                    k1_per_s,
                    k2,
                    xi_min,
                    xi_max,
                    xi0,
                    epsilon_w,
                    delta_d,
                    loop_gain_cap,
                    sign_width_mps,
                    lb_m
                );
                min_set = t.xi_min.is_some();
            }
            check_bounds("controller.rscr", p.xi_min, p.xi_max, p.xi0, min_set)?;
            p.validate().map_err(|e| from_param("controller.rscr", e))?;
            ControllerSpec::Rscr(p)
        }
        ControllerKind::Arscr => {
            let mut p = arscr_base();
            let mut min_set = false;
            if let Some(t) = &c.arscr {
                macro_rules! set {
                    ($($f:ident),*) => { $( if let Some(v) = t.$f { p.$f = v; } )* };
                }
                set!(
                    k1_per_s,
                    k2,
                    gamma,
                    xi_min,
                    xi_max,
                    xi0,
                    epsilon_w,
                    delta_d,
                    loop_gain_cap,
                    sign_width_mps,
                    lb_m,
                    freeze_adaptation_when_saturated
                );
                min_set = t.xi_min.is_some();
            }
            check_bounds("controller.arscr", p.xi_min, p.xi_max, p.xi0, min_set)?;
            p.validate()
                .map_err(|e| from_param("controller.arscr", e))?;
            ControllerSpec::Arscr(p)
        }
        ControllerKind::OpenLoop => {
            let o = c.open_loop.clone().unwrap_or_default();
            if let Some(rel) = &o.table_csv {
                if o.motor1.is_some() || o.motor2.is_some() {
                    return Err(FieldError {
                        path: "controller.open_loop.table_csv".into(),
                        message: "controller.open_loop: give either table_csv or motor1/motor2 \
                                  profiles, not both"
                            .into(),
                    });
                }
                let p: PathBuf = base_dir.join(rel);
                let table = ForceTable::from_csv_path(&p).map_err(|e| {
                    bad(
                        "controller.open_loop.table_csv",
                        format!("\"{rel}\""),
                        format!("cannot use the force table: {e}"),
                    )
                })?;
                ControllerSpec::OpenLoop(OpenLoop::Table(table))
            } else {
                let mut prof = [ForceProfile::Zero; 2];
                for (i, m) in [&o.motor1, &o.motor2].into_iter().enumerate() {
                    if let Some(m) = m {
                        let path = format!("controller.open_loop.motor{}", i + 1);
                        prof[i] =
                            as_force_profile(resolve_profile(src, &path, m, false, duration_s)?);
                    }
                }
                ControllerSpec::OpenLoop(OpenLoop::Profiles(prof))
            }
        }
    })
}

/// Longest scenario name, bytes: it becomes a folder name (`out/<name>`), and file systems
/// allow 255 bytes with room for gantry's suffixes.
pub const MAX_NAME_BYTES: usize = 200;

/// A scenario name must be usable as a folder name on every common file system.
fn check_name(name: &str) -> Result<(), FieldError> {
    let shown = format!("{name:?}");
    let shown = if shown.len() > 60 {
        format!("{}…\"", shown.chars().take(50).collect::<String>())
    } else {
        shown
    };
    if name == "." || name == ".." {
        return Err(bad("name", shown, "is not a folder name"));
    }
    if name.contains(['/', '\\']) {
        return Err(bad("name", shown, "must not contain a path separator"));
    }
    if name.chars().any(char::is_control) {
        return Err(bad(
            "name",
            shown,
            "must not contain control characters (NUL, newline, tab, …)",
        ));
    }
    if name.len() > MAX_NAME_BYTES {
        return Err(bad(
            "name",
            shown,
            format!(
                "is {} bytes long; at most {MAX_NAME_BYTES} (it becomes a folder name)",
                name.len()
            ),
        ));
    }
    if name.trim() != name {
        return Err(bad("name", shown, "must not start or end with white space"));
    }
    Ok(())
}

/// Validates a parsed scenario and builds the simulator and controller configuration.
/// Returns the scenario and the resolved duration.
pub fn resolve(
    f: &ScenarioFile,
    src: &str,
    default_name: &str,
    base_dir: &Path,
    ov: Overrides,
) -> Result<(Scenario, f64), FieldError> {
    let mut notes = Vec::new();
    let file_duration = finite("duration_s", f.duration_s.unwrap_or(20.0))?;
    let duration_s = match ov.duration_s {
        Some(d) => {
            if !(d.is_finite() && d > 0.0 && d <= MAX_DURATION_S) {
                return Err(FieldError {
                    path: "--duration".into(),
                    message: format!("--duration {d}: must be in (0, {MAX_DURATION_S}] s"),
                });
            }
            d
        }
        None => file_duration,
    };
    if !(file_duration > 0.0 && file_duration <= MAX_DURATION_S) {
        return Err(bad(
            "duration_s",
            file_duration,
            format!("must be in (0, {MAX_DURATION_S}] s"),
        ));
    }

    let plant = resolve_plant(&f.plant)?;
    let ts_s = finite("sim.ts_s", f.sim.ts_s.unwrap_or(gantry_sim::DEFAULT_TS_S))?;
    if ts_s <= 0.0 {
        return Err(bad("sim.ts_s", ts_s, "must be > 0"));
    }
    plausible::within(
        "sim.ts_s",
        ts_s,
        plausible::TS_RANGE_S.0,
        plausible::TS_RANGE_S.1,
        "s",
    )?;
    let samples = (duration_s / ts_s).round();
    if samples > gantry_sim::config::MAX_SAMPLES as f64 {
        // Blame what the user wrote: the period if given, else the duration (or --duration).
        let (path, v) = if f.sim.ts_s.is_some() {
            ("sim.ts_s".to_string(), ts_s)
        } else if ov.duration_s.is_some() {
            ("--duration".to_string(), duration_s)
        } else {
            ("duration_s".to_string(), duration_s)
        };
        return Err(bad(
            path,
            v,
            format!(
                "duration_s / sim.ts_s = {duration_s} s / {ts_s} s gives {samples:.3e} samples; \
                 at most {} are allowed",
                gantry_sim::config::MAX_SAMPLES
            ),
        ));
    }
    if ts_s > duration_s {
        return Err(bad(
            "sim.ts_s",
            ts_s,
            format!("must not exceed the run's duration_s = {duration_s} s"),
        ));
    }

    let mut limits = ForceLimits::default();
    if let Some(v) = f.actuators.peak_force_n {
        limits.peak_n = v;
    }
    if let Some(v) = f.actuators.continuous_force_n {
        limits.continuous_n = v;
    }

    let mut sensors = SensorConfig::default();
    let s = &f.sensors;
    if let Some(v) = s.ideal {
        sensors.ideal = v;
    }
    if let Some(v) = s.resolution_m {
        sensors.resolution_m = v;
    }
    if let Some(v) = s.noise_std_m {
        sensors.noise_std_m = v;
    }
    if let Some(v) = s.noise_seed {
        sensors.noise_seed = v;
    }
    match s.velocity_filter.unwrap_or(VelocityFilterKind::FirstOrder) {
        VelocityFilterKind::FirstOrder => {
            sensors.velocity = VelocityFilter::FirstOrder {
                cutoff_hz: s
                    .velocity_cutoff_hz
                    .unwrap_or(gantry_sim::DEFAULT_VELOCITY_CUTOFF_HZ),
            };
        }
        VelocityFilterKind::Difference => {
            if let Some(v) = s.velocity_cutoff_hz {
                return Err(bad(
                    "sensors.velocity_cutoff_hz",
                    v,
                    "does not apply to sensors.velocity_filter = \"difference\"",
                ));
            }
            sensors.velocity = VelocityFilter::Difference;
        }
    }

    let (reference, reference_label) = resolve_reference(src, &f.reference)?;
    let end_effector = resolve_end_effector(src, &f.end_effector, duration_s)?;

    let mut disturbance = [Disturbance::None; 2];
    for (i, d) in [&f.disturbance.motor1, &f.disturbance.motor2]
        .into_iter()
        .enumerate()
    {
        if let Some(d) = d {
            let path = format!("disturbance.motor{}", i + 1);
            disturbance[i] = resolve_profile(src, &path, d, true, duration_s)?;
        }
    }

    let mut initial = InitialConditions::default();
    let ic = &f.initial;
    let force_driven = matches!(end_effector, EndEffectorMotion::Force(_));
    for (name, v) in [("h_m", ic.h_m), ("hd_mps", ic.hd_mps)] {
        if let (Some(v), false) = (v, force_driven) {
            return Err(bad(
                format!("initial.{name}"),
                v,
                "only applies with end_effector.kind = \"force\" (a prescribed motion sets h \
                 itself)",
            ));
        }
    }
    macro_rules! set_ic {
        ($($f:ident),*) => { $( if let Some(v) = ic.$f { initial.$f = v; } )* };
    }
    set_ic!(x_m, skew_m, xd_mps, skew_rate_mps, h_m, hd_mps);

    let mut sanity = SanityLimits::default();
    let sl = &f.sanity;
    macro_rules! set_sl {
        ($($f:ident),*) => { $( if let Some(v) = sl.$f { sanity.$f = v; } )* };
    }
    set_sl!(
        max_abs_position_m,
        max_abs_velocity_mps,
        max_abs_skew_m,
        max_abs_h_m
    );

    let sim = SimConfig {
        plant,
        limits,
        ts_s,
        substeps: f.sim.substeps.unwrap_or(gantry_sim::DEFAULT_SUBSTEPS),
        duration_s,
        computation_delay: f.sim.computation_delay.unwrap_or(false),
        sensors,
        reference,
        end_effector,
        disturbance,
        initial,
        sanity,
        truth: truth::resolve_truth(&f.truth),
        faults: faults::resolve_faults(&f.fault, duration_s, plant.mh_kg)?,
    };
    plausible::sim(&sim)?;
    sim.validate().map_err(from_config)?;

    let controller = resolve_controller(
        src,
        &f.controller,
        &plant,
        ts_s,
        base_dir,
        duration_s,
        &mut notes,
    )?;
    let controller =
        estimation::with_bench_delay(controller, &f.controller.lqg, sim.computation_delay)?;
    let guard = resolve_guard(&f.controller, controller.kind(), &mut notes)?;
    let estimator = estimation::resolve_estimator(
        &f.estimator,
        &plant,
        ts_s,
        sim.computation_delay,
        sim.sensors.resolution_m,
    )?;
    let estimator = match controller.kind() {
        ControllerKind::Lqg | ControllerKind::OpenLoop if estimator.is_some() => {
            notes.push(format!(
                "[estimator] is not used: controller.kind = \"{}\" (LQG has its own)",
                controller.kind().key()
            ));
            None
        }
        _ => estimator,
    };

    let default_window = (0.5 * duration_s, duration_s);
    let steady_window_s = match f.output.steady_window_s {
        None => default_window,
        Some([t0, t1]) => {
            let path = "output.steady_window_s";
            finite(&format!("{path}[0]"), t0)?;
            finite(&format!("{path}[1]"), t1)?;
            let fits = t0 >= 0.0 && t1 <= duration_s + 1e-9 && t0 < t1;
            if !fits && ov.duration_s.is_some() {
                notes.push(format!(
                    "output.steady_window_s = [{t0}, {t1}] does not fit the {duration_s} s run \
                     of --duration; using [{}, {}]",
                    default_window.0, default_window.1
                ));
                default_window
            } else if t0 < 0.0 {
                return Err(bad(format!("{path}[0]"), t0, "must be >= 0 s"));
            } else if t0 >= t1 {
                return Err(bad(
                    format!("{path}[0]"),
                    t0,
                    format!("must be below the window's end {path}[1] = {t1} s"),
                ));
            } else if t1 > duration_s + 1e-9 {
                return Err(bad(
                    format!("{path}[1]"),
                    t1,
                    format!("the window ends after the run (duration_s = {duration_s} s)"),
                ));
            } else {
                (t0, t1.min(duration_s))
            }
        }
    };

    let name = match &f.name {
        Some(n) if n.trim().is_empty() => return Err(bad("name", "\"\"", "must not be empty")),
        Some(n) => n.clone(),
        None => default_name.to_string(),
    };
    check_name(&name)?;
    let csv_every = f.output.csv_every.unwrap_or(1);
    if csv_every == 0 {
        return Err(bad("output.csv_every", 0, "must be >= 1"));
    }
    let output = OutputOptions {
        csv: f.output.csv.unwrap_or(true),
        csv_every,
        figures: f.output.figures.unwrap_or(true),
        report: f.output.report.unwrap_or(true),
    };
    Ok((
        Scenario {
            name,
            description: f.description.clone().unwrap_or_default(),
            file: String::new(),
            source: String::new(),
            sim,
            controller,
            guard,
            estimator,
            reference_label,
            steady_window_s,
            output,
            notes,
            safety: faults::resolve_safety(&f.safety, plant.lb_m, ts_s)?,
            homing: match &f.homing {
                Some(h) => Some(
                    crate::homing::HomingParams::from_toml(h)
                        .map_err(|(path, message)| FieldError { path, message })?,
                ),
                None => None,
            },
        },
        duration_s,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load_text(src: &str) -> Result<Scenario, Box<Diagnostic>> {
        load_str("t.toml", "t", src, Path::new("."), Overrides::default())
    }

    #[test]
    fn empty_scenario_is_arscr_on_s1_for_20_s() {
        let s = load_text("").unwrap();
        assert_eq!(s.controller.kind(), ControllerKind::Arscr);
        assert_eq!(s.reference_label, "S1");
        assert_eq!(s.sim.duration_s, 20.0);
        assert_eq!(s.steady_window_s, (10.0, 20.0));
        assert_eq!(s.sim.plant, PlantParams::paper());
    }

    #[test]
    fn three_line_scenario() {
        let s = load_text("duration_s = 5\nreference.kind = \"s2\"\ncontroller.kind = \"pd\"\n")
            .unwrap();
        assert_eq!(s.controller, ControllerSpec::Pd(PdGains::paper()));
        assert_eq!(s.sim.reference, Trajectory::S2);
        assert_eq!(s.sim.duration_s, 5.0);
    }

    #[test]
    fn misspelled_key_gets_a_suggestion_and_location() {
        let e = load_text("[reference]\nkind = \"sine\"\nfrequncy_hz = 2\n").unwrap_err();
        assert_eq!(e.line_col(), Some((3, 1)));
        assert!(e.message.contains("frequncy_hz"), "{e}");
        assert_eq!(e.help.as_deref(), Some("did you mean `frequency_hz`?"));
    }

    #[test]
    fn inapplicable_key_is_rejected() {
        let e = load_text("[reference]\nkind = \"constant\"\namplitude_m = 2\n").unwrap_err();
        assert!(e.message.contains("does not apply"), "{e}");
        assert_eq!(e.line_col(), Some((3, 15)));
    }

    #[test]
    fn bounds_are_checked_with_the_value() {
        let e = load_text(
            "[controller.arscr]\nxi_min = [25, 25, 6, 1.5, 40, 40, 20, 20, 8000]\nxi0 = [30, 30, 5, 2, 50, 50, 30, 30, 9000]\n",
        )
        .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("controller.arscr.xi_min[2]"));
        assert!(e.message.contains("= 6"), "{e}");
        assert_eq!(e.line_col(), Some((2, 19)));
    }

    #[test]
    fn window_outside_run_is_rejected() {
        let e = load_text("duration_s = 5\n[output]\nsteady_window_s = [2, 8]\n").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("output.steady_window_s[1]"));
        let ok = load_str(
            "t.toml",
            "t",
            "[output]\nsteady_window_s = [10, 20]\n",
            Path::new("."),
            Overrides {
                duration_s: Some(2.0),
            },
        )
        .unwrap();
        assert_eq!(ok.steady_window_s, (1.0, 2.0));
        assert_eq!(ok.notes.len(), 1);
    }

    #[test]
    fn guard_table_overrides_the_defaults_and_is_validated_with_its_path() {
        let s = load_text("[controller.guard]\nmax_skew_m = 0.002\nhold_samples = 5\n").unwrap();
        let g = s.guard.expect("arscr has a guard");
        assert_eq!(g.max_skew_m, 0.002);
        assert_eq!(g.hold_samples, 5);
        assert_eq!(g.max_speed_mps, GuardParams::default().max_speed_mps);
        assert!(s.notes.is_empty(), "{:?}", s.notes);
        let rows = s.controller_rows();
        assert!(rows
            .iter()
            .any(|(k, v)| k.contains("max skew") && v == "0.002"));
        assert!(rows
            .iter()
            .any(|(k, v)| k.contains("hold samples") && v == "5"));

        let e = load_text("controller.kind = \"pd\"\n[controller.guard]\nmax_skew_m = -1\n")
            .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("controller.guard.max_skew_m"));
        assert!(
            e.message.contains("controller.guard.max_skew_m = -1"),
            "{e}"
        );
        assert_eq!(e.line_col(), Some((3, 14)));
        let e = load_text("[controller.guard]\njump_tolerance_m = nan\n").unwrap_err();
        assert_eq!(
            e.field.as_deref(),
            Some("controller.guard.jump_tolerance_m")
        );
        assert!(e.message.contains("finite"), "{e}");
        let e = load_text("[controller.guard]\nhold_samples = -1\n").unwrap_err();
        assert_eq!(e.line_col(), Some((2, 16)));
        let e = load_text("[controller.guard]\nmax_skew = 1\n").unwrap_err();
        assert_eq!(e.help.as_deref(), Some("did you mean `max_skew_m`?"));
    }

    #[test]
    fn sim_errors_map_to_scenario_paths() {
        let e = load_text("[actuators]\npeak_force_n = [4000, -1]\n").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("actuators.peak_force_n[1]"));
        assert_eq!(e.line_col(), Some((2, 23)));
        let e = load_text("[plant]\nm1_kg = nan\n").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("plant.m1_kg"));
        assert!(e.message.contains("finite"), "{e}");
    }
}
