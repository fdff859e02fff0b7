//! Evolver engine for a two-bead pendular bridge.
//!
//! Owns the refinement loop for the bridge: generate the datafile and script
//! ([`crate::evolver::bridge::datafile`]), run them through an [`EvolverRunner`] (one run
//! yields several refinement levels; further levels continue from the last
//! level's dump), parse each level's result lines and dump, check the
//! geometry, compute F12 at every level by virtual work (the exact
//! derivative of the level's discrete energy; the contact-line force is kept
//! beside it per level), and take the levels through the refinement executor
//! ([`crate::refine::run`]: its rule estimates F12, P, E and V, second order
//! with no assumed bracket, and it refines until F12's relative error is
//! below `opts.tol`); optionally
//! cross-check F12 by the energy
//! route (dE/ds at fixed volume from shifted, re-converged meshes).
//!
//! Failures are never silent numbers: a run error, a vertex inside a bead, a
//! contact-line vertex off its sphere or volume drift is an error; a level
//! whose relaxation hit its cycle cap, whose Newton did not settle, or whose
//! log shows hessian index > 1 or constraint/volume convergence warnings is
//! marked unconverged, and a solution built on one says `converged: false`.

pub mod datafile;
pub mod unstable;

use std::time::Instant;

use nalgebra::Vector3;

use crate::evolver::{check_geometry, read_level_scalars, EvolverOptions, LevelScalars};
use crate::evolver::bridge::datafile::{
    datafile_on, energy_script, saddle_script, script, warm_moves, BridgeModel, Resolution, ScriptSettings, C_BEAD1, C_BEAD2,
};
use crate::evolver::dump::{parse_dump, parse_results, Results};
use crate::error::{Result, TrimerError};
use crate::forces::{bead_forces, contact_edges, decompose, reassemble, Mirror};
use crate::mesh::Mesh;
use crate::evolver::runner::{EvolverJob, EvolverRun, EvolverRunner};
use crate::axisym::Branch;
use crate::scene::{Control, Scene};
use crate::refine::{Convergence, ForceScale, LevelSolver, Plan, Priors, RatioSpread, Samples};
use crate::solution::{EngineKind, ErrorBars, Solution, Termination};
use crate::solution::details::{BridgeEnergyRoute, Details, EstimateRule, EvolverBridgeDetails, EvolverBridgeLevel, MeshModel, PressureRoute, StabilityDetails};
use crate::evolver::stability::{self, Ensemble, NormalField, Probe, Stability};

/// Levels produced by the first evolver run (0..=FIRST_LEVELS, capped by
/// `max_refinements`). 2: with the calibrated error bar three levels meet
/// the default --tol 1e-3 at the README scene (claimed 6.3e-4, actual
/// 4.4e-5 at level 2), and level 3 costs about as much as levels 0-2
/// together (`trimer bench bridge`: 1.4 s to level 2, 2.6 s to level 3); a
/// finer level is one continuation run from the level-2 dump.
pub(crate) const FIRST_LEVELS: u32 = 2;

/// One converged (or flagged) refinement level.
#[derive(Clone, Debug)]
pub struct Level {
    pub level: u32,
    pub facets: usize,
    /// Whole-surface interfacial energy E = A - cos(theta0) A_wet.
    pub energy: f64,
    /// Evolver's total energy (whole surface): E, or E - P V under pressure control.
    pub(crate) total_energy: f64,
    /// Whole-surface liquid volume.
    pub(crate) volume: f64,
    pub pressure: f64,
    /// Virtual-work pair force ([`crate::forces::virtual_work_forces`]: the
    /// exact derivative of the level's discrete energy), attractive
    /// positive: the force the estimate uses.
    pub f12: f64,
    /// Contact-line pair force (line force plus pressure force).
    pub f12_contact: f64,
    /// The contact-line force from bead 2's modelled contact line alone ([`axial_f12`]).
    pub f12_axial: f64,
    /// Total virtual-work force on each bead (whole surface).
    pub force_vectors: Vec<Vector3<f64>>,
    /// Mean radius of the contact line about the bead axis.
    pub(crate) contact_radius: f64,
    /// Smallest distance of a free (not contact-line) vertex from the bead
    /// axis: the neck radius of a waisted bridge; near 0 the bridge pinches off.
    pub(crate) neck_radius: f64,
    /// Evolver's CPU clock at the end of this level, within its run (s).
    pub(crate) clock_s: f64,
    /// Reasons this level is not converged (empty when it is).
    pub issues: Vec<String>,
    /// The level's dump (for continuing or the energy route).
    pub dump: String,
}

impl Level {
    pub fn converged(&self) -> bool {
        self.issues.is_empty()
    }
}

pub(crate) use crate::refine::{Estimate, Method as EstimateMethod};

/// How the bridge's samples converge: second order (the contact-line F12
/// falls 2.7-3.4x per level, rising towards 4), no bracket measured; the
/// observed ratio's spread calibrated on the matrix for the virtual-work
/// F12 and for P ([`RatioSpread::EVOLVER_BRIDGE`],
/// [`RatioSpread::EVOLVER_BRIDGE_PRESSURE`]).
pub(crate) const CONVERGENCE: Priors = Priors {
    forces: Convergence::SECOND_ORDER.with_spread(RatioSpread::EVOLVER_BRIDGE),
    pressure: Convergence::SECOND_ORDER.with_spread(RatioSpread::EVOLVER_BRIDGE_PRESSURE),
    ..Priors::SECOND_ORDER
};

/// The refinement executor's rule ([`crate::refine::estimate`]) for a
/// bridge quantity over consecutive converged levels.
pub(crate) fn estimate(x: &[f64]) -> Estimate {
    crate::refine::estimate(x, CONVERGENCE.forces)
}

/// The contact-line force on a bead from the edges of its contact line in
/// `mesh` (constraint `constraint`): line force gamma (N_s sin theta0 -
/// n_s cos theta0) per segment plus the pressure force -P * (1/2) sum of
/// u_a x u_b over the segments (the vector area of the wetted cap; its
/// closing arcs in mirror planes through the bead axis add nothing to the
/// axial component). Segments are oriented with the wetted cap on their left
/// seen from outside the bead: the direction their one facet (oriented out of
/// the liquid) uses them in. Returns (line force, pressure force) of the
/// modelled contact line.
pub(crate) fn contact_line_force(mesh: &Mesh, constraint: usize, center: Vector3<f64>, theta0: f64, pressure: f64) -> Result<(Vector3<f64>, Vector3<f64>)> {
    let ef = mesh.edge_facets();
    let mut line = Vector3::zeros();
    let mut vec_area = Vector3::zeros();
    let mut n = 0;
    for e in mesh.edges_on_constraint(constraint) {
        let uses = &ef[e];
        if uses.len() != 1 {
            return Err(TrimerError::NotConverged {
                reason: format!("contact-line edge {} is used by {} facets (expected one)", mesh.edges[e].id, uses.len()),
            });
        }
        let [a, b] = mesh.edges[e].v;
        let (a, b) = if uses[0].1 { (b, a) } else { (a, b) };
        let (pa, pb) = (mesh.vertices[a].pos.coords, mesh.vertices[b].pos.coords);
        let t = pb - pa;
        let mid = 0.5 * (pa + pb) - center;
        let ns_out = mid.normalize();
        let conormal = t.normalize().cross(&ns_out);
        line += t.norm() * (ns_out * theta0.sin() - conormal * theta0.cos());
        vec_area += 0.5 * (pa - center).cross(&(pb - center));
        n += 1;
    }
    if n == 0 {
        return Err(TrimerError::NotConverged { reason: format!("no contact-line edges on constraint {constraint}") });
    }
    Ok((line, -pressure * vec_area))
}

/// Smallest distance from the x axis of the vertices on no bead constraint.
fn min_free_radius(mesh: &Mesh) -> f64 {
    mesh.vertices
        .iter()
        .filter(|v| !v.constraints.contains(&C_BEAD1) && !v.constraints.contains(&C_BEAD2))
        .map(|v| (v.pos.y * v.pos.y + v.pos.z * v.pos.z).sqrt())
        .fold(f64::INFINITY, f64::min)
}

/// Mean distance from the x axis of the vertices on a bead's constraint.
fn mean_contact_radius(mesh: &Mesh, constraint: usize) -> f64 {
    let v = mesh.vertices_on_constraint(constraint);
    v.iter().map(|&i| {
        let p = mesh.vertices[i].pos;
        (p.y * p.y + p.z * p.z).sqrt()
    }).sum::<f64>()
        / v.len().max(1) as f64
}

/// Whole-surface bead forces and F12 from a level's mesh, with the forces
/// module: contact edges oriented from their facets, the 1/8 model's quarter
/// contact line reassembled over the mirror planes into both whole contact
/// lines, line plus pressure force per bead, F12 from the pair decomposition.
fn forces(mesh: &Mesh, scene: &Scene, model: BridgeModel, pressure: f64) -> Result<(f64, Vec<Vector3<f64>>)> {
    let map: Vec<(usize, usize)> = match model {
        BridgeModel::Eighth => vec![(C_BEAD2, 1)],
        BridgeModel::Full => vec![(C_BEAD1, 0), (C_BEAD2, 1)],
    };
    let mirrors = model_mirrors(model);
    let edges = contact_edges(mesh, &map, &scene.beads)?;
    let edges = reassemble(&edges, &mirrors, &scene.beads)?;
    let f = bead_forces(&edges, &scene.beads, scene.theta0(), pressure);
    let pair = decompose(&scene.beads, &f)?;
    Ok((pair.f12, f))
}

/// Whole-surface bead forces and F12 by virtual work on a level's mesh
/// ([`crate::forces::virtual_work_forces`]; the datafile uses
/// `symmetric_content` and the shared cap integrals). The calibration
/// matrix (`trimer bench calibrate`, theta0 = 5 deg) puts its level-3 error
/// 10-20x below the contact line's (s = 0.1, V = 0.05: 3.4e-4 against
/// 6.1e-3), converging at ratios 4-6 where the contact line's are 2.6-3.0.
fn virtual_work(mesh: &Mesh, scene: &Scene, model: BridgeModel, pressure: f64) -> Result<(f64, Vec<Vector3<f64>>)> {
    let map: Vec<(usize, usize)> = match model {
        BridgeModel::Eighth => vec![(C_BEAD2, 1)],
        BridgeModel::Full => vec![(C_BEAD1, 0), (C_BEAD2, 1)],
    };
    let f = crate::forces::virtual_work_forces(mesh, &map, &scene.beads, pressure, &model_mirrors(model))?;
    let pair = decompose(&scene.beads, &f)?;
    Ok((pair.f12, f))
}

/// The mirror planes of a bridge model (x = y = z = 0 for the 1/8 model).
pub fn model_mirrors(model: BridgeModel) -> Vec<Mirror> {
    match model {
        BridgeModel::Eighth => vec![Mirror::x0(), Mirror::y0(), Mirror::z0()],
        BridgeModel::Full => vec![],
    }
}

/// F12 from bead 2's modelled contact line alone with [`contact_line_force`]
/// (axial part times the number of images): an independent check of the
/// forces-module route.
pub(crate) fn axial_f12(mesh: &Mesh, scene: &Scene, model: BridgeModel, pressure: f64) -> Result<f64> {
    let (l, p) = contact_line_force(mesh, C_BEAD2, scene.beads[1].center.coords, scene.theta0(), pressure)?;
    let k = match model {
        BridgeModel::Eighth => 4.0,
        BridgeModel::Full => 1.0,
    };
    Ok(-k * (l.x + p.x))
}

/// The log text between `TRIMER level_start k` and the next level start.
pub(crate) fn level_log(log: &str, level: u32) -> &str {
    let marker = format!("TRIMER level_start {level}\n");
    let Some(start) = log.find(&marker) else { return "" };
    let rest = &log[start + marker.len()..];
    let end = rest.find("TRIMER level_start ").unwrap_or(rest.len());
    &rest[..end]
}

/// Convergence warnings in a level's log segment.
pub(crate) fn log_issues(seg: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in seg.lines() {
        if let Some(pos) = line.find("Hessian not positive definite. Index:") {
            let idx: i64 = line[pos + 37..].trim().parse().unwrap_or(i64::MAX);
            if idx > 1 {
                out.push(format!("hessian index {idx} > 1 (not a minimum)"));
            }
        }
        for code in ["1792", "1055"] {
            if line.contains(&format!("WARNING {code}")) {
                out.push(format!("evolver warning: {}", line.trim()));
            }
        }
    }
    out.dedup();
    out
}

/// The job that continues a level script from the previous level's dump with
/// one more refinement (level `label`), for the drivers that use
/// `templates/bridge.cmd` (two-bead bridge, three bridges).
pub(crate) fn next_level_job(prefix: &str, dump: &str, s: &ScriptSettings, label: u32, opts: &EvolverOptions) -> Result<EvolverJob> {
    Ok(EvolverJob {
        name: format!("{prefix}_L{label}"),
        datafile: dump.to_string(),
        script: script(s)?,
        outputs: vec![s.dump_name(label)],
        timeout: opts.timeout,
    })
}

/// Reads the levels a run reported.
fn read_levels(run: &EvolverRun, settings: &ScriptSettings, scene: &Scene, model: BridgeModel) -> Result<Vec<Level>> {
    let res = parse_results(&run.log)?;
    let mut out = Vec::new();
    for label in settings.level_labels() {
        out.push(read_level(run, &res, settings, scene, model, label)?);
    }
    Ok(out)
}

fn read_level(run: &EvolverRun, res: &Results, s: &ScriptSettings, scene: &Scene, model: BridgeModel, l: u32) -> Result<Level> {
    let LevelScalars { total_energy, energy, volume, pressure, facets, clock_s, issues } = read_level_scalars(&run.log, res, scene, l)?;
    let dump = run.file(&s.dump_name(l))?.to_string();
    let mesh = parse_dump(&dump)?;
    check_geometry(&mesh, scene, l, |c| (c == C_BEAD1 || c == C_BEAD2).then(|| c - C_BEAD1))?;
    let (f12_contact, _) = forces(&mesh, scene, model, pressure)?;
    let (f12, force_vectors) = virtual_work(&mesh, scene, model, pressure)?;
    let contact_radius = mean_contact_radius(&mesh, C_BEAD2);
    let neck_radius = min_free_radius(&mesh);
    let f12_axial = axial_f12(&mesh, scene, model, pressure)?;
    Ok(Level { f12_axial, f12_contact, clock_s, level: l, facets, energy, total_energy, volume, pressure, f12, force_vectors, contact_radius, neck_radius, issues, dump })
}

/// The energy-route force at one level: F12 = +dE/ds at fixed volume from
/// energies of the mesh moved with the beads and re-converged by Newton.
#[derive(Clone, Debug)]
pub(crate) struct EnergyRoute {
    pub(crate) level: u32,
    pub(crate) f12: f64,
    pub(crate) ds: f64,
    /// |E after returning to the original gap - E before|.
    pub(crate) return_error: f64,
}

fn energy_route(scene: &Scene, level: &Level, s: &ScriptSettings, opts: &EvolverOptions, runner: &dyn EvolverRunner, ds: f64) -> Result<EnergyRoute> {
    let gap = scene.gap(0, 1);
    let one_sided = gap < ds;
    let job = EvolverJob {
        name: format!("bridge_energy_L{}", level.level),
        datafile: level.dump.clone(),
        script: energy_script(s, ds, one_sided)?,
        outputs: vec![],
        timeout: opts.timeout,
    };
    let run = runner.run(&job)?;
    let r = parse_results(&run.log)?;
    let e0 = r.get("e0")?;
    let f = if one_sided {
        let (e1, e2) = (r.get("e_p1")?, r.get("e_p2")?);
        (-3.0 * e0 + 4.0 * e1 - e2) / (2.0 * ds)
    } else {
        (r.get("e_p1")? - r.get("e_m1")?) / (2.0 * ds)
    };
    let return_error = (r.get("e_back")? - e0).abs();
    if let Some(w) = log_issues(&run.log).first() {
        return Err(TrimerError::NotConverged { reason: format!("energy route at level {}: {w}", level.level) });
    }
    Ok(EnergyRoute { level: level.level, f12: f, ds, return_error })
}

/// Everything the driver produced, for benchmarks and tests.
#[derive(Clone, Debug)]
pub struct BridgeRun {
    pub levels: Vec<Level>,
    pub f12: Estimate,
    pub(crate) pressure: Estimate,
    pub(crate) energy: Estimate,
    pub(crate) volume: Estimate,
    /// Cumulative wall time after each level's run finished (seconds).
    pub(crate) level_wall_s: Vec<f64>,
    pub(crate) energy_route: Vec<EnergyRoute>,
    pub(crate) termination: Termination,
}

/// A converged surface of a neighbouring scene to start from instead of the
/// toroid (sweeps): a level dump of the same model, the level it is, and the
/// gap and control kind it was converged at.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WarmStart<'a> {
    /// The dump text (`bridge_Lk.dmp`).
    pub(crate) dump: &'a str,
    /// Its refinement level k (the new scene's levels start there).
    pub(crate) level: u32,
    /// The gap it was converged at.
    pub(crate) gap: f64,
    /// The control it was converged with (only its kind has to match the new scene).
    pub(crate) control: Control,
    /// Whether it is a whole-surface (`--full`) dump.
    pub(crate) full: bool,
    /// E(level k) - E(level k - 1) of the whole surface at the dump's scene,
    /// if known: the scale of the first level's convergence test (see
    /// [`warm_moves`]).
    pub(crate) level_energy_change: Option<f64>,
}

impl WarmStart<'_> {
    /// A warm start fits a scene when the model and the control kind match
    /// (a fixed-volume body is not switched to a fixed pressure or back).
    pub(crate) fn fits(&self, scene: &Scene, opts: &EvolverOptions) -> bool {
        self.full == opts.full && Ensemble::of(self.control) == Ensemble::of(scene.control) && scene.beads.len() == 2
    }
}

/// Runs the refinement loop and returns every level (see [`solve`]).
pub fn run_levels(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<BridgeRun> {
    run_levels_from(scene, opts, runner, None)
}

/// [`run_levels`], optionally warm-started: the first run loads `warm`'s dump,
/// moves it to `scene` ([`warm_moves`]), relaxes and Newton-converges it at the
/// dump's level k and refines from there, producing the levels k..=max(k, FIRST_LEVELS)
/// that a cold first run would produce (capped by `max_refinements`); then the
/// refinement loop goes on as usual. Levels below k are not computed, so the
/// error estimate sees fewer levels (it uses the last four).
pub(crate) fn run_levels_from(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner, warm: Option<&WarmStart>) -> Result<BridgeRun> {
    run_levels_on(scene, opts, runner, warm, Branch::Stable)
}

/// [`run_levels_from`] on `branch`: the unstable one starts from the exact
/// unstable profile and converges every level by Newton alone
/// ([`saddle_script`]; no warm start, no energy route), each level's
/// Hessian index from its log ([`unstable::index_issue`]).
fn run_levels_on(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner, warm: Option<&WarmStart>, branch: Branch) -> Result<BridgeRun> {
    if branch == Branch::Unstable && (warm.is_some() || opts.check_energy) {
        return Err(TrimerError::invalid("branch", "unstable", "the unstable bridge is solved cold, without the energy route (both descend off the saddle)"));
    }
    if scene.beads.len() != 2 {
        return Err(TrimerError::invalid("beads", scene.beads.len(), "the bridge driver needs two beads"));
    }
    if !(opts.tol.is_finite() && opts.tol > 0.0) {
        return Err(TrimerError::invalid("tol", opts.tol, "must be a positive relative accuracy"));
    }
    if let Some(w) = warm.filter(|w| !w.fits(scene, opts)) {
        return Err(TrimerError::invalid("warm start", format!("{:?} {}", w.control, if w.full { "full" } else { "eighth" }), "the warm start's model and control kind must match the scene's"));
    }
    let model = if opts.full { BridgeModel::Full } else { BridgeModel::Eighth };
    let saddle_index = match branch {
        Branch::Stable => 0,
        Branch::Unstable => unstable::expected_index(scene)?,
    };
    let mut steps = BridgeSteps { scene, opts, runner, warm, model, branch, saddle_index, levels: Vec::new(), level_wall_s: Vec::new(), t0: Instant::now() };
    let plan = Plan { max_level: opts.max_refinements, tol: opts.tol, scale: ForceScale::EachForce, min_levels: 1 };
    let out = crate::refine::run(&mut steps, &plan)?;
    let BridgeSteps { levels, level_wall_s, .. } = steps;
    let est = out.estimates;
    let (pressure, energy, volume) = (est.pressure.expect("sampled"), est.energy.expect("sampled"), est.volume.expect("sampled"));
    let mut energy_route = Vec::new();
    if opts.check_energy {
        let s = ScriptSettings::new(scene.theta0_deg, model, vec![]);
        // the last two levels, so the route's own convergence shows
        for l in levels.iter().rev().take(2).collect::<Vec<_>>().into_iter().rev() {
            energy_route.push(energy_route_at(scene, l, &s, opts, runner)?);
        }
    }
    Ok(BridgeRun { levels, f12: est.f12, pressure, energy, volume, level_wall_s, energy_route, termination: out.termination })
}

/// The bridge as a [`LevelSolver`]: the first run gives levels 0..=[`FIRST_LEVELS`] (or a
/// warm start's k..=max(k, FIRST_LEVELS)), each further run one level from the last
/// level's dump.
struct BridgeSteps<'a> {
    scene: &'a Scene,
    opts: &'a EvolverOptions,
    runner: &'a dyn EvolverRunner,
    warm: Option<&'a WarmStart<'a>>,
    model: BridgeModel,
    /// Which exact bridge the start samples and which script converges it.
    branch: Branch,
    /// The Hessian index every unstable-branch level must have in the
    /// scene's ensemble ([`unstable::expected_index`]).
    saddle_index: usize,
    levels: Vec<Level>,
    /// Cumulative wall time after each level's run.
    level_wall_s: Vec<f64>,
    t0: Instant,
}

impl BridgeSteps<'_> {
    /// The level script of the branch: relax-and-Newton ([`script`]) or
    /// Newton alone ([`saddle_script`]).
    fn script(&self, s: &ScriptSettings) -> Result<String> {
        match self.branch {
            Branch::Stable => script(s),
            Branch::Unstable => saddle_script(s),
        }
    }

    /// The levels a run reported; on the unstable branch each with its
    /// Hessian index checked ([`unstable::index_issue`]).
    fn read_levels(&self, run: &EvolverRun, s: &ScriptSettings) -> Result<Vec<Level>> {
        let mut levels = read_levels(run, s, self.scene, self.model)?;
        if self.branch == Branch::Unstable {
            let res = parse_results(&run.log)?;
            for l in &mut levels {
                l.issues.extend(unstable::index_issue(&res, l.level, self.saddle_index, self.scene.control)?);
            }
        }
        Ok(levels)
    }
}

impl LevelSolver for BridgeSteps<'_> {
    type Level = Level;

    fn start(&mut self, max_level: u32) -> Result<()> {
        let (scene, model) = (self.scene, self.model);
        let first = FIRST_LEVELS.min(max_level);
        let (name, datafile_text, settings) = match self.warm {
            Some(w) => {
                let k = w.level.min(max_level);
                let mut st = ScriptSettings::new(scene.theta0_deg, model, (0..=first.max(k) - k).collect());
                st.level_offset = k;
                st.prelude = warm_moves(w.gap, w.control, scene, model, w.level_energy_change.map(|d| d / model.images()))?;
                // the same grooming and cycle cap as a cold start: with one grooming
                // cycle (then plain g) level 1 often hit a cap of 10 cycles, and an
                // unconverged first level leaves the estimate one level short
                ("bridge_warm", w.dump.to_string(), st)
            }
            None => {
                let df = datafile_on(scene, model, Resolution::default(), scene.theta0_deg, self.branch)?;
                let st = ScriptSettings::new(scene.theta0_deg, model, (0..=first).collect());
                ("bridge", df.text, st)
            }
        };
        let job = EvolverJob {
            name: if self.branch == Branch::Unstable { "bridge_saddle".into() } else { name.into() },
            datafile: datafile_text,
            script: self.script(&settings)?,
            outputs: settings.level_labels().iter().map(|&l| settings.dump_name(l)).collect(),
            timeout: self.opts.timeout,
        };
        let run = self.runner.run(&job)?;
        self.levels = self.read_levels(&run, &settings)?;
        self.level_wall_s = vec![self.t0.elapsed().as_secs_f64(); self.levels.len()];
        Ok(())
    }

    fn refine(&mut self, _last: bool) -> Result<bool> {
        let last = self.levels.last().expect("the first run gives a level");
        // continue from the last level's dump with one more refinement
        let mut s = ScriptSettings::new(self.scene.theta0_deg, self.model, vec![1]);
        s.level_offset = last.level;
        s.e_previous_level = Some(last.total_energy / self.model.images());
        let job = match self.branch {
            Branch::Stable => next_level_job("bridge", &last.dump, &s, last.level + 1, self.opts)?,
            Branch::Unstable => EvolverJob { script: self.script(&s)?, ..next_level_job("bridge_saddle", &last.dump, &s, last.level + 1, self.opts)? },
        };
        let run = self.runner.run(&job)?;
        let more = self.read_levels(&run, &s)?;
        self.levels.extend(more);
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
        Samples { f12: l.f12, f13: None, f23: None, pressure: Some(l.pressure), energy: Some(l.energy), volume: Some(l.volume) }
    }

    fn issues(&self, l: &Level) -> Vec<String> {
        l.issues.clone()
    }

    fn priors(&self) -> Priors {
        CONVERGENCE
    }

    /// The unstable branch stops at a level Newton did not settle: a finer
    /// level from a diverged or wrong-index mesh is no closer to the saddle.
    fn stop(&self) -> bool {
        self.branch == Branch::Unstable && self.levels.last().is_some_and(|l| !l.converged())
    }
}

/// Default shift of the gap for the energy route.
pub(crate) const ENERGY_DS: f64 = 5e-4;

fn energy_route_at(scene: &Scene, l: &Level, s: &ScriptSettings, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<EnergyRoute> {
    energy_route(scene, l, s, opts, runner, ENERGY_DS)
}

/// The JSON name of an estimate's rule.
pub(crate) fn rule_of(m: EstimateMethod) -> EstimateRule {
    m.into()
}

/// Pressure control of a bridge that is not stable at fixed pressure
/// (dP/dV < 0 along the family: convex bridges at large contact angles,
/// e.g. theta0 = 70 deg, s = 0.2, P = 2.91): the volume whose bridge has the
/// requested pressure is found by secant iteration on volume-controlled
/// solves (to level 3 first, then at the requested tolerance), starting at
/// the exact bridge's volume `v_exact` (and 2% more). Returns the final run,
/// its volume, and dF12/dP along the family there (from the last two
/// level-3 solves).
fn run_pressure_by_volume(scene: &Scene, p_target: f64, v_exact: f64, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<(BridgeRun, f64, f64)> {
    let gap = scene.gap(0, 1);
    let at = |v: f64, o: &EvolverOptions| -> Result<(BridgeRun, f64)> {
        let sc = Scene::two_beads(gap, scene.theta0_deg, Control::Volume(v))?;
        let br = run_levels(&sc, o, runner)?;
        let p = br.pressure.value;
        Ok((br, p))
    };
    let at_f = |v: f64, o: &EvolverOptions| -> Result<(f64, f64)> {
        let (br, p) = at(v, o)?;
        Ok((p, br.f12.value))
    };
    let coarse = EvolverOptions { max_refinements: opts.max_refinements.min(3), tol: 1e-12, check_energy: false, ..opts.clone() };
    let (mut v0, mut v1) = (v_exact, 1.02 * v_exact);
    let ((mut p0, mut f0), (mut p1, mut f1)) = (at_f(v0, &coarse)?, at_f(v1, &coarse)?);
    let mut slope = (p1 - p0) / (v1 - v0);
    for _ in 0..8 {
        if slope.is_nan() || slope == 0.0 {
            return Err(TrimerError::NoSolution(format!(
                "pressure control at P = {p_target}: dP/dV = {slope:.3e} between V = {v0:.4e} and {v1:.4e} (at the pressure fold)"
            )));
        }
        if ((p1 - p_target) / p_target).abs() < 1e-4 {
            break;
        }
        let v2 = (v1 + (p_target - p1) / slope).clamp(0.5 * v1, 2.0 * v1);
        let (p2, f2) = at_f(v2, &coarse)?;
        (v0, p0, f0, v1, p1, f1) = (v1, p1, f1, v2, p2, f2);
        slope = (p1 - p0) / (v1 - v0);
    }
    // at the requested tolerance, secant steps (slope updated from the fine
    // solves) until the pressure matches to a tenth of the tolerance
    let mut v = v1;
    let (mut br, mut p) = at(v, opts)?;
    let mut prev: Option<(f64, f64)> = None;
    for _ in 0..3 {
        if ((p - p_target) / p_target).abs() <= opts.tol / 10.0 {
            break;
        }
        if let Some((vp, pp)) = prev {
            let s = (p - pp) / (v - vp);
            if s > 0.0 {
                slope = s;
            }
        }
        prev = Some((v, p));
        v += (p_target - p) / slope;
        (br, p) = at(v, opts)?;
    }
    Ok((br, v, (f1 - f0) / (p1 - p0)))
}

/// Facets above which the stability probe uses a coarser level: the index
/// is settled on coarse meshes (README, stability table: the exact engine's
/// index at levels 2-3) while ritz's cost grows steeply with the mesh. 1600
/// takes level 3 (768 facets) of the 1/8 model and level 2 (1536) of the
/// whole surface; a probe there takes about a second.
pub(crate) const STABILITY_MAX_FACETS: usize = 1600;

/// The level the stability probe runs on: the finest level of the trailing
/// run of converged levels with at most [`STABILITY_MAX_FACETS`] facets (else
/// the coarsest of that run); None when the finest level is not converged
/// (there is no equilibrium to probe).
pub(crate) fn stability_level(levels: &[Level]) -> Option<&Level> {
    let last = levels.last()?;
    if !last.converged() {
        return None;
    }
    let start = levels.iter().rposition(|l| !l.converged()).map_or(0, |i| i + 1);
    let run = &levels[start..];
    run.iter().rev().find(|l| l.facets <= STABILITY_MAX_FACETS).or(run.first())
}

/// The stability verdict of a bridge solve: the Hessian of a converged level
/// ([`stability_level`]) in the scene's own ensemble first (fixed V under
/// volume control, fixed P under pressure control), then, for a fixed-volume
/// state, the other ensemble. A pressure-controlled bridge found by the
/// volume route (`via_volume`: its volume) is a fixed-volume state: it is
/// probed in both ensembles and the fixed-P block comes first.
fn probe_stability(scene: &Scene, br: &BridgeRun, via_volume: Option<f64>, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<Option<(u32, Vec<Stability>)>> {
    let Some(level) = stability_level(&br.levels) else { return Ok(None) };
    let state_control = match via_volume {
        Some(v) => Control::Volume(v),
        None => scene.control,
    };
    let mut probe = Probe::new(state_control, NormalField::Special, !opts.full);
    probe.also_pressure = true;
    let mut st = stability::probe_dump(runner, &format!("bridge_probe_L{}", level.level), &level.dump, &probe, opts.timeout)?;
    if via_volume.is_some() {
        st.reverse();
    }
    Ok(Some((level.level, st)))
}

/// Everything a bridge solve produced (for sweeps: the levels and their dumps).
#[derive(Clone, Debug)]
pub(crate) struct BridgeOutcome {
    pub(crate) solution: Solution,
    pub(crate) run: BridgeRun,
    /// The probe's blocks (scene's ensemble first), empty if not probed.
    pub(crate) stability: Vec<Stability>,
    pub(crate) stability_level: Option<u32>,
}

impl BridgeOutcome {
    /// The stability verdict in the scene's own ensemble (None: not probed).
    pub(crate) fn stable(&self) -> Option<bool> {
        self.stability.first().map(|s| s.stable)
    }
}

/// Solves a two-bead bridge with Surface Evolver and fills the Solution
/// contract, with the stability verdict of the converged state in the JSON
/// details (see [`solve_from`]).
pub fn solve(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<Solution> {
    Ok(solve_from(scene, opts, runner, None)?.solution)
}

/// [`solve`], optionally warm-started from a neighbouring converged surface
/// ([`run_levels_from`]; the volume route of pressure control always starts
/// cold), returning the levels too. After convergence the state is probed
/// ([`probe_stability`]): `stable`, `lowest_eigenvalue`, `hessian_index`,
/// `eigenvalues`, `stability_ensemble`, `stability_symmetric_modes_only` (true
/// for the 1/8 model: only mirror-symmetric modes are tested) for the scene's
/// ensemble, the other ensemble's keys prefixed (`pressure_` or `volume_`),
/// and `stability_level`. A probe that fails on the state (ritz and the
/// inertia disagree, a probe line missing) is not fatal: its error is in
/// `stability_error` and there is no verdict; a timeout, a missing evolver or
/// an I/O error is.
pub(crate) fn solve_from(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner, warm: Option<&WarmStart>) -> Result<BridgeOutcome> {
    solve_on(scene, opts, runner, warm, Branch::Stable)
}

/// [`solve_from`] on `branch` (the unstable one: cold, at fixed volume;
/// [`unstable::solve`] checks the outcome).
fn solve_on(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner, warm: Option<&WarmStart>, branch: Branch) -> Result<BridgeOutcome> {
    let t0 = Instant::now();
    let mut via_volume = None;
    // Pressure control: the exact bridge says whether one exists (else its
    // error, naming the request, is the answer) and whether it is stable at
    // fixed pressure (dP/dV > 0: solved at that pressure); one that is not
    // (a convex bridge at a large angle) is solved at the volume with that
    // pressure and reported as such (`pressure_control: volume_secant`, its
    // volume, the probe's verdict in both ensembles).
    let br = match scene.control {
        Control::Pressure(_) if branch == Branch::Unstable => {
            return Err(TrimerError::Unsupported { engine: EngineKind::Evolver.to_string(), what: "--branch unstable with --pressure".into(), reason: unstable::PRESSURE_REFUSAL.into() });
        }
        Control::Pressure(p) => {
            let exact = crate::axisym::solve_bridge(scene.gap(0, 1), scene.theta0(), scene.control, crate::axisym::Branch::Stable)?;
            if exact.dpressure_dvolume() > 0.0 {
                run_levels_from(scene, opts, runner, warm)?
            } else {
                let (br, v, slope) = run_pressure_by_volume(scene, p, exact.volume, opts, runner)?;
                via_volume = Some((v, slope, p));
                br
            }
        }
        _ => run_levels_on(scene, opts, runner, warm, branch)?,
    };
    let last = br.levels.last().expect("levels");
    let converged = last.converged();
    let termination = br.termination.clone();
    // the reported values follow the force's estimator
    let pick = |e: &Estimate| if br.f12.method.extrapolated() { e.value } else { e.last };
    let volume = match (scene.control, via_volume) {
        (Control::Volume(v), _) => v,
        (Control::Pressure(_), Some((v, _, _))) => v,
        (Control::Pressure(_), None) => pick(&br.volume),
    };
    // by the volume route, the residual pressure mismatch (plus the pressure's
    // own error estimate) moves F12 by dF/dP along the family
    let extra_err = match via_volume {
        Some((_, df_dp, p)) => df_dp.abs() * ((pick(&br.pressure) - p).abs() + br.pressure.error) / br.f12.value.abs(),
        None => 0.0,
    };
    let levels: Vec<EvolverBridgeLevel> = br
        .levels
        .iter()
        .zip(&br.level_wall_s)
        .map(|(l, &wall_s)| EvolverBridgeLevel {
            level: l.level,
            facets: l.facets,
            f12: l.f12,
            f12_contact: l.f12_contact,
            f12_axial: l.f12_axial,
            pressure: l.pressure,
            energy: l.energy,
            volume: l.volume,
            contact_radius: l.contact_radius,
            neck_radius: l.neck_radius,
            converged: l.converged(),
            issues: l.issues.clone(),
            wall_s,
        })
        .collect();
    let energy_route = br.energy_route.last().map(|er| BridgeEnergyRoute {
        f12: er.f12,
        level: er.level,
        ds: er.ds,
        return_error: er.return_error,
        // energy route converges about 4x per level: Richardson with p = 2
        richardson: (br.energy_route.len() == 2).then(|| {
            let (a, b) = (br.energy_route[0].f12, br.energy_route[1].f12);
            b + (b - a) / 3.0
        }),
    });
    let (stability, stability_level, stability_details) = match probe_stability(scene, &br, via_volume.map(|(v, _, _)| v), opts, runner) {
        Ok(Some((level, st))) => {
            let d = StabilityDetails { stability_level: Some(level), ..StabilityDetails::from_blocks(&st) };
            (st, Some(level), d)
        }
        Ok(None) => (Vec::new(), None, StabilityDetails::default()),
        // evolver missing, killed at its time limit, or I/O: not a property of the state
        Err(e @ (TrimerError::EvolverTimeout { .. } | TrimerError::EvolverNotFound { .. } | TrimerError::Io { .. })) => return Err(e),
        Err(e) => (Vec::new(), None, StabilityDetails { stability_error: Some(e.to_string()), ..Default::default() }),
    };
    let details = EvolverBridgeDetails {
        model: if opts.full { MeshModel::Full } else { MeshModel::Eighth },
        f12_method: rule_of(br.f12.method),
        f12_richardson_ratio: match br.f12.method {
            EstimateMethod::Richardson { ratio } => Some(ratio),
            EstimateMethod::Assumed { .. } | EstimateMethod::LastLevel => None,
        },
        f12_last_level: br.f12.last,
        pressure_last_level: br.pressure.last,
        energy_last_level: br.energy.last,
        pressure_control: match scene.control {
            Control::Pressure(_) if via_volume.is_some() => Some(PressureRoute::VolumeSecant),
            Control::Pressure(_) => Some(PressureRoute::FixedBodyPressure),
            Control::Volume(_) => None,
        },
        energy_route,
        neck_radius: last.neck_radius,
        branch,
        warm_start: warm.is_some() && via_volume.is_none(),
        stability: stability_details,
        levels,
        sweep: Default::default(),
    };
    // The finest level's surface, when asked (--export-mesh, --render).
    let model = if opts.full { BridgeModel::Full } else { BridgeModel::Eighth };
    let surface = if opts.surface { Some(crate::export::LiquidSurface::from_dump(&last.dump, model_mirrors(model))?) } else { None };
    let mut sol = Solution {
        engine: EngineKind::Evolver,
        morphology: scene.morphology,
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: vec![scene.gap(0, 1)],
        volume,
        pressure: pick(&br.pressure),
        energy: pick(&br.energy),
        f12: br.f12.value,
        f13: None,
        f23: None,
        force_vectors: last.force_vectors.iter().map(|v| [v.x, v.y, v.z]).collect(),
        error_estimate: br.f12.error / br.f12.value.abs() + extra_err,
        errors: ErrorBars {
            f12: Some(br.f12.error / br.f12.value.abs() + extra_err),
            pressure: matches!(scene.control, Control::Volume(_)).then(|| ((pick(&br.pressure) - br.pressure.value).abs() + br.pressure.error) / pick(&br.pressure).abs()),
            ..ErrorBars::default()
        },
        converged,
        termination,
        refinements: Some(last.level),
        facets: Some(last.facets),
        wall_s: 0.0,
        evolver_version: runner.version(),
        provenance: crate::evolver::provenance(runner, opts),
        details: Details::EvolverBridge(Box::new(details)),
        output: crate::solution::Output::with_surface(surface),
    };
    sol.wall_s = t0.elapsed().as_secs_f64();
    Ok(BridgeOutcome { solution: sol, run: br, stability, stability_level })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn richardson_covers_a_geometric_limit() {
        // second order and slower: x_k = 5 - 0.9 r^-k; the claim covers the
        // limit and is below the finest level's own error
        for r in [4.0, 3.0] {
            let x: Vec<f64> = (0..5).map(|k| 5.0 - 0.9 * f64::powi(r, -k)).collect();
            let e = estimate(&x);
            assert!(matches!(e.method, EstimateMethod::Richardson { ratio } if (ratio - r).abs() < 1e-9), "{e:?}");
            assert!(e.error >= (e.value - 5.0).abs() && e.error < (x[4] - 5.0).abs(), "{e:?}");
        }
    }

    #[test]
    fn erratic_levels_fall_back_to_the_last_changes() {
        let x = [1.0, 1.5, 1.2, 1.3];
        let e = estimate(&x);
        assert_eq!(e.method, EstimateMethod::LastLevel);
        assert_eq!(e.value, 1.3);
        assert!((e.error - 0.3).abs() < 1e-12);
        assert!(estimate(&[2.0]).error.is_infinite());
    }

    #[test]
    fn three_levels_of_a_geometric_sequence_extrapolate_and_cover_the_truth() {
        // three levels: one observed ratio (4, exact here) gives Richardson's
        // value; its bar assumes the next ratio may move by at least
        // refine's single-ratio floor, so it is positive yet smaller than the
        // last level's own error
        let x: Vec<f64> = (0..3).map(|k| 2.0 + 0.5 * 4f64.powi(-k)).collect();
        let e = estimate(&x);
        assert!(matches!(e.method, EstimateMethod::Richardson { ratio } if (ratio - 4.0).abs() < 1e-9), "{e:?}");
        let truth = (e.value - 2.0).abs();
        assert!(truth < 1e-12 && e.error >= truth && e.error > 0.0 && e.error < (x[2] - 2.0).abs(), "{e:?}");
    }
}
