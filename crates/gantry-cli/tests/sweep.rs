//! `gantry sweep` and `gantry merge` as a user runs them: bad sweep files and options are
//! located errors with exit code 2 and nothing written; merge refuses missing, duplicate and
//! foreign shards; re-running the missing shard completes the set.

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

fn gantry(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gantry"))
        .current_dir(dir)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_ARRAY_TASK_COUNT")
        .env_remove("SLURM_CPUS_PER_TASK")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const GOOD: &str = r#"name = "t"
controllers = ["pd", "ccc"]
duration_s = 0.2
[monte_carlo]
draws = 3
seed = 1
[monte_carlo.fields]
"plant.mh_kg" = { dist = "uniform", low = 1.5, high = 3.0 }
"#;

/// Writes `text` as `s.toml`, runs `gantry sweep s.toml --out out` with `extra`, and checks
/// exit code 2, that stderr holds each of `want`, and that nothing was written.
fn refused(text: &str, extra: &[&str], want: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    fs::write(tmp.path().join("s.toml"), text).unwrap();
    let mut args = vec!["sweep", "s.toml", "--out", "out"];
    args.extend_from_slice(extra);
    let o = gantry(tmp.path(), &args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for w in want {
        assert!(e.contains(w), "missing {w:?} in:\n{e}");
    }
    assert!(!tmp.path().join("out").exists(), "something was written");
    let names: Vec<_> = fs::read_dir(tmp.path()).unwrap().collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn an_unknown_field_path_is_located_in_the_sweep_file() {
    refused(
        "[grid]\n\"plant.mass_kg\" = [1.0, 2.0]\n",
        &[],
        &["s.toml:2:", "plant.mass_kg", "unknown field `mass_kg`"],
    );
    refused(
        "[monte_carlo]\ndraws = 2\nseed = 1\n[monte_carlo.fields]\n\
         \"controller.arscr.k1_per_s[0]\" = { dist = \"normal\", mean = 1.0, std = 0.1 }\n",
        &[],
        &[
            "s.toml:5:",
            "k1_per_s",
            "is not written in the base scenario",
        ],
    );
    refused("[grdi]\n", &[], &["s.toml:1:", "unknown field `grdi`"]);
}

#[test]
fn an_empty_range_is_located() {
    refused(
        "[grid]\n\"plant.mh_kg\" = []\n",
        &[],
        &["s.toml:2:17", "empty list gives no runs"],
    );
    refused(
        "controllers = []\n",
        &[],
        &["s.toml:1:", "controllers = []"],
    );
    refused(
        "[monte_carlo]\ndraws = 0\nseed = 1\n",
        &[],
        &["s.toml:2:", "monte_carlo.draws = 0"],
    );
}

#[test]
fn distribution_parameters_out_of_range_are_located() {
    for (d, want) in [
        (
            "{ dist = \"normal\", mean = 2.0, std = 0.0 }",
            "std = 0: must be > 0",
        ),
        (
            "{ dist = \"uniform\", low = 3.0, high = 1.0 }",
            "low must be < high",
        ),
        (
            "{ dist = \"log_normal\", median = -2.0, sigma = 0.1 }",
            "median = -2",
        ),
    ] {
        let text = format!(
            "[monte_carlo]\ndraws = 2\nseed = 1\n[monte_carlo.fields]\n\"plant.mh_kg\" = {d}\n"
        );
        refused(&text, &[], &["s.toml:5:", "plant.mh_kg", want]);
    }
    // A draw the scenario rejects (a negative mass) is blamed on its distribution.
    refused(
        "[monte_carlo]\ndraws = 50\nseed = 1\n[monte_carlo.fields]\n\
         \"plant.mh_kg\" = { dist = \"normal\", mean = 0.1, std = 1.0 }\n",
        &[],
        &["s.toml:5:", "sets plant.mh_kg = -", "must be > 0"],
    );
}

#[test]
fn a_shard_index_out_of_range_is_refused() {
    refused(
        GOOD,
        &["--shard", "3/3"],
        &["shard index 3 is out of range"],
    );
    refused(GOOD, &["--shard", "1/0"], &["between 1 and"]);
    refused(
        GOOD,
        &["--shard", "slurm"],
        &["SLURM_ARRAY_TASK_ID is not set"],
    );
    let tmp = tempfile::tempdir().unwrap();
    fs::write(tmp.path().join("s.toml"), GOOD).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_gantry"))
        .current_dir(tmp.path())
        .env("SLURM_ARRAY_TASK_ID", "4")
        .env("SLURM_ARRAY_TASK_COUNT", "4")
        .args(["sweep", "s.toml", "--shard", "slurm", "--out", "out"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--shard slurm: shard index 4 is out of range"));
    assert!(!tmp.path().join("out").exists());
}

/// Runs the three shards of `GOOD` into `dir/shards` and the whole sweep into `dir/whole`.
fn shards_and_whole(dir: &Path) {
    fs::write(dir.join("s.toml"), GOOD).unwrap();
    for i in 0..3 {
        let shard = format!("{i}/3");
        let o = gantry(
            dir,
            &[
                "sweep", "s.toml", "--shard", &shard, "--out", "shards", "-q",
            ],
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let o = gantry(dir, &["sweep", "s.toml", "--out", "whole", "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn merge_refuses_missing_duplicate_and_foreign_shards_and_a_rerun_completes() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    shards_and_whole(d);
    let whole = fs::read(d.join("whole/results.csv")).unwrap();
    assert_eq!(whole.iter().filter(|&&b| b == b'\n').count(), 1 + 6);

    let merge_refused = |args: &[&str], want: &[&str]| {
        let o = gantry(d, args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{e}");
        for w in want {
            assert!(e.contains(w), "missing {w:?} in:\n{e}");
        }
        assert!(!d.join("merged.csv").exists());
    };

    // Missing: shard 1 removed (its CSV and its Parquet copy).
    let s1 = d.join("shards/shard-0001-of-0003.csv");
    let s1_bytes = fs::read(&s1).unwrap();
    fs::remove_file(&s1).unwrap();
    fs::remove_file(s1.with_extension("parquet")).unwrap();
    merge_refused(
        &["merge", "shards", "--out", "merged.csv"],
        &["1 of 3 shards missing", "shard-0001-of-0003.csv"],
    );
    // Re-running only the missing shard completes the set.
    let o = gantry(
        d,
        &["sweep", "s.toml", "--shard", "1/3", "--out", "shards", "-q"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(fs::read(&s1).unwrap(), s1_bytes);

    // Duplicate: the same shard in a second folder.
    fs::create_dir(d.join("copy")).unwrap();
    fs::copy(&s1, d.join("copy/shard-0001-of-0003.csv")).unwrap();
    merge_refused(
        &["merge", "shards", "copy", "--out", "merged.csv"],
        &["duplicate shard 1/3", "shard-0001-of-0003.csv"],
    );

    // Foreign: a shard of an edited sweep (another hash).
    fs::create_dir(d.join("other")).unwrap();
    fs::write(d.join("other/s.toml"), GOOD.replace("seed = 1", "seed = 2")).unwrap();
    let o = gantry(
        &d.join("other"),
        &["sweep", "s.toml", "--shard", "2/3", "--out", "out", "-q"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mixed = d.join("mixed");
    fs::create_dir(&mixed).unwrap();
    for i in 0..2 {
        let n = format!("shard-000{i}-of-0003.csv");
        fs::copy(d.join("shards").join(&n), mixed.join(&n)).unwrap();
    }
    fs::copy(
        d.join("other/out/shard-0002-of-0003.csv"),
        mixed.join("shard-0002-of-0003.csv"),
    )
    .unwrap();
    merge_refused(
        &["merge", "mixed", "--out", "merged.csv"],
        &["shard-0002-of-0003.csv", "another sweep: sweep_hash"],
    );
    // Foreign: another gantry version.
    let s2 = mixed.join("shard-0002-of-0003.csv");
    let good = fs::read_to_string(d.join("shards/shard-0002-of-0003.csv")).unwrap();
    fs::write(
        &s2,
        good.replace("# gantry_version: ", "# gantry_version: 9"),
    )
    .unwrap();
    merge_refused(
        &["merge", "mixed", "--out", "merged.csv"],
        &["shard-0002-of-0003.csv", "another gantry version"],
    );
    // A truncated shard.
    let cut: Vec<&str> = good.lines().collect();
    fs::write(&s2, cut[..cut.len() - 1].join("\n") + "\n").unwrap();
    merge_refused(
        &["merge", "mixed", "--out", "merged.csv"],
        &["shard-0002-of-0003.csv", "holds 1 rows but should hold 2"],
    );

    // The complete set merges into the unsharded table, byte for byte.
    let o = gantry(d, &["merge", "shards", "--out", "merged.csv"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(fs::read(d.join("merged.csv")).unwrap(), whole);
}

#[test]
fn emit_slurm_writes_the_array_the_merge_and_a_time_limit() {
    let tmp = tempfile::tempdir().unwrap();
    fs::write(tmp.path().join("s.toml"), GOOD).unwrap();
    let o = gantry(
        tmp.path(),
        &[
            "sweep",
            "s.toml",
            "--emit-slurm",
            "--array",
            "3",
            "--jobs",
            "2",
            "--out",
            "c",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let array = fs::read_to_string(tmp.path().join("c/sweep.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --array=0-2\n"), "{array}");
    assert!(array.contains("#SBATCH --cpus-per-task=2\n"), "{array}");
    assert!(array.contains("#SBATCH --time=00:0"), "{array}");
    assert!(array.contains("--shard slurm"), "{array}");
    let submit = fs::read_to_string(tmp.path().join("c/submit-slurm.sh")).unwrap();
    assert!(submit.contains("--dependency=afterok:$JOBID"), "{submit}");
    // No results were written, only the scripts.
    assert!(!tmp.path().join("c/results.csv").exists());
    // A file in the way that gantry did not write is refused.
    fs::write(tmp.path().join("c/merge.sbatch"), "mine\n").unwrap();
    let o = gantry(
        tmp.path(),
        &["sweep", "s.toml", "--emit-slurm", "--out", "c"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        fs::read_to_string(tmp.path().join("c/merge.sbatch")).unwrap(),
        "mine\n"
    );
}
