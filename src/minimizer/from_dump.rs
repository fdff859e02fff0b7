//! `trimer solve --engine rust --from-dump FILE`: an evolver trimer or
//! dimer dump, checked against the scene before any work, relaxed in Rust
//! at the scene's control (Newton along the normals, [`super::trimer`]),
//! optionally refined, with the Rust stability verdict on the relaxed dump:
//! "relax evolver's answer and see whether it moves".
//!
//! What is checked ([`load`]), each refusal a
//! [`TrimerError::InvalidInput`] naming the field:
//!
//! - `from-dump`: the file parses as an evolver dump of one body
//!   ([`crate::evolver::dump::parse_dump`]);
//! - `from-dump model`: the dump's model, read off the constraints its
//!   vertices are on (the mirror plane x = 0: quarter; only z = 0: half;
//!   neither: full, [`dump_model`]), is the scene's
//!   ([`ThreeModel::for_scene`]: quarter for s13 = s23, half otherwise,
//!   full with `--full`);
//! - `gaps`: every vertex on a bead's sphere constraint lies on that bead of
//!   the scene (to [`BEAD_TOL`]), so the dump's beads are the scene's;
//! - `theta`: where the dump carries evolver's `ctheta` parameter (the
//!   project's dumps do), cos(theta0) agrees to [`CTHETA_TOL`];
//! - `volume` (volume control): the dump's volume (the mesh's, whole
//!   surface) within one volume step of the rust trimer
//!   ([`crate::evolver::trimer::datafile::VOLUME_STEP`]) of the requested
//!   one; the relaxation then moves it there, as one of the trimer's volume
//!   steps. Farther: refused, the message naming the dump's volume;
//! - the dump's body carries its pressure (evolver's Lagrange multiplier:
//!   the dump's forces are computed at it); under pressure control (the
//!   trimer only) it is within [`PRESSURE_TOL_REL`] of the requested one
//!   (`pressure`).
//!
//! The dump's level is evolver's `level` parameter where the dump has it,
//! else the facet count's (1536 facets per quarter at level 0, times 4 per
//! level; [`dump_level`]); it sets the squeeze tolerance and numbers the
//! levels. `max_refinements` counts refinements above the dump (0: relax
//! the dump's mesh only); by default the levels go to
//! [`super::trimer::DEFAULT_MAX_LEVEL`], at least one refinement.
//!
//! The stability verdict ([`super::stability::details`], both ensembles at
//! fixed V, symmetric modes only in the mirror models) is always the
//! relaxed dump's (none when its relaxation has issues), whatever its size (up to
//! [`super::stability::MAX_DOF`] normal DOFs; a dense O(m^3)
//! eigen-decomposition: measured about 1 s at m = 1600), not the finest
//! level's.

use std::path::Path;
use std::time::Instant;

use super::trimer::{minimizer_model, solution, solve_from_start, solve_from_start_with, trimer_shape, without_guards, Start, DEFAULT_MAX_LEVEL};
use crate::error::{Result, TrimerError};
use crate::evolver::trimer::datafile::{con_sphere, ModelKind, ThreeModel, CON_PLANE_X, CON_PLANE_Z, VOLUME_STEP};
use crate::mesh::Mesh;
use crate::scene::{Control, Morphology, Scene};
use crate::solution::details::Details;
use crate::solution::Solution;

/// A vertex on a bead's sphere constraint farther than this (R) from the
/// scene's bead surface means the dump's beads are elsewhere (evolver keeps
/// constrained vertices to its `CONSTRAINT_TOLERANCE` 1e-12).
pub const BEAD_TOL: f64 = 1e-6;

/// Largest difference of cos(theta0) between the dump's `ctheta` and the
/// scene's.
pub const CTHETA_TOL: f64 = 1e-9;

/// Largest relative difference of the dump's pressure from the requested
/// one at fixed pressure.
pub const PRESSURE_TOL_REL: f64 = 0.02;

/// Facets of the quarter model at level 0 (the evolver trimer's start).
const QUARTER_L0_FACETS: f64 = 1536.0;

/// The model a trimer dump is of, by the mirror constraints its vertices
/// are on.
pub fn dump_model(mesh: &Mesh) -> ModelKind {
    let on = |c: usize| mesh.vertices.iter().any(|v| v.constraints.contains(&c));
    if on(CON_PLANE_X) {
        ModelKind::Quarter
    } else if on(CON_PLANE_Z) {
        ModelKind::Half
    } else {
        ModelKind::Full
    }
}

/// A `PARAMETER name = value` line of an evolver dump.
fn dump_parameter(text: &str, name: &str) -> Option<f64> {
    text.lines().find_map(|l| {
        let rest = l.trim().strip_prefix("PARAMETER")?.trim_start();
        let (n, v) = rest.split_once('=')?;
        (n.trim() == name).then(|| v.trim().parse().ok()).flatten()
    })
}

/// The dump's refinement level: evolver's `level` parameter, else from the
/// facet count of its model.
pub fn dump_level(text: &str, mesh: &Mesh, kind: ModelKind) -> u32 {
    if let Some(l) = dump_parameter(text, "level").filter(|l| *l >= 0.0 && l.fract() == 0.0) {
        return l as u32;
    }
    let per_quarter = mesh.facets.len() as f64 * kind.copies() / 4.0 / QUARTER_L0_FACETS;
    per_quarter.log(4.0).round().max(0.0) as u32
}

/// Reads `path` (or `path.gz`), checks it against `scene` (module doc) and
/// returns the model and the start (guards removed). No relaxation yet.
pub fn load(path: &Path, scene: &Scene, full: bool) -> Result<(ThreeModel, Start)> {
    let t = Instant::now();
    let shown = path.display().to_string();
    let text = crate::evolver::runner::read_recorded(path).map_err(|e| TrimerError::io(path, e))?;
    let not_a_dump = |why: String| TrimerError::invalid("from-dump", &shown, format!("an evolver dump of a trimer or dimer (one body): {why}"));
    let mesh = without_guards(&crate::evolver::dump::parse_dump(&text).map_err(|e| not_a_dump(e.to_string()))?);
    if mesh.bodies.len() != 1 {
        return Err(not_a_dump(format!("it has {} bodies", mesh.bodies.len())));
    }
    let model = ThreeModel::for_scene(scene, full)?;
    let kind = dump_model(&mesh);
    if kind != model.kind {
        let why = match model.kind {
            ModelKind::Quarter => "the scene's model is the quarter (s13 = s23, mirror planes z = 0 and x = 0)",
            ModelKind::Half => "the scene's model is the half (s13 != s23, mirror plane z = 0)",
            ModelKind::Full => "the scene's model is the full surface (--full)",
        };
        return Err(TrimerError::invalid("from-dump model", format!("{kind:?}").to_lowercase(), format!("{why}; give the gaps (or --full) of the dump's model")));
    }
    let gaps = scene.gaps3().map(|g| format!("{},{},{}", g.s12, g.s13, g.s23)).unwrap_or_default();
    let mut on_sphere = 0;
    for (i, b) in scene.beads.iter().enumerate() {
        for v in mesh.vertices.iter().filter(|v| v.constraints.contains(&con_sphere(i))) {
            on_sphere += 1;
            let off = ((v.pos - b.center).norm() - b.radius).abs();
            if off > BEAD_TOL {
                return Err(TrimerError::invalid("gaps", &gaps, format!("the dump's beads: a contact-line vertex of bead {} is {off:.3e} R off the scene's bead (at most {BEAD_TOL:e}); give the dump's gaps", i + 1)));
            }
        }
    }
    if on_sphere == 0 {
        return Err(not_a_dump("no vertex is on a bead (constraints 3, 4, 5)".into()));
    }
    if let Some(ct) = dump_parameter(&text, "ctheta") {
        let want = scene.theta0().cos();
        if (ct - want).abs() > CTHETA_TOL {
            return Err(TrimerError::invalid("theta", scene.theta0_deg, format!("the dump's contact angle, {:.6} deg (its ctheta {ct})", ct.clamp(-1.0, 1.0).acos().to_degrees())));
        }
    }
    let min_model = minimizer_model(scene, &model)?;
    let volume = model.kind.copies() * super::evaluate(&mesh, &min_model)?.volume;
    let Some(dump_pressure) = mesh.bodies[0].pressure else {
        return Err(not_a_dump("its body has no pressure (lagrange_multiplier), which the forces of the dump are computed at".into()));
    };
    match scene.control {
        Control::Volume(v) if (v - volume).abs() > VOLUME_STEP => {
            return Err(TrimerError::invalid("volume", v, format!("within one volume step ({VOLUME_STEP}) of the dump's volume {volume:.6} (give --volume {volume:.6}, or step there from a dump nearer)")));
        }
        Control::Pressure(p) if (p - dump_pressure).abs() > PRESSURE_TOL_REL * dump_pressure.abs() => {
            return Err(TrimerError::invalid("pressure", p, format!("within {PRESSURE_TOL_REL} (relative) of the dump's pressure {dump_pressure:.6} (give --pressure {dump_pressure:.6})")));
        }
        _ => {}
    }
    let level = dump_level(&text, &mesh, kind);
    Ok((model, Start { mesh, level, source: format!("evolver dump {shown} (level {level})"), pressure: dump_pressure, wall_s: t.elapsed().as_secs_f64() }))
}

/// `trimer solve --engine rust --from-dump FILE` for the trimer and the
/// dimer: [`load`], the relaxation and `max_refinements` refinements above
/// the dump ([`solve_from_start`]; the dimer with its own settings), the
/// stability verdict of the relaxed dump.
pub fn solve_scene(scene: &Scene, path: &Path, max_refinements: Option<u32>, tol: f64, full: bool) -> Result<Solution> {
    let t = Instant::now();
    let (model, start) = load(path, scene, full)?;
    let max_level = match max_refinements {
        Some(n) => start.level + n,
        None => DEFAULT_MAX_LEVEL.max(start.level + 1),
    };
    let mut r = match scene.morphology {
        Morphology::Dimer => solve_from_start_with(scene, &model, &start, max_level, tol, super::dimer::dimer_shape, super::dimer::settings())?,
        _ => solve_from_start(scene, &model, &start, max_level, tol, trimer_shape)?,
    };
    let relaxed = &r.levels[0];
    if r.stability.stability_level != Some(start.level) && relaxed.issues.is_empty() {
        let symmetric_only = model.kind != ModelKind::Full;
        r.stability = super::stability::details(&relaxed.analysis.mesh, &minimizer_model(scene, &model)?, start.level, symmetric_only);
    }
    let mut sol = solution(scene, r, &start, tol, t.elapsed().as_secs_f64(), None);
    if let Details::RustThree(d) = &mut sol.details {
        d.from_dump = Some(path.display().to_string());
    }
    Ok(sol)
}
