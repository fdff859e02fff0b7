//! Known Surface Evolver faults: what an internal evolver message means for
//! the user's scene and what to try.
//!
//! Evolver reports trouble in its own terms (`ERROR 2552: Internal error:
//! hessian setup skipped fixed quantity gravity_quant`). The runner
//! ([`super::runner`]) looks the failed run's log (and the signal that
//! killed it) up in a small table of known patterns ([`diagnose`]) and
//! attaches the [`Fault`] it finds to [`crate::TrimerError::EvolverFailed`]
//! as its `fault` field: a typed kind, evolver's own line, and two
//! sentences, the meaning and what to try. Code that acts on a fault
//! matches the kind; the sentences are for the user (the error message, and
//! the `fault` object of the JSON error).
//!
//! The table holds what has been seen on this project's scenes (see
//! [`crate::_topic::evolver_practice`]): the Hessian setup failure (seen at
//! V = 1e-9 between touching beads, and in the trimer's Newton steps near
//! an instability), constraint and volume drift, a rejected datafile or
//! script, and a crash by signal.

use serde::Serialize;

/// What kind of known evolver fault a failed run shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// `ERROR 2552` / `hessian setup skipped fixed quantity`: the Newton
    /// step could not be set up with the volume held fixed.
    HessianSetup,
    /// Warning 1792, `doesn't converge to constraint`: vertices cannot be
    /// put back on a bead.
    ConstraintDrift,
    /// Warning 1055, `Volume ... don't converge`: the volume constraint
    /// cannot be met.
    VolumeDrift,
    /// A syntax or datafile error: evolver did not accept the generated input.
    InputRejected,
    /// Evolver was killed by SIGSEGV, SIGBUS or SIGFPE.
    Crash,
}

/// A known fault found in a failed run: the kind, evolver's line that
/// shows it, what it means for the scene and what to try.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fault {
    pub kind: FaultKind,
    /// Evolver's own line (or the signal) that matched.
    pub evolver_said: String,
    pub meaning: &'static str,
    pub what_to_try: &'static str,
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "\n  what it means: {}\n  what to try: {}", self.meaning, self.what_to_try)
    }
}

/// One row of the table: the kind, the line patterns (any of them, case
/// sensitive, anywhere in a log line), the two sentences.
struct Known {
    kind: FaultKind,
    patterns: &'static [&'static str],
    meaning: &'static str,
    what_to_try: &'static str,
}

const TABLE: &[Known] = &[
    Known {
        kind: FaultKind::HessianSetup,
        patterns: &["hessian setup skipped fixed quantity", "ERROR 2552"],
        meaning: "evolver could not set up its Newton step with the liquid volume held fixed: the surface's Hessian is singular or indefinite there. \
This happens when the liquid is too small for the mesh (at V = 1e-9 between touching beads the bridge is a few facets across) or when the surface is \
far from an equilibrium (near a decay: rupture, burst, an unstable state)",
        what_to_try: "a larger volume (V >= 1e-4 is routine), --engine axisym for a two-bead bridge (exact at any volume), or a scene farther from a \
decay; --keep DIR keeps the run to look at",
    },
    Known {
        kind: FaultKind::ConstraintDrift,
        patterns: &["doesn't converge to constraint", "does not converge to constraint"],
        meaning: "vertices of the contact line could not be put back on their bead: the mesh is too coarse for the contact line's curvature, \
or the surface is tearing (a bridge close to rupture)",
        what_to_try: "a gap or volume farther from rupture, a larger volume, or fewer --max-refinements; --keep DIR keeps the run",
    },
    Known {
        kind: FaultKind::VolumeDrift,
        patterns: &["don't converge", "do not converge"],
        meaning: "the liquid volume could not be held at its target: the surface is degenerate (folded or collapsed facets) or far from an equilibrium",
        what_to_try: "a scene farther from a decay, or --engine axisym / rust for bridges; --keep DIR keeps the run",
    },
    Known {
        kind: FaultKind::InputRejected,
        patterns: &["SYNTAX ERROR", "syntax error", "DATAFILE ERROR", "Cannot open datafile"],
        meaning: "evolver did not accept the datafile or script trimer generated: a trimer bug, or an evolver build it was not written for \
(tested with Debian's evolver 2.70)",
        what_to_try: "check which evolver runs (--evolver PATH chooses one), and report the files --keep DIR writes",
    },
];

/// The known fault a failed run shows, if any: the first table row with a
/// pattern in a log line (echoed input lines skipped), else a crash when a
/// signal that means one killed evolver.
pub fn diagnose(log: &str, signal: Option<i32>) -> Option<Fault> {
    for k in TABLE {
        let line = log
            .lines()
            .map(str::trim)
            .filter(|l| !l.starts_with("Enter command:") && !l.starts_with("more>"))
            .find(|l| k.patterns.iter().any(|p| l.contains(p)));
        if let Some(l) = line {
            return Some(Fault { kind: k.kind, evolver_said: l.to_string(), meaning: k.meaning, what_to_try: k.what_to_try });
        }
    }
    match signal {
        Some(s) if [libc::SIGSEGV, libc::SIGBUS, libc::SIGFPE].contains(&s) => Some(Fault {
            kind: FaultKind::Crash,
            evolver_said: format!("killed by signal {s}"),
            meaning: "evolver crashed: most often a degenerate mesh (collapsed or inverted facets) on a scene near a decay, or a very fine level",
            what_to_try: "fewer --max-refinements, a scene farther from rupture or burst, or --engine axisym / rust for bridges; --keep DIR keeps the run",
        }),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hessian_setup_error_is_explained() {
        let log = "Enter command: hessian\nERROR 2552: Internal error: hessian setup skipped fixed quantity gravity_quant.\n";
        let f = diagnose(log, None).unwrap();
        assert_eq!(f.kind, FaultKind::HessianSetup);
        assert!(f.evolver_said.starts_with("ERROR 2552"), "{f:?}");
        assert!(f.what_to_try.contains("larger volume") && f.what_to_try.contains("axisym"), "{f:?}");
    }

    #[test]
    fn drift_rejection_and_crashes_have_their_kinds() {
        assert_eq!(diagnose("WARNING 1792: Vertex 12 doesn't converge to constraint 2.\n", None).unwrap().kind, FaultKind::ConstraintDrift);
        assert_eq!(diagnose("WARNING 1055: Volumes and quantities don't converge.\n", None).unwrap().kind, FaultKind::VolumeDrift);
        assert_eq!(diagnose("SYNTAX ERROR 2081: unexpected token\n", None).unwrap().kind, FaultKind::InputRejected);
        assert_eq!(diagnose("", Some(libc::SIGSEGV)).unwrap().kind, FaultKind::Crash);
        // an echoed command is not evolver's report; an unknown error has no hint
        assert_eq!(diagnose("Enter command: printf \"ERROR 2552\"\n", None), None);
        assert_eq!(diagnose("ERROR 1000: something new\n", Some(libc::SIGABRT)), None);
    }
}
