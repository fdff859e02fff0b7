//! Evolver sweeps of the trimer (three beads, liquid filling the throat):
//! [`TrimerSweep`], the [`SweepSolver`] over [`crate::evolver::trimer`] whose
//! hint is the previous converged point's level-0 surface.
//!
//! Each point after the first restarts evolver from the previous point's
//! converged level-0 dump ([`TrimerHint`], [`WARM_LEVEL`]): the script (job
//! `three_warm`, [`warm_script`]) moves the target volume in the driver's
//! Newton volume steps (`vstep`, [`crate::evolver::trimer::datafile::volume_step_targets`])
//! and then the beads to the new gaps in the driver's Newton bead steps
//! (`bstep`, [`crate::evolver::trimer::datafile::gap_step_lines`]); each step settles
//! (groom, Newton, merge free vertices squeezed onto a bead into the contact
//! line, groom, Newton, checks, the mirror check;
//! [`crate::evolver::trimer::datafile::volume_step_procedures`]), then the script
//! converges level 0 as the cold path does (`converge_level` with the
//! level-0 cycles), prints and dumps it; the refined levels and the
//! stability probe follow as in the driver
//! ([`crate::evolver::trimer::continue_level`]). Warm and cold points so have
//! the same levels and the same estimate. A point without a usable hint, or
//! whose warm start fails numerically, starts cold (the driver's
//! continuation from 50 deg, [`crate::evolver::trimer::run_levels`], which
//! below V = 0.2 also reaches the target by Newton volume steps from its
//! anchor). The hint dump is stored in the sweep's [`HintStore`]
//! (`<out>.warm/<row>.dmp`) before its row, and the row's `warm` text names
//! it together with the point's d, h, claimed error and stability verdict,
//! so that a resumed sweep restarts from the same surface and classifies the
//! next failure the same way.
//!
//! Outcomes of a point (names as in the paper's section III.A):
//! - a converged, stable trimer with h >= [`H_BURST`] and d >= [`D_DECOAL`]:
//!   a point;
//! - the surface converged as a dimer (the outer meniscus in the gap jumped
//!   into the throat: the seam crossing moved to bead 3's side of the line of
//!   centres of beads 1, 2): [`DecayKind::SnapIn`] (the paper's name for the
//!   instability that ends the trimer branch by such a jump; the pop-out is
//!   the dimer's reverse jump on increasing volume), new morphology dimer;
//!   unless the family crossed the seam line continuously (warm from a
//!   stable point, d moved by at most [`D_CONTINUOUS`] per
//!   [`D_CONTINUOUS_STEP`] of volume): then the point is
//!   judged as a trimer point and the family goes on to its fold. Measured
//!   at s12 = 0.25: the meniscus crossed the line of centres at V 0.33 with
//!   lowest eigenvalue 5.05 and receded 0.14 into the throat before the fold
//!   near V 0.30; at s12 0.3 it crossed at V 0.417 with 4.95;
//! - the driver's burst (a Newton step's surface crossed its mirror image
//!   z = 0: the throat lamella closed; `TRIMER burst`, the
//!   [`TrimerError::Burst`] of [`crate::evolver::trimer::run_prepared_job`]),
//!   with the volumes of the last
//!   step that held and of the crossing in the reason, or a converged
//!   surface with lamella thickness below [`H_BURST`]: [`DecayKind::Burst`];
//! - a converged surface with meniscus distance d below [`D_DECOAL`]:
//!   [`DecayKind::DeCoalescence`];
//! - a negative eigenvalue of the probe on a converged surface (symmetric
//!   modes of the quarter model), on a finest level that was converged
//!   grooming first (the driver redoes a finest level converged Newton-first
//!   and found unstable grooming first,
//!   [`crate::evolver::trimer::regroom_unstable`]: Newton also converges to
//!   saddles; when that redo fails the point is a numerical failure): burst when the previous point's h was
//!   below [`H_NEAR`], de-coalescence when its d was below [`D_NEAR`],
//!   otherwise [`DecayKind::MorphologyChanged`] (the mode is not
//!   identified); the reason carries the eigenvalue;
//! - a failed solve (evolver error, geometry check, not converged), warm and
//!   then cold: [`DecayKind::SolverFailed`], never a physical decay; the
//!   reason carries both errors with evolver's log tail and the previous
//!   point's d and h (so a reader sees how close the branch was to a burst);
//! - a timeout, a missing evolver, I/O: [`PointFailure::Error`], which stops
//!   the sweep; a rerun resumes from the last finished point's stored dump.

use std::sync::Arc;
use std::time::Instant;

use super::evolver::Start;
use super::{Converged, DecayKind, HintStore, PointFailure, SweepSolver};
use crate::evolver::trimer::datafile::{ModelKind, SQUEEZE_TOL, ScriptSpec, ThreeModel, restart_script, gap_step_lines, volume_step_lines, volume_step_procedures, volume_step_targets};
use crate::evolver::EvolverOptions;
use crate::evolver::trimer::{TRIMER_ANCHOR, issues_text, LevelIssue, ThreeRun, ThreeSettings, continue_level, force_estimates, run_levels, run_prepared_job, run_result, termination};
use crate::error::{progress_text, Result, TrimerError};
use crate::evolver::runner::{EvolverJob, EvolverRunner};
use crate::scene::{Control, Morphology, Scene};
use crate::solution::details::{Details, TrimerSweepNotes};
use crate::solution::{EngineKind, Solution};
use crate::evolver::template::fmt_num;

/// Lamella thickness below which the trimer counts as burst (the paper's
/// burst: the two throat menisci collide, h -> 0). Level-1 edges in the
/// throat are about 0.02 long.
pub(crate) const H_BURST: f64 = 0.02;

/// A failed or unstable point whose predecessor had h below this is a burst.
pub(crate) const H_NEAR: f64 = 0.05;

/// Meniscus distance below which the trimer counts as de-coalesced (d -> 0).
pub(crate) const D_DECOAL: f64 = 0.01;

/// A failed or unstable point whose predecessor had d below this is a de-coalescence.
pub(crate) const D_NEAR: f64 = 0.03;

/// The level a warm start restarts at and whose dump is the hint. Level 0
/// (1536 facets in the quarter model) carries the Newton volume steps
/// (`vstep`, with the squeeze of free vertices onto the receding contact
/// line): from a loaded level-1 dump a bare Newton after a volume step of
/// 0.005 met an indefinite Hessian and evolver aborted (measured at
/// s12 = 0.1, V 0.2 -> 0.195), while the cold driver's level-0 volume steps
/// follow the branch from V = 0.2 down to 0.12; restarting at level 0 also
/// gives warm points the cold points' levels and estimate.
pub(crate) const WARM_LEVEL: u32 = 0;

/// The second warm attempt, after one with the driver's Newton volume
/// steps failed numerically, splits each of those steps
/// ([`crate::evolver::trimer::datafile::volume_step_targets`]) into this many. At
/// s12 = 0.1 (level 0) steps of 0.005 from V = 0.12 failed (evolver ERROR
/// 2552, an indefinite Hessian) at 0.115 -> 0.11 warm and at 0.12 -> 0.115
/// cold, while warm steps of 0.0025 and 0.00125 took the branch to 0.1125
/// and 0.11125 (measured before the driver's steps were capped at 2 % of V).
pub(crate) const FINE_VOLUME_SPLIT: usize = 4;

/// The morphologies a trimer sweep follows.
pub(crate) fn supports_morphology(morphology: Morphology) -> Result<()> {
    match morphology {
        Morphology::Trimer => Ok(()),
        m => Err(TrimerError::ImpossibleMorphology {
            morphology: m.to_string(),
            reason: "the three-bead evolver sweep follows the trimer only (--morphology trimer); three separate bridges: --engine axisym".into(),
        }),
    }
}

/// The previous converged point: its warm-level surface and its descriptors.
#[derive(Clone, Debug, PartialEq)]
pub struct TrimerHint {
    /// The dump's text, of refinement level `level`.
    pub(crate) dump: Arc<str>,
    pub(crate) level: u32,
    /// Gaps (s12, s13, s23), total volume and contact angle it was converged at.
    pub(crate) gaps: [f64; 3],
    pub(crate) volume: f64,
    pub(crate) theta0_deg: f64,
    pub(crate) model: ModelKind,
    /// Meniscus distance and lamella thickness at the finest level.
    pub(crate) d: Option<f64>,
    pub(crate) h: Option<f64>,
    /// The point's claimed relative error and stability verdict (for the record).
    pub(crate) error: f64,
    pub(crate) stable: Option<bool>,
    pub(crate) lowest_eigenvalue: Option<f64>,
}

/// One solver call of a trimer sweep, for the summary and the tests.
#[derive(Clone, Debug, PartialEq)]
pub struct TrimerRecord {
    pub gaps: [f64; 3],
    pub volume: f64,
    pub start: Start,
    /// Wall time of the whole call (both attempts), seconds.
    pub wall_s: f64,
    /// Wall time of the warm attempt alone, when it ran.
    pub warm_wall_s: Option<f64>,
    pub f12: Option<f64>,
    pub f13: Option<f64>,
    pub pressure: Option<f64>,
    pub d: Option<f64>,
    pub h: Option<f64>,
    pub error_estimate: Option<f64>,
    pub stable: Option<bool>,
    pub lowest_eigenvalue: Option<f64>,
    /// What the finest level's surface is.
    pub(crate) morphology: Option<Morphology>,
    /// The warm start was redone with each volume step split in [`FINE_VOLUME_SPLIT`] after the one
    /// with the driver's steps failed numerically (`coarse_failure`: why, when the fine one worked).
    pub fine_volume_steps: bool,
    pub coarse_failure: Option<String>,
    /// The lowest eigenvalue of a Newton-first finest level found unstable
    /// and redone grooming first (by [`crate::evolver::trimer::regroom_unstable`]), per attempt that did so.
    pub newton_first_unstable: Vec<f64>,
    /// Why the point failed (empty if it did not).
    pub failure: String,
}

/// The evolver trimer as a sweep solver.
pub struct TrimerSweep<R: EvolverRunner> {
    pub(crate) opts: EvolverOptions,
    pub runner: R,
    /// Restart each point from the previous one's surface (false: every point cold).
    pub(crate) warm: bool,
    /// One record per solver call, in order.
    pub log: Vec<TrimerRecord>,
}

fn gaps_of(scene: &Scene) -> Result<[f64; 3]> {
    // as the engines see them: rounding of the bead positions clamped
    scene.gaps3().map(|g| g.as_array().map(|x| x.max(0.0))).ok_or_else(|| TrimerError::invalid("beads", scene.beads.len(), "the trimer sweep needs three beads"))
}

fn volume_of(scene: &Scene) -> Result<f64> {
    match scene.control {
        Control::Volume(v) => Ok(v),
        Control::Pressure(p) => Err(TrimerError::invalid("control", format!("pressure {p}"), "the trimer sweep runs in volume control (--param volume, or --param gap with --volume)")),
    }
}

/// The warm-restart script: from the hint's level-0 dump (loaded as the
/// datafile), move the target volume to `scene`'s in the driver's Newton
/// volume steps (`vstep`; each split into `split` when > 1), then the beads
/// to `scene`'s gaps in the driver's Newton bead steps (`bstep`,
/// [`gap_step_lines`]); every step settles (groom, Newton, squeeze, groom,
/// Newton, checks) and stops the script with `TRIMER fail` or `TRIMER
/// burst` when it fails or the surface crosses a mirror plane
/// ([`volume_step_procedures`]). Then level 0 converges as in the cold path
/// (`converge_level`, `set.level0_cycles` cycles), is checked, printed
/// (`TRIMER level`) and dumped as `three_L0.dmp`.
pub(crate) fn warm_script(scene: &Scene, model: &ThreeModel, hint: &TrimerHint, set: &ThreeSettings, split: usize) -> Result<String> {
    if split == 0 {
        return Err(TrimerError::invalid("volume step split", split, "at least 1"));
    }
    if hint.level != WARM_LEVEL {
        return Err(TrimerError::invalid("warm hint level", hint.level, format!("a warm start restarts from a level-{WARM_LEVEL} dump")));
    }
    let spec = ScriptSpec {
        stages: Vec::new(),
        levels: 0,
        g_block: set.g_block,
        stage_blocks: set.stage_blocks,
        h_tol: set.h_tol,
        max_hessian: set.max_hessian,
        max_cycles: set.max_cycles,
        pressure_control: false,
        pressure_target: None,
        pre_refine: 0,
        guards: true,
        stability: None,
        level0_cycles: set.level0_cycles,
        pre_newton_blocks: 0,
        volume_steps: None,
        gap_steps: None,
        pressure_steps: None,
    };
    let copies = model.kind.copies();
    let mut moves = volume_step_procedures(model, SQUEEZE_TOL)?;
    moves.push_str("e_level := 0;\n");
    // volume: the driver's Newton volume steps (stages 301, 302, ...)
    moves.push_str(&vstep_lines(hint.volume, volume_of(scene)?, copies, split));
    // gaps: the driver's Newton bead steps (stages 501, 502, ...)
    moves.push_str(&gap_step_lines(hint.gaps, gaps_of(scene)?, 501)?);
    restart_script(model, &spec, &moves, set.level0_cycles)
}

/// Newton volume steps from total volume `from` to `to`: the driver's
/// ([`volume_step_lines`], stages 301, 302, ...) for `split` = 1, each of
/// its steps ([`volume_step_targets`]) split into `split` equal ones otherwise.
pub(crate) fn vstep_lines(from: f64, to: f64, copies: f64, split: usize) -> String {
    if split <= 1 {
        return volume_step_lines(from, to, copies);
    }
    let mut s = String::new();
    let mut prev = from;
    let mut k = 0;
    for v in volume_step_targets(from, to) {
        for j in 1..=split {
            let t = if j == split { v } else { prev + (v - prev) * j as f64 / split as f64 };
            k += 1;
            s.push_str(&format!("stage := {}; vstep({});\n", 300 + k, fmt_num(t / copies)));
        }
        prev = v;
    }
    s
}

/// A failed attempt: physical (numerical trouble or a decay) or not (stop the sweep).
enum Failed {
    /// The solve did not deliver a trustworthy surface (retry cold).
    Numerical(String),
    /// The surface is there and says the trimer decayed (no retry).
    Decay { kind: DecayKind, reason: String, new_morphology: Option<Morphology> },
    Fatal(TrimerError),
}

/// Deepest mirror crossing (below z = 0, in R) that still counts as the
/// lamella closing rather than a Newton step that blew up. A closing lamella
/// crosses by a fraction of a level-0 edge (about 0.04); the blown-up steps
/// measured at s12 = 0.1 (V 0.17 -> 0.16 and 0.165 -> 0.1625, grooming one
/// block per step instead of two) threw vertices 1.1e5 and 4.9e8 across, at
/// a body volume of 2.73 and -1263 (Newton had hit its step cap).
pub(crate) const BURST_MAX_DEPTH: f64 = 0.1;

/// Whether a mirror crossing is the trimer's burst: the surface is sane at
/// the crossing (depth within [`BURST_MAX_DEPTH`], the volume between the
/// steps' start and target within 10 % of the target). Otherwise the Newton
/// step blew up: numerical trouble (retried with finer steps, then cold),
/// not a line point.
fn plausible_burst(volume_burst: f64, depth: f64, from: Option<f64>, target: Option<f64>) -> bool {
    let in_range = match (from, target) {
        (Some(a), Some(b)) => {
            let slack = 0.1 * b.abs();
            volume_burst >= a.min(b) - slack && volume_burst <= a.max(b) + slack
        }
        _ => true,
    };
    volume_burst.is_finite() && depth.is_finite() && depth >= -BURST_MAX_DEPTH && in_range
}

/// Errors of a solve: a burst in the driver's Newton steps (a decay,
/// bracketed by the step volumes; `prev_volume`: the volume the steps
/// started from, `target`: the scene's), a blown-up Newton step or other
/// numerical trouble, or fatal (stop the sweep).
fn failed_of(e: TrimerError, prev_volume: Option<f64>, target: Option<f64>) -> Failed {
    if let TrimerError::Burst { volume_burst, depth, .. } = &e
        && !plausible_burst(*volume_burst, *depth, prev_volume, target)
    {
        return Failed::Numerical(format!("a Newton step blew up (not a burst: crossing depth {depth:.3e}, volume {volume_burst:.5}): {e}"));
    }
    if let TrimerError::Burst { volume_burst, held, .. } = &e {
        let held = held.map(|h| h.volume).filter(|v| v.is_finite()).or(prev_volume).map_or("the start".to_string(), |v| format!("V = {v:.5}"));
        return Failed::Decay { kind: DecayKind::Burst, reason: format!("burst between {held} and V = {volume_burst:.5} (the throat lamella closed in the Newton steps): {e}"), new_morphology: None };
    }
    match e {
        TrimerError::NoSolution(r) => Failed::Numerical(format!("no solution: {r}")),
        TrimerError::NotConverged { reason } => Failed::Numerical(format!("not converged: {reason}")),
        e @ (TrimerError::BlowUp { .. } | TrimerError::AttemptsFailed { .. }) => Failed::Numerical(e.to_string()),
        TrimerError::EvolverFailed { job, reason, last_progress, log_tail, .. } => {
            Failed::Numerical(format!("evolver run {job} failed: {reason}{}; log tail: {log_tail}", progress_text(&last_progress)))
        }
        TrimerError::Parse { what, log_tail } => Failed::Numerical(format!("evolver output incomplete: {what}; log tail: {log_tail}")),
        e => Failed::Fatal(e),
    }
}

/// What an unidentified failure (or unstable mode) next to a point with
/// descriptors (d, h) most likely is.
fn kind_near(d: Option<f64>, h: Option<f64>) -> DecayKind {
    if h.is_some_and(|h| h < H_NEAR) {
        DecayKind::Burst
    } else if d.is_some_and(|d| d < D_NEAR) {
        DecayKind::DeCoalescence
    } else {
        DecayKind::MorphologyChanged
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or("none".into(), |v| format!("{v:.4}"))
}

/// Largest change of the meniscus distance d from the warm start's point to
/// a surface that converged across the seam line (classified a dimer) for
/// which the family crossed continuously instead of snapping in. Measured
/// with the special normal of [`crate::evolver::trimer::datafile::SN_MARGIN`]:
/// continuous crossings changed d by 0.014 (s12 = 0.25, V 0.33 -> 0.325,
/// lowest eigenvalue 5.05 -> 4.67) and 0.0024 (s12 = 0.3, V 0.4175 ->
/// 0.41625, 4.95 before); a snap-in moves the meniscus from the line of
/// centres to the dimer's, near bead 3.
pub(crate) const D_CONTINUOUS: f64 = 0.05;

/// The volume step [`D_CONTINUOUS`] was measured over (the fine walks'
/// 0.005). A longer warm step may move d proportionally further: d(V) along
/// the crossing family has slope 3-5 (s12 = 0.2: 0.7268 at V 0.26, 0.6813 at
/// 0.245, 0.6567 at 0.24), so the coarse sweep's 0.02 step moves it 0.07,
/// which a fixed bound of 0.05 read as a snap-in (session 10's rerun of the
/// 0.2 family). A snap-in moves the meniscus to the dimer's, near bead 3 (d
/// well below the trimer's 0.65-0.75 here), far beyond either bound.
pub(crate) const D_CONTINUOUS_STEP: f64 = 0.005;

/// Whether a surface with meniscus distance `d` that converged across the
/// seam line at volume `volume` continues the family of `prev` (its warm
/// start): `prev` was stable and d moved by at most [`D_CONTINUOUS`] per
/// [`D_CONTINUOUS_STEP`] of volume (at least [`D_CONTINUOUS`]).
fn crossed_continuously(prev: Option<&TrimerHint>, d: Option<f64>, volume: f64) -> bool {
    prev.is_some_and(|p| {
        let bound = D_CONTINUOUS * ((volume - p.volume).abs() / D_CONTINUOUS_STEP).max(1.0);
        p.stable == Some(true) && matches!((p.d, d), (Some(a), Some(b)) if (a - b).abs() <= bound)
    })
}

/// The verdict on a finished run (see the module docs); `prev` is the point
/// the run was warm-started from.
fn verdict(run: &ThreeRun, prev: Option<&TrimerHint>, volume: f64) -> std::result::Result<(), Failed> {
    let last = run.levels.last().ok_or_else(|| Failed::Numerical("the run has no level".into()))?;
    if !last.issues.is_empty() {
        return Err(Failed::Numerical(format!("level {}: {}", last.level, issues_text(&last.issues))));
    }
    let a = &last.analysis;
    let (d, h) = (a.d, a.h);
    // Across the seam line, warm from a stable point of the family and with d
    // moved continuously: the family itself crossed (above the cusp, and below
    // it before its fold); it goes on, and the fold (eigenvalue -> 0) or a
    // jump ends it.
    let continuous = crossed_continuously(prev, d, volume);
    match a.morphology {
        Morphology::Trimer => {}
        Morphology::Dimer if continuous => {}
        Morphology::Dimer => {
            return Err(Failed::Decay {
                kind: DecayKind::SnapIn,
                reason: format!("the meniscus in the gap snapped into the throat: the surface converged as a dimer (d {}, h {})", opt(d), opt(h)),
                new_morphology: Some(Morphology::Dimer),
            });
        }
        m => {
            return Err(Failed::Decay {
                kind: DecayKind::MorphologyChanged,
                reason: format!("the interface no longer crosses the seam line: the surface is {m} (h {})", opt(h)),
                new_morphology: None,
            });
        }
    }
    if let Some(h) = h.filter(|h| *h < H_BURST) {
        return Err(Failed::Decay { kind: DecayKind::Burst, reason: format!("lamella thickness h = {h:.4} < {H_BURST} (d {})", opt(d)), new_morphology: None });
    }
    if let Some(d) = d.filter(|d| *d < D_DECOAL) {
        return Err(Failed::Decay { kind: DecayKind::DeCoalescence, reason: format!("meniscus distance d = {d:.4} < {D_DECOAL} (h {})", opt(h)), new_morphology: None });
    }
    if let Some(st) = run.stability.first().filter(|s| !s.stable) {
        if let Some(e) = &last.regroom_error {
            // Newton-first and unstable, and the groomed redo failed: not trusted
            return Err(Failed::Numerical(format!(
                "level {} converged Newton-first to an unstable state (Hessian index {}, lowest eigenvalue {:.4e}) and its groomed redo failed: {e}",
                last.level, st.index, st.lowest_eigenvalue
            )));
        }
        return Err(Failed::Decay {
            kind: kind_near(d, h),
            reason: format!(
                "unstable at fixed V (Hessian index {}, lowest eigenvalue {:.4e}, level {}{}; d {}, h {})",
                st.index,
                st.lowest_eigenvalue,
                last.level,
                if st.symmetric_modes_only { ", symmetric modes" } else { "" },
                opt(d),
                opt(h)
            ),
            new_morphology: None,
        });
    }
    Ok(())
}

/// The sweep's record of a finished trimer run.
fn solution_of(scene: &Scene, run: &ThreeRun, opts: &EvolverOptions, runner: &dyn EvolverRunner, wall_s: f64) -> Solution {
    let last = run.levels.last().expect("verdict checked the levels");
    let est = force_estimates(&run.levels);
    let termination = termination(run, &est, opts.tol);
    let mut sol = run_result(scene, run, &est, last.issues.is_empty(), termination, opts, runner);
    sol.wall_s = wall_s;
    sol
}

impl<R: EvolverRunner> TrimerSweep<R> {
    pub fn new(opts: EvolverOptions, runner: R, warm: bool) -> Self {
        TrimerSweep { opts, runner, warm, log: Vec::new() }
    }

    /// The finest level of each point: max_refinements clamped to 1..=3.
    /// Every point runs levels 0..=finest, a cold one from the continuation,
    /// a warm one from the previous point's level-0 dump ([`WARM_LEVEL`]).
    pub(crate) fn levels(&self) -> u32 {
        self.opts.max_refinements.clamp(1, 3)
    }

    /// The settings that change results, for the sweep header.
    pub fn settings(&self) -> serde_json::Value {
        serde_json::json!({
            "tol": self.opts.tol,
            "levels": self.levels(),
            "model": if self.opts.full { "full" } else { "mirrors" },
            "precision": self.opts.precision,
            "warm_starts": self.warm,
            "warm_level": WARM_LEVEL,
            "volume_step": crate::evolver::trimer::datafile::VOLUME_STEP,
            "volume_step_rel": crate::evolver::trimer::datafile::VOLUME_STEP_REL,
            "fine_volume_split": FINE_VOLUME_SPLIT,
            "gap_step": crate::evolver::trimer::datafile::GAP_STEP,
            "h_burst": H_BURST,
            "d_decoalescence": D_DECOAL,
        })
    }

    fn cold(&self, scene: &Scene) -> Result<ThreeRun> {
        let set = ThreeSettings { levels: self.levels(), eigen: true, ..ThreeSettings::for_scene(scene) };
        run_levels(scene, &self.opts, &set, &self.runner)
    }

    /// The warm job (`three_warm`, or `three_warm_fine` with each volume step split in `split`) and the refined levels.
    fn warm_run(&self, scene: &Scene, hint: &TrimerHint, split: usize) -> Result<ThreeRun> {
        let base = ThreeSettings::for_scene(scene);
        let model = ThreeModel::for_scene(scene, self.opts.full)?;
        let script = warm_script(scene, &model, hint, &base, split)?;
        let name = if split <= 1 { "three_warm" } else { "three_warm_fine" };
        let job = EvolverJob { name: name.into(), datafile: hint.dump.to_string(), script, outputs: vec![ScriptSpec::dump_name(WARM_LEVEL)], timeout: self.opts.timeout };
        let mut run = run_prepared_job(scene, model, &job, &self.runner)?;
        // Level 0 runs `level0_cycles` cycles and is not expected to meet the
        // convergence bar (as in the cold path); its geometry must be sound.
        if let Some(l) = run.levels.last() {
            let bad = l.issues.iter().any(|i| !matches!(i, LevelIssue::NotConverged { .. }));
            if l.level != WARM_LEVEL || bad {
                return Err(TrimerError::NotConverged { reason: format!("warm level {}: {}", l.level, issues_text(&l.issues)) });
            }
        }
        let levels = self.levels();
        for k in WARM_LEVEL + 1..=levels {
            continue_level(scene, &self.opts, &ThreeSettings { eigen: k == levels, ..base.clone() }, &mut run, &self.runner)?;
        }
        Ok(run)
    }

    /// One attempt: warm from `hint` with the driver's Newton volume steps each split into `split`, or cold.
    fn attempt(&self, scene: &Scene, warm: Option<(&TrimerHint, usize)>, saddles: &mut Vec<f64>) -> std::result::Result<ThreeRun, Failed> {
        let run = match warm {
            Some((h, split)) => self.warm_run(scene, h, split),
            None => self.cold(scene),
        }
        .map_err(|e| failed_of(e, Some(warm.map_or(TRIMER_ANCHOR.volume, |(h, _)| h.volume)), volume_of(scene).ok()))?;
        // (an unstable Newton-first finest level was redone grooming first by the driver)
        if let Some(low) = run.levels.last().and_then(|l| l.newton_first_unstable) {
            saddles.push(low);
        }
        verdict(&run, warm.map(|(h, _)| h), volume_of(scene).map_err(Failed::Fatal)?).map(|_| run)
    }

    /// A hint fits a scene when it is a level-0 surface of the scene's model and contact angle.
    fn fits(&self, scene: &Scene, hint: &TrimerHint) -> bool {
        hint.level == WARM_LEVEL && hint.theta0_deg == scene.theta0_deg && ThreeModel::for_scene(scene, self.opts.full).is_ok_and(|m| m.kind == hint.model) && volume_of(scene).is_ok()
    }
}

impl<R: EvolverRunner> SweepSolver for TrimerSweep<R> {
    type Hint = TrimerHint;

    fn engine(&self) -> EngineKind {
        EngineKind::Evolver
    }

    fn supports(&self, morphology: Morphology) -> Result<()> {
        supports_morphology(morphology)
    }

    /// The finest level's surface, unfolded by the sweep runner.
    fn exports_surfaces(&self) -> Result<()> {
        Ok(())
    }

    fn solve_point_with_surface(&mut self, scene: &Scene, hint: Option<&TrimerHint>) -> std::result::Result<Converged<TrimerHint>, PointFailure> {
        let was = std::mem::replace(&mut self.opts.surface, true);
        let r = self.solve_point(scene, hint);
        self.opts.surface = was;
        r
    }

    fn solve_point(&mut self, scene: &Scene, hint: Option<&TrimerHint>) -> std::result::Result<Converged<TrimerHint>, PointFailure> {
        let t0 = Instant::now();
        let gaps = gaps_of(scene)?;
        let volume = volume_of(scene)?;
        let warm = hint.filter(|h| self.warm && self.fits(scene, h));
        let mut rec = TrimerRecord {
            gaps,
            volume,
            start: if warm.is_some() { Start::Warm } else { Start::Cold },
            wall_s: 0.0,
            warm_wall_s: None,
            f12: None,
            f13: None,
            pressure: None,
            d: None,
            h: None,
            error_estimate: None,
            stable: None,
            lowest_eigenvalue: None,
            morphology: None,
            fine_volume_steps: false,
            coarse_failure: None,
            newton_first_unstable: Vec::new(),
            failure: String::new(),
        };
        let mut saddles = Vec::new();
        let mut result = self.attempt(scene, warm.map(|h| (h, 1)), &mut saddles);
        let mut warm_failure = None;
        if let Some(h) = warm {
            // a numerical failure: warm again with fine volume steps (when the
            // volume moves by more than one), then cold
            if let Err(Failed::Numerical(reason)) = &result {
                let coarse = reason.clone();
                if (volume - h.volume).abs() > 1e-12 {
                    rec.fine_volume_steps = true;
                    result = self.attempt(scene, Some((h, FINE_VOLUME_SPLIT)), &mut saddles);
                    warm_failure = match &result {
                        Err(Failed::Numerical(fine)) => Some(format!("{coarse}; with each volume step split in {FINE_VOLUME_SPLIT}: {fine}")),
                        _ => None,
                    };
                    if warm_failure.is_none() {
                        rec.coarse_failure = Some(coarse);
                    }
                } else {
                    warm_failure = Some(coarse);
                }
            }
            rec.warm_wall_s = Some(t0.elapsed().as_secs_f64());
            if warm_failure.is_some() {
                rec.start = Start::WarmThenCold;
                result = self.attempt(scene, None, &mut saddles);
            }
        }
        rec.newton_first_unstable = saddles;
        rec.wall_s = t0.elapsed().as_secs_f64();
        // the indicators of an unidentified failure: this point's previous one
        let (pd, ph) = (hint.and_then(|h| h.d), hint.and_then(|h| h.h));
        let with_warm = |reason: String| match &warm_failure {
            Some(w) => format!("warm start: {w}; cold start: {reason}"),
            None => reason,
        };
        let outcome = match result {
            Ok(run) => {
                let mut sol = solution_of(scene, &run, &self.opts, &self.runner, rec.wall_s);
                let last = run.levels.last().expect("verdict checked the levels");
                let st = run.stability.first();
                let hl = run.levels.iter().find(|l| l.level == WARM_LEVEL).unwrap_or(&run.levels[0]);
                let hint = TrimerHint {
                    dump: Arc::from(hl.dump.as_str()),
                    level: hl.level,
                    gaps,
                    volume,
                    theta0_deg: scene.theta0_deg,
                    model: run.model.kind,
                    d: last.analysis.d,
                    h: last.analysis.h,
                    error: sol.error_estimate,
                    stable: st.map(|s| s.stable),
                    lowest_eigenvalue: st.map(|s| s.lowest_eigenvalue),
                };
                rec.f12 = Some(sol.f12);
                rec.f13 = sol.f13;
                rec.pressure = Some(sol.pressure);
                rec.d = hint.d;
                rec.h = hint.h;
                rec.error_estimate = Some(sol.error_estimate);
                rec.stable = hint.stable;
                rec.lowest_eigenvalue = hint.lowest_eigenvalue;
                // the verdict let a seam crossing through only as the family's
                // continuous crossing: the sweep follows it as the trimer family
                let crossed = sol.morphology == Morphology::Dimer && last.analysis.morphology == Morphology::Dimer;
                if crossed {
                    sol.morphology = Morphology::Trimer;
                }
                rec.morphology = Some(sol.morphology);
                if let Details::EvolverTrimer(d) = &mut sol.details {
                    d.sweep = TrimerSweepNotes {
                        warm_start_failure: warm_failure.clone(),
                        warm_volume_step_split: rec.coarse_failure.is_some().then_some(FINE_VOLUME_SPLIT),
                        coarse_warm_start_failure: rec.coarse_failure.clone(),
                        newton_first_unstable_lowest_eigenvalue: rec.newton_first_unstable.clone(),
                        crossed_seam_continuously: crossed,
                    };
                }
                Ok(Converged { solution: sol, hint })
            }
            Err(Failed::Decay { kind, reason, new_morphology }) => {
                let reason = with_warm(reason);
                rec.failure = reason.clone();
                Err(PointFailure::Decay { kind, reason, new_morphology, unstable: None })
            }
            Err(Failed::Numerical(reason)) => {
                // the solver lost the branch: no physical claim
                let kind = DecayKind::SolverFailed;
                let reason = with_warm(format!("{reason} (previous point: d {}, h {})", opt(pd), opt(ph)));
                rec.failure = reason.clone();
                Err(PointFailure::Decay { kind, reason, new_morphology: None, unstable: None })
            }
            Err(Failed::Fatal(e)) => {
                rec.failure = e.to_string();
                Err(PointFailure::Error(e))
            }
        };
        self.log.push(rec);
        outcome
    }

    /// Not used: the hint is stored with [`SweepSolver::store_hint`].
    fn encode_hint(&self, hint: &TrimerHint) -> String {
        hint_text("", hint)
    }

    fn store_hint(&mut self, hint: &TrimerHint, store: &HintStore) -> Result<String> {
        let name = format!("{}.dmp", store.row());
        store.write(&name, &hint.dump)?;
        Ok(hint_text(&name, hint))
    }

    fn load_hint(&self, text: &str, store: &HintStore) -> Option<TrimerHint> {
        let mut dump = None;
        let mut level = None;
        let (mut gaps, mut volume, mut theta, mut model) = (None, None, None, None);
        let (mut d, mut h, mut error, mut stable, mut low) = (None, None, None, None, None);
        let optf = |v: &str| -> Option<Option<f64>> { if v == "none" { Some(None) } else { v.parse().ok().map(Some) } };
        for word in text.split_whitespace() {
            let (k, v) = word.split_once('=')?;
            match k {
                "dump" => dump = Some(v.to_string()),
                "level" => level = v.parse().ok(),
                "gaps" => gaps = Some(super::hint_gaps(v)?),
                "volume" => volume = v.parse().ok(),
                "theta" => theta = v.parse().ok(),
                "model" => {
                    model = Some(match v {
                        "quarter" => ModelKind::Quarter,
                        "half" => ModelKind::Half,
                        "full" => ModelKind::Full,
                        _ => return None,
                    })
                }
                "d" => d = Some(optf(v)?),
                "h" => h = Some(optf(v)?),
                "err" => error = v.parse().ok(),
                "stable" => {
                    stable = Some(match v {
                        "true" => Some(true),
                        "false" => Some(false),
                        "none" => None,
                        _ => return None,
                    })
                }
                "lowest" => low = Some(optf(v)?),
                _ => return None,
            }
        }
        let dump = store.read(&dump?).ok()?;
        Some(TrimerHint {
            dump: Arc::from(dump.as_str()),
            level: level?,
            gaps: gaps?,
            volume: volume?,
            theta0_deg: theta?,
            model: model?,
            d: d?,
            h: h?,
            error: error?,
            stable: stable?,
            lowest_eigenvalue: low?,
        })
    }
}

/// The one-line `warm` text of a stored hint (exact round trip of every number).
fn hint_text(name: &str, h: &TrimerHint) -> String {
    let o = |x: Option<f64>| x.map_or("none".to_string(), |v| v.to_string());
    let model = match h.model {
        ModelKind::Quarter => "quarter",
        ModelKind::Half => "half",
        ModelKind::Full => "full",
    };
    format!(
        "dump={name} level={} gaps={},{},{} volume={} theta={} model={model} d={} h={} err={} stable={} lowest={}",
        h.level,
        h.gaps[0],
        h.gaps[1],
        h.gaps[2],
        h.volume,
        h.theta0_deg,
        o(h.d),
        o(h.h),
        h.error,
        h.stable.map_or("none".to_string(), |s| s.to_string()),
        o(h.lowest_eigenvalue)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evolver::runner::FnRunner;
    use crate::scene::Gaps3;

    fn solver() -> TrimerSweep<impl EvolverRunner> {
        let r = FnRunner::new(|_: &EvolverJob| Err(TrimerError::NotConverged { reason: "no runs here".into() }));
        TrimerSweep::new(EvolverOptions::default(), r, true)
    }

    fn hint() -> TrimerHint {
        TrimerHint {
            dump: Arc::from("// a dump\nvertices\n"),
            level: 0,
            gaps: [0.1, 0.0, 0.0],
            volume: 0.2,
            theta0_deg: 5.0,
            model: ModelKind::Quarter,
            d: Some(0.1 / 3.0),
            h: None,
            error: 1.0 / 7.0,
            stable: Some(true),
            lowest_eigenvalue: Some(0.123456789012345),
        }
    }

    #[test]
    fn hints_round_trip_through_their_file() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("v.csv");
        let store = HintStore::new(&out, 3);
        let mut s = solver();
        let h = hint();
        let text = s.store_hint(&h, &store).unwrap();
        assert!(!text.contains('\n') && text.starts_with("dump=3.dmp "), "{text}");
        assert_eq!(s.load_hint(&text, &store), Some(h));
        assert_eq!(s.load_hint("dump=9.dmp gaps=0.1,0,0", &store), None);
        assert_eq!(s.load_hint("P=-4", &store), None);
    }

    #[test]
    fn warm_script_moves_volume_and_gaps_in_the_drivers_steps() {
        use crate::evolver::trimer::datafile::GAP_STEP;
        let scene = Scene::three_beads(Gaps3 { s12: 0.12, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.18), Morphology::Trimer).unwrap();
        let model = ThreeModel::for_scene(&scene, false).unwrap();
        let set = ThreeSettings::for_scene(&scene);
        let text = warm_script(&scene, &model, &hint(), &set, 1).unwrap();
        // 0.02 in V: the driver's Newton volume steps (vstep), the last on target
        let nv = volume_step_targets(0.2, 0.18).len();
        assert!(nv >= 4, "{nv}");
        assert!(text.contains("procedure squeeze()") && text.contains("procedure vstep(") && text.contains("procedure bstep()"), "{text}");
        assert!(!text.contains("gstep"), "{text}");
        assert_eq!(text.matches("; vstep(").count(), nv, "{text}");
        assert!(text.contains(&volume_step_lines(0.2, 0.18, 4.0)), "{text}");
        assert!(text.contains(&format!("stage := {}; vstep({});", 300 + nv, fmt_num(0.18 / 4.0))), "quarter of the total volume: {text}");
        // 0.02 in s12: the driver's bead steps after the volume steps
        let nb = (0.02 / GAP_STEP).round() as usize;
        assert_eq!(text.matches("; bstep();").count(), nb, "{text}");
        assert!(text.contains(&gap_step_lines([0.1, 0.0, 0.0], gaps_of(&scene).unwrap(), 501).unwrap()));
        let (vsteps_at, moves_at) = (text.rfind("; vstep(").unwrap(), text.find("stage := 501; m1x").unwrap());
        assert!(vsteps_at < moves_at && text.find("procedure bstep(").unwrap() < moves_at);
        // then level 0 as the cold path converges it, printed and dumped
        let tail = format!("level := 0; max_cycles := {}; converge_level(); checks(); level_out(); dump \"three_L0.dmp\";", set.level0_cycles);
        assert!(text.contains(&tail) && text.rfind("; bstep();").unwrap() < text.find(&tail).unwrap(), "{text}");
        assert!(!text.contains("\nr;\n"), "no refinement in the warm job: {text}");
        // bead 2 moves out by half the gap change in total
        let m2: f64 = text.lines().filter_map(|l| l.split("m2x := ").nth(1)).map(|t| t.split(';').next().unwrap().parse::<f64>().unwrap()).sum();
        assert!((m2 - 0.01).abs() < 1e-12, "{m2}");
        // the fine warm attempt: each volume step split in four, the same targets
        let fine = warm_script(&scene, &model, &hint(), &set, FINE_VOLUME_SPLIT).unwrap();
        assert_eq!(fine.matches("; vstep(").count(), FINE_VOLUME_SPLIT * nv);
        assert!(fine.contains(&format!("stage := {}; vstep({});", 300 + FINE_VOLUME_SPLIT * nv, fmt_num(0.18 / 4.0))));
        for v in volume_step_targets(0.2, 0.18) {
            assert!(fine.contains(&format!("vstep({});", fmt_num(v / 4.0))), "{v}");
        }
        assert_eq!(vstep_lines(0.2, 0.18, 4.0, 1), volume_step_lines(0.2, 0.18, 4.0));
        assert!(warm_script(&scene, &model, &hint(), &set, 0).is_err());
        // only level-0 hints restart
        let old = TrimerHint { level: 1, ..hint() };
        assert!(warm_script(&scene, &model, &old, &set, 1).is_err());
        let s = solver();
        assert!(s.fits(&scene, &hint()) && !s.fits(&scene, &old));
    }

    /// A warm point converged across the seam line continues the family when
    /// its warm start was stable and d moved little (s12 = 0.25, V 0.33 ->
    /// 0.325: d 0.6519 -> 0.6376), not after an unstable or unknown start, a
    /// cold start, or a jump of d.
    #[test]
    fn a_continuous_seam_crossing_is_not_a_snap_in() {
        let prev = TrimerHint { d: Some(0.6519), volume: 0.33, stable: Some(true), ..hint() };
        assert!(crossed_continuously(Some(&prev), Some(0.6376), 0.325));
        assert!(!crossed_continuously(Some(&prev), Some(0.6519 - D_CONTINUOUS - 1e-3), 0.325), "a jump of d");
        // a longer step may move d proportionally further (s12 = 0.2, V 0.26 -> 0.24:
        // d 0.7268 -> 0.6567, the coarse sweep's continuous crossing), a snap-in's jump not
        let coarse = TrimerHint { d: Some(0.7268), volume: 0.26, ..prev.clone() };
        assert!(crossed_continuously(Some(&coarse), Some(0.6567), 0.24));
        assert!(!crossed_continuously(Some(&coarse), Some(0.6567), 0.255), "the same move over a fine step");
        assert!(!crossed_continuously(Some(&coarse), Some(0.7268 - 4.0 * D_CONTINUOUS - 1e-3), 0.24), "beyond the scaled bound");
        assert!(!crossed_continuously(Some(&TrimerHint { stable: Some(false), ..prev.clone() }), Some(0.6376), 0.325));
        assert!(!crossed_continuously(Some(&TrimerHint { stable: None, ..prev.clone() }), Some(0.6376), 0.325));
        assert!(!crossed_continuously(Some(&TrimerHint { d: None, ..prev.clone() }), Some(0.6376), 0.325));
        assert!(!crossed_continuously(Some(&prev), None, 0.325));
        assert!(!crossed_continuously(None, Some(0.6376), 0.325), "cold");
    }

    #[test]
    fn failures_are_classified() {
        let failed = TrimerError::EvolverFailed { job: "three_warm".into(), reason: "exit 1".into(), last_progress: Some("TRIMER vstep 302 1 2".into()), log_tail: "tail".into(), fault: None };
        assert!(matches!(failed_of(failed, None, None), Failed::Numerical(r) if r.contains("tail") && r.contains("TRIMER vstep 302")));
        assert!(matches!(failed_of(TrimerError::EvolverTimeout { job: "three".into(), seconds: 1.0, log_tail: String::new() }, None, None), Failed::Fatal(_)));
        assert!(matches!(failed_of(TrimerError::BlowUp { level: 0, energy: 6e12, volume: 6e9 }, None, None), Failed::Numerical(_)));
        // the driver's burst in its Newton steps: a decay bracketed by the step volumes
        let burst = |held: Option<f64>| TrimerError::Burst {
            job: "three_warm".into(),
            stage: 302,
            plane: crate::error::MirrorPlane::Throat,
            volume_burst: 0.096,
            depth: -2e-3,
            held: held.map(|volume| crate::error::HeldStep { volume, energy: -1.2, pressure: -8.3 }),
            records: 3,
        };
        match failed_of(burst(Some(0.098)), Some(0.1), Some(0.095)) {
            Failed::Decay { kind: DecayKind::Burst, reason, .. } => assert!(reason.starts_with("burst between V = 0.09800 and V = 0.09600"), "{reason}"),
            _ => panic!("not a burst"),
        }
        // the job's first step burst: bracketed by the volume the steps started from
        match failed_of(burst(None), Some(0.1), None) {
            Failed::Decay { kind: DecayKind::Burst, reason, .. } => assert!(reason.starts_with("burst between V = 0.10000 and V = 0.09600"), "{reason}"),
            _ => panic!("not a burst"),
        }
        assert!(matches!(failed_of(TrimerError::NoSolution("start surface failed".into()), None, None), Failed::Numerical(_)));
        // the blown-up Newton steps measured at s12 = 0.1: numerical, not a burst
        let blown = |volume_burst: f64, depth: f64| TrimerError::Burst {
            job: "three_warm".into(),
            stage: 301,
            plane: crate::error::MirrorPlane::Throat,
            volume_burst,
            depth,
            held: None,
            records: 1,
        };
        assert!(matches!(failed_of(blown(-1262.65, -4.88e8), Some(0.165), Some(0.1625)), Failed::Numerical(r) if r.contains("blew up")));
        assert!(matches!(failed_of(blown(2.73, -1.1e5), Some(0.17), Some(0.16)), Failed::Numerical(_)));
        assert!(matches!(failed_of(blown(0.161, -0.5), Some(0.17), Some(0.16)), Failed::Numerical(_)), "too deep");
        assert!(matches!(failed_of(blown(0.05, -1e-3), Some(0.17), Some(0.16)), Failed::Numerical(_)), "volume far outside the steps");
        assert!(matches!(failed_of(blown(0.161, -2e-3), Some(0.17), Some(0.16)), Failed::Decay { kind: DecayKind::Burst, .. }));
        assert_eq!(kind_near(Some(0.2), Some(0.03)), DecayKind::Burst);
        assert_eq!(kind_near(Some(0.02), Some(0.2)), DecayKind::DeCoalescence);
        assert_eq!(kind_near(Some(0.2), None), DecayKind::MorphologyChanged);
        assert!(solver().supports(Morphology::Bridges).is_err() && solver().supports(Morphology::Trimer).is_ok());
    }
}
