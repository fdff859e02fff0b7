//! Per-point cost of a diagram and what it predicts for `--jobs N`: owns the
//! timing file `DIR/tasks/NAME.times.csv` (one line per solver call of the
//! task, appended by [`super::trace::Traced`] after the call: the control
//! value, wall and evolver CPU seconds, how the point started, its
//! outcome), reading it back, and `trimer bench diagram`'s model.
//!
//! The timing file is a record, not an output: the task files and
//! everything derived from them stay deterministic, and a merge does not
//! copy it. CPU is the evolver processes' user + system time
//! ([`crate::evolver::runner::thread_child_cpu_s`]: each task runs on one
//! thread), so it does not depend on the machine's load; wall does.
//!
//! # The `--jobs` model
//! Tasks are independent (one family or dimer walk each), the points of a
//! task sequential (each warm-starts from the one before). The executor
//! hands tasks to `N` workers in task order as they free up, so with task
//! durations T_i the predicted time is that list schedule's makespan; it
//! lies between the two bounds printed beside it: the critical path max T_i
//! (no number of cores beats the longest task) and the ideal sum T_i / N.
//! Each is given from wall times (as they were, at the recorded load) and
//! from CPU times (an unloaded core per worker, evolver's share only).
//!
//! Directories written before the timing file existed (sessions 8-9) have
//! per-point times only indirectly. Then, per task: the `runs.jsonl`
//! records' per-task wall time (summed over the invocations; no CPU), else
//! the modification times of the stored warm-start dumps
//! (`tasks/NAME.csv.warm/ROW.dmp`, each written as its row finished): the
//! differences between consecutive rows are the rows' wall times; the
//! first row's and any difference over [`STOP_GAP_S`] (the run was stopped
//! and resumed later) are not known and are set to the median of the
//! task's other rows. Each task says which source it used.
//!
//! # Measured (session 10, `trimer bench diagram`, read-only)
//! Both directories predate the timing file, so wall times only, taken at
//! load 6-14 on the shared 2-core machine (two workers), not on 2 free
//! cores:
//! - `/work/runs/window11/out` (`--dimer-window only`, `runs.jsonl`):
//!   dimer up 4062 s (5 calls), down 3480 s (4 calls); predicted --jobs 1
//!   2.10 h, 2 and more 1.13 h (the walk up is the critical path; the run
//!   itself took 1.13 h with 2 jobs).
//! - `/work/runs/cusp11/out` (six coarse trimer families, warm-dump
//!   mtimes; its dimer tasks have no record): s12 0.1 2763 s (7 rows), 0.15
//!   2533 s (4), 0.2 1056 s (3), 0.25 590 s (5), 0.05 1582 s (7), 0.3 676 s
//!   (3); --jobs 1 2.56 h, 2 1.37 h, 4 and 8 0.77 h (s12 0.1 the critical
//!   path).
//! - Together (the coarse diagram with the dimer window, cold dimer
//!   points, task order as the diagram's: families, then the two walks):
//!   --jobs 1 4.65 h, 2 2.34 h, 4 1.61 h, 8 1.13 h; 2 cores are about 8x
//!   over the 30 min. With warm dimer points (0.38 of a cold
//!   point's CPU, [`crate::sweep::dimer`]) the stable points get cheap, but
//!   each walk's end (pop-out, failures) is retried cold after the warm
//!   attempt, so the walk up falls to about 0.8 of its cold cost and the
//!   walk down (one stable point before its failures) stays about even.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use crate::error::{Result, TrimerError};

/// A gap between consecutive stored rows longer than this is read as a
/// stopped and resumed run, not a point (twice the diagram's default
/// per-run timeout: a point is at most a warm and a cold run).
pub const STOP_GAP_S: f64 = 2.0 * super::DEFAULT_TIMEOUT.as_secs() as f64;

/// The header of a timing file.
const HEADER: &str = "call,control,value,s12,wall_s,cpu_s,start,outcome";

/// One solver call of a task.
#[derive(Clone, Debug, PartialEq)]
pub struct PointTime {
    /// `volume` or `pressure`, and its value; the family's s12.
    pub control: &'static str,
    pub value: f64,
    pub s12: f64,
    pub wall_s: f64,
    pub cpu_s: f64,
    /// `cold`, `warm`, `warm_then_cold`, or empty when the solver does not say.
    pub start: String,
    /// `point`, a decay kind (`snap_in`, `solver_failed`, ...) or `error`.
    pub outcome: String,
}

/// The timing file of the task file `task_csv` (`tasks/NAME.csv` ->
/// `tasks/NAME.times.csv`).
pub fn times_path(task_csv: &Path) -> PathBuf {
    task_csv.with_extension("times.csv")
}

/// Appends one call to `path` (with the header when the file is new).
pub fn append(path: &Path, t: &PointTime) -> Result<()> {
    use std::io::Write;
    let new = !path.exists();
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(|e| TrimerError::io(path, e))?;
    let calls = if new { 0 } else { read(path).map(|v| v.len()).unwrap_or(0) };
    let mut line = String::new();
    if new {
        line.push_str(HEADER);
        line.push('\n');
    }
    line.push_str(&format!("{calls},{},{},{},{:.3},{:.3},{},{}\n", t.control, t.value, t.s12, t.wall_s, t.cpu_s, t.start, t.outcome));
    f.write_all(line.as_bytes()).map_err(|e| TrimerError::io(path, e))
}

/// The calls of a timing file (lines that do not parse are skipped: a
/// line cut by a kill).
pub fn read(path: &Path) -> Result<Vec<PointTime>> {
    let text = std::fs::read_to_string(path).map_err(|e| TrimerError::io(path, e))?;
    Ok(text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let w: Vec<&str> = l.split(',').collect();
            if w.len() != 8 {
                return None;
            }
            let control = match w[1] {
                "volume" => "volume",
                "pressure" => "pressure",
                _ => return None,
            };
            Some(PointTime { control, value: w[2].parse().ok()?, s12: w[3].parse().ok()?, wall_s: w[4].parse().ok()?, cpu_s: w[5].parse().ok()?, start: w[6].to_string(), outcome: w[7].to_string() })
        })
        .collect())
}

/// Where a task's recorded time came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeSource {
    /// `tasks/NAME.times.csv` (wall and CPU per call).
    TimingFile,
    /// `runs.jsonl`'s per-task wall time (no CPU).
    RunRecords,
    /// The stored warm-start dumps' modification times (wall, estimated).
    HintTimes,
    /// Nothing recorded.
    None,
}

impl TimeSource {
    fn name(self) -> &'static str {
        match self {
            TimeSource::TimingFile => "timing file",
            TimeSource::RunRecords => "runs.jsonl",
            TimeSource::HintTimes => "warm-dump mtimes (estimate)",
            TimeSource::None => "none",
        }
    }
}

/// One task's recorded cost.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskCost {
    pub name: String,
    pub calls: usize,
    pub wall_s: f64,
    /// None when the source has no CPU times.
    pub cpu_s: Option<f64>,
    /// Warm and cold calls (timing file only): count, wall, CPU.
    pub warm: (usize, f64, f64),
    pub cold: (usize, f64, f64),
    pub source: TimeSource,
}

/// The makespan of `durations` run by `jobs` workers that each take the
/// next task in order when free (the diagram's executor).
pub fn list_schedule(durations: &[f64], jobs: usize) -> f64 {
    let mut free = vec![0.0f64; jobs.max(1)];
    for &d in durations {
        let k = (0..free.len()).min_by(|&a, &b| free[a].total_cmp(&free[b])).expect("at least one worker");
        free[k] += d;
    }
    free.into_iter().fold(0.0, f64::max)
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) })
}

/// Row wall times from the completion times of consecutive rows (seconds
/// since any origin, sorted by row): the first row and gaps over
/// [`STOP_GAP_S`] are set to the median of the others. None with fewer
/// than two rows.
pub fn rows_from_completions(done: &[f64]) -> Option<Vec<f64>> {
    if done.len() < 2 {
        return None;
    }
    let diffs: Vec<f64> = done.windows(2).map(|w| w[1] - w[0]).collect();
    let med = median(diffs.iter().copied().filter(|d| (0.0..=STOP_GAP_S).contains(d)).collect())?;
    let mut rows = vec![med];
    rows.extend(diffs.into_iter().map(|d| if (0.0..=STOP_GAP_S).contains(&d) { d } else { med }));
    Some(rows)
}

/// The recorded cost of the task `name` in the diagram directory `dir`.
pub fn task_cost(dir: &Path, name: &str, runs: &[super::reproduce::RunRecord]) -> TaskCost {
    let csv = dir.join("tasks").join(format!("{name}.csv"));
    let none = TaskCost { name: name.to_string(), calls: 0, wall_s: 0.0, cpu_s: None, warm: (0, 0.0, 0.0), cold: (0, 0.0, 0.0), source: TimeSource::None };
    if let Ok(calls) = read(&times_path(&csv)) {
        let sum = |f: &dyn Fn(&PointTime) -> bool| calls.iter().filter(|c| f(c)).fold((0, 0.0, 0.0), |(n, w, c), t| (n + 1, w + t.wall_s, c + t.cpu_s));
        return TaskCost {
            calls: calls.len(),
            wall_s: calls.iter().map(|c| c.wall_s).sum(),
            cpu_s: Some(calls.iter().map(|c| c.cpu_s).sum()),
            warm: sum(&|c| c.start == "warm"),
            cold: sum(&|c| c.start == "cold"),
            source: TimeSource::TimingFile,
            ..none
        };
    }
    let recorded: Vec<_> = runs.iter().flat_map(|r| r.tasks.iter()).filter(|t| t.task == name).collect();
    if !recorded.is_empty() {
        return TaskCost { calls: recorded.iter().map(|t| t.calls).sum(), wall_s: recorded.iter().map(|t| t.wall_s).sum(), source: TimeSource::RunRecords, ..none };
    }
    let warm = dir.join("tasks").join(format!("{name}.csv.warm"));
    let mut done: Vec<(usize, f64)> = std::fs::read_dir(&warm)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let row: usize = e.file_name().to_str()?.strip_suffix(".dmp")?.parse().ok()?;
            let t = e.metadata().ok()?.modified().ok()?.duration_since(SystemTime::UNIX_EPOCH).ok()?.as_secs_f64();
            Some((row, t))
        })
        .collect();
    done.sort_by_key(|d| d.0);
    match rows_from_completions(&done.iter().map(|d| d.1).collect::<Vec<_>>()) {
        Some(rows) => TaskCost { calls: rows.len(), wall_s: rows.iter().sum(), source: TimeSource::HintTimes, ..none },
        None => none,
    }
}

/// `trimer bench diagram --dir DIR`: each task's recorded cost and the
/// predicted time for `--jobs` 1, 2, 4, 8 (module doc), from a diagram
/// directory (read only).
pub fn bench_text(dir: &Path) -> Result<String> {
    use std::fmt::Write;
    let path = dir.join("diagram.json");
    let text = std::fs::read_to_string(&path).map_err(|e| TrimerError::io(&path, e))?;
    let manifest: serde_json::Value = serde_json::from_str(&text).map_err(|e| TrimerError::invalid("dir", dir.display(), format!("diagram.json is not a diagram manifest ({e})")))?;
    let names: Vec<String> = manifest
        .get("tasks")
        .and_then(|t| t.as_array())
        .ok_or_else(|| TrimerError::invalid("dir", dir.display(), "diagram.json lists no tasks"))?
        .iter()
        .filter_map(|t| t.as_str().map(str::to_string))
        .collect();
    let runs = super::reproduce::RunRecord::read_all(dir);
    let tasks: Vec<TaskCost> = names.iter().map(|n| task_cost(dir, n, &runs)).collect();
    let mut s = String::new();
    let _ = writeln!(s, "# trimer bench diagram: {}", dir.display());
    let _ = writeln!(s, "# per task: solver calls, wall and evolver CPU (s), warm / cold calls with their mean wall and CPU (timing file only), source");
    let _ = writeln!(s, "task,calls,wall_s,cpu_s,warm_calls,warm_wall_mean_s,warm_cpu_mean_s,cold_calls,cold_wall_mean_s,cold_cpu_mean_s,source");
    let mean = |n: usize, x: f64| if n > 0 { format!("{:.1}", x / n as f64) } else { String::new() };
    for t in &tasks {
        let _ = writeln!(
            s,
            "{},{},{:.1},{},{},{},{},{},{},{},{}",
            t.name,
            t.calls,
            t.wall_s,
            t.cpu_s.map_or(String::new(), |c| format!("{c:.1}")),
            t.warm.0,
            mean(t.warm.0, t.warm.1),
            mean(t.warm.0, t.warm.2),
            t.cold.0,
            mean(t.cold.0, t.cold.1),
            mean(t.cold.0, t.cold.2),
            t.source.name()
        );
    }
    let (w, c) = (tasks.iter().map(|t| t.warm).fold((0, 0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2)), tasks.iter().map(|t| t.cold).fold((0, 0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2)));
    if w.0 > 0 && c.0 > 0 {
        let _ = writeln!(s, "# warm/cold per call: wall {:.2}, CPU {:.2} ({} warm, {} cold calls)", (w.1 / w.0 as f64) / (c.1 / c.0 as f64), (w.2 / w.0 as f64) / (c.2 / c.0 as f64), w.0, c.0);
    }
    let missing: Vec<&str> = tasks.iter().filter(|t| t.source == TimeSource::None).map(|t| t.name.as_str()).collect();
    if !missing.is_empty() {
        let _ = writeln!(s, "# no recorded time (left out of the model): {}", missing.join(" "));
    }
    let _ = writeln!(s, "# --jobs model (module doc of trimer::diagram::timing): list schedule in task order, critical path max T_i, ideal sum T_i / N; hours");
    let _ = writeln!(s, "basis,jobs,predicted_h,critical_path_h,ideal_h");
    let walls: Vec<f64> = tasks.iter().map(|t| t.wall_s).collect();
    let cpus: Option<Vec<f64>> = tasks.iter().filter(|t| t.source != TimeSource::None).map(|t| t.cpu_s).collect();
    for (basis, d) in [("wall", Some(walls)), ("cpu", cpus)] {
        let Some(d) = d else { continue };
        for jobs in [1usize, 2, 4, 8] {
            let h = |x: f64| x / 3600.0;
            let _ = writeln!(s, "{basis},{jobs},{:.2},{:.2},{:.2}", h(list_schedule(&d, jobs)), h(d.iter().copied().fold(0.0, f64::max)), h(d.iter().sum::<f64>() / jobs as f64));
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The executor's list schedule: in task order, each to the first free
    /// worker; bounded by the longest task and the ideal split.
    #[test]
    fn the_list_schedule_takes_tasks_in_order() {
        let d = [4.0, 1.0, 1.0, 1.0, 3.0];
        assert_eq!(list_schedule(&d, 1), 10.0);
        // worker A: 4; worker B: 1, 1, 1, then 3 (free at 3) -> 6
        assert_eq!(list_schedule(&d, 2), 6.0);
        assert_eq!(list_schedule(&d, 8), 4.0);
        for j in [1, 2, 4, 8] {
            let m = list_schedule(&d, j);
            assert!(m >= 4.0 && m >= 10.0 / j as f64 - 1e-12, "{j}: {m}");
        }
    }

    /// Row times from completion stamps: differences, the first row and a
    /// stop (a gap over STOP_GAP_S) set to the median of the others.
    #[test]
    fn row_times_from_completions_skip_stops() {
        let rows = rows_from_completions(&[0.0, 100.0, 300.0, 300.0 + STOP_GAP_S + 1.0, 3.0 * STOP_GAP_S]).unwrap();
        // differences 100, 200, then two gaps over STOP_GAP_S: median 150
        assert_eq!(rows, vec![150.0, 100.0, 200.0, 150.0, 150.0]);
        assert_eq!(rows_from_completions(&[5.0]), None);
    }

    /// The timing file round-trips and numbers its calls.
    #[test]
    fn timing_file_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let p = times_path(&dir.path().join("000_dimer_up.csv"));
        assert!(p.ends_with("000_dimer_up.times.csv"), "{}", p.display());
        let t = PointTime { control: "volume", value: 0.135, s12: 0.0, wall_s: 61.25, cpu_s: 40.5, start: "warm".into(), outcome: "point".into() };
        append(&p, &t).unwrap();
        append(&p, &PointTime { start: "cold".into(), outcome: "pop_out".into(), ..t.clone() }).unwrap();
        let back = read(&p).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0], t);
        assert_eq!(back[1].outcome, "pop_out");
        assert!(std::fs::read_to_string(&p).unwrap().lines().nth(2).unwrap().starts_with("1,volume,0.135,"));
    }
}
