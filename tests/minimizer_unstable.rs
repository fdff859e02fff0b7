//! The unstable bridge (`--branch unstable`) by the built-in minimizer:
//! saddle-mode Newton ([`trimer::minimizer::Method::Saddle`]) from the exact
//! unstable profile, checked against the exact engine's unstable branch,
//! with the Rust Hessian's index 1 at fixed volume (a saddle, not the stable
//! bridge), and a thin neck it cannot resolve reported as not converged
//! rather than answered with another state.

use std::process::Command;

use trimer::axisym::{solve_bridge, Branch};
use trimer::error::TrimerError;
use trimer::evolver::stability::Ensemble;
use trimer::minimizer::bridge;
use trimer::scene::{Control, Scene};
use trimer::solution::details::Details;

/// Two scenes near rupture, where the unstable neck (0.042 and 0.084) is
/// resolved by the 1/8 mesh: the estimate (levels 0-3 at `--tol 1e-3`,
/// about 2 s each) covers the actual error against the exact unstable
/// bridge, lies nowhere near the stable one, and the Hessian has exactly one
/// negative eigenvalue at fixed volume. Measured: F12 0.255269 +- 1.8e-4
/// against 0.255227 (stable 1.1714); 0.491437 +- 2.4e-4 against 0.491437
/// (stable 0.7297).
#[test]
fn unstable_bridge_matches_the_exact_unstable_branch_with_index_one() {
    for (theta, gap, v) in [(5.0, 0.3, 0.05), (5.0, 0.38, 0.05)] {
        let sc = Scene::two_beads(gap, theta, Control::Volume(v)).unwrap();
        let exact = solve_bridge(sc.gap(0, 1), sc.theta0(), sc.control, Branch::Unstable).unwrap();
        let stable = solve_bridge(sc.gap(0, 1), sc.theta0(), sc.control, Branch::Stable).unwrap();
        let sol = bridge::solve_scene(&sc, 1e-3, 5, Branch::Unstable).unwrap();
        let claim = sol.errors.f12.unwrap() * sol.f12.abs();
        let actual = (sol.f12 - exact.force).abs();
        eprintln!("theta0 {theta} s {gap} V {v}: F12 {} +- {claim:.2e} exact unstable {} (actual {actual:.2e}), stable {}", sol.f12, exact.force, stable.force);
        assert!(actual <= claim, "claim {claim:.2e} does not cover {actual:.2e}");
        assert!(sol.errors.f12.unwrap() <= 1e-3);
        assert!((sol.f12 - stable.force).abs() > 100.0 * claim, "indistinguishable from the stable bridge");
        let p_claim = sol.errors.pressure.unwrap() * sol.pressure.abs();
        assert!((sol.pressure - exact.pressure).abs() <= p_claim, "P {} +- {p_claim:.1e} vs {}", sol.pressure, exact.pressure);
        let Details::RustBridge(d) = &sol.details else { panic!("{:?}", sol.details) };
        assert_eq!(d.branch, Branch::Unstable);
        assert!(d.levels.iter().all(|l| l.converged));
        let verdict = d.stability.verdict.as_ref().expect("probed");
        assert_eq!(verdict.stability_ensemble, Ensemble::Volume);
        assert_eq!(verdict.hessian_index, 1, "{verdict:?}");
        assert!(verdict.eigenvalues[0] < 0.0 && verdict.eigenvalues[1] > 0.0);
    }
}

/// The scene (theta0 5, s 0.1, V 0.05): the exact unstable bridge
/// has a neck of radius 0.0031, which the 1/8 mesh does not resolve; the
/// solve ends `NotConverged` naming the request and the neck (never the
/// stable bridge's 3.1741). Fails at level 1, in well under a second.
#[test]
fn a_thin_unstable_neck_is_not_converged_not_the_stable_answer() {
    let sc = Scene::two_beads(0.1, 5.0, Control::Volume(0.05)).unwrap();
    match bridge::solve_scene(&sc, 1e-3, 5, Branch::Unstable) {
        Err(TrimerError::NotConverged { reason }) => {
            assert!(reason.contains("--branch unstable") && reason.contains("V = 0.05") && reason.contains("neck radius 0.0031"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

/// Through the binary: the JSON says `branch: unstable` and F12 is the
/// exact unstable value within its claim (levels 0-2, `--max-refinements 2`).
#[test]
fn binary_solves_the_unstable_branch_with_the_rust_engine() {
    let out = Command::new(env!("CARGO_BIN_EXE_trimer"))
        .args(["solve", "--engine", "rust", "--theta", "5", "--gaps", "0.38", "--volume", "0.05", "--branch", "unstable", "--max-refinements", "2", "--json"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text} {}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(j["branch"], "unstable");
    let exact = solve_bridge(0.38, 5f64.to_radians(), Control::Volume(0.05), Branch::Unstable).unwrap().force;
    let f12 = j["F12"].as_f64().unwrap();
    let claim = j["errors"]["F12"].as_f64().unwrap() * f12;
    assert!((f12 - exact).abs() <= claim, "{f12} +- {claim:.1e} vs {exact}");
    // fixed pressure is refused before any work, naming option and engine
    let out = Command::new(env!("CARGO_BIN_EXE_trimer"))
        .args(["solve", "--engine", "rust", "--theta", "5", "--gaps", "0.38", "--pressure", "1.6", "--branch", "unstable", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let e: serde_json::Value = serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().next().unwrap()).unwrap();
    let msg = e["error"]["message"].as_str().unwrap();
    assert!(msg.contains("--branch unstable with --pressure") && msg.contains("rust"), "{msg}");
}
