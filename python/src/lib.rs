//! `slidewire._core`: slidewire's cores as a CPython extension, the native half of the
//! `slidewire` Python package (`python/slidewire/`, which turns what this module returns into
//! numpy arrays).
//!
//! What crosses into Python is plain data: names, floats, `bytes` of little-endian `f64`
//! columns and the run's report as JSON text. No zenoh is linked in; rerun only for
//! `simulate(rrd=…)`, through the dashboard's recorder (`slidewire_dashboard::offline`).
//!
//! A law written in Python runs through the same closed loop as the paper's
//! ([`slidewire_sim::offline::run_closed_loop_with`], via
//! [`slidewire_sim::studies::run_offline_with`]): it is registered as a [`LawSpec`] whose
//! controller (`PyLaw`) calls the object's `step` once per control period.

mod agent;

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};

use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};
use slidewire_controller::params::ParamFileError;
use slidewire_controller::{
    ControlOutput, Controller, JointState, Law, LawSetup, LawSpec, ParamSet, ReferenceSample,
    Registry,
};
use slidewire_dashboard::offline::write_offline_rrd;
use slidewire_plant::{PlantEntry, Vec2};
use slidewire_protocol::inject::parse_span;
use slidewire_sim::load::{load_params, load_scenario};
use slidewire_sim::offline::{CommandPath, LoopSample};
use slidewire_sim::studies::{RunResult, RunSpec, run_offline_with};
use slidewire_sweep::grid::{List, Loss, Misses, SpanList};
use slidewire_sweep::report::{Report, ReportCommand, RunEntry};
use slidewire_sweep::{SweepOptions, SweepRun, run_sweep};

/// The most signals of its own a Python law may record (the Rust laws' limit).
const MAX_SIGNALS: usize = slidewire_controller::laws::MAX_SIGNALS;

/// What went wrong inside a Python law's `step`, kept until the loop has stopped.
type Failure = Arc<Mutex<Option<PyErr>>>;

/// A Python object with `step(t, q, qdot, q_d, qd_dot, qd_ddot)`, registered as a law.
struct PyLawSpec {
    name: String,
    object: Py<PyAny>,
    signal_names: Vec<String>,
    failure: Failure,
    /// Every run steps its own `copy.deepcopy` of the object (a sweep's cells run in parallel);
    /// else runs step the object itself (`simulate`: the caller may look at it afterwards).
    copies: bool,
}

impl LawSpec for PyLawSpec {
    fn name(&self) -> &str {
        &self.name
    }

    fn summary(&self) -> &str {
        "a law written in Python"
    }

    fn params(&self, overrides: Option<&toml::Table>) -> Result<toml::Table, ParamFileError> {
        // Its parameters are the Python object's own business.
        match overrides {
            Some(t) if !t.is_empty() => Err(ParamFileError::Parse(format!(
                "[{}]: a Python law takes its parameters in Python, not from --params",
                self.name
            ))),
            _ => Ok(toml::Table::new()),
        }
    }

    fn build(
        &self,
        _params: &toml::Table,
        setup: &LawSetup,
    ) -> Result<Box<dyn Controller>, ParamFileError> {
        // `step` is looked up once per run, not once per sample.
        let (object, step) = Python::attach(|py| {
            let mut object = self.object.bind(py).clone();
            if self.copies {
                object = py.import("copy")?.call_method1("deepcopy", (object,))?;
            }
            object.getattr("step").map(|step| (object.clone().unbind(), step.unbind()))
        })
        .map_err(|e| ParamFileError::Parse(format!("{}: {e}", self.name)))?;
        let mut law = PyLaw {
            name: self.name.clone(),
            object,
            step,
            signal_names: self.signal_names.clone(),
            period_s: setup.control_period_s,
            k: 0,
            failure: self.failure.clone(),
        };
        // A run starts from the law's initial memory, whatever the object did before.
        law.reset();
        if self.failure.lock().unwrap_or_else(PoisonError::into_inner).is_some() {
            return Err(ParamFileError::Parse(format!("{}.reset raised", self.name)));
        }
        Ok(Box::new(law))
    }
}

/// The controller of a [`PyLawSpec`]: calls `step` at every sample, `reset` (if the object has
/// one) when a run starts over.
///
/// `t` is `k · T`, as the plant stamps its samples. A `step` that raises, or returns something
/// that is not a torque, ends the run: the error is kept in `failure`, the torque returned is
/// NaN (which the plant would refuse), and `simulate` raises the error once the loop stopped.
struct PyLaw {
    name: String,
    object: Py<PyAny>,
    step: Py<PyAny>,
    signal_names: Vec<String>,
    period_s: f64,
    k: u64,
    failure: Failure,
}

/// `(a, b)` of a 2-vector, as Python sees it.
fn pair(v: &Vec2) -> (f64, f64) {
    (v[0], v[1])
}

impl PyLaw {
    fn call(&self, py: Python<'_>, x: &JointState, r: &ReferenceSample) -> PyResult<ControlOutput> {
        let t = self.k as f64 * self.period_s;
        let args = (t, pair(&x.q), pair(&x.qdot), pair(&r.q), pair(&r.qdot), pair(&r.qddot));
        let out = self.step.bind(py).call1(args)?;
        let (tau, signals): ((f64, f64), Vec<f64>) = if let Ok(tau) = out.extract::<(f64, f64)>() {
            (tau, Vec::new())
        } else if let Ok(both) = out.extract::<((f64, f64), Vec<f64>)>() {
            both
        } else {
            return Err(PyTypeError::new_err(format!(
                "{}.step returned {}: give the torque as two numbers (tau1, tau2), or \
                 ((tau1, tau2), [signal, ...]) with one value per name of signal_names",
                self.name,
                out.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string())
            )));
        };
        if signals.len() != self.signal_names.len() {
            return Err(PyValueError::new_err(format!(
                "{}.step returned {} signals, signal_names has {} names",
                self.name,
                signals.len(),
                self.signal_names.len()
            )));
        }
        let e = x.q - r.q;
        let edot = x.qdot - r.qdot;
        // A Python law has no sliding variable of ours: `s` records e (as examples/pd-gravity).
        Ok(ControlOutput::new(Vec2::new(tau.0, tau.1), e, edot, e, 0.0).with_signals(&signals))
    }
}

impl Controller for PyLaw {
    fn name(&self) -> &str {
        &self.name
    }

    fn step(&mut self, x: &JointState, r: &ReferenceSample, _dt_s: f64) -> ControlOutput {
        let result = Python::attach(|py| self.call(py, x, r));
        self.k += 1;
        result.unwrap_or_else(|err| {
            let mut slot = self.failure.lock().unwrap_or_else(PoisonError::into_inner);
            slot.get_or_insert(err);
            let nan = Vec2::repeat(f64::NAN);
            ControlOutput::new(nan, x.q - r.q, x.qdot - r.qdot, nan, f64::NAN)
        })
    }

    fn reset(&mut self) {
        self.k = 0;
        let result = Python::attach(|py| {
            let object = self.object.bind(py);
            if object.hasattr("reset")? {
                object.call_method0("reset")?;
            }
            Ok::<_, PyErr>(())
        });
        if let Err(err) = result {
            self.failure.lock().unwrap_or_else(PoisonError::into_inner).get_or_insert(err);
        }
    }

    fn signal_names(&self) -> Vec<String> {
        self.signal_names.clone()
    }
}

/// The law named by `law` (a registered name) or wrapping it (a Python object with `step`),
/// and whether it is a Python law.
fn resolve_law(
    law: &Bound<'_, PyAny>,
    registry: &mut Registry,
    failure: &Failure,
    copies: bool,
) -> PyResult<(Law, bool)> {
    if let Ok(name) = law.extract::<String>() {
        let law = registry.get(&name).map_err(|e| PyValueError::new_err(e.to_string()))?;
        return Ok((law, false));
    }
    if !law.hasattr("step")? {
        return Err(PyTypeError::new_err(
            "law: give a law's name (slidewire.laws() lists them) or an object with \
             step(t, q, qdot, q_d, qd_dot, qd_ddot) -> (tau1, tau2)",
        ));
    }
    let name = match law.getattr("name") {
        Ok(n) => n.extract::<String>()?,
        Err(_) => law.get_type().name()?.to_string().to_lowercase(),
    };
    if registry.get(&name).is_ok() {
        return Err(PyValueError::new_err(format!(
            "law: `{name}` is a built-in law's name; give your law another `name`"
        )));
    }
    let signal_names: Vec<String> = match law.getattr("signal_names") {
        Ok(n) => n.extract()?,
        Err(_) => Vec::new(),
    };
    if signal_names.len() > MAX_SIGNALS {
        return Err(PyValueError::new_err(format!(
            "{name}.signal_names has {} names: at most {MAX_SIGNALS}",
            signal_names.len()
        )));
    }
    // As the agent and the recording check them (`Run.signals` is keyed by name: a repeated
    // one lost a column without a word, and a recording refused them all).
    let distinct: std::collections::BTreeSet<&String> = signal_names.iter().collect();
    let bad: Vec<&String> = signal_names.iter().filter(|n| !agent::is_signal_name(n)).collect();
    if !bad.is_empty() || distinct.len() != signal_names.len() {
        return Err(PyValueError::new_err(format!(
            "{name}.signal_names {:?}: give at most {MAX_SIGNALS} distinct names of 1-32 letters, digits, `_` or `-`",
            if bad.is_empty() { signal_names.iter().collect() } else { bad }
        )));
    }
    let spec = PyLawSpec {
        name: name.clone(),
        object: law.clone().unbind(),
        signal_names,
        failure: failure.clone(),
        copies,
    };
    let law = Law::new(spec);
    registry.add(law.clone());
    Ok((law, true))
}

/// The run's columns, filled sample by sample.
#[derive(Default)]
struct Columns {
    names: Vec<(&'static str, usize)>,
    data: Vec<Vec<f64>>,
}

impl Columns {
    fn new(signals: usize, adaptive: bool, compensated: bool) -> Self {
        let mut names = vec![
            ("t", 1),
            ("q", 2),
            ("qdot", 2),
            ("q_d", 2),
            ("qd_dot", 2),
            ("qd_ddot", 2),
            ("e", 2),
            ("edot", 2),
            ("s", 2),
            ("eta", 1),
            ("u", 2),
            ("tau_cmd", 2),
            ("tau", 2),
            ("safe_torque", 1),
        ];
        if adaptive {
            names.push(("b_hat", 3));
        }
        if compensated {
            names.extend([("zeta", 2), ("tau_sa", 2), ("delta_u", 2)]);
        }
        if signals > 0 {
            names.push(("signals", signals));
        }
        let data = vec![Vec::new(); names.len()];
        Self { names, data }
    }

    fn push(&mut self, s: &LoopSample) {
        let c = &s.control;
        let v2 = |v: &Vec2| [v[0], v[1]];
        let mut row: Vec<&[f64]> = Vec::with_capacity(self.names.len());
        let t = [s.t_s];
        let (q, qdot) = (v2(&s.x.q), v2(&s.x.qdot));
        let (qd, qd_dot, qd_ddot) =
            (v2(&s.reference.q), v2(&s.reference.qdot), v2(&s.reference.qddot));
        let (e, edot, sv, eta) = (v2(&c.e), v2(&c.edot), v2(&c.s), [c.eta]);
        let (u, cmd, tau) = (v2(&c.tau_nm), v2(&s.tau_cmd_nm), v2(&s.tau_applied_nm));
        let safe = [if s.safe_torque { 1.0 } else { 0.0 }];
        let nan3 = [f64::NAN; 3];
        let b = c.b_hat.unwrap_or(nan3);
        let nan2 = Vec2::repeat(f64::NAN);
        let (z, sa, du) =
            (v2(&c.zeta.unwrap_or(nan2)), v2(&c.tau_sa_nm), v2(&c.delta_u_nm.unwrap_or(nan2)));
        row.extend([
            &t[..],
            &q,
            &qdot,
            &qd,
            &qd_dot,
            &qd_ddot,
            &e,
            &edot,
            &sv,
            &eta,
            &u,
            &cmd,
            &tau,
            &safe,
        ]);
        for (name, _) in &self.names[row.len()..] {
            row.push(match *name {
                "b_hat" => &b,
                "zeta" => &z,
                "tau_sa" => &sa,
                "delta_u" => &du,
                _ => c.signals.as_slice(),
            });
        }
        for (col, values) in self.data.iter_mut().zip(row) {
            col.extend_from_slice(values);
        }
    }
}

/// Runs one law offline on a scenario and returns `(columns, report_json, signal_names)`:
/// `columns` maps each signal to `(bytes of f64 little-endian, width)`. See the Python
/// `slidewire.simulate` for the arguments.
#[pyfunction]
#[pyo3(signature = (law, *, duration=None, saturation=None, delay_samples=0, scenario=None, params=None, json=None, rrd=None))]
#[allow(clippy::too_many_arguments)] // the CLI's options, one keyword each
fn simulate<'py>(
    py: Python<'py>,
    law: &Bound<'py, PyAny>,
    duration: Option<f64>,
    saturation: Option<f64>,
    delay_samples: usize,
    scenario: Option<PathBuf>,
    params: Option<PathBuf>,
    json: Option<PathBuf>,
    rrd: Option<PathBuf>,
) -> PyResult<Bound<'py, PyTuple>> {
    let failure: Failure = Arc::default();
    let mut registry = Registry::paper();
    let (law, python) = resolve_law(law, &mut registry, &failure, false)?;
    let input = |e: anyhow::Error| PyValueError::new_err(format!("{e:#}"));
    let scenario = load_scenario(scenario.as_deref(), duration).map_err(input)?;
    let params: ParamSet = load_params(params.as_deref(), &registry).map_err(input)?;
    // As `slidewire simulate`: `saturation` over the scenario's actuator.
    let spec = RunSpec::new(law, saturation.or(scenario.plant.torque_limit_nm))
        .on(PlantEntry::simulated_arm());
    let path = CommandPath::delay(delay_samples);
    let mut columns: Option<Columns> = None;
    // The samples, kept only for a recording.
    let mut trace: Vec<LoopSample> = Vec::new();
    let mut on_sample = |s: &LoopSample| {
        if rrd.is_some() {
            trace.push(*s);
        }
        let cols = columns.get_or_insert_with(|| {
            Columns::new(
                s.control.signals.as_slice().len(),
                s.control.b_hat.is_some(),
                s.control.zeta.is_some(),
            )
        });
        cols.push(s);
        let failed = failure.lock().unwrap_or_else(PoisonError::into_inner).is_some();
        if failed { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    };
    let report = if python {
        run_offline_with(&spec, &scenario, &params, &path, &mut on_sample)
    } else {
        // A Rust law runs without the interpreter: other Python threads go on meanwhile.
        py.detach(|| run_offline_with(&spec, &scenario, &params, &path, &mut on_sample))
    };
    if let Some(err) = failure.lock().unwrap_or_else(PoisonError::into_inner).take() {
        return Err(err);
    }
    let report =
        report.map_err(|e| PyRuntimeError::new_err(format!("{:#}", anyhow::Error::from(e))))?;
    // The report `slidewire simulate --json` writes.
    let document: Report = Report::new(
        ReportCommand::Simulate,
        &scenario,
        Some(params.effective_all(&registry)),
        vec![RunEntry::from(&report)],
    );
    let text = write_report(&document, json.as_deref())?;
    if let Some(path) = &rrd {
        let run = RunResult { report: report.clone(), trace };
        write_offline_rrd(path, std::slice::from_ref(&run), &scenario, &params, &registry)
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{e:#}")))?;
    }
    let dict = PyDict::new(py);
    if let Some(cols) = columns {
        for ((name, width), data) in cols.names.iter().zip(&cols.data) {
            let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
            dict.set_item(*name, (PyBytes::new(py, &bytes), *width))?;
        }
    }
    PyTuple::new(
        py,
        [
            dict.into_any(),
            text.into_pyobject(py)?.into_any(),
            report.signal_names.into_pyobject(py)?.into_any(),
        ],
    )
}

/// The report as JSON text, written to `path` too as the CLI writes it (pretty, one newline).
fn write_report(report: &Report, path: Option<&Path>) -> PyResult<String> {
    if let Some(path) = path {
        report.write_json(path).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err(format!("writing {}: {e}", path.display()))
        })?;
    }
    serde_json::to_string(report).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The robustness sweep of `slidewire sweep`, Python laws included (each cell steps its own
/// `copy.deepcopy` of a Python law). The lists take the CLI's syntax. Returns the report
/// `slidewire sweep --json` writes, as JSON text.
#[pyfunction]
#[pyo3(signature = (controllers=None, *, delays="0,1,2,5,10,20ms", jitters="0", losses="0", misses="0", seeds=slidewire_sweep::DEFAULT_SEEDS, jitter_at="1ms", margins=true, delay_trace=None, duration=None, scenario=None, params=None, json=None))]
#[allow(clippy::too_many_arguments)] // the CLI's options, one keyword each
fn sweep(
    py: Python<'_>,
    controllers: Option<Vec<Bound<'_, PyAny>>>,
    delays: &str,
    jitters: &str,
    losses: &str,
    misses: &str,
    seeds: u64,
    jitter_at: &str,
    margins: bool,
    delay_trace: Option<PathBuf>,
    duration: Option<f64>,
    scenario: Option<PathBuf>,
    params: Option<PathBuf>,
    json: Option<PathBuf>,
) -> PyResult<String> {
    let failure: Failure = Arc::default();
    let mut registry = Registry::paper();
    let laws = match controllers {
        None => registry.laws().to_vec(),
        Some(list) => list
            .iter()
            .map(|l| resolve_law(l, &mut registry, &failure, true).map(|(law, _)| law))
            .collect::<PyResult<Vec<_>>>()?,
    };
    let bad = |what: &str, e: String| PyValueError::new_err(format!("{what}: {e}"));
    if !(1..=1000).contains(&seeds) {
        return Err(bad("seeds", format!("{seeds} is not in 1..=1000")));
    }
    let losses = List::<Loss>::parse(losses).map_err(|e| bad("losses", e))?;
    let misses = List::<Misses>::parse(misses).map_err(|e| bad("misses", e))?;
    let opts = SweepOptions {
        controllers: laws,
        laws: registry.clone(),
        delays: SpanList::parse(delays).map_err(|e| bad("delays", e))?,
        jitters: SpanList::parse(jitters).map_err(|e| bad("jitters", e))?,
        losses: losses.0.into_iter().map(|l| l.0).collect(),
        misses: misses.0.into_iter().map(|m| m.0).collect(),
        seeds,
        jitter_at: parse_span(jitter_at).map_err(|e| bad("jitter_at", e))?,
        margins,
        delay_trace,
        duration_s: duration,
        scenario,
        params,
        ..SweepOptions::default()
    };
    // Rust laws run without the interpreter; a Python law's steps take it, cell by cell.
    let run = py.detach(|| run_sweep(&opts));
    if let Some(err) = failure.lock().unwrap_or_else(PoisonError::into_inner).take() {
        return Err(err);
    }
    let SweepRun { cells, report: sweep, scenario, params } =
        run.map_err(|e| PyValueError::new_err(format!("{e:#}")))?;
    let document: Report =
        Report::of_sweep(&cells, sweep, &scenario, params.effective_all(&registry));
    write_report(&document, json.as_deref())
}

/// `(name, summary)` of every built-in law, in registry order.
#[pyfunction]
fn laws() -> Vec<(String, String)> {
    Registry::paper().laws().iter().map(|l| (l.name().to_owned(), l.summary().to_owned())).collect()
}

/// The scenario a run of `simulate` with these arguments simulates, as JSON text (the
/// `scenario` block of a `--json` report, without `samples` and `parameters`).
#[pyfunction]
#[pyo3(signature = (*, duration=None, scenario=None))]
fn scenario(duration: Option<f64>, scenario: Option<PathBuf>) -> PyResult<String> {
    let scenario = load_scenario(scenario.as_deref(), duration)
        .map_err(|e| PyValueError::new_err(format!("{e:#}")))?;
    serde_json::to_string(&scenario).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The package's version (the workspace's).
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // What it was built from (python/source_hash.rs): the suite refuses a stale install.
    m.add("__source_hash__", env!("SLIDEWIRE_SOURCE_HASH"))?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(laws, m)?)?;
    m.add_function(wrap_pyfunction!(scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    agent::register(m)?;
    Ok(())
}
