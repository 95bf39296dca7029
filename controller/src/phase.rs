//! The sliding surface `s_i(e_i, ė_i) = 0` of each law as a curve `ė_i = g_i(e_i)` in the phase
//! plane of joint `i`, for drawing (the dashboard's phase-plane views). Every surface of the six
//! laws is decoupled per joint and solvable for `ė_i` in closed form:
//!
//! | law | surface | on the surface |
//! |---|---|---|
//! | NFSMC, ANFSMC, ANFSMC-AS, SFSMC | `s = ė + c1 f(e) + c2 sig^β(e)`, eq. (22) / (86) | `ė = −c1 f(e) − c2 sig^β(e)` |
//! | ANFTSMC | `s = e + k1 sig^α(e) + k2 sig^β(ė)`, eq. (87) | `ė = sig^{1/β}(−(e + k1 sig^α(e))/k2)` |
//! | FNTSMC | `s = e + sig^{Γ1}(e) + sig^{Γ2}(ė)`, eq. (88) | `ė = sig^{1/Γ2}(−(e + sig^{Γ1}(e)))` |
//!
//! (`sig^p` is odd and strictly increasing for `p > 0`, so `sig^β(ė) = y ⇔ ė = sig^{1/β}(y)`.)
//! Each law's registry entry says which curve is its surface
//! ([`LawSpec::surface`](crate::registry::LawSpec::surface)), from the effective parameters a
//! run description carries; a user's law without one draws none.

use crate::shaping::{NonsingularF, sig};

/// The surface of one law, per joint, solved for `ė`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SurfaceCurve {
    /// Eq. (22): `ė = −c1 f(e) − c2 sig^β(e)` (NFSMC, ANFSMC, ANFSMC-AS; SFSMC's eq. 86).
    Nfsm {
        /// `f` of eq. (17) for the design's `δ`.
        f: NonsingularF,
        /// `β`.
        beta: f64,
        /// Diagonal of `C1`.
        c1: [f64; 2],
        /// Diagonal of `C2`.
        c2: [f64; 2],
    },
    /// Eq. (87): `ė = sig^{1/β}(−(e + k1 sig^α(e))/k2)` (ANFTSMC).
    Anftsm {
        /// `α`.
        alpha: f64,
        /// `β`.
        beta: f64,
        /// `k1`.
        k1: f64,
        /// `k2`.
        k2: f64,
    },
    /// Eq. (88): `ė = sig^{1/Γ2}(−(e + sig^{Γ1}(e)))` (FNTSMC).
    Fntsm {
        /// Diagonal of `Γ1`.
        gamma1: [f64; 2],
        /// Diagonal of `Γ2`.
        gamma2: [f64; 2],
    },
}

impl SurfaceCurve {
    /// `ė_i` on the surface at `e_i` for joint `joint` (0 or 1; anything else is joint 1).
    pub fn edot_on_surface(&self, joint: usize, e: f64) -> f64 {
        let i = joint.min(1);
        match *self {
            Self::Nfsm { f, beta, c1, c2 } => -c1[i] * f.value(e) - c2[i] * sig(e, beta),
            Self::Anftsm { alpha, beta, k1, k2 } => sig(-(e + k1 * sig(e, alpha)) / k2, 1.0 / beta),
            Self::Fntsm { gamma1, gamma2 } => sig(-(e + sig(e, gamma1[i])), 1.0 / gamma2[i]),
        }
    }

    /// The curve over `[e_min, e_max]` (which should contain 0) for joint `joint`, as
    /// `(e, ė)` points from `e_min` to `e_max`: `per_side + 1` points on each side of 0,
    /// denser near 0 (where the terminal surfaces are steepest and `f` switches at `δ`).
    pub fn curve(&self, joint: usize, e_min: f64, e_max: f64, per_side: usize) -> Vec<[f64; 2]> {
        let n = per_side.max(1);
        let at = |u: f64, end: f64| {
            let e = end * u * u;
            [e, self.edot_on_surface(joint, e)]
        };
        let mut points: Vec<[f64; 2]> =
            (0..=n).rev().map(|k| at(k as f64 / n as f64, e_min.min(0.0))).collect();
        points.extend((1..=n).map(|k| at(k as f64 / n as f64, e_max.max(0.0))));
        points.retain(|p| p[1].is_finite());
        points
    }
}

#[cfg(test)]
mod tests {
    use slidewire_plant::integrator::JointState;

    use super::*;
    use crate::reference::Reference;
    use crate::registry::{LawSetup, ParamSet, Registry};

    /// The point `(e, g(e))` of each joint must have `s = 0` as the law itself computes it.
    fn check_on_surface(name: &str, params: &ParamSet) {
        let law = Registry::paper().get(name).unwrap();
        let curve = law.surface(&params.effective(&law).unwrap()).unwrap();
        let mut ctl = params.build(&law, &LawSetup::paper(Some(50.0))).unwrap();
        let r = Reference::PAPER.sample(0.3);
        for k in -40..=40 {
            let e = [k as f64 * 0.037, -k as f64 * 0.021 + 0.004];
            let edot = [curve.edot_on_surface(0, e[0]), curve.edot_on_surface(1, e[1])];
            let x = JointState {
                q: r.q + slidewire_plant::Vec2::from(e),
                qdot: r.qdot + slidewire_plant::Vec2::from(edot),
            };
            ctl.reset();
            let out = ctl.step(&x, &r, 1e-3);
            for i in 0..2 {
                let scale = 1.0 + e[i].abs() + edot[i].abs();
                assert!(out.s[i].abs() < 1e-9 * scale, "{name} joint {i} e = {e:?}: s = {}", out.s);
            }
        }
    }

    fn curve(name: &str, params: &ParamSet) -> SurfaceCurve {
        let law = Registry::paper().get(name).unwrap();
        law.surface(&params.effective(&law).unwrap()).unwrap()
    }

    #[test]
    fn the_curve_lies_on_every_laws_surface_with_the_papers_values() {
        for law in Registry::paper().laws() {
            check_on_surface(law.name(), &ParamSet::defaults());
        }
    }

    #[test]
    fn the_curve_follows_the_stated_parameters() {
        let params = ParamSet::from_toml_str(
            "[anfsmc.design]\nbeta = 1.4\nc1 = [2.0, 7.0]\ndelta = 0.2\n\
             [sfsmc]\nc2 = [1.0, 4.0]\n\
             [anftsmc]\nalpha = 0.2\nk2 = 3.0\n\
             [fntsmc]\ngamma1 = [2.5, 1.8]\ngamma2 = [1.2, 1.7]\n",
            &Registry::paper(),
        )
        .unwrap();
        for name in ["anfsmc", "sfsmc", "anftsmc", "fntsmc"] {
            check_on_surface(name, &params);
        }
        let default = curve("anfsmc", &ParamSet::defaults());
        let stated = curve("anfsmc", &params);
        assert_ne!(default.edot_on_surface(0, 0.5), stated.edot_on_surface(0, 0.5));
    }

    #[test]
    fn bad_parameters_draw_no_curve() {
        let law = Registry::paper().get("nfsmc").unwrap();
        let mut t = law.params(None).unwrap();
        t.insert("oops".into(), toml::Value::Integer(1));
        assert!(law.surface(&t).is_none());
    }

    #[test]
    fn the_curve_spans_the_range_through_zero() {
        let c = curve("fntsmc", &ParamSet::defaults());
        let pts = c.curve(0, -0.5, 0.8, 20);
        assert_eq!(pts.len(), 41);
        assert_eq!(pts[0][0], -0.5);
        assert_eq!(pts[20], [0.0, 0.0]);
        assert!((pts[40][0] - 0.8).abs() < 1e-12);
        assert!(pts.windows(2).all(|w| w[0][0] < w[1][0]));
        // ė falls as e grows (the surface attracts to the origin).
        assert!(pts.windows(2).all(|w| w[0][1] > w[1][1]));
        let c = curve("anfsmc-as", &ParamSet::defaults());
        assert_eq!(c.curve(1, 0.1, 0.3, 5).len(), 11, "a range not holding 0 is widened to it");
    }
}
