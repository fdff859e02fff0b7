//! The unstable bridge (`--branch unstable`) by Surface Evolver: Newton alone
//! from the exact unstable profile ([`trimer::evolver::bridge::unstable`]),
//! checked against the exact engine's unstable branch, with index 1 at fixed
//! volume. A recorded run (theta0 5, s 0.38, V 0.05, levels 0-2 and the
//! probe) replays the protocol without evolver in the default suite, and
//! doctored replays (a level or the probe with the wrong index) must end
//! `NotConverged`, never as a number; fixed pressure is refused. The
//! comparison at s 0.3 and 0.38 at `--tol 1e-3` runs evolver (#[ignore]).

use std::path::PathBuf;

use trimer::axisym::{solve_bridge, Branch};
use trimer::engine::{self, Options, Request, RunnerSource};
use trimer::evolver::bridge::unstable;
use trimer::evolver::runner::{EvolverJob, EvolverRunner, FnRunner, Precision, ProcessRunner, ReplayRunner};
use trimer::evolver::stability::Ensemble;
use trimer::evolver::EvolverOptions;
use trimer::solution::details::Details;
use trimer::{Control, Scene, TrimerError};

/// The exact unstable bridge's pressure at theta0 5, s 0.38, V 0.05.
const P_038: f64 = 1.5805054697674719;

fn recorded_in(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bridge_unstable").join(name)
}

fn recorded() -> PathBuf {
    recorded_in("s0.38_v0.05")
}

fn scene(gap: f64) -> Scene {
    Scene::two_beads(gap, 5.0, Control::Volume(0.05)).unwrap()
}

/// The recording's options: levels 0-2 (one saddle run) and the probe.
fn recorded_opts() -> EvolverOptions {
    EvolverOptions { max_refinements: 2, ..EvolverOptions::default() }
}

/// Replays the recording with its logs altered by `edit` (job name, log),
/// and checks every issued saddle script is Newton only.
fn doctored(edit: impl Fn(&str, String) -> String + 'static) -> impl EvolverRunner {
    doctored_in(recorded(), edit)
}

fn doctored_in(dir: PathBuf, edit: impl Fn(&str, String) -> String + 'static) -> impl EvolverRunner {
    let rr = ReplayRunner::new(dir).unwrap();
    FnRunner::new(move |job: &EvolverJob| {
        if job.name.starts_with("bridge_saddle") {
            newton_only(&job.script);
        }
        let mut run = rr.run(job)?;
        run.log = edit(&job.name, run.log);
        Ok(run)
    })
}

/// No descent step in a saddle script: no gradient block but the one
/// fixed-scale-zero iteration that sets the pressure, no hessian_seek, no
/// vertex averaging; plain hessian steps and the per-level inertia.
fn newton_only(script: &str) {
    let commands: Vec<&str> = script.lines().map(str::trim).filter(|l| !l.starts_with("//")).collect();
    assert!(!commands.iter().any(|c| c.contains("hessian_seek")), "{script}");
    for c in &commands {
        let head = c.split([' ', ';']).next().unwrap_or("");
        let descent = matches!(head, "V" | "u" | "hessian_seek") || (head == "g" && *c != "g 1;");
        assert!(!descent, "descent step `{c}` in\n{script}");
    }
    let m0 = commands.iter().position(|c| *c == "m 0;").expect("fixed scale 0");
    assert_eq!(commands[m0 + 1], "g 1;");
    assert!(script.contains("    hessian;") && script.contains("eigenprobe 0;") && script.contains("saddle_index_"), "{script}");
}

/// The recorded run reproduces the exact unstable bridge: at levels 0-2 the
/// claim covers F12's actual error (measured: 0.493706 +- 1.2e-2 against 0.491437, actual 2.3e-3;
/// the stable bridge is 0.7297), the details say `branch: unstable`, and the
/// probe gives index 1 at fixed volume and the exact family's prediction at
/// fixed pressure.
#[test]
fn recorded_unstable_run_matches_the_exact_unstable_branch() {
    let sc = scene(0.38);
    let exact = solve_bridge(0.38, sc.theta0(), sc.control, Branch::Unstable).unwrap();
    let stable = solve_bridge(0.38, sc.theta0(), sc.control, Branch::Stable).unwrap();
    let sol = unstable::solve(&sc, &recorded_opts(), &doctored(|_, log| log)).unwrap();
    let claim = sol.errors.f12.unwrap() * sol.f12.abs();
    let actual = (sol.f12 - exact.force).abs();
    eprintln!("replay: F12 {} +- {claim:.2e}, exact unstable {} (actual {actual:.2e}), stable {}", sol.f12, exact.force, stable.force);
    assert!(actual <= claim, "claim {claim:.2e} does not cover {actual:.2e}");
    assert!((sol.f12 - stable.force).abs() > 10.0 * claim, "indistinguishable from the stable bridge");
    assert!(sol.converged);
    let Details::EvolverBridge(d) = &sol.details else { panic!("{:?}", sol.details) };
    assert_eq!(d.branch, Branch::Unstable);
    let v = d.stability.verdict.as_ref().expect("probed");
    assert_eq!((v.stability_ensemble, v.hessian_index), (Ensemble::Volume, 1), "{v:?}");
    assert!(v.eigenvalues[0] < 0.0 && v.eigenvalues[1] > 0.0, "{v:?}");
    let (want_v, want_p) = trimer::evolver::stability::axisym_predicted_index(&exact);
    assert_eq!(want_v, 1);
    let j = serde_json::to_value(&sol).unwrap();
    assert_eq!(j["branch"], "unstable", "{j}");
    assert_eq!(j["other_ensemble"]["hessian_index"].as_u64(), Some(want_p as u64), "{j}");
}

/// Fixed pressure is refused (typed, before any run): Newton at a fixed
/// body pressure diverges near rupture (s 0.3) on the coarse levels; see the
/// module doc.
#[test]
fn fixed_pressure_is_refused_before_any_run() {
    let sc = Scene::two_beads(0.38, 5.0, Control::Pressure(P_038)).unwrap();
    let runner = FnRunner::new(|j: &EvolverJob| panic!("ran job {}", j.name));
    match unstable::solve(&sc, &recorded_opts(), &runner) {
        Err(TrimerError::Unsupported { what, .. }) => assert_eq!(what, "--branch unstable with --pressure"),
        other => panic!("{other:?}"),
    }
}

/// A level whose Newton ended at another critical point (its printed
/// inertia is not 1) is not converged: the solve ends `NotConverged` naming
/// the request, the level and the index, not with that state's F12.
#[test]
fn a_level_with_the_wrong_index_is_not_converged() {
    let runner = doctored(|name, log| if name == "bridge_saddle" { log.replace("TRIMER saddle_index_2 1", "TRIMER saddle_index_2 0") } else { log });
    match unstable::solve(&scene(0.38), &recorded_opts(), &runner) {
        Err(TrimerError::NotConverged { reason }) => {
            assert!(reason.contains("--branch unstable") && reason.contains("level 2") && reason.contains("Hessian index 0 after Newton at fixed volume"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

/// A probe that finds no negative eigenvalue at fixed volume (the state is
/// the stable bridge, or a discretely stable saddle) is refused.
#[test]
fn a_probe_without_the_unstable_mode_is_refused() {
    let runner = doctored(|name, log| {
        if !name.starts_with("bridge_probe") {
            return log;
        }
        // the fixed-volume block only (the pressure block's keys are prefixed)
        let mut out = String::new();
        for line in log.lines() {
            let l = if line.starts_with("TRIMER hessian_index ") {
                "TRIMER hessian_index 0".to_string()
            } else if let Some(rest) = line.strip_prefix("TRIMER eigenvalues ") {
                let v: Vec<String> = rest.split_whitespace().map(|x| format!("{:.17e}", x.parse::<f64>().unwrap().abs())).collect();
                format!("TRIMER eigenvalues {}", v.join(" "))
            } else if let Some(rest) = line.strip_prefix("TRIMER lowest_eigenvalue ") {
                let low = log.lines().find_map(|l| l.strip_prefix("TRIMER eigenvalues ")).unwrap().split_whitespace().map(|x| x.parse::<f64>().unwrap().abs()).fold(f64::INFINITY, f64::min);
                let _ = rest;
                format!("TRIMER lowest_eigenvalue {low:.17e}")
            } else {
                line.to_string()
            };
            out.push_str(&l);
            out.push('\n');
        }
        out
    });
    match unstable::solve(&scene(0.38), &recorded_opts(), &runner) {
        Err(TrimerError::NotConverged { reason }) => {
            assert!(reason.contains("--branch unstable") && reason.contains("Hessian index 0 at fixed volume") && reason.contains("not the unstable bridge"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

fn evolver_engine() -> engine::Evolver {
    engine::Evolver { runner: RunnerSource::Locate { binary: None, precision: Precision::Double, keep: None } }
}

/// The scene (theta0 5, s 0.1, V 0.05): the exact unstable neck
/// (radius 0.0031) is far below what the 1/8 mesh resolves, evolver's
/// Newton diverges, and the solve ends `NotConverged` naming the request and
/// the neck, never the stable bridge's 3.1741. One evolver run of levels
/// 0-2 (about a second).
#[test]
fn a_thin_unstable_neck_is_not_converged_in_evolver() {
    let r = Request { scene: scene(0.1), options: Options { branch: Branch::Unstable, ..Options::default() } };
    match engine::solve(&evolver_engine(), &r) {
        Err(TrimerError::NotConverged { reason }) => {
            assert!(reason.contains("--branch unstable") && reason.contains("V = 0.05") && reason.contains("neck radius 0.0031"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

/// Against the exact engine at `--tol 1e-3`, near rupture where the neck
/// (0.042 and 0.084) is resolved: the claim covers the actual error and
/// meets the tolerance, F12 is far from the stable bridge's, P is covered,
/// and the probe gives index 1 at fixed volume. Measured (level 4):
/// s 0.3: 0.255250 +- 1.6e-4 against 0.255227 (actual 2.2e-5); s 0.38:
/// 0.491451 +- 1.6e-4 against 0.491437 (actual 1.4e-5).
#[test]
#[ignore = "two evolver solves to level 4, about a minute"]
fn evolver_unstable_bridge_matches_the_exact_unstable_branch() {
    let runner = ProcessRunner::locate(None, Precision::Double, None).unwrap();
    for sc in [scene(0.3), scene(0.38)] {
        let gap = sc.gap(0, 1);
        let exact = solve_bridge(gap, sc.theta0(), sc.control, Branch::Unstable).unwrap();
        let stable = solve_bridge(gap, sc.theta0(), Control::Volume(0.05), Branch::Stable).unwrap();
        let t = std::time::Instant::now();
        let sol = unstable::solve(&sc, &EvolverOptions::default(), &runner).unwrap();
        let claim = sol.errors.f12.unwrap() * sol.f12.abs();
        let actual = (sol.f12 - exact.force).abs();
        eprintln!(
            "s {gap}: F12 {} +- {claim:.2e} exact unstable {} (actual {actual:.2e}), stable {}, level {:?}, {:.1} s",
            sol.f12,
            exact.force,
            stable.force,
            sol.refinements,
            t.elapsed().as_secs_f64()
        );
        assert!(actual <= claim, "claim {claim:.2e} does not cover {actual:.2e}");
        assert!(sol.errors.f12.unwrap() <= 1e-3);
        assert!((sol.f12 - stable.force).abs() > 100.0 * claim);
        if let Some(e) = sol.errors.pressure {
            let p_claim = e * sol.pressure.abs();
            assert!((sol.pressure - exact.pressure).abs() <= p_claim, "P {} +- {p_claim:.1e} vs {}", sol.pressure, exact.pressure);
        }
        let Details::EvolverBridge(d) = &sol.details else { panic!() };
        let v = d.stability.verdict.as_ref().expect("probed");
        let (want_v, want_p) = trimer::evolver::stability::axisym_predicted_index(&exact);
        let want = if matches!(sc.control, Control::Volume(_)) { (Ensemble::Volume, want_v) } else { (Ensemble::Pressure, want_p) };
        assert_eq!((v.stability_ensemble, v.hessian_index), want, "{v:?}");
    }
}
