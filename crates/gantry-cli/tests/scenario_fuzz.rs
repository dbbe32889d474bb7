//! The scenario loader never panics: any text, and any small corruption of the fully
//! commented example, gives either a scenario or one diagnostic naming the file; a corrupted
//! example that still loads also runs (shortened) without a panic.

use std::path::Path;

use gantry_cli::scenario::{load_str, Overrides};
use proptest::prelude::*;

const EXAMPLE: &str = include_str!("../src/example.toml");

fn load(src: &str) -> Result<(), String> {
    let ov = Overrides {
        duration_s: Some(0.02),
    };
    let sc = load_str("fuzz.toml", "fuzz", src, Path::new("."), ov).map_err(|d| d.to_string())?;
    // A run may fail (divergence is an error value), but it must not panic.
    let _ = gantry_cli::run::run(&sc);
    Ok(())
}

/// Replaces `len` characters at char index `at` of `text` with `ins`.
fn splice(text: &str, at: usize, len: usize, ins: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let at = at % (chars.len() + 1);
    let end = (at + len).min(chars.len());
    chars[..at]
        .iter()
        .chain(ins.chars().collect::<Vec<_>>().iter())
        .chain(chars[end..].iter())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn arbitrary_text_gives_a_scenario_or_a_diagnostic(src in "(?s).{0,300}") {
        if let Err(msg) = load(&src) {
            prop_assert!(msg.contains("fuzz.toml"), "diagnostic without the file name: {msg}");
        }
    }

    #[test]
    fn corrupted_example_gives_a_scenario_or_a_diagnostic(
        at in 0usize..20_000,
        len in 0usize..12,
        ins in r##"[-+0-9a-z_.=\[\]"#, \n]{0,12}"##,
    ) {
        let src = splice(EXAMPLE, at, len, &ins);
        if let Err(msg) = load(&src) {
            prop_assert!(msg.contains("fuzz.toml"), "diagnostic without the file name: {msg}");
        }
    }
}

#[test]
fn the_example_itself_loads() {
    load(EXAMPLE).unwrap();
}
