//! The estimator table and figure of `docs/ESTIMATORS.md` from the results of
//! `gantry sweep campaigns/estimators-realistic.toml`: a Markdown table (steady-state e_s and
//! e_x RMS per controller and estimator, µm) on stdout, and grouped bars as SVG and PNG.
//!
//! ```sh
//! gantry sweep campaigns/estimators-realistic.toml --out out/estimators-realistic
//! cargo run --release -p gantry-cli --example estimator_figure -- \
//!     out/estimators-realistic/results.csv docs/img/estimators.svg
//! ```

use std::path::Path;
use std::process::ExitCode;

use gantry_cli::plot::{Figure, Panel, Series};
use gantry_cli::report::controller_label;
use gantry_cli::scenario::ControllerKind;
use plotters::style::RGBColor;

const CONTROLLERS: [(&str, ControllerKind); 5] = [
    ("pd", ControllerKind::Pd),
    ("ccc", ControllerKind::Ccc),
    ("master_slave", ControllerKind::MasterSlave),
    ("rscr", ControllerKind::Rscr),
    ("arscr", ControllerKind::Arscr),
];

const ESTIMATORS: [(&str, &str, RGBColor); 5] = [
    (
        "sensors",
        "none (sim 500 Hz low-pass)",
        RGBColor(90, 90, 90),
    ),
    ("low_pass", "low-pass 500 Hz", RGBColor(31, 119, 180)),
    ("kalman", "Kalman", RGBColor(255, 127, 14)),
    (
        "kalman_disturbance",
        "Kalman + disturbance",
        RGBColor(44, 160, 44),
    ),
    (
        "disturbance",
        "DOB 40 Hz (cancelling)",
        RGBColor(214, 39, 40),
    ),
];

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [csv_path, svg_path] = args.as_slice() else {
        return Err("usage: estimator_figure RESULTS.csv OUT.svg (a PNG is written beside)".into());
    };
    let mut rd = csv::Reader::from_path(csv_path).map_err(|e| format!("{csv_path}: {e}"))?;
    let head = rd
        .headers()
        .map_err(|e| format!("{csv_path}: {e}"))?
        .clone();
    let col = |n: &str| {
        head.iter()
            .position(|c| c == n)
            .ok_or_else(|| format!("{csv_path}: no column `{n}` (a gantry sweep results.csv?)"))
    };
    let (cc, ce, cs, cx, cst) = (
        col("controller")?,
        col("estimator.kind")?,
        col("ss_e_s_rms_m")?,
        col("ss_e_x_rms_m")?,
        col("status")?,
    );
    // [controller][estimator] = (e_s, e_x) in µm, NaN when missing, +∞ when not ok.
    let mut v = [[(f64::NAN, f64::NAN); 5]; 5];
    for rec in rd.records() {
        let r = rec.map_err(|e| format!("{csv_path}: {e}"))?;
        let (Some(i), Some(j)) = (
            CONTROLLERS.iter().position(|(c, _)| Some(*c) == r.get(cc)),
            ESTIMATORS
                .iter()
                .position(|(e, _, _)| Some(*e) == r.get(ce)),
        ) else {
            continue;
        };
        let num = |c: usize| r.get(c).and_then(|s| s.parse::<f64>().ok());
        v[i][j] = if r.get(cst) == Some("ok") {
            (
                num(cs).unwrap_or(f64::NAN) * 1e6,
                num(cx).unwrap_or(f64::NAN) * 1e6,
            )
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
    }
    // The table.
    let cell = |x: f64| {
        if x == f64::INFINITY {
            "diverged".to_string()
        } else if !x.is_finite() {
            "–".to_string()
        } else if x >= 100.0 {
            format!("{x:.0}")
        } else if x >= 10.0 {
            format!("{x:.1}")
        } else {
            format!("{x:.2}")
        }
    };
    let mut t = String::from("| controller |");
    for (_, name, _) in ESTIMATORS {
        t.push_str(&format!(" {name} |"));
    }
    t.push_str("\n|---|");
    t.push_str(&"---:|".repeat(ESTIMATORS.len()));
    t.push('\n');
    for (i, (_, k)) in CONTROLLERS.iter().enumerate() {
        t.push_str(&format!("| {} |", controller_label(*k)));
        for x in v[i] {
            t.push_str(&format!(" {} / {} |", cell(x.0), cell(x.1)));
        }
        t.push('\n');
    }
    print!("Steady-state RMS e_s / e_x (µm), S1, realistic bench, one-sample delay:\n\n{t}");
    // The figure: per error, grouped bars (one group per controller, one bar per estimator).
    let mut panels = Vec::new();
    for (what, pick) in [("e_s", 0usize), ("e_x", 1usize)] {
        let mut p = Panel::new(
            format!("S1, realistic bench — steady-state {what} RMS"),
            "controller",
            &format!("ss {what} RMS (µm)"),
        )
        .log()
        .x_fixed(0.4, 5.6);
        let floor = v
            .iter()
            .flatten()
            .map(|x| if pick == 0 { x.0 } else { x.1 })
            .filter(|x| x.is_finite() && *x > 0.0)
            .fold(f64::INFINITY, f64::min)
            / 2.0;
        for (i, (_, k)) in CONTROLLERS.iter().enumerate() {
            p = p.mark(i as f64 + 0.62, controller_label(*k));
            for (j, (_, name, color)) in ESTIMATORS.iter().enumerate() {
                let y = if pick == 0 { v[i][j].0 } else { v[i][j].1 };
                if !y.is_finite() || !floor.is_finite() {
                    continue;
                }
                let x = i as f64 + 1.0 + (j as f64 - 2.0) * 0.15;
                let label = if i == 0 { *name } else { "" };
                p = p.with(Series::line(label, *color, vec![(x, floor), (x, y)]).with_width(9));
            }
        }
        panels.push(p);
    }
    let fig = Figure::new(
        "estimators",
        "Every controller with every estimator (S1, realistic bench, one-sample delay)",
        panels,
        1,
        (900, 360),
    )
    .note(
        "Bars from left to right in each group: no estimator (the simulator's 500 Hz low-pass \
         velocity), the 500 Hz low-pass estimator, Kalman, Kalman with a disturbance state, \
         the 40 Hz disturbance observer cancelling its estimate. Gains as printed, not re-tuned \
         per estimator. Missing bars: the run diverged.",
    );
    let svg = fig.to_svg().map_err(|e| e.to_string())?;
    std::fs::write(svg_path, svg).map_err(|e| format!("{svg_path}: {e}"))?;
    let png = Path::new(svg_path).with_extension("png");
    fig.write_png(&png).map_err(|e| e.to_string())?;
    eprintln!("wrote {svg_path} and {}", png.display());
    Ok(())
}
