//! Evolver engine for three beads (issue 4): the trimer run (continuation from
//! a large contact angle, refinement levels, each level after the first two
//! as its own job so that `--tol` can stop refinement), bead forces by two
//! routes from each level dump (contact line reassembled over the mirror
//! planes; virtual work, the exact derivative of the discrete energy), the
//! pair decomposition, the shape descriptors d and h, the classification of
//! the converged surface, the levels run by the refinement executor
//! ([`crate::refine::run`]; the reported forces are the virtual-work ones,
//! estimated with the ratio bracket [`VIRTUAL_WORK_RATIO_BOUNDS`]), the
//! stability probe of [`crate::evolver::stability`] on the last level, and the energy
//! route (dE/ds12 with bead 3 kept touching, dE/dy3 for bead 3 moved along y)
//! from shifted level dumps. The dimer shares the start, continuation and
//! level analysis of this module; its own run lives in [`crate::evolver::dimer`].

pub mod datafile;

use std::time::{Duration, Instant};

use nalgebra::{Point3, Vector3};
use serde::Serialize;

use crate::evolver::EvolverOptions;
use crate::evolver::trimer::datafile::{
    ASYM_PRE_NEWTON_BLOCKS, BeadMove, CON_PLANE_Z, DatafileSpec, EAR_WEED_AREA, ModelKind, ScriptSpec, ThreeModel, TrimerStart, check_start, continuation, continue_script,
    datafile, energy_script, script_parts, trimer_start,
};
use crate::evolver::dump::{Results, parse_dump, parse_results};
use crate::evolver::protocol::{BurstLine, EnergyMoveLine, EnergyStartLine, FailLine, LevelLine, Record, StageLine};
use crate::error::{HeldStep, MirrorPlane, Result, TrimerError};
use crate::forces::{Mirror, PairForces, bead_forces, contact_edges, decompose, reassemble, virtual_work_forces};
use crate::mesh::Mesh;
use crate::evolver::runner::{EvolverJob, EvolverRunner};
use crate::scene::{Control, Morphology, Scene};
use crate::refine::{Convergence, Estimate, ForceScale, LevelSolver, Plan, Priors, RatioBracket, RatioSpread, Samples};
use crate::solution::details::{Details, ForceRoute, MeshModel, RatioCheck, StabilityDetails, TrimerDetails, TrimerEnergyRoute, TrimerLevel};
use crate::solution::{EngineKind, Solution, Termination};
use crate::evolver::stability::{NormalField, Probe, Stability};

/// Contact angle (degrees) the trimer continuation starts from.
pub(crate) const THETA_START_DEG: f64 = 50.0;

/// Contact angle (degrees) the dimer continuation starts from. From 50 deg the
/// dimer's throat meniscus runs into the throat on the way down (measured at
/// V = 0.13, s12 = 0: the seam crossing moves from y = 0.25 past the 12
/// contact at 5 deg); from 20 deg it stays next to bead 3 (y = 0.70).
pub(crate) const DIMER_THETA_START_DEG: f64 = 20.0;

/// The scene the trimer's cold start is built for when another one is asked
/// for (`ThreeSettings::anchor`): the paper's reference gaps and volume,
/// where the continuation from 50 degrees ends at equilibrium. Away from it
/// the direct continuation ends off equilibrium and level 0's Newton
/// diverges: at s12 = 0.1 below about V = 0.195 (at V = 0.15 it ended at
/// E = -1.5887, P = -7.554, against the equilibrium E = -1.67003,
/// P = -6.8993 that the Newton volume steps from the anchor reach at level
/// 0), and at s12 = 0.15, V = 0.2 (E -1.8016 against -1.8202; level 0 blew
/// up). From the anchor, Newton volume steps and then Newton bead steps
/// reach those scenes (measured).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    /// Gaps s12, s13, s23.
    pub(crate) gaps: [f64; 3],
    /// Total volume.
    pub(crate) volume: f64,
}

/// The default [`Anchor`]: s12 = 0.1, bead 3 touching, V = 0.2.
pub(crate) const TRIMER_ANCHOR: Anchor = Anchor { gaps: [0.1, 0.0, 0.0], volume: 0.2 };

/// The total volume of [`TRIMER_ANCHOR`].
pub const TRIMER_VOLUME_ANCHOR: f64 = TRIMER_ANCHOR.volume;

/// Tunable settings of a three-bead run (defaults are what was measured to work).
#[derive(Clone, Debug, PartialEq)]
pub struct ThreeSettings {
    pub start: TrimerStart,
    /// Contact angle (degrees) of the start surface and the first stage.
    pub theta_start_deg: f64,
    /// Continuation stages from theta_start_deg to theta0.
    pub stages: usize,
    /// Refinements of the start mesh before the continuation.
    pub pre_refine: u32,
    /// Refinement levels after the continuation (level 0 is the continuation mesh).
    pub levels: u32,
    pub g_block: u32,
    pub stage_blocks: u32,
    pub h_tol: f64,
    pub max_hessian: u32,
    pub max_cycles: u32,
    /// Step of the energy-route differences (s12 and y3) at level 0; halved
    /// per level with the mesh size ([`ThreeSettings::energy_step`]).
    pub ds: f64,
    /// Force a model (e.g. half on a symmetric scene); None: what the scene needs.
    pub model: Option<ModelKind>,
    /// Stability probe ([`crate::evolver::stability`]) after the last level of the job.
    pub eigen: bool,
    /// Converge cycles at level 0 (see `ScriptSpec::level0_cycles`).
    pub level0_cycles: u32,
    /// Grooming blocks before level 0's first Newton phase; None: 0 for the
    /// quarter model, `ASYM_PRE_NEWTON_BLOCKS` for the half and full models
    /// (whose first Newton step diverges without them).
    pub pre_newton_blocks: Option<u32>,
    /// Refine once more just before this continuation stage (1-based; None:
    /// all stages on the `pre_refine` mesh). With `pre_refine: 1` the early
    /// stages run on 384 facets and the late ones on 1536 (measured:
    /// README.md, last section; not the default).
    pub refine_before_stage: Option<usize>,
    /// A trimer at another scene than this one (volume control), or any
    /// pressure-control trimer: the start surface and the continuation are
    /// built for the anchor, level 0 converges there, then Newton volume
    /// steps and Newton bead steps (`datafile::three::{volume_step_lines,
    /// gap_step_lines}`) take it to the scene's volume and gaps at level 0;
    /// in pressure control volume steps as a secant in P
    /// (`pressure_step_lines`) find the pressure, which is then fixed.
    /// None: the continuation goes to every scene directly.
    pub anchor: Option<Anchor>,
}

impl Default for ThreeSettings {
    fn default() -> Self {
        ThreeSettings {
            start: TrimerStart { alpha: 55f64.to_radians(), alpha_top: 15f64.to_radians(), nu: 8, nv: 6, margin: 0.03, dimer_d: 0.1 },
            theta_start_deg: THETA_START_DEG,
            stages: 10,
            pre_refine: 2,
            levels: 2,
            g_block: 20,
            stage_blocks: 5,
            h_tol: 1e-12,
            max_hessian: 10,
            max_cycles: 3,
            ds: 1e-3,
            model: None,
            eigen: true,
            level0_cycles: 1,
            pre_newton_blocks: None,
            refine_before_stage: None,
            anchor: Some(TRIMER_ANCHOR),
        }
    }
}

impl ThreeSettings {
    /// The energy-route step at `level`: `ds / 2^level`. A fixed 1e-3 at level
    /// 2 (edges 1.4e-3 at the shortest) made Newton meet an indefinite Hessian
    /// (index 7 to 135) after the second y3 move and the job abort; 2.5e-4
    /// converges there (measured). The difference error (O(ds^2)) stays far
    /// below the discretisation error.
    pub fn energy_step(&self, level: u32) -> f64 {
        self.ds / f64::from(1u32 << level.min(20))
    }

    /// The defaults for a scene's morphology: the dimer's start caps are
    /// narrower (bead 1, 2 caps face bead 3 and must stay off the 12 contact).
    pub fn for_scene(scene: &Scene) -> ThreeSettings {
        let mut set = ThreeSettings::default();
        if scene.morphology == Morphology::Dimer {
            set.start.alpha = 40f64.to_radians();
            set.start.alpha_top = 20f64.to_radians();
            set.theta_start_deg = DIMER_THETA_START_DEG;
            // From 20 deg the first stage needs 8 blocks to put the volume on target.
            set.stage_blocks = 8;
        }
        set
    }
}

/// One continuation stage as evolver reported it.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct StageRecord {
    pub(crate) theta0_deg: f64,
    pub(crate) energy: f64,
    pub(crate) volume: f64,
    pub(crate) pressure: f64,
    pub(crate) min_clearance: f64,
    pub(crate) min_pole: f64,
}

/// Why a level's surface is not trustworthy (numbers from its `TRIMER
/// level` line). Shown, and serialised in the JSON `levels`, as a sentence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LevelIssue {
    /// A free vertex is `depth` inside a bead.
    InsideBead { depth: f64 },
    /// A contact line came near its pole's antipode (smallest 1 + p.u).
    NearAntipode { min_pole: f64 },
    /// Free vertices resting on a guard constraint.
    GuardHits { vertices: usize },
    /// The level's cycles ended before the convergence bar was met; `g_after`
    /// is |dE| of the confirming g pass after Newton (whole surface). Level 0
    /// of a warm start is not expected to meet the bar.
    NotConverged { cycles: u32, g_after: f64 },
    /// The whole-surface volume is off its target (volume control).
    VolumeOff { volume: f64, target: f64 },
}

impl std::fmt::Display for LevelIssue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LevelIssue::InsideBead { depth } => write!(f, "free vertex {depth:.2e} inside a bead"),
            LevelIssue::NearAntipode { min_pole } => write!(f, "contact line near its pole's antipode (1+p.u = {min_pole:.3})"),
            LevelIssue::GuardHits { vertices } => write!(f, "{vertices} free vertices rest on a guard constraint"),
            LevelIssue::NotConverged { cycles, g_after } => write!(f, "not converged after {cycles} cycles (g after Newton changed E by {g_after:.2e})"),
            LevelIssue::VolumeOff { volume, target } => write!(f, "volume {volume} off target {target}"),
        }
    }
}

impl Serialize for LevelIssue {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// A level's issues as one line (`; ` between them), for messages.
pub(crate) fn issues_text(issues: &[LevelIssue]) -> String {
    issues.iter().map(ToString::to_string).collect::<Vec<_>>().join("; ")
}

/// One converged refinement level.
#[derive(Clone, Debug)]
pub struct Level {
    pub level: u32,
    /// What the level's dump gives: forces by both routes (whole surface),
    /// their pair decompositions, d, h, the classification and the facet count.
    pub analysis: LevelAnalysis,
    /// Whole-surface energy E = A - cos(theta0) A_wet.
    pub energy: f64,
    /// Evolver's total energy of the whole surface as printed (in pressure
    /// control it includes -P V): the next level's convergence bar uses it.
    pub(crate) evolver_energy: f64,
    /// Whole-surface volume.
    pub volume: f64,
    pub pressure: f64,
    /// |dE| of the last hessian step (whole surface).
    pub hessian_de: f64,
    /// |dE| of the confirming g pass after Newton (whole surface).
    pub g_after: f64,
    /// Evolver's CPU clock (seconds, continuation included, summed over the
    /// jobs of a run) when the level was done.
    pub clock: f64,
    /// Reasons the level is not trustworthy (empty when it is).
    pub issues: Vec<LevelIssue>,
    /// A refined level whose first cycle groomed before Newton (pressure
    /// control, or the retry after Newton first failed).
    pub groomed_first: bool,
    /// Why the Newton-first job failed, when the level was redone.
    pub newton_first_error: Option<String>,
    /// The lowest eigenvalue of the probe on this level's Newton-first
    /// state, when that state was found unstable and the level was redone
    /// grooming first ([`regroom_unstable`]; `newton_first_error` then says so).
    pub(crate) newton_first_unstable: Option<f64>,
    /// Why the groomed redo of an unstable Newton-first level failed (the
    /// level and its probe are then the Newton-first ones).
    pub(crate) regroom_error: Option<String>,
    /// Pressure control: why the groomed-first level was redone Newton
    /// first (its issue), when the redo was clean ([`continue_level`]).
    pub(crate) groomed_first_issue: Option<String>,
    pub dump: String,
}

/// The continuation and levels of one scene.
#[derive(Clone, Debug)]
pub struct ThreeRun {
    pub model: ThreeModel,
    pub stages: Vec<StageRecord>,
    pub levels: Vec<Level>,
    /// The probe of the last level (fixed V in volume control, fixed P in
    /// pressure control; the state's own ensemble), when one ran and parsed.
    pub(crate) stability: Vec<Stability>,
    /// Why the probe gave nothing, when it was asked for and failed.
    pub(crate) stability_error: Option<String>,
    pub(crate) wall: Duration,
    pub(crate) log: String,
}

/// Energy-route forces at one level.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EnergyRoute {
    /// dE/ds12 at fixed V, bead 3 kept touching beads 1 and 2 (= F12).
    pub f12: f64,
    /// dE/dy3 for bead 3 moved along y (one-sided, second order).
    pub de_dy3: f64,
    /// |E after returning to the start| - E0 (reversibility of the moves).
    pub back_error: f64,
    pub(crate) ds: f64,
}

pub(crate) fn job_timeout(opts: &EvolverOptions) -> Duration {
    opts.timeout
}

pub(crate) fn stage_records(res: &Results) -> Result<Vec<StageRecord>> {
    Ok(res
        .records::<StageLine>()?
        .into_iter()
        .map(|st| StageRecord {
            theta0_deg: st.theta0_deg,
            energy: st.energy,
            volume: st.volume,
            pressure: st.pressure,
            min_clearance: st.min_clearance,
            min_pole: st.min_pole,
        })
        .collect())
}

/// The point where the interface crosses the seam line (through the midpoint
/// of beads 1, 2 and bead 3's centre, in z = 0), from the boundary edges in
/// the mirror plane z = 0: the crossing farthest from bead 3.
fn seam_crossing(mesh: &Mesh, model: &ThreeModel) -> Option<Point3<f64>> {
    let c = |i: usize| model.beads[i].center;
    let m12 = Point3::from((c(0).coords + c(1).coords) / 2.0);
    let along = (c(2) - m12).normalize();
    let n = Vector3::z().cross(&along);
    let mut best: Option<(f64, Point3<f64>)> = None;
    for e in mesh.edges_on_constraint(CON_PLANE_Z) {
        let [a, b] = mesh.edges[e].v;
        let (pa, pb) = (mesh.vertices[a].pos, mesh.vertices[b].pos);
        let (sa, sb) = (n.dot(&(pa - m12)), n.dot(&(pb - m12)));
        if sa * sb > 0.0 || sa == sb {
            continue;
        }
        let t = sa / (sa - sb);
        let p = pa + t * (pb - pa);
        let dist = (p - c(2)).norm();
        if best.is_none_or(|(d, _)| dist > d) {
            best = Some((dist, p));
        }
    }
    best.map(|(_, p)| p)
}

/// Lamella thickness: twice the lowest height of a free vertex above the
/// interior of the triangle of centres (mirror symmetry in z = 0); None when
/// the lowest point lies at the triangle's edge (no concave throat meniscus).
fn lamella(mesh: &Mesh, model: &ThreeModel) -> Option<f64> {
    let c: Vec<Point3<f64>> = model.beads.iter().map(|b| b.center).collect();
    let edge_dist = |p: &Point3<f64>| -> Option<f64> {
        let mut dmin = f64::INFINITY;
        let mut sign = 0.0;
        for k in 0..3 {
            let (a, b) = (c[k], c[(k + 1) % 3]);
            let t = b - a;
            let cross = t.x * (p.y - a.y) - t.y * (p.x - a.x);
            if sign == 0.0 {
                sign = cross.signum();
            } else if cross.signum() != sign {
                return None;
            }
            dmin = dmin.min(cross.abs() / (t.x * t.x + t.y * t.y).sqrt());
        }
        Some(dmin)
    };
    let cap_cons: Vec<usize> = model.caps.iter().map(|c| c.constraint).collect();
    let mut best: Option<(f64, f64)> = None;
    for v in &mesh.vertices {
        if v.pos.z <= 0.0 || v.constraints.iter().any(|k| cap_cons.contains(k)) {
            continue;
        }
        if let Some(de) = edge_dist(&v.pos)
            && best.is_none_or(|(z, _)| v.pos.z < z)
        {
            best = Some((v.pos.z, de));
        }
    }
    match best {
        Some((z, de)) if de > 0.05 => Some(2.0 * z),
        _ => None,
    }
}

/// Classifies the converged surface of the one-body model: a trimer when the
/// interface crosses the seam line beyond the line of centres of beads 1 and
/// 2 (liquid spans the gap and fills the throat), a dimer when it crosses
/// between that line and bead 3.
pub(crate) fn classify(model: &ThreeModel, crossing: Option<Point3<f64>>) -> Morphology {
    let c = |i: usize| model.beads[i].center;
    let m12 = Point3::from((c(0).coords + c(1).coords) / 2.0);
    let along = (c(2) - m12).normalize();
    match crossing {
        Some(p) if (p - m12).dot(&along) <= 0.0 => Morphology::Trimer,
        Some(_) => Morphology::Dimer,
        None => Morphology::Other,
    }
}

pub(crate) fn mirrors_of(model: &ThreeModel) -> Vec<Mirror> {
    model
        .mirrors
        .iter()
        .map(|m| if m.constraint == CON_PLANE_Z { Mirror::z0() } else { Mirror::x0() })
        .collect()
}

/// What one dumped level gives besides evolver's printed numbers.
#[derive(Clone, Debug)]
pub struct LevelAnalysis {
    pub forces: Vec<Vector3<f64>>,
    pub pairs: PairForces,
    pub vw_forces: Vec<Vector3<f64>>,
    pub vw_pairs: PairForces,
    pub d: Option<f64>,
    pub h: Option<f64>,
    pub morphology: Morphology,
    pub facets: usize,
    /// The level's mesh (the modelled part) and the model's mirror planes:
    /// the surface `--export-mesh` and `--render` make whole.
    pub mesh: Mesh,
    pub mirrors: Vec<Mirror>,
}

impl LevelAnalysis {
    /// The level's liquid surface (a copy of its mesh).
    pub fn surface(&self) -> crate::export::LiquidSurface {
        crate::export::LiquidSurface::Modelled { mesh: self.mesh.clone(), mirrors: self.mirrors.clone() }
    }
}

/// Forces (contact line and virtual work), decomposition and descriptors of
/// one dumped level.
pub fn analyse_level(model: &ThreeModel, theta0_rad: f64, pressure: f64, dump: &str) -> Result<LevelAnalysis> {
    analyse_mesh(model, theta0_rad, pressure, parse_dump(dump)?)
}

/// [`analyse_level`] of a parsed (or Rust-relaxed) mesh of the model.
pub fn analyse_mesh(model: &ThreeModel, theta0_rad: f64, pressure: f64, mesh: Mesh) -> Result<LevelAnalysis> {
    let map: Vec<(usize, usize)> = model.caps.iter().map(|c| (c.constraint, c.bead)).collect();
    let edges = contact_edges(&mesh, &map, &model.beads)?;
    let full = reassemble(&edges, &mirrors_of(model), &model.beads)?;
    let forces = bead_forces(&full, &model.beads, theta0_rad, pressure);
    let pairs = decompose(&model.beads, &forces)?;
    let crossing = seam_crossing(&mesh, model);
    let d = crossing.map(|p| (p - model.beads[2].center).norm() - model.beads[2].radius);
    let h = lamella(&mesh, model);
    let morphology = classify(model, crossing);
    let vw_forces = virtual_work_forces(&mesh, &map, &model.beads, pressure, &mirrors_of(model))?;
    let vw_pairs = decompose(&model.beads, &vw_forces)?;
    let facets = mesh.facets.len();
    Ok(LevelAnalysis { forces, pairs, vw_forces, vw_pairs, d, h, morphology, facets, mesh, mirrors: mirrors_of(model) })
}

/// The generated first job of a scene (its start surface passed the
/// independent start check): model, the `.fe` datafile and the `.cmd` script
/// (deterministic: same input, same bytes).
pub struct ThreeJob {
    pub model: ThreeModel,
    pub datafile: String,
    pub script: String,
    /// The script's continuation part (before its levels).
    pub(crate) continuation: String,
    pub(crate) outputs: Vec<String>,
}

/// Builds the datafile and script of a trimer scene.
pub fn build_job(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings) -> Result<ThreeJob> {
    if !matches!(scene.morphology, Morphology::Trimer | Morphology::Dimer) {
        return Err(TrimerError::invalid(
            "morphology",
            scene.morphology,
            "trimer or dimer for the evolver three-bead engine (its bridges and chimera start surfaces are not implemented yet; three bridges: --engine axisym)",
        ));
    }
    let model = match set.model {
        Some(kind) => ThreeModel::new(scene, kind)?,
        None => ThreeModel::for_scene(scene, opts.full)?,
    };
    // A trimer away from the anchor (and every trimer in pressure control):
    // the datafile and the continuation are the anchor's (same model kind),
    // then Newton steps in volume, gaps and (pressure control) along the
    // branch to the pressure. `anchored`: (anchor, target volume or None
    // in pressure control, target gaps).
    let target_gaps = scene.gaps3().map(|g| g.as_array());
    let anchored = match (scene.control, scene.morphology, set.anchor, target_gaps) {
        (Control::Volume(v), Morphology::Trimer, Some(a), Some(g)) => {
            let same = (0..3).all(|k| (g[k] - a.gaps[k]).abs() < 1e-9) && (v - a.volume).abs() < 1e-12;
            (!same).then_some((a, Some(v), g))
        }
        (Control::Pressure(_), Morphology::Trimer, Some(a), Some(g)) => Some((a, None, g)),
        _ => None,
    };
    let built = match anchored {
        Some((a, _, _)) => {
            let sc = Scene::three_beads(crate::scene::Gaps3 { s12: a.gaps[0], s13: a.gaps[1], s23: a.gaps[2] }, scene.theta0_deg, Control::Volume(a.volume), scene.morphology)?;
            ThreeModel::new(&sc, model.kind)?
        }
        None => model.clone(),
    };
    let mesh = trimer_start(&built, &set.start)?;
    let ck = check_start(&built, &mesh, &set.start);
    if !(ck.min_clearance > 0.0 && ck.max_sphere_error < 1e-9 && ck.volume_part > 0.0) {
        return Err(TrimerError::NoSolution(format!("trimer start surface failed its checks: {ck:?}")));
    }
    let copies = model.kind.copies();
    let (target, pressure_control) = match scene.control {
        Control::Volume(v) => (v / copies, false),
        Control::Pressure(p) => (p, true),
    };
    let spec = DatafileSpec {
        theta0_deg: set.theta_start_deg,
        volume_part: Some(ck.volume_part),
        pressure: None,
        title: format!(
            "trimer: three beads, gaps {:?}, theta0 {} deg, {:?}, {:?} model",
            scene.gaps3().map(|g| g.as_array()),
            scene.theta0_deg,
            scene.control,
            model.kind
        ) + &anchored.map_or(String::new(), |(a, _, _)| format!("; built at the anchor gaps {:?}, V = {} and stepped there at level 0", a.gaps, a.volume)),
        guards: true,
    };
    let fe = datafile(&built, &mesh, &spec)?;
    // Pressure control without an anchor: the volume continuation runs at
    // the start volume, then secant steps in volume find the requested
    // pressure, then it is fixed.
    let continuation_target = match anchored {
        Some((a, _, _)) => a.volume / copies,
        None if pressure_control => ck.volume_part,
        None => target,
    };
    let mut stages = continuation(set.theta_start_deg, ck.volume_part, scene.theta0_deg, continuation_target, set.stages);
    if let Some(k) = set.refine_before_stage {
        let n = stages.len();
        let st = k.checked_sub(1).and_then(|i| stages.get_mut(i)).ok_or_else(|| TrimerError::invalid("refine_before_stage", k, format!("a continuation stage (1..={n})")))?;
        st.refine_first = true;
    }
    let mut sspec = script_spec(&built, set, stages, pressure_control.then_some(target), scene);
    if let Some((a, v, g)) = anchored {
        sspec.volume_steps = v.filter(|v| (v - a.volume).abs() > 1e-12).map(|v| (a.volume, v));
        sspec.gap_steps = (0..3).any(|k| (g[k] - a.gaps[k]).abs() >= 1e-9).then_some((a.gaps, g));
        if pressure_control {
            // the pressure is reached by Newton volume steps at level 0, not
            // by the direct continuation's secant
            sspec.pressure_steps = Some(target);
            sspec.pressure_target = None;
        }
    }
    let parts = script_parts(&built, &sspec)?;
    let outputs: Vec<String> = (0..=set.levels).map(ScriptSpec::dump_name).collect();
    Ok(ThreeJob { model, datafile: fe, script: parts.script, continuation: parts.continuation, outputs })
}

/// The probe the driver runs on its last level: the scene's own ensemble
/// (fixed V in volume control, fixed P in pressure control), the special
/// normal Newton converged with, the L2 metric; mirror models see only the
/// symmetric modes.
pub(crate) fn stability_probe(scene: &Scene, model: &ThreeModel) -> Probe {
    Probe::new(scene.control, NormalField::Special, model.kind != ModelKind::Full)
}

pub(crate) fn script_spec(model: &ThreeModel, set: &ThreeSettings, stages: Vec<crate::evolver::trimer::datafile::Stage>, pressure_target: Option<f64>, scene: &Scene) -> ScriptSpec {
    ScriptSpec {
        stages,
        levels: set.levels,
        g_block: set.g_block,
        stage_blocks: set.stage_blocks,
        h_tol: set.h_tol,
        max_hessian: set.max_hessian,
        max_cycles: set.max_cycles,
        pressure_control: false,
        pressure_target,
        pre_refine: set.pre_refine,
        guards: true,
        stability: set.eigen.then(|| stability_probe(scene, model)),
        level0_cycles: set.level0_cycles,
        pre_newton_blocks: set.pre_newton_blocks.unwrap_or(if model.kind == ModelKind::Quarter { 0 } else { ASYM_PRE_NEWTON_BLOCKS }),
        volume_steps: None,
        gap_steps: None,
        pressure_steps: None,
    }
}

/// The paper's reference scenes that the evolver engine can build, as
/// (file stem, scene): the trimer at V = 0.2, s12 = 0.1, theta0 = 5 deg.
pub fn reference_scenes() -> Result<Vec<(String, Scene)>> {
    use crate::scene::Gaps3;
    Ok(vec![(
        "trimer_V0.2_s12_0.1".to_string(),
        Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer)?,
    )])
}

/// Runs the continuation and the refinement levels `0..=set.levels` of a
/// trimer scene: one evolver job for the continuation and level 0 (job
/// `three`), then one job per refined level from the previous level's dump
/// ([`continue_level`]); the stability probe follows the last level when
/// `set.eigen`.
pub fn run_levels(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, runner: &dyn EvolverRunner) -> Result<ThreeRun> {
    let mut run = run_level0(scene, opts, &ThreeSettings { levels: 0, eigen: set.eigen && set.levels == 0, ..set.clone() }, runner)?;
    for k in 1..=set.levels {
        continue_level(scene, opts, &ThreeSettings { eigen: set.eigen && k == set.levels, ..set.clone() }, &mut run, runner)?;
    }
    Ok(run)
}

/// The first job (continuation and level 0). When it fails in evolver (an
/// abort or a blow-up after the continuation; ERROR 2552 in hessian setup
/// measured at V = 0.15, s12 = 0.1) and level 0 did not groom before Newton
/// (the quarter model's default), the job is redone grooming first: the
/// half/full models' `ASYM_PRE_NEWTON_BLOCKS` blocks and weeding facets
/// below `EAR_WEED_AREA` before level 0's Newton (job `three_groomed`;
/// level 0 then says so in `groomed_first`). When that fails too the error
/// is `NotConverged` quoting both attempts' log tails. The successful path
/// runs the same job as before (generated files unchanged).
fn run_level0(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, runner: &dyn EvolverRunner) -> Result<ThreeRun> {
    let groomed_already = match set.pre_newton_blocks {
        Some(n) => n > 0,
        None => set.model.map(|k| k != ModelKind::Quarter).unwrap_or(opts.full || !scene.mirror_x()),
    };
    match run_first_job(scene, opts, set, runner, "three") {
        Ok(run) => Ok(run),
        Err(e) if !groomed_already && level0_retryable(&e) => {
            let groomed = ThreeSettings { pre_newton_blocks: Some(ASYM_PRE_NEWTON_BLOCKS), ..set.clone() };
            let mut run = match run_first_job(scene, opts, &groomed, runner, "three_groomed") {
                Ok(run) => run,
                Err(e2) => return Err(TrimerError::AttemptsFailed {
                    reason: format!(
                        "the first job (continuation, level 0 and any Newton steps from the anchor; the last progress line says where it stopped) failed with Newton right after the continuation ({e}) and after {ASYM_PRE_NEWTON_BLOCKS} more grooming blocks and weeding facets below {EAR_WEED_AREA:e} ({e2}); \
                         the continuation's end state is probably not close to an equilibrium (measured for the direct continuation at V = 0.15, s12 = 0.1 and at s12 = 0.15, V = 0.2, which is why scenes other than the anchor are reached by Newton steps from it: ThreeSettings::anchor)"
                    ),
                    attempts: vec![e, e2],
                }),
            };
            if let Some(l) = run.levels.first_mut() {
                l.groomed_first = true;
                l.newton_first_error = Some(e.to_string());
            }
            Ok(run)
        }
        Err(e) => Err(e),
    }
}

/// First-job failures worth redoing level 0 grooming first: evolver aborted
/// or reported an error, or level 0's results are non-finite. A failed
/// continuation check (`TRIMER fail`), a timeout, or an abort in the Newton
/// steps from the anchor (the last progress line is a `TRIMER vstep`; the
/// retry repeated the whole path and failed at the same step, measured at
/// s12 = 0.15, V = 0.12) would only repeat.
fn level0_retryable(e: &TrimerError) -> bool {
    match e {
        // a failure in the Newton steps from the anchor (after level 0 at
        // the anchor converged) is not what grooming before level 0 mends
        TrimerError::EvolverFailed { last_progress: Some(p), .. } if progress_record(p) == Some("vstep") => false,
        TrimerError::EvolverFailed { .. } | TrimerError::BlowUp { .. } => true,
        _ => false,
    }
}

/// The record name of a script's progress line (`vstep` in `TRIMER vstep 513 ...`).
fn progress_record(line: &str) -> Option<&str> {
    let mut words = line.split_whitespace();
    (words.next() == Some("TRIMER")).then(|| words.next()).flatten()
}

/// The continuation and levels `0..=set.levels` in a single job (`name`).
fn run_first_job(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, runner: &dyn EvolverRunner, name: &str) -> Result<ThreeRun> {
    let t0 = Instant::now();
    let ThreeJob { model, datafile: fe, script: cmd, outputs, .. } = build_job(scene, opts, set)?;
    let job = EvolverJob { name: name.into(), datafile: fe, script: cmd, outputs, timeout: job_timeout(opts) };
    let mut out = run_prepared_job(scene, model, &job, runner)?;
    if set.eigen {
        let log = out.log.clone();
        read_stability(scene, &mut out, &log);
    }
    out.wall = t0.elapsed();
    Ok(out)
}

fn read_stability(scene: &Scene, run: &mut ThreeRun, log: &str) {
    match crate::evolver::stability::parse(log, &stability_probe(scene, &run.model)) {
        Ok(st) => {
            run.stability = st;
            run.stability_error = None;
        }
        Err(e) => {
            run.stability = Vec::new();
            run.stability_error = Some(e.to_string());
        }
    }
}

/// Continues a run by one level in a new evolver job: loads the last level's
/// dump, refines, converges (the refined-level cycles), checks and dumps; the
/// stability probe follows when `set.eigen`. Evolver's clock restarts in the
/// new job: the level's `clock` adds the previous level's (CPU time of the
/// whole chain). The job is named `three_L{level}`. In volume control the
/// first cycle starts with Newton (measured 2.5-3x faster than grooming
/// first); when that job fails (evolver aborts: measured on the reference
/// scene after the half model's pre-Newton grooming, level 1, ERROR 2552 in
/// hessian setup) or blows up, the level is redone from the same dump with
/// grooming first (job `three_L{level}_groomed`; the level then says so in
/// `groomed_first`). In pressure control the first cycle grooms first; a
/// groomed level that leaves a free vertex inside a bead is redone Newton
/// first from the same dump (job `three_L{level}_newton`), and the redo is
/// kept when it has no issues (`groomed_first_issue` says why it ran):
/// measured at s12 = 0, theta0 5, P = -6, level 1, where grooming first left
/// a vertex 1.82e-4 inside a bead at the touching contact and Newton first
/// ended clean (clearance 1.2e-4, V 0.195530 against 0.195384).
pub(crate) fn continue_level(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, run: &mut ThreeRun, runner: &dyn EvolverRunner) -> Result<()> {
    let t0 = Instant::now();
    let pressure = matches!(scene.control, Control::Pressure(_));
    let first = match continue_job(scene, opts, set, run, runner, pressure) {
        Ok((out, level)) if pressure && level.issues.iter().any(|i| matches!(i, LevelIssue::InsideBead { .. })) => match continue_job(scene, opts, set, run, runner, false) {
            Ok((o2, l2)) if l2.issues.is_empty() => {
                let why = level.issues.iter().map(ToString::to_string).collect::<Vec<_>>().join("; ");
                Ok((o2, Level { groomed_first_issue: Some(format!("grooming first left: {why}; redone Newton first")), ..l2 }))
            }
            // the redo is no better: the groomed level stands with its issue
            _ => Ok((out, level)),
        },
        other => other,
    };
    let (out, level) = match first {
        Ok(x) => x,
        Err(e @ (TrimerError::EvolverFailed { .. } | TrimerError::NotConverged { .. } | TrimerError::BlowUp { .. })) if !pressure => {
            let (out, mut level) = match continue_job(scene, opts, set, run, runner, true) {
                Ok(x) => x,
                Err(e2) => return Err(TrimerError::AttemptsFailed { reason: format!("refined level failed with Newton first ({e}) and with grooming first ({e2})"), attempts: vec![e, e2] }),
            };
            level.newton_first_error = Some(e.to_string());
            (out, level)
        }
        Err(e) => return Err(e),
    };
    run.levels.push(level);
    run.log.push_str(&out.log);
    if set.eigen {
        read_stability(scene, run, &out.log);
    } else {
        run.stability = Vec::new();
        run.stability_error = None;
    }
    run.wall += t0.elapsed();
    if set.eigen {
        regroom_unstable(scene, opts, set, run, runner)?;
    }
    Ok(())
}

/// When the probe finds the last level unstable and that level was
/// converged Newton-first (volume control, a refined level), redoes it from
/// the previous level's dump grooming first with the probe (job
/// `three_L{k}_groomed`) and replaces it and the probe's verdict; the new
/// level records the Newton-first state's lowest eigenvalue
/// (`newton_first_unstable`) and why it was redone (`newton_first_error`).
/// Newton converges to any stationary point: at s12 = 0.1, V = 0.12 level 1
/// converged Newton-first to a saddle (Hessian index 1, lowest eigenvalue
/// -34.66, E = -1.4608594) while grooming first reached E = -1.4608725
/// with index 0 (lowest 25.57; the neighbours at V = 0.1225, 0.125 had
/// 25.65, 25.84). When the groomed job fails, the Newton-first level and
/// its verdict stay and the level records the failure in `regroom_error`.
/// Returns the Newton-first lowest eigenvalue when the level was redone.
/// [`continue_level`] calls it after a level with the probe.
pub(crate) fn regroom_unstable(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, run: &mut ThreeRun, runner: &dyn EvolverRunner) -> Result<Option<f64>> {
    let (Some(st), Some(last)) = (run.stability.first(), run.levels.last()) else { return Ok(None) };
    if st.stable || last.groomed_first || last.level == 0 || run.levels.len() < 2 || matches!(scene.control, Control::Pressure(_)) {
        return Ok(None);
    }
    let (low, index, energy, k) = (st.lowest_eigenvalue, st.index, last.energy, last.level);
    let t0 = Instant::now();
    let eset = ThreeSettings { eigen: true, ..set.clone() };
    // the redo continues from the previous level, as the Newton-first job did
    let newton_first = run.levels.pop().expect("checked above");
    let redo = continue_job(scene, opts, &eset, run, runner, true);
    run.wall += t0.elapsed();
    match redo {
        Ok((out, mut level)) => {
            level.newton_first_error = Some(format!("Newton-first level {k} converged to an unstable state (Hessian index {index}, lowest eigenvalue {low:.4e}, E {energy}): redone grooming first"));
            level.newton_first_unstable = Some(low);
            run.levels.push(level);
            run.log.push_str(&out.log);
            read_stability(scene, run, &out.log);
            Ok(Some(low))
        }
        Err(e @ (TrimerError::EvolverTimeout { .. } | TrimerError::EvolverNotFound { .. } | TrimerError::Io { .. })) => {
            run.levels.push(newton_first);
            Err(e)
        }
        Err(e) => {
            run.levels.push(Level { regroom_error: Some(e.to_string()), ..newton_first });
            Ok(None)
        }
    }
}

fn continue_job(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, run: &ThreeRun, runner: &dyn EvolverRunner, groom_first: bool) -> Result<(crate::evolver::runner::EvolverRun, Level)> {
    let prev = run.levels.last().ok_or_else(|| TrimerError::NoSolution("continue_level: the run has no level".into()))?;
    let level = prev.level + 1;
    let copies = run.model.kind.copies();
    let spec = script_spec(&run.model, set, Vec::new(), None, scene);
    let cmd = continue_script(&run.model, &spec, level, prev.evolver_energy / copies, groom_first)?;
    let outputs = vec![ScriptSpec::dump_name(level)];
    let name = match (groom_first, matches!(scene.control, Control::Pressure(_))) {
        (true, false) => format!("three_L{level}_groomed"),
        (false, true) => format!("three_L{level}_newton"),
        _ => format!("three_L{level}"),
    };
    let job = EvolverJob { name, datafile: prev.dump.clone(), script: cmd, outputs: outputs.clone(), timeout: job_timeout(opts) };
    let out = runner.run(&job)?;
    let res = parse_results(&out.log)?;
    let mut new = parse_levels(scene, &run.model, &res, &out, &outputs, prev.clock)?;
    if new.len() != 1 || new[0].level != level {
        return Err(TrimerError::Parse { what: format!("continuing to level {level}: {} `TRIMER level` lines", new.len()), log_tail: crate::error::log_tail(&out.log, 30) });
    }
    let mut l = new.remove(0);
    l.groomed_first = groom_first;
    Ok((out, l))
}

/// The `TRIMER level` lines of a job, each with its dump analysed.
fn parse_levels(scene: &Scene, model: &ThreeModel, res: &Results, run: &crate::evolver::runner::EvolverRun, outputs: &[String], clock_offset: f64) -> Result<Vec<Level>> {
    let theta = scene.theta0();
    let mut levels = Vec::new();
    for (k, v) in res.records::<LevelLine>()?.into_iter().enumerate() {
        if !v.all_finite() {
            return Err(TrimerError::BlowUp { level: v.level, energy: v.evolver_energy, volume: v.volume });
        }
        // Finite but absurd: a diverged Newton leaves E and V orders of
        // magnitude off (measured at s12 = 0.15, V = 0.2 by the direct
        // continuation: level 0 printed E = 6e12, V = 6e9); such a level
        // must not feed the next one.
        let volume_off = match scene.control {
            Control::Volume(vt) => (v.volume - vt).abs() > 1e-3 * vt,
            Control::Pressure(_) => false,
        };
        if volume_off || v.evolver_energy.abs() > 1e3 {
            return Err(TrimerError::BlowUp { level: v.level, energy: v.evolver_energy, volume: v.volume });
        }
        let dump = run.file(&outputs[k])?.to_string();
        let analysis = analyse_level(model, theta, v.pressure, &dump)?;
        let mut issues = Vec::new();
        if v.min_clearance < -1e-4 {
            issues.push(LevelIssue::InsideBead { depth: -v.min_clearance });
        }
        if v.min_pole < 0.05 {
            issues.push(LevelIssue::NearAntipode { min_pole: v.min_pole });
        }
        if v.guard_hits > 0 {
            issues.push(LevelIssue::GuardHits { vertices: v.guard_hits });
        }
        if !v.converged {
            issues.push(LevelIssue::NotConverged { cycles: v.cycles, g_after: v.g_after });
        }
        if let Control::Volume(vt) = scene.control
            && (v.volume - vt).abs() > 1e-8 * vt.max(1.0)
        {
            issues.push(LevelIssue::VolumeOff { volume: v.volume, target: vt });
        }
        // In pressure control evolver's total energy includes -P V (the grand
        // potential); the reported energy is always E = A - cos(theta0) A_wet.
        let energy = if matches!(scene.control, Control::Pressure(_)) { v.evolver_energy + v.pressure * v.volume } else { v.evolver_energy };
        levels.push(Level {
            level: v.level,
            analysis,
            energy,
            evolver_energy: v.evolver_energy,
            volume: v.volume,
            pressure: v.pressure,
            hessian_de: v.hessian_de,
            g_after: v.g_after,
            clock: clock_offset + v.clock_s,
            issues,
            groomed_first: false,
            newton_first_error: None,
            newton_first_unstable: None,
            regroom_error: None,
            groomed_first_issue: None,
            dump,
        });
    }
    Ok(levels)
}

/// y of bead 3 when it touches beads 1 and 2 at gap s12.
fn y3_touching(s12: f64) -> f64 {
    let h = 1.0 + s12 / 2.0;
    (4.0 - h * h).sqrt()
}

/// The energy route at one level: F12 = dE/ds12 (central difference, bead 3
/// kept touching beads 1 and 2), and dE/dy3 (bead 3 moved along y; one-sided
/// second order). Needs s13 = s23 = 0 for the F12 move to keep contacts.
pub fn energy_route(scene: &Scene, run: &ThreeRun, level: &Level, ds: f64, set: &ThreeSettings, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<EnergyRoute> {
    energy_route_dump(scene, &run.model, level.level, &level.dump, ds, set, opts, runner)
}

/// [`energy_route`] from a level dump (`level` names the job `three_energy_L{level}`).
/// The guards are removed first (continuation aids; on the converged surface
/// at level 2 a Newton step after a move drove vertices onto two guards and
/// evolver stopped with "hits more constraints than dimension of space"); each
/// moved state's smallest free-vertex clearance is checked instead.
#[allow(clippy::too_many_arguments)]
pub fn energy_route_dump(scene: &Scene, model: &ThreeModel, level: u32, dump: &str, ds: f64, set: &ThreeSettings, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<EnergyRoute> {
    let g = scene.gaps3().ok_or_else(|| TrimerError::invalid("beads", scene.beads.len(), "three beads"))?;
    if g.s13.abs() > 1e-12 || g.s23.abs() > 1e-12 {
        return Err(TrimerError::invalid("gaps", format!("{:?}", g.as_array()), "the energy route moves bead 3 touching beads 1 and 2: s13 = s23 = 0"));
    }
    let s = g.s12;
    if s < ds {
        return Err(TrimerError::invalid("s12", s, format!("at least the energy-route step {ds} (central difference)")));
    }
    let dy_p = y3_touching(s + ds) - y3_touching(s);
    let dy_m = y3_touching(s - ds) - y3_touching(s + ds);
    let back = y3_touching(s) - y3_touching(s - ds);
    let moves = [
        BeadMove { m1x: -ds / 2.0, m2x: ds / 2.0, m3x: 0.0, m3y: dy_p },
        BeadMove { m1x: ds, m2x: -ds, m3x: 0.0, m3y: dy_m },
        BeadMove { m1x: -ds / 2.0, m2x: ds / 2.0, m3x: 0.0, m3y: back },
        BeadMove { m1x: 0.0, m2x: 0.0, m3x: 0.0, m3y: ds },
        BeadMove { m1x: 0.0, m2x: 0.0, m3x: 0.0, m3y: ds },
    ];
    let cmd = energy_script(model, &moves, set.h_tol, set.max_hessian)?;
    let job = EvolverJob { name: format!("three_energy_L{level}"), datafile: dump.to_string(), script: cmd, outputs: vec![], timeout: job_timeout(opts) };
    let out = runner.run(&job)?;
    let res = parse_results(&out.log)?;
    let mut e = [res.require_last::<EnergyStartLine>()?.energy; 6];
    for (k, ek) in e.iter_mut().enumerate().skip(1) {
        let mv = res.require_last_keyed::<EnergyMoveLine>(&format!("{}{k}", EnergyMoveLine::KEY))?;
        *ek = mv.energy;
        if mv.min_clearance < -1e-4 {
            return Err(TrimerError::NotConverged { reason: format!("energy route level {level}, move {k}: a free vertex is {:.2e} inside a bead", -mv.min_clearance) });
        }
    }
    let [e0, ep, em, eb, ey1, ey2] = e;
    Ok(EnergyRoute {
        f12: (ep - em) / (2.0 * ds),
        de_dy3: (-3.0 * eb + 4.0 * ey1 - ey2) / (2.0 * ds),
        back_error: (eb - e0).abs(),
        ds,
    })
}

/// Measured convergence ratio per refinement level of the virtual-work
/// forces on the reference trimer (4.4 and 3.7 for F12, 4.0 for F13 over
/// levels 0-2): second order, the nominal ratio of [`VIRTUAL_WORK`].
pub(crate) const VIRTUAL_WORK_RATIO: f64 = 4.0;

/// The slowest measured ratio of the contact-line forces (2.2-2.6 per level
/// over levels 0-3): the nominal ratio of [`CONTACT_LINE`].
pub(crate) const CONTACT_LINE_RATIO: f64 = 2.2;

/// Bounds of the per-level convergence ratio d_k / d_{k+1} of the
/// virtual-work F12 and F13 on the driver's path (continuation, level 0 with
/// one cycle at 1536 facets, refined levels to the bar; theta0 = 5 deg,
/// quarter model), measured 13 Dec 2026 over levels 0-2 (F12 / F13):
/// reference V = 0.2, s12 = 0.1: 3.70 / 3.97 (levels 1-3: 4.01 / 3.95);
/// V = 0.25, s12 = 0.15: 3.86 / 3.93; V = 0.25, s12 = 0.1: 3.71 / 3.85;
/// V = 0.2, s12 = 0.05: 3.68 / 3.87. All lie in [3.68, 4.01]; the bounds
/// leave about 20 % below and 50 % above. They are the bracket the
/// two-level estimate assumes ([`VIRTUAL_WORK`], the rule of
/// [`crate::refine`]; a third level measures the ratio on the scene itself:
/// `convergence_ratio_in_bounds`). Changing the path (level-0 cycles,
/// continuation, the start mesh) invalidates them until re-measured.
pub const VIRTUAL_WORK_RATIO_BOUNDS: RatioBracket = RatioBracket { lo: 3.0, hi: 6.0 };

/// How the virtual-work forces converge: second order, the measured bracket
/// [`VIRTUAL_WORK_RATIO_BOUNDS`] while the ratio is not observed.
pub const VIRTUAL_WORK: Convergence = Convergence { nominal: VIRTUAL_WORK_RATIO, assumed: Some(VIRTUAL_WORK_RATIO_BOUNDS), spread: RatioSpread::EVOLVER_BRIDGE };

/// How the contact-line forces converge: at least [`CONTACT_LINE_RATIO`]
/// per level (measured 2.2-3.1: no upper bound assumed).
pub const CONTACT_LINE: Convergence = Convergence { nominal: CONTACT_LINE_RATIO, assumed: Some(RatioBracket { lo: CONTACT_LINE_RATIO, hi: f64::INFINITY }), spread: RatioSpread::EVOLVER_BRIDGE };

/// The reported estimates of a run: virtual-work F12, F13, F23 (the best
/// estimator: exact derivative of the discrete energy, second order) and the
/// contact-line ones (the independent route), each over all levels (see
/// [`force_estimates`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ForceEstimates {
    pub f12: Estimate,
    pub f13: Estimate,
    pub(crate) f23: Estimate,
    pub(crate) f12_contact: Estimate,
    pub(crate) f13_contact: Estimate,
    pub(crate) f23_contact: Estimate,
    /// Largest claimed relative error of the virtual-work F12, F13, F23,
    /// each over its own force floored at 1% of the largest (what
    /// `error_estimate` reports; [`crate::refine::ForceScale::EachPair`]).
    pub rel_error: f64,
    /// The same for the contact-line estimates.
    pub(crate) rel_error_contact: f64,
}

/// Estimates of both routes over `levels` by the rule of [`crate::refine`]:
/// the virtual work with [`VIRTUAL_WORK`], the contact line with
/// [`CONTACT_LINE`]. Every level is a sample: level 0 runs one cycle by
/// design (it says `not converged after 1 cycles`) and its creep is inside
/// the bracket measured on that path, the levels after it are converged
/// (refinement stops at the first that is not), and a finest level that is
/// not makes the solve `not_converged`.
pub fn force_estimates(levels: &[Level]) -> ForceEstimates {
    let est = |f: &dyn Fn(&Level) -> f64, c: Convergence| crate::refine::estimate(&levels.iter().map(f).collect::<Vec<_>>(), c);
    let f12 = est(&|l| l.analysis.vw_pairs.f12, VIRTUAL_WORK);
    let f13 = est(&|l| l.analysis.vw_pairs.f13.unwrap_or(f64::NAN), VIRTUAL_WORK);
    let f23 = est(&|l| l.analysis.vw_pairs.f23.unwrap_or(f64::NAN), VIRTUAL_WORK);
    let f12_contact = est(&|l| l.analysis.pairs.f12, CONTACT_LINE);
    let f13_contact = est(&|l| l.analysis.pairs.f13.unwrap_or(f64::NAN), CONTACT_LINE);
    let f23_contact = est(&|l| l.analysis.pairs.f23.unwrap_or(f64::NAN), CONTACT_LINE);
    // every pair on its own, floored at 1% of the largest (crate::refine::ForceScale::EachPair)
    let rel = |a: &Estimate, b: &Estimate, c: &Estimate| crate::refine::error_bars(&[*a, *b, *c], ForceScale::EachPair, None).pair_max();
    ForceEstimates { rel_error: rel(&f12, &f13, &f23), rel_error_contact: rel(&f12_contact, &f13_contact, &f23_contact), f12, f13, f23, f12_contact, f13_contact, f23_contact }
}

/// Why a finished trimer run stopped, for runs whose levels were not chosen
/// by the executor (sweeps, a level redone after the probe): the finest
/// level's issues, else whether `est` met `tol`.
pub(crate) fn termination(run: &ThreeRun, est: &ForceEstimates, tol: f64) -> Termination {
    match run.levels.last() {
        Some(l) if !l.issues.is_empty() => Termination::NotConverged { level: l.level, issues: l.issues.iter().map(ToString::to_string).collect() },
        _ if est.rel_error <= tol => Termination::ToleranceReached,
        _ => Termination::MaxRefinements,
    }
}

/// The trimer as a [`LevelSolver`]: the first job runs the continuation and
/// levels 0..=min(1, max), each further job one level from the last dump;
/// the stability probe runs in the job of the last allowed level.
struct TrimerSteps<'a> {
    scene: &'a Scene,
    opts: &'a EvolverOptions,
    runner: &'a dyn EvolverRunner,
    base: ThreeSettings,
    run: Option<ThreeRun>,
    /// Whether the finest level's job ran the stability probe.
    probed: bool,
}

impl LevelSolver for TrimerSteps<'_> {
    type Level = Level;

    fn start(&mut self, max_level: u32) -> Result<()> {
        let first = max_level.min(1);
        let set = ThreeSettings { levels: first, eigen: first == max_level, ..self.base.clone() };
        self.run = Some(run_levels(self.scene, self.opts, &set, self.runner)?);
        self.probed = set.eigen;
        Ok(())
    }

    fn refine(&mut self, last: bool) -> Result<bool> {
        let run = self.run.as_mut().expect("started");
        let cset = ThreeSettings { eigen: last, ..self.base.clone() };
        continue_level(self.scene, self.opts, &cset, run, self.runner)?;
        self.probed = last;
        Ok(true)
    }

    fn levels(&self) -> &[Level] {
        self.run.as_ref().map_or(&[], |r| &r.levels)
    }

    fn level(&self, l: &Level) -> u32 {
        l.level
    }

    fn facets(&self, l: &Level) -> Option<usize> {
        Some(l.analysis.facets)
    }

    fn samples(&self, l: &Level) -> Samples {
        let p = &l.analysis.vw_pairs;
        Samples { f12: p.f12, f13: Some(p.f13.unwrap_or(f64::NAN)), f23: Some(p.f23.unwrap_or(f64::NAN)), ..Samples::default() }
    }

    fn issues(&self, l: &Level) -> Vec<String> {
        l.issues.iter().map(ToString::to_string).collect()
    }

    /// Every level (see [`force_estimates`]).
    fn sample(&self, _l: &Level) -> bool {
        true
    }

    fn priors(&self) -> Priors {
        Priors { forces: VIRTUAL_WORK, ..Priors::SECOND_ORDER }
    }

    /// A level with issues ends the refinement (the next would start from it).
    fn stop(&self) -> bool {
        self.levels().last().is_some_and(|l| !l.issues.is_empty())
    }
}

/// The pressure's claim for the finest level's value reported (the same
/// second-order series estimate the cross-check uses, see [`crate::check`]):
/// `(estimate, reported)` for [`crate::refine::error_bars`]; none under
/// pressure control (P is the imposed value). It is the rule's bracket, not
/// calibrated against an exact answer (none exists for three beads).
pub(crate) fn pressure_bar(scene: &Scene, levels: impl Iterator<Item = f64>) -> Option<(Estimate, f64)> {
    matches!(scene.control, crate::scene::Control::Volume(_)).then(|| series_claim(levels)).flatten()
}

/// The volume's relative claim for the finest level's value under pressure
/// control (V is then the output), by [`pressure_bar`]'s rule; none under
/// volume control.
pub(crate) fn volume_bar(scene: &Scene, levels: impl Iterator<Item = f64>) -> Option<f64> {
    matches!(scene.control, crate::scene::Control::Pressure(_)).then(|| series_claim(levels).map(crate::refine::relative_claim)).flatten()
}

/// The second-order series estimate over the levels' values and the finest
/// level's value (None with fewer than two levels or no finite error).
fn series_claim(levels: impl Iterator<Item = f64>) -> Option<(Estimate, f64)> {
    let x: Vec<f64> = levels.collect();
    let reported = *x.last()?;
    let e = crate::refine::estimate(&x, crate::refine::Convergence::SECOND_ORDER);
    (x.len() >= 2 && e.error.is_finite()).then_some((e, reported))
}

/// The result record of a finished trimer run: the finest level's state,
/// the extrapolated virtual-work forces of `est`, and the details (model,
/// force route, descriptors, both force routes with their errors and
/// convergence ratios, the per-level table, the continuation, the stability
/// verdict). `solve` and the trimer sweep both report this.
pub(crate) fn run_result(scene: &Scene, run: &ThreeRun, est: &ForceEstimates, converged: bool, termination: Termination, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Solution {
    let last = run.levels.last().expect("a run has at least one level");
    let levels = run
        .levels
        .iter()
        .map(|l| {
            let (a, c) = (&l.analysis.vw_pairs, &l.analysis.pairs);
            TrimerLevel {
                level: l.level,
                facets: l.analysis.facets,
                energy: l.energy,
                pressure: l.pressure,
                volume: Some(l.volume),
                f12: a.f12,
                f13: a.f13,
                f23: a.f23,
                f12_contact: c.f12,
                f13_contact: c.f13,
                f23_contact: c.f23,
                decomposition_residual: a.residual,
                decomposition_residual_contact: c.residual,
                out_of_plane: a.out_of_plane,
                out_of_plane_contact: c.out_of_plane,
                f3y_virtual_work: l.analysis.vw_forces[2].y,
                f3y_contact: l.analysis.forces[2].y,
                d: l.analysis.d,
                h: l.analysis.h,
                cpu_s: l.clock,
                issues: l.issues.iter().map(ToString::to_string).collect(),
                groomed_first: l.groomed_first,
                newton_first_error: l.newton_first_error.clone(),
                newton_first_unstable_lowest_eigenvalue: l.newton_first_unstable,
                regroom_error: l.regroom_error.clone(),
                groomed_first_issue: l.groomed_first_issue.clone(),
            }
        })
        .collect();
    let net = |f: &[Vector3<f64>]| f.iter().sum::<Vector3<f64>>().norm();
    let details = TrimerDetails {
        model: mesh_model(run.model.kind),
        force_route: ForceRoute::VirtualWork,
        decomposition_residual: last.analysis.vw_pairs.residual,
        out_of_plane: last.analysis.vw_pairs.out_of_plane,
        net_force: net(&last.analysis.vw_forces),
        net_force_contact: net(&last.analysis.forces),
        d: last.analysis.d,
        h: last.analysis.h,
        f12_error: est.f12.error,
        f13_error: est.f13.error,
        f23_error: est.f23.error,
        ratio: RatioCheck {
            f12: est.f12.ratio,
            f13: est.f13.ratio,
            measured: est.f12.ratio_measured,
            bounds: [VIRTUAL_WORK_RATIO_BOUNDS.lo, VIRTUAL_WORK_RATIO_BOUNDS.hi],
            in_bounds: est.f12.ratio_measured.then(|| VIRTUAL_WORK_RATIO_BOUNDS.contains(est.f12.ratio) && VIRTUAL_WORK_RATIO_BOUNDS.contains(est.f13.ratio)),
        },
        f12_last_level: est.f12.last,
        f13_last_level: est.f13.last,
        f12_contact: est.f12_contact.value,
        f13_contact: est.f13_contact.value,
        f23_contact: est.f23_contact.value,
        f12_contact_error: est.f12_contact.error,
        f13_contact_error: est.f13_contact.error,
        f23_contact_error: est.f23_contact.error,
        f12_contact_last_level: est.f12_contact.last,
        f13_contact_last_level: est.f13_contact.last,
        error_estimate_contact: est.rel_error_contact,
        force_vectors_contact: last.analysis.forces.iter().map(|f| [f.x, f.y, f.z]).collect(),
        cpu_s: last.clock,
        levels,
        continuation: run.stages.clone(),
        stability: StabilityDetails { stability_error: run.stability_error.clone(), ..StabilityDetails::from_blocks(&run.stability) },
        energy_route: None,
        sweep: Default::default(),
    };
    Solution {
        engine: EngineKind::Evolver,
        morphology: last.analysis.morphology,
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: scene.gaps3().map(|g| g.as_array().to_vec()).unwrap_or_default(),
        volume: last.volume,
        pressure: last.pressure,
        energy: last.energy,
        f12: est.f12.value,
        f13: Some(est.f13.value),
        f23: Some(est.f23.value),
        force_vectors: last.analysis.vw_forces.iter().map(|f| [f.x, f.y, f.z]).collect(),
        error_estimate: est.rel_error,
        errors: crate::solution::ErrorBars {
            volume: volume_bar(scene, run.levels.iter().map(|l| l.volume)),
            ..crate::refine::error_bars(&[est.f12, est.f13, est.f23], ForceScale::EachPair, pressure_bar(scene, run.levels.iter().map(|l| l.pressure)))
        },
        converged,
        termination,
        refinements: Some(last.level),
        facets: Some(last.analysis.facets),
        wall_s: 0.0,
        evolver_version: runner.version(),
        provenance: crate::evolver::provenance(runner, opts),
        details: Details::EvolverTrimer(Box::new(details)),
        output: crate::solution::Output::with_surface(opts.surface.then(|| last.analysis.surface())),
    }
}

/// The JSON name of a three-bead model.
pub(crate) fn mesh_model(kind: ModelKind) -> MeshModel {
    match kind {
        ModelKind::Quarter => MeshModel::Quarter,
        ModelKind::Half => MeshModel::Half,
        ModelKind::Full => MeshModel::Full,
    }
}

/// Solves a three-bead scene with evolver (trimer morphology).
///
/// Levels: the first job runs the continuation and levels 0 and 1 (the
/// fewest an estimate needs); while the virtual-work estimate's relative
/// error is above `opts.tol` and the level is below min(max_refinements, 3),
/// one more level runs as its own job from the last dump. The stability
/// probe ([`stability_probe`]) runs after the last level (in the same job
/// when the first job is known to be the last). Reported `F12`, `F13`, `F23`
/// and `error_estimate` are the virtual-work estimates ([`force_estimates`]);
/// the contact-line ones are in the details (`F12_contact`, ...).
pub fn solve(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<Solution> {
    let t0 = Instant::now();
    if scene.morphology != Morphology::Trimer {
        return Err(TrimerError::invalid("morphology", scene.morphology, "trimer for the trimer driver (each morphology has its own driver, dispatched by evolver::solve)"));
    }
    let base = ThreeSettings::for_scene(scene);
    let mut steps = TrimerSteps { scene, opts, runner, base: base.clone(), run: None, probed: false };
    let plan = Plan { max_level: opts.max_refinements.min(3), tol: opts.tol, scale: ForceScale::EachPair, min_levels: 1 };
    let mut termination = crate::refine::run(&mut steps, &plan)?.termination;
    let (mut run, probed) = (steps.run.expect("started"), steps.probed);
    let mut est = force_estimates(&run.levels);
    if !probed {
        // Stopped early (tolerance met or a level failed): probe the last dump.
        let last = run.levels.last().expect("at least one level");
        let probe = stability_probe(scene, &run.model);
        match crate::evolver::stability::probe_dump(runner, &format!("three_probe_L{}", last.level), &last.dump, &probe, job_timeout(opts)) {
            Ok(st) => run.stability = st,
            Err(e) => run.stability_error = Some(e.to_string()),
        }
        if regroom_unstable(scene, opts, &base, &mut run, runner)?.is_some() {
            est = force_estimates(&run.levels);
            termination = self::termination(&run, &est, opts.tol);
        }
    }
    let last = run.levels.last().expect("at least one level");
    // As in the other evolver drivers: `converged` says the finest mesh relaxed;
    // whether the error estimate met --tol is the termination reason.
    let converged = last.issues.is_empty();
    let mut sol = run_result(scene, &run, &est, converged, termination, opts, runner);
    if opts.check_energy && run.model.kind != ModelKind::Full {
        let er = energy_route(scene, &run, last, base.energy_step(last.level), &base, opts, runner)?;
        if let Details::EvolverTrimer(d) = &mut sol.details {
            d.energy_route = Some(TrimerEnergyRoute {
                f12: er.f12,
                de_dy3: er.de_dy3,
                f3y_contact: last.analysis.forces[2].y,
                f3y_virtual_work: last.analysis.vw_forces[2].y,
                back_error: er.back_error,
            });
        }
    }
    sol.wall_s = t0.elapsed().as_secs_f64();
    Ok(sol)
}

/// Runs a prepared first job of a trimer run (e.g. a sweep's warm restart:
/// a converged level dump loaded as the datafile, a script that moves it to
/// the new scene and converges, prints and dumps level 0) and reads it as
/// [`run_levels`] reads its first job: the `TRIMER stage` records, a
/// `TRIMER burst` line as [`TrimerError::Burst`], a `TRIMER fail` line as
/// `NotConverged`, the `TRIMER level` lines with their
/// dumps (`job.outputs`, in level order) analysed for `scene` and `model`.
/// Further levels follow with [`continue_level`]. No stability probe is read.
pub fn run_prepared_job(scene: &Scene, model: ThreeModel, job: &EvolverJob, runner: &dyn EvolverRunner) -> Result<ThreeRun> {
    let t0 = Instant::now();
    let run = runner.run(job)?;
    let res = parse_results(&run.log)?;
    let stages = stage_records(&res)?;
    if let Some(b) = res.first::<BurstLine>()? {
        let good = stages.iter().rev().nth(1);
        return Err(TrimerError::Burst {
            job: job.name.clone(),
            stage: b.stage,
            plane: if b.mirror_constraint == crate::evolver::trimer::datafile::CON_PLANE_X { MirrorPlane::X } else { MirrorPlane::Throat },
            volume_burst: b.volume,
            depth: b.min_mirror,
            held: good.map(|st| HeldStep { volume: st.volume, energy: st.energy, pressure: st.pressure }),
            records: stages.len(),
        });
    }
    if let Some(f) = res.first::<FailLine>()? {
        return Err(TrimerError::NotConverged {
            reason: format!(
                "job {} stage {} failed its geometry checks (min clearance {:.3e}, min 1+p.u {:.3e}, volume {:.6}); stages: {:?}",
                job.name,
                f.stage,
                f.min_clearance,
                f.min_pole,
                f.volume,
                stages
            ),
        });
    }
    let levels = parse_levels(scene, &model, &res, &run, &job.outputs, 0.0)?;
    if levels.is_empty() {
        return Err(TrimerError::Parse { what: format!("job {}: no `TRIMER level` lines", job.name), log_tail: crate::error::log_tail(&run.log, 30) });
    }
    Ok(ThreeRun { model, stages, levels, stability: Vec::new(), stability_error: None, wall: t0.elapsed(), log: run.log })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Gaps3;

    #[test]
    fn two_level_claims_follow_the_measured_brackets() {
        // virtual work: the bracket [3, 6] around the nominal 4; its claim
        // covers every ratio inside it, half the whole correction x1 - x0 over 3
        let (x0, x1) = (4.0, 3.97);
        let d = x1 - x0;
        let e = crate::refine::estimate(&[x0, x1], VIRTUAL_WORK);
        assert!((e.value - (x1 + 0.35 * d)).abs() < 1e-15 && (e.error - 0.15 * d.abs()).abs() < 1e-15, "{e:?}");
        for r in [3.0, 4.0, 6.0] {
            assert!((x1 + d / (r - 1.0) - e.value).abs() <= e.error * (1.0 + 1e-12), "ratio {r}: {e:?}");
        }
        // contact line: anything from the nominal 2.2 to already converged
        let c = crate::refine::estimate(&[x0, x1], CONTACT_LINE);
        assert!((c.value - (x1 + d / 2.4)).abs() < 1e-15 && (c.error - d.abs() / 2.4).abs() < 1e-15, "{c:?}");
        assert!(VIRTUAL_WORK_RATIO_BOUNDS.contains(VIRTUAL_WORK_RATIO) && !VIRTUAL_WORK_RATIO_BOUNDS.contains(2.5));
    }

    #[test]
    fn classification_uses_the_seam_crossing() {
        let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Trimer).unwrap();
        let model = ThreeModel::new(&scene, ModelKind::Quarter).unwrap();
        // Beyond the line of centres of beads 1, 2 (y < 0): the liquid spans the gap.
        assert_eq!(classify(&model, Some(Point3::new(0.0, -0.25, 0.0))), Morphology::Trimer);
        // Between that line and bead 3: the throat is open at the gap.
        assert_eq!(classify(&model, Some(Point3::new(0.0, 0.4, 0.0))), Morphology::Dimer);
        assert_eq!(classify(&model, None), Morphology::Other);
    }

    #[test]
    fn a_burst_line_is_a_burst_bracketed_by_its_step_volumes() {
        let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.094), Morphology::Trimer).unwrap();
        let run = |log: &'static str| {
            let runner = crate::evolver::runner::FnRunner::new(move |_: &EvolverJob| Ok(crate::evolver::runner::EvolverRun { log: log.into(), ..Default::default() }));
            let job = EvolverJob { name: "three_warm".into(), datafile: String::new(), script: String::new(), outputs: Vec::new(), timeout: Duration::from_secs(1) };
            run_prepared_job(&scene, ThreeModel::new(&scene, ModelKind::Quarter).unwrap(), &job, &runner).unwrap_err()
        };
        // the step at stage 302 crossed z = 0; the one at 301 held
        let e = run("TRIMER stage 301 5 -1.2 0.096 -8.3 0.01 0.5 384 1.0\nTRIMER stage 302 5 -1.1 0.094 -8.4 0.01 0.5 384 1.5\nTRIMER burst 302 0.094 -0.001 1\n");
        match &e {
            TrimerError::Burst { job, plane: MirrorPlane::Throat, volume_burst, held: Some(h), records: 2, .. } => {
                assert!(job == "three_warm" && *volume_burst == 0.094 && h.volume == 0.096 && h.energy == -1.2, "{e}");
            }
            e => panic!("not a throat burst: {e}"),
        }
        assert!(e.to_string().contains("its throat lamella closed") && e.to_string().contains("the last step that held: V = 0.09600"), "{e}");
        // the job's first step crossed x = 0: no step held
        let first = run("TRIMER stage 301 5 -1.1 0.094 -8.4 0.01 0.5 384 1.0\nTRIMER burst 301 0.094 -0.001 2\n");
        assert!(matches!(first, TrimerError::Burst { plane: MirrorPlane::X, held: None, .. }), "{first}");
    }

    #[test]
    fn touching_bead_three_height() {
        // s12 = 0: equilateral triangle of side 2.
        assert!((y3_touching(0.0) - 3f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn dimer_continuation_starts_at_its_own_angle() {
        use crate::scene::Gaps3;
        let scene = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.13), Morphology::Dimer).unwrap();
        let set = ThreeSettings::for_scene(&scene);
        assert_eq!(set.theta_start_deg, DIMER_THETA_START_DEG);
        let job = build_job(&scene, &EvolverOptions::default(), &set).unwrap();
        // The datafile's contact angle and the first stage are at 20 deg, the last at theta0.
        let c20 = format!("{:.17e}", DIMER_THETA_START_DEG.to_radians().cos());
        assert!(job.datafile.contains(&format!("PARAMETER ctheta = {c20}")), "datafile ctheta");
        let first = job.script.lines().find(|l| l.starts_with("stage := 1;")).unwrap();
        let ct: f64 = first.split("ctheta := ").nth(1).unwrap().split(';').next().unwrap().parse().unwrap();
        assert!((ct - DIMER_THETA_START_DEG.to_radians().cos()).abs() < 1e-15, "{first}");
        assert!(first.contains("relax(8)"), "{first}");
        // The trimer keeps the 50 deg start.
        assert_eq!(ThreeSettings::default().theta_start_deg, THETA_START_DEG);
    }
}
