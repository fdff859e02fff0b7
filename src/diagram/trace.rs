//! What a diagram needs of each sweep point beyond the sweep's row: the fold
//! indicator (lowest eigenvalue of the constrained Hessian, or the exact
//! engine's equivalent) and the shape descriptors d and h.
//!
//! [`Traced`] wraps any [`SweepSolver`]: its hint is the inner hint plus the
//! point's [`PointTrace`], and the trace is appended to the row's `warm`
//! text (`<inner warm> #diag lambda=.. d=.. h=..`), so it is written with
//! the row, durably, and a resumed sweep reads back exactly what an
//! uninterrupted one wrote. Each call of the inner solver is also reported to
//! a [`Progress`] sink.
//!
//! An event row whose failed end is a converged but unstable solution of
//! the swept morphology (the decay's `unstable`: Hessian index >= 1, next to
//! a fold its unstable branch) also carries that solution's trace, after the
//! stable end's: `... #diag <stable end> #far lambda=.. d=.. h=..`
//! ([`PointTrace::far_of_warm`]), so the fold can be interpolated through
//! the signed eigenvalue ([`super::locate::fold_through`]).

use std::sync::Arc;

use crate::error::Result;
use crate::scene::{Control, Morphology, Scene};
use crate::solution::{EngineKind, Solution};
use crate::sweep::{Converged, HintStore, PointFailure, SweepSolver};

use super::progress::Progress;

/// The marker between the inner solver's warm text and the trace.
const MARK: &str = "#diag ";

/// The marker of an event row's far-end (unstable) trace, after the trace.
const FAR: &str = "#far ";

/// The quantities of one converged point a diagram locates lines with.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PointTrace {
    /// The fold indicator: > 0 on the stable branch, -> 0 at its fold.
    pub lambda: Option<f64>,
    /// Meniscus distance d and lamella thickness h (trimer).
    pub d: Option<f64>,
    pub h: Option<f64>,
}

impl PointTrace {
    /// The trace of a solution: the Hessian probe's lowest eigenvalue and d,
    /// h for the evolver trimer (d for the dimer: its neck's distance from
    /// bead 3); for the exact two-bead bridge, dV/dr_n * r_n / V
    /// in volume control (zero at the rupture fold) or dP/dr_n * r_n in
    /// pressure control (zero at the pressure fold), both > 0 on the stable
    /// branch.
    pub fn of(scene: &Scene, sol: &Solution) -> PointTrace {
        if let Some(t) = sol.details.trimer() {
            return PointTrace { lambda: t.stability.verdict.as_ref().map(|v| v.lowest_eigenvalue), d: t.d, h: t.h };
        }
        if let Some(d) = sol.details.dimer() {
            return PointTrace { lambda: d.stability.verdict.as_ref().map(|v| v.lowest_eigenvalue), d: d.d, h: None };
        }
        if sol.engine == EngineKind::Axisym && scene.beads.len() == 2 {
            let b = crate::axisym::solve_bridge(sol.gaps[0], scene.theta0_deg.to_radians(), scene.control, crate::axisym::Branch::Stable).ok();
            let lambda = b.map(|b| match scene.control {
                Control::Volume(_) => b.dvolume_dneck * b.neck_radius / b.volume,
                Control::Pressure(_) => b.dpressure_dneck * b.neck_radius,
            });
            return PointTrace { lambda, d: None, h: None };
        }
        let lambda = sol.details.stability().and_then(|s| s.verdict.as_ref()).map(|v| v.lowest_eigenvalue);
        PointTrace { lambda, d: None, h: None }
    }

    /// One line of text: `lambda=.. d=.. h=..` (exact round trip).
    pub fn encode(&self) -> String {
        let o = |x: Option<f64>| x.map_or("none".to_string(), |v| v.to_string());
        format!("lambda={} d={} h={}", o(self.lambda), o(self.d), o(self.h))
    }

    pub fn decode(text: &str) -> Option<PointTrace> {
        let mut t = PointTrace::default();
        for word in text.split_whitespace() {
            let (k, v) = word.split_once('=')?;
            let x = if v == "none" { None } else { Some(v.parse::<f64>().ok()?) };
            match k {
                "lambda" => t.lambda = x,
                "d" => t.d = x,
                "h" => t.h = x,
                _ => return None,
            }
        }
        Some(t)
    }

    /// The trace stored in a sweep row's `warm` text, if any.
    pub fn of_warm(warm: &str) -> Option<PointTrace> {
        let (_, t) = split_warm(warm);
        PointTrace::decode(t?)
    }

    /// The trace of an event row's failed end (an unstable solution of the
    /// swept morphology), if the row carries one.
    pub fn far_of_warm(warm: &str) -> Option<PointTrace> {
        PointTrace::decode(split_far(warm).1?)
    }
}

/// (warm text before the far trace, far trace text).
fn split_far(warm: &str) -> (&str, Option<&str>) {
    match warm.rfind(FAR) {
        Some(i) => (warm[..i].trim_end(), Some(&warm[i + FAR.len()..])),
        None => (warm, None),
    }
}

/// (inner warm text, trace text), without a far trace.
fn split_warm(warm: &str) -> (&str, Option<&str>) {
    let (warm, _) = split_far(warm);
    match warm.rfind(MARK) {
        Some(i) => (warm[..i].trim_end(), Some(&warm[i + MARK.len()..])),
        None => (warm, None),
    }
}

/// The hint of a traced solver.
#[derive(Clone, Debug)]
pub struct TracedHint<H> {
    pub inner: H,
    pub trace: PointTrace,
}

/// A sweep solver whose rows also carry each point's [`PointTrace`].
pub struct Traced<S> {
    pub inner: S,
    progress: Arc<dyn Progress>,
    /// What the progress lines name the task by.
    label: String,
    /// The task's timing file ([`super::timing`]), if kept.
    times: Option<std::path::PathBuf>,
}

impl<S> Traced<S> {
    pub fn new(inner: S, progress: Arc<dyn Progress>, label: impl Into<String>) -> Self {
        Traced { inner, progress, label: label.into(), times: None }
    }

    /// Appends every call's wall and evolver CPU time to the timing file of
    /// the task file `task_csv` ([`super::timing::times_path`]).
    pub fn timed(mut self, task_csv: &std::path::Path) -> Self {
        self.times = Some(super::timing::times_path(task_csv));
        self
    }
}

impl<S: SweepSolver> Traced<S> {
    /// The inner solver's point (with its surface when `surface`), reported
    /// to the progress sink, with its trace.
    fn traced(&mut self, scene: &Scene, hint: Option<&TracedHint<S::Hint>>, surface: bool) -> std::result::Result<Converged<TracedHint<S::Hint>>, PointFailure> {
        let inner = hint.map(|h| &h.inner);
        let (t0, c0) = (std::time::Instant::now(), crate::evolver::runner::thread_child_cpu_s());
        let r = if surface { self.inner.solve_point_with_surface(scene, inner) } else { self.inner.solve_point(scene, inner) };
        if let Some(path) = &self.times {
            let (control, value) = match scene.control {
                Control::Volume(v) => ("volume", v),
                Control::Pressure(p) => ("pressure", p),
            };
            let start = match &r {
                Ok(c) => c.solution.details.dimer().and_then(|d| d.sweep.as_ref()).map_or(String::new(), |n| n.start.clone()),
                Err(_) => String::new(),
            };
            let outcome = match &r {
                Ok(_) => "point".to_string(),
                Err(PointFailure::Decay { kind, .. }) => serde_json::to_value(kind).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default(),
                Err(PointFailure::Error(_)) => "error".to_string(),
            };
            let t = super::timing::PointTime { control, value, s12: scene.gap(0, 1).max(0.0), wall_s: t0.elapsed().as_secs_f64(), cpu_s: crate::evolver::runner::thread_child_cpu_s() - c0, start, outcome };
            // a record, not an output: a write failure is reported, the run goes on
            if let Err(e) = super::timing::append(path, &t) {
                eprintln!("diagram: timing not recorded: {e}");
            }
        }
        let at = format!("{} s12={:.4} {}", self.label, scene.gap(0, 1).max(0.0), control_text(scene));
        self.progress.point(&self.label, &at);
        let c = r?;
        let trace = PointTrace::of(scene, &c.solution);
        Ok(Converged { solution: c.solution, hint: TracedHint { inner: c.hint, trace } })
    }
}

fn control_text(scene: &Scene) -> String {
    match scene.control {
        Control::Volume(v) => format!("V={v:.5}"),
        Control::Pressure(p) => format!("P={p:.5}"),
    }
}

impl<S: SweepSolver> SweepSolver for Traced<S> {
    type Hint = TracedHint<S::Hint>;

    fn engine(&self) -> EngineKind {
        self.inner.engine()
    }

    fn supports(&self, morphology: Morphology) -> Result<()> {
        self.inner.supports(morphology)
    }

    fn exports_surfaces(&self) -> Result<()> {
        self.inner.exports_surfaces()
    }

    fn solve_point_with_surface(&mut self, scene: &Scene, hint: Option<&Self::Hint>) -> std::result::Result<Converged<Self::Hint>, PointFailure> {
        self.traced(scene, hint, true)
    }

    fn solve_point(&mut self, scene: &Scene, hint: Option<&Self::Hint>) -> std::result::Result<Converged<Self::Hint>, PointFailure> {
        self.traced(scene, hint, false)
    }

    fn store_hint(&mut self, hint: &Self::Hint, store: &HintStore) -> Result<String> {
        let inner = self.inner.store_hint(&hint.inner, store)?;
        Ok(if inner.is_empty() { format!("{MARK}{}", hint.trace.encode()) } else { format!("{inner} {MARK}{}", hint.trace.encode()) })
    }

    fn describe_unstable(&self, scene: &Scene, solution: &Solution) -> String {
        format!("{FAR}{}", PointTrace::of(scene, solution).encode())
    }

    fn load_hint(&self, text: &str, store: &HintStore) -> Option<Self::Hint> {
        let (inner, trace) = split_warm(text);
        let trace = trace.and_then(PointTrace::decode)?;
        let inner = self.inner.load_hint(inner, store)?;
        Some(TracedHint { inner, trace })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn traces_round_trip_through_the_warm_text() {
        let t = PointTrace { lambda: Some(1.0 / 3.0), d: None, h: Some(2e-17) };
        let warm = format!("dump=3.dmp level=0 {MARK}{}", t.encode());
        assert_eq!(PointTrace::of_warm(&warm), Some(t));
        assert_eq!(split_warm(&warm).0, "dump=3.dmp level=0");
        assert_eq!(PointTrace::of_warm("P=-4"), None);
        assert_eq!(PointTrace::decode("lambda=x"), None);
        // an event row: the stable end's trace, then the unstable far end's
        let far = PointTrace { lambda: Some(-0.531_406_559_484_500_1), d: Some(0.15), h: None };
        let event = format!("{warm} {FAR}{}", far.encode());
        assert_eq!((PointTrace::of_warm(&event), PointTrace::far_of_warm(&event)), (Some(t), Some(far)));
        assert_eq!(split_warm(&event).0, "dump=3.dmp level=0");
        assert_eq!(PointTrace::far_of_warm(&warm), None);
    }
}
