//! `gantry identify`: from a log to ξ0, ξmin, ξmax, a scenario of the machine, a validation
//! figure, a Bode plot of both modes and a one-page report (the work is in `gantry-ident`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use gantry_core::params::XI_NAMES;
use gantry_ident::frf::{modal_frfs, welch_psd, Frf};
use gantry_ident::{
    identify as run_identify, read_csv_path, ColumnMap, IdentError, IdentOptions, Identification,
    Status,
};
use plotters::style::RGBColor;

use crate::diag::{CliError, Diagnostic};
use crate::outdir::StagedDir;
use crate::plot::{decimate_minmax, Figure, Panel, Series};
use crate::say::say;

/// Options of `gantry identify`.
#[derive(Clone, Debug, Default)]
pub struct IdentifyOptions {
    /// The log (CSV).
    pub log: PathBuf,
    /// Column mapping `key=column,...` (see `gantry_ident::ColumnMap::parse`).
    pub columns: Option<String>,
    /// Output folder (default `out/identify-<log stem>`).
    pub out: Option<PathBuf>,
    /// Cut-off of the zero-phase low-pass, Hz (default 40).
    pub cutoff_hz: Option<f64>,
    /// Motor distance `L_b`, m (default 0.8).
    pub lb_m: Option<f64>,
    /// Fit the Coulomb feature's width by the nonlinear step.
    pub fit_coulomb_width: bool,
    /// No summary on stdout.
    pub quiet: bool,
}

fn bad(e: IdentError) -> CliError {
    match e {
        IdentError::Log(l) => {
            let file = if l.line > 0 {
                format!("{}:{}", l.file, l.line)
            } else {
                l.file.clone()
            };
            let mut msg = String::new();
            if !l.column.is_empty() {
                let _ = write!(msg, "column `{}`", l.column);
                if !l.value.is_empty() {
                    let _ = write!(msg, " = {}", l.value);
                }
                msg.push_str(": ");
            }
            msg.push_str(&l.reason);
            CliError::from(Diagnostic::file_level(&file, msg))
        }
        other => CliError::BadOption(other.to_string()),
    }
}

/// The identification experiments `gantry example --identification NAME` prints: name, what it
/// excites, the scenario (the files of `scenarios/identification/`, compiled in).
pub const IDENTIFICATION_EXAMPLES: [(&str, &str, &str); 2] = [
    (
        "closed-loop-sine",
        "the nine parameters except mb: PD on a 1 Hz sine, end-effector moving, 10 s",
        include_str!("../../../scenarios/identification/closed-loop-sine.toml"),
    ),
    (
        "open-loop-skew-chirp",
        "the common mode's Bode plot: open-loop chirps 2-25 Hz on both motors, 8 s",
        include_str!("../../../scenarios/identification/open-loop-skew-chirp.toml"),
    ),
];

/// `gantry example --identification NAME`: prints that experiment's scenario, or with `list`
/// the names and what each excites. An unknown name is a usage error (exit 2) listing them.
pub fn example(name: &str) -> Result<(), CliError> {
    if name == "list" {
        let mut text = String::new();
        for (n, what, _) in IDENTIFICATION_EXAMPLES {
            let _ = writeln!(text, "{n:22} {what}");
        }
        let _ = write!(
            text,
            "{:22} mb (and kr): a differential chirp added to the loop's forces; not a scenario \
             field yet, see docs/IDENTIFICATION.md (gantry_ident::SkewDither)",
            "(skew dither)"
        );
        return say(&text);
    }
    match IDENTIFICATION_EXAMPLES.iter().find(|(n, _, _)| *n == name) {
        Some((_, _, toml)) => say(toml.trim_end_matches('\n')),
        None => Err(CliError::BadOption(format!(
            "--identification {name}: unknown experiment; expected list, {}",
            IDENTIFICATION_EXAMPLES
                .iter()
                .map(|(n, _, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

/// `gantry identify LOG`: see the module doc. Nothing is written unless everything succeeds.
pub fn identify(opt: &IdentifyOptions) -> Result<(), CliError> {
    let map = match &opt.columns {
        Some(spec) => ColumnMap::parse(spec).map_err(bad)?,
        None => ColumnMap::default(),
    };
    let mut io = IdentOptions::default();
    if let Some(c) = opt.cutoff_hz {
        io.cutoff_hz = c;
    }
    if let Some(l) = opt.lb_m {
        io.lb_m = l;
    }
    io.fit_sign_width = opt.fit_coulomb_width;
    io.validate().map_err(bad)?;
    let out = opt.out.clone().unwrap_or_else(|| {
        let stem = opt
            .log
            .file_stem()
            .map_or("log".into(), |s| s.to_string_lossy().into_owned());
        PathBuf::from("out").join(format!("identify-{stem}"))
    });
    crate::outdir::check_out_path(&out)?;
    let data = read_csv_path(&opt.log, &map).map_err(bad)?;
    let id = run_identify(&data, &io).map_err(bad)?;
    let (common, diff) = modal_frfs(&data, io.lb_m).map_err(bad)?;
    let figs = [
        validation_figure(&id)?,
        bode_figure(&common, &diff, &id, io.lb_m),
    ];
    let snippet = scenario_snippet(&id, &io, &opt.log);
    let source = std::fs::canonicalize(&opt.log)
        .unwrap_or_else(|_| opt.log.clone())
        .display()
        .to_string();
    let dir = StagedDir::prepare(
        &out,
        crate::outdir::Owner {
            command: std::env::args().collect::<Vec<_>>().join(" "),
            source,
        },
        crate::outdir::OutOptions {
            force: false,
            default_location: opt.out.is_none(),
        },
    )?;
    let mut svgs = Vec::new();
    for f in &figs {
        let svg = f.to_svg()?;
        dir.write(format!("figures/{}.svg", f.name), &svg)?;
        dir.with_file(format!("figures/{}.png", f.name), |p| f.write_png(p))?;
        svgs.push(f.name.clone());
    }
    dir.write("identified.toml", &snippet)?;
    dir.write("estimates.csv", estimates_csv(&id))?;
    let table = estimates_markdown(&id);
    dir.write(
        "report.md",
        report_markdown(&id, &table, &common, &diff, &opt.log, &io),
    )?;
    let final_dir = dir.commit()?;
    if !opt.quiet {
        say(&table)?;
        say(&format!(
            "condition number {:.3e} (all nine, scaled columns), {:.3e} (estimated ones); R² = {:.6}; \
             force offsets {:.2} N / {:.2} N",
            id.condition_number,
            id.condition_number_estimated,
            id.r_squared,
            id.force_offset_n[0],
            id.force_offset_n[1]
        ))?;
        for p in id.params.iter().filter(|p| !p.is_estimated()) {
            if let Status::FixedToPrior { reason, hint } = &p.status {
                say(&format!(
                    "not identified: {} ({reason}); to determine it: {hint}",
                    p.name
                ))?;
            }
        }
        say(&format!(
            "Outputs in {}: identified.toml, report.md, estimates.csv, figures/*.svg and *.png",
            final_dir.display()
        ))?;
    }
    Ok(())
}

fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return "∞".into();
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.4e}")
    } else {
        format!("{v:.4}")
    }
}

/// The estimates as a Markdown table.
pub fn estimates_markdown(id: &Identification) -> String {
    let mut s = String::from(
        "| ξ | estimate | SE | 95 % interval | ±rel | status | ξ0 | ξmin | ξmax |\n\
         |---|---:|---:|---|---:|---|---:|---:|---:|\n",
    );
    for (j, p) in id.params.iter().enumerate() {
        let (status, interval) = match &p.status {
            Status::Estimated => (
                "estimated".to_string(),
                format!("[{}, {}]", fmt_num(p.ci95[0]), fmt_num(p.ci95[1])),
            ),
            Status::FixedToPrior { .. } => (
                "**not identified**: prior kept".to_string(),
                format!(
                    "(when free: {} ± {})",
                    fmt_num(0.5 * (p.ci95[0] + p.ci95[1])),
                    fmt_num(0.5 * (p.ci95[1] - p.ci95[0]))
                ),
            ),
        };
        let _ = writeln!(
            s,
            "| {} ({}) | {} | {} | {} | {:.1} % | {} | {} | {} | {} |",
            p.name,
            p.unit,
            fmt_num(p.value),
            fmt_num(p.std_err),
            interval,
            p.rel_half_width * 100.0,
            status,
            fmt_num(id.bounds.xi0[j]),
            fmt_num(id.bounds.xi_min[j]),
            fmt_num(id.bounds.xi_max[j]),
        );
    }
    s
}

fn estimates_csv(id: &Identification) -> String {
    let mut s = String::from(
        "name,unit,value,std_err,ci95_low,ci95_high,rel_half_width,estimated,xi0,xi_min,xi_max\n",
    );
    for (j, p) in id.params.iter().enumerate() {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            p.name,
            p.unit,
            p.value,
            p.std_err,
            p.ci95[0],
            p.ci95[1],
            p.rel_half_width,
            p.is_estimated(),
            id.bounds.xi0[j],
            id.bounds.xi_min[j],
            id.bounds.xi_max[j]
        );
    }
    s
}

fn list(v: &[f64; 9]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", items.join(", "))
}

/// A runnable scenario of the identified machine: its plant, and ARSCR started from the
/// identified `ξ0` within the derived bounds.
pub fn scenario_snippet(id: &Identification, io: &IdentOptions, log: &Path) -> String {
    let xi = id.xi();
    let b = &id.bounds;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Written by `gantry identify {}`.\n# The plant is the identified machine; \
         ARSCR starts from the identified ξ0 within bounds from the\n# 99.9 % intervals \
         (at least ±10 %); parameters the log did not determine keep the prior.",
        log.display()
    );
    let unid = id.unidentified();
    if !unid.is_empty() {
        let _ = writeln!(s, "# Not identified (prior kept): {}.", unid.join(", "));
    }
    let _ = writeln!(
        s,
        "name = \"identified\"\ndescription = \"ARSCR on S1 on the identified machine.\"\n\
         duration_s = 20.0\n\n[plant]\npreset = \"paper\"\nm1_kg = {:?}\nm2_kg = {:?}\nmb_kg = {:?}\n\
         mh_kg = {:?}\nviscous_n_s_per_m = [{:?}, {:?}]\ncoulomb_n = [{:?}, {:?}]\n\
         kr_nm_per_rad = {:?}\nlb_m = {:?}\n",
        xi[0], xi[1], xi[2], xi[3], xi[4], xi[5], xi[6], xi[7], xi[8], io.lb_m
    );
    let _ = writeln!(
        s,
        "[controller]\nkind = \"arscr\"\npreset = \"bench\"\n\n[controller.arscr]\n\
         # ξ = ({})\nxi0 = {}\nxi_min = {}\nxi_max = {}\nlb_m = {:?}\n\n[reference]\nkind = \"s1\"",
        XI_NAMES.join(", "),
        list(&b.xi0),
        list(&b.xi_min),
        list(&b.xi_max),
        io.lb_m
    );
    s
}

const BLUE: RGBColor = RGBColor(0, 114, 178);
const RED: RGBColor = RGBColor(213, 94, 0);
const BLACK: RGBColor = RGBColor(0, 0, 0);

fn validation_figure(id: &Identification) -> Result<Figure, CliError> {
    let r = &id.regression;
    let n = r.t_s.len();
    let mut panels = Vec::new();
    let mut resid = [Vec::with_capacity(n), Vec::with_capacity(n)];
    for (m, res) in resid.iter_mut().enumerate() {
        let meas: Vec<f64> = (0..n).map(|k| r.y[2 * k + m]).collect();
        let pred: Vec<f64> = (0..n).map(|k| id.predicted_n[2 * k + m]).collect();
        *res = meas.iter().zip(&pred).map(|(a, b)| a - b).collect();
        panels.push(
            Panel::new(
                format!(
                    "motor {}: measured (filtered) vs predicted force, residual RMS {:.3} N",
                    m + 1,
                    id.rms_residual_n[m]
                ),
                "t (s)",
                &format!("u{} (N)", m + 1),
            )
            .with(Series::line(
                "measured",
                BLACK,
                decimate_minmax(&r.t_s, &meas, 1500),
            ))
            .with(Series::dashed(
                "predicted",
                RED,
                decimate_minmax(&r.t_s, &pred, 1500),
            )),
        );
    }
    let nseg = gantry_ident::frf::default_segment(n, r.fs_hz, 2.0);
    let mut psd = Panel::new(
        "residual spectrum (kept samples; gaps near standstills closed)",
        "f (Hz)",
        "PSD (N²/Hz)",
    )
    .log();
    for (m, c) in [(0, BLUE), (1, RED)] {
        let (f, p) = welch_psd(&resid[m], r.fs_hz, nseg).map_err(bad)?;
        psd = psd.with(Series::line(
            format!("motor {}", m + 1),
            c,
            f.into_iter().zip(p).collect(),
        ));
    }
    panels.push(psd);
    Ok(Figure {
        name: "validation".into(),
        title: "Identified model against the log".into(),
        panels,
        columns: 1,
        panel_px: (1000, 280),
        notes: Vec::new(),
    })
}

fn db(h: f64) -> f64 {
    20.0 * h.max(1e-300).log10()
}

fn bode_figure(common: &Frf, diff: &Frf, id: &Identification, lb_m: f64) -> Figure {
    let xi = id.xi();
    let l = 0.5 * lb_m;
    // Linear models from the identified ξ (Coulomb friction omitted): common mode
    // M11·ẍ + (B1 + B2)·ẋ = u1 + u2; differential M22·θ̈ + ℓ²(B1 + B2)·θ̇ + kr·θ = τ (h = 0.1 m).
    let h = 0.1;
    let m11 = xi[0] + xi[1] + xi[2] + xi[3];
    let m22 = (xi[0] + xi[1]) * l * l + xi[2] * lb_m * lb_m / 12.0 + xi[3] * h * h;
    let (bc, bd) = (xi[4] + xi[5], l * l * (xi[4] + xi[5]));
    let model = |f: f64, m: f64, b: f64, k: f64| {
        let w = 2.0 * std::f64::consts::PI * f;
        let re = k - m * w * w;
        let im = b * w;
        let mag = 1.0 / (re * re + im * im).sqrt();
        (mag, -im.atan2(re).to_degrees())
    };
    let fmax = 60.0;
    let pick = |frf: &Frf, g: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        frf.f_hz
            .iter()
            .enumerate()
            .filter(|(_, &f)| f <= fmax)
            .map(|(i, &f)| (f, g(i)))
            .collect()
    };
    let mut panels = Vec::new();
    for (name, frf, m, b, k, unit) in [
        (
            "common mode x / (u1 + u2)",
            common,
            m11,
            bc,
            0.0,
            "dB re 1 m/N",
        ),
        (
            "differential mode θ / τ",
            diff,
            m22,
            bd,
            xi[8],
            "dB re 1 rad/(N·m)",
        ),
    ] {
        let model_mag: Vec<(f64, f64)> = pick(frf, &|i| db(model(frf.f_hz[i], m, b, k).0));
        let model_ph: Vec<(f64, f64)> = pick(frf, &|i| model(frf.f_hz[i], m, b, k).1);
        panels.push(
            Panel::new(format!("{name}: magnitude"), "f (Hz)", unit)
                .with(Series::line(
                    "H1 estimate",
                    BLUE,
                    pick(frf, &|i| db(frf.h[i].norm())),
                ))
                .with(Series::dashed("identified linear model", RED, model_mag)),
        );
        panels.push(
            Panel::new(format!("{name}: phase"), "f (Hz)", "phase (°)")
                .with(Series::line(
                    "H1 estimate",
                    BLUE,
                    pick(frf, &|i| frf.h[i].arg().to_degrees()),
                ))
                .with(Series::dashed("identified linear model", RED, model_ph)),
        );
        panels.push(
            Panel::new(format!("{name}: coherence"), "f (Hz)", "γ² (–)").with(Series::line(
                format!("{} averages", frf.averages),
                BLACK,
                pick(frf, &|i| frf.coherence[i]),
            )),
        );
    }
    Figure {
        name: "bode".into(),
        title: if diff.two_input {
            "Frequency response (two-input H1, Welch, Hann, 50 % overlap)".into()
        } else {
            "Frequency response (single-input H1, Welch, Hann, 50 % overlap)".into()
        },
        panels,
        columns: 3,
        panel_px: (520, 300),
        notes: Vec::new(),
    }
}

fn mean_coherence(frf: &Frf, lo: f64, hi: f64) -> f64 {
    let v: Vec<f64> = frf
        .f_hz
        .iter()
        .zip(&frf.coherence)
        .filter(|(f, _)| (lo..=hi).contains(*f))
        .map(|(_, c)| *c)
        .collect();
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn report_markdown(
    id: &Identification,
    table: &str,
    common: &Frf,
    diff: &Frf,
    log: &Path,
    io: &IdentOptions,
) -> String {
    let mut s = String::new();
    let r = &id.regression;
    let _ = writeln!(s, "# Identification of `{}`\n", log.display());
    let _ = writeln!(
        s,
        "Least squares on the design regressor (motor forces, two rows per sample), zero-phase \
         Butterworth low-pass at {} Hz (order {} per pass), {} rows kept at {:.0} Hz after \
         decimation by {} and after leaving out samples within {}/f_c of a standstill (< {} m/s). \
         Standard errors: the larger of the Newey–West sandwich (lag {}) and an 8-block \
         jackknife, combined in quadrature with the estimate's shift when the cut-off is 70 %. \
         Coulomb feature tanh(v/{} m/s).\n",
        io.cutoff_hz,
        io.filter_order,
        r.t_s.len(),
        r.fs_hz,
        r.decimation,
        io.standstill_guard_periods,
        io.min_speed_mps,
        id.hac_lag,
        id.sign_width_mps
    );
    s.push_str(table);
    let _ = writeln!(
        s,
        "\nCondition number of the column-scaled regressor: {:.3e} with all nine parameters, \
         {:.3e} with the estimated ones. Force offsets (estimated with ξ, not part of it) \
         {:.2} N / {:.2} N. Force residual RMS {:.3} N / {:.3} N (forces RMS \
         {:.1} N / {:.1} N); R² = {:.6}.\n",
        id.condition_number,
        id.condition_number_estimated,
        id.force_offset_n[0],
        id.force_offset_n[1],
        id.rms_residual_n[0],
        id.rms_residual_n[1],
        id.rms_force_n[0],
        id.rms_force_n[1],
        id.r_squared
    );
    let unid: Vec<_> = id.params.iter().filter(|p| !p.is_estimated()).collect();
    if unid.is_empty() {
        s.push_str("Every parameter is determined by this log.\n\n");
    } else {
        s.push_str("## Not determined by this log\n\n");
        for p in unid {
            if let Status::FixedToPrior { reason, hint } = &p.status {
                let _ = writeln!(
                    s,
                    "- **{}**: {reason}. Kept at the prior {} {}. To determine it: {hint}.",
                    p.name,
                    fmt_num(p.value),
                    p.unit
                );
            }
        }
        s.push_str(
            "\nThe estimated parameters are conditional on these priors (a wrong prior biases \
             the parameters it is correlated with).\n\n",
        );
    }
    let _ = writeln!(
        s,
        "## Bounds for ARSCR\n\nξ0 = estimate; ξmin, ξmax = estimate ∓ max(3.29·SE, 10 %); masses \
         ≥ 50 % of the estimate, friction and stiffness ≥ 0; a parameter not identified keeps the \
         prior's ξ0, ξmin, ξmax. `identified.toml` is a runnable scenario with these values.\n"
    );
    let _ = writeln!(
        s,
        "## Figures\n\n![validation](figures/validation.svg)\n\n![bode](figures/bode.svg)\n\n\
         Mean coherence 2–25 Hz: common mode {:.3}, differential mode {:.3} ({} / {} averages). \
         Low coherence means the mode was not excited linearly there (a closed loop holds the \
         skew still; friction sticks at low amplitude). {}",
        mean_coherence(common, 2.0, 25.0),
        mean_coherence(diff, 2.0, 25.0),
        common.averages,
        diff.averages,
        if diff.two_input {
            "Each mode is the diagonal of the two-input H1 (inputs u1 + u2 and τ): the response \
             the other mode's input drives is removed, and the coherence is the multiple \
             coherence."
        } else {
            "Each mode is a single-input estimate: the two modes' inputs are proportional in this \
             log (the same chirp on both motors), so no estimator can separate them; the other \
             mode's response leaks in and the phase is not that mode's (docs/IDENTIFICATION.md). \
             Excite the modes with inputs that are not proportional (a skew dither on a loop)."
        }
    );
    s
}
