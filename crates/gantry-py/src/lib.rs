//! `gantry._gantry`, the compiled half of the Python package `gantry` (the Python half, in
//! `python/gantry/`, turns the raw columns into numpy arrays and pandas frames). Scenario
//! loading and runs go through the `gantry_cli` library, exactly as the `gantry` command does;
//! step-by-step control goes through `gantry_core::lifecycle`.

use std::path::Path;

use gantry_cli::run::RunResult;
use gantry_cli::scenario::{self, Overrides, Scenario};
use gantry_core::control::{
    AnyController, Arscr, ArscrParams, Ccc, CccGains, Lqg, LqgParams, MasterSlave, Measurement, Pd,
    PdGains,
};
use gantry_core::estimator::{DiffVelocity, EncoderPipeline};
use gantry_core::lifecycle::{FaultCause, LifecycleParams, Managed, State, Status};
use gantry_core::params::ForceLimits;
use gantry_core::trajectory::RefSample;
use gantry_sim::CSV_HEADER;
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

create_exception!(
    _gantry,
    GantryError,
    PyException,
    "Root of every gantry error."
);
create_exception!(
    _gantry,
    ScenarioError,
    GantryError,
    "A scenario file cannot be read or is invalid; the message names the file, field and value."
);
create_exception!(
    _gantry,
    ParameterError,
    GantryError,
    "A parameter is out of range; the message names the field and value."
);
create_exception!(
    _gantry,
    LifecycleError,
    GantryError,
    "A lifecycle call that the controller's state does not allow (e.g. activate while active)."
);
create_exception!(
    _gantry,
    OutputError,
    GantryError,
    "An output file could not be written."
);

/// A loaded, validated scenario.
#[pyclass(module = "gantry._gantry", name = "Scenario")]
struct PyScenario {
    inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Simulated duration, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.inner.sim.duration_s
    }

    /// Sample period, s.
    #[getter]
    fn ts_s(&self) -> f64 {
        self.inner.sim.ts_s
    }

    /// Runs the scenario (the GIL is released meanwhile).
    fn run(&self, py: Python<'_>) -> PyResult<PyRun> {
        let sc = self.inner.clone();
        // The full-rate log (the run's own `log` is thinned for figures): Python users get
        // every sample, as `log.csv` has them.
        let r = py.allow_threads(move || {
            let mut full = gantry_sim::SimLog::default();
            gantry_cli::run::run_into(&sc, &mut full).map(|mut r| {
                r.log = full;
                r
            })
        });
        r.map(|inner| PyRun { inner })
            .map_err(ParameterError::new_err)
    }
}

/// The result of one run: the log's columns (as in `log.csv`), metrics, divergence.
#[pyclass(module = "gantry._gantry", name = "RawRun")]
struct PyRun {
    inner: RunResult,
}

#[pymethods]
impl PyRun {
    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.scenario.name.clone()
    }

    /// The controller's short name, e.g. `"ARSCR"`.
    #[getter]
    fn controller(&self) -> String {
        self.inner.log.controller.to_string()
    }

    /// Column names of the log, in `log.csv`'s header order.
    #[getter]
    fn columns(&self) -> Vec<&'static str> {
        CSV_HEADER.to_vec()
    }

    /// Number of logged samples.
    #[getter]
    fn n_samples(&self) -> usize {
        self.inner.log.len()
    }

    /// What diverged and when, or None.
    #[getter]
    fn divergence(&self) -> Option<String> {
        self.inner.divergence.clone()
    }

    /// Column `name` as little-endian float64 bytes (numpy: `frombuffer(..., "<f8")`).
    fn column_bytes<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyBytes>> {
        let col = self
            .inner
            .log
            .column(name)
            .ok_or_else(|| PyKeyError::new_err(format!("no log column `{name}`")))?;
        let mut bytes = Vec::with_capacity(col.len() * 8);
        for v in col {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        Ok(PyBytes::new(py, &bytes))
    }

    /// The table metrics: `{"whole": {...}, "steady": {...}}`, each with the max and RMS of
    /// `e_s` and `e_x` (m), their settling times (s) and each motor's peak and RMS force (N); a window
    /// without data is missing.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        let rm = &self.inner.metrics;
        for (key, m) in [("whole", &rm.whole), ("steady", &rm.steady)] {
            let Some(m) = m else { continue };
            let d = PyDict::new(py);
            d.set_item("e_s_max_abs_m", m.e_s.max_abs)?;
            d.set_item("e_s_rms_m", m.e_s.rms)?;
            d.set_item("e_s_settling_time_s", m.e_s.settling_time_s)?;
            d.set_item("e_x_max_abs_m", m.e_x.max_abs)?;
            d.set_item("e_x_rms_m", m.e_x.rms)?;
            d.set_item("e_x_settling_time_s", m.e_x.settling_time_s)?;
            d.set_item("u1_peak_abs_n", m.u[0].peak_abs)?;
            d.set_item("u2_peak_abs_n", m.u[1].peak_abs)?;
            d.set_item("u1_rms_n", m.u[0].rms)?;
            d.set_item("u2_rms_n", m.u[1].rms)?;
            out.set_item(key, d)?;
        }
        out.set_item("steady_window_s", rm.steady_window_s)?;
        Ok(out)
    }

    /// Writes the log as CSV to `path`, with the writer the `gantry` command uses for
    /// `log.csv`.
    fn write_csv(&self, path: &str) -> PyResult<()> {
        let f = std::fs::File::create(path)
            .map_err(|e| OutputError::new_err(format!("{path}: cannot create: {e}")))?;
        self.inner
            .log
            .write_csv(std::io::BufWriter::new(f))
            .map_err(|e| OutputError::new_err(format!("{path}: {e}")))
    }
}

/// Loads and validates a scenario file; `duration_s` overrides its duration.
#[pyfunction]
#[pyo3(signature = (path, duration_s=None))]
fn load_scenario(path: &str, duration_s: Option<f64>) -> PyResult<PyScenario> {
    let inner = scenario::load(Path::new(path), Overrides { duration_s })
        .map_err(|d| ScenarioError::new_err(d.to_string()))?;
    Ok(PyScenario { inner })
}

/// The paper's results table (CSV text, as `gantry paper` writes it) of the given runs.
#[pyfunction]
fn results_table(runs: Vec<PyRef<'_, PyRun>>) -> PyResult<String> {
    let rs: Vec<&RunResult> = runs.iter().map(|r| &r.inner).collect();
    gantry_cli::report::csv_table(&rs).map_err(|e| OutputError::new_err(e.to_string()))
}

fn status_name(s: Status) -> &'static str {
    match s {
        Status::Ok => "ok",
        Status::Held => "held",
        Status::Inactive => "inactive",
        Status::FaultMeasurementLost => "fault_measurement_lost",
        Status::FaultSkew => "fault_skew",
        Status::FaultNonFinite => "fault_non_finite",
        Status::FaultPeriod => "fault_period",
        Status::FaultExternal => "fault_external",
        Status::InvalidTransition => "invalid_transition",
        Status::InvalidMeasurement => "invalid_measurement",
    }
}

/// A controller with a lifecycle, driven one sample at a time.
#[pyclass(module = "gantry._gantry", name = "Controller")]
struct PyController {
    inner: Managed<AnyController>,
    kind: String,
}

#[pymethods]
impl PyController {
    /// `kind`: "pd", "ccc", "master_slave", "rscr", "arscr" or "lqg" (bench presets, 4000 N).
    #[new]
    #[pyo3(signature = (kind, *, max_skew_m=2e-3, max_rejected_samples=10, bumpless_tau_s=0.02))]
    fn new(
        kind: &str,
        max_skew_m: f64,
        max_rejected_samples: u32,
        bumpless_tau_s: f64,
    ) -> PyResult<Self> {
        let lim = ForceLimits::default();
        let perr = |e: gantry_core::ParamError| ParameterError::new_err(e.to_string());
        let c: AnyController = match kind {
            "pd" => Pd::new(PdGains::paper(), lim).map_err(perr)?.into(),
            "ccc" => Ccc::new(CccGains::paper(), lim).map_err(perr)?.into(),
            "master_slave" => MasterSlave::new(PdGains::paper(), lim)
                .map_err(perr)?
                .into(),
            "rscr" => Arscr::rscr(ArscrParams::bench(), lim).map_err(perr)?.into(),
            "arscr" => Arscr::new(ArscrParams::bench(), lim).map_err(perr)?.into(),
            "lqg" => Lqg::new(LqgParams::default(), lim).map_err(perr)?.into(),
            other => {
                return Err(ParameterError::new_err(format!(
                    "kind = `{other}`: expected one of pd, ccc, master_slave, rscr, arscr, lqg"
                )))
            }
        };
        let p = LifecycleParams {
            max_skew_m,
            max_rejected_samples,
            bumpless_tau_s,
        };
        let inner = Managed::new(c, p, lim).map_err(perr)?;
        Ok(Self {
            inner,
            kind: kind.to_string(),
        })
    }

    /// Inactive → active from the measurement (m, m/s), with the force applied until now
    /// (N, bumpless start). Raises LifecycleError when not allowed.
    #[pyo3(signature = (x_m, v_mps, h_m=0.1, hd_mps=0.0, u_before_n=[0.0, 0.0]))]
    fn activate(
        &mut self,
        x_m: [f64; 2],
        v_mps: [f64; 2],
        h_m: f64,
        hd_mps: f64,
        u_before_n: [f64; 2],
    ) -> PyResult<()> {
        let m = Measurement {
            x_m,
            v_mps,
            h_m,
            hd_mps,
        };
        match self.inner.activate(&m, u_before_n) {
            Status::Ok => Ok(()),
            s => Err(LifecycleError::new_err(format!(
                "{}: activate refused: {}",
                self.kind,
                status_name(s)
            ))),
        }
    }

    /// One sample at `t_s` (s), `period_s` (s) after the last; returns `(u1_n, u2_n, status)`
    /// with status one of "ok", "held", "inactive" or "fault_*".
    #[pyo3(signature = (t_s, period_s, x_m, v_mps, pos_m, vel_mps, acc_mps2, h_m=0.1, hd_mps=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        t_s: f64,
        period_s: f64,
        x_m: [f64; 2],
        v_mps: [f64; 2],
        pos_m: f64,
        vel_mps: f64,
        acc_mps2: f64,
        h_m: f64,
        hd_mps: f64,
    ) -> (f64, f64, &'static str) {
        let m = Measurement {
            x_m,
            v_mps,
            h_m,
            hd_mps,
        };
        let r = RefSample {
            pos_m,
            vel_mps,
            acc_mps2,
        };
        let st = self.inner.step(t_s, period_s, &m, &r);
        (st.u_n[0], st.u_n[1], status_name(st.status))
    }

    /// Active or fault → inactive (zero force).
    fn deactivate(&mut self) {
        self.inner.deactivate();
    }

    /// Latches an external fault (the seam for a safety monitor).
    fn fault_input(&mut self) -> &'static str {
        status_name(self.inner.fault_input(FaultCause::External))
    }

    /// "inactive", "active" or "fault_<cause>".
    #[getter]
    fn state(&self) -> &'static str {
        match self.inner.state() {
            State::Inactive => "inactive",
            State::Active => "active",
            State::Fault(c) => status_name(c.into()),
        }
    }

    /// ARSCR's parameter estimate `ξ̂` (NaN for other controllers).
    #[getter]
    fn xi_hat(&self) -> [f64; 9] {
        self.inner.signals().xi_hat
    }
}

/// Encoder counts to positions (m) and filtered velocities (m/s).
#[pyclass(module = "gantry._gantry", name = "Encoder")]
struct PyEncoder {
    inner: EncoderPipeline,
}

#[pymethods]
impl PyEncoder {
    /// `resolution_m` per count, nominal period `ts_s` (s), low-pass `cutoff_hz` (None = pure
    /// difference).
    #[new]
    #[pyo3(signature = (resolution_m=1e-6, ts_s=5e-4, cutoff_hz=Some(500.0)))]
    fn new(resolution_m: f64, ts_s: f64, cutoff_hz: Option<f64>) -> PyResult<Self> {
        let perr = |e: gantry_core::ParamError| ParameterError::new_err(e.to_string());
        let v = DiffVelocity::new(ts_s, cutoff_hz).map_err(perr)?;
        let inner = EncoderPipeline::new([resolution_m; 2], [0.0; 2], v).map_err(perr)?;
        Ok(Self { inner })
    }

    /// One sample: `(x_m, v_mps)` of the counts, `period_s` (s) after the last.
    fn measure(&mut self, counts: [i64; 2], period_s: f64) -> ([f64; 2], [f64; 2]) {
        let m = self.inner.measure(counts, period_s, 0.0, 0.0);
        (m.x_m, m.v_mps)
    }
}

/// The compiled module.
#[pymodule]
fn _gantry(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("GantryError", py.get_type::<GantryError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("ParameterError", py.get_type::<ParameterError>())?;
    m.add("LifecycleError", py.get_type::<LifecycleError>())?;
    m.add("OutputError", py.get_type::<OutputError>())?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PyRun>()?;
    m.add_class::<PyController>()?;
    m.add_class::<PyEncoder>()?;
    m.add_function(wrap_pyfunction!(load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(results_table, m)?)?;
    Ok(())
}
