//! A scenario: what one run simulates and what the controller is told about it: the true arm
//! and its integration, the actuator, the disturbance, the initial state, the nominal model the
//! laws may use, the reference, the run length and the safe torque. [`Scenario::paper`] is
//! Section 4 as the interpretation doc fixes it.
//!
//! A scenario is a TOML file (`slidewire scenario` prints the paper's; `--scenario FILE` runs
//! one). Every field is checked by name ([`Scenario::validate`]). The plant agent sends the
//! whole file in its run description (`ScenarioInfo::scenario_toml`), and a controller on
//! another host builds its law and its reference from that text ([`Scenario::from_toml_str`]),
//! so both ends run the same scenario.
//!
//! ```toml
//! duration_s = 10.0
//! control_period_s = 0.001
//! substeps = 10
//! safe_torque = "zero"              # or "gravity_hold" (needs [nominal])
//! settling_tolerance_rad = 0.001
//! # actuator_limit_nm = 50.0        # absent: an ideal actuator
//!
//! [initial]
//! q_rad = [1.0, 1.5]
//! qdot_rad_s = [0.0, 0.0]
//!
//! [arm]                             # the simulated arm (eq. 83)
//! l1_m = 1.0                        # …, m1_kg, m2_kg, i1_kg_m2, i2_kg_m2, g_m_s2
//!
//! [nominal]                         # what the laws know (M0, C0, G0); absent: nothing
//! l1_m = 1.0                        # …
//!
//! [disturbance]
//! kind = "eq84"                     # with its six coefficients, or kind = "none"
//!
//! [reference]
//! kind = "eq85"                     # or "step", "sines", "csv" (see crate::reference)
//! ```

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};
use slidewire_plant::{ArmParams, Disturbance, PlantConfig, SafeTorque};

use crate::reference::{CsvReference, Reference, Sines, Step};
use crate::registry::LawSetup;

/// Duration of the paper's simulations, s.
pub const PAPER_DURATION_S: f64 = 10.0;
/// The longest run a scenario may ask for, s: a day. (Longer runs are a typo until the
/// per-sample records are streamed to disk instead of kept.)
pub const MAX_DURATION_S: f64 = 86_400.0;
/// Tolerance of the settling-time metric of the paper's comparison, rad: `|e| ≤ 1e-3`.
pub const PAPER_SETTLING_TOLERANCE_RAD: f64 = 1e-3;

/// What one run simulates (independent of the controller).
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The simulated arm, its integration, actuator, disturbance and initial state.
    pub plant: PlantConfig,
    /// The nominal model given to the laws (`M0`, `C0`, `G0`); `None`: the laws get none, and
    /// a law that needs one refuses the scenario. Default: Section 4's.
    pub nominal: Option<ArmParams>,
    /// Desired trajectory. Default: eq. (85).
    pub reference: Reference,
    /// Run length, s. The run has `round(duration / T)` samples.
    pub duration_s: f64,
    /// What the actuator applies when it has no command (before the first command of a
    /// delayed loop, on a watchdog trip). Default: zero.
    pub safe_torque: SafeTorque,
    /// Tolerance of the settling-time metric, rad. Default 1e-3.
    pub settling_tolerance_rad: f64,
}

impl Default for Scenario {
    fn default() -> Self {
        Self::paper()
    }
}

/// The scenario cannot be read or run. [`ScenarioError::Invalid`] names the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario file {path}: {message}")]
    Read {
        /// The path given.
        path: String,
        /// The OS error.
        message: String,
    },
    /// The TOML is malformed, lacks a field or has an unknown one.
    #[error("scenario is not valid TOML for a scenario: {0}")]
    Parse(String),
    /// A field breaks a rule.
    #[error("scenario field `{field}`: {reason}")]
    Invalid {
        /// Dotted path of the field (`arm.m1_kg`, `reference.terms[0].frequency_hz`).
        field: String,
        /// The rule it breaks and what to give instead.
        reason: String,
    },
}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid { field: field.into(), reason: reason.into() }
}

fn require(field: &str, value: f64, ok: bool, rule: &str) -> Result<(), ScenarioError> {
    if ok { Ok(()) } else { Err(invalid(field, format!("{value}: {rule}"))) }
}

/// What a plant's run description says of its arm (the protocol's `ScenarioInfo` fields
/// besides the file), which the scenario file it carries must agree with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DescribedPlant {
    /// Control period T, s.
    pub control_period_s: f64,
    /// RK4 sub-steps per period.
    pub substeps: u32,
    /// Symmetric actuator limit, N·m (`None`: ideal).
    pub torque_limit_nm: Option<f64>,
    /// Initial joint positions, rad.
    pub q0_rad: [f64; 2],
    /// Initial joint velocities, rad/s.
    pub qdot0_rad_s: [f64; 2],
}

impl Scenario {
    /// The scenario a plant describes: its `scenario_toml` (as `slidewire scenario` prints it;
    /// empty: the paper's, at the description's period, sub-steps, actuator limit and initial
    /// state), refused with the reason when it is not a scenario or contradicts `plant`. What a
    /// controller on another host builds its law and reference from (the Rust agent and the
    /// Python one alike).
    pub fn described(scenario_toml: &str, plant: &DescribedPlant) -> Result<Self, String> {
        if scenario_toml.is_empty() {
            let mut s = Self::paper().with_saturation(plant.torque_limit_nm);
            s.plant.control_period_s = plant.control_period_s;
            s.plant.substeps = plant.substeps;
            s.plant.q0_rad = plant.q0_rad;
            s.plant.qdot0_rad_s = plant.qdot0_rad_s;
            return Ok(s);
        }
        let s = Self::from_toml_str(scenario_toml).map_err(|e| e.to_string())?;
        let p = &s.plant;
        let agree = p.control_period_s == plant.control_period_s
            && p.substeps == plant.substeps
            && p.torque_limit_nm == plant.torque_limit_nm
            && p.q0_rad == plant.q0_rad
            && p.qdot0_rad_s == plant.qdot0_rad_s;
        if agree {
            Ok(s)
        } else {
            Err("its scenario file contradicts the run description's period, sub-steps, actuator \
                 limit or initial state"
                .into())
        }
    }

    /// Section 4: 10 s, 1 kHz control, 10 RK4 sub-steps, eq. (84) disturbance, eq. (85)
    /// reference, no saturation, zero safe torque.
    pub fn paper() -> Self {
        Self {
            plant: PlantConfig::default(),
            nominal: Some(ArmParams::PAPER_NOMINAL),
            reference: Reference::PAPER,
            duration_s: PAPER_DURATION_S,
            safe_torque: SafeTorque::Zero,
            settling_tolerance_rad: PAPER_SETTLING_TOLERANCE_RAD,
        }
    }

    /// The same scenario with another actuator limit (N·m, `None` = ideal actuator).
    pub fn with_saturation(mut self, limit_nm: Option<f64>) -> Self {
        self.plant.torque_limit_nm = limit_nm;
        self
    }

    /// The same scenario with another duration.
    pub fn with_duration(mut self, duration_s: f64) -> Self {
        self.duration_s = duration_s;
        self
    }

    /// Number of control samples `N = round(duration / T)`.
    pub fn samples(&self) -> u64 {
        let n = (self.duration_s / self.plant.control_period_s).round();
        if n.is_finite() && n > 0.0 { n as u64 } else { 0 }
    }

    /// What a law is built for on this scenario, with the actuator `limit_nm` of the run.
    pub fn law_setup(&self, actuator_limit_nm: Option<f64>) -> LawSetup {
        LawSetup {
            nominal: self.nominal,
            actuator_limit_nm,
            control_period_s: self.plant.control_period_s,
        }
    }

    /// Checks every field; the error names the first that breaks a rule.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let p = &self.plant;
        let d = self.duration_s;
        require(
            "duration_s",
            d,
            d.is_finite() && d > 0.0 && d <= MAX_DURATION_S,
            "give a run length > 0 and at most 86400 s (a day)",
        )?;
        let t = p.control_period_s;
        require("control_period_s", t, t.is_finite() && t > 0.0, "must be finite and > 0")?;
        if self.samples() == 0 {
            return Err(invalid(
                "duration_s",
                format!("{d} s is shorter than one control period ({t} s)"),
            ));
        }
        if p.substeps == 0 {
            return Err(invalid("substeps", "0: give at least 1 RK4 step per period"));
        }
        if let Some(limit) = p.torque_limit_nm {
            require(
                "actuator_limit_nm",
                limit,
                limit.is_finite() && limit > 0.0,
                "must be finite and > 0 (leave it out for an ideal actuator)",
            )?;
        }
        for (field, v) in [("initial.q_rad", p.q0_rad), ("initial.qdot_rad_s", p.qdot0_rad_s)] {
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(invalid(field, format!("{x} is not a finite number")));
            }
        }
        p.arm
            .validate()
            .map_err(|e| invalid(format!("arm.{}", e.name), format!("{}: {}", e.value, e.rule)))?;
        if let Some(n) = &self.nominal {
            n.validate().map_err(|e| {
                invalid(format!("nominal.{}", e.name), format!("{}: {}", e.value, e.rule))
            })?;
        }
        p.disturbance.validate().map_err(|(name, v)| {
            invalid(format!("disturbance.{name}"), format!("{v} is not finite"))
        })?;
        self.reference
            .validate(t)
            .and_then(|()| self.reference.covers(self.samples()))
            .map_err(|e| invalid(e.path, e.reason))?;
        if self.safe_torque == SafeTorque::GravityHold && self.nominal.is_none() {
            return Err(invalid(
                "safe_torque",
                "gravity_hold holds the arm with the nominal model: give a [nominal] table, or \
                 use \"zero\"",
            ));
        }
        let tol = self.settling_tolerance_rad;
        require(
            "settling_tolerance_rad",
            tol,
            tol.is_finite() && tol > 0.0,
            "must be finite and > 0",
        )?;
        // Whatever the plant core itself refuses (a rule added there and not here).
        p.validate().map_err(|e| invalid("plant", e.to_string()))
    }

    /// The scenario as a TOML file (the form `from_toml_str` reads; floats in round-trip
    /// form, a CSV reference inline).
    pub fn to_toml_string(&self) -> String {
        // Plain data of finite numbers, strings and tables: serializing it cannot fail.
        toml::to_string(&ScenarioFile::from(self)).unwrap_or_default()
    }

    /// Reads a scenario from TOML text and checks it. A CSV reference must be inline
    /// (`data`): text from the wire has no directory to resolve a `path` against.
    pub fn from_toml_str(text: &str) -> Result<Self, ScenarioError> {
        Self::parse(text, None)
    }

    /// Reads a scenario file and checks it; a CSV reference's `path` is relative to the file.
    pub fn from_toml_file(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Read {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::parse(&text, Some(path.parent().unwrap_or(Path::new("."))))
    }

    fn parse(text: &str, dir: Option<&Path>) -> Result<Self, ScenarioError> {
        let file: ScenarioFile<RawReference> =
            toml::from_str(text).map_err(|e| ScenarioError::Parse(e.to_string()))?;
        let period = file.control_period_s;
        let reference = match file.reference {
            RawReference::Eq85 => Reference::Eq85,
            RawReference::Step(s) => Reference::Step(s),
            RawReference::Sines(s) => Reference::Sines(s),
            RawReference::Csv { path, data } => {
                let text = match (path, data, dir) {
                    (Some(_), Some(_), _) | (None, None, _) => {
                        return Err(invalid(
                            "reference",
                            "a csv reference takes `path` (a file) or `data` (the CSV inline), \
                             one of them",
                        ));
                    }
                    (None, Some(data), _) => data,
                    (Some(p), None, Some(dir)) => {
                        let file = dir.join(&p);
                        std::fs::read_to_string(&file).map_err(|e| {
                            invalid(
                                "reference.path",
                                format!("cannot read {}: {e}", file.display()),
                            )
                        })?
                    }
                    (Some(p), None, None) => {
                        return Err(invalid(
                            "reference.path",
                            format!(
                                "`{p}`: a scenario read from text (the wire) carries its CSV \
                                 inline as `data`"
                            ),
                        ));
                    }
                };
                require(
                    "control_period_s",
                    period,
                    period.is_finite() && period > 0.0,
                    "must be finite and > 0",
                )?;
                Reference::Csv(Arc::new(
                    CsvReference::parse(&text, period).map_err(|e| invalid(e.path, e.reason))?,
                ))
            }
        };
        let scenario = Self {
            plant: PlantConfig {
                arm: file.arm,
                control_period_s: period,
                substeps: file.substeps,
                torque_limit_nm: file.actuator_limit_nm,
                disturbance: file.disturbance,
                q0_rad: file.initial.q_rad,
                qdot0_rad_s: file.initial.qdot_rad_s,
            },
            nominal: file.nominal,
            reference,
            duration_s: file.duration_s,
            safe_torque: file.safe_torque,
            settling_tolerance_rad: file.settling_tolerance_rad,
        };
        scenario.validate()?;
        Ok(scenario)
    }
}

/// The report form is the file form (one shape for a scenario everywhere).
impl Serialize for Scenario {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        ScenarioFile::from(self).serialize(s)
    }
}

/// The file's layout: scalars first, then one table per part.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile<R> {
    duration_s: f64,
    control_period_s: f64,
    substeps: u32,
    // `None` is left out of TOML (which has no null) and is `null` in JSON reports.
    #[serde(default)]
    actuator_limit_nm: Option<f64>,
    safe_torque: SafeTorque,
    settling_tolerance_rad: f64,
    initial: Initial,
    arm: ArmParams,
    #[serde(default)]
    nominal: Option<ArmParams>,
    disturbance: Disturbance,
    reference: R,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Initial {
    q_rad: [f64; 2],
    qdot_rad_s: [f64; 2],
}

/// `[reference]` as written: a CSV may name a file.
#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum RawReference {
    Eq85,
    Step(Step),
    Sines(Sines),
    Csv { path: Option<String>, data: Option<String> },
}

impl<'a> From<&'a Scenario> for ScenarioFile<&'a Reference> {
    fn from(s: &'a Scenario) -> Self {
        let p = &s.plant;
        Self {
            duration_s: s.duration_s,
            control_period_s: p.control_period_s,
            substeps: p.substeps,
            actuator_limit_nm: p.torque_limit_nm,
            safe_torque: s.safe_torque,
            settling_tolerance_rad: s.settling_tolerance_rad,
            initial: Initial { q_rad: p.q0_rad, qdot_rad_s: p.qdot0_rad_s },
            arm: p.arm,
            nominal: s.nominal,
            disturbance: p.disturbance,
            reference: &s.reference,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{CSV_HEADER, Sine};

    #[test]
    fn the_paper_round_trips_through_its_file() {
        let text = Scenario::paper().to_toml_string();
        assert_eq!(Scenario::from_toml_str(&text).unwrap(), Scenario::paper());
        assert!(text.contains("kind = \"eq84\"") && text.contains("kind = \"eq85\""), "{text}");
        let saturated = Scenario::paper().with_saturation(Some(50.0));
        let again = Scenario::from_toml_str(&saturated.to_toml_string()).unwrap();
        assert_eq!(again, saturated);
    }

    #[test]
    fn every_kind_of_reference_round_trips() {
        let mut s = Scenario::paper().with_duration(0.005);
        for reference in [
            Reference::Step(Step { from_rad: [1.0, 1.5], to_rad: [0.5, 0.25], at_s: 0.002 }),
            Reference::Sines(Sines {
                offset_rad: [1.0, 1.5],
                terms: vec![Sine {
                    amplitude_rad: [0.1, 0.2],
                    frequency_hz: 2.0,
                    phase_rad: [0.0, 0.3],
                }],
            }),
            Reference::Csv(Arc::new(
                CsvReference::new(1e-3, vec![[0.1, 0.2, 0.3, 0.4, 0.5, 1.0 / 3.0]; 5]).unwrap(),
            )),
        ] {
            s.reference = reference;
            s.nominal = None;
            s.plant.disturbance = Disturbance::None;
            assert_eq!(Scenario::from_toml_str(&s.to_toml_string()).unwrap(), s);
        }
    }

    fn edited(from: &str, to: &str) -> Result<Scenario, ScenarioError> {
        let text = Scenario::paper().to_toml_string();
        assert!(text.contains(from), "`{from}` not in\n{text}");
        Scenario::from_toml_str(&text.replacen(from, to, 1))
    }

    fn field_of(r: Result<Scenario, ScenarioError>) -> String {
        match r {
            Err(ScenarioError::Invalid { field, .. }) => field,
            other => panic!("expected a field error, got {other:?}"),
        }
    }

    #[test]
    fn a_bad_field_is_refused_by_name() {
        assert_eq!(field_of(edited("m1_kg = 0.5", "m1_kg = -0.5")), "arm.m1_kg");
        assert_eq!(field_of(edited("m2_kg = 1.8", "m2_kg = nan")), "nominal.m2_kg");
        assert_eq!(field_of(edited("duration_s = 10.0", "duration_s = 0.0")), "duration_s");
        assert_eq!(field_of(edited("duration_s = 10.0", "duration_s = 1e9")), "duration_s");
        assert_eq!(field_of(edited("substeps = 10", "substeps = 0")), "substeps");
        assert_eq!(
            field_of(edited("control_period_s = 0.001", "control_period_s = -1.0")),
            "control_period_s"
        );
        assert_eq!(
            field_of(edited("fast_frequency_hz = 100.0", "fast_frequency_hz = inf")),
            "disturbance.fast_frequency_hz"
        );
        assert_eq!(field_of(edited("q_rad = [1.0, 1.5]", "q_rad = [1.0, inf]")), "initial.q_rad");
        assert_eq!(
            field_of(edited("settling_tolerance_rad = 0.001", "settling_tolerance_rad = 0.0")),
            "settling_tolerance_rad"
        );
        assert_eq!(
            field_of(edited("duration_s = 10.0", "duration_s = 10.0\nactuator_limit_nm = -5.0")),
            "actuator_limit_nm"
        );
        // Unknown and missing fields are TOML errors that name the key.
        let unknown = edited("substeps = 10", "substeps = 10\nsubstep = 3").unwrap_err();
        assert!(unknown.to_string().contains("substep"), "{unknown}");
        let missing = edited("substeps = 10\n", "").unwrap_err();
        assert!(missing.to_string().contains("substeps"), "{missing}");
        let kind = edited("kind = \"eq85\"", "kind = \"eq86\"").unwrap_err();
        assert!(kind.to_string().contains("eq86"), "{kind}");
    }

    #[test]
    fn a_csv_must_cover_the_run_and_be_inline_on_the_wire() {
        let rows = |n: usize| {
            let mut csv = format!("{CSV_HEADER}\n");
            for _ in 0..n {
                csv.push_str("1,1.5,0,0,0,0\n");
            }
            csv
        };
        let with_csv = |csv: String| {
            let text = Scenario::paper().with_duration(0.01).to_toml_string();
            let text = text.replacen("kind = \"eq85\"", "kind = \"csv\"\ndata = '''\nCSV'''", 1);
            Scenario::from_toml_str(&text.replacen("CSV", &csv, 1))
        };
        assert_eq!(with_csv(rows(10)).unwrap().samples(), 10);
        let short = with_csv(rows(9)).unwrap_err();
        assert!(short.to_string().contains("9 rows, the run 10 samples"), "{short}");
        let text = Scenario::paper().to_toml_string();
        let by_path = text.replacen("kind = \"eq85\"", "kind = \"csv\"\npath = \"r.csv\"", 1);
        assert_eq!(field_of(Scenario::from_toml_str(&by_path)), "reference.path");
    }

    #[test]
    fn gravity_hold_needs_a_nominal_model_and_laws_say_so() {
        let s =
            Scenario { nominal: None, safe_torque: SafeTorque::GravityHold, ..Scenario::paper() };
        assert_eq!(field_of(s.validate().map(|()| s.clone())), "safe_torque");
        let none = Scenario { nominal: None, ..Scenario::paper() };
        none.validate().unwrap();
        let r = crate::registry::Registry::paper();
        let law = r.get("anfsmc").unwrap();
        let err = crate::ParamSet::defaults().build(&law, &none.law_setup(None)).err().unwrap();
        assert!(err.to_string().contains("[nominal]"), "{err}");
    }
}
