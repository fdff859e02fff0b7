//! The built-in minimizer on three-bead meshes: a recorded evolver trimer
//! level-0 dump (tests/data/three/trimer_L1: the anchor s12 = 0.1, bead 3
//! touching, V = 0.2, theta0 = 5 deg, quarter model, 1536 facets) relaxed
//! in Rust: "relax evolver's answer and see whether it moves".

mod common;

use std::path::Path;

use trimer::evolver::dump::parse_dump;
use trimer::evolver::runner::read_recorded;
use trimer::evolver::trimer::datafile::ThreeModel;
use trimer::evolver::trimer::{analyse_level, VIRTUAL_WORK};
use trimer::minimizer::trimer::{solve_from_start, trimer_shape, without_guards, Start};
use trimer::refine::estimate;
use trimer::scene::Gaps3;
use trimer::{Control, Morphology, Scene};

fn recorded(p: &str) -> String {
    read_recorded(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_L1").join(p)).unwrap()
}

/// Evolver's printed pressure of levels 0 and 1 (`TRIMER level` lines of the recording).
const P_EVOLVER: [f64; 2] = [-5.786_773_867_121_299, -5.812582258065512];
/// Evolver's printed whole-surface energy of level 0.
const E_EVOLVER_L0: f64 = -1.983_701_861_741_133_5;

/// Relaxing evolver's level 0 in Rust (normal motion, 1.0 s): the energy
/// does not go up (measured: down by 3.9e-6, evolver's level 0 runs one
/// converge cycle by design), the volume stays 0.2 (to 1e-12), no free
/// vertex ends inside a bead, the mesh stays a trimer, and the forces move
/// by less than evolver's own error claim for the scene (its two-level
/// estimate, virtual work: measured F12 moves 1.5e-3, F13 1.1e-3, the
/// claim is 3.9e-3 on F13).
#[test]
fn evolver_level0_relaxed_in_rust_lowers_e_keeps_v_and_moves_forces_less_than_the_claim() {
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap();
    let model = ThreeModel::for_scene(&scene, false).unwrap();
    let d0 = recorded("three/three_L0.dmp");
    let d1 = recorded("three_L1/three_L1.dmp");
    // evolver's claim: its virtual-work estimate over its levels 0, 1
    let (a0, a1) = (analyse_level(&model, scene.theta0(), P_EVOLVER[0], &d0).unwrap(), analyse_level(&model, scene.theta0(), P_EVOLVER[1], &d1).unwrap());
    let f13 = estimate(&[a0.vw_pairs.f13.unwrap(), a1.vw_pairs.f13.unwrap()], VIRTUAL_WORK);
    let f12 = estimate(&[a0.vw_pairs.f12, a1.vw_pairs.f12], VIRTUAL_WORK);
    let claim = f12.error.max(f13.error);
    assert!(claim > 1e-3 && claim < 1e-2, "evolver's claim {claim}");

    let start = Start { mesh: without_guards(&parse_dump(&d0).unwrap()), level: 0, source: "recorded evolver level 0 dump".into(), pressure: P_EVOLVER[0], wall_s: 0.0 };
    let r = solve_from_start(&scene, &model, &start, 0, 1e-3, trimer_shape).unwrap();
    assert_eq!(r.levels.len(), 1);
    let l = &r.levels[0];
    let s = &r.start_relaxation;
    eprintln!("{s:?}\n{} it, res {:.2e}, {:.2} s", l.iterations, l.relative_residual, l.wall_s);
    assert!(l.issues.is_empty(), "{:?}", l.issues);
    assert!(l.termination.converged() && l.relative_residual < 1e-7, "{:?} {}", l.termination, l.relative_residual);
    // the Rust energy of the dump is evolver's
    assert!((s.energy_start - E_EVOLVER_L0).abs() < 1e-10, "{} vs {E_EVOLVER_L0}", s.energy_start);
    assert!(s.energy_relaxed <= s.energy_start + 1e-12, "E went up: {s:?}");
    assert!(s.energy_start - s.energy_relaxed < 1e-4, "E fell by more than a converge cycle: {s:?}");
    assert!((l.volume - 0.2).abs() < 1e-12, "volume {}", l.volume);
    assert!(l.min_clearance > 0.0, "clearance {}", l.min_clearance);
    for (name, a, b) in [("F12", s.f12_start, s.f12_relaxed), ("F13", s.f13_start, s.f13_relaxed), ("F23", s.f23_start, s.f23_relaxed)] {
        assert!((a - b).abs() < claim, "{name} moved {:.3e} (evolver's claim {claim:.3e})", (a - b).abs());
    }
    // the relaxation did something (the dump is one cycle from converged) but not much
    let mv = s.max_vertex_move.expect("no merges at level 0");
    assert!(mv > 1e-6 && mv < 1e-2, "{s:?}");
}

/// The recorded evolver dimer's Newton level 0 (V = 0.13, s = 0,
/// tests/data/three/dimer_solve_V0.13) relaxed and refined in Rust (MAXL
/// levels above 0, default 0). Measured with MAXL=1: level 0 relaxes in 355
/// iterations (0.9 s), E -1.5665903 (evolver -1.5665900), P -4.14304
/// (evolver -4.14061), F13 5.10622 (dump 5.10323), d 0.0264; level 1 (6117
/// facets after 2 squeeze merges; without the squeeze it stalled at |r|/|g|
/// = 3.2e-3 with a free vertex 1.4e-5 inside bead 3) 1261 iterations, 40 s
/// on a loaded machine, E -1.5704986 (evolver -1.5705471), P -4.14415
/// (evolver -4.14397), F13 5.10834; two-level F13 5.10908 +- 3.2e-4
/// against evolver's 5.10890 +- 3.9e-4 (asserted with MAXL >= 1;
/// re-measured in session 7: the same numbers, level 1 230 s at load 15).
#[test]
#[ignore]
fn dimer_level0_relaxed_in_rust() {
    use trimer::minimizer::dimer::dimer_shape;
    let scene = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.13), Morphology::Dimer).unwrap();
    let model = ThreeModel::for_scene(&scene, false).unwrap();
    let d0 = read_recorded(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/dimer_solve_V0.13/dimer_solve/dimer_N0.dmp")).unwrap();
    let start = Start { mesh: without_guards(&parse_dump(&d0).unwrap()), level: 0, source: "recorded".into(), pressure: -4.140_612_944_238_909, wall_s: 0.0 };
    let max: u32 = std::env::var("MAXL").ok().and_then(|s| s.parse().ok()).unwrap_or(0);
    let r = trimer::minimizer::trimer::solve_from_start_with(&scene, &model, &start, max, 1e-9, dimer_shape, trimer::minimizer::dimer::settings()).unwrap();
    eprintln!("{:?}", r.start_relaxation);
    for l in &r.levels {
        eprintln!("L{} facets {} E {:.9} P {:.7} F12 {:.6} F13 {:.6} it {} res {:.2e} {:.1}s clear {:.2e} merges {} d {:?} {:?}", l.level, l.facets, l.energy, l.pressure, l.analysis.vw_pairs.f12, l.analysis.vw_pairs.f13.unwrap(), l.iterations, l.relative_residual, l.wall_s, l.min_clearance, l.merges, l.analysis.d, l.issues);
    }
    eprintln!("{:?}\n{:?}", r.estimates, r.termination);
    let l0 = &r.levels[0];
    assert!(l0.issues.is_empty() && r.start_relaxation.energy_relaxed <= r.start_relaxation.energy_start + 1e-12, "{:?}", l0.issues);
    assert!((l0.volume - 0.13).abs() < 1e-12);
    if max >= 1 {
        // evolver's recorded dimer run, levels 0-1: F13 5.10890 +- 3.9e-4
        let f13 = r.estimates.f13.unwrap();
        assert!(r.levels.iter().all(|l| l.issues.is_empty()), "a level with issues");
        assert!((f13.value - 5.108_90).abs() <= f13.error + 3.9e-4, "F13 {} +- {} against evolver's 5.10890 +- 3.9e-4", f13.value, f13.error);
    }
}

/// The rust dimer's start: the evolver dimer job run to its Newton level 0
/// only (the fake answers with the recorded V = 0.13 run, its level 1 cut
/// from the log), that level's dump parsed without its guards, at
/// evolver's level-0 pressure.
#[test]
fn rust_dimer_starts_from_the_evolver_dimers_newton_level_0() {
    use trimer::minimizer::dimer::evolver_start;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/dimer_solve_V0.13");
    let mut fake = common::FakeEvolver::new(&dir, |_, _| common::Reply::Recorded("dimer_solve"));
    fake.edit = Box::new(|_, _, log| log.lines().filter(|l| !l.starts_with("TRIMER dlevel 1")).collect::<Vec<_>>().join("\n"));
    let scene = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.13), Morphology::Dimer).unwrap();
    let (model, start) = evolver_start(&scene, &trimer::evolver::EvolverOptions::default(), &fake).unwrap();
    let jobs = fake.issued();
    assert_eq!(jobs.len(), 1);
    assert_eq!(jobs[0].outputs, ["dimer_flow.dmp", "dimer_N0.dmp"], "the flow and Newton level 0 only");
    assert_eq!(start.level, 0);
    assert_eq!(start.source, "evolver dimer Newton level 0 dump");
    assert!((start.pressure + 4.140_612_944_238_909).abs() < 1e-12, "{}", start.pressure);
    assert_eq!(start.mesh.facets.len(), 1530);
    assert!(start.mesh.vertices.iter().all(|v| v.constraints.iter().all(|c| *c <= 5)), "guards left");
    assert_eq!(model.caps.len(), 2, "quarter model: caps on beads 2 and 3");
}

/// The rust dimer from its own start (no evolver process;
/// minimizer::dimer::solve_scene_rust_start, what `--engine rust
/// --morphology dimer` runs: continuation from 20 deg, 50-block flow,
/// Newton; minimizer::start) at s = 0, V = 0.13, theta0 5, levels 0-1,
/// against the recorded evolver dimer solve of the same scene (replayed:
/// levels 0-2, F13 5.109046 +- 6.0e-4, F12 0.027945 +- 6.9e-4, P -4.144623
/// (finest level) +- 5.8e-4, E extrapolated -1.571874 +- 4.6e-4): F13,
/// F12, P and E within the combined bars, the details naming the rust
/// start. Measured (session 9, load 13): start 255 s (flow stationary, d
/// 0.0249, 5 squeeze merges), whole 309 s; levels 1304, 5216 facets; F13
/// 5.109275 +- 4.2e-4 (difference 2.3e-4, combined 1.0e-3), F12 0.027599
/// +- 2.3e-3, P -4.143858 +- 6.6e-4 (difference 7.7e-4, combined
/// 1.2e-3), E -1.570138 +- 4.7e-3 (difference 1.7e-3, combined 5.2e-3).
#[test]
#[ignore]
fn rust_dimer_from_its_own_start_agrees_with_evolver() {
    let scene = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.13), Morphology::Dimer).unwrap();
    let replay = trimer::evolver::runner::ReplayRunner::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/dimer_solve_V0.13")).unwrap();
    let ev = trimer::evolver::solve(&scene, &trimer::evolver::EvolverOptions::default(), &replay).unwrap();
    let evd = ev.details.dimer().unwrap();
    let t = std::time::Instant::now();
    let sol = trimer::minimizer::dimer::solve_scene_rust_start(&scene, &trimer::evolver::EvolverOptions { max_refinements: 1, ..Default::default() }).unwrap();
    let d = sol.details.rust_three().unwrap();
    for l in &d.levels {
        eprintln!("L{} {} facets E {:.9} P {:.7} F12 {:.6} F13 {:.6} merges {} res {:.1e} {:.1} s {:?}", l.level, l.facets, l.energy, l.pressure, l.f12, l.f13.unwrap(), l.merges, l.relative_residual, l.wall_s, l.issues);
    }
    eprintln!("start: {} ({:.0} s); whole {:.0} s", d.start, d.start_wall_s, t.elapsed().as_secs_f64());
    assert!(d.start.contains("rust dimer start") && d.start.contains("no evolver"), "{}", d.start);
    assert!(sol.evolver_version.is_none());
    assert_eq!(sol.morphology, Morphology::Dimer);
    assert!(sol.converged, "{:?}", sol.termination);
    let within = |name: &str, x: f64, e: f64, evx: f64, eve: f64| {
        eprintln!("{name}: rust {x} +- {e:.2e}, evolver {evx} +- {eve:.2e}, difference {:.2e}, combined {:.2e}", x - evx, e + eve);
        assert!((x - evx).abs() <= e + eve, "{name}: {x} +- {e} vs evolver {evx} +- {eve}");
    };
    within("F13", sol.f13.unwrap(), d.f13_error, ev.f13.unwrap(), evd.f13_error);
    within("F12", sol.f12, d.f12_error, ev.f12, evd.f12_error);
    within("P", sol.pressure, d.pressure_error, ev.pressure, ev.errors.pressure.unwrap() * ev.pressure.abs());
    within("E", sol.energy, d.energy_error, evd.energy_extrapolated, evd.energy_error);
}

fn anchor() -> (Scene, ThreeModel, Start) {
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap();
    let model = ThreeModel::for_scene(&scene, false).unwrap();
    let d0 = recorded("three/three_L0.dmp");
    let start = Start { mesh: without_guards(&parse_dump(&d0).unwrap()), level: 0, source: "recorded evolver level 0 dump".into(), pressure: P_EVOLVER[0], wall_s: 0.0 };
    (scene, model, start)
}

/// Fixed pressure on the trimer (E - P V, no volume constraint, Newton
/// along the normals with the exact Hessian) from the recorded anchor
/// dump, at the pressure the fixed-volume relaxation of the same dump
/// finds: both controls land on the same discrete equilibrium (the volume
/// comes out 0.2, E and the forces agree), every level is at the imposed
/// P, and the Rust probe's fixed-P verdict (the state's own ensemble now)
/// is the fixed-V run's other-ensemble verdict. Measured (3 s; the fixed-P
/// level 0.3 s, 9 Newton steps to |r|/|g| 5e-14): V - 0.2 = -1.6e-11,
/// differences in E 9e-11, F12 4e-11, F13 -1.9e-10; lowest eigenvalue at
/// fixed P 23.6001 against the fixed-V run's other ensemble 23.6051 (the
/// two meshes differ tangentially), both index 0.
#[test]
fn trimer_at_fixed_pressure_lands_on_the_fixed_volume_equilibrium() {
    let (scene_v, model, start) = anchor();
    let rv = solve_from_start(&scene_v, &model, &start, 0, 1e-3, trimer_shape).unwrap();
    let lv = &rv.levels[0];
    let scene_p = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Pressure(lv.pressure), Morphology::Trimer).unwrap();
    let rp = solve_from_start(&scene_p, &model, &start, 0, 1e-3, trimer_shape).unwrap();
    let lp = &rp.levels[0];
    let (fv, fp) = (&lv.analysis.vw_pairs, &lp.analysis.vw_pairs);
    eprintln!(
        "fixed V: P {:.9} E {:.10} F12 {:.8} F13 {:.8}\nfixed P: V {:.10} E {:.10} F12 {:.8} F13 {:.8}; {} Newton steps, res {:.1e}, {:.2} s",
        lv.pressure, lv.energy, fv.f12, fv.f13.unwrap(), lp.volume, lp.energy, fp.f12, fp.f13.unwrap(), lp.newton_iterations, lp.relative_residual, lp.wall_s
    );
    eprintln!("differences: V {:.1e} E {:.1e} F12 {:.1e} F13 {:.1e}", lp.volume - 0.2, lp.energy - lv.energy, fp.f12 - fv.f12, fp.f13.unwrap() - fv.f13.unwrap());
    assert!(lv.issues.is_empty() && lp.issues.is_empty(), "{:?} {:?}", lv.issues, lp.issues);
    assert!(lp.relative_residual < 1e-10, "{}", lp.relative_residual);
    assert_eq!(lp.pressure, lv.pressure);
    // the volume is an output at fixed P: the fixed-V state's, to the solver's accuracy
    assert!((lp.volume - 0.2).abs() < 1e-8, "V {}", lp.volume);
    assert!((lp.energy - lv.energy).abs() < 1e-8, "E {} vs {}", lp.energy, lv.energy);
    assert!((fp.f12 - fv.f12).abs() < 1e-7 && (fp.f13.unwrap() - fv.f13.unwrap()).abs() < 1e-7, "{fp:?} vs {fv:?}");
    // the fixed-P start is not the fixed-V state: it moved (E - P V fell)
    assert!((rp.start_relaxation.energy_relaxed - rp.start_relaxation.energy_start).abs() > 1e-7, "{:?}", rp.start_relaxation);
    let (own, other) = (rp.stability.verdict.as_ref().expect("probed"), rv.stability.other_ensemble.as_ref().expect("probed"));
    eprintln!("fixed P: {:?}\nfixed V, other ensemble: {:?}", own.eigenvalues, other.eigenvalues);
    assert_eq!((own.stability_ensemble, own.hessian_index), (other.stability_ensemble, other.hessian_index));
    assert!(own.stable && (own.lowest_eigenvalue - other.lowest_eigenvalue).abs() < 1e-3 * other.lowest_eigenvalue.abs(), "{own:?} vs {other:?}");
}

/// Newton along the normals (the trimer's default solver, no CG warm-up)
/// on the anchor's level-0 dump: the first round converges quadratically
/// (measured |r|/|g| 1.1e-2, 7.9e-4, 4.3e-6, ...: each residual below 100
/// times the previous one squared), the level ends below
/// 1e-12, and it lands on the equilibrium the normal-line CG reaches
/// (measured: E -1.983705801 both, F12 3.865438, F13 5.996391).
#[test]
fn newton_along_normals_converges_quadratically_on_the_trimer_dump() {
    use trimer::minimizer::trimer::{minimizer_model, relax_normal, settings};
    use trimer::minimizer::{Method, Settings};
    let (scene, model, start) = anchor();
    let mm = minimizer_model(&scene, &model).unwrap();
    let (nw, _) = relax_normal(&start.mesh, &mm, &settings(), 3e-4, 0).unwrap();
    let h = &nw.residual_history;
    eprintln!("newton: {} steps, history {h:?}", nw.newton_iterations);
    assert!(nw.termination.converged() && nw.relative_residual < 1e-12, "{:?} {}", nw.termination, nw.relative_residual);
    assert!(h[0] > 1e-4, "the dump is not converged along its normals: {}", h[0]);
    // the first round: quadratic, |r_k+1| <= 100 |r_k|^2, down to 1e-12 in
    // at most 6 steps
    let first: Vec<f64> = h.iter().copied().take_while(|&r| r > 1e-12).collect();
    assert!(first.len() >= 3 && first.len() <= 6, "{h:?}");
    for w in first.windows(2) {
        assert!(w[1] <= 100.0 * w[0] * w[0], "not quadratic: {first:?}");
    }
    let cg = Settings { gradient_tol: 1e-9, method: Method::ConjugateGradient, ..Settings::default() };
    let (c, _) = relax_normal(&start.mesh, &mm, &cg, 3e-4, 0).unwrap();
    eprintln!("E newton {:.10} cg {:.10}; P {:.7} {:.7}", nw.energy, c.energy, nw.pressure, c.pressure);
    assert!((nw.energy - c.energy).abs() < 1e-9, "{} vs {}", nw.energy, c.energy);
    assert!((nw.pressure - c.pressure).abs() < 1e-5, "{} vs {}", nw.pressure, c.pressure);
}

/// The Rust stability verdict against evolver's probe on the same anchor
/// level-0 dump (1536 facets of the quarter model), both along the surface
/// normal (evolver's `hessian_normal` without the special field), with
/// `linear_metric`, in both ensembles: the same index (0: stable) and the
/// lowest eigenvalues within 3%. (The evolver trimer's own probe uses the
/// special normal field, whose eigenvalues are lower: 26.46 on the level-1
/// dump of tests/data/three/trimer_tol against 37.20 along the surface
/// normal in Rust; the index is the same, 0.) Runs evolver (a few s).
#[test]
fn trimer_stability_matches_evolver_probe_on_the_same_dump() {
    use trimer::evolver::runner::{Precision, ProcessRunner};
    use trimer::evolver::stability::{probe_dump, Ensemble, NormalField, Probe};
    use trimer::minimizer::stability::{stability, StabilityOptions};
    use trimer::minimizer::trimer::minimizer_model;
    let (scene, model, start) = anchor();
    let mm = minimizer_model(&scene, &model).unwrap();
    let text = recorded("three/three_L0.dmp");
    let runner = ProcessRunner::locate(None, Precision::Double, None).expect("evolver is installed");
    let mut probe = Probe::new(Control::Volume(0.2), NormalField::Surface, true);
    probe.also_pressure = true;
    let ev = probe_dump(&runner, "rust_vs_evolver_trimer", &text, &probe, std::time::Duration::from_secs(300)).unwrap();
    let opts = StabilityOptions::new(true);
    for (st, ens) in ev.iter().zip([Ensemble::Volume, Ensemble::Pressure]) {
        let ours = stability(&start.mesh, &mm, ens, &opts).unwrap();
        eprintln!("{ens}: evolver index {} {:?}\n  rust index {} {:?}", st.index, st.eigenvalues, ours.hessian_index, ours.eigenvalues);
        assert_eq!(st.ensemble, ens);
        assert_eq!((ours.hessian_index, ours.stable), (st.index, st.stable), "{ens}");
        assert!(ours.stable, "{ens}");
        let (a, b) = (ours.eigenvalues[0], st.eigenvalues[0]);
        assert!((a - b).abs() < 0.03 * b.abs(), "{ens}: {:?} vs evolver {:?}", ours.eigenvalues, st.eigenvalues);
    }
}

/// The anchor trimer in Rust with Newton, levels 0-1 from the recorded
/// evolver level-0 dump, against evolver's recorded two-level estimates
/// (3.90217 +- 3.9e-3, 6.02924): the differences lie within the combined
/// error bars; the level relaxations are Newton-converged, and the stability
/// probe (level 0) says stable with index 0. Measured: 6-8 s (level 1 is
/// 6144 facets).
#[test]
#[ignore]
fn anchor_trimer_two_levels_with_newton_agrees_with_evolver() {
    let (scene, model, start) = anchor();
    let r = solve_from_start(&scene, &model, &start, 1, 1e-9, trimer_shape).unwrap();
    for l in &r.levels {
        eprintln!("L{} facets {} E {:.9} P {:.7} F12 {:.6} F13 {:.6} newton {} res {:.2e} {:.1}s hist {:?}", l.level, l.facets, l.energy, l.pressure, l.analysis.vw_pairs.f12, l.analysis.vw_pairs.f13.unwrap(), l.newton_iterations, l.relative_residual, l.wall_s, l.residual_history);
        assert!(l.issues.is_empty() && l.relative_residual < 1e-10, "{:?}", l.issues);
    }
    let e = &r.estimates;
    let (f12, f13) = (e.f12, e.f13.unwrap());
    eprintln!("F12 {} +- {}  F13 {} +- {}  P {:?} E {:?}", f12.value, f12.error, f13.value, f13.error, e.pressure, e.energy);
    let d1 = recorded("three_L1/three_L1.dmp");
    let d0 = recorded("three/three_L0.dmp");
    let (a0, a1) = (analyse_level(&model, scene.theta0(), P_EVOLVER[0], &d0).unwrap(), analyse_level(&model, scene.theta0(), P_EVOLVER[1], &d1).unwrap());
    let ev12 = estimate(&[a0.vw_pairs.f12, a1.vw_pairs.f12], VIRTUAL_WORK);
    let ev13 = estimate(&[a0.vw_pairs.f13.unwrap(), a1.vw_pairs.f13.unwrap()], VIRTUAL_WORK);
    eprintln!("evolver F12 {} +- {}  F13 {} +- {}", ev12.value, ev12.error, ev13.value, ev13.error);
    assert!((f12.value - ev12.value).abs() <= f12.error + ev12.error, "F12");
    assert!((f13.value - ev13.value).abs() <= f13.error + ev13.error, "F13");
    let st = &r.stability;
    eprintln!("{st:?}");
    assert_eq!(st.stability_level, Some(0));
    assert_eq!(st.verdict.as_ref().map(|v| (v.hessian_index, v.stable)), Some((0, true)));
    assert_eq!(st.other_ensemble.as_ref().map(|v| v.hessian_index), Some(0));
}

/// `--engine rust` at the anchor builds its own start (the generated
/// datafile read back, the continuation in Rust: minimizer::start) and runs
/// with no evolver on PATH; levels 0-1 agree with evolver's recorded
/// two-level estimates (F12 3.90217 +- 3.9e-3, F13 6.02924 +- 3.5e-3) within
/// the combined error bars, and the details say where the start came from.
/// Measured: about 20 s (13 s of continuation, level 1 5 s).
#[test]
#[ignore]
fn rust_start_runs_without_evolver_and_agrees_with_evolver_at_the_anchor() {
    let empty = std::env::temp_dir().join(format!("trimer-no-evolver-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trimer"))
        .args(["solve", "--engine", "rust", "--gaps", "0.1,0,0", "--volume", "0.2", "--max-refinements", "1", "--json"])
        .env("PATH", &empty)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}\n{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    eprintln!("F12 {} F13 {} P {} E {} errors {} start {} wall {}", j["F12"], j["F13"], j["pressure"], j["energy"], j["errors"], j["start"], j["wall_s"]);
    assert!(j["start"].as_str().unwrap().contains("no evolver"), "{}", j["start"]);
    assert!(j["evolver_version"].is_null());
    let (f12, f13) = (j["F12"].as_f64().unwrap(), j["F13"].as_f64().unwrap());
    let (e12, e13) = (j["F12_error"].as_f64().unwrap(), j["F13_error"].as_f64().unwrap());
    assert!((f12 - 3.902_166_5).abs() <= e12 + 3.92e-3, "F12 {f12} +- {e12}");
    assert!((f13 - 6.029_243).abs() <= e13 + 3.53e-3, "F13 {f13} +- {e13}");
    assert_eq!(j["hessian_index"], 0);
}

/// The Rust start at V = 0.15 (anchor gaps, volume steps from 0.2 in Rust,
/// no evolver), levels 0-1, against evolver's run of the same scene
/// (`solve --cross-check`, evolver levels 0-1 measured this session: F12
/// 3.572899 +- 2.68e-3, F13 6.106117 +- 2.48e-3, P -6.909270 +- 1.27e-2,
/// E -1.679177 +- 8.3e-3): within the combined bars on all four. Measured:
/// Rust F12 3.569623, F13 6.102916, P -6.908148, E -1.679162; 65 s on
/// the loaded machine.
#[test]
#[ignore]
fn rust_start_at_a_smaller_volume_agrees_with_evolver() {
    use trimer::engine::{self, Options, Request, RunnerSource};
    use trimer::solution::EngineKind;
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.15), Morphology::Trimer).unwrap();
    assert!(!engine::runs_evolver(EngineKind::Rust, &scene, false, false));
    let rust = engine::for_kind(EngineKind::Rust, RunnerSource::Locate { binary: Some("/nonexistent/evolver".into()), precision: Default::default(), keep: None }).unwrap();
    let sol = engine::solve(rust.as_ref(), &Request { scene, options: Options { max_refinements: Some(1), ..Options::default() } }).unwrap();
    eprintln!("F12 {} F13 {:?} P {} E {} errors {:?}", sol.f12, sol.f13, sol.pressure, sol.energy, sol.errors);
    let within = |name: &str, v: f64, e: f64, ev: f64, eev: f64| assert!((v - ev).abs() <= e + eev, "{name}: {v} +- {e} vs evolver {ev} +- {eev}");
    let d = sol.details.rust_three().unwrap();
    assert!(d.start.contains("no evolver"), "{}", d.start);
    within("F12", sol.f12, d.f12_error, 3.572_899, 2.68e-3);
    within("F13", sol.f13.unwrap(), d.f13_error, 6.106_117, 2.48e-3);
    within("P", sol.pressure, d.pressure_error, -6.909_270, 1.27e-2);
    within("E", sol.energy, d.energy_error, -1.679_177, 8.3e-3);
}

/// Hard cases of the Rust start end with a typed termination, never a
/// silent number: theta0 = 0 (the continuation's last Newton along the
/// normals stalls, measured |r|/|g| 0.57 after its step cap, 17 s) and
/// V = 3e-3 (1e-3 per bridge: the volume steps from 0.2 fail at V = 0.0986,
/// next to the trimer's burst near V = 0.09 at s12 = 0.1, where the
/// lamella in the throat thins; 71 s), and V = 0.1 itself (the thin
/// lamella near the burst at V = 0.0936, throat h ~ 0.03: the volume steps
/// reach V = 0.1 and its Newton along the normals ends `MaxIterations` at
/// |r|/|g| = 0.155; measured through `solve --engine rust --volume 0.1`,
/// exit 4, about 90 s at load 9; the three cases 78 s in this test at
/// load 9). All are `NotConverged`, exit class solver failure, and no
/// solution comes out. (Regrooming the stalled step twice and retrying
/// did not help at V = 0.1: the retry's volume projection failed.)
#[test]
#[ignore]
fn rust_start_hard_cases_end_typed() {
    use trimer::engine::{self, Options, Request, RunnerSource};
    use trimer::error::FailureClass;
    use trimer::solution::EngineKind;
    for (theta, v) in [(0.0, 0.2), (5.0, 3e-3), (5.0, 0.1)] {
        let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, theta, Control::Volume(v), Morphology::Trimer).unwrap();
        let rust = engine::for_kind(EngineKind::Rust, RunnerSource::Locate { binary: Some("/nonexistent/evolver".into()), precision: Default::default(), keep: None }).unwrap();
        let e = engine::solve(rust.as_ref(), &Request { scene, options: Options { max_refinements: Some(1), ..Options::default() } }).unwrap_err();
        eprintln!("theta0 {theta}, V {v}: {e}");
        assert!(matches!(e, trimer::TrimerError::NotConverged { .. }), "theta0 {theta}, V {v}: {e:?}");
        assert_eq!(e.class(), FailureClass::SolverFailed);
    }
}

/// Evolver at the anchor (s12 = 0.1, bead 3 touching, theta0 5) at fixed P
/// = -5.812582258065512, the pressure its fixed-V run reports at V = 0.2
/// (`solve --engine evolver --pressure ... --max-refinements 1`, measured
/// this session, 298 s wall on the loaded machine): per level (0, 1) V
/// 0.19922247, 0.20007247 and E -1.98146479, -1.99667052; the two-level
/// estimates F12 3.905980 +- 3.97e-3, F13 6.028147 +- 2.63e-3.
const EV_P_LEVELS_V: [f64; 2] = [0.199_222_469_554_701_96, 0.200_072_469_210_607_26];
const EV_P_LEVELS_E: [f64; 2] = [-1.981_464_793_756_397_4, -1.996_670_524_138_377];
const EV_P_F12: (f64, f64) = (3.905_979_854_524_112, 3.97e-3);
const EV_P_F13: (f64, f64) = (6.028_146_558_348_613, 2.63e-3);

/// The rust trimer at fixed pressure (E - P V, no volume constraint) from
/// its own start (no evolver on the path: the anchor's fixed-V start, then
/// the switch to fixed P) at the anchor and the pressure of evolver's
/// fixed-V run, levels 0-2 (1496, 5984, 23936 facets), against evolver's
/// fixed-P run of the same scene: F12, F13, V and E agree within the
/// combined error bars (V and E for both engines by the same rule over
/// their levels, [`estimate`] second order). Every level is at the imposed
/// P, no error bar is claimed for it, and the Rust probe (fixed-P ensemble,
/// level 0) says stable. Measured (230 s on the loaded machine, level 2
/// 134 s): F12 3.906541 +- 3.36e-3, F13 6.027574 +- 2.00e-3, E -2.003848
/// +- 3.6e-3, V 0.200762 +- 2.2e-4 (evolver 0.200072 +- 8.5e-4, E
/// -1.996671 +- 1.5e-2); the observed level ratios are about 2 (F12 2.4,
/// F13 2.0, V 2.1, E 3.0), so the two-level rust claim (F13 6.024796 +-
/// 6.6e-4) fell short of evolver's by 6e-5 beyond the combined bars, and
/// the third level is needed to measure the ratio.
#[test]
#[ignore]
fn rust_trimer_at_fixed_pressure_agrees_with_evolver_at_the_anchor() {
    use trimer::engine::{self, Options, Request, RunnerSource};
    use trimer::refine::Convergence;
    use trimer::solution::EngineKind;
    let p = -5.812_582_258_065_512;
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Pressure(p), Morphology::Trimer).unwrap();
    assert!(!engine::runs_evolver(EngineKind::Rust, &scene, false, false));
    let rust = engine::for_kind(EngineKind::Rust, RunnerSource::Locate { binary: Some("/nonexistent/evolver".into()), precision: Default::default(), keep: None }).unwrap();
    let sol = engine::solve(rust.as_ref(), &Request { scene, options: Options { max_refinements: Some(2), tol: 1e-4, ..Options::default() } }).unwrap();
    let d = sol.details.rust_three().unwrap();
    for l in &d.levels {
        eprintln!("L{} {} facets V {:.9} E {:.9} F12 {:.6} F13 {:.6} res {:.1e} {:.1} s", l.level, l.facets, l.volume, l.energy, l.f12, l.f13.unwrap(), l.relative_residual, l.wall_s);
        assert!(l.converged && l.pressure == p, "{:?}", l.issues);
    }
    assert_eq!(d.levels.len(), 3);
    assert!(d.start.contains("no evolver"), "{}", d.start);
    assert_eq!((sol.pressure, d.pressure_error, sol.errors.pressure), (p, 0.0, None));
    let series = |x: &[f64]| estimate(x, Convergence::SECOND_ORDER);
    let v = series(&d.levels.iter().map(|l| l.volume).collect::<Vec<_>>());
    assert!((sol.volume - v.value).abs() < 1e-12, "reported V {} is not the estimate {v:?}", sol.volume);
    let (ev_v, ev_e) = (series(&EV_P_LEVELS_V), series(&EV_P_LEVELS_E));
    eprintln!("F12 {} +- {}  F13 {:?} +- {}  V {} +- {}  E {} +- {}", sol.f12, d.f12_error, sol.f13, d.f13_error, v.value, v.error, sol.energy, d.energy_error);
    let within = |name: &str, x: f64, e: f64, ev: f64, eev: f64| {
        eprintln!("{name}: rust {x} +- {e:.2e}, evolver {ev} +- {eev:.2e}, difference {:.2e}, combined {:.2e}", x - ev, e + eev);
        assert!((x - ev).abs() <= e + eev, "{name}: {x} +- {e} vs evolver {ev} +- {eev}");
    };
    within("F12", sol.f12, d.f12_error, EV_P_F12.0, EV_P_F12.1);
    within("F13", sol.f13.unwrap(), d.f13_error, EV_P_F13.0, EV_P_F13.1);
    within("V", v.value, v.error, ev_v.value, ev_v.error);
    within("E", sol.energy, d.energy_error, ev_e.value, ev_e.error);
    let st = d.stability.verdict.as_ref().expect("probed");
    assert_eq!((st.stability_ensemble, st.hessian_index, st.stable), (trimer::evolver::stability::Ensemble::Pressure, 0, true));
}

/// Away from the anchor's volume: the rust trimer at fixed P = -6.909270,
/// the pressure of evolver's fixed-V run at V = 0.15 (the measured numbers
/// of `rust_start_at_a_smaller_volume_agrees_with_evolver`: F12 3.572899 +-
/// 2.68e-3, F13 6.106117 +- 2.48e-3, P +- 1.27e-2, E -1.679177 +- 8.3e-3).
/// The start's secant volume steps from V = 0.2 find the pressure (no
/// evolver), levels 0-2 relax at it, and F12, F13, E agree with evolver's
/// fixed-V values within the combined bars; V comes out 0.15 within the
/// rust bar plus evolver's P bar times dV/dP (0.046, measured between this
/// scene and the anchor's fixed-P run: dV 0.0503 over dP 1.097). Measured
/// (461 s on the loaded machine, the start's volume steps 356 s): F12
/// 3.576150 +- 3.9e-3, F13 6.106079 +- 2.8e-3, E -1.684534 +- 3.1e-3, V
/// 0.150425 +- 1.8e-4 (combined 7.7e-4 against a difference of 4.3e-4);
/// level ratios F12 2.3, F13 1.8, V 2.0, E 3.0.
#[test]
#[ignore]
fn rust_trimer_at_fixed_pressure_finds_the_volume_of_evolvers_fixed_volume_run() {
    use trimer::engine::{self, Options, Request, RunnerSource};
    use trimer::refine::Convergence;
    use trimer::solution::EngineKind;
    let p = -6.909_270;
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Pressure(p), Morphology::Trimer).unwrap();
    let rust = engine::for_kind(EngineKind::Rust, RunnerSource::Locate { binary: Some("/nonexistent/evolver".into()), precision: Default::default(), keep: None }).unwrap();
    let sol = engine::solve(rust.as_ref(), &Request { scene, options: Options { max_refinements: Some(2), tol: 1e-4, ..Options::default() } }).unwrap();
    let d = sol.details.rust_three().unwrap();
    assert!(d.levels.len() == 3 && d.levels.iter().all(|l| l.converged && l.pressure == p), "{:?}", d.levels);
    let v = estimate(&d.levels.iter().map(|l| l.volume).collect::<Vec<_>>(), Convergence::SECOND_ORDER);
    let within = |name: &str, x: f64, e: f64, ev: f64, eev: f64| {
        eprintln!("{name}: rust {x} +- {e:.2e}, evolver {ev} +- {eev:.2e}, difference {:.2e}, combined {:.2e}", x - ev, e + eev);
        assert!((x - ev).abs() <= e + eev, "{name}: {x} +- {e} vs evolver {ev} +- {eev}");
    };
    within("F12", sol.f12, d.f12_error, 3.572_899, 2.68e-3);
    within("F13", sol.f13.unwrap(), d.f13_error, 6.106_117, 2.48e-3);
    within("E", sol.energy, d.energy_error, -1.679_177, 8.3e-3);
    within("V", v.value, v.error, 0.15, 1.27e-2 * 0.046);
}

/// The Rust start at other trimer gaps (bead steps from the anchor in
/// Rust, minimizer::start; no evolver: the engine is given a nonexistent
/// evolver binary) at V = 0.2, against evolver's levels 0-1 of
/// the same scenes (s12 = 0.15 levels 0-2, s12 = 0 levels 0-1; tests/cross_check.rs, live cross-checks of session 6:
/// s12 = 0.15: F12 2.76400 +- 1.9e-3, F13 6.00761, P -5.47004, E
/// -1.829741; s12 = 0: F12 5.96138 +- 3.6e-3, F13 5.96167, P -5.88844, E
/// -2.491877). Evolver's F13, P and E bars were not recorded: F13 is held
/// to rust's bar plus evolver's F12 bar (its pair bars are alike: 3.9e-3
/// and 3.5e-3 at the anchor), P and E to rust's bars plus 1e-3 relative.
/// Measured at s12 = 0 (levels 0-1): F12 5.960627 +- 3.3e-3, F13 5.959874
/// +- 1.0e-3, P -5.889582 +- 1.5e-2, E -2.491705 +- 1.1e-2 (levels 0, 1:
/// F12 5.930850, 5.952907); start 991 s, whole 1009 s wall on the loaded
/// machine (40 bead steps). At s12 = 0.15, levels 0-2, not 0-1: the rust start's F12 goes
/// 2.756451, 2.759681, 2.761553 (ratio 1.73, not the bracket's ~4), so the
/// two-level claim (2.760812 +- 4.8e-4) misses both the third level and
/// evolver (3.2e-3 off); three levels measure the ratio: F12 2.761553 +-
/// 3.2e-3, F13 6.008189 +- 2.4e-3, P -5.474440 +- 4.4e-3, E -1.831871 +-
/// 3.7e-4; start 355 s, whole 600 s wall on the loaded machine.
#[test]
#[ignore]
fn rust_start_at_other_gaps_runs_without_evolver_and_agrees_with_evolver() {
    use trimer::engine::{self, Options, Request, RunnerSource};
    use trimer::solution::EngineKind;
    for (s12, levels, f12, e12, f13, p, e) in [(0.15f64, 2, 2.764_00f64, 1.9e-3f64, 6.007_61f64, -5.470_04f64, -1.829_741f64), (0.0, 1, 5.961_38, 3.6e-3, 5.961_67, -5.888_44, -2.491_877)] {
        let scene = Scene::three_beads(Gaps3 { s12, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap();
        assert!(!engine::runs_evolver(EngineKind::Rust, &scene, false, false));
        let rust = engine::for_kind(EngineKind::Rust, RunnerSource::Locate { binary: Some("/nonexistent/evolver".into()), precision: Default::default(), keep: None }).unwrap();
        let t = std::time::Instant::now();
        let sol = engine::solve(rust.as_ref(), &Request { scene, options: Options { max_refinements: Some(levels), tol: 1e-9, ..Options::default() } }).unwrap();
        let d = sol.details.rust_three().unwrap();
        eprintln!(
            "s12 {s12}: F12 {:.6} +- {:.1e} F13 {:.6} +- {:.1e} P {:.6} +- {:.1e} E {:.7} +- {:.1e} start {:.0} s total {:.0} s",
            sol.f12, d.f12_error, sol.f13.unwrap(), d.f13_error, sol.pressure, d.pressure_error, sol.energy, d.energy_error, d.start_wall_s, t.elapsed().as_secs_f64()
        );
        assert!(d.start.contains("no evolver"), "{}", d.start);
        assert!(sol.converged, "{:?}", sol.termination);
        let within = |name: &str, v: f64, bar: f64, ev: f64| assert!((v - ev).abs() <= bar, "s12 {s12} {name}: {v} vs evolver {ev}, bar {bar}");
        within("F12", sol.f12, d.f12_error + e12, f12);
        within("F13", sol.f13.unwrap(), d.f13_error + e12, f13);
        within("P", sol.pressure, d.pressure_error + 1e-3 * p.abs(), p);
        within("E", sol.energy, d.energy_error + 1e-3 * e.abs(), e);
    }
}

/// Why the dimer's levels keep the CG (minimizer::dimer::settings): Newton
/// along the normals on the dimer's level 1 (V = 0.13, s = 0; the recorded
/// evolver Newton level 0 relaxed in Rust by the dimer's CG, then refined:
/// 6120 facets, closest free vertex 1.9e-4 from a bead, so refinement puts
/// nothing inside a bead). Measured: the first round converges
/// quadratically (|r|/|g| 2.5e-3 ... 3e-9, 2e-13); the squeeze then merges
/// free vertices into the receding contact line on bead 3, and after the
/// merges the next round converges only linearly (1.8e-3 falling ~15% per
/// step for 12 steps) before turning quadratic again, and after the next
/// merges the last round stalls at once (`EnergyStalled` at |r|/|g| =
/// 2.1e-3, 6 merges in all, 23 Newton steps, 25 min wall at load 15):
/// the merged vertex's distorted neighbourhood has a tangential defect
/// the normal-only step cannot remove. The CG along the normals gets
/// through (2 merges, session 5). The test holds that finding: when it
/// fails, Newton has learnt to pass the merges and the dimer can move to it.
#[test]
#[ignore]
fn dimer_level1_newton_stalls_after_squeeze_merges() {
    use trimer::minimizer::dimer::settings as dimer_settings;
    use trimer::minimizer::trimer::{min_clearance, minimizer_model, relax_normal, settings, SQUEEZE_TOL_L0};
    let scene = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.13), Morphology::Dimer).unwrap();
    let model = ThreeModel::for_scene(&scene, false).unwrap();
    let mm = minimizer_model(&scene, &model).unwrap();
    let d0 = read_recorded(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/dimer_solve_V0.13/dimer_solve/dimer_N0.dmp")).unwrap();
    let m0 = without_guards(&parse_dump(&d0).unwrap());
    let (l0, _) = relax_normal(&m0, &mm, &dimer_settings(), SQUEEZE_TOL_L0, 0).unwrap();
    eprintln!("L0: clearance {:.3e} res {:.2e} {:?}", min_clearance(&l0.mesh, &model), l0.relative_residual, l0.termination);
    let m1 = trimer::minimizer::bridge::refine(&l0.mesh);
    eprintln!("refined: clearance {:.3e}, facets {}", min_clearance(&m1, &model), m1.facets.len());
    let (l1, merges) = relax_normal(&m1, &mm, &settings(), SQUEEZE_TOL_L0 / 4.0, 0).unwrap();
    eprintln!(
        "newton: clearance {:.3e} res {:.2e} {:?} merges {merges} newton {} hist {:?}",
        min_clearance(&l1.mesh, &model),
        l1.relative_residual,
        l1.termination,
        l1.newton_iterations,
        l1.residual_history
    );
    assert!(l1.residual_history.iter().any(|r| *r < 1e-12), "a round converged quadratically");
    assert!(merges > 0 && !l1.termination.converged() && l1.relative_residual > 1e-6, "Newton passed the merges: move the dimer to it");
}

/// The half model against the quarter model at s13 = s23: the recorded
/// anchor level-0 dump (quarter) unfolded across x = 0
/// (minimizer::half::unfold_across_x) is a closed half-model mesh with the
/// quarter's energy, wetted area and volume twice over before any move,
/// and relaxed (Newton along the normals, as every rust trimer level) in
/// the half model (mirror z = 0 only, caps on all three beads, F13 and F23
/// each by its own virtual work and contact lines) it gives the quarter's
/// E, P, F12 and F13 = F23 by both routes. Measured: agreement to 1e-14 in
/// E and P, 1e-14 in the forces; relaxation 1.3 s quarter, 1.6 s half.
#[test]
fn half_model_at_symmetric_gaps_gives_the_quarter_models_numbers() {
    use trimer::evolver::trimer::analyse_mesh;
    use trimer::evolver::trimer::datafile::ModelKind;
    use trimer::minimizer::half::unfold_across_x;
    use trimer::minimizer::trimer::{minimizer_model, relax_normal, settings, SQUEEZE_TOL_L0};
    let (scene, quarter, start) = anchor();
    assert_eq!(quarter.kind, ModelKind::Quarter);
    let half = ThreeModel::new(&scene, ModelKind::Half).unwrap();
    let mesh = unfold_across_x(&start.mesh).unwrap();
    let q = &start.mesh;
    let seam = q.vertices.iter().filter(|v| v.constraints.contains(&2)).count();
    assert!(seam > 10, "{seam} seam vertices");
    assert_eq!(mesh.vertices.len(), 2 * q.vertices.len() - seam);
    assert_eq!(mesh.facets.len(), 2 * q.facets.len());
    assert!(mesh.vertices.iter().all(|v| !v.constraints.contains(&2)), "x = 0 constraint left");
    assert!(mesh.vertices.iter().any(|v| v.constraints.contains(&3)), "no contact line on bead 1");
    // closed across the seam: every edge off the spheres and the z = 0 plane has two facets
    for (e, u) in mesh.edges.iter().zip(&mesh.edge_facets()) {
        let boundary = e.constraints.iter().any(|c| [1, 3, 4, 5].contains(c));
        assert_eq!(u.len(), if boundary { 1 } else { 2 }, "edge {} {:?} used by {:?}", e.id, e.constraints, u);
    }
    let (mq, mh) = (minimizer_model(&scene, &quarter).unwrap(), minimizer_model(&scene, &half).unwrap());
    // before any move: the same surface, twice the modelled part
    let (eq, eh) = (trimer::minimizer::evaluate(q, &mq).unwrap(), trimer::minimizer::evaluate(&mesh, &mh).unwrap());
    for (name, a, b) in [("E", eq.energy, eh.energy), ("wetted area", eq.wetted_area, eh.wetted_area), ("V", eq.volume, eh.volume)] {
        assert!((2.0 * a - b).abs() < 1e-12, "{name}: half {b} against twice the quarter's {a}");
    }
    let relaxed = |m: &trimer::mesh::Mesh, mm: &trimer::minimizer::Model, model: &ThreeModel| {
        let t = std::time::Instant::now();
        let (out, merges) = relax_normal(m, mm, &settings(), SQUEEZE_TOL_L0, 0).unwrap();
        assert!(out.termination.converged() && out.relative_residual < 1e-9 && merges == 0, "{:?} {} {merges}", out.termination, out.relative_residual);
        let k = model.kind.copies();
        eprintln!("{:?}: {:.2} s", model.kind, t.elapsed().as_secs_f64());
        (k * out.energy, k * out.volume, out.pressure, analyse_mesh(model, scene.theta0(), out.pressure, out.mesh).unwrap())
    };
    let (e_q, v_q, p_q, aq) = relaxed(q, &mq, &quarter);
    let (e_h, v_h, p_h, ah) = relaxed(&mesh, &mh, &half);
    eprintln!("quarter E {e_q} P {p_q} {:?}\nhalf    E {e_h} P {p_h} {:?}", aq.vw_pairs, ah.vw_pairs);
    assert!(e_q <= 4.0 * eq.energy + 1e-12 && e_h <= 2.0 * eh.energy + 1e-12, "the relaxation raised E");
    assert!((v_h - 0.2).abs() < 1e-12 && (v_q - 0.2).abs() < 1e-12, "V {v_h} {v_q}");
    assert!((e_h - e_q).abs() < 1e-9, "E {e_h} vs {e_q}");
    assert!((p_h - p_q).abs() < 1e-7, "P {p_h} vs {p_q}");
    assert_eq!(ah.morphology, Morphology::Trimer);
    for (route, a, b) in [("virtual work", &ah.vw_pairs, &aq.vw_pairs), ("contact lines", &ah.pairs, &aq.pairs)] {
        let (f13, f23) = (a.f13.unwrap(), a.f23.unwrap());
        assert!((a.f12 - b.f12).abs() < 1e-7, "{route} F12 {} vs {}", a.f12, b.f12);
        assert!((f13 - b.f13.unwrap()).abs() < 1e-7, "{route} F13 {f13} vs {:?}", b.f13);
        assert!((f13 - f23).abs() < 1e-7, "{route}: F13 {f13} != F23 {f23} at s13 = s23");
        assert!(f13 > 5.7 && f13 < 6.1, "{route} F13 {f13}");
    }
}

/// The rust half model (s13 != s23) from its own start at an asymmetric
/// scene, against evolver's half model on the same scene: s12 = 0.1, s13 = 0
/// (bead 3 touching bead 1), s23 = 0.02, V = 0.2, theta0 = 5; rust levels
/// 0-2 (`--max-refinements 2`, no evolver process), evolver's recorded
/// `solve --json` of the scene (tests/data/three/trimer_half_s23_0.02:
/// default --tol 1e-3, stopped at level 1, 12 208 facets, 752 s wall and
/// 201 s CPU at load 12). Compared as `solve --cross-check` does
/// (trimer::check::compare): F12, F13, F23, P and E agree within the
/// combined bars; F13 and F23 are far apart (the asymmetry is resolved,
/// not averaged); the contact-line route agrees with the virtual work
/// within its own bar, pair by pair; the rust probe says stable at fixed V
/// as evolver's does.
///
/// Measured (46 s at load 6, start 19 s; 278 s at load 12), evolver against rust:
/// F12 3.905134 +- 2.7e-3 / 3.904497 +- 4.9e-3, F13 6.044225 +- 2.4e-3 /
/// 6.044476 +- 2.4e-3, F23 5.638536 +- 2.2e-3 / 5.638456 +- 2.6e-3, P
/// -5.84708 +- 1.3e-2 / -5.85804 +- 3.6e-3, E -1.88001 +- 9.0e-3 /
/// -1.883215 +- 3.9e-4 (differences 6.4e-4, 2.5e-4, 8.0e-5, 1.1e-2,
/// 3.2e-3, each within the combined bar); rust contact lines F12 3.90977
/// +- 1.0e-2, F13 6.05058 +- 3.0e-2, F23 5.64587 +- 2.8e-2 (evolver's
/// 3.89054, 6.01914, 5.61719, +- 1.5e-2 to 2.9e-2).
#[test]
#[ignore]
fn rust_half_model_agrees_with_evolvers_half_model_at_asymmetric_gaps() {
    use trimer::engine::{self, Options, Request, RunnerSource};
    use trimer::solution::EngineKind;
    let recorded = read_recorded(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_half_s23_0.02/evolver.json")).unwrap();
    let evolver: trimer::Solution = serde_json::from_str(&recorded).unwrap();
    assert!(evolver.gaps.iter().zip([0.1, 0.0, 0.02]).all(|(a, b)| (a - b).abs() < 1e-12) && serde_json::to_value(&evolver).unwrap()["model"] == "half", "{:?}", evolver.gaps);
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.02 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap();
    assert!(!engine::runs_evolver(EngineKind::Rust, &scene, false, false));
    let rust = engine::for_kind(EngineKind::Rust, RunnerSource::Locate { binary: Some("/nonexistent/evolver".into()), precision: Default::default(), keep: None }).unwrap();
    let t = std::time::Instant::now();
    let sol = engine::solve(rust.as_ref(), &Request { scene, options: Options { max_refinements: Some(2), ..Options::default() } }).unwrap();
    let d = sol.details.rust_three().unwrap().clone();
    let (f13, f23) = (sol.f13.unwrap(), sol.f23.unwrap());
    eprintln!(
        "F12 {:.6} +- {:.1e} F13 {f13:.6} +- {:.1e} F23 {f23:.6} +- {:.1e} P {:.6} +- {:.1e} E {:.7} +- {:.1e}; contact {:.5} +- {:.1e} {:.5} +- {:.1e} {:.5} +- {:.1e}; start {:.0} s, total {:.0} s",
        sol.f12, d.f12_error, d.f13_error, d.f23_error, sol.pressure, d.pressure_error, sol.energy, d.energy_error, d.f12_contact, d.f12_contact_error, d.f13_contact, d.f13_contact_error, d.f23_contact, d.f23_contact_error, d.start_wall_s, t.elapsed().as_secs_f64()
    );
    assert!(d.start.contains("no evolver") && d.start.contains("half model"), "{}", d.start);
    assert_eq!(serde_json::to_value(d.model).unwrap(), "half");
    assert!(sol.converged && sol.refinements == Some(2), "{:?}", sol.termination);
    assert!(f13 - f23 > 0.3, "F13 {f13} F23 {f23}: s23 = 0.02 must pull less than the touching pair");
    // the two force routes of the rust run, each pair
    for (name, vw, e, cl, ce) in [("F12", sol.f12, d.f12_error, d.f12_contact, d.f12_contact_error), ("F13", f13, d.f13_error, d.f13_contact, d.f13_contact_error), ("F23", f23, d.f23_error, d.f23_contact, d.f23_contact_error)] {
        assert!((vw - cl).abs() <= e + ce && ce < 0.01 * vw.abs(), "{name}: virtual work {vw} +- {e}, contact lines {cl} +- {ce}");
    }
    // stable at fixed V, as evolver's probe of its half model says (symmetric modes: mirror z = 0 only)
    assert_eq!(d.stability.verdict.as_ref().map(|v| v.hessian_index), Some(0), "{:?}", d.stability);
    let check = trimer::check::compare(evolver, sol);
    eprintln!("{}", check.text());
    let names: Vec<&str> = check.quantities.iter().map(|q| q.quantity.as_str()).collect();
    assert_eq!(names, ["F12", "F13", "F23", "pressure", "energy"]);
    for q in &check.quantities {
        let c = q.combined_error.unwrap_or_else(|| panic!("{} has no error bar", q.quantity));
        assert!(q.within == Some(true) && q.difference.abs() <= c, "{q:?}");
        assert!(c > 0.0 && c < 0.01 * q.evolver.value.abs(), "{q:?}: bars too wide to mean anything");
    }
    assert!(check.consistent, "{:?}", check.reasons);
}

/// Fig. 9's matched trimers: the rust trimer at fixed pressure away from
/// the anchor (its own start: 40 bead steps to s12 = 0 at V = 0.2, the
/// secant volume steps to P there, then Newton on E - P V; no evolver) at
/// s12 = s13 = s23 = 0, theta0 = 5 deg, P = -6 and -4.5, levels 0-2,
/// against evolver's recorded fixed-P runs of the same scenes
/// (tests/data/three/trimer_s12_0_P*/evolver.json: `solve --json`, default
/// --tol 1e-3, both stopped at level 1). Compared as `--cross-check` does
/// (trimer::check::compare): F12, F13, F23, E and V (`errors.volume` of
/// both) agree within the combined bars, P is the imposed value. Both
/// engines put V about 3 % above the paper's (0.190, 0.264): see the
/// reproduce report's Fig. 9 rows (at theta0 = 10 deg rust gives V =
/// 0.2644 at P = -4.5).
///
/// Measured (rust; load 11-14): P = -6: V 0.195793, F12 5.976960 +- 7.6e-3,
/// F13 5.977285 +- 2.5e-3, E -2.470261 +- 2.0e-3, 160 s wall (start 141
/// s); P = -4.5: V 0.271956, F12 5.691644 +- 6.4e-3, F13 5.690418 +-
/// 2.4e-3, E -2.865725 +- 2.2e-3, 207 s (start 178 s). Against evolver
/// (this test at load 15, 272 s in all), differences and combined bars:
/// P = -6: F12 -2.3e-3 / 1.1e-2, F13 3.7e-4 / 4.2e-3, E 5.0e-3 / 1.6e-2, V
/// -2.6e-4 / 7.6e-4 (evolver V 0.195530 +- 6.2e-4, its level 1 redone
/// Newton first: grooming first left a vertex inside a bead); P = -4.5:
/// F12 4.0e-4 / 9.2e-3, F13 1.7e-3 / 3.8e-3, E 6.0e-3 / 1.6e-2, V -5.6e-4
/// / 8.4e-4 (evolver 0.271398 +- 6.0e-4). Evolver's wall: 994 s and 1473 s.
#[test]
#[ignore]
fn rust_trimer_at_fixed_pressure_at_touching_beads_agrees_with_evolver() {
    use trimer::engine::{self, Options, Request, RunnerSource};
    use trimer::solution::EngineKind;
    for (p, paper_v, dir) in [(-6.0, 0.190, "trimer_s12_0_P-6"), (-4.5, 0.264, "trimer_s12_0_P-4.5")] {
        let recorded = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three").join(dir).join("evolver.json")).unwrap();
        let evolver: trimer::Solution = serde_json::from_str(&recorded).unwrap();
        assert!(evolver.converged && evolver.gaps == [0.0; 3] && evolver.control == Control::Pressure(p) && evolver.errors.volume.is_some(), "{dir}");
        if p == -6.0 {
            let l1 = &evolver.details.trimer().expect("evolver trimer details").levels[1];
            assert!(l1.issues.is_empty() && !l1.groomed_first && l1.groomed_first_issue.as_deref().is_some_and(|w| w.contains("inside a bead")), "{l1:?}");
        }
        let scene = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Pressure(p), Morphology::Trimer).unwrap();
        assert!(!engine::runs_evolver(EngineKind::Rust, &scene, false, false));
        let rust = engine::for_kind(EngineKind::Rust, RunnerSource::Locate { binary: Some("/nonexistent/evolver".into()), precision: Default::default(), keep: None }).unwrap();
        let t = std::time::Instant::now();
        let sol = engine::solve(rust.as_ref(), &Request { scene, options: Options { max_refinements: Some(2), ..Options::default() } }).unwrap();
        let d = sol.details.rust_three().unwrap().clone();
        eprintln!("P = {p}: rust V {:.6} F12 {:.6} F13 {:.6} E {:.6}, start {:.0} s, total {:.0} s", sol.volume, sol.f12, sol.f13.unwrap(), sol.energy, d.start_wall_s, t.elapsed().as_secs_f64());
        assert!(sol.converged && sol.refinements == Some(2) && d.levels.iter().all(|l| l.pressure == p), "{:?}", sol.termination);
        assert!(d.start.contains("no evolver"), "{}", d.start);
        // the matched volume: above the paper's at 5 deg, by the same few per cent for both engines
        for v in [sol.volume, evolver.volume] {
            assert!(v / paper_v > 1.02 && v / paper_v < 1.05, "P = {p}: V {v} against the paper's {paper_v}");
        }
        assert_fixed_pressure_agreement(evolver, sol, &format!("P = {p}"));
    }
}

/// The half model at fixed pressure (s13 != s23: s12 = 0.1, s13 = 0, s23 =
/// 0.02, theta0 = 5 deg, P = -5.85, between the two engines' fixed-V
/// pressures at V = 0.2 there: evolver -5.84708, rust -5.85804), rust from
/// its own start (the quarter start unfolded across x = 0, the bead steps,
/// the secant volume steps to P, then Newton on E - P V; no evolver),
/// levels 0-2, against evolver's recorded fixed-P run of the same scene
/// (tests/data/three/trimer_half_s23_0.02_P-5.85/evolver.json: `solve
/// --json`, default --tol 1e-3, stopped at level 1, 12 128 facets; 631 s
/// wall, 198 s CPU at load 2-4). Compared as `--cross-check` does
/// (trimer::check::compare): F12, F13, F23, E and V agree within the
/// combined bars, P is the imposed value at every rust level; F13 and F23
/// stay apart (the asymmetry is resolved); the contact-line route agrees
/// with the virtual work pair by pair; both probes say stable at fixed P
/// (index 0).
///
/// Measured (rust 36-59 s wall at load 2-3, start 13-25 s; levels 2970, 11 880,
/// 47 520 facets), rust against evolver: F12 3.906365 +- 6.5e-3 /
/// 3.905575 +- 3.2e-3, F13 6.041672 +- 3.0e-3 / 6.043977 +- 2.1e-3, F23
/// 5.638420 +- 3.0e-3 / 5.638498 +- 2.1e-3, V 0.200398 +- 2.3e-4 /
/// 0.199837 +- 6.6e-4, E -1.885043 +- 3.5e-3 / -1.879107 +- 1.3e-2 (differences
/// 7.9e-4, -2.3e-3, -7.8e-5, 5.6e-4, -5.9e-3); rust's lowest fixed-P
/// eigenvalue 22.86 against evolver's 16.60 (its special normal field,
/// lower as at the anchor: `trimer_stability_matches_evolver_probe_on_the_same_dump`).
#[test]
#[ignore]
fn rust_half_model_at_fixed_pressure_agrees_with_evolver() {
    use trimer::engine::{self, Options, Request, RunnerSource};
    use trimer::solution::EngineKind;
    let p = -5.85;
    let recorded = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_half_s23_0.02_P-5.85/evolver.json")).unwrap();
    let evolver: trimer::Solution = serde_json::from_str(&recorded).unwrap();
    assert!(evolver.converged && evolver.control == Control::Pressure(p) && evolver.errors.volume.is_some(), "{:?}", evolver.termination);
    assert!(evolver.gaps.iter().zip([0.1, 0.0, 0.02]).all(|(a, b)| (a - b).abs() < 1e-12) && serde_json::to_value(&evolver).unwrap()["model"] == "half", "{:?}", evolver.gaps);
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.02 }, 5.0, Control::Pressure(p), Morphology::Trimer).unwrap();
    assert!(!engine::runs_evolver(EngineKind::Rust, &scene, false, false));
    let rust = engine::for_kind(EngineKind::Rust, RunnerSource::Locate { binary: Some("/nonexistent/evolver".into()), precision: Default::default(), keep: None }).unwrap();
    let t = std::time::Instant::now();
    let sol = engine::solve(rust.as_ref(), &Request { scene, options: Options { max_refinements: Some(2), ..Options::default() } }).unwrap();
    let d = sol.details.rust_three().unwrap().clone();
    let (f13, f23) = (sol.f13.unwrap(), sol.f23.unwrap());
    eprintln!("rust V {:.6} F12 {:.6} F13 {f13:.6} F23 {f23:.6} E {:.6}; start {:.0} s, total {:.0} s", sol.volume, sol.f12, sol.energy, d.start_wall_s, t.elapsed().as_secs_f64());
    assert!(d.start.contains("no evolver") && d.start.contains("half model"), "{}", d.start);
    assert_eq!(serde_json::to_value(d.model).unwrap(), "half");
    assert!(sol.converged && sol.refinements == Some(2) && d.levels.iter().all(|l| l.converged && l.pressure == p), "{:?}", sol.termination);
    assert!(f13 - f23 > 0.3, "F13 {f13} F23 {f23}: s23 = 0.02 must pull less than the touching pair");
    for (name, vw, e, cl, ce) in [("F12", sol.f12, d.f12_error, d.f12_contact, d.f12_contact_error), ("F13", f13, d.f13_error, d.f13_contact, d.f13_contact_error), ("F23", f23, d.f23_error, d.f23_contact, d.f23_contact_error)] {
        assert!((vw - cl).abs() <= e + ce && ce < 0.01 * vw.abs(), "{name}: virtual work {vw} +- {e}, contact lines {cl} +- {ce}");
    }
    let st = d.stability.verdict.as_ref().expect("probed");
    assert_eq!((st.stability_ensemble, st.hessian_index, st.stable), (trimer::evolver::stability::Ensemble::Pressure, 0, true), "{st:?}");
    let ej = serde_json::to_value(&evolver).unwrap();
    assert_eq!((ej["stable"].as_bool(), ej["hessian_index"].as_u64(), ej["stability_ensemble"].as_str()), (Some(true), Some(0), Some("pressure")), "evolver's probe");
    assert_fixed_pressure_agreement(evolver, sol, "half model");
}

/// A fixed-P rust solution against evolver's, as `--cross-check` compares
/// them: F12, F13, F23, E and V each within its combined bar (P is imposed
/// in both), every bar present and below 1% of the value so that "within"
/// means something, and the check consistent.
fn assert_fixed_pressure_agreement(evolver: trimer::Solution, rust: trimer::Solution, scene: &str) {
    let check = trimer::check::compare(evolver, rust);
    eprintln!("{}", check.text());
    let names: Vec<&str> = check.quantities.iter().map(|q| q.quantity.as_str()).collect();
    assert_eq!(names, ["F12", "F13", "F23", "pressure", "energy", "volume"]);
    for q in check.quantities.iter().filter(|q| q.quantity != "pressure") {
        let c = q.combined_error.unwrap_or_else(|| panic!("{scene}: {} has no error bar", q.quantity));
        assert!(q.within == Some(true), "{scene}: {q:?}");
        assert!(c > 0.0 && c < 0.01 * q.evolver.value.abs(), "{scene}: {q:?}: bars too wide to mean anything");
    }
    assert!(check.consistent, "{scene}: {:?}", check.reasons);
}

/// The Rust stability verdict against evolver's probe on the same dimer
/// dump (the recorded evolver dimer's Newton level 0 at s = 0, V = 0.13,
/// quarter model, 1530 facets, guards removed), both along the surface
/// normal with `linear_metric`, in both ensembles: the same index and
/// stability, the lowest eigenvalues within 3%. Runs evolver (a few s).
/// Measured: index 0 in both; lowest at fixed V 18.351 (rust) against
/// 18.613 (evolver), at fixed P 8.019 against 8.237. Above the lowest the
/// spectra agree to 0.1% except one mode rust has at 43.17 (both
/// ensembles) where evolver's next is 48.16 / 41.22: evolver's dump keeps
/// its one-sided guards, which rust removes, so a mode against a bead is
/// free in rust only (likely, not checked mode by mode).
#[test]
fn dimer_stability_matches_evolver_probe_on_the_same_dump() {
    use trimer::evolver::runner::{Precision, ProcessRunner};
    use trimer::evolver::stability::{probe_dump, Ensemble, NormalField, Probe};
    use trimer::minimizer::stability::{stability, StabilityOptions};
    use trimer::minimizer::trimer::minimizer_model;
    let scene = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.13), Morphology::Dimer).unwrap();
    let mm = minimizer_model(&scene, &ThreeModel::for_scene(&scene, false).unwrap()).unwrap();
    let text = read_recorded(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/dimer_solve_V0.13/dimer_solve/dimer_N0.dmp")).unwrap();
    let mesh = without_guards(&parse_dump(&text).unwrap());
    let runner = ProcessRunner::locate(None, Precision::Double, None).expect("evolver is installed");
    let mut probe = Probe::new(Control::Volume(0.13), NormalField::Surface, true);
    probe.also_pressure = true;
    let ev = probe_dump(&runner, "rust_vs_evolver_dimer", &text, &probe, std::time::Duration::from_secs(300)).unwrap();
    let opts = StabilityOptions::new(true);
    for (st, ens) in ev.iter().zip([Ensemble::Volume, Ensemble::Pressure]) {
        let ours = stability(&mesh, &mm, ens, &opts).unwrap();
        eprintln!("{ens}: evolver index {} {:?}\n  rust index {} {:?}", st.index, st.eigenvalues, ours.hessian_index, ours.eigenvalues);
        assert_eq!(st.ensemble, ens);
        assert_eq!((ours.hessian_index, ours.stable), (st.index, st.stable), "{ens}");
        let (a, b) = (ours.eigenvalues[0], st.eigenvalues[0]);
        assert!((a - b).abs() < 0.03 * b.abs(), "{ens}: {:?} vs evolver {:?}", ours.eigenvalues, st.eigenvalues);
    }
}
