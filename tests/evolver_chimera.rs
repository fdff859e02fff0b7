//! The chimera in Surface Evolver (paper III.A): a dimer plus a separate
//! bridge across the gap 12, one liquid body. Real runs (ignored) and replays
//! of recorded runs (default suite) of a metastable chimera and a decay.

use std::path::PathBuf;

use trimer::axisym::{solve_bridge, Branch};
use trimer::evolver::chimera::datafile::ChimeraSettings;
use trimer::evolver::chimera::{chimera_flow, ChimeraFlow, ChimeraOutcome, NECK_CLOSED};
use trimer::evolver::EvolverOptions;
use trimer::evolver::runner::{EvolverRunner, Precision, ProcessRunner, ReplayRunner};
use trimer::{Control, Gaps3, Morphology, Scene};
use trimer::solution::details::ChimeraLevel;

fn scene(s12: f64, v: f64) -> Scene {
    Scene::three_beads(Gaps3 { s12, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v), Morphology::Chimera).unwrap()
}

/// A recorded scene: gaps (s12, 0, 0), the volume V of the continuation and
/// first flow, then volume steps (V_k, blocks), and what the last leg ends
/// in, measured (README, chimera section).
struct Case {
    name: &'static str,
    s12: f64,
    v: f64,
    steps: &'static [(f64, u32)],
    expect: ChimeraOutcome,
}

/// The metastable chimera at s12 = 0.1, V = 0.23, and its decays: the
/// volume lowered to 0.20 (the dimer's neck closes onto bead 3:
/// de-coalescence) and raised to 0.25 (the components meet: towards a trimer).
const CASES: [Case; 3] = [
    Case { name: "s12_0.1_V0.23", s12: 0.1, v: 0.23, steps: &[], expect: ChimeraOutcome::Chimera },
    Case { name: "s12_0.1_V0.23_to_0.2", s12: 0.1, v: 0.23, steps: &[(0.2, 40)], expect: ChimeraOutcome::DeCoalesced },
    Case { name: "s12_0.1_V0.23_to_0.25", s12: 0.1, v: 0.23, steps: &[(0.25, 40)], expect: ChimeraOutcome::Merged },
];

fn dir(name: &str) -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/data/chimera/{name}"))
}

fn settings(c: &Case) -> ChimeraSettings {
    ChimeraSettings { volume_steps: c.steps.to_vec(), ..ChimeraSettings::default() }
}

fn check(flow: &ChimeraFlow, s12: f64, v: f64, expect: ChimeraOutcome) {
    let last = flow.track.last().unwrap();
    eprintln!(
        "s12 {s12} V {v}: {:?} P {:.5} E {:.6} d {:.4} V_dimer {:.5} V_gap {:.5} neck {:.4} sep {:.4} F12 {:.4} F13 {:.4} F23 {:.4} F12_gap {:.4} (vw {:.4}) stability {:?}",
        flow.outcome,
        flow.pressure.last().unwrap(),
        flow.energy.last().unwrap(),
        flow.d,
        flow.dimer_volume,
        flow.gap_volume,
        last.gap_neck_radius(),
        last.cap_separation,
        flow.analysis.vw_pairs.f12,
        flow.analysis.vw_pairs.f13.unwrap(),
        flow.analysis.vw_pairs.f23.unwrap(),
        flow.gap_f12,
        flow.gap_f12_virtual_work,
        flow.stability
    );
    assert_eq!(flow.outcome, expect, "track {:?}", flow.track);
    // One body: the two components' volumes (facets + caps of each piece,
    // computed from the dump) add up to evolver's body volume and to V.
    assert!((flow.volume - v).abs() < 1e-5 * v, "body volume {}", flow.volume);
    assert!((flow.dimer_volume + flow.gap_volume - flow.volume).abs() < 1e-9, "{} + {} vs {}", flow.dimer_volume, flow.gap_volume, flow.volume);
    assert!(flow.gap_volume > 0.0 && flow.dimer_volume > flow.gap_volume);
    // Mirror symmetry x = 0: F13 = F23.
    let (f13, f23) = (flow.analysis.vw_pairs.f13.unwrap(), flow.analysis.vw_pairs.f23.unwrap());
    assert!((f13 - f23).abs() < 1e-9 * f13.abs(), "F13 {f13} F23 {f23}");
    assert!(f13 > 0.0);
    // The gap bridge is a two-bead bridge at the common pressure: its volume and
    // F12 against the exact engine at that P (level-0 mesh). Not for a merger:
    // the state is still moving there.
    if expect != ChimeraOutcome::Merged {
        let p = *flow.pressure.last().unwrap();
        let exact = solve_bridge(s12, 5f64.to_radians(), Control::Pressure(p), Branch::Stable).unwrap();
        let (ev, ef) = ((flow.gap_volume - exact.volume) / exact.volume, (flow.gap_f12_virtual_work - exact.force) / exact.force);
        eprintln!("  exact gap bridge at P {p:.5}: V {:.5} F12 {:.5} neck {:.4}; rel. errors V {ev:.2e} F12(vw) {ef:.2e} F12(contact) {:.2e}", exact.volume, exact.force, exact.neck_radius, (flow.gap_f12 - exact.force) / exact.force);
        assert!(ev.abs() < 0.03 && ef.abs() < 0.012, "V {ev:e} F12 {ef:e}");
        assert!((last.gap_neck_radius() - exact.neck_radius).abs() < 0.02, "neck {} vs {}", last.gap_neck_radius(), exact.neck_radius);
    }
    match expect {
        ChimeraOutcome::Chimera => {
            // both necks open, index 0 for the symmetric modes
            assert!(flow.d > 10.0 * NECK_CLOSED, "d {}", flow.d);
            let st = flow.stability.as_ref().unwrap();
            assert_eq!(st.index, 0, "{st:?}");
            assert!(st.lowest_eigenvalue > 0.0 && st.symmetric_modes_only);
            assert!(flow.stable());
        }
        ChimeraOutcome::DeCoalesced => {
            assert!(flow.d < NECK_CLOSED, "d {}", flow.d);
            assert!(!flow.stable());
        }
        ChimeraOutcome::Merged => {
            // the contact lines on bead 2 crossed, or the dimer's meniscus reached the gap neck
            let last = flow.track.last().unwrap();
            assert!(flow.caps_overlap || last.seam_y <= last.gap_top_y + NECK_CLOSED, "{last:?}");
            assert!(!flow.stable());
        }
        _ => {}
    }
}

fn run_scenes(runner_for: impl Fn(&str) -> Box<dyn EvolverRunner>) {
    for c in &CASES {
        let flow = chimera_flow(&scene(c.s12, c.v), &EvolverOptions::default(), &settings(c), runner_for(c.name).as_ref()).unwrap();
        let v_end = c.steps.last().map(|s| s.0).unwrap_or(c.v);
        check(&flow, c.s12, v_end, c.expect);
    }
}

/// Real runs (about 170 s, 230 s, 230 s). With TRIMER_RECORD=1 they are kept under
/// tests/data/chimera/ for the replay test.
#[test]
#[ignore]
fn acceptance_chimera_and_decay() {
    let record = std::env::var_os("TRIMER_RECORD").is_some();
    run_scenes(|name| {
        let keep = record.then(|| dir(name));
        Box::new(ProcessRunner::locate(None, Precision::Double, keep).expect("evolver installed"))
    });
}

/// Replay of the recorded runs (default suite).
#[test]
fn chimera_replay() {
    run_scenes(|name| Box::new(ReplayRunner::new(dir(name)).unwrap()));
}

/// The recorded two-level solve of the reference chimera (s12 = 0.1, V = 0.23).
const SOLVE_DIR: &str = "s12_0.1_V0.23_solve";

/// Relative errors (V, F12 by virtual work) of a level's gap bridge against
/// the exact two-bead bridge at that level's pressure.
fn gap_errors(l: &ChimeraLevel, s12: f64) -> (f64, f64) {
    let p = l.pressure.unwrap();
    let exact = solve_bridge(s12, 5f64.to_radians(), Control::Pressure(p), Branch::Stable).unwrap();
    let ev = (l.volume_gap_bridge - exact.volume) / exact.volume;
    let ef = (l.f12_gap_virtual_work - exact.force) / exact.force;
    (ev, ef)
}

/// `solve --morphology chimera` (two levels) on the recorded reference
/// chimera: not converged (gradient flow); both levels stationary with open
/// necks and Hessian index 0 (quarter-symmetric modes); the volumes of the
/// two components add up to V; F13 = F23; the error estimate is the raw
/// level difference; and the gap bridge agrees better with the exact
/// two-bead bridge at the common pressure at level 1 than at level 0
/// (V and F12): a convergence check that can fail.
fn check_solve(sol: &trimer::Solution) {
    let (s12, v) = (CASES[0].s12, CASES[0].v);
    assert_eq!(sol.requested_morphology, Morphology::Chimera);
    assert!(!sol.converged);
    assert_eq!(sol.refinements, Some(1));
    assert_eq!(&serde_json::from_str::<trimer::Solution>(&trimer::report::json(sol)).unwrap(), sol, "the JSON reads back");
    let det = sol.details.chimera().expect("chimera details");
    let levels = &det.levels;
    assert_eq!(levels.len(), 2);
    assert_eq!(levels[0].facets, 2048);
    assert_eq!(levels[1].facets, 8192);
    for l in levels {
        eprintln!("{l:?}");
        // stationary, both necks open, caps apart (a chimera, or one whose contact lines nearly touch)
        assert!(matches!(l.chimera_outcome, ChimeraOutcome::Chimera | ChimeraOutcome::Touching), "{:?}", l.chimera_outcome);
        assert!(!l.caps_overlap_bead2);
        assert!(l.d > 10.0 * NECK_CLOSED && l.gap_neck_radius.unwrap() > 0.2);
        assert_eq!(l.probe.hessian_index, Some(0), "{l:?}");
        assert!(l.probe.lowest_eigenvalue.unwrap() > 0.0);
        let (vd, vg) = (l.volume_dimer, l.volume_gap_bridge);
        assert!((vd + vg - v).abs() < 1e-5 * v, "{vd} + {vg}");
        assert!((l.f13.unwrap() - l.f23.unwrap()).abs() < 1e-9);
    }
    // reported values are level 1's; the estimate is the raw level difference
    assert_eq!(sol.f12, levels[1].f12);
    let (d12, d13) = ((levels[1].f12 - levels[0].f12).abs(), (levels[1].f13.unwrap() - levels[0].f13.unwrap()).abs());
    assert!((sol.error_estimate - d12.max(d13) / sol.f12.abs().max(sol.f13.unwrap().abs())).abs() < 1e-12);
    assert!(det.energy_error.unwrap() > 0.0);
    // the gap bridge converges towards the exact bridge at the common pressure
    let (e0, e1) = (gap_errors(&levels[0], s12), gap_errors(&levels[1], s12));
    eprintln!("gap bridge vs exact: level 0 V {:.3e} F12 {:.3e}; level 1 V {:.3e} F12 {:.3e}", e0.0, e0.1, e1.0, e1.1);
    assert!(e1.0.abs() < e0.0.abs() && e1.1.abs() < e0.1.abs(), "{e0:?} -> {e1:?}");
}

/// The real two-level solve of the reference chimera (ignored; about 5 min
/// CPU). With TRIMER_RECORD=1 it is kept under tests/data/chimera/ for the replay.
#[test]
#[ignore]
fn acceptance_chimera_solve_two_levels() {
    let keep = std::env::var_os("TRIMER_RECORD").is_some().then(|| dir(SOLVE_DIR));
    let runner = ProcessRunner::locate(None, Precision::Double, keep).expect("evolver installed");
    // level 1 (8192 facets, 20 blocks, probe) can outlast the default 10 min on the loaded machine
    let opts = EvolverOptions { timeout: std::time::Duration::from_secs(1800), ..EvolverOptions::default() };
    let sol = trimer::evolver::solve(&scene(CASES[0].s12, CASES[0].v), &opts, &runner).unwrap();
    check_solve(&sol);
}

/// Replay of the recorded two-level solve (default suite).
#[test]
fn chimera_solve_replay() {
    let replay = ReplayRunner::new(dir(SOLVE_DIR)).unwrap();
    let sol = trimer::evolver::solve(&scene(CASES[0].s12, CASES[0].v), &EvolverOptions::default(), &replay).unwrap();
    check_solve(&sol);
}

/// Pressure control on the reference scene: the body at the fixed pressure
/// the volume run (level 0, V = 0.23) reported, starting from the exact
/// split's volume at that P (0.2242, not the answer), 60 blocks at that
/// volume, then 150 at fixed P (measured: the volume returns by a factor
/// of about 0.957 per block, 0.2242 -> 0.2290 in 40 blocks).
const PRESSURE_BLOCKS: u32 = 150;

fn pressure_run(volume_run: &ChimeraFlow, runner: &dyn EvolverRunner) -> ChimeraFlow {
    let p = *volume_run.pressure.last().unwrap();
    let mut sc = scene(CASES[0].s12, CASES[0].v);
    sc.control = Control::Pressure(p);
    let set = ChimeraSettings { pressure_leg: Some((p, PRESSURE_BLOCKS)), ..ChimeraSettings::default() };
    let opts = EvolverOptions { timeout: std::time::Duration::from_secs(1800), ..EvolverOptions::default() };
    chimera_flow(&sc, &opts, &set, runner).unwrap()
}

/// The pressure run gives back the volume run's V and forces (level 0)
/// within level 0's error (the recorded two-level differences), stays a
/// chimera and is of index 0 in the pressure ensemble.
fn check_pressure(pr: &ChimeraFlow, vr: &ChimeraFlow) {
    let solve = trimer::evolver::solve(&scene(CASES[0].s12, CASES[0].v), &EvolverOptions::default(), &ReplayRunner::new(dir(SOLVE_DIR)).unwrap()).unwrap();
    // the claimed force error of the level (largest level difference of F12, F13)
    let claim = solve.error_estimate * solve.f12.abs().max(solve.f13.unwrap().abs());
    let (e12, e13) = (claim, claim);
    let levels = &solve.details.chimera().expect("chimera details").levels;
    let e_v = levels[1].volume_gap_bridge - levels[0].volume_gap_bridge;
    let (a, b) = (&pr.analysis.vw_pairs, &vr.analysis.vw_pairs);
    eprintln!(
        "pressure run: {:?} V {:.5} (volume run {:.5}) F12 {:.5} ({:.5}, level error {e12:.2e}) F13 {:.5} ({:.5}, {e13:.2e}) V_gap {:.5} ({:.5}) stability {:?}",
        pr.outcome, pr.volume, vr.volume, a.f12, b.f12, a.f13.unwrap(), b.f13.unwrap(), pr.gap_volume, vr.gap_volume, pr.stability
    );
    assert_eq!(pr.outcome, ChimeraOutcome::Chimera);
    assert!((pr.volume - vr.volume).abs() < e_v.abs(), "V {} vs {} (level error {e_v:e})", pr.volume, vr.volume);
    assert!((a.f12 - b.f12).abs() < e12 && (a.f13.unwrap() - b.f13.unwrap()).abs() < e13);
    let st = pr.stability.as_ref().unwrap();
    assert_eq!(st.ensemble, trimer::evolver::stability::Ensemble::Pressure);
    assert_eq!(st.index, 0, "{st:?}");
}

/// Real pressure run (ignored, about 6 min). It FAILS: after 150 blocks at
/// fixed P the volume is 0.22937, not 0.23 (0.22901 after 40), F12 3.4594
/// against 3.4713 (claimed level error 3.8e-3), and the pressure-ensemble
/// index is 1 (lowest -1.21; 0 with 6.65 after 40 blocks). Its recording
/// (132 kB, replayed only by an ignored failing copy of this test) was
/// dropped in session 9 to keep tests/ small; chimera pressure control is
/// not offered (README: volume control only).
#[test]
#[ignore = "fails: the chimera's fixed-pressure flow does not give back the volume run's V (README); about 6 min"]
fn acceptance_chimera_pressure_control() {
    let vr = chimera_flow(&scene(CASES[0].s12, CASES[0].v), &EvolverOptions::default(), &settings(&CASES[0]), &ReplayRunner::new(dir(CASES[0].name)).unwrap()).unwrap();
    let runner = ProcessRunner::locate(None, Precision::Double, None).expect("evolver installed");
    check_pressure(&pressure_run(&vr, &runner), &vr);
}

/// The overlap test of the two wetted caps on bead 2, on the recorded
/// chimera's dump: apart as recorded; overlapping once the gap bridge's
/// contact vertices are turned 40 deg about bead 2's centre towards bead 3.
#[test]
fn caps_overlap_detects_crossed_contact_lines() {
    let (s12, v) = (CASES[0].s12, CASES[0].v);
    let text = trimer::evolver::runner::read_recorded(&dir(CASES[0].name).join("chimera_flow/chimera_flow.dmp")).unwrap();
    let sc = scene(s12, v);
    let model = trimer::evolver::chimera::datafile::ChimeraModel::new(&sc).unwrap();
    let mesh = trimer::evolver::dump::parse_dump(&text).unwrap();
    assert!(!trimer::evolver::chimera::caps_overlap(&mesh, &model).unwrap());
    let mut turned = mesh.clone();
    let c = sc.beads[1].center;
    let rot = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), -40f64.to_radians());
    for vtx in turned.vertices.iter_mut().filter(|v| v.constraints.contains(&trimer::evolver::chimera::datafile::CON_GAP_CAP)) {
        vtx.pos = c + rot * (vtx.pos - c);
    }
    assert!(trimer::evolver::chimera::caps_overlap(&turned, &model).unwrap());
}
