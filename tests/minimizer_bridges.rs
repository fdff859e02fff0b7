//! Three separate bridges by the built-in minimizer
//! ([`trimer::minimizer::bridges`]) against the exact engine
//! ([`trimer::axisym::bridges`]): second-order convergence of the forces,
//! pressure and bridge volumes over the levels, both controls, both models,
//! the hard cases, and the CLI contract. The level-3 agreement within 1e-4
//! (and within the claimed errors) is the test at the end (8 s with the
//! Newton solver; it took 170 s with conjugate gradients alone).

use trimer::axisym::Branch;
use trimer::minimizer::bridges::{solve, RustBridges};
use trimer::minimizer::Settings;
use trimer::scene::Control;
use trimer::solution::{Solution, Termination};

mod common;
use common::{bridges_scene as scene, exact_bridges as exact, rel};

fn print(b: &RustBridges, ex: &Solution) {
    eprintln!("exact F {:.8} {:.8} {:.8} P {:.8}", ex.f12, ex.f13.unwrap(), ex.f23.unwrap(), ex.pressure);
    for l in &b.levels {
        eprintln!(
            "L{} {} facets F {:.8} {:.8} {:.8} P {:.8} V {:?} {:?} {} it |r|/|g| {:.1e} {:.2} s",
            l.level, l.facets, l.pairs.f12, l.pairs.f13.unwrap(), l.pairs.f23.unwrap(), l.pressure, l.bridge_volumes, l.termination, l.iterations, l.relative_residual, l.wall_s
        );
    }
}

/// Per level, the relative errors of F12, F13, F23 and P against the exact engine.
fn level_errors(b: &RustBridges, ex: &Solution) -> Vec<[f64; 4]> {
    b.levels
        .iter()
        .map(|l| [rel(l.pairs.f12, ex.f12), rel(l.pairs.f13.unwrap(), ex.f13.unwrap()), rel(l.pairs.f23.unwrap(), ex.f23.unwrap()), rel(l.pressure, ex.pressure)])
        .collect()
}

/// Errors falling at second order: by more than 3 from each level to the next.
fn assert_second_order(errs: &[[f64; 4]]) {
    for w in errs.windows(2) {
        for (q, (coarse, fine)) in w[0].iter().zip(&w[1]).enumerate() {
            assert!(coarse / fine > 3.0, "quantity {q}: {errs:?}");
        }
    }
}

/// Quarter model (s13 = s23), volume control, theta0 = 5 deg, levels 0-2
/// (72 to 1152 facets, about 1.5 s): forces and the common pressure converge
/// to the exact ensemble at second order; the liquid is shared as the exact
/// engine shares it (each bridge's volume approaches the exact one, the total
/// stays V); F13 = F23 by the mirror.
#[test]
fn quarter_model_converges_to_the_exact_bridges() {
    let sc = scene([0.1, 0.05, 0.05], 5.0, Control::Volume(0.1));
    let ex = exact(&sc);
    let b = solve(&sc, 2, 0.0, false, &Settings::default()).unwrap();
    print(&b, &ex);
    assert_eq!(b.model, trimer::evolver::bridges::datafile::Model::Quarter);
    assert_eq!(b.termination, Termination::MaxRefinements);
    let errs = level_errors(&b, &ex);
    assert_second_order(&errs);
    assert!(errs[2][..3].iter().all(|e| *e < 4e-3) && errs[2][3] < 1e-2, "{errs:?}");
    let d = ex.details.axisym_bridges().unwrap();
    let exact_v: Vec<f64> = d.bridges.iter().map(|x| x.volume).collect();
    let verr: Vec<f64> = b.levels.iter().map(|l| (l.bridge_volumes[0] - exact_v[0]).abs()).collect();
    assert!(verr[2] < verr[1] && verr[1] < verr[0] && verr[2] < 2e-3 * exact_v[0], "{verr:?} vs {exact_v:?}");
    for l in &b.levels {
        assert!(rel(l.bridge_volumes.iter().sum(), 0.1) < 1e-9 && rel(l.volume, 0.1) < 1e-12, "{:?}", l.bridge_volumes);
        assert!(rel(l.pairs.f13.unwrap(), l.pairs.f23.unwrap()) < 1e-9);
        assert!(l.issues.is_empty(), "{:?}", l.issues);
    }
}

/// Half model (s13 != s23), theta0 = 30 deg, levels 0-2 (144 to 2304
/// facets, about 3 s): all three pair forces converge at second order, in the
/// exact engine's order F23 > F13 > F12.
#[test]
fn half_model_asymmetric_gaps_converge_to_the_exact_bridges() {
    let sc = scene([0.1, 0.05, 0.0], 30.0, Control::Volume(0.1));
    let ex = exact(&sc);
    let b = solve(&sc, 2, 0.0, false, &Settings::default()).unwrap();
    print(&b, &ex);
    assert_eq!(b.model, trimer::evolver::bridges::datafile::Model::Half);
    let errs = level_errors(&b, &ex);
    assert_second_order(&errs);
    assert!(errs[2][..3].iter().all(|e| *e < 4e-3) && errs[2][3] < 1e-2, "{errs:?}");
    let last = &b.levels[2].pairs;
    assert!(last.f23.unwrap() > last.f13.unwrap() && last.f13.unwrap() > last.f12);
    assert!(last.residual < 1e-6 * last.f23.unwrap(), "{last:?}");
}

/// Pressure control at the exact ensemble's pressure (V = 0.1 there):
/// every level is at that pressure, and the total volume and the forces
/// converge at second order to the exact ones.
#[test]
fn pressure_control_finds_the_exact_ensemble() {
    let at_v = exact(&scene([0.1, 0.05, 0.05], 5.0, Control::Volume(0.1)));
    let sc = scene([0.1, 0.05, 0.05], 5.0, Control::Pressure(at_v.pressure));
    let b = solve(&sc, 2, 0.0, false, &Settings::default()).unwrap();
    print(&b, &at_v);
    assert!(b.levels.iter().all(|l| l.pressure == at_v.pressure));
    let verr: Vec<f64> = b.levels.iter().map(|l| rel(l.volume, 0.1)).collect();
    let ferr: Vec<f64> = b.levels.iter().map(|l| rel(l.pairs.f13.unwrap(), at_v.f13.unwrap())).collect();
    eprintln!("volume errors {verr:?}, F13 errors {ferr:?}");
    for w in [&verr, &ferr] {
        assert!(w[0] / w[1] > 3.0 && w[1] / w[2] > 3.0, "{w:?}");
    }
    assert!(verr[2] < 2e-2 && ferr[2] < 5e-3, "{verr:?} {ferr:?}");
}

/// Hard cases at theta0 = 0 with 1e-3 of liquid per bridge. Touching beads
/// (s = 0): a stable ensemble, which the levels approach within their
/// claimed error. Gaps 0.1, 0.05, 0.05: the exact engine finds no stable
/// ensemble (bridge 12 is sucked up); the minimizer follows the instability
/// and ends with a typed termination naming the drained bridge, not a number.
#[test]
fn small_volume_at_zero_contact_angle_converges_or_names_the_instability() {
    let sc = scene([0.0, 0.0, 0.0], 0.0, Control::Volume(0.003));
    let ex = exact(&sc);
    let b = solve(&sc, 2, 0.0, false, &Settings::default()).unwrap();
    print(&b, &ex);
    assert_eq!(b.termination, Termination::MaxRefinements);
    let errs = level_errors(&b, &ex);
    assert_second_order(&errs);
    for (est, x) in [(b.estimates.f12, ex.f12), (b.estimates.f13.unwrap(), ex.f13.unwrap())] {
        assert!((est.value - x).abs() <= est.error && est.error < 5e-3 * x, "{est:?} vs {x}");
    }
    let unstable = scene([0.1, 0.05, 0.05], 0.0, Control::Volume(0.003));
    assert!(matches!(trimer::axisym::bridges::solve_scene(&unstable, Branch::Stable), Err(trimer::TrimerError::VolumeExchange { bridge: 0, .. })));
    let b = solve(&unstable, 2, 0.0, false, &Settings::default()).unwrap();
    match &b.termination {
        Termination::NotConverged { issues, .. } => assert!(issues.iter().any(|i| i.contains("bridge 12")), "{issues:?}"),
        t => panic!("expected NotConverged naming bridge 12, got {t:?}"),
    }
}

/// `trimer solve --engine rust --morphology bridges`: the evolver engine's
/// contract (F12, F13, F23, gaps, model) with the rust details, read back
/// typed; the trimer is refused by name.
#[test]
fn cli_solve_engine_rust_bridges() {
    let bin = env!("CARGO_BIN_EXE_trimer");
    let args = ["solve", "--engine", "rust", "--morphology", "bridges", "--gaps", "0.1,0.05,0.05", "--volume", "0.1", "--max-refinements", "2", "--json"];
    let out = std::process::Command::new(bin).args(args).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((j["engine"].as_str(), j["morphology"].as_str(), j["model"].as_str()), (Some("rust"), Some("bridges"), Some("quarter")));
    // levels 0-2 meet the default --tol 1e-3 under the calibrated bar
    assert_eq!(j["termination"], "tolerance_reached");
    let sol: Solution = serde_json::from_slice(&out.stdout).unwrap();
    let d = sol.details.rust_bridges().expect("rust three-bridge details");
    assert_eq!((d.levels.len(), sol.gaps.len()), (3, 3));
    let ex = exact(&scene([0.1, 0.05, 0.05], 5.0, Control::Volume(0.1)));
    assert!(rel(sol.f13.unwrap(), ex.f13.unwrap()) < 6e-3 && rel(sol.f12, ex.f12) < 6e-3, "{} {:?}", sol.f12, sol.f13);
    // and cover the exact forces
    let bars = (j["errors"]["F12"].as_f64().unwrap(), j["errors"]["F13"].as_f64().unwrap());
    assert!(rel(sol.f12, ex.f12) <= bars.0 && rel(sol.f13.unwrap(), ex.f13.unwrap()) <= bars.1, "{} {:?} {bars:?}", sol.f12, sol.f13);
    assert!(rel(d.bridge_volumes.iter().sum(), 0.1) < 1e-9);
    // the chimera is evolver's only (the rust trimer and dimer start from an evolver dump)
    let chimera = std::process::Command::new(bin).args(["solve", "--engine", "rust", "--morphology", "chimera", "--gaps", "0.1,0,0", "--volume", "0.23"]).output().unwrap();
    assert_eq!(chimera.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&chimera.stderr).contains("chimera"));
}

/// Level 3 (4608 facets quarter, 9216 half): every pair force within 1e-4 of
/// the exact engine and within its own claimed error, at two contact angles,
/// symmetric and asymmetric gaps, under both controls (at fixed P also the
/// volume, an output there: within 1e-4 and its claim). Newton (CG warm-up
/// of 30 iterations per level, then 5-6 Newton steps to |r|/|g| ~ 1e-12;
/// quarter scenes 1.0-1.3 s, half 2.3-2.4 s on a quiet machine, CG alone
/// took 170 s for the first five). Measured with the calibrated bars:
/// fixed V force errors 8e-7..1.0e-5 against claims 1.1e-4..2.6e-4; fixed P
/// (P = -6 and the exact ensemble's P of V = 0.1 at theta0 30, symmetric
/// and asymmetric) force errors 3.3e-6..9.5e-6 against claims
/// 2.3e-4..3.5e-4, volume errors 2.4e-5..5.4e-5 against 6.1e-4..7.2e-4.
#[test]
fn rust_bridges_match_the_exact_engine_within_1e4_and_their_error() {
    let at_v = |g: [f64; 3], theta: f64| scene(g, theta, Control::Pressure(exact(&scene(g, theta, Control::Volume(0.1))).pressure));
    let cases = [
        scene([0.1, 0.05, 0.05], 5.0, Control::Volume(0.1)),
        scene([0.1, 0.05, 0.05], 30.0, Control::Volume(0.1)),
        scene([0.1, 0.05, 0.0], 5.0, Control::Volume(0.1)),
        scene([0.1, 0.05, 0.0], 30.0, Control::Volume(0.1)),
        scene([0.1, 0.05, 0.05], 5.0, Control::Pressure(-6.0)),
        at_v([0.1, 0.05, 0.05], 30.0),
        at_v([0.1, 0.05, 0.0], 30.0),
    ];
    for sc in cases {
        let ex = exact(&sc);
        let t = std::time::Instant::now();
        let b = solve(&sc, 3, 1e-4, false, &Settings::default()).unwrap();
        print(&b, &ex);
        let e = &b.estimates;
        for (name, est, x) in [("F12", e.f12, ex.f12), ("F13", e.f13.unwrap(), ex.f13.unwrap()), ("F23", e.f23.unwrap(), ex.f23.unwrap())] {
            eprintln!("{name}: {:.8} error {:.1e}, claimed {:.1e} ({:?})", est.value, rel(est.value, x), est.error / x, est.method);
            assert!(rel(est.value, x) < 1e-4, "{name} {est:?} vs {x}");
            assert!((est.value - x).abs() <= est.error, "{name} {est:?} vs {x}");
        }
        if let Control::Pressure(p) = sc.control {
            assert!(b.levels.iter().all(|l| l.pressure == p));
            let v = e.volume.expect("sampled");
            eprintln!("V: {:.8} error {:.1e}, claimed {:.1e} ({:?})", v.value, rel(v.value, ex.volume), v.error / ex.volume, v.method);
            assert!(rel(v.value, ex.volume) < 1e-4 && (v.value - ex.volume).abs() <= v.error, "V {v:?} vs {}", ex.volume);
        }
        eprintln!("{:?} in {:.1} s", b.termination, t.elapsed().as_secs_f64());
        // level 3 is the cap: it meets 1e-4 per pair, or the cap is the reason
        let worst = [e.f12, e.f13.unwrap(), e.f23.unwrap()].iter().map(|f| f.error / f.value.abs()).fold(0.0, f64::max);
        match b.termination {
            Termination::ToleranceReached => assert!(worst <= 1e-4, "{worst}"),
            Termination::MaxRefinements => assert!(worst > 1e-4, "{worst}"),
            ref t => panic!("{t:?}"),
        }
    }
}

/// Level 4 (18432 facets quarter, 36864 half) with Newton: every level at
/// |r|/|g| <= 1e-10, and every pair force's estimate within its claimed
/// error of the exact engine (the claims must cover the actual error at the
/// finest level too), symmetric and asymmetric gaps. Ignored (35 s
/// measured: quarter 17.4 s, half 17.9 s, level 4 alone 13-16 s); errors
/// 2.6e-8..2.7e-7, claims 1.4e-7..1.4e-6.
#[test]
#[ignore]
fn rust_bridges_level_4_claims_cover_the_exact_error() {
    for sc in [scene([0.1, 0.05, 0.05], 5.0, Control::Volume(0.1)), scene([0.1, 0.05, 0.0], 30.0, Control::Volume(0.1))] {
        let ex = exact(&sc);
        let t = std::time::Instant::now();
        let b = solve(&sc, 4, 0.0, false, &Settings::default()).unwrap();
        print(&b, &ex);
        assert!(b.levels.iter().all(|l| l.relative_residual <= 1e-10), "{:?}", b.levels.iter().map(|l| l.relative_residual).collect::<Vec<_>>());
        let e = &b.estimates;
        for (name, est, x) in [("F12", e.f12, ex.f12), ("F13", e.f13.unwrap(), ex.f13.unwrap()), ("F23", e.f23.unwrap(), ex.f23.unwrap())] {
            eprintln!("{name}: {:.9} error {:.1e}, claimed {:.1e} ({:?})", est.value, rel(est.value, x), est.error / x, est.method);
            assert!((est.value - x).abs() <= est.error, "{name} {est:?} vs {x}");
            assert!(rel(est.value, x) < 1e-5, "{name} {est:?} vs {x}");
        }
        eprintln!("{} levels in {:.1} s", b.levels.len(), t.elapsed().as_secs_f64());
    }
}

/// At fixed P bridge 23 at gap 0.15, theta0 20 and the pressure of the
/// exact ensemble at V = 0.15 lies near its pressure fold, where the
/// toroidal start cannot reach P. It used to fail as "no toroidal start
/// bridge ... (beyond rupture?)" although the bridge exists; now the scene
/// is refused before any work, naming the gap and the volume to solve at.
#[test]
fn a_bridge_the_start_cannot_reach_at_fixed_pressure_is_refused_naming_the_volume() {
    let at_v = exact(&scene([0.1, 0.05, 0.15], 20.0, Control::Volume(0.15)));
    let sc = scene([0.1, 0.05, 0.15], 20.0, Control::Pressure(at_v.pressure));
    match solve(&sc, 2, 0.0, false, &Settings::default()) {
        Err(e @ trimer::TrimerError::Unsupported { .. }) => {
            let m = e.to_string();
            assert!(m.contains("gap 0.15:") && m.contains("V = 0.150000"), "{m}");
        }
        other => panic!("expected a refusal, got {:?}", other.map(|b| b.termination)),
    }
}
