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
//!
//! A second, independent route: the force transmitted across a plane that
//! cuts only liquid ([`mirror_cut_force`], [`plane_cut_force`]), gamma * L - P * A
//! for a mirror mid-plane. Measured on a real evolver bridge (s = 0, V = 0.05,
//! theta0 = 5 deg, 1/8 model; exact F12 = 5.14645; tests/forces.rs):
//!
//! | level | facets (1/8) | contact line F12 | neck (mid-plane) F12 | virtual work F12 |
//! |---|---|---|---|---|
//! | 1 | 48 | -4.85e-2 | -1.88e-2 | -1.54e-2 |
//! | 2 | 192 | -1.71e-2 | -5.42e-3 | -3.97e-3 |
//! | 3 | 768 | -5.61e-3 | -1.57e-3 | -1.03e-3 |
//!
//! The neck is about 3.5x closer than the contact line at every level
//! (Richardson over levels 2-3: -2.9e-4), and a parallel cut at x = 0.03
//! agrees with it to 1e-4. A third route, [`virtual_work_forces`], is the
//! exact derivative of the discrete energy for a rigid move of a bead with its
//! contact vertices (the energy route dE/ds from one dump, no extra runs): it
//! converges 3.9x per level (Richardson: -5e-5). The bridge driver's
//! finite-difference energy route on the same meshes gave -4.7e-3 and -1.4e-3
//! at levels 2 and 3.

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
    pub(crate) fn reversed(self) -> ContactEdge {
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
    pub(crate) n: Vector3<f64>,
    /// Offset: the plane is n . x = d.
    pub(crate) d: f64,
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

    /// Reflects a point in the plane (the tests' check of [`Mirror::affine`]).
    #[cfg(test)]
    pub(crate) fn reflect(&self, p: Point3<f64>) -> Point3<f64> {
        self.affine().apply(p)
    }
}

/// An isometry x -> m x + t of the reflection group.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Affine {
    m: Matrix3<f64>,
    t: Vector3<f64>,
}

impl Affine {
    fn identity() -> Affine {
        Affine { m: Matrix3::identity(), t: Vector3::zeros() }
    }
    pub(crate) fn apply(&self, p: Point3<f64>) -> Point3<f64> {
        Point3::from(self.m * p.coords + self.t)
    }
    /// self after other.
    fn compose(&self, other: &Affine) -> Affine {
        Affine { m: self.m * other.m, t: self.m * other.t + self.t }
    }
    fn close_to(&self, o: &Affine) -> bool {
        (self.m - o.m).abs().max() < 1e-9 && (self.t - o.t).abs().max() < 1e-9
    }
    pub(crate) fn orientation_reversing(&self) -> bool {
        self.m.determinant() < 0.0
    }
}

/// Largest reflection group [`reassemble`] accepts (mirror planes at angles
/// that are not pi/k generate infinite groups).
pub(crate) const MAX_GROUP_ORDER: usize = 48;

/// The finite group generated by reflections in `mirrors` (identity first).
pub(crate) fn reflection_group(mirrors: &[Mirror]) -> Result<Vec<Affine>> {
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
    Ok(group)
}

/// Rebuilds the whole contact lines from those of the modelled part: applies
/// every element of the group generated by the reflections in `mirrors` (the
/// identity included) to every segment. The image of a segment on bead i lies
/// on the bead whose centre is the image of bead i's centre; an odd number of
/// reflections reverses the segment so the wetted cap stays on its left.
///
/// Errors: a mirror that maps a bead centre to no bead centre (not a symmetry
/// of the scene), a zero normal, or a group larger than [`MAX_GROUP_ORDER`].
pub fn reassemble(edges: &[ContactEdge], mirrors: &[Mirror], beads: &[Bead]) -> Result<Vec<ContactEdge>> {
    let group = reflection_group(mirrors)?;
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

/// Gauss-Legendre nodes and weights on [-1, 1] (4 points: exact to degree 7).
const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
    (-0.339_981_043_584_856_26, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_26, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
];

/// Line force and wetted vector area contributed by the circular arc from `a`
/// to `b` through the circle that also passes through `third` (a neighbouring
/// contact vertex). All three lie on the sphere, so the arc does too. None if
/// the points are (nearly) collinear.
fn arc_contribution(a: Point3<f64>, b: Point3<f64>, third: Point3<f64>, centre: Point3<f64>, sin_t: f64, cos_t: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let ab = b - a;
    let ac = third - a;
    let w = ab.cross(&ac);
    let w2 = w.norm_squared();
    if w2.is_nan() || w2 <= 1e-24 * ab.norm_squared() * ac.norm_squared() {
        return None;
    }
    let q = a + (ac.cross(&w) * ab.norm_squared() + w.cross(&ab) * ac.norm_squared()) / (2.0 * w2);
    let rho = (a - q).norm();
    let e1 = (a - q) / rho;
    let e2 = (w / w2.sqrt()).cross(&e1);
    let psi_b = ((b - q).dot(&e2)).atan2((b - q).dot(&e1));
    let mut line = Vector3::zeros();
    let mut area = Vector3::zeros();
    for (x, wt) in GL4 {
        let psi = 0.5 * psi_b * (1.0 + x);
        let (sn, cs) = psi.sin_cos();
        let r = q + (e1 * cs + e2 * sn) * rho;
        let dr = (e2 * cs - e1 * sn) * rho; // d r / d psi
        let normal = (r - centre).normalize();
        let t = dr.normalize() * psi_b.signum();
        let m = normal * sin_t - t.cross(&normal) * cos_t;
        line += m * (wt * 0.5 * psi_b.abs() * rho);
        area += (r - centre).cross(&dr) * (wt * 0.25 * psi_b);
    }
    Some((line, area))
}

/// Like [`bead_forces`], but integrated along a smooth contact curve through
/// the contact vertices instead of the chords: each segment becomes the
/// circular arc (on the sphere) through its ends and a neighbouring vertex,
/// averaged over the neighbour before and the one after. Exact for a circular
/// contact line and fourth order for smooth ones, where the chords are second
/// order. A segment without neighbours (an open line) stays a chord.
///
/// Caveat, measured: evolver's contact vertices minimise an energy whose
/// constraint integrals run along the chords, and the chord form of
/// [`bead_forces`] is the one consistent with that discretisation. On the
/// recorded drop-on-a-sphere dump (16 contact segments, where the exact net
/// force is zero) the chord forces balance to 1.3e-3 of the line force, this
/// smooth form only to 1.8e-2. Use it for contact lines sampled from a smooth
/// curve, or beside [`bead_forces`] as a discretisation check.
pub fn bead_forces_smooth(edges: &[ContactEdge], beads: &[Bead], theta0_rad: f64, pressure: f64) -> Vec<Vector3<f64>> {
    let (sin_t, cos_t) = theta0_rad.sin_cos();
    let scale = edges.iter().map(|e| (e.b - e.a).norm()).fold(0.0, f64::max);
    let tol = 1e-9 * scale.max(1e-300);
    let mut out = vec![Vector3::zeros(); beads.len()];
    for (i, e) in edges.iter().enumerate() {
        let Some(bead) = beads.get(e.bead) else { continue };
        let c = bead.center;
        let same = |j: &usize| *j != i && edges[*j].bead == e.bead;
        let prev = (0..edges.len()).filter(same).find(|&j| (edges[j].b - e.a).norm() <= tol).map(|j| edges[j].a);
        let next = (0..edges.len()).filter(same).find(|&j| (edges[j].a - e.b).norm() <= tol).map(|j| edges[j].b);
        let arcs: Vec<(Vector3<f64>, Vector3<f64>)> =
            [prev, next].into_iter().flatten().filter_map(|t| arc_contribution(e.a, e.b, t, c, sin_t, cos_t)).collect();
        let (line, area) = if arcs.is_empty() {
            (segment_line_force(e, c, sin_t, cos_t).0, 0.5 * (e.a - c).cross(&(e.b - c)))
        } else {
            let k = arcs.len() as f64;
            (arcs.iter().map(|x| x.0).sum::<Vector3<f64>>() / k, arcs.iter().map(|x| x.1).sum::<Vector3<f64>>() / k)
        };
        out[e.bead] += line - area * pressure;
    }
    out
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

/// The force on each bead as the exact derivative of the discrete energy:
/// F_i = -dL/dc_i with L = E - P V, for a rigid translation of bead i together
/// with its contact vertices (free vertices held). At a converged (stationary)
/// mesh this is the energy route dE/ds at fixed volume, evaluated analytically
/// from one dump (no shifted re-converged runs): the facet areas and the facet
/// flux part of the volume, (1/3) sum of r . n dA, change through the contact
/// vertices; the wetted-area and cap-content line integrals of the shared
/// formulation depend on u = r - c only, except the cap content
/// -(1/3) c . (1/2) loop integral of u x du, which gives -(P/3) times the
/// wetted vector area. `mirrors` rebuild the whole scene from the modelled part
/// (as in [`reassemble`]); the facets must be oriented by their body.
///
/// Valid for datafiles that use `symmetric_content` and the shared cap
/// integrals (common.md); mirror planes through the origin add nothing.
pub fn virtual_work_forces(mesh: &Mesh, constraint_to_bead: &[(usize, usize)], beads: &[Bead], pressure: f64, mirrors: &[Mirror]) -> Result<Vec<Vector3<f64>>> {
    if mesh.bodies.is_empty() {
        return Err(mesh_error("virtual work needs the body's facet orientation, and the mesh has no body".into()));
    }
    let orient = facet_orientation(mesh);
    // Which bead each contact vertex belongs to.
    let mut owner: Vec<Option<usize>> = vec![None; mesh.vertices.len()];
    for &(c, bead) in constraint_to_bead {
        if bead >= beads.len() {
            return Err(TrimerError::invalid("contact constraint bead", bead, format!("a bead index below {}", beads.len())));
        }
        for v in mesh.vertices_on_constraint(c) {
            owner[v] = Some(bead);
        }
    }
    let mut modelled = vec![Vector3::zeros(); beads.len()];
    for (f, o) in orient.iter().enumerate() {
        let Some(rev) = *o else { continue };
        let mut tri = mesh.facet_vertices(f);
        if rev {
            tri.swap(1, 2);
        }
        for k in 0..3 {
            let (a, b, c) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
            let Some(bead) = owner[a] else { continue };
            let (pa, pb, pc) = (mesh.vertices[a].pos, mesh.vertices[b].pos, mesh.vertices[c].pos);
            let n = (pb - pa).cross(&(pc - pa));
            let nn = n.norm();
            if nn == 0.0 {
                continue;
            }
            let grad_area = (n / nn).cross(&(pc - pb)) * 0.5;
            let grad_volume = pb.coords.cross(&pc.coords) / 6.0;
            modelled[bead] -= grad_area - grad_volume * pressure;
        }
    }
    let group = reflection_group(mirrors)?;
    let edges = reassemble(&contact_edges(mesh, constraint_to_bead, beads)?, mirrors, beads)?;
    let caps = wetted_vector_areas(&edges, beads);
    let scale = beads.iter().map(|b| b.radius).fold(1.0, f64::max);
    let mut out: Vec<Vector3<f64>> = caps.iter().map(|s| -s * (pressure / 3.0)).collect();
    for g in &group {
        for (i, b) in beads.iter().enumerate() {
            let img = g.apply(b.center);
            let j = beads
                .iter()
                .position(|o| (o.center - img).norm() < 1e-9 * scale)
                .ok_or_else(|| TrimerError::invalid("mirror planes", format!("image of bead {}", i + 1), "a symmetry of the scene"))?;
            out[j] += g.m * modelled[i];
        }
    }
    Ok(out)
}

/// The force the liquid transmits across a plane that cuts only liquid (no
/// bead): the "neck" route, independent of the contact lines. For the side of
/// the plane opposite to its normal, the surface pulls with gamma * m per unit
/// length of the cut (m: the unit vector in the surface, perpendicular to the
/// cut, pointing across) and the liquid pushes with -P * A * n (A: area of the
/// liquid cross-section). For a plane between two beads, `attraction` is then
/// the pair force (attractive positive); across any cut of a free drop it is 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CutForce {
    /// Force component along the unit plane normal, attractive positive:
    /// sum of gamma (m . n) dl - P A.
    pub attraction: f64,
    /// Full force vector on the side opposite to the plane normal.
    pub vector: Vector3<f64>,
    /// Length of the cut through the liquid surface (all mirror images).
    pub length: f64,
    /// Area of the liquid cross-section in the plane (all mirror images).
    pub area: f64,
}

/// One oriented piece of a cut curve and the in-surface direction across it.
struct CutSegment {
    a: Point3<f64>,
    b: Point3<f64>,
    /// Unit vector in the surface, perpendicular to the cut, with m . n >= 0.
    m: Vector3<f64>,
}

fn unit_plane(plane: &Mirror) -> Result<(Vector3<f64>, Point3<f64>)> {
    let k = plane.n.norm();
    if !(k > 0.0 && k.is_finite() && plane.d.is_finite()) {
        return Err(TrimerError::invalid("cut plane", format!("{plane:?}"), "a finite plane with a non-zero normal"));
    }
    let n = plane.n / k;
    Ok((n, Point3::from(n * (plane.d / k))))
}

/// Orientation of each facet as the first body using it does (true: reversed).
fn facet_orientation(mesh: &Mesh) -> Vec<Option<bool>> {
    let mut out: Vec<Option<bool>> = vec![None; mesh.facets.len()];
    for b in &mesh.bodies {
        for &(f, rev) in &b.facets {
            out[f].get_or_insert(rev);
        }
    }
    out
}

/// Images of the cut segments under the mirror group (which must map the cut
/// plane onto itself), then length, signed area and force.
fn finish_cut(segs: Vec<CutSegment>, n: Vector3<f64>, o: Point3<f64>, mirrors: &[Mirror], pressure: f64, oriented: bool) -> Result<CutForce> {
    let group = reflection_group(mirrors)?;
    for g in &group {
        let moved = (g.apply(o) - o).dot(&n).abs() > 1e-9 || (g.m * n).cross(&n).norm() > 1e-9;
        if moved {
            return Err(TrimerError::invalid("mirror planes", "a plane not perpendicular to the cut", "mirrors that map the cut plane onto itself"));
        }
    }
    let mut all = Vec::with_capacity(segs.len() * group.len());
    for g in &group {
        for s in &segs {
            let (a, b) = (g.apply(s.a), g.apply(s.b));
            let m = g.m * s.m;
            all.push(if g.orientation_reversing() { CutSegment { a: b, b: a, m } } else { CutSegment { a, b, m } });
        }
    }
    // Drop degenerate pieces (a facet touching the plane at one vertex).
    let scale = all.iter().map(|s| (s.b - s.a).norm()).fold(0.0, f64::max).max(1e-300);
    all.retain(|s| (s.b - s.a).norm() > 1e-12 * scale);
    // The cut must be closed loops, or it crossed a bead or a mesh boundary.
    for (i, s) in all.iter().enumerate() {
        let next = all.iter().enumerate().filter(|(j, t)| *j != i && (t.a - s.b).norm() <= 1e-9 * scale).count();
        if next != 1 {
            return Err(TrimerError::NoSolution(format!(
                "the plane cuts the liquid surface along an open curve (at {:?}): it must cut only liquid, not a bead or a mesh boundary",
                s.b.coords.as_slice()
            )));
        }
    }
    let mut length = 0.0;
    let mut pull = Vector3::zeros();
    let mut signed = 0.0;
    for s in &all {
        let l = (s.b - s.a).norm();
        length += l;
        pull += s.m * l;
        signed += 0.5 * (s.a - o).cross(&(s.b - o)).dot(&n);
    }
    // Segments run clockwise about n around liquid (outward facet normals).
    let area = if oriented { -signed } else { signed.abs() };
    let vector = pull - n * (pressure * area);
    Ok(CutForce { attraction: vector.dot(&n), vector, length, area })
}

/// The force across a plane that cuts only liquid, from the intersection of
/// the plane with the mesh's facets (see [`CutForce`]); `mirrors` are the
/// model's mirror planes, each perpendicular to the cut plane (or the cut plane
/// itself), and rebuild the whole cross-section. The facet orientation comes
/// from the bodies (without bodies the cross-section area is taken unsigned).
///
/// Errors: a plane that meets no facet, or an open cut curve (the plane cuts a
/// bead or the mesh boundary).
pub fn plane_cut_force(mesh: &Mesh, plane: Mirror, mirrors: &[Mirror], pressure: f64) -> Result<CutForce> {
    let (n, o) = unit_plane(&plane)?;
    let orient = facet_orientation(mesh);
    let facet_normal = |f: usize| {
        let a = mesh.facet_vector_area(f);
        if orient[f] == Some(true) { -a } else { a }
    };
    // Area-weighted vertex normals: second-order accurate on a smooth surface,
    // where a single facet's normal is only first-order at a point.
    let mut vnormal = vec![Vector3::zeros(); mesh.vertices.len()];
    for f in 0..mesh.facets.len() {
        let a = facet_normal(f);
        for v in mesh.facet_vertices(f) {
            vnormal[v] += a;
        }
    }
    // On a mirror plane the surface is symmetric: its normal lies in the plane
    // (as the facets of the mirror image would make it).
    for (v, vn) in vnormal.iter_mut().enumerate() {
        for mir in mirrors {
            let k = mir.n.norm();
            if k > 0.0 && (mir.n.dot(&mesh.vertices[v].pos.coords) - mir.d).abs() < 1e-9 * k {
                let u = mir.n / k;
                *vn -= u * u.dot(vn);
            }
        }
    }
    let dist: Vec<f64> = mesh.vertices.iter().map(|v| (v.pos - o).dot(&n)).collect();
    let side = |v: usize| dist[v] >= 0.0;
    // Crossing point of an edge and the surface normal there, computed the
    // same way from both facets.
    let cross = |e: usize| -> (Point3<f64>, Vector3<f64>) {
        let [p, q] = mesh.edges[e].v;
        let (p, q) = if p < q { (p, q) } else { (q, p) };
        let s = dist[p] / (dist[p] - dist[q]);
        let (a, b) = (mesh.vertices[p].pos, mesh.vertices[q].pos);
        let normal = vnormal[p].normalize() * (1.0 - s) + vnormal[q].normalize() * s;
        (a + (b - a) * s, normal)
    };
    let mut segs = Vec::new();
    for (f, facet) in mesh.facets.iter().enumerate() {
        let crossing: Vec<usize> = facet
            .edges
            .iter()
            .filter(|oe| {
                let [p, q] = mesh.edges[oe.edge].v;
                side(p) != side(q)
            })
            .map(|oe| oe.edge)
            .collect();
        if crossing.len() != 2 {
            continue;
        }
        let tau = facet_normal(f).cross(&n);
        let ((p, np), (q, nq)) = (cross(crossing[0]), cross(crossing[1]));
        let (a, b) = if (q - p).dot(&tau) >= 0.0 { (p, q) } else { (q, p) };
        let normal = (np + nq).normalize();
        let m = n - normal * normal.dot(&n);
        let m = if m.norm() > 0.0 { m.normalize() } else { m };
        segs.push(CutSegment { a, b, m });
    }
    if segs.is_empty() {
        return Err(TrimerError::NoSolution("the cut plane meets no facet of the liquid surface".into()));
    }
    finish_cut(segs, n, o, mirrors, pressure, !mesh.bodies.is_empty())
}

/// The force across a mirror plane of the model (see [`CutForce`]), from the
/// mesh's boundary edges on the plane's constraint `plane_constraint`: the
/// surface meets a mirror plane at 90 degrees, so m = n and the attraction is
/// gamma * L - P * A. `mirrors` are the other mirror planes (perpendicular to
/// this one) that rebuild the whole cross-section. For a two-bead bridge with
/// the mid-plane as a mirror this is F12 by the neck route.
///
/// Errors: no boundary edges on the constraint, or an open cut curve.
pub fn mirror_cut_force(mesh: &Mesh, plane_constraint: usize, plane: Mirror, mirrors: &[Mirror], pressure: f64) -> Result<CutForce> {
    let (n, o) = unit_plane(&plane)?;
    let orient = facet_orientation(mesh);
    let incidence = mesh.edge_facets();
    let mut segs = Vec::new();
    for e in mesh.edges_on_constraint(plane_constraint) {
        let uses = &incidence[e];
        if uses.len() != 1 {
            continue; // an edge in the plane but not on the surface's boundary
        }
        let (f, rev_in_facet) = uses[0];
        let [ia, ib] = mesh.edges[e].v;
        let (a, b) = (mesh.vertices[ia].pos, mesh.vertices[ib].pos);
        // Tail->head as the (body-oriented) facet runs it.
        let forward = rev_in_facet == orient[f].unwrap_or(false);
        let (a, b) = if forward { (a, b) } else { (b, a) };
        // The modelled part may lie on either side: its facet runs the cut
        // clockwise about its outward direction; flip to match n.
        segs.push(CutSegment { a, b, m: n });
    }
    if segs.is_empty() {
        return Err(TrimerError::NoSolution(format!("no surface boundary edges on mirror constraint {plane_constraint}")));
    }
    // Which side is modelled: the facets adjacent to the cut lie on the
    // negative side of n if their vertices have n.(r - o) < 0.
    let mut side = 0.0;
    for (e, uses) in incidence.iter().enumerate() {
        if mesh.edges[e].constraints.contains(&plane_constraint) && uses.len() == 1 {
            for v in mesh.facet_vertices(uses[0].0) {
                side += (mesh.vertices[v].pos - o).dot(&n);
            }
        }
    }
    // Seen from the modelled side, the outward direction of its cut face is
    // +n if it lies on the negative side; the facets run the cut clockwise
    // about that outward direction.
    if side > 0.0 {
        segs = segs.into_iter().map(|s| CutSegment { a: s.b, b: s.a, m: s.m }).collect();
    }
    finish_cut(segs, n, o, mirrors, pressure, !mesh.bodies.is_empty())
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
