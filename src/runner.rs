//! Running Surface Evolver: the `EvolverRunner` trait, the real process runner
//! and a replay runner over recorded logs and dumps (so most tests need no
//! process).
//!
//! A job is a datafile plus a command script; the script writes its result files
//! (dumps) into the working directory under names listed in the job. A run
//! either returns the full log and those files, or a typed error that quotes the
//! tail of the log. A run past its timeout has its whole process group killed.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use crate::error::Result;

/// Which evolver build to use (Debian: evolver-nox-d / -ld / -q).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    #[default]
    Double,
    Long,
    Quad,
}

impl Precision {
    /// The Debian binary name for this precision.
    pub fn binary_name(self) -> &'static str {
        match self {
            Precision::Double => "evolver-nox-d",
            Precision::Long => "evolver-nox-ld",
            Precision::Quad => "evolver-nox-q",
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
    pub wall: Duration,
}

/// Anything that can run an evolver job.
pub trait EvolverRunner {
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
    pub binary: PathBuf,
    pub keep: Option<PathBuf>,
}

impl ProcessRunner {
    /// Finds the binary: `explicit` (from --evolver or TRIMER_EVOLVER) if given,
    /// else the Debian binary for `precision` on the PATH (`evolver` for double).
    pub fn locate(explicit: Option<PathBuf>, precision: Precision, keep: Option<PathBuf>) -> Result<Self> {
        let binary = match explicit {
            Some(p) => which::which(&p).map_err(|e| crate::error::TrimerError::EvolverNotFound {
                binary: p.display().to_string(),
                detail: e.to_string(),
            })?,
            None => which::which(precision.binary_name()).map_err(|e| crate::error::TrimerError::EvolverNotFound {
                binary: precision.binary_name().to_string(),
                detail: e.to_string(),
            })?,
        };
        Ok(ProcessRunner { binary, keep })
    }
}

impl EvolverRunner for ProcessRunner {
    fn run(&self, job: &EvolverJob) -> Result<EvolverRun> {
        let _ = job;
        Err(crate::error::TrimerError::NoSolution("process runner not implemented yet".into()))
    }
    fn version(&self) -> Option<String> {
        None
    }
    fn binary(&self) -> Option<PathBuf> {
        Some(self.binary.clone())
    }
}
