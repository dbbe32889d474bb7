//! The core's error kind: `Copy`, allocation-free, and displayable.

use core::fmt;

/// A parameter failed validation: which field, its value, and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamError {
    /// Name of the offending field (as in the struct, e.g. `"m1_kg"` or `"k1[0]"`).
    pub field: &'static str,
    /// The offending value (NaN or ±∞ for non-finite input).
    pub value: f64,
    /// What the value must satisfy, e.g. `"must be > 0"`.
    pub reason: &'static str,
}

impl ParamError {
    /// A new error for `field` holding `value`, with the rule it broke.
    pub const fn new(field: &'static str, value: f64, reason: &'static str) -> Self {
        Self {
            field,
            value,
            reason,
        }
    }

    /// The error for a NaN or infinite value.
    pub const fn not_finite(field: &'static str, value: f64) -> Self {
        Self::new(field, value, "must be finite")
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: {}", self.field, self.value, self.reason)
    }
}

impl core::error::Error for ParamError {}
