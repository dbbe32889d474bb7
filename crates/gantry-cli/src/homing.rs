//! Homing and squaring with one home switch per side (as LinuxCNC squares a gantry).
//!
//! Both sides search toward their switches at the search speed, each under its own position
//! loop; a side stops where its switch trips and latches its encoder reading, while the other
//! keeps searching — this squares the beam against the switches. Then both sides move together
//! by their stored offsets (`home_m − switch_m[i]`, the calibration that makes the beam square
//! at home) and hold. The switches trip anywhere within `tolerance_m` past their position
//! (repeatability, drawn with a seed), so the beam ends square to within that tolerance plus one
//! sample of search travel.
//!
//! `gantry home SCENARIO` runs it from the scenario's initial (racked) state, `[homing]`
//! section, and writes the homing figure.

use std::path::{Path, PathBuf};

use gantry_core::control::{Command, Controller, Measurement, PdGains, Signals};
use gantry_core::trajectory::RefSample;
use gantry_core::ForceLimits;
use gantry_sim::{run_closed_loop, SimConfig, SimLog};
use serde::Deserialize;

use crate::diag::{CliError, Diagnostic};
use crate::outdir::{OutOptions, Owner, StagedDir};
use crate::plot::{Figure, Panel, Series};

/// `[homing]` of a scenario.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HomingToml {
    /// Positions of the two home switches `(motor 1, motor 2)` in machine coordinates, m.
    /// Default `[0.01, 0.0103]` (the second switch mounted 0.3 mm further).
    #[serde(default, deserialize_with = "crate::scenario::schema::exact")]
    pub switch_m: Option<[f64; 2]>,
    /// Repeatability of the switches, m: each trips somewhere in `[switch, switch + tol]`.
    /// Default 20 µm.
    pub tolerance_m: Option<f64>,
    /// Machine position both sides go to after the switches (square there), m. Default 0.
    pub home_m: Option<f64>,
    /// Search speed toward the switches, m/s. Default 10 mm/s.
    pub search_speed_mps: Option<f64>,
    /// Seed of the switches' trip points. Default 1.
    pub seed: Option<u64>,
}

/// Homing settings (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HomingParams {
    /// Switch positions, m (machine coordinates).
    pub switch_m: [f64; 2],
    /// Switch repeatability, m.
    pub tolerance_m: f64,
    /// Home position, m.
    pub home_m: f64,
    /// Search speed, m/s (positive: the direction is toward the switches).
    pub search_speed_mps: f64,
    /// Seed of the trip points.
    pub seed: u64,
}

impl Default for HomingParams {
    fn default() -> Self {
        Self {
            switch_m: [0.01, 0.0103],
            tolerance_m: 2e-5,
            home_m: 0.0,
            search_speed_mps: 0.01,
            seed: 1,
        }
    }
}

impl HomingParams {
    /// From the TOML section over the defaults; the error names `homing.FIELD` and the value.
    pub fn from_toml(t: &HomingToml) -> Result<Self, (String, String)> {
        let d = Self::default();
        let p = Self {
            switch_m: t.switch_m.unwrap_or(d.switch_m),
            tolerance_m: t.tolerance_m.unwrap_or(d.tolerance_m),
            home_m: t.home_m.unwrap_or(d.home_m),
            search_speed_mps: t.search_speed_mps.unwrap_or(d.search_speed_mps),
            seed: t.seed.unwrap_or(d.seed),
        };
        let bad = |f: &str, v: f64, r: &str| {
            Err((format!("homing.{f}"), format!("homing.{f} = {v}: {r}")))
        };
        for (i, s) in p.switch_m.iter().enumerate() {
            if !s.is_finite() || s.abs() > 10.0 {
                return bad(
                    &format!("switch_m[{i}]"),
                    *s,
                    "must be finite, within ±10 m",
                );
            }
        }
        if !(p.tolerance_m.is_finite() && p.tolerance_m >= 0.0 && p.tolerance_m <= 0.01) {
            return bad("tolerance_m", p.tolerance_m, "must be in [0, 0.01] m");
        }
        if !(p.home_m.is_finite() && p.home_m.abs() <= 10.0) {
            return bad("home_m", p.home_m, "must be finite, within ±10 m");
        }
        if !(p.search_speed_mps.is_finite()
            && p.search_speed_mps > 0.0
            && p.search_speed_mps <= 0.5)
        {
            return bad(
                "search_speed_mps",
                p.search_speed_mps,
                "must be in (0, 0.5] m/s",
            );
        }
        Ok(p)
    }
}

/// SplitMix64 → a number in [0, 1): the switches' trip points need two draws, not an RNG crate.
fn unit(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Search,
    MoveHome,
    Done,
}

/// The homing sequence as a controller: per side a PD position loop on the incremental encoder
/// reading (counted from power-on), the reference generated by the sequence.
///
/// The switches are the simulator's: a switch reads "on" once the side's encoder position (in
/// machine coordinates, within one count of the true position) reaches its trip point.
#[derive(Clone, Debug)]
pub struct HomingSequence {
    p: HomingParams,
    gains: PdGains,
    limits: ForceLimits,
    trip_m: [f64; 2],
    origin: Option<[f64; 2]>,
    reading0: [f64; 2],
    phase: Phase,
    latched: [Option<f64>; 2],
    t_latched: [f64; 2],
    move_t0: f64,
    move_len_s: f64,
    refs: [f64; 2],
    last_t: f64,
}

impl HomingSequence {
    /// The sequence with PD gains `gains` per side and the force limits.
    pub fn new(p: HomingParams, gains: PdGains, limits: ForceLimits) -> Self {
        let mut state = p.seed;
        let trip_m = [
            p.switch_m[0] + p.tolerance_m * unit(&mut state),
            p.switch_m[1] + p.tolerance_m * unit(&mut state),
        ];
        Self {
            p,
            gains,
            limits,
            trip_m,
            origin: None,
            reading0: [0.0; 2],
            phase: Phase::Search,
            latched: [None; 2],
            t_latched: [f64::NAN; 2],
            move_t0: 0.0,
            move_len_s: 0.0,
            refs: [0.0; 2],
            last_t: 0.0,
        }
    }

    /// Where each switch actually trips this run, m.
    pub fn trip_points_m(&self) -> [f64; 2] {
        self.trip_m
    }

    /// When each side's switch tripped, s (`NaN`: not yet).
    pub fn latch_times_s(&self) -> [f64; 2] {
        self.t_latched
    }

    /// True once both sides are at home.
    pub fn is_done(&self) -> bool {
        self.phase == Phase::Done
    }

    /// Time the move to home started, s (`NaN` before).
    pub fn move_start_s(&self) -> f64 {
        if self.phase == Phase::Search {
            f64::NAN
        } else {
            self.move_t0
        }
    }
}

impl Controller for HomingSequence {
    fn update(&mut self, t_s: f64, m: &Measurement, _r: &RefSample) -> Command {
        let abs = m.x_m;
        // Incremental readings: the encoders count from where the stage was at power-on.
        let o = *self.origin.get_or_insert(abs);
        let x = [abs[0] - o[0], abs[1] - o[1]];
        let dt = (t_s - self.last_t).max(0.0);
        self.last_t = t_s;
        let v_s = self.p.search_speed_mps;
        let mut vref = [0.0; 2];
        match self.phase {
            Phase::Search => {
                for i in 0..2 {
                    if self.latched[i].is_none() {
                        if abs[i] >= self.trip_m[i] {
                            self.latched[i] = Some(x[i]);
                            self.t_latched[i] = t_s;
                            self.refs[i] = x[i];
                        } else {
                            self.refs[i] += v_s * dt;
                            vref[i] = v_s;
                        }
                    }
                }
                if let [Some(_), Some(_)] = self.latched {
                    self.phase = Phase::MoveHome;
                    self.move_t0 = t_s;
                    let far = (0..2)
                        .map(|i| (self.p.home_m - self.p.switch_m[i]).abs())
                        .fold(0.0, f64::max);
                    self.move_len_s = 0.2 + 2.0 * far / v_s;
                    self.reading0 = self.refs;
                }
            }
            Phase::MoveHome | Phase::Done => {
                // Both sides together by their stored offsets, on one cosine ramp.
                let s = ((t_s - self.move_t0) / self.move_len_s).clamp(0.0, 1.0);
                let w = 0.5 - 0.5 * (std::f64::consts::PI * s).cos();
                let wd =
                    0.5 * std::f64::consts::PI * (std::f64::consts::PI * s).sin() / self.move_len_s;
                #[allow(clippy::needless_range_loop)] // side i indexes five per-side arrays
                for i in 0..2 {
                    let c = self.latched[i].unwrap_or(self.reading0[i]);
                    let off = self.p.home_m - self.p.switch_m[i];
                    self.refs[i] = c + w * off;
                    vref[i] = if s < 1.0 { wd * off } else { 0.0 };
                }
                if s >= 1.0 {
                    self.phase = Phase::Done;
                }
            }
        }
        let g = &self.gains;
        let u = [
            g.kp_n_per_m[0] * (self.refs[0] - x[0]) + g.kd_n_s_per_m[0] * (vref[0] - m.v_mps[0]),
            g.kp_n_per_m[1] * (self.refs[1] - x[1]) + g.kd_n_s_per_m[1] * (vref[1] - m.v_mps[1]),
        ];
        Command {
            u_n: self.limits.clamp(u),
        }
    }

    fn reset(&mut self) {
        *self = Self::new(self.p, self.gains, self.limits);
    }

    fn signals(&self) -> Signals {
        Signals::default()
    }

    fn name(&self) -> &'static str {
        "homing"
    }
}

/// The outcome of a homing run.
#[derive(Clone, Debug)]
pub struct HomingResult {
    /// The run's log.
    pub log: SimLog,
    /// Settings.
    pub params: HomingParams,
    /// Where the switches tripped, m.
    pub trip_m: [f64; 2],
    /// When each switch tripped, s.
    pub latch_s: [f64; 2],
    /// Start of the move to home, s.
    pub move_start_s: f64,
    /// True skew `x1 − x2` at the start and the end, m.
    pub skew_start_end_m: (f64, f64),
    /// True positions at the end, m.
    pub final_x_m: [f64; 2],
    /// Whether the sequence finished within the run.
    pub done: bool,
}

/// Runs homing on `cfg` (its initial state is the racked start); the run lasts long enough
/// for the search and the move (`cfg.duration_s` is replaced).
pub fn home(cfg: &SimConfig, p: HomingParams) -> Result<HomingResult, String> {
    let ic = &cfg.initial;
    let lb = cfg.plant.lb_m;
    let x0 = [ic.x_m - 0.5 * ic.skew_m, ic.x_m + 0.5 * ic.skew_m];
    #[allow(clippy::needless_range_loop)] // side i indexes x0 and the switches, and is named
    for i in 0..2 {
        if x0[i] >= p.switch_m[i] {
            return Err(format!(
                "homing.switch_m[{i}] = {}: motor {} starts at {} m, on or past its switch (the \
                 search runs toward +x)",
                p.switch_m[i],
                i + 1,
                x0[i]
            ));
        }
    }
    let _ = lb;
    let search = (0..2)
        .map(|i| p.switch_m[i] + p.tolerance_m - x0[i])
        .fold(0.0, f64::max);
    let far = (0..2)
        .map(|i| (p.home_m - p.switch_m[i]).abs())
        .fold(0.0, f64::max);
    let mut c = *cfg;
    c.reference = gantry_core::trajectory::Trajectory::Constant { position_m: 0.0 };
    c.duration_s = 0.3 + search / p.search_speed_mps + 0.2 + 2.0 * far / p.search_speed_mps + 0.3;
    let mut seq = HomingSequence::new(p, PdGains::paper(), c.limits);
    let log = run_closed_loop(&c, &mut seq).map_err(|e| e.to_string())?;
    let first = log.samples.first().ok_or("empty log")?;
    let last = log.samples.last().ok_or("empty log")?;
    Ok(HomingResult {
        trip_m: seq.trip_points_m(),
        latch_s: seq.latch_times_s(),
        move_start_s: seq.move_start_s(),
        skew_start_end_m: (first.x1 - first.x2, last.x1 - last.x2),
        final_x_m: [last.x1, last.x2],
        done: seq.is_done(),
        params: p,
        log,
    })
}

/// The homing figure: both carriages with their switches, and the skew with the tolerance band.
pub fn figure(r: &HomingResult, name: &str) -> Figure {
    let s = &r.log.samples;
    let t_end = s.last().map_or(1.0, |x| x.t);
    let pts = |f: fn(&gantry_sim::Sample) -> f64| s.iter().map(|x| (x.t, f(x))).collect::<Vec<_>>();
    let blue = plotters::style::RGBColor(31, 119, 180);
    let orange = plotters::style::RGBColor(255, 127, 14);
    let grey = plotters::style::RGBColor(120, 120, 120);
    let mut pos = Panel::new("Carriage positions and home switches", "t (s)", "x")
        .length()
        .x_fixed(0.0, t_end)
        .with(Series::line("x1", blue, pts(|x| x.x1)))
        .with(Series::line("x2", orange, pts(|x| x.x2)))
        .with(Series::hline(
            "switch 1",
            blue,
            r.params.switch_m[0],
            (0.0, t_end),
        ))
        .with(Series::hline(
            "switch 2",
            orange,
            r.params.switch_m[1],
            (0.0, t_end),
        ))
        .with(Series::hline("home", grey, r.params.home_m, (0.0, t_end)));
    let tol = r.params.tolerance_m;
    let mut skew = Panel::new("Skew x1 − x2 and the switch tolerance", "t (s)", "x1 − x2")
        .length()
        .x_fixed(0.0, t_end)
        .with(Series::line("skew", blue, pts(|x| x.x1 - x.x2)))
        .with(Series::hline("+tolerance", grey, tol, (0.0, t_end)))
        .with(Series::hline("−tolerance", grey, -tol, (0.0, t_end)));
    for (i, t) in r.latch_s.iter().enumerate() {
        if t.is_finite() {
            pos = pos.mark(*t, format!("switch {} trips", i + 1));
            skew = skew.mark(*t, format!("switch {}", i + 1));
        }
    }
    if r.move_start_s.is_finite() {
        pos = pos.mark(r.move_start_s, "move to home");
    }
    Figure {
        name: name.to_string(),
        title: "Homing and squaring from a racked start".to_string(),
        panels: vec![pos, skew],
        columns: 1,
        panel_px: (900, 380),
        notes: vec![format!(
            "Skew at start {:.1} µm, at the end {:.2} µm; switch tolerance {:.1} µm.",
            r.skew_start_end_m.0 * 1e6,
            r.skew_start_end_m.1 * 1e6,
            tol * 1e6
        )],
    }
}

/// `gantry home SCENARIO [--out DIR]`: homing from the scenario's initial state, with its
/// `[homing]` section; writes `homing.csv`, `figures/homing.svg|png` and `summary.txt`.
pub fn home_file(
    path: &Path,
    out: Option<&Path>,
    force: bool,
    quiet: bool,
) -> Result<(), CliError> {
    if let Some(o) = out {
        crate::outdir::check_out_path(o)?;
    }
    let sc = crate::scenario::load(path, crate::scenario::Overrides::default())?;
    let p = sc.homing.unwrap_or_default();
    let r = home(&sc.sim, p)
        .map_err(|e| CliError::from(Diagnostic::file_level(&sc.file, format!("homing: {e}"))))?;
    let default_location = out.is_none();
    let out: PathBuf = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-home", sc.name)));
    let source = std::fs::canonicalize(path)
        .unwrap_or_else(|_| path.to_path_buf())
        .display()
        .to_string();
    let dir = StagedDir::prepare(
        &out,
        Owner {
            command: std::env::args().collect::<Vec<_>>().join(" "),
            source,
        },
        OutOptions {
            force,
            default_location,
        },
    )?;
    if !quiet {
        for n in dir.notes() {
            crate::say::note(n);
        }
    }
    let fig = figure(&r, "homing");
    let svg = fig.to_svg()?;
    dir.write("figures/homing.svg", &svg)?;
    dir.with_file("figures/homing.png", |f| fig.write_png(f))?;
    let mut csv = String::from("t_s,x1_m,x2_m,skew_m,u1_n,u2_n\n");
    for s in &r.log.samples {
        csv += &format!(
            "{},{},{},{},{},{}\n",
            s.t,
            s.x1,
            s.x2,
            s.x1 - s.x2,
            s.u1,
            s.u2
        );
    }
    dir.write("homing.csv", csv)?;
    let summary = summary(&r);
    dir.write("summary.txt", &summary)?;
    let final_dir = dir.commit()?;
    crate::say::say(&format!("{summary}Outputs in {}", final_dir.display()))
}

/// The result in a few lines.
pub fn summary(r: &HomingResult) -> String {
    format!(
        "Homing: switches tripped at {:.6} m and {:.6} m (t = {:.3} s, {:.3} s)\n\
         skew x1 − x2: start {:.1} µm, end {:.2} µm (switch tolerance {:.1} µm){}\n",
        r.trip_m[0],
        r.trip_m[1],
        r.latch_s[0],
        r.latch_s[1],
        r.skew_start_end_m.0 * 1e6,
        r.skew_start_end_m.1 * 1e6,
        r.params.tolerance_m * 1e6,
        if r.done { "" } else { " — NOT finished" }
    )
}
