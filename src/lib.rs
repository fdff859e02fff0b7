//! trimer: liquid morphologies and capillary forces between spherical beads.
//!
//! Reproduces and extends Semprebon et al., "Liquid morphologies and capillary
//! forces between three spherical beads". Units: bead radius R = 1, surface
//! tension gamma = 1; forces in gamma*R, pressure P = p_l - p_v in gamma/R,
//! attractive pair forces positive.
//!
//! Module map (one concept each):
//! - [`scene`]: beads, contact angle, control (volume/pressure), morphology; validation.
//! - [`solution`]: the result record and its JSON contract.
//! - [`axisym`], [`bridges`], [`closed_form`]: exact and approximate bridge engines.
//! - [`template`], [`datafile`]: evolver .fe and .cmd generation from `templates/`.
//! - [`runner`]: running evolver (process and replay runners).
//! - [`dump`], [`mesh`]: parsing evolver output into a typed mesh.
//! - [`forces`]: contact-line forces and the pair decomposition.
//! - [`minimizer`]: the built-in Rust minimizer (discrete energy, gradient, CG descent).
//! - [`driver`]: the evolver engine (refinement, convergence, error estimates).
//! - [`stability`]: Hessian eigenvalues of converged states (volume and pressure ensembles).
//! - [`report`], [`bench`]: output formats and speed-against-error tables.
//! - [`sweep`]: scripted parameter sweeps with continuation, decay events and resume.

pub mod axisym;
pub mod bench;
pub mod bridges;
pub mod closed_form;
pub mod datafile;
pub mod driver;
pub mod dump;
pub mod error;
pub mod forces;
pub mod mesh;
pub mod minimizer;
pub mod report;
pub mod runner;
pub mod scene;
pub mod solution;
pub mod stability;
pub mod sweep;
pub mod template;

pub use error::{Result, TrimerError};
pub use scene::{Bead, Control, Gaps3, Morphology, Scene};
pub use solution::Solution;
