//! Stability diagrams: the lines where a morphology stops being a stable
//! solution, computed as a deterministic list of independent sweeps, run in
//! parallel, sharded across machines and merged.
//!
//! # Method
//! A diagram ([`DiagramSpec`]) is a list of [`Task`]s, each one resumable
//! sweep ([`crate::sweep`]) of one family at one fixed value of the other
//! control: for the trimer's volume plane, one volume sweep per s12 (from
//! V = 0.2, or 0.28 at paper resolution, downwards, s13 = s23 = 0), which
//! follows the trimer until it snaps in, bursts or de-coalesces; for the
//! exact engine's two-bead bridge ([`System::Bridge`], the cheap system the
//! machinery is tested on), one gap sweep per volume (or pressure) up to the
//! rupture fold. The list depends on the spec only, so shard K of N is
//! `tasks[i]` for `i % N == K - 1` and any shard can run anywhere.
//!
//! Each sweep runs through [`trace::Traced`], which stores with every row the
//! point's fold indicator (the lowest eigenvalue of the constrained Hessian,
//! or the exact bridge's dV/dr_n) and the shape descriptors d, h. The sweep's
//! decay event gives the line's kind (snap-in, burst, de-coalescence,
//! rupture, ...) and its bisection bracket; [`locate`] then places the line
//! point as a continuation tool would: a fold by extrapolating the squared
//! eigenvalue to zero from the last stable points (checked against the
//! bracket), a burst or de-coalescence by extrapolating h or d to zero, and
//! says how it was located and how accurately ([`lines`]). The landmarks
//! (kink where the burst and snap-in lines meet, cusp where the snap-in fold
//! ends) are read off adjacent sweeps, with the s12 spacing as their
//! uncertainty.
//!
//! The trimer's pressure plane needs no runs of its own: the pressure
//! ensemble's stable set lies inside the volume ensemble's, so each volume
//! family also gives where the pressure-controlled trimer ends (the first
//! minimum of P along it, or the volume-plane line if that comes first;
//! [`lines::pressure_point`]). A volume-plane trimer diagram writes it into
//! `DIR/pressure/`; `--plane pressure` for the trimer is refused and says so.
//!
//! Cost (coarse, measured on the shared 2-core machine at load 8-12): the
//! sweep's own default of three levels took 5-13 min of wall time per
//! point; the diagram defaults to level 1 (coarse) or 2 (paper)
//! ([`default_refinements`]), which took 0.5-13 min per point at that load
//! (the long ones: V 0.12 -> 0.10 at s12 = 0.1, nine Newton volume steps of
//! 2 % with a Newton-first level 1 that evolver aborted and a groomed redo).
//! Grooming one block per Newton volume step instead of two cut the warm
//! level-0 job from 32.7 s to 13.0 s of evolver CPU but blew up at s12 = 0.1,
//! V 0.165 -> 0.1625 where two blocks hold: not used.
//!
//! What is not computed: the dimer's pop-out line (no dimer continuation
//! across s12). The dimer window is two volume sweeps of the dimer at
//! s12 = 0 from V = 0.13 (`--dimer-window`, [`DimerWindow`]; `only` runs
//! them alone), each point after the first warm from its neighbour's flow
//! state, cold when that fails ([`crate::sweep::dimer`]); the top is the walk up's pop-out fold,
//! located from the probe's lowest eigenvalue like the trimer's snap-in
//! ([`locate::fold`], or [`locate::fold_at_failure`] when the solver fails
//! next to it), the bottom the walk down's de-coalescence (d -> 0,
//! [`locate::zero`]). The outputs say what is missing instead of guessing.
//!
//! # The dimer window (measured, session 9)
//! Session 8's run classed V = 0.1325, 0.135, 0.14 as solver failures
//! because the level-0 flow was still moving after its 50 blocks. It was
//! not the fold slowing the flow down: over the second half of the 50
//! blocks the seam crept by 1.6e-3 at V = 0.13 (under the 2e-3 bar), 2.4e-3
//! at 0.1325, 2.2e-3 at 0.135 and 2.5e-3 at 0.14, about equally while the
//! lowest eigenvalue halved (level 1: 18.12, 15.69, 13.49, 9.01). A 200-block
//! flow at V = 0.14 (the generated job run by hand) settles: seam y 0.65206
//! at block 50, 0.65223-0.65241 from block 60 to 98, a plateau 1.4e-3 short
//! of Newton's level-0 equilibrium (0.65377; the flow holds its guards and
//! unmerged squeezed vertices). Newton, started from the 50-block state,
//! met `h_tol` in 4-5 steps at levels 0 and 1 at all four volumes, and the
//! probe was stable; started after 5 blocks (the same job, edited) it
//! diverged at level 0 (E to 1e14), so the flow is needed as Newton's start,
//! not as the verdict. The dimer solve now reports a
//! [`crate::evolver::dimer::DimerState`] and the sweep classifies by it.
//! The coarse dimer steps are 0.005 ([`dimer_grid`]) so that the walk up
//! has three stable points before its fold: from V = 0.13, 0.135, 0.14 the
//! eigenvalue models put the fold at V = 0.1450 +- 0.0019 (level 1; the
//! paper: 0.15).
//!
//! Cost of a cold dimer point (evolver CPU at level 1): continuation 13.6 s,
//! flow with its probe and Newton level 0 68 s, level 1 with its probe
//! 35 s (V = 0.14); 5-7 min of wall time at load 6-8, 15-20 min at load 15.
//! Since session 10 a point after a converged one starts warm from that
//! point's flow state (the continuation and 40 of the 50 flow blocks
//! saved; [`crate::sweep::dimer`] has the measured cost and why not from
//! its Newton state). A diagram directory of an earlier session has no
//! warm-start settings in its dimer tasks, so adding the dimer window to it
//! with this version is refused as another spec: use a new `--out`.
//! Session 9's coarse run (`--dimer-window only`, level 1): the walk up is
//! stable at V = 0.13, 0.135, 0.14 (bit for bit session 8's points) and,
//! bisected, 0.1425 (lowest eigenvalue 18.12, 13.49, 9.01, 5.69); from the
//! cold start at V = 0.145 (and 0.15, by hand) the flow fills the throat
//! (seam to y = -2.4, -3.3; flow index > 0) and Newton diverges (E to
//! 1e20): the pop-out. From the last three stable points the eigenvalue
//! models agree on V = 0.14418 (spread 5e-5; from 0.13-0.14 alone: 0.1450
//! +- 0.0019, level 0 0.1458 +- 0.0022), 0.006 below the paper's 0.15 and
//! at level 1 only. A cold start near a fold may leave the shrinking basin
//! before the fold (no warm start here), so a decayed cold start bounds
//! the fold only loosely. The bisection's last point, V = 0.14375,
//! converged at levels 0 and 1 with lowest eigenvalue 1.23 (level 0) and
//! -0.53 (level 1): the sweep classes it as unstable (`unidentified`), so
//! `landmarks.json` says volume_max 0.143125 +- 0.000625 (the bracket
//! 0.1425-0.14375). But an index-1 dimer next to the fold is its unstable
//! branch, which exists below the fold only: the signed eigenvalue fitted
//! through 0.14, 0.1425, 0.14375 (x = x_c + a l^2 + b l^3) puts the level-1
//! fold at 0.14376, the stable points alone at 0.14418, so the top is V =
//! 0.1440 +- 0.0003 (level 1), and the bracket midpoint is 0.001 low. The
//! event row now carries the failed end's trace when it is a converged
//! unstable solution ([`trace`]), and [`locate::fold_through`] interpolates
//! the signed eigenvalue through it: the same rows give V = 0.1438 +-
//! 0.0004 (session 10, no new solves; the run's event row was given the
//! far end's eigenvalue from its evolver log, as it predates the field).
//! The walk down is stable at 0.12875 (lowest
//! eigenvalue 19.50, d 0.0237, against 0.0276 at 0.13). At V = 0.1275 and
//! 0.125: the flow settles (d 0.021,
//! 0.013; flow probe index 0, lowest eigenvalue 10.2, 7.4 at level 0,
//! against 17.9 at 0.13), then Newton's squeeze merges hundreds of
//! vertices at the nearly closed neck (520 at 0.125) and diverges (E to
//! 3e13-3e15): solver failures, not a de-coalescence (session 7 saw the
//! same at 0.12), so the window's bottom is not reached by the solver. It
//! is read off d(V) of the converged dimers instead ([`lines::dimer_bottom`],
//! as a burst off h): d of both walks (0.1041 at 0.1425 down to 0.0237 at
//! 0.12875) extrapolated to zero, V = 0.1212 +- 0.0075 (paper 0.115): the
//! line through the last two, 0.0075 beyond the last stable point (6x
//! their spacing); the parabola through the last three turns away from
//! zero (d is convex, its slope 10.6, 6.0, 3.9, 3.1 falling with V), so the
//! uncertainty is the whole distance extrapolated. The sweep's bisection
//! also ran one solve more than its tolerance asks on both walks (0.13 -
//! 0.1275 = 0.0025000000000000022 > 0.0025), now stopped by a relative
//! slack ([`crate::sweep::within_tol`]).
//!
//! # Files
//! `DIR/diagram.json` (the spec, shard and task names: a rerun with another
//! spec is refused, the same one resumes), `DIR/tasks/NAME.csv` (one sweep
//! file per task, with its `.warm` hints; every finished point is durable
//! before the next starts, so a killed run loses none), and, when the whole
//! task list is present (an unsharded run, or [`merge`]): `lines.csv`,
//! `landmarks.json`, `tasks.csv`, `curves.csv` (the d(V), h(V) curves),
//! `diagram.svg`, `curves_d.svg`, `curves_h.svg` (and `pressure/` with the
//! same files for a trimer volume plane). [`merge_with`] `partial` writes them
//! from the finished tasks of a run still going (`"partial": true`). The
//! command line appends one timing record per invocation to `runs.jsonl`
//! ([`reproduce::RunRecord`]), and every solver call appends its wall and
//! evolver CPU time to `tasks/NAME.times.csv` ([`timing`]: a record, not an
//! output; `trimer bench diagram --dir DIR` turns it into the time for
//! `--jobs` 1-8). The outputs depend only on the
//! task files, which depend only on the spec, so a merge of shards writes the
//! same bytes as an unsharded run. A run holds a `flock` on `DIR/.lock`.
//! With `--export-mesh-dir MESHES`, every grid point's surface goes to
//! `MESHES/TASK/point-NNNN.EXT` ([`Engines::exporting_meshes`]): named by
//! task and row, so shards may share MESHES and give an unsharded run's files.

pub mod figures;
pub mod lines;
pub mod locate;
pub mod matched;
pub(crate) mod output;
pub mod progress;
pub mod reproduce;
mod svg;
pub mod timing;
pub mod trace;

use std::fs::OpenOptions;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

use crate::error::{Result, TrimerError};
use crate::evolver::EvolverOptions;
use crate::evolver::runner::ProcessRunner;
use crate::scene::{Control, Morphology};
use crate::solution::EngineKind;
use crate::sweep::{self, Direction, Format, Param, SweepSpec, SweepSummary};

use progress::Progress;
use trace::Traced;

/// The plane of the diagram: the fixed control of each family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Plane {
    /// Volume control: lines in the (V, s12) plane.
    Volume,
    /// Pressure control: lines in the (P, s12) plane.
    Pressure,
}

/// How finely the plane is sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Resolution {
    /// A quick look: few families, coarse steps.
    Coarse,
    /// The paper's two digits: denser families and steps.
    Paper,
}

/// What the diagram is of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum System {
    /// Three beads, s13 = s23 = 0, the trimer followed in volume per s12 (evolver).
    Trimer,
    /// Two beads, the exact bridge followed in gap per volume or pressure
    /// (its rupture line; instant, the machinery's test system).
    Bridge,
}

/// Everything that defines a diagram; recorded in `DIR/diagram.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiagramSpec {
    pub system: System,
    pub plane: Plane,
    pub theta_deg: f64,
    pub resolution: Resolution,
    /// The fixed value of each family (trimer: s12; bridge: V or P) instead
    /// of the resolution's list.
    pub values: Option<Vec<f64>>,
    /// The evolver settings that change results (the trimer sweep's), or None.
    pub engine_settings: Option<serde_json::Value>,
    /// Whether the dimer window's families at s12 = 0 are in the diagram
    /// (absent from `diagram.json` when not, so older diagrams resume).
    #[serde(default, skip_serializing_if = "DimerWindow::is_without")]
    pub dimer_window: DimerWindow,
}

/// The dimer window's families in a trimer diagram: two volume sweeps of the
/// dimer at s12 = 0 (three touching beads), from V = [`DIMER_START`], where
/// the evolver dimer is known stable, up to its pop-out into a trimer and
/// down to its de-coalescence ([`dimer_grid`]). Appended after the s12
/// families, so the trimer tasks keep their indices (and shards).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum DimerWindow {
    /// Trimer families only.
    #[default]
    Without,
    /// The trimer families and the dimer window.
    With,
    /// The dimer window only (no trimer families; `--values` refused).
    Only,
}

impl DimerWindow {
    fn is_without(&self) -> bool {
        *self == DimerWindow::Without
    }
}

/// The volume the dimer window's families start from: the evolver dimer
/// converges there to level 2 and is stable (lowest eigenvalue 17.96; 18.12
/// at level 1, the replay's `tests/data/three/dimer_solve_V0.13`).
pub const DIMER_START: f64 = 0.13;

/// The dimer window's two sweeps (to, steps, bisection tolerance), up and
/// down from [`DIMER_START`]: coarse steps 0.005 to 0.17 and 0.09 with a
/// bisection to 0.0025 (the paper's window, 0.115-0.15, is 0.035 wide);
/// paper steps 0.005, bisection to 0.00125. Coarse steps were 0.01 until
/// session 9: the top fold lies about 0.015 above the start (the level-1
/// eigenvalue 18.1, 15.7, 13.5, 9.0 at V = 0.13, 0.1325, 0.135, 0.14), so
/// 0.01 steps leave two stable points before it, too few for the
/// three-point fold models and for reading a solver failure as the fold
/// ([`locate::TREND_POINTS`]). A cold point costs 100-150 s of evolver CPU
/// at level 1 (5-7 min of wall time on the loaded machine); the points after
/// it start warm ([`crate::sweep::dimer`]).
pub(crate) fn dimer_grid(resolution: Resolution) -> [(f64, usize, f64); 2] {
    match resolution {
        Resolution::Coarse => [(0.17, 8, 0.0025), (0.09, 8, 0.0025)],
        Resolution::Paper => [(0.17, 8, 0.00125), (0.09, 8, 0.00125)],
    }
}

/// One independent piece of a diagram: one sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    /// Position in the diagram's task list (the shard key).
    pub index: usize,
    /// File stem of its sweep, `DIR/tasks/NAME.csv`.
    pub name: String,
    /// The fixed value (s12, V or P).
    pub fixed: f64,
    pub sweep: SweepSpec,
}

/// Shard K of N (1-based K).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard { k: 1, n: 1 };

    /// Whether task `index` belongs to this shard.
    pub fn owns(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }
}

impl std::str::FromStr for Shard {
    type Err = TrimerError;
    fn from_str(s: &str) -> Result<Shard> {
        let bad = || TrimerError::invalid("shard", s, "K/N with 1 <= K <= N (e.g. 2/8; under SLURM: $SLURM_ARRAY_TASK_ID/N)");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if k == 0 || n == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// The paper's values (Semprebon et al. 2016, section III.A, theta0 = 5 deg).
pub mod paper {
    /// The cusp (bifurcation point) (V*, s12*).
    pub const CUSP: (f64, f64) = (0.26, 0.22);
    /// The kink where snap-in and burst lines meet (V, s12).
    pub const KINK: (f64, f64) = (0.09, 0.125);
    /// Stable dimers at s12 = 0 for V between these.
    pub const DIMER_WINDOW: (f64, f64) = (0.115, 0.15);
    /// The pressure plane (section III.C): the kink (P, s12) where burst and
    /// snap-in meet, stated as (-8.0, 0.12) and, two sentences later, as
    /// (-8.5, 0.12); the cusp (-2.3, 0.4), outside the paper's plotted range.
    pub const PRESSURE_KINK: (f64, f64) = (-8.0, 0.12);
    pub const PRESSURE_KINK_ALSO: (f64, f64) = (-8.5, 0.12);
    pub const PRESSURE_CUSP: (f64, f64) = (-2.3, 0.4);
}

impl DiagramSpec {
    /// The default fixed values of each family.
    fn default_values(&self) -> Vec<f64> {
        match (self.system, self.plane, self.resolution) {
            (System::Trimer, _, Resolution::Coarse) => vec![0.05, 0.1, 0.15, 0.2, 0.25],
            (System::Trimer, _, Resolution::Paper) => (0..13).map(|i| round6(0.03 + 0.02 * i as f64)).collect(),
            (System::Bridge, Plane::Volume, Resolution::Coarse) => vec![0.005, 0.01, 0.02, 0.05, 0.1],
            (System::Bridge, Plane::Volume, Resolution::Paper) => (0..20).map(|i| round6(0.001 * 200f64.powf(i as f64 / 19.0))).collect(),
            (System::Bridge, Plane::Pressure, Resolution::Coarse) => vec![-8.0, -4.0, -2.0, -1.0],
            (System::Bridge, Plane::Pressure, Resolution::Paper) => (0..16).map(|i| round6(-16.0 * 0.5f64.powf(i as f64 / 3.0))).collect(),
        }
    }

    /// The fixed values of the s12 (or bridge) families, in task order
    /// (none with [`DimerWindow::Only`]).
    pub fn values(&self) -> Vec<f64> {
        if self.dimer_window == DimerWindow::Only {
            return Vec::new();
        }
        self.values.clone().unwrap_or_else(|| self.default_values())
    }

    /// Checks the spec before any work: the plane the system can do, theta0,
    /// the fixed values (finite, distinct, in range).
    pub fn validated(self) -> Result<DiagramSpec> {
        if !(self.theta_deg.is_finite() && (0.0..90.0).contains(&self.theta_deg)) {
            return Err(TrimerError::invalid("theta", self.theta_deg, "must be in [0, 90) degrees"));
        }
        if self.system == System::Trimer && self.plane == Plane::Pressure {
            return Err(TrimerError::Unsupported {
                engine: "evolver".into(),
                what: "--plane pressure for the trimer".into(),
                reason: "the trimer's pressure plane is derived from its volume families (no trimer pressure sweeps): run --plane volume, whose DIR/pressure/ holds the pressure-plane lines and landmarks".into(),
            });
        }
        if self.dimer_window != DimerWindow::Without && (self.system != System::Trimer || self.plane != Plane::Volume) {
            return Err(TrimerError::invalid("dimer-window", format!("{:?}", self.dimer_window).to_lowercase(), "only for the trimer's volume plane (--system trimer --plane volume)"));
        }
        if self.dimer_window == DimerWindow::Only && self.values.is_some() {
            return Err(TrimerError::invalid("values", format!("{:?}", self.values.clone().unwrap_or_default()), "none with --dimer-window only (it runs the dimer families at s12 = 0 alone)"));
        }
        let values = self.values();
        if values.is_empty() && self.dimer_window != DimerWindow::Only {
            return Err(TrimerError::invalid("values", "[]", "at least one family"));
        }
        for (i, v) in values.iter().enumerate() {
            let ok = match (self.system, self.plane) {
                (System::Trimer, _) => (0.0..=1.0).contains(v),
                (System::Bridge, Plane::Volume) => v.is_finite() && *v > 0.0,
                (System::Bridge, Plane::Pressure) => v.is_finite() && *v < 0.0,
            };
            if !ok {
                let allowed = match (self.system, self.plane) {
                    (System::Trimer, _) => "s12 values in [0, 1]",
                    (System::Bridge, Plane::Volume) => "volumes > 0",
                    (System::Bridge, Plane::Pressure) => "pressures < 0 (concave bridges; they rupture on opening the gap)",
                };
                return Err(TrimerError::invalid("values", v, allowed));
            }
            if values[..i].contains(v) {
                return Err(TrimerError::invalid("values", v, "distinct values (this one is listed twice)"));
            }
        }
        Ok(self)
    }

    /// The task list: one sweep per fixed value, in the order of [`DiagramSpec::values`].
    pub fn tasks(&self) -> Result<Vec<Task>> {
        let fine = self.resolution == Resolution::Paper;
        self.values()
            .into_iter()
            .enumerate()
            .map(|(index, fixed)| {
                let sweep = match self.system {
                    System::Trimer => {
                        let (from, to, steps, tol) = trimer_grid(self.resolution, fixed);
                        self.evolver_volume_family(Morphology::Trimer, fixed, (from, to, steps), tol)
                    }
                    System::Bridge => {
                        let (control, scale) = match self.plane {
                            Plane::Volume => (Control::Volume(fixed), fixed.cbrt()),
                            // at theta0 = 5 the bridge at P ruptures near s = 0.28 / sqrt(|P|)
                            Plane::Pressure => (Control::Pressure(fixed), 0.25 / fixed.abs().sqrt()),
                        };
                        let to = round6(1.5 * (1.0 + 0.5 * self.theta_deg.to_radians()) * scale);
                        let (steps, tol) = if fine { (32, 1e-6) } else { (8, 1e-3 * to) };
                        SweepSpec {
                            param: Param::Gap,
                            from: 0.0,
                            to,
                            steps,
                            direction: Direction::Forward,
                            morphology: Morphology::Bridge,
                            gaps: vec![],
                            pair: 0,
                            control: Some(control),
                            theta_deg: self.theta_deg,
                            engine: EngineKind::Axisym,
                            bisect_tol: tol,
                            format: Format::Csv,
                            engine_settings: None,
                        }
                    }
                };
                let key = match self.system {
                    System::Trimer => "s12",
                    System::Bridge if self.plane == Plane::Volume => "V",
                    System::Bridge => "P",
                };
                Ok(Task { index, name: format!("{index:03}_{key}{fixed}"), fixed, sweep: sweep.validated()? })
            })
            .chain(self.dimer_tasks())
            .enumerate()
            .map(|(i, t)| t.map(|t| Task { index: i, ..t }))
            .collect()
    }

    /// An evolver volume sweep of `morphology` at s12 = `s12` (s13 = s23 =
    /// 0) over `(from, to, steps)`, forward, bisecting to `tol`. Its sweep
    /// file records the settings of its own solver only ([`task_settings`]).
    fn evolver_volume_family(&self, morphology: Morphology, s12: f64, (from, to, steps): (f64, f64, usize), tol: f64) -> SweepSpec {
        SweepSpec {
            param: Param::Volume,
            from,
            to,
            steps,
            direction: Direction::Forward,
            morphology,
            gaps: vec![s12, 0.0, 0.0],
            pair: 0,
            control: None,
            theta_deg: self.theta_deg,
            engine: EngineKind::Evolver,
            bisect_tol: tol,
            format: Format::Csv,
            engine_settings: task_settings(self.engine_settings.as_ref(), morphology),
        }
    }

    /// The dimer window's sweeps (named `NNN_dimer_up`, `NNN_dimer_down`;
    /// their indices are set by [`DiagramSpec::tasks`]).
    fn dimer_tasks(&self) -> Vec<Result<Task>> {
        if self.dimer_window == DimerWindow::Without {
            return Vec::new();
        }
        let first = self.values().len();
        dimer_grid(self.resolution)
            .into_iter()
            .zip(["up", "down"])
            .enumerate()
            .map(|(k, ((to, steps, tol), way))| {
                let sweep = self.evolver_volume_family(Morphology::Dimer, 0.0, (DIMER_START, to, steps), tol);
                let index = first + k;
                Ok(Task { index, name: format!("{index:03}_dimer_{way}"), fixed: 0.0, sweep: sweep.validated()? })
            })
            .collect()
    }
}

/// The settings a task's sweep file records, out of the diagram's
/// ([`Engines::settings`]: the trimer sweep's, with the dimer window the
/// dimer's under `dimer`): a trimer family the trimer's alone, a dimer
/// family the dimer's alone. So a trimer family's file does not depend on
/// whether the diagram also has the dimer window: adding `--dimer-window
/// with` to a diagram (a new `--out` holding copies of its task files)
/// resumes its finished trimer families instead of refusing them.
fn task_settings(all: Option<&serde_json::Value>, morphology: Morphology) -> Option<serde_json::Value> {
    let all = all?;
    if morphology == Morphology::Dimer {
        return Some(all.get("dimer").cloned().unwrap_or_else(|| all.clone()));
    }
    let mut own = all.clone();
    if let Some(m) = own.as_object_mut() {
        m.remove("dimer");
    }
    Some(own)
}

/// The finest refinement level of each trimer point when `--max-refinements`
/// is not given: 1 (6144 facets in the quarter model) for coarse, 2 for
/// paper. The sweep's own default (3 levels) cost 5-13 min of wall time per
/// point on the loaded machine (load 5-11 on 2 cores); level 1 took 0.5-2 min
/// per warm point there, 15-40 s of evolver CPU.
/// The diagram's time limit of one evolver run when `--timeout` is not
/// given: a cold trimer start at s12 = 0.15-0.25 and V = 0.28 took more than
/// the solve's 600 s on a 2-core machine at load 10-15 (session 7), and a
/// timed-out point ends its family, so the diagram waits longer than a
/// single solve before it calls a run hung.
pub const DEFAULT_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(3000);

pub fn default_refinements(resolution: Resolution) -> u32 {
    match resolution {
        Resolution::Coarse => 1,
        Resolution::Paper => 2,
    }
}

/// The volume grid of the trimer family at `s12`: (from, to, steps,
/// bisection tolerance). The sweep must start on the trimer branch, above
/// the snap-in line, which rises from the kink (V ~ 0.09, s12 ~ 0.125) to
/// the cusp (~0.26, ~0.22): coarse families above s12 = 0.16 start at
/// V = 0.28, the others at 0.2 (below 0.16 the snap-in and burst lie under
/// 0.15, and each grid point above costs a solve). Coarse steps are 0.02 in
/// V with a bisection to 0.005 (the fold and zero extrapolations place the
/// line inside that bracket); paper steps 0.01 from 0.28, bisection to
/// 0.00125.
///
/// Coarse families above [`CUSP_BAND_FROM`] are past the cusp (no fold):
/// they are there for the minimum over V of the lowest eigenvalue, which
/// locates the cusp ([`locate::cusp`]). That minimum lies on the cusp's
/// axis, the common tangent of the snap-in and pop-out lines there, which
/// leaves the cusp (~0.26-0.28, ~0.22) with a slope dV/ds12 between the
/// pop-out line's (~0.5, from the dimer window's top at s12 = 0) and the
/// computed snap-in line's (1.8, from 0.15 to 0.2): at s12 = 0.25 between
/// V ~ 0.295 and 0.33, at 0.3 between 0.32 and 0.42. A cusp-band family
/// walks [`CUSP_BAND_STEPS`] steps of 0.02 down from [`cusp_band_top`]
/// (0.40 -> 0.24 at s12 = 0.25, 0.46 -> 0.30 at 0.3) and only that: each
/// point costs a solve, and the de-coalescence far below is not needed
/// for the cusp. Its cold start is the continuation at that larger volume.
/// At V = 0.28 the continuation's bead steps (at s12 = 0.25) aborted at
/// s12 = 0.2225, within about 0.02 of the cusp: the smallest distance of a
/// free vertex to a mirror plane fell from 0.012 to 0.0002 over the last 8
/// steps, then evolver's Newton stopped with ERROR 2552 "hessian setup
/// skipped fixed quantity" and a SIGABRT. Whether the cusp's soft mode or
/// the mesh (a vertex sliding onto the plane) caused it is not settled; at
/// the band's top the bead steps pass farther from the cusp.
pub(crate) fn trimer_grid(resolution: Resolution, s12: f64) -> (f64, f64, usize, f64) {
    match resolution {
        Resolution::Paper => (0.28, 0.06, 22, 0.00125),
        Resolution::Coarse if s12 > CUSP_BAND_FROM => {
            let top = cusp_band_top(s12);
            (top, round6(top - 0.02 * CUSP_BAND_STEPS as f64), CUSP_BAND_STEPS, 0.005)
        }
        Resolution::Coarse if s12 > 0.16 => (0.28, 0.04, 12, 0.005),
        Resolution::Coarse => (0.2, 0.04, 8, 0.005),
    }
}

/// Coarse families above this s12 walk the cusp band ([`trimer_grid`]).
pub const CUSP_BAND_FROM: f64 = 0.24;

/// Steps of 0.02 in V of a cusp-band family.
pub const CUSP_BAND_STEPS: usize = 8;

/// The top of a cusp-band family: 0.34 + 1.2 (s12 - 0.2) (the middle of
/// the two slopes' guesses plus half the band), rounded up to 0.02.
pub fn cusp_band_top(s12: f64) -> f64 {
    round6(((0.34 + 1.2 * (s12 - 0.2)) / 0.02 - 1e-6).ceil() * 0.02)
}

fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// Runs the sweep of one task into its file (the executor's one hook: tests
/// substitute a runner that crashes or counts).
pub trait TaskRunner: Sync {
    fn run(&self, task: &Task, out: &Path, progress: Arc<dyn Progress>) -> Result<SweepSummary>;
}

/// The engines themselves: the exact bridge, or the evolver trimer (each
/// task its own [`crate::sweep::trimer::TrimerSweep`] and runner, each
/// evolver run its own process and directory); optionally writing each
/// point's surface ([`Engines::exporting_meshes`]).
pub struct Engines {
    trimer: Option<(EvolverOptions, ProcessRunner)>,
    meshes: Option<(PathBuf, crate::export::MeshFormat)>,
}

impl Engines {
    /// For `system`: the trimer locates evolver now (missing: an error
    /// before any work).
    pub fn for_system(system: System, opts: &EvolverOptions) -> Result<Engines> {
        let trimer = match system {
            System::Trimer => Some((opts.clone(), ProcessRunner::locate(opts.evolver.clone(), opts.precision, opts.keep.clone())?)),
            System::Bridge => None,
        };
        Ok(Engines { trimer, meshes: None })
    }

    /// Each task's sweep writes its grid points' surfaces to
    /// `dir/TASK/point-NNNN.EXT` (TASK the task's name, NNNN the row in its
    /// sweep file: [`sweep::MeshDir`]), so shards writing into one `dir`
    /// never collide and give the files an unsharded run gives. `dir` is
    /// made and checked writable now, before any work. Not part of the
    /// spec (it changes no result); a resumed task writes its new points'.
    pub fn exporting_meshes(mut self, dir: &Path, format: crate::export::MeshFormat) -> Result<Engines> {
        sweep::MeshDir::create(dir, format)?;
        self.meshes = Some((dir.to_path_buf(), format));
        Ok(self)
    }

    fn trimer_sweep(&self, o: &EvolverOptions, r: &ProcessRunner) -> crate::sweep::trimer::TrimerSweep<ProcessRunner> {
        crate::sweep::trimer::TrimerSweep::new(o.clone(), r.clone(), true)
    }

    /// The settings that change results, for [`DiagramSpec::engine_settings`]:
    /// the trimer sweep's, and with the dimer window the dimer's under `dimer`.
    pub fn settings(&self, dimer_window: DimerWindow) -> Option<serde_json::Value> {
        self.trimer.as_ref().map(|(o, r)| {
            let mut s = self.trimer_sweep(o, r).settings();
            if dimer_window != DimerWindow::Without
                && let Some(m) = s.as_object_mut()
            {
                m.insert("dimer".into(), crate::sweep::dimer::DimerSweep::new(o.clone(), r.clone()).settings());
            }
            s
        })
    }
}

impl TaskRunner for Engines {
    fn run(&self, task: &Task, out: &Path, progress: Arc<dyn Progress>) -> Result<SweepSummary> {
        let meshes = self.meshes.as_ref().map(|(dir, format)| sweep::MeshDir::create(dir.join(&task.name), *format)).transpose()?;
        let meshes = meshes.as_ref();
        match (task.sweep.engine, &self.trimer) {
            (EngineKind::Axisym, _) => sweep::run_exporting(&task.sweep, &mut Traced::new(sweep::AxisymSweep, progress, &task.name).timed(out), out, false, meshes),
            (EngineKind::Evolver, Some((o, r))) if task.sweep.morphology == Morphology::Dimer => {
                let inner = crate::sweep::dimer::DimerSweep::new(o.clone(), r.clone());
                sweep::run_exporting(&task.sweep, &mut Traced::new(inner, progress, &task.name).timed(out), out, false, meshes)
            }
            (EngineKind::Evolver, Some((o, r))) => {
                let inner = self.trimer_sweep(o, r);
                sweep::run_exporting(&task.sweep, &mut Traced::new(inner, progress, &task.name).timed(out), out, false, meshes)
            }
            (e, _) => Err(TrimerError::invalid("engine", e, "the diagram's engines were not set up for this task")),
        }
    }
}

/// How to run a diagram.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    /// Worker threads (tasks run concurrently).
    pub jobs: usize,
    pub shard: Shard,
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// Tasks in the whole diagram and in this shard.
    pub tasks_total: usize,
    pub tasks_in_shard: usize,
    /// Rows found in the task files on start, and written by this run.
    pub resumed_rows: usize,
    pub new_rows: usize,
    pub solver_calls: usize,
    /// The final outputs were written (the whole task list is in DIR).
    pub outputs_written: bool,
}

/// The manifest `DIR/diagram.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Manifest {
    trimer_diagram: DiagramSpec,
    /// None for a whole diagram (unsharded or merged).
    shard: Option<Shard>,
    /// The names of the tasks this directory holds.
    tasks: Vec<String>,
}

impl Manifest {
    fn text(&self) -> String {
        serde_json::to_string_pretty(self).expect("manifest serialises") + "\n"
    }
}

/// Opens `dir` for a run: creates it, takes its lock, and checks or writes
/// its manifest (another diagram there is refused).
fn open_dir(dir: &Path, manifest: &Manifest) -> Result<std::fs::File> {
    std::fs::create_dir_all(dir.join("tasks")).map_err(|e| TrimerError::io(dir, e))?;
    let lock_path = dir.join(".lock");
    let lock = OpenOptions::new().create(true).truncate(false).write(true).open(&lock_path).map_err(|e| TrimerError::io(&lock_path, e))?;
    {
        use std::os::unix::io::AsRawFd;
        // SAFETY: flock on a file descriptor we own; it only takes a lock.
        if unsafe { libc::flock(lock.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            return Err(TrimerError::OutputLocked { path: dir.display().to_string(), holder: None });
        }
    }
    let path = dir.join("diagram.json");
    match std::fs::read_to_string(&path) {
        Ok(old) => {
            let same = serde_json::from_str::<Manifest>(&old).is_ok_and(|m| m == *manifest);
            if !same {
                return Err(TrimerError::invalid(
                    "out",
                    dir.display(),
                    format!("holds another diagram (or shard); refusing to mix.\n  in {}: {}\n  this run: {}use another --out, or the same options to resume", path.display(), old.trim(), manifest.text()),
                ));
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => output::write_atomic(&path, &manifest.text())?,
        Err(e) => return Err(TrimerError::io(&path, e)),
    }
    Ok(lock)
}

fn task_path(dir: &Path, task: &Task) -> PathBuf {
    dir.join("tasks").join(format!("{}.csv", task.name))
}

/// A rough count of the solver calls of a sweep: its grid and a bisection.
fn estimate(task: &Task) -> usize {
    let s = &task.sweep;
    let width = (s.to - s.from).abs() / s.steps as f64;
    s.steps + 1 + (width / s.bisect_tol).log2().ceil().max(0.0) as usize
}

/// Runs (or resumes) shard `opts.shard` of the diagram `spec` in `dir`, with
/// `opts.jobs` tasks at a time; writes the final outputs when the shard is
/// the whole diagram. A task whose sweep fails stops only itself: the others
/// finish, then the first error is returned (rerunning resumes).
pub fn run(spec: &DiagramSpec, dir: &Path, opts: RunOptions, runner: &dyn TaskRunner, progress: Arc<dyn Progress>) -> Result<RunSummary> {
    let spec = spec.clone().validated()?;
    if opts.jobs == 0 {
        return Err(TrimerError::invalid("jobs", 0, "at least 1"));
    }
    let all = spec.tasks()?;
    let mine: Vec<Task> = all.iter().filter(|t| opts.shard.owns(t.index)).cloned().collect();
    let whole = opts.shard.n == 1;
    let manifest = Manifest { trimer_diagram: spec.clone(), shard: (!whole).then_some(opts.shard), tasks: mine.iter().map(|t| t.name.clone()).collect() };
    let _lock = open_dir(dir, &manifest)?;
    let labels: Vec<String> = mine.iter().map(|t| t.name.clone()).collect();
    let estimates: Vec<usize> = mine.iter().map(estimate).collect();
    progress.begin(&labels, &estimates);
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<(usize, Result<SweepSummary>)>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.min(mine.len()) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(task) = mine.get(i) else { break };
                    let path = task_path(dir, task);
                    let done = sweep::read_rows(&path, &task.sweep).map(|r| r.len()).unwrap_or(0);
                    progress.task_started(&task.name, done);
                    let r = runner.run(task, &path, progress.clone());
                    progress.task_finished(&task.name, r.is_ok());
                    if let Err(e) = &r {
                        eprintln!("diagram: task {} stopped: {e} (its finished points are kept; rerun to resume)", task.name);
                    }
                    results.lock().unwrap_or_else(|e| e.into_inner()).push((i, r));
                }
            });
        }
    });
    let mut results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    results.sort_by_key(|(i, _)| *i);
    let mut summary = RunSummary { tasks_total: all.len(), tasks_in_shard: mine.len(), ..Default::default() };
    let mut first_error = None;
    for (_, r) in results {
        match r {
            Ok(s) => {
                summary.resumed_rows += s.resumed_rows;
                summary.new_rows += s.new_rows;
                summary.solver_calls += s.solver_calls;
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    if whole {
        output::finish(dir, &spec, &all)?;
        summary.outputs_written = true;
    }
    Ok(summary)
}

/// Joins the shard directories `inputs` (all shards of one diagram, each
/// once) into `out` (a new directory, or an earlier merge of the same
/// diagram): copies their task files and writes the outputs an unsharded run
/// writes (the same bytes). The evolver hints (`tasks/NAME.csv.warm/`) stay
/// in the shard directories, where a resumed shard needs them.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<()> {
    merge_with(inputs, out, false)
}

/// [`merge`]; with `partial`, unfinished or missing tasks are allowed (a
/// snapshot of a run still going, or stopped): the outputs then come from
/// the finished tasks, and `landmarks.json` says `"partial": true` and names
/// the others. The inputs are only read (a running shard keeps its lock).
pub fn merge_with(inputs: &[PathBuf], out: &Path, partial: bool) -> Result<()> {
    let mut shards: Vec<(Manifest, PathBuf)> = Vec::new();
    for d in inputs {
        let path = d.join("diagram.json");
        let text = std::fs::read_to_string(&path).map_err(|e| TrimerError::io(&path, e))?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| TrimerError::invalid("merge input", path.display(), format!("is not a trimer diagram manifest ({e})")))?;
        shards.push((m, d.clone()));
    }
    let Some((first, _)) = shards.first() else {
        return Err(TrimerError::invalid("merge inputs", "none", "at least one shard directory"));
    };
    let spec = first.trimer_diagram.clone();
    let n = first.shard.map_or(1, |s| s.n);
    let mut owner: Vec<Option<&Path>> = vec![None; n];
    for (m, d) in &shards {
        if m.trimer_diagram != spec {
            return Err(TrimerError::invalid("merge input", d.display(), "holds a shard of another diagram than the first input"));
        }
        let s = m.shard.unwrap_or(Shard::WHOLE);
        if s.n != n {
            return Err(TrimerError::invalid("merge input", d.display(), format!("is shard {s}, the first input is of {n} shards")));
        }
        if owner[s.k - 1].replace(d).is_some() {
            return Err(TrimerError::invalid("merge input", d.display(), format!("shard {s} is given twice")));
        }
    }
    if let Some(k) = owner.iter().position(|o| o.is_none()) {
        return Err(TrimerError::invalid("merge inputs", inputs.len(), format!("shard {}/{n} is missing", k + 1)));
    }
    let all = spec.tasks()?;
    let manifest = Manifest { trimer_diagram: spec.clone(), shard: None, tasks: all.iter().map(|t| t.name.clone()).collect() };
    let _lock = open_dir(out, &manifest)?;
    for t in &all {
        let from = task_path(owner[t.index % n].expect("every shard present"), t);
        let to = task_path(out, t);
        if from == to {
            continue;
        }
        let text = match std::fs::read_to_string(&from) {
            Err(e) if partial && e.kind() == std::io::ErrorKind::NotFound => continue,
            r => r.map_err(|e| TrimerError::io(&from, e))?,
        };
        output::write_atomic(&to, &text)?;
    }
    output::write_outputs(out, &spec, &all, partial)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The coarse grids: families past s12 = 0.24 walk the cusp band (0.40
    /// -> 0.24 at 0.25, 0.46 -> 0.30 at 0.3), the others as before.
    #[test]
    fn coarse_families_past_the_cusp_walk_the_cusp_band() {
        assert_eq!(trimer_grid(Resolution::Coarse, 0.25), (0.4, 0.24, 8, 0.005));
        assert_eq!(trimer_grid(Resolution::Coarse, 0.3), (0.46, 0.3, 8, 0.005));
        assert_eq!(trimer_grid(Resolution::Coarse, 0.2), (0.28, 0.04, 12, 0.005));
        assert_eq!(trimer_grid(Resolution::Coarse, 0.1), (0.2, 0.04, 8, 0.005));
        assert_eq!(trimer_grid(Resolution::Paper, 0.25), (0.28, 0.06, 22, 0.00125));
    }

    /// With the dimer window a trimer family's sweep file records the same
    /// settings as without it (so its finished file resumes), a dimer family
    /// the dimer's alone.
    #[test]
    fn a_trimer_family_does_not_depend_on_the_dimer_window() {
        let settings = serde_json::json!({"levels": 1, "tol": 0.001, "dimer": {"flow_blocks": 50}});
        let spec = |w: DimerWindow, s: serde_json::Value| DiagramSpec { system: System::Trimer, plane: Plane::Volume, theta_deg: 5.0, resolution: Resolution::Coarse, values: Some(vec![0.1]), engine_settings: Some(s), dimer_window: w };
        let without = spec(DimerWindow::Without, serde_json::json!({"levels": 1, "tol": 0.001})).tasks().unwrap();
        let with = spec(DimerWindow::With, settings).tasks().unwrap();
        assert_eq!(with.len(), 3);
        assert_eq!(with[0].sweep, without[0].sweep);
        assert_eq!(with[1].sweep.engine_settings, Some(serde_json::json!({"flow_blocks": 50})));
        assert_eq!(with[1].sweep.morphology, Morphology::Dimer);
    }
}
