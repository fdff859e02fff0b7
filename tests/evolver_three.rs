//! Three beads in Surface Evolver (issue 4): real runs (ignored unless noted)
//! and replays of recorded runs.

use std::path::PathBuf;

use trimer::driver::EvolverOptions;
use trimer::driver::three::{ThreeSettings, energy_route, run_levels};
use trimer::runner::{EvolverRunner, Precision, ProcessRunner};
use trimer::{Control, Gaps3, Morphology, Scene};

fn runner() -> ProcessRunner {
    let keep = std::env::var_os("TRIMER_KEEP").map(PathBuf::from);
    ProcessRunner::locate(None, Precision::Double, keep).expect("evolver installed")
}

fn reference(control: Control) -> Scene {
    Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, control, Morphology::Trimer).unwrap()
}

#[test]
#[ignore]
fn trimer_reference_levels_print() {
    let scene = reference(Control::Volume(0.2));
    let opts = EvolverOptions::default();
    let levels: u32 = std::env::var("LEV").map(|s| s.parse().unwrap()).unwrap_or(2);
    let model = match std::env::var("MODEL").as_deref() {
        Ok("half") => Some(trimer::datafile::three::ModelKind::Half),
        Ok("full") => Some(trimer::datafile::three::ModelKind::Full),
        _ => None,
    };
    let set = ThreeSettings { levels, model, ..ThreeSettings::default() };
    let r = runner();
    let t = std::time::Instant::now();
    let run = run_levels(&scene, &opts, &set, &r).unwrap();
    eprintln!("run {:.1} s", t.elapsed().as_secs_f64());
    for l in &run.levels {
        eprintln!(
            "L{} facets {} E {:.10} P {:.6} F12 {:.6} F13 {:.6} F23 {:.6} res {:.2e} oop {:.2e} d {:?} h {:?} {:?} issues {:?} hde {:.1e} gafter {:.1e}",
            l.level, l.facets, l.energy, l.pressure, l.pairs.f12, l.pairs.f13.unwrap(), l.pairs.f23.unwrap(), l.pairs.residual, l.pairs.out_of_plane, l.d, l.h, l.morphology, l.issues, l.hessian_de, l.g_after
        );
        eprintln!("   forces {:?}", l.forces);
    }
    if std::env::var("ER").is_ok() {
        for l in &run.levels {
            let t = std::time::Instant::now();
            let er = energy_route(&scene, &run, l, set.ds, &set, &opts, &r).unwrap();
            eprintln!("L{} energy route {:?} ({:.1} s); contact F12 {:.6} F3y {:.6}", l.level, er, t.elapsed().as_secs_f64(), l.pairs.f12, l.forces[2].y);
        }
    }
    let _ = r.version();
}

/// Solves the reference trimer with the real evolver and prints the JSON
/// (`TRIMER_KEEP=DIR` records the run; LEV sets the refinement levels).
#[test]
#[ignore]
fn trimer_solve_print() {
    let scene = reference(Control::Volume(0.2));
    let levels: u32 = std::env::var("LEV").map(|s| s.parse().unwrap()).unwrap_or(1);
    let opts = EvolverOptions { max_refinements: levels, check_energy: true, ..EvolverOptions::default() };
    let sol = trimer::driver::solve(&scene, &opts, &runner()).unwrap();
    println!("{}", trimer::report::json(&sol));
}

/// Replays a recorded real run (reference trimer, levels 0 and 1, energy
/// route at level 1; tests/data/three/trimer_L1) through the whole driver:
/// forces from the dumped contact lines, reassembly over the two mirror
/// planes, pair decomposition, descriptors, stability and the energy route.
#[test]
fn trimer_replay_reference() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_L1");
    let replay = trimer::runner::ReplayRunner::new(dir).unwrap();
    let scene = reference(Control::Volume(0.2));
    let opts = EvolverOptions { max_refinements: 1, check_energy: true, ..EvolverOptions::default() };
    let sol = trimer::driver::solve(&scene, &opts, &replay).unwrap();
    assert_eq!(sol.morphology, Morphology::Trimer);
    assert!((sol.volume - 0.2).abs() < 1e-9, "volume {}", sol.volume);
    let (f12, f13, f23) = (sol.f12, sol.f13.unwrap(), sol.f23.unwrap());
    // The paper: F13 around 6 (close to 2 pi cos 5 deg = 6.26 for V -> 0).
    assert!((5.8..6.2).contains(&f13), "F13 {f13}");
    assert!((3.7..4.0).contains(&f12), "F12 {f12}");
    // Mirror symmetry x -> -x: F13 = F23, no out-of-plane force.
    assert!((f13 - f23).abs() < 1e-9 * f13, "F13 {f13} F23 {f23}");
    let oop = sol.details["out_of_plane"].as_f64().unwrap();
    assert!(oop < 1e-9, "out of plane {oop}");
    // Net force: zero in the limit; at 6k facets it is the discretisation error.
    let net = sol.details["net_force"].as_f64().unwrap();
    assert!(net > 0.0 && net < 2e-2, "net force {net}");
    // Energy route at the same level: dE/ds12 agrees with the contact line to
    // the level's discretisation error (both converge from below).
    let fe = sol.details["F12_energy"].as_f64().unwrap();
    assert!(fe > f12 && (fe - f12) / f12 < 1e-2, "F12 energy {fe} contact {f12}");
    // Bead 3 moved along y: dE/dy3 = -F3.y.
    let de = sol.details["dE_dy3"].as_f64().unwrap();
    let f3y = sol.details["F3y_contact"].as_f64().unwrap();
    assert!((de + f3y).abs() / de < 2e-2, "dE/dy3 {de} F3y {f3y}");
    // d: from bead 3's surface to beyond the gap (trimer); h: a thin lamella.
    let d = sol.details["d"].as_f64().unwrap();
    let y3 = scene.beads[2].center.y;
    assert!(d > y3 - 1.0 && d < 1.2, "d {d}");
    let h = sol.details["h"].as_f64().unwrap();
    assert!(h > 0.0 && h < 1.0, "h {h}");
    assert_eq!(sol.details["stable"], serde_json::json!(true));
    assert!(sol.details["lowest_eigenvalue"].as_f64().unwrap() > 0.0);
    // Two levels cannot meet 1e-3: the run says so instead of claiming it.
    assert!(!sol.converged && sol.error_estimate > 1e-3, "{} {}", sol.converged, sol.error_estimate);
}

fn levels_run(scene: &Scene, levels: u32, model: Option<trimer::datafile::three::ModelKind>) -> trimer::driver::three::ThreeRun {
    let set = ThreeSettings { levels, model, ..ThreeSettings::default() };
    run_levels(scene, &EvolverOptions::default(), &set, &runner()).unwrap()
}

/// Issue 4: the same scene in pressure control at the P the volume run
/// reported gives back the same V and forces (same level, same mesh path).
#[test]
#[ignore]
fn acceptance_pressure_control_gives_back_volume_and_forces() {
    let vrun = levels_run(&reference(Control::Volume(0.2)), 1, None);
    let lv = vrun.levels.last().unwrap();
    let prun = levels_run(&reference(Control::Pressure(lv.pressure)), 1, None);
    let lp = prun.levels.last().unwrap();
    eprintln!("volume run: V {} P {} F12 {} F13 {:?}", lv.volume, lv.pressure, lv.pairs.f12, lv.pairs.f13);
    eprintln!("pressure run: V {} P {} F12 {} F13 {:?} issues {:?}", lp.volume, lp.pressure, lp.pairs.f12, lp.pairs.f13, lp.issues);
    assert!((lp.volume - 0.2).abs() < 1e-3 * 0.2, "V {}", lp.volume);
    assert!((lp.pairs.f12 - lv.pairs.f12).abs() < 1e-3 * lv.pairs.f12);
    assert!((lp.pairs.f13.unwrap() - lv.pairs.f13.unwrap()).abs() < 1e-3 * lv.pairs.f13.unwrap());
}
