//! Wall time of the default `slidewire sweep` (six controllers, delays 0, 1, 2, 5, 10, 20 ms,
//! margins bisected, default seeds): a bench binary, not a timed test. Prints the wall time,
//! the runs and runs per second, and the offline cost of one sample. Run it alone: another
//! build on the machine skews it.
//!
//! `cargo bench --workspace --bench sweep`

#![allow(clippy::unwrap_used, clippy::expect_used)] // a benchmark may unwrap

use std::time::Instant;

use slidewire::sweep::{SweepOptions, SweepRun, run_sweep};

/// User + system CPU time of this process, s (Linux `/proc/self/stat`, clock ticks of 10 ms).
fn cpu_time_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name: utime and stime are the 12th and 13th.
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

fn main() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let opts = SweepOptions::default();
    println!("load average before: {}", load_average());
    let cpu0 = cpu_time_s();
    let started = Instant::now();
    let SweepRun { cells, report, scenario, .. } = run_sweep(&opts).unwrap();
    let wall = started.elapsed().as_secs_f64();
    let cpu = cpu_time_s().zip(cpu0).map(|(b, a)| b - a);
    let runs = report.runs as f64;
    println!(
        "default sweep: {} cells + {} margin searches, {} runs in {wall:.2} s on {cores} cores: {:.1} runs/s",
        cells.len(),
        report.margins.len() * 3,
        report.runs,
        runs / wall
    );
    if let Some(cpu) = cpu {
        println!(
            "  CPU time {cpu:.2} s ({:.1} µs per sample run): {:.1} s of wall time on {cores} idle cores",
            cpu / (runs * scenario.samples() as f64) * 1e6,
            cpu / cores as f64
        );
    }
    println!("load average after: {}", load_average());
    println!("  budget 20 s: {}", if wall <= 20.0 { "met" } else { "MISSED" });
}
