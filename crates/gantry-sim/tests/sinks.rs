//! The streaming sinks against the in-memory log: the engine hands the same samples to a sink
//! as it keeps in a `SimLog`; the metrics accumulator gives `Metrics::compute_with`'s numbers to
//! the bit; the CSV sink writes numbers that read back exactly, twice the same bytes; the
//! decimator keeps every column's extremes.

use gantry_core::control::{AnyController, Arscr, ArscrParams, Pd, PdGains};
use gantry_sim::{
    simulate, simulate_into, ColumnSet, CsvSink, Decimator, Drive, Every, ForceProfile, Metrics,
    MetricsAccumulator, MetricsOptions, OpenLoop, Sample, SimConfig, SimError, SimLog, Sink,
    Window, COLUMNS,
};

fn cfg(duration_s: f64) -> SimConfig {
    SimConfig {
        duration_s,
        ..SimConfig::default()
    }
}

fn arscr(cfg: &SimConfig) -> AnyController {
    AnyController::Arscr(Arscr::new(ArscrParams::bench(), cfg.limits).unwrap())
}

fn pd(cfg: &SimConfig) -> AnyController {
    AnyController::Pd(Pd::new(PdGains::paper(), cfg.limits).unwrap())
}

fn run(cfg: &SimConfig, mut c: AnyController) -> SimLog {
    simulate(cfg, Drive::Closed(&mut c)).unwrap()
}

fn dbg(m: &Result<Metrics, gantry_sim::MetricsError>) -> String {
    format!("{m:?}")
}

fn streamed(cfg: &SimConfig, mut c: AnyController, window: Window) -> MetricsAccumulator {
    let mut acc = MetricsAccumulator::new(window, &MetricsOptions::default());
    let _ = simulate_into(cfg, Drive::Closed(&mut c), &mut acc);
    acc
}

#[test]
fn streamed_metrics_equal_the_batch_metrics_to_the_bit() {
    for (name, cfg, ctrl) in [
        ("ideal pd", cfg(2.0), pd as fn(&SimConfig) -> AnyController),
        ("ideal arscr", cfg(2.0), arscr),
        ("realistic arscr", SimConfig::realistic(), arscr),
    ] {
        let mut cfg = cfg;
        cfg.duration_s = 2.0;
        let log = run(&cfg, ctrl(&cfg));
        for (t0, t1) in [
            (0.0, 2.0),
            (0.5, 1.5),
            (1.0, 2.0),
            (0.0, 0.0013),
            (1.5, 2.5),
        ] {
            let acc = streamed(&cfg, ctrl(&cfg), Window::Span { t0_s: t0, t1_s: t1 });
            let batch = Metrics::compute_with(&log, t0, t1, &MetricsOptions::default());
            assert_eq!(dbg(&acc.finish()), dbg(&batch), "{name} [{t0}, {t1}]");
            assert!(acc.is_exact());
        }
        let whole = streamed(&cfg, ctrl(&cfg), Window::WholeRun);
        assert_eq!(
            dbg(&whole.finish()),
            dbg(&Metrics::whole_run(&log)),
            "{name}"
        );
    }
}

#[test]
fn streamed_metrics_of_a_diverged_run_equal_the_batch_ones_on_its_partial_log() {
    // Open loop, the motors pushed apart: the 2 mm skew limit stops the run early.
    let mut cfg = cfg(1.0);
    cfg.sanity.max_abs_skew_m = 2e-3;
    let push = OpenLoop::Profiles([
        ForceProfile::Constant { force_n: 500.0 },
        ForceProfile::Constant { force_n: -500.0 },
    ]);
    let Err(SimError::Diverged(d)) = simulate(&cfg, Drive::Open(&push)) else {
        panic!("the skew limit must stop the run");
    };
    assert!(d.log.len() > 10, "partial log kept: {}", d.log.len());
    let mut acc = MetricsAccumulator::new(Window::WholeRun, &MetricsOptions::default());
    let mut keep = SimLog::default();
    let r = simulate_into(&cfg, Drive::Open(&push), &mut (&mut acc, &mut keep));
    let Err(SimError::Diverged(d2)) = r else {
        panic!("streaming run must diverge the same way");
    };
    assert!(d2.log.is_empty(), "streaming keeps no log");
    assert_eq!((d2.signal, d2.t_s), (d.signal, d.t_s));
    // Debug text compares NaN fields too (NaN != NaN).
    assert!(format!("{:?}", keep.samples) == format!("{:?}", d.log.samples));
    assert_eq!(dbg(&acc.finish()), dbg(&Metrics::whole_run(&d.log)));
}

#[test]
fn streamed_metrics_reject_what_the_batch_rejects() {
    let log = run(&cfg(0.1), pd(&cfg(0.1)));
    for opt in [
        MetricsOptions {
            settle_tol: -1.0,
            ..MetricsOptions::default()
        },
        MetricsOptions {
            steady_tail_fraction: 0.0,
            ..MetricsOptions::default()
        },
        MetricsOptions {
            settle_band_m: f64::NAN,
            ..MetricsOptions::default()
        },
    ] {
        let mut acc = MetricsAccumulator::new(
            Window::Span {
                t0_s: 0.0,
                t1_s: 0.1,
            },
            &opt,
        );
        let mut c = pd(&cfg(0.1));
        simulate_into(&cfg(0.1), Drive::Closed(&mut c), &mut acc).unwrap();
        assert_eq!(
            dbg(&acc.finish()),
            dbg(&Metrics::compute_with(&log, 0.0, 0.1, &opt))
        );
        assert!(acc.finish().is_err());
    }
    let empty = MetricsAccumulator::new(Window::WholeRun, &MetricsOptions::default());
    assert_eq!(
        dbg(&empty.finish()),
        dbg(&Metrics::whole_run(&SimLog::default()))
    );
}

/// A long strictly decaying error fills the candidate list: the accumulator says it is no
/// longer exact, its memory stays bounded, and its settling time is never earlier than the
/// exact one.
#[test]
fn settle_candidates_are_bounded_and_merging_is_conservative() {
    let n = 20_000;
    let mut log = SimLog::with_capacity(1e-3, "synthetic", n);
    for k in 0..n {
        let t = k as f64 * 1e-3;
        let e = (-(t / 5.0)).exp() * 1e-3 + if k > n * 3 / 4 { 5e-4 } else { 0.0 };
        log.samples.push(Sample {
            t,
            x1: e,
            x_ref: 0.0,
            e_s: e,
            e_x: e,
            ..Sample::default()
        });
    }
    let opt = MetricsOptions::default();
    let mut acc = MetricsAccumulator::new(Window::WholeRun, &opt);
    log.samples.iter().fold(&mut acc, |a, s| {
        a.push(s);
        a
    });
    assert!(!acc.is_exact());
    assert!(acc.candidates() <= 7 * gantry_sim::metrics::MAX_SETTLE_CANDIDATES);
    let got = acc.finish().unwrap();
    let want = Metrics::whole_run(&log).unwrap();
    assert_eq!(got.e_s.max_abs, want.e_s.max_abs);
    assert_eq!(got.e_s.rms, want.e_s.rms);
    assert!(got.e_s.settling_time_s >= want.e_s.settling_time_s);
    assert_eq!(got.e_s.settle_s, want.e_s.settle_s);
}

fn csv_of(log: &SimLog) -> Vec<u8> {
    let mut buf = Vec::new();
    log.write_csv(&mut buf).unwrap();
    buf
}

#[test]
fn csv_numbers_read_back_exactly_and_absent_columns_are_left_out() {
    let c = cfg(0.3);
    for (ctrl, optional_kept) in [
        (arscr as fn(&SimConfig) -> AnyController, true),
        (pd, false),
    ] {
        let log = run(&c, ctrl(&c));
        let buf = csv_of(&log);
        let mut r = csv::Reader::from_reader(buf.as_slice());
        let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        let idx: Vec<usize> = header
            .iter()
            .map(|h| gantry_sim::column_index(h).expect("known column"))
            .collect();
        assert_eq!(
            header.iter().any(|h| h == "lyapunov_j"),
            optional_kept,
            "{header:?}"
        );
        assert!(header.iter().any(|h| h == "u1_unsat_n"));
        let mut rows = 0;
        for (k, rec) in r.records().enumerate() {
            let rec = rec.unwrap();
            let v = log.samples[k].values();
            for (f, &j) in rec.iter().zip(&idx) {
                let x: f64 = f.parse().unwrap();
                assert!(
                    x.to_bits() == v[j].to_bits() || x.is_nan() && v[j].is_nan(),
                    "row {k} {}: {f} vs {}",
                    COLUMNS[j].name,
                    v[j]
                );
            }
            rows += 1;
        }
        assert_eq!(rows, log.len());
    }
}

#[test]
fn csv_uses_exponents_for_tiny_numbers() {
    let mut log = SimLog::with_capacity(1e-3, "synthetic", 1);
    log.samples.push(Sample {
        t: 0.0,
        x1: 3.926988954987543e-11,
        u1: 4000.0,
        ..Sample::default()
    });
    let text = String::from_utf8(csv_of(&log)).unwrap();
    let row = text.lines().nth(1).unwrap();
    let fields: Vec<&str> = row.split(',').collect();
    assert_eq!(fields[0], "0");
    assert_eq!(fields[1], "3.926988954987543e-11");
    assert_eq!(fields[12], "4000");
}

#[test]
fn two_runs_write_byte_identical_logs() {
    let mut c = SimConfig::realistic();
    c.duration_s = 0.2;
    let a = csv_of(&run(&c, arscr(&c)));
    let b = csv_of(&run(&c, arscr(&c)));
    assert!(a.len() > 10_000);
    assert!(a == b, "logs differ");
}

#[test]
fn streaming_csv_equals_the_in_memory_writer() {
    let c = cfg(0.2);
    let direct = csv_of(&run(&c, arscr(&c)));
    let mut ctrl = arscr(&c);
    let mut sink = CsvSink::new(Vec::new());
    simulate_into(&c, Drive::Closed(&mut ctrl), &mut sink).unwrap();
    let (streamed, rows) = sink.finish().unwrap();
    assert_eq!(rows, 401);
    assert!(streamed == direct);
    // Every third sample: rows 0, 3, 6, …
    let mut ctrl = arscr(&c);
    let mut every = Every::new(CsvSink::with_columns(Vec::new(), ColumnSet::ALL), 3);
    simulate_into(&c, Drive::Closed(&mut ctrl), &mut every).unwrap();
    let (thin, rows) = every.inner.finish().unwrap();
    assert_eq!(rows, 134);
    let text = String::from_utf8(thin).unwrap();
    assert_eq!(
        text.lines().next().unwrap().split(',').count(),
        gantry_sim::log::N_COLUMNS
    );
    let t2: f64 = text
        .lines()
        .nth(2)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(t2, 3.0 * c.ts_s);
}

#[test]
fn decimator_keeps_every_columns_extremes_in_few_rows() {
    let c = cfg(2.0);
    let log = run(&c, arscr(&c));
    let mut d = Decimator::new(100);
    let mut ctrl = arscr(&c);
    simulate_into(&c, Drive::Closed(&mut ctrl), &mut d).unwrap();
    let thin = d.finish();
    assert!(thin.len() <= 2 * 100 + 1, "{} rows", thin.len());
    assert_eq!(thin.samples[0], log.samples[0], "sample 0 kept unchanged");
    assert_eq!(thin.samples.last().unwrap().t, 2.0);
    assert!(thin.samples.windows(2).all(|w| w[0].t < w[1].t));
    for (j, column) in COLUMNS.iter().enumerate().take(35) {
        let ext = |l: &SimLog, f: fn(f64, f64) -> f64| {
            l.samples.iter().map(|s| s.values()[j]).fold(f64::NAN, f)
        };
        assert_eq!(
            ext(&thin, f64::max).to_bits(),
            ext(&log, f64::max).to_bits(),
            "{}",
            column.name
        );
        assert_eq!(
            ext(&thin, f64::min).to_bits(),
            ext(&log, f64::min).to_bits()
        );
    }
}

/// `Decimator::push` evaluates the bucket formula only at bucket starts: the start it predicts
/// must be exactly where the per-sample formula changes bucket (so the thinned rows are the
/// ones the per-sample evaluation gave, bit for bit), including after the planned count.
#[test]
fn decimator_bucket_starts_are_where_the_bucket_formula_changes() {
    use gantry_sim::RunInfo;
    for planned in [0_u64, 1, 2, 3, 7, 100, 101, 1999, 4001, 40_001] {
        for buckets in [1_usize, 2, 3, 10, 2000] {
            let mut d = Decimator::new(buckets);
            d.start(&RunInfo {
                ts_s: 1e-3,
                controller: "t",
                planned_samples: planned,
            });
            let end = 2 * planned + 10;
            let mut k = 0;
            while k < end {
                let b = d.bucket_of(k);
                let next = d.next_bucket_start(k);
                let brute = (k + 1..=end).find(|&j| d.bucket_of(j) != b);
                match brute {
                    Some(j) => assert_eq!(next, j, "P {planned} B {buckets} k {k}"),
                    None => assert!(next > end, "P {planned} B {buckets} k {k}: {next}"),
                }
                k = next.min(end);
            }
        }
    }
}
