//! `trimer diagram` / `trimer merge` at CI size, on the exact engine's
//! two-bead bridge (its rupture line: a fold whose position is known to
//! 1e-12 from `axisym::rupture`): fold location and its uncertainty, the
//! output schema, shard + merge = unsharded (byte for byte), resume after a
//! crash, and the refusals. All instant.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use trimer::axisym::{self, Branch};
use trimer::diagram::locate::{self, Method};
use trimer::diagram::progress::{Progress, Silent};
use trimer::diagram::trace::Traced;
use trimer::diagram::{self, DiagramSpec, Engines, Plane, Resolution, RunOptions, Shard, System, Task, TaskRunner};
use trimer::evolver::EvolverOptions;
use trimer::scene::{Control, Morphology, Scene};
use trimer::solution::EngineKind;
use trimer::sweep::{self, AxisymSweep, Converged, PointFailure, SweepSolver, SweepSummary};
use trimer::{Result, TrimerError};

fn spec(plane: Plane) -> DiagramSpec {
    DiagramSpec { system: System::Bridge, plane, theta_deg: 5.0, resolution: Resolution::Coarse, values: None, engine_settings: None, dimer_window: Default::default() }
}

fn engines() -> Engines {
    Engines::for_system(System::Bridge, &EvolverOptions::default()).unwrap()
}

fn run(spec: &DiagramSpec, dir: &Path, shard: Shard, jobs: usize, runner: &dyn TaskRunner) -> Result<diagram::RunSummary> {
    diagram::run(spec, dir, RunOptions { jobs, shard }, runner, Arc::new(Silent))
}

/// Every regular file under `dir` (relative path -> bytes), the lock file
/// and the timing records (`tasks/NAME.times.csv`: wall and CPU seconds,
/// not outputs; a merge does not copy them) left out.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(base: &Path, d: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else if p.file_name().unwrap() != ".lock" && !p.to_str().unwrap().ends_with(".times.csv") {
                out.insert(p.strip_prefix(base).unwrap().to_path_buf(), std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn csv_rows(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    r.records().map(|rec| h.iter().zip(rec.unwrap().iter()).map(|(k, v)| (k.to_string(), v.to_string())).collect()).collect()
}

/// The rupture fold of the exact bridge: every volume's located gap is
/// within its stated uncertainty of the true rupture gap, located by the
/// eigenvalue extrapolation, and known better than the bisection bracket.
#[test]
fn the_rupture_fold_is_located_within_its_uncertainty() {
    let t = tempfile::tempdir().unwrap();
    let s = run(&spec(Plane::Volume), t.path(), Shard::WHOLE, 2, &engines()).unwrap();
    assert!(s.outputs_written && s.tasks_total == 5, "{s:?}");
    let rows = csv_rows(&t.path().join("lines.csv"));
    assert_eq!(rows.len(), 5);
    for r in rows {
        let v: f64 = r["volume"].parse().unwrap();
        let s12: f64 = r["s12"].parse().unwrap();
        let u: f64 = r["uncertainty"].parse().unwrap();
        let exact = axisym::rupture(v, 5f64.to_radians()).unwrap().rupture_gap;
        assert_eq!((r["line"].as_str(), r["located"].as_str(), r["method"].as_str()), ("rupture", "s12", "eigenvalue_extrapolation"));
        assert!((s12 - exact).abs() <= u, "V {v}: located {s12} +- {u}, exact {exact}");
        let (lo, hi): (f64, f64) = (r["bracket_stable"].parse().unwrap(), r["bracket_failed"].parse().unwrap());
        assert!(lo <= exact && exact <= hi, "the bracket holds the fold");
        assert!(u < 0.5 * (hi - lo), "V {v}: the extrapolation ({u}) beats the bracket ({})", hi - lo);
        assert_eq!((r["morphology_before"].as_str(), r["morphology_after"].as_str()), ("bridge", "none"));
    }
}

/// Paper resolution (20 volumes from 1e-3 to 0.2, 32 grid steps,
/// bisection to 1e-6): every rupture gap within its uncertainty (measured:
/// errors 1e-9 to 6e-8, at most 0.58 of the claimed uncertainty; 738 solver
/// calls, 4.0 s with --jobs 1 and 3.2 s with --jobs 2 on the shared machine).
#[test]
fn the_rupture_line_at_paper_resolution() {
    let t = tempfile::tempdir().unwrap();
    run(&DiagramSpec { resolution: Resolution::Paper, ..spec(Plane::Volume) }, t.path(), Shard::WHOLE, 2, &engines()).unwrap();
    let rows = csv_rows(&t.path().join("lines.csv"));
    assert_eq!(rows.len(), 20);
    for r in rows {
        let (v, s12, u): (f64, f64, f64) = (r["volume"].parse().unwrap(), r["s12"].parse().unwrap(), r["uncertainty"].parse().unwrap());
        let exact = axisym::rupture(v, 5f64.to_radians()).unwrap().rupture_gap;
        assert!((s12 - exact).abs() <= u && u < 1e-6, "V {v}: {s12} +- {u}, exact {exact}");
    }
}

/// The same fold from grid points alone (no bracket), with the indicator
/// the diagram uses (dV/dr_n r_n / V of the exact bridge at fixed V).
#[test]
fn the_rupture_fold_from_three_stable_points() {
    let v = 0.05;
    let exact = axisym::rupture(v, 5f64.to_radians()).unwrap().rupture_gap;
    let family: Vec<(f64, f64)> = [0.30, 0.34, 0.37]
        .iter()
        .map(|&s| {
            let b = axisym::solve_bridge(s, 5f64.to_radians(), Control::Volume(v), Branch::Stable).unwrap();
            (s, b.dvolume_dneck * b.neck_radius / b.volume)
        })
        .collect();
    let l = locate::fold(&family, None).unwrap();
    assert_eq!(l.method, Method::EigenvalueExtrapolation);
    assert!((l.value - exact).abs() <= l.uncertainty && (l.value - exact).abs() < 1e-3 && l.uncertainty < 2e-2, "{l:?} vs {exact}");
    // the same from the two last only: a cruder estimate, still honest
    let l2 = locate::fold(&family[1..], None).unwrap();
    assert!((l2.value - exact).abs() <= l2.uncertainty, "{l2:?} vs {exact}");
}

/// The analytic toy family lambda = a sqrt(Vc - V) (1 + c sqrt(Vc - V)),
/// walked downwards in V from Vc + 0.05, Vc + 0.03, Vc + 0.015: the fold
/// within its uncertainty while the correction c sqrt(Vc - V) stays below
/// about 35 % at the points used (at c = 4, a 90 % correction, the error was
/// 1.5x the claimed uncertainty: outside the square-root regime only the
/// bisection bracket is to be trusted), and exact without the correction.
#[test]
fn the_toy_fold_is_found_within_its_uncertainty() {
    for (a, vc, c) in [(2.0, 0.0937, 0.0), (2.0, 0.0937, 1.5), (0.3, 0.125, -0.5), (5.0, 0.2, 1.0)] {
        let lam = |v: f64| a * (v - vc).sqrt() * (1.0 + c * (v - vc).sqrt());
        let pts: Vec<(f64, f64)> = [vc + 0.05, vc + 0.03, vc + 0.015].iter().map(|&v| (v, lam(v))).collect();
        let l = locate::fold(&pts, None).unwrap();
        assert!((l.value - vc).abs() <= l.uncertainty.max(1e-12), "a {a} c {c}: {l:?} vs {vc}");
        if c == 0.0 {
            assert!((l.value - vc).abs() < 1e-12);
        }
        // with the bisection bracket (vc + 0.015, vc + 0.010) it stays inside
        let b = locate::Bracket { stable: vc + 0.015, failed: vc - 0.005 };
        let lb = locate::fold(&pts, Some(b)).unwrap();
        assert!((lb.value - vc).abs() <= lb.uncertainty.max(1e-12) && lb.uncertainty <= 0.01, "{lb:?}");
    }
}

/// The pressure plane: the fold at fixed P (dP/dr_n -> 0) against a direct
/// bisection of the exact engine's existence, and the schema's pressure keys.
#[test]
fn the_pressure_plane_folds_and_schema() {
    let t = tempfile::tempdir().unwrap();
    run(&spec(Plane::Pressure), t.path(), Shard::WHOLE, 1, &engines()).unwrap();
    let rows = csv_rows(&t.path().join("lines.csv"));
    assert_eq!(rows.len(), 4);
    for r in rows {
        let p: f64 = r["pressure"].parse().unwrap();
        let (s12, u): (f64, f64) = (r["s12"].parse().unwrap(), r["uncertainty"].parse().unwrap());
        let exists = |s: f64| axisym::solve_bridge(s, 5f64.to_radians(), Control::Pressure(p), Branch::Stable).is_ok();
        let (mut lo, mut hi) = (0.0, 1.0);
        while hi - lo > 1e-10 {
            let m = 0.5 * (lo + hi);
            if exists(m) { lo = m } else { hi = m }
        }
        assert!((s12 - lo).abs() <= u.max(1e-9), "P {p}: {s12} +- {u}, exact {lo}");
    }
    let lm: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(t.path().join("landmarks.json")).unwrap()).unwrap();
    for k in ["cusp", "kink"] {
        assert!(lm[k].get("pressure").is_some() && lm[k]["uncertainty"].get("pressure").is_some() && lm[k].get("s12").is_some(), "{lm}");
    }
    assert!(lm["dimer_window"].get("pressure_min").is_some() && lm["dimer_window"]["s12"] == 0.0);
}

/// The files and columns an unsharded run writes.
#[test]
fn the_outputs_have_their_schema() {
    let t = tempfile::tempdir().unwrap();
    run(&spec(Plane::Volume), t.path(), Shard::WHOLE, 2, &engines()).unwrap();
    for f in ["diagram.json", "lines.csv", "landmarks.json", "tasks.csv", "curves.csv", "diagram.svg", "curves_d.svg", "curves_h.svg"] {
        assert!(t.path().join(f).is_file(), "{f}");
    }
    let header = std::fs::read_to_string(t.path().join("lines.csv")).unwrap().lines().next().unwrap().to_string();
    assert_eq!(header, "line,s12,volume,pressure,morphology_before,morphology_after,located,uncertainty,method,bracket_stable,bracket_failed,task");
    let curves = csv_rows(&t.path().join("curves.csv"));
    assert!(curves.len() >= 5 * 5, "{}", curves.len());
    assert!(curves.iter().all(|c| c["lambda"].parse::<f64>().unwrap() > 0.0), "stable points carry a positive fold indicator");
    let lm: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(t.path().join("landmarks.json")).unwrap()).unwrap();
    for k in ["cusp", "kink"] {
        let o = &lm[k];
        assert!(o.get("volume").is_some() && o.get("s12").is_some() && o["uncertainty"].get("volume").is_some() && o["method"].is_string(), "{lm}");
    }
    assert_eq!(lm["dimer_window"]["s12"], 0.0);
    assert!(lm["dimer_window"].get("volume_min").is_some() && lm["dimer_window"].get("volume_max").is_some());
    assert_eq!(lm["paper"]["kink"]["s12"], 0.125);
    let svg = std::fs::read_to_string(t.path().join("diagram.svg")).unwrap();
    roxmltree::Document::parse(&svg).expect("diagram.svg is well-formed XML");
    assert!(svg.contains(">rupture<"), "the line is labelled");
    let tasks = csv_rows(&t.path().join("tasks.csv"));
    assert!(tasks.iter().all(|r| r["end"] == "line"), "{tasks:?}");
    assert_eq!((lm["partial"].as_bool(), lm["unfinished_tasks"].as_array().map(Vec::len)), (Some(false), Some(0)));
    assert!(!t.path().join("pressure").exists(), "the derived pressure plane is the trimer's");
}

/// A snapshot of an unfinished run (`merge --partial`): the outputs of the
/// finished tasks, the unfinished ones named in tasks.csv and
/// landmarks.json; the finished tasks' line points are those of the whole
/// run. Without --partial the same merge is refused.
#[test]
fn a_partial_merge_reports_the_finished_tasks() {
    let t = tempfile::tempdir().unwrap();
    let (whole, snap) = (t.path().join("whole"), t.path().join("snap"));
    let sp = spec(Plane::Volume);
    run(&sp, &whole, Shard::WHOLE, 2, &engines()).unwrap();
    let full = csv_rows(&whole.join("lines.csv"));
    // one task missing, one cut after its first row (as a killed run leaves them)
    let names: Vec<String> = sp.tasks().unwrap().iter().map(|t| t.name.clone()).collect();
    std::fs::remove_file(whole.join("tasks").join(format!("{}.csv", names[1]))).unwrap();
    let cut = whole.join("tasks").join(format!("{}.csv", names[3]));
    let text = std::fs::read_to_string(&cut).unwrap();
    let keep: Vec<&str> = text.lines().take(3).collect();
    std::fs::write(&cut, keep.join("\n") + "\n").unwrap();
    assert!(diagram::merge(std::slice::from_ref(&whole), &snap).is_err(), "unfinished tasks refused without --partial");
    let snap2 = t.path().join("snap2");
    diagram::merge_with(std::slice::from_ref(&whole), &snap2, true).unwrap();
    let lm: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(snap2.join("landmarks.json")).unwrap()).unwrap();
    assert_eq!(lm["partial"], true);
    assert_eq!(lm["unfinished_tasks"], serde_json::json!([names[1], names[3]]));
    let lines = csv_rows(&snap2.join("lines.csv"));
    let expect: Vec<_> = full.iter().filter(|r| r["task"] != names[1] && r["task"] != names[3]).cloned().collect();
    assert_eq!(lines, expect);
    let tasks = csv_rows(&snap2.join("tasks.csv"));
    assert_eq!(tasks.iter().filter(|r| r["end"] == "unfinished").map(|r| r["task"].clone()).collect::<Vec<_>>(), vec![names[1].clone(), names[3].clone()]);
}

/// Shards 1/2 and 2/2, merged, are the unsharded run byte for byte (every
/// file, the task files included); a shard alone writes no diagram.
#[test]
fn shards_merged_equal_the_unsharded_run() {
    let t = tempfile::tempdir().unwrap();
    let (whole, a, b, merged) = (t.path().join("whole"), t.path().join("a"), t.path().join("b"), t.path().join("merged"));
    let sp = DiagramSpec { values: Some(vec![0.004, 0.01, 0.03, 0.06, 0.1, 0.15, 0.2]), ..spec(Plane::Volume) };
    run(&sp, &whole, Shard::WHOLE, 2, &engines()).unwrap();
    let sa = run(&sp, &a, Shard { k: 1, n: 2 }, 1, &engines()).unwrap();
    let sb = run(&sp, &b, Shard { k: 2, n: 2 }, 2, &engines()).unwrap();
    assert_eq!((sa.tasks_in_shard, sb.tasks_in_shard, sa.outputs_written), (4, 3, false));
    assert!(!a.join("lines.csv").exists());
    diagram::merge(&[b.clone(), a.clone()], &merged).unwrap();
    let (w, m) = (files(&whole), files(&merged));
    assert_eq!(w.keys().collect::<Vec<_>>(), m.keys().collect::<Vec<_>>());
    for (k, v) in &w {
        assert!(m[k] == *v, "{} differs", k.display());
    }
    assert_eq!(csv_rows(&merged.join("lines.csv")).len(), 7);
    // a missing shard, a shard twice, another diagram: refused
    assert!(matches!(diagram::merge(std::slice::from_ref(&a), &t.path().join("m2")), Err(TrimerError::InvalidInput { .. })));
    assert!(matches!(diagram::merge(&[a.clone(), a.clone()], &t.path().join("m3")), Err(TrimerError::InvalidInput { .. })));
    let other = t.path().join("other");
    run(&DiagramSpec { theta_deg: 10.0, ..sp.clone() }, &other, Shard { k: 2, n: 2 }, 1, &engines()).unwrap();
    assert!(matches!(diagram::merge(&[a.clone(), other], &t.path().join("m4")), Err(TrimerError::InvalidInput { .. })));
}

/// The exact bridge solver, stopped by a simulated crash (a solver error)
/// once `left` calls are used up.
struct Crashing {
    left: Arc<AtomicUsize>,
}

impl SweepSolver for Crashing {
    type Hint = <AxisymSweep as SweepSolver>::Hint;
    fn engine(&self) -> EngineKind {
        EngineKind::Axisym
    }
    fn supports(&self, m: Morphology) -> Result<()> {
        AxisymSweep.supports(m)
    }
    fn solve_point(&mut self, scene: &Scene, hint: Option<&Self::Hint>) -> std::result::Result<Converged<Self::Hint>, PointFailure> {
        if self.left.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| n.checked_sub(1)).is_err() {
            return Err(PointFailure::Error(TrimerError::NotConverged { reason: "simulated crash".into() }));
        }
        AxisymSweep.solve_point(scene, hint)
    }
    fn encode_hint(&self, h: &Self::Hint) -> String {
        AxisymSweep.encode_hint(h)
    }
    fn decode_hint(&self, t: &str) -> Option<Self::Hint> {
        AxisymSweep.decode_hint(t)
    }
}

struct CrashAfter(Arc<AtomicUsize>);

impl TaskRunner for CrashAfter {
    fn run(&self, task: &Task, out: &Path, progress: Arc<dyn Progress>) -> Result<SweepSummary> {
        sweep::run(&task.sweep, &mut Traced::new(Crashing { left: self.0.clone() }, progress, &task.name), out)
    }
}

/// A run that crashes part-way keeps every finished point; the rerun
/// resumes them (no recomputation of kept rows) and ends with the bytes of
/// an uninterrupted run.
#[test]
fn a_crashed_run_resumes_and_loses_no_point() {
    let t = tempfile::tempdir().unwrap();
    let (clean, crashed) = (t.path().join("clean"), t.path().join("crashed"));
    let sp = spec(Plane::Volume);
    run(&sp, &clean, Shard::WHOLE, 1, &engines()).unwrap();
    let e = run(&sp, &crashed, Shard::WHOLE, 1, &CrashAfter(Arc::new(AtomicUsize::new(23)))).unwrap_err();
    assert!(matches!(e, TrimerError::NotConverged { .. }), "{e}");
    assert!(!crashed.join("lines.csv").exists(), "no diagram from an unfinished run");
    let kept: usize = sp.tasks().unwrap().iter().map(|t| sweep::read_rows(&crashed.join("tasks").join(format!("{}.csv", t.name)), &t.sweep).map_or(0, |r| r.len())).sum();
    assert!(kept >= 10, "the finished points of the crashed run are in its files: {kept}");
    // every kept row is a row of the uninterrupted run
    for task in sp.tasks().unwrap() {
        let name = format!("tasks/{}.csv", task.name);
        if let Ok(text) = std::fs::read_to_string(crashed.join(&name)) {
            let full = std::fs::read_to_string(clean.join(&name)).unwrap();
            assert!(full.starts_with(&text), "{name}: the crashed file is a prefix of the clean one");
        }
    }
    let s = run(&sp, &crashed, Shard::WHOLE, 2, &engines()).unwrap();
    assert_eq!(s.resumed_rows, kept);
    assert_eq!(files(&clean), files(&crashed));
    // a second rerun computes nothing
    let again = run(&sp, &crashed, Shard::WHOLE, 2, &engines()).unwrap();
    assert_eq!((again.new_rows, again.solver_calls), (0, 0));
}

/// Refused before any work: the trimer's pressure plane, a bad shard, a
/// directory holding another diagram, values out of range.
#[test]
fn bad_requests_are_refused_before_any_work() {
    let t = tempfile::tempdir().unwrap();
    let trimer_p = DiagramSpec { system: System::Trimer, ..spec(Plane::Pressure) };
    let d = t.path().join("p");
    assert!(matches!(run(&trimer_p, &d, Shard::WHOLE, 1, &engines()), Err(TrimerError::Unsupported { .. })));
    assert!(!d.exists(), "nothing was created");
    for bad in ["0/2", "3/2", "2", "a/b", "1/0"] {
        assert!(bad.parse::<Shard>().is_err(), "{bad}");
    }
    assert_eq!("2/8".parse::<Shard>().unwrap(), Shard { k: 2, n: 8 });
    let d = t.path().join("d");
    run(&spec(Plane::Volume), &d, Shard::WHOLE, 1, &engines()).unwrap();
    let e = run(&DiagramSpec { theta_deg: 20.0, ..spec(Plane::Volume) }, &d, Shard::WHOLE, 1, &engines()).unwrap_err();
    assert!(matches!(e, TrimerError::InvalidInput { ref field, .. } if field == "out"), "{e}");
    for values in [vec![-0.1], vec![0.1, 0.1], vec![]] {
        assert!(matches!(spec(Plane::Volume).clone().validated().and_then(|s| DiagramSpec { values: Some(values.clone()), ..s }.validated()), Err(TrimerError::InvalidInput { .. })), "{values:?}");
    }
    assert!(run(&spec(Plane::Volume), &t.path().join("j"), Shard::WHOLE, 0, &engines()).is_err());
}

/// The command line: a bridge diagram, a shard and a merge; exit 2 for a bad shard.
#[test]
fn the_cli_runs_shards_and_merges() {
    let t = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_trimer");
    let go = |args: &[&str]| Command::new(bin).args(args).output().unwrap();
    let (a, b, m, w) = (t.path().join("a"), t.path().join("b"), t.path().join("m"), t.path().join("w"));
    let out = go(&["diagram", "--system", "bridge", "--out", w.to_str().unwrap(), "--jobs", "2"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("points") && err.contains("tasks done") && err.contains("left ~"), "progress on stderr: {err}");
    for (k, d) in [("1/2", &a), ("2/2", &b)] {
        assert!(go(&["diagram", "--system", "bridge", "--shard", k, "--out", d.to_str().unwrap()]).status.success());
    }
    assert!(go(&["merge", a.to_str().unwrap(), b.to_str().unwrap(), "--out", m.to_str().unwrap()]).status.success());
    assert_eq!(std::fs::read(w.join("lines.csv")).unwrap(), std::fs::read(m.join("lines.csv")).unwrap());
    assert_eq!(go(&["diagram", "--system", "bridge", "--shard", "3/2", "--out", "x"]).status.code(), Some(2));
    assert_eq!(go(&["diagram", "--plane", "pressure", "--out", t.path().join("p").to_str().unwrap()]).status.code(), Some(2), "trimer pressure plane refused");
}

/// `--export-mesh-dir`: each task's grid points write their surfaces to
/// DIR/TASK/point-NNNN.EXT (NNNN the row in tasks/TASK.csv); shards writing
/// into one DIR give the files of an unsharded run, byte for byte, and the
/// diagram itself is the one a run without meshes writes. Every liquid
/// vertex is outside the beads, and the bridge spans the gap.
#[test]
fn a_diagram_writes_one_mesh_per_point_named_by_task_and_row() {
    use trimer::export::MeshFormat;
    let t = tempfile::tempdir().unwrap();
    let sp = DiagramSpec { values: Some(vec![0.02, 0.1]), ..spec(Plane::Volume) };
    let (plain, whole, sharded) = (t.path().join("plain"), t.path().join("whole"), t.path().join("sharded"));
    let (m_whole, m_sharded) = (t.path().join("m_whole"), t.path().join("m_sharded"));
    run(&sp, &plain, Shard::WHOLE, 1, &engines()).unwrap();
    run(&sp, &whole, Shard::WHOLE, 2, &engines().exporting_meshes(&m_whole, MeshFormat::Obj).unwrap()).unwrap();
    assert_eq!(files(&plain), files(&whole), "meshes change no result");
    let (a, b, merged) = (sharded.join("a"), sharded.join("b"), sharded.join("merged"));
    run(&sp, &a, Shard { k: 1, n: 2 }, 1, &engines().exporting_meshes(&m_sharded, MeshFormat::Obj).unwrap()).unwrap();
    run(&sp, &b, Shard { k: 2, n: 2 }, 1, &engines().exporting_meshes(&m_sharded, MeshFormat::Obj).unwrap()).unwrap();
    diagram::merge(&[a, b], &merged).unwrap();
    let meshes = files(&m_whole);
    assert!(meshes == files(&m_sharded), "shards into one DIR give the unsharded files");
    let mut expected = Vec::new();
    for task in sp.tasks().unwrap() {
        let rows = sweep::read_rows(&whole.join("tasks").join(format!("{}.csv", task.name)), &task.sweep).unwrap();
        let points: Vec<&sweep::Row> = rows.iter().filter(|r| r.kind == sweep::RowKind::Point).collect();
        assert!(points.len() >= 3 && rows.len() > points.len(), "{}: {rows:?}", task.name);
        for p in points {
            let name = PathBuf::from(&task.name).join(format!("point-{:04}.obj", p.row));
            let text = String::from_utf8(meshes[&name].clone()).unwrap();
            let gap = p.s12;
            let liquid = text.split("o bead1").next().unwrap();
            let vs: Vec<Vec<f64>> = liquid.lines().filter_map(|l| l.strip_prefix("v ")).map(|l| l.split_whitespace().map(|w| w.parse().unwrap()).collect()).collect();
            assert!(vs.len() > 100 && text.contains("o bead2"), "{}", name.display());
            let c = 1.0 + gap / 2.0;
            for v in &vs {
                for x in [-c, c] {
                    let d = ((v[0] - x).powi(2) + v[1].powi(2) + v[2].powi(2)).sqrt();
                    assert!(d >= 1.0 - 1e-6, "{}: vertex {v:?} inside a bead ({d})", name.display());
                }
            }
            let (lo, hi) = vs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v[0]), h.max(v[0])));
            assert!(lo < -gap / 2.0 && hi > gap / 2.0, "{}: spans {lo}..{hi}", name.display());
            expected.push(name);
        }
    }
    expected.sort();
    assert_eq!(meshes.keys().cloned().collect::<Vec<_>>(), expected, "one file per point, nothing else");
    // the CLI: the default format, a refused file as DIR, --mesh-format alone refused
    let bin = env!("CARGO_BIN_EXE_trimer");
    let go = |args: &[&str]| Command::new(bin).args(args).output().unwrap();
    let (o, m) = (t.path().join("cli"), t.path().join("cli_m"));
    let out = go(&["diagram", "--system", "bridge", "--values", "0.05", "--out", o.to_str().unwrap(), "--export-mesh-dir", m.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let task = std::fs::read_dir(&m).unwrap().next().unwrap().unwrap().path();
    assert!(task.join("point-0000.vtu").exists() && task.join("point-0000.beads.vtu").exists(), "{}", task.display());
    let file = t.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let out = go(&["diagram", "--system", "bridge", "--values", "0.05", "--out", t.path().join("never").to_str().unwrap(), "--export-mesh-dir", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!t.path().join("never").exists(), "refused before any work");
    assert_eq!(go(&["diagram", "--system", "bridge", "--out", t.path().join("x").to_str().unwrap(), "--mesh-format", "obj"]).status.code(), Some(2));
}

/// Every solver call of a diagram leaves a line in its task's timing file
/// (control value, wall and CPU seconds, outcome), and `bench diagram`
/// reads them back into the --jobs model: one worker takes the sum of the
/// tasks, more workers never less than the longest task.
#[test]
fn a_diagram_records_per_point_times_for_the_jobs_model() {
    use trimer::diagram::timing;
    let t = tempfile::tempdir().unwrap();
    let sp = DiagramSpec { values: Some(vec![0.01, 0.05, 0.1]), ..spec(Plane::Volume) };
    let s = run(&sp, t.path(), Shard::WHOLE, 2, &engines()).unwrap();
    let names: Vec<String> = sp.tasks().unwrap().iter().map(|t| t.name.clone()).collect();
    let mut calls = 0;
    for n in &names {
        let rows = timing::read(&timing::times_path(&t.path().join("tasks").join(format!("{n}.csv")))).unwrap();
        assert!(!rows.is_empty() && rows.iter().all(|r| r.control == "volume" && r.wall_s >= 0.0 && r.cpu_s == 0.0), "{n}: {rows:?}");
        assert!(rows.iter().any(|r| r.outcome == "point") && rows.iter().any(|r| r.outcome != "point"), "{n}: points and the decay");
        calls += rows.len();
    }
    assert_eq!(calls, s.solver_calls);
    let text = timing::bench_text(t.path()).unwrap();
    let model: Vec<Vec<String>> = text.lines().filter(|l| l.starts_with("wall,")).map(|l| l.split(',').map(str::to_string).collect()).collect();
    assert_eq!(model.iter().map(|r| r[1].as_str()).collect::<Vec<_>>(), ["1", "2", "4", "8"], "{text}");
    for r in &model {
        let (p, c, i): (f64, f64, f64) = (r[2].parse().unwrap(), r[3].parse().unwrap(), r[4].parse().unwrap());
        assert!(p >= c && p + 0.01 >= i, "{text}");
    }
    assert!(text.lines().filter(|l| l.ends_with(",timing file")).count() == names.len(), "{text}");
}
