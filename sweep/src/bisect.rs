//! Bisection for the largest value at which a predicate holds, on whole numbers in
//! `[0, limit]`.
//!
//! It assumes monotonicity: the predicate holds up to some value and fails above it (for a
//! margin: bounded up to the margin, unbounded beyond). The search cannot see a violation
//! between its probes; what it can do cheaply is compare the result with every fact already
//! known (the grid cells on the same axis): a known success above the result, or a known
//! failure at or below it, is reported as a violation rather than hidden.

use serde::Serialize;

/// The outcome of a search.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Search {
    /// The largest value found to hold; `None`: it fails at 0.
    pub value: Option<u64>,
    /// Upper limit of the search.
    pub limit: u64,
    /// It still holds at `limit`: the true value is `≥ limit`.
    pub at_limit: bool,
    /// Values probed by the search itself, in order, with their outcome.
    pub probes: Vec<(u64, bool)>,
    /// Known facts that contradict monotonicity around `value`.
    pub violations: Vec<(u64, bool)>,
    /// Known facts compared with the result.
    pub checked: usize,
}

/// The largest `x ∈ [0, limit]` with `holds(x)`, bisecting between known facts `known`
/// (`(x, holds(x))`, e.g. from a grid: they narrow the bracket). Without a known failure it
/// probes `limit` first. At most `⌈log2(limit + 1)⌉ + 2` probes. (Galloping up from the
/// grid instead cost more runs overall: the jitter margins lie far from any grid cell.)
pub fn largest_holding(
    limit: u64,
    known: &[(u64, bool)],
    mut holds: impl FnMut(u64) -> bool,
) -> Search {
    let known: Vec<(u64, bool)> = known.iter().copied().filter(|(x, _)| *x <= limit).collect();
    let mut probes = Vec::new();
    let mut probe = |x: u64, probes: &mut Vec<(u64, bool)>| {
        let h = holds(x);
        probes.push((x, h));
        h
    };
    // hi: the smallest known failure; lo: the largest known success below it.
    let mut hi = known.iter().filter(|(_, h)| !h).map(|(x, _)| *x).min();
    let mut lo =
        known.iter().filter(|(x, h)| *h && hi.is_none_or(|hi| *x < hi)).map(|(x, _)| *x).max();
    let value = 'search: {
        if lo.is_none() {
            if hi == Some(0) || !probe(0, &mut probes) {
                break 'search None;
            }
            lo = Some(0);
        }
        let mut lo = lo.unwrap_or(0);
        // No known failure: probe the limit (a success ends the search; a failure there
        // usually diverges, and ends, early).
        let mut hi = match hi.take() {
            Some(h) => h,
            None if lo == limit => break 'search Some(limit),
            None if probe(limit, &mut probes) => break 'search Some(limit),
            None => limit,
        };
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if probe(mid, &mut probes) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(lo)
    };
    let at_limit = value == Some(limit);
    let violations =
        known.iter().copied().filter(|(x, h)| *h != value.is_some_and(|v| *x <= v)).collect();
    Search { value, limit, at_limit, probes, violations, checked: known.len() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bisection_finds_every_threshold_of_a_monotone_predicate_exactly() {
        for limit in [0u64, 1, 2, 7, 100, 1000] {
            // threshold t: holds for x ≤ t; t = -1 encoded as None.
            for t in std::iter::once(None).chain((0..=limit + 2).map(Some)) {
                let holds = |x: u64| t.is_some_and(|t| x <= t);
                let s = largest_holding(limit, &[], holds);
                let expected = t.map(|t| t.min(limit));
                assert_eq!(s.value, expected, "limit {limit}, threshold {t:?}");
                assert_eq!(s.at_limit, t.is_some_and(|t| t >= limit));
                let bound = (limit + 1).next_power_of_two().trailing_zeros() as usize + 2;
                assert!(s.probes.len() <= bound, "{} probes for limit {limit}", s.probes.len());
                assert!(s.violations.is_empty());
                // Known facts consistent with the predicate give the same answer, sooner.
                let known: Vec<_> =
                    [0, limit / 3, limit / 2].iter().map(|&x| (x, holds(x))).collect();
                let k = largest_holding(limit, &known, holds);
                assert_eq!(k.value, expected);
                assert!(k.probes.len() <= s.probes.len());
                assert_eq!(k.checked, known.len());
            }
        }
    }

    #[test]
    fn a_known_fact_against_monotonicity_is_reported() {
        // Holds on [0, 4] and again at 9: a known success above the result.
        let holds = |x: u64| x <= 4 || x == 9;
        let s = largest_holding(20, &[(2, true), (6, false), (9, true)], holds);
        assert_eq!(s.value, Some(4), "bisected below the first known failure");
        assert_eq!(s.violations, [(9, true)]);
        let s = largest_holding(20, &[(3, false)], |x| x != 3);
        assert_eq!(s.value, Some(2));
        assert!(s.violations.is_empty(), "a failure that ends the bracket is consistent");
    }
}
