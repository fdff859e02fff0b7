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
    let control = match std::env::var("P") {
        Ok(p) => Control::Pressure(p.parse().unwrap()),
        Err(_) => Control::Volume(0.2),
    };
    let scene = reference(control);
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
/// reported gives back the same V and forces. Both runs stop at level 1; their
/// meshes come from different relaxation paths, so forces may differ by up
/// to the level's own discretisation error (the change from level 0 to 1),
/// never by more than that or 1e-3, whichever is larger.
#[test]
#[ignore]
fn acceptance_pressure_control_gives_back_volume_and_forces() {
    let vrun = levels_run(&reference(Control::Volume(0.2)), 1, None);
    let lv = vrun.levels.last().unwrap();
    let prun = levels_run(&reference(Control::Pressure(lv.pressure)), 1, None);
    let lp = prun.levels.last().unwrap();
    eprintln!("volume run: V {} P {} E {} F12 {} F13 {:?}", lv.volume, lv.pressure, lv.energy, lv.pairs.f12, lv.pairs.f13);
    eprintln!("pressure run: V {} P {} E {} F12 {} F13 {:?} issues {:?}", lp.volume, lp.pressure, lp.energy, lp.pairs.f12, lp.pairs.f13, lp.issues);
    assert!((lp.volume - 0.2).abs() < 1e-3 * 0.2, "V {}", lp.volume);
    assert!((lp.energy - lv.energy).abs() < 1e-3 * lv.energy.abs(), "E {} {}", lp.energy, lv.energy);
    let f13 = |r: &trimer::driver::three::ThreeRun, k: usize| r.levels[k].pairs.f13.unwrap();
    let tol12 = (1e-3 * lv.pairs.f12).max((vrun.levels[1].pairs.f12 - vrun.levels[0].pairs.f12).abs());
    let tol13 = (1e-3 * f13(&vrun, 1)).max((f13(&vrun, 1) - f13(&vrun, 0)).abs());
    assert!((lp.pairs.f12 - lv.pairs.f12).abs() < tol12, "F12 {} {}", lp.pairs.f12, lv.pairs.f12);
    assert!((f13(&prun, 1) - f13(&vrun, 1)).abs() < tol13, "F13 {} {}", f13(&prun, 1), f13(&vrun, 1));
}

/// Issue 4, reference trimer: F13 near 6; contact-line F12 against dE/ds12
/// and the contact-line force on bead 3 against dE/dy3, both extrapolated
/// over levels 0-2, to 1e-3. Measured: F12 4.4e-4 (passes); y3 2.2e-3 (fails:
/// see docs-three.md).
#[test]
#[ignore]
fn acceptance_reference_trimer_forces_agree_with_energy_route() {
    use trimer::driver::bridge::estimate;
    let scene = reference(Control::Volume(0.2));
    let set = ThreeSettings { levels: 2, ..ThreeSettings::default() };
    let opts = EvolverOptions::default();
    let r = runner();
    let run = run_levels(&scene, &opts, &set, &r).unwrap();
    let mut e12 = Vec::new();
    let mut edy = Vec::new();
    for l in &run.levels {
        let er = energy_route(&scene, &run, l, set.ds, &set, &opts, &r).unwrap();
        assert!(er.back_error < 1e-6, "level {} back error {}", l.level, er.back_error);
        e12.push(er.f12);
        edy.push(er.de_dy3);
    }
    let c12: Vec<f64> = run.levels.iter().map(|l| l.pairs.f12).collect();
    let c3y: Vec<f64> = run.levels.iter().map(|l| -l.forces[2].y).collect();
    let c13: Vec<f64> = run.levels.iter().map(|l| l.pairs.f13.unwrap()).collect();
    let (a, b, c, d, f13) = (estimate(&c12), estimate(&e12), estimate(&c3y), estimate(&edy), estimate(&c13));
    eprintln!("F12 contact {a:?}\nF12 energy {b:?}\nF3y contact {c:?}\ndE/dy3 {d:?}\nF13 {f13:?}");
    assert!((5.8..6.3).contains(&f13.value), "F13 {f13:?}");
    assert!((a.value - b.value).abs() < 1e-3 * b.value, "F12 contact {} energy {}", a.value, b.value);
    assert!((c.value - d.value).abs() < 1e-3 * d.value, "F3y contact {} dE/dy3 {}", c.value, d.value);
}

/// Issue 4: quarter and full model agree to 1e-3 (level 1). Fails today: the
/// full (and half) model's Newton steps diverge (docs-three.md).
#[test]
#[ignore]
fn acceptance_quarter_and_full_model_agree() {
    let scene = reference(Control::Volume(0.2));
    let q = levels_run(&scene, 1, None);
    let f = levels_run(&scene, 1, Some(trimer::datafile::three::ModelKind::Full));
    let (lq, lf) = (q.levels.last().unwrap(), f.levels.last().unwrap());
    assert!((lq.energy - lf.energy).abs() < 1e-3 * lq.energy.abs());
    assert!((lq.pairs.f12 - lf.pairs.f12).abs() < 1e-3 * lq.pairs.f12);
    assert!((lq.pairs.f13.unwrap() - lf.pairs.f13.unwrap()).abs() < 1e-3 * lq.pairs.f13.unwrap());
}
