//! The result record every engine returns, and its JSON contract.
//!
//! One `Solution` per solved scene. The field names of the JSON object are the
//! project's public contract (`engine`, `morphology`, `volume`, `pressure`,
//! `energy`, `F12`, `F13`, `F23`, `force_vectors`, `error_estimate`,
//! `converged`, `refinements`, `facets`, `wall_s`, `evolver_version`); engine
//! specific quantities go into the typed [`details::Details`], which is
//! flattened into the same object. Every result says how accurate it is (`error_estimate`) and where it
//! came from (`provenance`). The optional key `output` says which files
//! `--export-mesh` / `--render` wrote (`output.mesh_export`, `output.render`:
//! `path`, `beads_path`, `vertices` and `triangles` of the whole liquid
//! surface, a picture's `polygons`); it is absent when none was written. The
//! surface itself ([`Output::surface`]) is never serialised.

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
    /// Surface gaps: `[s12]` for two beads, `[s12, s13, s23]` for three.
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
    /// Estimated relative error of the forces: the largest of the pair
    /// forces' relative errors in `errors` (for three beads each pair force
    /// floored at 1% of the largest, [`crate::refine::PAIR_FLOOR`]).
    pub error_estimate: f64,
    /// The error bar of each reported estimate on its own, relative to it
    /// (`errors.F12`, `F13`, `F23`, `pressure`); absent when the engine
    /// gives none.
    #[serde(default, skip_serializing_if = "ErrorBars::is_empty")]
    pub errors: ErrorBars,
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
    /// What the solve handed out besides the numbers: the surface (not in
    /// the JSON) and the files written from it; the key `output` is absent
    /// when no file was written.
    #[serde(default, skip_serializing_if = "Output::is_empty")]
    pub output: Output,
}

/// Claimed relative errors of the reported estimates, one each.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ErrorBars {
    #[serde(rename = "F12", skip_serializing_if = "Option::is_none", default)]
    pub f12: Option<f64>,
    #[serde(rename = "F13", skip_serializing_if = "Option::is_none", default)]
    pub f13: Option<f64>,
    #[serde(rename = "F23", skip_serializing_if = "Option::is_none", default)]
    pub f23: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub pressure: Option<f64>,
    /// The volume's, where the control leaves it free: the trimer (evolver
    /// and rust) under pressure control, by the same series claim as the
    /// pressure's under volume control ([`crate::refine::relative_claim`]).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub volume: Option<f64>,
}

impl ErrorBars {
    pub fn is_empty(&self) -> bool {
        *self == ErrorBars::default()
    }

    /// The largest pair-force error bar (0 with none).
    pub fn pair_max(&self) -> f64 {
        [self.f12, self.f13, self.f23].into_iter().flatten().fold(0.0, f64::max)
    }
}

/// What a solve produced besides the numbers. Equality compares the files
/// written, not the surface: the surface is a by-product that a JSON round
/// trip drops (and the exact engine always hands out), not part of the result.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Output {
    /// The converged liquid surface, when the solve was asked for it
    /// ([`crate::engine::Options::surface`], for `--export-mesh` and
    /// `--render`); not in the JSON (None after a round trip).
    #[serde(skip)]
    pub surface: Option<crate::export::LiquidSurface>,
    /// What `--export-mesh` wrote (set by the command line after the solve).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub mesh_export: Option<WrittenFile>,
    /// What `--render` wrote (set by the command line after the solve).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub render: Option<WrittenFile>,
}

impl PartialEq for Output {
    fn eq(&self, other: &Output) -> bool {
        self.mesh_export == other.mesh_export && self.render == other.render
    }
}

impl Output {
    /// An output carrying `surface` (None: not asked for).
    pub fn with_surface(surface: Option<crate::export::LiquidSurface>) -> Output {
        Output { surface, ..Output::default() }
    }

    /// No file written (the JSON has no `output` key then).
    pub fn is_empty(&self) -> bool {
        self.mesh_export.is_none() && self.render.is_none()
    }
}

/// A file a solve wrote besides its result: the path, and the liquid
/// surface's size in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WrittenFile {
    pub path: String,
    /// The bead companion file (mesh formats other than .obj).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub beads_path: Option<String>,
    /// Vertices and triangles of the whole liquid surface written or drawn.
    pub vertices: usize,
    pub triangles: usize,
    /// A picture's polygons drawn, over all its views (the triangles facing
    /// the viewer, liquid and beads).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub polygons: Option<usize>,
}

impl Solution {
    /// [`crate::TrimerError::UnconvergedResult`] when the finest level did not
    /// converge (carrying this result as JSON), else `None`: what the CLI
    /// turns into exit code 4 after printing the result. A dimer whose state
    /// says it decayed (its neck closed or its throat filled: the evolver
    /// dimer's `details.state`) is [`crate::TrimerError::DimerDecays`]
    /// instead (exit 3, no such solution), as the rust dimer start's flow
    /// ends.
    pub fn unconverged(&self) -> Option<crate::TrimerError> {
        use crate::evolver::dimer::DimerState;
        match &self.termination {
            Termination::NotConverged { issues, .. } if self.details.dimer().is_some_and(|d| matches!(d.state, DimerState::NeckClosed | DimerState::ThroatFilled)) => {
                let state = self.details.dimer().expect("matched").state;
                Some(crate::TrimerError::DimerDecays {
                    state,
                    detail: format!("the dimer decays here ({state:?}): {}; the numbers in the result are the decayed state's", issues.join("; ")),
                    solution: Some(Box::new(serde_json::to_value(self).expect("Solution serialises"))),
                })
            }
            Termination::NotConverged { level, issues } => Some(crate::TrimerError::UnconvergedResult {
                level: *level,
                issues: issues.clone(),
                solution: Box::new(serde_json::to_value(self).expect("Solution serialises")),
            }),
            _ => None,
        }
    }

    /// The trimer crate version, for provenance.
    pub(crate) fn crate_version() -> String {
        env!("CARGO_PKG_VERSION").to_string()
    }
}
