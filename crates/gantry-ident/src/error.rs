//! Errors of the identification: every one names the data source and, where it can, the line,
//! the column and the offending value.

use std::fmt;

/// A problem with a log or with an identification option.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IdentError {
    /// The log cannot be used as it is (missing column, bad value, time going backwards, too
    /// short, no excitation...).
    #[error("{0}")]
    Log(LogError),
    /// An option has a value outside its range.
    #[error("option {field} = {value}: {reason}")]
    Option {
        /// The option's name, e.g. `cutoff_hz`.
        field: &'static str,
        /// The offending value, as text.
        value: String,
        /// What is wrong.
        reason: String,
    },
}

/// A located problem in a log: `FILE:LINE: column `c` = value: reason`.
#[derive(Clone, Debug, PartialEq)]
pub struct LogError {
    /// The log as the user named it.
    pub file: String,
    /// 1-based line of the offending row (CSV lines count the header), 0 when the problem is
    /// not at one row (a missing column, a log too short).
    pub line: u64,
    /// The offending column's name in the file, empty when not about one column.
    pub column: String,
    /// The offending value as text (may be empty).
    pub value: String,
    /// What is wrong, and what would fix it.
    pub reason: String,
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
        }
        write!(f, ": ")?;
        if !self.column.is_empty() {
            write!(f, "column `{}`", self.column)?;
            if !self.value.is_empty() {
                write!(f, " = {}", self.value)?;
            }
            write!(f, ": ")?;
        } else if !self.value.is_empty() {
            write!(f, "`{}`: ", self.value)?;
        }
        write!(f, "{}", self.reason)
    }
}

impl IdentError {
    /// A located log error.
    pub fn log(
        file: &str,
        line: u64,
        column: &str,
        value: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Self::Log(LogError {
            file: file.to_string(),
            line,
            column: column.to_string(),
            value: value.into(),
            reason: reason.into(),
        })
    }

    /// An option error.
    pub fn option(
        field: &'static str,
        value: impl fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        Self::Option {
            field,
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}
