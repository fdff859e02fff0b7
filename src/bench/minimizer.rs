//! Built-in minimizer benchmark: the Rust bridge engine against evolver.
//!
//! For the bridge benchmark's scenes (theta0 = 5 deg, 1/8 model), per level:
//! (a) the Rust engine from the toroid start ([`crate::minimizer::bridge::solve`])
//! with each solver (column `solver`: `cg`, conjugate gradients alone, levels
//! 0..=3; `newton`, 30 CG iterations then Newton, levels 0..=[`NEWTON_LEVELS`]):
//! facets, cumulative wall time, iterations, the final |r|/|g|, its
//! virtual-work F12 error against the exact engine and that of the estimate
//! over the levels so far with its claimed error, then the per-level time
//! ratio cg/newton of this one run; (b) evolver's
//! bridge driver on the same scene: cumulative evolver CPU time and its
//! contact-line F12 error; (c) the Rust minimizer started from evolver's level
//! dump (the same mesh) with the default solver (Newton): wall time to relax
//! it fully (evolver's levels are relaxed only in the normal directions; on
//! some the discrete energy has tangential saddles, which cost CG bursts and
//! shifted steps), its final |r|/|g|, the energy it still gains, and the
//! virtual-work F12 error after. Without evolver only (a) is printed.
//! Then the three-bead section of [`super::minimizer_trimer`]: the trimer
//! by both engines, time against error per level, the speed statement.

use std::fmt::Write as _;
use std::time::Instant;

use crate::axisym::{solve_bridge, Branch};
use crate::evolver::bridge::datafile::BridgeModel;
use crate::evolver::bridge::{estimate, run_levels};
use crate::evolver::EvolverOptions;
use crate::evolver::dump::parse_dump;
use crate::error::Result;
use crate::minimizer::bridge::{relax_level, solve};
use crate::minimizer::{evaluate, Method, Model, Settings};
use crate::evolver::runner::ProcessRunner;
use crate::scene::{Control, Scene};

/// Levels benchmarked (0..=LEVELS) for evolver and the CG solver.
pub(crate) const LEVELS: u32 = 3;
/// Levels of the Newton solver (level 4: 3072 facets, about 0.5 s).
pub(crate) const NEWTON_LEVELS: u32 = 4;

pub(crate) fn run(opts: &EvolverOptions) -> Result<String> {
    let runner = ProcessRunner::locate(opts.evolver.clone(), opts.precision, opts.keep.clone());
    let mut out = String::new();
    let theta = 5.0;
    let _ = writeln!(out, "# built-in minimizer against evolver: two-bead bridges, theta0 = {theta} deg, 1/8 model, levels 0..={LEVELS}");
    if let Err(e) = &runner {
        let _ = writeln!(out, "# evolver not available ({e}): Rust rows only");
    }
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    for (gap, v) in super::bridge::SCENES {
        let scene = Scene::two_beads(gap, theta, Control::Volume(v))?;
        let ex = solve_bridge(gap, scene.theta0(), Control::Volume(v), Branch::Stable)?;
        let _ = writeln!(out, "\n## s = {gap}, V = {v}: exact F12 = {:.6}", ex.force);
        let _ = writeln!(out, "(a) rust engine from the toroid start, per solver");
        let _ = writeln!(
            out,
            "{:>7} {:>5} {:>7} {:>8} {:>7} {:>9} {:>10} {:>9} {:>9} {:>9}",
            "solver", "level", "facets", "time_s", "iters", "|r|/|g|", "F12_level", "err", "est_err", "claimed"
        );
        let mut times: Vec<Vec<f64>> = Vec::new();
        for (name, method, levels) in [("cg", Method::ConjugateGradient, LEVELS), ("newton", Settings::default().method, NEWTON_LEVELS)] {
            let rust = solve(&scene, levels, 0.0, &Settings { method, ..Settings::default() })?;
            let mut t = 0.0;
            for (k, l) in rust.levels.iter().enumerate() {
                t += l.wall_s;
                let f: Vec<f64> = rust.levels[..=k].iter().map(|x| x.f12).collect();
                let e = estimate(&f);
                let _ = writeln!(
                    out,
                    "{:>7} {:>5} {:>7} {:>8.3} {:>7} {:>9.1e} {:>10.6} {:>9.2e} {:>9.2e} {:>9.2e}",
                    name,
                    l.level,
                    l.facets,
                    t,
                    l.iterations,
                    l.relative_residual,
                    l.f12,
                    rel(l.f12, ex.force),
                    rel(e.value, ex.force),
                    e.error / e.value.abs()
                );
            }
            times.push(rust.levels.iter().map(|l| l.wall_s).collect());
        }
        let ratios: Vec<String> = times[0].iter().zip(&times[1]).enumerate().map(|(l, (c, n))| format!("L{l} {:.1}", c / n.max(1e-9))).collect();
        let _ = writeln!(out, "time ratio cg/newton per level (this run): {}", ratios.join(", "));
        let Ok(runner) = &runner else { continue };
        let o = EvolverOptions { tol: 1e-12, max_refinements: LEVELS, check_energy: false, ..opts.clone() };
        let br = run_levels(&scene, &o, runner)?;
        let model = Model::bridge(&scene, BridgeModel::Eighth)?;
        let _ = writeln!(out, "(b) evolver driver, (c) rust minimizer from evolver's level dump");
        let _ = writeln!(
            out,
            "{:>5} {:>7} {:>9} {:>10} {:>9} | {:>8} {:>7} {:>9} {:>9} {:>10} {:>9}",
            "level", "facets", "evolver_s", "F12_line", "err", "rust_s", "iters", "|r|/|g|", "dE/E", "F12_vw", "err"
        );
        let mut t = 0.0;
        let mut prev_clock = f64::INFINITY;
        for l in &br.levels {
            t += if l.clock_s >= prev_clock { l.clock_s - prev_clock } else { l.clock_s };
            prev_clock = l.clock_s;
            let mesh = parse_dump(&l.dump)?;
            let e0 = evaluate(&mesh, &model)?.energy;
            let clock = Instant::now();
            let (lv, relaxed) = relax_level(&mesh, &scene, &model, &Settings::default(), l.level)?;
            let rust_s = clock.elapsed().as_secs_f64();
            let _ = writeln!(
                out,
                "{:>5} {:>7} {:>9.3} {:>10.6} {:>9.2e} | {:>8.3} {:>7} {:>9.1e} {:>9.2e} {:>10.6} {:>9.2e}",
                l.level,
                l.facets,
                t,
                l.f12,
                rel(l.f12, ex.force),
                rust_s,
                lv.iterations,
                lv.relative_residual,
                (relaxed.energy - e0) / e0.abs(),
                lv.f12,
                rel(lv.f12, ex.force)
            );
        }
    }
    let three = super::minimizer_trimer::run(opts, runner.as_ref().ok().map(|r| r as &dyn crate::evolver::runner::EvolverRunner))?;
    out.push_str(&three);
    Ok(out)
}
