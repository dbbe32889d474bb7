//! Replays the inputs saved under `fuzz/regressions/<target>/` (crashes found by the cargo-fuzz
//! targets of `fuzz/`, minimized) through the same code path as the target, and asserts that
//! nothing panics. See `docs/FUZZING.md`.
//!
//! A file whose name starts with `open-` is a crash that is known and not fixed yet: it is
//! listed but not replayed (the test would fail). Fixing the crash means renaming the file
//! (dropping `open-`), so that from then on it is replayed here.

use std::fs;
use std::hint::black_box;
use std::ops::Range;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use gantry_cli::diag::Diagnostic;
use gantry_cli::locate::{keys_at, locate, parse_path, path_at};
use gantry_cli::scenario::{load_str, Overrides};

fn regressions(target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions")
        .join(target)
}

/// The saved inputs of `target` to replay (sorted), after listing the open ones.
fn inputs(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = regressions(target);
    let Ok(rd) = fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for entry in rd {
        let path = entry.expect("readable directory entry").path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if !path.is_file() || name.starts_with('.') || name.ends_with(".md") {
            continue;
        }
        if name.starts_with("open-") {
            eprintln!("{target}: {name} is an open crash, not replayed");
            continue;
        }
        out.push((name, fs::read(&path).expect("readable input")));
    }
    out.sort();
    out
}

/// Runs `f` on every saved input of `target`; fails naming every input that panicked.
fn replay(target: &str, f: impl Fn(&[u8])) {
    let mut failed = Vec::new();
    let cases = inputs(target);
    for (name, data) in &cases {
        if panic::catch_unwind(AssertUnwindSafe(|| f(data))).is_err() {
            failed.push(name.clone());
        }
    }
    assert!(failed.is_empty(), "{target}: panicked on {failed:?}");
    eprintln!("{target}: {} inputs replayed", cases.len());
}

/// The body of the `scenario_load` target.
fn scenario_load(data: &[u8]) {
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    let base = Path::new("/nonexistent/gantry-fuzz");
    match load_str("fuzz.toml", "fuzz", src, base, Overrides::default()) {
        Ok(sc) => {
            black_box(&sc);
        }
        Err(diag) => {
            black_box(diag.line_col());
            black_box(diag.to_string());
        }
    }
}

fn check_span(src: &str, span: &Range<usize>) {
    assert!(span.start <= span.end && span.end <= src.len(), "{span:?}");
}

/// The body of the `field_path` target for one source.
fn field_path_in(src: &str, path: &str, offset: usize) {
    if let Some(l) = locate(src, path) {
        check_span(src, &l.span);
        let d = Diagnostic {
            file: "fuzz.toml".into(),
            span: Some(l.span),
            field: Some(path.to_string()),
            message: format!("{path}: fuzzed"),
            help: Some("fuzzed".into()),
            source: src.to_string(),
        };
        black_box(d.to_string());
    }
    for (_, span) in keys_at(src, path) {
        check_span(src, &span);
    }
    black_box(path_at(src, offset % (src.len() + 2)));
    black_box(path_at(src, offset));
}

/// The body of the `field_path` target: the path, a NUL byte, a little-endian `u32` offset,
/// then the TOML source (the target's fixed source is replaced by the example here).
fn field_path(data: &[u8]) {
    let (path, rest) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let Ok(path) = std::str::from_utf8(path) else {
        return;
    };
    let (off, src) = rest.split_at(rest.len().min(4));
    let mut le = [0u8; 4];
    le[..off.len()].copy_from_slice(off);
    let offset = u32::from_le_bytes(le) as usize;
    let src = std::str::from_utf8(src).unwrap_or("");
    black_box(parse_path(path));
    field_path_in(include_str!("../src/example.toml"), path, offset);
    field_path_in(src, path, offset);
}

#[test]
fn scenario_load_regressions_do_not_panic() {
    replay("scenario_load", scenario_load);
}

#[test]
fn field_path_regressions_do_not_panic() {
    replay("field_path", field_path);
}

#[test]
fn replay_reads_the_regression_folders() {
    // The folders exist (each keeps a README), so a moved folder cannot silently skip
    // every regression.
    for t in ["scenario_load", "field_path", "controller_update"] {
        assert!(regressions(t).is_dir(), "{}", regressions(t).display());
    }
}
