//! The exact second derivatives of the discrete energy and volume that
//! [`super::evaluate`] computes, in the 3N vertex coordinates: the Hessians
//! of E = facet area - cos(theta0) * wetted area and of the body volume, as
//! symmetric sparse 3x3-block matrices ([`BlockHessian`], one block per pair
//! of vertices sharing a facet or an edge).
//!
//! Element by element, analytically (no differencing):
//! - facet area |n|/2 with n = (b - a) x (c - a): the chain rule through n,
//!   (1/2) [J^T (I - m m^T) J / |n| + the bilinear part of m . n], where
//!   J = dn/dx has blocks [(c - b)x], [(a - c)x], [(b - a)x] and the bilinear
//!   part is m . (da x db + db x dc + dc x da) (m = n/|n|);
//! - facet content s a . (b x c)/6 (s = -1 for a reversed facet): trilinear,
//!   off-diagonal blocks only;
//! - the line integrands G(u) . d at each 2-point Gauss node (u = a + t d - c,
//!   d = b - a): with J = dG/du and K = sum_k d_k d^2 G_k/du^2,
//!   H_xy = w [alpha_x alpha_y K + alpha_x beta_y J^T + beta_x alpha_y J]
//!   (alpha = (1 - t, t), beta = (-1, 1) for x, y in (a, b)). For the cap field
//!   g(u) = (p x u)/s, s = R + p . u: J_g = [p x]/s - (p x u) p^T / s^2 and
//!   K_g(d) = -(q p^T + p q^T)/s^2 + 2 (d . (p x u)) p p^T / s^3 with
//!   q = d x p. The wetted area uses G = R g, the cap content
//!   G = -(1/3) [(c x u)/(2R) + R^2 g] (linear part: no K).
//!
//! Tested against central differences of [`super::evaluate`]'s gradients
//! (tests/minimizer_hessian.rs).

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};

use super::{Constraint, Model, GAUSS2};
use crate::error::{Result, TrimerError};
use crate::mesh::Mesh;

/// A symmetric 3N x 3N matrix stored as 3x3 blocks: `blocks[&(i, j)]` is
/// d^2 f / dx_i dx_j (rows: vertex i's coordinates). Both (i, j) and (j, i)
/// are stored.
#[derive(Clone, Debug, Default)]
pub struct BlockHessian {
    /// Number of vertices.
    pub n: usize,
    pub blocks: HashMap<(usize, usize), Matrix3<f64>>,
}

impl BlockHessian {
    fn new(n: usize) -> BlockHessian {
        BlockHessian { n, blocks: HashMap::new() }
    }

    fn add(&mut self, i: usize, j: usize, m: Matrix3<f64>) {
        *self.blocks.entry((i, j)).or_insert_with(Matrix3::zeros) += m;
    }

    /// The block (i, j) (zero if absent).
    pub fn block(&self, i: usize, j: usize) -> Matrix3<f64> {
        self.blocks.get(&(i, j)).copied().unwrap_or_else(Matrix3::zeros)
    }

    /// Entry (3i + k, 3j + l).
    pub fn entry(&self, row: usize, col: usize) -> f64 {
        self.block(row / 3, col / 3)[(row % 3, col % 3)]
    }

    /// self + s * other.
    pub fn combined(&self, s: f64, other: &BlockHessian) -> BlockHessian {
        let mut out = self.clone();
        for (&(i, j), m) in &other.blocks {
            out.add(i, j, m * s);
        }
        out
    }

    /// The product H x for per-vertex vectors x.
    pub fn apply(&self, x: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let mut y = vec![Vector3::zeros(); self.n];
        for (&(i, j), m) in &self.blocks {
            y[i] += m * x[j];
        }
        y
    }
}

/// The Hessians of the energy E and of the body volume.
#[derive(Clone, Debug)]
pub struct Hessians {
    pub energy: BlockHessian,
    pub volume: BlockHessian,
}

fn skew(v: Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

/// Adds the Hessian of a facet's area |n|/2 (vertices ids, positions x).
fn facet_area(h: &mut BlockHessian, ids: [usize; 3], x: [Vector3<f64>; 3]) {
    let [a, b, c] = x;
    let n = (b - a).cross(&(c - a));
    let len = n.norm();
    let m = n / len;
    let jac = [skew(c - b), skew(a - c), skew(b - a)];
    let proj = (Matrix3::identity() - m * m.transpose()) / len;
    let sm = skew(m);
    for p in 0..3 {
        for q in 0..3 {
            let mut blk = jac[p].transpose() * proj * jac[q];
            // bilinear part: (p, p+1) -> -[m x], (p+1, p) -> [m x]
            if q == (p + 1) % 3 {
                blk -= sm;
            } else if p == (q + 1) % 3 {
                blk += sm;
            }
            h.add(ids[p], ids[q], 0.5 * blk);
        }
    }
}

/// Adds the Hessian of a facet's content s a . (b x c)/6.
fn facet_content(h: &mut BlockHessian, ids: [usize; 3], x: [Vector3<f64>; 3], s: f64) {
    // d^2/(dx_p dx_q) of x_p . (x_q x x_r) for (p, q, r) cyclic: -[x_r x].
    for p in 0..3 {
        let q = (p + 1) % 3;
        let r = (p + 2) % 3;
        let blk = -skew(x[r]) * (s / 6.0);
        h.add(ids[p], ids[q], blk);
        h.add(ids[q], ids[p], blk.transpose());
    }
}

/// g(u) = (p x u)/s, its Jacobian and K_g(d) = sum_k d_k d^2 g_k / du^2.
fn cap_second(u: Vector3<f64>, p: Vector3<f64>, radius: f64, d: Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let s = radius + p.dot(&u);
    let pxu = p.cross(&u);
    let g = pxu / s;
    let jac = skew(p) / s - pxu * p.transpose() / (s * s);
    let q = d.cross(&p);
    let k = -(q * p.transpose() + p * q.transpose()) / (s * s) + p * p.transpose() * (2.0 * d.dot(&pxu) / (s * s * s));
    (g, jac, k)
}

/// Adds w * Hessian of G(u) . d over the edge (ia, ib) at Gauss node t,
/// given J = dG/du and K.
fn edge_node(h: &mut BlockHessian, ia: usize, ib: usize, t: f64, w: f64, jac: Matrix3<f64>, k: Matrix3<f64>) {
    let alpha = [1.0 - t, t];
    let beta = [-1.0, 1.0];
    let ids = [ia, ib];
    let jt = jac.transpose();
    for x in 0..2 {
        for y in 0..2 {
            let blk = k * (alpha[x] * alpha[y]) + jt * (alpha[x] * beta[y]) + jac * (beta[x] * alpha[y]);
            h.add(ids[x], ids[y], blk * w);
        }
    }
}

/// The Hessians of E and V of `mesh` under `model` (the functional of
/// [`super::evaluate`]; same requirements: one body, known constraints, no
/// degenerate facet).
pub fn hessians(mesh: &Mesh, model: &Model) -> Result<Hessians> {
    if mesh.bodies.len() != 1 {
        return Err(TrimerError::invalid("mesh bodies", mesh.bodies.len(), "exactly one body for the minimizer"));
    }
    let n = mesh.vertices.len();
    let mut he = BlockHessian::new(n);
    let mut hv = BlockHessian::new(n);
    let mut orient: Vec<Option<bool>> = vec![None; mesh.facets.len()];
    for &(f, rev) in &mesh.bodies[0].facets {
        orient[f] = Some(rev);
    }
    for (f, o) in orient.iter().enumerate() {
        let ids = mesh.facet_vertices(f);
        let x = ids.map(|i| mesh.vertices[i].pos.coords);
        let len = (x[1] - x[0]).cross(&(x[2] - x[0])).norm();
        if len.is_nan() || len <= 0.0 {
            return Err(TrimerError::NotConverged { reason: format!("facet {} is degenerate (zero area)", mesh.facets[f].id) });
        }
        facet_area(&mut he, ids, x);
        if let Some(rev) = *o {
            facet_content(&mut hv, ids, x, if rev { -1.0 } else { 1.0 });
        }
    }
    for e in &mesh.edges {
        for &cid in &e.constraints {
            let Constraint::Sphere { center, radius, pole } = *model.constraint(cid)? else { continue };
            let [ia, ib] = e.v;
            let (a, b) = (mesh.vertices[ia].pos, mesh.vertices[ib].pos);
            let d = b - a;
            let cc = center.coords;
            for (t, w) in GAUSS2 {
                let u = (a + d * t) - center;
                let (_, jg, kg) = cap_second(u, pole, radius, d);
                // wetted area R g . d, energy -cos(theta0) times it
                edge_node(&mut he, ia, ib, t, -model.cos_theta * w * radius, jg, kg);
                // content -(1/3)[(c x u)/(2R) + R^2 g] . d
                let jc = -(skew(cc) / (2.0 * radius) + jg * (radius * radius)) / 3.0;
                let kc = -kg * (radius * radius) / 3.0;
                edge_node(&mut hv, ia, ib, t, w, jc, kc);
            }
        }
    }
    Ok(Hessians { energy: he, volume: hv })
}
