//! The sweep's grid: the lists of the command line and the cells they span.

use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;

use slidewire_controller::Law;
use slidewire_protocol::inject::{DelayTrace, MissPattern, Span, parse_span};

use crate::cell::{Backend, Cell};
use slidewire_sim::studies::RunSpec;

/// The run of `law` in a sweep, with the actuator its entry asks for: ANFSMC-AS with the
/// paper's ±50 N·m actuator (as `compare` runs it: its compensator exists for a saturated
/// actuator), every other law with an ideal actuator (as Section 4.3 compares them).
pub fn sweep_spec(law: Law) -> RunSpec {
    RunSpec::with_default_actuator(law)
}

/// A comma-separated list of delays: `0,1,2,5,10,20ms`. Each item is a span (`5ms`, `250us`,
/// `3samples`); a bare number takes the unit of the list's last item when that has one (so
/// `0,1,2,5,10,20ms` is all milliseconds), else it counts samples.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SpanList(pub Vec<Span>);

impl SpanList {
    /// Parses a list (the clap value parser).
    pub fn parse(text: &str) -> Result<Self, String> {
        let items: Vec<&str> = text.split(',').map(str::trim).collect();
        if items.iter().any(|i| i.is_empty()) {
            return Err(format!("`{text}`: an empty item in the list"));
        }
        let last = items.last().copied().unwrap_or_default();
        let unit = last.trim_start_matches(|c: char| c.is_ascii_digit() || c == '.');
        let spans = items
            .iter()
            .map(|item| {
                let bare = item.chars().all(|c| c.is_ascii_digit() || c == '.');
                if bare && !unit.is_empty() {
                    parse_span(&format!("{item}{unit}"))
                } else {
                    parse_span(item)
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self(spans))
    }

    /// In control samples of `period_s` (times rounded to the nearest sample), sorted, without
    /// repeats.
    pub fn samples(&self, period_s: f64) -> Vec<u64> {
        let period = Duration::from_secs_f64(period_s);
        let mut v: Vec<u64> = self.0.iter().map(|s| s.samples(period)).collect();
        v.sort_unstable();
        v.dedup();
        v
    }
}

/// A comma-separated list of values of `T` (controllers, loss probabilities, miss patterns).
#[derive(Clone, Debug, PartialEq)]
pub struct List<T>(pub Vec<T>);

impl<T: FromStr> List<T>
where
    T::Err: std::fmt::Display,
{
    /// Parses a list (the clap value parser).
    pub fn parse(text: &str) -> Result<Self, String> {
        text.split(',')
            .map(|item| item.trim().parse::<T>().map_err(|e| format!("`{}`: {e}", item.trim())))
            .collect::<Result<Vec<_>, _>>()
            .map(Self)
    }
}

/// A loss probability in `[0, 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Loss(pub f64);

impl FromStr for Loss {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.parse::<f64>() {
            Ok(p) if (0.0..=1.0).contains(&p) => Ok(Self(p)),
            _ => Err("a loss is a probability in [0, 1], e.g. 0.01".into()),
        }
    }
}

/// A miss pattern list item (`0`, `3/100`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Misses(pub MissPattern);

impl FromStr for Misses {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        MissPattern::parse(s).map(Self)
    }
}

/// The axes of a sweep, in samples.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// The runs (controller and actuator).
    pub specs: Vec<RunSpec>,
    /// Constant delays, samples.
    pub delays: Vec<u64>,
    /// Jitters, samples.
    pub jitters: Vec<u64>,
    /// Loss probabilities.
    pub losses: Vec<f64>,
    /// Miss patterns.
    pub misses: Vec<MissPattern>,
    /// Seeds per random cell (`0..seeds`).
    pub seeds: u64,
    /// A delay trace: one more cell per controller, replaying it.
    pub trace: Option<Arc<DelayTrace>>,
}

impl Grid {
    /// Every cell: per controller, the product of the axes, a random cell (jitter or loss)
    /// once per seed, a deterministic one once; then the trace cell, if any.
    pub fn cells(&self) -> Vec<Cell> {
        let mut cells = Vec::new();
        for spec in &self.specs {
            for &delay in &self.delays {
                for &jitter in &self.jitters {
                    for &loss in &self.losses {
                        for &misses in &self.misses {
                            let cell =
                                Cell { jitter, loss, misses, ..Cell::delayed(spec.clone(), delay) };
                            if cell.is_random() {
                                for seed in 0..self.seeds {
                                    cells.push(Cell { seed: Some(seed), ..cell.clone() });
                                }
                            } else {
                                cells.push(cell);
                            }
                        }
                    }
                }
            }
            if let Some(trace) = &self.trace {
                cells.push(Cell {
                    trace: Some(trace.clone()),
                    backend: Backend::Lockstep,
                    ..Cell::delayed(spec.clone(), 0)
                });
            }
        }
        cells
    }
}

#[cfg(test)]
mod tests {
    use slidewire_controller::ControllerKind;
    use slidewire_plant::plant::PAPER_TORQUE_LIMIT_NM;

    use super::*;

    #[test]
    fn span_lists_take_the_last_unit() {
        let ms = |n| Span::Time(Duration::from_millis(n));
        assert_eq!(
            SpanList::parse("0,1,2,5,10,20ms").unwrap().0[1..],
            [ms(1), ms(2), ms(5), ms(10), ms(20)]
        );
        assert_eq!(SpanList::parse("0,1,2,5,10,20ms").unwrap().samples(1e-3), [0, 1, 2, 5, 10, 20]);
        assert_eq!(SpanList::parse("3, 2samples").unwrap().0, [Span::Samples(3), Span::Samples(2)]);
        assert_eq!(SpanList::parse("1,2").unwrap().0, [Span::Samples(1), Span::Samples(2)]);
        assert_eq!(SpanList::parse("500us,2ms,1").unwrap().samples(1e-3), [1, 2]);
        for bad in ["", "1,,2", "1,x", "-1ms"] {
            assert!(SpanList::parse(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn a_grid_runs_random_cells_once_per_seed() {
        let grid = Grid {
            specs: vec![
                sweep_spec(ControllerKind::Fntsmc.law()),
                sweep_spec(ControllerKind::AnfsmcAs.law()),
            ],
            delays: vec![0, 2],
            jitters: vec![0, 1],
            losses: vec![0.0],
            misses: vec![MissPattern::none()],
            seeds: 3,
            trace: None,
        };
        let cells = grid.cells();
        // Per controller: 2 deterministic + 2 jittered × 3 seeds.
        assert_eq!(cells.len(), 2 * (2 + 2 * 3));
        assert_eq!(cells[0].spec.saturation_nm, None);
        assert_eq!(cells[8].spec.saturation_nm, Some(PAPER_TORQUE_LIMIT_NM));
        assert_eq!(cells[2].label(), "fntsmc d0 j1 s1");
        assert_eq!(List::<Loss>::parse("0, 0.5").unwrap().0, [Loss(0.0), Loss(0.5)]);
        assert!(List::<Loss>::parse("1.5").is_err());
        assert!(slidewire_controller::Registry::paper().parse_list("anfsmc,nope").is_err());
    }
}
