//! Start surfaces of the two-bead bridge over the documented range (#13):
//! the evolver datafile and the rust minimizer start from the exact
//! axisymmetric bridge, so convex bridges at large contact angles (theta0 =
//! 70, 89 deg), where the toroidal start did not meet the bead, are solved;
//! requests the exact engine has no stable bridge for are refused with its
//! reason, naming what was asked. No evolver needed.

use trimer::axisym::{solve_bridge, Branch};
use trimer::evolver::bridge::datafile::{datafile, BridgeModel, Resolution};
use trimer::minimizer::Settings;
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

/// The rust bridge at theta0 = 70 and 89 deg (s = 0.2, V = 0.1): levels
/// 0-2 from the exact start, F12 within the claimed error of the exact
/// engine's (measured at 70 deg: 1.4e-3 off, claimed 4.9e-2: three levels
/// whose ratio is not yet plausible claim the larger of the last two
/// changes).
#[test]
fn the_rust_bridge_converges_at_large_angles() {
    for theta in [70.0, 89.0] {
        let scene = Scene::two_beads(0.2, theta, Control::Volume(0.1)).unwrap();
        let ex = solve_bridge(0.2, f64::to_radians(theta), Control::Volume(0.1), Branch::Stable).unwrap();
        // CG: Newton finds no step on these coarse levels; `solve_scene` falls back to CG the same way
        let cg = Settings { method: trimer::minimizer::Method::ConjugateGradient, ..Settings::default() };
        let b = trimer::minimizer::bridge::solve(&scene, 2, 1e-12, &cg).unwrap();
        let claim = b.f12.error / b.f12.value.abs();
        eprintln!("theta {theta}: F12 {} exact {} rel {:.2e} claimed {claim:.2e}", b.f12.value, ex.force, rel(b.f12.value, ex.force));
        assert_eq!(b.levels.len(), 3);
        assert!(rel(b.f12.value, ex.force) <= claim && claim < 0.1, "theta {theta}");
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
