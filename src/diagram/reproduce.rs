//! `trimer reproduce`: the paper's stated numbers beside the computed ones.
//!
//! The report (`report.md`) has one row per number the paper states for its
//! numerical figures: the value, the computed value with its uncertainty,
//! the difference and a verdict. A computed value agrees when the
//! difference is within its uncertainty plus half a unit of the paper's last
//! digit (0.26 is known to +-0.005); otherwise the row says it disagrees and
//! names the likely causes to look into (contact angle, control parameter,
//! descriptor thresholds, resolution) rather than tuning anything. A number
//! that was not computed says so and why; nothing is filled in.
//!
//! Computed so far: the volume-plane diagram's landmarks from
//! `DIR/diagram/landmarks.json`. Not yet: the dimer window (no dimer
//! continuation), the pressure plane, the forces of trimers and three
//! bridges against V and P, the mean curvature at trimer decay.

use std::fmt::Write;
use std::path::Path;

use super::paper;

/// Half a unit of the last digit of a number as the paper prints it.
fn rounding(text: &str) -> f64 {
    let digits = text.split_once('.').map_or(0, |(_, f)| f.len());
    0.5 * 10f64.powi(-(digits as i32))
}

/// One row: what, the paper's printed value, the computed value and
/// uncertainty (None: not computed, with why).
struct Line<'a> {
    what: &'a str,
    paper: &'a str,
    computed: Result<(f64, f64), String>,
}

fn verdict(l: &Line) -> (String, String, String) {
    match &l.computed {
        Err(why) => ("not computed".into(), "-".into(), format!("not computed: {why}")),
        Ok((v, u)) => {
            let p: f64 = l.paper.parse().unwrap_or(f64::NAN);
            let d = v - p;
            let allowed = u + rounding(l.paper);
            let text = if d.abs() <= allowed {
                format!("agrees (|difference| <= {allowed:.3} = uncertainty + paper rounding)")
            } else {
                format!("DISAGREES beyond the error bars ({:.1}x); to investigate: the located lines' methods in lines.csv, the family spacing (coarse resolution), the contact angle and the d, h thresholds of the sweep", d.abs() / allowed)
            };
            (format!("{v:.4} +- {u:.4}"), format!("{d:+.4}"), text)
        }
    }
}

/// The report for the volume-plane diagram in `diagram_dir` (its
/// `landmarks.json`, if it exists; `why_missing` says why not otherwise).
pub fn report(diagram_dir: &Path, why_missing: Option<&str>) -> String {
    let lm: Option<serde_json::Value> = std::fs::read_to_string(diagram_dir.join("landmarks.json")).ok().and_then(|t| serde_json::from_str(&t).ok());
    let get = |name: &str, key: &str| -> Result<(f64, f64), String> {
        let Some(lm) = &lm else {
            return Err(why_missing.unwrap_or("the diagram was not computed").to_string());
        };
        let o = &lm[name];
        match (o[key].as_f64(), o["uncertainty"][key].as_f64()) {
            (Some(v), Some(u)) => Ok((v, u)),
            _ => Err(o["method"].as_str().unwrap_or("not in landmarks.json").to_string()),
        }
    };
    let dimer = |key: &str| -> Result<(f64, f64), String> {
        let Some(lm) = &lm else {
            return Err(why_missing.unwrap_or("the diagram was not computed").to_string());
        };
        let o = &lm["dimer_window"];
        match (o[key].as_f64(), o["uncertainty"].as_f64()) {
            (Some(v), Some(u)) => Ok((v, u)),
            _ => Err(o["method"].as_str().unwrap_or("not in landmarks.json").to_string()),
        }
    };
    let f = |x: f64| format!("{x}");
    let (cv, cs, kv, ks, dlo, dhi) = (f(paper::CUSP.0), f(paper::CUSP.1), f(paper::KINK.0), f(paper::KINK.1), f(paper::DIMER_WINDOW.0), f(paper::DIMER_WINDOW.1));
    let rows = [
        Line { what: "cusp (bifurcation point) V*", paper: &cv, computed: get("cusp", "volume") },
        Line { what: "cusp s12*", paper: &cs, computed: get("cusp", "s12") },
        Line { what: "kink (snap-in meets burst) V", paper: &kv, computed: get("kink", "volume") },
        Line { what: "kink s12", paper: &ks, computed: get("kink", "s12") },
        Line { what: "burst / snap-in crossover s12 (experiment and numerics, Fig. 6c)", paper: "0.12", computed: get("kink", "s12") },
        Line { what: "dimer window at s12 = 0, V min", paper: &dlo, computed: dimer("volume_min") },
        Line { what: "dimer window at s12 = 0, V max", paper: &dhi, computed: dimer("volume_max") },
    ];
    let mut s = String::new();
    let _ = writeln!(s, "# trimer reproduce: Semprebon et al., Phys. Rev. E 94, 012907 (2016)\n");
    let _ = writeln!(s, "theta0 = 5 deg, s13 = s23 = 0, volume control. Diagram: `{}`.\n", diagram_dir.display());
    let _ = writeln!(s, "| quantity | paper | computed | difference | verdict |\n|---|---|---|---|---|");
    for r in &rows {
        let (c, d, v) = verdict(r);
        let _ = writeln!(s, "| {} | {} | {c} | {d} | {v} |", r.what, r.paper);
    }
    let _ = writeln!(s, "\n## Not yet computed\n");
    for what in [
        "the pressure-plane diagram (no trimer pressure sweeps yet)",
        "the pop-out line and the dimer window (no dimer continuation: the evolver dimer Newton-converges at V = 0.13 only)",
        "trimer and three-bridge forces against V and P (Fig. 7)",
        "the mean curvature at trimer decay against s12 (Fig. 6c, numerical curve)",
    ] {
        let _ = writeln!(s, "- {what}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_say_agree_disagree_or_not_computed() {
        assert_eq!(rounding("0.26"), 0.005);
        assert!((rounding("0.125") - 0.0005).abs() < 1e-15);
        let t = tempfile::tempdir().unwrap();
        let missing = report(t.path(), Some("the run stopped"));
        assert!(missing.contains("| cusp s12* | 0.22 | not computed | - | not computed: the run stopped |"), "{missing}");
        let lm = serde_json::json!({
            "cusp": {"volume": null, "s12": null, "uncertainty": {"volume": null, "s12": null}, "method": "not found: no snap-in family"},
            "kink": {"volume": 0.0935, "s12": 0.125, "uncertainty": {"volume": 0.002, "s12": 0.025}, "method": "between"},
            "dimer_window": {"s12": 0.0, "volume_min": null, "volume_max": null, "uncertainty": null, "method": "not computed: no dimer"},
        });
        std::fs::write(t.path().join("landmarks.json"), lm.to_string()).unwrap();
        let r = report(t.path(), None);
        assert!(r.contains("| kink s12 | 0.125 | 0.1250 +- 0.0250 | +0.0000 | agrees"), "{r}");
        // 0.0935 vs 0.09: 0.0035 > 0.002 + 0.005? no: agrees; and the cusp says why it is missing
        assert!(r.contains("| kink (snap-in meets burst) V | 0.09 | 0.0935 +- 0.0020 | +0.0035 | agrees"), "{r}");
        assert!(r.contains("not computed: not found: no snap-in family"), "{r}");
        assert!(r.contains("not computed: no dimer"), "{r}");
        let lm2 = serde_json::json!({"kink": {"volume": 0.2, "s12": 0.125, "uncertainty": {"volume": 0.01, "s12": 0.0}}});
        std::fs::write(t.path().join("landmarks.json"), lm2.to_string()).unwrap();
        assert!(report(t.path(), None).contains("| 0.2000 +- 0.0100 | +0.1100 | DISAGREES"));
    }
}
