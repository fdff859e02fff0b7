//! Mesh export (src/export.rs): the unfolded whole surface of the 1/8 bridge
//! (the Rust minimizer's relaxed mesh and evolver's dump) and of the trimer
//! quarter (its start surface) is one closed-up, consistently outward surface
//! bounded by the contact lines only, outside the beads, with the modelled
//! part's volume flux times the group order and the bridge's volume; the
//! exact engine's surface of revolution has the exact area and volume; the
//! bead icospheres are closed spheres; and every format reads back (a small
//! reader per format here, checking the header counts, index ranges and
//! values), with typed errors for bad names.

use std::collections::{BTreeMap, BTreeSet};
use std::f64::consts::PI;
use std::path::Path;

use nalgebra::{Point3, Vector3};
use trimer::axisym::{solve_bridge, AxisymBridge, Branch};
use trimer::evolver::dump::parse_dump;
use trimer::evolver::trimer::datafile::{trimer_start, ThreeModel, TrimerStart};
use trimer::export::{
    axisym_bridge_surface, bead_sphere, revolve, unfold, write_mesh, ExportOptions, MeridianPoint, MeshExport, MeshFormat, TriSurface,
    MERGE_FRACTION,
};
use trimer::forces::Mirror;
use trimer::mesh::{Body, Edge, Facet, Mesh, OrientedEdge, Vertex};
use trimer::minimizer::Settings;
use trimer::scene::Bead;
use trimer::{Control, Gaps3, Morphology, Scene, TrimerError};

fn eighth() -> Vec<Mirror> {
    vec![Mirror::x0(), Mirror::y0(), Mirror::z0()]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Edge structure of a triangle list, computed here independently of the
/// library: boundary edges (used once, directed as their triangle runs them).
/// Panics unless every edge is used once or twice, twice only in opposite
/// directions.
fn boundary(s: &TriSurface) -> Vec<(usize, usize)> {
    let mut directed: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for t in &s.triangles {
        assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "degenerate triangle {t:?}");
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    let mut out = Vec::new();
    for (&(a, b), &n) in &directed {
        assert_eq!(n, 1, "edge {a}->{b} run {n} times in the same direction: orientation not consistent");
        if !directed.contains_key(&(b, a)) {
            out.push((a, b));
        }
    }
    out
}

fn euler_characteristic(s: &TriSurface) -> i64 {
    let edges: BTreeSet<(usize, usize)> =
        s.triangles.iter().flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3])))).collect();
    let used: BTreeSet<usize> = s.triangles.iter().flatten().copied().collect();
    assert_eq!(used.len(), s.vertices.len(), "every vertex is used by a triangle");
    s.vertices.len() as i64 - edges.len() as i64 + s.triangles.len() as i64
}

/// The boundary as closed loops (vertex lists in boundary direction).
fn loops(s: &TriSurface) -> Vec<Vec<usize>> {
    let b = boundary(s);
    let next: BTreeMap<usize, usize> = b.iter().copied().collect();
    assert_eq!(next.len(), b.len(), "a boundary vertex starts two boundary edges");
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for &(start, _) in &b {
        if seen.contains(&start) {
            continue;
        }
        let mut lp = vec![start];
        seen.insert(start);
        let mut v = next[&start];
        while v != start {
            assert!(seen.insert(v), "boundary loops cross at vertex {v}");
            lp.push(v);
            v = *next.get(&v).expect("boundary is closed loops");
        }
        out.push(lp);
    }
    out
}

fn sphere_distance(p: Point3<f64>, b: &Bead) -> f64 {
    (p - b.center).norm() - b.radius
}

/// The bead whose sphere every vertex of the loop is on (within `tol`).
fn loop_bead(s: &TriSurface, lp: &[usize], beads: &[Bead], tol: f64) -> usize {
    let i = beads.iter().position(|b| sphere_distance(s.vertices[lp[0]], b).abs() < tol).expect("a contact vertex on a bead");
    for &v in lp {
        let d = sphere_distance(s.vertices[v], &beads[i]);
        assert!(d.abs() < tol, "boundary vertex {:?} is {d:e} off bead {}'s sphere", s.vertices[v], i + 1);
    }
    i
}

fn shortest_edge(s: &TriSurface) -> f64 {
    s.triangles.iter().flat_map(|t| (0..3).map(move |k| (s.vertices[t[k]] - s.vertices[t[(k + 1) % 3]]).norm())).fold(f64::INFINITY, f64::min)
}

fn closest_pair(s: &TriSurface) -> f64 {
    let mut d = f64::INFINITY;
    for i in 0..s.vertices.len() {
        for j in 0..i {
            d = d.min((s.vertices[i] - s.vertices[j]).norm());
        }
    }
    d
}

/// Volume of the liquid bounded by an open surface whose boundary loops are
/// contact lines: the surface closed by a flat fan over each loop (continuing
/// its orientation), minus the spherical segment of the bead beyond each fan
/// (cut at the loop's mean distance from the centre along its pole).
fn liquid_volume(s: &TriSurface, beads: &[Bead], tol: f64) -> f64 {
    let mut closed = s.clone();
    let mut segments = 0.0;
    for lp in loops(s) {
        let b = beads[loop_bead(s, &lp, beads, tol)];
        let centroid = Point3::from(lp.iter().map(|&v| s.vertices[v].coords).sum::<Vector3<f64>>() / lp.len() as f64);
        closed.vertices.push(centroid);
        let c = closed.vertices.len() - 1;
        for k in 0..lp.len() {
            // the boundary runs a -> b; the fan runs it b -> a
            closed.triangles.push([lp[(k + 1) % lp.len()], lp[k], c]);
        }
        let pole = (centroid - b.center).normalize();
        let depth = lp.iter().map(|&v| (s.vertices[v] - b.center).dot(&pole)).sum::<f64>() / lp.len() as f64;
        let h = b.radius - depth;
        segments += PI * h * h * (3.0 * b.radius - h) / 3.0;
    }
    assert!(boundary(&closed).is_empty(), "closing fans leave no boundary");
    closed.flux_volume() - segments
}

/// Everything the unfolded surface of a mesh model must satisfy: `copies`
/// times the facets, seams closed up (Euler characteristic `chi`, boundary
/// loops only on bead spheres, `loops_expected` of them), no vertices closer
/// than the merge tolerance, every vertex outside every bead, the flux
/// volume `copies` times the modelled part's.
fn check_whole(part: &Mesh, whole: &TriSurface, beads: &[Bead], copies: usize, chi: i64, loops_expected: usize, sphere_tol: f64) {
    assert_eq!(whole.triangles.len(), copies * part.facets.len());
    assert_eq!(euler_characteristic(whole), chi, "Euler characteristic: seams not closed up (or over-merged)");
    let lps = loops(whole);
    assert_eq!(lps.len(), loops_expected, "boundary loops");
    let mut on_bead = vec![0; beads.len()];
    for lp in &lps {
        on_bead[loop_bead(whole, lp, beads, sphere_tol)] += 1;
    }
    assert!(on_bead.iter().all(|&n| n <= 1), "one contact line per bead: {on_bead:?}");
    let part_shortest = (0..part.facets.len())
        .flat_map(|f| {
            let t = part.facet_vertices(f);
            (0..3).map(move |k| (part.vertices[t[k]].pos - part.vertices[t[(k + 1) % 3]].pos).norm())
        })
        .fold(f64::INFINITY, f64::min);
    assert!(closest_pair(whole) > MERGE_FRACTION * part_shortest, "duplicate vertices left");
    assert!(rel(shortest_edge(whole), part_shortest) < 1e-9, "merging shortened no edge");
    for p in &whole.vertices {
        for (i, b) in beads.iter().enumerate() {
            assert!(sphere_distance(*p, b) > -sphere_tol, "vertex {p:?} inside bead {}", i + 1);
        }
    }
    let part_flux: f64 = (0..part.bodies.len()).map(|b| part.body_facet_volume(b)).sum();
    assert!(rel(whole.flux_volume(), copies as f64 * part_flux) < 1e-12, "{} vs {copies} x {part_flux}", whole.flux_volume());
    // Stokes: the vector area is the boundary's (1/2) sum of a x b.
    let stokes: Vector3<f64> = boundary(whole).iter().map(|&(a, b)| 0.5 * whole.vertices[a].coords.cross(&whole.vertices[b].coords)).sum();
    assert!((whole.vector_area() - stokes).norm() < 1e-12 * whole.area(), "{:?} vs {stokes:?}", whole.vector_area());
}

fn bridge_scene() -> Scene {
    Scene::two_beads(0.1, 5.0, Control::Volume(0.05)).unwrap()
}

/// The Rust minimizer's relaxed 1/8 bridge (levels 0-2, 192 facets), unfolded:
/// 8x the facets, an annulus (chi = 0) bounded by one contact loop on each
/// bead, outward (the closed-up liquid volume is +0.05), vertices outside the
/// beads, and the outward normal points away from the axis on the neck.
#[test]
fn relaxed_eighth_bridge_unfolds_to_the_whole_outward_annulus() {
    let scene = bridge_scene();
    let solved = trimer::minimizer::bridge::solve(&scene, 2, 0.0, &Settings::default()).unwrap();
    let part = &solved.mesh;
    assert_eq!(part.facets.len(), 192);
    let whole = unfold(part, &eighth()).unwrap();
    check_whole(part, &whole, &scene.beads, 8, 0, 2, 1e-9);
    // The modelled part: 8 images, each vertex of the part once per image
    // unless it lies on a mirror plane.
    let on_planes = |p: &Point3<f64>| [p.x, p.y, p.z].iter().filter(|c| c.abs() < 1e-9).count();
    let expected: usize = part
        .vertices
        .iter()
        .map(|v| match on_planes(&v.pos) {
            0 => 8,
            1 => 4,
            2 => 2,
            _ => 1,
        })
        .sum();
    assert_eq!(whole.vertices.len(), expected);
    let v = liquid_volume(&whole, &scene.beads, 1e-9);
    eprintln!("relaxed 1/8 bridge, level 2: closed-up volume {v} (target 0.05), {} vertices", whole.vertices.len());
    assert!(rel(v, 0.05) < 5e-3, "closed-up volume {v} (target 0.05)");
    // Near the mid-plane the surface is the neck: outward = away from the x axis.
    for t in whole.triangles.iter() {
        let [a, b, c] = t.map(|i| whole.vertices[i]);
        let mid = Point3::from((a.coords + b.coords + c.coords) / 3.0);
        if mid.x.abs() < 0.05 {
            let n = (b - a).cross(&(c - a)).normalize();
            let radial = Vector3::new(0.0, mid.y, mid.z).normalize();
            assert!(n.dot(&radial) > 0.9, "neck facet normal {n:?} at {mid:?}");
        }
    }
}

/// Evolver's own relaxed dump of the same kind of bridge (tests/data/minimizer,
/// s = 0.1, V = 0.05, 1/8 model, level 1): the body orientation of a real
/// dump gives the same closed-up, outward, whole surface.
#[test]
fn evolver_dump_of_the_eighth_bridge_unfolds() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/minimizer/s0.1_v0.05/relaxed_L1.dmp");
    let part = parse_dump(&trimer::evolver::runner::read_recorded(&path).unwrap()).unwrap();
    let scene = bridge_scene();
    let whole = unfold(&part, &eighth()).unwrap();
    // evolver keeps contact vertices on the sphere to its constraint tolerance
    check_whole(&part, &whole, &scene.beads, 8, 0, 2, 1e-7);
    let v = liquid_volume(&whole, &scene.beads, 1e-7);
    eprintln!("evolver dump L1: closed-up volume {v}");
    assert!(rel(v, 0.05) < 1.5e-2, "closed-up volume {v}");
}

/// A 3-bead scene's start mesh as a [`Mesh`] with one body.
fn start_as_mesh(model: &ThreeModel) -> Mesh {
    let start = trimer_start(model, &TrimerStart::default()).unwrap();
    let vertices = start
        .vertices
        .iter()
        .enumerate()
        .map(|(i, v)| Vertex { id: i + 1, pos: v.pos, constraints: v.constraints.clone(), fixed: false })
        .collect();
    let edges = start.edges.iter().enumerate().map(|(i, (a, b, c))| Edge { id: i + 1, v: [*a, *b], constraints: c.clone(), fixed: false }).collect();
    let facets: Vec<Facet> = start
        .facet_edges
        .iter()
        .enumerate()
        .map(|(i, fe)| Facet {
            id: i + 1,
            edges: fe.iter().map(|&s| OrientedEdge { edge: s.unsigned_abs() as usize - 1, reversed: s < 0 }).collect(),
            constraints: Vec::new(),
        })
        .collect();
    let body = Body { id: 1, facets: (0..facets.len()).map(|f| (f, false)).collect(), target_volume: None, volume: None, pressure: None };
    Mesh { vertices, edges, facets, bodies: vec![body] }
}

/// The trimer quarter model (x = 0 and z = 0 mirrors) and the half model
/// (z = 0) of the same scene, unfolded from their start surfaces: one surface
/// around the throat bounded by three contact loops, one per bead (a sphere
/// with three holes, chi = -1), outward (positive closed-up volume).
#[test]
fn trimer_quarter_and_half_start_surfaces_unfold_to_the_whole_trimer() {
    let g = Gaps3 { s12: 0.1, s13: 0.1, s23: 0.1 };
    let scene = Scene::three_beads(g, 5.0, Control::Volume(0.05), Morphology::Trimer).unwrap();
    let mut volumes = Vec::new();
    for full in [false, true] {
        let kind = if full { trimer::evolver::trimer::datafile::ModelKind::Half } else { trimer::evolver::trimer::datafile::ModelKind::Quarter };
        let model = ThreeModel::new(&scene, kind).unwrap();
        let mirrors: Vec<Mirror> = model.mirrors.iter().map(|m| Mirror::new(m.normal, 0.0)).collect();
        let part = start_as_mesh(&model);
        let whole = unfold(&part, &mirrors).unwrap();
        check_whole(&part, &whole, &scene.beads, 1 << mirrors.len(), -1, 3, 1e-9);
        let v = liquid_volume(&whole, &scene.beads, 1e-9);
        eprintln!("trimer {kind:?}: closed-up volume {v}, {} triangles", whole.triangles.len());
        assert!(v > 0.0, "outward orientation gives a positive volume: {v}");
        volumes.push(v);
    }
    // The two models' start surfaces describe the same liquid.
    assert!(rel(volumes[0], volumes[1]) < 1e-12, "{volumes:?}");
}

/// Planes that are not the model's (here the y = z diagonal added to y = 0,
/// z = 0: its images of the 1/8 bridge overlap the modelled part), and a mesh
/// that is not one oriented surface, are refused with typed errors.
#[test]
fn wrong_mirrors_and_inconsistent_meshes_are_refused() {
    let scene = bridge_scene();
    let part = trimer::minimizer::bridge::start_mesh(&scene, Default::default()).unwrap();
    let diagonal = Mirror::new(Vector3::new(0.0, 1.0, -1.0), 0.0);
    match unfold(&part, &[Mirror::x0(), Mirror::y0(), Mirror::z0(), diagonal]) {
        Err(TrimerError::InvalidInput { field, .. }) => assert_eq!(field, "mirror planes"),
        other => panic!("expected a mirror-plane error, got {other:?}"),
    }
    let mut flipped = part.clone();
    flipped.bodies[0].facets[0].1 = true;
    match unfold(&flipped, &eighth()) {
        Err(TrimerError::InvalidInput { field, .. }) => assert_eq!(field, "mesh"),
        other => panic!("expected a mesh error, got {other:?}"),
    }
    // Reversing the whole body reverses the whole surface (and nothing else).
    let mut inward = part.clone();
    inward.bodies[0].facets.iter_mut().for_each(|f| f.1 = true);
    let (a, b) = (unfold(&part, &eighth()).unwrap(), unfold(&inward, &eighth()).unwrap());
    assert!(rel(b.flux_volume(), -a.flux_volume()) < 1e-12);
    assert!(unfold(&Mesh::default(), &eighth()).is_err());
}

fn exact_bridge() -> AxisymBridge {
    solve_bridge(0.1, 5f64.to_radians(), Control::Volume(0.05), Branch::Stable).unwrap()
}

/// The exact engine's bridge as a surface of revolution: bounded by the two
/// contact circles (on the spheres, at the filling angle), outside the beads,
/// with the exact liquid-vapour area and (closed by the caps) the exact
/// volume to the polygon's O(1/n^2).
#[test]
fn axisym_surface_of_revolution_has_the_exact_area_and_volume() {
    let b = exact_bridge();
    let scene = bridge_scene();
    let n_az = 128;
    let s = axisym_bridge_surface(&b, 200, n_az).unwrap();
    assert_eq!(euler_characteristic(&s), 0);
    let lps = loops(&s);
    assert_eq!(lps.len(), 2);
    for lp in &lps {
        assert_eq!(lp.len(), n_az);
        let i = loop_bead(&s, lp, &scene.beads, 1e-12);
        // the contact circle: radius sin(beta) about the line of centres
        for &v in lp {
            let p = s.vertices[v];
            assert!((p.y.hypot(p.z) - b.filling_angle.sin()).abs() < 1e-12);
            assert!(p.x * scene.beads[i].center.x > 0.0);
        }
    }
    for p in &s.vertices {
        for bead in &scene.beads {
            assert!(sphere_distance(*p, bead) > -1e-12);
        }
    }
    // Inscribed polygons: the area and the solid of revolution low by
    // ~ (2 pi / n)^2 / 6 = 4e-4; the liquid is that solid less the bead
    // segments (subtracted exactly), so its relative error is larger.
    let chord = (2.0 * PI / n_az as f64).powi(2) / 6.0;
    assert!(rel(s.area(), b.area_lv) < chord, "area {} vs {}", s.area(), b.area_lv);
    let v = liquid_volume(&s, &scene.beads, 1e-12);
    eprintln!("axisym: area {:.2e}, volume {:.2e} relative error", rel(s.area(), b.area_lv), rel(v, b.volume));
    assert!(rel(v, b.volume) < 3.0 * chord, "volume {v} vs {}", b.volume);
    // The convergence is the polygon's: four times the segments, 16x closer.
    let fine = axisym_bridge_surface(&b, 200, 4 * n_az).unwrap();
    let v_fine = liquid_volume(&fine, &scene.beads, 1e-12);
    eprintln!("axisym 4x finer: area {:.2e}, volume {:.2e}", rel(fine.area(), b.area_lv), rel(v_fine, b.volume));
    assert!(rel(fine.area(), b.area_lv) < rel(s.area(), b.area_lv) / 8.0);
    assert!(rel(v_fine, b.volume) < rel(v, b.volume) / 8.0);
    // Placed between beads 2 and 3 of a trimer-like pair: same area, ends on those beads.
    let (c2, c3) = (Point3::new(1.05, 0.0, 0.0), Point3::new(0.0, 1.05 * 3f64.sqrt(), 0.0));
    let moved = s.placed(Point3::from((c2.coords + c3.coords) / 2.0), c3 - c2).unwrap();
    assert!(rel(moved.area(), s.area()) < 1e-12);
    let pair = [Bead { center: c2, radius: 1.0 }, Bead { center: c3, radius: 1.0 }];
    assert!(rel(liquid_volume(&moved, &pair, 1e-12), v) < 1e-9, "volume is invariant under the placement");
}

#[test]
fn revolve_checks_its_input_and_orients_by_the_meridian() {
    let m = |x: f64, r: f64| MeridianPoint { x, r };
    // A cylinder of radius 1, length 2: normals away from the axis.
    let s = revolve(&[m(-1.0, 1.0), m(0.0, 1.0), m(1.0, 1.0)], 64).unwrap();
    for t in &s.triangles {
        let [a, b, c] = t.map(|i| s.vertices[i]);
        let n = (b - a).cross(&(c - a));
        assert!(n.dot(&Vector3::new(0.0, a.y + b.y + c.y, a.z + b.z + c.z)) > 0.0);
    }
    // Walking the other way turns the normals in.
    let back = revolve(&[m(1.0, 1.0), m(-1.0, 1.0)], 64).unwrap();
    assert!(back.flux_volume() < 0.0 && s.flux_volume() > 0.0);
    for bad in [vec![m(0.0, 1.0)], vec![m(0.0, 1.0), m(1.0, 0.0)], vec![m(0.0, 1.0), m(0.0, 1.0)], vec![m(0.0, f64::NAN), m(1.0, 1.0)]] {
        assert!(matches!(revolve(&bad, 16), Err(TrimerError::InvalidInput { .. })), "{bad:?}");
    }
    match revolve(&[m(0.0, 1.0), m(1.0, 1.0)], 2) {
        Err(TrimerError::InvalidInput { field, .. }) => assert_eq!(field, "azimuthal segments"),
        other => panic!("{other:?}"),
    }
}

/// Icospheres: 20 * 4^k triangles, closed (chi = 2, no boundary), every
/// vertex on the sphere, outward, volume and area converging to the sphere's.
#[test]
fn bead_spheres_are_closed_outward_icospheres() {
    let bead = Bead { center: Point3::new(1.05, -0.3, 0.2), radius: 1.0 };
    let mut last_err = f64::INFINITY;
    for k in 0..=4 {
        let s = bead_sphere(&bead, k).unwrap();
        assert_eq!(s.triangles.len(), 20 * 4usize.pow(k));
        assert_eq!(euler_characteristic(&s), 2);
        assert!(boundary(&s).is_empty());
        for p in &s.vertices {
            assert!(sphere_distance(*p, &bead).abs() < 1e-14);
        }
        // translated sphere: the flux volume is still the enclosed volume
        let err = rel(s.flux_volume(), 4.0 * PI / 3.0);
        eprintln!("icosphere k = {k}: volume error {err:.2e}, area error {:.2e}", rel(s.area(), 4.0 * PI));
        assert!(s.flux_volume() > 0.0 && err < last_err / 3.0, "k = {k}: {err}");
        last_err = err;
    }
    assert!(last_err < 3e-3);
    // The default resolution (3): every triangle within 5e-3 R of the sphere
    // (a centroid is the deepest point of a flat triangle).
    let s = bead_sphere(&bead, ExportOptions::default().bead_subdivisions).unwrap();
    let sag = s.triangles.iter().map(|t| -sphere_distance(Point3::from(t.iter().map(|&i| s.vertices[i].coords).sum::<Vector3<f64>>() / 3.0), &bead)).fold(0.0, f64::max);
    eprintln!("default icosphere: {} triangles, deepest centroid {sag:.2e} R inside", s.triangles.len());
    assert!(sag > 0.0 && sag < 5e-3);
    assert!(matches!(bead_sphere(&bead, 7), Err(TrimerError::InvalidInput { .. })));
}

// ---- a small reader per format -------------------------------------------

/// What a reader found: vertices, triangles, and named parts (object name or
/// cell-field value -> triangle count).
#[derive(Debug, Default)]
struct ReadBack {
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[usize; 3]>,
    parts: BTreeMap<String, usize>,
}

fn floats(s: &str) -> Vec<f64> {
    s.split_whitespace().map(|x| x.parse::<f64>().unwrap_or_else(|_| panic!("not a number: {x}"))).collect()
}

fn ints(s: &str) -> Vec<usize> {
    s.split_whitespace().map(|x| x.parse::<usize>().unwrap_or_else(|_| panic!("not an index: {x}"))).collect()
}

fn read_obj(text: &str) -> ReadBack {
    let mut r = ReadBack::default();
    let mut object = String::new();
    for line in text.lines() {
        let (key, rest) = line.split_once(' ').unwrap_or((line, ""));
        match key {
            "#" => {}
            "o" => {
                object = rest.to_string();
                assert!(r.parts.insert(object.clone(), 0).is_none(), "object {object} twice");
            }
            "v" => {
                let v = floats(rest);
                assert_eq!(v.len(), 3);
                r.vertices.push([v[0], v[1], v[2]]);
            }
            "f" => {
                let f = ints(rest);
                assert_eq!(f.len(), 3);
                // 1-based, and only vertices already defined
                assert!(f.iter().all(|&i| i >= 1 && i <= r.vertices.len()), "face {f:?}");
                r.triangles.push([f[0] - 1, f[1] - 1, f[2] - 1]);
                *r.parts.get_mut(&object).expect("a face inside an object") += 1;
            }
            other => panic!("unexpected obj line kind {other:?}"),
        }
    }
    r
}

fn read_ply(text: &str) -> ReadBack {
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("ply"));
    assert_eq!(lines.next(), Some("format ascii 1.0"));
    let (mut nv, mut nf, mut face_props) = (None, None, Vec::new());
    let mut in_face = false;
    for line in lines.by_ref() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["comment", ..] => {}
            ["element", "vertex", n] => (nv, in_face) = (Some(n.parse::<usize>().unwrap()), false),
            ["element", "face", n] => (nf, in_face) = (Some(n.parse::<usize>().unwrap()), true),
            ["property", "double", c] if !in_face => assert!(["x", "y", "z"].contains(c)),
            ["property", "list", "uchar", "int", "vertex_indices"] if in_face => face_props.push("vertex_indices".to_string()),
            ["property", "int", name] if in_face => face_props.push(name.to_string()),
            ["end_header"] => break,
            other => panic!("unexpected ply header line {other:?}"),
        }
    }
    let (nv, nf) = (nv.unwrap(), nf.unwrap());
    let mut r = ReadBack::default();
    for _ in 0..nv {
        let v = floats(lines.next().expect("vertex line"));
        assert_eq!(v.len(), 3);
        r.vertices.push([v[0], v[1], v[2]]);
    }
    for _ in 0..nf {
        let f = ints(lines.next().expect("face line"));
        assert_eq!(f[0], 3);
        assert_eq!(f.len(), 4 + face_props.len() - 1);
        assert!(f[1..4].iter().all(|&i| i < nv));
        r.triangles.push([f[1], f[2], f[3]]);
        if face_props.len() == 2 {
            *r.parts.entry(format!("{}={}", face_props[1], f[4])).or_default() += 1;
        }
    }
    assert!(lines.all(|l| l.trim().is_empty()), "data after the counted elements");
    r
}

fn read_vtk(text: &str) -> ReadBack {
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("# vtk DataFile Version 3.0"));
    assert!(lines.next().unwrap().len() < 256, "title line");
    assert_eq!(lines.next(), Some("ASCII"));
    assert_eq!(lines.next(), Some("DATASET POLYDATA"));
    let mut r = ReadBack::default();
    while let Some(line) = lines.next() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["POINTS", n, "double"] => {
                for _ in 0..n.parse::<usize>().unwrap() {
                    let v = floats(lines.next().unwrap());
                    assert_eq!(v.len(), 3);
                    r.vertices.push([v[0], v[1], v[2]]);
                }
            }
            ["POLYGONS", n, size] => {
                let n: usize = n.parse().unwrap();
                let mut total = 0;
                for _ in 0..n {
                    let f = ints(lines.next().unwrap());
                    total += f.len();
                    assert_eq!(f[0], 3);
                    assert!(f[1..].iter().all(|&i| i < r.vertices.len()));
                    r.triangles.push([f[1], f[2], f[3]]);
                }
                assert_eq!(size.parse::<usize>().unwrap(), total, "POLYGONS size counts every number");
            }
            ["CELL_DATA", n] => {
                assert_eq!(n.parse::<usize>().unwrap(), r.triangles.len());
                let head: Vec<String> = lines.next().unwrap().split_whitespace().map(String::from).collect();
                assert_eq!((head[0].as_str(), head[2].as_str(), head[3].as_str()), ("SCALARS", "int", "1"));
                assert_eq!(lines.next(), Some("LOOKUP_TABLE default"));
                for _ in 0..r.triangles.len() {
                    let k = ints(lines.next().unwrap());
                    *r.parts.entry(format!("{}={}", head[1], k[0])).or_default() += 1;
                }
            }
            [] => {}
            other => panic!("unexpected vtk line {other:?}"),
        }
    }
    r
}

fn read_vtu(text: &str) -> ReadBack {
    let attr = |name: &str| -> usize {
        let re = regex::Regex::new(&format!(r#"{name}="(\d+)""#)).unwrap();
        re.captures(text).unwrap_or_else(|| panic!("{name}"))[1].parse().unwrap()
    };
    let (np, nc) = (attr("NumberOfPoints"), attr("NumberOfCells"));
    assert!(text.trim_start().starts_with("<?xml") && text.trim_end().ends_with("</VTKFile>"));
    let array = |name: &str| -> String {
        let re = regex::Regex::new(&format!(r#"(?s)<DataArray [^>]*Name="{name}"[^>]*>(.*?)</DataArray>"#)).unwrap();
        re.captures(text).unwrap_or_else(|| panic!("array {name}"))[1].to_string()
    };
    let points = regex::Regex::new(r#"(?s)<Points>\s*<DataArray [^>]*NumberOfComponents="3"[^>]*>(.*?)</DataArray>"#).unwrap().captures(text).unwrap()[1]
        .to_string();
    let p = floats(&points);
    assert_eq!(p.len(), 3 * np);
    let conn = ints(&array("connectivity"));
    let offsets = ints(&array("offsets"));
    let types = ints(&array("types"));
    assert_eq!((conn.len(), offsets.len(), types.len()), (3 * nc, nc, nc));
    assert!(types.iter().all(|&t| t == 5), "VTK_TRIANGLE");
    assert!(offsets.iter().enumerate().all(|(k, &o)| o == 3 * (k + 1)));
    assert!(conn.iter().all(|&i| i < np));
    let mut r = ReadBack {
        vertices: p.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
        triangles: conn.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
        parts: BTreeMap::new(),
    };
    if text.contains("<CellData") {
        for k in ints(&array("bead")) {
            *r.parts.entry(format!("bead={k}")).or_default() += 1;
        }
    }
    r
}

fn read(path: &Path) -> ReadBack {
    let text = std::fs::read_to_string(path).unwrap();
    match MeshFormat::from_path(path).unwrap() {
        MeshFormat::Obj => read_obj(&text),
        MeshFormat::Ply => read_ply(&text),
        MeshFormat::Vtk => read_vtk(&text),
        MeshFormat::Vtu => read_vtu(&text),
    }
}

fn same_surface(r: &ReadBack, s: &TriSurface, vertex_offset: usize) {
    for (k, t) in s.triangles.iter().enumerate() {
        assert_eq!(r.triangles[k], t.map(|i| i + vertex_offset));
    }
    for (k, p) in s.vertices.iter().enumerate() {
        let q = r.vertices[k + vertex_offset];
        assert!((0..3).all(|i| (q[i] - p[i]).abs() <= 1e-15), "{q:?} vs {p:?}");
    }
}

/// Every format written and read back: counts, indices, the liquid's
/// triangles and positions as given (to 1e-15 R), the beads as objects
/// (.obj) or as the companion file with its `bead` field; no temporary file
/// left over; file permissions for sharing.
#[test]
fn every_format_reads_back() {
    let scene = bridge_scene();
    let part = trimer::minimizer::bridge::start_mesh(&scene, Default::default()).unwrap();
    let liquid = unfold(&part, &eighth()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let opts = ExportOptions { beads: true, bead_subdivisions: 2 };
    let per_bead = 320;
    for ext in MeshFormat::EXTENSIONS {
        let path = dir.path().join(format!("bridge.{ext}"));
        let w = write_mesh(&path, &liquid, &scene.beads, opts).unwrap();
        assert_eq!((w.vertices, w.triangles), (liquid.vertices.len(), liquid.triangles.len()));
        let r = read(&path);
        same_surface(&r, &liquid, 0);
        if ext == "obj" {
            assert!(w.beads_path.is_none());
            let names: Vec<&str> = r.parts.keys().map(String::as_str).collect();
            assert_eq!(names, ["bead1", "bead2", "liquid"]);
            assert_eq!((r.parts["liquid"], r.parts["bead1"], r.parts["bead2"]), (liquid.triangles.len(), per_bead, per_bead));
            assert_eq!(r.triangles.len(), liquid.triangles.len() + 2 * per_bead);
            // bead 2's sphere comes after bead 1's, on bead 2's centre
            let last = r.vertices.last().unwrap();
            assert!(sphere_distance(Point3::new(last[0], last[1], last[2]), &scene.beads[1]).abs() < 1e-14);
        } else {
            assert_eq!(r.triangles.len(), liquid.triangles.len());
            assert!(r.parts.is_empty(), "no cell field on the liquid");
            let bp = w.beads_path.clone().unwrap();
            assert_eq!(bp, dir.path().join(format!("bridge.beads.{ext}")));
            let rb = read(&bp);
            assert_eq!(rb.triangles.len(), 2 * per_bead);
            assert_eq!(rb.parts, BTreeMap::from([("bead=1".to_string(), per_bead), ("bead=2".to_string(), per_bead)]));
            let sphere1 = bead_sphere(&scene.beads[0], 2).unwrap();
            same_surface(&rb, &sphere1, 0);
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o644);
        }
    }
    let names: BTreeSet<String> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names.len(), 7, "four meshes and three companions, no temporary files: {names:?}");
    // Without beads: only the liquid.
    let w = write_mesh(dir.path().join("alone.VTK"), &liquid, &scene.beads, ExportOptions { beads: false, ..opts }).unwrap();
    assert!(w.beads_path.is_none() && !dir.path().join("alone.beads.VTK").exists() && !dir.path().join("alone.beads.vtk").exists());
    assert_eq!(read_vtk(&std::fs::read_to_string(dir.path().join("alone.VTK")).unwrap()).triangles.len(), liquid.triangles.len());
}

/// Bad names fail when the export is opened, before any work, with the
/// field and the allowed extensions; an export dropped unfinished leaves an
/// existing file alone and no temporary file behind; a broken surface is
/// refused rather than written.
#[test]
fn bad_names_and_unfinished_exports() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["out.stl", "out", "out.obj.gz"] {
        match MeshExport::create(dir.path().join(name), ExportOptions::default()) {
            Err(TrimerError::InvalidInput { field, allowed, .. }) => {
                assert_eq!(field, "export-mesh");
                for ext in [".obj", ".ply", ".vtk", ".vtu"] {
                    assert!(allowed.contains(ext), "{allowed}");
                }
            }
            other => panic!("{name}: {other:?}"),
        }
    }
    assert!(matches!(MeshExport::create(dir.path().join("no/such/dir/out.obj"), ExportOptions::default()), Err(TrimerError::Io { .. })));
    match MeshExport::create(dir.path().join("out.ply"), ExportOptions { beads: true, bead_subdivisions: 9 }) {
        Err(TrimerError::InvalidInput { field, .. }) => assert_eq!(field, "bead subdivisions"),
        other => panic!("{other:?}"),
    }
    let target = dir.path().join("kept.ply");
    std::fs::write(&target, "old").unwrap();
    {
        let e = MeshExport::create(&target, ExportOptions::default()).unwrap();
        assert_eq!(e.beads_path(), Some(dir.path().join("kept.beads.ply").as_path()));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3, "the target and two temporary files");
    }
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "old");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    let broken = TriSurface { vertices: vec![Point3::origin(); 2], triangles: vec![[0, 1, 2]] };
    assert!(matches!(write_mesh(&target, &broken, &[], ExportOptions::default()), Err(TrimerError::InvalidInput { .. })));
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "old");
}

/// The exported bridge (1/8 start surface) and trimer (quarter start
/// surface) in the formats `exts`, with bead companions: (path, points,
/// triangles, whether it carries the `bead` cell field).
fn exported_scenes(dir: &Path, exts: &[&str]) -> Vec<(std::path::PathBuf, usize, usize, bool)> {
    let bridge = bridge_scene();
    let trimer = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.1, s23: 0.1 }, 5.0, Control::Volume(0.05), Morphology::Trimer).unwrap();
    let model = ThreeModel::new(&trimer, trimer::evolver::trimer::datafile::ModelKind::Quarter).unwrap();
    let mirrors: Vec<Mirror> = model.mirrors.iter().map(|m| Mirror::new(m.normal, 0.0)).collect();
    let cases = [
        ("bridge", unfold(&trimer::minimizer::bridge::start_mesh(&bridge, Default::default()).unwrap(), &eighth()).unwrap(), bridge.beads.clone()),
        ("trimer", unfold(&start_as_mesh(&model), &mirrors).unwrap(), trimer.beads.clone()),
    ];
    let opts = ExportOptions { beads: true, bead_subdivisions: 2 };
    let (sphere_points, sphere_triangles) = (162, 320); // 10 * 4^2 + 2, 20 * 4^2
    let mut expect = Vec::new();
    for (name, liquid, beads) in &cases {
        for ext in exts {
            let w = write_mesh(dir.join(format!("{name}.{ext}")), liquid, beads, opts).unwrap();
            let (bp, bt) = (beads.len() * sphere_points, beads.len() * sphere_triangles);
            match &w.beads_path {
                None => expect.push((w.path.clone(), liquid.vertices.len() + bp, liquid.triangles.len() + bt, false)),
                Some(b) => {
                    expect.push((w.path.clone(), liquid.vertices.len(), liquid.triangles.len(), false));
                    expect.push((b.clone(), bp, bt, true));
                }
            }
        }
    }
    expect
}

/// Runs a Python reader `script` on the files and checks what it prints (a
/// JSON object per path: points, triangles, other_cells, max_index,
/// cell_data) against what was written.
fn python_reads(script: &str, expect: &[(std::path::PathBuf, usize, usize, bool)]) {
    let out = std::process::Command::new("python3")
        .arg("-c")
        .arg(script)
        .args(expect.iter().map(|e| e.0.as_os_str()))
        .output()
        .expect("python3 runs");
    assert!(out.status.success(), "the reader failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for (path, points, triangles, field) in expect {
        let g = &got[path.to_str().unwrap()];
        eprintln!("{}: {g}", path.file_name().unwrap().to_string_lossy());
        assert_eq!(g["points"], *points, "{path:?}");
        assert_eq!(g["triangles"], *triangles, "{path:?}");
        assert_eq!(g["other_cells"].as_u64(), Some(0), "{path:?}");
        assert!(g["max_index"].as_u64().unwrap() < *points as u64, "{path:?}");
        let has_bead = g["cell_data"].as_array().unwrap().iter().any(|k| k == "bead");
        assert_eq!(has_bead, *field, "{path:?}: {}", g["cell_data"]);
    }
}

/// A real reader accepts the files: Python's meshio (`pip install meshio`)
/// reads the .obj, .ply and .vtu files and companions of the exported bridge
/// and trimer with the written point and triangle counts, indices in range
/// and the `bead` cell field. (meshio reads legacy .vtk only as
/// UNSTRUCTURED_GRID, not POLYDATA; VTK itself reads those below.) Ignored:
/// needs python3 with meshio.
#[test]
#[ignore]
fn meshio_reads_the_exported_files() {
    const SCRIPT: &str = r#"
import json, sys, meshio
out = {}
for p in sys.argv[1:]:
    m = meshio.read(p)
    tri = [c.data for c in m.cells if c.type == "triangle"]
    out[p] = {
        "points": len(m.points),
        "triangles": sum(len(t) for t in tri),
        "other_cells": sum(len(c.data) for c in m.cells if c.type != "triangle"),
        "max_index": int(max(t.max() for t in tri)),
        "cell_data": sorted(m.cell_data.keys()),
    }
print(json.dumps(out))
"#;
    let dir = tempfile::tempdir().unwrap();
    python_reads(SCRIPT, &exported_scenes(dir.path(), &["obj", "ply", "vtu"]));
}

/// VTK's own readers, the ones ParaView uses (vtkOBJReader, vtkPLYReader,
/// vtkPolyDataReader for the legacy POLYDATA .vtk, vtkXMLUnstructuredGridReader
/// for .vtu; `pip install vtk`), read every format with the written counts,
/// only triangles, and the `bead` cell field (except from .ply). Ignored: needs python3 with vtk.
#[test]
#[ignore]
fn vtk_reads_every_exported_file() {
    const SCRIPT: &str = r#"
import json, sys
from vtkmodules.vtkIOGeometry import vtkOBJReader
from vtkmodules.vtkIOPLY import vtkPLYReader
from vtkmodules.vtkIOLegacy import vtkPolyDataReader
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
readers = {"obj": vtkOBJReader, "ply": vtkPLYReader, "vtk": vtkPolyDataReader, "vtu": vtkXMLUnstructuredGridReader}
out = {}
for p in sys.argv[1:]:
    r = readers[p.rsplit(".", 1)[1]]()
    r.SetFileName(p)
    if hasattr(r, "ReadAllScalarsOn"):
        r.ReadAllScalarsOn()
    r.Update()
    d = r.GetOutput()
    n = d.GetNumberOfCells()
    tri = [i for i in range(n) if d.GetCellType(i) == 5]
    ids = [d.GetCell(i).GetPointId(k) for i in tri for k in range(3)]
    cd = d.GetCellData()
    out[p] = {
        "points": d.GetNumberOfPoints(),
        "triangles": len(tri),
        "other_cells": n - len(tri),
        "max_index": max(ids),
        "cell_data": sorted(cd.GetArrayName(k) for k in range(cd.GetNumberOfArrays())),
    }
print(json.dumps(out))
"#;
    let dir = tempfile::tempdir().unwrap();
    let mut expect = exported_scenes(dir.path(), &MeshFormat::EXTENSIONS);
    // vtkPLYReader keeps only the face properties it knows (colours,
    // texture coordinates): the beads' geometry, not their `bead` field.
    for e in &mut expect {
        if e.0.extension().is_some_and(|x| x == "ply") {
            e.3 = false;
        }
    }
    python_reads(SCRIPT, &expect);
}
