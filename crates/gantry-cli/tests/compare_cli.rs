//! `gantry compare`: several scenario files run side by side into one table, overlays and
//! report; bad input stops with a located message, exit code 2 and nothing written.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gantry"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn repo(p: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(p)
        .to_string_lossy()
        .into_owned()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn compare_writes_table_overlays_and_report() {
    let tmp = tempfile::tempdir().unwrap();
    let out: PathBuf = tmp.path().join("cmp");
    let o = run(&[
        "compare",
        &repo("scenarios/paper/s1-pd.toml"),
        &repo("scenarios/paper/s1-arscr.toml"),
        // The same file twice: its second run gets its own name, nothing is overwritten.
        &repo("scenarios/paper/s1-pd.toml"),
        "--duration",
        "0.4",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    assert!(stdout.lines().all(|l| l.chars().count() <= 100), "{stdout}");
    assert!(stdout.contains("Report: ") && stdout.contains("report.html"));
    for f in [
        "table.md",
        "table.csv",
        "table.txt",
        "report.html",
        "logs/paper-s1-pd.csv",
        "logs/paper-s1-pd-2.csv",
        "logs/paper-s1-arscr.csv",
        "scenarios/paper-s1-pd-2.toml",
        "figures/references.svg",
        "figures/run_paper_s1_arscr.png",
        "figures/compare_s1.svg",
        "figures/compare_s1.png",
        "figures/forces_s1.svg",
        "figures/estimates_s1.svg",
        "figures/lyapunov_s1.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = fs::read_to_string(out.join("table.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "a header and three rows:\n{csv}");
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<h2 id=\"results\">Comparison table</h2>"));
    for n in ["compare_s1", "forces_s1", "run_paper_s1_pd_2"] {
        assert!(
            html.contains(&format!("<li><a href=\"#{n}\">")),
            "{n} not in the figure index"
        );
        assert!(html.contains(&format!("<figure id=\"{n}\">")));
    }
    // Two runs of one controller: one colour family, told apart by the scenario name.
    let svg = fs::read_to_string(out.join("figures/compare_s1.svg")).unwrap();
    assert!(
        svg.contains("PD · paper-s1-pd-2"),
        "legend names the second PD run"
    );
    assert!(svg.matches("PD · paper-s1-pd").count() > svg.matches("PD · paper-s1-pd-2").count());
    // The same scenario twice gives the same curves, and the figure says so.
    assert!(svg.contains("coincides with"));
    // Two laws of the paper's four on S1: no verdict is claimed.
    assert!(html.contains("No reference has all four controllers"));
}

#[test]
fn compare_bad_input_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("cmp");
    let bad = tmp.path().join("bad.toml");
    fs::write(&bad, "duration_s = -1\n").unwrap();
    for args in [
        vec![
            repo("scenarios/paper/s1-pd.toml"),
            "missing.toml".to_string(),
        ],
        vec![
            repo("scenarios/paper/s1-pd.toml"),
            bad.display().to_string(),
        ],
    ] {
        let mut a = vec!["compare".to_string()];
        a.extend(args);
        a.extend(["--out".to_string(), out.display().to_string()]);
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = run(&refs);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.starts_with("error: "), "{err}");
        assert!(
            err.contains("missing.toml") || err.contains("bad.toml"),
            "{err}"
        );
        assert!(!out.exists(), "nothing is written on bad input");
        assert!(text(&o.stdout).is_empty());
    }
}
