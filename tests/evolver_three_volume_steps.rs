//! The trimer below its anchor volume: the continuation goes to
//! `TRIMER_VOLUME_ANCHOR` (0.2), level 0 converges there, and Newton volume
//! steps at level 0 (`datafile::three::volume_step_procedures`: groom,
//! Newton, merge free vertices squeezed onto a bead into the receding
//! contact line, groom, Newton, check) take it to the target. The script
//! test needs no evolver; the default evolver test shows that the steps land
//! on the same state as the direct continuation where both work; the
//! ignored tests follow the branch far below the anchor.

use std::path::PathBuf;

use trimer::evolver::trimer::datafile::{GAP_STEP, VOLUME_STEP, VOLUME_STEP_REL, volume_step_targets};
use trimer::evolver::EvolverOptions;
use trimer::evolver::trimer::{TRIMER_VOLUME_ANCHOR, ThreeSettings, build_job, run_levels};
use trimer::evolver::runner::{Precision, ProcessRunner};
use trimer::{Control, Gaps3, Morphology, Scene};

fn scene(v: f64) -> Scene {
    Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v), Morphology::Trimer).unwrap()
}

fn runner() -> ProcessRunner {
    let keep = std::env::var_os("TRIMER_KEEP").map(PathBuf::from);
    ProcessRunner::locate(None, Precision::Double, keep).expect("evolver installed (apt-get install -y evolver-nox)")
}

/// Below the anchor the script continues to the anchor and then steps the
/// volume at level 0 in steps of at most `VOLUME_STEP`, ending on the target;
/// at or above it (and in pressure control) there are no steps.
#[test]
fn script_steps_the_volume_only_below_the_anchor() {
    let opts = EvolverOptions::default();
    let sc = scene(0.15);
    let job = build_job(&sc, &opts, &ThreeSettings::for_scene(&sc)).unwrap();
    let copies = job.model.kind.copies();
    let script = &job.script;
    assert!(script.contains("procedure squeeze()") && script.contains("procedure vstep(real vpart)"));
    let steps: Vec<f64> = script
        .lines()
        .filter_map(|l| l.strip_prefix("stage := ").filter(|r| r.contains("vstep(")))
        .map(|r| r.split("vstep(").nth(1).unwrap().trim_end_matches(");").parse::<f64>().unwrap() * copies)
        .collect();
    let mut prev = TRIMER_VOLUME_ANCHOR;
    for v in &steps {
        let dv = prev - v;
        assert!(dv > 0.0 && dv <= 1.1 * VOLUME_STEP.min(VOLUME_STEP_REL * prev), "step {prev} -> {v}");
        prev = *v;
    }
    assert!((steps.last().unwrap() - 0.15).abs() < 1e-15);
    // 0.2 -> 0.15 cannot be done in fewer steps than the rules allow
    assert!(steps.len() >= ((0.2f64 / 0.15).ln() / (1.0 / (1.0 - VOLUME_STEP_REL)).ln()).floor() as usize, "{steps:?}");
    let targets = volume_step_targets(TRIMER_VOLUME_ANCHOR, 0.15);
    assert_eq!(steps.len(), targets.len());
    assert!(steps.iter().zip(&targets).all(|(a, b)| (a - b).abs() < 1e-15), "{steps:?} {targets:?}");
    assert!(script.contains("procedure mirrorcheck()") && script.contains("TRIMER burst"));
    // The continuation's last stage aims at the anchor, not the target.
    let last_stage = script.lines().find(|l| l.starts_with("stage := 11;")).expect("stage 11");
    let t: f64 = last_stage.split("body[1].target := ").nth(1).unwrap().split(';').next().unwrap().parse().unwrap();
    assert!((t * copies - TRIMER_VOLUME_ANCHOR).abs() < 1e-12, "{last_stage}");
    // The squeeze leaves contact-line and mirror vertices alone.
    let sq = script.lines().find(|l| l.contains("foreach vertex vv where not on_constraint") && script.contains("sqb := 0")).unwrap();
    for c in ["not on_constraint 1", "not on_constraint 2", "not on_constraint 4", "not on_constraint 5"] {
        assert!(script.contains(c), "{sq}");
    }
    // At the anchor itself nothing is stepped; above the anchor's volume the
    // steps go up; in pressure control the continuation goes to the anchor's
    // volume and Newton volume steps (a secant in P) find the pressure, then
    // the body is switched to fixed pressure before level 0 converges.
    let at = build_job(&scene(0.2), &opts, &ThreeSettings::for_scene(&scene(0.2))).unwrap();
    assert!(!at.script.contains("vstep(") && !at.script.contains("bstep("));
    let mut pc = scene(0.2);
    pc.control = Control::Pressure(-6.9);
    let pj = build_job(&pc, &opts, &ThreeSettings::for_scene(&pc)).unwrap();
    let secant = pj.script.find("stage := 401 + pk; vstep(vnew);").expect("pressure steps");
    let fixed = pj.script.find("set body[1] pressure ptarget;").unwrap();
    let level0 = pj.script.find("level_out(); dump \"three_L0.dmp\"").unwrap();
    assert!(secant < fixed && fixed < level0);
    assert!(!pj.script.contains("stage := 100 + pk"), "the direct continuation's secant is not used");
    let up = build_job(&scene(0.22), &opts, &ThreeSettings::for_scene(&scene(0.22))).unwrap();
    assert_eq!(up.script.lines().filter(|l| l.contains("; vstep(")).count(), volume_step_targets(0.2, 0.22).len());
}

/// Another gap: the datafile is the anchor's (beads at s12 = 0.1), the
/// continuation and level 0 run there, then Newton bead steps of at most
/// `GAP_STEP` move the beads to the scene's gaps (bead 3 kept touching) and
/// their displacements add up to the scene's bead positions.
#[test]
fn script_moves_the_beads_from_the_anchor_gaps() {
    let sc = Scene::three_beads(Gaps3 { s12: 0.15, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.18), Morphology::Trimer).unwrap();
    let job = build_job(&sc, &EvolverOptions::default(), &ThreeSettings::for_scene(&sc)).unwrap();
    let param = |name: &str| -> f64 {
        let l = job.datafile.lines().find(|l| l.starts_with(&format!("PARAMETER {name} = "))).unwrap();
        l.rsplit(' ').next().unwrap().parse().unwrap()
    };
    let anchor = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap();
    assert!((param("b2x") - anchor.beads[1].center.x).abs() < 1e-15 && (param("b3y") - anchor.beads[2].center.y).abs() < 1e-15);
    let val = |l: &str, key: &str| -> f64 { l.split(&format!("{key} := ")).nth(1).unwrap().split(';').next().unwrap().parse().unwrap() };
    let steps: Vec<&str> = job.script.lines().filter(|l| l.ends_with("bstep();")).collect();
    assert_eq!(steps.len(), (0.05 / GAP_STEP).round() as usize);
    let (mut x2, mut y3) = (param("b2x"), param("b3y"));
    for l in &steps {
        assert!(val(l, "m2x") > 0.0 && val(l, "m2x") <= GAP_STEP / 2.0 * (1.0 + 1e-9), "{l}");
        assert!((val(l, "m1x") + val(l, "m2x")).abs() < 1e-15, "{l}");
        x2 += val(l, "m2x");
        y3 += val(l, "m3y");
    }
    assert!((x2 - sc.beads[1].center.x).abs() < 1e-14 && (y3 - sc.beads[2].center.y).abs() < 1e-14, "{x2} {y3}");
    // all three beads touching (gaps from the scene carry roundoff of either sign)
    let touching = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap();
    let j0 = build_job(&touching, &EvolverOptions::default(), &ThreeSettings::for_scene(&touching)).expect("s12 = 0 is a valid scene");
    assert_eq!(j0.script.lines().filter(|l| l.ends_with("bstep();")).count(), (0.1 / GAP_STEP).round() as usize);
    // volume first (at the anchor gaps), then the beads
    let first_b = job.script.find("bstep();").unwrap();
    let last_v = job.script.rfind("; vstep(").unwrap();
    assert!(last_v < first_b);
}

/// At V = 0.195 (one step from the anchor) both routes work: the direct
/// continuation to 0.195 and the continuation to 0.2 plus one Newton volume
/// step must reach the same level-0 equilibrium, up to the relaxation path.
/// Measured: the stepped state is the lower one (E -1.955335 against
/// -1.954182, 5.9e-4 relative; P 1.2e-3, F12 1.0e-3, F13 5.5e-4): the
/// direct continuation's end still creeps (level 0 runs one convergence
/// cycle). A wrong step (wrong target, or an off-equilibrium state) would
/// miss by the change over 0.005 in V: 1.5e-2 in E, 1e-2 in F12. About 40 s.
#[test]
fn volume_step_lands_on_the_direct_continuation_state() {
    let sc = scene(0.195);
    let opts = EvolverOptions::default();
    let r = runner();
    let base = ThreeSettings { levels: 0, eigen: false, ..ThreeSettings::for_scene(&sc) };
    let stepped = run_levels(&sc, &opts, &base, &r).expect("stepped run");
    let direct = run_levels(&sc, &opts, &ThreeSettings { anchor: None, ..base.clone() }, &r).expect("direct run");
    assert!(stepped.stages.len() > direct.stages.len(), "the stepped run records its volume step as a stage");
    let (a, b) = (&stepped.levels[0], &direct.levels[0]);
    // (level 0 runs one convergence cycle and may report its tangential
    // creep as an issue; that creep is what the tolerances below allow)
    assert!((a.volume - 0.195).abs() < 1e-9 && (b.volume - 0.195).abs() < 1e-9);
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
    eprintln!(
        "stepped E {} P {} F12 {} F13 {}; direct E {} P {} F12 {} F13 {}",
        a.energy,
        a.pressure,
        a.analysis.vw_pairs.f12,
        a.analysis.vw_pairs.f13.unwrap(),
        b.energy,
        b.pressure,
        b.analysis.vw_pairs.f12,
        b.analysis.vw_pairs.f13.unwrap()
    );
    assert!(a.energy <= b.energy + 1e-5, "the Newton-stepped state must not be above the direct one: E {} vs {}", a.energy, b.energy);
    assert!(rel(a.energy, b.energy) < 1.5e-3, "E {} vs {}", a.energy, b.energy);
    assert!(rel(a.pressure, b.pressure) < 3e-3, "P {} vs {}", a.pressure, b.pressure);
    assert!(rel(a.analysis.vw_pairs.f12, b.analysis.vw_pairs.f12) < 3e-3);
    assert!(rel(a.analysis.vw_pairs.f13.unwrap(), b.analysis.vw_pairs.f13.unwrap()) < 3e-3);
    assert_eq!(a.analysis.morphology, Morphology::Trimer);
}

/// Far below the anchor: V = 0.15 at levels 0-1 (where the direct
/// continuation ended off equilibrium and both level-0 attempts failed).
/// The trimer must converge, stay a trimer with a thinner lamella than at
/// 0.2 (h 0.36 there), keep F13 near 2 pi cos(theta0) (the paper: about 6)
/// and be stable at fixed V. About 80 s.
#[test]
#[ignore]
fn trimer_far_below_the_anchor_converges() {
    let sc = scene(0.15);
    let opts = EvolverOptions { max_refinements: 1, ..EvolverOptions::default() };
    let sol = trimer::evolver::solve(&sc, &opts, &runner()).expect("V = 0.15 solves");
    eprintln!("{}", serde_json::to_string(&sol).unwrap());
    assert_eq!(sol.morphology, Morphology::Trimer);
    assert!(sol.converged, "{sol:?}");
    let (f12, f13) = (sol.f12, sol.f13.unwrap());
    assert!((5.9..6.3).contains(&f13), "F13 {f13}");
    assert!((3.3..3.9).contains(&f12), "F12 {f12} (3.90 at V = 0.2)");
    assert!(sol.error_estimate < 2e-3, "claim {}", sol.error_estimate);
    let h = sol.details.trimer().and_then(|d| d.h).unwrap();
    assert!(h > 0.0 && h < 0.3, "h {h}");
    assert_eq!(sol.details.stable(), Some(true), "{:?}", sol.details.stability());
}

/// The recorded run at V = 0.09 (below the branch's end): the volume steps
/// from the anchor follow the trimer down to V = 0.0947 (P = -8.27)
/// and at V = 0.0928 the lamella's free vertices pass through the mirror
/// plane z = 0 (the upper and lower menisci in the throat met: the paper's
/// burst, h -> 0). The result is a typed `Burst` carrying the volumes that
/// bracket it, not a number and not a retry. The
/// recording's script is what the generator writes today (else re-record:
/// `trimer solve --gaps 0.1,0,0 --volume 0.09 --max-refinements 1 --keep DIR`,
/// about 3 min CPU).
#[test]
fn burst_below_the_branch_end_is_a_typed_burst() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_burst_V0.09");
    let sc = scene(0.09);
    let set = ThreeSettings { levels: 1, ..ThreeSettings::for_scene(&sc) };
    let recorded = trimer::evolver::runner::read_recorded(&dir.join("three/three.cmd")).unwrap();
    let job = build_job(&sc, &EvolverOptions::default(), &ThreeSettings { levels: 0, eigen: false, ..set.clone() }).unwrap();
    assert_eq!(job.script, recorded, "the recording is stale: re-record it");
    let runner = trimer::evolver::runner::ReplayRunner::new(&dir).unwrap();
    match run_levels(&sc, &EvolverOptions::default(), &set, &runner) {
        Err(e @ trimer::error::TrimerError::Burst { plane: trimer::error::MirrorPlane::Throat, volume_burst, held: Some(held), .. }) => {
            assert!((volume_burst - 0.09282).abs() < 5e-6 && (held.volume - 0.09471).abs() < 5e-6 && (held.pressure + 8.27).abs() < 5e-3, "{e}");
            assert!(e.to_string().contains("lamella closed"), "the message says what burst: {e}");
        }
        Ok(_) => panic!("a burst must not give a number"),
        Err(e) => panic!("expected a burst of the throat lamella after a step that held, got {e}"),
    }
}

/// Three touching beads (s12 = 0, V = 0.2) are an equilateral triangle: by
/// symmetry F12 = F13 = F23. The quarter model treats the pair 12 (across
/// the mirror x = 0) and the pairs 13, 23 (on the mirror x = 0) differently,
/// and the scene is reached by 40 Newton gap steps from the anchor, so
/// F12 = F13 is an independent check of the steps, the reassembly over the
/// mirrors and the extrapolation. Measured: F12 5.96098, F13 5.96145
/// (8e-5 relative; claimed 6.6e-4), stable (lowest 32.4). About 200 s CPU.
#[test]
#[ignore]
fn touching_trimer_has_equal_pair_forces() {
    let sc = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap();
    let opts = EvolverOptions { max_refinements: 1, timeout: std::time::Duration::from_secs(2400), ..EvolverOptions::default() };
    let sol = trimer::evolver::solve(&sc, &opts, &runner()).expect("s12 = 0 solves");
    eprintln!("{}", serde_json::to_string(&sol).unwrap());
    assert_eq!(sol.morphology, Morphology::Trimer);
    let (f12, f13, f23) = (sol.f12, sol.f13.unwrap(), sol.f23.unwrap());
    let claim = sol.error_estimate * f12.abs().max(f13.abs());
    assert!((f12 - f13).abs() <= claim, "F12 {f12} F13 {f13} claim {claim}");
    assert!((f13 - f23).abs() < 1e-9 * f13);
    assert!((5.5..6.3).contains(&f13), "F13 {f13}");
}

/// Pressure control away from the anchor: the scene at the P that the
/// volume run at V = 0.15 reported must give back that V and the same
/// forces (the paper: the forces are the same in both ensembles), within
/// the two runs' claims. Both are reached from the anchor, the pressure run
/// by Newton volume steps along the branch (a secant in P). About 5 min.
#[test]
#[ignore]
fn pressure_control_away_from_the_anchor_gives_back_volume_and_forces() {
    let opts = EvolverOptions { max_refinements: 1, timeout: std::time::Duration::from_secs(2400), ..EvolverOptions::default() };
    let r = runner();
    let vsol = trimer::evolver::solve(&scene(0.15), &opts, &r).expect("volume run");
    let mut ps = scene(0.15);
    ps.control = Control::Pressure(vsol.pressure);
    let psol = trimer::evolver::solve(&ps, &opts, &r).expect("pressure run");
    eprintln!("V: {}\nP: {}", serde_json::to_string(&vsol).unwrap(), serde_json::to_string(&psol).unwrap());
    assert_eq!(psol.morphology, Morphology::Trimer);
    assert!((psol.volume - 0.15).abs() < 1e-3 * 0.15, "V {} back for P {}", psol.volume, vsol.pressure);
    let claim = |s: &trimer::Solution| s.error_estimate * s.f12.abs().max(s.f13.unwrap().abs());
    let tol = claim(&vsol) + claim(&psol);
    assert!((psol.f12 - vsol.f12).abs() <= tol, "F12 {} vs {} (claims {tol})", psol.f12, vsol.f12);
    assert!((psol.f13.unwrap() - vsol.f13.unwrap()).abs() <= tol, "F13 {:?} vs {:?}", psol.f13, vsol.f13);
}
