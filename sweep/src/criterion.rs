//! The sweep's one criterion, *bounded tracking*, and the per-sample judge that applies it
//! and ends a run as soon as its verdict is certain.

use std::ops::ControlFlow;

use serde::Serialize;

use slidewire_sim::offline::LoopSample;

/// The bound on the tracking error over the final window, rad: δ = 0.3 of eq. (17) (Table 1,
/// `slidewire_controller::laws::nfsm::DELTA`). Eq. (35) bounds the time the proposed designs
/// take to reach the domain ‖e‖ ≤ δ, and inside it the error decays exponentially (Remark 1):
/// an error still outside that domain seconds after every fixed-time bound has passed is not
/// "tracking" in the paper's own terms. It is the paper's number, not one chosen to sort our
/// controllers (every controller tracks to ~1e-2 rad or better when undelayed; one that only
/// wanders stays far above 0.3 rad, one that diverges far above that).
pub const BOUND_RAD: f64 = 0.3;

/// The final window the bound applies to, s: the last 2 s of the run (of the paper's 10 s,
/// after every controller's fixed-time bound T_r + T_s = 6.9 s).
pub const WINDOW_S: f64 = 2.0;

/// ‖e‖ beyond this at any time is divergence, rad: more than 1.5 turns away from a reference
/// that itself stays within about a radian of its start. Part of the criterion (a run that
/// passes it is not bounded), so ending the run there cannot change a verdict.
pub const DIVERGED_RAD: f64 = 10.0;

/// What one run's samples say about the criterion.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Verdict {
    /// Finite throughout, ‖e‖ ≤ [`DIVERGED_RAD`] throughout and ≤ [`BOUND_RAD`] over the
    /// final window.
    Bounded {
        /// max ‖e‖ over the final window, rad.
        max_error_rad: f64,
    },
    /// ‖e‖ > [`BOUND_RAD`] in the final window (but no divergence).
    OutsideBound {
        /// When it first was, s.
        at_s: f64,
        /// max ‖e‖ over the final window (as far as the run went), rad.
        max_error_rad: f64,
    },
    /// ‖e‖ > [`DIVERGED_RAD`] or non-finite.
    Diverged {
        /// When, s.
        at_s: f64,
    },
    /// The plant refused to go on (non-finite command or state).
    PlantFailed {
        /// The last sample's time, s.
        at_s: f64,
        /// The plant's error.
        message: String,
    },
}

impl Verdict {
    /// Whether the run meets the criterion.
    pub fn is_bounded(&self) -> bool {
        matches!(self, Self::Bounded { .. })
    }

    /// A short word for tables.
    pub fn label(&self) -> String {
        match self {
            Self::Bounded { .. } => "bounded".into(),
            Self::OutsideBound { at_s, .. } => format!("> bound at {at_s:.2} s"),
            Self::Diverged { at_s } => format!("diverged at {at_s:.3} s"),
            Self::PlantFailed { at_s, .. } => format!("plant error at {at_s:.3} s"),
        }
    }
}

/// How far a run goes once its verdict is known.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// Only at divergence (a grid cell: its metrics cover the whole run unless it diverged).
    AtDivergence,
    /// As soon as the verdict is certain (a bisection probe).
    AtVerdict,
}

/// Applies the criterion sample by sample.
#[derive(Clone, Debug)]
pub struct Judge {
    window_from_s: f64,
    stop: Stop,
    max_in_window: f64,
    first_outside_s: Option<f64>,
    diverged_at_s: Option<f64>,
    last_t_s: f64,
}

impl Judge {
    /// A judge for a run of `duration_s`.
    pub fn new(duration_s: f64, stop: Stop) -> Self {
        Self {
            window_from_s: duration_s - WINDOW_S,
            stop,
            max_in_window: 0.0,
            first_outside_s: None,
            diverged_at_s: None,
            last_t_s: 0.0,
        }
    }

    /// Takes one sample; breaks when the run may end.
    pub fn sample(&mut self, s: &LoopSample) -> ControlFlow<()> {
        // A non-finite command too: the plant would refuse it at this very step.
        let finite =
            s.x.q.iter().chain(s.x.qdot.iter()).chain(s.tau_cmd_nm.iter()).all(|v| v.is_finite());
        self.observe(s.t_s, s.control.e.norm(), finite)
    }

    /// Takes one sample given as its time, ‖e‖ and whether its state and command are finite
    /// (a real-time run's plant records: [`crate::realtime`]); breaks when the run may end.
    pub fn observe(&mut self, t_s: f64, e: f64, finite: bool) -> ControlFlow<()> {
        self.last_t_s = t_s;
        if !(finite && e.is_finite()) || e > DIVERGED_RAD {
            self.diverged_at_s = Some(t_s);
            return ControlFlow::Break(());
        }
        // Half a period of slack: `t_k` is `k·T` in floating point.
        if t_s >= self.window_from_s - 1e-9 {
            self.max_in_window = self.max_in_window.max(e);
            if e > BOUND_RAD && self.first_outside_s.is_none() {
                self.first_outside_s = Some(t_s);
                if self.stop == Stop::AtVerdict {
                    return ControlFlow::Break(());
                }
            }
        }
        ControlFlow::Continue(())
    }

    /// The verdict of the samples seen, or of a plant failure after them.
    pub fn verdict(&self, plant_error: Option<String>) -> Verdict {
        if let Some(message) = plant_error {
            return Verdict::PlantFailed { at_s: self.last_t_s, message };
        }
        if let Some(at_s) = self.diverged_at_s {
            return Verdict::Diverged { at_s };
        }
        match self.first_outside_s {
            Some(at_s) => Verdict::OutsideBound { at_s, max_error_rad: self.max_in_window },
            None => Verdict::Bounded { max_error_rad: self.max_in_window },
        }
    }
}

/// The criterion as the report states it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CriterionReport {
    /// In words.
    pub text: &'static str,
    /// [`BOUND_RAD`].
    pub bound_rad: f64,
    /// [`WINDOW_S`].
    pub window_s: f64,
    /// [`DIVERGED_RAD`].
    pub diverged_rad: f64,
}

/// The criterion in words.
pub const CRITERION_TEXT: &str = "bounded tracking: the state stays finite, ‖e‖ ≤ 10 rad throughout, and ‖e‖ ≤ δ = 0.3 rad (eq. 17/35) over the last 2 s";

impl CriterionReport {
    /// The criterion of this module.
    pub fn current() -> Self {
        Self {
            text: CRITERION_TEXT,
            bound_rad: BOUND_RAD,
            window_s: WINDOW_S,
            diverged_rad: DIVERGED_RAD,
        }
    }
}
