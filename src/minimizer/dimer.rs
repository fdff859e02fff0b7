//! The dimer (bridges 13 and 23 coalesced next to bead 3, throat empty;
//! s13 = s23, quarter model, volume control) relaxed and refined by the
//! built-in minimizer, as [`super::trimer`] does the trimer.
//!
//! Starts:
//! - `--engine rust` ([`solve_scene_rust_start`]): the rust dimer start of
//!   [`super::start::rust_dimer_start`], no evolver process: the generated
//!   datafile, the continuation from 20 deg, the 50-block gradient flow
//!   (steepest descent, as evolver's `g`) with the seam crossing tracked
//!   and classified (a flow that snaps in, pops out or does not settle
//!   ends typed before any level), Newton along the normals with squeezed
//!   vertices merged. The details say `start: rust dimer start (...; no
//!   evolver)`. Measured at V = 0.13, s = 0, levels 0-1 (1304, 5216
//!   facets; start 255 s, whole 309 s at load 13): F13 5.109275 +- 4.2e-4,
//!   F12 0.02760 +- 2.3e-3, P -4.143858 +- 6.6e-4, E -1.570138 +- 4.7e-3,
//!   against evolver's recorded levels 0-2 F13 5.109046 +- 6.0e-4, F12
//!   0.027945 +- 6.9e-4, P -4.144623 +- 5.8e-4, E -1.571874 +- 4.6e-4:
//!   all within the combined bars (tests/minimizer_trimer.rs,
//!   `rust_dimer_from_its_own_start_agrees_with_evolver`). With the CG
//!   as the flow's descent the flow snapped in after 5 blocks. At V =
//!   0.12 (through the CLI, 1 min) the flow pops out after 2 blocks (d
//!   9.5e-4): `DimerDecays` (state `neck_closed`), exit 3 (no such
//!   solution: the input is valid, the dimer decays there), no numbers.
//!   Evolver's dimer gives a flow that closes its neck or fills the throat
//!   the same kind and state, with its numbers in the error's `solution`
//!   ([`crate::Solution::unconverged`]); at V 0.12 its Newton does not
//!   converge at the closing neck (exit 4: README, status).
//! - the library's [`solve_scene`] ([`evolver_start`]): the evolver dimer's
//!   Newton level 0 (its continuation, flow and Newton; job `dimer_solve`
//!   run to level 0 only), parsed and stripped of its guards; the details
//!   say `start: evolver dimer Newton level 0 dump`. Not reachable from
//!   the CLI (no fallback from one start to the other).
//!
//! Either start is then relaxed in Rust by [`super::trimer::solve_from_start`]'s
//! levels (normal motion, squeezing free vertices into the receding
//! contact lines) and refined level by level, with the dimer's level check
//! ([`dimer_shape`]: still a dimer with an open neck). Measured on the
//! recorded evolver V = 0.13 start: two-level F13 5.10908 +- 3.2e-4
//! against evolver's 5.10890 +- 3.9e-4 (tests/minimizer_trimer.rs).

use std::time::Instant;

use super::trimer::{solution, solve_from_start_with, without_guards, Start};
use crate::error::{Result, TrimerError};
use crate::evolver::dimer::{dimer_flow, DIMER_NECK_CLOSED, DIMER_SOLVE_BLOCKS};
use crate::evolver::runner::EvolverRunner;
use crate::evolver::trimer::datafile::ThreeModel;
use crate::evolver::trimer::{LevelAnalysis, ThreeSettings};
use crate::evolver::EvolverOptions;
use crate::scene::{Control, Morphology, Scene};
use crate::solution::Solution;

/// The dimer's level check: the seam crossing lies between the line of
/// centres 12 and bead 3, more than [`DIMER_NECK_CLOSED`] from bead 3 (an
/// open neck), as the evolver dimer's `is_dimer`.
pub fn dimer_shape(a: &LevelAnalysis) -> Option<String> {
    let open = a.d.is_some_and(|d| d > DIMER_NECK_CLOSED);
    (a.morphology != Morphology::Dimer || !open).then(|| format!("no longer a dimer with an open neck (classified {}, d {:?})", a.morphology, a.d))
}

/// The start of a rust dimer solve: the evolver dimer job to its Newton
/// level 0, that level's dump without its guards.
pub fn evolver_start(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<(ThreeModel, Start)> {
    let t = Instant::now();
    let flow = dimer_flow(scene, opts, &ThreeSettings::for_scene(scene), DIMER_SOLVE_BLOCKS, Some(0), runner)?;
    let Some(l0) = flow.newton.first() else {
        return Err(TrimerError::NotConverged {
            reason: format!("the evolver dimer start job gave no Newton level 0 (flow outcome {:?}, Newton failed at {:?})", flow.outcome(), flow.newton_failed_at),
        });
    };
    let mesh = without_guards(&l0.analysis.mesh);
    Ok((flow.model.clone(), Start { mesh, level: l0.level, source: "evolver dimer Newton level 0 dump".into(), pressure: l0.pressure, wall_s: t.elapsed().as_secs_f64() }))
}

/// The rust dimer from the evolver start (library): [`evolver_start`], then
/// [`solve_from_start_with`] ([`settings`]) to `opts.max_refinements` or `opts.tol`.
pub fn solve_scene(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<Solution> {
    if scene.beads.len() != 3 || scene.morphology != Morphology::Dimer || !matches!(scene.control, Control::Volume(_)) || !scene.mirror_x() {
        return Err(TrimerError::invalid("scene", scene.morphology, "three beads with morphology dimer, s13 = s23 and volume control"));
    }
    let t = Instant::now();
    let (model, start) = evolver_start(scene, opts, runner)?;
    let r = solve_from_start_with(scene, &model, &start, opts.max_refinements, opts.tol, dimer_shape, settings())?;
    Ok(solution(scene, r, &start, opts.tol, t.elapsed().as_secs_f64(), runner.version()))
}

/// `--engine rust --morphology dimer`: the rust dimer start
/// ([`super::start::rust_dimer_start`]: continuation, gradient flow,
/// Newton; no evolver), then [`solve_from_start_with`] ([`settings`]) to
/// `opts.max_refinements` or `opts.tol`. A flow that snaps in, pops out or
/// does not settle ends typed before any level ([`super::start::flow_failure`]).
pub fn solve_scene_rust_start(scene: &Scene, opts: &EvolverOptions) -> Result<Solution> {
    let t = Instant::now();
    let (model, start, _flow) = super::start::rust_dimer_start(scene)?;
    let r = solve_from_start_with(scene, &model, &start, opts.max_refinements, opts.tol, dimer_shape, settings())?;
    Ok(solution(scene, r, &start, opts.tol, t.elapsed().as_secs_f64(), None))
}

/// The dimer levels' minimizer: the normal-line CG to |r|/|g| <= 1e-8, as
/// before Newton. Newton along the normals fails at the dimer's level 1
/// (V = 0.13 from the evolver start; the CG converges there: F13 5.10834;
/// level 0 is the same with both, F13 5.10622). Session 6 saw it diverge
/// (453 squeeze merges, a free vertex 0.81 inside a bead); re-measured
/// on the recorded start (tests/minimizer_trimer.rs,
/// `dimer_level1_newton_stalls_after_squeeze_merges`) it does not diverge
/// but stalls: refinement leaves every free vertex outside the beads
/// (closest 1.9e-4), the first round converges quadratically, then each
/// squeeze merge into the receding contact line on bead 3 leaves a
/// neighbourhood the normal-only step cannot repair (the next round
/// linear at ~15% per step, the last `EnergyStalled` at |r|/|g| 2.1e-3,
/// 6 merges). A fix would regroom the merged vertex's star (or fall back
/// to the CG for that round) before Newton goes on; not done.
pub fn settings() -> super::Settings {
    super::Settings { gradient_tol: 1e-8, method: super::Method::ConjugateGradient, ..super::Settings::default() }
}
