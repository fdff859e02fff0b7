//! The triangulated liquid surface: the one mesh type that evolver dumps are
//! parsed into and that Rust-side force evaluation (and a future built-in
//! minimizer) works on.
//!
//! Indices (`usize`) always point into this struct's own vectors; the evolver
//! element numbers are kept in `id` for cross-reference with logs and dumps.
//! Constraint numbers are evolver's (as declared in the datafile).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vertex {
    /// Evolver's vertex number.
    pub id: usize,
    pub pos: Point3<f64>,
    /// Evolver constraint numbers this vertex is on.
    pub constraints: Vec<usize>,
    pub fixed: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    pub id: usize,
    /// Tail and head, as indices into `Mesh::vertices`.
    pub v: [usize; 2],
    pub constraints: Vec<usize>,
    pub fixed: bool,
}

/// An edge used with an orientation (evolver writes `-7` for edge 7 reversed).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct OrientedEdge {
    /// Index into `Mesh::edges`.
    pub edge: usize,
    pub reversed: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Facet {
    pub id: usize,
    /// The boundary loop, oriented (normal by the right-hand rule).
    pub edges: Vec<OrientedEdge>,
    pub constraints: Vec<usize>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Body {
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

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    pub vertices: Vec<Vertex>,
    pub edges: Vec<Edge>,
    pub facets: Vec<Facet>,
    pub bodies: Vec<Body>,
}

impl Mesh {
    /// Tail and head vertex indices of an oriented edge.
    pub fn oriented_ends(&self, oe: OrientedEdge) -> [usize; 2] {
        let [a, b] = self.edges[oe.edge].v;
        if oe.reversed { [b, a] } else { [a, b] }
    }

    /// The three vertex indices of a triangular facet, in loop order.
    pub fn facet_vertices(&self, f: usize) -> [usize; 3] {
        let e = &self.facets[f].edges;
        assert!(e.len() == 3, "facet {} is not a triangle", self.facets[f].id);
        [self.oriented_ends(e[0])[0], self.oriented_ends(e[1])[0], self.oriented_ends(e[2])[0]]
    }

    /// Vector area (normal times area) of facet `f`.
    pub fn facet_vector_area(&self, f: usize) -> Vector3<f64> {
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
}
