//! Mesh export: the liquid surface as a whole, and the beads, written for a
//! viewer (ParaView, Blender, MeshLab) or a script.
//!
//! Owns three things:
//! - [`unfold`]: the whole liquid surface from the modelled part of a mesh
//!   engine (a [`Mesh`] cut by the model's mirror planes: 1/8 bridge x = y =
//!   z = 0, trimer quarter x = z = 0, half z = 0, full none). Every element of
//!   the reflection group ([`crate::forces`]' own, the one the force
//!   reassembly uses) is applied to every facet; an orientation-reversing
//!   element (an odd number of reflections) also reverses the facet's vertex
//!   order, so the whole surface keeps one orientation. Vertices that land
//!   within [`MERGE_FRACTION`] of the shortest facet edge of each other (the
//!   seam vertices on the mirror planes, which are their own images) are
//!   merged, so the seams close and no vertex is duplicated. The result is
//!   checked to be an oriented surface (each edge used at most once in each
//!   direction): mirror planes that do not cut the modelled part out of the
//!   whole make overlapping images and are refused.
//! - [`axisym_bridge_surface`] / [`revolve`]: the exact engine's two-bead
//!   bridge as a surface of revolution about the x axis, from the meridian
//!   [`AxisymBridge::profile`] samples (contact line to mid-plane, mirrored to
//!   the other bead), running from contact circle to contact circle; and
//!   [`TriSurface::placed`] to put it between any pair of beads.
//! - [`LiquidSurface`]: what a solve hands out (`Solution::output.surface`,
//!   asked for with `engine::Options::surface`): a mesh model with its
//!   mirrors, or exact bridges placed between their pairs
//!   ([`PlacedBridge`]); [`LiquidSurface::whole`] makes it whole.
//! - [`bead_sphere`] (an icosphere), and the writers: [`MeshExport`] /
//!   [`write_mesh`], the format chosen by the extension ([`MeshFormat`]).
//!
//! Orientation, in every surface and file: triangles run counter-clockwise
//! seen from outside, so the right-hand normal points out of the liquid (as
//! the body orientation of a [`Mesh`] says: a body uses its facets with the
//! outward normal, reversed where its `(facet, reversed)` entry says so) and
//! out of each bead. Positions are in units of the bead radius R.
//!
//! Files. The liquid surface is one object named `liquid`; with
//! [`ExportOptions::beads`] each bead is a sphere of its own:
//! - `.obj` (Wavefront): `o liquid`, then `o bead1`, `o bead2`, ... in the same
//!   file (1-based indices, global over the objects, as the format has it).
//! - `.ply` (ASCII 1.0), `.vtk` (legacy ASCII `POLYDATA`), `.vtu` (VTK XML
//!   `UnstructuredGrid`, ASCII): the file holds the liquid alone; the beads go
//!   to the companion file `NAME.beads.EXT` beside it (`out/a.vtk` ->
//!   `out/a.beads.vtk`), all beads in one mesh with an integer cell field
//!   `bead` (1-based bead number: a face property in .ply, `CELL_DATA` in
//!   .vtk, `CellData` in .vtu) so a viewer can colour or threshold them
//!   (VTK's and so ParaView's PLY reader drops unknown face properties: use
//!   .vtk or .vtu there to get the field).
//!
//! Checked readers (ignored tests in tests/export.rs): VTK 9.7's readers, the
//! ones ParaView uses, read all four formats; meshio 5.3 reads .obj, .ply and
//! .vtu (not legacy POLYDATA .vtk, which it does not support).
//!
//! Durable writes: [`MeshExport::create`] checks the extension and creates the
//! temporary files in the target directory before any work (so a bad name or
//! an unwritable directory fails at once, not after a solve);
//! [`MeshExport::finish`] writes them, syncs them to disk and renames them
//! over the targets (companion first), so a reader never sees a half-written
//! file and an earlier file of the same name survives a failed run.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::{Point3, Rotation3, Vector3};
use tempfile::NamedTempFile;

use crate::axisym::AxisymBridge;
use crate::error::{Result, TrimerError};
use crate::forces::{reflection_group, Mirror};
use crate::mesh::Mesh;
use crate::scene::Bead;

/// Vertices closer than this fraction of the mesh's shortest facet edge are
/// one vertex after unfolding. Seam vertices and their images coincide to
/// rounding (1e-16 R) or to evolver's constraint tolerance (~1e-10 R), while
/// distinct vertices are at least one edge apart.
pub const MERGE_FRACTION: f64 = 1e-3;

/// Largest icosphere subdivision level for a bead (20 * 4^6 = 81920 triangles).
pub const MAX_BEAD_SUBDIVISIONS: u32 = 6;

/// Largest number of azimuthal segments of a surface of revolution.
pub const MAX_AZIMUTH_SEGMENTS: usize = 4096;

/// A triangulated surface ready to write: positions (units of R) and
/// triangles (indices into `vertices`, counter-clockwise seen from outside).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriSurface {
    pub vertices: Vec<Point3<f64>>,
    pub triangles: Vec<[usize; 3]>,
}

impl TriSurface {
    fn corners(&self, t: &[usize; 3]) -> [Point3<f64>; 3] {
        t.map(|i| self.vertices[i])
    }

    /// Sum of the triangles' vector areas (normal times area). For an open
    /// surface it equals (1/2) sum over its boundary edges of a x b; zero
    /// for a closed one.
    pub fn vector_area(&self) -> Vector3<f64> {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = self.corners(t);
                0.5 * (b - a).cross(&(c - a))
            })
            .sum()
    }

    /// Total area.
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = self.corners(t);
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .sum()
    }

    /// (1/3) sum of r . n dA over the triangles (det(a, b, c) / 6 each): the
    /// enclosed volume of a closed surface; for an open one, the flux part of
    /// the volume (as [`Mesh::body_facet_volume`]).
    pub fn flux_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = self.corners(t).map(|p| p.coords);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Appends `other` (its indices shifted).
    pub fn append(&mut self, other: &TriSurface) {
        let k = self.vertices.len();
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles.extend(other.triangles.iter().map(|t| t.map(|i| i + k)));
    }

    /// The surface moved rigidly (a proper rotation, so the orientation stays)
    /// so that the origin goes to `origin` and the x axis to `axis`: puts a
    /// bridge built about the x axis ([`axisym_bridge_surface`]) between any
    /// pair of beads (origin: the midpoint of the centres; axis: the line of
    /// centres).
    pub fn placed(&self, origin: Point3<f64>, axis: Vector3<f64>) -> Result<TriSurface> {
        if !(axis.norm() > 0.0 && axis.iter().all(|x| x.is_finite())) {
            return Err(TrimerError::invalid("bridge axis", format!("{:?}", axis.as_slice()), "a finite non-zero vector"));
        }
        let rot = Rotation3::rotation_between(&Vector3::x(), &axis)
            // Only undefined for axis = -x: a half turn about z.
            .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI));
        Ok(TriSurface {
            vertices: self.vertices.iter().map(|p| origin + rot * p.coords).collect(),
            triangles: self.triangles.clone(),
        })
    }

    fn check_indices(&self, what: &str) -> Result<()> {
        let n = self.vertices.len();
        if let Some(t) = self.triangles.iter().find(|t| t.iter().any(|&i| i >= n)) {
            return Err(TrimerError::invalid(what, format!("triangle {t:?}"), format!("vertex indices below {n}")));
        }
        if let Some(p) = self.vertices.iter().find(|p| !p.iter().all(|x| x.is_finite())) {
            return Err(TrimerError::invalid(what, format!("vertex {:?}", p.coords.as_slice()), "finite coordinates"));
        }
        Ok(())
    }
}

/// Merges points closer than `tol` (first come is kept), by a hash grid of
/// cell size `tol`: a point within `tol` lies in one of the 27 cells around.
struct Merger {
    tol: f64,
    cells: HashMap<[i64; 3], Vec<usize>>,
    points: Vec<Point3<f64>>,
}

impl Merger {
    fn new(tol: f64) -> Merger {
        Merger { tol, cells: HashMap::new(), points: Vec::new() }
    }

    fn cell(&self, p: &Point3<f64>) -> [i64; 3] {
        [p.x, p.y, p.z].map(|x| (x / self.tol).floor() as i64)
    }

    fn insert(&mut self, p: Point3<f64>) -> usize {
        let [i, j, k] = self.cell(&p);
        for di in -1..=1 {
            for dj in -1..=1 {
                for dk in -1..=1 {
                    if let Some(list) = self.cells.get(&[i + di, j + dj, k + dk])
                        && let Some(&q) = list.iter().find(|&&q| (self.points[q] - p).norm() <= self.tol)
                    {
                        return q;
                    }
                }
            }
        }
        self.points.push(p);
        let q = self.points.len() - 1;
        self.cells.entry([i, j, k]).or_default().push(q);
        q
    }
}

/// The first directed edge used twice in the same direction, or an
/// undirected edge used by more than two triangles: either means the
/// triangles are not one consistently oriented surface.
fn orientation_defect(triangles: &[[usize; 3]]) -> Option<(usize, usize)> {
    let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let e = (t[k], t[(k + 1) % 3]);
            let n = directed.entry(e).or_insert(0);
            *n += 1;
            if *n > 1 {
                return Some(e);
            }
        }
    }
    None
}

/// The whole liquid surface from the modelled part `mesh` and the model's
/// `mirrors` (see the module doc): the facets oriented as their body uses them
/// (a facet in no body as it is), the images under every element of the
/// reflection group (identity first, so the modelled part's facets come
/// first, in mesh order), seam vertices merged.
///
/// Errors (`InvalidInput`): a mesh without facets, a non-triangular facet, a
/// non-finite position or a zero-length edge; a modelled part that is not
/// consistently oriented; mirror planes that generate no finite group (see
/// [`crate::forces::MAX_GROUP_ORDER`]) or whose images overlap the modelled
/// part instead of meeting it along seams.
pub fn unfold(mesh: &Mesh, mirrors: &[Mirror]) -> Result<TriSurface> {
    if mesh.facets.is_empty() {
        return Err(TrimerError::invalid("mesh", "no facets", "a mesh with at least one facet to export"));
    }
    if let Some(f) = mesh.facets.iter().find(|f| f.edges.len() != 3) {
        return Err(TrimerError::invalid("mesh", format!("facet {} with {} edges", f.id, f.edges.len()), "triangular facets"));
    }
    if let Some(v) = mesh.vertices.iter().find(|v| !v.pos.iter().all(|x| x.is_finite())) {
        return Err(TrimerError::invalid("mesh", format!("vertex {} at {:?}", v.id, v.pos.coords.as_slice()), "finite positions"));
    }
    let group = reflection_group(mirrors)?;
    // Orientation of each facet as the first body using it does.
    let mut reversed = vec![false; mesh.facets.len()];
    let mut seen = vec![false; mesh.facets.len()];
    for b in &mesh.bodies {
        for &(f, rev) in &b.facets {
            if !seen[f] {
                seen[f] = true;
                reversed[f] = rev;
            }
        }
    }
    let part: Vec<[usize; 3]> = (0..mesh.facets.len())
        .map(|f| {
            let mut t = mesh.facet_vertices(f);
            if reversed[f] {
                t.swap(1, 2);
            }
            t
        })
        .collect();
    let shortest = part
        .iter()
        .flat_map(|t| (0..3).map(move |k| (mesh.vertices[t[k]].pos - mesh.vertices[t[(k + 1) % 3]].pos).norm()))
        .fold(f64::INFINITY, f64::min);
    if shortest.is_nan() || shortest <= 0.0 {
        return Err(TrimerError::invalid("mesh", "a zero-length facet edge", "distinct vertices on every facet edge"));
    }
    if let Some((a, b)) = orientation_defect(&part) {
        return Err(TrimerError::invalid(
            "mesh",
            format!("edge between vertices {} and {}", mesh.vertices[a].id, mesh.vertices[b].id),
            "a consistently oriented surface (each edge run once each way by at most two facets)",
        ));
    }
    let mut merger = Merger::new(MERGE_FRACTION * shortest);
    let mut triangles = Vec::with_capacity(group.len() * part.len());
    for g in &group {
        let mut index = vec![usize::MAX; mesh.vertices.len()];
        for t in &part {
            let mut img = t.map(|v| {
                if index[v] == usize::MAX {
                    index[v] = merger.insert(g.apply(mesh.vertices[v].pos));
                }
                index[v]
            });
            if g.orientation_reversing() {
                img.swap(1, 2);
            }
            triangles.push(img);
        }
    }
    let overlapping = || {
        TrimerError::invalid(
            "mirror planes",
            format!("{} planes", mirrors.len()),
            "the model's own mirror planes, whose images of the modelled part meet it only along seams",
        )
    };
    if triangles.iter().any(|t| t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) || orientation_defect(&triangles).is_some() {
        return Err(overlapping());
    }
    Ok(TriSurface { vertices: merger.points, triangles })
}

/// The converged liquid surface a solve hands out (in
/// [`crate::solution::Output::surface`], with `surface` set in the solve
/// options), before it is made whole: what [`MeshExport`] writes and
/// [`crate::render`] draws, from [`LiquidSurface::whole`].
#[derive(Clone, Debug, PartialEq)]
pub enum LiquidSurface {
    /// A mesh engine's finest level: the modelled part and the model's own
    /// mirror planes (none for a whole-surface model), unfolded by [`unfold`].
    Modelled { mesh: Mesh, mirrors: Vec<Mirror> },
    /// The exact engine's bridges, each revolved ([`axisym_bridge_surface`])
    /// and placed between its pair of beads.
    Exact(Vec<PlacedBridge>),
}

/// An exact bridge and where it sits: `origin` the midpoint of its two bead
/// centres, `axis` from the first bead of the pair to the second (units of R).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacedBridge {
    pub bridge: AxisymBridge,
    pub origin: Point3<f64>,
    pub axis: Vector3<f64>,
}

impl PlacedBridge {
    /// The bridge between beads `a` and `b`.
    pub fn between(bridge: AxisymBridge, a: &Bead, b: &Bead) -> PlacedBridge {
        PlacedBridge { bridge, origin: Point3::from((a.center.coords + b.center.coords) / 2.0), axis: b.center - a.center }
    }
}

/// Meridian samples of an exported exact bridge (contact line to mid-plane).
pub const EXACT_MERIDIAN_SAMPLES: usize = 200;

/// Azimuthal segments of an exported exact bridge.
pub const EXACT_AZIMUTH_SEGMENTS: usize = 128;

impl LiquidSurface {
    /// An evolver level's surface: its dump parsed
    /// ([`crate::evolver::dump::parse_dump`]) with the model's mirrors.
    pub fn from_dump(dump: &str, mirrors: Vec<Mirror>) -> Result<LiquidSurface> {
        Ok(LiquidSurface::Modelled { mesh: crate::evolver::dump::parse_dump(dump)?, mirrors })
    }

    /// The whole liquid surface: a mesh model unfolded ([`unfold`]), or the
    /// exact bridges revolved ([`EXACT_MERIDIAN_SAMPLES`] x
    /// [`EXACT_AZIMUTH_SEGMENTS`]) and placed, appended in pair order.
    pub fn whole(&self) -> Result<TriSurface> {
        self.whole_sampled(EXACT_MERIDIAN_SAMPLES, EXACT_AZIMUTH_SEGMENTS)
    }

    /// [`LiquidSurface::whole`] with exact bridges sampled `n_meridian`
    /// (contact line to mid-plane) x `n_azimuth` (a picture needs fewer
    /// triangles than a mesh file); a mesh model is unfolded as it is.
    pub fn whole_sampled(&self, n_meridian: usize, n_azimuth: usize) -> Result<TriSurface> {
        match self {
            LiquidSurface::Modelled { mesh, mirrors } => unfold(mesh, mirrors),
            LiquidSurface::Exact(bridges) => {
                let mut all = TriSurface::default();
                for b in bridges {
                    let s = axisym_bridge_surface(&b.bridge, n_meridian, n_azimuth)?;
                    all.append(&s.placed(b.origin, b.axis)?);
                }
                Ok(all)
            }
        }
    }
}

/// A point of a meridian in a plane through the x axis: `x` along the axis,
/// `r` (> 0) the distance from it (units of R).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeridianPoint {
    pub x: f64,
    pub r: f64,
}

/// The surface of revolution of `meridian` about the x axis, with
/// `n_azimuth` segments around (ring k, angle phi_j = 2 pi j / n: the point
/// (x_k, r_k cos phi_j, r_k sin phi_j)), each quad split into two triangles.
/// Orientation: walking along the meridian, the normal points to the left in
/// the (x, r) half plane, i.e. (-dr, dx); for a bridge meridian run from
/// bead 1 (x < 0) to bead 2 (x > 0) with the liquid between it and the axis,
/// that is out of the liquid. The surface is open at the first and last rings.
///
/// Errors (`InvalidInput`): fewer than two points, a non-finite point, r <= 0,
/// two consecutive equal points, or `n_azimuth` outside 3..=[`MAX_AZIMUTH_SEGMENTS`].
pub fn revolve(meridian: &[MeridianPoint], n_azimuth: usize) -> Result<TriSurface> {
    if !(3..=MAX_AZIMUTH_SEGMENTS).contains(&n_azimuth) {
        return Err(TrimerError::invalid("azimuthal segments", n_azimuth, format!("3 to {MAX_AZIMUTH_SEGMENTS}")));
    }
    if meridian.len() < 2 {
        return Err(TrimerError::invalid("meridian", format!("{} points", meridian.len()), "at least two points"));
    }
    if let Some(p) = meridian.iter().find(|p| !(p.x.is_finite() && p.r.is_finite() && p.r > 0.0)) {
        return Err(TrimerError::invalid("meridian", format!("{p:?}"), "finite points off the axis (r > 0)"));
    }
    if let Some(w) = meridian.windows(2).find(|w| w[0] == w[1]) {
        return Err(TrimerError::invalid("meridian", format!("{:?} twice in a row", w[0]), "distinct consecutive points"));
    }
    let n = n_azimuth;
    let ring: Vec<(f64, f64)> = (0..n).map(|j| (2.0 * std::f64::consts::PI * j as f64 / n as f64).sin_cos()).collect();
    let vertices = meridian.iter().flat_map(|p| ring.iter().map(move |&(s, c)| Point3::new(p.x, p.r * c, p.r * s))).collect();
    let mut triangles = Vec::with_capacity(2 * n * (meridian.len() - 1));
    for k in 0..meridian.len() - 1 {
        for j in 0..n {
            let jn = (j + 1) % n;
            let (a, b, c, d) = (k * n + j, k * n + jn, (k + 1) * n + jn, (k + 1) * n + j);
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    Ok(TriSurface { vertices, triangles })
}

/// The exact engine's two-bead bridge as a surface of revolution (beads at
/// x = -/+(1 + s/2), as [`crate::scene::Scene::two_beads`] places them): the
/// meridian [`AxisymBridge::profile`]`(n_meridian)` samples from bead 2's
/// contact circle to the mid-plane, mirrored in x = 0 to bead 1's, revolved
/// with `n_azimuth` segments ([`revolve`]). Its first and last rings lie on
/// the contact circles, so the surface is bounded by the contact lines.
pub fn axisym_bridge_surface(bridge: &AxisymBridge, n_meridian: usize, n_azimuth: usize) -> Result<TriSurface> {
    // (x, r, psi), x from the contact x_c down to the mid-plane.
    let half = bridge.profile(n_meridian)?;
    let mut meridian: Vec<MeridianPoint> = half.iter().map(|p| MeridianPoint { x: -p[0], r: p[1] }).collect();
    if let Some(neck) = meridian.last_mut() {
        neck.x = 0.0; // the end of the integration is the mid-plane, up to rounding
    }
    meridian.extend(half.iter().rev().skip(1).map(|p| MeridianPoint { x: p[0], r: p[1] }));
    revolve(&meridian, n_azimuth)
}

/// A bead as an icosphere: the icosahedron, each triangle split into four
/// `subdivisions` times, the vertices pushed onto the sphere (20 * 4^k
/// triangles, all vertices on the sphere, normals outward).
///
/// Errors (`InvalidInput`): `subdivisions` above [`MAX_BEAD_SUBDIVISIONS`], a
/// non-positive or non-finite radius.
pub fn bead_sphere(bead: &Bead, subdivisions: u32) -> Result<TriSurface> {
    if subdivisions > MAX_BEAD_SUBDIVISIONS {
        return Err(TrimerError::invalid("bead subdivisions", subdivisions, format!("0 to {MAX_BEAD_SUBDIVISIONS}")));
    }
    if !(bead.radius > 0.0 && bead.radius.is_finite() && bead.center.iter().all(|x| x.is_finite())) {
        return Err(TrimerError::invalid("bead", format!("{bead:?}"), "a finite centre and radius > 0"));
    }
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut unit: Vec<Vector3<f64>> = Vec::with_capacity(12);
    for s in [-1.0, 1.0] {
        for t in [-phi, phi] {
            unit.push(Vector3::new(s, t, 0.0));
            unit.push(Vector3::new(0.0, s, t));
            unit.push(Vector3::new(t, 0.0, s));
        }
    }
    // The 20 faces: the triples of mutual neighbours (edge length 2),
    // oriented outward.
    let near = |a: usize, b: usize| ((unit[a] - unit[b]).norm() - 2.0).abs() < 1e-9;
    let mut tris = Vec::with_capacity(20);
    for a in 0..12 {
        for b in a + 1..12 {
            for c in b + 1..12 {
                if near(a, b) && near(b, c) && near(a, c) {
                    let outward = (unit[b] - unit[a]).cross(&(unit[c] - unit[a])).dot(&unit[a]) > 0.0;
                    tris.push(if outward { [a, b, c] } else { [a, c, b] });
                }
            }
        }
    }
    let mut unit: Vec<Vector3<f64>> = unit.into_iter().map(|v| v.normalize()).collect();
    for _ in 0..subdivisions {
        let mut mid: HashMap<(usize, usize), usize> = HashMap::new();
        let mut midpoint = |a: usize, b: usize, unit: &mut Vec<Vector3<f64>>| -> usize {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                unit.push((unit[a] + unit[b]).normalize());
                unit.len() - 1
            })
        };
        let mut next = Vec::with_capacity(4 * tris.len());
        for [a, b, c] in tris {
            let (ab, bc, ca) = (midpoint(a, b, &mut unit), midpoint(b, c, &mut unit), midpoint(c, a, &mut unit));
            next.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        tris = next;
    }
    Ok(TriSurface { vertices: unit.iter().map(|u| bead.center + u * bead.radius).collect(), triangles: tris })
}

/// A mesh file format, chosen by the file extension (case-insensitive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront `.obj`.
    Obj,
    /// ASCII `.ply` (Stanford polygon format 1.0).
    Ply,
    /// Legacy VTK `.vtk`, ASCII POLYDATA.
    Vtk,
    /// VTK XML `.vtu`, ASCII UnstructuredGrid of triangles.
    Vtu,
}

impl MeshFormat {
    /// The extensions accepted, in the order of [`MeshFormat`]'s variants.
    pub const EXTENSIONS: [&'static str; 4] = ["obj", "ply", "vtk", "vtu"];

    /// The format of `path` by its extension. Error: `InvalidInput` on the
    /// field `export-mesh`, naming the allowed extensions.
    pub fn from_path(path: &Path) -> Result<MeshFormat> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("obj") => Ok(MeshFormat::Obj),
            Some("ply") => Ok(MeshFormat::Ply),
            Some("vtk") => Ok(MeshFormat::Vtk),
            Some("vtu") => Ok(MeshFormat::Vtu),
            _ => Err(TrimerError::invalid(
                "export-mesh",
                path.display(),
                "a file name ending in .obj, .ply, .vtk or .vtu (the format follows the extension)",
            )),
        }
    }

    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            MeshFormat::Obj => "obj",
            MeshFormat::Ply => "ply",
            MeshFormat::Vtk => "vtk",
            MeshFormat::Vtu => "vtu",
        }
    }

    /// Whether the beads go to a companion file (all formats but .obj, which
    /// holds several objects).
    pub fn beads_in_companion(self) -> bool {
        self != MeshFormat::Obj
    }
}

/// What to write besides the liquid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExportOptions {
    /// Write the beads as spheres (objects `bead1`, ... in .obj; the
    /// companion `NAME.beads.EXT` otherwise).
    pub beads: bool,
    /// Icosphere subdivisions of each bead: 20 * 4^k triangles.
    pub bead_subdivisions: u32,
}

impl Default for ExportOptions {
    /// Beads on, 3 subdivisions (1280 triangles per bead, chord error 1.2e-3 R).
    fn default() -> Self {
        ExportOptions { beads: true, bead_subdivisions: 3 }
    }
}

/// What [`MeshExport::finish`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Written {
    pub format: MeshFormat,
    /// The main file (the liquid; in .obj the beads too).
    pub path: PathBuf,
    /// The bead companion file, if one was written.
    pub beads_path: Option<PathBuf>,
    /// Vertices and triangles of the liquid surface.
    pub vertices: usize,
    pub triangles: usize,
}

/// The companion bead file of `path`: `NAME.beads.EXT` in the same directory.
pub fn beads_companion_path(path: &Path, format: MeshFormat) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!("{stem}.beads.{}", format.extension()))
}

/// A mesh export opened before the work: the format checked and the
/// temporary files created in the target directory (see the module doc).
/// Dropping it without [`MeshExport::finish`] removes the temporary files
/// and leaves the targets untouched.
#[derive(Debug)]
pub struct MeshExport {
    path: PathBuf,
    format: MeshFormat,
    options: ExportOptions,
    main: NamedTempFile,
    companion: Option<(PathBuf, NamedTempFile)>,
}

/// The directory a file goes into ("." for a bare file name).
fn dir_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

pub(crate) fn temp_beside(path: &Path) -> Result<NamedTempFile> {
    let dir = dir_of(path);
    let name = path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    tempfile::Builder::new().prefix(&format!(".{name}.")).suffix(".tmp").tempfile_in(dir).map_err(|e| TrimerError::io(path, e))
}

impl MeshExport {
    /// Checks `path`'s extension and the bead resolution, and creates the
    /// temporary file(s) beside it. Errors: `InvalidInput` (field
    /// `export-mesh` for the extension, `bead subdivisions`), `Io` if the
    /// directory is missing or not writable.
    pub fn create(path: impl AsRef<Path>, options: ExportOptions) -> Result<MeshExport> {
        let path = path.as_ref().to_path_buf();
        let format = MeshFormat::from_path(&path)?;
        if options.bead_subdivisions > MAX_BEAD_SUBDIVISIONS {
            return Err(TrimerError::invalid("bead subdivisions", options.bead_subdivisions, format!("0 to {MAX_BEAD_SUBDIVISIONS}")));
        }
        let main = temp_beside(&path)?;
        let companion = if options.beads && format.beads_in_companion() {
            let p = beads_companion_path(&path, format);
            let t = temp_beside(&p)?;
            Some((p, t))
        } else {
            None
        };
        Ok(MeshExport { path, format, options, main, companion })
    }

    /// The target file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn format(&self) -> MeshFormat {
        self.format
    }

    /// The bead companion file this export will write, if any.
    pub fn beads_path(&self) -> Option<&Path> {
        self.companion.as_ref().map(|(p, _)| p.as_path())
    }

    /// Writes `liquid` (and, if asked, `beads` as spheres), then moves the
    /// files into place (companion first). Errors: `InvalidInput` for a
    /// surface with an index out of range or a non-finite vertex, or a bad
    /// bead; `Io`.
    pub fn finish(self, liquid: &TriSurface, beads: &[Bead]) -> Result<Written> {
        liquid.check_indices("liquid surface")?;
        let spheres: Vec<TriSurface> = if self.options.beads {
            beads.iter().map(|b| bead_sphere(b, self.options.bead_subdivisions)).collect::<Result<_>>()?
        } else {
            Vec::new()
        };
        let liquid_part = [Part { name: "liquid".into(), surface: liquid }];
        let bead_parts: Vec<Part> = spheres.iter().enumerate().map(|(i, s)| Part { name: format!("bead{}", i + 1), surface: s }).collect();
        let MeshExport { path, format, main, companion, .. } = self;
        let beads_path = match companion {
            Some((p, tmp)) => {
                write_and_persist(tmp, &p, |w| write_parts(w, format, &bead_parts, Some("bead"), "trimer beads"))?;
                Some(p)
            }
            None => None,
        };
        let mut all = liquid_part.to_vec();
        if format == MeshFormat::Obj {
            all.extend(bead_parts.iter().cloned());
        }
        write_and_persist(main, &path, |w| write_parts(w, format, &all, None, "trimer liquid surface"))?;
        Ok(Written { format, path, beads_path, vertices: liquid.vertices.len(), triangles: liquid.triangles.len() })
    }
}

/// Writes `liquid` and `beads` to `path` in the format of its extension
/// ([`MeshExport::create`] then [`MeshExport::finish`]).
pub fn write_mesh(path: impl AsRef<Path>, liquid: &TriSurface, beads: &[Bead], options: ExportOptions) -> Result<Written> {
    MeshExport::create(path, options)?.finish(liquid, beads)
}

pub(crate) fn write_and_persist(mut tmp: NamedTempFile, path: &Path, body: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<()> {
    let io = |e| TrimerError::io(path, e);
    {
        let mut w = BufWriter::new(tmp.as_file_mut());
        body(&mut w).map_err(io)?;
        w.flush().map_err(io)?;
    }
    tmp.as_file().sync_all().map_err(io)?;
    // tempfile creates files private (0600); a mesh is for sharing.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644)).map_err(io)?;
    }
    tmp.persist(path).map_err(|e| io(e.error))?;
    // The rename itself is durable once the directory is synced.
    File::open(dir_of(path)).and_then(|d| d.sync_all()).map_err(io)?;
    Ok(())
}

/// A named surface in a file.
#[derive(Clone)]
struct Part<'a> {
    name: String,
    surface: &'a TriSurface,
}

/// A coordinate: the shortest text that reads back to the same f64, with
/// rounding noise below 1e-15 R written as 0.
fn num(x: f64) -> f64 {
    if x.abs() < 1e-15 { 0.0 } else { x }
}

fn write_parts(w: &mut dyn Write, format: MeshFormat, parts: &[Part], field: Option<&str>, title: &str) -> std::io::Result<()> {
    match format {
        MeshFormat::Obj => write_obj(w, parts, title),
        _ => {
            // One mesh; the part number (1-based) as the cell field, if named.
            let mut s = TriSurface::default();
            let mut tag = Vec::new();
            for (i, p) in parts.iter().enumerate() {
                s.append(p.surface);
                tag.extend(std::iter::repeat_n(i + 1, p.surface.triangles.len()));
            }
            let cells = field.map(|f| (f, tag.as_slice()));
            match format {
                MeshFormat::Ply => write_ply(w, &s, cells, title),
                MeshFormat::Vtk => write_vtk(w, &s, cells, title),
                _ => write_vtu(w, &s, cells),
            }
        }
    }
}

const ORIENTATION_NOTE: &str = "units of the bead radius R; triangles counter-clockwise seen from outside (normals out of the liquid and out of the beads)";

fn write_obj(w: &mut dyn Write, parts: &[Part], title: &str) -> std::io::Result<()> {
    writeln!(w, "# {title}, written by trimer {}", env!("CARGO_PKG_VERSION"))?;
    writeln!(w, "# {ORIENTATION_NOTE}")?;
    let mut base = 1;
    for p in parts {
        writeln!(w, "o {}", p.name)?;
        for v in &p.surface.vertices {
            writeln!(w, "v {} {} {}", num(v.x), num(v.y), num(v.z))?;
        }
        for t in &p.surface.triangles {
            writeln!(w, "f {} {} {}", t[0] + base, t[1] + base, t[2] + base)?;
        }
        base += p.surface.vertices.len();
    }
    Ok(())
}

fn write_ply(w: &mut dyn Write, s: &TriSurface, cells: Option<(&str, &[usize])>, title: &str) -> std::io::Result<()> {
    writeln!(w, "ply\nformat ascii 1.0")?;
    writeln!(w, "comment {title}, written by trimer {}", env!("CARGO_PKG_VERSION"))?;
    writeln!(w, "comment {ORIENTATION_NOTE}")?;
    writeln!(w, "element vertex {}", s.vertices.len())?;
    writeln!(w, "property double x\nproperty double y\nproperty double z")?;
    writeln!(w, "element face {}", s.triangles.len())?;
    writeln!(w, "property list uchar int vertex_indices")?;
    if let Some((name, _)) = cells {
        writeln!(w, "property int {name}")?;
    }
    writeln!(w, "end_header")?;
    for v in &s.vertices {
        writeln!(w, "{} {} {}", num(v.x), num(v.y), num(v.z))?;
    }
    for (k, t) in s.triangles.iter().enumerate() {
        match cells {
            Some((_, tag)) => writeln!(w, "3 {} {} {} {}", t[0], t[1], t[2], tag[k])?,
            None => writeln!(w, "3 {} {} {}", t[0], t[1], t[2])?,
        }
    }
    Ok(())
}

fn write_vtk(w: &mut dyn Write, s: &TriSurface, cells: Option<(&str, &[usize])>, title: &str) -> std::io::Result<()> {
    writeln!(w, "# vtk DataFile Version 3.0")?;
    writeln!(w, "{title} ({ORIENTATION_NOTE})")?;
    writeln!(w, "ASCII\nDATASET POLYDATA")?;
    writeln!(w, "POINTS {} double", s.vertices.len())?;
    for v in &s.vertices {
        writeln!(w, "{} {} {}", num(v.x), num(v.y), num(v.z))?;
    }
    writeln!(w, "POLYGONS {} {}", s.triangles.len(), 4 * s.triangles.len())?;
    for t in &s.triangles {
        writeln!(w, "3 {} {} {}", t[0], t[1], t[2])?;
    }
    if let Some((name, tag)) = cells {
        writeln!(w, "CELL_DATA {}", s.triangles.len())?;
        writeln!(w, "SCALARS {name} int 1\nLOOKUP_TABLE default")?;
        for k in tag {
            writeln!(w, "{k}")?;
        }
    }
    Ok(())
}

fn write_vtu(w: &mut dyn Write, s: &TriSurface, cells: Option<(&str, &[usize])>) -> std::io::Result<()> {
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(w, "<!-- written by trimer {}: {ORIENTATION_NOTE} -->", env!("CARGO_PKG_VERSION"))?;
    writeln!(w, "<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">")?;
    writeln!(w, "<UnstructuredGrid>")?;
    writeln!(w, "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">", s.vertices.len(), s.triangles.len())?;
    writeln!(w, "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">")?;
    for v in &s.vertices {
        writeln!(w, "{} {} {}", num(v.x), num(v.y), num(v.z))?;
    }
    writeln!(w, "</DataArray>\n</Points>\n<Cells>")?;
    writeln!(w, "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">")?;
    for t in &s.triangles {
        writeln!(w, "{} {} {}", t[0], t[1], t[2])?;
    }
    writeln!(w, "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">")?;
    for k in 1..=s.triangles.len() {
        writeln!(w, "{}", 3 * k)?;
    }
    // VTK cell type 5: VTK_TRIANGLE.
    writeln!(w, "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">")?;
    for _ in &s.triangles {
        writeln!(w, "5")?;
    }
    writeln!(w, "</DataArray>\n</Cells>")?;
    if let Some((name, tag)) = cells {
        writeln!(w, "<CellData Scalars=\"{name}\">\n<DataArray type=\"Int32\" Name=\"{name}\" format=\"ascii\">")?;
        for k in tag {
            writeln!(w, "{k}")?;
        }
        writeln!(w, "</DataArray>\n</CellData>")?;
    }
    writeln!(w, "</Piece>\n</UnstructuredGrid>\n</VTKFile>")?;
    Ok(())
}
