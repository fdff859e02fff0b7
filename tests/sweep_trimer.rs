//! Evolver sweeps of the trimer (`trimer::sweep::trimer`): warm restarts from
//! the previous point's stored level-0 dump, resume after a crash and
//! failures as events on a small recorded real sweep (default suite); the
//! control flow around failing or unstable jobs (the cold retry of a failed
//! warm start, the groomed redo of an aborted or unstable Newton-first
//! level, gap sweeps) against a fake evolver; and a real volume sweep down
//! to the end of the trimer branch (`#[ignore]`d).
//!
//! The recording `tests/data/sweep_trimer/v_s0.1/` holds the jobs of the
//! first two points of the CLI sweep (quarter model, theta0 = 5 deg,
//! s12 = 0.1, levels 0-1) `trimer sweep --engine evolver --morphology
//! trimer --param volume --from 0.2 --to 0.19 --steps 2 --gaps 0.1,0,0
//! --max-refinements 1 --keep DIR` (its file is `v_s0.1.csv`; the test
//! sweeps run its first two points, 0.2 cold and 0.195 warm). Datafiles are
//! kept as their FNV-1a hashes, the dumps gzipped. The fake evolver
//! ([`common::FakeEvolver`]) answers the jobs a test scripts with these
//! four real answers: `three` (continuation and level 0 at V = 0.2),
//! `three_L1` (level 1 at 0.2), `three_warm` (level 0 at 0.195 from the
//! 0.2 dump), `three_L1-2` (level 1 at 0.195).

use std::path::{Path, PathBuf};

use trimer::evolver::trimer::datafile::{GAP_STEP, volume_step_targets};
use trimer::evolver::EvolverOptions;
use trimer::evolver::runner::{EvolverJob, EvolverRunner, read_recorded};
use trimer::scene::Morphology;
use trimer::solution::EngineKind;
use trimer::sweep::evolver::Start;
use trimer::sweep::trimer::TrimerSweep;
use trimer::sweep::{self, DecayKind, Direction, Format, HintStore, Param, Row, RowKind, SweepSpec};

mod common;
use common::ContentReplay as Replay;
use common::{FakeEvolver, Reply};

fn recording() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/sweep_trimer/v_s0.1")
}

fn opts() -> EvolverOptions {
    EvolverOptions { max_refinements: 1, ..Default::default() }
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

/// The first two points of the recorded warm sweep: V = 0.2 (cold), 0.195
/// (warm; bisection tolerance as the CLI's default).
fn recorded_spec<R: EvolverRunner>(solver: &TrimerSweep<R>) -> SweepSpec {
    spec_for(solver, 0.2, 0.195, 1, SweepSpec::default_tol(0.2, 0.19))
}

/// Whether a job continues from the recorded level-0 dump at V = 0.2 (the
/// first point's; the other level-0 dump of the recording is at 0.195).
fn from_v02_dump(job: &EvolverJob) -> bool {
    static DUMP: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    *DUMP.get_or_init(|| read_recorded(&recording().join("three/three_L0.dmp")).unwrap()) == job.datafile
}

/// The fake evolver's answer to job `k` of a sweep 0.2 -> 0.195 when every
/// job succeeds: the real answer of the point the job belongs to. The first
/// job is the cold start at 0.2; any later level-0 job (warm, with fine
/// volume steps, or a cold retry) is at 0.195; a level-1 job (Newton-first
/// or groomed first) belongs to the point whose level-0 dump it loads.
fn answer(k: usize, job: &EvolverJob) -> Reply {
    match job.name.as_str() {
        "three" if k == 0 => Reply::Recorded("three"),
        "three" | "three_groomed" | "three_warm" | "three_warm_fine" => Reply::Recorded("three_warm"),
        _ if from_v02_dump(job) => Reply::Recorded("three_L1"),
        _ => Reply::Recorded("three_L1-2"),
    }
}

fn rows(spec: &SweepSpec, path: &Path) -> Vec<Row> {
    sweep::read_rows(path, spec).unwrap()
}

fn names(jobs: &[trimer::evolver::runner::EvolverJob]) -> Vec<String> {
    jobs.iter().map(|j| j.name.clone()).collect()
}

/// The second point restarts from the first point's stored level-0 dump:
/// the script takes the target volume down by the driver's Newton volume
/// steps (`vstep`, at most 0.005 and 2 % of V) and converges level 0, then
/// level 1 is refined from it as in a cold run. The rows are those of the
/// recorded CLI sweep; the physics: F13 near 6 (the paper: about 6 at
/// V = 0.2), as the volume falls the lamella thins, the pressure falls, F12
/// falls and F13 rises; the claimed errors are small, every point stable.
#[test]
fn trimer_sweep_restarts_from_the_previous_points_dump() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v.csv");
    let mut solver = TrimerSweep::new(opts(), Replay::new(&recording()), true);
    let spec = recorded_spec(&solver);
    let s = sweep::run(&spec, &mut solver, &out).unwrap();
    assert_eq!((s.new_rows, s.solver_calls), (2, 2));
    let issued = solver.runner.issued();
    assert_eq!(names(&issued), ["three", "three_L1", "three_warm", "three_L1"]);
    assert_eq!(solver.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::Warm]);
    let all = rows(&spec, &out);
    assert!(all.iter().all(|r| r.kind == RowKind::Point && r.morphology == Morphology::Trimer));
    // the warm job loads the previous row's stored level-0 dump
    let stored = std::fs::read_to_string(HintStore::new(&out, 0).dir().join("0.dmp")).unwrap();
    assert_eq!(issued[2].datafile, stored, "the warm job does not load row 0's dump");
    assert!(all[0].warm.starts_with("dump=0.dmp level=0 "), "{}", all[0].warm);
    // 0.2 -> 0.195: the driver's Newton volume steps (of the quarter model's
    // volume; at most 2 % of V: 0.196, 0.195), no bare volume move, then
    // level 0 converged and dumped
    let warm_job = &issued[2];
    let nv = volume_step_targets(0.2, 0.195).len();
    assert_eq!(nv, 2);
    assert_eq!(warm_job.script.matches("; vstep(").count(), nv);
    assert!(warm_job.script.contains(&format!("stage := 302; vstep({});", trimer::evolver::template::fmt_num(0.195 / 4.0))));
    assert!(!warm_job.script.contains("body[1].target := 0"), "a volume move outside vstep");
    assert!(warm_job.script.contains("level := 0; max_cycles := 1; converge_level(); checks(); level_out(); dump \"three_L0.dmp\";"));
    assert_eq!(warm_job.outputs, ["three_L0.dmp"]);
    // the same bytes as the CLI's recorded file (its column header and first two rows) after the spec line
    let cli = std::fs::read_to_string(recording().parent().unwrap().join("v_s0.1.csv")).unwrap();
    let mine = std::fs::read_to_string(&out).unwrap();
    assert_eq!(mine.lines().skip(1).collect::<Vec<_>>(), cli.lines().skip(1).take(3).collect::<Vec<_>>());
    // physics
    for r in &solver.log {
        let f13 = r.f13.unwrap();
        assert!((5.5..6.5).contains(&f13), "F13 {f13}");
        assert!(r.error_estimate.unwrap() < 1e-2 && r.stable == Some(true), "{r:?}");
        assert!(r.f12.unwrap() > 0.0 && r.pressure.unwrap() < 0.0);
    }
    for w in solver.log.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(b.h.unwrap() < a.h.unwrap(), "the lamella thins as V falls: {:?} -> {:?}", a.h, b.h);
        assert!(b.pressure.unwrap() < a.pressure.unwrap() && b.f12.unwrap() < a.f12.unwrap() && b.f13.unwrap() > a.f13.unwrap(), "{a:?} -> {b:?}");
    }
}

/// A warm point whose Newton-first level 1 aborts in evolver (as recorded
/// at V = 0.19: `free(): corrupted unsorted chunks`, signal 6) is redone
/// from the same level-0 dump grooming first (`three_L1_groomed`), and the
/// point is the groomed level's. Fake evolver: the warm level 1 fails, its
/// groomed redo gets the real level-1 answer at 0.195.
#[test]
fn an_aborted_newton_first_level_is_redone_grooming_first_in_a_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let fake = FakeEvolver::new(&recording(), |k, job| match job.name.as_str() {
        "three_L1" if k == 3 => Reply::Failed("evolver was killed by signal 6 (SIGABRT)"),
        _ => answer(k, job),
    });
    let mut solver = TrimerSweep::new(opts(), fake, true);
    let spec = recorded_spec(&solver);
    sweep::run(&spec, &mut solver, &dir.path().join("v.csv")).unwrap();
    let issued = solver.runner.issued();
    assert_eq!(names(&issued), ["three", "three_L1", "three_warm", "three_L1", "three_L1_groomed"]);
    // the redo loads the level-0 dump the Newton-first job loaded
    assert_eq!(issued[4].datafile, issued[3].datafile);
    assert_ne!(issued[4].script, issued[3].script);
    assert_eq!(solver.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::Warm]);
    assert!(solver.log.iter().all(|r| r.failure.is_empty() && r.stable == Some(true)), "{:?}", solver.log);
    // the point is the groomed level's answer: that of the real sweep
    let mut real = TrimerSweep::new(opts(), Replay::new(&recording()), true);
    sweep::run(&spec, &mut real, &dir.path().join("real.csv")).unwrap();
    assert_eq!((solver.log[1].f12, solver.log[1].f13, solver.log[1].h), (real.log[1].f12, real.log[1].f13, real.log[1].h));
    // every level 1 at 0.195 failing (Newton-first and groomed first, warm,
    // warm with fine steps and cold): the point is a solver failure, not physics
    let fake = FakeEvolver::new(&recording(), |k, job| match job.name.as_str() {
        "three_L1" | "three_L1_groomed" if !from_v02_dump(job) => Reply::Failed("evolver was killed by signal 6 (SIGABRT)"),
        _ => answer(k, job),
    });
    let mut solver = TrimerSweep::new(opts(), fake, true);
    let path = dir.path().join("both.csv");
    // no bisection: the bracket is the grid step
    let spec = spec_for(&solver, 0.2, 0.195, 1, 0.05);
    sweep::run(&spec, &mut solver, &path).unwrap();
    assert_eq!(names(&solver.runner.issued())[2..], ["three_warm", "three_L1", "three_L1_groomed", "three_warm_fine", "three_L1", "three_L1_groomed", "three", "three_L1", "three_L1_groomed"]);
    let all = rows(&spec, &path);
    assert_eq!((all[1].kind, all[1].decay), (RowKind::Event, Some(DecayKind::SolverFailed)), "{}", all[1].reason);
    assert!(all[1].reason.contains("grooming first"), "{}", all[1].reason);
    assert_eq!((all[1].last_stable, all[1].first_failed), (Some(0.2), Some(0.195)));
}

/// A warm start that fails is retried warm with fine volume steps, then
/// cold, and the point is the cold point. Fake evolver: the two warm jobs
/// fail, the cold retry gets the real answers at 0.195.
#[test]
fn a_failed_warm_start_is_retried_cold() {
    let dir = tempfile::tempdir().unwrap();
    let fake = FakeEvolver::new(&recording(), |k, job| match job.name.as_str() {
        "three_warm" | "three_warm_fine" => Reply::Failed("scripted warm failure"),
        _ => answer(k, job),
    });
    let mut solver = TrimerSweep::new(opts(), fake, true);
    let spec = spec_for(&solver, 0.2, 0.195, 1, 0.05);
    let path = dir.path().join("fallback.csv");
    sweep::run(&spec, &mut solver, &path).unwrap();
    assert_eq!(solver.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::WarmThenCold]);
    let issued = solver.runner.issued();
    assert_eq!(names(&issued), ["three", "three_L1", "three_warm", "three_warm_fine", "three", "three_L1"]);
    assert!(solver.log[1].fine_volume_steps && solver.log[1].coarse_failure.is_none());
    // the fine warm start splits each of the driver's volume steps in 4, from the same dump
    assert_eq!(issued[3].datafile, issued[2].datafile);
    assert_eq!(issued[3].script.matches("; vstep(").count(), 4 * issued[2].script.matches("; vstep(").count());
    // the cold retry starts from a generated datafile, not from the hint
    assert_ne!(issued[4].datafile, issued[2].datafile);
    assert!(issued[4].datafile.starts_with("// trimer: three beads"), "{}", &issued[4].datafile[..80]);
    let all = rows(&spec, &path);
    assert!(all.iter().all(|r| r.kind == RowKind::Point), "{all:?}");
    assert!(solver.log[1].failure.is_empty() && solver.log[1].warm_wall_s.is_some());
    // and it is the point of the cold answer (the real one at 0.195)
    let mut real = TrimerSweep::new(opts(), Replay::new(&recording()), true);
    sweep::run(&spec, &mut real, &dir.path().join("real.csv")).unwrap();
    assert_eq!(solver.log[1].f12, real.log[1].f12);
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
        assert!(starts.iter().all(|s| *s != Start::WarmThenCold), "k = {k}: {starts:?}");
    }
}

/// A point whose warm starts (coarse and fine volume steps) fail and whose
/// cold start fails too (none of the jobs is in the recording) is an event of kind `solver_failed`, not a
/// physical decay, with both reasons, evolver's log tail and the previous
/// point's d and h, bracketed by the last stable point; with warm starts
/// off every point starts cold.
#[test]
fn trimer_sweep_records_failed_points_as_events() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fail.csv");
    let mut solver = TrimerSweep::new(opts(), Replay::new(&recording()), true);
    // the warm jobs are not recorded, nor is any cold first job but row 0's
    solver.runner.jobs.retain(|j| j.name != "three_warm");
    // no bisection: the bracket is the grid step
    let spec = spec_for(&solver, 0.2, 0.195, 1, 0.05);
    sweep::run(&spec, &mut solver, &path).unwrap();
    let all = rows(&spec, &path);
    assert_eq!(all.len(), 2);
    let ev = &all[1];
    assert_eq!((ev.kind, ev.decay), (RowKind::Event, Some(DecayKind::SolverFailed)));
    assert!(ev.reason.contains("warm start: evolver run three_warm failed") && ev.reason.contains("(replay)") && ev.reason.contains("cold start:"), "{}", ev.reason);
    assert!(ev.reason.contains("with each volume step split in 4: evolver run three_warm_fine failed"), "{}", ev.reason);
    assert!(ev.reason.contains("previous point: d 0.95") && ev.reason.contains(", h 0.36"), "{}", ev.reason);
    assert_eq!((ev.last_stable, ev.first_failed), (Some(0.2), Some(0.195)));
    assert_eq!(solver.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::WarmThenCold]);

    // warm starts off (fake evolver, every job answered)
    let mut cold = TrimerSweep::new(opts(), FakeEvolver::new(&recording(), answer), false);
    let spec = spec_for(&cold, 0.2, 0.195, 1, 0.05);
    sweep::run(&spec, &mut cold, &dir.path().join("cold.csv")).unwrap();
    assert_eq!(cold.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::Cold]);
    assert_eq!(names(&cold.runner.issued()), ["three", "three_L1", "three", "three_L1"]);
}

/// A gap sweep restarts warm too: s12 0.1 -> 0.12 at V = 0.2 in the
/// driver's Newton bead steps (`bstep`, eight of 0.0025: the beads moved
/// with the mesh, then settled as a volume step is), from the first point's
/// stored level-0 dump, with no volume step. Fake evolver: the warm job is
/// answered with the real level-0 answer at s12 = 0.1 (what this test
/// checks is the job the sweep issues, not the answer's physics; the
/// physics of a warm gap step is measured by the ignored real sweeps).
#[test]
fn trimer_gap_sweep_restarts_warm() {
    let dir = tempfile::tempdir().unwrap();
    let fake = FakeEvolver::new(&recording(), |k, job| match job.name.as_str() {
        "three_warm" => Reply::Recorded("three"),
        _ => answer(k, job),
    });
    let mut solver = TrimerSweep::new(opts(), fake, true);
    let spec = SweepSpec { param: Param::Gap, from: 0.1, to: 0.12, control: Some(trimer::scene::Control::Volume(0.2)), ..spec_for(&solver, 0.1, 0.12, 1, SweepSpec::default_tol(0.1, 0.12)) };
    let out = dir.path().join("gap.csv");
    sweep::run(&spec, &mut solver, &out).unwrap();
    let issued = solver.runner.issued();
    assert_eq!(names(&issued), ["three", "three_L1", "three_warm", "three_L1"]);
    assert_eq!(solver.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::Warm]);
    let warm_job = &issued[2];
    let stored = std::fs::read_to_string(HintStore::new(&out, 0).dir().join("0.dmp")).unwrap();
    assert_eq!(warm_job.datafile, stored, "the warm job does not load row 0's dump");
    assert_eq!(warm_job.script.matches("; bstep();").count(), (0.02 / GAP_STEP).round() as usize);
    assert!(!warm_job.script.contains("gstep"));
    assert_eq!(warm_job.script.matches("; vstep(").count(), 0, "the volume does not move");
    let all = rows(&spec, &out);
    assert!(all.iter().all(|r| r.kind == RowKind::Point), "{all:?}");
    assert!((solver.log[1].gaps[0] - 0.12).abs() < 1e-12 && (solver.log[0].gaps[0] - 0.1).abs() < 1e-12);
}

/// The probe lines of a recorded level-1 log rewritten to an unstable state
/// (Hessian index 1, lowest eigenvalue -34.66, as the Newton-first level 1
/// measured at V = 0.12; the fake evolver's log edit, the surface is unchanged).
fn unstable_probe(log: String) -> String {
    log.lines()
        .map(|l| {
            if l == "TRIMER hessian_index 0" {
                "TRIMER hessian_index 1".to_string()
            } else if l.starts_with("TRIMER ritz_shift ") {
                "TRIMER ritz_shift -40".to_string()
            } else if let Some(rest) = l.strip_prefix("TRIMER eigenvalues ") {
                format!("TRIMER eigenvalues -34.659763396085502 {}", rest.split_whitespace().take(4).collect::<Vec<_>>().join(" "))
            } else if l.starts_with("TRIMER lowest_eigenvalue ") {
                "TRIMER lowest_eigenvalue -34.659763396085502".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The saddle's energy excess over the groomed minimum, as measured at
/// V = 0.12 (E -1.4608594 Newton-first against -1.4608725 groomed first).
const SADDLE_EXCESS: f64 = 1.31e-5;

/// A recorded level-1 log made the saddle's: [`unstable_probe`] and the
/// level's energy raised by [`SADDLE_EXCESS`], so that a result built on
/// the Newton-first level differs from one built on the groomed redo.
fn saddle(log: String) -> String {
    unstable_probe(log)
        .lines()
        .map(|l| match l.strip_prefix("TRIMER level 1 ") {
            Some(rest) => {
                let (e, tail) = rest.split_once(' ').unwrap();
                format!("TRIMER level 1 {:?} {tail}", e.parse::<f64>().unwrap() + SADDLE_EXCESS)
            }
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The fake evolver's scene of the regroom tests: every job answered as in
/// [`answer`], but the V = 0.2 Newton-first level 1 (`three_L1`, job 1)
/// converged to a saddle ([`saddle`]); its groomed redo (`three_L1_groomed`)
/// gets the real level-1 answer, or fails when `redo_fails`.
fn newton_first_saddle(redo_fails: bool) -> FakeEvolver {
    let mut fake = FakeEvolver::new(&recording(), move |k, job| match job.name.as_str() {
        "three_L1_groomed" if redo_fails => Reply::Failed("the groomed redo is not in the recording (fake evolver)"),
        _ => answer(k, job),
    });
    fake.edit = Box::new(|k, name, log| if k == 1 && name == "three_L1" { saddle(log) } else { log });
    fake
}

/// The driver (`trimer solve`) does not trust an unstable verdict on a level
/// converged Newton-first: `driver::three::regroom_unstable` redoes it from
/// the previous level's dump grooming first with the probe (Newton converges
/// to saddles too: at V = 0.12, s12 = 0.1 level 1 did, lowest eigenvalue
/// -34.66 Newton-first against 25.57 groomed first). Here (fake evolver)
/// the reference scene's Newton-first level 1 is a saddle ([`saddle`]); the
/// groomed redo gets the real level-1 answer: the result is stable with the
/// groomed level's numbers (those of the plain real run, not the saddle's
/// energy) and the level says it was redone and why. A failed redo keeps
/// the Newton-first level, its verdict and its energy.
#[test]
fn the_driver_redoes_an_unstable_newton_first_level_grooming_first() {
    let sc = trimer::Scene::three_beads(trimer::Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, trimer::Control::Volume(0.2), Morphology::Trimer).unwrap();
    let replay = newton_first_saddle(false);
    let sol = trimer::evolver::trimer::solve(&sc, &opts(), &replay).unwrap();
    assert_eq!(names(&replay.issued()), ["three", "three_L1", "three_L1_groomed"]);
    let det = sol.details.trimer().expect("trimer details");
    let v = det.stability.verdict.as_ref().expect("probed");
    assert!(v.stable, "{:?}", det.stability);
    assert!(v.lowest_eigenvalue > 20.0);
    let l1 = &det.levels[1];
    assert!(l1.groomed_first);
    assert_eq!(l1.newton_first_unstable_lowest_eigenvalue, Some(-34.659_763_396_085_5));
    assert!(l1.newton_first_error.as_deref().unwrap().contains("converged to an unstable state (Hessian index 1, lowest eigenvalue -3.4660e1"), "{l1:?}");
    assert!(det.levels[0].newton_first_unstable_lowest_eigenvalue.is_none());
    // the plain run: Newton-first level 1, stable, no redo
    let plain_runner = Replay::new(&recording());
    let plain = trimer::evolver::trimer::solve(&sc, &opts(), &plain_runner).unwrap();
    assert_eq!(names(&plain_runner.issued()), ["three", "three_L1"]);
    assert_eq!((sol.f12, sol.f13, sol.energy), (plain.f12, plain.f13, plain.energy), "the result is not the groomed level's");
    // a failed redo keeps the Newton-first level and its verdict, and says why
    let broken = newton_first_saddle(true);
    let sol = trimer::evolver::trimer::solve(&sc, &opts(), &broken).unwrap();
    assert_eq!(names(&broken.issued()), ["three", "three_L1", "three_L1_groomed"]);
    assert!(sol.energy > plain.energy, "the saddle's energy is kept: {} vs {}", sol.energy, plain.energy);
    assert_eq!(sol.details.stable(), Some(false));
    let l1 = &sol.details.trimer().unwrap().levels[1];
    assert!(l1.regroom_error.as_deref().unwrap().contains("not in the recording"), "{l1:?}");
    assert!(!l1.groomed_first);
}

/// In a sweep the driver's redo stands in for the Newton-first level: the
/// V = 0.2 point (its level 1 made unstable by the log edit) is a stable
/// point with the Newton-first eigenvalue on record, and the next point
/// restarts warm from its (unchanged) level-0 dump. When the groomed redo
/// is unstable too (its log edited as well), the instability is the
/// point's verdict: an event (`morphology_changed`: no previous point to
/// say burst or de-coalescence), not a solver failure.
#[test]
fn an_unstable_newton_first_level_is_redone_grooming_first() {
    let dir = tempfile::tempdir().unwrap();
    let mut solver = TrimerSweep::new(opts(), newton_first_saddle(false), true);
    let spec = spec_for(&solver, 0.2, 0.195, 1, 0.05);
    let path = dir.path().join("regroom.csv");
    sweep::run(&spec, &mut solver, &path).unwrap();
    assert_eq!(names(&solver.runner.issued()), ["three", "three_L1", "three_L1_groomed", "three_warm", "three_L1"]);
    let all = rows(&spec, &path);
    assert!(all.iter().all(|r| r.kind == RowKind::Point), "{all:?}");
    let r = &solver.log[0];
    assert_eq!((r.start, r.stable), (Start::Cold, Some(true)));
    assert_eq!(r.newton_first_unstable, [-34.659_763_396_085_5]);
    assert!(r.lowest_eigenvalue.unwrap() > 20.0, "{r:?}");
    assert!(solver.log[1].newton_first_unstable.is_empty() && solver.log[1].start == Start::Warm);
    // the point is the groomed level's (the plain real sweep's point), and
    // the warm point after it restarts from the same level-0 dump
    let mut plain = TrimerSweep::new(opts(), Replay::new(&recording()), true);
    sweep::run(&spec, &mut plain, &dir.path().join("plain.csv")).unwrap();
    let p = &plain.log[0];
    assert!(p.newton_first_unstable.is_empty());
    assert_eq!((r.f12, r.f13, r.pressure, r.h), (p.f12, p.f13, p.pressure, p.h), "{r:?} vs {p:?}");
    assert_eq!(solver.runner.issued()[3].datafile, plain.runner.issued()[2].datafile, "the redo changed the level-0 hint");
    assert_eq!(solver.log[1].f12, plain.log[1].f12);

    // both unstable: a decay event
    let mut replay = FakeEvolver::new(&recording(), answer);
    replay.edit = Box::new(|k, name, log| if (k == 1 && name == "three_L1") || name == "three_L1_groomed" { unstable_probe(log) } else { log });
    let mut solver = TrimerSweep::new(opts(), replay, true);
    let path = dir.path().join("unstable.csv");
    sweep::run(&spec, &mut solver, &path).unwrap();
    let all = rows(&spec, &path);
    let ev = &all[0];
    assert_eq!((ev.kind, ev.decay), (RowKind::Event, Some(DecayKind::MorphologyChanged)), "{}", ev.reason);
    assert!(ev.reason.contains("unstable at fixed V (Hessian index 1, lowest eigenvalue -3.4660e1, level 1"), "{}", ev.reason);
    assert_eq!(solver.log[0].newton_first_unstable, [-34.659_763_396_085_5]);
    assert_eq!(names(&solver.runner.issued())[..3], ["three", "three_L1", "three_L1_groomed"]);
}

/// The real volume sweep at s12 = 0.1 (levels 0-1, warm restarts) from
/// V = 0.2 down in steps of 0.01 towards 0.08, bisected to 0.0025 where it
/// ends (the paper, Fig. 6: for s12 below about 0.125 the branch ends in a
/// burst as the lamella thickness h -> 0). Prints each point and the event.
/// Asserts what was measured (README, trimer-sweep section): every grid
/// point from 0.2 down to 0.12 is a stable trimer, with h
/// falling and F12 falling along the branch, h(0.12) about 0.107; the sweep
/// ends in an event below 0.12; an end called a burst has a thin lamella
/// before it, and an end where evolver failed is `solver_failed`, never a
/// physical decay. Measured on the merged code (547 s): stable points down
/// to V = 0.1, the burst bisected to (0.1, 0.0975) at h = 0.0164 < 0.02; the
/// grid point 0.09 is the driver's burst (the lamella crossed z = 0 between
/// V = 0.0941 and 0.0922 in the level-0 Newton steps). About 9 minutes on
/// the shared machine.
#[test]
#[ignore]
fn real_trimer_volume_sweep_finds_the_end_of_the_branch() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v.csv");
    let runner = trimer::evolver::runner::ProcessRunner::locate(None, trimer::evolver::runner::Precision::Double, None).expect("evolver is installed");
    let mut solver = TrimerSweep::new(opts(), runner, true);
    let spec = spec_for(&solver, 0.2, 0.08, 12, 0.0025);
    sweep::run(&spec, &mut solver, &out).unwrap();
    for r in &solver.log {
        eprintln!("{r:?}");
    }
    let all = rows(&spec, &out);
    let ev = all.last().unwrap();
    eprintln!("event: {:?} at {:?}..{:?}: {}", ev.decay, ev.refined_stable, ev.refined_failed, ev.reason);
    assert_eq!(ev.kind, RowKind::Event);
    let points: Vec<&Row> = all.iter().filter(|r| r.kind == RowKind::Point).collect();
    let vs: Vec<f64> = points.iter().map(|r| r.param).collect();
    assert!(vs.len() >= 9 && (vs[8] - 0.12).abs() < 1e-9, "the branch must reach V = 0.12 on the grid: {vs:?}");
    let ok: Vec<&trimer::sweep::trimer::TrimerRecord> = solver.log.iter().filter(|r| r.failure.is_empty()).collect();
    assert!(ok.iter().all(|r| r.stable == Some(true) && r.error_estimate.unwrap() < 2e-3), "{ok:?}");
    let hs: Vec<f64> = ok.iter().map(|r| r.h.unwrap()).collect();
    assert!(hs.windows(2).all(|w| w[1] < w[0]) && ok.windows(2).all(|w| w[1].f12.unwrap() < w[0].f12.unwrap()), "{hs:?}");
    let at012 = ok.iter().find(|r| (r.volume - 0.12).abs() < 1e-9).unwrap();
    assert!((0.09..0.12).contains(&at012.h.unwrap()), "{at012:?}");
    assert!(ev.first_failed.unwrap() < 0.12 && ev.refined_stable.unwrap() <= 0.12 + 1e-9, "{ev:?}");
    match ev.decay {
        Some(DecayKind::Burst) => {
            assert!(ok.last().unwrap().h.unwrap() < 0.05, "a burst after h = {:?}", ok.last().unwrap().h);
            assert!(ev.reason.contains("lamella"), "{}", ev.reason);
        }
        Some(DecayKind::SolverFailed) => assert!(ev.reason.contains("cold start:"), "{}", ev.reason),
        k => panic!("unexpected end {k:?}: {}", ev.reason),
    }
}
