//! The result record every engine returns, and its JSON contract.
//!
//! One `Solution` per solved scene. The field names of the JSON object are the
//! project's public contract (`engine`, `morphology`, `volume`, `pressure`,
//! `energy`, `F12`, `F13`, `F23`, `force_vectors`, `error_estimate`,
//! `converged`, `refinements`, `facets`, `wall_s`, `evolver_version`); engine
//! specific quantities go into the typed [`details::Details`], which is
//! flattened into the same object. Every result says how accurate it is (`error_estimate`) and where it
//! came from (`provenance`).

use serde::{Deserialize, Serialize};

use crate::scene::{Control, Morphology};

pub mod details;
pub use details::Details;

/// Which engine produced a result.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum EngineKind {
    /// Surface Evolver, driven through generated datafiles.
    Evolver,
    /// The exact axisymmetric Young-Laplace engine.
    Axisym,
    /// Closed-form approximations (Willett, Rabinovich).
    ClosedForm,
    /// The built-in minimizer (`crate::minimizer`), two-bead bridges.
    Rust,
}

impl std::fmt::Display for EngineKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            EngineKind::Evolver => "evolver",
            EngineKind::Axisym => "axisym",
            EngineKind::ClosedForm => "closed-form",
            EngineKind::Rust => "rust",
        })
    }
}

/// Why a solve stopped (argmin-style explicit termination reasons). Mesh
/// engines get it from the refinement executor ([`crate::refine::run`]).
/// In JSON a reason without data is its snake_case name
/// (`"tolerance_reached"`), one with data an object under that name
/// (`{"not_converged": {"level": 3, "issues": [...]}}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The error estimate fell below the requested tolerance.
    ToleranceReached,
    /// The refinement cap was hit first (or the solver has no finer level).
    MaxRefinements,
    /// The solution is exact to solver precision (ODE/root-find engines).
    Exact,
    /// The finest level (or the solve's own checks of it) did not converge;
    /// `issues` says why, one reason each.
    NotConverged { level: u32, issues: Vec<String> },
    /// The finest level is the end of a fixed gradient flow, not a
    /// converged equilibrium (the chimera: no Newton); `flow` describes the
    /// flow and where it ended.
    GradientFlow { level: u32, flow: String },
}

/// Where a result came from: enough to reproduce it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    pub trimer_version: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evolver_binary: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evolver_version: Option<String>,
    /// Requested relative tolerance of the forces.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tol: Option<f64>,
    /// Directory where the .fe, .cmd, log and dump were kept (with --keep).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kept_in: Option<String>,
}

/// The result of solving one scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Solution {
    pub engine: EngineKind,
    /// What the converged liquid is (may differ from what was asked).
    pub morphology: Morphology,
    /// What was asked for.
    pub requested_morphology: Morphology,
    /// The control that was held fixed.
    pub control: Control,
    pub theta0_deg: f64,
    /// Surface gaps: [s12] for two beads, [s12, s13, s23] for three.
    pub gaps: Vec<f64>,
    /// Liquid volume (R^3).
    pub volume: f64,
    /// Laplace pressure P = p_l - p_v (gamma/R).
    pub pressure: f64,
    /// Interfacial energy E = A_lv - cos(theta0) * A_wetted (gamma R^2).
    pub energy: f64,
    /// Pair force across beads 1-2, attractive positive (gamma R).
    #[serde(rename = "F12")]
    pub f12: f64,
    #[serde(rename = "F13", skip_serializing_if = "Option::is_none", default)]
    pub f13: Option<f64>,
    #[serde(rename = "F23", skip_serializing_if = "Option::is_none", default)]
    pub f23: Option<f64>,
    /// Total capillary force on each bead (gamma R), in the scene's frame.
    pub force_vectors: Vec<[f64; 3]>,
    /// Estimated relative error of F12 (of the largest pair force for three beads).
    pub error_estimate: f64,
    pub converged: bool,
    pub termination: Termination,
    /// Refinement levels used (mesh engines), null for exact engines.
    pub refinements: Option<u32>,
    /// Facets in the modelled part of the surface (mesh engines).
    pub facets: Option<usize>,
    /// Wall time of the whole solve, in seconds.
    pub wall_s: f64,
    pub evolver_version: Option<String>,
    pub provenance: Provenance,
    /// Engine-specific quantities (neck radius, filling angles, energy-route
    /// force, d, h, stability, ...), flattened into the JSON object.
    #[serde(flatten)]
    pub details: Details,
}

impl Solution {
    /// The trimer crate version, for provenance.
    pub(crate) fn crate_version() -> String {
        env!("CARGO_PKG_VERSION").to_string()
    }
}
