//! Writing to the terminal without panicking: a closed pipe (`gantry paper | head`) ends the
//! command quietly with exit code 0, as ripgrep does, instead of the panic of `println!`.

use std::io::{ErrorKind, Write};

use crate::diag::CliError;

/// Prints `text` and a newline on stdout. A closed pipe gives [`CliError::BrokenPipe`] (exit
/// code 0, nothing more printed); another write error is an output error (exit code 1).
pub fn say(text: &str) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == ErrorKind::BrokenPipe => Err(CliError::BrokenPipe),
        Err(e) => Err(CliError::Output(anyhow::anyhow!(
            "cannot write to stdout: {e}"
        ))),
    }
}

/// Prints `note: text` on stderr; a write error is ignored (notes are never worth a crash).
pub fn note(text: &str) {
    let _ = writeln!(std::io::stderr(), "note: {text}");
}

/// Prints `text` on stderr; a write error is ignored.
pub fn complain(text: &str) {
    let _ = writeln!(std::io::stderr(), "{text}");
}
