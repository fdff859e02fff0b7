//! Progress of a long command, as events handed to a sink; the library never
//! prints it.
//!
//! Owns the [`Progress`] sink trait and its three implementations: the
//! terminal display ([`Terminal`], indicatif on stderr, for the command line
//! when stderr is a terminal), [`NoProgress`] (the default: nothing) and
//! [`Recording`] (keeps the events, for tests).
//!
//! The events ([`Event`]): a stage starting (an evolver job, a sweep), a
//! refinement level finished (level, facets, the force error so far: from
//! the refinement executor [`crate::refine::run`], the one loop every mesh
//! engine runs), and a sweep's points done out of the total.
//!
//! How the sink reaches the code that reports: the caller installs it for
//! the duration of a call with [`scoped`] (thread-local, restored on
//! return, also on a panic), and the reporting code calls [`report`], which
//! does nothing when no sink is installed. The refinement loop runs inside
//! seven engine drivers with their own signatures; installing the sink
//! around the solve keeps them unchanged, and a library user who installs
//! nothing pays one thread-local read per level. Elapsed time and the
//! estimated time left are the display's business (indicatif measures them).

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Mutex;
use std::time::Duration;

/// What a long command reports as it goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// A stage starts: `what` names it (`evolver job bridge_L2`, `sweep gap`).
    Stage(String),
    /// A refinement level is finished: its number, facets of the modelled
    /// part (when the engine says), the relative force error of the
    /// estimate so far (infinite with one level).
    Level { level: u32, facets: Option<usize>, force_error: f64 },
    /// Points of a sweep done out of `total` (grid points of every leg);
    /// `resumed` is how many of them an earlier run had done.
    Points { done: usize, total: usize, resumed: usize },
}

/// Where progress events go.
pub trait Progress {
    fn report(&self, event: &Event);
    /// The command is over: clear the display.
    fn finish(&self) {}
}

/// Reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn report(&self, _event: &Event) {}
}

/// Keeps every event, for tests.
#[derive(Debug, Default)]
pub struct Recording {
    events: Mutex<Vec<Event>>,
}

impl Recording {
    pub fn events(&self) -> Vec<Event> {
        self.events.lock().map(|e| e.clone()).unwrap_or_default()
    }
}

impl Progress for Recording {
    fn report(&self, event: &Event) {
        if let Ok(mut e) = self.events.lock() {
            e.push(event.clone());
        }
    }
}

/// The terminal display: one line on stderr, a spinner with the elapsed time,
/// the stage and the last level (solve), or a bar of points done with the
/// estimated time left (sweep).
pub struct Terminal {
    bar: indicatif::ProgressBar,
    stage: RefCell<String>,
    level: RefCell<String>,
    points: RefCell<bool>,
}

impl Terminal {
    /// The display on stderr when stderr is a terminal and not `quiet`;
    /// else [`NoProgress`] (so pipes, files, tests and `--json` runs get
    /// nothing of it, and never on stdout).
    pub fn for_stderr(quiet: bool) -> Rc<dyn Progress> {
        use std::io::IsTerminal;
        if quiet || !std::io::stderr().is_terminal() {
            return Rc::new(NoProgress);
        }
        let bar = indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr());
        bar.set_style(Self::spinner_style());
        bar.enable_steady_tick(Duration::from_millis(250));
        Rc::new(Terminal { bar, stage: RefCell::default(), level: RefCell::default(), points: RefCell::new(false) })
    }

    fn spinner_style() -> indicatif::ProgressStyle {
        indicatif::ProgressStyle::with_template("{spinner} [{elapsed}] {msg}").unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner())
    }

    pub(crate) fn bar_style() -> indicatif::ProgressStyle {
        indicatif::ProgressStyle::with_template("[{elapsed}] {bar:30} {pos}/{len} points, ~{eta} left  {msg}").unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
    }

    fn redraw(&self) {
        let (s, l) = (self.stage.borrow(), self.level.borrow());
        self.bar.set_message(if l.is_empty() { s.clone() } else { format!("{s}  {l}") });
    }
}

impl Progress for Terminal {
    fn report(&self, event: &Event) {
        match event {
            Event::Stage(s) => {
                *self.stage.borrow_mut() = s.clone();
                self.redraw();
            }
            Event::Level { level, facets, force_error } => {
                let facets = facets.map_or(String::new(), |f| format!(", {f} facets"));
                let err = if force_error.is_finite() { format!(", error {force_error:.1e}") } else { String::new() };
                *self.level.borrow_mut() = format!("level {level}{facets}{err}");
                self.redraw();
            }
            Event::Points { done, total, resumed } => {
                if !*self.points.borrow() {
                    *self.points.borrow_mut() = true;
                    self.bar.set_style(Self::bar_style());
                    self.bar.set_length(*total as u64);
                    self.bar.set_position(*resumed as u64);
                    // the time left from this run's own pace, not the resumed rows
                    self.bar.reset_eta();
                }
                self.bar.set_length(*total as u64);
                self.bar.set_position(*done as u64);
            }
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// The terminal bar for a run whose work is spread over threads (the
/// diagram's tasks; [`crate::diagram::progress::Display`]): the same style as
/// [`Terminal`]'s sweep bar, `Send + Sync` (indicatif's bar is), on stderr
/// only when it is a terminal and not `quiet`; None otherwise.
pub fn shared_bar(quiet: bool) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::with_draw_target(Some(0), indicatif::ProgressDrawTarget::stderr());
    bar.set_style(Terminal::bar_style());
    bar.enable_steady_tick(Duration::from_millis(500));
    Some(bar)
}

thread_local! {
    static CURRENT: RefCell<Option<Rc<dyn Progress>>> = const { RefCell::new(None) };
}

/// Runs `f` with `sink` receiving the progress events reported on this
/// thread; the previous sink (if any) is restored afterwards.
pub fn scoped<R>(sink: Rc<dyn Progress>, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<Rc<dyn Progress>>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let prev = self.0.take();
            CURRENT.with(|c| *c.borrow_mut() = prev);
        }
    }
    let prev = CURRENT.with(|c| c.borrow_mut().replace(sink));
    let _restore = Restore(prev);
    f()
}

/// Finishes (clears) the installed sink's display, if any: before a
/// command prints its own lines to stderr.
pub fn finish_current() {
    let sink = CURRENT.with(|c| c.borrow().clone());
    if let Some(s) = sink {
        s.finish();
    }
}

/// Hands `event` to the installed sink, if any.
pub fn report(event: Event) {
    let sink = CURRENT.with(|c| c.borrow().clone());
    if let Some(s) = sink {
        s.report(&event);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_reach_the_scoped_sink_only_inside_the_scope() {
        let rec = Rc::new(Recording::default());
        report(Event::Stage("before".into()));
        let r = scoped(rec.clone(), || {
            report(Event::Stage("inside".into()));
            // a nested scope gets its own events, the outer one is restored
            let inner = Rc::new(Recording::default());
            scoped(inner.clone(), || report(Event::Stage("nested".into())));
            assert_eq!(inner.events(), vec![Event::Stage("nested".into())]);
            report(Event::Stage("after nested".into()));
            7
        });
        report(Event::Stage("after".into()));
        assert_eq!(r, 7);
        assert_eq!(rec.events(), vec![Event::Stage("inside".into()), Event::Stage("after nested".into())]);
    }

    /// A solver of levels x_k = 1 + 0.1/4^k with 100 * 4^k facets.
    struct Levels(Vec<u32>);

    impl crate::refine::LevelSolver for Levels {
        type Level = u32;
        fn start(&mut self, _max: u32) -> crate::Result<()> {
            self.0.push(0);
            Ok(())
        }
        fn refine(&mut self, _last: bool) -> crate::Result<bool> {
            self.0.push(self.0.len() as u32);
            Ok(true)
        }
        fn levels(&self) -> &[u32] {
            &self.0
        }
        fn level(&self, l: &u32) -> u32 {
            *l
        }
        fn facets(&self, l: &u32) -> Option<usize> {
            Some(100 << (2 * l))
        }
        fn samples(&self, l: &u32) -> crate::refine::Samples {
            crate::refine::Samples { f12: 1.0 + 0.1 / 4f64.powi(*l as i32), ..Default::default() }
        }
        fn issues(&self, _l: &u32) -> Vec<String> {
            Vec::new()
        }
        fn priors(&self) -> crate::refine::Priors {
            crate::refine::Priors::SECOND_ORDER
        }
    }

    #[test]
    fn the_refinement_loop_reports_each_level_with_its_facets_and_error() {
        let rec = Rc::new(Recording::default());
        let plan = crate::refine::Plan { max_level: 3, tol: 1e-12, scale: crate::refine::ForceScale::EachForce, min_levels: 1 };
        let mut s = Levels(Vec::new());
        scoped(rec.clone(), || crate::refine::run(&mut s, &plan)).unwrap();
        let ev = rec.events();
        let levels: Vec<(u32, Option<usize>)> = ev
            .iter()
            .map(|e| match e {
                Event::Level { level, facets, .. } => (*level, *facets),
                e => panic!("{e:?}"),
            })
            .collect();
        assert_eq!(levels, vec![(0, Some(100)), (1, Some(400)), (2, Some(1600)), (3, Some(6400))]);
        // one level: no error yet; then the estimate's error falls
        let errs: Vec<f64> = ev.iter().filter_map(|e| if let Event::Level { force_error, .. } = e { Some(*force_error) } else { None }).collect();
        assert!(errs[0].is_infinite() && errs[1].is_finite() && errs[3] < errs[1], "{errs:?}");
        // without a sink the same run reports to nobody
        crate::refine::run(&mut Levels(Vec::new()), &plan).unwrap();
        assert_eq!(rec.events().len(), 4);
    }

    #[test]
    fn no_terminal_no_display() {
        // tests run with stderr captured or redirected: the display is off,
        // and --quiet turns it off anyway
        let p = Terminal::for_stderr(true);
        p.report(&Event::Stage("x".into()));
        p.finish();
    }
}
