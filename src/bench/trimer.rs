//! `trimer bench trimer`: time against error for the reference trimer
//! (V = 0.2, s12 = 0.1, s13 = s23 = 0, theta0 = 5 deg) in evolver, per
//! refinement level of the quarter model: evolver CPU time at the end of each
//! level (continuation included), the contact-line F12 and F13, their error
//! against the best estimate (Richardson over the finest three levels), and
//! what extrapolation over the levels so far gives at each level; the same for
//! the virtual-work forces (exact derivative of the discrete energy).

use std::fmt::Write as _;

use crate::driver::EvolverOptions;
use crate::driver::bridge::estimate;
use crate::driver::three::{ThreeSettings, run_levels};
use crate::error::Result;
use crate::runner::ProcessRunner;
use crate::scene::{Control, Gaps3, Morphology, Scene};

pub fn run(opts: &EvolverOptions) -> Result<String> {
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer)?;
    let runner = ProcessRunner::locate(opts.evolver.clone(), opts.precision, opts.keep.clone())?;
    let levels = opts.max_refinements.clamp(2, 3);
    let set = ThreeSettings { levels, eigen: false, ..ThreeSettings::default() };
    let run = run_levels(&scene, opts, &set, &runner)?;
    let f12: Vec<f64> = run.levels.iter().map(|l| l.pairs.f12).collect();
    let f13: Vec<f64> = run.levels.iter().map(|l| l.pairs.f13.unwrap_or(f64::NAN)).collect();
    let best12 = estimate(&f12);
    let best13 = estimate(&f13);
    let v12: Vec<f64> = run.levels.iter().map(|l| l.vw_pairs.f12).collect();
    let v13: Vec<f64> = run.levels.iter().map(|l| l.vw_pairs.f13.unwrap_or(f64::NAN)).collect();
    let (bv12, bv13) = (estimate(&v12), estimate(&v13));
    let mut out = String::new();
    let _ = writeln!(out, "trimer bench: reference trimer V = 0.2, s12 = 0.1, theta0 = 5 deg, quarter model, contact-line forces");
    let cont = run.stages.len();
    let _ = writeln!(out, "continuation: {cont} stages from {} deg", crate::driver::three::THETA_START_DEG);
    let _ = writeln!(
        out,
        "best estimate (levels 0..{}): F12 = {:.6} +- {:.1e}, F13 = {:.6} +- {:.1e}",
        levels, best12.value, best12.error, best13.value, best13.error
    );
    let _ = writeln!(out, "{:>5} {:>7} {:>8} {:>10} {:>9} {:>10} {:>9} {:>10} {:>9}", "level", "facets", "cpu_s", "F12", "rel_err", "F13", "rel_err", "F12_extr", "rel_err");
    for (k, l) in run.levels.iter().enumerate() {
        let ex = estimate(&f12[..=k]);
        let _ = writeln!(
            out,
            "{:>5} {:>7} {:>8.1} {:>10.6} {:>9.1e} {:>10.6} {:>9.1e} {:>10.6} {:>9.1e}",
            l.level,
            l.facets,
            l.clock,
            f12[k],
            ((f12[k] - best12.value) / best12.value).abs(),
            f13[k],
            ((f13[k] - best13.value) / best13.value).abs(),
            ex.value,
            ((ex.value - best12.value) / best12.value).abs()
        );
    }
    let _ = writeln!(out, "virtual-work forces: best F12 = {:.6} +- {:.1e}, F13 = {:.6} +- {:.1e}", bv12.value, bv12.error, bv13.value, bv13.error);
    let _ = writeln!(out, "{:>5} {:>8} {:>10} {:>9} {:>10} {:>9} {:>10} {:>10}", "level", "cpu_s", "F12_vw", "rel_err", "F13_vw", "rel_err", "F12_r4", "F13_r4");
    for (k, l) in run.levels.iter().enumerate() {
        // Richardson with the second-order ratio 4 from the previous level.
        let r4 = |x: &[f64]| if k == 0 { x[0] } else { x[k] + (x[k] - x[k - 1]) / 3.0 };
        let _ = writeln!(
            out,
            "{:>5} {:>8.1} {:>10.6} {:>9.1e} {:>10.6} {:>9.1e} {:>10.6} {:>10.6}",
            l.level,
            l.clock,
            v12[k],
            ((v12[k] - bv12.value) / bv12.value).abs(),
            v13[k],
            ((v13[k] - bv13.value) / bv13.value).abs(),
            r4(&v12),
            r4(&v13)
        );
    }
    let _ = writeln!(out, "half model: not benchmarked here (it converges since the ear fix; level 0 costs about 37 s, see README.md)");
    let _ = writeln!(out, "wall {:.1} s", run.wall.as_secs_f64());
    Ok(out)
}
