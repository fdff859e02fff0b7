//! The unstable two-bead bridge (`--branch unstable`) by Surface Evolver.
//!
//! The small-neck bridge is a saddle of the energy: at fixed volume its
//! Hessian has one negative eigenvalue (the neck thinning at constant
//! volume); at fixed pressure it is the other root of P(V) at that gap, with
//! index 1 + [dP/dV < 0 along the family] (Haynsworth, see
//! [`crate::evolver::stability`]). Relaxation cannot find it; every descent
//! step (`g`, `hessian_seek`'s line search, vertex averaging) slides off it
//! to the stable bridge or to rupture. This module owns the protocol that
//! does find it and the checks that it did:
//! 1. the start surface samples the exact unstable profile at the scene's
//!    volume ([`super::datafile::datafile_on`] with
//!    [`Branch::Unstable`]: the same 1/8 model, meridian and azimuth rule as
//!    the stable bridge);
//! 2. every level (the first run levels 0..=[`super::FIRST_LEVELS`], each
//!    further run one refinement of the last dump) is converged by plain
//!    `hessian` steps along the datafile's radial special normal
//!    ([`super::datafile::saddle_script`]): Newton goes to the critical
//!    point it starts next to, whatever its index. Measured at theta0 5,
//!    s 0.3, V 0.05: |dE| falls 1e-3, 3e-6, 3e-12 within three steps of a
//!    refinement, with index 1 at every step of every level;
//! 3. after Newton the level's inertia (`eigenprobe 0`, same normal field,
//!    the scene's ensemble) is printed; a level whose negative count is not
//!    the exact family's prediction ([`expected_index`]) is not converged
//!    ([`index_issue`]): it is some other critical point, and the solve
//!    stops refining;
//! 4. the finest level small enough is probed as the stable bridge is
//!    ([`super::probe_stability`]: ritz eigenvalues; a fixed-volume state in
//!    both ensembles), and every block's index must be the prediction
//!    ([`crate::evolver::stability::axisym_predicted_index`]).
//!
//! Anything else is a typed [`TrimerError::NotConverged`] naming the request,
//! never a number of another state: a level Newton did not settle (necks
//! thinner than the mesh resolves, e.g. the neck of radius 0.0031 at
//! theta0 5, s 0.1, V 0.05, where Newton diverges on the 1/8 mesh from
//! level 0: [`neck_note`] says so), a wrong index, or a probe without a
//! verdict.
//!
//! Not here: fixed pressure, `--full`, warm starts and `--check-energy`
//! (refused by [`crate::engine::Engine::supports`] before any work; fixed
//! pressure by [`solve`] too, [`PRESSURE_REFUSAL`]). At fixed pressure the
//! body keeps P and there is no volume constraint; the same protocol found
//! the saddle at theta0 5, s 0.38, P 1.5805 (F12 0.491273 at level 2 against
//! the exact 0.491437, index 1 at fixed P), but at s 0.3, P 1.9842 (the
//! exact unstable bridge of V 0.05) level 0 converged to a discrete saddle
//! of V 0.027 and Newton diverged from its refinement (vertex inside a
//! bead), with n_phi 3 and 6 alike: near rupture P(V) is too flat for the
//! coarse levels' discretisation error. The way to it is the volume route
//! the stable branch takes for dP/dV < 0 (a secant on V of fixed-volume
//! saddle solves, probed in both ensembles), not yet built. The whole
//! surface (`--full`) has modes the exact family does not predict (liquid
//! moving from one half to the other), so the index check would not be a
//! check; the energy route's re-convergence and a warm start's move both
//! descend. The rust engine's unstable bridge is at fixed volume too: its
//! neck-pinned pre-relaxation ([`crate::minimizer::bridge`]) slides off at
//! fixed pressure, where the saddle has index 2 in the cases tried.

use crate::axisym::Branch;
use crate::error::{Result, TrimerError};
use crate::evolver::dump::Results;
use crate::evolver::runner::EvolverRunner;
use crate::evolver::stability::{axisym_predicted_index, Ensemble};
use crate::evolver::EvolverOptions;
use crate::scene::{Control, Scene};
use crate::solution::Solution;

/// Why fixed pressure is refused (see the module doc).
pub(crate) const PRESSURE_REFUSAL: &str =
    "at fixed pressure Newton from the exact profile diverges near rupture (theta0 5, s 0.3) on the coarse levels; give --volume, or use --engine axisym";

/// The request as the unstable-branch errors of both mesh engines name it:
/// `--branch unstable (gap s, theta0 t deg, V = v)`, the gap without the
/// float noise of the bead placement (0.1, not 0.10000000000000009).
pub(crate) fn asked(scene: &Scene) -> String {
    let gap = (scene.gap(0, 1) * 1e12).round() / 1e12;
    format!("--branch unstable (gap {gap}, theta0 {} deg, {})", scene.theta0_deg, scene.control)
}

/// Necks thinner than this are not resolved by the 1/8 mesh of either mesh
/// engine (measured: 0.042 at theta0 5, s 0.3, V 0.05 converges, 0.0031 at
/// s 0.1 diverges from level 0).
pub(crate) const THINNEST_RESOLVED_NECK: f64 = 0.04;

/// What the errors say about the exact unstable bridge's neck.
pub(crate) fn neck_note(neck_radius: f64) -> String {
    if neck_radius < THINNEST_RESOLVED_NECK {
        format!("the exact unstable bridge has neck radius {neck_radius:.4}, thinner than the 1/8 mesh resolves (about {THINNEST_RESOLVED_NECK}): use --engine axisym for this one")
    } else {
        format!("the exact unstable bridge has neck radius {neck_radius:.4}")
    }
}

/// The Hessian index of the exact unstable bridge of `scene` in the
/// scene's own ensemble ([`axisym_predicted_index`]: 1 at fixed volume; at
/// fixed pressure 1 + [dP/dV < 0 along the family]).
pub(crate) fn expected_index(scene: &Scene) -> Result<usize> {
    let exact = crate::axisym::solve_bridge(scene.gap(0, 1), scene.theta0(), scene.control, Branch::Unstable)?;
    let (v, p) = axisym_predicted_index(&exact);
    Ok(match Ensemble::of(scene.control) {
        Ensemble::Volume => v,
        Ensemble::Pressure => p,
    })
}

/// The issue of level `level` from its printed Hessian inertia
/// (`saddle_index_<level>`, in the ensemble of `control`): None when it is
/// `want` ([`expected_index`]).
pub(crate) fn index_issue(res: &Results, level: u32, want: usize, control: Control) -> Result<Option<String>> {
    let n = res.get(&format!("saddle_index_{level}"))?;
    Ok((n != want as f64).then(|| {
        format!("level {level}: Hessian index {n} after Newton at fixed {} (the unstable bridge has index {want}): another critical point", Ensemble::of(control))
    }))
}

/// Solves the unstable bridge of a two-bead, volume-controlled `scene` (1/8
/// model; fixed pressure is refused, [`PRESSURE_REFUSAL`]) and checks it is the unstable bridge (see the module doc); the
/// solution's details say `branch: unstable`.
pub fn solve(scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner) -> Result<Solution> {
    let asked = asked(scene);
    if matches!(scene.control, Control::Pressure(_)) {
        return Err(TrimerError::Unsupported { engine: crate::solution::EngineKind::Evolver.to_string(), what: "--branch unstable with --pressure".into(), reason: PRESSURE_REFUSAL.into() });
    }
    if opts.full || opts.check_energy {
        return Err(TrimerError::invalid("branch", "unstable", "evolver's unstable bridge is solved in the 1/8 model without the energy route (no --full, no --check-energy)"));
    }
    let exact = crate::axisym::solve_bridge(scene.gap(0, 1), scene.theta0(), scene.control, Branch::Unstable)?;
    let neck = neck_note(exact.neck_radius);
    let out = match super::solve_on(scene, opts, runner, None, Branch::Unstable) {
        Ok(out) => out,
        Err(TrimerError::NotConverged { reason }) => return Err(TrimerError::NotConverged { reason: format!("{asked}: {reason}; {neck}") }),
        Err(e) => return Err(e),
    };
    let last = out.run.levels.last().expect("levels");
    if !last.converged() {
        return Err(TrimerError::NotConverged {
            reason: format!("{asked}: evolver's Newton did not converge to the unstable bridge at level {}: {}; {neck}", last.level, last.issues.join("; ")),
        });
    }
    let (want_v, want_p) = axisym_predicted_index(&exact);
    if out.stability.is_empty() {
        let why = match &out.solution.details {
            crate::solution::details::Details::EvolverBridge(d) => d.stability.stability_error.clone(),
            _ => None,
        };
        return Err(TrimerError::NotConverged {
            reason: format!("{asked}: the stability probe that checks the result is the unstable bridge gave no verdict ({})", why.as_deref().unwrap_or("no converged level to probe")),
        });
    }
    for st in &out.stability {
        let want = match st.ensemble {
            Ensemble::Volume => want_v,
            Ensemble::Pressure => want_p,
        };
        if st.index != want {
            return Err(TrimerError::NotConverged {
                reason: format!(
                    "{asked}: evolver converged to a state with Hessian index {} at fixed {} (lowest eigenvalue {:.4e} at level {}); the unstable bridge has index {want}: not the unstable bridge",
                    st.index,
                    st.ensemble,
                    st.lowest_eigenvalue,
                    out.stability_level.unwrap_or(0)
                ),
            });
        }
    }
    Ok(out.solution)
}
