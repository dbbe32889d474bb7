//! One regression test per failure class of the "never lose a user's data, never crash on
//! input, refuse what cannot run" issue, each named after its class and each running the
//! binary as a user would. Data-loss tests compare whole trees (every file's bytes) before and
//! after.

use std::collections::BTreeMap;
use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn gantry() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gantry"));
    c.env_remove("GANTRY_MEMORY_BUDGET_MB");
    c
}

fn run_in(dir: &Path, args: &[&str]) -> Output {
    gantry()
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file below `root` with its bytes (symbolic links by their target).
fn tree(root: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let p = e.path();
            let rel = p.strip_prefix(root).unwrap().to_path_buf();
            let ft = e.file_type().unwrap();
            if ft.is_symlink() {
                let t = fs::read_link(&p).unwrap();
                out.insert(rel, t.to_string_lossy().as_bytes().to_vec());
            } else if ft.is_dir() {
                out.insert(rel, b"<dir>".to_vec());
                stack.push(p);
            } else {
                out.insert(rel, fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// A small project: a scenario made with `gantry example` (shortened), sources, notes.
fn project(dir: &Path) -> PathBuf {
    let root = dir.join("proj");
    fs::create_dir_all(root.join("src")).unwrap();
    fs::create_dir_all(root.join("scenarios")).unwrap();
    fs::write(root.join("src/main.rs"), "fn main() {}\n").unwrap();
    fs::write(root.join("notes.md"), "my notes\n").unwrap();
    let ex = gantry().arg("example").output().unwrap().stdout;
    fs::write(root.join("my.toml"), &ex).unwrap();
    fs::write(root.join("scenarios/a.toml"), "duration_s = 0.2\n").unwrap();
    fs::write(root.join("scenarios/b.toml"), "duration_s = 0.2\n").unwrap();
    root
}

fn assert_refused(o: &Output, fragments: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.matches("error:").count(), 1, "one message: {err}");
    for f in fragments {
        assert!(err.contains(f), "expected {f:?} in:\n{err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

/// Hidden staging or moved-aside folders left in `dir`.
fn leftovers(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".partial-") || n.contains(".old-"))
        .collect()
}

#[test]
fn data_loss_out_dot_and_project_folders_keep_every_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let root = project(tmp.path());
    let before = tree(&root);
    let abs = root.display().to_string();
    for out in [".", "./", &abs, "src", "scenarios", ".."] {
        let o = run_in(
            &root,
            &["run", "my.toml", "--duration", "0.1", "--out", out],
        );
        assert_eq!(o.status.code(), Some(2), "--out {out}: {}", stderr(&o));
        assert!(stderr(&o).contains("--out"), "{}", stderr(&o));
        assert_eq!(tree(&root), before, "--out {out} changed the project");
    }
    // Also through `paper`.
    let o = run_in(&root, &["paper", "--duration", "0.1", "--out", "scenarios"]);
    assert_refused(&o, &["not a gantry output folder", "a.toml", "--force"]);
    assert_eq!(tree(&root), before);
}

#[test]
fn data_loss_same_name_scenarios_do_not_overwrite_each_others_default_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let root = project(tmp.path());
    fs::copy(root.join("my.toml"), root.join("copy.toml")).unwrap();
    let o = run_in(&root, &["run", "my.toml", "--duration", "0.1", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let first = tree(&root.join("out/example"));
    let o = run_in(&root, &["run", "copy.toml", "--duration", "0.1", "-q"]);
    assert_refused(&o, &["my.toml", "copy.toml", "--out"]);
    assert_eq!(tree(&root.join("out/example")), first);
    // The same scenario may replace its own outputs.
    let o = run_in(&root, &["run", "my.toml", "--duration", "0.1", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn data_loss_symlink_out_is_not_replaced() {
    let tmp = tempfile::tempdir().unwrap();
    let root = project(tmp.path());
    std::os::unix::fs::symlink("src", root.join("link")).unwrap();
    let before = tree(&root);
    let o = run_in(
        &root,
        &["run", "my.toml", "--duration", "0.1", "--out", "link"],
    );
    assert_refused(&o, &["symbolic link"]);
    assert_eq!(tree(&root), before);
}

#[test]
fn data_loss_user_files_in_an_output_folder_are_kept_and_force_keeps_the_old_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let root = project(tmp.path());
    let args = ["run", "my.toml", "--duration", "0.1", "-q", "--out", "o"];
    assert!(run_in(&root, &args).status.success());
    fs::write(root.join("o/my-analysis.py"), "print(1)\n").unwrap();
    let before = tree(&root);
    let o = run_in(&root, &args);
    assert_refused(&o, &["my-analysis.py", "--force"]);
    assert_eq!(tree(&root), before);
    // --force never deletes: the old folder is kept beside the new one.
    let mut forced = args.to_vec();
    forced.push("--force");
    let o = run_in(&root, &forced);
    assert!(o.status.success(), "{}", stderr(&o));
    let kept: Vec<PathBuf> = fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().contains("o.replaced-"))
        .collect();
    assert_eq!(kept.len(), 1, "{}", stderr(&o));
    assert_eq!(
        fs::read_to_string(kept[0].join("my-analysis.py")).unwrap(),
        "print(1)\n"
    );
    assert!(stderr(&o).contains("kept as"), "{}", stderr(&o));
}

#[test]
fn leftovers_sigint_and_sigterm_during_paper_leave_nothing_behind() {
    let tmp = tempfile::tempdir().unwrap();
    for sig in ["-INT", "-TERM"] {
        let mut child = gantry()
            .current_dir(tmp.path())
            .args(["paper", "--duration", "300", "--out", "p", "-q"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Wait until the staging folder exists (the run is then simulating).
        let mut seen = false;
        for _ in 0..200 {
            if !leftovers(tmp.path()).is_empty() {
                seen = true;
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(25));
        }
        assert!(seen, "the staging folder appears before the simulation");
        let k = Command::new("kill")
            .args([sig, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        let status = child.wait().unwrap();
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        assert_eq!(status.code(), Some(130), "{sig}: {err}");
        assert!(leftovers(tmp.path()).is_empty(), "{sig}: {err}");
        assert!(!tmp.path().join("p").exists());
    }
}

#[test]
fn leftovers_of_killed_runs_are_removed_by_the_next_run() {
    let tmp = tempfile::tempdir().unwrap();
    let mut child = gantry()
        .current_dir(tmp.path())
        .args(["paper", "--duration", "300", "--out", "p", "-q"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    for _ in 0..200 {
        if !leftovers(tmp.path()).is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    child.kill().unwrap(); // SIGKILL: nothing can clean up
    child.wait().unwrap();
    assert_eq!(leftovers(tmp.path()).len(), 1);
    let o = run_in(tmp.path(), &["paper", "--duration", "0.1", "--out", "p"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(leftovers(tmp.path()).is_empty());
    let err = stderr(&o);
    assert!(
        err.lines()
            .filter(|l| l.contains("leftover(s) of interrupted gantry runs"))
            .count()
            == 1,
        "one line says so: {err}"
    );
}

#[test]
fn silently_wrong_runs_wrong_array_lengths_are_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    for (text, field) in [
        (
            "[controller.arscr]\nxi0 = [1,2,3,4,5,6,7,8,9,10]\n",
            "controller.arscr.xi0",
        ),
        (
            "[plant]\ncoulomb_n = [50.0, 65.4, 1.0]\n",
            "plant.coulomb_n",
        ),
        ("[plant]\ncoulomb_n = [50.0]\n", "plant.coulomb_n"),
        (
            "[actuators]\npeak_force_n = [4000.0, 4000.0, -1, \"x\", nan]\n",
            "actuators.peak_force_n",
        ),
        (
            "[actuators]\npeak_force_n = [4000.0, 4000.0, -1]\n",
            "actuators.peak_force_n",
        ),
        (
            "[output]\nsteady_window_s = [1, 2, 3]\n",
            "output.steady_window_s",
        ),
        (
            "[controller]\nkind = \"lqg\"\n[controller.lqg]\nbandwidth_hz = [40, 40, 40]\n",
            "controller.lqg.bandwidth_hz",
        ),
        (
            "[truth.drive.ripple]\nphase_rad = [0, 1, 2]\n",
            "truth.drive.ripple.phase_rad",
        ),
    ] {
        let p = tmp.path().join("s.toml");
        fs::write(&p, text).unwrap();
        for cmd in ["check", "run"] {
            let o = run_in(tmp.path(), &[cmd, "s.toml", "--quiet"]);
            assert_refused(&o, &["s.toml:", field]);
            assert!(!tmp.path().join("out").exists(), "{cmd}: nothing written");
        }
    }
    let p = tmp.path().join("s.toml");
    fs::write(&p, "[plant]\ncoulomb_n = [50.0, 65.4, 1.0]\n").unwrap();
    let o = run_in(tmp.path(), &["check", "s.toml"]);
    assert!(stderr(&o).contains("invalid length 3"), "{}", stderr(&o));
    assert!(stderr(&o).contains("array of 2 numbers"), "{}", stderr(&o));
}

#[test]
fn silently_wrong_runs_absurd_values_are_refused_at_load() {
    let tmp = tempfile::tempdir().unwrap();
    for (text, field) in [
        ("[plant]\nm1_kg = 1e300\n", "plant.m1_kg = 1e300"),
        (
            "[end_effector]\nkind = \"constant\"\nposition_m = 100.0\n",
            "end_effector.position_m = 100",
        ),
        (
            "[reference]\nkind = \"sine\"\namplitude_m = 1e300\n",
            "reference.amplitude_m = 1e300",
        ),
        (
            "[disturbance.motor1]\nkind = \"constant\"\nforce_n = 1e12\n",
            "disturbance.motor1.force_n",
        ),
        ("[initial]\nx_m = 1e9\n", "initial.x_m"),
    ] {
        fs::write(tmp.path().join("s.toml"), text).unwrap();
        for cmd in ["check", "run"] {
            let o = run_in(tmp.path(), &[cmd, "s.toml", "--quiet"]);
            assert_refused(&o, &["s.toml:", field]);
            assert!(!tmp.path().join("out").exists());
        }
    }
}

#[test]
fn crashes_error_past_column_65536_shows_a_window_not_a_panic() {
    let tmp = tempfile::tempdir().unwrap();
    let long = format!("name = \"{}\" oops = 1\n", "a".repeat(70_000));
    fs::write(tmp.path().join("s.toml"), long).unwrap();
    let o = run_in(tmp.path(), &["check", "s.toml"]);
    assert_refused(&o, &["s.toml:1:"]);
    assert!(o.stderr.len() < 2_000, "{} bytes of stderr", o.stderr.len());
}

#[test]
fn crashes_broken_pipe_ends_quietly() {
    let tmp = tempfile::tempdir().unwrap();
    for args in [
        vec!["paper", "--duration", "0.1", "--out", "p"],
        vec!["example"],
    ] {
        let mut child = gantry()
            .current_dir(tmp.path())
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take()); // the reader goes away, as `| head` does
        let status = child.wait().unwrap();
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(status.code(), Some(0), "{args:?}: {err}");
    }
}

#[test]
fn resources_long_runs_are_refused_up_front_with_the_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    // The logs stream to disk, so memory no longer grows with the duration (issue 10): what a
    // run holds is bounded per run. A machine with 20 MB free cannot hold the paper's twelve runs
    // of Table 1 (six laws on S1 and S2).
    let o = gantry()
        .current_dir(tmp.path())
        .env("GANTRY_MEMORY_BUDGET_MB", "20")
        .args(["paper", "--duration", "3600", "--out", "p"])
        .output()
        .unwrap();
    assert_refused(&o, &["MB of memory", "12 run(s)", "per run"]);
    assert!(!tmp.path().join("p").exists());
    assert!(leftovers(tmp.path()).is_empty());
}

#[test]
fn resources_jobs_is_bounded() {
    let tmp = tempfile::tempdir().unwrap();
    for j in ["100000", "0"] {
        let o = run_in(tmp.path(), &["paper", "--jobs", j, "--out", "p"]);
        assert_refused(&o, &[&format!("--jobs {j}")]);
    }
    assert_eq!(fs::read_dir(tmp.path()).unwrap().count(), 0);
}

#[test]
fn late_failures_names_that_cannot_be_folders_fail_check() {
    let tmp = tempfile::tempdir().unwrap();
    let long = "n".repeat(250);
    for name in [".", "..", "a\\u0000b", "tab\\tname", long.as_str()] {
        fs::write(
            tmp.path().join("s.toml"),
            format!("name = \"{name}\"\nduration_s = 0.1\n"),
        )
        .unwrap();
        for cmd in ["check", "run"] {
            let o = run_in(tmp.path(), &[cmd, "s.toml", "-q"]);
            assert_refused(&o, &["s.toml:1:", "name"]);
        }
    }
    assert!(!tmp.path().join("out").exists());
}

#[test]
fn late_failures_unwritable_destination_is_found_before_simulating() {
    let tmp = tempfile::tempdir().unwrap();
    // 3000 s of simulation would take minutes: the refusal must come first.
    fs::write(tmp.path().join("s.toml"), "duration_s = 3000\n").unwrap();
    fs::write(tmp.path().join("file"), "x").unwrap();
    let o = run_in(tmp.path(), &["run", "s.toml", "--out", "file/sub", "-q"]);
    assert_refused(&o, &["--out file/sub", "cannot create"]);
}

#[test]
fn misleading_messages_name_the_field_the_user_wrote() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        ("[sim]\nts_s = 1e-12\n", "sim.ts_s = 1e-12"),
        (
            "[reference]\nkind = \"sine\"\nfrequency_hz = 1e300\n",
            "reference.frequency_hz = 1e300",
        ),
    ];
    for (text, frag) in cases {
        fs::write(tmp.path().join("s.toml"), text).unwrap();
        let o = run_in(tmp.path(), &["check", "s.toml"]);
        assert_refused(&o, &[frag]);
        assert!(!stderr(&o).contains("default"), "{}", stderr(&o));
    }
    let o = run_in(tmp.path(), &["paper", "--duration", "0", "--out", "p"]);
    assert_refused(&o, &["--duration 0"]);
    assert!(!stderr(&o).contains("scenarios/paper"), "{}", stderr(&o));
}

#[test]
fn misleading_messages_divergence_names_the_skew_limit_in_metres_and_one_time() {
    let tmp = tempfile::tempdir().unwrap();
    // Open loop with unequal forces: the beam racks until the skew limit stops the run.
    fs::write(
        tmp.path().join("rack.toml"),
        "name = \"rack\"\nduration_s = 2\n[controller]\nkind = \"open_loop\"\n\
         [controller.open_loop]\nmotor1 = { kind = \"constant\", force_n = 2000 }\n\
         motor2 = { kind = \"constant\", force_n = -2000 }\n[sanity]\nmax_abs_skew_m = 0.025\n\
         [output]\nfigures = false\nreport = false\n",
    )
    .unwrap();
    let o = run_in(tmp.path(), &["run", "rack.toml", "--out", "o", "-q"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("sanity.max_abs_skew_m = 25 mm"), "{err}");
    assert!(!err.contains("theta"), "{err}");
    let t = err
        .split("diverged at t = ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .expect("a time");
    let table = fs::read_to_string(tmp.path().join("o/table.md")).unwrap();
    assert!(
        table.contains(&format!("diverged at {t} s")),
        "{t}: {table}"
    );
}
