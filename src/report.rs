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

/// A float to 12 decimals with trailing zeros removed (0.10000000000000009 -> 0.1).
fn trim_float(x: f64) -> String {
    let s = format!("{x:.12}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// A short human-readable table.
pub fn table(sol: &Solution) -> String {
    let mut out = String::new();
    out.push_str(&format!("trimer {} result ({})\n", sol.engine, sol.morphology));
    // Gaps are recomputed from bead centres; print them without the last-ulp noise.
    let gaps: Vec<String> = sol.gaps.iter().map(|g| trim_float(*g)).collect();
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
    // the engine's details as they appear in the JSON, one row per key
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
    if let Some(w) = &sol.output.mesh_export {
        let beads = w.beads_path.as_ref().map_or(String::new(), |p| format!("; beads in {p}"));
        row(&mut out, "mesh written", format!("{} ({} vertices, {} triangles{beads})", w.path, w.vertices, w.triangles));
    }
    if let Some(w) = &sol.output.render {
        let drawn = w.polygons.map_or(String::new(), |n| format!("; {n} polygons drawn"));
        row(&mut out, "picture written", format!("{} (liquid {} vertices, {} triangles{drawn})", w.path, w.vertices, w.triangles));
    }
    out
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
