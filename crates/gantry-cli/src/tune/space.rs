//! The searched parameters of each law: which scenario field each one sets, its bounds and
//! whether it is searched on a log scale. `docs/TUNING.md` lists the same table for users.

use gantry_core::control::ArscrParams;

use crate::scenario::{ControllerKind, ControllerSpec};

/// Where a searched value goes in the law's `[controller.<kind>]` table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// A scalar field (`epsilon_w`).
    Scalar(&'static str),
    /// One element of a two-element array field (`kp_n_per_m[1]`).
    Element(&'static str, usize),
    /// ARSCR's `gamma`: the bench's `Γ` (`ArscrParams::bench`) times this factor, so the nine
    /// rates keep their documented ratios and one number sets the adaptation speed.
    GammaScale,
}

/// One searched parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamDef {
    /// Name as in the scenario file, with index (`kp_n_per_m[0]`, `gamma (× bench Γ)`).
    pub name: &'static str,
    /// Unit, for the report.
    pub unit: &'static str,
    /// Where the value goes.
    pub target: Target,
    /// Lower bound (physical units).
    pub lo: f64,
    /// Upper bound (physical units).
    pub hi: f64,
    /// Searched as `log10(value)` (gains spanning decades) rather than linearly.
    pub log: bool,
}

impl ParamDef {
    /// The search coordinate of a physical value (clamped into the bounds first).
    pub fn encode(&self, v: f64) -> f64 {
        let v = if v.is_finite() { v } else { self.lo };
        let v = v.clamp(self.lo, self.hi);
        if self.log {
            v.log10()
        } else {
            v
        }
    }

    /// The physical value of a search coordinate, always within `[lo, hi]`, rounded to six
    /// significant digits (values a person would write; the files stay readable).
    pub fn decode(&self, x: f64) -> f64 {
        let v = if self.log { 10f64.powf(x) } else { x };
        if v.is_finite() {
            round_sig(v, 6).clamp(self.lo, self.hi)
        } else {
            self.lo
        }
    }

    /// Bounds in search coordinates.
    pub fn search_bounds(&self) -> (f64, f64) {
        (self.encode(self.lo), self.encode(self.hi))
    }
}

/// `v` rounded to `digits` significant digits (through its decimal form, so it prints short).
pub fn round_sig(v: f64, digits: usize) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    format!("{v:.*e}", digits.saturating_sub(1))
        .parse()
        .unwrap_or(v)
}

const fn p(
    name: &'static str,
    unit: &'static str,
    target: Target,
    lo: f64,
    hi: f64,
    log: bool,
) -> ParamDef {
    ParamDef {
        name,
        unit,
        target,
        lo,
        hi,
        log,
    }
}

use Target::{Element as E, Scalar as S};

/// PD and master-slave: both motors' `kP` and `kD`.
const PD: [ParamDef; 4] = [
    p("kp_n_per_m[0]", "N/m", E("kp_n_per_m", 0), 1e4, 1e8, true),
    p("kp_n_per_m[1]", "N/m", E("kp_n_per_m", 1), 1e4, 1e8, true),
    p(
        "kd_n_s_per_m[0]",
        "N·s/m",
        E("kd_n_s_per_m", 0),
        1e2,
        1e6,
        true,
    ),
    p(
        "kd_n_s_per_m[1]",
        "N·s/m",
        E("kd_n_s_per_m", 1),
        1e2,
        1e6,
        true,
    ),
];

/// CCC: PD gains, the integral gains and `β`.
const CCC: [ParamDef; 7] = [
    PD[0],
    PD[1],
    PD[2],
    PD[3],
    p(
        "ki_n_per_m_s[0]",
        "N/(m·s)",
        E("ki_n_per_m_s", 0),
        1e3,
        1e9,
        true,
    ),
    p(
        "ki_n_per_m_s[1]",
        "N/(m·s)",
        E("ki_n_per_m_s", 1),
        1e3,
        1e9,
        true,
    ),
    p("beta", "–", S("beta"), 0.0, 4.0, false),
];

/// RSCR: `K1`, `K2`, `ε` and the robust-gain cap `κ`.
const RSCR: [ParamDef; 6] = [
    p("k1_per_s[0]", "1/s", E("k1_per_s", 0), 10.0, 3000.0, true),
    p("k1_per_s[1]", "1/s", E("k1_per_s", 1), 10.0, 3000.0, true),
    p("k2[0]", "N·s/m", E("k2", 0), 10.0, 1e5, true),
    p("k2[1]", "N·m·s/rad", E("k2", 1), 1.0, 1e4, true),
    p("epsilon_w", "W", S("epsilon_w"), 1e-4, 10.0, true),
    p("loop_gain_cap", "–", S("loop_gain_cap"), 0.05, 1.9, false),
];

/// ARSCR: RSCR's parameters and the adaptation rate `Γ` (a factor on the bench's `Γ`).
const ARSCR: [ParamDef; 7] = [
    RSCR[0],
    RSCR[1],
    RSCR[2],
    RSCR[3],
    RSCR[4],
    RSCR[5],
    p(
        "gamma (× bench Γ)",
        "–",
        Target::GammaScale,
        1e-3,
        1e3,
        true,
    ),
];

/// LQG (not from the paper): the two regulator bandwidths and the Kalman filter's two noise
/// levels. The upper bandwidth bound stays below the controller's `1/(2π·Ts)` = 318 Hz limit.
const LQG: [ParamDef; 4] = [
    p(
        "bandwidth_hz[0]",
        "Hz",
        E("bandwidth_hz", 0),
        5.0,
        200.0,
        true,
    ),
    p(
        "bandwidth_hz[1]",
        "Hz",
        E("bandwidth_hz", 1),
        5.0,
        200.0,
        true,
    ),
    p(
        "force_noise_rms_n",
        "N",
        S("force_noise_rms_n"),
        1.0,
        1e4,
        true,
    ),
    p(
        "drift_n_per_sqrt_s",
        "N/√s",
        S("drift_n_per_sqrt_s"),
        1e2,
        1e7,
        true,
    ),
];

/// The laws `gantry tune` tunes, in table order.
pub const LAWS: [ControllerKind; 6] = [
    ControllerKind::Pd,
    ControllerKind::Ccc,
    ControllerKind::MasterSlave,
    ControllerKind::Rscr,
    ControllerKind::Arscr,
    ControllerKind::Lqg,
];

/// The searched parameters of `kind`; `None` for open loop (nothing to tune).
pub fn space(kind: ControllerKind) -> Option<&'static [ParamDef]> {
    Some(match kind {
        ControllerKind::Pd | ControllerKind::MasterSlave => &PD,
        ControllerKind::Ccc => &CCC,
        ControllerKind::Rscr => &RSCR,
        ControllerKind::Arscr => &ARSCR,
        ControllerKind::Lqg => &LQG,
        ControllerKind::OpenLoop => return None,
    })
}

/// The current value of every parameter of `space` in `spec` (the starting point of the search).
pub fn values_of(spec: &ControllerSpec, space: &[ParamDef]) -> Vec<f64> {
    space.iter().map(|d| value_of(spec, d)).collect()
}

fn value_of(spec: &ControllerSpec, d: &ParamDef) -> f64 {
    let bench_gamma = ArscrParams::bench().gamma;
    let pick = |name: &str, arr: &[(&str, [f64; 2])], scal: &[(&str, f64)], i: Option<usize>| {
        match i {
            Some(i) => arr.iter().find(|(n, _)| *n == name).map(|(_, v)| v[i]),
            None => scal.iter().find(|(n, _)| *n == name).map(|(_, v)| *v),
        }
        .unwrap_or(f64::NAN)
    };
    let (name, idx) = match d.target {
        Target::Scalar(n) => (n, None),
        Target::Element(n, i) => (n, Some(i)),
        Target::GammaScale => {
            return match spec {
                // The geometric mean of the ratios to the bench's Γ.
                ControllerSpec::Arscr(p) => {
                    let s: f64 = p
                        .gamma
                        .iter()
                        .zip(bench_gamma)
                        .map(|(g, b)| (g.max(1e-300) / b).ln())
                        .sum();
                    (s / 9.0).exp()
                }
                _ => f64::NAN,
            };
        }
    };
    match spec {
        ControllerSpec::Pd(g) | ControllerSpec::MasterSlave(g) => pick(
            name,
            &[
                ("kp_n_per_m", g.kp_n_per_m),
                ("kd_n_s_per_m", g.kd_n_s_per_m),
            ],
            &[],
            idx,
        ),
        ControllerSpec::Ccc(g) => pick(
            name,
            &[
                ("kp_n_per_m", g.kp_n_per_m),
                ("kd_n_s_per_m", g.kd_n_s_per_m),
                ("ki_n_per_m_s", g.ki_n_per_m_s),
            ],
            &[("beta", g.beta)],
            idx,
        ),
        ControllerSpec::Rscr(p) | ControllerSpec::Arscr(p) => pick(
            name,
            &[("k1_per_s", p.k1_per_s), ("k2", p.k2)],
            &[
                ("epsilon_w", p.epsilon_w),
                ("loop_gain_cap", p.loop_gain_cap),
            ],
            idx,
        ),
        ControllerSpec::Lqg(p) => pick(
            name,
            &[("bandwidth_hz", p.bandwidth_hz)],
            &[
                ("force_noise_rms_n", p.force_noise_rms_n),
                ("drift_n_per_sqrt_s", p.drift_n_per_sqrt_s),
            ],
            idx,
        ),
        ControllerSpec::OpenLoop(_) => f64::NAN,
    }
}

/// Writes `values` (physical, one per parameter of `space`) into the law's table
/// `[controller.<key>]` of a scenario's TOML, keeping its other fields. Every searched array has
/// both of its elements in the space, so each written array is complete.
pub fn write_values(table: &mut toml::Table, space: &[ParamDef], values: &[f64]) {
    for (d, &v) in space.iter().zip(values) {
        match d.target {
            Target::Scalar(n) => {
                table.insert(n.into(), toml::Value::Float(v));
            }
            Target::Element(n, k) => {
                let mut arr = match table.get(n).and_then(|x| x.as_array()) {
                    Some(a) if a.len() == 2 => a.clone(),
                    _ => vec![toml::Value::Float(v); 2],
                };
                arr[k] = toml::Value::Float(v);
                table.insert(n.into(), toml::Value::Array(arr));
            }
            Target::GammaScale => {
                let g: Vec<toml::Value> = ArscrParams::bench()
                    .gamma
                    .iter()
                    .map(|b| toml::Value::Float(b * v))
                    .collect();
                table.insert("gamma".into(), toml::Value::Array(g));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decode_stays_within_bounds_for_any_coordinate() {
        for kind in LAWS {
            for d in space(kind).unwrap() {
                assert!(d.lo < d.hi, "{}", d.name);
                let (a, b) = d.search_bounds();
                for x in [
                    a - 10.0,
                    a,
                    0.5 * (a + b),
                    b,
                    b + 10.0,
                    f64::NAN,
                    f64::INFINITY,
                ] {
                    let v = d.decode(x);
                    assert!(v >= d.lo && v <= d.hi, "{} {x} -> {v}", d.name);
                }
                // encode/decode round trip inside the bounds
                let mid = d.decode(0.5 * (a + b));
                assert!((d.decode(d.encode(mid)) - mid).abs() <= 1e-9 * mid.abs().max(1.0));
            }
        }
    }

    #[test]
    fn decoded_values_print_short() {
        let d = PD[2];
        assert_eq!(d.decode(d.encode(3e4)).to_string(), "30000");
        assert_eq!(round_sig(0.123456789, 3), 0.123);
    }

    #[test]
    fn open_loop_has_nothing_to_tune() {
        assert!(space(ControllerKind::OpenLoop).is_none());
    }

    #[test]
    fn written_arrays_have_both_elements() {
        let mut t = toml::Table::new();
        write_values(&mut t, &PD, &[5e5, 6e5, 7e3, 8e3]);
        let kp = t["kp_n_per_m"].as_array().unwrap();
        assert_eq!(kp[0].as_float(), Some(5e5));
        assert_eq!(kp[1].as_float(), Some(6e5));
        let kd = t["kd_n_s_per_m"].as_array().unwrap();
        assert_eq!(kd[1].as_float(), Some(8e3));
    }
}
