//! Evolver sweeps of the trimer (`trimer::sweep::trimer`): warm restarts from
//! the previous point's stored dump, resume after a crash, failures as decay
//! events (replayed from a recorded real sweep, default suite), and a real
//! volume sweep down to the end of the trimer branch (`#[ignore]`d).
//!
//! The recording `tests/data/sweep_trimer/v_s0.1/` is the CLI sweep
//! `trimer sweep --engine evolver --morphology trimer --param volume --from 0.2
//! --to 0.195 --steps 1 --gaps 0.1,0,0 --max-refinements 2 --keep DIR` (quarter
//! model, theta0 = 5 deg); datafiles are kept as their FNV-1a hashes.

use std::path::{Path, PathBuf};

use trimer::driver::EvolverOptions;
use trimer::runner::EvolverRunner;
use trimer::scene::Morphology;
use trimer::solution::EngineKind;
use trimer::sweep::evolver::Start;
use trimer::sweep::trimer::TrimerSweep;
use trimer::sweep::{self, DecayKind, Direction, Format, HintStore, Param, Row, RowKind, SweepSpec};

mod common;
use common::ContentReplay as Replay;

fn recording() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/sweep_trimer/v_s0.1")
}

fn opts() -> EvolverOptions {
    EvolverOptions { max_refinements: 2, ..Default::default() }
}

fn spec_for<R: EvolverRunner>(solver: &TrimerSweep<R>, from: f64, to: f64, steps: usize, bisect_tol: f64) -> SweepSpec {
    SweepSpec {
        param: Param::Volume,
        from,
        to,
        steps,
        direction: Direction::Forward,
        morphology: Morphology::Trimer,
        gaps: vec![0.1, 0.0, 0.0],
        pair: 0,
        control: None,
        theta_deg: 5.0,
        engine: EngineKind::Evolver,
        bisect_tol,
        format: Format::Csv,
        engine_settings: Some(solver.settings()),
    }
}

/// The recorded sweep's spec (bisection tolerance as the CLI's default).
fn recorded_spec<R: EvolverRunner>(solver: &TrimerSweep<R>) -> SweepSpec {
    spec_for(solver, 0.2, 0.195, 1, SweepSpec::default_tol(0.2, 0.195))
}

fn rows(spec: &SweepSpec, path: &Path) -> Vec<Row> {
    sweep::read_rows(path, spec).unwrap()
}

/// The second point restarts from the first point's stored level-1 dump
/// (the volume moved to its target in a Newton sub-step in the script); in
/// the recording that warm job aborts (evolver: indefinite Hessian, SIGABRT)
/// and the point is solved cold; the rows are those of the recorded CLI
/// sweep; the physics: F13 near 6 (the paper: about 6 at V = 0.2), the
/// lamella thins and the pressure falls as the volume decreases, the claimed
/// errors are small, both points stable.
#[test]
fn trimer_sweep_restarts_from_the_previous_points_dump() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v.csv");
    let mut solver = TrimerSweep::new(opts(), Replay::new(&recording()), true);
    let spec = recorded_spec(&solver);
    let s = sweep::run(&spec, &mut solver, &out).unwrap();
    assert_eq!((s.new_rows, s.solver_calls), (2, 2));
    let names: Vec<String> = solver.runner.issued().iter().map(|j| j.name.clone()).collect();
    assert_eq!(names, ["three", "three_L1", "three_L2", "three_warm", "three", "three_L1", "three_L1_groomed", "three_L2", "three_L2_groomed"]);
    assert_eq!(solver.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::WarmThenCold]);
    let all = rows(&spec, &out);
    assert!(all.iter().all(|r| r.kind == RowKind::Point && r.morphology == Morphology::Trimer));
    let warm_job = &solver.runner.issued()[3];
    let stored = std::fs::read_to_string(HintStore::new(&out, 0).dir().join("0.dmp")).unwrap();
    assert_eq!(warm_job.datafile, stored, "the warm job does not load row 0's dump");
    assert!(all[0].warm.starts_with("dump=0.dmp level=1 ") && all[1].warm.starts_with("dump=1.dmp level=1 "), "{}", all[0].warm);
    // 0.2 -> 0.195 in one Newton sub-step (of the quarter model's volume), then level 1 converged
    assert_eq!(warm_job.script.matches("body[1].target := ").count(), 1);
    assert!(warm_job.script.contains(&format!("body[1].target := {}; recalc; newton();", trimer::template::fmt_num(0.195 / 4.0))));
    assert!(warm_job.script.contains("level := 1; max_cycles := 3; converge_refined();"));
    // the same bytes as the CLI's recorded file after the header
    let cli = std::fs::read_to_string(recording().parent().unwrap().join("v_s0.1.csv")).unwrap();
    let mine = std::fs::read_to_string(&out).unwrap();
    assert_eq!(mine.lines().skip(1).collect::<Vec<_>>(), cli.lines().skip(1).collect::<Vec<_>>());
    // physics
    let (a, b) = (&solver.log[0], &solver.log[1]);
    for r in [a, b] {
        let f13 = r.f13.unwrap();
        assert!((5.5..6.5).contains(&f13), "F13 {f13}");
        assert!(r.error_estimate.unwrap() < 1e-2 && r.stable == Some(true), "{r:?}");
        assert!(r.f12.unwrap() > 0.0 && r.pressure.unwrap() < 0.0);
    }
    assert!(b.h.unwrap() < a.h.unwrap(), "the lamella thins as V falls: {:?} -> {:?}", a.h, b.h);
    assert!(b.pressure.unwrap() < a.pressure.unwrap());
}

/// A sweep killed after any job and rerun resumes from the last finished
/// point's stored dump (every job of the rerun is a recorded one) and writes
/// the same file as the uninterrupted sweep.
#[test]
fn trimer_sweep_resumes_from_the_last_finished_points_dump() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole.csv");
    let mut solver = TrimerSweep::new(opts(), Replay::new(&recording()), true);
    let spec = recorded_spec(&solver);
    sweep::run(&spec, &mut solver, &whole).unwrap();
    let reference = std::fs::read(&whole).unwrap();
    let total = solver.runner.issued().len();
    for k in 1..total {
        let path = dir.path().join(format!("cut{k}.csv"));
        let mut crash = Replay::new(&recording());
        crash.fail_after = Some(k);
        let mut first = TrimerSweep::new(opts(), crash, true);
        let err = sweep::run(&spec, &mut first, &path).unwrap_err();
        assert!(err.to_string().contains("simulated crash"), "{err}");
        let kept = rows(&spec, &path).len();
        let mut again = TrimerSweep::new(opts(), Replay::new(&recording()), true);
        let s = sweep::run(&spec, &mut again, &path).unwrap();
        assert_eq!(s.resumed_rows, kept);
        assert_eq!(std::fs::read(&path).unwrap(), reference, "crash after {k} jobs: the resumed file differs");
        let starts: Vec<Start> = again.log.iter().map(|r| r.start).collect();
        assert_eq!(starts.first().map(|s| *s != Start::Cold), Some(kept > 0), "k = {k}: {starts:?}");
    }
}

/// A point whose warm start fails (evolver: the job is not in the recording)
/// is retried cold; when that fails too (not recorded either), the point is a decay event with
/// both reasons and evolver's log tail, bracketed by the last stable point
/// (h of the previous point is large: the kind is `morphology_changed`, not
/// a burst); with warm starts off every point starts cold.
#[test]
fn trimer_sweep_records_failed_points_as_decays() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fail.csv");
    let mut solver = TrimerSweep::new(opts(), Replay::new(&recording()), true);
    // the warm job and the second point's cold continuation are not recorded
    solver.runner.jobs.retain(|j| j.name != "three_warm" && !j.dir.ends_with("three-2"));
    // no bisection: the bracket is the grid step
    let spec = spec_for(&solver, 0.2, 0.195, 1, 0.05);
    sweep::run(&spec, &mut solver, &path).unwrap();
    let all = rows(&spec, &path);
    assert_eq!(all.len(), 2);
    let ev = &all[1];
    assert_eq!((ev.kind, ev.decay), (RowKind::Event, Some(DecayKind::MorphologyChanged)));
    assert!(ev.reason.contains("warm start: evolver run three_warm failed") && ev.reason.contains("(replay)") && ev.reason.contains("cold start:"), "{}", ev.reason);
    assert_eq!((ev.last_stable, ev.first_failed), (Some(0.2), Some(0.195)));
    assert_eq!(solver.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::WarmThenCold]);

    let mut cold = TrimerSweep::new(opts(), Replay::new(&recording()), false);
    let spec = spec_for(&cold, 0.2, 0.195, 1, 0.05);
    sweep::run(&spec, &mut cold, &dir.path().join("cold.csv")).unwrap();
    assert_eq!(cold.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::Cold]);
    assert!(cold.runner.issued().iter().all(|j| j.name != "three_warm"));
}

/// A real volume sweep at s12 = 0.1 from V = 0.2 down in steps of 0.02 until
/// the trimer decays (the paper, Fig. 6: at s12 = 0.09 and 0.05 the branch
/// ends in a burst as h -> 0). Prints each point and the event; asserts the
/// sweep ends in an event row bracketed by grid points, with h falling along
/// the branch. Minutes of evolver time.
#[test]
#[ignore]
fn real_trimer_volume_sweep_finds_the_end_of_the_branch() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v.csv");
    let runner = trimer::runner::ProcessRunner::locate(None, trimer::runner::Precision::Double, None).expect("evolver is installed");
    let mut solver = TrimerSweep::new(opts(), runner, true);
    let spec = spec_for(&solver, 0.2, 0.04, 8, 0.005);
    sweep::run(&spec, &mut solver, &out).unwrap();
    for r in &solver.log {
        eprintln!("{r:?}");
    }
    let all = rows(&spec, &out);
    let ev = all.last().unwrap();
    eprintln!("event: {:?} at {:?}..{:?}: {}", ev.decay, ev.refined_stable, ev.refined_failed, ev.reason);
    assert_eq!(ev.kind, RowKind::Event);
    let hs: Vec<f64> = solver.log.iter().filter(|r| r.failure.is_empty()).filter_map(|r| r.h).collect();
    assert!(hs.windows(2).all(|w| w[1] <= w[0] + 1e-3), "{hs:?}");
}
