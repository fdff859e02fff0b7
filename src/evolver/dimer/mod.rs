//! Evolver engine for the dimer (two bridges at the contacts 13 and 23,
//! coalesced next to bead 3, throat empty): the continuation from 20 deg of
//! [`crate::evolver::trimer`], then a gradient flow with the seam crossing tracked,
//! classified as stationary, pop-out or snap-in, and probed with
//! `crate::evolver::stability`. `solve` then converges the flow state by Newton at
//! levels 0, 1, 2 (refined once per level), merging the free vertices the
//! neck's receding contact line on bead 3 squeezes onto the sphere
//! (`datafile::three::mirror_squeeze_procedures`: the neck is in the mirror
//! x = 0, so mirror vertices are merged too, along their mirror), probes
//! every level and extrapolates the forces over the levels. Also owns the
//! dimer's `fe/` job ([`reference_scene`], [`solve_job`]).

use std::time::Instant;

use nalgebra::Vector3;
use serde::Serialize;

use crate::evolver::EvolverOptions;
use crate::evolver::trimer::{CONTACT_LINE, LevelAnalysis, ThreeSettings, VIRTUAL_WORK, VIRTUAL_WORK_RATIO, VIRTUAL_WORK_RATIO_BOUNDS, analyse_level, build_job, job_timeout, stage_records};
use crate::refine::{Convergence, Estimate, ForceScale, LevelSolver, Plan, Priors, RatioBracket, RatioSpread, Samples};
use crate::evolver::trimer::datafile::ThreeModel;
use crate::evolver::trimer::mesh_model;
use crate::evolver::dump::parse_results;
use crate::evolver::protocol::{DimerFlowLine, DimerLevelLine, DimerSeamLine, FailLine, NewtonFailLine, Record};
use crate::evolver::template::{Values, fill};

/// The dimer's Newton level procedure `dimer_level(ncyc)` (`{{neck}}`: the
/// condition selecting the neck vertex; `{{print_dlevel}}`: its record).
const LEVEL_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/dimer/dimer_level.cmd"));
use crate::error::{Result, TrimerError};
use crate::evolver::runner::{EvolverJob, EvolverRunner};
use crate::scene::{Control, Morphology, Scene};
use crate::solution::details::{Details, DimerDetails, DimerFlowDetails, DimerLevelRow, ForceRoute, HessianVerdict, LevelProbe, RatioCheck, StabilityDetails};
use crate::solution::{EngineKind, Solution, Termination};

/// How a dimer evolved under gradient descent after its continuation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
pub enum DimerOutcome {
    /// The seam crossing stayed put (moved less than [`DIMER_STATIONARY_TOL`]
    /// over the second half of the flow) with an open neck.
    Stationary,
    /// The coalescence neck closed onto bead 3 (seam crossing within
    /// [`DIMER_NECK_CLOSED`] of its surface): the dimer de-coalesces.
    PopOut,
    /// The throat meniscus ran past the line of centres of beads 1, 2: the
    /// liquid fills the throat (snap-in towards a trimer).
    SnapIn,
    /// Still moving at the end of the flow (neither of the above yet).
    Moving,
}

/// What a dimer solve found, from the flow's decay and the finest Newton
/// level: the state the sweep classifies ([`crate::sweep::dimer::classify`]).
/// A flow still [`DimerOutcome::Moving`] after its blocks is no verdict by
/// itself: the flow only prepares Newton's start, and Newton plus the probe
/// decide (measured at s12 = 0, V = 0.1325-0.14: the seam still crept by
/// 2.4e-3 over the second half of the 50 blocks, Newton met `h_tol` in 4-5
/// steps at levels 0 and 1 from that state and the probe was stable).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DimerState {
    /// The flow did not decay and every Newton level is a converged dimer
    /// with an open neck ([`NewtonLevel::converged`]); the probe decides
    /// whether it is stable.
    Dimer,
    /// The coalescence neck closed onto bead 3: in the flow
    /// ([`DimerOutcome::PopOut`]), or Newton converged with d below
    /// [`DIMER_NECK_CLOSED`] (the dimer de-coalesces).
    NeckClosed,
    /// The liquid fills the throat: the flow's meniscus ran past the line of
    /// centres 12 ([`DimerOutcome::SnapIn`]), or Newton converged to a trimer
    /// (the dimer pops out into a trimer).
    ThroatFilled,
    /// No verdict: Newton missed `h_tol` or its confirming bar, a vertex
    /// ended inside a bead, fewer levels than asked completed, or the
    /// converged state is neither a dimer nor a trimer.
    NotConverged,
}

impl DimerState {
    /// The state of a flow's outcome and its Newton levels (`max_level`: the finest asked for).
    pub(crate) fn of(outcome: DimerOutcome, newton: &[NewtonLevel], newton_failed_at: Option<u32>, max_level: u32) -> DimerState {
        match outcome {
            DimerOutcome::PopOut => return DimerState::NeckClosed,
            DimerOutcome::SnapIn => return DimerState::ThroatFilled,
            DimerOutcome::Stationary | DimerOutcome::Moving => {}
        }
        let Some(finest) = newton.last() else { return DimerState::NotConverged };
        if newton_failed_at.is_some() || finest.level < max_level || !equilibrium_issues(finest).is_empty() {
            return DimerState::NotConverged;
        }
        // the finest converged level decides what the state became
        match (finest.analysis.morphology, finest.analysis.d) {
            (Morphology::Trimer, _) => DimerState::ThroatFilled,
            (Morphology::Dimer, Some(d)) if d <= DIMER_NECK_CLOSED => DimerState::NeckClosed,
            _ if newton.iter().all(NewtonLevel::is_dimer) => DimerState::Dimer,
            _ => DimerState::NotConverged,
        }
    }
}

const DIMER_DUMP: &str = "dimer_flow.dmp";
/// Relaxation blocks of the dimer flow at level 0 (measured: at V = 0.13 the
/// neck leaves the guards after about 50).
pub const DIMER_SOLVE_BLOCKS: u32 = 50;
/// Finest Newton level of `solve` (levels 0, 1, 2: 1536, 6144, 24576 facets
/// in the quarter before merging), capped by `--max-refinements`.
pub(crate) const DIMER_MAX_LEVEL: u32 = 2;
/// Grooming after each refinement before Newton: `relax(6)` (6 x (g 20, u,
/// V) + g 20). Measured at V = 0.13: straight after `r` (volume off by
/// 2.7e-4, free vertices 2.4e-4 from bead 3) the first Newton step diverges
/// (E to 1e25); after 6 blocks Newton converges in 4-5 steps.
pub(crate) const DIMER_REFINE_RELAX: u32 = 6;
/// Confirming cycles (groom, Newton, g block, Newton) per level: one at
/// level 0, which creeps tangentially (E falls by 2.5e-6 per cycle, the
/// neck's contact line by 3-7e-4 in z, and never meets the bar, like the
/// trimer's level 0), up to three at refined levels.
pub(crate) const DIMER_L0_CYCLES: u32 = 1;
pub(crate) const DIMER_MAX_CYCLES: u32 = 3;

/// Largest seam movement over the second half of a flow that counts as stationary.
pub(crate) const DIMER_STATIONARY_TOL: f64 = 2e-3;
/// Seam distance from bead 3 below which the dimer's neck counts as closed.
pub(crate) const DIMER_NECK_CLOSED: f64 = 2e-3;

/// One level of a dimer flow: blocks of (10 x (g, u, V) + g) at fixed V and
/// theta0 with the one-sided guards on, then a stability probe (surface
/// normal, L2 metric) of the state with the guards released.
#[derive(Clone, Debug)]
pub struct DimerLevel {
    /// Seam crossing (interface on x = 0, z = 0) y after every block.
    pub seam_y: Vec<f64>,
    /// Distance of the last seam crossing from bead 3's surface (the paper's d).
    pub d: f64,
    /// Whole-surface energy and pressure after every block.
    pub energy: Vec<f64>,
    pub pressure: Vec<f64>,
    /// Free vertices resting on a guard after every block.
    pub guard_hits: Vec<usize>,
    pub outcome: DimerOutcome,
    /// The probe of the level's final state (quarter-symmetric modes only), or why it failed.
    pub stability: std::result::Result<crate::evolver::stability::Stability, String>,
    /// Forces and descriptors of the final state (from its dump).
    pub(crate) analysis: LevelAnalysis,
    pub(crate) facets: usize,
}

impl DimerLevel {
    /// Stationary with an open neck and a Hessian of index 0 (for the modes the
    /// quarter model keeps). Not a converged state: guards may still be touched.
    pub(crate) fn stable(&self) -> bool {
        self.outcome == DimerOutcome::Stationary && self.stability.as_ref().is_ok_and(|s| s.stable)
    }
}

/// One Newton level of a dimer solve: the flow state (level 0) or the
/// refined previous level, groomed ([`DIMER_REFINE_RELAX`]), converged by
/// `newton_sq()` (Newton with squeezed vertices merged into the contact
/// line, mirrors included) and confirming cycles, guards released.
#[derive(Clone, Debug)]
pub(crate) struct NewtonLevel {
    pub(crate) level: u32,
    /// Whole-surface energy and volume, and the pressure.
    pub(crate) energy: f64,
    pub(crate) volume: f64,
    pub(crate) pressure: f64,
    /// Smallest clearance of a free vertex from a bead (negative: inside).
    pub(crate) min_clearance: f64,
    /// Newton steps of the level's first `newton_sq()`, and of its last.
    pub(crate) first_steps: u32,
    pub(crate) last_steps: u32,
    /// |dE| of the last Newton step (whole surface; at most `h_tol` x 4 when met).
    pub(crate) last_de: f64,
    /// |dE| over the last confirming g block and Newton (whole surface).
    pub(crate) confirm_de: f64,
    pub(crate) cycles: u32,
    /// The last Newton met `h_tol` (a discrete equilibrium of the mesh).
    pub(crate) newton_met_tol: bool,
    /// The confirming pass changed E by less than max(1e-9 |E|, 1e-2 |E -
    /// E_previous level|) (the trimer's bar; level 0 compares with the flow).
    pub(crate) confirmed: bool,
    /// Free vertices merged into the contact lines at this level.
    pub(crate) merges: u32,
    /// Height z of the neck's contact line on bead 3 in the mirror x = 0.
    pub(crate) neck_z: f64,
    /// Evolver's CPU clock at the end of the level.
    pub(crate) clock: f64,
    pub(crate) stability: std::result::Result<crate::evolver::stability::Stability, String>,
    pub(crate) analysis: LevelAnalysis,
}

impl NewtonLevel {
    /// Still a dimer: the seam crossing lies between the line of centres 12
    /// and bead 3, at least [`DIMER_NECK_CLOSED`] from bead 3 (open neck).
    pub(crate) fn is_dimer(&self) -> bool {
        self.analysis.morphology == Morphology::Dimer && self.analysis.d.is_some_and(|d| d > DIMER_NECK_CLOSED)
    }
    /// Newton met its tolerance, the confirming pass met the bar, no free
    /// vertex inside a bead, and still a dimer.
    pub(crate) fn converged(&self) -> bool {
        self.newton_met_tol && self.confirmed && self.min_clearance >= 0.0 && self.is_dimer()
    }
}

/// Gradient flow of a dimer at level 0 and, for `solve`, the Newton levels after it.
#[derive(Clone, Debug)]
pub struct DimerFlow {
    /// The flow at level 0 (the continuation mesh, 1536 facets in the quarter).
    pub levels: Vec<DimerLevel>,
    /// Newton levels 0.. that ran to completion (empty for a flow-only job).
    pub(crate) newton: Vec<NewtonLevel>,
    /// The level whose Newton did not meet its tolerance within
    /// [`crate::evolver::trimer::datafile::NEWTON_SQ_MAX_STEPS`] steps (the job stopped there).
    pub(crate) newton_failed_at: Option<u32>,
    pub(crate) model: ThreeModel,
    /// The flow state's dump (`dimer_flow.dmp`, Newton's start).
    pub(crate) flow_dump: String,
}

impl DimerFlow {
    pub fn last(&self) -> &DimerLevel {
        self.levels.last().expect("a dimer flow has at least one level")
    }
    /// The flow's outcome.
    pub fn outcome(&self) -> DimerOutcome {
        self.last().outcome
    }
    /// The flow stationary with an open neck and of index 0.
    pub fn stable(&self) -> bool {
        self.levels.iter().all(DimerLevel::stable)
    }
}

/// The paper's dimer reference scene (issue 4, fe/): V = 0.13, s12 = s13 =
/// s23 = 0, theta0 = 5 deg, volume control, as (file stem, scene).
pub fn reference_scene() -> Result<(String, Scene)> {
    use crate::scene::Gaps3;
    Ok(("dimer_V0.13_s12_0".to_string(), Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.13), Morphology::Dimer)?))
}

fn guard_commands(set: bool) -> String {
    use crate::evolver::trimer::datafile::{con_guard, con_sphere};
    let mut s = String::new();
    if set {
        // As the datafile has them: every element not on a cap constraint.
        let free = format!("not on_constraint {} and not on_constraint {}", con_sphere(1), con_sphere(2));
        for i in 0..3 {
            let g = con_guard(i);
            s.push_str(&format!("set vertex constraint {g} where {free};\nset edge constraint {g} where {free};\nset facet constraint {g};\n"));
        }
    } else {
        for el in ["vertex", "edge", "facet"] {
            for i in 0..3 {
                s.push_str(&format!("unset {el} constraint {};\n", con_guard(i)));
            }
        }
    }
    s
}

fn newton_dump(level: u32) -> String {
    format!("dimer_N{level}.dmp")
}

fn newton_probe_prefix(level: u32) -> String {
    format!("N{level}_")
}

const FLOW_PROBE_PREFIX: &str = "flow_";

/// The generated dimer job (deterministic): the continuation of
/// [`crate::evolver::trimer::build_job`] followed by the dimer's relaxation, printing
/// `TRIMER` result lines: the level-0 flow of `blocks` blocks and its dump,
/// then (guards released) the stability probe of the flow state. With
/// `newton_to = Some(n)`, Newton levels 0..=n follow: level 0 from the flow
/// state, level k > 0 after one refinement and [`DIMER_REFINE_RELAX`]
/// grooming blocks; each converged by `newton_sq()` and confirming cycles
/// (`TRIMER dlevel ...`), dumped (`dimer_N{k}.dmp`) and probed (prefix
/// `N{k}_`). A Newton that misses `h_tol` prints `TRIMER newton_fail k`,
/// writes the remaining dumps (unused) so the job's outputs exist, and ends
/// the job. With `newton_to = None` the script is the level-0 flow recorded
/// for the window tests. `solve_job` is what `fe/dimer_*.fe`/`.cmd` hold.
pub fn flow_job(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, blocks: u32, newton_to: Option<u32>) -> Result<(ThreeModel, EvolverJob, Vec<crate::evolver::stability::Probe>)> {
    check_flow_scene(scene, opts)?;
    let set = ThreeSettings { levels: 0, eigen: false, ..set.clone() };
    let job = build_job(scene, opts, &set)?;
    // The flow runs the generated continuation and replaces its levels.
    let mut cmd = job.continuation.clone();
    cmd.push_str(&flow_blocks(blocks));
    let name = if newton_to.is_some() { "dimer_solve" } else { "dimer_flow" };
    finish_job(scene, opts, job.model, job.datafile, cmd, newton_to, name)
}

/// A warm start of a dimer solve: the flow state (`dimer_flow.dmp`, the
/// state Newton starts from) of a converged neighbouring dimer at the same
/// gaps and contact angle, and the total volume it was relaxed at. Not the
/// level-0 Newton state: Newton converts the energy to named quantities,
/// which its dump keeps, and a flow block on that state cost 6.2 s of
/// evolver CPU against 1.0 s on the flow state (V = 0.135 from 0.13,
/// measured), which ate the warm start's saving.
#[derive(Clone, Copy, Debug)]
pub struct WarmStart<'a> {
    pub dump: &'a str,
    pub volume: f64,
}

/// Flow blocks of a warm start after its volume target moved (the cold
/// start's [`DIMER_SOLVE_BLOCKS`] prepare Newton's start from the
/// continuation's shape; from a converged neighbour 0.005 away in V the
/// short flow only spreads the volume change before Newton).
pub const DIMER_WARM_BLOCKS: u32 = 10;

/// The warm dimer job (`dimer_warm`): the neighbour's flow-state dump
/// loaded as the datafile (its guards still set), the script's common
/// procedures (no continuation stages, no pre-refinement), the target
/// volume moved to the scene's in one step, [`DIMER_WARM_BLOCKS`] flow
/// blocks with the seam tracked; then everything after the cold start's
/// flow unchanged: its dump, the guards released, the flow probe and
/// Newton levels 0..=`newton_to` with their probes ([`flow_job`]). Same
/// outputs, same records, so one parser and one classification serve both
/// starts.
pub fn warm_job(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, warm: WarmStart<'_>, newton_to: u32) -> Result<(ThreeModel, EvolverJob, Vec<crate::evolver::stability::Probe>)> {
    use crate::evolver::template::fmt_num;
    use crate::evolver::trimer::datafile::{ScriptSpec, script_parts};
    check_flow_scene(scene, opts)?;
    let Control::Volume(v) = scene.control else { unreachable!("check_flow_scene: volume control") };
    if !(warm.volume.is_finite() && warm.volume > 0.0) || warm.dump.trim().is_empty() {
        return Err(TrimerError::invalid("warm start", format!("V = {}", warm.volume), "a dimer flow-state dump and its positive volume"));
    }
    let set = ThreeSettings { levels: 0, eigen: false, ..set.clone() };
    let model = ThreeModel::for_scene(scene, opts.full)?;
    let spec = ScriptSpec { pre_refine: 0, pre_newton_blocks: 0, ..crate::evolver::trimer::script_spec(&model, &set, Vec::new(), None, scene) };
    let mut cmd = script_parts(&model, &spec)?.continuation;
    cmd.push_str(&format!(
        "// warm start from the dimer's flow state at V = {}: the target moved in one step, a short flow\nbody[1].target := {};\nrecalc;\n",
        warm.volume,
        fmt_num(v / model.kind.copies())
    ));
    cmd.push_str(&flow_blocks(DIMER_WARM_BLOCKS));
    finish_job(scene, opts, model, warm.dump.to_string(), cmd, Some(newton_to), "dimer_warm")
}

/// The scenes a dimer flow runs: volume-controlled dimers of the quarter model.
fn check_flow_scene(scene: &Scene, opts: &EvolverOptions) -> Result<()> {
    if scene.morphology != Morphology::Dimer || !matches!(scene.control, Control::Volume(_)) || !scene.mirror_x() || opts.full {
        return Err(TrimerError::invalid("scene", scene.morphology, "a volume-controlled dimer with s13 = s23 (quarter model) for the dimer flow"));
    }
    Ok(())
}

/// The flow: `blocks` blocks of `relax(10)` with the checks, each printing
/// its record and the seam crossing, then the flow state's dump.
fn flow_blocks(blocks: u32) -> String {
    format!(
        "kk := 0;\nprocedure seam_out() {{ foreach vertex vv where on_constraint 1 and on_constraint 2 do {}; }}\n\
for (kk := 0; kk < {blocks}; kk++) {{ relax(10); checks(); {}; seam_out(); }};\n\
dump \"{DIMER_DUMP}\";\n",
        DimerSeamLine::printf(),
        DimerFlowLine::printf()
    )
}

/// Everything after the flow (cold or warm): the guards released, the flow
/// probe (or, with `newton_to = None`, the only probe), the Newton levels
/// with their dumps and probes, the job's end.
fn finish_job(scene: &Scene, opts: &EvolverOptions, model: ThreeModel, datafile: String, mut cmd: String, newton_to: Option<u32>, name: &str) -> Result<(ThreeModel, EvolverJob, Vec<crate::evolver::stability::Probe>)> {
    use crate::evolver::trimer::datafile::{CON_PLANE_X, MIRROR_SQUEEZE_TOL, NEWTON_SQ_MAX_STEPS, con_sphere, mirror_squeeze_procedures};
    use crate::evolver::stability::{NormalField, Probe, script_fragment};
    let probe = Probe::new(scene.control, NormalField::Surface, true);
    let mut probes = Vec::new();
    let mut outputs = vec![DIMER_DUMP.to_string()];
    cmd.push_str(&guard_commands(false));
    match newton_to {
        None => {
            cmd.push_str(&script_fragment(&probe)?);
            probes.push(probe);
        }
        Some(n) => {
            let pf = Probe { prefix: FLOW_PROBE_PREFIX.into(), ..probe.clone() };
            cmd.push_str(&script_fragment(&pf)?);
            probes.push(pf);
            cmd.push_str("// Newton levels: Newton with squeezed free vertices merged into the contact line (mirrors included).\n");
            cmd.push_str(&mirror_squeeze_procedures(&model, MIRROR_SQUEEZE_TOL, NEWTON_SQ_MAX_STEPS));
            let neck = format!("on_constraint {} and on_constraint {CON_PLANE_X}", con_sphere(2));
            let mut vals = Values::new();
            vals.set("neck", neck).set("print_dlevel", DimerLevelLine::printf().to_string());
            cmd.push_str(&fill("dimer_level.cmd", LEVEL_TEMPLATE, &vals)?);
            for k in 0..=n {
                if k > 0 {
                    cmd.push_str(&format!("r;\nrelax({DIMER_REFINE_RELAX});\n"));
                }
                let ncyc = if k == 0 { DIMER_L0_CYCLES } else { DIMER_MAX_CYCLES };
                let rest: String = (k..=n).map(|j| format!(" dump \"{}\";", newton_dump(j))).collect();
                cmd.push_str(&format!(
                    "level := {k}; dimer_level({ncyc});\nif hcap == 1 then {{ {};{rest} printf \"TRIMER done 1\\n\"; quit 0; }};\ndump \"{}\";\n",
                    NewtonFailLine::printf(),
                    newton_dump(k)
                ));
                outputs.push(newton_dump(k));
                let pk = Probe { prefix: newton_probe_prefix(k), ..probe.clone() };
                cmd.push_str(&script_fragment(&pk)?);
                probes.push(pk);
            }
        }
    }
    cmd.push_str("printf \"TRIMER done 1\\n\";\nquit 0\n");
    let ej = EvolverJob { name: name.into(), datafile, script: cmd, outputs, timeout: job_timeout(opts) };
    Ok((model, ej, probes))
}

/// The finest Newton level `solve` runs for `opts` (at least 1, at most [`DIMER_MAX_LEVEL`]).
pub fn solve_level(opts: &EvolverOptions) -> u32 {
    opts.max_refinements.clamp(1, DIMER_MAX_LEVEL)
}

/// The job `solve` runs for a dimer scene (the one in `fe/`): the flow and Newton levels 0..=[`solve_level`].
pub fn solve_job(scene: &Scene, opts: &EvolverOptions) -> Result<EvolverJob> {
    Ok(flow_job(scene, opts, &ThreeSettings::for_scene(scene), DIMER_SOLVE_BLOCKS, Some(solve_level(opts)))?.1)
}

/// The outcome of a dimer flow from its seam crossings (y of the interface
/// on x = 0, z = 0 after every block, at least two): d, the last crossing's
/// distance below bead 3's surface, and snap-in (the crossing past the line
/// of centres 12, y < 0), pop-out (d < [`DIMER_NECK_CLOSED`]), stationary
/// (moved less than [`DIMER_STATIONARY_TOL`] over the second half) or
/// still moving. The evolver flow's and the rust dimer start's verdict.
pub(crate) fn classify_flow(scene: &Scene, seam_y: &[f64]) -> (f64, DimerOutcome) {
    let y_neck = scene.beads[2].center.y - scene.beads[2].radius;
    let last = *seam_y.last().unwrap_or(&f64::NAN);
    let d = y_neck - last;
    let half = &seam_y[seam_y.len() / 2 - 1..];
    let drift = half.iter().fold(0.0f64, |m, y| m.max((y - last).abs()));
    let outcome = if last < 0.0 {
        DimerOutcome::SnapIn
    } else if d < DIMER_NECK_CLOSED {
        DimerOutcome::PopOut
    } else if drift < DIMER_STATIONARY_TOL {
        DimerOutcome::Stationary
    } else {
        DimerOutcome::Moving
    };
    (d, outcome)
}

/// Runs a dimer scene's continuation and then a gradient flow of `blocks`
/// blocks at level 0 and, with `newton_to`, the Newton levels of
/// [`flow_job`]. Quarter model (s13 = s23), volume control only.
pub fn dimer_flow(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, blocks: u32, newton_to: Option<u32>, runner: &dyn EvolverRunner) -> Result<DimerFlow> {
    let (model, ej, probes) = flow_job(scene, opts, set, blocks, newton_to)?;
    run_flow(scene, model, &ej, &probes, blocks, runner)
}

/// Runs a dimer job of [`flow_job`] or [`warm_job`] (`blocks`: its flow
/// blocks) and reads its flow, Newton levels and probes.
fn run_flow(scene: &Scene, model: ThreeModel, ej: &EvolverJob, probes: &[crate::evolver::stability::Probe], blocks: u32, runner: &dyn EvolverRunner) -> Result<DimerFlow> {
    use crate::evolver::stability::parse;
    let run = runner.run(ej)?;
    let res = parse_results(&run.log)?;
    let stages = stage_records(&res)?;
    if res.first::<FailLine>()?.is_some() {
        return Err(TrimerError::NotConverged { reason: format!("dimer continuation failed its geometry checks; stages: {stages:?}") });
    }
    let probe_of = |p: &crate::evolver::stability::Probe| parse(&run.log, p).map_err(|e| e.to_string()).and_then(|v| v.into_iter().next().ok_or_else(|| "no probe block".to_string()));
    let seam_y: Vec<f64> = res.records::<DimerSeamLine>()?.iter().map(|s| s.y).collect();
    let flow = res.records::<DimerFlowLine>()?;
    if seam_y.len() != blocks as usize || flow.len() != blocks as usize || blocks < 2 {
        return Err(TrimerError::Parse {
            what: format!("dimer flow: {} seam and {} flow lines for {blocks} blocks", seam_y.len(), flow.len()),
            log_tail: crate::error::log_tail(&run.log, 20),
        });
    }
    let (d, outcome) = classify_flow(scene, &seam_y);
    let p_last = flow.last().map_or(f64::NAN, |b| b.pressure);
    let analysis = analyse_level(&model, scene.theta0(), p_last, run.file(DIMER_DUMP)?)?;
    let flow_level = DimerLevel {
        facets: analysis.facets,
        analysis,
        seam_y,
        d,
        energy: flow.iter().map(|b| b.energy).collect(),
        pressure: flow.iter().map(|b| b.pressure).collect(),
        guard_hits: flow.iter().map(|b| b.guard_hits).collect(),
        outcome,
        stability: probe_of(&probes[0]),
    };
    let mut newton = Vec::new();
    for v in res.records::<DimerLevelLine>()? {
        let level = v.level;
        if v.hcap {
            continue;
        }
        let probe = probes.get(1 + level as usize).ok_or_else(|| TrimerError::Parse { what: format!("dimer Newton level {level} beyond the job's levels"), log_tail: String::new() })?;
        let analysis = analyse_level(&model, scene.theta0(), v.pressure, run.file(&newton_dump(level))?)?;
        newton.push(NewtonLevel {
            level,
            energy: v.energy,
            volume: v.volume,
            pressure: v.pressure,
            min_clearance: v.min_clearance,
            first_steps: v.first_steps,
            last_steps: v.last_steps,
            last_de: v.last_de,
            confirm_de: v.confirm_de,
            cycles: v.cycles,
            confirmed: v.confirmed,
            newton_met_tol: !v.hcap,
            merges: v.merges,
            neck_z: v.neck_z,
            clock: v.clock_s,
            stability: probe_of(probe),
            analysis,
        });
    }
    let newton_failed_at = res.first::<NewtonFailLine>()?.map(|f| f.level);
    // the flow state, a warm start for a neighbouring volume
    let flow_dump = run.file(DIMER_DUMP)?.to_string();
    Ok(DimerFlow { levels: vec![flow_level], newton, newton_failed_at, model, flow_dump })
}

/// How the dimer's energy converges: second order, from the nominal ratio 4
/// to already converged while the ratio is not observed.
pub(crate) const DIMER_ENERGY: Convergence = Convergence { nominal: VIRTUAL_WORK_RATIO, assumed: Some(RatioBracket { lo: VIRTUAL_WORK_RATIO, hi: f64::INFINITY }), spread: RatioSpread::EVOLVER_BRIDGE };

/// Why a Newton level is not a converged dimer (empty when it is).
fn level_issues(l: &NewtonLevel) -> Vec<String> {
    let mut issues = equilibrium_issues(l);
    if !l.is_dimer() {
        issues.push(format!("level {}: no longer a dimer (d {:?}, {:?})", l.level, l.analysis.d, l.analysis.morphology));
    }
    issues
}

/// Why a Newton level is not a discrete equilibrium that passed its checks.
fn equilibrium_issues(l: &NewtonLevel) -> Vec<String> {
    let mut issues = Vec::new();
    if !l.confirmed {
        issues.push(format!("level {}: the confirming pass changed E by {:.3e} (bar not met)", l.level, l.confirm_de));
    }
    if l.min_clearance < 0.0 {
        issues.push(format!("level {}: a free vertex {:.2e} inside a bead", l.level, -l.min_clearance));
    }
    issues
}

/// The dimer as a [`LevelSolver`]: one job runs the flow and every Newton
/// level (they cannot be continued one by one), so there is no next step.
struct DimerSteps<'a> {
    scene: &'a Scene,
    opts: &'a EvolverOptions,
    runner: &'a dyn EvolverRunner,
    set: ThreeSettings,
    max_level: u32,
    /// Start from a neighbour's flow state instead of the continuation.
    warm: Option<WarmStart<'a>>,
    flow: Option<DimerFlow>,
}

impl DimerSteps<'_> {
    fn flow(&self) -> &DimerFlow {
        self.flow.as_ref().expect("started")
    }

    /// Everything that keeps the solve from being a converged dimer.
    fn solve_issues(&self) -> Vec<String> {
        let flow = self.flow();
        let what = |o: DimerOutcome| match o {
            DimerOutcome::Stationary => "stationary with an open neck",
            DimerOutcome::PopOut => "the neck closed onto bead 3 (pop-out: the dimer decays)",
            DimerOutcome::SnapIn => "the throat meniscus ran past the line of centres 12 (snap-in: the dimer decays)",
            DimerOutcome::Moving => "still moving at the end of the flow",
        };
        let mut issues = Vec::new();
        // a flow still moving only prepared Newton's start (`DimerState`)
        if matches!(flow.last().outcome, DimerOutcome::PopOut | DimerOutcome::SnapIn) {
            issues.push(format!("level-0 flow: {}", what(flow.last().outcome)));
        }
        if let Some(k) = flow.newton_failed_at {
            issues.push(format!("Newton did not meet h_tol at level {k}"));
        }
        match flow.newton.last() {
            None => issues.push("no Newton level completed".into()),
            Some(l) => {
                if l.level < self.max_level {
                    issues.push(format!("finest Newton level {} < {}", l.level, self.max_level));
                }
                // the finest level's own checks (no longer a dimer: every level, below)
                issues.extend(equilibrium_issues(l));
            }
        }
        for l in flow.newton.iter().filter(|l| !l.is_dimer()) {
            issues.push(format!("level {}: no longer a dimer (d {:?}, {:?})", l.level, l.analysis.d, l.analysis.morphology));
        }
        issues
    }
}

impl LevelSolver for DimerSteps<'_> {
    type Level = NewtonLevel;

    fn start(&mut self, max_level: u32) -> Result<()> {
        self.flow = Some(match self.warm {
            None => dimer_flow(self.scene, self.opts, &self.set, DIMER_SOLVE_BLOCKS, Some(max_level), self.runner)?,
            Some(w) => {
                let (model, ej, probes) = warm_job(self.scene, self.opts, &self.set, w, max_level)?;
                run_flow(self.scene, model, &ej, &probes, DIMER_WARM_BLOCKS, self.runner)?
            }
        });
        Ok(())
    }

    fn refine(&mut self, _last: bool) -> Result<bool> {
        Ok(false)
    }

    fn levels(&self) -> &[NewtonLevel] {
        self.flow.as_ref().map_or(&[], |f| &f.newton)
    }

    fn level(&self, l: &NewtonLevel) -> u32 {
        l.level
    }

    fn samples(&self, l: &NewtonLevel) -> Samples {
        let p = &l.analysis.vw_pairs;
        Samples { f12: p.f12, f13: Some(p.f13.unwrap_or(f64::NAN)), f23: Some(p.f23.unwrap_or(f64::NAN)), energy: Some(l.energy), ..Samples::default() }
    }

    fn issues(&self, l: &NewtonLevel) -> Vec<String> {
        level_issues(l)
    }

    /// Every Newton level that completed (each met `h_tol`: a discrete
    /// equilibrium of its mesh; the solve's checks are the verdict's).
    fn sample(&self, _l: &NewtonLevel) -> bool {
        true
    }

    fn priors(&self) -> Priors {
        Priors { forces: VIRTUAL_WORK, energy: DIMER_ENERGY, ..Priors::SECOND_ORDER }
    }

    fn verdict(&self) -> Option<Termination> {
        let issues = self.solve_issues();
        let level = self.flow().newton.last().map_or(0, |l| l.level);
        (!issues.is_empty()).then_some(Termination::NotConverged { level, issues })
    }
}

/// `solve` for a dimer: the continuation, the level-0 gradient flow of
/// [`dimer_flow`] ([`DIMER_SOLVE_BLOCKS`] blocks, 1536 facets in the quarter),
/// then Newton levels 0..=[`solve_level`] (default 0, 1, 2) with squeezed
/// vertices merged into the receding contact line. `converged` is true when
/// the finest level converged ([`NewtonLevel::converged`]: Newton met
/// `h_tol`, the confirming pass met the trimer's bar, no vertex inside a
/// bead, still a dimer) and the flow before it did not decay (a flow still
/// moving after its blocks is Newton's start, not a verdict: [`DimerState`]). Forces are
/// the virtual-work F12, F13, F23 extrapolated over the Newton levels by the
/// refinement executor with the trimer's priors ([`VIRTUAL_WORK`]: with three
/// levels the ratio is measured on the dimer itself; with two, the trimer's
/// measured ratio bracket is assumed), `error_estimate` the largest claim
/// over the largest force;
/// energy and contact-line forces likewise (in the details). `stable` is the
/// probe of the finest Newton level (quarter-symmetric modes only). The
/// morphology is `dimer` when the state is [`DimerState::Dimer`] (the flow
/// did not decay, every Newton level converged and is still a dimer with an
/// open neck), else `other`; `details.state` says which. If no Newton level
/// completed, the flow state is reported (`converged: false`).
pub(crate) fn solve(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner, t0: Instant) -> Result<Solution> {
    Ok(solve_from(scene, opts, runner, t0, None)?.0)
}

/// [`solve`] from the continuation (`warm` None) or warm from a neighbour's
/// flow state ([`warm_job`]; the flow details then describe the short
/// flow), with this solve's own flow-state dump, the next point's warm start.
pub(crate) fn solve_from(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner, t0: Instant, warm: Option<WarmStart<'_>>) -> Result<(Solution, String)> {
    let max_level = solve_level(opts);
    let mut steps = DimerSteps { scene, opts, runner, set: ThreeSettings::for_scene(scene), max_level, warm, flow: None };
    let plan = Plan { max_level, tol: opts.tol, scale: ForceScale::EachPair, min_levels: 1 };
    let out = crate::refine::run(&mut steps, &plan)?;
    let issues = steps.solve_issues();
    let flow = steps.flow.expect("started");
    let fl = flow.last();
    let Control::Volume(volume) = scene.control else { unreachable!("dimer_flow checked volume control") };
    let nl = &flow.newton;
    let finest = nl.last();
    let converged = issues.is_empty() && finest.is_some_and(NewtonLevel::converged);
    let state = DimerState::of(fl.outcome, nl, flow.newton_failed_at, max_level);
    let is_dimer = state == DimerState::Dimer;
    // Values of the finest state: the finest Newton level, else the flow.
    let (a, energy, pressure, facets, level, stability) = match finest {
        Some(l) => (&l.analysis, l.energy, l.pressure, l.analysis.facets, l.level, &l.stability),
        None => (&fl.analysis, *fl.energy.last().unwrap_or(&f64::NAN), *fl.pressure.last().unwrap_or(&f64::NAN), fl.facets, 0, &fl.stability),
    };
    let (f12, f13, f23, e, f12c, f13c);
    if nl.is_empty() {
        let one = |x: f64| Estimate::single(x, VIRTUAL_WORK_RATIO);
        f12 = one(a.vw_pairs.f12);
        f13 = one(a.vw_pairs.f13.unwrap_or(f64::NAN));
        f23 = one(a.vw_pairs.f23.unwrap_or(f64::NAN));
        e = one(energy);
        f12c = one(a.pairs.f12);
        f13c = one(a.pairs.f13.unwrap_or(f64::NAN));
    } else {
        let est = out.estimates;
        (f12, f13, f23, e) = (est.f12, est.f13.expect("sampled"), est.f23.expect("sampled"), est.energy.expect("sampled"));
        // the independent contact-line route over the same levels
        let contact = |g: &dyn Fn(&NewtonLevel) -> f64| crate::refine::estimate(&nl.iter().map(g).collect::<Vec<_>>(), CONTACT_LINE);
        f12c = contact(&|l| l.analysis.pairs.f12);
        f13c = contact(&|l| l.analysis.pairs.f13.unwrap_or(f64::NAN));
    }
    let error_estimate = if nl.is_empty() { f64::INFINITY } else { out.force_error };
    let termination = out.termination;
    let net: Vector3<f64> = a.vw_forces.iter().sum();
    let net_contact: Vector3<f64> = a.forces.iter().sum();
    let flow_details = DimerFlowDetails {
        facets: fl.facets,
        blocks: fl.seam_y.len(),
        energy: fl.energy.last().copied(),
        pressure: fl.pressure.last().copied(),
        f12: fl.analysis.vw_pairs.f12,
        f13: fl.analysis.vw_pairs.f13,
        f13_contact: fl.analysis.pairs.f13,
        d: fl.d,
        seam_y: fl.seam_y.clone(),
        flow_energy: fl.energy.clone(),
        guard_hits: fl.guard_hits.clone(),
        dimer_outcome: fl.outcome,
        stable: fl.stable(),
        probe: LevelProbe::from(&fl.stability),
    };
    let levels = nl
        .iter()
        .map(|l| DimerLevelRow {
            level: l.level,
            facets: l.analysis.facets,
            energy: l.energy,
            volume: l.volume,
            pressure: l.pressure,
            f12: l.analysis.vw_pairs.f12,
            f13: l.analysis.vw_pairs.f13,
            f23: l.analysis.vw_pairs.f23,
            f12_contact: l.analysis.pairs.f12,
            f13_contact: l.analysis.pairs.f13,
            decomposition_residual: l.analysis.vw_pairs.residual,
            net_force: l.analysis.vw_forces.iter().sum::<Vector3<f64>>().norm(),
            net_force_contact: l.analysis.forces.iter().sum::<Vector3<f64>>().norm(),
            d: l.analysis.d,
            neck_z: l.neck_z,
            min_clearance: l.min_clearance,
            newton_steps_first: l.first_steps,
            newton_steps_last: l.last_steps,
            newton_last_de: l.last_de,
            confirm_de: l.confirm_de,
            cycles: l.cycles,
            confirmed: l.confirmed,
            merges: l.merges,
            converged: l.converged(),
            cpu_s: l.clock,
            probe: LevelProbe::from(&l.stability),
        })
        .collect();
    // the finest state's probe; `stable` also requires that it is still a dimer
    // (quarter model: symmetric modes only)
    let verdict = stability.as_ref().ok().map(|s| HessianVerdict { stable: is_dimer && s.stable, stability_symmetric_modes_only: true, ..HessianVerdict::from(s) });
    let details = DimerDetails {
        model: mesh_model(flow.model.kind),
        force_route: ForceRoute::VirtualWork,
        dimer_outcome: fl.outcome,
        state,
        d: a.d,
        f12_contact: f12c.value,
        f13_contact: f13c.value,
        f12_contact_error: f12c.error,
        f13_contact_error: f13c.error,
        f12_error: f12.error,
        f13_error: f13.error,
        f23_error: f23.error,
        f12_last_level: f12.last,
        f13_last_level: f13.last,
        energy_extrapolated: e.value,
        energy_error: e.error,
        ratio: RatioCheck {
            f12: f12.ratio,
            f13: f13.ratio,
            measured: f13.ratio_measured,
            bounds: [VIRTUAL_WORK_RATIO_BOUNDS.lo, VIRTUAL_WORK_RATIO_BOUNDS.hi],
            in_bounds: f13.ratio_measured.then(|| VIRTUAL_WORK_RATIO_BOUNDS.contains(f12.ratio) && VIRTUAL_WORK_RATIO_BOUNDS.contains(f13.ratio)),
        },
        net_force: net.norm(),
        net_force_contact: net_contact.norm(),
        merges: nl.iter().map(|l| l.merges).collect(),
        newton_steps: nl.iter().map(|l| l.first_steps).collect(),
        newton_failed_at: flow.newton_failed_at,
        stability: StabilityDetails { verdict, stability_error: stability.as_ref().err().cloned(), ..Default::default() },
        flow: flow_details,
        levels,
        sweep: None,
    };
    let mut sol = Solution {
        engine: EngineKind::Evolver,
        morphology: if is_dimer { Morphology::Dimer } else { Morphology::Other },
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: scene.gaps3().map(|g| g.as_array().to_vec()).unwrap_or_default(),
        volume,
        pressure,
        energy,
        f12: f12.value,
        f13: Some(f13.value),
        f23: Some(f23.value),
        force_vectors: a.vw_forces.iter().map(|f| [f.x, f.y, f.z]).collect(),
        error_estimate,
        errors: if error_estimate.is_finite() { crate::refine::error_bars(&[f12, f13, f23], ForceScale::EachPair, crate::evolver::trimer::pressure_bar(scene, nl.iter().map(|l| l.pressure))) } else { Default::default() },
        converged,
        termination,
        refinements: Some(level),
        facets: Some(facets),
        wall_s: 0.0,
        evolver_version: runner.version(),
        provenance: crate::evolver::provenance(runner, opts),
        details: Details::EvolverDimer(Box::new(details)),
        output: crate::solution::Output::with_surface(opts.surface.then(|| a.surface())),
    };
    sol.wall_s = t0.elapsed().as_secs_f64();
    Ok((sol, flow.flow_dump))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forces::PairForces;

    /// A Newton level that met `h_tol` and its confirming bar, of `morphology` with neck distance `d`.
    fn level(level: u32, morphology: Morphology, d: f64) -> NewtonLevel {
        let pairs = PairForces { f12: 0.03, f13: Some(5.1), f23: Some(5.1), residual: 0.0, out_of_plane: 0.0 };
        let analysis = LevelAnalysis { forces: vec![], pairs, vw_forces: vec![], vw_pairs: pairs, d: Some(d), h: None, morphology, facets: 1536, mesh: Default::default(), mirrors: vec![] };
        NewtonLevel {
            level,
            energy: -1.57,
            volume: 0.14,
            pressure: -4.14,
            min_clearance: 3e-4,
            first_steps: 4,
            last_steps: 2,
            last_de: 1e-13,
            confirm_de: 8e-7,
            cycles: 1,
            newton_met_tol: true,
            confirmed: true,
            merges: 4,
            neck_z: 0.29,
            clock: 100.0,
            stability: Err("not probed".into()),
            analysis,
        }
    }

    /// The state a dimer solve reports: a flow still moving before Newton
    /// levels that all converged as dimers is a dimer (session 8's V =
    /// 0.1325-0.14, classed as failures before); the flow's decays win over
    /// Newton; Newton converging to a trimer fills the throat, to a closed
    /// neck de-coalesces; a missed h_tol, a level short of the finest, a
    /// vertex inside a bead or a missed confirming bar is no verdict.
    #[test]
    fn the_state_is_newtons_unless_the_flow_decayed() {
        let dimer = || vec![level(0, Morphology::Dimer, 0.08), level(1, Morphology::Dimer, 0.079)];
        for outcome in [DimerOutcome::Stationary, DimerOutcome::Moving] {
            assert_eq!(DimerState::of(outcome, &dimer(), None, 1), DimerState::Dimer, "{outcome:?}");
        }
        assert_eq!(DimerState::of(DimerOutcome::PopOut, &dimer(), None, 1), DimerState::NeckClosed);
        assert_eq!(DimerState::of(DimerOutcome::SnapIn, &dimer(), None, 1), DimerState::ThroatFilled);
        let trimer = vec![level(0, Morphology::Dimer, 0.08), level(1, Morphology::Trimer, 0.9)];
        assert_eq!(DimerState::of(DimerOutcome::Moving, &trimer, None, 1), DimerState::ThroatFilled);
        let closed = vec![level(0, Morphology::Dimer, 0.01), level(1, Morphology::Dimer, 1e-3)];
        assert_eq!(DimerState::of(DimerOutcome::Moving, &closed, None, 1), DimerState::NeckClosed);
        // no verdict
        assert_eq!(DimerState::of(DimerOutcome::Moving, &dimer(), Some(2), 2), DimerState::NotConverged, "Newton missed h_tol at level 2");
        assert_eq!(DimerState::of(DimerOutcome::Stationary, &dimer()[..1], None, 1), DimerState::NotConverged, "level 1 never completed");
        assert_eq!(DimerState::of(DimerOutcome::Stationary, &[], None, 1), DimerState::NotConverged);
        let mut inside = dimer();
        inside[1].min_clearance = -1e-4;
        assert_eq!(DimerState::of(DimerOutcome::Moving, &inside, None, 1), DimerState::NotConverged);
        let mut unconfirmed = dimer();
        unconfirmed[1].confirmed = false;
        assert_eq!(DimerState::of(DimerOutcome::Moving, &unconfirmed, None, 1), DimerState::NotConverged);
        // a coarser level that lost the dimer taints the finest
        let mixed = vec![level(0, Morphology::Other, 0.08), level(1, Morphology::Dimer, 0.079)];
        assert_eq!(DimerState::of(DimerOutcome::Stationary, &mixed, None, 1), DimerState::NotConverged);
    }
}
