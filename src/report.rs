//! Output: what a person reads and what a script parses.
//!
//! Owns every text format of the command line and the number formatting
//! behind it:
//! - [`json`]: the JSON object of a [`Solution`] (the contract, unchanged by
//!   the text formats);
//! - [`summary`]: the readable block `trimer solve` prints: the inputs
//!   echoed as given, then each main number with its error bar and unit
//!   (`F12 = 3.1741 +- 0.0008 gamma R`), then how the result was reached;
//!   [`verbose`] adds the engine's raw details (every detail key, the
//!   per-level table) behind `--verbose`;
//! - [`rupture_text`], [`closed_form_text`]: the other commands' summaries;
//! - the number rules ([`with_error`], [`echo`], [`significant`]).
//!
//! # Number rules
//!
//! - A value with an error bar is printed to the digit of the error bar's
//!   leading digit, or one more when that digit is 1 or 2 (so the rounding
//!   of the error itself stays below ~25%): `3.17412 +- 0.00083` ->
//!   `3.1741 +- 0.0008`, `+- 0.0024` -> `3.1741 +- 0.0024`. An error bar
//!   below 1e-4 is printed as `3e-10`.
//! - A number whose size (the larger of the value and its error) is below
//!   1e-3 or at least 1e5 is printed in scientific notation with one
//!   exponent for both, `(1.0000 +- 0.0004)e-9`, never `0.0000000010`.
//! - No error estimate (one level): six significant digits and the words
//!   `(no error estimate)`; an error of exactly 0 is exact: the shortest
//!   round-trip form.
//! - Inputs are echoed as the user gave them: the shortest decimal that
//!   reads back to the number after rounding to 12 significant digits
//!   ([`echo`]: `0.10000000000000009` -> `0.1`, `1e-9` -> `1e-9`), as gaps
//!   recomputed from bead centres carry last-digit noise.
//!
//! Error bars of the main numbers: the forces' from the engine (absolute
//! `F12_error`... where it has them, else the relative `error_estimate`
//! times the force, of the largest pair force for three beads); P, E and V
//! from the engine's per-level table by the refinement rule
//! ([`crate::refine::estimate`] over the trailing converged levels, widened
//! to cover the reported value), from the engine's own `pressure_error` /
//! `energy_error` where it reports one, and 1e-10 relative for the exact
//! engine. Where none of these exists the number has no error bar.

use crate::refine::{estimate, Convergence};
use crate::scene::Control;
use crate::solution::{Details, EngineKind, Solution, Termination};

/// The JSON object of one solution (one line, for piping into jq and friends).
pub fn json(sol: &Solution) -> String {
    serde_json::to_string(sol).expect("Solution serialises")
}

// ---------------------------------------------------------------------------
// Number rules
// ---------------------------------------------------------------------------

/// The exponent e of the leading digit of `x` (10^e <= |x| < 10^(e+1)); x finite, non-zero.
fn exponent(x: f64) -> i32 {
    // from the formatted mantissa, immune to log10 rounding at powers of ten
    let s = format!("{:e}", x.abs());
    s.split_once('e').and_then(|(_, e)| e.parse().ok()).unwrap_or(0)
}

/// `x` to `d` decimals, without a minus sign on a printed zero.
fn fixed(x: f64, d: usize) -> String {
    let s = format!("{x:.d$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') { s[1..].to_string() } else { s }
}

/// Mantissa `{:.k$e}` without trailing zeros (`1.50000e-9` -> `1.5e-9`).
fn short_sci(x: f64, k: usize) -> String {
    let s = format!("{x:.k$e}");
    match s.split_once('e') {
        Some((m, e)) if m.contains('.') => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
        _ => s,
    }
}

/// Whether a number of this size is printed in scientific notation.
fn scientific(size: f64) -> bool {
    size != 0.0 && !(1e-3..1e5).contains(&size)
}

/// `x` to `n` significant digits (trailing zeros dropped), scientific when
/// tiny or huge.
pub fn significant(x: f64, n: usize) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let n = n.max(1);
    if scientific(x.abs()) {
        return short_sci(x, n - 1);
    }
    let d = (n as i32 - 1 - exponent(x)).max(0) as usize;
    let s = fixed(x, d);
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// An input as the user gave it: the shortest decimal that reads back to `x`
/// rounded to 12 significant digits (`0.10000000000000009` -> `0.1`, `1e-9`
/// -> `1e-9`, `0.05` -> `0.05`, `1000000` -> `1e6`).
pub fn echo(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let r: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    let plain = format!("{r}");
    let sci = format!("{r:e}");
    let s = if sci.len() < plain.len() { sci } else { plain };
    if s == "-0" { "0".into() } else { s }
}

/// `x +- err` with the digits the error bar supports (see the module doc):
/// `with_error(3.17412, 0.00083)` is `3.1741 +- 0.0008`; a tiny or huge
/// number shares one exponent, `(1.0000 +- 0.0002)e-9`. No finite error:
/// six significant digits and `(no error estimate)`; error 0: exact.
pub fn with_error(x: f64, err: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if !err.is_finite() || err < 0.0 {
        return format!("{} (no error estimate)", significant(x, 6));
    }
    if err == 0.0 {
        return format!("{} (exact)", echo(x));
    }
    // the error to two significant digits, then its leading digit
    let e2 = format!("{err:.1e}");
    let err2: f64 = e2.parse().unwrap_or(err);
    let e = exponent(err2);
    let lead = e2.chars().next().and_then(|c| c.to_digit(10)).unwrap_or(9);
    // the exponent of the last digit printed
    let last = if lead <= 2 { e - 1 } else { e };
    let size = x.abs().max(err2);
    if scientific(size) {
        let p = exponent(size);
        let d = (p - last).max(0) as usize;
        let scale = 10f64.powi(p);
        if err2 / scale < 1e-4 {
            // many digits: the value's mantissa, the error on its own
            return format!("{}e{p} +- {}", fixed(x / scale, d), short_sci(err2, (e - last) as usize));
        }
        return format!("({} +- {})e{p}", fixed(x / scale, d), fixed(err2 / scale, d));
    }
    if last > 0 {
        let unit = 10f64.powi(last);
        return format!("{} +- {}", fixed((x / unit).round() * unit, 0), fixed((err2 / unit).round() * unit, 0));
    }
    let d = (-last) as usize;
    let shown_err = if err2 < 1e-4 { short_sci(err2, (e - last) as usize) } else { fixed(err2, d) };
    format!("{} +- {shown_err}", fixed(x, d))
}

// ---------------------------------------------------------------------------
// The summary
// ---------------------------------------------------------------------------

/// One main number of a result: its value, absolute error bar (None: no
/// estimate) and unit.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    pub name: &'static str,
    pub value: f64,
    pub error: Option<f64>,
    pub unit: &'static str,
    /// Held fixed by the user (the control): echoed, no error bar.
    pub given: bool,
}

impl Quantity {
    /// `name = value +- error unit`.
    pub fn line(&self) -> String {
        let v = if self.given {
            format!("{} (given)", echo(self.value))
        } else {
            match self.error {
                Some(e) => with_error(self.value, e),
                None => with_error(self.value, f64::NAN),
            }
        };
        format!("{:<3} = {v} {}", self.name, self.unit)
    }
}

/// A series' error bar by the refinement rule, widened to cover `reported`.
fn series_error(series: &[f64], reported: f64) -> Option<f64> {
    if series.len() < 2 {
        return None;
    }
    let est = estimate(series, Convergence::SECOND_ORDER);
    let e = est.error + (reported - est.value).abs();
    e.is_finite().then_some(e)
}

/// (pressure, energy, volume) over the trailing converged levels of the
/// engines that record them per level.
type LevelSeries = (Vec<f64>, Vec<f64>, Vec<f64>);

fn level_series(d: &Details) -> Option<LevelSeries> {
    use crate::refine::trailing;
    fn cols<L>(levels: &[L], ok: impl Fn(&L) -> bool, p: impl Fn(&L) -> f64, e: impl Fn(&L) -> f64, v: impl Fn(&L) -> Option<f64>) -> LevelSeries {
        let t = trailing(levels, ok);
        (t.iter().map(&p).collect(), t.iter().map(&e).collect(), t.iter().filter_map(&v).collect())
    }
    Some(match d {
        Details::EvolverBridge(d) => cols(&d.levels, |l| l.converged, |l| l.pressure, |l| l.energy, |l| Some(l.volume)),
        Details::EvolverBridges(d) => cols(&d.levels, |l| l.converged, |l| l.pressure, |l| l.energy, |l| Some(l.volume)),
        Details::RustBridge(d) => cols(&d.levels, |l| l.converged, |l| l.pressure, |l| l.energy, |l| Some(l.volume)),
        Details::RustBridges(d) => cols(&d.levels, |l| l.converged, |l| l.pressure, |l| l.energy, |l| Some(l.volume)),
        Details::EvolverTrimer(d) => cols(&d.levels, |l| l.issues.is_empty(), |l| l.pressure, |l| l.energy, |_| None),
        Details::EvolverDimer(d) => cols(&d.levels, |l| l.converged, |l| l.pressure, |l| l.energy, |l| Some(l.volume)),
        _ => return None,
    })
}

/// The absolute error bars of F12, F13, F23 (see the module doc).
fn force_errors(sol: &Solution) -> [Option<f64>; 3] {
    let finite = |e: f64| e.is_finite().then_some(e);
    let own = match &sol.details {
        Details::EvolverTrimer(d) => Some([d.f12_error, d.f13_error, d.f23_error]),
        Details::EvolverDimer(d) => Some([d.f12_error, d.f13_error, d.f23_error]),
        Details::EvolverBridges(d) => Some([d.f12_error, d.f13_error, d.f23_error]),
        Details::RustBridges(d) => Some([d.f12_error, d.f13_error, d.f23_error]),
        _ => None,
    };
    if let Some(e) = own {
        return e.map(finite);
    }
    let scale = match sol.gaps.len() {
        1 => sol.f12.abs(),
        _ => [Some(sol.f12), sol.f13, sol.f23].into_iter().flatten().map(f64::abs).fold(0.0, f64::max),
    };
    let rel = finite(sol.error_estimate * scale);
    match sol.details.chimera() {
        Some(c) => [c.f12_error.or(rel), c.f13_error.or(rel), c.f13_error.or(rel)],
        None => [rel; 3],
    }
}

/// The main numbers of a solution: the pair forces, then P, E and V, each
/// with its error bar and unit; the control is marked given.
pub fn quantities(sol: &Solution) -> Vec<Quantity> {
    let [e12, e13, e23] = force_errors(sol);
    let exact = matches!(sol.engine, EngineKind::Axisym);
    let exact_err = |x: f64| exact.then(|| crate::axisym::FORCE_ERROR * x.abs().max(1e-300));
    let series = level_series(&sol.details);
    let (mut pe, mut ee, mut ve) = match &series {
        Some((p, e, v)) => (series_error(p, sol.pressure), series_error(e, sol.energy), series_error(v, sol.volume)),
        None => (exact_err(sol.pressure), exact_err(sol.energy), exact_err(sol.volume)),
    };
    if let Some(d) = sol.details.dimer() {
        ee = Some(d.energy_error).filter(|e| e.is_finite());
    }
    if let Some(c) = sol.details.chimera() {
        pe = c.pressure_error;
        ee = c.energy_error;
        ve = None;
    }
    let f = |name, value, error| Quantity { name, value, error, unit: "gamma R", given: false };
    let mut q = vec![f("F12", sol.f12, e12)];
    q.extend(sol.f13.map(|x| f("F13", x, e13)));
    q.extend(sol.f23.map(|x| f("F23", x, e23)));
    let given_p = matches!(sol.control, Control::Pressure(_));
    let given_v = matches!(sol.control, Control::Volume(_));
    let (p, v) = match sol.control {
        Control::Pressure(p) => (p, sol.volume),
        Control::Volume(v) => (sol.pressure, v),
    };
    q.push(Quantity { name: "P", value: p, error: pe, unit: "gamma/R", given: given_p });
    q.push(Quantity { name: "E", value: sol.energy, error: ee, unit: "gamma R^2", given: false });
    q.push(Quantity { name: "V", value: v, error: ve, unit: "R^3", given: given_v });
    q
}

/// What ended the solve, in words.
fn termination_text(sol: &Solution) -> String {
    let tol = sol.provenance.tol;
    let levels = match (sol.refinements, sol.facets) {
        (Some(r), Some(f)) => format!(", finest level {r}, {f} facets in the modelled part"),
        (Some(r), None) => format!(", finest level {r}"),
        _ => String::new(),
    };
    let rel = if sol.error_estimate.is_finite() { significant(sol.error_estimate, 2) } else { "none".into() };
    let tol_text = tol.map_or(String::new(), |t| format!(" (--tol {})", echo(t)));
    match &sol.termination {
        Termination::Exact => format!("exact engine, relative error {rel}"),
        Termination::ToleranceReached => format!("relative error {rel}{tol_text}: tolerance reached{levels}"),
        Termination::MaxRefinements => {
            let above = tol.is_some_and(|t| sol.error_estimate.is_nan() || sol.error_estimate > t);
            format!("relative error {rel}{tol_text}: refinement cap reached{}{levels}", if above { ", estimate still above the tolerance" } else { "" })
        }
        Termination::NotConverged { level, issues } => format!("NOT converged at level {level}: {}{levels}", issues.join("; ")),
        Termination::GradientFlow { level, flow } => format!("gradient-flow state at level {level}, not a converged equilibrium ({flow}); relative change {rel}{levels}"),
    }
}

/// How far the Rust relaxation moved a `--from-dump` start (dump value ->
/// relaxed value) and the lowest eigenvalues of the relaxed dump (the
/// stability line's ensemble), where there is one.
fn relaxation_text(sol: &Solution) -> Option<String> {
    let d = sol.details.rust_three()?;
    let path = d.from_dump.as_ref()?;
    let s = &d.start_relaxation;
    let pair = |name: &str, a: f64, b: f64| format!("{name} {} -> {} ({:+.2e})", significant(a, 8), significant(b, 8), b - a);
    let moved = s.max_vertex_move.map_or_else(|| "not paired (vertices merged)".to_string(), |m| format!("{m:.2e} R"));
    let eigen = d.stability.verdict.as_ref().map_or_else(String::new, |v| format!("; lowest eigenvalues {}", v.eigenvalues.iter().map(|x| significant(*x, 5)).collect::<Vec<_>>().join(", ")));
    Some(format!(
        "{path}: {}, {}, {}, {}, {}; largest vertex move {moved}{eigen}",
        pair("E", s.energy_start, s.energy_relaxed),
        pair("P", s.pressure_start, s.pressure_relaxed),
        pair("F12", s.f12_start, s.f12_relaxed),
        pair("F13", s.f13_start, s.f13_relaxed),
        pair("F23", s.f23_start, s.f23_relaxed),
    ))
}

/// The stability verdict in words, where there is one.
fn stability_text(sol: &Solution) -> Option<String> {
    if let Some(d) = sol.details.axisym_bridges() {
        return Some(if d.stable { "stable (volume exchange and coalescence limits)".into() } else { format!("unstable: {}", d.stability) });
    }
    let st = sol.details.stability()?;
    if let Some(v) = &st.verdict {
        let ens = match v.stability_ensemble {
            crate::evolver::stability::Ensemble::Volume => "fixed volume",
            crate::evolver::stability::Ensemble::Pressure => "fixed pressure",
        };
        let modes = if v.stability_symmetric_modes_only { ", mirror-symmetric modes only" } else { "" };
        let word = if v.stable { "stable" } else { "UNSTABLE" };
        return Some(format!("{word} (Hessian index {} at {ens}{modes})", v.hessian_index));
    }
    st.stability_error.as_ref().map(|e| format!("no verdict: {e}"))
}

/// The readable block `trimer solve` prints: the inputs as given, the main
/// numbers with error bars and units, how the result was reached, the files
/// written. Raw details: [`verbose`].
pub fn summary(sol: &Solution) -> String {
    let mut out = String::new();
    let beads = sol.gaps.len() + if sol.gaps.len() == 1 { 1 } else { 0 };
    let asked = if sol.morphology != sol.requested_morphology { format!(" (asked for {})", sol.requested_morphology) } else { String::new() };
    out.push_str(&format!("trimer {}: {} of {beads} beads{asked}\n", sol.engine, sol.morphology));
    let gaps = match sol.gaps.as_slice() {
        [s] => format!("s = {} R", echo(*s)),
        g => format!("s12, s13, s23 = {} R", g.iter().map(|x| echo(*x)).collect::<Vec<_>>().join(", ")),
    };
    let control = match sol.control {
        Control::Volume(v) => format!("V = {} R^3", echo(v)),
        Control::Pressure(p) => format!("P = {} gamma/R", echo(p)),
    };
    out.push_str(&format!("  given     {gaps}, {control}, theta0 = {} deg\n", echo(sol.theta0_deg)));
    for q in quantities(sol) {
        if !q.given {
            out.push_str(&format!("  {}\n", q.line()));
        }
    }
    out.push_str(&format!("  result    {}\n", termination_text(sol)));
    if let Some(s) = relaxation_text(sol) {
        out.push_str(&format!("  relaxed   {s}\n"));
    }
    if let Some(s) = stability_text(sol) {
        out.push_str(&format!("  stability {s}\n"));
    }
    out.push_str(&format!("  wall      {} s\n", significant(sol.wall_s, 3)));
    if let Some(w) = &sol.output.mesh_export {
        let beads = w.beads_path.as_ref().map_or(String::new(), |p| format!("; beads in {p}"));
        out.push_str(&format!("  mesh      {} ({} vertices, {} triangles{beads})\n", w.path, w.vertices, w.triangles));
    }
    if let Some(w) = &sol.output.render {
        let drawn = w.polygons.map_or(String::new(), |n| format!("; {n} polygons drawn"));
        out.push_str(&format!("  picture   {} (liquid {} vertices, {} triangles{drawn})\n", w.path, w.vertices, w.triangles));
    }
    out
}

/// [`summary`], then the engine's raw details: every detail key as in the
/// JSON, and the per-level table (`--verbose`).
pub fn verbose(sol: &Solution) -> String {
    let mut out = summary(sol);
    out.push_str("details (as in --json):\n");
    row(&mut out, "error_estimate", format!("{:e}", sol.error_estimate));
    row(&mut out, "termination", format!("{:?}", sol.termination));
    if let Some(v) = &sol.evolver_version {
        row(&mut out, "evolver_version", v.clone());
    }
    let details = match serde_json::to_value(&sol.details).expect("details serialise") {
        serde_json::Value::Object(m) => m,
        _ => Default::default(),
    };
    for (k, v) in &details {
        if k == "levels" {
            continue;
        }
        row(&mut out, k, v.to_string());
    }
    if let Some(serde_json::Value::Array(levels)) = details.get("levels") {
        out.push_str(&levels_table(levels));
    }
    out
}

fn row(out: &mut String, key: &str, value: String) {
    out.push_str(&format!("  {key:<16} {value}\n"));
}

/// The per-level record of a mesh engine as a small table (level, facets, F12,
/// pressure, energy, converged), so a reader sees the convergence at a glance.
fn levels_table(levels: &[serde_json::Value]) -> String {
    let num = |l: &serde_json::Value, k: &str| l.get(k).and_then(|v| v.as_f64());
    let mut out = String::from("  per level:\n    level   facets            F12        pressure          energy  converged\n");
    for l in levels {
        let cell = |k: &str, w: usize, p: usize| num(l, k).map_or(format!("{:>w$}", "-"), |x| format!("{x:>w$.p$}"));
        out.push_str(&format!(
            "    {:>5} {:>8} {} {} {} {:>10}\n",
            l.get("level").map_or("-".to_string(), |v| v.to_string()),
            l.get("facets").map_or("-".to_string(), |v| v.to_string()),
            cell("F12", 14, 8),
            cell("pressure", 15, 8),
            cell("energy", 15, 8),
            l.get("converged").map_or("-".to_string(), |v| v.to_string()),
        ));
    }
    out
}

/// `trimer rupture`'s text: the rupture gap and the marginal bridge there
/// (exact engine: 1e-10 relative on its numbers, the fold located by
/// bisection to the same order).
pub fn rupture_text(r: &crate::axisym::Rupture, theta_deg: f64, wall_s: f64) -> String {
    let b = &r.bridge;
    let rel = |x: f64| with_error(x, crate::axisym::FORCE_ERROR * x.abs());
    let mut out = String::from("trimer axisym rupture: the end of the stable bridge branch\n");
    out.push_str(&format!("  given     V = {} R^3, theta0 = {} deg\n", echo(b.volume), echo(theta_deg)));
    let kind = if r.at_fold { "fold of the family: stable meets unstable" } else { "end of monotone meridians: a neck would form beside a bulge; located to about 1e-4" };
    out.push_str(&format!("  s_rupture = {} R   ({kind})\n", if r.at_fold { rel(r.rupture_gap) } else { with_error(r.rupture_gap, 1e-4) }));
    out.push_str(&format!("  F12 = {} gamma R\n", rel(b.force)));
    out.push_str(&format!("  P   = {} gamma/R\n", rel(b.pressure)));
    out.push_str(&format!("  neck radius {} R, filling angle {} deg\n", significant(b.neck_radius, 8), significant(b.filling_angle.to_degrees(), 6)));
    out.push_str(&format!("  wall      {} s\n", significant(wall_s, 3)));
    out
}

/// `trimer closed-form`'s text: the model's force and rupture distances,
/// with `--compare` the exact force and the model's relative error.
pub fn closed_form_text(cf: &crate::closed_form::ClosedForm, exact: Option<std::result::Result<f64, String>>) -> String {
    let mut out = format!("trimer closed form: {}\n", cf.model);
    out.push_str(&format!("  given     s = {} R, V = {} R^3, theta0 = {} deg, R = {} (effective radius)\n", echo(cf.gap), echo(cf.volume), echo(cf.theta0_deg), echo(cf.radius)));
    out.push_str(&format!("  F12 = {} gamma R   (a model: off the exact bridge by up to tens of per cent)\n", significant(cf.f12, 6)));
    out.push_str(&format!("  rupture distance {} R (Lian), {} R (Willett); S+ = {}\n", significant(cf.rupture_gap_lian, 6), significant(cf.rupture_gap_willett, 6), significant(cf.s_plus, 6)));
    if cf.beyond_rupture {
        out.push_str("  beyond the model's rupture distance: a DEM code would use F = 0\n");
    }
    match exact {
        Some(Ok(f)) => out.push_str(&format!(
            "  exact F12 = {} gamma R; model relative error {}\n",
            with_error(f, crate::axisym::FORCE_ERROR * f.abs()),
            significant((cf.f12 - f) / f, 3)
        )),
        Some(Err(e)) => out.push_str(&format!("  exact     none: {e}\n")),
        None => {}
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_follows_the_leading_digit_of_its_error() {
        assert_eq!(with_error(3.17412, 0.00083), "3.1741 +- 0.0008");
        // leading digit 1 or 2: one digit more
        assert_eq!(with_error(3.17412, 0.0024), "3.1741 +- 0.0024");
        assert_eq!(with_error(3.17412, 0.0012), "3.1741 +- 0.0012");
        assert_eq!(with_error(-4.33662, 0.0005), "-4.3366 +- 0.0005");
        assert_eq!(with_error(2.71014, 0.3), "2.7 +- 0.3");
        // an error that rounds up to the next decade
        assert_eq!(with_error(1.23456, 0.000996), "1.2346 +- 0.0010");
        // errors above one: the value to the tens
        assert_eq!(with_error(12345.0, 30.0), "12350 +- 30");
        assert_eq!(with_error(12.3, 4.0), "12 +- 4");
        // a tiny error bar on a number of order one: short scientific error
        assert_eq!(with_error(3.1740035812190426, 3.17e-10), "3.1740035812 +- 3e-10");
        // no minus sign on a zero
        assert_eq!(with_error(-0.00004, 0.3), "0.0 +- 0.3");
    }

    #[test]
    fn tiny_and_huge_values_share_one_exponent() {
        assert_eq!(with_error(1e-9, 2e-13), "(1.00000 +- 0.00020)e-9");
        assert_eq!(with_error(1e-9, 4e-13), "(1.0000 +- 0.0004)e-9");
        assert_eq!(with_error(1.234e-9, 5e-12), "(1.234 +- 0.005)e-9");
        assert_eq!(with_error(2.5e6, 3e3), "(2.500 +- 0.003)e6");
        assert_eq!(with_error(-1.5730170981e-4, 1.6e-14), "-1.57301709810e-4 +- 1.6e-14");
        // a value far below its error: the error sets the exponent
        assert_eq!(with_error(1e-12, 1e-6), "(0.0 +- 1.0)e-6");
        for s in [with_error(1e-9, 2e-13), significant(1e-9, 6)] {
            assert!(!s.contains("0.000000"), "{s}");
        }
    }

    #[test]
    fn no_estimate_and_exact_values_say_so() {
        assert_eq!(with_error(3.174003581, f64::INFINITY), "3.174 (no error estimate)");
        assert_eq!(with_error(3.17400358, f64::NAN), "3.174 (no error estimate)");
        assert_eq!(with_error(0.25, 0.0), "0.25 (exact)");
    }

    #[test]
    fn significant_digits() {
        assert_eq!(significant(3.17400358, 6), "3.174");
        assert_eq!(significant(0.30433081, 3), "0.304");
        assert_eq!(significant(1e-9, 6), "1e-9");
        assert_eq!(significant(1.5e-9, 3), "1.5e-9");
        assert_eq!(significant(7.55e-4, 2), "7.6e-4");
        assert_eq!(significant(20.123, 3), "20.1");
        assert_eq!(significant(123456.0, 3), "1.23e5");
        assert_eq!(significant(0.0, 3), "0");
    }

    #[test]
    fn inputs_are_echoed_as_given() {
        assert_eq!(echo(0.10000000000000009), "0.1");
        assert_eq!(echo(0.050000000000000024), "0.05");
        assert_eq!(echo(1e-9), "1e-9");
        assert_eq!(echo(5.0), "5");
        assert_eq!(echo(-4.5), "-4.5");
        assert_eq!(echo(1e6), "1e6");
        assert_eq!(echo(0.123456789), "0.123456789");
        assert_eq!(echo(-0.0), "0");
    }

    #[test]
    fn summary_of_the_exact_bridge_has_units_error_bars_and_given_inputs() {
        use crate::scene::Scene;
        let scene = Scene::two_beads(0.1, 5.0, Control::Volume(0.05)).unwrap();
        let sol = crate::axisym::solve_scene(&scene, crate::axisym::Branch::Stable).unwrap();
        let s = summary(&sol);
        assert!(s.contains("s = 0.1 R, V = 0.05 R^3, theta0 = 5 deg"), "{s}");
        let f12 = s.lines().find(|l| l.trim_start().starts_with("F12 =")).unwrap_or_else(|| panic!("{s}"));
        assert!(f12.contains("3.17400358") && f12.contains("+-") && f12.ends_with("gamma R"), "{f12}");
        assert!(s.contains("gamma/R") && s.contains("gamma R^2"), "{s}");
        // V is the control: given, not repeated as a result line
        assert!(!s.lines().any(|l| l.trim_start().starts_with("V   =")), "{s}");
        // no raw detail keys, no float noise
        assert!(!s.contains("F12_contact") && !s.contains("000000000"), "{s}");
        let v = verbose(&sol);
        assert!(v.starts_with(&s) && v.contains("F12_contact") && v.contains("neck_radius"), "{v}");
    }

    #[test]
    fn pressure_control_reports_the_volume_with_its_error() {
        use crate::scene::Scene;
        let scene = Scene::two_beads(0.1, 5.0, Control::Pressure(-4.0)).unwrap();
        let sol = crate::axisym::solve_scene(&scene, crate::axisym::Branch::Stable).unwrap();
        let s = summary(&sol);
        assert!(s.contains("P = -4 gamma/R"), "{s}");
        assert!(s.lines().any(|l| l.trim_start().starts_with("V   =") && l.ends_with("R^3") && l.contains("+-")), "{s}");
    }

    #[test]
    fn mesh_level_errors_follow_the_refinement_rule() {
        // a second-order series x_k = 1 + 0.1 / 4^k: the bar covers the limit
        let x: Vec<f64> = (0..4).map(|k| 1.0 + 0.1 / 4f64.powi(k)).collect();
        let e = series_error(&x, x[3]).unwrap();
        assert!(e >= (x[3] - 1.0).abs() * 0.999 && e < 0.01, "{e}");
        assert_eq!(series_error(&x[..1], 1.0), None);
    }
}
