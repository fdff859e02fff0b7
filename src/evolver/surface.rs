//! Generation of Surface Evolver datafiles (.fe) and command scripts (.cmd) for
//! each bead geometry, from the templates under `templates/`.
//!
//! This module owns the pieces every bead geometry shares (see the team's
//! evolver formulation):
//! - [`sphere_constraint`]: a bead's level-set constraint with the pole-based
//!   line integrals: the energy integrand for -cos(theta0) * wetted area and
//!   the content integrand that closes the body over the wetted cap, so that
//!   evolver's body volume is the true liquid volume (with `symmetric_content`);
//! - [`plane_constraint`]: a mirror plane through the origin (no energy, no
//!   content: `symmetric_content` gives radial planes zero flux);
//! - [`header`]: the datafile top section (symmetric content, parameters);
//! - [`SurfaceBuilder`] and [`write_elements`]: a triangulated start surface
//!   built in Rust (vertices with their constraints, edges oriented so every
//!   boundary edge is positive in its one facet, facets with outward normals)
//!   written as evolver's vertices/edges/faces sections.
//!
//! Output is deterministic: the same inputs give the same bytes.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use nalgebra::{Point3, Vector3};

use crate::error::{Result, TrimerError};
use crate::evolver::template::fmt_num;

/// Name of the datafile parameter holding cos(theta0) (changed by the scripts
/// during contact-angle continuation).
pub(crate) const COS_THETA_PARAM: &str = "ctheta";

/// A bead's sphere as an evolver level-set constraint.
#[derive(Clone, Debug)]
pub(crate) struct SphereConstraint {
    /// Evolver constraint number.
    pub(crate) id: usize,
    /// Datafile parameter names holding the centre coordinates (so scripts can
    /// move the bead: the energy route shifts them).
    pub(crate) center_params: [String; 3],
    /// Unit vector from the centre into the wetted cap; the integrals are
    /// singular only at the antipode -pole, which the contact line must never reach.
    pub(crate) pole: Vector3<f64>,
    pub(crate) radius: f64,
}

fn num(x: f64) -> String {
    // Short, exact forms for the common pole components keep datafiles readable.
    if x == 0.0 {
        "0".into()
    } else if x == 1.0 {
        "1".into()
    } else if x == -1.0 {
        "(-1)".into()
    } else {
        format!("({})", fmt_num(x))
    }
}

/// The constraint text of a sphere: formula, energy and content integrands.
///
/// With u = r - c and p the pole, the wetted area of the cap is the loop
/// integral of R (p x u) . dr / (R + p.u) with the cap on the left seen from
/// outside the bead; the energy integrand is -ctheta times that. The content
/// of the cap face of the body (symmetric content, outward normal -u/R) is
/// -(1/3) [ (1/R) c . (1/2) loop u x du + R A_cap ], integrand
/// -(1/3) [ (c x u)/(2R) + R^2 (p x u)/(R + p.u) ]. Evolver integrates both
/// along each contact-line edge's own direction; the generators orient every
/// contact-line edge positively in its facet, and facets outward from the
/// liquid, which puts the cap on the left (checked against the start
/// surface's independently computed volume and energy in tests).
pub(crate) fn sphere_constraint(s: &SphereConstraint) -> String {
    let [cx, cy, cz] = &s.center_params;
    let r = fmt_num(s.radius);
    let u = [format!("(x-{cx})"), format!("(y-{cy})"), format!("(z-{cz})")];
    let p: Vec<String> = s.pole.iter().map(|&v| num(v)).collect();
    let c = [cx.clone(), cy.clone(), cz.clone()];
    // cross product of symbolic 3-vectors, dropping zero factors
    let mul = |a: &str, b: &str| -> Option<String> {
        if a == "0" || b == "0" {
            None
        } else if a == "1" {
            Some(b.to_string())
        } else {
            Some(format!("{a}*{b}"))
        }
    };
    let sub = |a: Option<String>, b: Option<String>| -> String {
        match (a, b) {
            (None, None) => "0".into(),
            (Some(a), None) => a,
            (None, Some(b)) => format!("(-{b})"),
            (Some(a), Some(b)) => format!("({a} - {b})"),
        }
    };
    let cross = |a: &[String], b: &[String]| -> [String; 3] {
        [
            sub(mul(&a[1], &b[2]), mul(&a[2], &b[1])),
            sub(mul(&a[2], &b[0]), mul(&a[0], &b[2])),
            sub(mul(&a[0], &b[1]), mul(&a[1], &b[0])),
        ]
    };
    let pxu = cross(&p, &u);
    let cxu = cross(&c, &u);
    let pdotu: Vec<String> = (0..3).filter_map(|i| mul(&p[i], &u[i])).collect();
    let denom = format!("({r} + {})", pdotu.join(" + "));
    let mut out = String::new();
    let _ = writeln!(out, "constraint {}  // sphere of a bead, pole {:?}", s.id, [s.pole.x, s.pole.y, s.pole.z]);
    let _ = writeln!(out, "formula: (x-{cx})^2 + (y-{cy})^2 + (z-{cz})^2 = {r}^2");
    let _ = writeln!(out, "energy:");
    for (i, comp) in pxu.iter().enumerate() {
        if comp == "0" {
            let _ = writeln!(out, "e{}: 0", i + 1);
        } else {
            let _ = writeln!(out, "e{}: -{COS_THETA_PARAM}*{r}*{comp}/{denom}", i + 1);
        }
    }
    let _ = writeln!(out, "content:");
    for i in 0..3 {
        let a = if cxu[i] == "0" { None } else { Some(format!("{}/(2*{r})", cxu[i])) };
        let b = if pxu[i] == "0" { None } else { Some(format!("{r}^2*{}/{denom}", pxu[i])) };
        let body = match (a, b) {
            (None, None) => "0".to_string(),
            (Some(a), None) => format!("-({a})/3"),
            (None, Some(b)) => format!("-({b})/3"),
            (Some(a), Some(b)) => format!("-({a} + {b})/3"),
        };
        let _ = writeln!(out, "c{}: {body}", i + 1);
    }
    out
}

/// A mirror plane through the origin, `normal . r = 0`, with normal along a
/// coordinate axis (0 = x, 1 = y, 2 = z).
pub(crate) fn plane_constraint(id: usize, axis: usize) -> String {
    let name = ["x", "y", "z"][axis];
    format!("constraint {id}  // mirror plane {name} = 0\nformula: {name} = 0\n")
}

/// The datafile top section: symmetric content and the parameters (sorted by
/// name for determinism), cos(theta0) among them.
pub(crate) fn header(title: &str, params: &BTreeMap<String, f64>) -> String {
    let mut out = format!("// {title}\n// generated by trimer {}; do not edit\n\nSYMMETRIC_CONTENT\n\n", env!("CARGO_PKG_VERSION"));
    for (k, v) in params {
        let _ = writeln!(out, "PARAMETER {k} = {}", fmt_num(*v));
    }
    out
}

/// A start surface under construction: vertices with their constraint sets,
/// triangles given by vertex indices (oriented outward from the liquid).
#[derive(Clone, Debug, Default)]
pub(crate) struct SurfaceBuilder {
    pub(crate) vertices: Vec<(Point3<f64>, Vec<usize>)>,
    pub(crate) triangles: Vec<[usize; 3]>,
}

/// The elements of a start surface, ready to write.
#[derive(Clone, Debug, Default)]
pub(crate) struct Elements {
    pub(crate) vertices: Vec<(Point3<f64>, Vec<usize>)>,
    /// (tail, head, constraints)
    pub(crate) edges: Vec<(usize, usize, Vec<usize>)>,
    /// Signed 1-based edge numbers.
    pub(crate) facets: Vec<[i64; 3]>,
}

impl SurfaceBuilder {
    pub(crate) fn vertex(&mut self, p: Point3<f64>, constraints: Vec<usize>) -> usize {
        self.vertices.push((p, constraints));
        self.vertices.len() - 1
    }

    /// Adds triangle (a, b, c), flipped if needed so its normal points along
    /// `outward` (a direction away from the liquid at that facet).
    pub(crate) fn triangle(&mut self, a: usize, b: usize, c: usize, outward: Vector3<f64>) {
        let (pa, pb, pc) = (self.vertices[a].0, self.vertices[b].0, self.vertices[c].0);
        let n = (pb - pa).cross(&(pc - pa));
        if n.dot(&outward) >= 0.0 { self.triangles.push([a, b, c]) } else { self.triangles.push([a, c, b]) }
    }

    /// Builds edges: each edge takes the direction of the first facet using it,
    /// so a boundary edge (one facet) is positive in its facet; an edge carries
    /// the constraints common to both its ends. Fails if an edge is used by more
    /// than two facets or twice in the same direction (a non-orientable or
    /// inconsistently oriented surface).
    pub(crate) fn elements(&self) -> Result<Elements> {
        let mut index: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        let mut uses: Vec<u8> = Vec::new();
        let mut edges = Vec::new();
        let mut facets = Vec::new();
        for t in &self.triangles {
            let mut f = [0i64; 3];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let signed = if let Some(&e) = index.get(&(a, b)) {
                    return Err(TrimerError::invalid("start surface", format!("edge {a}-{b} (used as e{e})"), "an edge used twice in the same direction: facets are not consistently oriented"));
                } else if let Some(&e) = index.get(&(b, a)) {
                    uses[e] += 1;
                    if uses[e] > 2 {
                        return Err(TrimerError::invalid("start surface", format!("edge {a}-{b}"), "an edge shared by more than two facets"));
                    }
                    -((e + 1) as i64)
                } else {
                    let common: Vec<usize> =
                        self.vertices[a].1.iter().copied().filter(|c| self.vertices[b].1.contains(c)).collect();
                    edges.push((a, b, common));
                    uses.push(1);
                    index.insert((a, b), edges.len() - 1);
                    edges.len() as i64
                };
                f[k] = signed;
            }
            facets.push(f);
        }
        Ok(Elements { vertices: self.vertices.clone(), edges, facets })
    }
}

/// Writes the vertices, edges and faces sections (1-based numbering).
pub(crate) fn write_elements(el: &Elements) -> String {
    let cons = |c: &[usize]| -> String {
        if c.is_empty() {
            String::new()
        } else {
            let list: Vec<String> = c.iter().map(|x| x.to_string()).collect();
            format!("  constraints {}", list.join(" "))
        }
    };
    let mut out = String::from("\nvertices\n");
    for (i, (p, c)) in el.vertices.iter().enumerate() {
        let _ = writeln!(out, "{} {} {} {}{}", i + 1, fmt_num(p.x), fmt_num(p.y), fmt_num(p.z), cons(c));
    }
    out.push_str("\nedges\n");
    for (i, (a, b, c)) in el.edges.iter().enumerate() {
        let _ = writeln!(out, "{} {} {}{}", i + 1, a + 1, b + 1, cons(c));
    }
    out.push_str("\nfaces\n");
    for (i, f) in el.facets.iter().enumerate() {
        let _ = writeln!(out, "{} {} {} {}", i + 1, f[0], f[1], f[2]);
    }
    out
}

/// The bodies section for one body made of all facets, with either a target
/// volume or a fixed pressure.
pub(crate) fn write_body(n_facets: usize, volume: Option<f64>, pressure: Option<f64>) -> String {
    let list: Vec<String> = (1..=n_facets).map(|i| i.to_string()).collect();
    let mut out = String::from("\nbodies\n1");
    // wrap long lines with evolver's continuation backslash
    for (k, f) in list.iter().enumerate() {
        if k > 0 && k % 20 == 0 {
            out.push_str(" \\\n ");
        }
        out.push(' ');
        out.push_str(f);
    }
    if let Some(v) = volume {
        let _ = write!(out, " volume {}", fmt_num(v));
    }
    if let Some(p) = pressure {
        let _ = write!(out, " pressure {}", fmt_num(p));
    }
    out.push('\n');
    out
}
