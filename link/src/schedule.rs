//! When each chunk of one direction leaves the link: the pure core of the emulator (no clock, no
//! I/O). Times are offsets from an origin the caller chooses (the relay uses the link's start).
//!
//! For chunk `i` of `n_i` bytes arriving at `a_i` (the notation of the module doc of
//! [`super`]):
//!
//! ```text
//! f_i = max(a_i, f_{i−1}) + 8·n_i / R                  serialisation (R = ∞: f_i = a_i)
//! r_i = max(r_{i−1}, f_i + d + j_i) + s_i              release
//! j_i ~ U[0, J] (whole nanoseconds),   s_i = S with probability P, else 0
//! ```
//!
//! Jitter and stall draws come from two generators of their own, so the stall sequence of a
//! seed does not depend on whether jitter is on, and the reverse.

use std::time::Duration;

use slidewire_protocol::inject::SplitMix64;

use crate::config::{Direction, Rate};

/// The release times of one direction of one connection.
#[derive(Clone, Debug)]
pub struct Schedule {
    delay: Duration,
    jitter_ns: u64,
    rate: Rate,
    stall_probability: f64,
    stall: Duration,
    jitter_rng: SplitMix64,
    stall_rng: SplitMix64,
    serialised_until: Duration,
    released_until: Duration,
}

/// When one chunk leaves, and whether it was held by a stall.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Release {
    /// Release time `r_i` (same origin as the arrival).
    pub at: Duration,
    /// Whether this chunk drew a stall (`s_i = S`).
    pub stalled: bool,
}

impl Schedule {
    /// The schedule of `direction`, its jitter drawn from `jitter_seed` and its stalls from
    /// `stall_seed`.
    pub fn new(direction: &Direction, jitter_seed: u64, stall_seed: u64) -> Self {
        Self {
            delay: direction.delay,
            jitter_ns: u64::try_from(direction.jitter.as_nanos()).unwrap_or(u64::MAX),
            rate: direction.rate,
            stall_probability: direction.stall.probability,
            stall: direction.stall.duration,
            jitter_rng: SplitMix64::new(jitter_seed),
            stall_rng: SplitMix64::new(stall_seed),
            serialised_until: Duration::ZERO,
            released_until: Duration::ZERO,
        }
    }

    /// Whether every chunk leaves as it arrives (no delay, jitter, rate or stall).
    pub fn is_ideal(&self) -> bool {
        self.delay.is_zero()
            && self.jitter_ns == 0
            && self.rate == Rate::Unlimited
            && (self.stall_probability == 0.0 || self.stall.is_zero())
    }

    /// The release of a chunk of `bytes` arriving at `arrival`. Arrivals must not go backwards
    /// (the relay stamps them in reading order with a monotonic clock).
    pub fn release(&mut self, arrival: Duration, bytes: usize) -> Release {
        let serialised = arrival.max(self.serialised_until) + self.rate.serialisation(bytes);
        self.serialised_until = serialised;
        let jitter = Duration::from_nanos(if self.jitter_ns == 0 {
            0
        } else {
            self.jitter_rng.up_to(self.jitter_ns)
        });
        let stalled = self.stall_probability > 0.0
            && !self.stall.is_zero()
            && self.stall_rng.next_f64() < self.stall_probability;
        let held = if stalled { self.stall } else { Duration::ZERO };
        let at = self.released_until.max(serialised + self.delay + jitter) + held;
        self.released_until = at;
        Release { at, stalled }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::config::Stall;

    const MS: Duration = Duration::from_millis(1);

    fn direction(delay: Duration, jitter: Duration, rate: Rate, stall: Stall) -> Direction {
        Direction { delay, jitter, rate, stall }
    }

    #[test]
    fn a_fixed_delay_shifts_every_chunk_by_exactly_the_delay() {
        let mut s =
            Schedule::new(&direction(5 * MS, Duration::ZERO, Rate::Unlimited, Stall::NONE), 1, 2);
        for k in 0..100u32 {
            let a = k * 3 * MS / 7;
            assert_eq!(s.release(a, 100), Release { at: a + 5 * MS, stalled: false });
        }
    }

    #[test]
    fn sparse_chunks_get_a_uniform_jitter_and_dense_ones_keep_their_order() {
        let d = 20 * MS;
        let j = 4 * MS;
        // Sparse (gaps longer than the jitter): r − a = d + U[0, J], mean d + J/2.
        let mut s = Schedule::new(&direction(d, j, Rate::Unlimited, Stall::NONE), 7, 8);
        let n = 10_000u32;
        let mut sum = Duration::ZERO;
        for k in 0..n {
            let a = k * 10 * MS;
            let r = s.release(a, 64).at - a;
            assert!(r >= d && r <= d + j, "{r:?}");
            sum += r - d;
        }
        let mean_ms = (sum / n).as_secs_f64() * 1e3;
        assert!((mean_ms - 2.0).abs() < 0.05, "mean jitter {mean_ms} ms");
        // Dense (all at once): releases never go backwards, and the delay of chunk i is d plus
        // the largest of i + 1 uniform draws, so it creeps towards d + J.
        let mut s = Schedule::new(&direction(d, j, Rate::Unlimited, Stall::NONE), 7, 8);
        let mut last = Duration::ZERO;
        for _ in 0..1000 {
            let r = s.release(Duration::ZERO, 64).at;
            assert!(r >= last && r >= d && r <= d + j);
            last = r;
        }
        assert!(last > d + j * 99 / 100, "the max of 1000 draws is near J: {last:?}");
    }

    #[test]
    fn a_rate_serialises_back_to_back_chunks() {
        // 10 Mbit/s: 1250 bytes take exactly 1 ms.
        let rate = Rate::BitsPerSecond(10_000_000);
        let mut s = Schedule::new(&direction(2 * MS, Duration::ZERO, rate, Stall::NONE), 1, 2);
        for k in 1..=50u32 {
            assert_eq!(s.release(Duration::ZERO, 1250).at, k * MS + 2 * MS);
        }
        // After an idle gap the wire is free again: only the chunk's own serialisation counts.
        assert_eq!(s.release(100 * MS, 1250).at, 103 * MS);
        // Never faster than the rate: a single byte rounds up to a whole nanosecond.
        assert_eq!(Rate::BitsPerSecond(3).serialisation(1), Duration::from_nanos(2_666_666_667));
    }

    #[test]
    fn stalls_are_seeded_hold_the_chunks_behind_them_and_have_the_drawn_frequency() {
        let stall = Stall { probability: 0.01, duration: 200 * MS };
        let dir = direction(MS, Duration::ZERO, Rate::Unlimited, stall);
        let run = |seed: u64| {
            let mut s = Schedule::new(&dir, 0, seed);
            (0..100_000u32).map(|k| s.release(k * MS, 10)).collect::<Vec<_>>()
        };
        let a = run(7);
        assert_eq!(a, run(7), "same seed, same releases");
        let stalls = a.iter().filter(|r| r.stalled).count();
        // Binomial(1e5, 0.01): mean 1000, sd 31.5; ±5 sd.
        assert!((843..=1157).contains(&stalls), "{stalls} stalls");
        let first = a.iter().position(|r| r.stalled).unwrap();
        assert!(a[first].at >= first as u32 * MS + MS + 200 * MS);
        assert!(a[first + 1].at >= a[first].at, "the next chunk waits behind the stalled one");
        let none = Stall { probability: 0.0, duration: 200 * MS };
        let mut s = Schedule::new(&direction(MS, MS, Rate::Unlimited, none), 0, 7);
        assert!((0..10_000u32).all(|k| !s.release(k * MS, 10).stalled));
    }

    #[test]
    fn jitter_and_stalls_draw_from_separate_streams() {
        let stall = Stall { probability: 0.1, duration: 50 * MS };
        let stalls = |jitter: Duration| {
            let mut s = Schedule::new(&direction(MS, jitter, Rate::Unlimited, stall), 3, 4);
            (0..1000u32).map(|k| s.release(k * 100 * MS, 10).stalled).collect::<Vec<_>>()
        };
        assert_eq!(stalls(Duration::ZERO), stalls(5 * MS));
    }
}
