//! The printed tables, and the `--json` report's types (from
//! [`slidewire_sweep::report`], where the one schema of every command's output is described).

use std::fmt::Write as _;

use slidewire_harness::pair::RecordingReport;
use slidewire_sim::metrics::Metrics;
use slidewire_sim::studies::RunReport;

pub use slidewire_sweep::report::{
    CellEntry, ReportCommand, RobotEntry, RunEntry, SCHEMA, ScenarioReport, UNKNOWN_RUN_NAME,
};

/// A whole report (the one shape of every command's `--json`), with the dashboard's recording
/// figures of a networked run.
pub type Report<N = ()> = slidewire_sweep::report::Report<N, RecordingReport>;

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or_else(|| "—".to_owned(), |x| format!("{x:.prec$}"))
}

/// The metrics table: rows are runs; columns IAE, ECI, AICE, settling time and max |τ| per
/// joint, and the fixed-time bound `T_r + T_s` beside the settling times.
pub fn metrics_table(runs: &[RunReport]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<18} {:>9} {:>9} | {:>8} {:>8} | {:>8} {:>8} | {:>7} {:>7} {:>8} | {:>8} {:>8}",
        "run",
        "IAE1 rad",
        "IAE2 rad",
        "ECI1 Nm",
        "ECI2 Nm",
        "AICE1",
        "AICE2",
        "ts1 s",
        "ts2 s",
        "Tr+Ts s",
        "max|τ1|",
        "max|τ2|"
    );
    let _ = writeln!(out, "{}", "-".repeat(132));
    for r in runs {
        let bound = r.fixed_time_bounds.map(|b| b.t_max_s);
        let _ = writeln!(
            out,
            "{:<18} {:>9.3e} {:>9.3e} | {:>8.3} {:>8.3} | {:>8.4} {:>8.4} | {:>7} {:>7} {:>8} | {:>8.1} {:>8.1}",
            r.name,
            r.iae[0],
            r.iae[1],
            r.eci[0],
            r.eci[1],
            r.aice[0],
            r.aice[1],
            opt(r.settling_time[0], 3),
            opt(r.settling_time[1], 3),
            opt(bound, 2),
            r.max_abs_tau[0],
            r.max_abs_tau[1],
        );
    }
    let _ = writeln!(
        out,
        "ts: first time after which |e_i| stays below {} rad; — = not settled.",
        runs.first().map_or(1e-3, |r| r.settling_tolerance_rad)
    );
    out
}

/// The fixed-time bounds of the proposed designs beside their measured settling times.
pub fn bounds_table(runs: &[RunReport]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<18} {:>8} {:>8} {:>8} {:>8} | {:>9} {:>9}  within Tr+Ts",
        "run", "Tr s", "Ts s", "Tr+Ts s", "Tas s", "ts1 s", "ts2 s"
    );
    for r in runs {
        let Some(b) = r.fixed_time_bounds else { continue };
        let within = r.settling_time.iter().all(|t| t.is_some_and(|t| t <= b.t_max_s));
        let _ = writeln!(
            out,
            "{:<18} {:>8.3} {:>8.3} {:>8.3} {:>8} | {:>9} {:>9}  {}",
            r.name,
            b.t_r_s,
            b.t_s_s,
            b.t_max_s,
            opt(b.t_as_s, 3),
            opt(r.settling_time[0], 3),
            opt(r.settling_time[1], 3),
            if within { "yes" } else { "no" },
        );
    }
    out
}

/// A short human summary of one run's metrics.
pub fn metrics_lines(m: &Metrics, name: &str) -> String {
    format!(
        "{name}: {} samples; IAE {:.4e} / {:.4e} rad, ECI {:.3} / {:.3} N·m, AICE {:.4} / {:.4} N·m, settling {} / {} s, max |τ| {:.1} / {:.1} N·m\n",
        m.samples,
        m.iae[0],
        m.iae[1],
        m.eci[0],
        m.eci[1],
        m.aice[0],
        m.aice[1],
        opt(m.settling_time[0], 3),
        opt(m.settling_time[1], 3),
        m.max_abs_tau[0],
        m.max_abs_tau[1],
    )
}

/// The network summary printed at the end of a run.
pub fn network_table(n: &slidewire_plant::agent::NetworkReport) -> String {
    let row = |name: &str, d: &slidewire_protocol::DelaySummary| {
        format!(
            "{name:<22} {:>8} {:>9.1} {:>9.1} {:>9.1} {:>9.1}\n",
            d.count, d.p50_us, d.p90_us, d.p99_us, d.max_us
        )
    };
    let mut out = format!(
        "{:<22} {:>8} {:>9} {:>9} {:>9} {:>9}\n",
        "delay (µs)", "count", "p50", "p90", "p99", "max"
    );
    out += &row("round trip", &n.rtt_us);
    out += &row("one way, state", &n.one_way_state_us);
    out += &row("one way, command", &n.one_way_cmd_us);
    if let Some(l) = &n.period_lateness_us {
        out += &row("period lateness", l);
    }
    out += &format!(
        "mode {}, run {}: {} states sent, {} commands received, {} missed, {} rejected ({}), {} dropped by injection, {} by the command queue\n",
        n.mode,
        n.run_id,
        n.messages_sent,
        n.messages_received,
        n.commands_missed,
        n.messages_rejected,
        n.rejected,
        n.injected_drops,
        n.command_queue_drops
    );
    out += &format!(
        "controllers bound {} time(s), unbound {} time(s), bound at the end: {}\n",
        n.controller_bindings,
        n.unbindings,
        n.bound_controller.as_deref().unwrap_or("none")
    );
    out += &format!(
        "deadline misses {}, late commands {}, lockstep timeouts {}, watchdog trips {}, safe-torque periods {}; {:.0} steps/s over {:.2} s\n",
        n.deadline_misses,
        n.late_commands,
        n.timeouts,
        n.watchdog_trips,
        n.safe_torque_periods,
        n.steps_per_s,
        n.wall_time_s
    );
    out
}
