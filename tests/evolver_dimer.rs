//! The dimer in Surface Evolver (issue 4): the paper's dimer window at
//! s12 = 0 by gradient flow and the two-level `solve` at V = 0.13 (with its
//! Newton diagnostic), real runs (ignored) and replays of recorded runs.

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
        let flow = dimer_flow(&scene, &EvolverOptions::default(), &set, blocks, None, runner_for(v).as_ref()).unwrap();
        assert_eq!(flow.levels.len(), 1);
        let flow0 = flow.last();
        eprintln!(
            "V {v}: {:?} d {:.4} seam {:?} E {:?} P {:?} guards {:?} stability {:?}",
            flow0.outcome, flow0.d, flow0.seam_y, flow0.energy, flow0.pressure, flow0.guard_hits, flow0.stability
        );
        assert_eq!(flow.outcome(), expect, "V {v}: seam {:?}", flow0.seam_y);
        if expect == DimerOutcome::Stationary {
            // Open neck, the throat meniscus between bead 3 and the 12 line,
            // and no negative eigenvalue (quarter-symmetric modes).
            assert!(flow0.d > 0.01 && flow0.d < 0.5, "d {}", flow0.d);
            let st = flow0.stability.as_ref().unwrap();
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

fn solve_dir() -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/dimer_solve_V0.13")
}

/// What `solve --morphology dimer` must show at V = 0.13 (two levels of
/// gradient flow, 1536 and 6144 facets in the quarter): a dimer at both
/// levels, stationary with an open neck and of index 0 (quarter-symmetric
/// modes); F13 = F23 > 0 agreeing between the levels to a few per cent, with
/// an error estimate from the two levels; not converged in the Newton sense,
/// and the recorded Newton diagnostic says where it fails: with the neck's
/// contact line on bead 3 held, Newton converges and lowers E by little
/// (the rest of the surface is stationary); released, one Newton step raises E.
fn check_dimer_solve(runner: &dyn EvolverRunner) {
    // About 3 min of CPU; the 10 min default timeout is too short on a loaded machine.
    let opts = EvolverOptions { timeout: std::time::Duration::from_secs(1800), ..EvolverOptions::default() };
    let sol = trimer::driver::solve(&dimer_scene(0.13), &opts, runner).unwrap();
    eprintln!("{}", serde_json::to_string(&sol).unwrap());
    assert_eq!(sol.morphology, Morphology::Dimer);
    assert!(!sol.converged);
    assert_eq!(sol.refinements, Some(1));
    assert_eq!(sol.facets, Some(6144));
    assert_eq!(sol.details["stable"], serde_json::json!(true));
    assert!((sol.volume - 0.13).abs() < 1e-12);
    let levels = sol.details["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 2);
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    for l in levels {
        assert_eq!(l["dimer_outcome"], serde_json::json!("Stationary"), "{l}");
        assert_eq!(l["hessian_index"], serde_json::json!(0), "{l}");
        assert!(num(&l["lowest_eigenvalue"]) > 0.0, "{l}");
        let d = num(&l["d"]);
        assert!(d > 0.01 && d < 0.5, "d {d}");
    }
    // Mirror symmetry: F13 = F23; beads 1, 2 touch bead 3 through the liquid, so F13 > 0.
    let (f13, f23) = (sol.f13.unwrap(), sol.f23.unwrap());
    assert!((f13 - f23).abs() < 1e-9 * f13.abs(), "F13 {f13} F23 {f23}");
    assert!(f13 > 0.0, "F13 {f13}");
    let (f13_0, f13_1) = (num(&levels[0]["F13"]), num(&levels[1]["F13"]));
    assert!((f13_0 - f13_1).abs() < 0.05 * f13_1, "F13 by level {f13_0} {f13_1}");
    // The estimate is the level change, and not smaller than it.
    assert!(sol.error_estimate >= (f13_0 - f13_1).abs() / f13_1.abs() * (1.0 - 1e-12), "error {} vs F13 change", sol.error_estimate);
    assert!(sol.error_estimate < 0.05, "error {}", sol.error_estimate);
    let nt = &sol.details["newton"];
    assert!(num(&nt["fixed_neck_last_de"]) <= 1e-10, "{nt}");
    assert!(num(&nt["fixed_neck_de"]).abs() < 1e-4, "{nt}");
    assert!(num(&nt["free_step_de"]) > 0.0, "{nt}");
}

/// The real two-level solve (about 3 min CPU, 7-10 min on the shared machine). With TRIMER_RECORD=1 the run is
/// kept under tests/data/three/dimer_solve_V0.13 for the replay test.
#[test]
#[ignore]
fn acceptance_dimer_solve_two_levels() {
    let keep = std::env::var_os("TRIMER_RECORD").is_some().then(solve_dir);
    let runner = ProcessRunner::locate(None, Precision::Double, keep).expect("evolver installed");
    check_dimer_solve(&runner);
}

/// `solve --morphology dimer` on the recorded V = 0.13 two-level run (default suite).
#[test]
fn dimer_solve_replay() {
    check_dimer_solve(&trimer::runner::ReplayRunner::new(solve_dir()).unwrap());
}

/// The replays above are only meaningful if the recordings are of the jobs
/// the generator writes today (the replay runner does not compare scripts):
/// the recorded `.fe`/`.cmd` of every dimer fixture equal the generated ones.
#[test]
fn dimer_recordings_are_the_generated_jobs() {
    use trimer::driver::dimer::{flow_job, solve_job};
    let opts = EvolverOptions::default();
    let mut jobs = Vec::new();
    for (v, _, blocks) in DIMER_WINDOW {
        let scene = dimer_scene(v);
        jobs.push((dimer_dir(v), flow_job(&scene, &opts, &ThreeSettings::for_scene(&scene), blocks, None).unwrap().1));
    }
    jobs.push((solve_dir(), solve_job(&dimer_scene(0.13), &opts).unwrap()));
    for (dir, job) in jobs {
        for (ext, text) in [("fe", &job.datafile), ("cmd", &job.script)] {
            let path = dir.join(&job.name).join(format!("{}.{ext}", job.name));
            let recorded = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert!(recorded == *text, "{} is not the generated job (re-record with TRIMER_RECORD=1)", path.display());
        }
    }
}
