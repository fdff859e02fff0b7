//! The trimer (and, through [`solve_from_start`], the dimer of
//! [`super::dimer`]) relaxed and refined by the built-in minimizer: the
//! independent check "relax evolver's answer and see whether it moves", then
//! the levels above it solved in Rust.
//!
//! Model ([`minimizer_model`]): the constraint numbers of
//! [`crate::evolver::trimer::datafile`]: 1 the mirror plane z = 0, 2 the
//! mirror plane x = 0 (quarter model, s13 = s23; the half model otherwise,
//! the whole surface with `--full`), `3 + i` the sphere of bead i with the
//! cap's pole of [`ThreeModel`] (the throat centre; the dimer's beads 1, 2
//! aim at bead 3). The evolver datafile's one-sided guards (6, 7, 8: free
//! surface outside bead i) are continuation aids the minimizer does not
//! model: [`without_guards`] removes them, as evolver's own energy route
//! does, and every level checks instead that no free vertex is inside a
//! bead (`min_clearance`).
//!
//! Start ([`Start`]): at fixed volume the Rust start of [`super::start`]
//! (no evolver; the half model for s13 != s23 from the quarter start
//! unfolded across x = 0, [`super::half`]); otherwise (`--full`) a parsed
//! evolver dump of level 0 (the evolver trimer's
//! first job: the 50 -> 5 degree continuation at the anchor, the Newton
//! steps in V and gaps to the scene with the squeeze, one converge cycle at
//! 1536 facets in the quarter). So `--engine rust` for three beads needs
//! evolver for its start surface; the details say `start: evolver level 0
//! dump`. Level 0 is that dump relaxed in Rust: all vertex degrees of
//! freedom (evolver's Newton moves vertices along their normals only), the
//! volume by its Lagrange multiplier. How far it moves (energy, pressure,
//! forces, the largest vertex displacement) is the check of evolver's level
//! 0, reported as `start_relaxation`. Each next level is the previous one
//! refined ([`super::bridge::refine`]: every triangle into four, midpoints
//! on their edge's constraints) and relaxed.
//!
//! Per level: F12, F13, F23 by virtual work
//! ([`crate::forces::virtual_work_forces`] over the model's mirrors,
//! decomposed by [`crate::forces::decompose`]) and from the contact lines,
//! d, h and the classification, all by
//! [`crate::evolver::trimer::analyse_mesh`], the evolver trimer's own level
//! analysis; P (the volume's multiplier, or the imposed pressure) and E.
//! Estimates over the levels by the refinement executor
//! ([`crate::refine::run`]) with priors of its own for the virtual work
//! ([`RUST_VIRTUAL_WORK`]: the ratio bracket [1.6, 6.5] measured on this
//! path, wider than evolver's [3, 6], assumed with two levels; a third
//! level measures the ratio on the scene), the contact-line forces with
//! [`crate::evolver::trimer::CONTACT_LINE`].
//!
//! Solver: every vertex moves along its normal only ([`relax_normal`]:
//! rounds of the minimizer on per-vertex normal lines, re-taken at the
//! moved surface), the equilibrium evolver's Newton with `hessian_normal`
//! converges to. [`relax`] is the one call into a minimizer:
//! [`super::relax`] with [`settings`], i.e. the exact-Hessian Newton
//! ([`super::newton`]) with one DOF per vertex, quadratically convergent
//! (anchor dump, first round: |r|/|g| 1.1e-2, 7.9e-4, 4.3e-6, 7e-10, 3e-14).
//! Full-DOF moves are not used: Newton on all vertex DOFs of the anchor
//! dump does not converge (measured: 60 steps, |r|/|g| 0.12 rising to
//! 0.6-0.9, the worst facet from area/longest^2 0.071 to 5.6e-4), and the
//! full-DOF CG slides vertices tangentially without end. Mesh upkeep: the
//! squeeze of evolver's scripts ([`super::squeeze`]: a free vertex closer
//! than [`SQUEEZE_TOL_L0`] / 4^level to a bead merges into the contact
//! line), between the rounds; equiangulation and vertex averaging
//! ([`super::upkeep`]) are available per round but off ([`GROOM_ROUNDS`]).
//! A level whose residual stays above [`RESIDUAL_BAR`] or whose free vertex
//! ends inside a bead says so in its issues and ends the refinement. The
//! finest level with at most [`super::stability::MAX_FACETS`] facets is
//! probed for stability ([`super::stability`], both ensembles), reported
//! as the evolver trimer's keys.
//!
//! Measured on the recorded anchor level-0 dump (tests/data/three/trimer_L1,
//! s12 = 0.1, V = 0.2, 1536 facets): level 0 relaxes in 9 Newton steps
//! (0.75 s; the CG took 405 iterations, 1.0-1.4 s) to E = -1.9837058
//! (evolver's dump: -1.9837019), F12 3.865438, F13 5.996391 (dump 3.866917,
//! 5.997470); level 1 (6144 facets, 5.2 s; CG 11.7 s) E = -1.9956566 (evolver -1.9956666), P = -5.80778
//! (evolver -5.81258); the two-level estimates F12 = 3.89917 +- 0.0037,
//! F13 = 6.02428 +- 0.0031 (evolver's recorded run: 3.90217, 6.02924,
//! error 6.5e-4 of F13 = 0.0039).

use std::time::Instant;

use nalgebra::Vector3;

use super::bridge::refine;
use super::squeeze::squeeze;
use super::upkeep::{average_vertices, equiangulate};
use super::{Constraint, Minimized, Model as MinModel, Settings, Termination};
use crate::error::{Result, TrimerError};
use crate::evolver::trimer::datafile::{con_guard, con_sphere, ThreeModel, CON_PLANE_X, CON_PLANE_Z};
use crate::evolver::trimer::{analyse_mesh, mesh_model, LevelAnalysis, CONTACT_LINE, VIRTUAL_WORK};
use crate::mesh::Mesh;
use crate::refine::{Convergence, Estimate, Estimates, ForceScale, LevelSolver, Plan, Priors, RatioBracket, Samples};
use crate::scene::{Control, Morphology, Scene};
use crate::solution::details::{Details, ForceRoute, RustThreeDetails, RustThreeLevelRow, StabilityDetails, StartRelaxation};
use crate::solution::{EngineKind, Provenance, Solution, Termination as SolutionTermination};

/// The minimizer's model of a three-bead mesh of `model` (see the module
/// doc): mirror planes, each cap's sphere with its pole, cos(theta0), and
/// the control of the modelled part (the scene's volume over the copies).
pub fn minimizer_model(scene: &Scene, model: &ThreeModel) -> Result<MinModel> {
    if scene.beads.len() != 3 {
        return Err(TrimerError::invalid("beads", scene.beads.len(), "three beads for the trimer model"));
    }
    let plane = |n: Vector3<f64>| Constraint::Plane { normal: n, offset: 0.0 };
    let mut constraints = vec![(CON_PLANE_Z, plane(Vector3::z())), (CON_PLANE_X, plane(Vector3::x()))];
    for cap in &model.caps {
        let b = &model.beads[cap.bead];
        constraints.push((cap.constraint, Constraint::Sphere { center: b.center, radius: b.radius, pole: cap.pole }));
    }
    let control = match scene.control {
        Control::Volume(v) => Control::Volume(v / model.kind.copies()),
        p => p,
    };
    Ok(MinModel { constraints, cos_theta: scene.theta0().cos(), control, guards: Vec::new() })
}

/// The mesh without the one-sided guard constraints (6, 7, 8) on its
/// vertices, edges and facets.
pub fn without_guards(mesh: &Mesh) -> Mesh {
    let guards: Vec<usize> = (0..3).map(con_guard).collect();
    let keep = |c: &mut Vec<usize>| c.retain(|k| !guards.contains(k));
    let mut m = mesh.clone();
    m.vertices.iter_mut().for_each(|v| keep(&mut v.constraints));
    m.edges.iter_mut().for_each(|e| keep(&mut e.constraints));
    m.facets.iter_mut().for_each(|f| keep(&mut f.constraints));
    m
}

/// The one call into a minimizer: relaxes `mesh` under `model` by
/// `settings.method` ([`settings`]: Newton).
pub(crate) fn relax(mesh: &Mesh, model: &MinModel, settings: &Settings) -> Result<Minimized> {
    super::relax(mesh, model, settings)
}

/// The finest level of `--engine rust` for the trimer and dimer unless
/// `--max-refinements` says otherwise (the evolver trimer's cap is 3):
/// level 1 takes 12-40 s of CG at 6144 facets in the quarter, level 2
/// (24 576) several times that, level 3 is beyond the CG.
pub const DEFAULT_MAX_LEVEL: u32 = 2;

/// Rounds of [`relax_normal`] preceded by grooming ([`super::upkeep`]:
/// equiangulation, vertex averaging, as evolver's `relax(2)` before its
/// Newton). None: measured on the anchor dump, two groomed rounds raise the
/// level-0 energy by 1.4e-4 (-1.983706 to -1.983570) and worsen the worst
/// facet (area/longest^2 0.071 to 0.051); evolver has groomed its dump
/// already. (Two-level F12, F13 with grooming: 3.90055, 6.02295; without:
/// 3.89917, 6.02428; both within evolver's bars.)
pub const GROOM_ROUNDS: usize = 0;

/// Rounds of normal relaxation per level at most ([`relax_normal`]).
pub const NORMAL_ROUNDS: usize = 40;

/// A round that moves no vertex farther than this (R) ends [`relax_normal`].
pub const NORMAL_MOVE_TOL: f64 = 1e-9;

/// First constraint number of the per-vertex normal lines.
const NORMAL_ID0: usize = 10_000;

/// The area-weighted vertex normals (out of the liquid, by the body's
/// facet orientation).
fn vertex_normals(mesh: &Mesh) -> Vec<Vector3<f64>> {
    let mut n = vec![Vector3::zeros(); mesh.vertices.len()];
    let mut sign = vec![1.0; mesh.facets.len()];
    for b in &mesh.bodies {
        for &(f, rev) in &b.facets {
            sign[f] = if rev { -1.0 } else { 1.0 };
        }
    }
    for (f, s) in sign.iter().enumerate() {
        let va = mesh.facet_vector_area(f) * *s;
        for i in mesh.facet_vertices(f) {
            n[i] += va;
        }
    }
    n.iter().map(|v| v.normalize()).collect()
}

/// `mesh` with every free vertex held on its normal line through its
/// current position: planes through it (constraint numbers from
/// [`NORMAL_ID0`]) that leave it, on top of its own constraints, the one
/// direction of the vertex normal projected onto their tangent space (a
/// contact-line vertex moves on its sphere across the line, a mirror vertex
/// in its plane). Vertices already on two constraints keep their curve.
fn on_normal_lines(mesh: &Mesh, model: &MinModel) -> Result<(Mesh, MinModel)> {
    let normals = vertex_normals(mesh);
    let mut m = mesh.clone();
    let mut mm = model.clone();
    let mut next = NORMAL_ID0;
    for (v, nv) in m.vertices.iter_mut().zip(&normals) {
        if v.fixed || v.constraints.len() >= 2 || !nv.iter().all(|x| x.is_finite()) {
            continue;
        }
        let own: Vec<Vector3<f64>> = v.constraints.iter().map(|&c| model.constraint(c).map(|k| k.level(&v.pos).1.normalize())).collect::<Result<_>>()?;
        let mut d = *nv;
        for g in &own {
            d -= g * g.dot(&d);
        }
        if d.norm() < 1e-8 {
            continue;
        }
        let d = d.normalize();
        let planes: Vec<Vector3<f64>> = match own.as_slice() {
            [] => {
                let a = if d.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
                let t1 = d.cross(&a).normalize();
                vec![t1, d.cross(&t1).normalize()]
            }
            [g] => vec![g.cross(&d).normalize()],
            _ => vec![],
        };
        for n in planes {
            mm.constraints.push((next, Constraint::Plane { normal: n, offset: n.dot(&v.pos.coords) }));
            v.constraints.push(next);
            next += 1;
        }
    }
    Ok((m, mm))
}

/// Relaxes `mesh` with every vertex moving along its normal only (as
/// evolver's Newton with `hessian_normal` does): rounds of [`relax`] on the
/// normal lines of [`on_normal_lines`], re-taken at the moved surface,
/// until a round moves no vertex farther than [`NORMAL_MOVE_TOL`] (at most
/// [`NORMAL_ROUNDS`]). Why normal motion only: the full-freedom descent
/// slides vertices tangentially without end (measured on the recorded
/// level-0 trimer dump: 100 000 CG iterations lowered E from -1.98598 to
/// -1.98928 and were still going, F13 drifting from 5.998 to 6.011, free
/// vertices closing in on bead 2 to 2.9e-4, with zero-area slivers
/// stalling the CG in between); normal motion has no such modes, and the
/// equilibrium it finds is the kind evolver's levels are. The returned
/// mesh has the scene's constraints only; its residual is the last
/// round's (normal components), its `residual_history` every round's
/// Newton history in turn (each starts at the re-taken normals). `groom`:
/// rounds preceded by [`equiangulate`] and [`average_vertices`].
pub fn relax_normal(mesh: &Mesh, model: &MinModel, settings: &Settings, squeeze_tol: f64, groom: usize) -> Result<(Minimized, usize)> {
    let mut cur = mesh.clone();
    let (mut iterations, mut evaluations, mut merges, mut newton_iterations) = (0, 0, 0, 0);
    let mut history = Vec::new();
    let mut last: Option<Minimized> = None;
    let spheres: Vec<(usize, nalgebra::Point3<f64>, f64)> = model
        .constraints
        .iter()
        .filter_map(|(id, c)| match *c {
            Constraint::Sphere { center, radius, .. } => Some((*id, center, radius)),
            Constraint::Plane { .. } => None,
        })
        .collect();
    let plane_normal = |c: usize| match model.constraint(c) {
        Ok(Constraint::Plane { normal, .. }) => Some(*normal),
        _ => None,
    };
    let is_sphere = |c: usize| matches!(model.constraint(c), Ok(Constraint::Sphere { .. }));
    for round in 0..NORMAL_ROUNDS {
        if round < groom {
            equiangulate(&mut cur);
            average_vertices(&mut cur, &plane_normal, &is_sphere);
        }
        let (held, hm) = on_normal_lines(&cur, model)?;
        let out = relax(&held, &hm, settings)?;
        iterations += out.iterations;
        evaluations += out.evaluations;
        newton_iterations += out.newton_iterations;
        history.extend_from_slice(&out.residual_history);
        let moved = cur.vertices.iter().zip(&out.mesh.vertices).map(|(a, b)| (a.pos - b.pos).norm()).fold(0.0, f64::max);
        let mut next = out.mesh.clone();
        for v in next.vertices.iter_mut() {
            v.constraints.retain(|&c| c < NORMAL_ID0);
        }
        let merged = squeeze(&mut next, &spheres, squeeze_tol);
        if merged > 0 {
            super::upkeep::remove_unused(&mut next);
        }
        merges += merged;
        let done = round + 1 >= groom && merged == 0 && (moved <= NORMAL_MOVE_TOL || !out.termination.converged());
        cur = next.clone();
        last = Some(Minimized { mesh: next, ..out });
        if done {
            break;
        }
    }
    let out = last.expect("at least one round");
    Ok((Minimized { iterations, evaluations, newton_iterations, residual_history: history, ..out }, merges))
}

/// Free vertices closer than this to a bead at level k, divided by 4^k,
/// are merged into the contact line ([`squeeze`]; evolver's squeeze
/// tolerance at level 0, [`crate::evolver::trimer::datafile`]'s 3e-4).
/// The scaling keeps legitimate first rows (measured: closest free vertex
/// 9.5e-4 at level 0 and 3.0e-4 at level 1 on the anchor trimer) clear of
/// it, while the dimer's level 1 drove one to -1.4e-5.
pub const SQUEEZE_TOL_L0: f64 = 3e-4;

/// Settings of the trimer levels: Newton from the first step (no CG
/// warm-up) to |r|/|g_E| <= 1e-10 of the normal components (measured on the
/// anchor dump: level 0 in 0.7 s, level 1 in 5.2 s, against 1.4 s and 11.7 s
/// for the CG to 1e-8, to the same E to 1e-9).
pub fn settings() -> Settings {
    Settings { gradient_tol: 1e-10, method: super::Method::Newton { cg_warmup: 0 }, ..Settings::default() }
}

/// A relaxed level whose normal residual |r|/|g_E| is above this is not
/// converged, whatever stopped the minimizer (an energy stall at 3.2e-3
/// was measured on the dimer's level 1 before the squeeze, where a free
/// vertex had reached bead 3).
pub const RESIDUAL_BAR: f64 = 1e-6;

/// Smallest distance of a free vertex (on no sphere constraint) from a
/// bead's surface; negative: inside.
pub fn min_clearance(mesh: &Mesh, model: &ThreeModel) -> f64 {
    let spheres: Vec<usize> = (0..3).map(con_sphere).collect();
    mesh.vertices
        .iter()
        .filter(|v| !v.constraints.iter().any(|c| spheres.contains(c)))
        .flat_map(|v| model.beads.iter().map(move |b| (v.pos - b.center).norm() - b.radius))
        .fold(f64::INFINITY, f64::min)
}

/// What the start level is and what it gave before the Rust relaxation.
#[derive(Clone, Debug)]
pub struct Start {
    /// The start mesh (guards removed) and its level number.
    pub mesh: Mesh,
    pub level: u32,
    /// Where it came from (`"evolver level 0 dump"`).
    pub source: String,
    /// Evolver's pressure of the dump (its forces are computed at it).
    pub pressure: f64,
    /// Wall time spent getting it (evolver's job), s.
    pub wall_s: f64,
}

/// One relaxed level (whole-surface values).
#[derive(Clone, Debug)]
pub struct ThreeLevel {
    pub level: u32,
    pub facets: usize,
    /// E = A - cos(theta0) A_wet.
    pub energy: f64,
    pub volume: f64,
    pub pressure: f64,
    /// Forces by both routes, d, h, classification, the relaxed mesh.
    pub analysis: LevelAnalysis,
    pub min_clearance: f64,
    /// Free vertices merged into a contact line at this level ([`squeeze`]).
    pub merges: usize,
    pub termination: Termination,
    pub iterations: usize,
    pub newton_iterations: usize,
    /// |r|/|g_E| before every Newton step of every round ([`relax_normal`]).
    pub residual_history: Vec<f64>,
    pub relative_residual: f64,
    pub wall_s: f64,
    /// CPU time of this process over the level, s (all its threads:
    /// [`process_cpu_s`]); wall and CPU both, because the machines are shared.
    pub cpu_s: f64,
    pub issues: Vec<String>,
}

/// CPU time this process (all its threads, not its children) has used, s.
pub(crate) fn process_cpu_s() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    if unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) } != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// What the relaxation of the start did to it (see [`StartRelaxation`]).
fn start_relaxation(before: &LevelAnalysis, before_energy: f64, before_pressure: f64, start: &Mesh, after: &ThreeLevel) -> StartRelaxation {
    // vertex by vertex (not comparable when the level merged vertices)
    let moved = if start.vertices.len() == after.analysis.mesh.vertices.len() {
        Some(start.vertices.iter().zip(&after.analysis.mesh.vertices).map(|(a, b)| (a.pos - b.pos).norm()).fold(0.0, f64::max))
    } else {
        None
    };
    let a = &after.analysis.vw_pairs;
    let b = &before.vw_pairs;
    StartRelaxation {
        energy_start: before_energy,
        energy_relaxed: after.energy,
        pressure_start: before_pressure,
        pressure_relaxed: after.pressure,
        f12_start: b.f12,
        f12_relaxed: a.f12,
        f13_start: b.f13.unwrap_or(f64::NAN),
        f13_relaxed: a.f13.unwrap_or(f64::NAN),
        f23_start: b.f23.unwrap_or(f64::NAN),
        f23_relaxed: a.f23.unwrap_or(f64::NAN),
        max_vertex_move: moved,
        iterations: after.iterations,
    }
}

/// Checks a morphology-specific level verdict: `Some(reason)` when the level
/// is not the morphology asked for.
pub type ShapeCheck = fn(&LevelAnalysis) -> Option<String>;

/// The trimer's shape check: the interface crosses the seam beyond the
/// line of centres of beads 1, 2 (liquid spans the gap and fills the throat).
pub fn trimer_shape(a: &LevelAnalysis) -> Option<String> {
    (a.morphology != Morphology::Trimer).then(|| format!("no longer a trimer (classified {}, d {:?})", a.morphology, a.d))
}

struct Steps<'a> {
    scene: &'a Scene,
    model: &'a ThreeModel,
    min_model: MinModel,
    settings: Settings,
    shape: ShapeCheck,
    /// The last relaxed mesh (before the first level: the start).
    mesh: Mesh,
    first_level: u32,
    levels: Vec<ThreeLevel>,
}

impl Steps<'_> {
    fn relax_level(&mut self, start: &Mesh, level: u32) -> Result<()> {
        let t = Instant::now();
        let cpu0 = process_cpu_s();
        let tol = SQUEEZE_TOL_L0 / 4f64.powi(level as i32);
        let (out, merges) = relax_normal(start, &self.min_model, &self.settings, tol, GROOM_ROUNDS)?;
        let wall_s = t.elapsed().as_secs_f64();
        let cpu_s = process_cpu_s() - cpu0;
        let k = self.model.kind.copies();
        let clearance = min_clearance(&out.mesh, self.model);
        let analysis = analyse_mesh(self.model, self.scene.theta0(), out.pressure, out.mesh.clone())?;
        let mut issues = Vec::new();
        if !out.termination.converged() {
            issues.push(format!("level {level}: the minimizer stopped with {:?} at |r|/|g| = {:.2e} after {} iterations", out.termination, out.relative_residual, out.iterations));
        }
        if out.relative_residual > RESIDUAL_BAR {
            issues.push(format!("level {level}: the normal residual |r|/|g| = {:.2e} is above {RESIDUAL_BAR:e} ({:?} after {} iterations)", out.relative_residual, out.termination, out.iterations));
        }
        if clearance < -1e-4 {
            issues.push(format!("level {level}: a free vertex is {:.2e} inside a bead", -clearance));
        }
        if let Some(why) = (self.shape)(&analysis) {
            issues.push(format!("level {level}: {why}"));
        }
        self.levels.push(ThreeLevel {
            level,
            facets: out.mesh.facets.len(),
            energy: k * out.energy,
            volume: k * out.volume,
            pressure: out.pressure,
            analysis,
            min_clearance: clearance,
            merges,
            termination: out.termination,
            iterations: out.iterations,
            newton_iterations: out.newton_iterations,
            residual_history: out.residual_history.clone(),
            relative_residual: out.relative_residual,
            wall_s,
            cpu_s,
            issues,
        });
        self.mesh = out.mesh;
        Ok(())
    }
}

impl LevelSolver for Steps<'_> {
    type Level = ThreeLevel;

    fn start(&mut self, _max_level: u32) -> Result<()> {
        let start = self.mesh.clone();
        self.relax_level(&start, self.first_level)
    }

    fn refine(&mut self, _last: bool) -> Result<bool> {
        let level = self.levels.last().map_or(self.first_level, |l| l.level + 1);
        let mesh = refine(&self.mesh);
        self.relax_level(&mesh, level)?;
        Ok(true)
    }

    fn levels(&self) -> &[ThreeLevel] {
        &self.levels
    }

    fn level(&self, l: &ThreeLevel) -> u32 {
        l.level
    }

    fn samples(&self, l: &ThreeLevel) -> Samples {
        let p = &l.analysis.vw_pairs;
        Samples { f12: p.f12, f13: Some(p.f13.unwrap_or(f64::NAN)), f23: Some(p.f23.unwrap_or(f64::NAN)), pressure: Some(l.pressure), energy: Some(l.energy), volume: Some(l.volume) }
    }

    fn issues(&self, l: &ThreeLevel) -> Vec<String> {
        l.issues.clone()
    }

    fn stop(&self) -> bool {
        self.levels.last().is_some_and(|l| !l.issues.is_empty())
    }

    fn priors(&self) -> Priors {
        Priors { forces: RUST_VIRTUAL_WORK, ..Priors::SECOND_ORDER }
    }
}

/// How the rust trimer's virtual-work forces converge on its own path
/// (Newton along the normals, Rust starts and refinement): measured level
/// ratios from 1.7 to 6.5 (anchor at fixed V: F12 6.5, F13 2.8; at fixed
/// P: F12 2.3-2.4, F13 1.8-2.0; s12 = 0.15 from the bead-step start: F12
/// 1.73), wider than the [3, 6] of evolver's path ([`VIRTUAL_WORK`]). With
/// two levels the value keeps evolver's nominal 4 and the claim assumes
/// [1.6, 6.5]: with [3, 6] the two-level F13 at fixed P fell short of its
/// third level and of evolver's value. A third level measures the ratio.
pub const RUST_VIRTUAL_WORK: Convergence = Convergence { assumed: Some(RatioBracket { lo: 1.6, hi: 6.5 }), ..VIRTUAL_WORK };

/// A solve from a start: the levels, the executor's estimates and
/// termination, the contact-line estimates and what the start's relaxation did.
#[derive(Clone, Debug)]
pub struct RustThree {
    pub model: ThreeModel,
    pub levels: Vec<ThreeLevel>,
    pub estimates: Estimates,
    /// Contact-line F12, F13, F23 over the same levels.
    pub contact: [Estimate; 3],
    pub termination: SolutionTermination,
    pub force_error: f64,
    pub start_relaxation: StartRelaxation,
    /// The Rust stability probe of the finest level with at most
    /// [`super::stability::MAX_FACETS`] facets and no issues (symmetric
    /// modes only in the quarter and half models).
    pub stability: StabilityDetails,
}

/// Relaxes `start` as its level and refines in Rust up to `max_level` or
/// until the largest force error over the largest force is at most `tol`
/// (at least two levels). `shape` is the morphology's level check.
pub fn solve_from_start(scene: &Scene, model: &ThreeModel, start: &Start, max_level: u32, tol: f64, shape: ShapeCheck) -> Result<RustThree> {
    solve_from_start_with(scene, model, start, max_level, tol, shape, settings())
}

/// [`solve_from_start`] with the levels' minimizer settings given (the
/// dimer keeps the CG: [`super::dimer::settings`]).
pub fn solve_from_start_with(scene: &Scene, model: &ThreeModel, start: &Start, max_level: u32, tol: f64, shape: ShapeCheck, settings: Settings) -> Result<RustThree> {
    let min_model = minimizer_model(scene, model)?;
    let before = analyse_mesh(model, scene.theta0(), start.pressure, start.mesh.clone())?;
    let before_energy = model.kind.copies() * super::evaluate(&start.mesh, &min_model)?.energy;
    let mut steps = Steps { scene, model, min_model, settings, shape, mesh: start.mesh.clone(), first_level: start.level, levels: Vec::new() };
    let plan = Plan { max_level: max_level.max(start.level), tol, scale: ForceScale::EachPair, min_levels: 2 };
    let out = crate::refine::run(&mut steps, &plan)?;
    let first = steps.levels.first().expect("the start level");
    let start_relaxation = start_relaxation(&before, before_energy, start.pressure, &start.mesh, first);
    let levels = crate::refine::trailing(&steps.levels, |l| l.issues.is_empty());
    let series = |f: &dyn Fn(&ThreeLevel) -> Option<f64>| crate::refine::estimate(&levels.iter().map(|l| f(l).unwrap_or(f64::NAN)).collect::<Vec<_>>(), CONTACT_LINE);
    let contact = [series(&|l| Some(l.analysis.pairs.f12)), series(&|l| l.analysis.pairs.f13), series(&|l| l.analysis.pairs.f23)];
    let symmetric_only = !matches!(model.kind, crate::evolver::trimer::datafile::ModelKind::Full);
    let stability = match steps.levels.iter().rev().find(|l| l.issues.is_empty() && l.facets <= super::stability::MAX_FACETS) {
        Some(l) => super::stability::details(&l.analysis.mesh, &steps.min_model, l.level, symmetric_only),
        None => StabilityDetails::default(),
    };
    Ok(RustThree { model: model.clone(), levels: steps.levels, estimates: out.estimates, contact, termination: out.termination, force_error: out.force_error, start_relaxation, stability })
}

/// A [`RustThree`] as a [`Solution`] (engine `rust`, the evolver trimer's
/// contract): F12, F13, F23 the virtual-work estimates, P and E the
/// estimates when the forces were extrapolated (else the finest level's),
/// `error_estimate` the largest pair force's relative error (each pair
/// floored at 1% of the largest: [`ForceScale::EachPair`]), `errors` each one's, the
/// morphology the finest level's classification. Details:
/// [`RustThreeDetails`].
pub(crate) fn solution(scene: &Scene, r: RustThree, start: &Start, tol: f64, wall_s: f64, evolver_version: Option<String>) -> Solution {
    let last = r.levels.last().expect("at least the start level");
    let est = &r.estimates;
    let (f12, f13, f23) = (est.f12, est.f13.expect("sampled"), est.f23.expect("sampled"));
    let extrapolated = f12.method.extrapolated();
    let pick = |e: Option<Estimate>| e.map_or(f64::NAN, |e| if extrapolated { e.value } else { e.last });
    let err = |e: Option<Estimate>| e.map_or(f64::INFINITY, |e| e.error);
    let volume = match scene.control {
        Control::Volume(v) => v,
        Control::Pressure(_) => pick(est.volume),
    };
    let a = &last.analysis;
    let net = |f: &[Vector3<f64>]| f.iter().sum::<Vector3<f64>>().norm();
    let details = RustThreeDetails {
        model: mesh_model(r.model.kind),
        start: start.source.clone(),
        from_dump: None,
        start_wall_s: start.wall_s,
        start_relaxation: r.start_relaxation,
        force_route: ForceRoute::VirtualWork,
        decomposition_residual: a.vw_pairs.residual,
        out_of_plane: a.vw_pairs.out_of_plane,
        net_force: net(&a.vw_forces),
        net_force_contact: net(&a.forces),
        d: a.d,
        h: a.h,
        f12_method: crate::evolver::bridge::rule_of(f12.method),
        f12_error: f12.error,
        f13_error: f13.error,
        f23_error: f23.error,
        f12_last_level: f12.last,
        f13_last_level: f13.last,
        f23_last_level: f23.last,
        f12_contact: r.contact[0].value,
        f13_contact: r.contact[1].value,
        f23_contact: r.contact[2].value,
        f12_contact_error: r.contact[0].error,
        f13_contact_error: r.contact[1].error,
        f23_contact_error: r.contact[2].error,
        pressure_error: if matches!(scene.control, Control::Pressure(_)) { 0.0 } else { err(est.pressure) },
        energy_error: err(est.energy),
        pressure_last_level: last.pressure,
        energy_last_level: last.energy,
        min_clearance: last.min_clearance,
        stability: r.stability.clone(),
        levels: r
            .levels
            .iter()
            .map(|l| RustThreeLevelRow {
                level: l.level,
                facets: l.facets,
                f12: l.analysis.vw_pairs.f12,
                f13: l.analysis.vw_pairs.f13,
                f23: l.analysis.vw_pairs.f23,
                f12_contact: l.analysis.pairs.f12,
                f13_contact: l.analysis.pairs.f13,
                f23_contact: l.analysis.pairs.f23,
                pressure: l.pressure,
                energy: l.energy,
                volume: l.volume,
                d: l.analysis.d,
                h: l.analysis.h,
                min_clearance: l.min_clearance,
                merges: l.merges,
                converged: l.issues.is_empty(),
                termination: format!("{:?}", l.termination),
                iterations: l.iterations,
                relative_residual: l.relative_residual,
                wall_s: l.wall_s,
                issues: l.issues.clone(),
            })
            .collect(),
    };
    Solution {
        engine: EngineKind::Rust,
        morphology: a.morphology,
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: scene.gaps3().map(|g| g.as_array().to_vec()).unwrap_or_default(),
        volume,
        pressure: match scene.control {
            Control::Pressure(p) => p,
            Control::Volume(_) => pick(est.pressure),
        },
        energy: pick(est.energy),
        f12: f12.value,
        f13: Some(f13.value),
        f23: Some(f23.value),
        force_vectors: a.vw_forces.iter().map(|f| [f.x, f.y, f.z]).collect(),
        error_estimate: r.force_error,
        // an imposed pressure has no error bar (as the evolver trimer's `errors`)
        errors: match scene.control {
            // V is the output: its claim for the value reported
            Control::Pressure(_) => crate::solution::ErrorBars { pressure: None, volume: est.volume.map(|e| crate::refine::relative_claim((e, volume))), ..r.estimates.error_bars(ForceScale::EachPair) },
            Control::Volume(_) => r.estimates.error_bars(ForceScale::EachPair),
        },
        converged: last.issues.is_empty(),
        termination: r.termination.clone(),
        refinements: Some(last.level),
        facets: Some(last.facets),
        wall_s,
        evolver_version,
        provenance: Provenance { trimer_version: Solution::crate_version(), tol: Some(tol), ..Provenance::default() },
        details: Details::RustThree(Box::new(details)),
        output: crate::solution::Output::with_surface(Some(a.surface())),
    }
}

/// The start of a rust trimer solve: evolver's first trimer job run to
/// level 0 only (no probe), its dump parsed and its guards removed.
pub fn evolver_start(scene: &Scene, opts: &crate::evolver::EvolverOptions, runner: &dyn crate::evolver::runner::EvolverRunner) -> Result<(ThreeModel, Start)> {
    use crate::evolver::trimer::{run_levels, ThreeSettings};
    let t = Instant::now();
    let set = ThreeSettings { levels: 0, eigen: false, ..ThreeSettings::for_scene(scene) };
    let run = run_levels(scene, opts, &set, runner)?;
    let l0 = run.levels.first().ok_or_else(|| TrimerError::NoSolution("the evolver start job gave no level 0".into()))?;
    let mesh = without_guards(&crate::evolver::dump::parse_dump(&l0.dump)?);
    Ok((run.model.clone(), Start { mesh, level: l0.level, source: "evolver level 0 dump".into(), pressure: l0.pressure, wall_s: t.elapsed().as_secs_f64() }))
}

/// `--engine rust --morphology trimer` where the Rust start applies
/// ([`super::start::applies`]): [`super::start::rust_start`], then
/// [`solve_from_start`]; no evolver process.
pub fn solve_scene_rust_start(scene: &Scene, opts: &crate::evolver::EvolverOptions) -> Result<Solution> {
    let t = Instant::now();
    let (model, start) = super::start::rust_start(scene)?;
    let r = solve_from_start(scene, &model, &start, opts.max_refinements, opts.tol, trimer_shape)?;
    Ok(solution(scene, r, &start, opts.tol, t.elapsed().as_secs_f64(), None))
}

/// `--engine rust --morphology trimer`: evolver's level 0 as the start
/// ([`evolver_start`]), then [`solve_from_start`] to `max_level` or `tol`.
pub fn solve_scene(scene: &Scene, opts: &crate::evolver::EvolverOptions, runner: &dyn crate::evolver::runner::EvolverRunner) -> Result<Solution> {
    if scene.beads.len() != 3 || scene.morphology != Morphology::Trimer {
        return Err(TrimerError::invalid("scene", scene.morphology, "three beads with morphology trimer"));
    }
    let t = Instant::now();
    let (model, start) = evolver_start(scene, opts, runner)?;
    let r = solve_from_start(scene, &model, &start, opts.max_refinements, opts.tol, trimer_shape)?;
    Ok(solution(scene, r, &start, opts.tol, t.elapsed().as_secs_f64(), runner.version()))
}
