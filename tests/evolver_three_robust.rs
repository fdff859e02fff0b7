//! Level 0 of the trimer when its first Newton step fails: the first job is
//! redone grooming first (`driver::three::run_levels`, job `three_groomed`),
//! and a second failure is a typed `AttemptsFailed` error quoting and keeping both
//! attempts, never a number. Default tests drive the driver with mock and
//! replayed runs; the ignored test is the measured failing scene
//! (V = 0.15, s12 = 0.1, theta0 = 5 deg, quarter model) reached by the
//! direct continuation (the default path goes through the volume anchor).

use std::cell::RefCell;
use std::path::PathBuf;

use trimer::evolver::EvolverOptions;
use trimer::evolver::trimer::datafile::ThreeModel;
use trimer::evolver::trimer::{ThreeSettings, run_levels, run_prepared_job};
use trimer::error::TrimerError;
use trimer::evolver::runner::{EvolverJob, EvolverRunner, FnRunner, Precision, ProcessRunner, ReplayRunner};
use trimer::{Control, Gaps3, Morphology, Scene};

fn scene(v: f64, s12: f64) -> Scene {
    Scene::three_beads(Gaps3 { s12, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v), Morphology::Trimer).unwrap()
}

fn aborted(job: &EvolverJob) -> TrimerError {
    TrimerError::EvolverFailed {
        job: job.name.clone(),
        reason: "evolver was killed by signal 6 (SIGABRT)".into(),
        last_progress: None,
        log_tail: "ERROR 2552: Internal error: hessian setup skipped fixed quantity gravity_quant.".into(),
        fault: None,
    }
}

/// The groomed retry's script grooms and weeds before level 0, the first
/// job's does not (quarter model); both failing gives `AttemptsFailed`
/// naming both attempts, quoting evolver's error and keeping both errors.
#[test]
fn level0_failure_retries_groomed_then_fails_typed() {
    let jobs: RefCell<Vec<(String, String)>> = RefCell::new(Vec::new());
    let runner = FnRunner::new(|job: &EvolverJob| {
        jobs.borrow_mut().push((job.name.clone(), job.script.clone()));
        Err(aborted(job))
    });
    let sc = scene(0.15, 0.1);
    let set = ThreeSettings { levels: 1, eigen: false, ..ThreeSettings::for_scene(&sc) };
    let err = run_levels(&sc, &EvolverOptions::default(), &set, &runner).unwrap_err();
    let jobs = jobs.into_inner();
    let names: Vec<&str> = jobs.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["three", "three_groomed"]);
    let level0 = |s: &str| s.lines().position(|l| l.starts_with("level := 0;")).expect("level 0 line");
    let weed = |s: &str| s.lines().position(|l| l.starts_with("relax(40); w "));
    assert_eq!(weed(&jobs[0].1), None, "the first job must not weed (unchanged quarter script)");
    let w = weed(&jobs[1].1).expect("the retry weeds");
    assert!(w < level0(&jobs[1].1), "weeding must come before level 0");
    match &err {
        TrimerError::AttemptsFailed { reason, attempts } => {
            assert!(reason.contains("`three`") && reason.contains("`three_groomed`"), "{reason}");
            assert!(reason.contains("ERROR 2552"), "{reason}");
            let jobs: Vec<&str> = attempts.iter().map(|a| match a {
                TrimerError::EvolverFailed { job, .. } => job.as_str(),
                e => panic!("expected the evolver failures, got {e}"),
            }).collect();
            assert_eq!(jobs, ["three", "three_groomed"]);
        }
        e => panic!("expected AttemptsFailed, got {e}"),
    }
}

/// A failed continuation check is not retried (it would only repeat), and a
/// half model (already grooming before Newton) is not retried either.
#[test]
fn level0_no_retry_when_grooming_already_ran() {
    let count = RefCell::new(0);
    let runner = FnRunner::new(|job: &EvolverJob| {
        *count.borrow_mut() += 1;
        Err(aborted(job))
    });
    let sc = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.05 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap();
    let set = ThreeSettings { levels: 0, eigen: false, ..ThreeSettings::for_scene(&sc) };
    let err = run_levels(&sc, &EvolverOptions::default(), &set, &runner).unwrap_err();
    assert_eq!(*count.borrow(), 1);
    assert!(matches!(err, TrimerError::EvolverFailed { .. }), "{err}");
}

/// When the groomed retry succeeds (here: the recorded reference first job
/// replayed), level 0 is used and says it was groomed first and why.
#[test]
fn level0_groomed_retry_is_recorded() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_L1");
    let replay = ReplayRunner::new(dir).unwrap();
    let runner = FnRunner::new(|job: &EvolverJob| {
        if job.name == "three" {
            return Err(aborted(job));
        }
        assert_eq!(job.name, "three_groomed");
        replay.run(&EvolverJob { name: "three".into(), ..job.clone() })
    });
    let sc = scene(0.2, 0.1);
    let set = ThreeSettings { levels: 0, eigen: false, ..ThreeSettings::for_scene(&sc) };
    let run = run_levels(&sc, &EvolverOptions::default(), &set, &runner).unwrap();
    assert_eq!(run.levels.len(), 1);
    let l0 = &run.levels[0];
    assert!(l0.groomed_first);
    assert!(l0.newton_first_error.as_deref().unwrap_or("").contains("ERROR 2552"));
    assert!((l0.volume - 0.2).abs() < 1e-9, "volume {}", l0.volume);
}

/// The measured failing scene, real run, with the anchor switched off
/// (`anchor: None`: the continuation goes to V = 0.15 directly, as
/// before the Newton volume steps existed; about 40 s). Its end is off
/// equilibrium (E -1.5887 against the stepped equilibrium -1.670 at level
/// 0), level 0's Newton aborts, the groomed retry too: the result must be
/// a typed `AttemptsFailed` naming both level-0 attempts, never a number.
/// The default path (through the anchor) converges:
/// `tests/evolver_three_volume_steps.rs`.
#[test]
#[ignore]
fn trimer_v015_s12_01_direct_continuation_fails_typed() {
    let keep = std::env::var_os("TRIMER_KEEP").map(PathBuf::from);
    let runner = ProcessRunner::locate(None, Precision::Double, keep).expect("evolver installed");
    let sc = scene(0.15, 0.1);
    let set = ThreeSettings { levels: 1, eigen: false, anchor: None, ..ThreeSettings::for_scene(&sc) };
    match run_levels(&sc, &EvolverOptions::default(), &set, &runner) {
        Err(TrimerError::AttemptsFailed { reason, .. }) => {
            assert!(reason.contains("`three`") && reason.contains("`three_groomed`"), "{reason}");
        }
        Ok(run) => panic!("the direct continuation was measured to fail here; it returned levels {:?}", run.levels.iter().map(|l| (l.energy, l.pressure)).collect::<Vec<_>>()),
        Err(e) => panic!("expected AttemptsFailed from both level-0 attempts, got {e}"),
    }
}

/// A level whose numbers are finite but absurd (the diverged Newton of the
/// direct continuation at s12 = 0.15, V = 0.2 printed E = 6e12, V = 6e9 for
/// level 0) is a blow-up error, retried grooming first like any level-0
/// blow-up, and never passed on to the next level.
#[test]
fn absurd_level_numbers_are_a_blow_up() {
    let names = RefCell::new(Vec::new());
    let runner = FnRunner::new(|job: &EvolverJob| {
        names.borrow_mut().push(job.name.clone());
        Ok(trimer::evolver::runner::EvolverRun {
            log: "TRIMER level 0 5994187502811.4443 6088455363.9595385 3.57 5.93 1.2e-4 1536 10 3.3e12 1.8e13 1 0 0 11.9\nTRIMER done 1\n".into(),
            ..Default::default()
        })
    });
    let sc = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap();
    // the job's level is a typed blow-up with its numbers
    let job = EvolverJob { name: "three".into(), datafile: String::new(), script: String::new(), outputs: vec!["three_L0.dmp".into()], timeout: std::time::Duration::from_secs(1) };
    let model = ThreeModel::for_scene(&sc, false).unwrap();
    match run_prepared_job(&sc, model, &job, &runner) {
        Err(TrimerError::BlowUp { level: 0, energy, volume }) => assert!(energy > 5e12 && volume > 6e9, "E {energy} V {volume}"),
        r => panic!("expected a blow-up, got {:?}", r.map(|r| r.levels.len())),
    }
    names.borrow_mut().clear();
    // in a run it is retried grooming first; both failing quote both attempts
    let set = ThreeSettings { levels: 1, eigen: false, ..ThreeSettings::for_scene(&sc) };
    match run_levels(&sc, &EvolverOptions::default(), &set, &runner) {
        Err(TrimerError::AttemptsFailed { reason, attempts }) => {
            assert!(reason.contains("blew up") && reason.contains("after 40 more grooming blocks"), "{reason}");
            assert!(attempts.iter().all(|a| matches!(a, TrimerError::BlowUp { level: 0, .. })), "{attempts:?}");
        }
        r => panic!("expected a blow-up error, got {:?}", r.map(|r| r.levels.len())),
    }
    assert_eq!(*names.borrow(), ["three", "three_groomed"]);
}

/// `trimer solve --gaps 0.1,0,0 --volume 0.12 --max-refinements 1`: before
/// the driver redid unstable Newton-first levels it reported `stable: false`
/// (lowest eigenvalue -45.8: level 1 converged Newton-first to a saddle).
/// `driver::three::regroom_unstable` redoes that level grooming first; the
/// result is a stable trimer, and the level records the Newton-first
/// eigenvalue when it was redone. About 2-3 minutes.
#[test]
#[ignore]
fn trimer_v012_unstable_newton_first_level_is_redone() {
    let keep = std::env::var_os("TRIMER_KEEP").map(PathBuf::from);
    let runner = ProcessRunner::locate(None, Precision::Double, keep).expect("evolver installed");
    let sc = scene(0.12, 0.1);
    let sol = trimer::evolver::trimer::solve(&sc, &EvolverOptions { max_refinements: 1, ..Default::default() }, &runner).unwrap();
    let det = sol.details.trimer().expect("trimer details");
    let v = det.stability.verdict.as_ref();
    eprintln!("stable {:?} lowest {:?} F12 {} F13 {:?} P {} E {}; level 1: {:?}", v.map(|v| v.stable), v.map(|v| v.lowest_eigenvalue), sol.f12, sol.f13, sol.pressure, sol.energy, det.levels[1]);
    let v = v.expect("probed");
    assert!(v.stable && v.lowest_eigenvalue > 0.0, "{:?}", det.stability);
    let l1 = &det.levels[1];
    if let Some(low) = l1.newton_first_unstable_lowest_eigenvalue {
        assert!(low < 0.0 && l1.groomed_first, "{l1:?}");
        assert!(l1.newton_first_error.as_deref().unwrap().contains("unstable state"));
    }
    assert!(sol.f12 > 3.0 && sol.f12 < 3.5 && sol.pressure < -7.0, "{} {}", sol.f12, sol.pressure);
}

/// An abort in the Newton steps from the anchor (the runner names the last
/// progress line, a `TRIMER vstep`) is not retried grooming first: level 0
/// at the anchor had converged, and the retry only repeated the path to the
/// same failing step (measured at s12 = 0.15, V = 0.12).
#[test]
fn abort_in_the_steps_from_the_anchor_is_not_retried() {
    let count = RefCell::new(0);
    let runner = FnRunner::new(|job: &EvolverJob| {
        *count.borrow_mut() += 1;
        Err(TrimerError::EvolverFailed {
            job: job.name.clone(),
            reason: "evolver was killed by signal 6 (SIGABRT)".into(),
            last_progress: Some("TRIMER vstep 513 2 3 4.44089e-16 0.0078".into()),
            log_tail: "ERROR 2552: Internal error: hessian setup skipped fixed quantity gravity_quant.".into(),
            fault: None,
        })
    });
    let sc = Scene::three_beads(Gaps3 { s12: 0.15, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.12), Morphology::Trimer).unwrap();
    let set = ThreeSettings { levels: 1, eigen: false, ..ThreeSettings::for_scene(&sc) };
    let err = run_levels(&sc, &EvolverOptions::default(), &set, &runner).unwrap_err();
    assert_eq!(*count.borrow(), 1, "no groomed retry");
    assert!(matches!(&err, TrimerError::EvolverFailed { last_progress: Some(_), .. }), "{err}");
    assert!(err.to_string().contains("the script's last progress line: `TRIMER vstep 513"), "the message quotes it: {err}");
}
