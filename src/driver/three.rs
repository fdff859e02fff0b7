//! Evolver engine for three beads.

use super::EvolverOptions;
use crate::error::{Result, TrimerError};
use crate::runner::EvolverRunner;
use crate::scene::Scene;
use crate::solution::Solution;

pub fn solve(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<Solution> {
    let _ = (scene, opts, runner);
    Err(TrimerError::NoSolution("not implemented yet".into()))
}
