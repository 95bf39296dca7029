//! Delay percentiles: an HDR histogram with nanosecond resolution.

use slidewire_protocol::DelaySummary;

/// Delay percentiles accumulated in an HDR histogram (ns resolution, 3 significant digits).
#[derive(Clone, Debug)]
pub struct DelayHistogram {
    hist: Option<hdrhistogram::Histogram<u64>>,
}

impl Default for DelayHistogram {
    fn default() -> Self {
        Self { hist: hdrhistogram::Histogram::new_with_bounds(1, 60_000_000_000, 3).ok() }
    }
}

impl DelayHistogram {
    /// Adds a delay in ns (negative estimates count as 0).
    pub fn record_ns(&mut self, ns: f64) {
        if let Some(h) = &mut self.hist {
            let v = if ns.is_finite() { ns.max(1.0) as u64 } else { return };
            h.saturating_record(v);
        }
    }

    /// p50/p90/p99/max in µs.
    pub fn summary(&self) -> DelaySummary {
        match &self.hist {
            Some(h) if !h.is_empty() => DelaySummary {
                count: h.len(),
                p50_us: h.value_at_quantile(0.5) as f64 / 1e3,
                p90_us: h.value_at_quantile(0.9) as f64 / 1e3,
                p99_us: h.value_at_quantile(0.99) as f64 / 1e3,
                max_us: h.max() as f64 / 1e3,
            },
            _ => DelaySummary::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_histogram_percentiles() {
        let mut h = DelayHistogram::default();
        for us in 1..=1000 {
            h.record_ns(us as f64 * 1e3);
        }
        let s = h.summary();
        assert_eq!(s.count, 1000);
        assert!((s.p50_us - 500.0).abs() < 1.0, "{s:?}");
        assert!((s.p99_us - 990.0).abs() < 1.5, "{s:?}");
        assert!((s.max_us - 1000.0).abs() < 1.0, "{s:?}");
    }
}
