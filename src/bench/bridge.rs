//! Evolver bridge benchmark: time against error per refinement level.
//!
//! For a few bridge scenes (theta0 = 5 deg), runs the evolver bridge driver
//! through every level up to `--max-refinements` (capped at 5) and prints,
//! per level: facets of the modelled part, cumulative evolver time (CPU clock
//! of the single-threaded evolver runs, summed over levels), the level's own
//! contact-line F12 and its error against the exact axisymmetric bridge, the
//! driver's estimate after that level (Richardson or last level) with its
//! actual and claimed relative error, and the pressure's error.

use std::fmt::Write as _;

use crate::axisym::{solve_bridge, Branch};
use crate::evolver::bridge::{estimate, run_levels};
use crate::evolver::EvolverOptions;
use crate::error::Result;
use crate::evolver::runner::ProcessRunner;
use crate::scene::{Control, Scene};

/// The benchmarked scenes: (gap, volume).
pub(crate) const SCENES: [(f64, f64); 3] = [(0.0, 0.05), (0.1, 0.05), (0.05, 0.01)];

pub(crate) fn run(opts: &EvolverOptions) -> Result<String> {
    let runner = ProcessRunner::locate(opts.evolver.clone(), opts.precision, opts.keep.clone())?;
    let mut out = String::new();
    let theta = 5.0;
    let max_ref = opts.max_refinements.min(5);
    let _ = writeln!(
        out,
        "# evolver bridge: time against error per refinement level (theta0 = {theta} deg, {} model, levels 0..={max_ref})",
        if opts.full { "full" } else { "1/8" }
    );
    for (gap, v) in SCENES {
        let scene = Scene::two_beads(gap, theta, Control::Volume(v))?;
        let ex = solve_bridge(gap, scene.theta0(), Control::Volume(v), Branch::Stable)?;
        let o = EvolverOptions { tol: 1e-12, max_refinements: max_ref, check_energy: false, ..opts.clone() };
        let br = run_levels(&scene, &o, &runner)?;
        let _ = writeln!(out, "\n## s = {gap}, V = {v}: exact F12 = {:.6}, P = {:.6}", ex.force, ex.pressure);
        let _ = writeln!(
            out,
            "{:>5} {:>7} {:>8} {:>10} {:>9} {:>10} {:>9} {:>9} {:>10} {:>9}",
            "level", "facets", "time_s", "F12_level", "err", "F12_est", "err", "claimed", "method", "P_err"
        );
        let mut t = 0.0;
        let mut prev_clock = f64::INFINITY;
        for (k, l) in br.levels.iter().enumerate() {
            // clock restarts with each evolver run (continuations start at one level)
            t += if l.clock_s >= prev_clock { l.clock_s - prev_clock } else { l.clock_s };
            prev_clock = l.clock_s;
            let upto = &br.levels[..=k];
            let start = upto.iter().rposition(|x| !x.converged()).map_or(0, |i| i + 1).min(k);
            let f: Vec<f64> = upto[start..].iter().map(|x| x.f12).collect();
            let e = estimate(&f);
            let method = if e.method.extrapolated() { "richardson" } else { "last" };
            let rel = |a: f64, b: f64| ((a - b) / b).abs();
            let _ = writeln!(
                out,
                "{:>5} {:>7} {:>8.2} {:>10.6} {:>9.2e} {:>10.6} {:>9.2e} {:>9.2e} {:>10} {:>9.2e}",
                l.level,
                l.facets,
                t,
                l.f12,
                rel(l.f12, ex.force),
                e.value,
                rel(e.value, ex.force),
                e.error / e.value.abs(),
                method,
                rel(l.pressure, ex.pressure)
            );
        }
    }
    Ok(out)
}
