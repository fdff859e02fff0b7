//! Datafile and script for the chimera (paper III.A): a dimer (bridges 13
//! and 23 coalesced next to bead 3, throat empty) next to a separate
//! pendular bridge across the gap 12, in the quarter model (s13 = s23 = 0,
//! mirror planes z = 0 and x = 0).
//!
//! Owns: the chimera model (the dimer's [`ThreeModel`] plus one more cap),
//! the start surface (the dimer start of [`crate::evolver::trimer::datafile::trimer_start`] and
//! the two-bead toroidal patch [`crate::evolver::bridge::datafile::toroid_patch`] across the 12
//! gap, merged into one [`StartMesh`]), the start split of the volume (the
//! exact engine at one common pressure), the start checks, and the flow
//! script (the dimer's continuation from [`crate::evolver::trimer::datafile::script_parts`], then the
//! gradient-flow blocks of `templates/chimera_flow.cmd`).
//!
//! All facets are one evolver body: with a target volume its multiplier is the
//! common pressure of the two components, which exchange liquid.
//!
//! Constraints: 1 = plane z = 0, 2 = plane x = 0, 4 = bead 2's dimer cap (pole
//! towards bead 3), 5 = bead 3's cap (pole towards the throat centre), as in
//! the dimer; [`CON_GAP_CAP`] = 3 is bead 2's gap-bridge cap, pole towards
//! bead 1. (In the quarter model bead 1 carries no modelled cap, so the
//! dimer's numbering leaves 3 unused; taking it keeps the gap cap inside
//! `datafile::three`'s sphere range 3..6, so its contact vertices get no
//! one-sided guards.) Bead 1's caps are the x = 0 mirror images.

use nalgebra::{Point3, Vector3};

use crate::evolver::bridge::datafile::{PatchSpec, Placement, Toroid, toroid_patch};
use crate::evolver::trimer::datafile::{
    CON_PLANE_X, CON_PLANE_Z, Cap, DatafileSpec, ModelKind, ScriptSpec, StartMesh, StartVertex, ThreeModel, TrimerStart, check_start, con_guard,
    continuation, datafile, script_head, stage_lines, trimer_start,
};
use crate::evolver::bridges::datafile::cap_content;
use crate::evolver::surface::SurfaceBuilder;
use crate::axisym::{Branch, solve_bridge};
use crate::error::{Result, TrimerError};
use crate::scene::{Control, Morphology, Scene};
use crate::evolver::template::{Values, fill, fmt_num};
use crate::evolver::protocol::{ChimeraFlowLine, ChimeraSeamLine, Record, StageSeamLine};

const FLOW_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/chimera/chimera_flow.cmd"));

/// Evolver constraint of bead 2's (index 1) gap-bridge cap.
pub const CON_GAP_CAP: usize = 3;
/// Evolver constraint of bead 2's dimer cap (the dimer's numbering; bead
/// 3's cap is constraint 5).
pub(crate) const CON_DIMER_CAP2: usize = 4;
/// Name of the dump written at the end of the flow.
pub(crate) const FLOW_DUMP: &str = "chimera_flow.dmp";
/// Name of the dump written at the end of the level-1 flow (two-level jobs).
pub(crate) const L1_DUMP: &str = "chimera_L1.dmp";

/// The chimera's quarter model.
#[derive(Clone, Debug, PartialEq)]
pub struct ChimeraModel {
    /// The dimer's model with the gap cap appended to `caps` (what the
    /// datafile and scripts are generated from).
    pub(crate) three: ThreeModel,
    /// The dimer's model alone (its start surface and start check).
    pub(crate) dimer: ThreeModel,
    /// Bead 2's gap-bridge cap.
    pub(crate) gap_cap: Cap,
}

impl ChimeraModel {
    /// Quarter model of a chimera scene: three beads, s12 > 0, s13 = s23 = 0.
    pub fn new(scene: &Scene) -> Result<ChimeraModel> {
        let g = scene.gaps3().ok_or_else(|| TrimerError::invalid("beads", scene.beads.len(), "the chimera needs three beads"))?;
        if scene.morphology != Morphology::Chimera {
            return Err(TrimerError::invalid("morphology", scene.morphology, "chimera"));
        }
        if g.s12 <= 0.0 || g.s13.abs() > 1e-12 || g.s23.abs() > 1e-12 {
            return Err(TrimerError::invalid(
                "gaps",
                format!("{},{},{}", g.s12, g.s13, g.s23),
                "the chimera model needs s12 > 0 (room for the gap bridge) and s13 = s23 = 0 (quarter model)",
            ));
        }
        let mut dscene = scene.clone();
        dscene.morphology = Morphology::Dimer;
        let dimer = ThreeModel::new(&dscene, ModelKind::Quarter)?;
        let gap_cap = Cap { bead: 1, pole: -scene.unit(0, 1), constraint: CON_GAP_CAP };
        let mut three = dimer.clone();
        three.caps.push(gap_cap);
        Ok(ChimeraModel { three, dimer, gap_cap })
    }

    /// The bead a sphere constraint belongs to (None for planes and guards).
    pub(crate) fn bead_of(&self, constraint: usize) -> Option<usize> {
        self.three.caps.iter().find(|c| c.constraint == constraint).map(|c| c.bead)
    }
}

/// Settings of the chimera start and flow.
#[derive(Clone, Debug, PartialEq)]
pub struct ChimeraSettings {
    /// The dimer part of the start (caps of beads 2 and 3, throat meniscus).
    pub start: TrimerStart,
    /// Contact angle (degrees) of the start surface and the first stage (the
    /// dimer's 20 deg: from 50 its throat meniscus runs into the throat).
    pub theta_start_deg: f64,
    /// Continuation stages down to theta0.
    pub stages: usize,
    /// Relaxation blocks per continuation stage.
    pub stage_blocks: u32,
    /// Refinements of the start mesh before the continuation.
    pub pre_refine: u32,
    /// Azimuthal intervals per quarter turn of the gap bridge's start patch.
    pub n_phi: usize,
    /// Whole volume of the gap bridge's start toroid; None: the exact
    /// engine's bridge at the common pressure of [`start_split`].
    pub gap_volume: Option<f64>,
    /// Gradient-flow blocks after the continuation (each 10 x (g, u, V) + g).
    pub blocks: u32,
    /// Volume steps after the first flow: (whole-surface V, blocks) legs,
    /// each setting the body's target to V and flowing (the decay of a
    /// chimera on a volume change). Empty: the scene's V only.
    pub volume_steps: Vec<(f64, u32)>,
    /// Smallest start separation (angle, radians, seen from bead 2's centre)
    /// of the two contact lines on bead 2; the gap toroid's start filling
    /// angle is capped to keep it.
    pub min_cap_separation: f64,
    /// Second level: after the level-0 flow, its dump and probe, refine once
    /// and flow this many more blocks at the last leg's V, then dump
    /// ([`L1_DUMP`]) and probe again. None: level 0 only.
    pub l1_blocks: Option<u32>,
    /// Pressure control: after the volume legs, the body switched from its
    /// target volume to the fixed pressure P for this many blocks, (P,
    /// blocks); the level-1 flow then runs at that P too. None: volume control.
    pub pressure_leg: Option<(f64, u32)>,
    /// Pressure-controlled scenes: the whole-surface volume of the volume run
    /// before the switch to fixed P. None: the exact split's volume at P
    /// ([`split_at_pressure`]; at s12 = 0.1, P = -3.4405 that is 0.2242
    /// where the volume run at 0.23 reported P = -3.4405).
    pub pressure_start_volume: Option<f64>,
}

impl Default for ChimeraSettings {
    fn default() -> Self {
        ChimeraSettings {
            // The dimer's start (ThreeSettings::for_scene for a dimer).
            start: TrimerStart { alpha: 40f64.to_radians(), alpha_top: 20f64.to_radians(), nu: 8, nv: 6, margin: 0.03, dimer_d: 0.1 },
            theta_start_deg: 20.0,
            stages: 10,
            stage_blocks: 8,
            pre_refine: 2,
            n_phi: 4,
            gap_volume: None,
            blocks: 60,
            volume_steps: Vec::new(),
            min_cap_separation: 2f64.to_radians(),
            l1_blocks: None,
            pressure_leg: None,
            pressure_start_volume: None,
        }
    }
}

/// The start split of the total volume between the dimer and the gap bridge,
/// from the exact engine: the dimer taken as two touching-bead bridges
/// (13 and 23, s = 0) and the gap bridge across s12, all at one pressure P,
/// with 2 V_bridge(0, P) + V_gap(s12, P) = V (bisection in P).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StartSplit {
    pub(crate) pressure: f64,
    /// Whole dimer volume (both bridges).
    pub(crate) dimer_volume: f64,
    /// Whole gap-bridge volume.
    pub(crate) gap_volume: f64,
}

/// See [`StartSplit`]. Errors when no common pressure gives a gap bridge (the
/// gap is too wide for the liquid).
pub(crate) fn start_split(s12: f64, theta0_rad: f64, volume: f64) -> Result<StartSplit> {
    let at = |p: f64| -> Option<(f64, f64)> {
        let d = solve_bridge(0.0, theta0_rad, Control::Pressure(p), Branch::Stable).ok()?.volume;
        let g = solve_bridge(s12, theta0_rad, Control::Pressure(p), Branch::Stable).ok()?.volume;
        Some((2.0 * d, g))
    };
    // Volumes grow with P on the stable branch; find a bracket from P = -1 down.
    let mut hi = -1.0;
    let total = |p: f64| at(p).map(|(d, g)| d + g);
    match total(hi) {
        Some(t) if t > volume => {}
        _ => return Err(TrimerError::NoSolution(format!("chimera start: V = {volume} is too large for a dimer plus gap bridge at P > -1"))),
    }
    let mut lo = hi;
    let mut found = false;
    for _ in 0..80 {
        lo *= 1.2;
        match total(lo) {
            Some(t) if t < volume => {
                found = true;
                break;
            }
            Some(_) => hi = lo,
            None => break,
        }
    }
    if !found {
        return Err(TrimerError::NoSolution(format!(
            "chimera start: no common pressure puts V = {volume} into a dimer and a gap bridge across s12 = {s12} (the gap bridge ruptures first, below P = {lo:.4})"
        )));
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        match total(mid) {
            Some(t) if t < volume => lo = mid,
            Some(_) => hi = mid,
            None => lo = mid,
        }
    }
    let p = 0.5 * (lo + hi);
    let (d, g) = at(p).ok_or_else(|| TrimerError::NoSolution(format!("chimera start: no bridge at P = {p}")))?;
    Ok(StartSplit { pressure: p, dimer_volume: d, gap_volume: g })
}

/// The split at a given common pressure P (pressure control): the same
/// exact-engine bridges as [`start_split`], their volumes at P; the chimera
/// starts at their sum in volume control and is switched to fixed P after
/// its first flow (`ChimeraSettings::pressure_leg`).
pub(crate) fn split_at_pressure(s12: f64, theta0_rad: f64, p: f64) -> Result<StartSplit> {
    if !(p.is_finite() && p < 0.0) {
        return Err(TrimerError::invalid("pressure", p, "a finite negative pressure (the chimera's bridges are concave)"));
    }
    let d = solve_bridge(0.0, theta0_rad, Control::Pressure(p), Branch::Stable)?.volume;
    let g = solve_bridge(s12, theta0_rad, Control::Pressure(p), Branch::Stable)?.volume;
    Ok(StartSplit { pressure: p, dimer_volume: 2.0 * d, gap_volume: g })
}

/// The start surface with its independent checks.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ChimeraStart {
    pub(crate) mesh: StartMesh,
    pub(crate) split: StartSplit,
    /// The gap bridge's start toroid (at the start contact angle).
    pub(crate) toroid: Toroid,
    /// Volume of the modelled dimer part (quadrature route of `check_start`).
    pub(crate) dimer_volume_part: f64,
    /// Volume of the modelled quarter of the gap bridge: facets plus the cap
    /// line integrals evolver uses.
    pub(crate) gap_volume_part: f64,
    /// Smallest angle (radians, from bead 2's centre) between the two
    /// contact lines on bead 2: the room the dimer's start cap leaves minus
    /// the gap toroid's filling angle.
    pub(crate) cap_separation: f64,
    /// Smallest clearance of a free vertex from a bead.
    pub(crate) min_clearance: f64,
}

/// Builds and checks the chimera's start surface.
pub(crate) fn chimera_start(scene: &Scene, model: &ChimeraModel, set: &ChimeraSettings) -> Result<ChimeraStart> {
    let Control::Volume(v) = scene.control else {
        return Err(TrimerError::invalid("control", "pressure", "the chimera runs in volume control"));
    };
    let s12 = scene.gap(0, 1);
    let split = start_split(s12, scene.theta0(), v)?;
    let dimer_mesh = trimer_start(&model.dimer, &set.start)?;
    let ck = check_start(&model.dimer, &dimer_mesh, &set.start);
    if !(ck.min_clearance > 0.0 && ck.max_sphere_error < 1e-9 && ck.volume_part > 0.0) {
        return Err(TrimerError::NoSolution(format!("chimera start: the dimer part failed its checks: {ck:?}")));
    }
    // Room for the gap bridge on bead 2: the smallest angle, seen from bead
    // 2's centre, between the gap pole and the dimer's start contact line
    // (its edges sampled, so a coarse polygon cannot hide a crossing).
    let c2 = scene.beads[1].center;
    let ang = |r: Point3<f64>, pole: Vector3<f64>| (r - c2).normalize().dot(&pole).clamp(-1.0, 1.0).acos();
    let mut room = f64::INFINITY;
    let mut dimer_radius: f64 = 0.0;
    let dimer_pole = model.dimer.cap_of(1).map(|c| c.pole).ok_or_else(|| TrimerError::NoSolution("chimera start: no dimer cap on bead 2".into()))?;
    for (a, b, cs) in &dimer_mesh.edges {
        if !cs.contains(&CON_DIMER_CAP2) {
            continue;
        }
        let (pa, pb) = (dimer_mesh.vertices[*a].pos, dimer_mesh.vertices[*b].pos);
        for k in 0..=16 {
            let q = c2 + ((pa + (pb - pa) * (k as f64 / 16.0)) - c2).normalize();
            room = room.min(ang(q, model.gap_cap.pole));
            dimer_radius = dimer_radius.max(ang(q, dimer_pole));
        }
    }
    if dimer_pole.dot(&model.gap_cap.pole).acos() <= dimer_radius {
        return Err(TrimerError::NoSolution("chimera start: the dimer's start cap on bead 2 covers the gap pole".into()));
    }
    let beta_max = room - set.min_cap_separation;
    if beta_max < 5f64.to_radians() {
        return Err(TrimerError::NoSolution(format!(
            "chimera start: the dimer's start cap on bead 2 leaves {:.1} deg for the gap bridge's contact line (needs 5 deg plus the margin {:.1} deg): narrower dimer start caps",
            room.to_degrees(),
            set.min_cap_separation.to_degrees()
        )));
    }
    // The gap bridge: the + half (bead 2's side, x >= 0) of the toroid, z >= 0,
    // with the exact engine's share of the liquid unless that wets beyond the
    // room (then less: the flow moves liquid in at the common pressure).
    let theta_start = set.theta_start_deg.to_radians();
    let gap_volume = set.gap_volume.unwrap_or(split.gap_volume);
    let toroid = Toroid::for_control(s12, theta_start, Control::Volume(gap_volume))?;
    let toroid = if toroid.beta > beta_max { Toroid::new(s12, theta_start, beta_max) } else { toroid };
    let n_t = PatchSpec::meridian_intervals(&toroid, set.n_phi);
    let spec = PatchSpec {
        n_phi: set.n_phi,
        n_t,
        quarters: 2,
        both_halves: false,
        cap_minus: CON_GAP_CAP,
        cap_plus: CON_GAP_CAP,
        mid_plane: Some(CON_PLANE_X),
        phi_start_plane: Some(CON_PLANE_Z),
        phi_end_plane: Some(CON_PLANE_Z),
    };
    let (c1, c2) = (scene.beads[0].center, scene.beads[1].center);
    let place = Placement { origin: Point3::from((c1.coords + c2.coords) * 0.5), e1: scene.unit(0, 1), e2: Vector3::y() };
    let mut sb = SurfaceBuilder::default();
    toroid_patch(&mut sb, &toroid, 0.5 * (c2 - c1).norm(), &spec, &place);
    let el = sb.elements()?;
    // Gap volume by the formulation's route: facets plus the cap contents of
    // the contact segments (boundary edges on the cap, run as their one facet does).
    let mut gap_vol = 0.0;
    for t in &sb.triangles {
        let [a, b, c] = t.map(|i| sb.vertices[i].0.coords);
        gap_vol += a.dot(&b.cross(&c)) / 6.0;
    }
    let segs: Vec<(Point3<f64>, Point3<f64>)> = el
        .edges
        .iter()
        .filter(|(_, _, cs)| cs.contains(&CON_GAP_CAP))
        .map(|&(a, b, _)| (el.vertices[a].0, el.vertices[b].0))
        .collect();
    gap_vol += cap_content(&segs, c2, model.gap_cap.pole, scene.beads[1].radius);
    // Merge: the toroid's elements after the dimer's.
    let mut mesh = dimer_mesh;
    let (nv, ne) = (mesh.vertices.len(), mesh.edges.len() as i64);
    for (p, cs) in &el.vertices {
        let sphere = cs.contains(&CON_GAP_CAP).then_some(1);
        mesh.vertices.push(StartVertex { pos: *p, sphere, constraints: cs.clone() });
    }
    for (a, b, cs) in &el.edges {
        mesh.edges.push((a + nv, b + nv, cs.clone()));
    }
    for t in &sb.triangles {
        mesh.facets.push(t.map(|k| k + nv));
    }
    for f in &el.facets {
        mesh.facet_edges.push(f.map(|e| e.signum() * (e.abs() + ne)));
    }
    // Checks: every free vertex outside every bead, contact vertices on their
    // sphere, the two contact lines on bead 2 apart.
    let mut min_clearance = f64::INFINITY;
    for sv in &mesh.vertices {
        match sv.sphere {
            Some(b) => {
                let e = ((sv.pos - scene.beads[b].center).norm() - scene.beads[b].radius).abs();
                if e > 1e-9 {
                    return Err(TrimerError::NoSolution(format!("chimera start: contact vertex {:?} is {e:.2e} off bead {}'s sphere", sv.pos, b + 1)));
                }
            }
            None => {
                for b in &scene.beads {
                    min_clearance = min_clearance.min((sv.pos - b.center).norm() - b.radius);
                }
            }
        }
    }
    if min_clearance.is_nan() || min_clearance <= 0.0 {
        return Err(TrimerError::NoSolution(format!("chimera start: a free vertex is inside a bead (clearance {min_clearance:.3e})")));
    }
    let cap_separation = room - toroid.beta;
    Ok(ChimeraStart { mesh, split, toroid, dimer_volume_part: ck.volume_part, gap_volume_part: gap_vol, cap_separation, min_clearance })
}

/// The generated job of a chimera scene.
#[derive(Clone, Debug)]
pub(crate) struct ChimeraFiles {
    pub(crate) start: ChimeraStart,
    pub(crate) datafile: String,
    pub(crate) script: String,
}

/// The `.fe` and `.cmd` of a chimera flow: datafile at the start angle and
/// start volume; script: the dimer's continuation (`datafile::three::script`,
/// theta0 and V moved together over `stages`), then `blocks` relaxation blocks
/// (and the legs of `volume_steps`) that print `TRIMER flow E P minclear ghits
/// sep leg` and one `TRIMER seam id y z` per vertex on both mirror planes,
/// then a dump ([`FLOW_DUMP`]), the guards
/// released, and `probe` (evolver commands of a stability probe) appended.
/// With `set.l1_blocks`, then the guards set again (as the datafile has
/// them), one refinement, that many blocks printing `TRIMER flow1 ...` and
/// `TRIMER seam1 ...`, a dump ([`L1_DUMP`]), the guards released and
/// `probe_l1` (which must print under other keys than `probe`).
pub(crate) fn files(scene: &Scene, model: &ChimeraModel, set: &ChimeraSettings, probe: &str, probe_l1: &str) -> Result<ChimeraFiles> {
    let start = chimera_start(scene, model, set)?;
    let Control::Volume(v) = scene.control else { unreachable!("chimera_start checked volume control") };
    let part = start.dimer_volume_part + start.gap_volume_part;
    let g = scene.gaps3().expect("three beads");
    let spec = DatafileSpec {
        theta0_deg: set.theta_start_deg,
        volume_part: Some(part),
        pressure: None,
        title: format!("chimera: three beads, gaps {},{},{}, theta0 {} deg, V {}, quarter model", fmt_num(g.s12), fmt_num(g.s13), fmt_num(g.s23), fmt_num(scene.theta0_deg), fmt_num(v)),
        guards: true,
    };
    let fe = datafile(&model.three, &start.mesh, &spec)?;
    let sspec = ScriptSpec {
        stages: continuation(set.theta_start_deg, part, scene.theta0_deg, v / 4.0, set.stages),
        levels: 0,
        g_block: 20,
        stage_blocks: set.stage_blocks,
        h_tol: 1e-12,
        max_hessian: 10,
        max_cycles: 3,
        pressure_control: false,
        pressure_target: None,
        pre_refine: set.pre_refine,
        guards: true,
        stability: None,
        level0_cycles: 1,
        pre_newton_blocks: 0,
        volume_steps: None,
        gap_steps: None,
        pressure_steps: None,
    };
    // The three-bead script's head and continuation stages, each stage
    // followed by a seam print; the flow takes the place of the levels.
    let head = script_head(&model.three, &sspec)?;
    let stages = format!("{}\n", stage_lines(&sspec, " stage_seam_out();"));
    let mut release = String::new();
    for el in ["vertex", "edge", "facet"] {
        for i in 0..3 {
            release.push_str(&format!("unset {el} constraint {};\n", con_guard(i)));
        }
    }
    let mut vals = Values::new();
    let mut legs = format!("leg := 0; flow_blocks({});\n", set.blocks);
    for (k, &(vk, nb)) in set.volume_steps.iter().enumerate() {
        if !(vk > 0.0 && vk.is_finite()) || nb == 0 {
            return Err(TrimerError::invalid("volume step", format!("({vk}, {nb})"), "a positive volume and at least one block"));
        }
        legs.push_str(&format!("leg := {}; body[1].target := {}; recalc; flow_blocks({nb});\n", k + 1, fmt_num(vk / 4.0)));
    }
    let level1 = match set.l1_blocks {
        None => String::new(),
        Some(nb) if nb >= 2 => {
            let free: Vec<String> = model.three.caps.iter().map(|c| format!("not on_constraint {}", c.constraint)).collect();
            let free = free.join(" and ");
            let mut s = String::from("// level 1: the guards back on the free elements, one refinement, the flow\n");
            for i in 0..3 {
                let g = con_guard(i);
                s.push_str(&format!("set vertex constraint {g} where {free};\nset edge constraint {g} where {free};\nset facet constraint {g};\n"));
            }
            s.push_str(&format!("recalc;\nr;\nflow1_blocks({nb});\ndump \"{L1_DUMP}\";\n{release}{probe_l1}\n"));
            s
        }
        Some(nb) => return Err(TrimerError::invalid("level-1 flow blocks", nb, "at least 2")),
    };
    if let Some((p, nb)) = set.pressure_leg {
        if !p.is_finite() || nb == 0 {
            return Err(TrimerError::invalid("pressure leg", format!("({p}, {nb})"), "a finite pressure and at least one block"));
        }
        legs.push_str(&format!(
            "leg := {}; unset body[1] target; set body[1] pressure {}; recalc; flow_blocks({nb});\n",
            set.volume_steps.len() + 1,
            fmt_num(p)
        ));
    }
    vals.set("legs", legs)
        .set("level1", level1)
        .set("gap_cap", CON_GAP_CAP.to_string())
        .set("dimer_cap", CON_DIMER_CAP2.to_string())
        .set("dump", FLOW_DUMP)
        .set("release_guards", release)
        .set("stages", stages)
        .set("probe", probe)
        .set("print_seam", ChimeraSeamLine::printf().to_string())
        .set("print_seam1", ChimeraSeamLine::printf().key("seam1").to_string())
        .set("print_stage_seam", StageSeamLine::printf().to_string())
        .set("print_flow", ChimeraFlowLine::printf().to_string())
        .set("print_flow1", ChimeraFlowLine::printf().key("flow1").to_string());
    let flow = fill("chimera_flow.cmd", FLOW_TEMPLATE, &vals)?;
    let script = format!("{head}{flow}");
    Ok(ChimeraFiles { start, datafile: fe, script })
}

/// Whole-surface volumes of the two components of a dumped chimera mesh:
/// each connected piece of facets (facet content, oriented by the body)
/// plus the contents of the caps its contact lines bound; `(dimer, gap)`,
/// quarter model times 4. The gap component is the one bounded by
/// [`CON_GAP_CAP`]. Errors if the mesh is not two pieces as expected.
pub(crate) fn component_volumes(mesh: &crate::mesh::Mesh, model: &ChimeraModel) -> Result<(f64, f64)> {
    use crate::forces::contact_edges;
    let nf = mesh.facets.len();
    // union-find over facets sharing an edge
    let mut parent: Vec<usize> = (0..nf).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let inc = mesh.edge_facets();
    for uses in &inc {
        for w in uses.windows(2) {
            let (a, b) = (find(&mut parent, w[0].0), find(&mut parent, w[1].0));
            parent[a] = b;
        }
    }
    let mut rev: Vec<Option<bool>> = vec![None; nf];
    for b in &mesh.bodies {
        for &(f, r) in &b.facets {
            rev[f].get_or_insert(r);
        }
    }
    // the gap component: the facet next to any gap-cap edge
    let gap_edges = mesh.edges_on_constraint(CON_GAP_CAP);
    let gap_root = gap_edges
        .iter()
        .find_map(|&e| inc[e].first().map(|u| u.0))
        .map(|f| find(&mut parent, f))
        .ok_or_else(|| TrimerError::NoSolution("chimera mesh: the gap bridge has no contact line".into()))?;
    let (mut vd, mut vg) = (0.0, 0.0);
    let mut roots = std::collections::BTreeSet::new();
    for (f, &reversed) in rev.iter().enumerate() {
        let [a, b, c] = mesh.facet_vertices(f).map(|i| mesh.vertices[i].pos.coords);
        let s = if reversed == Some(true) { -1.0 } else { 1.0 };
        let vol = s * a.dot(&b.cross(&c)) / 6.0;
        let r = find(&mut parent, f);
        roots.insert(r);
        if r == gap_root { vg += vol } else { vd += vol }
    }
    if roots.len() != 2 {
        return Err(TrimerError::NoSolution(format!("chimera mesh: {} connected pieces of surface, expected 2", roots.len())));
    }
    for cap in &model.three.caps {
        let edges = contact_edges(mesh, &[(cap.constraint, cap.bead)], &model.three.beads)?;
        let segs: Vec<(Point3<f64>, Point3<f64>)> = edges.iter().map(|e| (e.a, e.b)).collect();
        let bead = &model.three.beads[cap.bead];
        let c = cap_content(&segs, bead.center, cap.pole, bead.radius);
        if cap.constraint == CON_GAP_CAP { vg += c } else { vd += c }
    }
    Ok((4.0 * vd, 4.0 * vg))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Gaps3;

    fn scene(s12: f64, v: f64) -> Scene {
        Scene::three_beads(Gaps3 { s12, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v), Morphology::Chimera).unwrap()
    }

    #[test]
    fn start_split_shares_one_pressure() {
        let sp = start_split(0.1, 5f64.to_radians(), 0.15).unwrap();
        assert!((sp.dimer_volume + sp.gap_volume - 0.15).abs() < 1e-9, "{sp:?}");
        let g = solve_bridge(0.1, 5f64.to_radians(), Control::Pressure(sp.pressure), Branch::Stable).unwrap();
        assert!((g.volume - sp.gap_volume).abs() < 1e-12);
        // a narrower gap at the same pressure holds more: each dimer bridge more than the gap bridge
        assert!(sp.dimer_volume / 2.0 > sp.gap_volume, "{sp:?}");
    }

    #[test]
    fn impossible_starts_are_typed_errors() {
        // s12 = 0.15 and little liquid: the pressure needed ruptures the gap bridge
        assert!(matches!(start_split(0.15, 5f64.to_radians(), 0.02), Err(TrimerError::NoSolution(_))));
        // a gap bridge too fat for the room the dimer's start cap leaves on
        // bead 2: its start filling angle is capped, keeping the margin
        let sc = scene(0.1, 0.15);
        let model = ChimeraModel::new(&sc).unwrap();
        let fat = chimera_start(&sc, &model, &ChimeraSettings { gap_volume: Some(0.3), ..Default::default() }).unwrap();
        assert!((fat.cap_separation - 2f64.to_radians()).abs() < 1e-12, "{}", fat.cap_separation);
        assert!(fat.toroid.volume() < 0.3);
        // dimer start caps that leave no room are a typed error
        let wide = ChimeraSettings { start: TrimerStart { alpha: 56f64.to_radians(), ..ChimeraSettings::default().start }, ..Default::default() };
        match chimera_start(&sc, &model, &wide) {
            Err(TrimerError::NoSolution(m)) => assert!(m.contains("leaves"), "{m}"),
            other => panic!("{:?}", other.map(|s| s.cap_separation)),
        }
        // pressure control is refused
        let sp = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Pressure(-4.0), Morphology::Chimera).unwrap();
        assert!(chimera_start(&sp, &ChimeraModel::new(&sp).unwrap(), &ChimeraSettings::default()).is_err());
    }

    #[test]
    fn start_volume_of_the_gap_patch_approaches_the_toroid() {
        let sc = scene(0.1, 0.15);
        let model = ChimeraModel::new(&sc).unwrap();
        let err = |n_phi| {
            let st = chimera_start(&sc, &model, &ChimeraSettings { n_phi, ..Default::default() }).unwrap();
            (st.gap_volume_part - st.toroid.volume() / 4.0).abs() / (st.toroid.volume() / 4.0)
        };
        let (e2, e16) = (err(2), err(16));
        assert!(e16 < e2 / 10.0 && e16 < 2e-3, "{e2:e} -> {e16:e}");
    }

    #[test]
    fn datafile_has_every_cap_and_one_body() {
        let sc = scene(0.1, 0.15);
        let model = ChimeraModel::new(&sc).unwrap();
        let f = files(&sc, &model, &ChimeraSettings::default(), "", "").unwrap();
        for c in [1, 2, 3, 4, 5] {
            assert!(f.datafile.contains(&format!("constraint {c} ")), "constraint {c}");
        }
        assert_eq!(f.datafile.matches("\nbodies\n").count(), 1);
        assert!(!f.datafile.contains("NaN") && !f.script.contains("NaN"));
        assert!(f.script.contains("stage := 1;") && f.script.contains(FLOW_DUMP));
        // the x = 0 mirror: bead 2's gap pole points at bead 1
        assert_eq!(model.gap_cap.pole, -Vector3::x());
        // refused: touching 12 pair, asymmetric gaps, wrong morphology
        let bad = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.15), Morphology::Chimera).unwrap();
        assert!(ChimeraModel::new(&bad).is_err());
        let bad = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.05, s23: 0.0 }, 5.0, Control::Volume(0.15), Morphology::Chimera).unwrap();
        assert!(ChimeraModel::new(&bad).is_err());
    }
}
