//! The trimer's half model (s13 != s23: mirror plane z = 0 only) built from
//! a quarter-model mesh (mirror planes z = 0 and x = 0), so that the Rust
//! start ([`super::start`]) can reach asymmetric gaps: the quarter start at
//! symmetric gaps, unfolded across x = 0 by [`unfold_across_x`], then bead
//! steps in the half model.
//!
//! Unlike [`crate::export::unfold`] (a plain triangle soup for viewers) this
//! keeps the mesh a [`Mesh`] the minimizer can relax: constraints, edge
//! orientations and the body. The mirror image of the quarter (x >= 0,
//! beads 2 and 3) is the part x <= 0 with bead 1 in place of bead 2, so a
//! vertex or edge on bead 2's sphere (constraint `con_sphere(1)`) maps to
//! bead 1's (`con_sphere(0)`), bead 3's stays bead 3's; the x = 0 plane
//! constraint ([`CON_PLANE_X`]) is dropped everywhere, and vertices on it
//! are their own images (the seam closes). Orientation: an image edge runs
//! from the image of the head to the image of the tail and an image facet
//! takes its edges in the reverse order with the same flags, so it
//! traverses its edges (and the contact lines their line integrals run
//! along, [`super::evaluate`]) as the original does seen in the mirror, and
//! the body uses it with the original's flag (the reflection reverses the
//! loop's normal, the reversed loop restores it). An edge with both ends on
//! the plane lies in it and is its own image, used in the other direction.

use std::collections::HashMap;

use crate::error::{Result, TrimerError};
use crate::evolver::trimer::datafile::{con_sphere, CON_PLANE_X};
use crate::mesh::{Body, Edge, Facet, Mesh, OrientedEdge, Vertex};

/// A vertex on the x = 0 constraint farther than this from the plane is a
/// malformed quarter mesh, refused.
const ON_PLANE_TOL: f64 = 1e-9;

/// The constraint numbers of the mirror image across x = 0: bead 1's and
/// bead 2's spheres swap, the x = 0 plane is dropped, the rest stay.
fn image_constraints(c: &[usize]) -> Vec<usize> {
    let (b1, b2) = (con_sphere(0), con_sphere(1));
    c.iter().filter(|&&k| k != CON_PLANE_X).map(|&k| if k == b1 { b2 } else if k == b2 { b1 } else { k }).collect()
}

/// The half-model mesh of a quarter-model `mesh` (see the module doc): its
/// vertices, edges and facets, then the images of those off the plane,
/// renumbered from 1; the body's facets both; its volumes doubled (the
/// pressure or multiplier kept). Errors: a vertex on the x = 0 constraint
/// off the plane, or a mesh that already uses bead 1's sphere (not a
/// quarter).
pub fn unfold_across_x(mesh: &Mesh) -> Result<Mesh> {
    let on_plane: Vec<bool> = mesh.vertices.iter().map(|v| v.constraints.contains(&CON_PLANE_X)).collect();
    if let Some(v) = mesh.vertices.iter().find(|v| v.constraints.contains(&CON_PLANE_X) && v.pos.x.abs() > ON_PLANE_TOL) {
        return Err(TrimerError::invalid("quarter mesh", format!("vertex {} at x = {:e}", v.id, v.pos.x), "vertices on the x = 0 constraint lie on the plane"));
    }
    if mesh.vertices.iter().any(|v| v.constraints.contains(&con_sphere(0))) || mesh.edges.iter().any(|e| e.constraints.contains(&con_sphere(0))) {
        return Err(TrimerError::invalid("quarter mesh", "bead 1's sphere in use", "a quarter-model mesh (x >= 0: beads 2 and 3 only)"));
    }
    let mut out = Mesh::default();
    let keep = |c: &[usize]| c.iter().copied().filter(|&k| k != CON_PLANE_X).collect::<Vec<_>>();
    out.vertices = mesh.vertices.iter().map(|v| Vertex { constraints: keep(&v.constraints), ..v.clone() }).collect();
    // image vertex index of every original vertex
    let mut vimg = vec![0; mesh.vertices.len()];
    for (i, v) in mesh.vertices.iter().enumerate() {
        vimg[i] = if on_plane[i] {
            i
        } else {
            let mut p = v.pos;
            p.x = -p.x;
            out.vertices.push(Vertex { id: 0, pos: p, constraints: image_constraints(&v.constraints), fixed: v.fixed });
            out.vertices.len() - 1
        };
    }
    out.edges = mesh.edges.iter().map(|e| Edge { constraints: keep(&e.constraints), ..e.clone() }).collect();
    // image of every edge: (index, whether it is the edge itself)
    let mut eimg: HashMap<usize, (usize, bool)> = HashMap::new();
    for (k, e) in mesh.edges.iter().enumerate() {
        let [a, b] = e.v;
        if on_plane[a] && on_plane[b] {
            eimg.insert(k, (k, true));
        } else {
            out.edges.push(Edge { id: 0, v: [vimg[b], vimg[a]], constraints: image_constraints(&e.constraints), fixed: e.fixed });
            eimg.insert(k, (out.edges.len() - 1, false));
        }
    }
    out.facets = mesh.facets.iter().map(|f| Facet { constraints: keep(&f.constraints), ..f.clone() }).collect();
    let nf = mesh.facets.len();
    for f in &mesh.facets {
        let edges = f
            .edges
            .iter()
            .rev()
            .map(|o| {
                let (e, itself) = eimg[&o.edge];
                OrientedEdge { edge: e, reversed: if itself { !o.reversed } else { o.reversed } }
            })
            .collect();
        out.facets.push(Facet { id: 0, edges, constraints: image_constraints(&f.constraints) });
    }
    out.bodies = mesh
        .bodies
        .iter()
        .map(|b| Body {
            id: b.id,
            facets: b.facets.iter().copied().chain(b.facets.iter().map(|&(f, rev)| (f + nf, rev))).collect(),
            target_volume: b.target_volume.map(|v| 2.0 * v),
            volume: b.volume.map(|v| 2.0 * v),
            pressure: b.pressure,
        })
        .collect();
    for (i, v) in out.vertices.iter_mut().enumerate() {
        v.id = i + 1;
    }
    for (i, e) in out.edges.iter_mut().enumerate() {
        e.id = i + 1;
    }
    for (i, f) in out.facets.iter_mut().enumerate() {
        f.id = i + 1;
    }
    Ok(out)
}
