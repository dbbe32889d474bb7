//! `[controller.lqg]` and `[estimator]`: the LQG law (not from the paper) and the estimator put
//! in front of any other controller (`gantry_core::control::Observed`). Schema, resolution and
//! report rows; `docs/ESTIMATORS.md` has the equations and tuning rules.

use gantry_core::control::{
    Command, Controller, LqgParams, Measurement, Observed, ObservedParams, Signals,
};
use gantry_core::estimator::{Estimator, EstimatorKind, EstimatorParams};
use gantry_core::params::{ForceLimits, PlantParams};
use gantry_core::trajectory::RefSample;
use serde::Deserialize;

use super::{from_param, ControllerSpec, FieldError};

/// `[controller.lqg]`: LQG with feedforward; every field overrides `LqgParams::bench()`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LqgToml {
    /// Regulator bandwidth of the common and differential modes, Hz. Default (40, 40).
    #[serde(default, deserialize_with = "super::schema::exact")]
    pub bandwidth_hz: Option<[f64; 2]>,
    /// Kalman process noise: RMS white force per motor, N. Default 20.
    pub force_noise_rms_n: Option<f64>,
    /// Kalman disturbance drift per motor, N/√s. Default 2e4.
    pub drift_n_per_sqrt_s: Option<f64>,
    /// End-effector offset at which the mode inertias are taken, m. Default 0.1.
    pub h_design_m: Option<f64>,
    /// One-sample delay in the model. Default: `sim.computation_delay`.
    pub delay: Option<bool>,
    /// Mass, viscous and Coulomb feedforward on the reference. Default true.
    pub feedforward: Option<bool>,
    /// The design model's `ξ` (Table 2 order and units). Default Table 2.
    #[serde(default, deserialize_with = "super::schema::exact")]
    pub design_xi: Option<[f64; 9]>,
}

/// Estimator kinds of `[estimator]`.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKindToml {
    /// The simulator's own velocity (`[sensors]`), no estimator.
    #[default]
    Sensors,
    /// Backward difference, optional low-pass.
    LowPass,
    /// Steady-state Kalman filter on (y, ẏ).
    Kalman,
    /// Steady-state Kalman filter on (y, ẏ, d).
    KalmanDisturbance,
    /// Disturbance observer (triple pole).
    Disturbance,
}

/// `[estimator]`: the velocity/disturbance estimator in front of the controller.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorToml {
    /// Which estimator. Default "sensors" (none).
    pub kind: Option<EstimatorKindToml>,
    /// `low_pass`: cut-off, Hz. Default 500.
    pub cutoff_hz: Option<f64>,
    /// `kalman`, `kalman_disturbance`: RMS white force per motor, N. Default 20.
    pub force_noise_rms_n: Option<f64>,
    /// `kalman_disturbance`: drift of the lumped force, N/√s. Default 2e4.
    pub drift_n_per_sqrt_s: Option<f64>,
    /// `disturbance`: observer bandwidth, Hz. Default 40.
    pub bandwidth_hz: Option<f64>,
    /// Cancel the disturbance estimate (`u − d̂`). Default true.
    pub compensate: Option<bool>,
    /// Subtract the design Coulomb friction in the observer model. Default true.
    pub coulomb_in_model: Option<bool>,
}

/// A resolved `[estimator]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorSpec {
    /// The estimator's configuration (design model: Table 2 with the plant's `L_b`).
    pub params: EstimatorParams,
    /// How it is wired (delay from `sim.computation_delay`).
    pub wiring: ObservedParams,
}

/// The controller's design model: Table 2 with the plant's motor distance.
fn design_plant(plant: &PlantParams) -> PlantParams {
    PlantParams {
        lb_m: plant.lb_m,
        ..PlantParams::paper()
    }
}

/// `[controller.lqg]` over `LqgParams::bench()`.
pub fn resolve_lqg(
    t: &Option<LqgToml>,
    plant: &PlantParams,
    ts_s: f64,
    computation_delay: Option<bool>,
) -> Result<LqgParams, FieldError> {
    let mut p = LqgParams {
        design: design_plant(plant),
        ts_s,
        delay: computation_delay.unwrap_or(false),
        ..LqgParams::bench()
    };
    if let Some(t) = t {
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = t.$f { p.$f = v; } )* };
        }
        set!(
            bandwidth_hz,
            force_noise_rms_n,
            drift_n_per_sqrt_s,
            h_design_m,
            delay,
            feedforward
        );
        if let Some(xi) = t.design_xi {
            p.design = p.design.with_xi(&xi);
        }
    }
    if let Err(e) = p.design.validate() {
        return Err(from_param("controller.lqg.design_xi", e));
    }
    gantry_core::control::Lqg::new(p, ForceLimits::default())
        .map_err(|e| from_param("controller.lqg", e))?;
    Ok(p)
}

/// Unless `[controller.lqg]` set `delay`, the LQG models the bench's computation delay.
/// (Resolved after the controller, because the controller section is read before
/// `sim.computation_delay` is known to it.)
pub fn with_bench_delay(
    spec: ControllerSpec,
    t: &Option<LqgToml>,
    computation_delay: bool,
) -> Result<ControllerSpec, FieldError> {
    match spec {
        ControllerSpec::Lqg(mut p) if t.as_ref().and_then(|t| t.delay).is_none() => {
            p.delay = computation_delay;
            gantry_core::control::Lqg::new(p, ForceLimits::default())
                .map_err(|e| from_param("controller.lqg", e))?;
            Ok(ControllerSpec::Lqg(p))
        }
        other => Ok(other),
    }
}

/// `[estimator]`; `None` for kind "sensors" (or no table).
pub fn resolve_estimator(
    t: &Option<EstimatorToml>,
    plant: &PlantParams,
    ts_s: f64,
    computation_delay: bool,
    resolution_m: f64,
) -> Result<Option<EstimatorSpec>, FieldError> {
    let Some(t) = t else { return Ok(None) };
    let kind = match t.kind.unwrap_or_default() {
        EstimatorKindToml::Sensors => return Ok(None),
        EstimatorKindToml::LowPass => EstimatorKind::LowPass {
            cutoff_hz: t.cutoff_hz.unwrap_or(500.0),
        },
        EstimatorKindToml::Kalman => EstimatorKind::Kalman {
            force_noise_rms_n: t.force_noise_rms_n.unwrap_or(20.0),
        },
        EstimatorKindToml::KalmanDisturbance => EstimatorKind::KalmanDisturbance {
            force_noise_rms_n: t.force_noise_rms_n.unwrap_or(20.0),
            drift_n_per_sqrt_s: t.drift_n_per_sqrt_s.unwrap_or(2e4),
        },
        EstimatorKindToml::Disturbance => EstimatorKind::Disturbance {
            bandwidth_hz: t.bandwidth_hz.unwrap_or(40.0),
        },
    };
    let params = EstimatorParams {
        kind,
        ts_s,
        // A perfect encoder still needs a measurement noise for the Kalman filter: one nm.
        resolution_m: if resolution_m > 0.0 {
            resolution_m
        } else {
            1e-9
        },
        coulomb_in_model: t.coulomb_in_model.unwrap_or(true),
        ..EstimatorParams::default()
    };
    Estimator::new(&design_plant(plant), params).map_err(|e| from_param("estimator", e))?;
    Ok(Some(EstimatorSpec {
        params,
        wiring: ObservedParams {
            delay: computation_delay,
            compensate: t.compensate.unwrap_or(true),
        },
    }))
}

/// `[controller.lqg]` as `(name with unit, value)` rows, for the report.
pub fn lqg_rows(p: &LqgParams) -> Vec<(String, String)> {
    let a2 = |v: [f64; 2]| format!("({}, {})", v[0], v[1]);
    let xi: Vec<String> = p.design.xi().iter().map(|x| x.to_string()).collect();
    let mut rows: Vec<(String, String)> = vec![
        ("bandwidth (Hz)".into(), a2(p.bandwidth_hz)),
        (
            "force noise (N RMS)".into(),
            p.force_noise_rms_n.to_string(),
        ),
        (
            "disturbance drift (N/√s)".into(),
            p.drift_n_per_sqrt_s.to_string(),
        ),
        ("h design (m)".into(), p.h_design_m.to_string()),
        ("delay in model".into(), p.delay.to_string()),
        ("feedforward".into(), p.feedforward.to_string()),
        ("design ξ".into(), format!("({})", xi.join(", "))),
    ];
    // The guaranteed margins of the design (linear mode loops, `Lqg::margins`).
    match gantry_core::control::Lqg::new(*p, ForceLimits::default()).and_then(|c| c.margins()) {
        Ok(m) => {
            for (j, mode) in ["x", "θ"].iter().enumerate() {
                rows.push((
                    format!("margins, {mode} mode (linear, design model)"),
                    format!(
                        "gain ×[{:.3}, {:.3}], phase {:.1}° at {:.0} Hz, delay {:.3} ms",
                        m[j].gain_down,
                        m[j].gain_up,
                        m[j].phase_deg,
                        m[j].crossover_hz,
                        m[j].delay_s * 1e3
                    ),
                ));
            }
        }
        Err(e) => rows.push(("margins".into(), format!("not computed: {e}"))),
    }
    rows
}

/// `[estimator]` as report rows.
pub fn estimator_rows(e: &EstimatorSpec) -> Vec<(String, String)> {
    vec![
        ("estimator".into(), format!("{:?}", e.params.kind)),
        ("estimator delay".into(), e.wiring.delay.to_string()),
        ("cancel d̂".into(), e.wiring.compensate.to_string()),
    ]
}

/// A boxed controller as a [`Controller`] (so `Observed` can wrap it).
struct Dyn(Box<dyn Controller + Send>);

impl Controller for Dyn {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        self.0.update(t_s, m, r)
    }
    fn reset(&mut self) {
        self.0.reset()
    }
    fn signals(&self) -> Signals {
        self.0.signals()
    }
    fn name(&self) -> &'static str {
        self.0.name()
    }
}

/// Puts the estimator of `spec` in front of `inner`.
pub fn observe(
    inner: Box<dyn Controller + Send>,
    spec: &EstimatorSpec,
    plant: &PlantParams,
    limits: ForceLimits,
) -> Result<Box<dyn Controller + Send>, gantry_core::ParamError> {
    let est = Estimator::new(&design_plant(plant), spec.params)?;
    Ok(Box::new(Observed::new(
        Dyn(inner),
        est,
        limits,
        spec.wiring,
    )?))
}

#[cfg(test)]
mod tests {
    use super::super::{load_str, ControllerSpec, Overrides};
    use std::path::Path;

    fn load(src: &str) -> Result<super::super::Scenario, String> {
        load_str("t.toml", "t", src, Path::new("."), Overrides::default()).map_err(|e| e.message)
    }

    #[test]
    fn the_lqg_report_rows_state_the_guaranteed_margins() {
        let rows = super::lqg_rows(&gantry_core::control::LqgParams::bench());
        for mode in ["x", "θ"] {
            let name = format!("margins, {mode} mode (linear, design model)");
            let (_, v) = rows.iter().find(|(n, _)| *n == name).expect("a margin row");
            assert!(
                v.starts_with("gain ×[0.1") && v.contains("], phase "),
                "{v}"
            );
        }
    }

    #[test]
    fn lqg_takes_the_bench_delay_unless_told() {
        let s = load("[sim]\ncomputation_delay = true\n[controller]\nkind = \"lqg\"\n").unwrap();
        let ControllerSpec::Lqg(p) = s.controller else {
            panic!("not LQG")
        };
        assert!(p.delay);
        let s = load(
            "[sim]\ncomputation_delay = true\n[controller]\nkind = \"lqg\"\n\
             [controller.lqg]\ndelay = false\nbandwidth_hz = [30.0, 50.0]\n",
        )
        .unwrap();
        let ControllerSpec::Lqg(p) = s.controller else {
            panic!("not LQG")
        };
        assert!(!p.delay);
        assert_eq!(p.bandwidth_hz, [30.0, 50.0]);
    }

    #[test]
    fn bad_values_name_the_field() {
        let e =
            load("[controller]\nkind = \"lqg\"\n[controller.lqg]\nbandwidth_hz = [40.0, 0.0]\n")
                .unwrap_err();
        assert!(e.contains("controller.lqg.bandwidth_hz[1] = 0"), "{e}");
        let e = load("[estimator]\nkind = \"disturbance\"\nbandwidth_hz = -3.0\n").unwrap_err();
        assert!(e.contains("estimator.bandwidth_hz = -3"), "{e}");
    }

    #[test]
    fn estimator_is_wired_and_ignored_where_it_does_not_apply() {
        let s = load("[sim]\ncomputation_delay = true\n[estimator]\nkind = \"kalman\"\n").unwrap();
        let e = s.estimator.expect("an estimator");
        assert!(e.wiring.delay);
        let s = load("[controller]\nkind = \"lqg\"\n[estimator]\nkind = \"kalman\"\n").unwrap();
        assert!(s.estimator.is_none());
        assert!(s
            .notes
            .iter()
            .any(|n| n.contains("[estimator] is not used")));
        let s = load("[estimator]\nkind = \"sensors\"\n").unwrap();
        assert!(s.estimator.is_none());
    }
}
