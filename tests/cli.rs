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
    assert_rejected(&["solve", "--engine", "rust", "--gaps", "0.1", "--pressure", "2", "--branch", "unstable"], &["rust", "--branch unstable with --pressure"]);
    assert_rejected(&["solve", "--engine", "rust", "--morphology", "bridges", "--gaps", "0.1,0.05,0.05", "--volume", "0.1", "--branch", "unstable"], &["rust", "--branch unstable"]);
    assert_rejected(&["solve", "--engine", "rust", "--gaps", "0.1,0,0", "--volume", "0.23", "--morphology", "chimera"], &["rust", "chimera"]);
    assert_rejected(&["solve", "--engine", "rust", "--gaps", "0.1,0,0", "--volume", "0.2", "--check-energy"], &["rust", "--check-energy"]);
    assert_rejected(&["solve", "--engine", "axisym", "--gaps", "0.1,0,0", "--volume", "0.2"], &["axisym", "trimer"]);
    assert_rejected(&["solve", "--gaps", "0.1,0,0", "--volume", "0.2", "--morphology", "bridges", "--check-energy"], &["evolver", "--check-energy"]);
    assert_rejected(&["solve", "--gaps", "0.1,0,0", "--pressure", "-5", "--morphology", "dimer"], &["evolver", "--pressure", "dimer"]);
    assert_rejected(&["solve", "--engine", "axisym", "--gaps", "0.1", "--volume", "0.05", "--tol", "0"], &["tol", "(0, 1)"]);
    assert_rejected(&["solve", "--engine", "rust", "--gaps", "0.1", "--volume", "0.05", "--tol", "2"], &["tol", "(0, 1)"]);
    // a negative tol is the same range error, not a parse error (it used to parse only as --tol=-1)
    assert_rejected(&["solve", "--engine", "axisym", "--gaps", "0.1", "--volume", "0.05", "--tol", "-1"], &["tol", "(0, 1)"]);
    assert_rejected(&["solve", "--engine", "rust", "--gaps", "0.1", "--volume", "0.05", "--max-refinements", "0"], &["max-refinements"]);
    // every numeric option takes a negative value as a range error naming it, not a parse error
    assert_rejected(&["solve", "--gaps", "0.1", "--volume", "0.05", "--timeout", "-1"], &["timeout", "positive"]);
    assert_rejected(&["rupture", "--volume", "-0.1"], &["volume", "> 0"]);
    assert_rejected(&["sweep", "--param", "gap", "--from", "0", "--to", "0.2", "--steps", "2", "--volume", "0.05", "--bisect-tol", "-1", "--out", "/tmp/never-written.csv"], &["bisect-tol", "> 0"]);
    // the rust three-bridge solve hands out no surface yet: refused, not ignored
    assert_rejected(&["solve", "--engine", "rust", "--morphology", "bridges", "--gaps", "0.1,0.05,0.05", "--volume", "0.1", "--export-mesh", "/tmp/never-written.obj"], &["rust", "--export-mesh"]);
    assert!(!std::path::Path::new("/tmp/never-written.obj").exists());
    // a trimer at 0 < P (the paper's fixed-P trimers lie below P* = -2.3):
    // refused at once as an out-of-range pressure, by every engine, with the
    // allowed range; it used to run until the 600 s evolver timeout
    for engine in ["evolver", "rust"] {
        let (code, stdout, _) = trimer(&["solve", "--engine", engine, "--gaps", "0.1,0,0", "--pressure", "0.5", "--json"]);
        assert_eq!(code, 2, "{stdout}");
        let j: serde_json::Value = serde_json::from_str(stdout.lines().next().unwrap()).unwrap();
        assert_eq!(j["error"]["field"], "pressure", "{stdout}");
        assert!(j["error"]["allowed"].as_str().unwrap().contains("P <= 0"), "{stdout}");
    }
    // the refused evolver requests never looked for the binary: the unstable
    // bridge is evolver's at fixed volume in the 1/8 model, without the energy route
    for extra in [&["--volume", "0.05", "--full"][..], &["--volume", "0.05", "--check-energy"], &["--pressure", "1.6"]] {
        let mut args = vec!["solve", "--gaps", "0.38", "--branch", "unstable"];
        args.extend_from_slice(extra);
        let (code, _, stderr) = trimer(&args);
        assert_eq!(code, 2, "{stderr}");
        let with = format!("--branch unstable with {}", if extra[0] == "--pressure" { "--pressure" } else { extra[2] });
        assert!(stderr.contains(&with) && stderr.contains("evolver") && !stderr.contains("not found"), "{stderr}");
    }
}

/// `trimer --help` documents every exit code: each failure class's and the
/// two signal codes.
#[test]
fn help_documents_every_exit_code() {
    use trimer::error::FailureClass::*;
    let (code, out, _) = trimer(&["--help"]);
    assert_eq!(code, 0);
    let help = out.split("Exit codes:").nth(1).unwrap_or_else(|| panic!("no exit codes in --help: {out}"));
    let classes = [BadInput, NoSolution, SolverFailed, Timeout, Environment, CheckFailed];
    for c in classes.iter().map(|c| c.exit_code().to_string()).chain(["0".into(), "130".into(), "143".into()]) {
        assert!(help.split(|ch: char| !ch.is_ascii_digit()).any(|w| w == c), "exit code {c} not in --help: {help}");
    }
}

/// Runs trimer with `evolver` replaced by a shell script.
fn with_fake_evolver(script: &str, args: &[&str]) -> (i32, String, String) {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("evolver");
    std::fs::write(&bin, script).unwrap();
    std::fs::set_permissions(&bin, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_trimer")).args(args).env("TRIMER_EVOLVER", &bin).output().expect("run trimer");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn exit_codes_tell_the_failure_classes_apart_and_json_reports_them() {
    let json_error = |stdout: &str| -> serde_json::Value {
        let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout}"));
        v["error"].clone()
    };
    // 2: bad input, as clap's usage errors
    let (code, out, _) = trimer(&["solve", "--gaps", "0.1", "--volume", "-1", "--json"]);
    assert_eq!(code, 2);
    let e = json_error(&out);
    assert_eq!((e["kind"].as_str(), e["field"].as_str()), (Some("invalid_input"), Some("volume")));
    assert_eq!(trimer(&["solve", "--gaps", "0.1", "--volum", "0.05"]).0, 2);
    // 3: valid input, no such bridge (far beyond rupture)
    let (code, out, _) = trimer(&["solve", "--engine", "axisym", "--gaps", "2", "--volume", "0.001", "--json"]);
    assert_eq!(code, 3);
    assert_eq!(json_error(&out)["kind"], "no_solution");
    // 6: evolver not installed
    let (code, out, _) = trimer(&["solve", "--gaps", "0.1", "--volume", "0.05", "--json"]);
    assert_eq!(code, 6);
    assert_eq!(json_error(&out)["kind"], "evolver_not_found");
    // 4: evolver fails
    let (code, out, err) = with_fake_evolver("#!/bin/sh\necho 'ERROR 1000: simulated failure'\nexit 1\n", &["solve", "--gaps", "0.1", "--volume", "0.05", "--json"]);
    assert_eq!(code, 4, "{err}");
    let e = json_error(&out);
    assert_eq!(e["kind"], "evolver_failed");
    assert!(e["log_tail"].as_str().unwrap().contains("simulated failure"), "{e}");
    // 5: evolver hangs past --timeout and is killed
    let (code, out, err) = with_fake_evolver("#!/bin/sh\nsleep 60\n", &["solve", "--gaps", "0.1", "--volume", "0.05", "--timeout", "1", "--json"]);
    assert_eq!(code, 5, "{err}");
    assert_eq!(json_error(&out)["kind"], "evolver_timeout");
    // without --json, stdout stays empty on failure
    let (code, out, _) = trimer(&["solve", "--engine", "axisym", "--gaps", "2", "--volume", "0.001"]);
    assert_eq!((code, out.trim()), (3, ""));
    // 3: rust, three equal bridges in the volume-exchange instability
    // (Newton's equilibrium is a saddle, the all-DOF index says so): no such
    // solution, as the exact engine says of the same scene, never a number
    for engine in ["rust", "axisym"] {
        let (code, out, err) = trimer(&["solve", "--engine", engine, "--morphology", "bridges", "--gaps", "0.05,0.05,0.05", "--volume", "0.003", "--theta", "0", "--json"]);
        assert_eq!(code, 3, "{engine}: {err}");
        let e = json_error(&out);
        assert_eq!((e["kind"].as_str(), e["with"].as_str()), (Some("volume_exchange"), Some("bridges")), "{engine}: {e}");
    }
    // 4: a result whose level did not converge (rust, three bridges at
    // touching gaps with so much liquid that the contact lines on each bead
    // overlap: the mesh is no three-bridge state): the numbers are printed,
    // marked, and the exit says solver failure; with --json the error object
    // carries the result
    let args = ["solve", "--engine", "rust", "--morphology", "bridges", "--gaps", "0,0,0", "--volume", "0.3", "--theta", "5", "--max-refinements", "1"];
    let (code, out, err) = trimer(&args);
    assert_eq!(code, 4, "{err}");
    assert!(out.contains("NOT converged at level 0") && out.contains("F12 = "), "{out}");
    assert!(err.contains("did not converge at level 0"), "{err}");
    let with_json: Vec<&str> = args.iter().copied().chain(["--json"]).collect();
    let (code, out, _) = trimer(&with_json);
    assert_eq!(code, 4);
    let e = json_error(&out);
    assert_eq!((e["kind"].as_str(), e["class"].as_str(), e["level"].as_u64()), (Some("unconverged_result"), Some("SolverFailed"), Some(0)), "{e}");
    assert!(e["issues"][0].as_str().unwrap().contains("contact lines on bead 1 overlap"), "{e}");
    assert!(e["solution"]["termination"]["not_converged"].is_object() && e["solution"]["F12"].is_number() && e["solution"]["converged"] == false, "{e}");
}

/// Evolver's internal message at V = 1e-9, s = 0 gets a sentence saying what
/// it means for the scene and what to try, as a typed `fault` in the JSON
/// error (kind `hessian_setup`) and in the message on stderr.
#[test]
fn a_known_evolver_fault_says_what_it_means_and_what_to_try() {
    let script = "#!/bin/sh\necho 'Enter command: hessian'\necho 'ERROR 2552: Internal error: hessian setup skipped fixed quantity gravity_quant.'\nkill -ABRT $$\n";
    let (code, out, err) = with_fake_evolver(script, &["solve", "--gaps", "0", "--volume", "1e-9", "--json"]);
    assert_eq!(code, 4, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}"));
    let f = &v["error"]["fault"];
    assert_eq!(f["kind"], "hessian_setup", "{v}");
    assert!(f["evolver_said"].as_str().unwrap().starts_with("ERROR 2552"), "{f}");
    assert!(f["what_to_try"].as_str().unwrap().contains("larger volume"), "{f}");
    assert!(err.contains("what it means:") && err.contains("--engine axisym"), "{err}");
    // an unknown failure has no fault
    let (_, out, _) = with_fake_evolver("#!/bin/sh\necho 'ERROR 1000: simulated failure'\nexit 1\n", &["solve", "--gaps", "0.1", "--volume", "0.05", "--json"]);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert!(v["error"]["fault"].is_null(), "{v}");
}

/// The fault survives a retry: the trimer's first job failing with evolver's
/// Hessian message is redone grooming first; both failing is one
/// `attempts_failed` error (exit 4) that keeps both evolver errors typed,
/// and its `fault` is theirs, in the JSON and as sentences on stderr.
#[test]
fn a_known_fault_survives_the_trimer_retry() {
    let script = "#!/bin/sh\necho 'Enter command: hessian'\necho 'ERROR 2552: Internal error: hessian setup skipped fixed quantity gravity_quant.'\nkill -ABRT $$\n";
    let args = ["solve", "--gaps", "0.1,0,0", "--volume", "0.2", "--max-refinements", "1"];
    let with_json: Vec<&str> = args.iter().copied().chain(["--json"]).collect();
    let (code, out, err) = with_fake_evolver(script, &with_json);
    assert_eq!(code, 4, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}"));
    let e = &v["error"];
    assert_eq!(e["kind"], "attempts_failed", "{e}");
    assert_eq!(e["class"], "SolverFailed");
    let attempts = e["attempts"].as_array().unwrap();
    let jobs: Vec<&str> = attempts.iter().map(|a| a["job"].as_str().unwrap()).collect();
    assert_eq!(jobs, ["three", "three_groomed"], "{e}");
    assert!(attempts.iter().all(|a| a["kind"] == "evolver_failed" && a["fault"]["kind"] == "hessian_setup"), "{e}");
    assert_eq!(e["fault"]["kind"], "hessian_setup", "{e}");
    assert!(e["fault"]["evolver_said"].as_str().unwrap().starts_with("ERROR 2552"), "{e}");
    // text: the sentences on stderr, nothing on stdout
    let (code, out, err) = with_fake_evolver(script, &args);
    assert_eq!((code, out.as_str()), (4, ""));
    assert!(err.contains("what it means:") && err.contains("what to try:") && err.contains("larger volume"), "{err}");
}

/// The default text is the summary (units, error bars, inputs as given);
/// `--verbose` adds the raw details; `--json` is the JSON object alone. Off
/// a terminal no progress reaches stderr.
#[test]
fn summary_verbose_and_json_outputs() {
    let args = ["solve", "--engine", "axisym", "--gaps", "0.1", "--volume", "0.05"];
    let (code, out, err) = trimer(&args);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "progress or noise on a non-terminal stderr: {err}");
    assert!(out.contains("s = 0.1 R, V = 0.05 R^3, theta0 = 5 deg") && out.contains("F12 = 3.17400358") && out.contains("gamma R"), "{out}");
    assert!(!out.contains("F12_contact") && !out.contains("per level"), "{out}");
    let (code, verbose, _) = trimer(&[&args[..], &["--verbose"]].concat());
    assert_eq!(code, 0);
    assert!(verbose.contains("F12 = 3.17400358") && verbose.contains("F12_contact") && verbose.contains("details (as in --json)"), "{verbose}");
    let (code, json, err) = trimer(&[&args[..], &["--json", "--quiet"]].concat());
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(json.trim()).unwrap();
    assert_eq!(v["engine"], "axisym");
    assert_eq!(trimer(&[&args[..], &["--json", "--verbose"]].concat()).0, 2, "--verbose and --json exclude each other");
}

/// Progress shows on a terminal's stderr (a pseudo-terminal from util-linux
/// `script`): the sweep's stage and points done / total with the time left;
/// `--quiet` silences it and the closing summary line remains.
#[test]
fn progress_shows_on_a_terminal_and_quiet_silences_it() {
    let d = tempfile::tempdir().unwrap();
    let run = |quiet: bool| {
        let out = d.path().join(format!("s{quiet}.csv"));
        let cmd = format!(
            "{} sweep --param volume --from 0.1 --to 0.002 --steps 14 --morphology bridges --gaps 0.05,0,0 --out {}{}",
            env!("CARGO_BIN_EXE_trimer"),
            out.display(),
            if quiet { " --quiet" } else { "" }
        );
        let o = Command::new("script").args(["-qec", &cmd, "/dev/null"]).output().expect("util-linux script runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let shown = run(false);
    assert!(shown.contains("sweep volume (axisym bridges)") && shown.contains("/15 points") && shown.contains("left"), "{shown}");
    let quiet = run(true);
    assert!(!quiet.contains("points,") && quiet.contains("trimer sweep: 0 rows kept"), "{quiet}");
}
