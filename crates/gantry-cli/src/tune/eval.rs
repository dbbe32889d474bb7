//! Evaluating one candidate: the runs (references × robustness variants), the objective and
//! every constraint with its margin. The same code checks a stored tuned scenario
//! (`tests/tuned_scenarios.rs`), so the test and the tuner cannot disagree on what "meets
//! every constraint" means.

use gantry_core::control::{Command, Controller, Measurement, Signals};
use gantry_core::trajectory::RefSample;
use gantry_sim::metrics::SATURATING_FRACTION;
use gantry_sim::{simulate_into, Drive, SimError};

use crate::metrics::RunMetrics;
use crate::run::{build_controller, divergence_message};
use crate::scenario::Scenario;

/// Chatter budget: the RMS of the sample-to-sample change of each motor force may be at most
/// this fraction of its peak limit (5 %: 200 N on the ±4000 N bench; the simulator calls 10 %
/// a limit cycle).
pub const CHATTER_BUDGET_FRACTION: f64 = 0.05;

/// Degradation bound: under every robustness variant the objective may be at most this many
/// times its nominal value.
pub const DEGRADATION_BOUND: f64 = 3.0;

/// The variants the search screens every candidate on (on the first reference only): the two
/// that raise the loop gain, where a nominally tuned loop fails first.
pub const SCREENED: [Variant; 2] = [Variant::ExtraDelay, Variant::LightSlippery];

/// Mass factors of the plant-off variants (`±20 %`).
pub const MASS_FACTORS: [f64; 2] = [1.2, 0.8];
/// Friction factors of the plant-off variants (`×2`, `×0.5`), paired with [`MASS_FACTORS`].
pub const FRICTION_FACTORS: [f64; 2] = [2.0, 0.5];
/// Beam-mode frequency factor of the mode variant (`−20 %`: stiffness × 0.64).
pub const MODE_FREQUENCY_FACTOR: f64 = 0.8;

/// One way the plant the tuned loop meets may differ from the bench it was tuned on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// The bench as given.
    Nominal,
    /// One extra sample of delay between controller and motors.
    ExtraDelay,
    /// Masses +20 %, friction (viscous and Coulomb, hence stiction) ×2.
    HeavySticky,
    /// Masses −20 %, friction ×0.5.
    LightSlippery,
    /// The beam's bending and torsion modes 20 % lower in frequency (only when the bench has
    /// them).
    SoftModes,
}

impl Variant {
    /// Short name for the report.
    pub fn label(self) -> &'static str {
        match self {
            Self::Nominal => "nominal",
            Self::ExtraDelay => "+1 sample delay",
            Self::HeavySticky => "masses +20 %, friction ×2",
            Self::LightSlippery => "masses −20 %, friction ×0.5",
            Self::SoftModes => "beam modes −20 % in frequency",
        }
    }

    /// The robustness set for a scenario: every variant that applies (the mode variant needs
    /// modes), nominal first.
    pub fn set_for(sc: &Scenario) -> Vec<Variant> {
        let mut v = vec![
            Self::Nominal,
            Self::ExtraDelay,
            Self::HeavySticky,
            Self::LightSlippery,
        ];
        if !sc.sim.truth.beam.is_off() {
            v.push(Self::SoftModes);
        }
        v
    }

    /// The scenario this variant runs (the controller's parameters unchanged: only the plant
    /// moves), and whether the extra delay is on.
    pub fn apply(self, sc: &Scenario) -> (Scenario, bool) {
        let mut s = sc.clone();
        let plant_off = |s: &mut Scenario, m: f64, f: f64| {
            let p = &mut s.sim.plant;
            p.m1_kg *= m;
            p.m2_kg *= m;
            p.mb_kg *= m;
            p.mh_kg *= m;
            for i in 0..2 {
                p.viscous_n_s_per_m[i] *= f;
                p.coulomb_n[i] *= f;
            }
        };
        match self {
            Self::Nominal => {}
            Self::ExtraDelay => return (s, true),
            Self::HeavySticky => plant_off(&mut s, MASS_FACTORS[0], FRICTION_FACTORS[0]),
            Self::LightSlippery => plant_off(&mut s, MASS_FACTORS[1], FRICTION_FACTORS[1]),
            Self::SoftModes => {
                let k = MODE_FREQUENCY_FACTOR * MODE_FREQUENCY_FACTOR;
                let b = &mut s.sim.truth.beam;
                for m in [&mut b.bending, &mut b.torsion].into_iter().flatten() {
                    m.stiffness_n_per_m *= k;
                }
            }
        }
        (s, false)
    }
}

/// A controller whose commands reach the motors one sample later than it computed them
/// (zero force on the first sample): the extra delay of [`Variant::ExtraDelay`].
struct Delayed {
    inner: Box<dyn Controller + Send>,
    held: Command,
}

impl Controller for Delayed {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        let now = self.inner.update(t_s, m, r);
        std::mem::replace(&mut self.held, now)
    }
    fn reset(&mut self) {
        self.inner.reset();
        self.held = Command::default();
    }
    fn signals(&self) -> Signals {
        self.inner.signals()
    }
    fn name(&self) -> &'static str {
        self.inner.name()
    }
}

/// What one run gave: the numbers the objective and the constraints are made of.
#[derive(Clone, Debug, PartialEq)]
pub struct RunFigures {
    /// Reference label (`S1`).
    pub reference: String,
    /// Robustness variant.
    pub variant: Variant,
    /// What diverged and when, if the run stopped early (or the controller was rejected).
    pub failure: Option<String>,
    /// Fraction of the run completed before a divergence (1 when complete).
    pub completed: f64,
    /// Steady-window RMS of `e_s`, m (NaN when not reached).
    pub es_rms_m: f64,
    /// Steady-window RMS of `e_x`, m.
    pub ex_rms_m: f64,
    /// Largest applied force over the run, N.
    pub peak_force_n: f64,
    /// Largest fraction of samples a motor spent at its force limit.
    pub at_limit_fraction: f64,
    /// Largest RMS force over continuous rating of the two motors.
    pub rms_over_continuous: f64,
    /// Largest chatter (RMS of the sample-to-sample force change) of the two motors, N.
    pub chatter_rms_n: f64,
    /// The chatter budget of this bench, N ([`CHATTER_BUDGET_FRACTION`] × the smaller peak).
    pub chatter_budget_n: f64,
}

impl RunFigures {
    /// `w_s·e_s + w_x·e_x` RMS in µm (infinite when the run failed).
    pub fn objective_um(&self, w: Weights) -> f64 {
        let j = 1e6 * (w.sync * self.es_rms_m + w.track * self.ex_rms_m);
        if self.failure.is_some() || !j.is_finite() {
            f64::INFINITY
        } else {
            j
        }
    }
}

/// Weights of the objective: `Σ_refs (sync·RMS e_s + track·RMS e_x)` over the steady window,
/// in µm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// Weight of the synchronous error `e_s`.
    pub sync: f64,
    /// Weight of the tracking error `e_x`.
    pub track: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            sync: 1.0,
            track: 1.0,
        }
    }
}

/// Runs `sc` under `variant` and collects its figures. Never panics; a rejected controller or
/// a divergence is a failure in the figures, not an error.
pub fn run_variant(sc: &Scenario, variant: Variant) -> RunFigures {
    let (s, extra_delay) = variant.apply(sc);
    let lim = s.sim.limits;
    let budget = CHATTER_BUDGET_FRACTION * lim.peak_n[0].min(lim.peak_n[1]);
    let mut fig = RunFigures {
        reference: s.reference_label.clone(),
        variant,
        failure: None,
        completed: 0.0,
        es_rms_m: f64::NAN,
        ex_rms_m: f64::NAN,
        peak_force_n: f64::NAN,
        at_limit_fraction: f64::NAN,
        rms_over_continuous: f64::NAN,
        chatter_rms_n: f64::NAN,
        chatter_budget_n: budget,
    };
    let ctrl = match build_controller(&s.controller, &s) {
        Ok(Some(c)) => c,
        Ok(None) => {
            fig.failure = Some("open loop has no controller to tune".into());
            return fig;
        }
        Err(e) => {
            fig.failure = Some(format!(
                "controller rejected: controller.{}.{e}",
                s.controller.kind().key()
            ));
            return fig;
        }
    };
    // Streamed metrics, no log: the same bits as the batch metrics of the full log
    // (gantry-sim's `streamed_metrics_equal_the_batch_metrics_to_the_bit`), and no sink reads
    // the controller's signals, so the engine skips them.
    let mut sinks = RunMetrics::streamed(s.steady_window_s, &lim);
    let outcome = if extra_delay {
        let mut d = Delayed {
            inner: ctrl,
            held: Command::default(),
        };
        simulate_into(&s.sim, Drive::Closed(&mut d), &mut sinks)
    } else {
        let mut c = ctrl;
        simulate_into(&s.sim, Drive::Closed(c.as_mut()), &mut sinks)
    };
    match outcome {
        Ok(()) => fig.completed = 1.0,
        Err(SimError::Diverged(d)) => {
            fig.failure = Some(divergence_message(&s, d.signal, d.value, d.t_s));
            fig.completed = (d.t_s / s.sim.duration_s).clamp(0.0, 1.0);
        }
        Err(SimError::Config(e)) => {
            fig.failure = Some(format!("the simulator rejected the scenario: {e}"));
            return fig;
        }
    }
    let m = sinks.finish();
    if let Some(st) = m.steady {
        fig.es_rms_m = st.e_s.rms;
        fig.ex_rms_m = st.e_x.rms;
    }
    if let Some(w) = m.whole {
        fig.peak_force_n = w.u[0].peak_abs.max(w.u[1].peak_abs);
        fig.at_limit_fraction = w.u[0].at_limit_fraction.max(w.u[1].at_limit_fraction);
        fig.rms_over_continuous = w.u[0].rms_over_continuous.max(w.u[1].rms_over_continuous);
        fig.chatter_rms_n = w.u[0].chatter_rms.max(w.u[1].chatter_rms);
    }
    fig
}

/// One constraint of one run (or of a variant), with its value, limit and margin.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// Which constraint (`chatter RMS ≤ budget`).
    pub name: String,
    /// Where (`S1, +1 sample delay`).
    pub case: String,
    /// The measured value (in `unit`).
    pub value: f64,
    /// The limit (in `unit`).
    pub limit: f64,
    /// Unit of value and limit.
    pub unit: &'static str,
}

impl Check {
    /// `limit − value` (≥ 0 when met).
    pub fn margin(&self) -> f64 {
        self.limit - self.value
    }

    /// Whether the constraint holds (a NaN value never holds).
    pub fn met(&self) -> bool {
        self.value <= self.limit
    }

    /// How far it is violated relative to the limit (0 when met; NaN counts as 1).
    pub fn violation(&self) -> f64 {
        if self.met() {
            0.0
        } else if self.value.is_finite() && self.limit > 0.0 {
            (self.value - self.limit) / self.limit
        } else {
            1.0
        }
    }
}

/// Every constraint of a set of runs: per run (completion, force limit, RMS force, chatter) and
/// per robustness variant (degradation of the objective against nominal).
pub fn checks(runs: &[RunFigures], w: Weights) -> Vec<Check> {
    let mut out = Vec::new();
    for r in runs {
        let case = format!("{}, {}", r.reference, r.variant.label());
        out.push(Check {
            name: "run completes (no divergence)".into(),
            case: case.clone(),
            value: if r.failure.is_some() {
                1.0 - r.completed
            } else {
                0.0
            },
            limit: 0.0,
            unit: "fraction of the run lost",
        });
        out.push(Check {
            name: "time at the force limit".into(),
            case: case.clone(),
            value: 100.0 * r.at_limit_fraction,
            limit: 100.0 * SATURATING_FRACTION,
            unit: "% of samples",
        });
        out.push(Check {
            name: "RMS force / continuous rating".into(),
            case: case.clone(),
            value: r.rms_over_continuous,
            limit: 1.0,
            unit: "–",
        });
        out.push(Check {
            name: "chatter (RMS of Δu per sample)".into(),
            case,
            value: r.chatter_rms_n,
            limit: r.chatter_budget_n,
            unit: "N",
        });
    }
    let mut variants: Vec<Variant> = Vec::new();
    for r in runs {
        if r.variant != Variant::Nominal && !variants.contains(&r.variant) {
            variants.push(r.variant);
        }
    }
    for v in variants {
        // Against the nominal objective on the same references (the search screens a variant
        // on the first reference only).
        let refs: Vec<&str> = runs
            .iter()
            .filter(|r| r.variant == v)
            .map(|r| r.reference.as_str())
            .collect();
        let nominal: f64 = runs
            .iter()
            .filter(|r| r.variant == Variant::Nominal && refs.contains(&r.reference.as_str()))
            .map(|r| r.objective_um(w))
            .sum();
        out.push(Check {
            name: format!("objective ≤ {DEGRADATION_BOUND} × nominal"),
            case: format!("{}, {}", refs.join("+"), v.label()),
            value: objective_of(runs, v, w),
            limit: DEGRADATION_BOUND * nominal,
            unit: "µm",
        });
    }
    out
}

/// The objective of the runs of one variant: the sum over references, µm (∞ if one failed,
/// NaN if the variant was not run).
pub fn objective_of(runs: &[RunFigures], v: Variant, w: Weights) -> f64 {
    let mut any = false;
    let mut sum = 0.0;
    for r in runs.iter().filter(|r| r.variant == v) {
        any = true;
        sum += r.objective_um(w);
    }
    if any {
        sum
    } else {
        f64::NAN
    }
}

/// Penalty of a violated constraint, added to the objective (µm): larger than any objective a
/// run that completes can reach in practice, so a feasible candidate always ranks first.
pub const VIOLATION_PENALTY: f64 = 1e6;

/// Penalty of a divergence (on top of the constraint's), scaled by the part of the run lost.
pub const DIVERGENCE_PENALTY: f64 = 1e8;

/// The search cost of a set of runs: the nominal objective plus a penalty per violated
/// constraint (so the search is pushed back inside the constraints, more strongly the further
/// out it is).
pub fn penalised_cost(runs: &[RunFigures], w: Weights) -> f64 {
    let cs = checks(runs, w);
    let mut cost = objective_of(runs, Variant::Nominal, w);
    let failed: Vec<&RunFigures> = runs.iter().filter(|r| r.failure.is_some()).collect();
    if !failed.is_empty() || !cost.is_finite() {
        let lost: f64 = runs.iter().map(|r| 1.0 - r.completed).sum();
        cost = DIVERGENCE_PENALTY * (1.0 + lost);
    }
    for c in cs.iter().filter(|c| !c.met()) {
        cost += VIOLATION_PENALTY * (1.0 + c.violation().min(1e3));
    }
    cost
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig(variant: Variant, es: f64, chatter: f64) -> RunFigures {
        RunFigures {
            reference: "S1".into(),
            variant,
            failure: None,
            completed: 1.0,
            es_rms_m: es,
            ex_rms_m: es,
            peak_force_n: 1000.0,
            at_limit_fraction: 0.0,
            rms_over_continuous: 0.3,
            chatter_rms_n: chatter,
            chatter_budget_n: 200.0,
        }
    }

    /// The streamed figures of [`run_variant`] are those of the batch metrics of the full log
    /// (what the tuner computed before it stopped keeping logs), to the bit.
    #[test]
    fn run_variant_figures_equal_the_full_log_figures() {
        use std::path::Path;
        let src = crate::app::PAPER_SCENARIOS
            .iter()
            .find(|(f, _)| f.contains("s1-arscr"))
            .expect("the paper's s1-arscr scenario")
            .1;
        let ov = crate::scenario::Overrides {
            duration_s: Some(1.0),
        };
        let sc = crate::scenario::load_str("s1-arscr.toml", "s1", src, Path::new("."), ov).unwrap();
        for variant in [Variant::Nominal, Variant::ExtraDelay, Variant::HeavySticky] {
            let got = run_variant(&sc, variant);
            let (s, extra_delay) = variant.apply(&sc);
            let mut c = build_controller(&s.controller, &s).unwrap().unwrap();
            let log = if extra_delay {
                let mut d = Delayed {
                    inner: c,
                    held: Command::default(),
                };
                gantry_sim::run_closed_loop(&s.sim, &mut d).unwrap()
            } else {
                gantry_sim::run_closed_loop(&s.sim, c.as_mut()).unwrap()
            };
            let m = RunMetrics::compute_with_limits(&log, s.steady_window_s, &s.sim.limits);
            let (st, w) = (m.steady.unwrap(), m.whole.unwrap());
            assert!(got.failure.is_none(), "{variant:?}: {:?}", got.failure);
            assert_eq!(got.es_rms_m.to_bits(), st.e_s.rms.to_bits(), "{variant:?}");
            assert_eq!(got.ex_rms_m.to_bits(), st.e_x.rms.to_bits(), "{variant:?}");
            let peak = w.u[0].peak_abs.max(w.u[1].peak_abs);
            assert_eq!(got.peak_force_n.to_bits(), peak.to_bits(), "{variant:?}");
            let chatter = w.u[0].chatter_rms.max(w.u[1].chatter_rms);
            assert_eq!(
                got.chatter_rms_n.to_bits(),
                chatter.to_bits(),
                "{variant:?}"
            );
            let rc = w.u[0].rms_over_continuous.max(w.u[1].rms_over_continuous);
            assert_eq!(
                got.rms_over_continuous.to_bits(),
                rc.to_bits(),
                "{variant:?}"
            );
        }
    }

    #[test]
    fn a_chatter_violation_is_detected_and_penalised() {
        let w = Weights::default();
        let ok = [fig(Variant::Nominal, 5e-6, 50.0)];
        let bad = [fig(Variant::Nominal, 5e-6, 300.0)];
        assert!(checks(&ok, w).iter().all(Check::met));
        let broken: Vec<Check> = checks(&bad, w).into_iter().filter(|c| !c.met()).collect();
        assert_eq!(broken.len(), 1, "{broken:?}");
        assert!(broken[0].name.starts_with("chatter"));
        assert!((broken[0].margin() + 100.0).abs() < 1e-9);
        let (c_ok, c_bad) = (penalised_cost(&ok, w), penalised_cost(&bad, w));
        assert!((c_ok - 10.0).abs() < 1e-9, "{c_ok}");
        assert!(c_bad > c_ok + VIOLATION_PENALTY, "{c_bad}");
    }

    #[test]
    fn a_degraded_variant_breaks_the_degradation_bound() {
        let w = Weights::default();
        let runs = [
            fig(Variant::Nominal, 1e-6, 10.0),
            fig(Variant::ExtraDelay, 4e-6, 10.0),
        ];
        let c: Vec<Check> = checks(&runs, w).into_iter().filter(|c| !c.met()).collect();
        assert_eq!(c.len(), 1, "{c:?}");
        assert_eq!(c[0].case, "S1, +1 sample delay");
        assert!((c[0].value - 8.0).abs() < 1e-9 && (c[0].limit - 6.0).abs() < 1e-9);
    }

    #[test]
    fn a_divergence_costs_more_than_any_violation_and_nan_never_passes() {
        let w = Weights::default();
        let mut d = fig(Variant::Nominal, f64::NAN, f64::NAN);
        d.failure = Some("diverged".into());
        d.completed = 0.25;
        let cost = penalised_cost(&[d.clone()], w);
        assert!(cost >= DIVERGENCE_PENALTY * 1.75, "{cost}");
        assert!(checks(&[d], w).iter().any(|c| !c.met()));
    }
}
