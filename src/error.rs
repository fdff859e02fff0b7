//! Typed errors of the library. The binary reports them once, at the CLI edge.
//!
//! Every variant says what went wrong in terms a user can act on: a bad input
//! names the field and its allowed range; an evolver failure quotes the tail of
//! its log. No error is ever swallowed into a number.
//!
//! Code that acts on a failure (a retry, a sweep's decay verdict) matches the
//! variant and reads its fields; it never reads the message. So a failure that
//! callers tell apart has its own variant with its data: a trimer burst
//! ([`TrimerError::Burst`]) carries the volumes that bracket it, a blow-up
//! ([`TrimerError::BlowUp`]) its level, energy and volume, a lost ensemble of
//! three bridges ([`TrimerError::VolumeExchange`]) the bridge that is sucked
//! up, and an evolver failure ([`TrimerError::EvolverFailed`]) the script's
//! last progress line as a field. The Display text is the message the user
//! reads.
//!
//! A retried job that fails twice ([`TrimerError::AttemptsFailed`]: the
//! trimer's level 0 and refined levels are redone grooming first) keeps both
//! errors typed, so what they carry survives the wrapping: the known evolver
//! fault of either ([`TrimerError::fault`], the JSON `error.fault`) and each
//! attempt's own JSON error object (`error.attempts`).

use thiserror::Error;

use crate::evolver::dimer::DimerState;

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

    /// Three communicating bridges (`--morphology bridges`) have no ensemble
    /// here: the bridge `PAIR_NAMES[bridge]` (12, 13, 23; the one at the
    /// widest gap) is sucked up, by the other bridges in volume control or by
    /// the reservoir in pressure control. A sweep records it as the
    /// volume-exchange limit. `detail` is the sentence the user reads.
    #[error("no solution: {detail}")]
    VolumeExchange { bridge: usize, with: ExchangeWith, detail: String },

    /// The trimer burst in the Newton steps of an evolver job: the surface
    /// crossed its mirror image (`TRIMER burst`), so this branch of trimers
    /// does not reach the requested scene along the path taken. The crossing
    /// step's total volume is `volume_burst`; `held` is the last step that
    /// held (None when the burst was the job's first step). A sweep records
    /// the burst bracketed by the two volumes.
    #[error(
        "no solution: the trimer bursts: in the Newton steps of job {job} (stage {stage}) {plane}, at V = {volume_burst:.5} (lowest free vertex {depth:.3e} on the wrong side; the last step that held: {}), so this branch of trimers does not reach the requested scene along the path from the anchor; {records} continuation and step records",
        held_text(held)
    )]
    Burst {
        job: String,
        /// The script's stage number of the crossing step.
        stage: u32,
        plane: MirrorPlane,
        /// Total volume of the step whose surface crossed the plane.
        volume_burst: f64,
        /// The lowest free vertex's distance on the wrong side of the plane.
        depth: f64,
        held: Option<HeldStep>,
        /// Continuation and step records the job printed.
        records: usize,
    },

    /// The Surface Evolver binary could not be found.
    #[error("Surface Evolver binary `{binary}` not found ({detail}); install it with: apt-get install -y evolver-nox  (or pass --evolver PATH / set TRIMER_EVOLVER)")]
    EvolverNotFound { binary: String, detail: String },

    /// Evolver exited abnormally, crashed, or reported an error.
    /// `last_progress` is the script's last progress line (`TRIMER ...`),
    /// which says how far it got when a tail full of warnings no longer does.
    /// `fault` is the known evolver fault the log shows, with what it means
    /// for the scene and what to try ([`crate::evolver::faults`]).
    #[error("evolver run `{job}` failed: {reason}{}{}\n--- last lines of the evolver log ---\n{log_tail}", progress_text(last_progress), fault.as_ref().map_or(String::new(), |f| f.to_string()))]
    EvolverFailed {
        job: String,
        reason: String,
        last_progress: Option<String>,
        log_tail: String,
        fault: Option<Box<crate::evolver::faults::Fault>>,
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

    /// A solve returned a result whose finest level did not converge
    /// ([`crate::solution::Termination::NotConverged`]): the numbers are that
    /// level's, not an equilibrium. `solution` is the whole result as
    /// `--json` prints it, so a script still sees what was computed.
    #[error("the solve did not converge at level {level}: {}; the numbers shown are that level's, not a converged result", issues.join("; "))]
    UnconvergedResult { level: u32, issues: Vec<String>, solution: Box<serde_json::Value> },

    /// The dimer asked for decays at this scene (the input is valid, the
    /// dimer does not exist here): its gradient flow, or the Newton level
    /// after it, left the dimer, the neck closed onto bead 3
    /// ([`DimerState::NeckClosed`], de-coalescence) or the throat filled
    /// ([`DimerState::ThroatFilled`], pop-out into a trimer). The same state
    /// the evolver dimer's `details.state` carries and the dimer sweep reads
    /// as a decay ([`crate::sweep::dimer::classify`]). `solution` is the
    /// solve's result as `--json` prints it when there is one (evolver's
    /// dimer reports its levels; the rust dimer start stops before any).
    #[error("no solution: {detail}")]
    DimerDecays { state: DimerState, detail: String, solution: Option<Box<serde_json::Value>> },

    /// A job and its retry both failed; `reason` says what was tried (and
    /// quotes both errors), `attempts` holds the errors in the order tried.
    #[error("not converged: {reason}")]
    AttemptsFailed { reason: String, attempts: Vec<TrimerError> },

    /// The evolution of a refinement level blew up: its printed energy or
    /// volume is not finite, or orders of magnitude off (a diverged Newton).
    /// Whole-surface energy and volume as evolver printed them.
    #[error("not converged: level {level}: E = {energy:.4e}, V = {volume:.4e} (the evolution blew up)")]
    BlowUp { level: u32, energy: f64, volume: f64 },

    /// A template could not be filled (missing placeholder value).
    #[error("template {template}: {reason}")]
    Template { template: String, reason: String },

    /// Another process is writing the same output (a sweep's `--out`): its
    /// exclusive lock is held, by `holder` when the kernel names it.
    #[error("{path} is being written by another trimer ({}); refusing a second writer: wait for it to finish, or use another --out", holder_text(holder))]
    OutputLocked { path: String, holder: Option<u32> },

    /// `--cross-check`: the evolver and rust results differ by more than
    /// their combined error bars (or one did not converge); `report` is the
    /// whole cross-check ([`crate::check::CrossCheck::json`]).
    #[error("cross-check failed: {}", reasons.join("; "))]
    CrossCheckDisagrees { reasons: Vec<String>, report: Box<serde_json::Value> },

    #[error("I/O error on {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

/// Which mirror plane a bursting trimer's surface crossed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MirrorPlane {
    /// x = 0, the plane of the half model's mirror.
    X,
    /// z = 0: the throat lamella closed (h < 0).
    Throat,
}

impl std::fmt::Display for MirrorPlane {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MirrorPlane::X => "the surface crossed its mirror image in the plane x = 0",
            MirrorPlane::Throat => "its throat lamella closed (the surface crossed its mirror image in the plane z = 0: h < 0)",
        })
    }
}

/// The state of the last Newton step that held before a burst (whole surface).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldStep {
    pub volume: f64,
    pub energy: f64,
    pub pressure: f64,
}

/// What a bridge that is sucked up loses its liquid to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExchangeWith {
    /// Volume control: the other bridges (dV/dP of the ensemble through zero).
    Bridges,
    /// Pressure control: the reservoir (below the bridge's pressure fold).
    Reservoir,
}

fn holder_text(holder: &Option<u32>) -> String {
    match holder {
        Some(pid) => format!("pid {pid} holds its lock"),
        None => "a process the kernel does not name holds its lock".into(),
    }
}

fn held_text(held: &Option<HeldStep>) -> String {
    match held {
        Some(h) => format!("V = {:.5}, E = {:.6}, P = {:.5}", h.volume, h.energy, h.pressure),
        None => "none, the burst was the job's first step".into(),
    }
}

/// `; the script's last progress line: `...`` when there is one: how an
/// [`TrimerError::EvolverFailed`] message quotes it after its reason.
pub(crate) fn progress_text(progress: &Option<String>) -> String {
    progress.as_ref().map_or(String::new(), |p| format!("; the script's last progress line: `{p}`"))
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

/// What kind of failure an error is, for a script reading the exit code:
/// `trimer` exits with [`FailureClass::exit_code`] (0 is success).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailureClass {
    /// Bad input: an option or number out of range, an impossible
    /// morphology, a request the engine does not support. Exit 2, the same as
    /// a usage error of the argument parser.
    BadInput,
    /// The input is valid but no such solution exists: beyond rupture, a
    /// burst trimer, three bridges past their volume-exchange limit, a dimer
    /// whose flow closes its neck or fills the throat. Exit 3.
    NoSolution,
    /// The solver failed: evolver crashed or reported an error, a level did
    /// not converge or blew up, output that does not parse. Exit 4.
    SolverFailed,
    /// An evolver run hit its time limit and was killed. Exit 5.
    Timeout,
    /// The environment: evolver not installed, a file that cannot be read or
    /// written. Exit 6.
    Environment,
    /// A check the user asked for failed: `--cross-check` found the engines
    /// disagreeing beyond their error bars. Exit 7.
    CheckFailed,
}

impl FailureClass {
    pub fn exit_code(self) -> u8 {
        match self {
            FailureClass::BadInput => 2,
            FailureClass::NoSolution => 3,
            FailureClass::SolverFailed => 4,
            FailureClass::Timeout => 5,
            FailureClass::Environment => 6,
            FailureClass::CheckFailed => 7,
        }
    }
}

impl TrimerError {
    /// The class of this failure (and so the exit code).
    pub fn class(&self) -> FailureClass {
        use TrimerError::*;
        match self {
            InvalidInput { .. } | ImpossibleMorphology { .. } | Unsupported { .. } => FailureClass::BadInput,
            NoSolution(_) | VolumeExchange { .. } | Burst { .. } | DimerDecays { .. } => FailureClass::NoSolution,
            EvolverFailed { .. } | Parse { .. } | NotConverged { .. } | UnconvergedResult { .. } | AttemptsFailed { .. } | BlowUp { .. } | Template { .. } => FailureClass::SolverFailed,
            EvolverTimeout { .. } => FailureClass::Timeout,
            EvolverNotFound { .. } | Io { .. } | OutputLocked { .. } => FailureClass::Environment,
            CrossCheckDisagrees { .. } => FailureClass::CheckFailed,
        }
    }

    /// The known evolver fault this failure shows: an evolver failure's own,
    /// or the first one among a retried job's attempts.
    pub fn fault(&self) -> Option<&crate::evolver::faults::Fault> {
        match self {
            TrimerError::EvolverFailed { fault, .. } => fault.as_deref(),
            TrimerError::AttemptsFailed { attempts, .. } => attempts.iter().find_map(TrimerError::fault),
            _ => None,
        }
    }

    /// The variant's name in snake case: the `kind` of the JSON error object.
    pub(crate) fn kind(&self) -> &'static str {
        use TrimerError::*;
        match self {
            InvalidInput { .. } => "invalid_input",
            ImpossibleMorphology { .. } => "impossible_morphology",
            Unsupported { .. } => "unsupported",
            NoSolution(_) => "no_solution",
            VolumeExchange { .. } => "volume_exchange",
            Burst { .. } => "burst",
            DimerDecays { .. } => "dimer_decays",
            EvolverNotFound { .. } => "evolver_not_found",
            EvolverFailed { .. } => "evolver_failed",
            EvolverTimeout { .. } => "evolver_timeout",
            Parse { .. } => "parse",
            NotConverged { .. } => "not_converged",
            UnconvergedResult { .. } => "unconverged_result",
            AttemptsFailed { .. } => "attempts_failed",
            BlowUp { .. } => "blow_up",
            Template { .. } => "template",
            Io { .. } => "io",
            OutputLocked { .. } => "output_locked",
            CrossCheckDisagrees { .. } => "cross_check_disagrees",
        }
    }

    /// `{"error": {"kind", "class", "exit_code", "message", ...data}}`: what
    /// `--json` prints on stdout for a failure, with the variant's fields.
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::json;
        use TrimerError::*;
        let data = match self {
            InvalidInput { field, value, allowed } => json!({"field": field, "value": value, "allowed": allowed}),
            ImpossibleMorphology { morphology, reason } => json!({"morphology": morphology, "reason": reason}),
            Unsupported { engine, what, reason } => json!({"engine": engine, "what": what, "reason": reason}),
            NoSolution(_) | NotConverged { .. } => json!({}),
            VolumeExchange { bridge, with, .. } => {
                let pair = ["12", "13", "23"].get(*bridge).copied().unwrap_or("?");
                let with = match with {
                    ExchangeWith::Bridges => "bridges",
                    ExchangeWith::Reservoir => "reservoir",
                };
                json!({"bridge": pair, "with": with})
            }
            Burst { job, stage, plane, volume_burst, depth, held, records } => json!({
                "job": job, "stage": stage,
                "plane": if *plane == MirrorPlane::X { "x" } else { "throat" },
                "volume_burst": volume_burst, "depth": depth, "records": records,
                "volume_held": held.map(|h| h.volume), "energy_held": held.map(|h| h.energy), "pressure_held": held.map(|h| h.pressure),
            }),
            EvolverNotFound { binary, .. } => json!({"binary": binary}),
            EvolverFailed { job, reason, last_progress, log_tail, fault } => json!({"job": job, "reason": reason, "last_progress": last_progress, "log_tail": log_tail, "fault": fault}),
            AttemptsFailed { attempts, .. } => json!({"fault": self.fault(), "attempts": attempts.iter().map(|a| a.to_json()["error"].clone()).collect::<Vec<_>>()}),
            EvolverTimeout { job, seconds, log_tail } => json!({"job": job, "seconds": seconds, "log_tail": log_tail}),
            Parse { what, log_tail } => json!({"what": what, "log_tail": log_tail}),
            BlowUp { level, energy, volume } => json!({"level": level, "energy": energy, "volume": volume}),
            Template { template, .. } => json!({"template": template}),
            Io { path, .. } => json!({"path": path}),
            OutputLocked { path, holder } => json!({"path": path, "holder_pid": holder}),
            CrossCheckDisagrees { reasons, report } => json!({"reasons": reasons, "cross_check": report["cross_check"]}),
            UnconvergedResult { level, issues, solution } => json!({"level": level, "issues": issues, "solution": solution}),
            DimerDecays { state, solution, .. } => json!({"state": state, "solution": solution}),
        };
        let mut obj = json!({"kind": self.kind(), "class": format!("{:?}", self.class()), "exit_code": self.class().exit_code(), "message": self.to_string()});
        if let (Some(o), serde_json::Value::Object(d)) = (obj.as_object_mut(), data) {
            o.extend(d);
        }
        json!({ "error": obj })
    }
}

/// The last `n` lines of a log, for error messages.
pub(crate) fn log_tail(log: &str, n: usize) -> String {
    let lines: Vec<&str> = log.lines().collect();
    let start = lines.len().saturating_sub(n);
    let tail = lines[start..].join("\n");
    if tail.trim().is_empty() {
        "(log is empty)".to_string()
    } else {
        tail
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_class_has_its_exit_code_and_the_json_carries_the_data() {
        let bad = TrimerError::invalid("volume", -1.0, "must be > 0");
        assert_eq!(bad.class().exit_code(), 2);
        let j = bad.to_json();
        assert_eq!(j["error"]["kind"], "invalid_input");
        assert_eq!(j["error"]["field"], "volume");
        assert_eq!(j["error"]["exit_code"], 2);
        let burst = TrimerError::Burst {
            job: "three".into(),
            stage: 3,
            plane: MirrorPlane::Throat,
            volume_burst: 0.094,
            depth: 1e-3,
            held: Some(HeldStep { volume: 0.096, energy: -1.5, pressure: -8.3 }),
            records: 12,
        };
        assert_eq!(burst.class(), FailureClass::NoSolution);
        assert_eq!(burst.to_json()["error"]["volume_held"], 0.096);
        assert_eq!(TrimerError::EvolverTimeout { job: "j".into(), seconds: 1.0, log_tail: String::new() }.class().exit_code(), 5);
        assert_eq!(TrimerError::BlowUp { level: 1, energy: 1e12, volume: 0.2 }.class().exit_code(), 4);
        assert_eq!(TrimerError::EvolverNotFound { binary: "evolver".into(), detail: String::new() }.class().exit_code(), 6);
        let codes: std::collections::BTreeSet<u8> =
            [FailureClass::BadInput, FailureClass::NoSolution, FailureClass::SolverFailed, FailureClass::Timeout, FailureClass::Environment, FailureClass::CheckFailed].iter().map(|c| c.exit_code()).collect();
        assert_eq!(codes.len(), 6, "distinct codes");
        assert!(!codes.contains(&0) && !codes.contains(&1));
    }
}
