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
//! - [`error`]: typed errors, reported once at the CLI edge.
//! - [`axisym`]: the exact axisymmetric engine (two-bead bridges, and three
//!   separate bridges in [`axisym::bridges`]); [`closed_form`]: DEM laws.
//! - [`evolver`]: the Surface Evolver engine. Shared machinery (the process
//!   and replay [`evolver::runner`], the [`evolver::dump`] parser, the
//!   [`evolver::template`] filler, [`evolver::surface`] datafile pieces and the
//!   Hessian probe [`evolver::stability`]) beside one folder per morphology:
//!   [`evolver::bridge`], [`evolver::bridges`], [`evolver::trimer`],
//!   [`evolver::dimer`], [`evolver::chimera`], each with its start surface
//!   and script (`datafile`) and its level analysis; its templates live in
//!   `templates/<morphology>/`.
//! - [`mesh`], [`forces`]: the triangulated surface and the forces on beads
//!   (contact line, virtual work, pair decomposition), shared by the mesh engines.
//! - [`minimizer`]: the built-in Rust minimizer (discrete energy, gradient, CG descent).
//! - [`report`], [`bench`](mod@bench): output formats and speed-against-error tables.
//! - [`export`]: the whole liquid surface (mirror images unfolded) and the beads as .obj/.ply/.vtk/.vtu files.
//! - [`engine`]: the one interface every engine implements, and its dispatch;
//!   [`check`]: the evolver-against-rust cross-check (`solve --cross-check`).
//! - [`refine`]: the refinement executor (levels, extrapolation, error, termination).
//! - [`_topic`]: long-form design notes and measurements.
//! - [`cleanup`]: what a run stopped by a signal or a `kill -9` must not leave behind;
//!   [`durable`]: output files written whole or not at all.
//! - [`plot`]: `trimer plot`: SVG line plots of sweep, table and bench files.
//! - [`progress`]: progress events of long commands and their sinks (terminal, none, recording).
//! - [`sweep`]: scripted parameter sweeps with continuation, decay events and resume.
//! - [`diagram`]: stability diagrams as sharded, parallel, resumable task lists of sweeps; line location and landmarks.

// Public docs link to the pub(crate) constants and helpers that carry the
// design notes; they resolve because `cargo doc` documents private items
// (.cargo/config.toml).
#![allow(rustdoc::private_intra_doc_links)]

pub mod _topic;
pub mod axisym;
pub mod bench;
pub mod check;
pub mod cleanup;
pub mod closed_form;
pub mod diagram;
pub mod durable;
pub mod engine;
pub mod evolver;
pub mod error;
pub mod export;
pub mod forces;
pub mod image;
pub mod mesh;
pub mod minimizer;
pub mod plot;
pub mod progress;
pub mod refine;
pub mod render;
pub mod report;
pub mod scene;
pub mod solution;
pub mod sweep;

pub use error::{Result, TrimerError};
pub use scene::{Bead, Control, Gaps3, Morphology, Scene};
pub use solution::Solution;
