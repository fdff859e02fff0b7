//! What an interrupted run must not leave behind: evolver process groups,
//! evolver run directories and half-written output files.
//!
//! Everything that must go when `trimer` is stopped by SIGINT or SIGTERM is
//! registered here while it exists: a [`GroupGuard`] for a running evolver's
//! process group, a [`PathGuard`] for a temporary directory or file. The first
//! registration starts a thread that waits for those two signals (through
//! `signal-hook`: a handler may only do async-signal-safe work, so the crate's
//! self-pipe hands the signal to an ordinary thread, which may lock, kill and
//! remove files). On a signal that thread SIGKILLs every registered process
//! group (evolver traps SIGTERM, and a multi-process wrapper's grandchildren
//! are in the same group), removes every registered path, and exits with the
//! shell's code for death by that signal: 128 + 2 = 130 for SIGINT, 128 + 15 =
//! 143 for SIGTERM. It holds the registry's lock until the exit, so nothing
//! registers behind its back; a spawn happens under the same lock
//! ([`spawn_in_group`]), so no evolver is ever started that the thread cannot
//! see.
//!
//! SIGKILL cannot be caught: a `kill -9` leaves the run directory. Each one
//! therefore records its owner ([`OWNER_FILE`]: pid and the kernel's start
//! time of that process), and [`remove_stale_run_dirs`] removes, at the next
//! start, the directories whose owner is no longer running. A directory of a
//! live process, or one without an owner file, is never touched. (An evolver
//! killed along with its parent dies by `PR_SET_PDEATHSIG`, see
//! [`crate::evolver::runner`].)

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::sync::{Mutex, MutexGuard, Once};

use crate::error::{Result, TrimerError};

/// The prefix of evolver run directories in the temporary directory.
pub const RUN_DIR_PREFIX: &str = "trimer-evolver-";

/// The file in a run directory naming its owner: `pid START`, START being
/// field 22 of `/proc/PID/stat` (so a reused pid is not mistaken for the owner).
pub const OWNER_FILE: &str = "trimer-owner";

#[derive(Default)]
struct Registry {
    groups: Vec<libc::pid_t>,
    paths: Vec<PathBuf>,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry { groups: Vec::new(), paths: Vec::new() });
static HANDLER: Once = Once::new();

fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(|p| p.into_inner())
}

/// Starts the signal thread (once). If the handler cannot be installed the
/// process keeps the default action (death by the signal), and the stale-
/// directory sweep of the next start still cleans up.
fn install() {
    HANDLER.call_once(|| {
        let Ok(mut signals) = signal_hook::iterator::Signals::new([libc::SIGINT, libc::SIGTERM]) else { return };
        let spawned = std::thread::Builder::new().name("trimer-signals".into()).spawn(move || {
            if let Some(sig) = signals.forever().next() {
                let reg = registry();
                for &g in &reg.groups {
                    // SAFETY: killpg only sends a signal; a registered group's
                    // leader is not yet reaped, so the id is still ours.
                    unsafe { libc::killpg(g, libc::SIGKILL) };
                }
                for p in &reg.paths {
                    remove_path(p);
                }
                std::process::exit(128 + sig);
            }
        });
        drop(spawned);
    });
}

fn remove_path(p: &Path) {
    if p.is_dir() {
        // a second pass catches a file the dying run wrote during the first
        if fs::remove_dir_all(p).is_err() {
            let _ = fs::remove_dir_all(p);
        }
    } else {
        let _ = fs::remove_file(p);
    }
}

/// A registered path: removed on SIGINT/SIGTERM while the guard lives.
/// Dropping the guard only unregisters (the owner removes or keeps the path).
#[derive(Debug)]
pub struct PathGuard {
    path: PathBuf,
}

impl PathGuard {
    pub fn new(path: impl Into<PathBuf>) -> PathGuard {
        install();
        let path = path.into();
        registry().paths.push(path.clone());
        PathGuard { path }
    }
}

impl Drop for PathGuard {
    fn drop(&mut self) {
        let mut reg = registry();
        if let Some(i) = reg.paths.iter().position(|p| *p == self.path) {
            reg.paths.swap_remove(i);
        }
    }
}

/// A registered process group: SIGKILLed on SIGINT/SIGTERM while the guard
/// lives. Drop it after the group is killed and before its leader is reaped
/// (after the reap the id may be reused).
#[derive(Debug)]
pub struct GroupGuard {
    group: libc::pid_t,
}

impl Drop for GroupGuard {
    fn drop(&mut self) {
        let mut reg = registry();
        if let Some(i) = reg.groups.iter().position(|g| *g == self.group) {
            reg.groups.swap_remove(i);
        }
    }
}

/// Spawns `command`, which must put itself into a new process group
/// (`process_group(0)`), and registers that group, both under the registry's
/// lock: a signal arriving during the spawn is handled after it, with the
/// group known.
pub fn spawn_in_group(command: &mut Command) -> std::io::Result<(Child, GroupGuard)> {
    install();
    let mut reg = registry();
    let child = command.spawn()?;
    let group = child.id() as libc::pid_t;
    reg.groups.push(group);
    Ok((child, GroupGuard { group }))
}

/// A fresh run directory `TMPDIR/trimer-evolver-XXXXXX` with its owner file,
/// registered for removal on a signal; removed when dropped.
#[derive(Debug)]
pub struct RunDir {
    // field order: unregister only after the directory is gone
    dir: tempfile::TempDir,
    _guard: PathGuard,
}

impl RunDir {
    pub fn new() -> Result<RunDir> {
        let base = std::env::temp_dir();
        let dir = tempfile::Builder::new().prefix(RUN_DIR_PREFIX).tempdir_in(&base).map_err(|e| TrimerError::io(&base, e))?;
        let guard = PathGuard::new(dir.path());
        let owner = dir.path().join(OWNER_FILE);
        fs::write(&owner, owner_line(std::process::id() as libc::pid_t)).map_err(|e| TrimerError::io(&owner, e))?;
        Ok(RunDir { dir, _guard: guard })
    }

    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

/// `pid START\n` for a live process (START empty if /proc cannot tell).
fn owner_line(pid: libc::pid_t) -> String {
    format!("{pid} {}\n", start_time(pid).unwrap_or_default())
}

/// Field 22 of `/proc/PID/stat`: when the process started, in clock ticks since boot.
fn start_time(pid: libc::pid_t) -> Option<String> {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // the command name (field 2) is in parentheses and may hold spaces
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19).map(str::to_string)
}

/// Whether the owner recorded as `pid START` is still running: the pid exists
/// (and is no zombie) with the same start time. Unreadable is "running".
fn owner_alive(line: &str) -> bool {
    let mut w = line.split_whitespace();
    let Some(Ok(pid)) = w.next().map(str::parse::<libc::pid_t>) else { return true };
    if pid <= 0 {
        return true;
    }
    // SAFETY: signal 0 only checks that the process exists.
    if unsafe { libc::kill(pid, 0) } != 0 && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH) {
        return false;
    }
    let Ok(stat) = fs::read_to_string(format!("/proc/{pid}/stat")) else { return true };
    let zombie = stat.rfind(')').is_some_and(|i| stat[i + 1..].split_whitespace().next() == Some("Z"));
    if zombie {
        return false;
    }
    match (w.next(), start_time(pid)) {
        (Some(recorded), Some(now)) => recorded == now,
        _ => true,
    }
}

/// Removes the run directories in `base` whose recorded owner is no longer
/// running (left by a `kill -9`); returns how many. Directories without an
/// owner file, or whose owner runs, are left alone.
pub fn remove_stale_run_dirs(base: &Path) -> usize {
    let Ok(entries) = fs::read_dir(base) else { return 0 };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name();
        if !name.to_string_lossy().starts_with(RUN_DIR_PREFIX) || !e.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let Ok(owner) = fs::read_to_string(e.path().join(OWNER_FILE)) else { continue };
        if !owner_alive(&owner) && fs::remove_dir_all(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn owners_are_told_alive_or_gone() {
        let me = std::process::id() as libc::pid_t;
        assert!(owner_alive(&owner_line(me)));
        // the same pid with another start time is a reused pid: gone
        assert!(!owner_alive(&format!("{me} 1\n")));
        let mut child = Command::new("true").spawn().unwrap();
        let pid = child.id() as libc::pid_t;
        child.wait().unwrap();
        assert!(!owner_alive(&format!("{pid} 5\n")));
        assert!(owner_alive("garbage"), "an unreadable owner is left alone");
    }
}
