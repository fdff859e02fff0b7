//! Start surfaces of the two-bead bridge over the documented range (#13):
//! the evolver datafile and the rust minimizer start from the exact
//! axisymmetric bridge, so convex bridges at large contact angles (theta0 =
//! 70, 89 deg), where the toroidal start did not meet the bead, are solved;
//! requests the exact engine has no stable bridge for are refused with its
//! reason, naming what was asked. The evolver grid (#[ignore]) and its
//! slice need evolver.

use trimer::axisym::{solve_bridge, Branch};
use trimer::minimizer::Settings;
use trimer::evolver::bridge::datafile::{datafile, BridgeModel, Resolution};
use trimer::evolver::runner::{Precision, ProcessRunner};
use trimer::evolver::EvolverOptions;
use trimer::{Control, Scene, TrimerError};

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// The start surface of a convex bridge is the exact one, triangulated: its
/// volume and energy (from its facets and exact caps) are within the coarse
/// triangulation's error of the exact bridge's, and falling with the
/// resolution.
#[test]
fn the_start_surface_at_large_angles_is_the_exact_bridge() {
    for theta in [70.0, 89.0] {
        let scene = Scene::two_beads(0.2, theta, Control::Volume(0.1)).unwrap();
        let ex = solve_bridge(0.2, f64::to_radians(theta), Control::Volume(0.1), Branch::Stable).unwrap();
        let mut last = f64::INFINITY;
        for n_phi in [3, 6, 12] {
            let df = datafile(&scene, BridgeModel::Eighth, Resolution { n_phi }, theta).unwrap();
            let (dv, de) = (rel(8.0 * df.start_volume, 0.1), rel(8.0 * df.start_energy, ex.energy));
            eprintln!("theta {theta} n_phi {n_phi}: volume off {dv:.2e}, energy off {de:.2e}");
            assert!(dv.max(de) < last / 2.0 && dv < 0.1, "theta {theta} n_phi {n_phi}: {dv:e} {de:e}");
            last = dv.max(de);
        }
        assert!(last < 1e-2, "theta {theta}: {last}");
    }
}

/// The rust bridge at theta0 = 70 and 89 deg (s = 0.2, V = 0.1) through
/// `solve_scene` at the default tol 1e-3: full-DOF Newton finds no step on
/// the coarse levels, the normal-mode Newton redo converges (index 0), and
/// F12 and P lie within their claims of the exact engine's. Measured
/// (relative): 70 deg 1.5e-5 off, claimed 3.8e-4, 0.9 s (CG alone took
/// 11 s); 89 deg 9.6e-5 off, claimed 8.5e-4, 5.9 s, most of it the failed
/// full-DOF Newton attempt (CG alone hit its iteration cap at level 3).
#[test]
fn the_rust_bridge_converges_at_large_angles() {
    for theta in [70.0, 89.0] {
        let scene = Scene::two_beads(0.2, theta, Control::Volume(0.1)).unwrap();
        let ex = solve_bridge(0.2, f64::to_radians(theta), Control::Volume(0.1), Branch::Stable).unwrap();
        let sol = trimer::minimizer::bridge::solve_scene(&scene, 1e-3, 5, Branch::Stable).unwrap();
        let claim = sol.errors.f12.unwrap();
        eprintln!("theta {theta}: F12 {} exact {} rel {:.2e} claimed {claim:.2e}, {:.2} s", sol.f12, ex.force, rel(sol.f12, ex.force), sol.wall_s);
        assert!(rel(sol.f12, ex.force) <= claim && claim <= 1e-3, "theta {theta}");
        assert!(rel(sol.pressure, ex.pressure) <= sol.errors.pressure.unwrap(), "theta {theta}: P {} vs {}", sol.pressure, ex.pressure);
        assert_eq!(sol.details.stability().and_then(|s| s.stable()), Some(true));
    }
}

/// Refusals from the physics, before any work, with the exact engine's
/// reason naming the request: P = +2 at s = 0.1 (no stable bridge: its
/// largest pressure is 1.05, at a filling angle of 90 deg), and a convex
/// bridge's own pressure (theta0 = 70 deg, s = 0.2, V = 0.1: P = 2.909),
/// which that bridge has but is not stable at (dP/dV < 0; the pressure-
/// stable branch ends at P = 1.47).
#[test]
fn the_rust_bridge_refuses_pressures_without_a_pressure_stable_bridge() {
    let scene = Scene::two_beads(0.1, 5.0, Control::Pressure(2.0)).unwrap();
    let e = trimer::minimizer::bridge::solve(&scene, 3, 1e-3, &Settings::default()).unwrap_err();
    assert!(matches!(e, TrimerError::NoSolution(_)) && e.to_string().contains("pressure 2 "), "{e}");
    let ex = solve_bridge(0.2, 70f64.to_radians(), Control::Volume(0.1), Branch::Stable).unwrap();
    assert!(ex.dpressure_dvolume() < 0.0);
    let scene = Scene::two_beads(0.2, 70.0, Control::Pressure(ex.pressure)).unwrap();
    let e = trimer::minimizer::bridge::solve(&scene, 3, 1e-3, &Settings::default()).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, TrimerError::NoSolution(_)) && msg.contains("pressure 2.909") && msg.contains("theta0 = 70"), "{msg}");
}

/// One engine over the documented grid (#13): theta0 0-89, s 0-0.3, V
/// 1e-3-0.3 at fixed volume. `solve` gives (F12, its claimed relative
/// error). Returns the solved count, the points whose claim falls short of
/// the exact engine's error, and the failures: an exact bridge the engine
/// did not solve (unless a typed solver failure within [`NEAR_RUPTURE`]
/// of the rupture gap), an answer where the exact engine has none, or a
/// claim short by more than 4x. Where the exact engine finds no bridge, the
/// engine's error must name the contact angle asked.
fn grid(solve: impl Fn(&Scene) -> Result<(f64, f64), TrimerError>) -> Grid {
    let mut solved = 0;
    let (mut failures, mut misses, mut near_rupture) = (Vec::new(), Vec::new(), Vec::new());
    for theta in [0.0, 30.0, 60.0, 80.0, 89.0] {
        for gap in [0.0, 0.1, 0.3] {
            for v in [1e-3, 0.05, 0.3] {
                let scene = Scene::two_beads(gap, theta, Control::Volume(v)).unwrap();
                let exact = solve_bridge(gap, f64::to_radians(theta), Control::Volume(v), Branch::Stable);
                let t = std::time::Instant::now();
                match (exact, solve(&scene)) {
                    (Ok(ex), Ok((f12, claim))) => {
                        let off = rel(f12, ex.force);
                        eprintln!("theta {theta} s {gap} V {v}: off {off:.1e} claim {claim:.1e} {:.2} s", t.elapsed().as_secs_f64());
                        if off > claim {
                            misses.push(format!("theta {theta} s {gap} V {v}: off {off:.2e} > claim {claim:.2e}"));
                            if off > 4.0 * claim {
                                failures.push(format!("theta {theta} s {gap} V {v}: off {off:.2e} > 4 x claim {claim:.2e}"));
                            }
                        }
                        solved += 1;
                    }
                    (Err(_), Err(e)) => {
                        let msg = e.to_string();
                        if !(msg.contains(&format!("theta0 = {theta:.4}")) || msg.contains(&format!("theta0 {theta}"))) {
                            failures.push(format!("theta {theta} s {gap} V {v}: the refusal does not name the angle asked: {msg}"));
                        }
                    }
                    (Ok(_), Err(e)) => {
                        // at the rupture gap the bridge is marginal (its neck
                        // thins to a few facets): a typed solver failure there
                        // is an honest answer, not a start-surface defect
                        let rupture = trimer::axisym::rupture(v, f64::to_radians(theta)).unwrap().rupture_gap;
                        let typed = matches!(e, TrimerError::NotConverged { .. } | TrimerError::EvolverFailed { .. });
                        if typed && gap > (1.0 - NEAR_RUPTURE) * rupture {
                            eprintln!("theta {theta} s {gap} V {v}: within {NEAR_RUPTURE} of the rupture gap {rupture:.4}: {e}");
                            near_rupture.push(format!("theta {theta} s {gap} V {v}"));
                        } else {
                            failures.push(format!("theta {theta} s {gap} V {v}: exact bridge exists (rupture gap {rupture:.4}), the engine failed: {e}"));
                        }
                    }
                    (Err(e), Ok(_)) => failures.push(format!("theta {theta} s {gap} V {v}: no exact bridge ({e}) but the engine answered")),
                }
            }
        }
    }
    eprintln!("{solved} solved, {} near rupture", near_rupture.len());
    Grid { solved, misses, failures, near_rupture }
}

/// How near (relative) to the rupture gap a typed failure is accepted.
const NEAR_RUPTURE: f64 = 0.05;

/// What [`grid`] found.
struct Grid {
    solved: usize,
    misses: Vec<String>,
    failures: Vec<String>,
    /// Exact bridges within [`NEAR_RUPTURE`] of the rupture gap that ended
    /// in a typed solver failure.
    near_rupture: Vec<String>,
}

/// The rust bridge over the documented grid ([`grid`]; levels 0-2,
/// `--max-refinements 2`).
/// The F12 claims are calibrated, not bounds: a miss is short by less than
/// 4x and at most 3 of the 40 miss. Measured: 39 of the 40 existing points
/// start and solve (14 s in all on a quiet machine, 3.1 s the slowest); the
/// 40th, theta0 0, s 0.1, V 1e-3, 2% inside its rupture gap, slid to another
/// state (F12 0.03 for the exact 0.21, at P > 0: it was counted solved, its
/// claim 0.49 against 0.73 off) and is now the typed drift failure of
/// `minimizer::bridge::MAX_START_DRIFT`. Claims fall short on these coarse
/// three-level stops at theta0 80, s 0, V 1e-3 (3.4e-3 vs 2.7e-3) and theta0 60, s 0.3, V 0.05
/// (2.8e-4 vs 8.3e-5: r = 3.96 from levels 0-2, the next ratio is 2.2).
/// 37/39 covered is below the 95% the calibration matrix shows for the same
/// rule: the grid's tiny volumes at levels 0-2 are outside that matrix.
#[test]
fn the_rust_bridge_starts_and_solves_over_the_documented_grid() {
    let g = grid(|scene| {
        let sol = trimer::minimizer::bridge::solve_scene(scene, 1e-12, 2, Branch::Stable)?;
        Ok((sol.f12, sol.errors.f12.unwrap()))
    });
    assert!(g.failures.is_empty(), "{:#?}", g.failures);
    assert!(g.solved + g.near_rupture.len() >= 40 && g.near_rupture.len() <= 1, "{} solved, near rupture: {:?}", g.solved, g.near_rupture);
    assert!(g.misses.len() <= 3, "claims short at {:#?}", g.misses);
}

/// The evolver bridge over the same grid ([`grid`]; levels 0-2,
/// `--max-refinements 2`, `--tol 1e-12`, the stability probe included).
/// Measured (loaded machine, 6 min in all, 2.6-27 s per point, theta0 89
/// the slowest): 39 of the 40 start and solve; the 40th, theta0 0, s 0.1,
/// V 1e-3, is 2% inside its rupture gap (0.100-0.102) and ends as a typed
/// evolver failure (singular Hessian at level 1, the neck a few facets
/// across); the rust bridge ends there as a typed drift failure too. Three
/// claims fall short, by at most 1.6x: theta0 89, s 0, V 0.3 (7.2e-4 vs
/// 4.4e-4) and two within rounding of their claim (theta0 0, s 0.1, V 0.05;
/// theta0 89, s 0.1, V 0.05 at 1.1e-2).
#[test]
#[ignore = "long: 40 evolver solves"]
fn the_evolver_bridge_starts_and_solves_over_the_documented_grid() {
    let runner = ProcessRunner::locate(None, Precision::Double, None).expect("evolver is installed (apt-get install -y evolver-nox)");
    let opts = EvolverOptions { tol: 1e-12, max_refinements: 2, ..Default::default() };
    let g = grid(|scene| {
        let sol = trimer::evolver::bridge::solve(scene, &opts, &runner)?;
        Ok((sol.f12, sol.errors.f12.unwrap()))
    });
    assert!(g.failures.is_empty(), "{:#?}", g.failures);
    assert!(g.solved + g.near_rupture.len() >= 40 && g.near_rupture.len() <= 1, "{} solved, near rupture: {:?}", g.solved, g.near_rupture);
    assert!(g.misses.len() <= 3, "claims short at {:#?}", g.misses);
}

/// A slice of the evolver grid in the default suite (about 3-5 s each on a
/// loaded machine): theta0 30, s 0.1, V 0.3 and theta0 80, s 0, V 0.3
/// (levels 0-2) start and solve, their claims cover the exact F12 (measured
/// 5.8e-6 vs 1.3e-3 and 4.2e-4 vs 8.0e-4). theta0 70 and 89 are in
/// tests/evolver_bridge.rs (`large_contact_angles_...`).
#[test]
fn the_evolver_bridge_starts_and_solves_on_a_slice_of_the_grid() {
    let runner = ProcessRunner::locate(None, Precision::Double, None).expect("evolver is installed (apt-get install -y evolver-nox)");
    let opts = EvolverOptions { tol: 1e-12, max_refinements: 2, ..Default::default() };
    for (theta, gap, v) in [(30.0, 0.1, 0.3), (80.0, 0.0, 0.3)] {
        let scene = Scene::two_beads(gap, theta, Control::Volume(v)).unwrap();
        let ex = solve_bridge(gap, f64::to_radians(theta), Control::Volume(v), Branch::Stable).unwrap();
        let sol = trimer::evolver::bridge::solve(&scene, &opts, &runner).unwrap();
        let (off, claim) = (rel(sol.f12, ex.force), sol.errors.f12.unwrap());
        eprintln!("theta {theta} s {gap} V {v}: off {off:.2e} claim {claim:.2e}, {:.1} s", sol.wall_s);
        assert!(sol.converged && off <= claim && claim < 1e-2, "theta {theta}: off {off:e} claim {claim:e}");
    }
}
