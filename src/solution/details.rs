//! The engine-specific part of a [`Solution`](super::Solution): one struct per
//! engine and morphology, flattened into the same JSON object as the
//! top-level contract (so `trimer solve --json` prints one flat object).
//!
//! [`Details`] has one variant per engine + morphology; each variant's struct
//! lists every quantity that engine reports beside the contract (neck
//! radius, the other force route, descriptors d and h, the per-level table,
//! the stability verdict, ...). Shared pieces are their own structs: the
//! Hessian probe's verdict ([`StabilityDetails`], [`HessianVerdict`],
//! [`LevelProbe`]), the convergence-ratio check of the virtual-work
//! extrapolation ([`RatioCheck`]), the energy routes, and the notes a sweep
//! adds ([`WarmStartNotes`], [`TrimerSweepNotes`]).
//!
//! Readers use the fields (`sol.details.trimer()`, `sol.details.stable()`),
//! never key strings. Serialisation is untagged, and reading back tries the
//! variants in order: each struct before the rust bridge's has a required
//! key no other variant has (`force_vectors_contact`, `dimer_outcome`,
//! `start_relaxation`, `chimera_outcome`, `volumes_last_level`, `bridge_volumes`, `warm_start`,
//! `bridges`, `F12_neck`),
//! so a solution's JSON reads back into the variant it came from.
//!
//! Detail keys unified when the map became typed (old -> new):
//! - trimer `convergence_ratio` -> `convergence_ratio_F12` (and
//!   `convergence_ratio_F13` added), as the dimer's;
//! - dimer `F12_last`, `F13_last` -> `F12_last_level`, `F13_last_level`, as
//!   every other engine's;
//! - evolver bridges `F_errors: [e12, e13, e23]` -> `F12_error`, `F13_error`,
//!   `F23_error`, as the trimer's and dimer's;
//! - evolver bridge (and bridges) second probe block: the prefixed keys
//!   `pressure_stable`, `pressure_lowest_eigenvalue`, `pressure_hessian_index`,
//!   `pressure_eigenvalues`, `pressure_stability_ensemble`,
//!   `pressure_stability_symmetric_modes_only` (`volume_*` for a
//!   pressure-controlled bridge found by the volume route) -> one object
//!   `other_ensemble` with the unprefixed keys (`other_ensemble.stable`, ...,
//!   its `stability_ensemble` saying which ensemble it is);
//! - trimer without a probe: `stable`, `lowest_eigenvalue`, `hessian_index`
//!   are absent (they were null), as for the bridge; dimer without a probe:
//!   `stable` is absent (it was false), and a probed dimer now also says
//!   `stability_ensemble`; the dimer's `flow` object also has `eigenvalues`.

use serde::{Deserialize, Serialize};

use crate::axisym::Branch;
use crate::evolver::chimera::{ChimeraOutcome, Track};
use crate::evolver::dimer::DimerOutcome;
use crate::evolver::stability::{Ensemble, Stability};
use crate::evolver::trimer::StageRecord;
use crate::scene::Morphology;

/// The engine-specific quantities of one solution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Details {
    /// Built-in Rust minimizer, three-bead trimer or dimer (first: its
    /// required key `start_relaxation` is its own).
    RustThree(Box<RustThreeDetails>),
    /// Surface Evolver, three-bead trimer.
    EvolverTrimer(Box<TrimerDetails>),
    /// Surface Evolver, three-bead dimer.
    EvolverDimer(Box<DimerDetails>),
    /// Surface Evolver, three-bead chimera.
    EvolverChimera(Box<ChimeraDetails>),
    /// Surface Evolver, three separate bridges.
    EvolverBridges(Box<EvolverBridgesDetails>),
    /// Built-in Rust minimizer, three separate bridges.
    RustBridges(Box<RustBridgesDetails>),
    /// Surface Evolver, two-bead bridge.
    EvolverBridge(Box<EvolverBridgeDetails>),
    /// Exact axisymmetric engine, three separate bridges.
    AxisymBridges(Box<AxisymBridgesDetails>),
    /// Exact axisymmetric engine, two-bead bridge.
    AxisymBridge(AxisymBridgeDetails),
    /// Built-in Rust minimizer, two-bead bridge.
    RustBridge(RustBridgeDetails),
}

impl Details {
    pub fn trimer(&self) -> Option<&TrimerDetails> {
        if let Details::EvolverTrimer(d) = self { Some(d) } else { None }
    }
    pub fn dimer(&self) -> Option<&DimerDetails> {
        if let Details::EvolverDimer(d) = self { Some(d) } else { None }
    }
    pub fn chimera(&self) -> Option<&ChimeraDetails> {
        if let Details::EvolverChimera(d) = self { Some(d) } else { None }
    }
    pub fn evolver_bridges(&self) -> Option<&EvolverBridgesDetails> {
        if let Details::EvolverBridges(d) = self { Some(d) } else { None }
    }
    pub fn rust_bridges(&self) -> Option<&RustBridgesDetails> {
        if let Details::RustBridges(d) = self { Some(d) } else { None }
    }
    pub fn evolver_bridge(&self) -> Option<&EvolverBridgeDetails> {
        if let Details::EvolverBridge(d) = self { Some(d) } else { None }
    }
    pub fn axisym_bridges(&self) -> Option<&AxisymBridgesDetails> {
        if let Details::AxisymBridges(d) = self { Some(d) } else { None }
    }
    pub fn axisym_bridge(&self) -> Option<&AxisymBridgeDetails> {
        if let Details::AxisymBridge(d) = self { Some(d) } else { None }
    }
    pub fn rust_three(&self) -> Option<&RustThreeDetails> {
        if let Details::RustThree(d) = self { Some(d) } else { None }
    }
    pub fn rust_bridge(&self) -> Option<&RustBridgeDetails> {
        if let Details::RustBridge(d) = self { Some(d) } else { None }
    }

    /// The Hessian probe's results, for the mesh engines that probe.
    pub fn stability(&self) -> Option<&StabilityDetails> {
        match self {
            Details::EvolverTrimer(d) => Some(&d.stability),
            Details::EvolverDimer(d) => Some(&d.stability),
            Details::EvolverChimera(d) => Some(&d.stability),
            Details::EvolverBridges(d) => Some(&d.stability),
            Details::EvolverBridge(d) => Some(&d.stability),
            Details::RustBridge(d) => Some(&d.stability),
            Details::RustBridges(d) => Some(&d.stability),
            Details::RustThree(d) => Some(&d.stability),
            Details::AxisymBridges(_) | Details::AxisymBridge(_) => None,
        }
    }

    /// The stability verdict in the state's own ensemble, where one was
    /// reached (Hessian probe; for the exact three bridges the volume-exchange
    /// and coalescence limits). None: not probed, or an engine without one.
    pub fn stable(&self) -> Option<bool> {
        match self {
            Details::AxisymBridges(d) => Some(d.stable),
            d => d.stability().and_then(StabilityDetails::stable),
        }
    }
}

/// How much of the surface a mesh engine models (the rest by mirror symmetry).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshModel {
    Full,
    Half,
    Quarter,
    Eighth,
}

/// Which rule gave a quantity's reported value over the refinement levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimateRule {
    /// Richardson extrapolation with the measured convergence ratio.
    Richardson,
    /// Extrapolation with a convergence-ratio bracket measured for the
    /// morphology (two levels: the ratio itself is not observed).
    AssumedRatio,
    /// The finest level's value, error from the last change.
    LastLevel,
}

impl From<crate::refine::Method> for EstimateRule {
    fn from(m: crate::refine::Method) -> Self {
        match m {
            crate::refine::Method::Richardson { .. } => EstimateRule::Richardson,
            crate::refine::Method::Assumed { .. } => EstimateRule::AssumedRatio,
            crate::refine::Method::LastLevel => EstimateRule::LastLevel,
        }
    }
}

/// Which force is reported as `F12`, `F13`, `F23`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceRoute {
    /// The virtual-work forces (gradient of the energy by the bead positions).
    VirtualWork,
}

/// A bead pair, named as in the JSON (`"12"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Pair {
    #[serde(rename = "12")]
    P12,
    #[serde(rename = "13")]
    P13,
    #[serde(rename = "23")]
    P23,
}

impl Pair {
    /// The pairs in the order of `gaps` and `F12`, `F13`, `F23`.
    pub const ALL: [Pair; 3] = [Pair::P12, Pair::P13, Pair::P23];
}

// ---------------------------------------------------------------------------
// Stability
// ---------------------------------------------------------------------------

/// The Hessian probe's verdict on a state in one ensemble.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HessianVerdict {
    pub stable: bool,
    pub lowest_eigenvalue: f64,
    /// Number of negative eigenvalues.
    pub hessian_index: usize,
    /// The lowest eigenvalues, ascending.
    pub eigenvalues: Vec<f64>,
    pub stability_ensemble: Ensemble,
    /// Only mirror-symmetric modes were in the model: `stable` is then
    /// necessary, not sufficient.
    pub stability_symmetric_modes_only: bool,
}

impl From<&Stability> for HessianVerdict {
    fn from(s: &Stability) -> Self {
        HessianVerdict {
            stable: s.stable,
            lowest_eigenvalue: s.lowest_eigenvalue,
            hessian_index: s.index,
            eigenvalues: s.eigenvalues.clone(),
            stability_ensemble: s.ensemble,
            stability_symmetric_modes_only: s.symmetric_modes_only,
        }
    }
}

/// What the stability probe of a mesh solve found. Every key is absent when
/// there is nothing to say (no probe ran: no verdict, no error).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StabilityDetails {
    /// The verdict in the state's own ensemble (its keys at the top level).
    #[serde(flatten)]
    pub verdict: Option<HessianVerdict>,
    /// A fixed-volume state probed in the other ensemble too.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other_ensemble: Option<HessianVerdict>,
    /// The refinement level the probe ran on, when not simply the finest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stability_level: Option<u32>,
    /// Why a probe that ran gave no verdict.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stability_error: Option<String>,
}

impl StabilityDetails {
    /// The probe's blocks, the state's own ensemble first (a second block is
    /// the other ensemble); empty: no verdict.
    pub fn from_blocks(st: &[Stability]) -> Self {
        StabilityDetails { verdict: st.first().map(HessianVerdict::from), other_ensemble: st.get(1).map(HessianVerdict::from), ..Default::default() }
    }

    pub fn stable(&self) -> Option<bool> {
        self.verdict.as_ref().map(|v| v.stable)
    }
}

/// One level's probe in a per-level row: its results, or why it failed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LevelProbe {
    pub hessian_index: Option<usize>,
    pub lowest_eigenvalue: Option<f64>,
    pub eigenvalues: Option<Vec<f64>>,
    pub stability_error: Option<String>,
}

impl From<&std::result::Result<Stability, String>> for LevelProbe {
    fn from(r: &std::result::Result<Stability, String>) -> Self {
        let st = r.as_ref().ok();
        LevelProbe {
            hessian_index: st.map(|s| s.index),
            lowest_eigenvalue: st.map(|s| s.lowest_eigenvalue),
            eigenvalues: st.map(|s| s.eigenvalues.clone()),
            stability_error: r.as_ref().err().cloned(),
        }
    }
}

// ---------------------------------------------------------------------------
// Exact axisymmetric engine
// ---------------------------------------------------------------------------

/// A two-bead bridge of the exact engine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisymBridgeDetails {
    pub neck_radius: f64,
    pub filling_angle_deg: f64,
    pub branch: Branch,
    /// The force at the neck (the reported F12) and on the contact line.
    #[serde(rename = "F12_neck")]
    pub f12_neck: f64,
    #[serde(rename = "F12_contact")]
    pub f12_contact: f64,
    pub area_lv: f64,
    pub area_wetted: f64,
    /// dV/dP along the bridge family.
    #[serde(rename = "dV_dP")]
    pub dv_dp: f64,
}

/// One bridge of the exact three-bridge ensemble.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisymBridgeRow {
    pub pair: Pair,
    pub gap: f64,
    pub volume: f64,
    pub pressure: f64,
    pub neck_radius: f64,
    pub filling_angle_deg: f64,
    #[serde(rename = "F_neck")]
    pub f_neck: f64,
    #[serde(rename = "F_contact")]
    pub f_contact: f64,
    #[serde(rename = "dV_dP")]
    pub dv_dp: f64,
    pub branch: Branch,
}

/// Three separate bridges of the exact engine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisymBridgesDetails {
    /// Bridges 12, 13, 23.
    pub bridges: Vec<AxisymBridgeRow>,
    pub volumes: [f64; 3],
    /// Both limits of the ensemble (volume exchange, coalescence).
    pub stable: bool,
    /// "stable", else why not.
    pub stability: String,
    /// dV/dP of the whole ensemble.
    #[serde(rename = "dV_dP")]
    pub dv_dp: f64,
    /// Per bead: the angle left between its two contact circles (negative: overlap).
    pub coalescence_margin_deg: [f64; 3],
    pub branch: Branch,
}

// ---------------------------------------------------------------------------
// Surface Evolver: two-bead bridge
// ---------------------------------------------------------------------------

/// One refinement level of an evolver bridge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvolverBridgeLevel {
    pub level: u32,
    pub facets: usize,
    /// The level's virtual-work F12 (what the estimate uses).
    #[serde(rename = "F12")]
    pub f12: f64,
    /// The level's contact-line F12 (forces module route).
    #[serde(rename = "F12_contact", default)]
    pub f12_contact: f64,
    /// The contact-line F12 from bead 2's modelled line alone.
    #[serde(rename = "F12_axial")]
    pub f12_axial: f64,
    pub pressure: f64,
    pub energy: f64,
    pub volume: f64,
    pub contact_radius: f64,
    pub neck_radius: f64,
    pub converged: bool,
    pub issues: Vec<String>,
    pub wall_s: f64,
}

/// How a pressure-controlled evolver bridge was solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureRoute {
    /// Evolver held the body's pressure.
    FixedBodyPressure,
    /// The volume whose bridge has the pressure, found by secant steps.
    VolumeSecant,
}

/// F12 by the energy route (dE/ds at fixed volume) on a bridge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BridgeEnergyRoute {
    #[serde(rename = "F12_energy")]
    pub f12: f64,
    #[serde(rename = "F12_energy_level")]
    pub level: u32,
    #[serde(rename = "F12_energy_ds")]
    pub ds: f64,
    #[serde(rename = "F12_energy_return_error")]
    pub return_error: f64,
    /// Over the last two levels (ratio 4 assumed), when both ran.
    #[serde(rename = "F12_energy_richardson", default, skip_serializing_if = "Option::is_none")]
    pub richardson: Option<f64>,
}

/// What a sweep notes on a point whose warm start failed (it was then solved cold).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WarmStartNotes {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start_failure: Option<String>,
}

/// A two-bead bridge by Surface Evolver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvolverBridgeDetails {
    pub model: MeshModel,
    #[serde(rename = "F12_method")]
    pub f12_method: EstimateRule,
    #[serde(rename = "F12_richardson_ratio", default, skip_serializing_if = "Option::is_none")]
    pub f12_richardson_ratio: Option<f64>,
    #[serde(rename = "F12_last_level")]
    pub f12_last_level: f64,
    pub pressure_last_level: f64,
    pub energy_last_level: f64,
    /// Pressure control only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_control: Option<PressureRoute>,
    #[serde(flatten)]
    pub energy_route: Option<BridgeEnergyRoute>,
    /// The finest level's neck radius.
    pub neck_radius: f64,
    /// Which exact bridge the solve started from and converged to
    /// (`--branch`; the unstable one by Newton alone).
    #[serde(default)]
    pub branch: Branch,
    /// Started from a neighbouring converged surface.
    pub warm_start: bool,
    #[serde(flatten)]
    pub stability: StabilityDetails,
    pub levels: Vec<EvolverBridgeLevel>,
    #[serde(flatten)]
    pub sweep: WarmStartNotes,
}

// ---------------------------------------------------------------------------
// Surface Evolver: three separate bridges
// ---------------------------------------------------------------------------

/// One refinement level of evolver's three bridges.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvolverBridgesLevel {
    pub level: u32,
    pub facets: usize,
    #[serde(rename = "F12")]
    pub f12: f64,
    #[serde(rename = "F13")]
    pub f13: Option<f64>,
    #[serde(rename = "F23")]
    pub f23: Option<f64>,
    pub decomposition_residual: f64,
    pub out_of_plane: f64,
    pub pressure: f64,
    pub energy: f64,
    pub volume: f64,
    pub volumes: [f64; 3],
    pub filling_angles_deg: [f64; 3],
    pub converged: bool,
    pub issues: Vec<String>,
    pub clock_s: f64,
    pub wall_s: f64,
}

/// Three separate bridges by Surface Evolver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvolverBridgesDetails {
    pub model: MeshModel,
    pub decomposition_residual: f64,
    pub out_of_plane: f64,
    /// Bridges 12, 13, 23: reported (by the force's estimator), finest level, at the start.
    pub volumes: [f64; 3],
    pub volumes_last_level: [f64; 3],
    pub start_volumes: [f64; 3],
    pub filling_angles_deg: [f64; 3],
    pub coalescence_margin_deg: [f64; 3],
    #[serde(rename = "F12_method")]
    pub f12_method: EstimateRule,
    #[serde(rename = "F12_last_level")]
    pub f12_last_level: f64,
    #[serde(rename = "F13_last_level")]
    pub f13_last_level: f64,
    #[serde(rename = "F23_last_level")]
    pub f23_last_level: f64,
    /// Absolute error claims of the forces.
    #[serde(rename = "F12_error")]
    pub f12_error: f64,
    #[serde(rename = "F13_error")]
    pub f13_error: f64,
    #[serde(rename = "F23_error")]
    pub f23_error: f64,
    pub pressure_last_level: f64,
    pub energy_last_level: f64,
    #[serde(flatten)]
    pub stability: StabilityDetails,
    pub levels: Vec<EvolverBridgesLevel>,
}

// ---------------------------------------------------------------------------
// Surface Evolver: trimer and dimer
// ---------------------------------------------------------------------------

/// Whether the measured convergence ratio of the virtual-work forces fell
/// inside the bounds the extrapolation trusts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RatioCheck {
    #[serde(rename = "convergence_ratio_F12")]
    pub f12: f64,
    #[serde(rename = "convergence_ratio_F13")]
    pub f13: f64,
    /// Measured on this run's levels (else assumed).
    #[serde(rename = "convergence_ratio_measured")]
    pub measured: bool,
    #[serde(rename = "convergence_ratio_bounds")]
    pub bounds: [f64; 2],
    /// Both measured ratios inside the bounds (None: not measured).
    #[serde(rename = "convergence_ratio_in_bounds")]
    pub in_bounds: Option<bool>,
}

/// One refinement level of a trimer run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrimerLevel {
    pub level: u32,
    pub facets: usize,
    pub energy: f64,
    pub pressure: f64,
    /// The whole surface's volume (the imposed one under volume control;
    /// None in recordings made before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub volume: Option<f64>,
    #[serde(rename = "F12")]
    pub f12: f64,
    #[serde(rename = "F13")]
    pub f13: Option<f64>,
    #[serde(rename = "F23")]
    pub f23: Option<f64>,
    #[serde(rename = "F12_contact")]
    pub f12_contact: f64,
    #[serde(rename = "F13_contact")]
    pub f13_contact: Option<f64>,
    #[serde(rename = "F23_contact")]
    pub f23_contact: Option<f64>,
    pub decomposition_residual: f64,
    pub decomposition_residual_contact: f64,
    pub out_of_plane: f64,
    pub out_of_plane_contact: f64,
    #[serde(rename = "F3y_virtual_work")]
    pub f3y_virtual_work: f64,
    #[serde(rename = "F3y_contact")]
    pub f3y_contact: f64,
    pub d: Option<f64>,
    pub h: Option<f64>,
    pub cpu_s: f64,
    pub issues: Vec<String>,
    pub groomed_first: bool,
    pub newton_first_error: Option<String>,
    pub newton_first_unstable_lowest_eigenvalue: Option<f64>,
    pub regroom_error: Option<String>,
    /// Pressure control: why the groomed-first level was redone Newton first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groomed_first_issue: Option<String>,
}

/// The trimer's forces by the energy route (`--check-energy`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrimerEnergyRoute {
    /// dE/ds12 at fixed V.
    #[serde(rename = "F12_energy")]
    pub f12: f64,
    #[serde(rename = "dE_dy3")]
    pub de_dy3: f64,
    #[serde(rename = "F3y_contact")]
    pub f3y_contact: f64,
    #[serde(rename = "F3y_virtual_work")]
    pub f3y_virtual_work: f64,
    #[serde(rename = "energy_route_back_error")]
    pub back_error: f64,
}

/// What the trimer sweep notes on a point.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrimerSweepNotes {
    /// The warm start failed (the point was then solved cold).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start_failure: Option<String>,
    /// The warm start succeeded only with each volume step split this many times ...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_volume_step_split: Option<usize>,
    /// ... after failing unsplit, so.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coarse_warm_start_failure: Option<String>,
    /// Lowest eigenvalues of Newton-first states found unstable (and redone).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub newton_first_unstable_lowest_eigenvalue: Vec<f64>,
    /// The surface converged across the seam line (its own analysis says
    /// dimer) but the family crossed there continuously from a stable point
    /// (`sweep::trimer`'s continuous-crossing rule): the sweep reports it
    /// as the trimer family, `morphology: trimer`.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub crossed_seam_continuously: bool,
}

/// A three-bead trimer by Surface Evolver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrimerDetails {
    pub model: MeshModel,
    pub force_route: ForceRoute,
    pub decomposition_residual: f64,
    pub out_of_plane: f64,
    /// |sum of the bead forces| by virtual work and on the contact lines.
    pub net_force: f64,
    pub net_force_contact: f64,
    /// The paper's descriptors (throat meniscus to bead 3, to the plane).
    pub d: Option<f64>,
    pub h: Option<f64>,
    #[serde(rename = "F12_error")]
    pub f12_error: f64,
    #[serde(rename = "F13_error")]
    pub f13_error: f64,
    #[serde(rename = "F23_error")]
    pub f23_error: f64,
    #[serde(flatten)]
    pub ratio: RatioCheck,
    #[serde(rename = "F12_last_level")]
    pub f12_last_level: f64,
    #[serde(rename = "F13_last_level")]
    pub f13_last_level: f64,
    /// The contact-line route, extrapolated like the reported forces.
    #[serde(rename = "F12_contact")]
    pub f12_contact: f64,
    #[serde(rename = "F13_contact")]
    pub f13_contact: f64,
    #[serde(rename = "F23_contact")]
    pub f23_contact: f64,
    #[serde(rename = "F12_contact_error")]
    pub f12_contact_error: f64,
    #[serde(rename = "F13_contact_error")]
    pub f13_contact_error: f64,
    #[serde(rename = "F23_contact_error")]
    pub f23_contact_error: f64,
    #[serde(rename = "F12_contact_last_level")]
    pub f12_contact_last_level: f64,
    #[serde(rename = "F13_contact_last_level")]
    pub f13_contact_last_level: f64,
    pub error_estimate_contact: f64,
    pub force_vectors_contact: Vec<[f64; 3]>,
    /// Evolver's CPU clock at the finest level.
    pub cpu_s: f64,
    pub levels: Vec<TrimerLevel>,
    pub continuation: Vec<StageRecord>,
    #[serde(flatten)]
    pub stability: StabilityDetails,
    #[serde(flatten)]
    pub energy_route: Option<TrimerEnergyRoute>,
    #[serde(flatten)]
    pub sweep: TrimerSweepNotes,
}

/// The dimer's level-0 gradient flow.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DimerFlowDetails {
    pub facets: usize,
    pub blocks: usize,
    pub energy: Option<f64>,
    pub pressure: Option<f64>,
    #[serde(rename = "F12")]
    pub f12: f64,
    #[serde(rename = "F13")]
    pub f13: Option<f64>,
    #[serde(rename = "F13_contact")]
    pub f13_contact: Option<f64>,
    pub d: f64,
    pub seam_y: Vec<f64>,
    pub flow_energy: Vec<f64>,
    pub guard_hits: Vec<usize>,
    pub dimer_outcome: DimerOutcome,
    pub stable: bool,
    #[serde(flatten)]
    pub probe: LevelProbe,
}

/// One Newton level of a dimer solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DimerLevelRow {
    pub level: u32,
    pub facets: usize,
    pub energy: f64,
    pub volume: f64,
    pub pressure: f64,
    #[serde(rename = "F12")]
    pub f12: f64,
    #[serde(rename = "F13")]
    pub f13: Option<f64>,
    #[serde(rename = "F23")]
    pub f23: Option<f64>,
    #[serde(rename = "F12_contact")]
    pub f12_contact: f64,
    #[serde(rename = "F13_contact")]
    pub f13_contact: Option<f64>,
    pub decomposition_residual: f64,
    pub net_force: f64,
    pub net_force_contact: f64,
    pub d: Option<f64>,
    pub neck_z: f64,
    pub min_clearance: f64,
    pub newton_steps_first: u32,
    pub newton_steps_last: u32,
    pub newton_last_de: f64,
    pub confirm_de: f64,
    pub cycles: u32,
    pub confirmed: bool,
    pub merges: u32,
    pub converged: bool,
    pub cpu_s: f64,
    #[serde(flatten)]
    pub probe: LevelProbe,
}

/// A three-bead dimer by Surface Evolver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DimerDetails {
    pub model: MeshModel,
    pub force_route: ForceRoute,
    pub dimer_outcome: DimerOutcome,
    /// What the solve found (the flow's decay and the finest Newton level).
    pub state: crate::evolver::dimer::DimerState,
    pub d: Option<f64>,
    #[serde(rename = "F12_contact")]
    pub f12_contact: f64,
    #[serde(rename = "F13_contact")]
    pub f13_contact: f64,
    #[serde(rename = "F12_contact_error")]
    pub f12_contact_error: f64,
    #[serde(rename = "F13_contact_error")]
    pub f13_contact_error: f64,
    #[serde(rename = "F12_error")]
    pub f12_error: f64,
    #[serde(rename = "F13_error")]
    pub f13_error: f64,
    #[serde(rename = "F23_error")]
    pub f23_error: f64,
    #[serde(rename = "F12_last_level")]
    pub f12_last_level: f64,
    #[serde(rename = "F13_last_level")]
    pub f13_last_level: f64,
    pub energy_extrapolated: f64,
    pub energy_error: f64,
    #[serde(flatten)]
    pub ratio: RatioCheck,
    pub net_force: f64,
    pub net_force_contact: f64,
    /// Per Newton level: vertices merged into the receding contact line, first Newton steps.
    pub merges: Vec<u32>,
    pub newton_steps: Vec<u32>,
    pub newton_failed_at: Option<u32>,
    #[serde(flatten)]
    pub stability: StabilityDetails,
    pub flow: DimerFlowDetails,
    pub levels: Vec<DimerLevelRow>,
    /// How a sweep started the point (warm or cold, and why a warm start fell back); absent for a plain solve.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<crate::sweep::dimer::DimerSweepNotes>,
}

// ---------------------------------------------------------------------------
// Surface Evolver: chimera
// ---------------------------------------------------------------------------

/// What the chimera's error estimate is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ChimeraErrorKind {
    #[serde(rename = "raw two-level differences (level 1 minus level 0), not an extrapolation")]
    TwoLevelDifference,
    #[serde(rename = "net contact-line force over the largest force (one level)")]
    NetForce,
}

/// The chimera's start: how the volume was split at the start pressure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChimeraStartSplit {
    pub pressure: f64,
    pub dimer: f64,
    pub gap_bridge: f64,
}

/// One level of a chimera run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChimeraLevel {
    pub level: u32,
    pub facets: usize,
    pub blocks: usize,
    pub energy: Option<f64>,
    pub pressure: Option<f64>,
    pub volume: f64,
    #[serde(rename = "F12")]
    pub f12: f64,
    #[serde(rename = "F13")]
    pub f13: Option<f64>,
    #[serde(rename = "F23")]
    pub f23: Option<f64>,
    #[serde(rename = "F12_contact")]
    pub f12_contact: f64,
    #[serde(rename = "F13_contact")]
    pub f13_contact: Option<f64>,
    #[serde(rename = "F23_contact")]
    pub f23_contact: Option<f64>,
    #[serde(rename = "F12_gap")]
    pub f12_gap: f64,
    #[serde(rename = "F12_gap_virtual_work")]
    pub f12_gap_virtual_work: f64,
    pub d: f64,
    pub volume_dimer: f64,
    pub volume_gap_bridge: f64,
    pub gap_neck_radius: Option<f64>,
    pub contact_line_separation_bead2: Option<f64>,
    pub caps_overlap_bead2: bool,
    pub chimera_outcome: ChimeraOutcome,
    pub morphology: Morphology,
    pub stable: bool,
    pub guard_hits: Option<usize>,
    #[serde(flatten)]
    pub probe: LevelProbe,
}

/// A three-bead chimera by Surface Evolver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChimeraDetails {
    pub model: MeshModel,
    pub chimera_outcome: ChimeraOutcome,
    pub chimera_outcomes: Vec<ChimeraOutcome>,
    pub d: f64,
    pub volume_dimer: f64,
    pub volume_gap_bridge: f64,
    pub gap_neck_radius: Option<f64>,
    pub contact_line_separation_bead2: Option<f64>,
    pub caps_overlap_bead2: bool,
    /// The gap bridge's own F12, on its contact line and by virtual work.
    #[serde(rename = "F12_gap")]
    pub f12_gap: f64,
    #[serde(rename = "F12_gap_virtual_work")]
    pub f12_gap_virtual_work: f64,
    #[serde(rename = "F12_contact")]
    pub f12_contact: f64,
    #[serde(rename = "F13_contact")]
    pub f13_contact: Option<f64>,
    #[serde(rename = "F23_contact")]
    pub f23_contact: Option<f64>,
    /// Absolute changes from the previous level (None with one level).
    #[serde(rename = "F12_error")]
    pub f12_error: Option<f64>,
    #[serde(rename = "F13_error")]
    pub f13_error: Option<f64>,
    pub energy_error: Option<f64>,
    pub pressure_error: Option<f64>,
    pub error_kind: ChimeraErrorKind,
    pub decomposition_residual: f64,
    pub net_force: f64,
    pub start_split: ChimeraStartSplit,
    pub track: Vec<Track>,
    pub continuation: Vec<StageRecord>,
    pub continuation_seam_y: Vec<f64>,
    /// Flow legs after the first: (V, blocks).
    pub volume_steps: Vec<(f64, u32)>,
    pub flow_energy: Vec<f64>,
    pub guard_hits: Vec<usize>,
    #[serde(flatten)]
    pub stability: StabilityDetails,
    pub levels: Vec<ChimeraLevel>,
}

// ---------------------------------------------------------------------------
// Built-in Rust minimizer
// ---------------------------------------------------------------------------

/// One refinement level of the Rust minimizer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RustLevelRow {
    pub level: u32,
    pub facets: usize,
    #[serde(rename = "F12")]
    pub f12: f64,
    pub pressure: f64,
    pub energy: f64,
    pub volume: f64,
    pub converged: bool,
    /// The minimizer's stopping reason.
    pub termination: String,
    pub iterations: usize,
    pub relative_residual: f64,
    pub wall_s: f64,
}

/// A two-bead bridge by the built-in minimizer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RustBridgeDetails {
    pub model: MeshModel,
    /// Which exact bridge the solve started from and converged to
    /// (`--branch`; the unstable one by saddle-mode Newton).
    #[serde(default)]
    pub branch: Branch,
    pub levels: Vec<RustLevelRow>,
    #[serde(rename = "F12_method")]
    pub f12_method: EstimateRule,
    #[serde(rename = "F12_last_level")]
    pub f12_last_level: f64,
    pub pressure_last_level: f64,
    /// The Rust Hessian's verdict ([`crate::minimizer::stability`], the
    /// evolver probe's definitions and keys).
    #[serde(flatten)]
    pub stability: StabilityDetails,
}

/// One refinement level of the Rust minimizer's three bridges.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RustBridgesLevelRow {
    pub level: u32,
    pub facets: usize,
    #[serde(rename = "F12")]
    pub f12: f64,
    #[serde(rename = "F13")]
    pub f13: Option<f64>,
    #[serde(rename = "F23")]
    pub f23: Option<f64>,
    pub decomposition_residual: f64,
    pub pressure: f64,
    pub energy: f64,
    pub volume: f64,
    /// Bridges 12, 13, 23.
    pub bridge_volumes: [f64; 3],
    pub converged: bool,
    /// The minimizer's stopping reason.
    pub termination: String,
    pub iterations: usize,
    pub relative_residual: f64,
    pub wall_s: f64,
    /// Why the level is not a converged three-bridge state (empty if it is).
    pub issues: Vec<String>,
}

/// Three separate bridges by the built-in minimizer: the evolver engine's
/// keys where they mean the same (no stability probe).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RustBridgesDetails {
    pub model: MeshModel,
    pub decomposition_residual: f64,
    pub out_of_plane: f64,
    /// Bridges 12, 13, 23 on the finest level, and the start toroids'.
    pub bridge_volumes: [f64; 3],
    pub start_volumes: [f64; 3],
    pub filling_angles_deg: [f64; 3],
    pub coalescence_margin_deg: [f64; 3],
    #[serde(rename = "F12_method")]
    pub f12_method: EstimateRule,
    #[serde(rename = "F12_last_level")]
    pub f12_last_level: f64,
    #[serde(rename = "F13_last_level")]
    pub f13_last_level: f64,
    #[serde(rename = "F23_last_level")]
    pub f23_last_level: f64,
    /// Absolute error claims of the forces.
    #[serde(rename = "F12_error")]
    pub f12_error: f64,
    #[serde(rename = "F13_error")]
    pub f13_error: f64,
    #[serde(rename = "F23_error")]
    pub f23_error: f64,
    pub pressure_last_level: f64,
    pub energy_last_level: f64,
    pub levels: Vec<RustBridgesLevelRow>,
    /// The Rust Hessian's verdict on a converged level (`stability_level`).
    #[serde(flatten)]
    pub stability: StabilityDetails,
}

/// What relaxing the start (an evolver level dump) in Rust did to it: the
/// "does evolver's answer move" check. `*_start` are the dump's values
/// (virtual-work forces at evolver's pressure), `*_relaxed` the Rust
/// level's; whole-surface energies.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartRelaxation {
    pub energy_start: f64,
    pub energy_relaxed: f64,
    pub pressure_start: f64,
    pub pressure_relaxed: f64,
    #[serde(rename = "F12_start")]
    pub f12_start: f64,
    #[serde(rename = "F12_relaxed")]
    pub f12_relaxed: f64,
    #[serde(rename = "F13_start")]
    pub f13_start: f64,
    #[serde(rename = "F13_relaxed")]
    pub f13_relaxed: f64,
    #[serde(rename = "F23_start")]
    pub f23_start: f64,
    #[serde(rename = "F23_relaxed")]
    pub f23_relaxed: f64,
    /// Largest displacement of a vertex (None when the relaxation merged
    /// vertices: then they no longer pair up).
    pub max_vertex_move: Option<f64>,
    /// Minimizer iterations of the relaxation.
    pub iterations: usize,
}

/// One level of a rust trimer/dimer solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RustThreeLevelRow {
    pub level: u32,
    pub facets: usize,
    #[serde(rename = "F12")]
    pub f12: f64,
    #[serde(rename = "F13")]
    pub f13: Option<f64>,
    #[serde(rename = "F23")]
    pub f23: Option<f64>,
    #[serde(rename = "F12_contact")]
    pub f12_contact: f64,
    #[serde(rename = "F13_contact")]
    pub f13_contact: Option<f64>,
    #[serde(rename = "F23_contact")]
    pub f23_contact: Option<f64>,
    pub pressure: f64,
    pub energy: f64,
    pub volume: f64,
    pub d: Option<f64>,
    pub h: Option<f64>,
    /// Smallest distance of a free vertex from a bead (negative: inside).
    pub min_clearance: f64,
    /// Free vertices merged into a receding contact line at this level.
    pub merges: usize,
    pub converged: bool,
    /// The minimizer's stopping reason.
    pub termination: String,
    pub iterations: usize,
    pub relative_residual: f64,
    pub wall_s: f64,
    pub issues: Vec<String>,
}

/// The trimer or dimer by the built-in minimizer from an evolver start:
/// the evolver trimer's keys where they mean the same (no stability probe),
/// the start and what its relaxation did, and error bars of P and E.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RustThreeDetails {
    pub model: MeshModel,
    /// Where the start surface came from (`evolver level 0 dump`).
    pub start: String,
    /// The dump given with `--from-dump` (its path as given); the
    /// relaxation of it is `start_relaxation`, the stability verdict the
    /// relaxed dump's ([`crate::minimizer::from_dump`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_dump: Option<String>,
    /// Wall time of getting the start (the evolver job), s.
    pub start_wall_s: f64,
    pub start_relaxation: StartRelaxation,
    pub force_route: ForceRoute,
    pub decomposition_residual: f64,
    pub out_of_plane: f64,
    pub net_force: f64,
    pub net_force_contact: f64,
    pub d: Option<f64>,
    pub h: Option<f64>,
    #[serde(rename = "F12_method")]
    pub f12_method: EstimateRule,
    /// Absolute error claims of the virtual-work forces.
    #[serde(rename = "F12_error")]
    pub f12_error: f64,
    #[serde(rename = "F13_error")]
    pub f13_error: f64,
    #[serde(rename = "F23_error")]
    pub f23_error: f64,
    #[serde(rename = "F12_last_level")]
    pub f12_last_level: f64,
    #[serde(rename = "F13_last_level")]
    pub f13_last_level: f64,
    #[serde(rename = "F23_last_level")]
    pub f23_last_level: f64,
    /// The contact-line route over the same levels, with its errors.
    #[serde(rename = "F12_contact")]
    pub f12_contact: f64,
    #[serde(rename = "F13_contact")]
    pub f13_contact: f64,
    #[serde(rename = "F23_contact")]
    pub f23_contact: f64,
    #[serde(rename = "F12_contact_error")]
    pub f12_contact_error: f64,
    #[serde(rename = "F13_contact_error")]
    pub f13_contact_error: f64,
    #[serde(rename = "F23_contact_error")]
    pub f23_contact_error: f64,
    /// Absolute error claims of the reported P (0 under pressure control) and E.
    pub pressure_error: f64,
    pub energy_error: f64,
    pub pressure_last_level: f64,
    pub energy_last_level: f64,
    pub min_clearance: f64,
    pub levels: Vec<RustThreeLevelRow>,
    /// The Rust probe ([`crate::minimizer::stability`]) of the finest level
    /// with at most [`crate::minimizer::stability::MAX_FACETS`] facets.
    #[serde(flatten)]
    pub stability: StabilityDetails,
}

#[cfg(test)]
mod tests {
    use crate::axisym::{solve_scene, Branch};
    use crate::scene::{Control, Gaps3, Morphology, Scene};
    use crate::solution::Solution;

    /// The JSON of a solution reads back into the same variant and values.
    fn round_trip(sol: &Solution) {
        let back: Solution = serde_json::from_str(&crate::report::json(sol)).unwrap();
        assert_eq!(&back, sol);
    }

    #[test]
    fn exact_engine_details_round_trip_through_json() {
        let two = solve_scene(&Scene::two_beads(0.1, 5.0, Control::Volume(0.05)).unwrap(), Branch::Stable).unwrap();
        assert!(two.details.axisym_bridge().is_some_and(|d| d.neck_radius > 0.0));
        round_trip(&two);
        let scene = Scene::three_beads(Gaps3 { s12: 0.05, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.1), Morphology::Bridges).unwrap();
        let three = crate::axisym::bridges::solve_scene(&scene, Branch::Stable).unwrap();
        assert_eq!(three.details.stable(), Some(true));
        let j = serde_json::to_value(&three).unwrap();
        assert_eq!(j["bridges"][1]["pair"], "13");
        assert_eq!(j["stability"], "stable");
        round_trip(&three);
    }
}
