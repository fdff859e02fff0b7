//! Running Surface Evolver: the `EvolverRunner` trait, the real process runner
//! and a replay runner over recorded logs and dumps (so most tests need no
//! process).
//!
//! A job is a datafile plus a command script; the script writes its result files
//! (dumps) into the working directory under names listed in the job. A run
//! either returns the full log and those files, or a typed error that quotes the
//! tail of the log. A run past its timeout has its whole process group killed.
//!
//! Layout of a job directory (the same for a temporary directory, a `--keep`
//! subdirectory and a replay recording):
//! - `NAME.fe`, `NAME.cmd`: the inputs;
//! - `NAME.log`: evolver's stdout and stderr (written to a file, so a huge log
//!   can never block on a full pipe);
//! - `NAME.status`: how the process ended (`exit N`, `signal N` or `timeout S`)
//!   and the wall time, written by [`ProcessRunner`] so that [`ReplayRunner`]
//!   can replay failures too;
//! - the job's output files;
//! - and once per kept tree, `DIR/VERSION`: the `evolver -V` version line.
//!
//! With `keep = DIR`, job `NAME` runs in `DIR/NAME`, a second job of the same
//! name in `DIR/NAME-2`, and so on; [`ReplayRunner::new(DIR)`](ReplayRunner::new)
//! serves the k-th run of `NAME` from the same k-th directory, so a kept run is
//! a recording.
//!
//! Without `keep`, a job runs in a fresh `TMPDIR/trimer-evolver-*` directory
//! that is removed when the run ends, also when trimer is stopped by SIGINT or
//! SIGTERM (then the evolver's whole process group is killed first), and, at
//! the next start, when a `kill -9` left it behind: see [`crate::cleanup`].
//!
//! Every evolver process this thread ran adds its CPU time (user + system,
//! from `wait4`'s resource usage when it is reaped) to a per-thread counter,
//! [`thread_child_cpu_s`]: a diagram runs each task on one thread, so the
//! difference around a point is that point's evolver CPU, also while other
//! tasks run in parallel (the process-wide `RUSAGE_CHILDREN` cannot split it).
//!
//! A recording may keep any of its files gzip-compressed as `FILE.gz` (the
//! replay reads `FILE`, else `FILE.gz`; see [`read_recorded`]): evolver dumps
//! are text and shrink about threefold, which keeps the test recordings small.

use std::collections::{BTreeMap, HashMap};
use std::fs;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use crate::error::{Result, TrimerError, log_tail};

/// How many log lines an error quotes.
pub(crate) const LOG_TAIL_LINES: usize = 30;

/// Which evolver build to use (Debian: evolver-nox-d / -ld / -q).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// C `double` (about 15 digits): `evolver-nox-d`, or plain `evolver`.
    #[default]
    Double,
    /// C `long double`: `evolver-nox-ld`.
    Long,
    /// `__float128`: `evolver-nox-q` (slow).
    Quad,
}

impl Precision {
    /// Binary names to look for on the PATH, best first.
    pub(crate) fn candidates(self) -> &'static [&'static str] {
        match self {
            Precision::Double => &["evolver-nox-d", "evolver"],
            Precision::Long => &["evolver-nox-ld"],
            Precision::Quad => &["evolver-nox-q"],
        }
    }
}

/// One evolver invocation.
#[derive(Clone, Debug)]
pub struct EvolverJob {
    /// Short name, used for file names (`NAME.fe`, `NAME.cmd`, `NAME.log`).
    pub name: String,
    /// Contents of the .fe datafile.
    pub datafile: String,
    /// Contents of the command script (must end with `quit 0`).
    pub script: String,
    /// Files the script writes (relative to the working directory) to collect.
    pub outputs: Vec<String>,
    /// Wall-clock limit; past it the whole process group is killed.
    pub timeout: Duration,
}

/// What a finished run produced.
#[derive(Clone, Debug, Default)]
pub struct EvolverRun {
    /// stdout and stderr, interleaved as far as the OS allows.
    pub log: String,
    /// Collected output files by name.
    pub files: BTreeMap<String, String>,
    /// Wall-clock time of the run (as recorded, for a replay).
    pub wall: Duration,
}

impl EvolverRun {
    /// The content of output file `name`, or a `Parse` error quoting the log tail.
    pub fn file(&self, name: &str) -> Result<&str> {
        self.files.get(name).map(|s| s.as_str()).ok_or_else(|| TrimerError::Parse {
            what: format!("output file `{name}` is not among the collected outputs"),
            log_tail: log_tail(&self.log, LOG_TAIL_LINES),
        })
    }
}

/// Anything that can run an evolver job.
pub trait EvolverRunner {
    /// Runs one job to completion; any failure is a typed error quoting the log.
    fn run(&self, job: &EvolverJob) -> Result<EvolverRun>;
    /// The evolver version string, for provenance (None if unknown).
    fn version(&self) -> Option<String>;
    /// The binary path, for provenance (None for non-process runners).
    fn binary(&self) -> Option<PathBuf> {
        None
    }
}

/// Runs the real `evolver` binary in a temporary (or kept) directory.
#[derive(Clone, Debug)]
pub struct ProcessRunner {
    /// The evolver executable.
    pub(crate) binary: PathBuf,
    /// If set, every job runs in (and leaves behind) a subdirectory of this one.
    pub(crate) keep: Option<PathBuf>,
    version: OnceLock<Option<String>>,
}

impl ProcessRunner {
    /// A runner for a given binary path (not checked; see [`ProcessRunner::locate`]).
    pub fn new(binary: PathBuf, keep: Option<PathBuf>) -> Self {
        ProcessRunner { binary, keep, version: OnceLock::new() }
    }

    /// Finds the binary: `explicit` (from --evolver or TRIMER_EVOLVER) if given
    /// (a bare name is looked up on the PATH, a path must be an executable file),
    /// else the Debian binary for `precision` on the PATH (`evolver-nox-d`, then
    /// `evolver`, for double). Not found is [`TrimerError::EvolverNotFound`],
    /// whose message gives the install command.
    pub fn locate(explicit: Option<PathBuf>, precision: Precision, keep: Option<PathBuf>) -> Result<Self> {
        let binary = match explicit {
            Some(p) => {
                if p.components().count() == 1 && !p.as_os_str().is_empty() {
                    which::which(&p).map_err(|e| TrimerError::EvolverNotFound {
                        binary: p.display().to_string(),
                        detail: e.to_string(),
                    })?
                } else {
                    check_executable(&p)?;
                    p
                }
            }
            None => {
                let mut found = None;
                let mut last_err = String::new();
                for name in precision.candidates() {
                    match which::which(name) {
                        Ok(p) => {
                            found = Some(p);
                            break;
                        }
                        Err(e) => last_err = format!("{name}: {e}"),
                    }
                }
                found.ok_or_else(|| TrimerError::EvolverNotFound {
                    binary: precision.candidates().join(" or "),
                    detail: last_err,
                })?
            }
        };
        Ok(ProcessRunner::new(binary, keep))
    }

    fn not_found(&self, detail: impl Into<String>) -> TrimerError {
        TrimerError::EvolverNotFound { binary: self.binary.display().to_string(), detail: detail.into() }
    }

    /// Runs the job in `dir` (which must exist and be empty of the job's files).
    fn run_in(&self, job: &EvolverJob, dir: &Path) -> Result<EvolverRun> {
        let fe = format!("{}.fe", job.name);
        let cmd = format!("{}.cmd", job.name);
        let log_path = dir.join(format!("{}.log", job.name));
        write_file(&dir.join(&fe), &job.datafile)?;
        write_file(&dir.join(&cmd), &job.script)?;
        let log_file = fs::File::create(&log_path).map_err(|e| TrimerError::io(&log_path, e))?;
        let log_err = log_file.try_clone().map_err(|e| TrimerError::io(&log_path, e))?;
        let mut command = Command::new(&self.binary);
        command
            .arg("-x")
            .arg("-f")
            .arg(&cmd)
            .arg(&fe)
            .current_dir(dir)
            .stdin(Stdio::null())
            .stdout(log_file)
            .stderr(log_err);
        let start = Instant::now();
        let outcome = run_with_timeout(command, job.timeout).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound | std::io::ErrorKind::PermissionDenied => self.not_found(e.to_string()),
            _ => TrimerError::io(&self.binary, e),
        })?;
        let wall = start.elapsed();
        let status = match outcome {
            Outcome::Exited(st) => Status::from_exit(st),
            Outcome::TimedOut => Status::Timeout(job.timeout.as_secs_f64()),
        };
        write_file(&dir.join(format!("{}.status", job.name)), &status.record(wall))?;
        let log = read_lossy(&log_path)?;
        finish(job, dir, log, status, wall, |p| fs::read(p))
    }
}

fn check_executable(p: &Path) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    match fs::metadata(p) {
        Ok(m) if m.is_file() && m.permissions().mode() & 0o111 != 0 => Ok(()),
        Ok(_) => Err(TrimerError::EvolverNotFound {
            binary: p.display().to_string(),
            detail: "not an executable file".into(),
        }),
        Err(e) => Err(TrimerError::EvolverNotFound { binary: p.display().to_string(), detail: e.to_string() }),
    }
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    fs::write(path, text).map_err(|e| TrimerError::io(path, e))
}

fn read_lossy(path: &Path) -> Result<String> {
    let bytes = fs::read(path).map_err(|e| TrimerError::io(path, e))?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// Reads a file of a recording: `path` itself, or else its gzip-compressed
/// copy `path.gz` (decompressed); text is read lossily as UTF-8. A missing
/// file is the error of the plain path.
pub fn read_recorded(path: &Path) -> std::io::Result<String> {
    read_recorded_bytes(path).map(|b| String::from_utf8_lossy(&b).into_owned())
}

fn read_recorded_bytes(path: &Path) -> std::io::Result<Vec<u8>> {
    match fs::read(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let mut gz = path.as_os_str().to_owned();
            gz.push(".gz");
            let Ok(file) = fs::File::open(&gz) else { return Err(e) };
            let mut bytes = Vec::new();
            std::io::Read::read_to_end(&mut flate2::read::GzDecoder::new(file), &mut bytes)?;
            Ok(bytes)
        }
        other => other,
    }
}

/// Job names become file names: keep them plain.
fn check_job(job: &EvolverJob) -> Result<()> {
    let plain = |s: &str| {
        !s.is_empty()
            && s != "."
            && s != ".."
            && s.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
    };
    if !plain(&job.name) {
        return Err(TrimerError::invalid("evolver job name", &job.name, "letters, digits, '_', '-', '.' only"));
    }
    for o in &job.outputs {
        let ok = !o.is_empty()
            && !Path::new(o).is_absolute()
            && Path::new(o).components().all(|c| matches!(c, std::path::Component::Normal(_)));
        if !ok {
            return Err(TrimerError::invalid("evolver output file", o, "a relative path inside the job directory"));
        }
    }
    Ok(())
}

/// How an evolver process ended.
#[derive(Clone, Debug, PartialEq)]
enum Status {
    Exit(i32),
    Signal(i32),
    Timeout(f64),
}

impl Status {
    fn from_exit(st: ExitStatus) -> Status {
        match (st.code(), st.signal()) {
            (Some(c), _) => Status::Exit(c),
            (None, Some(s)) => Status::Signal(s),
            (None, None) => Status::Exit(-1),
        }
    }

    fn record(&self, wall: Duration) -> String {
        let first = match self {
            Status::Exit(c) => format!("exit {c}"),
            Status::Signal(s) => format!("signal {s}"),
            Status::Timeout(t) => format!("timeout {t}"),
        };
        format!("{first}\nwall_s {}\n", wall.as_secs_f64())
    }

    /// Parses a `NAME.status` file: (status, wall).
    fn parse(text: &str) -> Option<(Status, Duration)> {
        let mut status = None;
        let mut wall = Duration::ZERO;
        for line in text.lines() {
            let mut w = line.split_whitespace();
            match (w.next(), w.next()) {
                (Some("exit"), Some(v)) => status = Some(Status::Exit(v.parse().ok()?)),
                (Some("signal"), Some(v)) => status = Some(Status::Signal(v.parse().ok()?)),
                (Some("timeout"), Some(v)) => status = Some(Status::Timeout(v.parse().ok()?)),
                (Some("wall_s"), Some(v)) => wall = Duration::try_from_secs_f64(v.parse().ok()?).ok()?,
                _ => {}
            }
        }
        status.map(|s| (s, wall))
    }
}

fn signal_name(s: i32) -> &'static str {
    match s {
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGINT => "SIGINT",
        libc::SIGILL => "SIGILL",
        _ => "signal",
    }
}

/// The first line of the log where evolver reports an error (with `-x` it then
/// exits, but its exit code is the error number mod 256, which can be 0).
/// Echoed input (`Enter command:` / `more>` lines) is not an error report.
pub(crate) fn find_error_line(log: &str) -> Option<&str> {
    log.lines().map(str::trim).find(|l| {
        if l.starts_with("Enter command:") || l.starts_with("more>") {
            return false;
        }
        let upper_err = ["ERROR", "FATAL ERROR", "SYNTAX ERROR", "DATAFILE ERROR", "INTERNAL ERROR"]
            .iter()
            .any(|p| l.starts_with(p));
        upper_err
            || l.starts_with("Error")
            || l.starts_with("Internal error")
            || l.starts_with("syntax error")
            || l.starts_with("Cannot open datafile")
    })
}

/// Whether a script stopped early on purpose: a line `TRIMER fail ...` (a
/// geometry check failed) or `TRIMER burst ...` (the surface crossed its
/// mirror image) at the start of a log line, after which the script quits
/// cleanly without writing its later outputs. Such a run is returned with
/// the outputs it did write; the driver turns the line into a typed error.
pub(crate) fn stopped_early(log: &str) -> bool {
    log.lines().any(|l| l.starts_with("TRIMER fail ") || l.starts_with("TRIMER burst "))
}

/// Shared by the process and the replay runner: turns a finished (or recorded)
/// run into a result or a typed error.
fn finish(job: &EvolverJob, dir: &Path, log: String, status: Status, wall: Duration, read: fn(&Path) -> std::io::Result<Vec<u8>>) -> Result<EvolverRun> {
    let tail = || log_tail(&log, LOG_TAIL_LINES);
    // The script's last progress line (`TRIMER ...`) says how far it got,
    // which a tail full of warnings may no longer show.
    let progress = log.lines().rev().find(|l| l.starts_with("TRIMER ")).map(|l| l.trim().to_string());
    let signal = match status {
        Status::Signal(s) => Some(s),
        _ => None,
    };
    let failed = |reason: String| TrimerError::EvolverFailed {
        job: job.name.clone(),
        reason,
        last_progress: progress.clone(),
        log_tail: tail(),
        fault: super::faults::diagnose(&log, signal).map(Box::new),
    };
    let err_line = find_error_line(&log).map(|s| s.to_string());
    match status {
        Status::Timeout(seconds) => {
            return Err(TrimerError::EvolverTimeout { job: job.name.clone(), seconds, log_tail: tail() });
        }
        Status::Signal(s) => {
            return Err(failed(format!("evolver was killed by signal {s} ({})", signal_name(s))));
        }
        Status::Exit(c) if c != 0 => {
            let why = match &err_line {
                Some(l) => format!("evolver exited with status {c}; it reported: {l}"),
                None => format!("evolver exited with status {c}"),
            };
            return Err(failed(why));
        }
        Status::Exit(_) => {}
    }
    if let Some(l) = err_line {
        return Err(failed(format!("evolver reported an error: {l}")));
    }
    let stopped = stopped_early(&log);
    let mut files = BTreeMap::new();
    for o in &job.outputs {
        let p = dir.join(o);
        match read(&p) {
            Ok(bytes) => {
                files.insert(o.clone(), String::from_utf8_lossy(&bytes).into_owned());
            }
            // the script said why it stopped; the caller reads that line
            Err(_) if stopped => {}
            Err(e) => return Err(failed(format!("expected output file `{o}` was not written ({e})"))),
        }
    }
    Ok(EvolverRun { log, files, wall })
}

enum Outcome {
    Exited(ExitStatus),
    TimedOut,
}

/// Spawns `command` in its own process group and waits for it, polling, up to
/// `timeout`. On timeout the whole group gets SIGKILL (evolver traps SIGTERM).
/// After a normal exit, leftovers in the group are killed too. The leader is
/// reaped only after the group kill, so its pid (= the group id) cannot be
/// reused in between.
fn run_with_timeout(mut command: Command, timeout: Duration) -> std::io::Result<Outcome> {
    command.process_group(0);
    // Own process group: a Ctrl-C on the terminal no longer reaches evolver, so
    // have the kernel kill it if the thread that spawned it dies first.
    #[cfg(target_os = "linux")]
    // SAFETY: the closure runs in the forked child before exec and only makes
    // async-signal-safe calls (prctl, getppid, _exit).
    unsafe {
        let parent = libc::getpid();
        command.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong, 0, 0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
    // registered for the signal handler's kill (crate::cleanup)
    let (child, group) = crate::cleanup::spawn_in_group(&mut command)?;
    let pid = child.id() as libc::pid_t;
    let start = Instant::now();
    let mut pause = Duration::from_millis(1);
    loop {
        if exited_without_reaping(pid)? {
            // SAFETY: killpg only sends a signal; the group id is our child's pid,
            // still held by its unreaped zombie.
            unsafe { libc::killpg(pid, libc::SIGKILL) };
            drop(group);
            return Ok(Outcome::Exited(reap_counting_cpu(pid, child)?));
        }
        if start.elapsed() >= timeout {
            // SAFETY: as above; the leader is alive or a zombie, so the group id is ours.
            unsafe { libc::killpg(pid, libc::SIGKILL) };
            drop(group);
            let _ = reap_counting_cpu(pid, child)?;
            return Ok(Outcome::TimedOut);
        }
        let left = timeout.saturating_sub(start.elapsed());
        std::thread::sleep(pause.min(left).max(Duration::from_millis(1)));
        pause = (pause * 2).min(Duration::from_millis(50));
    }
}

thread_local! {
    /// CPU seconds of the evolver processes this thread reaped ([`thread_child_cpu_s`]).
    static CHILD_CPU_S: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) };
}

/// CPU time (user + system, seconds) of all evolver processes run and
/// reaped on this thread so far; the difference around a solve is its
/// evolver CPU (0 for replays and fakes, which start no process).
pub fn thread_child_cpu_s() -> f64 {
    CHILD_CPU_S.with(|c| c.get())
}

/// Reaps `child` (pid `pid`, exited or killed) with `wait4`, adding its CPU
/// time to this thread's counter, and returns its exit status.
fn reap_counting_cpu(pid: libc::pid_t, child: std::process::Child) -> std::io::Result<ExitStatus> {
    let mut status: libc::c_int = 0;
    // SAFETY: a zeroed rusage is a valid out-parameter for wait4.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: wait4 on our own unreaped child; `child` is not waited on
        // afterwards (std's Child neither waits nor kills on drop).
        let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
        if r == pid {
            break;
        }
        let e = std::io::Error::last_os_error();
        if e.kind() != std::io::ErrorKind::Interrupted {
            return Err(e);
        }
    }
    drop(child);
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    CHILD_CPU_S.with(|c| c.set(c.get() + secs(usage.ru_utime) + secs(usage.ru_stime)));
    Ok(ExitStatus::from_raw(status))
}

/// True once the process has exited (it stays a zombie: not reaped).
fn exited_without_reaping(pid: libc::pid_t) -> std::io::Result<bool> {
    // SAFETY: a zeroed siginfo_t is a valid out-parameter for waitid.
    let mut info: libc::siginfo_t = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: waitid on our own child with WNOWAIT leaves it waitable.
        let r = unsafe {
            libc::waitid(libc::P_PID, pid as libc::id_t, &mut info, libc::WEXITED | libc::WNOHANG | libc::WNOWAIT)
        };
        if r == 0 {
            // SAFETY: after a successful waitid the pid field is initialised (0 if nothing changed).
            return Ok(unsafe { info.si_pid() } != 0);
        }
        let e = std::io::Error::last_os_error();
        if e.kind() != std::io::ErrorKind::Interrupted {
            return Err(e);
        }
    }
}

/// Creates a fresh subdirectory `base/NAME`, `base/NAME-2`, ... and returns it.
fn fresh_subdir(base: &Path, name: &str) -> Result<PathBuf> {
    fs::create_dir_all(base).map_err(|e| TrimerError::io(base, e))?;
    for k in 1.. {
        let d = base.join(run_dir_name(name, k));
        match fs::create_dir(&d) {
            Ok(()) => return Ok(d),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(TrimerError::io(&d, e)),
        }
    }
    unreachable!("an unbounded range does not end")
}

/// Directory name of the k-th run (1-based) of job `name` in a kept/recorded tree.
fn run_dir_name(name: &str, k: usize) -> String {
    if k == 1 { name.to_string() } else { format!("{name}-{k}") }
}

impl EvolverRunner for ProcessRunner {
    fn run(&self, job: &EvolverJob) -> Result<EvolverRun> {
        check_job(job)?;
        crate::progress::report(crate::progress::Event::Stage(format!("evolver job {}", job.name)));
        match &self.keep {
            Some(base) => {
                let dir = fresh_subdir(base, &job.name)?;
                // Make the kept tree a complete recording for ReplayRunner.
                let version_file = base.join("VERSION");
                if let (false, Some(v)) = (version_file.exists(), self.version()) {
                    write_file(&version_file, &format!("{v}\n"))?;
                }
                self.run_in(job, &dir)
            }
            None => {
                // once per process: the run directories of killed runs go
                static STALE: std::sync::Once = std::sync::Once::new();
                STALE.call_once(|| {
                    crate::cleanup::remove_stale_run_dirs(&std::env::temp_dir());
                });
                let tmp = crate::cleanup::RunDir::new()?;
                self.run_in(job, tmp.path())
            }
        }
    }

    /// Runs `BINARY -V` once (5 s limit) and returns its version line, cached.
    fn version(&self) -> Option<String> {
        self.version
            .get_or_init(|| {
                let tmp = crate::cleanup::RunDir::new().ok()?;
                let log_path = tmp.path().join("version.log");
                let f = fs::File::create(&log_path).ok()?;
                let mut c = Command::new(&self.binary);
                c.arg("-V").current_dir(tmp.path()).stdin(Stdio::null()).stdout(f.try_clone().ok()?).stderr(f);
                match run_with_timeout(c, Duration::from_secs(5)).ok()? {
                    Outcome::Exited(_) => {}
                    Outcome::TimedOut => return None,
                }
                let text = read_lossy(&log_path).ok()?;
                version_line(&text)
            })
            .clone()
    }

    fn binary(&self) -> Option<PathBuf> {
        Some(self.binary.clone())
    }
}

/// Extracts the version line from `evolver -V` output, e.g.
/// `Surface Evolver Version 2.70a (Debian 2.70+ds-8+b1), August 27, 2013, 64-bit.`
pub(crate) fn version_line(text: &str) -> Option<String> {
    let lines = || text.lines().map(str::trim);
    lines()
        .find(|l| l.starts_with("Surface Evolver Version"))
        .or_else(|| lines().find(|l| l.contains("Surface Evolver")))
        .map(|l| l.to_string())
}

/// Serves recorded runs from a directory laid out as a `--keep` directory (see
/// the module docs): the k-th run of job `NAME` is read from `DIR/NAME` (k = 1),
/// `DIR/NAME-k` (k > 1), or, if there is no such subdirectory, from `DIR`
/// itself; any of its files may be stored as `FILE.gz` ([`read_recorded`]).
/// Recorded failures replay as the same errors. The job's datafile and
/// script are not compared with the recording.
#[derive(Debug)]
pub struct ReplayRunner {
    /// The recording's root directory.
    pub(crate) dir: PathBuf,
    counts: Mutex<HashMap<String, usize>>,
    version: Option<String>,
}

impl ReplayRunner {
    /// A replay runner over the recording in `dir` (which must exist).
    pub fn new(dir: impl Into<PathBuf>) -> Result<Self> {
        let dir = dir.into();
        if !dir.is_dir() {
            return Err(TrimerError::io(
                &dir,
                std::io::Error::new(std::io::ErrorKind::NotFound, "replay directory does not exist"),
            ));
        }
        let version = fs::read_to_string(dir.join("VERSION")).ok().map(|s| s.trim().to_string());
        Ok(ReplayRunner { dir, counts: Mutex::new(HashMap::new()), version })
    }

    fn job_dir(&self, name: &str) -> PathBuf {
        let k = {
            let mut counts = self.counts.lock().unwrap_or_else(|p| p.into_inner());
            let c = counts.entry(name.to_string()).or_insert(0);
            *c += 1;
            *c
        };
        let sub = self.dir.join(run_dir_name(name, k));
        if sub.is_dir() { sub } else { self.dir.clone() }
    }
}

impl EvolverRunner for ReplayRunner {
    fn run(&self, job: &EvolverJob) -> Result<EvolverRun> {
        check_job(job)?;
        let dir = self.job_dir(&job.name);
        let log_path = dir.join(format!("{}.log", job.name));
        let log = read_recorded(&log_path).map_err(|e| TrimerError::io(&log_path, e))?;
        let (status, wall) = read_recorded(&dir.join(format!("{}.status", job.name)))
            .ok()
            .and_then(|t| Status::parse(&t))
            .unwrap_or((Status::Exit(0), Duration::ZERO));
        finish(job, &dir, log, status, wall, read_recorded_bytes)
    }

    /// The content of `DIR/VERSION` if the recording has one.
    fn version(&self) -> Option<String> {
        self.version.clone()
    }
}

/// A runner backed by a closure, for unit tests of code that drives evolver.
pub struct FnRunner<F: Fn(&EvolverJob) -> Result<EvolverRun>> {
    /// Called for every job.
    pub(crate) f: F,
}

impl<F: Fn(&EvolverJob) -> Result<EvolverRun>> FnRunner<F> {
    /// Wraps `f`.
    pub fn new(f: F) -> Self {
        FnRunner { f }
    }
}

impl<F: Fn(&EvolverJob) -> Result<EvolverRun>> EvolverRunner for FnRunner<F> {
    fn run(&self, job: &EvolverJob) -> Result<EvolverRun> {
        (self.f)(job)
    }
    fn version(&self) -> Option<String> {
        Some("mock".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_lines_are_found_and_echoes_ignored() {
        assert_eq!(find_error_line("a\nERROR 1157: Facet 6: edge -77 is not defined.\n"), Some("ERROR 1157: Facet 6: edge -77 is not defined."));
        assert_eq!(find_error_line("x.cmd Line 3:\nsyntax error\n"), Some("syntax error"));
        assert_eq!(find_error_line("Enter command: printf \"ERROR\\n\"\nok\n"), None);
        assert_eq!(find_error_line("WARNING 1792: doesn't converge\n"), None);
    }

    #[test]
    fn status_round_trips() {
        for s in [Status::Exit(0), Status::Exit(133), Status::Signal(11), Status::Timeout(2.5)] {
            let (t, w) = Status::parse(&s.record(Duration::from_millis(1500))).unwrap();
            assert_eq!(t, s);
            assert_eq!(w, Duration::from_millis(1500));
        }
    }

    #[test]
    fn recorded_files_are_read_plain_or_gzipped() {
        use std::io::Write;
        let t = tempfile::tempdir().unwrap();
        fs::write(t.path().join("a.log"), "plain\n").unwrap();
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        gz.write_all(b"TRIMER level 0 1 2\n").unwrap();
        fs::write(t.path().join("b.dmp.gz"), gz.finish().unwrap()).unwrap();
        assert_eq!(read_recorded(&t.path().join("a.log")).unwrap(), "plain\n");
        assert_eq!(read_recorded(&t.path().join("b.dmp")).unwrap(), "TRIMER level 0 1 2\n");
        let e = read_recorded(&t.path().join("c.dmp")).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::NotFound);
    }

    #[test]
    fn version_line_extracted() {
        let t = "evolver - Surface Evolver 2.70a\nCopyright\n\n*Banner*\nSurface Evolver Version 2.70a (Debian), 64-bit.\n";
        assert_eq!(version_line(t).unwrap(), "Surface Evolver Version 2.70a (Debian), 64-bit.");
    }
}
