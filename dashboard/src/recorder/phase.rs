//! The phase planes `(e_i, ė_i)` of each joint (`<r>/phase/joint<i>/…`): the law's sliding
//! surface `s_i = 0` as a curve, and the trajectory sliding onto it.
//!
//! - `surface`: a static line strip `ė_i = g_i(e_i)` (`slidewire_controller::phase`), from the
//!   controller's run description (kind and `parameters_toml`), over the error range the run has
//!   covered so far (widened by a margin, redrawn only when the run leaves it), clipped to the
//!   velocity errors seen so that it does not stretch the view.
//! - `axes`: the lines e_i = 0 and ė_i = 0 over the drawn range, their ends labelled with
//!   their values (`axes/ends`).
//! - `trajectory`: one short line strip (the previous vertex to the new one) per row, on the
//!   sample timelines; the view shows every row up to the time cursor. A vertex is kept when the
//!   state moved by more than [`MIN_STEP`] of the range seen on either axis, or
//!   [`MAX_SKIP`] samples after the last one, so a run at 1 kHz costs far fewer rows once it
//!   slides (and the viewer draws far fewer segments for long runs).
//!
//! A 2D view has one scale for x and y, and draws y down: every part carries a static
//! `Transform3D` scaling e and ė to about ±1 and flipping y, so the picture fills the view
//! with ė up whatever the units (the values logged are the true e, ė).

use rerun::{RecordingStream, Transform3D as Transform};
use slidewire_controller::Law;
use slidewire_controller::phase::SurfaceCurve;

use super::columns::Times;
use super::{RecordError, RobotLog, Stamp, rerr};

/// Vertex spacing of the trajectory, as a fraction of the largest |e|, |ė| seen.
pub const MIN_STEP: f64 = 0.002;

/// A vertex at least every this many samples.
pub const MAX_SKIP: u64 = 50;

/// Points of the surface curve on each side of e = 0.
const CURVE_POINTS_PER_SIDE: usize = 100;

/// Widening of the drawn range beyond the range seen, as a fraction of its span.
const MARGIN: f64 = 0.1;

/// Colours: the surface light grey, the axes dark grey, the trajectories in the joint colours.
const SURFACE_COLOR: rerun::Color = rgb(220, 220, 220);
const AXIS_COLOR: rerun::Color = rgb(110, 110, 110);
const JOINT_COLORS: [rerun::Color; 2] = [rgb(31, 119, 180), rgb(255, 127, 14)];

const fn rgb(r: u8, g: u8, b: u8) -> rerun::Color {
    rerun::Color(rerun::datatypes::Rgba32::from_rgb(r, g, b))
}

/// A closed interval `[lo, hi]`; empty until it holds a value.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Span {
    lo: f64,
    hi: f64,
}

impl Span {
    const EMPTY: Self = Self { lo: f64::INFINITY, hi: f64::NEG_INFINITY };

    fn see(&mut self, x: f64) {
        if x.is_finite() {
            self.lo = self.lo.min(x);
            self.hi = self.hi.max(x);
        }
    }

    fn is_empty(&self) -> bool {
        self.lo > self.hi
    }

    /// Holding 0 and `other`.
    fn with_zero(self) -> Self {
        Self { lo: self.lo.min(0.0), hi: self.hi.max(0.0) }
    }

    fn contains(&self, other: &Self) -> bool {
        other.is_empty() || (self.lo <= other.lo && other.hi <= self.hi)
    }

    fn widened(self) -> Self {
        let m = MARGIN * (self.hi - self.lo).max(1e-9);
        Self { lo: self.lo - m, hi: self.hi + m }
    }

    fn max_abs(&self) -> f64 {
        if self.is_empty() { 0.0 } else { self.lo.abs().max(self.hi.abs()) }
    }
}

/// The trajectory of one joint: buffered segments, and the last vertex kept.
#[derive(Default)]
struct Trajectory {
    times: Times,
    segments: Vec<Vec<[f32; 2]>>,
    /// The last vertex kept and its sample.
    last: Option<(u64, [f64; 2])>,
}

/// The phase planes of one robot.
pub(super) struct PhasePlanes {
    /// The surface of the robot's controller, once its run description is known.
    surface: Option<SurfaceCurve>,
    /// Errors and velocity errors seen, per joint.
    e_seen: [Span; 2],
    edot_seen: [Span; 2],
    /// What the drawn surface covers (None: not drawn, or to be redrawn).
    drawn: Option<[(Span, Span); 2]>,
    trajectories: [Trajectory; 2],
}

impl Default for PhasePlanes {
    fn default() -> Self {
        Self {
            surface: None,
            e_seen: [Span::EMPTY; 2],
            edot_seen: [Span::EMPTY; 2],
            drawn: None,
            trajectories: Default::default(),
        }
    }
}

impl PhasePlanes {
    /// The controller's description: its surface (redrawn at the next send). `None` when the
    /// kind or the parameters cannot be read (the error says why); the curve is then not drawn.
    pub(super) fn set_controller(
        &mut self,
        law: Result<Law, String>,
        parameters_toml: &str,
    ) -> Result<(), String> {
        let curve = law.and_then(|l| {
            let table: toml::Table =
                toml::from_str(parameters_toml).map_err(|e| format!("parameters of `{l}`: {e}"))?;
            let effective = l.params(Some(&table)).map_err(|e| e.to_string())?;
            l.surface(&effective).ok_or_else(|| format!("law `{l}` has no sliding surface to draw"))
        });
        self.drawn = None;
        match curve {
            Ok(c) => {
                self.surface = Some(c);
                Ok(())
            }
            Err(e) => {
                self.surface = None;
                Err(e)
            }
        }
    }

    /// One sample of the errors.
    pub(super) fn push(&mut self, at: &Stamp, e: [f64; 2], edot: [f64; 2]) {
        for i in 0..2 {
            if !(e[i].is_finite() && edot[i].is_finite()) {
                continue;
            }
            self.e_seen[i].see(e[i]);
            self.edot_seen[i].see(edot[i]);
            let step =
                [MIN_STEP * self.e_seen[i].max_abs(), MIN_STEP * self.edot_seen[i].max_abs()];
            let p = [e[i], edot[i]];
            let t = &mut self.trajectories[i];
            let from = match t.last {
                // A new run (or a message out of order) starts a new piece.
                Some((k, _)) if at.k <= k => p,
                Some((k, q)) => {
                    let moved = (p[0] - q[0]).abs() > step[0] || (p[1] - q[1]).abs() > step[1];
                    if !moved && at.k - k < MAX_SKIP {
                        continue;
                    }
                    q
                }
                None => p,
            };
            t.last = Some((at.k, p));
            t.times.push(at);
            t.segments.push(vec![[from[0] as f32, from[1] as f32], [p[0] as f32, p[1] as f32]]);
        }
    }

    /// Rows buffered (the largest of the joints).
    pub(super) fn len(&self) -> usize {
        self.trajectories.iter().map(|t| t.segments.len()).max().unwrap_or(0)
    }

    /// The surface range that covers what was seen of joint `i` (errors through 0, widened).
    fn needed(&self, i: usize) -> (Span, Span) {
        (self.e_seen[i].with_zero().widened(), self.edot_seen[i].with_zero().widened())
    }
}

impl RobotLog {
    /// Sends the buffered trajectories, and the surfaces when they are new or the run left
    /// the range they were drawn over.
    pub(super) fn send_phase(
        &mut self,
        rec: &RecordingStream,
        robot: &str,
        wall_timeline: bool,
    ) -> Result<(), RecordError> {
        let phase = &mut self.phase;
        for (i, t) in phase.trajectories.iter_mut().enumerate() {
            if t.segments.is_empty() {
                continue;
            }
            let n = t.segments.len();
            let times = t.times.take(wall_timeline);
            let cols = rerun::LineStrips2D::new(std::mem::take(&mut t.segments))
                .columns(std::iter::repeat_n(1, n))
                .map_err(rerr)?;
            let path = format!("{robot}/phase/joint{}/trajectory", i + 1);
            rec.send_columns(path.as_str(), times, cols).map_err(rerr)?;
            rec.log_static(
                path,
                &rerun::LineStrips2D::update_fields()
                    .with_colors([JOINT_COLORS[i]])
                    .with_radii([rerun::Radius::new_ui_points(1.5)]),
            )
            .map_err(rerr)?;
        }
        if phase.e_seen.iter().any(Span::is_empty) {
            return Ok(());
        }
        let needed = [phase.needed(0), phase.needed(1)];
        let covered = phase.drawn.is_some_and(|d| {
            (0..2).all(|i| d[i].0.contains(&needed[i].0) && d[i].1.contains(&needed[i].1))
        });
        if covered {
            return Ok(());
        }
        // Drawn with room to spare, so that a slowly growing range is not redrawn every send.
        let drawn = needed.map(|(e, edot)| (e.widened(), edot.widened()));
        for (i, (e, edot)) in drawn.iter().enumerate() {
            let base = format!("{robot}/phase/joint{}", i + 1);
            // (`axes/ends` inherits the transform of `axes`.) Both axes scaled to about ±1 (a 2D view keeps x and y at one scale, and ė spans
            // several times e), y up (2D views draw y down).
            let scale = Transform::from_scale([
                (1.0 / e.max_abs()) as f32,
                (-1.0 / edot.max_abs()) as f32,
                1.0,
            ]);
            for part in ["trajectory", "surface", "axes"] {
                rec.log_static(format!("{base}/{part}"), &scale).map_err(rerr)?;
            }
            let j = i + 1;
            rec.log_static(
                format!("{base}/axes"),
                &rerun::LineStrips2D::new([
                    [[e.lo as f32, 0.0], [e.hi as f32, 0.0]],
                    [[0.0, edot.lo as f32], [0.0, edot.hi as f32]],
                ])
                .with_colors([AXIS_COLOR])
                .with_radii([rerun::Radius::new_ui_points(0.5)]),
            )
            .map_err(rerr)?;
            rec.log_static(
                format!("{base}/axes/ends"),
                &rerun::Points2D::new([
                    [e.hi as f32, 0.0],
                    [e.lo as f32, 0.0],
                    [0.0, edot.hi as f32],
                    [0.0, edot.lo as f32],
                ])
                .with_labels([
                    format!("e{j} = {:.3} rad", e.hi),
                    format!("{:.3}", e.lo),
                    format!("ė{j} = {:.3} rad/s", edot.hi),
                    format!("{:.3}", edot.lo),
                ])
                .with_colors([AXIS_COLOR])
                .with_radii([rerun::Radius::new_ui_points(2.0)]),
            )
            .map_err(rerr)?;
            let Some(surface) = phase.surface else { continue };
            let points: Vec<[f32; 2]> = surface
                .curve(i, e.lo, e.hi, CURVE_POINTS_PER_SIDE)
                .into_iter()
                .filter(|p| edot.lo <= p[1] && p[1] <= edot.hi)
                .map(|p| [p[0] as f32, p[1] as f32])
                .collect();
            rec.log_static(
                format!("{base}/surface"),
                &rerun::LineStrips2D::new([points])
                    .with_colors([SURFACE_COLOR])
                    .with_radii([rerun::Radius::new_ui_points(1.0)])
                    .with_labels([format!("s{j} = 0")]),
            )
            .map_err(rerr)?;
        }
        phase.drawn = Some(drawn);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(k: u64) -> Stamp {
        Stamp { k, t_s: k as f64 * 1e-3, wall_ns: None }
    }

    #[test]
    fn a_still_state_keeps_a_vertex_every_max_skip_samples() {
        let mut p = PhasePlanes::default();
        for k in 0..1000 {
            p.push(&at(k), [0.5, -0.25], [0.0, 0.0]);
        }
        assert_eq!(p.len(), (1000 / MAX_SKIP) as usize);
    }

    #[test]
    fn a_moving_state_keeps_every_sample_and_segments_join() {
        let mut p = PhasePlanes::default();
        for k in 0..100 {
            let e = 1.0 - k as f64 * 0.01;
            p.push(&at(k), [e, e], [-1.0 + k as f64 * 0.02, 0.0]);
        }
        let t = &p.trajectories[0];
        assert_eq!(t.segments.len(), 100);
        assert!(t.segments.windows(2).all(|w| w[0][1] == w[1][0]));
        // A restart (k back to 0) starts a new piece instead of joining the old end.
        p.push(&at(0), [0.9, 0.9], [0.0, 0.0]);
        let last = p.trajectories[0].segments.last().unwrap();
        assert_eq!(last[0], last[1]);
    }

    #[test]
    fn spans_cover_zero_and_widen() {
        let mut s = Span::EMPTY;
        assert!(s.is_empty());
        s.see(0.5);
        s.see(f64::NAN);
        s.see(0.8);
        let w = s.with_zero().widened();
        assert!(w.lo < 0.0 && w.hi > 0.8);
        assert!(w.contains(&s) && !s.contains(&w));
    }

    #[test]
    fn an_unknown_controller_draws_no_surface() {
        let laws = slidewire_controller::Registry::paper();
        let law = |name: &str| laws.get(name).map_err(|e| e.to_string());
        let mut p = PhasePlanes::default();
        assert!(p.set_controller(law("pid"), "").is_err());
        assert!(p.surface.is_none());
        assert!(p.set_controller(law("anfsmc-as"), "[anfsmc.design]\nbeta = 1.5\n").is_ok());
        assert!(p.set_controller(law("anfsmc-as"), "[anfsmc.design]\nbeta = 0.5\n").is_err());
        assert!(p.set_controller(law("sfsmc"), "").is_ok());
    }
}
