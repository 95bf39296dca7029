//! Buffered columns: how rows are collected per entity and sent to Rerun.
//!
//! Logging one row at a time does not keep up with many robots at 1 kHz, so every scalar entity
//! of a robot buffers its rows (a [`Column`]) and is sent as one chunk (`send_columns`) per flush,
//! or earlier once a buffer holds [`MAX_BUFFERED_ROWS`]. Buffers are emptied by every send, so
//! memory stays bounded by the flush interval. The arm's poses are buffered the same way (see
//! `arm.rs`); both share the timelines of [`Times`].

use rerun::{RecordingStream, TimeColumn};

use super::{RecordError, Recorder, RobotLog, Stamp, rerr};

/// Rows per entity after which its buffer is sent even before the periodic flush.
const MAX_BUFFERED_ROWS: usize = 2000;

/// The timelines of buffered rows: `sample`, `sim_time` and `wall_time`.
#[derive(Default)]
pub(super) struct Times {
    sample: Vec<i64>,
    sim_s: Vec<f64>,
    /// Unix ns; 0 for rows without an arrival time.
    wall_ns: Vec<i64>,
}

impl Times {
    /// Appends the time of one row.
    pub(super) fn push(&mut self, at: &Stamp) {
        self.sample.push(at.k as i64);
        self.sim_s.push(at.t_s);
        self.wall_ns.push(at.wall_ns.map_or(0, |w| w as i64));
    }

    /// Rows buffered.
    pub(super) fn len(&self) -> usize {
        self.sample.len()
    }

    /// Empties the buffer into time columns (`wall_time` only when `wall_timeline`).
    pub(super) fn take(&mut self, wall_timeline: bool) -> Vec<TimeColumn> {
        let mut cols = vec![
            TimeColumn::new_sequence("sample", std::mem::take(&mut self.sample)),
            TimeColumn::new_duration_secs("sim_time", std::mem::take(&mut self.sim_s)),
        ];
        let wall = std::mem::take(&mut self.wall_ns);
        if wall_timeline {
            cols.push(TimeColumn::new_timestamp_nanos_since_epoch("wall_time", wall));
        }
        cols
    }
}

/// A buffered column of one scalar entity with `width` series.
#[derive(Default)]
pub(super) struct Column {
    width: usize,
    times: Times,
    /// Row-major: `width` values per row.
    values: Vec<f64>,
}

impl Column {
    /// One row of `values` at `at`.
    fn append(&mut self, at: &Stamp, values: &[f64]) {
        self.width = values.len();
        self.times.push(at);
        self.values.extend_from_slice(values);
    }
}

impl RobotLog {
    /// Appends one row of `values` to the entity `<robot>/<path>`.
    pub(super) fn push(&mut self, path: &'static str, at: &Stamp, values: &[f64]) {
        self.scalars.entry(std::borrow::Cow::Borrowed(path)).or_default().append(at, values);
    }

    /// [`push`](Self::push) for a path made at run time (a law's own signal): the path is
    /// copied only the first time it is seen.
    pub(super) fn push_named(&mut self, path: &str, at: &Stamp, values: &[f64]) {
        match self.scalars.get_mut(path) {
            Some(c) => c.append(at, values),
            None => {
                let mut c = Column::default();
                c.append(at, values);
                self.scalars.insert(std::borrow::Cow::Owned(path.to_owned()), c);
            }
        }
    }

    /// A buffer is due to be sent before the next flush.
    fn full(&self) -> bool {
        self.arm.len() >= MAX_BUFFERED_ROWS
            || self.phase.len() >= MAX_BUFFERED_ROWS
            || self.scalars.values().any(|c| c.values.len() >= MAX_BUFFERED_ROWS)
    }

    /// Sends every non-empty scalar column, then the poses and the phase planes, of `robot`, and
    /// empties them.
    fn send(
        &mut self,
        rec: &RecordingStream,
        robot: &str,
        wall_timeline: bool,
    ) -> Result<(), RecordError> {
        for (path, c) in self.scalars.iter_mut().filter(|(_, c)| !c.values.is_empty()) {
            let rows = c.times.len();
            let times = c.times.take(wall_timeline);
            let values = std::mem::take(&mut c.values);
            let cols = rerun::Scalars::new(values)
                .columns(std::iter::repeat_n(c.width, rows))
                .map_err(rerr)?;
            rec.send_columns(format!("{robot}/{path}"), times, cols).map_err(rerr)?;
        }
        self.send_poses(rec, robot, wall_timeline)?;
        self.send_phase(rec, robot, wall_timeline)
    }
}

impl Recorder {
    /// Sends the buffers of `robot` if one of them is full.
    pub(super) fn maybe_flush(&mut self, robot: &str) -> Result<(), RecordError> {
        let full = self.robots.get(robot).is_some_and(RobotLog::full);
        if full { self.send_robot(robot) } else { Ok(()) }
    }

    /// Sends every buffered column of `robot`.
    pub(super) fn send_robot(&mut self, robot: &str) -> Result<(), RecordError> {
        match self.robots.get_mut(robot) {
            Some(log) => log.send(&self.rec, robot, self.wall_timeline),
            None => Ok(()),
        }
    }
}
