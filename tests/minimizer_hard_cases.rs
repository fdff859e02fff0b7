//! Hard cases of the built-in minimizer on three beads (issue #10): small
//! volume (1e-3 per bridge), theta0 = 0, touching beads (s = 0, symmetric
//! and asymmetric), and the trimer near its burst. Each either converges to
//! the exact engine (three bridges: within 1e-4 at level 3 and within its
//! own error bars) or ends with a typed termination naming why, never a
//! silent number. Times below: quiet machine (load 1); the suite's load
//! makes them 3-5x.

use trimer::axisym::Branch;
use trimer::minimizer::bridges::{solve, RustBridges};
use trimer::minimizer::Settings;
use trimer::scene::{Control, Scene};
use trimer::solution::Termination;

mod common;
use common::{bridges_scene as scene, exact_bridges as exact, rel};

/// Levels 0-3: every pair force (and at fixed P the volume) within 1e-4 of
/// the exact engine and within its own claimed error, every level
/// converged, the cap the reason to stop.
fn assert_matches_exact(sc: &Scene) -> RustBridges {
    let ex = exact(sc);
    let t = std::time::Instant::now();
    let b = solve(sc, 3, 0.0, false, &Settings::default()).unwrap();
    eprintln!("gaps {:?} theta0 {} {:?}: {:?} in {:.1} s", [sc.gap(0, 1), sc.gap(0, 2), sc.gap(1, 2)], sc.theta0_deg, sc.control, b.termination, t.elapsed().as_secs_f64());
    assert_eq!(b.termination, Termination::MaxRefinements);
    assert!(b.levels.iter().all(|l| l.issues.is_empty() && l.relative_residual < 1e-10), "{:?}", b.levels.iter().map(|l| (&l.issues, l.relative_residual)).collect::<Vec<_>>());
    let e = &b.estimates;
    let mut checks = vec![("F12", e.f12, ex.f12), ("F13", e.f13.unwrap(), ex.f13.unwrap()), ("F23", e.f23.unwrap(), ex.f23.unwrap())];
    if let Control::Pressure(_) = sc.control {
        checks.push(("V", e.volume.unwrap(), ex.volume));
    }
    for (name, est, x) in checks {
        eprintln!("  {name}: {:.8} error {:.1e}, claimed {:.1e}", est.value, rel(est.value, x), est.error / x.abs());
        assert!(rel(est.value, x) < 1e-4, "{name} {est:?} vs {x}");
        assert!((est.value - x).abs() <= est.error, "{name} {est:?} vs {x}");
    }
    b
}

/// 1e-3 of liquid per bridge, theta0 = 0, all beads touching (quarter
/// model, 2.4 s): errors 3.8e-6 against claims 2.6e-5; the same ensemble
/// at fixed P (P = -63.947, 3.9 s) finds the volume to 1.4e-5 (claim
/// 3.2e-4).
#[test]
fn small_volume_touching_at_zero_angle_matches_the_exact_engine() {
    let sc = scene([0.0, 0.0, 0.0], 0.0, Control::Volume(0.003));
    assert_matches_exact(&sc);
    let p = exact(&sc).pressure;
    let b = assert_matches_exact(&scene([0.0, 0.0, 0.0], 0.0, Control::Pressure(p)));
    assert!(b.levels.iter().all(|l| l.pressure == p));
}

/// Touching beads at V = 0.1: all three touching (quarter, theta0 5 and
/// 30, 1 s each) and s12 = 0 with s13 = 0.05, s23 = 0.1 (half, theta0 30,
/// 3.9 s): errors 9.4e-7..6.2e-6 against claims 1.3e-5..3.9e-5.
#[test]
fn touching_beads_match_the_exact_engine_symmetric_and_asymmetric() {
    assert_matches_exact(&scene([0.0, 0.0, 0.0], 5.0, Control::Volume(0.1)));
    assert_matches_exact(&scene([0.0, 0.0, 0.0], 30.0, Control::Volume(0.1)));
    assert_matches_exact(&scene([0.0, 0.05, 0.1], 30.0, Control::Volume(0.1)));
}

/// theta0 = 0 at V = 0.1, symmetric gaps (quarter, 1.2 s): errors
/// 1.4e-6..9.9e-6 against claims 1.5e-5..2.9e-5.
#[test]
fn zero_contact_angle_matches_the_exact_engine() {
    assert_matches_exact(&scene([0.1, 0.05, 0.05], 0.0, Control::Volume(0.1)));
}

/// The half-model hard cases (6.5 s together at load 9, run alone):
/// 1e-3 per bridge with s12 = s13 = 0, s23 = 0.002 at theta0 = 0 (errors
/// 3.1e-6..3.8e-6 against claims 2.3e-5..2.6e-5; level 2 F23 was 5.446
/// against 5.463 exact), and theta0 = 0 at V = 0.1 with gaps 0.1, 0.05, 0
/// (errors 1.1e-6..1.0e-5 against claims 1.4e-5..3.9e-5).
#[test]
#[ignore]
fn half_model_small_volume_and_zero_angle_match_the_exact_engine() {
    assert_matches_exact(&scene([0.0, 0.0, 0.002], 0.0, Control::Volume(0.003)));
    assert_matches_exact(&scene([0.1, 0.05, 0.0], 0.0, Control::Volume(0.1)));
}

/// Where the exact engine finds no stable ensemble (the volume-exchange
/// instability) the rust solve ends `NotConverged` naming it, at any
/// level, never with a number; on the converged saddle the result is
/// `VolumeExchange` (exit 3, as the exact engine says), where the descent
/// diverged a solver failure (exit 4):
/// - equal gaps 0.05, theta0 = 0, 1e-3 per bridge: three equal bridges are
///   an equilibrium (each dP/dV < 0: a saddle at fixed total V), which
///   Newton converges onto; the normal-DOF probe called it stable (lowest
///   eigenvalue +26..+70) and the solve returned F 0.8068 (exact single
///   bridge 0.8064) before the all-DOF index check of level 0
///   (index 1, lowest -4.2e-3);
/// - s12 = s13 = 0, s23 = 0.05, theta0 5 (half model): the descent drains
///   bridge 23 and the contact lines overlap.
#[test]
fn exchange_unstable_small_volumes_end_typed() {
    for (g, theta) in [([0.05, 0.05, 0.05], 0.0), ([0.0, 0.0, 0.05], 5.0)] {
        let sc = scene(g, theta, Control::Volume(0.003));
        assert!(matches!(trimer::axisym::bridges::solve_scene(&sc, Branch::Stable), Err(trimer::TrimerError::VolumeExchange { .. })), "{g:?}");
        match solve(&sc, 2, 0.0, false, &Settings::default()) {
            Ok(b) => {
                match &b.termination {
                    Termination::NotConverged { level: 0, issues } => {
                        eprintln!("{g:?}: {issues:?}");
                        assert!(issues.iter().any(|i| i.contains("volume-exchange") || i.contains("bridge 23")), "{issues:?}");
                    }
                    t => panic!("{g:?}: expected NotConverged at level 0, got {t:?}"),
                }
                assert_eq!(b.levels.len(), 1, "no level after the unstable one");
            }
            // the diverging descent may also fail inside the volume
            // restoration (since the restoration accepts a 1e-10 floor, the
            // s23 = 0.05 descent runs on until a restoration fails): typed
            Err(trimer::TrimerError::NotConverged { reason }) if theta != 0.0 => eprintln!("{g:?}: {reason}"),
            Err(e) => panic!("{g:?}: {e}"),
        }
        // as a result: on the converged saddle the exact engine's typed
        // answer, naming the bridge; where the descent itself diverged
        // (bridge 23 driven through zero volume) a solver failure, the
        // numbers marked unconverged
        match (theta == 0.0, trimer::minimizer::bridges::solve_scene(&sc, 0.0, 2, false)) {
            (true, Err(trimer::TrimerError::VolumeExchange { bridge: 2, with: trimer::error::ExchangeWith::Bridges, .. })) => {}
            (false, Ok(sol)) if sol.unconverged().is_some() => {}
            (false, Err(trimer::TrimerError::NotConverged { .. })) => {}
            (_, other) => panic!("{g:?}: got {other:?}"),
        }
    }
    // just above the exact engine's smallest stable ensemble (0.00325): converged, no issue
    let b = solve(&scene([0.05, 0.05, 0.05], 0.0, Control::Volume(0.0036)), 1, 0.0, false, &Settings::default()).unwrap();
    assert_eq!(b.termination, Termination::MaxRefinements, "{:?}", b.levels.iter().map(|l| &l.issues).collect::<Vec<_>>());
}

/// The all-DOF index check raises nothing on stable ensembles: the scenes
/// of `bench calibrate`'s three-bridge matrix (theta0 5 and 30, V 0.05 to
/// 0.116, symmetric and asymmetric gaps, s = 0 on two pairs), both
/// controls, levels 0-1 (the levels the check runs on).
#[test]
fn the_exchange_check_passes_the_stable_calibration_scenes() {
    for (g, theta, v) in trimer::bench::THREE_BRIDGE_SCENES {
        let at_v = scene(g, theta, Control::Volume(v));
        for sc in [at_v.clone(), scene(g, theta, Control::Pressure(exact(&at_v).pressure))] {
            let b = match solve(&sc, 1, 0.0, false, &Settings::default()) {
                Ok(b) => b,
                // at fixed P the toroidal start may not reach P: refused (the calibration skips these too)
                Err(e @ (trimer::TrimerError::NoSolution(_) | trimer::TrimerError::Unsupported { .. })) if matches!(sc.control, Control::Pressure(_)) => {
                    eprintln!("{g:?} {theta} {:?}: {e}", sc.control);
                    continue;
                }
                Err(e) => panic!("{g:?} {theta} {:?}: {e}", sc.control),
            };
            assert_eq!(b.termination, Termination::MaxRefinements, "{g:?} {theta} {:?}: {:?}", sc.control, b.levels.iter().map(|l| &l.issues).collect::<Vec<_>>());
        }
    }
}
