//! The default layout of a slidewire recording, and the styles of its series, so that a file
//! opens ready to read: per robot, the arm, tracking (q vs q_d), errors, torques (commanded vs
//! applied), the sliding variable, the adaptive estimates, the compensator and the network
//! delays, with the run's events.

use rerun::RecordingStream;
use rerun::blueprint::{
    Blueprint, BlueprintActivation, ContainerLike, Grid, Horizontal, Spatial2DView, Tabs,
    TextLogView, TimePanel, TimeSeriesView, Vertical,
};

const BLUE: [u8; 3] = [31, 119, 180];
const ORANGE: [u8; 3] = [255, 127, 14];
const GREEN: [u8; 3] = [44, 160, 44];
const RED: [u8; 3] = [214, 39, 40];
const PURPLE: [u8; 3] = [148, 103, 189];
const GREY: [u8; 3] = [127, 127, 127];

/// Static names and colours of every scalar series of `robot` (joint 1 solid colours, joint 2
/// the companion colour; references grey).
pub fn log_series_styles(rec: &RecordingStream, robot: &str) -> rerun::RecordingStreamResult<()> {
    let style = |entity: String, name: String, color: [u8; 3]| {
        rec.log_static(entity, &rerun::SeriesLines::new().with_names([name]).with_colors([color]))
    };
    for j in 1..=2 {
        let (main, other) = if j == 1 { (BLUE, ORANGE) } else { (GREEN, RED) };
        for (signal, label, color) in [
            ("q", "q", main),
            ("q_ref", "q_d", GREY),
            ("qdot", "q̇", main),
            ("qdot_ref", "q̇_d", GREY),
            ("e", "e", main),
            ("edot", "ė", other),
            ("tau_cmd", "τ commanded", other),
            ("tau_applied", "τ applied", main),
        ] {
            style(format!("{robot}/joint_{j}/{signal}"), format!("{label}{j}"), color)?;
        }
        for (path, label) in
            [("sliding_s", "s"), ("zeta", "ζ"), ("tau_sa", "τ_sa"), ("delta_u", "Δu")]
        {
            style(format!("{robot}/controller/{path}/{j}"), format!("{label}{j}"), main)?;
        }
    }
    for (i, color) in [BLUE, ORANGE, GREEN].into_iter().enumerate() {
        style(format!("{robot}/controller/b_hat/{i}"), format!("b̂{i}"), color)?;
    }
    for (path, label, color) in [
        ("controller/zeta_norm", "‖ζ‖", PURPLE),
        ("controller/eta", "η", PURPLE),
        ("controller/compute_time_us", "compute µs", GREY),
        ("network/rtt_us", "round trip µs", BLUE),
        ("network/one_way_state_us", "one way state µs", GREEN),
        ("network/one_way_cmd_us", "one way command µs", ORANGE),
        ("network/clock_offset_us", "clock offset µs", GREY),
        ("plant/period_lateness_us", "period lateness µs", PURPLE),
        ("plant/watchdog_tripped", "watchdog tripped", RED),
        ("plant/deadline_misses", "deadline misses", RED),
        ("plant/late_commands", "late commands", ORANGE),
        ("plant/timeouts", "lockstep timeouts", RED),
        ("plant/rejected", "rejected commands", RED),
    ] {
        style(format!("{robot}/{path}"), label.to_owned(), color)?;
    }
    Ok(())
}

fn series(name: &str, robot: &str, contents: &[String]) -> ContainerLike {
    TimeSeriesView::new(name)
        .with_origin(format!("/{robot}"))
        .with_contents(contents.to_vec())
        .into()
}

fn both_joints(robot: &str, signals: &[&str]) -> Vec<String> {
    (1..=2).flat_map(|j| signals.iter().map(move |s| format!("/{robot}/joint_{j}/{s}"))).collect()
}

/// The layout of one robot.
fn robot_layout(robot: &str) -> ContainerLike {
    let arm =
        Spatial2DView::new(format!("{robot}: arm")).with_origin(format!("/{robot}/arm")).into();
    let events =
        TextLogView::new(format!("{robot}: events")).with_origin(format!("/{robot}/events")).into();
    let left = Vertical::new([arm, events]).with_row_shares([2.0, 1.0]);
    let plots = Grid::new([
        series("tracking q vs q_d (rad)", robot, &both_joints(robot, &["q", "q_ref"])),
        series("errors e (rad)", robot, &both_joints(robot, &["e"])),
        series(
            "torques: commanded vs applied (N·m)",
            robot,
            &both_joints(robot, &["tau_cmd", "tau_applied"]),
        ),
        series("sliding variable s", robot, &[format!("/{robot}/controller/sliding_s/**")]),
        series("adaptive estimates b̂", robot, &[format!("/{robot}/controller/b_hat/**")]),
        series(
            "compensator ζ",
            robot,
            &[format!("/{robot}/controller/zeta/**"), format!("/{robot}/controller/zeta_norm")],
        ),
        series("network delay (µs)", robot, &[format!("/{robot}/network/**")]),
        series("plant health", robot, &[format!("/{robot}/plant/**")]),
    ])
    .with_grid_columns(2);
    Horizontal::new([ContainerLike::from(left), ContainerLike::from(plots)])
        .with_column_shares([1.0, 2.0])
        .with_name(robot.to_owned())
        .into()
}

/// The blueprint for `robots` (one tab each).
pub fn blueprint(robots: &[String]) -> Blueprint {
    let tabs: Vec<ContainerLike> = robots.iter().map(|r| robot_layout(r)).collect();
    Blueprint::new(Tabs::new(tabs)).with_time_panel(TimePanel::new().with_timeline("sim_time"))
}

/// Sends the blueprint for `robots` as the recording's default (again when a robot appears).
pub fn send(rec: &RecordingStream, robots: &[String]) -> rerun::RecordingStreamResult<()> {
    blueprint(robots).send(rec, BlueprintActivation { make_active: true, make_default: true })
}
