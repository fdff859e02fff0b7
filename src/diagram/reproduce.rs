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
//! Computed: the volume-plane landmarks from `DIR/diagram/landmarks.json`,
//! the pressure-plane landmarks derived from the same families
//! (`DIR/diagram/pressure/landmarks.json`), every located line point of
//! both planes, and the measured wall time of the diagram's runs
//! (`DIR/diagram/runs.jsonl`, one [`RunRecord`] per invocation, resumed
//! ones included) with the `--jobs` scaling model. A diagram whose run has
//! not finished is reported from its finished families (`landmarks.json`
//! says `partial`), and the report says which are missing. The dimer window
//! comes from the diagram's dimer families (`--dimer-window`); the forces and
//! the curvature at decay from [`super::figures`], Fig. 9's trimer volumes
//! at s12 = 0 from solves of their own ([`super::matched`], cached in
//! `DIR/matched/`).
//!
//! # The `--jobs` model
//! The tasks (one sweep per family) are independent and each runs its
//! points in sequence, so with J workers on a machine with enough free
//! cores the wall time is about max(T_longest, sum(T_task) / J), and with
//! `--shard K/N`, N >= tasks, on a cluster, T_longest. On a shared machine
//! each evolver process gets about cores / load of a core, so the measured
//! times scale with the load average recorded beside them.

use std::fmt::Write;
use std::io::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::paper;

/// One task's time in one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskTime {
    pub task: String,
    pub wall_s: f64,
    /// Solver calls this run made for it.
    pub calls: usize,
}

/// One invocation of `trimer diagram` (a line of `DIR/runs.jsonl`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub jobs: usize,
    pub shard: String,
    pub cores: usize,
    pub wall_s: f64,
    /// The 1-minute load average at the start and the end (Linux), if known.
    pub loadavg_start: Option<f64>,
    pub loadavg_end: Option<f64>,
    pub tasks: Vec<TaskTime>,
    /// `finished`, or `stopped: <why>`.
    pub outcome: String,
}

impl RunRecord {
    /// Appends the record to `dir/runs.jsonl`.
    pub fn append(&self, dir: &Path) -> crate::error::Result<()> {
        let path = dir.join("runs.jsonl");
        let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&path).map_err(|e| crate::error::TrimerError::io(&path, e))?;
        let line = serde_json::to_string(self).expect("record serialises") + "\n";
        f.write_all(line.as_bytes()).and_then(|_| f.sync_all()).map_err(|e| crate::error::TrimerError::io(&path, e))
    }

    /// The records in `dir/runs.jsonl` (unreadable lines skipped).
    pub fn read_all(dir: &Path) -> Vec<RunRecord> {
        std::fs::read_to_string(dir.join("runs.jsonl")).map(|t| t.lines().filter_map(|l| serde_json::from_str(l).ok()).collect()).unwrap_or_default()
    }
}

/// The 1-minute load average (Linux `/proc/loadavg`), if readable.
pub fn loadavg() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg").ok()?.split_whitespace().next()?.parse().ok()
}

/// The timing section: each run, the sums, and the model's prediction.
fn timing_section(s: &mut String, dir: &Path) {
    let runs = RunRecord::read_all(dir);
    let _ = writeln!(s, "\n## Wall time\n");
    if runs.is_empty() {
        let _ = writeln!(s, "No run records (`runs.jsonl`) in `{}`.", dir.display());
        return;
    }
    let o = |x: Option<f64>| x.map_or("?".to_string(), |v| format!("{v:.1}"));
    let _ = writeln!(s, "| run | jobs | cores | load (start, end) | wall | solver calls | outcome |\n|---|---|---|---|---|---|---|");
    let mut per_task: std::collections::BTreeMap<String, (f64, usize)> = Default::default();
    let (mut wall, mut loads) = (0.0, Vec::new());
    for (i, r) in runs.iter().enumerate() {
        let calls: usize = r.tasks.iter().map(|t| t.calls).sum();
        let _ = writeln!(s, "| {} | {} | {} | {}, {} | {} | {calls} | {} |", i + 1, r.jobs, r.cores, o(r.loadavg_start), o(r.loadavg_end), super::progress::duration_text(r.wall_s), r.outcome.chars().take(120).collect::<String>());
        wall += r.wall_s;
        loads.extend(r.loadavg_start.into_iter().chain(r.loadavg_end));
        for t in &r.tasks {
            let e = per_task.entry(t.task.clone()).or_default();
            e.0 += t.wall_s;
            e.1 += t.calls;
        }
    }
    let sum: f64 = per_task.values().map(|t| t.0).sum();
    let calls: usize = per_task.values().map(|t| t.1).sum();
    let longest = per_task.values().map(|t| t.0).fold(0.0, f64::max);
    let load = if loads.is_empty() { f64::NAN } else { loads.iter().sum::<f64>() / loads.len() as f64 };
    let _ = writeln!(s, "\nTotal {} over {} run(s); per task (all runs): {}.", super::progress::duration_text(wall), runs.len(), per_task.iter().map(|(k, v)| format!("{k} {} ({} calls)", super::progress::duration_text(v.0), v.1)).collect::<Vec<_>>().join(", "));
    if calls > 0 {
        let _ = writeln!(s, "Mean {:.0} s per solver call at a mean load average of {load:.1} on {} cores.", sum / calls as f64, runs[0].cores);
    }
    let _ = writeln!(
        s,
        "Model (module docs): wall(J) ~ max(T_longest, sum T_task / J) = {} for J = 1, {} for J = 2 at the same load; a cluster with one shard per task: {}.",
        super::progress::duration_text(sum.max(longest)),
        super::progress::duration_text(longest.max(sum / 2.0)),
        super::progress::duration_text(longest)
    );
}

/// Half a unit of the last digit of a number as the paper prints it.
fn rounding(text: &str) -> f64 {
    let digits = text.split_once('.').map_or(0, |(_, f)| f.len());
    0.5 * 10f64.powi(-(digits as i32))
}

/// Whether `value` +- `uncertainty` agrees with the paper's printed
/// `paper`: the difference within the uncertainty plus half a unit of the
/// paper's last digit (the module doc's rule).
pub fn agrees(value: f64, uncertainty: f64, paper: &str) -> bool {
    let p: f64 = paper.parse().unwrap_or(f64::NAN);
    (value - p).abs() <= uncertainty + rounding(paper)
}

/// One row: what, the paper's printed value, the computed value and
/// uncertainty (None: not computed, with why).
struct Line<'a> {
    what: &'a str,
    paper: &'a str,
    computed: Result<(f64, f64), String>,
}

/// What a landmark row's disagreement points to.
const LANDMARK_HINT: &str = "to investigate: the located lines' methods in lines.csv, the family spacing (coarse resolution), the contact angle and the d, h thresholds of the sweep";

fn verdict(l: &Line) -> (String, String, String) {
    verdict_hinted(l, LANDMARK_HINT)
}

/// [`verdict`] with `hint` after a disagreement (empty: none).
fn verdict_hinted(l: &Line, hint: &str) -> (String, String, String) {
    match &l.computed {
        Err(why) => ("not computed".into(), "-".into(), format!("not computed: {why}")),
        Ok((v, u)) => {
            let p: f64 = l.paper.parse().unwrap_or(f64::NAN);
            let d = v - p;
            let allowed = u + rounding(l.paper);
            let text = if agrees(*v, *u, l.paper) {
                format!("agrees (|difference| <= {allowed:.3} = uncertainty + paper rounding)")
            } else {
                format!("DISAGREES beyond the error bars ({:.1}x){}", d.abs() / allowed, if hint.is_empty() { String::new() } else { format!("; {hint}") })
            };
            (format!("{v:.4} +- {u:.4}"), format!("{d:+.4}"), text)
        }
    }
}

/// A landmark's (value, uncertainty) from a parsed `landmarks.json`, or why not.
fn landmark(lm: Option<&serde_json::Value>, missing: &str, name: &str, key: &str) -> Result<(f64, f64), String> {
    let Some(lm) = lm else { return Err(missing.to_string()) };
    let o = &lm[name];
    match (o[key].as_f64(), o["uncertainty"][key].as_f64()) {
        (Some(v), Some(u)) => Ok((v, u)),
        _ => Err(o["method"].as_str().unwrap_or("not in landmarks.json").to_string()),
    }
}

fn read_json(path: &Path) -> Option<serde_json::Value> {
    std::fs::read_to_string(path).ok().and_then(|t| serde_json::from_str(&t).ok())
}

fn table(s: &mut String, rows: &[Line]) {
    let _ = writeln!(s, "| quantity | paper | computed | difference | verdict |\n|---|---|---|---|---|");
    for r in rows {
        let (c, d, v) = verdict(r);
        let _ = writeln!(s, "| {} | {} | {c} | {d} | {v} |", r.what, r.paper);
    }
}

/// The located line points of `dir/lines.csv` as a markdown table.
fn lines_section(s: &mut String, dir: &Path, title: &str) {
    let Ok(mut r) = csv::Reader::from_path(dir.join("lines.csv")) else { return };
    let rows: Vec<csv::StringRecord> = r.records().filter_map(|x| x.ok()).collect();
    let _ = writeln!(s, "\n### {title}: located line points ({})\n", rows.len());
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(s, "| line | s12 | V | P | located | uncertainty | method | task |\n|---|---|---|---|---|---|---|---|");
    let short = |x: &str| x.parse::<f64>().map_or(x.to_string(), |v| format!("{v:.4}"));
    for x in rows {
        let g = |i: usize| x.get(i).unwrap_or("");
        let _ = writeln!(s, "| {} | {} | {} | {} | {} | {} | {} | {} |", g(0), short(g(1)), short(g(2)), short(g(3)), g(6), short(g(7)), g(8), g(11));
    }
}

/// For each family of a partial diagram that has not reached its line yet
/// (`tasks.csv` end `unfinished`): where its stable points so far put a fold
/// (lowest eigenvalue, [`super::locate::extrapolate_fold`]) and the zeros of h
/// and d ([`super::locate::extrapolate_zero`]). A forecast from the walk so
/// far, labelled as such, never a line point.
fn forecast_section(s: &mut String, dir: &Path) {
    let (Ok(mut tasks), Ok(mut curves)) = (csv::Reader::from_path(dir.join("tasks.csv")), csv::Reader::from_path(dir.join("curves.csv"))) else { return };
    let open: Vec<String> = tasks.records().filter_map(|r| r.ok()).filter(|r| r.get(2) == Some("unfinished")).filter_map(|r| r.get(0).map(str::to_string)).collect();
    let rows: Vec<csv::StringRecord> = curves.records().filter_map(|r| r.ok()).collect();
    let mut any = false;
    for task in &open {
        let col = |i: usize| -> Vec<(f64, f64)> {
            rows.iter().filter(|r| r.get(0) == Some(task.as_str())).filter_map(|r| Some((r.get(2)?.parse().ok()?, r.get(i)?.parse().ok()?))).collect()
        };
        let (lambda, d, h) = (col(6), col(4), col(5));
        if lambda.is_empty() {
            continue;
        }
        if !any {
            let _ = writeln!(s, "\n## Forecast for unfinished families (from their stable points so far; not line points)\n");
            let _ = writeln!(s, "| task | stable points | last V | fold (lowest eigenvalue -> 0) | h -> 0 | d -> 0 |\n|---|---|---|---|---|---|");
            any = true;
        }
        let e = |x: Option<super::locate::Estimate>| match x {
            Some(e) if e.value > 0.0 => format!("V = {:.4} +- {:.4}", e.value, e.uncertainty),
            Some(_) => "none at V > 0".to_string(),
            None => "none ahead".to_string(),
        };
        let last = lambda.last().map_or(f64::NAN, |p| p.0);
        let _ = writeln!(s, "| {task} | {} | {last:.4} | {} | {} | {} |", lambda.len(), e(super::locate::extrapolate_fold(&lambda)), e(super::locate::extrapolate_zero(&h)), e(super::locate::extrapolate_zero(&d)));
    }
}

/// The report for the diagram in `diagram_dir` (its `landmarks.json` and
/// `pressure/landmarks.json`, if they exist; `why_missing` says why not
/// otherwise).
pub fn report(diagram_dir: &Path, why_missing: Option<&str>, figures: &[super::figures::Claim]) -> String {
    let missing = why_missing.unwrap_or("the diagram was not computed");
    let lm = read_json(&diagram_dir.join("landmarks.json"));
    let plm = read_json(&diagram_dir.join("pressure").join("landmarks.json"));
    let get = |name: &str, key: &str| landmark(lm.as_ref(), missing, name, key);
    let pget = |name: &str, key: &str| landmark(plm.as_ref(), missing, name, key);
    let dimer = |key: &str| -> Result<(f64, f64), String> {
        let Some(lm) = &lm else { return Err(missing.to_string()) };
        let o = &lm["dimer_window"];
        match (o[key].as_f64(), o["uncertainty"][key].as_f64()) {
            (Some(v), Some(u)) => Ok((v, u)),
            _ => Err(o["method"].as_str().unwrap_or("not in landmarks.json").to_string()),
        }
    };
    let f = |x: f64| format!("{x}");
    let (cv, cs, kv, ks, dlo, dhi) = (f(paper::CUSP.0), f(paper::CUSP.1), f(paper::KINK.0), f(paper::KINK.1), f(paper::DIMER_WINDOW.0), f(paper::DIMER_WINDOW.1));
    // as printed (their last digit sets the rounding allowance): -8.0, not -8
    let printed = |x: f64| format!("{x:.1}");
    let (pcp, pcs, pkp, pks, pkp2) = (printed(paper::PRESSURE_CUSP.0), printed(paper::PRESSURE_CUSP.1), printed(paper::PRESSURE_KINK.0), f(paper::PRESSURE_KINK.1), printed(paper::PRESSURE_KINK_ALSO.0));
    let rows = [
        Line { what: "cusp (bifurcation point) V*", paper: &cv, computed: get("cusp", "volume") },
        Line { what: "cusp s12*", paper: &cs, computed: get("cusp", "s12") },
        Line { what: "kink (snap-in meets burst) V", paper: &kv, computed: get("kink", "volume") },
        Line { what: "kink s12", paper: &ks, computed: get("kink", "s12") },
        Line { what: "burst / snap-in crossover s12 (experiment and numerics, Fig. 6c)", paper: "0.12", computed: get("kink", "s12") },
        Line { what: "dimer window at s12 = 0, V min", paper: &dlo, computed: dimer("volume_min") },
        Line { what: "dimer window at s12 = 0, V max", paper: &dhi, computed: dimer("volume_max") },
    ];
    let prows = [
        Line { what: "kink P (first statement)", paper: &pkp, computed: pget("kink", "pressure") },
        Line { what: "kink P (second statement)", paper: &pkp2, computed: pget("kink", "pressure") },
        Line { what: "kink s12", paper: &pks, computed: pget("kink", "s12") },
        Line { what: "cusp P*", paper: &pcp, computed: pget("cusp", "pressure") },
        Line { what: "cusp s12*", paper: &pcs, computed: pget("cusp", "s12") },
    ];
    let mut s = String::new();
    let _ = writeln!(s, "# trimer reproduce: Semprebon et al., Phys. Rev. E 94, 012907 (2016)\n");
    let _ = writeln!(s, "theta0 = 5 deg, s13 = s23 = 0. Diagram: `{}`.\n", diagram_dir.display());
    if let Some(lm) = &lm
        && lm["partial"].as_bool() == Some(true)
    {
        let names: Vec<&str> = lm["unfinished_tasks"].as_array().map(|a| a.iter().filter_map(|x| x.as_str()).collect()).unwrap_or_default();
        let _ = writeln!(s, "**Partial:** computed from the finished families only; unfinished: {} (rerun the diagram with the same options to resume).\n", names.join(", "));
    }
    let _ = writeln!(s, "## Volume plane (Fig. 5c)\n");
    table(&mut s, &rows);
    let _ = writeln!(
        s,
        "\n## Pressure plane (Fig. 8 d-f), derived from the volume families\n\nThe pressure-controlled trimer ends at the first minimum of P along each volume family (its fold at fixed P) or where the volume-plane line ends it, whichever comes first (`diagram::lines::pressure_point`).\n"
    );
    table(&mut s, &prows);
    if !figures.is_empty() {
        let _ = writeln!(
            s,
            "\n## Forces and curvature (Figs. 6c, 7, 8, 9)\n\nThree bridges from the exact engine (`forces_bridges.csv`), trimer and dimer from the diagram's stable points (`forces_trimer.csv`), H at the trimer's decay (`curvature.csv`); `diagram::figures` says how each number is formed.\n"
        );
        let _ = writeln!(s, "| quantity | paper | computed | difference | verdict |\n|---|---|---|---|---|");
        for c in figures {
            let (v, d, t) = verdict_hinted(&Line { what: &c.what, paper: &c.paper, computed: c.computed.clone() }, "");
            let note = c.note.as_ref().map_or(String::new(), |n| format!("; {n}"));
            let _ = writeln!(s, "| {} | {} | {v} | {d} | {t}{note} |", c.what, c.paper);
        }
    }
    let _ = writeln!(s, "\n## Line points\n");
    lines_section(&mut s, diagram_dir, "volume plane");
    lines_section(&mut s, &diagram_dir.join("pressure"), "pressure plane");
    forecast_section(&mut s, diagram_dir);
    timing_section(&mut s, diagram_dir);
    let _ = writeln!(s, "\n## Not yet computed\n");
    let _ = writeln!(s, "- the dimer's pop-out line at s12 > 0 (dimer families exist at s12 = 0 only: the dimer window) and the dimer window in the pressure plane");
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
        let missing = report(t.path(), Some("the run stopped"), &[]);
        assert!(missing.contains("| cusp s12* | 0.22 | not computed | - | not computed: the run stopped |"), "{missing}");
        let lm = serde_json::json!({
            "cusp": {"volume": null, "s12": null, "uncertainty": {"volume": null, "s12": null}, "method": "not found: no snap-in family"},
            "kink": {"volume": 0.0935, "s12": 0.125, "uncertainty": {"volume": 0.002, "s12": 0.025}, "method": "between"},
            "dimer_window": {"s12": 0.0, "volume_min": null, "volume_max": null, "uncertainty": null, "method": "not computed: no dimer"},
        });
        std::fs::write(t.path().join("landmarks.json"), lm.to_string()).unwrap();
        let r = report(t.path(), None, &[]);
        assert!(r.contains("| kink s12 | 0.125 | 0.1250 +- 0.0250 | +0.0000 | agrees"), "{r}");
        // 0.0935 vs 0.09: 0.0035 > 0.002 + 0.005? no: agrees; and the cusp says why it is missing
        assert!(r.contains("| kink (snap-in meets burst) V | 0.09 | 0.0935 +- 0.0020 | +0.0035 | agrees"), "{r}");
        assert!(r.contains("not computed: not found: no snap-in family"), "{r}");
        assert!(r.contains("not computed: no dimer"), "{r}");
        // the pressure plane, a partial run and its timing records
        std::fs::create_dir_all(t.path().join("pressure")).unwrap();
        let plm = serde_json::json!({"kink": {"pressure": -8.3, "s12": 0.125, "uncertainty": {"pressure": 0.2, "s12": 0.025}, "method": "between"}, "cusp": {"method": "not found"}});
        std::fs::write(t.path().join("pressure").join("landmarks.json"), plm.to_string()).unwrap();
        let rec = |wall: f64, calls: usize| RunRecord {
            jobs: 1,
            shard: "1/1".into(),
            cores: 2,
            wall_s: wall,
            loadavg_start: Some(8.0),
            loadavg_end: Some(10.0),
            tasks: vec![TaskTime { task: "000_a".into(), wall_s: wall * 0.75, calls }, TaskTime { task: "001_b".into(), wall_s: wall * 0.25, calls }],
            outcome: "finished".into(),
        };
        rec(400.0, 2).append(t.path()).unwrap();
        rec(200.0, 2).append(t.path()).unwrap();
        assert_eq!(RunRecord::read_all(t.path()).len(), 2);
        let r = report(t.path(), None, &[]);
        // -8.3 +- 0.2 against -8.0 (+-0.05): 0.3 > 0.25 disagrees; against -8.5: agrees
        assert!(r.contains("| kink P (first statement) | -8.0 | -8.3000 +- 0.2000 | -0.3000 | DISAGREES"), "{r}");
        assert!(r.contains("| kink P (second statement) | -8.5 | -8.3000 +- 0.2000 | +0.2000 | agrees"), "{r}");
        // tasks 450 s and 150 s (8 calls in all): J = 1 600 s, J = 2 max(450, 300) = 450 s
        assert!(r.contains("Mean 75 s per solver call at a mean load average of 9.0 on 2 cores."), "{r}");
        assert!(r.contains("= 10m00s for J = 1, 7m30s for J = 2 at the same load; a cluster with one shard per task: 7m30s."), "{r}");
        // an unfinished family whose eigenvalue falls as 2 sqrt(V - 0.1): its fold forecast at V = 0.1
        std::fs::write(t.path().join("tasks.csv"), "task,fixed,end,points,reason\n001_s120.15,0.15,unfinished,3,\n").unwrap();
        let mut c = String::from("task,s12,volume,pressure,d,h,lambda\n");
        for v in [0.2, 0.18, 0.16] {
            c.push_str(&format!("001_s120.15,0.15,{v},-6,0.9,0.3,{}\n", 2.0 * f64::sqrt(v - 0.1)));
        }
        std::fs::write(t.path().join("curves.csv"), c).unwrap();
        let r = report(t.path(), None, &[]);
        assert!(r.contains("| 001_s120.15 | 3 | 0.1600 | V = 0.1000 +- 0.0000 | none ahead | none ahead |"), "{r}");
        let lm2 = serde_json::json!({"kink": {"volume": 0.2, "s12": 0.125, "uncertainty": {"volume": 0.01, "s12": 0.0}}});
        std::fs::write(t.path().join("landmarks.json"), lm2.to_string()).unwrap();
        assert!(report(t.path(), None, &[]).contains("| 0.2000 +- 0.0100 | +0.1100 | DISAGREES"));
    }
}
