//! The `[truth]` section of a scenario: the truth plant's effects (gantry-sim `truth`), each a
//! sub-table that can be switched on or off, with the simulator's documented defaults.
//!
//! ```toml
//! [truth]
//! preset = "realistic"          # "ideal" (default: every effect off) or "realistic" (all on)
//! [truth.friction]
//! model = "stiction"            # "smooth" (the design model's tanh law) or "stiction"
//! breakaway_ratio = 1.3
//! [truth.beam.torsion]
//! enabled = false               # switch one effect off
//! ```
//!
//! A sub-table given without `enabled` switches its effect on; unspecified fields take the
//! `realistic` default of that effect. Validation errors name the field (`truth.…`), so they
//! are located in the file like every other section's.

use gantry_sim::truth::{
    BaseVibration, BeamMode, BeamModes, CableDrag, DriveConfig, FrictionModel, Interpolation,
    PayloadChange, Periodic, StictionParams, TruthConfig, TruthDisturbances,
};
use serde::Deserialize;

/// `[truth]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthToml {
    /// Starting point: every effect off (`ideal`, default) or on (`realistic`).
    pub preset: Option<TruthPreset>,
    /// `[truth.friction]`.
    pub friction: Option<FrictionToml>,
    /// `[truth.beam]`.
    pub beam: Option<BeamToml>,
    /// `[truth.drive]`.
    pub drive: Option<DriveToml>,
    /// `[truth.disturbances]`.
    pub disturbances: Option<DisturbancesToml>,
    /// `[truth.interpolation]`.
    pub interpolation: Option<InterpolationToml>,
}

/// Presets of `[truth]`.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TruthPreset {
    /// Every effect off: the design model's plant.
    #[default]
    Ideal,
    /// Every effect on at its default (`TruthConfig::realistic`).
    Realistic,
}

/// Friction laws of `[truth.friction]`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FrictionKind {
    /// `B·v + A·tanh(v/w)`, the design model's law.
    Smooth,
    /// Stiction, exact Coulomb and a Stribeck curve, stick–slip events located.
    Stiction,
}

/// `[truth.friction]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionToml {
    /// Law. Default `stiction` when the table is given.
    pub model: Option<FrictionKind>,
    /// `F_s / A`. Default 1.3.
    pub breakaway_ratio: Option<f64>,
    /// Stribeck velocity, m/s. Default 2e-3.
    pub stribeck_velocity_mps: Option<f64>,
    /// Stribeck exponent. Default 2.
    pub stribeck_exponent: Option<f64>,
}

/// `[truth.beam]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamToml {
    /// `[truth.beam.bending]`.
    pub bending: Option<ModeToml>,
    /// `[truth.beam.torsion]`.
    pub torsion: Option<ModeToml>,
}

/// One beam mode.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeToml {
    /// On or off. Default on when the table is given.
    pub enabled: Option<bool>,
    /// Modal stiffness, N/m.
    pub stiffness_n_per_m: Option<f64>,
    /// Generalized mass of the beam alone, kg.
    pub modal_mass_kg: Option<f64>,
    /// Coupling mass with the translation, kg.
    pub coupling_kg: Option<f64>,
    /// Damping ratio.
    pub damping_ratio: Option<f64>,
}

/// `[truth.drive]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveToml {
    /// `[truth.drive.ripple]` (amplitude: fraction of the force).
    pub ripple: Option<PeriodicToml>,
    /// `[truth.drive.cogging]` (amplitude: N).
    pub cogging: Option<PeriodicToml>,
    /// Current loop on or off. Default on when `[truth.drive]` is given.
    pub current_loop: Option<bool>,
    /// Current-loop bandwidth, Hz. Default 1000.
    pub current_bandwidth_hz: Option<f64>,
    /// Force-constant tolerance (motor 1 `1 + tol`, motor 2 `1 − tol`). Default 0.03.
    pub force_constant_tolerance: Option<f64>,
}

/// A position-periodic force term.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeriodicToml {
    /// On or off. Default on when the table is given.
    pub enabled: Option<bool>,
    /// Amplitude (ripple: fraction; cogging: N).
    pub amplitude: Option<f64>,
    /// Period, m.
    pub period_m: Option<f64>,
    /// Phases of the two motors, rad.
    #[serde(default, deserialize_with = "super::schema::exact")]
    pub phase_rad: Option<[f64; 2]>,
}

/// `[truth.disturbances]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbancesToml {
    /// `[truth.disturbances.cable]`.
    pub cable: Option<CableToml>,
    /// `[truth.disturbances.base]`.
    pub base: Option<BaseToml>,
    /// `[truth.disturbances.payload]`.
    pub payload: Option<PayloadToml>,
}

/// Cable-carrier drag on motor 1.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CableToml {
    /// On or off.
    pub enabled: Option<bool>,
    /// Drag at `x1 = 0`, N.
    pub offset_n: Option<f64>,
    /// Change per metre, N/m.
    pub stiffness_n_per_m: Option<f64>,
}

/// Base vibration.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseToml {
    /// On or off.
    pub enabled: Option<bool>,
    /// Standard deviation of the acceleration, m/s².
    pub std_mps2: Option<f64>,
    /// Shaping-filter cut-off, Hz.
    pub bandwidth_hz: Option<f64>,
    /// Seed.
    pub seed: Option<u64>,
}

/// Payload change.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadToml {
    /// On or off.
    pub enabled: Option<bool>,
    /// Time, s.
    pub t_s: Option<f64>,
    /// Mass added, kg.
    pub delta_kg: Option<f64>,
}

/// `[truth.interpolation]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterpolationToml {
    /// On or off.
    pub enabled: Option<bool>,
    /// Amplitude, m.
    pub amplitude_m: Option<f64>,
    /// Signal period of the scale, m.
    pub period_m: Option<f64>,
    /// Phases of the two heads, rad.
    #[serde(default, deserialize_with = "super::schema::exact")]
    pub phase_rad: Option<[f64; 2]>,
}

fn periodic(t: &Option<PeriodicToml>, base: Option<Periodic>, def: Periodic) -> Option<Periodic> {
    match t {
        None => base,
        Some(t) if t.enabled == Some(false) => None,
        Some(t) => {
            let d = base.unwrap_or(def);
            Some(Periodic {
                amplitude: t.amplitude.unwrap_or(d.amplitude),
                period_m: t.period_m.unwrap_or(d.period_m),
                phase_rad: t.phase_rad.unwrap_or(d.phase_rad),
            })
        }
    }
}

fn mode(t: &Option<ModeToml>, base: Option<BeamMode>, def: BeamMode) -> Option<BeamMode> {
    match t {
        None => base,
        Some(t) if t.enabled == Some(false) => None,
        Some(t) => {
            let d = base.unwrap_or(def);
            Some(BeamMode {
                stiffness_n_per_m: t.stiffness_n_per_m.unwrap_or(d.stiffness_n_per_m),
                modal_mass_kg: t.modal_mass_kg.unwrap_or(d.modal_mass_kg),
                coupling_kg: t.coupling_kg.unwrap_or(d.coupling_kg),
                damping_ratio: t.damping_ratio.unwrap_or(d.damping_ratio),
            })
        }
    }
}

/// Builds the truth configuration from `[truth]` (validated later with the rest of the
/// simulator configuration, whose errors name `truth.…` fields).
pub fn resolve_truth(t: &TruthToml) -> TruthConfig {
    let real = TruthConfig::realistic();
    let mut c = match t.preset.unwrap_or_default() {
        TruthPreset::Ideal => TruthConfig::default(),
        TruthPreset::Realistic => real,
    };
    if let Some(f) = &t.friction {
        let base = match c.friction {
            FrictionModel::Stiction(s) => s,
            FrictionModel::Smooth => StictionParams::default(),
        };
        c.friction = match f.model.unwrap_or(FrictionKind::Stiction) {
            FrictionKind::Smooth => FrictionModel::Smooth,
            FrictionKind::Stiction => FrictionModel::Stiction(StictionParams {
                breakaway_ratio: f.breakaway_ratio.unwrap_or(base.breakaway_ratio),
                stribeck_velocity_mps: f
                    .stribeck_velocity_mps
                    .unwrap_or(base.stribeck_velocity_mps),
                stribeck_exponent: f.stribeck_exponent.unwrap_or(base.stribeck_exponent),
            }),
        };
    }
    if let Some(b) = &t.beam {
        let d = BeamModes::derived();
        c.beam = BeamModes {
            bending: mode(&b.bending, c.beam.bending, d.bending.unwrap_or(real_mode())),
            torsion: mode(&b.torsion, c.beam.torsion, d.torsion.unwrap_or(real_mode())),
        };
    }
    if let Some(d) = &t.drive {
        let r = DriveConfig::realistic();
        let def_r = r.ripple.unwrap_or(ZERO_PERIODIC);
        let def_c = r.cogging.unwrap_or(ZERO_PERIODIC);
        c.drive.ripple = periodic(&d.ripple, c.drive.ripple, def_r);
        c.drive.cogging = periodic(&d.cogging, c.drive.cogging, def_c);
        c.drive.current_bandwidth_hz = match d.current_loop {
            Some(false) => None,
            _ => Some(
                d.current_bandwidth_hz
                    .or(c.drive.current_bandwidth_hz)
                    .or(r.current_bandwidth_hz)
                    .unwrap_or(1000.0),
            ),
        };
        if let Some(tol) = d.force_constant_tolerance {
            c.drive.force_constant_tolerance = tol;
        } else if c.drive.force_constant_tolerance == 0.0
            && t.preset != Some(TruthPreset::Realistic)
        {
            c.drive.force_constant_tolerance = r.force_constant_tolerance;
        }
    }
    if let Some(d) = &t.disturbances {
        let r = TruthDisturbances::realistic();
        if let Some(cb) = &d.cable {
            c.disturbances.cable = if cb.enabled == Some(false) {
                None
            } else {
                let b = c.disturbances.cable.or(r.cable).unwrap_or(CableDrag {
                    offset_n: 0.0,
                    stiffness_n_per_m: 0.0,
                });
                Some(CableDrag {
                    offset_n: cb.offset_n.unwrap_or(b.offset_n),
                    stiffness_n_per_m: cb.stiffness_n_per_m.unwrap_or(b.stiffness_n_per_m),
                })
            };
        }
        if let Some(bs) = &d.base {
            c.disturbances.base = if bs.enabled == Some(false) {
                None
            } else {
                let b = c.disturbances.base.or(r.base).unwrap_or(BaseVibration {
                    std_mps2: 0.0,
                    bandwidth_hz: 50.0,
                    seed: 0,
                });
                Some(BaseVibration {
                    std_mps2: bs.std_mps2.unwrap_or(b.std_mps2),
                    bandwidth_hz: bs.bandwidth_hz.unwrap_or(b.bandwidth_hz),
                    seed: bs.seed.unwrap_or(b.seed),
                })
            };
        }
        if let Some(p) = &d.payload {
            c.disturbances.payload = if p.enabled == Some(false) {
                None
            } else {
                let b = c
                    .disturbances
                    .payload
                    .or(r.payload)
                    .unwrap_or(PayloadChange {
                        t_s: 0.0,
                        delta_kg: 0.0,
                    });
                Some(PayloadChange {
                    t_s: p.t_s.unwrap_or(b.t_s),
                    delta_kg: p.delta_kg.unwrap_or(b.delta_kg),
                })
            };
        }
    }
    if let Some(i) = &t.interpolation {
        c.interpolation = if i.enabled == Some(false) {
            None
        } else {
            let b = c.interpolation.unwrap_or(Interpolation::realistic());
            Some(Interpolation {
                amplitude_m: i.amplitude_m.unwrap_or(b.amplitude_m),
                period_m: i.period_m.unwrap_or(b.period_m),
                phase_rad: i.phase_rad.unwrap_or(b.phase_rad),
            })
        };
    }
    c
}

const ZERO_PERIODIC: Periodic = Periodic {
    amplitude: 0.0,
    period_m: 0.016,
    phase_rad: [0.0; 2],
};

fn real_mode() -> BeamMode {
    BeamMode {
        stiffness_n_per_m: 1.0,
        modal_mass_kg: 1.0,
        coupling_kg: 0.0,
        damping_ratio: 0.0,
    }
}
