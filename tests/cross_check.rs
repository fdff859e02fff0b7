//! `trimer solve --cross-check` (trimer::check): the evolver and rust
//! engines on one scene, compared within their error bars; against the
//! recorded anchor trimer (tests/data/three/trimer_L1: evolver levels 0 and
//! 1; the rust engine builds its own start at the anchor) and fakes.

mod common;

use std::path::Path;

use trimer::check::{compare, run};
use trimer::engine::{Evolver, Options, Request, Rust, RunnerSource};
use trimer::error::FailureClass;
use trimer::evolver::runner::ReplayRunner;
use trimer::scene::Gaps3;
use trimer::{Control, Morphology, Scene, TrimerError};

fn anchor() -> Scene {
    Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap()
}

fn replay() -> RunnerSource {
    RunnerSource::Given(Box::new(ReplayRunner::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_L1")).unwrap()))
}

/// The anchor, evolver replayed (levels 0-1) against rust from its own
/// start (minimizer::start, no evolver job; levels 0-1 in Rust, about 16 s):
/// F12, F13, F23, P and E agree within the combined error bars (measured:
/// F12 3.90217 vs 3.90066, F13 6.02924 vs 6.02604, P -5.81258 vs -5.81547,
/// E -1.99567 vs -1.99629; with the evolver start it was F12 3.89917, F13
/// 6.02428, P -5.80778, E -1.99566), the report says so and
/// the verdict is Ok. The same comparison with the rust F13 moved by twice
/// the combined error disagrees: exit class CheckFailed (7), the report in
/// the error's JSON.
#[test]
fn anchor_trimer_evolver_and_rust_agree_within_their_error_bars() {
    let request = Request { scene: anchor(), options: Options { max_refinements: Some(1), ..Options::default() } };
    let check = run(&request, &Evolver { runner: replay() }, &Rust { evolver: replay() }).unwrap();
    let text = check.text();
    eprintln!("{text}");
    let names: Vec<&str> = check.quantities.iter().map(|q| q.quantity.as_str()).collect();
    assert_eq!(names, ["F12", "F13", "F23", "pressure", "energy"]);
    for q in &check.quantities {
        let c = q.combined_error.unwrap_or_else(|| panic!("{} has no error bar", q.quantity));
        assert!(q.within == Some(true) && q.difference.abs() <= c, "{q:?}");
        assert!(c > 0.0 && c < 0.05 * q.evolver.value.abs(), "{q:?}: bars too wide to mean anything");
    }
    assert!(check.consistent && check.reasons.is_empty(), "{:?}", check.reasons);
    // the evolver trimer's reported pressure carries its own bar (it printed
    // "no error estimate"), and the cross-check compares that reported value
    let p = check.evolver.errors.pressure.expect("the evolver trimer's pressure bar");
    assert!(p > 0.0 && p < 0.01, "{p}");
    assert_eq!(check.quantities[3].evolver.value, check.evolver.pressure);
    assert!(text.contains("consistent: every difference lies within"), "{text}");
    let j = check.json();
    assert_eq!(j["cross_check"]["consistent"], true);
    assert!(j["cross_check"]["rust"]["start"].as_str().unwrap().contains("no evolver"), "{}", j["cross_check"]["rust"]["start"]);
    assert_eq!(j["cross_check"]["evolver"]["engine"], "evolver");
    assert_eq!(j["cross_check"]["quantities"][1]["quantity"], "F13");
    assert!(check.clone().verdict().is_ok());

    // The rust F13 moved by twice the combined error: not consistent.
    let f13 = &check.quantities[1];
    let mut rust = check.rust.clone();
    rust.f13 = Some(f13.rust.value + 2.0 * f13.combined_error.unwrap());
    let bad = compare(check.evolver.clone(), rust);
    assert!(!bad.consistent && bad.quantities[1].within == Some(false) && bad.quantities[0].within == Some(true));
    assert!(bad.text().contains("NOT consistent: F13"), "{}", bad.text());
    let e = bad.verdict().unwrap_err();
    assert!(matches!(e, TrimerError::CrossCheckDisagrees { .. }), "{e}");
    assert_eq!(e.class(), FailureClass::CheckFailed);
    assert_eq!(e.class().exit_code(), 7);
    let j = e.to_json();
    assert_eq!(j["error"]["kind"], "cross_check_disagrees");
    assert_eq!(j["error"]["cross_check"]["consistent"], false);
    assert!(j["error"]["reasons"][0].as_str().unwrap().starts_with("F13"));
}

/// Nothing runs when either engine refuses the request (the chimera: the
/// rust engine has none), and an evolver failure is the check's failure.
#[test]
fn a_refused_or_failing_engine_stops_the_check() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/three/trimer_L1");
    let chimera = Request::new(Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.23), Morphology::Chimera).unwrap());
    let panics = || RunnerSource::Given(Box::new(common::FakeEvolver::new(&dir, |_, j| panic!("job {} ran", j.name))));
    let e = run(&chimera, &Evolver { runner: panics() }, &Rust { evolver: panics() }).unwrap_err();
    assert!(matches!(e, TrimerError::Unsupported { ref engine, .. } if engine == "rust"), "{e}");
    let fails = || RunnerSource::Given(Box::new(common::FakeEvolver::new(&dir, |_, _| common::Reply::Failed("boom"))));
    let e = run(&Request::new(anchor()), &Evolver { runner: fails() }, &Rust { evolver: fails() }).unwrap_err();
    assert_eq!(e.class(), FailureClass::SolverFailed, "{e}");
}

/// The real thing (evolver installed; `cargo test --release --test
/// cross_check -- --ignored`): `--cross-check` at the anchor, evolver run
/// live for both engines' jobs. Asserts what the replay asserts: consistent,
/// every quantity within its combined error bar, rust from its own start.
#[test]
#[ignore]
fn live_anchor_cross_check_is_consistent() {
    let locate = || RunnerSource::Locate { binary: None, precision: Default::default(), keep: None };
    let check = run(&Request::new(anchor()), &Evolver { runner: locate() }, &Rust { evolver: locate() }).unwrap();
    eprintln!("{}", check.text());
    assert!(check.consistent, "{:?}", check.reasons);
    assert!(check.quantities.iter().all(|q| q.within == Some(true)), "{:?}", check.quantities);
    assert!(check.rust.details.rust_three().is_some_and(|d| d.start.contains("no evolver")));
}

/// `--cross-check` on three more trimer scenes, evolver live for both
/// engines' jobs (one at a time), levels 0-1 (`--max-refinements 1`), as
/// `trimer solve ... --cross-check --max-refinements 1 --timeout 2400` ran
/// them this session on the loaded machine (12-15 min each): all consistent.
/// Measured (evolver / rust from the evolver level-0 dump):
/// - s12 = 0.1, V = 0.15: F12 3.57290 +- 2.7e-3 / 3.57014 +- 1.5e-3, F13
///   6.10612 / 6.10316 (3.0e-3 against 3.9e-3), P -6.90927 / -6.91105,
///   E -1.679177 / -1.679189 (rust now builds its own start there:
///   3.56962, 6.10292, -6.90815, -1.679162, also within);
/// - s12 = 0.15, V = 0.2: F12 2.76400 +- 1.9e-3 / 2.76196 +- 6.7e-4, F13
///   6.00761 / 6.00492 (2.7e-3 against 3.5e-3), P -5.47004 / -5.47120,
///   E -1.829741 / -1.829747;
/// - s12 = 0, V = 0.2: F12 5.96138 +- 3.6e-3 / 5.95900 +- 3.6e-3, F13
///   5.96167 / 5.95968 (2.0e-3 against 3.3e-3), P -5.88844 / -5.88835,
///   E -2.491877 / -2.491870 (27 min).
#[test]
#[ignore]
fn live_cross_checks_on_more_trimer_scenes_are_consistent() {
    let locate = || RunnerSource::Locate { binary: None, precision: Default::default(), keep: None };
    for (s12, v) in [(0.1, 0.15), (0.15, 0.2), (0.0, 0.2)] {
        let scene = Scene::three_beads(Gaps3 { s12, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v), Morphology::Trimer).unwrap();
        let options = Options { max_refinements: Some(1), timeout: Some(std::time::Duration::from_secs(2400)), ..Options::default() };
        let check = run(&Request { scene, options }, &Evolver { runner: locate() }, &Rust { evolver: locate() }).unwrap();
        eprintln!("s12 {s12}, V {v}:\n{}", check.text());
        assert!(check.consistent, "s12 {s12}, V {v}: {:?}", check.reasons);
        assert!(check.quantities.iter().all(|q| q.within == Some(true)), "{:?}", check.quantities);
    }
}

/// Exit code 7 through the binary: `trimer solve --cross-check` on the
/// two-bead bridge (s 0.1, V 0.05) with a fake evolver that replays the
/// recorded run (tests/data/bridge/s0.1_v0.05) against the real rust engine.
/// As recorded, both engines agree and the pressure is compared with both
/// calibrated bars (it used to be "no bar", left out of the verdict); with
/// every recorded level's pressure moved by -10 (so F12's pressure term moves
/// too), the check fails with exit 7 and the typed JSON error.
#[test]
fn a_disagreeing_bridge_cross_check_exits_7_through_the_binary() {
    use std::os::unix::fs::PermissionsExt;
    let t = tempfile::tempdir().unwrap();
    let bin = t.path().join("evolver");
    std::fs::write(
        &bin,
        r#"#!/bin/sh
if [ "$1" = -V ]; then echo 'Surface Evolver Version fake'; exit 0; fi
job=$(basename "$4" .fe)
rec="$REC/$job"
[ -d "$rec" ] || { echo "ERROR: no recording of $job"; exit 1; }
for f in "$rec"/*.dmp "$rec"/*.dmp.gz; do
  case "$f" in *.gz) gunzip -c "$f" > "$(basename "$f" .gz)";; *.dmp) cp "$f" .;; esac
done 2>/dev/null
if [ -f "$rec/$job.log" ]; then cat "$rec/$job.log"; else gunzip -c "$rec/$job.log.gz"; fi | sed "s/^TRIMER pressure_\([0-9]\) -/TRIMER pressure_\1 -$SHIFT/"
"#,
    )
    .unwrap();
    std::fs::set_permissions(&bin, std::fs::Permissions::from_mode(0o755)).unwrap();
    let rec = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bridge/s0.1_v0.05");
    let run = |shift: &str| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_trimer"))
            .args(["solve", "--gaps", "0.1", "--volume", "0.05", "--cross-check", "--max-refinements", "2", "--json", "--evolver"])
            .arg(&bin)
            .env("REC", &rec)
            .env("SHIFT", shift)
            .env("TMPDIR", t.path())
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        let j: serde_json::Value = serde_json::from_str(stdout.lines().next().unwrap_or("null")).unwrap_or_else(|e| panic!("{e}: {stdout}\n{}", String::from_utf8_lossy(&out.stderr)));
        (out.status.code(), j)
    };
    let (code, j) = run("");
    assert_eq!(code, Some(0), "{j}");
    let q = &j["cross_check"]["quantities"];
    assert_eq!(q[1]["quantity"], "pressure", "{j}");
    assert_eq!(q[1]["within"], true, "the bridge's pressure is compared with its calibrated bars: {j}");
    let (code, j) = run("1");
    assert_eq!(code, Some(7), "{j}");
    assert_eq!(j["error"]["kind"], "cross_check_disagrees", "{j}");
    assert_eq!(j["error"]["exit_code"], 7, "{j}");
    assert_eq!(j["error"]["cross_check"]["quantities"][1]["within"], false, "{j}");
}
