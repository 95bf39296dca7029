//! Delay-trace replay: which command each period of a recorded run applied, replayed in
//! lockstep.
//!
//! A plant's `--trace` CSV has one row per control period `k` and a `command_from_k` column:
//! the state whose command the actuator held over `[t_k, t_{k+1})`, empty when it applied the
//! safe torque (no command yet, or a watchdog trip). Its measured delay is `k − command_from_k`
//! samples. [`DelayTrace`] reads that column (strictly: it is user input) and [`TraceReplay`]
//! replays it: in period `k` the actuator applies the command computed from state
//! `command_from_k` (`None`: the safe torque), whatever the link did to get it there. The
//! replay is exact about *which* command is applied when; it cannot know what the real
//! controller did not compute (a real-time controller may skip states it saw too late, while a
//! lockstep replay steps the law on every state, so an adaptive law's memory can differ).

use std::fmt;

/// The name of the column a trace is replayed from.
pub const FROM_K_COLUMN: &str = "command_from_k";

/// Which command each period of a recorded run applied.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DelayTrace {
    applied: Vec<Option<u64>>,
}

/// A trace file that cannot be replayed, with the line at fault.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TraceError {
    /// 1-based line number (0: the file as a whole).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for TraceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            f.write_str(&self.message)
        } else {
            write!(f, "line {}: {}", self.line, self.message)
        }
    }
}

impl std::error::Error for TraceError {}

impl DelayTrace {
    /// A trace from `command_from_k` per period, checking `from_k ≤ k`.
    pub fn new(applied: Vec<Option<u64>>) -> Result<Self, TraceError> {
        for (k, from) in applied.iter().enumerate() {
            if let Some(f) = from
                && *f > k as u64
            {
                return Err(TraceError {
                    line: k + 2,
                    message: format!(
                        "{FROM_K_COLUMN} = {f} at k = {k}: a command cannot be applied before its state exists"
                    ),
                });
            }
        }
        Ok(Self { applied })
    }

    /// Reads a plant `--trace` CSV: a header naming the columns, `k` first and
    /// [`FROM_K_COLUMN`] among them; then one row per period with every column, `k` counting
    /// 0, 1, 2, … without gaps (a gap would leave periods unaccounted for), and `command_from_k`
    /// empty or a whole number `≤ k`. Blank trailing lines are ignored.
    pub fn parse_csv(text: &str) -> Result<Self, TraceError> {
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
        let Some((_, header)) = lines.next() else {
            return Err(TraceError { line: 0, message: "the trace is empty (no header)".into() });
        };
        let columns: Vec<&str> = header.split(',').map(str::trim).collect();
        if columns.first() != Some(&"k") {
            return Err(TraceError {
                line: 1,
                message: format!(
                    "the header must start with `k` (a plant --trace file), found `{header}`"
                ),
            });
        }
        let Some(from_col) = columns.iter().position(|c| *c == FROM_K_COLUMN) else {
            return Err(TraceError {
                line: 1,
                message: format!("the header has no `{FROM_K_COLUMN}` column: `{header}`"),
            });
        };
        let mut applied = Vec::new();
        let mut blank_at = None;
        for (line, row) in lines {
            if row.trim().is_empty() {
                blank_at.get_or_insert(line);
                continue;
            }
            if let Some(b) = blank_at {
                return Err(TraceError { line: b, message: "blank line inside the trace".into() });
            }
            let fields: Vec<&str> = row.split(',').map(str::trim).collect();
            if fields.len() != columns.len() {
                return Err(TraceError {
                    line,
                    message: format!(
                        "{} fields, the header has {} columns",
                        fields.len(),
                        columns.len()
                    ),
                });
            }
            let k: u64 = fields[0].parse().map_err(|_| TraceError {
                line,
                message: format!("k = `{}` is not a whole number", fields[0]),
            })?;
            let expected = applied.len() as u64;
            if k != expected {
                return Err(TraceError {
                    line,
                    message: if k < expected {
                        format!("k = {k} after k = {}: k must increase", expected.saturating_sub(1))
                    } else {
                        format!(
                            "k = {k} where {expected} was due: the trace has a gap (rows dropped by the trace writer cannot be replayed)"
                        )
                    },
                });
            }
            let from = match fields[from_col] {
                "" => None,
                f => Some(f.parse::<u64>().map_err(|_| TraceError {
                    line,
                    message: format!("{FROM_K_COLUMN} = `{f}` is neither empty nor a whole number"),
                })?),
            };
            if let Some(f) = from
                && f > k
            {
                return Err(TraceError {
                    line,
                    message: format!(
                        "{FROM_K_COLUMN} = {f} > k = {k}: a command cannot be applied before its state exists"
                    ),
                });
            }
            applied.push(from);
        }
        if applied.is_empty() {
            return Err(TraceError {
                line: 0,
                message: "the trace has a header but no rows".into(),
            });
        }
        Ok(Self { applied })
    }

    /// Periods in the trace.
    pub fn len(&self) -> usize {
        self.applied.len()
    }

    /// Whether the trace has no period (never, for a parsed one).
    pub fn is_empty(&self) -> bool {
        self.applied.is_empty()
    }

    /// The state whose command period `k` applied (`None`: safe torque, or `k` beyond the trace).
    pub fn applied_from(&self, k: u64) -> Option<u64> {
        usize::try_from(k).ok().and_then(|i| self.applied.get(i).copied().flatten())
    }

    /// Every period's `command_from_k`.
    pub fn applied(&self) -> &[Option<u64>] {
        &self.applied
    }

    /// The measured delay of period `k`, samples (`None`: safe torque).
    pub fn delay_samples(&self, k: u64) -> Option<u64> {
        self.applied_from(k).map(|f| k - f)
    }
}

/// A command path that replays a [`DelayTrace`]: commands are offered as they are computed
/// (`from_k` = the state they answer) and period `k` applies the one the trace names.
#[derive(Clone, Debug)]
pub struct TraceReplay<T> {
    trace: std::sync::Arc<DelayTrace>,
    /// Commands by the state they answer (`None`: never offered).
    offered: Vec<Option<T>>,
}

impl<T> TraceReplay<T> {
    /// A replay of `trace`.
    pub fn new(trace: std::sync::Arc<DelayTrace>) -> Self {
        Self { trace, offered: Vec::new() }
    }

    /// Offers the command computed from state `from_k`.
    pub fn offer(&mut self, from_k: u64, msg: T) {
        let Ok(i) = usize::try_from(from_k) else { return };
        // Only states some period applies need keeping, but the trace is in memory anyway.
        if i >= self.trace.len() {
            return;
        }
        if self.offered.len() <= i {
            self.offered.resize_with(i + 1, || None);
        }
        self.offered[i] = Some(msg);
    }

    /// What period `k` applies: the command of the state the trace names, if it was offered
    /// (`None`: the safe torque).
    pub fn applied(&self, k: u64) -> Option<&T> {
        let from = usize::try_from(self.trace.applied_from(k)?).ok()?;
        self.offered.get(from).and_then(Option::as_ref)
    }

    /// The replayed trace.
    pub fn trace(&self) -> &DelayTrace {
        &self.trace
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "k,t_s,q1_rad,q2_rad,qdot1_rad_s,qdot2_rad_s,tau_cmd1_nm,tau_cmd2_nm,tau_applied1_nm,tau_applied2_nm,command_from_k\n";

    fn csv(from: &[&str]) -> String {
        let mut s = HEADER.to_owned();
        for (k, f) in from.iter().enumerate() {
            s += &format!("{k},0.0,0,0,0,0,0,0,0,0,{f}\n");
        }
        s
    }

    #[test]
    fn a_trace_parses_and_replays_exactly_the_commands_it_names() {
        let t = DelayTrace::parse_csv(&csv(&["", "0", "0", "2", "", "4", "3"])).unwrap();
        assert_eq!(t.applied(), [None, Some(0), Some(0), Some(2), None, Some(4), Some(3)]);
        assert_eq!(t.delay_samples(6), Some(3));
        let mut replay = TraceReplay::new(std::sync::Arc::new(t));
        let mut applied = Vec::new();
        for k in 0..7u64 {
            replay.offer(k, k * 10);
            applied.push(replay.applied(k).copied());
        }
        assert_eq!(applied, [None, Some(0), Some(0), Some(20), None, Some(40), Some(30)]);
    }

    #[test]
    fn bad_traces_are_refused_naming_the_line() {
        let cases: [(String, usize, &str); 9] = [
            (String::new(), 0, "empty"),
            (HEADER.to_owned(), 0, "no rows"),
            ("t_s,k\n0,0\n".into(), 1, "start with `k`"),
            ("k,t_s\n0,0\n".into(), 1, "no `command_from_k`"),
            (csv(&["", "2"]), 3, "> k = 1"),
            (csv(&["", "x"]), 3, "neither empty"),
            (csv(&["", "0"]).replace("1,0.0", "3,0.0"), 3, "gap"),
            (csv(&["", "0"]) + "0,0.0,0,0,0,0,0,0,0,0,\n", 4, "must increase"),
            (csv(&["", "0"]).replace("1,0.0,0,0", "1,0.0,0"), 3, "fields"),
        ];
        for (text, line, needle) in cases {
            let e = DelayTrace::parse_csv(&text).expect_err(needle);
            assert_eq!(e.line, line, "{needle}: {e}");
            assert!(e.to_string().contains(needle), "{needle}: {e}");
        }
        assert!(DelayTrace::parse_csv(&(csv(&["", "0"]) + "\n\n")).is_ok());
        assert!(DelayTrace::parse_csv(&(csv(&[""]) + "\n" + "1,0,0,0,0,0,0,0,0,0,0\n")).is_err());
        assert!(DelayTrace::new(vec![Some(1)]).is_err());
    }
}
