//! `solve --export-mesh` / `--render` (issue 12): the surface a solve hands
//! out, through the engine layer as `trimer solve` runs it, made whole and
//! written or drawn. A rust-minimizer bridge (run here), the recorded
//! evolver trimer (tests/data/three/trimer_L1, replayed through the whole
//! driver) and the exact bridges: the whole surface closed up along the
//! seams, bounded by one contact line per wetted bead, every vertex outside
//! the beads, its triangle count the modelled part's times the mirror
//! images; the SVG picture parses as XML, draws exactly the triangles that
//! face the viewer, and puts the liquid between the beads. The CLI refuses a
//! bad file name before any work, exit code 2, the field named.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

mod common;
use common::decode_png;

use nalgebra::{Point3, Vector3};
use trimer::engine::{self, Axisym, Evolver, Options, Request, RunnerSource};
use trimer::evolver::runner::ReplayRunner;
use trimer::export::{LiquidSurface, MeshExport, ExportOptions, TriSurface};
use trimer::render::{render_scene, render_svg, RenderOptions, View};
use trimer::scene::Bead;
use trimer::{Control, Gaps3, Morphology, Scene, Solution};

fn with_surface(scene: Scene, options: Options) -> Request {
    Request { scene, options: Options { surface: true, ..options } }
}

/// Boundary edges (directed as their triangle runs them), checking here,
/// independently of the library, that every edge is used once or twice and
/// twice only in opposite directions (one consistently oriented surface).
fn boundary(s: &TriSurface) -> Vec<(usize, usize)> {
    let mut directed: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for t in &s.triangles {
        assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "degenerate triangle {t:?}");
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    directed
        .iter()
        .inspect(|(e, n)| assert_eq!(**n, 1, "edge {e:?} run {n} times the same way"))
        .filter(|((a, b), _)| !directed.contains_key(&(*b, *a)))
        .map(|(e, _)| *e)
        .collect()
}

fn euler_characteristic(s: &TriSurface) -> i64 {
    let edges: BTreeSet<(usize, usize)> = s.triangles.iter().flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3])))).collect();
    s.vertices.len() as i64 - edges.len() as i64 + s.triangles.len() as i64
}

/// The boundary loops, each as the bead whose sphere all its vertices are on.
fn contact_loops(s: &TriSurface, beads: &[Bead], tol: f64) -> Vec<usize> {
    let b = boundary(s);
    let next: BTreeMap<usize, usize> = b.iter().copied().collect();
    assert_eq!(next.len(), b.len(), "a boundary vertex starts two boundary edges");
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for &(start, _) in &b {
        if !seen.insert(start) {
            continue;
        }
        let mut lp = vec![start];
        let mut v = next[&start];
        while v != start {
            assert!(seen.insert(v), "boundary loops cross at {v}");
            lp.push(v);
            v = next[&v];
        }
        let on = |p: Point3<f64>| beads.iter().position(|bd| ((p - bd.center).norm() - bd.radius).abs() < tol);
        let bead = on(s.vertices[lp[0]]).unwrap_or_else(|| panic!("boundary vertex {:?} on no bead", s.vertices[lp[0]]));
        assert!(lp.iter().all(|&v| on(s.vertices[v]) == Some(bead)), "a boundary loop leaves bead {}'s sphere", bead + 1);
        out.push(bead);
    }
    out.sort();
    out
}

/// What every whole surface from a solve must be (see the file doc).
fn check_whole(whole: &TriSurface, beads: &[Bead], triangles: usize, chi: i64, wetted: &[usize], tol: f64) {
    assert_eq!(whole.triangles.len(), triangles, "triangles: the modelled part times the mirror images");
    assert_eq!(euler_characteristic(whole), chi, "Euler characteristic (seams closed, nothing over-merged)");
    assert_eq!(contact_loops(whole, beads, tol), wetted, "one contact line per wetted bead, nothing else open");
    for p in &whole.vertices {
        for (i, b) in beads.iter().enumerate() {
            assert!((p - b.center).norm() > b.radius - tol, "vertex {p:?} inside bead {}", i + 1);
        }
    }
}

fn modelled(sol: &Solution) -> (&trimer::mesh::Mesh, usize) {
    match sol.output.surface.as_ref().expect("surface asked for") {
        LiquidSurface::Modelled { mesh, mirrors } => (mesh, 1 << mirrors.len()),
        other => panic!("expected a mesh model, got {other:?}"),
    }
}

fn trimer_scene() -> Scene {
    Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap()
}

/// The recorded trimer (levels 0-1 and the energy route), replayed through
/// the engine layer exactly as `trimer solve` calls it.
fn replayed_trimer() -> (Scene, Solution) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_L1");
    let engine = Evolver { runner: RunnerSource::Given(Box::new(ReplayRunner::new(dir).unwrap())) };
    let options = Options { max_refinements: Some(1), check_energy: true, ..Options::default() };
    let request = with_surface(trimer_scene(), options);
    let sol = engine::solve(&engine, &request).unwrap();
    (request.scene, sol)
}

#[test]
fn rust_bridge_surface_is_the_whole_annulus_between_the_contact_lines() {
    let scene = Scene::two_beads(0.1, 5.0, Control::Volume(0.05)).unwrap();
    let request = with_surface(scene.clone(), Options { max_refinements: Some(1), tol: 0.5, ..Options::default() });
    let sol = engine::solve(&engine::Rust::default(), &request).unwrap();
    let (mesh, images) = modelled(&sol);
    assert_eq!(images, 8, "the 1/8 model");
    assert_eq!(Some(mesh.facets.len()), sol.facets, "the finest level's mesh");
    let whole = sol.output.surface.as_ref().unwrap().whole().unwrap();
    // An annulus (chi = 0) bounded by the two contact lines.
    check_whole(&whole, &scene.beads, 8 * mesh.facets.len(), 0, &[0, 1], 1e-9);
    // Outward, as the body uses it: 8 times the modelled part's flux volume.
    let body: f64 = (0..mesh.bodies.len()).map(|b| mesh.body_facet_volume(b)).sum();
    assert!((whole.flux_volume() - 8.0 * body).abs() < 1e-12 * body.abs().max(1.0));
    // Not asked for: not handed out.
    let plain = engine::solve(&engine::Rust::default(), &Request { scene, options: Options { max_refinements: Some(1), tol: 0.5, ..Options::default() } }).unwrap();
    assert!(plain.output.surface.is_none());
}

#[test]
fn replayed_trimer_surface_is_one_sheet_bounded_by_three_contact_lines() {
    let (scene, sol) = replayed_trimer();
    assert_eq!(sol.morphology, Morphology::Trimer);
    let (mesh, images) = modelled(&sol);
    assert_eq!(images, 4, "the quarter model, mirrors x = 0 and z = 0");
    assert_eq!(Some(mesh.facets.len()), sol.facets, "the finest level's dump");
    let whole = sol.output.surface.as_ref().unwrap().whole().unwrap();
    // One connected sheet with three holes (a sphere minus three discs): chi = -1.
    check_whole(&whole, &scene.beads, 4 * mesh.facets.len(), -1, &[0, 1, 2], 1e-8);
    // Written as `solve` writes it, and read back: counts in the .obj.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trimer.obj");
    let w = MeshExport::create(&path, ExportOptions::default()).unwrap().finish(&whole, &scene.beads).unwrap();
    assert_eq!((w.vertices, w.triangles), (whole.vertices.len(), whole.triangles.len()));
    let text = std::fs::read_to_string(&path).unwrap();
    let objects: Vec<&str> = text.lines().filter(|l| l.starts_with("o ")).collect();
    assert_eq!(objects, ["o liquid", "o bead1", "o bead2", "o bead3"]);
    let faces = text.lines().filter(|l| l.starts_with("f ")).count();
    assert_eq!(faces, whole.triangles.len() + 3 * 1280);
    // The JSON of the solution is unchanged by the surface (not serialised).
    let back: Solution = serde_json::from_str(&trimer::report::json(&sol)).unwrap();
    assert!(back.output.surface.is_none() && back.output.is_empty());
    assert!(!trimer::report::json(&sol).contains("\"output\""));
}

#[test]
fn exact_three_bridges_are_placed_between_their_pairs() {
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.12, s23: 0.14 }, 5.0, Control::Volume(0.12), Morphology::Bridges).unwrap();
    let sol = engine::solve(&Axisym, &with_surface(scene.clone(), Options::default())).unwrap();
    let LiquidSurface::Exact(bridges) = sol.output.surface.as_ref().unwrap() else { panic!("exact bridges") };
    assert_eq!(bridges.len(), 3);
    let whole = sol.output.surface.as_ref().unwrap().whole().unwrap();
    // Three annuli (chi 0 each), six contact lines, two on each bead.
    let n = whole.triangles.len();
    check_whole(&whole, &scene.beads, n, 0, &[0, 0, 1, 1, 2, 2], 1e-7);
    // Each bridge lies between its two beads: every vertex of the k-th
    // bridge projects onto the segment between its pair's centres.
    let per = n / 3;
    for (k, &(i, j)) in [(0, 1), (0, 2), (1, 2)].iter().enumerate() {
        let (a, b) = (scene.beads[i].center, scene.beads[j].center);
        let u = (b - a).normalize();
        let len = (b - a).norm();
        for t in &whole.triangles[k * per..(k + 1) * per] {
            for &v in t {
                let x = (whole.vertices[v] - a).dot(&u);
                assert!(x > 0.0 && x < len, "bridge {}{} vertex at {x} along its axis of length {len}", i + 1, j + 1);
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Pictures
// ---------------------------------------------------------------------------

/// The triangles of `s` that face the viewer of `view` (counted here, not by
/// the renderer).
fn facing(s: &TriSurface, view: &View) -> usize {
    let w = view.toward_viewer.normalize();
    s.triangles
        .iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| s.vertices[i]);
            (b - a).cross(&(c - a)).dot(&w) > 0.0
        })
        .count()
}

/// A parsed panel: liquid path vertices (px), bead paths, bead outlines (cx, cy, r).
struct Panel {
    liquid: Vec<Vec<(f64, f64)>>,
    beads: usize,
    outlines: Vec<(f64, f64, f64)>,
}

fn path_points(d: &str) -> Vec<(f64, f64)> {
    let nums: Vec<f64> = d.trim_start_matches('M').trim_end_matches('z').split(['L', ' ']).filter(|s| !s.is_empty()).map(|s| s.parse().unwrap()).collect();
    assert_eq!(nums.len(), 6, "a triangle path: {d}");
    nums.chunks(2).map(|c| (c[0], c[1])).collect()
}

/// Parses the SVG with a real XML parser and reads its panels.
fn panels(svg: &str) -> BTreeMap<String, Panel> {
    let doc = roxmltree::Document::parse(svg).expect("well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(root.tag_name().namespace(), Some("http://www.w3.org/2000/svg"));
    let mut out = BTreeMap::new();
    for g in root.children().filter(|n| n.has_tag_name("g") && n.attribute("class") == Some("view")) {
        let mut p = Panel { liquid: Vec::new(), beads: 0, outlines: Vec::new() };
        for n in g.children().filter(|n| n.is_element()) {
            match (n.tag_name().name(), n.attribute("class")) {
                ("path", Some("l")) => p.liquid.push(path_points(n.attribute("d").unwrap())),
                ("path", Some("b")) => p.beads += 1,
                ("circle", Some("bead-outline")) => {
                    let f = |k: &str| n.attribute(k).unwrap().parse::<f64>().unwrap();
                    p.outlines.push((f("cx"), f("cy"), f("r")));
                }
                _ => {}
            }
        }
        out.insert(g.attribute("id").unwrap().to_string(), p);
    }
    out
}

#[test]
fn bridge_picture_draws_the_facing_triangles_with_the_liquid_between_the_beads() {
    let scene = Scene::two_beads(0.3, 20.0, Control::Volume(0.1)).unwrap();
    let sol = engine::solve(&Axisym, &with_surface(scene.clone(), Options::default())).unwrap();
    let surface = sol.output.surface.as_ref().unwrap();
    let opts = RenderOptions { panel_px: 200.0, bead_subdivisions: 2 };
    let pic = render_scene(surface, &scene.beads, &opts).unwrap();
    let whole = surface.whole_sampled(trimer::render::RENDER_MERIDIAN_SAMPLES, trimer::render::RENDER_AZIMUTH_SEGMENTS).unwrap();
    let spheres: Vec<TriSurface> = scene.beads.iter().map(|b| trimer::export::bead_sphere(b, 2).unwrap()).collect();
    let p = panels(&pic.svg);
    for (k, view) in [View::top(), View::side(&scene.beads)].iter().enumerate() {
        let panel = &p[view.name];
        let beads: usize = spheres.iter().map(|s| facing(s, view)).sum();
        assert_eq!((panel.liquid.len(), panel.beads), (facing(&whole, view), beads), "{}: facing triangles", view.name);
        assert_eq!(pic.polygons[k], (panel.liquid.len(), panel.beads));
        // Both beads outlined side by side, the liquid between their centres
        // and within the beads' vertical extent.
        let [(x1, y1, r1), (x2, y2, r2)] = panel.outlines[..] else { panic!("two outlines") };
        assert!(x1 < x2 && (y1 - y2).abs() < 1e-6 && (r1 - r2).abs() < 1e-6);
        assert!(((x2 - x1) / r1 - 2.3).abs() < 0.01, "centre distance 2 + s in radii");
        for pt in panel.liquid.iter().flatten() {
            assert!(pt.0 > x1 && pt.0 < x2, "{}: liquid at x = {} outside ({x1}, {x2})", view.name, pt.0);
            assert!((pt.1 - y1).abs() < r1, "{}: liquid above the beads", view.name);
        }
    }
}

#[test]
fn trimer_picture_puts_the_liquid_in_the_throat() {
    let (scene, sol) = replayed_trimer();
    let whole = sol.output.surface.as_ref().unwrap().whole().unwrap();
    let top = View::top();
    let pic = render_svg(&whole, &scene.beads, &[top], &RenderOptions { panel_px: 300.0, bead_subdivisions: 1 }).unwrap();
    let p = panels(&pic.svg);
    let panel = &p["top"];
    assert_eq!(panel.liquid.len(), facing(&whole, &top));
    assert_eq!(panel.outlines.len(), 3);
    // The liquid's drawn centroid lies inside the triangle of the bead centres
    // (the throat), and every liquid point inside the hull of the discs.
    let c: Vec<Vector3<f64>> = panel.outlines.iter().map(|&(x, y, _)| Vector3::new(x, y, 0.0)).collect();
    let pts: Vec<(f64, f64)> = panel.liquid.iter().flatten().copied().collect();
    let m = pts.iter().fold((0.0, 0.0), |s, p| (s.0 + p.0, s.1 + p.1));
    let m = Vector3::new(m.0 / pts.len() as f64, m.1 / pts.len() as f64, 0.0);
    let side = |a: &Vector3<f64>, b: &Vector3<f64>, p: &Vector3<f64>| (b - a).cross(&(p - a)).z;
    let s0 = side(&c[0], &c[1], &m);
    assert!(s0 * side(&c[1], &c[2], &m) > 0.0 && s0 * side(&c[2], &c[0], &m) > 0.0, "liquid centroid {m:?} outside the centres' triangle {c:?}");
    let r = panel.outlines[0].2;
    let (xmin, xmax) = c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v.x - r), b.max(v.x + r)));
    let (ymin, ymax) = c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v.y - r), b.max(v.y + r)));
    assert!(pts.iter().all(|p| p.0 > xmin && p.0 < xmax && p.1 > ymin && p.1 < ymax), "liquid outside the beads' extent");
}

// ---------------------------------------------------------------------------
// Command line
// ---------------------------------------------------------------------------

fn trimer_cli(args: &[&str], cwd: &Path) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_trimer"))
        .args(args)
        .current_dir(cwd)
        // A bogus evolver: a refusal must come before any process would run.
        .env("TRIMER_EVOLVER", "/nonexistent/evolver")
        .output()
        .expect("run trimer");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_export_and_render_names_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let trimer = ["solve", "--gaps", "0.1,0,0", "--volume", "0.2"];
    for (flag, file, field) in [("--export-mesh", "out.xyz", "export-mesh"), ("--render", "out.gif", "render")] {
        let args: Vec<&str> = trimer.iter().copied().chain([flag, file, "--json"]).collect();
        let (code, stdout, stderr) = trimer_cli(&args, dir.path());
        // 2: bad input (a started solve would fail on the bogus evolver: 6).
        assert_eq!(code, 2, "{args:?}: {stderr}");
        let v: serde_json::Value = serde_json::from_str(stdout.trim()).expect("a JSON error object");
        assert_eq!(v["error"]["kind"], "invalid_input");
        assert_eq!(v["error"]["field"], field);
        assert!(stderr.contains(field), "{stderr}");
    }
    // A missing directory is refused before the work too (an environment error).
    let (code, _, stderr) = trimer_cli(&["solve", "--gaps", "0.1,0,0", "--volume", "0.2", "--export-mesh", "no/such/dir/a.vtk"], dir.path());
    assert_eq!(code, 6, "{stderr}");
    assert!(!stderr.contains("evolver"), "no evolver was looked up: {stderr}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing written, no temporary file left");
}

#[test]
fn solve_writes_the_mesh_and_the_picture_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["solve", "--gaps", "0.1", "--volume", "0.05", "--engine", "axisym", "--export-mesh", "b.vtk", "--render", "b.svg", "--json"];
    let (code, stdout, stderr) = trimer_cli(&args, dir.path());
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let m = &v["output"]["mesh_export"];
    assert_eq!(m["path"], "b.vtk");
    assert_eq!(m["beads_path"], "b.beads.vtk");
    let (nv, nt) = (m["vertices"].as_u64().unwrap() as usize, m["triangles"].as_u64().unwrap() as usize);
    let vtk = std::fs::read_to_string(dir.path().join("b.vtk")).unwrap();
    assert!(vtk.contains(&format!("POINTS {nv} double")) && vtk.contains(&format!("POLYGONS {nt} {}", 4 * nt)));
    let r = &v["output"]["render"];
    assert_eq!(r["path"], "b.svg");
    let svg = std::fs::read_to_string(dir.path().join("b.svg")).unwrap();
    let p = panels(&svg);
    let drawn: usize = p.values().map(|p| p.liquid.len() + p.beads).sum();
    assert_eq!(r["polygons"].as_u64().unwrap() as usize, drawn);
    // The text output names the files too.
    let (code, text, _) = trimer_cli(&args[..args.len() - 1], dir.path());
    assert_eq!(code, 0);
    assert!(text.contains("mesh      b.vtk") && text.contains("picture   b.svg"), "{text}");
}

/// Writes docs/trimer.png and docs/dimer.png, the README's pictures, from the
/// recorded level-1 dumps (tests/data/three), in the three views `--render`
/// draws (from above, from the side, cut along the symmetry plane: the
/// paper's Figs. 1a and 3b). PNG because an SVG of a level-1 surface is
/// megabytes: `cargo test --release --test export_solve -- --ignored docs_pictures`.
#[test]
#[ignore]
fn docs_pictures() {
    use trimer::evolver::trimer::datafile::ThreeModel;
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three");
    let dimer = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.13), Morphology::Dimer).unwrap();
    for (name, scene, dump) in [
        ("trimer", trimer_scene(), data.join("trimer_tol/three_L1/three_L1.dmp")),
        ("dimer", dimer, data.join("dimer_solve_V0.13/dimer_solve/dimer_N1.dmp")),
    ] {
        let model = ThreeModel::for_scene(&scene, false).unwrap();
        let mirrors = model.mirrors.iter().map(|m| trimer::forces::Mirror::new(m.normal, 0.0)).collect();
        let text = trimer::evolver::runner::read_recorded(&dump).unwrap();
        let surface = LiquidSurface::from_dump(&text, mirrors).unwrap();
        let pic = render_scene(&surface, &scene.beads, &RenderOptions { panel_px: 320.0, bead_subdivisions: 3 }).unwrap();
        let out = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("docs/{name}.png"));
        trimer::render::PictureFile::create(&out).unwrap().finish(&pic).unwrap();
        let bytes = std::fs::metadata(&out).unwrap().len();
        eprintln!("{}: {bytes} bytes, polygons {:?}", out.display(), pic.polygons);
        assert!(bytes < 200_000, "{name}: {bytes} bytes; the README's pictures stay small");
    }
}

/// Liquid pixels are blue (LIQUID shaded), bead pixels grey.
fn is_liquid(p: [u8; 3]) -> bool {
    p[2] > p[0] + 40
}
fn is_bead(p: [u8; 3]) -> bool {
    p != [255, 255, 255] && p[0].abs_diff(p[2]) < 30 && p[0] > 60
}

#[test]
fn a_png_render_of_a_bridge_shows_the_beads_and_the_liquid_where_the_svg_puts_them() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["solve", "--gaps", "0.3", "--volume", "0.1", "--theta", "20", "--engine", "axisym", "--render", "b.png", "--json"];
    let (code, stdout, stderr) = trimer_cli(&args, dir.path());
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["output"]["render"]["path"], "b.png");
    let (w, h, px) = decode_png(&std::fs::read(dir.path().join("b.png")).unwrap());
    assert_eq!((w, h), (1440, 480), "three 480 px panels");
    let mut colours = px.clone();
    colours.sort();
    colours.dedup();
    assert!(colours.len() > 30, "{} distinct colours (shading)", colours.len());
    // The same picture as SVG: the outlines give where beads and liquid are.
    let (code, _, stderr) = trimer_cli(&["solve", "--gaps", "0.3", "--volume", "0.1", "--theta", "20", "--engine", "axisym", "--render", "b.svg"], dir.path());
    assert_eq!(code, 0, "{stderr}");
    let p = panels(&std::fs::read_to_string(dir.path().join("b.svg")).unwrap());
    let at = |x: f64, y: f64| px[y.round() as usize * w as usize + x.round() as usize];
    for name in ["top", "side"] {
        let [(x1, y1, r1), (x2, _, _)] = p[name].outlines[..] else { panic!("two outlines") };
        assert!(is_bead(at(x1, y1)) && is_bead(at(x2, y1)), "{name}: bead centres {:?} {:?}", at(x1, y1), at(x2, y1));
        assert!(is_liquid(at((x1 + x2) / 2.0, y1)), "{name}: the neck {:?}", at((x1 + x2) / 2.0, y1));
        assert_eq!(at(x1, y1 - 1.3 * r1), [255, 255, 255], "{name}: background above the bead");
    }
}

#[test]
fn a_png_render_of_a_trimer_has_liquid_in_the_throat() {
    let (scene, sol) = replayed_trimer();
    let whole = sol.output.surface.as_ref().unwrap().whole().unwrap();
    let pic = render_svg(&whole, &scene.beads, &[View::top()], &RenderOptions { panel_px: 300.0, bead_subdivisions: 1 }).unwrap();
    let (w, h, px) = decode_png(&pic.png().unwrap());
    assert_eq!((w, h), (300, 300));
    let p = panels(&pic.svg);
    let c = &p["top"].outlines;
    let (cx, cy) = (c.iter().map(|o| o.0).sum::<f64>() / 3.0, c.iter().map(|o| o.1).sum::<f64>() / 3.0);
    let at = |x: f64, y: f64| px[y.round() as usize * w as usize + x.round() as usize];
    assert!(is_liquid(at(cx, cy)), "the throat {:?}", at(cx, cy));
    assert!(c.iter().all(|o| is_bead(at(o.0, o.1))), "bead centres");
    let liquid = px.iter().filter(|p| is_liquid(**p)).count();
    assert!(liquid > 100, "{liquid} liquid pixels");
}

/// The cut along the symmetry plane (`View::cut`, the paper's Fig. 3b): for
/// the exact bridge, the plane through both centres shows the two bead discs
/// of radius 1 at the centre distance 2 + s and the meridian profile, whose
/// points all lie outside both discs and whose narrowest point is the exact
/// neck radius; for the trimer (s12 = 0.1), the plane x = 0 cuts bead 3 only,
/// and the liquid's interface lies outside it, above and below the bead
/// plane (the two menisci in the throat).
#[test]
fn the_cut_shows_the_profile_outside_the_beads() {
    let scene = Scene::two_beads(0.3, 20.0, Control::Volume(0.1)).unwrap();
    let sol = engine::solve(&Axisym, &with_surface(scene.clone(), Options::default())).unwrap();
    let exact = trimer::axisym::solve_bridge(0.3, 20f64.to_radians(), Control::Volume(0.1), trimer::axisym::Branch::Stable).unwrap();
    let pic = render_scene(sol.output.surface.as_ref().unwrap(), &scene.beads, &RenderOptions { panel_px: 400.0, bead_subdivisions: 1 }).unwrap();
    let cut = cut_panel(&pic.svg);
    let [(x1, y1, r1), (x2, y2, r2)] = cut.discs[..] else { panic!("two discs: {:?}", cut.discs) };
    assert!((y1 - y2).abs() < 1e-6 && (r1 - r2).abs() < 1e-6);
    assert!(((x2 - x1) / r1 - 2.3).abs() < 1e-3, "centre distance 2 + s in radii");
    let (mx, my) = ((x1 + x2) / 2.0, y1);
    let to_r = |p: &(f64, f64)| ((p.0 - mx) / r1, (my - p.1) / r1);
    let pts: Vec<(f64, f64)> = cut.segments.iter().flatten().map(to_r).collect();
    assert!(pts.len() > 40, "{}", pts.len());
    for (x, y) in &pts {
        for c in [-1.15, 1.15] {
            let d = ((x - c).powi(2) + y * y).sqrt();
            assert!(d > 1.0 - 2e-3, "profile point ({x}, {y}) inside a bead ({d}); 0.1 px rounding");
        }
    }
    // both halves of the profile, and its narrowest point at the exact neck
    let neck = pts.iter().filter(|p| p.1 > 0.0).map(|p| p.1).fold(f64::INFINITY, f64::min);
    assert!(pts.iter().any(|p| p.1 < 0.0));
    assert!((neck - exact.neck_radius).abs() < 2e-3, "neck {neck} against {}", exact.neck_radius);

    let (scene, sol) = replayed_trimer();
    let pic = render_scene(sol.output.surface.as_ref().unwrap(), &scene.beads, &RenderOptions { panel_px: 400.0, bead_subdivisions: 1 }).unwrap();
    let cut = cut_panel(&pic.svg);
    let [(x3, y3, r3)] = cut.discs[..] else { panic!("bead 3 only: {:?}", cut.discs) };
    let pts: Vec<(f64, f64)> = cut.segments.iter().flatten().map(|p| ((p.0 - x3) / r3, (y3 - p.1) / r3)).collect();
    assert!(pts.len() > 20, "{}", pts.len());
    assert!(pts.iter().all(|(x, y)| (x * x + y * y).sqrt() > 1.0 - 2e-3), "interface inside bead 3");
    assert!(pts.iter().any(|p| p.1 > 0.05) && pts.iter().any(|p| p.1 < -0.05), "menisci above and below the bead plane");
    // the PNG draws the same panels
    let (w, h, _) = decode_png(&pic.png().unwrap());
    assert_eq!((w, h), (1200, 400));
}

struct Cut {
    discs: Vec<(f64, f64, f64)>,
    segments: Vec<[(f64, f64); 2]>,
}

/// The `cut` panel of a picture: its bead discs and interface segments.
fn cut_panel(svg: &str) -> Cut {
    let doc = roxmltree::Document::parse(svg).unwrap();
    let g = doc.descendants().find(|n| n.attribute("id") == Some("cut")).expect("a cut panel");
    let f = |n: &roxmltree::Node, k: &str| n.attribute(k).unwrap().parse::<f64>().unwrap();
    let discs = g.descendants().filter(|n| n.attribute("class") == Some("bead-cut")).map(|n| (f(&n, "cx"), f(&n, "cy"), f(&n, "r"))).collect();
    let mut segments = Vec::new();
    for n in g.descendants().filter(|n| n.attribute("class") == Some("cut")) {
        for seg in n.attribute("d").unwrap().split('M').filter(|s| !s.is_empty()) {
            let (a, b) = seg.split_once('L').unwrap();
            let p = |s: &str| {
                let v: Vec<f64> = s.split_whitespace().map(|x| x.parse().unwrap()).collect();
                (v[0], v[1])
            };
            segments.push([p(a), p(b)]);
        }
    }
    Cut { discs, segments }
}
