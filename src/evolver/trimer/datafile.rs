//! Datafiles and scripts for three beads (issue 4): the symmetry-reduced model
//! (quarter, half or full surface), the trimer start surface triangulated in
//! Rust, and the evolver `.fe`/`.cmd` text filled from `templates/three.*`.
//!
//! Formulation (common.md): contact-line vertices and edges sit on a level-set
//! constraint of their bead's sphere, one constraint per wetted cap with its own
//! pole `p` (unit vector from the bead centre to the throat centre, the incentre
//! of the three centres). The wetted area of a cap is the line integral of
//! `(p x u) . du / (1 + p.u)` (u = r - c) along its contact line, oriented as the
//! free-surface facets traverse it (wet cap on the left seen from outside the
//! bead); the constraint content closes the body so that evolver's volume is the
//! true liquid volume of the modelled part (`symmetric_content`). Mirror planes
//! z = 0 (always) and x = 0 (when s13 = s23) pass through every centre and pole
//! concerned, so they contribute to neither integral.
//!
//! The sphere-constraint, mirror-plane and header text comes from the shared
//! helpers in `datafile/mod.rs` (bead centres are datafile parameters
//! `b1x` ... `b3z`, cos(theta0) is `ctheta`).

use nalgebra::{Point3, Vector3};
use std::collections::{BTreeMap, HashMap};

use crate::error::{Result, TrimerError};
use crate::scene::{Bead, Morphology, Scene};
use crate::evolver::surface::{COS_THETA_PARAM, SphereConstraint, header, plane_constraint, sphere_constraint};
use crate::evolver::template::{Values, fill, fmt_num};
use crate::evolver::protocol::{BurstLine, EnergyMoveLine, EnergyStartLine, FailLine, LevelLine, Record, StageLine, StepLine};

const FE_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/trimer/three.fe"));
const CMD_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/trimer/three.cmd"));
const HEAD_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/trimer/three_head.cmd"));
const ENERGY_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/trimer/three_energy.cmd"));
const COMMON_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/trimer/three_common.cmd"));

/// Evolver constraint number of the mirror plane z = 0.
pub(crate) const CON_PLANE_Z: usize = 1;
/// Evolver constraint number of the mirror plane x = 0 (quarter model).
pub(crate) const CON_PLANE_X: usize = 2;
/// Evolver constraint number of the sphere of bead `i` (0-based): 3 + i.
pub(crate) fn con_sphere(bead: usize) -> usize {
    3 + bead
}
/// Evolver constraint number of the one-sided "stay outside bead `i`" guard: 6 + i.
pub(crate) fn con_guard(bead: usize) -> usize {
    6 + bead
}

/// How much of the surface is modelled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// x >= 0, z >= 0 (needs s13 = s23): mirror planes z = 0 and x = 0.
    Quarter,
    /// z >= 0: mirror plane z = 0.
    Half,
    /// The whole surface, no mirror planes.
    Full,
}

impl ModelKind {
    /// How many copies of the modelled part make the whole surface.
    pub fn copies(self) -> f64 {
        match self {
            ModelKind::Quarter => 4.0,
            ModelKind::Half => 2.0,
            ModelKind::Full => 1.0,
        }
    }
}

/// A mirror plane n . r = 0 through the origin, with its evolver constraint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MirrorPlane {
    pub normal: Vector3<f64>,
    pub constraint: usize,
}

/// A wetted cap: bead, pole direction and evolver constraint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cap {
    pub bead: usize,
    pub(crate) pole: Vector3<f64>,
    pub constraint: usize,
}

/// The modelled part of a three-bead scene.
#[derive(Clone, Debug, PartialEq)]
pub struct ThreeModel {
    pub kind: ModelKind,
    pub beads: Vec<Bead>,
    pub mirrors: Vec<MirrorPlane>,
    /// Caps whose contact lines are (partly) in the modelled part.
    pub caps: Vec<Cap>,
    /// Throat centre (incentre of the three bead centres).
    pub(crate) throat: Point3<f64>,
    /// The morphology the start surface is built for (trimer or dimer).
    pub(crate) morphology: Morphology,
}

impl ThreeModel {
    /// The model a scene needs: quarter when s13 = s23 (unless `full`), half
    /// otherwise, whole surface with `full`.
    pub fn for_scene(scene: &Scene, full: bool) -> Result<ThreeModel> {
        let kind = if full {
            ModelKind::Full
        } else if scene.mirror_x() {
            ModelKind::Quarter
        } else {
            ModelKind::Half
        };
        ThreeModel::new(scene, kind)
    }

    pub fn new(scene: &Scene, kind: ModelKind) -> Result<ThreeModel> {
        let morphology = match scene.morphology {
            Morphology::Dimer => Morphology::Dimer,
            _ => Morphology::Trimer,
        };
        if scene.beads.len() != 3 {
            return Err(TrimerError::invalid("beads", scene.beads.len(), "the three-bead model needs three beads"));
        }
        if kind == ModelKind::Quarter && !scene.mirror_x() {
            return Err(TrimerError::invalid(
                "model",
                "quarter",
                "the quarter model needs s13 = s23 (bead 3 on the y axis)",
            ));
        }
        let beads = scene.beads.clone();
        let c: Vec<Point3<f64>> = beads.iter().map(|b| b.center).collect();
        // Incentre: weights are the lengths of the opposite sides; always inside.
        let a = [(c[1] - c[2]).norm(), (c[0] - c[2]).norm(), (c[0] - c[1]).norm()];
        let sum = a[0] + a[1] + a[2];
        let throat = Point3::from((a[0] * c[0].coords + a[1] * c[1].coords + a[2] * c[2].coords) / sum);
        let mut mirrors = vec![MirrorPlane { normal: Vector3::z(), constraint: CON_PLANE_Z }];
        if kind == ModelKind::Full {
            mirrors.clear();
        }
        if kind == ModelKind::Quarter {
            mirrors.push(MirrorPlane { normal: Vector3::x(), constraint: CON_PLANE_X });
        }
        let cap_beads: &[usize] = if kind == ModelKind::Quarter { &[1, 2] } else { &[0, 1, 2] };
        let caps = cap_beads
            .iter()
            .map(|&i| {
                // Trimer: every cap faces the throat. Dimer (bridges 13 and 23
                // coalesced on bead 3): beads 1, 2 face bead 3.
                let aim = if morphology == Morphology::Dimer && i < 2 { c[2] } else { throat };
                Cap { bead: i, pole: (aim - c[i]).normalize(), constraint: con_sphere(i) }
            })
            .collect();
        Ok(ThreeModel { kind, beads, mirrors, caps, throat, morphology })
    }

    pub(crate) fn cap_of(&self, bead: usize) -> Option<&Cap> {
        self.caps.iter().find(|c| c.bead == bead)
    }
}

/// A vertex of the start surface with the constraints it is on.
#[derive(Clone, Debug, PartialEq)]
pub struct StartVertex {
    pub pos: Point3<f64>,
    /// Bead whose sphere the vertex lies on (contact line), if any.
    pub sphere: Option<usize>,
    /// Evolver constraint numbers (spheres and mirror planes).
    pub constraints: Vec<usize>,
}

/// The start surface: triangles oriented with the normal pointing out of the
/// liquid, and the derived edge list (oriented as first used by a facet).
#[derive(Clone, Debug, PartialEq)]
pub struct StartMesh {
    pub vertices: Vec<StartVertex>,
    /// Vertex indices, counter-clockwise seen from the vapour.
    pub(crate) facets: Vec<[usize; 3]>,
    /// (tail, head, constraints).
    pub edges: Vec<(usize, usize, Vec<usize>)>,
    /// Facet edges as signed 1-based edge numbers (evolver convention).
    pub facet_edges: Vec<[i64; 3]>,
}

/// Parameters of the trimer start surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrimerStart {
    /// Angular radius (radians) of the start contact lines around each pole in
    /// the plane z = 0 (must cover the contacts with the neighbours).
    pub alpha: f64,
    /// Angular radius (radians) at the top (perpendicular to z = 0).
    pub alpha_top: f64,
    /// Grid cells of each sub-patch along the bottom/top sides.
    pub nu: usize,
    /// Grid cells along the seam/outer sides.
    pub nv: usize,
    /// Free vertices are kept at least this far outside every bead.
    pub margin: f64,
    /// Dimer only: start meniscus distance d from bead 3's surface.
    pub dimer_d: f64,
}

impl Default for TrimerStart {
    fn default() -> Self {
        TrimerStart { alpha: 55f64.to_radians(), alpha_top: 30f64.to_radians(), nu: 8, nv: 6, margin: 0.03, dimer_d: 0.1 }
    }
}

/// Angular radius of the start contact line at azimuth phi around the pole:
/// an ellipse in angle, `side` in the plane z = 0 (towards the neighbours) and
/// `top` at phi = pi/2.
fn cap_angle(start: &TrimerStart, phi: f64) -> f64 {
    let (a, b) = (start.alpha, start.alpha_top);
    a * b / ((b * phi.cos()).powi(2) + (a * phi.sin()).powi(2)).sqrt()
}

/// Point on the start contact line of a bead with pole `pole` at azimuth phi;
/// phi = 0, pi lie in z = 0, phi in (0, pi) has z > 0.
fn circle_point(bead: &Bead, pole: &Vector3<f64>, start: &TrimerStart, phi: f64) -> Point3<f64> {
    let alpha = cap_angle(start, phi);
    let e2 = Vector3::z();
    let e1 = e2.cross(pole).normalize();
    bead.center + bead.radius * (alpha.cos() * pole + alpha.sin() * (phi.cos() * e1 + phi.sin() * e2))
}

/// Moves `r` out of every bead to at least `1 + margin` from its centre; if
/// `plane` is given the point is kept in that plane (n . r = d).
fn push_out(r: Point3<f64>, beads: &[Bead], margin: f64, plane: Option<(Vector3<f64>, f64)>) -> Point3<f64> {
    let mut r = r;
    for _ in 0..20 {
        let mut moved = false;
        for b in beads {
            let d = r - b.center;
            let lim = b.radius + margin;
            if d.norm() < lim {
                let mut target = b.center + d.normalize() * lim;
                if let Some((n, off)) = plane {
                    target -= n * (n.dot(&target.coords) - off);
                }
                r = target;
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    r
}

/// One sub-patch of the upper sheet between the seam (A -> E), the side bead
/// `side` (B -> C over its top) and bead 3 (D -> E). Returns node positions on an
/// (nu+1) x (nv+1) grid and per-node sphere tags.
struct SubPatch {
    pos: Vec<Vec<Point3<f64>>>,
    sphere: Vec<Vec<Option<usize>>>,
}

fn sub_patch(
    model: &ThreeModel,
    start: &TrimerStart,
    side: usize,
    seam_a: Point3<f64>,
    seam_e: Point3<f64>,
    phi_e: f64,
    seam_plane: (Vector3<f64>, f64),
) -> SubPatch {
    let (nu, nv) = (start.nu, start.nv);
    let beads = &model.beads;
    let ps = model.cap_of(side).map(|c| c.pole).unwrap_or_else(|| {
        // Bead 1 in the quarter model: the mirror image of bead 2's pole.
        let p = model.cap_of(1).expect("bead 2 cap").pole;
        Vector3::new(-p.x, p.y, p.z)
    });
    let p3 = model.cap_of(2).expect("bead 3 cap").pole;
    // The two z = 0 points of the side bead's contact line: B is the one
    // nearer the seam's foot A, C the other (outer side of the pair with bead 3).
    let (q0, qpi) = (circle_point(&beads[side], &ps, start, 0.0), circle_point(&beads[side], &ps, start, std::f64::consts::PI));
    let (phi_b, phi_c) = if (q0 - seam_a).norm() < (qpi - seam_a).norm() { (0.0, std::f64::consts::PI) } else { (std::f64::consts::PI, 0.0) };
    let b = circle_point(&beads[side], &ps, start, phi_b);
    let cpt = circle_point(&beads[side], &ps, start, phi_c);
    // D: the z = 0 point of bead 3's circle nearer the side bead.
    let (d0, dpi) = (circle_point(&beads[2], &p3, start, 0.0), circle_point(&beads[2], &p3, start, std::f64::consts::PI));
    let cs = beads[side].center;
    let phi_d = if (d0 - cs).norm() < (dpi - cs).norm() { 0.0 } else { std::f64::consts::PI };
    let d = circle_point(&beads[2], &p3, start, phi_d);
    // Where B sits on the bottom side, by length: |AB| against the arc B -> C.
    let ab = (b - seam_a).norm();
    let bc = std::f64::consts::PI * start.alpha.sin();
    let ib = ((nu as f64) * ab / (ab + bc)).round().clamp(1.0, (nu - 2) as f64) as usize;
    let ub = ib as f64 / nu as f64;
    let zplane = Some((Vector3::z(), 0.0));
    let bottom = |u: f64| -> Point3<f64> {
        if u < ub - 1e-12 {
            let t = u / ub;
            push_out(seam_a + t * (b - seam_a), beads, start.margin, zplane)
        } else {
            let t = (u - ub) / (1.0 - ub);
            circle_point(&beads[side], &ps, start, phi_b + t * (phi_c - phi_b))
        }
    };
    let top = |u: f64| -> Point3<f64> { circle_point(&beads[2], &p3, start, phi_e + u * (phi_d - phi_e)) };
    let left = |v: f64| -> Point3<f64> { push_out(seam_a + v * (seam_e - seam_a), beads, start.margin, Some(seam_plane)) };
    let right = |v: f64| -> Point3<f64> { push_out(cpt + v * (d - cpt), beads, start.margin, zplane) };
    let mut pos = vec![vec![Point3::origin(); nv + 1]; nu + 1];
    let mut sphere = vec![vec![None; nv + 1]; nu + 1];
    for i in 0..=nu {
        for j in 0..=nv {
            let (u, v) = (i as f64 / nu as f64, j as f64 / nv as f64);
            let p = if j == 0 {
                bottom(u)
            } else if j == nv {
                top(u)
            } else if i == 0 {
                left(v)
            } else if i == nu {
                right(v)
            } else {
                let s = (1.0 - v) * bottom(u).coords + v * top(u).coords + (1.0 - u) * left(v).coords + u * right(v).coords
                    - ((1.0 - u) * (1.0 - v) * seam_a.coords
                        + u * (1.0 - v) * cpt.coords
                        + (1.0 - u) * v * seam_e.coords
                        + u * v * d.coords);
                push_out(Point3::from(s), beads, start.margin, None)
            };
            pos[i][j] = p;
            sphere[i][j] = if j == 0 && i >= ib {
                Some(side)
            } else if j == nv {
                Some(2)
            } else {
                None
            };
        }
    }
    SubPatch { pos, sphere }
}

/// The trimer start surface of `model`: already a trimer (liquid across the
/// throat, outer menisci at the three pairs), contact lines on circles of
/// half-angle `alpha` around each pole, every free vertex outside the beads.
pub fn trimer_start(model: &ThreeModel, start: &TrimerStart) -> Result<StartMesh> {
    if start.nu < 4 || start.nv < 2 {
        return Err(TrimerError::invalid("start grid", format!("{}x{}", start.nu, start.nv), "needs nu >= 4, nv >= 2"));
    }
    let beads = &model.beads;
    let (c1, c2, c3) = (beads[0].center, beads[1].center, beads[2].center);
    let m12 = Point3::from((c1.coords + c2.coords) / 2.0);
    // Seam plane: vertical plane through m12 and c3 (x = 0 for the quarter).
    let along = (c3 - m12).normalize();
    let seam_n = Vector3::z().cross(&along).normalize();
    let seam_n = if seam_n.x < 0.0 { -seam_n } else { seam_n };
    let seam_plane = (seam_n, seam_n.dot(&m12.coords));
    // E: the upper point of bead 3's contact line in the seam plane.
    let p3 = model.cap_of(2).expect("bead 3 cap").pole;
    // Bisection on the seam-plane distance along phi in (0, pi).
    let dist = |phi: f64| seam_n.dot(&(circle_point(&beads[2], &p3, start, phi) - c3));
    let (mut lo, mut hi) = (1e-3, std::f64::consts::PI - 1e-3);
    if dist(lo) * dist(hi) > 0.0 {
        return Err(TrimerError::NoSolution("trimer start: bead 3's start contact line does not cross the seam plane".into()));
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if dist(lo) * dist(mid) <= 0.0 { hi = mid } else { lo = mid }
    }
    let phi_e = 0.5 * (lo + hi);
    let seam_e = circle_point(&beads[2], &p3, start, phi_e);
    // A: trimer, the outer 12 meniscus on the seam, as deep as the side
    // contact lines reach; dimer, the meniscus in the throat, `dimer_d` from
    // bead 3's surface.
    let seam_a = if model.morphology == Morphology::Dimer {
        c3 - (beads[2].radius + start.dimer_d) * along
    } else {
        let ps = model.cap_of(1).expect("bead 2 cap").pole;
        let q = [circle_point(&beads[1], &ps, start, 0.0), circle_point(&beads[1], &ps, start, std::f64::consts::PI)];
        let bq = if (q[0] - c3).norm() > (q[1] - c3).norm() { q[0] } else { q[1] };
        let depth = (bq - m12).dot(&along).min(-0.05);
        m12 + depth * along
    };

    let mut patches = vec![(sub_patch(model, start, 1, seam_a, seam_e, phi_e, seam_plane), false)];
    if model.kind != ModelKind::Quarter {
        patches.push((sub_patch(model, start, 0, seam_a, seam_e, phi_e, seam_plane), true));
    }
    let mut builder = Builder::default();
    for (patch, _) in &patches {
        let (nu, nv) = (patch.pos.len() - 1, patch.pos[0].len() - 1);
        let ids: Vec<Vec<usize>> =
            (0..=nu).map(|i| (0..=nv).map(|j| builder.vertex(patch.pos[i][j], patch.sphere[i][j])).collect()).collect();
        let mut tris = Vec::new();
        for i in 0..nu {
            for j in 0..nv {
                let (a, b, c, d) = (ids[i][j], ids[i + 1][j], ids[i + 1][j + 1], ids[i][j + 1]);
                let pa = |k: usize| builder.verts[k].0;
                if (pa(a) - pa(c)).norm() <= (pa(b) - pa(d)).norm() {
                    tris.push([a, b, c]);
                    tris.push([a, c, d]);
                } else {
                    tris.push([a, b, d]);
                    tris.push([b, c, d]);
                }
            }
        }
        // Orient so that the summed normal points up (+z), out of the liquid.
        let nz: f64 = tris
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| builder.verts[k].0);
                (b - a).cross(&(c - a)).z
            })
            .sum();
        for t in tris {
            builder.facets.push(if nz >= 0.0 { t } else { [t[0], t[2], t[1]] });
        }
    }
    if model.kind == ModelKind::Full {
        let n = builder.facets.len();
        for f in 0..n {
            let t = builder.facets[f];
            let m = t.map(|k| {
                let (p, s) = builder.verts[k];
                builder.vertex(Point3::new(p.x, p.y, -p.z), s)
            });
            builder.facets.push([m[0], m[2], m[1]]);
        }
    }
    builder.finish(model)
}

#[derive(Default)]
struct Builder {
    verts: Vec<(Point3<f64>, Option<usize>)>,
    index: HashMap<[i64; 3], usize>,
    facets: Vec<[usize; 3]>,
}

impl Builder {
    /// Adds a vertex, merging with an existing one at the same position.
    fn vertex(&mut self, p: Point3<f64>, sphere: Option<usize>) -> usize {
        let key = [p.x, p.y, p.z].map(|x| (x * 1e9).round() as i64);
        if let Some(&k) = self.index.get(&key) {
            if self.verts[k].1.is_none() {
                self.verts[k].1 = sphere;
            }
            return k;
        }
        self.verts.push((p, sphere));
        self.index.insert(key, self.verts.len() - 1);
        self.verts.len() - 1
    }

    fn finish(self, model: &ThreeModel) -> Result<StartMesh> {
        // Edges and how many facets use each.
        let mut edge_of: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        let mut edges: Vec<(usize, usize)> = Vec::new();
        let mut uses: Vec<usize> = Vec::new();
        let mut facet_edges = Vec::with_capacity(self.facets.len());
        for t in &self.facets {
            let mut fe = [0i64; 3];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                let e = *edge_of.entry(key).or_insert_with(|| {
                    edges.push((a, b));
                    uses.push(0);
                    edges.len() - 1
                });
                uses[e] += 1;
                fe[k] = if edges[e].0 == a { e as i64 + 1 } else { -(e as i64 + 1) };
            }
            facet_edges.push(fe);
        }
        if let Some(e) = uses.iter().position(|&u| u > 2) {
            return Err(TrimerError::NoSolution(format!("start mesh: edge {} is used by {} facets", e + 1, uses[e])));
        }
        let mut on_boundary = vec![false; self.verts.len()];
        for (e, &(a, b)) in edges.iter().enumerate() {
            if uses[e] == 1 {
                on_boundary[a] = true;
                on_boundary[b] = true;
            }
        }
        let vertices: Vec<StartVertex> = self
            .verts
            .iter()
            .enumerate()
            .map(|(k, &(pos, sphere))| {
                let mut constraints = Vec::new();
                for m in &model.mirrors {
                    if on_boundary[k] && m.normal.dot(&pos.coords).abs() < 1e-12 {
                        constraints.push(m.constraint);
                    }
                }
                if let Some(s) = sphere {
                    constraints.push(con_sphere(s));
                }
                StartVertex { pos, sphere, constraints }
            })
            .collect();
        let edges = edges
            .iter()
            .enumerate()
            .map(|(e, &(a, b))| {
                let common: Vec<usize> = if uses[e] == 1 {
                    vertices[a].constraints.iter().copied().filter(|c| vertices[b].constraints.contains(c)).collect()
                } else {
                    Vec::new()
                };
                (a, b, common)
            })
            .collect::<Vec<_>>();
        // Every boundary edge must be on exactly one constraint.
        for (e, (a, b, c)) in edges.iter().enumerate() {
            if uses[e] == 1 && c.len() != 1 {
                return Err(TrimerError::NoSolution(format!(
                    "start mesh: boundary edge {} ({:?} -> {:?}) is on constraints {:?}",
                    e + 1,
                    vertices[*a].pos,
                    vertices[*b].pos,
                    c
                )));
            }
        }
        Ok(StartMesh { vertices, facets: self.facets, edges, facet_edges })
    }
}

/// Geometry of a start mesh checked in Rust, independently of evolver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartCheck {
    /// Volume of the modelled part: free facets plus the wetted caps by
    /// quadrature over the sphere (not the line integrals evolver uses).
    pub volume_part: f64,
    /// Wetted area of the modelled part, by the same quadrature.
    pub wetted_area_part: f64,
    /// Smallest distance of a free vertex from a bead surface.
    pub(crate) min_clearance: f64,
    /// Largest distance of a contact vertex from its sphere.
    pub(crate) max_sphere_error: f64,
}

/// Checks a start mesh: clearance of free vertices, contact vertices on their
/// spheres, and the enclosed volume by an independent route (for the start
/// circles of half-angle `alpha`).
pub fn check_start(model: &ThreeModel, mesh: &StartMesh, start: &TrimerStart) -> StartCheck {
    let mut min_clearance = f64::INFINITY;
    let mut max_sphere_error: f64 = 0.0;
    for v in &mesh.vertices {
        match v.sphere {
            Some(s) => max_sphere_error = max_sphere_error.max(((v.pos - model.beads[s].center).norm() - 1.0).abs()),
            None => {
                for b in &model.beads {
                    min_clearance = min_clearance.min((v.pos - b.center).norm() - b.radius);
                }
            }
        }
    }
    // Free surface: 1/3 sum of r . n dA (exact for flat facets).
    let mut vol = 0.0;
    for t in &mesh.facets {
        let [a, b, c] = t.map(|k| mesh.vertices[k].pos);
        vol += a.coords.dot(&(b - a).cross(&(c - a))) / 6.0;
    }
    // Caps: -(1/3) integral of (c + u) . u dA over the cap part in the model.
    let inside_model = |r: &Point3<f64>| model.mirrors.iter().all(|m| m.normal.dot(&r.coords) >= 0.0);
    let (nt, np) = (400usize, 800usize);
    let mut wet = 0.0;
    for cap in &model.caps {
        let bead = &model.beads[cap.bead];
        let p = cap.pole;
        let e1 = if p.z.abs() < 0.9 { Vector3::z().cross(&p).normalize() } else { Vector3::x().cross(&p).normalize() };
        let e2 = p.cross(&e1);
        let mut acc = 0.0;
        let mut area = 0.0;
        for ip in 0..np {
            let ph = (ip as f64 + 0.5) * std::f64::consts::TAU / np as f64;
            let alpha = cap_angle(start, ph);
            for it in 0..nt {
                let th = (it as f64 + 0.5) * alpha / nt as f64;
                let u = th.cos() * p + th.sin() * (ph.cos() * e1 + ph.sin() * e2);
                let r = bead.center + u;
                if inside_model(&r) {
                    acc += (bead.center.coords + u).dot(&u) * th.sin() * (alpha / nt as f64);
                    area += th.sin() * (alpha / nt as f64);
                }
            }
        }
        vol -= acc * (std::f64::consts::TAU / np as f64) / 3.0;
        wet += area * (std::f64::consts::TAU / np as f64);
    }
    StartCheck { volume_part: vol, wetted_area_part: wet, min_clearance, max_sphere_error }
}

fn num(x: f64) -> String {
    fmt_num(x)
}

/// Datafile parameter names of bead `i`'s centre (scripts move beads by
/// changing them).
pub(crate) fn center_params(bead: usize) -> [String; 3] {
    ["x", "y", "z"].map(|k| format!("b{}{k}", bead + 1))
}

/// What the generated datafile starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct DatafileSpec {
    pub theta0_deg: f64,
    /// Target volume of the modelled part (volume control), or None.
    pub volume_part: Option<f64>,
    /// Fixed pressure (pressure control), or None.
    pub pressure: Option<f64>,
    pub title: String,
    /// Keep free vertices outside every bead with one-sided constraints.
    pub guards: bool,
}

/// The `.fe` text of a model and its start mesh.
pub fn datafile(model: &ThreeModel, mesh: &StartMesh, spec: &DatafileSpec) -> Result<String> {
    let mut params = BTreeMap::new();
    params.insert(COS_THETA_PARAM.to_string(), spec.theta0_deg.to_radians().cos());
    for (i, b) in model.beads.iter().enumerate() {
        let names = center_params(i);
        for (name, &x) in names.into_iter().zip(b.center.coords.iter()) {
            params.insert(name, x);
        }
    }
    let mut constraints = String::new();
    // Both planes are always declared (unused ones hold no element): evolver's
    // hessian setup failed with an internal error on a gap in the numbering.
    for (id, axis) in [(CON_PLANE_Z, 2), (CON_PLANE_X, 0)] {
        constraints.push_str(&plane_constraint(id, axis));
        if !model.mirrors.iter().any(|m| m.constraint == id) {
            constraints.push_str("// (not a mirror of this model: no element is on it)\n");
        }
        constraints.push('\n');
    }
    for cap in &model.caps {
        constraints.push_str(&sphere_constraint(&SphereConstraint {
            id: cap.constraint,
            center_params: center_params(cap.bead),
            pole: cap.pole,
            radius: model.beads[cap.bead].radius,
        }));
        constraints.push('\n');
    }
    let guards: Vec<usize> = if spec.guards { (0..3).map(con_guard).collect() } else { Vec::new() };
    if spec.guards {
        for i in 0..3 {
            let [cx, cy, cz] = center_params(i);
            constraints.push_str(&format!(
                "constraint {}  // one-sided guard: free surface outside bead {} (hessian ignores it, g honours it)\nnonnegative\nformula: (x-{cx})^2 + (y-{cy})^2 + (z-{cz})^2 = 1\n\n",
                con_guard(i),
                i + 1
            ));
        }
    }
    let with_guards = |cs: &[usize]| -> Vec<usize> {
        let mut out = cs.to_vec();
        if !cs.iter().any(|c| (3..6).contains(c)) {
            out.extend(&guards);
        }
        out
    };
    let list = |cs: &[usize]| -> String {
        if cs.is_empty() {
            String::new()
        } else {
            let cs: Vec<String> = cs.iter().map(|c| c.to_string()).collect();
            format!(" constraint {}", cs.join(" "))
        }
    };
    let mut elements = String::from("vertices\n");
    for (k, v) in mesh.vertices.iter().enumerate() {
        elements.push_str(&format!("{} {} {} {}{}\n", k + 1, num(v.pos.x), num(v.pos.y), num(v.pos.z), list(&with_guards(&v.constraints))));
    }
    elements.push_str("\nedges\n");
    for (k, (a, b, cs)) in mesh.edges.iter().enumerate() {
        elements.push_str(&format!("{} {} {}{}\n", k + 1, a + 1, b + 1, list(&with_guards(cs))));
    }
    elements.push_str("\nfaces\n");
    for (k, fe) in mesh.facet_edges.iter().enumerate() {
        elements.push_str(&format!("{} {} {} {}{}\n", k + 1, fe[0], fe[1], fe[2], list(&guards)));
    }
    let mut body = String::from("bodies\n1");
    for k in 0..mesh.facets.len() {
        if k % 20 == 19 {
            body.push_str(" \\\n ");
        }
        body.push_str(&format!(" {}", k + 1));
    }
    match (spec.volume_part, spec.pressure) {
        (Some(v), None) => body.push_str(&format!(" volume {}", num(v))),
        (None, Some(p)) => body.push_str(&format!(" pressure {}", num(p))),
        _ => return Err(TrimerError::invalid("control", "both/neither", "give exactly one of volume or pressure")),
    }
    body.push('\n');
    let mut vals = Values::new();
    vals.set("header", header(&spec.title, &params))
        .set("model", format!("{:?}", model.kind).to_lowercase())
        .set("constraints", constraints)
        .set("elements", elements)
        .set("bodies", body);
    fill("three.fe", FE_TEMPLATE, &vals)
}

/// One continuation stage: contact angle and total volume (or pressure).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Stage {
    pub(crate) theta0_deg: f64,
    /// Target of the modelled part (volume control) or the pressure.
    pub(crate) control: f64,
    /// Refine the mesh once before this stage (`r;` on the line before it).
    pub(crate) refine_first: bool,
}

/// Script settings.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ScriptSpec {
    pub(crate) stages: Vec<Stage>,
    /// Refinement levels after the continuation (level 0 is the continuation
    /// mesh); each level is converged, checked, printed and dumped.
    pub(crate) levels: u32,
    /// g steps per grooming block.
    pub(crate) g_block: u32,
    /// Grooming blocks (g, u, V) per continuation stage.
    pub(crate) stage_blocks: u32,
    /// Newton stops when a hessian step changes the part's E by less than this.
    pub(crate) h_tol: f64,
    pub(crate) max_hessian: u32,
    /// Converge cycles per level (groom + Newton + confirm).
    pub(crate) max_cycles: u32,
    /// Pressure control instead of volume control (the stages' controls are
    /// then pressures; unused by the trimer driver, which uses `pressure_target`).
    pub(crate) pressure_control: bool,
    /// After the (volume) continuation: secant steps in volume until the
    /// body's pressure is this, then the body is switched to fixed pressure.
    pub(crate) pressure_target: Option<f64>,
    /// Refinements of the start mesh before the continuation.
    pub(crate) pre_refine: u32,
    /// Whether the datafile has guard constraints (counted in the checks).
    pub(crate) guards: bool,
    /// After the last level: the stability probe of [`crate::evolver::stability`]
    /// (`script_fragment`), after `setsn()` so that the special normal is the
    /// one Newton used; None: no probe.
    pub(crate) stability: Option<crate::evolver::stability::Probe>,
    /// Converge cycles at level 0 (the continuation mesh). Level 0 creeps
    /// tangentially (E falls about 1.5e-4 per cycle, the virtual-work F12
    /// rises about 1e-3) and does not meet the convergence bar in 5 cycles;
    /// its value enters the estimate only as the coarse end of the
    /// extrapolation, where that creep lies far inside the claimed error.
    pub(crate) level0_cycles: u32,
    /// Grooming blocks between the continuation and level 0's first Newton
    /// phase (0: none, the line is left out).
    pub(crate) pre_newton_blocks: u32,
    /// Volume continuation at level 0 (volume control): the continuation and
    /// level 0's first convergence run at the first (total) volume, then
    /// Newton volume steps ([`volume_step_procedures`], at most
    /// [`VOLUME_STEP`] each) move it to the second, and level 0 is converged
    /// again there. None: the continuation goes to the target directly.
    pub(crate) volume_steps: Option<(f64, f64)>,
    /// After the volume steps: Newton bead steps from the first gap triple
    /// (s12, s13, s23; the datafile's bead positions) to the second
    /// ([`gap_step_lines`]). None: the beads stay where the datafile has them.
    pub(crate) gap_steps: Option<([f64; 3], [f64; 3])>,
    /// After the volume and gap steps: Newton volume steps along the branch
    /// (secant in P, each step clamped as [`volume_step_lines`]' steps) until
    /// the body's pressure is this, then the body is switched to fixed
    /// pressure and level 0 converged there ([`pressure_step_lines`]).
    pub(crate) pressure_steps: Option<f64>,
}

impl ScriptSpec {
    /// Name of the dump of level `l`.
    pub(crate) fn dump_name(l: u32) -> String {
        format!("three_L{l}.dmp")
    }
}

fn common(model: &ThreeModel, g_block: u32, h_tol: f64, max_hessian: u32, max_cycles: u32, guards: bool) -> Result<String> {
    let cap_cons: Vec<usize> = model.caps.iter().map(|c| c.constraint).collect();
    let free_where: Vec<String> = cap_cons.iter().map(|c| format!("not on_constraint {c}")).collect();
    let free_where = free_where.join(" and ");
    let mut checks = String::new();
    checks.push_str(&format!("  minclear := 1e9;\n  foreach vertex vv where {free_where} do {{\n"));
    for i in 0..3 {
        let [cx, cy, cz] = center_params(i);
        checks.push_str(&format!("    dd := sqrt((vv.x-{cx})^2 + (vv.y-{cy})^2 + (vv.z-{cz})^2) - 1; if dd < minclear then minclear := dd;\n"));
    }
    checks.push_str("  };\n  minpole := 1e9;\n");
    for cap in &model.caps {
        let [cx, cy, cz] = center_params(cap.bead);
        let p = cap.pole;
        checks.push_str(&format!(
            "  foreach vertex vv where on_constraint {} do {{ dd := 1 + ({})*(vv.x-{cx}) + ({})*(vv.y-{cy}) + ({})*(vv.z-{cz}); if dd < minpole then minpole := dd; }};\n",
            cap.constraint,
            num(p.x),
            num(p.y),
            num(p.z)
        ));
    }
    checks.push_str("  ghits := 0;\n");
    if guards {
        for i in 0..3 {
            let g = con_guard(i);
            checks.push_str(&format!("  foreach vertex vv where on_constraint {g} and hit_constraint {g} do ghits := ghits + 1;\n"));
        }
    }
    let mut move_contacts = String::new();
    for cap in &model.caps {
        let (mx, my) = match cap.bead {
            0 => ("m1x", "0"),
            1 => ("m2x", "0"),
            _ => ("m3x", "m3y"),
        };
        move_contacts.push_str(&format!("  set vertex x x + {mx} where on_constraint {};\n", cap.constraint));
        if my != "0" {
            move_contacts.push_str(&format!("  set vertex y y + {my} where on_constraint {};\n", cap.constraint));
        }
    }
    let mut vals = Values::new();
    vals.set("images", format!("{}", model.kind.copies()))
        .set("sn_filled", if model.morphology == Morphology::Dimer { "0" } else { "1" })
        .num("sn_margin", SN_MARGIN)
        .set("plane_z", CON_PLANE_Z.to_string())
        .set("g_block", g_block.to_string())
        .num("h_tol", h_tol)
        .set("max_hessian", max_hessian.to_string())
        .set("max_cycles", max_cycles.to_string())
        .set("checks", checks)
        .set("move_contacts", move_contacts)
        .set("free_where", free_where)
        .set("print_stage", StageLine::printf().to_string())
        .set("print_fail", FailLine::printf().to_string())
        .set("print_level", LevelLine::printf().to_string());
    fill("three_common.cmd", COMMON_TEMPLATE, &vals)
}

/// Default extra grooming blocks before the first Newton phase of the half
/// and full models, followed by weeding facets smaller than `EAR_WEED_AREA`.
/// After the continuation the half model's mirror boundary z = 0 on the outer
/// 23 meniscus (near (0.86, 0.99, 0)) can carry an "ear": a z = 0 vertex with
/// two mirror edges and a single sliver facet (area 8e-7, against a mean of
/// 6e-4). Moving that vertex in the plane changes the energy only through the
/// sliver, so the special-normal Hessian has a null mode there and the first
/// `hessian` step diverges (E to 1e9, then "vertex hits more constraints than
/// dimension of space"). Grooming and weeding remove it; Newton then converges
/// at levels 0 and 1 (README.md, three-bead section). The quarter model's script is unchanged.
pub const ASYM_PRE_NEWTON_BLOCKS: u32 = 40;

/// Facet area below which the pre-Newton `w` weeds (ears on the mirror).
pub(crate) const EAR_WEED_AREA: f64 = 1e-5;

/// The continuation stages of `spec`, one line each (`stage := k; ...`),
/// `after` appended to each stage's commands (the chimera prints its seam).
pub(crate) fn stage_lines(spec: &ScriptSpec, after: &str) -> String {
    let mut stages = String::new();
    for (k, st) in spec.stages.iter().enumerate() {
        let set_control = if spec.pressure_control {
            format!("body[1].pressure := {};", num(st.control))
        } else {
            format!("body[1].target := {};", num(st.control))
        };
        stages.push_str(&format!(
            "{}stage := {}; ctheta := {}; {} recalc; relax({}); checks(); report(); stagecheck();{after}\n",
            if st.refine_first { "r;\n" } else { "" },
            k + 1,
            num(st.theta0_deg.to_radians().cos()),
            set_control,
            spec.stage_blocks
        ));
    }
    stages
}

/// The start of every three-bead script (`templates/trimer/three_head.cmd`):
/// the common procedures and `spec.pre_refine` refinements, up to the
/// continuation stages.
pub(crate) fn script_head(model: &ThreeModel, spec: &ScriptSpec) -> Result<String> {
    let mut vals = Values::new();
    vals.set("common", common(model, spec.g_block, spec.h_tol, spec.max_hessian, spec.max_cycles, spec.guards)?)
        .set("pre", "r;\n".repeat(spec.pre_refine as usize));
    fill("three_head.cmd", HEAD_TEMPLATE, &vals)
}

/// The evolver command script (`.cmd`) of the continuation and refinement.
/// A generated script and its continuation part: everything before the
/// level section (`level := 0; ...`), which the dimer flow runs on its own
/// and follows with its relaxation instead of the levels.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ScriptParts {
    pub(crate) continuation: String,
    pub(crate) script: String,
}

/// The script and its continuation part.
pub(crate) fn script_parts(model: &ThreeModel, spec: &ScriptSpec) -> Result<ScriptParts> {
    let mut stages = stage_lines(spec, "");
    let mut levels = String::new();
    if spec.pre_newton_blocks > 0 {
        levels.push_str(&format!("relax({}); w {};\n", spec.pre_newton_blocks, num(EAR_WEED_AREA)));
    }
    // The level section starts here (`ScriptParts::continuation` ends just
    // before it; the dimer flow keeps the continuation and its guards). The guards go before the levels: they are
    // continuation aids, and a vertex resting near one (clearance 1.7e-5
    // after the half model's pre-Newton grooming) made the first Newton step
    // of level 1 end in evolver's ERROR 2552 (hessian setup) after failing
    // to project onto the guard. The level checks report any vertex inside a bead.
    let steps = if spec.volume_steps.is_some() || spec.gap_steps.is_some() || spec.pressure_steps.is_some() {
        levels.push_str(&volume_step_procedures(model, SQUEEZE_TOL)?);
        let mut st = String::from("\n");
        if let Some((from, to)) = spec.volume_steps {
            st.push_str(&volume_step_lines(from, to, model.kind.copies()));
        }
        if let Some((from, to)) = spec.gap_steps {
            st.push_str(&gap_step_lines(from, to, 501)?);
        }
        if let Some(p) = spec.pressure_steps {
            st.push_str(&pressure_step_lines(p));
        }
        st.push_str("converge_level(); ");
        st
    } else {
        String::new()
    };
    let levels_before = levels.len();
    levels.push_str(&format!(
        "level := 0; {}max_cycles := {}; converge_level(); {steps}checks(); level_out(); dump \"{}\";\n",
        if spec.guards { unset_guards_line() } else { String::new() },
        spec.level0_cycles,
        ScriptSpec::dump_name(0)
    ));
    if spec.levels > 0 {
        levels.push_str(&refined_levels(1..=spec.levels, spec.max_cycles, spec.pressure_target.is_some() || spec.pressure_steps.is_some() || spec.pressure_control)?);
    }
    if let Some(p) = &spec.stability {
        levels.push_str(&stability_lines(p)?);
    }
    if let Some(p) = spec.pressure_target {
        stages.push_str(&format!(
            "ptarget := {}; vprev := body[1].volume; pprev := body[1].pressure; vnew := vprev*(ptarget > pprev ? 1.1 : 0.9);\n\
for (pk := 0; pk < 12; pk++) {{\n\
  stage := 100 + pk; body[1].target := vnew; recalc; relax({}); checks(); report(); stagecheck();\n\
  pcur := body[1].pressure; vcur := body[1].volume;\n\
  if abs(pcur - ptarget) < 1e-4*abs(ptarget) then break;\n\
  slope := (vcur - vprev)/(pcur - pprev); vprev := vcur; pprev := pcur;\n\
  vnew := vcur + slope*(ptarget - pcur);\n\
  if vnew > 1.3*vcur then vnew := 1.3*vcur; if vnew < 0.7*vcur then vnew := 0.7*vcur;\n\
}};\n\
set body[1] pressure ptarget; recalc; relax({}); checks(); stage := 200; report();\n",
            num(p),
            spec.stage_blocks,
            spec.stage_blocks
        ));
    }
    let head = script_head(model, spec)?;
    // the template is `{{head}}{{stages}}\n{{levels}}...`
    let continuation = format!("{head}{stages}\n{}", &levels[..levels_before]);
    let mut vals = Values::new();
    vals.set("head", head).set("stages", stages).set("levels", levels);
    let script = fill("three.cmd", CMD_TEMPLATE, &vals)?;
    debug_assert!(script.starts_with(&continuation));
    Ok(ScriptParts { continuation, script })
}

/// Convergence of a refined level: as `converge_level`, but the first cycle
/// starts with Newton instead of grooming (the refined mesh inherits the
/// coarser level's tangential relaxation; two grooming blocks on it cost
/// 60 g steps, 8.8 s of level 1's 14 s, measured). The bar (a confirming g
/// block plus Newton changes E by < max(1e-9 |E|, 1e-2 |E - E_prev|)) is the
/// same; later cycles groom first as before. In pressure control every cycle
/// grooms first: Newton on the freshly refined fixed-pressure
/// surface met an indefinite Hessian (index 166) at level 1 and evolver
/// aborted (measured on the reference scene at its level-1 pressure).
/// (`templates/trimer/converge_refined.cmd`; `{{first_cycle_groom}}` is the
/// first-cycle grooming line.)
const CONVERGE_REFINED_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/trimer/converge_refined.cmd"));

/// Refine, converge, check, print and dump each level of `range`;
/// `groom_first` grooms before the first Newton too (pressure control).
fn refined_levels(range: std::ops::RangeInclusive<u32>, max_cycles: u32, groom_first: bool) -> Result<String> {
    let mut s = converge_refined_procedure(groom_first)?;
    s.push_str(&format!("max_cycles := {max_cycles};\n"));
    for l in range {
        s.push_str(&refined_level_line(l));
    }
    Ok(s)
}

/// The `converge_refined()` procedure of `templates/trimer/converge_refined.cmd`.
fn converge_refined_procedure(groom_first: bool) -> Result<String> {
    let mut vals = Values::new();
    vals.set("first_cycle_groom", if groom_first { "relax(2);" } else { "if cycles > 0 then relax(2);" });
    fill("converge_refined.cmd", CONVERGE_REFINED_TEMPLATE, &vals)
}

/// One refined level: refine, converge, check, print, dump.
fn refined_level_line(l: u32) -> String {
    format!("r;\nlevel := {l}; converge_refined(); checks(); level_out(); dump \"{}\";\n", ScriptSpec::dump_name(l))
}

/// The stability probe after the last level (special normal as Newton set it).
fn stability_lines(p: &crate::evolver::stability::Probe) -> Result<String> {
    Ok(format!("setsn();\n{}", crate::evolver::stability::script_fragment(p)?))
}

/// The script that continues a run from the dump of its level `level - 1`
/// (loaded as the datafile): refine once, converge with the refined-level
/// cycles, check, print `TRIMER level` and dump `three_L{level}.dmp`; then the
/// stability probe if asked. `e_prev_part` is the previous level's evolver
/// energy of the modelled part (the convergence bar's E_prev); `groom_first`
/// makes the first cycle groom before Newton (always so in pressure control).
pub(crate) fn continue_script(model: &ThreeModel, spec: &ScriptSpec, level: u32, e_prev_part: f64, groom_first: bool) -> Result<String> {
    let mut levels = format!("e_level := {};\n", num(e_prev_part));
    levels.push_str(&refined_levels(level..=level, spec.max_cycles, groom_first || spec.pressure_target.is_some() || spec.pressure_control)?);
    if let Some(p) = &spec.stability {
        levels.push_str(&stability_lines(p)?);
    }
    let spec = ScriptSpec { pre_refine: 0, ..spec.clone() };
    let mut vals = Values::new();
    vals.set("head", script_head(model, &spec)?).set("stages", "").set("levels", levels);
    fill("three.cmd", CMD_TEMPLATE, &vals)
}

/// The script of a restart from a converged level-0 dump (loaded as the
/// datafile; a sweep's warm start): the common procedures, `steps` (evolver
/// commands moving the loaded state to the new scene, e.g. the Newton volume
/// and bead steps of [`volume_step_procedures`]), then level 0 converged with
/// `level0_cycles` cycles of `converge_level`, checked, printed and dumped.
/// The refined-level procedure is defined but unused: the script text is
/// what the sweep recordings were made with.
pub(crate) fn restart_script(model: &ThreeModel, spec: &ScriptSpec, steps: &str, level0_cycles: u32) -> Result<String> {
    let mut levels = format!("e_level := {};\n", num(0.0));
    levels.push_str(&converge_refined_procedure(false)?);
    levels.push_str(&format!("max_cycles := {};\n{steps}", spec.max_cycles));
    levels.push_str(&format!("level := 0; max_cycles := {level0_cycles}; converge_level(); checks(); level_out(); dump \"{}\";\n", ScriptSpec::dump_name(0)));
    let spec = ScriptSpec { pre_refine: 0, ..spec.clone() };
    let mut vals = Values::new();
    vals.set("head", script_head(model, &spec)?).set("stages", "").set("levels", levels);
    fill("three.cmd", CMD_TEMPLATE, &vals)
}

/// Evolver commands removing the one-sided guard constraints from every
/// vertex, edge and facet, then `recalc` (one line).
fn unset_guards_line() -> String {
    let mut s = String::new();
    for el in ["vertex", "edge", "facet"] {
        for i in 0..3 {
            s.push_str(&format!("unset {el} constraint {}; ", con_guard(i)));
        }
    }
    s.push_str("recalc; ");
    s
}

/// Free vertices closer than this to a bead (at level 0) are merged into
/// the contact line by [`volume_step_procedures`]' `squeeze()`. Measured at
/// s12 = 0.1, theta0 = 5 deg, quarter model, level 0 (1536 facets): after
/// Newton steps of -0.005 in V from 0.2 the first free row next to bead 2's
/// receding contact line in the throat closes onto the sphere (clearance
/// 7.5e-4, 5e-4, 2.4e-4, 5.9e-5 at V = 0.195 ... 0.18, then Newton
/// diverges); legitimate first-row clearances there are about 1e-3.
pub(crate) const SQUEEZE_TOL: f64 = 3e-4;

/// Least distance (bead radii) by which every vertex in the mirror plane
/// z = 0 stays outside the triangle the trimer's special normal is taken from
/// (`setsn` in `three_common.cmd` shrinks the triangle of centres about its
/// incentre when a z = 0 vertex comes closer). Why: the outer 12 meniscus
/// recedes through the line of centres of beads 1, 2 where the trimer folds
/// or turns into the dimer; on the unshrunk triangle its vertices get the
/// vertical normal, tangent to the nearly vertical meniscus. At s12 = 0.25,
/// V = 0.33 the meniscus was 0.0015 outside and its vertices up to z = 0.05
/// had normals 60-88 degrees off the surface normal; one volume step on,
/// Newton's Hessian was indefinite (index 3 to 388) and evolver aborted
/// (ERROR 2552). The meniscus profile there is vertical up to z of about 0.03
/// and turns with a radius of about 0.15: a margin of 0.05 tilts the normal
/// at z = 0.023 by 25 degrees instead of 88. States whose z = 0 vertices all
/// lie 0.05 or more outside keep the unshrunk field (and their eigenvalues).
pub(crate) const SN_MARGIN: f64 = 0.05;

/// Largest change of the total volume per Newton volume step at level 0:
/// from the converged reference trimer a step of -0.01 made the first
/// Newton step indefinite (evolver ERROR 2552), -0.005 converged in 2-3
/// Newton steps each, down to V = 0.12 with `squeeze()` (measured as above).
pub const VOLUME_STEP: f64 = 0.005;

/// Largest relative change of the volume per step (with [`VOLUME_STEP`],
/// whichever is smaller). Measured at s12 = 0.1: steps of 0.005 failed
/// below V = 0.12 (first Newton step of 0.12 -> 0.115 indefinite, index 7),
/// steps of 0.0025 (2.1-3 % there) converged in 3-4 Newton steps each down
/// to V = 0.0825.
pub const VOLUME_STEP_REL: f64 = 0.02;

/// The search shared by both squeezes: for each vertex `where` all of
/// `free_where`, the nearest bead within `squeeze_tol` (`sqb`, 1-based, 0
/// for none) and, if there is one, the shortest edge to a contact vertex
/// on that bead that also meets every condition of `neighbour_extra`
/// (`sqe`, 0 for none). Evolver text that opens the vertex loop and the
/// `if sqb > 0` block; the caller writes the merge and closes both.
fn merge_search(model: &ThreeModel, free_where: &[String], neighbour_extra: &[String]) -> String {
    let mut s = format!("  foreach vertex vv where {} do {{\n    sqb := 0; sqd := squeeze_tol;\n", free_where.join(" and "));
    for i in 0..3 {
        let [cx, cy, cz] = center_params(i);
        s.push_str(&format!("    dd := sqrt((vv.x-{cx})^2 + (vv.y-{cy})^2 + (vv.z-{cz})^2) - 1; if dd < sqd then {{ sqd := dd; sqb := {}; }};\n", i + 1));
    }
    s.push_str("    if sqb > 0 then {\n      sqbest := 1e30; sqe := 0;\n");
    for i in 0..3 {
        let cons: Vec<String> = model.caps.iter().filter(|c| c.bead == i).map(|c| format!("sqv.on_constraint {}", c.constraint)).collect();
        if cons.is_empty() {
            continue;
        }
        let mut cond = format!("sqv.id != vv.id and ({})", cons.join(" or "));
        for m in neighbour_extra {
            cond.push_str(" and ");
            cond.push_str(m);
        }
        s.push_str(&format!(
            "      if sqb == {} then foreach vv.edge sqedge do {{ foreach sqedge.vertex sqv where {cond} do {{ if sqedge.length < sqbest then {{ sqbest := sqedge.length; sqe := sqedge.id; }}; }}; }};\n",
            i + 1
        ));
    }
    s
}

/// The procedures of Newton continuation in volume at a fixed mesh:
/// `squeeze()` and `vstep(target_of_part)`.
///
/// A receding contact line at a small contact angle sweeps into the first
/// row of free vertices next to it: Newton moves each vertex along its
/// special normal only, so a free vertex cannot slide out of the way and
/// ends up on (then inside) the sphere, and the next Hessian is indefinite.
/// `squeeze()` merges every free vertex (off the mirror planes) within
/// `squeeze_tol` of a bead into its nearest contact-line neighbour on that
/// bead (evolver `delete` of the edge between them: the contact vertex
/// stays, the contact line loses no vertex). `vstep(v)` sets the part's
/// target volume to v, then grooms, Newton, squeeze, grooms, Newton, and
/// checks: a failed geometry check or a Newton that did not meet `h_tol`
/// prints `TRIMER fail` and stops the run.
pub(crate) fn volume_step_procedures(model: &ThreeModel, squeeze_tol: f64) -> Result<String> {
    let mut free: Vec<String> = model.caps.iter().map(|c| format!("not on_constraint {}", c.constraint)).collect();
    free.extend(model.mirrors.iter().map(|m| format!("not on_constraint {}", m.constraint)));
    let mut s = format!("squeeze_tol := {};\nnsqueeze := 0; sqb := 0; sqd := 0; sqe := 0; sqbest := 0;\n", num(squeeze_tol));
    s.push_str("procedure squeeze() {\n  nsqueeze := 0;\n");
    s.push_str(&merge_search(model, &free, &[]));
    s.push_str("      if sqe > 0 then { delete edge[sqe]; nsqueeze := nsqueeze + 1; };\n    };\n  };\n}\n");
    // Mirror crossing: the lowest signed distance of a free vertex (off
    // that mirror) from each mirror plane, on the modelled side positive.
    // Below zero the surface has passed through its own mirror image: for
    // z = 0 that is the throat lamella closing (h < 0), the trimer's burst.
    s.push_str("minmirror := 0; mirrorhit := 0;\nprocedure mirrorcheck() {\n  minmirror := 1e9; mirrorhit := 0;\n");
    for m in &model.mirrors {
        let n = m.normal;
        s.push_str(&format!(
            "  foreach vertex vv where {} and not on_constraint {} do {{ dd := ({})*vv.x + ({})*vv.y + ({})*vv.z; if dd < minmirror then {{ minmirror := dd; mirrorhit := {}; }}; }};\n",
            model.caps.iter().map(|c| format!("not on_constraint {}", c.constraint)).collect::<Vec<_>>().join(" and "),
            m.constraint,
            num(n.x),
            num(n.y),
            num(n.z),
            m.constraint
        ));
    }
    s.push_str("}\n");
    let mut vals = Values::new();
    vals.set("print_step", StepLine::printf().to_string())
        .set("print_burst", BurstLine::printf().to_string())
        .set("print_fail", FailLine::printf().to_string());
    s.push_str(&fill("step_procedures.cmd", STEP_TEMPLATE, &vals)?);
    Ok(s)
}

/// `settle()` after a change of the target volume or of the bead positions:
/// groom, Newton, squeeze, groom, Newton, then the checks. A crossed mirror
/// prints `TRIMER burst stage V minmirror mirror_constraint`, a Newton that
/// did not meet `h_tol` or a failed geometry check prints `TRIMER fail`;
/// both stop the run. `vstep(v)` sets the part's target volume, `bstep()`
/// moves the beads by (m1x, 0), (m2x, 0), (m3x, m3y) (`move_beads`); each
/// then settles.
const STEP_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/trimer/step_procedures.cmd"));

/// Largest change of a gap per Newton bead step ([`gap_step_lines`]).
/// Measured from the converged level-0 trimer at s12 = 0.1, V = 0.2
/// (quarter model, bead 3 touching): steps of 0.01 in s12 failed at
/// s12 = 0.14 (first Newton step indefinite, index 11; with 10 grooming
/// blocks per step at 0.16); steps of 0.0025 went on to s12 = 0.1775.
pub const GAP_STEP: f64 = 0.0025;

/// Newton bead steps that move the beads from gaps `from` to gaps `to`:
/// gaps interpolated linearly (at most [`GAP_STEP`] per step in any gap),
/// the bead centres of each intermediate triple placed as in
/// `Scene::three_beads`, each step a `stage := k; m1x := ...; bstep();`
/// line (stage numbers from `first_stage`). The mesh moves with the beads
/// (`move_beads`), then settles.
pub(crate) fn gap_step_lines(from: [f64; 3], to: [f64; 3], first_stage: usize) -> Result<String> {
    let dg = (0..3).map(|k| (to[k] - from[k]).abs()).fold(0.0, f64::max);
    let n = if dg < 1e-12 { 0 } else { (dg / GAP_STEP - 1e-9).ceil().max(1.0) as usize };
    let centres = |t: f64| -> Result<Vec<Point3<f64>>> {
        // (touching pairs come out of `Scene::gaps3` as +-1e-16: clamp)
        let g: Vec<f64> = (0..3).map(|k| (from[k] + t * (to[k] - from[k])).max(0.0)).collect();
        // (the placement does not depend on the angle, volume or morphology)
        let sc = Scene::three_beads(crate::scene::Gaps3 { s12: g[0], s13: g[1], s23: g[2] }, 5.0, crate::scene::Control::Volume(1.0), Morphology::Trimer)?;
        Ok(sc.beads.iter().map(|b| b.center).collect())
    };
    let mut prev = centres(0.0)?;
    let mut s = String::new();
    for k in 1..=n {
        let c = centres(k as f64 / n as f64)?;
        let m = |i: usize| c[i] - prev[i];
        s.push_str(&format!(
            "stage := {}; m1x := {}; m2x := {}; m3x := {}; m3y := {}; bstep();\n",
            first_stage + k - 1,
            num(m(0).x),
            num(m(1).x),
            num(m(2).x),
            num(m(2).y)
        ));
        prev = c;
    }
    Ok(s)
}

/// Free vertices closer than this to a bead are merged into the contact
/// line by [`mirror_squeeze_procedures`]' `squeeze_m()` (as [`SQUEEZE_TOL`]
/// for the trimer). Measured on the dimer (V = 0.13, s12 = 0, theta0 = 5
/// deg, quarter model): after Newton steps from the flow state, the first
/// free rows ahead of the neck's receding contact line on bead 3 come to
/// 1e-5..2e-4 from the sphere or inside it (down to -3.8e-4), while the
/// clearances left after merging are 3e-4..5e-4.
pub(crate) const MIRROR_SQUEEZE_TOL: f64 = 3e-4;

/// Most Newton steps of `newton_sq()` at one call (merges restart the count
/// of converged steps, not this cap).
pub(crate) const NEWTON_SQ_MAX_STEPS: u32 = 20;

/// Newton with merging of squeezed vertices, mirror planes included:
/// evolver text defining `squeeze_m()`, `squeeze_all()` and `newton_sq()`
/// (after the common procedures: `setsn`, `h_tol`, `hcap`, ...).
///
/// `squeeze_m()` is [`volume_step_procedures`]' `squeeze()` extended to the
/// vertices on the mirror planes: every free vertex (on no cap constraint)
/// within `squeeze_tol` of a bead, or inside it, is merged into its nearest
/// contact-line neighbour on that bead (`delete edge`; the contact vertex
/// survives) that lies on every mirror plane the free vertex lies on, so a
/// contact vertex on a mirror stays on it and a free vertex on a mirror is
/// merged only along that mirror (a vertex on two mirrors, the seam, is never
/// merged). `nsqueeze` counts the vertices actually removed (from
/// `vertex_count`). `squeeze_all()` repeats it until nothing merges (at most
/// 10 rounds: a merge can bring another squeezed vertex next to the contact
/// line). `newton_sq()` runs plain `hessian` steps with the special normal,
/// each followed by `squeeze_all()`; a step that merged anything does not
/// count as converged; it stops when a step changes E by at most `h_tol` with
/// no merge, or after `max_steps` steps (then `hcap` = 1, as `newton()`).
/// Totals: `nsteps` (steps), `nmerge_newton` (vertices merged).
///
/// The trimer's `squeeze()` skips the mirror planes; the dimer needs them:
/// its receding contact line is the neck's on bead 3 in the mirror x = 0.
pub(crate) fn mirror_squeeze_procedures(model: &ThreeModel, squeeze_tol: f64, max_steps: u32) -> String {
    let free: Vec<String> = model.caps.iter().map(|c| format!("not on_constraint {}", c.constraint)).collect();
    let mirrors: Vec<String> = model.mirrors.iter().map(|m| format!("(sqv.on_constraint {c} or not vv.on_constraint {c})", c = m.constraint)).collect();
    let mut s = format!(
        "squeeze_tol := {};\nnsqueeze := 0; sqb := 0; sqd := 0; sqe := 0; sqbest := 0; sqvc := 0; sqround := 0; sqn := 0; nsteps := 0; nmerge_newton := 0;\n",
        num(squeeze_tol)
    );
    s.push_str("procedure squeeze_m() {\n  sqvc := vertex_count;\n");
    s.push_str(&merge_search(model, &free, &mirrors));
    s.push_str("      if sqe > 0 then delete edge[sqe];\n    };\n  };\n  nsqueeze := sqvc - vertex_count;\n}\n");
    s.push_str(&format!(
        r#"procedure squeeze_all() {{
  sqround := 0; sqn := 0;
  do {{ squeeze_m(); sqn := sqn + nsqueeze; sqround := sqround + 1; }} while (nsqueeze > 0) and (sqround < 10);
  nsqueeze := sqn;
}}
procedure newton_sq() {{
  setsn();
  hessian_special_normal on;
  nsteps := 0; nmerge_newton := 0; hde := 1e30;
  while (nsteps < {max_steps}) and (hde > h_tol) do {{
    e_prev := total_energy;
    hessian;
    hde := abs(total_energy - e_prev);
    nsteps := nsteps + 1;
    squeeze_all();
    if nsqueeze > 0 then {{ nmerge_newton := nmerge_newton + nsqueeze; hde := 1e30; setsn(); }};
  }};
  hcap := 0;
  if hde > h_tol then hcap := 1;
  hessian_special_normal off;
}}
"#
    ));
    s
}

/// The Newton volume steps from total volume `from` to `to` (totals; the
/// part's targets are `/ copies`): each at most [`VOLUME_STEP`] and at most
/// [`VOLUME_STEP_REL`] of the current volume, the last one landing on `to`,
/// as `stage := 300 + k; vstep(...)` lines (stage numbers 301, 302, ...).
pub(crate) fn volume_step_lines(from: f64, to: f64, copies: f64) -> String {
    let mut s = String::new();
    for (k, v) in volume_step_targets(from, to).iter().enumerate() {
        s.push_str(&format!("stage := {}; vstep({});\n", 301 + k, num(v / copies)));
    }
    s
}

/// Newton volume steps to the pressure `p`: a secant in P over the
/// branch's volume (the first step 2% towards larger V when P must rise),
/// each step clamped to [`VOLUME_STEP`] and [`VOLUME_STEP_REL`] of V and
/// solved by `vstep` (stages 401, 402, ...), until |P - p| < 1e-4 |p| (at
/// most 80 steps; farther than 1e-3 |p| then is `TRIMER fail`); then the
/// body is switched to fixed pressure p and level 0 relaxes at it. The
/// slope dV/dP is updated only from steps that change P by more than
/// 1e-3 |p|: the pressure after a step scatters by about 5e-4 (the mesh
/// changes by merges and grooming), and a secant on that scatter wandered
/// (measured at s12 = 0.1, P = -6.909). (The direct continuation's secant
/// relaxes by gradient steps between jumps of up to 30% in V.)
pub(crate) fn pressure_step_lines(p: f64) -> String {
    format!(
        "ptarget := {}; vprev := body[1].volume; pprev := body[1].pressure; vcur := vprev; pcur := pprev; dvdp := 0;\n\
vnew := vcur*(ptarget > pcur ? 1.02 : 0.98);\n\
for (pk := 0; pk < 80; pk++) {{\n\
  if abs(pcur - ptarget) < 1e-4*abs(ptarget) then break;\n\
  slope := minimum({step}/images, {rel}*vcur);\n\
  if vnew > vcur + slope then vnew := vcur + slope; if vnew < vcur - slope then vnew := vcur - slope;\n\
  stage := 401 + pk; vstep(vnew);\n\
  pcur := body[1].pressure; vcur := body[1].volume;\n\
  if abs(pcur - pprev) > 1e-3*abs(ptarget) then dvdp := (vcur - vprev)/(pcur - pprev);\n\
  vnew := vcur + dvdp*(ptarget - pcur);\n\
  vprev := vcur; pprev := pcur;\n\
}};\n\
if abs(body[1].pressure - ptarget) > 1e-3*abs(ptarget) then {{ {fail}; quit 0; }};\n\
set body[1] pressure ptarget; recalc;\n",
        num(p),
        step = num(VOLUME_STEP),
        fail = FailLine::printf().expr("stage", "400 + pk"),
        rel = num(VOLUME_STEP_REL)
    )
}

/// The total volumes of [`volume_step_lines`]' steps (empty when `from == to`).
pub fn volume_step_targets(from: f64, to: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut v = from;
    let sign = (to - from).signum();
    while (to - v) * sign > 1e-12 {
        let dv = VOLUME_STEP.min(VOLUME_STEP_REL * v.abs());
        // the last step lands on the target; a remainder below a tenth of
        // a step is folded into the previous one (no needless tiny step)
        v = if (to - v) * sign <= dv * 1.1 { to } else { v + sign * dv };
        out.push(v);
    }
    out
}

/// One rigid displacement of the beads for the energy route.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BeadMove {
    pub(crate) m1x: f64,
    pub(crate) m2x: f64,
    pub(crate) m3x: f64,
    pub(crate) m3y: f64,
}

/// The energy-route script: from the loaded dump, apply each move in turn
/// (moves are cumulative), re-converge with Newton, print `TRIMER e<k> E hde`.
pub(crate) fn energy_script(model: &ThreeModel, moves: &[BeadMove], h_tol: f64, max_hessian: u32) -> Result<String> {
    // The guards go first: they are continuation aids (nothing rests on them
    // at the converged state), and one-sided constraints under Newton after a
    // move made evolver fail at level 2 (see driver::three::energy_route_dump).
    let unset = format!("{}\n", unset_guards_line());
    let mut text = String::new();
    for (k, m) in moves.iter().enumerate() {
        text.push_str(&format!(
            "m1x := {}; m2x := {}; m3x := {}; m3y := {}; move_beads(); newton(); checks();\n{};\n",
            num(m.m1x),
            num(m.m2x),
            num(m.m3x),
            num(m.m3y),
            EnergyMoveLine::printf().key(format!("{}{}", EnergyMoveLine::KEY, k + 1))
        ));
    }
    let mut vals = Values::new();
    vals.set("common", common(model, 20, h_tol, max_hessian, 1, false)?)
        .set("unset_guards", unset)
        .set("print_e0", EnergyStartLine::printf().to_string())
        .set("moves", text);
    fill("three_energy.cmd", ENERGY_TEMPLATE, &vals)
}

/// A continuation from a large contact angle and the start volume down to the
/// target angle and volume: n + 1 stages, theta0 and the volume moved together,
/// both quadratic in the stage index (small steps near the small target angle).
pub(crate) fn continuation(theta_start: f64, v_start: f64, theta: f64, v: f64, n: usize) -> Vec<Stage> {
    (0..=n)
        .map(|k| {
            let t = k as f64 / n as f64;
            // Quadratic in t: small steps near the small target angle.
            let w = (1.0 - t) * (1.0 - t);
            Stage { theta0_deg: theta + (theta_start - theta) * w, control: v + (v_start - v) * w, refine_first: false }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Control, Gaps3};

    fn reference() -> Scene {
        Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap()
    }

    /// The trimer's special normal (`setsn`, real evolver) on the quarter
    /// start at s12 = 0.25: the outer 12 meniscus's point on both mirrors,
    /// moved 0.01 across the line of centres of beads 1, 2 (where the receding
    /// meniscus goes at V 0.3275), keeps a normal across the meniscus, -y,
    /// instead of the unshrunk triangle's vertical one (tangent to it and
    /// frozen on the mirror z = 0: the ERROR 2552 abort); left where the start
    /// has it (more than SN_MARGIN outside), its normal is the unshrunk
    /// triangle's, and a vertex above the throat keeps the vertical.
    #[test]
    fn special_normal_crosses_the_line_of_centres_with_the_meniscus() {
        use crate::evolver::runner::{EvolverJob, EvolverRunner, ProcessRunner};
        let scene = Scene::three_beads(Gaps3 { s12: 0.25, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.33), Morphology::Trimer).unwrap();
        let model = ThreeModel::new(&scene, ModelKind::Quarter).unwrap();
        let start = TrimerStart::default();
        let mesh = trimer_start(&model, &start).unwrap();
        let ck = check_start(&model, &mesh, &start);
        let spec = DatafileSpec { theta0_deg: 50.0, volume_part: Some(ck.volume_part), pressure: None, title: "sn".into(), guards: false };
        let fe = datafile(&model, &mesh, &spec).unwrap();
        let show = |tag: &str| format!("foreach vertex vv where on_constraint {CON_PLANE_Z} and on_constraint {CON_PLANE_X} do printf \"{tag} %.12g %.12g %.12g %.12g\\n\", vv.y, vv.snv[1], vv.snv[2], vv.snv[3];\n");
        let top = "foreach vertex vv where vv.z > 0.2 and abs(vv.x) < 0.05 and vv.y > 0.3 and vv.y < 0.7 do printf \"TOP %.12g %.12g %.12g\\n\", vv.snv[1], vv.snv[2], vv.snv[3];\n";
        let script = format!(
            "{}\nsetsn();\n{}{top}set vertex y 0.01 where on_constraint {CON_PLANE_Z} and on_constraint {CON_PLANE_X};\nsetsn();\n{}{top}quit 0\n",
            common(&model, 20, 1e-12, 10, 1, false).unwrap(),
            show("OUT"),
            show("IN")
        );
        let runner = ProcessRunner::locate(None, crate::evolver::runner::Precision::Double, None).expect("evolver is installed (apt-get install -y evolver-nox)");
        let job = EvolverJob { name: "sn".into(), datafile: fe, script, outputs: vec![], timeout: std::time::Duration::from_secs(60) };
        let log = runner.run(&job).unwrap().log;
        let rows = |tag: &str| -> Vec<Vec<f64>> {
            log.lines().filter_map(|l| l.strip_prefix(tag)).map(|r| r.split_whitespace().map(|x| x.parse().unwrap()).collect()).collect()
        };
        let (out, inside, top) = (rows("OUT "), rows("IN "), rows("TOP "));
        assert!(out.len() == 1 && inside.len() == 1 && top.len() >= 2, "{out:?} {inside:?} {top:?}\n{log}");
        // the start's meniscus point lies beyond the margin: the unshrunk field, exactly -y
        assert!(out[0][0] < -SN_MARGIN && (out[0][2] + 1.0).abs() < 1e-12, "{out:?}");
        assert!(inside[0][0] == 0.01 && (inside[0][2] + 1.0).abs() < 1e-12 && inside[0][3].abs() < 1e-12, "inside the triangle: {inside:?}");
        for t in &top {
            assert!(t[2] > 0.999, "above the throat the normal stays vertical: {t:?}");
        }
    }

    #[test]
    fn start_mesh_is_outside_and_on_spheres() {
        for kind in [ModelKind::Quarter, ModelKind::Half, ModelKind::Full] {
            let model = ThreeModel::new(&reference(), kind).unwrap();
            let start = TrimerStart::default();
            let mesh = trimer_start(&model, &start).unwrap();
            let ck = check_start(&model, &mesh, &start);
            assert!(ck.min_clearance > 0.0, "{kind:?} {ck:?}");
            assert!(ck.max_sphere_error < 1e-12, "{kind:?} {ck:?}");
            assert!(ck.volume_part > 0.0, "{kind:?} {ck:?}");
            if std::env::var("TRIMER_DEBUG_FE").is_ok() {
                let spec = DatafileSpec { theta0_deg: 50.0, volume_part: Some(ck.volume_part), pressure: None, title: "debug".into(), guards: std::env::var("GUARDS").is_ok() };
                let fe = datafile(&model, &mesh, &spec).unwrap();
                std::fs::write(format!("/tmp/three_{kind:?}.fe"), fe).unwrap();
                eprintln!("{kind:?}: {ck:?} facets {}", mesh.facets.len());
            }
        }
    }

    /// The dimer's quarter model: free vertices (on no cap) are candidates,
    /// mirror vertices included; a merge partner must be on a cap of the
    /// nearest bead and on every mirror the free vertex is on; bead 1 (no
    /// cap in the quarter) gets no merge line.
    #[test]
    fn mirror_squeeze_keeps_merges_on_the_mirrors() {
        let scene = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.13), Morphology::Dimer).unwrap();
        let model = ThreeModel::new(&scene, ModelKind::Quarter).unwrap();
        let text = mirror_squeeze_procedures(&model, MIRROR_SQUEEZE_TOL, NEWTON_SQ_MAX_STEPS);
        let caps: Vec<usize> = model.caps.iter().map(|c| c.constraint).collect();
        assert!(!caps.is_empty() && !model.mirrors.is_empty());
        let filter = caps.iter().map(|c| format!("not on_constraint {c}")).collect::<Vec<_>>().join(" and ");
        assert!(text.contains(&format!("foreach vertex vv where {filter} do")), "{text}");
        for m in &model.mirrors {
            assert!(text.contains(&format!("(sqv.on_constraint {c} or not vv.on_constraint {c})", c = m.constraint)), "{text}");
            assert!(!text.contains(&format!("not on_constraint {} and", m.constraint)), "mirror vertices must be candidates: {text}");
        }
        for bead in 0..3 {
            let has_cap = model.caps.iter().any(|c| c.bead == bead);
            assert_eq!(text.contains(&format!("if sqb == {} then", bead + 1)), has_cap, "bead {bead}");
        }
        assert!(text.contains(&format!("while (nsteps < {NEWTON_SQ_MAX_STEPS})")));
    }
}
