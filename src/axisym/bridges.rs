//! Three communicating pendular bridges: each bridge an exact axisymmetric
//! bridge, all at one Laplace pressure (issue #3, paper section III.C.1).
//!
//! Pressure control: every bridge is the pressure-stable two-sphere bridge at the
//! given P. Volume control: the common P is found with V12 + V13 + V23 = V. The
//! ensemble is followed along the neck radius of the bridge with the widest gap
//! (the "gap bridge", which may legitimately sit between its volume fold and
//! its pressure fold), the other two being pressure-stable bridges at its P.
//!
//! Stability (both limits of section III.C.1), for a solved ensemble:
//! - every bridge must be stable at its own fixed volume (large-neck branch,
//!   dV/dr_n > 0);
//! - volume exchange: with stiffnesses k_i = dP/dV_i along each bridge's family,
//!   the energy sum_i E_i(V_i) restricted to sum_i dV_i = 0 is positive definite
//!   iff e1 = sum k_i > 0 and e2 = k12 k13 + k12 k23 + k13 k23 > 0. The boundary
//!   e2 = 0 is where dV/dP of the ensemble, sum_i 1/k_i = e2/e3, changes sign
//!   through zero: the gap bridge is sucked up by the others. In pressure control
//!   (each bridge exchanging with the reservoir) the condition is k_i > 0 for all;
//!   below the pressure fold of the gap bridge no bridge exists there at all.
//!   [`solve`] reports an ensemble lost either way as
//!   [`TrimerError::VolumeExchange`] naming the bridge that is sucked up;
//! - coalescence: on bead i the two contact circles (half angles beta_ij, beta_ik
//!   about the directions to beads j and k) touch when beta_ij + beta_ik reaches
//!   the angle alpha_i between those directions.

use serde::Serialize;
use std::time::Instant;

use crate::axisym::{self, AxisymBridge, Branch, Family};
use crate::error::{ExchangeWith, Result, TrimerError};
use crate::scene::{Control, Morphology, Scene};
use crate::solution::details::{AxisymBridgeRow, AxisymBridgesDetails, Details, Pair};
use crate::solution::{EngineKind, Provenance, Solution, Termination};

/// The pairs in the order 12, 13, 23 (0-based bead indices).
pub(crate) const PAIRS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];
const PAIR_NAMES: [&str; 3] = ["12", "13", "23"];

/// Stability verdict of an ensemble.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    pub stable: bool,
    /// Why it is unstable (empty when stable).
    pub reason: String,
}

/// Three bridges at one pressure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ThreeBridges {
    pub pressure: f64,
    /// Bridges 12, 13, 23.
    pub bridges: [AxisymBridge; 3],
    pub volume: f64,
    pub energy: f64,
    /// dV/dP of the whole ensemble along its family (sum of the bridges' dV/dP).
    pub dvolume_dpressure: f64,
    /// Contact-line margin on each bead: alpha_i - beta_ij - beta_ik (radians);
    /// negative means the contact lines overlap (coalescence).
    pub coalescence_margin: [f64; 3],
    pub verdict: Verdict,
}

/// Angle at bead i between the directions to the other two beads.
fn vertex_angles(gaps: [f64; 3]) -> [f64; 3] {
    let [d12, d13, d23] = gaps.map(|s| 2.0 + s);
    let ang = |a: f64, b: f64, opp: f64| ((a * a + b * b - opp * opp) / (2.0 * a * b)).clamp(-1.0, 1.0).acos();
    [ang(d12, d13, d23), ang(d12, d23, d13), ang(d13, d23, d12)]
}

fn assess(gaps: [f64; 3], bridges: [AxisymBridge; 3], control: Control) -> ThreeBridges {
    let alpha = vertex_angles(gaps);
    let b = bridges.map(|x| x.filling_angle);
    // bead 1 carries bridges 12, 13; bead 2 carries 12, 23; bead 3 carries 13, 23
    let margin = [alpha[0] - b[0] - b[1], alpha[1] - b[0] - b[2], alpha[2] - b[1] - b[2]];
    let k = bridges.map(|x| x.dpressure_dvolume());
    let dvdp: f64 = bridges.iter().map(|x| x.dvolume_dpressure).sum();
    let mut reasons = Vec::new();
    for (i, m) in margin.iter().enumerate() {
        if *m <= 0.0 {
            let (p, q) = match i {
                0 => ("12", "13"),
                1 => ("12", "23"),
                _ => ("13", "23"),
            };
            reasons.push(format!(
                "coalescence: the contact lines of bridges {p} and {q} touch on bead {} (filling angles sum to {:.3} deg >= {:.3} deg between the bridges)",
                i + 1,
                (alpha[i] - m).to_degrees(),
                alpha[i].to_degrees()
            ));
        }
    }
    for (i, x) in bridges.iter().enumerate() {
        if x.dvolume_dneck <= 0.0 {
            reasons.push(format!("bridge {} is on its small-neck branch (unstable at fixed volume)", PAIR_NAMES[i]));
        }
    }
    match control {
        Control::Volume(_) => {
            let e1 = k[0] + k[1] + k[2];
            let e2 = k[0] * k[1] + k[0] * k[2] + k[1] * k[2];
            if !(e1 > 0.0 && e2 > 0.0) {
                let gap = (0..3).max_by(|&i, &j| gaps[i].total_cmp(&gaps[j])).unwrap_or(0);
                reasons.push(format!(
                    "volume exchange: the bridges are unstable against exchanging liquid (dV/dP of the ensemble = {dvdp:.6e} has crossed zero); bridge {} at the widest gap is sucked up by the others",
                    PAIR_NAMES[gap]
                ));
            }
        }
        Control::Pressure(_) => {
            for (i, ki) in k.iter().enumerate() {
                if *ki <= 0.0 {
                    reasons.push(format!(
                        "volume exchange with the reservoir: bridge {} has dP/dV = {ki:.6e} <= 0 (between its volume and pressure folds)",
                        PAIR_NAMES[i]
                    ));
                }
            }
        }
    }
    ThreeBridges {
        pressure: bridges[0].pressure,
        volume: bridges.iter().map(|x| x.volume).sum(),
        energy: bridges.iter().map(|x| x.energy).sum(),
        dvolume_dpressure: dvdp,
        coalescence_margin: margin,
        verdict: Verdict { stable: reasons.is_empty(), reason: reasons.join("; ") },
        bridges,
    }
}

fn at_pressure(gap: f64, theta0: f64, p: f64) -> Result<AxisymBridge> {
    axisym::solve_bridge(gap, theta0, Control::Pressure(p), Branch::Stable)
}

/// Solves three communicating bridges with gaps [s12, s13, s23] under `control`.
/// `branch` picks the ensemble equilibrium in volume control (Stable: the side
/// of the ensemble fold where the volume grows with the gap bridge's neck); in
/// pressure control the bridges are the pressure-stable ones (`branch` Unstable
/// takes the other root for the gap bridge).
pub fn solve(gaps: [f64; 3], theta0: f64, control: Control, branch: Branch) -> Result<ThreeBridges> {
    control.validate()?;
    let gi = (0..3).max_by(|&i, &j| gaps[i].total_cmp(&gaps[j])).unwrap_or(0);
    match control {
        Control::Pressure(p) => {
            let mut out = Vec::with_capacity(3);
            for (i, s) in gaps.iter().enumerate() {
                let br = if i == gi { branch } else { Branch::Stable };
                let b = axisym::solve_bridge(*s, theta0, control, br).map_err(|e| TrimerError::VolumeExchange {
                    bridge: i,
                    with: ExchangeWith::Reservoir,
                    detail: format!(
                        "bridge {} (gap {s}) does not exist at P = {p}: {e}; below the pressure fold the bridge at this gap is sucked up by the reservoir",
                        PAIR_NAMES[i]
                    ),
                })?;
                out.push(b);
            }
            Ok(assess(gaps, [out[0], out[1], out[2]], control))
        }
        Control::Volume(v) => {
            // the gap bridge's family, entered at a volume it can hold
            let mut fam = None;
            let mut start_v = v / 3.0;
            for _ in 0..8 {
                if let Ok(f) = Family::new(gaps[gi], theta0, start_v) {
                    fam = Some((f, start_v));
                    break;
                }
                start_v *= 3.0;
            }
            let (mut fam, start_v) = fam.ok_or_else(|| {
                TrimerError::NoSolution(format!("no pendular bridge at the widest gap {} holds any volume up to {start_v:.3e}", gaps[gi]))
            })?;
            let others: Vec<usize> = (0..3).filter(|&i| i != gi).collect();
            let mut eval = |rn: f64| -> Option<[AxisymBridge; 3]> {
                let g = fam.at(rn)?;
                let mut all = [g; 3];
                for &i in &others {
                    all[i] = at_pressure(gaps[i], theta0, g.pressure).ok()?;
                }
                Some(all)
            };
            let value = |all: &[AxisymBridge; 3]| -> (f64, f64) {
                let g = &all[gi];
                let vt: f64 = all.iter().map(|x| x.volume).sum();
                let dother: f64 = others.iter().map(|&i| all[i].dvolume_dpressure).sum();
                (vt, g.dvolume_dneck + dother * g.dpressure_dneck)
            };
            // start where the gap bridge holds start_v
            let start_rn = eval_start(&mut eval, gaps[gi], theta0, start_v)?;
            let start = eval(start_rn).ok_or_else(|| TrimerError::NoSolution("three bridges: no ensemble at the starting pressure".into()))?;
            let found = axisym::search_neck(start_rn, start, &mut eval, &value, v, 1e-12 * v, branch);
            match found {
                Ok(all) => Ok(assess(gaps, all, control)),
                Err(ext) => Err(TrimerError::VolumeExchange {
                    bridge: gi,
                    with: ExchangeWith::Bridges,
                    detail: format!(
                        "no {branch} ensemble of three bridges with total volume {v} at gaps [{}]{}: volume-exchange instability, the bridge at the widest gap is sucked up",
                        // the gaps as the user wrote them, not the float noise of |r_i - r_j| - 2
                        gaps.iter().map(|g| format!("{}", (g * 1e12).round() / 1e12)).collect::<Vec<_>>().join(", "),
                        ext.smallest.map(|(_, q)| format!(" (smallest total volume of the ensemble found: {q:.6})")).unwrap_or_default()
                    ),
                }),
            }
        }
    }
}

fn eval_start(eval: &mut dyn FnMut(f64) -> Option<[AxisymBridge; 3]>, gap: f64, theta0: f64, v_gap: f64) -> Result<f64> {
    let b = axisym::solve_bridge(gap, theta0, Control::Volume(v_gap), Branch::Stable)?;
    let mut rn = b.neck_radius;
    for _ in 0..30 {
        if eval(rn).is_some() {
            return Ok(rn);
        }
        rn *= 1.2; // higher pressure, so that the other bridges exist
    }
    Err(TrimerError::NoSolution("three bridges: no common pressure found for the starting guess".into()))
}

/// Solves a three-bead `bridges` scene and fills the Solution contract.
pub fn solve_scene(scene: &Scene, branch: Branch) -> Result<Solution> {
    let t0 = Instant::now();
    if scene.beads.len() != 3 || scene.morphology != Morphology::Bridges {
        return Err(TrimerError::invalid("scene", scene.morphology, "three beads with morphology bridges"));
    }
    let gaps = [scene.gap(0, 1), scene.gap(0, 2), scene.gap(1, 2)].map(|s| s.max(0.0));
    let t = solve(gaps, scene.theta0(), scene.control, branch)?;
    let f = t.bridges.map(|b| b.force);
    let mut fv = [[0.0f64; 3]; 3];
    for (k, &(i, j)) in PAIRS.iter().enumerate() {
        let n = scene.unit(i, j);
        for a in 0..3 {
            // attractive: bead i pulled towards j, j towards i
            fv[i][a] += f[k] * n[a];
            fv[j][a] -= f[k] * n[a];
        }
    }
    let err = t
        .bridges
        .iter()
        .map(|b| axisym::FORCE_ERROR.max((b.force - b.force_contact).abs() / b.force.abs().max(1e-300)))
        .fold(0.0, f64::max);
    let rows: Vec<AxisymBridgeRow> = t
        .bridges
        .iter()
        .zip(Pair::ALL)
        .map(|(b, pair)| AxisymBridgeRow {
            pair,
            gap: b.gap,
            volume: b.volume,
            pressure: b.pressure,
            neck_radius: b.neck_radius,
            filling_angle_deg: b.filling_angle.to_degrees(),
            f_neck: b.force,
            f_contact: b.force_contact,
            dv_dp: b.dvolume_dpressure,
            branch: b.branch,
        })
        .collect();
    Ok(Solution {
        engine: EngineKind::Axisym,
        morphology: Morphology::Bridges,
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: gaps.to_vec(),
        volume: t.volume,
        pressure: t.pressure,
        energy: t.energy,
        f12: f[0],
        f13: Some(f[1]),
        f23: Some(f[2]),
        force_vectors: fv.to_vec(),
        error_estimate: err,
        errors: crate::solution::ErrorBars { f12: Some(err), f13: Some(err), f23: Some(err), pressure: Some(super::FORCE_ERROR), volume: None },
        converged: true,
        termination: Termination::Exact,
        refinements: None,
        facets: None,
        wall_s: t0.elapsed().as_secs_f64(),
        evolver_version: None,
        provenance: Provenance { trimer_version: Solution::crate_version(), tol: Some(axisym::RTOL), ..Default::default() },
        details: Details::AxisymBridges(Box::new(AxisymBridgesDetails {
            bridges: rows,
            volumes: t.bridges.map(|b| b.volume),
            stable: t.verdict.stable,
            stability: if t.verdict.stable { "stable".to_string() } else { t.verdict.reason.clone() },
            dv_dp: t.dvolume_dpressure,
            coalescence_margin_deg: t.coalescence_margin.map(f64::to_degrees),
            branch,
        })),
        output: crate::solution::Output::with_surface(Some(crate::export::LiquidSurface::Exact(
            PAIRS.iter().zip(&t.bridges).map(|(&(i, j), b)| crate::export::PlacedBridge::between(*b, &scene.beads[i], &scene.beads[j])).collect(),
        ))),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertex_angles_of_equilateral_and_right_configurations() {
        let a = vertex_angles([0.0, 0.0, 0.0]);
        for x in a {
            assert!((x - std::f64::consts::FRAC_PI_3).abs() < 1e-14);
        }
        let a = vertex_angles([0.3, 0.0, 0.0]);
        assert!((a.iter().sum::<f64>() - std::f64::consts::PI).abs() < 1e-14);
        assert!(a[2] > a[0]);
    }
}
