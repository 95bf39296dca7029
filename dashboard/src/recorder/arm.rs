//! How the arm is drawn: forward kinematics of the two links, and the buffered poses of the arm
//! (`<r>/arm/links`, from the state) and of its reference (`<r>/arm/reference`, a grey ghost from
//! the controller's `q_d`), sent as 2D line strips in the plane (x right, y up: each carries a
//! static transform flipping the 2D view's y-down).

use rerun::RecordingStream;

use super::columns::Times;
use super::{RecordError, RobotLog, Stamp, rerr};

/// Default link lengths for drawing the arm when the run description does not give them, m
/// (Section 4).
pub const DEFAULT_LINKS_M: [f64; 2] = [1.0, 0.8];

/// Line radius of both drawings, m.
const LINK_RADIUS_M: f32 = 0.025;

/// Joint positions → the elbow and the tip in the plane (x right, y up; q1 from the x axis).
pub fn arm_points(q: [f64; 2], links_m: [f64; 2]) -> Vec<[f32; 2]> {
    let elbow = [links_m[0] * q[0].cos(), links_m[0] * q[0].sin()];
    let tip =
        [elbow[0] + links_m[1] * (q[0] + q[1]).cos(), elbow[1] + links_m[1] * (q[0] + q[1]).sin()];
    vec![[0.0, 0.0], [elbow[0] as f32, elbow[1] as f32], [tip[0] as f32, tip[1] as f32]]
}

/// A buffered column of arm poses, one line strip (base, elbow, tip) per row.
#[derive(Default)]
pub(super) struct PoseColumn {
    times: Times,
    strips: Vec<Vec<[f32; 2]>>,
}

impl PoseColumn {
    /// Appends the pose of joint positions `q` for links of `links_m`.
    pub(super) fn push(&mut self, at: &Stamp, q: [f64; 2], links_m: [f64; 2]) {
        self.times.push(at);
        self.strips.push(arm_points(q, links_m));
    }

    /// Rows buffered.
    pub(super) fn len(&self) -> usize {
        self.times.len()
    }
}

impl RobotLog {
    /// Sends the buffered poses of the arm and of the reference ghost, with their style.
    pub(super) fn send_poses(
        &mut self,
        rec: &RecordingStream,
        robot: &str,
        wall_timeline: bool,
    ) -> Result<(), RecordError> {
        for (path, col, color) in [
            ("arm/links", &mut self.arm, rerun::Color::from_rgb(255, 160, 40)),
            (
                "arm/reference",
                &mut self.ghost,
                rerun::Color::from_unmultiplied_rgba(160, 160, 160, 110),
            ),
        ] {
            if col.strips.is_empty() {
                continue;
            }
            let n = col.strips.len();
            let times = col.times.take(wall_timeline);
            let strips = std::mem::take(&mut col.strips);
            let cols = rerun::LineStrips2D::new(strips)
                .columns(std::iter::repeat_n(1, n))
                .map_err(rerr)?;
            rec.send_columns(format!("{robot}/{path}"), times, cols).map_err(rerr)?;
            // Style once per batch is cheap and keeps late joiners' files self-contained. 2D
            // views draw y down: the transform flips it, so the arm is drawn with y up.
            rec.log_static(
                format!("{robot}/{path}"),
                &rerun::Transform3D::from_scale([1.0, -1.0, 1.0]),
            )
            .map_err(rerr)?;
            rec.log_static(
                format!("{robot}/{path}"),
                &rerun::LineStrips2D::update_fields()
                    .with_colors([color])
                    .with_radii([LINK_RADIUS_M]),
            )
            .map_err(rerr)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arm_points_are_forward_kinematics() {
        let p = arm_points([0.0, std::f64::consts::FRAC_PI_2], [1.0, 0.8]);
        assert_eq!(p[0], [0.0, 0.0]);
        assert!((p[1][0] - 1.0).abs() < 1e-6 && p[1][1].abs() < 1e-6);
        assert!((p[2][0] - 1.0).abs() < 1e-6 && (p[2][1] - 0.8).abs() < 1e-6);
    }
}
