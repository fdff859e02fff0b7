//! Mesh upkeep for receding contact lines: the squeeze of the evolver
//! trimer and dimer scripts (`squeeze()`, `squeeze_m()`), done in Rust.
//!
//! A receding contact line at a small contact angle sweeps into the first
//! row of free vertices next to it; moved along their normals they cannot
//! slide out of the way and end on (then inside) the sphere, and the
//! relaxation stalls (measured on the dimer's level 1 in Rust: |r|/|g| =
//! 3.2e-3 with a free vertex 1.4e-5 inside bead 3). [`squeeze`] merges each
//! free vertex closer than a tolerance to a bead into its nearest
//! contact-line neighbour on that bead: the edge between them collapses,
//! its two facets go, the contact vertex stays (the contact line loses no
//! vertex). A vertex on a mirror plane merges only into a contact vertex on
//! the same plane (evolver's merge along the mirror).
//!
//! [`collapse`] is the one topological operation: it checks the link
//! condition (the two ends share exactly the facets' third vertices as
//! neighbours, so the surface stays a manifold) and that the merged edges
//! keep their constraints, and compacts the element lists.

use crate::mesh::{Mesh, OrientedEdge};

/// Neighbour vertices of `v`.
fn neighbours(mesh: &Mesh, v: usize) -> Vec<usize> {
    mesh.edges.iter().filter(|e| e.v.contains(&v)).map(|e| if e.v[0] == v { e.v[1] } else { e.v[0] }).collect()
}

/// Collapses edge `e`, merging its end `remove` into its other end.
/// Returns false (and leaves the mesh alone) when that would break the
/// manifold or drop a constraint of a merged edge or of the removed vertex.
pub fn collapse(mesh: &mut Mesh, e: usize, remove: usize) -> bool {
    let [a, b] = mesh.edges[e].v;
    if remove != a && remove != b {
        return false;
    }
    let keep = if remove == a { b } else { a };
    let (vr, vk) = (&mesh.vertices[remove], &mesh.vertices[keep]);
    if vr.fixed || !vr.constraints.iter().all(|c| vk.constraints.contains(c)) {
        return false;
    }
    // The facets on e and, in each, the edge to the third vertex from
    // `remove` (to be replaced) and from `keep` (its replacement).
    let fs: Vec<usize> = (0..mesh.facets.len()).filter(|&f| mesh.facets[f].edges.iter().any(|oe| oe.edge == e)).collect();
    if fs.is_empty() || fs.len() > 2 {
        return false;
    }
    let mut replace: Vec<(usize, usize, bool)> = Vec::new(); // (old edge, new edge, direction flips)
    let mut thirds = Vec::new();
    for &f in &fs {
        if mesh.facets[f].edges.len() != 3 {
            return false;
        }
        let others: Vec<usize> = mesh.facets[f].edges.iter().map(|oe| oe.edge).filter(|&x| x != e).collect();
        let third = |x: usize| {
            let v = mesh.edges[x].v;
            if v[0] == remove || v[0] == keep { v[1] } else { v[0] }
        };
        let (er, ek) = match (mesh.edges[others[0]].v.contains(&remove), mesh.edges[others[1]].v.contains(&remove)) {
            (true, false) => (others[0], others[1]),
            (false, true) => (others[1], others[0]),
            _ => return false,
        };
        let x = third(er);
        if third(ek) != x {
            return false;
        }
        if !mesh.edges[er].constraints.iter().all(|c| mesh.edges[ek].constraints.contains(c)) {
            return false;
        }
        let moved = mesh.edges[er].v.map(|w| if w == remove { keep } else { w });
        let flips = moved != mesh.edges[ek].v;
        replace.push((er, ek, flips));
        thirds.push(x);
    }
    // Link condition: common neighbours are exactly the facets' third vertices.
    let nk = neighbours(mesh, keep);
    let mut common: Vec<usize> = neighbours(mesh, remove).into_iter().filter(|w| nk.contains(w) && *w != keep).collect();
    common.sort_unstable();
    common.dedup();
    let mut t = thirds.clone();
    t.sort_unstable();
    t.dedup();
    if common != t {
        return false;
    }
    // Rewire: facets using a replaced edge use its replacement; edges at `remove` end at `keep`.
    for f in mesh.facets.iter_mut() {
        for oe in f.edges.iter_mut() {
            if let Some(&(_, new, flips)) = replace.iter().find(|(old, _, _)| *old == oe.edge) {
                *oe = OrientedEdge { edge: new, reversed: oe.reversed ^ flips };
            }
        }
    }
    for ed in mesh.edges.iter_mut() {
        for w in ed.v.iter_mut() {
            if *w == remove {
                *w = keep;
            }
        }
    }
    // Compact: drop the facets on e, the edges e and the replaced ones, the vertex.
    let dead_edges: Vec<usize> = std::iter::once(e).chain(replace.iter().map(|r| r.0)).collect();
    let vmap: Vec<Option<usize>> = {
        let mut k = 0;
        (0..mesh.vertices.len()).map(|i| (i != remove).then(|| { k += 1; k - 1 })).collect()
    };
    let emap: Vec<Option<usize>> = {
        let mut k = 0;
        (0..mesh.edges.len()).map(|i| (!dead_edges.contains(&i)).then(|| { k += 1; k - 1 })).collect()
    };
    let fmap: Vec<Option<usize>> = {
        let mut k = 0;
        (0..mesh.facets.len()).map(|i| (!fs.contains(&i)).then(|| { k += 1; k - 1 })).collect()
    };
    mesh.vertices.remove(remove);
    let edges = std::mem::take(&mut mesh.edges);
    mesh.edges = edges
        .into_iter()
        .enumerate()
        .filter(|(i, _)| emap[*i].is_some())
        .map(|(_, mut ed)| {
            ed.v = ed.v.map(|w| vmap[w].expect("no edge ends at the removed vertex"));
            ed
        })
        .collect();
    let facets = std::mem::take(&mut mesh.facets);
    mesh.facets = facets
        .into_iter()
        .enumerate()
        .filter(|(i, _)| fmap[*i].is_some())
        .map(|(_, mut f)| {
            for oe in f.edges.iter_mut() {
                oe.edge = emap[oe.edge].expect("no facet uses a removed edge");
            }
            f
        })
        .collect();
    for body in mesh.bodies.iter_mut() {
        body.facets = body.facets.iter().filter_map(|&(f, r)| fmap[f].map(|g| (g, r))).collect();
    }
    true
}

/// Merges every free vertex (on no sphere of `spheres`) whose distance
/// from one of those spheres is below `tol` (inside counts) into its
/// nearest neighbour on that sphere's constraint, where [`collapse`]
/// allows it. `spheres`: (constraint number, centre, radius). Returns the
/// number of merges.
pub fn squeeze(mesh: &mut Mesh, spheres: &[(usize, nalgebra::Point3<f64>, f64)], tol: f64) -> usize {
    let mut merges = 0;
    loop {
        let mut done = None;
        'search: for v in 0..mesh.vertices.len() {
            let (pos, on_sphere) = (mesh.vertices[v].pos, mesh.vertices[v].constraints.iter().any(|c| spheres.iter().any(|s| s.0 == *c)));
            if on_sphere {
                continue;
            }
            for &(cid, centre, r) in spheres {
                if (pos - centre).norm() - r >= tol {
                    continue;
                }
                let mut best: Option<(f64, usize)> = None;
                for (ei, ed) in mesh.edges.iter().enumerate() {
                    if !ed.v.contains(&v) {
                        continue;
                    }
                    let w = if ed.v[0] == v { ed.v[1] } else { ed.v[0] };
                    if mesh.vertices[w].constraints.contains(&cid) {
                        let d = (mesh.vertices[w].pos - pos).norm();
                        if best.is_none_or(|(bd, _)| d < bd) {
                            best = Some((d, ei));
                        }
                    }
                }
                if let Some((_, ei)) = best
                    && collapse(mesh, ei, v)
                {
                    done = Some(());
                    break 'search;
                }
            }
        }
        match done {
            Some(()) => merges += 1,
            None => return merges,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Vertex;
    use nalgebra::Point3;

    /// A mesh from triangles (vertex triples, counter-clockwise), edges
    /// oriented as first used; vertices and edges with y = 0 on constraint 3.
    fn grid() -> Mesh {
        let n = 4;
        let vertices: Vec<Vertex> = (0..n * n)
            .map(|k| {
                let (i, j) = (k % n, k / n);
                Vertex { id: k + 1, pos: Point3::new(i as f64, j as f64, 0.0), constraints: if j == 0 { vec![3] } else { vec![] }, fixed: false }
            })
            .collect();
        let mut tris = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let v = |a: usize, b: usize| b * n + a;
                tris.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                tris.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
        Mesh::from_triangles(vertices, &tris)
    }

    /// The free vertex (1, 0.01) next to the "contact line" y = 0 merges into
    /// (1, 0): one vertex and two facets fewer, every facet still a closed,
    /// counter-clockwise triangle, the covered area unchanged, the line's
    /// edges kept; a vertex on the line is never the one removed.
    #[test]
    fn a_squeezed_vertex_merges_into_the_contact_line() {
        let mut m = grid();
        m.vertices[5].pos.y = 0.01; // (1, 1) pulled down onto the line
        let (nv, nf, ne) = (m.vertices.len(), m.facets.len(), m.edges.len());
        let line_edges = m.edges_on_constraint(3).len();
        let spheres = [(3usize, Point3::new(1.0, -1e6, 0.0), 1e6)]; // the "sphere" y = 0, nearly flat
        assert_eq!(squeeze(&mut m, &spheres, 0.05), 1);
        assert_eq!((m.vertices.len(), m.facets.len(), m.edges.len()), (nv - 1, nf - 2, ne - 3));
        assert_eq!(m.edges_on_constraint(3).len(), line_edges);
        let mut area = 0.0;
        for f in 0..m.facets.len() {
            let ends: Vec<[usize; 2]> = m.facets[f].edges.iter().map(|&oe| m.oriented_ends(oe)).collect();
            for k in 0..3 {
                assert_eq!(ends[k][1], ends[(k + 1) % 3][0], "facet {f} is not a loop: {ends:?}");
            }
            let z = m.facet_vector_area(f).z;
            assert!(z > 0.0, "facet {f} folded over");
            area += z;
        }
        assert!((area - 9.0).abs() < 1e-12, "area {area}");
        // nothing left to squeeze, and a contact vertex is never removed
        assert_eq!(squeeze(&mut m, &spheres, 0.05), 0);
        let e = m.edges.iter().position(|e| e.constraints.contains(&3)).unwrap();
        let w = m.edges[e].v[0];
        let before = m.vertices.len();
        let on_line = m.edges.iter().position(|x| x.v.contains(&w) && !x.constraints.contains(&3) && m.vertices[if x.v[0] == w { x.v[1] } else { x.v[0] }].constraints.is_empty()).unwrap();
        assert!(!collapse(&mut m, on_line, w), "a contact vertex merged into a free one");
        assert_eq!(m.vertices.len(), before);
    }
}
