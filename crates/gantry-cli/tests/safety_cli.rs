//! `[[fault]]`, `[safety]` and `[homing]` in scenario files, and `gantry home`:
//! bad fault times and values give one located error with exit code 2 and write nothing; a
//! faulted, supervised scenario runs; homing squares a racked start to within the switch
//! tolerance.

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

use gantry_cli::homing::{home, HomingParams};
use gantry_sim::SimConfig;

fn gantry() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gantry"))
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

fn err_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const BASE: &str = "duration_s = 1.0\nreference.kind = \"s1\"\ncontroller.kind = \"pd\"\n";

#[test]
fn bad_fault_entries_give_located_errors_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[&str]); 8] = [
        (
            "[[fault]]\nkind = \"drive-loss\"\ntime_s = -0.5\nside = 1\n",
            &["fault[0].time_s", "-0.5", ":6:"],
        ),
        (
            "[[fault]]\nkind = \"drive-loss\"\ntime_s = 3.0\nside = 1\n",
            &["fault[0].time_s", "beyond the end of the run", ":6:"],
        ),
        (
            "[[fault]]\nkind = \"drive-loss\"\ntime_s = nan\nside = 1\n",
            &["fault[0].time_s", "finite"],
        ),
        (
            "[[fault]]\nkind = \"drive-loss\"\ntime_s = 0.5\nside = 3\n",
            &["fault[0].side", "1 or 2", ":7:"],
        ),
        (
            "[[fault]]\nkind = \"force-limit\"\ntime_s = 0.5\nside = 1\nfraction = 1.5\n",
            &["fault[0].fraction", "1.5", ":8:"],
        ),
        (
            "[[fault]]\nkind = \"payload-loss\"\ntime_s = 0.5\nmass_kg = 9.0\n",
            &["fault[0].mass_kg", "end-effector mass"],
        ),
        (
            "[[fault]]\nkind = \"melt-down\"\ntime_s = 0.5\n",
            &["fault[0].kind", "drive-loss"],
        ),
        (
            "[[fault]]\nkind = \"drive-loss\"\ntime_s = 0.5\nside = 1\n[[fault]]\nkind = \
             \"collision\"\ntime_s = 0.5\nside = 1\nforce_n = 100.0\nduration_s = 0.0\n",
            &["fault[1].duration_s", "> 0"],
        ),
    ];
    for (i, (extra, fragments)) in cases.iter().enumerate() {
        let f = write(
            dir.path(),
            &format!("bad{i}.toml"),
            &format!("{BASE}{extra}"),
        );
        let out = dir.path().join(format!("out{i}"));
        let o = gantry()
            .args(["run", &f, "--out", out.to_str().unwrap(), "-q"])
            .output()
            .unwrap();
        let err = err_of(&o);
        assert_eq!(o.status.code(), Some(2), "case {i}: {err}");
        for frag in *fragments {
            assert!(err.contains(frag), "case {i}: expected {frag:?} in\n{err}");
        }
        assert!(!out.exists(), "case {i}: output written");
    }
}

#[test]
fn bad_safety_and_homing_values_give_located_errors() {
    let dir = tempfile::tempdir().unwrap();
    for (i, (extra, frag)) in [
        (
            "[safety]\nallowed_yaw_rad = -1.0\n",
            "safety.allowed_yaw_rad",
        ),
        ("[safety]\nwarn_skew_m = 0.01\n", "safety.warn_skew_m"),
        ("[safety]\ntrigger = \"later\"\n", "safety.trigger"),
        ("[homing]\ntolerance_m = -1e-5\n", "homing.tolerance_m"),
    ]
    .into_iter()
    .enumerate()
    {
        let f = write(dir.path(), &format!("s{i}.toml"), &format!("{BASE}{extra}"));
        let o = gantry().args(["check", &f]).output().unwrap();
        let err = err_of(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(frag) && err.contains(":5:"), "{frag}: {err}");
    }
}

#[test]
fn a_supervised_drive_loss_scenario_runs() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(
        dir.path(),
        "ok.toml",
        &format!(
            "{BASE}[safety]\n[[fault]]\nkind = \"drive-loss\"\ntime_s = 0.5\nside = 2\n\
             [output]\nfigures = false\nreport = false\n"
        ),
    );
    let out = dir.path().join("out");
    let o = gantry()
        .args(["run", &f, "--out", out.to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", err_of(&o));
    assert!(out.join("log.csv").exists());
}

#[test]
fn homing_squares_a_racked_start_to_within_the_switch_tolerance() {
    let p = HomingParams::default();
    for skew in [2e-3, -1.5e-3] {
        let mut cfg = SimConfig::default();
        cfg.initial.skew_m = skew;
        cfg.initial.x_m = -0.01;
        let r = home(&cfg, p).unwrap();
        assert!(r.done, "homing did not finish");
        assert!((r.skew_start_end_m.0.abs() - skew.abs()).abs() < 1e-12);
        let end = r.skew_start_end_m.1.abs();
        // Tolerance, plus the search travel in one sample on each side and one encoder count.
        let allowance = p.tolerance_m + 2.0 * p.search_speed_mps * cfg.ts_s + 1e-6;
        assert!(end <= allowance, "skew {skew}: end {end} > {allowance}");
        // Both sides end at home (machine coordinates) within the same allowance.
        for x in r.final_x_m {
            assert!((x - p.home_m).abs() <= allowance + p.tolerance_m, "{x}");
        }
    }
}

#[test]
fn gantry_home_writes_its_figure_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(
        dir.path(),
        "home.toml",
        "duration_s = 1.0\ninitial.skew_m = 0.002\ninitial.x_m = -0.01\n[homing]\ntolerance_m = 2e-5\n",
    );
    let out = dir.path().join("home-out");
    let o = gantry()
        .args(["home", &f, "--out", out.to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", err_of(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("skew x1 − x2: start"), "{s}");
    for f in [
        "summary.txt",
        "homing.csv",
        "figures/homing.svg",
        "figures/homing.png",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
}

#[test]
fn homing_rejects_a_start_past_the_switch() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(
        dir.path(),
        "past.toml",
        "duration_s = 1.0\ninitial.x_m = 0.5\n[homing]\n",
    );
    let out = dir.path().join("o");
    let o = gantry()
        .args(["home", &f, "--out", out.to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", err_of(&o));
    assert!(err_of(&o).contains("homing.switch_m[0]"));
    assert!(!out.exists());
}
