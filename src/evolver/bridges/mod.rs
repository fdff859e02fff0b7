//! Evolver engine for three separate pendular bridges between three beads
//! (morphology `bridges`).
//!
//! Owns the refinement loop of the three-bridge datafile
//! ([`crate::evolver::bridges::datafile`](mod@crate::evolver::bridges::datafile)): one run of the two-bead bridge's
//! relaxation script (with this model's special-normal procedure) yields the
//! first levels, further levels continue from the last dump; the refinement
//! executor ([`crate::refine::run`], with the two-bead bridge's second-order
//! priors) estimates F12, F13, F23, P, E, V and stops when each pair force's
//! relative error is below `opts.tol`. Per level: the result lines, the dump, geometry checks,
//! contact-line forces of the modelled caps reassembled over the mirror
//! planes, the pair decomposition, and each bridge's volume computed here from
//! the dump (facets of its connected component plus its caps' content), which
//! must add up to evolver's body volume. Then a stability probe of the final
//! level (evolver's eigenprobe/ritz through [`crate::evolver::stability`]): the bridges
//! are one body, so under volume control the probe sees the liquid-exchange
//! mode between the bridges. The liquid exchange itself is evolver's: one
//! body of all bridge facets, whose volume multiplier is the common pressure.
//!
//! The integrator dispatches `Morphology::Bridges` of three beads here.

pub mod datafile;

use std::time::Instant;

use nalgebra::{Point3, Vector3};

use crate::evolver::bridge::{estimate, next_level_job, rule_of, Estimate};
use crate::refine::{ForceScale, LevelSolver, Plan, Priors, Samples};
use crate::evolver::{check_geometry, read_level_scalars, EvolverOptions, LevelScalars};
use crate::evolver::bridge::datafile::{script, BridgeModel, ScriptSettings};
use crate::evolver::bridges::datafile::{
    cap_content, constraint_beads, datafile, pole, setsn_procedures, Model, ThreeBridgesDatafile, PAIRS, PAIR_NAMES,
};
use crate::evolver::dump::{parse_dump, parse_results, Results};
use crate::error::{Result, TrimerError};
use crate::forces::{bead_forces, contact_edges, decompose, reassemble, Mirror, PairForces};
use crate::mesh::Mesh;
use crate::evolver::runner::{EvolverJob, EvolverRun, EvolverRunner};
use crate::scene::{Control, Morphology, Scene};
use crate::solution::details::{Details, EvolverBridgesDetails, EvolverBridgesLevel, MeshModel, StabilityDetails};
use crate::solution::{EngineKind, Provenance, Solution, Termination};
use crate::evolver::stability::{self, NormalField, Probe, Stability};

/// Azimuthal intervals per quarter turn of the start surface.
pub(crate) const N_PHI: usize = 3;

/// One refinement level.
#[derive(Clone, Debug)]
pub struct Level {
    pub level: u32,
    /// Facets of the modelled part.
    pub facets: usize,
    /// Whole-surface E = A - cos(theta0) A_wet.
    pub energy: f64,
    /// Evolver's total energy times the images (E - P V under pressure control).
    pub(crate) total_energy: f64,
    /// Whole-surface volume (evolver's body).
    pub volume: f64,
    pub pressure: f64,
    pub pairs: PairForces,
    /// Total force on each bead (whole surface).
    pub force_vectors: Vec<Vector3<f64>>,
    /// Volumes of bridges 12, 13, 23 from the dump.
    pub bridge_volumes: [f64; 3],
    /// Mean filling angle (radians) of each bridge's contact lines.
    pub(crate) filling_angles: [f64; 3],
    /// On beads 1, 2, 3: angle between its two bridges' axes minus the largest
    /// angular radii of their contact lines (radians); negative = overlap.
    pub(crate) coalescence_margin: [f64; 3],
    pub clock_s: f64,
    /// Reasons this level is not converged (empty when it is).
    pub issues: Vec<String>,
    pub dump: String,
}

impl Level {
    pub fn converged(&self) -> bool {
        self.issues.is_empty()
    }
}

/// Everything the driver produced.
#[derive(Clone, Debug)]
pub struct ThreeBridgesRun {
    pub model: Model,
    pub levels: Vec<Level>,
    pub f12: Estimate,
    pub f13: Estimate,
    pub f23: Estimate,
    pub pressure: Estimate,
    pub(crate) energy: Estimate,
    pub volume: Estimate,
    pub(crate) bridge_volumes: [Estimate; 3],
    /// Cumulative wall time after each level (s).
    pub(crate) level_wall_s: Vec<f64>,
    pub(crate) termination: Termination,
    /// Probe of the final level (own ensemble, then fixed pressure for a volume state).
    pub stability: Vec<Stability>,
    /// The level the stability probe ran on ([`stability_level`]).
    pub(crate) stability_level: u32,
    /// Start volumes of bridges 12, 13, 23 (toroids at one pressure).
    pub start_volumes: [f64; 3],
}

impl ThreeBridgesRun {
    /// The largest relative error estimate of F12, F13, F23.
    pub fn force_error(&self) -> f64 {
        [self.f12, self.f13, self.f23].iter().map(|e| e.error / e.value.abs().max(1e-300)).fold(0.0, f64::max)
    }
}

pub(crate) fn mirrors(model: Model) -> Vec<Mirror> {
    match model {
        Model::Quarter => vec![Mirror::z0(), Mirror::x0()],
        Model::Half => vec![Mirror::z0()],
        Model::Full => vec![],
    }
}

/// Bead of a cap constraint.
fn cap_bead(c: usize) -> Option<usize> {
    constraint_beads().into_iter().find(|&(k, _)| k == c).map(|(_, b)| b)
}

/// Volumes of the modelled parts of bridges 12, 13, 23 from a dump: the
/// facets of each connected component (oriented as body 1 uses them) plus the
/// content of its caps' contact lines ([`cap_content`]); a component is
/// assigned to the bridge whose cap constraints its vertices carry.
pub(crate) fn modelled_bridge_volumes(mesh: &Mesh, scene: &Scene, model: Model) -> Result<[f64; 3]> {
    let body = mesh.bodies.first().ok_or_else(|| TrimerError::NotConverged { reason: "dump has no body".into() })?;
    let mut rev = vec![false; mesh.facets.len()];
    for &(f, r) in &body.facets {
        rev[f] = r;
    }
    // union-find over facets sharing an edge
    let mut parent: Vec<usize> = (0..mesh.facets.len()).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for uses in mesh.edge_facets() {
        for w in uses.windows(2) {
            let (a, b) = (find(&mut parent, w[0].0), find(&mut parent, w[1].0));
            parent[a] = b;
        }
    }
    let mut comp_bridge: std::collections::BTreeMap<usize, usize> = Default::default();
    let mut vol = [0.0; 3];
    for f in 0..mesh.facets.len() {
        let root = find(&mut parent, f);
        let vs = mesh.facet_vertices(f);
        if let std::collections::btree_map::Entry::Vacant(e) = comp_bridge.entry(root)
            && let Some(c) = vs.iter().flat_map(|&v| mesh.vertices[v].constraints.iter()).find(|&&c| cap_bead(c).is_some())
        {
            e.insert((c - 3) / 2);
        }
    }
    for (f, &reversed) in rev.iter().enumerate() {
        let root = find(&mut parent, f);
        let k = *comp_bridge.get(&root).ok_or_else(|| TrimerError::NotConverged {
            reason: format!("facet {} belongs to a piece of surface that touches no bead", mesh.facets[f].id),
        })?;
        let [p, q, r] = mesh.facet_vertices(f).map(|i| mesh.vertices[i].pos.coords);
        let v = p.dot(&q.cross(&r)) / 6.0;
        vol[k] += if reversed { -v } else { v };
    }
    for (c, b) in model.modelled_caps() {
        let k = (c - 3) / 2;
        let end = (c - 3) % 2;
        let segs: Vec<(Point3<f64>, Point3<f64>)> = contact_edges(mesh, &[(c, b)], &scene.beads)?.into_iter().map(|e| (e.a, e.b)).collect();
        vol[k] += cap_content(&segs, scene.beads[b].center, pole(scene, k, end), scene.beads[b].radius);
    }
    Ok(vol)
}

/// Whole bridge volumes from the modelled parts (bridge 23 is the image of 13
/// in the quarter model).
pub(crate) fn whole_bridge_volumes(part: [f64; 3], model: Model) -> [f64; 3] {
    match model {
        Model::Quarter => [4.0 * part[0], 2.0 * part[1], 2.0 * part[1]],
        _ => {
            let f = model.fraction(0);
            part.map(|v| v / f)
        }
    }
}

/// Mean filling angle per bridge and, per bead, the largest angular radius of
/// each of its caps (radians), from the modelled contact vertices.
pub(crate) fn contact_angles(mesh: &Mesh, scene: &Scene, model: Model) -> ([f64; 3], [[f64; 2]; 3]) {
    let mut sum = [0.0; 3];
    let mut n = [0usize; 3];
    let mut maxr = [[0.0f64; 2]; 3]; // per bridge, per end
    for (c, b) in model.modelled_caps() {
        let (k, end) = ((c - 3) / 2, (c - 3) % 2);
        let p = pole(scene, k, end);
        for v in mesh.vertices_on_constraint(c) {
            let u = (mesh.vertices[v].pos - scene.beads[b].center).normalize();
            let a = u.dot(&p).clamp(-1.0, 1.0).acos();
            sum[k] += a;
            n[k] += 1;
            maxr[k][end] = maxr[k][end].max(a);
        }
    }
    if model == Model::Quarter {
        // bridge 12's bead-1 cap and bridge 23 are images
        maxr[0][0] = maxr[0][1];
        maxr[2] = [maxr[1][0], maxr[1][1]];
        sum[2] = sum[1];
        n[2] = n[1];
    }
    let mean = [0, 1, 2].map(|k| if n[k] > 0 { sum[k] / n[k] as f64 } else { f64::NAN });
    (mean, maxr)
}

pub(crate) fn coalescence_margin(scene: &Scene, maxr: &[[f64; 2]; 3]) -> [f64; 3] {
    // bead b carries the caps of the two bridges containing it
    [0, 1, 2].map(|b| {
        let caps: Vec<(usize, usize)> =
            PAIRS.iter().enumerate().filter_map(|(k, &(i, j))| if i == b { Some((k, 0)) } else if j == b { Some((k, 1)) } else { None }).collect();
        let (a, c) = (caps[0], caps[1]);
        let ang = pole(scene, a.0, a.1).dot(&pole(scene, c.0, c.1)).clamp(-1.0, 1.0).acos();
        ang - maxr[a.0][a.1] - maxr[c.0][c.1]
    })
}

fn read_level(run: &EvolverRun, res: &Results, s: &ScriptSettings, scene: &Scene, model: Model, l: u32) -> Result<Level> {
    let LevelScalars { total_energy, energy, volume, pressure, facets, clock_s, mut issues } = read_level_scalars(&run.log, res, scene, l)?;
    let dump = run.file(&s.dump_name(l))?.to_string();
    let mesh = parse_dump(&dump)?;
    check_geometry(&mesh, scene, l, cap_bead)?;
    let edges = contact_edges(&mesh, &model.modelled_caps(), &scene.beads)?;
    let edges = reassemble(&edges, &mirrors(model), &scene.beads)?;
    let force_vectors = bead_forces(&edges, &scene.beads, scene.theta0(), pressure);
    let pairs = decompose(&scene.beads, &force_vectors)?;
    let bridge_volumes = whole_bridge_volumes(modelled_bridge_volumes(&mesh, scene, model)?, model);
    let sum: f64 = bridge_volumes.iter().sum();
    if ((sum - volume) / volume).abs() > 1e-4 {
        issues.push(format!("level {l}: the bridges' volumes add up to {sum:.9e}, evolver's body has {volume:.9e}"));
    }
    for (k, v) in bridge_volumes.iter().enumerate() {
        if *v <= 0.0 {
            issues.push(format!("level {l}: bridge {} has no liquid left (volume {v:.3e}): not three bridges", PAIR_NAMES[k]));
        }
    }
    let (filling_angles, maxr) = contact_angles(&mesh, scene, model);
    let coalescence_margin = coalescence_margin(scene, &maxr);
    for (b, m) in coalescence_margin.iter().enumerate() {
        if *m <= 0.0 {
            issues.push(format!("level {l}: the two contact lines on bead {} overlap (margin {:.3} deg): the bridges have coalesced", b + 1, m.to_degrees()));
        }
    }
    Ok(Level {
        level: l,
        facets,
        energy,
        total_energy,
        volume,
        pressure,
        pairs,
        force_vectors,
        bridge_volumes,
        filling_angles,
        coalescence_margin,
        clock_s,
        issues,
        dump,
    })
}

fn settings(scene: &Scene, model: Model, levels: Vec<u32>) -> ScriptSettings {
    let mut s = ScriptSettings::new(scene.theta0_deg, BridgeModel::Full, levels);
    s.images = model.images();
    s.dump_prefix = "bridges3_L".into();
    s.procedures = setsn_procedures();
    s.newton_prelude = "setsn();".into();
    s
}

fn read_levels(run: &EvolverRun, s: &ScriptSettings, scene: &Scene, model: Model) -> Result<Vec<Level>> {
    let res = parse_results(&run.log)?;
    s.level_labels().into_iter().map(|l| read_level(run, &res, s, scene, model, l)).collect()
}

/// A quantity over the trailing run of converged levels (as the executor's estimates).
fn series(levels: &[Level], g: impl Fn(&Level) -> f64) -> Vec<f64> {
    crate::refine::trailing(levels, Level::converged).iter().map(g).collect()
}

/// The three bridges as a [`LevelSolver`]: the first run gives levels
/// 0..=3, each further run one level from the last level's dump.
struct BridgesSteps<'a> {
    scene: &'a Scene,
    opts: &'a EvolverOptions,
    runner: &'a dyn EvolverRunner,
    model: Model,
    /// The first run's job and script settings ([`first_job`]).
    first: Option<(EvolverJob, ScriptSettings)>,
    levels: Vec<Level>,
    level_wall_s: Vec<f64>,
    t0: Instant,
}

impl LevelSolver for BridgesSteps<'_> {
    type Level = Level;

    fn start(&mut self, _max_level: u32) -> Result<()> {
        // first_job caps its levels by opts.max_refinements, the plan's max_level
        let (job, s) = self.first.take().expect("started once");
        let run = self.runner.run(&job)?;
        self.levels = read_levels(&run, &s, self.scene, self.model)?;
        self.level_wall_s = vec![self.t0.elapsed().as_secs_f64(); self.levels.len()];
        Ok(())
    }

    fn refine(&mut self, _last: bool) -> Result<bool> {
        let last = self.levels.last().expect("the first run gives a level");
        let mut s = settings(self.scene, self.model, vec![1]);
        s.level_offset = last.level;
        s.e_previous_level = Some(last.total_energy / self.model.images());
        let run = self.runner.run(&next_level_job("bridges3", &last.dump, &s, last.level + 1, self.opts)?)?;
        self.levels.extend(read_levels(&run, &s, self.scene, self.model)?);
        self.level_wall_s.push(self.t0.elapsed().as_secs_f64());
        Ok(true)
    }

    fn levels(&self) -> &[Level] {
        &self.levels
    }

    fn level(&self, l: &Level) -> u32 {
        l.level
    }

    fn facets(&self, l: &Level) -> Option<usize> {
        Some(l.facets)
    }

    fn samples(&self, l: &Level) -> Samples {
        Samples { f12: l.pairs.f12, f13: Some(l.pairs.f13.unwrap_or(f64::NAN)), f23: Some(l.pairs.f23.unwrap_or(f64::NAN)), pressure: Some(l.pressure), energy: Some(l.energy), volume: Some(l.volume) }
    }

    fn issues(&self, l: &Level) -> Vec<String> {
        l.issues.clone()
    }

    fn priors(&self) -> Priors {
        crate::evolver::bridge::CONVERGENCE
    }
}

/// Levels produced by the first evolver run (0..=FIRST_LEVELS, capped by
/// `max_refinements`; the two-bead bridge's first run now stops at 2, this
/// one is left at 3: its recordings and timings were measured so).
const FIRST_LEVELS: u32 = 3;

fn first_job(scene: &Scene, opts: &EvolverOptions) -> Result<(EvolverJob, ThreeBridgesDatafile, ScriptSettings)> {
    let model = Model::for_scene(scene, opts.full);
    let df = datafile(scene, model, N_PHI)?;
    let first = FIRST_LEVELS.min(opts.max_refinements);
    let s = settings(scene, model, (0..=first).collect());
    let job = EvolverJob {
        name: "bridges3".into(),
        datafile: df.text.clone(),
        script: script(&s)?,
        outputs: s.level_labels().iter().map(|&l| s.dump_name(l)).collect(),
        timeout: opts.timeout,
    };
    Ok((job, df, s))
}

/// The first evolver job of a scene (datafile and script of levels
/// 0..=min(3, max_refinements)): what the driver runs first, and what fe/ keeps.
pub fn build_job(scene: &Scene, opts: &EvolverOptions) -> Result<EvolverJob> {
    Ok(first_job(scene, opts)?.0)
}

/// The paper's reference scene for three bridges (issue 4): V = 0.116,
/// s12 = 0.1, s13 = s23 = 0, theta0 = 5 deg, volume control; with its fe/ stem.
pub fn reference_scene() -> Result<(String, Scene)> {
    let g = crate::scene::Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 };
    Ok(("bridges_V0.116_s12_0.1".into(), Scene::three_beads(g, 5.0, Control::Volume(0.116), Morphology::Bridges)?))
}

/// Facets above which the stability probe uses a coarser level: the sign
/// structure of the Hessian (what `stable` reports) is settled on coarse
/// meshes (README.md, stability section: same index from 48 to 1536 facets), while
/// ritz's cost grows steeply with the mesh.
pub(crate) const STABILITY_MAX_FACETS: usize = 6000;

/// The finest converged level with at most [`STABILITY_MAX_FACETS`] facets
/// (else the coarsest level).
pub(crate) fn stability_level(levels: &[Level]) -> &Level {
    levels.iter().rev().find(|l| l.facets <= STABILITY_MAX_FACETS && l.converged()).unwrap_or(&levels[0])
}

/// Runs the refinement loop and the stability probe (see [`solve`]).
pub fn run_levels(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<ThreeBridgesRun> {
    if scene.beads.len() != 3 || scene.morphology != Morphology::Bridges {
        return Err(TrimerError::invalid("scene", scene.morphology, "three beads with morphology bridges"));
    }
    if !(opts.tol.is_finite() && opts.tol > 0.0) {
        return Err(TrimerError::invalid("tol", opts.tol, "must be a positive relative accuracy"));
    }
    let (job, df, s) = first_job(scene, opts)?;
    let model = df.model;
    let start_volumes = [df.bridges[0].volume, df.bridges[1].volume, df.bridges[2].volume];
    let mut steps = BridgesSteps { scene, opts, runner, model, first: Some((job, s)), levels: Vec::new(), level_wall_s: Vec::new(), t0: Instant::now() };
    let plan = Plan { max_level: opts.max_refinements, tol: opts.tol, scale: ForceScale::EachForce, min_levels: 1 };
    let out = crate::refine::run(&mut steps, &plan)?;
    let BridgesSteps { levels, level_wall_s, .. } = steps;
    let est = out.estimates;
    let termination = out.termination;
    let (f12, f13, f23) = (est.f12, est.f13.expect("sampled"), est.f23.expect("sampled"));
    let probed = stability_level(&levels);
    let mut probe = Probe::new(scene.control, NormalField::Special, model != Model::Full);
    probe.also_pressure = true;
    let stability = stability::probe_dump(runner, &format!("bridges3_probe_L{}", probed.level), &probed.dump, &probe, opts.timeout)?;
    let stability_level = probed.level;
    Ok(ThreeBridgesRun {
        model,
        f12,
        f13,
        f23,
        pressure: est.pressure.expect("sampled"),
        energy: est.energy.expect("sampled"),
        volume: est.volume.expect("sampled"),
        bridge_volumes: [0, 1, 2].map(|k| estimate(&series(&levels, |l| l.bridge_volumes[k]))),
        levels,
        level_wall_s,
        termination,
        stability,
        stability_level,
        start_volumes,
    })
}

/// Solves three separate pendular bridges of a three-bead scene with Surface
/// Evolver and fills the Solution contract (engine evolver, morphology
/// bridges, F12/F13/F23 with their force vectors and decomposition residual,
/// the bridges' volumes, stability).
pub fn solve(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<Solution> {
    let t0 = Instant::now();
    let br = run_levels(scene, opts, runner)?;
    let last = br.levels.last().expect("levels");
    let converged = last.converged();
    let termination = br.termination.clone();
    let pick = |e: &Estimate| if br.f12.method.extrapolated() { e.value } else { e.last };
    let volume = match scene.control {
        Control::Volume(v) => v,
        Control::Pressure(_) => pick(&br.volume),
    };
    let morphology = if last.bridge_volumes.iter().all(|v| *v > 0.0) && last.coalescence_margin.iter().all(|m| *m > 0.0) {
        Morphology::Bridges
    } else {
        Morphology::Other
    };
    // The finest level's surface, when asked (--export-mesh, --render).
    let surface = if opts.surface { Some(crate::export::LiquidSurface::from_dump(&last.dump, mirrors(br.model))?) } else { None };
    let sol = Solution {
        engine: EngineKind::Evolver,
        morphology,
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: PAIRS.iter().map(|&(i, j)| scene.gap(i, j)).collect(),
        volume,
        pressure: pick(&br.pressure),
        energy: pick(&br.energy),
        f12: br.f12.value,
        f13: Some(br.f13.value),
        f23: Some(br.f23.value),
        force_vectors: last.force_vectors.iter().map(|v| [v.x, v.y, v.z]).collect(),
        error_estimate: br.force_error(),
        errors: crate::refine::error_bars(&[br.f12, br.f13, br.f23], ForceScale::EachForce, Some((br.pressure, pick(&br.pressure)))),
        converged,
        termination,
        refinements: Some(last.level),
        facets: Some(last.facets),
        wall_s: t0.elapsed().as_secs_f64(),
        evolver_version: runner.version(),
        provenance: Provenance {
            trimer_version: Solution::crate_version(),
            evolver_binary: runner.binary().map(|p| p.display().to_string()),
            evolver_version: runner.version(),
            tol: Some(opts.tol),
            kept_in: opts.keep.as_ref().map(|p| p.display().to_string()),
        },
        details: Details::EvolverBridges(Box::new(EvolverBridgesDetails {
            model: match br.model {
                Model::Quarter => MeshModel::Quarter,
                Model::Half => MeshModel::Half,
                Model::Full => MeshModel::Full,
            },
            decomposition_residual: last.pairs.residual,
            out_of_plane: last.pairs.out_of_plane,
            volumes: br.bridge_volumes.map(|e| pick(&e)),
            volumes_last_level: last.bridge_volumes,
            start_volumes: br.start_volumes,
            filling_angles_deg: last.filling_angles.map(f64::to_degrees),
            coalescence_margin_deg: last.coalescence_margin.map(f64::to_degrees),
            f12_method: rule_of(br.f12.method),
            f12_last_level: br.f12.last,
            f13_last_level: br.f13.last,
            f23_last_level: br.f23.last,
            f12_error: br.f12.error,
            f13_error: br.f13.error,
            f23_error: br.f23.error,
            pressure_last_level: br.pressure.last,
            energy_last_level: br.energy.last,
            stability: StabilityDetails { stability_level: Some(br.stability_level), ..StabilityDetails::from_blocks(&br.stability) },
            levels: br
                .levels
                .iter()
                .zip(&br.level_wall_s)
                .map(|(l, &wall_s)| EvolverBridgesLevel {
                    level: l.level,
                    facets: l.facets,
                    f12: l.pairs.f12,
                    f13: l.pairs.f13,
                    f23: l.pairs.f23,
                    decomposition_residual: l.pairs.residual,
                    out_of_plane: l.pairs.out_of_plane,
                    pressure: l.pressure,
                    energy: l.energy,
                    volume: l.volume,
                    volumes: l.bridge_volumes,
                    filling_angles_deg: l.filling_angles.map(f64::to_degrees),
                    converged: l.converged(),
                    issues: l.issues.clone(),
                    clock_s: l.clock_s,
                    wall_s,
                })
                .collect(),
        })),
        output: crate::solution::Output::with_surface(surface),
    };
    Ok(sol)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evolver::bridges::datafile::cap_constraint;

    #[test]
    fn whole_volumes_undo_the_model_fractions() {
        assert_eq!(whole_bridge_volumes([0.25, 0.5, 0.0], Model::Quarter), [1.0, 1.0, 1.0]);
        assert_eq!(whole_bridge_volumes([0.5, 0.25, 1.0], Model::Half), [1.0, 0.5, 2.0]);
        assert_eq!(whole_bridge_volumes([1.0, 2.0, 3.0], Model::Full), [1.0, 2.0, 3.0]);
        assert_eq!(cap_bead(cap_constraint(1, 1)), Some(2));
        assert_eq!(cap_bead(2), None);
    }
}
