//! Evolver engine for the dimer (two bridges at the contacts 13 and 23,
//! coalesced next to bead 3, throat empty): the continuation from 20 deg of
//! [`super::three`], then a gradient flow with the seam crossing tracked,
//! classified as stationary, pop-out or snap-in, and probed with
//! `crate::stability`. `solve` returns that flow state for
//! `--morphology dimer` because Newton does not converge on the dimer.

use std::time::Instant;

use nalgebra::Vector3;
use serde::Serialize;

use super::EvolverOptions;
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
/// Relaxation blocks of the dimer flow in `solve` (measured: at V = 0.13 the
/// neck leaves the guards after about 50).
pub const DIMER_SOLVE_BLOCKS: u32 = 50;

/// Largest seam movement over the second half of a flow that counts as stationary.
pub const DIMER_STATIONARY_TOL: f64 = 2e-3;
/// Seam distance from bead 3 below which the dimer's neck counts as closed.
pub const DIMER_NECK_CLOSED: f64 = 2e-3;

/// Gradient flow of a dimer: after the continuation, `blocks` relaxation
/// blocks (each 10 x (g, u, V) + g) at fixed V and theta0, then a stability
/// probe (surface normal, L2 metric) with the guards released.
#[derive(Clone, Debug)]
pub struct DimerFlow {
    /// Seam crossing (interface on x = 0, z = 0) y after every block.
    pub seam_y: Vec<f64>,
    /// Distance of the last seam crossing from bead 3's surface (the paper's d).
    pub d: f64,
    pub energy: Vec<f64>,
    pub pressure: Vec<f64>,
    /// Free vertices resting on a guard after every block.
    pub guard_hits: Vec<usize>,
    pub outcome: DimerOutcome,
    /// The probe of the final state (quarter-symmetric modes only), or why it failed.
    pub stability: std::result::Result<crate::stability::Stability, String>,
    /// Forces and descriptors of the final state (from its dump).
    pub analysis: LevelAnalysis,
    pub model: ThreeModel,
    pub facets: usize,
}

impl DimerFlow {
    /// Stationary with an open neck and a Hessian of index 0 (for the modes the
    /// quarter model keeps). Not a converged state: guards may still be touched.
    pub fn stable(&self) -> bool {
        self.outcome == DimerOutcome::Stationary && self.stability.as_ref().is_ok_and(|s| s.stable)
    }
}

/// The paper's dimer reference scene (issue 4, fe/): V = 0.13, s12 = s13 =
/// s23 = 0, theta0 = 5 deg, volume control, as (file stem, scene).
pub fn reference_scene() -> Result<(String, Scene)> {
    use crate::scene::Gaps3;
    Ok(("dimer_V0.13_s12_0".to_string(), Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.13), Morphology::Dimer)?))
}

/// The generated dimer job (deterministic): the continuation of
/// [`super::three::build_job`] followed by the dimer's relaxation (the flow
/// of `blocks` blocks, the dump, the stability probe), printing `TRIMER`
/// result lines. This is what `fe/dimer_*.fe`/`.cmd` hold.
pub fn flow_job(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, blocks: u32) -> Result<(ThreeModel, EvolverJob, crate::stability::Probe)> {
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
    for el in ["vertex", "edge", "facet"] {
        for i in 0..3 {
            cmd.push_str(&format!("unset {el} constraint {};\n", crate::datafile::three::con_guard(i)));
        }
    }
    cmd.push_str(&script_fragment(&probe)?);
    cmd.push_str("printf \"TRIMER done 1\\n\";\nquit 0\n");
    let ej = EvolverJob { name: "dimer_flow".into(), datafile: job.datafile, script: cmd, outputs: vec![DIMER_DUMP.to_string()], timeout: job_timeout(opts) };
    Ok((job.model, ej, probe))
}

/// The job `solve` runs for a dimer scene (the one in `fe/`).
pub fn solve_job(scene: &Scene, opts: &EvolverOptions) -> Result<EvolverJob> {
    Ok(flow_job(scene, opts, &ThreeSettings::for_scene(scene), DIMER_SOLVE_BLOCKS)?.1)
}

/// Runs a dimer scene's continuation and then a gradient flow (see [`DimerFlow`]).
/// Quarter model (s13 = s23), volume control only.
pub fn dimer_flow(scene: &Scene, opts: &EvolverOptions, set: &ThreeSettings, blocks: u32, runner: &dyn EvolverRunner) -> Result<DimerFlow> {
    use crate::stability::parse;
    let (model, ej, probe) = flow_job(scene, opts, set, blocks)?;
    let run = runner.run(&ej)?;
    let res = parse_results(&run.log)?;
    let stages = stage_records(&res);
    if res.series("fail").next().is_some() {
        return Err(TrimerError::NotConverged { reason: format!("dimer continuation failed its geometry checks; stages: {stages:?}") });
    }
    let seam_y: Vec<f64> = res.series("seam").filter_map(|v| v.first().copied()).collect();
    let flow: Vec<&[f64]> = res.series("flow").collect();
    if seam_y.len() != blocks as usize || flow.len() != blocks as usize || blocks < 2 {
        return Err(TrimerError::Parse { what: format!("dimer flow: {} seam and {} flow lines for {blocks} blocks", seam_y.len(), flow.len()), log_tail: crate::error::log_tail(&run.log, 20) });
    }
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
    let stability = parse(&run.log, &probe).map_err(|e| e.to_string()).and_then(|v| v.into_iter().next().ok_or_else(|| "no probe block".to_string()));
    let p_last = flow.last().map(|v| v[1]).unwrap_or(f64::NAN);
    let analysis = analyse_level(&model, scene.theta0(), p_last, run.file(DIMER_DUMP)?)?;
    let facets = analysis.facets;
    Ok(DimerFlow {
        analysis,
        model,
        facets,
        seam_y,
        d,
        energy: flow.iter().map(|v| v[0]).collect(),
        pressure: flow.iter().map(|v| v[1]).collect(),
        guard_hits: flow.iter().map(|v| v.get(3).copied().unwrap_or(0.0) as usize).collect(),
        outcome,
        stability,
    })
}

/// `solve` for a dimer: the continuation, then the gradient flow of
/// [`dimer_flow`] with [`DIMER_SOLVE_BLOCKS`] blocks at level 0 (1536 facets
/// in the quarter). Newton does not converge on the dimer (it diverges), so
/// the result is a gradient-flow state: `converged` is false and
/// `termination` says what the flow did; `stable` is the probe's verdict for
/// quarter-symmetric modes. The morphology is `dimer` only when the flow was
/// stationary with an open neck, else `other` (pop-out or snap-in).
pub fn solve(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner, t0: Instant) -> Result<Solution> {
    let set = ThreeSettings::for_scene(scene);
    let flow = dimer_flow(scene, opts, &set, DIMER_SOLVE_BLOCKS, runner)?;
    let a = &flow.analysis;
    let net: Vector3<f64> = a.forces.iter().sum();
    let scale = a.pairs.f12.abs().max(a.pairs.f13.unwrap_or(0.0).abs()).max(1e-12);
    let what = match flow.outcome {
        DimerOutcome::Stationary => "stationary with an open neck",
        DimerOutcome::PopOut => "the neck closed onto bead 3 (pop-out: the dimer decays)",
        DimerOutcome::SnapIn => "the throat meniscus ran past the line of centres 12 (snap-in: the dimer decays)",
        DimerOutcome::Moving => "still moving at the end of the flow",
    };
    let termination = Termination::Other(format!(
        "dimer gradient flow of {DIMER_SOLVE_BLOCKS} blocks (no Newton convergence): {what}; {} free vertices on a guard at the end",
        flow.guard_hits.last().copied().unwrap_or(0)
    ));
    let energy = *flow.energy.last().unwrap_or(&f64::NAN);
    let pressure = *flow.pressure.last().unwrap_or(&f64::NAN);
    let Control::Volume(volume) = scene.control else { unreachable!("dimer_flow checked volume control") };
    let st = flow.stability.as_ref().ok();
    let sol = Solution {
        engine: EngineKind::Evolver,
        morphology: if flow.outcome == DimerOutcome::Stationary { Morphology::Dimer } else { Morphology::Other },
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: scene.gaps3().map(|g| g.as_array().to_vec()).unwrap_or_default(),
        volume,
        pressure,
        energy,
        f12: a.vw_pairs.f12,
        f13: a.vw_pairs.f13,
        f23: a.vw_pairs.f23,
        force_vectors: a.vw_forces.iter().map(|f| [f.x, f.y, f.z]).collect(),
        // The net contact-line force (zero in the limit) relative to the largest pair force.
        error_estimate: net.norm() / scale,
        converged: false,
        termination,
        refinements: Some(0),
        facets: Some(flow.facets),
        wall_s: 0.0,
        evolver_version: runner.version(),
        provenance: super::provenance(runner, opts),
        details: Default::default(),
    };
    let mut sol = sol
        .with_detail("model", flow.model.kind)
        .with_detail("dimer_outcome", flow.outcome)
        .with_detail("d", flow.d)
        .with_detail("seam_y", &flow.seam_y)
        .with_detail("flow_energy", &flow.energy)
        .with_detail("guard_hits", &flow.guard_hits)
        .with_detail("F12_contact", a.pairs.f12)
        .with_detail("F13_contact", a.pairs.f13)
        .with_detail("net_force", net.norm())
        .with_detail("stable", flow.stable())
        .with_detail("stability_symmetric_modes_only", true)
        .with_detail("lowest_eigenvalue", st.map(|s| s.lowest_eigenvalue))
        .with_detail("hessian_index", st.map(|s| s.index))
        .with_detail("eigenvalues", st.map(|s| s.eigenvalues.clone()));
    if let Err(e) = &flow.stability {
        sol = sol.with_detail("stability_error", e);
    }
    sol.wall_s = t0.elapsed().as_secs_f64();
    Ok(sol)
}

