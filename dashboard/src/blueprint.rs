//! The default layout of a slidewire recording, and the styles of its series, so that a file
//! opens ready to read. Per robot (one tab each):
//!
//! | row | views |
//! |---|---|
//! | top | the arm (framed to its reach, ±1.1·(l1 + l2)), the phase planes (e1, ė1) and (e2, ė2) with the surface s_i = 0 and the trajectory up to the time cursor |
//! | bottom | tracking (q vs q_d), errors, applied torque, commanded torque (both with a y range around the actuator limit when the run has one), s, b̂, ζ, network delay, plant health, events |
//!
//! The Rust SDK's blueprint builder has no view properties for 2D and time-series views (visual
//! bounds, axis ranges, visible time ranges), so the blueprint is written here with Rerun's
//! blueprint archetypes, as the Python SDK writes it: containers and views under
//! `container/<id>` and `view/<id>`, each view property under `view/<id>/<archetype>`.
//! The time panel opens collapsed (its time bar only) on `sim_time`, following the end of the
//! data; the blueprint and selection panels open collapsed.

use rerun::RecordingStream;
use rerun::blueprint::components::{
    ColumnShare, ContainerKind, GridColumns, IncludedContent, PanelState, PlayState,
    QueryExpression, RootContainer, RowShare, TimelineName, ViewClass,
};
use rerun::datatypes::{Range1D, Range2D, TimeRange, TimeRangeBoundary, VisibleTimeRange};
use rerun::external::re_log_types::{BlueprintActivationCommand, LogMsg, RecordingId};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, PanelBlueprint, ScalarAxis, TimePanelBlueprint, ViewBlueprint,
    ViewContents, ViewportBlueprint, VisibleTimeRanges, VisualBounds2D,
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

/// What a robot's views are framed by, from its run descriptions.
#[derive(Clone, Debug, PartialEq)]
pub struct Framing {
    /// Link lengths (the arm view shows ±1.1·(l1 + l2)), m.
    pub links_m: [f64; 2],
    /// The actuator limit of eq. (3), if the run has one (the torque views' y range), N·m.
    pub torque_limit_nm: Option<f64>,
}

/// The arm view's half width over the arm's reach `l1 + l2`.
pub const ARM_MARGIN: f64 = 1.1;

/// The applied-torque view's half range over the actuator limit.
pub const APPLIED_TORQUE_MARGIN: f64 = 1.2;

/// The commanded-torque view's half range over the actuator limit (commands beyond the limit
/// stay visible up to this, the first samples' spike does not flatten the rest).
pub const COMMANDED_TORQUE_MARGIN: f64 = 3.0;

/// A view property: an archetype logged under `view/<id>/<name>`.
enum Property {
    /// `VisualBounds2D` of a 2D view: x and y ranges.
    Bounds([f64; 2], [f64; 2]),
    /// `ScalarAxis` of a time-series view: the default y range.
    YRange([f64; 2]),
    /// `VisibleTimeRanges` of a view: everything from the start up to the time cursor, on
    /// every timeline.
    History,
}

/// One view of the layout.
struct View {
    class: &'static str,
    name: String,
    origin: String,
    contents: Vec<String>,
    properties: Vec<Property>,
}

/// A container or a view.
enum Node {
    View(View),
    Container {
        kind: ContainerKind,
        name: Option<String>,
        children: Vec<Node>,
        column_shares: Vec<f32>,
        row_shares: Vec<f32>,
        grid_columns: Option<u32>,
    },
}

impl Node {
    fn container(kind: ContainerKind, children: Vec<Node>) -> Self {
        Self::Container {
            kind,
            name: None,
            children,
            column_shares: Vec::new(),
            row_shares: Vec::new(),
            grid_columns: None,
        }
    }

    fn series(robot: &str, name: &str, paths: &[&str], y_range: Option<[f64; 2]>) -> Self {
        Self::View(View {
            class: "TimeSeries",
            name: name.to_owned(),
            origin: format!("/{robot}"),
            contents: paths.iter().map(|p| format!("/{robot}/{p}")).collect(),
            properties: y_range.map(Property::YRange).into_iter().collect(),
        })
    }
}

/// A blueprint id (a version-4-shaped UUID) derived from `key`, the node's place in the layout,
/// so that the same layout always has the same ids.
fn id_for(key: &str) -> [u8; 16] {
    let hash = |seed: u64| {
        key.bytes().fold(seed, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
    };
    let mut bytes = [0; 16];
    bytes[..8].copy_from_slice(&hash(0xcbf2_9ce4_8422_2325).to_be_bytes());
    bytes[8..].copy_from_slice(&hash(0x8422_2325_cbf2_9ce4).to_be_bytes());
    bytes[6] = (bytes[6] & 0x0f) | 0x40;
    bytes[8] = (bytes[8] & 0x3f) | 0x80;
    bytes
}

/// An id in its text form, as blueprint paths carry it.
fn id_text(id: &[u8; 16]) -> String {
    let hex: String = id.iter().map(|b| format!("{b:02x}")).collect();
    format!("{}-{}-{}-{}-{}", &hex[..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..])
}

/// The layout of one robot.
fn robot_layout(robot: &str, framing: &Framing) -> Node {
    let reach = (framing.links_m[0] + framing.links_m[1]).abs() * ARM_MARGIN;
    let arm = Node::View(View {
        class: "2D",
        name: format!("{robot}: arm"),
        origin: format!("/{robot}/arm"),
        contents: vec!["$origin/**".to_owned()],
        properties: vec![Property::Bounds([-reach, reach], [-reach, reach])],
    });
    let phase = |joint: usize| {
        Node::View(View {
            class: "2D",
            name: format!("{robot}: phase plane (e{joint}, ė{joint}), s{joint} = 0"),
            origin: format!("/{robot}/phase/joint{joint}"),
            contents: vec!["$origin/**".to_owned()],
            properties: vec![Property::History],
        })
    };
    let events = Node::View(View {
        class: "TextLog",
        name: format!("{robot}: events"),
        origin: format!("/{robot}/events"),
        contents: vec!["$origin/**".to_owned()],
        properties: Vec::new(),
    });
    let torque_range = |margin: f64| framing.torque_limit_nm.map(|l| [-l * margin, l * margin]);
    let plots = vec![
        Node::series(robot, "tracking q vs q_d (rad)", &["joints/q", "joints/q_ref"], None),
        Node::series(robot, "errors e (rad)", &["joints/e"], None),
        Node::series(
            robot,
            "applied torque τ (N·m)",
            &["joints/tau_applied"],
            torque_range(APPLIED_TORQUE_MARGIN),
        ),
        Node::series(
            robot,
            "commanded torque u (N·m)",
            &["joints/tau_cmd"],
            torque_range(COMMANDED_TORQUE_MARGIN),
        ),
        Node::series(robot, "sliding variable s", &["controller/s"], None),
        Node::series(robot, "adaptive estimates b̂", &["controller/b_hat"], None),
        Node::series(robot, "compensator ζ", &["controller/zeta"], None),
        Node::series(robot, "network delay (µs)", &["network/delay_us"], None),
        Node::series(robot, "plant health", &["plant/status", "plant/period_lateness_us"], None),
        events,
    ];
    let top = Node::container(ContainerKind::Horizontal, vec![arm, phase(1), phase(2)]);
    let grid = Node::Container {
        kind: ContainerKind::Grid,
        name: None,
        children: plots,
        column_shares: Vec::new(),
        row_shares: Vec::new(),
        grid_columns: Some(5),
    };
    Node::Container {
        kind: ContainerKind::Vertical,
        name: Some(robot.to_owned()),
        children: vec![top, grid],
        column_shares: Vec::new(),
        row_shares: vec![1.0, 1.3],
        grid_columns: None,
    }
}

/// Logs `node` (children first) under ids derived from `key`; returns its blueprint path.
fn log_node(rec: &RecordingStream, node: &Node, key: &str) -> rerun::RecordingStreamResult<String> {
    let id = id_text(&id_for(key));
    match node {
        Node::View(v) => {
            let path = format!("view/{id}");
            rec.log(
                format!("{path}/ViewContents"),
                &ViewContents::new(v.contents.iter().map(|q| QueryExpression(q.clone().into()))),
            )?;
            rec.log(
                path.clone(),
                &ViewBlueprint::new(ViewClass(v.class.into()))
                    .with_display_name(v.name.clone())
                    .with_space_origin(v.origin.clone()),
            )?;
            for p in &v.properties {
                match p {
                    Property::Bounds(x, y) => rec.log(
                        format!("{path}/VisualBounds2D"),
                        &VisualBounds2D::new(Range2D {
                            x_range: Range1D(*x),
                            y_range: Range1D(*y),
                        }),
                    )?,
                    Property::YRange(y) => rec.log(
                        format!("{path}/ScalarAxis"),
                        &ScalarAxis::new().with_range(Range1D(*y)),
                    )?,
                    Property::History => rec.log(
                        format!("{path}/VisibleTimeRanges"),
                        &VisibleTimeRanges::new(["sample", "sim_time", "wall_time"].map(|t| {
                            VisibleTimeRange {
                                timeline: t.into(),
                                range: TimeRange {
                                    start: TimeRangeBoundary::Infinite,
                                    end: TimeRangeBoundary::AT_CURSOR,
                                },
                            }
                        })),
                    )?,
                }
            }
            Ok(path)
        }
        Node::Container { kind, name, children, column_shares, row_shares, grid_columns } => {
            let path = format!("container/{id}");
            let mut contents = Vec::with_capacity(children.len());
            for (i, child) in children.iter().enumerate() {
                contents.push(IncludedContent(log_node(rec, child, &format!("{key}/{i}"))?.into()));
            }
            let mut arch = ContainerBlueprint::new(*kind).with_contents(contents);
            if let Some(name) = name {
                arch = arch.with_display_name(name.clone());
            }
            if !column_shares.is_empty() {
                arch = arch.with_col_shares(column_shares.iter().map(|&s| ColumnShare(s.into())));
            }
            if !row_shares.is_empty() {
                arch = arch.with_row_shares(row_shares.iter().map(|&s| RowShare(s.into())));
            }
            if let Some(n) = grid_columns {
                arch = arch.with_grid_columns(GridColumns((*n).into()));
            }
            rec.log(path.clone(), &arch)?;
            Ok(path)
        }
    }
}

/// The blueprint's messages for `robots` (one tab each, in order).
fn blueprint_messages(robots: &[(String, Framing)]) -> rerun::RecordingStreamResult<Vec<LogMsg>> {
    let (rec, storage) = rerun::RecordingStreamBuilder::new(crate::APPLICATION_ID)
        .recording_id(RecordingId::random())
        .blueprint()
        .memory()?;
    rec.set_time_sequence("blueprint", 0);
    let tabs = Node::container(
        ContainerKind::Tabs,
        robots.iter().map(|(r, f)| robot_layout(r, f)).collect(),
    );
    let key = robots.iter().map(|(r, _)| r.as_str()).collect::<Vec<_>>().join("\n");
    log_node(&rec, &tabs, &key)?;
    rec.log(
        "viewport",
        &ViewportBlueprint::new()
            .with_root_container(RootContainer(rerun::datatypes::Uuid { bytes: id_for(&key) })),
    )?;
    rec.log("blueprint_panel", &PanelBlueprint::new().with_state(PanelState::Collapsed))?;
    rec.log("selection_panel", &PanelBlueprint::new().with_state(PanelState::Collapsed))?;
    rec.log(
        "time_panel",
        &TimePanelBlueprint::new()
            .with_state(PanelState::Collapsed)
            .with_timeline(TimelineName("sim_time".into()))
            .with_play_state(PlayState::Following),
    )?;
    Ok(storage.take())
}

/// Sends the blueprint for `robots` as the recording's default and active one (again whenever a
/// robot appears or its framing changes).
pub fn send(
    rec: &RecordingStream,
    robots: &[(String, Framing)],
) -> rerun::RecordingStreamResult<()> {
    let msgs = blueprint_messages(robots)?;
    let Some(LogMsg::SetStoreInfo(info)) = msgs.first() else {
        return Ok(());
    };
    let blueprint_id = info.info.store_id.clone();
    rec.send_blueprint(
        msgs,
        BlueprintActivationCommand { blueprint_id, make_active: true, make_default: true },
    );
    Ok(())
}
