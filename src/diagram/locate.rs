//! Locating one point of a stability line along one family of solutions, as a
//! continuation tool does, and saying how well it is known.
//!
//! A family is followed in one control x (the volume of a trimer at fixed
//! s12, the gap of a bridge at fixed V, ...) from stable point to stable
//! point until the solver's verdict changes; the sweep's bisection leaves a
//! bracket (last stable x, first decayed x) around the change. Two kinds of
//! line point are located from the stable points before it:
//!
//! - a **fold** (snap-in, pop-out, the bridge's rupture): the lowest
//!   eigenvalue lambda of the constrained Hessian goes through zero where the
//!   stable branch meets the unstable one. Generically lambda ~ a sqrt(|x_c -
//!   x|) there; more precisely x is a smooth function of lambda with an
//!   extremum at the fold, x = x_c + a lambda^2 + b lambda^3 + ...:
//!   [`fold`] fits three such models through the last stable points
//!   ([`extrapolate_fold`]; their spread is the uncertainty) and checks the
//!   result against the bisection bracket;
//! - a fold whose bracket ends in a **converged unstable solution** of the
//!   same family (the probe's lowest eigenvalue negative, index >= 1: the
//!   verdict changed because the eigenvalue went through zero, not because
//!   the solver lost the branch): [`fold_through`] interpolates the zero of
//!   the signed eigenvalue through that far point. Next to a fold the
//!   unstable point lies on the branch's unstable side, at the same control
//!   as stable ones, and x(lambda) is smooth through lambda = 0, so x is
//!   interpolated in lambda: the parabola through the last two stable points
//!   and the far one is the estimate, the straight line through the last
//!   stable and the far one and the stable points' own extrapolation
//!   ([`extrapolate_fold`]) its rivals, the largest difference to them the
//!   uncertainty. Whether the eigenvalue crosses zero at a fold (the zero at
//!   or beyond the far point) or along a branch that goes on (between the
//!   two) the interpolation does not assume. An estimate outside the
//!   bracket extended by its own width past the far end, or an uncertainty
//!   of half the bracket or more (the fits disagree), gives the bracket's
//!   midpoint with half its width ([`Method::BisectionExtrapolationDisagrees`]);
//! - a **zero of a shape descriptor** (burst: h -> 0, de-coalescence: d ->
//!   0): [`zero`] extrapolates the descriptor itself the same way. The
//!   sweep's bracket there is where the descriptor crossed the solver's
//!   threshold (not zero), so it only bounds the zero from the stable side.
//!
//! Every result is a [`Location`]: the value, an absolute uncertainty and the
//! [`Method`] that gave it. Rules, in order:
//! - extrapolation needs at least two stable points with the quantity > 0
//!   whose line (or parabola) reaches zero ahead of the last point, in the
//!   direction of the walk; with two points only, its uncertainty is half the
//!   extrapolated distance from the last point (no second estimate to compare);
//!   for a descriptor with three points whose parabola reaches no zero ahead,
//!   the line's zero with the whole extrapolated distance (the fits disagree);
//! - a fold with a bracket: when the extrapolated value lies in the
//!   bracket, the intersection of its interval (value +- uncertainty) with
//!   the bracket (midpoint and half width), if narrower than the bracket;
//!   otherwise the bracket's midpoint with half its width (method
//!   [`Method::Bisection`], or [`Method::BisectionExtrapolationDisagrees`]
//!   when the extrapolation fell outside the bracket);
//! - a descriptor zero: the extrapolated value when it lies beyond the last
//!   stable point; otherwise the bracket's midpoint as for a fold.
//!
//! A family whose sweep ended because the solver failed (no converged
//! surface, warm or cold) is not a line point by itself: evolver's Newton
//! also aborts far from any fold (a bad step, a mesh too coarse). But next to
//! a fold the fixed-volume Hessian becomes singular, and a Newton that aborts
//! there is the fold announcing itself. [`fold_at_failure`] reads the failure
//! as the fold's far side when the eigenvalue trend says the fold is there:
//! - at least [`TREND_POINTS`] stable points with lambda > 0, the last of
//!   them the bracket's stable end, lambda strictly falling over them;
//! - lambda fallen to at most [`FALLEN`] of its largest value along the
//!   family (the fold is near, not a far forecast with a wide error bar);
//! - the eigenvalue extrapolation ([`extrapolate_fold`]) reaching into the
//!   bracket: value - uncertainty (towards the last stable point) no farther
//!   than the failed point.
//!
//! The fold is then the bracket's midpoint with half its width as the
//! uncertainty ([`Method::FoldBracketedBySolverFailure`]): what is known is
//! that the branch was stable at one end and the solver lost it at the other,
//! and the trend puts the fold between. Otherwise the family stays a solver
//! failure, with the rule that failed as the reason.
//!
//! A **cusp** (two folds of one family meeting, [`cusp`]) is located across
//! families, from families on both sides of it. Near a cusp the family's
//! equilibria are those of the normal form x^3 + a x + b = 0 (x the soft
//! mode's amplitude, a and b smooth functions of the two controls), and the
//! lowest eigenvalue is a smooth positive factor times 3 x^2 + a. Along a
//! family walked in one control (V at fixed s12) the eigenvalue's minimum is
//! therefore zero while the family crosses the wedge a < 0 of two folds
//! (the walk ends in its fold), and a positive number, to leading order
//! linear in the other control's distance from the cusp, once it passes
//! the cusp (a > 0: no fold). So:
//! - each family past the cusp gives its eigenvalue's interior minimum
//!   ([`minimum`]: the parabola through the discrete minimum and its
//!   neighbours; a family whose eigenvalue is still falling at its last
//!   point, or rising from its first, gives none);
//! - those minima, walked towards the families with a fold, are
//!   extrapolated to zero as a descriptor is ([`extrapolate_zero`]: with
//!   two minima the line through them, uncertainty half the distance
//!   extrapolated; with three, the parabola, uncertainty its difference to
//!   the line), plus the minima's own uncertainty over the line's slope;
//! - the result must lie in the bracket between the last family (in the
//!   other control) ending in a fold and the first without one, and is
//!   intersected with it as a fold is with its bisection bracket; with one
//!   minimum only, or outside the bracket, the bracket's midpoint (methods
//!   [`Method::Bisection`], [`Method::BisectionExtrapolationDisagrees`]);
//! - the cusp's control (V*) is where the minima's controls, extended
//!   linearly in the other control, reach the cusp (with one minimum: the
//!   midpoint of the last fold and that minimum's control), uncertain by
//!   the line's slope times the cusp's other uncertainty plus the minima's.

use serde::{Deserialize, Serialize};

/// How a line point was located.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The lowest eigenvalue squared extrapolated to zero (a fold), inside the
    /// bisection bracket when there is one.
    EigenvalueExtrapolation,
    /// The signed lowest eigenvalue interpolated to zero between the last
    /// stable points and the bracket's failed end, a converged unstable
    /// solution (index >= 1) of the same family ([`fold_through`]).
    EigenvalueInterpolation,
    /// A shape descriptor (d or h) extrapolated to zero.
    DescriptorExtrapolation,
    /// The midpoint of the bisection bracket (last stable, first decayed).
    Bisection,
    /// The midpoint of the bracket; the extrapolation fell outside it (the
    /// family is not near its fold's square-root regime, or the verdict is
    /// not a fold).
    BisectionExtrapolationDisagrees,
    /// The extremum of a conjugate quantity along the family (P along a
    /// volume family: the fold of the pressure ensemble), from the parabola
    /// through the first discrete extremum and its two neighbours.
    ParabolaExtremum,
    /// A fold between the last stable point and the point where the solver
    /// failed, read so because the lowest eigenvalue was falling towards zero
    /// and its extrapolation reaches into that bracket ([`fold_at_failure`]):
    /// the bracket's midpoint, half its width the uncertainty.
    FoldBracketedBySolverFailure,
    /// The other control's value at a line point located in the family's own
    /// control, interpolated linearly between the two stable points nearest
    /// to it (P at a volume-plane burst, for the pressure plane).
    Interpolation,
    /// A cusp: the minimum over the family's control of the lowest
    /// eigenvalue, on the families past the cusp (no fold), extrapolated
    /// across families to zero ([`cusp`]), inside the bracket between the
    /// last family with a fold and the first without.
    EigenvalueMinimumExtrapolation,
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = serde_json::to_value(self).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default();
        f.write_str(&s)
    }
}

/// A located point of a line in the family's control.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Location {
    pub value: f64,
    /// Absolute uncertainty of `value`.
    pub uncertainty: f64,
    pub method: Method,
}

/// The bisection bracket: the last stable value and the first decayed one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bracket {
    pub stable: f64,
    pub failed: f64,
}

impl Bracket {
    fn contains(&self, x: f64) -> bool {
        let (lo, hi) = if self.stable <= self.failed { (self.stable, self.failed) } else { (self.failed, self.stable) };
        (lo..=hi).contains(&x)
    }

    fn midpoint(&self) -> Location {
        Location { value: 0.5 * (self.stable + self.failed), uncertainty: 0.5 * (self.failed - self.stable).abs(), method: Method::Bisection }
    }
}

/// An extrapolated zero and its spread.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub uncertainty: f64,
}

/// Where y(x) reaches zero ahead of the last of `pts` (x, y), walking in the
/// direction the x values go: a straight line through the last two points
/// and a parabola through the last three (the estimate; the straight line's
/// difference to it is the uncertainty). With two points only, the line,
/// uncertain by half the distance extrapolated; with three whose parabola
/// reaches no zero ahead (it turns away first: the two fits disagree on
/// whether there is a zero near at all), the line, uncertain by the whole
/// distance extrapolated. Points with y <= 0 or non-finite
/// are skipped (they are not on the stable side). None when fewer than two
/// points remain or no zero lies ahead.
pub fn extrapolate_zero(pts: &[(f64, f64)]) -> Option<Estimate> {
    let p: Vec<(f64, f64)> = pts.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite() && *y > 0.0).collect();
    if p.len() < 2 {
        return None;
    }
    let n = p.len();
    let (x1, y1) = p[n - 2];
    let (x2, y2) = p[n - 1];
    if x1 == x2 {
        return None;
    }
    let dir = (x2 - x1).signum();
    let ahead = |x: f64| (x - x2) * dir >= 0.0;
    // straight line through the last two
    let slope = (y2 - y1) / (x2 - x1);
    let linear = (slope != 0.0).then(|| x2 - y2 / slope).filter(|x| ahead(*x));
    // parabola through the last three: the zero ahead nearest the last point
    let quadratic = (n >= 3).then(|| p[n - 3]).and_then(|(x0, y0)| {
        if x0 == x1 || x0 == x2 {
            return None;
        }
        // Newton form: y = y2 + b (x - x2) + c (x - x2)(x - x1)
        let d01 = (y1 - y0) / (x1 - x0);
        let c = (slope - d01) / (x2 - x0);
        // in t = x - x2: y2 + b t + c t (t + x2 - x1) = c t^2 + (b + c (x2 - x1)) t + y2
        let (a2, a1, a0) = (c, slope + c * (x2 - x1), y2);
        let roots: Vec<f64> = if a2.abs() < 1e-14 * (a1.abs() + a0.abs()) {
            if a1 == 0.0 { vec![] } else { vec![-a0 / a1] }
        } else {
            let disc = a1 * a1 - 4.0 * a2 * a0;
            if disc < 0.0 {
                vec![]
            } else {
                // numerically stable pair of roots
                let q = -0.5 * (a1 + a1.signum() * disc.sqrt());
                let mut r = Vec::new();
                if q != 0.0 {
                    r.push(a0 / q);
                    r.push(q / a2);
                }
                r
            }
        };
        roots.into_iter().map(|t| x2 + t).filter(|x| ahead(*x)).min_by(|a, b| (a - x2).abs().total_cmp(&(b - x2).abs()))
    });
    match (quadratic, linear) {
        (Some(q), Some(l)) => Some(Estimate { value: q, uncertainty: (q - l).abs().max(1e-12 * (q.abs() + 1.0)) }),
        (Some(q), None) => Some(Estimate { value: q, uncertainty: (q - x2).abs() }),
        // the parabola through three points reaches no zero ahead (it turns
        // away from zero first): the line's zero is doubtful by its whole reach
        (None, Some(l)) if n >= 3 => Some(Estimate { value: l, uncertainty: (l - x2).abs() }),
        (None, Some(l)) => Some(Estimate { value: l, uncertainty: 0.5 * (l - x2).abs() }),
        (None, None) => None,
    }
}

/// Where the fold indicator lambda reaches zero ahead of the last of `pts`
/// (x, lambda). Along the family the state is a smooth function of lambda
/// and x has its extremum at the fold, so x(lambda) = x_c + a lambda^2 + b
/// lambda^3 + c lambda^4 + ... (lambda ~ sqrt(|x_c - x|) to leading order;
/// lambda^2 is not smooth in x when b != 0). Three models are fitted: x_c +
/// a lambda^2 through the last two points, and x_c + a lambda^2 + b lambda^3
/// and x_c + a lambda^2 + c lambda^4 through the last three. The estimate is
/// the lambda^4 model (on the exact bridge's rupture fold the most accurate,
/// 5-10x better than the others from the same points); the uncertainty is
/// [`SAFETY`] times its largest difference to the other two, which bounds
/// its error on the bridge's rupture (by 5x and more) and on toy families
/// with a strong lambda^3 term (by 1.3x at lambda = 2 sqrt(e) (1 + 1.5
/// sqrt(e)), e = V - V_c up to 0.05).
pub const SAFETY: f64 = 2.0;

/// [`extrapolate_fold`]'s estimate.
pub fn extrapolate_fold(pts: &[(f64, f64)]) -> Option<Estimate> {
    let p: Vec<(f64, f64)> = pts.iter().copied().filter(|(x, l)| x.is_finite() && l.is_finite() && *l > 0.0).collect();
    if p.len() < 2 {
        return None;
    }
    let n = p.len();
    let (x1, l1) = p[n - 2];
    let (x2, l2) = p[n - 1];
    if x1 == x2 || l1 == l2 {
        return None;
    }
    let dir = (x2 - x1).signum();
    let ahead = |x: f64| x.is_finite() && (x - x2) * dir >= 0.0;
    let a = (x2 - x1) / (l2 * l2 - l1 * l1);
    let two = Some(x2 - a * l2 * l2).filter(|x| ahead(*x));
    // x = x_c + a l^2 + b l^k through the last three points (Cramer's rule)
    let three = |k: i32| -> Option<f64> {
        let rows = [p.get(n.checked_sub(3)?).copied()?, p[n - 2], p[n - 1]];
        let m: Vec<[f64; 3]> = rows.iter().map(|&(_, l)| [1.0, l * l, l.powi(k)]).collect();
        let det3 = |m: &[[f64; 3]]| m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        let d = det3(&m);
        if d == 0.0 || !d.is_finite() {
            return None;
        }
        let mut mc = m.clone();
        for (r, &(x, _)) in mc.iter_mut().zip(&rows) {
            r[0] = x;
        }
        Some(det3(&mc) / d).filter(|x| ahead(*x))
    };
    let (even, odd) = (three(4), three(3));
    let value = even.or(odd).or(two)?;
    let others: Vec<f64> = [even, odd, two].into_iter().flatten().collect();
    let uncertainty = if others.len() == 1 {
        // one model only: half the distance extrapolated
        0.5 * (value - x2).abs()
    } else {
        SAFETY * others.iter().map(|o| (o - value).abs()).fold(0.0, f64::max).max(1e-12 * (value.abs() + 1.0))
    };
    Some(Estimate { value, uncertainty })
}

/// The fold of a family from its stable points (x, lowest eigenvalue), in
/// walking order, and the bisection bracket when the sweep found one.
pub fn fold(points: &[(f64, f64)], bracket: Option<Bracket>) -> Option<Location> {
    combine(extrapolate_fold(points), bracket, Method::EigenvalueExtrapolation, true)
}

/// The fold of a family from its stable points (x, lowest eigenvalue > 0),
/// in walking order, the last of them the bracket's stable end, and the
/// bracket's failed end `far` (x, lowest eigenvalue < 0), a converged
/// unstable solution of the family; the module docs give the rules. None
/// when `far`'s eigenvalue is not negative or no stable point has a
/// positive one (the caller keeps its other rules).
pub fn fold_through(points: &[(f64, f64)], far: (f64, f64)) -> Option<Location> {
    let p: Vec<(f64, f64)> = points.iter().copied().filter(|(x, l)| x.is_finite() && l.is_finite() && *l > 0.0).collect();
    let (xf, lf) = far;
    if !(xf.is_finite() && lf.is_finite() && lf < 0.0) {
        return None;
    }
    let &(x2, l2) = p.last()?;
    let width = (xf - x2).abs();
    if width == 0.0 {
        return None;
    }
    let mid = Location { method: Method::BisectionExtrapolationDisagrees, ..Bracket { stable: x2, failed: xf }.midpoint() };
    // x(lambda) at lambda = 0: the line through (l2, x2), (lf, xf) ...
    let linear = x2 + (xf - x2) * l2 / (l2 - lf);
    // ... and the parabola through the stable point before them too (Lagrange at 0)
    let quadratic = (p.len() >= 2).then(|| p[p.len() - 2]).filter(|&(_, l1)| l1 != l2).map(|(x1, l1)| {
        x1 * (l2 * lf) / ((l1 - l2) * (l1 - lf)) + x2 * (l1 * lf) / ((l2 - l1) * (l2 - lf)) + xf * (l1 * l2) / ((lf - l1) * (lf - l2))
    });
    let Some(value) = quadratic else {
        // one stable point: no rival to the line; the bracket
        return Some(mid);
    };
    let rivals = [Some(linear), extrapolate_fold(&p).map(|e| e.value)];
    let uncertainty = rivals.iter().flatten().map(|r| (r - value).abs()).fold(1e-12 * (value.abs() + 1.0), f64::max);
    let dir = (xf - x2).signum();
    let inside = (value - x2) * dir >= 0.0 && (value - xf) * dir <= width;
    if !value.is_finite() || !inside || uncertainty >= 0.5 * width {
        return Some(mid);
    }
    Some(Location { value, uncertainty, method: Method::EigenvalueInterpolation })
}

/// Where a shape descriptor (x, d or h) of the stable points reaches zero.
pub fn zero(points: &[(f64, f64)], bracket: Option<Bracket>) -> Option<Location> {
    combine(extrapolate_zero(points), bracket, Method::DescriptorExtrapolation, false)
}

/// The first extremum of y along the walk of `points` (x, y) (in walking
/// order): the first interior point after which y turns back against its
/// initial trend, refined by the parabola through it and its two
/// neighbours. Returns (x at the vertex, y at the vertex located): the
/// uncertainty of y is the parabola's correction |y* - y_k| over the discrete
/// extremum (at least 1e-12 |y|), so a flat, well-sampled extremum is known
/// well and a sharp one only as well as the sampling. None when y is
/// monotonic over the points (no extremum reached) or turns at the first
/// step (no trend to turn against).
/// The parabola y = y1 + b (x - x1) + c (x - x1)^2 through three points
/// (x0, y0), (x1, y1), (x2, y2): (b, c, x0 - x1, x2 - x1); None when two
/// share their x.
fn parabola(p: [(f64, f64); 3]) -> Option<(f64, f64, f64, f64)> {
    let [(x0, y0), (x1, y1), (x2, y2)] = p;
    let (d0, d2) = (x0 - x1, x2 - x1);
    let det = d0 * d2 * (d2 - d0);
    if det == 0.0 {
        return None;
    }
    let c = ((y2 - y1) * d0 - (y0 - y1) * d2) / det;
    let b = ((y0 - y1) * d2 * d2 - (y2 - y1) * d0 * d0) / det;
    Some((b, c, d0, d2))
}

pub fn extremum(points: &[(f64, f64)]) -> Option<(f64, Location)> {
    if points.len() < 3 {
        return None;
    }
    let step = points[1].1 - points[0].1;
    if step == 0.0 || !step.is_finite() {
        return None;
    }
    let trend = step.signum();
    let k = (1..points.len() - 1).find(|&k| (points[k + 1].1 - points[k].1) * trend < 0.0)?;
    let (x1, y1) = points[k];
    let (b, c, d0, d2) = parabola([points[k - 1], points[k], points[k + 1]])?;
    let (x, y) = if c != 0.0 {
        let dx = (-b / (2.0 * c)).clamp(d0.min(d2), d0.max(d2));
        (x1 + dx, y1 + b * dx + c * dx * dx)
    } else {
        (x1, y1)
    };
    let uncertainty = (y - y1).abs().max(1e-12 * y.abs());
    Some((x, Location { value: y, uncertainty, method: Method::ParabolaExtremum }))
}

/// Stable points (lambda > 0) a solver failure needs before it is read as a
/// fold: three, so that lambda has fallen twice in a row.
pub const TREND_POINTS: usize = 3;

/// The last stable lambda must be at most this fraction of the family's
/// largest for a solver failure to be read as a fold.
pub const FALLEN: f64 = 0.5;

/// The fold of a family whose sweep ended in a solver failure, from its
/// stable points (x, lowest eigenvalue) in walking order and the bracket
/// (last stable, failed); the module docs give the rules. `Err` says which
/// rule kept the failure a solver failure.
pub fn fold_at_failure(points: &[(f64, f64)], bracket: Bracket) -> std::result::Result<Location, String> {
    let p = trend(points, bracket, "an eigenvalue", "the lowest eigenvalue", "no fold near")?;
    let Some(e) = extrapolate_fold(&p) else {
        return Err("the eigenvalue extrapolation finds no fold ahead".into());
    };
    let dir = (bracket.failed - bracket.stable).signum();
    let nearest = (e.value - bracket.stable) * dir - e.uncertainty;
    if nearest > (bracket.failed - bracket.stable).abs() {
        return Err(format!("the eigenvalue extrapolation puts the fold at {:.5} +- {:.5}, beyond the failed point {}", e.value, e.uncertainty, bracket.failed));
    }
    Ok(Location { method: Method::FoldBracketedBySolverFailure, ..bracket.midpoint() })
}

/// The stable points (x, y > 0) of a walk that ended in a solver failure
/// bracketed by `bracket`, when y's trend says the walk was running into
/// y = 0 there: at least [`TREND_POINTS`] of them, the last the bracket's
/// stable end, y strictly falling over the last [`TREND_POINTS`] and fallen
/// to at most [`FALLEN`] of its largest. `Err` names the rule that failed
/// (`what`: the points' name, `quantity`: y's, `far`: what a slow fall says).
fn trend(points: &[(f64, f64)], bracket: Bracket, what: &str, quantity: &str, far: &str) -> std::result::Result<Vec<(f64, f64)>, String> {
    let p: Vec<(f64, f64)> = points.iter().copied().filter(|(x, l)| x.is_finite() && l.is_finite() && *l > 0.0).collect();
    if p.len() < TREND_POINTS {
        return Err(format!("{} stable point(s) with {what} > 0, {TREND_POINTS} needed for a trend", p.len()));
    }
    let width = (bracket.failed - bracket.stable).abs();
    let (x_last, l_last) = p[p.len() - 1];
    if width == 0.0 || !width.is_finite() || (x_last - bracket.stable).abs() > 1e-9 * (1.0 + x_last.abs()) {
        return Err(format!("the last stable point with {what} (x = {x_last}) is not the bracket's stable end ({})", bracket.stable));
    }
    let tail = &p[p.len() - TREND_POINTS..];
    if tail.windows(2).any(|w| w[1].1 >= w[0].1) {
        let ls: Vec<String> = tail.iter().map(|(_, l)| format!("{l:.4}")).collect();
        return Err(format!("{quantity} is not falling over the last {TREND_POINTS} stable points ({})", ls.join(", ")));
    }
    let max = p.iter().map(|(_, l)| *l).fold(0.0, f64::max);
    if l_last > FALLEN * max {
        return Err(format!("{quantity} fell only to {l_last:.4} of the family's {max:.4} (more than {FALLEN} of it: {far})"));
    }
    Ok(p)
}

/// A descriptor zero (de-coalescence: d -> 0) of a walk that ended in a
/// solver failure bracketed by `bracket`, from its stable points (x, d) in
/// walking order: read so when d's trend says the walk was running into d =
/// 0 (the rules of [`fold_at_failure`]'s trend, for d) and [`zero`]
/// extrapolates d to zero beyond the stable end. The second value is the
/// extrapolation's reach: the distance from the last stable point over the
/// spacing of the last two (the solver lost the branch before d reached
/// zero, so the zero is only extrapolated; [`extrapolate_zero`]'s
/// uncertainty grows with that distance, and the reach is stated beside it).
/// `Err` says which rule kept the failure a failure.
pub fn zero_at_failure(points: &[(f64, f64)], bracket: Bracket) -> std::result::Result<(Location, f64), String> {
    let p = trend(points, bracket, "d", "d", "the neck is not closing")?;
    match zero(&p, Some(bracket)) {
        Some(l) if l.method == Method::DescriptorExtrapolation => {
            let n = p.len();
            let reach = (l.value - p[n - 1].0).abs() / (p[n - 1].0 - p[n - 2].0).abs();
            Ok((l, reach))
        }
        _ => Err("d extrapolates to no zero beyond the last stable point".into()),
    }
}

/// The interior minimum of y along a walk `points` (x, y) (in walking
/// order): (x at the minimum, y there). The estimate is the vertex of the
/// parabola through the discrete minimum and its two neighbours; its
/// uncertainty (each of x and y) the difference to the vertex of the
/// parabola through the next triple towards the larger of the neighbours
/// (a measure of the cubic term), and at least the vertex's correction over
/// the discrete minimum in y, a quarter of the sampling step in x when
/// there is no second triple. None when the minimum is at either end of
/// the walk (y still falling at its last point, or rising from its first:
/// the minimum is outside the walk) or fewer than three points are finite.
pub fn minimum(points: &[(f64, f64)]) -> Option<(Estimate, Estimate)> {
    let p: Vec<(f64, f64)> = points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
    if p.len() < 3 {
        return None;
    }
    let k = (0..p.len()).min_by(|&i, &j| p[i].1.total_cmp(&p[j].1))?;
    if k == 0 || k == p.len() - 1 {
        return None;
    }
    let vertex = |i: usize| -> Option<(f64, f64)> {
        let (x1, y1) = p[i];
        let (b, c, _, _) = parabola([p[i - 1], p[i], p[i + 1]])?;
        if c <= 0.0 {
            return None;
        }
        let dx = -b / (2.0 * c);
        Some((x1 + dx, y1 + b * dx + c * dx * dx))
    };
    let (x, y) = vertex(k)?;
    let toward = if p[k + 1].1 >= p[k - 1].1 { k + 1 } else { k - 1 };
    let other = (toward >= 1 && toward + 1 < p.len()).then(|| vertex(toward)).flatten();
    let step = 0.5 * (p[k + 1].0 - p[k - 1].0).abs();
    let floor_y = (y - p[k].1).abs().max(1e-12 * y.abs());
    let (ux, uy) = match other {
        Some((x2, y2)) => ((x2 - x).abs().max(1e-12 * (x.abs() + 1.0)), (y2 - y).abs().max(floor_y)),
        None => (0.25 * step, floor_y),
    };
    Some((Estimate { value: x, uncertainty: ux }, Estimate { value: y, uncertainty: uy }))
}

/// A located cusp: the other control (s12) and the family's control (V) at
/// it, and the eigenvalue minima it was extrapolated from, (s12, x at the
/// minimum, lowest eigenvalue there), in s12 order.
#[derive(Clone, Debug, PartialEq)]
pub struct Cusp {
    pub other: Location,
    pub control: Location,
    pub minima: Vec<(f64, Estimate, Estimate)>,
    /// The families (by their other control) past the cusp that gave no
    /// minimum, with why.
    pub skipped: Vec<(f64, String)>,
}

/// The cusp from the families ending in a fold, `folds` (other control,
/// the fold's control), and the families that ended without one, `unfolded`
/// (other control, their stable points (control, lowest eigenvalue) in
/// walking order); the module docs give the rules. `Err` says why there is
/// no cusp.
pub fn cusp(folds: &[(f64, f64)], unfolded: &[(f64, Vec<(f64, f64)>)]) -> std::result::Result<Cusp, String> {
    let Some(&(s_fold, c_fold)) = folds.iter().filter(|f| f.0.is_finite()).max_by(|a, b| a.0.total_cmp(&b.0)) else {
        return Err("no family ends in a fold (the cusp lies past the last one)".into());
    };
    let mut past: Vec<&(f64, Vec<(f64, f64)>)> = unfolded.iter().filter(|(s, _)| *s > s_fold).collect();
    past.sort_by(|a, b| a.0.total_cmp(&b.0));
    let Some(first) = past.first() else {
        return Err(format!("no family without a fold past the last fold's (s12 = {s_fold:.4})"));
    };
    let bracket = Bracket { stable: first.0, failed: s_fold };
    let mut minima = Vec::new();
    let mut skipped = Vec::new();
    for (s, pts) in &past {
        let pos: Vec<(f64, f64)> = pts.iter().copied().filter(|(_, l)| *l > 0.0).collect();
        match minimum(&pos) {
            Some((x, y)) => minima.push((*s, x, y)),
            None => skipped.push((*s, format!("no interior minimum of the lowest eigenvalue over its {} stable points", pos.len()))),
        }
    }
    // walked towards the folds: decreasing s12
    let walk: Vec<(f64, f64)> = minima.iter().rev().map(|(s, _, y)| (*s, y.value)).collect();
    let mid = bracket.midpoint();
    let other = match (minima.len() >= 2).then(|| extrapolate_zero(&walk)).flatten() {
        Some(e) => {
            // the minima's own uncertainty, over the slope of the nearest two
            let ((s0, y0), (s1, y1)) = ((minima[0].0, minima[0].2), (minima[1].0, minima[1].2));
            let slope = (y1.value - y0.value) / (s1 - s0);
            let u = e.uncertainty + y0.uncertainty.max(y1.uncertainty) / slope.abs();
            combine(Some(Estimate { value: e.value, uncertainty: u }), Some(bracket), Method::EigenvalueMinimumExtrapolation, true).unwrap_or(mid)
        }
        None => mid,
    };
    let control = match minima.as_slice() {
        [] => return Err(format!("no family past the last fold (s12 = {s_fold:.4}) has an interior minimum of its lowest eigenvalue: {}", skipped.iter().map(|(s, w)| format!("s12 = {s:.4}: {w}")).collect::<Vec<_>>().join("; "))),
        [(s, x, _)] => {
            let v = c_fold + (x.value - c_fold) * (other.value - s_fold) / (s - s_fold);
            let u = 0.5 * (x.value - c_fold).abs() + x.uncertainty;
            Location { value: v, uncertainty: u, method: other.method }
        }
        [(s0, x0, _), (s1, x1, _), ..] => {
            let slope = (x1.value - x0.value) / (s1 - s0);
            let v = x0.value + slope * (other.value - s0);
            Location { value: v, uncertainty: slope.abs() * other.uncertainty + x0.uncertainty.max(x1.uncertainty), method: other.method }
        }
    };
    Ok(Cusp { other, control, minima, skipped })
}

fn combine(est: Option<Estimate>, bracket: Option<Bracket>, method: Method, inside: bool) -> Option<Location> {
    let extrapolated = est.map(|e| Location { value: e.value, uncertainty: e.uncertainty, method });
    let Some(b) = bracket else { return extrapolated };
    let mid = b.midpoint();
    let Some(e) = extrapolated else { return Some(mid) };
    let fits = if inside { b.contains(e.value) } else { (e.value - b.stable) * (b.failed - b.stable) >= 0.0 };
    if !fits {
        return Some(Location { method: Method::BisectionExtrapolationDisagrees, ..mid });
    }
    if inside {
        // the fold is in the bracket: intersect the two intervals
        let (blo, bhi) = if b.stable <= b.failed { (b.stable, b.failed) } else { (b.failed, b.stable) };
        let (lo, hi) = ((e.value - e.uncertainty).max(blo), (e.value + e.uncertainty).min(bhi));
        if hi - lo >= bhi - blo {
            return Some(mid);
        }
        return Some(Location { value: 0.5 * (lo + hi), uncertainty: 0.5 * (hi - lo), method });
    }
    Some(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_root_fold_is_found_from_two_and_three_points() {
        // lambda = a sqrt(Vc - V), walking down in V towards Vc = 0.0937
        let (a, vc) = (2.5, 0.0937);
        let pts: Vec<(f64, f64)> = [0.2, 0.15, 0.12, 0.1].iter().map(|&v| (v, a * f64::sqrt(v - vc))).collect();
        let l = fold(&pts, None).unwrap();
        assert!((l.value - vc).abs() < 1e-12 && l.uncertainty < 1e-9, "{l:?}");
        assert_eq!(l.method, Method::EigenvalueExtrapolation);
        let l2 = fold(&pts[..2], None).unwrap();
        assert!((l2.value - vc).abs() < 1e-12, "two points of an exact sqrt law: {l2:?}");
    }

    #[test]
    fn a_fold_outside_its_bracket_falls_back_to_bisection() {
        let pts = [(0.2, 1.0), (0.15, 0.8), (0.12, 0.7)];
        let b = Bracket { stable: 0.12, failed: 0.115 };
        let l = fold(&pts, Some(b)).unwrap();
        assert_eq!(l.method, Method::BisectionExtrapolationDisagrees);
        assert!((l.value - 0.1175).abs() < 1e-15 && (l.uncertainty - 0.0025).abs() < 1e-15);
        // no usable points: the bracket alone
        assert_eq!(fold(&[], Some(b)).unwrap().method, Method::Bisection);
        assert!(fold(&[], None).is_none());
        // eigenvalue growing towards the decay: no zero ahead
        assert!(fold(&[(0.2, 0.5), (0.15, 0.6)], None).is_none());
    }

    /// P(V) = -8 + 30 (V - 0.1)^2 walked down from V = 0.2 in steps of
    /// 0.02: the first minimum is that of the parabola, exactly; a cubic
    /// term moves the vertex by what the claimed uncertainty covers.
    #[test]
    fn the_first_extremum_is_the_parabola_vertex() {
        let walk: Vec<f64> = (0..8).map(|i| 0.2 - 0.02 * i as f64).collect();
        let p = |v: f64| -8.0 + 30.0 * (v - 0.1) * (v - 0.1);
        let pts: Vec<(f64, f64)> = walk.iter().map(|&v| (v, p(v))).collect();
        let (x, l) = extremum(&pts).unwrap();
        assert!((x - 0.1).abs() < 1e-12 && (l.value + 8.0).abs() < 1e-12, "{x} {l:?}");
        assert_eq!(l.method, Method::ParabolaExtremum);
        // off the grid, with a cubic term: the true minimum within the claim
        let q = |v: f64| -8.0 + 30.0 * (v - 0.093) * (v - 0.093) + 200.0 * (v - 0.093).powi(3);
        let pts: Vec<(f64, f64)> = walk.iter().map(|&v| (v, q(v))).collect();
        let (_, l) = extremum(&pts).unwrap();
        let truth = (0..100_001).map(|i| q(0.06 + 0.06 * i as f64 / 1e5)).fold(f64::INFINITY, f64::min);
        assert!((l.value - truth).abs() <= l.uncertainty && l.uncertainty < 3e-3, "{l:?} vs {truth}");
        // monotonic: no extremum; a turn at the first step: no trend
        assert!(extremum(&pts[..3]).is_none());
        assert!(extremum(&[(0.2, 1.0), (0.18, 0.5), (0.16, 0.6)]).is_some());
        assert!(extremum(&[(0.2, 1.0), (0.18, 1.0), (0.16, 0.6)]).is_none());
    }

    /// lambda = 60 sqrt(V - 0.151) walked down from 0.2 (the s12 = 0.15
    /// family's shape: 16.7, 14.1, 8.4, 3.5 at level 1), stable to 0.1525,
    /// the solver failing at 0.150: the fold is the bracket, half its width
    /// the uncertainty, and the true fold (0.151) lies in it. Each rule that
    /// keeps a failure a failure is exercised on its own.
    #[test]
    fn a_solver_failure_next_to_a_falling_eigenvalue_brackets_the_fold() {
        let vc = 0.151;
        let lam = |v: f64| 60.0 * f64::sqrt(v - vc);
        let walk = [0.2, 0.18, 0.16, 0.1525];
        let pts: Vec<(f64, f64)> = walk.iter().map(|&v| (v, lam(v))).collect();
        let b = Bracket { stable: 0.1525, failed: 0.15 };
        let l = fold_at_failure(&pts, b).unwrap();
        assert_eq!(l.method, Method::FoldBracketedBySolverFailure);
        assert!((l.value - 0.15125).abs() < 1e-15 && (l.uncertainty - 0.00125).abs() < 1e-15, "{l:?}");
        assert!((l.value - vc).abs() <= l.uncertainty);
        // the real s12 = 0.15 family (level 1): read as a fold too
        let real = [(0.2, 16.656774078928326), (0.18, 14.062166144942404), (0.16, 8.44480022310739), (0.1525, 3.4558374273967187)];
        assert_eq!(fold_at_failure(&real, b).unwrap().method, Method::FoldBracketedBySolverFailure);
        // two points only: no trend
        assert!(fold_at_failure(&pts[2..], b).unwrap_err().contains("needed for a trend"));
        // the eigenvalue rising again (the s12 = 0.1 family before its burst): a failure
        let flat = [(0.16, 26.8), (0.14, 26.6), (0.12, 25.5), (0.1, 26.0)];
        assert!(fold_at_failure(&flat, Bracket { stable: 0.1, failed: 0.0975 }).unwrap_err().contains("not falling"));
        // falling, but barely (26.8 -> 23.9): no fold near
        let slow = [(0.14, 26.6), (0.12, 25.5), (0.1, 23.9)];
        assert!(fold_at_failure(&slow, Bracket { stable: 0.1, failed: 0.0975 }).unwrap_err().contains("no fold near"));
        // falling steeply but the fold forecast far beyond the failure: a
        // solver failure long before the fold (lambda = 60 sqrt(V - 0.05))
        let far: Vec<(f64, f64)> = [0.2, 0.18, 0.16, 0.14].iter().map(|&v| (v, 60.0 * f64::sqrt(v - 0.05) - 15.0)).collect();
        let e = fold_at_failure(&far, Bracket { stable: 0.14, failed: 0.1375 }).unwrap_err();
        assert!(e.contains("beyond the failed point"), "{e}");
        // a bracket not adjacent to the trend's last point
        assert!(fold_at_failure(&pts, Bracket { stable: 0.155, failed: 0.15 }).unwrap_err().contains("not the bracket's stable end"));
    }

    /// A family of the cusp normal form x^3 + a x + b = 0, with
    /// a = 4 (s - 0.22) - (V - 0.26), b = (V - 0.26) - 0.8 (s - 0.22) (the
    /// cusp at (V, s) = (0.26, 0.22)) and lowest eigenvalue
    /// 10 (1 + 2 V) (3 x^2 + a), walked at fixed s down in V from `top` in
    /// steps of 0.02 to `bottom`: the branch followed by Newton in
    /// substeps of 1e-4, ending at its fold (the eigenvalue through zero).
    /// Returns the grid points (V, lambda) and the fold's V, if any.
    fn normal_form_family(s: f64, top: f64, bottom: f64) -> (Vec<(f64, f64)>, Option<f64>) {
        let a = |v: f64| 4.0 * (s - 0.22) - (v - 0.26);
        let b = |v: f64| (v - 0.26) - 0.8 * (s - 0.22);
        let lam = |v: f64, x: f64| 10.0 * (1.0 + 2.0 * v) * (3.0 * x * x + a(v));
        let newton = |v: f64, mut x: f64| {
            for _ in 0..50 {
                x -= (x * x * x + a(v) * x + b(v)) / (3.0 * x * x + a(v));
            }
            x
        };
        // the branch of large V (b > 0): the leftmost root
        let mut x = newton(top, -1.0);
        let (mut pts, n) = (Vec::new(), 100_000);
        for i in 0..=n {
            let v = top - (top - bottom) * i as f64 / n as f64;
            x = newton(v, x);
            let l = lam(v, x);
            if l <= 0.0 || l.is_nan() {
                return (pts, Some(v));
            }
            if i % (n / (((top - bottom) / 0.02).round() as usize)) == 0 {
                pts.push((v, l));
            }
        }
        (pts, None)
    }

    /// Families at s = 0.15, 0.2 (folds) and 0.25, 0.3 (past the cusp, on
    /// the diagram's cusp-band grids 0.40 -> 0.24 and 0.46 -> 0.30): the
    /// cusp located from the eigenvalue minima lies within its claimed
    /// uncertainty of the true (0.26, 0.22), and the claim is a few
    /// hundredths; with one family past the cusp it is the bracket.
    #[test]
    fn a_cusp_is_where_the_minimum_of_the_lowest_eigenvalue_reaches_zero() {
        let fold_at = |s: f64, top: f64| {
            let (pts, v) = normal_form_family(s, top, 0.04);
            assert!(pts.len() >= 2, "{pts:?}");
            (s, v.expect("a family below the cusp folds"))
        };
        let folds = [fold_at(0.15, 0.2), fold_at(0.2, 0.28)];
        let past: Vec<(f64, Vec<(f64, f64)>)> = [(0.25, 0.40), (0.3, 0.46)]
            .iter()
            .map(|&(s, top)| {
                let (pts, v) = normal_form_family(s, top, top - 0.16);
                assert!(v.is_none(), "no fold past the cusp (s = {s})");
                (s, pts)
            })
            .collect();
        let c = cusp(&folds, &past).unwrap();
        assert_eq!(c.other.method, Method::EigenvalueMinimumExtrapolation, "{c:?}");
        assert_eq!(c.minima.len(), 2);
        assert!((c.other.value - 0.22).abs() <= c.other.uncertainty && c.other.uncertainty < 0.02, "{c:?}");
        assert!((c.control.value - 0.26).abs() <= c.control.uncertainty && c.control.uncertainty < 0.03, "{c:?}");
        // the minima: positive, growing away from the cusp
        assert!(c.minima[0].2.value > 0.0 && c.minima[1].2.value > c.minima[0].2.value);
        // one family past the cusp: the bracket between it and the last fold
        let one = cusp(&folds, &past[..1]).unwrap();
        assert_eq!(one.other.method, Method::Bisection);
        assert!((one.other.value - 0.225).abs() < 1e-12 && (one.other.uncertainty - 0.025).abs() < 1e-12);
        assert!((one.control.value - 0.26).abs() <= one.control.uncertainty, "{one:?}");
        // a band that misses the minimum (still falling at its end): skipped, said so
        let (high, _) = normal_form_family(0.25, 0.46, 0.38);
        let e = cusp(&folds, &[(0.25, high)]).unwrap_err();
        assert!(e.contains("no interior minimum"), "{e}");
        // no fold, or nothing past it: no cusp
        assert!(cusp(&[], &past).unwrap_err().contains("no family ends in a fold"));
        assert!(cusp(&folds, &[]).unwrap_err().contains("no family without a fold"));
    }

    /// The parabola vertex of a sampled minimum, and its claim covering a
    /// cubic term; a minimum at the walk's end is none.
    #[test]
    fn the_minimum_of_a_sampled_curve_is_its_parabola_vertex() {
        let walk: Vec<f64> = (0..9).map(|i| 0.4 - 0.02 * i as f64).collect();
        let pts: Vec<(f64, f64)> = walk.iter().map(|&v| (v, 2.0 + 300.0 * (v - 0.313).powi(2))).collect();
        let (x, y) = minimum(&pts).unwrap();
        assert!((x.value - 0.313).abs() < 1e-12 && (y.value - 2.0).abs() < 1e-12, "{x:?} {y:?}");
        let cubic: Vec<(f64, f64)> = walk.iter().map(|&v| (v, 2.0 + 300.0 * (v - 0.313).powi(2) + 3000.0 * (v - 0.313).powi(3))).collect();
        let (x, y) = minimum(&cubic).unwrap();
        // the true minimum of 2 + 300 e^2 + 3000 e^3: e = 0 (the other root is a maximum)
        assert!((x.value - 0.313).abs() <= x.uncertainty && (y.value - 2.0).abs() <= y.uncertainty, "{x:?} {y:?}");
        assert!(minimum(&pts[..4]).is_none(), "still falling at the end");
        assert!(minimum(&pts[6..]).is_none(), "rising from the start");
    }

    /// A fold x(l) = 0.144 - 4.6e-5 l^2 + 3e-7 l^3 (the dimer window's top
    /// in shape: lowest eigenvalue 18 at x = 0.13), walked up on the grid
    /// 0.13, 0.135, 0.14 and bisected to (0.1425, 0.14375), where the
    /// solver converged on the unstable branch (l < 0): the zero of l
    /// interpolated through that point is the true fold within its claim,
    /// the claim far below half the bracket; the stable points alone give
    /// it less well. The same with the eigenvalue crossing zero along a
    /// branch that goes on (l = 4000 (0.1431 - x) + 2e5 (0.1431 - x)^2,
    /// no fold): the crossing inside the bracket, within its claim.
    #[test]
    fn a_fold_is_interpolated_through_its_unstable_far_side() {
        let xc = 0.144;
        let x_of = |l: f64| xc - 4.6e-5 * l * l + 3e-7 * l.powi(3);
        // l on a branch at x: bisection in l (stable: l > 0, unstable: l < 0)
        let l_at = |x: f64, stable: bool| {
            let (mut a, mut b) = if stable { (0.0, 40.0) } else { (-40.0, 0.0) };
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                // x(l) rises towards l = 0 from either side
                if (x_of(m) < x) == stable { b = m } else { a = m }
            }
            0.5 * (a + b)
        };
        let pts: Vec<(f64, f64)> = [0.13, 0.135, 0.14, 0.1425].iter().map(|&x| (x, l_at(x, true))).collect();
        assert!((pts[0].1 - 18.0).abs() < 2.0 && pts[3].1 > 3.0, "{pts:?}");
        let far = (0.14375, l_at(0.14375, false));
        assert!(far.1 < 0.0 && (x_of(far.1) - 0.14375).abs() < 1e-12, "{far:?}");
        let l = fold_through(&pts, far).unwrap();
        assert_eq!(l.method, Method::EigenvalueInterpolation);
        assert!((l.value - xc).abs() <= l.uncertainty && l.uncertainty < 0.5 * 0.00125, "{l:?}");
        // the bracket's midpoint, the old answer, misses the fold by more than its half width
        let mid = Bracket { stable: 0.1425, failed: 0.14375 }.midpoint();
        assert!((mid.value - xc).abs() > mid.uncertainty, "{mid:?}");
        // a crossing without a fold
        let xs = 0.1431;
        let lam = |x: f64| 4000.0 * (xs - x) + 2e5 * (xs - x).powi(2);
        let pts: Vec<(f64, f64)> = [0.13, 0.135, 0.14, 0.1425].iter().map(|&x| (x, lam(x))).collect();
        let l = fold_through(&pts, (0.14375, lam(0.14375))).unwrap();
        assert_eq!(l.method, Method::EigenvalueInterpolation);
        assert!((l.value - xs).abs() <= l.uncertainty && l.uncertainty < 0.5 * 0.00125, "{l:?}");
        // the fits disagreeing by half the bracket or more: the bracket
        let wild = [(0.13, 18.0), (0.135, 2.0), (0.1425, 1.9)];
        let l = fold_through(&wild, (0.14375, -40.0)).unwrap();
        assert_eq!(l.method, Method::BisectionExtrapolationDisagrees);
        assert!((l.value - 0.143125).abs() < 1e-15 && (l.uncertainty - 0.000625).abs() < 1e-15, "{l:?}");
        // one stable point: no rival to the line, the bracket
        assert_eq!(fold_through(&pts[3..], (0.14375, -0.5)).unwrap().method, Method::BisectionExtrapolationDisagrees);
        // a far end that is not unstable: nothing to interpolate through
        assert!(fold_through(&pts, (0.14375, 0.5)).is_none() && fold_through(&[], (0.14375, -0.5)).is_none());
    }

    /// d = 3 (V - 0.121) walked down from 0.135 (stable to 0.12875, the
    /// solver failing at 0.1275): read as a zero of d beyond the failure,
    /// with the reach stated; a parabola that turns away from zero makes
    /// the line's zero uncertain by its whole distance.
    #[test]
    fn a_solver_failure_with_d_running_to_zero_is_a_descriptor_zero() {
        let b = Bracket { stable: 0.12875, failed: 0.1275 };
        let pts: Vec<(f64, f64)> = [0.1425, 0.14, 0.135, 0.13, 0.12875].iter().map(|&v| (v, 3.0 * (v - 0.121))).collect();
        let (l, reach) = zero_at_failure(&pts, b).unwrap();
        assert_eq!(l.method, Method::DescriptorExtrapolation);
        assert!((l.value - 0.121).abs() < 1e-12 && (reach - 6.2).abs() < 1e-9, "{l:?} {reach}");
        // convex d, as the dimer's (its parabola through the last three has no zero)
        let conv: Vec<(f64, f64)> = [(0.1425, 0.1041), (0.14, 0.0775), (0.135, 0.0473), (0.13, 0.0276), (0.12875, 0.0237)].to_vec();
        let (l, _) = zero_at_failure(&conv, b).unwrap();
        let line = 0.12875 - 0.0237 / ((0.0276 - 0.0237) / 0.00125);
        assert!((l.value - line).abs() < 1e-12 && (l.uncertainty - (0.12875 - line)).abs() < 1e-12, "{l:?}");
        // d not falling, or barely: a failure still
        assert!(zero_at_failure(&[(0.135, 0.02), (0.13, 0.03), (0.12875, 0.025)], b).unwrap_err().contains("not falling"));
        assert!(zero_at_failure(&[(0.135, 0.03), (0.13, 0.029), (0.12875, 0.028)], b).unwrap_err().contains("neck is not closing"));
        assert!(zero_at_failure(&conv[3..], b).unwrap_err().contains("needed for a trend"));
    }

    #[test]
    fn a_descriptor_zero_may_lie_beyond_the_threshold_bracket() {
        // h = 2 (V - 0.09) + 30 (V - 0.09)^2; the solver stops at h < 0.02
        let h = |v: f64| 2.0 * (v - 0.09) + 30.0 * (v - 0.09) * (v - 0.09);
        let pts: Vec<(f64, f64)> = [0.14, 0.12, 0.1].iter().map(|&v| (v, h(v))).collect();
        let l = zero(&pts, Some(Bracket { stable: 0.1, failed: 0.098 })).unwrap();
        assert_eq!(l.method, Method::DescriptorExtrapolation);
        assert!((l.value - 0.09).abs() < 1e-12, "{l:?}");
    }
}
