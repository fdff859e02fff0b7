//! From the finished rows of each task's sweep to the diagram: one line point
//! per family (where its sweep ended in a decay), the d(V) and h(V) curves,
//! each task's outcome, and the landmarks read off adjacent families.
//!
//! A line point's kind is the sweep's decay kind; how it is placed follows
//! the kind ([`crate::diagram::locate`]): folds (snap-in, pop-out, rupture,
//! volume exchange) from the fold indicator, burst from h, de-coalescence
//! from d, the rest (coalescence, an unidentified unstable mode) from the
//! bisection bracket. A sweep that ended because the solver lost the branch
//! (`solver_failed`) gives the family's fold ([`fold_line`]) bracketed
//! between its last stable point and the failure when the eigenvalue trend
//! supports it ([`locate::fold_at_failure`]; method
//! `fold_bracketed_by_solver_failure`, `tasks.csv` says it was read so),
//! otherwise no line point, and `tasks.csv` says which rule kept it a
//! failure. A sweep that reached the end of its grid gives no line point.
//!
//! Landmarks (trimer, volume plane; families sorted by s12):
//! - the kink: between the last family (in s12) ending in a burst and the
//!   next one ending in a snap-in; s12 is the midpoint of the two (their
//!   half spacing is its uncertainty), V the burst and snap-in lines'
//!   volumes interpolated there (uncertainty: half their difference plus
//!   the points' own);
//! - the cusp, where the snap-in fold ends ([`landmarks_of`], volume
//!   plane): from the minimum over V of the lowest eigenvalue along the
//!   families past the last snap-in family (those that reached the end of
//!   their grid or a de-coalescence without a fold), extrapolated in s12 to
//!   zero inside the bracket (last snap-in family, first family past it)
//!   ([`locate::cusp`]); when that finds none (no such family has an
//!   interior minimum), and in the pressure plane: between the last family
//!   ending in a snap-in and the next one ending in a de-coalescence (its d
//!   falls continuously), s12 as for the kink, the control the snap-in line
//!   extrapolated from its last two points (uncertainty: the change over
//!   the bracket);
//! - the dimer window: the ends of the two dimer families at s12 = 0
//!   ([`dimer_window`]; the diagram's `--dimer-window`), not derived in the
//!   pressure plane.
//!
//! The pressure plane of the same families ([`pressure_point`]) gives line
//! points located in P; the landmarks are read off them by the same rules.

use serde::Serialize;

use super::locate::{self, Bracket, Location, Method};
use super::trace::PointTrace;
use super::{Plane, System, Task, paper};
use crate::scene::{Control, Morphology};
use crate::sweep::{DecayKind, Leg, Param, Row, RowKind};

/// The kind of a stability line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LineKind {
    SnapIn,
    PopOut,
    Burst,
    #[serde(rename = "decoalescence")]
    DeCoalescence,
    /// Separate bridges merge (the three-bridge coalescence line).
    Coalescence,
    /// A bridge ends at its fold (two beads; or too little liquid).
    Rupture,
    /// Communicating bridges exchange liquid until one is sucked up.
    VolumeExchange,
    /// The branch became unstable in a mode the sweep did not identify.
    Unidentified,
}

impl LineKind {
    pub fn name(&self) -> &'static str {
        match self {
            LineKind::SnapIn => "snap_in",
            LineKind::PopOut => "pop_out",
            LineKind::Burst => "burst",
            LineKind::DeCoalescence => "decoalescence",
            LineKind::Coalescence => "coalescence",
            LineKind::Rupture => "rupture",
            LineKind::VolumeExchange => "volume_exchange",
            LineKind::Unidentified => "unidentified",
        }
    }

    fn of(kind: DecayKind) -> Option<LineKind> {
        Some(match kind {
            DecayKind::SnapIn => LineKind::SnapIn,
            DecayKind::PopOut => LineKind::PopOut,
            DecayKind::Burst => LineKind::Burst,
            DecayKind::DeCoalescence => LineKind::DeCoalescence,
            DecayKind::Coalescence => LineKind::Coalescence,
            DecayKind::Rupture => LineKind::Rupture,
            DecayKind::VolumeExchange => LineKind::VolumeExchange,
            DecayKind::MorphologyChanged => LineKind::Unidentified,
            DecayKind::SolverFailed => return None,
        })
    }

    /// What the liquid most likely becomes (the paper's section III.A).
    fn after(&self) -> &'static str {
        match self {
            LineKind::SnapIn => "dimer",
            LineKind::PopOut => "trimer",
            LineKind::Burst | LineKind::DeCoalescence => "bridges",
            LineKind::Coalescence => "other",
            LineKind::Rupture => "none",
            LineKind::VolumeExchange => "bridges",
            LineKind::Unidentified => "other",
        }
    }
}

/// One located point of a stability line (a row of `lines.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct LinePoint {
    pub line: LineKind,
    pub s12: f64,
    /// The volume and pressure at the point: the located one exactly as
    /// located, the other that of the last stable point of the family.
    pub volume: Option<f64>,
    pub pressure: Option<f64>,
    pub morphology_before: Morphology,
    pub morphology_after: String,
    /// Which coordinate was located (`volume`, `s12`, `pressure`).
    pub located: &'static str,
    pub location: Location,
    pub bracket: Option<Bracket>,
    pub task: String,
}

/// One stable point of a family (a row of `curves.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct CurvePoint {
    pub task: String,
    pub s12: f64,
    pub volume: Option<f64>,
    pub pressure: Option<f64>,
    pub trace: PointTrace,
    /// The pair forces across the gap and at a contact (the paper's Fig. 8).
    pub f12: Option<f64>,
    pub f13: Option<f64>,
    pub morphology: Morphology,
}

/// How a task's sweep ended (a row of `tasks.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub task: String,
    pub fixed: f64,
    /// `line` (a line point), `solver_failed`, `end_of_grid`, `decayed_at_start`.
    pub end: String,
    pub points: usize,
    pub reason: String,
}

/// The family's result.
#[derive(Clone, Debug, PartialEq)]
pub struct FamilyResult {
    /// The morphology the family follows (trimer, or the dimer window's dimer).
    pub morphology: Morphology,
    pub line: Option<LinePoint>,
    pub curve: Vec<CurvePoint>,
    pub outcome: Outcome,
    /// The bracket the walk ended in (last stable, failed), line point or not.
    pub end_bracket: Option<Bracket>,
}

/// Whether a sweep's rows are complete: ended in a decay that is not
/// followed, or reached the last grid point.
pub fn complete(task: &Task, rows: &[Row]) -> bool {
    match rows.last() {
        Some(r) if r.kind == RowKind::Event => r.new_morphology.is_none(),
        Some(r) => r.step == task.sweep.steps,
        None => false,
    }
}

/// The family result of one task's (complete) rows.
pub fn family(task: &Task, rows: &[Row]) -> FamilyResult {
    let mut curve = Vec::new();
    let mut family: Vec<(f64, PointTrace)> = Vec::new();
    let mut line = None;
    let mut end_bracket = None;
    let mut end = ("end_of_grid".to_string(), String::new());
    for r in rows.iter().filter(|r| r.leg == Leg::Forward) {
        match r.kind {
            RowKind::Point => {
                let t = PointTrace::of_warm(&r.warm).unwrap_or_default();
                curve.push(CurvePoint { task: task.name.clone(), s12: r.s12, volume: r.volume, pressure: r.pressure, trace: t, f12: r.f12, f13: r.f13, morphology: r.morphology });
                family.push((r.param, t));
            }
            RowKind::Event => {
                let Some(kind) = r.decay else { continue };
                let bracket = match (r.refined_stable, r.refined_failed) {
                    (Some(s), Some(f)) => Some(Bracket { stable: s, failed: f }),
                    _ => None,
                };
                if let (Some(s), Some(t)) = (r.refined_stable, PointTrace::of_warm(&r.warm))
                    && family.last().is_none_or(|(x, _)| *x != s)
                {
                    family.push((s, t));
                    curve.push(CurvePoint { task: task.name.clone(), s12: r.s12, volume: r.volume, pressure: r.pressure, trace: t, f12: r.f12, f13: r.f13, morphology: r.morphology });
                }
                end_bracket = bracket;
                let pick = |f: fn(&PointTrace) -> Option<f64>| -> Vec<(f64, f64)> { family.iter().filter_map(|(x, t)| f(t).map(|y| (*x, y))).collect() };
                // the failed end's signed eigenvalue, when it is a converged unstable solution
                let far = r.refined_failed.zip(PointTrace::far_of_warm(&r.warm).and_then(|t| t.lambda)).filter(|(_, l)| *l < 0.0);
                let (lk, location) = match LineKind::of(kind) {
                    Some(lk) => {
                        let lambdas = pick(|t| t.lambda);
                        let through = match lk {
                            LineKind::SnapIn | LineKind::PopOut | LineKind::Rupture | LineKind::VolumeExchange | LineKind::Unidentified => far.and_then(|f| locate::fold_through(&lambdas, f)),
                            _ => None,
                        };
                        // an unidentified unstable mode reached by a falling eigenvalue
                        // through zero is the family's own fold
                        let n = lambdas.len();
                        let falling = n >= 2 && lambdas[n - 1].1 < lambdas[n - 2].1;
                        let lk = if lk == LineKind::Unidentified && through.is_some() && falling {
                            let lf = far.map_or(f64::NAN, |f| f.1);
                            end = ("line".into(), format!("{} read as the fold through the failed end's converged unstable solution (lowest eigenvalue {lf:.4}, falling from {:.4}); the solver: {}", fold_line(task).name(), lambdas[n - 1].1, r.reason));
                            fold_line(task)
                        } else {
                            lk
                        };
                        let location = through.or_else(|| match lk {
                            LineKind::SnapIn | LineKind::PopOut | LineKind::Rupture | LineKind::VolumeExchange => locate::fold(&pick(|t| t.lambda), bracket),
                            LineKind::Burst => locate::zero(&pick(|t| t.h), bracket),
                            LineKind::DeCoalescence => locate::zero(&pick(|t| t.d), bracket),
                            LineKind::Coalescence | LineKind::Unidentified => locate::fold(&[], bracket),
                        });
                        (lk, location)
                    }
                    // a solver failure: the fold's far side when the eigenvalue trend says so
                    None => {
                        let read = bracket.ok_or_else(|| "no bracket (the failure is at the family's first point)".to_string()).and_then(|b| locate::fold_at_failure(&pick(|t| t.lambda), b));
                        match read {
                            Ok(l) => {
                                let lk = fold_line(task);
                                end = ("line".into(), format!("{} read as a fold (lowest eigenvalue falling towards zero, its extrapolation inside the bracket); the solver: {}", lk.name(), r.reason));
                                (lk, Some(l))
                            }
                            Err(why) => {
                                end = ("solver_failed".into(), format!("not read as a fold: {why}; the solver: {}", r.reason));
                                break;
                            }
                        }
                    }
                };
                let Some(location) = location else {
                    end = ("decayed_at_start".into(), r.reason.clone());
                    break;
                };
                let (mut s12, mut volume, mut pressure) = (r.s12, r.volume, r.pressure);
                let located = match task.sweep.param {
                    Param::Volume => {
                        volume = Some(location.value);
                        "volume"
                    }
                    Param::Pressure => {
                        pressure = Some(location.value);
                        "pressure"
                    }
                    Param::Gap => {
                        s12 = location.value;
                        match task.sweep.control {
                            Some(Control::Volume(v)) => volume = Some(v),
                            Some(Control::Pressure(p)) => pressure = Some(p),
                            None => {}
                        }
                        "s12"
                    }
                };
                line = Some(LinePoint {
                    line: lk,
                    s12,
                    volume,
                    pressure,
                    morphology_before: r.morphology,
                    morphology_after: r.new_morphology.map_or_else(|| lk.after().to_string(), |m| m.to_string()),
                    located,
                    location,
                    bracket,
                    task: task.name.clone(),
                });
                if end.0 != "line" {
                    end = ("line".into(), r.reason.clone());
                }
                break;
            }
        }
    }
    let points = rows.iter().filter(|r| r.kind == RowKind::Point).count();
    FamilyResult { morphology: task.sweep.morphology, line, curve, outcome: Outcome { task: task.name.clone(), fixed: task.fixed, end: end.0, points, reason: end.1 }, end_bracket }
}

/// The dimer window's bottom where the walk down ended in a solver failure:
/// evolver's Newton diverges at the nearly closed neck before d reaches the
/// de-coalescence threshold, so the de-coalescence (d -> 0) is read off the
/// converged stable dimers' d(V), as a burst is off h(V): the stable points
/// of both dimer walks at s12 = 0 (one branch, walked up and down from
/// [`super::DIMER_START`]), in order of decreasing V, extrapolated to zero
/// beyond the failure's stable end ([`locate::zero_at_failure`]: d falling
/// over the last three, fallen to half its largest; [`locate::zero`]). The
/// family then gives a `decoalescence` line point (method
/// `descriptor_extrapolation`), and `tasks.csv` says how far the zero was
/// extrapolated (in units of the last two points' spacing) and what the
/// solver said; otherwise it stays a solver failure and says why.
pub fn dimer_bottom(fams: &mut [FamilyResult]) {
    let mut d: Vec<(f64, f64)> = fams.iter().filter(|f| f.morphology == Morphology::Dimer).flat_map(|f| f.curve.iter()).filter_map(|c| Some((c.volume?, c.trace.d?))).collect();
    d.sort_by(|a, b| b.0.total_cmp(&a.0));
    d.dedup_by(|a, b| a.0 == b.0);
    for f in fams.iter_mut().filter(|f| f.morphology == Morphology::Dimer && f.line.is_none() && f.outcome.end == "solver_failed") {
        let Some(b) = f.end_bracket.filter(|b| b.failed < b.stable) else { continue };
        let Some(stable) = f.curve.iter().rev().find(|c| c.volume == Some(b.stable)).cloned() else { continue };
        let pts: Vec<(f64, f64)> = d.iter().copied().filter(|(v, _)| *v >= b.stable).collect();
        match locate::zero_at_failure(&pts, b) {
            Ok((location, reach)) => {
                let (v0, v1) = (pts[0].0, pts[pts.len() - 1].0);
                f.outcome.reason = format!(
                    "decoalescence read from d of the {} stable dimers of both walks (V {v0} to {v1}; d {:.4} at the last) extrapolated to zero: {:.5} beyond the last stable point, {reach:.1}x the spacing of the last two, uncertainty {:.5}; {}",
                    pts.len(),
                    pts[pts.len() - 1].1,
                    (location.value - v1).abs(),
                    location.uncertainty,
                    f.outcome.reason
                );
                f.outcome.end = "line".into();
                f.line = Some(LinePoint {
                    line: LineKind::DeCoalescence,
                    s12: stable.s12,
                    volume: Some(location.value),
                    pressure: stable.pressure,
                    morphology_before: Morphology::Dimer,
                    morphology_after: LineKind::DeCoalescence.after().into(),
                    located: "volume",
                    location,
                    bracket: Some(b),
                    task: f.outcome.task.clone(),
                });
            }
            Err(why) => f.outcome.reason = format!("{}; not read as a de-coalescence either: {why}", f.outcome.reason),
        }
    }
}

/// The fold a family meets along its walk: the trimer's volume family
/// (walked towards smaller V) snaps in; the dimer walked towards larger V
/// pops out into a trimer (the paper's dimer ends on decreasing V by
/// de-coalescence, not by a fold: a fold there is `unidentified`); a
/// bridge's gap family ruptures.
fn fold_line(task: &Task) -> LineKind {
    match (task.sweep.morphology, task.sweep.param) {
        (Morphology::Dimer, _) if task.sweep.to > task.sweep.from => LineKind::PopOut,
        (Morphology::Dimer, _) => LineKind::Unidentified,
        (_, Param::Gap) => LineKind::Rupture,
        _ => LineKind::SnapIn,
    }
}

/// The pressure-plane line point of a trimer volume family, derived from
/// its stable points (no run of its own).
///
/// The pressure ensemble's stable set lies inside the volume ensemble's
/// (fixing V constrains the variations), and its stability changes only
/// where P is extremal along the family (a fold in P). So along a volume
/// family walked towards smaller V, with P falling at first (dV/dP > 0,
/// stable at fixed P), the pressure-controlled trimer ends at the first
/// minimum of P ([`locate::extremum`]; line `snap_in`, located `pressure`,
/// its V the parabola's vertex) if P turns before the family's volume-plane
/// end; otherwise where the volume-plane line ends it (burst,
/// de-coalescence, or the volume fold itself), with P interpolated there
/// from the two nearest stable points (uncertainty: |dP/dV| times the
/// volume point's uncertainty, plus the change of P over the bracket when
/// only the bracket places it). A family whose P rises from its first step
/// is unstable at fixed P from its start: no point.
pub fn pressure_point(fam: &FamilyResult) -> Option<LinePoint> {
    if fam.morphology != Morphology::Trimer {
        // the dimer window in P is not derived (see `landmarks`)
        return None;
    }
    let mut pts: Vec<(f64, f64)> = fam.curve.iter().filter_map(|c| Some((c.volume?, c.pressure?))).collect();
    pts.dedup_by(|a, b| a.0 == b.0);
    if pts.len() >= 2 && pts[1].1 > pts[0].1 && pts[1].0 < pts[0].0 {
        return None;
    }
    let s12 = fam.curve.first().map(|c| c.s12)?;
    let task = fam.outcome.task.clone();
    if let Some((v, loc)) = locate::extremum(&pts) {
        return Some(LinePoint {
            line: LineKind::SnapIn,
            s12,
            volume: Some(v),
            pressure: Some(loc.value),
            morphology_before: Morphology::Trimer,
            morphology_after: LineKind::SnapIn.after().into(),
            located: "pressure",
            location: loc,
            bracket: None,
            task,
        });
    }
    let vp = fam.line.as_ref().filter(|l| l.located == "volume")?;
    let v = vp.volume?;
    let n = pts.len();
    if n < 2 {
        return None;
    }
    let ((v0, p0), (v1, p1)) = (pts[n - 2], pts[n - 1]);
    let slope = if v1 != v0 { (p1 - p0) / (v1 - v0) } else { 0.0 };
    let p = p1 + slope * (v - v1);
    let uncertainty = (slope * vp.location.uncertainty).abs().max(1e-12 * p.abs());
    Some(LinePoint {
        pressure: Some(p),
        located: "pressure",
        location: Location { value: p, uncertainty, method: Method::Interpolation },
        bracket: None,
        ..vp.clone()
    })
}

/// A landmark's value in the plane and its uncertainty.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Landmark {
    /// V (volume plane) or P (pressure plane), and s12; null: not computed.
    pub control: Option<f64>,
    pub s12: Option<f64>,
    pub control_uncertainty: Option<f64>,
    pub s12_uncertainty: Option<f64>,
    /// How it was found, or why it was not.
    pub method: String,
}

impl Landmark {
    fn none(why: impl Into<String>) -> Landmark {
        Landmark { control: None, s12: None, control_uncertainty: None, s12_uncertainty: None, method: why.into() }
    }
}

/// The dimer window at s12 = 0: the control at its two ends, each as
/// located on its dimer family, and how (or why not).
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    pub min: Option<Location>,
    pub max: Option<Location>,
    pub method: String,
}

/// The landmarks of a diagram, from its line points (task order).
pub struct Landmarks {
    pub cusp: Landmark,
    pub kink: Landmark,
    pub dimer_window: Window,
}

/// The dimer window from the dimer families' line points (volume plane):
/// its upper end where the family walked up from
/// [`super::DIMER_START`] ends (the pop-out into a trimer, a fold), its
/// lower end where the family walked down ends (de-coalescence, d -> 0),
/// each located as any line point is. In the pressure plane it is not
/// derived: the pressure-controlled dimer's ends are the extrema of P
/// along these families, which two coarse families do not resolve.
fn dimer_window(plane: Plane, points: &[LinePoint], has_dimer: bool) -> Window {
    let none = |why: &str| Window { min: None, max: None, method: why.to_string() };
    if !has_dimer {
        return none("not computed: the diagram has no dimer families (trimer diagram --dimer-window with|only)");
    }
    if plane == Plane::Pressure {
        return none("not derived in the pressure plane: the pressure-controlled dimer ends at the extrema of P along the dimer families, which the coarse families do not resolve (the volume plane's dimer_window has the window in V)");
    }
    let dimer: Vec<&LinePoint> = points.iter().filter(|p| p.morphology_before == Morphology::Dimer && p.located == "volume").collect();
    let end = |up: bool| dimer.iter().copied().find(|p| p.volume.is_some_and(|v| (v > super::DIMER_START) == up));
    let (lo, hi) = (end(false), end(true));
    let say = |p: Option<&LinePoint>, which: &str| match p {
        Some(p) => format!("{which}: {} ({}, task {})", p.line.name(), p.location.method, p.task),
        None => format!("{which}: not located (the dimer family walked {} gave no line point: tasks.csv says how it ended)", if which == "max" { "up" } else { "down" }),
    };
    Window { min: lo.map(|p| p.location), max: hi.map(|p| p.location), method: format!("the ends of the dimer families at s12 = 0 from V = {}: {}; {}", super::DIMER_START, say(lo, "min"), say(hi, "max")) }
}

fn control_of(p: &LinePoint, plane: Plane) -> Option<f64> {
    match plane {
        Plane::Volume => p.volume,
        Plane::Pressure => p.pressure,
    }
}

/// The landmarks of `system` in `plane` from its line points.
pub fn landmarks(system: System, plane: Plane, points: &[LinePoint], has_dimer: bool) -> Landmarks {
    if system != System::Trimer {
        let why = "not applicable: the diagram is of the two-bead bridge";
        return Landmarks { cusp: Landmark::none(why), kink: Landmark::none(why), dimer_window: Window { min: None, max: None, method: why.into() } };
    }
    let window = dimer_window(plane, points, has_dimer);
    let mut pts: Vec<&LinePoint> = points.iter().filter(|p| p.morphology_before == Morphology::Trimer && p.located != "s12" && control_of(p, plane).is_some()).collect();
    pts.sort_by(|a, b| a.s12.total_cmp(&b.s12));
    let of = |k: LineKind| -> Vec<&LinePoint> { pts.iter().copied().filter(|p| p.line == k).collect() };
    let between = |lo: LineKind, hi: LineKind| pts.windows(2).find(|w| w[0].line == lo && w[1].line == hi).map(|w| (w[0], w[1]));
    let kink = match between(LineKind::Burst, LineKind::SnapIn) {
        Some((a, b)) => {
            let s = 0.5 * (a.s12 + b.s12);
            // each line extended to s: by its two nearest points when it has two
            let at = |line: &[&LinePoint], near: &LinePoint| -> f64 {
                let i = line.iter().position(|p| std::ptr::eq(*p, near)).unwrap_or(0);
                let other = if near.line == LineKind::Burst { i.checked_sub(1) } else { Some(i + 1).filter(|j| *j < line.len()) };
                match other.map(|j| line[j]) {
                    Some(o) if o.s12 != near.s12 => {
                        let (v0, v1) = (control_of(near, plane).unwrap_or(f64::NAN), control_of(o, plane).unwrap_or(f64::NAN));
                        v0 + (v1 - v0) * (s - near.s12) / (o.s12 - near.s12)
                    }
                    _ => control_of(near, plane).unwrap_or(f64::NAN),
                }
            };
            let (burst, snap) = (of(LineKind::Burst), of(LineKind::SnapIn));
            let (ea, eb) = (at(&burst, a), at(&snap, b));
            let v = 0.5 * (ea + eb);
            let u = 0.5 * (ea - eb).abs() + a.location.uncertainty.max(b.location.uncertainty);
            Landmark {
                control: Some(v),
                s12: Some(s),
                control_uncertainty: Some(u),
                s12_uncertainty: Some(0.5 * (b.s12 - a.s12)),
                method: format!("between the families s12 = {} (burst) and {} (snap-in): s12 their midpoint, the control where the two lines, extended linearly, reach it", a.s12, b.s12),
            }
        }
        None => Landmark::none("not found: no family ending in a burst next (in s12) to one ending in a snap-in"),
    };
    let cusp = match between(LineKind::SnapIn, LineKind::DeCoalescence) {
        Some((a, b)) => {
            let s = 0.5 * (a.s12 + b.s12);
            let snap = of(LineKind::SnapIn);
            let va = control_of(a, plane).unwrap_or(f64::NAN);
            let slope = match snap.iter().rposition(|p| std::ptr::eq(*p, a)).and_then(|i| i.checked_sub(1)).map(|j| snap[j]) {
                Some(o) if o.s12 != a.s12 => (va - control_of(o, plane).unwrap_or(f64::NAN)) / (a.s12 - o.s12),
                _ => 0.0,
            };
            let v = va + slope * (s - a.s12);
            Landmark {
                control: Some(v),
                s12: Some(s),
                control_uncertainty: Some((slope * (b.s12 - a.s12)).abs() * 0.5 + a.location.uncertainty),
                s12_uncertainty: Some(0.5 * (b.s12 - a.s12)),
                method: format!("between the families s12 = {} (snap-in, a fold) and {} (continuous de-coalescence): s12 their midpoint, the control on the snap-in line extended linearly", a.s12, b.s12),
            }
        }
        None => Landmark::none("not found: no family ending in a snap-in next (in s12) to one ending in a continuous de-coalescence"),
    };
    Landmarks { cusp, kink, dimer_window: window }
}

/// The landmarks of `system` in `plane` from its families: [`landmarks`]
/// of their line points, with the cusp of the volume plane located from
/// the families' lowest eigenvalues ([`locate::cusp`]) where that finds one.
/// Families past the cusp are those that ended without a fold: at the end
/// of their grid or in a de-coalescence; solver failures are left out (a
/// fold may hide in the failure). An unfinished family (a partial merge)
/// counts when its eigenvalue has already passed its minimum and risen over
/// its last two points: on the trimer branch below the cusp the eigenvalue
/// falls monotonically to the fold (the branch's 3 x^2 + a shrinks as it
/// goes), so a minimum followed by a rise is the family passing the cusp.
pub fn landmarks_of(system: System, plane: Plane, fams: &[FamilyResult], has_dimer: bool) -> Landmarks {
    let points: Vec<LinePoint> = fams.iter().filter_map(|f| f.line.clone()).collect();
    let mut lm = landmarks(system, plane, &points, has_dimer);
    if system != System::Trimer || plane != Plane::Volume {
        return lm;
    }
    let trimer = || fams.iter().filter(|f| f.morphology == Morphology::Trimer);
    let folds: Vec<(f64, f64)> = trimer().filter_map(|f| f.line.as_ref()).filter(|l| l.line == LineKind::SnapIn && l.located == "volume").filter_map(|l| Some((l.s12, l.volume?))).collect();
    let risen = |pts: &[(f64, f64)]| {
        let n = pts.len();
        n >= 4 && pts[n - 3].1 < pts[n - 2].1 && pts[n - 2].1 < pts[n - 1].1 && pts[..n - 2].iter().all(|p| p.1 >= pts[n - 3].1)
    };
    let unfolded: Vec<(f64, Vec<(f64, f64)>)> = trimer()
        .filter_map(|f| Some((f, f.curve.first()?.s12, f.curve.iter().filter_map(|c| Some((c.volume?, c.trace.lambda?))).collect::<Vec<_>>())))
        .filter(|(f, _, pts)| f.outcome.end == "end_of_grid" || f.line.as_ref().is_some_and(|l| l.line == LineKind::DeCoalescence) || (f.outcome.end == "unfinished" && risen(pts)))
        .map(|(_, s, pts)| (s, pts))
        .collect();
    match locate::cusp(&folds, &unfolded) {
        Ok(c) => {
            let minima: Vec<String> = c.minima.iter().map(|(s, x, y)| format!("s12 = {s:.4}: V {:.4} +- {:.4}, lowest eigenvalue {:.4} +- {:.4}", x.value, x.uncertainty, y.value, y.uncertainty)).collect();
            let skipped: Vec<String> = c.skipped.iter().map(|(s, w)| format!("s12 = {s:.4}: {w}")).collect();
            let s_fold = folds.iter().map(|f| f.0).fold(f64::NEG_INFINITY, f64::max);
            lm.cusp = Landmark {
                control: Some(c.control.value),
                s12: Some(c.other.value),
                control_uncertainty: Some(c.control.uncertainty),
                s12_uncertainty: Some(c.other.uncertainty),
                method: format!(
                    "{}: the minimum over V of the lowest eigenvalue along the families past the last snap-in (s12 = {s_fold:.4}), extrapolated in s12 to zero and kept inside the bracket between that family and the next; V* where the minima's V reach that s12; minima: {}{}",
                    c.other.method,
                    minima.join("; "),
                    if skipped.is_empty() { String::new() } else { format!("; left out: {}", skipped.join("; ")) }
                ),
            };
        }
        Err(why) if lm.cusp.control.is_none() => {
            // unfinished families left out, and where their eigenvalue stands
            let waiting: Vec<String> = trimer()
                .filter(|f| f.outcome.end == "unfinished" && !f.curve.is_empty() && !risen(&f.curve.iter().filter_map(|c| Some((c.volume?, c.trace.lambda?))).collect::<Vec<_>>()))
                .filter_map(|f| {
                    let l: Vec<String> = f.curve.iter().filter_map(|c| Some(format!("{:.2}", c.trace.lambda?))).collect();
                    (!l.is_empty()).then(|| format!("s12 = {:.4} (unfinished, not past an eigenvalue minimum: {} at V {:.4} to {:.4})", f.curve[0].s12, l.join(", "), f.curve[0].volume.unwrap_or(f64::NAN), f.curve[f.curve.len() - 1].volume.unwrap_or(f64::NAN)))
                })
                .collect();
            let waiting = if waiting.is_empty() { String::new() } else { format!("; left out: {}", waiting.join("; ")) };
            lm.cusp.method = format!("{}; from the lowest eigenvalues: {why}{waiting}", lm.cusp.method);
        }
        Err(_) => {}
    }
    lm
}

/// The paper's landmark values in `plane`.
pub(crate) fn paper_values(plane: Plane) -> serde_json::Value {
    match plane {
        Plane::Volume => serde_json::json!({
            "source": "Semprebon et al., Phys. Rev. E 94, 012907 (2016), section III.A, theta0 = 5 deg",
            "cusp": {"volume": paper::CUSP.0, "s12": paper::CUSP.1},
            "kink": {"volume": paper::KINK.0, "s12": paper::KINK.1},
            "dimer_window": {"s12": 0.0, "volume_min": paper::DIMER_WINDOW.0, "volume_max": paper::DIMER_WINDOW.1},
        }),
        Plane::Pressure => serde_json::json!({
            "source": "Semprebon et al., Phys. Rev. E 94, 012907 (2016), the capillary-forces section, theta0 = 5 deg",
            "cusp": {"pressure": paper::PRESSURE_CUSP.0, "s12": paper::PRESSURE_CUSP.1},
            "kink": {"pressure": paper::PRESSURE_KINK.0, "s12": paper::PRESSURE_KINK.1},
            "kink_also_stated": {"pressure": paper::PRESSURE_KINK_ALSO.0, "s12": paper::PRESSURE_KINK_ALSO.1},
        }),
    }
}

/// Whether a method string names an extrapolation (for the tests' reading).
pub fn extrapolated(m: Method) -> bool {
    matches!(m, Method::EigenvalueExtrapolation | Method::DescriptorExtrapolation)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(line: LineKind, s12: f64, v: f64, u: f64) -> LinePoint {
        LinePoint {
            line,
            s12,
            volume: Some(v),
            pressure: Some(-5.0),
            morphology_before: Morphology::Trimer,
            morphology_after: line.after().into(),
            located: "volume",
            location: Location { value: v, uncertainty: u, method: Method::Bisection },
            bracket: None,
            task: format!("s12{s12}"),
        }
    }

    /// Burst lines at small s12, snap-in in the middle, continuous
    /// de-coalescence at large s12: the kink between the last burst and the
    /// first snap-in, the cusp between the last snap-in and the first
    /// de-coalescence, each with half the family spacing as its s12 uncertainty.
    #[test]
    fn kink_and_cusp_are_read_off_adjacent_families() {
        // burst V = 0.08 + 0.1 (s - 0.05); snap-in V = 0.09 + 1.4 (s - 0.125)
        let burst = |s: f64| 0.08 + 0.1 * (s - 0.05);
        let snap = |s: f64| 0.09 + 1.4 * (s - 0.125);
        let pts = vec![
            pt(LineKind::Burst, 0.05, burst(0.05), 1e-3),
            pt(LineKind::Burst, 0.10, burst(0.10), 1e-3),
            pt(LineKind::SnapIn, 0.15, snap(0.15), 2e-3),
            pt(LineKind::SnapIn, 0.20, snap(0.20), 2e-3),
            pt(LineKind::DeCoalescence, 0.25, 0.05, 1e-3),
        ];
        let lm = landmarks(System::Trimer, Plane::Volume, &pts, false);
        let k = &lm.kink;
        assert!(k.s12 == Some(0.125) && (k.s12_uncertainty.unwrap() - 0.025).abs() < 1e-15, "{k:?}");
        let (v, u) = (k.control.unwrap(), k.control_uncertainty.unwrap());
        // the two lines extended to s12 = 0.125: 0.0875 and 0.09
        assert!((v - 0.08875).abs() < 1e-12 && (u - (0.00125 + 2e-3)).abs() < 1e-12, "{k:?}");
        let c = &lm.cusp;
        assert_eq!(c.s12, Some(0.225));
        assert!((c.control.unwrap() - snap(0.225)).abs() < 1e-12, "{c:?}");
        assert!(lm.dimer_window.min.is_none() && lm.dimer_window.method.starts_with("not computed"));
        // no burst next to a snap-in: no kink, said so
        let lm = landmarks(System::Trimer, Plane::Volume, &pts[2..], false);
        assert!(lm.kink.control.is_none() && lm.kink.method.starts_with("not found"));
    }

    fn curve(vp: &[(f64, f64)]) -> Vec<CurvePoint> {
        vp.iter().map(|&(v, p)| CurvePoint { task: "t".into(), s12: 0.2, volume: Some(v), pressure: Some(p), trace: PointTrace::default(), f12: None, f13: None, morphology: Morphology::Trimer }).collect()
    }

    fn fam(curve: Vec<CurvePoint>, line: Option<LinePoint>) -> FamilyResult {
        FamilyResult { morphology: Morphology::Trimer, line, curve, outcome: Outcome { task: "t".into(), fixed: 0.2, end: "line".into(), points: 0, reason: String::new() }, end_bracket: None }
    }

    /// The pressure plane of one volume family: P(V) = -6 + 40 (V - 0.165)^2
    /// walked down from 0.28 turns at V = 0.165 before the family's snap-in
    /// at V = 0.15: the pressure-controlled trimer ends there, at P = -6
    /// (the parabola's vertex, exact for a parabola); with P monotonic down
    /// to the volume-plane line, it ends at that line, P interpolated and
    /// its uncertainty |dP/dV| times the line's; with P rising from the start
    /// (unstable at fixed P) there is no point.
    #[test]
    fn the_pressure_plane_ends_at_the_first_minimum_of_p_or_the_volume_line() {
        let p = |v: f64| -6.0 + 40.0 * (v - 0.165) * (v - 0.165);
        let vs: Vec<f64> = (0..9).map(|i| 0.28 - 0.02 * i as f64).collect();
        let snap = pt(LineKind::SnapIn, 0.2, 0.15, 2e-3);
        let f = fam(curve(&vs.iter().map(|&v| (v, p(v))).collect::<Vec<_>>()), Some(snap.clone()));
        let l = pressure_point(&f).unwrap();
        assert_eq!((l.line, l.located, l.location.method), (LineKind::SnapIn, "pressure", Method::ParabolaExtremum));
        assert!((l.pressure.unwrap() + 6.0).abs() < 1e-12 && (l.volume.unwrap() - 0.165).abs() < 1e-12, "{l:?}");
        // monotonic: P at the volume line, linear from the last two points
        let q = |v: f64| -8.0 + 20.0 * (v - 0.1);
        let f = fam(curve(&vs.iter().map(|&v| (v, q(v))).collect::<Vec<_>>()), Some(snap.clone()));
        let l = pressure_point(&f).unwrap();
        assert_eq!((l.line, l.location.method), (LineKind::SnapIn, Method::Interpolation));
        assert!((l.pressure.unwrap() - q(0.15)).abs() < 1e-12 && (l.location.uncertainty - 20.0 * 2e-3).abs() < 1e-12, "{l:?}");
        // P rising as V falls from the first step: unstable at fixed P throughout
        let f = fam(curve(&vs.iter().map(|&v| (v, -q(v))).collect::<Vec<_>>()), Some(snap));
        assert!(pressure_point(&f).is_none());
        // the landmarks read off pressure-plane points the same way (kink between burst and snap-in)
        let mk = |line, s12: f64, pr: f64| LinePoint { pressure: Some(pr), located: "pressure", location: Location { value: pr, uncertainty: 0.1, method: Method::Interpolation }, ..pt(line, s12, 0.1, 1e-3) };
        let pts = [mk(LineKind::Burst, 0.1, -8.2), mk(LineKind::SnapIn, 0.15, -7.6), mk(LineKind::DeCoalescence, 0.25, -5.0)];
        let lm = landmarks(System::Trimer, Plane::Pressure, &pts, false);
        assert_eq!(lm.kink.s12, Some(0.125));
        assert!((lm.kink.control.unwrap() + 7.9).abs() < 1e-12, "{:?}", lm.kink);
        assert_eq!(lm.cusp.s12, Some(0.2));
    }

    fn row(i: usize, kind: RowKind, step: usize, v: f64, warm: String) -> Row {
        Row {
            row: i,
            leg: Leg::Forward,
            kind,
            step,
            param: v,
            s12: 0.1,
            s13: Some(0.0),
            s23: Some(0.0),
            volume: Some(v),
            pressure: Some(-6.0),
            energy: Some(-1.0),
            f12: Some(3.9),
            f13: Some(6.0),
            f23: Some(6.0),
            morphology: Morphology::Trimer,
            decay: None,
            last_stable: None,
            first_failed: None,
            refined_stable: None,
            refined_failed: None,
            new_morphology: None,
            reason: String::new(),
            warm,
        }
    }

    /// A trimer family bursting (h -> 0 at V = 0.0937, the sweep's threshold
    /// crossed between 0.1025 and 0.1): the line point is the zero of h
    /// extrapolated from the last stable points, beyond the threshold bracket.
    #[test]
    fn a_burst_is_placed_where_h_reaches_zero() {
        let spec = super::super::DiagramSpec { system: System::Trimer, plane: Plane::Volume, theta_deg: 5.0, resolution: super::super::Resolution::Coarse, values: Some(vec![0.1]), engine_settings: None, dimer_window: Default::default() };
        let task = spec.tasks().unwrap().remove(0);
        let h = |v: f64| 1.5 * (v - 0.0937) + 4.0 * (v - 0.0937) * (v - 0.0937);
        let warm = |v: f64| format!("dump=x.dmp #diag lambda=0.5 d=0.3 h={}", h(v));
        let mut rows: Vec<Row> = (0..5).map(|i| task.sweep.value(i)).enumerate().map(|(i, v)| row(i, RowKind::Point, i, v, warm(v))).collect();
        let mut ev = row(5, RowKind::Event, 5, 0.1025, warm(0.1025));
        (ev.decay, ev.refined_stable, ev.refined_failed) = (Some(DecayKind::Burst), Some(0.1025), Some(0.1));
        rows.push(ev);
        assert!(complete(&task, &rows));
        let f = family(&task, &rows);
        let l = f.line.clone().unwrap();
        assert_eq!((l.line, l.located, l.location.method), (LineKind::Burst, "volume", Method::DescriptorExtrapolation));
        assert!((l.volume.unwrap() - 0.0937).abs() < 1e-12 && l.s12 == 0.1, "{l:?}");
        assert_eq!((l.morphology_before, l.morphology_after.as_str()), (Morphology::Trimer, "bridges"));
        assert_eq!(f.curve.len(), 6, "the grid points and the refined last stable one");
        assert_eq!(f.outcome.end, "line");
        // the pressure plane from the same family: P falls monotonically to
        // the burst, so the burst at P interpolated to V = 0.0937 from the last two points
        let pp = pressure_point(&f).unwrap();
        assert_eq!((pp.line, pp.located, pp.location.method), (LineKind::Burst, "pressure", Method::Interpolation));
        assert!(pp.pressure.unwrap().is_finite() && pp.volume == l.volume, "{pp:?}");
        // a sweep that lost the branch: no line point, said so (lambda is
        // flat at 0.5 here: no fold in sight)
        rows.last_mut().unwrap().decay = Some(DecayKind::SolverFailed);
        let f = family(&task, &rows);
        assert!(f.line.is_none() && f.outcome.end == "solver_failed");
        assert!(f.outcome.reason.starts_with("not read as a fold: the lowest eigenvalue is not falling"), "{}", f.outcome.reason);
    }

    /// The dimer window from its two synthetic families at s12 = 0 (the
    /// paper's window, 0.115-0.15): walked up from 0.13 with lambda =
    /// 40 sqrt(0.152 - V), the flow turning into a trimer (pop-out) at 0.16
    /// and bisected to (0.15, 0.155); walked down with d = 2 (V - 0.1155) +
    /// 5 (V - 0.1155)^2, the neck closing at 0.11 and bisected to (0.12,
    /// 0.115). The window's ends are the fold (from lambda, exact) and the
    /// zero of d (within its claim); the trimer landmarks ignore them.
    #[test]
    fn the_dimer_window_is_bounded_by_its_pop_out_fold_and_its_decoalescence() {
        use super::super::{DiagramSpec, DimerWindow, Resolution};
        let spec = DiagramSpec { system: System::Trimer, plane: Plane::Volume, theta_deg: 5.0, resolution: Resolution::Coarse, values: Some(vec![0.1]), engine_settings: None, dimer_window: DimerWindow::With };
        let tasks = spec.clone().validated().unwrap().tasks().unwrap();
        let names: Vec<&str> = tasks.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["000_s120.1", "001_dimer_up", "002_dimer_down"]);
        assert!(tasks.iter().enumerate().all(|(i, t)| t.index == i));
        let only = DiagramSpec { values: None, dimer_window: DimerWindow::Only, ..spec.clone() };
        assert_eq!(only.clone().validated().unwrap().tasks().unwrap().len(), 2);
        assert!(DiagramSpec { dimer_window: DimerWindow::Only, ..spec.clone() }.validated().is_err(), "--values with --dimer-window only is refused");
        assert!(DiagramSpec { system: System::Bridge, ..only.clone() }.validated().is_err());
        let (up, down) = (&tasks[1], &tasks[2]);
        assert_eq!((up.sweep.morphology, up.sweep.from, up.sweep.gaps.clone()), (Morphology::Dimer, 0.13, vec![0.0, 0.0, 0.0]));
        let mk = |task: &Task, xs: &[f64], warm: &dyn Fn(f64) -> String, decay: DecayKind, bracket: (f64, f64)| -> Vec<Row> {
            let mut rows: Vec<Row> = xs.iter().enumerate().map(|(i, &v)| Row { s12: 0.0, morphology: Morphology::Dimer, ..row(i, RowKind::Point, i, v, warm(v)) }).collect();
            let mut ev = Row { s12: 0.0, morphology: Morphology::Dimer, ..row(xs.len(), RowKind::Event, xs.len(), bracket.0, warm(bracket.0)) };
            (ev.decay, ev.refined_stable, ev.refined_failed) = (Some(decay), Some(bracket.0), Some(bracket.1));
            rows.push(ev);
            assert!(complete(task, &rows));
            rows
        };
        let lam = |v: f64| format!("dump=x #diag lambda={} d=0.05 h=none", 40.0 * f64::sqrt(0.152 - v));
        let dd = |v: f64| format!("dump=x #diag lambda=17 d={} h=none", 2.0 * (v - 0.1155) + 5.0 * (v - 0.1155).powi(2));
        let fu = family(up, &mk(up, &[0.13, 0.14], &lam, DecayKind::PopOut, (0.15, 0.155)));
        let fd = family(down, &mk(down, &[0.13], &dd, DecayKind::DeCoalescence, (0.12, 0.115)));
        let (lu, ld) = (fu.line.clone().unwrap(), fd.line.clone().unwrap());
        assert_eq!((lu.line, lu.morphology_before, lu.morphology_after.as_str()), (LineKind::PopOut, Morphology::Dimer, "trimer"));
        assert_eq!((ld.line, ld.location.method), (LineKind::DeCoalescence, Method::DescriptorExtrapolation));
        // the fold exact (a sqrt law); the zero of d from two stable points: a
        // straight line, its claimed uncertainty (half the distance) covering the curvature
        assert!((lu.location.value - 0.152).abs() < 1e-9 && (ld.location.value - 0.1155).abs() <= ld.location.uncertainty, "{lu:?} {ld:?}");
        assert!(pressure_point(&fu).is_none(), "the dimer window is not derived in P");
        let burst = pt(LineKind::Burst, 0.1, 0.0936, 4e-4);
        let lm = landmarks(System::Trimer, Plane::Volume, &[burst.clone(), lu.clone(), ld.clone()], true);
        let w = &lm.dimer_window;
        assert_eq!((w.min.map(|l| l.value), w.max.map(|l| l.value)), (Some(ld.location.value), Some(lu.location.value)));
        assert!(w.method.contains("min: decoalescence") && w.method.contains("max: pop_out"), "{}", w.method);
        assert!(lm.kink.control.is_none() && lm.cusp.control.is_none(), "dimer points are not trimer lines");
        // a solver failure walking up after a falling lambda: the pop-out bracketed
        let fu = family(up, &mk(up, &[0.13, 0.14, 0.15], &lam, DecayKind::SolverFailed, (0.1515, 0.1525)));
        assert_eq!(fu.line.map(|l| (l.line, l.location.method)), Some((LineKind::PopOut, Method::FoldBracketedBySolverFailure)));
        // one end missing: said so
        let lm = landmarks(System::Trimer, Plane::Volume, &[burst, ld], true);
        assert!(lm.dimer_window.max.is_none() && lm.dimer_window.method.contains("max: not located"), "{}", lm.dimer_window.method);
    }

    /// The dimer walked up on the coarse grid with the level-1 eigenvalues
    /// session 8 measured at V = 0.13, 0.135, 0.14 (18.12, 13.49, 9.01; the
    /// 0.135 and 0.14 points then classed as failures because the flow was
    /// still creeping): ending in a pop-out bracketed by (0.14, 0.145), the
    /// window's top is the eigenvalue fold (0.1450 +- 0.0019 from the three
    /// models) intersected with the bracket; ending in a solver failure
    /// there, it is read as the fold (three stable points, lambda halved).
    /// On session 8's grid (steps 0.01: stable 0.13 and 0.14 only) the same
    /// failure stays a failure: two points are no trend.
    #[test]
    fn the_dimer_windows_top_is_the_eigenvalue_fold_of_the_walk_up() {
        use super::super::{DiagramSpec, DimerWindow, Resolution};
        let spec = DiagramSpec { system: System::Trimer, plane: Plane::Volume, theta_deg: 5.0, resolution: Resolution::Coarse, values: None, engine_settings: None, dimer_window: DimerWindow::Only };
        let up = spec.validated().unwrap().tasks().unwrap().remove(0);
        assert_eq!((up.name.as_str(), up.sweep.value(1), up.sweep.value(2)), ("000_dimer_up", 0.135, 0.14));
        let measured = [(0.13, 18.119_975_570_198_12), (0.135, 13.485_761_247_600_836), (0.14, 9.009_442_843_525_504)];
        let rows = |pts: &[(f64, f64)], decay: DecayKind, bracket: (f64, f64)| -> Vec<Row> {
            let warm = |l: f64| format!("#diag lambda={l} d=0.05 h=none");
            let mut rows: Vec<Row> = pts.iter().enumerate().map(|(i, &(v, l))| Row { s12: 0.0, morphology: Morphology::Dimer, ..row(i, RowKind::Point, i, v, warm(l)) }).collect();
            let last = pts[pts.len() - 1];
            let mut ev = Row { s12: 0.0, morphology: Morphology::Dimer, ..row(pts.len(), RowKind::Event, pts.len(), last.0, warm(last.1)) };
            (ev.decay, ev.refined_stable, ev.refined_failed) = (Some(decay), Some(bracket.0), Some(bracket.1));
            rows.push(ev);
            rows
        };
        let est = locate::extrapolate_fold(&measured).unwrap();
        assert!((est.value - 0.14496).abs() < 1e-4 && (est.uncertainty - 0.00185).abs() < 1e-4, "{est:?}");
        let f = family(&up, &rows(&measured, DecayKind::PopOut, (0.14, 0.145)));
        let l = f.line.clone().unwrap();
        assert_eq!((l.line, l.location.method, l.morphology_after.as_str()), (LineKind::PopOut, Method::EigenvalueExtrapolation, "trimer"));
        let (lo, hi) = (est.value - est.uncertainty, 0.145);
        assert!((l.location.value - 0.5 * (lo + hi)).abs() < 1e-12 && (l.location.uncertainty - 0.5 * (hi - lo)).abs() < 1e-12, "{l:?}");
        let lm = landmarks(System::Trimer, Plane::Volume, &[l], true);
        assert!(lm.dimer_window.max.is_some_and(|m| (m.value - 0.5 * (lo + hi)).abs() < 1e-12), "{}", lm.dimer_window.method);
        let failed = family(&up, &rows(&measured, DecayKind::SolverFailed, (0.14, 0.145)));
        let l = failed.line.unwrap();
        assert_eq!((l.line, l.location.method), (LineKind::PopOut, Method::FoldBracketedBySolverFailure));
        assert!((l.location.value - 0.1425).abs() < 1e-12 && (l.location.uncertainty - 0.0025).abs() < 1e-12, "{l:?}");
        let old_grid = family(&up, &rows(&[measured[0], measured[2]], DecayKind::SolverFailed, (0.14, 0.145)));
        assert!(old_grid.line.is_none() && old_grid.outcome.reason.contains("3 needed for a trend"), "{}", old_grid.outcome.reason);
    }

    /// Session 9's dimer window run (`/work/runs/window11`, level 1) as its
    /// task files hold it, with the far end's trace the sweep now writes:
    /// the walk up stable at V = 0.13-0.1425 (lowest eigenvalue 18.12 ->
    /// 5.69), V = 0.14375 converged with index 1 (lowest -0.5314): the top is
    /// the pop-out fold interpolated through the signed eigenvalue, inside
    /// the fold models' spread (0.14376-0.14418) with an uncertainty under
    /// half the bracket, where the bracket's midpoint (0.143125, the old
    /// answer) sits below the index-1 point's unstable branch. The walk down
    /// stable at 0.13 and 0.12875 (d 0.0276, 0.0237), Newton failing at
    /// 0.1275: the bottom is d of both walks extrapolated to zero (the line's
    /// 0.1212; the parabola through the last three turns away from zero, so
    /// the uncertainty is the whole distance extrapolated, 6x the last
    /// spacing, and tasks.csv says so). Without the far trace the top stays
    /// the bracket.
    #[test]
    fn the_dimer_window_of_session_9s_run_from_its_task_files() {
        use super::super::{DiagramSpec, DimerWindow, Resolution};
        let spec = DiagramSpec { system: System::Trimer, plane: Plane::Volume, theta_deg: 5.0, resolution: Resolution::Coarse, values: None, engine_settings: None, dimer_window: DimerWindow::Only };
        let tasks = spec.validated().unwrap().tasks().unwrap();
        let (up, down) = (&tasks[0], &tasks[1]);
        let warm = |l: f64, d: f64| format!("#diag lambda={l} d={d} h=none");
        let pt = |i: usize, v: f64, w: String| Row { s12: 0.0, morphology: Morphology::Dimer, ..row(i, RowKind::Point, i, v, w) };
        let event = |i: usize, step: usize, decay: DecayKind, (s, f): (f64, f64), w: String| {
            let mut ev = Row { s12: 0.0, morphology: Morphology::Dimer, ..row(i, RowKind::Event, step, s, w) };
            (ev.decay, ev.refined_stable, ev.refined_failed) = (Some(decay), Some(s), Some(f));
            ev
        };
        let far = " #far lambda=-0.5314065594845001 d=none h=none";
        let up_rows = |far: &str| {
            vec![
                pt(0, 0.13, warm(18.11997557019812, 0.027578947483313243)),
                pt(1, 0.135, warm(13.485761247600836, 0.04730555639103917)),
                pt(2, 0.14, warm(9.009442843525504, 0.0775103431298052)),
                event(3, 3, DecayKind::MorphologyChanged, (0.14250000000000002, 0.14375000000000002), warm(5.68538533658992, 0.10413218191362628) + far),
            ]
        };
        let down_rows = vec![pt(0, 0.13, warm(18.11997557019812, 0.027578947483313243)), event(1, 1, DecayKind::SolverFailed, (0.12875, 0.1275), warm(19.497016354223923, 0.023656609330022338))];
        assert!(complete(up, &up_rows(far)) && complete(down, &down_rows));
        let mut fams = vec![family(up, &up_rows(far)), family(down, &down_rows)];
        assert_eq!(fams[1].outcome.end, "solver_failed");
        dimer_bottom(&mut fams);
        let top = fams[0].line.clone().unwrap();
        assert!(fams[0].outcome.reason.starts_with("pop_out read as the fold through the failed end's converged unstable solution (lowest eigenvalue -0.5314"), "{}", fams[0].outcome.reason);
        assert_eq!((top.line, top.location.method, top.morphology_after.as_str()), (LineKind::PopOut, Method::EigenvalueInterpolation, "trimer"));
        let (v, u) = (top.location.value, top.location.uncertainty);
        assert!((v - 0.14382).abs() < 1e-5 && (u - 0.00036).abs() < 1e-5, "{top:?}");
        assert!(v - u < 0.14376 && v + u > 0.14418 && u < 0.000625, "{top:?}");
        let bottom = fams[1].line.clone().unwrap();
        assert_eq!((bottom.line, bottom.location.method, bottom.located), (LineKind::DeCoalescence, Method::DescriptorExtrapolation, "volume"));
        assert_eq!(bottom.bracket, Some(Bracket { stable: 0.12875, failed: 0.1275 }));
        let (v, u) = (bottom.location.value, bottom.location.uncertainty);
        assert!((v - 0.12121).abs() < 1e-5 && (u - (0.12875 - v)).abs() < 1e-12, "{bottom:?}");
        assert_eq!(fams[1].outcome.end, "line");
        assert!(fams[1].outcome.reason.contains("6.0x the spacing of the last two") && fams[1].outcome.reason.contains("the solver:"), "{}", fams[1].outcome.reason);
        let lm = landmarks_of(System::Trimer, Plane::Volume, &fams, true);
        let w = &lm.dimer_window;
        assert_eq!((w.min.map(|l| l.value), w.max.map(|l| l.value)), (Some(bottom.location.value), Some(top.location.value)));
        assert!(w.method.contains("min: decoalescence (descriptor_extrapolation") && w.method.contains("max: pop_out (eigenvalue_interpolation"), "{}", w.method);
        // the run's own rows (no far trace): the bracket, unidentified, as before
        let old = family(up, &up_rows("")).line.unwrap();
        assert_eq!((old.line, old.location.method), (LineKind::Unidentified, Method::Bisection));
        // the walk down alone (two stable points): d falls too little for a trend
        let mut alone = vec![family(down, &down_rows)];
        dimer_bottom(&mut alone);
        assert!(alone[0].line.is_none() && alone[0].outcome.reason.contains("not read as a de-coalescence either"), "{}", alone[0].outcome.reason);
    }

    /// The s12 = 0.15 family as the coarse run met it: stable at V = 0.2,
    /// 0.18, 0.16 and (bisected) 0.1525 with lambda = 60 sqrt(V - 0.151)
    /// (16.7, 14.1, 8.4, 3.5 measured at level 1), the solver failing at
    /// 0.150. The family gives a snap-in bracketed by the failure, and with a
    /// bursting family at s12 = 0.1 the kink between them.
    #[test]
    fn a_solver_failure_after_a_falling_eigenvalue_is_a_bracketed_snap_in() {
        let spec = super::super::DiagramSpec { system: System::Trimer, plane: Plane::Volume, theta_deg: 5.0, resolution: super::super::Resolution::Coarse, values: Some(vec![0.15]), engine_settings: None, dimer_window: Default::default() };
        let task = spec.tasks().unwrap().remove(0);
        let warm = |v: f64| format!("dump=x.dmp #diag lambda={} d=0.75 h=0.2", 60.0 * f64::sqrt(v - 0.151));
        let mut rows: Vec<Row> = (0..3).map(|i| task.sweep.value(i)).enumerate().map(|(i, v)| Row { s12: 0.15, ..row(i, RowKind::Point, i, v, warm(v)) }).collect();
        let mut ev = Row { s12: 0.15, ..row(3, RowKind::Event, 3, 0.1525, warm(0.1525)) };
        (ev.decay, ev.refined_stable, ev.refined_failed, ev.reason) = (Some(DecayKind::SolverFailed), Some(0.1525), Some(0.15), "warm start: evolver killed by signal 6".into());
        rows.push(ev);
        assert!(complete(&task, &rows));
        let f = family(&task, &rows);
        let l = f.line.clone().expect("read as a fold");
        assert_eq!((l.line, l.located, l.location.method), (LineKind::SnapIn, "volume", Method::FoldBracketedBySolverFailure));
        assert!((l.volume.unwrap() - 0.15125).abs() < 1e-12 && (l.location.uncertainty - 0.00125).abs() < 1e-12, "{l:?}");
        assert_eq!(l.bracket, Some(Bracket { stable: 0.1525, failed: 0.15 }));
        assert_eq!(f.outcome.end, "line");
        assert!(f.outcome.reason.starts_with("snap_in read as a fold") && f.outcome.reason.contains("signal 6"), "{}", f.outcome.reason);
        // with the s12 = 0.1 burst: the kink between them, at s12 = 0.125
        let burst = pt(LineKind::Burst, 0.1, 0.0936, 4e-4);
        let lm = landmarks(System::Trimer, Plane::Volume, &[burst, l], false);
        assert_eq!(lm.kink.s12, Some(0.125));
        assert!((lm.kink.control.unwrap() - 0.5 * (0.0936 + 0.15125)).abs() < 1e-12, "{:?}", lm.kink);
    }

    /// The cusp of the volume plane from the families' eigenvalues: a burst
    /// at 0.1, snap-ins at 0.15 and 0.2, families past the cusp at 0.25 and
    /// 0.3 that reached the end of their grid with lambda = m + 300 (V -
    /// V_m)^2 (minima (0.29, 1.6) and (0.33, 4.2)): the cusp where the line
    /// through the minima reaches zero, s12 = 0.25 - 1.6 / 52, V on the line
    /// through (0.25, 0.29) and (0.3, 0.33) there. An unfinished family and
    /// a solver failure with minima of their own are left out; the
    /// pressure plane keeps the line-point rule.
    #[test]
    fn the_cusp_is_located_from_the_eigenvalue_minima_past_the_last_snap_in() {
        let band = |s12: f64, top: f64, m: f64, vm: f64, end: &str| {
            let curve = (0..9)
                .map(|i| {
                    let v = top - 0.02 * i as f64;
                    CurvePoint { task: format!("s{s12}"), s12, volume: Some(v), pressure: Some(-4.0), trace: PointTrace { lambda: Some(m + 300.0 * (v - vm).powi(2)), d: Some(0.5), h: None }, f12: None, f13: None, morphology: Morphology::Trimer }
                })
                .collect();
            FamilyResult { morphology: Morphology::Trimer, line: None, curve, outcome: Outcome { task: format!("s{s12}"), fixed: s12, end: end.into(), points: 9, reason: String::new() }, end_bracket: None }
        };
        let with_line = |p: LinePoint| FamilyResult { morphology: Morphology::Trimer, line: Some(p.clone()), curve: vec![], outcome: Outcome { task: p.task.clone(), fixed: p.s12, end: "line".into(), points: 3, reason: String::new() }, end_bracket: None };
        let mut fams = vec![with_line(pt(LineKind::Burst, 0.1, 0.0936, 4e-4)), with_line(pt(LineKind::SnapIn, 0.15, 0.1513, 1.3e-3)), with_line(pt(LineKind::SnapIn, 0.2, 0.2425, 2.5e-3))];
        fams.push(band(0.25, 0.40, 1.6, 0.29, "end_of_grid"));
        fams.push(band(0.3, 0.46, 4.2, 0.33, "end_of_grid"));
        let only_lines = landmarks(System::Trimer, Plane::Volume, &fams.iter().filter_map(|f| f.line.clone()).collect::<Vec<_>>(), false);
        // these (not in the set) would move the cusp if counted: an
        // unfinished family still falling, a solver failure
        let mut falling = band(0.23, 0.36, 0.5, 0.27, "unfinished");
        falling.curve.truncate(5);
        fams.push(falling);
        fams.push(band(0.35, 0.5, 9.0, 0.4, "solver_failed"));
        let lm = landmarks_of(System::Trimer, Plane::Volume, &fams, false);
        let c = &lm.cusp;
        let s = 0.25 - 1.6 / 52.0;
        assert!((c.s12.unwrap() - s).abs() < 1e-9, "{c:?}");
        assert!((c.control.unwrap() - (0.29 + 0.8 * (s - 0.25))).abs() < 1e-9, "{c:?}");
        assert!(c.method.starts_with("eigenvalue_minimum_extrapolation") && c.method.contains("s12 = 0.2000)"), "{}", c.method);
        // two minima: half the distance extrapolated, plus the minima's own spread over the slope
        assert!(c.s12_uncertainty.unwrap() >= 0.5 * (0.25 - s) && c.s12_uncertainty.unwrap() < 0.03, "{c:?}");
        // kink as before; without the curves, the line-point rule finds no cusp and says why
        assert_eq!(lm.kink, only_lines.kink);
        assert!(only_lines.cusp.control.is_none());
        // the 0.25 family unfinished but past its minimum (0.29) and risen
        // twice (0.28, 0.26, 0.24): counted
        let mut part = fams.clone();
        part[3].outcome.end = "unfinished".into();
        let lq = landmarks_of(System::Trimer, Plane::Volume, &part, false);
        assert!((lq.cusp.s12.unwrap() - s).abs() < 1e-9, "{:?}", lq.cusp);
        // stopped at 0.26 (risen once): left out; 0.3 alone past the cusp: the bracket
        part[3].curve.truncate(8);
        let lq = landmarks_of(System::Trimer, Plane::Volume, &part, false);
        assert!(lq.cusp.method.starts_with("bisection") && (lq.cusp.s12.unwrap() - 0.25).abs() < 1e-12, "{:?}", lq.cusp);
        // the pressure plane: the line-point rule only
        let lp = landmarks_of(System::Trimer, Plane::Pressure, &fams, false);
        assert!(lp.cusp.control.is_none() && lp.cusp.method.starts_with("not found"), "{:?}", lp.cusp);
        // no family past the last snap-in: no cusp, both rules' reasons given
        let lm = landmarks_of(System::Trimer, Plane::Volume, &fams[..3], false);
        assert!(lm.cusp.control.is_none() && lm.cusp.method.contains("no family without a fold past"), "{}", lm.cusp.method);
    }
}
