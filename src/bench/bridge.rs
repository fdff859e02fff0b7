//! Evolver bridge benchmark: time against error per refinement level, and
//! the stopping level before and after #13, in one run.
//!
//! For a few bridge scenes (theta0 = 5 deg), runs the evolver bridge driver
//! through every level up to `--max-refinements` (capped at 5, default 4)
//! and prints, per level: facets of the modelled part, cumulative evolver
//! time (CPU clock of the single-threaded evolver runs, summed over
//! levels), the level's virtual-work F12 (what the driver reports) and
//! contact-line F12 with their errors against the exact axisymmetric
//! bridge, the driver's estimate after that level with its actual and
//! claimed relative error, and the pressure's error.
//!
//! Then, per scene, where a solve at `--tol 1e-3` stops, on the same
//! levels: before #13 (the contact-line F12 under the previous rule,
//! [`estimate_before`]: the hull of the observed and the nominal ratio, no
//! spread), in session 5 (the virtual-work F12 under the bracket-reach
//! rule, [`estimate_session5`], first run levels 0..=3) and now (the
//! virtual-work F12 under [`crate::refine::estimate`], its ratio spread
//! calibrated on `bench calibrate`'s matrix, first run levels
//! 0..=[`FIRST_LEVELS`]): the level, the evolver time to it, the claimed and
//! the actual error.

use std::fmt::Write as _;

use crate::axisym::{solve_bridge, Branch};
use crate::bench::calibrate::estimate_session5;
use crate::evolver::bridge::{estimate, run_levels, Level, CONVERGENCE, FIRST_LEVELS};
use crate::evolver::EvolverOptions;
use crate::error::Result;
use crate::evolver::runner::ProcessRunner;
use crate::refine::trailing;
use crate::scene::{Control, Scene};

/// The benchmarked scenes: (gap, volume).
pub(crate) const SCENES: [(f64, f64); 3] = [(0.0, 0.05), (0.1, 0.05), (0.05, 0.01)];

/// The tolerance of the before/after comparison.
const TOL: f64 = 1e-3;

/// The estimate rule before #13 (for the comparison only): with an
/// observed plausible ratio r, the hull of r and 4, its half-width plus the
/// change from the previous levels' extrapolation over (r - 1), or the
/// finest level with |d|/(r - 1) when that claims less; else the last
/// change. Returns (value, error).
pub(crate) fn estimate_before(x: &[f64]) -> (f64, f64) {
    let n = x.len();
    let last = x[n - 1];
    if n < 2 {
        return (last, f64::INFINITY);
    }
    let d = last - x[n - 2];
    let ratio = |x: &[f64]| -> Option<f64> {
        let n = x.len();
        (n >= 3).then(|| (x[n - 2] - x[n - 3]) / (x[n - 1] - x[n - 2])).filter(|r| crate::refine::PLAUSIBLE_RATIO.contains(r))
    };
    let ext = |x: &[f64]| -> Option<(f64, f64)> {
        let r = ratio(x)?;
        let (lo, hi) = (r.min(4.0), r.max(4.0));
        let (s_lo, s_hi) = (1.0 / (hi - 1.0), 1.0 / (lo - 1.0));
        let d = x[x.len() - 1] - x[x.len() - 2];
        Some((x[x.len() - 1] + d * 0.5 * (s_lo + s_hi), 0.5 * d.abs() * (s_hi - s_lo)))
    };
    match (ratio(x), ext(x)) {
        (Some(r), Some((c, h))) => {
            let raw = d.abs() / (r - 1.0);
            let check = ext(&x[..n - 1]).map_or(raw, |(p, _)| (c - p).abs() / (r - 1.0));
            if h + check < raw { (c, h + check) } else { (last, raw) }
        }
        _ => (last, d.abs()),
    }
}

/// Where a solve at [`TOL`] stops on `levels` (from level `first`, the
/// first run's last): (level index, value, claimed relative error).
fn stop(levels: &[Level], first: usize, f: impl Fn(&Level) -> f64, rule: impl Fn(&[f64]) -> (f64, f64)) -> (usize, f64, f64) {
    let mut out = (0, f64::NAN, f64::INFINITY);
    for k in first.min(levels.len() - 1)..levels.len() {
        let run = trailing(&levels[..=k], Level::converged);
        let x: Vec<f64> = run.iter().map(&f).collect();
        let (v, e) = rule(&x);
        out = (k, v, e / v.abs());
        if out.2 <= TOL {
            break;
        }
    }
    out
}

pub(crate) fn run(opts: &EvolverOptions) -> Result<String> {
    let runner = ProcessRunner::locate(opts.evolver.clone(), opts.precision, opts.keep.clone())?;
    let mut out = String::new();
    let theta = 5.0;
    let max_ref = opts.max_refinements.min(5);
    let _ = writeln!(
        out,
        "# evolver bridge: time against error per refinement level (theta0 = {theta} deg, {} model, levels 0..={max_ref}; time_s = evolver CPU, one core)",
        if opts.full { "full" } else { "1/8" }
    );
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    let mut summary = Vec::new();
    for (gap, v) in SCENES {
        let scene = Scene::two_beads(gap, theta, Control::Volume(v))?;
        let ex = solve_bridge(gap, scene.theta0(), Control::Volume(v), Branch::Stable)?;
        let o = EvolverOptions { tol: 1e-12, max_refinements: max_ref, check_energy: false, ..opts.clone() };
        let br = run_levels(&scene, &o, &runner)?;
        let _ = writeln!(out, "\n## s = {gap}, V = {v}: exact F12 = {:.6}, P = {:.6}", ex.force, ex.pressure);
        let _ = writeln!(
            out,
            "{:>5} {:>7} {:>8} {:>10} {:>9} {:>10} {:>9} {:>10} {:>9} {:>9} {:>9}",
            "level", "facets", "time_s", "F12_vw", "err", "F12_cl", "err", "F12_est", "err", "claimed", "P_err"
        );
        let mut t = 0.0;
        let mut prev_clock = f64::INFINITY;
        let mut times = Vec::new();
        for (k, l) in br.levels.iter().enumerate() {
            // clock restarts with each evolver run (continuations start at one level)
            t += if l.clock_s >= prev_clock { l.clock_s - prev_clock } else { l.clock_s };
            prev_clock = l.clock_s;
            times.push(t);
            let run = trailing(&br.levels[..=k], Level::converged);
            let f: Vec<f64> = run.iter().map(|x| x.f12).collect();
            let e = estimate(&f);
            let _ = writeln!(
                out,
                "{:>5} {:>7} {:>8.2} {:>10.6} {:>9.2e} {:>10.6} {:>9.2e} {:>10.6} {:>9.2e} {:>9.2e} {:>9.2e}",
                l.level,
                l.facets,
                t,
                l.f12,
                rel(l.f12, ex.force),
                l.f12_contact,
                rel(l.f12_contact, ex.force),
                e.value,
                rel(e.value, ex.force),
                e.error / e.value.abs(),
                rel(l.pressure, ex.pressure)
            );
        }
        // the first run gave levels 0..=3 before this calibration, now 0..=2
        let before = stop(&br.levels, 3, |l| l.f12_contact, estimate_before);
        let session5 = stop(&br.levels, 3, |l| l.f12, |x| estimate_session5(x, CONVERGENCE.forces));
        let after = stop(&br.levels, FIRST_LEVELS as usize, |l| l.f12, |x| {
            let e = estimate(x);
            (e.value, e.error)
        });
        for (name, (k, value, claim)) in [("pre-#13", before), ("session-5", session5), ("calibrated", after)] {
            summary.push(format!(
                "{:>5} {:>5} {:>10} {:>5} {:>8.2} {:>9.2e} {:>9.2e}{}",
                gap,
                v,
                name,
                br.levels[k].level,
                times[k],
                claim,
                rel(value, ex.force),
                if claim > TOL { "  (tol not met by the last level run)" } else { "" }
            ));
        }
    }
    let _ = writeln!(
        out,
        "\n## stopping at --tol {TOL}: before #13 (contact-line F12, hull rule), session 5 (virtual-work F12, bracket-reach rule; first run 0..=3) and now (virtual-work F12, calibrated ratio spread; first run 0..={FIRST_LEVELS})"
    );
    let _ = writeln!(out, "{:>5} {:>5} {:>10} {:>5} {:>8} {:>9} {:>9}", "s", "V", "rule", "level", "time_s", "claimed", "actual");
    for s in summary {
        let _ = writeln!(out, "{s}");
    }
    Ok(out)
}
