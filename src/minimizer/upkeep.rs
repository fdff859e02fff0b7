//! Mesh upkeep between relaxations, as evolver's `u` (equiangulation) and
//! `V` (vertex averaging) groom a mesh in the trimer and dimer scripts
//! (`relax(2)`: `g g_block; u; V;` twice before each Newton).
//!
//! Why: the three-bead levels relax with vertices moving along their normals
//! only ([`super::trimer::relax_normal`], evolver's `hessian_normal`), so the
//! tangential arrangement of the vertices is whatever the start and the
//! refinement left; on the evolver dump that includes sliver facets (area
//! 9e-5 with aspect area/longest^2 = 0.07 at level 0). Grooming first makes
//! the equilibrium the one evolver's scripts converge to on a groomed mesh,
//! not one frozen around slivers.
//!
//! - [`equiangulate`]: flips an edge between two facets of the body when the
//!   two angles opposite it sum to more than pi (the Delaunay criterion
//!   evolver's `u` uses). Only edges on no constraint with two facets of the
//!   same body orientation and constraints, never creating an existing edge
//!   or a fold (new facet normals against the old ones).
//! - [`average_vertices`]: moves every vertex that is on no sphere (free or
//!   on one mirror plane) towards the area-weighted mean of its facets'
//!   centroids, with the component along its normal removed (the move is
//!   tangential, so the volume changes to second order only; the next
//!   relaxation restores it), and for a mirror vertex the component off its
//!   plane. Contact-line vertices stay: they move only in the relaxation.

use nalgebra::Vector3;

use crate::mesh::{Mesh, OrientedEdge};

/// Passes of [`equiangulate`] over all edges at most.
pub const EQUIANGULATE_PASSES: usize = 20;

/// The angle sum opposite an edge must exceed pi by this much (rad) to flip
/// (no flip-flop between two equal diagonals).
const FLIP_MARGIN: f64 = 1e-9;

/// Interior angle at `c` of the triangle (a, b, c).
fn angle_at(c: Vector3<f64>, a: Vector3<f64>, b: Vector3<f64>) -> f64 {
    let (u, v) = (a - c, b - c);
    u.cross(&v).norm().atan2(u.dot(&v))
}

/// The oriented edge of facet `f` that runs `from -> to`.
fn oriented(mesh: &Mesh, f: usize, from: usize, to: usize) -> Option<OrientedEdge> {
    mesh.facets[f].edges.iter().copied().find(|&oe| mesh.oriented_ends(oe) == [from, to])
}

/// Flips edges until every interior free edge is locally Delaunay (or
/// [`EQUIANGULATE_PASSES`] passes). Returns the number of flips.
pub fn equiangulate(mesh: &mut Mesh) -> usize {
    let mut flips = 0;
    let mut body_rev: Vec<Option<bool>> = vec![None; mesh.facets.len()];
    for b in &mesh.bodies {
        for &(f, rev) in &b.facets {
            body_rev[f] = Some(rev);
        }
    }
    for _ in 0..EQUIANGULATE_PASSES {
        let mut flipped = 0;
        for e in 0..mesh.edges.len() {
            if try_flip(mesh, e, &body_rev) {
                flipped += 1;
            }
        }
        flips += flipped;
        if flipped == 0 {
            break;
        }
    }
    flips
}

fn try_flip(mesh: &mut Mesh, e: usize, body_rev: &[Option<bool>]) -> bool {
    if !mesh.edges[e].constraints.is_empty() || mesh.edges[e].fixed {
        return false;
    }
    let fs: Vec<(usize, bool)> = mesh.facets.iter().enumerate().filter_map(|(f, fa)| fa.edges.iter().find(|oe| oe.edge == e).map(|oe| (f, oe.reversed))).collect();
    let [(f1, r1), (f2, r2)] = fs[..] else { return false };
    if r1 == r2 || body_rev[f1] != body_rev[f2] || body_rev[f1].is_none() || mesh.facets[f1].constraints != mesh.facets[f2].constraints {
        return false;
    }
    // f1 runs a -> b, f2 runs b -> a
    let (f1, f2) = if r1 { (f2, f1) } else { (f1, f2) };
    let [a, b] = mesh.edges[e].v;
    let third = |f: usize| mesh.facet_vertices(f).into_iter().find(|&v| v != a && v != b);
    let (Some(c), Some(d)) = (third(f1), third(f2)) else { return false };
    if c == d || mesh.edges.iter().any(|x| x.v == [c, d] || x.v == [d, c]) {
        return false;
    }
    let p = |v: usize| mesh.vertices[v].pos.coords;
    let (pa, pb, pc, pd) = (p(a), p(b), p(c), p(d));
    if angle_at(pc, pa, pb) + angle_at(pd, pa, pb) <= std::f64::consts::PI + FLIP_MARGIN {
        return false;
    }
    // the new facets (c, a, d) and (d, b, c) must face as the old ones do
    let n_old = (pb - pa).cross(&(pc - pa)) + (pa - pb).cross(&(pd - pb));
    let (n1, n2) = ((pa - pc).cross(&(pd - pc)), (pb - pd).cross(&(pc - pd)));
    if n1.dot(&n_old) <= 0.0 || n2.dot(&n_old) <= 0.0 {
        return false;
    }
    let (Some(ca), Some(bc), Some(ad), Some(db)) = (oriented(mesh, f1, c, a), oriented(mesh, f1, b, c), oriented(mesh, f2, a, d), oriented(mesh, f2, d, b)) else {
        return false;
    };
    mesh.edges[e].v = [c, d];
    mesh.facets[f1].edges = vec![ca, ad, OrientedEdge { edge: e, reversed: true }];
    mesh.facets[f2].edges = vec![db, bc, OrientedEdge { edge: e, reversed: false }];
    true
}

/// One vertex-averaging pass (see the module doc). `plane_normal(c)` gives
/// the normal of constraint `c` when it is a plane, `is_sphere(c)` whether
/// it is a sphere. Returns the largest move.
pub fn average_vertices(mesh: &mut Mesh, plane_normal: &dyn Fn(usize) -> Option<Vector3<f64>>, is_sphere: &dyn Fn(usize) -> bool) -> f64 {
    let n = mesh.vertices.len();
    let mut acc = vec![Vector3::zeros(); n];
    let mut wsum = vec![0.0; n];
    let mut normal = vec![Vector3::zeros(); n];
    let mut sign = vec![1.0; mesh.facets.len()];
    for b in &mesh.bodies {
        for &(f, rev) in &b.facets {
            sign[f] = if rev { -1.0 } else { 1.0 };
        }
    }
    for (f, s) in sign.iter().enumerate() {
        let ids = mesh.facet_vertices(f);
        let va = mesh.facet_vector_area(f);
        let area = va.norm();
        let centroid = ids.iter().map(|&i| mesh.vertices[i].pos.coords).sum::<Vector3<f64>>() / 3.0;
        for i in ids {
            acc[i] += centroid * area;
            wsum[i] += area;
            normal[i] += va * *s;
        }
    }
    let mut largest: f64 = 0.0;
    for (i, v) in mesh.vertices.iter_mut().enumerate() {
        if v.fixed || wsum[i] <= 0.0 || v.constraints.iter().any(|&c| is_sphere(c)) {
            continue;
        }
        let planes: Vec<Vector3<f64>> = v.constraints.iter().filter_map(|&c| plane_normal(c)).collect();
        if planes.len() > 1 || planes.len() != v.constraints.len() {
            continue;
        }
        let Some(nv) = normal[i].try_normalize(1e-300) else { continue };
        let mut mv = acc[i] / wsum[i] - v.pos.coords;
        if let Some(pn) = planes.first() {
            let pn = pn.normalize();
            // the surface normal within the plane, then the plane's normal
            let Some(nt) = (nv - pn * pn.dot(&nv)).try_normalize(1e-12) else { continue };
            mv -= pn * pn.dot(&mv);
            mv -= nt * nt.dot(&mv);
        } else {
            mv -= nv * nv.dot(&mv);
        }
        v.pos += mv;
        largest = largest.max(mv.norm());
    }
    largest
}

/// Removes the edges no facet uses and the vertices no remaining edge
/// uses (left behind by collapses next to a flipped edge: measured, three
/// vertices on the mirror z = 0 hanging on one edge each after the Rust
/// start's continuation; refined, such an edge's midpoint lands inside a
/// bead). Facets and bodies are unchanged. Returns (edges, vertices) removed.
pub fn remove_unused(mesh: &mut Mesh) -> (usize, usize) {
    let mut edge_used = vec![false; mesh.edges.len()];
    for f in &mesh.facets {
        for oe in &f.edges {
            edge_used[oe.edge] = true;
        }
    }
    let mut vertex_used = vec![false; mesh.vertices.len()];
    for (e, used) in mesh.edges.iter().zip(&edge_used) {
        if *used {
            vertex_used[e.v[0]] = true;
            vertex_used[e.v[1]] = true;
        }
    }
    let renumber = |used: &[bool]| {
        let mut next = 0;
        used.iter().map(|&u| if u { next += 1; Some(next - 1) } else { None }).collect::<Vec<Option<usize>>>()
    };
    let (new_e, new_v) = (renumber(&edge_used), renumber(&vertex_used));
    let removed = (edge_used.iter().filter(|u| !**u).count(), vertex_used.iter().filter(|u| !**u).count());
    if removed == (0, 0) {
        return removed;
    }
    let mut k = 0;
    mesh.vertices.retain(|_| {
        k += 1;
        vertex_used[k - 1]
    });
    let mut k = 0;
    mesh.edges.retain(|_| {
        k += 1;
        edge_used[k - 1]
    });
    for e in &mut mesh.edges {
        e.v = e.v.map(|v| new_v[v].expect("an edge's vertex is used"));
    }
    for f in &mut mesh.facets {
        for oe in &mut f.edges {
            oe.edge = new_e[oe.edge].expect("a facet's edge is used");
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{Edge, Vertex};
    use nalgebra::Point3;

    /// A planar quad (0,0), (1,0), (1,0.2), (0,0.2)... with the long
    /// diagonal: two flat obtuse triangles whose opposite angles sum to
    /// more than pi.
    fn quad(diag_long: bool) -> Mesh {
        // a rhombus squashed along y: vertices a=(0,0), b=(2,0), c=(1,0.3), d=(1,-0.3)
        let pos = [Point3::new(0.0, 0.0, 0.0), Point3::new(2.0, 0.0, 0.0), Point3::new(1.0, 0.3, 0.0), Point3::new(1.0, -0.3, 0.0)];
        let vertices: Vec<Vertex> = pos.iter().enumerate().map(|(k, p)| Vertex { id: k + 1, pos: *p, constraints: vec![], fixed: false }).collect();
        let tris: [[usize; 3]; 2] = if diag_long { [[0, 1, 2], [1, 0, 3]] } else { [[2, 0, 3], [3, 1, 2]] };
        Mesh::from_triangles(vertices, &tris)
    }

    /// The long diagonal of a squashed rhombus flips to the short one (the
    /// opposite angles 2 atan(1/0.3) > pi); the flipped quad is Delaunay and
    /// stays; both facets remain closed loops facing +z with the area kept.
    #[test]
    fn the_long_diagonal_flips_to_the_short_one_and_stays() {
        let mut m = quad(true);
        let area = m.area();
        assert_eq!(equiangulate(&mut m), 1);
        let e = m.edges.iter().find(|e| e.v.contains(&2) && e.v.contains(&3));
        assert!(e.is_some(), "no c-d edge after the flip");
        assert!(!m.edges.iter().any(|e| e.v.contains(&0) && e.v.contains(&1)), "a-b edge kept");
        for f in 0..m.facets.len() {
            let ends: Vec<[usize; 2]> = m.facets[f].edges.iter().map(|&oe| m.oriented_ends(oe)).collect();
            for k in 0..3 {
                assert_eq!(ends[k][1], ends[(k + 1) % 3][0], "facet {f} is not a loop");
            }
            assert!(m.facet_vector_area(f).z > 0.0, "facet {f} folded");
        }
        assert!((m.area() - area).abs() < 1e-14);
        assert_eq!(equiangulate(&mut m), 0, "flip-flop");
        let mut short = quad(false);
        assert_eq!(equiangulate(&mut short), 0);
    }

    /// A dangling edge and its lone vertex go; the facets keep their loops.
    #[test]
    fn unused_edges_and_vertices_are_removed() {
        let mut m = quad(true);
        m.vertices.push(Vertex { id: 99, pos: Point3::new(5.0, 5.0, 0.0), constraints: vec![1], fixed: false });
        m.edges.insert(0, Edge { id: 98, v: [0, 4], constraints: vec![1], fixed: false });
        for f in &mut m.facets {
            for oe in &mut f.edges {
                oe.edge += 1;
            }
        }
        let area = m.area();
        assert_eq!(remove_unused(&mut m), (1, 1));
        assert_eq!((m.vertices.len(), m.edges.len()), (4, 5));
        assert!((m.area() - area).abs() < 1e-15);
        for f in 0..m.facets.len() {
            let ends: Vec<[usize; 2]> = m.facets[f].edges.iter().map(|&oe| m.oriented_ends(oe)).collect();
            for k in 0..3 {
                assert_eq!(ends[k][1], ends[(k + 1) % 3][0]);
            }
        }
        assert_eq!(remove_unused(&mut m), (0, 0));
    }

    /// Vertex averaging moves a vertex of a flat mesh within the plane to the
    /// area-weighted centroid and leaves a symmetric star alone.
    #[test]
    fn averaging_is_tangential_and_fixes_a_symmetric_star() {
        let mut m = quad(false); // c-d diagonal; c, d have both facets
        let before: Vec<_> = m.vertices.iter().map(|v| v.pos).collect();
        let mv = average_vertices(&mut m, &|_| None, &|_| false);
        assert!(mv > 0.0);
        assert!(m.vertices.iter().all(|v| v.pos.z.abs() < 1e-15), "left the plane");
        // the star of c (both facets) is symmetric in x: c moves along y only
        assert!((m.vertices[2].pos.x - before[2].x).abs() < 1e-14);
    }
}
