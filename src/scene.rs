//! The scene: beads, the wetting angle, the liquid control and the morphology asked for.
//!
//! Units are the paper's: bead radius R = 1, surface tension gamma = 1, so lengths
//! are in R, pressures P = p_liquid - p_vapour in gamma/R, forces in gamma*R.
//! Angles are stored in degrees (as given on the command line); use
//! [`Scene::theta0`] for radians.
//!
//! Placement follows the paper: bead centres lie in the plane z = 0; beads 1 and
//! 2 sit on the x axis symmetric about x = 0; for three beads, bead 3 has y > 0
//! (on the y axis when s13 = s23). Bead indices in this crate are 0-based
//! (bead 1 of the paper is `beads[0]`).
//!
//! Everything a solver needs is validated here, before anything runs.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, TrimerError};

/// Radius of every bead, in units of R.
pub const BEAD_RADIUS: f64 = 1.0;

/// How the liquid is held: a fixed volume (closed system) or a fixed Laplace
/// pressure (exchange with a reservoir).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind", content = "value")]
pub enum Control {
    /// Total liquid volume V, in R^3 (> 0).
    Volume(f64),
    /// Laplace pressure P = p_liquid - p_vapour, in gamma/R (negative for concave bridges).
    Pressure(f64),
}

/// As the user gives it: `V = 0.05` or `P = -2`.
impl std::fmt::Display for Control {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Control::Volume(v) => write!(f, "V = {v}"),
            Control::Pressure(p) => write!(f, "P = {p}"),
        }
    }
}

impl Control {
    /// Checks the number is allowed; names the field on failure.
    pub fn validate(&self) -> Result<()> {
        match *self {
            Control::Volume(v) => {
                if !v.is_finite() || v <= 0.0 {
                    return Err(TrimerError::invalid("volume", v, "must be a finite number > 0 (units of R^3)"));
                }
            }
            Control::Pressure(p) => {
                if !p.is_finite() {
                    return Err(TrimerError::invalid("pressure", p, "must be a finite number (units of gamma/R)"));
                }
            }
        }
        Ok(())
    }
}

/// The liquid morphologies of the paper (section III.A) plus the single bridge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Morphology {
    /// One pendular bridge between two beads.
    Bridge,
    /// Three coalesced bridges filling the throat of three beads.
    Trimer,
    /// Two coalesced bridges at the contacts, throat empty.
    Dimer,
    /// Three separate pendular bridges exchanging liquid.
    Bridges,
    /// A dimer plus a separate bridge across the gap.
    Chimera,
    /// Liquid shape that matches none of the above (e.g. after a decay).
    Other,
}

impl std::fmt::Display for Morphology {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            Morphology::Bridge => "bridge",
            Morphology::Trimer => "trimer",
            Morphology::Dimer => "dimer",
            Morphology::Bridges => "bridges",
            Morphology::Chimera => "chimera",
            Morphology::Other => "other",
        };
        f.write_str(s)
    }
}

/// A rigid spherical bead.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bead {
    pub center: Point3<f64>,
    pub radius: f64,
}

/// Surface-to-surface gaps of three beads, s_ij = |r_i - r_j| - 2.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gaps3 {
    pub s12: f64,
    pub s13: f64,
    pub s23: f64,
}

impl Gaps3 {
    pub(crate) fn as_array(&self) -> [f64; 3] {
        [self.s12, self.s13, self.s23]
    }
}

/// A complete problem statement for any engine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub beads: Vec<Bead>,
    /// Young's contact angle in degrees, in [0, 90).
    pub theta0_deg: f64,
    pub control: Control,
    pub morphology: Morphology,
}

fn check_gap(name: &str, s: f64) -> Result<()> {
    if !s.is_finite() {
        return Err(TrimerError::invalid(name, s, "must be a finite number >= 0 (units of R)"));
    }
    if s < 0.0 {
        return Err(TrimerError::invalid(
            name,
            s,
            "must be >= 0: a negative gap means overlapping beads",
        ));
    }
    Ok(())
}

/// Checks a contact angle in degrees.
pub fn check_theta(theta_deg: f64) -> Result<()> {
    if !theta_deg.is_finite() || !(0.0..90.0).contains(&theta_deg) {
        return Err(TrimerError::invalid("theta", theta_deg, "must be in [0, 90) degrees"));
    }
    Ok(())
}

impl Scene {
    /// Two beads on the x axis at x = -(1 + s/2) and x = +(1 + s/2).
    pub fn two_beads(gap: f64, theta0_deg: f64, control: Control) -> Result<Scene> {
        check_gap("gap s12", gap)?;
        check_theta(theta0_deg)?;
        control.validate()?;
        let h = BEAD_RADIUS + gap / 2.0;
        Ok(Scene {
            beads: vec![
                Bead { center: Point3::new(-h, 0.0, 0.0), radius: BEAD_RADIUS },
                Bead { center: Point3::new(h, 0.0, 0.0), radius: BEAD_RADIUS },
            ],
            theta0_deg,
            control,
            morphology: Morphology::Bridge,
        })
    }

    /// Three equal beads placed as in the paper (beads 1, 2 on the x axis
    /// symmetric about x = 0, bead 3 at y > 0).
    pub fn three_beads(gaps: Gaps3, theta0_deg: f64, control: Control, morphology: Morphology) -> Result<Scene> {
        check_gap("gap s12", gaps.s12)?;
        check_gap("gap s13", gaps.s13)?;
        check_gap("gap s23", gaps.s23)?;
        check_theta(theta0_deg)?;
        control.validate()?;
        if matches!(morphology, Morphology::Bridge | Morphology::Other) {
            return Err(TrimerError::ImpossibleMorphology {
                morphology: morphology.to_string(),
                reason: "three beads take one of trimer, dimer, bridges, chimera".into(),
            });
        }
        let d = 2.0 * BEAD_RADIUS;
        let (d12, d13, d23) = (d + gaps.s12, d + gaps.s13, d + gaps.s23);
        // Strict triangle inequality: collinear centres have no unique pair decomposition.
        let longest = d12.max(d13).max(d23);
        if 2.0 * longest >= d12 + d13 + d23 - 1e-12 {
            return Err(TrimerError::invalid(
                "gaps s12,s13,s23",
                format!("{},{},{}", gaps.s12, gaps.s13, gaps.s23),
                "centre distances 2+s_ij must form a non-degenerate triangle (each less than the sum of the other two)",
            ));
        }
        let x3 = (d13 * d13 - d23 * d23) / (2.0 * d12);
        let y3 = (d13 * d13 - (x3 + d12 / 2.0).powi(2)).sqrt();
        let scene = Scene {
            beads: vec![
                Bead { center: Point3::new(-d12 / 2.0, 0.0, 0.0), radius: BEAD_RADIUS },
                Bead { center: Point3::new(d12 / 2.0, 0.0, 0.0), radius: BEAD_RADIUS },
                Bead { center: Point3::new(x3, y3, 0.0), radius: BEAD_RADIUS },
            ],
            theta0_deg,
            control,
            morphology,
        };
        Ok(scene)
    }

    /// Young's angle in radians.
    pub fn theta0(&self) -> f64 {
        self.theta0_deg.to_radians()
    }

    /// Surface-to-surface gap between beads i and j (0-based).
    pub fn gap(&self, i: usize, j: usize) -> f64 {
        let (a, b) = (&self.beads[i], &self.beads[j]);
        (a.center - b.center).norm() - a.radius - b.radius
    }

    /// Unit vector from the centre of bead i to the centre of bead j.
    pub fn unit(&self, i: usize, j: usize) -> Vector3<f64> {
        (self.beads[j].center - self.beads[i].center).normalize()
    }

    /// The gaps of a three-bead scene.
    pub(crate) fn gaps3(&self) -> Option<Gaps3> {
        // touching beads (s = 0) come back from the positions as -2e-16:
        // the gaps were validated >= 0, so that is round-off
        let g = |i: usize, j: usize| self.gap(i, j).max(0.0);
        (self.beads.len() == 3).then(|| Gaps3 { s12: g(0, 1), s13: g(0, 2), s23: g(1, 2) })
    }

    /// Refuses, before any work, a pressure-controlled three-bead scene that
    /// the physics excludes (two beads need no such check: the bridge's
    /// start is the exact engine's bridge, whose absence is the refusal).
    ///
    /// - Three separate bridges ([`Morphology::Bridges`]) at pressure P:
    ///   where every pair's stable pendular bridge at P exists (the exact
    ///   engine, [`crate::axisym::solve_bridge`]; a missing one is left to
    ///   the engine's typed volume-exchange error), the two wetted caps on
    ///   each bead must not meet: beta_ij + beta_ik below the angle between
    ///   the bead's two neighbours (60 deg for equal gaps), else the bridges
    ///   have coalesced. The filling angle grows with P on the stable
    ///   family, so this holds below one pressure P_sep, found by bisection
    ///   and named in the error (at theta0 = 5 deg and gaps 0.1: P_sep = -2.1;
    ///   every P > 0 is refused).
    /// - The trimer, dimer and chimera at P: each gap's meniscus is bounded
    ///   by the pendular bridge across it, which at filling angles up to
    ///   90 deg reaches at most the pressure P_max(s_ij, theta0) of the
    ///   exact family ([`max_bridge_pressure`]); P above the smallest
    ///   P_max over the pairs is refused. This bound is necessary, not
    ///   sufficient. Below it, 0 < P <= P_max is refused too (field
    ///   `pressure`, allowed P <= 0): at fixed P the state must be a local
    ///   minimum of G = E - P V, and the paper's region of such trimers and
    ///   dimers in the (s12, P) plane (Semprebon et al., Sec. IV, the
    ///   pressure-controlled case) lies below its cusp at P* = -2.3; such a
    ///   request used to run until evolver's 600 s timeout.
    pub fn check_physics(&self) -> Result<()> {
        let (Some(g), Control::Pressure(p)) = (self.gaps3(), self.control) else { return Ok(()) };
        let theta = self.theta0();
        let gaps = g.as_array();
        let morph = self.morphology.to_string();
        match self.morphology {
            Morphology::Bridges => {
                // bead k's neighbours: pairs (index into gaps) meeting at bead k
                let pairs = [(0usize, 1usize), (0, 2), (1, 2)];
                let angle = |k: usize| {
                    let o: Vec<usize> = (0..3).filter(|&j| j != k).collect();
                    self.unit(k, o[0]).dot(&self.unit(k, o[1])).clamp(-1.0, 1.0).acos()
                };
                let pair_index = |a: usize, b: usize| pairs.iter().position(|&q| q == (a.min(b), a.max(b))).expect("pair");
                // None: fine; Some(reason): not three separate stable bridges at pressure q
                let violation = |q: f64| -> Result<Option<String>> {
                    let mut beta = [0.0; 3];
                    for k in 0..3 {
                        match crate::axisym::solve_bridge(gaps[k], theta, Control::Pressure(q), crate::axisym::Branch::Stable) {
                            Ok(b) => beta[k] = b.filling_angle,
                            // a missing bridge is the engine's to report (typed:
                            // the volume exchange with the reservoir)
                            Err(TrimerError::NoSolution(_)) => return Ok(None),
                            Err(e) => return Err(e),
                        }
                    }
                    for k in 0..3 {
                        let o: Vec<usize> = (0..3).filter(|&j| j != k).collect();
                        let (a, b) = (beta[pair_index(k, o[0])], beta[pair_index(k, o[1])]);
                        if a + b >= angle(k) {
                            return Ok(Some(format!(
                                "on bead {} the wetted caps of its two bridges meet (filling angles {:.1} + {:.1} deg >= {:.1} deg between its neighbours): the bridges have coalesced",
                                k + 1,
                                a.to_degrees(),
                                b.to_degrees(),
                                angle(k).to_degrees()
                            )));
                        }
                    }
                    Ok(None)
                };
                let Some(why) = violation(p)? else { return Ok(()) };
                // the bound: bisection between a pressure that holds and p
                let mut lo = -1.0f64.max(p.abs()) * 2.0;
                let mut k = 0;
                while violation(lo)?.is_some() && k < 30 {
                    lo *= 2.0;
                    k += 1;
                }
                let bound = if violation(lo)?.is_none() {
                    let mut hi = p;
                    for _ in 0..40 {
                        let m = 0.5 * (lo + hi);
                        if violation(m)?.is_none() { lo = m } else { hi = m }
                    }
                    format!("; three separate stable bridges exist here only for P < {lo:.4}")
                } else {
                    String::new()
                };
                Err(TrimerError::ImpossibleMorphology { morphology: morph, reason: format!("at P = {p} and theta0 = {} deg: {why}{bound} (exact axisymmetric bridges)", self.theta0_deg) })
            }
            Morphology::Trimer | Morphology::Dimer | Morphology::Chimera => {
                let mut worst: Option<(usize, f64)> = None;
                for (k, &s) in gaps.iter().enumerate() {
                    let m = max_bridge_pressure(s, theta)?;
                    if worst.is_none_or(|(_, w)| m < w) {
                        worst = Some((k, m));
                    }
                }
                let (k, bound) = worst.expect("three pairs");
                if p <= bound {
                    if p > 0.0 {
                        return Err(TrimerError::invalid(
                            "pressure",
                            p,
                            format!(
                                "must be <= 0 for the {morph} at fixed pressure (allowed: P <= 0; at fixed P the liquid must be a local minimum of G = E - P V, and the paper's region of such trimers and dimers in the (s12, P) plane lies below its cusp at P* = -2.3; P above {bound:.4}, the largest pendular-bridge pressure across these gaps, has no liquid shape at all). A trimer with a large volume can have P > 0 at fixed volume: give --volume"
                            ),
                        ));
                    }
                    return Ok(());
                }
                let name = ["s12", "s13", "s23"][k];
                Err(TrimerError::ImpossibleMorphology {
                    morphology: morph,
                    reason: format!(
                        "at P = {p} the meniscus across gap {name} = {} would need a pressure above {bound:.4}, the largest of any pendular bridge across that gap at theta0 = {} deg with filling angles up to 90 deg (exact axisymmetric family); the liquid has no such shape between these beads",
                        gaps[k], self.theta0_deg
                    ),
                })
            }
            Morphology::Bridge | Morphology::Other => Ok(()),
        }
    }

    /// True when bead 3 sits on the y axis, so x = 0 is a mirror plane.
    pub(crate) fn mirror_x(&self) -> bool {
        self.beads.len() == 3 && (self.gap(0, 2) - self.gap(1, 2)).abs() < 1e-12
    }
}

/// The largest pressure of a stable pendular bridge across gap `gap` at
/// contact angle `theta` (radians) with a filling angle up to 90 deg: the
/// exact family ([`crate::axisym::bridge_at_filling_angle`]) sampled every
/// 0.5 deg of filling angle, the stable (large-neck) bridges only.
pub fn max_bridge_pressure(gap: f64, theta: f64) -> Result<f64> {
    let mut best = f64::NEG_INFINITY;
    for k in 1..=180 {
        let beta = (k as f64 * 0.5).to_radians();
        if let Some(b) = crate::axisym::bridge_at_filling_angle(gap, theta, beta)?
            && b.dvolume_dneck > 0.0
        {
            best = best.max(b.pressure);
        }
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_bead_gap_roundtrips() {
        let s = Scene::two_beads(0.1, 5.0, Control::Volume(0.05)).unwrap();
        assert!((s.gap(0, 1) - 0.1).abs() < 1e-14);
    }

    #[test]
    fn three_bead_gaps_roundtrip() {
        let g = Gaps3 { s12: 0.1, s13: 0.0, s23: 0.03 };
        let s = Scene::three_beads(g, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap();
        assert!((s.gap(0, 1) - 0.1).abs() < 1e-12);
        assert!((s.gap(0, 2) - 0.0).abs() < 1e-12);
        assert!((s.gap(1, 2) - 0.03).abs() < 1e-12);
        assert!(s.beads[2].center.y > 0.0);
        assert!(!s.mirror_x());
    }

    #[test]
    fn bad_inputs_name_the_field() {
        let e = Scene::two_beads(-0.1, 5.0, Control::Volume(0.05)).unwrap_err().to_string();
        assert!(e.contains("gap s12") && e.contains("overlapping"), "{e}");
        let e = Scene::two_beads(0.1, 90.0, Control::Volume(0.05)).unwrap_err().to_string();
        assert!(e.contains("theta") && e.contains("[0, 90)"), "{e}");
        let e = Scene::two_beads(0.1, 5.0, Control::Volume(-1.0)).unwrap_err().to_string();
        assert!(e.contains("volume"), "{e}");
        let e = Scene::two_beads(0.1, f64::NAN, Control::Volume(0.1)).unwrap_err().to_string();
        assert!(e.contains("theta"), "{e}");
        let e = Scene::two_beads(0.1, 5.0, Control::Pressure(f64::INFINITY)).unwrap_err().to_string();
        assert!(e.contains("pressure"), "{e}");
        let g = Gaps3 { s12: 5.0, s13: 0.0, s23: 0.0 };
        let e = Scene::three_beads(g, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap_err().to_string();
        assert!(e.contains("triangle"), "{e}");
        let g = Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 };
        let e = Scene::three_beads(g, 5.0, Control::Volume(0.2), Morphology::Bridge).unwrap_err().to_string();
        assert!(e.contains("impossible morphology"), "{e}");
    }

    #[test]
    fn pressure_controlled_three_bead_scenes_beyond_the_physics_are_refused() {
        let g = Gaps3 { s12: 0.1, s13: 0.1, s23: 0.1 };
        // three separate bridges at P > 0: the caps meet long before (P_sep < 0)
        let sc = Scene::three_beads(g, 5.0, Control::Pressure(0.5), Morphology::Bridges).unwrap();
        let e = sc.check_physics().unwrap_err();
        assert!(matches!(e, TrimerError::ImpossibleMorphology { .. }), "{e}");
        let msg = e.to_string();
        let bound: f64 = msg.split("only for P < ").nth(1).and_then(|t| t.split(' ').next()).and_then(|t| t.parse().ok()).expect(&msg);
        assert!(bound < 0.0, "{msg}");
        // just below the bound it is accepted, just above refused
        let at = |q: f64| Scene::three_beads(g, 5.0, Control::Pressure(q), Morphology::Bridges).unwrap().check_physics();
        assert!(at(bound - 0.05).is_ok() && at(bound + 0.05).is_err(), "bound {bound}");
        // the exact bridges there: the caps just meet at 60 deg
        let b = crate::axisym::solve_bridge(0.1, 5f64.to_radians(), Control::Pressure(bound), crate::axisym::Branch::Stable).unwrap();
        assert!((2.0 * b.filling_angle.to_degrees() - 60.0).abs() < 0.1, "{}", b.filling_angle.to_degrees());
        // a trimer at P = +2 (above the largest pendular-bridge pressure at s = 0.1)
        let sc = Scene::three_beads(g, 5.0, Control::Pressure(2.0), Morphology::Trimer).unwrap();
        let pmax = max_bridge_pressure(0.1, 5f64.to_radians()).unwrap();
        assert!(pmax > 0.9 && pmax < 1.1, "{pmax}");
        let msg = sc.check_physics().unwrap_err().to_string();
        assert!(msg.contains("s12") && msg.contains(&format!("{pmax:.4}")), "{msg}");
        // 0 < P <= P_max: refused as an out-of-range pressure, for each morphology of one liquid body
        for m in [Morphology::Trimer, Morphology::Dimer, Morphology::Chimera] {
            for q in [1e-3, 0.5, pmax] {
                match Scene::three_beads(g, 5.0, Control::Pressure(q), m).unwrap().check_physics() {
                    Err(TrimerError::InvalidInput { field, allowed, .. }) => assert!(field == "pressure" && allowed.contains("P <= 0"), "{allowed}"),
                    other => panic!("{m} at P = {q}: {other:?}"),
                }
            }
        }
        // negative pressures and volume control pass
        assert!(Scene::three_beads(g, 5.0, Control::Pressure(-5.0), Morphology::Trimer).unwrap().check_physics().is_ok());
        assert!(Scene::three_beads(g, 5.0, Control::Pressure(-0.01), Morphology::Trimer).unwrap().check_physics().is_ok());
        // touching beads (the paper's s13 = s23 = 0): their gaps' round-off is no invalid gap
        let touching = Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 };
        assert!(Scene::three_beads(touching, 5.0, Control::Pressure(-5.0), Morphology::Trimer).unwrap().check_physics().is_ok());
        assert!(Scene::three_beads(g, 5.0, Control::Volume(0.05), Morphology::Bridges).unwrap().check_physics().is_ok());
    }
}
