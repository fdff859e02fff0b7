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
    let set = ThreeSettings { levels, ..ThreeSettings::default() };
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
