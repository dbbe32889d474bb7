//! The discontinuous projection of Eq. (19), made correct in discrete time.
//!
//! Continuous time (Eq. 19, 20): `ξ̂̇ = Proj(Γτ)` with, element by element,
//!
//! ```text
//! Proj(•_i) = 0    if ξ̂_i ≥ ξ_i,max and •_i > 0
//!           = 0    if ξ̂_i ≤ ξ_i,min and •_i < 0
//!           = •_i  otherwise.
//! ```
//!
//! A forward-Euler step of this law can still overshoot a bound (an estimate just inside the box
//! with a large rate lands outside it), so [`BoxProjection::step`] is
//!
//! ```text
//! ξ̂_i ← clamp(ξ̂_i + Ts·Proj(r)_i, ξ_i,min, ξ_i,max),   r = Γτ,
//! ```
//!
//! and a non-finite rate entry means *no update* of that entry. The result: every estimate stays
//! in `[ξmin, ξmax]` after any number of steps, whatever the rate (huge, ±∞, NaN) — and at a bound
//! the estimate moves back inward as soon as the law says so, because (19) only blocks the
//! outward direction. The clamp is the Euclidean projection onto the box, which is what keeps the
//! discrete analogue of property (22), `ξ̃ᵀ(Γ⁻¹·Δξ̂/Ts − τ) ≤ 0`, true for a diagonal `Γ`.

use crate::error::ParamError;

/// An axis-aligned box `[lower, upper]` in `N` dimensions and the projection law on it.
///
/// Units are those of the estimated quantities (for ARSCR, [`crate::params::XI_UNITS`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxProjection<const N: usize> {
    lower: [f64; N],
    upper: [f64; N],
}

/// Clamps `v` into `[lo, hi]`; NaN gives the midpoint of the box.
#[inline]
fn clamp_into(v: f64, lo: f64, hi: f64) -> f64 {
    if v.is_nan() {
        0.5 * lo + 0.5 * hi
    } else if v < lo {
        lo
    } else if v > hi {
        hi
    } else {
        v
    }
}

impl<const N: usize> BoxProjection<N> {
    /// A box with finite bounds and `lower[i] ≤ upper[i]` for every `i`.
    ///
    /// Errors name `"lower"` or `"upper"` with the first offending value; callers with named
    /// fields (e.g. [`crate::control::ArscrParams`]) validate with per-entry names first.
    pub fn new(lower: [f64; N], upper: [f64; N]) -> Result<Self, ParamError> {
        for i in 0..N {
            if !lower[i].is_finite() {
                return Err(ParamError::not_finite("lower", lower[i]));
            }
            if !upper[i].is_finite() {
                return Err(ParamError::not_finite("upper", upper[i]));
            }
            if lower[i] > upper[i] {
                return Err(ParamError::new(
                    "lower",
                    lower[i],
                    "must be <= the upper bound",
                ));
            }
        }
        Ok(Self { lower, upper })
    }

    /// Lower bounds `ξmin`.
    pub fn lower(&self) -> &[f64; N] {
        &self.lower
    }

    /// Upper bounds `ξmax`.
    pub fn upper(&self) -> &[f64; N] {
        &self.upper
    }

    /// True when every entry of `est` lies inside the box (and is finite).
    pub fn contains(&self, est: &[f64; N]) -> bool {
        (0..N).all(|i| est[i] >= self.lower[i] && est[i] <= self.upper[i])
    }

    /// The continuous-time projection of Eq. (19) of a rate `rate` (units of the estimate per
    /// second) at the estimate `est`; a non-finite rate entry gives 0.
    pub fn project_rate(&self, est: &[f64; N], rate: &[f64; N]) -> [f64; N] {
        let mut out = [0.0; N];
        for i in 0..N {
            let r = rate[i];
            out[i] = if !r.is_finite()
                || (est[i] >= self.upper[i] && r > 0.0)
                || (est[i] <= self.lower[i] && r < 0.0)
            {
                0.0
            } else {
                r
            };
        }
        out
    }

    /// One discrete step `est ← clamp(est + dt·Proj(rate))` of length `dt` (s).
    ///
    /// A non-finite or non-positive `dt` leaves `est` unchanged except that it is brought into the
    /// box. A non-finite `est` entry (which the controllers never produce) is replaced by the
    /// midpoint of its interval. After the call every entry is inside the box.
    pub fn step(&self, est: &mut [f64; N], rate: &[f64; N], dt: f64) {
        // `dt` finite and > 0 (NaN fails both tests): cheaper than `is_finite() && > 0`.
        let dt_ok = dt > 0.0 && dt < f64::INFINITY;
        // The usual case, the estimate inside the box and every rate finite: there the blocking
        // of (19) is what the clamp does anyway (an estimate at a bound pushed outward comes back
        // to that bound), so the step is `clamp(est + dt·rate)`: the same numbers without the
        // per-entry selects (a zero may differ in sign when a bound is −0.0).
        let mut usual = dt_ok;
        for i in 0..N {
            usual &= (est[i] >= self.lower[i]) & (est[i] <= self.upper[i]) & rate[i].is_finite();
        }
        if usual {
            for i in 0..N {
                let next = est[i] + dt * rate[i];
                let next = if next < self.lower[i] {
                    self.lower[i]
                } else {
                    next
                };
                est[i] = if next > self.upper[i] {
                    self.upper[i]
                } else {
                    next
                };
            }
            return;
        }
        let p = self.project_rate(est, rate);
        for i in 0..N {
            let (lo, hi) = (self.lower[i], self.upper[i]);
            let cur = if est[i].is_finite() { est[i] } else { f64::NAN };
            let next = if dt_ok && cur.is_finite() {
                cur + dt * p[i]
            } else {
                cur
            };
            est[i] = clamp_into(next, lo, hi);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_validated() {
        assert!(BoxProjection::new([0.0, 1.0], [1.0, 2.0]).is_ok());
        assert_eq!(
            BoxProjection::new([0.0, 3.0], [1.0, 2.0])
                .unwrap_err()
                .field,
            "lower"
        );
        assert_eq!(
            BoxProjection::new([0.0], [f64::INFINITY])
                .unwrap_err()
                .reason,
            "must be finite"
        );
    }

    #[test]
    fn overshoot_is_clamped_and_inward_moves_pass() {
        let b = BoxProjection::new([0.0], [1.0]).unwrap();
        let mut e = [0.999];
        b.step(&mut e, &[1e6], 1e-3);
        assert_eq!(e, [1.0]);
        b.step(&mut e, &[1e6], 1e-3);
        assert_eq!(e, [1.0]);
        b.step(&mut e, &[-100.0], 1e-3);
        assert!(e[0] < 1.0 && e[0] > 0.8);
        b.step(&mut e, &[f64::NAN], 1e-3);
        assert!(e[0] < 1.0 && e[0] > 0.8);
        let mut n = [f64::NAN];
        b.step(&mut n, &[0.0], 1e-3);
        assert_eq!(n, [0.5]);
    }
}
