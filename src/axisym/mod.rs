//! Exact axisymmetric engine: the pendular bridge between two equal spheres as a
//! 1-D Young-Laplace problem (issue #3). Owner: axisym work.
//!
//! # Geometry and conventions
//! Beads of radius R = 1 centred at x = -c and x = +c on the x axis, c = 1 + s/2
//! (the placement of [`Scene::two_beads`]). The liquid surface is a surface of
//! revolution about the x axis, symmetric about the mid-plane x = 0. Its meridian
//! (x, r(x)) has tangent angle `psi` measured from the +x axis (dr/dx = tan psi);
//! the outward normal of the liquid (pointing into the vapour) is (-sin psi, cos psi).
//! The Laplace pressure is P = p_l - p_v = gamma * (k1 + k2) with the curvatures
//! taken as the divergence of that outward normal:
//! k1 = -dpsi/dl (meridian), k2 = cos(psi)/r (parallel), so a concave (waisted)
//! bridge has P < 0 and a sphere of radius a has P = 2/a.
//!
//! The filling angle `beta` is the half angle of the wetted cap seen from the bead
//! centre, from the line of centres: the contact circle of the right bead is at
//! x_c = c - cos(beta), r_c = sin(beta). Young's condition (angle between the liquid
//! normal and the sphere normal equal to theta0) reads psi_c = pi/2 - beta - theta0.
//!
//! # Method
//! For given (beta, P) the profile is shot from the contact line inwards with x as the
//! independent variable, over the fixed interval [0, x_c], with a hand-written
//! Dormand-Prince 5(4) integrator at relative tolerance [`RTOL`]; the forward
//! sensitivities with respect to P and beta are integrated alongside. The mid-plane
//! condition psi(0) = 0 fixes P(beta) (inner safeguarded Newton); along this one-
//! parameter family (fixed s, theta0) the volume V(beta) has a single minimum at
//! the fold, where the stable (large neck, dV/dbeta > 0) and unstable (small neck,
//! dV/dbeta < 0) branches meet. Volume or pressure control is an outer safeguarded
//! Newton on beta with the exact family derivative. Rupture (largest gap at given
//! V) is the gap at which the minimum of V(beta) equals V.
//!
//! Forces (gamma = 1, attractive positive): at the neck F = 2 pi r_n - pi r_n^2 P;
//! at the contact line F = 2 pi r_c cos(psi_c) - pi r_c^2 P (line tension pulling
//! towards the neck, plus the pressure on the wetted cap, whose projected area is
//! pi r_c^2). Both are the same first integral r cos(psi) - P r^2/2 of the
//! Young-Laplace equation, so their agreement measures the integration error.
//! Energy E = A_lv - cos(theta0) A_wetted with A_wetted = 2 * 2 pi (1 - cos beta).
//! The volume excludes the two spherical caps inside the beads.

pub mod bridges;

use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};
use std::time::Instant;

use crate::error::{Result, TrimerError};
use crate::scene::{Control, Morphology, Scene};
use crate::solution::{EngineKind, Provenance, Solution, Termination};
use crate::solution::details::{AxisymBridgeDetails, Details};

/// Which of the two bridge solutions at given (s, V) to return.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Branch {
    /// The large-neck branch (stable in volume control).
    #[default]
    Stable,
    /// The small-neck branch.
    Unstable,
}

impl std::fmt::Display for Branch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Branch::Stable => "stable",
            Branch::Unstable => "unstable",
        })
    }
}

/// Relative tolerance of the profile integration.
pub(crate) const RTOL: f64 = 1e-12;
/// Relative error quoted for forces of this engine (the integration tolerance
/// propagated to the forces, checked by the neck/contact agreement).
pub const FORCE_ERROR: f64 = 1e-10;
/// Largest filling angle this engine follows (the contact line stays on the
/// near hemisphere of each bead).
pub(crate) const BETA_MAX: f64 = FRAC_PI_2;

// ---------------------------------------------------------------------------
// Dormand-Prince 5(4)
// ---------------------------------------------------------------------------

const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// error coefficients: b(5th) - b*(4th)
const E1: f64 = 35.0 / 384.0 - 5179.0 / 57600.0;
const E3: f64 = 500.0 / 1113.0 - 7571.0 / 16695.0;
const E4: f64 = 125.0 / 192.0 - 393.0 / 640.0;
const E5: f64 = -2187.0 / 6784.0 + 92097.0 / 339200.0;
const E6: f64 = 11.0 / 84.0 - 187.0 / 2100.0;
const E7: f64 = -1.0 / 40.0;

/// Why an integration stopped early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Runaway {
    /// The profile turned up (psi -> +pi/2 or r -> 0): the pressure is too high.
    High,
    /// The profile turned down (psi -> -pi/2): the pressure is too low.
    Low,
}

/// A right-hand side f(t, y, dy) for [`dp45`]: writes y' into dy, or returns
/// false where it is singular.
pub(crate) type Rhs<'a, const N: usize> = dyn Fn(f64, &[f64; N], &mut [f64; N]) -> bool + 'a;

/// Integrates y' = f(t, y) from t = 0 to t = t_end with DP5(4); error control on
/// the first `nc` components with absolute scales `atol`. `f` returns `None`
/// where the right-hand side is singular; the runaway direction is then decided
/// by `runaway(y)`. `observe` sees every accepted (t, y).
// the integrator's controls are independent numbers; a struct would only rename them
#[allow(clippy::too_many_arguments)]
pub(crate) fn dp45<const N: usize>(
    f: &Rhs<'_, N>,
    y0: [f64; N],
    t_end: f64,
    nc: usize,
    atol: &[f64],
    rtol: f64,
    h_max: f64,
    runaway: &dyn Fn(&[f64; N]) -> Runaway,
    observe: &mut dyn FnMut(f64, &[f64; N]),
) -> std::result::Result<[f64; N], Runaway> {
    let mut y = y0;
    let mut t = 0.0;
    let mut h = (t_end / 16.0).min(h_max);
    let mut k1 = [0.0; N];
    if !f(t, &y, &mut k1) {
        return Err(runaway(&y));
    }
    let mut k2 = [0.0; N];
    let mut k3 = [0.0; N];
    let mut k4 = [0.0; N];
    let mut k5 = [0.0; N];
    let mut k6 = [0.0; N];
    let mut k7 = [0.0; N];
    let mut tmp = [0.0; N];
    let mut ynew = [0.0; N];
    observe(t, &y);
    let mut steps = 0usize;
    while t < t_end {
        steps += 1;
        STEPS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if steps > 20_000 {
            return Err(runaway(&y));
        }
        let last = t + h >= t_end * (1.0 - 1e-14);
        if last {
            h = t_end - t;
        }
        let ok = (|| {
            for i in 0..N {
                tmp[i] = y[i] + h * A21 * k1[i];
            }
            if !f(t + h / 5.0, &tmp, &mut k2) {
                return false;
            }
            for i in 0..N {
                tmp[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
            }
            if !f(t + 0.3 * h, &tmp, &mut k3) {
                return false;
            }
            for i in 0..N {
                tmp[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
            }
            if !f(t + 0.8 * h, &tmp, &mut k4) {
                return false;
            }
            for i in 0..N {
                tmp[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
            }
            if !f(t + 8.0 / 9.0 * h, &tmp, &mut k5) {
                return false;
            }
            for i in 0..N {
                tmp[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
            }
            if !f(t + h, &tmp, &mut k6) {
                return false;
            }
            for i in 0..N {
                ynew[i] = y[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]);
            }
            f(t + h, &ynew, &mut k7)
        })();
        if !ok {
            // singular inside the trial step: shrink, or give up if already tiny
            if h < 1e-14 * t_end.max(1e-300) {
                return Err(runaway(&y));
            }
            h *= 0.25;
            continue;
        }
        let mut err = 0.0;
        for i in 0..nc {
            let e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let sc = atol[i] + rtol * y[i].abs().max(ynew[i].abs());
            err += (e / sc) * (e / sc);
        }
        let err = (err / nc as f64).sqrt();
        if err <= 1.0 {
            t = if last { t_end } else { t + h };
            y = ynew;
            k1 = k7;
            observe(t, &y);
            let fac = if err == 0.0 { 5.0 } else { (0.9 * err.powf(-0.2)).clamp(0.2, 5.0) };
            h = (h * fac).min(h_max);
        } else {
            h *= (0.9 * err.powf(-0.2)).clamp(0.1, 0.9);
            if h < 1e-15 * t_end {
                return Err(runaway(&y));
            }
        }
    }
    Ok(y)
}

// ---------------------------------------------------------------------------
// One shot from the contact line to the mid-plane
// ---------------------------------------------------------------------------

/// Bead geometry of a symmetric bridge: gap and contact angle.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Geom {
    /// Half distance of the centres, c = 1 + s/2.
    pub(crate) c: f64,
    pub(crate) theta: f64,
}

impl Geom {
    fn new(gap: f64, theta: f64) -> Geom {
        Geom { c: 1.0 + gap / 2.0, theta }
    }
    fn x_contact(&self, beta: f64) -> f64 {
        self.c - beta.cos()
    }
    fn psi_contact(&self, beta: f64) -> f64 {
        FRAC_PI_2 - beta - self.theta
    }
}

/// The profile shot at (beta, P): values at the mid-plane and the half-bridge
/// integrals, with their derivatives with respect to P and beta.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Shot {
    pub(crate) beta: f64,
    pub(crate) pressure: f64,
    /// r, psi, V_profile (half, including the cap), A_lv (half) at x = 0.
    pub(crate) end: [f64; 4],
    pub(crate) d_p: [f64; 4],
    pub(crate) d_beta: [f64; 4],
    /// Smallest (x - c)^2 + r^2 - 1 met along the meridian after the contact:
    /// negative when the liquid surface cuts into the bead (unphysical).
    pub(crate) clearance: f64,
    /// True when psi takes both signs inside the half meridian: r has an
    /// interior extremum (an unduloid with necks beside a central bulge), which
    /// is not a pendular bridge.
    pub(crate) wavy: bool,
}

const NS: usize = 12;
/// Residual of the mid-plane condition psi(0) = 0 accepted by the root finders
/// (the integration noise of psi is of order RTOL).
const PSI_TOL: f64 = 1e-12;
/// Relative accuracy to which a target volume, pressure or neck radius is met.
const TARGET_RTOL: f64 = 1e-12;

fn rhs(p: f64, y: &[f64; NS], dy: &mut [f64; NS]) -> bool {
    let r = y[0];
    let psi = y[1];
    let (sn, cs) = psi.sin_cos();
    if r.is_nan() || r <= 1e-9 || cs.is_nan() || cs <= 1e-3 {
        return false;
    }
    let sec = 1.0 / cs;
    let sec2 = sec * sec;
    let tn = sn * sec;
    dy[0] = -tn;
    dy[1] = -1.0 / r + p * sec;
    dy[2] = PI * r * r;
    dy[3] = 2.0 * PI * r * sec;
    let j01 = -sec2;
    let j10 = 1.0 / (r * r);
    let j11 = p * sn * sec2;
    let j20 = 2.0 * PI * r;
    let j30 = 2.0 * PI * sec;
    let j31 = 2.0 * PI * r * sn * sec2;
    // the independent variable runs inwards (t = x_c - x): all of the above carry that sign
    for (k, src) in [(4usize, sec), (8usize, 0.0)] {
        let zr = y[k];
        let zp = y[k + 1];
        dy[k] = j01 * zp;
        dy[k + 1] = j10 * zr + j11 * zp + src;
        dy[k + 2] = j20 * zr;
        dy[k + 3] = j30 * zr + j31 * zp;
    }
    true
}

fn shoot_observed(g: &Geom, beta: f64, p: f64, h_max: f64, observe: &mut dyn FnMut(f64, &[f64; NS])) -> std::result::Result<Shot, Runaway> {
    let (sb, cb) = beta.sin_cos();
    let psi0 = g.psi_contact(beta);
    let xc = g.x_contact(beta);
    let mut y0 = [0.0; NS];
    y0[0] = sb;
    y0[1] = psi0;
    y0[8] = cb;
    y0[9] = -1.0;
    let f = |_t: f64, y: &[f64; NS], dy: &mut [f64; NS]| rhs(p, y, dy);
    let atol = [RTOL * sb, RTOL, RTOL * sb * sb * xc.max(1e-300), RTOL * sb * xc.max(1e-300)];
    let run = |y: &[f64; NS]| if y[1] > 0.0 { Runaway::High } else { Runaway::Low };
    let mut clearance = f64::INFINITY;
    let (mut psi_min, mut psi_max) = (0.0f64, 0.0f64);
    let c = g.c;
    let mut watch = |t: f64, y: &[f64; NS]| {
        if t > 0.0 {
            let x = xc - t;
            clearance = clearance.min((x - c) * (x - c) + y[0] * y[0] - 1.0);
            if t < xc {
                psi_min = psi_min.min(y[1]);
                psi_max = psi_max.max(y[1]);
            }
        }
        observe(t, y);
    };
    let y = dp45(&f, y0, xc, 4, &atol, RTOL, h_max, &run, &mut watch)?;
    let mut fend = [0.0; NS];
    if !rhs(p, &y, &mut fend) {
        return Err(run(&y));
    }
    // the interval length x_c depends on beta: d x_c / d beta = sin(beta)
    let mut d_beta = [0.0; 4];
    for i in 0..4 {
        d_beta[i] = y[8 + i] + fend[i] * sb;
    }
    Ok(Shot { beta, pressure: p, end: [y[0], y[1], y[2], y[3]], d_p: [y[4], y[5], y[6], y[7]], d_beta, clearance, wavy: psi_min < -1e-9 && psi_max > 1e-9 })
}

/// Number of profile integrations done by this process (for the benchmarks).
pub(crate) static SHOTS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
/// Number of integration steps (accepted and rejected) done by this process.
pub(crate) static STEPS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

fn shoot(g: &Geom, beta: f64, p: f64) -> std::result::Result<Shot, Runaway> {
    SHOTS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    shoot_observed(g, beta, p, f64::INFINITY, &mut |_, _| {})
}

/// Toroidal (circular meridian) estimate of P at filling angle beta.
fn toroidal_pressure(g: &Geom, beta: f64) -> f64 {
    let xc = g.x_contact(beta).max(1e-12);
    let psi = g.psi_contact(beta);
    let rc = beta.sin();
    if psi.abs() < 1e-6 {
        return 1.0 / rc;
    }
    let rho = xc / psi.sin(); // signed radius of the meridian circle
    let rn = rc - rho * (1.0 - psi.cos());
    if rn > 0.0 { 1.0 / rn - 1.0 / rho } else { -1.0 / rho }
}

// ---------------------------------------------------------------------------
// The family at fixed (s, theta0), parametrised by the neck radius
// ---------------------------------------------------------------------------

/// One equilibrium of the family at fixed (s, theta0): the solved shot plus the
/// derivatives of beta, P and V along the family with respect to the neck
/// radius r_n. The neck radius (not the filling angle, which folds back near the
/// rupture) is the monotone parameter of the family: the stable branch is where
/// dV/dr_n > 0, the unstable one where dV/dr_n < 0, and the fold (rupture) is
/// dV/dr_n = 0.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FamilyPoint {
    pub(crate) shot: Shot,
    pub(crate) volume: f64,
    pub(crate) dbeta_drn: f64,
    pub(crate) dp_drn: f64,
    pub(crate) dv_drn: f64,
}

impl FamilyPoint {
    fn rn(&self) -> f64 {
        self.shot.end[0]
    }
}

fn cap_volume(beta: f64) -> f64 {
    let h = 1.0 - beta.cos();
    PI * h * h * (3.0 - h) / 3.0
}

fn bridge_volume(s: &Shot) -> (f64, f64, f64) {
    let sb = s.beta.sin();
    (2.0 * (s.end[2] - cap_volume(s.beta)), 2.0 * (s.d_beta[2] - PI * sb * sb * sb), 2.0 * s.d_p[2])
}

fn family_from_shot(shot: Shot) -> Option<FamilyPoint> {
    // the neck stays off the axis, and the meniscus must not cut into the bead
    if shot.end[0].is_nan() || shot.end[0] <= 0.0 || shot.clearance < -1e-10 || shot.wavy {
        return None;
    }
    let (gb, gp, rb, rp) = (shot.d_beta[1], shot.d_p[1], shot.d_beta[0], shot.d_p[0]);
    let det = gb * rp - gp * rb;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let dbeta = -gp / det;
    let dp = gb / det;
    let (volume, vb, vp) = bridge_volume(&shot);
    Some(FamilyPoint { shot, volume, dbeta_drn: dbeta, dp_drn: dp, dv_drn: vb * dbeta + vp * dp })
}

/// Solves psi(0) = 0 for P at fixed beta: the root where d psi(0)/dP > 0,
/// which is the large-neck sheet of the family (safeguarded Newton with
/// bracketing). At a fixed filling angle the residual psi(0; P) has a maximum;
/// beyond the fold in beta it stays negative and there is no root (fails fast).
fn solve_p(g: &Geom, beta: f64, p_guess: f64) -> std::result::Result<Shot, Runaway> {
    let mut lo = f64::NEG_INFINITY; // left of the root: residual < 0 and rising
    let mut hi = f64::INFINITY; // right of the root
    let mut lo_val: Option<(f64, f64)> = None; // (residual, slope) at lo
    let mut hi_val: Option<(f64, f64)> = None; // at hi, when beyond the maximum
    let scale = p_guess.abs().max(1.0);
    let mut step = 0.25 * scale;
    let mut p = p_guess;
    for _ in 0..60 {
        let mut newton = f64::NAN;
        match shoot(g, beta, p) {
            Ok(s) => {
                let (res, slope) = (s.end[1], s.d_p[1]);
                if slope > 0.0 {
                    if res.abs() < PSI_TOL {
                        return Ok(s);
                    }
                    if res < 0.0 {
                        lo = lo.max(p);
                        lo_val = Some((res, slope));
                    } else {
                        hi = hi.min(p);
                        hi_val = None;
                    }
                    newton = p - res / slope;
                    if (newton - p).abs() <= 1e-14 * p.abs().max(1.0) {
                        return Ok(s);
                    }
                } else {
                    // beyond the maximum of the residual: the root is at smaller P
                    hi = hi.min(p);
                    hi_val = (res < 0.0).then_some((res, slope));
                }
            }
            Err(Runaway::High) => {
                hi = hi.min(p);
                hi_val = None;
            }
            Err(Runaway::Low) => {
                lo = lo.max(p);
                lo_val = None;
            }
        }
        // the maximum of the residual bracketed: if a parabola through both
        // slopes puts it clearly below zero, there is no root at this beta
        if let (Some((rl, sl)), Some((rh, sh))) = (lo_val, hi_val)
            && hi > lo
        {
            let c = (sh - sl) / (hi - lo);
            if c < 0.0 {
                let a = rl - sl * sl / (2.0 * c);
                let b = rh - sh * sh / (2.0 * c);
                if a.max(b) + 2.0 * (a - b).abs() < -1e-9 {
                    break;
                }
            }
        }
        if hi - lo <= 1e-13 * p.abs().max(1.0) {
            break;
        }
        p = if newton.is_finite() && newton > lo && newton < hi {
            newton
        } else if lo.is_finite() && hi.is_finite() {
            0.5 * (lo + hi)
        } else if lo.is_finite() {
            step *= 2.0;
            lo + step
        } else {
            step *= 2.0;
            hi - step
        };
        if !p.is_finite() || p.abs() > 1e9 {
            break;
        }
    }
    Err(Runaway::Low)
}

/// Damped Newton in (beta, P) on psi(0) = 0 and one more equation, given as
/// (residual, d/dbeta, d/dP, tolerance) of a shot.
fn newton2(g: &Geom, beta0: f64, p0: f64, max_iter: usize, second: &dyn Fn(&Shot) -> (f64, f64, f64, f64)) -> Option<Shot> {
    let (mut beta, mut p) = (beta0, p0);
    let mut cur = shoot(g, beta, p).ok()?;
    for _ in 0..max_iter {
        let r1 = cur.end[1];
        let (r2, b2, p2, tol2) = second(&cur);
        if r1.abs() < PSI_TOL && r2.abs() <= tol2 {
            return Some(cur);
        }
        let (b1, p1) = (cur.d_beta[1], cur.d_p[1]);
        let det = b1 * p2 - p1 * b2;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let mut db = -(r1 * p2 - p1 * r2) / det;
        let mut dp = -(b1 * r2 - r1 * b2) / det;
        // limit the step
        let lim = (db.abs() / 0.2).max(dp.abs() / (0.5 * (p.abs() + 1.0))).max(1.0);
        db /= lim;
        dp /= lim;
        if db.abs() < 1e-15 && dp.abs() < 1e-14 * (1.0 + p.abs()) {
            return (r1.abs() < 1e-11 && r2.abs() <= 1e3 * tol2).then_some(cur);
        }
        let mut lambda = 1.0;
        let mut next = None;
        for _ in 0..6 {
            let nb = beta + lambda * db;
            if nb > 0.0
                && nb <= BETA_MAX
                && let Ok(s) = shoot(g, nb, p + lambda * dp)
            {
                next = Some(s);
                break;
            }
            lambda *= 0.5;
        }
        cur = next?;
        beta = cur.beta;
        p = cur.pressure;
    }
    None
}

fn correct_at_neck(g: &Geom, rn: f64, beta: f64, p: f64) -> Option<FamilyPoint> {
    let tol = TARGET_RTOL * rn;
    let s = newton2(g, beta, p, 8, &|s: &Shot| (s.end[0] - rn, s.d_beta[0], s.d_p[0], tol))?;
    family_from_shot(s)
}

/// Walks the family along the neck radius by predictor-corrector continuation.
struct Walker<'a> {
    g: &'a Geom,
    known: Vec<FamilyPoint>,
}

impl<'a> Walker<'a> {
    fn new(g: &'a Geom, start: FamilyPoint) -> Self {
        Walker { g, known: vec![start] }
    }

    fn nearest(&self, rn: f64) -> FamilyPoint {
        *self.known.iter().min_by(|a, b| (a.rn() - rn).abs().total_cmp(&(b.rn() - rn).abs())).expect("walker has a point")
    }

    fn step_from(&self, from: &FamilyPoint, rn: f64) -> Option<FamilyPoint> {
        let d = rn - from.rn();
        let (db, dp) = (from.dbeta_drn * d, from.dp_drn * d);
        let beta = from.shot.beta + db;
        let p = from.shot.pressure + dp;
        if !(beta > 0.0 && beta <= BETA_MAX) {
            return None;
        }
        let fp = correct_at_neck(self.g, rn, beta, p)?;
        // reject a jump to another sheet of solutions: on a smooth family the
        // correction is second order in the step, small against the prediction
        let ps = 1.0 + from.shot.pressure.abs();
        let pred = (db * db + (dp / ps).powi(2)).sqrt() + (d / from.rn()).abs() * 1e-3;
        let corr = ((fp.shot.beta - beta).powi(2) + ((fp.shot.pressure - p) / ps).powi(2)).sqrt();
        (corr <= 0.3 * pred + 1e-9).then_some(fp)
    }

    /// The family point with neck radius `rn`, reached from the nearest known
    /// point in at most 2^12 sub-steps; `None` where the family ends.
    fn at(&mut self, rn: f64) -> Option<FamilyPoint> {
        if rn.is_nan() || rn <= 0.0 {
            return None;
        }
        let mut from = self.nearest(rn);
        if (from.rn() - rn).abs() <= 1e-15 * rn {
            return Some(from);
        }
        let mut target = rn;
        for _ in 0..64 {
            match self.step_from(&from, target) {
                Some(fp) => {
                    self.known.push(fp);
                    if target == rn {
                        return Some(fp);
                    }
                    from = fp;
                    target = rn;
                }
                None => {
                    let half = 0.5 * (from.rn() + target);
                    if (half - from.rn()).abs() < 1e-7 * from.rn() {
                        return None;
                    }
                    target = half;
                }
            }
        }
        None
    }
}

/// The controlled quantity along the family.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Target {
    Volume(f64),
    Pressure(f64),
}

impl Target {
    /// (value, derivative along the family wrt r_n, target)
    fn eval(&self, fp: &FamilyPoint) -> (f64, f64, f64) {
        match *self {
            Target::Volume(v) => (fp.volume, fp.dv_drn, v),
            Target::Pressure(p) => (fp.shot.pressure, fp.dp_drn, p),
        }
    }
    fn tol(&self) -> f64 {
        match *self {
            Target::Volume(v) => TARGET_RTOL * v,
            Target::Pressure(p) => TARGET_RTOL * p.abs().max(1.0),
        }
    }
    fn second(&self) -> impl Fn(&Shot) -> (f64, f64, f64, f64) + '_ {
        move |s: &Shot| match *self {
            Target::Volume(v) => {
                let (vol, vb, vp) = bridge_volume(s);
                (vol - v, vb, vp, TARGET_RTOL * v)
            }
            Target::Pressure(p) => (s.pressure - p, 0.0, 1.0, TARGET_RTOL * p.abs().max(1.0)),
        }
    }
}

/// Filling angle of a cylinder-minus-caps bridge of volume v (a cheap first guess).
fn beta_guess_volume(g: &Geom, v: f64) -> f64 {
    let vcyl = |b: f64| 2.0 * (PI * b.sin().powi(2) * g.x_contact(b) - cap_volume(b));
    let (mut lo, mut hi) = (1e-6, BETA_MAX);
    if vcyl(hi) < v {
        return hi;
    }
    for _ in 0..60 {
        let m = 0.5 * (lo + hi);
        if vcyl(m) < v { lo = m } else { hi = m }
    }
    (0.5 * (lo + hi) * 1.15).min(0.95 * BETA_MAX)
}

fn beta_guess_pressure(g: &Geom, p: f64) -> f64 {
    // P(beta) of the toroidal estimate increases with beta on the stable branch
    let (mut lo, mut hi) = (1e-4, 0.95 * BETA_MAX);
    for _ in 0..60 {
        let m = 0.5 * (lo + hi);
        if toroidal_pressure(g, m) < p { lo = m } else { hi = m }
    }
    0.5 * (lo + hi)
}

/// A first point of the family near filling angle `beta` (trying larger
/// filling angles if no bridge has this one).
fn first_point(g: &Geom, beta: f64) -> Option<FamilyPoint> {
    // stay above the fold of the filling angle (about 1.1 s at small angles),
    // below which no bridge has this filling angle
    let gap = 2.0 * (g.c - 1.0);
    let floor = if gap > 0.0 { (1.3 * gap + 0.02).min(1.2) } else { 0.0 };
    let mut b = (1.2 * beta).max(floor).clamp(1e-5, 0.95 * BETA_MAX);
    for _ in 0..40 {
        if let Ok(s) = solve_p(g, b, toroidal_pressure(g, b))
            && let Some(fp) = family_from_shot(s)
        {
            return Some(fp);
        }
        b = (b * 1.4).min(0.5 * (b + BETA_MAX));
    }
    None
}

fn no_solution(g: &Geom, target: Target, branch: Branch, extra: &str) -> TrimerError {
    let what = match target {
        Target::Volume(v) => format!("volume {v}"),
        Target::Pressure(p) => format!("pressure {p}"),
    };
    TrimerError::NoSolution(format!(
        "no {branch} pendular bridge with {what} at gap s = {} and theta0 = {:.4} deg{extra}",
        2.0 * (g.c - 1.0),
        g.theta.to_degrees()
    ))
}

/// Finds the equilibrium where the target quantity is reached on the requested
/// branch: Stable where d(quantity)/dr_n > 0 (large neck), Unstable where < 0.
fn solve_target(g: &Geom, target: Target, branch: Branch) -> Result<FamilyPoint> {
    let beta0 = match target {
        Target::Volume(v) => beta_guess_volume(g, v),
        Target::Pressure(p) => beta_guess_pressure(g, p),
    };
    let right_side = |dq: f64| match branch {
        Branch::Stable => dq > 0.0,
        Branch::Unstable => dq < 0.0,
    };
    // fastest path (stable branch): Newton in (beta, P) straight from the guess
    if branch == Branch::Stable {
        let p0 = match target {
            Target::Pressure(p) => p,
            Target::Volume(_) => toroidal_pressure(g, beta0),
        };
        if let Some(s) = newton2(g, beta0, p0, 8, &target.second())
            && let Some(fp) = family_from_shot(s)
        {
            let (q, dq, q0) = target.eval(&fp);
            if right_side(dq) && (q - q0).abs() <= target.tol() {
                return Ok(fp);
            }
        }
    }
    let start = first_point(g, beta0).ok_or_else(|| no_solution(g, target, branch, ": no bridge found near the first guess"))?;
    // fast path: Newton in (beta, P) from the first point
    let fast = newton2(g, start.shot.beta, start.shot.pressure, 10, &target.second());
    if let Some(s) = fast
        && let Some(fp) = family_from_shot(s)
    {
        let (q, dq, q0) = target.eval(&fp);
        if right_side(dq) && (q - q0).abs() <= target.tol() {
            return Ok(fp);
        }
    }
    // robust path: bracket the root along the neck radius
    let mut w = Walker::new(g, start);
    let found = search_neck(start.rn(), start, &mut |rn| w.at(rn), &|fp| {
        let (q, dq, _) = target.eval(fp);
        (q, dq)
    }, target.eval(&start).2, target.tol(), branch);
    let q0 = target.eval(&start).2;
    found.map_err(|ext| {
        let extra = match (ext.smallest, ext.largest) {
            (_, Some((r, q))) if q < q0 && branch == Branch::Stable => format!(
                " (the largest value on the family of pendular bridges found is {q:.6e}, at neck radius {r:.6}: more would need a filling angle beyond 90 deg, outside this engine)"
            ),
            (Some((r, _)), _) if r < 1e-6 => " (the quantity increases along the whole family down to vanishing necks: there is no unstable branch at this gap)".to_string(),
            (Some((r, q)), _) => format!(" (smallest value on the family found: {q:.6e} at neck radius {r:.6}; beyond rupture or below the pressure fold)"),
            (None, _) => " (the family ends before reaching it)".into(),
        };
        no_solution(g, target, branch, &extra)
    })
}

/// Safeguarded Newton along a family parametrised by a neck radius: finds where
/// the quantity q (with derivative dq along the family, from `value`) equals
/// `q0` on the requested branch, Stable where dq > 0 and Unstable where dq < 0.
/// `eval(rn)` gives the family point at rn, `None` where the family ends. On
/// failure returns the smallest and largest values of q met (and where).
pub(crate) fn search_neck<T: Copy>(
    start_rn: f64,
    start: T,
    eval: &mut dyn FnMut(f64) -> Option<T>,
    value: &dyn Fn(&T) -> (f64, f64),
    q0: f64,
    tol: f64,
    branch: Branch,
) -> std::result::Result<T, Extremes> {
    let right_side = |dq: f64| match branch {
        Branch::Stable => dq > 0.0,
        Branch::Unstable => dq < 0.0,
    };
    let mut lo = 0.0f64; // left of the solution
    let mut hi = f64::INFINITY; // right of the solution
    // (q, dq) at lo when lo is on the far side of the fold (dq < 0), and at hi
    let mut lo_fold: Option<(f64, f64)> = None;
    let mut hi_val: Option<(f64, f64)> = None;
    let mut rn = start_rn;
    let mut cur = Some(start);
    let mut extreme: Option<(f64, f64)> = None;
    let mut largest: Option<(f64, f64)> = None;
    for _ in 0..400 {
        let mut next = f64::NAN;
        match cur {
            Some(fp) => {
                let (q, dq) = value(&fp);
                if right_side(dq) && (q - q0).abs() <= tol {
                    return Ok(fp);
                }
                match branch {
                    Branch::Stable => {
                        if dq <= 0.0 || q < q0 {
                            lo = rn;
                            lo_fold = (dq <= 0.0 && q > q0).then_some((q, dq));
                        } else {
                            hi = rn;
                            hi_val = Some((q, dq));
                        }
                    }
                    Branch::Unstable => {
                        if dq >= 0.0 || q < q0 {
                            hi = rn;
                            hi_val = (dq >= 0.0 && q > q0).then_some((q, dq));
                        } else {
                            lo = rn;
                            lo_fold = Some((q, dq));
                        }
                    }
                }
                if right_side(dq) {
                    // Newton, kept within a factor 2 of the current neck
                    next = (rn - (q - q0) / dq).clamp(0.5 * rn, 2.0 * rn);
                }
                if extreme.is_none_or(|(_, e)| q < e) {
                    extreme = Some((rn, q));
                }
                if largest.is_none_or(|(_, e)| q > e) {
                    largest = Some((rn, q));
                }
            }
            None => {
                // the family ends here: pinch-off at small necks, the filling-angle
                // limit at large ones
                if rn < start_rn {
                    lo = rn;
                    lo_fold = None;
                } else {
                    hi = rn;
                    hi_val = None;
                }
            }
        }
        // a fold bracketed with both sides above the target: estimate the fold
        // value from a parabola in rn through the two slopes, and stop when it
        // is clearly above the target
        if let (Some((ql, dl)), Some((qh, dh))) = (lo_fold, hi_val)
            && dl < 0.0
            && dh > 0.0
            && ql > q0
            && qh > q0
            && hi.is_finite()
        {
            let c = (dh - dl) / (hi - lo);
            let from_lo = ql - dl * dl / (2.0 * c);
            let from_hi = qh - dh * dh / (2.0 * c);
            let est = from_lo.min(from_hi);
            let spread = (from_lo - from_hi).abs();
            if est - 2.0 * spread > q0 + 1e-6 * q0.abs().max(tol) {
                return Err(Extremes { smallest: Some((0.5 * (lo + hi), est)), largest });
            }
        }
        if hi - lo <= 1e-13 * hi.min(1e3) || hi < 1e-7 {
            break;
        }
        rn = if next.is_finite() && next > lo && next < hi {
            next
        } else if hi.is_finite() {
            if lo > 0.0 { 0.5 * (lo + hi) } else { 0.5 * hi }
        } else {
            2.0 * lo.max(rn)
        };
        cur = eval(rn);
    }
    Err(Extremes { smallest: extreme, largest })
}

/// The smallest and largest values (with the neck radius) a failed
/// [`search_neck`] met.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Extremes {
    pub(crate) smallest: Option<(f64, f64)>,
    pub(crate) largest: Option<(f64, f64)>,
}

/// The family of bridges at fixed gap and contact angle, followed in the neck
/// radius by predictor-corrector continuation.
pub(crate) struct Family {
    g: Geom,
    known: Vec<FamilyPoint>,
}

impl Family {
    /// Starts the family at the stable bridge of volume `start_volume`.
    pub(crate) fn new(gap: f64, theta0_rad: f64, start_volume: f64) -> Result<Family> {
        check_inputs(gap, theta0_rad)?;
        let g = Geom::new(gap, theta0_rad);
        let start = solve_target(&g, Target::Volume(start_volume), Branch::Stable)?;
        Ok(Family { g, known: vec![start] })
    }

    /// The bridge with neck radius `rn` (either branch; `branch` set from the
    /// sign of dV/dr_n), `None` where the family does not reach.
    pub(crate) fn at(&mut self, rn: f64) -> Option<AxisymBridge> {
        let mut w = Walker { g: &self.g, known: std::mem::take(&mut self.known) };
        let fp = w.at(rn);
        self.known = w.known;
        fp.map(|fp| AxisymBridge::from_point(2.0 * (self.g.c - 1.0), self.g.theta, &fp))
    }
}

// ---------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------

/// One exact axisymmetric bridge between two equal unit spheres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisymBridge {
    /// Surface gap s (units of R).
    pub gap: f64,
    /// Young's angle (radians).
    pub theta0: f64,
    /// Which solution of the family this is (stable = large neck, dV/dbeta > 0).
    pub branch: Branch,
    /// Laplace pressure P = p_l - p_v (gamma/R).
    pub pressure: f64,
    /// Liquid volume, the caps inside the beads excluded (R^3).
    pub volume: f64,
    /// E = A_lv - cos(theta0) A_wetted (gamma R^2).
    pub energy: f64,
    /// Liquid-vapour area.
    pub area_lv: f64,
    /// Wetted area on both beads.
    pub area_wetted: f64,
    /// F12 from the neck, 2 pi r_n - pi r_n^2 P (attractive positive).
    pub force: f64,
    /// F12 from the contact line: line force plus pressure on the wetted cap.
    pub force_contact: f64,
    /// Radius of the meniscus in the mid-plane (neck, or belly for convex bridges).
    pub neck_radius: f64,
    /// Half angle of the wetted cap seen from the bead centre (radians).
    pub filling_angle: f64,
    /// dV/dP along the family at fixed gap (infinite at the pressure fold).
    pub dvolume_dpressure: f64,
    /// dV/dr_n along the family at fixed gap (> 0 on the stable branch, zero at
    /// the volume fold = rupture).
    pub dvolume_dneck: f64,
    /// dP/dr_n along the family at fixed gap (zero at the pressure fold).
    pub dpressure_dneck: f64,
}

impl AxisymBridge {
    fn from_point(gap: f64, theta0: f64, fp: &FamilyPoint) -> AxisymBridge {
        let s = fp.shot;
        let beta = s.beta;
        let p = s.pressure;
        let rn = s.end[0];
        let rc = beta.sin();
        let psic = FRAC_PI_2 - beta - theta0;
        let area_lv = 2.0 * s.end[3];
        let area_wetted = 4.0 * PI * (1.0 - beta.cos());
        AxisymBridge {
            gap,
            theta0,
            branch: if fp.dv_drn > 0.0 { Branch::Stable } else { Branch::Unstable },
            pressure: p,
            volume: fp.volume,
            energy: area_lv - theta0.cos() * area_wetted,
            area_lv,
            area_wetted,
            force: 2.0 * PI * rn - PI * rn * rn * p,
            force_contact: 2.0 * PI * rc * psic.cos() - PI * rc * rc * p,
            neck_radius: rn,
            filling_angle: beta,
            dvolume_dpressure: fp.dv_drn / fp.dp_drn,
            dvolume_dneck: fp.dv_drn,
            dpressure_dneck: fp.dp_drn,
        }
    }

    /// dP/dV along the family (the stiffness of the bridge against volume
    /// exchange: a bridge in contact with a reservoir is stable iff > 0).
    pub fn dpressure_dvolume(&self) -> f64 {
        self.dpressure_dneck / self.dvolume_dneck
    }

    /// Samples the meridian from the contact line (x = x_c) to the mid-plane
    /// (x = 0) as (x, r, psi), with at least `n` points.
    pub fn profile(&self, n: usize) -> Result<Vec<[f64; 3]>> {
        let g = Geom::new(self.gap, self.theta0);
        let xc = g.x_contact(self.filling_angle);
        let mut pts = Vec::new();
        shoot_observed(&g, self.filling_angle, self.pressure, xc / n.max(2) as f64, &mut |t, y| pts.push([xc - t, y[0], y[1]]))
            .map_err(|_| TrimerError::NoSolution("profile integration ran away".into()))?;
        Ok(pts)
    }
}

fn check_inputs(gap: f64, theta0_rad: f64) -> Result<()> {
    if !gap.is_finite() || gap < 0.0 {
        return Err(TrimerError::invalid("gap", gap, "must be a finite number >= 0 (units of R)"));
    }
    if !theta0_rad.is_finite() || !(0.0..=FRAC_PI_2).contains(&theta0_rad) {
        return Err(TrimerError::invalid("theta0", theta0_rad.to_degrees(), "must be in [0, 90] degrees"));
    }
    Ok(())
}

/// Solves the bridge between two unit spheres at gap `gap` with contact angle
/// `theta0_rad` under `control`, on the requested `branch`.
///
/// In volume control, Stable is the large-neck solution (dV/dbeta > 0, stable
/// at fixed V), Unstable the small-neck one. In pressure control, Stable is the
/// solution with dP/dbeta > 0 (the large-neck one, stable against exchange with
/// a reservoir), Unstable the other root. `NoSolution` when the requested
/// solution does not exist (beyond rupture, below the pressure fold).
pub fn solve_bridge(gap: f64, theta0_rad: f64, control: Control, branch: Branch) -> Result<AxisymBridge> {
    check_inputs(gap, theta0_rad)?;
    control.validate()?;
    let g = Geom::new(gap, theta0_rad);
    let target = match control {
        Control::Volume(v) => Target::Volume(v),
        Control::Pressure(p) => Target::Pressure(p),
    };
    let fp = solve_target(&g, target, branch)?;
    let mut b = AxisymBridge::from_point(gap, theta0_rad, &fp);
    b.branch = branch;
    Ok(b)
}

/// A bridge with filling angle `beta` of the family at fixed gap (`branch` is
/// set from the sign of dV/dr_n; near the rupture two bridges share a filling
/// angle and this returns one of them). `None` when none is found.
pub fn bridge_at_filling_angle(gap: f64, theta0_rad: f64, beta: f64) -> Result<Option<AxisymBridge>> {
    check_inputs(gap, theta0_rad)?;
    if !(beta > 0.0 && beta <= BETA_MAX) {
        return Err(TrimerError::invalid("filling angle", beta.to_degrees(), "must be in (0, 90] degrees"));
    }
    let g = Geom::new(gap, theta0_rad);
    Ok(solve_p(&g, beta, toroidal_pressure(&g, beta)).ok().and_then(family_from_shot).map(|fp| AxisymBridge::from_point(gap, theta0_rad, &fp)))
}

/// The rupture point of a bridge of given volume: the fold of the family.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rupture {
    /// Largest gap at which a bridge of this volume exists.
    pub rupture_gap: f64,
    /// The (marginal) bridge at that gap.
    pub bridge: AxisymBridge,
    /// True when the end of the stable branch is the fold of the family
    /// (dV/dr_n = 0, where it meets the unstable branch). False when the
    /// family of monotone meridians ends first, because the meniscus would
    /// develop a neck beside a central bulge (theta0 near 90 deg, wide gaps):
    /// such shapes are outside this engine.
    pub at_fold: bool,
}

/// The largest gap at which a bridge of volume `volume` exists (the fold of the
/// stable and unstable branches), with the (marginal, stable-side) bridge there.
///
/// The smallest volume of a bridge grows with the gap, so the existence of a
/// stable bridge of volume V is monotone in s: the rupture gap is found by
/// bisection on existence, to a relative 1e-12 in s. The bridge returned is the
/// stable one at the largest gap found to hold it; at this distance from the
/// fold its dV/dr_n is of order 1e-5 and its force within about 1e-6 of the
/// fold's.
pub fn rupture(volume: f64, theta0_rad: f64) -> Result<Rupture> {
    check_inputs(0.0, theta0_rad)?;
    Control::Volume(volume).validate()?;
    let at = |s: f64| -> Result<Option<AxisymBridge>> {
        match solve_bridge(s, theta0_rad, Control::Volume(volume), Branch::Stable) {
            Ok(b) => Ok(Some(b)),
            Err(TrimerError::NoSolution(_)) => Ok(None),
            Err(e) => Err(e),
        }
    };
    let mut lo_b = at(0.0)?.ok_or_else(|| TrimerError::NoSolution(format!("no stable bridge of volume {volume} even between touching beads")))?;
    let mut s_lo = 0.0;
    let mut s_hi = (1.0 + 0.5 * theta0_rad) * volume.cbrt() * 1.2;
    while let Some(b) = at(s_hi)? {
        s_lo = s_hi;
        lo_b = b;
        s_hi *= 1.5;
        if s_hi > 20.0 {
            return Err(TrimerError::NoSolution(format!("no rupture gap found below s = 20 for V = {volume}")));
        }
    }
    while s_hi - s_lo > 1e-12 * s_hi {
        let m = 0.5 * (s_lo + s_hi);
        match at(m)? {
            Some(b) => {
                s_lo = m;
                lo_b = b;
            }
            None => s_hi = m,
        }
    }
    let at_fold = (lo_b.dvolume_dneck * lo_b.neck_radius / lo_b.volume).abs() < 1e-3;
    Ok(Rupture { rupture_gap: s_lo, bridge: lo_b, at_fold })
}

/// Cross-check by an independent route: shoots the arc-length form of the
/// Young-Laplace equation from the neck (x = 0, r = r_n, psi = 0) outwards with
/// pressure P until the profile meets the sphere, and returns
/// (filling angle, contact angle, volume of the bridge, liquid-vapour area),
/// found by locating the contact with a bisection on the last step.
pub fn shoot_from_neck(gap: f64, neck_radius: f64, pressure: f64) -> Result<[f64; 4]> {
    let c = 1.0 + gap / 2.0;
    // state: x, r, psi, V (pi r^2 dx), A (2 pi r dl)
    let f = |_t: f64, y: &[f64; 5], dy: &mut [f64; 5]| {
        let (sn, cs) = y[2].sin_cos();
        if y[1].is_nan() || y[1] <= 0.0 {
            return false;
        }
        dy[0] = cs;
        dy[1] = sn;
        dy[2] = cs / y[1] - pressure;
        dy[3] = PI * y[1] * y[1] * cs;
        dy[4] = 2.0 * PI * y[1];
        true
    };
    let inside = |y: &[f64; 5]| (y[0] - c).powi(2) + y[1] * y[1] - 1.0;
    // integrate a generous arc length with small steps, stop at the first crossing
    let l_max = 4.0 * c;
    let h_max = l_max / 4000.0;
    // (arc length, state) samples of the meridian
    type Sample = (f64, [f64; 5]);
    let mut last: Option<Sample> = None;
    let mut cross: Option<(Sample, Sample)> = None;
    let atol = [RTOL, RTOL, RTOL, RTOL, RTOL];
    let run = |_: &[f64; 5]| Runaway::Low;
    let _ = dp45(&f, [0.0, neck_radius, 0.0, 0.0, 0.0], l_max, 5, &atol, RTOL, h_max, &run, &mut |t, y| {
        if cross.is_none() {
            if let Some((tp, yp)) = last
                && inside(&yp) > 0.0
                && inside(y) <= 0.0
            {
                cross = Some(((tp, yp), (t, *y)));
            }
            last = Some((t, *y));
        }
    });
    let ((t0, y0), (t1, _)) = cross.ok_or_else(|| TrimerError::NoSolution("the neck profile never meets the sphere".into()))?;
    // bisection on the length of a single accurate integration from (t0, y0)
    let sub = |h: f64| -> [f64; 5] {
        dp45(&f, y0, h, 5, &atol, RTOL * 0.1, f64::INFINITY, &run, &mut |_, _| {}).unwrap_or([f64::NAN; 5])
    };
    let (mut a, mut b) = (0.0, t1 - t0);
    for _ in 0..80 {
        let m = 0.5 * (a + b);
        if inside(&sub(m)) > 0.0 { a = m } else { b = m }
    }
    let y = sub(0.5 * (a + b));
    let (x, r, psi) = (y[0], y[1], y[2]);
    // sphere outward normal at the contact, N_s = (x - c, r); liquid normal (-sin psi, cos psi)
    let ns = [x - c, r];
    let cos_theta = -psi.sin() * ns[0] + psi.cos() * ns[1];
    let beta = r.atan2(c - x);
    let volume = 2.0 * (y[3] - cap_volume(beta));
    Ok([beta, cos_theta.clamp(-1.0, 1.0).acos(), volume, 2.0 * y[4]])
}

// ---------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------

fn bridge_solution(scene: &Scene, b: &AxisymBridge, wall: f64) -> Solution {
    let f = b.force;
    let error = FORCE_ERROR.max((b.force - b.force_contact).abs() / f.abs().max(1e-300));
    Solution {
        engine: EngineKind::Axisym,
        morphology: Morphology::Bridge,
        requested_morphology: scene.morphology,
        control: scene.control,
        theta0_deg: scene.theta0_deg,
        gaps: vec![b.gap],
        volume: b.volume,
        pressure: b.pressure,
        energy: b.energy,
        f12: f,
        f13: None,
        f23: None,
        // bead 1 at -x is pulled towards +x by an attractive force
        force_vectors: vec![[f, 0.0, 0.0], [-f, 0.0, 0.0]],
        error_estimate: error,
        errors: crate::solution::ErrorBars { f12: Some(error), pressure: Some(FORCE_ERROR), ..Default::default() },
        converged: true,
        termination: Termination::Exact,
        refinements: None,
        facets: None,
        wall_s: wall,
        evolver_version: None,
        provenance: Provenance { trimer_version: Solution::crate_version(), tol: Some(RTOL), ..Default::default() },
        details: Details::AxisymBridge(AxisymBridgeDetails {
            neck_radius: b.neck_radius,
            filling_angle_deg: b.filling_angle.to_degrees(),
            branch: b.branch,
            f12_neck: b.force,
            f12_contact: b.force_contact,
            area_lv: b.area_lv,
            area_wetted: b.area_wetted,
            dv_dp: b.dvolume_dpressure,
        }),
        // a copy of the bridge (the surface is revolved only when exported or rendered)
        output: crate::solution::Output::with_surface(Some(crate::export::LiquidSurface::Exact(vec![crate::export::PlacedBridge::between(*b, &scene.beads[0], &scene.beads[1])]))),
    }
}

/// Solves a two-bead scene exactly (three separate bridges:
/// [`bridges::solve_scene`]; the engine interface picks the one a scene needs).
pub fn solve_scene(scene: &Scene, branch: Branch) -> Result<Solution> {
    let t0 = Instant::now();
    if scene.beads.len() != 2 {
        return Err(TrimerError::invalid("beads", scene.beads.len(), "two beads for the exact bridge (three separate bridges: axisym::bridges::solve_scene)"));
    }
    let s = scene.gap(0, 1);
    let b = solve_bridge(s.max(0.0), scene.theta0(), scene.control, branch)?;
    Ok(bridge_solution(scene, &b, t0.elapsed().as_secs_f64()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dp45_is_fifth_order_accurate_on_exp() {
        let f = |_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| {
            dy[0] = y[0];
            true
        };
        let run = |_: &[f64; 1]| Runaway::Low;
        let y = dp45(&f, [1.0], 1.0, 1, &[1e-14], 1e-12, f64::INFINITY, &run, &mut |_, _| {}).unwrap();
        assert!((y[0] - std::f64::consts::E).abs() < 1e-10, "{}", y[0] - std::f64::consts::E);
    }

    #[test]
    fn sensitivities_match_finite_differences() {
        let g = Geom::new(0.1, 0.3);
        let (b, p) = (0.5, -2.0);
        let s = shoot(&g, b, p).unwrap();
        let h = 1e-6;
        let sp = shoot(&g, b, p + h).unwrap();
        let sm = shoot(&g, b, p - h).unwrap();
        let bp = shoot(&g, b + h, p).unwrap();
        let bm = shoot(&g, b - h, p).unwrap();
        for i in 0..4 {
            let fd_p = (sp.end[i] - sm.end[i]) / (2.0 * h);
            let fd_b = (bp.end[i] - bm.end[i]) / (2.0 * h);
            assert!((fd_p - s.d_p[i]).abs() < 1e-6 * (1.0 + fd_p.abs()), "dP {i}: {fd_p} vs {}", s.d_p[i]);
            assert!((fd_b - s.d_beta[i]).abs() < 1e-6 * (1.0 + fd_b.abs()), "dbeta {i}: {fd_b} vs {}", s.d_beta[i]);
        }
    }
}

