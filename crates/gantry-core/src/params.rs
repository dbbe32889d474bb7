//! Typed, validated plant parameters in SI units.
//!
//! Defaults are the paper's bench (Table 2, Section 4.1). Values the paper does not give are
//! assumptions, each listed with its reason in `docs/ASSUMPTIONS.md`; they are all overridable.

use crate::error::ParamError;

/// Nominal parameter vector `ξ = (m1, m2, mb, mh, B1, B2, A1, A2, kr)` of Table 2 (SI units:
/// kg, kg, kg, kg, N·s/m, N·s/m, N, N, N·m/rad).
pub const PAPER_XI: [f64; 9] = [32.0, 28.0, 4.46, 2.14, 73.03, 70.95, 50.0, 65.4, 11_133.4];

/// Names of the nine entries of `ξ`, in order, for logs and error messages.
pub const XI_NAMES: [&str; 9] = ["m1", "m2", "mb", "mh", "B1", "B2", "A1", "A2", "kr"];

/// Units of the nine entries of `ξ`, in order.
pub const XI_UNITS: [&str; 9] = [
    "kg", "kg", "kg", "kg", "N·s/m", "N·s/m", "N", "N", "N·m/rad",
];

/// Physical parameters of the rigid-assumed H-type gantry plant.
///
/// Every field is in SI units. Validation ([`PlantParams::validate`]) rejects non-finite values,
/// non-positive masses and lengths, and negative friction or stiffness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantParams {
    /// Mass of linear motor 1 (moving part), kg. Default 32 (Table 2). Range: > 0.
    pub m1_kg: f64,
    /// Mass of linear motor 2 (moving part), kg. Default 28 (Table 2). Range: > 0.
    pub m2_kg: f64,
    /// Mass of the mid-beam, kg. Default 4.46 (Table 2). Range: > 0.
    pub mb_kg: f64,
    /// Mass of the end-effector, kg. Default 2.14 (Table 2). Range: > 0.
    pub mh_kg: f64,
    /// Viscous friction coefficients `(B1, B2)` of the motors, N·s/m. Default (73.03, 70.95).
    /// Range: ≥ 0.
    pub viscous_n_s_per_m: [f64; 2],
    /// Coulomb friction levels `(A1, A2)` of the motors, N. Default (50, 65.4). Range: ≥ 0.
    pub coulomb_n: [f64; 2],
    /// Torsional stiffness `kr` of the mid-beam, N·m/rad. Default 11 133.4 (Table 2). Range: ≥ 0.
    pub kr_nm_per_rad: f64,
    /// Tensile stiffness `kL` of the mid-beam, N/m. Not in the paper; default 8.75e7 (an
    /// aluminium beam of 10 cm² section over 0.8 m, `EA/L`). Range: ≥ 0.
    pub kl_n_per_m: f64,
    /// Distance `L_b` between the two motors, m. Not in the paper; default 0.8. Range: > 0.
    pub lb_m: f64,
    /// Velocity scale of the regularised Coulomb sign, m/s: `sign(v) ≈ tanh(v / w)`.
    /// Default 1e-3 (see `docs/ASSUMPTIONS.md`). Range: > 0.
    pub friction_width_mps: f64,
}

impl Default for PlantParams {
    fn default() -> Self {
        Self::paper()
    }
}

impl PlantParams {
    /// The paper's bench: Table 2 plus the documented assumptions for the missing values.
    pub const fn paper() -> Self {
        Self {
            m1_kg: PAPER_XI[0],
            m2_kg: PAPER_XI[1],
            mb_kg: PAPER_XI[2],
            mh_kg: PAPER_XI[3],
            viscous_n_s_per_m: [PAPER_XI[4], PAPER_XI[5]],
            coulomb_n: [PAPER_XI[6], PAPER_XI[7]],
            kr_nm_per_rad: PAPER_XI[8],
            kl_n_per_m: 8.75e7,
            lb_m: 0.8,
            friction_width_mps: 1e-3,
        }
    }

    /// The "true bench" of the paper experiment: the plant the controllers meet in the paper's
    /// S1/S2 runs, as opposed to Table 2 (the identified values, which are also ARSCR's `ξ0`).
    ///
    /// The paper says its `ξ0` (= Table 2) was "far from the real values", so the real stage
    /// cannot be exactly Table 2. The masses were "measured directly" and are kept. The friction
    /// was "determined by the identification process" and the stiffness "by structural finite
    /// element analysis" — the two least certain entries, and the ones whose printed bounds are
    /// widest (Coulomb up to 450 N). The true bench therefore has, all inside `[ξmin, ξmax]`:
    ///
    /// - Coulomb friction `A = (180, 110) N` instead of (50, 65.4): cable chains, bearing preload
    ///   and seals of a real linear-motor stage, and unequal between the two sides (motor 1
    ///   carries the cable chain), so the error also loads the synchronous mode;
    /// - viscous friction `B = (90, 85) N·s/m` instead of (73.03, 70.95);
    /// - `kr = 9 500 N·m/rad` instead of 11 133.4 (pinned joints are softer than the FEA beam).
    ///
    /// Everything else is [`PlantParams::paper`]. This is a property of the scenario, not of the
    /// plant default, which stays Table 2.
    pub const fn paper_true_bench() -> Self {
        Self {
            viscous_n_s_per_m: [90.0, 85.0],
            coulomb_n: [180.0, 110.0],
            kr_nm_per_rad: 9_500.0,
            ..Self::paper()
        }
    }

    /// Checks every field; the error names the first offending field and its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("m1_kg", self.m1_kg)?;
        positive("m2_kg", self.m2_kg)?;
        positive("mb_kg", self.mb_kg)?;
        positive("mh_kg", self.mh_kg)?;
        non_negative("viscous_n_s_per_m[0]", self.viscous_n_s_per_m[0])?;
        non_negative("viscous_n_s_per_m[1]", self.viscous_n_s_per_m[1])?;
        non_negative("coulomb_n[0]", self.coulomb_n[0])?;
        non_negative("coulomb_n[1]", self.coulomb_n[1])?;
        non_negative("kr_nm_per_rad", self.kr_nm_per_rad)?;
        non_negative("kl_n_per_m", self.kl_n_per_m)?;
        positive("lb_m", self.lb_m)?;
        positive("friction_width_mps", self.friction_width_mps)?;
        Ok(())
    }

    /// Rotational inertia of the mid-beam about its midpoint, `Jb = mb·L_b²/12`, kg·m²
    /// (the paper prints `mb·L_b/12`, erratum 2).
    pub fn jb_kgm2(&self) -> f64 {
        self.mb_kg * self.lb_m * self.lb_m / 12.0
    }

    /// The parameter vector `ξ = (m1, m2, mb, mh, B1, B2, A1, A2, kr)` of this plant.
    pub fn xi(&self) -> [f64; 9] {
        [
            self.m1_kg,
            self.m2_kg,
            self.mb_kg,
            self.mh_kg,
            self.viscous_n_s_per_m[0],
            self.viscous_n_s_per_m[1],
            self.coulomb_n[0],
            self.coulomb_n[1],
            self.kr_nm_per_rad,
        ]
    }

    /// A copy with the nine entries of `ξ` replaced (other fields kept).
    pub fn with_xi(&self, xi: &[f64; 9]) -> Self {
        Self {
            m1_kg: xi[0],
            m2_kg: xi[1],
            mb_kg: xi[2],
            mh_kg: xi[3],
            viscous_n_s_per_m: [xi[4], xi[5]],
            coulomb_n: [xi[6], xi[7]],
            kr_nm_per_rad: xi[8],
            ..*self
        }
    }
}

/// Motor force limits, N. The IC44-075 is rated 1732 N continuous (Table 1); the peak the
/// amplifier allows is an assumption (see `docs/ASSUMPTIONS.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceLimits {
    /// Saturation of each motor's force command, N (the peak force). Default 4000. Range: > 0.
    pub peak_n: [f64; 2],
    /// Continuous (RMS) rating of each motor, N, for reporting only. Default 1732 (Table 1).
    pub continuous_n: [f64; 2],
}

impl Default for ForceLimits {
    fn default() -> Self {
        Self {
            peak_n: [4000.0, 4000.0],
            continuous_n: [1732.0, 1732.0],
        }
    }
}

impl ForceLimits {
    /// Checks every field; the error names the offending field and value.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("peak_n[0]", self.peak_n[0])?;
        positive("peak_n[1]", self.peak_n[1])?;
        positive("continuous_n[0]", self.continuous_n[0])?;
        positive("continuous_n[1]", self.continuous_n[1])?;
        Ok(())
    }

    /// Clamps a force command to `±peak`; NaN becomes 0 N (a safe stop), ±∞ the limit.
    pub fn clamp(&self, u: [f64; 2]) -> [f64; 2] {
        [
            clamp_sym(u[0], self.peak_n[0]),
            clamp_sym(u[1], self.peak_n[1]),
        ]
    }
}

/// Clamps `u` to `[-limit, limit]`; NaN gives 0.
pub fn clamp_sym(u: f64, limit: f64) -> f64 {
    if u.is_nan() {
        0.0
    } else if u > limit {
        limit
    } else if u < -limit {
        -limit
    } else {
        u
    }
}

/// Requires a finite value `> 0`.
pub fn positive(field: &'static str, value: f64) -> Result<(), ParamError> {
    if !value.is_finite() {
        Err(ParamError::not_finite(field, value))
    } else if value <= 0.0 {
        Err(ParamError::new(field, value, "must be > 0"))
    } else {
        Ok(())
    }
}

/// Requires a finite value `≥ 0`.
pub fn non_negative(field: &'static str, value: f64) -> Result<(), ParamError> {
    if !value.is_finite() {
        Err(ParamError::not_finite(field, value))
    } else if value < 0.0 {
        Err(ParamError::new(field, value, "must be >= 0"))
    } else {
        Ok(())
    }
}

/// Requires a finite value.
pub fn finite(field: &'static str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ParamError::not_finite(field, value))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_defaults_validate() {
        PlantParams::paper().validate().unwrap();
        ForceLimits::default().validate().unwrap();
    }

    #[test]
    fn bad_values_name_the_field() {
        let p = PlantParams {
            m2_kg: -1.0,
            ..PlantParams::paper()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(e.field, "m2_kg");
        assert_eq!(e.value, -1.0);

        let p = PlantParams {
            coulomb_n: [1.0, -0.5],
            ..PlantParams::paper()
        };
        assert_eq!(p.validate().unwrap_err().field, "coulomb_n[1]");

        let p = PlantParams {
            lb_m: f64::NAN,
            ..PlantParams::paper()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(e.field, "lb_m");
        assert_eq!(e.reason, "must be finite");
    }

    #[test]
    fn xi_round_trip() {
        let p = PlantParams::paper();
        assert_eq!(p.xi(), PAPER_XI);
        let mut xi = PAPER_XI;
        xi[8] = 1.0;
        assert_eq!(p.with_xi(&xi).kr_nm_per_rad, 1.0);
    }

    #[test]
    fn clamp_handles_nan_and_limits() {
        let l = ForceLimits::default();
        assert_eq!(l.clamp([f64::NAN, 1e9]), [0.0, 4000.0]);
        assert_eq!(l.clamp([-1e9, 12.0]), [-4000.0, 12.0]);
    }
}
