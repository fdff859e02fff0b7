//! Evolver sweeps of the trimer (three beads, liquid filling the throat):
//! [`TrimerSweep`], the [`SweepSolver`] over [`crate::driver::three`] whose
//! hint is the previous converged point's level-0 surface.
//!
//! Each point after the first restarts evolver from the previous point's
//! converged level-0 dump ([`TrimerHint`], [`WARM_LEVEL`]): the script (job
//! `three_warm`, [`warm_script`]) moves the beads to the new gaps in
//! sub-steps of at most [`GAP_SUBSTEP`] (mesh carried along by `move_beads`,
//! then solved as a volume step is: [`GAP_STEP_PROCEDURE`]), then moves the target volume in the driver's Newton
//! volume steps of at most [`crate::datafile::three::VOLUME_STEP`] (`vstep`:
//! groom, Newton, merge free vertices squeezed onto a bead into the contact
//! line, groom, Newton, checks; [`crate::datafile::three::volume_step_procedures`]),
//! converges level 0 as the cold path does (`converge_level` with the
//! level-0 cycles), prints and dumps it; the refined levels and the
//! stability probe follow as in the driver
//! ([`crate::driver::three::continue_level`]). Warm and cold points so have
//! the same levels and the same estimate. A point without a usable hint, or
//! whose warm start fails numerically, starts cold (the driver's
//! continuation from 50 deg, [`crate::driver::three::run_levels`], which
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
//! - a converged surface whose lamella crossed its mirror image z = 0 (a
//!   free vertex over the throat below z = 0, [`throat_low`]: the menisci
//!   met), or with lamella thickness below [`H_BURST`]: [`DecayKind::Burst`];
//! - a converged surface with meniscus distance d below [`D_DECOAL`]:
//!   [`DecayKind::DeCoalescence`];
//! - a negative eigenvalue of the probe on a converged surface (symmetric
//!   modes of the quarter model), on a finest level that was converged
//!   grooming first (a finest level converged Newton-first and found
//!   unstable is redone grooming first, [`TrimerSweep::regroom_unstable`]:
//!   Newton also converges to saddles): burst when the previous point's h was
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
use crate::datafile::three::{CON_PLANE_Z, ModelKind, SQUEEZE_TOL, ScriptSpec, ThreeModel, VOLUME_STEP, continue_script, volume_step_lines, volume_step_procedures};
use crate::driver::EvolverOptions;
use crate::dump::parse_dump;
use crate::mesh::Mesh;
use crate::driver::three::{ThreeRun, ThreeSettings, continue_level, force_estimates, run_levels, run_prepared_job, run_solution, stability_probe};
use crate::error::{Result, TrimerError};
use crate::runner::{EvolverJob, EvolverRunner};
use crate::scene::{Control, Gaps3, Morphology, Scene};
use crate::solution::{EngineKind, Solution, Termination};
use crate::template::fmt_num;

/// Lamella thickness below which the trimer counts as burst (the paper's
/// burst: the two throat menisci collide, h -> 0). Level-1 edges in the
/// throat are about 0.02 long.
pub const H_BURST: f64 = 0.02;

/// A failed or unstable point whose predecessor had h below this is a burst.
pub const H_NEAR: f64 = 0.05;

/// Meniscus distance below which the trimer counts as de-coalesced (d -> 0).
pub const D_DECOAL: f64 = 0.01;

/// A failed or unstable point whose predecessor had d below this is a de-coalescence.
pub const D_NEAR: f64 = 0.03;

/// The level a warm start restarts at and whose dump is the hint. Level 0
/// (1536 facets in the quarter model) carries the Newton volume steps
/// (`vstep`, with the squeeze of free vertices onto the receding contact
/// line): from a loaded level-1 dump a bare Newton after a volume step of
/// 0.005 met an indefinite Hessian and evolver aborted (measured at
/// s12 = 0.1, V 0.2 -> 0.195), while the cold driver's level-0 volume steps
/// follow the branch from V = 0.2 down to 0.12; restarting at level 0 also
/// gives warm points the cold points' levels and estimate.
pub const WARM_LEVEL: u32 = 0;

/// The Newton volume step of the second warm attempt, after one with the
/// driver's [`VOLUME_STEP`] failed numerically. At s12 = 0.1 (level 0)
/// steps of 0.005 from V = 0.12 failed (evolver ERROR 2552, an indefinite
/// Hessian) at 0.115 -> 0.11 warm and at 0.12 -> 0.115 cold, while warm
/// steps of 0.0025 and 0.00125 took the branch to 0.1125 and 0.11125.
pub const FINE_VOLUME_STEP: f64 = VOLUME_STEP / 4.0;

/// Largest change of a gap per warm sub-step.
pub const GAP_SUBSTEP: f64 = 0.01;

/// The morphologies a trimer sweep follows.
pub fn supports_morphology(morphology: Morphology) -> Result<()> {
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
    pub dump: Arc<str>,
    pub level: u32,
    /// Gaps (s12, s13, s23), total volume and contact angle it was converged at.
    pub gaps: [f64; 3],
    pub volume: f64,
    pub theta0_deg: f64,
    pub model: ModelKind,
    /// Meniscus distance and lamella thickness at the finest level.
    pub d: Option<f64>,
    pub h: Option<f64>,
    /// The point's claimed relative error and stability verdict (for the record).
    pub error: f64,
    pub stable: Option<bool>,
    pub lowest_eigenvalue: Option<f64>,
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
    pub morphology: Option<Morphology>,
    /// The warm start was redone with [`FINE_VOLUME_STEP`] after the one
    /// with [`VOLUME_STEP`] failed numerically (`coarse_failure`: why, when the fine one worked).
    pub fine_volume_steps: bool,
    pub coarse_failure: Option<String>,
    /// The lowest eigenvalue of a Newton-first finest level found unstable
    /// and redone grooming first ([`TrimerSweep::regroom_unstable`]), per attempt that did so.
    pub newton_first_unstable: Vec<f64>,
    /// Why the point failed (empty if it did not).
    pub failure: String,
}

/// The evolver trimer as a sweep solver.
pub struct TrimerSweep<R: EvolverRunner> {
    pub opts: EvolverOptions,
    pub runner: R,
    /// Restart each point from the previous one's surface (false: every point cold).
    pub warm: bool,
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
/// datafile), move the beads to `scene`'s gaps in sub-steps (Newton and
/// geometry checks after each), then the target volume to `scene`'s in the
/// driver's Newton volume steps (`vstep`, at most `volume_step` each; a failed check or Newton prints
/// `TRIMER fail` and stops), then converge level 0 as the cold path does
/// (`converge_level`, `set.level0_cycles` cycles), check, print `TRIMER
/// level` and dump `three_L0.dmp`.
pub fn warm_script(scene: &Scene, model: &ThreeModel, hint: &TrimerHint, set: &ThreeSettings, volume_step: f64) -> Result<String> {
    if !(volume_step.is_finite() && volume_step > 0.0) {
        return Err(TrimerError::invalid("volume step", volume_step, "a finite number > 0"));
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
    };
    // the common procedures and an (unused) refined-level block, whose level
    // line is replaced by the warm moves and level 0
    let base = continue_script(model, &spec, 0, 0.0, false)?;
    let copies = model.kind.copies();
    let mut moves = volume_step_procedures(model, SQUEEZE_TOL);
    moves.push_str("e_level := 0;\n");
    // gaps: bead centres interpolated linearly in the gaps, each sub-step a
    // rigid move of the beads with the mesh carried along, then Newton
    let new_gaps = gaps_of(scene)?;
    let dg = (0..3).map(|k| (new_gaps[k] - hint.gaps[k]).abs()).fold(0.0, f64::max);
    let ng = if dg < 1e-12 { 0 } else { (dg / GAP_SUBSTEP - 1e-9).ceil().max(1.0) as usize };
    let centres = |t: f64| -> Result<Vec<nalgebra::Point3<f64>>> {
        let g: Vec<f64> = (0..3).map(|k| hint.gaps[k] + t * (new_gaps[k] - hint.gaps[k])).collect();
        let sc = Scene::three_beads(Gaps3 { s12: g[0], s13: g[1], s23: g[2] }, scene.theta0_deg, scene.control, scene.morphology)?;
        Ok(sc.beads.iter().map(|b| b.center).collect())
    };
    if ng > 0 {
        moves.push_str(GAP_STEP_PROCEDURE);
    }
    let mut prev = centres(0.0)?;
    for k in 1..=ng {
        let c = if k == ng { scene.beads.iter().map(|b| b.center).collect() } else { centres(k as f64 / ng as f64)? };
        let m = |i: usize| c[i] - prev[i];
        moves.push_str(&format!(
            "stage := {}; m1x := {}; m2x := {}; m3x := {}; m3y := {}; gstep();\n",
            k,
            fmt_num(m(0).x),
            fmt_num(m(1).x),
            fmt_num(m(2).x),
            fmt_num(m(2).y)
        ));
        prev = c;
    }
    // volume: the driver's Newton volume steps (stages 301, 302, ...)
    moves.push_str(&vstep_lines(hint.volume, volume_of(scene)?, copies, volume_step));
    let marker = "r;\nlevel := 0; converge_refined(); checks(); level_out(); dump \"three_L0.dmp\";";
    if base.matches(marker).count() != 1 {
        return Err(TrimerError::invalid("warm script", "continue_script", format!("expected one `{marker}` in the generated script")));
    }
    Ok(base.replace(
        marker,
        &format!("{moves}level := 0; max_cycles := {}; converge_level(); checks(); level_out(); dump \"{}\";", set.level0_cycles, ScriptSpec::dump_name(WARM_LEVEL)),
    ))
}

/// One warm gap sub-step (`m1x` ... `m3y` set): move the beads with the
/// mesh, then solve as `vstep` does (groom, Newton, squeeze, groom, Newton,
/// checks; a Newton that misses `h_tol` or a failed check prints `TRIMER
/// fail` and stops). A bare Newton after `move_beads` on a loaded level-0
/// dump blew up (s12 0.1 -> 0.11 at V = 0.2: the first step converged, the
/// second met an indefinite Hessian, index 330-430, and E went to 2e7).
/// Needs `volume_step_procedures` (squeeze) before it.
pub const GAP_STEP_PROCEDURE: &str = r#"procedure gstep() {
  move_beads();
  relax(2); newton(); squeeze(); relax(2); newton();
  checks(); report();
  printf "TRIMER gstep %d %d %d %.6g\n", stage, nsqueeze, hsteps, images*hde;
  if hcap == 1 then { printf "TRIMER fail %d %.17g %.17g %.17g\n", stage, minclear, minpole, images*body[1].volume; quit 0; };
  stagecheck();
}
"#;

/// Newton volume steps from total volume `from` to `to` of at most `step`
/// each, as `datafile::three::volume_step_lines` writes them (stages 301,
/// 302, ...; the same text for `step` = [`VOLUME_STEP`]).
pub fn vstep_lines(from: f64, to: f64, copies: f64, step: f64) -> String {
    if step == VOLUME_STEP {
        return volume_step_lines(from, to, copies);
    }
    let n = ((to - from).abs() / step - 1e-9).ceil().max(0.0) as usize;
    let mut s = String::new();
    for k in 1..=n {
        let v = if k == n { to } else { from + (to - from) * k as f64 / n as f64 };
        s.push_str(&format!("stage := {}; vstep({});\n", 300 + k, fmt_num(v / copies)));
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

/// Errors of a solve: numerical trouble, or fatal (stop the sweep).
fn failed_of(e: TrimerError) -> Failed {
    match e {
        TrimerError::NoSolution(r) => Failed::Numerical(format!("no solution: {r}")),
        TrimerError::NotConverged { reason } => Failed::Numerical(format!("not converged: {reason}")),
        TrimerError::EvolverFailed { job, reason, log_tail } => Failed::Numerical(format!("evolver run {job} failed: {reason}; log tail: {log_tail}")),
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

/// The lowest free vertex over the throat of a model with the z = 0 mirror:
/// (its signed height z, the number of free vertices below z = 0), among
/// vertices off the caps and off the z = 0 mirror whose projection lies
/// inside the triangle of centres; None without the z = 0 mirror or such a
/// vertex. A vertex below z = 0 means the modelled lamella has crossed its
/// mirror image: the two throat menisci have met (h <= 0). The driver's `h`
/// (`LevelAnalysis::h`) counts only vertices above z = 0 and so stays
/// positive there (measured at s12 = 0.1, V = 0.09, level 1: its h was
/// 6e-4 while 29 free vertices lay below z = 0, the lowest at -0.0083).
pub fn throat_low(mesh: &Mesh, model: &ThreeModel) -> Option<(f64, usize)> {
    if !model.mirrors.iter().any(|m| m.constraint == CON_PLANE_Z) {
        return None;
    }
    let c: Vec<nalgebra::Point3<f64>> = model.beads.iter().map(|b| b.center).collect();
    let inside = |p: &nalgebra::Point3<f64>| {
        let side = |k: usize| {
            let (a, b) = (c[k], c[(k + 1) % 3]);
            (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
        };
        let s = [side(0), side(1), side(2)];
        s.iter().all(|v| *v > 0.0) || s.iter().all(|v| *v < 0.0)
    };
    let fixed: Vec<usize> = model.caps.iter().map(|k| k.constraint).chain([CON_PLANE_Z]).collect();
    let mut low: Option<f64> = None;
    let mut below = 0;
    for v in mesh.vertices.iter().filter(|v| !v.constraints.iter().any(|k| fixed.contains(k)) && inside(&v.pos)) {
        low = Some(low.map_or(v.pos.z, |z: f64| z.min(v.pos.z)));
        below += usize::from(v.pos.z < 0.0);
    }
    low.map(|z| (z, below))
}

/// The verdict on a finished run (see the module docs).
fn verdict(run: &ThreeRun) -> std::result::Result<(), Failed> {
    let last = run.levels.last().ok_or_else(|| Failed::Numerical("the run has no level".into()))?;
    if !last.issues.is_empty() {
        return Err(Failed::Numerical(format!("level {}: {}", last.level, last.issues.join("; "))));
    }
    let a = &last.analysis;
    let (d, h) = (a.d, a.h);
    let low = parse_dump(&last.dump).ok().and_then(|m| throat_low(&m, &run.model));
    match a.morphology {
        Morphology::Trimer => {}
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
    if let Some((z, n)) = low.filter(|(z, _)| *z < 0.0) {
        return Err(Failed::Decay {
            kind: DecayKind::Burst,
            reason: format!("the lamella crossed its mirror image: {n} free vertices below z = 0 over the throat, the lowest at z = {z:.4} (2 z = {:.4}; the menisci met; d {})", 2.0 * z, opt(d)),
            new_morphology: None,
        });
    }
    if let Some(h) = h.filter(|h| *h < H_BURST) {
        return Err(Failed::Decay { kind: DecayKind::Burst, reason: format!("lamella thickness h = {h:.4} < {H_BURST} (d {})", opt(d)), new_morphology: None });
    }
    if let Some(d) = d.filter(|d| *d < D_DECOAL) {
        return Err(Failed::Decay { kind: DecayKind::DeCoalescence, reason: format!("meniscus distance d = {d:.4} < {D_DECOAL} (h {})", opt(h)), new_morphology: None });
    }
    if let Some(st) = run.stability.first().filter(|s| !s.stable) {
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
    let termination = if est.rel_error <= opts.tol { Termination::ToleranceReached } else { Termination::MaxRefinements };
    let mut sol = run_solution(scene, run, &est, last.issues.is_empty(), termination, opts, runner);
    sol.wall_s = wall_s;
    let sol = sol
        .with_detail("model", run.model.kind)
        .with_detail("force_route", "virtual_work")
        .with_detail("d", last.analysis.d)
        .with_detail("h", last.analysis.h)
        .with_detail("F12_error", est.f12.error)
        .with_detail("F13_error", est.f13.error)
        .with_detail("F12_contact", est.f12_contact.value)
        .with_detail("F13_contact", est.f13_contact.value)
        .with_detail("error_estimate_contact", est.rel_error_contact);
    crate::stability::annotate(sol, &run.stability)
}

impl<R: EvolverRunner> TrimerSweep<R> {
    pub fn new(opts: EvolverOptions, runner: R, warm: bool) -> Self {
        TrimerSweep { opts, runner, warm, log: Vec::new() }
    }

    /// The finest level of each point: max_refinements clamped to 1..=3.
    /// Every point runs levels 0..=finest, a cold one from the continuation,
    /// a warm one from the previous point's level-0 dump ([`WARM_LEVEL`]).
    pub fn levels(&self) -> u32 {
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
            "volume_substep": VOLUME_STEP,
            "fine_volume_substep": FINE_VOLUME_STEP,
            "gap_substep": GAP_SUBSTEP,
            "h_burst": H_BURST,
            "d_decoalescence": D_DECOAL,
        })
    }

    fn cold(&self, scene: &Scene) -> Result<ThreeRun> {
        let set = ThreeSettings { levels: self.levels(), eigen: true, ..ThreeSettings::for_scene(scene) };
        run_levels(scene, &self.opts, &set, &self.runner)
    }

    /// The warm job (`three_warm`, or `three_warm_fine` with [`FINE_VOLUME_STEP`]) and the refined levels.
    fn warm_run(&self, scene: &Scene, hint: &TrimerHint, volume_step: f64) -> Result<ThreeRun> {
        let base = ThreeSettings::for_scene(scene);
        let model = ThreeModel::for_scene(scene, self.opts.full)?;
        let script = warm_script(scene, &model, hint, &base, volume_step)?;
        let name = if volume_step == VOLUME_STEP { "three_warm" } else { "three_warm_fine" };
        let job = EvolverJob { name: name.into(), datafile: hint.dump.to_string(), script, outputs: vec![ScriptSpec::dump_name(WARM_LEVEL)], timeout: self.opts.timeout };
        let mut run = run_prepared_job(scene, model, hint.volume, &job, &self.runner)?;
        // Level 0 runs `level0_cycles` cycles and is not expected to meet the
        // convergence bar (as in the cold path); its geometry must be sound.
        if let Some(l) = run.levels.last() {
            let bad: Vec<&String> = l.issues.iter().filter(|i| !i.starts_with("not converged")).collect();
            if l.level != WARM_LEVEL || !bad.is_empty() {
                return Err(TrimerError::NotConverged { reason: format!("warm level {}: {}", l.level, l.issues.join("; ")) });
            }
        }
        let levels = self.levels();
        for k in WARM_LEVEL + 1..=levels {
            continue_level(scene, &self.opts, &ThreeSettings { eigen: k == levels, ..base.clone() }, &mut run, &self.runner)?;
        }
        Ok(run)
    }

    /// One attempt: warm from `hint` with Newton volume steps of at most `step`, or cold.
    fn attempt(&self, scene: &Scene, warm: Option<(&TrimerHint, f64)>, saddles: &mut Vec<f64>) -> std::result::Result<ThreeRun, Failed> {
        let mut run = match warm {
            Some((h, step)) => self.warm_run(scene, h, step),
            None => self.cold(scene),
        }
        .map_err(failed_of)?;
        if let Some(low) = self.regroom_unstable(scene, &mut run).map_err(failed_of)? {
            saddles.push(low);
        }
        verdict(&run).map(|_| run)
    }

    /// When the probe finds the finest level unstable and that level was
    /// converged Newton-first, redoes it from the same coarser dump grooming
    /// first (the driver's groomed job `three_L{k}_groomed`, with the probe)
    /// and replaces it; returns the Newton-first state's lowest eigenvalue.
    /// Newton converges to any stationary point: at s12 = 0.1, V = 0.12
    /// level 1 converged Newton-first to a saddle (Hessian index 1, lowest
    /// eigenvalue -34.66, E = -1.4608594) while grooming first reached
    /// E = -1.4608725 with index 0 (lowest 25.57; the neighbours at
    /// V = 0.1225, 0.125 had 25.65, 25.84). A failed groomed job is a
    /// numerical failure (the instability is then not trusted).
    pub fn regroom_unstable(&self, scene: &Scene, run: &mut ThreeRun) -> Result<Option<f64>> {
        let (Some(st), Some(last)) = (run.stability.first(), run.levels.last()) else { return Ok(None) };
        if st.stable || last.groomed_first || last.level == 0 || run.levels.len() < 2 {
            return Ok(None);
        }
        let low = st.lowest_eigenvalue;
        let prev = &run.levels[run.levels.len() - 2];
        let k = last.level;
        let set = ThreeSettings::for_scene(scene);
        let probe = stability_probe(scene, &run.model);
        let spec = ScriptSpec {
            stages: Vec::new(),
            levels: self.levels(),
            g_block: set.g_block,
            stage_blocks: set.stage_blocks,
            h_tol: set.h_tol,
            max_hessian: set.max_hessian,
            max_cycles: set.max_cycles,
            pressure_control: false,
            pressure_target: None,
            pre_refine: set.pre_refine,
            guards: true,
            stability: Some(probe.clone()),
            level0_cycles: set.level0_cycles,
            pre_newton_blocks: 0,
            volume_steps: None,
            gap_steps: None,
        };
        let script = continue_script(&run.model, &spec, k, prev.evolver_energy / run.model.kind.copies(), true)?;
        let job = EvolverJob { name: format!("three_L{k}_groomed"), datafile: prev.dump.clone(), script, outputs: vec![ScriptSpec::dump_name(k)], timeout: self.opts.timeout };
        let t0 = Instant::now();
        let redo = run_prepared_job(scene, run.model.clone(), run.start_volume, &job, &self.runner)?;
        let mut level = redo.levels.into_iter().next().filter(|l| l.level == k).ok_or_else(|| TrimerError::NotConverged { reason: format!("the groomed redo of level {k} printed no level {k}") })?;
        level.clock += prev.clock;
        level.groomed_first = true;
        level.newton_first_error = Some(format!(
            "Newton-first level {k} converged to an unstable state (Hessian index {}, lowest eigenvalue {low:.4e}, E {}): redone grooming first",
            st.index, last.energy
        ));
        match crate::stability::parse(&redo.log, &probe) {
            Ok(v) => {
                run.stability = v;
                run.stability_error = None;
            }
            Err(e) => {
                run.stability = Vec::new();
                run.stability_error = Some(e.to_string());
            }
        }
        *run.levels.last_mut().expect("checked above") = level;
        run.log.push_str(&redo.log);
        run.wall += t0.elapsed();
        Ok(Some(low))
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
        let mut result = self.attempt(scene, warm.map(|h| (h, VOLUME_STEP)), &mut saddles);
        let mut warm_failure = None;
        if let Some(h) = warm {
            // a numerical failure: warm again with fine volume steps (when the
            // volume moves by more than one), then cold
            if let Err(Failed::Numerical(reason)) = &result {
                let coarse = reason.clone();
                if (volume - h.volume).abs() > FINE_VOLUME_STEP * (1.0 + 1e-9) {
                    rec.fine_volume_steps = true;
                    result = self.attempt(scene, Some((h, FINE_VOLUME_STEP)), &mut saddles);
                    warm_failure = match &result {
                        Err(Failed::Numerical(fine)) => Some(format!("{coarse}; with volume steps of {FINE_VOLUME_STEP}: {fine}")),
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
                let sol = solution_of(scene, &run, &self.opts, &self.runner, rec.wall_s);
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
                rec.morphology = Some(sol.morphology);
                let sol = match &warm_failure {
                    Some(w) => sol.with_detail("warm_start_failure", w.as_str()),
                    None => sol,
                };
                let sol = match &rec.coarse_failure {
                    Some(c) => sol.with_detail("warm_volume_step", FINE_VOLUME_STEP).with_detail("coarse_warm_start_failure", c.as_str()),
                    None => sol,
                };
                let sol = if rec.newton_first_unstable.is_empty() { sol } else { sol.with_detail("newton_first_unstable_lowest_eigenvalue", rec.newton_first_unstable.clone()) };
                Ok(Converged { solution: sol, hint })
            }
            Err(Failed::Decay { kind, reason, new_morphology }) => {
                let reason = with_warm(reason);
                rec.failure = reason.clone();
                Err(PointFailure::Decay { kind, reason, new_morphology })
            }
            Err(Failed::Numerical(reason)) => {
                // the solver lost the branch: no physical claim
                let kind = DecayKind::SolverFailed;
                let reason = with_warm(format!("{reason} (previous point: d {}, h {})", opt(pd), opt(ph)));
                rec.failure = reason.clone();
                Err(PointFailure::Decay { kind, reason, new_morphology: None })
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
                "gaps" => {
                    let g: Vec<f64> = v.split(',').map(|x| x.parse().ok()).collect::<Option<_>>()?;
                    gaps = Some(<[f64; 3]>::try_from(g).ok()?);
                }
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
    use crate::runner::FnRunner;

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
    fn warm_script_moves_volume_and_gaps_in_substeps() {
        let scene = Scene::three_beads(Gaps3 { s12: 0.12, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.18), Morphology::Trimer).unwrap();
        let model = ThreeModel::for_scene(&scene, false).unwrap();
        let set = ThreeSettings::for_scene(&scene);
        let text = warm_script(&scene, &model, &hint(), &set, VOLUME_STEP).unwrap();
        // 0.02 in s12: two bead moves, each solved as a volume step is
        assert_eq!(text.matches("; gstep();").count(), 2, "{text}");
        assert!(text.contains("procedure gstep()"));
        // 0.02 in V: four Newton volume steps (vstep) after the moves, the last on target
        assert!(text.contains("procedure squeeze()") && text.contains("procedure vstep("), "{text}");
        assert_eq!(text.matches("; vstep(").count(), 4, "{text}");
        assert!(text.contains(&format!("stage := 304; vstep({});", fmt_num(0.18 / 4.0))), "quarter of the total volume: {text}");
        let (moves_at, vsteps_at) = (text.rfind("; gstep();").unwrap(), text.find("stage := 301; vstep(").unwrap());
        assert!(moves_at < vsteps_at && text.find("procedure vstep(").unwrap() < vsteps_at);
        // then level 0 as the cold path converges it, printed and dumped
        let tail = format!("level := 0; max_cycles := {}; converge_level(); checks(); level_out(); dump \"three_L0.dmp\";", set.level0_cycles);
        assert!(text.contains(&tail) && vsteps_at < text.find(&tail).unwrap(), "{text}");
        assert!(!text.contains("\nr;\n"), "no refinement in the warm job: {text}");
        // bead 2 moves out by half the gap change in total
        let m2: f64 = text.lines().filter_map(|l| l.split("m2x := ").nth(1)).map(|t| t.split(';').next().unwrap().parse::<f64>().unwrap()).sum();
        assert!((m2 - 0.01).abs() < 1e-12, "{m2}");
        // the fine warm attempt: 16 volume steps of 0.00125
        let fine = warm_script(&scene, &model, &hint(), &set, FINE_VOLUME_STEP).unwrap();
        assert_eq!(fine.matches("; vstep(").count(), 16);
        assert!(fine.contains(&format!("stage := 316; vstep({});", fmt_num(0.18 / 4.0))));
        assert_eq!(vstep_lines(0.2, 0.18, 4.0, VOLUME_STEP), volume_step_lines(0.2, 0.18, 4.0));
        assert_eq!(vstep_lines(0.2, 0.18, 4.0, VOLUME_STEP / 2.0).lines().count(), 8);
        assert!(warm_script(&scene, &model, &hint(), &set, 0.0).is_err());
        // only level-0 hints restart
        let old = TrimerHint { level: 1, ..hint() };
        assert!(warm_script(&scene, &model, &old, &set, VOLUME_STEP).is_err());
        let s = solver();
        assert!(s.fits(&scene, &hint()) && !s.fits(&scene, &old));
    }

    #[test]
    fn the_lowest_throat_vertex_is_signed() {
        use crate::mesh::Vertex;
        let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.09), Morphology::Trimer).unwrap();
        let model = ThreeModel::for_scene(&scene, false).unwrap();
        let cap = model.caps[0].constraint;
        let v = |id: usize, x: f64, y: f64, z: f64, constraints: Vec<usize>| Vertex { id, pos: nalgebra::Point3::new(x, y, z), constraints, fixed: false };
        let mut mesh = Mesh {
            vertices: vec![
                v(1, 0.0, 0.5, 0.01, vec![crate::datafile::three::CON_PLANE_X]),
                v(2, 0.1, 0.5, -0.004, vec![]),
                v(3, 0.0, -0.3, -0.1, vec![]),
                v(4, 0.3, 0.5, -0.2, vec![cap]),
                v(5, 0.0, 0.5, 0.0, vec![CON_PLANE_Z]),
            ],
            edges: Vec::new(),
            facets: Vec::new(),
            bodies: Vec::new(),
        };
        // vertex 3 lies outside the triangle of centres, 4 on a cap, 5 on the mirror
        assert_eq!(throat_low(&mesh, &model), Some((-0.004, 1)));
        mesh.vertices.remove(1);
        assert_eq!(throat_low(&mesh, &model), Some((0.01, 0)));
        let full = ThreeModel::for_scene(&scene, true).unwrap();
        assert_eq!(throat_low(&mesh, &full), None);
    }

    #[test]
    fn failures_are_classified() {
        assert!(matches!(failed_of(TrimerError::EvolverFailed { job: "three_warm".into(), reason: "exit 1".into(), log_tail: "tail".into() }), Failed::Numerical(r) if r.contains("tail")));
        assert!(matches!(failed_of(TrimerError::EvolverTimeout { job: "three".into(), seconds: 1.0, log_tail: String::new() }), Failed::Fatal(_)));
        assert_eq!(kind_near(Some(0.2), Some(0.03)), DecayKind::Burst);
        assert_eq!(kind_near(Some(0.02), Some(0.2)), DecayKind::DeCoalescence);
        assert_eq!(kind_near(Some(0.2), None), DecayKind::MorphologyChanged);
        assert!(solver().supports(Morphology::Bridges).is_err() && solver().supports(Morphology::Trimer).is_ok());
    }
}
