//! Three communicating pendular bridges: each bridge an exact axisymmetric
//! bridge, all at one Laplace pressure (issue #3).

use crate::axisym::Branch;
use crate::error::{Result, TrimerError};
use crate::scene::Scene;
use crate::solution::Solution;

pub fn solve_scene(scene: &Scene, branch: Branch) -> Result<Solution> {
    let _ = (scene, branch);
    Err(TrimerError::NoSolution("not yet".into()))
}
