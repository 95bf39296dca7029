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

/// Static names and colours of every scalar series of `robot` (joint 1 blue, joint 2 orange;
/// references dashed-grey tones).
pub fn log_series_styles(rec: &RecordingStream, robot: &str) -> rerun::RecordingStreamResult<()> {
    let style = |path: &str, names: &[&str], colors: &[[u8; 3]]| {
        rec.log_static(
            format!("{robot}/{path}"),
            &rerun::SeriesLines::new()
                .with_names(names.iter().copied())
                .with_colors(colors.iter().copied()),
        )
    };
    let joints = [BLUE, ORANGE];
    let refs = [GREY, [90, 90, 90]];
    style("joints/q", &["q1", "q2"], &joints)?;
    style("joints/q_ref", &["q_d1", "q_d2"], &refs)?;
    style("joints/qdot", &["q̇1", "q̇2"], &joints)?;
    style("joints/qdot_ref", &["q̇_d1", "q̇_d2"], &refs)?;
    style("joints/e", &["e1", "e2"], &joints)?;
    style("joints/edot", &["ė1", "ė2"], &joints)?;
    style("joints/tau_cmd", &["τ1 commanded", "τ2 commanded"], &[GREEN, RED])?;
    style("joints/tau_applied", &["τ1 applied", "τ2 applied"], &joints)?;
    style("controller/s", &["s1", "s2"], &joints)?;
    style("controller/b_hat", &["b̂0", "b̂1", "b̂2"], &[BLUE, ORANGE, GREEN])?;
    style("controller/zeta", &["ζ1", "ζ2", "‖ζ‖"], &[BLUE, ORANGE, PURPLE])?;
    style("controller/tau_sa", &["τ_sa1", "τ_sa2"], &joints)?;
    style("controller/delta_u", &["Δu1", "Δu2"], &joints)?;
    style("controller/eta", &["η"], &[PURPLE])?;
    style("controller/compute_time_us", &["compute µs"], &[GREY])?;
    style(
        "network/delay_us",
        &["round trip", "one way state", "one way command"],
        &[BLUE, GREEN, ORANGE],
    )?;
    style("network/clock_offset_us", &["clock offset"], &[GREY])?;
    style("plant/period_lateness_us", &["period lateness"], &[PURPLE])?;
    style(
        "plant/status",
        &[
            "watchdog tripped",
            "deadline misses",
            "late commands",
            "lockstep timeouts",
            "rejected commands",
        ],
        &[RED, PURPLE, ORANGE, GREY, GREEN],
    )
}

fn series(name: &str, robot: &str, contents: &[String]) -> ContainerLike {
    TimeSeriesView::new(name)
        .with_origin(format!("/{robot}"))
        .with_contents(contents.to_vec())
        .into()
}

fn entities(robot: &str, paths: &[&str]) -> Vec<String> {
    paths.iter().map(|p| format!("/{robot}/{p}")).collect()
}

/// The layout of one robot.
fn robot_layout(robot: &str) -> ContainerLike {
    let arm =
        Spatial2DView::new(format!("{robot}: arm")).with_origin(format!("/{robot}/arm")).into();
    let events =
        TextLogView::new(format!("{robot}: events")).with_origin(format!("/{robot}/events")).into();
    let left = Vertical::new([arm, events]).with_row_shares([2.0, 1.0]);
    let plots = Grid::new([
        series("tracking q vs q_d (rad)", robot, &entities(robot, &["joints/q", "joints/q_ref"])),
        series("errors e (rad)", robot, &entities(robot, &["joints/e"])),
        series(
            "torques: commanded vs applied (N·m)",
            robot,
            &entities(robot, &["joints/tau_cmd", "joints/tau_applied"]),
        ),
        series("sliding variable s", robot, &entities(robot, &["controller/s"])),
        series("adaptive estimates b̂", robot, &entities(robot, &["controller/b_hat"])),
        series("compensator ζ", robot, &entities(robot, &["controller/zeta"])),
        series("network delay (µs)", robot, &entities(robot, &["network/delay_us"])),
        series(
            "plant health",
            robot,
            &entities(robot, &["plant/status", "plant/period_lateness_us"]),
        ),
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
