//! How the clock offset between plant and controller is estimated from the timestamps each
//! command carries (NTP's four-timestamp exchange and clock filter).

/// Clock-offset estimate between plant and controller: the offset of the exchange with the
/// smallest round trip among the last [`ClockSync::WINDOW`] (NTP's clock-filter idea).
#[derive(Clone, Debug, Default)]
pub struct ClockSync {
    window: Vec<(f64, f64)>,
    next: usize,
}

/// One timed exchange, ns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exchange {
    /// Round trip without the controller's processing time.
    pub rtt_ns: f64,
    /// Controller-minus-plant clock offset estimate.
    pub offset_ns: f64,
    /// Plant → controller.
    pub one_way_state_ns: f64,
    /// Controller → plant.
    pub one_way_cmd_ns: f64,
}

impl ClockSync {
    /// Exchanges considered for the offset.
    pub const WINDOW: usize = 64;

    /// Adds the exchange `t1` (state sent, plant), `t2` (received, controller), `t3` (command
    /// sent, controller), `t4` (received, plant).
    pub fn exchange(&mut self, t1: u64, t2: u64, t3: u64, t4: u64) -> Exchange {
        // Differences first, in integers: Unix nanoseconds (~1.8·10¹⁸) as f64 are quantised to
        // 256 ns, the differences (µs to ms) are exact.
        let d = |a: u64, b: u64| (i128::from(a) - i128::from(b)) as f64;
        let (up, down, held) = (d(t2, t1), d(t4, t3), d(t3, t2));
        let rtt = d(t4, t1) - held;
        let offset = (up - down) / 2.0;
        if self.window.len() < Self::WINDOW {
            self.window.push((rtt, offset));
        } else {
            self.window[self.next] = (rtt, offset);
            self.next = (self.next + 1) % Self::WINDOW;
        }
        let best = self
            .window
            .iter()
            .copied()
            .fold((f64::INFINITY, offset), |b, x| if x.0 < b.0 { x } else { b })
            .1;
        Exchange {
            rtt_ns: rtt,
            offset_ns: best,
            one_way_state_ns: up - best,
            one_way_cmd_ns: down + best,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_sync_recovers_a_fixed_offset() {
        let mut c = ClockSync::default();
        // Controller clock ahead by 5 ms; 40 µs each way, 10 µs processing; one slow exchange.
        let offset = 5_000_000u64;
        let mut last = None;
        for i in 0..100u64 {
            let t1 = i * 1_000_000;
            let extra = if i == 50 { 400_000 } else { 0 };
            let t2 = t1 + 40_000 + extra + offset;
            let t3 = t2 + 10_000;
            let t4 = t3 - offset + 40_000;
            last = Some(c.exchange(t1, t2, t3, t4));
        }
        let x = last.unwrap();
        assert!((x.offset_ns - offset as f64).abs() < 1.0);
        assert!((x.rtt_ns - 80_000.0).abs() < 1.0);
        assert!((x.one_way_state_ns - 40_000.0).abs() < 1.0);
        assert!((x.one_way_cmd_ns - 40_000.0).abs() < 1.0);
    }

    #[test]
    fn unix_timestamps_give_delays_to_the_nanosecond() {
        // Today's Unix time in ns: as f64 its spacing is 256 ns, the delays must not be.
        let t1 = 1_797_500_000_123_456_789u64;
        let (t2, t3) = (t1 + 40_001, t1 + 40_001 + 9_999);
        let t4 = t3 + 39_997;
        let x = ClockSync::default().exchange(t1, t2, t3, t4);
        assert_eq!(x.rtt_ns, 79_998.0);
        assert_eq!(x.offset_ns, 2.0);
        assert_eq!((x.one_way_state_ns, x.one_way_cmd_ns), (39_999.0, 39_999.0));
    }
}
