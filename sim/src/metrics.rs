//! Performance metrics of a run: eqs. (89)–(91) per joint, plus settling time, late-error peaks
//! and the torque peak.
//!
//! ```text
//! IAE_i  = 1/N Σ_{k=0}^{N−1} |e_i(k)|                         (89)
//! ECI_i  = 1/N Σ_{k=0}^{N−1} |τ_i(k)|                         (90)
//! AICE_i = 1/N Σ_{k=0}^{N−2} |τ_i(k+1) − τ_i(k)|              (91)  (N−1 differences over N, as printed)
//! ```
//!
//! with `e(k)` the position error and `τ(k)` the torque the actuator actually applied at sample
//! `k` (interpretation doc). The accumulator is streaming, so offline runs, networked runs and
//! recordings all compute the metrics with this one piece of code.

use serde::Serialize;
use slidewire_plant::Vec2;

/// Default tolerance of the settling time, rad.
pub const SETTLING_TOLERANCE_RAD: f64 = crate::scenario::PAPER_SETTLING_TOLERANCE_RAD;

/// Metrics of one run, per joint.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Number of samples N.
    pub samples: u64,
    /// Eq. (89), rad.
    pub iae: [f64; 2],
    /// Eq. (90), N·m.
    pub eci: [f64; 2],
    /// Eq. (91), N·m.
    pub aice: [f64; 2],
    /// First time after which `|e_i|` stays below the tolerance, s; `None` if the last sample
    /// is still above it.
    pub settling_time: [Option<f64>; 2],
    /// The tolerance used for `settling_time`, rad.
    pub settling_tolerance_rad: f64,
    /// `max |e_i(k)|` over `t_k ≥ 1 s`, rad (`None` if the run is shorter).
    pub max_abs_e_after_1s: [Option<f64>; 2],
    /// `max |e_i(k)|` over `t_k ≥ 2 s`, rad.
    pub max_abs_e_after_2s: [Option<f64>; 2],
    /// `max |τ_i(k)|` of the applied torque, N·m.
    pub max_abs_tau: [f64; 2],
}

/// Streaming computation of [`Metrics`]: push every sample in order, then `finish`.
#[derive(Clone, Debug)]
pub struct MetricsAccumulator {
    tolerance: f64,
    n: u64,
    sum_abs_e: Vec2,
    sum_abs_tau: Vec2,
    sum_abs_dtau: Vec2,
    prev_tau: Option<Vec2>,
    max_e_after_1s: [Option<f64>; 2],
    max_e_after_2s: [Option<f64>; 2],
    max_abs_tau: Vec2,
    /// Time of the first sample after the last one at or above the tolerance.
    settle_candidate: [Option<f64>; 2],
    /// Whether the last sample pushed was at or above the tolerance (or not finite).
    above_tolerance: [bool; 2],
}

impl Default for MetricsAccumulator {
    fn default() -> Self {
        Self::new(SETTLING_TOLERANCE_RAD)
    }
}

fn fold_max(slot: &mut Option<f64>, v: f64) {
    *slot = Some(slot.map_or(v, |m| m.max(v)));
}

impl MetricsAccumulator {
    /// An empty accumulator with a settling tolerance in rad.
    pub fn new(settling_tolerance_rad: f64) -> Self {
        Self {
            tolerance: settling_tolerance_rad,
            n: 0,
            sum_abs_e: Vec2::zeros(),
            sum_abs_tau: Vec2::zeros(),
            sum_abs_dtau: Vec2::zeros(),
            prev_tau: None,
            max_e_after_1s: [None; 2],
            max_e_after_2s: [None; 2],
            max_abs_tau: Vec2::zeros(),
            settle_candidate: [None; 2],
            above_tolerance: [false; 2],
        }
    }

    /// Adds the next sample, at `t_s`, with position error `e` (rad) and applied torque
    /// `tau_applied` (N·m).
    pub fn push(&mut self, t_s: f64, e: &Vec2, tau_applied: &Vec2) {
        if self.n == 0 {
            self.settle_candidate = [Some(t_s); 2];
        }
        self.n += 1;
        let abs_e = e.abs();
        let abs_tau = tau_applied.abs();
        self.sum_abs_e += abs_e;
        self.sum_abs_tau += abs_tau;
        if let Some(prev) = self.prev_tau {
            self.sum_abs_dtau += (tau_applied - prev).abs();
        }
        self.prev_tau = Some(*tau_applied);
        self.max_abs_tau = self.max_abs_tau.sup(&abs_tau);
        for i in 0..2 {
            if t_s >= 1.0 {
                fold_max(&mut self.max_e_after_1s[i], abs_e[i]);
            }
            if t_s >= 2.0 {
                fold_max(&mut self.max_e_after_2s[i], abs_e[i]);
            }
            if self.above_tolerance[i] {
                self.settle_candidate[i] = Some(t_s);
            }
            // A NaN error is never within tolerance.
            self.above_tolerance[i] = abs_e[i].is_nan() || abs_e[i] >= self.tolerance;
        }
    }

    /// The metrics of everything pushed so far.
    pub fn finish(&self) -> Metrics {
        let n = self.n.max(1) as f64;
        let per_joint = |v: Vec2| [v[0] / n, v[1] / n];
        Metrics {
            samples: self.n,
            iae: per_joint(self.sum_abs_e),
            eci: per_joint(self.sum_abs_tau),
            aice: per_joint(self.sum_abs_dtau),
            settling_time: [0, 1]
                .map(|i| if self.above_tolerance[i] { None } else { self.settle_candidate[i] }),
            settling_tolerance_rad: self.tolerance,
            max_abs_e_after_1s: self.max_e_after_1s,
            max_abs_e_after_2s: self.max_e_after_2s,
            max_abs_tau: [self.max_abs_tau[0], self.max_abs_tau[1]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(samples: &[(f64, [f64; 2], [f64; 2])]) -> Metrics {
        let mut acc = MetricsAccumulator::new(1e-3);
        for (t, e, tau) in samples {
            acc.push(*t, &Vec2::from(*e), &Vec2::from(*tau));
        }
        acc.finish()
    }

    #[test]
    fn closed_forms_on_a_small_sequence() {
        let m = run(&[
            (0.0, [0.5, -0.2], [10.0, -4.0]),
            (0.5, [-0.1, 0.0005], [-2.0, 1.0]),
            (1.0, [0.0009, 0.0], [3.0, 1.0]),
            (1.5, [0.0002, -0.0001], [3.0, -1.0]),
        ]);
        assert_eq!(m.samples, 4);
        assert!((m.iae[0] - (0.5 + 0.1 + 0.0009 + 0.0002) / 4.0).abs() < 1e-15);
        assert!((m.eci[1] - (4.0 + 1.0 + 1.0 + 1.0) / 4.0).abs() < 1e-15);
        // AICE: N − 1 = 3 differences divided by N = 4.
        assert!((m.aice[0] - (12.0 + 5.0 + 0.0) / 4.0).abs() < 1e-15);
        assert!((m.aice[1] - (5.0 + 0.0 + 2.0) / 4.0).abs() < 1e-15);
        assert_eq!(m.settling_time, [Some(1.0), Some(0.5)]);
        assert_eq!(m.max_abs_e_after_1s, [Some(0.0009), Some(0.0001)]);
        assert_eq!(m.max_abs_e_after_2s, [None, None]);
        assert_eq!(m.max_abs_tau, [10.0, 4.0]);
    }

    #[test]
    fn a_run_ending_above_tolerance_has_no_settling_time() {
        let m = run(&[(0.0, [0.0, 0.0], [0.0, 0.0]), (0.1, [0.01, 0.0], [0.0, 0.0])]);
        assert_eq!(m.settling_time, [None, Some(0.0)]);
    }

    #[test]
    fn re_entering_the_band_later_counts_from_the_last_exit() {
        let m = run(&[
            (0.0, [0.1, 0.0], [0.0; 2]),
            (1.0, [0.0, 0.0], [0.0; 2]),
            (2.0, [0.002, 0.0], [0.0; 2]),
            (3.0, [0.0, 0.0], [0.0; 2]),
        ]);
        assert_eq!(m.settling_time[0], Some(3.0));
    }

    #[test]
    fn nan_errors_never_count_as_settled() {
        let m = run(&[
            (0.0, [0.0, 0.0], [0.0; 2]),
            (1.0, [f64::NAN, 0.0], [0.0; 2]),
            (2.0, [0.0, 0.0], [0.0; 2]),
        ]);
        assert_eq!(m.settling_time[0], Some(2.0));
    }
}
