//! Three beads in Surface Evolver (issue 4): real runs (ignored unless noted)
//! and replays of recorded runs.

use std::path::PathBuf;

use trimer::solution::Termination;
use trimer::solution::details::ForceRoute;
use trimer::evolver::EvolverOptions;
use trimer::evolver::trimer::{ThreeSettings, energy_route, run_levels};
use trimer::evolver::runner::{EvolverRunner, Precision, ProcessRunner};
use trimer::{Control, Gaps3, Morphology, Scene};

fn runner() -> ProcessRunner {
    let keep = std::env::var_os("TRIMER_KEEP").map(PathBuf::from);
    ProcessRunner::locate(None, Precision::Double, keep).expect("evolver installed")
}

fn reference(control: Control) -> Scene {
    Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, control, Morphology::Trimer).unwrap()
}

/// Reference forces of the reference trimer: virtual work extrapolated over
/// levels 0-3 (98k facets in the quarter) with the measured ratio (then the
/// driver's `richardson`; the rule of `trimer::refine` moves them by less
/// than these claims), and that estimate's claim (`trimer bench trimer --max-refinements 3`,
/// README.md last section).
const REF_F12: f64 = REF_VALUES[0];
const REF_F12_ERR: f64 = REF_VALUES[1];
const REF_F13: f64 = REF_VALUES[2];
const REF_F13_ERR: f64 = REF_VALUES[3];
const REF_VALUES: [f64; 4] = [3.902434, 2.8e-4, 6.028935, 1.3e-5];

#[test]
#[ignore]
fn trimer_reference_levels_print() {
    let control = match std::env::var("P") {
        Ok(p) => Control::Pressure(p.parse().unwrap()),
        Err(_) => Control::Volume(0.2),
    };
    let scene = match std::env::var("DIMER_V") {
        Ok(v) => Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v.parse().unwrap()), Morphology::Dimer).unwrap(),
        Err(_) => match (std::env::var("V"), std::env::var("S12")) {
            (Ok(v), Ok(s)) => Scene::three_beads(Gaps3 { s12: s.parse().unwrap(), s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v.parse().unwrap()), Morphology::Trimer).unwrap(),
            _ => reference(control),
        },
    };
    let opts = EvolverOptions::default();
    let levels: u32 = std::env::var("LEV").map(|s| s.parse().unwrap()).unwrap_or(2);
    let model = match std::env::var("MODEL").as_deref() {
        Ok("half") => Some(trimer::evolver::trimer::datafile::ModelKind::Half),
        Ok("full") => Some(trimer::evolver::trimer::datafile::ModelKind::Full),
        _ => None,
    };
    let mut set = ThreeSettings { levels, model, ..ThreeSettings::for_scene(&scene) };
    if let Ok(p) = std::env::var("PRE") {
        set.pre_refine = p.parse().unwrap();
    }
    if let Ok(p) = std::env::var("STAGES") {
        set.stages = p.parse().unwrap();
    }
    if let Ok(p) = std::env::var("SBLOCKS") {
        set.stage_blocks = p.parse().unwrap();
    }
    if let Ok(p) = std::env::var("REFINE_AT") {
        set.refine_before_stage = Some(p.parse().unwrap());
    }
    set.eigen = std::env::var("EIGEN").is_ok();
    let r = runner();
    let t = std::time::Instant::now();
    let run = run_levels(&scene, &opts, &set, &r).unwrap();
    eprintln!("run {:.1} s", t.elapsed().as_secs_f64());
    for l in &run.levels {
        eprintln!(
            "L{} facets {} E {:.10} P {:.6} F12 {:.6} F13 {:.6} F23 {:.6} res {:.2e} oop {:.2e} d {:?} h {:?} {:?} issues {:?} hde {:.1e} gafter {:.1e}",
            l.level, l.analysis.facets, l.energy, l.pressure, l.analysis.pairs.f12, l.analysis.pairs.f13.unwrap(), l.analysis.pairs.f23.unwrap(), l.analysis.pairs.residual, l.analysis.pairs.out_of_plane, l.analysis.d, l.analysis.h, l.analysis.morphology, l.issues, l.hessian_de, l.g_after
        );
        eprintln!("   forces {:?}", l.analysis.forces);
        eprintln!("   virtual work: F12 {:.9} F13 {:.9} F3y {:.6} res {:.2e} clock {:.2}", l.analysis.vw_pairs.f12, l.analysis.vw_pairs.f13.unwrap(), l.analysis.vw_forces[2].y, l.analysis.vw_pairs.residual, l.clock);
    }
    for st in &run.stages {
        eprintln!("   stage {:?}", st);
    }
    let est = trimer::evolver::trimer::force_estimates(&run.levels);
    eprintln!("estimate F12 {:?}\n         F13 {:?}\n rel {:.2e}", est.f12, est.f13, est.rel_error);
    if std::env::var("ER").is_ok() {
        for l in &run.levels {
            let t = std::time::Instant::now();
            let er = energy_route(&scene, &run, l, set.energy_step(l.level), &set, &opts, &r).unwrap();
            eprintln!("L{} energy route {:?} ({:.1} s); contact F12 {:.6} F3y {:.6}", l.level, er, t.elapsed().as_secs_f64(), l.analysis.pairs.f12, l.analysis.forces[2].y);
        }
    }
    let _ = r.version();
}

/// Solves the reference trimer with the real evolver and prints the JSON
/// (`TRIMER_KEEP=DIR` records the run; LEV sets the refinement levels).
#[test]
#[ignore]
fn trimer_solve_print() {
    let scene = reference(Control::Volume(0.2));
    let levels: u32 = std::env::var("LEV").map(|s| s.parse().unwrap()).unwrap_or(1);
    let opts = EvolverOptions { max_refinements: levels, check_energy: true, ..EvolverOptions::default() };
    let sol = trimer::evolver::solve(&scene, &opts, &runner()).unwrap();
    println!("{}", trimer::report::json(&sol));
}

/// Replays a recorded real run (reference trimer, levels 0 and 1, energy
/// route at level 1; tests/data/three/trimer_L1) through the whole driver:
/// forces from the dumped contact lines, reassembly over the two mirror
/// planes, pair decomposition, descriptors, stability and the energy route.
#[test]
fn trimer_replay_reference() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_L1");
    let replay = trimer::evolver::runner::ReplayRunner::new(dir).unwrap();
    let scene = reference(Control::Volume(0.2));
    let opts = EvolverOptions { max_refinements: 1, check_energy: true, ..EvolverOptions::default() };
    let sol = trimer::evolver::solve(&scene, &opts, &replay).unwrap();
    assert_eq!(sol.morphology, Morphology::Trimer);
    assert!((sol.volume - 0.2).abs() < 1e-9, "volume {}", sol.volume);
    let (f12, f13, f23) = (sol.f12, sol.f13.unwrap(), sol.f23.unwrap());
    // The paper: F13 around 6 (close to 2 pi cos 5 deg = 6.26 for V -> 0).
    assert!((5.8..6.2).contains(&f13), "F13 {f13}");
    assert!((3.7..4.0).contains(&f12), "F12 {f12}");
    // Mirror symmetry x -> -x: F13 = F23, no out-of-plane force.
    assert!((f13 - f23).abs() < 1e-9 * f13, "F13 {f13} F23 {f23}");
    assert_eq!(serde_json::from_str::<trimer::Solution>(&trimer::report::json(&sol)).unwrap(), sol, "the JSON reads back");
    let det = sol.details.trimer().expect("trimer details");
    let oop = det.out_of_plane;
    assert!(oop < 1e-9, "out of plane {oop}");
    // Net force: zero in the limit; at 6k facets it is the discretisation error.
    let net = det.net_force;
    assert!(net > 0.0 && net < 2e-2, "net force {net}");
    // Energy route at the same level: dE/ds12 agrees with the contact line to
    // the level's discretisation error (both converge from below).
    let er = det.energy_route.as_ref().expect("--check-energy ran the energy route");
    let fe = er.f12;
    let c12 = det.f12_contact_last_level;
    assert!(fe > c12 && (fe - c12) / c12 < 1e-2, "F12 energy {fe} contact {c12}");
    // Bead 3 moved along y: dE/dy3 = -F3.y.
    let de = er.de_dy3;
    let f3y = er.f3y_contact;
    assert!((de + f3y).abs() / de < 2e-2, "dE/dy3 {de} F3y {f3y}");
    // The virtual-work forces (exact derivative of the discrete energy from
    // the one dump) against the shifted-and-reconverged energy route at the
    // same level: two implementations of dE/dx, 2.5e-4 (F12) and 6e-4 (F3y) apart at level 1.
    let lv = det.levels.last().unwrap();
    let vw12 = lv.f12;
    let vw3y = lv.f3y_virtual_work;
    assert!((vw12 - fe).abs() < 1e-3 * fe, "virtual work F12 {vw12} energy route {fe}");
    assert!((vw3y + de).abs() < 1e-3 * de, "virtual work F3y {vw3y} dE/dy3 {de}");
    // d: from bead 3's surface to beyond the gap (trimer); h: a thin lamella.
    let d = det.d.unwrap();
    let y3 = scene.beads[2].center.y;
    assert!(d > y3 - 1.0 && d < 1.2, "d {d}");
    let h = det.h.unwrap();
    assert!(h > 0.0 && h < 1.0, "h {h}");
    // Stability from `crate::evolver::stability` (fixed V, special normal, L2 metric):
    // the quarter sees only mirror-symmetric modes.
    let v = det.stability.verdict.as_ref().expect("probed");
    assert!(v.stable);
    assert_eq!(v.hessian_index, 0);
    assert_eq!(v.stability_ensemble, trimer::evolver::stability::Ensemble::Volume);
    assert!(v.stability_symmetric_modes_only);
    assert!(v.lowest_eigenvalue > 0.0);
    // Reported forces: the virtual-work route over levels 0-1 with the ratio
    // assumed in [3, 6] (`VIRTUAL_WORK_RATIO_BOUNDS`): the centre of the
    // extrapolations with ratios 3 and 6, x1 + 0.35 d, and half their
    // spread, 0.15 |d|. (Before `trimer::refine`: x1 + d/3 claiming |d|/6;
    // the new value lies inside that claim.)
    assert_eq!(det.force_route, ForceRoute::VirtualWork);
    let (v0, v1) = (det.levels[0].f12, det.levels[1].f12);
    let d = v1 - v0;
    assert!((sol.f12 - (v1 + 0.35 * d)).abs() < 1e-12, "F12 {} levels {v0} {v1}", sol.f12);
    let e12 = det.f12_error;
    assert!((e12 - 0.15 * d.abs()).abs() < 1e-12, "F12 error {e12}");
    assert!((sol.f12 - (v1 + d / 3.0)).abs() <= d.abs() / 6.0, "F12 {} left the old claim", sol.f12);
    assert!(!det.ratio.measured);
    // The contact-line route stays in the details with its own (larger) claim,
    // and the two extrapolations agree within the sum of their claims.
    let (c12, ce12) = (det.f12_contact, det.f12_contact_error);
    assert!(ce12 > e12 && (c12 - sol.f12).abs() < ce12 + e12, "contact {c12} +- {ce12}, virtual work {} +- {e12}", sol.f12);
    // With the bounded ratio two levels claim 6.5e-4 of the largest force
    // (F13), which is 1.004e-3 of F12 itself: per pair (ForceScale::EachPair)
    // the default --tol 1e-3 is just missed, so the solve refines on (the
    // replay has two levels and a cap of 1: MaxRefinements).
    assert!(sol.converged, "{:?}", sol.termination);
    assert_eq!(sol.termination, Termination::MaxRefinements);
    let f12_bar = sol.errors.f12.unwrap();
    assert!((f12_bar - e12 / sol.f12).abs() < 1e-12 && (sol.error_estimate - f12_bar).abs() < 1e-15, "{f12_bar} {}", sol.error_estimate);
    assert!(sol.error_estimate > 1e-3 && sol.error_estimate < 1.1e-3, "{}", sol.error_estimate);
}

/// Replays a recorded `--tol 2e-3 --max-refinements 3` run
/// (tests/data/three/trimer_tol): levels 0-1 claim 1.0e-3 per pair, which meets the
/// tolerance, so no level-2 job runs (the replay has none and would fail);
/// the stability probe then runs on the level-1 dump as its own job.
#[test]
fn trimer_replay_tol_stops_after_two_levels() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_tol");
    let replay = trimer::evolver::runner::ReplayRunner::new(dir).unwrap();
    let scene = reference(Control::Volume(0.2));
    let opts = EvolverOptions { max_refinements: 3, tol: 2e-3, ..EvolverOptions::default() };
    let sol = trimer::evolver::solve(&scene, &opts, &replay).unwrap();
    assert_eq!(sol.refinements, Some(1));
    assert_eq!(sol.termination, Termination::ToleranceReached);
    // per pair: F12's bar, 1.004e-3 of F12, meets 2e-3
    assert!(sol.converged && sol.error_estimate <= 2e-3 && sol.error_estimate > 1e-3, "{}", sol.error_estimate);
    let st = &sol.details.trimer().unwrap().stability;
    assert_eq!(st.stable(), Some(true));
    assert_eq!(st.verdict.as_ref().map(|v| v.hessian_index), Some(0));
    assert!(st.stability_error.is_none());
    // The same levels as the single-job recording: the same forces (before
    // `trimer::refine`: 3.9017313228753987, 6.0288508031501244, claims 4.4e-3, 3.9e-3).
    assert!((sol.f12 - F12_TWO_LEVELS).abs() < 1e-9 && (sol.f13.unwrap() - F13_TWO_LEVELS).abs() < 1e-9, "{} {:?}", sol.f12, sol.f13);
    assert!((sol.f12 - 3.9017313228753987).abs() < 4.4e-3 && (sol.f13.unwrap() - 6.0288508031501244).abs() < 3.9e-3);
}

/// F12, F13 of the reference trimer's recorded levels 0-1 as `solve` reports them.
const F12_TWO_LEVELS: f64 = 3.9021664980302484;
const F13_TWO_LEVELS: f64 = 6.029243058881631;

fn levels_run(scene: &Scene, levels: u32, model: Option<trimer::evolver::trimer::datafile::ModelKind>) -> trimer::evolver::trimer::ThreeRun {
    let set = ThreeSettings { levels, model, ..ThreeSettings::default() };
    run_levels(scene, &EvolverOptions::default(), &set, &runner()).unwrap()
}

/// Issue 4: the same scene in pressure control at the P the volume run
/// reported gives back the same V and forces. Both runs stop at level 1; their
/// meshes come from different relaxation paths, so forces may differ by up
/// to the level's own discretisation error (the change from level 0 to 1),
/// never by more than that or 1e-3, whichever is larger.
#[test]
#[ignore]
fn acceptance_pressure_control_gives_back_volume_and_forces() {
    let vrun = levels_run(&reference(Control::Volume(0.2)), 1, None);
    let lv = vrun.levels.last().unwrap();
    let prun = levels_run(&reference(Control::Pressure(lv.pressure)), 1, None);
    let lp = prun.levels.last().unwrap();
    eprintln!("volume run: V {} P {} E {} F12 {} F13 {:?}", lv.volume, lv.pressure, lv.energy, lv.analysis.pairs.f12, lv.analysis.pairs.f13);
    eprintln!("pressure run: V {} P {} E {} F12 {} F13 {:?} issues {:?}", lp.volume, lp.pressure, lp.energy, lp.analysis.pairs.f12, lp.analysis.pairs.f13, lp.issues);
    assert!((lp.volume - 0.2).abs() < 1e-3 * 0.2, "V {}", lp.volume);
    assert!((lp.energy - lv.energy).abs() < 1e-3 * lv.energy.abs(), "E {} {}", lp.energy, lv.energy);
    let f13 = |r: &trimer::evolver::trimer::ThreeRun, k: usize| r.levels[k].analysis.pairs.f13.unwrap();
    let tol12 = (1e-3 * lv.analysis.pairs.f12).max((vrun.levels[1].analysis.pairs.f12 - vrun.levels[0].analysis.pairs.f12).abs());
    let tol13 = (1e-3 * f13(&vrun, 1)).max((f13(&vrun, 1) - f13(&vrun, 0)).abs());
    assert!((lp.analysis.pairs.f12 - lv.analysis.pairs.f12).abs() < tol12, "F12 {} {}", lp.analysis.pairs.f12, lv.analysis.pairs.f12);
    assert!((f13(&prun, 1) - f13(&vrun, 1)).abs() < tol13, "F13 {} {}", f13(&prun, 1), f13(&vrun, 1));
}

/// Issue 4, reference trimer: the contact-line and the virtual-work forces
/// against the energy route, all extrapolated from the same levels 0-3
/// (`LEV` to change) by the rule of `trimer::refine` (measured ratio): F12
/// against dE/ds12 (bead 3 kept touching) and the force on bead 3 along y
/// against dE/dy3 (opens s13 and s23 together), each to 1e-3. About 10
/// minutes (levels 0-2: 2 minutes; there the contact-line F3y misses, 1.2e-3). Measured numbers: README.md (last
/// section).
#[test]
#[ignore]
fn acceptance_reference_trimer_forces_agree_with_energy_route() {
    use trimer::evolver::trimer::{CONTACT_LINE, VIRTUAL_WORK};
    use trimer::refine::{Convergence, estimate};
    let richardson = |x: &[f64], c: Convergence| estimate(x, c);
    let scene = reference(Control::Volume(0.2));
    let levels: u32 = std::env::var("LEV").map(|s| s.parse().unwrap()).unwrap_or(3);
    let set = ThreeSettings { levels, eigen: false, ..ThreeSettings::default() };
    let opts = EvolverOptions::default();
    let r = runner();
    let run = run_levels(&scene, &opts, &set, &r).unwrap();
    let mut e12 = Vec::new();
    let mut edy = Vec::new();
    for l in &run.levels {
        let er = energy_route(&scene, &run, l, set.energy_step(l.level), &set, &opts, &r).unwrap();
        assert!(er.back_error < 1e-6, "level {} back error {}", l.level, er.back_error);
        eprintln!("L{} energy route F12 {:.6} dE/dy3 {:.6}; contact F12 {:.6} -F3y {:.6}; virtual work F12 {:.6} -F3y {:.6}", l.level, er.f12, er.de_dy3, l.analysis.pairs.f12, -l.analysis.forces[2].y, l.analysis.vw_pairs.f12, -l.analysis.vw_forces[2].y);
        e12.push(er.f12);
        edy.push(er.de_dy3);
    }
    let col = |f: &dyn Fn(&trimer::evolver::trimer::Level) -> f64| -> Vec<f64> { run.levels.iter().map(f).collect() };
    let c12 = richardson(&col(&|l| l.analysis.pairs.f12), CONTACT_LINE);
    let c3y = richardson(&col(&|l| -l.analysis.forces[2].y), CONTACT_LINE);
    let c13 = richardson(&col(&|l| l.analysis.pairs.f13.unwrap()), CONTACT_LINE);
    let v12 = richardson(&col(&|l| l.analysis.vw_pairs.f12), VIRTUAL_WORK);
    let v3y = richardson(&col(&|l| -l.analysis.vw_forces[2].y), VIRTUAL_WORK);
    let (b12, bdy) = (richardson(&e12, Convergence::SECOND_ORDER), richardson(&edy, Convergence::SECOND_ORDER));
    eprintln!("F12: contact {c12:?}\n     energy  {b12:?}\n     virtual {v12:?}");
    eprintln!("F3y: contact {c3y:?}\n     dE/dy3  {bdy:?}\n     virtual {v3y:?}\nF13 contact {c13:?}");
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    eprintln!("contact vs energy: F12 {:.1e}, y3 {:.1e}; virtual work vs energy: F12 {:.1e}, y3 {:.1e}", rel(c12.value, b12.value), rel(c3y.value, bdy.value), rel(v12.value, b12.value), rel(v3y.value, bdy.value));
    assert!((5.8..6.3).contains(&c13.value), "F13 {c13:?}");
    // Every check is evaluated; a failure lists all of them.
    let checks = [
        ("virtual work F12 vs dE/ds12", rel(v12.value, b12.value)),
        ("virtual work F3y vs dE/dy3", rel(v3y.value, bdy.value)),
        ("contact line F12 vs dE/ds12", rel(c12.value, b12.value)),
        ("contact line F3y vs dE/dy3", rel(c3y.value, bdy.value)),
    ];
    assert!(checks.iter().all(|(_, e)| *e < 1e-3), "not within 1e-3: {checks:?}");
}

/// Honest error claim: `solve` on levels 0-1 (what 12 s of CPU give) claims
/// an error (ratio bounded in [3, 6]) that covers the distance of its F12,
/// F13 from the reference values extrapolated over levels 0-3 (README.md,
/// last section), with the reference's own claim added to the distance, and
/// meets the issue's 1e-3. About 30 s.
#[test]
#[ignore]
fn acceptance_two_level_claim_covers_the_reference() {
    let scene = reference(Control::Volume(0.2));
    let opts = EvolverOptions { max_refinements: 1, ..EvolverOptions::default() };
    let sol = trimer::evolver::solve(&scene, &opts, &runner()).unwrap();
    let det = sol.details.trimer().unwrap();
    let (e12, e13) = (det.f12_error, det.f13_error);
    eprintln!("levels 0-1: F12 {} +- {e12:.2e} (ref {REF_F12} +- {REF_F12_ERR:.1e}), F13 {} +- {e13:.2e} (ref {REF_F13} +- {REF_F13_ERR:.1e}); error_estimate {:.2e}", sol.f12, sol.f13.unwrap(), sol.error_estimate);
    assert!((sol.f12 - REF_F12).abs() + REF_F12_ERR <= e12, "F12 {} +- {e12}", sol.f12);
    assert!((sol.f13.unwrap() - REF_F13).abs() + REF_F13_ERR <= e13, "F13 {:?} +- {e13}", sol.f13);
    assert!(sol.error_estimate >= e12.max(e13) / sol.f13.unwrap() - 1e-15);
    assert!(sol.error_estimate <= 1e-3, "{}", sol.error_estimate);
}

/// The bounded two-level claim (the rule of `trimer::refine`, ratio in
/// `VIRTUAL_WORK_RATIO_BOUNDS`) against a finer reference on two scenes other
/// than the reference trimer: levels 0-2 by the driver's path, the reference
/// is the measured-ratio estimate over levels 0-2, whose value must lie
/// inside the two-level claim; the measured ratios must lie in the bounds,
/// and the two-level claim (12 s of CPU) must meet 1e-3. The finer
/// estimate's own claim is not added to the distance: on the evolver bridge
/// matrix (`trimer bench calibrate`, 71 pairs of 3- and 4-level estimates)
/// the coarser claim covered the exact value in 68 and the finer value in
/// 68, but held the finer claim's whole interval in only 57, since the
/// claims are several times the actual errors (median 7-10). Measured in
/// session 4: V = 0.25, s12 = 0.15: ratios 4.97 / 3.76 (F12 / F13), two-level
/// F12 3.135986 +- 1.92e-3 against the finer 3.134834; V = 0.2, s12 = 0.05:
/// 4.01 / 3.85. About 9 min wall.
#[test]
#[ignore]
fn acceptance_bounded_two_level_claim_covers_finer_levels() {
    use trimer::evolver::trimer::{VIRTUAL_WORK, VIRTUAL_WORK_RATIO_BOUNDS};
    use trimer::refine::estimate;
    let mut failures = Vec::new();
    for (v, s12) in [(0.25, 0.15), (0.2, 0.05)] {
        let scene = Scene::three_beads(Gaps3 { s12, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v), Morphology::Trimer).unwrap();
        let set = ThreeSettings { levels: 2, eigen: false, ..ThreeSettings::for_scene(&scene) };
        let run = run_levels(&scene, &EvolverOptions::default(), &set, &runner()).unwrap();
        assert!(run.levels[2].issues.is_empty() && run.levels[1].issues.is_empty(), "{:?}", run.levels.iter().map(|l| &l.issues).collect::<Vec<_>>());
        let f12: Vec<f64> = run.levels.iter().map(|l| l.analysis.vw_pairs.f12).collect();
        let f13: Vec<f64> = run.levels.iter().map(|l| l.analysis.vw_pairs.f13.unwrap()).collect();
        let two: Vec<_> = [&f12, &f13].iter().map(|x| estimate(&x[..2], VIRTUAL_WORK)).collect();
        let fine: Vec<_> = [&f12, &f13].iter().map(|x| estimate(x, VIRTUAL_WORK)).collect();
        let claim = two[0].error.max(two[1].error) / two[0].value.max(two[1].value);
        eprintln!("V {v} s12 {s12}: two-level F12 {:.6} +- {:.2e}, F13 {:.6} +- {:.2e} (claim {claim:.2e} at {:.1} s CPU); levels 0-2 F12 {:.6} +- {:.2e} ratio {:.3}, F13 {:.6} +- {:.2e} ratio {:.3}",
            two[0].value, two[0].error, two[1].value, two[1].error, run.levels[1].clock, fine[0].value, fine[0].error, fine[0].ratio, fine[1].value, fine[1].error, fine[1].ratio);
        for (name, t, f) in [("F12", &two[0], &fine[0]), ("F13", &two[1], &fine[1])] {
            if !(f.ratio_measured && VIRTUAL_WORK_RATIO_BOUNDS.contains(f.ratio)) {
                failures.push(format!("V {v} s12 {s12} {name}: ratio {} outside the bounds", f.ratio));
            }
            if (t.value - f.value).abs() > t.error {
                failures.push(format!("V {v} s12 {s12} {name}: two-level {} +- {} does not cover {} (+- {})", t.value, t.error, f.value, f.error));
            }
        }
        if claim > 1e-3 {
            failures.push(format!("V {v} s12 {s12}: two-level claim {claim:.2e} above 1e-3"));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// `--tol` stops refinement as soon as the claim meets it: at 5e-4 levels 0-1
/// claim 7e-4, so one more level runs (its own job from the level-1 dump),
/// whose claim must meet the tolerance and cover the reference; the stability
/// probe then runs on the level-2 dump. About 60 s.
#[test]
#[ignore]
fn acceptance_tol_stops_refinement_at_the_first_level_that_meets_it() {
    let scene = reference(Control::Volume(0.2));
    let opts = EvolverOptions { max_refinements: 3, tol: 5e-4, ..EvolverOptions::default() };
    let sol = trimer::evolver::solve(&scene, &opts, &runner()).unwrap();
    let det = sol.details.trimer().unwrap();
    let (e12, e13) = (det.f12_error, det.f13_error);
    eprintln!("F12 {} +- {e12:.2e}, F13 {:?} +- {e13:.2e}, error_estimate {:.2e}, level {:?}, cpu {} s, wall {:.1} s, stable {:?}", sol.f12, sol.f13, sol.error_estimate, sol.refinements, det.cpu_s, sol.wall_s, sol.details.stable());
    assert_eq!(sol.refinements, Some(2));
    assert_eq!(sol.termination, Termination::ToleranceReached);
    assert!(sol.error_estimate <= 5e-4 && sol.converged);
    assert!(det.ratio.measured);
    assert_eq!(det.ratio.in_bounds, Some(true));
    assert!((sol.f12 - REF_F12).abs() <= e12 + REF_F12_ERR, "F12 {} +- {e12}", sol.f12);
    assert!((sol.f13.unwrap() - REF_F13).abs() <= e13 + REF_F13_ERR, "F13 {:?} +- {e13}", sol.f13);
    assert_eq!(sol.details.stable(), Some(true));
}

/// Issue 4: the half model (mirror z = 0 only) of a symmetric scene (s13 =
/// s23) against the quarter model, level 1. Both take the same relaxation
/// path (the half model's 40 grooming blocks before level 0's Newton, given to
/// the quarter too): the level-1 state depends on the path by more than 1e-3
/// in F13 (tangential mesh relaxation), so different paths would compare
/// paths, not models. Measured: F12 6.6e-4, F13 5.6e-5, P 1.6e-5, E 2.7e-5
/// (relative); the half model's F13 and F23 agree to 6e-5. About 100 s.
#[test]
#[ignore]
fn acceptance_quarter_and_half_model_agree() {
    use trimer::evolver::trimer::datafile::{ASYM_PRE_NEWTON_BLOCKS, ModelKind};
    let scene = reference(Control::Volume(0.2));
    let r = runner();
    let opts = EvolverOptions::default();
    let qset = ThreeSettings { levels: 1, pre_newton_blocks: Some(ASYM_PRE_NEWTON_BLOCKS), ..ThreeSettings::default() };
    let q = run_levels(&scene, &opts, &qset, &r).unwrap();
    let hset = ThreeSettings { levels: 1, model: Some(ModelKind::Half), ..ThreeSettings::default() };
    let h = run_levels(&scene, &opts, &hset, &r).unwrap();
    let (lq, lh) = (q.levels.last().unwrap(), h.levels.last().unwrap());
    eprintln!("quarter: E {} P {} F12 {} F13 {:?} issues {:?}", lq.energy, lq.pressure, lq.analysis.pairs.f12, lq.analysis.pairs.f13, lq.issues);
    eprintln!("half: E {} P {} F12 {} F13 {:?} F23 {:?} issues {:?}", lh.energy, lh.pressure, lh.analysis.pairs.f12, lh.analysis.pairs.f13, lh.analysis.pairs.f23, lh.issues);
    assert_eq!(h.model.kind, ModelKind::Half);
    // Newton converged at level 1 in both models.
    assert!(lq.issues.is_empty() && lh.issues.is_empty(), "{:?} {:?}", lq.issues, lh.issues);
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(lh.energy, lq.energy) < 1e-4, "E {} {}", lh.energy, lq.energy);
    assert!(rel(lh.pressure, lq.pressure) < 1e-3, "P {} {}", lh.pressure, lq.pressure);
    assert!(rel(lh.analysis.pairs.f12, lq.analysis.pairs.f12) < 1e-3, "F12 {} {}", lh.analysis.pairs.f12, lq.analysis.pairs.f12);
    let (q13, h13, h23) = (lq.analysis.pairs.f13.unwrap(), lh.analysis.pairs.f13.unwrap(), lh.analysis.pairs.f23.unwrap());
    assert!(rel(h13, q13) < 1e-3, "F13 {h13} {q13}");
    // The half model does not impose F13 = F23: it must come out.
    assert!(rel(h23, h13) < 1e-3, "F13 {h13} F23 {h23}");
}

/// The half and full models groom before level 0's first Newton phase (their
/// first special-normal step diverges right after the continuation); the
/// quarter model's script is unchanged (no such line). No evolver run.
#[test]
fn asymmetric_models_groom_before_first_newton() {
    use trimer::evolver::trimer::datafile::{ASYM_PRE_NEWTON_BLOCKS, ModelKind};
    use trimer::evolver::trimer::build_job;
    let scene = reference(Control::Volume(0.2));
    let line = format!("relax({ASYM_PRE_NEWTON_BLOCKS}); w ");
    for (kind, expect) in [(ModelKind::Quarter, false), (ModelKind::Half, true), (ModelKind::Full, true)] {
        let set = ThreeSettings { levels: 1, model: Some(kind), ..ThreeSettings::default() };
        let job = build_job(&scene, &EvolverOptions::default(), &set).unwrap();
        assert_eq!(job.script.contains(&line), expect, "{kind:?}");
        // Level 0 by `converge_level`, the refined level by `converge_refined`.
        assert_eq!(job.script.matches("converge_level();").count(), 1, "{kind:?}");
        assert_eq!(job.script.matches("converge_refined();").count(), 1, "{kind:?}");
    }
}

/// Issue 4: quarter and full model agree to 1e-3 (level 1). Failed before the
/// pre-Newton grooming (Newton diverged). Since the fix, measured at level 1
/// (24k facets, same path): E 5e-6, F12 4.1e-4, F13 1.5e-4 (about 170 s).
#[test]
#[ignore]
fn acceptance_quarter_and_full_model_agree() {
    use trimer::evolver::trimer::datafile::{ASYM_PRE_NEWTON_BLOCKS, ModelKind};
    let scene = reference(Control::Volume(0.2));
    let (r, opts) = (runner(), EvolverOptions::default());
    // The quarter takes the full model's relaxation path (the same pre-Newton
    // grooming), as in the half-model test: the level-1 meshes then differ by
    // the model only, not by the path.
    let qset = ThreeSettings { levels: 1, pre_newton_blocks: Some(ASYM_PRE_NEWTON_BLOCKS), ..ThreeSettings::default() };
    let q = run_levels(&scene, &opts, &qset, &r).unwrap();
    let fset = ThreeSettings { levels: 1, model: Some(ModelKind::Full), ..ThreeSettings::default() };
    let f = run_levels(&scene, &opts, &fset, &r).unwrap();
    let (lq, lf) = (q.levels.last().unwrap(), f.levels.last().unwrap());
    eprintln!("quarter: E {} F12 {} F13 {:?}; full: E {} F12 {} F13 {:?} F23 {:?}", lq.energy, lq.analysis.pairs.f12, lq.analysis.pairs.f13, lf.energy, lf.analysis.pairs.f12, lf.analysis.pairs.f13, lf.analysis.pairs.f23);
    assert!((lq.energy - lf.energy).abs() < 1e-3 * lq.energy.abs());
    assert!((lq.analysis.pairs.f12 - lf.analysis.pairs.f12).abs() < 1e-3 * lq.analysis.pairs.f12);
    assert!((lq.analysis.pairs.f13.unwrap() - lf.analysis.pairs.f13.unwrap()).abs() < 1e-3 * lq.analysis.pairs.f13.unwrap());
}

/// The start surface's volume and energy as evolver computes them (facets
/// plus the caps' line integrals with the per-cap poles) against the
/// independent Rust route (divergence over the facets plus a quadrature of
/// the wetted caps over the sphere, and the caps' area by the same
/// quadrature): checks the signs and orientation of every integrand, for
/// each model. Real evolver, about a second.
#[test]
fn start_volume_and_wetted_area_agree_with_independent_quadrature() {
    use trimer::evolver::trimer::datafile::{DatafileSpec, ModelKind, ThreeModel, TrimerStart, check_start, datafile, trimer_start};
    use trimer::evolver::runner::EvolverJob;
    let scene = reference(Control::Volume(0.2));
    let r = runner();
    for kind in [ModelKind::Quarter, ModelKind::Half, ModelKind::Full] {
        let model = ThreeModel::new(&scene, kind).unwrap();
        let mut errs = Vec::new();
        for (nu, nv) in [(20, 15), (40, 30)] {
            let start = TrimerStart { nu, nv, ..ThreeSettings::default().start };
            let mesh = trimer_start(&model, &start).unwrap();
            let ck = check_start(&model, &mesh, &start);
            let theta = 50.0_f64;
            let spec = DatafileSpec { theta0_deg: theta, volume_part: Some(ck.volume_part), pressure: None, title: "start check".into(), guards: false };
            let fe = datafile(&model, &mesh, &spec).unwrap();
            let script = "printf \"TRIMER vol %.17g\\n\", body[1].volume;\nprintf \"TRIMER energy %.17g\\n\", total_energy;\nprintf \"TRIMER area %.17g\\n\", total_area;\nquit 0\n";
            let job = EvolverJob { name: "start".into(), datafile: fe, script: script.into(), outputs: vec![], timeout: std::time::Duration::from_secs(60) };
            let run = r.run(&job).unwrap();
            let res = trimer::evolver::dump::parse_results(&run.log).unwrap();
            let vol = res.get("vol").unwrap();
            // Wetted area from evolver's energy: E = A_lv - cos(theta) A_wet.
            let wet = (res.get("area").unwrap() - res.get("energy").unwrap()) / theta.to_radians().cos();
            let ev = (vol - ck.volume_part).abs() / ck.volume_part;
            let ea = (wet - ck.wetted_area_part).abs() / ck.wetted_area_part;
            eprintln!("{kind:?} {nu}x{nv}: V evolver {vol} independent {} (rel {ev:.1e}); A_wet evolver {wet} independent {} (rel {ea:.1e})", ck.volume_part, ck.wetted_area_part);
            errs.push((ev, ea));
        }
        // Evolver integrates along the chords of the contact polygon, the
        // quadrature over the true start curve: they must agree to O(h^2).
        let (c, f) = (errs[0], errs[1]);
        assert!(f.0 < 1e-2 && f.1 < 1e-2, "{kind:?}: {errs:?}");
        assert!(c.0 / f.0 > 3.0 && c.1 / f.1 > 3.0, "{kind:?}: not second order: {errs:?}");
    }
}

/// Development aid: analyses every `*.dmp` in `$DUMPS` (reference trimer,
/// quarter model) and prints both force routes. No evolver run.
#[test]
#[ignore]
fn analyse_dumps_print() {
    use trimer::evolver::trimer::datafile::{ModelKind, ThreeModel};
    let Ok(dir) = std::env::var("DUMPS") else { return };
    let scene = reference(Control::Volume(0.2));
    let model = ThreeModel::new(&scene, ModelKind::Quarter).unwrap();
    let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "dmp")).collect();
    names.sort();
    for p in names {
        let text = std::fs::read_to_string(&p).unwrap();
        let mesh = trimer::evolver::dump::parse_dump(&text).unwrap();
        let pressure = mesh.bodies[0].pressure.unwrap();
        let a = trimer::evolver::trimer::analyse_level(&model, scene.theta0(), pressure, &text).unwrap();
        eprintln!(
            "{} facets {} P {:.6} F12 cl {:.6} vw {:.6} F13 cl {:.6} vw {:.6} F3y cl {:.6} vw {:.6}",
            p.file_name().unwrap().to_string_lossy(), a.facets, pressure, a.pairs.f12, a.vw_pairs.f12, a.pairs.f13.unwrap(), a.vw_pairs.f13.unwrap(), a.forces[2].y, a.vw_forces[2].y
        );
    }
}

/// Development aid for the slow contact-line convergence: bead 3's
/// contact-line force along y per 10-degree bin of the angle psi of the
/// segment midpoint out of the plane z = 0 (seen from bead 3's centre, around
/// its pole: psi = 0 where the contact line crosses z = 0 next to the 13 and
/// 23 contacts, 90 at the top of the throat), for every `three_L*.dmp` in
/// `$DUMPS`, and the change of each bin between successive levels. No evolver run.
#[test]
#[ignore]
fn contact_line_force_by_angle_print() {
    use trimer::evolver::trimer::datafile::{ModelKind, ThreeModel};
    use trimer::forces::{Mirror, contact_edges, line_forces, reassemble};
    let Ok(dir) = std::env::var("DUMPS") else { return };
    let scene = reference(Control::Volume(0.2));
    let model = ThreeModel::new(&scene, ModelKind::Quarter).unwrap();
    let map: Vec<(usize, usize)> = model.caps.iter().map(|c| (c.constraint, c.bead)).collect();
    let theta = scene.theta0();
    let c3 = model.beads[2].center;
    let mut prev: Option<Vec<f64>> = None;
    for k in 0..6 {
        let p = std::path::Path::new(&dir).join(format!("three_L{k}.dmp"));
        let Ok(text) = std::fs::read_to_string(&p) else { break };
        let mesh = trimer::evolver::dump::parse_dump(&text).unwrap();
        let pressure = mesh.bodies[0].pressure.unwrap();
        let edges = contact_edges(&mesh, &map, &model.beads).unwrap();
        let full = reassemble(&edges, &[Mirror::z0(), Mirror::x0()], &model.beads).unwrap();
        let mut bins = vec![0.0; 9];
        let mut len = [0.0; 9];
        for e in full.iter().filter(|e| e.bead == 2) {
            let line = line_forces(std::slice::from_ref(e), &model.beads, theta)[2];
            let area = 0.5 * (e.a - c3).cross(&(e.b - c3));
            let fy = line.y - pressure * area.y;
            let u = (e.a.coords + e.b.coords) / 2.0 - c3.coords;
            let psi = u.z.abs().atan2(u.x.abs()).to_degrees();
            let b = ((psi / 10.0) as usize).min(8);
            bins[b] += fy;
            len[b] += (e.b - e.a).norm();
        }
        let total: f64 = bins.iter().sum();
        eprintln!("L{k}: F3y {total:.6}; per bin {:?}; segments' length per bin {:?}", bins.iter().map(|x| format!("{x:.5}")).collect::<Vec<_>>(), len.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>());
        if let Some(pb) = &prev {
            eprintln!("   change from L{}: {:?}", k - 1, bins.iter().zip(pb).map(|(a, b)| format!("{:.5}", a - b)).collect::<Vec<_>>());
        }
        prev = Some(bins);
    }
}

/// Development aid: the energy route on the dump `$DUMP` (reference trimer,
/// quarter model; `LEVEL` names the job), printed.
#[test]
#[ignore]
fn energy_route_dump_print() {
    use trimer::evolver::trimer::datafile::{ModelKind, ThreeModel};
    let Ok(path) = std::env::var("DUMP") else { return };
    let scene = reference(Control::Volume(0.2));
    let model = ThreeModel::new(&scene, ModelKind::Quarter).unwrap();
    let level: u32 = std::env::var("LEVEL").map(|s| s.parse().unwrap()).unwrap_or(0);
    let set = ThreeSettings::default();
    let ds: f64 = std::env::var("DS").map(|s| s.parse().unwrap()).unwrap_or(set.energy_step(level));
    let dump = std::fs::read_to_string(path).unwrap();
    let t = std::time::Instant::now();
    let er = trimer::evolver::trimer::energy_route_dump(&scene, &model, level, &dump, ds, &set, &EvolverOptions::default(), &runner()).unwrap();
    eprintln!("L{level} energy route {er:?} ({:.1} s)", t.elapsed().as_secs_f64());
}

/// Refined levels start with Newton in volume control (measured 3x faster at
/// level 1) but groom first in pressure control (Newton on the refined
/// fixed-P surface aborted); level 0 drops the guards and runs its own cycle
/// count. No evolver run.
#[test]
fn refined_levels_groom_first_only_in_pressure_control() {
    use trimer::evolver::trimer::build_job;
    let opts = EvolverOptions::default();
    let set = ThreeSettings { levels: 2, ..ThreeSettings::default() };
    let v = build_job(&reference(Control::Volume(0.2)), &opts, &set).unwrap().script;
    let p = build_job(&reference(Control::Pressure(-5.8)), &opts, &set).unwrap().script;
    assert!(v.contains("if cycles > 0 then relax(2);") && !p.contains("if cycles > 0 then relax(2);"));
    assert!(p.contains("procedure converge_refined()") && p.contains("    relax(2);\n    newton();"));
    // Level 0: the guards go (continuation aids), then its own cycle count.
    let l0 = v.lines().find(|l| l.starts_with("level := 0;")).unwrap();
    assert!(l0.contains("unset vertex constraint 6;") && l0.contains(&format!("max_cycles := {}; converge_level();", set.level0_cycles)), "{l0}");
    assert_eq!(v.matches("converge_refined();").count(), 2);
}
