//! The evolver engine: drives refinement, convergence checks, error estimates
//! and the energy-route cross-check for a scene, through an `EvolverRunner`.
pub mod bridge;
pub mod three;
pub mod three_bridges;

use std::path::PathBuf;
use std::time::Duration;

use crate::runner::Precision;

/// Everything the evolver engine needs besides the scene, validated by the CLI.
#[derive(Clone, Debug)]
pub struct EvolverOptions {
    /// Explicit binary (from --evolver or TRIMER_EVOLVER); else found by precision.
    pub evolver: Option<PathBuf>,
    pub precision: Precision,
    /// Keep the .fe, .cmd, log and dumps of every run in this directory.
    pub keep: Option<PathBuf>,
    /// Wall-clock limit of one evolver run.
    pub timeout: Duration,
    /// Target relative accuracy of the forces.
    pub tol: f64,
    /// Model the whole surface instead of using mirror planes.
    pub full: bool,
    /// Also compute F12 by the energy route (dE/ds at fixed V).
    pub check_energy: bool,
    /// Refinement cap.
    pub max_refinements: u32,
}

impl Default for EvolverOptions {
    fn default() -> Self {
        EvolverOptions {
            evolver: None,
            precision: Precision::Double,
            keep: None,
            timeout: Duration::from_secs(600),
            tol: 1e-3,
            full: false,
            check_energy: false,
            max_refinements: 5,
        }
    }
}

use crate::error::{Result, TrimerError};
use crate::runner::EvolverRunner;
use crate::scene::Scene;
use crate::solution::Solution;

/// Solves a scene with Surface Evolver through `runner`: two beads go to the
/// bridge driver; three beads with separate bridges to the three-bridges
/// driver, other three-bead morphologies to the three-bead driver.
pub fn solve(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<Solution> {
    match scene.beads.len() {
        2 => bridge::solve(scene, opts, runner),
        3 if scene.morphology == crate::scene::Morphology::Bridges => three_bridges::solve(scene, opts, runner),
        3 => three::solve(scene, opts, runner),
        n => Err(TrimerError::invalid("beads", n, "the evolver engine handles two or three beads")),
    }
}

/// Where an evolver result came from: binary, version, tolerance, kept files.
pub fn provenance(runner: &dyn EvolverRunner, opts: &EvolverOptions) -> crate::solution::Provenance {
    crate::solution::Provenance {
        trimer_version: Solution::crate_version(),
        evolver_binary: runner.binary().map(|p| p.display().to_string()),
        evolver_version: runner.version(),
        tol: Some(opts.tol),
        kept_in: opts.keep.as_ref().map(|p| p.display().to_string()),
    }
}
