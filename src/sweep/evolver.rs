//! Evolver sweeps of the two-bead bridge: [`EvolverBridgeSweep`], the
//! [`SweepSolver`] over [`crate::evolver::bridge`] whose hint is the previous
//! converged point's surface.
//!
//! Each point after the first restarts evolver from the previous point's
//! converged level-k dump ([`BridgeHint`]): the script moves the beads to the
//! new gap with the mesh mapped along and sets the new target volume or fixed
//! pressure ([`crate::evolver::bridge::datafile::warm_moves`]), relaxes and
//! Newton-converges at level k, then refines as usual
//! ([`crate::evolver::bridge::run_levels_from`]). k is the finest level minus 3
//! (at least [`WARM_MIN_LEVEL`] = 1), so the error estimate (which uses the
//! last four levels) sees the same levels as after a cold start once the
//! finest level is 4 or more (the default --tol 1e-3 stops at level 4). The hint dump is stored in the sweep's
//! [`HintStore`] (`<out>.warm/<row>.dmp`) before its row, and the row's `warm`
//! text names it, so a resumed sweep restarts from the same surface.
//!
//! Outcomes of a point:
//! - converged, and stable in the scene's ensemble (the driver's Hessian probe;
//!   the 1/8 model tests symmetric modes only): a point;
//! - a physical failure: no start bridge (`NoSolution`), a geometry or
//!   convergence error, an evolver error (exit status, error message, signal),
//!   an unconverged finest level, or an unstable verdict. A warm start that
//!   fails so is retried cold (from the toroid); if the cold start fails too,
//!   the point is a [`DecayKind::Rupture`] (the bridge is lost: past its
//!   rupture gap or volume, or past the pressure fold at fixed P), with both
//!   reasons;
//! - a neck pinched to below [`PINCH_NECK`]: [`DecayKind::MorphologyChanged`]
//!   to [`Morphology::Other`] (two drops), not followed;
//! - anything else (evolver missing, a timeout, I/O, unparsable output): a
//!   [`PointFailure::Error`], which stops the sweep; a rerun resumes.

use std::sync::Arc;
use std::time::Instant;

use super::{Converged, DecayKind, HintStore, PointFailure, SweepSolver};
use crate::evolver::bridge::{solve_from, BridgeOutcome, WarmStart};
use crate::evolver::EvolverOptions;
use crate::error::{progress_text, Result, TrimerError};
use crate::evolver::runner::EvolverRunner;
use crate::scene::{Control, Morphology, Scene};
use crate::solution::details::{Details, PressureRoute};
use crate::solution::EngineKind;

/// Neck radius (free vertex closest to the axis) below which the bridge is
/// taken to have pinched off into two drops.
pub(crate) const PINCH_NECK: f64 = 1e-2;

/// Levels a warm start stays below the previous point's finest level: the
/// estimator uses the last four levels, so a restart at (finest - 3) gives the
/// new point the same four levels a cold start would.
pub(crate) const WARM_LEVELS_BELOW_FINEST: u32 = 3;

/// The coarsest level a warm start uses. Level 0 (12 facets in the 1/8
/// model) carries ordinary steps, but near rupture it fails early: a gap
/// sweep at V = 0.05 (tol 1e-2, levels to 3, bisection to 0.01) located the
/// rupture in [0.375, 0.381] from level-0 starts and in [0.381, 0.3875] from
/// level-1 starts (exact: 0.38816; cold starts fail there at level 0 too).
/// The price: a sweep to level 3 restarts at level 1, so its error estimate
/// sees three levels instead of four (a looser, still honest claim).
pub(crate) const WARM_MIN_LEVEL: u32 = 1;

/// The morphologies an evolver sweep follows: the two-bead bridge only.
pub fn supports_morphology(morphology: Morphology) -> Result<()> {
    match morphology {
        Morphology::Bridge => Ok(()),
        m => Err(TrimerError::ImpossibleMorphology {
            morphology: m.to_string(),
            reason: "evolver sweeps follow only the two-bead bridge (--morphology bridge with --gaps S); three-bead evolver sweeps are not implemented (use --engine axisym for three separate bridges)".into(),
        }),
    }
}

/// The previous converged point's surface, for a warm restart.
#[derive(Clone, Debug, PartialEq)]
pub struct BridgeHint {
    /// The level dump's text.
    pub(crate) dump: Arc<str>,
    /// Its refinement level.
    pub(crate) level: u32,
    /// Gap and control it was converged at.
    pub(crate) gap: f64,
    pub(crate) control: Control,
    /// Whole-surface model.
    pub(crate) full: bool,
    /// Whole-surface energy change from the level below to this one at the
    /// hint's scene (the scale of the warm level's convergence test).
    pub(crate) level_energy_change: Option<f64>,
}

impl BridgeHint {
    fn warm_start(&self) -> WarmStart<'_> {
        WarmStart { dump: &self.dump, level: self.level, gap: self.gap, control: self.control, full: self.full, level_energy_change: self.level_energy_change }
    }

    /// The hint of a solve: its level (finest - 3) dump, at the control of
    /// the evolver state (a pressure found by the volume route is a
    /// fixed-volume state).
    /// `previous`: the hint this point started from; its level energy change
    /// is carried over when this point has no level below the hint's (a
    /// warm-started point begins at that level; the change varies slowly
    /// along a sweep, and without it the next start's first level gets the
    /// strict test and often hits its cycle cap).
    fn of(scene: &Scene, out: &BridgeOutcome, full: bool, previous: Option<&BridgeHint>) -> Option<BridgeHint> {
        let finest = out.run.levels.last()?.level;
        let k = finest.saturating_sub(WARM_LEVELS_BELOW_FINEST).max(WARM_MIN_LEVEL).min(finest);
        let pos = out.run.levels.iter().position(|l| l.level >= k)?;
        let level = &out.run.levels[pos];
        // evolver's energies (E - P V under a fixed pressure), as the script compares them
        let level_energy_change = pos
            .checked_sub(1)
            .map(|i| level.total_energy - out.run.levels[i].total_energy)
            .or_else(|| previous.filter(|p| p.level == level.level).and_then(|p| p.level_energy_change));
        let by_volume = out.solution.details.evolver_bridge().and_then(|d| d.pressure_control) == Some(PressureRoute::VolumeSecant);
        let control = if by_volume {
            Control::Volume(out.solution.volume)
        } else {
            scene.control
        };
        Some(BridgeHint { dump: Arc::from(level.dump.as_str()), level: level.level, gap: scene.gap(0, 1), control, full, level_energy_change })
    }
}

/// How a point was started.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// From the toroid (no usable hint, or warm starts off).
    Cold,
    /// From the previous point's surface.
    Warm,
    /// The warm start failed; then from the toroid.
    WarmThenCold,
}

/// One solver call of a sweep, for the summary and the tests.
#[derive(Clone, Debug, PartialEq)]
pub struct PointRecord {
    pub(crate) gap: f64,
    pub(crate) control: Control,
    pub start: Start,
    /// Wall time of the whole call (both attempts), seconds.
    pub wall_s: f64,
    /// F12 and its claimed relative error, when the point converged.
    pub(crate) f12: Option<f64>,
    pub error_estimate: Option<f64>,
    /// Finest level, and the level the (last) attempt started at.
    pub(crate) finest_level: Option<u32>,
    pub(crate) first_level: Option<u32>,
    /// Why the point failed (empty if it did not).
    pub(crate) failure: String,
}

/// The evolver two-bead bridge as a sweep solver.
pub struct EvolverBridgeSweep<R: EvolverRunner> {
    pub(crate) opts: EvolverOptions,
    pub runner: R,
    /// Restart each point from the previous one's surface (false: every point
    /// cold, to measure what warm starts save).
    pub(crate) warm: bool,
    /// One record per solver call, in order.
    pub log: Vec<PointRecord>,
}

impl<R: EvolverRunner> EvolverBridgeSweep<R> {
    pub fn new(opts: EvolverOptions, runner: R, warm: bool) -> Self {
        EvolverBridgeSweep { opts, runner, warm, log: Vec::new() }
    }

    /// The settings that change results, for the sweep header
    /// ([`super::SweepSpec::engine_settings`]).
    pub fn settings(&self) -> serde_json::Value {
        serde_json::json!({
            "tol": self.opts.tol,
            "max_refinements": self.opts.max_refinements,
            "model": if self.opts.full { "full" } else { "eighth" },
            "precision": self.opts.precision,
            "warm_starts": self.warm,
        })
    }
}

/// A failed attempt: physical (the bridge is not there) or not (stop the sweep).
enum Failed {
    Physical { kind: DecayKind, reason: String, new_morphology: Option<Morphology> },
    Fatal(TrimerError),
}

fn physical(reason: String) -> Failed {
    Failed::Physical { kind: DecayKind::Rupture, reason, new_morphology: None }
}

/// Classifies one solve of the bridge driver (see the module docs).
fn classify(result: Result<BridgeOutcome>) -> std::result::Result<BridgeOutcome, Failed> {
    let out = match result {
        Ok(out) => out,
        Err(TrimerError::NoSolution(r)) => return Err(physical(format!("no bridge: {r}"))),
        Err(TrimerError::NotConverged { reason }) => return Err(physical(format!("not converged: {reason}"))),
        Err(e @ TrimerError::BlowUp { .. }) => return Err(physical(e.to_string())),
        Err(TrimerError::EvolverFailed { job, reason, last_progress, .. }) => return Err(physical(format!("evolver run {job} failed: {reason}{}", progress_text(&last_progress)))),
        Err(e) => return Err(Failed::Fatal(e)),
    };
    let sol = &out.solution;
    if !sol.converged {
        return Err(physical(format!("not converged: {:?}", sol.termination)));
    }
    let neck = sol.details.evolver_bridge().map_or(f64::INFINITY, |d| d.neck_radius);
    if neck < PINCH_NECK {
        return Err(Failed::Physical {
            kind: DecayKind::MorphologyChanged,
            reason: format!("the neck pinched off (radius {neck:.3e} < {PINCH_NECK}): two drops"),
            new_morphology: Some(Morphology::Other),
        });
    }
    if out.stable() == Some(false) {
        let st = &out.stability[0];
        return Err(physical(format!(
            "unstable at fixed {} (Hessian index {}, lowest eigenvalue {:.4e}, level {}{})",
            if st.ensemble == crate::evolver::stability::Ensemble::Volume { "V" } else { "P" },
            st.index,
            st.lowest_eigenvalue,
            out.stability_level.unwrap_or(0),
            if st.symmetric_modes_only { ", symmetric modes" } else { "" }
        )));
    }
    Ok(out)
}

impl<R: EvolverRunner> EvolverBridgeSweep<R> {
    fn attempt(&self, scene: &Scene, warm: Option<&BridgeHint>) -> std::result::Result<BridgeOutcome, Failed> {
        let ws = warm.map(BridgeHint::warm_start);
        classify(solve_from(scene, &self.opts, &self.runner, ws.as_ref()))
    }
}

impl<R: EvolverRunner> SweepSolver for EvolverBridgeSweep<R> {
    type Hint = BridgeHint;

    fn engine(&self) -> EngineKind {
        EngineKind::Evolver
    }

    fn supports(&self, morphology: Morphology) -> Result<()> {
        supports_morphology(morphology)
    }

    /// The finest level's surface, unfolded by the sweep runner.
    fn exports_surfaces(&self) -> Result<()> {
        Ok(())
    }

    fn solve_point_with_surface(&mut self, scene: &Scene, hint: Option<&BridgeHint>) -> std::result::Result<Converged<BridgeHint>, PointFailure> {
        let was = std::mem::replace(&mut self.opts.surface, true);
        let r = self.solve_point(scene, hint);
        self.opts.surface = was;
        r
    }

    fn solve_point(&mut self, scene: &Scene, hint: Option<&BridgeHint>) -> std::result::Result<Converged<BridgeHint>, PointFailure> {
        let t0 = Instant::now();
        let warm = hint.filter(|h| self.warm && h.warm_start().fits(scene, &self.opts));
        let mut record = PointRecord {
            gap: scene.gap(0, 1),
            control: scene.control,
            start: if warm.is_some() { Start::Warm } else { Start::Cold },
            wall_s: 0.0,
            f12: None,
            error_estimate: None,
            finest_level: None,
            first_level: None,
            failure: String::new(),
        };
        let mut result = self.attempt(scene, warm);
        let mut warm_failure = None;
        if let (Err(Failed::Physical { reason, .. }), Some(_)) = (&result, warm) {
            warm_failure = Some(reason.clone());
            record.start = Start::WarmThenCold;
            result = self.attempt(scene, None);
        }
        record.wall_s = t0.elapsed().as_secs_f64();
        let outcome = match result {
            Ok(out) => {
                record.f12 = Some(out.solution.f12);
                record.error_estimate = Some(out.solution.error_estimate);
                record.finest_level = out.run.levels.last().map(|l| l.level);
                record.first_level = out.run.levels.first().map(|l| l.level);
                let started_from = if record.start == Start::Warm { warm } else { None };
                match BridgeHint::of(scene, &out, self.opts.full, started_from) {
                    Some(hint) => {
                        let mut solution = out.solution;
                        if let (Some(w), Details::EvolverBridge(d)) = (&warm_failure, &mut solution.details) {
                            d.sweep.warm_start_failure = Some(w.clone());
                        }
                        Ok(Converged { solution, hint })
                    }
                    None => Err(PointFailure::Error(TrimerError::NotConverged { reason: "the bridge driver returned no levels".into() })),
                }
            }
            Err(Failed::Physical { kind, reason, new_morphology }) => {
                let reason = match &warm_failure {
                    Some(w) => format!("warm start: {w}; cold start: {reason}"),
                    None => reason,
                };
                record.failure = reason.clone();
                Err(PointFailure::Decay { kind, reason, new_morphology, unstable: None })
            }
            Err(Failed::Fatal(e)) => {
                record.failure = e.to_string();
                Err(PointFailure::Error(e))
            }
        };
        self.log.push(record);
        outcome
    }

    /// Not used: the hint is stored with [`SweepSolver::store_hint`].
    fn encode_hint(&self, hint: &BridgeHint) -> String {
        hint_text("", hint)
    }

    fn store_hint(&mut self, hint: &BridgeHint, store: &HintStore) -> Result<String> {
        let name = format!("{}.dmp", store.row());
        store.write(&name, &hint.dump)?;
        Ok(hint_text(&name, hint))
    }

    fn load_hint(&self, text: &str, store: &HintStore) -> Option<BridgeHint> {
        let mut dump = None;
        let (mut level, mut gap, mut control, mut full, mut de) = (None, None, None, None, None);
        for word in text.split_whitespace() {
            let (k, v) = word.split_once('=')?;
            match k {
                "dump" => dump = Some(v.to_string()),
                "level" => level = v.parse().ok(),
                "gap" => gap = v.parse().ok(),
                "volume" => control = v.parse().ok().map(Control::Volume),
                "pressure" => control = v.parse().ok().map(Control::Pressure),
                "model" => full = Some(v == "full"),
                "de" => de = Some(if v == "none" { None } else { Some(v.parse().ok()?) }),
                _ => return None,
            }
        }
        let dump = store.read(&dump?).ok()?;
        Some(BridgeHint { dump: Arc::from(dump.as_str()), level: level?, gap: gap?, control: control?, full: full?, level_energy_change: de? })
    }
}

/// The one-line `warm` text of a stored hint.
fn hint_text(name: &str, h: &BridgeHint) -> String {
    let control = match h.control {
        Control::Volume(v) => format!("volume={v}"),
        Control::Pressure(p) => format!("pressure={p}"),
    };
    let de = h.level_energy_change.map_or("none".to_string(), |d| d.to_string());
    format!("dump={name} level={} gap={} {control} model={} de={de}", h.level, h.gap, if h.full { "full" } else { "eighth" })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evolver::runner::FnRunner;

    fn solver() -> EvolverBridgeSweep<impl EvolverRunner> {
        let r = FnRunner::new(|_: &crate::evolver::runner::EvolverJob| Err(TrimerError::NotConverged { reason: "no runs here".into() }));
        EvolverBridgeSweep::new(EvolverOptions::default(), r, true)
    }

    #[test]
    fn hints_round_trip_through_their_file() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("gap.csv");
        let store = HintStore::new(&out, 7);
        assert_eq!(store.dir(), dir.path().join("gap.csv.warm"));
        let mut s = solver();
        for control in [Control::Volume(0.1 / 3.0), Control::Pressure(-4.336720391054772)] {
            let h = BridgeHint { dump: Arc::from("// a dump\nvertices\n"), level: 1, gap: 0.1 + 0.2, control, full: false, level_energy_change: Some(-1.0 / 3.0) };
            let text = s.store_hint(&h, &store).unwrap();
            assert!(!text.contains('\n') && text.starts_with("dump=7.dmp "), "{text}");
            assert_eq!(std::fs::read_to_string(store.dir().join("7.dmp")).unwrap(), "// a dump\nvertices\n");
            assert_eq!(s.load_hint(&text, &store), Some(h), "{text}");
        }
        // a missing file or foreign text: no hint (the point starts cold)
        assert_eq!(s.load_hint("dump=8.dmp level=1 gap=0.1 volume=0.05 model=eighth de=none", &store), None);
        assert_eq!(s.load_hint("P=-4", &store), None);
        assert!(store.path("../x").is_err());
    }

    #[test]
    fn failures_are_classified() {
        let phys = |r: Result<BridgeOutcome>| matches!(classify(r), Err(Failed::Physical { kind: DecayKind::Rupture, .. }));
        assert!(phys(Err(TrimerError::NoSolution("beyond rupture".into()))));
        assert!(phys(Err(TrimerError::NotConverged { reason: "vertex inside bead 2".into() })));
        assert!(phys(Err(TrimerError::EvolverFailed { job: "bridge_warm".into(), reason: "exit 189".into(), last_progress: None, log_tail: String::new(), fault: None })));
        assert!(phys(Err(TrimerError::BlowUp { level: 2, energy: f64::NAN, volume: 0.05 })));
        for fatal in [
            TrimerError::EvolverTimeout { job: "bridge".into(), seconds: 1.0, log_tail: String::new() },
            TrimerError::EvolverNotFound { binary: "evolver".into(), detail: String::new() },
            TrimerError::Parse { what: "x".into(), log_tail: String::new() },
        ] {
            assert!(matches!(classify(Err(fatal)), Err(Failed::Fatal(_))));
        }
        assert!(solver().supports(Morphology::Bridges).unwrap_err().to_string().contains("three-bead evolver sweeps are not implemented"));
    }
}
