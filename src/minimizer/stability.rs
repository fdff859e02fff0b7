//! Stability of a converged mesh by the built-in minimizer: the lowest
//! eigenvalues and the index of the constrained Hessian, with the definitions
//! of the evolver probe ([`crate::evolver::stability`]), so that the two
//! verdicts can be compared on the same mesh:
//!
//! - one degree of freedom per vertex, along its normal (evolver's
//!   `hessian_normal`): the vertex's volume gradient projected onto the
//!   tangent space of its constraints, normalised (fixed vertices and vertices
//!   whose projected normal vanishes have none). The tangential slither modes
//!   are left out, as evolver leaves them out;
//! - the Hessian is that of the Lagrangian along the vertex constraints,
//!   nu_i^T (H_E - P H_V - C)_ij nu_j ([`super::hessian`], C the spheres'
//!   curvature weighted by their multipliers, [`super::newton`]);
//! - volume ensemble: restricted to the perturbations that keep V to first
//!   order (c . q = 0 with c_i = nu_i . g_V_i; a Householder basis of c's
//!   complement); pressure ensemble: no restriction (energy E - P V);
//! - eigenvalues of H q = lambda M q with evolver's `linear_metric`: M is the
//!   half-and-half mix (evolver's default `linear_metric_mix` 0.5) of the
//!   piecewise-linear L2 metric (facet area / 12 times (1 + delta_ij)) and the
//!   lumped vertex metric (a third of the adjacent facet area), times
//!   nu_i . nu_j. The index (number of negative eigenvalues) does not depend
//!   on the metric;
//! - `stable` = index 0 and lowest eigenvalue > 0.
//!
//! The mirror-model caveat of the evolver probe holds here too: with mirror
//! planes as constraints only mirror-symmetric modes are in the space, and
//! `stable` is then necessary, not sufficient
//! ([`HessianVerdict::stability_symmetric_modes_only`]).
//!
//! Dense eigen-decomposition (faer) of the normal Hessian: exact and simple,
//! O(m^3) in the m normal DOFs (about 1 s at m = 1600 on the shared machine);
//! callers probe a level of moderate size ([`MAX_DOF`]).

use faer::{Mat, Side};
use nalgebra::Vector3;

use super::newton::constraint_curvature;
use super::hessian::hessians;
use super::{Constrained, Model, Solver};
use crate::error::{Result, TrimerError};
use crate::evolver::stability::Ensemble;
use crate::mesh::Mesh;
use crate::scene::Control;
use crate::solution::details::{HessianVerdict, StabilityDetails};

/// The largest number of normal DOFs [`stability`] accepts (dense O(m^3)).
pub const MAX_DOF: usize = 6000;

/// What to compute.
#[derive(Clone, Debug, PartialEq)]
pub struct StabilityOptions {
    /// Number of lowest eigenvalues to report (at least 1).
    pub count: usize,
    /// Use evolver's linear metric (else the plain Euclidean eigenvalues).
    pub linear_metric: bool,
    /// The model has mirror-plane constraints.
    pub symmetric_modes_only: bool,
}

impl StabilityOptions {
    /// 5 eigenvalues, linear metric.
    pub fn new(symmetric_modes_only: bool) -> StabilityOptions {
        StabilityOptions { count: 5, linear_metric: true, symmetric_modes_only }
    }
}

/// The normal-DOF Hessian and metric of a mesh (dense), the normals' volume
/// gradient components, and the DOF count.
struct NormalProblem {
    h: Mat<f64>,
    m: Mat<f64>,
    c: Vec<f64>,
}

fn normal_problem(mesh: &Mesh, model: &Model) -> Result<(NormalProblem, f64)> {
    let mut solver = Solver { model, cons: Constrained::new(mesh, model)?, evaluations: 0 };
    let s = solver.settle(mesh.clone())?;
    let cons = &solver.cons;
    // per vertex: normal DOF index and direction
    let mut dof_of = vec![None; s.mesh.vertices.len()];
    let mut nu = vec![Vector3::zeros(); s.mesh.vertices.len()];
    let mut tv = s.eval.grad_volume.clone();
    cons.project_vectors(&s.mesh, &mut tv);
    let mut m = 0;
    for (i, (t, g)) in tv.iter().zip(&s.eval.grad_volume).enumerate() {
        if cons.cons[i].is_some() && t.norm() > 1e-8 * g.norm() && t.norm() > 0.0 {
            nu[i] = t.normalize();
            dof_of[i] = Some(m);
            m += 1;
        }
    }
    if m == 0 || m > MAX_DOF {
        return Err(TrimerError::invalid("stability degrees of freedom", m, format!("1..={MAX_DOF} normal DOFs")));
    }
    let h = hessians(&s.mesh, model)?;
    let hl = h.energy.combined(-s.pressure, &h.volume);
    let l: Vec<Vector3<f64>> = s.eval.grad_energy.iter().zip(&s.eval.grad_volume).map(|(e, v)| e - v * s.pressure).collect();
    let curv = constraint_curvature(&s.mesh, cons, &l);
    let mut hm = Mat::<f64>::zeros(m, m);
    for (&(i, j), b) in &hl.blocks {
        let (Some(a), Some(c)) = (dof_of[i], dof_of[j]) else { continue };
        let mut v = nu[i].dot(&(b * nu[j]));
        if i == j {
            v += curv[i];
        }
        hm[(a, c)] += v;
    }
    // symmetrise round-off
    for a in 0..m {
        for c in 0..a {
            let v = 0.5 * (hm[(a, c)] + hm[(c, a)]);
            hm[(a, c)] = v;
            hm[(c, a)] = v;
        }
    }
    let mut mm = Mat::<f64>::zeros(m, m);
    for f in 0..s.mesh.facets.len() {
        let ids = s.mesh.facet_vertices(f);
        let area = s.mesh.facet_vector_area(f).norm();
        for &i in &ids {
            let Some(a) = dof_of[i] else { continue };
            for &j in &ids {
                let Some(c) = dof_of[j] else { continue };
                let consistent = area / 12.0 * if i == j { 2.0 } else { 1.0 };
                let lumped = if i == j { area / 3.0 } else { 0.0 };
                mm[(a, c)] += (0.5 * consistent + 0.5 * lumped) * nu[i].dot(&nu[j]);
            }
        }
    }
    let c = (0..s.mesh.vertices.len()).filter_map(|i| dof_of[i].map(|_| nu[i].dot(&s.eval.grad_volume[i]))).collect();
    Ok((NormalProblem { h: hm, m: mm, c }, s.pressure))
}

/// P A P with P = I - beta v v^T (symmetric A), then drops row and column 0.
fn householder_reduce(a: &Mat<f64>, v: &[f64], beta: f64) -> Mat<f64> {
    let n = a.nrows();
    let av: Vec<f64> = (0..n).map(|i| (0..n).map(|j| a[(i, j)] * v[j]).sum()).collect();
    let vav: f64 = v.iter().zip(&av).map(|(x, y)| x * y).sum();
    Mat::from_fn(n - 1, n - 1, |i, j| {
        let (i, j) = (i + 1, j + 1);
        a[(i, j)] - beta * v[i] * av[j] - beta * av[i] * v[j] + beta * beta * vav * v[i] * v[j]
    })
}

/// Eigenvalues (ascending) of H q = lambda M q (or of H for M = None).
fn generalized_eigenvalues(h: &Mat<f64>, m: Option<&Mat<f64>>) -> Result<Vec<f64>> {
    let fail = |what: &str| TrimerError::NotConverged { reason: format!("stability: {what}") };
    let a = match m {
        None => h.clone(),
        Some(m) => {
            let llt = m.llt(Side::Lower).map_err(|_| fail("the metric is not positive definite"))?;
            let l = llt.L().to_owned();
            // A = L^-1 H L^-T
            let mut x = h.clone();
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(l.as_ref(), x.as_mut(), faer::Par::Seq);
            let mut y = x.transpose().to_owned();
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(l.as_ref(), y.as_mut(), faer::Par::Seq);
            y
        }
    };
    let n = a.nrows();
    let sym = Mat::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
    sym.self_adjoint_eigenvalues(Side::Lower).map_err(|_| fail("the eigen-decomposition did not converge"))
}

/// The stability verdict of a converged `mesh` in `ensemble` (see the module
/// docs). `model.control` is the state's control; for a volume-controlled
/// state the pressure ensemble uses its Lagrange multiplier as P (same
/// surface, same equilibrium). A pressure-controlled state cannot be probed
/// at fixed volume here (ask for [`Ensemble::Pressure`]).
pub fn stability(mesh: &Mesh, model: &Model, ensemble: Ensemble, opts: &StabilityOptions) -> Result<HessianVerdict> {
    if opts.count == 0 {
        return Err(TrimerError::invalid("stability eigenvalue count", opts.count, "at least 1"));
    }
    if ensemble == Ensemble::Volume && matches!(model.control, Control::Pressure(_)) {
        return Err(TrimerError::invalid("stability ensemble", ensemble, "the pressure ensemble for a pressure-controlled state"));
    }
    let (np, _p) = normal_problem(mesh, model)?;
    let (h, m) = match ensemble {
        Ensemble::Pressure => (np.h, np.m),
        Ensemble::Volume => {
            let c = &np.c;
            let norm = c.iter().map(|x| x * x).sum::<f64>().sqrt();
            let mut v = c.clone();
            v[0] += if c[0] >= 0.0 { norm } else { -norm };
            let beta = 2.0 / v.iter().map(|x| x * x).sum::<f64>();
            (householder_reduce(&np.h, &v, beta), householder_reduce(&np.m, &v, beta))
        }
    };
    let ev = generalized_eigenvalues(&h, opts.linear_metric.then_some(&m))?;
    let index = ev.iter().filter(|x| **x < 0.0).count();
    let lowest = ev.first().copied().unwrap_or(f64::NAN);
    Ok(HessianVerdict {
        stable: index == 0 && lowest > 0.0,
        lowest_eigenvalue: lowest,
        hessian_index: index,
        eigenvalues: ev.iter().take(opts.count).copied().collect(),
        stability_ensemble: ensemble,
        stability_symmetric_modes_only: opts.symmetric_modes_only,
    })
}

/// Largest level (facets of the modelled part) the level solvers probe:
/// the sign structure is settled on coarse meshes and the dense
/// eigen-decomposition grows as the cube of the mesh.
pub const MAX_FACETS: usize = 3100;

/// The verdicts a solve reports: the state's own ensemble first (fixed V
/// under volume control, fixed P under pressure control), then, for a
/// fixed-volume state, the pressure ensemble at its multiplier; as
/// [`StabilityDetails`] with the level probed.
pub fn details(mesh: &Mesh, model: &Model, level: u32, symmetric_modes_only: bool) -> StabilityDetails {
    let opts = StabilityOptions::new(symmetric_modes_only);
    let own = Ensemble::of(model.control);
    let run = || -> Result<(HessianVerdict, Option<HessianVerdict>)> {
        let first = stability(mesh, model, own, &opts)?;
        let other = if own == Ensemble::Volume { Some(stability(mesh, model, Ensemble::Pressure, &opts)?) } else { None };
        Ok((first, other))
    };
    match run() {
        Ok((v, o)) => StabilityDetails { verdict: Some(v), other_ensemble: o, stability_level: Some(level), stability_error: None },
        Err(e) => StabilityDetails { stability_level: Some(level), stability_error: Some(e.to_string()), ..StabilityDetails::default() },
    }
}

/// Index (eigenvalues below -1e-9 of the largest in size) and lowest
/// eigenvalue (Euclidean metric) of the constrained
/// Hessian in all tangent DOFs (the Newton unknowns,
/// [`super::newton::TangentBasis`]: 3 per free vertex, 2 on a sphere or
/// plane, 1 on two), in `ensemble` (volume: restricted to c . q = 0 as
/// [`stability`]). Dense, O(n^3) in the n DOFs: for coarse levels only
/// ([`super::bridges::EXCHANGE_FACETS`]).
///
/// Why beside the normal probe: the normal DOFs miss the volume-exchange
/// mode of three bridges. Measured at gaps 0.05 (all three), theta0 = 0,
/// 1e-3 per bridge, quarter model (the exact engine: no stable ensemble
/// below V = 0.00325, each bridge has dP/dV < 0; the rust levels too: P
/// at level 3 -22.752, -22.831, -22.852 at V = 0.0027, 0.003, 0.0033): the
/// normal probe gives index 0, lowest eigenvalue +26 to +70 in both
/// ensembles, while all DOFs give index 1 at fixed V (lowest -4.2e-3 at
/// level 0, -1.4e-3 at level 1) and 2 at fixed P; at V = 0.0036 and at
/// stable scenes all DOFs give index 0.
pub fn full_dof_index(mesh: &Mesh, model: &Model, ensemble: Ensemble) -> Result<(usize, f64)> {
    use super::newton::{reduced_hessian, TangentBasis};
    if ensemble == Ensemble::Volume && matches!(model.control, Control::Pressure(_)) {
        return Err(TrimerError::invalid("stability ensemble", ensemble, "the pressure ensemble for a pressure-controlled state"));
    }
    let mut solver = Solver { model, cons: Constrained::new(mesh, model)?, evaluations: 0 };
    let s = solver.settle(mesh.clone())?;
    let tb = TangentBasis::new(&s.mesh, &solver.cons);
    let n = tb.dof;
    if n == 0 || n > 2 * MAX_DOF {
        return Err(TrimerError::invalid("stability degrees of freedom", n, format!("1..={} tangent DOFs", 2 * MAX_DOF)));
    }
    let mut h = Mat::<f64>::zeros(n, n);
    for t in reduced_hessian(&s, model, &solver.cons, &tb)? {
        h[(t.row, t.col)] += t.val;
    }
    let h = match ensemble {
        Ensemble::Pressure => h,
        Ensemble::Volume => {
            let c = tb.reduce(&s.eval.grad_volume);
            let norm = c.iter().map(|x| x * x).sum::<f64>().sqrt();
            let mut v = c.clone();
            v[0] += if c[0] >= 0.0 { norm } else { -norm };
            let beta = 2.0 / v.iter().map(|x| x * x).sum::<f64>();
            householder_reduce(&h, &v, beta)
        }
    };
    let ev = generalized_eigenvalues(&h, None)?;
    // round-off zero modes (slithers of a full model) are not an index
    let floor = 1e-9 * ev.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    Ok((ev.iter().filter(|x| **x < -floor).count(), ev.first().copied().unwrap_or(f64::NAN)))
}
