//! `gantry paper --monte-carlo N` and the tuned-gains files, through the binary: determinism
//! for a seed, memory that does not grow with N, located errors for a bad N or tuned file.

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

fn gantry() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gantry"))
}

fn run(args: &[&str]) -> Output {
    gantry().args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn mc(out: &Path, n: &str, seed: &str, extra: &[&str]) -> Output {
    let out = out.display().to_string();
    let mut a = vec![
        "paper",
        "--monte-carlo",
        n,
        "--seed",
        seed,
        "--duration",
        "0.2",
        "--out",
        &out,
        "-q",
    ];
    a.extend_from_slice(extra);
    run(&a)
}

#[test]
fn monte_carlo_is_deterministic_for_a_seed() {
    let d = tempfile::tempdir().unwrap();
    let (a, b, c) = (d.path().join("a"), d.path().join("b"), d.path().join("c"));
    let oa = mc(&a, "2", "7", &["--jobs", "2"]);
    assert!(oa.status.success(), "{}", stderr(&oa));
    let ob = mc(&b, "2", "7", &["--jobs", "1"]);
    assert!(ob.status.success(), "{}", stderr(&ob));
    let oc = mc(&c, "2", "8", &[]);
    assert!(oc.status.success(), "{}", stderr(&oc));
    let csv_a = fs::read_to_string(a.join("monte_carlo.csv")).unwrap();
    let csv_b = fs::read_to_string(b.join("monte_carlo.csv")).unwrap();
    let csv_c = fs::read_to_string(c.join("monte_carlo.csv")).unwrap();
    assert_eq!(csv_a, csv_b, "same seed, other thread count: same table");
    assert_ne!(csv_a, csv_c, "another seed draws other plants");
    // One row per run: 2 draws × 6 laws × 2 references, with the drawn values and metrics.
    assert_eq!(csv_a.lines().count(), 1 + 24, "{csv_a}");
    let head = csv_a.lines().next().unwrap();
    for col in [
        "draw",
        "plant.m1_kg",
        "plant.coulomb_n[0]",
        "end_effector.position_m",
        "sensors.noise_std_m",
        "ss_e_s_rms_m",
        "ss_e_x_rms_m",
    ] {
        assert!(head.split(',').any(|c| c == col), "{col} missing: {head}");
    }
    // Paired: draw k is the same plant for every law (the drawn cells match across bases).
    let rows: Vec<Vec<&str>> = csv_a
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let m1 = head.split(',').position(|c| c == "plant.m1_kg").unwrap();
    for r in &rows {
        let draw: usize = r[2].parse().unwrap();
        assert_eq!(r[m1], rows[draw][m1], "{r:?}");
    }
    let s = stdout(&oa);
    assert!(
        s.contains("LQG (not in paper)") && s.contains("ARSCR is best"),
        "{s}"
    );
    assert!(s.lines().all(|l| l.chars().count() <= 100), "{s}");
    let last = s.lines().last().unwrap();
    assert!(
        last.starts_with("Report: /") && last.ends_with("report.html"),
        "{last}"
    );
    for f in [
        "monte_carlo_summary.md",
        "monte_carlo_summary.csv",
        "figures/monte_carlo.svg",
        "figures/monte_carlo.png",
        "monte_carlo.sweep.toml",
        "scenarios/mc-s2-lqg.toml",
        "report.html",
    ] {
        assert!(a.join(f).is_file(), "{f}");
    }
    let md = fs::read_to_string(a.join("monte_carlo_summary.md")).unwrap();
    assert_eq!(
        md.matches("| S1 |").count(),
        6 + 4,
        "6 laws + 3 claims + LQG line:\n{md}"
    );
}

/// Peak resident memory of one command, kB (GNU time's `%M`).
fn peak_kb(args: &[&str]) -> u64 {
    let o = Command::new("/usr/bin/time")
        .arg("-f")
        .arg("PEAK_KB=%M")
        .arg(env!("CARGO_BIN_EXE_gantry"))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    e.lines()
        .find_map(|l| l.strip_prefix("PEAK_KB="))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no peak in {e}"))
}

#[test]
fn monte_carlo_memory_does_not_grow_with_draws() {
    let d = tempfile::tempdir().unwrap();
    let peak = |n: &str, name: &str| {
        let out = d.path().join(name).display().to_string();
        peak_kb(&[
            "paper",
            "--monte-carlo",
            n,
            "--bench",
            "ideal",
            "--duration",
            "0.5",
            "--jobs",
            "2",
            "-q",
            "--out",
            &out,
        ])
    };
    let (small, large) = (peak("2", "two"), peak("12", "twelve"));
    // Keeping the logs would cost 120 more runs × 1001 samples × ~480 B ≈ 58 MB.
    assert!(
        large < small + 20_000,
        "peak {large} kB for 12 draws vs {small} kB for 2: memory grows with N"
    );
}

#[test]
fn monte_carlo_bad_n_is_refused_with_the_option_named() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("mc");
    for n in ["0", "100001"] {
        let o = mc(&out, n, "1", &[]);
        assert_eq!(o.status.code(), Some(2), "{n}");
        assert!(
            stderr(&o).contains(&format!("--monte-carlo {n}")),
            "{}",
            stderr(&o)
        );
        assert!(!out.exists(), "nothing written for {n}");
    }
    let o = mc(&out, "x", "1", &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--monte-carlo"), "{}", stderr(&o));
    // --seed belongs to --monte-carlo.
    let o = run(&["paper", "--seed", "3", "--out", &out.display().to_string()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists());
}

#[test]
fn paper_with_a_missing_or_invalid_tuned_file_is_a_located_error() {
    let d = tempfile::tempdir().unwrap();
    let tuned = d.path().join("tuned");
    fs::create_dir_all(tuned.join("realistic")).unwrap();
    let out = d.path().join("p").display().to_string();
    let t = tuned.display().to_string();
    let o = run(&["paper", "--tuned", &t, "--out", &out, "--duration", "0.1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("realistic/pd.toml") && e.contains("gantry tune"),
        "{e}"
    );
    assert!(!Path::new(&out).exists());
    // Copy the repository's files, then break one field of one of them.
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/tuned/realistic");
    for f in fs::read_dir(&repo).unwrap() {
        let f = f.unwrap();
        fs::copy(f.path(), tuned.join("realistic").join(f.file_name())).unwrap();
    }
    let rscr = tuned.join("realistic/rscr.toml");
    let text = fs::read_to_string(&rscr).unwrap();
    fs::write(
        &rscr,
        text.replace("kind = \"rscr\"", "kind = \"rscr\"\nbogus = 1"),
    )
    .unwrap();
    let o = run(&["paper", "--tuned", &t, "--out", &out, "--duration", "0.1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("realistic/rscr.toml:") && e.contains("bogus"),
        "{e}"
    );
    assert!(!Path::new(&out).exists());
}
