//! The triangulated liquid surface: the one mesh type that evolver dumps are
//! parsed into and that Rust-side force evaluation (and a future built-in
//! minimizer) works on.
//!
//! Indices (`usize`) always point into this struct's own vectors; the evolver
//! element numbers are kept in `id` for cross-reference with logs and dumps.
//! Constraint numbers are evolver's (as declared in the datafile).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// A mesh vertex.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vertex {
    /// Evolver's vertex number.
    pub id: usize,
    /// Position.
    pub pos: Point3<f64>,
    /// Evolver constraint numbers this vertex is on.
    pub constraints: Vec<usize>,
    /// Evolver's `fixed` attribute.
    pub fixed: bool,
}

/// A straight mesh edge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// Evolver's edge number.
    pub id: usize,
    /// Tail and head, as indices into `Mesh::vertices`.
    pub v: [usize; 2],
    /// Evolver constraint numbers this edge is on.
    pub constraints: Vec<usize>,
    /// Evolver's `fixed` attribute.
    pub fixed: bool,
}

/// An edge used with an orientation (evolver writes `-7` for edge 7 reversed).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct OrientedEdge {
    /// Index into `Mesh::edges`.
    pub edge: usize,
    pub reversed: bool,
}

/// A facet (a triangle in every mesh [`crate::evolver::dump::parse_dump`] returns).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Facet {
    /// Evolver's facet number.
    pub id: usize,
    /// The boundary loop, oriented (normal by the right-hand rule).
    pub edges: Vec<OrientedEdge>,
    /// Evolver constraint numbers this facet is on.
    pub constraints: Vec<usize>,
}

/// A body (a volume of liquid) bounded by oriented facets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// Evolver's body number.
    pub id: usize,
    /// Facets bounding the body: (index into `Mesh::facets`, reversed?).
    pub facets: Vec<(usize, bool)>,
    /// Target volume (volume control), if the dump has one.
    pub target_volume: Option<f64>,
    /// Actual volume as evolver reported it in the dump, if present.
    pub volume: Option<f64>,
    /// Fixed pressure (pressure control) or the Lagrange multiplier, if present.
    pub pressure: Option<f64>,
}

/// A triangulated surface with its bodies.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    /// All vertices.
    pub vertices: Vec<Vertex>,
    /// All edges (ends index `vertices`).
    pub edges: Vec<Edge>,
    /// All facets (edges index `edges`).
    pub facets: Vec<Facet>,
    /// All bodies (facets index `facets`).
    pub bodies: Vec<Body>,
}

impl Mesh {
    /// A one-body mesh from `vertices` and triangles (vertex index triples,
    /// in loop order), for unit tests: edges numbered and oriented as first
    /// used, each on the constraints both its vertices share; facets and
    /// edges on no constraint, the body bounded by every facet unreversed.
    #[cfg(test)]
    pub(crate) fn from_triangles(vertices: Vec<Vertex>, tris: &[[usize; 3]]) -> Mesh {
        let mut edges: Vec<Edge> = Vec::new();
        let mut facets = Vec::new();
        for (f, t) in tris.iter().enumerate() {
            let mut oes = Vec::new();
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let oe = match edges.iter().position(|e| e.v == [a, b] || e.v == [b, a]) {
                    Some(x) => OrientedEdge { edge: x, reversed: edges[x].v == [b, a] },
                    None => {
                        let shared = vertices[a].constraints.iter().filter(|c| vertices[b].constraints.contains(c)).copied().collect();
                        edges.push(Edge { id: edges.len() + 1, v: [a, b], constraints: shared, fixed: false });
                        OrientedEdge { edge: edges.len() - 1, reversed: false }
                    }
                };
                oes.push(oe);
            }
            facets.push(Facet { id: f + 1, edges: oes, constraints: vec![] });
        }
        let body = Body { id: 1, facets: (0..facets.len()).map(|f| (f, false)).collect(), target_volume: None, volume: None, pressure: None };
        Mesh { vertices, edges, facets, bodies: vec![body] }
    }

    /// Tail and head vertex indices of an oriented edge.
    pub(crate) fn oriented_ends(&self, oe: OrientedEdge) -> [usize; 2] {
        let [a, b] = self.edges[oe.edge].v;
        if oe.reversed { [b, a] } else { [a, b] }
    }

    /// The three vertex indices of a triangular facet, in loop order.
    ///
    /// Panics if the facet is not a triangle; meshes from
    /// [`crate::evolver::dump::parse_dump`] are always triangulated.
    pub fn facet_vertices(&self, f: usize) -> [usize; 3] {
        let e = &self.facets[f].edges;
        assert!(e.len() == 3, "facet {} is not a triangle", self.facets[f].id);
        [self.oriented_ends(e[0])[0], self.oriented_ends(e[1])[0], self.oriented_ends(e[2])[0]]
    }

    /// Vector area (normal times area) of facet `f`.
    pub(crate) fn facet_vector_area(&self, f: usize) -> Vector3<f64> {
        let [a, b, c] = self.facet_vertices(f).map(|i| self.vertices[i].pos);
        0.5 * (b - a).cross(&(c - a))
    }

    /// Total area of all facets.
    pub fn area(&self) -> f64 {
        (0..self.facets.len()).map(|f| self.facet_vector_area(f).norm()).sum()
    }

    /// Indices of edges that carry evolver constraint `c`.
    pub fn edges_on_constraint(&self, c: usize) -> Vec<usize> {
        (0..self.edges.len()).filter(|&e| self.edges[e].constraints.contains(&c)).collect()
    }

    /// Indices of vertices that carry evolver constraint `c`.
    pub fn vertices_on_constraint(&self, c: usize) -> Vec<usize> {
        (0..self.vertices.len()).filter(|&v| self.vertices[v].constraints.contains(&c)).collect()
    }

    /// Index of the vertex with evolver number `id`.
    pub fn vertex_by_id(&self, id: usize) -> Option<usize> {
        self.vertices.iter().position(|v| v.id == id)
    }

    /// Outward vector area of body `b`'s facets (each facet oriented as the
    /// body uses it). Zero for a closed body.
    pub fn body_vector_area(&self, b: usize) -> Vector3<f64> {
        self.bodies[b]
            .facets
            .iter()
            .map(|&(f, rev)| if rev { -self.facet_vector_area(f) } else { self.facet_vector_area(f) })
            .sum()
    }

    /// The flux part of body `b`'s volume: (1/3) sum over its facets of
    /// r . n dA (exact for flat triangles: det(a, b, c) / 6 each). For a closed
    /// body this is its volume; for a body closed by constraint content
    /// integrals (wetted caps) or mirror planes, those contributions are missing.
    pub fn body_facet_volume(&self, b: usize) -> f64 {
        self.bodies[b]
            .facets
            .iter()
            .map(|&(f, rev)| {
                let [p, q, r] = self.facet_vertices(f).map(|i| self.vertices[i].pos.coords);
                let v = p.dot(&q.cross(&r)) / 6.0;
                if rev { -v } else { v }
            })
            .sum()
    }

    /// Edges that bound exactly one facet (the boundary of an open surface,
    /// e.g. contact lines and mirror-plane cuts).
    pub fn boundary_edges(&self) -> Vec<usize> {
        let mut count = vec![0usize; self.edges.len()];
        for f in &self.facets {
            for oe in &f.edges {
                count[oe.edge] += 1;
            }
        }
        (0..self.edges.len()).filter(|&e| count[e] == 1).collect()
    }

    /// For every edge, the facets using it, with the orientation they use it in
    /// (`reversed` true if the facet runs the edge head to tail).
    pub fn edge_facets(&self) -> Vec<Vec<(usize, bool)>> {
        let mut out = vec![Vec::new(); self.edges.len()];
        for (fi, f) in self.facets.iter().enumerate() {
            for oe in &f.edges {
                out[oe.edge].push((fi, oe.reversed));
            }
        }
        out
    }
}
