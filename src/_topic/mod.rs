//! Long-form documentation: design notes and the measurements behind the
//! defaults, one topic per module (read with `cargo doc --open`).
//!
//! These modules hold no code. What a number justifies lives, where it can,
//! in the doc comment of the constant it sets; the pages here say how each
//! morphology is reached, what was measured, and what failed.
//!
//! - [`bridge`]: the two-bead bridge in each engine.
//! - [`three_bridges`]: three separate bridges, exact and evolver.
//! - [`trimer`]: how the trimer is reached, its models and levels, the burst.
//! - [`dimer`]: the dimer window and the Newton-converged dimer.
//! - [`chimera`]: the chimera, and why it is not resolved.
//! - [`stability`]: Hessian probes against the exact engine; mirror models.
//! - [`sweeps`]: sweep semantics, decay kinds, warm starts, the trimer branch.
//! - [`accuracy`]: error estimators, accuracy and speed of every engine.
//! - [`evolver_practice`]: what makes evolver converge here, what did not.
//! - [`testing`]: how the tests check the physics.
//! - [`json`]: the detail keys of `trimer solve --json`.

pub mod accuracy;
pub mod bridge;
pub mod chimera;
pub mod dimer;
pub mod evolver_practice;
pub mod json;
pub mod stability;
pub mod sweeps;
pub mod testing;
pub mod three_bridges;
pub mod trimer;
