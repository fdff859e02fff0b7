//! The rust trimer's and dimer's own start surfaces: no evolver process at all.
//!
//! The evolver trimer's first job builds the anchor's start surface in Rust
//! ([`crate::evolver::trimer::build_job`]: [`datafile::trimer_start`] written
//! as a `.fe`), refines it `pre_refine` times and runs the contact-angle
//! continuation from 50 degrees ([`datafile::continuation`]: theta0 and the
//! volume moved together) with `relax(stage_blocks)` per stage: blocks of
//! `g 20; u; V` (full-freedom gradient steps, equiangulation, vertex
//! averaging) with one-sided guards keeping free vertices out of the beads.
//! [`rust_start`] does the same on the same generated datafile, read back
//! by [`crate::evolver::dump::parse_datafile`]:
//!
//! - per stage, [`STAGE_BLOCKS`] + 1 blocks of [`BLOCK_CG`] full-freedom CG
//!   iterations ([`super::minimize`]), each followed by the squeeze
//!   ([`super::squeeze`]), the guards ([`push_out`]: a free vertex inside a
//!   bead goes radially back onto its surface), equiangulation, the removal
//!   of edges and vertices no facet uses, and vertex averaging
//!   ([`super::upkeep`]);
//! - then Newton along the normals at the scene's theta0 and the anchor's
//!   volume ([`super::trimer::relax_normal`]), and for another volume the
//!   evolver trimer's volume steps ([`datafile::volume_step_targets`]), each
//!   groomed as a stage and then relaxed the same way. That is the start
//!   level 0.
//!
//! - then, for other gaps, the evolver trimer's bead steps
//!   ([`gap_targets`]: gaps interpolated linearly from the anchor's, at most
//!   [`datafile::GAP_STEP`] per step, as [`datafile`]'s `gap_step_lines`):
//!   per step the beads move, contact-line vertices with their bead and
//!   free vertices by the inverse-square-distance weights of the script's
//!   `move_beads` ([`move_beads`]), and the step is groomed as a stage and
//!   relaxed by Newton along the normals. For s13 != s23 the steps go in
//!   two legs: in the quarter model to the symmetric waypoint
//!   ([`symmetric_waypoint`]: s13 = s23 = the smaller of the two), then the
//!   mesh is unfolded across x = 0 ([`super::half::unfold_across_x`]) and
//!   the half model's steps move the one remaining gap;
//! - under pressure control, the evolver trimer's order: the bead steps
//!   at the anchor's volume, then from there the evolver script's secant
//!   volume steps towards the pressure at the scene's gaps
//!   ([`to_pressure`]), then the switch to fixed P: Newton along the
//!   normals on E - P V, no volume constraint. That is the start level 0,
//!   and every level above it is relaxed at fixed P
//!   ([`super::trimer::minimizer_model`] carries the control).
//!
//! The dimer ([`rust_dimer_start`], scope [`dimer_applies`]: s13 = s23,
//! fixed volume, the quarter model) mirrors the evolver dimer job
//! ([`crate::evolver::dimer`]): the generated dimer datafile (narrower
//! caps) and its continuation at the scene itself from 20 deg
//! ([`crate::evolver::trimer::ThreeSettings::for_scene`]: 8 blocks per
//! stage), with the beads as one-sided guards inside the descent (the
//! minimizer model's `guards`: every settle of the CG pushes a free vertex
//! out of a bead within its mirror planes, and the volume correction does
//! not push a vertex resting on a guard into it; without them the first
//! stage ran the seam through the 12 contact); then the gradient flow
//! ([`dimer_flow`]: [`DIMER_FLOW_BLOCKS`] blocks of `relax(10)`, the seam
//! crossing [`seam_y`] read after each, classified by the evolver flow's
//! rule); a flow that snaps in or pops out ends
//! [`TrimerError::DimerDecays`] (no such solution, exit 3, with the
//! [`DimerState`] evolver's dimer reports for the same flow), one still moving
//! [`TrimerError::NotConverged`] ([`flow_failure`]), before any level; a
//! stationary one is converged by Newton along the normals with the
//! squeeze (free vertices merged into the receding contact line on bead 3,
//! a mirror vertex along its mirror: [`super::squeeze`]). The details'
//! `start` says so, with the flow's blocks and d. The dimer's blocks are
//! steepest descent (evolver's `g`), not the CG: with the CG the flow at
//! V = 0.13, s = 0 snapped in after 5 blocks (seam y -0.0186) where
//! evolver's is stationary; with steepest descent it is stationary (d
//! 0.0249; evolver 0.0278) and the levels agree with evolver's
//! ([`super::dimer`] has the numbers).
//!
//! Scope ([`applies`]): the trimer in its mirror models, the quarter model
//! for s13 = s23 and the half model otherwise, at fixed volume or fixed
//! pressure. The dimer and the full model (`--full`) keep the evolver start
//! (and the rust engine refuses them at fixed pressure:
//! [`crate::engine::Rust`]). At fixed pressure the start ends typed where
//! it cannot reach the pressure ([`to_pressure`]: the secant's dP/dV turns
//! non-positive, so P lies beyond the branch's extremum or the trimer is
//! unstable at fixed P there; [`TrimerError::NoSolution`] naming the
//! pressure range the steps covered). That is known only after the bead
//! steps, so it cannot be refused before any work. No stiffness refusal
//! as the two-bead bridge's ([`super::bridge`]'s `MIN_PRESSURE_STIFFNESS`,
//! calibrated against the exact bridge) is applied: the trimer has no exact
//! family to calibrate one on, and the finest level's stability probe
//! reports the fixed-P index.
//!
//! Bead steps, measured at V = 0.2 on a machine at load 10-15: s12 = 0.15
//! (20 steps) start 255-355 s wall, 1494 facets; s12 = 0 (40 steps) 991 s,
//! 1450 facets. The levels from this start converge more slowly than the
//! evolver path the trimer's ratio bracket was measured on: at s12 = 0.15
//! F12 2.756451, 2.759681, 2.761553 (ratio 1.73), so its two-level claim
//! (+- 4.8e-4) missed the third level; three levels measure the ratio
//! (tests/minimizer_trimer.rs, `rust_start_at_other_gaps_...`).
//!
//! Fixed pressure at touching beads (s12 = s13 = s23 = 0, theta0 5, levels
//! 0-2, load 11-14; tests/minimizer_trimer.rs,
//! `rust_trimer_at_fixed_pressure_at_touching_beads_...`): P = -6, the 40
//! bead steps and 2 volume steps 141 s (44 s CPU for the whole solve), V
//! 0.195793; P = -4.5, 13 volume steps, start 178 s, V 0.271956. At
//! theta0 = 10 deg, P = -4.5 passes (V 0.264385) and P = -6 ends not
//! converged at level 1 (|r|/|g| 2.3e-2, energy stalled), typed.
//!
//! The half model, measured at V = 0.2, s12 = 0.1, s13 = 0 at load 12
//! (tests/minimizer_trimer.rs, `rust_half_model_agrees_...`): s23 = 0.02
//! (8 half-model steps) start 80 s, 2984 facets, levels 0-2 278 s in all,
//! F12 3.90450 +- 4.9e-3, F13 6.04448 +- 2.4e-3, F23 5.63846 +- 2.6e-3
//! against evolver's half model 3.90513, 6.04422, 5.63854 (each +- 2.2e-3
//! to 2.7e-3); s23 = 0.05 (20 steps) start 117 s, levels 0-2 307 s, F12
//! 3.91667 +- 5.1e-3, F13 6.05825 +- 2.6e-3, F23 5.02550 +- 6.1e-4,
//! where evolver's own half model has no answer: its 12th bead step (s23
//! = 0.03) aborts (SIGABRT, Hessian index 5).

use std::time::Instant;

use nalgebra::Point3;

use super::squeeze::squeeze;
use super::trimer::{minimizer_model, relax_normal, settings, without_guards, Start, SQUEEZE_TOL_L0};
use super::upkeep::{average_vertices, equiangulate, remove_unused};
use super::{minimize, Constraint, Method, Model as MinModel, Settings};
use crate::error::{Result, TrimerError};
use crate::evolver::dimer::{classify_flow, DimerOutcome, DimerState, DIMER_NECK_CLOSED, DIMER_SOLVE_BLOCKS, DIMER_STATIONARY_TOL};
use crate::evolver::trimer::datafile::{self, con_sphere, ModelKind, ThreeModel, CON_PLANE_X, CON_PLANE_Z};
use crate::evolver::trimer::{build_job, ThreeSettings, TRIMER_ANCHOR};
use crate::mesh::Mesh;
use crate::scene::{Control, Gaps3, Morphology, Scene};

/// Grooming blocks per continuation stage (evolver's `stage_blocks`).
pub const STAGE_BLOCKS: usize = 5;
/// Full-freedom CG iterations per block (evolver's `g 20`).
pub const BLOCK_CG: usize = 20;

/// Whether [`rust_start`] builds the start of `scene` (see the module doc);
/// `full`: the `--full` option.
pub fn applies(scene: &Scene, full: bool) -> bool {
    scene.beads.len() == 3 && scene.morphology == Morphology::Trimer && !full
}

/// The symmetric gaps the quarter-model bead steps go to before the half
/// model takes over (`to` itself when s13 = s23): s13 and s23 both at the
/// smaller of the two, so the half model's steps move one gap only and a
/// touching contact (s = 0) stays touching all the way.
pub fn symmetric_waypoint(to: [f64; 3]) -> [f64; 3] {
    let m = to[1].min(to[2]);
    [to[0], m, m]
}

/// The gap triples of the bead steps from `from` to `to`: linear in the
/// gaps, at most [`datafile::GAP_STEP`] per step in any gap, the last one
/// `to` (empty when they agree to 1e-9).
pub fn gap_targets(from: [f64; 3], to: [f64; 3]) -> Vec<[f64; 3]> {
    let dg = (0..3).map(|k| (to[k] - from[k]).abs()).fold(0.0, f64::max);
    if dg < 1e-9 {
        return Vec::new();
    }
    let n = (dg / datafile::GAP_STEP - 1e-9).ceil().max(1.0) as usize;
    (1..=n).map(|k| {
        let t = k as f64 / n as f64;
        std::array::from_fn(|i| if k == n { to[i] } else { (from[i] + t * (to[i] - from[i])).max(0.0) })
    }).collect()
}

/// Moves the beads of `mesh` from `from` to `to` (centres, by bead): a
/// vertex on bead i's sphere moves with bead i; a free vertex by the
/// displacements weighted by 1 / (d_i^2 + 1e-8), d_i its distance from
/// bead i's surface (the evolver script's `move_beads`).
pub fn move_beads(mesh: &mut Mesh, from: &[Point3<f64>], to: &[Point3<f64>], radius: f64) {
    let d: Vec<_> = from.iter().zip(to).map(|(a, b)| b - a).collect();
    for v in mesh.vertices.iter_mut().filter(|v| !v.fixed) {
        if let Some(i) = (0..3).find(|&i| v.constraints.contains(&con_sphere(i))) {
            v.pos += d[i];
            continue;
        }
        let w: Vec<f64> = from.iter().map(|c| {
            let di = (v.pos - c).norm() - radius;
            1.0 / (di * di + 1e-8)
        }).collect();
        let ws: f64 = w.iter().sum();
        let step = w.iter().zip(&d).map(|(wi, di)| di * *wi).fold(nalgebra::Vector3::zeros(), |a, b| a + b) / ws;
        v.pos += step;
    }
}

/// Moves every free vertex (on no sphere) that is inside a bead radially
/// back onto that bead's surface (evolver's one-sided guards). Returns how
/// many moved.
pub fn push_out(mesh: &mut Mesh, model: &ThreeModel) -> usize {
    let spheres: Vec<usize> = (0..3).map(con_sphere).collect();
    let mut moved = 0;
    for v in mesh.vertices.iter_mut().filter(|v| !v.fixed && !v.constraints.iter().any(|c| spheres.contains(c))) {
        for b in &model.beads {
            let u = v.pos - b.center;
            if u.norm() < b.radius {
                v.pos = b.center + u.normalize() * b.radius;
                moved += 1;
            }
        }
    }
    moved
}

/// The minimizer's model of `model` at gaps `g`, contact angle
/// `theta_deg` and total volume `v_total`.
fn model_at(g: [f64; 3], theta_deg: f64, v_total: f64, model: &ThreeModel) -> Result<MinModel> {
    minimizer_model(&Scene::three_beads(Gaps3 { s12: g[0], s13: g[1], s23: g[2] }, theta_deg, Control::Volume(v_total), Morphology::Trimer)?, model)
}

/// [`groom_stage`] with the level-0 squeeze tolerance [`SQUEEZE_TOL_L0`].
fn groom(mesh: &mut Mesh, mm: &MinModel, model: &ThreeModel, what: &str) -> Result<()> {
    groom_stage(mesh, mm, model, SQUEEZE_TOL_L0, what)
}

/// One continuation stage's grooming of the rust start (module doc):
/// [`STAGE_BLOCKS`] + 1 blocks of [`BLOCK_CG`] full-freedom CG iterations
/// under `mm`, each followed by the squeeze (tolerance `squeeze_tol`), the
/// guards ([`push_out`]), equiangulation, the removal of unused elements
/// and vertex averaging. Also the first half of a volume step (Newton along
/// the normals alone from the previous volume does not converge); `what`
/// names the stage in a [`TrimerError::NotConverged`].
pub fn groom_stage(mesh: &mut Mesh, mm: &MinModel, model: &ThreeModel, squeeze_tol: f64, what: &str) -> Result<()> {
    for _ in 0..=STAGE_BLOCKS {
        cg_block(mesh, mm, what)?;
        upkeep(mesh, mm, model, squeeze_tol);
    }
    Ok(())
}

/// One block of [`block_settings`]' descent under `mm`; `what` names the
/// stage in a [`TrimerError::NotConverged`].
fn cg_block(mesh: &mut Mesh, mm: &MinModel, what: &str) -> Result<()> {
    let out = minimize(mesh, mm, &block_settings(mm)).map_err(|e| TrimerError::NotConverged { reason: format!("rust start, {what}: {e}") })?;
    *mesh = out.mesh;
    Ok(())
}

/// The mesh upkeep after a grooming block: the squeeze (tolerance
/// `squeeze_tol`), the guards ([`push_out`]), equiangulation, the removal
/// of unused edges and vertices, and vertex averaging.
fn upkeep(mesh: &mut Mesh, mm: &MinModel, model: &ThreeModel, squeeze_tol: f64) {
    let plane_normal = |c: usize| match mm.constraint(c) {
        Ok(Constraint::Plane { normal, .. }) => Some(*normal),
        _ => None,
    };
    let is_sphere = |c: usize| matches!(mm.constraint(c), Ok(Constraint::Sphere { .. }));
    let spheres: Vec<(usize, Point3<f64>, f64)> = model.beads.iter().enumerate().map(|(i, b)| (con_sphere(i), b.center, b.radius)).collect();
    squeeze(mesh, &spheres, squeeze_tol);
    push_out(mesh, model);
    equiangulate(mesh);
    remove_unused(mesh);
    average_vertices(mesh, &plane_normal, &is_sphere);
}

/// The minimizer's model of `job_scene`'s mesh (`model`) at contact angle
/// `theta_deg` and total volume `v_total` (a continuation stage, a volume step).
/// For the dimer with the beads as one-sided guards inside the descent
/// ([`MinModel`]'s `guards`): measured without them, the first stage's CG
/// (20 deg, touching beads) ran the seam vertex through the 12 contact (y
/// 0.63 to -0.07) and the volume negative in 9 blocks, the grooming's
/// [`push_out`] between blocks coming too late. The trimer's continuation
/// from 50 deg was measured without them and keeps that.
fn job_model_at(job_scene: &Scene, model: &ThreeModel, theta_deg: f64, v_total: f64) -> Result<MinModel> {
    let gaps = job_scene.gaps3().ok_or_else(|| TrimerError::invalid("beads", job_scene.beads.len(), "three beads"))?;
    let mut mm = minimizer_model(&Scene::three_beads(gaps, theta_deg, Control::Volume(v_total), job_scene.morphology)?, model)?;
    if job_scene.morphology == Morphology::Dimer {
        mm.guards = model.beads.iter().map(|b| (b.center, b.radius)).collect();
    }
    Ok(mm)
}

/// One grooming stage, evolver's `relax(blocks)` (`blocks` x `g 20; u; V`,
/// then `g 20`): `blocks` blocks of [`BLOCK_CG`] full-freedom CG iterations
/// under `mm`, each followed by the squeeze, the guards ([`push_out`]),
/// equiangulation, the removal of unused edges and vertices, and vertex
/// averaging, then one more CG block (so the stage ends relaxed and on its
/// volume, as evolver's ends with `g`). `what` names the stage in the error
/// when the CG fails ([`TrimerError::NotConverged`]).
pub fn groom_blocks(mesh: &mut Mesh, mm: &MinModel, model: &ThreeModel, blocks: usize, what: &str) -> Result<()> {
    for _ in 0..blocks {
        cg_block(mesh, mm, what)?;
        upkeep(mesh, mm, model, SQUEEZE_TOL_L0);
    }
    cg_block(mesh, mm, what)
}

/// The descent of one grooming block ([`groom_stage`], [`groom_blocks`]):
/// [`BLOCK_CG`] iterations of the projected CG; for the dimer (a model with guards) steepest descent with
/// the same line search (the CG restarted every step), evolver's `g 20`
/// itself: the dimer's flow must follow the gradient, and the CG's longer
/// moves take a metastable dimer over its snap-in (measured at V = 0.13:
/// with the CG the flow snapped in after 5 blocks; with steepest descent
/// it is stationary, d 0.0249).
fn block_settings(mm: &MinModel) -> Settings {
    let restart_every = if mm.guards.is_empty() { Settings::default().restart_every } else { 1 };
    Settings { max_iterations: BLOCK_CG, method: Method::ConjugateGradient, restart_every, ..Settings::default() }
}

/// The start surface of `job_scene` as the evolver job builds it
/// ([`build_job`]'s generated datafile, read back without its guards),
/// refined `set.pre_refine` times, and the stages of its contact-angle
/// continuation ([`datafile::continuation`]: from `set.theta_start_deg` and
/// the start volume to `job_scene`'s theta0 and volume, `set.stages` + 1
/// stages). Quarter model only ([`TrimerError::InvalidInput`] otherwise).
pub(crate) fn generated(job_scene: &Scene, set: &ThreeSettings) -> Result<(ThreeModel, Mesh, Vec<datafile::Stage>)> {
    let job = build_job(job_scene, &crate::evolver::EvolverOptions::default(), set)?;
    let model = job.model.clone();
    if model.kind != ModelKind::Quarter {
        return Err(TrimerError::invalid("model", format!("{:?}", model.kind), "the quarter model for the rust start"));
    }
    let Control::Volume(v_total) = job_scene.control else {
        return Err(TrimerError::invalid("control", format!("{:?}", job_scene.control), "volume control for the rust start's continuation"));
    };
    let mut mesh = without_guards(&crate::evolver::dump::parse_datafile(&job.datafile)?);
    let v_start = mesh.bodies.first().and_then(|b| b.target_volume).ok_or_else(|| TrimerError::NoSolution("the generated start datafile has no body volume".into()))?;
    for _ in 0..set.pre_refine {
        mesh = super::bridge::refine(&mesh);
    }
    let stages = datafile::continuation(set.theta_start_deg, v_start, job_scene.theta0_deg, v_total / model.kind.copies(), set.stages);
    Ok((model, mesh, stages))
}

/// Continuation stage `k` (0-based) of [`generated`]: [`groom_blocks`] of
/// `set.stage_blocks` at the stage's theta0 and volume, as the job's
/// script runs it (`relax(stage_blocks)`).
fn run_stage(job_scene: &Scene, model: &ThreeModel, mesh: &mut Mesh, st: &datafile::Stage, k: usize, set: &ThreeSettings) -> Result<()> {
    let mm = job_model_at(job_scene, model, st.theta0_deg, st.control * model.kind.copies())?;
    groom_blocks(mesh, &mm, model, set.stage_blocks as usize, &format!("continuation stage {} (theta0 {:.2} deg)", k + 1, st.theta0_deg))
}

/// The generated start surface of `job_scene` with every stage of its
/// continuation run: the mesh the evolver job's script has before its levels.
pub fn continued(job_scene: &Scene, set: &ThreeSettings) -> Result<(ThreeModel, Mesh)> {
    let (model, mut mesh, stages) = generated(job_scene, set)?;
    for (k, st) in stages.iter().enumerate() {
        run_stage(job_scene, &model, &mut mesh, st, k, set)?;
    }
    Ok((model, mesh))
}

/// Newton along the normals under `mm` (either control); the relaxed mesh
/// and its pressure, or [`TrimerError::NotConverged`] naming `what`.
fn newton_normal(mesh: &mut Mesh, mm: &MinModel, what: &str) -> Result<f64> {
    let (out, _) = relax_normal(mesh, mm, &settings(), SQUEEZE_TOL_L0, 0)?;
    if !out.termination.converged() {
        return Err(TrimerError::NotConverged { reason: format!("rust start, {what}: Newton along the normals ended with {:?} at |r|/|g| = {:.2e}", out.termination, out.relative_residual) });
    }
    *mesh = out.mesh;
    Ok(out.pressure)
}

/// One volume step at gaps `g`: groomed as a continuation stage first
/// (`groomed`; Newton along the normals from the previous volume alone ends
/// at |r|/|g| = 0.99, measured on the first step 0.2 -> 0.1845), then Newton
/// along the normals at total volume `v`; returns the pressure.
fn volume_step(mesh: &mut Mesh, model: &ThreeModel, g: [f64; 3], theta_deg: f64, v: f64, groomed: bool) -> Result<f64> {
    let mm = model_at(g, theta_deg, v, model)?;
    if groomed {
        groom(mesh, &mm, model, &format!("volume step to V = {v}"))?;
    }
    newton_normal(mesh, &mm, &format!("volume step to V = {v}"))
}

/// The bead steps at total volume `v` from the anchor's gaps to `to`: the
/// quarter model's to the symmetric waypoint, then (s13 != s23) the mesh
/// unfolded across x = 0 and the half model's steps to `to`. Returns the
/// model at `to` and the last step's pressure (None: no step).
fn bead_steps(mesh: &mut Mesh, model: ThreeModel, to: [f64; 3], theta_deg: f64, v: f64) -> Result<(ThreeModel, Option<f64>)> {
    let mut model = model;
    let mut pressure = None;
    let sym = symmetric_waypoint(to);
    let legs = [(TRIMER_ANCHOR.gaps, sym, ModelKind::Quarter), (sym, to, ModelKind::Half)];
    for (from, leg_to, kind) in legs {
        if kind == ModelKind::Half {
            if (to[1] - to[2]).abs() < 1e-12 {
                break;
            }
            *mesh = super::half::unfold_across_x(mesh)?;
            let here = Scene::three_beads(Gaps3 { s12: from[0], s13: from[1], s23: from[2] }, theta_deg, Control::Volume(v), Morphology::Trimer)?;
            model = ThreeModel::new(&here, ModelKind::Half)?;
        }
        for g in gap_targets(from, leg_to) {
            let step = Scene::three_beads(Gaps3 { s12: g[0], s13: g[1], s23: g[2] }, theta_deg, Control::Volume(v), Morphology::Trimer)?;
            let next = ThreeModel::new(&step, kind)?;
            let centres = |m: &ThreeModel| m.beads.iter().map(|b| b.center).collect::<Vec<_>>();
            move_beads(mesh, &centres(&model), &centres(&next), model.beads[0].radius);
            model = next;
            let mm = minimizer_model(&step, &model)?;
            let what = format!("bead step to gaps ({:.4}, {:.4}, {:.4})", g[0], g[1], g[2]);
            groom(mesh, &mm, &model, &what)?;
            pressure = Some(newton_normal(mesh, &mm, &what)?);
        }
    }
    Ok((model, pressure))
}

/// The scene's model and level-0 start built and relaxed in Rust (see the
/// module doc). Errors: [`TrimerError::Unsupported`] outside [`applies`];
/// [`TrimerError::NotConverged`] naming the stage, volume or bead step
/// whose relaxation failed; under pressure control
/// [`TrimerError::NoSolution`] when the volume steps cannot reach the
/// pressure ([`to_pressure`]).
pub fn rust_start(scene: &Scene) -> Result<(ThreeModel, Start)> {
    if !applies(scene, false) {
        return Err(TrimerError::Unsupported {
            engine: "rust".into(),
            what: "a rust start surface for this scene".into(),
            reason: "the rust start covers the trimer in its mirror models (quarter model for s13 = s23, half model otherwise), at fixed volume or pressure; other scenes start from evolver".into(),
        });
    }
    let t = Instant::now();
    let anchor_gaps = TRIMER_ANCHOR.gaps;
    let gaps = Gaps3 { s12: anchor_gaps[0], s13: anchor_gaps[1], s23: anchor_gaps[2] };
    let anchor = Scene::three_beads(gaps, scene.theta0_deg, Control::Volume(TRIMER_ANCHOR.volume), Morphology::Trimer)?;
    // the anchor job's datafile and stages, as the dimer's (`continued`);
    // the trimer grooms each stage by `groom_stage` (what it was measured
    // with), the dimer by evolver's `relax(stage_blocks)`
    let (model, mut mesh, stages) = generated(&anchor, &ThreeSettings::for_scene(&anchor))?;
    let copies = model.kind.copies();
    for (k, st) in stages.iter().enumerate() {
        let mm = model_at(anchor_gaps, st.theta0_deg, st.control * copies, &model)?;
        groom(&mut mesh, &mm, &model, &format!("continuation stage {} (theta0 {:.2} deg)", k + 1, st.theta0_deg))?;
    }
    let theta = scene.theta0_deg;
    let mut pressure = volume_step(&mut mesh, &model, anchor_gaps, theta, TRIMER_ANCHOR.volume, false)?;
    let to = scene.gaps3().map(|g| g.as_array()).ok_or_else(|| TrimerError::invalid("beads", scene.beads.len(), "three beads"))?;
    let model = match scene.control {
        // the volume steps at the anchor's gaps, then the bead steps at the scene's volume
        Control::Volume(v_scene) => {
            for v in datafile::volume_step_targets(TRIMER_ANCHOR.volume, v_scene) {
                pressure = volume_step(&mut mesh, &model, anchor_gaps, theta, v, true)?;
            }
            let (model, p) = bead_steps(&mut mesh, model, to, theta, v_scene)?;
            pressure = p.unwrap_or(pressure);
            model
        }
        // the bead steps at the anchor's volume, the volume steps to P at the
        // scene's gaps, then fixed P (the evolver trimer's order)
        Control::Pressure(p) => {
            let (model, pb) = bead_steps(&mut mesh, model, to, theta, TRIMER_ANCHOR.volume)?;
            let p_gaps = pb.unwrap_or(pressure);
            to_pressure(&mut mesh, p, TRIMER_ANCHOR.volume, p_gaps, &mut |m, v, groomed| volume_step(m, &model, to, theta, v, groomed)).map_err(|e| with_gaps(e, to, theta))?;
            pressure = newton_normal(&mut mesh, &minimizer_model(scene, &model)?, &format!("fixed pressure P = {p}"))?;
            model
        }
    };
    let source = match model.kind {
        ModelKind::Half => "rust start (the generated datafile, continuation in Rust, unfolded across x = 0 into the half model; no evolver)",
        _ => "rust start (the generated datafile, continuation in Rust; no evolver)",
    };
    Ok((model, Start { mesh, level: 0, source: source.into(), pressure, wall_s: t.elapsed().as_secs_f64() }))
}

/// A [`to_pressure`] refusal with the scene's gaps and contact angle named.
fn with_gaps(e: TrimerError, g: [f64; 3], theta_deg: f64) -> TrimerError {
    match e {
        TrimerError::NoSolution(m) => TrimerError::NoSolution(format!("{m} (the trimer at gaps {g:?}, theta0 {theta_deg} deg)")),
        e => e,
    }
}

/// Whether [`rust_dimer_start`] builds the start of `scene`: three beads,
/// morphology dimer, s13 = s23 (quarter model), fixed volume, not `--full`
/// (the scenes the evolver dimer job runs).
pub fn dimer_applies(scene: &Scene, full: bool) -> bool {
    scene.beads.len() == 3 && scene.morphology == Morphology::Dimer && matches!(scene.control, Control::Volume(_)) && scene.mirror_x() && !full
}

/// Blocks of the rust dimer's gradient flow (the evolver dimer flow's
/// [`DIMER_SOLVE_BLOCKS`]), each a [`groom`] of [`DIMER_FLOW_GROOM`]
/// (evolver's `relax(10)`), the seam crossing read after every block.
pub const DIMER_FLOW_BLOCKS: usize = DIMER_SOLVE_BLOCKS as usize;
/// Grooming blocks per flow block (evolver's `relax(10)`).
pub const DIMER_FLOW_GROOM: usize = 10;

/// The y of the seam crossing: the one free vertex (on no sphere) on both
/// mirror planes z = 0 and x = 0 (the evolver flow's `seam_out`: the
/// throat meniscus on the line from the 12 contact to bead 3's centre).
/// None when there is none, or more than one.
pub fn seam_y(mesh: &Mesh) -> Option<f64> {
    let spheres: Vec<usize> = (0..3).map(con_sphere).collect();
    let mut on_seam = mesh
        .vertices
        .iter()
        .filter(|v| v.constraints.contains(&CON_PLANE_Z) && v.constraints.contains(&CON_PLANE_X) && !v.constraints.iter().any(|c| spheres.contains(c)));
    match (on_seam.next(), on_seam.next()) {
        (Some(v), None) => Some(v.pos.y),
        _ => None,
    }
}

/// The rust dimer's gradient flow: the seam crossing after every block.
#[derive(Clone, Debug, PartialEq)]
pub struct DimerFlowRecord {
    /// [`seam_y`] after every block.
    pub seam_y: Vec<f64>,
    /// The last crossing's distance below bead 3's surface (the paper's d).
    pub d: f64,
    pub outcome: DimerOutcome,
}

/// Runs `blocks` flow blocks on `mesh` (each [`groom`] with
/// [`DIMER_FLOW_GROOM`] under `mm`), reads [`seam_y`] after each and
/// classifies the flow as the evolver dimer's (`classify_flow`). A flow
/// that has snapped in or popped out stops there (from the second block
/// on). Errors: [`TrimerError::DimerDecays`] ([`DimerState::NeckClosed`])
/// when the seam vertex is gone (merged into bead 3's contact line: the neck closed);
/// the grooming's own errors.
pub fn dimer_flow(mesh: &mut Mesh, mm: &MinModel, model: &ThreeModel, scene: &Scene, blocks: usize) -> Result<DimerFlowRecord> {
    let mut ys = Vec::with_capacity(blocks);
    for k in 0..blocks {
        groom_blocks(mesh, mm, model, DIMER_FLOW_GROOM, &format!("dimer flow block {}", k + 1))?;
        let y = seam_y(mesh).ok_or_else(|| TrimerError::DimerDecays {
            state: DimerState::NeckClosed,
            detail: format!("rust dimer start: after flow block {} of {blocks} no free vertex is left on the seam (x = 0, z = 0; the last crossing {:?}): the neck closed onto bead 3 (pop-out), so the dimer decays here", k + 1, ys.last()),
            solution: None,
        })?;
        ys.push(y);
        if ys.len() >= 2 && matches!(classify_flow(scene, &ys).1, DimerOutcome::SnapIn | DimerOutcome::PopOut) {
            break;
        }
    }
    if ys.len() < 2 {
        return Err(TrimerError::invalid("blocks", blocks, "at least 2 flow blocks"));
    }
    let (d, outcome) = classify_flow(scene, &ys);
    Ok(DimerFlowRecord { seam_y: ys, d, outcome })
}

/// Why a dimer flow outcome other than stationary ends the rust dimer
/// start: snap-in and pop-out as [`TrimerError::DimerDecays`] (the dimer
/// decays at this scene: exit 3, no such solution; the state is the one
/// the evolver dimer reports for the same flow, [`DimerState::of`]), a flow still moving as
/// [`TrimerError::NotConverged`]. None when stationary.
pub fn flow_failure(flow: &DimerFlowRecord) -> Option<TrimerError> {
    let blocks = flow.seam_y.len();
    let last = flow.seam_y.last().copied().unwrap_or(f64::NAN);
    let decays = |state: DimerState, why: String| TrimerError::DimerDecays { state, detail: format!("rust dimer start: the gradient flow {why}, so the dimer decays here"), solution: None };
    match flow.outcome {
        DimerOutcome::Stationary => None,
        DimerOutcome::SnapIn => Some(decays(DimerState::ThroatFilled, format!("snapped in after {blocks} blocks: the throat meniscus ran past the line of centres 12 (seam y {last:.4})"))),
        DimerOutcome::PopOut => Some(decays(DimerState::NeckClosed, format!("popped out after {blocks} blocks: the neck closed onto bead 3 (d {:.2e} < {DIMER_NECK_CLOSED:e})", flow.d))),
        DimerOutcome::Moving => {
            let half = &flow.seam_y[blocks / 2 - 1..];
            let drift = half.iter().fold(0.0f64, |m, y| m.max((y - last).abs()));
            Some(TrimerError::NotConverged { reason: format!("rust dimer start: the gradient flow did not settle in {blocks} blocks: the seam crossing moved {drift:.2e} over the second half (stationary below {DIMER_STATIONARY_TOL:e}; d {:.4})", flow.d) })
        }
    }
}

/// The rust dimer's start, no evolver process (see the module doc): the
/// generated dimer datafile and its continuation from
/// [`crate::evolver::trimer::DIMER_THETA_START_DEG`] at the scene
/// ([`continued`], the dimer's [`ThreeSettings::for_scene`]), the gradient
/// flow ([`dimer_flow`], [`DIMER_FLOW_BLOCKS`]), which must be stationary
/// ([`flow_failure`] otherwise), then Newton along the normals with the
/// squeeze ([`relax_normal`]; a squeezed mirror vertex merges along its
/// mirror). Errors: [`TrimerError::Unsupported`] outside
/// [`dimer_applies`]; [`flow_failure`]'s; [`TrimerError::NotConverged`]
/// when the Newton does not converge.
pub fn rust_dimer_start(scene: &Scene) -> Result<(ThreeModel, Start, DimerFlowRecord)> {
    if !dimer_applies(scene, false) {
        return Err(TrimerError::Unsupported {
            engine: "rust".into(),
            what: "a rust dimer start for this scene".into(),
            reason: "the rust dimer start covers the dimer at fixed volume with s13 = s23 (quarter model)".into(),
        });
    }
    let t = Instant::now();
    let set = ThreeSettings::for_scene(scene);
    let (model, mut mesh) = continued(scene, &set)?;
    let Control::Volume(v) = scene.control else { unreachable!("dimer_applies: volume control") };
    let flow = dimer_flow(&mut mesh, &job_model_at(scene, &model, scene.theta0_deg, v)?, &model, scene, DIMER_FLOW_BLOCKS)?;
    let mm = minimizer_model(scene, &model)?;
    if let Some(e) = flow_failure(&flow) {
        return Err(e);
    }
    let (out, merges) = relax_normal(&mesh, &mm, &settings(), SQUEEZE_TOL_L0, 0)?;
    if !out.termination.converged() {
        return Err(TrimerError::NotConverged { reason: format!("rust dimer start: Newton along the normals after the flow ended with {:?} at |r|/|g| = {:.2e} ({merges} squeeze merges)", out.termination, out.relative_residual) });
    }
    let source = format!(
        "rust dimer start (the generated datafile, continuation from {} deg, {}-block gradient flow stationary with d = {:.4}, Newton along the normals with {merges} squeeze merges; no evolver)",
        set.theta_start_deg,
        flow.seam_y.len(),
        flow.d
    );
    Ok((model, Start { mesh: out.mesh, level: 0, source, pressure: out.pressure, wall_s: t.elapsed().as_secs_f64() }, flow))
}

/// Volume steps (at most [`PRESSURE_STEPS`]) from volume `v0` (pressure
/// `p0`) until the pressure is within [`PRESSURE_MATCH`] of `p`, as the
/// evolver trimer's script does before it switches to fixed pressure
/// ([`datafile::volume_step_targets`]'s step bounds): a secant in P over
/// the branch's whole volume, the first step 2% of V towards larger V when
/// P must rise (dP/dV > 0 on the trimer branch), each clamped to
/// [`datafile::VOLUME_STEP`] and [`datafile::VOLUME_STEP_REL`] of V.
/// `step_to(mesh, v, groomed)` relaxes at volume v and returns P. Returns
/// the last step's pressure.
///
/// A step whose secant dP/dV is not positive ends the walk with
/// [`TrimerError::NoSolution`] naming the pressure range the steps covered:
/// the branch has turned (P has an extremum in V there, e.g. its minimum
/// towards the burst), so `p` lies beyond what the start reaches, or the
/// trimer there is unstable at fixed P (dP/dV <= 0 is the fixed-P
/// stability condition of one liquid body), where a fixed-P Newton could
/// not hold it either. [`TrimerError::NotConverged`] when
/// [`PRESSURE_STEPS`] steps end farther than [`PRESSURE_MATCH`].
pub(crate) fn to_pressure(mesh: &mut Mesh, p: f64, v0: f64, p0: f64, step_to: &mut dyn FnMut(&mut Mesh, f64, bool) -> Result<f64>) -> Result<f64> {
    let (mut v, mut pv) = (v0, p0);
    let mut slope: Option<f64> = None; // dP/dV
    let (mut lo, mut hi) = (p0, p0);
    for _ in 0..PRESSURE_STEPS {
        if (pv - p).abs() <= PRESSURE_MATCH * p.abs() {
            return Ok(pv);
        }
        let wanted = match slope {
            Some(s) => v + (p - pv) / s,
            None => v * if p > pv { 1.02 } else { 0.98 },
        };
        let bound = datafile::VOLUME_STEP.min(datafile::VOLUME_STEP_REL * v);
        let next = v + (wanted - v).clamp(-bound, bound);
        let pn = step_to(mesh, next, true)?;
        let s = (pn - pv) / (next - v);
        (lo, hi) = (lo.min(pn), hi.max(pn));
        if s.is_nan() || s <= 0.0 {
            return Err(TrimerError::NoSolution(format!(
                "pressure = {p} is not reached from the rust start: the volume steps from V = {v0} covered P in [{lo:.4}, {hi:.4}] and then P turned (dP/dV = {s:.3} <= 0 between V = {v:.5} and {next:.5}), so P = {p} lies beyond the branch's pressure extremum or the trimer is not stable at fixed pressure there; solve with --volume, or give a pressure in [{lo:.4}, {hi:.4}]"
            )));
        }
        slope = Some(s);
        (v, pv) = (next, pn);
    }
    if (pv - p).abs() <= PRESSURE_MATCH * p.abs() {
        return Ok(pv);
    }
    Err(TrimerError::NotConverged { reason: format!("rust start: {PRESSURE_STEPS} volume steps towards P = {p} ended at V = {v}, P = {pv}") })
}

/// Volume steps of [`to_pressure`] at most.
pub const PRESSURE_STEPS: usize = 40;

/// [`to_pressure`] stops within this relative distance of the pressure
/// asked for; the fixed-pressure Newton along the normals does the rest
/// (a trimer stable at fixed P: index 0 at the anchor, eigenvalue 23.6).
pub const PRESSURE_MATCH: f64 = 2e-3;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::FailureClass;

    /// A synthetic branch P(V) = -6 + 40 (V - 0.19) + 300 (V - 0.19)^2 ...
    /// with its minimum at V = 0.1233 (P = -7.333): the walk reaches a
    /// pressure on the rising side from V = 0.2, and a pressure below the
    /// minimum ends typed, naming the pressure range the steps covered.
    #[test]
    fn volume_steps_reach_the_pressure_or_refuse_beyond_the_branch_extremum() {
        let branch = |v: f64| -6.0 + 40.0 * (v - 0.19) + 300.0 * (v - 0.19).powi(2);
        let mut mesh = Mesh::default();
        let mut visited = Vec::new();
        let mut step = |_: &mut Mesh, v: f64, groomed: bool| {
            assert!(groomed, "every volume step is groomed");
            visited.push(v);
            Ok(branch(v))
        };
        let p = to_pressure(&mut mesh, -6.0, 0.2, branch(0.2), &mut step).unwrap();
        assert!((p + 6.0).abs() <= PRESSURE_MATCH * 6.0, "{p}");
        assert!(visited.len() < 10 && visited[0] < 0.2, "the first step goes down in V (P must fall): {visited:?}");
        // -8 lies below the branch's minimum: the secant walks down in V until P turns
        let mut step = |_: &mut Mesh, v: f64, _: bool| Ok(branch(v));
        match to_pressure(&mut mesh, -8.0, 0.2, branch(0.2), &mut step) {
            Err(TrimerError::NoSolution(m)) => {
                assert!(m.starts_with("pressure = -8 is not reached") && m.contains("dP/dV") && m.contains("--volume"), "{m}");
                // the range covered reaches down to the minimum's neighbourhood, never below it
                let lo: f64 = m.split("P in [").nth(1).unwrap().split(',').next().unwrap().parse().unwrap();
                assert!((-7.334..-7.0).contains(&lo), "{m}");
            }
            other => panic!("expected NoSolution, got {other:?}"),
        }
        // a branch unstable at fixed P (dP/dV < 0 from the start) is refused at its first step
        let mut falling = |_: &mut Mesh, v: f64, _: bool| Ok(-6.0 - 10.0 * (v - 0.2));
        assert!(matches!(to_pressure(&mut mesh, -5.0, 0.2, -6.0, &mut falling), Err(TrimerError::NoSolution(_))));
    }

    /// Every trimer in a mirror model takes the Rust start at either
    /// control (the half model and other gaps at fixed P included); the
    /// full model and the dimer do not.
    #[test]
    fn the_rust_start_applies_to_both_controls_in_the_mirror_models() {
        let sc = |g: [f64; 3], c: Control, m: Morphology| Scene::three_beads(Gaps3 { s12: g[0], s13: g[1], s23: g[2] }, 5.0, c, m).unwrap();
        for g in [[0.1, 0.0, 0.0], [0.0, 0.0, 0.0], [0.15, 0.0, 0.0], [0.1, 0.0, 0.02]] {
            for c in [Control::Volume(0.2), Control::Pressure(-6.0)] {
                assert!(applies(&sc(g, c, Morphology::Trimer), false), "{g:?} {c:?}");
                assert!(!applies(&sc(g, c, Morphology::Trimer), true), "--full: {g:?} {c:?}");
            }
        }
        assert!(!applies(&sc([0.0, 0.0, 0.0], Control::Volume(0.13), Morphology::Dimer), false));
    }

    fn dimer(v: f64) -> Scene {
        Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v), Morphology::Dimer).unwrap()
    }

    fn record(scene: &Scene, ys: Vec<f64>) -> DimerFlowRecord {
        let (d, outcome) = classify_flow(scene, &ys);
        DimerFlowRecord { seam_y: ys, d, outcome }
    }

    /// The flow verdicts on synthetic seam histories (bead 3's lowest point
    /// on the seam at y = sqrt(3) - 1 = 0.732 for touching beads): a seam
    /// that settles next to bead 3 is stationary and starts the dimer; one
    /// past the line of centres 12 (y < 0) snapped in, one within 2e-3 of
    /// bead 3 popped out (both: the dimer decays, `DimerDecays`, exit 3, in
    /// the states evolver's dimer reports for those flows);
    /// one still creeping by 1e-3 per block did not settle (`NotConverged`).
    #[test]
    fn dimer_flow_verdicts_are_typed() {
        let scene = dimer(0.13);
        let y_neck = scene.beads[2].center.y - scene.beads[2].radius;
        assert!((y_neck - (3f64.sqrt() - 1.0)).abs() < 1e-12, "{y_neck}");
        let settle: Vec<f64> = (0..50).map(|k| 0.70 + 0.004 * (-(k as f64) / 5.0).exp()).collect();
        let st = record(&scene, settle);
        assert_eq!(st.outcome, DimerOutcome::Stationary);
        assert!((st.d - (y_neck - st.seam_y[49])).abs() < 1e-15 && st.d > 0.03);
        assert!(flow_failure(&st).is_none());
        let snap = record(&scene, vec![0.70, 0.3, -0.01]);
        assert_eq!(snap.outcome, DimerOutcome::SnapIn);
        let e = flow_failure(&snap).unwrap();
        assert!(matches!(e, TrimerError::DimerDecays { state: DimerState::ThroatFilled, ref detail, solution: None } if detail.contains("snapped in")), "{e:?}");
        assert_eq!((e.class(), e.class().exit_code()), (FailureClass::NoSolution, 3));
        assert_eq!(e.to_json()["error"]["state"], "throat_filled");
        let pop = record(&scene, vec![0.70, 0.72, y_neck - 1e-3]);
        assert_eq!(pop.outcome, DimerOutcome::PopOut);
        let e = flow_failure(&pop).unwrap();
        assert!(matches!(e, TrimerError::DimerDecays { state: DimerState::NeckClosed, ref detail, solution: None } if detail.contains("popped out")), "{e:?}");
        assert_eq!((e.class().exit_code(), e.to_json()["error"]["kind"].as_str()), (3, Some("dimer_decays")));
        // the same state evolver's dimer gives the same flow outcomes
        assert_eq!(DimerState::of(snap.outcome, &[], None, 1), DimerState::ThroatFilled);
        assert_eq!(DimerState::of(pop.outcome, &[], None, 1), DimerState::NeckClosed);
        let creep = record(&scene, (0..50).map(|k| 0.65 + 1e-3 * k as f64).collect());
        assert_eq!(creep.outcome, DimerOutcome::Moving);
        assert!(matches!(flow_failure(&creep), Some(TrimerError::NotConverged { ref reason }) if reason.contains("did not settle")));
    }

    /// The seam crossing on the generated dimer start surface (no
    /// refinement): exactly one free vertex on both mirrors, between the
    /// line of centres 12 and bead 3, where the start's dimer_d puts it
    /// (0.1 below bead 3); a second one, or the one put on a sphere, is
    /// no seam crossing.
    #[test]
    fn seam_crossing_of_the_generated_dimer_surface() {
        let scene = dimer(0.13);
        let set = ThreeSettings { pre_refine: 0, ..ThreeSettings::for_scene(&scene) };
        let (_, mesh, stages) = generated(&scene, &set).unwrap();
        assert_eq!(stages.len(), set.stages + 1);
        let y = seam_y(&mesh).expect("one seam vertex");
        let y_neck = scene.beads[2].center.y - scene.beads[2].radius;
        assert!(y > 0.0 && (y_neck - y - set.start.dimer_d).abs() < 0.02, "seam y {y}, d {}", y_neck - y);
        let i = mesh.vertices.iter().position(|v| v.constraints.contains(&CON_PLANE_Z) && v.constraints.contains(&CON_PLANE_X) && v.pos.y == y).unwrap();
        let mut two = mesh.clone();
        two.vertices.push(mesh.vertices[i].clone());
        assert_eq!(seam_y(&two), None);
        let mut on_sphere = mesh.clone();
        on_sphere.vertices[i].constraints.push(con_sphere(2));
        assert_eq!(seam_y(&on_sphere), None);
    }

    /// The rust dimer start's first continuation stage (theta0 20 deg at
    /// the start volume, 1536 facets in the quarter, 9 grooming blocks, a
    /// few seconds) against evolver's recorded stage 1 of the same job
    /// (tests/data/three/dimer_solve_V0.13: E -1.1238753, V 0.0874345, P
    /// -5.1230637): the volume on target (evolver's stage check, 1e-4), no
    /// free vertex inside a bead, still a dimer with an open neck, and E at
    /// most evolver's + 0.015 (neither stage is converged; measured with
    /// steepest descent: E -1.1354, seam y 0.632 -> 0.590, clearance 0:
    /// free vertices resting on the guards; with the CG E -1.2068).
    #[test]
    fn dimer_start_first_stage_matches_evolvers_stage_1() {
        let scene = dimer(0.13);
        let set = ThreeSettings::for_scene(&scene);
        let (model, mut mesh, stages) = generated(&scene, &set).unwrap();
        assert_eq!(mesh.facets.len(), 1536);
        let y0 = seam_y(&mesh).unwrap();
        run_stage(&scene, &model, &mut mesh, &stages[0], 0, &set).unwrap();
        let mm = job_model_at(&scene, &model, stages[0].theta0_deg, stages[0].control * 4.0).unwrap();
        let ev = crate::minimizer::evaluate(&mesh, &mm).unwrap();
        let (e, v) = (4.0 * ev.energy, 4.0 * ev.volume);
        let y = seam_y(&mesh).expect("the seam vertex");
        let y_neck = scene.beads[2].center.y - scene.beads[2].radius;
        eprintln!("stage 1: E {e:.7} (evolver -1.1238753) V {v:.7} (0.0874345) seam y {y0:.4} -> {y:.4} clearance {:.2e}", super::super::trimer::min_clearance(&mesh, &model));
        assert!((v - 0.087_434_515_639_133_96).abs() < 1e-4 * v, "V {v}");
        assert!(super::super::trimer::min_clearance(&mesh, &model) > -1e-3);
        assert!(y > 0.0 && y_neck - y > DIMER_NECK_CLOSED, "seam y {y}");
        // at least as relaxed as evolver's 9 blocks (measured without the
        // guards in the descent: E -1.036, a free vertex 2e-2 inside bead 2)
        let e_ev = -1.123_875_320_629_695_6;
        assert!(e <= e_ev + 0.015 && e > e_ev - 0.1, "E {e} against evolver's {e_ev}");
    }
}
