//! Progress of a long diagram run, behind a small trait so that another sink
//! (a shared sweep progress abstraction, a progress bar) can replace the
//! stderr one without touching the executor.
//!
//! The executor announces the run ([`Progress::begin`]: tasks and an
//! estimate of the solver calls each needs), each task's start (with the
//! points its file already holds), every solver call ([`Progress::point`])
//! and each task's end (its estimate is then replaced by what it took).
//! [`Stderr`] prints one line per solver call: points done / estimated
//! total, tasks done, the current point, elapsed time and the time left at
//! the average rate so far.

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
}

/// Progress lines on stderr.
pub struct Stderr {
    t0: Instant,
    state: Mutex<State>,
}

impl Default for Stderr {
    fn default() -> Self {
        Stderr { t0: Instant::now(), state: Mutex::new(State::default()) }
    }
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

impl Stderr {
    fn line(&self, st: &State, at: &str) {
        let done: usize = st.tasks.values().map(|t| t.0.min(t.1)).sum();
        let total: usize = st.tasks.values().map(|t| t.1).sum();
        let tasks_done = st.tasks.values().filter(|t| t.2).count();
        let elapsed = self.t0.elapsed().as_secs_f64();
        let left = total.saturating_sub(done) as f64;
        let eta = if st.calls > 0 { elapsed / st.calls as f64 * left } else { f64::NAN };
        eprintln!(
            "diagram: {done}/{total} points, {tasks_done}/{} tasks done; {at}; elapsed {}, left ~{}",
            st.tasks.len(),
            duration_text(elapsed),
            duration_text(eta)
        );
    }
}

impl Progress for Stderr {
    fn begin(&self, labels: &[String], estimates: &[usize]) {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        for (l, e) in labels.iter().zip(estimates) {
            st.tasks.insert(l.clone(), (0, *e, false));
        }
    }

    fn task_started(&self, label: &str, done: usize) {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let t = st.tasks.entry(label.to_string()).or_insert((0, done, false));
        t.0 = done;
        t.1 = t.1.max(done);
    }

    fn point(&self, label: &str, at: &str) {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        st.calls += 1;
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
        let at = format!("{label} {}", if ok { "finished" } else { "stopped by an error" });
        self.line(&st, &at);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn durations_read_well() {
        assert_eq!(super::duration_text(75.0), "1m15s");
        assert_eq!(super::duration_text(7300.0), "2h01m");
        assert_eq!(super::duration_text(f64::NAN), "?");
    }
}
