//! Deadline-miss patterns: `m/K`, the commands of the last `m` samples of every window of `K`
//! consecutive samples are missed.

use std::fmt;

/// A periodic burst of missed commands, written `m/K` (`0 ≤ m < K`).
///
/// Samples are grouped into windows `[jK, (j+1)K)` from `k = 0`; the command computed from
/// state `k` is missed when `k mod K ≥ K − m`, i.e. the last `m` commands of every window never
/// reach the actuator. The plant keeps applying the newest command it has (zero-order hold), as
/// the real-time plant does for a late controller until its watchdog trips; so each window
/// ends with a burst of `m` periods whose command is `1, 2, …, m` samples old, and the burst
/// repeats every `K` samples. The last `m` rather than the first: the first window would then
/// start without any command, mixing the safe torque of the start into the pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MissPattern {
    /// Commands missed per window (`m`).
    pub missed: u64,
    /// Window length, samples (`K ≥ 1`).
    pub window: u64,
}

impl MissPattern {
    /// `m/K`, or an error when `K = 0` or `m ≥ K` (a pattern missing every command).
    pub fn new(missed: u64, window: u64) -> Result<Self, String> {
        if window == 0 {
            return Err(format!("miss pattern {missed}/{window}: the window K must be at least 1"));
        }
        if missed >= window {
            return Err(format!(
                "miss pattern {missed}/{window}: m must be less than K (m = K misses every command)"
            ));
        }
        Ok(Self { missed, window })
    }

    /// No command missed.
    pub fn none() -> Self {
        Self { missed: 0, window: 1 }
    }

    /// Whether no command is missed.
    pub fn is_none(&self) -> bool {
        self.missed == 0
    }

    /// Whether the command computed from state `k` is missed.
    pub fn is_missed(&self, k: u64) -> bool {
        self.missed > 0 && k % self.window >= self.window - self.missed
    }

    /// Parses `m/K`, e.g. `3/100`; `0` alone is no miss.
    pub fn parse(text: &str) -> Result<Self, String> {
        let t = text.trim();
        if t == "0" {
            return Ok(Self::none());
        }
        let err = || format!("cannot read `{text}` as a miss pattern: use m/K, e.g. 3/100");
        let (m, k) = t.split_once('/').ok_or_else(err)?;
        let m: u64 = m.trim().parse().map_err(|_| err())?;
        let k: u64 = k.trim().parse().map_err(|_| err())?;
        Self::new(m, k)
    }
}

impl Default for MissPattern {
    fn default() -> Self {
        Self::none()
    }
}

impl fmt::Display for MissPattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_none() { f.write_str("0") } else { write!(f, "{}/{}", self.missed, self.window) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pattern_misses_the_last_m_of_every_window() {
        let p = MissPattern::new(3, 10).unwrap();
        let missed: Vec<u64> = (0..30).filter(|&k| p.is_missed(k)).collect();
        assert_eq!(missed, [7, 8, 9, 17, 18, 19, 27, 28, 29]);
        // m per window, exactly, over any whole number of windows.
        for windows in 1..20u64 {
            let n = (0..windows * 10).filter(|&k| p.is_missed(k)).count() as u64;
            assert_eq!(n, 3 * windows);
        }
        assert!((0..1000).all(|k| !MissPattern::none().is_missed(k)));
    }

    #[test]
    fn patterns_parse_strictly() {
        assert_eq!(MissPattern::parse("3/100").unwrap(), MissPattern { missed: 3, window: 100 });
        assert_eq!(MissPattern::parse(" 1 / 2 ").unwrap(), MissPattern { missed: 1, window: 2 });
        assert!(MissPattern::parse("0").unwrap().is_none());
        assert!(MissPattern::parse("0/5").unwrap().is_none());
        for bad in ["", "3", "3/", "/3", "3/3", "4/3", "1/0", "-1/3", "a/b", "1.5/3"] {
            let e = MissPattern::parse(bad).expect_err(bad);
            assert!(e.contains(bad.trim()) || e.contains("m must") || e.contains("window"), "{e}");
        }
        assert_eq!(MissPattern::parse("3/100").unwrap().to_string(), "3/100");
    }
}
