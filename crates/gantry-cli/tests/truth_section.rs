//! The `[truth]` scenario section: presets, switching effects on and off, located errors.

use std::path::Path;

use gantry_cli::scenario::{load_str, Overrides};
use gantry_sim::truth::FrictionModel;

const BASE: &str = "[reference]\nkind = \"s1\"\n[controller]\nkind = \"pd\"\n";

fn load(extra: &str) -> Result<gantry_cli::scenario::Scenario, Box<gantry_cli::diag::Diagnostic>> {
    let src = format!("{BASE}{extra}");
    load_str("t.toml", "t", &src, Path::new("."), Overrides::default())
}

#[test]
fn no_truth_section_is_todays_plant_and_realistic_switches_everything_on() {
    assert!(load("").unwrap().sim.truth.is_off());
    let r = load("[truth]\npreset = \"realistic\"\n").unwrap().sim.truth;
    assert_eq!(r, gantry_sim::TruthConfig::realistic());
    assert!(r.beam.bending.is_some() && r.beam.torsion.is_some());
}

#[test]
fn sub_tables_switch_one_effect_on_or_off() {
    let t = load("[truth.friction]\nbreakaway_ratio = 1.5\n")
        .unwrap()
        .sim
        .truth;
    match t.friction {
        FrictionModel::Stiction(s) => assert_eq!(s.breakaway_ratio, 1.5),
        FrictionModel::Smooth => panic!("stiction expected"),
    }
    assert!(t.beam.is_off() && t.drive.is_off());
    let t = load("[truth]\npreset = \"realistic\"\n[truth.beam.torsion]\nenabled = false\n")
        .unwrap()
        .sim
        .truth;
    assert!(t.beam.torsion.is_none() && t.beam.bending.is_some());
    let t = load("[truth.drive]\ncurrent_loop = false\n")
        .unwrap()
        .sim
        .truth;
    assert_eq!(t.drive.current_bandwidth_hz, None);
}

#[test]
fn bad_values_and_unknown_keys_are_located() {
    let e = load("[truth.friction]\nbreakaway_ratio = 0.5\n").unwrap_err();
    assert_eq!(
        e.field.as_deref(),
        Some("truth.friction.breakaway_ratio"),
        "{e:?}"
    );
    assert!(e.message.contains("0.5"), "{}", e.message);
    let span = e.span.clone().expect("located");
    let src = format!("{BASE}[truth.friction]\nbreakaway_ratio = 0.5\n");
    assert!(src[span].contains("0.5"));
    let e = load("[truth.drive.ripple]\namplitude = 1.5\n").unwrap_err();
    assert_eq!(
        e.field.as_deref(),
        Some("truth.drive.ripple.amplitude"),
        "{e:?}"
    );
    let e = load("[truth.disturbances.base]\nstd_mps = 1.0\n").unwrap_err();
    assert!(e.message.contains("std_mps"), "{}", e.message);
    assert!(e.span.is_some(), "unknown key not located: {e:?}");
}
