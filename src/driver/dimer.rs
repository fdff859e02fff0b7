//! Evolver engine for the dimer (two bridges at the contacts 13 and 23,
//! coalesced next to bead 3, throat empty): the continuation from 20 deg of
//! [`super::three`], then a gradient flow with the seam crossing tracked,
//! classified as stationary, pop-out or snap-in, and probed with
//! `crate::stability`; `solve` continues the flow on a once-refined mesh
//! (level 1), probes both levels and estimates the error from the two.
//! It returns a gradient-flow state (`converged: false`) because Newton does
//! not converge on the dimer: the neck's contact line on bead 3 near the
//! mirror x = 0 recedes under Newton by more than the distance to the first
//! row of free vertices, folding the 5-degree wedge there ([`NewtonProbe`]
//! records this on every solve). Also owns the dimer's `fe/` job
//! ([`reference_scene`], [`solve_job`]).

use std::time::Instant;

use nalgebra::Vector3;
use serde::Serialize;

use super::EvolverOptions;
use super::bridge::estimate;
use super::three::{LevelAnalysis, ThreeSettings, analyse_level, build_job, job_timeout, stage_records};
use crate::datafile::three::ThreeModel;
use crate::dump::parse_results;
use crate::error::{Result, TrimerError};
use crate::runner::{EvolverJob, EvolverRunner};
use crate::scene::{Control, Morphology, Scene};
use crate::solution::{EngineKind, Solution, Termination};

/// How a dimer evolved under gradient descent after its continuation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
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

const DIMER_DUMP: &str = "dimer_flow.dmp";
const DIMER_DUMP_L1: &str = "dimer_L1.dmp";
/// Relaxation blocks of the dimer flow at level 0 (measured: at V = 0.13 the
/// neck leaves the guards after about 50).
pub const DIMER_SOLVE_BLOCKS: u32 = 50;
/// Relaxation blocks at level 1 (6144 facets) in `solve` (measured at
/// V = 0.13: E settles to about 1e-5 and no free vertex rests on a guard
/// after about 12; the neck's contact line on bead 3 still creeps, by about
/// 2e-4 in z per block at 16, 1.3e-4 at 24).
pub const DIMER_L1_BLOCKS: u32 = 16;

/// Largest seam movement over the second half of a flow that counts as stationary.
pub const DIMER_STATIONARY_TOL: f64 = 2e-3;
/// Seam distance from bead 3 below which the dimer's neck counts as closed.
pub const DIMER_NECK_CLOSED: f64 = 2e-3;
/// Contact-line vertices on bead 3 closer than this to the mirror x = 0 are
/// the neck's contact line (held fixed in the Newton diagnostic).
pub const DIMER_NECK_HALF_WIDTH: f64 = 0.1;

/// One level of a dimer flow: blocks of (10 x (g, u, V) + g) at fixed V and
/// theta0 with the one-sided guards on, then a stability probe (surface
/// normal, L2 metric) of the state with the guards released.
#[derive(Clone, Debug)]
pub struct DimerLevel {
    pub level: u32,
    /// Seam crossing (interface on x = 0, z = 0) y after every block.
    pub seam_y: Vec<f64>,
    /// Distance of the last seam crossing from bead 3's surface (the paper's d).
    pub d: f64,
    /// Whole-surface energy and pressure after every block.
    pub energy: Vec<f64>,
    pub pressure: Vec<f64>,
    /// Free vertices resting on a guard after every block.
    pub guard_hits: Vec<usize>,
    /// Height z of the neck's contact line on bead 3 in the mirror x = 0
    /// after every block (level 1 only; empty at level 0).
    pub neck_z: Vec<f64>,
    pub outcome: DimerOutcome,
    /// The probe of the level's final state (quarter-symmetric modes only), or why it failed.
    pub stability: std::result::Result<crate::stability::Stability, String>,
    /// Forces and descriptors of the final state (from its dump).
    pub analysis: LevelAnalysis,
    pub facets: usize,
}

impl DimerLevel {
    /// Stationary with an open neck and a Hessian of index 0 (for the modes the
    /// quarter model keeps). Not a converged state: guards may still be touched.
    pub fn stable(&self) -> bool {
        self.outcome == DimerOutcome::Stationary && self.stability.as_ref().is_ok_and(|s| s.stable)
    }
}

/// What Newton does on the finest flow state (guards released), as evidence
/// for why the dimer is reported as a gradient-flow state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NewtonProbe {
    /// Newton (plain `hessian`) with the neck's contact-line vertices on bead
    /// 3 (within [`DIMER_NECK_HALF_WIDTH`] of x = 0) held fixed: total change
    /// of E from the flow state, |dE| of its last step, and its step count.
    pub fixed_neck_de: f64,
    pub fixed_neck_last_de: f64,
    pub fixed_neck_steps: u32,
    /// Then one free `hessian` step (neck released): its change of E (a
    /// positive value means the quadratic model failed), the smallest free
    /// vertex clearance after it (negative: inside a bead), and how far the
    /// neck's contact line in the mirror moved along z.
    pub free_step_de: f64,
    pub free_step_min_clearance: f64,
    pub free_step_neck_dz: f64,
}

impl NewtonProbe {
    /// Newton with the neck held fixed met the step tolerance.
    pub fn fixed_neck_converged(&self, h_tol: f64) -> bool {
        self.fixed_neck_last_de <= h_tol
    }
}

/// Gradient flow of a dimer over one or two levels (see [`DimerLevel`]).
#[derive(Clone, Debug)]
pub struct DimerFlow {
    /// Level 0 (the continuation mesh, 1536 facets in the quarter), then
    /// level 1 (refined once) if asked for.
    pub levels: Vec<DimerLevel>,
    /// Newton diagnostic on the finest level (two-level flows only).
    pub newton: Option<NewtonProbe>,
    pub model: ThreeModel,
}

impl DimerFlow {
    pub fn last(&self) -> &DimerLevel {
        self.levels.last().expect("a dimer flow has at least one level")
    }
    /// The finest level's outcome.
    pub fn outcome(&self) -> DimerOutcome {
        self.last().outcome
    }
    /// Every level stationary with an open neck and of index 0.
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
    use crate::datafile::three::{con_guard, con_sphere};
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

/// The generated dimer job (deterministic): the continuation of
/// [`super::three::build_job`] followed by the dimer's relaxation, printing
/// `TRIMER` result lines: the level-0 flow of `blocks` blocks and its dump;
/// with `l1_blocks`, the level-0 probe, one refinement and `l1_blocks` more
/// blocks, its dump; then the stability probe of the last level (guards
/// released) and, for two levels, the Newton diagnostic ([`NewtonProbe`]).
/// With `l1_blocks = None` the script is the level-0 flow recorded for the
/// window tests. `solve_job` is what `fe/dimer_*.fe`/`.cmd` hold.
pub fn flow_job(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, blocks: u32, l1_blocks: Option<u32>) -> Result<(ThreeModel, EvolverJob, Vec<crate::stability::Probe>)> {
    use crate::datafile::three::{CON_PLANE_X, con_sphere};
    use crate::stability::{NormalField, Probe, script_fragment};
    if scene.morphology != Morphology::Dimer || !matches!(scene.control, Control::Volume(_)) || !scene.mirror_x() || opts.full {
        return Err(TrimerError::invalid("scene", scene.morphology, "a volume-controlled dimer with s13 = s23 (quarter model) for the dimer flow"));
    }
    let set = ThreeSettings { levels: 0, eigen: false, ..set.clone() };
    let job = build_job(scene, opts, &set)?;
    // The generated script's levels start at the line `level := 0; ...`;
    // the flow replaces them.
    let cut = job.script.find("\nlevel := 0;").ok_or_else(|| TrimerError::NoSolution("dimer flow: no level section in the generated script".into()))?;
    let probe = Probe::new(scene.control, NormalField::Surface, true);
    let mut cmd = job.script[..=cut].to_string();
    cmd.push_str(&format!(
        "kk := 0;\nprocedure seam_out() {{ foreach vertex vv where on_constraint 1 and on_constraint 2 do printf \"TRIMER seam %.17g\\n\", vv.y; }}\n\
for (kk := 0; kk < {blocks}; kk++) {{ relax(10); checks(); printf \"TRIMER flow %.17g %.17g %.17g %d\\n\", images*total_energy, body[1].pressure, minclear, ghits; seam_out(); }};\n\
dump \"{DIMER_DUMP}\";\n"
    ));
    let mut probes = Vec::new();
    let neck = format!("on_constraint {} and on_constraint {CON_PLANE_X}", con_sphere(2));
    if let Some(b1) = l1_blocks {
        let p0 = Probe { prefix: "L0_".into(), ..probe.clone() };
        cmd.push_str(&guard_commands(false));
        cmd.push_str(&script_fragment(&p0)?);
        probes.push(p0);
        cmd.push_str(&guard_commands(true));
        cmd.push_str(&format!(
            "neckz := 0; neckz0 := 0;\nprocedure level1_out() {{ foreach vertex vv where on_constraint 1 and on_constraint 2 do printf \"TRIMER seam1 %.17g\\n\", vv.y; foreach vertex vv where {neck} do printf \"TRIMER neck1 %.17g\\n\", vv.z; }}\n\
r;\nlevel := 1;\n\
for (kk := 0; kk < {b1}; kk++) {{ relax(10); checks(); printf \"TRIMER flow1 %.17g %.17g %.17g %d\\n\", images*total_energy, body[1].pressure, minclear, ghits; level1_out(); }};\n\
dump \"{DIMER_DUMP_L1}\";\n"
        ));
    }
    cmd.push_str(&guard_commands(false));
    cmd.push_str(&script_fragment(&probe)?);
    probes.push(probe);
    if l1_blocks.is_some() {
        let held = format!("on_constraint {} and x < {}", con_sphere(2), crate::template::fmt_num(DIMER_NECK_HALF_WIDTH));
        cmd.push_str(&format!(
            "// Newton diagnostic: the neck's contact line held, then released for one step.\n\
e_level := total_energy;\nfix vertices where {held};\n\
hsteps := 0; hde := 1e30;\n\
while (hsteps < max_hessian) and (hde > h_tol) do {{ e_prev := total_energy; hessian; hde := abs(total_energy - e_prev); hsteps := hsteps + 1; }};\n\
printf \"TRIMER newton_fixed_neck %.17g %.17g %d\\n\", images*(total_energy - e_level), images*hde, hsteps;\n\
unfix vertices where {held};\n\
foreach vertex vv where {neck} do neckz0 := vv.z;\n\
e_prev := total_energy; hessian; checks();\n\
foreach vertex vv where {neck} do neckz := vv.z;\n\
printf \"TRIMER newton_free %.17g %.17g %.17g\\n\", images*(total_energy - e_prev), minclear, neckz - neckz0;\n"
        ));
    }
    cmd.push_str("printf \"TRIMER done 1\\n\";\nquit 0\n");
    let mut outputs = vec![DIMER_DUMP.to_string()];
    if l1_blocks.is_some() {
        outputs.push(DIMER_DUMP_L1.to_string());
    }
    let ej = EvolverJob { name: if l1_blocks.is_some() { "dimer_solve".into() } else { "dimer_flow".into() }, datafile: job.datafile, script: cmd, outputs, timeout: job_timeout(opts) };
    Ok((job.model, ej, probes))
}

/// The job `solve` runs for a dimer scene (the one in `fe/`): two levels.
pub fn solve_job(scene: &Scene, opts: &EvolverOptions) -> Result<EvolverJob> {
    Ok(flow_job(scene, opts, &ThreeSettings::for_scene(scene), DIMER_SOLVE_BLOCKS, Some(DIMER_L1_BLOCKS))?.1)
}

fn classify_flow(scene: &Scene, seam_y: &[f64]) -> (f64, DimerOutcome) {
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
/// blocks at level 0 and, with `l1_blocks`, `l1_blocks` more after one
/// refinement (see [`flow_job`]). Quarter model (s13 = s23), volume control only.
pub fn dimer_flow(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, blocks: u32, l1_blocks: Option<u32>, runner: &dyn EvolverRunner) -> Result<DimerFlow> {
    use crate::stability::parse;
    let (model, ej, probes) = flow_job(scene, opts, set, blocks, l1_blocks)?;
    let run = runner.run(&ej)?;
    let res = parse_results(&run.log)?;
    let stages = stage_records(&res);
    if res.series("fail").next().is_some() {
        return Err(TrimerError::NotConverged { reason: format!("dimer continuation failed its geometry checks; stages: {stages:?}") });
    }
    let mut levels = Vec::new();
    let plan: Vec<(u32, u32, &str, &str, &str)> =
        std::iter::once((0, blocks, "seam", "flow", DIMER_DUMP)).chain(l1_blocks.map(|b| (1, b, "seam1", "flow1", DIMER_DUMP_L1))).collect();
    for (k, (level, nb, seam_key, flow_key, dump)) in plan.into_iter().enumerate() {
        let seam_y: Vec<f64> = res.series(seam_key).filter_map(|v| v.first().copied()).collect();
        let flow: Vec<&[f64]> = res.series(flow_key).collect();
        if seam_y.len() != nb as usize || flow.len() != nb as usize || nb < 2 {
            return Err(TrimerError::Parse {
                what: format!("dimer flow level {level}: {} seam and {} flow lines for {nb} blocks", seam_y.len(), flow.len()),
                log_tail: crate::error::log_tail(&run.log, 20),
            });
        }
        let (d, outcome) = classify_flow(scene, &seam_y);
        let stability = parse(&run.log, &probes[k]).map_err(|e| e.to_string()).and_then(|v| v.into_iter().next().ok_or_else(|| "no probe block".to_string()));
        let p_last = flow.last().map(|v| v[1]).unwrap_or(f64::NAN);
        let analysis = analyse_level(&model, scene.theta0(), p_last, run.file(dump)?)?;
        levels.push(DimerLevel {
            level,
            facets: analysis.facets,
            analysis,
            seam_y,
            d,
            energy: flow.iter().map(|v| v[0]).collect(),
            pressure: flow.iter().map(|v| v[1]).collect(),
            guard_hits: flow.iter().map(|v| v.get(3).copied().unwrap_or(0.0) as usize).collect(),
            neck_z: if level == 1 { res.series("neck1").filter_map(|v| v.first().copied()).collect() } else { Vec::new() },
            outcome,
            stability,
        });
    }
    let newton = if l1_blocks.is_some() {
        let f = res.get_all("newton_fixed_neck")?;
        let g = res.get_all("newton_free")?;
        if f.len() < 3 || g.len() < 3 {
            return Err(TrimerError::Parse { what: "dimer Newton diagnostic: short `newton_*` lines".into(), log_tail: crate::error::log_tail(&run.log, 20) });
        }
        Some(NewtonProbe {
            fixed_neck_de: f[0],
            fixed_neck_last_de: f[1],
            fixed_neck_steps: f[2] as u32,
            free_step_de: g[0],
            free_step_min_clearance: g[1],
            free_step_neck_dz: g[2],
        })
    } else {
        None
    };
    Ok(DimerFlow { levels, newton, model })
}

/// `solve` for a dimer: the continuation, then the gradient flow of
/// [`dimer_flow`] with [`DIMER_SOLVE_BLOCKS`] blocks at level 0 (1536 facets
/// in the quarter) and [`DIMER_L1_BLOCKS`] at level 1 (6144). Newton does not
/// converge on the dimer (the neck's contact line on bead 3; see
/// [`NewtonProbe`]), so the result is a gradient-flow state: `converged` is
/// false and `termination` says what the flow did. Forces (virtual work) and
/// energy are the level-1 values, `error_estimate` the larger relative
/// change of F13 and F12 between the levels (scaled by F13). `stable` is the
/// probes' verdict at both levels for quarter-symmetric modes. The morphology
/// is `dimer` only when both levels were stationary with an open neck, else
/// `other` (pop-out or snap-in).
pub fn solve(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner, t0: Instant) -> Result<Solution> {
    let set = ThreeSettings::for_scene(scene);
    let flow = dimer_flow(scene, opts, &set, DIMER_SOLVE_BLOCKS, Some(DIMER_L1_BLOCKS), runner)?;
    let last = flow.last();
    let a = &last.analysis;
    let net: Vector3<f64> = a.forces.iter().sum();
    let est = |f: &dyn Fn(&DimerLevel) -> f64| estimate(&flow.levels.iter().map(f).collect::<Vec<_>>());
    let f12 = est(&|l| l.analysis.vw_pairs.f12);
    let f13 = est(&|l| l.analysis.vw_pairs.f13.unwrap_or(f64::NAN));
    let f23 = est(&|l| l.analysis.vw_pairs.f23.unwrap_or(f64::NAN));
    let e = est(&|l| *l.energy.last().unwrap_or(&f64::NAN));
    let scale = f13.value.abs().max(f12.value.abs()).max(1e-12);
    let error_estimate = f12.error.max(f13.error).max(f23.error) / scale;
    let what = |o: DimerOutcome| match o {
        DimerOutcome::Stationary => "stationary with an open neck",
        DimerOutcome::PopOut => "the neck closed onto bead 3 (pop-out: the dimer decays)",
        DimerOutcome::SnapIn => "the throat meniscus ran past the line of centres 12 (snap-in: the dimer decays)",
        DimerOutcome::Moving => "still moving at the end of the flow",
    };
    let stationary = flow.levels.iter().all(|l| l.outcome == DimerOutcome::Stationary);
    let outcomes: Vec<String> = flow.levels.iter().map(|l| format!("level {}: {}", l.level, what(l.outcome))).collect();
    let termination = Termination::Other(format!(
        "dimer gradient flow of {DIMER_SOLVE_BLOCKS} + {DIMER_L1_BLOCKS} blocks over two levels (Newton does not converge at the neck's contact line on bead 3); {}; {} free vertices on a guard at the end",
        outcomes.join(", "),
        last.guard_hits.last().copied().unwrap_or(0)
    ));
    let pressure = *last.pressure.last().unwrap_or(&f64::NAN);
    let Control::Volume(volume) = scene.control else { unreachable!("dimer_flow checked volume control") };
    let st = last.stability.as_ref().ok();
    let sol = Solution {
        engine: EngineKind::Evolver,
        morphology: if stationary { Morphology::Dimer } else { Morphology::Other },
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: scene.gaps3().map(|g| g.as_array().to_vec()).unwrap_or_default(),
        volume,
        pressure,
        energy: e.last,
        f12: f12.last,
        f13: Some(f13.last),
        f23: Some(f23.last),
        force_vectors: a.vw_forces.iter().map(|f| [f.x, f.y, f.z]).collect(),
        error_estimate,
        converged: false,
        termination,
        refinements: Some(last.level),
        facets: Some(last.facets),
        wall_s: 0.0,
        evolver_version: runner.version(),
        provenance: super::provenance(runner, opts),
        details: Default::default(),
    };
    let levels_json: Vec<serde_json::Value> = flow
        .levels
        .iter()
        .map(|l| {
            let st = l.stability.as_ref().ok();
            serde_json::json!({
                "level": l.level, "facets": l.facets, "blocks": l.seam_y.len(),
                "energy": l.energy.last(), "pressure": l.pressure.last(),
                "F12": l.analysis.vw_pairs.f12, "F13": l.analysis.vw_pairs.f13, "F23": l.analysis.vw_pairs.f23,
                "F12_contact": l.analysis.pairs.f12, "F13_contact": l.analysis.pairs.f13,
                "decomposition_residual": l.analysis.vw_pairs.residual,
                "d": l.d, "seam_y": l.seam_y, "flow_energy": l.energy, "guard_hits": l.guard_hits, "neck_z": l.neck_z,
                "dimer_outcome": l.outcome, "stable": l.stable(),
                "hessian_index": st.map(|s| s.index), "lowest_eigenvalue": st.map(|s| s.lowest_eigenvalue), "eigenvalues": st.map(|s| s.eigenvalues.clone()),
                "stability_error": l.stability.as_ref().err(),
            })
        })
        .collect();
    let mut sol = sol
        .with_detail("model", flow.model.kind)
        .with_detail("dimer_outcome", last.outcome)
        .with_detail("d", last.d)
        .with_detail("seam_y", &last.seam_y)
        .with_detail("flow_energy", &last.energy)
        .with_detail("guard_hits", &last.guard_hits)
        .with_detail("neck_z", &last.neck_z)
        .with_detail("F12_contact", a.pairs.f12)
        .with_detail("F13_contact", a.pairs.f13)
        .with_detail("F12_error", f12.error)
        .with_detail("F13_error", f13.error)
        .with_detail("energy_error", e.error)
        .with_detail("net_force", net.norm())
        .with_detail("stable", flow.stable())
        .with_detail("stability_symmetric_modes_only", true)
        .with_detail("lowest_eigenvalue", st.map(|s| s.lowest_eigenvalue))
        .with_detail("hessian_index", st.map(|s| s.index))
        .with_detail("eigenvalues", st.map(|s| s.eigenvalues.clone()))
        .with_detail("levels", levels_json)
        .with_detail("newton", flow.newton);
    if let Err(e) = &last.stability {
        sol = sol.with_detail("stability_error", e);
    }
    sol.wall_s = t0.elapsed().as_secs_f64();
    Ok(sol)
}
