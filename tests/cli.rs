//! The command line rejects bad input before anything runs: a clear message that
//! names the field and its allowed range, a non-zero exit, and no number on stdout.

use std::process::Command;

fn trimer(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_trimer"))
        .args(args)
        // A bogus evolver: validation must fail before any process would run.
        .env("TRIMER_EVOLVER", "/nonexistent/evolver")
        .output()
        .expect("run trimer");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn assert_rejected(args: &[&str], needles: &[&str]) {
    let (code, stdout, stderr) = trimer(args);
    assert_ne!(code, 0, "{args:?} should fail; stdout: {stdout}");
    assert!(stdout.trim().is_empty(), "{args:?} printed a result: {stdout}");
    for n in needles {
        assert!(stderr.contains(n), "{args:?}: stderr lacks {n:?}:\n{stderr}");
    }
}

#[test]
fn overlapping_beads_are_rejected() {
    assert_rejected(&["solve", "--gaps", "-0.1", "--volume", "0.05"], &["gap s12", "overlapping"]);
    assert_rejected(&["solve", "--gaps", "0.1,-0.2,0", "--volume", "0.05"], &["gap s13", "overlapping"]);
}

#[test]
fn bad_volume_and_angle_are_rejected() {
    assert_rejected(&["solve", "--gaps", "0.1", "--volume", "-0.05"], &["volume", "> 0"]);
    assert_rejected(&["solve", "--gaps", "0.1", "--volume", "0"], &["volume", "> 0"]);
    assert_rejected(&["solve", "--gaps", "0.1", "--volume", "NaN"], &["volume"]);
    assert_rejected(&["solve", "--gaps", "0.1", "--volume", "0.05", "--theta", "90"], &["theta", "[0, 90)"]);
    assert_rejected(&["solve", "--gaps", "0.1", "--volume", "0.05", "--theta", "-1"], &["theta", "[0, 90)"]);
    assert_rejected(&["solve", "--gaps", "0.1", "--pressure", "inf"], &["pressure"]);
}

#[test]
fn impossible_geometry_and_morphology_are_rejected() {
    assert_rejected(&["solve", "--gaps", "5,0,0", "--volume", "0.2"], &["triangle"]);
    assert_rejected(&["solve", "--gaps", "0.1,0", "--volume", "0.2"], &["gaps"]);
    assert_rejected(&["solve", "--gaps", "0.1", "--volume", "0.2", "--morphology", "trimer"], &["impossible morphology"]);
    assert_rejected(&["solve", "--gaps", "0.1,0,0", "--volume", "0.2", "--morphology", "bridge"], &["impossible morphology"]);
}

#[test]
fn volume_and_pressure_are_exclusive() {
    let (code, _, stderr) = trimer(&["solve", "--gaps", "0.1", "--volume", "0.05", "--pressure", "-3"]);
    assert_ne!(code, 0);
    assert!(stderr.contains("cannot be used with"), "{stderr}");
}

#[test]
fn missing_evolver_names_the_install_command() {
    let (code, stdout, stderr) = trimer(&["solve", "--gaps", "0.1", "--volume", "0.05", "--evolver", "/nonexistent/evolver"]);
    assert_ne!(code, 0);
    assert!(stdout.trim().is_empty(), "{stdout}");
    assert!(stderr.contains("apt-get install -y evolver-nox"), "{stderr}");
}

#[test]
fn options_an_engine_cannot_honour_are_refused_before_any_work() {
    // The bogus TRIMER_EVOLVER is never reached: each refusal comes first.
    assert_rejected(&["solve", "--engine", "axisym", "--gaps", "0.1", "--volume", "0.05", "--full"], &["axisym", "--full"]);
    assert_rejected(&["solve", "--engine", "axisym", "--gaps", "0.1", "--volume", "0.05", "--timeout", "5"], &["axisym", "--timeout"]);
    assert_rejected(&["solve", "--engine", "axisym", "--gaps", "0.1", "--volume", "0.05", "--max-refinements", "2"], &["axisym", "--max-refinements"]);
    assert_rejected(&["solve", "--engine", "rust", "--gaps", "0.1", "--volume", "0.05", "--branch", "unstable"], &["rust", "--branch unstable"]);
    assert_rejected(&["solve", "--engine", "rust", "--gaps", "0.1,0,0", "--volume", "0.2"], &["rust", "trimer"]);
    assert_rejected(&["solve", "--engine", "axisym", "--gaps", "0.1,0,0", "--volume", "0.2"], &["axisym", "trimer"]);
    assert_rejected(&["solve", "--gaps", "0.1,0,0", "--volume", "0.2", "--morphology", "bridges", "--check-energy"], &["evolver", "--check-energy"]);
    assert_rejected(&["solve", "--gaps", "0.1,0,0", "--pressure", "-5", "--morphology", "dimer"], &["evolver", "--pressure", "dimer"]);
    assert_rejected(&["solve", "--engine", "axisym", "--gaps", "0.1", "--volume", "0.05", "--tol", "0"], &["tol", "(0, 1)"]);
    assert_rejected(&["solve", "--engine", "rust", "--gaps", "0.1", "--volume", "0.05", "--tol", "2"], &["tol", "(0, 1)"]);
    assert_rejected(&["solve", "--engine", "rust", "--gaps", "0.1", "--volume", "0.05", "--max-refinements", "0"], &["max-refinements"]);
    // the refused evolver request never looked for the binary
    let (_, _, stderr) = trimer(&["solve", "--gaps", "0.1", "--volume", "0.05", "--branch", "unstable"]);
    assert!(stderr.contains("--branch unstable") && !stderr.contains("not found"), "{stderr}");
}
