//! Tests of the result-line and dump parsers on real evolver output recorded
//! under `tests/data/` (regenerate with
//! `cargo test --release --test dump -- --ignored record_fixtures`), and on
//! truncated and garbage input.
//!
//! Fixtures (each a recorded job directory that `ReplayRunner` can serve):
//! - `cube`: a closed body with no constraints (volume by the divergence
//!   theorem must equal evolver's);
//! - `drop`: a liquid drop on a unit sphere, volume control, contact line on
//!   a level-set constraint with wetted-area energy and cap content integrals;
//! - `drop_pressure`: the same at fixed pressure, with extra attributes
//!   (fixed vertex, colour, density, user attributes) to skip;
//! - `drop_quadratic`: the QUADRATIC model (edge midpoints in the dump).

use std::path::{Path, PathBuf};
use std::time::Duration;

use trimer::TrimerError;
use trimer::evolver::dump::{parse_dump, parse_results};
use trimer::mesh::Mesh;
use trimer::evolver::runner::{EvolverJob, EvolverRunner, Precision, ProcessRunner, ReplayRunner};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

const CUBE_FE: &str = include_str!("data/cube/cube.fe");

/// A drop on the outside of the unit sphere centred at the origin; wetted-cap
/// pole p = +z. Cap area A = loop integral of (p x u).dr / (1 + p.u) along the
/// contact line (counter-clockwise seen from outside the sphere); energy
/// -cos(th0) A; content -(1/3) A closes the body with the cap.
const DROP_FE: &str = "// liquid drop on a unit sphere (centre 0), contact line on constraint 1
SYMMETRIC_CONTENT
parameter th0 = 60
#define CT (cos(th0*pi/180))

constraint 1
formula: x^2 + y^2 + z^2 = 1
energy:
e1: CT*y/(1+z)
e2: -CT*x/(1+z)
e3: 0
content:
c1: y/(1+z)/3
c2: -x/(1+z)/3
c3: 0

vertices
1  0.5  0.0  0.8660254037844386 constraint 1
2  0.0  0.5  0.8660254037844386 constraint 1
3 -0.5  0.0  0.8660254037844386 constraint 1
4  0.0 -0.5  0.8660254037844386 constraint 1
5  0.4  0.0  1.25
6  0.0  0.4  1.25
7 -0.4  0.0  1.25
8  0.0 -0.4  1.25

edges
1 1 2 constraint 1
2 2 3 constraint 1
3 3 4 constraint 1
4 4 1 constraint 1
5 5 6
6 6 7
7 7 8
8 8 5
9 1 5
10 2 6
11 3 7
12 4 8

faces
1 1 10 -5 -9
2 2 11 -6 -10
3 3 12 -7 -11
4 4 9 -8 -12
5 5 6 7 8

bodies
1 1 2 3 4 5 volume 0.12
";

const RESULTS: &str = "printf \"TRIMER energy %.17g\\n\", total_energy
printf \"TRIMER volume %.17g\\n\", body[1].volume
printf \"TRIMER pressure %.17g\\n\", body[1].pressure
printf \"TRIMER area %.17g\\n\", total_area
printf \"TRIMER facets %d\\n\", facet_count
";

fn fixture_jobs() -> Vec<EvolverJob> {
    let job = |name: &str, fe: &str, evolve: &str| EvolverJob {
        name: name.into(),
        datafile: fe.into(),
        script: format!("quiet on\n{evolve}\n{RESULTS}dump \"{name}.dmp\"\nquit 0\n"),
        outputs: vec![format!("{name}.dmp")],
        timeout: Duration::from_secs(60),
    };
    vec![
        job("cube", CUBE_FE, "g 5; r; g 10"),
        job("drop", DROP_FE, "r; g 20; r; g 30; u; V; g 30; hessian; hessian"),
        job(
            "drop_pressure",
            &DROP_FE.replace("volume 0.12", "pressure 4.0"),
            "define vertex attribute vmark real\ndefine facet attribute fmark integer[2]\nr; g 20\nset vertex[5] fixed\nset vertex[6] vmark 2.5\nset facet[3] color red\nset facet[4] fmark[1] 7\nset edge[6] density 2",
        ),
        job("drop_quadratic", DROP_FE, "r; g 10; quadratic; g 5"),
    ]
}

/// Regenerates the fixtures under tests/data with the real evolver.
#[test]
#[ignore]
fn record_fixtures() {
    let keep = tempfile::tempdir().unwrap();
    let r = ProcessRunner::locate(None, Precision::Double, Some(keep.path().to_path_buf())).unwrap();
    for job in fixture_jobs() {
        r.run(&job).unwrap();
        let dst = data(&job.name);
        std::fs::create_dir_all(&dst).unwrap();
        for f in std::fs::read_dir(keep.path().join(&job.name)).unwrap() {
            let f = f.unwrap();
            std::fs::copy(f.path(), dst.join(f.file_name())).unwrap();
        }
    }
}

/// Replays a recorded fixture: (mesh, results).
fn fixture(name: &str) -> (Mesh, trimer::evolver::dump::Results) {
    let job = fixture_jobs().into_iter().find(|j| j.name == name).unwrap();
    let run = ReplayRunner::new(data(name)).unwrap().run(&job).unwrap();
    let mesh = parse_dump(run.file(&format!("{name}.dmp")).unwrap()).unwrap();
    (mesh, parse_results(&run.log).unwrap())
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn cube_volume_by_divergence_matches_evolver() {
    let (m, r) = fixture("cube");
    assert_eq!(m.bodies.len(), 1);
    assert_eq!(m.facets.len() as f64, r.get("facets").unwrap());
    let b = &m.bodies[0];
    assert_eq!(b.target_volume, Some(1.0));
    let v = m.body_facet_volume(0);
    assert!((v - r.get("volume").unwrap()).abs() < 1e-12, "divergence {v} vs evolver {}", r.get("volume").unwrap());
    assert!((v - b.volume.unwrap()).abs() < 1e-12);
    assert!(m.body_vector_area(0).norm() < 1e-12, "closed body");
    assert!(rel(m.area(), r.get("area").unwrap()) < 1e-12, "area {} vs {}", m.area(), r.get("area").unwrap());
    assert!(rel(b.pressure.unwrap(), r.get("pressure").unwrap()) < 1e-12);
    // Every facet is a consistently oriented triangle: each interior edge is
    // used once in each direction.
    for uses in m.edge_facets() {
        assert_eq!(uses.len(), 2);
        assert_ne!(uses[0].1, uses[1].1);
    }
}

/// Loop integral of (p x u).dr / (1 + p.u) along a straight chord (p = +z,
/// unit sphere at the origin), by 8-point Gauss-Legendre on sub-intervals.
fn cap_line_integral(a: nalgebra::Point3<f64>, b: nalgebra::Point3<f64>) -> f64 {
    let (x, w) = (
        [0.1834346424956498, 0.525532409916329, 0.7966664774136267, 0.9602898564975363],
        [0.362683783378362, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763],
    );
    let d = b - a;
    let f = |s: f64| {
        let r = a + d * s;
        (-r.y * d.x + r.x * d.y) / (1.0 + r.z)
    };
    let mut sum = 0.0;
    for k in 0..4 {
        sum += 0.5 * w[k] * (f(0.5 + 0.5 * x[k]) + f(0.5 - 0.5 * x[k]));
    }
    sum
}

#[test]
fn drop_on_sphere_parses_with_constraints_and_closes_the_volume() {
    let (m, r) = fixture("drop");
    assert_eq!(m.facets.len() as f64, r.get("facets").unwrap());
    let on = m.vertices_on_constraint(1);
    assert!(on.len() >= 16, "contact-line vertices: {}", on.len());
    for &v in &on {
        assert!((m.vertices[v].pos.coords.norm() - 1.0).abs() < 1e-10, "on the unit sphere");
    }
    let free = m.vertices.iter().filter(|v| v.constraints.is_empty()).count();
    assert_eq!(free + on.len(), m.vertices.len());
    // The contact edges are exactly the boundary of the free surface.
    let mut contact = m.edges_on_constraint(1);
    let mut boundary = m.boundary_edges();
    contact.sort();
    boundary.sort();
    assert_eq!(contact, boundary);
    let b = &m.bodies[0];
    assert_eq!(b.target_volume, Some(0.12));
    assert!(rel(b.volume.unwrap(), 0.12) < 1e-12);
    assert!(rel(b.pressure.unwrap(), r.get("pressure").unwrap()) < 1e-12);
    // Orientation check: the facet flux plus the cap content -(1/3) A, with A
    // the line integral along the contact edges in the direction the facets
    // run them, gives evolver's volume.
    let mut cap = 0.0;
    for (e, uses) in m.edge_facets().iter().enumerate() {
        if m.edges[e].constraints.contains(&1) {
            assert_eq!(uses.len(), 1);
            let [a, c] = m.edges[e].v.map(|i| m.vertices[i].pos);
            let s = cap_line_integral(a, c);
            cap += if uses[0].1 { -s } else { s };
        }
    }
    let v = m.body_facet_volume(0) - cap / 3.0;
    assert!((v - r.get("volume").unwrap()).abs() < 1e-12, "{v}");
    // The energy: area - cos(60 deg) A.
    let e = m.area() - 0.5 * cap;
    assert!((e - r.get("energy").unwrap()).abs() < 1e-11, "{e} vs {}", r.get("energy").unwrap());
}

#[test]
fn pressure_dump_with_extra_attributes() {
    let (m, r) = fixture("drop_pressure");
    let b = &m.bodies[0];
    assert_eq!(b.pressure, Some(4.0));
    assert_eq!(b.target_volume, None);
    assert!(m.vertices[m.vertex_by_id(5).unwrap()].fixed);
    assert_eq!(m.vertices.iter().filter(|v| v.fixed).count(), 1);
    assert_eq!(m.facets.len() as f64, r.get("facets").unwrap());
    assert!(rel(m.area(), r.get("area").unwrap()) < 1e-12);
    // The first facet row: every contact vertex is on constraint 1 only.
    for v in m.vertices_on_constraint(1) {
        assert_eq!(m.vertices[v].constraints, vec![1]);
    }
}

#[test]
fn quadratic_dump_keeps_midpoints_as_vertices() {
    let (m, _) = fixture("drop_quadratic");
    // Each edge has a midpoint vertex that no edge ends at.
    let mut used = vec![false; m.vertices.len()];
    for e in &m.edges {
        used[e.v[0]] = true;
        used[e.v[1]] = true;
    }
    let mids = used.iter().filter(|u| !**u).count();
    assert_eq!(mids, m.edges.len());
}

fn expect_parse_error(text: &str, needle: &str) {
    match parse_dump(text) {
        Err(TrimerError::Parse { what, log_tail }) => {
            let all = format!("{what}\n{log_tail}");
            assert!(all.contains(needle), "error `{all}` lacks `{needle}`");
        }
        other => panic!("expected a parse error containing `{needle}`, got {other:?}"),
    }
}

#[test]
fn truncated_dumps_are_errors() {
    let text = trimer::evolver::runner::read_recorded(&data("drop/drop.dmp")).unwrap();
    let whole = parse_dump(&text).unwrap();
    // Cut anywhere before the final `read`: never a mesh, never a panic.
    let read_at = text.find("\nread").unwrap();
    let mut cuts: Vec<usize> = (0..read_at).step_by(997).collect();
    cuts.extend([text.find("\nedges ").unwrap(), text.find("\nfaces ").unwrap(), text.find("\nbodies ").unwrap(), read_at]);
    for cut in cuts {
        let cut = (0..=cut).rev().find(|&c| text.is_char_boundary(c)).unwrap();
        assert!(parse_dump(&text[..cut]).is_err(), "cut at {cut} parsed");
    }
    expect_parse_error(&text[..text.find("\nbodies ").unwrap()], "truncated");
    // After `read` come only commands: cutting there loses nothing.
    let m = parse_dump(&text[..read_at + 5]).unwrap();
    assert_eq!(m, whole);
}

#[test]
fn garbage_is_an_error() {
    expect_parse_error("", "not an evolver dump");
    expect_parse_error("hello world\n1 2 3\n", "not an evolver dump");
    expect_parse_error("\u{0}\u{1}binary\u{ff}", "not an evolver dump");
    let v = "vertices\n1 0 0 0\n2 1 0 0\n3 0 1 0\nedges\n1 1 2\n2 2 3\n3 3 1\n";
    expect_parse_error(&format!("{v}faces\n1 1 2 3\nread\n").replace("3 0 1 0", "3 0 x 0"), "`x` is not a number");
    expect_parse_error(&format!("{v}faces\n1 1 2 3\nread\n").replace("3 0 1 0", "3 0 nan 0"), "not finite");
    expect_parse_error(&format!("{v}faces\n1 1 2 3\nread\n").replace("3 0 1 0", "3 0 1"), "missing coordinate");
    expect_parse_error(&format!("{v}faces\n1 1 2 4\nread\n"), "edge 4 is not defined");
    expect_parse_error(&format!("{v}faces\n1 1 -2 3\nread\n"), "closed loop");
    expect_parse_error(&format!("{v}faces\n1 1 2\nread\n"), "has 2 edges");
    expect_parse_error(&format!("{v}faces\n1 1 2 3\nbodies\n1 1 2\nread\n"), "facet 2 is not defined");
    expect_parse_error(&format!("{v}faces\n1 1 2 3\nbodies\n1 1 volume\nread\n"), "without a value");
    expect_parse_error(&format!("{v}edges\n4 1 3\nfaces\n1 1 2 3\nread\n"), "out of order");
    expect_parse_error(&format!("{v}\n3 2 1\nfaces\n1 1 2 3\nread\n"), "defined twice");
    expect_parse_error(&format!("{v}4 1 9\nfaces\n1 1 2 3\nread\n"), "vertex 9 is not defined");
    expect_parse_error(&format!("LAGRANGE\n{v}faces\n1 1 2 3\nread\n"), "LAGRANGE");
    expect_parse_error(&format!("{v}faces\n1 1 2 3 /* unclosed\nread\n"), "unterminated");
    // The minimal valid input parses, with a reversed body facet.
    let m = parse_dump(&format!("{v}faces\n1 1 2 3\nbodies\n1 -1 volume 2 /*actual: 1.5*/ lagrange_multiplier -3\nread\n")).unwrap();
    assert_eq!(m.bodies[0].facets, vec![(0, true)]);
    assert_eq!((m.bodies[0].target_volume, m.bodies[0].volume, m.bodies[0].pressure), (Some(2.0), Some(1.5), Some(-3.0)));
    assert_eq!(m.facet_vertices(0), [0, 1, 2]);
}

#[test]
fn random_corruption_never_panics() {
    let text = trimer::evolver::runner::read_recorded(&data("drop_pressure/drop_pressure.dmp")).unwrap();
    let bytes = text.as_bytes();
    let mut state = 0x2545F4914F6CDD1Du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for _ in 0..300 {
        let mut b = bytes.to_vec();
        for _ in 0..1 + next() % 8 {
            let i = (next() % b.len() as u64) as usize;
            let alphabet = b" -/*\\\n0123456789.e{}abc";
            b[i] = alphabet[(next() % alphabet.len() as u64) as usize];
        }
        let s = String::from_utf8_lossy(&b);
        let _ = parse_dump(&s); // ok or error, but no panic
    }
}

#[test]
fn garbage_log_gives_missing_key_errors() {
    let r = parse_results("Segmentation fault\n\u{1b}[0m random noise 1.0 2.0\nTRIMERenergy 3\n").unwrap();
    let e = r.get("energy").unwrap_err();
    assert!(matches!(e, TrimerError::Parse { .. }));
    assert!(e.to_string().contains("Segmentation fault"), "quotes the log tail: {e}");
    assert!(parse_results("TRIMER energy one\n").is_err());
    assert!(parse_results("TRIMER volume 1 2 x\n").unwrap_err().to_string().contains("`x`"));
}
