//! The built-in minimizer against recorded evolver runs of the two-bead bridge
//! (tests/data/bridge/*: 1/8 model, theta0 = 5 deg, levels 0-3): the Rust
//! discrete energy is evolver's, its gradient is exact, evolver's converged
//! dumps are stationary for it, and from a perturbed dump it finds evolver's
//! minimum again, with the same pressure and force.

mod common;

use std::path::{Path, PathBuf};

use trimer::axisym::{solve_bridge, Branch};
use trimer::evolver::bridge::datafile::BridgeModel;
use trimer::evolver::dump::{parse_dump, parse_results};
use trimer::evolver::runner::read_recorded;
use trimer::forces::{decompose, virtual_work_forces, Mirror};
use trimer::mesh::Mesh;
use trimer::minimizer::{evaluate, minimize, stationarity, Model, Settings, Termination};
use trimer::{Control, Scene};

fn dir(case: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bridge").join(case).join("bridge")
}

/// The recorded cases: directory, scene.
fn cases() -> Vec<(&'static str, Scene)> {
    let v = |gap: f64, v: f64| Scene::two_beads(gap, 5.0, Control::Volume(v)).unwrap();
    vec![
        ("s0.1_v0.05", v(0.1, 0.05)),
        ("s0.1_v0.003", v(0.1, 0.003)),
        ("s0_v0.05", v(0.0, 0.05)),
        ("s0.1_p_v0.05", Scene::two_beads(0.1, 5.0, Control::Pressure(-4.336_720_391_054_772)).unwrap()),
    ]
}

fn dump(case: &str, level: u32) -> Mesh {
    parse_dump(&read_recorded(&dir(case).join(format!("bridge_L{level}.dmp"))).unwrap()).unwrap()
}

fn model(scene: &Scene) -> Model {
    Model::bridge(scene, BridgeModel::Eighth).unwrap()
}

const IMAGES: f64 = 8.0;
const MIRRORS: [fn() -> Mirror; 3] = [Mirror::x0, Mirror::y0, Mirror::z0];

/// F12 by virtual work (exact derivative of the discrete energy) at pressure p.
fn f12(mesh: &Mesh, scene: &Scene, p: f64) -> f64 {
    let mirrors: Vec<Mirror> = MIRRORS.iter().map(|m| m()).collect();
    let f = virtual_work_forces(mesh, &[(2, 1)], &scene.beads, p, &mirrors).unwrap();
    decompose(&scene.beads, &f).unwrap().f12
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// (1) Energy, volume and area of every recorded dump equal the values evolver
/// printed for it (TRIMER energy_L, volume_L, area_L, whole surface; under
/// pressure control evolver's energy is E - P V) to round-off of the dump's
/// 15-digit coordinates.
#[test]
fn energy_volume_and_area_of_evolver_dumps_match_evolver() {
    let mut checked = 0;
    for (case, scene) in cases() {
        let res = parse_results(&read_recorded(&dir(case).join("bridge.log")).unwrap()).unwrap();
        let m = model(&scene);
        for level in 0..=3 {
            let e = evaluate(&dump(case, level), &m).unwrap();
            let (energy, volume, area) =
                (res.get(&format!("energy_{level}")).unwrap(), res.get(&format!("volume_{level}")).unwrap(), res.get(&format!("area_{level}")).unwrap());
            let ours = match scene.control {
                Control::Volume(_) => IMAGES * e.energy,
                Control::Pressure(p) => IMAGES * (e.energy - p * e.volume),
            };
            eprintln!(
                "{case} L{level}: energy {ours:.15} vs {energy:.15} ({:.1e}), volume {:.1e}, area {:.1e}",
                rel(ours, energy),
                rel(IMAGES * e.volume, volume),
                rel(IMAGES * e.area, area)
            );
            assert!(rel(ours, energy) < 1e-12, "{case} L{level}: energy {ours} vs evolver {energy}");
            assert!(rel(IMAGES * e.volume, volume) < 1e-12, "{case} L{level}: volume {} vs evolver {volume}", IMAGES * e.volume);
            assert!(rel(IMAGES * e.area, area) < 1e-12, "{case} L{level}: area {} vs evolver {area}", IMAGES * e.area);
            checked += 1;
        }
    }
    assert_eq!(checked, 16);
}

/// (2) The analytic gradients of E and V equal central finite differences,
/// on every vertex of a level-1 dump (contact-line vertices included, moved
/// off their constraints: the formulas hold everywhere).
#[test]
fn gradients_match_finite_differences() {
    for (case, scene) in cases().into_iter().take(3) {
        let m = model(&scene);
        let mesh = dump(case, 1);
        let e = evaluate(&mesh, &m).unwrap();
        let h = 1e-6;
        let (mut worst_e, mut worst_v) = (0.0f64, 0.0f64);
        let scale_e = e.grad_energy.iter().map(|g| g.norm()).fold(0.0, f64::max);
        let scale_v = e.grad_volume.iter().map(|g| g.norm()).fold(0.0, f64::max);
        for i in 0..mesh.vertices.len() {
            for k in 0..3 {
                let at = |s: f64| {
                    let mut p = mesh.clone();
                    p.vertices[i].pos[k] += s;
                    evaluate(&p, &m).unwrap()
                };
                let (a, b) = (at(h), at(-h));
                worst_e = worst_e.max(((a.energy - b.energy) / (2.0 * h) - e.grad_energy[i][k]).abs() / scale_e);
                worst_v = worst_v.max(((a.volume - b.volume) / (2.0 * h) - e.grad_volume[i][k]).abs() / scale_v);
            }
        }
        eprintln!("{case}: worst gradient error (relative to the largest component) E {worst_e:.1e}, V {worst_v:.1e}");
        assert!(worst_e < 1e-7 && worst_v < 1e-7, "{case}: E {worst_e:e}, V {worst_v:e}");
    }
}

fn relaxed_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/minimizer/s0.1_v0.05")
}

fn relaxed(level: u32) -> (Mesh, trimer::evolver::dump::Results) {
    let d = relaxed_dir();
    let mesh = parse_dump(&read_recorded(&d.join(format!("relaxed_L{level}.dmp"))).unwrap()).unwrap();
    let res = parse_results(&std::fs::read_to_string(d.join(format!("relax_L{level}.log"))).unwrap()).unwrap();
    (mesh, res)
}

fn scene_v005() -> Scene {
    Scene::two_beads(0.1, 5.0, Control::Volume(0.05)).unwrap()
}

/// (3) Evolver's fully relaxed dumps (tests/data/minimizer: tangential motions
/// included) are stationary for the Rust energy: E, V, area as evolver printed
/// them, a small projected residual with evolver's pressure as the Lagrange
/// multiplier, and minimizing from there changes E by < 1e-8 relative.
#[test]
fn evolver_full_minimum_is_stationary_for_the_rust_energy() {
    let scene = scene_v005();
    let m = model(&scene);
    for level in [1, 2] {
        let (mesh, res) = relaxed(level);
        let e = evaluate(&mesh, &m).unwrap();
        assert!(rel(IMAGES * e.energy, res.get("energy").unwrap()) < 1e-12);
        assert!(rel(IMAGES * e.volume, res.get("volume").unwrap()) < 1e-12);
        assert!(rel(IMAGES * e.area, res.get("area").unwrap()) < 1e-12);
        let p_evolver = res.get("pressure").unwrap();
        let (residual, p) = stationarity(&mesh, &m).unwrap();
        let out = minimize(&mesh, &m, &Settings::default()).unwrap();
        eprintln!(
            "relaxed L{level}: residual {residual:.1e}, P {p:.10} vs evolver {p_evolver:.10} ({:.1e}); minimized: dE/E {:.1e}, {:?} after {} iterations, residual {:.1e}",
            rel(p, p_evolver),
            rel(out.energy, e.energy),
            out.termination,
            out.iterations,
            out.relative_residual
        );
        assert!(residual < 1e-5, "L{level}: residual {residual:e}");
        assert!(rel(p, p_evolver) < 1e-7, "L{level}: P {p} vs {p_evolver}");
        assert_eq!(out.termination, Termination::GradientTolerance, "L{level}");
        assert!(rel(out.energy, e.energy) < 1e-8, "L{level}: {} vs {}", out.energy, e.energy);
    }
}

/// The bridge script's converged dumps are relaxed only in the normal
/// directions (evolver's `hessian_normal on`): the Rust minimizer lowers their
/// energy by the tangential relaxation they lack (1e-5 .. 1e-3 relative), and
/// lands on the energy and pressure evolver reaches when it relaxes the same
/// dump tangentially too: two independent minimizations of one discrete
/// energy from one start.
#[test]
fn script_dumps_relax_tangentially_to_evolver_full_minimum() {
    let scene = scene_v005();
    let m = model(&scene);
    for level in [1, 2] {
        let start = dump("s0.1_v0.05", level);
        let e0 = evaluate(&start, &m).unwrap().energy;
        let (_, res) = relaxed(level);
        let (e_ev, p_ev) = (res.get("energy").unwrap() / IMAGES, res.get("pressure").unwrap());
        let (residual, _) = stationarity(&start, &m).unwrap();
        let out = minimize(&start, &m, &Settings::default()).unwrap();
        let drop = (e0 - out.energy) / e0.abs();
        eprintln!(
            "script L{level}: residual {residual:.1e}; Rust minimum lowers E by {drop:.2e}, vs evolver full relaxation {:.1e}, P {:.1e}; {:?}",
            rel(out.energy, e_ev),
            rel(out.pressure, p_ev),
            out.termination
        );
        assert!(residual > 1e-4, "L{level}: the script dump is not tangentially relaxed ({residual:e})");
        assert!(drop > 1e-5 && drop < 1e-3, "L{level}: {drop:e}");
        assert!(out.termination.converged(), "{:?}", out.termination);
        assert!(rel(out.energy, e_ev) < 1e-10, "L{level}: {} vs {e_ev}", out.energy);
        assert!(rel(out.pressure, p_ev) < 1e-6, "L{level}: {} vs {p_ev}", out.pressure);
    }
}

/// The non-fixed vertices perturbed (the minimizer projects them back onto
/// their constraints and the volume).
fn perturbed(mesh: &Mesh, a: f64, seed: u64) -> Mesh {
    common::perturbed(mesh, a, seed, |v| !v.fixed)
}

/// (4) From a perturbed copy (1e-2 per coordinate) of evolver's fully relaxed
/// dump the Rust minimizer finds evolver's energy (1e-7), pressure (1e-4) and
/// virtual-work F12 (1e-4) again; over levels 1 and 2 its F12 converges to the
/// exact engine's at second order (the level-2 error is within the level
/// change, and Richardson extrapolation agrees to 1e-4).
#[test]
fn minimizer_recovers_evolver_minimum_and_force_from_a_perturbed_mesh() {
    let scene = scene_v005();
    let m = model(&scene);
    let exact = solve_bridge(0.1, 5f64.to_radians(), Control::Volume(0.05), Branch::Stable).unwrap();
    let mut forces = Vec::new();
    for level in [1, 2] {
        let (mesh, res) = relaxed(level);
        let (e_ev, p_ev) = (res.get("energy").unwrap() / IMAGES, res.get("pressure").unwrap());
        let f_ev = f12(&mesh, &scene, p_ev);
        let start = perturbed(&mesh, 1e-2, 0x9E37_79B9_7F4A_7C15);
        let e_start = evaluate(&start, &m).unwrap().energy;
        let t = std::time::Instant::now();
        let out = minimize(&start, &m, &Settings::default()).unwrap();
        let wall = t.elapsed().as_secs_f64();
        let f = f12(&out.mesh, &scene, out.pressure);
        eprintln!(
            "perturbed L{level}: start dE/E {:.1e}; E {:.1e}, P {:.1e}, F12 {f:.8} vs evolver {f_ev:.8} ({:.1e}), exact {:.8}; {:?}, {} iterations, {} evaluations, {wall:.3} s",
            rel(e_start, e_ev),
            rel(out.energy, e_ev),
            rel(out.pressure, p_ev),
            rel(f, f_ev),
            exact.force,
            out.termination,
            out.iterations,
            out.evaluations
        );
        assert!(rel(e_start, e_ev) > 1e-3, "the perturbation must matter");
        assert!(out.termination.converged(), "{:?}", out.termination);
        assert!(rel(out.energy, e_ev) < 1e-7, "L{level}: E {} vs {e_ev}", out.energy);
        assert!(rel(out.pressure, p_ev) < 1e-4, "L{level}: P {} vs {p_ev}", out.pressure);
        assert!(rel(f, f_ev) < 1e-4, "L{level}: F12 {f} vs {f_ev}");
        assert!(rel(8.0 * out.volume, 0.05) < 1e-12);
        forces.push(f);
    }
    let (f1, f2) = (forces[0], forces[1]);
    let err2 = (f2 - exact.force).abs();
    let richardson = f2 + (f2 - f1) / 3.0;
    eprintln!("F12 L1 {f1:.8}, L2 {f2:.8} (error {:.1e}), Richardson {richardson:.8} ({:.1e}), exact {:.8}", err2 / exact.force, rel(richardson, exact.force), exact.force);
    assert!(err2 < 0.5 * (f2 - f1).abs(), "level-2 error {err2} vs level change {}", f2 - f1);
    assert!(rel(richardson, exact.force) < 1e-4);
}

/// The iteration cap is reported as such (not as convergence), and a mesh
/// whose constraint numbers the model does not define is an error.
#[test]
fn termination_reasons_and_errors() {
    let scene = scene_v005();
    let m = model(&scene);
    let (mesh, _) = relaxed(1);
    let start = perturbed(&mesh, 1e-2, 7);
    let out = minimize(&start, &m, &Settings { max_iterations: 3, ..Settings::default() }).unwrap();
    assert_eq!(out.termination, Termination::MaxIterations);
    assert!(!out.termination.converged() && out.iterations == 3);
    let mut bad_vertex = mesh.clone();
    bad_vertex.vertices[0].constraints.push(9);
    assert!(minimize(&bad_vertex, &m, &Settings::default()).is_err());
    let mut bad_edge = mesh.clone();
    bad_edge.edges[0].constraints.push(9);
    assert!(evaluate(&bad_edge, &m).is_err());
}

/// Refinement (evolver's `r`) of evolver's level-0 dump gives the element
/// counts of evolver's level 1, keeps the surface (area and facet volume,
/// before projection) and keeps every contact-line edge on exactly one facet.
#[test]
fn refinement_matches_evolver_counts_and_keeps_the_surface() {
    let coarse = dump("s0.1_v0.05", 0);
    let fine = trimer::minimizer::bridge::refine(&coarse);
    let l1 = dump("s0.1_v0.05", 1);
    assert_eq!((fine.vertices.len(), fine.edges.len(), fine.facets.len()), (l1.vertices.len(), l1.edges.len(), l1.facets.len()));
    assert!(rel(fine.area(), coarse.area()) < 1e-14);
    assert!(rel(fine.body_facet_volume(0), coarse.body_facet_volume(0)) < 1e-14);
    let scene = scene_v005();
    let on_sphere = fine.edges_on_constraint(2).len();
    assert_eq!(on_sphere, 2 * coarse.edges_on_constraint(2).len());
    assert_eq!(trimer::forces::contact_edges(&fine, &[(2, 1)], &scene.beads).unwrap().len(), on_sphere);
}

/// The bridge solved without evolver (toroid start, levels 0-3, 12 to 768
/// facets of the 1/8 model): F12 converges to the exact engine's at second
/// order and the estimate over the levels is within its claimed error.
#[test]
fn rust_bridge_solve_converges_to_the_exact_bridge() {
    let scene = scene_v005();
    let exact = solve_bridge(0.1, 5f64.to_radians(), Control::Volume(0.05), Branch::Stable).unwrap();
    let t = std::time::Instant::now();
    let sol = trimer::minimizer::bridge::solve(&scene, 3, 0.0, &Settings::default()).unwrap();
    for l in &sol.levels {
        eprintln!(
            "rust L{}: {} facets, E {:.10}, P {:.8} ({:.1e}), F12 {:.8} ({:.1e}), {:?} {} it, {:.3} s",
            l.level, l.facets, l.energy, l.pressure, rel(l.pressure, exact.pressure), l.f12, rel(l.f12, exact.force), l.termination, l.iterations, l.wall_s
        );
    }
    eprintln!("estimate {:?} vs exact {:.8} ({:.1e}); total {:.2} s", sol.f12, exact.force, rel(sol.f12.value, exact.force), t.elapsed().as_secs_f64());
    let errs: Vec<f64> = sol.levels.iter().map(|l| (l.f12 - exact.force).abs()).collect();
    for w in errs.windows(2).skip(1) {
        assert!(w[0] / w[1] > 3.0, "{errs:?}");
    }
    assert!((sol.f12.value - exact.force).abs() <= sol.f12.error.max(1e-12), "{:?}", sol.f12);
    assert!(rel(sol.f12.value, exact.force) < 1e-3);
    assert!(rel(sol.levels[3].volume, 0.05) < 1e-12);
}

/// Pressure control without evolver: at the exact engine's pressure of the
/// V = 0.05 bridge, the Rust levels find that bridge again (F12 within the
/// claimed error, the finest volume within the level change of 0.05).
#[test]
fn rust_bridge_solve_under_pressure_control() {
    let exact = solve_bridge(0.1, 5f64.to_radians(), Control::Volume(0.05), Branch::Stable).unwrap();
    let scene = Scene::two_beads(0.1, 5.0, Control::Pressure(exact.pressure)).unwrap();
    let sol = trimer::minimizer::bridge::solve(&scene, 3, 0.0, &Settings::default()).unwrap();
    let v: Vec<f64> = sol.levels.iter().map(|l| l.volume).collect();
    eprintln!("pressure control: F12 {:?} vs exact {:.8}; volumes {v:?}", sol.f12, exact.force);
    assert!(sol.levels.iter().all(|l| l.pressure == exact.pressure));
    assert!((sol.f12.value - exact.force).abs() <= sol.f12.error, "{:?}", sol.f12);
    assert!(rel(sol.f12.value, exact.force) < 1e-4);
    assert!((v[3] - 0.05).abs() < (v[3] - v[2]).abs(), "{v:?}");
}

/// `trimer solve --engine rust` prints the Solution contract with engine
/// `rust`, F12 within its error estimate of the exact bridge, and refuses
/// the chimera.
#[test]
fn cli_solve_engine_rust() {
    let bin = env!("CARGO_BIN_EXE_trimer");
    let out = std::process::Command::new(bin).args(["solve", "--engine", "rust", "--gaps", "0.1", "--volume", "0.05", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let exact = solve_bridge(0.1, 5f64.to_radians(), Control::Volume(0.05), Branch::Stable).unwrap();
    assert_eq!(j["engine"], "rust");
    assert_eq!(j["converged"], true);
    assert_eq!(j["termination"], "tolerance_reached");
    let (f, err) = (j["F12"].as_f64().unwrap(), j["error_estimate"].as_f64().unwrap());
    assert!(err <= 1e-3 && rel(f, exact.force) <= err, "F12 {f} (claimed {err:e}) vs {}", exact.force);
    // levels 0-2 meet --tol 1e-3 under the calibrated bar (claimed 9.8e-5)
    assert_eq!(j["levels"].as_array().unwrap().len(), 3);
    // the JSON reads back as the rust engine's typed details
    let sol: trimer::Solution = serde_json::from_slice(&out.stdout).unwrap();
    let d = sol.details.rust_bridge().expect("rust details");
    assert_eq!((d.levels.len(), d.f12_last_level), (3, d.levels[2].f12));
    // the chimera is evolver's only (the trimer and dimer start from an evolver dump)
    let three = std::process::Command::new(bin).args(["solve", "--engine", "rust", "--gaps", "0.1,0,0", "--volume", "0.23", "--morphology", "chimera"]).output().unwrap();
    assert_eq!(three.status.code(), Some(2), "{}", String::from_utf8_lossy(&three.stderr));
}
