//! Figures and the sensitivity ranking of `gantry sweep` and `gantry merge`: the figures exist
//! and are valid SVG and PNG; a field that determines the objective ranks first with |ρ| ≈ 1;
//! merged shards draw the same bytes as the unsharded run; one run, no swept field and every
//! run failed do not panic and say what was skipped.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use gantry_campaign::Table;
use gantry_cli::sweepfig::{self, FieldKind};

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

fn ok(o: &Output) -> String {
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(0), "stdout:\n{out}\nstderr:\n{err}");
    out.into_owned()
}

/// Parses an SVG with usvg and a PNG with tiny-skia: both must be well-formed images.
fn assert_valid_images(dir: &Path, stem: &str) {
    let svg = fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
    let tree = resvg::usvg::Tree::from_str(&svg, &resvg::usvg::Options::default())
        .unwrap_or_else(|e| panic!("{stem}.svg is not valid SVG: {e}"));
    assert!(tree.size().width() > 100.0);
    let png = fs::read(dir.join(format!("{stem}.png"))).unwrap();
    let img = resvg::tiny_skia::Pixmap::decode_png(&png)
        .unwrap_or_else(|e| panic!("{stem}.png is not a valid PNG: {e}"));
    assert_eq!(
        (img.width(), img.height()),
        (
            tree.size().width().round() as u32,
            tree.size().height().round() as u32
        )
    );
}

/// The built-in campaign `campaigns/s1-five-laws-mc.toml` shortened: `draws` draws, runs of
/// 1 s, its base scenario named by absolute path.
fn shortened_campaign(dir: &Path, draws: usize) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let text = fs::read_to_string(root.join("campaigns/s1-five-laws-mc.toml")).unwrap();
    let base = root.join("scenarios/paper/s1-arscr.toml");
    let text = text
        .replace(
            "base = [\"../scenarios/paper/s1-arscr.toml\"]",
            &format!(
                "base = [{:?}]\nduration_s = 1.0",
                base.display().to_string()
            ),
        )
        .replace("draws = 200", &format!("draws = {draws}"));
    assert!(text.contains("duration_s = 1.0") && text.contains(&format!("draws = {draws}")));
    let p = dir.join("mc.toml");
    fs::write(&p, text).unwrap();
    p
}

fn files_of(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn the_shortened_builtin_campaign_writes_valid_figures_and_merged_shards_draw_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = shortened_campaign(tmp.path(), 4);
    let s = sweep.to_str().unwrap();
    let out = ok(&gantry(
        tmp.path(),
        &["sweep", s, "--out", "whole", "-j", "2"],
    ));
    assert!(out.contains("20 runs"), "{out}");
    assert!(out.contains("fields ranked in"), "{out}");
    let figs = tmp.path().join("whole/figures");
    let stems = [
        "sweep_errors",
        "sweep_sensitivity_plant_m1_kg",
        "sweep_sensitivity_plant_m2_kg",
        "sweep_sensitivity_plant_mh_kg",
        "sweep_sensitivity_plant_kr_nm_per_rad",
    ];
    for stem in stems {
        assert_valid_images(&figs, stem);
    }
    assert_eq!(files_of(&figs).len(), 2 * stems.len());
    let csv = fs::read_to_string(tmp.path().join("whole/sensitivity.csv")).unwrap();
    // Header, then 5 controllers × 4 fields.
    assert_eq!(csv.lines().count(), 1 + 5 * 4, "{csv}");
    assert!(csv.starts_with(sweepfig::SENSITIVITY_HEADER));
    let md = fs::read_to_string(tmp.path().join("whole/sensitivity.md")).unwrap();
    assert!(
        md.contains("| rank | field |") && md.contains("`plant.m2_kg`"),
        "{md}"
    );

    for i in 0..3 {
        let shard = format!("{i}/3");
        ok(&gantry(
            tmp.path(),
            &["sweep", s, "--shard", &shard, "--out", "parts", "-q"],
        ));
    }
    assert!(
        !tmp.path().join("parts/figures").exists(),
        "a shard draws no figures"
    );
    // Into a folder that does not exist yet (merge_into_a_new_folder: it used to fail writing
    // results.parquet there).
    ok(&gantry(
        tmp.path(),
        &["merge", "parts", "--out", "fresh/results.csv", "-q"],
    ));
    assert_eq!(
        fs::read(tmp.path().join("fresh/results.csv")).unwrap(),
        fs::read(tmp.path().join("whole/results.csv")).unwrap()
    );
    assert_eq!(
        files_of(&tmp.path().join("fresh/figures")),
        files_of(&figs),
        "merged figures differ from the unsharded run's"
    );
    for f in [sweepfig::SENSITIVITY_CSV, sweepfig::SENSITIVITY_MD] {
        assert_eq!(
            fs::read(tmp.path().join("fresh").join(f)).unwrap(),
            fs::read(tmp.path().join("whole").join(f)).unwrap(),
            "{f}"
        );
    }

    // --no-figures writes the tables only.
    ok(&gantry(
        tmp.path(),
        &["sweep", s, "--out", "bare", "-q", "--no-figures"],
    ));
    assert!(tmp.path().join("bare/results.csv").exists());
    assert!(!tmp.path().join("bare/figures").exists());
    assert!(!tmp.path().join("bare/sensitivity.csv").exists());
}

#[test]
fn a_one_run_campaign_draws_its_distribution_and_says_it_skipped_the_sensitivity() {
    let tmp = tempfile::tempdir().unwrap();
    fs::write(tmp.path().join("one.toml"), "duration_s = 0.3\n").unwrap();
    let out = ok(&gantry(tmp.path(), &["sweep", "one.toml", "--out", "o"]));
    assert!(out.contains("1 runs"), "{out}");
    assert!(
        out.contains("skipped: sensitivity figure: the sweep has no swept field"),
        "{out}"
    );
    assert_valid_images(&tmp.path().join("o/figures"), "sweep_errors");
    assert_eq!(files_of(&tmp.path().join("o/figures")).len(), 2);
    let csv = fs::read_to_string(tmp.path().join("o/sensitivity.csv")).unwrap();
    assert_eq!(csv.trim_end(), sweepfig::SENSITIVITY_HEADER);
}

#[test]
fn a_file_in_the_way_of_the_figures_is_refused_before_anything_runs() {
    let tmp = tempfile::tempdir().unwrap();
    fs::write(tmp.path().join("one.toml"), "duration_s = 0.3\n").unwrap();
    fs::create_dir(tmp.path().join("o")).unwrap();
    fs::write(tmp.path().join("o/sensitivity.csv"), "my notes\n").unwrap();
    let o = gantry(tmp.path(), &["sweep", "one.toml", "--out", "o"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("sensitivity.csv exists"), "{err}");
    assert!(!tmp.path().join("o/results.csv").exists());
    assert_eq!(
        fs::read_to_string(tmp.path().join("o/sensitivity.csv")).unwrap(),
        "my notes\n"
    );
}

/// A synthetic table: controllers `pd` and `arscr`, a grid field `g` (3 values), Monte Carlo
/// fields `a` (the objective is a monotone function of it) and `b` (noise); `bad(i)` marks
/// run `i` diverged.
fn synthetic(runs_per_law: usize, bad: impl Fn(usize) -> bool) -> Table {
    let columns = [
        "run",
        "base",
        "controller",
        "g_m",
        "draw",
        "a_kg",
        "b_kg",
        "status",
        "diverged_at_s",
        "ss_e_s_rms_m",
        "ss_e_x_rms_m",
        "ss_e_s_max_m",
    ]
    .map(String::from)
    .to_vec();
    let mut rows = Vec::new();
    let mut lcg: u64 = 12345;
    let mut noise = || {
        lcg = lcg
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (lcg >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut i = 0;
    for law in ["pd", "arscr"] {
        for k in 0..runs_per_law {
            let g = [1.0, 2.0, 3.0][k % 3];
            let a = 1.0 + 9.0 * noise();
            let b = noise();
            // e_s spans decades with a (log axis); e_x is constant.
            let es = 1e-8 * a.powi(4);
            let failed = bad(i);
            rows.push((
                i,
                vec![
                    i.to_string(),
                    "base.toml".into(),
                    law.into(),
                    format!("{g}"),
                    k.to_string(),
                    format!("{a}"),
                    format!("{b}"),
                    if failed { "diverged" } else { "ok" }.into(),
                    if failed { "0.5".into() } else { String::new() },
                    if failed {
                        "NaN".into()
                    } else {
                        format!("{es}")
                    },
                    "1e-6".into(),
                    format!("{}", 3.0 * es),
                ],
            ));
            i += 1;
        }
    }
    Table { columns, rows }
}

#[test]
fn the_field_that_determines_the_objective_ranks_first_with_rho_one() {
    let t = synthetic(200, |_| false);
    let f = sweepfig::build(&t, "synthetic").unwrap();
    assert!(f.skipped.is_empty(), "{:?}", f.skipped);
    for law in ["pd", "arscr"] {
        let rows: Vec<_> = f
            .sensitivity
            .iter()
            .filter(|r| r.controller == law)
            .collect();
        assert_eq!(rows.len(), 3, "{rows:?}");
        assert_eq!(rows[0].field, "a_kg");
        assert_eq!(rows[0].kind, FieldKind::MonteCarlo);
        assert_eq!(rows[0].rank, Some(1));
        assert!((rows[0].rho.unwrap() - 1.0).abs() < 1e-9, "{:?}", rows[0]);
        for r in &rows[1..] {
            assert!(
                r.rho.unwrap().abs() < 0.25,
                "noise field ranked high: {r:?}"
            );
        }
        let g = rows.iter().find(|r| r.field == "g_m").unwrap();
        assert_eq!(g.kind, FieldKind::Grid);
    }
    // The figures: errors (log axis: e_s spans 4 decades; µm) and one per field.
    let names: Vec<&str> = f.figures.iter().map(|x| x.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "sweep_errors",
            "sweep_sensitivity_g_m",
            "sweep_sensitivity_a_kg",
            "sweep_sensitivity_b_kg"
        ]
    );
    let errors = &f.figures[0];
    assert_eq!(
        errors.panels.len(),
        3,
        "the three error columns of the table"
    );
    assert!(errors.panels[0].log_y && errors.panels[0].y_label.contains("µm"));
    assert!(!errors.panels[1].log_y, "a constant e_x needs no log axis");
    // Grid field: median line plus the 5 % and 95 % lines; Monte Carlo: a scatter.
    let grid = &f.figures[1].panels[0];
    assert_eq!(grid.series.len(), 3);
    assert_eq!(grid.series[0].points.len(), 3, "one median per grid value");
    assert_eq!(
        f.figures[2].panels[0].series[0].dash,
        gantry_cli::plot::Dash::Points
    );
    let csv = sweepfig::sensitivity_csv(&f.sensitivity).unwrap();
    assert!(
        csv.contains("\nbase.toml,pd,a_kg,monte_carlo,200,0,1.0000,1\n"),
        "{csv}"
    );
}

#[test]
fn failed_runs_are_counted_on_the_figures_and_rank_as_the_worst() {
    // Every 10th run of each law diverges.
    let t = synthetic(50, |i| i % 10 == 3);
    let f = sweepfig::build(&t, "synthetic").unwrap();
    let note = f.figures[0].notes.join(" ");
    assert!(
        note.contains("PD 5 of 50") && note.contains("ARSCR 5 of 50"),
        "{note}"
    );
    let pd_curve = &f.figures[0].panels[0].series[0];
    assert_eq!(pd_curve.points.len(), 45, "diverged runs are not drawn");
    assert!(
        pd_curve.points.last().unwrap().0 < 0.91,
        "the curve stops short of 1"
    );
    let a = f
        .sensitivity
        .iter()
        .find(|r| r.controller == "pd" && r.field == "a_kg")
        .unwrap();
    assert_eq!(a.failed, 5);
    assert!(a.rho.unwrap() > 0.5, "{a:?}");
}

#[test]
fn every_run_failed_or_one_run_or_no_runs_do_not_panic() {
    let tmp = tempfile::tempdir().unwrap();
    let all_bad = synthetic(6, |_| true);
    let f = sweepfig::build(&all_bad, "bad").unwrap();
    assert!(f.figures.is_empty());
    assert!(
        f.skipped
            .iter()
            .any(|s| s.contains("every run failed or diverged (12 runs)")),
        "{:?}",
        f.skipped
    );
    assert!(f
        .sensitivity
        .iter()
        .all(|r| r.rho.is_none() && r.failed == 6));
    let written = sweepfig::write(tmp.path(), &f, "bad").unwrap();
    assert_eq!(written.len(), 2, "the ranking only: {written:?}");
    let md = fs::read_to_string(tmp.path().join(sweepfig::SENSITIVITY_MD)).unwrap();
    assert!(
        md.contains("the field or the objective is constant"),
        "{md}"
    );

    let mut one = synthetic(1, |_| false);
    one.rows.truncate(1);
    let f = sweepfig::build(&one, "one").unwrap();
    assert_eq!(f.figures.len(), 1, "the distribution only");
    assert!(
        f.skipped.iter().any(|s| s.contains("one run")),
        "{:?}",
        f.skipped
    );
    assert!(f.sensitivity.iter().all(|r| r.rho.is_none()));
    for fig in &f.figures {
        fig.to_svg().unwrap();
    }

    let mut empty = synthetic(1, |_| false);
    empty.rows.clear();
    let f = sweepfig::build(&empty, "empty").unwrap();
    assert!(f.figures.is_empty() && f.sensitivity.is_empty());
    assert!(!f.skipped.is_empty());
    let no_status = Table {
        columns: vec!["run".into()],
        rows: Vec::new(),
    };
    assert!(sweepfig::build(&no_status, "x").is_err());
}

#[test]
fn a_scatter_is_bounded_to_max_points() {
    let t = synthetic(5000, |_| false);
    let f = sweepfig::build(&t, "big").unwrap();
    for fig in &f.figures {
        for p in &fig.panels {
            for s in &p.series {
                assert!(s.points.len() <= sweepfig::MAX_POINTS, "{}", fig.name);
            }
        }
    }
    let a = f
        .figures
        .iter()
        .find(|x| x.name == "sweep_sensitivity_a_kg")
        .unwrap();
    assert_eq!(a.panels[0].series[0].points.len(), sweepfig::MAX_POINTS);
}

#[test]
fn a_categorical_grid_axis_is_drawn_by_level_and_not_ranked() {
    // As campaigns/estimators-realistic.toml: a grid over `estimator.kind` (words).
    let mut t = synthetic(30, |_| false);
    let g = t.columns.iter().position(|c| c == "g_m").unwrap();
    t.columns[g] = "estimator.kind".into();
    for (_, r) in &mut t.rows {
        r[g] = match r[g].as_str() {
            "1" => "sensors",
            "2" => "kalman",
            _ => "low_pass",
        }
        .into();
    }
    let f = sweepfig::build(&t, "categorical").unwrap();
    let row = f
        .sensitivity
        .iter()
        .find(|r| r.field == "estimator.kind" && r.controller == "pd")
        .unwrap();
    assert_eq!((row.rho, row.rank), (None, None));
    assert!(
        row.why.as_deref().unwrap().contains("categorical"),
        "{row:?}"
    );
    let fig = f
        .figures
        .iter()
        .find(|x| x.name == "sweep_sensitivity_estimator_kind")
        .unwrap();
    let notes = fig.notes.join(" ");
    assert!(
        notes.contains("Levels: 0 = sensors, 1 = kalman, 2 = low_pass."),
        "{notes}"
    );
    assert_eq!(
        fig.panels[0].series[0].points.len(),
        3,
        "a median per level"
    );
    fig.to_svg().unwrap();
}
