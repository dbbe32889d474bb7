//! The sixth law in campaigns: a sweep may list `lqg` (it was missing from
//! `CONTROLLER_KINDS`), its runs go through the real scenario engine and finish, and the
//! estimator in front of a controller is swept through the scenario path (`estimator.kind`).

use gantry_campaign::exec::RunOptions;
use gantry_campaign::{run_campaign, Sweep, Table};
use gantry_cli::campaign::CliEngine;

const OPTS: RunOptions = RunOptions {
    shard: None,
    jobs: 1,
    progress: false,
};

fn campaign(text: &str) -> Table {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("base.toml"),
        "[controller]\nkind = \"pd\"\n",
    )
    .unwrap();
    let p = tmp.path().join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    let s = Sweep::load(&p).unwrap_or_else(|e| panic!("{e}"));
    run_campaign(&s, &CliEngine, &OPTS).unwrap_or_else(|e| panic!("{e}"))
}

fn col(t: &Table, name: &str) -> usize {
    t.columns
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {:?}", t.columns))
}

/// Every row ok; the metric cells (everything after `status`) of each row, joined.
fn ok_metrics(t: &Table) -> Vec<String> {
    let st = col(t, "status");
    t.rows
        .iter()
        .map(|(i, cells)| {
            assert_eq!(cells[st], "ok", "run {i}: {cells:?}");
            cells[st + 1..].join(",")
        })
        .collect()
}

#[test]
fn a_sweep_over_lqg_runs() {
    let t = campaign(
        "base = [\"base.toml\"]\ncontrollers = [\"lqg\", \"arscr\"]\nduration_s = 0.2\n\
         [grid]\n\"controller.lqg.bandwidth_hz\" = [[40.0, 40.0], [80.0, 80.0]]\n",
    );
    assert_eq!(t.rows.len(), 4);
    let m = ok_metrics(&t);
    let c = col(&t, "controller");
    let lqg: Vec<&String> = t
        .rows
        .iter()
        .zip(&m)
        .filter(|((_, cells), _)| cells[c] == "lqg")
        .map(|(_, m)| m)
        .collect();
    assert_eq!(lqg.len(), 2);
    // The two bandwidths are two different closed loops, not the same figures twice.
    assert_ne!(lqg[0], lqg[1]);
}

#[test]
fn a_sweep_sets_the_estimator_through_the_scenario_path() {
    let t = campaign(
        "base = [\"base.toml\"]\ncontrollers = [\"arscr\"]\nduration_s = 0.2\n\
         [grid]\n\"estimator.kind\" = [\"sensors\", \"kalman\", \"disturbance\"]\n",
    );
    assert_eq!(t.rows.len(), 3);
    let m = ok_metrics(&t);
    assert_ne!(m[0], m[1]);
    assert_ne!(m[1], m[2]);
}
