//! Newton's method on the constrained discrete energy, with the exact sparse
//! Hessian ([`super::hessian`]) and a sparse LU factorisation of the KKT
//! system (faer).
//!
//! Unknowns: per free vertex, its displacement in an orthonormal basis T_i of
//! the tangent space of its constraints ([`TangentBasis`]: 3 columns for a
//! free vertex, 2 on one sphere or plane, 1 on two, 0 fixed); under volume
//! control also the pressure P (the Lagrange multiplier of V = V0). With the
//! Lagrangian L = E - P (V - V0) (pressure control: E - P V at the imposed P)
//! and l = grad L, one Newton step solves
//!
//! ```text
//! [ T^T (H_E - P H_V - C) T   -T^T g_V ] [ y  ]   [ -T^T l  ]
//! [ -g_V^T T                   0       ] [ dP ] = [ V - V0  ]
//! ```
//!
//! (no border row under pressure control). C is the curvature of the vertex
//! constraints weighted by their multipliers (mu_c from l_i = sum mu_c grad
//! g_c, least squares per vertex; a sphere |u|^2 - R^2 has Hessian 2 I, a
//! plane none), which makes T^T(...)T the Hessian along the constraint
//! manifold and the convergence quadratic. The step x_i += T_i y_i is followed
//! by the projection back onto the vertex constraints and the target volume
//! ([`super::Solver::settle`], a second-order correction), and the pressure is
//! re-estimated there by least squares.
//!
//! Safeguard: a step is accepted when the projected residual |r| falls
//! (|r_new| <= (1 - 1e-4 alpha) |r|) and it is a descent direction of the
//! objective (l . dx < 0: positive curvature along it), halving alpha up to
//! [`BACKTRACKS`] times; a singular matrix is retried with a small shift.
//! When no step is accepted, a burst of conjugate-gradient iterations
//! ([`super::minimize`]) moves the mesh on, up to [`FALLBACKS`] times; after
//! those, Levenberg-Marquardt steps (K + sigma I, sigma from twice the
//! rejected step's Rayleigh quotient, then ten times more, up to [`SHIFTS`]
//! tries), accepted on |r| or on an Armijo decrease of the objective, take
//! the iteration off saddles of the discrete energy (tangential modes of
//! negative curvature, as on evolver's touching-bridge level-2 dump). Stops
//! ([`super::Termination`]): `GradientTolerance` (|r| <= gradient_tol |g_E|),
//! `EnergyStalled` (below |r|/|g_E| = [`FLOOR`] no step lowers |r|: the
//! round-off floor), `MaxIterations` (`newton_max_iterations`), `Diverged`
//! (no acceptable step, shifted or not, after the fallbacks, or a fallback
//! that made no progress).
//!
//! Saddle mode ([`super::Method::Saddle`]): Newton in the normal DOFs only
//! (one per vertex along its projected volume gradient,
//! [`TangentBasis::normal`], as evolver's `hessian_normal`), accepted on the
//! normal residual |T_n^T r| falling alone (no descent test), with no CG
//! burst and no shift, so that the iteration converges to the stationary
//! point it starts next to, whatever its index: the unstable bridge
//! ([`super::bridge::solve_unstable`]). `GradientTolerance` then means
//! |T_n^T r| <= gradient_tol |g_E|; the tangential residual is left as the
//! start had it. Measured: with all three DOFs per vertex the step is huge
//! along the soft tangential modes of the indefinite system (|dx| 0.2 from
//! |r|/|g| = 5e-3) and no step lowers |r|; normal-only Newton converges
//! quadratically at levels 0-4 from each refined level.

use faer::prelude::*;
use faer::sparse::{SparseColMat, Triplet};
use nalgebra::{Matrix3, Vector3};

use super::hessian::hessians;
use super::{dot, minimize, Constrained, Counts, Constraint, Minimized, Model, Settings, Solver, State, Termination, ROUND_OFF};
use crate::error::Result;
use crate::mesh::Mesh;
use crate::scene::Control;

/// Step halvings tried before falling back to conjugate gradients.
pub const BACKTRACKS: usize = 8;
/// Conjugate-gradient bursts allowed per solve.
pub const FALLBACKS: usize = 5;
/// Iterations of one conjugate-gradient burst.
pub const FALLBACK_CG: usize = 50;
/// Below this |r|/|g_E| a step that does not lower |r| is the round-off floor.
pub const FLOOR: f64 = 1e-11;
/// Steps tried per iteration: Newton, then Levenberg-Marquardt shifts when
/// the Newton step is not a descent direction or is not accepted (see
/// [`newton`]); they take the iteration off a saddle of the discrete energy
/// (seen on evolver's touching-bead level-2 dump, whose tangential modes
/// have negative curvature).
pub const SHIFTS: usize = 8;

/// Per-vertex orthonormal tangent bases and the DOF numbering.
pub(crate) struct TangentBasis {
    /// Columns 0..k of each matrix span the vertex's tangent space.
    pub(crate) basis: Vec<(Matrix3<f64>, usize)>,
    /// First DOF of each vertex.
    pub(crate) offset: Vec<usize>,
    pub(crate) dof: usize,
}

/// Orthonormal basis of the complement of the span of `normals`.
pub(crate) fn complement(normals: &[Vector3<f64>]) -> (Matrix3<f64>, usize) {
    let mut q: Vec<Vector3<f64>> = Vec::new();
    for n in normals {
        let mut v = *n;
        for e in &q {
            v -= e * e.dot(&v);
        }
        if v.norm() > 1e-9 * n.norm().max(1e-300) {
            q.push(v.normalize());
        }
    }
    let rank = q.len().min(3);
    let mut t: Vec<Vector3<f64>> = Vec::new();
    for k in 0..3 {
        if t.len() == 3 - rank {
            break;
        }
        let mut v = Vector3::ith(k, 1.0);
        for e in q.iter().chain(&t) {
            v -= e * e.dot(&v);
        }
        if v.norm() > 1e-3 {
            t.push(v.normalize());
        }
    }
    let mut m = Matrix3::zeros();
    for (c, v) in t.iter().enumerate() {
        m.set_column(c, v);
    }
    (m, t.len())
}

impl TangentBasis {
    pub(crate) fn new(mesh: &Mesh, cons: &Constrained) -> TangentBasis {
        let mut basis = Vec::with_capacity(mesh.vertices.len());
        let mut offset = Vec::with_capacity(mesh.vertices.len());
        let mut dof = 0;
        for (v, c) in mesh.vertices.iter().zip(&cons.cons) {
            let b = match c {
                None => (Matrix3::zeros(), 0),
                Some(c) => complement(&c.iter().map(|k| k.level(&v.pos).1).collect::<Vec<_>>()),
            };
            offset.push(dof);
            dof += b.1;
            basis.push(b);
        }
        TangentBasis { basis, offset, dof }
    }

    /// One DOF per vertex along its normal (the projected volume gradient,
    /// as [`super::stability`] and evolver's `hessian_normal`): the saddle
    /// mode's unknowns, free of the soft tangential (slither) modes whose
    /// near-zero curvature makes the full Newton step huge on an indefinite
    /// system.
    pub(crate) fn normal(s: &State, cons: &Constrained) -> TangentBasis {
        let mut basis = Vec::with_capacity(s.mesh.vertices.len());
        let mut offset = Vec::with_capacity(s.mesh.vertices.len());
        let mut dof = 0;
        for (i, t) in s.tv.iter().enumerate() {
            let b = if cons.cons[i].is_some() && t.norm() > 1e-8 * s.eval.grad_volume[i].norm() && t.norm() > 0.0 {
                let mut m = Matrix3::zeros();
                m.set_column(0, &t.normalize());
                (m, 1)
            } else {
                (Matrix3::zeros(), 0)
            };
            offset.push(dof);
            dof += b.1;
            basis.push(b);
        }
        TangentBasis { basis, offset, dof }
    }

    /// T^T w as a DOF vector.
    pub(crate) fn reduce(&self, w: &[Vector3<f64>]) -> Vec<f64> {
        let mut out = vec![0.0; self.dof];
        for (i, (t, k)) in self.basis.iter().enumerate() {
            for c in 0..*k {
                out[self.offset[i] + c] = t.column(c).dot(&w[i]);
            }
        }
        out
    }

    /// T y as per-vertex vectors.
    pub(crate) fn expand(&self, y: &[f64]) -> Vec<Vector3<f64>> {
        self.basis
            .iter()
            .enumerate()
            .map(|(i, (t, k))| (0..*k).map(|c| t.column(c) * y[self.offset[i] + c]).sum())
            .collect()
    }
}

/// The multipliers' curvature per vertex: -sum_c mu_c d^2 g_c (a multiple of
/// the identity: spheres only), with mu from l_i = sum mu_c grad g_c.
pub(crate) fn constraint_curvature(mesh: &Mesh, cons: &Constrained, l: &[Vector3<f64>]) -> Vec<f64> {
    mesh.vertices
        .iter()
        .zip(&cons.cons)
        .zip(l)
        .map(|((v, c), li)| {
            let Some(c) = c else { return 0.0 };
            if c.is_empty() {
                return 0.0;
            }
            let k = c.len().min(3);
            let grads: Vec<Vector3<f64>> = c.iter().take(k).map(|g| g.level(&v.pos).1).collect();
            let mut gram = Matrix3::identity();
            let mut rhs = Vector3::zeros();
            for i in 0..k {
                rhs[i] = grads[i].dot(li);
                for j in 0..k {
                    gram[(i, j)] = grads[i].dot(&grads[j]);
                }
            }
            let mu = gram.try_inverse().map(|m| m * rhs).unwrap_or_else(Vector3::zeros);
            c.iter().take(k).enumerate().map(|(i, g)| if matches!(g, Constraint::Sphere { .. }) { -2.0 * mu[i] } else { 0.0 }).sum()
        })
        .collect()
}

/// The reduced Hessian of the Lagrangian T^T (H_E - P H_V - C) T as triplets
/// (DOF indices), at state `s`.
pub(crate) fn reduced_hessian(s: &State, model: &Model, cons: &Constrained, tb: &TangentBasis) -> Result<Vec<Triplet<usize, usize, f64>>> {
    let h = hessians(&s.mesh, model)?;
    let hl = h.energy.combined(-s.pressure, &h.volume);
    let l: Vec<Vector3<f64>> = s.eval.grad_energy.iter().zip(&s.eval.grad_volume).map(|(e, v)| e - v * s.pressure).collect();
    let curv = constraint_curvature(&s.mesh, cons, &l);
    let mut trip = Vec::with_capacity(hl.blocks.len() * 9);
    for (&(i, j), b) in &hl.blocks {
        let (ti, ki) = tb.basis[i];
        let (tj, kj) = tb.basis[j];
        if ki == 0 || kj == 0 {
            continue;
        }
        let mut blk = *b;
        if i == j {
            blk += Matrix3::identity() * curv[i];
        }
        let r = ti.transpose() * blk * tj;
        for a in 0..ki {
            for c in 0..kj {
                trip.push(Triplet::new(tb.offset[i] + a, tb.offset[j] + c, r[(a, c)]));
            }
        }
    }
    Ok(trip)
}

/// A factorisation of the reduced Hessian K: Cholesky when K is positive
/// definite, else LU.
enum Factor {
    Llt(faer::sparse::linalg::solvers::Llt<usize, f64>),
    Lu(Box<faer::sparse::linalg::solvers::Lu<usize, f64>>),
}

impl Factor {
    fn new(n: usize, trip: &[Triplet<usize, usize, f64>]) -> Option<Factor> {
        let mat = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, trip).ok()?;
        if let Ok(llt) = mat.sp_cholesky(faer::Side::Lower) {
            return Some(Factor::Llt(llt));
        }
        mat.sp_lu().ok().map(|lu| Factor::Lu(Box::new(lu)))
    }

    fn solve(&self, rhs: &[f64]) -> Vec<f64> {
        let b = Col::<f64>::from_fn(rhs.len(), |i| rhs[i]);
        let x = match self {
            Factor::Llt(f) => f.solve(&b),
            Factor::Lu(f) => f.solve(&b),
        };
        (0..rhs.len()).map(|i| x[i]).collect()
    }
}

/// Solves the KKT system of the module docs; returns (dx per vertex, dP).
/// The border (volume) is eliminated: with K the reduced Hessian, z1 =
/// -K^-1 T^T l, z2 = K^-1 b (b = T^T g_V), dP = -(V - V0 + b . z1)/(b . z2)
/// and y = z1 + z2 dP, so that only the sparse K is factorised (a dense
/// border row makes the sparse LU's fill explode: 5.5 s against 0.2 s at
/// 4688 DOF).
fn newton_step(s: &State, model: &Model, cons: &Constrained, extra_shift: f64, normal: bool) -> Result<Option<(Vec<Vector3<f64>>, f64)>> {
    let tb = if normal { TangentBasis::normal(s, cons) } else { TangentBasis::new(&s.mesh, cons) };
    let trip = reduced_hessian(s, model, cons, &tb)?;
    let l: Vec<Vector3<f64>> = s.eval.grad_energy.iter().zip(&s.eval.grad_volume).map(|(e, v)| e - v * s.pressure).collect();
    let rhs: Vec<f64> = tb.reduce(&l).iter().map(|x| -x).collect();
    let n = tb.dof;
    let scale = trip.iter().filter(|t| t.row == t.col).map(|t| t.val.abs()).fold(0.0, f64::max).max(1e-300);
    for singular in [0.0, 1e-10, 1e-7] {
        let shift = extra_shift + singular * scale;
        let mut tr = trip.clone();
        if shift > 0.0 {
            tr.extend((0..n).map(|a| Triplet::new(a, a, shift)));
        }
        let Some(f) = Factor::new(n, &tr) else { continue };
        let z1 = f.solve(&rhs);
        let (y, dp) = match model.control {
            Control::Volume(v0) => {
                let b = tb.reduce(&s.eval.grad_volume);
                let z2 = f.solve(&b);
                let bz1: f64 = b.iter().zip(&z1).map(|(x, y)| x * y).sum();
                let bz2: f64 = b.iter().zip(&z2).map(|(x, y)| x * y).sum();
                let dp = -(s.eval.volume - v0 + bz1) / bz2;
                (z1.iter().zip(&z2).map(|(a, c)| a + c * dp).collect::<Vec<f64>>(), dp)
            }
            Control::Pressure(_) => (z1, 0.0),
        };
        if y.iter().all(|v| v.is_finite()) && dp.is_finite() {
            return Ok(Some((tb.expand(&y), dp)));
        }
    }
    Ok(None)
}

/// |r| (projected), or with `normal` its normal part |T_n^T r| (the saddle
/// mode's measure, [`TangentBasis::normal`]).
fn residual_norm(s: &State, cons: &Constrained, normal: bool) -> f64 {
    if normal {
        let tb = TangentBasis::normal(s, cons);
        tb.reduce(&s.residual).iter().map(|x| x * x).sum::<f64>().sqrt()
    } else {
        dot(&s.residual, &s.residual).sqrt()
    }
}

/// The largest diagonal entry of the reduced Hessian (the shifts' scale).
fn diag_scale(s: &State, model: &Model, cons: &Constrained) -> Result<f64> {
    let tb = TangentBasis::new(&s.mesh, cons);
    Ok(reduced_hessian(s, model, cons, &tb)?.iter().filter(|t| t.row == t.col).map(|t| t.val.abs()).fold(0.0, f64::max).max(1e-300))
}

/// Newton's method from `start` (see the module docs). `settings`:
/// `gradient_tol` (stop at |r| <= gradient_tol |g_E|) and
/// `newton_max_iterations`; the CG fallback bursts use the CG settings.
/// [`Minimized::iterations`] counts Newton steps plus fallback CG iterations,
/// [`Minimized::newton_iterations`] the Newton steps, and
/// [`Minimized::residual_history`] holds |r|/|g_E| before every step and at the end.
pub fn newton(start: &Mesh, model: &Model, settings: &Settings) -> Result<Minimized> {
    let cons = Constrained::new(start, model)?;
    let mut solver = Solver { model, cons: Constrained::new(start, model)?, evaluations: 0 };
    let mut s = solver.settle(start.clone())?;
    let mut history = Vec::new();
    let mut steps = 0;
    let mut cg_iterations = 0;
    let mut fallbacks = 0;
    // saddle mode (Method::Saddle): residual decrease only, no fallbacks
    let saddle = matches!(settings.method, super::Method::Saddle);
    let termination = loop {
        let rr = if saddle { residual_norm(&s, &cons, true) / s.ge_norm.max(1e-300) } else { s.relative_residual() };
        history.push(rr);
        if rr <= settings.gradient_tol {
            break Termination::GradientTolerance;
        }
        if steps >= settings.newton_max_iterations {
            break Termination::MaxIterations;
        }
        steps += 1;
        let r0 = residual_norm(&s, &cons, saddle);
        let mut accepted = None;
        let l: Vec<Vector3<f64>> = s.eval.grad_energy.iter().zip(&s.eval.grad_volume).map(|(e, v)| e - v * s.pressure).collect();
        let f0 = s.objective(model);
        let slack = ROUND_OFF * f0.abs();
        // Newton, then (no descent: negative curvature along the step, or
        // not accepted) a CG burst, and after FALLBACKS of those
        // Levenberg-Marquardt shifts: first twice the step's
        // Rayleigh quotient y.Ky/y.y = -l.dx/|dx|^2 (so that this direction
        // gets positive curvature), then ten times more each time, up to a
        // scaled gradient step.
        let scale = diag_scale(&s, model, &cons)?;
        let mut shift = 0.0;
        // The shifts only once the CG fallbacks are used up: far from the
        // minimum (a fresh refinement) a CG burst gains more than small
        // shifted steps.
        let tries = if fallbacks < FALLBACKS || saddle { 1 } else { SHIFTS };
        for _ in 0..tries {
            let Some((dx, _dp)) = newton_step(&s, model, &cons, shift, saddle)? else { break };
            let slope = dot(&l, &dx);
            let curvature = -slope / dot(&dx, &dx).max(1e-300);
            let next_shift = if shift == 0.0 { (2.0 * curvature.abs()).max(1e-6 * scale) } else { 10.0 * shift };
            if slope < 0.0 || saddle || (shift == 0.0 && rr < FLOOR * 1e3) {
                let mut alpha = 1.0;
                for _ in 0..=BACKTRACKS {
                    if let Ok(t) = solver.moved(&s, &dx, alpha) {
                        let r1 = residual_norm(&t, &cons, saddle);
                        let f1 = t.objective(model);
                        let residual_falls = r1 <= (1.0 - 1e-4 * alpha) * r0;
                        // shifted steps (descent by construction) may also
                        // be accepted on an Armijo decrease of the objective
                        let energy_falls = shift > 0.0 && f1 <= f0 + 1e-4 * alpha * slope && f1 < f0 - slack;
                        if residual_falls || (energy_falls && !saddle) {
                            accepted = Some(t);
                            break;
                        }
                    }
                    alpha *= 0.5;
                }
            }
            if accepted.is_some() || shift > scale {
                break;
            }
            shift = next_shift;
        }
        match accepted {
            Some(t) => s = t,
            None if rr <= FLOOR => break Termination::EnergyStalled,
            None if saddle => break Termination::Diverged(format!("newton (saddle mode): no step lowers the KKT residual at |r|/|g| = {rr:.2e}")),
            None if fallbacks < FALLBACKS => {
                fallbacks += 1;
                let cg = Settings { max_iterations: FALLBACK_CG, ..settings.clone() };
                let out = minimize(&s.mesh, model, &cg)?;
                cg_iterations += out.iterations;
                solver.evaluations += out.evaluations;
                let next = solver.settle(out.mesh)?;
                if next.relative_residual() >= rr && !matches!(out.termination, Termination::MaxIterations) {
                    s = next;
                    history.push(s.relative_residual());
                    break if out.termination.converged() { out.termination } else { Termination::Diverged(format!("newton: no acceptable step and CG ended with {:?}", out.termination)) };
                }
                s = next;
            }
            None => break Termination::Diverged(format!("newton: no acceptable step, shifted or not, after {FALLBACKS} conjugate-gradient fallbacks at |r|/|g| = {rr:.2e}")),
        }
    };
    Ok(s.into_minimized(model, Counts { iterations: steps + cg_iterations, newton_iterations: steps, evaluations: solver.evaluations }, history, termination))
}
