//! The three-bridge slice of `trimer bench calibrate`: the per-force error
//! bars (F12, F13, F23, and P under volume control) of the evolver and rust
//! three-bridge solves (`--morphology bridges`) against the exact engine
//! (three independent axisymmetric bridges at one common pressure,
//! [`crate::axisym::bridges`]).
//!
//! The matrix ([`SCENES`]): gaps symmetric about bead 3 (s13 = s23: the
//! quarter model) and asymmetric (the half model), theta0 5 and 30 deg, two
//! volumes, both controls (volume V, or the exact ensemble's pressure at
//! V); the validation matrix's ([`VALIDATION_SCENES`], `--matrix
//! validation`): six other gap sets, five asymmetric, at theta0 10-40. Each engine runs levels 0..=3 once (tolerance 1e-12); the rule in
//! force ([`crate::refine::estimate`] with the solver's own priors) is
//! applied to every prefix of three or more converged levels, each prefix a
//! case per quantity. The summary per engine, control and quantity is the
//! two-bead part's: coverage (claimed >= actual) and the pessimism
//! claimed/actual (median, 90th percentile). `#raw3` lines carry the levels
//! for `--replay`.

use std::fmt::Write as _;

use super::calibrate::{Summary, ACTUAL_FLOOR};
use crate::error::{Result, TrimerError};
use crate::evolver::runner::ProcessRunner;
use crate::evolver::EvolverOptions;
use crate::minimizer::Settings;
use crate::refine::{trailing, Priors};
use crate::scene::{Control, Gaps3, Morphology, Scene};

/// The three-bridge matrix: (s12, s13, s23), theta0 (deg), V.
pub const SCENES: [([f64; 3], f64, f64); 8] = [
    ([0.1, 0.05, 0.05], 5.0, 0.1),
    ([0.1, 0.05, 0.05], 30.0, 0.1),
    ([0.1, 0.05, 0.05], 5.0, 0.06),
    ([0.1, 0.05, 0.05], 30.0, 0.06),
    ([0.1, 0.05, 0.0], 5.0, 0.1),
    ([0.1, 0.05, 0.0], 30.0, 0.1),
    ([0.1, 0.0, 0.0], 5.0, 0.116),
    ([0.05, 0.05, 0.05], 30.0, 0.05),
];

/// The three-bridge validation scenes: gap sets between the training
/// ones, five of six asymmetric (s13 != s23: the half model), at contact
/// angles and volumes the training set does not have, each with a stable
/// exact ensemble whose caps stay 8 deg or more apart (at s = (0.05, 0.1,
/// 0.2) the ensemble is stable only from V = 0.214 at theta0 5, where the
/// caps on bead 1 already meet: evolver's level 2 reports them coalesced);
/// never used to choose a constant.
pub(crate) const VALIDATION_SCENES: [([f64; 3], f64, f64); 6] = [
    ([0.05, 0.07, 0.1], 10.0, 0.1),
    ([0.1, 0.05, 0.15], 20.0, 0.15),
    ([0.02, 0.08, 0.04], 40.0, 0.1),
    ([0.08, 0.0, 0.12], 20.0, 0.15),
    ([0.1, 0.12, 0.08], 10.0, 0.15),
    ([0.15, 0.07, 0.07], 40.0, 0.15),
];

/// The quantities, in the order of [`Levels3`]' arrays.
const NAMES: [&str; 4] = ["F12", "F13", "F23", "P"];

/// A three-bridge engine's levels: (F12, F13, F23, P) and converged, per level.
pub(crate) type Levels3 = Vec<([f64; 4], bool)>;

/// The three-bridge engines calibrated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Engine3 {
    Rust,
    Evolver,
}

impl Engine3 {
    const ALL: [Engine3; 2] = [Engine3::Rust, Engine3::Evolver];

    pub(crate) fn name(self) -> &'static str {
        match self {
            Engine3::Rust => "rust-bridges",
            Engine3::Evolver => "evolver-bridges",
        }
    }

    /// The priors the engine's three-bridge solve estimates with.
    pub(crate) fn priors(self) -> Priors {
        match self {
            Engine3::Rust => crate::minimizer::bridges::PRIORS,
            Engine3::Evolver => crate::evolver::bridge::CONVERGENCE,
        }
    }
}

/// One scene's run: where, the exact (F12, F13, F23, P), the levels.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Run3 {
    pub(crate) engine: Engine3,
    pub(crate) gaps: [f64; 3],
    pub(crate) theta: f64,
    pub(crate) volume: f64,
    pub(crate) pressure_control: bool,
    pub(crate) exact: [f64; 4],
    pub(crate) levels: Levels3,
}

/// One case: a scene, a prefix of its levels, (claimed, actual) relative
/// error per quantity (None: P under pressure control).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Case3 {
    pub(crate) levels: usize,
    pub(crate) errors: [Option<(f64, f64)>; 4],
}

impl Run3 {
    /// `#raw3 engine theta0 s12 s13 s23 V V|P`, the exact four, then F12 F13
    /// F23 P converged per level.
    pub(crate) fn raw(&self) -> String {
        let mut line = format!(
            "#raw3 {} {} {} {} {} {} {}",
            self.engine.name(),
            self.theta,
            self.gaps[0],
            self.gaps[1],
            self.gaps[2],
            self.volume,
            if self.pressure_control { "P" } else { "V" }
        );
        for x in self.exact {
            let _ = write!(line, " {x:e}");
        }
        for (q, c) in &self.levels {
            for x in q {
                let _ = write!(line, " {x:e}");
            }
            let _ = write!(line, " {}", u8::from(*c));
        }
        line
    }

    pub(crate) fn parse(line: &str) -> Option<Run3> {
        let t: Vec<&str> = line.strip_prefix("#raw3 ")?.split_whitespace().collect();
        let name = *t.first()?;
        let engine = Engine3::ALL.into_iter().find(|e| e.name() == name)?;
        let num = |i: usize| t.get(i).and_then(|v| v.parse::<f64>().ok());
        let exact = [num(7)?, num(8)?, num(9)?, num(10)?];
        let rest = t.get(11..)?;
        if rest.len() % 5 != 0 {
            return None;
        }
        let levels = rest
            .chunks(5)
            .map(|c| Some(([c[0].parse().ok()?, c[1].parse().ok()?, c[2].parse().ok()?, c[3].parse().ok()?], c[4] == "1")))
            .collect::<Option<Levels3>>()?;
        Some(Run3 { engine, theta: num(1)?, gaps: [num(2)?, num(3)?, num(4)?], volume: num(5)?, pressure_control: *t.get(6)? == "P", exact, levels })
    }

    /// The cases under the rule in force with `priors`: every prefix of
    /// three or more levels (its trailing converged run estimated).
    pub(crate) fn cases(&self, priors: Priors) -> Vec<Case3> {
        (3..=self.levels.len())
            .map(|n| {
                let run = trailing(&self.levels[..n], |l| l.1);
                let errors = std::array::from_fn(|q| {
                    if q == 3 && self.pressure_control {
                        return None;
                    }
                    let c = if q == 3 { priors.pressure } else { priors.forces };
                    let x: Vec<f64> = run.iter().map(|l| l.0[q]).collect();
                    let e = crate::refine::estimate(&x, c);
                    Some((e.error / e.value.abs(), ((e.value - self.exact[q]) / self.exact[q]).abs()))
                });
                Case3 { levels: n, errors }
            })
            .collect()
    }

    /// Whether the scene is one of [`VALIDATION_SCENES`].
    pub(crate) fn validation(&self) -> bool {
        VALIDATION_SCENES.contains(&(self.gaps, self.theta, self.volume))
    }

    fn at(&self) -> String {
        format!("theta {} s {:?} V {} ctl {}", self.theta, self.gaps, self.volume, if self.pressure_control { "P" } else { "V" })
    }
}

/// The exact ensemble of a matrix scene (the scene at V or at the exact P
/// of V) and its (F12, F13, F23, P); None: no stable exact ensemble.
fn reference(gaps: [f64; 3], theta: f64, volume: f64, pressure_control: bool) -> Result<Option<(Scene, [f64; 4])>> {
    let t = theta.to_radians();
    let exact = |control: Control| crate::axisym::bridges::solve(gaps, t, control, crate::axisym::Branch::Stable);
    let b = match exact(Control::Volume(volume)) {
        Ok(b) if b.verdict.stable => b,
        Ok(_) | Err(TrimerError::NoSolution(_) | TrimerError::VolumeExchange { .. }) => return Ok(None),
        Err(e) => return Err(e),
    };
    let control = if pressure_control { Control::Pressure(b.pressure) } else { Control::Volume(volume) };
    let b = if pressure_control { exact(control)? } else { b };
    let g = Gaps3 { s12: gaps[0], s13: gaps[1], s23: gaps[2] };
    let scene = Scene::three_beads(g, theta, control, Morphology::Bridges)?;
    Ok(Some((scene, [b.bridges[0].force, b.bridges[1].force, b.bridges[2].force, b.pressure])))
}

/// The levels 0..=3 of one engine at a scene.
fn levels(engine: Engine3, scene: &Scene, runner: Option<&ProcessRunner>, opts: &EvolverOptions) -> Result<Levels3> {
    let four = |p: &crate::forces::PairForces, pressure: f64| [p.f12, p.f13.unwrap_or(f64::NAN), p.f23.unwrap_or(f64::NAN), pressure];
    match engine {
        Engine3::Rust => {
            let b = crate::minimizer::bridges::solve(scene, 3, 0.0, false, &Settings::default())?;
            Ok(b.levels.iter().map(|l| (four(&l.pairs, l.pressure), l.issues.is_empty())).collect())
        }
        Engine3::Evolver => {
            let runner = runner.expect("evolver located");
            let o = EvolverOptions { tol: 1e-12, max_refinements: 3, check_energy: false, ..opts.clone() };
            let r = crate::evolver::bridges::run_levels(scene, &o, runner)?;
            Ok(r.levels.iter().map(|l| (four(&l.pairs, l.pressure), l.converged())).collect())
        }
    }
}

/// Runs one engine over `scenes`, both controls: the runs (their `#raw3`
/// lines on stderr as they come) and the failures.
fn engine_runs(engine: Engine3, scenes: &[([f64; 3], f64, f64)], runner: Option<&ProcessRunner>, opts: &EvolverOptions) -> Result<(Vec<Run3>, Vec<String>, usize)> {
    let (mut runs, mut failed, mut skipped) = (Vec::new(), Vec::new(), 0);
    for &(gaps, theta, volume) in scenes {
        for pc in [false, true] {
            let Some((scene, exact)) = reference(gaps, theta, volume, pc)? else {
                skipped += 1;
                continue;
            };
            match levels(engine, &scene, runner, opts) {
                Ok(levels) => {
                    let run = Run3 { engine, gaps, theta, volume, pressure_control: pc, exact, levels };
                    eprintln!("{}", run.raw());
                    runs.push(run);
                }
                Err(e) => failed.push(format!("theta {theta} s {gaps:?} V {volume} {}: {e}", if pc { "P" } else { "V" })),
            }
        }
    }
    Ok((runs, failed, skipped))
}

/// The summary lines of `runs` (one engine) under `priors`.
pub(crate) fn summaries(runs: &[Run3], priors: Priors) -> Vec<(&'static str, &'static str, Summary)> {
    let mut out = Vec::new();
    for (ctl, pc) in [("V", false), ("P", true)] {
        let cases: Vec<Case3> = runs.iter().filter(|r| r.pressure_control == pc).flat_map(|r| r.cases(priors)).collect();
        for (q, name) in NAMES.iter().enumerate() {
            let pairs: Vec<(f64, f64)> = cases.iter().filter_map(|c| c.errors[q]).collect();
            if !pairs.is_empty() {
                out.push((ctl, *name, Summary::of(&pairs)));
            }
        }
    }
    out
}

/// Coverage and pessimism over every quantity of every case together.
pub(crate) fn overall(runs: &[Run3], priors: Priors) -> Summary {
    let pairs: Vec<(f64, f64)> = runs.iter().flat_map(|r| r.cases(priors)).flat_map(|c| c.errors.into_iter().flatten()).collect();
    Summary::of(&pairs)
}

fn print_part(out: &mut String, engine: Engine3, runs: &[Run3], failed: &[String], skipped: usize) {
    let _ = writeln!(out, "\n## {} (three bridges): {} runs, {skipped} skipped (no stable exact ensemble), {} failed", engine.name(), runs.len(), failed.len());
    for f in failed {
        let _ = writeln!(out, "#   failed: {f}");
    }
    let mut worst: Vec<(f64, String)> = Vec::new();
    for r in runs {
        let _ = writeln!(out, "{}", r.raw());
        for c in r.cases(engine.priors()) {
            for (q, e) in c.errors.iter().enumerate() {
                if let Some((claim, actual)) = e {
                    worst.push((claim / actual.max(ACTUAL_FLOOR), format!("{} n {} {} claimed {claim:.2e} actual {actual:.2e}", r.at(), c.levels, NAMES[q])));
                }
            }
        }
    }
    let (validation, training): (Vec<Run3>, Vec<Run3>) = runs.iter().cloned().partition(Run3::validation);
    for (set, runs) in [("training", &training), ("validation", &validation)] {
        if runs.is_empty() {
            continue;
        }
        for (ctl, q, s) in summaries(runs, engine.priors()) {
            let _ = writeln!(out, "{}", s.line(&format!("{} {set} ctl {ctl} {q:>3}", engine.name())));
        }
        let s = overall(runs, engine.priors());
        let _ = writeln!(out, "# {} {set} all quantities: {} points, covered {:.1}%, claimed/actual median {:.2}, p90 {:.2}", engine.name(), s.points, 100.0 * s.coverage(), s.median, s.p90);
    }
    // the other spread on the same levels, for the comparison
    let (other, other_name) = match engine {
        Engine3::Rust => (crate::evolver::bridge::CONVERGENCE, "evolver bridge's spread"),
        Engine3::Evolver => (crate::minimizer::bridge::PRIORS, "rust bridge's spread"),
    };
    if other != engine.priors() {
        let s = overall(runs, other);
        let _ = writeln!(out, "# {} all quantities under the {other_name}: covered {:.1}%, claimed/actual median {:.2}, p90 {:.2}", engine.name(), 100.0 * s.coverage(), s.median, s.p90);
    }
    worst.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (ratio, w) in worst.iter().take(5) {
        let _ = writeln!(out, "# {} worst: {w} (claimed/actual {ratio:.2})", engine.name());
    }
}

/// The three-bridge part of a matrix ([`SCENES`] or [`VALIDATION_SCENES`]):
/// rust always, evolver when it is found.
pub(crate) fn run(opts: &EvolverOptions, matrix: super::CalibrationMatrix) -> Result<String> {
    let mut out = String::new();
    let scenes: &[([f64; 3], f64, f64)] = match matrix {
        super::CalibrationMatrix::Training => &SCENES,
        super::CalibrationMatrix::Validation => &VALIDATION_SCENES,
    };
    let (runs, failed, skipped) = engine_runs(Engine3::Rust, scenes, None, opts)?;
    print_part(&mut out, Engine3::Rust, &runs, &failed, skipped);
    match ProcessRunner::locate(opts.evolver.clone(), opts.precision, opts.keep.clone()) {
        Ok(runner) => {
            let (runs, failed, skipped) = engine_runs(Engine3::Evolver, scenes, Some(&runner), opts)?;
            print_part(&mut out, Engine3::Evolver, &runs, &failed, skipped);
        }
        Err(e) => {
            let _ = writeln!(out, "\n# evolver not available ({e}): no evolver three-bridge part");
        }
    }
    Ok(out)
}

/// The three-bridge tables of a previous run's `#raw3` lines.
pub(crate) fn replay(text: &str, out: &mut String) {
    for engine in Engine3::ALL {
        let mut runs: Vec<Run3> = Vec::new();
        for r in text.lines().filter_map(Run3::parse).filter(|r| r.engine == engine) {
            if !runs.contains(&r) {
                runs.push(r);
            }
        }
        if !runs.is_empty() {
            print_part(out, engine, &runs, &[], 0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three-bridge part alone (rust about 1 min, evolver several).
    #[test]
    #[ignore]
    fn three_bridge_part_prints() {
        println!("{}", run(&EvolverOptions::default(), super::super::CalibrationMatrix::Training).unwrap());
    }

    /// The rust engine over the training scenes alone (about 1 min).
    #[test]
    #[ignore]
    fn rust_three_bridge_training_part_prints() {
        let (runs, failed, skipped) = engine_runs(Engine3::Rust, &SCENES, None, &EvolverOptions::default()).unwrap();
        let mut out = String::new();
        print_part(&mut out, Engine3::Rust, &runs, &failed, skipped);
        println!("{out}");
    }

    /// The validation matrix's three-bridge part alone (evolver: 12 half-
    /// and quarter-model runs, about a minute each at nice 10).
    #[test]
    #[ignore]
    fn validation_three_bridge_part_prints() {
        println!("{}", run(&EvolverOptions::default(), super::super::CalibrationMatrix::Validation).unwrap());
    }

    #[test]
    fn raw3_lines_replay_to_the_same_runs() {
        let run = Run3 {
            engine: Engine3::Evolver,
            gaps: [0.1, 0.05, 0.0],
            theta: 30.0,
            volume: 0.1,
            pressure_control: false,
            exact: [3.1, 3.2, 3.3, -4.2],
            levels: vec![([3.0, 3.1, 3.2, -4.0], true), ([3.05, 3.15, 3.25, -4.1], false), ([3.0812345678901234, 3.19, 3.29, -4.15], true)],
        };
        assert_eq!(Run3::parse(&run.raw()), Some(run.clone()));
        assert_eq!(Run3::parse("#raw3 rust-bridges 1 2"), None);
        let mut text = String::new();
        replay(&format!("{}\n{}\n", run.raw(), run.raw()), &mut text);
        assert!(text.contains("## evolver-bridges (three bridges): 1 runs"), "{text}");
    }

    /// The rust three-bridge bars cover the exact engine at two scenes of
    /// the matrix (quarter and half model, both controls; levels 0-3, every
    /// stopping point, F12, F13, F23 and P; about 3 s of CPU) and are not
    /// grossly pessimistic (measured median 8.5-9, p90 17-24, least 2.3);
    /// the evolver bridge's spread the rust three bridges used before covers
    /// them too but claims median 35x and fails the bound.
    #[test]
    fn the_rust_three_bridge_bars_cover_a_slice_of_the_matrix() {
        let opts = EvolverOptions::default();
        let mut runs = Vec::new();
        for (gaps, theta, volume) in [SCENES[1], SCENES[4]] {
            for pc in [false, true] {
                let (scene, exact) = reference(gaps, theta, volume, pc).unwrap().expect("a stable exact ensemble");
                runs.push(Run3 { engine: Engine3::Rust, gaps, theta, volume, pressure_control: pc, exact, levels: levels(Engine3::Rust, &scene, None, &opts).unwrap() });
            }
        }
        let s = overall(&runs, Engine3::Rust.priors());
        let cases: Vec<Case3> = runs.iter().flat_map(|r| r.cases(Engine3::Rust.priors())).collect();
        // two stopping points (3, 4 levels); four quantities under V, three under P
        assert_eq!(s.points, 2 * 2 * 4 + 2 * 2 * 3, "{cases:?}");
        assert_eq!(s.covered, s.points, "{cases:?}");
        assert!(s.median < 15.0 && s.p90 < 30.0, "{s:?} {cases:?}");
        let before = overall(&runs, crate::evolver::bridge::CONVERGENCE);
        assert!(before.covered == before.points && before.median > 15.0, "{before:?}");
    }
}
