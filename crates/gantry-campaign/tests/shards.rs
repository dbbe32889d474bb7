//! Campaigns through the real scenario engine (`gantry_cli::campaign::CliEngine`): shards
//! merged equal the unsharded table byte for byte, divergence is a row, bad input is located.

use std::path::{Path, PathBuf};

use gantry_campaign::exec::{self, RunOptions};
use gantry_campaign::{merge_dirs, run_campaign, Shard, Sweep};
use gantry_cli::campaign::CliEngine;

fn write_sweep(dir: &Path, text: &str) -> PathBuf {
    std::fs::write(dir.join("base.toml"), "[controller]\nkind = \"pd\"\n").unwrap();
    let p = dir.join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    p
}

const SWEEP: &str = r#"
name = "t"
base = ["base.toml"]
controllers = ["pd", "ccc", "arscr"]
duration_s = 0.2
[grid]
"sanity.max_abs_skew_m" = [2e-6, 0.025]
[monte_carlo]
draws = 4
seed = 5
[monte_carlo.fields]
"plant.mh_kg" = { dist = "uniform", low = 1.5, high = 3.0 }
"plant.m1_kg" = { dist = "log_normal", median = 32.0, sigma = 0.1 }
"#;

/// Reads `pq` back with the parquet crate's row reader and checks every cell against `table`.
fn assert_parquet_holds(pq: &Path, table: &gantry_campaign::table::Table) {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let r = SerializedFileReader::new(std::fs::File::open(pq).unwrap()).unwrap();
    let kv = r
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .clone();
    let unit = |c: &str| {
        kv.iter()
            .find(|e| e.key == format!("gantry.unit.{c}"))
            .and_then(|e| e.value.clone())
    };
    assert_eq!(unit("e_s_rms_m").as_deref(), Some("m"));
    assert_eq!(unit("plant.m1_kg").as_deref(), Some("kg"));
    assert_eq!(unit("status").as_deref(), Some(""));
    let rows: Vec<_> = r.get_row_iter(None).unwrap().map(Result::unwrap).collect();
    assert_eq!(rows.len(), table.rows.len());
    for (row, (_, cells)) in rows.iter().zip(&table.rows) {
        let fields: Vec<_> = row.get_column_iter().collect();
        assert_eq!(fields.len(), table.columns.len());
        for ((name, f), (cell, col)) in fields.iter().zip(cells.iter().zip(&table.columns)) {
            assert_eq!(*name, col);
            let ok = match f {
                Field::Long(i) => *cell == i.to_string(),
                Field::Str(s) => cell == s,
                Field::Null => cell.is_empty(),
                Field::Double(v) => cell
                    .parse::<f64>()
                    .is_ok_and(|c| c.to_bits() == v.to_bits() || (c.is_nan() && v.is_nan())),
                _ => false,
            };
            assert!(ok, "{}: column {col}: {f:?} vs CSV {cell:?}", pq.display());
        }
    }
}

fn opts(shard: Option<Shard>, jobs: usize) -> RunOptions {
    RunOptions {
        shard,
        jobs,
        progress: false,
    }
}

#[test]
fn three_shards_merged_equal_the_unsharded_table() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = Sweep::load(&write_sweep(tmp.path(), SWEEP)).unwrap();
    assert_eq!(sweep.run_count(), 3 * 2 * 4);
    let whole = run_campaign(&sweep, &CliEngine, &opts(None, 2)).unwrap();
    let whole_csv = whole.to_csv().unwrap();
    let out = tmp.path().join("shards");
    for i in 0..3 {
        let s = Some(Shard::new(i, 3, "test").unwrap());
        // One thread here, two above: the rows must not depend on the thread count either.
        let t = run_campaign(&sweep, &CliEngine, &opts(s, 1)).unwrap();
        assert_eq!(t.rows.len(), 8);
        exec::write_output(&out, &sweep, s, &t).unwrap();
    }
    // `out` holds every shard as CSV and as Parquet: each is read once.
    let (_, merged) = merge_dirs(std::slice::from_ref(&out)).unwrap();
    assert_eq!(merged.to_csv().unwrap(), whole_csv);

    // Three Parquet shards alone, and a mixed set, merge to the same table.
    let pq_only = tmp.path().join("pq");
    let mixed = tmp.path().join("mixed");
    std::fs::create_dir_all(&pq_only).unwrap();
    std::fs::create_dir_all(&mixed).unwrap();
    for i in 0..3 {
        let s = Shard::new(i, 3, "test").unwrap();
        let name = s.parquet_name();
        std::fs::copy(out.join(&name), pq_only.join(&name)).unwrap();
        let pick = if i == 1 { s.file_name() } else { name };
        std::fs::copy(out.join(&pick), mixed.join(&pick)).unwrap();
    }
    for dir in [pq_only, mixed] {
        let (h, t) = merge_dirs(std::slice::from_ref(&dir)).unwrap();
        assert_eq!((h.shard.count, h.total_runs), (3, 24));
        assert_eq!(t.to_csv().unwrap(), whole_csv, "{}", dir.display());
    }

    // The Parquet tables: the unsharded run's `results.parquet` and the merged one hold the
    // CSV's values, cell by cell, with the units in the metadata.
    let whole_dir = tmp.path().join("whole");
    exec::write_output(&whole_dir, &sweep, None, &whole).unwrap();
    let merged_pq = tmp.path().join("merged.parquet");
    exec::write_parquet(&merged_pq, &merged).unwrap();
    for pq in [whole_dir.join(exec::RESULTS_PARQUET), merged_pq] {
        assert_parquet_holds(&pq, &whole);
    }

    // Both statuses appear: a 2 µm skew limit makes runs diverge, and they are rows.
    let text = String::from_utf8(whole_csv).unwrap();
    let diverged = text.lines().filter(|l| l.contains(",diverged,")).count();
    let ok = text.lines().filter(|l| l.contains(",ok,")).count();
    assert!(
        diverged > 0 && ok > 0,
        "{diverged} diverged, {ok} ok:\n{text}"
    );
    assert_eq!(diverged + ok, 24);
    // Draw k is the same plant for every controller and grid value.
    let col = |line: &str, i: usize| line.split(',').nth(i).unwrap().to_string();
    let lines: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(col(lines[1], 5), col(lines[9], 5));
    assert_ne!(col(lines[1], 5), col(lines[2], 5));
}

#[test]
fn a_value_the_scenario_rejects_is_located_in_the_sweep_file() {
    let tmp = tempfile::tempdir().unwrap();
    let text = "base = [\"base.toml\"]\n[grid]\n\"plant.mh_kg\" = [2.0, -1.0]\n";
    let sweep = Sweep::load(&write_sweep(tmp.path(), text)).unwrap();
    let e = run_campaign(&sweep, &CliEngine, &opts(None, 1)).unwrap_err();
    let s = e.to_string();
    assert!(s.contains("sweep.toml:3:"), "{s}");
    assert!(s.contains("run 1 sets plant.mh_kg = -1"), "{s}");
}

#[test]
fn a_duration_the_base_rejects_is_located_at_the_sweeps_duration() {
    let tmp = tempfile::tempdir().unwrap();
    let text = "base = [\"base.toml\"]\nduration_s = 1e6\n";
    let sweep = Sweep::load(&write_sweep(tmp.path(), text)).unwrap();
    let e = run_campaign(&sweep, &CliEngine, &opts(None, 1)).unwrap_err();
    let s = e.to_string();
    assert!(
        s.contains("sweep.toml:2:14: duration_s = 1000000 in base"),
        "{s}"
    );
}

#[test]
fn the_shipped_campaign_loads_and_every_run_checks() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../campaigns/s1-five-laws-mc.toml");
    let sweep = Sweep::load(&p).unwrap();
    assert_eq!(sweep.run_count(), 1000);
    sweep.check_all(&CliEngine).unwrap();
    let cols = sweep.value_columns();
    assert_eq!(
        cols,
        [
            "run",
            "base",
            "controller",
            "draw",
            "plant.kr_nm_per_rad",
            "plant.m1_kg",
            "plant.m2_kg",
            "plant.mh_kg"
        ]
    );
}
