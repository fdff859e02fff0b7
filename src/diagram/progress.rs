//! Progress of a long diagram run, behind a small trait (the executor's
//! tasks run on several threads, so the sink is `Send + Sync`, unlike the
//! thread-local sinks of [`crate::progress`]).
//!
//! The executor announces the run ([`Progress::begin`]: tasks and an
//! estimate of the solver calls each needs), each task's start (with the
//! points its file already holds), every solver call ([`Progress::point`])
//! and each task's end (its estimate is then replaced by what it took).
//!
//! [`Display`] shows it as the rest of the crate does
//! ([`crate::progress`]): on a terminal's stderr an indicatif bar in the
//! sweep bar's style ([`crate::progress::shared_bar`]): points done /
//! estimated total, elapsed, time left, and as its message the tasks done
//! and the current point (task, s12, control); `--quiet` shows nothing.
//! When stderr is not a terminal (a batch job's log), one plain line per
//! solver call with the same content instead, since a diagram runs for
//! hours and its log is how a batch user follows it; `--quiet` silences
//! those too. The time left is the average time per solver call of this run
//! (resumed points excluded) times the calls still expected.

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::Instant;

/// A sink for the executor's progress reports (called from worker threads).
pub trait Progress: Send + Sync {
    /// The run starts: `estimates[i]` solver calls expected for task `labels[i]`.
    fn begin(&self, labels: &[String], estimates: &[usize]);
    /// Task `label` starts; its file already holds `done` finished points.
    fn task_started(&self, label: &str, done: usize);
    /// One solver call of task `label` finished; `at` names the point.
    fn point(&self, label: &str, at: &str);
    /// Task `label` ended (`ok`: completed, else stopped by an error).
    fn task_finished(&self, label: &str, ok: bool);
}

/// No output (tests, library callers).
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {
    fn begin(&self, _: &[String], _: &[usize]) {}
    fn task_started(&self, _: &str, _: usize) {}
    fn point(&self, _: &str, _: &str) {}
    fn task_finished(&self, _: &str, _: bool) {}
}

#[derive(Default)]
struct State {
    /// Per task: (points done, points expected, finished).
    tasks: BTreeMap<String, (usize, usize, bool)>,
    /// Solver calls made by this run (the rate's numerator).
    calls: usize,
    /// Per task: when this run started it, its wall time when it ended, and
    /// the solver calls this run made for it.
    times: BTreeMap<String, (Instant, Option<f64>, usize)>,
}

/// How [`Display`] shows progress.
enum Mode {
    /// The indicatif bar (a terminal's stderr).
    Bar(indicatif::ProgressBar),
    /// One line per solver call (stderr is a file or pipe).
    Lines,
    /// Nothing (`--quiet`).
    Silent,
}

/// The diagram's progress on stderr: the crate's bar on a terminal, plain
/// lines otherwise, nothing with `quiet`.
pub struct Display {
    t0: Instant,
    state: Mutex<State>,
    mode: Mode,
}

/// Plain lines on stderr whatever it is (the former default; tests).
pub type Stderr = Display;

impl Default for Display {
    fn default() -> Self {
        Display { t0: Instant::now(), state: Mutex::new(State::default()), mode: Mode::Lines }
    }
}

impl Display {
    /// The display for the command line (see the module docs).
    pub fn for_stderr(quiet: bool) -> Display {
        let mode = match crate::progress::shared_bar(quiet) {
            Some(bar) => Mode::Bar(bar),
            None if quiet => Mode::Silent,
            None => Mode::Lines,
        };
        Display { mode, ..Display::default() }
    }

    /// Per task this run started: (task, wall seconds so far or at its end,
    /// solver calls this run made for it), in task-name order.
    pub fn task_times(&self) -> Vec<(String, f64, usize)> {
        let st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        st.times.iter().map(|(k, (t0, wall, calls))| (k.clone(), wall.unwrap_or_else(|| t0.elapsed().as_secs_f64()), *calls)).collect()
    }

    /// Clears the bar (the run is over).
    pub fn finish(&self) {
        if let Mode::Bar(b) = &self.mode {
            b.finish_and_clear();
        }
    }
}

/// What the display shows: (points done, expected total, tasks done, tasks,
/// the time left in seconds at this run's pace).
fn counts(st: &State, elapsed: f64) -> (usize, usize, usize, usize, f64) {
    let done: usize = st.tasks.values().map(|t| t.0.min(t.1)).sum();
    let total: usize = st.tasks.values().map(|t| t.1).sum();
    let tasks_done = st.tasks.values().filter(|t| t.2).count();
    let left = total.saturating_sub(done) as f64;
    let eta = if st.calls > 0 { elapsed / st.calls as f64 * left } else { f64::NAN };
    (done, total, tasks_done, st.tasks.len(), eta)
}

/// 75 s -> "1m15s".
pub fn duration_text(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let s = s.max(0.0).round() as u64;
    match (s / 3600, (s / 60) % 60, s % 60) {
        (0, 0, sec) => format!("{sec}s"),
        (0, m, sec) => format!("{m}m{sec:02}s"),
        (h, m, _) => format!("{h}h{m:02}m"),
    }
}

impl Display {
    fn line(&self, st: &State, at: &str) {
        let elapsed = self.t0.elapsed().as_secs_f64();
        let (done, total, tasks_done, tasks, eta) = counts(st, elapsed);
        match &self.mode {
            Mode::Silent => {}
            Mode::Lines => eprintln!("diagram: {done}/{total} points, {tasks_done}/{tasks} tasks done; {at}; elapsed {}, left ~{}", duration_text(elapsed), duration_text(eta)),
            Mode::Bar(b) => {
                b.set_length(total as u64);
                b.set_position(done as u64);
                b.set_message(format!("{tasks_done}/{tasks} tasks; {at}; left ~{} at this run's pace", duration_text(eta)));
            }
        }
    }
}

impl Progress for Display {
    fn begin(&self, labels: &[String], estimates: &[usize]) {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        for (l, e) in labels.iter().zip(estimates) {
            st.tasks.insert(l.clone(), (0, *e, false));
        }
    }

    fn task_started(&self, label: &str, done: usize) {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        st.times.insert(label.to_string(), (Instant::now(), None, 0));
        let t = st.tasks.entry(label.to_string()).or_insert((0, done, false));
        t.0 = done;
        t.1 = t.1.max(done);
    }

    fn point(&self, label: &str, at: &str) {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        st.calls += 1;
        if let Some(t) = st.times.get_mut(label) {
            t.2 += 1;
        }
        let t = st.tasks.entry(label.to_string()).or_insert((0, 0, false));
        t.0 += 1;
        t.1 = t.1.max(t.0 + 1);
        self.line(&st, at);
    }

    fn task_finished(&self, label: &str, ok: bool) {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(t) = st.tasks.get_mut(label) {
            t.1 = t.0;
            t.2 = true;
        }
        if let Some(t) = st.times.get_mut(label) {
            t.1 = Some(t.0.elapsed().as_secs_f64());
        }
        let at = format!("{label} {}", if ok { "finished" } else { "stopped by an error" });
        self.line(&st, &at);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two tasks of 3 and 5 expected calls, one resumed with 2 done: the
    /// counts say what was done and how much is expected, and the time left
    /// is this run's pace (resumed points excluded) times the calls left.
    #[test]
    fn counts_and_time_left_follow_the_tasks() {
        let d = Display { mode: Mode::Silent, ..Display::default() };
        d.begin(&["a".into(), "b".into()], &[3, 5]);
        d.task_started("a", 2);
        d.point("a", "a V=0.1");
        let st = d.state.lock().unwrap();
        let (done, total, tasks_done, tasks, eta) = counts(&st, 10.0);
        // a's estimate grows to one call beyond what it has done
        assert_eq!((done, total, tasks_done, tasks), (3, 9, 0, 2));
        assert!((eta - 60.0).abs() < 1e-12, "one call in 10 s, 6 left: {eta}");
        drop(st);
        d.task_finished("a", true);
        let st = d.state.lock().unwrap();
        let (done, total, tasks_done, _, _) = counts(&st, 10.0);
        assert_eq!((done, total, tasks_done), (3, 8, 1), "a took what it did");
    }

    #[test]
    fn durations_read_well() {
        assert_eq!(super::duration_text(75.0), "1m15s");
        assert_eq!(super::duration_text(7300.0), "2h01m");
        assert_eq!(super::duration_text(f64::NAN), "?");
    }
}
