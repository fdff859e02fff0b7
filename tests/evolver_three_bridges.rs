//! Three separate pendular bridges in Surface Evolver (one datafile, one body
//! of all bridge facets, so evolver redistributes the liquid) against the
//! exact axisymmetric three-bridge engine (`trimer::axisym::bridges::solve`): the start
//! surface's volume in evolver against the generator's, a quick coarse real
//! run in the default suite compared within the error it claims, and the
//! issue-4 acceptance runs (#[ignore]) at the paper's reference scene
//! V = 0.116, s12 = 0.1, s13 = s23 = 0, theta0 = 5 deg, in volume and pressure
//! control, plus quarter against full model and the half model; a replay of
//! a recorded coarse run (the Solution contract) and doctored replays.

use std::time::Duration;

use trimer::axisym::Branch;
use trimer::axisym::bridges::{solve as exact_solve, ThreeBridges};
use trimer::evolver::bridges::datafile::{datafile, Model};
use trimer::evolver::bridges::{run_levels, solve, ThreeBridgesRun};
use trimer::evolver::EvolverOptions;
use trimer::evolver::runner::{EvolverJob, EvolverRunner, FnRunner, Precision, ProcessRunner, ReplayRunner};
use trimer::scene::{Gaps3, Morphology};
use trimer::{Control, Scene};

const THETA: f64 = 5.0;

fn runner() -> ProcessRunner {
    ProcessRunner::locate(None, Precision::Double, None).expect("evolver is installed (apt-get install -y evolver-nox)")
}

fn scene(g: [f64; 3], control: Control) -> Scene {
    Scene::three_beads(Gaps3 { s12: g[0], s13: g[1], s23: g[2] }, THETA, control, Morphology::Bridges).unwrap()
}

fn exact(g: [f64; 3], control: Control) -> ThreeBridges {
    exact_solve(g, THETA.to_radians(), control, Branch::Stable).expect("exact three bridges")
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn report(tag: &str, r: &ThreeBridgesRun, ex: &ThreeBridges) {
    for l in &r.levels {
        eprintln!(
            "{tag} L{} facets {} F12 {:.6} F13 {:.6} F23 {:.6} P {:.6} V {:.6} vols {:.6?} resid {:.2e} clock {:.1} issues {:?}",
            l.level,
            l.facets,
            l.pairs.f12,
            l.pairs.f13.unwrap(),
            l.pairs.f23.unwrap(),
            l.pressure,
            l.volume,
            l.bridge_volumes,
            l.pairs.residual,
            l.clock_s,
            l.issues
        );
    }
    eprintln!(
        "{tag} estimate F12 {:.6} +- {:.1e} ({:?}) F13 {:.6} +- {:.1e} F23 {:.6} +- {:.1e} P {:.6} +- {:.1e} V {:.6} +- {:.1e}",
        r.f12.value, r.f12.error, r.f12.method, r.f13.value, r.f13.error, r.f23.value, r.f23.error, r.pressure.value, r.pressure.error,
        r.volume.value, r.volume.error
    );
    eprintln!(
        "{tag} exact    F12 {:.6} F13 {:.6} F23 {:.6} P {:.6} V {:.6} vols {:.6?}",
        ex.bridges[0].force,
        ex.bridges[1].force,
        ex.bridges[2].force,
        ex.pressure,
        ex.volume,
        ex.bridges.map(|b| b.volume)
    );
    eprintln!("{tag} stability {:?}", r.stability.iter().map(|s| (s.ensemble, s.stable, s.index, s.lowest_eigenvalue)).collect::<Vec<_>>());
}

/// Evolver's volume of the unrelaxed start surface equals the generator's
/// (facets plus the same cap line integrals, computed in Rust): fixes every
/// sign and orientation of the caps, poles and placements, in each model.
#[test]
fn evolver_start_volume_matches_the_generator() {
    let r = runner();
    let sc = scene([0.1, 0.0, 0.0], Control::Volume(0.116));
    for model in [Model::Quarter, Model::Half, Model::Full] {
        let df = datafile(&sc, model, 4).unwrap();
        let job = EvolverJob {
            name: "start".into(),
            datafile: df.text.clone(),
            script: "printf \"TRIMER volume %.17g\\n\", body[1].volume\nquit 0\n".into(),
            outputs: vec![],
            timeout: Duration::from_secs(60),
        };
        let res = trimer::evolver::dump::parse_results(&r.run(&job).unwrap().log).unwrap();
        let v = res.get("volume").unwrap();
        assert!(rel(v, df.start_volume) < 1e-5, "{model:?}: evolver {v}, generator {}", df.start_volume);
    }
}

/// A coarse real run (levels 0-2, quarter model) at the reference scene:
/// F12, F13, F23 and P agree with the exact engine within the error the run
/// claims (plus the level's own discretisation when it claims less), the
/// bridges' volumes add up and approach the exact split, which evolver found
/// by itself from a toroid-based start.
#[test]
fn coarse_quarter_run_agrees_with_the_exact_engine_within_its_claim() {
    let (g, v) = ([0.1, 0.0, 0.0], 0.116);
    let sc = scene(g, Control::Volume(v));
    let ex = exact(g, Control::Volume(v));
    let opts = EvolverOptions { max_refinements: 2, tol: 1e-3, ..Default::default() };
    let r = run_levels(&sc, &opts, &runner()).unwrap();
    report("coarse", &r, &ex);
    assert_eq!(r.model, Model::Quarter);
    let claim = r.force_error().max(2e-3);
    for (est, k) in [(r.f12, 0), (r.f13, 1), (r.f23, 2)] {
        let e = rel(est.value, ex.bridges[k].force);
        assert!(e < 3.0 * claim && e < 0.05, "F{k}: {} vs exact {} (rel {e:.2e}, claim {claim:.2e})", est.value, ex.bridges[k].force);
    }
    assert!(rel(r.pressure.value, ex.pressure) < 0.02, "P {} vs {}", r.pressure.value, ex.pressure);
    let last = r.levels.last().unwrap();
    assert!(rel(last.bridge_volumes.iter().sum::<f64>(), v) < 1e-5);
    for k in 0..3 {
        assert!(rel(last.bridge_volumes[k], ex.bridges[k].volume) < 0.02, "bridge {k}: {:?}", last.bridge_volumes);
    }
    // F13 = F23 by the x mirror, and the start split differs from the exact one
    assert!(rel(last.pairs.f13.unwrap(), last.pairs.f23.unwrap()) < 1e-12);
    assert!(rel(r.start_volumes[0], ex.bridges[0].volume) > 1e-3);
}

fn acceptance_at(g: [f64; 3], control: Control, full: bool, max_refinements: u32, tol: f64) -> (ThreeBridgesRun, ThreeBridges) {
    let sc = scene(g, control);
    let ex = exact(g, control);
    let opts = EvolverOptions { max_refinements, tol, full, ..Default::default() };
    let r = run_levels(&sc, &opts, &runner()).unwrap();
    report(&format!("{:?}", r.model), &r, &ex);
    (r, ex)
}

fn acceptance(control: Control, full: bool) -> (ThreeBridgesRun, ThreeBridges) {
    acceptance_at([0.1, 0.0, 0.0], control, full, 5, 3e-4)
}

fn check_acceptance(r: &ThreeBridgesRun, ex: &ThreeBridges) {
    assert!(r.levels.last().unwrap().converged(), "{:?}", r.levels.last().unwrap().issues);
    for (est, k) in [(r.f12, 0), (r.f13, 1), (r.f23, 2)] {
        let e = rel(est.value, ex.bridges[k].force);
        assert!(e < 1e-3, "F{k}: {} vs exact {} (rel {e:.2e})", est.value, ex.bridges[k].force);
        assert!(est.error >= (est.value - ex.bridges[k].force).abs(), "F{k} claim {:.2e} vs actual {:.2e}", est.error, (est.value - ex.bridges[k].force).abs());
    }
    assert!(rel(r.pressure.value, ex.pressure) < 1e-3, "P {} vs {}", r.pressure.value, ex.pressure);
    assert!(r.stability[0].stable, "{:?}", r.stability);
}

/// Issue 4: three bridges agree with the exact engine (F12, F13, P) to 1e-3
/// in volume control.
#[test]
#[ignore = "long: refinement to 3e-4 claimed error"]
fn acceptance_volume_control() {
    let (r, ex) = acceptance(Control::Volume(0.116), false);
    check_acceptance(&r, &ex);
    assert!(rel(r.volume.value, 0.116) < 1e-6);
}

/// The same in pressure control at the exact ensemble's pressure: the volume
/// comes back too.
#[test]
#[ignore = "long: refinement to 3e-4 claimed error"]
fn acceptance_pressure_control() {
    let p = exact([0.1, 0.0, 0.0], Control::Volume(0.116)).pressure;
    let (r, ex) = acceptance(Control::Pressure(p), false);
    check_acceptance(&r, &ex);
    assert!(rel(r.volume.value, 0.116) < 1e-3, "V {}", r.volume.value);
}

/// Quarter and full model agree to 1e-3, and both with the exact engine (the
/// full model to level 4, 74k facets, where its claim is below 1e-3).
#[test]
#[ignore = "long: the full model at 4x the facets"]
fn acceptance_quarter_and_full_model_agree() {
    let g = [0.1, 0.0, 0.0];
    let (q, ex) = acceptance_at(g, Control::Volume(0.116), false, 4, 1e-3);
    let (f, _) = acceptance_at(g, Control::Volume(0.116), true, 4, 1e-3);
    assert_eq!(f.model, Model::Full);
    check_acceptance(&q, &ex);
    check_acceptance(&f, &ex);
    for (a, b) in [(q.f12, f.f12), (q.f13, f.f13), (q.f23, f.f23), (q.pressure, f.pressure)] {
        assert!(rel(a.value, b.value) < 1e-3, "quarter {} full {}", a.value, b.value);
    }
    // without the x mirror F13 and F23 are computed separately
    let l = f.levels.last().unwrap();
    assert!(rel(l.pairs.f13.unwrap(), l.pairs.f23.unwrap()) < 1e-3);
}

/// A scene without the x mirror (s13 != s23): the half model, against the
/// exact engine to 1e-3.
#[test]
#[ignore = "long: half model to 1e-3"]
fn acceptance_half_model_asymmetric_scene() {
    let g = [0.1, 0.05, 0.0];
    let (r, ex) = acceptance_at(g, Control::Volume(0.116), false, 4, 1e-3);
    assert_eq!(r.model, Model::Half);
    check_acceptance(&r, &ex);
}

fn recorded() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/three_bridges/ref_L2")
}

fn reference_opts() -> EvolverOptions {
    EvolverOptions { max_refinements: 2, tol: 1e-3, ..Default::default() }
}

/// Re-records the replay fixture (levels 0-2 of the reference scene, quarter
/// model, with the stability probe): `cargo test --release --test
/// evolver_three_bridges record_fixture -- --ignored`.
#[test]
#[ignore = "writes tests/data/three_bridges/ref_L2"]
fn record_fixture() {
    let dir = recorded();
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let r = ProcessRunner::locate(None, Precision::Double, Some(dir.clone())).unwrap();
    let (_, sc) = trimer::evolver::bridges::reference_scene().unwrap();
    solve(&sc, &reference_opts(), &r).unwrap();
}

/// The driver end to end on a recorded run (no evolver): the Solution
/// contract, the physics of the coarse levels against the exact engine, and
/// the generated job equal to the recorded one (the recording is current).
#[test]
fn replay_of_a_recorded_run_fills_the_contract() {
    let (_, sc) = trimer::evolver::bridges::reference_scene().unwrap();
    let rec = recorded().join("bridges3/bridges3.fe");
    let job = trimer::evolver::bridges::build_job(&sc, &reference_opts()).unwrap();
    assert_eq!(trimer::evolver::runner::read_recorded(&rec).unwrap(), job.datafile, "the recording is stale: re-record with record_fixture");
    let s = solve(&sc, &reference_opts(), &ReplayRunner::new(recorded()).unwrap()).unwrap();
    let j = serde_json::to_value(&s).unwrap();
    assert_eq!(serde_json::from_value::<trimer::Solution>(j.clone()).unwrap(), s, "the JSON reads back");
    assert_eq!(j["engine"], "evolver");
    assert_eq!(j["morphology"], "bridges");
    assert_eq!(j["model"], "quarter");
    for k in ["F13", "F23", "force_vectors", "decomposition_residual", "volumes", "stable", "lowest_eigenvalue", "other_ensemble", "levels"] {
        assert!(!j[k].is_null(), "missing {k}");
    }
    assert_eq!(s.gaps.len(), 3);
    assert!(s.converged && s.details.stable() == Some(true));
    let ex = exact([0.1, 0.0, 0.0], Control::Volume(0.116));
    let vols: Vec<f64> = serde_json::from_value(j["volumes_last_level"].clone()).unwrap();
    assert!(rel(vols.iter().sum::<f64>(), 0.116) < 1e-5);
    for k in 0..3 {
        assert!(rel(vols[k], ex.bridges[k].volume) < 0.01, "{vols:?}");
    }
    for (f, k) in [(s.f12, 0), (s.f13.unwrap(), 1), (s.f23.unwrap(), 2)] {
        assert!(rel(f, ex.bridges[k].force) < 3.0 * s.error_estimate, "F{k} {f} vs {}", ex.bridges[k].force);
    }
    // force balance: the three bead forces add up to zero (each bridge pulls
    // its two beads equally and oppositely)
    let net: f64 = (0..3).map(|a| s.force_vectors.iter().map(|v| v[a]).sum::<f64>().powi(2)).sum::<f64>().sqrt();
    assert!(net < 1e-3 * s.f12, "net force {net}");
}

/// Doctored recordings are reported, never passed off as numbers: a level
/// that hit its cycle cap makes the solution unconverged; a volume that
/// drifted is an error.
#[test]
fn doctored_replays_are_reported() {
    let (_, sc) = trimer::evolver::bridges::reference_scene().unwrap();
    let edit = |from: &'static str, to: &'static str| {
        let replay = ReplayRunner::new(recorded()).unwrap();
        FnRunner::new(move |job: &EvolverJob| {
            // the probe moves to the finest converged level: serve the recorded probe
            let mut job = job.clone();
            if job.name.starts_with("bridges3_probe") {
                job.name = "bridges3_probe_L2".into();
            }
            let mut run = replay.run(&job)?;
            if job.name == "bridges3" {
                assert!(run.log.contains(from), "fixture log lacks `{from}`");
                run.log = run.log.replace(from, to);
            }
            Ok(run)
        })
    };
    let s = solve(&sc, &reference_opts(), &edit("TRIMER gcap_2 0", "TRIMER gcap_2 1")).unwrap();
    assert!(!s.converged);
    assert!(matches!(s.termination, trimer::solution::Termination::NotConverged { level: 2, ref issues } if issues.iter().any(|m| m.contains("cycle cap"))), "{:?}", s.termination);
    let e = solve(&sc, &reference_opts(), &edit("TRIMER volume_1 0.11", "TRIMER volume_1 0.12")).unwrap_err();
    assert!(e.to_string().contains("drifted"), "{e}");
}

/// The evolver engine's entry point sends three-bead `bridges` scenes to this
/// driver (what `trimer solve --gaps s12,s13,s23 --morphology bridges` runs).
#[test]
fn engine_entry_point_dispatches_bridges_here() {
    let (_, sc) = trimer::evolver::bridges::reference_scene().unwrap();
    let s = trimer::evolver::solve(&sc, &reference_opts(), &ReplayRunner::new(recorded()).unwrap()).unwrap();
    assert_eq!(s.morphology, Morphology::Bridges);
    assert_eq!(s.details.evolver_bridges().map(|d| d.model), Some(trimer::solution::details::MeshModel::Quarter));
    assert!(s.f13.is_some() && s.f23.is_some());
}
