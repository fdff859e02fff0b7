//! The two-bead bridge solved by the built-in minimizer alone (no evolver):
//! the same start surface the evolver datafile uses (the exact axisymmetric
//! bridge, [`crate::evolver::bridge::datafile::start_meridian`], 1/8 model), relaxed by
//! [`super::minimize`], refined by [`refine`] (evolver's `r`: every triangle
//! into four, edge midpoints inheriting and projected onto the edge's
//! constraints), level after level; F12 per level by virtual work
//! ([`crate::forces::virtual_work_forces`]) and the estimate over the levels
//! by the refinement executor ([`crate::refine::run`], the evolver bridge's
//! second-order priors).
//!
//! No grooming (equiangulation, vertex averaging): the uniform toroid
//! triangulation and its refinements stay well shaped for the bridges tested.

use std::time::Instant;

use nalgebra::{Point3, Vector3};

use super::{relax, Minimized, Model, Settings, Termination};
use crate::evolver::bridge::datafile::{meridian_patch, start_meridian, BridgeModel, PatchSpec, Placement, Resolution, C_BEAD2, C_PLANE_X};
use crate::evolver::surface::SurfaceBuilder;
use crate::evolver::bridge::Estimate;
use crate::refine::{ForceScale, LevelSolver, Plan, Samples};
use crate::axisym::Branch;
use crate::error::{Result, TrimerError};
use crate::forces::{decompose, virtual_work_forces, Mirror};
use crate::mesh::{Body, Edge, Facet, Mesh, OrientedEdge, Vertex};
use crate::scene::{Control, Morphology, Scene};
use crate::solution::{EngineKind, Provenance, Solution, Termination as SolutionTermination};
use crate::solution::details::{Details, MeshModel, RustBridgeDetails, RustLevelRow, StabilityDetails};

/// A start surface as a [`Mesh`] with one body made of all its facets
/// (oriented out of the liquid) and the given target volume.
pub(crate) fn mesh_from_builder(sb: &SurfaceBuilder, target_volume: Option<f64>) -> Result<Mesh> {
    let el = sb.elements()?;
    let vertices = el
        .vertices
        .iter()
        .enumerate()
        .map(|(i, (p, c))| Vertex { id: i + 1, pos: *p, constraints: c.clone(), fixed: false })
        .collect();
    let edges = el.edges.iter().enumerate().map(|(i, (a, b, c))| Edge { id: i + 1, v: [*a, *b], constraints: c.clone(), fixed: false }).collect();
    let facets: Vec<Facet> = el
        .facets
        .iter()
        .enumerate()
        .map(|(i, f)| Facet {
            id: i + 1,
            edges: f.iter().map(|&s| OrientedEdge { edge: s.unsigned_abs() as usize - 1, reversed: s < 0 }).collect(),
            constraints: Vec::new(),
        })
        .collect();
    let body = Body { id: 1, facets: (0..facets.len()).map(|f| (f, false)).collect(), target_volume, volume: None, pressure: None };
    Ok(Mesh { vertices, edges, facets, bodies: vec![body] })
}

/// One refinement (evolver's `r` on a triangulated surface): each edge is
/// split at its midpoint (the two halves keep its direction and constraints;
/// the midpoint carries them too and is projected by the next
/// [`super::minimize`]), each triangle becomes four with its orientation, and
/// body memberships carry over. Fixed edges give fixed midpoints.
pub fn refine(mesh: &Mesh) -> Mesh {
    let mut vertices = mesh.vertices.clone();
    let mut edges = Vec::with_capacity(2 * mesh.edges.len() + 3 * mesh.facets.len());
    // For every old edge: midpoint vertex, first half (tail->mid), second half (mid->head).
    let mut split = Vec::with_capacity(mesh.edges.len());
    let next_vid = |v: &Vec<Vertex>| v.iter().map(|x| x.id).max().unwrap_or(0) + 1;
    for (vid, e) in (next_vid(&vertices)..).zip(&mesh.edges) {
        let [t, h] = e.v;
        let pos = Point3::from((mesh.vertices[t].pos.coords + mesh.vertices[h].pos.coords) * 0.5);
        vertices.push(Vertex { id: vid, pos, constraints: e.constraints.clone(), fixed: e.fixed });
        let m = vertices.len() - 1;
        edges.push(Edge { id: edges.len() + 1, v: [t, m], constraints: e.constraints.clone(), fixed: e.fixed });
        edges.push(Edge { id: edges.len() + 1, v: [m, h], constraints: e.constraints.clone(), fixed: e.fixed });
        split.push((m, edges.len() - 2, edges.len() - 1));
    }
    let fwd = |edge: usize| OrientedEdge { edge, reversed: false };
    let rev = |edge: usize| OrientedEdge { edge, reversed: true };
    let mut facets = Vec::with_capacity(4 * mesh.facets.len());
    let mut children = Vec::with_capacity(mesh.facets.len());
    for f in &mesh.facets {
        // Per side k (v_k -> v_k+1): midpoint, half from v_k, half to v_k+1.
        let sides: Vec<(usize, OrientedEdge, OrientedEdge)> = f
            .edges
            .iter()
            .map(|oe| {
                let (m, first, second) = split[oe.edge];
                if oe.reversed { (m, rev(second), rev(first)) } else { (m, fwd(first), fwd(second)) }
            })
            .collect();
        let (m0, m1, m2) = (sides[0].0, sides[1].0, sides[2].0);
        let mut inner = |a: usize, b: usize| {
            edges.push(Edge { id: edges.len() + 1, v: [a, b], constraints: f.constraints.clone(), fixed: false });
            edges.len() - 1
        };
        let (i01, i12, i20) = (inner(m0, m1), inner(m1, m2), inner(m2, m0));
        let tris = [
            [sides[0].1, rev(i20), sides[2].2],
            [sides[0].2, sides[1].1, rev(i01)],
            [rev(i12), sides[1].2, sides[2].1],
            [fwd(i01), fwd(i12), fwd(i20)],
        ];
        let first = facets.len();
        for t in tris {
            facets.push(Facet { id: facets.len() + 1, edges: t.to_vec(), constraints: f.constraints.clone() });
        }
        children.push(first);
    }
    let bodies = mesh
        .bodies
        .iter()
        .map(|b| {
            let facets = b.facets.iter().flat_map(|&(f, r)| (0..4).map(|k| (children[f] + k, r)).collect::<Vec<_>>()).collect();
            Body { facets, ..b.clone() }
        })
        .collect();
    Mesh { vertices, edges, facets, bodies }
}

/// The 1/8-model start surface of a two-bead bridge at the scene's contact
/// angle: the exact axisymmetric bridge of the control
/// ([`start_meridian`]), triangulated as the evolver datafile's (`n_phi`
/// azimuthal intervals per quarter). A pressure at which the exact bridge
/// is not stable against a reservoir (dP/dV <= 0) is refused.
pub fn start_mesh(scene: &Scene, res: Resolution) -> Result<Mesh> {
    start_mesh_on(scene, res, Branch::Stable)
}

/// [`start_mesh`] from the exact bridge on `branch` (the unstable one:
/// the small-neck profile, the start of the saddle-mode solve; no
/// fixed-pressure refusal, since that solve does not descend).
pub fn start_mesh_on(scene: &Scene, res: Resolution, branch: Branch) -> Result<Mesh> {
    if scene.beads.len() != 2 {
        return Err(TrimerError::invalid("beads", scene.beads.len(), "two beads for a bridge"));
    }
    let (exact, meridian) = start_meridian(scene.gap(0, 1), scene.theta0(), scene.control, branch, res.n_phi)?;
    if let Control::Pressure(p) = scene.control
        && branch == Branch::Stable
    {
        holds_pressure(&exact, p, scene.theta0_deg)?;
    }
    let spec = PatchSpec::for_model(BridgeModel::Eighth, res.n_phi, meridian.n_t());
    let mut sb = SurfaceBuilder::default();
    meridian_patch(&mut sb, &meridian, scene.beads[1].center.x, &spec, &Placement::identity());
    let target = match scene.control {
        Control::Volume(v) => Some(v / BridgeModel::Eighth.images()),
        Control::Pressure(_) => None,
    };
    mesh_from_builder(&sb, target)
}

/// Refuses a pressure at which the exact stable bridge `exact` (at
/// `theta0_deg`) is not stable against a reservoir (dP/dV <= 0): the
/// minimizer holds the pressure, so such a state drifts away (the
/// calibration matrix saw F12 off by 93-100% at theta0 = 45-60 deg). The
/// message offers `state_volume` (the whole scene's exact volume at P) for
/// `--volume`. Applies to the two-bead bridge and to each of three bridges.
pub(crate) fn stable_at_fixed_pressure(exact: &crate::axisym::AxisymBridge, p: f64, theta0_deg: f64, state_volume: f64) -> Result<()> {
    if exact.dpressure_dvolume() <= 0.0 {
        return Err(TrimerError::NoSolution(format!(
            "the bridge at P = {p} (gap {}, theta0 {theta0_deg} deg) is not stable at fixed pressure (dP/dV = {:.4} <= 0 along the exact family): the rust minimizer holds the pressure and cannot converge to it; the state's volume is V = {state_volume:.6} (solve with --volume for that state, or --engine evolver, which solves it at its volume)",
            as_given(exact.gap),
            exact.dpressure_dvolume(),
        )));
    }
    Ok(())
}

/// A gap as the user gave it: three-bead gaps come back from the bead
/// positions with round-off (0.1499999999999999).
fn as_given(gap: f64) -> f64 {
    (gap * 1e9).round() / 1e9
}

/// [`stable_at_fixed_pressure`], and for the two-bead bridge also refused
/// too close to the pressure fold ([`MIN_PRESSURE_STIFFNESS`]). Three
/// bridges do not take this second refusal: on their calibration scenes a
/// bridge at stiffness 0.19 converged within its claim.
fn holds_pressure(exact: &crate::axisym::AxisymBridge, p: f64, theta0_deg: f64) -> Result<()> {
    stable_at_fixed_pressure(exact, p, theta0_deg, exact.volume)?;
    let stiffness = exact.volume / p.abs() * exact.dpressure_dvolume();
    if stiffness < MIN_PRESSURE_STIFFNESS {
        return Err(TrimerError::Unsupported {
            engine: "rust".into(),
            what: format!("pressure control this close to the pressure fold (P = {p}, gap {}, theta0 {theta0_deg} deg)", as_given(exact.gap)),
            reason: format!(
                "the exact bridge's relative stiffness (V/|P|) dP/dV = {stiffness:.3} is below {MIN_PRESSURE_STIFFNESS}: near the fold the state at fixed P moves with the mesh's own fold, so the levels converge to another bridge (the calibration matrix saw F12 1.6-8% off with claims 2-10x short); its volume is V = {:.6}: solve with --volume for that state, or --engine axisym",
                exact.volume
            ),
        });
    }
    Ok(())
}

/// The least relative stiffness (V/|P|) dP/dV of the exact bridge at which
/// the rust minimizer holds a pressure (below it, the pressure fold is near:
/// [`start_mesh_on`] refuses). On the calibration matrix every pressure-
/// controlled scene below 0.2 ended 1.6-8% off its exact F12, outside its
/// claim, and every one above 0.44 within it.
pub const MIN_PRESSURE_STIFFNESS: f64 = 0.3;

/// How far (relative) a level's F12 may lie from its start bridge's (the
/// exact one the start surface is cut from) before the level is taken to
/// have left that bridge for another state. Level 0 is exempt (its 12
/// facets may be 120% off at theta0 80 deg, V 0.01); from level 1 on the
/// calibration matrix's converged levels stay within 10% of it (7% away from the pressure fold), while the states
/// the minimizer slid to (a drained bridge at theta0 45, s 0.3, P 1.18;
/// theta0 0, s 0.1, V 1e-3 at P > 0) were 72-103% off.
pub const MAX_START_DRIFT: f64 = 0.5;

/// One relaxed level of a Rust bridge solve (whole-surface values).
#[derive(Clone, Debug)]
pub struct RustLevel {
    pub level: u32,
    /// Facets of the modelled 1/8.
    pub facets: usize,
    pub energy: f64,
    pub volume: f64,
    pub pressure: f64,
    /// Virtual-work F12 (attractive positive).
    pub f12: f64,
    /// Total force on each bead.
    pub force_vectors: Vec<Vector3<f64>>,
    pub termination: Termination,
    pub iterations: usize,
    pub relative_residual: f64,
    /// Wall time of this level's minimization (s).
    pub wall_s: f64,
}

/// A Rust bridge solve: the levels and the F12 estimate over them.
#[derive(Clone, Debug)]
pub struct RustBridge {
    pub levels: Vec<RustLevel>,
    /// [`crate::refine::estimate`] over the levels' F12 (absolute error).
    pub f12: Estimate,
    /// The same over the levels' pressure.
    pub pressure: Estimate,
    /// The finest level's relaxed mesh (1/8 model).
    pub mesh: Mesh,
    /// The Rust Hessian's verdict on the finest level with at most
    /// [`super::stability::MAX_FACETS`] facets (1/8 model: symmetric modes only).
    pub stability: StabilityDetails,
}

/// Whole-surface F12 and bead forces of a relaxed 1/8-model mesh by virtual work.
pub fn virtual_work_f12(mesh: &Mesh, scene: &Scene, pressure: f64) -> Result<(f64, Vec<Vector3<f64>>)> {
    let mirrors = [Mirror::x0(), Mirror::y0(), Mirror::z0()];
    let f = virtual_work_forces(mesh, &[(C_BEAD2, 1)], &scene.beads, pressure, &mirrors)?;
    Ok((decompose(&scene.beads, &f)?.f12, f))
}

/// Relaxes `mesh` and reports it as level `level`.
pub fn relax_level(mesh: &Mesh, scene: &Scene, model: &Model, settings: &Settings, level: u32) -> Result<(RustLevel, Minimized)> {
    let t = Instant::now();
    let out = relax(mesh, model, settings)?;
    let wall_s = t.elapsed().as_secs_f64();
    let (f12, force_vectors) = virtual_work_f12(&out.mesh, scene, out.pressure)?;
    let k = BridgeModel::Eighth.images();
    let lv = RustLevel {
        level,
        facets: out.mesh.facets.len(),
        energy: k * out.energy,
        volume: k * out.volume,
        pressure: out.pressure,
        f12,
        force_vectors,
        termination: out.termination.clone(),
        iterations: out.iterations,
        relative_residual: out.relative_residual,
        wall_s,
    };
    Ok((lv, out))
}

/// How the rust bridge's samples converge: second order, with the ratio
/// spread calibrated on its matrix ([`crate::refine::RatioSpread::RUST_BRIDGE`]).
pub(crate) const PRIORS: crate::refine::Priors = {
    let c = crate::refine::Convergence::SECOND_ORDER.with_spread(crate::refine::RatioSpread::RUST_BRIDGE);
    crate::refine::Priors { forces: c, pressure: c, ..crate::refine::Priors::SECOND_ORDER }
};

/// Solves a two-bead bridge (1/8 model) without evolver: levels 0, 1, ...
/// from the toroid start, until the F12 estimate's relative error is at most
/// `tol` (after at least three levels, so that it is extrapolated) or level
/// `max_level` is done. A level that does not converge
/// ([`Termination::converged`]) ends the solve with `NotConverged`.
pub fn solve(scene: &Scene, max_level: u32, tol: f64, settings: &Settings) -> Result<RustBridge> {
    Ok(solve_terminated(scene, Branch::Stable, max_level, tol, settings)?.0)
}

/// The unstable bridge (a saddle of the energy: index 1 at fixed volume),
/// as [`solve`] but started from the exact unstable profile
/// ([`start_mesh_on`]) and relaxed at every level by saddle-mode Newton
/// ([`super::Method::Saddle`], whatever `settings.method` says): Newton on
/// the KKT system converges to the stationary point it starts next to, where
/// CG (or a descent safeguard) would slide off to the stable bridge or to
/// rupture. The result is checked: its Hessian ([`super::stability`], on the
/// finest level small enough to probe) must have a negative eigenvalue in
/// the control's ensemble, else `NotConverged` (it is not the unstable state).
pub fn solve_unstable(scene: &Scene, max_level: u32, tol: f64, settings: &Settings) -> Result<RustBridge> {
    Ok(solve_terminated(scene, Branch::Unstable, max_level, tol, settings)?.0)
}

/// [`solve`] (or [`solve_unstable`]) and the executor's termination.
fn solve_terminated(scene: &Scene, branch: Branch, max_level: u32, tol: f64, settings: &Settings) -> Result<(RustBridge, SolutionTermination)> {
    let model = Model::bridge(scene, BridgeModel::Eighth)?;
    let mesh = match branch {
        Branch::Stable => start_mesh_on(scene, Resolution::default(), branch)?,
        // at n_phi = 3 the level-0 saddle can be discretely stable (index 0,
        // theta0 5, s 0.38, V 0.05); at 6 it has index 1 at every level tested
        Branch::Unstable => start_mesh_on(scene, Resolution { n_phi: UNSTABLE_N_PHI }, branch)?,
    };
    let saddle = Settings { method: super::Method::Saddle, ..settings.clone() };
    let settings = if branch == Branch::Unstable { &saddle } else { settings };
    let start_f12 = crate::axisym::solve_bridge(scene.gap(0, 1), scene.theta0(), scene.control, branch)?.force;
    let mut steps = RustSteps { scene, model, settings, mesh, levels: Vec::new(), probe: None, branch, start_f12 };
    let plan = Plan { max_level, tol, scale: ForceScale::EachForce, min_levels: 3 };
    let out = crate::refine::run(&mut steps, &plan)?;
    let stability = match &steps.probe {
        Some((level, mesh)) => super::stability::details(mesh, &steps.model, *level, true),
        None => StabilityDetails::default(),
    };
    if branch == Branch::Unstable {
        let asked = crate::evolver::bridge::unstable::asked(scene);
        match &stability.verdict {
            Some(v) if v.hessian_index >= 1 => {}
            Some(v) => {
                return Err(TrimerError::NotConverged {
                    reason: format!(
                        "{asked}: the rust minimizer converged to a state with no unstable mode (Hessian index 0, lowest eigenvalue {:.4e} at level {}): not the unstable bridge",
                        v.lowest_eigenvalue,
                        stability.stability_level.unwrap_or(0)
                    ),
                });
            }
            None => {
                return Err(TrimerError::NotConverged {
                    reason: format!(
                        "{asked}: the stability probe that checks the result is the unstable bridge gave no verdict ({})",
                        stability.stability_error.as_deref().unwrap_or("no level small enough to probe")
                    ),
                });
            }
        }
    }
    let pressure = out.estimates.pressure.expect("sampled");
    Ok((RustBridge { f12: out.estimates.f12, pressure, levels: steps.levels, mesh: steps.mesh, stability }, out.termination))
}

/// The Rust bridge as a [`LevelSolver`]: level 0 relaxes the toroid start,
/// each next level the refined last mesh.
struct RustSteps<'a> {
    scene: &'a Scene,
    model: Model,
    settings: &'a Settings,
    /// The last relaxed mesh (before the first level: the start mesh).
    mesh: Mesh,
    levels: Vec<RustLevel>,
    /// The finest level small enough for the stability probe, and its mesh.
    probe: Option<(u32, Mesh)>,
    branch: Branch,
    /// F12 of the exact bridge the start surface is cut from.
    start_f12: f64,
}

/// Azimuthal intervals per quarter of the unstable bridge's level 0.
const UNSTABLE_N_PHI: usize = 6;

/// The unstable start's pre-relaxation: the exact unstable profile with its
/// neck row (the vertices on the mid-plane x = 0) held fixed, relaxed by the
/// default minimizer. Holding the neck removes the unstable mode, so the
/// descent stays by the saddle, and it moves the other vertices to their
/// discrete places along the surface (the exact profile's arc-length
/// sampling is not the discrete optimum; from it even normal-only Newton
/// finds no step). The result, unconverged or not, is only a start.
fn pin_neck_and_relax(mesh: &Mesh, model: &Model) -> Mesh {
    let mut pinned = mesh.clone();
    for v in pinned.vertices.iter_mut() {
        if v.constraints.contains(&C_PLANE_X) {
            v.fixed = true;
        }
    }
    match relax(&pinned, model, &Settings::default()) {
        Ok(out) => {
            let mut m = out.mesh;
            for (v, orig) in m.vertices.iter_mut().zip(&mesh.vertices) {
                v.fixed = orig.fixed;
            }
            m
        }
        Err(_) => mesh.clone(),
    }
}

impl RustSteps<'_> {
    fn relax(&mut self, mesh: &Mesh, level: u32) -> Result<()> {
        let (lv, out) = relax_level(mesh, self.scene, &self.model, self.settings, level)?;
        if !lv.termination.converged() {
            if self.branch == Branch::Unstable {
                return Err(TrimerError::NotConverged {
                    reason: format!(
                        "{}: saddle-mode Newton did not converge to the unstable bridge at level {level} ({} facets): {:?}{}",
                        crate::evolver::bridge::unstable::asked(self.scene),
                        lv.facets,
                        lv.termination,
                        crate::axisym::solve_bridge(self.scene.gap(0, 1), self.scene.theta0(), self.scene.control, Branch::Unstable)
                            .map(|b| format!("; {}", crate::evolver::bridge::unstable::neck_note(b.neck_radius)))
                            .unwrap_or_default()
                    ),
                });
            }
            return Err(TrimerError::NotConverged { reason: format!("rust minimizer, level {level}: {:?}", lv.termination) });
        }
        if level >= 1 && (lv.f12 - self.start_f12).abs() > MAX_START_DRIFT * self.start_f12.abs() {
            return Err(TrimerError::NotConverged {
                reason: format!(
                    "rust minimizer, level {level}: F12 {:.6} is {:.0}% from the start bridge's {:.6} (more than {:.0}%): the minimizer left the bridge it started on for another state",
                    lv.f12,
                    100.0 * ((lv.f12 - self.start_f12) / self.start_f12).abs(),
                    self.start_f12,
                    100.0 * MAX_START_DRIFT
                ),
            });
        }
        if lv.facets <= super::stability::MAX_FACETS {
            self.probe = Some((level, out.mesh.clone()));
        }
        self.mesh = out.mesh;
        self.levels.push(lv);
        Ok(())
    }
}

impl LevelSolver for RustSteps<'_> {
    type Level = RustLevel;

    fn start(&mut self, _max_level: u32) -> Result<()> {
        let start = match self.branch {
            Branch::Stable => self.mesh.clone(),
            Branch::Unstable => pin_neck_and_relax(&self.mesh, &self.model),
        };
        self.relax(&start, 0)
    }

    fn refine(&mut self, _last: bool) -> Result<bool> {
        let level = self.levels.len() as u32;
        let mesh = refine(&self.mesh);
        self.relax(&mesh, level)?;
        Ok(true)
    }

    fn levels(&self) -> &[RustLevel] {
        &self.levels
    }

    fn level(&self, l: &RustLevel) -> u32 {
        l.level
    }

    fn samples(&self, l: &RustLevel) -> Samples {
        Samples { f12: l.f12, pressure: Some(l.pressure), ..Samples::default() }
    }

    /// Every level is converged (one that is not ends the solve with an error).
    fn issues(&self, _l: &RustLevel) -> Vec<String> {
        Vec::new()
    }

    fn priors(&self) -> crate::refine::Priors {
        PRIORS
    }
}

/// The stable bridge as the user gets it (`solve --engine rust`; also what
/// `trimer bench calibrate` measures): Newton first; where it finds no step
/// on a level (coarse meshes at theta0 = 70-89 deg: the full-DOF step runs
/// along soft tangential modes) the whole solve is redone by normal-mode
/// Newton (Method::Saddle), kept only when its Hessian index is 0 (the
/// stable bridge), and else by CG alone (tests/start_surfaces.rs: at s 0.2,
/// V 0.1 the normal-mode solve takes 0.1-0.2 s where CG took 11 s at 70 deg
/// and hit its cap at 89). The unstable branch has no such fallback: CG
/// descends off the saddle.
pub(crate) fn solve_with_fallbacks(scene: &Scene, max_level: u32, tol: f64) -> Result<(RustBridge, SolutionTermination)> {
    match solve_terminated(scene, Branch::Stable, max_level, tol, &Settings::default()) {
        Err(TrimerError::NotConverged { .. }) => match solve_terminated(scene, Branch::Stable, max_level, tol, &Settings { method: super::Method::Saddle, ..Settings::default() }) {
            Ok(r) if r.0.stability.verdict.as_ref().is_some_and(|v| v.hessian_index == 0 && v.stable) => Ok(r),
            _ => solve_terminated(scene, Branch::Stable, max_level, tol, &Settings { method: super::Method::ConjugateGradient, ..Settings::default() }),
        },
        other => other,
    }
}

/// [`solve`] as a [`Solution`] (engine `rust`): F12 is the estimate over the
/// levels, volume, pressure and energy the finest level's; `converged` means
/// every level's minimization converged; `termination` says whether the
/// estimate reached `tol`. Details: `model`, `levels` (per level: `level`,
/// `facets`, `F12`, `pressure`, `energy`, `volume`, `converged`,
/// `termination`, `iterations`, `relative_residual`, `wall_s`), `F12_method`,
/// `F12_last_level`, `pressure_last_level`.
pub fn solve_scene(scene: &Scene, tol: f64, max_level: u32, branch: Branch) -> Result<Solution> {
    if scene.beads.len() != 2 {
        return Err(TrimerError::invalid("engine", "rust", "the rust minimizer solves two-bead bridges only"));
    }
    let t = Instant::now();
    let (b, termination) = match branch {
        Branch::Stable => solve_with_fallbacks(scene, max_level, tol)?,
        Branch::Unstable => solve_terminated(scene, branch, max_level, tol, &Settings::default())?,
    };
    let last = b.levels.last().expect("at least level 0");
    let rel_err = b.f12.error / b.f12.value.abs();
    let details = RustBridgeDetails {
        model: MeshModel::Eighth,
        branch,
        levels: b
            .levels
            .iter()
            .map(|l| RustLevelRow {
                level: l.level,
                facets: l.facets,
                f12: l.f12,
                pressure: l.pressure,
                energy: l.energy,
                volume: l.volume,
                converged: l.termination.converged(),
                termination: format!("{:?}", l.termination),
                iterations: l.iterations,
                relative_residual: l.relative_residual,
                wall_s: l.wall_s,
            })
            .collect(),
        f12_method: b.f12.method.into(),
        f12_last_level: last.f12,
        pressure_last_level: last.pressure,
        stability: b.stability.clone(),
    };
    let sol = Solution {
        engine: EngineKind::Rust,
        morphology: Morphology::Bridge,
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: vec![scene.gap(0, 1)],
        volume: last.volume,
        pressure: last.pressure,
        energy: last.energy,
        f12: b.f12.value,
        f13: None,
        f23: None,
        force_vectors: last.force_vectors.iter().map(|f| [f.x, f.y, f.z]).collect(),
        error_estimate: rel_err,
        errors: crate::solution::ErrorBars {
            f12: Some(rel_err),
            // the finest level's pressure is reported
            pressure: matches!(scene.control, Control::Volume(_)).then(|| crate::refine::error_bars(&[b.f12], ForceScale::EachForce, Some((b.pressure, last.pressure))).pressure).flatten(),
            ..Default::default()
        },
        converged: true,
        termination,
        refinements: Some(last.level),
        facets: Some(last.facets),
        wall_s: t.elapsed().as_secs_f64(),
        evolver_version: None,
        provenance: Provenance { trimer_version: Solution::crate_version(), tol: Some(tol), ..Provenance::default() },
        details: Details::RustBridge(details),
        output: crate::solution::Output::with_surface(Some(crate::export::LiquidSurface::Modelled { mesh: b.mesh, mirrors: crate::evolver::bridge::model_mirrors(BridgeModel::Eighth) })),
    };
    Ok(sol)
}
