//! What `gantry paper` (and a campaign shard) costs: wall time (best of N), CPU time (user +
//! system) and peak memory (max RSS) of the release binary, each command in its own child
//! process (its `wait4` usage, so every figure is that command's alone), with the load average
//! printed beside each line (the machine is shared; compare CPU time when the load is high).
//!
//! ```sh
//! cargo build --release -p gantry-cli
//! cargo bench -p gantry-cli --bench paper            # about 5 min on 2 cores
//! GANTRY_BENCH_N=5 cargo bench -p gantry-cli --bench paper
//! ```
//!
//! Measures `target/release/gantry` (or `$GANTRY_BIN`); the bench's own build profile does not
//! matter. Outputs go to a temporary folder, deleted afterwards.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// One measured command.
struct Case {
    label: &'static str,
    args: Vec<String>,
    /// Repetitions (best wall of these; CPU and RSS of the same repetition).
    n: usize,
}

/// One run's figures.
#[derive(Clone, Copy)]
struct Figures {
    wall_s: f64,
    cpu_s: f64,
    max_rss_kb: i64,
    load: f64,
}

fn load_average() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(f64::NAN)
}

/// Runs `bin args` as a child and reads its resource usage from `wait4`.
fn measure(bin: &Path, args: &[String]) -> Result<Figures, String> {
    let load = load_average();
    let t0 = Instant::now();
    let child = Command::new(bin)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", bin.display()))?;
    let pid = child.id() as libc::pid_t;
    let mut status: libc::c_int = 0;
    // SAFETY: `rusage` is plain old data; `wait4` fills it for the child we just spawned.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: waits for our own child `pid`; std's `Child` is not waited on afterwards.
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
    let wall_s = t0.elapsed().as_secs_f64();
    if r != pid {
        return Err(format!("wait4 failed for {}", bin.display()));
    }
    if !libc::WIFEXITED(status) || libc::WEXITSTATUS(status) != 0 {
        let mut err = String::new();
        if let Some(mut e) = child.stderr {
            use std::io::Read as _;
            let _ = e.read_to_string(&mut err);
        }
        return Err(format!(
            "{} {} failed: {err}",
            bin.display(),
            args.join(" ")
        ));
    }
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    Ok(Figures {
        wall_s,
        cpu_s: secs(ru.ru_utime) + secs(ru.ru_stime),
        max_rss_kb: ru.ru_maxrss,
        load,
    })
}

fn best(bin: &Path, case: &Case) -> Result<Figures, String> {
    let mut out: Option<Figures> = None;
    for _ in 0..case.n.max(1) {
        let f = measure(bin, &case.args)?;
        if out.is_none_or(|o| f.wall_s < o.wall_s) {
            out = Some(f);
        }
    }
    out.ok_or_else(|| "no repetition".into())
}

fn binary() -> PathBuf {
    if let Some(b) = std::env::var_os("GANTRY_BIN") {
        return PathBuf::from(b);
    }
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target"));
    target.join("release/gantry")
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument, if any, picks cases by label.
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let bin = binary();
    if !bin.is_file() {
        eprintln!(
            "{} not found: build it first (cargo build --release -p gantry-cli) or set GANTRY_BIN",
            bin.display()
        );
        std::process::exit(2);
    }
    let n: usize = std::env::var("GANTRY_BENCH_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let tmp = std::env::temp_dir().join(format!("gantry-bench-paper-{}", std::process::id()));
    let out = tmp.join("out");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let paper = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = ["paper", "--quiet", "--force", "--out"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.push(out.display().to_string());
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let sweep = |jobs: &str| -> Vec<String> {
        let file = root.join("campaigns/s1-five-laws-mc.toml");
        vec![
            "sweep".into(),
            file.display().to_string(),
            "--shard".into(),
            "0/10".into(),
            "--quiet".into(),
            "-j".into(),
            jobs.into(),
            "--out".into(),
            tmp.join("sweep").display().to_string(),
        ]
    };
    let cases = vec![
        Case {
            label: "paper ideal, logs none, -j 2",
            args: paper(&["--bench", "ideal", "--log-format", "none", "-j", "2"]),
            n,
        },
        Case {
            label: "paper ideal, logs none, -j 1",
            args: paper(&["--bench", "ideal", "--log-format", "none", "-j", "1"]),
            n,
        },
        Case {
            label: "paper ideal, logs csv, -j 2",
            args: paper(&["--bench", "ideal", "--log-format", "csv", "-j", "2"]),
            n,
        },
        Case {
            label: "paper ideal, logs parquet, -j 2",
            args: paper(&["--bench", "ideal", "--log-format", "parquet", "-j", "2"]),
            n,
        },
        Case {
            label: "paper ideal, logs none, --duration 200, -j 2",
            args: paper(&[
                "--bench",
                "ideal",
                "--log-format",
                "none",
                "--duration",
                "200",
                "-j",
                "2",
            ]),
            n: 1,
        },
        Case {
            label: "paper ideal, logs none, --duration 600, -j 2",
            args: paper(&[
                "--bench",
                "ideal",
                "--log-format",
                "none",
                "--duration",
                "600",
                "-j",
                "2",
            ]),
            n: 1,
        },
        Case {
            label: "paper realistic, logs none, -j 2",
            args: paper(&["--bench", "realistic", "--log-format", "none", "-j", "2"]),
            n: 1,
        },
        Case {
            label: "paper realistic, logs none, -j 1",
            args: paper(&["--bench", "realistic", "--log-format", "none", "-j", "1"]),
            n: 1,
        },
        Case {
            label: "paper realistic, logs csv, -j 2",
            args: paper(&["--bench", "realistic", "--log-format", "csv", "-j", "2"]),
            n: 1,
        },
        Case {
            label: "paper realistic, logs parquet, -j 2",
            args: paper(&["--bench", "realistic", "--log-format", "parquet", "-j", "2"]),
            n: 1,
        },
        Case {
            label: "sweep s1-five-laws-mc --shard 0/10 (100 runs), -j 2",
            args: sweep("2"),
            n,
        },
        Case {
            label: "sweep s1-five-laws-mc --shard 0/10 (100 runs), -j 1",
            args: sweep("1"),
            n,
        },
    ];
    println!("binary: {}", bin.display());
    println!(
        "{:<52} {:>9} {:>8} {:>10} {:>6}",
        "command", "wall s", "CPU s", "max RSS", "load"
    );
    let mut got: Vec<(&str, Figures)> = Vec::new();
    let mut failed = false;
    for c in &cases {
        if filter.as_deref().is_some_and(|f| !c.label.contains(f)) {
            continue;
        }
        match best(&bin, c) {
            Ok(f) => {
                println!(
                    "{:<52} {:>9.2} {:>8.2} {:>7.1} MB {:>6.2}",
                    c.label,
                    f.wall_s,
                    f.cpu_s,
                    f.max_rss_kb as f64 / 1024.0,
                    f.load
                );
                got.push((c.label, f));
            }
            Err(e) => {
                eprintln!("{}: {e}", c.label);
                failed = true;
            }
        }
    }
    let find = |l: &str| got.iter().find(|(g, _)| *g == l).map(|(_, f)| *f);
    let ratio = |a: &str, b: &str, what: &str| {
        if let (Some(x), Some(y)) = (find(a), find(b)) {
            println!(
                "{what}: wall {:.2}×, CPU {:.2}×",
                x.wall_s / y.wall_s,
                x.cpu_s / y.cpu_s
            );
        }
    };
    ratio(
        "paper ideal, logs none, -j 1",
        "paper ideal, logs none, -j 2",
        "2-core speed-up, paper ideal (-j 1 / -j 2)",
    );
    ratio(
        "paper realistic, logs none, -j 1",
        "paper realistic, logs none, -j 2",
        "2-core speed-up, paper realistic (-j 1 / -j 2)",
    );
    ratio(
        "sweep s1-five-laws-mc --shard 0/10 (100 runs), -j 1",
        "sweep s1-five-laws-mc --shard 0/10 (100 runs), -j 2",
        "2-core speed-up, sweep shard (-j 1 / -j 2)",
    );
    ratio(
        "paper ideal, logs none, --duration 200, -j 2",
        "paper ideal, logs none, -j 2",
        "duration 200 s / 20 s (linear would be 10)",
    );
    // Memory independent of duration: the same peak at 20, 200 and 600 s.
    let peaks: Vec<String> = [
        "paper ideal, logs none, -j 2",
        "paper ideal, logs none, --duration 200, -j 2",
        "paper ideal, logs none, --duration 600, -j 2",
    ]
    .iter()
    .map(|l| {
        find(l).map_or("—".into(), |f| {
            format!("{:.1}", f.max_rss_kb as f64 / 1024.0)
        })
    })
    .collect();
    println!(
        "peak memory at 20 s / 200 s / 600 s (paper ideal, logs none, -j 2): {} MB",
        peaks.join(" / ")
    );
    let _ = std::fs::remove_dir_all(&tmp);
    if failed {
        std::process::exit(1);
    }
}
