//! The refinement executor shared by every level-by-level solver, and the one
//! rule by which a quantity is extrapolated over the levels and given an error.
//!
//! A mesh solver (each evolver morphology, the Rust minimizer) produces
//! refinement levels; each level halves the edge length. The executor
//! ([`run`]) owns the loop: it asks the solver ([`LevelSolver`]) for its
//! first job's level(s) and then for one level more, estimates every sample
//! ([`Samples`]: F12, F13, F23, P, E, V as the solver has them) after each
//! step, and stops with a typed [`Termination`]: the force estimate met the
//! tolerance, the refinement cap was reached, or the solver said why it stops
//! (a level that did not converge, a gradient-flow state; [`LevelSolver::verdict`]).
//! A solver only says how to take a step.
//!
//! # The rule ([`estimate`])
//!
//! The series of a quantity is its values x_0..x_n over the trailing run of
//! levels that are samples of the discretisation sequence ([`trailing`],
//! [`LevelSolver::sample`]): by default the converged ones, since a level
//! that did not relax is not such a sample (when the finest level itself is
//! not one, the series is that level alone, with an infinite error). A
//! solver whose assumed bracket was measured on a path that includes a
//! deliberately short level (the trimer's one-cycle level 0) counts it. With
//! d = x_n - x_(n-1), the rest of the error is L - x_n = d * S, where
//! S = sum over j >= 1 of the product of 1/r_(n+1) .. 1/r_(n+j) over the
//! future per-level ratios r of successive changes. If every future ratio
//! lies in a bracket [lo, hi] (lo > 1), S lies in [1/(hi - 1), 1/(lo - 1)]:
//! the limit lies in an interval. With an observed ratio r the estimate is
//! Richardson's, S = 1/(r - 1) (inside the interval), and the error the
//! distance to the interval's farther end, so the claimed interval holds the
//! bracket's and clean sequences keep Richardson's accuracy; with an assumed
//! bracket the estimate is the interval's centre and the error its
//! half-width. Which bracket:
//!
//! - **Observed** (three or more levels, the observed ratio r = d_(n-1)/d_n
//!   in [`PLAUSIBLE_RATIO`], h^0.85 .. h^3): future ratios within
//!   r -+ sigma, sigma = scale * (delta + relative * r) ([`RatioSpread`]),
//!   where delta is how much the ratio itself moved: |r - r_prev| with four
//!   or more levels (r_prev = d_(n-2)/d_(n-1), when plausible), else
//!   |r - nominal| ([`Convergence::nominal`], 4 for a second-order
//!   quantity). The lower end is kept in [`PLAUSIBLE_RATIO`]; a quantity
//!   with an assumed bracket (a morphology not in the calibration matrix)
//!   has the bracket widened to hold it. The error is
//!   |d| * (1/(lo - 1) - 1/(r - 1)) (the farther end) plus the floor's
//!   noise: `floor` * |value| stands for what does not scale with the mesh
//!   (minimizer residual, evolver's mesh-path noise) on every level, and
//!   the value x_n + S d carries two levels' noise (1 + S) + S times, so
//!   the term is `floor` * |value| * (1 + 2 S). (Before session 8 it was
//!   counted once: on the validation matrix two of 30 evolver F12 stops
//!   then claimed 0.88 and 0.97 of their actual error, both where the
//!   limit lay behind the finest level, S < 0, which no ratio bracket
//!   holds; carried through, all 30 are covered, and the training matrix
//!   keeps its coverage.) Several levels whose ratios agree thus give a
//!   tight bar, a ratio that still moves (pre-asymptotic levels) a wide
//!   one.
//!
//!   Calibration (`trimer bench calibrate`, against the exact engine over
//!   theta0 0-80, s 0-0.3, V 1e-3-0.3, both controls; the levels are kept
//!   in `docs/calibration/`): `scale`, `relative` and `floor` are fitted
//!   per engine and quantity (the constants of [`RatioSpread`]) on the
//!   training matrix, the evolver ones on a fit set of scenes and checked
//!   on held-out ones; `--matrix validation` checks them on 64
//!   hidden-style points no constant was chosen on (the numbers are in the
//!   README's accuracy line). The rule this replaced (bracket from
//!   min(r, 4)/1.15 to 2 max(r, 4), error to the farther end plus the
//!   change from the previous extrapolation, taken whole) covered as much
//!   but was 50-300x pessimistic once the levels were Newton-converged
//!   (rust bridge, 4 levels: median 56); that rule is kept in the bench for
//!   the comparison ([`crate::bench::calibrate`]). The numbers are in that
//!   bench's output and the README's accuracy line.
//!
//!   **Pessimism (measured, not removed).** The bars claim a median 7-16x
//!   the actual error and a p90 15-65x (rust and evolver, both matrices;
//!   evolver's F12 at fixed P, 14-28 stops per set: p90 33-181).
//!   The tail is not one defect. Of the rust training matrix's top tenth
//!   (45 of 448 stops, claimed/actual above 29): 14 are erratic levels
//!   (theta0 60-80, ratio outside [`PLAUSIBLE_RATIO`]: the claim is the
//!   larger of the last two changes, no extrapolation); 12 are three-level
//!   stops with one ratio, near 4, whose bar assumes it may move by
//!   `SINGLE_RATIO_DELTA`; 12 are four-level stops whose ratio moved and
//!   then held (4.28, 3.91, then 3.91); 8 are steady. In the non-erratic
//!   part of that tail Richardson's value removed 99.6% of the finest
//!   level's error (median; 98.6% over all stops): the actual error is
//!   far below what any bar that also covers the few scenes whose ratio
//!   moves by 1 (theta0 60, s 0.3, V 0.05: 3.96, then 2.2) can know from
//!   the levels. Tried on the training matrix and not adopted: a narrower
//!   spread (rust `scale` 1.25 / 1.0: p90 25 / 19, but F12 94.8% / 92.4%
//!   covered) and, for erratic levels whose last change is the smaller,
//!   that change alone (2 of its 10 stops missed, by up to 2.1x).
//! - **Assumed** (two levels, or the ratio not yet observable): the bracket
//!   measured for this morphology and route on other scenes
//!   ([`Convergence::assumed`], e.g. the trimer's virtual-work forces:
//!   [3, 6], measured 3.68-4.01), stated with the constant that carries the
//!   measurements. Its claim holds as long as the scene's ratios lie in the
//!   bracket; a third level measures the ratio on the scene itself.
//! - **None** (no bracket measured, or the observed ratio outside
//!   [`PLAUSIBLE_RATIO`]: oscillating or erratic levels): the finest value,
//!   with the last change |d| as its error (the larger of the last two
//!   changes with three or more levels).
//!
//! One level: the value, error infinite. The error bar covers the truth
//! whenever the levels' ratios stay in the bracket that was used: exactly for
//! a geometric sequence (then the observed ratio is the true one and the
//! value the limit), and for any sequence of ratios inside an assumed
//! bracket (tested below on synthetic sequences with a known limit); how
//! often real levels stay inside is what the calibration matrix measures.
//!
//! The force tolerance is relative and holds for every pair force on its
//! own: each pair force's error over that force ([`ForceScale::EachForce`],
//! two beads), for three beads with the force floored at [`PAIR_FLOOR`] of
//! the largest pair force ([`ForceScale::EachPair`]: a dimer's F12 across a
//! dry gap, near zero, is held to tol * 1% of F13, not to its own tiny
//! value). Each reported estimate carries its own error bar
//! ([`Estimates::error_bars`], the solution's `errors`).

use std::ops::RangeInclusive;

use serde::Serialize;

use crate::error::Result;
use crate::solution::{ErrorBars, Termination};

/// Range of an observed per-level ratio that is read as geometric
/// convergence (orders h^0.85 .. h^3 for a halving of h); outside it the
/// levels are taken as erratic.
pub(crate) const PLAUSIBLE_RATIO: RangeInclusive<f64> = 1.8..=9.0;

/// A closed interval of per-level convergence ratios, lo > 1 (hi may be
/// infinite: the quantity may already have converged).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RatioBracket {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
}

impl RatioBracket {
    pub fn contains(&self, r: f64) -> bool {
        (self.lo..=self.hi).contains(&r)
    }

    /// The interval of S = (L - x_n)/d for ratios in the bracket:
    /// [1/(hi - 1), 1/(lo - 1)] (0 for an infinite hi).
    fn tail(&self) -> (f64, f64) {
        (if self.hi.is_finite() { 1.0 / (self.hi - 1.0) } else { 0.0 }, 1.0 / (self.lo - 1.0))
    }
}

/// What is known of how a quantity converges over the levels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Convergence {
    /// The asymptotic per-level ratio (4: errors in h^2).
    pub(crate) nominal: f64,
    /// The bracket measured for this morphology and route on other scenes,
    /// assumed while the scene's own ratio cannot be observed.
    pub(crate) assumed: Option<RatioBracket>,
    /// How far the future ratios may lie from an observed one.
    pub(crate) spread: RatioSpread,
}

impl Convergence {
    /// A second-order quantity with no bracket measured: two levels give the
    /// last change as the error; an observed ratio gets the evolver bridge's
    /// spread (the widest calibrated one).
    pub const SECOND_ORDER: Convergence = Convergence { nominal: 4.0, assumed: None, spread: RatioSpread::EVOLVER_BRIDGE };

    /// This convergence with another ratio spread.
    pub(crate) const fn with_spread(self, spread: RatioSpread) -> Convergence {
        Convergence { spread, ..self }
    }
}

/// How far the future per-level ratios may lie from the observed ratio r:
/// within r -+ sigma, sigma = `scale` * (delta + `relative` * r), where delta
/// is the ratio's own movement, |r - r_prev| over the last four levels, or
/// |r - nominal| with three; and a floor `floor` * |value| on the error for
/// what does not scale with the mesh (minimizer residual, round-off).
/// Fitted per engine and quantity on `trimer bench calibrate`'s matrix (see
/// the constants).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RatioSpread {
    pub(crate) scale: f64,
    pub(crate) relative: f64,
    pub(crate) floor: f64,
}

impl RatioSpread {
    /// The Rust minimizer's bridge (F12 and P): Newton-converged levels
    /// whose ratios hold within a few per cent (3.90, 3.96 at the README
    /// scene), so the ratio's own movement carries the bar; 1.5x it and
    /// 0.5% of r fitted on the rust matrix (levels 0-3, 149 scenes: 98.6% of
    /// the F12 and 97.7% of the P points covered, claimed/actual median 3.7,
    /// p90 11-14; the floor stands for Newton's residual, |r|/|g| < 1e-11).
    pub const RUST_BRIDGE: RatioSpread = RatioSpread { scale: 1.5, relative: 0.005, floor: 1e-7 };
    /// The evolver bridge's virtual-work F12: ratios move by up to 1 from
    /// level to level (4.29, 4.19, then 5.07 at the README scene) and the
    /// levels carry a mesh-path noise of order 1e-5..1e-4 (tangential
    /// relaxation, grooming), so 12% of r and a floor 5e-5; fitted on
    /// [`crate::bench::calibrate::EVOLVER_FIT`] (levels 0-3, 17 scenes:
    /// every F12 point covered, claimed/actual median 8, p90 58; 1 and 10%
    /// missed one of 34).
    pub const EVOLVER_BRIDGE: RatioSpread = RatioSpread { scale: 1.0, relative: 0.12, floor: 5e-5 };
    /// The evolver bridge's pressure: ratios drift down (3.82, 3.66, 3.32 at
    /// the README scene); 10% of r and the same floor cover the fit set's
    /// P points (claimed/actual median 6.4, p90 15).
    pub const EVOLVER_BRIDGE_PRESSURE: RatioSpread = RatioSpread { scale: 1.0, relative: 0.1, floor: 5e-5 };
}

/// How an [`Estimate`] was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Richardson extrapolation by the observed ratio; the error reaches the
    /// farther end of the ratio's calibrated spread.
    Richardson { ratio: f64 },
    /// The centre of the assumed bracket's interval (ratio not observed).
    Assumed { bracket: RatioBracket },
    /// The finest level's value (one level, erratic levels, or two levels
    /// and no bracket).
    LastLevel,
}

impl Method {
    /// Whether the value is extrapolated beyond the finest level.
    pub(crate) fn extrapolated(&self) -> bool {
        !matches!(self, Method::LastLevel)
    }
}

/// A quantity's limit over the levels with its claimed absolute error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    pub value: f64,
    /// Claimed absolute error of `value` (infinite with one level).
    pub error: f64,
    /// The finest level's own value.
    pub last: f64,
    pub method: Method,
    /// The observed ratio when one was measured on the last three levels and
    /// is plausible, else the nominal ratio.
    pub ratio: f64,
    /// Whether `ratio` was observed on the scene.
    pub ratio_measured: bool,
}

impl Estimate {
    /// One value, no error estimate.
    pub(crate) fn single(x: f64, nominal: f64) -> Estimate {
        Estimate { value: x, error: f64::INFINITY, last: x, method: Method::LastLevel, ratio: nominal, ratio_measured: false }
    }
}

/// The observed ratio d_(n-1)/d_n of the last three values, if plausible.
fn observed_ratio(x: &[f64]) -> Option<f64> {
    let n = x.len();
    if n < 3 {
        return None;
    }
    let (d1, d) = (x[n - 2] - x[n - 3], x[n - 1] - x[n - 2]);
    let r = d1 / d;
    PLAUSIBLE_RATIO.contains(&r).then_some(r)
}

/// The least ratio movement assumed when only one ratio is observed (three
/// levels): a single ratio that happens to sit at the nominal 4 says nothing
/// about how far the next one moves (rust bridge theta0 60, s 0.3, V 0.05:
/// levels 0-2 give r = 3.96, the next ratio is 2.2, and the bar was 17x
/// short). Chosen on the calibration matrix's replay (`bench calibrate
/// --replay`): 0.25 brings that worst case to 0.30 of its actual error and
/// evolver's held-out P to 95% covered, at a claimed/actual median of 8-11
/// (0 gave 3.7-9, 0.5 gave 9-15).
const SINGLE_RATIO_DELTA: f64 = 0.25;

/// The bracket of future ratios around an observed ratio r: r -+ sigma
/// ([`RatioSpread`]; delta = |r - r_prev| when the ratio one level back is
/// observable and plausible, else |r - nominal|), its lower end at least
/// the plausible range's, widened to the assumed bracket when one was
/// measured (morphologies without a calibration matrix keep it).
fn observed_bracket(x: &[f64], r: f64, c: Convergence) -> RatioBracket {
    let delta = observed_ratio(&x[..x.len() - 1]).map_or((r - c.nominal).abs().max(SINGLE_RATIO_DELTA), |p| (r - p).abs());
    let sigma = c.spread.scale * (delta + c.spread.relative * r);
    let b = RatioBracket { lo: (r - sigma).max(*PLAUSIBLE_RATIO.start()), hi: r + sigma };
    match c.assumed {
        Some(a) => RatioBracket { lo: b.lo.min(a.lo), hi: b.hi.max(a.hi) },
        None => b,
    }
}

/// The extrapolation of a series (value, error) by the bracket the rule
/// uses for it, if any: observed (Richardson, error to the bracket's farther
/// end plus the spread's floor) or assumed (the interval's centre and
/// half-width).
fn extrapolation(x: &[f64], c: Convergence) -> Option<(f64, f64, Method)> {
    let n = x.len();
    if n < 2 {
        return None;
    }
    let d = x[n - 1] - x[n - 2];
    match observed_ratio(x) {
        Some(r) => {
            let (s_lo, s_hi) = observed_bracket(x, r, c).tail();
            let s = 1.0 / (r - 1.0);
            let value = x[n - 1] + d * s;
            // the floor is noise on every level, and the value x_n + s (x_n -
            // x_(n-1)) carries the two levels' noise (1 + s) + s times
            let noise = c.spread.floor * value.abs() * (1.0 + 2.0 * s);
            Some((value, d.abs() * (s_hi - s).max(s - s_lo) + noise, Method::Richardson { ratio: r }))
        }
        None if n == 2 => {
            let b = c.assumed?;
            let (s_lo, s_hi) = b.tail();
            Some((x[n - 1] + d * 0.5 * (s_lo + s_hi), 0.5 * d.abs() * (s_hi - s_lo), Method::Assumed { bracket: b }))
        }
        None => None,
    }
}

/// The limit of `x` (one quantity over the trailing converged levels) and
/// its error by the module's rule.
pub fn estimate(x: &[f64], c: Convergence) -> Estimate {
    let n = x.len();
    let Some(&last) = x.last() else { return Estimate::single(f64::NAN, c.nominal) };
    if n == 1 || !last.is_finite() {
        return Estimate::single(last, c.nominal);
    }
    let d = last - x[n - 2];
    let last_level = |error: f64, ratio: Option<f64>| Estimate {
        value: last,
        error,
        last,
        method: Method::LastLevel,
        ratio: ratio.unwrap_or(c.nominal),
        ratio_measured: ratio.is_some(),
    };
    if d == 0.0 {
        return last_level(c.spread.floor * last.abs(), None);
    }
    match extrapolation(x, c) {
        Some((value, error, method)) => {
            let measured = matches!(method, Method::Richardson { .. });
            let ratio = if let Method::Richardson { ratio } = method { ratio } else { c.nominal };
            Estimate { value, error, last, method, ratio, ratio_measured: measured }
        }
        // erratic levels: the larger of the last two changes (the last one
        // alone missed rust bridges whose coarse levels jump, theta0 = 60-80 deg)
        None if n >= 3 => last_level(d.abs().max((x[n - 2] - x[n - 3]).abs()), None),
        None => last_level(d.abs(), None),
    }
}

/// The trailing run of converged levels (see the module doc); the finest
/// level alone when it did not converge.
pub(crate) fn trailing<L>(levels: &[L], converged: impl Fn(&L) -> bool) -> &[L] {
    let start = levels.iter().rposition(|l| !converged(l)).map_or(0, |i| i + 1).min(levels.len().saturating_sub(1));
    &levels[start..]
}

/// What one level gives the executor (pair forces attractive positive,
/// gamma R; P gamma/R; E gamma R^2; V R^3), each as the solver reports it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Samples {
    pub(crate) f12: f64,
    pub(crate) f13: Option<f64>,
    pub(crate) f23: Option<f64>,
    pub(crate) pressure: Option<f64>,
    pub(crate) energy: Option<f64>,
    pub(crate) volume: Option<f64>,
}

/// How each sampled quantity converges (see [`Convergence`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Priors {
    /// F12, F13, F23.
    pub(crate) forces: Convergence,
    pub(crate) pressure: Convergence,
    pub(crate) energy: Convergence,
    pub(crate) volume: Convergence,
}

impl Priors {
    /// Everything second order, no bracket measured.
    pub(crate) const SECOND_ORDER: Priors =
        Priors { forces: Convergence::SECOND_ORDER, pressure: Convergence::SECOND_ORDER, energy: Convergence::SECOND_ORDER, volume: Convergence::SECOND_ORDER };
}

/// What the force tolerance is relative to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ForceScale {
    /// Each pair force's error over that force (two beads: F12).
    EachForce,
    /// Three beads: each pair force's error over that force, the force
    /// floored at [`PAIR_FLOOR`] times the largest pair force (a pair force
    /// near zero, e.g. a dimer's dry gap, is held to tol times that floor).
    EachPair,
}

/// The floor of a pair force's scale under [`ForceScale::EachPair`], as a
/// fraction of the largest pair force.
pub(crate) const PAIR_FLOOR: f64 = 1e-2;

/// The estimates of every sample over the trailing converged levels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimates {
    pub f12: Estimate,
    pub f13: Option<Estimate>,
    pub f23: Option<Estimate>,
    pub pressure: Option<Estimate>,
    pub energy: Option<Estimate>,
    pub volume: Option<Estimate>,
}

impl Estimates {
    /// The pair-force estimates present (F12, then F13, F23).
    pub(crate) fn forces(&self) -> Vec<Estimate> {
        std::iter::once(self.f12).chain(self.f13).chain(self.f23).collect()
    }

    /// The relative force error the tolerance is tested against: the
    /// largest over the pair forces of [`Estimates::pair_errors`].
    pub(crate) fn force_error(&self, scale: ForceScale) -> f64 {
        self.pair_errors(scale).into_iter().fold(0.0, f64::max)
    }

    /// Each pair force's relative error (F12, then F13, F23) by `scale`.
    pub(crate) fn pair_errors(&self, scale: ForceScale) -> Vec<f64> {
        let f = self.forces();
        let floor = match scale {
            ForceScale::EachForce => 1e-300,
            ForceScale::EachPair => PAIR_FLOOR * f.iter().map(|e| e.value.abs()).fold(0.0, f64::max).max(1e-12),
        };
        f.iter().map(|e| e.error / e.value.abs().max(floor)).collect()
    }

    /// The error bar of each reported estimate, relative to it (see
    /// [`error_bars`]; the pressure reported as its estimate).
    pub(crate) fn error_bars(&self, scale: ForceScale) -> ErrorBars {
        let forces = self.forces();
        error_bars(&forces, scale, self.pressure.map(|p| (p, p.value)))
    }
}

/// The error bars of reported values: each pair force's (reported as its
/// estimate) relative by `scale` (`forces`: F12, or F12, F13, F23), and the
/// pressure's claim for the value reported, |reported - estimate| + error
/// (the finest level's value is reported when F12 is not extrapolated),
/// over |P|.
pub(crate) fn error_bars(forces: &[Estimate], scale: ForceScale, pressure: Option<(Estimate, f64)>) -> ErrorBars {
    let est = Estimates { f12: forces[0], f13: forces.get(1).copied(), f23: forces.get(2).copied(), pressure: None, energy: None, volume: None };
    let e = est.pair_errors(scale);
    ErrorBars { f12: Some(e[0]), f13: e.get(1).copied(), f23: e.get(2).copied(), pressure: pressure.map(relative_claim), volume: None }
}

/// The relative claim for a `reported` value of a quantity estimated as
/// `est`: (|reported - estimate| + error) / |reported| (the finest level's
/// value is reported when the forces are not extrapolated).
pub fn relative_claim((est, reported): (Estimate, f64)) -> f64 {
    ((reported - est.value).abs() + est.error) / reported.abs().max(1e-300)
}

/// How far to refine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Plan {
    /// The finest level allowed.
    pub(crate) max_level: u32,
    /// Relative force tolerance (see [`Estimates::force_error`]).
    pub(crate) tol: f64,
    pub(crate) scale: ForceScale,
    /// Fewest converged levels whose estimate may meet the tolerance.
    pub(crate) min_levels: usize,
}

/// A level-by-level solver: how to take the first step and the next one,
/// and what a level says. The executor ([`run`]) owns the loop.
pub(crate) trait LevelSolver {
    type Level;
    /// Runs the first job (levels from 0, or from a warm start's level, up
    /// to at most `max_level`).
    fn start(&mut self, max_level: u32) -> Result<()>;
    /// Adds one finer level; `last` says it will be the last one allowed.
    /// Returns false when the solver has no finer level to give.
    fn refine(&mut self, last: bool) -> Result<bool>;
    /// The levels so far, coarsest first.
    fn levels(&self) -> &[Self::Level];
    /// A level's refinement number.
    fn level(&self, l: &Self::Level) -> u32;
    fn samples(&self, l: &Self::Level) -> Samples;
    /// Why a level is not converged (empty when it is).
    fn issues(&self, l: &Self::Level) -> Vec<String>;
    /// Whether the level is a sample of the discretisation sequence, i.e.
    /// enters the estimates (by default: it converged).
    fn sample(&self, l: &Self::Level) -> bool {
        self.issues(l).is_empty()
    }
    fn priors(&self) -> Priors;
    /// Facets of the level's modelled part, for the progress display (None:
    /// the solver does not say).
    fn facets(&self, _l: &Self::Level) -> Option<usize> {
        None
    }
    /// Stop refining after the levels so far (e.g. a level that failed).
    fn stop(&self) -> bool {
        false
    }
    /// The solver's own termination, overriding tolerance and cap (by
    /// default: the finest level did not converge).
    fn verdict(&self) -> Option<Termination> {
        let last = self.levels().last()?;
        let issues = self.issues(last);
        (!issues.is_empty()).then(|| Termination::NotConverged { level: self.level(last), issues })
    }
}

/// Every sample of `solver`'s levels estimated by the rule.
pub(crate) fn estimates<S: LevelSolver + ?Sized>(solver: &S) -> Estimates {
    let levels = trailing(solver.levels(), |l| solver.sample(l));
    let samples: Vec<Samples> = levels.iter().map(|l| solver.samples(l)).collect();
    let p = solver.priors();
    let series = |g: &dyn Fn(&Samples) -> Option<f64>, c: Convergence| -> Option<Estimate> {
        let x: Option<Vec<f64>> = samples.iter().map(g).collect();
        x.filter(|x| !x.is_empty()).map(|x| estimate(&x, c))
    };
    Estimates {
        f12: series(&|s| Some(s.f12), p.forces).unwrap_or(Estimate::single(f64::NAN, p.forces.nominal)),
        f13: series(&|s| s.f13, p.forces),
        f23: series(&|s| s.f23, p.forces),
        pressure: series(&|s| s.pressure, p.pressure),
        energy: series(&|s| s.energy, p.energy),
        volume: series(&|s| s.volume, p.volume),
    }
}

/// What the executor returns; the levels stay with the solver.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Outcome {
    pub(crate) estimates: Estimates,
    /// [`Estimates::force_error`] of `estimates`.
    pub(crate) force_error: f64,
    pub(crate) termination: Termination,
}

/// Runs `solver` level by level: after each step the estimates; stop when
/// the finest level converged and the force error is at most `plan.tol`
/// (with at least `plan.min_levels` converged levels), when the finest
/// level is `plan.max_level`, when the solver asks to stop or has no finer
/// level. The termination is the solver's verdict if it has one, else
/// [`Termination::ToleranceReached`] or [`Termination::MaxRefinements`].
pub(crate) fn run<S: LevelSolver + ?Sized>(solver: &mut S, plan: &Plan) -> Result<Outcome> {
    solver.start(plan.max_level)?;
    loop {
        let est = estimates(solver);
        let err = est.force_error(plan.scale);
        let Some(last) = solver.levels().last() else {
            let no_level = Termination::NotConverged { level: 0, issues: vec!["the first job gave no level".into()] };
            return Ok(Outcome { estimates: est, force_error: f64::INFINITY, termination: solver.verdict().unwrap_or(no_level) });
        };
        crate::progress::report(crate::progress::Event::Level { level: solver.level(last), facets: solver.facets(last), force_error: err });
        let converged = solver.issues(last).is_empty();
        let enough = trailing(solver.levels(), |l| solver.sample(l)).len() >= plan.min_levels;
        let done = if converged && enough && err <= plan.tol {
            Some(Termination::ToleranceReached)
        } else if solver.level(last) >= plan.max_level || solver.stop() {
            Some(Termination::MaxRefinements)
        } else {
            let next_is_last = solver.level(last) + 1 >= plan.max_level;
            (!solver.refine(next_is_last)?).then_some(Termination::MaxRefinements)
        };
        if let Some(t) = done {
            return Ok(Outcome { estimates: est, force_error: err, termination: solver.verdict().unwrap_or(t) });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x_k = limit + c * prod of 1/r over the first k ratios.
    fn sequence(limit: f64, c: f64, ratios: &[f64]) -> Vec<f64> {
        let mut x = vec![limit + c];
        let mut t = c;
        for r in ratios {
            t /= r;
            x.push(limit + t);
        }
        x
    }

    fn covers(e: &Estimate, limit: f64) -> bool {
        (e.value - limit).abs() <= e.error * (1.0 + 1e-9) + 1e-15
    }

    #[test]
    fn geometric_sequences_are_covered_and_not_grossly_pessimistic() {
        for spread in [RatioSpread::RUST_BRIDGE, RatioSpread::EVOLVER_BRIDGE, RatioSpread::EVOLVER_BRIDGE_PRESSURE] {
            let c = Convergence::SECOND_ORDER.with_spread(spread);
            for r in [2.0, 2.5, 3.0, 4.0, 5.0, 8.0] {
                for n in 3..=6 {
                    let x = sequence(5.0, -0.9, &vec![r; n - 1]);
                    let e = estimate(&x, c);
                    let truth_of_last = (x[n - 1] - 5.0).abs();
                    assert!(covers(&e, 5.0), "r {r} n {n}: {e:?}");
                    assert!(e.ratio_measured && (e.ratio - r).abs() < 1e-9, "r {r}: {e:?}");
                    assert_eq!(e.method, Method::Richardson { ratio: e.ratio }, "r {r} n {n}");
                    // a steady ratio (four or more levels): the bar is the
                    // spread's own share, sigma = scale * relative * r, far
                    // below the finest level's error
                    if n >= 4 {
                        let sigma = spread.scale * spread.relative * r;
                        let lo = (r - sigma).max(*PLAUSIBLE_RATIO.start());
                        let s = 1.0 / (r - 1.0);
                        let bound = truth_of_last * (r - 1.0) * (1.0 / (lo - 1.0) - s).max(s - 1.0 / (r + sigma - 1.0));
                        let noise = spread.floor * 5.0 * (1.0 + 2.0 * s);
                        assert!(e.error <= bound * (1.0 + 1e-9) + noise, "r {r} n {n}: {e:?} bound {bound}");
                        assert!(e.error < 0.5 * truth_of_last + noise, "r {r} n {n}: {e:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_moving_ratio_widens_the_bar() {
        // the same last two changes (ratio 4), the ratio one level back 4 or 5
        let c = Convergence::SECOND_ORDER.with_spread(RatioSpread::RUST_BRIDGE);
        let steady = estimate(&sequence(1.0, 0.1, &[4.0, 4.0, 4.0]), c);
        // (changes of the second: ratios 5.33, then 4)
        let moving = estimate(&sequence(1.0, 0.1, &[5.0, 4.0, 4.0]), c);
        assert_eq!((steady.ratio_measured, moving.ratio_measured), (true, true));
        assert!((moving.ratio - 4.0).abs() < 1e-9, "{moving:?}");
        let (sd, md) = ((steady.last - 1.0).abs(), (moving.last - 1.0).abs());
        assert!(moving.error / md > 5.0 * steady.error / sd, "{steady:?} {moving:?}");
        // three levels: the distance of r from the nominal ratio is the movement
        let three = estimate(&sequence(1.0, 0.1, &[6.0, 6.0]), c);
        let sigma = RatioSpread::RUST_BRIDGE.scale * (2.0 + RatioSpread::RUST_BRIDGE.relative * 6.0);
        let d = (three.last - sequence(1.0, 0.1, &[6.0])[1]).abs();
        // the floor's noise through the extrapolation: (1 + 2 s), s = 1/5
        let floor = RatioSpread::RUST_BRIDGE.floor * three.value.abs() * 1.4;
        assert!((three.error - d * (1.0 / (6.0 - sigma - 1.0) - 1.0 / 5.0) - floor).abs() < 1e-12, "{three:?}");
    }

    #[test]
    fn the_ratio_spread_covers_scattered_ratios_that_the_hull_did_not() {
        // the evolver bridge at theta0 = 60, s = 0.1, V = 0.05 (#13): ratios
        // 3.99, 3.99, then 3.83; the hull of the observed ratio and 4 claimed
        // 1.5e-6 against 2.8e-5 after four levels
        let x = sequence(1.0, -0.047, &[3.98, 3.96, 3.89, 4.04, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0]);
        let limit = 1.0;
        let e = estimate(&x[..4], crate::evolver::bridge::CONVERGENCE.forces);
        assert!(covers(&e, limit), "{e:?}");
        // and tighter than the finest level's own error
        assert!(e.error < (e.last - limit).abs(), "{e:?}");
        assert!((e.value - limit).abs() < 0.1 * (e.last - limit).abs(), "{e:?}");
    }

    #[test]
    fn an_assumed_bracket_covers_any_ratios_inside_it() {
        let c = Convergence { nominal: 4.0, assumed: Some(RatioBracket { lo: 3.0, hi: 6.0 }), spread: RatioSpread::EVOLVER_BRIDGE };
        for (r1, r2) in [(3.0, 3.0), (6.0, 6.0), (3.0, 6.0), (6.0, 3.0), (4.0, 4.0), (3.5, 5.0)] {
            // x1 - x0 = d0, then r1 once and r2 forever
            let (x0, d0) = (1.0, -0.03);
            let x1 = x0 + d0;
            let x2 = x1 + d0 / r1;
            let limit = x2 + (d0 / r1) / (r2 - 1.0);
            let two = estimate(&[x0, x1], c);
            assert!(matches!(two.method, Method::Assumed { .. }) && !two.ratio_measured);
            assert!(covers(&two, limit), "r {r1} {r2}: {two:?} limit {limit}");
            // half the bracket's spread: (1/2 - 1/5)/2 of the last change
            assert!((two.error - 0.15 * d0.abs()).abs() < 1e-15, "{two:?}");
            let three = estimate(&[x0, x1, x2], c);
            assert!(three.ratio_measured && (three.ratio - r1).abs() < 1e-9, "{three:?}");
            assert!(covers(&three, limit), "r {r1} {r2}: {three:?} limit {limit}");
        }
        // a ratio outside the bracket (2) breaks the two-level claim; the
        // third level measures it and is covered again
        let y = sequence(2.0, -0.9, &[2.0; 3]);
        assert!(!covers(&estimate(&y[..2], c), 2.0));
        let e = estimate(&y[..3], c);
        assert!(!c.assumed.unwrap().contains(e.ratio) && covers(&e, 2.0), "{e:?}");
    }

    #[test]
    fn two_levels_without_a_bracket_claim_the_last_change() {
        let e = estimate(&[1.0, 1.25], Convergence::SECOND_ORDER);
        assert_eq!(e.method, Method::LastLevel);
        assert_eq!((e.value, e.error), (1.25, 0.25));
        // covers any monotone tail falling at least 2x per level
        for r in [2.0, 3.0, 9.0] {
            let x = sequence(7.0, 0.4, &[r; 1]);
            assert!(covers(&estimate(&x, Convergence::SECOND_ORDER), 7.0 + 0.0), "r {r}");
        }
    }

    #[test]
    fn erratic_levels_fall_back_to_the_last_changes() {
        let x = [1.0, 1.5, 1.2, 1.3];
        for c in [Convergence::SECOND_ORDER, Convergence { nominal: 4.0, assumed: Some(RatioBracket { lo: 3.0, hi: 6.0 }), spread: RatioSpread::EVOLVER_BRIDGE }] {
            let e = estimate(&x, c);
            assert_eq!(e.method, Method::LastLevel);
            assert_eq!(e.value, 1.3);
            // the larger of the last two changes
            assert!((e.error - 0.3).abs() < 1e-12 && !e.ratio_measured, "{e:?}");
        }
        assert!(estimate(&[2.0], Convergence::SECOND_ORDER).error.is_infinite());
        assert!(estimate(&[2.0, f64::NAN], Convergence::SECOND_ORDER).error.is_infinite());
        // settled levels: nothing left to claim but the floor
        let c = Convergence::SECOND_ORDER;
        assert_eq!(estimate(&[2.0, 2.0], c).error, c.spread.floor * 2.0);
    }

    /// A synthetic solver: level k has F12 = seq[k]; `bad` levels are not
    /// converged; it has no level beyond `cap` levels.
    struct Synthetic {
        seq: Vec<f64>,
        first: usize,
        levels: Vec<(u32, f64)>,
        bad: Vec<usize>,
        cap: usize,
    }

    impl Synthetic {
        fn new(seq: &[f64], first: usize, bad: &[usize], cap: usize) -> Self {
            Synthetic { seq: seq.to_vec(), first, levels: Vec::new(), bad: bad.to_vec(), cap }
        }
        fn push(&mut self) {
            let k = self.levels.len();
            self.levels.push((k as u32, self.seq[k]));
        }
    }

    impl LevelSolver for Synthetic {
        type Level = (u32, f64);
        fn start(&mut self, max_level: u32) -> Result<()> {
            for _ in 0..=self.first.min(max_level as usize) {
                self.push();
            }
            Ok(())
        }
        fn refine(&mut self, _last: bool) -> Result<bool> {
            if self.levels.len() >= self.cap {
                return Ok(false);
            }
            self.push();
            Ok(true)
        }
        fn levels(&self) -> &[(u32, f64)] {
            &self.levels
        }
        fn level(&self, l: &(u32, f64)) -> u32 {
            l.0
        }
        fn samples(&self, l: &(u32, f64)) -> Samples {
            Samples { f12: l.1, ..Samples::default() }
        }
        fn issues(&self, l: &(u32, f64)) -> Vec<String> {
            if self.bad.contains(&(l.0 as usize)) { vec![format!("level {} capped", l.0)] } else { Vec::new() }
        }
        fn priors(&self) -> Priors {
            Priors::SECOND_ORDER
        }
    }

    fn plan(max_level: u32, tol: f64) -> Plan {
        Plan { max_level, tol, scale: ForceScale::EachForce, min_levels: 1 }
    }

    #[test]
    fn the_executor_stops_at_the_tolerance_or_the_cap() {
        // geometric, ratio 3: relative errors of the finest level 1e-1/3^k
        // (the priors' floor, 5e-5 per level, carried through the
        // extrapolation: 1e-4, so the tolerance is above it)
        let seq = sequence(1.0, 0.1, &[3.0; 8]);
        let mut s = Synthetic::new(&seq, 3, &[], 9);
        let out = run(&mut s, &plan(8, 3e-4)).unwrap();
        assert_eq!(out.termination, Termination::ToleranceReached);
        assert!(out.force_error <= 3e-4 && covers(&out.estimates.f12, 1.0), "{out:?}");
        let stopped = s.levels.len();
        assert!((4..9).contains(&stopped), "stopped after {stopped} levels");
        // one level fewer does not meet it
        let mut fewer = Synthetic::new(&seq[..stopped - 1], 3, &[], stopped - 1);
        assert_eq!(run(&mut fewer, &plan(8, 3e-4)).unwrap().termination, Termination::MaxRefinements);
        // the cap
        let mut s = Synthetic::new(&seq, 3, &[], 9);
        let out = run(&mut s, &plan(3, 1e-12)).unwrap();
        assert_eq!((out.termination, s.levels.len()), (Termination::MaxRefinements, 4));
        // the first job is capped by max_level
        let mut s = Synthetic::new(&seq, 3, &[], 9);
        run(&mut s, &plan(1, 1e-12)).unwrap();
        assert_eq!(s.levels.len(), 2);
    }

    #[test]
    fn an_unconverged_level_is_left_out_and_a_final_one_is_the_verdict() {
        let seq = sequence(1.0, 0.1, &[3.0; 6]);
        // level 1 unconverged: the estimate uses levels 2.. only
        let mut s = Synthetic::new(&seq, 3, &[1], 7);
        let out = run(&mut s, &plan(6, 1e-12)).unwrap();
        assert_eq!(out.termination, Termination::MaxRefinements);
        assert!(covers(&out.estimates.f12, 1.0));
        // the finest level unconverged: its value alone, no error, and the verdict says why
        let mut s = Synthetic::new(&seq, 3, &[3], 4);
        let out = run(&mut s, &plan(6, 1e-3)).unwrap();
        assert!(out.estimates.f12.error.is_infinite());
        assert_eq!(out.termination, Termination::NotConverged { level: 3, issues: vec!["level 3 capped".into()] });
    }

    #[test]
    fn the_force_scale_sets_what_the_tolerance_is_relative_to() {
        let e = |value: f64, error: f64| Estimate { value, error, last: value, method: Method::LastLevel, ratio: 4.0, ratio_measured: false };
        let est = Estimates { f12: e(0.1, 1e-3), f13: Some(e(5.0, 1e-3)), f23: None, pressure: None, energy: None, volume: None };
        assert!((est.force_error(ForceScale::EachForce) - 1e-2).abs() < 1e-15);
        // every pair on its own: F12's 1e-2 is what the tolerance sees
        assert!((est.force_error(ForceScale::EachPair) - 1e-2).abs() < 1e-15);
        // a pair force below the floor (1% of the largest) is held to the floor
        let dry = Estimates { f12: e(1e-4, 1e-4), ..est };
        assert!((est.force_error(ForceScale::EachPair) - 1e-2).abs() < 1e-15);
        assert!((dry.pair_errors(ForceScale::EachPair)[0] - 2e-3).abs() < 1e-15, "{:?}", dry.pair_errors(ForceScale::EachPair));
        let bars = est.error_bars(ForceScale::EachPair);
        assert_eq!((bars.f13, bars.f23, bars.pressure), (Some(2e-4), None, None));
    }
}
