//! What the Python controller agent (`slidewire.controller`) takes from the cores, so that it
//! checks and computes exactly what the Rust agent does: the run a plant describes (its
//! scenario and reference, [`RunPlan`]), the plausibility of a state and of its motion
//! ([`check_state`], [`check_motion`]), the loss counting of a numbered stream ([`Sequence`])
//! the robot's key file ([`load_auth_key`]) and the key expressions ([`keys`]).
//!
//! The agent's I/O (eclipse-zenoh), codec (`slidewire.wire`) and roles are Python; nothing
//! here touches the network.

use std::path::PathBuf;

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use slidewire_controller::{DescribedPlant, Reference, Scenario};
use slidewire_protocol::keys::Keys;
use slidewire_protocol::plausible::{check_run_info, check_state as state_check};
use slidewire_protocol::sequence::{Arrival, Sequence as Stream};
use slidewire_protocol::{AgentKind, AuthKey, LoopMode, RunInfo, StateSample, decode};

create_exception!(
    slidewire._core,
    UnservableScenario,
    PyValueError,
    "An authentic, plausible plant run description whose scenario cannot be run (the Rust \
     controller exits on it too): not a scenario, or contradicting the description's fields."
);

/// A run a plant described (`…/info/plant`), checked as the Rust controller checks it: what a
/// controller needs to serve it.
#[pyclass(module = "slidewire._core", frozen)]
pub(crate) struct RunPlan {
    reference: Reference,
    #[pyo3(get)]
    run_id: u64,
    /// The run's samples (`round(duration_s / control_period_s)`): no state has a `k` beyond.
    #[pyo3(get)]
    samples: u64,
    #[pyo3(get)]
    period_s: f64,
    /// `"lockstep"` or `"realtime"`.
    #[pyo3(get)]
    mode: &'static str,
    #[pyo3(get)]
    torque_limit_nm: Option<f64>,
    /// The scenario as TOML (`slidewire scenario`'s form).
    #[pyo3(get)]
    scenario_toml: String,
}

impl RunPlan {
    /// [`RunPlan::new`]'s work, without Python.
    fn build(payload: &[u8], robot: &str) -> PyResult<Self> {
        let refuse = |why: String| PyValueError::new_err(why);
        let info: RunInfo = decode(payload).map_err(|e| refuse(format!("run description: {e}")))?;
        check_run_info(&info, robot, AgentKind::Plant)
            .map_err(|e| refuse(format!("implausible plant run description: {e}")))?;
        let Some(s) = info.scenario else {
            return Err(refuse("the plant's run description has no scenario".into()));
        };
        let plant = DescribedPlant {
            control_period_s: s.control_period_s,
            substeps: s.substeps,
            torque_limit_nm: s.torque_limit_nm,
            q0_rad: s.q0_rad,
            qdot0_rad_s: s.qdot0_rad_s,
        };
        let scenario = Scenario::described(&s.scenario_toml, &plant).map_err(|e| {
            UnservableScenario::new_err(format!("the plant's scenario cannot be served: {e}"))
        })?;
        Ok(Self {
            run_id: info.run_id,
            samples: s.samples(),
            period_s: s.control_period_s,
            mode: match s.mode {
                LoopMode::Lockstep => "lockstep",
                LoopMode::RealTime => "realtime",
            },
            torque_limit_nm: s.torque_limit_nm,
            scenario_toml: scenario.to_toml_string(),
            reference: scenario.reference,
        })
    }
}

#[pymethods]
impl RunPlan {
    /// The run of `payload`, an encoded `RunInfo` the plant of `robot` answered (authenticated
    /// by the caller where the robot has a key). Raises `ValueError` with the reason when it is
    /// not a plausible plant run description, [`UnservableScenario`] (a `ValueError`) when its
    /// scenario cannot be run.
    ///
    /// Decoding, checking and parsing (up to 16 MiB of scenario) run without the GIL, so the
    /// agent's other threads (its state callback) go on answering meanwhile.
    #[new]
    fn new(py: Python<'_>, payload: &[u8], robot: &str) -> PyResult<Self> {
        py.detach(|| Self::build(payload, robot))
    }

    /// The reference at `t_s`: `(q_d, qd_dot, qd_ddot)`, pairs of floats (what the offline
    /// loop and the Rust agent give a law at the state stamped `t_s`).
    #[allow(clippy::type_complexity)] // three pairs, as the law's `step` takes them
    fn reference(&self, t_s: f64) -> ((f64, f64), (f64, f64), (f64, f64)) {
        let r = self.reference.sample(t_s);
        ((r.q[0], r.q[1]), (r.qdot[0], r.qdot[1]), (r.qddot[0], r.qddot[1]))
    }
}

/// Why a state of `robot`'s run `run_id` sampled every `period_s` is implausible
/// (`protocol::plausible::check_state`: non-finite or out-of-bound fields, `run_id` 0, `t_s`
/// off its `k`), or `None`.
#[pyfunction]
#[pyo3(signature = (robot, period_s, *, run_id, k, t_s, q, qdot, tau_prev))]
#[allow(clippy::too_many_arguments)] // a state's fields, by name
pub(crate) fn check_state(
    robot: &str,
    period_s: f64,
    run_id: u64,
    k: u64,
    t_s: f64,
    q: [f64; 2],
    qdot: [f64; 2],
    tau_prev: [f64; 2],
) -> Option<String> {
    let s = StateSample {
        robot: robot.to_owned(),
        run_id,
        k,
        t_s,
        q_rad: q,
        qdot_rad_s: qdot,
        tau_applied_prev_nm: tau_prev,
        bound_controller: 0,
        send_time_ns: 0,
    };
    state_check(&s, robot, period_s).err().map(|e| e.to_string())
}

/// Why the arm cannot have moved from `(prev_q, prev_qdot)` to `(q, qdot)` in `dt_s`
/// (`protocol::plausible::check_motion`: `|q̈| ≤ 1e4 rad/s²`), or `None`.
#[pyfunction]
pub(crate) fn check_motion(
    prev_q: [f64; 2],
    prev_qdot: [f64; 2],
    q: [f64; 2],
    qdot: [f64; 2],
    dt_s: f64,
) -> Option<String> {
    slidewire_protocol::plausible::check_motion((prev_q, prev_qdot), (q, qdot), dt_s)
        .err()
        .map(|e| e.to_string())
}

/// A receiver's count of one numbered stream (`protocol::sequence::Sequence`, PROTOCOL.md
/// "Counters"), expected from the first index received.
#[pyclass(module = "slidewire._core")]
pub(crate) struct Sequence(Stream);

#[pymethods]
impl Sequence {
    #[new]
    fn new() -> Self {
        Self(Stream::from_first())
    }

    /// Counts an arrival of `k`: `"in_order"`, `"late"`, `"duplicate"`, `"expired"`, or
    /// `"beyond"` (above 2^62, which no run reaches: a forgery, not counted).
    fn see(&mut self, k: u64) -> &'static str {
        match self.0.see(k) {
            Arrival::InOrder => "in_order",
            Arrival::Late => "late",
            Arrival::Duplicate => "duplicate",
            Arrival::Expired => "expired",
            Arrival::Beyond => "beyond",
        }
    }

    /// Ends the stream (every expected index not received is lost); returns `lost`.
    fn close(&mut self) -> u64 {
        self.0.close(None).lost
    }

    /// Expected indices never received, decided so far.
    #[getter]
    fn lost(&self) -> u64 {
        self.0.counts().lost
    }
}

/// The 32 bytes of a robot's key file (`--auth-key`), read with the Rust agents' checks: a file
/// only its owner may read, 64 hexadecimal digits. Raises `ValueError` saying what to fix.
#[pyfunction]
pub(crate) fn load_auth_key(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyBytes>> {
    let key = AuthKey::load(&path).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(PyBytes::new(py, key.bytes()))
}

/// The key expressions of `robot` under `prefix` (PROTOCOL.md, "Key expressions"), checked as
/// the Rust agents check them: `state`, `cmd`, `controller_telemetry`, `plant_telemetry`,
/// `info_plant`, `info_controller`, `alive_plant`, `alive_controllers` (every controller's
/// token) and `alive_controller` (this controller's, for `controller_id`). Raises `ValueError`
/// for an invalid prefix or robot id.
#[pyfunction]
pub(crate) fn keys(
    prefix: &str,
    robot: &str,
    controller_id: u64,
) -> PyResult<Vec<(&'static str, String)>> {
    let k = Keys::new(prefix, robot).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(vec![
        ("state", k.state()),
        ("cmd", k.command()),
        ("controller_telemetry", k.controller_telemetry()),
        ("plant_telemetry", k.plant_telemetry()),
        ("info_plant", k.info(AgentKind::Plant)),
        ("info_controller", k.info(AgentKind::Controller)),
        ("alive_plant", k.alive_plant()),
        ("alive_controllers", k.alive_controllers()),
        ("alive_controller", k.alive_controller(controller_id)),
    ])
}

/// Whether `name` may name a law's signal (1 to 32 bytes of `[A-Za-z0-9_-]`: it becomes an
/// entity path of the recording; `protocol::plausible::is_signal_name`).
#[pyfunction]
pub(crate) fn is_signal_name(name: &str) -> bool {
    slidewire_protocol::plausible::is_signal_name(name)
}

/// The `controller_id` of a controller's liveliness key (`…/alive/controller/<16 hex>`), or
/// `None` when `key` is not one.
#[pyfunction]
pub(crate) fn controller_id_of(key: &str) -> Option<u64> {
    slidewire_protocol::keys::controller_id_of(key)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(keys, m)?)?;
    m.add_function(wrap_pyfunction!(controller_id_of, m)?)?;
    m.add_class::<RunPlan>()?;
    m.add_class::<Sequence>()?;
    m.add("UnservableScenario", m.py().get_type::<UnservableScenario>())?;
    m.add_function(wrap_pyfunction!(is_signal_name, m)?)?;
    m.add_function(wrap_pyfunction!(check_state, m)?)?;
    m.add_function(wrap_pyfunction!(check_motion, m)?)?;
    m.add_function(wrap_pyfunction!(load_auth_key, m)?)?;
    Ok(())
}
