//! Fig. 9's matched trimer states for `trimer reproduce`: the trimer at
//! s12 = s13 = s23 = 0 under pressure control, at each pressure of
//! [`PRESSURES`], whose volume the paper states (0.190 at P = -6, 0.264 at
//! P = -4.5: the volumes at which its V- and P-controlled trimer curves meet
//! at s12 = 0).
//!
//! The diagram has no trimer family at s12 = 0 (its families start at 0.05),
//! so each state is one solve of its own ([`Solver`]: on the command line the
//! evolver engine with the diagram's level cap and timeout), V with its
//! error bar (`errors.volume`: the finest level against the series estimate
//! over the levels, [`crate::refine::relative_claim`]). Where the computed V
//! disagrees with the paper's beyond the bars, the state is also solved at
//! [`super::figures::OTHER_THETA_DEG`] (the contact angle at which the
//! three-bridge volumes of Fig. 9 match the paper's digits), and the row's
//! note gives that volume and whether it matches.
//!
//! Cache: each finished solve is kept as `DIR/matched/NAME.json` (a
//! [`Record`]: the request and the solution, or the error), written
//! atomically, so a rerun redoes no finished solve; a record made with
//! other settings (level cap, tolerance), or one whose solve failed, is
//! solved again by a run and reported as it stands by `--no-run`. The
//! solves run concurrently on up to `jobs` threads, each its own evolver
//! process and directory.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::figures::{Claim, OTHER_THETA_DEG};
use crate::error::Result;
use crate::scene::{Control, Gaps3, Morphology, Scene};
use crate::solution::Solution;

/// Fig. 9's pressures and the trimer volumes the paper prints for them.
pub const PRESSURES: [(f64, &str); 2] = [(-6.0, "0.190"), (-4.5, "0.264")];

/// The settings a cached solve must match to be reused.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// The finest refinement level allowed.
    pub max_refinements: u32,
    /// The force tolerance asked for.
    pub tol: f64,
}

/// One solve of a matched state, as cached in `DIR/matched/NAME.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub pressure: f64,
    pub theta0_deg: f64,
    pub settings: Settings,
    /// The solution, or why the solve failed.
    pub result: std::result::Result<Solution, String>,
}

/// How a matched state is solved: the scene in, a solution (or the error) out.
pub trait Solver: Sync {
    fn settings(&self) -> Settings;
    fn solve(&self, scene: &Scene) -> Result<Solution>;
}

/// The evolver engine as a [`Solver`] (the command line's): each solve
/// through [`crate::engine::solve`] with `options` (the diagram's level cap
/// and timeout), the runner located per solve, and with `--keep` each
/// solve's files in `KEEP/NAME` (concurrent solves never share a directory).
pub struct EvolverSolver {
    pub options: crate::engine::Options,
    pub binary: Option<PathBuf>,
    pub precision: crate::evolver::runner::Precision,
}

impl Solver for EvolverSolver {
    fn settings(&self) -> Settings {
        Settings { max_refinements: self.options.max_refinements.unwrap_or(crate::engine::DEFAULT_MAX_REFINEMENTS), tol: self.options.tol }
    }

    fn solve(&self, scene: &Scene) -> Result<Solution> {
        let Control::Pressure(p) = scene.control else { return Err(crate::error::TrimerError::invalid("control", "volume", "a matched state at fixed pressure")) };
        let keep = self.options.keep.as_ref().map(|k| k.join(format!("matched_P{p}_theta{}", scene.theta0_deg)));
        let engine = crate::engine::Evolver { runner: crate::engine::RunnerSource::Locate { binary: self.binary.clone(), precision: self.precision, keep: keep.clone() } };
        crate::engine::solve(&engine, &crate::engine::Request { scene: scene.clone(), options: crate::engine::Options { keep, ..self.options.clone() } })
    }
}

/// The trimer at s12 = s13 = s23 = 0, contact angle `theta0_deg`, fixed `p`.
pub fn scene(p: f64, theta0_deg: f64) -> Result<Scene> {
    Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, theta0_deg, Control::Pressure(p), Morphology::Trimer)
}

fn record_path(dir: &Path, p: f64, theta0_deg: f64) -> PathBuf {
    dir.join("matched").join(format!("trimer_s12_0_P{p}_theta{theta0_deg}.json"))
}

fn read_record(dir: &Path, p: f64, theta0_deg: f64) -> Option<Record> {
    std::fs::read_to_string(record_path(dir, p, theta0_deg)).ok().and_then(|t| serde_json::from_str(&t).ok())
}

/// The records of the states `(p, theta0)` in `dir`: read from the cache,
/// and with `solver`, solved (at most `jobs` at once) where the cache has
/// none with the solver's settings or only a failure; each new one is
/// written before the next starts being waited for.
fn ensure(dir: &Path, states: &[(f64, f64)], solver: Option<&dyn Solver>, jobs: usize) -> Result<Vec<Option<Record>>> {
    let cached: Vec<Option<Record>> = states.iter().map(|&(p, t)| read_record(dir, p, t)).collect();
    let Some(solver) = solver else { return Ok(cached) };
    let settings = solver.settings();
    let todo: Vec<usize> = (0..states.len()).filter(|&i| !cached[i].as_ref().is_some_and(|r| r.settings == settings && r.result.is_ok())).collect();
    if todo.is_empty() {
        return Ok(cached);
    }
    std::fs::create_dir_all(dir.join("matched")).map_err(|e| crate::error::TrimerError::io(dir.join("matched"), e))?;
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::Mutex::new(cached);
    let write_error = std::sync::Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..jobs.clamp(1, todo.len()) {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    let Some(&i) = todo.get(k) else { break };
                    let (p, t) = states[i];
                    eprintln!("trimer reproduce: Fig. 9 trimer at s12 = 0, P = {p}, theta0 = {t} deg: solving");
                    let start = std::time::Instant::now();
                    let result = scene(p, t).and_then(|sc| solver.solve(&sc)).map_err(|e| e.to_string());
                    eprintln!("trimer reproduce: Fig. 9 trimer at P = {p}, theta0 = {t} deg: {} after {:.0} s", result.as_ref().map_or_else(|e| format!("failed ({e})"), |s| format!("V = {}", s.volume)), start.elapsed().as_secs_f64());
                    let rec = Record { pressure: p, theta0_deg: t, settings, result };
                    let text = serde_json::to_string_pretty(&rec).expect("record serialises");
                    if let Err(e) = super::output::write_atomic(&record_path(dir, p, t), &text) {
                        write_error.lock().expect("no panic while held").get_or_insert(e);
                    }
                    done.lock().expect("no panic while held")[i] = Some(rec);
                }
            });
        }
    });
    if let Some(e) = write_error.into_inner().expect("no panic while held") {
        return Err(e);
    }
    Ok(done.into_inner().expect("no panic while held"))
}

/// A record's V and its absolute error bar, or why there is none.
fn volume_of(r: Option<&Record>, missing: &str) -> std::result::Result<(f64, f64), String> {
    let Some(r) = r else { return Err(missing.to_string()) };
    match &r.result {
        Err(e) => Err(format!("the solve failed: {e}")),
        Ok(s) if !s.converged => Err(format!("the solve did not converge (level {:?}, {:?})", s.refinements, s.termination)),
        Ok(s) => match s.errors.volume {
            Some(u) if u.is_finite() => Ok((s.volume, u * s.volume.abs())),
            _ => Err(format!("V = {} has no error bar (one level only)", s.volume)),
        },
    }
}

/// Fig. 9's trimer rows (see the module doc): from the cache in `dir`, and
/// with `solver` solving what is missing (the [`OTHER_THETA_DEG`] states
/// only for the pressures whose V disagrees at `theta0_deg`).
pub fn claims(dir: &Path, theta0_deg: f64, solver: Option<&dyn Solver>, jobs: usize) -> Result<Vec<Claim>> {
    let missing = if solver.is_some() { "not solved" } else { "no cached solve (`trimer reproduce` without --no-run solves it)" };
    let states: Vec<(f64, f64)> = PRESSURES.iter().map(|&(p, _)| (p, theta0_deg)).collect();
    let main = ensure(dir, &states, solver, jobs)?;
    let computed: Vec<_> = main.iter().map(|r| volume_of(r.as_ref(), missing)).collect();
    let off: Vec<(f64, f64)> = PRESSURES.iter().zip(&computed).filter(|((_, paper), c)| c.as_ref().is_ok_and(|&(v, u)| !super::reproduce::agrees(v, u, paper))).map(|((p, _), _)| (*p, OTHER_THETA_DEG)).collect();
    let other = ensure(dir, &off, solver, jobs)?;
    Ok(PRESSURES
        .iter()
        .zip(computed)
        .map(|(&(p, paper), computed)| {
            let note = off.iter().position(|&(q, _)| q == p).map(|k| match volume_of(other[k].as_ref(), missing) {
                Ok((v, u)) => format!(
                    "at theta0 = {OTHER_THETA_DEG} deg the trimer gives V = {v:.4} +- {u:.4}, which {} the paper's {paper}",
                    if super::reproduce::agrees(v, u, paper) { "matches" } else { "does not match either" }
                ),
                Err(why) => format!("at theta0 = {OTHER_THETA_DEG} deg: {why}"),
            });
            Claim { what: format!("Fig. 9: trimer at s12 = 0 with P = {p}: V (evolver, fixed P)"), paper: paper.into(), computed, note }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A solver that answers V = v(P, theta) with a 0.5 % bar and counts its calls.
    struct Fake {
        calls: AtomicUsize,
        v: fn(f64, f64) -> f64,
    }

    impl Solver for Fake {
        fn settings(&self) -> Settings {
            Settings { max_refinements: 1, tol: 1e-3 }
        }
        fn solve(&self, sc: &Scene) -> Result<Solution> {
            self.calls.fetch_add(1, Ordering::SeqCst);
            let Control::Pressure(p) = sc.control else { panic!("fixed P") };
            assert!(sc.gaps3().unwrap().as_array() == [0.0; 3] && sc.morphology == Morphology::Trimer);
            let mut s = crate::engine::solve(&crate::engine::Axisym, &crate::engine::Request::new(Scene::two_beads(0.1, 5.0, Control::Volume(0.05)).unwrap())).unwrap();
            s.volume = (self.v)(p, sc.theta0_deg);
            s.errors.volume = Some(0.005);
            Ok(s)
        }
    }

    /// The rows from a fake solver: agreeing volumes need no second angle;
    /// a disagreeing one is solved again at 10 deg and the note says whether
    /// that matches; a rerun reads every solve from the cache (no call), and
    /// `--no-run` (no solver) reports the cache as it stands.
    #[test]
    fn matched_states_are_solved_once_and_a_disagreement_is_checked_at_the_other_angle() {
        let t = tempfile::tempdir().unwrap();
        // P = -6: 0.1955 at 5 deg (paper 0.190: off), 0.1905 at 10 deg (matches); P = -4.5: 0.264 (agrees)
        let fake = Fake { calls: AtomicUsize::new(0), v: |p, th| if p == -6.0 { if th == 5.0 { 0.1955 } else { 0.1905 } } else { 0.264 } };
        let rows = claims(t.path(), 5.0, Some(&fake), 2).unwrap();
        assert_eq!(fake.calls.load(Ordering::SeqCst), 3, "two at 5 deg, one at 10 deg for the disagreeing P = -6");
        let (v, u) = rows[0].computed.clone().unwrap();
        assert!((v - 0.1955).abs() < 1e-12 && (u - 0.005 * 0.1955).abs() < 1e-12);
        assert!(rows[0].note.as_ref().unwrap().contains("at theta0 = 10 deg the trimer gives V = 0.1905 +- 0.0010, which matches the paper's 0.190"), "{:?}", rows[0].note);
        assert!(rows[1].note.is_none() && rows[1].computed.clone().unwrap().0 == 0.264);
        assert!(rows[0].what.contains("P = -6") && rows[1].what.contains("P = -4.5"));
        // a rerun: all from the cache
        let again = claims(t.path(), 5.0, Some(&fake), 1).unwrap();
        assert_eq!(fake.calls.load(Ordering::SeqCst), 3);
        assert_eq!(again[0].note, rows[0].note);
        // --no-run: the cache as it stands; an empty directory says how to get the numbers
        assert_eq!(claims(t.path(), 5.0, None, 1).unwrap()[0].computed, rows[0].computed);
        let empty = tempfile::tempdir().unwrap();
        assert!(claims(empty.path(), 5.0, None, 1).unwrap()[0].computed.clone().unwrap_err().contains("without --no-run"));
        // a failed solve is recorded, reported, and retried by the next run
        struct Failing;
        impl Solver for Failing {
            fn settings(&self) -> Settings {
                Settings { max_refinements: 1, tol: 1e-3 }
            }
            fn solve(&self, _: &Scene) -> Result<Solution> {
                Err(crate::error::TrimerError::NoSolution("test".into()))
            }
        }
        let f = tempfile::tempdir().unwrap();
        assert!(claims(f.path(), 5.0, Some(&Failing), 1).unwrap()[1].computed.clone().unwrap_err().contains("the solve failed: no solution: test"));
        assert!(claims(f.path(), 5.0, None, 1).unwrap()[1].computed.is_err());
        let fixed = Fake { calls: AtomicUsize::new(0), v: |_, _| 0.264 };
        claims(f.path(), 5.0, Some(&fixed), 1).unwrap();
        assert_eq!(fixed.calls.load(Ordering::SeqCst), 3, "both failures retried, and P = -6 (0.264 vs 0.190) at 10 deg as well");
    }
}
