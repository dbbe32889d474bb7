//! Sweep files: schema, validation with located errors, and the run plan.
//!
//! ```toml
//! name = "s1-gains"                     # optional; default: the file's stem
//! base = ["../scenarios/paper/s1-arscr.toml"]   # scenario files, relative to this file
//! controllers = ["pd", "ccc", "arscr"]  # optional: sets controller.kind
//! duration_s = 1.0                      # optional: replaces every run's duration_s, s
//!
//! [grid]                                # cartesian product over scenario field paths
//! "controller.arscr.k1_per_s[0]" = [100, 200, 400]
//!
//! [monte_carlo]
//! draws = 200
//! seed = 1
//! [monte_carlo.fields]
//! "plant.mh_kg" = { dist = "normal", mean = 5.0, std = 0.25 }
//! "plant.m1_kg" = { dist = "uniform", low = 20.0, high = 24.0 }
//! "plant.kr_nm_per_rad" = { dist = "log_normal", median = 3.0e4, sigma = 0.2 }
//! ```
//!
//! Runs are numbered `0..run_count()` in mixed radix: base (slowest), controller, the grid
//! axes in alphabetical order of their paths, then the Monte Carlo draw (fastest). Draw `k`'s
//! values depend only on `seed` and `k` (not on the run index, base or controller), so every
//! controller meets the same sampled plants — a paired comparison — and the values do not
//! depend on how the campaign is sharded.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_distr::{Distribution, LogNormal, Normal, Uniform};
use rand_pcg::Pcg64Mcg;
use serde::Deserialize;
use toml::de::{DeTable, DeValue};
use toml::Value;

use crate::{fnv1a, Engine, Located};

/// Most runs one sweep may have (grid × draws × bases × controllers).
pub const MAX_RUNS: usize = 10_000_000;

/// Controller kinds a sweep may list, as written in a scenario's `controller.kind` (`lqg`: the
/// sixth law, not from the paper). An estimator in front of a controller is set through the
/// scenario path like any field: `[grid] "estimator.kind" = ["kalman", "disturbance"]`.
pub const CONTROLLER_KINDS: [&str; 7] = [
    "pd",
    "ccc",
    "master_slave",
    "rscr",
    "arscr",
    "lqg",
    "open_loop",
];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    name: Option<String>,
    description: Option<String>,
    base: Option<Vec<String>>,
    controllers: Option<Vec<String>>,
    duration_s: Option<f64>,
    #[serde(default)]
    grid: BTreeMap<String, Value>,
    monte_carlo: Option<MonteCarloToml>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MonteCarloToml {
    draws: u64,
    seed: u64,
    #[serde(default)]
    fields: BTreeMap<String, DistToml>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DistToml {
    dist: String,
    low: Option<f64>,
    high: Option<f64>,
    mean: Option<f64>,
    std: Option<f64>,
    median: Option<f64>,
    sigma: Option<f64>,
}

/// A distribution of one Monte Carlo field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dist {
    /// Uniform on `[low, high)`.
    Uniform {
        /// Lower bound (field unit).
        low: f64,
        /// Upper bound (field unit), > `low`.
        high: f64,
    },
    /// Normal with `mean` and standard deviation `std` (> 0).
    Normal {
        /// Mean (field unit).
        mean: f64,
        /// Standard deviation (field unit), > 0.
        std: f64,
    },
    /// Log-normal: `ln x` is normal with mean `ln median` and standard deviation `sigma`.
    LogNormal {
        /// Median (field unit), > 0.
        median: f64,
        /// Standard deviation of `ln x` (dimensionless), > 0.
        sigma: f64,
    },
}

/// One step of a field path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Seg {
    /// A table key.
    Key(String),
    /// An array index (0-based).
    Index(usize),
}

/// Parses `a.b[2].c` into segments; `None` when malformed (empty key, bad index).
pub fn parse_field_path(path: &str) -> Option<Vec<Seg>> {
    let mut segs = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        let key_ok = !key.is_empty()
            && key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !key_ok {
            return None;
        }
        segs.push(Seg::Key(key.to_string()));
        while !rest.is_empty() {
            let inner = rest.strip_prefix('[')?;
            let close = inner.find(']')?;
            segs.push(Seg::Index(inner[..close].parse().ok()?));
            rest = &inner[close + 1..];
        }
    }
    Some(segs)
}

/// A grid axis: a field path and its values.
#[derive(Clone, Debug)]
pub struct Axis {
    /// The field path as written, e.g. `controller.arscr.k1_per_s[0]`.
    pub path: String,
    segs: Vec<Seg>,
    /// The values, in file order.
    pub values: Vec<Value>,
}

/// A Monte Carlo field: a path and its distribution.
#[derive(Clone, Debug)]
pub struct McField {
    /// The field path as written.
    pub path: String,
    segs: Vec<Seg>,
    /// Its distribution.
    pub dist: Dist,
    /// Integer fields get rounded draws (never the case for the scenario's physical values).
    sampler: Sampler,
}

#[derive(Clone, Copy, Debug)]
enum Sampler {
    Uniform(Uniform<f64>),
    Normal(Normal<f64>),
    LogNormal(LogNormal<f64>),
}

#[derive(Clone, Debug)]
struct Base {
    /// As written in the sweep file (or `built-in`).
    label: String,
    /// The path shown in messages.
    file: String,
    dir: PathBuf,
    stem: String,
    source: String,
    table: toml::Table,
}

/// A loaded, validated sweep.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The sweep file as named by the user.
    pub file: String,
    /// Its text.
    pub source: String,
    /// Name (default: the file's stem).
    pub name: String,
    /// Free text.
    pub description: String,
    bases: Vec<Base>,
    controllers: Vec<String>,
    duration_s: Option<f64>,
    /// The grid axes, alphabetical by path.
    pub grid: Vec<Axis>,
    /// Monte Carlo draws per grid point (0 when there is no `[monte_carlo]`).
    pub draws: u64,
    seed: u64,
    /// The Monte Carlo fields, alphabetical by path.
    pub mc: Vec<McField>,
    /// Hash of the sweep file and its base scenarios (16 hex digits).
    pub hash: String,
}

/// The values of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Run index.
    pub index: usize,
    /// Index of the base scenario.
    pub base: usize,
    /// The controller kind, when the sweep lists controllers.
    pub controller: Option<String>,
    /// One value per grid axis.
    pub grid: Vec<Value>,
    /// The Monte Carlo draw index, when there are draws.
    pub draw: Option<u64>,
    /// One value per Monte Carlo field.
    pub mc: Vec<f64>,
}

/// Byte span of the value at `keys` (literal keys and indices, no dotted splitting).
fn span_at(src: &str, keys: &[Seg]) -> Option<Range<usize>> {
    let doc = DeTable::parse(src).ok()?;
    let root = DeValue::Table(doc.into_inner());
    let mut cur = &root;
    let mut span = None;
    for k in keys {
        let next = match k {
            Seg::Key(k) => cur.get(k.as_str()),
            Seg::Index(i) => cur.get(*i),
        };
        match next {
            Some(v) => {
                span = Some(v.span());
                cur = v.get_ref();
            }
            None => break,
        }
    }
    span
}

/// The sweep-file name of a location, e.g. `grid."plant.mh_kg"[2]`.
fn seg_name(segs: &[Seg]) -> String {
    let mut out = String::new();
    for s in segs {
        match s {
            Seg::Key(k) => {
                if !out.is_empty() {
                    out.push('.');
                }
                if k.contains(['.', '[', ']', '"']) {
                    out.push_str(&format!("\"{k}\""));
                } else {
                    out.push_str(k);
                }
            }
            Seg::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

fn key(s: &str) -> Seg {
    Seg::Key(s.to_string())
}

/// Renders a TOML value for a table cell: integers and floats as numbers (shortest form that
/// reads back to the same `f64`), strings bare, anything else as TOML.
pub fn cell(v: &Value) -> String {
    match v {
        Value::Integer(i) => i.to_string(),
        Value::Float(x) => format!("{x}"),
        Value::String(s) => s.clone(),
        Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// Writes `value` at `segs` in `doc`, creating missing tables. An index needs its array to be
/// written in the base scenario.
fn set_path(doc: &mut toml::Table, segs: &[Seg], value: Value) -> Result<(), String> {
    fn walk(cur: &mut Value, segs: &[Seg], value: Value, done: &str) -> Result<(), String> {
        let Some((first, rest)) = segs.split_first() else {
            *cur = value;
            return Ok(());
        };
        match first {
            Seg::Key(k) => {
                let here = if done.is_empty() {
                    k.clone()
                } else {
                    format!("{done}.{k}")
                };
                let Value::Table(t) = cur else {
                    return Err(format!("`{done}` is not a table in the base scenario"));
                };
                if !t.contains_key(k) {
                    if matches!(rest.first(), Some(Seg::Index(_))) {
                        return Err(format!(
                            "`{here}` is not written in the base scenario, so its element cannot \
                             be swept alone: write the whole array in the base, or sweep \
                             `{here}` with whole arrays as values"
                        ));
                    }
                    t.insert(k.clone(), Value::Table(toml::Table::new()));
                }
                let next = t.get_mut(k).ok_or("unreachable")?;
                if rest.is_empty() {
                    *next = value;
                    return Ok(());
                }
                walk(next, rest, value, &here)
            }
            Seg::Index(i) => {
                let Value::Array(a) = cur else {
                    return Err(format!("`{done}` is not an array in the base scenario"));
                };
                let len = a.len();
                let Some(next) = a.get_mut(*i) else {
                    return Err(format!(
                        "index {i} is out of range: `{done}` has {len} elements in the base \
                         scenario"
                    ));
                };
                walk(next, rest, value, &format!("{done}[{i}]"))
            }
        }
    }
    let mut root = Value::Table(std::mem::take(doc));
    let r = walk(&mut root, segs, value, "");
    if let Value::Table(t) = root {
        *doc = t;
    }
    r
}

impl Sweep {
    /// Loads and validates a sweep file and its base scenarios. Every run's scenario is
    /// checked later by [`Sweep::check_all`].
    pub fn load(path: &Path) -> Result<Self, Box<Located>> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| {
            Box::new(Located::file_level(
                &file,
                format!("cannot read sweep file: {e}"),
            ))
        })?;
        let src = String::from_utf8(bytes).map_err(|e| {
            Box::new(Located::file_level(
                &file,
                format!("sweep file is not valid UTF-8: {e}"),
            ))
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into());
        Self::load_str(&file, &stem, &src, &dir)
    }

    /// Loads sweep text; `file` names it in messages, base paths resolve against `dir`.
    pub fn load_str(file: &str, stem: &str, src: &str, dir: &Path) -> Result<Self, Box<Located>> {
        let at = |keys: &[Seg], field: Option<String>, message: String| {
            Box::new(Located {
                file: file.to_string(),
                span: span_at(src, keys),
                field,
                message,
                help: None,
                source: src.to_string(),
            })
        };
        let parsed: SweepFile = toml::from_str(src).map_err(|e| {
            let mut message = e.message().trim().to_string();
            let help = message.starts_with("unknown field").then(|| {
                "a sweep file takes: name, description, base, controllers, duration_s, [grid], \
                 [monte_carlo] (draws, seed, [monte_carlo.fields]); see docs/cluster/README.md"
                    .to_string()
            });
            if message.is_empty() {
                message = "invalid sweep file".into();
            }
            Box::new(Located {
                file: file.to_string(),
                span: e.span(),
                field: None,
                message,
                help,
                source: src.to_string(),
            })
        })?;

        // Base scenarios.
        let mut bases = Vec::new();
        let written = parsed.base.clone().unwrap_or_default();
        if parsed.base.is_some() && written.is_empty() {
            return Err(at(
                &[key("base")],
                Some("base".into()),
                "base = []: an empty list gives no runs (leave `base` out for the built-in \
                 scenario)"
                    .into(),
            ));
        }
        for (i, rel) in written.iter().enumerate() {
            let p = dir.join(rel);
            let shown = p.display().to_string();
            let text = std::fs::read(&p)
                .map_err(|e| e.to_string())
                .and_then(|b| String::from_utf8(b).map_err(|e| e.to_string()))
                .map_err(|e| {
                    at(
                        &[key("base"), Seg::Index(i)],
                        Some(format!("base[{i}]")),
                        format!("base[{i}] = \"{rel}\": cannot read scenario {shown}: {e}"),
                    )
                })?;
            let table: toml::Table = toml::from_str(&text).map_err(|e| {
                Box::new(Located {
                    file: shown.clone(),
                    span: e.span(),
                    field: None,
                    message: e.message().trim().to_string(),
                    help: None,
                    source: text.clone(),
                })
            })?;
            bases.push(Base {
                label: rel.clone(),
                file: shown,
                dir: p.parent().map(Path::to_path_buf).unwrap_or_default(),
                stem: p
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "scenario".into()),
                source: text,
                table,
            });
        }
        if bases.is_empty() {
            bases.push(Base {
                label: "built-in".into(),
                file: "built-in:default".into(),
                dir: dir.to_path_buf(),
                stem: "default".into(),
                source: String::new(),
                table: toml::Table::new(),
            });
        }

        // Controllers.
        let controllers = parsed.controllers.clone().unwrap_or_default();
        if parsed.controllers.is_some() && controllers.is_empty() {
            return Err(at(
                &[key("controllers")],
                Some("controllers".into()),
                "controllers = []: an empty list gives no runs (leave `controllers` out to keep \
                 each base scenario's controller)"
                    .into(),
            ));
        }
        for (i, c) in controllers.iter().enumerate() {
            if !CONTROLLER_KINDS.contains(&c.as_str()) {
                return Err(at(
                    &[key("controllers"), Seg::Index(i)],
                    Some(format!("controllers[{i}]")),
                    format!(
                        "controllers[{i}] = \"{c}\": not a controller kind (one of: {})",
                        CONTROLLER_KINDS.join(", ")
                    ),
                ));
            }
        }
        if let Some(d) = parsed.duration_s {
            if !(d.is_finite() && d > 0.0) {
                return Err(at(
                    &[key("duration_s")],
                    Some("duration_s".into()),
                    format!("duration_s = {d}: must be finite and > 0"),
                ));
            }
        }

        // Grid.
        let mut grid = Vec::new();
        for (path, v) in &parsed.grid {
            let here = [key("grid"), key(path)];
            let field = Some(format!("grid.\"{path}\""));
            let segs = parse_field_path(path).ok_or_else(|| {
                at(
                    &here,
                    field.clone(),
                    format!(
                        "grid.\"{path}\": not a field path (write keys separated by dots, indices \
                         in brackets: \"controller.arscr.k1_per_s[0]\")"
                    ),
                )
            })?;
            let Value::Array(values) = v else {
                return Err(at(
                    &here,
                    field,
                    format!("grid.\"{path}\" = {v}: must be a list of values"),
                ));
            };
            if values.is_empty() {
                return Err(at(
                    &here,
                    field,
                    format!("grid.\"{path}\" = []: an empty list gives no runs"),
                ));
            }
            grid.push(Axis {
                path: path.clone(),
                segs,
                values: values.clone(),
            });
        }

        // Monte Carlo.
        let (draws, seed, mut mc) = match &parsed.monte_carlo {
            None => (0, 0, Vec::new()),
            Some(m) => {
                if m.draws == 0 {
                    return Err(at(
                        &[key("monte_carlo"), key("draws")],
                        Some("monte_carlo.draws".into()),
                        "monte_carlo.draws = 0: must be at least 1".into(),
                    ));
                }
                (m.draws, m.seed, Vec::new())
            }
        };
        if let Some(m) = &parsed.monte_carlo {
            for (path, d) in &m.fields {
                let here = [key("monte_carlo"), key("fields"), key(path)];
                let name = format!("monte_carlo.fields.\"{path}\"");
                let fail = |msg: String| at(&here, Some(name.clone()), format!("{name}: {msg}"));
                let segs = parse_field_path(path).ok_or_else(|| {
                    fail("not a field path (keys separated by dots, indices in brackets)".into())
                })?;
                let dist = parse_dist(d).map_err(fail)?;
                let sampler = match dist {
                    Dist::Uniform { low, high } => Uniform::new(low, high)
                        .map(Sampler::Uniform)
                        .map_err(|e| e.to_string()),
                    Dist::Normal { mean, std } => Normal::new(mean, std)
                        .map(Sampler::Normal)
                        .map_err(|e| e.to_string()),
                    Dist::LogNormal { median, sigma } => LogNormal::new(median.ln(), sigma)
                        .map(Sampler::LogNormal)
                        .map_err(|e| e.to_string()),
                }
                .map_err(fail)?;
                if grid.iter().any(|a| a.path == *path) {
                    return Err(fail(
                        "is also a grid axis; a field is either swept or drawn".into(),
                    ));
                }
                mc.push(McField {
                    path: path.clone(),
                    segs,
                    dist,
                    sampler,
                });
            }
        }

        // Size.
        let mut n: usize = bases.len().max(1);
        let factors = std::iter::once(controllers.len().max(1))
            .chain(grid.iter().map(|a| a.values.len()))
            .chain(std::iter::once(
                usize::try_from(draws.max(1)).unwrap_or(usize::MAX),
            ));
        for f in factors {
            n = n.checked_mul(f).filter(|&n| n <= MAX_RUNS).ok_or_else(|| {
                Box::new(Located::file_level(
                    file,
                    format!("the sweep has more than {MAX_RUNS} runs; split it into several files"),
                ))
            })?;
        }

        let mut h = fnv1a(b"gantry-sweep\0", 0xcbf2_9ce4_8422_2325);
        h = fnv1a(src.as_bytes(), h);
        for b in &bases {
            h = fnv1a(b"\0base\0", h);
            h = fnv1a(b.label.as_bytes(), h);
            h = fnv1a(b"\0", h);
            h = fnv1a(b.source.as_bytes(), h);
        }
        Ok(Self {
            file: file.to_string(),
            source: src.to_string(),
            name: parsed.name.clone().unwrap_or_else(|| stem.to_string()),
            description: parsed.description.clone().unwrap_or_default(),
            bases,
            controllers,
            duration_s: parsed.duration_s,
            grid,
            draws,
            seed,
            mc,
            hash: format!("{h:016x}"),
        })
    }

    /// Number of runs.
    pub fn run_count(&self) -> usize {
        self.bases.len()
            * self.controllers.len().max(1)
            * self.grid.iter().map(|a| a.values.len()).product::<usize>()
            * usize::try_from(self.draws.max(1)).unwrap_or(usize::MAX)
    }

    /// The columns naming each run's values, before the status and metrics: `run`, `base`,
    /// `controller` (when listed), one per grid axis, `draw` and one per Monte Carlo field.
    pub fn value_columns(&self) -> Vec<String> {
        let mut c = vec!["run".to_string(), "base".to_string()];
        if !self.controllers.is_empty() {
            c.push("controller".into());
        }
        c.extend(self.grid.iter().map(|a| a.path.clone()));
        if self.draws > 0 {
            c.push("draw".into());
            c.extend(self.mc.iter().map(|m| m.path.clone()));
        }
        c
    }

    /// The values of run `index` (< [`Sweep::run_count`]).
    pub fn point(&self, index: usize) -> Point {
        let mut rest = index;
        let draw = if self.draws > 0 {
            let d = self.draws as usize;
            let k = rest % d;
            rest /= d;
            Some(k as u64)
        } else {
            None
        };
        let mut grid = vec![Value::Boolean(false); self.grid.len()];
        for (slot, axis) in grid.iter_mut().zip(&self.grid).rev() {
            let n = axis.values.len();
            *slot = axis.values[rest % n].clone();
            rest /= n;
        }
        let controller = if self.controllers.is_empty() {
            None
        } else {
            let n = self.controllers.len();
            let c = self.controllers[rest % n].clone();
            rest /= n;
            Some(c)
        };
        let base = rest % self.bases.len();
        let mc = match draw {
            Some(k) => self.draw_values(k),
            None => Vec::new(),
        };
        Point {
            index,
            base,
            controller,
            grid,
            draw,
            mc,
        }
    }

    /// Draw `k`'s values of the Monte Carlo fields: a PCG stream seeded from `(seed, k)` only.
    pub fn draw_values(&self, k: u64) -> Vec<f64> {
        let mixed = fnv1a(
            &k.to_le_bytes(),
            fnv1a(&self.seed.to_le_bytes(), 0x9e37_79b9_7f4a_7c15),
        );
        let mut rng = Pcg64Mcg::seed_from_u64(mixed);
        self.mc
            .iter()
            .map(|f| match f.sampler {
                Sampler::Uniform(d) => d.sample(&mut rng),
                Sampler::Normal(d) => d.sample(&mut rng),
                Sampler::LogNormal(d) => d.sample(&mut rng),
            })
            .collect()
    }

    /// The cells of `p`'s value columns ([`Sweep::value_columns`]).
    pub fn value_cells(&self, p: &Point) -> Vec<String> {
        let mut c = vec![p.index.to_string(), self.bases[p.base].label.clone()];
        if let Some(k) = &p.controller {
            c.push(k.clone());
        }
        c.extend(p.grid.iter().map(cell));
        if let Some(d) = p.draw {
            c.push(d.to_string());
            c.extend(p.mc.iter().map(|x| format!("{x}")));
        }
        c
    }

    /// Every edit of run `p` as `(path, segments, value, where in the sweep file)`.
    fn edits(&self, p: &Point) -> Vec<(String, Vec<Seg>, Value, Vec<Seg>)> {
        let mut e = Vec::new();
        if let Some((i, c)) = p
            .controller
            .as_ref()
            .and_then(|c| self.controllers.iter().position(|x| x == c).map(|i| (i, c)))
        {
            e.push((
                "controller.kind".into(),
                vec![key("controller"), key("kind")],
                Value::String(c.clone()),
                vec![key("controllers"), Seg::Index(i)],
            ));
        }
        for (axis, v) in self.grid.iter().zip(&p.grid) {
            let i = axis.values.iter().position(|x| x == v).unwrap_or(0);
            e.push((
                axis.path.clone(),
                axis.segs.clone(),
                v.clone(),
                vec![key("grid"), key(&axis.path), Seg::Index(i)],
            ));
        }
        for (f, x) in self.mc.iter().zip(&p.mc) {
            e.push((
                f.path.clone(),
                f.segs.clone(),
                Value::Float(*x),
                vec![key("monte_carlo"), key("fields"), key(&f.path)],
            ));
        }
        e
    }

    fn located(&self, keys: &[Seg], field: String, message: String) -> Box<Located> {
        Box::new(Located {
            file: self.file.clone(),
            span: span_at(&self.source, keys),
            field: Some(field),
            message,
            help: None,
            source: self.source.clone(),
        })
    }

    /// The scenario text of run `p` with the given edits applied, or where an edit fails.
    fn text_with(
        &self,
        p: &Point,
        edits: &[(String, Vec<Seg>, Value, Vec<Seg>)],
    ) -> Result<String, Box<Located>> {
        let base = &self.bases[p.base];
        let mut doc = base.table.clone();
        for (path, segs, v, at) in edits {
            set_path(&mut doc, segs, v.clone()).map_err(|m| {
                self.located(
                    at,
                    seg_name(at),
                    format!("{path} (base {}): {m}", base.file),
                )
            })?;
        }
        toml::to_string(&doc)
            .map_err(|e| self.located(&[], p.index.to_string(), format!("run {}: {e}", p.index)))
    }

    /// The scenario text of run `p` (the base's TOML document with the run's values written in).
    pub fn scenario_text(&self, p: &Point) -> Result<String, Box<Located>> {
        self.text_with(p, &self.edits(p))
    }

    /// `(file name for messages, default scenario name, base folder)` of run `p`.
    pub fn scenario_origin(&self, p: &Point) -> (String, String, PathBuf) {
        let b = &self.bases[p.base];
        (
            format!("{} (run {} of {})", b.file, p.index, self.file),
            format!("{}-{}", b.stem, p.index),
            b.dir.clone(),
        )
    }

    /// The sweep's `duration_s` (replacing every run's), s.
    pub fn duration_s(&self) -> Option<f64> {
        self.duration_s
    }

    /// Checks run `p`'s scenario text with the engine.
    fn engine_check(
        &self,
        engine: &dyn Engine,
        p: &Point,
        text: &str,
    ) -> Result<(), crate::Problem> {
        let (file, stem, dir) = self.scenario_origin(p);
        engine.check(&crate::ScenarioText {
            file: &file,
            default_name: &stem,
            src: text,
            base_dir: &dir,
            duration_s: self.duration_s,
        })
    }

    /// Runs run `p` with the engine.
    pub fn engine_run(
        &self,
        engine: &dyn Engine,
        p: &Point,
    ) -> Result<crate::Outcome, Box<Located>> {
        let text = self.scenario_text(p)?;
        let (file, stem, dir) = self.scenario_origin(p);
        Ok(engine
            .run(&crate::ScenarioText {
                file: &file,
                default_name: &stem,
                src: &text,
                base_dir: &dir,
                duration_s: self.duration_s,
            })
            .unwrap_or_else(|_| crate::Outcome {
                status: crate::Status::Error,
                diverged_at_s: None,
                metrics: vec![f64::NAN; engine.metric_columns().len()],
            }))
    }

    /// Checks every base scenario and every run's scenario as a run would, before anything
    /// runs. A failing run is blamed on the sweep-file value that makes it fail (tried one
    /// value at a time), located in the sweep file.
    pub fn check_all(&self, engine: &dyn Engine) -> Result<(), Box<Located>> {
        for b in &self.bases {
            let text = |duration_s| crate::ScenarioText {
                file: &b.file,
                default_name: &b.stem,
                src: &b.source,
                base_dir: &b.dir,
                duration_s,
            };
            // The base as written: its own problems are located in its own file.
            engine.check(&text(None)).map_err(|pr| {
                Box::new(Located {
                    file: b.file.clone(),
                    span: pr.span,
                    field: pr.field,
                    message: pr.message,
                    help: None,
                    source: b.source.clone(),
                })
            })?;
            // With the sweep's duration: a problem is the sweep's `duration_s`.
            if let Some(d) = self.duration_s {
                engine.check(&text(Some(d))).map_err(|pr| {
                    self.located(
                        &[key("duration_s")],
                        "duration_s".into(),
                        format!("duration_s = {d} in base {}: {}", b.file, pr.message),
                    )
                })?;
            }
        }
        for i in 0..self.run_count() {
            self.check_run(engine, &self.point(i))?;
        }
        Ok(())
    }

    fn check_run(&self, engine: &dyn Engine, p: &Point) -> Result<(), Box<Located>> {
        let edits = self.edits(p);
        let text = self.text_with(p, &edits)?;
        let Err(problem) = self.engine_check(engine, p, &text) else {
            return Ok(());
        };
        let base = &self.bases[p.base];
        // Which single value makes the base fail?
        for e in &edits {
            let alone = self.text_with(p, std::slice::from_ref(e))?;
            if let Err(pr) = self.engine_check(engine, p, &alone) {
                let shown = if e.0 == "controller.kind" {
                    format!("\"{}\"", cell(&e.2))
                } else {
                    cell(&e.2)
                };
                return Err(self.located(
                    &e.3,
                    seg_name(&e.3),
                    format!(
                        "run {} sets {} = {shown} in base {}: {}",
                        p.index, e.0, base.file, pr.message
                    ),
                ));
            }
        }
        let values: Vec<String> = edits
            .iter()
            .map(|e| format!("{} = {}", e.0, cell(&e.2)))
            .collect();
        Err(self.located(
            &[],
            format!("run {}", p.index),
            format!(
                "run {} ({}) in base {}: {}",
                p.index,
                values.join(", "),
                base.file,
                problem.message
            ),
        ))
    }

    /// Hash of the sweep file and its base scenarios, identifying its shards.
    pub fn id(&self) -> &str {
        &self.hash
    }

    /// For each controller value (or the single base controller), the first run using it: the
    /// pilot runs that estimate a run's wall time.
    pub fn pilot_indices(&self) -> Vec<usize> {
        let per_controller = self.run_count() / self.bases.len() / self.controllers.len().max(1);
        (0..self.controllers.len().max(1))
            .map(|c| c * per_controller)
            .collect()
    }
}

fn parse_dist(d: &DistToml) -> Result<Dist, String> {
    let given = [
        ("low", d.low),
        ("high", d.high),
        ("mean", d.mean),
        ("std", d.std),
        ("median", d.median),
        ("sigma", d.sigma),
    ];
    let takes: &[&str] = match d.dist.as_str() {
        "uniform" => &["low", "high"],
        "normal" => &["mean", "std"],
        "log_normal" => &["median", "sigma"],
        other => {
            return Err(format!(
                "dist = \"{other}\": not a distribution (uniform, normal, log_normal)"
            ))
        }
    };
    for (k, v) in given {
        match (takes.contains(&k), v) {
            (false, Some(_)) => {
                return Err(format!(
                    "`{k}` does not apply to dist = \"{}\" (it takes {})",
                    d.dist,
                    takes.join(", ")
                ))
            }
            (true, None) => {
                return Err(format!(
                    "dist = \"{}\" needs `{k}` (it takes {})",
                    d.dist,
                    takes.join(", ")
                ))
            }
            (true, Some(x)) if !x.is_finite() => return Err(format!("{k} = {x}: must be finite")),
            _ => {}
        }
    }
    let g = |x: Option<f64>| x.unwrap_or(f64::NAN);
    Ok(match d.dist.as_str() {
        "uniform" => {
            let (low, high) = (g(d.low), g(d.high));
            if low >= high {
                return Err(format!("low = {low}, high = {high}: low must be < high"));
            }
            Dist::Uniform { low, high }
        }
        "normal" => {
            let (mean, std) = (g(d.mean), g(d.std));
            if std <= 0.0 {
                return Err(format!("std = {std}: must be > 0"));
            }
            Dist::Normal { mean, std }
        }
        _ => {
            let (median, sigma) = (g(d.median), g(d.sigma));
            if median <= 0.0 {
                return Err(format!("median = {median}: must be > 0"));
            }
            if sigma <= 0.0 {
                return Err(format!("sigma = {sigma}: must be > 0"));
            }
            Dist::LogNormal { median, sigma }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(src: &str) -> Result<Sweep, Box<Located>> {
        Sweep::load_str("s.toml", "s", src, Path::new("."))
    }

    #[test]
    fn field_paths_parse_keys_and_indices() {
        assert_eq!(
            parse_field_path("controller.arscr.k1_per_s[1]"),
            Some(vec![
                key("controller"),
                key("arscr"),
                key("k1_per_s"),
                Seg::Index(1)
            ])
        );
        assert_eq!(parse_field_path("a..b"), None);
        assert_eq!(parse_field_path("a[x]"), None);
        assert_eq!(parse_field_path("a[1"), None);
    }

    #[test]
    fn runs_are_the_cartesian_product_with_draws_fastest() {
        let s = sweep(
            "controllers = [\"pd\", \"arscr\"]\n[grid]\n\"plant.mh_kg\" = [1.0, 2.0, 3.0]\n\
             [monte_carlo]\ndraws = 4\nseed = 7\n[monte_carlo.fields]\n\
             \"plant.m1_kg\" = { dist = \"uniform\", low = 10.0, high = 11.0 }\n",
        )
        .unwrap();
        assert_eq!(s.run_count(), 2 * 3 * 4);
        let p = s.point(2 * 4 + 3 + 12);
        assert_eq!(p.controller.as_deref(), Some("arscr"));
        assert_eq!(p.grid, vec![Value::Float(3.0)]);
        assert_eq!(p.draw, Some(3));
        // Same draw, other controller: the same sampled plant.
        assert_eq!(s.point(3).mc, p.mc);
        assert!((10.0..11.0).contains(&p.mc[0]));
        assert_ne!(s.point(0).mc, s.point(1).mc);
        let text = s.scenario_text(&p).unwrap();
        let t: toml::Table = toml::from_str(&text).unwrap();
        assert_eq!(t["plant"]["mh_kg"].as_float(), Some(3.0));
        assert_eq!(t["controller"]["kind"].as_str(), Some("arscr"));
    }

    #[test]
    fn bad_distribution_parameters_are_located() {
        for (d, want) in [
            (
                "{ dist = \"normal\", mean = 1.0, std = -1.0 }",
                "std = -1: must be > 0",
            ),
            (
                "{ dist = \"uniform\", low = 2.0, high = 1.0 }",
                "low must be < high",
            ),
            (
                "{ dist = \"log_normal\", median = 0.0, sigma = 1.0 }",
                "median = 0",
            ),
            ("{ dist = \"normal\", mean = 1.0 }", "needs `std`"),
            (
                "{ dist = \"normal\", mean = 1.0, std = 1.0, low = 0.0 }",
                "`low` does not apply",
            ),
            ("{ dist = \"cauchy\", mean = 1.0 }", "not a distribution"),
        ] {
            let src = format!(
                "[monte_carlo]\ndraws = 2\nseed = 1\n[monte_carlo.fields]\n\"plant.mh_kg\" = {d}\n"
            );
            let e = sweep(&src).unwrap_err();
            assert!(e.message.contains(want), "{d}: {}", e.message);
            assert_eq!(e.line_col().map(|l| l.0), Some(5), "{d}: {e}");
        }
    }

    #[test]
    fn an_empty_grid_axis_is_located() {
        let e = sweep("[grid]\n\"plant.mh_kg\" = []\n").unwrap_err();
        assert!(e.message.contains("empty list gives no runs"), "{e}");
        assert_eq!(e.line_col(), Some((2, 17)));
    }
}
