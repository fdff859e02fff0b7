//! The evolver engine: drives refinement, convergence checks, error estimates
//! and the energy-route cross-check for a scene, through an `EvolverRunner`.
//!
//! Shared machinery sits at this level (runner, dump parser, template filler,
//! datafile pieces in [`surface`], the stability probe); everything specific
//! to one morphology lives in its folder (`bridge`, `bridges`, `trimer`,
//! `dimer`, `chimera`): `datafile.rs` builds its start surface and scripts
//! from `templates/<morphology>/`, `mod.rs` runs and analyses its levels.

pub mod bridge;
pub mod bridges;
pub mod chimera;
pub mod dimer;
pub mod dump;
pub mod faults;
pub(crate) mod protocol;
pub mod runner;
pub mod stability;
pub(crate) mod surface;
pub mod template;
pub mod trimer;

use std::path::PathBuf;
use std::time::Duration;

use crate::evolver::runner::Precision;

/// Everything the evolver engine needs besides the scene, validated by the CLI.
#[derive(Clone, Debug)]
pub struct EvolverOptions {
    /// Explicit binary (from --evolver or TRIMER_EVOLVER); else found by precision.
    pub evolver: Option<PathBuf>,
    pub precision: Precision,
    /// Keep the .fe, .cmd, log and dumps of every run in this directory.
    pub keep: Option<PathBuf>,
    /// Wall-clock limit of one evolver run.
    pub timeout: Duration,
    /// Target relative accuracy of the forces.
    pub tol: f64,
    /// Model the whole surface instead of using mirror planes.
    pub full: bool,
    /// Also compute F12 by the energy route (dE/ds at fixed V).
    pub check_energy: bool,
    /// Refinement cap.
    pub max_refinements: u32,
    /// Hand out the finest level's surface in the solution
    /// ([`crate::solution::Output::surface`]).
    pub surface: bool,
}

impl Default for EvolverOptions {
    fn default() -> Self {
        EvolverOptions {
            evolver: None,
            precision: Precision::Double,
            keep: None,
            timeout: Duration::from_secs(600),
            tol: 1e-3,
            full: false,
            check_energy: false,
            max_refinements: 5,
            surface: false,
        }
    }
}

use crate::error::{Result, TrimerError};
use crate::evolver::runner::EvolverRunner;
use crate::scene::Scene;
use crate::solution::Solution;

/// Solves a scene with Surface Evolver through `runner`: the one place that
/// picks a morphology's driver (the engine interface, [`crate::engine`],
/// checks first that the scene and options are supported).
pub fn solve(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<Solution> {
    use crate::scene::Morphology;
    match (scene.beads.len(), scene.morphology) {
        (2, _) => bridge::solve(scene, opts, runner),
        (3, Morphology::Bridges) => bridges::solve(scene, opts, runner),
        (3, Morphology::Chimera) => chimera::solve(scene, opts, runner),
        (3, Morphology::Dimer) => dimer::solve(scene, opts, runner, std::time::Instant::now()),
        (3, _) => trimer::solve(scene, opts, runner),
        (n, _) => Err(TrimerError::invalid("beads", n, "the evolver engine handles two or three beads")),
    }
}

/// Where an evolver result came from: binary, version, tolerance, kept files.
pub(crate) fn provenance(runner: &dyn EvolverRunner, opts: &EvolverOptions) -> crate::solution::Provenance {
    crate::solution::Provenance {
        trimer_version: Solution::crate_version(),
        evolver_binary: runner.binary().map(|p| p.display().to_string()),
        evolver_version: runner.version(),
        tol: Some(opts.tol),
        kept_in: opts.keep.as_ref().map(|p| p.display().to_string()),
    }
}

/// Geometry checks on a level's mesh, shared by the evolver drivers:
/// contact-line vertices on their sphere, every other vertex outside every
/// bead. `bead_of` maps an evolver constraint number to the bead whose sphere
/// it is (None for planes and guards). Violations are errors.
pub(crate) fn check_geometry(
    mesh: &crate::mesh::Mesh,
    scene: &Scene,
    level: u32,
    bead_of: impl Fn(usize) -> Option<usize>,
) -> Result<()> {
    for v in &mesh.vertices {
        let on: Vec<usize> = v.constraints.iter().filter_map(|&c| bead_of(c)).collect();
        for (b, bead) in scene.beads.iter().enumerate() {
            let d = (v.pos - bead.center).norm();
            if on.contains(&b) {
                if (d - bead.radius).abs() > 1e-8 {
                    return Err(TrimerError::NotConverged {
                        reason: format!("level {level}: contact-line vertex {} is {:.3e} off bead {}'s sphere", v.id, d - bead.radius, b + 1),
                    });
                }
            } else if d < bead.radius - 1e-9 {
                return Err(TrimerError::NotConverged {
                    reason: format!("level {level}: vertex {} is inside bead {} (distance {d:.9} from its centre)", v.id, b + 1),
                });
            }
        }
    }
    Ok(())
}

/// The scalar results one level of a bridge script prints
/// ([`crate::evolver::protocol::LevelReport`]), with the issues they raise.
pub(crate) struct LevelScalars {
    /// evolver's total energy (E - P V under a fixed pressure).
    pub(crate) total_energy: f64,
    /// The interfacial energy E of the modelled part.
    pub(crate) energy: f64,
    pub(crate) volume: f64,
    pub(crate) pressure: f64,
    pub(crate) facets: usize,
    pub(crate) clock_s: f64,
    pub(crate) issues: Vec<String>,
}

/// Reads level `l`'s scalars; a volume drift under volume control is an error,
/// a hit cycle cap, an unsettled hessian or an evolver warning is an issue.
pub(crate) fn read_level_scalars(log: &str, res: &crate::evolver::dump::Results, scene: &Scene, l: u32) -> Result<LevelScalars> {
    use crate::evolver::protocol::{LevelReport, LevelScalarSet};
    use crate::scene::Control;
    let r = LevelReport::read(res, l)?;
    let (total_energy, volume, pressure) = (r.total_energy, r.volume, r.pressure);
    // with a fixed body pressure evolver's total energy is E - P V
    let energy = match scene.control {
        Control::Volume(_) => total_energy,
        Control::Pressure(_) => total_energy + pressure * volume,
    };
    let mut issues = Vec::new();
    if r.cycle_cap {
        issues.push(format!("level {l}: relaxation hit its cycle cap (last confirming pass changed E by {:.3e} > {:.3e})", r.g_after, r.g_tol));
    }
    if r.hessian_cap {
        issues.push(format!("level {l}: hessian did not settle (last step changed E by {:.3e})", r.hessian_de));
    }
    issues.extend(bridge::log_issues(bridge::level_log(log, l)).into_iter().map(|m| format!("level {l}: {m}")));
    if let Control::Volume(v) = scene.control
        && ((volume - v) / v).abs() > 1e-6
    {
        return Err(TrimerError::NotConverged { reason: format!("level {l}: volume drifted to {volume:.9e}, target {v:.9e}") });
    }
    Ok(LevelScalars { total_energy, energy, volume, pressure, facets: r.facets, clock_s: r.clock_s, issues })
}
