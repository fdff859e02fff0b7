//! Three separate pendular bridges between three beads (morphology
//! `bridges`) solved by the built-in minimizer alone (no evolver).
//!
//! The start surface is the evolver driver's
//! ([`crate::evolver::bridges::datafile::start_surface`]: the toroidal bridges
//! at one common pressure, placed along each pair's line of centres), in the
//! model the evolver driver picks ([`Model::for_scene`]: quarter where
//! s13 = s23, half otherwise; full on request), with the same constraint
//! numbers (1: plane z = 0, 2: plane x = 0, `3 + 2k + end`: the cap of
//! bridge k on bead `end` of its pair, pole along the line of centres).
//!
//! Liquid exchange is modelled as evolver does: all bridge facets form one
//! body, so under volume control its one volume constraint holds the total
//! and its Lagrange multiplier is the common pressure; liquid flows between
//! the bridges through that multiplier. Under pressure control the objective
//! is E - P V of the whole body, i.e. each bridge at the given P.
//!
//! Levels: level 0 relaxes the start, each next level the refined last mesh
//! ([`super::bridge::refine`]); F12, F13, F23 per level by virtual work
//! ([`crate::forces::virtual_work_forces`], mirrors of the model) decomposed
//! into pair forces ([`crate::forces::decompose`]); estimates over the levels
//! by the refinement executor ([`crate::refine::run`], the bridge's
//! second-order priors, at least three levels before the tolerance may be
//! met). A level whose minimization did not converge, whose bridge lost its
//! liquid (or kept less than [`DRAINED`] of its start volume: the
//! volume-exchange instability of the exact engine, followed by the descent)
//! or whose contact lines on a bead overlap (coalescence), or a coarse level
//! that is an unstable equilibrium (the index of the Hessian in all DOFs,
//! [`EXCHANGE_FACETS`]: the volume-exchange saddle Newton can converge onto),
//! ends the solve with [`SolutionTermination::NotConverged`] naming why.
//!
//! No mesh upkeep (equiangulation, vertex averaging): the toroid
//! triangulation and its uniform refinements stay well shaped for bridges of
//! moderate filling angle.

use std::time::Instant;

use nalgebra::Vector3;

use super::bridge::{mesh_from_builder, refine};
use super::{relax, Constraint, Model as MinModel, Settings, Termination};
use crate::error::{ExchangeWith, Result, TrimerError};
use crate::evolver::stability::Ensemble;
use crate::evolver::bridges::datafile::{constraint_beads, pole, start_surface, Model, C_PLANE_X, C_PLANE_Z, PAIRS, PAIR_NAMES};
use crate::evolver::bridges::{coalescence_margin, contact_angles, mirrors, modelled_bridge_volumes, whole_bridge_volumes, N_PHI};
use crate::forces::{decompose, virtual_work_forces, PairForces};
use crate::mesh::Mesh;
use crate::refine::{ForceScale, LevelSolver, Plan, Priors, Samples};
use crate::scene::{Control, Morphology, Scene};
use crate::solution::details::{Details, MeshModel, RustBridgesDetails, RustBridgesLevelRow, StabilityDetails};
use crate::solution::{EngineKind, Provenance, Solution, Termination as SolutionTermination};

/// The minimizer's model of a three-bridge mesh: the constraint numbers of
/// [`crate::evolver::bridges::datafile`], cos(theta0), and the control of the
/// modelled part (the volume divided by the model's images).
pub fn minimizer_model(scene: &Scene, model: Model) -> Result<MinModel> {
    if scene.beads.len() != 3 {
        return Err(TrimerError::invalid("beads", scene.beads.len(), "three beads for three bridges"));
    }
    let plane = |n: Vector3<f64>| Constraint::Plane { normal: n, offset: 0.0 };
    let mut constraints = vec![(C_PLANE_Z, plane(Vector3::z())), (C_PLANE_X, plane(Vector3::x()))];
    for (c, b) in constraint_beads() {
        let (k, end) = ((c - 3) / 2, (c - 3) % 2);
        let bead = &scene.beads[b];
        constraints.push((c, Constraint::Sphere { center: bead.center, radius: bead.radius, pole: pole(scene, k, end) }));
    }
    let control = match scene.control {
        Control::Volume(v) => Control::Volume(v / model.images()),
        p => p,
    };
    Ok(MinModel { constraints, cos_theta: scene.theta0().cos(), control, guards: Vec::new() })
}

/// The start mesh of a model (one body of every bridge facet) and the start
/// toroids' whole volumes (bridges 12, 13, 23).
///
/// At fixed P each bridge meets the reservoir alone, so each must be
/// stable against it, as a two-bead bridge
/// ([`crate::minimizer::bridge::stable_at_fixed_pressure`]); otherwise the
/// request is refused before any work, naming the bridge's gap.
pub fn start_mesh(scene: &Scene, model: Model) -> Result<(Mesh, [f64; 3])> {
    if let Control::Pressure(p) = scene.control {
        let exact = crate::evolver::bridges::datafile::PAIRS
            .iter()
            .map(|&(i, j)| crate::axisym::solve_bridge(scene.gap(i, j).max(0.0), scene.theta0(), Control::Pressure(p), crate::axisym::Branch::Stable))
            .collect::<Result<Vec<_>>>()?;
        let total: f64 = exact.iter().map(|b| b.volume).sum();
        for b in &exact {
            crate::minimizer::bridge::stable_at_fixed_pressure(b, p, scene.theta0_deg, total)?;
        }
    }
    let start = start_surface(scene, model, N_PHI)?;
    let target = match scene.control {
        Control::Volume(v) => Some(v / model.images()),
        Control::Pressure(_) => None,
    };
    let volumes = [0, 1, 2].map(|k| start.bridges[k].volume);
    Ok((mesh_from_builder(&start.surface, target)?, volumes))
}

/// One relaxed level (whole-surface values).
#[derive(Clone, Debug)]
pub struct BridgesLevel {
    pub level: u32,
    /// Facets of the modelled part.
    pub facets: usize,
    /// E = A - cos(theta0) A_wet.
    pub energy: f64,
    pub volume: f64,
    pub pressure: f64,
    /// Virtual-work pair forces (attractive positive).
    pub pairs: PairForces,
    /// Total force on each bead.
    pub force_vectors: Vec<Vector3<f64>>,
    /// Volumes of bridges 12, 13, 23.
    pub bridge_volumes: [f64; 3],
    /// Mean filling angle of each bridge's contact lines (radians).
    pub filling_angles: [f64; 3],
    /// Per bead: angle between its two bridges minus their caps' largest
    /// angular radii (radians); negative = coalesced.
    pub coalescence_margin: [f64; 3],
    pub termination: Termination,
    pub iterations: usize,
    pub relative_residual: f64,
    /// Wall time of this level's minimization (s).
    pub wall_s: f64,
    /// Why this level is not a converged three-bridge state (empty if it is).
    pub issues: Vec<String>,
    /// Set at fixed total volume when the level shows the volume-exchange
    /// instability (a bridge drained, or a nonzero all-DOF Hessian index):
    /// the bridge sucked up (the drained one, else the widest gap's, as the
    /// exact engine names it) and with what. [`solve_scene`] turns it into
    /// [`TrimerError::VolumeExchange`], as the exact engine reports the same
    /// scene (exit 3, no such solution), not a solver failure.
    pub exchange: Option<(usize, ExchangeWith)>,
}

/// A bridge left with less than this fraction of its start volume has been
/// drained by the others: the relaxation is following the volume-exchange
/// instability (a thin neck of vanishing volume is not an equilibrium the
/// mesh can hold), and the level is not a three-bridge state.
pub const DRAINED: f64 = 0.01;

/// Levels with at most this many facets (level 1: 288 quarter, 576 half)
/// are checked for an unstable equilibrium by the index of the Hessian in
/// all DOFs ([`super::stability::full_dof_index`], in the control's
/// ensemble): the normal-DOF probe misses the volume-exchange mode, and
/// Newton converges onto such a saddle as readily as onto a minimum (equal
/// gaps 0.05, theta0 = 0, 1e-3 per bridge: three equal bridges, F 0.8068,
/// reported stable before this check; the exact engine finds no stable
/// ensemble below V = 0.00325). A nonzero index is an issue of the level,
/// so the levels end `NotConverged` naming it and [`solve_scene`] reports
/// [`TrimerError::VolumeExchange`].
pub const EXCHANGE_FACETS: usize = 600;

/// The three bridges as a [`LevelSolver`].
struct Steps<'a> {
    scene: &'a Scene,
    /// The start toroids' volumes (bridges 12, 13, 23).
    start_volumes: [f64; 3],
    model: Model,
    min_model: MinModel,
    settings: &'a Settings,
    /// The last relaxed mesh (before level 0: the start mesh).
    mesh: Mesh,
    levels: Vec<BridgesLevel>,
    /// The finest converged level small enough for the stability probe.
    probe: Option<(u32, Mesh)>,
}

impl Steps<'_> {
    fn relax(&mut self, start: &Mesh, level: u32) -> Result<()> {
        let t = Instant::now();
        let out = relax(start, &self.min_model, self.settings)?;
        let wall_s = t.elapsed().as_secs_f64();
        let (scene, model) = (self.scene, self.model);
        let k = model.images();
        let force_vectors = virtual_work_forces(&out.mesh, &model.modelled_caps(), &scene.beads, out.pressure, &mirrors(model))?;
        let pairs = decompose(&scene.beads, &force_vectors)?;
        let bridge_volumes = whole_bridge_volumes(modelled_bridge_volumes(&out.mesh, scene, model)?, model);
        let (filling_angles, maxr) = contact_angles(&out.mesh, scene, model);
        let margin = coalescence_margin(scene, &maxr);
        let mut issues = Vec::new();
        // Only at fixed total volume is a drained bridge or a saddle the
        // exact engine's verdict too (no stable ensemble); at fixed P the
        // exact engine refuses bridges with dP/dV <= 0 before any work, so
        // such a level is the mesh failing to hold a bridge that exists
        // (left a solver failure).
        let mut exchange = None;
        let exchanges = matches!(scene.control, Control::Volume(_));
        if !out.termination.converged() {
            issues.push(format!("level {level}: the minimizer stopped with {:?} at |r|/|g| = {:.2e} after {} iterations", out.termination, out.relative_residual, out.iterations));
        }
        let sum: f64 = bridge_volumes.iter().sum();
        if ((sum - k * out.volume) / (k * out.volume)).abs() > 1e-6 {
            issues.push(format!("level {level}: the bridges' volumes add up to {sum:.9e}, the body has {:.9e}", k * out.volume));
        }
        for (b, v) in bridge_volumes.iter().enumerate() {
            if *v <= 0.0 {
                issues.push(format!("level {level}: bridge {} has no liquid left (volume {v:.3e}): not three bridges", PAIR_NAMES[b]));
            } else if *v < DRAINED * self.start_volumes[b] {
                let why = match scene.control {
                    Control::Volume(_) => "the others draw its liquid (volume-exchange instability), not three bridges".to_string(),
                    // each bridge meets the reservoir alone: this mesh holds
                    // no such bridge at P (seen near a bridge's pressure fold)
                    Control::Pressure(p) => format!("the reservoir at P = {p} draws its liquid: this mesh holds no such bridge at that pressure (near the bridge's pressure fold the discrete fold comes first); solve at the ensemble's volume at P (--volume; --engine axisym gives it)"),
                };
                issues.push(format!("level {level}: bridge {} is drained to {v:.3e} from its start volume {:.3e}: {why}", PAIR_NAMES[b], self.start_volumes[b]));
                if exchanges {
                    exchange.get_or_insert((b, ExchangeWith::Bridges));
                }
            }
        }
        for (b, m) in margin.iter().enumerate() {
            if *m <= 0.0 {
                issues.push(format!("level {level}: the two contact lines on bead {} overlap (margin {:.3} deg): the bridges have coalesced", b + 1, m.to_degrees()));
            }
        }
        if issues.is_empty() && out.mesh.facets.len() <= EXCHANGE_FACETS {
            let ensemble = Ensemble::of(self.min_model.control);
            match super::stability::full_dof_index(&out.mesh, &self.min_model, ensemble) {
                Ok((0, _)) => {}
                Ok((index, lowest)) => {
                    // the bridge named is the exact engine's: the widest gap's
                    let widest = (0..3).max_by(|&i, &j| scene.gap(PAIRS[i].0, PAIRS[i].1).total_cmp(&scene.gap(PAIRS[j].0, PAIRS[j].1))).unwrap_or(0);
                    if exchanges {
                        exchange.get_or_insert((widest, ExchangeWith::Bridges));
                    }
                    issues.push(format!(
                    "level {level}: an unstable equilibrium at fixed {}: the Hessian in all DOFs has index {index} (lowest eigenvalue {lowest:.2e}){}",
                    if ensemble == Ensemble::Volume { "total volume" } else { "pressure" },
                    if ensemble == Ensemble::Volume { "; the volume-exchange instability: liquid flows from one bridge to the others, not three stable bridges" } else { ": not three stable bridges at this pressure" }
                ))
                }
                Err(e) => issues.push(format!("level {level}: the exchange-stability check failed: {e}")),
            }
        }
        self.levels.push(BridgesLevel {
            level,
            facets: out.mesh.facets.len(),
            energy: k * out.energy,
            volume: k * out.volume,
            pressure: out.pressure,
            pairs,
            force_vectors,
            bridge_volumes,
            filling_angles,
            coalescence_margin: margin,
            termination: out.termination,
            iterations: out.iterations,
            relative_residual: out.relative_residual,
            wall_s,
            issues,
            exchange,
        });
        if out.mesh.facets.len() <= super::stability::MAX_FACETS && self.levels.last().is_some_and(|l| l.issues.is_empty()) {
            self.probe = Some((level, out.mesh.clone()));
        }
        self.mesh = out.mesh;
        Ok(())
    }
}

impl LevelSolver for Steps<'_> {
    type Level = BridgesLevel;

    fn start(&mut self, _max_level: u32) -> Result<()> {
        let start = self.mesh.clone();
        self.relax(&start, 0)
    }

    fn refine(&mut self, _last: bool) -> Result<bool> {
        let level = self.levels.len() as u32;
        let mesh = refine(&self.mesh);
        self.relax(&mesh, level)?;
        Ok(true)
    }

    fn levels(&self) -> &[BridgesLevel] {
        &self.levels
    }

    fn level(&self, l: &BridgesLevel) -> u32 {
        l.level
    }

    fn samples(&self, l: &BridgesLevel) -> Samples {
        Samples {
            f12: l.pairs.f12,
            f13: Some(l.pairs.f13.unwrap_or(f64::NAN)),
            f23: Some(l.pairs.f23.unwrap_or(f64::NAN)),
            pressure: Some(l.pressure),
            energy: Some(l.energy),
            volume: Some(l.volume),
        }
    }

    fn issues(&self, l: &BridgesLevel) -> Vec<String> {
        l.issues.clone()
    }

    /// A level that is not a converged three-bridge state is not refined further.
    fn stop(&self) -> bool {
        self.levels.last().is_some_and(|l| !l.issues.is_empty())
    }

    fn priors(&self) -> Priors {
        PRIORS
    }
}

/// How the three bridges' samples converge: as the rust two-bead bridge's
/// (second order, [`crate::refine::RatioSpread::RUST_BRIDGE`]): the levels
/// are Newton-converged the same way. On `trimer bench calibrate`'s
/// three-bridge part (14 runs, levels 0-3, F12, F13, F23 and P, every
/// stop: 100 points) it covers every point at claimed/actual median 8.8,
/// p90 24 (least 2.3); the evolver bridge's wider spread, used before,
/// also covered every point but at median 35, p90 174.
pub(crate) const PRIORS: Priors = super::bridge::PRIORS;

/// A three-bridge solve: the levels, the executor's estimates and termination.
#[derive(Clone, Debug)]
pub struct RustBridges {
    pub model: Model,
    pub levels: Vec<BridgesLevel>,
    pub estimates: crate::refine::Estimates,
    pub termination: SolutionTermination,
    /// The start toroids' volumes (bridges 12, 13, 23).
    pub start_volumes: [f64; 3],
    /// The finest level's relaxed mesh (modelled part).
    pub mesh: Mesh,
    /// The Rust Hessian's verdict on the finest converged level with at most
    /// [`super::stability::MAX_FACETS`] facets.
    pub stability: StabilityDetails,
}

impl RustBridges {
    /// The largest relative error claim of F12, F13, F23.
    pub fn force_error(&self) -> f64 {
        self.estimates.force_error(ForceScale::EachForce)
    }
}

/// Solves three separate bridges: levels 0, 1, ... until every pair force's
/// relative error estimate is at most `tol` (after at least three levels) or
/// level `max_level` is done. `full`: model the whole surface instead of the
/// mirror model.
pub fn solve(scene: &Scene, max_level: u32, tol: f64, full: bool, settings: &Settings) -> Result<RustBridges> {
    if scene.beads.len() != 3 || scene.morphology != Morphology::Bridges {
        return Err(TrimerError::invalid("scene", scene.morphology, "three beads with morphology bridges"));
    }
    let model = Model::for_scene(scene, full);
    let min_model = minimizer_model(scene, model)?;
    let (mesh, start_volumes) = start_mesh(scene, model)?;
    let mut steps = Steps { scene, start_volumes, model, min_model, settings, mesh, levels: Vec::new(), probe: None };
    let plan = Plan { max_level, tol, scale: ForceScale::EachForce, min_levels: 3 };
    let out = crate::refine::run(&mut steps, &plan)?;
    let stability = match &steps.probe {
        Some((level, mesh)) => super::stability::details(mesh, &steps.min_model, *level, model != Model::Full),
        None => StabilityDetails::default(),
    };
    Ok(RustBridges { model, levels: steps.levels, estimates: out.estimates, termination: out.termination, start_volumes, mesh: steps.mesh, stability })
}

/// [`solve`] as a [`Solution`] (engine `rust`, the evolver engine's
/// contract for three bridges): F12, F13, F23, P, E (and V under pressure
/// control) the executor's estimates when the forces were extrapolated, else
/// the finest level's; `error_estimate` the largest relative force error;
/// morphology `bridges` while every bridge holds liquid and no contact lines
/// overlap, else `other`. Details: [`RustBridgesDetails`]. A finest level
/// showing the volume-exchange instability (a drained bridge, a nonzero
/// all-DOF index: [`BridgesLevel::exchange`]) is
/// [`TrimerError::VolumeExchange`], the exact engine's answer for such a
/// scene (exit 3), never a result.
pub fn solve_scene(scene: &Scene, tol: f64, max_level: u32, full: bool) -> Result<Solution> {
    let t = Instant::now();
    let b = solve(scene, max_level, tol, full, &Settings::default())?;
    let last = b.levels.last().expect("at least level 0");
    if let Some((bridge, with)) = last.exchange {
        return Err(TrimerError::VolumeExchange {
            bridge,
            with,
            detail: format!("no stable ensemble of three bridges (found by the rust minimizer at level {}, {} facets): {}", last.level, last.facets, last.issues.join("; ")),
        });
    }
    let est = &b.estimates;
    let (f12, f13, f23) = (est.f12, est.f13.expect("sampled"), est.f23.expect("sampled"));
    let pick = |e: Option<crate::refine::Estimate>| e.map_or(f64::NAN, |e| if f12.method.extrapolated() { e.value } else { e.last });
    let volume = match scene.control {
        Control::Volume(v) => v,
        Control::Pressure(_) => pick(est.volume),
    };
    let morphology = if last.bridge_volumes.iter().all(|v| *v > 0.0) && last.coalescence_margin.iter().all(|m| *m > 0.0) { Morphology::Bridges } else { Morphology::Other };
    let details = RustBridgesDetails {
        model: match b.model {
            Model::Quarter => MeshModel::Quarter,
            Model::Half => MeshModel::Half,
            Model::Full => MeshModel::Full,
        },
        decomposition_residual: last.pairs.residual,
        out_of_plane: last.pairs.out_of_plane,
        bridge_volumes: last.bridge_volumes,
        start_volumes: b.start_volumes,
        filling_angles_deg: last.filling_angles.map(f64::to_degrees),
        coalescence_margin_deg: last.coalescence_margin.map(f64::to_degrees),
        f12_method: crate::evolver::bridge::rule_of(f12.method),
        f12_last_level: f12.last,
        f13_last_level: f13.last,
        f23_last_level: f23.last,
        f12_error: f12.error,
        f13_error: f13.error,
        f23_error: f23.error,
        pressure_last_level: last.pressure,
        energy_last_level: last.energy,
        levels: b
            .levels
            .iter()
            .map(|l| RustBridgesLevelRow {
                level: l.level,
                facets: l.facets,
                f12: l.pairs.f12,
                f13: l.pairs.f13,
                f23: l.pairs.f23,
                decomposition_residual: l.pairs.residual,
                pressure: l.pressure,
                energy: l.energy,
                volume: l.volume,
                bridge_volumes: l.bridge_volumes,
                converged: l.issues.is_empty(),
                termination: format!("{:?}", l.termination),
                iterations: l.iterations,
                relative_residual: l.relative_residual,
                wall_s: l.wall_s,
                issues: l.issues.clone(),
            })
            .collect(),
        stability: b.stability.clone(),
    };
    Ok(Solution {
        engine: EngineKind::Rust,
        morphology,
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: PAIRS.iter().map(|&(i, j)| scene.gap(i, j)).collect(),
        volume,
        pressure: pick(est.pressure),
        energy: pick(est.energy),
        f12: f12.value,
        f13: Some(f13.value),
        f23: Some(f23.value),
        force_vectors: last.force_vectors.iter().map(|f| [f.x, f.y, f.z]).collect(),
        error_estimate: b.force_error(),
        errors: crate::refine::error_bars(&[f12, f13, f23], ForceScale::EachForce, None),
        converged: last.issues.is_empty(),
        termination: b.termination.clone(),
        refinements: Some(last.level),
        facets: Some(last.facets),
        wall_s: t.elapsed().as_secs_f64(),
        evolver_version: None,
        provenance: Provenance { trimer_version: Solution::crate_version(), tol: Some(tol), ..Provenance::default() },
        details: Details::RustBridges(Box::new(details)),
        output: Default::default(),
    })
}
