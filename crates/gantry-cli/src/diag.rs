//! Errors of the `gantry` command and their exit codes, and source-located diagnostics for
//! scenario files (file, line, column, a snippet of the offending line and a hint).

use std::fmt;
use std::ops::Range;

/// Exit code of a successful command.
pub const EXIT_OK: u8 = 0;
/// Exit code of a run that failed (divergence, or outputs that could not be written).
pub const EXIT_RUN_FAILED: u8 = 1;
/// Exit code of bad input (missing or malformed scenario, invalid value, bad option).
pub const EXIT_BAD_INPUT: u8 = 2;

/// A problem with a scenario file, located in its source when possible.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// The file as the user named it.
    pub file: String,
    /// Byte range of the offending text in the file, when known.
    pub span: Option<Range<usize>>,
    /// Dotted path of the offending field (e.g. `controller.arscr.xi_min[2]`), when known.
    pub field: Option<String>,
    /// What is wrong, with the offending value.
    pub message: String,
    /// A hint such as "did you mean `frequency_hz`?".
    pub help: Option<String>,
    /// The file's text, for the snippet (empty when the file could not be read).
    pub source: String,
}

impl Diagnostic {
    /// A diagnostic about the file as a whole (e.g. it cannot be read).
    pub fn file_level(file: &str, message: impl Into<String>) -> Self {
        Self {
            file: file.to_string(),
            span: None,
            field: None,
            message: message.into(),
            help: None,
            source: String::new(),
        }
    }

    /// 1-based line and column (in characters) of the span's start.
    pub fn line_col(&self) -> Option<(usize, usize)> {
        let start = self.span.as_ref()?.start.min(self.source.len());
        let before = self.source.get(..start)?;
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |p| p + 1);
        let col = before[line_start..].chars().count() + 1;
        Some((line, col))
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line_col() {
            Some((line, col)) => write!(f, "{}:{}:{}: ", self.file, line, col)?,
            None => write!(f, "{}: ", self.file)?,
        }
        if let Some(field) = &self.field {
            if !self.message.starts_with(field.as_str()) {
                write!(f, "{field}: ")?;
            }
        }
        write!(f, "{}", self.message)?;
        if let (Some((line, col)), Some(span)) = (self.line_col(), &self.span) {
            let text = self.source.lines().nth(line - 1).unwrap_or("");
            let width = self
                .source
                .get(span.clone())
                .map_or(1, |s| s.lines().next().unwrap_or("").chars().count())
                .clamp(1, text.chars().count().saturating_sub(col - 1).max(1));
            let (shown, pad, width) = snippet_window(text, col - 1, width);
            let gutter = line.to_string().len();
            write!(
                f,
                "\n{} |\n{line} | {shown}\n{} | {}{}",
                " ".repeat(gutter),
                " ".repeat(gutter),
                " ".repeat(pad),
                "^".repeat(width)
            )?;
        }
        if let Some(help) = &self.help {
            write!(f, "\nhelp: {help}")?;
        }
        Ok(())
    }
}

/// Characters of the offending line shown around the error, at most.
pub const SNIPPET_CHARS: usize = 100;

/// The part of `text` to show for an error at character `col` (0-based) spanning `width`
/// characters: the whole line when short, else a window of [`SNIPPET_CHARS`] around the column
/// with `…` where it is cut. Returns the text, the caret's offset and the caret's width (both
/// in characters of the returned text).
fn snippet_window(text: &str, col: usize, width: usize) -> (String, usize, usize) {
    let n = text.chars().count();
    if n <= SNIPPET_CHARS {
        return (text.to_string(), col.min(n), width);
    }
    let width = width.min(SNIPPET_CHARS / 2);
    let start = col.saturating_sub(SNIPPET_CHARS / 4).min(n);
    let end = (start + SNIPPET_CHARS).min(n);
    let mut shown: String = text.chars().skip(start).take(end - start).collect();
    let mut pad = col - start;
    if start > 0 {
        shown.insert(0, '…');
        pad += 1;
    }
    if end < n {
        shown.push('…');
    }
    (shown, pad, width)
}

/// Everything that can make the `gantry` command fail, each with its exit code.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: a scenario or option problem (exit code 2). Nothing has been written.
    #[error("{0}")]
    BadInput(Box<Diagnostic>),
    /// A bad command-line option value (exit code 2).
    #[error("{0}")]
    BadOption(String),
    /// A run failed, e.g. diverged (exit code 1); what was computed has been written.
    #[error("{0}")]
    RunFailed(String),
    /// Writing the outputs failed (exit code 1).
    #[error(transparent)]
    Output(#[from] anyhow::Error),
    /// Standard output was closed by its reader (`gantry paper | head`): the command stops
    /// quietly with exit code 0, as ripgrep does.
    #[error("standard output closed")]
    BrokenPipe,
}

impl CliError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::BadInput(_) | Self::BadOption(_) => EXIT_BAD_INPUT,
            Self::RunFailed(_) | Self::Output(_) => EXIT_RUN_FAILED,
            Self::BrokenPipe => EXIT_OK,
        }
    }
}

impl From<Diagnostic> for CliError {
    fn from(d: Diagnostic) -> Self {
        Self::BadInput(Box::new(d))
    }
}

impl From<Box<Diagnostic>> for CliError {
    fn from(d: Box<Diagnostic>) -> Self {
        Self::BadInput(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_file_line_column_and_snippet() {
        let source = "duration_s = 20\n[plant]\nm1_kg = -3\n".to_string();
        let start = source.find("-3").unwrap();
        let d = Diagnostic {
            file: "a.toml".into(),
            span: Some(start..start + 2),
            field: Some("plant.m1_kg".into()),
            message: "plant.m1_kg = -3: must be > 0".into(),
            help: None,
            source,
        };
        assert_eq!(d.line_col(), Some((3, 9)));
        let s = d.to_string();
        assert!(
            s.starts_with("a.toml:3:9: plant.m1_kg = -3: must be > 0"),
            "{s}"
        );
        assert!(s.contains("3 | m1_kg = -3"), "{s}");
        assert!(s.contains("^^"), "{s}");
    }

    #[test]
    fn an_error_far_into_a_long_line_shows_a_window_and_does_not_panic() {
        let source = format!("name = \"{}\" x = 1\n", "a".repeat(70_000));
        let start = source.find(" x").unwrap() + 1;
        let d = Diagnostic {
            file: "a.toml".into(),
            span: Some(start..start + 1),
            field: None,
            message: "unexpected key".into(),
            help: None,
            source,
        };
        let s = d.to_string();
        assert!(s.len() < 1000, "{} bytes", s.len());
        assert!(s.contains("…"), "{s}");
        let lines: Vec<&str> = s.lines().collect();
        let text = lines[2].split_once(" | ").unwrap().1;
        let caret = lines[3].split_once(" | ").unwrap().1;
        let at = caret.chars().position(|c| c == '^').unwrap();
        assert_eq!(text.chars().nth(at), Some('x'), "{s}");
    }
}
