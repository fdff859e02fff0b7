//! `trimer bench minimizer`, three beads: time against error per level for
//! both engines on the same trimer, in one run, and the speed statement of
//! issue #10 ("rust reaches evolver's error at `--tol 1e-3` in no more
//! time than evolver; what it costs at 1e-4").
//!
//! Scene: the anchor trimer (s12 = 0.1, s13 = s23 = 0, theta0 = 5 deg,
//! V = 0.2, quarter model). Rust: its own start ([`rust_start`], no
//! evolver; its time is the first rows' time) then levels 0..=[`RUST_LEVELS`]
//! by [`solve_from_start`]. Evolver: the path `trimer solve` takes without
//! the stability probe: the first job (continuation, levels 0 and 1), then
//! one job per further level ([`continue_level`]) up to [`EVOLVER_LEVELS`].
//! Per row: cumulative wall time and CPU time (rust: this process's, all
//! threads; evolver: its own clock; evolver's wall inside its first job is
//! apportioned over levels 0 and 1 by that clock), the raw virtual-work
//! F12, F13, the estimate over the levels so far with the engine's own
//! rule (evolver [`VIRTUAL_WORK`], rust [`RUST_VIRTUAL_WORK`]; error each
//! pair by [`ForceScale::EachPair`]: what `solve` reports and tests `--tol`
//! against), its claim, and its actual error against the reference.
//!
//! Reference: the final estimate (all levels) of the engine whose claim is
//! smaller. Every row's actual error against it is printed with the
//! reference's claim as its bar (`+- claim`, "not resolved" when within
//! it); the reference's own last row has error 0 by construction and is
//! marked so, never compared as a number. A `--tol` stop is the first row
//! with at least the engine's minimum levels (rust 2, evolver 1, as their
//! executors) whose claim meets it; the two engines' 1e-3 stops are put
//! side by side with their wall and CPU ratio; "rust reaches evolver's
//! error" is the first rust row whose actual error is at most that of
//! evolver's 1e-3 stop (at most the reference's claim when that stop is
//! the reference itself, which the report then says). The logic
//! ([`report`]) is a pure function of the rows, tested on fake rows; the
//! timings come only from the bench.
//!
//! Levels: rust 0..=[`RUST_LEVELS`] (2), evolver 0..=[`EVOLVER_LEVELS`]
//! (3, one beyond its 1e-3 stop, so that the reference is finer than both
//! engines' 1e-3 stops); `--max-refinements 2` bounds evolver to level 2
//! (the session-7 bench, whose reference was evolver's own stop).
//!
//! Measured (session 7, nice 10, machine at load 13-15 on 2 cores, so wall
//! is ~10x CPU; rust levels 0..=3, evolver 0..=2): evolver levels 0-2 at
//! 24.1, 33.6, 77.8 s CPU (381, 531, 1029 s wall), claims inf, 1.0e-3
//! (just above), 3.6e-4: its `--tol 1e-3` stop is level 2, which was also
//! the reference, so "rust reaches evolver's error" degenerated to error
//! 0 and the old rule said rust does not reach it (the reason for the
//! rule above). Rust (own start 5.3 s CPU): levels 0-2 at 5.3, 6.1, 24.0 s
//! CPU (43, 50, 294 s wall), claims inf, 4.2e-4, 7.4e-4 (under evolver's bracket; the
//! bench now applies rust's own, [`RUST_VIRTUAL_WORK`]); its
//! level 2 lies 5.3e-5 from evolver's level 2 at 0.31x evolver's CPU
//! (0.29x wall). Rust level 3 (95 744 facets) failed: `EnergyStalled` at
//! |r|/|g| = 0.19, and was most of the 75 min, hence [`RUST_LEVELS`] 2.
//!
//! Measured (session 8, the default levels, nice 10, load 9-10; 16 min
//! in all, bridge part included): evolver levels 0-3 at 7.2, 12.4, 34.7,
//! 131.4 s CPU (39.9, 68.9, 236.2, 620.4 s wall), claims inf, 1.0e-3,
//! 3.6e-4, 1.3e-4; the reference is its level 0-3 estimate (F12 3.902434,
//! F13 6.028935, +- 1.3e-4), and its 1e-3 stop (level 2) is 7.1e-5 from
//! it. Rust (own start included) levels 0-2 at 3.1, 3.7, 13.6 s CPU (7.9,
//! 9.3, 32.7 s wall), claims inf, 2.1e-3, 1.2e-3 under its ratio bracket:
//! no 1e-3 stop by level 2, but level 2 is 1.2e-4 from the reference, as
//! close as evolver's stop within the reference's claim, at 0.14x its wall
//! and 0.39x its CPU. Neither claims 1e-4 (evolver's level 3 claimed
//! 1.3e-4 at 131 s CPU; under the calibrated rule of session 8's calib13,
//! (1 + 2S) times the noise floor, the same rows claim 1.6e-4). Held by
//! the unit test on these rows.
//!
//! `--tol 1e-4`, what it costs: neither engine reaches it within the
//! bench's levels, and the report says so with the cost reached (the
//! finest row's level, facets, wall and CPU time and claim) and why the
//! rows end ([`RunEnd`]: the bench's level cap, or the next level's
//! issues, typed as the level reports them). On the session-8 rows: rust
//! level 2 at 13.6 s CPU claims 1.2e-3 (the cap), evolver level 3 at
//! 131.4 s CPU claims 1.6e-4 (the cap). Rust's claim falls about 2x per
//! level (2.1e-3, 1.2e-3 at levels 1, 2), so 1e-4 needs levels beyond 3
//! (about 6e-4 at level 3 by that ratio), and already level 3 (95 744
//! facets in the quarter) does not converge, at most of a bench's time,
//! so it is not in the bench: session 7
//! (CG levels) measured `EnergyStalled` at |r|/|g| = 0.19; session 10
//! ran it with the current Newton along the normals (`solve --engine rust
//! --max-refinements 3`, load 10-13 on 2 cores): levels 0-2 as in the
//! bench (level 2 at |r|/|g| 4.5e-12, closest free vertex 6.3e-5 from a
//! bead), then level 3 (95 742 facets) ended the same way, `EnergyStalled`
//! at |r|/|g| = 0.188 after 516 iterations, after 2301 s wall (about 8 min
//! CPU), with one squeezed vertex merged into a contact line (closest free
//! vertex 1.2e-5; the squeeze tolerance there is 3e-4 / 4^3 = 4.7e-6). The
//! solve ends typed (exit 4, `unconverged_result`, the level's issue
//! naming the residual and the stall); the bench would print that issue
//! as the reason its rows end. Where the time goes (five gdb samples): in
//! the projected CG ([`crate::minimizer::minimize`]) called from
//! [`crate::minimizer::relax`] inside `relax_normal`, not in Newton's
//! factorisation: `relax`'s fallback after a `Diverged` Newton (no
//! acceptable step; inferred from the frames, the release build has no
//! line numbers), the full CG descent (up to 5 x 20 000 iterations), which
//! stalls on this mesh. The same picture as the dimer's level 1 after its
//! squeeze merges (`dimer_level1_newton_stalls_after_squeeze_merges` in
//! tests/minimizer_trimer.rs: the merged vertex's neighbourhood has a
//! tangential defect the normal-only step cannot remove); that the merge
//! is the cause at the trimer's level 3 is likely, not measured. Not a
//! stall criterion that is too strict: |r|/|g| 0.19 is five orders above
//! the energy's rounding. So 1e-4 on the trimer is out of rust's reach
//! today (the fix is mesh upkeep around a merged vertex, then Newton),
//! and costs evolver more than its level 3 (131 s CPU, claim 1.6e-4).

use std::fmt::Write as _;
use std::time::Instant;

use crate::error::Result;
use crate::evolver::runner::EvolverRunner;
use crate::evolver::trimer::{continue_level, run_levels, ThreeSettings, VIRTUAL_WORK};
use crate::evolver::EvolverOptions;
use crate::minimizer::start::rust_start;
use crate::minimizer::trimer::{process_cpu_s, solve_from_start, trimer_shape, RUST_VIRTUAL_WORK};
use crate::refine::{estimate, Convergence, ForceScale};
use crate::scene::{Control, Gaps3, Morphology, Scene};

/// Finest rust level (level 2: 24 576 facets; level 3, 95 744 facets,
/// ended `EnergyStalled` at |r|/|g| = 0.19 in session 7 and was most of
/// the bench's 75 min; in session 10 the same, |r|/|g| 0.188, after 2301
/// s wall in the CG fallback after Newton: the module doc).
pub(crate) const RUST_LEVELS: u32 = 2;
/// Finest evolver level by default: one level beyond its `--tol 1e-3`
/// stop (level 2), so that the reference is finer than every stop it
/// judges. `bench minimizer --max-refinements 2` bounds it (the bench is
/// then about a third as long, and the report says which stops the
/// reference cannot resolve).
pub(crate) const EVOLVER_LEVELS: u32 = 3;
/// The tolerances of the speed statement.
pub(crate) const TOLS: [f64; 2] = [1e-3, 1e-4];

/// One finished level: cumulative times at its end and its raw
/// virtual-work pair forces (whole surface).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Row {
    pub level: u32,
    pub facets: usize,
    pub wall_s: f64,
    pub cpu_s: f64,
    pub f12: f64,
    pub f13: f64,
    pub f23: f64,
}

/// One engine's levels.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct EngineRun {
    pub name: &'static str,
    /// Converged levels the engine's executor needs before `--tol` may stop it.
    pub min_levels: usize,
    /// The estimate rule `solve` applies to this engine's levels (evolver:
    /// [`VIRTUAL_WORK`]; rust: [`RUST_VIRTUAL_WORK`], its wider ratio
    /// bracket).
    pub rule: Convergence,
    pub rows: Vec<Row>,
    /// Why the rows end where they do.
    pub end: RunEnd,
}

/// Why an engine's rows end: what a `--tol` that is not met is told
/// (with the cost its finest row reached).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum RunEnd {
    /// The bench's level cap for the engine ([`RUST_LEVELS`], the evolver
    /// levels asked for).
    LevelCap(u32),
    /// The next level ended with these issues (not converged, a vertex
    /// inside a bead, ...): its row is left out.
    LevelIssues { level: u32, issues: Vec<String> },
}

impl std::fmt::Display for RunEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunEnd::LevelCap(l) => write!(f, "the bench's level cap {l}"),
            RunEnd::LevelIssues { level, issues } => write!(f, "level {level} did not converge: {}", issues.join("; ")),
        }
    }
}

/// The estimate over rows `..=k`: F12, F13 and the claim (largest pair
/// error, each pair by [`ForceScale::EachPair`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Prefix {
    pub f12: f64,
    pub f13: f64,
    pub claim: f64,
}

fn prefix(rows: &[Row], rule: Convergence) -> Prefix {
    let e = |f: &dyn Fn(&Row) -> f64| estimate(&rows.iter().map(f).collect::<Vec<_>>(), rule);
    let (a, b, c) = (e(&|r| r.f12), e(&|r| r.f13), e(&|r| r.f23));
    let claim = crate::refine::error_bars(&[a, b, c], ForceScale::EachPair, None).pair_max();
    Prefix { f12: a.value, f13: b.value, claim }
}

/// Where a run stops or reaches an error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Stop {
    /// Row index and level.
    pub index: usize,
    pub level: u32,
    pub wall_s: f64,
    pub cpu_s: f64,
    pub claim: f64,
    /// Actual error of the estimate against the reference.
    pub error: f64,
    /// The row is the reference's own last row: its error is 0 by
    /// construction and says nothing.
    pub is_reference: bool,
    /// The error is resolved: above the reference's own claim (and not the
    /// reference itself).
    pub resolved: bool,
}

impl Stop {
    /// "3.1e-4 +- 1.2e-4" (the reference's claim), "not resolved" added
    /// when within it; the reference itself says so.
    fn error_text(&self, reference_claim: f64) -> String {
        if self.is_reference {
            format!("0 by construction (this row is the reference; claim {reference_claim:.1e})")
        } else {
            format!("{:.1e} +- {reference_claim:.1e}{}", self.error, if self.resolved { "" } else { ", not resolved" })
        }
    }
}

/// What the table concludes.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Verdict {
    /// Which engine's final estimate is the reference, and its claim.
    pub reference: (&'static str, Prefix),
    /// Per [`TOLS`]: each engine's stop (None: not reached by its last level).
    pub evolver_stops: [Option<Stop>; 2],
    pub rust_stops: [Option<Stop>; 2],
    /// The first rust row whose error is at most evolver's at its 1e-3
    /// stop (or, when that error is not resolved, at most the reference's
    /// claim: equal within what the reference can tell).
    pub rust_reaches: Option<Stop>,
    /// rust / evolver time ratios (wall, CPU) of `rust_reaches` against evolver's 1e-3 stop.
    pub ratios: Option<(f64, f64)>,
    /// rust / evolver time ratios (wall, CPU) of the two engines' 1e-3 stops.
    pub stop_ratios: Option<(f64, f64)>,
}

/// The per-level table of both runs and the speed statement (see the
/// module doc). Errors are the larger of F12's and F13's relative errors.
pub(crate) fn report(evolver: &EngineRun, rust: &EngineRun) -> (String, Verdict) {
    let runs = [evolver, rust];
    let finals: Vec<(usize, &'static str, Prefix)> = runs.iter().enumerate().filter(|(_, r)| !r.rows.is_empty()).map(|(k, r)| (k, r.name, prefix(&r.rows, r.rule))).collect();
    let best = finals.iter().copied().min_by(|a, b| a.2.claim.total_cmp(&b.2.claim));
    let reference = best.map_or(("none", Prefix { f12: f64::NAN, f13: f64::NAN, claim: f64::NAN }), |b| (b.1, b.2));
    let ref_run = best.map(|b| b.0);
    let rf = reference.1;
    let error = |p: &Prefix| ((p.f12 - rf.f12) / rf.f12).abs().max(((p.f13 - rf.f13) / rf.f13).abs());
    let mut out = String::new();
    let _ = writeln!(
        out,
        "reference: {} over all its levels, F12 = {:.6}, F13 = {:.6}, claim {:.1e} (an error at or below it is not resolved; the reference's own last row has error 0 by construction)",
        reference.0, rf.f12, rf.f13, rf.claim
    );
    let _ = writeln!(
        out,
        "{:>7} {:>5} {:>7} {:>8} {:>8} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9}",
        "engine", "level", "facets", "wall_s", "cpu_s", "F12_level", "F13_level", "F12_est", "F13_est", "claim", "err"
    );
    let mut stops = |k_run: usize| -> ([Option<Stop>; 2], Vec<Stop>) {
        let run = runs[k_run];
        let mut met = [None, None];
        let mut all = Vec::new();
        for (k, r) in run.rows.iter().enumerate() {
            let p = prefix(&run.rows[..=k], run.rule);
            let is_reference = ref_run == Some(k_run) && k + 1 == run.rows.len();
            let e = error(&p);
            let s = Stop { index: k, level: r.level, wall_s: r.wall_s, cpu_s: r.cpu_s, claim: p.claim, error: e, is_reference, resolved: !is_reference && e > rf.claim };
            for (m, tol) in met.iter_mut().zip(TOLS) {
                if m.is_none() && k + 1 >= run.min_levels && p.claim <= tol {
                    *m = Some(s);
                }
            }
            let _ = writeln!(
                out,
                "{:>7} {:>5} {:>7} {:>8.1} {:>8.1} {:>10.6} {:>10.6} {:>10.6} {:>10.6} {:>9.1e} {:>9}",
                run.name, r.level, r.facets, r.wall_s, r.cpu_s, r.f12, r.f13, p.f12, p.f13, p.claim,
                if is_reference { "ref".to_string() } else if s.resolved { format!("{e:.1e}") } else { format!("<{:.1e}", rf.claim) }
            );
            all.push(s);
        }
        (met, all)
    };
    let (evolver_stops, _) = stops(0);
    let (rust_stops, rust_all) = stops(1);
    // what rust must reach: evolver's 1e-3 error, or the reference's claim
    // when that error is not resolved (the stop is the reference, or within
    // its claim: errors below the claim cannot be told apart)
    let bound = evolver_stops[0].map(|e| if e.resolved { e.error } else { rf.claim });
    let rust_reaches = bound.and_then(|b| rust_all.iter().copied().find(|s| s.error <= b));
    let ratios = evolver_stops[0].zip(rust_reaches).map(|(e, r)| (r.wall_s / e.wall_s, r.cpu_s / e.cpu_s));
    let stop_ratios = evolver_stops[0].zip(rust_stops[0]).map(|(e, r)| (r.wall_s / e.wall_s, r.cpu_s / e.cpu_s));
    let show = |s: &Option<Stop>, run: &EngineRun| match s {
        Some(s) => format!("level {} at {:.1} s wall, {:.1} s CPU, claim {:.1e}, actual error {}", s.level, s.wall_s, s.cpu_s, s.claim, s.error_text(rf.claim)),
        None => match run.rows.last() {
            Some(r) => format!("not reached: the cost reached is level {} ({} facets) at {:.1} s wall, {:.1} s CPU, claim {:.1e}; the rows end at {}", r.level, r.facets, r.wall_s, r.cpu_s, prefix(&run.rows, run.rule).claim, run.end),
            None => format!("not reached: no rows ({})", run.end),
        },
    };
    for (k, tol) in TOLS.iter().enumerate() {
        let _ = writeln!(out, "--tol {tol:.0e}: evolver {}; rust {}", show(&evolver_stops[k], evolver), show(&rust_stops[k], rust));
    }
    if let Some((w, c)) = stop_ratios {
        let _ = writeln!(out, "at their --tol 1e-3 stops: rust/evolver wall {w:.2}, CPU {c:.2}");
    }
    match (evolver_stops[0], rust_reaches, ratios) {
        (Some(e), Some(r), Some((w, c))) => {
            let _ = writeln!(
                out,
                "rust reaches evolver's --tol 1e-3 error ({}) at level {} ({}): {:.1} s wall, {:.1} s CPU; rust/evolver wall {w:.2}, CPU {c:.2}: {}",
                e.error_text(rf.claim),
                r.level,
                r.error_text(rf.claim),
                r.wall_s,
                r.cpu_s,
                if w <= 1.0 { "no more wall time than evolver" } else { "more wall time than evolver" }
            );
        }
        (Some(e), None, _) => {
            let _ = writeln!(out, "rust does not reach evolver's --tol 1e-3 error ({}) by level {}", e.error_text(rf.claim), rust.rows.last().map_or(0, |r| r.level));
        }
        _ => {
            let _ = writeln!(out, "evolver does not meet --tol 1e-3 by level {}: no speed statement", evolver.rows.last().map_or(0, |r| r.level));
        }
    }
    if evolver_stops[0].is_some_and(|e| e.is_reference) {
        let _ = writeln!(out, "note: evolver's --tol 1e-3 stop is the reference itself: rust is asked only to come within the reference's claim; run one evolver level more (--max-refinements 3) for a reference finer than the stop");
    } else if evolver_stops[0].is_some_and(|e| !e.resolved) {
        let _ = writeln!(out, "note: evolver's --tol 1e-3 error is within the reference's claim: rust is asked only to come within that claim too (errors below it cannot be told apart)");
    }
    (out, Verdict { reference, evolver_stops, rust_stops, rust_reaches, ratios, stop_ratios })
}

/// The anchor trimer scene of this bench.
pub(crate) fn scene() -> Result<Scene> {
    Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer)
}

/// The rust run: its own start, then levels 0..=[`RUST_LEVELS`] (a level
/// with issues ends the rows, [`RunEnd::LevelIssues`]).
fn rust_rows(scene: &Scene) -> Result<EngineRun> {
    let (t, c) = (Instant::now(), process_cpu_s());
    let (model, start) = rust_start(scene)?;
    let (mut wall, mut cpu) = (t.elapsed().as_secs_f64(), process_cpu_s() - c);
    let r = solve_from_start(scene, &model, &start, RUST_LEVELS, 0.0, trimer_shape)?;
    let mut rows = Vec::new();
    let mut end = RunEnd::LevelCap(RUST_LEVELS);
    for l in &r.levels {
        wall += l.wall_s;
        cpu += l.cpu_s;
        if !l.issues.is_empty() {
            end = RunEnd::LevelIssues { level: l.level, issues: l.issues.clone() };
            break;
        }
        let p = &l.analysis.vw_pairs;
        rows.push(Row { level: l.level, facets: l.facets, wall_s: wall, cpu_s: cpu, f12: p.f12, f13: p.f13.unwrap_or(f64::NAN), f23: p.f23.unwrap_or(f64::NAN) });
    }
    Ok(EngineRun { name: "rust", min_levels: 2, rule: RUST_VIRTUAL_WORK, rows, end })
}

/// The evolver run (see the module doc).
fn evolver_rows(scene: &Scene, opts: &EvolverOptions, levels: u32, runner: &dyn EvolverRunner) -> Result<EngineRun> {
    let opts = EvolverOptions { check_energy: false, ..opts.clone() };
    let base = ThreeSettings { eigen: false, ..ThreeSettings::for_scene(scene) };
    let t = Instant::now();
    let mut run = run_levels(scene, &opts, &ThreeSettings { levels: levels.min(1), ..base.clone() }, runner)?;
    let first_wall = t.elapsed().as_secs_f64();
    let first_clock = run.levels.last().map_or(1.0, |l| l.clock).max(1e-9);
    let mut walls: Vec<f64> = run.levels.iter().map(|l| first_wall * l.clock / first_clock).collect();
    while run.levels.last().is_some_and(|l| l.level < levels && l.issues.is_empty()) {
        continue_level(scene, &opts, &base, &mut run, runner)?;
        walls.push(t.elapsed().as_secs_f64());
    }
    let kept = |l: &&crate::evolver::trimer::Level| l.level == 0 || l.issues.is_empty();
    let end = run.levels.iter().find(|l| !kept(l)).map_or(RunEnd::LevelCap(levels), |l| RunEnd::LevelIssues { level: l.level, issues: l.issues.iter().map(ToString::to_string).collect() });
    let rows = run
        .levels
        .iter()
        .zip(walls)
        .take_while(|(l, _)| kept(l))
        .map(|(l, w)| {
            let p = &l.analysis.vw_pairs;
            Row { level: l.level, facets: l.analysis.facets, wall_s: w, cpu_s: l.clock, f12: p.f12, f13: p.f13.unwrap_or(f64::NAN), f23: p.f23.unwrap_or(f64::NAN) }
        })
        .collect();
    Ok(EngineRun { name: "evolver", min_levels: 1, rule: VIRTUAL_WORK, rows, end })
}

/// The three-bead section of `bench minimizer`: both runs, then
/// [`report`]. Without evolver, the rust rows alone.
pub(crate) fn run(opts: &EvolverOptions, runner: Option<&dyn EvolverRunner>) -> Result<String> {
    let scene = scene()?;
    let levels = opts.max_refinements.clamp(2, EVOLVER_LEVELS);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\n# three beads: the trimer s12 = 0.1, s13 = s23 = 0, theta0 = 5 deg, V = 0.2, quarter model; rust levels 0..={RUST_LEVELS} from its own start, evolver levels 0..={levels} (no stability probe in either)"
    );
    let _ = writeln!(out, "# times cumulative from nothing (rust: start included; evolver: continuation included); wall and CPU, the machine may be shared");
    let evolver = match runner {
        Some(r) => evolver_rows(&scene, opts, levels, r)?,
        None => {
            let _ = writeln!(out, "# evolver not available: rust rows only");
            EngineRun { name: "evolver", min_levels: 1, rule: VIRTUAL_WORK, rows: Vec::new(), end: RunEnd::LevelCap(levels) }
        }
    };
    let rust = rust_rows(&scene)?;
    if let RunEnd::LevelIssues { .. } = rust.end {
        let _ = writeln!(out, "# rust rows end before a level with issues: {}", rust.end);
    }
    out.push_str(&report(&evolver, &rust).0);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Levels of a second-order sequence: x_k = limit + c / 4^k.
    fn rows(limit: [f64; 2], c: f64, times: &[(f64, f64)]) -> Vec<Row> {
        times
            .iter()
            .enumerate()
            .map(|(k, &(w, cpu))| {
                let d = c / 4f64.powi(k as i32);
                Row { level: k as u32, facets: 1536 << (2 * k), wall_s: w, cpu_s: cpu, f12: limit[0] + d, f13: limit[1] + d, f23: 0.0 }
            })
            .collect()
    }

    /// A second-order sequence with a fourth-order part, so that a
    /// three-level estimate is not exact: x_k = limit + c / 4^k + c / 16^k.
    fn rows4(limit: [f64; 2], c: f64, times: &[(f64, f64)]) -> Vec<Row> {
        let mut r = rows(limit, c, times);
        for (k, row) in r.iter_mut().enumerate() {
            let d = c / 16f64.powi(k as i32);
            (row.f12, row.f13) = (row.f12 + d, row.f13 + d);
        }
        r
    }

    fn v_stop_ratios(ev: &EngineRun, ru: &EngineRun) -> (f64, f64) {
        let (text, v) = report(ev, ru);
        assert!(text.contains("at their --tol 1e-3 stops: rust/evolver wall"), "{text}");
        v.stop_ratios.expect("both stop at 1e-3")
    }

    /// The session-7 degeneracy: evolver's 1e-3 stop is its last level and
    /// its final estimate has the smaller claim, so it is the reference and
    /// its own error is 0 by construction. That error is reported as not
    /// meaningful (never as a "0" that rust could not reach); rust then
    /// reaches evolver's error when its error is within the reference's
    /// claim, and the report says the reference is too coarse. One evolver
    /// level finer (a reference beyond the stop): the stop's error is
    /// nonzero, printed with the reference's claim as its bar and marked
    /// resolved exactly when above it.
    #[test]
    fn a_stop_that_is_the_reference_is_not_resolved_and_a_finer_reference_resolves_it() {
        let limit = [3.9, 6.0];
        let times = [(10.0, 8.0), (20.0, 16.0), (40.0, 32.0), (160.0, 128.0)];
        // evolver: three levels; its level 2 meets 1e-3 and is its last
        let ev = EngineRun { name: "evolver", min_levels: 1, rule: VIRTUAL_WORK, rows: rows4(limit, 0.04, &times[..3]), end: RunEnd::LevelCap(2) };
        // rust: three levels, larger start error, so a larger claim
        let ru = EngineRun { name: "rust", min_levels: 2, rule: RUST_VIRTUAL_WORK, rows: rows4(limit, 0.08, &[(2.0, 2.0), (4.0, 4.0), (12.0, 12.0)]), end: RunEnd::LevelCap(2) };
        let (text, v) = report(&ev, &ru);
        eprintln!("{text}");
        assert_eq!(v.reference.0, "evolver");
        let e = v.evolver_stops[0].expect("evolver meets 1e-3");
        assert_eq!((e.index, e.error, e.is_reference, e.resolved), (2, 0.0, true, false), "{e:?}");
        assert!(text.contains("0 by construction") && text.contains("note: evolver's --tol 1e-3 stop is the reference itself"), "{text}");
        assert!(!text.contains("rust does not reach"), "{text}");
        if let Some(r) = v.rust_reaches {
            assert!(r.error <= v.reference.1.claim, "{r:?}");
        }
        // one evolver level more: the reference is its level 3, the stop (level 2) resolved
        let ev4 = EngineRun { name: "evolver", min_levels: 1, rule: VIRTUAL_WORK, rows: rows4(limit, 0.04, &times), end: RunEnd::LevelCap(3) };
        let (text, v) = report(&ev4, &ru);
        eprintln!("{text}");
        let e = v.evolver_stops[0].expect("evolver meets 1e-3");
        assert_eq!(e.index, 2);
        assert!(!e.is_reference && e.error > 0.0 && e.resolved == (e.error > v.reference.1.claim), "{e:?} vs {:?}", v.reference);
        assert!(!text.contains("the reference itself") && text.contains(&format!("{:.1e} +- {:.1e}", e.error, v.reference.1.claim)), "{text}");
        // what rust must reach: evolver's error when resolved, else the reference's claim
        let bound = if e.resolved { e.error } else { v.reference.1.claim };
        match v.rust_reaches {
            Some(r) => assert!(r.error <= bound && text.contains("rust reaches"), "{r:?} {bound}"),
            None => assert!(text.contains("rust does not reach"), "{text}"),
        }
    }

    /// Fake rows (no timing): evolver two levels with a larger start error,
    /// rust four with a smaller one. The table has one row per level and
    /// the header; the reference is rust's (smaller claim); evolver's 1e-3
    /// stop is its level 1 (min levels 1, claim of two levels); rust stops
    /// at 1e-3 no earlier than its level 1 (min levels 2); rust reaches
    /// evolver's error at the first row whose error is at most it, and the
    /// ratios are that row's times over evolver's stop's; the statement
    /// says "no more" exactly when the wall ratio is at most 1.
    #[test]
    fn report_finds_stops_reach_and_ratios_on_fake_rows() {
        let limit = [3.9, 6.0];
        let ev = EngineRun { name: "evolver", min_levels: 1, rule: VIRTUAL_WORK, rows: rows(limit, 0.01, &[(10.0, 8.0), (20.0, 16.0)]), end: RunEnd::LevelCap(1) };
        let ru = EngineRun { name: "rust", min_levels: 2, rule: RUST_VIRTUAL_WORK, rows: rows(limit, 0.007, &[(5.0, 5.0), (8.0, 8.0), (18.0, 18.0), (60.0, 60.0)]), end: RunEnd::LevelCap(3) };
        let (text, v) = report(&ev, &ru);
        eprintln!("{text}");
        let table_rows = |name: &str| text.lines().filter(|l| {
            let mut w = l.split_whitespace();
            w.next() == Some(name) && w.next().is_some_and(|x| x.parse::<u32>().is_ok())
        }).count();
        assert_eq!((table_rows("evolver"), table_rows("rust")), (2, 4), "{text}");
        assert_eq!(v.reference.0, "rust");
        assert!(v.reference.1.claim < prefix(&ev.rows, VIRTUAL_WORK).claim);
        let e = v.evolver_stops[0].expect("evolver meets 1e-3");
        assert_eq!(e.level, 1);
        assert!(e.claim <= 1e-3 && e.error > 0.0);
        let r = v.rust_reaches.expect("rust reaches it");
        // the first rust row at most evolver's error, and none before it
        let errs: Vec<f64> = (0..4).map(|k| {
            let p = prefix(&ru.rows[..=k], RUST_VIRTUAL_WORK);
            ((p.f12 - v.reference.1.f12) / v.reference.1.f12).abs().max(((p.f13 - v.reference.1.f13) / v.reference.1.f13).abs())
        }).collect();
        assert!(errs[r.index] <= e.error && errs[..r.index].iter().all(|x| *x > e.error), "{errs:?} vs {}", e.error);
        let (w, c) = v.ratios.unwrap();
        assert!((w - ru.rows[r.index].wall_s / 20.0).abs() < 1e-12 && (c - ru.rows[r.index].cpu_s / 16.0).abs() < 1e-12);
        assert!(text.contains(if w <= 1.0 { "no more wall time" } else { "more wall time" }));
        let rs = v.rust_stops[0].expect("rust meets 1e-3");
        assert!(rs.index >= 1 && rs.claim <= 1e-3);
        // one evolver level (its claim is the assumed-ratio one, far above 1e-3): no stop, said so
        let one = EngineRun { name: "evolver", min_levels: 1, rule: VIRTUAL_WORK, rows: ev.rows[..1].to_vec(), end: RunEnd::LevelCap(0) };
        let (text, v) = report(&one, &ru);
        assert!(v.evolver_stops == [None, None] && v.ratios.is_none() && v.stop_ratios.is_none(), "{v:?}");
        assert!(text.contains("--tol 1e-3: evolver not reached: the cost reached is level 0 (1536 facets)") && text.contains("evolver does not meet --tol 1e-3 by level 0"), "{text}");
        // the stops' ratio line: rust's 1e-3 stop over evolver's
        let (w, c) = v_stop_ratios(&ev, &ru);
        assert!((w - ru.rows[rs.index].wall_s / 20.0).abs() < 1e-12 && (c - ru.rows[rs.index].cpu_s / 16.0).abs() < 1e-12);
        // without evolver rows: no statement, rust's own reference
        let (text, v) = report(&EngineRun { name: "evolver", min_levels: 1, rule: VIRTUAL_WORK, rows: vec![], end: RunEnd::LevelCap(3) }, &ru);
        assert!(v.ratios.is_none() && v.evolver_stops == [None, None] && text.contains("no speed statement"), "{text}");
        assert_eq!(v.reference.0, "rust");
    }

    /// The rows of the session-8 bench (nice 10, machine at load 9-10 on 2
    /// cores; levels and times as printed, six decimals; F23 = F13 by the
    /// quarter model's mirror) under the rule above: the reference is
    /// evolver's level 0-3 estimate (F12 3.902434, F13 6.028935, claim
    /// 1.3e-4); evolver's 1e-3 stop is its level 2 (error 7.1e-5, within the
    /// reference's claim). Rust under its own ratio bracket [1.6, 6.5] does
    /// not claim 1e-3 by level 2 (claims 2.1e-3, 1.2e-3 at levels 1, 2), but
    /// its level 2 lies within the reference's claim of it as evolver's stop
    /// does (actual 1.2e-4 against evolver's 7.1e-5, both +- 1.3e-4), at
    /// 0.14x evolver's wall and 0.39x its CPU: rust reaches evolver's error
    /// in less time, and its claim is ~10x pessimistic there.
    #[test]
    fn the_measured_session_8_rows_give_the_recorded_verdict() {
        let row = |level: u32, facets: usize, wall_s: f64, cpu_s: f64, f12: f64, f13: f64| Row { level, facets, wall_s, cpu_s, f12, f13, f23: f13 };
        let ev = EngineRun {
            name: "evolver",
            min_levels: 1,
            rule: VIRTUAL_WORK,
            rows: vec![
                row(0, 1536, 39.9, 7.2, 3.866917, 5.997470),
                row(1, 6144, 68.9, 12.4, 3.893028, 6.021006),
                row(2, 24576, 236.2, 34.7, 3.900091, 6.026929),
                row(3, 98304, 620.4, 131.4, 3.901850, 6.028428),
            ],
            end: RunEnd::LevelCap(3),
        };
        let ru = EngineRun {
            name: "rust",
            min_levels: 2,
            rule: RUST_VIRTUAL_WORK,
            rows: vec![row(0, 1496, 7.9, 3.1, 3.886039, 6.017279), row(1, 5984, 9.3, 3.7, 3.896873, 6.023765), row(2, 23936, 32.7, 13.6, 3.900752, 6.026716)],
            end: RunEnd::LevelCap(2),
        };
        let (text, v) = report(&ev, &ru);
        eprintln!("{text}");
        assert_eq!(v.reference.0, "evolver");
        assert!((v.reference.1.f12 - 3.902434).abs() < 2e-6 && v.reference.1.claim < 2e-4, "{:?}", v.reference);
        let e = v.evolver_stops[0].unwrap();
        assert_eq!(e.level, 2, "{e:?}");
        assert!(v.rust_stops[0].is_none() && v.stop_ratios.is_none(), "{v:?}");
        assert!(!e.resolved && !e.is_reference && e.error > 0.0, "{e:?}");
        let reach = v.rust_reaches.expect("rust within the reference's claim");
        assert_eq!(reach.level, 2);
        let (w, c) = v.ratios.unwrap();
        assert!((w - 32.7 / 236.2).abs() < 1e-9 && (c - 13.6 / 34.7).abs() < 1e-9);
        assert!(v.evolver_stops[1].is_none() && v.rust_stops[1].is_none());
        // --tol 1e-4 not met: the cost reached and why the rows end
        let line = text.lines().find(|l| l.starts_with("--tol 1e-4")).unwrap();
        assert!(line.contains("rust not reached: the cost reached is level 2 (23936 facets) at 32.7 s wall, 13.6 s CPU, claim 1.2e-3; the rows end at the bench's level cap 2"), "{line}");
        assert!(line.contains("evolver not reached: the cost reached is level 3 (98304 facets) at 620.4 s wall, 131.4 s CPU, claim 1.6e-4"), "{line}");
        let stalled = EngineRun { end: RunEnd::LevelIssues { level: 3, issues: vec!["EnergyStalled at |r|/|g| 1.9e-1".into()] }, ..ru.clone() };
        let (text, _) = report(&ev, &stalled);
        assert!(text.contains("the rows end at level 3 did not converge: EnergyStalled at |r|/|g| 1.9e-1"), "{text}");
    }
}
