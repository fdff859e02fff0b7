//! Tests of the contact-line forces and the pair decomposition on synthetic
//! contact lines with exact answers, and on a real evolver dump (a free drop
//! on a sphere: the net force on the sphere must vanish).

use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};
use trimer::evolver::dump::parse_dump;
use trimer::forces::{
    ContactEdge, Mirror, bead_forces, bead_torques, check_closed, contact_edges, decompose, line_forces, net_force,
    reassemble, wetted_vector_areas,
};
use trimer::mesh::{Body, Edge, Facet, Mesh, OrientedEdge, Vertex};
use trimer::scene::Bead;

fn bead(x: f64, y: f64, z: f64) -> Bead {
    Bead { center: Point3::new(x, y, z), radius: 1.0 }
}

/// Orthonormal e1, e2 with e1 x e2 = p.
fn basis(p: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let trial = if p.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = (trial - p * trial.dot(&p)).normalize();
    (e1, p.cross(&e1))
}

/// Point of the circle of angular radius alpha about pole p on the unit sphere at c.
fn circle_point(c: Point3<f64>, p: Vector3<f64>, alpha: f64, phi: f64) -> Point3<f64> {
    let (e1, e2) = basis(p);
    c + (e1 * phi.cos() + e2 * phi.sin()) * alpha.sin() + p * alpha.cos()
}

/// The arc phi in [phi0, phi1] as n segments, counter-clockwise about p seen
/// from outside (wetted cap, around p, on the left).
fn arc(bead_index: usize, c: Point3<f64>, p: Vector3<f64>, alpha: f64, phi0: f64, phi1: f64, n: usize) -> Vec<ContactEdge> {
    (0..n)
        .map(|k| {
            let f = |k: usize| phi0 + (phi1 - phi0) * k as f64 / n as f64;
            ContactEdge { bead: bead_index, a: circle_point(c, p, alpha, f(k)), b: circle_point(c, p, alpha, f(k + 1)) }
        })
        .collect()
}

/// Exact force on a bead from an axisymmetric contact circle at filling angle
/// alpha about pole p: along p, 2 pi sin(alpha) sin(alpha + theta0) from the
/// line and -P pi sin^2(alpha) from the pressure.
fn exact_axial(alpha: f64, theta0: f64, pressure: f64) -> f64 {
    2.0 * PI * alpha.sin() * (alpha + theta0).sin() - pressure * PI * alpha.sin().powi(2)
}

#[test]
fn circle_force_converges_to_the_exact_value_at_second_order() {
    let c = Point3::new(-1.05, 0.2, 0.3);
    let p = Vector3::new(1.0, 0.5, -0.2).normalize();
    let beads = [bead(c.x, c.y, c.z)];
    for &(alpha, theta_deg, pressure) in &[(0.6, 5.0, -1.3), (1.1, 40.0, 2.0), (0.2, 0.0, -8.0)] {
        let theta = f64::to_radians(theta_deg);
        let exact = p * exact_axial(alpha, theta, pressure);
        let mut errs = Vec::new();
        for n in [16, 32, 64, 128, 256] {
            let e = arc(0, c, p, alpha, 0.0, 2.0 * PI, n);
            check_closed(&e, 1e-12).unwrap();
            let f = bead_forces(&e, &beads, theta, pressure)[0];
            // Relative to the scale of the line force (the total can be a
            // small difference of line and pressure parts).
            errs.push((f - exact).norm() / (2.0 * PI * alpha.sin()));
            // An axisymmetric line exerts no torque about the bead centre.
            assert!(bead_torques(&e, &beads, theta)[0].norm() < 1e-13);
        }
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!((order - 2.0).abs() < 0.05, "alpha {alpha}: convergence order {order} ({errs:?})");
        }
        assert!(errs[4] < 1e-4, "{errs:?}");
    }
}

#[test]
fn pressure_part_is_the_exact_polygon_vector_area() {
    // Regular N-gon inscribed in the contact circle: area (N/2) sin(2 pi/N) sin^2(alpha).
    let c = Point3::new(0.3, -1.0, 2.0);
    let p = Vector3::new(0.0, 0.6, 0.8);
    let (alpha, n) = (0.7, 12);
    let a = wetted_vector_areas(&arc(0, c, p, alpha, 0.0, 2.0 * PI, n), &[bead(c.x, c.y, c.z)])[0];
    let exact = p * (n as f64 / 2.0 * (2.0 * PI / n as f64).sin() * alpha.sin().powi(2));
    assert!((a - exact).norm() < 1e-14, "{a} vs {exact}");
    // The pressure force is -P times that vector area, linear in P.
    let e = arc(0, c, p, alpha, 0.0, 2.0 * PI, n);
    let b = [bead(c.x, c.y, c.z)];
    let d = bead_forces(&e, &b, 0.3, -2.0)[0] - bead_forces(&e, &b, 0.3, 0.0)[0];
    assert!((d - exact * 2.0).norm() < 1e-14);
}

/// A fake free surface over a contact circle: one triangle per contact edge,
/// its third vertex a small step along the liquid surface direction
/// m = N sin(theta) - n_s cos(theta) (overhanging the wetted cap for theta < 90).
/// Edge directions and facet orientations are scrambled; with `body` the
/// facets form a body that uses each one outwards.
fn fake_mesh(c: Point3<f64>, p: Vector3<f64>, alpha: f64, theta: f64, n: usize, body: bool, seed: u64) -> Mesh {
    let mut rng = seed;
    let mut coin = move || {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (rng >> 33) & 1 == 1
    };
    let mut m = Mesh::default();
    let pts: Vec<Point3<f64>> = (0..n).map(|k| circle_point(c, p, alpha, 2.0 * PI * k as f64 / n as f64)).collect();
    for (k, q) in pts.iter().enumerate() {
        m.vertices.push(Vertex { id: k + 1, pos: *q, constraints: vec![1], fixed: false });
    }
    let add_edge = |m: &mut Mesh, a: usize, b: usize, cons: Vec<usize>, flip: bool| -> OrientedEdge {
        let id = m.edges.len() + 1;
        m.edges.push(Edge { id, v: if flip { [b, a] } else { [a, b] }, constraints: cons, fixed: false });
        OrientedEdge { edge: id - 1, reversed: flip }
    };
    let mut body_facets = Vec::new();
    for k in 0..n {
        let (a, b) = (pts[k], pts[(k + 1) % n]);
        let mid = Point3::from((a.coords + b.coords) / 2.0);
        let normal = (mid - c).normalize();
        let t = (b - a).normalize();
        let conormal = t.cross(&normal);
        let w = mid + (normal * theta.sin() - conormal * theta.cos()) * 0.05;
        let wi = m.vertices.len();
        m.vertices.push(Vertex { id: wi + 1, pos: w, constraints: vec![], fixed: false });
        let (ia, ib) = (k, (k + 1) % n);
        let e0 = add_edge(&mut m, ia, ib, vec![1], coin());
        let e1 = add_edge(&mut m, ib, wi, vec![], coin());
        let e2 = add_edge(&mut m, wi, ia, vec![], coin());
        // Loop a -> b -> w: outward normal of the liquid.
        let mut loop_ = vec![e0, e1, e2];
        let flip_facet = body && coin();
        if flip_facet {
            loop_.reverse();
            for oe in &mut loop_ {
                oe.reversed = !oe.reversed;
            }
        }
        let fi = m.facets.len();
        m.facets.push(Facet { id: fi + 1, edges: loop_, constraints: vec![] });
        body_facets.push((fi, flip_facet));
    }
    if body {
        m.bodies.push(Body { id: 1, facets: body_facets, target_volume: None, volume: None, pressure: None });
    }
    m
}

#[test]
fn contact_edges_are_oriented_with_the_cap_on_the_left() {
    let c = Point3::new(1.05, 0.0, 0.0);
    let p = -Vector3::x();
    let beads = [bead(-1.05, 0.0, 0.0), bead(c.x, c.y, c.z)];
    let (alpha, n) = (0.5, 40);
    let want = arc(1, c, p, alpha, 0.0, 2.0 * PI, n);
    for &theta_deg in &[5.0, 45.0, 85.0] {
        let theta = f64::to_radians(theta_deg);
        for body in [true, false] {
            for seed in 1..4 {
                let m = fake_mesh(c, p, alpha, theta, n, body, seed);
                // The facets, as the body uses them, are oriented: each facet's
                // normal points out of the liquid, away from the bead.
                let got = contact_edges(&m, &[(1, 1)], &beads).unwrap();
                assert_eq!(got.len(), n);
                for (g, w) in got.iter().zip(&want) {
                    assert_eq!(g.bead, 1);
                    assert!((g.a - w.a).norm() < 1e-12 && (g.b - w.b).norm() < 1e-12, "theta {theta_deg} body {body}");
                }
            }
        }
    }
    // Unknown constraint, bead out of range: errors, not panics.
    let m = fake_mesh(c, p, alpha, 0.1, n, true, 1);
    assert!(contact_edges(&m, &[(7, 1)], &beads).is_err());
    assert!(contact_edges(&m, &[(1, 5)], &beads).is_err());
}

#[test]
fn quarter_arc_reassembled_by_two_mirrors_equals_the_full_circle() {
    let s = 0.1;
    let beads = [bead(-(1.0 + s / 2.0), 0.0, 0.0), bead(1.0 + s / 2.0, 0.0, 0.0)];
    let (alpha, theta, pressure, n) = (0.45, f64::to_radians(5.0), -1.7, 64);
    let c1 = beads[0].center;
    let full1 = arc(0, c1, Vector3::x(), alpha, 0.0, 2.0 * PI, n);
    let quarter = arc(0, c1, Vector3::x(), alpha, 0.0, PI / 2.0, n / 4);
    let mirrors = [Mirror::y0(), Mirror::z0()];
    let rebuilt = reassemble(&quarter, &mirrors, &beads).unwrap();
    assert_eq!(rebuilt.len(), n);
    check_closed(&rebuilt, 1e-12).unwrap();
    assert!(check_closed(&quarter, 1e-12).is_err(), "a quarter arc is open");
    let f_full = bead_forces(&full1, &beads, theta, pressure);
    let f_rebuilt = bead_forces(&rebuilt, &beads, theta, pressure);
    assert!((f_full[0] - f_rebuilt[0]).norm() < 1e-13, "{} vs {}", f_full[0], f_rebuilt[0]);
    let exact = exact_axial(alpha, theta, pressure);
    assert!((f_rebuilt[0].x - exact).abs() / exact < 2e-3);
    // Every segment of the full circle is found in the rebuilt set, same direction.
    for e in &full1 {
        assert!(rebuilt.iter().any(|r| (r.a - e.a).norm() < 1e-12 && (r.b - e.b).norm() < 1e-12));
    }
    // Adding the mid-plane x = 0 builds bead 2's contact line too.
    let both = reassemble(&quarter, &[Mirror::x0(), Mirror::y0(), Mirror::z0()], &beads).unwrap();
    assert_eq!(both.len(), 2 * n);
    check_closed(&both, 1e-12).unwrap();
    let f = bead_forces(&both, &beads, theta, pressure);
    assert!((f[0] - f_full[0]).norm() < 1e-13);
    assert!((f[1] + f[0]).norm() < 1e-13, "mirror image force: {} vs {}", f[1], f[0]);
    assert!(net_force(&f).norm() < 1e-13);
    let pf = decompose(&beads, &f).unwrap();
    assert!((pf.f12 - f_full[0].x).abs() < 1e-13);
    assert!(pf.f12 > 0.0, "a concave bridge attracts");
    assert!(pf.residual < 1e-12 && pf.out_of_plane < 1e-12);
    assert_eq!(pf.f13, None);
}

#[test]
fn decompose_recovers_known_pair_forces() {
    let beads = [bead(-1.05, 0.0, 0.0), bead(1.05, 0.0, 0.0), bead(0.3, 1.9, 0.0)];
    let n = |i: usize, j: usize| (beads[j].center - beads[i].center).normalize();
    let (f12, f13, f23) = (5.1, -0.7, 3.3);
    let forces = vec![f12 * n(0, 1) + f13 * n(0, 2), f12 * n(1, 0) + f23 * n(1, 2), f13 * n(2, 0) + f23 * n(2, 1)];
    let pf = decompose(&beads, &forces).unwrap();
    assert!((pf.f12 - f12).abs() < 1e-13 && (pf.f13.unwrap() - f13).abs() < 1e-13 && (pf.f23.unwrap() - f23).abs() < 1e-13, "{pf:?}");
    assert!(pf.residual < 1e-14 && pf.out_of_plane < 1e-15, "{pf:?}");
    // Inconsistent input: an out-of-plane push and a net in-plane force.
    let mut bad = forces.clone();
    bad[0] += Vector3::new(0.0, 0.0, 0.01);
    let pf = decompose(&beads, &bad).unwrap();
    assert!((pf.out_of_plane - 0.01).abs() < 1e-14 && pf.residual >= 0.01 - 1e-14, "{pf:?}");
    let mut bad = forces.clone();
    bad[2] += Vector3::new(0.02, 0.0, 0.0);
    let pf = decompose(&beads, &bad).unwrap();
    assert!(pf.residual > 1e-3 && pf.residual <= 0.02 + 1e-14, "{pf:?}");
    // Two beads: F12 is the force on bead 1 along n_12.
    let two = [bead(-1.0, 0.0, 0.0), bead(1.0, 0.0, 0.0)];
    let pf = decompose(&two, &[Vector3::new(4.0, 0.1, 0.0), Vector3::new(-4.0, -0.1, 0.0)]).unwrap();
    assert_eq!(pf.f12, 4.0);
    assert!((pf.out_of_plane - 0.02f64.sqrt()).abs() < 1e-15);
    // Bad shapes are errors.
    assert!(decompose(&two, &forces).is_err());
    assert!(decompose(&[bead(-3.0, 0.0, 0.0), bead(0.0, 0.0, 0.0), bead(3.0, 0.0, 0.0)], &forces).is_err());
    assert!(decompose(&[beads[0], beads[1], beads[2], beads[2]], &[forces[0]; 4]).is_err());
}

#[test]
fn a_free_drop_on_a_real_evolver_sphere_exerts_no_net_force() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/drop");
    let mesh = parse_dump(&trimer::evolver::runner::read_recorded(&dir.join("drop.dmp")).unwrap()).unwrap();
    let beads = [bead(0.0, 0.0, 0.0)];
    let theta = f64::to_radians(60.0);
    let pressure = mesh.bodies[0].pressure.unwrap();
    let edges = contact_edges(&mesh, &[(1, 0)], &beads).unwrap();
    check_closed(&edges, 1e-12).unwrap();
    // Topological (body) and geometric (overhang) orientation agree.
    let mut bodiless = mesh.clone();
    bodiless.bodies.clear();
    assert_eq!(contact_edges(&bodiless, &[(1, 0)], &beads).unwrap(), edges);
    let line = line_forces(&edges, &beads, theta)[0];
    let f = bead_forces(&edges, &beads, theta, pressure)[0];
    // The line pulls towards the drop (+z), the pressure (P > 0) pushes back.
    assert!(line.z > 1.0, "{line}");
    let imbalance = f.norm() / line.norm();
    eprintln!("drop on sphere, {} facets: line force z {:.6}, net force {:?}, relative imbalance {imbalance:.2e}", mesh.facets.len(), line.z, f.as_slice());
    assert!(imbalance < 5e-3, "net force {f} vs line force {line}");
    // The chord form is the one consistent with evolver's chord-discretised
    // energy: the smooth-curve form (exact for circles) balances worse here,
    // because it measures a smooth line at the coarse mesh's contact angle
    // and pressure. Both must still be small.
    let smooth = trimer::forces::bead_forces_smooth(&edges, &beads, theta, pressure)[0];
    eprintln!("  smooth contact curve: net force {:?}", smooth.as_slice());
    assert!(smooth.norm() > f.norm() && smooth.norm() < 3e-2 * line.norm(), "{smooth} vs {f}");
    // The virtual-work force (derivative of the discrete energy) is small too:
    // it measures how far the free vertices are from stationary.
    let vw = trimer::forces::virtual_work_forces(&mesh, &[(1, 0)], &beads, pressure, &[]).unwrap()[0];
    eprintln!("  virtual work: net force {:?}", vw.as_slice());
    assert!(vw.norm() < 2e-3 * line.norm(), "{vw}");
    assert!(trimer::forces::virtual_work_forces(&bodiless, &[(1, 0)], &beads, pressure, &[]).is_err(), "needs body orientation");
    assert!(f.x.abs() < 1e-9 && f.y.abs() < 1e-9, "the fourfold-symmetric drop has no sideways force: {f}");
}

/// Surface of revolution r(x) about the x axis, x in [x0, x1] (k rings) and
/// phi in [0, phi1] (n segments), triangulated, normals outward, in one body;
/// edges on the rings at x = 0 carry constraint 2. Columns j >= `flip_from`
/// use the other diagonal (n/2 makes a full mesh symmetric under z -> -z).
fn revolution_flip(r: impl Fn(f64) -> f64, x0: f64, x1: f64, k: usize, phi1: f64, n: usize, flip_from: usize) -> Mesh {
    let mut m = Mesh::default();
    let closed = (phi1 - 2.0 * PI).abs() < 1e-12;
    let cols = if closed { n } else { n + 1 };
    let idx = |i: usize, j: usize| i * cols + (j % cols);
    for i in 0..=k {
        let x = x0 + (x1 - x0) * i as f64 / k as f64;
        for j in 0..cols {
            let phi = phi1 * j as f64 / n as f64;
            let on_plane = x.abs() < 1e-12;
            m.vertices.push(Vertex {
                id: m.vertices.len() + 1,
                pos: Point3::new(x, r(x) * phi.cos(), r(x) * phi.sin()),
                constraints: if on_plane { vec![2] } else { vec![] },
                fixed: false,
            });
        }
    }
    let mut edge_of = std::collections::HashMap::new();
    let mut edge = |m: &mut Mesh, a: usize, b: usize| -> OrientedEdge {
        let key = (a.min(b), a.max(b));
        let e = *edge_of.entry(key).or_insert_with(|| {
            let both = m.vertices[a].constraints.contains(&2) && m.vertices[b].constraints.contains(&2);
            m.edges.push(Edge { id: m.edges.len() + 1, v: [key.0, key.1], constraints: if both { vec![2] } else { vec![] }, fixed: false });
            m.edges.len() - 1
        });
        OrientedEdge { edge: e, reversed: m.edges[e].v[0] != a }
    };
    let mut body = Vec::new();
    for i in 0..k {
        for j in 0..n {
            let (p00, p01, p10, p11) = (idx(i, j), idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1));
            // Outward normal: (phi-direction) x (x-direction) = e_r.
            let tris = if j < flip_from { [[p00, p11, p10], [p00, p01, p11]] } else { [[p00, p01, p10], [p01, p11, p10]] };
            for tri in tris {
                let loop_ = vec![edge(&mut m, tri[0], tri[1]), edge(&mut m, tri[1], tri[2]), edge(&mut m, tri[2], tri[0])];
                m.facets.push(Facet { id: m.facets.len() + 1, edges: loop_, constraints: vec![] });
                body.push((m.facets.len() - 1, false));
            }
        }
    }
    m.bodies.push(Body { id: 1, facets: body, target_volume: None, volume: None, pressure: None });
    m
}

fn revolution(r: impl Fn(f64) -> f64, x0: f64, x1: f64, k: usize, phi1: f64, n: usize) -> Mesh {
    revolution_flip(r, x0, x1, k, phi1, n, usize::MAX)
}

#[test]
fn plane_cut_force_converges_to_the_exact_neck_force() {
    let r = |x: f64| 0.5 + 0.2 * x * x;
    let pressure = -1.4;
    let exact = |x0: f64| {
        let slope = 0.4 * x0;
        2.0 * PI * r(x0) / (1.0 + slope * slope).sqrt() - pressure * PI * r(x0).powi(2)
    };
    // x0 = 0.4 is on a ring of vertices at every level; 0.3137 never is.
    for (x0, min_order) in [(0.4, 1.8), (0.3137, 1.0)] {
        let mut errs = Vec::new();
        for level in 0..4 {
            let (k, n) = (10 << level, 16 << level);
            let m = revolution(r, -1.0, 1.0, k, 2.0 * PI, n);
            let c = trimer::forces::plane_cut_force(&m, Mirror::new(Vector3::x(), x0), &[], pressure).unwrap();
            assert!(c.vector.y.abs() < 1e-12 && c.vector.z.abs() < 1e-12);
            errs.push((c.attraction - exact(x0)).abs() / exact(x0));
        }
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(order > min_order, "x0 {x0}: order {order}: {errs:?}");
        }
        assert!(errs[3] < 5e-4, "{errs:?}");
    }
    let x0 = 0.3;
    // A plane that meets nothing, and an open cut (half a surface), are errors.
    let m = revolution(r, -1.0, 1.0, 10, PI, 16);
    assert!(trimer::forces::plane_cut_force(&m, Mirror::new(Vector3::x(), 5.0), &[], 0.0).is_err());
    assert!(trimer::forces::plane_cut_force(&m, Mirror::new(Vector3::x(), x0), &[], 0.0).is_err());
    // ... closed by the mirror plane z = 0 it is the whole cut again.
    let half = trimer::forces::plane_cut_force(&m, Mirror::new(Vector3::x(), x0), &[Mirror::z0()], pressure).unwrap();
    let full = trimer::forces::plane_cut_force(&revolution_flip(r, -1.0, 1.0, 10, 2.0 * PI, 32, 16), Mirror::new(Vector3::x(), x0), &[], pressure).unwrap();
    assert!((half.attraction - full.attraction).abs() < 1e-12, "{} vs {}", half.attraction, full.attraction);
}

#[test]
fn mirror_cut_force_is_length_minus_pressure_times_area() {
    let r = |x: f64| 0.5 + 0.2 * x * x;
    let (n, pressure) = (64, -1.4);
    let exact_polygon = 2.0 * n as f64 * 0.5 * (PI / n as f64).sin() - pressure * n as f64 / 2.0 * 0.25 * (2.0 * PI / n as f64).sin();
    // Left eighth (x <= 0) and right eighth (x >= 0): the same force.
    for (a, b) in [(-1.0, 0.0), (0.0, 1.0)] {
        let m = revolution(r, a, b, 8, PI / 2.0, n / 4);
        let c = trimer::forces::mirror_cut_force(&m, 2, Mirror::x0(), &[Mirror::y0(), Mirror::z0()], pressure).unwrap();
        assert!((c.attraction - exact_polygon).abs() < 1e-13, "{} vs {exact_polygon}", c.attraction);
        assert!((c.area - n as f64 / 2.0 * 0.25 * (2.0 * PI / n as f64).sin()).abs() < 1e-14);
    }
    // Without the other mirrors the quarter arc is open: an error.
    let m = revolution(r, -1.0, 0.0, 8, PI / 2.0, n / 4);
    assert!(trimer::forces::mirror_cut_force(&m, 2, Mirror::x0(), &[], pressure).is_err());
    // A mirror not perpendicular to the cut plane is refused.
    assert!(trimer::forces::mirror_cut_force(&m, 2, Mirror::x0(), &[Mirror::new(Vector3::new(1.0, 1.0, 0.0), 0.0)], pressure).is_err());
}

#[test]
fn any_cut_through_a_free_bubble_or_drop_transmits_no_force() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let cube = parse_dump(&trimer::evolver::runner::read_recorded(&data.join("cube/cube.dmp")).unwrap()).unwrap();
    let p = cube.bodies[0].pressure.unwrap();
    for (normal, d) in [(Vector3::x(), 0.5), (Vector3::new(1.0, 1.0, 0.3).normalize(), 0.9), (Vector3::z(), 0.2)] {
        let c = trimer::forces::plane_cut_force(&cube, Mirror::new(normal, d), &[], p).unwrap();
        eprintln!("bubble cut n={:?} d={d}: L {:.4} A {:.4} attraction {:.3e}", normal.as_slice(), c.length, c.area, c.attraction);
        assert!(c.attraction.abs() < 0.03 * c.length, "{c:?}");
    }
    let drop = parse_dump(&trimer::evolver::runner::read_recorded(&data.join("drop/drop.dmp")).unwrap()).unwrap();
    let p = drop.bodies[0].pressure.unwrap();
    let c = trimer::forces::plane_cut_force(&drop, Mirror::new(Vector3::z(), 1.05), &[], p).unwrap();
    eprintln!("drop cut z=1.05: L {:.4} A {:.4} attraction {:.3e}", c.length, c.area, c.attraction);
    assert!(c.attraction.abs() < 0.01 * c.length, "{c:?}");
    // Below the contact line the plane meets no facet: an error, not zero.
    assert!(trimer::forces::plane_cut_force(&drop, Mirror::new(Vector3::z(), 0.5), &[], p).is_err());
}

/// A wavy contact loop on the unit sphere at c: polar angle alpha0 + eps cos(3 phi)
/// about pole p, n segments, counter-clockwise seen from outside.
fn wavy(c: Point3<f64>, p: Vector3<f64>, n: usize) -> Vec<ContactEdge> {
    let pt = |k: usize| {
        let phi = 2.0 * PI * k as f64 / n as f64;
        circle_point(c, p, 0.6 + 0.08 * (3.0 * phi).cos(), phi)
    };
    (0..n).map(|k| ContactEdge { bead: 0, a: pt(k), b: pt(k + 1) }).collect()
}

#[test]
fn smooth_contact_curve_is_exact_for_circles_and_fourth_order_otherwise() {
    use trimer::forces::bead_forces_smooth;
    let c = Point3::new(-1.05, 0.2, 0.3);
    let p = Vector3::new(1.0, 0.5, -0.2).normalize();
    let beads = [bead(c.x, c.y, c.z)];
    let (theta, pressure) = (f64::to_radians(5.0), -1.3);
    // Exact on a circle already with 8 segments (up to the 4-point quadrature).
    for n in [8, 32] {
        let f = bead_forces_smooth(&arc(0, c, p, 0.6, 0.0, 2.0 * PI, n), &beads, theta, pressure)[0];
        let exact = p * exact_axial(0.6, theta, pressure);
        assert!((f - exact).norm() < 1e-9 * exact.norm(), "n {n}: {f} vs {exact}");
    }
    // A non-circular loop: reference from Richardson-extrapolated fine chords.
    let (f1, f2) = (bead_forces(&wavy(c, p, 1 << 14), &beads, theta, pressure)[0], bead_forces(&wavy(c, p, 1 << 15), &beads, theta, pressure)[0]);
    let reference = (f2 * 4.0 - f1) / 3.0;
    let mut smooth_err = Vec::new();
    for n in [24, 48, 96] {
        let s = bead_forces_smooth(&wavy(c, p, n), &beads, theta, pressure)[0];
        let chord = bead_forces(&wavy(c, p, n), &beads, theta, pressure)[0];
        let (es, ec) = ((s - reference).norm(), (chord - reference).norm());
        assert!(es < ec / 10.0, "n {n}: smooth {es:e} vs chord {ec:e}");
        eprintln!("wavy loop n {n}: chord error {ec:.3e}, smooth error {es:.3e}");
        smooth_err.push(es);
    }
    for w in smooth_err.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(order > 3.5, "order {order}: {smooth_err:?}");
    }
    // Open arcs fall back to chords at their ends, and reassembled quarter arcs
    // give the full-circle answer.
    let beads2 = [bead(-1.05, 0.0, 0.0), bead(1.05, 0.0, 0.0)];
    let quarter = arc(0, beads2[0].center, Vector3::x(), 0.45, 0.0, PI / 2.0, 8);
    let rebuilt = reassemble(&quarter, &[Mirror::y0(), Mirror::z0()], &beads2).unwrap();
    let f = bead_forces_smooth(&rebuilt, &beads2, theta, pressure)[0];
    assert!((f.x - exact_axial(0.45, theta, pressure)).abs() < 1e-9, "{f}");
}

/// A real evolver bridge (tests/data/bridge_s0_v0.05: s = 0, V = 0.05,
/// theta0 = 5 deg, 1/8 model) against the exact F12 = 5.14645: the
/// contact-line route and the neck route (mirror mid-plane, and a parallel
/// cut between the beads) both converge from below; the neck is several times
/// closer at every level, and any cut between the beads gives the same force.
#[test]
fn real_bridge_contact_line_and_neck_routes_converge_to_the_exact_force() {
    let exact = 5.14645;
    let beads = [bead(-1.0, 0.0, 0.0), bead(1.0, 0.0, 0.0)];
    let theta = f64::to_radians(5.0);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bridge_s0_v0.05");
    let mut prev: Option<(f64, f64)> = None;
    let mut necks = Vec::new();
    let mut vws = Vec::new();
    for level in 1..=3 {
        let m = parse_dump(&trimer::evolver::runner::read_recorded(&dir.join(format!("bridge_L{level}.dmp"))).unwrap()).unwrap();
        let p = m.bodies[0].pressure.unwrap();
        let modelled = contact_edges(&m, &[(2, 1)], &beads).unwrap();
        let all = reassemble(&modelled, &[Mirror::x0(), Mirror::y0(), Mirror::z0()], &beads).unwrap();
        check_closed(&all, 1e-9).unwrap();
        let f = bead_forces(&all, &beads, theta, p);
        let pf = decompose(&beads, &f).unwrap();
        assert!(pf.residual < 1e-12, "the mirror images balance exactly: {pf:?}");
        let neck = trimer::forces::mirror_cut_force(&m, 3, Mirror::x0(), &[Mirror::y0(), Mirror::z0()], p).unwrap();
        let cut = trimer::forces::plane_cut_force(&m, Mirror::new(Vector3::x(), 0.03), &[Mirror::y0(), Mirror::z0()], p).unwrap();
        let (e_line, e_neck) = ((pf.f12 - exact) / exact, (neck.attraction - exact) / exact);
        eprintln!(
            "bridge L{level}: {} facets, contact line F12 {:.6} ({e_line:+.2e}), neck {:.6} ({e_neck:+.2e}), cut x=0.03 {:.6}",
            m.facets.len(),
            pf.f12,
            neck.attraction,
            cut.attraction
        );
        assert!(e_line < 0.0 && e_neck < 0.0);
        assert!(e_neck.abs() < e_line.abs() / 2.5, "level {level}");
        assert!((cut.attraction - neck.attraction).abs() < 2e-4 * exact, "cuts agree: {} vs {}", cut.attraction, neck.attraction);
        if let Some((l, n)) = prev {
            assert!(e_line.abs() < l.abs() / 2.5 && e_neck.abs() < n.abs() / 2.5, "each level closes the gap");
        }
        prev = Some((e_line, e_neck));
        necks.push(neck.attraction);
        // The virtual-work route: the exact derivative of the discrete energy.
        let vw = trimer::forces::virtual_work_forces(&m, &[(2, 1)], &beads, p, &[Mirror::x0(), Mirror::y0(), Mirror::z0()]).unwrap();
        let pv = decompose(&beads, &vw).unwrap();
        assert!(pv.residual < 1e-12);
        let e_vw = (pv.f12 - exact) / exact;
        eprintln!("  virtual work F12 {:.6} ({e_vw:+.2e})", pv.f12);
        assert!(e_vw < 0.0 && e_vw.abs() < e_neck.abs(), "level {level}: virtual work {e_vw:e} vs neck {e_neck:e}");
        vws.push(pv.f12);
    }
    // Second order: the error falls about 4x per level.
    let (d1, d2) = (exact - vws[0], exact - vws[1]);
    assert!(d1 / d2 > 3.5 && (exact - vws[1]) / (exact - vws[2]) > 3.5, "{vws:?}");
    let vw_extrapolated = vws[2] + (vws[2] - vws[1]) / 3.0;
    eprintln!("virtual work extrapolated: {vw_extrapolated:.6} ({:+.2e})", (vw_extrapolated - exact) / exact);
    assert!(((vw_extrapolated - exact) / exact).abs() < 2e-4);
    assert!(prev.unwrap().1.abs() < 2e-3);
    // Second-order Richardson extrapolation of the neck route over levels 2, 3.
    let extrapolated = necks[2] + (necks[2] - necks[1]) / 3.0;
    eprintln!("neck extrapolated: {extrapolated:.6} ({:+.2e})", (extrapolated - exact) / exact);
    assert!(((extrapolated - exact) / exact).abs() < 5e-4);
}
