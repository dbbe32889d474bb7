//! The self-contained HTML report, one function per part: head, index (sections and every
//! figure, with links to its SVG and PNG files), results (a comparison table for several runs,
//! the run's own numbers for one), verdict, figures, the bench described once per distinct
//! setting, one table of every gain of every controller side by side, and the scenario files.
//!
//! Every value is written in words and units (see [`crate::describe`]), never in Rust's
//! `Debug` form; wide tables scroll inside their own box so the page reads at 800 px.

use std::fmt::Write as _;

use crate::describe::{self, pair, with_unit, yes_no};
use crate::figures::css_color;
use crate::report::{row, Claim, HEADERS};
use crate::run::RunResult;
use crate::scenario::{ControllerKind, Scenario};

/// Escapes text for HTML.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A rendered figure for the report: its title, file stem and SVG markup.
#[derive(Clone, Debug)]
pub struct RenderedFigure {
    /// Title (the index entry; the SVG draws it too, so the caption does not repeat it).
    pub title: String,
    /// File stem (the SVG and PNG files in `figures/` share it).
    pub name: String,
    /// The SVG document.
    pub svg: String,
}

/// Everything the HTML report shows.
pub struct ReportInput<'a> {
    /// Page title.
    pub title: &'a str,
    /// The command that produced it.
    pub command: &'a str,
    /// The runs, in table order.
    pub runs: &'a [&'a RunResult],
    /// The verdict (may be empty).
    pub claims: &'a [Claim],
    /// Figures, in display order.
    pub figures: &'a [RenderedFigure],
    /// Free text paragraphs (notes, assumptions).
    pub notes: &'a [String],
    /// Further sections after the verdict (the tuned table, the Monte Carlo summary).
    pub sections: &'a [Section],
}

/// A further section of the report: anchor, heading and body (HTML, already escaped).
#[derive(Clone, Debug)]
pub struct Section {
    /// Anchor id.
    pub id: String,
    /// Heading (plain text).
    pub title: String,
    /// Body, HTML.
    pub body: String,
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;max-width:1480px;\
margin:1.5em auto;padding:0 1em;color:#222;line-height:1.4}\
.tw{overflow-x:auto;max-width:100%;margin:1em 0}\
table{border-collapse:collapse;font-size:0.9em}\
th,td{border:1px solid #ccc;padding:0.3em 0.6em;vertical-align:top}\
td.n{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}\
th{background:#f3f3f3;text-align:left}figure{margin:1.5em 0}\
figure svg{max-width:100%;height:auto;display:block}\
figcaption{font-size:0.9em;color:#444;margin-top:0.3em}\
pre{background:#f7f7f7;padding:0.8em;overflow-x:auto}\
.ok{color:#1a7f37;font-weight:bold}.no{color:#b42318;font-weight:bold}\
.sw{display:inline-block;width:0.9em;height:0.9em;margin-right:0.4em;vertical-align:middle}\
nav ol{columns:2 22em}nav li{break-inside:avoid}\
p.top{font-size:0.85em;text-align:right}figure svg{cursor:zoom-in;touch-action:none}";

/// Offline zoom for the inline figures: the wheel zooms about the pointer, dragging pans,
/// a double click restores the whole figure. Changes only each SVG's `viewBox`.
const ZOOM_JS: &str = "document.querySelectorAll('figure svg').forEach(function(s){\
var w=+s.getAttribute('width'),h=+s.getAttribute('height');if(!w||!h)return;\
if(!s.getAttribute('viewBox'))s.setAttribute('viewBox','0 0 '+w+' '+h);\
var v=[0,0,w,h],d=null;function set(){s.setAttribute('viewBox',v.join(' '));}\
function pt(e){var r=s.getBoundingClientRect();\
return[v[0]+(e.clientX-r.left)/r.width*v[2],v[1]+(e.clientY-r.top)/r.height*v[3]];}\
s.addEventListener('wheel',function(e){e.preventDefault();var p=pt(e),k=e.deltaY<0?0.8:1.25;\
var nw=Math.min(w,v[2]*k),nh=Math.min(h,v[3]*k);\
v=[p[0]-(p[0]-v[0])*nw/v[2],p[1]-(p[1]-v[1])*nh/v[3],nw,nh];set();},{passive:false});\
s.addEventListener('pointerdown',function(e){d=[e.clientX,e.clientY];});\
window.addEventListener('pointerup',function(){d=null;});\
s.addEventListener('pointermove',function(e){if(!d)return;var r=s.getBoundingClientRect();\
v[0]-=(e.clientX-d[0])/r.width*v[2];v[1]-=(e.clientY-d[1])/r.height*v[3];\
d=[e.clientX,e.clientY];set();});\
s.addEventListener('dblclick',function(){v=[0,0,w,h];set();});});";

/// The report.
pub fn html(inp: &ReportInput<'_>) -> String {
    let mut h = String::new();
    head(&mut h, inp);
    index(&mut h, inp);
    results(&mut h, inp.runs);
    if inp.runs.len() > 1 {
        verdict(&mut h, inp.claims);
    }
    for sec in inp.sections {
        let _ = writeln!(
            h,
            "<h2 id=\"{}\">{}</h2>\n{}",
            esc(&sec.id),
            esc(&sec.title),
            sec.body
        );
        back_to_top(&mut h);
    }
    figures(&mut h, inp.figures);
    bench(&mut h, inp.runs);
    gains(&mut h, inp.runs);
    scenarios(&mut h, inp.runs);
    if !inp.figures.is_empty() {
        let _ = writeln!(h, "<script>{ZOOM_JS}</script>");
    }
    h.push_str("</body></html>\n");
    h
}

/// A report without runs (the Monte Carlo campaign's): the heading, notes, `inp.sections`
/// and the figures, with an index of both.
pub fn page(inp: &ReportInput<'_>) -> String {
    let mut h = String::new();
    head(&mut h, inp);
    h.push_str("<nav id=\"index\"><h2>Contents</h2><ul>");
    for sec in inp.sections {
        let _ = write!(
            h,
            "<li><a href=\"#{}\">{}</a></li>",
            esc(&sec.id),
            esc(&sec.title)
        );
    }
    h.push_str("<li><a href=\"#figures\">Figures</a></li></ul></nav>\n");
    for sec in inp.sections {
        let _ = writeln!(
            h,
            "<h2 id=\"{}\">{}</h2>\n{}",
            esc(&sec.id),
            esc(&sec.title),
            sec.body
        );
        back_to_top(&mut h);
    }
    figures(&mut h, inp.figures);
    if !inp.figures.is_empty() {
        let _ = writeln!(h, "<script>{ZOOM_JS}</script>");
    }
    h.push_str("</body></html>\n");
    h
}

fn back_to_top(h: &mut String) {
    h.push_str("<p class=\"top\"><a href=\"#top\">↑ back to top</a></p>\n");
}

fn head(h: &mut String, inp: &ReportInput<'_>) {
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>{t}</title><style>{STYLE}</style></head><body>\n<h1 id=\"top\">{t}</h1>\n\
         <p>Produced by <code>{c}</code> (gantry {v}). Errors are true plant values; the \
         figures' files are in <code>figures/</code> beside this page; on a figure, the \
         mouse wheel zooms, dragging pans and a double click restores it.</p>\n",
        t = esc(inp.title),
        c = esc(inp.command),
        v = env!("CARGO_PKG_VERSION"),
    );
    for n in inp.notes {
        let _ = writeln!(h, "<p>{}</p>", esc(n));
    }
}

fn index(h: &mut String, inp: &ReportInput<'_>) {
    h.push_str("<nav id=\"index\"><h2>Contents</h2><ul>");
    let several = inp.runs.len() > 1;
    let mut sections = vec![(
        "results",
        if several {
            "Comparison table"
        } else {
            "Results"
        },
    )];
    if several {
        sections.push(("verdict", "Verdict on the paper's claims"));
    }
    for sec in inp.sections {
        sections.push((sec.id.as_str(), sec.title.as_str()));
    }
    sections.extend([
        ("figures", "Figures"),
        ("bench", "Plant and bench"),
        ("gains", "Controller gains"),
        ("scenarios", "Scenario files"),
    ]);
    for (id, t) in sections {
        let _ = write!(h, "<li><a href=\"#{id}\">{t}</a></li>");
    }
    h.push_str("</ul>\n");
    if !inp.figures.is_empty() {
        h.push_str("<h3>Figures</h3><ol>");
        for f in inp.figures {
            let _ = write!(
                h,
                "<li><a href=\"#{n}\">{t}</a> (<a href=\"figures/{n}.svg\">SVG</a>, \
                 <a href=\"figures/{n}.png\">PNG</a>)</li>",
                n = esc(&f.name),
                t = esc(&f.title)
            );
        }
        h.push_str("</ol>");
    }
    h.push_str("</nav>\n");
}

/// Columns of the table that mean nothing for an open-loop run (no reference to track).
fn tracking_column(header: &str) -> bool {
    header.contains("e_x") || header.starts_with("settle")
}

fn results(h: &mut String, runs: &[&RunResult]) {
    if runs.len() == 1 {
        let r = runs[0];
        let open = r.scenario.controller.kind() == ControllerKind::OpenLoop;
        let _ = write!(
            h,
            "<h2 id=\"results\">Results</h2>\n<p>{} on {}{}.</p>\n<div class=\"tw\"><table>\
             <tr><th>quantity</th><th>value</th></tr>",
            esc(r.scenario.controller.kind().label()),
            esc(&r.scenario.reference_label),
            if open {
                " (open loop: no tracking metrics, the forces are prescribed)"
            } else {
                ""
            }
        );
        for (hd, c) in HEADERS.iter().zip(row(r)).skip(3) {
            if open && tracking_column(hd) {
                continue;
            }
            let _ = write!(
                h,
                "<tr><td>{}</td><td class=\"n\">{}</td></tr>",
                esc(hd),
                esc(&c)
            );
        }
        h.push_str("</table></div>\n");
    } else {
        h.push_str("<h2 id=\"results\">Comparison table</h2>\n");
        h.push_str(&table_html(runs));
    }
    for r in runs {
        if let Some(d) = &r.divergence {
            let _ = writeln!(h, "<p class=\"no\">{}</p>", esc(d));
        }
    }
    back_to_top(h);
}

/// The comparison table of several runs as HTML (every column).
pub fn table_html(runs: &[&RunResult]) -> String {
    let mut h = String::new();
    {
        let h = &mut h;
        h.push_str("<div class=\"tw\"><table><tr>");
        for hd in HEADERS {
            let _ = write!(h, "<th>{}</th>", esc(hd));
        }
        h.push_str("</tr>\n");
        for r in runs {
            let open = r.scenario.controller.kind() == ControllerKind::OpenLoop;
            h.push_str("<tr>");
            for (i, (hd, c)) in HEADERS.iter().zip(row(r)).enumerate() {
                let c = if open && tracking_column(hd) {
                    "–".to_string()
                } else {
                    c
                };
                if i == 2 {
                    let _ = write!(
                        h,
                        "<td><span class=\"sw\" style=\"background:{}\"></span>{}</td>",
                        css_color(r.scenario.controller.kind()),
                        esc(&c)
                    );
                } else if i >= 3 && i + 1 < HEADERS.len() {
                    let _ = write!(h, "<td class=\"n\">{}</td>", esc(&c));
                } else {
                    let _ = write!(h, "<td>{}</td>", esc(&c));
                }
            }
            h.push_str("</tr>\n");
        }
        h.push_str(
            "</table></div>\n<p>“ss” columns cover the steady-state window; settle is \
                    when both errors stay within 10 % of their final-quarter envelope.</p>\n",
        );
    }
    h
}

/// The verdict as an HTML table (no heading).
pub fn verdict_html(claims: &[Claim]) -> String {
    let mut h = String::new();
    h.push_str(
        "<div class=\"tw\"><table><tr><th>reference</th><th>claim</th><th>result</th>\
         <th>evidence (steady-state RMS)</th></tr>\n",
    );
    for c in claims {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td class=\"{}\">{}</td><td>{}</td></tr>",
            esc(&c.reference),
            esc(&c.claim),
            if c.holds { "ok" } else { "no" },
            if c.holds { "holds" } else { "does not hold" },
            esc(&c.evidence)
        );
    }
    h.push_str("</table></div>\n");
    h
}

fn verdict(h: &mut String, claims: &[Claim]) {
    h.push_str("<h2 id=\"verdict\">Verdict on the paper's claims</h2>\n");
    if claims.is_empty() {
        h.push_str(
            "<p>No reference has all four controllers (PD, CCC, RSCR, ARSCR): no verdict.</p>\n",
        );
    } else {
        h.push_str(
            "<div class=\"tw\"><table><tr><th>reference</th><th>claim</th><th>result</th>\
             <th>evidence (steady-state RMS)</th></tr>\n",
        );
        for c in claims {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td class=\"{}\">{}</td><td>{}</td></tr>",
                esc(&c.reference),
                esc(&c.claim),
                if c.holds { "ok" } else { "no" },
                if c.holds { "holds" } else { "does not hold" },
                esc(&c.evidence)
            );
        }
        h.push_str("</table></div>\n");
    }
    back_to_top(h);
}

fn strip_xml_prolog(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg,
    }
}

fn figures(h: &mut String, figs: &[RenderedFigure]) {
    h.push_str("<h2 id=\"figures\">Figures</h2>\n");
    if figs.is_empty() {
        h.push_str("<p>No figures were requested.</p>\n");
    }
    for (i, f) in figs.iter().enumerate() {
        let _ = writeln!(
            h,
            "<figure id=\"{n}\">{s}\n<figcaption>Figure {k} · <code>{n}</code> · \
             <a href=\"figures/{n}.svg\">SVG</a> · <a href=\"figures/{n}.png\">PNG</a> · \
             <a href=\"#index\">index</a></figcaption></figure>",
            n = esc(&f.name),
            k = i + 1,
            s = strip_xml_prolog(&f.svg)
        );
    }
    back_to_top(h);
}

/// The plant and bench settings of a scenario as `(quantity with unit, value)` rows.
pub fn bench_rows(sc: &Scenario) -> Vec<(String, String)> {
    let p = &sc.sim.plant;
    let s = &sc.sim;
    vec![
        (
            "motor masses m1, m2".into(),
            format!("{}, {}", with_unit(p.m1_kg, "kg"), with_unit(p.m2_kg, "kg")),
        ),
        (
            "beam mass mb, end-effector mass mh".into(),
            format!("{}, {}", with_unit(p.mb_kg, "kg"), with_unit(p.mh_kg, "kg")),
        ),
        (
            "viscous friction B1, B2".into(),
            pair(p.viscous_n_s_per_m, "N·s/m"),
        ),
        ("Coulomb friction A1, A2".into(), pair(p.coulomb_n, "N")),
        (
            "torsion spring kr".into(),
            with_unit(p.kr_nm_per_rad, "N·m/rad"),
        ),
        ("tensile spring kL".into(), with_unit(p.kl_n_per_m, "N/m")),
        ("beam length L_b".into(), with_unit(p.lb_m, "m")),
        (
            "friction sign smoothing width".into(),
            with_unit(p.friction_width_mps, "m/s"),
        ),
        ("sample period Ts".into(), with_unit(s.ts_s * 1e3, "ms")),
        ("RK4 sub-steps per sample".into(), s.substeps.to_string()),
        (
            "one-sample computation delay".into(),
            yes_no(s.computation_delay),
        ),
        ("sensors".into(), describe::sensors(&s.sensors)),
        ("force saturation (peak)".into(), pair(s.limits.peak_n, "N")),
        ("continuous rating".into(), pair(s.limits.continuous_n, "N")),
        (
            "end-effector".into(),
            describe::end_effector(&s.end_effector),
        ),
        ("disturbance".into(), describe::disturbances(&s.disturbance)),
        ("duration".into(), with_unit(s.duration_s, "s")),
    ]
}

fn two_column_table(h: &mut String, head: &str, rows: &[(String, String)]) {
    let _ = write!(
        h,
        "<div class=\"tw\"><table><tr><th>{}</th><th>value</th></tr>",
        esc(head)
    );
    for (k, v) in rows {
        let _ = write!(h, "<tr><td>{}</td><td>{}</td></tr>", esc(k), esc(v));
    }
    h.push_str("</table></div>\n");
}

/// Bench rows and the names of the runs that share them.
type BenchGroup<'a> = (Vec<(String, String)>, Vec<&'a str>);

fn bench(h: &mut String, runs: &[&RunResult]) {
    h.push_str("<h2 id=\"bench\">Plant and bench</h2>\n");
    // Runs with identical settings share one table.
    let mut groups: Vec<BenchGroup> = Vec::new();
    for r in runs {
        let rows = bench_rows(&r.scenario);
        match groups.iter_mut().find(|(g, _)| *g == rows) {
            Some((_, names)) => names.push(&r.scenario.name),
            None => groups.push((rows, vec![&r.scenario.name])),
        }
    }
    for (rows, names) in &groups {
        if groups.len() > 1 {
            let _ = writeln!(h, "<h3>{}</h3>", esc(&names.join(", ")));
        } else if runs.len() > 1 {
            h.push_str("<p>The same for every run.</p>\n");
        }
        two_column_table(h, "plant (true) and bench", rows);
    }
    back_to_top(h);
}

/// A gain value as the report shows it: flags in words, tuples as written.
fn gain_value(v: &str) -> String {
    match v {
        "true" => "yes".into(),
        "false" => "no".into(),
        _ => v.to_string(),
    }
}

fn gains(h: &mut String, runs: &[&RunResult]) {
    h.push_str(
        "<h2 id=\"gains\">Controller gains</h2>\n<p>Every parameter of every controller, one \
         column per run (– where a controller has no such parameter).</p>\n",
    );
    let per_run: Vec<Vec<(String, String)>> =
        runs.iter().map(|r| r.scenario.controller_rows()).collect();
    // The laws' own gains first, in order of appearance; the measurement guard's after them.
    let mut names: Vec<&str> = Vec::new();
    for guard in [false, true] {
        for rows in &per_run {
            for (k, _) in rows {
                if k.starts_with("guard:") == guard && !names.contains(&k.as_str()) {
                    names.push(k);
                }
            }
        }
    }
    h.push_str("<div class=\"tw\"><table><tr><th>parameter</th>");
    for r in runs {
        let _ = write!(
            h,
            "<th><span class=\"sw\" style=\"background:{}\"></span>{}<br><small>{}</small></th>",
            css_color(r.scenario.controller.kind()),
            esc(r.scenario.controller.kind().label()),
            esc(&r.scenario.name)
        );
    }
    h.push_str("</tr>\n");
    for n in names {
        let _ = write!(h, "<tr><td>{}</td>", esc(n));
        for rows in &per_run {
            let v = rows
                .iter()
                .find(|(k, _)| k == n)
                .map_or("–".to_string(), |(_, v)| gain_value(v));
            // Numbers and tuples right-aligned; words (open-loop profiles, flags) as text.
            let numeric = v.starts_with(|c: char| c.is_ascii_digit() || "-(–".contains(c));
            let class = if numeric { " class=\"n\"" } else { "" };
            let _ = write!(h, "<td{class}>{}</td>", esc(&v));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table></div>\n");
    back_to_top(h);
}

fn scenarios(h: &mut String, runs: &[&RunResult]) {
    h.push_str("<h2 id=\"scenarios\">Scenario files</h2>\n");
    for r in runs {
        let sc = &r.scenario;
        let formula = describe::trajectory(&sc.sim.reference);
        let reference = if formula == sc.reference_label {
            formula
        } else {
            format!("{} ({formula})", sc.reference_label)
        };
        let _ = writeln!(
            h,
            "<h3>{}</h3><p>{}</p><p>File <code>{}</code>; reference: {}; simulated {} in \
             {} of wall time.</p>",
            esc(&sc.name),
            esc(&sc.description),
            esc(&sc.file),
            esc(&reference),
            with_unit(r.trace.t_s.last().copied().unwrap_or(0.0), "s"),
            with_unit((r.wall_s * 1e3).round() / 1e3, "s"),
        );
        let _ = writeln!(
            h,
            "<details><summary>scenario file</summary><pre>{}</pre></details>",
            esc(&sc.source)
        );
    }
    back_to_top(h);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::RunMetrics;
    use crate::run::trace_of;
    use crate::scenario::{load_str, Overrides};
    use gantry_sim::{Sample, SimLog};
    use std::path::Path;

    /// A run of `kind` on S1 with constant errors, as the report tests' fake.
    fn fake(name: &str, kind: &str, extra: &str) -> RunResult {
        let src =
            format!("name = \"{name}\"\nduration_s = 1\ncontroller.kind = \"{kind}\"\n{extra}");
        let sc = load_str("t.toml", name, &src, Path::new("."), Overrides::default()).unwrap();
        let mut log = SimLog::with_capacity(0.01, "fake", 101);
        for k in 0..=100 {
            log.samples.push(Sample {
                t: k as f64 * 0.01,
                e_s: 1e-6,
                e_x: 2e-6,
                ..Sample::default()
            });
        }
        RunResult {
            metrics: RunMetrics::compute(&log, sc.steady_window_s),
            trace: trace_of(&log),
            scenario: sc,
            log,
            epsilon_eff_w: Vec::new(),
            divergence: None,
            diverged_at_s: None,
            wall_s: 0.0,
        }
    }

    fn figure(name: &str) -> RenderedFigure {
        RenderedFigure {
            title: format!("Title of {name}"),
            name: name.into(),
            svg: format!("<?xml version=\"1.0\"?><svg><text>Title of {name}</text></svg>"),
        }
    }

    /// The page without its style sheet and zoom script (code, not text).
    fn without_style(h: &str) -> String {
        let cut = |h: &str, open: &str, close: &str| match (h.find(open), h.find(close)) {
            (Some(a), Some(b)) if a < b => format!("{}{}", &h[..a], &h[b..]),
            _ => h.to_string(),
        };
        cut(&cut(h, "<style>", "</style>"), "<script>", "</script>")
    }

    #[test]
    fn paper_like_report_structure_and_no_debug_forms() {
        let runs = [
            fake("s1_pd", "pd", ""),
            fake("s1_ccc", "ccc", ""),
            fake("s1_rscr", "rscr", ""),
            fake("s1_arscr", "arscr", ""),
        ];
        let refs: Vec<&RunResult> = runs.iter().collect();
        let figs = [figure("fig05_s1_pd"), figure("compare_s1")];
        let notes = ["A note.".to_string()];
        let h = html(&ReportInput {
            title: "paper",
            command: "gantry paper",
            runs: &refs,
            claims: &[],
            figures: &figs,
            notes: &notes,
            sections: &[],
        });
        let body = without_style(&h);
        for bad in [
            "{ ",
            "Some(",
            "None",
            "Prescribed(",
            "FirstOrder",
            "[",
            "true<",
            "false<",
        ] {
            assert!(!body.contains(bad), "{bad:?} leaks into the report");
        }
        // Headings in order.
        let heads = [
            "<h1 id=\"top\">",
            "<h2>Contents</h2>",
            "<h2 id=\"results\">Comparison table</h2>",
            "<h2 id=\"verdict\">",
            "<h2 id=\"figures\">",
            "<h2 id=\"bench\">",
            "<h2 id=\"gains\">",
            "<h2 id=\"scenarios\">",
        ];
        let pos: Vec<usize> = heads
            .iter()
            .map(|s| h.find(s).unwrap_or_else(|| panic!("missing {s}")))
            .collect();
        assert!(pos.windows(2).all(|w| w[0] < w[1]), "{pos:?}");
        // Every section has a way back; every figure is indexed with its files.
        assert_eq!(h.matches("href=\"#top\"").count(), 6);
        for f in &figs {
            let n = &f.name;
            assert!(h.contains(&format!("<li><a href=\"#{n}\">Title of {n}</a>")));
            assert_eq!(h.matches(&format!("href=\"figures/{n}.svg\"")).count(), 2);
            assert_eq!(h.matches(&format!("href=\"figures/{n}.png\"")).count(), 2);
            assert!(h.contains(&format!("<figure id=\"{n}\">")));
            // The title is in the SVG and the index, not repeated in the caption.
            assert_eq!(h.matches(&format!("Title of {n}")).count(), 2);
        }
        assert!(!h.contains("<?xml"));
        assert_eq!(h.matches("<script>").count(), 1, "the offline zoom script");
        // One bench table for four identical benches; one gains table with a column per run.
        assert_eq!(h.matches("<th>plant (true) and bench</th>").count(), 1);
        assert!(h.contains("<p>The same for every run.</p>"));
        let gains = &h[h.find("id=\"gains\"").unwrap()..h.find("id=\"scenarios\"").unwrap()];
        assert_eq!(gains.matches("<table>").count(), 1);
        assert_eq!(gains.matches("<th><span class=\"sw\"").count(), 4);
        assert!(gains.contains("<td>kP (N/m)</td>") && gains.contains("<td>ε (W)</td>"));
        let first_guard = gains.find("<td>guard:").unwrap_or(gains.len());
        assert!(gains.find("<td>ε (W)</td>").unwrap() < first_guard);
        // Tables scroll in their own box (readable at 800 px).
        assert_eq!(
            h.matches("<table>").count(),
            h.matches("<div class=\"tw\"><table>").count()
        );
        assert!(h.contains("held at h = 0.1 m (prescribed)"));
        assert!(h.contains("first-order low-pass at"));
        assert!(h.contains("No reference has all four controllers"));
    }

    #[test]
    fn single_and_open_loop_runs() {
        let pd = fake("one", "pd", "");
        let h = html(&ReportInput {
            title: "one",
            command: "gantry run",
            runs: &[&pd],
            claims: &[],
            figures: &[],
            notes: &[],
            sections: &[],
        });
        assert!(!h.contains("Comparison table") && !h.contains("verdict"));
        assert!(h.contains("<h2 id=\"results\">Results</h2>"));
        assert!(h.contains("<td>e_x RMS (µm)</td>"));
        let ol = fake(
            "ol",
            "open_loop",
            "[controller.open_loop]\nmotor1 = { kind = \"constant\", force_n = 10.0 }\nmotor2 = { kind = \"none\" }\n",
        );
        let h = html(&ReportInput {
            title: "ol",
            command: "gantry run",
            runs: &[&ol],
            claims: &[],
            figures: &[],
            notes: &[],
            sections: &[],
        });
        assert!(h.contains("open loop: no tracking metrics"));
        assert!(!h.contains("e_x RMS") && !h.contains("settle"));
        assert!(h.contains("e_s RMS"));
        assert!(h.contains("constant 10 N"), "{h}");
        assert!(!without_style(&h).contains("Constant {"));
    }
}
