//! The sweep's printed tables: one row per cell, one row per controller's margins.

use std::fmt::Write as _;

use crate::cell::CellResult;
use crate::criterion::Verdict;
use crate::margins::Margin;
use crate::run::SweepReport;

/// `samples` of `period_s` in ms, to the µs, without trailing zeros.
fn ms(samples: u64, period_s: f64) -> String {
    let text = format!("{:.3}", samples as f64 * period_s * 1e3);
    text.trim_end_matches('0').trim_end_matches('.').to_owned()
}

/// One row per cell: perturbation, IAE per joint, max ‖e‖ over the final window, verdict. A
/// cell cut short (diverged) has no IAE: it covers part of the run only.
pub fn cells_table(cells: &[CellResult], period_s: f64) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<18} {:>8} {:>9} {:>6} {:>7} {:>4} | {:>9} {:>9} | {:>10}  verdict",
        "run",
        "delay ms",
        "jitter ms",
        "loss",
        "misses",
        "seed",
        "IAE1 rad",
        "IAE2 rad",
        "max‖e‖ 2s"
    );
    let _ = writeln!(out, "{}", "-".repeat(118));
    for r in cells {
        let c = &r.cell;
        let full = !matches!(r.verdict, Verdict::Diverged { .. } | Verdict::PlantFailed { .. });
        let iae = |j: usize| if full { format!("{:.3e}", r.report.iae[j]) } else { "—".into() };
        let max_e = match &r.verdict {
            Verdict::Bounded { max_error_rad } | Verdict::OutsideBound { max_error_rad, .. } => {
                format!("{max_error_rad:.3e}")
            }
            _ => "—".into(),
        };
        let (delay, jitter) = if c.trace.is_some() {
            ("trace".to_owned(), "trace".to_owned())
        } else {
            (ms(c.delay, period_s), ms(c.jitter, period_s))
        };
        let _ = writeln!(
            out,
            "{:<18} {:>8} {:>9} {:>6} {:>7} {:>4} | {:>9} {:>9} | {:>10}  {}",
            r.cell.spec.name,
            delay,
            jitter,
            c.loss,
            c.misses.to_string(),
            c.seed.map_or_else(|| "—".into(), |s| s.to_string()),
            iae(0),
            iae(1),
            max_e,
            r.verdict.label(),
        );
    }
    out
}

fn margin_cell(m: &Margin, period_s: f64) -> String {
    let text = match m.search.value {
        _ if m.note.is_some() => "n/a".to_owned(),
        Some(v) if m.search.at_limit => format!("≥ {} ms", ms(v, period_s)),
        Some(v) => format!("{} ms", ms(v, period_s)),
        None => "none".into(),
    };
    if m.search.violations.is_empty() { text } else { format!("{text} (!)") }
}

/// One row per controller: the three margins, the runs they took, and the monotonicity check.
pub fn margins_table(sweep: &SweepReport) -> String {
    let p = sweep.period_s;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Margins ({}; bisection, limits {} / {} / {} samples):",
        sweep.criterion.text, sweep.limits.delay, sweep.limits.jitter, sweep.limits.misses
    );
    let _ = writeln!(
        out,
        "{:<18} {:>12} {:>18} {:>22} {:>6}  monotonicity vs grid",
        "run",
        "delay",
        format!("jitter at L={} ms", ms(sweep.jitter_at_samples, p)),
        format!("miss burst per {} ms", ms(sweep.miss_window, p)),
        "runs"
    );
    let _ = writeln!(out, "{}", "-".repeat(104));
    for m in &sweep.margins {
        let checked: usize =
            [&m.delay, &m.jitter, &m.misses].iter().map(|x| x.search.checked).sum();
        let violations: Vec<String> = [&m.delay, &m.jitter, &m.misses]
            .iter()
            .flat_map(|x| {
                x.search.violations.iter().map(move |(v, b)| {
                    format!("{:?} {} {}", x.kind, v, if *b { "bounded" } else { "unbounded" })
                })
            })
            .collect();
        let check = if violations.is_empty() {
            format!("ok ({checked} grid cells)")
        } else {
            format!("VIOLATED: {}", violations.join(", "))
        };
        let burst = match m.misses.search.value {
            Some(v) if m.misses.search.at_limit => format!("≥ {v} samples"),
            Some(v) => format!("{v} samples"),
            None => "none".into(),
        };
        let _ = writeln!(
            out,
            "{:<18} {:>12} {:>18} {:>22} {:>6}  {}",
            m.name,
            margin_cell(&m.delay, p),
            margin_cell(&m.jitter, p),
            burst,
            m.delay.runs + m.jitter.runs + m.misses.runs,
            check
        );
    }
    let notes: Vec<String> = sweep
        .margins
        .iter()
        .filter_map(|m| m.jitter.note.as_ref().map(|n| format!("{}: jitter margin {n}", m.name)))
        .collect();
    for n in notes {
        let _ = writeln!(out, "{n}");
    }
    let _ = writeln!(
        out,
        "jitter margin: largest J with delays uniform in [L, L + J] bounded for all {} seeds; ≥: still bounded at the search limit.",
        sweep.seeds
    );
    out
}
