//! `trimer bench`: speed against error, measured in one run and printed as
//! tables. Speed targets live here, never in timed unit tests: the machines are
//! shared and noisy, so each table compares ratios measured in the same run.

pub mod axisym;
pub(crate) mod bridge;
pub(crate) mod calibrate;
pub(crate) mod calibrate_bridges;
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
}

/// Runs one benchmark and returns its table as text.
pub fn run(target: BenchTarget, opts: &EvolverOptions) -> Result<String> {
    match target {
        BenchTarget::Axisym => axisym::run(),
        BenchTarget::ClosedForm => axisym::closed_form_errors(),
        BenchTarget::Bridge => bridge::run(opts),
        BenchTarget::Trimer => trimer::run(opts),
        BenchTarget::Minimizer => minimizer::run(opts),
        BenchTarget::Calibrate => calibrate::run(opts),
    }
}

/// `bench calibrate --replay`: the calibration tables of an earlier run's
/// `#raw` lines under the current error rule.
pub fn replay_calibration(raw: &str) -> String {
    calibrate::replay(raw)
}
