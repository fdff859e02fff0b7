//! The built-in minimizer: the discrete energy of a [`Mesh`] in the team's
//! evolver formulation, its exact gradient, and a constrained conjugate-gradient
//! descent, so that a scene can be solved (and an evolver result checked)
//! without evolver, on the same mesh type evolver dumps are parsed into.
//!
//! This module owns:
//! - [`Model`]: what the mesh's constraint numbers mean (a bead's sphere with
//!   its pole, or a plane), cos(theta0) and the control (volume or pressure of
//!   the modelled part); [`Model::bridge`] for the two-bead bridge datafiles;
//! - [`evaluate`]: E = free-surface area - cos(theta0) * wetted area and the
//!   body volume with their gradients. The wetted area of a cap is the line
//!   integral of R (p x u) . dr / (R + p.u) (u = r - c, p the cap's pole) along
//!   every edge on the sphere constraint, in the edge's own direction, with the
//!   2-point Gauss rule evolver uses (`integral_order_1d` = 3); the volume is
//!   the symmetric content (1/3) sum of r . n dA over the body's facets plus the
//!   cap content integrand -(1/3) [(c x u)/(2R) + R^2 (p x u)/(R + p.u)], as in
//!   [`crate::evolver::surface::sphere_constraint`]. Both are the numbers evolver
//!   prints for the same mesh, to round-off;
//! - [`minimize`]: projected nonlinear conjugate gradients with an exact
//!   (derivative) line search, returning a [`Minimized`] with its
//!   [`Termination`];
//! - [`hessian`]: the exact sparse Hessians of E and V;
//! - [`newton`]: Newton's method on the constrained problem (tangent bases
//!   for the vertex constraints, the volume's multiplier as pressure, sparse
//!   factorisation by faer), quadratically convergent to |r|/|g| ~ 1e-12;
//! - [`relax`]: the solver the level solvers and callers use (default: 30
//!   CG iterations, then Newton; [`Method`]), also the entry point to relax a
//!   parsed evolver dump;
//! - [`stability`]: lowest eigenvalues and index of the constrained Hessian
//!   with the evolver probe's definitions;
//! - [`bridge`]: the two-bead bridge solved without evolver (start surface,
//!   refinement, levels, F12 estimate).
//! - [`trimer`], [`dimer`]: the three-bead levels along the normals
//!   ([`squeeze`], [`upkeep`]), from an evolver dump or the Rust start
//!   ([`start`]);
//! - [`bridges`]: three separate bridges (one body, one volume constraint
//!   whose multiplier is their common pressure), F12, F13, F23 estimates.
//!
//! Constraints, per vertex: fixed vertices never move; a vertex on sphere or
//! plane constraints is projected back onto the intersection of their level
//! sets after every move (Newton on the multipliers), and its gradient is
//! projected onto their tangent space. Volume control: the body volume is a
//! constraint with Lagrange multiplier P = <g_E, g_V> / <g_V, g_V> (projected
//! gradients), which is the pressure; every trial point is moved back to the
//! target volume along g_V. Pressure control: the objective is E - P V.
//!
//! Convergence criterion (documented in [`Settings`]): the residual
//! r = g_E - P g_V (projected) is small relative to g_E,
//! |r| <= gradient_tol * |g_E|, or the energy stopped decreasing
//! (round-off floor), or the iteration cap.

pub mod bridge;
pub mod bridges;
pub mod dimer;
pub mod from_dump;
pub mod half;
pub mod hessian;
pub mod newton;
pub mod squeeze;
pub mod start;
pub mod stability;
pub mod trimer;
pub mod upkeep;

use nalgebra::{Matrix3, Point3, Vector3};

use crate::evolver::bridge::datafile::{BridgeModel, C_BEAD1, C_BEAD2, C_PLANE_X, C_PLANE_Y, C_PLANE_Z};
use crate::error::{Result, TrimerError};
use crate::mesh::Mesh;
use crate::scene::{Control, Scene};

/// The geometry behind one evolver constraint number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Constraint {
    /// A bead's sphere |r - c| = R; edges on it carry the wetted-area and
    /// cap-content line integrals with this pole (unit vector from the centre
    /// into the cap).
    Sphere { center: Point3<f64>, radius: f64, pole: Vector3<f64> },
    /// A plane n . r = d (a mirror plane: no energy, no content).
    Plane { normal: Vector3<f64>, offset: f64 },
}

impl Constraint {
    /// Level-set value g(r) (zero on the constraint) and its gradient.
    fn level(&self, r: &Point3<f64>) -> (f64, Vector3<f64>) {
        match *self {
            Constraint::Sphere { center, radius, .. } => {
                let u = r - center;
                (u.norm_squared() - radius * radius, 2.0 * u)
            }
            Constraint::Plane { normal, offset } => (normal.dot(&r.coords) - offset, normal),
        }
    }
}

/// What a mesh's constraints mean, and the physics of the modelled part.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// (evolver constraint number, geometry). Constraint numbers on the mesh
    /// that are not listed here are an error in [`evaluate`].
    pub(crate) constraints: Vec<(usize, Constraint)>,
    /// cos(theta0).
    pub(crate) cos_theta: f64,
    /// Volume or pressure control, for the modelled part (a volume is the
    /// modelled part's, i.e. the whole volume divided by the number of images).
    pub(crate) control: Control,
    /// One-sided guards (centre, radius): at every settle of the descent a
    /// vertex on no sphere constraint that is inside one moves radially onto
    /// its surface, as evolver's one-sided constraints 6-8 hold free
    /// vertices out of the beads during the three-bead continuation. Empty
    /// for every level solve; set by the rust dimer start's grooming
    /// ([`start`]).
    pub(crate) guards: Vec<(nalgebra::Point3<f64>, f64)>,
}

impl Model {
    /// The model of the two-bead bridge datafiles ([`crate::evolver::bridge::datafile`]):
    /// constraints 1, 2 the beads' spheres (poles +x, -x), 3, 4, 5 the planes
    /// x = 0, y = 0, z = 0; the scene's volume divided among the images.
    pub fn bridge(scene: &Scene, model: BridgeModel) -> Result<Model> {
        if scene.beads.len() != 2 {
            return Err(TrimerError::invalid("beads", scene.beads.len(), "two beads for a bridge model"));
        }
        let sphere = |i: usize, pole: Vector3<f64>| Constraint::Sphere { center: scene.beads[i].center, radius: scene.beads[i].radius, pole };
        let plane = |n: Vector3<f64>| Constraint::Plane { normal: n, offset: 0.0 };
        let constraints = vec![
            (C_BEAD1, sphere(0, Vector3::x())),
            (C_BEAD2, sphere(1, -Vector3::x())),
            (C_PLANE_X, plane(Vector3::x())),
            (C_PLANE_Y, plane(Vector3::y())),
            (C_PLANE_Z, plane(Vector3::z())),
        ];
        let control = match scene.control {
            Control::Volume(v) => Control::Volume(v / model.images()),
            p => p,
        };
        Ok(Model { constraints, cos_theta: scene.theta0().cos(), control, guards: Vec::new() })
    }

    fn constraint(&self, id: usize) -> Result<&Constraint> {
        self.constraints
            .iter()
            .find(|(c, _)| *c == id)
            .map(|(_, g)| g)
            .ok_or_else(|| TrimerError::invalid("mesh constraint", id, "a constraint number the minimizer model defines"))
    }
}

/// The discrete energy and volume of a mesh, with their gradients with
/// respect to every vertex position (unprojected).
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// E = area - cos(theta0) * wetted area (not E - P V).
    pub energy: f64,
    /// Free-surface (facet) area.
    pub area: f64,
    /// Wetted area of the caps (line integrals).
    pub wetted_area: f64,
    /// Body volume: facet symmetric content plus cap content.
    pub volume: f64,
    pub grad_energy: Vec<Vector3<f64>>,
    pub grad_volume: Vec<Vector3<f64>>,
}

/// 2-point Gauss-Legendre rule on [0, 1] (evolver's default edge integration,
/// `integral_order_1d` = 3).
const GAUSS2: [(f64, f64); 2] = [(0.211_324_865_405_187_1, 0.5), (0.788_675_134_594_812_9, 0.5)];

/// g(u) = (p x u) / (R + p.u) and, for a direction d, J^T d with J = dg/du.
fn cap_field(u: Vector3<f64>, p: Vector3<f64>, radius: f64, d: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let den = radius + p.dot(&u);
    let pxu = p.cross(&u);
    let g = pxu / den;
    let jt_d = d.cross(&p) / den - p * (pxu.dot(&d) / (den * den));
    (g, jt_d)
}

/// Energy, area, wetted area, volume and gradients of `mesh` under `model`.
/// The mesh must have exactly one body (its facet orientations give the
/// volume's sign); facets in no body count for the area only.
pub fn evaluate(mesh: &Mesh, model: &Model) -> Result<Evaluation> {
    if mesh.bodies.len() != 1 {
        return Err(TrimerError::invalid("mesh bodies", mesh.bodies.len(), "exactly one body for the minimizer"));
    }
    let n = mesh.vertices.len();
    let mut ge = vec![Vector3::zeros(); n];
    let mut gv = vec![Vector3::zeros(); n];
    let mut orient: Vec<Option<bool>> = vec![None; mesh.facets.len()];
    for &(f, rev) in &mesh.bodies[0].facets {
        orient[f] = Some(rev);
    }
    let (mut area, mut volume) = (0.0, 0.0);
    for (f, o) in orient.iter().enumerate() {
        let ids = mesh.facet_vertices(f);
        let [a, b, c] = ids.map(|i| mesh.vertices[i].pos.coords);
        let nrm = (b - a).cross(&(c - a));
        let len = nrm.norm();
        if len.is_nan() || len <= 0.0 {
            return Err(TrimerError::NotConverged { reason: format!("facet {} is degenerate (zero area)", mesh.facets[f].id) });
        }
        area += 0.5 * len;
        let m = nrm / len;
        // d|n|/2 wrt a vertex: (1/2) m x (opposite edge, in loop order).
        ge[ids[0]] += 0.5 * m.cross(&(c - b));
        ge[ids[1]] += 0.5 * m.cross(&(a - c));
        ge[ids[2]] += 0.5 * m.cross(&(b - a));
        if let Some(rev) = *o {
            let s = if rev { -1.0 } else { 1.0 };
            volume += s * a.dot(&b.cross(&c)) / 6.0;
            gv[ids[0]] += s * b.cross(&c) / 6.0;
            gv[ids[1]] += s * c.cross(&a) / 6.0;
            gv[ids[2]] += s * a.cross(&b) / 6.0;
        }
    }
    let mut wetted = 0.0;
    for e in &mesh.edges {
        for &cid in &e.constraints {
            let Constraint::Sphere { center, radius, pole } = *model.constraint(cid)? else { continue };
            let [ia, ib] = e.v;
            let (a, b) = (mesh.vertices[ia].pos, mesh.vertices[ib].pos);
            let d = b - a;
            let cc = center.coords;
            for (t, w) in GAUSS2 {
                let u = (a + d * t) - center;
                let (g, jt_d) = cap_field(u, pole, radius, d);
                // wetted area: R g . d
                wetted += w * radius * g.dot(&d);
                let da = w * radius * ((1.0 - t) * jt_d - g);
                let db = w * radius * (t * jt_d + g);
                ge[ia] -= model.cos_theta * da;
                ge[ib] -= model.cos_theta * db;
                // content: -(1/3) [(c x u)/(2R) + R^2 g] . d
                let cxu = cc.cross(&u);
                let fc = -(cxu / (2.0 * radius) + g * radius * radius) / 3.0;
                volume += w * fc.dot(&d);
                let jc_d = -(d.cross(&cc) / (2.0 * radius) + jt_d * radius * radius) / 3.0;
                gv[ia] += w * ((1.0 - t) * jc_d - fc);
                gv[ib] += w * (t * jc_d + fc);
            }
        }
    }
    Ok(Evaluation { energy: area - model.cos_theta * wetted, area, wetted_area: wetted, volume, grad_energy: ge, grad_volume: gv })
}

/// Why [`minimize`] stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Termination {
    /// |r| <= gradient_tol * |g_E| (projected gradients).
    GradientTolerance,
    /// Over the last `stall_iterations` iterations the objective fell by
    /// less than energy_tol * |E| and the residual |r| did not halve, or no
    /// step along the steepest-descent direction lowered the objective (to
    /// round-off): the floor of double precision for this mesh. Newton: below
    /// |r|/|g_E| = [`newton::FLOOR`] no step lowers |r|.
    EnergyStalled,
    /// `max_iterations` reached first.
    MaxIterations,
    /// The objective became non-finite, a facet degenerated, or the volume
    /// could not be restored.
    Diverged(String),
}

impl Termination {
    /// True for the two convergence reasons.
    pub fn converged(&self) -> bool {
        matches!(self, Termination::GradientTolerance | Termination::EnergyStalled)
    }
}

/// Which solver [`relax`] runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// [`minimize`] alone (projected nonlinear conjugate gradients).
    ConjugateGradient,
    /// At most `cg_warmup` CG iterations (stopping early if CG converges),
    /// then [`newton::newton`].
    Newton { cg_warmup: usize },
    /// [`newton::newton`] alone, converging to the stationary point nearest
    /// the start whatever its curvature (a constrained saddle such as the
    /// unstable bridge): a step is accepted when the KKT residual falls, with
    /// no descent test, no CG warm-up or fallback and no Levenberg-Marquardt
    /// shift (each of those descends off a saddle). It needs a start close to
    /// the stationary point (the exact profile); where no step lowers the
    /// residual it ends `Diverged`.
    Saddle,
}

/// Solver settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// CG iteration cap ([`minimize`]).
    pub max_iterations: usize,
    /// Stop when |r| <= gradient_tol * |g_E| (Euclidean norms over all
    /// vertices of the projected residual r = g_E - P g_V and of the
    /// projected energy gradient).
    pub gradient_tol: f64,
    /// Relative energy decrease counted as no progress (see
    /// [`Termination::EnergyStalled`]).
    pub energy_tol: f64,
    pub stall_iterations: usize,
    /// Restart the conjugate directions with steepest descent this often.
    pub restart_every: usize,
    /// The solver of [`relax`] (the level solvers [`bridge`] and
    /// [`bridges`] relax through it).
    pub method: Method,
    /// Newton step cap ([`newton::newton`]).
    pub newton_max_iterations: usize,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            max_iterations: 20_000,
            gradient_tol: 1e-10,
            energy_tol: 1e-15,
            stall_iterations: 50,
            restart_every: 200,
            method: Method::Newton { cg_warmup: 30 },
            newton_max_iterations: 60,
        }
    }
}

/// The result of [`minimize`].
#[derive(Clone, Debug)]
pub struct Minimized {
    /// The relaxed mesh (its body carries the volume and pressure).
    pub mesh: Mesh,
    /// E = area - cos(theta0) * wetted area of the modelled part.
    pub energy: f64,
    pub volume: f64,
    /// The Lagrange multiplier of the volume (volume control) or the imposed
    /// pressure (pressure control).
    pub pressure: f64,
    /// All iterations (CG iterations plus Newton steps).
    pub iterations: usize,
    /// Newton steps (0 for [`minimize`]).
    pub newton_iterations: usize,
    /// Energy-and-gradient evaluations.
    pub evaluations: usize,
    /// Final |r| / |g_E|.
    pub relative_residual: f64,
    /// Final KKT residual sqrt(|r|^2 + (V - V0)^2) (absolute; r the projected
    /// g_E - P g_V; no volume term under pressure control).
    pub kkt_residual: f64,
    /// Newton: |r| / |g_E| before every step and at the end (empty for CG).
    pub residual_history: Vec<f64>,
    pub termination: Termination,
}

/// Per-vertex constraint geometry for projections.
pub(crate) struct Constrained {
    /// For each vertex: None if fixed, else its constraints.
    cons: Vec<Option<Vec<Constraint>>>,
}

impl Constrained {
    fn new(mesh: &Mesh, model: &Model) -> Result<Constrained> {
        let mut cons = Vec::with_capacity(mesh.vertices.len());
        for v in &mesh.vertices {
            if v.fixed {
                cons.push(None);
            } else {
                cons.push(Some(v.constraints.iter().map(|&c| model.constraint(c).copied()).collect::<Result<Vec<_>>>()?));
            }
        }
        Ok(Constrained { cons })
    }

    /// Moves every vertex on no sphere constraint that is inside a guard
    /// ([`Model::guards`]) onto the guard's surface within its planes: from
    /// the guard centre's projection onto the vertex's planes, radially
    /// out to the circle (one plane), the pair of points (two) or the
    /// sphere (none) where the guard meets them. Vertices must be on their
    /// planes already ([`Self::project_points`]).
    fn push_out_of_guards(&self, mesh: &mut Mesh, guards: &[(nalgebra::Point3<f64>, f64)]) {
        for (v, c) in mesh.vertices.iter_mut().zip(&self.cons) {
            let Some(c) = c else { continue };
            if c.iter().any(|k| matches!(k, Constraint::Sphere { .. })) {
                continue;
            }
            // orthonormal normals of the vertex's planes
            let mut normals: Vec<Vector3<f64>> = Vec::new();
            for k in c {
                if let Constraint::Plane { normal, .. } = k {
                    let mut n = *normal;
                    for m in &normals {
                        n -= m * m.dot(&n);
                    }
                    if n.norm() > 1e-9 {
                        normals.push(n.normalize());
                    }
                }
            }
            for (centre, r) in guards {
                let off: Vector3<f64> = normals.iter().map(|n| n * n.dot(&(centre - v.pos))).sum();
                let cp = centre - off;
                let r2 = r * r - off.norm_squared();
                let u = v.pos - cp;
                if r2 > 0.0 && u.norm() < r2.sqrt() && u.norm() > 1e-12 {
                    v.pos = cp + u.normalize() * r2.sqrt();
                }
            }
        }
    }

    /// `w` (a move `sign * w`) with, at every vertex on no sphere that
    /// rests on a guard (within 1e-9), the component into the guard removed
    /// (within the vertex's planes), as a one-sided constraint that is hit.
    fn off_guards(&self, mesh: &Mesh, w: &[Vector3<f64>], sign: f64, guards: &[(nalgebra::Point3<f64>, f64)]) -> Vec<Vector3<f64>> {
        let mut out = w.to_vec();
        for ((x, c), v) in out.iter_mut().zip(&self.cons).zip(&mesh.vertices) {
            let Some(c) = c else { continue };
            if c.iter().any(|k| matches!(k, Constraint::Sphere { .. })) {
                continue;
            }
            for (centre, r) in guards {
                let u = v.pos - centre;
                if u.norm() > r + 1e-9 {
                    continue;
                }
                let mut n = u.normalize();
                for k in c {
                    if let Constraint::Plane { normal, .. } = k {
                        let m = normal.normalize();
                        n -= m * m.dot(&n);
                    }
                }
                if n.norm() < 1e-9 {
                    continue;
                }
                let n = n.normalize();
                if sign * x.dot(&n) < 0.0 {
                    *x -= n * x.dot(&n);
                }
            }
        }
        out
    }

    /// Moves vertex positions back onto their constraints.
    fn project_points(&self, mesh: &mut Mesh) {
        for (v, c) in mesh.vertices.iter_mut().zip(&self.cons) {
            let Some(c) = c else { continue };
            if c.is_empty() {
                continue;
            }
            for _ in 0..20 {
                let lv: Vec<(f64, Vector3<f64>)> = c.iter().map(|k| k.level(&v.pos)).collect();
                let worst = lv.iter().map(|(g, n)| g.abs() / n.norm().max(1e-300)).fold(0.0, f64::max);
                if worst < 1e-15 {
                    break;
                }
                let dx = min_norm_correction(&lv);
                v.pos -= dx;
            }
        }
    }

    /// Projects per-vertex vectors onto the tangent spaces (zero for fixed).
    fn project_vectors(&self, mesh: &Mesh, w: &mut [Vector3<f64>]) {
        for ((x, c), v) in w.iter_mut().zip(&self.cons).zip(&mesh.vertices) {
            match c {
                None => *x = Vector3::zeros(),
                Some(c) if c.is_empty() => {}
                Some(c) => {
                    let normals: Vec<(f64, Vector3<f64>)> = c.iter().map(|k| (k.level(&v.pos).1.dot(x), k.level(&v.pos).1)).collect();
                    *x -= min_norm_correction(&normals);
                }
            }
        }
    }
}

/// The minimum-norm dx with n_j . dx = g_j for all j (given (g_j, n_j)):
/// dx = N (N^T N)^-1 g. At most three independent rows are used.
fn min_norm_correction(rows: &[(f64, Vector3<f64>)]) -> Vector3<f64> {
    let k = rows.len().min(3);
    let mut gram = Matrix3::identity();
    let mut rhs = Vector3::zeros();
    for i in 0..k {
        rhs[i] = rows[i].0;
        for j in 0..k {
            gram[(i, j)] = rows[i].1.dot(&rows[j].1);
        }
    }
    let lam = gram.try_inverse().map(|m| m * rhs).unwrap_or_else(Vector3::zeros);
    (0..k).map(|i| rows[i].1 * lam[i]).sum()
}

/// Relative size of energy round-off (sums over ~1e3 facets): a trial point
/// whose objective is within this of the start's counts as not higher.
const ROUND_OFF: f64 = 1e-14;

pub(crate) fn dot(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x.dot(y)).sum()
}

/// One state along the descent: mesh, evaluation, pressure, residual.
pub(crate) struct State {
    mesh: Mesh,
    eval: Evaluation,
    pressure: f64,
    /// Projected g_E - P g_V.
    residual: Vec<Vector3<f64>>,
    /// Projected g_V (volume control: the constraint normal).
    tv: Vec<Vector3<f64>>,
    /// |projected g_E|.
    ge_norm: f64,
}

impl State {
    /// |r| / |g_E| (projected).
    pub(crate) fn relative_residual(&self) -> f64 {
        dot(&self.residual, &self.residual).sqrt() / self.ge_norm.max(1e-300)
    }

    /// The KKT residual norm sqrt(|r|^2 + (V - V0)^2).
    pub(crate) fn kkt_residual(&self, model: &Model) -> f64 {
        let dv = match model.control {
            Control::Volume(v0) => self.eval.volume - v0,
            Control::Pressure(_) => 0.0,
        };
        (dot(&self.residual, &self.residual) + dv * dv).sqrt()
    }

    /// The final state as a [`Minimized`], the body's volume and pressure
    /// set on its mesh (CG and Newton end the same way).
    pub(crate) fn into_minimized(self, model: &Model, counts: Counts, residual_history: Vec<f64>, termination: Termination) -> Minimized {
        let relative_residual = self.relative_residual();
        let kkt_residual = self.kkt_residual(model);
        let mut mesh = self.mesh;
        if let Some(b) = mesh.bodies.first_mut() {
            b.volume = Some(self.eval.volume);
            b.pressure = Some(self.pressure);
        }
        Minimized {
            mesh,
            energy: self.eval.energy,
            volume: self.eval.volume,
            pressure: self.pressure,
            iterations: counts.iterations,
            newton_iterations: counts.newton_iterations,
            evaluations: counts.evaluations,
            relative_residual,
            kkt_residual,
            residual_history,
            termination,
        }
    }
    /// The objective: E at fixed volume, E - P V at fixed pressure.
    fn objective(&self, model: &Model) -> f64 {
        match model.control {
            Control::Volume(_) => self.eval.energy,
            Control::Pressure(p) => self.eval.energy - p * self.eval.volume,
        }
    }
}

pub(crate) struct Solver<'a> {
    model: &'a Model,
    cons: Constrained,
    evaluations: usize,
}

impl<'a> Solver<'a> {
    /// Projects onto the constraints, restores the volume, evaluates.
    fn settle(&mut self, mut mesh: Mesh) -> Result<State> {
        self.cons.project_points(&mut mesh);
        if !self.model.guards.is_empty() {
            self.cons.push_out_of_guards(&mut mesh, &self.model.guards);
        }
        let mut eval = evaluate(&mesh, self.model)?;
        self.evaluations += 1;
        if let Control::Volume(v0) = self.model.control {
            let mut k = 0;
            let scale = v0.abs().max(1e-300);
            let mut last_miss = f64::INFINITY;
            while (eval.volume - v0).abs() > 1e-14 * scale {
                // The volume sum's round-off grows with the mesh (about 2e-14
                // relative at 4608 facets): a miss below 1e-12 that a
                // correction no longer halves is that floor, not a failure.
                let miss = (eval.volume - v0).abs();
                if miss <= 1e-12 * scale && miss > 0.5 * last_miss {
                    break;
                }
                last_miss = miss;
                k += 1;
                // A correction that has not met the floor after 30 steps
                // but is within 1e-10 is a stalled floor too (measured: an
                // unguarded rust dimer continuation on 1536 facets stalled
                // at 1.3e-11 relative; the stage check is 1e-4).
                if k > 30 && miss <= 1e-10 * scale {
                    break;
                }
                if k > 30 || !eval.volume.is_finite() {
                    return Err(TrimerError::NotConverged { reason: format!("volume could not be restored: {} vs target {v0}", eval.volume) });
                }
                let mut tv = eval.grad_volume.clone();
                self.cons.project_vectors(&mesh, &mut tv);
                // a vertex resting on a guard does not take the correction into it
                let step = if self.model.guards.is_empty() { tv.clone() } else { self.cons.off_guards(&mesh, &tv, (v0 - eval.volume).signum(), &self.model.guards) };
                let s = (v0 - eval.volume) / dot(&tv, &step);
                for (v, t) in mesh.vertices.iter_mut().zip(&step) {
                    v.pos += t * s;
                }
                self.cons.project_points(&mut mesh);
                if !self.model.guards.is_empty() {
                    self.cons.push_out_of_guards(&mut mesh, &self.model.guards);
                }
                eval = evaluate(&mesh, self.model)?;
                self.evaluations += 1;
            }
        }
        if !eval.energy.is_finite() {
            return Err(TrimerError::NotConverged { reason: "energy is not finite".into() });
        }
        let mut pge = eval.grad_energy.clone();
        self.cons.project_vectors(&mesh, &mut pge);
        let mut tv = eval.grad_volume.clone();
        self.cons.project_vectors(&mesh, &mut tv);
        let pressure = match self.model.control {
            Control::Volume(_) => dot(&pge, &tv) / dot(&tv, &tv),
            Control::Pressure(p) => p,
        };
        let residual: Vec<Vector3<f64>> = pge.iter().zip(&tv).map(|(g, t)| g - t * pressure).collect();
        Ok(State { ge_norm: dot(&pge, &pge).sqrt(), mesh, eval, pressure, residual, tv })
    }

    /// Removes from d the parts that leave the constraints at `s`.
    fn tangent(&self, s: &State, d: &mut [Vector3<f64>]) {
        self.cons.project_vectors(&s.mesh, d);
        if let Control::Volume(_) = self.model.control {
            let k = dot(d, &s.tv) / dot(&s.tv, &s.tv);
            for (x, t) in d.iter_mut().zip(&s.tv) {
                *x -= t * k;
            }
        }
    }

    fn moved(&mut self, s: &State, d: &[Vector3<f64>], alpha: f64) -> Result<State> {
        let mut mesh = s.mesh.clone();
        for (v, x) in mesh.vertices.iter_mut().zip(d) {
            v.pos += x * alpha;
        }
        self.settle(mesh)
    }

    /// Line search for a zero of phi'(a) = <r(a), d> from phi'(0) < 0:
    /// expand until phi' >= 0 or the objective rises, then regula falsi
    /// (Illinois) / bisection to |phi'| <= 0.1 |phi'(0)|. Returns the best
    /// point found if it lowers the objective, and the step taken.
    fn line_search(&mut self, s: &State, d: &[Vector3<f64>], alpha0: f64) -> Result<Option<(State, f64)>> {
        let model = self.model;
        let f0 = s.objective(model);
        // Energies closer than this are equal to round-off; below it the
        // slope alone decides.
        let slack = ROUND_OFF * f0.abs();
        let s0 = dot(&s.residual, d);
        let slope = |st: &State| dot(&st.residual, d);
        let (mut lo, mut slo) = (0.0, s0);
        let mut best: Option<(State, f64)> = None;
        let consider = |st: State, a: f64, best: &mut Option<(State, f64)>| {
            let f = st.objective(model);
            if f <= f0 + slack && best.as_ref().is_none_or(|(b, _)| f < b.objective(model)) {
                *best = Some((st, a));
            }
        };
        let mut hi = alpha0;
        let mut shi;
        let mut expansions = 0;
        loop {
            let st = match self.moved(s, d, hi) {
                Ok(st) => st,
                Err(_) => {
                    hi *= 0.5;
                    expansions += 1;
                    if expansions > 60 {
                        return Ok(best);
                    }
                    continue;
                }
            };
            shi = slope(&st);
            let rises = st.objective(model) > f0 + slack;
            consider(st, hi, &mut best);
            if shi >= 0.0 || rises {
                break;
            }
            lo = hi;
            slo = shi;
            hi *= 2.0;
            expansions += 1;
            if expansions > 60 {
                return Ok(best);
            }
        }
        let (mut side, mut sl, mut sh) = (0i32, slo, shi.max(f64::MIN_POSITIVE));
        for _ in 0..30 {
            let a = if shi > 0.0 { lo - sl * (hi - lo) / (sh - sl) } else { 0.5 * (lo + hi) };
            let a = if a > lo && a < hi { a } else { 0.5 * (lo + hi) };
            let st = self.moved(s, d, a)?;
            let sa = slope(&st);
            let fa = st.objective(model);
            consider(st, a, &mut best);
            if sa.abs() <= 0.1 * s0.abs() && fa <= f0 + slack {
                break;
            }
            if sa < 0.0 && fa <= f0 + slack {
                lo = a;
                sl = sa;
                if side == -1 {
                    sh *= 0.5;
                }
                side = -1;
            } else {
                hi = a;
                sh = sa.max(f64::MIN_POSITIVE);
                if side == 1 {
                    sl *= 0.5;
                }
                side = 1;
            }
            if hi - lo <= 1e-15 * hi {
                break;
            }
        }
        Ok(best)
    }
}

/// Minimizes the model's objective from `start` (a mesh on the model's
/// constraints, e.g. an evolver dump): projected Polak-Ribiere (PR+)
/// conjugate gradients, restarted with steepest descent every
/// `restart_every` iterations and whenever the conjugate direction is not a
/// descent direction. See [`Settings`] for the stopping rules; the result
/// records which one stopped it. Errors only for an unusable start (no single
/// body, unknown constraint numbers, degenerate facets, volume not restorable);
/// trouble later is reported as [`Termination::Diverged`].
pub fn minimize(start: &Mesh, model: &Model, settings: &Settings) -> Result<Minimized> {
    let mut solver = Solver { model, cons: Constrained::new(start, model)?, evaluations: 0 };
    let mut s = solver.settle(start.clone())?;
    // First trial step: move the largest vertex by a tenth of the shortest edge.
    let shortest = start
        .edges
        .iter()
        .map(|e| (start.vertices[e.v[0]].pos - start.vertices[e.v[1]].pos).norm())
        .fold(f64::INFINITY, f64::min);
    let mut d: Vec<Vector3<f64>> = s.residual.iter().map(|r| -r).collect();
    let mut r_prev: Vec<Vector3<f64>>;
    let mut alpha_guess: Option<f64> = None;
    let mut history: Vec<(f64, f64)> = vec![(s.objective(model), dot(&s.residual, &s.residual).sqrt())];
    let mut since_restart = 0;
    let mut termination = Termination::MaxIterations;
    let mut iterations = 0;
    while iterations < settings.max_iterations {
        let rn = dot(&s.residual, &s.residual).sqrt();
        if rn <= settings.gradient_tol * s.ge_norm {
            termination = Termination::GradientTolerance;
            break;
        }
        let n_hist = history.len();
        if n_hist > settings.stall_iterations {
            let (old, old_r) = history[n_hist - 1 - settings.stall_iterations];
            let now = history[n_hist - 1].0;
            if old - now <= settings.energy_tol * now.abs() && rn > 0.5 * old_r {
                termination = Termination::EnergyStalled;
                break;
            }
        }
        iterations += 1;
        solver.tangent(&s, &mut d);
        let mut steepest = since_restart == 0;
        if dot(&d, &s.residual) >= 0.0 {
            d = s.residual.iter().map(|r| -r).collect();
            solver.tangent(&s, &mut d);
            steepest = true;
        }
        let dmax = d.iter().map(|x| x.norm()).fold(0.0, f64::max);
        let a0 = alpha_guess.unwrap_or(0.1 * shortest / dmax.max(1e-300));
        let found = match solver.line_search(&s, &d, a0) {
            Ok(f) => f,
            Err(e) => {
                termination = Termination::Diverged(e.to_string());
                break;
            }
        };
        match found {
            Some((next, a)) => {
                alpha_guess = Some(a);
                r_prev = std::mem::replace(&mut s, next).residual;
                history.push((s.objective(model), dot(&s.residual, &s.residual).sqrt()));
                since_restart += 1;
            }
            None if steepest => {
                termination = Termination::EnergyStalled;
                break;
            }
            None => {
                // Conjugate direction failed: restart from steepest descent.
                since_restart = 0;
                d = s.residual.iter().map(|r| -r).collect();
                continue;
            }
        }
        // Next direction (PR+).
        let num: f64 = s.residual.iter().zip(&r_prev).map(|(r, p)| r.dot(&(r - p))).sum();
        let beta = (num / dot(&r_prev, &r_prev)).max(0.0);
        if since_restart >= settings.restart_every {
            since_restart = 0;
        }
        let beta = if since_restart == 0 { 0.0 } else { beta };
        d = s.residual.iter().zip(&d).map(|(r, dp)| -r + dp * beta).collect();
        if !s.objective(model).is_finite() {
            termination = Termination::Diverged("objective not finite".into());
            break;
        }
    }
    Ok(s.into_minimized(model, Counts { iterations, newton_iterations: 0, evaluations: solver.evaluations }, Vec::new(), termination))
}

/// What a descent counted, for [`State::into_minimized`].
pub(crate) struct Counts {
    pub(crate) iterations: usize,
    pub(crate) newton_iterations: usize,
    pub(crate) evaluations: usize,
}

/// Relaxes `mesh` (a mesh on `model`'s constraints: a start surface, a
/// refined level, or a parsed evolver dump with [`Model::bridge`] or the
/// three-bead models) to the discrete minimum with `settings.method`
/// (default: a few CG iterations, then Newton to |r|/|g_E| <= 1e-10). The
/// result's [`Minimized::termination`] says why it stopped; check
/// [`Termination::converged`]. Errors only for an unusable mesh (as
/// [`minimize`]).
pub fn relax(mesh: &Mesh, model: &Model, settings: &Settings) -> Result<Minimized> {
    match settings.method {
        Method::ConjugateGradient => minimize(mesh, model, settings),
        Method::Saddle => newton::newton(mesh, model, settings),
        Method::Newton { cg_warmup } => {
            let warm = if cg_warmup > 0 {
                let cg = minimize(mesh, model, &Settings { max_iterations: cg_warmup, ..settings.clone() })?;
                if matches!(cg.termination, Termination::Diverged(_)) {
                    // CG diverged in the warm-up: Newton from the start.
                    None
                } else {
                    Some(cg)
                }
            } else {
                None
            };
            let from = warm.as_ref().map_or(mesh, |w| &w.mesh);
            let mut out = newton::newton(from, model, settings)?;
            if matches!(out.termination, Termination::Diverged(_)) {
                // Newton found no acceptable step (seen on coarse level-0
                // meshes far from a quadratic basin, theta0 = 70-89 deg):
                // the full CG descent is the fallback when it converges.
                let cg = minimize(&out.mesh, model, &Settings { max_iterations: 5 * settings.max_iterations, ..settings.clone() })?;
                if cg.termination.converged() {
                    return Ok(cg);
                }
            }
            if let Some(w) = warm {
                out.iterations += w.iterations;
                out.evaluations += w.evaluations;
            }
            Ok(out)
        }
    }
}

/// The projected residual |r| / |g_E| of a mesh as it stands (after
/// projection onto its constraints and, under volume control, the target
/// volume), and the pressure: a stationarity check for evolver dumps.
pub fn stationarity(mesh: &Mesh, model: &Model) -> Result<(f64, f64)> {
    let mut solver = Solver { model, cons: Constrained::new(mesh, model)?, evaluations: 0 };
    let s = solver.settle(mesh.clone())?;
    Ok((dot(&s.residual, &s.residual).sqrt() / s.ge_norm.max(1e-300), s.pressure))
}
