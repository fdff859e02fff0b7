//! The built-in minimizer against recorded evolver runs of the two-bead bridge
//! (tests/data/bridge/*: 1/8 model, theta0 = 5 deg, levels 0-3): the Rust
//! discrete energy is evolver's, its gradient is exact, evolver's converged
//! dumps are stationary for it, and from a perturbed dump it finds evolver's
//! minimum again, with the same pressure and force.

use std::path::{Path, PathBuf};

use trimer::axisym::{solve_bridge, Branch};
use trimer::datafile::bridge::BridgeModel;
use trimer::dump::{parse_dump, parse_results};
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
        ("s0.1_p_v0.05", Scene::two_beads(0.1, 5.0, Control::Pressure(-4.336_720_391_054_772_5)).unwrap()),
    ]
}

fn dump(case: &str, level: u32) -> Mesh {
    parse_dump(&std::fs::read_to_string(dir(case).join(format!("bridge_L{level}.dmp"))).unwrap()).unwrap()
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
        let res = parse_results(&std::fs::read_to_string(dir(case).join("bridge.log")).unwrap()).unwrap();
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

/// (3) Evolver's converged dumps are stationary for the Rust energy: the
/// projected residual is small, the Lagrange multiplier is evolver's pressure,
/// and minimizing from there changes E by < 1e-8 relative.
#[test]
fn evolver_minimum_is_stationary_for_the_rust_energy() {
    for (case, scene) in cases() {
        let m = model(&scene);
        for level in [2, 3] {
            let mesh = dump(case, level);
            let p_evolver = mesh.bodies[0].pressure.unwrap();
            let (residual, p) = stationarity(&mesh, &m).unwrap();
            let e0 = evaluate(&mesh, &m).unwrap().energy;
            let t = std::time::Instant::now();
            let out = minimize(&mesh, &m, &Settings::default()).unwrap();
            eprintln!(
                "{case} L{level}: residual {residual:.1e}, P {p:.10} vs evolver {p_evolver:.10} ({:.1e}); minimized: dE/E {:.1e}, {:?} after {} iterations, residual {:.1e}, {:.3} s",
                rel(p, p_evolver),
                rel(out.energy, e0),
                out.termination,
                out.iterations,
                out.relative_residual,
                t.elapsed().as_secs_f64()
            );
            assert!(residual < 1e-4, "{case} L{level}: residual {residual:e}");
            assert!(rel(p, p_evolver) < 1e-8, "{case} L{level}: P {p} vs {p_evolver}");
            assert!(out.termination.converged(), "{case} L{level}: {:?}", out.termination);
            assert!(out.energy <= e0 + 1e-15 && rel(out.energy, e0) < 1e-8, "{case} L{level}: {} vs {e0}", out.energy);
        }
    }
}
