//! Plausibility: what a well-formed message must also be before it reaches a core.
//!
//! Decoding ([`crate::wire`]) proves a message has the right shape; these checks prove it could
//! have come from a real run: finite fields within stated bounds, the robot of the body equal to
//! the robot of the key, and a time consistent with the sample number. A state that fails them
//! never reaches a control law (one finite but absurd `q̇ = 1e300` would otherwise turn every
//! later torque into NaN through the adaptive law's memory).
//!
//! The bounds are generous on purpose: they separate a physical 2-link arm (and a diverging
//! simulation of one) from garbage, not good control from bad.

/// Largest plausible `|q_i|`, rad: a thousand radians is 160 turns of a joint.
pub const MAX_ABS_Q_RAD: f64 = 1e3;
/// Largest plausible `|q̇_i|`, rad/s: ten thousand rad/s is 95 000 rpm.
pub const MAX_ABS_QDOT_RAD_S: f64 = 1e4;
/// Largest plausible `|q̈_i|`, rad/s², between two states of one run: a state whose velocity
/// changed, or whose position moved, further since the previous state than this acceleration
/// allows is refused as impossible motion ([`check_motion`]). The paper's arm changes its
/// velocity by at most 428 rad/s² (per 1 ms period) in the paper's scenario, every law, ideal
/// actuators and ±50 N·m alike (`tests/closed_loop.rs` measures it and asserts a tenth of this
/// bound); 10⁴ leaves a factor of 23 for other arms and refuses a forged 0.5 rad step up to 100
/// periods ahead (`0.5·n` rad against `10⁴·(n·1 ms)²/2`), beyond the controller's jump limit.
pub const MAX_ABS_QDDOT_RAD_S2: f64 = 1e4;
/// Largest plausible `|τ_i|`, N·m, of any torque on the wire (applied or commanded, saturated
/// actuator or ideal): the paper's controllers command about ±1 000 N·m in their first sample.
pub const MAX_ABS_TORQUE_NM: f64 = 1e6;

/// Shortest plausible control period, s (100 kHz).
pub const MIN_CONTROL_PERIOD_S: f64 = 1e-5;
/// Longest plausible control period, s.
pub const MAX_CONTROL_PERIOD_S: f64 = 1.0;
/// Most RK4 sub-steps per period a run description may ask for.
pub const MAX_SUBSTEPS: u32 = 10_000;

/// Most signals of its own a law may send per telemetry message.
pub const MAX_SIGNALS: usize = 8;
/// Longest signal name, bytes.
pub const MAX_SIGNAL_NAME: usize = 32;
/// Longest `ScenarioInfo::scenario_toml`, bytes: 16 MiB, room for a CSV reference of about two
/// minutes at 1 kHz (a row is about 110 bytes).
pub const MAX_SCENARIO_TOML: usize = 16 << 20;

/// Why a decoded message is not plausible.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Implausible {
    /// The body names another robot than the key (or than the agent serves).
    #[error("for robot `{found}`, expected `{expected}`")]
    WrongRobot {
        /// Robot id in the body.
        found: String,
        /// The robot of the key.
        expected: String,
    },
    /// A field is NaN or infinite.
    #[error("non-finite {field}")]
    NonFinite {
        /// Which field.
        field: &'static str,
    },
    /// A field is beyond its stated bound.
    #[error("{field} = {value:e} beyond the plausible ±{limit:e}")]
    OutOfRange {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The bound.
        limit: f64,
    },
    /// A field is outside its interval (a bound below as well as above).
    #[error("{field} = {value:e} outside the plausible [{min:e}, {max:e}]")]
    OutsideInterval {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The lowest plausible value.
        min: f64,
        /// The highest.
        max: f64,
    },
    /// A text longer than a message may carry.
    #[error("{field} is {len} bytes, more than the {max} a run description carries{hint}")]
    TooLong {
        /// Which field.
        field: &'static str,
        /// Its length, bytes.
        len: usize,
        /// The most it may have.
        max: usize,
        /// What to do about it.
        hint: &'static str,
    },
    /// A state moved further since the previous one than any plausible acceleration allows.
    #[error(
        "joint {joint}: {what} changed by {change:e} in {dt_s:e} s, {limit:e} at most at ±{MAX_ABS_QDDOT_RAD_S2:e} rad/s²"
    )]
    ImpossibleMotion {
        /// The joint (1 or 2).
        joint: usize,
        /// `q` or `q̇`.
        what: &'static str,
        /// Its change, rad or rad/s.
        change: f64,
        /// The time between the states, s.
        dt_s: f64,
        /// The largest change the bound allows.
        limit: f64,
    },
    /// A run description from another agent than the one it claims to be, or than was asked.
    #[error("a run description of the {found:?}, expected the {expected:?}'s")]
    WrongAgent {
        /// The agent in the body.
        found: crate::AgentKind,
        /// The agent whose key was queried.
        expected: crate::AgentKind,
    },
    /// A run description without the part its agent must send.
    #[error("a {agent:?} run description without its {missing}")]
    Missing {
        /// The agent.
        agent: crate::AgentKind,
        /// What is missing.
        missing: &'static str,
    },
    /// A run description of another protocol version than its envelope.
    #[error("run description says protocol v{found}, this agent speaks v{expected}")]
    Version {
        /// In the body.
        found: u8,
        /// Ours.
        expected: u8,
    },
    /// An id that must be set is 0 (ids are random and never 0: see [`crate::fresh_id`]).
    #[error("{field} is 0")]
    ZeroId {
        /// Which id.
        field: &'static str,
    },
    /// A signal name that cannot be an entity path chunk, or too many signals.
    #[error("signals: {0}")]
    BadSignal(String),
    /// The sample's time is not `k · T` (within half a period).
    #[error("t = {t_s} s is not sample {k} of a {period_s} s period")]
    TimeMismatch {
        /// Sample index.
        k: u64,
        /// Its time, s.
        t_s: f64,
        /// The control period, s.
        period_s: f64,
    },
}

fn bounded(field: &'static str, values: &[f64], limit: f64) -> Result<(), Implausible> {
    for &value in values {
        if !value.is_finite() {
            return Err(Implausible::NonFinite { field });
        }
        if value.abs() > limit {
            return Err(Implausible::OutOfRange { field, value, limit });
        }
    }
    Ok(())
}

/// Checks a state for `robot` sampled every `period_s` seconds.
pub fn check_state(s: &crate::StateSample, robot: &str, period_s: f64) -> Result<(), Implausible> {
    if s.robot != robot {
        return Err(Implausible::WrongRobot { found: s.robot.clone(), expected: robot.into() });
    }
    if s.run_id == 0 {
        return Err(Implausible::ZeroId { field: "run_id" });
    }
    bounded("q_rad", &s.q_rad, MAX_ABS_Q_RAD)?;
    bounded("qdot_rad_s", &s.qdot_rad_s, MAX_ABS_QDOT_RAD_S)?;
    bounded("tau_applied_prev_nm", &s.tau_applied_prev_nm, MAX_ABS_TORQUE_NM)?;
    let expected = s.k as f64 * period_s;
    if !(s.t_s.is_finite() && (s.t_s - expected).abs() <= 0.5 * period_s) {
        return Err(Implausible::TimeMismatch { k: s.k, t_s: s.t_s, period_s });
    }
    Ok(())
}

/// Checks a run description answered on the key of `agent` of `robot`: it must be that agent's,
/// of our protocol version, and (for the plant) describe a scenario the agents can run: a
/// control period in [[`MIN_CONTROL_PERIOD_S`], [`MAX_CONTROL_PERIOD_S`]], 1 to
/// [`MAX_SUBSTEPS`] sub-steps, a finite positive actuator limit if any, finite initial state.
pub fn check_run_info(
    info: &crate::RunInfo,
    robot: &str,
    agent: crate::AgentKind,
) -> Result<(), Implausible> {
    if info.robot != robot {
        return Err(Implausible::WrongRobot { found: info.robot.clone(), expected: robot.into() });
    }
    if info.agent != agent {
        return Err(Implausible::WrongAgent { found: info.agent, expected: agent });
    }
    if info.protocol_version != crate::PROTOCOL_VERSION {
        return Err(Implausible::Version {
            found: info.protocol_version,
            expected: crate::PROTOCOL_VERSION,
        });
    }
    if info.instance_id == 0 {
        return Err(Implausible::ZeroId { field: "instance_id" });
    }
    if agent == crate::AgentKind::Plant && info.run_id == 0 {
        return Err(Implausible::ZeroId { field: "run_id" });
    }
    match (agent, &info.scenario) {
        (crate::AgentKind::Plant, None) => Err(Implausible::Missing { agent, missing: "scenario" }),
        (crate::AgentKind::Plant, Some(s)) => check_scenario(s),
        _ => Ok(()),
    }
}

/// Checks the scenario of a plant's run description (the bounds of [`check_run_info`]): what a
/// scenario must be to be run by the agents, offline or not.
pub fn check_scenario(s: &crate::ScenarioInfo) -> Result<(), Implausible> {
    let period = s.control_period_s;
    if !(MIN_CONTROL_PERIOD_S..=MAX_CONTROL_PERIOD_S).contains(&period) {
        return Err(Implausible::OutsideInterval {
            field: "control_period_s",
            value: period,
            min: MIN_CONTROL_PERIOD_S,
            max: MAX_CONTROL_PERIOD_S,
        });
    }
    if !(1..=MAX_SUBSTEPS).contains(&s.substeps) {
        return Err(Implausible::OutsideInterval {
            field: "substeps",
            value: f64::from(s.substeps),
            min: 1.0,
            max: f64::from(MAX_SUBSTEPS),
        });
    }
    if let Some(limit) = s.torque_limit_nm {
        bounded("torque_limit_nm", &[limit], MAX_ABS_TORQUE_NM)?;
        if limit <= 0.0 {
            return Err(Implausible::OutsideInterval {
                field: "torque_limit_nm",
                value: limit,
                min: f64::MIN_POSITIVE,
                max: MAX_ABS_TORQUE_NM,
            });
        }
    }
    bounded("q0_rad", &s.q0_rad, MAX_ABS_Q_RAD)?;
    bounded("qdot0_rad_s", &s.qdot0_rad_s, MAX_ABS_QDOT_RAD_S)?;
    if s.scenario_toml.len() > MAX_SCENARIO_TOML {
        return Err(Implausible::TooLong {
            field: "scenario_toml",
            len: s.scenario_toml.len(),
            max: MAX_SCENARIO_TOML,
            hint: " (the scenario file as the controller reads it, a CSV reference included: shorten it)",
        });
    }
    bounded("duration_s", &[s.duration_s], 1e9)
}

/// Checks a run's end for `robot`, whose run has `run_samples` samples (`None`: not described):
/// the robot of the key, a run id, at most the run's samples run (and below
/// [`MAX_INDEX`](crate::sequence::MAX_INDEX)), and at most one state more than the periods run
/// (the state of the period a stop interrupted).
pub fn check_run_end(
    end: &crate::RunEnd,
    robot: &str,
    run_samples: Option<u64>,
) -> Result<(), Implausible> {
    if end.robot != robot {
        return Err(Implausible::WrongRobot { found: end.robot.clone(), expected: robot.into() });
    }
    if end.run_id == 0 {
        return Err(Implausible::ZeroId { field: "run_id" });
    }
    let most = run_samples.unwrap_or(crate::sequence::MAX_INDEX).min(crate::sequence::MAX_INDEX);
    let interval = |field, value: u64, max: u64| Implausible::OutsideInterval {
        field,
        value: value as f64,
        min: 0.0,
        max: max as f64,
    };
    if end.samples > most {
        return Err(interval("samples", end.samples, most));
    }
    let states_most = most.min(end.samples + 1);
    if end.states > states_most {
        return Err(interval("states", end.states, states_most));
    }
    Ok(())
}

/// Checks a law's own signals (they become entity paths of the recording): at most
/// [`MAX_SIGNALS`], each name 1 to [`MAX_SIGNAL_NAME`] bytes of `[A-Za-z0-9_-]`, names
/// distinct, values finite.
pub fn check_signals(signals: &[crate::Signal]) -> Result<(), Implausible> {
    if signals.len() > MAX_SIGNALS {
        return Err(Implausible::BadSignal(format!(
            "{} signals, at most {MAX_SIGNALS}",
            signals.len()
        )));
    }
    for (i, s) in signals.iter().enumerate() {
        if !is_signal_name(&s.name) {
            return Err(Implausible::BadSignal(format!(
                "name {:?}: give 1 to {MAX_SIGNAL_NAME} characters of A-Z a-z 0-9 _ -",
                s.name.chars().take(40).collect::<String>()
            )));
        }
        if signals[..i].iter().any(|o| o.name == s.name) {
            return Err(Implausible::BadSignal(format!("name {:?} given twice", s.name)));
        }
        if !s.value.is_finite() {
            return Err(Implausible::NonFinite { field: "signals" });
        }
    }
    Ok(())
}

/// A signal name: 1 to [`MAX_SIGNAL_NAME`] bytes of `[A-Za-z0-9_-]`.
pub fn is_signal_name(name: &str) -> bool {
    (1..=MAX_SIGNAL_NAME).contains(&name.len())
        && name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

/// Checks a command's torque (when it has one).
pub fn check_torque(torque_nm: Option<[f64; 2]>) -> Result<(), Implausible> {
    match torque_nm {
        Some(t) => bounded("torque_nm", &t, MAX_ABS_TORQUE_NM),
        None => Ok(()),
    }
}

/// Whether a state `(q, q̇)` can follow `(q_prev, q̇_prev)` of the same arm `dt_s` later, with
/// `|q̈| ≤` [`MAX_ABS_QDDOT_RAD_S2`]: each velocity moves at most `a·dt`, and each position at
/// most `max(|q̇_prev|, |q̇|)·dt + a·dt²/2` (the velocity on the way is at most that far above
/// the larger end's). A bound on physics, not on control: a diverging run passes it as long as
/// it diverges at finite acceleration.
pub fn check_motion(
    prev: ([f64; 2], [f64; 2]),
    next: ([f64; 2], [f64; 2]),
    dt_s: f64,
) -> Result<(), Implausible> {
    let a = MAX_ABS_QDDOT_RAD_S2;
    for i in 0..2 {
        let (q0, v0, q1, v1) = (prev.0[i], prev.1[i], next.0[i], next.1[i]);
        // A relative tolerance for the rounding of the states themselves.
        let dv_limit = a * dt_s + 1e-9 * v0.abs().max(v1.abs());
        if (v1 - v0).abs() > dv_limit {
            return Err(Implausible::ImpossibleMotion {
                joint: i + 1,
                what: "q̇",
                change: v1 - v0,
                dt_s,
                limit: dv_limit,
            });
        }
        let dq_limit =
            v0.abs().max(v1.abs()) * dt_s + 0.5 * a * dt_s * dt_s + 1e-9 * q0.abs().max(q1.abs());
        if (q1 - q0).abs() > dq_limit {
            return Err(Implausible::ImpossibleMotion {
                joint: i + 1,
                what: "q",
                change: q1 - q0,
                dt_s,
                limit: dq_limit,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::StateSample;

    #[test]
    fn a_run_end_claims_no_more_than_its_run_and_one_state_past_its_periods() {
        let end = |states, samples| crate::RunEnd {
            robot: "arm1".into(),
            run_id: 7,
            states,
            samples,
            reason: crate::EndReason::Interrupted,
        };
        assert_eq!(check_run_end(&end(3_001, 3_000), "arm1", Some(10_000)), Ok(()));
        assert_eq!(check_run_end(&end(10_000, 10_000), "arm1", Some(10_000)), Ok(()));
        // A delay line holds states back: fewer states than periods is a real run's.
        assert_eq!(check_run_end(&end(2_980, 3_000), "arm1", None), Ok(()));
        assert!(matches!(
            check_run_end(&end(10_001, 10_001), "arm1", Some(10_000)),
            Err(Implausible::OutsideInterval { field: "samples", .. })
        ));
        assert!(matches!(
            check_run_end(&end(3_002, 3_000), "arm1", Some(10_000)),
            Err(Implausible::OutsideInterval { field: "states", .. })
        ));
        assert!(matches!(
            check_run_end(&end(0, u64::MAX), "arm1", None),
            Err(Implausible::OutsideInterval { field: "samples", .. })
        ));
        assert!(matches!(
            check_run_end(&end(1, 1), "arm2", None),
            Err(Implausible::WrongRobot { .. })
        ));
        let zero = crate::RunEnd { run_id: 0, ..end(1, 1) };
        assert_eq!(
            check_run_end(&zero, "arm1", None),
            Err(Implausible::ZeroId { field: "run_id" })
        );
    }

    fn state(k: u64) -> StateSample {
        StateSample {
            robot: "arm1".into(),
            run_id: 9,
            k,
            t_s: k as f64 * 1e-3,
            q_rad: [1.0, 1.5],
            qdot_rad_s: [0.0, -2.0],
            tau_applied_prev_nm: [50.0, -50.0],
            bound_controller: 0,
            send_time_ns: 1,
        }
    }

    #[test]
    fn a_real_state_passes() {
        for k in [0, 1, 999, 10_000, 86_400_000] {
            assert_eq!(check_state(&state(k), "arm1", 1e-3), Ok(()), "k = {k}");
        }
    }

    #[test]
    fn absurd_but_finite_states_are_refused() {
        let p = 1e-3;
        let refuse = |s: StateSample| check_state(&s, "arm1", p).unwrap_err();
        let e = refuse(StateSample { qdot_rad_s: [1e300, 0.0], ..state(5) });
        assert!(matches!(e, Implausible::OutOfRange { field: "qdot_rad_s", .. }), "{e}");
        let e = refuse(StateSample { q_rad: [0.0, -2e3], ..state(5) });
        assert!(matches!(e, Implausible::OutOfRange { field: "q_rad", .. }), "{e}");
        let e = refuse(StateSample { q_rad: [f64::NAN, 0.0], ..state(5) });
        assert_eq!(e, Implausible::NonFinite { field: "q_rad" });
        let e = refuse(StateSample { tau_applied_prev_nm: [0.0, f64::INFINITY], ..state(5) });
        assert_eq!(e, Implausible::NonFinite { field: "tau_applied_prev_nm" });
        let e = refuse(StateSample { t_s: 7.0, ..state(5) });
        assert!(matches!(e, Implausible::TimeMismatch { k: 5, .. }), "{e}");
        let e = refuse(StateSample { t_s: f64::NAN, ..state(5) });
        assert!(matches!(e, Implausible::TimeMismatch { .. }), "{e}");
        let e = refuse(StateSample { run_id: 0, ..state(5) });
        assert_eq!(e, Implausible::ZeroId { field: "run_id" });
        let e = refuse(StateSample { robot: "arm2".into(), ..state(5) });
        assert!(matches!(e, Implausible::WrongRobot { .. }), "{e}");
        // Half a period off is still sample k; more is not.
        assert!(check_state(&StateSample { t_s: 5.4e-3, ..state(5) }, "arm1", p).is_ok());
        assert!(check_state(&StateSample { t_s: 5.6e-3, ..state(5) }, "arm1", p).is_err());
    }

    fn plant_info() -> crate::RunInfo {
        crate::RunInfo {
            protocol_version: crate::PROTOCOL_VERSION,
            robot: "arm1".into(),
            agent: crate::AgentKind::Plant,
            run_id: 9,
            instance_id: 9,
            scenario: Some(crate::ScenarioInfo {
                duration_s: 10.0,
                control_period_s: 1e-3,
                substeps: 10,
                torque_limit_nm: Some(50.0),
                q0_rad: [1.0, 1.5],
                qdot0_rad_s: [0.0, 0.0],
                mode: crate::LoopMode::Lockstep,
                details_json: "{}".into(),
                scenario_toml: String::new(),
            }),
            controller: None,
            parameters_toml: String::new(),
            started_time_ns: 1,
            software_version: "0.1.0".into(),
        }
    }

    #[test]
    fn run_descriptions_must_be_runnable_and_from_whom_they_claim() {
        use crate::AgentKind::{Controller, Plant};
        assert_eq!(check_run_info(&plant_info(), "arm1", Plant), Ok(()));
        assert!(check_run_info(&plant_info(), "arm2", Plant).is_err());
        assert!(matches!(
            check_run_info(&plant_info(), "arm1", Controller),
            Err(Implausible::WrongAgent { .. })
        ));
        let with = |f: &dyn Fn(&mut crate::ScenarioInfo)| {
            let mut info = plant_info();
            if let Some(s) = info.scenario.as_mut() {
                f(s);
            }
            check_run_info(&info, "arm1", Plant)
        };
        // Each of these once reached `Duration::from_secs_f64` or the law's constructor.
        for bad_period in [0.0, -1e-3, f64::NAN, f64::INFINITY, 1e300, 1e-9] {
            assert!(with(&|s| s.control_period_s = bad_period).is_err(), "{bad_period}");
        }
        assert!(with(&|s| s.substeps = 0).is_err());
        assert!(with(&|s| s.substeps = u32::MAX).is_err());
        assert!(with(&|s| s.torque_limit_nm = Some(f64::NAN)).is_err());
        assert!(with(&|s| s.torque_limit_nm = Some(-50.0)).is_err());
        assert!(with(&|s| s.q0_rad = [1e300, 0.0]).is_err());
        assert_eq!(with(&|s| s.torque_limit_nm = None), Ok(()));
        // A bound below is told as such, not as "beyond ±max".
        let short = with(&|s| s.control_period_s = 5e-6).unwrap_err().to_string();
        assert_eq!(short, "control_period_s = 5e-6 outside the plausible [1e-5, 1e0]");
        let long = with(&|s| s.scenario_toml = "#".repeat(MAX_SCENARIO_TOML + 1));
        assert!(long.unwrap_err().to_string().starts_with("scenario_toml is 16777217 bytes"));
        let mut no_run = plant_info();
        no_run.run_id = 0;
        assert_eq!(
            check_run_info(&no_run, "arm1", Plant),
            Err(Implausible::ZeroId { field: "run_id" })
        );
        let mut no_id = plant_info();
        no_id.instance_id = 0;
        assert!(check_run_info(&no_id, "arm1", Plant).is_err());
        let mut no_scenario = plant_info();
        no_scenario.scenario = None;
        assert!(check_run_info(&no_scenario, "arm1", Plant).is_err());
        let mut other_version = plant_info();
        other_version.protocol_version += 1;
        assert!(check_run_info(&other_version, "arm1", Plant).is_err());
    }

    #[test]
    fn torques_are_bounded_even_for_an_ideal_actuator() {
        assert_eq!(check_torque(None), Ok(()));
        assert_eq!(check_torque(Some([1000.0, -1000.0])), Ok(()));
        assert!(check_torque(Some([2e6, 0.0])).is_err());
        assert!(check_torque(Some([0.0, f64::NAN])).is_err());
    }

    #[test]
    fn a_laws_signals_must_be_entity_path_chunks() {
        let sig = |name: &str, value: f64| crate::Signal { name: name.into(), value };
        assert_eq!(check_signals(&[sig("gravity_1", 1.0), sig("kp-eff", -2.0)]), Ok(()));
        assert_eq!(check_signals(&[]), Ok(()));
        for bad in ["", "a/b", "..", "é", &"x".repeat(MAX_SIGNAL_NAME + 1)] {
            assert!(check_signals(&[sig(bad, 0.0)]).is_err(), "{bad:?}");
        }
        assert!(check_signals(&[sig("a", 0.0), sig("a", 1.0)]).is_err(), "twice");
        assert!(check_signals(&[sig("a", f64::NAN)]).is_err());
        let many: Vec<_> = (0..=MAX_SIGNALS).map(|i| sig(&format!("s{i}"), 0.0)).collect();
        assert!(check_signals(&many).is_err());
        assert!(check_signals(&many[..MAX_SIGNALS]).is_ok());
    }

    #[test]
    fn motion_within_the_acceleration_bound_passes_and_a_forged_step_does_not() {
        // Constant velocity, and the bound's own extremes, pass.
        assert!(
            check_motion(([1.0, 1.5], [-0.4, 0.1]), ([0.9996, 1.5001], [-0.4, 0.1]), 1e-3).is_ok()
        );
        let dv = MAX_ABS_QDDOT_RAD_S2 * 1e-3;
        assert!(check_motion(([0.0, 0.0], [0.0, 0.0]), ([0.0, 0.0], [dv, 0.0]), 1e-3).is_ok());
        // A forged position step of 0.5 rad in one period; a velocity jump to cover it.
        let e =
            check_motion(([1.0, 1.5], [-0.4, 0.1]), ([1.5, 1.5], [-0.4, 0.1]), 1e-3).unwrap_err();
        assert!(matches!(e, Implausible::ImpossibleMotion { joint: 1, what: "q", .. }), "{e}");
        let e =
            check_motion(([1.0, 1.5], [-0.4, 0.1]), ([1.5, 1.5], [500.0, 0.1]), 1e-3).unwrap_err();
        assert!(matches!(e, Implausible::ImpossibleMotion { joint: 1, what: "q̇", .. }), "{e}");
        // The same steps over a second are plausible.
        assert!(check_motion(([1.0, 1.5], [-0.4, 0.1]), ([1.5, 1.5], [-0.4, 0.1]), 1.0).is_ok());
    }
}
