//! Evolver sweeps of the dimer (three beads, the bridges 13 and 23
//! coalesced next to bead 3, the throat empty): [`DimerSweep`], the
//! [`SweepSolver`] over [`crate::evolver::dimer`], for the dimer window at
//! s12 = 0 (the paper's section III.A: stable dimers between V ~ 0.115 and
//! ~0.15 with all three beads touching).
//!
//! A point after a converged one starts warm ([`DimerHint`]: that point's
//! flow state, the surface its Newton levels started from, stored in the
//! sweep's [`HintStore`] as `<out>.warm/<row>.dmp`; not its level-0 Newton
//! state, see [`crate::evolver::dimer::WarmStart`]): evolver loads it,
//! moves the target volume in one step, runs a short flow ([`crate::evolver::dimer::DIMER_WARM_BLOCKS`]
//! blocks instead of the cold [`crate::evolver::dimer::DIMER_SOLVE_BLOCKS`])
//! and then the same Newton levels and probes as the cold job
//! ([`crate::evolver::dimer::warm_job`]). A hint fits only at the same gaps
//! and contact angle and at most [`WARM_MAX_VOLUME_STEP`] away in V. When
//! the warm solve fails numerically or ends in anything but a stable dimer
//! (any decay below, the probe's verdict included), the point is solved
//! cold as before and the reason is kept, typed ([`WarmFallback`], in the
//! solution's `details.sweep`), so a warm start can only add points the
//! cold start confirms or finds itself: on the window's walk up the
//! neighbour's state follows the branch towards the fold where the cold
//! start may already leave its basin.
//!
//! # Measured (session 10, s12 = 0, levels 0-1, `/work/runs/warm12`)
//! One run (`acceptance_dimer_warm_starts_match_cold`, load 9-11 on the
//! shared 2-core machine): V = 0.13 cold, 0.135 and 0.14 warm, then both
//! cold.
//!
//! | V | start | wall s | evolver CPU s | F13 | P | E | lowest eigenvalue |
//! |---|---|---|---|---|---|---|---|
//! | 0.13 | cold | 513 | 152.6 (level 0 done at 110) | 5.109821 | -4.143970 | -1.570547 | 18.120 |
//! | 0.135 | warm | 97 | 51.0 (level 0 at 15.4) | 5.137832 +- 1.3e-4 | -4.108366 | -1.591169 | 13.475 |
//! | 0.135 | cold | 493 | 134.8 | 5.137452 +- 9.1e-5 | -4.108665 | -1.591141 | 13.486 |
//! | 0.14 | warm | 118 | 58.7 | 5.192615 | -4.137629 | -1.611749 | 9.083 |
//! | 0.14 | cold | 645 (run beside the others) | 137.7 | 5.193403 +- 3.5e-5 | -4.142184 | -1.611701 | 9.009 |
//!
//! Warm/cold at V = 0.135 in the same run: 0.38 of the evolver CPU, 0.20
//! of the wall time (the load varied during the run; CPU is the robust
//! ratio: the same cold job took 109 s and 135 s of CPU in two runs). The
//! warm start saves the continuation and 40 of the 50 flow blocks, so
//! level 1 (about 35-40 s) is now most of a warm point.
//!
//! The answers: the cold points reproduce window11's bit for bit. Warm and
//! cold agree within the cold point's level-0 -> level-1 change (F13 3.1e-3
//! and 1.2e-3, P 4.5e-4 and 5.3e-3, the eigenvalue 0.66 and 0.82), E within
//! the bars and lower warm (by 2.8e-5 and 4.8e-5: the warm mesh is the
//! better relaxed one tangentially, Newton moving vertices along the
//! normals only). But F13 differs by 3.8e-4 and 7.9e-4, 1.7 and 4.5 times
//! the combined claimed bars, and P by 3.0e-4 and 4.6e-3, 0.4 and 2.2
//! times: the level-1 bars do not cover the spread between two meshes with
//! different flow histories, so the warm start does change F13 and P by
//! more than they claim (reported, not hidden; the ignored test asserts
//! the level-change agreement and prints the bar ratios). A first version
//! started from the level-0 Newton dump: it landed on the warm side too
//! (F13 5.137795 at 0.135, 3.7e-5 from the flow-state start, 3.4e-4 from
//! cold), so the cold mesh is the outlier, not the warm path. Which one the
//! paper's digits need is the error model's question; the cold start's
//! 50-block flow is the same at every point, so cold points stay
//! comparable among themselves.
//!
//! The solve's [`DimerState`] (the flow's decay, else the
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

use std::sync::Arc;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::evolver::Start;
use super::{Converged, DecayKind, HintStore, PointFailure, SweepSolver};
use crate::error::{Result, TrimerError};
use crate::evolver::EvolverOptions;
use crate::evolver::dimer::{DimerOutcome, DimerState, WarmStart};
use crate::evolver::runner::{EvolverRunner, thread_child_cpu_s};
use crate::scene::{Control, Morphology, Scene};
use crate::solution::details::Details;
use crate::solution::{EngineKind, Solution};

/// Largest volume change a warm start takes (one coarse and paper grid step
/// of the dimer window, [`crate::diagram`]'s `dimer_grid`; bisection steps
/// are smaller). Farther hints are not used: the point starts cold.
pub const WARM_MAX_VOLUME_STEP: f64 = 0.005 + 1e-9;

/// The previous converged dimer: its flow state and where it was converged.
#[derive(Clone, Debug, PartialEq)]
pub struct DimerHint {
    /// The `dimer_flow.dmp` text.
    pub(crate) dump: Arc<str>,
    pub(crate) volume: f64,
    pub(crate) gaps: [f64; 3],
    pub(crate) theta0_deg: f64,
}

/// Why a warm-started point was solved cold after all (typed, in `details.sweep`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WarmFallback {
    /// The warm solve failed (evolver error, Newton not converging, output incomplete).
    SolverFailed { reason: String },
    /// The warm solve ended in something other than a stable dimer.
    Decayed { decay: DecayKind, reason: String },
}

/// How the dimer sweep solved a point (`details.sweep` of its solution).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DimerSweepNotes {
    /// `cold`, `warm` or `warm_then_cold`.
    pub start: String,
    /// The volume of the warm start's dump, when one was tried.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_from_volume: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_fallback: Option<WarmFallback>,
}

/// One solver call of a dimer sweep (for the tests and the cost record).
#[derive(Clone, Debug, PartialEq)]
pub struct DimerRecord {
    pub volume: f64,
    pub start: Start,
    /// Wall and evolver CPU time of the whole call, and of the warm attempt alone.
    pub wall_s: f64,
    pub cpu_s: f64,
    pub warm_wall_s: Option<f64>,
    pub warm_cpu_s: Option<f64>,
    pub fallback: Option<WarmFallback>,
}

/// The evolver dimer as a sweep solver.
pub struct DimerSweep<R> {
    pub opts: EvolverOptions,
    pub runner: R,
    /// Start each point from the previous converged one (false: every point cold).
    pub warm: bool,
    /// One record per solver call, in order.
    pub log: Vec<DimerRecord>,
}

impl<R: EvolverRunner> DimerSweep<R> {
    /// With warm starts.
    pub fn new(opts: EvolverOptions, runner: R) -> Self {
        DimerSweep { opts, runner, warm: true, log: Vec::new() }
    }

    /// The settings that change results (for the diagram's spec).
    pub fn settings(&self) -> serde_json::Value {
        let mut s = serde_json::json!({"levels": crate::evolver::dimer::solve_level(&self.opts), "tol": self.opts.tol, "precision": format!("{:?}", self.opts.precision).to_lowercase(), "flow_blocks": crate::evolver::dimer::DIMER_SOLVE_BLOCKS});
        if self.warm {
            s["warm_flow_blocks"] = crate::evolver::dimer::DIMER_WARM_BLOCKS.into();
            s["warm_max_volume_step"] = WARM_MAX_VOLUME_STEP.into();
        }
        s
    }

    /// A hint fits a scene at the same gaps and contact angle, at most [`WARM_MAX_VOLUME_STEP`] away in V.
    fn fits(&self, scene: &Scene, hint: &DimerHint) -> bool {
        let (Control::Volume(v), Some(g)) = (scene.control, scene.gaps3()) else { return false };
        let g = g.as_array().map(|x| x.max(0.0));
        !hint.dump.is_empty() && hint.theta0_deg == scene.theta0_deg && (0..3).all(|k| (g[k] - hint.gaps[k]).abs() < 1e-9) && (v - hint.volume).abs() <= WARM_MAX_VOLUME_STEP
    }

    /// One solve, cold or warm: the solution and its flow-state dump, or a typed failure.
    fn attempt(&self, scene: &Scene, warm: Option<&DimerHint>) -> std::result::Result<(Solution, String), Attempt> {
        let ws = warm.map(|h| WarmStart { dump: &h.dump, volume: h.volume });
        match crate::evolver::dimer::solve_from(scene, &self.opts, &self.runner, Instant::now(), ws) {
            Ok((sol, dump)) => match classify(&sol) {
                None => Ok((sol, dump)),
                Some((kind, reason)) => {
                    // a converged dimer the probe calls unstable: the far side of the
                    // walk's stability change, handed on with its eigenvalue
                    let rejected = sol.converged && sol.morphology == Morphology::Dimer && sol.details.dimer().and_then(|d| d.stability.verdict.as_ref()).is_some_and(|v| !v.stable);
                    Err(Attempt::Decay { kind, reason, unstable: rejected.then(|| Box::new(sol)) })
                }
            },
            // numerical trouble (as the trimer sweep's): the branch is lost here
            Err(e @ (TrimerError::NoSolution(_) | TrimerError::NotConverged { .. } | TrimerError::BlowUp { .. } | TrimerError::AttemptsFailed { .. } | TrimerError::EvolverFailed { .. } | TrimerError::Parse { .. })) => {
                Err(Attempt::Decay { kind: DecayKind::SolverFailed, reason: format!("dimer solve failed: {e}"), unstable: None })
            }
            // a timeout, a missing evolver, I/O: stop the sweep (a rerun resumes)
            Err(e) => Err(Attempt::Fatal(e)),
        }
    }
}

/// A failed attempt: the point's decay (or numerical failure), or fatal.
enum Attempt {
    /// `unstable`: a converged dimer the probe rejected (the sweep's far end)
    Decay { kind: DecayKind, reason: String, unstable: Option<Box<Solution>> },
    Fatal(TrimerError),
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
    type Hint = DimerHint;

    fn engine(&self) -> EngineKind {
        EngineKind::Evolver
    }

    fn supports(&self, morphology: Morphology) -> Result<()> {
        match morphology {
            Morphology::Dimer => Ok(()),
            m => Err(TrimerError::ImpossibleMorphology { morphology: m.to_string(), reason: "the evolver dimer sweep follows the dimer only (--morphology dimer)".into() }),
        }
    }

    fn solve_point(&mut self, scene: &Scene, hint: Option<&DimerHint>) -> std::result::Result<Converged<DimerHint>, PointFailure> {
        let (t0, c0) = (Instant::now(), thread_child_cpu_s());
        let Control::Volume(volume) = scene.control else {
            return Err(PointFailure::Error(TrimerError::invalid("control", "pressure", "the dimer sweep runs in volume control")));
        };
        let warm = hint.filter(|h| self.warm && self.fits(scene, h));
        let mut rec = DimerRecord { volume, start: if warm.is_some() { Start::Warm } else { Start::Cold }, wall_s: 0.0, cpu_s: 0.0, warm_wall_s: None, warm_cpu_s: None, fallback: None };
        let mut result = self.attempt(scene, warm);
        if warm.is_some() {
            rec.warm_wall_s = Some(t0.elapsed().as_secs_f64());
            rec.warm_cpu_s = Some(thread_child_cpu_s() - c0);
            match &result {
                Ok(_) | Err(Attempt::Fatal(_)) => {}
                Err(Attempt::Decay { kind, reason, .. }) => {
                    rec.fallback = Some(match kind {
                        DecayKind::SolverFailed => WarmFallback::SolverFailed { reason: reason.clone() },
                        k => WarmFallback::Decayed { decay: *k, reason: reason.clone() },
                    });
                    rec.start = Start::WarmThenCold;
                    result = self.attempt(scene, None);
                }
            }
        }
        rec.wall_s = t0.elapsed().as_secs_f64();
        rec.cpu_s = thread_child_cpu_s() - c0;
        let fallback = rec.fallback.clone();
        let start = rec.start;
        self.log.push(rec);
        let with_warm = |reason: String| match &fallback {
            Some(WarmFallback::SolverFailed { reason: w } | WarmFallback::Decayed { reason: w, .. }) => format!("warm start: {w}; cold start: {reason}"),
            None => reason,
        };
        match result {
            Ok((mut sol, dump)) => {
                sol.wall_s = t0.elapsed().as_secs_f64();
                let notes = DimerSweepNotes {
                    start: match start {
                        Start::Cold => "cold",
                        Start::Warm => "warm",
                        Start::WarmThenCold => "warm_then_cold",
                    }
                    .into(),
                    warm_from_volume: warm.map(|h| h.volume),
                    warm_fallback: fallback,
                };
                if let Details::EvolverDimer(d) = &mut sol.details {
                    d.sweep = Some(notes);
                }
                let gaps = scene.gaps3().map_or([0.0; 3], |g| g.as_array().map(|x| x.max(0.0)));
                let hint = DimerHint { dump: Arc::from(dump.as_str()), volume, gaps, theta0_deg: scene.theta0_deg };
                Ok(Converged { solution: sol, hint })
            }
            Err(Attempt::Decay { kind, reason, unstable }) => Err(PointFailure::Decay { kind, reason: with_warm(reason), new_morphology: None, unstable }),
            Err(Attempt::Fatal(e)) => Err(PointFailure::Error(e)),
        }
    }

    fn store_hint(&mut self, hint: &DimerHint, store: &HintStore) -> Result<String> {
        if hint.dump.is_empty() {
            return Ok(String::new());
        }
        let name = format!("{}.dmp", store.row());
        store.write(&name, &hint.dump)?;
        Ok(format!("dump={name} volume={} gaps={},{},{} theta={}", hint.volume, hint.gaps[0], hint.gaps[1], hint.gaps[2], hint.theta0_deg))
    }

    fn load_hint(&self, text: &str, store: &HintStore) -> Option<DimerHint> {
        let (mut dump, mut volume, mut gaps, mut theta) = (None, None, None, None);
        for word in text.split_whitespace() {
            let (k, v) = word.split_once('=')?;
            match k {
                "dump" => dump = Some(v.to_string()),
                "volume" => volume = v.parse().ok(),
                "gaps" => gaps = Some(super::hint_gaps(v)?),
                "theta" => theta = v.parse().ok(),
                _ => return None,
            }
        }
        let dump = store.read(&dump?).ok()?;
        Some(DimerHint { dump: Arc::from(dump.as_str()), volume: volume?, gaps: gaps?, theta0_deg: theta? })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evolver::runner::{EvolverJob, FnRunner};
    use crate::scene::Gaps3;

    fn sweep() -> DimerSweep<impl EvolverRunner> {
        DimerSweep::new(EvolverOptions::default(), FnRunner::new(|_: &EvolverJob| Err(TrimerError::NotConverged { reason: "no runs here".into() })))
    }

    fn scene(v: f64) -> Scene {
        Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v), Morphology::Dimer).unwrap()
    }

    /// Hints round-trip through their file; they fit one grid step away at
    /// the same gaps and angle only; an old row's empty text loads none.
    #[test]
    fn dimer_hints_round_trip_and_fit_one_step() {
        let dir = tempfile::tempdir().unwrap();
        let store = HintStore::new(&dir.path().join("d.csv"), 2);
        let mut s = sweep();
        let h = DimerHint { dump: Arc::from("// dump\nvertices\n"), volume: 0.13, gaps: [0.0; 3], theta0_deg: 5.0 };
        let text = s.store_hint(&h, &store).unwrap();
        assert!(text.starts_with("dump=2.dmp ") && !text.contains('\n'), "{text}");
        assert_eq!(s.load_hint(&text, &store), Some(h.clone()));
        assert_eq!(s.load_hint("", &store), None);
        assert!(s.fits(&scene(0.135), &h) && s.fits(&scene(0.1275), &h));
        assert!(!s.fits(&scene(0.14), &h), "two steps away");
        assert!(!s.fits(&scene(0.135), &DimerHint { theta0_deg: 10.0, ..h.clone() }));
        assert!(!s.fits(&scene(0.135), &DimerHint { gaps: [0.01, 0.0, 0.0], ..h.clone() }));
        assert!(!s.fits(&scene(0.135), &DimerHint { dump: Arc::from(""), ..h }));
    }
}
