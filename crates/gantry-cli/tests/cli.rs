//! Tests that run the `gantry` binary: help texts, the example, every scenario file, the paper
//! job and its outputs, and every kind of bad input (exit code 2, one located message, nothing
//! written) and a diverging run (exit code 1, partial log kept).

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn gantry() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gantry"))
}

fn run(args: &[&str]) -> Output {
    gantry().args(args).output().expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Writes `text` to `name` in `dir` and returns the path as a string.
fn scenario(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// Asserts a bad-input failure: exit code 2, an `error:` message naming the file (and the
/// given fragments), nothing on stdout and no output folder (or staging leftovers).
fn assert_bad_input(o: &Output, out_parent: &Path, fragments: &[&str]) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert_eq!(err.matches("error:").count(), 1, "one message: {err}");
    for f in fragments {
        assert!(err.contains(f), "expected {f:?} in:\n{err}");
    }
    assert!(stdout(o).is_empty(), "stdout: {}", stdout(o));
    let left: Vec<String> = fs::read_dir(out_parent)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.ends_with(".toml") && !n.ends_with(".csv"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    err
}

#[test]
fn help_is_complete_for_every_subcommand() {
    let o = run(&["--help"]);
    assert!(o.status.success());
    let h = stdout(&o);
    for w in [
        "paper",
        "run",
        "check",
        "example",
        "identify",
        "Exit codes",
        "2 bad input",
    ] {
        assert!(h.contains(w), "{w} missing in --help:\n{h}");
    }
    for (sub, words) in [
        (
            "paper",
            &[
                "--out",
                "--jobs",
                "--quiet",
                "--duration",
                "out/paper",
                "report.html",
            ][..],
        ),
        (
            "run",
            &[
                "SCENARIO",
                "--out",
                "out/<scenario name>",
                "--duration",
                "log.csv",
            ][..],
        ),
        ("check", &["SCENARIOS", "line, column"][..]),
        (
            "identify",
            &[
                "LOG",
                "--columns",
                "time=t,x1=x1_meas",
                "--out",
                "identified.toml",
                "Exit code 2",
            ][..],
        ),
        ("example", &["every field"][..]),
    ] {
        let o = run(&[sub, "--help"]);
        assert!(o.status.success(), "{sub} --help failed");
        let h = stdout(&o);
        for w in words {
            assert!(h.contains(w), "{w} missing in `{sub} --help`:\n{h}");
        }
    }
    // A usage error is bad input too.
    assert_eq!(run(&["paper", "--jobs", "x"]).status.code(), Some(2));
    assert_eq!(run(&["frobnicate"]).status.code(), Some(2));
}

#[test]
fn example_is_a_valid_scenario_listing_every_field() {
    let o = run(&["example"]);
    assert!(o.status.success());
    let text = stdout(&o);
    let dir = tempfile::tempdir().unwrap();
    let p = scenario(dir.path(), "example.toml", &text);
    let c = run(&["check", &p]);
    assert!(c.status.success(), "{}", stderr(&c));
    assert!(stdout(&c).starts_with("ok: "), "{}", stdout(&c));
    assert!(
        stderr(&c).is_empty(),
        "example must load without notes: {}",
        stderr(&c)
    );

    // Every key the schema accepts appears in the example (active or in a commented line):
    // ask the parser for the expected keys of each table by feeding it an unknown one.
    let tables = [
        "",
        "plant",
        "sim",
        "sensors",
        "actuators",
        "controller",
        "controller.pd",
        "controller.ccc",
        "controller.master_slave",
        "controller.rscr",
        "controller.arscr",
        "controller.open_loop",
        "controller.lqg",
        "controller.guard",
        "estimator",
        "reference",
        "end_effector",
        "disturbance",
        "disturbance.motor1",
        "initial",
        "sanity",
        "output",
        "truth",
        "truth.friction",
        "truth.beam",
        "truth.beam.bending",
        "truth.drive",
        "truth.drive.ripple",
        "truth.disturbances",
        "truth.disturbances.cable",
        "truth.disturbances.base",
        "truth.disturbances.payload",
        "truth.interpolation",
    ];
    for t in tables {
        let probe = if t.is_empty() {
            "zz_probe = 1\n".to_string()
        } else {
            format!("[{t}]\nzz_probe = 1\n")
        };
        let prefix = if t.is_empty() {
            String::new()
        } else {
            format!("{t}.")
        };
        let e = gantry_cli::scenario::load_str(
            "probe.toml",
            "probe",
            &probe,
            Path::new("."),
            Default::default(),
        )
        .expect_err("an unknown key is rejected");
        let (word, expected) = gantry_cli::suggest::parse_unknown(&e.message)
            .unwrap_or_else(|| panic!("unexpected message for [{t}]: {}", e.message));
        assert_eq!(word, "zz_probe");
        assert!(!expected.is_empty(), "[{t}]");
        for key in expected {
            let active = format!("\n{key} =");
            let commented = format!("# {key} =");
            let table = format!("[{prefix}{key}]");
            let inline = format!("{key} = {{");
            let parent = format!("[{prefix}{key}.");
            assert!(
                text.contains(&active)
                    || text.contains(&commented)
                    || text.contains(&table)
                    || text.contains(&inline)
                    || text.contains(&parent),
                "`{key}` of [{t}] is not documented in `gantry example`"
            );
        }
    }
}

#[test]
fn every_scenario_file_checks_and_runs() {
    let dir = tempfile::tempdir().unwrap();
    let mut files: Vec<PathBuf> = Vec::new();
    for sub in ["scenarios", "scenarios/paper", "scenarios/identification"] {
        for e in fs::read_dir(repo_root().join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    files.sort();
    assert!(files.len() >= 13, "paper runs + others: {files:?}");
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for needed in [
        "moving-end-effector.toml",
        "identification-chirp.toml",
        "disturbance-step.toml",
        "s1-arscr.toml",
        "s2-pd.toml",
    ] {
        assert!(names.iter().any(|n| n == needed), "{needed} missing");
    }
    let args: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    let mut check = vec!["check", "--quiet"];
    check.extend(args.iter().map(String::as_str));
    let c = run(&check);
    assert!(c.status.success(), "{}", stderr(&c));
    assert_eq!(
        stdout(&c).lines().filter(|l| l.starts_with("ok: ")).count(),
        files.len()
    );

    for f in &files {
        let stem = f.file_stem().unwrap().to_string_lossy().into_owned();
        let out = dir.path().join(&stem);
        let o = run(&[
            "run",
            &f.display().to_string(),
            "--out",
            &out.display().to_string(),
            "--duration",
            "1.5",
            "--quiet",
        ]);
        assert!(o.status.success(), "{stem}: {}", stderr(&o));
        for file in [
            "log.csv",
            "table.md",
            "table.csv",
            "report.html",
            "scenario.toml",
        ] {
            assert!(out.join(file).is_file(), "{stem}: {file} missing");
        }
        let log = fs::read_to_string(out.join("log.csv")).unwrap();
        // 1.5 s at 0.5 ms: 3001 samples plus the header.
        assert_eq!(log.lines().count(), 3002, "{stem}");
        assert!(log.starts_with("t_s,x1_m,x2_m,x_m,theta_rad,h_m"), "{stem}");
        let pngs = fs::read_dir(out.join("figures"))
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .path()
                    .extension()
                    .is_some_and(|x| x == "png")
            })
            .count();
        assert!(pngs >= 2, "{stem}: {pngs} PNGs");
    }
}

#[test]
fn paper_writes_table_verdict_figures_and_a_self_contained_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    let o = run(&["paper", "--out", &out.display().to_string(), "--jobs", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Piped: no progress bar; stderr holds at most the warning about placeholder tuned files.
    for l in stderr(&o).lines() {
        assert!(
            l.starts_with("warning: PROVISIONAL tuned gains"),
            "stderr: {l}"
        );
    }
    let s = stdout(&o);
    for c in [
        "PD",
        "CCC",
        "Master-slave",
        "RSCR",
        "ARSCR",
        "LQG (not in paper)",
        "ss e_s RMS",
        "peak |u|",
        "Table 1 — the paper's gains as printed",
        "Table 2 — every law fairly tuned",
        "LQG (not in paper) vs ARSCR",
    ] {
        assert!(s.contains(c), "{c} missing:\n{s}");
    }
    for l in s.lines() {
        assert!(
            l.chars().count() <= 100,
            "{} columns: {l}",
            l.chars().count()
        );
    }
    assert_eq!(
        s.lines()
            .filter(|l| l.contains("HOLDS") || l.contains("DOES NOT HOLD"))
            .count(),
        12,
        "three claims on S1 and S2, for both tables:\n{s}"
    );
    let last = s.lines().last().unwrap();
    let report = last.strip_prefix("Report: ").expect(last);
    assert!(
        Path::new(report).is_absolute() && Path::new(report).is_file(),
        "{last}"
    );
    for f in [
        "table.md",
        "table.csv",
        "table-tuned.md",
        "table-tuned.csv",
        "table.txt",
        "report.html",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    for f in ["table.md", "table-tuned.md"] {
        let md = fs::read_to_string(out.join(f)).unwrap();
        assert_eq!(
            md.lines().count(),
            14,
            "{f}: header, rule and 12 rows:\n{md}"
        );
        assert!(md.contains("| LQG (not in paper) |"), "{md}");
    }
    let csv = fs::read_to_string(out.join("table.csv")).unwrap();
    assert!(csv.starts_with("run,reference,controller,es_max_um"));
    for run in ["s1", "s2"] {
        for c in ["pd", "ccc", "master_slave", "rscr", "arscr", "lqg"] {
            let log = out.join(format!("logs/paper-{run}-{c}.csv"));
            let n = fs::read_to_string(&log).unwrap().lines().count();
            assert_eq!(n, 40_002, "{}", log.display());
        }
    }
    for fig in [
        "fig04_references",
        "fig05_s1_pd",
        "fig06_s1_ccc",
        "fig07_s1_rscr",
        "fig08_s1_arscr",
        "fig09_s2_pd",
        "fig10_s2_ccc",
        "fig11_s2_arscr",
        "fig12_forces_s1",
        "fig13_forces_s2",
        "compare_s1",
        "compare_s2",
        "estimates_s1",
        "estimates_s2",
        "lyapunov_s1",
        "lyapunov_s2",
        "run_s1_lqg",
        "run_s2_master_slave",
    ] {
        let png = fs::read(out.join(format!("figures/{fig}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{fig}");
        let svg = fs::read_to_string(out.join(format!("figures/{fig}.svg"))).unwrap();
        assert!(svg.contains("t (s)"), "{fig}: axis label");
    }
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.matches("<svg").count() >= 16);
    for needle in ["src=\"http", "href=\"http", "<link", "<script src"] {
        assert!(!html.contains(needle), "external resource {needle}");
    }
    for needle in [
        "Verdict",
        "K1 (1/s)",
        "Γ (diag)",
        "β (–)",
        "paper_true_bench",
        "Table 2 — every law fairly tuned",
        "LQG (not in paper) against ARSCR",
    ] {
        assert!(html.contains(needle), "{needle} missing in the report");
    }
    let leftovers: Vec<_> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "{leftovers:?}");
}

#[test]
fn bad_input_missing_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nope.toml");
    let o = run(&[
        "run",
        &p.display().to_string(),
        "--out",
        &dir.path().join("o").display().to_string(),
    ]);
    assert_bad_input(&o, dir.path(), &["nope.toml", "cannot read scenario file"]);
    let o = run(&["check", &p.display().to_string()]);
    assert_bad_input(&o, dir.path(), &["nope.toml"]);
}

#[test]
fn bad_input_malformed_toml() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario(
        dir.path(),
        "bad.toml",
        "duration_s = 5\n[plant\nm1_kg = 3\n",
    );
    let out = dir.path().join("o").display().to_string();
    let o = run(&["run", &p, "--out", &out]);
    assert_bad_input(&o, dir.path(), &["bad.toml:2:"]);
}

#[test]
fn bad_input_unknown_key_suggests_the_near_match() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario(dir.path(), "typo.toml", "duraton_s = 5\n");
    let o = run(&["check", &p]);
    let e = assert_bad_input(
        &o,
        dir.path(),
        &["typo.toml:1:1", "duraton_s", "did you mean `duration_s`?"],
    );
    assert!(e.contains("1 | duraton_s = 5"), "snippet: {e}");

    let p = scenario(
        dir.path(),
        "typo2.toml",
        "[controller]\nkind = \"arscr\"\n[controller.arscr]\nk1_per_s = [200, 180]\nepsilon = 0.1\n",
    );
    let o = run(&["check", &p]);
    assert_bad_input(
        &o,
        dir.path(),
        &["typo2.toml:5:1", "`epsilon`", "did you mean `epsilon_w`?"],
    );

    let p = scenario(
        dir.path(),
        "typo3.toml",
        "[controller]\nkind = \"arscrr\"\n",
    );
    let o = run(&["check", &p]);
    assert_bad_input(
        &o,
        dir.path(),
        &["typo3.toml:2:8", "arscrr", "did you mean `arscr`?"],
    );

    let p = scenario(
        dir.path(),
        "typo4.toml",
        "[reference]\nkind = \"sine\"\nfrequncy_hz = 2\n",
    );
    let o = run(&["check", &p]);
    assert_bad_input(
        &o,
        dir.path(),
        &["typo4.toml:3:1", "did you mean `frequency_hz`?"],
    );
}

#[test]
fn bad_input_wrong_type() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario(dir.path(), "type.toml", "duration_s = \"long\"\n");
    let o = run(&["check", &p]);
    assert_bad_input(
        &o,
        dir.path(),
        &["type.toml:1:14", "invalid type", "\"long\""],
    );
    let p = scenario(
        dir.path(),
        "type2.toml",
        "[actuators]\npeak_force_n = [4000, \"x\"]\n",
    );
    let o = run(&["check", &p]);
    assert_bad_input(&o, dir.path(), &["type2.toml:2:23"]);
}

#[test]
fn bad_input_out_of_range_and_non_finite() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o").display().to_string();
    let p = scenario(dir.path(), "range.toml", "[plant]\nm1_kg = -3.0\n");
    let o = run(&["run", &p, "--out", &out]);
    assert_bad_input(
        &o,
        dir.path(),
        &["range.toml:2:9", "plant.m1_kg = -3", "must be > 0"],
    );

    let p = scenario(dir.path(), "nan.toml", "[plant]\nkr_nm_per_rad = nan\n");
    let o = run(&["run", &p, "--out", &out]);
    assert_bad_input(
        &o,
        dir.path(),
        &["nan.toml:2:17", "plant.kr_nm_per_rad = NaN", "finite"],
    );

    let p = scenario(dir.path(), "inf.toml", "duration_s = inf\n");
    let o = run(&["check", &p]);
    assert_bad_input(&o, dir.path(), &["inf.toml:1:14", "duration_s = inf"]);

    let p = scenario(
        dir.path(),
        "gain.toml",
        "[controller]\nkind = \"ccc\"\n[controller.ccc]\nbeta = -0.5\n",
    );
    let o = run(&["check", &p]);
    assert_bad_input(
        &o,
        dir.path(),
        &["gain.toml:4:8", "controller.ccc.beta = -0.5"],
    );

    let p = scenario(
        dir.path(),
        "cut.toml",
        "[actuators]\npeak_force_n = [4000, 0]\n",
    );
    let o = run(&["check", &p]);
    assert_bad_input(
        &o,
        dir.path(),
        &["cut.toml:2:23", "actuators.peak_force_n[1] = 0"],
    );
}

#[test]
fn bad_input_inconsistent_combinations() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o").display().to_string();
    let p = scenario(
        dir.path(),
        "bounds.toml",
        "[controller.arscr]\nxi_min = [25, 25, 6, 1.5, 40, 40, 20, 20, 8000]\n",
    );
    let o = run(&["run", &p, "--out", &out]);
    assert_bad_input(
        &o,
        dir.path(),
        &[
            "bounds.toml:2:19",
            "controller.arscr.xi_min[2] = 6",
            "ξmin must not exceed ξmax",
            "xi_max[2] = 5",
        ],
    );

    let p = scenario(
        dir.path(),
        "window.toml",
        "duration_s = 5\n[output]\nsteady_window_s = [2, 8]\n",
    );
    let o = run(&["run", &p, "--out", &out]);
    assert_bad_input(
        &o,
        dir.path(),
        &[
            "window.toml:3:23",
            "output.steady_window_s[1] = 8",
            "after the run",
        ],
    );

    let p = scenario(
        dir.path(),
        "kind.toml",
        "[reference]\nkind = \"constant\"\namplitude_m = 0.1\n",
    );
    let o = run(&["check", &p]);
    assert_bad_input(
        &o,
        dir.path(),
        &["kind.toml:3:15", "does not apply", "position_m"],
    );

    let p = scenario(dir.path(), "h.toml", "[initial]\nh_m = 0.2\n");
    let o = run(&["check", &p]);
    assert_bad_input(
        &o,
        dir.path(),
        &[
            "h.toml:2:7",
            "initial.h_m = 0.2",
            "end_effector.kind = \"force\"",
        ],
    );

    let p = scenario(
        dir.path(),
        "xi0.toml",
        "[controller.arscr]\nxi0 = [40, 28, 4.46, 2.14, 73.03, 70.95, 50, 65.4, 11133.4]\n",
    );
    let o = run(&["check", &p]);
    assert_bad_input(
        &o,
        dir.path(),
        &["xi0.toml:2:8", "controller.arscr.xi0[0] = 40"],
    );
}

#[test]
fn bad_input_guard_threshold() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o").display().to_string();
    let p = scenario(
        dir.path(),
        "guard.toml",
        "[controller]\nkind = \"pd\"\n[controller.guard]\nmax_speed_mps = 5.0\nmax_skew_m = -1\n",
    );
    let o = run(&["run", &p, "--out", &out]);
    assert_bad_input(
        &o,
        dir.path(),
        &[
            "guard.toml:5:14",
            "controller.guard.max_skew_m = -1",
            "must be > 0",
        ],
    );
    let o = run(&["check", &p]);
    assert_bad_input(
        &o,
        dir.path(),
        &["guard.toml:5:14", "controller.guard.max_skew_m"],
    );
}

#[test]
fn bad_options_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario(dir.path(), "ok.toml", "duration_s = 1\n");
    let out = dir.path().join("o").display().to_string();
    let o = run(&["run", &p, "--out", &out, "--duration", "-1"]);
    assert_bad_input(&o, dir.path(), &["--duration -1"]);
    let o = run(&["paper", "--out", &out, "--jobs", "0"]);
    assert_bad_input(&o, dir.path(), &["--jobs"]);
    let o = run(&["run", &p, "--out", &p]);
    assert_bad_input(&o, dir.path(), &["ok.toml exists and is not a folder"]);
}

#[test]
fn divergence_exits_1_and_keeps_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario(
        dir.path(),
        "runaway.toml",
        "name = \"runaway\"\nduration_s = 5\n[controller]\nkind = \"open_loop\"\n\
         [controller.open_loop]\nmotor1 = { kind = \"constant\", force_n = 4000 }\n\
         motor2 = { kind = \"constant\", force_n = 4000 }\n",
    );
    let out = dir.path().join("o");
    let o = run(&["run", &p, "--out", &out.display().to_string(), "--quiet"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("runaway diverged"), "{err}");
    assert!(err.contains(" at t = "), "{err}");
    let log = fs::read_to_string(out.join("log.csv")).expect("the partial log is written");
    let rows = log.lines().count() - 1;
    assert!(rows > 10 && rows < 10_001, "{rows} rows: stopped early");
    let table = fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("diverged at"), "{table}");
}

#[test]
fn log_format_none_writes_no_log_and_keeps_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let p = scenario(
        dir.path(),
        "a.toml",
        "duration_s = 0.2\ncontroller.kind = \"pd\"\n[output]\nfigures = false\n",
    );
    let o = run(&[
        "run",
        &p,
        "--out",
        &out.display().to_string(),
        "--log-format",
        "none",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!out.join("log.csv").exists());
    assert!(out.join("table.md").is_file());
    let o = run(&[
        "run",
        &p,
        "--out",
        &out.display().to_string(),
        "--log-format",
        "xml",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn rerun_replaces_its_own_output_folder_but_not_a_users_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let p = scenario(
        dir.path(),
        "a.toml",
        "duration_s = 0.5\ncontroller.kind = \"pd\"\n[output]\nfigures = false\n",
    );
    let o = run(&["run", &p, "--out", &out.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["run", &p, "--out", &out.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    fs::write(out.join("mine.txt"), "x").unwrap();
    let o = run(&["run", &p, "--out", &out.display().to_string()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("mine.txt"), "{}", stderr(&o));
    assert_eq!(fs::read_to_string(out.join("mine.txt")).unwrap(), "x");
    fs::remove_file(out.join("mine.txt")).unwrap();
    assert!(out.join("log.csv").exists());
    assert!(!out.join("figures").exists(), "figures = false");
    let names: Vec<_> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "a.toml and o only: {names:?}");
}

/// A synthetic log in gantry's column names: `rows` samples at 1 kHz of a moving stage;
/// `edit(k, fields)` may change row `k`'s fields (t, x1_meas, x2_meas, u1, u2, h).
fn ident_log(
    dir: &Path,
    name: &str,
    rows: usize,
    edit: impl Fn(usize, &mut Vec<String>),
) -> String {
    let mut s = String::from("t,x1_meas,x2_meas,u1,u2,h\n");
    for k in 0..rows {
        let t = k as f64 * 1e-3;
        let x = 0.1 * (2.0 * std::f64::consts::PI * t).sin();
        let mut f = vec![
            format!("{t}"),
            format!("{x}"),
            format!("{}", x + 1e-5),
            format!("{}", 500.0 * x),
            format!("{}", 450.0 * x),
            "0.1".to_string(),
        ];
        edit(k, &mut f);
        s.push_str(&f.join(","));
        s.push('\n');
    }
    let p = dir.join(name);
    fs::write(&p, s).unwrap();
    p.display().to_string()
}

#[test]
fn identify_bad_logs_exit_2_with_a_located_message_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out").display().to_string();
    let cases: Vec<(String, Vec<&str>, Vec<String>)> = vec![
        (
            ident_log(dir.path(), "nan.csv", 3000, |k, f| {
                if k == 10 {
                    f[1] = "NaN".into()
                }
            }),
            vec![],
            vec![":12: column `x1_meas` = NaN: must be a finite number".into()],
        ),
        (
            ident_log(dir.path(), "back.csv", 3000, |k, f| {
                if k == 100 {
                    f[0] = "0.05".into()
                }
            }),
            vec![],
            vec![":102: column `t` = 0.05: time must increase strictly".into()],
        ),
        (
            ident_log(dir.path(), "short.csv", 150, |_, _| {}),
            vec![],
            vec!["too short: 150 samples".into()],
        ),
        (
            ident_log(dir.path(), "still.csv", 3000, |_, f| {
                f[1] = "0.2".into();
                f[2] = "0.2".into();
                f[3] = "5".into();
            }),
            vec![],
            vec!["column `u1`".into(), "no excitation".into()],
        ),
        (
            ident_log(dir.path(), "named.csv", 3000, |_, _| {}),
            vec!["--columns", "x2=enc2"],
            vec![":1: column `enc2`: missing column for `x2`".into()],
        ),
        (
            ident_log(dir.path(), "badmap.csv", 3000, |_, _| {}),
            vec!["--columns", "speed=v"],
            vec!["unknown key `speed`".into()],
        ),
    ];
    for (file, extra, fragments) in &cases {
        let mut args = vec!["identify", file.as_str(), "--out", out.as_str()];
        args.extend(extra.iter().copied());
        let o = run(&args);
        let mut frags: Vec<&str> = fragments.iter().map(String::as_str).collect();
        if !extra.contains(&"speed=v") {
            frags.push(file.as_str());
        }
        assert_bad_input(&o, dir.path(), &frags);
    }
    let missing = dir.path().join("nope.csv").display().to_string();
    let o = run(&["identify", &missing, "--out", &out]);
    assert_bad_input(&o, dir.path(), &["nope.csv", "cannot open the log"]);
}

#[test]
fn identify_a_simulated_log_writes_a_checked_scenario_report_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    let sc = repo_root().join("scenarios/identification/closed-loop-sine.toml");
    let o = run(&[
        "run",
        &sc.display().to_string(),
        "--out",
        &sim.display().to_string(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("ident");
    let o = run(&[
        "identify",
        &sim.join("log.csv").display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("not identified: mb"), "{text}");
    for f in [
        "identified.toml",
        "report.md",
        "estimates.csv",
        "figures/validation.svg",
        "figures/bode.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let report = fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## Not determined by this log"), "{report}");
    assert!(report.contains("Condition number"), "{report}");
    // The snippet is a valid scenario whose ARSCR bounds contain the true bench's A1 = 180 N.
    let snippet = out.join("identified.toml").display().to_string();
    let c = run(&["check", &snippet]);
    assert!(c.status.success(), "{}", stderr(&c));
    let toml = fs::read_to_string(out.join("identified.toml")).unwrap();
    let row = |key: &str| -> Vec<f64> {
        let line = toml.lines().find(|l| l.starts_with(key)).unwrap();
        let list = line.split('[').nth(1).unwrap().trim_end_matches(']');
        list.split(',').map(|v| v.trim().parse().unwrap()).collect()
    };
    let (lo, hi) = (row("xi_min"), row("xi_max"));
    assert!(
        lo[6] <= 180.0 && 180.0 <= hi[6],
        "A1 bounds [{}, {}]",
        lo[6],
        hi[6]
    );
    assert!(
        hi[6] - lo[6] < 0.5 * (450.0 - 20.0),
        "tighter than the paper's A1 bounds"
    );
}

/// `gantry example --identification [NAME]` prints the scenarios of `scenarios/identification/`
/// byte for byte, each a valid scenario; `list` names them; an unknown name is bad input.
#[test]
fn example_identification_prints_the_identification_scenarios() {
    let dir = tempfile::tempdir().unwrap();
    for (args, file) in [
        (vec!["example", "--identification"], "closed-loop-sine.toml"),
        (
            vec!["example", "--identification", "open-loop-skew-chirp"],
            "open-loop-skew-chirp.toml",
        ),
    ] {
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let want =
            fs::read_to_string(repo_root().join("scenarios/identification").join(file)).unwrap();
        assert_eq!(stdout(&o).trim_end(), want.trim_end(), "{file}");
        let p = scenario(dir.path(), file, &stdout(&o));
        let c = run(&["check", &p]);
        assert!(c.status.success(), "{file}: {}", stderr(&c));
    }
    let o = run(&["example", "--identification", "list"]);
    assert!(o.status.success());
    let text = stdout(&o);
    for name in ["closed-loop-sine", "open-loop-skew-chirp", "SkewDither"] {
        assert!(text.contains(name), "{text}");
    }
    let o = run(&["example", "--identification", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown experiment"), "{}", stderr(&o));
}
