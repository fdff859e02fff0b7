//! The second-order core of the built-in minimizer: the exact Hessian
//! ([`trimer::minimizer::hessian`]) against differences of the exact
//! gradient, Newton's method ([`trimer::minimizer::newton`]) converging
//! quadratically to |r|/|g| <= 1e-10, and the Rust stability verdict
//! ([`trimer::minimizer::stability`]) against the exact engine's prediction.

mod common;

use trimer::axisym::{solve_bridge, Branch};
use trimer::evolver::bridge::datafile::{BridgeModel, Resolution};
use trimer::evolver::stability::Ensemble;
use trimer::mesh::Mesh;
use trimer::minimizer::hessian::hessians;
use trimer::minimizer::newton::newton;
use trimer::minimizer::stability::{stability, StabilityOptions};
use trimer::minimizer::{bridge, bridges, evaluate, relax, Method, Model, Settings, Termination};
use trimer::scene::{Control, Gaps3, Morphology, Scene};

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn bridge_scene(v: f64) -> Scene {
    Scene::two_beads(0.1, 5.0, Control::Volume(v)).unwrap()
}

/// Every coordinate perturbed (no symmetry hides an error).
fn perturbed(mesh: &Mesh, a: f64, seed: u64) -> Mesh {
    common::perturbed(mesh, a, seed, |_| true)
}

/// Worst |central difference of the gradient - Hessian column| over all 3N
/// columns, relative to the largest Hessian entry, for E and V.
fn hessian_fd_error(mesh: &Mesh, model: &Model) -> (f64, f64) {
    hessian_fd_error_at(mesh, model, 1e-5, 1)
}

/// [`hessian_fd_error`] with difference step `step` over every
/// `stride`-th column.
fn hessian_fd_error_at(mesh: &Mesh, model: &Model, step: f64, stride: usize) -> (f64, f64) {
    let h = hessians(mesh, model).unwrap();
    let n = mesh.vertices.len();
    let scale = |bh: &trimer::minimizer::hessian::BlockHessian| bh.blocks.values().map(|m| m.amax()).fold(0.0, f64::max);
    let (se, sv) = (scale(&h.energy), scale(&h.volume));
    let (mut we, mut wv) = (0.0f64, 0.0f64);
    for j in (0..3 * n).step_by(stride) {
        let at = |s: f64| {
            let mut p = mesh.clone();
            p.vertices[j / 3].pos[j % 3] += s;
            evaluate(&p, model).unwrap()
        };
        let (a, b) = (at(step), at(-step));
        for i in 0..3 * n {
            let fe = (a.grad_energy[i / 3][i % 3] - b.grad_energy[i / 3][i % 3]) / (2.0 * step);
            let fv = (a.grad_volume[i / 3][i % 3] - b.grad_volume[i / 3][i % 3]) / (2.0 * step);
            we = we.max((fe - h.energy.entry(i, j)).abs() / se);
            wv = wv.max((fv - h.volume.entry(i, j)).abs() / sv);
        }
    }
    (we, wv)
}

/// The analytic Hessians of E and V equal central differences of the exact
/// gradients (step 1e-5) on every entry: the bridge's level-1 start mesh
/// (1/8 model, 48 facets) and the three-bridge start mesh (quarter model),
/// both perturbed off their constraints by 1e-2 (the formulas hold
/// everywhere), at theta0 = 5 and 60 deg. Measured worst errors relative to
/// the largest entry: ~1e-10 (E) and ~1e-11 (V); a sign error in any one
/// term gives O(1).
#[test]
fn hessian_matches_finite_differences_of_the_gradient() {
    for theta in [5.0, 60.0] {
        let sc = Scene::two_beads(0.1, theta, Control::Volume(0.05)).unwrap();
        let m = Model::bridge(&sc, BridgeModel::Eighth).unwrap();
        let mesh = perturbed(&bridge::refine(&bridge::start_mesh(&sc, Resolution::default()).unwrap()), 1e-2, 11);
        let (we, wv) = hessian_fd_error(&mesh, &m);
        eprintln!("bridge theta {theta}: {} vertices, worst E {we:.1e}, V {wv:.1e}", mesh.vertices.len());
        assert!(we < 1e-6 && wv < 1e-6, "bridge theta {theta}: E {we:e}, V {wv:e}");
        let sc3 = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.05, s23: 0.05 }, theta, Control::Volume(0.1), Morphology::Bridges).unwrap();
        let model3 = trimer::evolver::bridges::datafile::Model::for_scene(&sc3, false);
        let m3 = bridges::minimizer_model(&sc3, model3).unwrap();
        let (mesh3, _) = bridges::start_mesh(&sc3, model3).unwrap();
        let mesh3 = perturbed(&mesh3, 1e-2, 5);
        let (we, wv) = hessian_fd_error(&mesh3, &m3);
        eprintln!("three bridges theta {theta}: {} vertices, worst E {we:.1e}, V {wv:.1e}", mesh3.vertices.len());
        assert!(we < 1e-6 && wv < 1e-6, "three bridges theta {theta}: E {we:e}, V {wv:e}");
    }
}

/// The same on a trimer mesh (the trimer's own minimizer model: one body
/// wetting three beads, caps with the throat-centre poles, mirrors z = 0
/// and x = 0): the recorded evolver anchor level-0 dump (s12 = 0.1, V =
/// 0.2, quarter model, 1536 facets; tests/data/three/trimer_L1) without its
/// guards, perturbed off its constraints by 1e-2, at theta0 = 5 and 60 deg,
/// every third column, step 1e-6: the mesh's short edges make the
/// differences' truncation error larger than on the coarse bridge meshes
/// (measured at theta0 5, E: 4.3e-5 at step 1e-5, 3.8e-6 at 3e-6, falling
/// as step^2, so the analytic Hessian is what the differences converge
/// to); at step 1e-6 measured worst E 1.8e-7, V 1.1e-10 relative to the
/// largest entry (a sign error in any term gives O(1)); 1.7 s per angle.
#[test]
fn hessian_matches_finite_differences_on_the_trimer() {
    use trimer::evolver::runner::read_recorded;
    use trimer::evolver::trimer::datafile::ThreeModel;
    use trimer::minimizer::trimer::{minimizer_model, without_guards};
    let text = read_recorded(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_L1/three/three_L0.dmp")).unwrap();
    let dump = without_guards(&trimer::evolver::dump::parse_dump(&text).unwrap());
    for theta in [5.0, 60.0] {
        let sc = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, theta, Control::Volume(0.2), Morphology::Trimer).unwrap();
        let m = minimizer_model(&sc, &ThreeModel::for_scene(&sc, false).unwrap()).unwrap();
        let mesh = perturbed(&dump, 1e-2, 7);
        let t = std::time::Instant::now();
        let (we, wv) = hessian_fd_error_at(&mesh, &m, 1e-6, 3);
        eprintln!("trimer theta {theta}: {} vertices, {} facets, worst E {we:.1e}, V {wv:.1e}, {:.1} s", mesh.vertices.len(), mesh.facets.len(), t.elapsed().as_secs_f64());
        assert_eq!(mesh.facets.len(), 1536);
        assert!(we < 1e-6 && wv < 1e-6, "trimer theta {theta}: E {we:e}, V {wv:e}");
    }
}

fn newton_only() -> Settings {
    Settings { method: Method::Newton { cg_warmup: 0 }, ..Settings::default() }
}

/// Newton from a refined relaxed mesh (the situation after every refinement)
/// converges quadratically: once |r|/|g| < 1e-3 each step squares the
/// residual up to a constant (r_{k+1} <= 100 r_k^2 in relative terms, above
/// the round-off floor), the
/// step ratios r_{k+1}/r_k fall over the last three steps (superlinear), and
/// it ends at <= 1e-10. Measured (volume control, level 2, 192 facets):
/// 0.86, 0.82, 0.81, 1.6e-2 (a CG fallback burst: the first Newton steps on
/// the fresh refinement are not descent directions), 1.6e-2, 2.5e-3,
/// 1.9e-5, 1.7e-8, 2.5e-14.
#[test]
fn newton_converges_quadratically_after_a_refinement() {
    for control in [Control::Volume(0.05), Control::Pressure(-4.336_720_391_054_772)] {
        let sc = Scene::two_beads(0.1, 5.0, control).unwrap();
        let m = Model::bridge(&sc, BridgeModel::Eighth).unwrap();
        let l1 = relax(&bridge::start_mesh(&sc, Resolution::default()).unwrap(), &m, &Settings::default()).unwrap();
        let l1 = relax(&bridge::refine(&l1.mesh), &m, &Settings::default()).unwrap();
        let out = newton(&bridge::refine(&l1.mesh), &m, &newton_only()).unwrap();
        eprintln!("{control:?}: {:?} after {} steps, history {:?}, kkt {:.1e}", out.termination, out.newton_iterations, out.residual_history, out.kkt_residual);
        assert_eq!(out.termination, Termination::GradientTolerance);
        assert!(out.relative_residual <= 1e-10 && out.kkt_residual <= 1e-10);
        let h = &out.residual_history;
        let mut quadratic_steps = 0;
        for w in h.windows(2) {
            // (where 100 r_k^2 lies above the round-off floor ~1e-14)
            if w[0] < 1e-3 && 100.0 * w[0] * w[0] > 1e-13 {
                assert!(w[1] <= 100.0 * w[0] * w[0], "not quadratic: {h:?}");
                quadratic_steps += 1;
            }
        }
        assert!(quadratic_steps >= 1, "{h:?}");
        let k = h.len();
        assert!(k >= 4, "{h:?}");
        let ratios: Vec<f64> = (k - 3..k).map(|i| h[i] / h[i - 1]).collect();
        assert!(ratios[2] < ratios[1] && ratios[1] < ratios[0] && ratios[2] < 1e-4, "not superlinear: {ratios:?} in {h:?}");
        assert!(out.newton_iterations <= 8, "{h:?}");
    }
}

/// The bridge solved with Newton at levels 0-4 (12 to 3072 facets): every
/// level reaches |r|/|g| <= 1e-10, F12 converges to the exact engine at
/// second order and the estimate over the levels covers its actual error
/// (the CG solver's level-4 claim 1.16e-6 did not cover its 2.05e-6).
#[test]
fn newton_bridge_levels_0_to_4_reach_1e10_and_cover_the_exact_error() {
    let sc = bridge_scene(0.05);
    let exact = solve_bridge(0.1, 5f64.to_radians(), Control::Volume(0.05), Branch::Stable).unwrap();
    let sol = bridge::solve(&sc, 4, 0.0, &Settings::default()).unwrap();
    for l in &sol.levels {
        eprintln!("L{} {} facets F12 {:.9} ({:.2e}) {:?} {} it |r|/|g| {:.1e} {:.2} s", l.level, l.facets, l.f12, rel(l.f12, exact.force), l.termination, l.iterations, l.relative_residual, l.wall_s);
        assert!(l.relative_residual <= 1e-10, "L{}: {:e}", l.level, l.relative_residual);
    }
    let est = sol.f12;
    eprintln!("estimate {est:?}: actual {:.2e}, claimed {:.2e}", rel(est.value, exact.force), est.error / exact.force);
    assert!((est.value - exact.force).abs() <= est.error, "{est:?} vs {}", exact.force);
    assert!(rel(est.value, exact.force) < 1e-5);
}

/// Stability of the relaxed exact-bridge mesh (level 2, 1/8 model): index 0
/// and positive lowest eigenvalue at fixed V, as the exact engine predicts
/// for the stable branch (axisym_predicted_index); at V = 0.003 (between the
/// pressure fold and the volume fold) stable at fixed V and index 1 at
/// fixed P, as predicted.
#[test]
fn stability_of_the_bridge_matches_the_exact_prediction() {
    for v in [0.05, 0.003] {
        let sc = bridge_scene(v);
        let m = Model::bridge(&sc, BridgeModel::Eighth).unwrap();
        let sol = bridge::solve(&sc, 2, 0.0, &Settings::default()).unwrap();
        let ex = solve_bridge(0.1, 5f64.to_radians(), Control::Volume(v), Branch::Stable).unwrap();
        let (pv, pp) = trimer::evolver::stability::axisym_predicted_index(&ex);
        let opts = StabilityOptions::new(true);
        let sv = stability(&sol.mesh, &m, Ensemble::Volume, &opts).unwrap();
        let sp = stability(&sol.mesh, &m, Ensemble::Pressure, &opts).unwrap();
        eprintln!("V {v}: volume {sv:?}\n pressure {sp:?}; predicted ({pv}, {pp})");
        assert_eq!((sv.hessian_index, sp.hessian_index), (pv, pp), "V {v}");
        assert_eq!(sv.stable, pv == 0);
        assert_eq!(sp.stable, pp == 0);
    }
}

/// The Rust verdict against evolver's probe on the same mesh: evolver's
/// fully relaxed level-2 dump of the V = 0.05 bridge (tests/data/minimizer,
/// 192 facets of the 1/8 model), probed by evolver (`hessian_normal` along
/// the surface normal, `linear_metric`, both ensembles) and by
/// [`stability`]: the same index and the same verdict in both ensembles, and
/// the lowest eigenvalues agree (printed; the two normal fields differ only
/// on the contact line).
#[test]
fn stability_matches_evolver_probe_on_the_same_dump() {
    use trimer::evolver::runner::{Precision, ProcessRunner};
    use trimer::evolver::stability::{probe_dump, NormalField, Probe};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/minimizer/s0.1_v0.05/relaxed_L2.dmp");
    let text = trimer::evolver::runner::read_recorded(&path).unwrap();
    let mesh = trimer::evolver::dump::parse_dump(&text).unwrap();
    let sc = bridge_scene(0.05);
    let m = Model::bridge(&sc, BridgeModel::Eighth).unwrap();
    let runner = ProcessRunner::locate(None, Precision::Double, None).expect("evolver is installed");
    let mut probe = Probe::new(Control::Volume(0.05), NormalField::Surface, true);
    probe.also_pressure = true;
    let ev = probe_dump(&runner, "rust_vs_evolver", &text, &probe, std::time::Duration::from_secs(120)).unwrap();
    let opts = StabilityOptions::new(true);
    for (st, ens) in ev.iter().zip([Ensemble::Volume, Ensemble::Pressure]) {
        let ours = stability(&mesh, &m, ens, &opts).unwrap();
        eprintln!("{ens}: evolver index {} {:?}\n  rust index {} {:?}", st.index, st.eigenvalues, ours.hessian_index, ours.eigenvalues);
        assert_eq!(st.ensemble, ens);
        assert_eq!((ours.hessian_index, ours.stable), (st.index, st.stable), "{ens}");
        for (a, b) in ours.eigenvalues.iter().zip(&st.eigenvalues) {
            assert!(rel(*a, *b) < 3e-3, "{ens}: {:?} vs evolver {:?}", ours.eigenvalues, st.eigenvalues);
        }
    }
}

/// The verdict lands in the rust engines' details with the evolver keys:
/// the bridge (V = 0.05, levels 0-3) stable in both ensembles, probed on
/// level 3; three bridges (quarter model, s = 0.1, 0.05, 0.05, V = 0.1) stable
/// at fixed V as the exact engine finds them, probed on level 2 (1152
/// facets; level 3 exceeds MAX_FACETS).
#[test]
fn stability_verdicts_in_the_rust_details() {
    let sol = bridge::solve_scene(&bridge_scene(0.05), 0.0, 3, trimer::axisym::Branch::Stable).unwrap();
    let j = serde_json::to_value(&sol).unwrap();
    eprintln!("bridge: stable {} index {} lowest {} level {}", j["stable"], j["hessian_index"], j["lowest_eigenvalue"], j["stability_level"]);
    assert_eq!((j["stable"].as_bool(), j["hessian_index"].as_u64(), j["stability_level"].as_u64()), (Some(true), Some(0), Some(3)));
    assert_eq!(j["stability_ensemble"], "volume");
    assert_eq!(j["other_ensemble"]["stable"], true);
    assert!(j["lowest_eigenvalue"].as_f64().unwrap() > 0.0);
    let back: trimer::Solution = serde_json::from_value(j).unwrap();
    assert_eq!(back.details.stable(), Some(true));
    let sc = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.05, s23: 0.05 }, 5.0, Control::Volume(0.1), Morphology::Bridges).unwrap();
    let ex = trimer::axisym::bridges::solve_scene(&sc, Branch::Stable).unwrap();
    let b = bridges::solve_scene(&sc, 0.0, 3, false).unwrap();
    let st = b.details.stability().unwrap();
    eprintln!("three bridges: {st:?}; exact stable {:?}", ex.details.stable());
    assert_eq!(st.stability_level, Some(2));
    assert_eq!(b.details.stable(), ex.details.stable());
    assert_eq!(b.details.stable(), Some(true));
    assert_eq!(st.verdict.as_ref().unwrap().hessian_index, 0);
}

/// The relax-from-dump entry point: evolver's bridge-script dumps (relaxed
/// only along the normals) relaxed by [`relax`] (default: Newton) land on the
/// energy and pressure evolver reaches when it relaxes the same dumps
/// tangentially too (tests/data/minimizer), at |r|/|g| <= 1e-10, in a few
/// Newton steps.
#[test]
fn relax_an_evolver_dump_with_newton() {
    use trimer::evolver::dump::{parse_dump, parse_results};
    use trimer::evolver::runner::read_recorded;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let sc = bridge_scene(0.05);
    let m = Model::bridge(&sc, BridgeModel::Eighth).unwrap();
    for level in [1, 2] {
        let dump = parse_dump(&read_recorded(&root.join(format!("bridge/s0.1_v0.05/bridge/bridge_L{level}.dmp"))).unwrap()).unwrap();
        let res = parse_results(&std::fs::read_to_string(root.join(format!("minimizer/s0.1_v0.05/relax_L{level}.log"))).unwrap()).unwrap();
        let (e_ev, p_ev) = (res.get("energy").unwrap() / 8.0, res.get("pressure").unwrap());
        let out = relax(&dump, &m, &Settings::default()).unwrap();
        eprintln!(
            "L{level}: {:?}, {} Newton steps, {} iterations, |r|/|g| {:.1e}, E {:.1e}, P {:.1e}",
            out.termination,
            out.newton_iterations,
            out.iterations,
            out.relative_residual,
            rel(out.energy, e_ev),
            rel(out.pressure, p_ev)
        );
        assert_eq!(out.termination, Termination::GradientTolerance);
        assert!(out.relative_residual <= 1e-10 && out.newton_iterations <= 10);
        assert!(rel(out.energy, e_ev) < 1e-10, "L{level}: {} vs {e_ev}", out.energy);
        assert!(rel(out.pressure, p_ev) < 1e-6, "L{level}: {} vs {p_ev}", out.pressure);
    }
}

/// A saddle of the discrete energy: evolver's level-2 dump of the touching
/// bridge (s = 0, V = 0.05; relaxed by evolver along the normals only) has
/// tangential modes of negative curvature, where the Newton step is not a
/// descent direction and CG bursts stall near |r|/|g| ~ 3e-5 (before the
/// Levenberg-Marquardt shifts: Diverged after 5 fallbacks). relax() now gets
/// off the saddle and converges to <= 1e-10 (measured: 5 CG bursts, then
/// shifted steps, 29 Newton steps and 309 iterations in all, 8.7e-14).
#[test]
fn relax_gets_off_a_saddle_of_an_evolver_dump() {
    use trimer::evolver::runner::{Precision, ProcessRunner};
    let runner = ProcessRunner::locate(None, Precision::Double, None).expect("evolver is installed");
    let sc = Scene::two_beads(0.0, 5.0, Control::Volume(0.05)).unwrap();
    let o = trimer::evolver::EvolverOptions { tol: 1e-12, max_refinements: 2, check_energy: false, ..Default::default() };
    let br = trimer::evolver::bridge::run_levels(&sc, &o, &runner).unwrap();
    let m = Model::bridge(&sc, BridgeModel::Eighth).unwrap();
    let dump = trimer::evolver::dump::parse_dump(&br.levels[2].dump).unwrap();
    let out = relax(&dump, &m, &Settings::default()).unwrap();
    eprintln!("{:?} after {} Newton steps, {} iterations, |r|/|g| {:.1e}", out.termination, out.newton_iterations, out.iterations, out.relative_residual);
    assert_eq!(out.termination, Termination::GradientTolerance);
    assert!(out.relative_residual <= 1e-10);
}
