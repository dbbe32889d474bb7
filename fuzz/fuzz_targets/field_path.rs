//! Any string → `gantry_cli::locate::parse_path`, then `locate`, `keys_at` and `path_at`
//! against a fixed valid scenario and against fuzzed TOML source; the spans they return are
//! rendered as a diagnostic. Nothing may panic, and every span must lie inside its source (the
//! diagnostic renderer slices the source with it).
#![no_main]

use std::hint::black_box;
use std::ops::Range;

use gantry_cli::diag::Diagnostic;
use gantry_cli::locate::{keys_at, locate, parse_path, path_at};
use libfuzzer_sys::fuzz_target;

/// A valid scenario with nested tables, inline tables, arrays, arrays of tables and quoted keys.
const FIXED: &str = r#"# fixed source of the field_path fuzz target
name = "fuzz"
duration_s = 5.0
reference.kind = "s2"

[plant]
preset = "paper"
coulomb_n = [50.0, 65.4]

[controller]
kind = "arscr"

[controller.arscr]
xi_min = [25.0, 25.0, 4.0, 1.5, 40.0, 40.0, 20.0, 20.0, 8000.0]
k1_per_s = [200.0, 180.0]

[disturbance.motor1]
kind = "step"
t_s = 1.0
after_n = 300.0

[[extra]]
kind = "sine"
"quoted.key" = { a = [1, [2, 3]], "b c" = "é" }

[[extra]]
amplitude_n = 4
nested = [{ x = 1 }, { y = [true, false] }]

[output]
steady_window_s = [1.0, 5.0]
"#;

fn check_span(src: &str, span: &Range<usize>, what: &str) {
    assert!(
        span.start <= span.end && span.end <= src.len(),
        "{what}: span {span:?} outside a source of {} bytes",
        src.len()
    );
}

fn exercise(src: &str, path: &str, offset: usize) {
    if let Some(l) = locate(src, path) {
        check_span(src, &l.span, "locate");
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
    for (k, span) in keys_at(src, path) {
        check_span(src, &span, "keys_at");
        black_box(k);
    }
    // Offsets in and just past the source, and an arbitrary one.
    let len = src.len();
    black_box(path_at(src, offset % (len + 2)));
    black_box(path_at(src, offset));
}

// Input layout: the path, a NUL byte, a little-endian `u32` offset, then the TOML source.
fuzz_target!(|data: &[u8]| {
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
    let offset = u32::from_le_bytes(le);
    let src = std::str::from_utf8(src).unwrap_or("");
    black_box(parse_path(path));
    exercise(FIXED, path, offset as usize);
    exercise(src, path, offset as usize);
});
