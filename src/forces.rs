//! Forces on beads recomputed from the contact lines of a mesh (line force plus
//! pressure force, paper section II.B), reassembly over mirror images, and the
//! decomposition into pair forces F_ij (paper appendix).
//!
//! Conventions (gamma = 1): a contact line is a set of straight segments on a
//! bead's sphere, each oriented so that the wetted cap is on its left seen from
//! outside the bead. For a segment with unit tangent t and outward sphere
//! normal N_s (at the segment midpoint), n_s = t x N_s is the outward co-normal
//! of the wetted cap, and the liquid-vapour surface pulls on the bead with
//! m = N_s sin(theta0) - n_s cos(theta0) per unit length. The liquid pressure
//! pushes on the wetted cap with -P * integral of N_s dA, which only depends
//! on the cap's boundary: -P * (1/2) * loop sum of (a - c) x (b - c), exact for
//! the contact polygon (P = p_liquid - p_vapour, so a concave bridge, P < 0,
//! pulls the bead towards the liquid).
//!
//! Pair forces: F_i = sum_j F_ij n_ij with n_ij the unit vector from bead i to
//! bead j and F_ij = F_ji, attractive positive (fitted by least squares for
//! three beads).

use nalgebra::{Matrix3, Point3, Vector3};

use crate::error::{Result, TrimerError};
use crate::mesh::Mesh;
use crate::scene::Bead;

/// One contact-line segment on bead `bead` (index into the bead list), from
/// `a` to `b`, oriented so the wetted cap is on its left seen from outside the
/// bead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactEdge {
    /// Index of the bead whose sphere the segment lies on.
    pub bead: usize,
    /// Start point.
    pub a: Point3<f64>,
    /// End point.
    pub b: Point3<f64>,
}

impl ContactEdge {
    /// The same segment run the other way.
    pub fn reversed(self) -> ContactEdge {
        ContactEdge { bead: self.bead, a: self.b, b: self.a }
    }
}

fn mesh_error(what: String) -> TrimerError {
    TrimerError::Parse { what, log_tail: "(contact-line extraction from the dumped mesh)".into() }
}

/// The contact-line segments of a mesh: the edges on each level-set
/// constraint `c` of `constraint_to_bead` (pairs `(c, bead index)`), oriented
/// with the wetted cap on their left seen from outside the bead.
///
/// The orientation comes from the one free-surface facet adjacent to the edge.
/// If that facet belongs to a body, it is topological: the body's facets are
/// oriented outwards, and the wetted cap closes the body, so the facet (as the
/// body uses it) runs the edge with the cap on its left. A facet in no body
/// falls back to geometry: for theta0 < 90 deg the liquid surface overhangs the
/// wetted side, so the facet's third vertex lies on the cap side.
///
/// Errors: a bead index out of range, a constraint with no edges, or a
/// contact edge not bounding exactly one facet.
pub fn contact_edges(mesh: &Mesh, constraint_to_bead: &[(usize, usize)], beads: &[Bead]) -> Result<Vec<ContactEdge>> {
    // Orientation of each facet as its body uses it (None: in no body).
    let mut body_reversed: Vec<Option<bool>> = vec![None; mesh.facets.len()];
    for b in &mesh.bodies {
        for &(f, rev) in &b.facets {
            body_reversed[f].get_or_insert(rev);
        }
    }
    let incidence = mesh.edge_facets();
    let mut out = Vec::new();
    for &(c, bead) in constraint_to_bead {
        let sphere = beads.get(bead).ok_or_else(|| {
            TrimerError::invalid("contact constraint bead", bead, format!("a bead index below {}", beads.len()))
        })?;
        let edges = mesh.edges_on_constraint(c);
        if edges.is_empty() {
            return Err(mesh_error(format!("constraint {c} (bead {}) has no contact-line edges in the mesh", bead + 1)));
        }
        for e in edges {
            let [ia, ib] = mesh.edges[e].v;
            let (a, b) = (mesh.vertices[ia].pos, mesh.vertices[ib].pos);
            let uses = &incidence[e];
            if uses.len() != 1 {
                return Err(mesh_error(format!(
                    "contact edge {} (constraint {c}) bounds {} facets, expected exactly one",
                    mesh.edges[e].id,
                    uses.len()
                )));
            }
            let (f, edge_rev_in_facet) = uses[0];
            let cap_left = match body_reversed[f] {
                // The facet runs the edge tail->head unless it uses it reversed;
                // a body using the facet reversed runs it the other way again.
                Some(rev) => edge_rev_in_facet == rev,
                None => {
                    let third = mesh
                        .facet_vertices(f)
                        .into_iter()
                        .find(|&v| v != ia && v != ib)
                        .ok_or_else(|| mesh_error(format!("facet {} is degenerate", mesh.facets[f].id)))?;
                    let w = mesh.vertices[third].pos;
                    let mid = Point3::from((a.coords + b.coords) * 0.5);
                    let normal = (mid - sphere.center).normalize();
                    let left = normal.cross(&(b - a));
                    (w - mid).dot(&left) > 0.0
                }
            };
            let ce = ContactEdge { bead, a, b };
            out.push(if cap_left { ce } else { ce.reversed() });
        }
    }
    Ok(out)
}

/// A mirror plane n . x = d (n need not be normalised).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mirror {
    /// Plane normal.
    pub n: Vector3<f64>,
    /// Offset: the plane is n . x = d.
    pub d: f64,
}

impl Mirror {
    /// The plane n . x = d.
    pub fn new(n: Vector3<f64>, d: f64) -> Mirror {
        Mirror { n, d }
    }
    /// The plane x = 0.
    pub fn x0() -> Mirror {
        Mirror::new(Vector3::x(), 0.0)
    }
    /// The plane y = 0.
    pub fn y0() -> Mirror {
        Mirror::new(Vector3::y(), 0.0)
    }
    /// The plane z = 0.
    pub fn z0() -> Mirror {
        Mirror::new(Vector3::z(), 0.0)
    }

    /// The reflection as an affine map x -> M x + t.
    fn affine(&self) -> Affine {
        let k = self.n.norm_squared();
        let m = Matrix3::identity() - self.n * self.n.transpose() * (2.0 / k);
        Affine { m, t: self.n * (2.0 * self.d / k) }
    }

    /// Reflects a point in the plane.
    pub fn reflect(&self, p: Point3<f64>) -> Point3<f64> {
        self.affine().apply(p)
    }
}

/// An isometry x -> m x + t of the reflection group.
#[derive(Clone, Copy, Debug)]
struct Affine {
    m: Matrix3<f64>,
    t: Vector3<f64>,
}

impl Affine {
    fn identity() -> Affine {
        Affine { m: Matrix3::identity(), t: Vector3::zeros() }
    }
    fn apply(&self, p: Point3<f64>) -> Point3<f64> {
        Point3::from(self.m * p.coords + self.t)
    }
    /// self after other.
    fn compose(&self, other: &Affine) -> Affine {
        Affine { m: self.m * other.m, t: self.m * other.t + self.t }
    }
    fn close_to(&self, o: &Affine) -> bool {
        (self.m - o.m).abs().max() < 1e-9 && (self.t - o.t).abs().max() < 1e-9
    }
    fn orientation_reversing(&self) -> bool {
        self.m.determinant() < 0.0
    }
}

/// Largest reflection group [`reassemble`] accepts (mirror planes at angles
/// that are not pi/k generate infinite groups).
pub const MAX_GROUP_ORDER: usize = 48;

/// Rebuilds the whole contact lines from those of the modelled part: applies
/// every element of the group generated by the reflections in `mirrors` (the
/// identity included) to every segment. The image of a segment on bead i lies
/// on the bead whose centre is the image of bead i's centre; an odd number of
/// reflections reverses the segment so the wetted cap stays on its left.
///
/// Errors: a mirror that maps a bead centre to no bead centre (not a symmetry
/// of the scene), a zero normal, or a group larger than [`MAX_GROUP_ORDER`].
pub fn reassemble(edges: &[ContactEdge], mirrors: &[Mirror], beads: &[Bead]) -> Result<Vec<ContactEdge>> {
    for m in mirrors {
        if !(m.n.norm() > 0.0 && m.n.iter().all(|x| x.is_finite()) && m.d.is_finite()) {
            return Err(TrimerError::invalid("mirror plane", format!("{:?}", m), "a finite plane with a non-zero normal"));
        }
    }
    let gens: Vec<Affine> = mirrors.iter().map(Mirror::affine).collect();
    let mut group = vec![Affine::identity()];
    let mut k = 0;
    while k < group.len() {
        for g in &gens {
            let h = g.compose(&group[k]);
            if !group.iter().any(|x| x.close_to(&h)) {
                if group.len() >= MAX_GROUP_ORDER {
                    return Err(TrimerError::invalid(
                        "mirror planes",
                        format!("{} planes", mirrors.len()),
                        format!("planes generating a finite reflection group of order <= {MAX_GROUP_ORDER}"),
                    ));
                }
                group.push(h);
            }
        }
        k += 1;
    }
    // Bead permutation of each group element.
    let scale = beads.iter().map(|b| b.radius).fold(1.0, f64::max);
    let mut perms = Vec::with_capacity(group.len());
    for g in &group {
        let mut perm = Vec::with_capacity(beads.len());
        for (i, b) in beads.iter().enumerate() {
            let img = g.apply(b.center);
            let j = beads
                .iter()
                .position(|o| (o.center - img).norm() < 1e-9 * scale && (o.radius - b.radius).abs() < 1e-12 * scale)
                .ok_or_else(|| {
                    TrimerError::invalid(
                        "mirror planes",
                        format!("image of bead {} at {:?}", i + 1, img.coords.as_slice()),
                        "planes that map every bead onto a bead (a symmetry of the scene)",
                    )
                })?;
            perm.push(j);
        }
        perms.push(perm);
    }
    let mut out = Vec::with_capacity(edges.len() * group.len());
    for (g, perm) in group.iter().zip(&perms) {
        for e in edges {
            let bead = *perm.get(e.bead).ok_or_else(|| {
                TrimerError::invalid("contact edge bead", e.bead, format!("a bead index below {}", beads.len()))
            })?;
            let img = ContactEdge { bead, a: g.apply(e.a), b: g.apply(e.b) };
            out.push(if g.orientation_reversing() { img.reversed() } else { img });
        }
    }
    Ok(out)
}

/// Line force on a bead from one contact segment: |b - a| times
/// (N_s sin(theta0) - n_s cos(theta0)), with N_s at the segment midpoint.
fn segment_line_force(e: &ContactEdge, centre: Point3<f64>, sin_t: f64, cos_t: f64) -> (Vector3<f64>, Point3<f64>) {
    let d = e.b - e.a;
    let len = d.norm();
    let mid = Point3::from((e.a.coords + e.b.coords) * 0.5);
    if len == 0.0 {
        return (Vector3::zeros(), mid);
    }
    let t = d / len;
    let normal = (mid - centre).normalize();
    let co_normal = t.cross(&normal);
    ((normal * sin_t - co_normal * cos_t) * len, mid)
}

/// The line-force part of [`bead_forces`], per bead.
pub fn line_forces(edges: &[ContactEdge], beads: &[Bead], theta0_rad: f64) -> Vec<Vector3<f64>> {
    let (s, c) = theta0_rad.sin_cos();
    let mut out = vec![Vector3::zeros(); beads.len()];
    for e in edges {
        if let Some(b) = beads.get(e.bead) {
            out[e.bead] += segment_line_force(e, b.center, s, c).0;
        }
    }
    out
}

/// Vector area of each bead's wetted region, (1/2) * sum over its contact
/// segments of (a - c) x (b - c): exact for closed contact polygons (and then
/// independent of the centre c).
pub fn wetted_vector_areas(edges: &[ContactEdge], beads: &[Bead]) -> Vec<Vector3<f64>> {
    let mut out = vec![Vector3::zeros(); beads.len()];
    for e in edges {
        if let Some(b) = beads.get(e.bead) {
            out[e.bead] += 0.5 * (e.a - b.center).cross(&(e.b - b.center));
        }
    }
    out
}

/// The total force on each bead (gamma = 1): line force plus pressure force
/// -P times the wetted vector area. `edges` must be whole contact lines
/// (reassembled over mirror images; see [`check_closed`]). Segments naming a
/// bead outside `beads` are ignored.
pub fn bead_forces(edges: &[ContactEdge], beads: &[Bead], theta0_rad: f64, pressure: f64) -> Vec<Vector3<f64>> {
    line_forces(edges, beads, theta0_rad)
        .into_iter()
        .zip(wetted_vector_areas(edges, beads))
        .map(|(l, a)| l - a * pressure)
        .collect()
}

/// Torque on each bead about its own centre from the line force (the pressure
/// force on a sphere is radial, so it has none). Zero for an axisymmetric
/// contact line; a discretisation check otherwise.
pub fn bead_torques(edges: &[ContactEdge], beads: &[Bead], theta0_rad: f64) -> Vec<Vector3<f64>> {
    let (s, c) = theta0_rad.sin_cos();
    let mut out = vec![Vector3::zeros(); beads.len()];
    for e in edges {
        if let Some(b) = beads.get(e.bead) {
            let (f, mid) = segment_line_force(e, b.center, s, c);
            out[e.bead] += (mid - b.center).cross(&f);
        }
    }
    out
}

/// Sum of the bead forces. The liquid exerts no net force on the beads at
/// equilibrium, so its size measures the discretisation error.
pub fn net_force(forces: &[Vector3<f64>]) -> Vector3<f64> {
    forces.iter().sum()
}

/// Checks that every bead's segments form closed loops: each segment end is
/// the start of exactly one other segment of the same bead (within `tol`).
/// Contact lines cut by mirror planes are open until [`reassemble`]d.
pub fn check_closed(edges: &[ContactEdge], tol: f64) -> Result<()> {
    let key = |p: &Point3<f64>| [p.x, p.y, p.z];
    for (i, e) in edges.iter().enumerate() {
        let next = edges
            .iter()
            .enumerate()
            .filter(|(j, o)| *j != i && o.bead == e.bead && (o.a - e.b).norm() <= tol)
            .count();
        if next != 1 {
            return Err(mesh_error(format!(
                "contact line of bead {} is not a closed loop at {:?} ({next} continuations; reassemble mirror images first)",
                e.bead + 1,
                key(&e.b)
            )));
        }
    }
    Ok(())
}

/// Pair forces of the appendix, attractive positive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairForces {
    /// F_12 (beads 1 and 2 of the paper: indices 0 and 1).
    pub f12: f64,
    /// F_13 (None for two beads).
    pub f13: Option<f64>,
    /// F_23 (None for two beads).
    pub f23: Option<f64>,
    /// Norm of the least-squares residual, sqrt(sum_i |F_i - sum_j F_ij n_ij|^2):
    /// zero for forces that are exactly pairwise (it contains the net force and
    /// the out-of-plane part).
    pub residual: f64,
    /// Norm of the force components the pair model cannot carry: out of the
    /// plane of the three centres, or (two beads) off the line of centres.
    pub out_of_plane: f64,
}

fn unit(beads: &[Bead], i: usize, j: usize) -> Vector3<f64> {
    (beads[j].center - beads[i].center).normalize()
}

/// Decomposes bead forces into pair forces F_i = sum_j F_ij n_ij (n_ij the
/// unit vector from bead i to bead j, F_ij = F_ji, attractive positive).
/// Two beads: F12 = F_1 . n_12 (force on bead 1 along the line of centres).
/// Three beads: least squares over all nine components.
///
/// Errors: a bead count other than 2 or 3, a force count that differs from
/// it, coincident centres, or three collinear centres (then F_13 is not
/// determined).
pub fn decompose(beads: &[Bead], forces: &[Vector3<f64>]) -> Result<PairForces> {
    if forces.len() != beads.len() {
        return Err(TrimerError::invalid("forces", forces.len(), format!("one force per bead ({})", beads.len())));
    }
    for i in 0..beads.len() {
        for j in 0..i {
            if (beads[i].center - beads[j].center).norm() < 1e-12 {
                return Err(TrimerError::invalid("beads", format!("{} and {}", j + 1, i + 1), "distinct centres"));
            }
        }
    }
    match beads.len() {
        2 => {
            let n = unit(beads, 0, 1);
            let f12 = forces[0].dot(&n);
            let r1 = forces[0] - n * f12;
            let r2 = forces[1] + n * f12;
            let perp = |f: &Vector3<f64>| f - n * f.dot(&n);
            Ok(PairForces {
                f12,
                f13: None,
                f23: None,
                residual: (r1.norm_squared() + r2.norm_squared()).sqrt(),
                out_of_plane: (perp(&forces[0]).norm_squared() + perp(&forces[1]).norm_squared()).sqrt(),
            })
        }
        3 => {
            let (n12, n13, n23) = (unit(beads, 0, 1), unit(beads, 0, 2), unit(beads, 1, 2));
            let plane = n12.cross(&n13);
            if plane.norm() < 1e-9 {
                return Err(TrimerError::invalid("beads", "collinear centres", "three non-collinear bead centres"));
            }
            let plane = plane.normalize();
            // Columns: unknowns F12, F13, F23; rows: bead 1, 2, 3 (3 components each).
            let a = nalgebra::SMatrix::<f64, 9, 3>::from_fn(|r, c| {
                let (bead, k) = (r / 3, r % 3);
                let v = match (bead, c) {
                    (0, 0) => n12,
                    (0, 1) => n13,
                    (1, 0) => -n12,
                    (1, 2) => n23,
                    (2, 1) => -n13,
                    (2, 2) => -n23,
                    _ => Vector3::zeros(),
                };
                v[k]
            });
            let b = nalgebra::SVector::<f64, 9>::from_fn(|r, _| forces[r / 3][r % 3]);
            let ata = a.transpose() * a;
            let atb = a.transpose() * b;
            let x = ata
                .cholesky()
                .map(|ch| ch.solve(&atb))
                .ok_or_else(|| TrimerError::invalid("beads", "degenerate triangle", "three non-collinear bead centres"))?;
            let residual = (a * x - b).norm();
            let out = forces.iter().map(|f| f.dot(&plane).powi(2)).sum::<f64>().sqrt();
            Ok(PairForces { f12: x[0], f13: Some(x[1]), f23: Some(x[2]), residual, out_of_plane: out })
        }
        n => Err(TrimerError::invalid("beads", n, "2 or 3 beads")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirror_reflects() {
        let m = Mirror::new(Vector3::new(0.0, 2.0, 0.0), 1.0); // y = 0.5
        let p = m.reflect(Point3::new(1.0, 2.0, 3.0));
        assert!((p - Point3::new(1.0, -1.0, 3.0)).norm() < 1e-15);
    }

    #[test]
    fn group_of_three_orthogonal_planes_has_eight_elements() {
        let beads = [Bead { center: Point3::origin(), radius: 1.0 }];
        let e = ContactEdge { bead: 0, a: Point3::new(0.1, 0.2, 0.97), b: Point3::new(0.2, 0.1, 0.97) };
        let out = reassemble(&[e], &[Mirror::x0(), Mirror::y0(), Mirror::z0()], &beads).unwrap();
        assert_eq!(out.len(), 8);
        // Planes at 45 degrees generate the dihedral group of order 8 too.
        let diag = Mirror::new(Vector3::new(1.0, -1.0, 0.0), 0.0);
        assert_eq!(reassemble(&[e], &[Mirror::x0(), diag], &beads).unwrap().len(), 8);
        // A plane that is not a symmetry of the beads is an error.
        assert!(reassemble(&[e], &[Mirror::new(Vector3::x(), 0.3)], &beads).is_err());
    }
}
