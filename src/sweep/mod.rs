//! Parameter sweeps with continuation, decay detection and crash-safe resume.
//!
//! This module owns:
//! - [`SweepSolver`], the one-point interface a sweep drives: solve the scene at
//!   the next parameter value given the previous converged point's opaque
//!   per-engine state (`Hint`, e.g. the last evolver dump for the evolver
//!   drivers), returning a [`Converged`] point or a typed [`PointFailure`];
//! - [`AxisymSweep`], its implementation over the exact engine (two-bead
//!   bridges and three communicating bridges through the exact engine
//!   ([`crate::engine::Axisym`] with their stability verdict), and
//!   [`evolver::EvolverBridgeSweep`] over the evolver two-bead bridge (warm
//!   restarts from the previous point's dump);
//! - [`HintStore`]: hints too big for a row (evolver dumps) live in files
//!   `<out>.warm/<row>.dmp`, written durably before their row;
//! - [`SweepSpec`] and [`run`]: walk gap, volume or pressure forward, backward or
//!   out-and-back (hysteresis), record each finished point as one line that is
//!   flushed and fsynced before the next point starts, and where the branch ends
//!   (no solution, unstable verdict, other morphology) record an event row with
//!   the decay kind, the bracket on the grid and its refinement by bisection;
//! - the output file: a header line recording the sweep's parameters, then one
//!   row per line (CSV or JSON lines). On start, rows of the same sweep are kept
//!   and the sweep resumes after the last finished one; a different sweep in the
//!   file is refused; a truncated last line (killed mid-write) is dropped; a
//!   corrupt row is refused naming its line, and `--repair` drops it when it
//!   is the last one;
//! - the lock: an open sweep file holds an exclusive `flock`, so a second
//!   sweep on the same `--out` is refused at once, naming the holder's pid.
//!
//! A resumed sweep writes exactly the bytes an uninterrupted one would, provided
//! the solver is deterministic given (scene, hint): rows carry no wall times, and
//! the hint of the last finished point is stored in its row (`warm`) so that the
//! resumed run starts from the same state.

pub mod dimer;
pub mod evolver;
pub mod trimer;

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::engine::Engine;
use crate::error::{Result, TrimerError};
use crate::scene::{Control, Gaps3, Morphology, Scene};
use crate::solution::{EngineKind, Solution};

/// The swept quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Param {
    /// A surface gap (the only one for two beads; `pair` for three).
    Gap,
    /// The liquid volume (volume control).
    Volume,
    /// The Laplace pressure (pressure control).
    Pressure,
}

impl std::fmt::Display for Param {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Param::Gap => "gap",
            Param::Volume => "volume",
            Param::Pressure => "pressure",
        })
    }
}

/// Which way to walk the grid from `from` to `to`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// from -> to.
    Forward,
    /// to -> from.
    Backward,
    /// from -> to, then back from where the out leg stopped (hysteresis).
    Both,
}

/// One leg of a sweep: the direction the parameter moves in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Leg {
    Forward,
    Backward,
}

/// How a morphology decays where its branch ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DecayKind {
    /// A bridge ceases to exist (pulled past its rupture gap, or too little liquid).
    Rupture,
    /// Contact lines of neighbouring bridges touch: the bridges merge.
    Coalescence,
    /// Communicating bridges are unstable against exchanging liquid: the bridge
    /// at the widest gap is sucked up by the others.
    VolumeExchange,
    /// A trimer loses its throat liquid into bridges (evolver drivers).
    SnapIn,
    /// Liquid pops out of the throat (evolver drivers).
    PopOut,
    /// The liquid surface bursts (evolver drivers).
    Burst,
    /// A coalesced morphology splits into separate bridges (evolver drivers).
    DeCoalescence,
    /// The solver found a solution of another morphology.
    MorphologyChanged,
    /// The solver could not follow the branch (no trustworthy surface, warm
    /// or cold): where the sweep stopped, not a physical decay (evolver
    /// trimer sweep).
    SolverFailed,
}

impl std::fmt::Display for DecayKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = serde_json::to_value(self).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default();
        f.write_str(&s)
    }
}

/// A converged, stable point of the current morphology.
#[derive(Clone, Debug)]
pub struct Converged<H> {
    pub solution: Solution,
    /// State handed to the next point as its warm start.
    pub hint: H,
}

/// Why a point has no stable solution of the swept morphology.
#[derive(Debug)]
pub enum PointFailure {
    /// The branch ends here: the sweep records a decay event and stops this
    /// direction (`new_morphology` is what the liquid becomes, when known).
    Decay {
        kind: DecayKind,
        reason: String,
        new_morphology: Option<Morphology>,
        /// The converged solution of the swept morphology that the verdict
        /// rejected as unstable (Hessian index >= 1), when the solver reached
        /// one: next to a fold, the branch's unstable side. The sweep hands
        /// the one at the bracket's failed end to
        /// [`SweepSolver::describe_unstable`] for the event row.
        unstable: Option<Box<Solution>>,
    },
    /// The solver itself failed (I/O, evolver crash, timeout): the sweep stops
    /// with this error; finished points stay in the file and a rerun resumes.
    Error(TrimerError),
}

impl From<TrimerError> for PointFailure {
    fn from(e: TrimerError) -> Self {
        PointFailure::Error(e)
    }
}

/// One point of a sweep, solved with the previous converged point as hint.
///
/// `Hint` is engine-specific and opaque to the sweep (the evolver drivers will
/// use the previous converged dump). It is stored with each finished row as a
/// string (`encode_hint`) so that a resumed sweep restarts from the same state;
/// an engine whose hint cannot be stored returns `None` from `decode_hint` and
/// the resumed point starts cold.
pub trait SweepSolver {
    type Hint: Clone;
    /// The engine recorded in the sweep header.
    fn engine(&self) -> EngineKind;
    /// Checks that this engine can sweep `morphology` (before anything runs).
    fn supports(&self, morphology: Morphology) -> Result<()>;
    /// Solves `scene`; `hint` is the previous converged point's state, if any.
    fn solve_point(&mut self, scene: &Scene, hint: Option<&Self::Hint>) -> std::result::Result<Converged<Self::Hint>, PointFailure>;
    /// The hint as one line of text (no newline), stored in the row.
    fn encode_hint(&self, _hint: &Self::Hint) -> String {
        String::new()
    }
    /// The hint back from `encode_hint`'s text.
    fn decode_hint(&self, _text: &str) -> Option<Self::Hint> {
        None
    }
    /// One line of text (no newline) describing the unstable solution a
    /// decay carried ([`PointFailure::Decay`]'s `unstable`) at `scene`, the
    /// bracket's failed end; the event row's `warm` carries it after the
    /// stable end's hint, separated by a space. Default: nothing.
    fn describe_unstable(&self, _scene: &Scene, _solution: &Solution) -> String {
        String::new()
    }
    /// The hint of row `store.row()` as its one-line `warm` text; called once
    /// per stored row, before the row is written. An engine whose hint does
    /// not fit on a line (an evolver dump) writes it into the sweep's hint
    /// directory with [`HintStore::write`] (durable before the row is) and
    /// returns its name. Default: [`SweepSolver::encode_hint`].
    fn store_hint(&mut self, hint: &Self::Hint, _store: &HintStore) -> Result<String> {
        Ok(self.encode_hint(hint))
    }
    /// The hint back from a row's `warm` text, reading what [`SweepSolver::store_hint`]
    /// wrote (None: the point after it starts cold). Default: [`SweepSolver::decode_hint`].
    fn load_hint(&self, text: &str, _store: &HintStore) -> Option<Self::Hint> {
        self.decode_hint(text)
    }
    /// Whether this solver can hand out each point's liquid surface (for
    /// `--export-mesh-dir`); asked before the first point. Default: no.
    fn exports_surfaces(&self) -> Result<()> {
        Err(TrimerError::Unsupported {
            engine: self.engine().to_string(),
            what: "--export-mesh-dir".into(),
            reason: "this sweep's solver hands out no surface".into(),
        })
    }
    /// [`SweepSolver::solve_point`] with the liquid surface in the solution
    /// (`Solution::output.surface`), for a grid point whose mesh is written.
    /// Default: `solve_point`.
    fn solve_point_with_surface(&mut self, scene: &Scene, hint: Option<&Self::Hint>) -> std::result::Result<Converged<Self::Hint>, PointFailure> {
        self.solve_point(scene, hint)
    }
}

/// Where a sweep writes the liquid surface of each grid point it solves
/// (`--export-mesh-dir DIR --mesh-format obj|ply|vtk|vtu`): `DIR/point-NNNN.EXT`,
/// NNNN the point's `row` in the sweep file (the beads beside it as for
/// `--export-mesh`: in the .obj, else `point-NNNN.beads.EXT`). Event rows and
/// bisection steps write none. The directory is made and checked writable
/// when this is created, before the first point.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshDir {
    dir: PathBuf,
    format: crate::export::MeshFormat,
}

impl MeshDir {
    pub fn create(dir: impl AsRef<Path>, format: crate::export::MeshFormat) -> Result<MeshDir> {
        let dir = dir.as_ref().to_path_buf();
        if dir.exists() && !dir.is_dir() {
            return Err(TrimerError::invalid("export-mesh-dir", dir.display(), "is a file; give a directory (it is created when missing)"));
        }
        std::fs::create_dir_all(&dir).map_err(|e| TrimerError::io(&dir, e))?;
        // writable: a probe file, removed at once
        tempfile::tempfile_in(&dir).map_err(|e| TrimerError::io(&dir, e))?;
        Ok(MeshDir { dir, format })
    }

    /// The mesh file of sweep row `row`.
    pub fn path_of(&self, row: usize) -> PathBuf {
        self.dir.join(format!("point-{row:04}.{}", self.format.extension()))
    }

    fn write(&self, row: usize, sol: &Solution, scene: &Scene) -> Result<()> {
        let surface = sol.output.surface.as_ref().ok_or_else(|| TrimerError::Unsupported {
            engine: sol.engine.to_string(),
            what: "--export-mesh-dir".into(),
            reason: "the solver returned no surface for this point".into(),
        })?;
        let exp = crate::export::MeshExport::create(self.path_of(row), crate::export::ExportOptions::default())?;
        exp.finish(&surface.whole()?, &scene.beads)?;
        Ok(())
    }
}

/// Where a sweep keeps hints that do not fit in a row: the directory
/// `<out>.warm` next to the output file (`run.csv` -> `run.csv.warm/`), and
/// the row a hint belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct HintStore {
    dir: PathBuf,
    row: usize,
}

impl HintStore {
    /// The hint directory of the sweep output `out`.
    pub fn dir_for(out: &Path) -> PathBuf {
        let mut name = out.file_name().map(|n| n.to_os_string()).unwrap_or_default();
        name.push(".warm");
        out.with_file_name(name)
    }

    /// The store of sweep output `out`, for row `row`.
    pub fn new(out: &Path, row: usize) -> HintStore {
        HintStore { dir: HintStore::dir_for(out), row }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The row the hint belongs to.
    pub(crate) fn row(&self) -> usize {
        self.row
    }

    /// The path of file `name` in the store (a plain file name, no directories).
    pub(crate) fn path(&self, name: &str) -> Result<PathBuf> {
        let plain = !name.is_empty() && name != "." && name != ".." && name.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
        if !plain {
            return Err(TrimerError::invalid("hint file", name, "letters, digits, '_', '-', '.' only"));
        }
        Ok(self.dir.join(name))
    }

    /// Writes `text` as file `name` durably: to a temporary file that is
    /// fsynced, renamed over `name`, and the directory fsynced, so that a crash
    /// leaves either the old file or the whole new one.
    pub(crate) fn write(&self, name: &str, text: &str) -> Result<()> {
        let path = self.path(name)?;
        std::fs::create_dir_all(&self.dir).map_err(|e| TrimerError::io(&self.dir, e))?;
        let tmp = self.dir.join(format!(".{name}.tmp"));
        {
            let mut f = File::create(&tmp).map_err(|e| TrimerError::io(&tmp, e))?;
            f.write_all(text.as_bytes()).map_err(|e| TrimerError::io(&tmp, e))?;
            f.sync_all().map_err(|e| TrimerError::io(&tmp, e))?;
        }
        std::fs::rename(&tmp, &path).map_err(|e| TrimerError::io(&path, e))?;
        File::open(&self.dir).and_then(|d| d.sync_all()).map_err(|e| TrimerError::io(&self.dir, e))
    }

    /// Reads file `name` of the store.
    pub(crate) fn read(&self, name: &str) -> Result<String> {
        let path = self.path(name)?;
        std::fs::read_to_string(&path).map_err(|e| TrimerError::io(&path, e))
    }
}

/// The exact axisymmetric engine as a sweep solver (stable branch).
#[derive(Clone, Copy, Debug, Default)]
pub struct AxisymSweep;

/// State of the exact engine carried between points: the previous pressure.
/// The exact engine solves every point from scratch (a few profile shots), so
/// this hint does not steer it; it is kept for the record and the resume path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisymHint {
    pub pressure: f64,
}

impl SweepSolver for AxisymSweep {
    type Hint = AxisymHint;

    fn engine(&self) -> EngineKind {
        EngineKind::Axisym
    }

    fn supports(&self, morphology: Morphology) -> Result<()> {
        match morphology {
            Morphology::Bridge | Morphology::Bridges => Ok(()),
            m => Err(TrimerError::ImpossibleMorphology {
                morphology: m.to_string(),
                reason: "the axisym engine sweeps only a two-bead bridge (--morphology bridge) or three separate bridges (--morphology bridges)".into(),
            }),
        }
    }

    fn solve_point(&mut self, scene: &Scene, _hint: Option<&AxisymHint>) -> std::result::Result<Converged<AxisymHint>, PointFailure> {
        axisym_point(scene, false)
    }

    fn exports_surfaces(&self) -> Result<()> {
        Ok(())
    }

    fn solve_point_with_surface(&mut self, scene: &Scene, _hint: Option<&AxisymHint>) -> std::result::Result<Converged<AxisymHint>, PointFailure> {
        axisym_point(scene, true)
    }

    fn encode_hint(&self, hint: &AxisymHint) -> String {
        format!("P={}", hint.pressure)
    }

    fn decode_hint(&self, text: &str) -> Option<AxisymHint> {
        text.strip_prefix("P=")?.parse().ok().map(|pressure| AxisymHint { pressure })
    }
}

/// One point of the exact engine (with its surfaces of revolution when `surface`).
fn axisym_point(scene: &Scene, surface: bool) -> std::result::Result<Converged<AxisymHint>, PointFailure> {
    let request = crate::engine::Request { scene: scene.clone(), options: crate::engine::Options { surface, ..Default::default() } };
    let sol = match crate::engine::Axisym.solve(&request) {
        Ok(s) => s,
        // The three bridges' ensemble is lost at its fold in volume
        // control (dV/dP of the ensemble through zero) or below the gap
        // bridge's pressure fold in pressure control: both are the
        // volume-exchange limit, the gap bridge sucked up.
        Err(TrimerError::VolumeExchange { detail, .. }) => {
            return Err(PointFailure::Decay { kind: DecayKind::VolumeExchange, reason: detail, new_morphology: None, unstable: None });
        }
        // The bridge no longer exists (past its rupture gap, below its
        // minimum volume or its pressure fold), or no ensemble of three.
        Err(TrimerError::NoSolution(reason)) => {
            return Err(PointFailure::Decay { kind: DecayKind::Rupture, reason, new_morphology: None, unstable: None });
        }
        Err(e) => return Err(PointFailure::Error(e)),
    };
    if let Some(d) = sol.details.axisym_bridges().filter(|d| !d.stable) {
        let kind = if d.coalescence_margin_deg.iter().any(|m| *m <= 0.0) { DecayKind::Coalescence } else { DecayKind::VolumeExchange };
        return Err(PointFailure::Decay { kind, reason: d.stability.clone(), new_morphology: None, unstable: None });
    }
    let hint = AxisymHint { pressure: sol.pressure };
    Ok(Converged { solution: sol, hint })
}

/// Output format of a sweep file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    /// A `# trimer-sweep {...}` header line, a column line, then CSV rows.
    Csv,
    /// A `{"trimer_sweep": {...}}` header line, then one JSON object per row.
    JsonLines,
}

/// Everything that defines a sweep; recorded in the output's header line.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepSpec {
    pub param: Param,
    pub from: f64,
    pub to: f64,
    /// Number of intervals: the grid has steps + 1 values, from and to included.
    pub steps: usize,
    pub direction: Direction,
    /// `Bridge` (two beads) or `Bridges` (three beads).
    pub morphology: Morphology,
    /// Fixed gaps: `[s]` or `[s12, s13, s23]`; the swept entry (param gap) is set to `from`.
    pub gaps: Vec<f64>,
    /// Which gap a three-bead gap sweep moves (0: s12, 1: s13, 2: s23).
    pub pair: usize,
    /// The fixed liquid control of a gap sweep (None when sweeping volume or pressure).
    pub control: Option<Control>,
    pub theta_deg: f64,
    pub engine: EngineKind,
    /// Absolute tolerance of the bisection that locates a decay (parameter units).
    pub bisect_tol: f64,
    pub format: Format,
    /// Engine settings that change the results (the evolver's tolerance,
    /// refinement cap, model, warm starts), recorded in the header so that a
    /// sweep is only resumed with the same ones; None for the exact engine
    /// (and then not written, so its headers are unchanged).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub engine_settings: Option<serde_json::Value>,
}

impl SweepSpec {
    /// The default bisection tolerance: 1e-6 of the swept range.
    pub fn default_tol(from: f64, to: f64) -> f64 {
        1e-6 * (to - from).abs()
    }

    /// Checks the spec and normalises it (gap count, swept gap); every check a
    /// sweep needs happens here, before any point is solved.
    pub fn validated(mut self) -> Result<SweepSpec> {
        if self.steps == 0 {
            return Err(TrimerError::invalid("steps", 0, "must be at least 1 (the number of intervals between --from and --to)"));
        }
        if !self.from.is_finite() || !self.to.is_finite() {
            return Err(TrimerError::invalid("from/to", format!("{}..{}", self.from, self.to), "must be finite numbers"));
        }
        if self.from == self.to {
            return Err(TrimerError::invalid("from/to", format!("{} == {}", self.from, self.to), "--from and --to must differ"));
        }
        if !(self.bisect_tol.is_finite() && self.bisect_tol > 0.0) {
            return Err(TrimerError::invalid("bisect-tol", self.bisect_tol, "must be a finite number > 0"));
        }
        let beads = match self.morphology {
            Morphology::Bridge => 2,
            Morphology::Bridges | Morphology::Trimer | Morphology::Dimer => 3,
            m => {
                return Err(TrimerError::ImpossibleMorphology {
                    morphology: m.to_string(),
                    reason: "a sweep follows a two-bead bridge (--morphology bridge), three separate bridges (--morphology bridges), a trimer (--morphology trimer, --engine evolver) or, in a diagram's dimer window, a dimer".into(),
                });
            }
        };
        match (self.param, self.control) {
            (Param::Gap, None) => {
                return Err(TrimerError::invalid("control", "none", "a gap sweep needs a fixed --volume or --pressure"));
            }
            (Param::Volume | Param::Pressure, Some(c)) => {
                return Err(TrimerError::invalid(
                    "control",
                    format!("{c:?}"),
                    format!("a {} sweep sets the control itself: leave out --volume/--pressure", self.param),
                ));
            }
            _ => {}
        }
        if beads == 2 {
            match (self.param, self.gaps.len()) {
                (Param::Gap, 0 | 1) => self.gaps = vec![self.from],
                (_, 1) => {}
                _ => {
                    return Err(TrimerError::invalid(
                        "gaps",
                        format!("{:?}", self.gaps),
                        "a two-bead bridge takes one gap (--gaps S)",
                    ));
                }
            }
            self.pair = 0;
        } else {
            if self.gaps.len() != 3 && matches!(self.morphology, Morphology::Trimer | Morphology::Dimer) {
                return Err(TrimerError::ImpossibleMorphology {
                    morphology: self.morphology.to_string(),
                    reason: format!("a trimer needs three beads (--gaps s12,s13,s23), got gaps {:?}", self.gaps),
                });
            }
            if self.gaps.len() != 3 {
                return Err(TrimerError::invalid("gaps", format!("{:?}", self.gaps), "three bridges take three gaps (--gaps s12,s13,s23)"));
            }
            if self.pair > 2 {
                return Err(TrimerError::invalid("pair", self.pair, "must be 12, 13 or 23"));
            }
            if self.param == Param::Gap {
                self.gaps[self.pair] = self.from;
            }
        }
        // Both ends must be valid scenes; every constraint (gap >= 0, triangle
        // inequality, V > 0, theta) is an interval in the swept value, so the
        // whole grid is then valid.
        self.scene(self.from)?;
        self.scene(self.to)?;
        Ok(self)
    }

    /// The grid value at index i (exactly from and to at the ends).
    pub fn value(&self, i: usize) -> f64 {
        if i == self.steps { self.to } else { self.from + (self.to - self.from) * (i as f64) / (self.steps as f64) }
    }

    /// The scene at parameter value x, of the sweep's starting morphology.
    pub(crate) fn scene(&self, x: f64) -> Result<Scene> {
        self.scene_of(x, self.morphology)
    }

    /// The scene at parameter value x of morphology `m` (after a decay the
    /// sweep may follow another morphology of the same beads).
    pub(crate) fn scene_of(&self, x: f64, m: Morphology) -> Result<Scene> {
        let mut gaps = self.gaps.clone();
        let control = match self.param {
            Param::Gap => {
                gaps[self.pair] = x;
                self.control.ok_or_else(|| TrimerError::invalid("control", "none", "a gap sweep needs --volume or --pressure"))?
            }
            Param::Volume => Control::Volume(x),
            Param::Pressure => Control::Pressure(x),
        };
        match (self.morphology, m) {
            (Morphology::Bridge, Morphology::Bridge) => Scene::two_beads(gaps[0], self.theta_deg, control),
            (Morphology::Bridge, m) => Err(TrimerError::ImpossibleMorphology {
                morphology: m.to_string(),
                reason: "two beads only hold a single bridge".into(),
            }),
            _ => Scene::three_beads(Gaps3 { s12: gaps[0], s13: gaps[1], s23: gaps[2] }, self.theta_deg, control, m),
        }
    }

    /// The header line (without newline) identifying this sweep in its file.
    pub(crate) fn header(&self) -> String {
        let json = serde_json::to_string(self).expect("SweepSpec serialises");
        match self.format {
            Format::Csv => format!("# trimer-sweep {json}"),
            Format::JsonLines => format!("{{\"trimer_sweep\":{json}}}"),
        }
    }

    fn legs(&self) -> &'static [Leg] {
        match self.direction {
            Direction::Forward => &[Leg::Forward],
            Direction::Backward => &[Leg::Backward],
            Direction::Both => &[Leg::Forward, Leg::Backward],
        }
    }
}

/// Row kinds of a sweep file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RowKind {
    /// A converged, stable point.
    Point,
    /// The end of the branch in this leg.
    Event,
}

/// One line of a sweep file. For an event row, `param` and the physical
/// columns are those of the last stable point found by the bisection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Row number, 0-based, contiguous.
    pub row: usize,
    pub leg: Leg,
    pub kind: RowKind,
    /// Grid index of the point (for an event: of the first failed grid value).
    pub step: usize,
    pub param: f64,
    pub s12: f64,
    pub s13: Option<f64>,
    pub s23: Option<f64>,
    pub volume: Option<f64>,
    pub pressure: Option<f64>,
    pub energy: Option<f64>,
    #[serde(rename = "F12")]
    pub f12: Option<f64>,
    #[serde(rename = "F13")]
    pub f13: Option<f64>,
    #[serde(rename = "F23")]
    pub f23: Option<f64>,
    pub morphology: Morphology,
    pub decay: Option<DecayKind>,
    /// Events: the last stable grid value and the first failed one.
    pub last_stable: Option<f64>,
    pub first_failed: Option<f64>,
    /// Events: the bisection bracket (stable side, failed side).
    pub refined_stable: Option<f64>,
    pub refined_failed: Option<f64>,
    pub new_morphology: Option<Morphology>,
    pub reason: String,
    /// The solver's hint after this point (`SweepSolver::encode_hint`).
    pub warm: String,
}

const COLUMNS: &str = "row,leg,kind,step,param,s12,s13,s23,volume,pressure,energy,F12,F13,F23,morphology,decay,last_stable,first_failed,refined_stable,refined_failed,new_morphology,reason,warm";

fn one_line(s: &str) -> String {
    s.replace(['\n', '\r'], " ")
}

impl Row {
    fn physical(&mut self, sol: &Solution) {
        if let Some(g) = sol.gaps.first() {
            self.s12 = *g;
        }
        self.s13 = sol.gaps.get(1).copied().or(self.s13);
        self.s23 = sol.gaps.get(2).copied().or(self.s23);
        self.volume = Some(sol.volume);
        self.pressure = Some(sol.pressure);
        self.energy = Some(sol.energy);
        self.f12 = Some(sol.f12);
        self.f13 = sol.f13;
        self.f23 = sol.f23;
        self.morphology = sol.morphology;
    }

    /// The physical columns of `other` (the stable end's stored row).
    fn copy_physical(&mut self, other: &Row) {
        (self.s12, self.s13, self.s23) = (other.s12, other.s13, other.s23);
        (self.volume, self.pressure, self.energy) = (other.volume, other.pressure, other.energy);
        (self.f12, self.f13, self.f23) = (other.f12, other.f13, other.f23);
        self.morphology = other.morphology;
    }

    #[allow(clippy::too_many_arguments)]
    fn blank(row: usize, leg: Leg, kind: RowKind, step: usize, param: f64, scene: &Scene, morphology: Morphology) -> Row {
        let three = scene.beads.len() == 3;
        Row {
            row,
            leg,
            kind,
            step,
            param,
            // as the engines see them (rounding of the bead positions clamped)
            s12: scene.gap(0, 1).max(0.0),
            s13: three.then(|| scene.gap(0, 2).max(0.0)),
            s23: three.then(|| scene.gap(1, 2).max(0.0)),
            volume: None,
            pressure: None,
            energy: None,
            f12: None,
            f13: None,
            f23: None,
            morphology,
            decay: None,
            last_stable: None,
            first_failed: None,
            refined_stable: None,
            refined_failed: None,
            new_morphology: None,
            reason: String::new(),
            warm: String::new(),
        }
    }

    fn to_line(&self, format: Format) -> String {
        let mut r = self.clone();
        r.reason = one_line(&r.reason);
        r.warm = one_line(&r.warm);
        match format {
            Format::JsonLines => serde_json::to_string(&r).expect("Row serialises") + "\n",
            Format::Csv => {
                let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
                w.serialize(&r).expect("Row serialises to CSV");
                String::from_utf8(w.into_inner().expect("in-memory CSV")).expect("CSV is UTF-8")
            }
        }
    }

    fn parse(line: &str, format: Format) -> std::result::Result<Row, String> {
        match format {
            Format::JsonLines => serde_json::from_str(line).map_err(|e| e.to_string()),
            Format::Csv => {
                let text = format!("{COLUMNS}\n{line}\n");
                let mut r = csv::ReaderBuilder::new().from_reader(text.as_bytes());
                r.deserialize().next().ok_or_else(|| "empty CSV row".to_string())?.map_err(|e| e.to_string())
            }
        }
    }
}

/// What a sweep file already holds.
struct Existing {
    /// Length of the whole lines (a truncated last line is not counted).
    complete: usize,
    header: bool,
    columns: bool,
    rows: Vec<Row>,
    /// The corrupt last line dropped by `repair` (1-based), if any.
    repaired_line: Option<usize>,
}

/// Reads what a sweep file holds. A row that does not parse, or is out of
/// order, is an error naming its line (1-based, as an editor shows it); with
/// `repair`, such a row on the last line (a damaged final write) is dropped
/// instead (`Existing::repaired_line`), and one followed by more rows is still
/// an error (the file needs a look, not a silent cut).
fn parse_existing(path: &Path, bytes: &[u8], spec: &SweepSpec, repair: bool) -> Result<Existing> {
    // keep only whole lines: a line is finished once its newline is written
    let complete = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
    let text = std::str::from_utf8(&bytes[..complete]).map_err(|_| TrimerError::invalid("out", path.display(), "is not a trimer sweep file (not UTF-8)"))?;
    let mut found = Existing { complete, header: false, columns: false, rows: Vec::new(), repaired_line: None };
    // (1-based line number, byte offset of its start, text without newline)
    let mut offset = 0;
    let mut lines = text.split_inclusive('\n').enumerate().map(|(i, l)| {
        let start = offset;
        offset += l.len();
        (i + 1, start, l.trim_end_matches('\n').trim_end_matches('\r'))
    });
    let header = spec.header();
    match lines.next() {
        None => {
            found.complete = 0;
            return Ok(found);
        }
        Some((_, _, first)) if first == header => found.header = true,
        Some((_, _, first)) => {
            return Err(TrimerError::invalid(
                "out",
                path.display(),
                format!(
                    "already holds a different sweep (or another file); refusing to mix sweeps.\n  in the file: {}\n  this sweep:  {}\nuse another --out, or rerun with the same parameters to resume",
                    first.chars().take(400).collect::<String>(),
                    header
                ),
            ));
        }
    }
    if spec.format == Format::Csv {
        match lines.next() {
            Some((_, _, c)) if c == COLUMNS => found.columns = true,
            None => return Ok(found),
            Some((n, _, other)) => return Err(TrimerError::invalid("out", path.display(), format!("line {n}: unexpected column line {other:?} (expected {COLUMNS:?})"))),
        }
    }
    let mut lines = lines.peekable();
    while let Some((n, start, line)) = lines.next() {
        let k = found.rows.len();
        let problem = match Row::parse(line, spec.format) {
            Ok(row) if row.row == k => {
                found.rows.push(row);
                continue;
            }
            Ok(row) => format!("holds row {} where row {k} was expected", row.row),
            Err(e) => format!("row {k} does not parse ({e})"),
        };
        let last = lines.peek().is_none();
        if repair && last {
            found.complete = start;
            found.repaired_line = Some(n);
            break;
        }
        let how = if last {
            "it is the last line, most likely a damaged final write: rerun with --repair to drop it (that point is computed again)"
        } else if repair {
            "--repair drops only a corrupt last line, and more rows follow this one: fix or delete the line by hand, or use another --out"
        } else {
            "more rows follow it: fix or delete the line by hand (a corrupt last line alone is dropped by --repair), or use another --out"
        };
        let shown: String = line.chars().take(200).collect();
        return Err(TrimerError::invalid("out", path.display(), format!("line {n} {problem}: {shown:?}; {how}")));
    }
    Ok(found)
}

/// The finished rows of the sweep `spec` in the file at `path`, read only (a
/// truncated last line is ignored; a file of another sweep is an error).
pub fn read_rows(path: &Path, spec: &SweepSpec) -> Result<Vec<Row>> {
    let spec = spec.clone().validated()?;
    let bytes = std::fs::read(path).map_err(|e| TrimerError::io(path, e))?;
    Ok(parse_existing(path, &bytes, &spec, false)?.rows)
}

/// The sweep file, open for appending, with the rows already finished. It
/// holds an exclusive `flock` on the file for as long as it is open, so two
/// sweeps never append to one file; the kernel drops the lock when the
/// process ends, however it ends, so a killed sweep leaves no stale lock.
pub struct SweepFile {
    path: PathBuf,
    file: File,
    format: Format,
    /// Rows found on start (resume) plus rows appended since.
    pub(crate) rows: Vec<Row>,
    /// Bytes of a truncated last line dropped on open (0 if none).
    pub dropped_bytes: usize,
    /// The corrupt last line that `--repair` dropped on open (1-based), if any.
    pub repaired_line: Option<usize>,
}

impl SweepFile {
    /// Opens (or creates) the output of `spec` before anything is computed.
    /// A missing directory, or a file holding another sweep, is an error.
    pub fn open(path: &Path, spec: &SweepSpec) -> Result<SweepFile> {
        SweepFile::open_with(path, spec, false)
    }

    /// [`SweepFile::open`]; with `repair`, a corrupt last row is dropped
    /// (and recomputed by the sweep) instead of refused. Another process
    /// writing the file is [`TrimerError::OutputLocked`].
    pub fn open_with(path: &Path, spec: &SweepSpec, repair: bool) -> Result<SweepFile> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            return Err(TrimerError::invalid(
                "out",
                path.display(),
                format!("the directory {} does not exist (create it first)", dir.display()),
            ));
        }
        let mut file = OpenOptions::new().read(true).write(true).create(true).truncate(false).open(path).map_err(|e| TrimerError::io(path, e))?;
        lock_exclusive(&file, path)?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).map_err(|e| TrimerError::io(path, e))?;
        let mut out = SweepFile { path: path.to_path_buf(), file, format: spec.format, rows: Vec::new(), dropped_bytes: 0, repaired_line: None };
        let found = parse_existing(path, &bytes, spec, repair)?;
        out.dropped_bytes = bytes.len() - found.complete;
        out.repaired_line = found.repaired_line;
        out.rows = found.rows;
        out.truncate_to(found.complete)?;
        if !found.header {
            out.append(&(spec.header() + "\n"))?;
        }
        if !found.columns && spec.format == Format::Csv {
            out.append(&format!("{COLUMNS}\n"))?;
        }
        Ok(out)
    }

    fn truncate_to(&mut self, len: usize) -> Result<()> {
        self.file.set_len(len as u64).map_err(|e| TrimerError::io(&self.path, e))?;
        self.file.seek(SeekFrom::End(0)).map_err(|e| TrimerError::io(&self.path, e))?;
        Ok(())
    }

    /// Appends text and makes it durable (flush + fsync) before returning.
    fn append(&mut self, text: &str) -> Result<()> {
        self.file.write_all(text.as_bytes()).map_err(|e| TrimerError::io(&self.path, e))?;
        self.file.flush().map_err(|e| TrimerError::io(&self.path, e))?;
        self.file.sync_data().map_err(|e| TrimerError::io(&self.path, e))
    }

    fn push(&mut self, row: Row) -> Result<()> {
        self.append(&row.to_line(self.format))?;
        self.rows.push(row);
        Ok(())
    }
}

/// Takes an exclusive `flock` on `file`: held by another open file
/// (another sweep) for longer than [`LOCK_GRACE`] is
/// [`TrimerError::OutputLocked`] with the holder's pid when it can be told.
///
/// The grace is for a lock that outlives its file for a moment: a child
/// forked by another thread of this process (an evolver run, a test
/// harness's process) holds a copy of every descriptor until its `exec`
/// closes them, so a sweep file closed and reopened at once can find its
/// own old lock still held (seen in CI). A real second writer holds it for
/// its whole run.
fn lock_exclusive(file: &File, path: &Path) -> Result<()> {
    use std::os::unix::io::AsRawFd;
    let t0 = std::time::Instant::now();
    loop {
        // SAFETY: flock on a file descriptor we own; it only takes a lock.
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0 {
            return Ok(());
        }
        let e = std::io::Error::last_os_error();
        match e.raw_os_error() {
            Some(libc::EINTR) => continue,
            Some(libc::EWOULDBLOCK) if t0.elapsed() < LOCK_GRACE => std::thread::sleep(std::time::Duration::from_millis(10)),
            Some(libc::EWOULDBLOCK) => return Err(TrimerError::OutputLocked { path: path.display().to_string(), holder: lock_holder(file) }),
            _ => return Err(TrimerError::io(path, e)),
        }
    }
}

/// How long [`lock_exclusive`] waits for a held lock to go before it
/// refuses the second writer.
const LOCK_GRACE: std::time::Duration = std::time::Duration::from_millis(500);

/// The pid holding a `flock` on `file`'s inode, or `None` when it cannot
/// be told.
///
/// First from `/proc/locks` (`N: FLOCK ADVISORY WRITE PID MAJ:MIN:INODE
/// START END`, device in hex), by device and inode. On overlay and some
/// sandboxed filesystems that line does not carry what `stat` shows (CI saw
/// the holder go unnamed), so next a listed pid that really has the file
/// open (one of its `/proc/PID/fd` links stats to our device and inode),
/// and last the one other process with the file open at all.
fn lock_holder(file: &File) -> Option<u32> {
    use std::os::unix::fs::MetadataExt;
    let m = file.metadata().ok()?;
    let dev = m.dev();
    let (major, minor) = (((dev >> 8) & 0xfff) | ((dev >> 32) & !0xfff), (dev & 0xff) | ((dev >> 12) & !0xff));
    let me = std::process::id();
    // (pid, device and inode) of every FLOCK line
    type FileId = (u64, u64, u64);
    let lines: Vec<(u32, Option<FileId>)> = std::fs::read_to_string("/proc/locks")
        .map(|locks| {
            locks
                .lines()
                .filter_map(|l| {
                    let f: Vec<&str> = l.split_whitespace().collect();
                    // a blocked waiter's line has "->" after the number
                    let f = if f.get(1) == Some(&"->") { &f[1..] } else { &f[..] };
                    if f.get(1) != Some(&"FLOCK") {
                        return None;
                    }
                    let pid = f.get(4)?.parse().ok()?;
                    let mut id = f.get(5).map(|s| s.split(':'));
                    let id = id.as_mut().and_then(|id| Some((u64::from_str_radix(id.next()?, 16).ok()?, u64::from_str_radix(id.next()?, 16).ok()?, id.next()?.parse::<u64>().ok()?)));
                    Some((pid, id))
                })
                .collect()
        })
        .unwrap_or_default();
    if let Some(&(pid, _)) = lines.iter().find(|(_, id)| *id == Some((major, minor, m.ino()))) {
        return Some(pid);
    }
    let has_open = |pid: u32| -> bool {
        let Ok(fds) = std::fs::read_dir(format!("/proc/{pid}/fd")) else { return false };
        fds.flatten().any(|fd| std::fs::metadata(fd.path()).is_ok_and(|f| f.dev() == m.dev() && f.ino() == m.ino()))
    };
    if let Some(&(pid, _)) = lines.iter().find(|&&(pid, _)| pid != me && pid != 0 && has_open(pid)) {
        return Some(pid);
    }
    let mut others = std::fs::read_dir("/proc").ok()?.flatten().filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok()).filter(|&pid| pid != me && has_open(pid));
    match (others.next(), others.next()) {
        (Some(pid), None) => Some(pid),
        _ => None,
    }
}

/// What a sweep did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepSummary {
    /// Rows found in the file on start (kept, not recomputed).
    pub resumed_rows: usize,
    /// Rows written by this run.
    pub new_rows: usize,
    /// Bytes of a truncated last line dropped on start.
    pub dropped_bytes: usize,
    /// The corrupt last line dropped on start by `--repair` (1-based).
    pub repaired_line: Option<usize>,
    /// Solver calls made by this run (grid points and bisection steps).
    pub solver_calls: usize,
}

/// The grid indices of a leg, in walking order.
fn leg_order(spec: &SweepSpec, leg: Leg, rows: &[Row]) -> Vec<usize> {
    match (leg, spec.direction) {
        (Leg::Forward, _) => (0..=spec.steps).collect(),
        (Leg::Backward, Direction::Both) => {
            // back from where the out leg stopped: its last stable grid point
            let turn = rows.iter().filter(|r| r.leg == Leg::Forward && r.kind == RowKind::Point).map(|r| r.step).next_back();
            match turn {
                Some(t) => (0..t).rev().collect(),
                None => Vec::new(),
            }
        }
        (Leg::Backward, _) => (0..=spec.steps).rev().collect(),
    }
}

/// One solve of morphology `morph`; a solution of another morphology is the
/// decay "morphology changed" (followed as the new morphology if possible).
fn solve_as<S: SweepSolver>(solver: &mut S, scene: &Scene, hint: Option<&S::Hint>, morph: Morphology, surface: bool) -> std::result::Result<Converged<S::Hint>, PointFailure> {
    let c = if surface { solver.solve_point_with_surface(scene, hint)? } else { solver.solve_point(scene, hint)? };
    if c.solution.morphology != morph {
        return Err(PointFailure::Decay {
            kind: DecayKind::MorphologyChanged,
            reason: format!("asked for {morph}, the solver converged to {}", c.solution.morphology),
            new_morphology: Some(c.solution.morphology),
            unstable: None,
        });
    }
    Ok(c)
}

/// The `gaps=s12,s13,s23` word of a stored warm-start hint (trimer and
/// dimer hints share it), or None when it is not three numbers.
pub(crate) fn hint_gaps(v: &str) -> Option<[f64; 3]> {
    let g: Vec<f64> = v.split(',').map(|x| x.parse().ok()).collect::<Option<_>>()?;
    <[f64; 3]>::try_from(g).ok()
}

/// Whether a bisection bracket of width `width` has reached the tolerance
/// `tol`: up to a relative slack of 1e-9, so that a bracket equal to the
/// tolerance but for rounding (0.13 - 0.1275 = 0.0025000000000000022 against
/// 0.0025) is not halved once more (a cold point's solve for nothing).
pub fn within_tol(width: f64, tol: f64) -> bool {
    width.abs() <= tol * (1.0 + 1e-9)
}

/// Runs (or resumes) the sweep `spec` with `solver`, writing to `out`.
///
/// Where a point decays and the solver names the morphology the liquid turns
/// into (`new_morphology`, or a solution of another morphology), and the
/// solver supports it, the event row records it and the leg continues on that
/// morphology from the same grid point, cold (no hint); otherwise the leg ends.
/// In `both` mode the way back starts on the morphology the way out ended on
/// (hysteresis).
///
/// The output is opened, and the spec and the engine's support for the
/// morphology checked, before the first point is solved. Each finished row is
/// durable before the next point starts. A solver `Error` stops the sweep with
/// that error; rerunning resumes after the last finished row.
pub fn run<S: SweepSolver>(spec: &SweepSpec, solver: &mut S, out: &Path) -> Result<SweepSummary> {
    run_with(spec, solver, out, false)
}

/// [`run`]; with `repair`, a corrupt last row of the output is dropped and
/// recomputed instead of refused ([`SweepFile::open_with`]).
pub fn run_with<S: SweepSolver>(spec: &SweepSpec, solver: &mut S, out: &Path, repair: bool) -> Result<SweepSummary> {
    run_exporting(spec, solver, out, repair, None)
}

/// [`run_with`], writing each grid point's liquid surface into `meshes`
/// ([`MeshDir`]); the solver's support for it is checked before any point.
pub fn run_exporting<S: SweepSolver>(spec: &SweepSpec, solver: &mut S, out: &Path, repair: bool, meshes: Option<&MeshDir>) -> Result<SweepSummary> {
    let spec = spec.clone().validated()?;
    solver.supports(spec.morphology)?;
    if meshes.is_some() {
        solver.exports_surfaces()?;
    }
    if solver.engine() != spec.engine {
        return Err(TrimerError::invalid("engine", solver.engine(), format!("the sweep names engine {}", spec.engine)));
    }
    let mut file = SweepFile::open_with(out, &spec, repair)?;
    let mut summary = SweepSummary { resumed_rows: file.rows.len(), dropped_bytes: file.dropped_bytes, repaired_line: file.repaired_line, ..Default::default() };
    // The state after the last finished row, from the file: the hint of the last
    // point (none right after a switch of morphology, which starts cold) and the
    // morphology being followed.
    let mut hint: Option<S::Hint> = match file.rows.last() {
        Some(r) if r.kind == RowKind::Event && r.new_morphology.is_some() => None,
        _ => file.rows.iter().rev().find(|r| r.kind == RowKind::Point).and_then(|r| solver.load_hint(&r.warm, &HintStore::new(out, r.row))),
    };
    let mut morph = match file.rows.last() {
        Some(r) => r.new_morphology.unwrap_or(r.morphology),
        None => spec.morphology,
    };
    // the row of the last point this run solved (the stable end of a bracket)
    let mut last_point: Option<Row> = None;
    // progress: grid points done out of those the legs will walk (a leg that
    // ends in a decay drops the rest of its points from the total)
    let per_leg = spec.steps + 1;
    let mut total = per_leg * spec.legs().len();
    let resumed = file.rows.iter().filter(|r| r.kind == RowKind::Point).count();
    let mut points_done = resumed;
    let points = |done: usize, total: usize| crate::progress::report(crate::progress::Event::Points { done, total: total.max(done), resumed });
    crate::progress::report(crate::progress::Event::Stage(format!("sweep {} ({} {})", spec.param, spec.engine, spec.morphology)));
    points(points_done, total);
    for &leg in spec.legs() {
        let last_of_leg = file.rows.iter().rev().find(|r| r.leg == leg).cloned();
        if last_of_leg.as_ref().is_some_and(|r| r.kind == RowKind::Event && r.new_morphology.is_none()) {
            total -= per_leg - file.rows.iter().filter(|r| r.leg == leg && r.kind == RowKind::Point).count().min(per_leg);
            points(points_done, total);
            continue; // this leg already ended in a decay
        }
        let order = leg_order(&spec, leg, &file.rows);
        total = total + order.len() - per_leg;
        points(points_done, total);
        let done: Vec<usize> = file.rows.iter().filter(|r| r.leg == leg && r.kind == RowKind::Point).map(|r| r.step).collect();
        if done.len() > order.len() || done[..] != order[..done.len()] {
            return Err(TrimerError::invalid("out", out.display(), format!("the {leg:?} rows do not follow this sweep's grid")));
        }
        // the last stable grid point of the morphology followed, before the next
        // point: on this leg, else the turn; none right after a switch
        let mut switched_at: Option<usize> = None;
        let mut last_stable: Option<usize> = match &last_of_leg {
            Some(r) if r.kind == RowKind::Event => {
                switched_at = Some(r.step);
                None
            }
            Some(r) => Some(r.step),
            None => match leg {
                Leg::Backward if spec.direction == Direction::Both => order.first().map(|i| i + 1),
                _ => None,
            },
        };
        let mut k = done.len();
        while k < order.len() {
            let i = order[k];
            let x = spec.value(i);
            let scene = spec.scene_of(x, morph)?;
            summary.solver_calls += 1;
            match solve_as(solver, &scene, hint.as_ref(), morph, meshes.is_some()) {
                Ok(c) => {
                    let mut row = Row::blank(file.rows.len(), leg, RowKind::Point, i, x, &scene, morph);
                    row.physical(&c.solution);
                    if let Some(m) = meshes {
                        m.write(row.row, &c.solution, &scene)?;
                    }
                    row.warm = solver.store_hint(&c.hint, &HintStore::new(out, row.row))?;
                    file.push(row)?;
                    summary.new_rows += 1;
                    hint = Some(c.hint);
                    last_point = file.rows.last().cloned();
                    last_stable = Some(i);
                    k += 1;
                    points_done += 1;
                    points(points_done, total);
                }
                Err(PointFailure::Error(e)) => return Err(e),
                Err(PointFailure::Decay { kind, reason, new_morphology, unstable }) => {
                    let mut row = Row::blank(file.rows.len(), leg, RowKind::Event, i, x, &scene, morph);
                    row.decay = Some(kind);
                    row.first_failed = Some(x);
                    row.reason = reason;
                    let mut next = new_morphology;
                    // the unstable solution at the bracket's failed end, if the solver reached one
                    let mut far = unstable.map(|u| (scene.clone(), u));
                    if let Some(j) = last_stable {
                        let mut lo = spec.value(j);
                        let mut hi = x;
                        row.last_stable = Some(lo);
                        // the physical columns of the stable end: its stored row
                        // (also after a resume: it is not solved again)
                        let mut lo_phys = last_point.take().filter(|r| r.step == j).or_else(|| file.rows.iter().rev().find(|r| r.kind == RowKind::Point && r.step == j).cloned()).ok_or_else(|| {
                            TrimerError::invalid("out", out.display(), format!("no stored point at grid index {j}, the last stable one"))
                        })?;
                        let mut lo_hint = hint.clone();
                        while !within_tol(hi - lo, spec.bisect_tol) {
                            let m = 0.5 * (lo + hi);
                            let mid = spec.scene_of(m, morph)?;
                            summary.solver_calls += 1;
                            match solve_as(solver, &mid, lo_hint.as_ref(), morph, false) {
                                Ok(c) => {
                                    lo = m;
                                    lo_phys.physical(&c.solution);
                                    lo_hint = Some(c.hint);
                                }
                                Err(PointFailure::Decay { kind, reason, new_morphology, unstable }) => {
                                    hi = m;
                                    row.decay = Some(kind);
                                    row.reason = reason;
                                    next = new_morphology;
                                    far = unstable.map(|u| (mid, u));
                                }
                                Err(PointFailure::Error(e)) => return Err(e),
                            }
                        }
                        row.param = lo;
                        row.copy_physical(&lo_phys);
                        row.refined_stable = Some(lo);
                        row.refined_failed = Some(hi);
                        if let Some(h) = &lo_hint {
                            row.warm = solver.store_hint(h, &HintStore::new(out, row.row))?;
                        }
                    }
                    if let Some((sc, u)) = &far {
                        let text = one_line(&solver.describe_unstable(sc, u));
                        if !text.is_empty() {
                            row.warm = if row.warm.is_empty() { text } else { format!("{} {text}", row.warm) };
                        }
                    }
                    // follow the new morphology from this grid point, when the
                    // engine can, and not twice at one point (no ping-pong)
                    let follow = match next {
                        Some(m) if switched_at == Some(i) => {
                            row.reason.push_str(&format!(" [the solver suggests {m}; not followed: a second change of morphology at one point]"));
                            None
                        }
                        Some(m) => match solver.supports(m).and_then(|_| spec.scene_of(x, m).map(|_| ())) {
                            Ok(()) => Some(m),
                            Err(e) => {
                                row.reason.push_str(&format!(" [the solver suggests {m}; not followed: {e}]"));
                                None
                            }
                        },
                        None => None,
                    };
                    row.new_morphology = follow;
                    file.push(row)?;
                    summary.new_rows += 1;
                    match follow {
                        Some(m) => {
                            morph = m;
                            hint = None;
                            last_point = None;
                            last_stable = None;
                            switched_at = Some(i);
                        }
                        None => {
                            total -= order.len() - k;
                            points(points_done, total);
                            break;
                        }
                    }
                }
            }
        }
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> SweepSpec {
        SweepSpec {
            param: Param::Gap,
            from: 0.0,
            to: 0.3,
            steps: 3,
            direction: Direction::Both,
            morphology: Morphology::Bridge,
            gaps: vec![],
            pair: 0,
            control: Some(Control::Volume(0.05)),
            theta_deg: 5.0,
            engine: EngineKind::Axisym,
            bisect_tol: 1e-6,
            format: Format::Csv,
            engine_settings: None,
        }
        .validated()
        .unwrap()
    }

    #[test]
    fn grid_hits_both_ends_exactly() {
        let s = SweepSpec { from: 0.1, to: 0.7, steps: 7, ..spec() };
        assert_eq!(s.value(0), 0.1);
        assert_eq!(s.value(7), 0.7);
        assert!(s.value(3) > s.value(2));
    }

    #[test]
    fn rows_round_trip_in_both_formats_with_awkward_text() {
        let sc = spec().scene(0.1).unwrap();
        let mut r = Row::blank(4, Leg::Backward, RowKind::Event, 2, 0.1, &sc, Morphology::Bridge);
        r.decay = Some(DecayKind::VolumeExchange);
        r.reason = "a, \"quoted\"\nreason".into();
        r.f12 = Some(1.0 / 3.0);
        for f in [Format::Csv, Format::JsonLines] {
            let line = r.to_line(f);
            assert_eq!(line.matches('\n').count(), 1, "one row, one line: {line:?}");
            let back = Row::parse(line.trim_end_matches('\n'), f).unwrap();
            assert_eq!(back.reason, "a, \"quoted\" reason");
            assert_eq!(Row { reason: r.reason.clone(), ..back }, r);
        }
    }
}
