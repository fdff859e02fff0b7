//! Stability probes on real evolver bridges (two beads, theta0 = 5 deg, gap
//! s = 0.1), checked against the exact axisymmetric engine's prediction of
//! the Hessian index in each ensemble (`axisym_predicted_index`: from the signs
//! of dV/dr_n and dP/dV along the exact family), plus replays of recorded
//! probe logs (no evolver needed) and the mirror-symmetry caveat (1/8 model
//! against the full surface).
//!
//! Exact family at s = 0.1, theta0 = 5 deg: volume fold (rupture) at
//! V = 0.00093, pressure fold (dP/dV = 0) at V = 0.0061. V = 0.05 is stable in
//! both ensembles; V = 0.003 is stable at fixed V and unstable at fixed P.

use std::path::PathBuf;
use std::time::Duration;

use trimer::axisym::{solve_bridge, Branch};
use trimer::evolver::bridge::datafile::{datafile, script, BridgeModel, Resolution, ScriptSettings};
use trimer::evolver::runner::EvolverJob;
use trimer::evolver::stability::script_fragment;
use trimer::evolver::bridge::run_levels;
use trimer::evolver::EvolverOptions;
use trimer::evolver::runner::{EvolverRunner, Precision, ProcessRunner, ReplayRunner};
use trimer::evolver::stability::{axisym_predicted_index, parse, probe_dump, probe_job, Ensemble, NormalField, Probe, Stability};
use trimer::{Control, Scene, TrimerError};

const THETA: f64 = 5.0;
const GAP: f64 = 0.1;
const T: Duration = Duration::from_secs(120);

fn runner() -> ProcessRunner {
    ProcessRunner::locate(None, Precision::Double, None).expect("evolver is installed (apt-get install -y evolver-nox)")
}

fn data(case: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/stability").join(case)
}

/// Level dumps of a converged bridge (levels 0..=max), each converged.
fn converged_levels(control: Control, max: u32, full: bool) -> Vec<(u32, String)> {
    converged_levels_at(GAP, control, max, full)
}

fn converged_levels_at(gap: f64, control: Control, max: u32, full: bool) -> Vec<(u32, String)> {
    let scene = Scene::two_beads(gap, THETA, control).unwrap();
    let opts = EvolverOptions { max_refinements: max, tol: 1e-12, full, ..Default::default() };
    let run = run_levels(&scene, &opts, &runner()).unwrap();
    let last = run.levels.last().unwrap();
    assert!(last.converged(), "{:?}", last.issues);
    run.levels.iter().filter(|l| l.converged()).map(|l| (l.level, l.dump.clone())).collect()
}

fn probe(control: Control, full: bool) -> Probe {
    let mut p = Probe::new(control, NormalField::Special, !full);
    p.also_pressure = true;
    p
}

fn exact_indices(v: f64) -> (usize, usize) {
    let b = solve_bridge(GAP, THETA.to_radians(), Control::Volume(v), Branch::Stable).unwrap();
    axisym_predicted_index(&b)
}

fn check(st: &Stability, ensemble: Ensemble, index: usize) {
    assert_eq!(st.ensemble, ensemble);
    assert_eq!(st.index, index, "{st:?}");
    assert_eq!(st.stable, index == 0, "{st:?}");
    assert_eq!(st.lowest_eigenvalue < 0.0, index > 0, "{st:?}");
    assert!(st.ritz_converged(), "{st:?}");
    assert!(st.eigenvalues.windows(2).all(|w| w[0] <= w[1]));
}

/// The exact engine's predictions that the evolver tests rely on.
#[test]
fn exact_family_predicts_the_indices() {
    assert_eq!(exact_indices(0.05), (0, 0));
    assert_eq!(exact_indices(0.003), (0, 1));
    // the small-neck partner of V = 0.003 has index 1 in both ensembles: past
    // the pressure minimum (r_n = 0.115) P rises as the neck thins, so beyond
    // the volume fold (r_n = 0.028), where V rises again, dP/dV > 0
    let u = solve_bridge(GAP, THETA.to_radians(), Control::Volume(0.003), Branch::Unstable).unwrap();
    assert_eq!(axisym_predicted_index(&u), (1, 1), "{u:?}");
    // pressure fold between 0.003 and 0.05
    assert!(exact_indices(0.01) == (0, 0) && exact_indices(0.005) == (0, 1));
}

/// (a) s = 0.1, V = 0.05, 5 deg, 1/8 model: stable at fixed V and, switched to
/// its own pressure, stable at fixed P, as the exact family predicts
/// (dP/dV = 55 > 0). Every level agrees, and the lowest eigenvalue
/// (L2 metric) settles with refinement.
#[test]
fn volume_controlled_bridge_is_stable_in_both_ensembles() {
    assert_eq!(exact_indices(0.05), (0, 0));
    let p = probe(Control::Volume(0.05), false);
    let r = runner();
    let mut lows = Vec::new();
    for (l, dump) in converged_levels(Control::Volume(0.05), 2, false).iter().filter(|(l, _)| *l >= 1) {
        let st = probe_dump(&r, &format!("probe_L{l}"), dump, &p, T).unwrap();
        check(&st[0], Ensemble::Volume, 0);
        check(&st[1], Ensemble::Pressure, 0);
        assert!(st[0].symmetric_modes_only);
        // one more degree of freedom without the volume constraint, and
        // interlacing: the constrained lowest is not below the free one
        assert_eq!(st[1].dof, st[0].dof + 1);
        assert!(st[1].lowest_eigenvalue <= st[0].lowest_eigenvalue + 1e-6 * st[0].lowest_eigenvalue.abs());
        lows.push((st[0].lowest_eigenvalue, st[1].lowest_eigenvalue));
    }
    let (a, b) = (lows[0], lows[1]);
    assert!(((a.0 - b.0) / b.0).abs() < 0.3 && ((a.1 - b.1) / b.1).abs() < 0.3, "{lows:?}");
}

/// (b) s = 0.1, V = 0.003: between the volume fold and the pressure fold. The
/// exact family predicts index 0 at fixed V and 1 at fixed P (dP/dV = -800).
/// Evolver agrees at levels 1-3, and the negative eigenvalue converges with
/// refinement (changes shrink). A bridge unstable at fixed P cannot be reached
/// by relaxing at fixed P (gradient descent leaves an unstable equilibrium),
/// so the state is converged at fixed V and probed in both ensembles.
#[test]
fn pressure_control_destabilises_a_small_bridge_that_is_stable_at_fixed_volume() {
    assert_eq!(exact_indices(0.003), (0, 1));
    let p = probe(Control::Volume(0.003), false);
    let r = runner();
    let mut neg = Vec::new();
    for (l, dump) in converged_levels(Control::Volume(0.003), 3, false).iter().filter(|(l, _)| *l >= 1) {
        let st = probe_dump(&r, &format!("probe_L{l}"), dump, &p, T).unwrap();
        check(&st[0], Ensemble::Volume, 0);
        check(&st[1], Ensemble::Pressure, 1);
        neg.push(st[1].lowest_eigenvalue);
    }
    assert_eq!(neg.len(), 3);
    let (d1, d2) = ((neg[1] - neg[0]).abs(), (neg[2] - neg[1]).abs());
    assert!(d2 < 0.05 * neg[2].abs() && d1 < 0.1 * neg[2].abs(), "{neg:?}");
}

/// Pressure control end to end: the bridge converged by the driver at fixed
/// P = -5 between touching beads (s = 0; the bridge driver's toroidal start
/// finds no pressure-controlled start at s = 0.1) is a minimum of E - P V,
/// index 0, as the exact family predicts (dP/dV > 0 there).
#[test]
fn bridge_converged_at_fixed_pressure_is_stable() {
    let ex = solve_bridge(0.0, THETA.to_radians(), Control::Pressure(-5.0), Branch::Stable).unwrap();
    assert_eq!(axisym_predicted_index(&ex), (0, 0), "{ex:?}");
    let ctl = Control::Pressure(-5.0);
    let levels = converged_levels_at(0.0, ctl, 2, false);
    let (l, dump) = levels.last().unwrap();
    assert_eq!(*l, 2);
    let p = probe(ctl, false);
    assert_eq!(p.blocks().len(), 1, "a pressure-ensemble state is probed once");
    let st = probe_dump(&runner(), "probe_p", dump, &p, T).unwrap();
    check(&st[0], Ensemble::Pressure, 0);
}

/// The mirror caveat: at V = 0.003 the full surface (no mirrors) and the 1/8
/// model agree on the symmetric unstable mode at fixed P (one negative
/// eigenvalue, same value), but the full model has lower, mirror-breaking
/// modes (a degenerate pair: the bridge moving off the line of centres in y or
/// z) that the 1/8 model cannot see: its lowest fixed-V eigenvalue is about 5x
/// higher than the full model's.
#[test]
fn eighth_model_sees_only_symmetric_modes() {
    let r = runner();
    let eighth = converged_levels(Control::Volume(0.003), 2, false);
    let full = converged_levels(Control::Volume(0.003), 2, true);
    let se = probe_dump(&r, "probe_eighth", &eighth.last().unwrap().1, &probe(Control::Volume(0.003), false), T).unwrap();
    let sf = probe_dump(&r, "probe_full", &full.last().unwrap().1, &probe(Control::Volume(0.003), true), T).unwrap();
    assert!(se[0].symmetric_modes_only && !sf[0].symmetric_modes_only);
    for st in [&se, &sf] {
        check(&st[0], Ensemble::Volume, 0);
        check(&st[1], Ensemble::Pressure, 1);
    }
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    // 1.9e-3 apart since the bridges start from the exact profile (#13):
    // the two models' meshes are different discretisations
    assert!(rel(se[1].lowest_eigenvalue, sf[1].lowest_eigenvalue) < 3e-3, "{se:?}\n{sf:?}");
    // the full model's lowest fixed-V modes: a degenerate pair far below the
    // lowest symmetric one
    let (f0, f1) = (sf[0].eigenvalues[0], sf[0].eigenvalues[1]);
    assert!(rel(f0, f1) < 1e-6, "{sf:?}");
    assert!(f0 < 0.5 * se[0].lowest_eigenvalue, "{se:?}\n{sf:?}");
    assert!(sf[0].dof > 6 * se[0].dof);
}

/// Across the pressure fold the fixed-P index flips where the exact family's
/// dP/dV changes sign, and the zero crossing of evolver's lowest fixed-P
/// eigenvalue (linear interpolation between V = 0.005 and 0.006, level 3, 1/8
/// model) lands on the exact fold V = 0.005860 to within 3% (measured: 0.00576;
/// 0.00579 at level 4).
#[test]
#[ignore]
fn pressure_index_flips_at_the_exact_pressure_fold() {
    let th = THETA.to_radians();
    let (mut lo, mut hi) = (0.004, 0.009);
    for _ in 0..40 {
        let m = 0.5 * (lo + hi);
        let b = solve_bridge(GAP, th, Control::Volume(m), Branch::Stable).unwrap();
        if b.dpressure_dvolume() < 0.0 { lo = m } else { hi = m }
    }
    let fold = 0.5 * (lo + hi);
    assert!((fold - 0.00586).abs() < 1e-5, "{fold}");
    let r = runner();
    let mut low = Vec::new();
    for v in [0.002, 0.004, 0.005, 0.006, 0.009, 0.02] {
        let (iv, ip) = exact_indices(v);
        let levels = converged_levels(Control::Volume(v), 3, false);
        let st = probe_dump(&r, "probe", &levels.last().unwrap().1, &probe(Control::Volume(v), false), T).unwrap();
        eprintln!("V {v}: exact ({iv}, {ip}); evolver ({}, {}) lowest {:.6} / {:.6}", st[0].index, st[1].index, st[0].lowest_eigenvalue, st[1].lowest_eigenvalue);
        check(&st[0], Ensemble::Volume, iv);
        check(&st[1], Ensemble::Pressure, ip);
        low.push((v, st[1].lowest_eigenvalue));
    }
    let ((v0, l0), (v1, l1)) = (low[2], low[3]);
    let crossing = v0 + (v1 - v0) * (-l0) / (l1 - l0);
    eprintln!("fixed-P eigenvalue crosses zero at V = {crossing:.6}, exact fold {fold:.6}");
    assert!(((crossing - fold) / fold).abs() < 0.03, "{crossing} vs {fold}");
}

/// The fragment appended to the bridge generator's own script (after the last
/// level's dump, before `quit 0`: how a driver wires it in) gives the same
/// eigenvalues as probing the dumped state in a separate run, and leaves the
/// body at its volume (the pressure probe is switched back).
#[test]
fn fragment_in_the_relaxation_run_matches_a_probe_of_its_dump() {
    let ctl = Control::Volume(0.003);
    let scene = Scene::two_beads(GAP, THETA, ctl).unwrap();
    let df = datafile(&scene, BridgeModel::Eighth, Resolution::default(), THETA).unwrap();
    let settings = ScriptSettings::new(THETA, BridgeModel::Eighth, vec![0, 1, 2]);
    let mut p = probe(ctl, false);
    p.prefix = "L2_".into();
    let base = script(&settings).unwrap();
    let at = base.rfind("printf \"TRIMER done 1").unwrap();
    let tail = "printf \"TRIMER after_volume %.17g\\n\", 8*body[1].volume;\n";
    let text = format!("{}{}{tail}{}", &base[..at], script_fragment(&p).unwrap(), &base[at..]);
    let job = EvolverJob { name: "bridge_probe".into(), datafile: df.text, script: text, outputs: vec![settings.dump_name(2)], timeout: T };
    let r = runner();
    let run = r.run(&job).unwrap();
    let in_run = parse(&run.log, &p).unwrap();
    let res = trimer::evolver::dump::parse_results(&run.log).unwrap();
    assert!((res.get("after_volume").unwrap() - 0.003).abs() < 1e-12);
    assert_eq!(res.get("gcap_2").unwrap(), 0.0);
    let mut q = p.clone();
    q.prefix.clear();
    let from_dump = probe_dump(&r, "probe_dump", run.file(&settings.dump_name(2)).unwrap(), &q, T).unwrap();
    for (a, b) in in_run.iter().zip(&from_dump) {
        assert_eq!((a.ensemble, a.index, a.dof), (b.ensemble, b.index, b.dof));
        for (x, y) in a.eigenvalues.iter().zip(&b.eigenvalues) {
            assert!(((x - y) / y).abs() < 1e-6, "{a:?}\n{b:?}");
        }
    }
    check(&in_run[1], Ensemble::Pressure, 1);
}

/// The reference trimer (V = 0.2, s12 = 0.1, 5 deg; the three-bead driver's
/// quarter model, level 1, 6144 facets of the quarter) is stable against
/// symmetric perturbations at fixed V and at fixed P (about 30 s). The half
/// model, which would add the modes that break x = 0, fails in the three-bead
/// driver at the time of writing (evolver ERROR 2552 in hessian setup).
#[test]
#[ignore]
fn quarter_trimer_reference_is_stable_for_symmetric_modes() {
    use trimer::evolver::trimer::{run_levels as run_three, ThreeSettings};
    use trimer::{Gaps3, Morphology};
    let ctl = Control::Volume(0.2);
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, THETA, ctl, Morphology::Trimer).unwrap();
    let set = ThreeSettings { levels: 1, eigen: false, ..ThreeSettings::default() };
    let r = runner();
    let run = run_three(&scene, &EvolverOptions::default(), &set, &r).unwrap();
    let last = run.levels.last().unwrap();
    assert!(last.issues.is_empty() && last.analysis.morphology == Morphology::Trimer, "{:?}", last.issues);
    let st = probe_dump(&r, "probe_trimer", &last.dump, &probe(ctl, false), T).unwrap();
    eprintln!("{st:?}");
    check(&st[0], Ensemble::Volume, 0);
    check(&st[1], Ensemble::Pressure, 0);
}

/// Replays of recorded probe logs (recorded by `record_fixtures`): the parser
/// on evolver 2.70's real output, no evolver needed.
#[test]
fn recorded_probes_replay() {
    let cases = [("eighth_v0.05_L2", Control::Volume(0.05), false, (0, 0)), ("eighth_v0.003_L3", Control::Volume(0.003), false, (0, 1)), ("full_v0.003_L2", Control::Volume(0.003), true, (0, 1)), ("trimer_quarter_v0.2_L1", Control::Volume(0.2), false, (0, 0))];
    for (case, ctl, full, (iv, ip)) in cases {
        let rr = ReplayRunner::new(data(case)).unwrap();
        let st = probe_dump(&rr, "probe", "", &probe(ctl, full), T).unwrap();
        check(&st[0], Ensemble::Volume, iv);
        check(&st[1], Ensemble::Pressure, ip);
        assert_eq!(st[0].symmetric_modes_only, !full);
        assert!(st[0].linear_metric && st[0].shift < st[0].lowest_eigenvalue);
        assert!(st[0].ritz_iterations.is_some());
    }
}

/// A log where evolver stopped before the probe, or where the pressure block
/// is missing, is a Parse error that says so; a tampered inertia line that
/// contradicts ritz is NotConverged.
#[test]
fn missing_or_inconsistent_probe_output_is_an_error() {
    let p = probe(Control::Volume(0.003), false);
    let e = parse("Enter command: g 5\n  5. area: 1 energy: 1\n", &p).unwrap_err();
    assert!(matches!(e, TrimerError::Parse { .. }) && e.to_string().contains("did not run"), "{e}");
    let log = std::fs::read_to_string(data("eighth_v0.003_L3/probe/probe.log")).unwrap();
    let cut = &log[..log.find("TRIMER pressure_stability_ensemble").unwrap()];
    let e = parse(cut, &p).unwrap_err();
    assert!(e.to_string().contains("pressure_stability_ensemble"), "{e}");
    let cut = &log[..log.find("TRIMER pressure_eigenvalues").unwrap()];
    let e = parse(cut, &p).unwrap_err();
    assert!(e.to_string().contains("eigenvalues"), "{e}");
    let tampered = log.replace("TRIMER pressure_hessian_index 1", "TRIMER pressure_hessian_index 0");
    let e = parse(&tampered, &p).unwrap_err();
    assert!(matches!(e, TrimerError::NotConverged { .. }), "{e}");
    let mut bad = p.clone();
    bad.count = 0;
    assert!(probe_job("x", "", &bad, T).unwrap_err().to_string().contains("count"));
}

/// Re-records the replay fixtures (needs evolver; writes tests/data/stability).
#[test]
#[ignore]
fn record_fixtures() {
    let r = runner();
    for (case, v, full, level) in [("eighth_v0.05_L2", 0.05, false, 2), ("eighth_v0.003_L3", 0.003, false, 3), ("full_v0.003_L2", 0.003, true, 2)] {
        let levels = converged_levels(Control::Volume(v), level, full);
        let (l, dump) = levels.last().unwrap();
        assert_eq!(*l, level);
        let run = r.run(&probe_job("probe", dump, &probe(Control::Volume(v), full), T).unwrap()).unwrap();
        let dir = data(case).join("probe");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("probe.log"), &run.log).unwrap();
        std::fs::write(data(case).join("VERSION"), r.version().unwrap_or_default()).unwrap();
    }
}
