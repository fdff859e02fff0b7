//! The diagram's output files, written from the task files alone (so a merge
//! of shards writes the bytes an unsharded run does), each atomically.

use std::path::Path;

use super::lines::{self, CurvePoint, FamilyResult, LinePoint};
use super::svg::{Marker, Plot, Series};
use super::{DiagramSpec, Plane, Task, task_path};
use crate::durable::AtomicFile;
use crate::error::{Result, TrimerError};
use crate::sweep;

/// Writes `text` to `path` whole or not at all.
pub(crate) fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.writer().write_all(text.as_bytes()).map_err(|e| TrimerError::io(path, e))?;
    f.commit()
}

/// `lines.csv` columns.
pub const LINES_COLUMNS: [&str; 12] =
    ["line", "s12", "volume", "pressure", "morphology_before", "morphology_after", "located", "uncertainty", "method", "bracket_stable", "bracket_failed", "task"];

/// `curves.csv` columns.
pub const CURVES_COLUMNS: [&str; 10] = ["task", "s12", "volume", "pressure", "d", "h", "lambda", "F12", "F13", "morphology"];

/// `tasks.csv` columns.
pub const TASKS_COLUMNS: [&str; 5] = ["task", "fixed", "end", "points", "reason"];

fn num(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| v.to_string())
}

fn csv_text(columns: &[&str], rows: impl IntoIterator<Item = Vec<String>>) -> String {
    let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
    w.write_record(columns).expect("in-memory CSV");
    for r in rows {
        w.write_record(&r).expect("in-memory CSV");
    }
    String::from_utf8(w.into_inner().expect("in-memory CSV")).expect("CSV is UTF-8")
}

fn line_row(p: &LinePoint) -> Vec<String> {
    vec![
        p.line.name().into(),
        p.s12.to_string(),
        num(p.volume),
        num(p.pressure),
        p.morphology_before.to_string(),
        p.morphology_after.clone(),
        p.located.into(),
        p.location.uncertainty.to_string(),
        p.location.method.to_string(),
        num(p.bracket.map(|b| b.stable)),
        num(p.bracket.map(|b| b.failed)),
        p.task.clone(),
    ]
}

fn curve_row(c: &CurvePoint) -> Vec<String> {
    vec![c.task.clone(), c.s12.to_string(), num(c.volume), num(c.pressure), num(c.trace.d), num(c.trace.h), num(c.trace.lambda), num(c.f12), num(c.f13), c.morphology.to_string()]
}

/// Reads every task's rows; all must be complete, unless `partial` (then an
/// unfinished or missing task gives its stable points so far and no line
/// point, and is named in the second list).
fn families(dir: &Path, tasks: &[Task], partial: bool) -> Result<(Vec<FamilyResult>, Vec<String>)> {
    let mut fams = Vec::new();
    let mut unfinished = Vec::new();
    for t in tasks {
        let path = task_path(dir, t);
        let rows = match sweep::read_rows(&path, &t.sweep) {
            Err(_) if partial && !path.exists() => Vec::new(),
            r => r?,
        };
        if !lines::complete(t, &rows) {
            if !partial {
                return Err(TrimerError::invalid("diagram", dir.display(), format!("task {} is not finished ({} rows): rerun the diagram (or that shard) to resume it", t.name, rows.len())));
            }
            let mut f = lines::family(t, &rows);
            f.line = None;
            f.outcome.end = "unfinished".into();
            unfinished.push(t.name.clone());
            fams.push(f);
            continue;
        }
        fams.push(lines::family(t, &rows));
    }
    lines::dimer_bottom(&mut fams);
    Ok((fams, unfinished))
}

/// Writes the final outputs of the diagram in `dir` from its task files.
pub(crate) fn finish(dir: &Path, spec: &DiagramSpec, tasks: &[Task]) -> Result<()> {
    write_outputs(dir, spec, tasks, false)
}

/// Writes the outputs from the task files; with `partial`, from the
/// finished tasks only (unfinished ones are listed in `tasks.csv` and
/// `landmarks.json`). A trimer volume-plane diagram also writes the pressure
/// plane derived from the same families into `DIR/pressure/`
/// ([`lines::pressure_point`]).
pub(crate) fn write_outputs(dir: &Path, spec: &DiagramSpec, tasks: &[Task], partial: bool) -> Result<()> {
    let (fams, unfinished) = families(dir, tasks, partial)?;
    write_plane(dir, spec, &fams, &unfinished)?;
    if spec.system == super::System::Trimer && spec.plane == Plane::Volume {
        let pdir = dir.join("pressure");
        std::fs::create_dir_all(&pdir).map_err(|e| TrimerError::io(&pdir, e))?;
        let pspec = DiagramSpec { plane: Plane::Pressure, ..spec.clone() };
        let pfams: Vec<FamilyResult> = fams.iter().map(|f| FamilyResult { line: if f.outcome.end == "unfinished" { None } else { lines::pressure_point(f) }, ..f.clone() }).collect();
        write_plane(&pdir, &pspec, &pfams, &unfinished)?;
    }
    Ok(())
}

fn write_plane(dir: &Path, spec: &DiagramSpec, fams: &[FamilyResult], unfinished: &[String]) -> Result<()> {
    let points: Vec<LinePoint> = fams.iter().filter_map(|f| f.line.clone()).collect();
    let curves: Vec<&CurvePoint> = fams.iter().flat_map(|f| f.curve.iter()).collect();
    write_atomic(&dir.join("lines.csv"), &csv_text(&LINES_COLUMNS, points.iter().map(line_row)))?;
    write_atomic(&dir.join("curves.csv"), &csv_text(&CURVES_COLUMNS, curves.iter().map(|c| curve_row(c))))?;
    let outcomes = fams.iter().map(|f| {
        let o = &f.outcome;
        vec![o.task.clone(), o.fixed.to_string(), o.end.clone(), o.points.to_string(), o.reason.chars().take(400).collect()]
    });
    write_atomic(&dir.join("tasks.csv"), &csv_text(&TASKS_COLUMNS, outcomes))?;
    let lm = lines::landmarks_of(spec.system, spec.plane, fams, spec.dimer_window != super::DimerWindow::Without);
    write_atomic(&dir.join("landmarks.json"), &(serde_json::to_string_pretty(&landmarks_json(spec, &lm, unfinished)).expect("JSON") + "\n"))?;
    write_atomic(&dir.join("diagram.svg"), &diagram_svg(spec, &points, &lm))?;
    for (name, what, f) in [("curves_d.svg", "d", (|c: &CurvePoint| c.trace.d) as fn(&CurvePoint) -> Option<f64>), ("curves_h.svg", "h", |c: &CurvePoint| c.trace.h)] {
        write_atomic(&dir.join(name), &curves_svg(spec, fams, what, f))?;
    }
    Ok(())
}

fn ctl(plane: Plane) -> &'static str {
    match plane {
        Plane::Volume => "volume",
        Plane::Pressure => "pressure",
    }
}

/// `landmarks.json`: cusp and kink with the plane's control and s12, the
/// dimer window, each with its uncertainty and method, and the paper's values.
fn landmarks_json(spec: &DiagramSpec, lm: &lines::Landmarks, unfinished: &[String]) -> serde_json::Value {
    let c = ctl(spec.plane);
    let one = |l: &lines::Landmark| {
        serde_json::json!({
            c: l.control,
            "s12": l.s12,
            "uncertainty": {c: l.control_uncertainty, "s12": l.s12_uncertainty},
            "method": l.method,
        })
    };
    let w = &lm.dimer_window;
    let (lo, hi) = (w.min.map(|l| l.value), w.max.map(|l| l.value));
    let u = serde_json::json!({format!("{c}_min"): w.min.map(|l| l.uncertainty), format!("{c}_max"): w.max.map(|l| l.uncertainty)});
    let why = &w.method;
    serde_json::json!({
        "system": spec.system,
        "plane": spec.plane,
        "theta_deg": spec.theta_deg,
        "cusp": one(&lm.cusp),
        "kink": one(&lm.kink),
        "dimer_window": {"s12": 0.0, format!("{c}_min"): lo, format!("{c}_max"): hi, "uncertainty": u, "method": why},
        "partial": !unfinished.is_empty(),
        "unfinished_tasks": unfinished,
        "paper": lines::paper_values(spec.plane),
    })
}

fn diagram_svg(spec: &DiagramSpec, points: &[LinePoint], lm: &lines::Landmarks) -> String {
    let c = ctl(spec.plane);
    let mut plot = Plot::new(format!("{:?} diagram, theta0 = {} deg ({} plane)", spec.system, spec.theta_deg, c).to_lowercase(), if spec.plane == Plane::Volume { "V" } else { "P" }, "s12");
    let mut kinds: Vec<lines::LineKind> = points.iter().map(|p| p.line).collect();
    kinds.dedup();
    let mut seen = Vec::new();
    for k in kinds {
        if seen.contains(&k) {
            continue;
        }
        seen.push(k);
        let mut pts: Vec<&LinePoint> = points.iter().filter(|p| p.line == k).collect();
        pts.sort_by(|a, b| a.s12.total_cmp(&b.s12));
        let xy: Vec<(f64, f64, f64, f64)> = pts
            .iter()
            .filter_map(|p| {
                let x = if spec.plane == Plane::Volume { p.volume } else { p.pressure }?;
                let (ex, ey) = if p.located == "s12" { (0.0, p.location.uncertainty) } else { (p.location.uncertainty, 0.0) };
                Some((x, p.s12, ex, ey))
            })
            .collect();
        plot.series.push(Series { label: k.name().into(), points: xy });
    }
    let mark = |l: &lines::Landmark, name: &str, symbol: &'static str| {
        l.control.zip(l.s12).map(|(x, y)| Marker { x, y, label: name.into(), symbol, hollow: false })
    };
    plot.markers.extend(mark(&lm.cusp, "cusp", "star"));
    plot.markers.extend(mark(&lm.kink, "kink", "diamond"));
    if spec.system == super::System::Trimer && spec.theta_deg == 5.0 {
        let (cusp, kink) = match spec.plane {
            Plane::Volume => (super::paper::CUSP, super::paper::KINK),
            Plane::Pressure => (super::paper::PRESSURE_CUSP, super::paper::PRESSURE_KINK),
        };
        let p = cusp;
        plot.markers.push(Marker { x: p.0, y: p.1, label: "cusp (paper)".into(), symbol: "star", hollow: true });
        let p = kink;
        plot.markers.push(Marker { x: p.0, y: p.1, label: "kink (paper)".into(), symbol: "diamond", hollow: true });
    }
    plot.render()
}

fn curves_svg(spec: &DiagramSpec, fams: &[FamilyResult], what: &str, f: fn(&CurvePoint) -> Option<f64>) -> String {
    let x_name = if spec.plane == Plane::Volume { "V" } else { "P" };
    let mut plot = Plot::new(format!("{what}({x_name}) of each family"), x_name, what);
    for fam in fams {
        let pts: Vec<(f64, f64, f64, f64)> = fam
            .curve
            .iter()
            .filter_map(|c| {
                let x = if spec.plane == Plane::Volume { c.volume } else { c.pressure }?;
                Some((x, f(c)?, 0.0, 0.0))
            })
            .collect();
        if !pts.is_empty() {
            let key = match (spec.system, spec.plane) {
                (super::System::Trimer, _) => "s12",
                (_, Plane::Volume) => "V",
                (_, Plane::Pressure) => "P",
            };
            plot.series.push(Series { label: format!("{key} = {}", fam.outcome.fixed), points: pts });
        }
    }
    plot.render()
}
