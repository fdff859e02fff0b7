//! The cross-check a user asks for with `trimer solve ... --cross-check`:
//! the same scene solved by the evolver engine and by the rust engine, both
//! results with their error bars, their difference, and whether it lies
//! within the combined error bars.
//!
//! Quantities ([`bars`]): F12 (and F13, F23 for three beads) with the
//! engine's absolute error claims (`F12_error`, ... of the details; the
//! relative `error_estimate` times the largest force where an engine has no
//! per-force claim); P and E with the rust trimer/dimer's own estimates
//! over its levels (`pressure_error`, `energy_error`); the evolver trimer's
//! and dimer's reported P with their own bar (`errors.pressure`: the finest
//! level against the series estimate of [`crate::refine::estimate`], second
//! order, no bracket) and E from their per-level tables by that rule; the
//! exact engine's 1e-10; the two-bead bridges' reported P with their
//! calibrated relative bar (`errors.pressure`) times |P|. A quantity an
//! engine gives no error bar for is reported but left out of the verdict
//! (`within: null`). Under pressure control P is the imposed value for both
//! (error 0), and V, then an output, is compared too, with the trimer's
//! claim `errors.volume` (the finest level against the series estimate, as
//! the pressure's under volume control).
//!
//! Verdict: a quantity agrees when |evolver - rust| <= e_evolver + e_rust
//! (the two claimed intervals overlap); the check is consistent when every
//! compared quantity agrees and both solutions converged. A check that is
//! not consistent ends with [`TrimerError::CrossCheckDisagrees`] (exit 7,
//! [`crate::error::FailureClass::CheckFailed`]), carrying the whole report.
//!
//! Cost: both engines run in full; the rust trimer builds its own start
//! (either control, quarter or half model),
//! the rust dimer's start is an evolver level-0 job of its own (the evolver
//! engine's first job runs levels 0 and 1 together and is not reused).

use serde::Serialize;

use crate::engine::{self, Engine, Request};
use crate::error::{Result, TrimerError};
use crate::refine::{estimate, Convergence};
use crate::scene::Control;
use crate::solution::details::Details;
use crate::solution::Solution;

/// A value with its claimed absolute error (None: no error bar).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bar {
    pub value: f64,
    pub error: Option<f64>,
}

/// One quantity of both engines.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Compared {
    /// `F12`, `F13`, `F23`, `pressure`, `energy`; `volume` under pressure control.
    pub quantity: String,
    pub evolver: Bar,
    pub rust: Bar,
    /// evolver - rust.
    pub difference: f64,
    /// e_evolver + e_rust (None when either has no error bar).
    pub combined_error: Option<f64>,
    /// |difference| <= combined_error (None: not compared).
    pub within: Option<bool>,
}

/// Both solutions and the comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CrossCheck {
    pub consistent: bool,
    pub quantities: Vec<Compared>,
    /// Why the check is not consistent (empty when it is).
    pub reasons: Vec<String>,
    pub evolver: Solution,
    pub rust: Solution,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The energy or pressure estimate over a per-level series (second order,
/// no bracket): (value, error).
fn series(x: &[f64]) -> Bar {
    let e = estimate(x, Convergence::SECOND_ORDER);
    Bar { value: e.value, error: finite(e.error) }
}

/// The reported pressure with the solution's relative bar (`errors.pressure`) times |P|.
fn reported_pressure(sol: &Solution) -> Bar {
    Bar { value: sol.pressure, error: sol.errors.pressure.and_then(|r| finite(r * sol.pressure.abs())) }
}

/// The quantities of a solution with their error bars (see the module doc).
pub fn bars(sol: &Solution) -> Vec<(String, Bar)> {
    let largest = [Some(sol.f12), sol.f13, sol.f23].iter().flatten().fold(0.0f64, |m, f| m.max(f.abs()));
    let generic = finite(sol.error_estimate * largest);
    let forces: [Option<f64>; 3] = match &sol.details {
        Details::RustThree(d) => [d.f12_error, d.f13_error, d.f23_error].map(finite),
        Details::EvolverTrimer(d) => [d.f12_error, d.f13_error, d.f23_error].map(finite),
        Details::EvolverDimer(d) => [d.f12_error, d.f13_error, d.f23_error].map(finite),
        Details::RustBridges(d) => [d.f12_error, d.f13_error, d.f23_error].map(finite),
        _ => [generic; 3],
    };
    let mut out = vec![("F12".to_string(), Bar { value: sol.f12, error: forces[0] })];
    for (name, f, e) in [("F13", sol.f13, forces[1]), ("F23", sol.f23, forces[2])] {
        if let Some(f) = f {
            out.push((name.to_string(), Bar { value: f, error: e }));
        }
    }
    let (pressure, energy) = match &sol.details {
        Details::RustThree(d) => (Bar { value: sol.pressure, error: finite(d.pressure_error) }, Bar { value: sol.energy, error: finite(d.energy_error) }),
        // the reported (finest-level) pressure with the solution's own bar
        Details::EvolverTrimer(d) => {
            let ok: Vec<_> = d.levels.iter().filter(|l| l.issues.is_empty() || l.level == 0).collect();
            (reported_pressure(sol), series(&ok.iter().map(|l| l.energy).collect::<Vec<_>>()))
        }
        Details::EvolverDimer(d) => (reported_pressure(sol), Bar { value: d.energy_extrapolated, error: finite(d.energy_error) }),
        Details::AxisymBridge(_) | Details::AxisymBridges(_) => (Bar { value: sol.pressure, error: Some(1e-10 * sol.pressure.abs()) }, Bar { value: sol.energy, error: Some(1e-10 * sol.energy.abs()) }),
        // the two-bead bridges of evolver and rust: the calibrated relative
        // pressure bar of `errors` (see crate::refine), no energy bar
        _ => (reported_pressure(sol), Bar { value: sol.energy, error: None }),
    };
    let pressure = match sol.control {
        Control::Pressure(p) => Bar { value: p, error: Some(0.0) },
        Control::Volume(_) => pressure,
    };
    out.push(("pressure".to_string(), pressure));
    out.push(("energy".to_string(), energy));
    if matches!(sol.control, Control::Pressure(_)) {
        // V is the output: the solution's relative claim (`errors.volume`) times V
        out.push(("volume".to_string(), Bar { value: sol.volume, error: sol.errors.volume.and_then(|r| finite(r * sol.volume.abs())) }));
    }
    out
}

/// Compares two finished solutions of one scene (see the module doc).
pub fn compare(evolver: Solution, rust: Solution) -> CrossCheck {
    let (be, br) = (bars(&evolver), bars(&rust));
    let mut quantities = Vec::new();
    let mut reasons = Vec::new();
    for (name, e) in &be {
        let Some((_, r)) = br.iter().find(|(n, _)| n == name) else { continue };
        let difference = e.value - r.value;
        let combined_error = e.error.zip(r.error).map(|(a, b)| a + b);
        let within = combined_error.map(|c| difference.abs() <= c);
        if within == Some(false) || !difference.is_finite() {
            reasons.push(format!("{name}: evolver {} - rust {} = {difference:.3e}, outside the combined error {:.3e}", e.value, r.value, combined_error.unwrap_or(f64::NAN)));
        }
        quantities.push(Compared { quantity: name.clone(), evolver: *e, rust: *r, difference, combined_error, within });
    }
    for (who, s) in [("evolver", &evolver), ("rust", &rust)] {
        if !s.converged {
            reasons.push(format!("the {who} solution did not converge ({:?})", s.termination));
        }
    }
    CrossCheck { consistent: reasons.is_empty(), quantities, reasons, evolver, rust }
}

/// Runs the cross-check of `request` with the two engines: both are asked
/// first whether they support it (nothing runs otherwise), then both solve.
pub fn run(request: &Request, evolver: &dyn Engine, rust: &dyn Engine) -> Result<CrossCheck> {
    request.options.validate()?;
    request.scene.check_physics()?;
    evolver.supports(request)?;
    // --timeout and --keep are evolver's: the rust engine gets them only
    // where it runs evolver itself (its trimer's --full evolver start)
    let rust_request = if engine::runs_evolver(rust.kind(), &request.scene, request.options.full, request.options.from_dump.is_some()) {
        request.clone()
    } else {
        Request { options: engine::Options { timeout: None, keep: None, ..request.options.clone() }, ..request.clone() }
    };
    rust.supports(&rust_request)?;
    let e = engine::solve(evolver, request)?;
    let r = engine::solve(rust, &rust_request)?;
    Ok(compare(e, r))
}

impl CrossCheck {
    /// The JSON object `trimer solve --cross-check --json` prints:
    /// `{"cross_check": {consistent, quantities, reasons, evolver, rust}}`
    /// (the two solutions in their own contract).
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({ "cross_check": self })
    }

    /// The readable report.
    pub fn text(&self) -> String {
        let mut out = format!("trimer cross-check ({}): evolver against rust\n", self.evolver.requested_morphology);
        out.push_str(&format!("  {:<9} {:>26} {:>26} {:>11} {:>10}  within\n", "quantity", "evolver (+- error)", "rust (+- error)", "difference", "combined"));
        let bar = |b: &Bar| match b.error {
            Some(e) => format!("{:.7} +- {:.1e}", b.value, e),
            None => format!("{:.7} (no bar)", b.value),
        };
        for q in &self.quantities {
            let within = match q.within {
                Some(true) => "yes",
                Some(false) => "NO",
                None => "-",
            };
            let combined = q.combined_error.map_or("-".to_string(), |c| format!("{c:.1e}"));
            out.push_str(&format!("  {:<9} {:>26} {:>26} {:>11.2e} {:>10}  {within}\n", q.quantity, bar(&q.evolver), bar(&q.rust), q.difference, combined));
        }
        out.push_str(&format!(
            "  wall [s]  evolver {:.1}, rust {:.1}; levels evolver {:?}, rust {:?}\n",
            self.evolver.wall_s, self.rust.wall_s, self.evolver.refinements, self.rust.refinements
        ));
        if self.consistent {
            out.push_str("  consistent: every difference lies within the combined error bars\n");
        } else {
            for r in &self.reasons {
                out.push_str(&format!("  NOT consistent: {r}\n"));
            }
        }
        out
    }

    /// Ok when consistent, else [`TrimerError::CrossCheckDisagrees`] with the report.
    pub fn verdict(self) -> Result<CrossCheck> {
        if self.consistent {
            Ok(self)
        } else {
            Err(TrimerError::CrossCheckDisagrees { reasons: self.reasons.clone(), report: Box::new(self.json()) })
        }
    }
}
