//! The dimer in Surface Evolver (issue 4): the paper's dimer window at
//! s12 = 0 by gradient flow and `solve` at V = 0.13 (flow, then Newton
//! levels 0-2 with squeezed vertices merged), real runs (ignored) and
//! replays of recorded runs (the solve's recording stops at level 1).

mod common;

use std::path::PathBuf;

use trimer::evolver::EvolverOptions;
use trimer::evolver::dimer::{DimerOutcome, dimer_flow};
use trimer::evolver::trimer::ThreeSettings;
use trimer::evolver::runner::{EvolverRunner, Precision, ProcessRunner};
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
    check_dimer_window(|v| Box::new(trimer::evolver::runner::ReplayRunner::new(dimer_dir(v)).unwrap()));
}

fn solve_dir() -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/dimer_solve_V0.13")
}

/// The default solve's three levels (levels 0-2, 24405 facets at level 2;
/// the real run of [`acceptance_dimer_solve_newton_levels`], recorded in
/// session 8, table in `trimer::_topic::dimer`): level 2's F13 and the
/// three-level F13 with its claim. The replay's two-level run is checked
/// against them.
const LEVEL2_F13: f64 = 5.108896;
const THREE_LEVEL_F13: (f64, f64) = (5.10905, 6.9e-4);

/// `solve` options with Newton levels 0..=`finest` (the 10 min default
/// timeout is too short for the real run on a loaded machine: about 5 min
/// of CPU for three levels).
fn solve_opts(finest: u32) -> EvolverOptions {
    EvolverOptions { max_refinements: finest, timeout: std::time::Duration::from_secs(2400), ..EvolverOptions::default() }
}

/// What `solve --morphology dimer` must show at V = 0.13 with Newton levels
/// 0..=`finest` (1: the replay's recording, 2: the default): the level-0
/// flow stationary, then Newton levels 0, 1(, 2) (1536, 6144(, 24576)
/// facets in the quarter before merging) each a discrete equilibrium
/// (Newton to h_tol) of a dimer with an open neck, no free vertex inside a
/// bead, index 0 (quarter-symmetric modes); free vertices merged into the
/// receding contact line at level 0 (without that Newton diverges); the
/// finest level passes the trimer's confirming bar, so `converged`.
/// Physics: F13 = F23 > 0, the energy falls with refinement, the level
/// changes of F13 shrink with refinement (with two levels: level 1 -> 2 of
/// the three-level run, [`LEVEL2_F13`], against the replay's 0 -> 1), the
/// error claim covers at least the extrapolation's own correction, the
/// independent contact-line route, extrapolated, agrees with the virtual
/// work within the two claims, and (two levels) the two-level F13 agrees
/// with the three-level one ([`THREE_LEVEL_F13`]) within the two claims.
fn check_dimer_solve(runner: &dyn EvolverRunner, finest: u32) {
    let sol = trimer::evolver::solve(&dimer_scene(0.13), &solve_opts(finest), runner).unwrap();
    eprintln!("{}", serde_json::to_string(&sol).unwrap());
    assert_eq!(sol.morphology, Morphology::Dimer);
    assert!(sol.converged, "{:?}", sol.termination);
    assert_eq!(sol.refinements, Some(finest));
    let facets = sol.facets.unwrap();
    let quarter = 1536 * 4usize.pow(finest);
    assert!(facets <= quarter && facets as f64 > 0.975 * quarter as f64, "facets {facets} (merges remove a few of {quarter})");
    assert_eq!(serde_json::from_str::<trimer::Solution>(&trimer::report::json(&sol)).unwrap(), sol, "the JSON reads back");
    let det = sol.details.dimer().expect("dimer details");
    assert_eq!(det.stability.stable(), Some(true));
    assert_eq!(det.dimer_outcome, trimer::evolver::dimer::DimerOutcome::Stationary);
    assert!((sol.volume - 0.13).abs() < 1e-12);
    let levels = &det.levels;
    assert_eq!(levels.len(), finest as usize + 1);
    for (k, l) in levels.iter().enumerate() {
        assert_eq!(l.level as usize, k, "{l:?}");
        assert_eq!(l.probe.hessian_index, Some(0), "{l:?}");
        assert!(l.probe.lowest_eigenvalue.unwrap() > 0.0, "{l:?}");
        assert!(l.newton_last_de <= 4e-12, "{l:?}");
        assert!(l.min_clearance >= 0.0, "{l:?}");
        assert!((l.volume - 0.13).abs() < 1e-8, "{l:?}");
        let d = l.d.unwrap();
        assert!(d > 0.01 && d < 0.5, "d {d}");
        let z = l.neck_z;
        assert!(z > 0.1, "the neck closed: z {z}");
    }
    assert!(levels[0].merges > 0, "level 0 merged nothing: {:?}", levels[0]);
    assert!(levels[finest as usize].confirmed);
    // The energy falls with refinement (a finer mesh approximates the minimum from above).
    let e: Vec<f64> = levels.iter().map(|l| l.energy).collect();
    assert!(e.windows(2).all(|w| w[0] > w[1]), "E by level {e:?}");
    // Mirror symmetry: F13 = F23; beads 1, 2 touch bead 3 through the liquid, so F13 > 0.
    let (f13, f23) = (sol.f13.unwrap(), sol.f23.unwrap());
    assert!((f13 - f23).abs() < 1e-9 * f13.abs(), "F13 {f13} F23 {f23}");
    assert!(f13 > 0.0, "F13 {f13}");
    let f: Vec<f64> = levels.iter().map(|l| l.f13.unwrap()).collect();
    // The level changes of F13 shrink (two levels: the next change is the three-level run's).
    let next = if finest == 1 { LEVEL2_F13 } else { f[2] };
    assert!((next - f[1]).abs() < (f[1] - f[0]).abs(), "F13 by level {f:?}, then {next}");
    // The claim covers at least the extrapolation's correction of the finest level.
    let last = f[finest as usize];
    let scale = f13.abs().max(sol.f12.abs());
    assert!(sol.error_estimate * scale >= (f13 - last).abs() * (1.0 - 1e-12), "error {} vs correction {}", sol.error_estimate, f13 - last);
    // Per pair (ForceScale::EachPair): F13's own bar is small; the dry-gap
    // F12 (~0.03) is held to 1% of F13 as its floor, so its relative bar,
    // and with it error_estimate (the largest pair's), is larger (~1e-2).
    let f13_bar = sol.errors.f13.unwrap();
    assert!(f13_bar < 2e-3, "F13 error {f13_bar}");
    let f12_bar = sol.errors.f12.unwrap();
    assert!((sol.error_estimate - f12_bar.max(f13_bar)).abs() <= 1e-12, "error_estimate {} is not the largest pair bar ({f12_bar}, {f13_bar})", sol.error_estimate);
    // The bar is F12's absolute error over the floor (1% of the largest pair force, F13 here).
    assert!((f12_bar * 0.01 * f13 - det.f12_error).abs() <= 1e-9, "F12 bar {f12_bar} vs absolute error {}", det.f12_error);
    // Two routes: the contact-line F13, extrapolated, within both claims of the virtual work.
    let (fc, fc_err, f13_err) = (det.f13_contact, det.f13_contact_error, det.f13_error);
    assert!((fc - f13).abs() <= fc_err + f13_err, "F13 contact {fc} +- {fc_err} vs virtual work {f13} +- {f13_err}");
    if finest == 1 {
        // Two levels measure no ratio (the trimer's bracket is assumed); the
        // estimate agrees with the three-level run's within both claims.
        assert!(!det.ratio.measured, "{:?}", det.ratio);
        let (f3, e3) = THREE_LEVEL_F13;
        assert!((f13 - f3).abs() <= f13_err + e3, "two-level F13 {f13} +- {f13_err} vs three-level {f3} +- {e3}");
    }
}

/// The real default solve (flow and three Newton levels; about 5 min CPU,
/// longer on the shared machine). Not recorded: the replay holds levels
/// 0-1 only ([`acceptance_dimer_solve_two_levels`]; level 2's dump alone
/// was 1.4 MB).
#[test]
#[ignore]
fn acceptance_dimer_solve_newton_levels() {
    let runner = ProcessRunner::locate(None, Precision::Double, None).expect("evolver installed");
    check_dimer_solve(&runner, 2);
}

/// The real solve stopped at level 1 (`--max-refinements 1`; about 2 min
/// CPU, 14 min wall at load 10). With TRIMER_RECORD=1 the run is kept under
/// tests/data/three/dimer_solve_V0.13 for the replay (then gzip its files
/// above 4 KiB, tests/data/README.md); the CLI equivalent is `trimer solve
/// --engine evolver --morphology dimer --gaps 0,0,0 --volume 0.13
/// --max-refinements 1 --timeout 3000 --keep DIR`. Re-recorded in session
/// 9: the flow and level 0-1 dumps came out byte-identical to the
/// three-level run's.
#[test]
#[ignore]
fn acceptance_dimer_solve_two_levels() {
    let keep = std::env::var_os("TRIMER_RECORD").is_some().then(solve_dir);
    let runner = ProcessRunner::locate(None, Precision::Double, keep).expect("evolver installed");
    check_dimer_solve(&runner, 1);
}

/// `solve --morphology dimer --max-refinements 1` on the recorded V = 0.13
/// run (default suite).
#[test]
fn dimer_solve_replay() {
    check_dimer_solve(&trimer::evolver::runner::ReplayRunner::new(solve_dir()).unwrap(), 1);
}

/// The replays above are only meaningful if the recordings are of the jobs
/// the generator writes today (the replay runner does not compare scripts):
/// the recorded `.fe`/`.cmd` of every dimer fixture equal the generated ones.
#[test]
fn dimer_recordings_are_the_generated_jobs() {
    use trimer::evolver::dimer::{flow_job, solve_job};
    let opts = EvolverOptions::default();
    let mut jobs = Vec::new();
    for (v, _, blocks) in DIMER_WINDOW {
        let scene = dimer_scene(v);
        jobs.push((dimer_dir(v), flow_job(&scene, &opts, &ThreeSettings::for_scene(&scene), blocks, None).unwrap().1));
    }
    jobs.push((solve_dir(), solve_job(&dimer_scene(0.13), &solve_opts(1)).unwrap()));
    for (dir, job) in jobs {
        for (ext, text) in [("fe", &job.datafile), ("cmd", &job.script)] {
            let path = dir.join(&job.name).join(format!("{}.{ext}", job.name));
            let recorded = trimer::evolver::runner::read_recorded(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert!(recorded == *text, "{} is not the generated job (re-record with TRIMER_RECORD=1)", path.display());
        }
    }
}

/// The diagram's dimer sweep on the recorded V = 0.13 solve (levels 0-1): a
/// stable dimer point (no decay), whose diagram trace carries the finest
/// probe's lowest eigenvalue (18.12 at level 1; 17.96 at level 2 in the
/// three-level run) and the neck's distance d from bead 3.
#[test]
fn dimer_sweep_point_replay() {
    use trimer::sweep::SweepSolver;
    let mut sweep = trimer::sweep::dimer::DimerSweep::new(solve_opts(1), trimer::evolver::runner::ReplayRunner::new(solve_dir()).unwrap());
    let scene = dimer_scene(0.13);
    let c = sweep.solve_point(&scene, None).unwrap_or_else(|_| panic!("a stable dimer point"));
    assert_eq!(trimer::sweep::dimer::classify(&c.solution), None);
    let t = trimer::diagram::trace::PointTrace::of(&scene, &c.solution);
    assert!((t.lambda.unwrap() - 18.12).abs() < 0.01 && t.d.unwrap() > 0.0 && t.h.is_none(), "{t:?}");
    assert!(sweep.supports(Morphology::Trimer).is_err());
}

/// The recorded V = 0.13 solve with its log edited, through the real parser
/// and the sweep's classification: (a) the flow's seam made to creep by
/// 5e-3 towards its recorded last position (2.6e-3 over the second half,
/// as session 8's flows at V = 0.1325-0.14 did after 50 blocks): the flow
/// is `Moving`, Newton and the probe are unchanged, so the point is a
/// converged, stable dimer with its eigenvalue (a solver failure before);
/// (b) the same creep with Newton missing h_tol at level 1 (the recording's finest): no verdict, a
/// typed solver failure; (c) the seam past the line of centres 12 (the
/// flow's snap-in): the pop-out into a trimer, whatever Newton did after;
/// at the CLI that is `DimerDecays` (exit 3, no such solution), where (b)
/// stays a solver failure (exit 4).
#[test]
fn a_creeping_flow_before_a_converged_newton_is_a_stable_dimer_point() {
    use trimer::evolver::dimer::DimerState;
    use trimer::sweep::DecayKind;
    use trimer::sweep::dimer::classify;
    fn seams(log: &str, f: impl Fn(usize, usize, f64) -> f64) -> String {
        let n = log.lines().filter(|l| l.starts_with("TRIMER seam ")).count();
        let mut k = 0;
        let mut out: Vec<String> = Vec::new();
        for l in log.lines() {
            match l.strip_prefix("TRIMER seam ") {
                Some(y) => {
                    out.push(format!("TRIMER seam {}", f(k, n, y.trim().parse().unwrap())));
                    k += 1;
                }
                None => out.push(l.to_string()),
            }
        }
        out.join("\n") + "\n"
    }
    let creep = |log: String| {
        let last: f64 = log.lines().rev().find_map(|l| l.strip_prefix("TRIMER seam ")).unwrap().trim().parse().unwrap();
        seams(&log, |k, n, _| last - 5e-3 * (1.0 - k as f64 / (n - 1) as f64))
    };
    let newton_fails_at_1 = |log: String| {
        log.lines()
            .map(|l| match l.strip_prefix("TRIMER dlevel 1 ") {
                Some(rest) => {
                    let mut w: Vec<&str> = rest.split_whitespace().collect();
                    w[11] = "1"; // hcap
                    format!("TRIMER dlevel 1 {}\nTRIMER newton_fail 1", w.join(" "))
                }
                None => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    };
    let opts = solve_opts(1);
    let solve = |edit: common::LogEdit| {
        let mut fake = common::FakeEvolver::new(&solve_dir(), |_, _| common::Reply::Recorded("dimer_solve"));
        fake.edit = edit;
        trimer::evolver::solve(&dimer_scene(0.13), &opts, &fake).unwrap()
    };
    // (a)
    let sol = solve(Box::new(move |_, _, log| creep(log)));
    let det = sol.details.dimer().unwrap();
    assert_eq!((det.dimer_outcome, det.state), (DimerOutcome::Moving, DimerState::Dimer));
    assert!(sol.converged && sol.morphology == Morphology::Dimer, "{:?}", sol.termination);
    assert_eq!(classify(&sol), None, "a stable dimer point");
    assert!((det.stability.verdict.as_ref().unwrap().lowest_eigenvalue - 18.12).abs() < 0.01);
    // (b)
    let sol = solve(Box::new(move |_, _, log| newton_fails_at_1(creep(log))));
    let det = sol.details.dimer().unwrap();
    assert_eq!((det.state, det.newton_failed_at), (DimerState::NotConverged, Some(1)));
    assert!(!sol.converged);
    let (kind, reason) = classify(&sol).unwrap();
    assert_eq!(kind, DecayKind::SolverFailed, "{reason}");
    assert!(reason.contains("flow still moving"), "{reason}");
    // (c)
    let sol = solve(Box::new(|_, _, log| seams(&log, |_, _, _| -0.05)));
    let det = sol.details.dimer().unwrap();
    assert_eq!((det.dimer_outcome, det.state), (DimerOutcome::SnapIn, DimerState::ThroatFilled));
    assert_eq!(classify(&sol).map(|c| c.0), Some(DecayKind::PopOut));
    assert_eq!(sol.morphology, Morphology::Other);
    // at the CLI: no such solution (exit 3), the kind and state the rust
    // dimer start's flow ends with, the decayed numbers kept in `solution`
    let e = sol.unconverged().expect("a decayed dimer is no result");
    assert!(matches!(e, trimer::TrimerError::DimerDecays { state: DimerState::ThroatFilled, solution: Some(_), .. }), "{e:?}");
    assert_eq!(e.class().exit_code(), 3);
    let j = e.to_json();
    assert_eq!((j["error"]["kind"].as_str(), j["error"]["state"].as_str(), j["error"]["solution"]["morphology"].as_str()), (Some("dimer_decays"), Some("throat_filled"), Some("other")), "{j}");
    // (b) stays a solver failure (exit 4): Newton, not the dimer, failed
    let sol = solve(Box::new(move |_, _, log| newton_fails_at_1(creep(log))));
    assert_eq!(sol.unconverged().map(|e| e.class().exit_code()), Some(4));
}

// --- Warm starts of the dimer sweep ---

/// A dimer point's F13, P, E and the finest probe's lowest eigenvalue,
/// each as (value, claimed bar, level-0 -> level-1 change); the probe has
/// no bar of its own (0).
struct Compared {
    f13: (f64, f64, f64),
    p: (f64, f64, f64),
    e: (f64, f64, f64),
    lambda: (f64, f64, f64),
}

fn compared(sol: &trimer::solution::Solution) -> Compared {
    let d = sol.details.dimer().expect("dimer details");
    let lam = d.stability.verdict.as_ref().expect("probed").lowest_eigenvalue;
    let (l0, l1) = (d.levels.first().expect("level 0"), d.levels.last().expect("level 1"));
    let change = |f: &dyn Fn(&trimer::solution::details::DimerLevelRow) -> f64| (f(l1) - f(l0)).abs();
    Compared {
        f13: (sol.f13.unwrap(), sol.errors.f13.unwrap(), change(&|l| l.f13.unwrap_or(f64::NAN))),
        p: (sol.pressure, sol.errors.pressure.unwrap(), change(&|l| l.pressure)),
        e: (sol.energy, d.energy_error, change(&|l| l.energy)),
        lambda: (lam, 0.0, change(&|l| l.probe.lowest_eigenvalue.unwrap_or(f64::NAN))),
    }
}

/// Warm against cold dimer points at s12 = 0, levels 0-1, real evolver
/// (about 8 min of evolver CPU; 3000 s per job allowed; `TRIMER_REPLAY=DIR`
/// replays a run kept with `TRIMER_KEEP=DIR` instead): V = 0.13 cold, then
/// 0.135 and 0.14 each warm from the previous point's flow state, then both
/// cold for the reference. The warm path must be taken (no fallback). What
/// holds, measured in session 10 (the numbers in `trimer::sweep::dimer`'s
/// module doc): the warm points are the same dimers, F13, P and the lowest
/// eigenvalue within the cold point's level-0 -> level-1 change (its
/// discretisation step), and their energy is not above the cold one's
/// (within the bars: the warm mesh is the better relaxed one). What does
/// not: F13 differs by 1.7 and 4.5 times the combined claimed bars, P by
/// 0.4 and 2.2 times (the level-1 bars miss the spread between meshes of
/// different flow histories); the table prints each difference against
/// the bars, and wall and evolver CPU per point, cold and warm, in one run.
/// Replayed from `/work/runs/warm12/keep` (the cold V = 0.14 job run beside
/// it, added as `dimer_solve-3`): passes.
#[test]
#[ignore]
fn acceptance_dimer_warm_starts_match_cold() {
    use trimer::sweep::SweepSolver;
    use trimer::sweep::dimer::DimerSweep;
    let runner: Box<dyn EvolverRunner> = match std::env::var_os("TRIMER_REPLAY") {
        Some(dir) => Box::new(trimer::evolver::runner::ReplayRunner::new(PathBuf::from(dir)).unwrap()),
        None => Box::new(ProcessRunner::locate(None, Precision::Double, std::env::var_os("TRIMER_KEEP").map(PathBuf::from)).expect("evolver installed")),
    };
    // one runner shared by both sweeps (a replay counts the runs of each job name across them)
    let shared: std::sync::Arc<dyn EvolverRunner> = runner.into();
    let handle = |r: std::sync::Arc<dyn EvolverRunner>| trimer::evolver::runner::FnRunner::new(move |job: &trimer::evolver::runner::EvolverJob| r.run(job));
    let opts = EvolverOptions { max_refinements: 1, timeout: std::time::Duration::from_secs(3000), ..EvolverOptions::default() };
    let mut warm = DimerSweep::new(opts.clone(), handle(shared.clone()));
    let mut cold = DimerSweep { warm: false, ..DimerSweep::new(opts, handle(shared)) };
    let first = warm.solve_point(&dimer_scene(0.13), None).unwrap_or_else(|_| panic!("V 0.13: a stable dimer"));
    let mut hint = first.hint;
    // the warm chain first, then the cold references
    let mut warm_points = Vec::new();
    for v in [0.135, 0.14] {
        let w = warm.solve_point(&dimer_scene(v), Some(&hint)).unwrap_or_else(|_| panic!("V {v} warm: a stable dimer"));
        let wr = warm.log.last().unwrap().clone();
        eprintln!("V {v} warm: {:?} wall {:.1} s CPU {:.1} s, F13 {:.6} P {:.6} E {:.6} lowest {:.4}", wr.start, wr.wall_s, wr.cpu_s, w.solution.f13.unwrap(), w.solution.pressure, w.solution.energy, compared(&w.solution).lambda.0);
        assert_eq!(wr.start, trimer::sweep::evolver::Start::Warm, "V {v}: {:?}", wr.fallback);
        assert_eq!(w.solution.details.dimer().unwrap().sweep.as_ref().unwrap().start, "warm");
        hint = w.hint.clone();
        warm_points.push((v, w, wr));
    }
    let mut failed = Vec::new();
    let mut rows = Vec::new();
    for (v, w, wr) in warm_points {
        let c = cold.solve_point(&dimer_scene(v), None).unwrap_or_else(|_| panic!("V {v} cold: a stable dimer"));
        let cr = cold.log.last().unwrap().clone();
        let (a, b) = (compared(&w.solution), compared(&c.solution));
        for (name, x, y) in [("F13", a.f13, b.f13), ("P", a.p, b.p), ("E", a.e, b.e), ("lowest eigenvalue", a.lambda, b.lambda)] {
            let diff = (x.0 - y.0).abs();
            eprintln!(
                "V {v} {name}: warm {:.6} +- {:.1e}, cold {:.6} +- {:.1e} (level change {:.1e}), difference {:.1e} = {:.1} x the combined bar",
                x.0,
                x.1,
                y.0,
                y.1,
                y.2,
                diff,
                diff / (x.1 + y.1)
            );
            let holds = if name == "E" { x.0 - y.0 <= x.1 + y.1 } else { diff <= y.2 };
            if !holds {
                failed.push(format!("V {v} {name}: warm {x:?} cold {y:?}"));
            }
        }
        rows.push((v, wr, cr));
    }
    let r0 = warm.log.first().unwrap();
    eprintln!("V 0.13 cold: wall {:.1} s, evolver CPU {:.1} s", r0.wall_s, r0.cpu_s);
    for (v, w, c) in &rows {
        eprintln!("V {v}: warm wall {:.1} s CPU {:.1} s; cold wall {:.1} s CPU {:.1} s; warm/cold wall {:.2} CPU {:.2}", w.wall_s, w.cpu_s, c.wall_s, c.cpu_s, w.wall_s / c.wall_s, w.cpu_s / c.cpu_s);
    }
    assert!(failed.is_empty(), "{failed:#?}");
}

/// The recorded V = 0.13 log cut to a warm job's short flow: its last
/// `n` flow blocks (seam and flow records), the rest unchanged.
fn short_flow(log: &str, n: usize) -> String {
    let total = log.lines().filter(|l| l.starts_with("TRIMER seam ")).count();
    let (mut seams, mut flows) = (0, 0);
    let mut out = String::new();
    for l in log.lines() {
        let keep = if l.starts_with("TRIMER seam ") {
            seams += 1;
            seams > total - n
        } else if l.starts_with("TRIMER flow ") {
            flows += 1;
            flows > total - n
        } else {
            true
        };
        if keep {
            out.push_str(l);
            out.push('\n');
        }
    }
    out
}

/// A dimer sweep over the fake evolver answering every job with the
/// recorded V = 0.13 solve (levels 0-1; a warm job's log cut to its short
/// flow, then `edit_warm`), job `k` failing when `fail(k)`.
fn fake_sweep(fail: fn(usize) -> bool, edit_warm: fn(String) -> String) -> trimer::sweep::dimer::DimerSweep<common::FakeEvolver> {
    let mut fake = common::FakeEvolver::new(&solve_dir(), move |k, _| if fail(k) { common::Reply::Failed("killed by signal 6") } else { common::Reply::Recorded("dimer_solve") });
    fake.edit = Box::new(move |_, name, log| if name == "dimer_warm" { edit_warm(short_flow(&log, trimer::evolver::dimer::DIMER_WARM_BLOCKS as usize)) } else { log });
    trimer::sweep::dimer::DimerSweep::new(solve_opts(1), fake)
}

/// The warm path, through the real job builder, parser and classification
/// (fake evolver, the recorded solve as every answer): the point after a
/// converged one runs `dimer_warm` from that point's flow state (the
/// recorded `dimer_flow.dmp` is the job's datafile), moves the target
/// to the new volume (a quarter of it in the quarter model) with a
/// 10-block flow and no continuation stages, and is a stable dimer point
/// marked `warm` from V = 0.13. A hint two grid steps away, or warm starts
/// off, start cold.
#[test]
fn a_dimer_point_after_a_converged_one_starts_warm() {
    use trimer::evolver::template::fmt_num;
    use trimer::sweep::SweepSolver;
    use trimer::sweep::evolver::Start;
    let mut sweep = fake_sweep(|_| false, |log| log);
    let first = sweep.solve_point(&dimer_scene(0.13), None).unwrap_or_else(|_| panic!("stable"));
    let next = sweep.solve_point(&dimer_scene(0.135), Some(&first.hint)).unwrap_or_else(|_| panic!("stable"));
    let jobs = sweep.runner.issued();
    assert_eq!(jobs.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(), ["dimer_solve", "dimer_warm"]);
    let flow = trimer::evolver::runner::read_recorded(&solve_dir().join("dimer_solve/dimer_flow.dmp")).unwrap();
    assert!(jobs[1].datafile == flow, "the warm job loads the previous point's flow state");
    let script = &jobs[1].script;
    assert!(script.contains(&format!("body[1].target := {};", fmt_num(0.135 / 4.0))), "{script}");
    assert!(script.contains("kk < 10;") && !jobs[0].script.contains("kk < 10;") && jobs[0].script.contains("kk < 50;"));
    assert!(!script.contains("stage := 1;") && jobs[0].script.contains("stage := 1;"), "no continuation in the warm job");
    // the same tail as the cold job: flow dump, probes, Newton levels
    let tail = |s: &str| s[s.find("dump \"dimer_flow.dmp\"").unwrap()..].to_string();
    assert_eq!(tail(script), tail(&jobs[0].script));
    assert_eq!(jobs[1].outputs, jobs[0].outputs);
    assert_eq!(sweep.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::Warm]);
    let notes = next.solution.details.dimer().unwrap().sweep.clone().unwrap();
    assert_eq!((notes.start.as_str(), notes.warm_from_volume, notes.warm_fallback), ("warm", Some(0.13), None));
    assert_eq!(trimer::sweep::dimer::classify(&next.solution), None);
    // too far for a warm start, or warm starts off: cold
    let far = sweep.solve_point(&dimer_scene(0.145), Some(&next.hint)).unwrap_or_else(|_| panic!("stable"));
    assert_eq!(far.solution.details.dimer().unwrap().sweep.as_ref().unwrap().start, "cold");
    let mut off = fake_sweep(|_| false, |log| log);
    off.warm = false;
    off.solve_point(&dimer_scene(0.135), Some(&first.hint)).unwrap_or_else(|_| panic!("stable"));
    assert_eq!(off.runner.issued()[0].name, "dimer_solve");
}

/// The fallback: a warm solve that fails (evolver killed) or changes the
/// morphology (the short flow's seam past the line of centres 12: the
/// throat filled, a pop-out) is redone cold; the point is then the cold
/// answer (the recorded solve's numbers, bit for bit) with the typed reason
/// in `details.sweep`. Warm and cold both failing is one solver failure
/// quoting both.
#[test]
fn a_failed_or_decayed_warm_dimer_start_falls_back_to_cold() {
    use trimer::sweep::dimer::WarmFallback;
    use trimer::sweep::evolver::Start;
    use trimer::sweep::{DecayKind, PointFailure, SweepSolver};
    let reference = fake_sweep(|_| false, |log| log).solve_point(&dimer_scene(0.13), None).unwrap_or_else(|_| panic!("stable")).solution;
    fn snap_in(log: String) -> String {
        log.lines().map(|l| if l.starts_with("TRIMER seam ") { "TRIMER seam -0.05".to_string() } else { l.to_string() }).collect::<Vec<_>>().join("\n") + "\n"
    }
    type Case = (fn(usize) -> bool, fn(String) -> String, &'static str);
    let cases: [Case; 2] = [(|k| k == 1, |l| l, "solver_failed"), (|_| false, snap_in, "decayed")];
    for (fail, edit, expect) in cases {
        let mut sweep = fake_sweep(fail, edit);
        let first = sweep.solve_point(&dimer_scene(0.13), None).unwrap_or_else(|_| panic!("stable"));
        let next = sweep.solve_point(&dimer_scene(0.135), Some(&first.hint)).unwrap_or_else(|_| panic!("{expect}: the cold start holds"));
        assert_eq!(sweep.runner.issued().iter().map(|j| j.name.clone()).collect::<Vec<_>>(), ["dimer_solve", "dimer_warm", "dimer_solve"], "{expect}");
        assert_eq!(sweep.log[1].start, Start::WarmThenCold);
        let notes = next.solution.details.dimer().unwrap().sweep.clone().unwrap();
        assert_eq!(notes.start, "warm_then_cold");
        match (expect, notes.warm_fallback.unwrap()) {
            ("solver_failed", WarmFallback::SolverFailed { reason }) => assert!(reason.contains("killed by signal 6"), "{reason}"),
            ("decayed", WarmFallback::Decayed { decay, reason }) => assert!(decay == DecayKind::PopOut && reason.contains("throat"), "{reason}"),
            (e, f) => panic!("{e}: {f:?}"),
        }
        assert_eq!((next.solution.f13, next.solution.pressure, next.solution.energy), (reference.f13, reference.pressure, reference.energy));
    }
    // warm and cold both fail
    let mut sweep = fake_sweep(|k| k >= 1, |l| l);
    let first = sweep.solve_point(&dimer_scene(0.13), None).unwrap_or_else(|_| panic!("stable"));
    match sweep.solve_point(&dimer_scene(0.135), Some(&first.hint)) {
        Err(PointFailure::Decay { kind: DecayKind::SolverFailed, reason, .. }) => assert!(reason.starts_with("warm start: dimer solve failed") && reason.contains("; cold start: dimer solve failed"), "{reason}"),
        _ => panic!("a solver failure"),
    }
}
