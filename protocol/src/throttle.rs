//! How a running count of refusals reaches the default log level without flooding it: the
//! first, then once per [`EVERY`] more. The plant's command gate, the controller's refused
//! states and the router's refusals all tell their counts this way.

/// A count is told again once it has grown by this much since it was last told.
pub const EVERY: u64 = 1000;

/// When a running count was last told.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Throttle {
    told_at: u64,
}

impl Throttle {
    /// Whether the running count `n` (≥ 1) is to be told now: its first, then every
    /// [`EVERY`] more (1, 1001, 2001, …); telling it is recorded.
    pub fn due(&mut self, n: u64) -> bool {
        let due = n == 1 || n >= self.told_at + EVERY;
        if due {
            self.told_at = n;
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_then_every_thousandth_is_told() {
        let mut t = Throttle::default();
        let told: Vec<u64> = (1..=3500).filter(|&n| t.due(n)).collect();
        assert_eq!(told, [1, 1001, 2001, 3001]);
        // A count that jumps (another counter's total) is told when it has grown enough.
        let mut t = Throttle::default();
        assert!(t.due(1) && !t.due(600) && t.due(1500) && !t.due(2499) && t.due(2500));
    }
}
