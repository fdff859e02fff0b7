//! `trimer bench calibrate`: the error bars of the mesh engines' bridge
//! estimates against the exact engine, over a test matrix.
//!
//! Two matrices ([`Matrix`], `--matrix`): **training**, the grid the rule's
//! constants were chosen on (rust: [`THETAS`] x [`GAPS`] x [`VOLUMES`];
//! evolver: [`EVOLVER_FIT`], plus [`EVOLVER_HELD_OUT`] run after the
//! constants were fixed), and **validation**, hidden-style points between
//! the grid's ([`VALIDATION`]: quasi-random over the same box, the evolver
//! on its first [`VALIDATION_EVOLVER`]) that no constant was chosen on.
//! Each is summarised apart, so the validation rows say how the bars do on
//! scenes they were not fitted to.
//!
//! For every scene of the matrix (theta0, s, V, both controls: volume V, or
//! the pressure of the exact bridge of volume V; scenes without an exact
//! stable bridge are skipped), an engine is run through a fixed range of
//! levels once (rust 0..=3; evolver 0..=3, on two threads), and the
//! refinement rule ([`crate::refine::estimate`], with the engine's priors)
//! is applied to every prefix of three or more levels (where a solve may
//! stop). Each such point is a case: its claimed relative error of F12
//! (and of P under volume control) against the actual one. The summary per
//! engine, set, control and quantity: coverage (claimed >= actual) and the
//! pessimism claimed/actual (median, 90th percentile; actual errors below
//! [`ACTUAL_FLOOR`] count as that floor, the exact engine's own accuracy
//! being 1e-10) and the median actual error, for the rule in force and, on
//! the same levels, for the previous rule ([`estimate_session5`], at the
//! stopping points a solve had then: the evolver bridge's first run gave
//! four levels); then the worst cases. The `#raw` lines (also on stderr as
//! they come) carry every scene's levels: `--csv FILE` writes them as a
//! table ([`super::calibration_records`]; the committed ones are in
//! `docs/calibration/`), and `trimer bench calibrate --replay FILE`
//! re-derives the tables from either under the current rule without
//! running an engine.

use std::fmt::Write as _;

use crate::axisym::{solve_bridge, Branch};
use crate::error::{Result, TrimerError};
use crate::evolver::bridge::run_levels;
use crate::evolver::runner::ProcessRunner;
use crate::evolver::EvolverOptions;
use crate::refine::{trailing, Convergence, Priors, PLAUSIBLE_RATIO};
use crate::scene::{Control, Scene};

pub use super::CalibrationMatrix as Matrix;

/// Relative errors below this count as this (the pessimism's denominator).
pub(crate) const ACTUAL_FLOOR: f64 = 1e-8;

/// The rust bridge matrix (issue #13).
pub(crate) const THETAS: [f64; 6] = [0.0, 5.0, 30.0, 45.0, 60.0, 80.0];
pub(crate) const GAPS: [f64; 4] = [0.0, 0.05, 0.1, 0.3];
pub(crate) const VOLUMES: [f64; 4] = [1e-3, 0.01, 0.05, 0.3];

/// A matrix point: (theta0 in degrees, s, V).
pub(crate) type Point = (f64, f64, f64);

/// The validation matrix (theta0, s, V): hidden-style points the rule was
/// not fitted on. Point i (1..=64) of the Halton sequence in bases 2, 3, 5
/// (u, v, w) mapped onto the box: theta0 = 80 u, s = 0.3 (8 v -
/// 1)/7 held at 0 below v = 1/8 (9 of the 64 touching), V = 1e-3 *
/// 300^w (log-uniform over 1e-3..0.3), rounded to 0.1 deg, 1e-3 and three
/// digits; none is a point of the training grid ([`THETAS`], [`GAPS`],
/// [`VOLUMES`]) or of the evolver sets. Fixed before it was first run and
/// never used to choose a constant.
pub(crate) const VALIDATION: [(f64, f64, f64); 64] = [
    (40.0, 0.071, 0.00313), (20.0, 0.186, 0.00979), (60.0, 0.0, 0.0306), (10.0, 0.11, 0.0959),
    (50.0, 0.224, 0.00126), (30.0, 0.033, 0.00393), (70.0, 0.148, 0.0123), (5.0, 0.262, 0.0385),
    (45.0, 0.0, 0.12), (25.0, 0.084, 0.00158), (65.0, 0.198, 0.00494), (15.0, 0.008, 0.0155),
    (55.0, 0.122, 0.0484), (35.0, 0.237, 0.151), (75.0, 0.046, 0.00198), (2.5, 0.16, 0.0062),
    (42.5, 0.275, 0.0194), (22.5, 0.0, 0.0607), (62.5, 0.097, 0.19), (12.5, 0.211, 0.00249),
    (52.5, 0.021, 0.00779), (32.5, 0.135, 0.0244), (72.5, 0.249, 0.0763), (7.5, 0.059, 0.239),
    (47.5, 0.173, 0.00105), (27.5, 0.287, 0.00328), (67.5, 0.0, 0.0102), (17.5, 0.076, 0.0321),
    (57.5, 0.19, 0.1), (37.5, 0.0, 0.00131), (77.5, 0.114, 0.00411), (1.2, 0.228, 0.0129),
    (41.2, 0.038, 0.0403), (21.2, 0.152, 0.126), (61.2, 0.266, 0.00165), (11.2, 0.0, 0.00517),
    (51.2, 0.088, 0.0162), (31.2, 0.203, 0.0506), (71.2, 0.012, 0.158), (6.2, 0.126, 0.00208),
    (46.2, 0.241, 0.00649), (26.2, 0.05, 0.0203), (66.2, 0.165, 0.0636), (16.2, 0.279, 0.199),
    (56.2, 0.0, 0.00261), (36.2, 0.101, 0.00816), (76.2, 0.215, 0.0255), (3.8, 0.025, 0.0799),
    (43.8, 0.139, 0.25), (23.8, 0.253, 0.0011), (63.8, 0.063, 0.00343), (13.8, 0.177, 0.0107),
    (53.8, 0.292, 0.0336), (33.8, 0.0, 0.105), (73.8, 0.08, 0.00138), (8.8, 0.194, 0.00431),
    (48.8, 0.004, 0.0135), (28.8, 0.118, 0.0422), (68.8, 0.232, 0.132), (18.8, 0.042, 0.00173),
    (58.8, 0.156, 0.00541), (38.8, 0.27, 0.0169), (78.8, 0.0, 0.053), (0.6, 0.093, 0.166),
];

/// The evolver bridge runs the first this many [`VALIDATION`] points (each
/// evolver run of levels 0-3 takes seconds to a minute).
pub(crate) const VALIDATION_EVOLVER: usize = 16;

/// The evolver scenes the error rule was fitted on (theta0, s, V): a coarse
/// cut of the matrix plus the scenes whose claims failed before (#13).
pub(crate) const EVOLVER_FIT: [(f64, f64, f64); 10] = [
    (5.0, 0.05, 0.01),
    (5.0, 0.1, 0.05),
    (5.0, 0.3, 0.3),
    (30.0, 0.0, 0.05),
    (45.0, 0.1, 0.01),
    (60.0, 0.05, 0.3),
    (80.0, 0.1, 0.05),
    (60.0, 0.1, 0.05),
    (45.0, 0.05, 0.02),
    (5.0, 0.07, 0.03),
];

/// The evolver scenes held out of the fit (theta0, s, V): the rule's
/// constants were fixed before these were run, so their coverage and
/// pessimism validate it.
pub(crate) const EVOLVER_HELD_OUT: [(f64, f64, f64); 20] = [
    (0.0, 0.0, 0.01),
    (0.0, 0.1, 0.1),
    (0.0, 0.2, 0.3),
    (5.0, 0.0, 0.001),
    (5.0, 0.2, 0.1),
    (15.0, 0.05, 0.05),
    (15.0, 0.3, 0.2),
    (20.0, 0.1, 0.02),
    (30.0, 0.02, 0.003),
    (30.0, 0.1, 0.1),
    (30.0, 0.25, 0.3),
    (45.0, 0.0, 0.2),
    (45.0, 0.15, 0.05),
    (60.0, 0.0, 0.01),
    (60.0, 0.2, 0.2),
    (70.0, 0.05, 0.1),
    (70.0, 0.1, 0.3),
    (80.0, 0.0, 0.03),
    (80.0, 0.05, 0.01),
    (80.0, 0.2, 0.3),
];

/// A mesh engine's levels of one scene: (F12, P, converged) per level.
pub(crate) type Levels = Vec<(f64, f64, bool)>;

/// The engines calibrated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CalEngine {
    Rust,
    Evolver,
    /// The evolver bridge's levels with the contact-line F12 instead of the
    /// virtual-work one it reports (for comparison).
    EvolverContactLine,
}

impl CalEngine {
    const ALL: [CalEngine; 3] = [CalEngine::Rust, CalEngine::Evolver, CalEngine::EvolverContactLine];

    pub(crate) fn name(self) -> &'static str {
        match self {
            CalEngine::Rust => "rust",
            CalEngine::Evolver => "evolver",
            CalEngine::EvolverContactLine => "evolver-contact-line",
        }
    }

    /// The priors the engine's bridge solve estimates with.
    pub(crate) fn priors(self) -> Priors {
        match self {
            CalEngine::Rust => crate::minimizer::bridge::PRIORS,
            CalEngine::Evolver | CalEngine::EvolverContactLine => crate::evolver::bridge::CONVERGENCE,
        }
    }
}

/// A rule: a quantity's levels and its convergence to (value, claimed
/// absolute error).
pub(crate) type Rule = fn(&[f64], Convergence) -> (f64, f64);

/// The rule in force ([`crate::refine::estimate`]).
pub(crate) fn calibrated(x: &[f64], c: Convergence) -> (f64, f64) {
    let e = crate::refine::estimate(x, c);
    (e.value, e.error)
}

/// The rule before the calibration (session 5, kept for the comparison):
/// with an observed plausible ratio r, the bracket from min(r, 4)/1.15 to
/// 2 max(r, 4); the value Richardson's, the error the distance to the
/// bracket's farther end plus the change from the previous levels'
/// extrapolation over (r - 1), or the finest level with |d|/(lo - 1) when
/// that claims less; else the last change (the larger of the last two with
/// three or more levels). Bridges only (no assumed bracket).
pub(crate) fn estimate_session5(x: &[f64], _c: Convergence) -> (f64, f64) {
    let n = x.len();
    let last = x[n - 1];
    if n < 2 {
        return (last, f64::INFINITY);
    }
    let d = last - x[n - 2];
    if d == 0.0 {
        return (last, 0.0);
    }
    let ratio = |x: &[f64]| -> Option<f64> {
        let n = x.len();
        (n >= 3).then(|| (x[n - 2] - x[n - 3]) / (x[n - 1] - x[n - 2])).filter(|r| PLAUSIBLE_RATIO.contains(r))
    };
    let bracket = |r: f64| ((r.min(4.0) / 1.15).max(1.0 + 1e-9), 2.0 * r.max(4.0));
    let ext = |x: &[f64]| -> Option<f64> {
        let r = ratio(x)?;
        let d = x[x.len() - 1] - x[x.len() - 2];
        Some(x[x.len() - 1] + d / (r - 1.0))
    };
    match ratio(x) {
        Some(r) => {
            let (lo, hi) = bracket(r);
            let s = 1.0 / (r - 1.0);
            let half = d.abs() * (1.0 / (lo - 1.0) - s).max(s - 1.0 / (hi - 1.0));
            let raw = d.abs() / (lo - 1.0);
            let value = last + d * s;
            let check = ext(&x[..n - 1]).map_or(raw, |p| (value - p).abs() / (r - 1.0));
            if half + check < raw { (value, half + check) } else { (last, raw) }
        }
        None if n >= 3 => (last, d.abs().max((x[n - 2] - x[n - 3]).abs())),
        None => (last, d.abs()),
    }
}

/// One scene's run: where, the exact (F12, P), the levels.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Run {
    pub(crate) engine: CalEngine,
    pub(crate) theta: f64,
    pub(crate) gap: f64,
    pub(crate) volume: f64,
    pub(crate) pressure_control: bool,
    pub(crate) exact: (f64, f64),
    pub(crate) levels: Levels,
}

/// Which set of the calibration a scene belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Set {
    /// The training grid (rust) or [`EVOLVER_FIT`] (evolver): the rule's
    /// constants were chosen on these.
    Fit,
    /// [`EVOLVER_HELD_OUT`]: evolver scenes run after the constants were fixed.
    HeldOut,
    /// [`VALIDATION`]: hidden-style points, never used to choose a constant.
    Validation,
}

impl Set {
    fn name(self, engine: CalEngine) -> &'static str {
        match (self, engine) {
            (Set::Fit, CalEngine::Rust) => "training",
            (Set::Fit, _) => "fit",
            (Set::HeldOut, _) => "held-out",
            (Set::Validation, _) => "validation",
        }
    }
}

impl Run {
    /// The set the scene belongs to (by its point; the sets are disjoint).
    pub(crate) fn set(&self) -> Set {
        let at = (self.theta, self.gap, self.volume);
        if VALIDATION.contains(&at) {
            Set::Validation
        } else if self.engine != CalEngine::Rust && EVOLVER_HELD_OUT.contains(&at) {
            Set::HeldOut
        } else {
            Set::Fit
        }
    }

    /// The `#raw` line: engine theta0 s V V|P exact F12, P, then F12 P
    /// converged per level.
    pub(crate) fn raw(&self) -> String {
        // {:e}: the shortest form that reads back to the same f64
        let mut line = format!(
            "#raw {} {} {} {} {} {:e} {:e}",
            self.engine.name(),
            self.theta,
            self.gap,
            self.volume,
            if self.pressure_control { "P" } else { "V" },
            self.exact.0,
            self.exact.1
        );
        for l in &self.levels {
            let _ = write!(line, " {:e} {:e} {}", l.0, l.1, u8::from(l.2));
        }
        line
    }

    /// A `#raw` line read back (None: not one).
    pub(crate) fn parse(line: &str) -> Option<Run> {
        let t: Vec<&str> = line.strip_prefix("#raw ")?.split_whitespace().collect();
        let name = *t.first()?;
        let engine = CalEngine::ALL.into_iter().find(|e| e.name() == name)?;
        let num = |i: usize| t.get(i).and_then(|v| v.parse::<f64>().ok());
        let rest = t.get(7..)?;
        if rest.len() % 3 != 0 {
            return None;
        }
        let levels = rest.chunks(3).map(|c| Some((c[0].parse().ok()?, c[1].parse().ok()?, c[2] == "1"))).collect::<Option<Levels>>()?;
        Some(Run { engine, theta: num(1)?, gap: num(2)?, volume: num(3)?, pressure_control: *t.get(4)? == "P", exact: (num(5)?, num(6)?), levels })
    }

    /// The cases of this run under `rule`: every prefix of `first` or more
    /// levels.
    pub(crate) fn cases(&self, rule: Rule, first: usize) -> Vec<Case> {
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        let priors = self.engine.priors();
        (first..=self.levels.len())
            .map(|n| {
                let run = trailing(&self.levels[..n], |l| l.2);
                let f: Vec<f64> = run.iter().map(|l| l.0).collect();
                let p: Vec<f64> = run.iter().map(|l| l.1).collect();
                let (fv, fe) = rule(&f, priors.forces);
                let (pv, pe) = rule(&p, priors.pressure);
                Case {
                    theta: self.theta,
                    gap: self.gap,
                    volume: self.volume,
                    pressure_control: self.pressure_control,
                    levels: n,
                    f12: (fe / fv.abs(), rel(fv, self.exact.0)),
                    pressure: (!self.pressure_control).then(|| (pe / pv.abs(), rel(pv, self.exact.1))),
                }
            })
            .collect()
    }
}

/// One calibration point: a scene, a prefix of its levels, and the claimed
/// and actual relative errors.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Case {
    pub(crate) theta: f64,
    pub(crate) gap: f64,
    pub(crate) volume: f64,
    pub(crate) pressure_control: bool,
    pub(crate) levels: usize,
    /// (claimed, actual) of F12.
    pub(crate) f12: (f64, f64),
    /// (claimed, actual) of P, under volume control.
    pub(crate) pressure: Option<(f64, f64)>,
}

/// Coverage and pessimism of (claimed, actual) pairs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Summary {
    pub(crate) points: usize,
    pub(crate) covered: usize,
    pub(crate) median: f64,
    pub(crate) p90: f64,
    /// The median actual error (how good the values are).
    pub(crate) actual_median: f64,
}

impl Summary {
    pub(crate) fn of(pairs: &[(f64, f64)]) -> Summary {
        let covered = pairs.iter().filter(|(c, a)| c >= a).count();
        let quantile = |mut v: Vec<f64>, f: f64| {
            v.sort_by(f64::total_cmp);
            if v.is_empty() { f64::NAN } else { v[((v.len() - 1) as f64 * f).round() as usize] }
        };
        let r: Vec<f64> = pairs.iter().map(|(c, a)| c / a.max(ACTUAL_FLOOR)).collect();
        let actual_median = quantile(pairs.iter().map(|p| p.1).collect(), 0.5);
        Summary { points: pairs.len(), covered, median: quantile(r.clone(), 0.5), p90: quantile(r, 0.9), actual_median }
    }
    pub(crate) fn coverage(&self) -> f64 {
        self.covered as f64 / self.points.max(1) as f64
    }

    /// The summary line the matrix prints after `label` (`# ENGINE ...`).
    pub(crate) fn line(&self, label: &str) -> String {
        format!(
            "# {label}: {:>4} points, covered {:>5.1}%, claimed/actual median {:>7.2}, p90 {:>8.2}; actual median {:.1e}",
            self.points,
            100.0 * self.coverage(),
            self.median,
            self.p90,
            self.actual_median
        )
    }
}

/// The exact reference of a matrix scene: the scene, and (F12, P); None when
/// the exact engine has no stable bridge there.
fn reference(theta: f64, gap: f64, volume: f64, pressure_control: bool) -> Result<Option<(Scene, (f64, f64))>> {
    let t = theta.to_radians();
    let b = match solve_bridge(gap, t, Control::Volume(volume), Branch::Stable) {
        Ok(b) => b,
        Err(TrimerError::NoSolution(_)) => return Ok(None),
        Err(e) => return Err(e),
    };
    if !pressure_control {
        return Ok(Some((Scene::two_beads(gap, theta, Control::Volume(volume))?, (b.force, b.pressure))));
    }
    let control = Control::Pressure(b.pressure);
    match solve_bridge(gap, t, control, Branch::Stable) {
        Ok(bp) => Ok(Some((Scene::two_beads(gap, theta, control)?, (bp.force, bp.pressure)))),
        Err(TrimerError::NoSolution(_)) => Ok(None),
        Err(e) => Err(e),
    }
}

/// The rust bridge's levels 0..=`max_level` of a scene, by the path `solve
/// --engine rust` takes (Newton, and the normal-mode and CG redos where it
/// finds no step: [`crate::minimizer::bridge::solve_with_fallbacks`]).
pub(crate) fn rust_levels(scene: &Scene, max_level: u32) -> Result<Levels> {
    let (b, _) = crate::minimizer::bridge::solve_with_fallbacks(scene, max_level, 0.0)?;
    Ok(b.levels.iter().map(|l| (l.f12, l.pressure, true)).collect())
}

/// The rust bridge's run at one matrix scene (None: skipped, no exact
/// bridge; an engine error is returned).
#[cfg(test)]
pub(crate) fn rust_run(theta: f64, gap: f64, volume: f64, pressure_control: bool, max_level: u32) -> Result<Option<Run>> {
    let Some((scene, exact)) = reference(theta, gap, volume, pressure_control)? else { return Ok(None) };
    let levels = rust_levels(&scene, max_level)?;
    Ok(Some(Run { engine: CalEngine::Rust, theta, gap, volume, pressure_control, exact, levels }))
}

/// What one engine's part of the matrix gave.
#[derive(Default)]
pub(crate) struct Tally {
    scenes: usize,
    skipped: usize,
    /// Refused by the engine before any work (a pressure not stable at fixed P).
    refused: usize,
    failed: Vec<String>,
    pub(crate) runs: Vec<Run>,
}

impl Tally {
    fn absorb(&mut self, o: Tally) {
        self.scenes += o.scenes;
        self.skipped += o.skipped;
        self.refused += o.refused;
        self.failed.extend(o.failed);
        self.runs.extend(o.runs);
    }

    /// Records one run (its `#raw` line on stderr as it comes too: a long
    /// matrix run leaves its data behind).
    fn record(&mut self, run: Run) {
        eprintln!("{}", run.raw());
        self.runs.push(run);
    }
}

/// The summary lines of `runs` under `rule` (cases from `first` levels):
/// per control and quantity.
pub(crate) fn summaries(runs: &[&Run], rule: Rule, first: usize) -> Vec<(&'static str, &'static str, Summary)> {
    let mut out = Vec::new();
    for (ctl, pc) in [("V", false), ("P", true)] {
        let cases: Vec<Case> = runs.iter().filter(|r| r.pressure_control == pc).flat_map(|r| r.cases(rule, first)).collect();
        let f: Vec<(f64, f64)> = cases.iter().map(|c| c.f12).collect();
        let p: Vec<(f64, f64)> = cases.iter().filter_map(|c| c.pressure).collect();
        out.push((ctl, "F12", Summary::of(&f)));
        if !pc {
            out.push((ctl, "P", Summary::of(&p)));
        }
    }
    out
}

/// Where a solve with the session-5 rule could stop: the rust bridge after
/// three levels, the evolver bridge after its first run's four.
fn session5_first(engine: CalEngine) -> usize {
    if engine == CalEngine::Rust { 3 } else { 4 }
}

fn print_summaries(out: &mut String, engine: CalEngine, set: &str, runs: &[&Run]) {
    for (rule_name, rule, first) in [("calibrated", calibrated as Rule, 3), ("session-5", estimate_session5 as Rule, session5_first(engine))] {
        for (ctl, q, s) in summaries(runs, rule, first) {
            if s.points == 0 {
                continue;
            }
            let _ = writeln!(out, "{}", s.line(&format!("{} {set} {rule_name:>10} ctl {ctl} {q:>3}", engine.name())));
        }
    }
}

fn print_part(out: &mut String, engine: CalEngine, t: &Tally) {
    let _ = writeln!(out, "\n## {} bridge: {} scenes, {} skipped (no exact stable bridge), {} refused (not stable at fixed P, or near its fold), {} failed", engine.name(), t.scenes, t.skipped, t.refused, t.failed.len());
    for f in &t.failed {
        let _ = writeln!(out, "#   failed: {f}");
    }
    let _ = writeln!(out, "{:>6} {:>5} {:>6} {:>4} {:>3} {:>10} {:>10} {:>8} {:>10} {:>10}", "theta", "s", "V", "ctl", "n", "F12_claim", "F12_actual", "ratio", "P_claim", "P_actual");
    let mut all = Vec::new();
    for r in &t.runs {
        for c in r.cases(calibrated, 3) {
            let (pc, pa) = c.pressure.map_or((String::from("-"), String::from("-")), |(a, b)| (format!("{a:.2e}"), format!("{b:.2e}")));
            let under = c.f12.0 < c.f12.1 || c.pressure.is_some_and(|(a, b)| a < b);
            let _ = writeln!(
                out,
                "{:>6} {:>5} {:>6} {:>4} {:>3} {:>10.2e} {:>10.2e} {:>8.2} {:>10} {:>10}{}",
                c.theta,
                c.gap,
                c.volume,
                if c.pressure_control { "P" } else { "V" },
                c.levels,
                c.f12.0,
                c.f12.1,
                c.f12.0 / c.f12.1.max(ACTUAL_FLOOR),
                pc,
                pa,
                if under { "  UNDER" } else { "" }
            );
            all.push(c);
        }
    }
    for r in &t.runs {
        let _ = writeln!(out, "{}", r.raw());
    }
    // per set (training and validation apart), then all together when
    // there is more than one
    let runs: Vec<&Run> = t.runs.iter().collect();
    let mut sets: Vec<Set> = Vec::new();
    for r in &runs {
        if !sets.contains(&r.set()) {
            sets.push(r.set());
        }
    }
    sets.sort_by_key(|s| *s as u8);
    for set in &sets {
        let part: Vec<&Run> = runs.iter().copied().filter(|r| r.set() == *set).collect();
        print_summaries(out, engine, set.name(engine), &part);
    }
    if sets.len() > 1 {
        print_summaries(out, engine, "all", &runs);
    }
    // the worst cases: the smallest claimed/actual, F12 and P together
    let mut worst: Vec<(f64, String)> = all
        .iter()
        .flat_map(|c| {
            let at = format!("theta {} s {} V {} ctl {} n {}", c.theta, c.gap, c.volume, if c.pressure_control { "P" } else { "V" }, c.levels);
            let f = (c.f12.0 / c.f12.1.max(ACTUAL_FLOOR), format!("{at} F12 claimed {:.2e} actual {:.2e}", c.f12.0, c.f12.1));
            std::iter::once(f).chain(c.pressure.map(|p| (p.0 / p.1.max(ACTUAL_FLOOR), format!("{at} P claimed {:.2e} actual {:.2e}", p.0, p.1))))
        })
        .collect();
    worst.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (ratio, w) in worst.iter().take(5) {
        let _ = writeln!(out, "# {} worst: {w} (claimed/actual {ratio:.2})", engine.name());
    }
}

/// Runs a matrix. Training: the rust bridge over the grid ([`THETAS`] x
/// [`GAPS`] x [`VOLUMES`], levels 0..=3), the evolver bridge over
/// [`EVOLVER_FIT`] and [`EVOLVER_HELD_OUT`]; validation: the rust bridge
/// over [`VALIDATION`], the evolver bridge over its first
/// [`VALIDATION_EVOLVER`] points (levels 0..=[`EVOLVER_MAX_LEVEL`], both
/// controls, evolver only when it is found); then the matrix's three-bridge
/// part ([`super::calibrate_bridges`]).
pub(crate) fn run(opts: &EvolverOptions, matrix: Matrix) -> Result<String> {
    let mut out = String::new();
    let _ = writeln!(out, "# calibration of the F12 and P error bars against the exact engine, {} matrix (relative errors; n = levels used)", matrix.name());
    let (rust, first, second): (Vec<Point>, Vec<Point>, Vec<Point>) = match matrix {
        Matrix::Training => {
            let grid = THETAS.iter().flat_map(|&t| GAPS.iter().flat_map(move |&g| VOLUMES.iter().map(move |&v| (t, g, v)))).collect();
            (grid, EVOLVER_FIT.to_vec(), EVOLVER_HELD_OUT.to_vec())
        }
        Matrix::Validation => {
            let ev = &VALIDATION[..VALIDATION_EVOLVER];
            // the evolver points alternately on the two threads
            (VALIDATION.to_vec(), ev.iter().copied().step_by(2).collect(), ev.iter().copied().skip(1).step_by(2).collect())
        }
    };
    // the evolver part first: its data is the costly one (on stderr as it comes)
    let evolver = evolver_part(opts, &first, &second)?;
    out.push_str(&rust_part(&rust)?);
    out.push_str(&evolver);
    out.push_str(&super::calibrate_bridges::run(opts, matrix)?);
    Ok(out)
}

/// The tables of a previous run's `#raw` lines under the current rule.
pub(crate) fn replay(text: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# calibration replayed from #raw lines (relative errors; n = levels used)");
    for engine in CalEngine::ALL {
        // a line may be there twice (stderr and stdout of one run)
        let mut runs: Vec<Run> = Vec::new();
        for r in text.lines().filter_map(Run::parse).filter(|r| r.engine == engine) {
            if !runs.contains(&r) {
                runs.push(r);
            }
        }
        let t = Tally { scenes: runs.len(), runs, ..Tally::default() };
        if !t.runs.is_empty() {
            print_part(&mut out, engine, &t);
        }
    }
    super::calibrate_bridges::replay(text, &mut out);
    out
}

/// The rust bridge over `scenes` (theta0, s, V), both controls.
pub(crate) fn rust_part(scenes: &[(f64, f64, f64)]) -> Result<String> {
    let mut out = String::new();
    let mut rust = Tally::default();
    for &(theta, gap, volume) in scenes {
        for pc in [false, true] {
            rust.scenes += 1;
            let Some((scene, exact)) = reference(theta, gap, volume, pc)? else {
                rust.skipped += 1;
                continue;
            };
            match rust_levels(&scene, 3) {
                Ok(levels) => rust.record(Run { engine: CalEngine::Rust, theta, gap, volume, pressure_control: pc, exact, levels }),
                // refused: not stable at fixed pressure (see minimizer::bridge::start_mesh)
                // or too close to the pressure fold (minimizer::bridge::MIN_PRESSURE_STIFFNESS)
                Err(TrimerError::NoSolution(_) | TrimerError::Unsupported { .. }) => rust.refused += 1,
                Err(e) => rust.failed.push(format!("theta {theta} s {gap} V {volume} {}: {e}", if pc { "P" } else { "V" })),
            }
        }
    }
    print_part(&mut out, CalEngine::Rust, &rust);
    Ok(out)
}

/// The finest evolver level of the matrix: a solve at the default --tol
/// stops at or before it.
pub(crate) const EVOLVER_MAX_LEVEL: u32 = 3;

/// The evolver bridge's virtual-work and contact-line tallies over `scenes`.
fn evolver_scenes(scenes: &[(f64, f64, f64)], o: &EvolverOptions, runner: &ProcessRunner) -> Result<(Tally, Tally)> {
    let mut ev = Tally::default();
    let mut cl = Tally::default();
    for &(theta, gap, volume) in scenes {
        for pc in [false, true] {
            ev.scenes += 1;
            cl.scenes += 1;
            let Some((scene, exact)) = reference(theta, gap, volume, pc)? else {
                ev.skipped += 1;
                cl.skipped += 1;
                continue;
            };
            match run_levels(&scene, o, runner) {
                Ok(br) => {
                    let run = |engine: CalEngine, levels: Levels| Run { engine, theta, gap, volume, pressure_control: pc, exact, levels };
                    ev.record(run(CalEngine::Evolver, br.levels.iter().map(|l| (l.f12, l.pressure, l.converged())).collect()));
                    cl.record(run(CalEngine::EvolverContactLine, br.levels.iter().map(|l| (l.f12_contact, l.pressure, l.converged())).collect()));
                }
                Err(e) => ev.failed.push(format!("theta {theta} s {gap} V {volume} {}: {e}", if pc { "P" } else { "V" })),
            }
        }
    }
    Ok((ev, cl))
}

/// The evolver bridge over two lists of scenes, one thread each (nothing
/// without evolver).
pub(crate) fn evolver_part(opts: &EvolverOptions, first: &[(f64, f64, f64)], second: &[(f64, f64, f64)]) -> Result<String> {
    let mut out = String::new();
    let runner = match ProcessRunner::locate(opts.evolver.clone(), opts.precision, opts.keep.clone()) {
        Ok(r) => r,
        Err(e) => {
            let _ = writeln!(out, "\n# evolver not available ({e}): rust part only");
            return Ok(out);
        }
    };
    let o = EvolverOptions { tol: 1e-12, max_refinements: opts.max_refinements.min(EVOLVER_MAX_LEVEL), check_energy: false, ..opts.clone() };
    // the two sets on two threads (one evolver process each)
    let (a, b) = std::thread::scope(|sc| {
        let a = sc.spawn(|| evolver_scenes(first, &o, &runner));
        let b = evolver_scenes(second, &o, &runner);
        (a.join().expect("the first list's thread"), b)
    });
    let ((mut ev, mut cl), (ev2, cl2)) = (a?, b?);
    ev.absorb(ev2);
    cl.absorb(cl2);
    print_part(&mut out, CalEngine::Evolver, &ev);
    print_part(&mut out, CalEngine::EvolverContactLine, &cl);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The evolver part of the matrix alone (costly: 20-40 min on a loaded
    /// machine, two evolver processes).
    #[test]
    #[ignore]
    fn evolver_part_prints() {
        println!("{}", evolver_part(&EvolverOptions::default(), &EVOLVER_FIT, &EVOLVER_HELD_OUT).unwrap());
    }

    /// A slice of the matrix in the default suite (about 2 s): the rust
    /// bridge at six scenes (theta0 0-45, s 0-0.3, V 0.01-0.3, both
    /// controls), levels 0-3, every stopping point (3 and 4 levels) of F12
    /// and P. The calibrated rule covers every one of them and is at most
    /// about ten times pessimistic (measured: median 9.6, p90 23.5, with the
    /// single-ratio floor of refine; 3.8 and 10.8 without it); the rule it
    /// replaced, on the same levels, also covered them but claimed median
    /// 56x, p90 320x the actual error, and fails these bounds.
    #[test]
    fn the_rust_bridge_error_bars_cover_a_slice_of_the_matrix_and_are_not_grossly_pessimistic() {
        let mut runs = Vec::new();
        for (theta, gap, volume, pc) in [(5.0, 0.1, 0.05, false), (30.0, 0.0, 0.05, true), (45.0, 0.05, 0.01, false), (0.0, 0.05, 0.01, false), (30.0, 0.1, 0.3, false), (5.0, 0.3, 0.3, true)] {
            runs.push(rust_run(theta, gap, volume, pc, 3).unwrap().expect("an exact bridge"));
        }
        let pairs = |rule: Rule| -> Vec<(f64, f64)> {
            runs.iter().flat_map(|r| r.cases(rule, 3)).flat_map(|c| std::iter::once(c.f12).chain(c.pressure)).collect()
        };
        let new = Summary::of(&pairs(calibrated));
        assert_eq!(new.points, 20, "{new:?}");
        assert_eq!(new.covered, new.points, "{:?}", pairs(calibrated));
        assert!(new.median < 12.0 && new.p90 < 40.0, "{new:?} {:?}", pairs(calibrated));
        let old = Summary::of(&pairs(estimate_session5));
        assert!(old.median > 12.0 || old.p90 > 40.0, "the previous rule passes too: {old:?}");
    }

    /// Three of the 39 matrix scenes at theta0 45-80 that failed in session
    /// 6 (the matrix ran Newton alone; Newton finds no step there, the
    /// user's solve redoes it by normal-mode Newton): they solve through
    /// the path `solve --engine rust` takes, and every stopping point's F12
    /// and P claims cover the exact engine (about 2 s of CPU in all).
    #[test]
    fn former_matrix_failures_at_large_angles_solve_within_their_claims() {
        for (theta, gap, volume) in [(60.0, 0.0, 0.05), (60.0, 0.05, 0.05), (80.0, 0.0, 0.05)] {
            let run = rust_run(theta, gap, volume, false, 3).unwrap().expect("an exact bridge");
            for c in run.cases(calibrated, 3) {
                let p = c.pressure.expect("volume control");
                assert!(c.f12.0 >= c.f12.1 && p.0 >= p.1, "{c:?}");
            }
        }
    }

    /// The two guards against silent wrong answers that the fallbacks made
    /// necessary: a pressure near the fold is refused before any work
    /// (theta0 5, s 0.05, the pressure of V = 1e-3: relative stiffness
    /// 0.02; the matrix had F12 8% off, claimed 0.5-1.6%), and a solve that
    /// slides to another state ends typed (theta0 0, s 0.1, V 1e-3, 2%
    /// inside the rupture gap: F12 0.03 for the exact 0.21, P > 0).
    #[test]
    fn a_pressure_near_its_fold_is_refused_and_a_drift_is_an_error() {
        let (scene, _) = reference(5.0, 0.05, 1e-3, true).unwrap().expect("an exact bridge");
        let t = std::time::Instant::now();
        let e = rust_levels(&scene, 3).unwrap_err();
        assert!(matches!(e, TrimerError::Unsupported { .. }) && e.to_string().contains("pressure fold"), "{e}");
        assert!(t.elapsed().as_secs_f64() < 0.5, "refused before any work");
        let (scene, _) = reference(0.0, 0.1, 1e-3, false).unwrap().expect("an exact bridge");
        let e = rust_levels(&scene, 3).unwrap_err();
        assert!(matches!(e, TrimerError::NotConverged { .. }) && e.to_string().contains("left the bridge it started on"), "{e}");
    }

    /// The validation points are none of the training grid's or the
    /// evolver sets' (so a run's set follows from its point), and lie in
    /// the box.
    #[test]
    fn validation_points_are_new_and_in_the_box() {
        for &(t, s, v) in &VALIDATION {
            let grid = THETAS.contains(&t) && GAPS.contains(&s) && VOLUMES.contains(&v);
            assert!(!grid && !EVOLVER_FIT.contains(&(t, s, v)) && !EVOLVER_HELD_OUT.contains(&(t, s, v)), "{t} {s} {v}");
            assert!((0.0..=80.0).contains(&t) && (0.0..=0.3).contains(&s) && (1e-3..=0.3).contains(&v), "{t} {s} {v}");
        }
        let touching = VALIDATION.iter().filter(|p| p.1 == 0.0).count();
        assert_eq!(touching, 9);
    }

    #[test]
    fn raw_lines_replay_to_the_same_runs() {
        let run = Run { engine: CalEngine::Evolver, theta: 45.0, gap: 0.15, volume: 0.05, pressure_control: true, exact: (3.1, -4.2), levels: vec![(3.0, -4.0, true), (3.05, -4.1, false), (3.0812345678901234, -4.15, true)] };
        let back = Run::parse(&run.raw()).expect("a raw line");
        assert_eq!(back, run);
        assert_eq!(back.set(), Set::HeldOut);
        assert_eq!(Run::parse("#raw nonsense 1 2"), None);
        let text = replay(&format!("{}\n{}\n", run.raw(), run.raw()));
        assert!(text.contains("## evolver bridge: 1 scenes"), "{text}");
    }
}
