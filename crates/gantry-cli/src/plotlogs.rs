//! `gantry plot LOG... [--signals e_s,e_x,u1] [--from T0 --to T1] [--out FILE]`: re-plots saved
//! logs, one panel per signal, the runs overlaid with each controller in its colour of every
//! other figure ([`figures::controller_color`]). Logs are read only through
//! `gantry_sim::logfile::read_log`; this module builds the figure from the columns read.

use std::path::{Path, PathBuf};

use plotters::style::RGBColor;

use gantry_sim::{read_log, LogReadError, LogTable};

use crate::diag::{CliError, Diagnostic};
use crate::figures;
use crate::plot::{decimate_minmax, Dash, Figure, Panel};
use crate::scenario::ControllerKind;

/// The signals plotted when `--signals` is not given.
pub const DEFAULT_SIGNALS: &str = "e_s,e_x,u1,u2";
/// The output file when `--out` is not given.
pub const DEFAULT_OUT: &str = "out/plot.png";
/// Buckets of the min/max thinning per series (peaks kept; ~2 points per bucket).
const BUCKETS: usize = 1000;
/// Colours of runs whose controller is not known, in turn.
const OTHERS: [RGBColor; 4] = [
    RGBColor(0, 0, 0),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(227, 119, 194),
];

/// A signal resolved in one log: its display quantity, unit and values.
#[derive(Clone, Debug, PartialEq)]
pub struct Signal<'a> {
    /// The quantity without unit suffix (`e_s`, `u1`).
    pub quantity: String,
    /// Its unit (`m`, `N`; empty when unknown).
    pub unit: String,
    /// The values.
    pub values: &'a [f64],
}

/// The column `name` of `log`, by its current (`e_s_m`) or legacy (`e_s`) name
/// ([`LogTable::column`]), with the quantity named as in the legacy column (`e_s`).
pub fn signal<'a>(log: &'a LogTable, name: &str) -> Option<Signal<'a>> {
    let j = log.index(name)?;
    let values = log.columns.get(j)?.as_slice();
    let found = log.names.get(j).map_or(name, String::as_str);
    let known = gantry_sim::column_index(found).map(|i| &gantry_sim::log::COLUMNS[i]);
    let file_unit = log.units.get(j).map_or("", |u| u.trim());
    // One of gantry's columns has the unit of docs/LOGS.md (a legacy name's suffix can
    // mislead: `e_s` is metres, not seconds); any other column the file's.
    let unit = known.map_or(file_unit, |c| c.unit);
    Some(Signal {
        quantity: known.map_or(found, |c| c.legacy).to_string(),
        unit: unit.to_string(),
        values,
    })
}

/// The controller of a log from its file name: the last `-`/`.`-separated word of the stem
/// that is a controller key (`paper-s1-arscr.csv` → ARSCR); for `log.csv` (what `gantry run`
/// writes) the folder's name (`out/s1-pd/log.csv` → PD).
pub fn controller_from_name(path: &Path) -> Option<ControllerKind> {
    let stem = path.file_stem()?.to_string_lossy().into_owned();
    let name = if stem == "log" {
        path.parent()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or(stem)
    } else {
        stem
    };
    name.split(['-', '.', ' '])
        .filter_map(|w| {
            let w = w.to_ascii_lowercase();
            ControllerKind::ALL.into_iter().find(|k| k.key() == w)
        })
        .next_back()
}

/// The legend name of a log: its stem, or `folder/log` for `gantry run`'s `log.csv`.
pub fn run_label(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string());
    match path.parent().and_then(|p| p.file_name()) {
        Some(dir) if stem == "log" => format!("{}/{stem}", dir.to_string_lossy()),
        _ => stem,
    }
}

/// What to plot: signal names and the time window.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    /// Signal names, in panel order.
    pub signals: Vec<String>,
    /// Window start, s (`None`: the earliest sample).
    pub from_s: Option<f64>,
    /// Window end, s (`None`: the latest sample).
    pub to_s: Option<f64>,
}

/// Parses `--signals` (comma-separated, blanks ignored); an empty list is bad input.
pub fn parse_signals(list: &str) -> Result<Vec<String>, CliError> {
    let v: Vec<String> = list
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    if v.is_empty() {
        return Err(CliError::BadOption(format!(
            "--signals {list:?}: name at least one column, e.g. {DEFAULT_SIGNALS}"
        )));
    }
    Ok(v)
}

fn bad(file: &Path, msg: String) -> CliError {
    CliError::from(Diagnostic::file_level(&file.display().to_string(), msg))
}

/// The figure of `logs` for `sel`: one panel per signal on the time window, each log one
/// series in its controller's colour (the controller from the log's metadata, else from its
/// file name; a second run of the same controller dashed). Bad input —
/// a log without `t_s`, an unknown signal, a window with no samples — is an error naming the
/// file and the value.
pub fn figure(logs: &[LogTable], sel: &Selection, name: &str) -> Result<Figure, CliError> {
    if let (Some(a), Some(b)) = (sel.from_s, sel.to_s) {
        if a >= b {
            return Err(CliError::BadOption(format!(
                "--from {a} --to {b}: the window is empty (--from must be before --to)"
            )));
        }
    }
    for (opt, v) in [("--from", sel.from_s), ("--to", sel.to_s)] {
        if let Some(v) = v.filter(|v| !v.is_finite()) {
            return Err(CliError::BadOption(format!(
                "{opt} {v}: must be a finite time in s"
            )));
        }
    }
    // Every log's time column and window first, so nothing is drawn from a bad set.
    let mut spans = Vec::with_capacity(logs.len());
    let (mut t_lo, mut t_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for l in logs {
        let t = signal(l, "t_s")
            .ok_or_else(|| {
                bad(
                    &l.source,
                    "no time column t_s (or t): not a gantry log".into(),
                )
            })?
            .values;
        let first = t.iter().copied().find(|v| v.is_finite());
        let last = t.iter().rev().copied().find(|v| v.is_finite());
        let (Some(first), Some(last)) = (first, last) else {
            return Err(bad(&l.source, "the log has no samples".into()));
        };
        let (a, b) = (sel.from_s.unwrap_or(first), sel.to_s.unwrap_or(last));
        let i0 = t.partition_point(|&v| v < a);
        let i1 = t.partition_point(|&v| v <= b);
        if i0 >= i1 {
            return Err(bad(
                &l.source,
                format!(
                    "no samples in the window [{a}, {b}] s (the log spans [{first}, {last}] s)"
                ),
            ));
        }
        t_lo = t_lo.min(a);
        t_hi = t_hi.max(b);
        spans.push((t, i0, i1));
    }
    if t_hi <= t_lo {
        t_hi = t_lo + 1e-9_f64.max(t_lo.abs() * 1e-9);
    }
    let kinds: Vec<Option<ControllerKind>> = logs
        .iter()
        .map(|l| {
            // What the file says wins over what its name suggests.
            l.controller
                .as_deref()
                .and_then(ControllerKind::from_name)
                .or_else(|| controller_from_name(&l.source))
        })
        .collect();
    let styles: Vec<(RGBColor, Dash)> = (0..logs.len())
        .map(|i| {
            let seen_before = (0..i).filter(|&j| kinds[j] == kinds[i]).count();
            match kinds[i] {
                Some(k) => (
                    figures::controller_color(k),
                    if seen_before == 0 {
                        Dash::Solid
                    } else {
                        Dash::Dashed
                    },
                ),
                None => (OTHERS[seen_before % OTHERS.len()], Dash::Solid),
            }
        })
        .collect();
    let width = if logs.len() > 2 { 1 } else { 2 };
    let mut panels = Vec::with_capacity(sel.signals.len());
    let mut notes: Vec<String> = Vec::new();
    for s in &sel.signals {
        let mut panel: Option<Panel> = None;
        let mut curves = Vec::with_capacity(logs.len());
        for (l, (t, i0, i1)) in logs.iter().zip(&spans) {
            let sig = signal(l, s).ok_or_else(|| {
                bad(
                    &l.source,
                    format!(
                        "no signal {s:?} (columns: {}; names of docs/LOGS.md, with or without \
                         the unit suffix)",
                        l.names.join(", ")
                    ),
                )
            })?;
            panel.get_or_insert_with(|| {
                let length = sig.unit == "m";
                let y = if length || sig.unit.is_empty() {
                    sig.quantity.clone()
                } else {
                    format!("{} ({})", sig.quantity, sig.unit)
                };
                let p = Panel::new(sig.quantity.clone(), "t (s)", &y).x_fixed(t_lo, t_hi);
                if length {
                    p.length()
                } else {
                    p
                }
            });
            let n = sig.values.len().min(t.len());
            let (a, b) = ((*i0).min(n), (*i1).min(n));
            let pts = decimate_minmax(&t[a..b], &sig.values[a..b], BUCKETS);
            curves.push((run_label(&l.source), pts));
        }
        let Some(p) = panel else { continue };
        let quantity = p.title.clone();
        let colored: Vec<figures::Curve> = curves
            .into_iter()
            .zip(&styles)
            .map(|((l, pts), (c, _))| (l, *c, pts))
            .collect();
        // A curve hidden under another is dashed and named (PD's e_x under CCC's).
        let (mut p, same) = figures::add_distinct(p, colored, width);
        for (series, (_, dash)) in p.series.iter_mut().zip(&styles) {
            if *dash == Dash::Dashed {
                series.dash = Dash::Dashed;
            }
        }
        for (a, b) in same {
            notes.push(format!(
                "{a}'s {quantity} coincides with {b}'s (within 2 % of the peak): drawn dashed."
            ));
        }
        panels.push(p);
    }
    let title = match logs {
        [one] => run_label(&one.source),
        _ => format!("{} logs overlaid", logs.len()),
    };
    let mut f = Figure::new(name, title, panels, 1, (1000, 300));
    if styles.iter().any(|(_, d)| *d == Dash::Dashed) {
        f = f.note("A second log of one controller is drawn dashed in the same colour.");
    }
    for n in notes {
        f = f.note(n);
    }
    Ok(f)
}

/// Options of `gantry plot`.
#[derive(Clone, Debug)]
pub struct PlotArgs {
    /// The logs (CSV, or Parquet when built with it).
    pub logs: Vec<PathBuf>,
    /// `--signals`, comma-separated [`DEFAULT_SIGNALS`] when `None`.
    pub signals: Option<String>,
    /// `--from`, s.
    pub from_s: Option<f64>,
    /// `--to`, s.
    pub to_s: Option<f64>,
    /// `--out FILE` (`.svg` or `.png`), [`DEFAULT_OUT`] when `None`.
    pub out: Option<PathBuf>,
    /// No closing line.
    pub quiet: bool,
}

fn read_error(e: LogReadError) -> CliError {
    let mut at = String::new();
    if let Some(r) = e.row {
        at.push_str(&format!("line {r}: "));
    }
    if let Some(c) = &e.column {
        at.push_str(&format!("column `{c}`: "));
    }
    let mut d = Diagnostic::file_level(&e.file.display().to_string(), format!("{at}{}", e.reason));
    d.field = e.column;
    CliError::from(d)
}

/// `gantry plot`: reads every log (through `gantry_sim::read_log`), draws the figure and
/// writes it to one file, whole or not at all; bad input writes nothing (exit code 2).
pub fn plot_cmd(args: &PlotArgs) -> Result<(), CliError> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_OUT));
    let format = out_format(&out)?;
    let sel = Selection {
        signals: parse_signals(args.signals.as_deref().unwrap_or(DEFAULT_SIGNALS))?,
        from_s: args.from_s,
        to_s: args.to_s,
    };
    let logs = args
        .logs
        .iter()
        .map(|p| read_log(p).map_err(read_error))
        .collect::<Result<Vec<_>, _>>()?;
    let stem = out
        .file_stem()
        .map_or("plot".to_string(), |s| s.to_string_lossy().into_owned());
    let fig = figure(&logs, &sel, &stem)?;
    let bytes = match format {
        OutFormat::Svg => fig.to_svg().map(String::into_bytes),
        OutFormat::Png => fig.to_png(),
    }
    .map_err(CliError::Output)?;
    write_atomic(&out, &bytes).map_err(CliError::Output)?;
    if !args.quiet {
        crate::say::say(&format!(
            "Wrote {} ({} signal(s) of {} log(s))",
            crate::paper::absolute(&out).display(),
            sel.signals.len(),
            logs.len()
        ))?;
    }
    Ok(())
}

/// The output format, from the file's extension (`.svg` or `.png`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutFormat {
    /// An SVG document.
    Svg,
    /// A PNG image rasterised from the SVG.
    Png,
}

/// The format `--out FILE` asks for; any other extension is bad input.
pub fn out_format(path: &Path) -> Result<OutFormat, CliError> {
    match path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .as_deref()
    {
        Some("svg") => Ok(OutFormat::Svg),
        Some("png") => Ok(OutFormat::Png),
        _ => Err(CliError::BadOption(format!(
            "--out {}: the file must end in .svg or .png",
            path.display()
        ))),
    }
}

/// Writes `bytes` to `path` whole or not at all: into a temporary file beside it, then
/// renamed over it (the parent folder is created when missing).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    use anyhow::Context;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent)
        .with_context(|| format!("cannot create {}", parent.display()))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "plot".into());
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    let res = std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .with_context(|| format!("cannot write {}", path.display()));
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log(path: &str, legacy: bool, t1: f64) -> LogTable {
        let t: Vec<f64> = (0..=1000).map(|i| i as f64 * t1 / 1000.0).collect();
        let es: Vec<f64> = t.iter().map(|s| 3e-6 * s.sin()).collect();
        let u1: Vec<f64> = t.iter().map(|s| 100.0 * s.cos()).collect();
        let (names, units) = if legacy {
            // As the reader infers them from the suffix: `e_s` reads as seconds.
            (vec!["t", "e_s", "u1"], vec!["", "s", ""])
        } else {
            (vec!["t_s", "e_s_m", "u1_n"], vec!["s", "m", "N"])
        };
        LogTable {
            source: PathBuf::from(path),
            names: names.into_iter().map(String::from).collect(),
            units: units.into_iter().map(String::from).collect(),
            columns: vec![t, es, u1],
            controller: None,
        }
    }

    fn sel(s: &str, from: Option<f64>, to: Option<f64>) -> Selection {
        Selection {
            signals: parse_signals(s).unwrap(),
            from_s: from,
            to_s: to,
        }
    }

    #[test]
    fn plot_of_a_parquet_log_uses_its_controller_metadata() {
        // A Parquet log says which controller wrote it; the file name says nothing (or is wrong).
        let mut a = log("runs/mystery.parquet", false, 1.0);
        a.controller = Some("master-slave".into());
        let mut b = log("runs/s1-pd.parquet", false, 1.0);
        b.controller = Some("ARSCR".into());
        let c = log("runs/s1-pd.csv", false, 1.0);
        let f = figure(&[a, b, c], &sel("e_s", None, None), "p").unwrap();
        let colours: Vec<_> = f.panels[0].series.iter().map(|s| s.color).collect();
        assert_eq!(
            colours,
            [
                figures::controller_color(ControllerKind::MasterSlave),
                figures::controller_color(ControllerKind::Arscr),
                figures::controller_color(ControllerKind::Pd),
            ]
        );
        for (name, kind) in [
            ("PD", ControllerKind::Pd),
            ("master-slave", ControllerKind::MasterSlave),
            ("RSCR", ControllerKind::Rscr),
            ("open-loop", ControllerKind::OpenLoop),
            ("LQG", ControllerKind::Lqg),
        ] {
            assert_eq!(ControllerKind::from_name(name), Some(kind), "{name}");
        }
        assert_eq!(ControllerKind::from_name("PID"), None);
    }

    #[test]
    fn controller_and_label_come_from_the_file_name() {
        let k = |p: &str| controller_from_name(Path::new(p));
        assert_eq!(
            k("out/paper/logs/paper-s1-arscr.csv"),
            Some(ControllerKind::Arscr)
        );
        assert_eq!(
            k("logs/tuned-s2-master_slave.csv"),
            Some(ControllerKind::MasterSlave)
        );
        assert_eq!(k("out/s1-pd/log.csv"), Some(ControllerKind::Pd));
        assert_eq!(k("out/lqg-s1-delay/log.parquet"), Some(ControllerKind::Lqg));
        assert_eq!(k("bench-run-7.csv"), None);
        assert_eq!(run_label(Path::new("out/s1-pd/log.csv")), "s1-pd/log");
        assert_eq!(run_label(Path::new("a/paper-s1-pd.csv")), "paper-s1-pd");
    }

    #[test]
    fn signals_resolve_by_current_and_legacy_names() {
        for legacy in [false, true] {
            let v = log("s1-pd.csv", legacy, 1.0);
            for name in ["e_s", "e_s_m"] {
                let s = signal(&v, name).unwrap();
                assert_eq!((s.quantity.as_str(), s.unit.as_str()), ("e_s", "m"));
            }
            assert_eq!(signal(&v, "u1").unwrap().unit, "N");
            assert!(signal(&v, "e_x").is_none());
        }
    }

    #[test]
    fn overlay_colours_units_and_window() {
        let a = log("logs/paper-s1-pd.csv", false, 2.0);
        let b = log("logs/paper-s1-arscr.csv", true, 2.0);
        let c = log("logs/tuned-s1-pd.csv", false, 2.0);
        let views = [a, b, c];
        let f = figure(&views, &sel("e_s, u1", Some(0.5), Some(1.5)), "p").unwrap();
        assert_eq!(f.panels.len(), 2);
        let p = &f.panels[0];
        assert!(p.length && p.y_label == "e_s");
        assert_eq!(p.x_range, Some((0.5, 1.5)));
        assert_eq!(f.panels[1].y_label, "u1 (N)");
        let pd = figures::controller_color(ControllerKind::Pd);
        assert_eq!(p.series[0].color, pd);
        assert_eq!(p.series[2].color, pd, "same controller, same colour");
        assert_eq!(p.series[2].dash, Dash::Dashed, "told apart by the dash");
        assert_eq!(
            p.series[1].color,
            figures::controller_color(ControllerKind::Arscr)
        );
        assert!(p
            .series
            .iter()
            .all(|s| s.points.iter().all(|&(t, _)| (0.5..=1.5).contains(&t))));
        let (svg, lay) = f.to_svg_with_layout().unwrap();
        assert_eq!(lay[0].y_label, "e_s (µm)");
        assert!(svg.contains("paper-s1-arscr"));
        // c repeats a's curves: dashed, and named in a note.
        assert!(
            f.notes
                .iter()
                .any(|n| n.contains("tuned-s1-pd's e_s coincides with paper-s1-pd's")),
            "{:?}",
            f.notes
        );
        // The whole run when no window is given.
        let f = figure(&views[..1], &sel("e_s", None, None), "p").unwrap();
        assert_eq!(f.panels[0].x_range, Some((0.0, 2.0)));
        assert_eq!(f.title, "paper-s1-pd");
    }

    #[test]
    fn bad_selections_are_named() {
        let v = [log("logs/paper-s1-pd.csv", false, 2.0)];
        let msg = |e: CliError| (e.exit_code(), e.to_string());
        let (code, m) = msg(figure(&v, &sel("e_q", None, None), "p").unwrap_err());
        assert_eq!(code, 2);
        assert!(
            m.contains("paper-s1-pd.csv") && m.contains("\"e_q\"") && m.contains("e_s_m"),
            "{m}"
        );
        let (code, m) = msg(figure(&v, &sel("e_s", Some(5.0), Some(6.0)), "p").unwrap_err());
        assert_eq!(code, 2);
        assert!(
            m.contains("no samples in the window [5, 6] s") && m.contains("[0, 2]"),
            "{m}"
        );
        let (code, m) = msg(figure(&v, &sel("e_s", Some(1.0), Some(1.0)), "p").unwrap_err());
        assert_eq!(code, 2);
        assert!(m.contains("--from 1 --to 1"), "{m}");
        assert!(parse_signals(" , ").is_err());
        assert!(out_format(Path::new("a.pdf")).is_err());
        assert_eq!(out_format(Path::new("a.PNG")).unwrap(), OutFormat::Png);
    }
}
