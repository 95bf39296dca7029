//! The three margins of a controller, each the largest value of one perturbation at which the
//! run stays bounded, found by bisection ([`crate::bisect`]).
//!
//! - **Delay margin**: the largest constant command delay `d` (samples) that is bounded.
//! - **Jitter margin** at a constant delay `L` (Cervin's jitter margin): the largest `J` such
//!   that delays drawn uniformly from `[L, L + J]` per command keep the run bounded *for every
//!   seed* of the sweep (an empirical margin over those seeds, not a worst case over all delay
//!   sequences). Not defined when the run is unbounded at `L` itself.
//! - **Miss tolerance**: the longest burst `m` of consecutive missed commands, repeating every
//!   [`MISS_WINDOW`] samples (pattern `m/K`, see [`MissPattern`]), that is bounded, with no
//!   delay otherwise.

use serde::Serialize;
use slidewire_controller::ParamSet;
use slidewire_protocol::inject::MissPattern;

use crate::bisect::{Search, largest_holding};
use crate::cell::{Cell, CellResult, run_cell};
use crate::criterion::Stop;
use slidewire_sim::scenario::Scenario;
use slidewire_sim::studies::{RunSpec, StudyError};

/// Upper limit of the delay-margin search, samples (200 ms at 1 kHz, a fifth of the paper's
/// sub-second settling times: a loop that slow is no longer the paper's design).
pub const DELAY_LIMIT: u64 = 200;
/// Upper limit of the jitter-margin search, samples (1 s). High, because the plant holds the
/// newest command it has: with much jitter some recent command is nearly always in, so the
/// delay actually applied stays far below `L + J`.
pub const JITTER_LIMIT: u64 = 1000;
/// The window `K` of the miss-tolerance pattern `m/K`, samples: one burst every 100 ms.
pub const MISS_WINDOW: u64 = 100;
/// Upper limit of the miss-tolerance search: every command but one per window missed (the
/// arm then runs on one command per 100 ms).
pub const MISS_LIMIT: u64 = MISS_WINDOW - 1;

/// Which margin.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MarginKind {
    /// Largest bounded constant delay.
    Delay,
    /// Largest bounded jitter on top of the constant delay `L`.
    Jitter,
    /// Longest bounded burst of missed commands.
    Misses,
}

/// One margin search: what it asked and what it found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Margin {
    /// Which margin.
    pub kind: MarginKind,
    /// The search (value, limit, probes, monotonicity check against the grid).
    #[serde(flatten)]
    pub search: Search,
    /// Runs it took (a jitter probe runs every seed until one is unbounded).
    pub runs: u64,
    /// Why there is no value, if so (`not bounded at L = 3 samples`).
    pub note: Option<String>,
}

impl Margin {
    /// `7`, `≥ 100`, `none`, for tables (in samples).
    pub fn text(&self) -> String {
        match self.search.value {
            Some(v) if self.search.at_limit => format!("≥ {v}"),
            Some(v) => v.to_string(),
            None => "none".into(),
        }
    }
}

/// What one margin search runs.
#[derive(Clone, Debug)]
pub struct MarginTask {
    /// The run.
    pub spec: RunSpec,
    /// Which margin.
    pub kind: MarginKind,
    /// `L` of the jitter margin, samples.
    pub jitter_at: u64,
    /// Seeds a jitter probe must all pass.
    pub seeds: u64,
}

impl MarginTask {
    /// The cell probing value `x` of this margin with `seed`.
    fn cell(&self, x: u64, seed: Option<u64>) -> Cell {
        let base = Cell::delayed(self.spec.clone(), 0);
        match self.kind {
            MarginKind::Delay => Cell { delay: x, ..base },
            MarginKind::Jitter => Cell {
                delay: self.jitter_at,
                jitter: x,
                seed: (x > 0).then_some(seed.unwrap_or(0)),
                ..base
            },
            MarginKind::Misses => Cell {
                misses: if x == 0 {
                    MissPattern::none()
                } else {
                    MissPattern { missed: x, window: MISS_WINDOW }
                },
                ..base
            },
        }
    }

    /// Whether a grid cell lies on this margin's axis, and at which value.
    fn axis_value(&self, cell: &Cell) -> Option<u64> {
        if cell.spec != self.spec || cell.trace.is_some() || cell.loss > 0.0 {
            return None;
        }
        match self.kind {
            MarginKind::Delay => (cell.jitter == 0 && cell.misses.is_none()).then_some(cell.delay),
            MarginKind::Jitter => {
                (cell.delay == self.jitter_at && cell.misses.is_none()).then_some(cell.jitter)
            }
            MarginKind::Misses => (cell.delay == 0
                && cell.jitter == 0
                && (cell.misses.is_none() || cell.misses.window == MISS_WINDOW))
                .then_some(cell.misses.missed),
        }
    }

    /// The facts the grid already holds on this axis: value → bounded for all its seeds.
    fn known(&self, grid: &[CellResult]) -> Vec<(u64, bool)> {
        let mut known: Vec<(u64, bool)> = Vec::new();
        for r in grid {
            let Some(x) = self.axis_value(&r.cell) else { continue };
            let bounded = r.verdict.is_bounded();
            match known.iter_mut().find(|(v, _)| *v == x) {
                Some((_, all)) => *all &= bounded,
                None => known.push((x, bounded)),
            }
        }
        // A jitter fact from fewer seeds than the margin's is not the same fact.
        if self.kind == MarginKind::Jitter {
            known.retain(|(x, _)| {
                *x == 0
                    || grid.iter().filter(|r| self.axis_value(&r.cell) == Some(*x)).count() as u64
                        >= self.seeds
            });
        }
        known
    }

    /// Runs the search; `on_run` is called after every run (progress).
    pub fn run(
        &self,
        scenario: &Scenario,
        params: &ParamSet,
        grid: &[CellResult],
        on_run: &(dyn Fn() + Sync),
    ) -> Result<Margin, StudyError> {
        let limit = match self.kind {
            MarginKind::Delay => DELAY_LIMIT,
            MarginKind::Jitter => JITTER_LIMIT,
            MarginKind::Misses => MISS_LIMIT,
        };
        let mut runs = 0;
        let mut error = None;
        let mut bounded = |x: u64| -> bool {
            let seeds = if self.kind == MarginKind::Jitter && x > 0 { self.seeds } else { 1 };
            for seed in 0..seeds {
                runs += 1;
                let result =
                    run_cell(&self.cell(x, Some(seed)), scenario, params, Stop::AtVerdict, false);
                on_run();
                match result {
                    Ok(r) if r.verdict.is_bounded() => {}
                    Ok(_) => return false,
                    Err(e) => {
                        error.get_or_insert(e);
                        return false;
                    }
                }
            }
            true
        };
        let known = self.known(grid);
        let (search, note) = if self.kind == MarginKind::Jitter {
            // Undefined when not bounded at L itself.
            let at_l = known.iter().find(|(x, _)| *x == 0).map(|(_, b)| *b);
            let probed = at_l.is_none();
            if at_l.unwrap_or_else(|| bounded(0)) {
                (largest_holding(limit, &known, &mut bounded), None)
            } else {
                let note = format!("not bounded at L = {} samples", self.jitter_at);
                (
                    Search {
                        value: None,
                        limit,
                        at_limit: false,
                        // Only a probe the search made (the grid may have told it).
                        probes: if probed { vec![(0, false)] } else { Vec::new() },
                        // As for any search that fails at 0: every known bounded fact
                        // contradicts monotonicity.
                        violations: known.iter().copied().filter(|(_, holds)| *holds).collect(),
                        checked: known.len(),
                    },
                    Some(note),
                )
            }
        } else {
            (largest_holding(limit, &known, &mut bounded), None)
        };
        if let Some(e) = error {
            return Err(e);
        }
        Ok(Margin { kind: self.kind, search, runs, note })
    }
}

/// The three margins of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControllerMargins {
    /// Run name.
    pub name: String,
    /// Controller.
    pub controller: slidewire_controller::Law,
    /// Actuator limit, N·m, or `null`.
    pub saturation: Option<f64>,
    /// Largest bounded constant delay, samples.
    pub delay: Margin,
    /// Largest bounded jitter on top of `jitter_at` samples, samples.
    pub jitter: Margin,
    /// Longest bounded burst of missed commands per [`MISS_WINDOW`] samples.
    pub misses: Margin,
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::criterion::Verdict;
    use slidewire_controller::ControllerKind;

    /// A grid cell at value `x` of `task`'s axis, judged `bounded` by the test (the run itself
    /// is real and short; only its verdict is set).
    fn judged(
        task: &MarginTask,
        x: u64,
        seed: u64,
        bounded: bool,
        scenario: &Scenario,
    ) -> CellResult {
        let cell = task.cell(x, Some(seed));
        let mut r =
            run_cell(&cell, scenario, &ParamSet::defaults(), Stop::AtVerdict, false).unwrap();
        r.verdict = if bounded {
            Verdict::Bounded { max_error_rad: 0.0 }
        } else {
            Verdict::Diverged { at_s: 0.0 }
        };
        r
    }

    #[test]
    fn a_jitter_margin_not_bounded_at_l_reports_no_probe_it_did_not_make_and_the_grid_s_contradictions()
     {
        let scenario = Scenario::paper().with_duration(0.05);
        let task = MarginTask {
            spec: RunSpec::new(ControllerKind::Anfsmc.law(), None),
            kind: MarginKind::Jitter,
            jitter_at: 3,
            seeds: 2,
        };
        // The grid says: unbounded at L itself, bounded at L + [0, 5] for both seeds (which
        // contradicts monotonicity).
        let grid = [(0, 0, false), (5, 0, true), (5, 1, true)]
            .map(|(x, seed, bounded)| judged(&task, x, seed, bounded, &scenario));
        let m = task.run(&scenario, &ParamSet::defaults(), &grid, &|| {}).unwrap();
        assert_eq!(m.search.value, None);
        assert_eq!(m.note.as_deref(), Some("not bounded at L = 3 samples"));
        assert!(m.search.probes.is_empty(), "the grid told L; no probe was made: {:?}", m.search);
        assert_eq!(m.runs, 0);
        assert_eq!(m.search.violations, vec![(5, true)], "the grid's bounded jitter contradicts L");
        assert_eq!(m.search.checked, 2);
    }
}
