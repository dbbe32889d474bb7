//! The CSV sink copies a column's text when its value repeats instead of formatting it again,
//! and builds each row in a fixed buffer (issue 10, output speed). Its bytes must be those of
//! the plain writer: every value formatted by `push_f64`, comma-separated, one row per line.

use gantry_core::control::{Arscr, ArscrParams};
use gantry_core::PlantParams;
use gantry_sim::csv_sink::push_f64;
use gantry_sim::{run_closed_loop, ColumnSet, CsvSink, Sample, SimConfig, Sink, COLUMNS};

/// The plain writer: header, then every value through `push_f64`.
fn plain_csv(samples: &[Sample], cols: ColumnSet) -> Vec<u8> {
    let idx: Vec<usize> = cols.indices().collect();
    let mut out = Vec::new();
    let names: Vec<&str> = idx.iter().map(|&i| COLUMNS[i].name).collect();
    out.extend_from_slice(names.join(",").as_bytes());
    out.push(b'\n');
    let mut buf = ryu::Buffer::new();
    for s in samples {
        let v = s.values();
        for (n, &i) in idx.iter().enumerate() {
            if n > 0 {
                out.push(b',');
            }
            push_f64(&mut out, &mut buf, v[i]);
        }
        out.push(b'\n');
    }
    out
}

fn sink_csv(samples: &[Sample], cols: ColumnSet) -> Vec<u8> {
    let mut sink = CsvSink::with_columns(Vec::new(), cols);
    for s in samples {
        sink.push(s);
    }
    let (bytes, rows) = sink.finish().unwrap();
    assert_eq!(rows, samples.len() as u64);
    bytes
}

#[test]
fn csv_with_repeated_values_is_byte_identical_to_plain_formatting() {
    // Values that repeat, change sign of zero, go non-finite and come back, and the longest
    // texts (24 bytes), column by column in every row.
    let specials = [
        0.0,
        -0.0,
        0.0,
        1.0,
        1.0,
        f64::NAN,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        -2.2250738585072014e-308,
        -2.2250738585072014e-308,
        3.926988954987543e-11,
        f64::MAX,
        f64::MIN_POSITIVE,
        5e-324,
        -1.5,
        0.1 + 0.2,
        1e21,
        1e-7,
        123456.0,
    ];
    let samples: Vec<Sample> = (0..200)
        .map(|k| {
            let mut v = [0.0; COLUMNS.len()];
            for (j, x) in v.iter_mut().enumerate() {
                // Column j changes every (j % 4 + 1) rows: some columns repeat, some never do.
                *x = specials[(k / (j % 4 + 1) + j) % specials.len()];
            }
            Sample::from_values(&v)
        })
        .collect();
    assert_eq!(
        sink_csv(&samples, ColumnSet::ALL),
        plain_csv(&samples, ColumnSet::ALL)
    );
}

#[test]
fn csv_of_a_closed_loop_run_is_byte_identical_to_plain_formatting() {
    let cfg = SimConfig {
        plant: PlantParams::paper_true_bench(),
        duration_s: 0.5,
        ..SimConfig::default()
    };
    let mut c = Arscr::new(ArscrParams::bench(), cfg.limits).unwrap();
    let log = run_closed_loop(&cfg, &mut c).unwrap();
    let cols = ColumnSet::for_first_sample(&log.samples()[0]);
    let mut written = Vec::new();
    log.write_csv(&mut written).unwrap();
    assert_eq!(written, plain_csv(log.samples(), cols));
    assert_eq!(written.iter().filter(|&&b| b == b'\n').count(), 1002);
}
