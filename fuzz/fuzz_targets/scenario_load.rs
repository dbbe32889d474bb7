//! Any bytes → (if UTF-8) `gantry_cli::scenario::load_str`; on error the diagnostic is rendered.
//! Neither the loader nor the renderer may panic, whatever the text.
#![no_main]

use std::hint::black_box;
use std::path::Path;

use gantry_cli::scenario::{load_str, Overrides};
use libfuzzer_sys::fuzz_target;

/// Relative paths in a scenario (`controller.open_loop.table_csv`) resolve against this
/// directory, which does not exist: a fuzzed scenario reads no file by a relative name.
const BASE: &str = "/nonexistent/gantry-fuzz";

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    // An absolute `table_csv` naming a device (/dev/zero, /dev/stdin) or a /proc file would
    // block or never end: not a bug of the loader, so such inputs are skipped.
    if src.contains("/dev") || src.contains("/proc") || src.contains("/sys") {
        return;
    }
    match load_str(
        "fuzz.toml",
        "fuzz",
        src,
        Path::new(BASE),
        Overrides::default(),
    ) {
        Ok(sc) => {
            black_box(&sc);
        }
        Err(diag) => {
            black_box(diag.line_col());
            black_box(diag.to_string());
        }
    }
});
