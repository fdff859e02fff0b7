//! `trimer bench`: speed against error, measured in one run and printed as
//! tables. Speed targets live here, never in timed unit tests: the machines are
//! shared and noisy, so each table compares ratios measured in the same run.

pub mod axisym;
pub(crate) mod bridge;
pub(crate) mod calibrate;
pub(crate) mod calibrate_bridges;
/// The three-bridge calibration scenes: (s12, s13, s23), theta0 (deg), V.
pub use calibrate_bridges::SCENES as THREE_BRIDGE_SCENES;
pub mod calibration_records;
pub(crate) mod minimizer;
pub(crate) mod minimizer_trimer;
pub(crate) mod trimer;

use crate::evolver::EvolverOptions;
use crate::error::Result;

/// What to benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchTarget {
    /// The exact axisymmetric engine: one bridge, and a 10,000-bridge table.
    Axisym,
    /// Closed-form models against the exact engine (error table).
    ClosedForm,
    /// Evolver on two-bead bridges: time against error per refinement level.
    Bridge,
    /// Evolver on the trimer: time against error per refinement level.
    Trimer,
    /// The built-in Rust minimizer against evolver: two-bead bridges, then
    /// the trimer (time against error per level, the speed at --tol 1e-3, 1e-4).
    Minimizer,
    /// The error bars of the rust and evolver bridges against the exact
    /// engine over a test matrix: coverage and pessimism.
    Calibrate,
    /// A finished (or stopped) diagram directory's recorded per-point times
    /// and the time they predict for --jobs 1, 2, 4, 8 (`--dir DIR`; no runs).
    Diagram,
}

/// Which matrix `bench calibrate` runs ([`calibrate`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum CalibrationMatrix {
    /// The grid the error rule's constants were chosen on (rust: theta0 0-80,
    /// s 0-0.3, V 1e-3-0.3, 96 points; evolver: 30 points, 10 fitted, 20
    /// held out; three bridges: 8 gap sets).
    #[default]
    Training,
    /// Hidden-style points between the training grid's, never used to choose
    /// a constant (rust: 64 quasi-random points over the same box; evolver:
    /// the first 16; three bridges: 6 gap sets, 5 of them asymmetric).
    Validation,
}

impl CalibrationMatrix {
    /// The name on the command line.
    pub fn name_for_cli(self) -> &'static str {
        self.name()
    }

    pub(crate) fn name(self) -> &'static str {
        match self {
            CalibrationMatrix::Training => "training",
            CalibrationMatrix::Validation => "validation",
        }
    }
}

/// Runs one benchmark and returns its table as text (`matrix`: bench
/// calibrate's).
pub fn run(target: BenchTarget, opts: &EvolverOptions, matrix: CalibrationMatrix) -> Result<String> {
    match target {
        BenchTarget::Axisym => axisym::run(),
        BenchTarget::ClosedForm => axisym::closed_form_errors(),
        BenchTarget::Bridge => bridge::run(opts),
        BenchTarget::Trimer => trimer::run(opts),
        BenchTarget::Minimizer => minimizer::run(opts),
        BenchTarget::Calibrate => calibrate::run(opts, matrix),
        BenchTarget::Diagram => Err(crate::error::TrimerError::invalid("dir", "none", "bench diagram reads a diagram directory: --dir DIR")),
    }
}

/// `bench calibrate --replay FILE`: the calibration tables of an earlier
/// run's `#raw` lines, or of a CSV table ([`calibration_records`]), under
/// the current error rule.
pub fn replay_calibration(file: &std::path::Path) -> Result<String> {
    Ok(calibrate::replay(&calibration_records::read(file)?))
}
