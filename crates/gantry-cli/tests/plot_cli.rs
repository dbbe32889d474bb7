//! `gantry plot`: re-plots logs that gantry wrote; bad input (missing log, unknown signal,
//! empty window, bad extension) stops with a message naming it, exit code 2, nothing written.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gantry"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Two short logs (PD and ARSCR on S1) written by `gantry compare` into `dir/cmp/logs`.
fn logs(dir: &Path) -> (String, String) {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = dir.join("cmp");
    let o = run(&[
        "compare",
        repo.join("scenarios/paper/s1-pd.toml").to_str().unwrap(),
        repo.join("scenarios/paper/s1-arscr.toml").to_str().unwrap(),
        "--duration",
        "0.5",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let l = |n: &str| out.join("logs").join(n).to_string_lossy().into_owned();
    (l("paper-s1-pd.csv"), l("paper-s1-arscr.csv"))
}

#[test]
fn plot_overlays_logs_in_controller_colours() {
    let tmp = tempfile::tempdir().unwrap();
    let (pd, arscr) = logs(tmp.path());
    let svg: PathBuf = tmp.path().join("fig/e.svg");
    let o = run(&[
        "plot",
        &pd,
        &arscr,
        "--signals",
        "e_s,e_x_m,u1",
        "--from",
        "0.1",
        "--to",
        "0.4",
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("Wrote "));
    let s = fs::read_to_string(&svg).unwrap();
    assert!(s.contains("paper-s1-pd") && s.contains("paper-s1-arscr"));
    // PD blue and ARSCR red, as in every other figure; the window is the x axis.
    assert!(
        s.contains("#1F77B4") && s.contains("#D62728"),
        "controller colours"
    );
    assert!(s.contains("e_s (µm)") && s.contains("u1 (N)"));
    assert!(
        s.contains(">\n0.4\n<") || s.contains(">0.4<"),
        "axis ends at --to"
    );
    // PNG by the extension.
    let png = tmp.path().join("e.png");
    let o = run(&["plot", &pd, "--out", png.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(&fs::read(&png).unwrap()[1..4], b"PNG");
    assert!(text(&o.stdout).is_empty());
}

#[test]
fn plot_bad_input_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let (pd, _) = logs(tmp.path());
    let out = tmp.path().join("p.svg");
    let o_ = out.to_str().unwrap();
    for (args, says) in [
        (vec!["plot", "missing.csv", "--out", o_], "missing.csv"),
        (
            vec!["plot", &pd, "--signals", "e_q", "--out", o_],
            "no signal \"e_q\"",
        ),
        (
            vec!["plot", &pd, "--from", "3", "--to", "4", "--out", o_],
            "no samples in the window [3, 4] s",
        ),
        (
            vec!["plot", &pd, "--from", "0.3", "--to", "0.1", "--out", o_],
            "--from 0.3 --to 0.1",
        ),
        (vec!["plot", &pd, "--out", "p.pdf"], "p.pdf"),
    ] {
        let o = run(&args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("error: ") && err.contains(says), "{err}");
        assert!(!out.exists() && !Path::new("p.pdf").exists());
    }
    // A CSV that is not a log: the reader's located message.
    let junk = tmp.path().join("junk.csv");
    fs::write(&junk, "a,b\n1,x\n").unwrap();
    let o = run(&["plot", junk.to_str().unwrap(), "--out", o_]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("junk.csv"), "{err}");
    assert!(!out.exists());
}

#[test]
fn plot_and_compare_are_in_the_help() {
    let h = text(&run(&["--help"]).stdout);
    assert!(h.contains("plot") && h.contains("compare"), "{h}");
    let p = text(&run(&["plot", "--help"]).stdout);
    for w in [
        "--signals",
        "--from",
        "--to",
        "--out",
        "out/plot.png",
        "docs/LOGS.md",
    ] {
        assert!(p.contains(w), "{w} missing in plot --help:\n{p}");
    }
    let c = text(&run(&["compare", "--help"]).stdout);
    for w in [
        "SCENARIOS",
        "--out",
        "out/compare",
        "--duration",
        "report.html",
    ] {
        assert!(c.contains(w), "{w} missing in compare --help:\n{c}");
    }
}
