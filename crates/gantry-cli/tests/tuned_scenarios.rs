//! The stored tuned scenarios (`scenarios/tuned/<bench>/<law>.toml`, written by `gantry tune`)
//! still meet every constraint of the tuning procedure (`docs/TUNING.md`).
//!
//! Covered, for each stored result in `STORED`, on S1 and S2 (20 s runs): the nominal
//! bench, one extra sample of delay, and the plant-off variant that raises the loop gain
//! (masses −20 %, friction ×0.5) — every per-run constraint (no divergence, time at the force
//! limit, RMS force within the continuous rating, chatter budget) and the degradation bound of
//! both variants against nominal. Not covered here (the tuner checked them when it wrote the
//! file, and its report lists them): the heavy/sticky plant and the shifted beam modes.
//! A file whose report says it did not meet every constraint is expected to fail here too:
//! such a file is listed in `NOT_MET` and checked to still fail, so the list stays honest.

use std::path::{Path, PathBuf};

use gantry_cli::tune::eval::{Variant, Weights};
use gantry_cli::tune::{recheck, HEADER_MARK};

/// The stored results, `(bench, law)`: every law on both benches.
const STORED: &[(&str, &str)] = &[
    ("ideal", "pd"),
    ("ideal", "ccc"),
    ("ideal", "master_slave"),
    ("ideal", "rscr"),
    ("ideal", "arscr"),
    ("ideal", "lqg"),
    ("realistic", "pd"),
    ("realistic", "ccc"),
    ("realistic", "master_slave"),
    ("realistic", "rscr"),
    ("realistic", "arscr"),
    ("realistic", "lqg"),
];

/// Stored results whose tuning did not meet every constraint (their header says so).
const NOT_MET: &[&str] = &[];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn stored_tuned_scenarios_meet_every_constraint() {
    let mut failures = Vec::new();
    for &(bench, law) in STORED {
        {
            let rel = format!("scenarios/tuned/{bench}/{law}.toml");
            let path = root().join(&rel);
            let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{rel}: {e}"));
            assert!(
                text.starts_with(HEADER_MARK),
                "{rel}: not a gantry tune output"
            );
            assert!(
                text.contains(&format!("kind = \"{law}\"")),
                "{rel}: not a {law} scenario"
            );
            assert!(
                root()
                    .join(format!("scenarios/tuned/{bench}/{law}.md"))
                    .exists(),
                "{rel}: its report is missing"
            );
            let (runs, checks) = recheck(
                &path,
                &["s1", "s2"],
                &[Variant::ExtraDelay, Variant::LightSlippery],
                Weights::default(),
            )
            .unwrap_or_else(|e| panic!("{rel}: {e}"));
            assert_eq!(runs.len(), 6, "{rel}");
            let broken: Vec<String> = checks
                .iter()
                .filter(|c| !c.met())
                .map(|c| {
                    format!(
                        "{} ({}): {} > {} {}",
                        c.name, c.case, c.value, c.limit, c.unit
                    )
                })
                .collect();
            let expect_met = !NOT_MET.contains(&rel.as_str());
            let says_met = !text.contains("Every constraint NOT met");
            assert_eq!(says_met, expect_met, "{rel}: header and NOT_MET disagree");
            if expect_met != broken.is_empty() {
                failures.push(format!("{rel}: {broken:?}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
