//! Exact axisymmetric engine: the pendular bridge between two equal spheres as a
//! 1-D Young-Laplace problem (issue #3). Owner: axisym work.

use serde::{Deserialize, Serialize};

/// Which of the two bridge solutions at given (s, V) to return.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Branch {
    /// The large-neck branch (stable in volume control).
    #[default]
    Stable,
    /// The small-neck branch.
    Unstable,
}

use crate::error::{Result, TrimerError};
use crate::scene::Scene;
use crate::solution::Solution;

/// Solves a two-bead scene (or a three-bead `bridges` scene) exactly.
pub fn solve_scene(scene: &Scene, branch: Branch) -> Result<Solution> {
    let _ = (scene, branch);
    Err(TrimerError::NoSolution("the axisymmetric engine is not implemented yet".into()))
}
