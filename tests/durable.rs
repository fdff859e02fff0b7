//! What a failed, interrupted or concurrent run leaves behind: `trimer table`
//! keeps an old table when it fails; SIGINT/SIGTERM kill the evolver's whole
//! process group and remove its run directory; a `kill -9`'s directory goes at
//! the next start; a sweep's output is locked against a second writer; a
//! corrupt row is reported by its line and `--repair` drops it; options the
//! command cannot honour are refused before any work.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn trimer_in(tmpdir: &Path, evolver: Option<&Path>, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_trimer"));
    c.args(args).env("TMPDIR", tmpdir).env("TRIMER_EVOLVER", evolver.unwrap_or(Path::new("/nonexistent/evolver")));
    c
}

fn output(mut c: Command) -> (i32, String, String) {
    let out = c.output().expect("run trimer");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn trimer(args: &[&str]) -> (i32, String, String) {
    let t = tempfile::tempdir().unwrap();
    output(trimer_in(t.path(), None, args))
}

/// A fake `evolver`: answers `-V`, else runs `body`.
fn fake_evolver(dir: &Path, body: &str) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let bin = dir.join("evolver");
    std::fs::write(&bin, format!("#!/bin/sh\nif [ \"$1\" = -V ]; then echo 'Surface Evolver Version fake'; exit 0; fi\n{body}\n")).unwrap();
    std::fs::set_permissions(&bin, std::fs::Permissions::from_mode(0o755)).unwrap();
    bin
}

fn run_dirs(tmpdir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(tmpdir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("trimer-evolver-"))
        .collect();
    v.sort();
    v
}

/// Waits (up to a generous minute: the machine is shared) until `f` holds.
fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < Duration::from_secs(60), "gave up waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A process that no longer runs (gone, or a zombie nobody reaps).
fn gone(pid: i32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        Ok(stat) => stat[stat.rfind(')').unwrap() + 1..].split_whitespace().next() == Some("Z"),
    }
}

fn read_pid(path: &Path) -> Option<i32> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: sends a signal to our own child process.
    assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
}

#[test]
fn a_table_with_a_bad_angle_is_refused_at_once_and_the_old_table_stays() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("table.csv");
    std::fs::write(&out, "an older table\n").unwrap();
    let o = out.to_str().unwrap();
    // theta 95 is the last value of a 10,000-row grid: refused before row 1
    let (code, stdout, err) = trimer(&["table", "--out", o, "--gaps", "0:0.3:25", "--volumes", "1e-4:0.1:20:log", "--thetas", "0,5,95"]);
    assert_eq!(code, 2, "{err}");
    assert!(stdout.is_empty());
    assert!(err.contains("thetas") && err.contains("95") && err.contains("[0, 90)"), "{err}");
    for (flag, grid, field) in [("--gaps", "0,-0.1", "gaps"), ("--volumes", "0.01,0", "volumes")] {
        let (code, _, err) = trimer(&["table", "--out", o, flag, grid]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(field), "{err}");
    }
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "an older table\n");
    let missing = t.path().join("no/such/dir/table.csv");
    let (code, _, err) = trimer(&["table", "--out", missing.to_str().unwrap(), "--gaps", "0", "--volumes", "0.05", "--thetas", "5"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("does not exist"), "{err}");
    // a good table replaces the old one whole, and leaves no temporary file
    let (code, _, err) = trimer(&["table", "--out", o, "--gaps", "0,0.1", "--volumes", "0.05", "--thetas", "5"]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), 3, "{text}");
    assert!(rows[0].starts_with("s,V,theta_deg,status,F12"));
    let f12: f64 = rows[1].split(',').nth(4).unwrap().parse().unwrap();
    // the exact bridge at contact, V = 0.05, theta = 5 deg (trimer bench axisym's reference)
    assert!((f12 - 5.14645).abs() < 1e-4, "F12 = {f12}");
    assert_eq!(std::fs::read_dir(t.path()).unwrap().count(), 1, "a temporary file was left");
}

#[test]
fn sigint_and_sigterm_kill_the_evolver_group_and_remove_the_run_directory() {
    for (sig, code) in [(libc::SIGTERM, 143), (libc::SIGINT, 130)] {
        let t = tempfile::tempdir().unwrap();
        let tmpdir = t.path().join("tmp");
        let pids = t.path().join("pids");
        std::fs::create_dir_all(&tmpdir).unwrap();
        std::fs::create_dir_all(&pids).unwrap();
        // a multi-process wrapper: evolver's grandchild sleeps in the background
        let bin = fake_evolver(t.path(), &format!("sleep 300 &\necho $! > {0}/grandchild\necho $$ > {0}/evolver\nwait", pids.display()));
        let mut c = trimer_in(&tmpdir, Some(&bin), &["solve", "--gaps", "0.1", "--volume", "0.05"]);
        let mut child = c.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
        wait_for("the fake evolver to start", || read_pid(&pids.join("grandchild")).is_some() && read_pid(&pids.join("evolver")).is_some());
        assert_eq!(run_dirs(&tmpdir).len(), 1, "the run directory exists while evolver runs");
        signal(&child, sig);
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(code), "signal {sig}: {status:?}");
        assert_eq!(run_dirs(&tmpdir), Vec::<String>::new(), "signal {sig} left the run directory");
        for who in ["evolver", "grandchild"] {
            let pid = read_pid(&pids.join(who)).unwrap();
            wait_for(&format!("the {who} (pid {pid}) to die after signal {sig}"), || gone(pid));
        }
    }
}

#[test]
fn a_kill_9_leaves_a_run_directory_that_the_next_start_removes() {
    let t = tempfile::tempdir().unwrap();
    let tmpdir = t.path().join("tmp");
    std::fs::create_dir_all(&tmpdir).unwrap();
    let started = t.path().join("started");
    let sleeper = fake_evolver(&t.path().join(""), &format!("echo $$ > {}\nexec sleep 300", started.display()));
    let mut child = trimer_in(&tmpdir, Some(&sleeper), &["solve", "--gaps", "0.1", "--volume", "0.05"]).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    wait_for("the fake evolver to start", || read_pid(&started).is_some());
    signal(&child, libc::SIGKILL);
    child.wait().unwrap();
    let left = run_dirs(&tmpdir);
    assert_eq!(left.len(), 1, "kill -9 cannot be caught: its directory stays until the next start");
    let evolver = read_pid(&started).unwrap();
    wait_for("the orphaned evolver to die (PR_SET_PDEATHSIG)", || gone(evolver));
    // beside it: a directory of a live owner (this test) and one without an owner file
    let me = std::process::id();
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap();
    let start = stat[stat.rfind(')').unwrap() + 1..].split_whitespace().nth(19).unwrap().to_string();
    let live = tmpdir.join("trimer-evolver-live");
    std::fs::create_dir(&live).unwrap();
    std::fs::write(live.join("trimer-owner"), format!("{me} {start}\n")).unwrap();
    let unowned = tmpdir.join("trimer-evolver-unowned");
    std::fs::create_dir(&unowned).unwrap();
    // the next run (its evolver fails at once) cleans up the dead one only
    let failing = t.path().join("failing");
    std::fs::create_dir(&failing).unwrap();
    let bin = fake_evolver(&failing, "echo 'ERROR 1000: simulated failure'\nexit 1");
    let (code, _, err) = output(trimer_in(&tmpdir, Some(&bin), &["solve", "--gaps", "0.1", "--volume", "0.05"]));
    assert_eq!(code, 4, "{err}");
    assert_eq!(run_dirs(&tmpdir), vec!["trimer-evolver-live".to_string(), "trimer-evolver-unowned".to_string()]);
}

const SWEEP: [&str; 12] = ["sweep", "--param", "gap", "--from", "0", "--to", "0.2", "--steps", "4", "--volume", "0.05", "--out"];

#[test]
fn a_second_sweep_on_the_same_output_is_refused_naming_the_holder() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sweep.csv");
    let o = out.to_str().unwrap();
    let started = t.path().join("started");
    let bin = fake_evolver(t.path(), &format!("echo $$ > {}\nexec sleep 300", started.display()));
    let mut args = SWEEP.to_vec();
    args.extend([o, "--engine", "evolver"]);
    let mut first = trimer_in(t.path(), Some(&bin), &args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    wait_for("the first sweep's evolver", || read_pid(&started).is_some());
    let before = std::fs::read(&out).unwrap();
    let (code, _, err) = output(trimer_in(t.path(), Some(&bin), &args));
    assert_eq!(code, 6, "{err}");
    assert!(err.contains(o) && err.contains(&format!("pid {}", first.id())), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), before, "the refused sweep touched the file");
    signal(&first, libc::SIGTERM);
    assert_eq!(first.wait().unwrap().code(), Some(143));
    // the lock died with its holder: the same sweep runs again (its evolver
    // now fails at once, which the sweep records as the end of the branch)
    let failing = t.path().join("failing");
    std::fs::create_dir(&failing).unwrap();
    let bin = fake_evolver(&failing, "echo 'ERROR 1000: simulated failure'\nexit 1");
    let (code, _, err) = output(trimer_in(t.path(), Some(&bin), &args));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("1 new rows"), "{err}");
}

#[test]
fn a_second_writer_in_the_same_process_is_refused_too() {
    use trimer::sweep::{Direction, Format, Param, SweepFile, SweepSpec};
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("s.jsonl");
    let spec = SweepSpec {
        param: Param::Gap,
        from: 0.0,
        to: 0.2,
        steps: 2,
        direction: Direction::Forward,
        morphology: trimer::Morphology::Bridge,
        gaps: vec![],
        pair: 0,
        control: Some(trimer::Control::Volume(0.05)),
        theta_deg: 5.0,
        engine: trimer::solution::EngineKind::Axisym,
        bisect_tol: 1e-6,
        format: Format::JsonLines,
        engine_settings: None,
    }
    .validated()
    .unwrap();
    let held = SweepFile::open(&out, &spec).unwrap();
    match SweepFile::open(&out, &spec) {
        Err(trimer::TrimerError::OutputLocked { holder, .. }) => assert_eq!(holder, Some(std::process::id())),
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("two writers on one sweep file"),
    }
    drop(held);
    assert!(SweepFile::open(&out, &spec).is_ok(), "the lock goes with its file");
}

#[test]
fn a_corrupt_row_is_named_by_its_line_and_repair_drops_a_corrupt_last_row() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sweep.csv");
    let o = out.to_str().unwrap();
    let mut args = SWEEP.to_vec();
    args.push(o);
    let (code, _, err) = trimer(&args);
    assert_eq!(code, 0, "{err}");
    let good = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = good.lines().collect();
    assert_eq!(lines.len(), 2 + 5, "header, columns, 5 points: {good}");
    // the last row damaged (a bad sector, an editor): line 7 of the file
    let damaged = format!("{}\n3,forward,point,garbage\n", lines[..6].join("\n"));
    std::fs::write(&out, &damaged).unwrap();
    let (code, _, err) = trimer(&args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("line 7") && err.contains("--repair"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), damaged, "refused, the file is untouched");
    let mut repair = args.clone();
    repair.push("--repair");
    let (code, _, err) = trimer(&repair);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("corrupt line 7"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), good, "the repaired sweep is the uninterrupted one");
    // a corrupt row with rows after it is not cut silently, even with --repair
    let middle = good.replacen(lines[3], "0,forward,pt", 1);
    std::fs::write(&out, &middle).unwrap();
    for a in [&args, &repair] {
        let (code, _, err) = trimer(a);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("line 4") && err.contains("by hand"), "{err}");
    }
    assert_eq!(std::fs::read_to_string(&out).unwrap(), middle);
}

#[test]
fn sweep_and_bench_options_that_do_not_apply_are_refused_before_any_work() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("never.csv");
    let o = out.to_str().unwrap();
    let keep = t.path().join("keep");
    let k = keep.to_str().unwrap();
    let cases: [(&[&str], &[&str]); 10] = [
        (&["--pair", "13"], &["pair", "three-bead"]),
        (&["--full"], &["axisym", "--full"]),
        (&["--keep", k], &["axisym", "--keep"]),
        (&["--timeout", "5"], &["axisym", "--timeout"]),
        (&["--check-energy"], &["axisym", "--check-energy"]),
        (&["--max-refinements", "2"], &["axisym", "--max-refinements"]),
        (&["--evolver", "/bin/true"], &["axisym", "--evolver"]),
        (&["--precision", "long"], &["axisym", "--precision"]),
        (&["--cold"], &["axisym", "--cold"]),
        (&["--tol", "1e-4"], &["axisym", "--tol"]),
    ];
    for (extra, needles) in cases {
        let mut a = SWEEP.to_vec();
        a.push(o);
        a.extend(extra);
        let (code, stdout, err) = trimer(&a);
        assert_eq!(code, 2, "{a:?}: {err}");
        assert!(stdout.is_empty());
        for n in needles {
            assert!(err.contains(n), "{a:?}: {n:?} not in {err}");
        }
        assert!(!out.exists() && !keep.exists(), "{a:?} did work");
    }
    // --pair of a three-bead sweep that does not move a gap
    let (code, _, err) = trimer(&["sweep", "--param", "volume", "--from", "0.01", "--to", "0.02", "--steps", "2", "--gaps", "0.1,0.1,0.1", "--morphology", "bridges", "--pair", "13", "--out", o]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("pair") && err.contains("gap sweep"), "{err}");
    // the same options with the evolver engine pass the check (and then need evolver: exit 6)
    let mut a = SWEEP.to_vec();
    a.extend([o, "--engine", "evolver", "--tol", "1e-4", "--cold"]);
    assert_eq!(trimer(&a).0, 6);
    for (args, needles) in [
        (&["bench", "axisym", "--full"][..], &["axisym", "--full"][..]),
        (&["bench", "closed-form", "--timeout", "5"], &["closed-form", "--timeout"]),
        (&["bench", "bridge", "--check-energy"], &["evolver", "--check-energy"]),
        (&["bench", "minimizer", "--full"], &["rust", "--full"]),
        (&["bench", "minimizer", "--max-refinements", "4"], &["max-refinements", "0..=2 or 0..=3"]),
        (&["bench", "bridge", "--max-refinements", "6"], &["max-refinements", "5"]),
        (&["bench", "trimer", "--max-refinements", "5"], &["max-refinements", "2 or 3"]),
        (&["bench", "axisym", "--matrix", "validation"], &["matrix", "bench calibrate"]),
        (&["bench", "bridge", "--csv", o], &["csv", "bench calibrate"]),
        (&["bench", "calibrate", "--matrix", "training", "--replay", o], &["matrix", "replay"]),
    ] {
        let (code, stdout, err) = trimer(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(stdout.is_empty(), "{args:?} ran: {stdout}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: {n:?} not in {err}");
        }
        assert!(!out.exists(), "{args:?} wrote {o}");
    }
}
