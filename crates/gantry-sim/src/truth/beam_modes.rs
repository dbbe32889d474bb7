//! Beam flexibility: the first in-plane bending mode and the first torsional mode of the
//! mid-beam as modal coordinates.
//!
//! Each mode `j` has a coordinate `η_j`, m, the x deflection it gives at mid-span (bending) or
//! at the tool point of an end-effector at mid-span (torsion), and a shape `φ_j(h)` along the
//! beam (`φ_j(0) = 1`, nodes at the carriages: `φ_j = cos(π·h/L_b)`). With the modes, the
//! kinetic energy gains
//! `½(m_j + mh·φ_j²)·η̇_j² + (γ_j + mh·φ_j)·ẋ·η̇_j + mh·φ_j·h·θ̇·η̇_j` and the potential energy
//! `½k_j·η_j²`; damping `c_j = 2ζ_j·√(k_j·(m_j + mh·φ_j²))`. The carriages sit on the nodes: the
//! encoders do not see `η`, the tool point does (`x_tool = x + h·sinθ + Σφ_j(h)·η_j`), and the
//! carriages feel the modes' reactions through the coupled mass matrix. Terms in `ḣ·dφ/dh` and
//! the θ-dependence of the coupling are dropped (the modes are small; `h` is held in the
//! paper's runs).
//!
//! Defaults come from Euler–Bernoulli / Saint-Venant theory for an aluminium box section of the
//! paper's beam mass over `L_b = 0.8 m` (see [`BeamSection`] and `docs/ASSUMPTIONS.md`).

use std::f64::consts::PI;

use crate::error::ConfigError;

/// One beam mode in modal coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamMode {
    /// Modal stiffness `k_j`, N/m. Range: > 0.
    pub stiffness_n_per_m: f64,
    /// Generalized mass of the beam alone `m_j`, kg. Range: > 0.
    pub modal_mass_kg: f64,
    /// Coupling mass of the beam with the translation `ẋ`, `γ_j = ∫ρA·φ dy` (bending) or 0
    /// (torsion of a section symmetric about the axis), kg. Range: ≥ 0.
    pub coupling_kg: f64,
    /// Damping ratio `ζ_j`. Range: [0, 1).
    pub damping_ratio: f64,
}

impl BeamMode {
    /// Natural frequency of the beam alone (end-effector removed), Hz.
    pub fn frequency_alone_hz(&self) -> f64 {
        (self.stiffness_n_per_m / self.modal_mass_kg).sqrt() / (2.0 * PI)
    }

    /// Natural frequency with an end-effector of `mh_kg` at `h_m` on a beam of `lb_m`, carriages
    /// held, Hz.
    pub fn frequency_hz(&self, mh_kg: f64, h_m: f64, lb_m: f64) -> f64 {
        let phi = mode_shape(h_m, lb_m);
        (self.stiffness_n_per_m / (self.modal_mass_kg + mh_kg * phi * phi)).sqrt() / (2.0 * PI)
    }

    fn validate(&self, field: &str) -> Result<(), ConfigError> {
        pos(
            &format!("{field}.stiffness_n_per_m"),
            self.stiffness_n_per_m,
        )?;
        pos(&format!("{field}.modal_mass_kg"), self.modal_mass_kg)?;
        let g = self.coupling_kg;
        if !g.is_finite() || g < 0.0 {
            return Err(ConfigError::new(
                format!("{field}.coupling_kg"),
                g,
                "must be finite and >= 0",
            ));
        }
        let z = self.damping_ratio;
        if !(0.0..1.0).contains(&z) {
            return Err(ConfigError::new(
                format!("{field}.damping_ratio"),
                z,
                "must be in [0, 1)",
            ));
        }
        Ok(())
    }
}

fn pos(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, v, "must be finite and > 0"))
    }
}

/// Shape `φ(h) = cos(π·h/L_b)` of both modes at offset `h` from mid-span (1 at mid-span, 0 at
/// the carriages, clamped to 0 beyond them).
#[inline]
pub fn mode_shape(h_m: f64, lb_m: f64) -> f64 {
    let s = h_m / lb_m;
    if s.abs() >= 0.5 || !s.is_finite() {
        0.0
    } else {
        (PI * s).cos()
    }
}

/// The beam's two modes; either can be off.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BeamModes {
    /// First in-plane bending mode (in x, pinned at the carriages). Default off.
    pub bending: Option<BeamMode>,
    /// First torsional mode (twist about the beam axis, clamped at the carriages), in tool-point
    /// deflection units. Default off.
    pub torsion: Option<BeamMode>,
}

impl BeamModes {
    /// Both modes of [`BeamSection::default`] (derived, see there).
    pub fn derived() -> Self {
        let s = BeamSection::default();
        Self {
            bending: Some(s.bending_mode()),
            torsion: Some(s.torsion_mode()),
        }
    }

    /// True when neither mode is on.
    pub fn is_off(&self) -> bool {
        self.bending.is_none() && self.torsion.is_none()
    }

    /// The modes in order (bending, torsion).
    pub fn modes(&self) -> [Option<BeamMode>; 2] {
        [self.bending, self.torsion]
    }

    /// Checks every field; `field` is the dotted path of this struct.
    pub fn validate(&self, field: &str) -> Result<(), ConfigError> {
        if let Some(m) = &self.bending {
            m.validate(&format!("{field}.bending"))?;
        }
        if let Some(m) = &self.torsion {
            m.validate(&format!("{field}.torsion"))?;
        }
        Ok(())
    }
}

/// A square aluminium box section from which the default modes are derived.
///
/// Defaults: 80 × 80 mm outside, 7 mm wall: `A = 2044 mm²`, i.e. `ρ·A·L_b = 4.41 kg` over
/// 0.8 m, the paper's `mb = 4.46 kg` within 1 %; `E = 70 GPa`, `G = 26 GPa`,
/// `ρ = 2700 kg/m³`; tool point 0.1 m below the beam axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamSection {
    /// Outside width (square), m.
    pub width_m: f64,
    /// Wall thickness, m.
    pub wall_m: f64,
    /// Young's modulus, Pa.
    pub youngs_pa: f64,
    /// Shear modulus, Pa.
    pub shear_pa: f64,
    /// Density, kg/m³.
    pub density_kg_per_m3: f64,
    /// Beam length between the carriages, m.
    pub length_m: f64,
    /// Distance of the tool point below the beam's axis, m.
    pub tool_lever_m: f64,
    /// Damping ratio given to both modes (bolted aluminium structure: 1–3 %).
    pub damping_ratio: f64,
}

impl Default for BeamSection {
    fn default() -> Self {
        Self {
            width_m: 0.08,
            wall_m: 0.007,
            youngs_pa: 70e9,
            shear_pa: 26e9,
            density_kg_per_m3: 2700.0,
            length_m: 0.8,
            tool_lever_m: 0.1,
            damping_ratio: 0.02,
        }
    }
}

impl BeamSection {
    fn area_m2(&self) -> f64 {
        let b = self.width_m;
        let c = b - 2.0 * self.wall_m;
        b * b - c * c
    }

    fn second_moment_m4(&self) -> f64 {
        let b = self.width_m;
        let c = b - 2.0 * self.wall_m;
        (b.powi(4) - c.powi(4)) / 12.0
    }

    /// First bending mode, pinned–pinned (the θ joints let the beam's ends rotate in the
    /// plane): `ω = (π/L)²·√(EI/ρA)`; with `φ = sin(πy/L)` normalised to 1 at mid-span,
    /// `m = ρAL/2`, `k = m·ω²`, `γ = ρAL·2/π`.
    pub fn bending_mode(&self) -> BeamMode {
        let l = self.length_m;
        let rho_a = self.density_kg_per_m3 * self.area_m2();
        let omega = (PI / l).powi(2) * (self.youngs_pa * self.second_moment_m4() / rho_a).sqrt();
        let m = 0.5 * rho_a * l;
        BeamMode {
            stiffness_n_per_m: m * omega * omega,
            modal_mass_kg: m,
            coupling_kg: rho_a * l * 2.0 / PI,
            damping_ratio: self.damping_ratio,
        }
    }

    /// First torsional mode, clamped–clamped (the carriages are bolted to the beam): Bredt's
    /// `J_t = 4·A_m²·t/p` for the thin-walled box, polar `I_p = 2I`, `ω = (π/L)·√(GJ_t/ρI_p)`;
    /// modal inertia `ρI_p·L/2`, stiffness `GJ_t·(π/L)²·L/2`, both divided by `z_t²` to express
    /// the twist as the tool point's x deflection `η = z_t·α`.
    pub fn torsion_mode(&self) -> BeamMode {
        let l = self.length_m;
        let bm = self.width_m - self.wall_m;
        let jt = 4.0 * (bm * bm).powi(2) * self.wall_m / (4.0 * bm);
        let ip = 2.0 * self.second_moment_m4();
        let z2 = self.tool_lever_m * self.tool_lever_m;
        let inertia = self.density_kg_per_m3 * ip * l / 2.0;
        let k = self.shear_pa * jt * (PI / l).powi(2) * l / 2.0;
        BeamMode {
            stiffness_n_per_m: k / z2,
            modal_mass_kg: inertia / z2,
            coupling_kg: 0.0,
            damping_ratio: self.damping_ratio,
        }
    }
}
