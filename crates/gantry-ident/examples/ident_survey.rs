//! The identification on the benches and excitations of the tests, printed as a table of
//! relative errors and interval half-widths (the numbers of docs/IDENTIFICATION.md):
//!
//! `cargo run --release -p gantry-ident --example ident_survey [ideal|realistic|skew|realistic-skew] [SEEDS] [DITHER_N]`

use gantry_ident::{identify, IdentOptions};

#[path = "../tests/common/mod.rs"]
mod common;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let case = args.first().map_or("ideal", String::as_str);
    let seeds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let amp: Option<f64> = args.get(2).and_then(|s| s.parse().ok());
    let (realistic, skew) = match case {
        "ideal" => (false, 0.0),
        "realistic" => (true, 0.0),
        "skew" => (false, common::SKEW_DITHER_N),
        "realistic-skew" => (true, common::SKEW_DITHER_N),
        other => {
            eprintln!("unknown case `{other}`: ideal, realistic, skew or realistic-skew");
            std::process::exit(2);
        }
    };
    let guard: Option<f64> = std::env::var("GUARD").ok().and_then(|s| s.parse().ok());
    let no_offsets = std::env::var("NO_OFFSETS").is_ok();
    let mut opt = IdentOptions::default();
    if let Some(g) = guard {
        opt.standstill_guard_periods = g;
    }
    opt.fit_force_offsets = !no_offsets;
    let mut hits = [0usize; 9];
    let mut est = [0usize; 9];
    for seed in 0..seeds {
        let e = common::Experiment {
            realistic,
            skew_dither_n: if skew > 0.0 { amp.unwrap_or(skew) } else { 0.0 },
            ..common::Experiment::ideal(100 + seed)
        };
        let (truth, log) = common::run(&e);
        let s = log.samples();
        let max_skew = s.iter().map(|r| (r.x2 - r.x1).abs()).fold(0.0, f64::max);
        let max_u = s
            .iter()
            .map(|r| r.u1.abs().max(r.u2.abs()))
            .fold(0.0, f64::max);
        let id = identify(&common::dataset(&log), &opt).expect("identify");
        println!(
            "{case} seed {}: max |skew| {:.1} µm, max |u| {:.0} N, cond {:.3e} (estimated {:.1}), \
             residual {:.3} / {:.3} N RMS, offsets {:.2} / {:.2} N",
            100 + seed,
            max_skew * 1e6,
            max_u,
            id.condition_number,
            id.condition_number_estimated,
            id.rms_residual_n[0],
            id.rms_residual_n[1],
            id.force_offset_n[0],
            id.force_offset_n[1]
        );
        for (j, p) in id.params.iter().enumerate() {
            let rel = (p.value - truth[j]) / truth[j];
            let inside = p.ci95[0] <= truth[j] && truth[j] <= p.ci95[1];
            if p.is_estimated() {
                est[j] += 1;
                hits[j] += usize::from(inside);
            }
            println!(
                "  {:3} {:>12.5} true {:>9.3} err {:+8.4} % ±{:7.4} % {} {}",
                p.name,
                p.value,
                truth[j],
                rel * 100.0,
                p.rel_half_width * 100.0,
                if inside { "in " } else { "OUT" },
                if p.is_estimated() {
                    "estimated".to_string()
                } else {
                    format!("{:?}", p.status)
                }
            );
        }
    }
    println!("coverage (hits / estimated of {seeds}): {hits:?} / {est:?}");
}
