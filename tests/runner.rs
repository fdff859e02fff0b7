//! Tests of the evolver process runner and the replay runner: a real evolver
//! run on a tiny datafile, and stand-in scripts for a missing, crashing,
//! hanging and error-reporting evolver (each must be a clear error, never a
//! number), plus recording with `keep` and replaying the recording.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use trimer::TrimerError;
use trimer::evolver::runner::{EvolverJob, EvolverRunner, Precision, ProcessRunner, ReplayRunner};

/// A unit cube of volume 1: evolver relaxes it towards a sphere.
const CUBE: &str = include_str!("data/cube/cube.fe");

const CUBE_SCRIPT: &str = "g 5
printf \"TRIMER energy %.17g\\n\", total_energy
printf \"TRIMER body %.17g %.17g\\n\", body[1].volume, body[1].pressure
dump \"cube.dmp\"
quit 0
";

fn job(name: &str, script: &str, outputs: &[&str], timeout_s: f64) -> EvolverJob {
    EvolverJob {
        name: name.into(),
        datafile: CUBE.into(),
        script: script.into(),
        outputs: outputs.iter().map(|s| s.to_string()).collect(),
        timeout: Duration::from_secs_f64(timeout_s),
    }
}

fn real_runner(keep: Option<PathBuf>) -> ProcessRunner {
    ProcessRunner::locate(None, Precision::Double, keep).expect("evolver is installed (apt-get install -y evolver-nox)")
}

/// Writes an executable shell script standing in for evolver.
fn stand_in(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

/// Value of a `TRIMER key v...` line, without the dump parser.
fn trimer_value(log: &str, key: &str) -> Vec<f64> {
    log.lines()
        .find_map(|l| {
            let mut w = l.split_whitespace();
            (w.next() == Some("TRIMER") && w.next() == Some(key)).then(|| w.map(|x| x.parse().unwrap()).collect())
        })
        .unwrap_or_else(|| panic!("no TRIMER {key} line in log:\n{log}"))
}

#[test]
fn real_evolver_runs_a_cube_and_collects_the_dump() {
    let r = real_runner(None);
    let run = r.run(&job("cube", CUBE_SCRIPT, &["cube.dmp"], 60.0)).unwrap();
    let e = trimer_value(&run.log, "energy")[0];
    // Area of the relaxed cube: above the sphere of volume 1 (4.836), below the cube (6).
    let sphere = (36.0 * std::f64::consts::PI).cbrt();
    assert!(e > sphere && e < 5.2, "energy {e}");
    let body = trimer_value(&run.log, "body");
    assert!((body[0] - 1.0).abs() < 1e-9, "volume {}", body[0]);
    assert!(body[1] > 0.0, "pressure of a closed bubble is positive: {}", body[1]);
    let dump = &run.files["cube.dmp"];
    assert!(dump.contains("vertices") && dump.contains("bodies"));
    assert!(run.wall > Duration::ZERO);
    let v = r.version().expect("evolver -V gives a version");
    assert!(v.contains("Surface Evolver"), "{v}");
    assert_eq!(r.version(), Some(v), "cached");
}

#[test]
fn missing_binary_names_the_install_command() {
    let e = ProcessRunner::locate(Some("/nonexistent/dir/evolver".into()), Precision::Double, None).unwrap_err();
    assert!(matches!(e, TrimerError::EvolverNotFound { .. }), "{e:?}");
    assert!(e.to_string().contains("apt-get install -y evolver-nox"), "{e}");
    let e = ProcessRunner::locate(Some("no-such-evolver-binary-xyz".into()), Precision::Double, None).unwrap_err();
    assert!(e.to_string().contains("apt-get install -y evolver-nox"), "{e}");
    // A runner built around a path that vanished fails at run time the same way.
    let r = ProcessRunner::new("/nonexistent/dir/evolver".into(), None);
    let e = r.run(&job("x", "quit 0\n", &[], 5.0)).unwrap_err();
    assert!(matches!(e, TrimerError::EvolverNotFound { .. }), "{e:?}");
    assert!(e.to_string().contains("apt-get install -y evolver-nox"), "{e}");
    assert_eq!(r.version(), None);
}

#[test]
fn nonzero_exit_is_an_error_quoting_the_log() {
    let t = tempfile::tempdir().unwrap();
    let bin = stand_in(t.path(), "ev", "echo 'TRIMER energy 1.5'\necho 'last words' >&2\nexit 3");
    let e = ProcessRunner::new(bin, None).run(&job("j", "quit 0\n", &[], 10.0)).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, TrimerError::EvolverFailed { .. }), "{e:?}");
    assert!(msg.contains("status 3") && msg.contains("last words"), "{msg}");
}

#[test]
fn crash_by_signal_is_an_error() {
    let t = tempfile::tempdir().unwrap();
    let bin = stand_in(t.path(), "ev", "echo 'Iteration 1'\nkill -SEGV $$\nsleep 5");
    let e = ProcessRunner::new(bin, None).run(&job("j", "quit 0\n", &[], 10.0)).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("signal 11") && msg.contains("SIGSEGV") && msg.contains("Iteration 1"), "{msg}");
}

#[test]
fn error_message_with_exit_zero_is_an_error() {
    // Evolver's exit code is its error number mod 256: ERROR 1280 exits 0.
    let t = tempfile::tempdir().unwrap();
    let bin = stand_in(t.path(), "ev", "echo 'TRIMER energy 1.5'\necho 'ERROR 1280: something broke.'\nexit 0");
    let e = ProcessRunner::new(bin, None).run(&job("j", "quit 0\n", &[], 10.0)).unwrap_err();
    assert!(e.to_string().contains("ERROR 1280: something broke."), "{e}");
}

#[test]
fn real_evolver_script_error_is_an_error() {
    let r = real_runner(None);
    let e = r.run(&job("bad", "g 1\nprintf \"%g\\n\", body[5].volume\nquit 0\n", &[], 30.0)).unwrap_err();
    assert!(matches!(e, TrimerError::EvolverFailed { .. }), "{e:?}");
    assert!(e.to_string().contains("body index 5 is not valid"), "{e}");
    let mut j = job("badfe", "quit 0\n", &[], 30.0);
    j.datafile = j.datafile.replace("6 -4 -3 -2 -1", "6 -4 -3 -2 -77");
    let e = r.run(&j).unwrap_err();
    assert!(e.to_string().contains("edge -77 is not defined"), "{e}");
}

#[test]
fn missing_output_file_is_an_error() {
    let t = tempfile::tempdir().unwrap();
    let bin = stand_in(t.path(), "ev", "echo 'TRIMER energy 1.5'");
    let e = ProcessRunner::new(bin, None).run(&job("j", "quit 0\n", &["out.dmp"], 10.0)).unwrap_err();
    assert!(e.to_string().contains("out.dmp") && e.to_string().contains("TRIMER energy 1.5"), "{e}");
}

/// A script that stops on purpose (`TRIMER fail ...` or `TRIMER burst ...`
/// at the start of a line, then `quit 0`) is returned with the outputs it
/// did write, so that the driver can read why it stopped; an echoed
/// command line containing the same text does not count.
#[test]
fn script_stopped_early_returns_its_log_without_outputs() {
    let t = tempfile::tempdir().unwrap();
    for line in ["TRIMER fail 3 -0.01 0.5 0.2", "TRIMER burst 338 0.0928 -0.0018"] {
        let bin = stand_in(t.path(), "ev", &format!("echo '{line}'"));
        let run = ProcessRunner::new(bin, None).run(&job("j", "quit 0\n", &["out.dmp"], 10.0)).expect("an early stop is not a runner error");
        assert!(run.log.contains(line) && run.files.is_empty(), "{:?}", run.files);
    }
    let bin = stand_in(t.path(), "ev", "echo 'more> { printf \"TRIMER fail %d\", stage; quit 0 }'");
    let e = ProcessRunner::new(bin, None).run(&job("j", "quit 0\n", &["out.dmp"], 10.0)).unwrap_err();
    assert!(e.to_string().contains("out.dmp"), "{e}");
}

/// A crash after the script printed progress carries the last progress line
/// and names it in its message, even when the log tail is all warnings.
#[test]
fn crash_reason_names_the_last_progress_line() {
    let t = tempfile::tempdir().unwrap();
    let noise = "for i in $(seq 60); do echo 'WARNING 1825: Hessian not positive definite.'; done";
    let bin = stand_in(t.path(), "ev", &format!("echo 'TRIMER vstep 513 2 3 4e-16 0.0078'; {noise}; kill -ABRT $$"));
    let e = ProcessRunner::new(bin, None).run(&job("j", "quit 0\n", &["out.dmp"], 10.0)).unwrap_err();
    assert!(matches!(&e, TrimerError::EvolverFailed { last_progress: Some(p), .. } if p == "TRIMER vstep 513 2 3 4e-16 0.0078"), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("SIGABRT") && msg.contains("last progress line: `TRIMER vstep 513"), "{msg}");
}

fn is_dead(pid: i32) -> bool {
    // Gone, or a zombie waiting for a (possibly non-reaping) init.
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        Ok(s) => s.rsplit(')').next().map(|r| r.trim_start().starts_with('Z')).unwrap_or(false),
    }
}

#[test]
fn hanging_evolver_and_its_children_are_killed_at_the_timeout() {
    let t = tempfile::tempdir().unwrap();
    let pids = t.path().join("pids");
    // Ignores SIGTERM like evolver, and leaves a sleeping child behind.
    let body = format!(
        "trap '' TERM\necho 'Iteration 1 started'\nsleep 1000 &\necho $! > {p}.child\necho $$ > {p}.main\nwhile true; do sleep 1; done",
        p = pids.display()
    );
    let bin = stand_in(t.path(), "ev", &body);
    let start = Instant::now();
    let e = ProcessRunner::new(bin, None).run(&job("hang", "quit 0\n", &[], 1.0)).unwrap_err();
    let took = start.elapsed();
    assert!(matches!(e, TrimerError::EvolverTimeout { .. }), "{e:?}");
    assert!(e.to_string().contains("Iteration 1 started"), "{e}");
    assert!(took < Duration::from_secs(20), "returned after {took:?}");
    let read = |ext: &str| -> i32 {
        std::fs::read_to_string(pids.with_extension(ext)).unwrap().trim().parse().unwrap()
    };
    let (child, main) = (read("child"), read("main"));
    let deadline = Instant::now() + Duration::from_secs(5);
    while !(is_dead(child) && is_dead(main)) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(is_dead(main), "stand-in {main} still alive");
    assert!(is_dead(child), "its child {child} still alive");
}

#[test]
fn keep_records_runs_that_replay_identically() {
    let keep = tempfile::tempdir().unwrap();
    let r = real_runner(Some(keep.path().to_path_buf()));
    let j = job("cube", CUBE_SCRIPT, &["cube.dmp"], 60.0);
    let first = r.run(&j).unwrap();
    let mut j2 = j.clone();
    j2.script = j2.script.replace("g 5", "g 2");
    let second = r.run(&j2).unwrap();
    assert!(keep.path().join("cube/cube.fe").is_file());
    assert!(keep.path().join("cube/cube.cmd").is_file());
    assert!(keep.path().join("cube-2/cube.dmp").is_file(), "second job of the same name does not overwrite");
    assert_ne!(first.log, second.log);

    let replay = ReplayRunner::new(keep.path()).unwrap();
    let a = replay.run(&j).unwrap();
    let b = replay.run(&j2).unwrap();
    assert_eq!(a.log, first.log);
    assert_eq!(a.files, first.files);
    assert_eq!(b.log, second.log);
    assert_eq!(b.files, second.files);
    assert_eq!(a.wall.as_millis(), first.wall.as_millis());
    assert_eq!(replay.version(), r.version(), "the recording carries the evolver version");
}

#[test]
fn recorded_failures_replay_as_failures() {
    let t = tempfile::tempdir().unwrap();
    let keep = t.path().join("rec");
    let bin = stand_in(t.path(), "ev", "echo 'some output'\nexit 7");
    let j = job("fail", "quit 0\n", &[], 10.0);
    let e1 = ProcessRunner::new(bin, Some(keep.clone())).run(&j).unwrap_err();
    let e2 = ReplayRunner::new(&keep).unwrap().run(&j).unwrap_err();
    assert_eq!(e1.to_string(), e2.to_string());
    // A recording without the job is an I/O error naming the log file.
    let e = ReplayRunner::new(&keep).unwrap().run(&job("other", "quit 0\n", &[], 1.0)).unwrap_err();
    assert!(e.to_string().contains("other.log"), "{e}");
    assert!(ReplayRunner::new(t.path().join("nope")).is_err());
}

#[test]
fn bad_job_names_are_rejected() {
    let r = ProcessRunner::new("/bin/true".into(), None);
    assert!(matches!(r.run(&job("../x", "", &[], 1.0)), Err(TrimerError::InvalidInput { .. })));
    assert!(matches!(r.run(&job("x", "", &["/etc/passwd"], 1.0)), Err(TrimerError::InvalidInput { .. })));
}

#[test]
fn garbage_output_is_a_parse_error_not_a_number() {
    let t = tempfile::tempdir().unwrap();
    let bin = stand_in(t.path(), "ev", "head -c 3000 /dev/urandom | tr -c 'a-z0-9 \\n' ' '\necho 'energy: 12.5'\necho 'TRIMER energy'");
    let run = ProcessRunner::new(bin.clone(), None).run(&job("g", "quit 0\n", &[], 10.0)).unwrap();
    // A key without a value: found, but unusable.
    let e = trimer::evolver::dump::parse_results(&run.log).unwrap().get("energy").unwrap_err();
    assert!(matches!(e, TrimerError::Parse { .. }), "{e:?}");
    assert!(e.to_string().contains("energy: 12.5"), "quotes the tail: {e}");
    let bin2 = stand_in(t.path(), "ev2", "echo 'TRIMER energy 1.0e'\necho done");
    let run = ProcessRunner::new(bin2, None).run(&job("g", "quit 0\n", &[], 10.0)).unwrap();
    assert!(trimer::evolver::dump::parse_results(&run.log).is_err());
    // The collected output file is garbage: the dump parser says so.
    let bin3 = stand_in(t.path(), "ev3", "echo 'not a dump' > g.dmp");
    let run = ProcessRunner::new(bin3, None).run(&job("g", "quit 0\n", &["g.dmp"], 10.0)).unwrap();
    assert!(matches!(trimer::evolver::dump::parse_dump(run.file("g.dmp").unwrap()), Err(TrimerError::Parse { .. })));
}

/// If trimer itself dies (e.g. SIGKILL, or Ctrl-C: evolver is in its own
/// process group so the terminal's signal does not reach it), the kernel kills
/// the evolver process. The test re-runs this test binary as the dying parent.
#[test]
fn evolver_dies_with_its_parent() {
    if let Some(dir) = std::env::var_os("TRIMER_TEST_PARENT_DIR") {
        let dir = PathBuf::from(dir);
        let bin = stand_in(&dir, "ev", &format!("trap '' TERM\necho $$ > {}/ev.pid\nwhile true; do sleep 1; done", dir.display()));
        let _ = ProcessRunner::new(bin, None).run(&job("orphan", "quit 0\n", &[], 1000.0));
        unreachable!("the parent is killed before the timeout");
    }
    let t = tempfile::tempdir().unwrap();
    let mut parent = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "evolver_dies_with_its_parent", "--test-threads=1"])
        .env("TRIMER_TEST_PARENT_DIR", t.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pid_file = t.path().join("ev.pid");
    let deadline = Instant::now() + Duration::from_secs(20);
    let ev: i32 = loop {
        if let Some(p) = std::fs::read_to_string(&pid_file).ok().and_then(|s| s.trim().parse().ok()) {
            break p;
        }
        assert!(Instant::now() < deadline, "stand-in never started");
        std::thread::sleep(Duration::from_millis(20));
    };
    parent.kill().unwrap();
    parent.wait().unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    while !is_dead(ev) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(is_dead(ev), "evolver stand-in {ev} outlived its parent");
}
