//! Reference trajectories `q_d(t)` with their first and second derivatives: eq. (85) (the
//! paper's), a step, a sum of sines, or a table of samples read from CSV ([`csv`]).
//!
//! Eq. (85):
//!
//! ```text
//! q_d1 = 1.25 − 7/5 e^{−t} + 7/20 e^{−4t}
//! q_d2 = 1.25 +     e^{−t} −  1/4 e^{−4t}
//! ```
//!
//! In a scenario file the reference is the `[reference]` table, chosen by `kind`:
//!
//! ```toml
//! [reference]
//! kind = "eq85"                   # or "step", "sines", "csv" (see each type)
//! ```

pub mod csv;

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use slidewire_plant::Vec2;

use crate::math::{cos, exp, sin};
pub use csv::{CSV_HEADER, CsvReference};

/// Offset of both joints' references, rad (eq. 85).
pub const OFFSET_RAD: f64 = 1.25;
/// Coefficients of `e^{−t}` for joints 1 and 2, rad (eq. 85: −7/5 and 1).
pub const SLOW_COEF_RAD: [f64; 2] = [-7.0 / 5.0, 1.0];
/// Coefficients of `e^{−4t}` for joints 1 and 2, rad (eq. 85: 7/20 and −1/4).
pub const FAST_COEF_RAD: [f64; 2] = [7.0 / 20.0, -1.0 / 4.0];
/// Rate of the fast exponential, 1/s (eq. 85: `e^{−4t}`).
pub const FAST_RATE_1_S: f64 = 4.0;
/// The most terms a [`Sines`] reference may have.
pub const MAX_SINE_TERMS: usize = 16;

/// Desired position, velocity and acceleration at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceSample {
    /// `q_d`, rad.
    pub q: Vec2,
    /// `q̇_d`, rad/s.
    pub qdot: Vec2,
    /// `q̈_d`, rad/s².
    pub qddot: Vec2,
}

/// A step: `q_d = from` before `at_s`, `to` from `at_s` on; `q̇_d = q̈_d = 0`.
///
/// ```toml
/// [reference]
/// kind = "step"
/// from_rad = [1.0, 1.5]
/// to_rad = [1.25, 1.25]
/// at_s = 0.5
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// Positions before the step, rad.
    pub from_rad: [f64; 2],
    /// Positions from the step on, rad.
    pub to_rad: [f64; 2],
    /// Time of the step, s.
    pub at_s: f64,
}

/// One sine of a [`Sines`] reference: joint `j` moves by `amplitude_rad[j] · sin(2π f t +
/// phase_rad[j])`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sine {
    /// Amplitudes per joint, rad.
    pub amplitude_rad: [f64; 2],
    /// Frequency `f`, Hz (the same for both joints).
    pub frequency_hz: f64,
    /// Phases per joint, rad.
    pub phase_rad: [f64; 2],
}

/// A sum of sines around an offset: `q_d = offset + Σ a sin(2π f t + φ)`, with the analytic
/// derivatives.
///
/// ```toml
/// [reference]
/// kind = "sines"
/// offset_rad = [1.0, 1.5]
/// [[reference.terms]]
/// amplitude_rad = [0.2, 0.1]
/// frequency_hz = 0.5
/// phase_rad = [0.0, 1.57]
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sines {
    /// The offset, rad.
    pub offset_rad: [f64; 2],
    /// The sines (at most [`MAX_SINE_TERMS`]).
    pub terms: Vec<Sine>,
}

/// A reference trajectory.
///
/// Serialized as a scenario file's `[reference]` table; a CSV reference serializes its samples
/// inline (`data`), which is how it crosses the wire inside the plant's run description.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Reference {
    /// Eq. (85).
    Eq85,
    /// A step ([`Step`]).
    Step(Step),
    /// A sum of sines ([`Sines`]).
    Sines(Sines),
    /// One sample per control period, from CSV ([`CsvReference`]).
    Csv(#[serde(serialize_with = "serialize_shared")] Arc<CsvReference>),
}

fn serialize_shared<S: serde::Serializer>(t: &Arc<CsvReference>, s: S) -> Result<S::Ok, S::Error> {
    t.as_ref().serialize(s)
}

impl Default for Reference {
    fn default() -> Self {
        Self::PAPER
    }
}

/// A reference breaks a rule; `path` is the field (`reference.terms[0].frequency_hz`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("`{path}`: {reason}")]
pub struct ReferenceError {
    /// The field, as a dotted path from the scenario file's root.
    pub path: String,
    /// What is wrong, and what to give instead.
    pub reason: String,
}

impl ReferenceError {
    pub(crate) fn new(path: impl Into<String>, reason: impl Into<String>) -> Self {
        Self { path: path.into(), reason: reason.into() }
    }
}

fn finite(path: &str, values: &[f64]) -> Result<(), ReferenceError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(ReferenceError::new(path, format!("{v} is not a finite number"))),
        None => Ok(()),
    }
}

impl Reference {
    /// The paper's reference, eq. (85).
    pub const PAPER: Self = Self::Eq85;

    /// The reference at `t_s`.
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        match self {
            Self::Eq85 => {
                let slow = exp(-t_s);
                let fast = exp(-FAST_RATE_1_S * t_s);
                let a = Vec2::from(SLOW_COEF_RAD);
                let b = Vec2::from(FAST_COEF_RAD);
                let r = FAST_RATE_1_S;
                ReferenceSample {
                    q: Vec2::repeat(OFFSET_RAD) + a * slow + b * fast,
                    qdot: -a * slow - b * (r * fast),
                    qddot: a * slow + b * (r * r * fast),
                }
            }
            Self::Step(s) => ReferenceSample {
                q: Vec2::from(if t_s < s.at_s { s.from_rad } else { s.to_rad }),
                qdot: Vec2::zeros(),
                qddot: Vec2::zeros(),
            },
            Self::Sines(s) => {
                let mut r = ReferenceSample {
                    q: Vec2::from(s.offset_rad),
                    qdot: Vec2::zeros(),
                    qddot: Vec2::zeros(),
                };
                for term in &s.terms {
                    let w = 2.0 * std::f64::consts::PI * term.frequency_hz;
                    for j in 0..2 {
                        let (a, phase) = (term.amplitude_rad[j], w * t_s + term.phase_rad[j]);
                        let (s, c) = (sin(phase), cos(phase));
                        r.q[j] += a * s;
                        r.qdot[j] += a * w * c;
                        r.qddot[j] -= a * w * w * s;
                    }
                }
                r
            }
            Self::Csv(table) => table.sample(t_s),
        }
    }

    /// Checks every field (finite; at most [`MAX_SINE_TERMS`] sines; a CSV reference sampled
    /// at `control_period_s`); the error names the field.
    pub fn validate(&self, control_period_s: f64) -> Result<(), ReferenceError> {
        match self {
            Self::Eq85 => Ok(()),
            Self::Step(s) => {
                finite("reference.from_rad", &s.from_rad)?;
                finite("reference.to_rad", &s.to_rad)?;
                finite("reference.at_s", &[s.at_s])
            }
            Self::Sines(s) => {
                finite("reference.offset_rad", &s.offset_rad)?;
                if s.terms.len() > MAX_SINE_TERMS {
                    return Err(ReferenceError::new(
                        "reference.terms",
                        format!("{} sines: give at most {MAX_SINE_TERMS}", s.terms.len()),
                    ));
                }
                for (i, t) in s.terms.iter().enumerate() {
                    finite(&format!("reference.terms[{i}].amplitude_rad"), &t.amplitude_rad)?;
                    finite(&format!("reference.terms[{i}].frequency_hz"), &[t.frequency_hz])?;
                    finite(&format!("reference.terms[{i}].phase_rad"), &t.phase_rad)?;
                }
                Ok(())
            }
            Self::Csv(table) => {
                if table.period_s() == control_period_s {
                    Ok(())
                } else {
                    Err(ReferenceError::new(
                        "reference",
                        format!(
                            "the CSV was read for a {} s period, the scenario's is {} s",
                            table.period_s(),
                            control_period_s
                        ),
                    ))
                }
            }
        }
    }

    /// Whether the reference is defined for the samples `0..samples` (a CSV must have a row for
    /// each; the others are defined for all time).
    pub fn covers(&self, samples: u64) -> Result<(), ReferenceError> {
        match self {
            Self::Csv(table) if (table.rows() as u64) < samples => Err(ReferenceError::new(
                "reference",
                format!(
                    "the CSV has {} rows, the run {samples} samples: give a row per sample or \
                     shorten the run (duration_s)",
                    table.rows()
                ),
            )),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_values_and_limits() {
        let r0 = Reference::PAPER.sample(0.0);
        assert!((r0.q - Vec2::new(0.2, 2.0)).norm() < 1e-15);
        assert!(r0.qdot.norm() < 1e-15);
        assert!((r0.qddot - Vec2::new(-1.4 + 5.6, 1.0 - 4.0)).norm() < 1e-14);
        let r = Reference::PAPER.sample(50.0);
        assert!((r.q - Vec2::repeat(1.25)).norm() < 1e-12);
    }

    fn assert_derivatives_match_finite_differences(r: &Reference) {
        let h = 1e-6;
        for i in 0..100 {
            let t = i as f64 * 0.05 + 0.01;
            let (m, p) = (r.sample(t - h), r.sample(t + h));
            let x = r.sample(t);
            assert!(((p.q - m.q) / (2.0 * h) - x.qdot).norm() < 1e-7, "{r:?} at {t}");
            assert!(((p.qdot - m.qdot) / (2.0 * h) - x.qddot).norm() < 1e-6, "{r:?} at {t}");
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        assert_derivatives_match_finite_differences(&Reference::PAPER);
        assert_derivatives_match_finite_differences(&Reference::Sines(Sines {
            offset_rad: [1.0, -0.5],
            terms: vec![
                Sine { amplitude_rad: [0.2, 0.1], frequency_hz: 0.5, phase_rad: [0.0, 1.0] },
                Sine { amplitude_rad: [0.05, -0.3], frequency_hz: 1.3, phase_rad: [2.0, 0.0] },
            ],
        }));
    }

    #[test]
    fn a_step_jumps_at_its_time_and_has_no_derivatives() {
        let r = Reference::Step(Step { from_rad: [1.0, 1.5], to_rad: [0.0, 2.0], at_s: 0.5 });
        assert_eq!(r.sample(0.499).q, Vec2::new(1.0, 1.5));
        assert_eq!(r.sample(0.5).q, Vec2::new(0.0, 2.0));
        assert_eq!(r.sample(0.7).qdot + r.sample(0.7).qddot, Vec2::zeros());
    }

    #[test]
    fn a_non_finite_field_is_named() {
        let r = Reference::Sines(Sines {
            offset_rad: [0.0, 0.0],
            terms: vec![Sine {
                amplitude_rad: [0.1, 0.1],
                frequency_hz: f64::INFINITY,
                phase_rad: [0.0, 0.0],
            }],
        });
        let e = r.validate(1e-3).unwrap_err();
        assert_eq!(e.path, "reference.terms[0].frequency_hz");
        let many = Reference::Sines(Sines {
            offset_rad: [0.0, 0.0],
            terms: vec![
                Sine { amplitude_rad: [0.0; 2], frequency_hz: 1.0, phase_rad: [0.0; 2] };
                MAX_SINE_TERMS + 1
            ],
        });
        assert_eq!(many.validate(1e-3).unwrap_err().path, "reference.terms");
    }
}
