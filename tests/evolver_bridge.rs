//! The evolver bridge pipeline against the exact axisymmetric engine: real
//! evolver runs (a small one in the default suite, the acceptance matrix of
//! issue 2 as #[ignore] tests), a replay of a recorded run that exercises the
//! driver without evolver, and doctored replays that must be reported as
//! unconverged or as errors, never as numbers.

use std::path::PathBuf;
use std::time::Duration;

use trimer::axisym::{solve_bridge, AxisymBridge, Branch};
use trimer::evolver::bridge::datafile::{datafile, BridgeModel, Resolution};
use trimer::evolver::bridge::{run_levels, solve};
use trimer::evolver::EvolverOptions;
use trimer::evolver::runner::{EvolverJob, EvolverRunner, FnRunner, Precision, ProcessRunner, ReplayRunner};
use trimer::{Control, Scene, TrimerError};
use trimer::evolver::stability::Ensemble;
use trimer::solution::details::{EvolverBridgeDetails, PressureRoute};

const THETA: f64 = 5.0;

fn runner() -> ProcessRunner {
    ProcessRunner::locate(None, Precision::Double, None).expect("evolver is installed (apt-get install -y evolver-nox)")
}

fn exact(gap: f64, control: Control) -> AxisymBridge {
    solve_bridge(gap, THETA.to_radians(), control, Branch::Stable).expect("exact bridge")
}

fn recorded() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bridge/s0_v0.05")
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// Evolver's volume and energy of the unrelaxed start surface agree with the
/// generator's own computation (facets plus exact caps), with a difference
/// that falls at second order (4x per doubling) with the start resolution
/// (evolver integrates along chords, the generator over exact caps): this fixes the signs of the sphere
/// constraints' energy and content integrals (a wrong sign is an O(1) error).
#[test]
fn evolver_start_volume_and_energy_match_an_independent_computation() {
    let r = runner();
    for model in [BridgeModel::Eighth, BridgeModel::Full] {
        let scene = Scene::two_beads(0.05, THETA, Control::Volume(0.05)).unwrap();
        let mut last = (f64::INFINITY, f64::INFINITY);
        for n_phi in [6, 12, 24] {
            let df = datafile(&scene, model, Resolution { n_phi }, THETA).unwrap();
            let job = EvolverJob {
                name: "start".into(),
                datafile: df.text.clone(),
                script: "printf \"TRIMER volume %.17g\\n\", body[1].volume\nprintf \"TRIMER energy %.17g\\n\", total_energy\nquit 0\n".into(),
                outputs: vec![],
                timeout: Duration::from_secs(60),
            };
            let res = trimer::evolver::dump::parse_results(&r.run(&job).unwrap().log).unwrap();
            let (v, e) = (res.get("volume").unwrap(), res.get("energy").unwrap());
            let (dv, de) = (rel(v, df.start_volume), rel(e, df.start_energy));
            assert!(dv < 0.05 && de < 0.05, "{model:?} n_phi {n_phi}: evolver V {v} E {e}, generator V {} E {}", df.start_volume, df.start_energy);
            assert!(dv < last.0 / 3.0 && de < last.1 / 3.0, "{model:?} n_phi {n_phi}: differences {dv:e} {de:e} after {last:?}");
            last = (dv, de);
        }
        assert!(last.0 < 2e-4 && last.1 < 3e-3, "{model:?}: {last:?}");
    }
}

/// Default suite: touching beads, V = 0.05, up to 3 refinements (a couple of
/// seconds). The exact value lies within the error the solution claims, the
/// error of F12 falls at every level, and the pressure approaches the exact one.
#[test]
fn touching_beads_converge_to_the_exact_bridge_within_the_claimed_error() {
    let scene = Scene::two_beads(0.0, THETA, Control::Volume(0.05)).unwrap();
    let ex = exact(0.0, Control::Volume(0.05));
    let opts = EvolverOptions { max_refinements: 3, tol: 1e-2, ..Default::default() };
    let run = run_levels(&scene, &opts, &runner()).unwrap();
    assert!(run.levels.last().unwrap().converged(), "{:?}", run.levels.last().unwrap().issues);
    let errs: Vec<f64> = run.levels.iter().map(|l| (l.f12 - ex.force).abs()).collect();
    for w in errs.windows(2) {
        assert!(w[1] < w[0] / 2.0, "F12 error does not fall with refinement: {errs:?}");
    }
    let perr: Vec<f64> = run.levels.iter().map(|l| (l.pressure - ex.pressure).abs()).collect();
    for w in perr.windows(2) {
        assert!(w[1] < w[0], "P error does not fall with refinement: {perr:?}");
    }
    assert!((run.f12.value - ex.force).abs() <= run.f12.error, "F12 {:?} vs exact {}", run.f12, ex.force);
    assert!(run.f12.error / ex.force < 2e-2);
    // forces: equal and opposite along the axis
    let l = run.levels.last().unwrap();
    assert!((l.force_vectors[0] + l.force_vectors[1]).norm() < 1e-9);
    // the contact-line force by the forces module and from bead 2's line alone agree
    assert!((l.f12_contact - l.f12_axial).abs() < 1e-9, "forces module {} vs axial {}", l.f12_contact, l.f12_axial);
}

/// The recorded run (tests/data/bridge) replayed through the driver: the
/// Solution contract is filled, the contact-line F12 is within its claimed
/// error of the exact value, and the energy route beats the contact line
/// at the same level.
#[test]
fn replayed_run_fills_the_solution_contract() {
    let scene = Scene::two_beads(0.0, THETA, Control::Volume(0.05)).unwrap();
    let ex = exact(0.0, Control::Volume(0.05));
    // the recording's levels 0-3 were one run ([`replay`]); a tolerance
    // level 2 cannot meet takes the driver to level 3
    let opts = EvolverOptions { max_refinements: 3, check_energy: true, tol: 1e-6, ..Default::default() };
    let rr = replay(recorded());
    let sol = solve(&scene, &opts, &rr).unwrap();
    assert_eq!(sol.refinements, Some(3));
    assert_eq!(sol.facets, Some(768));
    assert!(sol.converged);
    assert!(sol.evolver_version.as_deref().unwrap_or("").contains("2.70"));
    assert!((sol.f12 - ex.force).abs() <= sol.error_estimate * sol.f12.abs(), "{} vs {} (claimed {})", sol.f12, ex.force, sol.error_estimate);
    // the energy route at levels 2 and 3: each closer to exact than the
    // contact line at its level, the finer one within 3e-3
    assert_eq!(serde_json::from_str::<trimer::Solution>(&trimer::report::json(&sol)).unwrap(), sol, "the JSON reads back");
    let det = bridge(&sol);
    let er = det.energy_route.as_ref().expect("--check-energy ran the energy route");
    let fe = er.f12;
    assert_eq!(er.level, 3);
    // (the reported F12 is the virtual-work one, closer still; the contact line's is the comparison)
    let contact = det.levels.last().unwrap().f12_contact;
    assert!((fe - ex.force).abs() < (contact - ex.force).abs(), "energy route {fe}");
    assert!(rel(fe, ex.force) < 3e-3, "energy route {fe} vs {}", ex.force);
    assert!(rel(sol.energy, ex.energy) < 2e-3, "E {} vs {}", sol.energy, ex.energy);
    let json = serde_json::to_value(&sol).unwrap();
    for k in ["engine", "morphology", "volume", "pressure", "energy", "F12", "force_vectors", "error_estimate", "converged", "refinements", "facets", "wall_s", "evolver_version"] {
        assert!(json.get(k).is_some(), "missing {k}");
    }
    assert_eq!(json["engine"], "evolver");
}

/// A recording of one run of levels 0-3 replayed for the driver, whose
/// first run now gives levels 0-2 and whose continuation job `bridge_L3`
/// reads level 3: that job gets the recorded run (its log and dumps hold
/// level 3).
fn replay(dir: PathBuf) -> impl EvolverRunner {
    // its own runner for level 3: the recorded run is the first of its name there
    Replay3 { rr: ReplayRunner::new(dir.clone()).unwrap(), level3: ReplayRunner::new(dir).unwrap() }
}

struct Replay3 {
    rr: ReplayRunner,
    level3: ReplayRunner,
}

impl EvolverRunner for Replay3 {
    fn run(&self, job: &EvolverJob) -> trimer::error::Result<trimer::evolver::runner::EvolverRun> {
        if job.name == "bridge_L3" {
            return self.level3.run(&EvolverJob { name: "bridge".into(), ..job.clone() });
        }
        self.rr.run(job)
    }
    fn version(&self) -> Option<String> {
        self.rr.version()
    }
}

/// Replays the recording with its log or dump altered by `edit`.
fn doctored(edit: impl Fn(&str, String) -> String + 'static) -> impl EvolverRunner {
    let rr = replay(recorded());
    FnRunner::new(move |job: &EvolverJob| {
        let mut run = rr.run(job)?;
        run.log = edit("log", run.log);
        for (name, text) in run.files.iter_mut() {
            *text = edit(name, std::mem::take(text));
        }
        Ok(run)
    })
}

/// Levels 0-3, all of the recording (a tolerance level 2 cannot meet).
fn opts3() -> EvolverOptions {
    EvolverOptions { max_refinements: 3, tol: 1e-6, ..Default::default() }
}

#[test]
fn relaxation_cap_or_hessian_index_means_not_converged() {
    let scene = Scene::two_beads(0.0, THETA, Control::Volume(0.05)).unwrap();
    let capped = doctored(|name, t| if name == "log" { t.replace("TRIMER gcap_3 0", "TRIMER gcap_3 1") } else { t });
    let sol = solve(&scene, &opts3(), &capped).unwrap();
    assert!(!sol.converged);
    assert!(format!("{:?}", sol.termination).contains("cycle cap"), "{:?}", sol.termination);

    let indefinite = doctored(|name, t| {
        if name == "log" {
            t.replace("TRIMER level_start 3\n", "TRIMER level_start 3\nWARNING 1825: Hessian not positive definite. Index: 7\n")
        } else {
            t
        }
    });
    let sol = solve(&scene, &opts3(), &indefinite).unwrap();
    assert!(!sol.converged && format!("{:?}", sol.termination).contains("index 7"));
}

#[test]
fn volume_drift_or_a_vertex_inside_a_bead_is_an_error() {
    let scene = Scene::two_beads(0.0, THETA, Control::Volume(0.05)).unwrap();
    let drift = doctored(|name, t| {
        if name == "log" {
            let line = t.lines().find(|l| l.starts_with("TRIMER volume_2 ")).unwrap().to_string();
            t.replace(&line, "TRIMER volume_2 0.0502")
        } else {
            t
        }
    });
    let e = solve(&scene, &opts3(), &drift).unwrap_err();
    assert!(matches!(e, TrimerError::NotConverged { .. }) && e.to_string().contains("volume drifted"), "{e}");

    // move a free vertex of the level-1 dump into bead 2
    let inside = doctored(|name, t| {
        if name != "bridge_L1.dmp" {
            return t;
        }
        let mut out = String::new();
        let mut in_vertices = false;
        let mut done = false;
        for line in t.lines() {
            if line.starts_with("vertices") {
                in_vertices = true;
            } else if line.starts_with("edges") {
                in_vertices = false;
            }
            let w: Vec<&str> = line.split_whitespace().collect();
            if in_vertices && !done && w.len() == 4 && w[0].parse::<usize>().is_ok() {
                out.push_str(&format!("{} 0.5 0.1 0.1\n", w[0]));
                done = true;
                continue;
            }
            out.push_str(line);
            out.push('\n');
        }
        out
    });
    let e = solve(&scene, &opts3(), &inside).unwrap_err();
    assert!(e.to_string().contains("inside bead 2"), "{e}");
}

fn full_opts(tol: f64, max_refinements: u32) -> EvolverOptions {
    EvolverOptions { tol, max_refinements, ..Default::default() }
}

/// Issue 2 acceptance: theta0 = 5 deg, gaps 0, 0.05, 0.1, V in {0.01, 0.05,
/// 0.1}: F12 and P within 1e-3 of exact at --tol 1e-3, volume control.
#[test]
#[ignore = "long: the acceptance matrix, about 5 minutes"]
fn acceptance_volume_control() {
    let mut failures = Vec::new();
    for gap in [0.0, 0.05, 0.1] {
        for v in [0.01, 0.05, 0.1] {
            let scene = Scene::two_beads(gap, THETA, Control::Volume(v)).unwrap();
            let ex = exact(gap, Control::Volume(v));
            let sol = solve(&scene, &full_opts(1e-3, 6), &runner()).unwrap();
            let (ef, ep) = (rel(sol.f12, ex.force), rel(sol.pressure, ex.pressure));
            eprintln!("s {gap} V {v}: F12 {:.6} ({ef:.2e}, claimed {:.2e}) P {:.6} ({ep:.2e}) level {:?} {:.1} s", sol.f12, sol.error_estimate, sol.pressure, sol.refinements, sol.wall_s);
            if !(sol.converged && ef < 1e-3 && ep < 1e-3 && sol.error_estimate < 1e-3) {
                failures.push(format!("s {gap} V {v}: F12 err {ef:.2e} P err {ep:.2e} converged {}", sol.converged));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The same matrix in pressure control, at the exact bridges' pressures.
#[test]
#[ignore = "long: the acceptance matrix, about 5 minutes"]
fn acceptance_pressure_control() {
    let mut failures = Vec::new();
    for gap in [0.0, 0.05, 0.1] {
        for v in [0.01, 0.05, 0.1] {
            let ex = exact(gap, Control::Volume(v));
            let scene = Scene::two_beads(gap, THETA, Control::Pressure(ex.pressure)).unwrap();
            let sol = match solve(&scene, &full_opts(1e-3, 6), &runner()) {
                Ok(sol) => sol,
                Err(e) => {
                    eprintln!("s {gap} P {:.4}: error {e}", ex.pressure);
                    failures.push(format!("s {gap} V {v}: {e}"));
                    continue;
                }
            };
            let (ef, ev, ep) = (rel(sol.f12, ex.force), rel(sol.volume, ex.volume), rel(sol.pressure, ex.pressure));
            let route = bridge(&sol).pressure_control;
            eprintln!("s {gap} P {:.4}: F12 {:.6} ({ef:.2e}, claimed {:.2e}) V {:.6} ({ev:.2e}) P err {ep:.2e} level {:?} {:.1} s {route:?}", ex.pressure, sol.f12, sol.error_estimate, sol.volume, sol.refinements, sol.wall_s);
            // F12 and P within 1e-3, the claim covering the actual error. The
            // claim itself must be below the tolerance for a fixed body
            // pressure; by the volume route near the pressure minimum of the
            // family F12 is ill-conditioned in P (the claim carries dF/dP times
            // the pressure's error) and V is reported for information.
            let claim_ok = sol.error_estimate >= ef && (route == Some(PressureRoute::VolumeSecant) || sol.error_estimate < 1e-3);
            if !(sol.converged && ef < 1e-3 && ep < 1e-3 && claim_ok) {
                failures.push(format!("s {gap} V {v}: F12 err {ef:.2e} (claimed {:.2e}) P err {ep:.2e} V err {ev:.2e} converged {} {route:?}", sol.error_estimate, sol.converged));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The contact-line force and the energy-route force agree within 1e-3.
#[test]
#[ignore = "long: two bridges to tol 1e-3 plus energy routes"]
fn contact_line_and_energy_route_agree() {
    for (gap, v) in [(0.0, 0.05), (0.1, 0.05)] {
        let scene = Scene::two_beads(gap, THETA, Control::Volume(v)).unwrap();
        let opts = EvolverOptions { check_energy: true, ..full_opts(1e-3, 6) };
        let sol = solve(&scene, &opts, &runner()).unwrap();
        let fe = bridge(&sol).energy_route.as_ref().and_then(|er| er.richardson).expect("two energy-route levels");
        assert!(rel(fe, sol.f12) < 1e-3, "s {gap} V {v}: contact line {} energy route {fe}", sol.f12);
    }
}

/// Refinement convergence to level 5: the error of F12 against the exact
/// bridge falls at every level.
#[test]
#[ignore = "long: level 5, about 30 s"]
fn refinement_convergence_to_level_5() {
    let scene = Scene::two_beads(0.1, THETA, Control::Volume(0.05)).unwrap();
    let ex = exact(0.1, Control::Volume(0.05));
    let run = run_levels(&scene, &full_opts(1e-9, 5), &runner()).unwrap();
    let errs: Vec<f64> = run.levels.iter().map(|l| rel(l.f12, ex.force)).collect();
    assert_eq!(run.levels.len(), 6);
    for w in errs.windows(2) {
        assert!(w[1] < w[0] / 2.0, "{errs:?}");
    }
    assert!(errs[5] < 1e-3, "{errs:?}");
    assert!(rel(run.f12.value, ex.force) < 3e-4, "{:?}", run.f12);
}

/// The 1/8 model and the whole surface give the same bridge: the levels agree
/// to the mesh error (the modelled meshes start as exact images, but grooming
/// differs on the mirror planes: boundary edges are not flipped and plane
/// vertices average one-sidedly), and the two estimates agree within their
/// claimed errors.
#[test]
#[ignore = "long: the whole surface to level 3, about 30 s"]
fn eighth_and_full_models_agree() {
    let scene = Scene::two_beads(0.05, THETA, Control::Volume(0.05)).unwrap();
    let ex = exact(0.05, Control::Volume(0.05));
    let eighth = run_levels(&scene, &full_opts(1e-9, 3), &runner()).unwrap();
    let full = run_levels(&scene, &EvolverOptions { full: true, ..full_opts(1e-9, 3) }, &runner()).unwrap();
    for (a, b) in eighth.levels.iter().zip(&full.levels) {
        assert_eq!(a.facets * 8, b.facets);
        eprintln!("level {}: F12 {} vs {}, P {} vs {}", a.level, a.f12, b.f12, a.pressure, b.pressure);
        if a.level >= 3 {
            assert!(rel(a.f12, b.f12) < 1e-3, "level {}: F12 {} vs {}", a.level, a.f12, b.f12);
            assert!(rel(a.pressure, b.pressure) < 1e-3, "level {}: P {} vs {}", a.level, a.pressure, b.pressure);
            assert!(rel(a.energy, b.energy) < 1e-3);
        }
    }
    eprintln!("estimates: {:?} vs {:?}, exact {}", eighth.f12, full.f12, ex.force);
    assert!((eighth.f12.value - full.f12.value).abs() < eighth.f12.error + full.f12.error);
    for r in [&eighth, &full] {
        assert!((r.f12.value - ex.force).abs() < r.f12.error, "{:?} vs {}", r.f12, ex.force);
    }
    let l = full.levels.last().unwrap();
    assert!((l.force_vectors[0] + l.force_vectors[1]).norm() < 1e-6 * l.f12);
}

/// Two touching beads: as V shrinks, the evolver F12 rises towards the exact
/// limit 2 pi cos(theta0), staying below it and on the exact curve (the approach
/// is slow: the exact bridge is still about 1% low at V = 1e-6).
#[test]
#[ignore = "long: three touching-bead bridges, about 1 minute"]
fn touching_beads_force_rises_towards_two_pi_cos_theta() {
    let limit = 2.0 * std::f64::consts::PI * THETA.to_radians().cos();
    let mut last = 0.0;
    for v in [0.1, 0.05, 0.02] {
        let scene = Scene::two_beads(0.0, THETA, Control::Volume(v)).unwrap();
        let sol = solve(&scene, &full_opts(2e-3, 6), &runner()).unwrap();
        let ex = exact(0.0, Control::Volume(v));
        eprintln!("V {v}: F12 {:.6} exact {:.6} limit {limit:.6}", sol.f12, ex.force);
        assert!(sol.f12 > last, "F12 must rise as V shrinks: {} after {last}", sol.f12);
        assert!(sol.f12 < limit, "F12 {} above the V -> 0 limit {limit}", sol.f12);
        assert!(rel(sol.f12, ex.force) < 2e-3, "V {v}: {} vs exact {}", sol.f12, ex.force);
        last = sol.f12;
    }
}

fn recording(case: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bridge").join(case)
}

/// The evolver bridge details of a solution.
fn bridge(sol: &trimer::Solution) -> &EvolverBridgeDetails {
    sol.details.evolver_bridge().expect("evolver bridge details")
}

/// The verdict keys the driver writes, checked against the exact family's
/// predicted indices (volume ensemble, pressure ensemble) for a
/// volume-controlled 1/8 bridge.
fn check_volume_verdict(sol: &trimer::Solution, predicted: (usize, usize)) {
    assert!(sol.converged);
    let st = &bridge(sol).stability;
    let (v, p) = (st.verdict.as_ref().expect("fixed-V verdict"), st.other_ensemble.as_ref().expect("fixed-P verdict"));
    assert_eq!(v.stability_ensemble, Ensemble::Volume);
    assert_eq!(p.stability_ensemble, Ensemble::Pressure);
    assert!(v.stability_symmetric_modes_only, "a 1/8 model sees only its symmetric modes");
    assert_eq!(v.hessian_index, predicted.0, "fixed V");
    assert_eq!(p.hessian_index, predicted.1, "fixed P");
    assert_eq!(v.stable, predicted.0 == 0);
    assert_eq!(p.stable, predicted.1 == 0);
    let (lv, lp) = (v.lowest_eigenvalue, p.lowest_eigenvalue);
    assert_eq!(lv < 0.0, predicted.0 > 0, "fixed-V lowest eigenvalue {lv}");
    assert_eq!(lp < 0.0, predicted.1 > 0, "fixed-P lowest eigenvalue {lp}");
    // one more degree of freedom without the constraint: the free lowest is not above the constrained one
    assert!(lp <= lv + 1e-6 * lv.abs(), "{lp} vs {lv}");
    // probed on a level of bounded size
    assert!(st.stability_level.expect("probe level") <= sol.refinements.unwrap());
}

/// Recorded runs at s = 0.1, theta0 = 5 deg, levels 0-3, replayed: the
/// bridge driver's stability verdict equals the exact engine's prediction
/// (`axisym_predicted_index`, from the signs of dV/dr_n and dP/dV along the
/// exact family): V = 0.003 stable at fixed V and unstable (index 1) at fixed
/// P, V = 0.05 stable in both; under pressure control (fixed body pressure
/// at V = 0.05's exact P) the state is probed at fixed P and stable.
#[test]
fn replayed_bridges_carry_the_exact_engines_stability_verdict() {
    // to level 3, where the recordings' probes ran (a tolerance level 2 cannot meet)
    let opts = EvolverOptions { max_refinements: 3, tol: 1e-6, ..Default::default() };
    for (case, v) in [("s0.1_v0.003", 0.003), ("s0.1_v0.05", 0.05)] {
        let scene = Scene::two_beads(0.1, THETA, Control::Volume(v)).unwrap();
        let predicted = trimer::evolver::stability::axisym_predicted_index(&solve_bridge(0.1, THETA.to_radians(), Control::Volume(v), Branch::Stable).unwrap());
        let sol = solve(&scene, &opts, &replay(recording(case))).unwrap();
        check_volume_verdict(&sol, predicted);
    }
    assert_eq!(trimer::evolver::stability::axisym_predicted_index(&exact(0.1, Control::Volume(0.003))), (0, 1), "the scene the test is about");
    let ex = exact(0.1, Control::Volume(0.05));
    let scene = Scene::two_beads(0.1, THETA, Control::Pressure(ex.pressure)).unwrap();
    let sol = solve(&scene, &opts, &replay(recording("s0.1_p_v0.05"))).unwrap();
    let at_p = solve_bridge(0.1, THETA.to_radians(), Control::Pressure(ex.pressure), Branch::Stable).unwrap();
    let det = bridge(&sol);
    assert_eq!(det.pressure_control, Some(PressureRoute::FixedBodyPressure));
    let v = det.stability.verdict.as_ref().expect("fixed-P verdict");
    assert_eq!(v.stability_ensemble, Ensemble::Pressure);
    assert_eq!(v.hessian_index, trimer::evolver::stability::axisym_predicted_index(&at_p).1);
    assert!(v.stable);
    assert!(det.stability.other_ensemble.is_none(), "a fixed-P state is probed in its own ensemble only");
    assert!(rel(sol.volume, ex.volume) < 1e-2, "V {} vs {}", sol.volume, ex.volume);
}

/// An unconverged finest level is not probed (no equilibrium, no verdict).
#[test]
fn an_unconverged_bridge_gets_no_stability_verdict() {
    let scene = Scene::two_beads(0.0, THETA, Control::Volume(0.05)).unwrap();
    let capped = doctored(|name, t| if name == "log" { t.replace("TRIMER gcap_3 0", "TRIMER gcap_3 1") } else { t });
    let sol = solve(&scene, &opts3(), &capped).unwrap();
    assert!(!sol.converged);
    let st = &bridge(&sol).stability;
    assert!(st.verdict.is_none() && st.stability_level.is_none(), "{st:?}");
    let json = serde_json::to_value(&sol).unwrap();
    assert!(json.get("stable").is_none() && json.get("stability_level").is_none(), "{json}");
}

/// The same verdicts from real evolver runs (levels 0-3 and the probe at
/// level 3, about 5 s each).
#[test]
fn real_bridge_stability_verdict_matches_the_exact_engine() {
    let opts = EvolverOptions { max_refinements: 3, tol: 1e-2, ..Default::default() };
    for v in [0.003, 0.05] {
        let scene = Scene::two_beads(0.1, THETA, Control::Volume(v)).unwrap();
        let predicted = trimer::evolver::stability::axisym_predicted_index(&exact(0.1, Control::Volume(v)));
        let sol = solve(&scene, &opts, &runner()).unwrap();
        eprintln!("V {v}: {:?}, {:.1} s", bridge(&sol).stability, sol.wall_s);
        check_volume_verdict(&sol, predicted);
    }
}

/// Large contact angles (#13): at theta0 = 70 and 89 deg (s = 0.2, V = 0.1,
/// convex bridges at P = 2.91 and 4.83) the toroidal start used to fail
/// ("no toroidal start bridge ... beyond rupture?"); the start is now the
/// exact bridge, and evolver converges to it within the claimed error
/// (measured, loaded machine: theta0 = 70: 1.2e-5 off, claimed 2.7e-5;
/// 89: 4e-5 off, claimed 4.6e-5; about 6 s each).
#[test]
fn large_contact_angles_start_from_the_exact_bridge_and_converge_to_it() {
    let opts = EvolverOptions { max_refinements: 4, tol: 1e-3, ..Default::default() };
    for theta in [70.0, 89.0] {
        let scene = Scene::two_beads(0.2, theta, Control::Volume(0.1)).unwrap();
        let ex = solve_bridge(0.2, f64::to_radians(theta), Control::Volume(0.1), Branch::Stable).unwrap();
        assert!(ex.pressure > 0.0, "a convex bridge");
        let sol = solve(&scene, &opts, &runner()).unwrap();
        eprintln!("theta {theta}: F12 {} exact {} (rel {:.2e}, claimed {:.2e}), {:?}", sol.f12, ex.force, rel(sol.f12, ex.force), sol.error_estimate, sol.termination);
        assert!(sol.converged);
        assert!(rel(sol.f12, ex.force) <= sol.error_estimate && sol.error_estimate <= 1e-3, "theta {theta}");
        assert_eq!(sol.errors.f12, Some(sol.error_estimate));
        let pe = sol.errors.pressure.expect("a pressure error bar under volume control");
        assert!(rel(sol.pressure, ex.pressure) <= pe, "theta {theta}: P {} vs {} claimed {pe:.2e}", sol.pressure, ex.pressure);
    }
}

/// A bridge the exact engine does not have is refused before any evolver
/// run, with the exact engine's reason naming the request: P = +2 at
/// s = 0.1, theta0 = 5 deg (the largest pressure on the stable family,
/// at a filling angle of 90 deg, is 1.05; before #13 the volume route
/// reported a bridge of volume 2.44).
#[test]
fn a_pressure_without_a_stable_bridge_is_refused_before_any_run() {
    let never = FnRunner::new(|job: &EvolverJob| -> Result<trimer::evolver::runner::EvolverRun, TrimerError> { panic!("no evolver run expected, got {}", job.name) });
    let scene = Scene::two_beads(0.1, THETA, Control::Pressure(2.0)).unwrap();
    let e = solve(&scene, &EvolverOptions::default(), &never).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, TrimerError::NoSolution(_)), "{msg}");
    assert!(msg.contains("pressure 2") && msg.contains("gap s = 0.1") && msg.contains("1.050"), "{msg}");
    // beyond rupture at fixed volume: the same, naming the volume
    let scene = Scene::two_beads(0.5, THETA, Control::Volume(0.01)).unwrap();
    let msg = solve(&scene, &EvolverOptions::default(), &never).unwrap_err().to_string();
    assert!(msg.contains("volume 0.01") && msg.contains("gap s = 0.5") && !msg.contains("toroid"), "{msg}");
}
