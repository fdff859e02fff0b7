//! The dimer in Surface Evolver (issue 4): the paper's dimer window at
//! s12 = 0 by gradient flow, real runs (ignored) and replays of recorded runs.

use std::path::PathBuf;

use trimer::driver::EvolverOptions;
use trimer::driver::dimer::{DimerOutcome, dimer_flow};
use trimer::driver::three::ThreeSettings;
use trimer::runner::{EvolverRunner, Precision, ProcessRunner};
use trimer::{Control, Gaps3, Morphology, Scene};

// --- Dimer window at s12 = 0 (issue 4) ---

fn dimer_scene(v: f64) -> Scene {
    Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v), Morphology::Dimer).unwrap()
}

/// The volumes of the window test and what the paper says happens there:
/// a stable dimer only for 0.115 < V < 0.15, with the flow's length in blocks.
/// At V = 0.13 the neck's contact line on bead 3 recedes slowly: after 5 blocks
/// free vertices still rest on the guard there and the released surface has
/// index 2; after 50 blocks only 1-2 do and the index is 0.
const DIMER_WINDOW: [(f64, DimerOutcome, u32); 3] = [(0.10, DimerOutcome::PopOut, 5), (0.13, DimerOutcome::Stationary, 50), (0.17, DimerOutcome::SnapIn, 5)];

fn check_dimer_window(runner_for: impl Fn(f64) -> Box<dyn EvolverRunner>) {
    for (v, expect, blocks) in DIMER_WINDOW {
        let scene = dimer_scene(v);
        let set = ThreeSettings::for_scene(&scene);
        let flow = dimer_flow(&scene, &EvolverOptions::default(), &set, blocks, runner_for(v).as_ref()).unwrap();
        eprintln!(
            "V {v}: {:?} d {:.4} seam {:?} E {:?} P {:?} guards {:?} stability {:?}",
            flow.outcome, flow.d, flow.seam_y, flow.energy, flow.pressure, flow.guard_hits, flow.stability
        );
        assert_eq!(flow.outcome, expect, "V {v}: seam {:?}", flow.seam_y);
        if expect == DimerOutcome::Stationary {
            // Open neck, the throat meniscus between bead 3 and the 12 line,
            // and no negative eigenvalue (quarter-symmetric modes).
            assert!(flow.d > 0.01 && flow.d < 0.5, "d {}", flow.d);
            let st = flow.stability.as_ref().unwrap();
            assert_eq!(st.index, 0, "{st:?}");
            assert!(st.lowest_eigenvalue > 0.0, "{st:?}");
            assert!(flow.stable());
        }
    }
}

fn dimer_dir(v: f64) -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/data/three/dimer_V{v}"))
}

/// Real runs (about 20 s each). With TRIMER_RECORD=1 the runs are kept under
/// tests/data/three/dimer_V* for the replay test.
#[test]
#[ignore]
fn acceptance_dimer_window_at_s12_0() {
    let record = std::env::var_os("TRIMER_RECORD").is_some();
    check_dimer_window(|v| {
        let keep = record.then(|| dimer_dir(v));
        Box::new(ProcessRunner::locate(None, Precision::Double, keep).expect("evolver installed"))
    });
}

/// Replay of the recorded window runs (default suite).
#[test]
fn dimer_window_replay() {
    check_dimer_window(|v| Box::new(trimer::runner::ReplayRunner::new(dimer_dir(v)).unwrap()));
}

/// `solve --morphology dimer` on the recorded V = 0.13 flow (same job as the
/// window test's): a dimer, stable for quarter-symmetric modes, not converged
/// in the Newton sense (a gradient-flow state), with its forces.
#[test]
fn dimer_solve_replay() {
    let replay = trimer::runner::ReplayRunner::new(dimer_dir(0.13)).unwrap();
    let sol = trimer::driver::solve(&dimer_scene(0.13), &EvolverOptions::default(), &replay).unwrap();
    eprintln!("{}", serde_json::to_string(&sol).unwrap());
    assert_eq!(sol.morphology, Morphology::Dimer);
    assert!(!sol.converged);
    assert_eq!(sol.details["stable"], serde_json::json!(true));
    assert!((sol.volume - 0.13).abs() < 1e-12);
    // Mirror symmetry: F13 = F23; beads 1, 2 touch bead 3 through the liquid, so F13 > 0.
    let (f13, f23) = (sol.f13.unwrap(), sol.f23.unwrap());
    assert!((f13 - f23).abs() < 1e-9 * f13.abs(), "F13 {f13} F23 {f23}");
    assert!(f13 > 0.0, "F13 {f13}");
}
