//! One interface for every engine, and the one place that picks an engine.
//!
//! An engine turns a [`Request`] (a validated [`Scene`] plus the solve
//! [`Options`] as the user gave them) into a [`Solution`]. Each engine says
//! first, in [`Engine::supports`], whether it can honour the whole request:
//! the bead count, the morphology, the control and every option that was
//! set. That check runs before any work starts, so an unsupported request is
//! refused with [`TrimerError::Unsupported`] naming the engine and what it
//! cannot do, and no option is ever ignored silently.
//!
//! | engine | scenes | options it honours |
//! |---|---|---|
//! | [`Axisym`] (exact) | two-bead bridge; three separate bridges | `tol` (met to 1e-10), `branch`, `surface` (surfaces of revolution) |
//! | [`Evolver`] | bridge, bridges, trimer, dimer, chimera | `tol`, `max_refinements`, `full`, `check_energy`, `keep`, `timeout`, `surface` (the finest level's dump); `branch` (bridge, 1/8 model, fixed V: Newton alone from the exact unstable profile) (per morphology: [`Evolver::supports`]) |
//! | [`Rust`] (built-in minimizer) | two-bead bridge; three separate bridges; trimer, dimer (the trimer in its mirror models and the dimer from their own Rust starts, no evolver; the trimer at either control, the dimer at fixed V; the trimer with `--full` from an evolver level-0 start) | `tol`, `max_refinements`; `branch` (bridge: saddle-mode Newton from the exact unstable profile); `full` (three bridges, trimer); `keep`, `timeout` (the trimer's `--full` evolver start); `surface` (bridge, trimer, dimer) |
//!
//! Adding an engine: implement [`Engine`] here (or in the engine's module),
//! add its [`EngineKind`] and a line to [`for_kind`] and to the table above.
//! Adding an evolver morphology: a folder `src/evolver/<morphology>/`
//! (`datafile.rs`: start surface and scripts from `templates/<morphology>/`;
//! `mod.rs`: its run and level analysis), a line in [`crate::evolver::solve`],
//! its row in [`Evolver::supports`], a generated reference file in `fe/`
//! (with its line in `tests/fe_sync.rs`) and its tests.

use std::path::PathBuf;
use std::time::Duration;

use crate::axisym::Branch;
use crate::error::{Result, TrimerError};
use crate::evolver::runner::{EvolverRunner, Precision, ProcessRunner};
use crate::evolver::EvolverOptions;
use crate::scene::{Control, Morphology, Scene};
use crate::solution::{EngineKind, Solution};

/// Default relative accuracy asked of the forces.
pub const DEFAULT_TOL: f64 = 1e-3;

/// Default cap on refinement levels of the mesh engines.
pub const DEFAULT_MAX_REFINEMENTS: u32 = 5;

/// Default wall-clock limit of one evolver run.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(600);

/// The options of one solve as the user gave them: `None` (or `false`) means
/// not given, so the engine's default applies; a given option must be
/// honoured or refused ([`Engine::supports`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Target relative accuracy of the forces, in (0, 1).
    pub tol: f64,
    /// Cap on refinement levels (mesh engines).
    pub max_refinements: Option<u32>,
    /// Which axisymmetric bridge: the stable one (default) or the unstable one.
    pub branch: Branch,
    /// Model the whole surface instead of using mirror planes (evolver).
    pub full: bool,
    /// Also compute F12 by the energy route, dE/ds at fixed V (evolver).
    pub check_energy: bool,
    /// Keep every evolver run's files in this directory.
    pub keep: Option<PathBuf>,
    /// Wall-clock limit of one evolver run.
    pub timeout: Option<Duration>,
    /// Hand out the converged liquid surface in
    /// [`crate::solution::Output::surface`] (`--export-mesh`, `--render`).
    pub surface: bool,
    /// Start from this evolver dump, relaxed in Rust (`--from-dump`, the
    /// rust trimer and dimer: [`crate::minimizer::from_dump`]); then
    /// `max_refinements` counts refinements above the dump, 0 allowed.
    pub from_dump: Option<PathBuf>,
}

impl Default for Options {
    fn default() -> Self {
        Options { tol: DEFAULT_TOL, max_refinements: None, branch: Branch::Stable, full: false, check_energy: false, keep: None, timeout: None, surface: false, from_dump: None }
    }
}

impl Options {
    /// Checks the ranges every engine shares; names the field on failure.
    pub fn validate(&self) -> Result<()> {
        if !(self.tol.is_finite() && self.tol > 0.0 && self.tol < 1.0) {
            return Err(TrimerError::invalid("tol", self.tol, "must be in (0, 1) (relative accuracy of the forces)"));
        }
        if let Some(m) = self.max_refinements
            && self.from_dump.is_some()
            && m > 3
        {
            return Err(TrimerError::invalid("max-refinements", m, "with --from-dump: refinements above the dump's level, in [0, 3] (0: relax the dump's mesh only)"));
        }
        if let Some(m) = self.max_refinements
            && self.from_dump.is_none()
            && !(1..=8).contains(&m)
        {
            return Err(TrimerError::invalid("max-refinements", m, "must be in [1, 8] (an error estimate needs two levels; level 8 of a trimer does not fit in memory)"));
        }
        if let Some(t) = self.timeout
            && t.is_zero()
        {
            return Err(TrimerError::invalid("timeout", t.as_secs_f64(), "must be a positive number of seconds"));
        }
        Ok(())
    }

    /// The evolver engine's options: what was given, defaults for the rest.
    pub fn evolver(&self) -> EvolverOptions {
        EvolverOptions {
            keep: self.keep.clone(),
            timeout: self.timeout.unwrap_or(DEFAULT_TIMEOUT),
            tol: self.tol,
            full: self.full,
            check_energy: self.check_energy,
            max_refinements: self.max_refinements.unwrap_or(DEFAULT_MAX_REFINEMENTS),
            surface: self.surface,
            ..EvolverOptions::default()
        }
    }
}

/// One scene to solve and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    pub scene: Scene,
    pub options: Options,
}

impl Request {
    /// A request with the default options.
    pub fn new(scene: Scene) -> Request {
        Request { scene, options: Options::default() }
    }
}

/// An engine: what it supports, and how it solves one scene.
pub trait Engine {
    /// Which engine this is (recorded in every [`Solution`]).
    fn kind(&self) -> EngineKind;

    /// Whether this engine can honour the whole request; an
    /// [`TrimerError::Unsupported`] naming what it cannot do otherwise.
    /// Runs nothing.
    fn supports(&self, request: &Request) -> Result<()>;

    /// Solves a request that [`Engine::supports`] accepted.
    fn solve(&self, request: &Request) -> Result<Solution>;
}

/// Validates the options and the scene's physics, asks the engine whether it
/// supports the request, then solves it: the order every caller should use.
pub fn solve(engine: &dyn Engine, request: &Request) -> Result<Solution> {
    request.options.validate()?;
    // physically impossible requests, refused from the physics before any
    // work and before any engine's own limits (the physics is the same for all)
    request.scene.check_physics()?;
    engine.supports(request)?;
    let mut sol = engine.solve(request)?;
    // Engines whose surface costs nothing to keep always hand it out; drop it unless asked.
    if !request.options.surface {
        sol.output.surface = None;
    }
    Ok(sol)
}

/// Where the evolver engine gets its runner: one given (tests pass a replay
/// or a fake), or the process runner located when the first job runs, so
/// that [`Engine::supports`] refuses a request before anything is looked up.
pub enum RunnerSource {
    Given(Box<dyn EvolverRunner>),
    /// [`ProcessRunner::locate`]: an explicit binary, else one found on PATH
    /// by precision; `keep` is created if missing.
    Locate { binary: Option<PathBuf>, precision: Precision, keep: Option<PathBuf> },
}

/// The engine of a kind (`evolver` is used by the evolver engine only).
pub fn for_kind(kind: EngineKind, evolver: RunnerSource) -> Result<Box<dyn Engine>> {
    Ok(match kind {
        EngineKind::Axisym => Box::new(Axisym),
        EngineKind::Rust => Box::new(Rust { evolver }),
        EngineKind::Evolver => Box::new(Evolver { runner: evolver }),
        EngineKind::ClosedForm => {
            return Err(unsupported(kind, "solve", "the closed-form models have their own command: `trimer closed-form`"));
        }
    })
}

fn unsupported(engine: EngineKind, what: impl Into<String>, reason: impl Into<String>) -> TrimerError {
    TrimerError::Unsupported { engine: engine.to_string(), what: what.into(), reason: reason.into() }
}

/// The name [`Engine::supports`] uses for [`Options::surface`]: an engine
/// without a surface to hand out refuses it under this name.
pub const SURFACE_OPTION: &str = "--export-mesh/--render";

/// The name [`Engine::supports`] uses for [`Options::from_dump`].
pub const FROM_DUMP_OPTION: &str = "--from-dump";

/// Refuses every option in `given` that was set (for engines that have no
/// use for them).
fn refuse_given(engine: EngineKind, o: &Options, allowed: &[&str]) -> Result<()> {
    let given = [
        ("--max-refinements", o.max_refinements.is_some()),
        ("--full", o.full),
        ("--check-energy", o.check_energy),
        ("--keep", o.keep.is_some()),
        ("--timeout", o.timeout.is_some()),
        ("--branch unstable", o.branch == Branch::Unstable),
        (SURFACE_OPTION, o.surface),
        (FROM_DUMP_OPTION, o.from_dump.is_some()),
    ];
    for (name, set) in given {
        if set && !allowed.contains(&name) {
            let reason = match engine {
                EngineKind::Axisym => "the exact engine solves an ODE, with no mesh, no evolver run and no refinement levels",
                EngineKind::Rust => "the built-in minimizer relaxes its mesh in process, refining level by level",
                _ => "not an option of this engine",
            };
            let reason = if name == FROM_DUMP_OPTION {
                "an evolver dump is relaxed by the built-in minimizer, for the trimer and the dimer only (--engine rust)"
            } else if name == "--branch unstable" {
                match engine {
                    EngineKind::Rust => "this morphology is relaxed to a minimum of the energy, and the unstable state is a saddle; the unstable branch is solved for the two-bead bridge only (--engine rust or axisym)",
                    _ => "it relaxes to a minimum of the energy, and the unstable state is a saddle; the unstable branch is solved for the two-bead bridge only (--engine evolver, rust or axisym)",
                }
            } else {
                reason
            };
            return Err(unsupported(engine, name, reason));
        }
    }
    Ok(())
}

/// The exact axisymmetric engine ([`crate::axisym`]).
pub struct Axisym;

impl Engine for Axisym {
    fn kind(&self) -> EngineKind {
        EngineKind::Axisym
    }

    fn supports(&self, r: &Request) -> Result<()> {
        match (r.scene.beads.len(), r.scene.morphology) {
            (2, Morphology::Bridge) | (3, Morphology::Bridges) => {}
            (_, m) => {
                return Err(unsupported(
                    self.kind(),
                    format!("the {m} morphology"),
                    "the axisymmetric engine models separate pendular bridges only: two beads, or three with --morphology bridges (use --engine evolver)",
                ));
            }
        }
        refuse_given(self.kind(), &r.options, &["--branch unstable", SURFACE_OPTION])
    }

    fn solve(&self, r: &Request) -> Result<Solution> {
        match r.scene.beads.len() {
            2 => crate::axisym::solve_scene(&r.scene, r.options.branch),
            _ => crate::axisym::bridges::solve_scene(&r.scene, r.options.branch),
        }
    }
}

/// The built-in Rust minimizer ([`crate::minimizer`]). Two-bead bridges,
/// three separate bridges, the dimer and the trimer where its Rust start
/// applies run no evolver; the trimer with `--full` starts from an evolver
/// level-0 dump ([`crate::minimizer::trimer`]), run by `evolver` (the
/// runner is located only then).
pub struct Rust {
    pub evolver: RunnerSource,
}

impl Default for Rust {
    /// Evolver (for the trimer's evolver start, `--full`) located on PATH when needed.
    fn default() -> Rust {
        Rust { evolver: RunnerSource::Locate { binary: None, precision: Precision::default(), keep: None } }
    }
}

/// Whether the engine of `kind` runs evolver for `scene` (the evolver
/// engine always; the rust engine for the trimer's and dimer's start,
/// except where a Rust start applies: [`crate::minimizer::start::applies`],
/// [`crate::minimizer::start::dimer_applies`]; the dimer therefore never;
/// nor with `from_dump`).
pub fn runs_evolver(kind: EngineKind, scene: &Scene, full: bool, from_dump: bool) -> bool {
    match kind {
        EngineKind::Evolver => true,
        EngineKind::Rust => !from_dump && matches!(scene.morphology, Morphology::Trimer | Morphology::Dimer) && scene.beads.len() == 3 && !crate::minimizer::start::applies(scene, full) && !crate::minimizer::start::dimer_applies(scene, full),
        _ => false,
    }
}

impl Engine for Rust {
    fn kind(&self) -> EngineKind {
        EngineKind::Rust
    }

    /// The two-bead bridge (1/8 model), three separate bridges (the
    /// evolver driver's quarter/half model, or `--full`), the trimer (fixed
    /// volume from its Rust start: the quarter model for s13 = s23, the
    /// half model otherwise, either control; `--full` from the evolver
    /// start at fixed volume, where `--keep`, `--timeout` apply to its
    /// evolver job) and the dimer (s13 = s23, volume control, from its Rust
    /// start); the chimera is refused.
    fn supports(&self, r: &Request) -> Result<()> {
        let (scene, o) = (&r.scene, &r.options);
        let refuse = |what: &str, reason: &str| Err(unsupported(self.kind(), format!("{what} for the {} morphology", scene.morphology), reason));
        match (scene.beads.len(), scene.morphology, o.from_dump.is_some()) {
            // the dump is the start: no evolver run (--keep, --timeout do not apply)
            (3, Morphology::Trimer | Morphology::Dimer, true) => {
                refuse_given(self.kind(), o, &["--max-refinements", "--full", FROM_DUMP_OPTION, SURFACE_OPTION])?;
                if scene.morphology == Morphology::Dimer && matches!(scene.control, Control::Pressure(_)) {
                    refuse("--pressure with --from-dump", "the dimer's relaxation is built and tested at fixed volume only (use --volume)")
                } else if scene.morphology == Morphology::Dimer && (!scene.mirror_x() || o.full) {
                    refuse("s13 != s23 or --full with --from-dump", "the dimer's model is the quarter model (s13 = s23)")
                } else {
                    Ok(())
                }
            }
            (2, Morphology::Bridge, _) => {
                refuse_given(self.kind(), o, &["--max-refinements", "--branch unstable", SURFACE_OPTION])?;
                if o.branch == Branch::Unstable && matches!(scene.control, Control::Pressure(_)) {
                    // the neck-pinned pre-relaxation at fixed P slides off (index 2 there)
                    return Err(unsupported(self.kind(), "--branch unstable with --pressure", "the unstable bridge is solved at fixed volume only (saddle-mode Newton from the exact profile); give --volume, or use --engine axisym"));
                }
                Ok(())
            }
            (3, Morphology::Bridges, _) => refuse_given(self.kind(), o, &["--max-refinements", "--full"]),
            // the rust start runs no evolver: --keep and --timeout do not apply
            (3, Morphology::Trimer, _) if crate::minimizer::start::applies(scene, o.full) => refuse_given(self.kind(), o, &["--max-refinements", SURFACE_OPTION]),
            (3, Morphology::Trimer, _) => {
                refuse_given(self.kind(), o, &["--max-refinements", "--full", "--keep", "--timeout", SURFACE_OPTION])?;
                if matches!(scene.control, Control::Pressure(_)) {
                    // here only with --full: its evolver start is the fixed-V level 0
                    refuse("--pressure", "the rust trimer runs at fixed pressure from its Rust start, in the mirror models only (quarter or half model); --full starts from evolver's fixed-volume level 0 (drop --full, use --volume, or --engine evolver)")
                } else {
                    Ok(())
                }
            }
            // the rust dimer start runs no evolver either: --keep and --timeout do not apply
            (3, Morphology::Dimer, _) => {
                refuse_given(self.kind(), o, &["--max-refinements", SURFACE_OPTION])?;
                if matches!(scene.control, Control::Pressure(_)) {
                    refuse("--pressure", "its start (continuation and gradient flow) runs at fixed volume only (use --volume)")
                } else if !scene.mirror_x() {
                    refuse("s13 != s23", "its start is built for the quarter model, which needs s13 = s23")
                } else {
                    Ok(())
                }
            }
            (_, m, _) => Err(unsupported(
                self.kind(),
                format!("the {m} morphology"),
                "the built-in minimizer solves the two-bead bridge, three separate bridges (--morphology bridges), the trimer and the dimer; not the chimera (use --engine evolver)",
            )),
        }
    }

    fn solve(&self, r: &Request) -> Result<Solution> {
        let max = r.options.max_refinements.unwrap_or(DEFAULT_MAX_REFINEMENTS);
        match (r.scene.beads.len(), r.scene.morphology) {
            (2, _) => crate::minimizer::bridge::solve_scene(&r.scene, r.options.tol, max, r.options.branch),
            (_, Morphology::Trimer | Morphology::Dimer) if r.options.from_dump.is_some() => {
                let path = r.options.from_dump.as_deref().expect("matched");
                crate::minimizer::from_dump::solve_scene(&r.scene, path, r.options.max_refinements, r.options.tol, r.options.full)
            }
            (_, Morphology::Trimer | Morphology::Dimer) => {
                // the evolver start job: level 0 only; the levels above it are Rust's
                let max = r.options.max_refinements.unwrap_or(crate::minimizer::trimer::DEFAULT_MAX_LEVEL);
                let opts = EvolverOptions { max_refinements: max, ..r.options.evolver() };
                let three = |runner: &dyn EvolverRunner| match r.scene.morphology {
                    Morphology::Dimer => crate::minimizer::dimer::solve_scene(&r.scene, &opts, runner),
                    _ => crate::minimizer::trimer::solve_scene(&r.scene, &opts, runner),
                };
                if r.scene.morphology == Morphology::Trimer && crate::minimizer::start::applies(&r.scene, r.options.full) {
                    return crate::minimizer::trimer::solve_scene_rust_start(&r.scene, &opts);
                }
                if crate::minimizer::start::dimer_applies(&r.scene, r.options.full) {
                    return crate::minimizer::dimer::solve_scene_rust_start(&r.scene, &opts);
                }
                match &self.evolver {
                    RunnerSource::Given(runner) => three(runner.as_ref()),
                    RunnerSource::Locate { binary, precision, keep } => {
                        if let Some(dir) = keep {
                            std::fs::create_dir_all(dir).map_err(|e| TrimerError::io(dir, e))?;
                        }
                        three(&ProcessRunner::locate(binary.clone(), *precision, keep.clone())?)
                    }
                }
            }
            _ => crate::minimizer::bridges::solve_scene(&r.scene, r.options.tol, max, r.options.full),
        }
    }
}

/// The Surface Evolver engine ([`crate::evolver`]), through a runner.
pub struct Evolver {
    pub runner: RunnerSource,
}

impl Engine for Evolver {
    fn kind(&self) -> EngineKind {
        EngineKind::Evolver
    }

    /// Per morphology: the bridge takes both controls, `--full` and
    /// `--check-energy`; three bridges take both controls and `--full`; the
    /// trimer takes both controls, `--full`, and `--check-energy` on its
    /// mirror models; the dimer and the chimera are built for the quarter
    /// model at fixed volume only. Every evolver morphology takes `--keep`,
    /// `--timeout` and `--max-refinements`; the bridge takes `--branch
    /// unstable` at fixed volume in the 1/8 model
    /// ([`crate::evolver::bridge::unstable`]), no other morphology does.
    fn supports(&self, r: &Request) -> Result<()> {
        let (scene, o) = (&r.scene, &r.options);
        let m = scene.morphology;
        let refuse = |what: &str, reason: &str| Err(unsupported(self.kind(), format!("{what} for the {m} morphology"), reason));
        match (scene.beads.len(), m) {
            (2, Morphology::Bridge) | (3, Morphology::Bridges | Morphology::Trimer | Morphology::Dimer | Morphology::Chimera) => {}
            (_, m) => return Err(unsupported(self.kind(), format!("the {m} morphology"), "choose bridge (two beads), or bridges, trimer, dimer or chimera (three beads)")),
        }
        // Every evolver morphology's driver dumps its finest level: all hand out a surface.
        let unstable_bridge = m == Morphology::Bridge && o.branch == Branch::Unstable;
        let allowed: &[&str] = if unstable_bridge { &["--max-refinements", "--keep", "--timeout", SURFACE_OPTION, "--branch unstable"] } else { &["--max-refinements", "--full", "--check-energy", "--keep", "--timeout", SURFACE_OPTION] };
        if unstable_bridge {
            let why = "the unstable bridge (a saddle) is solved by Newton alone from the exact unstable profile, in the 1/8 model at fixed volume";
            let unstable_refuse = |what: &str, reason: &str| Err(unsupported(self.kind(), format!("--branch unstable with {what}"), format!("{why}; {reason}")));
            if matches!(scene.control, Control::Pressure(_)) {
                return unstable_refuse("--pressure", crate::evolver::bridge::unstable::PRESSURE_REFUSAL);
            }
            if o.full {
                return unstable_refuse("--full", "the whole surface has modes the exact family's index check does not cover");
            }
            if o.check_energy {
                return unstable_refuse("--check-energy", "the energy route's re-convergence descends off the saddle");
            }
        }
        refuse_given(self.kind(), o, allowed)?;
        let pressure = matches!(scene.control, Control::Pressure(_));
        match m {
            Morphology::Bridges if o.check_energy => refuse("--check-energy", "the three-bridge driver has no energy route; each bridge's force is checked against the exact engine instead"),
            Morphology::Trimer if o.check_energy && (o.full || !scene.mirror_x()) => {
                refuse("--check-energy", "the trimer's energy route moves beads along the mirror planes of the quarter model (s13 = s23, without --full)")
            }
            Morphology::Dimer | Morphology::Chimera if o.full => refuse("--full", "it is built for the quarter model (mirror planes x = 0 and z = 0)"),
            Morphology::Dimer | Morphology::Chimera if o.check_energy => refuse("--check-energy", "it has no energy route"),
            Morphology::Dimer | Morphology::Chimera if pressure => refuse("--pressure", "it runs at fixed volume only (use --volume)"),
            Morphology::Dimer | Morphology::Chimera if !scene.mirror_x() => refuse("s13 != s23", "it is built for the quarter model, which needs s13 = s23"),
            _ => Ok(()),
        }
    }

    fn solve(&self, r: &Request) -> Result<Solution> {
        let opts = r.options.evolver();
        let solve = |scene: &Scene, opts: &EvolverOptions, runner: &dyn EvolverRunner| match r.options.branch {
            Branch::Unstable => crate::evolver::bridge::unstable::solve(scene, opts, runner),
            Branch::Stable => crate::evolver::solve(scene, opts, runner),
        };
        match &self.runner {
            RunnerSource::Given(runner) => solve(&r.scene, &opts, runner.as_ref()),
            RunnerSource::Locate { binary, precision, keep } => {
                if let Some(dir) = keep {
                    std::fs::create_dir_all(dir).map_err(|e| TrimerError::io(dir, e))?;
                }
                let runner = ProcessRunner::locate(binary.clone(), *precision, keep.clone())?;
                solve(&r.scene, &EvolverOptions { evolver: binary.clone(), precision: *precision, ..opts }, &runner)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Gaps3;

    fn request(scene: Scene, options: Options) -> Request {
        Request { scene, options }
    }

    fn two(gap: f64, control: Control) -> Scene {
        Scene::two_beads(gap, 5.0, control).unwrap()
    }

    fn three(m: Morphology, control: Control) -> Scene {
        Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, control, m).unwrap()
    }

    fn refused(engine: &dyn Engine, r: &Request) -> (String, String) {
        match engine.supports(r) {
            Err(TrimerError::Unsupported { engine, what, .. }) => (engine, what),
            other => panic!("expected Unsupported, got {other:?}"),
        }
    }

    /// An evolver engine whose runner fails every job: `supports` must decide
    /// without running anything.
    fn evolver() -> Evolver {
        Evolver {
            runner: RunnerSource::Given(Box::new(crate::evolver::runner::FnRunner::new(|j: &crate::evolver::runner::EvolverJob| {
                panic!("supports() ran job {}", j.name)
            }))),
        }
    }

    #[test]
    fn options_out_of_range_name_the_field() {
        for (o, field) in [
            (Options { tol: 0.0, ..Options::default() }, "tol"),
            (Options { tol: 2.0, ..Options::default() }, "tol"),
            (Options { tol: f64::NAN, ..Options::default() }, "tol"),
            (Options { max_refinements: Some(0), ..Options::default() }, "max-refinements"),
            (Options { timeout: Some(Duration::ZERO), ..Options::default() }, "timeout"),
        ] {
            match o.validate() {
                Err(TrimerError::InvalidInput { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{o:?}: {other:?}"),
            }
        }
        assert!(Options::default().validate().is_ok());
    }

    #[test]
    fn every_engine_refuses_what_it_cannot_honour() {
        let v = Control::Volume(0.05);
        let bridge = two(0.1, v);
        // exact engine: no mesh options, no three-bead morphologies but bridges
        assert_eq!(refused(&Axisym, &request(bridge.clone(), Options { full: true, ..Options::default() })).1, "--full");
        assert_eq!(refused(&Axisym, &request(bridge.clone(), Options { max_refinements: Some(3), ..Options::default() })).1, "--max-refinements");
        assert_eq!(refused(&Axisym, &request(bridge.clone(), Options { timeout: Some(DEFAULT_TIMEOUT), ..Options::default() })).1, "--timeout");
        assert_eq!(refused(&Axisym, &request(three(Morphology::Trimer, Control::Volume(0.2)), Options::default())).0, "axisym");
        assert!(Axisym.supports(&request(bridge.clone(), Options { branch: Branch::Unstable, ..Options::default() })).is_ok());
        assert!(Axisym.supports(&request(three(Morphology::Bridges, v), Options::default())).is_ok());
        // rust: the two-bead bridge and three bridges, its refinement cap (and --full for three bridges)
        let rust = Rust::default();
        // the unstable two-bead bridge by saddle-mode Newton; not for three bridges
        assert!(rust.supports(&request(bridge.clone(), Options { branch: Branch::Unstable, ..Options::default() })).is_ok());
        assert_eq!(refused(&rust, &request(two(0.1, Control::Pressure(2.0)), Options { branch: Branch::Unstable, ..Options::default() })).1, "--branch unstable with --pressure");
        assert_eq!(refused(&rust, &request(three(Morphology::Bridges, v), Options { branch: Branch::Unstable, ..Options::default() })).1, "--branch unstable");
        assert_eq!(refused(&rust, &request(bridge.clone(), Options { check_energy: true, ..Options::default() })).1, "--check-energy");
        assert!(rust.supports(&request(three(Morphology::Bridges, v), Options { full: true, max_refinements: Some(3), ..Options::default() })).is_ok());
        assert_eq!(refused(&rust, &request(three(Morphology::Bridges, v), Options { check_energy: true, ..Options::default() })).1, "--check-energy");
        let (engine, what) = refused(&rust, &request(three(Morphology::Chimera, v), Options::default()));
        assert_eq!((engine.as_str(), what), ("rust", "the chimera morphology".to_string()));
        // trimer and dimer: from an evolver start; the options that do not apply are refused
        let rust_ev = Rust { evolver: evolver().runner };
        assert!(rust_ev.supports(&request(three(Morphology::Trimer, Control::Volume(0.2)), Options { full: true, keep: Some("k".into()), timeout: Some(DEFAULT_TIMEOUT), max_refinements: Some(2), surface: true, ..Options::default() })).is_ok());
        // fixed pressure: from the Rust start at every gap (bead steps, then volume steps to P); with --full refused
        assert!(rust_ev.supports(&request(three(Morphology::Trimer, Control::Pressure(-6.9)), Options { max_refinements: Some(2), surface: true, ..Options::default() })).is_ok());
        assert!(refused(&rust_ev, &request(three(Morphology::Trimer, Control::Pressure(-6.9)), Options { full: true, ..Options::default() })).1.starts_with("--pressure"));
        let off_anchor = Scene::three_beads(Gaps3 { s12: 0.0, s13: 0.0, s23: 0.0 }, 5.0, Control::Pressure(-6.0), Morphology::Trimer).unwrap();
        assert!(rust_ev.supports(&request(off_anchor.clone(), Options::default())).is_ok() && !runs_evolver(EngineKind::Rust, &off_anchor, false, false));
        assert_eq!(refused(&rust_ev, &request(three(Morphology::Trimer, Control::Pressure(-6.9)), Options { keep: Some("k".into()), ..Options::default() })).1, "--keep");
        // the half model (s13 != s23): from the Rust start at either control (no evolver: --keep refused)
        let half = |c| Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.05 }, 5.0, c, Morphology::Trimer).unwrap();
        assert!(rust_ev.supports(&request(half(Control::Volume(0.2)), Options { max_refinements: Some(2), surface: true, ..Options::default() })).is_ok());
        assert!(!runs_evolver(EngineKind::Rust, &half(Control::Volume(0.2)), false, false));
        assert_eq!(refused(&rust_ev, &request(half(Control::Volume(0.2)), Options { keep: Some("k".into()), ..Options::default() })).1, "--keep");
        assert!(rust_ev.supports(&request(half(Control::Pressure(-6.0)), Options::default())).is_ok() && !runs_evolver(EngineKind::Rust, &half(Control::Pressure(-6.0)), false, false));
        assert_eq!(refused(&rust_ev, &request(three(Morphology::Trimer, Control::Volume(0.2)), Options { check_energy: true, ..Options::default() })).1, "--check-energy");
        assert_eq!(refused(&rust_ev, &request(three(Morphology::Trimer, Control::Volume(0.2)), Options { branch: Branch::Unstable, ..Options::default() })).1, "--branch unstable");
        assert!(rust_ev.supports(&request(three(Morphology::Dimer, Control::Volume(0.13)), Options::default())).is_ok());
        assert_eq!(refused(&rust_ev, &request(three(Morphology::Dimer, Control::Volume(0.13)), Options { full: true, ..Options::default() })).1, "--full");
        assert!(refused(&rust_ev, &request(three(Morphology::Dimer, Control::Pressure(-4.0)), Options::default())).1.starts_with("--pressure"));
        assert!(!runs_evolver(EngineKind::Rust, &three(Morphology::Trimer, Control::Volume(0.2)), false, false), "the anchor gaps: the rust start");
        assert!(runs_evolver(EngineKind::Rust, &three(Morphology::Trimer, Control::Volume(0.2)), true, false));
        // the dimer from its own rust start: no evolver, so --keep is refused
        assert!(!runs_evolver(EngineKind::Rust, &three(Morphology::Dimer, v), false, false));
        assert_eq!(refused(&rust_ev, &request(three(Morphology::Dimer, Control::Volume(0.13)), Options { keep: Some("k".into()), ..Options::default() })).1, "--keep");
        assert!(!runs_evolver(EngineKind::Rust, &three(Morphology::Trimer, Control::Pressure(-6.0)), false, false) && !runs_evolver(EngineKind::Rust, &three(Morphology::Bridges, v), false, false));
        assert_eq!(refused(&rust, &request(bridge.clone(), Options { full: true, ..Options::default() })).1, "--full");
        assert!(rust.supports(&request(bridge.clone(), Options { max_refinements: Some(3), ..Options::default() })).is_ok());
        // evolver: the unstable bridge at fixed volume in the 1/8 model only; per-morphology limits
        let ev = evolver();
        let unstable = Options { branch: Branch::Unstable, ..Options::default() };
        assert!(ev.supports(&request(bridge.clone(), Options { keep: Some("k".into()), max_refinements: Some(3), surface: true, ..unstable.clone() })).is_ok());
        assert_eq!(refused(&ev, &request(two(0.38, Control::Pressure(1.6)), unstable.clone())).1, "--branch unstable with --pressure");
        assert_eq!(refused(&ev, &request(bridge.clone(), Options { full: true, ..unstable.clone() })).1, "--branch unstable with --full");
        assert_eq!(refused(&ev, &request(bridge.clone(), Options { check_energy: true, ..unstable.clone() })).1, "--branch unstable with --check-energy");
        assert_eq!(refused(&ev, &request(three(Morphology::Bridges, v), unstable.clone())).1, "--branch unstable");
        assert_eq!(refused(&ev, &request(three(Morphology::Trimer, Control::Volume(0.2)), unstable)).1, "--branch unstable");
        assert!(ev.supports(&request(bridge, Options { full: true, check_energy: true, keep: Some("k".into()), timeout: Some(DEFAULT_TIMEOUT), ..Options::default() })).is_ok());
        assert!(refused(&ev, &request(three(Morphology::Dimer, Control::Pressure(-5.0)), Options::default())).1.starts_with("--pressure"));
        assert!(refused(&ev, &request(three(Morphology::Chimera, Control::Volume(0.23)), Options { full: true, ..Options::default() })).1.starts_with("--full"));
        assert!(refused(&ev, &request(three(Morphology::Bridges, v), Options { check_energy: true, ..Options::default() })).1.starts_with("--check-energy"));
        assert!(refused(&ev, &request(three(Morphology::Trimer, Control::Volume(0.2)), Options { full: true, check_energy: true, ..Options::default() })).1.starts_with("--check-energy"));
        assert!(ev.supports(&request(three(Morphology::Trimer, Control::Pressure(-6.9)), Options { check_energy: true, ..Options::default() })).is_ok());
        assert!(ev.supports(&request(three(Morphology::Dimer, Control::Volume(0.13)), Options::default())).is_ok());
    }

    #[test]
    fn solve_validates_before_asking_the_engine() {
        let r = request(two(0.1, Control::Volume(0.05)), Options { tol: -1.0, full: true, ..Options::default() });
        assert!(matches!(solve(&Axisym, &r), Err(TrimerError::InvalidInput { .. })));
        let r = request(two(0.1, Control::Volume(0.05)), Options { full: true, ..Options::default() });
        assert!(matches!(solve(&Axisym, &r), Err(TrimerError::Unsupported { .. })));
        let sol = solve(&Axisym, &request(two(0.1, Control::Volume(0.05)), Options::default())).unwrap();
        // the exact bridge of the README's quick tour
        assert!((sol.f12 - 3.17400358).abs() < 1e-8, "{}", sol.f12);
    }
}
