//! Link emulation for robustness tests: a fixed delay, a uniformly distributed jitter and a
//! loss probability, applied by an agent to one direction of its traffic. The kernel of the
//! machines we test on has no `netem`, so slidewire emulates the link itself.
//!
//! [`LinkEmulator`] is clock-agnostic: its time unit is whatever the caller counts in. The
//! lockstep loop counts control samples (a delay of `d` means the plant applies the command
//! computed from state `k − d`), the real-time loop counts nanoseconds of wall clock. Randomness
//! comes from seeded SplitMix64 generators, so a run is reproducible for a seed: one generator
//! per effect, and every message offered draws once from each effect that is on (a dropped
//! message too). Message `i` therefore gets the same jitter with or without loss, and the same
//! loss draw with or without jitter: sweep cells that differ in one effect are common-random-number
//! comparisons, as `slidewire link`'s stall and jitter streams are.
//!
//! Two more ways to perturb the command path, used by the offline robustness sweep (and the
//! trace replay by the lockstep plant too): [`MissPattern`] (periodic bursts of missed
//! commands) and [`DelayTrace`] (replaying which command a recorded run applied when).

use std::collections::VecDeque;
use std::time::Duration;

mod misses;
mod trace;

pub use misses::MissPattern;
pub use trace::{DelayTrace, FROM_K_COLUMN, TraceError, TraceReplay};

/// Delay, jitter and loss of one direction of one agent's traffic.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinkSpec {
    /// Fixed delay.
    pub delay: Span,
    /// Extra delay drawn uniformly from `[0, jitter]` per message.
    pub jitter: Span,
    /// Probability in `[0, 1]` that a message is dropped.
    pub loss: f64,
}

impl LinkSpec {
    /// Whether this link changes nothing.
    pub fn is_ideal(&self) -> bool {
        self.delay.is_zero() && self.jitter.is_zero() && self.loss == 0.0
    }

    /// Checks the loss probability.
    pub fn validate(&self) -> Result<(), String> {
        if (0.0..=1.0).contains(&self.loss) {
            Ok(())
        } else {
            Err(format!("loss probability {} is not in [0, 1]", self.loss))
        }
    }
}

/// A duration given either in wall-clock time or in control samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Span {
    /// Nothing.
    #[default]
    Zero,
    /// Wall-clock time.
    Time(Duration),
    /// A number of control samples.
    Samples(u64),
}

impl Span {
    /// Whether the span is empty.
    pub fn is_zero(&self) -> bool {
        match self {
            Self::Zero => true,
            Self::Time(d) => d.is_zero(),
            Self::Samples(n) => *n == 0,
        }
    }

    /// In control samples of `period`: a time is rounded to the nearest sample.
    pub fn samples(&self, period: Duration) -> u64 {
        match self {
            Self::Zero => 0,
            Self::Samples(n) => *n,
            Self::Time(d) if period.is_zero() => d.as_nanos().min(u128::from(u64::MAX)) as u64,
            Self::Time(d) => ((d.as_secs_f64() / period.as_secs_f64()).round()).max(0.0) as u64,
        }
    }

    /// In nanoseconds of wall clock, counting a sample as `period`.
    pub fn nanos(&self, period: Duration) -> u64 {
        let ns = match self {
            Self::Zero => 0,
            Self::Time(d) => d.as_nanos(),
            Self::Samples(n) => period.as_nanos() * u128::from(*n),
        };
        ns.min(u128::from(u64::MAX)) as u64
    }
}

impl std::fmt::Display for Span {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Zero => f.write_str("0"),
            Self::Time(d) => write!(f, "{d:?}"),
            Self::Samples(n) => write!(f, "{n} samples"),
        }
    }
}

/// The longest span [`parse_span`] accepts as a time: one hour (delays, jitters, timeouts and
/// flush periods are all far below it; anything longer is a typo, and would overflow the
/// nanosecond clocks downstream).
pub const MAX_SPAN: Duration = Duration::from_secs(3600);
/// The longest span [`parse_span`] accepts in samples: an hour at 1 kHz.
pub const MAX_SPAN_SAMPLES: u64 = 3_600_000;

/// Parses a span: `5ms`, `250us`, `1.5s`, `800ns`, `3samples` (or `3`: samples), `0`; at most
/// [`MAX_SPAN`] or [`MAX_SPAN_SAMPLES`]. Never panics: every refusal is an error message that
/// says what to write instead.
pub fn parse_span(text: &str) -> Result<Span, String> {
    let t = text.trim();
    let err = || {
        format!(
            "cannot read `{text}` as a delay: use e.g. `5ms`, `250us`, `1.5s`, `800ns` or `3samples`"
        )
    };
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let value: f64 = num.parse().map_err(|_| err())?;
    if !(value.is_finite() && value >= 0.0) {
        return Err(err());
    }
    let secs = match unit.trim() {
        "" | "samples" | "sample" => {
            if value.fract() != 0.0 {
                return Err(format!("`{text}`: a number of samples must be whole"));
            }
            if value > MAX_SPAN_SAMPLES as f64 {
                return Err(format!(
                    "`{text}` is more than the {MAX_SPAN_SAMPLES} samples a delay or timeout may be"
                ));
            }
            return Ok(if value == 0.0 { Span::Zero } else { Span::Samples(value as u64) });
        }
        "s" => value,
        "ms" => value * 1e-3,
        "us" | "µs" => value * 1e-6,
        "ns" => value * 1e-9,
        _ => return Err(err()),
    };
    if secs > MAX_SPAN.as_secs_f64() {
        return Err(format!("`{text}` is longer than the {MAX_SPAN:?} a delay or timeout may be"));
    }
    match Duration::try_from_secs_f64(secs) {
        Ok(d) if d.is_zero() => Ok(Span::Zero),
        Ok(d) => Ok(Span::Time(d)),
        Err(_) => Err(err()),
    }
}

/// Parses a wall-clock time: what [`parse_span`] reads (`5ms`, `250us`, `1.5s`, `0`), without
/// its sample counts. The one parser of every `--…` duration flag (timeouts, waits, flush
/// periods, the link's delays).
pub fn parse_time(text: &str) -> Result<Duration, String> {
    match parse_span(text)? {
        Span::Zero => Ok(Duration::ZERO),
        Span::Time(d) => Ok(d),
        Span::Samples(_) => Err(format!("`{text}`: give a time with a unit, e.g. 5ms or 20ms")),
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny, fast, seedable generator. Deterministic across
/// platforms and releases, which is all emulation needs.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[0, n]`.
    pub fn up_to(&mut self, n: u64) -> u64 {
        if n == 0 { 0 } else { self.next_u64() % (n + 1) }
    }
}

/// Derives independent seeds for the streams of one run from the user's `--seed`.
pub fn stream_seed(seed: u64, stream: &str) -> u64 {
    // FNV-1a of the stream name, mixed with the seed.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in stream.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    SplitMix64::new(seed ^ h).next_u64()
}

/// What happened to a message given to the emulator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Admission {
    /// Dropped (loss).
    Dropped,
    /// Will be delivered at this time.
    Due(u64),
}

/// One direction of an emulated link: messages go in with the current time and come out when
/// due, in due-time order (jitter can reorder them).
#[derive(Clone, Debug)]
pub struct LinkEmulator<T> {
    delay: u64,
    jitter: u64,
    loss: f64,
    /// Jitter draws: the run's seed itself (so jitter-only results of earlier releases stand).
    jitter_rng: SplitMix64,
    /// Loss draws: `stream_seed(seed, "loss")`.
    loss_rng: SplitMix64,
    seq: u64,
    queue: VecDeque<(u64, u64, T)>,
    dropped: u64,
}

impl<T> LinkEmulator<T> {
    /// An emulator with `delay` and `jitter` in the caller's time unit; its jitter draws from
    /// `seed`'s generator, its loss draws from `stream_seed(seed, "loss")`'s.
    pub fn new(delay: u64, jitter: u64, loss: f64, seed: u64) -> Self {
        Self {
            delay,
            jitter,
            loss,
            jitter_rng: SplitMix64::new(seed),
            loss_rng: SplitMix64::new(stream_seed(seed, "loss")),
            seq: 0,
            queue: VecDeque::new(),
            dropped: 0,
        }
    }

    /// An emulator for `spec` counting control samples of `period`.
    pub fn in_samples(spec: &LinkSpec, period: Duration, seed: u64) -> Self {
        Self::new(spec.delay.samples(period), spec.jitter.samples(period), spec.loss, seed)
    }

    /// One emulator counting control samples for two links in series (for example an agent's
    /// inbound and outbound emulation applied at one point): delays and jitters add, losses
    /// compound.
    pub fn in_samples_series(a: &LinkSpec, b: &LinkSpec, period: Duration, seed: u64) -> Self {
        Self::new(
            a.delay.samples(period) + b.delay.samples(period),
            a.jitter.samples(period) + b.jitter.samples(period),
            1.0 - (1.0 - a.loss) * (1.0 - b.loss),
            seed,
        )
    }

    /// An emulator for `spec` counting nanoseconds (a sample counts as `period`).
    pub fn in_nanos(spec: &LinkSpec, period: Duration, seed: u64) -> Self {
        Self::new(spec.delay.nanos(period), spec.jitter.nanos(period), spec.loss, seed)
    }

    /// Whether messages pass straight through (no delay, jitter or loss).
    pub fn is_ideal(&self) -> bool {
        self.delay == 0 && self.jitter == 0 && self.loss == 0.0
    }

    /// Offers `msg` at time `now`. Draws once from each effect that is on, whatever the outcome.
    pub fn push(&mut self, now: u64, msg: T) -> Admission {
        let lost = self.loss > 0.0 && self.loss_rng.next_f64() < self.loss;
        let jitter = self.jitter_rng.up_to(self.jitter);
        if lost {
            self.dropped += 1;
            return Admission::Dropped;
        }
        let due = now.saturating_add(self.delay).saturating_add(jitter);
        let seq = self.seq;
        self.seq += 1;
        let at =
            self.queue.iter().rposition(|(d, s, _)| (*d, *s) <= (due, seq)).map_or(0, |i| i + 1);
        self.queue.insert(at, (due, seq, msg));
        Admission::Due(due)
    }

    /// The earliest message due at or before `now`.
    pub fn pop_due(&mut self, now: u64) -> Option<T> {
        if self.queue.front().is_some_and(|(due, _, _)| *due <= now) {
            self.queue.pop_front().map(|(_, _, m)| m)
        } else {
            None
        }
    }

    /// When the next message is due.
    pub fn next_due(&self) -> Option<u64> {
        self.queue.front().map(|(due, _, _)| *due)
    }

    /// Messages in flight.
    pub fn in_flight(&self) -> usize {
        self.queue.len()
    }

    /// Messages dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fixed_delay_shifts_by_exactly_d() {
        let mut link = LinkEmulator::new(3, 0, 0.0, 1);
        let mut out = Vec::new();
        for k in 0..10u64 {
            assert_eq!(link.push(k, k), Admission::Due(k + 3));
            out.push(link.pop_due(k));
            assert_eq!(link.pop_due(k), None, "one message per tick");
        }
        assert_eq!(
            out,
            [None, None, None, Some(0), Some(1), Some(2), Some(3), Some(4), Some(5), Some(6)]
        );
    }

    #[test]
    fn loss_and_jitter_are_deterministic_for_a_seed_and_roughly_right() {
        let run = |seed| {
            let mut link = LinkEmulator::new(1_000, 500, 0.1, seed);
            let mut delivered = Vec::new();
            for t in 0..10_000u64 {
                let _ = link.push(t * 100, t);
                while let Some(m) = link.pop_due(t * 100) {
                    delivered.push(m);
                }
            }
            (delivered, link.dropped())
        };
        let (a, dropped) = run(7);
        assert_eq!(run(7), (a.clone(), dropped));
        assert_ne!(run(8).0, a);
        assert!((850..1150).contains(&dropped), "dropped {dropped} of 10000 at p = 0.1");
        // Jitter larger than the send interval reorders some messages.
        assert!(a.windows(2).any(|w| w[1] < w[0]));
    }

    /// The due times a link gives messages `0..n` sent one per 100 time units (`None`: lost).
    fn dues(delay: u64, jitter: u64, loss: f64, seed: u64, n: u64) -> Vec<Option<u64>> {
        let mut link = LinkEmulator::new(delay, jitter, loss, seed);
        (0..n)
            .map(|i| match link.push(i * 100, i) {
                Admission::Due(at) => Some(at - i * 100),
                Admission::Dropped => None,
            })
            .collect()
    }

    #[test]
    fn each_effect_draws_from_its_own_stream_for_common_random_numbers() {
        let n = 5_000;
        let jitter_only = dues(1_000, 500, 0.0, 11, n);
        let loss_only = dues(1_000, 0, 0.2, 11, n);
        let both = dues(1_000, 500, 0.2, 11, n);
        let lost = both.iter().filter(|d| d.is_none()).count();
        assert!((800..1200).contains(&lost), "lost {lost} of {n} at p = 0.2");
        for i in 0..n as usize {
            // Adding loss drops messages but moves no survivor's jitter ...
            if both[i].is_some() {
                assert_eq!(both[i], jitter_only[i], "message {i}: jitter changed by loss");
            }
            // ... and adding jitter loses exactly the same messages.
            assert_eq!(both[i].is_none(), loss_only[i].is_none(), "message {i}: loss moved");
        }
        // The jitter stream is the seed's own generator: jitter-only runs are as they were.
        let mut rng = SplitMix64::new(11);
        let expected: Vec<_> = (0..n).map(|_| Some(1_000 + rng.up_to(500))).collect();
        assert_eq!(jitter_only, expected);
    }

    #[test]
    fn spans_parse_and_convert() {
        let ms = Duration::from_millis(1);
        assert_eq!(parse_span("5ms").unwrap(), Span::Time(Duration::from_millis(5)));
        assert_eq!(parse_span("250us").unwrap().nanos(ms), 250_000);
        assert_eq!(parse_span("3samples").unwrap(), Span::Samples(3));
        assert_eq!(parse_span("2").unwrap().nanos(ms), 2_000_000);
        assert_eq!(parse_span("0").unwrap(), Span::Zero);
        assert_eq!(parse_span("5ms").unwrap().samples(ms), 5);
        assert_eq!(parse_span("1.5s").unwrap().samples(ms), 1500);
        for bad in ["fast", "5 parsecs", "-1ms", "1.5samples", "", "1e3ms", "NaNs", "..5ms"] {
            assert!(parse_span(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn absurd_spans_are_errors_not_panics() {
        // Values that once panicked or aborted further down (Duration overflow, u64 overflow).
        for absurd in [
            "99999999999999999999s",
            "18446744073709551615",
            "18446744073709551616samples",
            "1.8e19",
            "3601s",
            "3600001samples",
            "99999999999999999999999999999999999999999ns",
        ] {
            let e = parse_span(absurd).expect_err(absurd);
            assert!(e.contains(absurd), "the message names the value: {e}");
        }
        assert_eq!(parse_span("3600s").unwrap(), Span::Time(MAX_SPAN));
        assert_eq!(parse_span("3600000").unwrap(), Span::Samples(MAX_SPAN_SAMPLES));
    }

    #[test]
    fn links_in_series_add_delays_and_compound_losses() {
        let a = LinkSpec { delay: Span::Samples(2), jitter: Span::Zero, loss: 0.1 };
        let b = LinkSpec {
            delay: Span::Time(Duration::from_millis(3)),
            jitter: Span::Samples(1),
            loss: 0.5,
        };
        let link = LinkEmulator::<()>::in_samples_series(&a, &b, Duration::from_millis(1), 0);
        assert_eq!((link.delay, link.jitter), (5, 1));
        assert!((link.loss - 0.55).abs() < 1e-12);
        assert!(LinkSpec::default().is_ideal());
    }

    #[test]
    fn stream_seeds_differ_per_stream() {
        assert_ne!(stream_seed(7, "plant/in"), stream_seed(7, "controller/in"));
        assert_eq!(stream_seed(7, "plant/in"), stream_seed(7, "plant/in"));
    }
}
