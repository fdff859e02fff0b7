//! `trimer bench trimer`: time against error for the reference trimer
//! (V = 0.2, s12 = 0.1, s13 = s23 = 0, theta0 = 5 deg) in evolver, quarter
//! model, one job for the continuation and levels 0..=L (L = 2 or 3 from
//! `--max-refinements`). Per level: evolver's own CPU clock at the end of the
//! level (continuation included), and the relative errors of F12 and F13 by
//! three estimators: the contact line raw, the virtual work raw, and the
//! virtual work extrapolated over the levels so far
//! (the rule of [`crate::refine`] with the measured bracket of
//! `VIRTUAL_WORK`, what `trimer solve` reports) with its claim, next to the
//! claim the same rule makes without the bracket (`nobrkt`). The reference is the
//! virtual-work extrapolation over all levels (with its claim printed):
//! errors of the finest rows are therefore only bounded by that claim. Ends
//! with the first level whose claim meets 1e-3 and 1e-4, and what the
//! quarter model and the extrapolation save.

use std::fmt::Write as _;

use crate::evolver::EvolverOptions;
use crate::evolver::trimer::{CONTACT_LINE, ThreeSettings, VIRTUAL_WORK, VIRTUAL_WORK_RATIO_BOUNDS, run_levels};
use crate::refine::{Convergence, Estimate, estimate};
use crate::error::Result;
use crate::evolver::runner::ProcessRunner;
use crate::scene::{Control, Gaps3, Morphology, Scene};

pub(crate) fn run(opts: &EvolverOptions) -> Result<String> {
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer)?;
    let runner = ProcessRunner::locate(opts.evolver.clone(), opts.precision, opts.keep.clone())?;
    let levels = opts.max_refinements.clamp(2, 3);
    let set = ThreeSettings { levels, eigen: false, ..ThreeSettings::default() };
    let run = run_levels(&scene, opts, &set, &runner)?;
    let col = |f: &dyn Fn(&crate::evolver::trimer::Level) -> f64| -> Vec<f64> { run.levels.iter().map(f).collect() };
    let c12 = col(&|l| l.analysis.pairs.f12);
    let c13 = col(&|l| l.analysis.pairs.f13.unwrap_or(f64::NAN));
    let v12 = col(&|l| l.analysis.vw_pairs.f12);
    let v13 = col(&|l| l.analysis.vw_pairs.f13.unwrap_or(f64::NAN));
    let bounded = |x: &[f64]| estimate(x, VIRTUAL_WORK);
    let (b12, b13) = (bounded(&v12), bounded(&v13));
    let (bc12, bc13) = (estimate(&c12, CONTACT_LINE), estimate(&c13, CONTACT_LINE));
    let mut out = String::new();
    let _ = writeln!(out, "trimer bench: reference trimer V = 0.2, s12 = 0.1, s13 = s23 = 0, theta0 = 5 deg, quarter model");
    let _ = writeln!(
        out,
        "continuation: {} stages from {} deg, done at {:.1} s CPU (evolver clock)",
        run.stages.len(),
        crate::evolver::trimer::THETA_START_DEG,
        level_start_clock(&run)
    );
    let show = |name: &str, e: &Estimate| {
        format!("{name} = {:.6} +- {:.1e} (ratio {:.2}{})", e.value, e.error, e.ratio, if e.ratio_measured { ", measured" } else { ", assumed" })
    };
    let _ = writeln!(out, "reference (virtual work, Richardson over levels 0..{levels}): {}, {}", show("F12", &b12), show("F13", &b13));
    let _ = writeln!(out, "contact line, Richardson over the same levels:          {}, {}", show("F12", &bc12), show("F13", &bc13));
    let rel = |x: f64, r: f64| ((x - r) / r).abs();
    let _ = writeln!(
        out,
        "relative errors against the reference; claim = the reported claimed relative error (error_estimate: largest claim over the larger force; two levels: ratio in [{}, {}]); nobrkt = the claim without that bracket",
        VIRTUAL_WORK_RATIO_BOUNDS.lo,
        VIRTUAL_WORK_RATIO_BOUNDS.hi
    );
    let _ = writeln!(
        out,
        "{:>5} {:>7} {:>7} | {:>9} {:>9} | {:>9} {:>9} | {:>10} {:>10} {:>9} {:>9} {:>9} {:>9} {:>6}",
        "level", "facets", "cpu_s", "CL F12", "CL F13", "VW F12", "VW F13", "VWx F12", "VWx F13", "err F12", "err F13", "claim", "nobrkt", "ratio"
    );
    let mut met: [Option<(u32, f64, f64)>; 2] = [None, None];
    for (k, l) in run.levels.iter().enumerate() {
        let (x12, x13) = (bounded(&v12[..=k]), bounded(&v13[..=k]));
        let (u12, u13) = (estimate(&v12[..=k], Convergence::SECOND_ORDER), estimate(&v13[..=k], Convergence::SECOND_ORDER));
        let scale = x12.value.abs().max(x13.value.abs());
        let claim = x12.error.max(x13.error) / scale;
        let unbounded = u12.error.max(u13.error) / scale;
        for (m, tol) in met.iter_mut().zip([1e-3, 1e-4]) {
            if m.is_none() && claim <= tol {
                *m = Some((l.level, l.clock, rel(x12.value, b12.value).max(rel(x13.value, b13.value))));
            }
        }
        let _ = writeln!(
            out,
            "{:>5} {:>7} {:>7.1} | {:>9.1e} {:>9.1e} | {:>9.1e} {:>9.1e} | {:>10.6} {:>10.6} {:>9.1e} {:>9.1e} {:>9.1e} {:>9.1e} {:>6}",
            l.level,
            l.analysis.facets,
            l.clock,
            rel(c12[k], b12.value),
            rel(c13[k], b13.value),
            rel(v12[k], b12.value),
            rel(v13[k], b13.value),
            x12.value,
            x13.value,
            rel(x12.value, b12.value),
            rel(x13.value, b13.value),
            claim,
            unbounded,
            if x12.ratio_measured { format!("{:.2}", x12.ratio) } else { "-".into() }
        );
    }
    for (m, tol) in met.iter().zip(["1e-3", "1e-4"]) {
        let _ = writeln!(
            out,
            "claim <= {tol}: {}",
            match m {
                Some((lv, clock, err)) => format!("level {lv} at {clock:.1} s CPU (actual error {err:.1e} against the reference)"),
                None => format!("not reached by level {levels}"),
            }
        );
    }
    // What the extrapolation saves: the first level whose raw virtual-work
    // F12 is as good as the levels 0-1 extrapolation, and its CPU time.
    if run.levels.len() >= 2 {
        let x1 = bounded(&v12[..2]);
        let ex1 = rel(x1.value, b12.value);
        let raw_match = run.levels.iter().enumerate().skip(2).find(|(k, _)| rel(v12[*k], b12.value) <= ex1);
        let _ = writeln!(
            out,
            "extrapolation: levels 0-1 extrapolated reach {ex1:.1e} on F12 at {:.1} s CPU; raw virtual work {}",
            run.levels[1].clock,
            match raw_match {
                Some((_, l)) => format!("needs level {} ({} facets, {:.1} s CPU) for that", l.level, l.analysis.facets, l.clock),
                None => format!("does not reach it by level {} ({:.1e}; about 4x less error and 4x more time per level)", levels, rel(v12[levels as usize], b12.value)),
            }
        );
    }
    let _ = writeln!(
        out,
        "quarter model: half the facets of the half model (a quarter of the full) at each level, and no pre-Newton grooming; measured by the acceptance tests (README.md): a half-model run to level 0 about 37 s, the quarter-vs-full test to level 1 about 170 s; the issue's half-model prototype reached about 3e-4 in about 45 s"
    );
    let _ = writeln!(out, "wall {:.1} s", run.wall.as_secs_f64());
    Ok(out)
}

/// Evolver's clock at the end of the continuation (last stage line), or NaN.
fn level_start_clock(run: &crate::evolver::trimer::ThreeRun) -> f64 {
    let res = crate::evolver::dump::parse_results(&run.log).ok();
    res.and_then(|r| r.last::<crate::evolver::protocol::StageLine>().ok().flatten()).map_or(f64::NAN, |st| st.clock_s)
}
