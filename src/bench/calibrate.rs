//! `trimer bench calibrate`: the error bars of the mesh engines' bridge
//! estimates against the exact engine, over a test matrix.
//!
//! For every scene of the matrix (theta0, s, V, both controls: volume V, or
//! the pressure of the exact bridge of volume V; scenes without an exact
//! stable bridge are skipped), an engine is run through a fixed range of
//! levels once, and the refinement rule ([`crate::refine::estimate`], with
//! the engine's priors) is applied to every prefix of levels at which the
//! engine's solve may stop (the rust bridge after three or more levels, the
//! evolver bridge after its first run, levels 0..=3, or later). Each such
//! point is a case: its claimed relative error of F12 (and of P under
//! volume control) against the actual one. The summary per engine and
//! quantity: coverage (claimed >= actual), and the pessimism claimed/actual
//! (median, 90th percentile; actual errors below [`ACTUAL_FLOOR`] count as
//! that floor, the exact engine's own accuracy being 1e-10).

use std::fmt::Write as _;

use crate::axisym::{solve_bridge, Branch};
use crate::error::{Result, TrimerError};
use crate::evolver::bridge::{estimate, run_levels};
use crate::evolver::runner::ProcessRunner;
use crate::evolver::EvolverOptions;
use crate::minimizer::Settings;
use crate::refine::trailing;
use crate::scene::{Control, Scene};

/// Relative errors below this count as this (the pessimism's denominator).
pub(crate) const ACTUAL_FLOOR: f64 = 1e-8;

/// The rust bridge matrix (issue #13).
pub(crate) const THETAS: [f64; 6] = [0.0, 5.0, 30.0, 45.0, 60.0, 80.0];
pub(crate) const GAPS: [f64; 4] = [0.0, 0.05, 0.1, 0.3];
pub(crate) const VOLUMES: [f64; 4] = [1e-3, 0.01, 0.05, 0.3];

/// The evolver subset (theta0, s, V): a coarse cut of the matrix plus the
/// scenes whose claims failed before (#13).
pub(crate) const EVOLVER_SCENES: [(f64, f64, f64); 10] = [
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
    fn name(self) -> &'static str {
        match self {
            CalEngine::Rust => "rust",
            CalEngine::Evolver => "evolver",
            CalEngine::EvolverContactLine => "evolver-contact-line",
        }
    }
    /// Fewest levels at which the engine's solve may stop.
    fn first_stop(self) -> usize {
        match self {
            CalEngine::Rust => 3,
            CalEngine::Evolver | CalEngine::EvolverContactLine => 4,
        }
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
    pub(crate) f12: (f64, f64),
    /// (claimed, actual) of P, under volume control.
    pub(crate) pressure: Option<(f64, f64)>,
}

/// The cases of one scene's levels against the exact bridge.
pub(crate) fn cases(engine: CalEngine, theta: f64, gap: f64, volume: f64, pressure_control: bool, exact: (f64, f64), levels: &Levels) -> Vec<Case> {
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    (engine.first_stop()..=levels.len())
        .map(|n| {
            let run = trailing(&levels[..n], |l| l.2);
            let f: Vec<f64> = run.iter().map(|l| l.0).collect();
            let p: Vec<f64> = run.iter().map(|l| l.1).collect();
            let (ef, ep) = (estimate(&f), estimate(&p));
            Case {
                theta,
                gap,
                volume,
                pressure_control,
                levels: n,
                f12: (ef.error / ef.value.abs(), rel(ef.value, exact.0)),
                pressure: (!pressure_control).then(|| (ep.error / ep.value.abs(), rel(ep.value, exact.1))),
            }
        })
        .collect()
}

/// Coverage and pessimism of (claimed, actual) pairs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Summary {
    pub(crate) points: usize,
    pub(crate) covered: usize,
    pub(crate) median: f64,
    pub(crate) p90: f64,
}

impl Summary {
    pub(crate) fn of(pairs: &[(f64, f64)]) -> Summary {
        let covered = pairs.iter().filter(|(c, a)| c >= a).count();
        let mut r: Vec<f64> = pairs.iter().map(|(c, a)| c / a.max(ACTUAL_FLOOR)).collect();
        r.sort_by(f64::total_cmp);
        let q = |f: f64| if r.is_empty() { f64::NAN } else { r[((r.len() - 1) as f64 * f).round() as usize] };
        Summary { points: pairs.len(), covered, median: q(0.5), p90: q(0.9) }
    }
    pub(crate) fn coverage(&self) -> f64 {
        self.covered as f64 / self.points.max(1) as f64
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

/// The rust bridge's levels 0..=`max_level` of a scene.
pub(crate) fn rust_levels(scene: &Scene, max_level: u32) -> Result<Levels> {
    let b = crate::minimizer::bridge::solve(scene, max_level, 0.0, &Settings::default())?;
    Ok(b.levels.iter().map(|l| (l.f12, l.pressure, true)).collect())
}

/// The cases of the rust bridge at one matrix scene (None: skipped, no
/// exact bridge; an engine error is returned).
#[cfg(test)]
pub(crate) fn rust_cases(theta: f64, gap: f64, volume: f64, pressure_control: bool, max_level: u32) -> Result<Option<Vec<Case>>> {
    let Some((scene, exact)) = reference(theta, gap, volume, pressure_control)? else { return Ok(None) };
    let levels = rust_levels(&scene, max_level)?;
    Ok(Some(cases(CalEngine::Rust, theta, gap, volume, pressure_control, exact, &levels)))
}

/// What one engine's part of the matrix gave.
#[derive(Default)]
struct Tally {
    scenes: usize,
    skipped: usize,
    /// Refused by the engine before any work (a pressure not stable at fixed P).
    refused: usize,
    failed: Vec<String>,
    cases: Vec<Case>,
    /// Per scene: the exact (F12, P) and the levels, for re-deriving the rule.
    raw: Vec<String>,
}

impl Tally {
    /// Records one scene, `at` = (theta0, s, V, pressure control).
    fn record(&mut self, engine: CalEngine, at: (f64, f64, f64, bool), exact: (f64, f64), levels: &Levels) {
        let (theta, gap, volume, pc) = at;
        let mut line = format!("#raw {} {theta} {gap} {volume} {} {:.15e} {:.15e}", engine.name(), if pc { "P" } else { "V" }, exact.0, exact.1);
        for l in levels {
            let _ = write!(line, " {:.15e} {:.15e} {}", l.0, l.1, u8::from(l.2));
        }
        self.raw.push(line);
        self.cases.extend(cases(engine, theta, gap, volume, pc, exact, levels));
    }
}

fn print_part(out: &mut String, engine: CalEngine, t: &Tally) {
    let _ = writeln!(out, "\n## {} bridge: {} scenes, {} skipped (no exact stable bridge), {} refused (not stable at fixed P), {} failed", engine.name(), t.scenes, t.skipped, t.refused, t.failed.len());
    for f in &t.failed {
        let _ = writeln!(out, "#   failed: {f}");
    }
    let _ = writeln!(out, "{:>6} {:>5} {:>6} {:>4} {:>3} {:>10} {:>10} {:>8} {:>10} {:>10}", "theta", "s", "V", "ctl", "n", "F12_claim", "F12_actual", "ratio", "P_claim", "P_actual");
    for c in &t.cases {
        let (pc, pa) = c.pressure.map_or((String::from("-"), String::from("-")), |(a, b)| (format!("{a:.2e}"), format!("{b:.2e}")));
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
            if c.f12.0 < c.f12.1 { "  UNDER" } else { "" }
        );
    }
    for r in &t.raw {
        let _ = writeln!(out, "{r}");
    }
    let f: Vec<(f64, f64)> = t.cases.iter().map(|c| c.f12).collect();
    let p: Vec<(f64, f64)> = t.cases.iter().filter_map(|c| c.pressure).collect();
    for (name, s) in [("F12", Summary::of(&f)), ("P", Summary::of(&p))] {
        let _ = writeln!(
            out,
            "# {} {name}: {} points, covered {} ({:.1}%), claimed/actual median {:.2}, 90th percentile {:.2}",
            engine.name(),
            s.points,
            s.covered,
            100.0 * s.coverage(),
            s.median,
            s.p90
        );
    }
}

/// Runs the matrix: the rust bridge over the whole matrix (levels 0..=3),
/// the evolver bridge over [`EVOLVER_SCENES`] (levels 0..=4, both controls)
/// when evolver is found.
pub(crate) fn run(opts: &EvolverOptions) -> Result<String> {
    let mut out = String::new();
    let _ = writeln!(out, "# calibration of the F12 and P error bars against the exact engine (relative errors; n = levels used)");
    out.push_str(&rust_part()?);
    out.push_str(&evolver_part(opts)?);
    Ok(out)
}

/// The rust bridge over the whole matrix.
pub(crate) fn rust_part() -> Result<String> {
    let mut out = String::new();
    let mut rust = Tally::default();
    for theta in THETAS {
        for gap in GAPS {
            for volume in VOLUMES {
                for pc in [false, true] {
                    rust.scenes += 1;
                    let Some((scene, exact)) = reference(theta, gap, volume, pc)? else {
                        rust.skipped += 1;
                        continue;
                    };
                    match rust_levels(&scene, 3) {
                        Ok(levels) => rust.record(CalEngine::Rust, (theta, gap, volume, pc), exact, &levels),
                        // refused: not stable at fixed pressure (see minimizer::bridge::start_mesh)
                        Err(TrimerError::NoSolution(_)) => rust.refused += 1,
                        Err(e) => rust.failed.push(format!("theta {theta} s {gap} V {volume} {}: {e}", if pc { "P" } else { "V" })),
                    }
                }
            }
        }
    }
    print_part(&mut out, CalEngine::Rust, &rust);
    Ok(out)
}

/// The evolver bridge over [`EVOLVER_SCENES`] (nothing without evolver).
pub(crate) fn evolver_part(opts: &EvolverOptions) -> Result<String> {
    let mut out = String::new();
    let runner = match ProcessRunner::locate(opts.evolver.clone(), opts.precision, opts.keep.clone()) {
        Ok(r) => r,
        Err(e) => {
            let _ = writeln!(out, "\n# evolver not available ({e}): rust part only");
            return Ok(out);
        }
    };
    let mut ev = Tally::default();
    let mut vw = Tally::default();
    let o = EvolverOptions { tol: 1e-12, max_refinements: opts.max_refinements.min(4), check_energy: false, ..opts.clone() };
    for (theta, gap, volume) in EVOLVER_SCENES {
        for pc in [false, true] {
            ev.scenes += 1;
            vw.scenes += 1;
            let Some((scene, exact)) = reference(theta, gap, volume, pc)? else {
                ev.skipped += 1;
                vw.skipped += 1;
                continue;
            };
            match run_levels(&scene, &o, &runner) {
                Ok(br) => {
                    let levels: Levels = br.levels.iter().map(|l| (l.f12, l.pressure, l.converged())).collect();
                    ev.record(CalEngine::Evolver, (theta, gap, volume, pc), exact, &levels);
                    let contact: Levels = br.levels.iter().map(|l| (l.f12_contact, l.pressure, l.converged())).collect();
                    vw.record(CalEngine::EvolverContactLine, (theta, gap, volume, pc), exact, &contact);
                }
                Err(e) => ev.failed.push(format!("theta {theta} s {gap} V {volume} {}: {e}", if pc { "P" } else { "V" })),
            }
        }
    }
    print_part(&mut out, CalEngine::Evolver, &ev);
    print_part(&mut out, CalEngine::EvolverContactLine, &vw);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The evolver part of the matrix alone (costly: a few minutes).
    #[test]
    #[ignore]
    fn evolver_part_prints() {
        println!("{}", evolver_part(&EvolverOptions::default()).unwrap());
    }

    /// A slice of the matrix in the default suite: the rust bridge at three
    /// scenes (both controls), levels 0-3, every stopping point's F12 and P
    /// error bars cover the exact engine's values. The values are Richardson
    /// extrapolations by the observed ratio, the bars the observed bracket's
    /// reach ([`crate::refine`]): with Newton-converged levels the values are
    /// far closer than the bars say. Measured: claimed/actual median 56, p90
    /// 142 (the bars were 1.2-2.5x with the bracket's centre as the value,
    /// whose actual error was 10-100x larger).
    #[test]
    fn the_rust_bridge_error_bars_cover_a_slice_of_the_matrix() {
        let mut pairs = Vec::new();
        for (theta, gap, volume, pc) in [(5.0, 0.1, 0.05, false), (30.0, 0.0, 0.05, true), (45.0, 0.05, 0.01, false)] {
            let cases = rust_cases(theta, gap, volume, pc, 3).unwrap().expect("an exact bridge");
            assert_eq!(cases.len(), 2, "stops after 3 and 4 levels");
            for c in cases {
                pairs.push(c.f12);
                pairs.extend(c.pressure);
            }
        }
        let s = Summary::of(&pairs);
        assert_eq!(s.covered, s.points, "{pairs:?}");
        assert!(s.median < 150.0 && s.p90 < 400.0, "{s:?} {pairs:?}");
    }
}
