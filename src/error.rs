//! Typed errors of the library. The binary reports them once, at the CLI edge.
//!
//! Every variant says what went wrong in terms a user can act on: a bad input
//! names the field and its allowed range; an evolver failure quotes the tail of
//! its log. No error is ever swallowed into a number.

use thiserror::Error;

/// Convenience alias used across the library.
pub type Result<T, E = TrimerError> = std::result::Result<T, E>;

#[derive(Debug, Error)]
pub enum TrimerError {
    /// A user-supplied number or option is outside what the model allows.
    #[error("invalid {field} = {value}: {allowed}")]
    InvalidInput {
        field: String,
        value: String,
        allowed: String,
    },

    /// The requested morphology cannot exist for this geometry/control.
    #[error("impossible morphology {morphology}: {reason}")]
    ImpossibleMorphology { morphology: String, reason: String },

    /// The chosen engine cannot do what was asked (a morphology, a control,
    /// an option): refused before any work starts.
    #[error("the {engine} engine does not support {what}: {reason}")]
    Unsupported { engine: String, what: String, reason: String },

    /// No equilibrium of the requested kind exists (e.g. beyond rupture).
    #[error("no solution: {0}")]
    NoSolution(String),

    /// The Surface Evolver binary could not be found.
    #[error("Surface Evolver binary `{binary}` not found ({detail}); install it with: apt-get install -y evolver-nox  (or pass --evolver PATH / set TRIMER_EVOLVER)")]
    EvolverNotFound { binary: String, detail: String },

    /// Evolver exited abnormally, crashed, or reported an error.
    #[error("evolver run `{job}` failed: {reason}\n--- last lines of the evolver log ---\n{log_tail}")]
    EvolverFailed {
        job: String,
        reason: String,
        log_tail: String,
    },

    /// Evolver ran past its time limit; its whole process group was killed.
    #[error("evolver run `{job}` timed out after {seconds:.1} s and was killed (whole process group)\n--- last lines of the evolver log ---\n{log_tail}")]
    EvolverTimeout {
        job: String,
        seconds: f64,
        log_tail: String,
    },

    /// Evolver ran, but its output is not what the parser expects.
    #[error("could not parse evolver output ({what})\n--- last lines of the evolver log ---\n{log_tail}")]
    Parse { what: String, log_tail: String },

    /// A minimisation did not meet its convergence criterion.
    #[error("not converged: {reason}")]
    NotConverged { reason: String },

    /// A template could not be filled (missing placeholder value).
    #[error("template {template}: {reason}")]
    Template { template: String, reason: String },

    #[error("I/O error on {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

impl TrimerError {
    /// Shorthand for [`TrimerError::InvalidInput`].
    pub fn invalid(field: impl Into<String>, value: impl std::fmt::Display, allowed: impl Into<String>) -> Self {
        TrimerError::InvalidInput {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// Shorthand for an I/O error on a path.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        TrimerError::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}

/// The last `n` lines of a log, for error messages.
pub fn log_tail(log: &str, n: usize) -> String {
    let lines: Vec<&str> = log.lines().collect();
    let start = lines.len().saturating_sub(n);
    let tail = lines[start..].join("\n");
    if tail.trim().is_empty() {
        "(log is empty)".to_string()
    } else {
        tail
    }
}
