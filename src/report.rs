//! Output: the short readable table and the JSON object for a `Solution`, and
//! time-against-error tables for benchmarks.

use crate::solution::Solution;

/// The JSON object of one solution (one line, for piping into jq and friends).
pub fn json(sol: &Solution) -> String {
    serde_json::to_string(sol).expect("Solution serialises")
}

fn row(out: &mut String, key: &str, value: String) {
    out.push_str(&format!("  {key:<16} {value}\n"));
}

/// A short human-readable table.
pub fn table(sol: &Solution) -> String {
    let mut out = String::new();
    out.push_str(&format!("trimer {} result ({})\n", sol.engine, sol.morphology));
    let gaps: Vec<String> = sol.gaps.iter().map(|g| format!("{g}")).collect();
    row(&mut out, "gaps", gaps.join(", "));
    row(&mut out, "theta0 [deg]", format!("{}", sol.theta0_deg));
    row(&mut out, "volume", format!("{:.10}", sol.volume));
    row(&mut out, "pressure", format!("{:.10}", sol.pressure));
    row(&mut out, "energy", format!("{:.10}", sol.energy));
    row(&mut out, "F12", format!("{:.8}", sol.f12));
    if let Some(f) = sol.f13 {
        row(&mut out, "F13", format!("{f:.8}"));
    }
    if let Some(f) = sol.f23 {
        row(&mut out, "F23", format!("{f:.8}"));
    }
    row(&mut out, "error estimate", format!("{:.2e} (relative)", sol.error_estimate));
    row(&mut out, "converged", format!("{} ({:?})", sol.converged, sol.termination));
    if let Some(r) = sol.refinements {
        row(&mut out, "refinements", r.to_string());
    }
    if let Some(f) = sol.facets {
        row(&mut out, "facets", f.to_string());
    }
    row(&mut out, "wall [s]", format!("{:.3}", sol.wall_s));
    for (k, v) in &sol.details {
        row(&mut out, k, v.to_string());
    }
    out
}
