//! Evolver sweeps of the dimer (three beads, the bridges 13 and 23
//! coalesced next to bead 3, the throat empty): [`DimerSweep`], the
//! [`SweepSolver`] over [`crate::evolver::dimer`], for the dimer window at
//! s12 = 0 (the paper's section III.A: stable dimers between V ~ 0.115 and
//! ~0.15 with all three beads touching).
//!
//! Every point starts cold (the dimer driver's continuation from 20 deg,
//! then its level-0 gradient flow and Newton levels in one evolver job; it
//! has no warm restart), so the hint is empty and a resumed sweep needs no
//! stored surface. The solve's [`DimerState`] (the flow's decay, else the
//! finest Newton level) says how the dimer ends (names as in the paper,
//! which differ from the flow's own labels):
//! - a dimer (the flow did not decay; every Newton level converged, still a
//!   dimer with an open neck) and the probe stable: a point (its trace: the
//!   probe's lowest eigenvalue and d, the distance of the coalescence neck
//!   from bead 3). A flow still moving after its blocks does not count
//!   against it: the flow only prepares Newton's start (session 8's run
//!   classed V = 0.1325-0.14 as failures so, though Newton converged there
//!   in 4-5 steps per level and the probe was stable, lowest eigenvalue
//!   15.7, 13.5, 9.0);
//! - the neck closed onto bead 3 (the flow's `PopOut`, or Newton converged
//!   with d -> 0): the two coalesced bridges separate,
//!   [`DecayKind::DeCoalescence`] (the dimer's end on decreasing V);
//! - the throat filled (the flow's `SnapIn`: its meniscus ran past the line
//!   of centres 12; or Newton converged to a trimer): the dimer becomes a
//!   trimer, the paper's pop-out, [`DecayKind::PopOut`] (its end on
//!   increasing V, a fold, located from the eigenvalue trend);
//! - a converged dimer unstable in the probe:
//!   [`DecayKind::MorphologyChanged`] (an unidentified unstable mode), with
//!   the eigenvalue, and the solution itself as the decay's `unstable` (the
//!   diagram's trace of it, the signed lowest eigenvalue, goes into the
//!   event row: [`crate::diagram::trace`]);
//! - Newton not converging (missed `h_tol` or the confirming bar, a vertex
//!   inside a bead, a state that is neither dimer nor trimer), an evolver
//!   error: [`DecayKind::SolverFailed`] (the diagram reads such a failure as
//!   the fold's far side when the eigenvalue trend supports it,
//!   [`crate::diagram::locate::fold_at_failure`]);
//! - a timeout, a missing evolver, I/O: [`PointFailure::Error`], which stops
//!   the sweep; a rerun resumes.

use super::{Converged, DecayKind, PointFailure, SweepSolver};
use crate::error::{Result, TrimerError};
use crate::evolver::EvolverOptions;
use crate::evolver::dimer::{DimerOutcome, DimerState};
use crate::evolver::runner::EvolverRunner;
use crate::scene::{Morphology, Scene};
use crate::solution::{EngineKind, Solution};

/// The evolver dimer as a sweep solver (cold start at every point).
pub struct DimerSweep<R> {
    pub opts: EvolverOptions,
    pub runner: R,
}

impl<R: EvolverRunner> DimerSweep<R> {
    pub fn new(opts: EvolverOptions, runner: R) -> Self {
        DimerSweep { opts, runner }
    }

    /// The settings that change results (for the diagram's spec).
    pub fn settings(&self) -> serde_json::Value {
        serde_json::json!({"levels": crate::evolver::dimer::solve_level(&self.opts), "tol": self.opts.tol, "precision": format!("{:?}", self.opts.precision).to_lowercase(), "flow_blocks": crate::evolver::dimer::DIMER_SOLVE_BLOCKS})
    }
}

/// How a finished dimer solve ends the sweep at this point, or None when it
/// is a stable dimer point (the module doc's list; typed by
/// [`DimerState`], never by the flow alone).
pub fn classify(sol: &Solution) -> Option<(DecayKind, String)> {
    let Some(d) = sol.details.dimer() else {
        return Some((DecayKind::SolverFailed, "the solve returned no dimer details".into()));
    };
    let lowest = d.stability.verdict.as_ref().map(|v| v.lowest_eigenvalue);
    let flow = match d.dimer_outcome {
        DimerOutcome::Stationary => "flow stationary",
        DimerOutcome::Moving => "flow still moving after its blocks",
        DimerOutcome::PopOut => "flow: neck closed",
        DimerOutcome::SnapIn => "flow: throat filled",
    };
    let at = format!("({flow}, flow d {:.4}, d {}, lowest eigenvalue {})", d.flow.d, d.d.map_or("none".to_string(), |x| format!("{x:.4}")), lowest.map_or("none".to_string(), |l| format!("{l:.4}")));
    match (d.state, d.dimer_outcome) {
        (DimerState::NeckClosed, DimerOutcome::PopOut) => return Some((DecayKind::DeCoalescence, format!("the coalescence neck closed onto bead 3 in the flow: the dimer de-coalesces {at}"))),
        (DimerState::NeckClosed, _) => return Some((DecayKind::DeCoalescence, format!("Newton converged with the coalescence neck closed onto bead 3: the dimer de-coalesces {at}"))),
        (DimerState::ThroatFilled, DimerOutcome::SnapIn) => return Some((DecayKind::PopOut, format!("the throat meniscus ran past the line of centres 12 in the flow: the liquid fills the throat (pop-out into a trimer) {at}"))),
        (DimerState::ThroatFilled, _) => return Some((DecayKind::PopOut, format!("Newton converged to a trimer from the flow state: the liquid fills the throat (pop-out into a trimer) {at}"))),
        (DimerState::NotConverged, _) => return Some((DecayKind::SolverFailed, format!("Newton did not converge to a dimer (newton_failed_at {:?}) {at}", d.newton_failed_at))),
        (DimerState::Dimer, _) => {}
    }
    if !sol.converged || sol.morphology != Morphology::Dimer {
        return Some((DecayKind::SolverFailed, format!("not converged as a dimer ({}) {at}", sol.morphology)));
    }
    match d.stability.verdict.as_ref() {
        Some(v) if v.stable => None,
        Some(v) => Some((DecayKind::MorphologyChanged, format!("unstable: index {} in the probe {at}", v.hessian_index))),
        None => Some((DecayKind::SolverFailed, format!("no stability verdict ({}) {at}", d.stability.stability_error.clone().unwrap_or_default()))),
    }
}

impl<R: EvolverRunner> SweepSolver for DimerSweep<R> {
    type Hint = ();

    fn engine(&self) -> EngineKind {
        EngineKind::Evolver
    }

    fn supports(&self, morphology: Morphology) -> Result<()> {
        match morphology {
            Morphology::Dimer => Ok(()),
            m => Err(TrimerError::ImpossibleMorphology { morphology: m.to_string(), reason: "the evolver dimer sweep follows the dimer only (--morphology dimer)".into() }),
        }
    }

    fn solve_point(&mut self, scene: &Scene, _hint: Option<&()>) -> std::result::Result<Converged<()>, PointFailure> {
        let sol = match crate::evolver::solve(scene, &self.opts, &self.runner) {
            Ok(s) => s,
            // numerical trouble (as the trimer sweep's): the branch is lost here
            Err(e @ (TrimerError::NoSolution(_) | TrimerError::NotConverged { .. } | TrimerError::BlowUp { .. } | TrimerError::AttemptsFailed { .. } | TrimerError::EvolverFailed { .. } | TrimerError::Parse { .. })) => {
                return Err(PointFailure::Decay { kind: DecayKind::SolverFailed, reason: format!("dimer solve failed: {e}"), new_morphology: None, unstable: None });
            }
            // a timeout, a missing evolver, I/O: stop the sweep (a rerun resumes)
            Err(e) => return Err(PointFailure::Error(e)),
        };
        match classify(&sol) {
            None => Ok(Converged { solution: sol, hint: () }),
            Some((kind, reason)) => {
                // a converged dimer the probe calls unstable: the far side of the
                // walk's stability change, handed on with its eigenvalue
                let rejected = sol.converged && sol.morphology == Morphology::Dimer && sol.details.dimer().and_then(|d| d.stability.verdict.as_ref()).is_some_and(|v| !v.stable);
                Err(PointFailure::Decay { kind, reason, new_morphology: None, unstable: rejected.then(|| Box::new(sol)) })
            }
        }
    }
}
