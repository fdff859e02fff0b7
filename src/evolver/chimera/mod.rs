//! Evolver engine for the chimera (paper III.A: a dimer at the contacts 13,
//! 23 plus a separate pendular bridge across the gap 12, one liquid body at
//! one pressure): the dimer's continuation from 20 deg, a gradient flow at
//! fixed total V with the dimer's throat meniscus and the gap bridge's neck
//! tracked, the classification of what the surface became, forces on every
//! cap, the two component volumes, and a stability probe (`crate::evolver::stability`,
//! fixed V, quarter-symmetric modes only). Newton is not used: as on the
//! dimer (`super::dimer`), the result is a gradient-flow state.

pub mod datafile;

use std::time::Instant;

use nalgebra::Vector3;
use serde::Serialize;

use crate::evolver::EvolverOptions;
use crate::evolver::trimer::{analyse_level, stage_records, LevelAnalysis, StageRecord};
use crate::evolver::chimera::datafile::{component_volumes, files, split_at_pressure, ChimeraModel, ChimeraSettings, StartSplit, CON_GAP_CAP, FLOW_DUMP, L1_DUMP};
use crate::evolver::dump::{parse_dump, parse_results};
use crate::evolver::protocol::{ChimeraFlowLine, ChimeraSeamLine, FailLine, ProtocolError, Record, StageSeamLine};
use crate::error::{log_tail, Result, TrimerError};
use crate::forces::{bead_forces, contact_edges, reassemble, virtual_work_forces, Mirror};
use crate::evolver::runner::{EvolverJob, EvolverRunner};
use crate::scene::{Control, Morphology, Scene};
use crate::refine::{Estimate, ForceScale, LevelSolver, Outcome, Plan, Priors, Samples};
use crate::solution::details::{ChimeraDetails, ChimeraErrorKind, ChimeraLevel, ChimeraStartSplit, Details, HessianVerdict, LevelProbe, MeshModel, StabilityDetails};
use crate::solution::{EngineKind, Solution, Termination};

/// What the chimera's gradient flow ended in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ChimeraOutcome {
    /// Both components persist with open necks, and the dimer's throat
    /// meniscus and the gap neck moved less than [`STATIONARY_TOL`] over the
    /// second half of the flow.
    Chimera,
    /// The gap bridge's neck closed (radius below [`NECK_CLOSED`]): it drained
    /// into the dimer.
    GapDrained,
    /// The dimer's neck closed onto bead 3 (throat meniscus within
    /// [`NECK_CLOSED`] of its surface): the dimer de-coalesces into bridges.
    DeCoalesced,
    /// The components met: the dimer's throat meniscus reached the gap
    /// bridge's neck, or the two contact lines on bead 2 came within
    /// [`CONTACT_MERGED`] or crossed ([`caps_overlap`]): coalescence into a trimer.
    Merged,
    /// Both necks open and stationary as for [`ChimeraOutcome::Chimera`],
    /// but the two contact lines on bead 2 are nearer than
    /// [`CONTACT_MERGED`] without crossing: the mesh does not resolve
    /// whether the components stay apart (evolver does not see the other
    /// cap, so it cannot merge them).
    Touching,
    /// Still moving at the end of the flow.
    Moving,
}

impl ChimeraOutcome {
    /// The morphology the surface is (or is heading to).
    pub(crate) fn morphology(self) -> Morphology {
        match self {
            ChimeraOutcome::Chimera => Morphology::Chimera,
            ChimeraOutcome::GapDrained => Morphology::Dimer,
            ChimeraOutcome::DeCoalesced => Morphology::Bridges,
            ChimeraOutcome::Merged => Morphology::Trimer,
            ChimeraOutcome::Touching | ChimeraOutcome::Moving => Morphology::Other,
        }
    }
}

/// Largest movement of the tracked points over the second half of the flow
/// that counts as stationary (the dimer's value).
pub(crate) const STATIONARY_TOL: f64 = 2e-3;
/// A neck radius (gap bridge) or meniscus distance (dimer) below this is closed.
pub const NECK_CLOSED: f64 = 2e-3;
/// Contact lines on bead 2 nearer than this have merged.
pub(crate) const CONTACT_MERGED: f64 = 5e-3;

/// The tracked points of one flow block, from the vertices on both mirror
/// planes (x = 0, z = 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Track {
    /// y of the dimer's throat meniscus on the seam (the largest y).
    pub seam_y: f64,
    /// y of the gap bridge's neck, top (towards bead 3) and bottom.
    pub gap_top_y: f64,
    pub(crate) gap_bottom_y: f64,
    /// Smallest distance between the two contact lines on bead 2.
    pub cap_separation: f64,
    /// Flow leg (0: at the scene's V; k: after the k-th volume step).
    pub(crate) leg: usize,
}

impl Track {
    pub fn gap_neck_radius(&self) -> f64 {
        0.5 * (self.gap_top_y - self.gap_bottom_y)
    }
}

/// The chimera's flow and its analysis.
#[derive(Clone, Debug)]
pub struct ChimeraFlow {
    /// Refinement level (0: the continuation mesh; 1: refined once).
    pub(crate) level: u32,
    pub(crate) split: StartSplit,
    pub(crate) stages: Vec<StageRecord>,
    /// Per continuation stage: y of the dimer's meniscus on the seam.
    pub(crate) stage_seam_y: Vec<f64>,
    pub track: Vec<Track>,
    pub energy: Vec<f64>,
    pub pressure: Vec<f64>,
    pub(crate) guard_hits: Vec<usize>,
    /// Meniscus distance of the dimer (seam to bead 3's surface) at the end.
    pub d: f64,
    pub outcome: ChimeraOutcome,
    /// The two wetted caps on bead 2 overlap at the end ([`caps_overlap`]).
    pub caps_overlap: bool,
    /// Whole-surface volumes of the dimer and the gap bridge (from the dump).
    pub dimer_volume: f64,
    pub gap_volume: f64,
    /// Evolver's body volume (whole surface).
    pub volume: f64,
    /// Contact-line and virtual-work forces of all caps (`analyse_level`;
    /// its d and morphology are the trimer's and not used here).
    pub analysis: LevelAnalysis,
    /// F12 of the gap bridge alone (its cap's contact-line force on bead 1
    /// projected on n12, attractive positive), and by virtual work.
    pub gap_f12: f64,
    pub gap_f12_virtual_work: f64,
    pub stability: std::result::Result<crate::evolver::stability::Stability, String>,
    pub(crate) facets: usize,
}

impl ChimeraFlow {
    /// A chimera that is stationary and of Hessian index 0 for the modes the
    /// quarter model keeps (a necessary condition of metastability).
    pub fn stable(&self) -> bool {
        self.outcome == ChimeraOutcome::Chimera && self.stability.as_ref().is_ok_and(|s| s.stable)
    }
}

/// Classifies a flow from its tracked points (see [`ChimeraOutcome`]).
pub(crate) fn classify(track: &[Track], y_bead3_bottom: f64) -> ChimeraOutcome {
    let Some(last) = track.last() else { return ChimeraOutcome::Moving };
    let d = y_bead3_bottom - last.seam_y;
    if last.seam_y <= last.gap_top_y + NECK_CLOSED {
        return ChimeraOutcome::Merged;
    }
    if last.gap_neck_radius() < NECK_CLOSED {
        return ChimeraOutcome::GapDrained;
    }
    if d < NECK_CLOSED {
        return ChimeraOutcome::DeCoalesced;
    }
    let half = &track[(track.len() / 2).saturating_sub(1)..];
    let drift = half
        .iter()
        .map(|t| (t.seam_y - last.seam_y).abs().max((t.gap_top_y - last.gap_top_y).abs()).max((t.gap_bottom_y - last.gap_bottom_y).abs()))
        .fold(0.0, f64::max);
    let stationary = track.len() >= 2 && drift < STATIONARY_TOL;
    match (last.cap_separation < CONTACT_MERGED, stationary) {
        (true, true) => ChimeraOutcome::Touching,
        (true, false) => ChimeraOutcome::Merged,
        (false, true) => ChimeraOutcome::Chimera,
        (false, false) => ChimeraOutcome::Moving,
    }
}

/// The tracked points of one block from its mirror-corner vertices
/// `(id, y)`: the dimer's meniscus by its id, the gap neck's top and bottom
/// the other two by y.
fn track_of(seam: &[(usize, f64)], dimer_id: usize, sep: f64, leg: usize) -> Option<Track> {
    if seam.len() != 3 {
        return None;
    }
    let dimer = seam.iter().find(|s| s.0 == dimer_id)?.1;
    let mut y: Vec<f64> = seam.iter().filter(|s| s.0 != dimer_id).map(|s| s.1).collect();
    y.sort_by(|a, b| a.total_cmp(b));
    Some(Track { seam_y: dimer, gap_top_y: y[1], gap_bottom_y: y[0], cap_separation: sep, leg })
}

/// Whether the wetted caps of the gap bridge and the dimer on bead 2 overlap
/// (their contact lines crossed: the components have met on the bead). Each
/// cap's contact loop is closed over the mirror z = 0 and projected
/// gnomonically about its pole; a contact vertex of the other cap inside
/// that loop (winding number) means overlap. Vertices more than 80 deg from
/// the pole cannot be inside a cap of the measured size and are skipped.
pub fn caps_overlap(mesh: &crate::mesh::Mesh, model: &ChimeraModel) -> Result<bool> {
    use crate::evolver::chimera::datafile::CON_DIMER_CAP2;
    let beads = &model.three.beads;
    let bead = &beads[1];
    let dimer_pole = model.three.caps.iter().find(|c| c.constraint == CON_DIMER_CAP2).map(|c| c.pole).ok_or_else(|| TrimerError::NoSolution("chimera model without bead 2's dimer cap".into()))?;
    let loop_of = |c: usize| -> Result<Vec<crate::forces::ContactEdge>> { reassemble(&contact_edges(mesh, &[(c, 1)], beads)?, &[Mirror::z0()], beads) };
    let points = |c: usize| -> Vec<nalgebra::Point3<f64>> { mesh.vertices_on_constraint(c).into_iter().map(|v| mesh.vertices[v].pos).collect() };
    let inside = |loop_: &[crate::forces::ContactEdge], pole: Vector3<f64>, q: nalgebra::Point3<f64>| -> bool {
        let e1 = if pole.z.abs() < 0.9 { Vector3::z().cross(&pole).normalize() } else { Vector3::x().cross(&pole).normalize() };
        let e2 = pole.cross(&e1);
        let proj = |r: nalgebra::Point3<f64>| -> Option<(f64, f64)> {
            let u = r - bead.center;
            let h = u.dot(&pole);
            (h > 0.17 * u.norm()).then(|| (u.dot(&e1) / h, u.dot(&e2) / h))
        };
        let Some((qx, qy)) = proj(q) else { return false };
        let mut wind = 0.0;
        for e in loop_ {
            let (Some(a), Some(b)) = (proj(e.a), proj(e.b)) else { return false };
            let (ax, ay, bx, by) = (a.0 - qx, a.1 - qy, b.0 - qx, b.1 - qy);
            wind += (ax * by - ay * bx).atan2(ax * bx + ay * by);
        }
        wind.abs() > std::f64::consts::PI
    };
    let (gap_loop, dimer_loop) = (loop_of(CON_GAP_CAP)?, loop_of(CON_DIMER_CAP2)?);
    Ok(points(CON_GAP_CAP).into_iter().any(|q| inside(&dimer_loop, dimer_pole, q))
        || points(CON_DIMER_CAP2).into_iter().any(|q| inside(&gap_loop, model.gap_cap.pole, q)))
}

/// One flow block as printed: its `flow` record and the mirror-corner vertices (id, y).
struct Block {
    flow: ChimeraFlowLine,
    seam: Vec<(usize, f64)>,
}

/// The flow blocks printed under `flow_key`, each followed by its `seam_key`
/// lines (log order pairs them); a malformed record is a `Parse` error.
fn blocks_of(log: &str, flow_key: &str, seam_key: &str) -> Result<Vec<Block>> {
    let bad = |e: ProtocolError| TrimerError::Parse { what: e.to_string(), log_tail: log_tail(log, 20) };
    let mut blocks: Vec<Block> = Vec::new();
    for line in log.lines() {
        let mut w = line.split_whitespace();
        if w.next() != Some("TRIMER") {
            continue;
        }
        let key = w.next().unwrap_or("");
        if key == flow_key {
            blocks.push(Block { flow: ChimeraFlowLine::parse_line(flow_key, line).map_err(bad)?, seam: Vec::new() });
        } else if key == seam_key {
            let v = ChimeraSeamLine::parse_line(seam_key, line).map_err(bad)?;
            if let Some(b) = blocks.last_mut() {
                b.seam.push((v.id, v.y));
            }
        }
    }
    Ok(blocks)
}

/// Runs a chimera scene at level 0: continuation, `set.blocks` flow blocks
/// (and the legs of `set.volume_steps`), dump, stability probe; then
/// classifies and analyses the final state. `set.l1_blocks` is ignored
/// (this is the level-0 job, `chimera_flow`; see [`chimera_levels`]).
pub fn chimera_flow(scene: &Scene, opts: &EvolverOptions, set: &ChimeraSettings, runner: &dyn EvolverRunner) -> Result<ChimeraFlow> {
    let set = ChimeraSettings { l1_blocks: None, ..set.clone() };
    let mut levels = chimera_levels(scene, opts, &set, runner)?;
    Ok(levels.remove(0))
}

/// The evolver job of a chimera scene and its probes (level 0, and level 1
/// when `set.l1_blocks` is set): job `chimera_flow` for level 0 alone,
/// `chimera_solve` for two levels (what `solve` runs and `fe/` holds).
pub(crate) fn chimera_job(scene: &Scene, opts: &EvolverOptions, set: &ChimeraSettings) -> Result<(ChimeraModel, StartSplit, EvolverJob, Vec<crate::evolver::stability::Probe>)> {
    use crate::evolver::stability::{script_fragment, NormalField, Probe};
    if opts.full {
        return Err(TrimerError::invalid("model", "full", "the chimera is built for the quarter model only (s13 = s23 = 0)"));
    }
    if set.blocks < 2 {
        return Err(TrimerError::invalid("flow blocks", set.blocks, "at least 2"));
    }
    // Pressure control: the volume run starts at the exact split's volume at
    // P, then the body is switched to fixed P (`pressure_leg`).
    let (scene, set) = match scene.control {
        Control::Volume(_) => (scene.clone(), set.clone()),
        Control::Pressure(p) => {
            let v0 = match set.pressure_start_volume {
                Some(v) => v,
                None => {
                    let sp = split_at_pressure(scene.gap(0, 1), scene.theta0(), p)?;
                    sp.dimer_volume + sp.gap_volume
                }
            };
            let mut vs = scene.clone();
            vs.control = Control::Volume(v0);
            let nb = set.pressure_leg.map(|l| l.1).unwrap_or(CHIMERA_PRESSURE_BLOCKS);
            (vs, ChimeraSettings { pressure_leg: Some((p, nb)), ..set.clone() })
        }
    };
    let (scene, set) = (&scene, &set);
    let model = ChimeraModel::new(scene)?;
    let control = match set.pressure_leg {
        Some((p, _)) => Control::Pressure(p),
        None => scene.control,
    };
    let probe = Probe::new(control, NormalField::Surface, true);
    let (probes, name, outputs) = match set.l1_blocks {
        None => (vec![probe], "chimera_flow", vec![FLOW_DUMP.to_string()]),
        Some(_) => (vec![Probe { prefix: "L0_".into(), ..probe.clone() }, probe], "chimera_solve", vec![FLOW_DUMP.to_string(), L1_DUMP.to_string()]),
    };
    let p1 = match probes.get(1) {
        Some(p) => script_fragment(p)?,
        None => String::new(),
    };
    let f = files(scene, &model, set, &script_fragment(&probes[0])?, &p1)?;
    let job = EvolverJob { name: name.into(), datafile: f.datafile, script: f.script, outputs, timeout: opts.timeout };
    Ok((model, f.start.split, job, probes))
}

/// Blocks of the pressure leg the job of `scene` with `set` runs (0 in volume control).
fn chimera_pressure_blocks(scene: &Scene, set: &ChimeraSettings) -> usize {
    match (scene.control, set.pressure_leg) {
        (_, Some((_, nb))) => nb as usize,
        (Control::Pressure(_), None) => CHIMERA_PRESSURE_BLOCKS as usize,
        _ => 0,
    }
}

/// Blocks at fixed pressure after the volume flow, for a pressure-controlled
/// scene without an explicit `pressure_leg`.
pub(crate) const CHIMERA_PRESSURE_BLOCKS: u32 = 20;

/// Runs a chimera scene over one level (`set.l1_blocks` None) or two: the
/// level-0 flow, dump and probe, then (one job) the guards set again, one
/// refinement, `l1_blocks` more blocks at the last V, dump and probe. Each
/// level is classified and analysed on its own dump.
pub(crate) fn chimera_levels(scene: &Scene, opts: &EvolverOptions, set: &ChimeraSettings, runner: &dyn EvolverRunner) -> Result<Vec<ChimeraFlow>> {
    let (model, split, job, probes) = chimera_job(scene, opts, set)?;
    let run = runner.run(&job)?;
    let res = parse_results(&run.log)?;
    let stages = stage_records(&res)?;
    if let Some(fl) = res.first::<FailLine>()? {
        return Err(TrimerError::NotConverged {
            reason: format!("chimera continuation stage {} failed its geometry checks (min clearance {:.3e}, min 1+p.u {:.3e}); stages: {stages:?}", fl.stage, fl.min_clearance, fl.min_pole),
        });
    }
    // The dimer's meniscus is the mirror-corner vertex with the largest y
    // after the first stage (the gap neck's are at +-r, well below it then),
    // followed by its id (evolver keeps ids through refinement).
    let mut stage_seam: Vec<(usize, usize, f64)> = Vec::new();
    for v in res.records::<StageSeamLine>()? {
        stage_seam.push((v.stage as usize, v.id, v.y));
    }
    let blocks0 = blocks_of(&run.log, "flow", "seam")?;
    let first_corners: Vec<(usize, f64)> = match stage_seam.first() {
        Some(&(k, _, _)) => stage_seam.iter().filter(|s| s.0 == k).map(|s| (s.1, s.2)).collect(),
        None => blocks0.first().map(|b| b.seam.clone()).unwrap_or_default(),
    };
    let dimer_id = first_corners
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|c| c.0)
        .ok_or_else(|| TrimerError::Parse { what: "chimera flow: no mirror-corner vertices reported".into(), log_tail: log_tail(&run.log, 20) })?;
    let n_stages = stage_seam.iter().map(|s| s.0).max().unwrap_or(0);
    let stage_seam_y: Vec<f64> = (1..=n_stages)
        .map(|k| stage_seam.iter().find(|s| s.0 == k && s.1 == dimer_id).map(|s| s.2).unwrap_or(f64::NAN))
        .collect();
    let expected0 = set.blocks as usize + set.volume_steps.iter().map(|s| s.1 as usize).sum::<usize>() + chimera_pressure_blocks(scene, set);
    let mut plan = vec![(0u32, blocks0, expected0, FLOW_DUMP)];
    if let Some(nb) = set.l1_blocks {
        plan.push((1, blocks_of(&run.log, "flow1", "seam1")?, nb as usize, L1_DUMP));
    }
    let mut levels = Vec::new();
    for (k, (level, blocks, expected, dump_name)) in plan.into_iter().enumerate() {
        let mut track = Vec::new();
        for (i, b) in blocks.iter().enumerate() {
            let t = track_of(&b.seam, dimer_id, b.flow.cap_separation, b.flow.leg as usize).ok_or_else(|| TrimerError::Parse {
                what: format!(
                    "chimera flow level {level} block {}: mirror-corner vertices {:?}, expected 3 with the dimer's (id {dimer_id}) among them",
                    i + 1,
                    b.seam
                ),
                log_tail: log_tail(&run.log, 20),
            })?;
            track.push(t);
        }
        let energy: Vec<f64> = blocks.iter().map(|b| b.flow.energy).collect();
        let pressure: Vec<f64> = blocks.iter().map(|b| b.flow.pressure).collect();
        let guard_hits: Vec<usize> = blocks.iter().map(|b| b.flow.guard_hits).collect();
        if track.len() != expected {
            return Err(TrimerError::Parse { what: format!("chimera flow level {level}: {} blocks reported, {expected} run", track.len()), log_tail: log_tail(&run.log, 20) });
        }
        if energy.iter().chain(&pressure).any(|x| !x.is_finite()) {
            return Err(TrimerError::NotConverged { reason: format!("chimera flow level {level}: non-finite energy or pressure (the evolution blew up)") });
        }
        let bead3 = &scene.beads[2];
        let y3 = bead3.center.y - bead3.radius;
        let dump = run.file(dump_name)?;
        let mesh = parse_dump(dump)?;
        let caps_overlap = caps_overlap(&mesh, &model)?;
        // Classified on the last leg only (after a volume step the state moves again).
        let last_leg = track.last().map(|t| t.leg).unwrap_or(0);
        let leg_track: Vec<Track> = track.iter().copied().filter(|t| t.leg == last_leg).collect();
        let outcome = if caps_overlap { ChimeraOutcome::Merged } else { classify(&leg_track, y3) };
        let d = y3 - track.last().map(|t| t.seam_y).unwrap_or(f64::NAN);
        let p_last = *pressure.last().unwrap_or(&f64::NAN);
        crate::evolver::check_geometry(&mesh, scene, level, |c| model.bead_of(c))?;
        let (dimer_volume, gap_volume) = component_volumes(&mesh, &model)?;
        // A fixed-pressure body is dumped without its volume: then the two
        // components' (they equal the body volume to 1e-9 in volume control).
        let volume = mesh.bodies.first().and_then(|b| b.volume).map(|v| 4.0 * v).unwrap_or(dimer_volume + gap_volume);
        let analysis = analyse_level(&model.three, scene.theta0(), p_last, dump)?;
        let mirrors = [Mirror::z0(), Mirror::x0()];
        let gap_map = [(CON_GAP_CAP, model.gap_cap.bead)];
        let gap_edges = reassemble(&contact_edges(&mesh, &gap_map, &scene.beads)?, &mirrors, &scene.beads)?;
        let gap_forces = bead_forces(&gap_edges, &scene.beads, scene.theta0(), p_last);
        let n12 = scene.unit(0, 1);
        let gap_f12 = gap_forces[0].dot(&n12);
        let gap_vw = virtual_work_forces(&mesh, &gap_map, &scene.beads, p_last, &mirrors)?;
        let gap_f12_virtual_work = gap_vw[0].dot(&n12);
        let stability = crate::evolver::stability::parse(&run.log, &probes[k]).map_err(|e| e.to_string()).and_then(|v| v.into_iter().next().ok_or_else(|| "no probe block".to_string()));
        let facets = mesh.facets.len();
        levels.push(ChimeraFlow {
            level,
            split,
            stages: stages.clone(),
            stage_seam_y: stage_seam_y.clone(),
            track,
            energy,
            pressure,
            guard_hits,
            d,
            outcome,
            caps_overlap,
            dimer_volume,
            gap_volume,
            volume,
            analysis,
            gap_f12,
            gap_f12_virtual_work,
            stability,
            facets,
        });
    }
    Ok(levels)
}

/// Flow blocks at level 1 in `solve` (8192 facets in the quarter). Measured
/// on the reference scene (s12 = 0.1, V = 0.23, by hand from the level-0
/// dump): E settles to 1e-6 within 4 blocks, the pressure and the dimer's
/// meniscus still creep (the meniscus rises by 1.2e-4 per block after 4,
/// 5e-5 after 18), so over the second half of 20 blocks it moves about
/// 6e-4, inside [`STATIONARY_TOL`]. About 5.5 s CPU per block.
pub(crate) const CHIMERA_L1_BLOCKS: u32 = 20;

/// The chimera reference scene of `fe/` (s12 = 0.1, s13 = s23 = 0,
/// V = 0.23, theta0 = 5 deg, volume control), as (file stem, scene).
pub fn reference_scene() -> Result<(String, Scene)> {
    use crate::scene::Gaps3;
    Ok(("chimera_V0.23_s12_0.1".to_string(), Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.23), Morphology::Chimera)?))
}

/// The settings `solve` uses: the defaults with [`CHIMERA_L1_BLOCKS`] at level 1.
pub(crate) fn solve_settings() -> ChimeraSettings {
    ChimeraSettings { l1_blocks: Some(CHIMERA_L1_BLOCKS), ..ChimeraSettings::default() }
}

/// The job `solve` runs for a chimera scene (the one in `fe/`): two levels.
pub fn solve_job(scene: &Scene, opts: &EvolverOptions) -> Result<EvolverJob> {
    Ok(chimera_job(scene, opts, &solve_settings())?.2)
}

/// `solve` for `--morphology chimera`: [`chimera_levels`] with
/// [`solve_settings`] (level 0: 60 blocks, 2048 facets in the quarter;
/// level 1: [`CHIMERA_L1_BLOCKS`], 8192). `converged` is false (a
/// gradient-flow state, no Newton); `morphology` is what the level-1 surface
/// is ([`ChimeraOutcome::morphology`]). F12, F13, F23 are the level-1
/// virtual-work forces of all caps (the contact-line ones are in the details
/// as `F*_contact`); `F12_gap` is the gap bridge's own contact-line F12.
/// `error_estimate` is the larger raw two-level change of F12 and F13 over
/// the larger force (not an extrapolation); `levels` has both levels.
pub(crate) fn solve(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<Solution> {
    let t0 = Instant::now();
    if let Control::Pressure(_) = scene.control {
        // chimera_levels runs it (pressure_leg), but the check fails: at
        // s12 = 0.1 the fixed-P flow at the volume run's P stalls at V = 0.2294
        // (not 0.23) and ends with pressure-ensemble index 1 (README).
        return Err(TrimerError::invalid("control", "pressure", "the chimera's pressure control is experimental (library: ChimeraSettings::pressure_leg) and does not yet reproduce the volume run; use --volume"));
    }
    let set = solve_settings();
    let mut steps = ChimeraSteps { scene, opts, runner, set: &set, levels: Vec::new() };
    let plan = Plan { max_level: 1, tol: opts.tol, scale: ForceScale::EachPair, min_levels: 1 };
    let out = crate::refine::run(&mut steps, &plan)?;
    Ok(solution(scene, opts, runner, &set, &steps.levels, &out, t0))
}

/// The chimera as a [`LevelSolver`]: one job runs both levels' flows (level
/// 1 continues level 0's in the same job), so there is no next step; the
/// samples are the virtual-work F12 and F13 and the last block's E and P.
/// No level is an equilibrium (no Newton): the verdict is always
/// [`Termination::GradientFlow`].
struct ChimeraSteps<'a> {
    scene: &'a Scene,
    opts: &'a EvolverOptions,
    runner: &'a dyn EvolverRunner,
    set: &'a ChimeraSettings,
    levels: Vec<ChimeraFlow>,
}

impl LevelSolver for ChimeraSteps<'_> {
    type Level = ChimeraFlow;

    fn start(&mut self, _max_level: u32) -> Result<()> {
        self.levels = chimera_levels(self.scene, self.opts, self.set, self.runner)?;
        Ok(())
    }

    fn refine(&mut self, _last: bool) -> Result<bool> {
        Ok(false)
    }

    fn levels(&self) -> &[ChimeraFlow] {
        &self.levels
    }

    fn level(&self, l: &ChimeraFlow) -> u32 {
        l.level
    }

    fn samples(&self, l: &ChimeraFlow) -> Samples {
        Samples {
            f12: l.analysis.vw_pairs.f12,
            f13: Some(l.analysis.vw_pairs.f13.unwrap_or(f64::NAN)),
            f23: None,
            pressure: Some(*l.pressure.last().unwrap_or(&f64::NAN)),
            energy: Some(*l.energy.last().unwrap_or(&f64::NAN)),
            volume: None,
        }
    }

    /// Every level enters the estimates: each is a flow state of its mesh,
    /// none an equilibrium (the verdict says so).
    fn issues(&self, _l: &ChimeraFlow) -> Vec<String> {
        Vec::new()
    }

    fn priors(&self) -> Priors {
        Priors::SECOND_ORDER
    }

    fn verdict(&self) -> Option<Termination> {
        let flow = self.levels.last()?;
        let set = self.set;
        let legs = format!("{} blocks{}", set.blocks, set.volume_steps.iter().map(|(v, n)| format!(", then {n} at V = {v}")).collect::<String>());
        let outcomes: Vec<String> = self.levels.iter().map(|l| format!("level {}: {}", l.level, outcome_text(l.outcome))).collect();
        Some(Termination::GradientFlow {
            level: flow.level,
            flow: format!(
                "chimera gradient flow of {legs}{} (no Newton); {}; {} free vertices on a guard at the end",
                set.l1_blocks.filter(|_| self.levels.len() >= 2).map(|n| format!(" at level 0, {n} at level 1")).unwrap_or_default(),
                outcomes.join(", "),
                flow.guard_hits.last().copied().unwrap_or(0)
            ),
        })
    }
}

fn outcome_text(o: ChimeraOutcome) -> &'static str {
    match o {
        ChimeraOutcome::Chimera => "stationary chimera (dimer and gap bridge, both necks open)",
        ChimeraOutcome::GapDrained => "the gap bridge drained into the dimer",
        ChimeraOutcome::DeCoalesced => "the dimer's neck closed onto bead 3 (de-coalescence into bridges)",
        ChimeraOutcome::Merged => "the dimer and the gap bridge met (coalescence towards a trimer)",
        ChimeraOutcome::Touching => "stationary, both necks open, but the contact lines on bead 2 nearly touch (unresolved)",
        ChimeraOutcome::Moving => "still moving at the end of the flow",
    }
}

/// One level's row of the chimera's `levels`.
fn level_row(l: &ChimeraFlow) -> ChimeraLevel {
    let a = &l.analysis;
    let last = l.track.last();
    ChimeraLevel {
        level: l.level,
        facets: l.facets,
        blocks: l.track.len(),
        energy: l.energy.last().copied(),
        pressure: l.pressure.last().copied(),
        volume: l.volume,
        f12: a.vw_pairs.f12,
        f13: a.vw_pairs.f13,
        f23: a.vw_pairs.f23,
        f12_contact: a.pairs.f12,
        f13_contact: a.pairs.f13,
        f23_contact: a.pairs.f23,
        f12_gap: l.gap_f12,
        f12_gap_virtual_work: l.gap_f12_virtual_work,
        d: l.d,
        volume_dimer: l.dimer_volume,
        volume_gap_bridge: l.gap_volume,
        gap_neck_radius: last.map(|t| t.gap_neck_radius()),
        contact_line_separation_bead2: last.map(|t| t.cap_separation),
        caps_overlap_bead2: l.caps_overlap,
        chimera_outcome: l.outcome,
        morphology: l.outcome.morphology(),
        stable: l.stable(),
        guard_hits: l.guard_hits.last().copied(),
        probe: LevelProbe::from(&l.stability),
    }
}

/// The result record of a chimera run over its levels and the executor's
/// outcome (the last level reported: the estimates of the rule of
/// [`crate::refine`] with no bracket, whose two-level error is the raw
/// difference of the levels).
fn solution(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner, set: &ChimeraSettings, levels: &[ChimeraFlow], out: &Outcome, t0: Instant) -> Solution {
    let flow = levels.last().expect("at least one chimera level");
    let a = &flow.analysis;
    let net: Vector3<f64> = a.forces.iter().sum();
    let scale = a.vw_pairs.f12.abs().max(a.vw_pairs.f13.unwrap_or(0.0).abs()).max(1e-12);
    let two = levels.len() >= 2;
    let est = &out.estimates;
    let err = |e: Option<Estimate>| e.filter(|_| two).map(|e| e.error);
    let (f12_err, f13_err, e_err, p_err) = (err(Some(est.f12)), err(est.f13), err(est.energy), err(est.pressure));
    let error_estimate = if two { out.force_error } else { net.norm() / scale };
    let termination = out.termination.clone();
    let last = flow.track.last();
    // the finest level's probe; `stable` asks every level to be a stable chimera
    // (quarter model: symmetric modes only)
    let stable = levels.iter().all(ChimeraFlow::stable);
    let verdict = flow.stability.as_ref().ok().map(|s| HessianVerdict { stable, stability_symmetric_modes_only: true, ..HessianVerdict::from(s) });
    let details = ChimeraDetails {
        model: MeshModel::Quarter,
        chimera_outcome: flow.outcome,
        chimera_outcomes: levels.iter().map(|l| l.outcome).collect(),
        d: flow.d,
        volume_dimer: flow.dimer_volume,
        volume_gap_bridge: flow.gap_volume,
        gap_neck_radius: last.map(|t| t.gap_neck_radius()),
        contact_line_separation_bead2: last.map(|t| t.cap_separation),
        caps_overlap_bead2: flow.caps_overlap,
        f12_gap: flow.gap_f12,
        f12_gap_virtual_work: flow.gap_f12_virtual_work,
        f12_contact: a.pairs.f12,
        f13_contact: a.pairs.f13,
        f23_contact: a.pairs.f23,
        f12_error: f12_err,
        f13_error: f13_err,
        energy_error: e_err,
        pressure_error: p_err,
        error_kind: if two { ChimeraErrorKind::TwoLevelDifference } else { ChimeraErrorKind::NetForce },
        decomposition_residual: a.pairs.residual,
        net_force: net.norm(),
        start_split: ChimeraStartSplit { pressure: flow.split.pressure, dimer: flow.split.dimer_volume, gap_bridge: flow.split.gap_volume },
        track: flow.track.clone(),
        continuation: flow.stages.clone(),
        continuation_seam_y: flow.stage_seam_y.clone(),
        volume_steps: set.volume_steps.clone(),
        flow_energy: flow.energy.clone(),
        guard_hits: flow.guard_hits.clone(),
        stability: StabilityDetails { verdict, stability_error: flow.stability.as_ref().err().cloned(), ..Default::default() },
        levels: levels.iter().map(level_row).collect(),
    };
    let mut sol = Solution {
        engine: EngineKind::Evolver,
        morphology: flow.outcome.morphology(),
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: scene.gaps3().map(|g| g.as_array().to_vec()).unwrap_or_default(),
        volume: flow.volume,
        pressure: *flow.pressure.last().unwrap_or(&f64::NAN),
        energy: *flow.energy.last().unwrap_or(&f64::NAN),
        f12: a.vw_pairs.f12,
        f13: a.vw_pairs.f13,
        f23: a.vw_pairs.f23,
        force_vectors: a.vw_forces.iter().map(|f| [f.x, f.y, f.z]).collect(),
        error_estimate,
        errors: if two { out.estimates.error_bars(ForceScale::EachPair) } else { Default::default() },
        converged: false,
        termination,
        refinements: Some(flow.level),
        facets: Some(flow.facets),
        wall_s: 0.0,
        evolver_version: runner.version(),
        provenance: crate::evolver::provenance(runner, opts),
        details: Details::EvolverChimera(Box::new(details)),
        output: crate::solution::Output::with_surface(opts.surface.then(|| a.surface())),
    };
    sol.wall_s = t0.elapsed().as_secs_f64();
    sol
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(seam: f64, top: f64, bottom: f64, sep: f64) -> Track {
        Track { seam_y: seam, gap_top_y: top, gap_bottom_y: bottom, cap_separation: sep, leg: 0 }
    }

    #[test]
    fn classification_of_tracks() {
        let y3 = 0.7;
        let still = vec![t(0.65, 0.25, -0.25, 0.1); 4];
        assert_eq!(classify(&still, y3), ChimeraOutcome::Chimera);
        let moving: Vec<Track> = (0..4).map(|k| t(0.65 - 0.01 * k as f64, 0.25, -0.25, 0.1)).collect();
        assert_eq!(classify(&moving, y3), ChimeraOutcome::Moving);
        assert_eq!(classify(&[t(0.65, 0.25, -0.25, 0.1), t(0.699, 0.25, -0.25, 0.1)], y3), ChimeraOutcome::DeCoalesced);
        assert_eq!(classify(&[t(0.65, 0.001, -0.001, 0.1); 2], y3), ChimeraOutcome::GapDrained);
        // contact lines on bead 2 closer than CONTACT_MERGED: still closing is a
        // merger, stationary is "touching" (unresolved), not a chimera
        assert_eq!(classify(&[t(0.65, 0.25, -0.25, 0.001); 2], y3), ChimeraOutcome::Touching);
        let closing: Vec<Track> = (0..4).map(|k| t(0.65 - 0.01 * k as f64, 0.25, -0.25, 0.001)).collect();
        assert_eq!(classify(&closing, y3), ChimeraOutcome::Merged);
        assert_eq!(classify(&[t(0.25, 0.25, -0.25, 0.1); 2], y3), ChimeraOutcome::Merged);
        assert_eq!(classify(&[], y3), ChimeraOutcome::Moving);
        assert_eq!(ChimeraOutcome::Merged.morphology(), Morphology::Trimer);
    }

    #[test]
    fn track_sorts_the_three_mirror_vertices() {
        let tr = track_of(&[(7, 0.2), (3, 0.6), (9, -0.2)], 3, 0.3, 0).unwrap();
        assert_eq!((tr.seam_y, tr.gap_top_y, tr.gap_bottom_y), (0.6, 0.2, -0.2));
        assert!((tr.gap_neck_radius() - 0.2).abs() < 1e-15);
        // the dimer's meniscus below the gap neck's top (it ran into the gap bridge)
        let tr = track_of(&[(7, 0.28), (3, -0.12), (9, -0.28)], 3, 0.3, 0).unwrap();
        assert_eq!((tr.seam_y, tr.gap_top_y, tr.gap_bottom_y), (-0.12, 0.28, -0.28));
        assert_eq!(classify(&[tr; 2], 0.7), ChimeraOutcome::Merged);
        assert!(track_of(&[(3, 0.1)], 3, 0.3, 0).is_none());
        assert!(track_of(&[(7, 0.2), (4, 0.6), (9, -0.2)], 3, 0.3, 0).is_none());
    }
}
