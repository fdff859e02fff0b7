//! Sweeps: crash-safe resume (an interrupted sweep, resumed, writes exactly the
//! file of an uninterrupted one), decay events that agree with the exact
//! engine's own limits (rupture gap, volume exchange, coalescence), no
//! hysteresis for a single bridge, and bad arguments refused before any point
//! is solved.

use std::path::{Path, PathBuf};
use std::process::Command;

use trimer::engine::Engine;
use trimer::axisym::{self, Branch};
use trimer::axisym::bridges;
use trimer::solution::EngineKind;
use trimer::sweep::{
    self, AxisymHint, AxisymSweep, Converged, DecayKind, Direction, Format, Leg, Param, PointFailure, Row, RowKind, SweepSolver, SweepSpec,
};
use trimer::{Control, Morphology, Scene, TrimerError};
use trimer::error::ExchangeWith;

mod common;
use common::ContentReplay;

fn gap_spec(v: f64, theta: f64, from: f64, to: f64, steps: usize, direction: Direction) -> SweepSpec {
    SweepSpec {
        param: Param::Gap,
        from,
        to,
        steps,
        direction,
        morphology: Morphology::Bridge,
        gaps: vec![],
        pair: 0,
        control: Some(Control::Volume(v)),
        theta_deg: theta,
        engine: EngineKind::Axisym,
        bisect_tol: 1e-7,
        format: Format::Csv,
        engine_settings: None,
    }
}

fn three_volume_spec(gaps: [f64; 3], from: f64, to: f64, steps: usize) -> SweepSpec {
    SweepSpec {
        param: Param::Volume,
        from,
        to,
        steps,
        direction: Direction::Forward,
        morphology: Morphology::Bridges,
        gaps: gaps.to_vec(),
        pair: 0,
        control: None,
        theta_deg: 5.0,
        engine: EngineKind::Axisym,
        bisect_tol: 1e-8,
        format: Format::Csv,
        engine_settings: None,
    }
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

/// The data rows of a sweep file, parsed with the library's own reader.
fn rows(spec: &SweepSpec, path: &Path) -> Vec<Row> {
    sweep::read_rows(path, spec).expect("read rows")
}

/// A solver made to fail hard after `limit` solver calls (a crash).
struct Crashing<S> {
    inner: S,
    calls: usize,
    limit: usize,
}

impl<S: SweepSolver<Hint = AxisymHint>> SweepSolver for Crashing<S> {
    type Hint = AxisymHint;
    fn engine(&self) -> EngineKind {
        self.inner.engine()
    }
    fn supports(&self, m: Morphology) -> trimer::Result<()> {
        self.inner.supports(m)
    }
    fn solve_point(&mut self, scene: &Scene, hint: Option<&AxisymHint>) -> Result<Converged<AxisymHint>, PointFailure> {
        if self.calls >= self.limit {
            return Err(PointFailure::Error(TrimerError::NotConverged { reason: "simulated crash".into() }));
        }
        self.calls += 1;
        self.inner.solve_point(scene, hint)
    }
    fn encode_hint(&self, h: &AxisymHint) -> String {
        self.inner.encode_hint(h)
    }
    fn decode_hint(&self, t: &str) -> Option<AxisymHint> {
        self.inner.decode_hint(t)
    }
}

/// Counts calls; must never be called by a sweep refused up front.
#[derive(Default)]
struct Counting {
    calls: usize,
}

impl SweepSolver for Counting {
    type Hint = ();
    fn engine(&self) -> EngineKind {
        EngineKind::Axisym
    }
    fn supports(&self, m: Morphology) -> trimer::Result<()> {
        AxisymSweep.supports(m)
    }
    fn solve_point(&mut self, scene: &Scene, _: Option<&()>) -> Result<Converged<()>, PointFailure> {
        self.calls += 1;
        let solution = trimer::engine::Axisym.solve(&trimer::engine::Request::new(scene.clone()))?;
        Ok(Converged { solution, hint: () })
    }
}

#[test]
fn interrupted_sweep_resumes_to_the_same_file() {
    let dir = tmp();
    // out to the rupture, bisect it, and back: points, an event, points
    for format in [Format::Csv, Format::JsonLines] {
        let spec = SweepSpec { format, ..gap_spec(0.05, 5.0, 0.0, 0.6, 12, Direction::Both) };
        let whole = dir.path().join(format!("whole-{format:?}"));
        let s = sweep::run(&spec, &mut AxisymSweep, &whole).unwrap();
        let reference = std::fs::read(&whole).unwrap();
        let all = rows(&spec, &whole);
        assert_eq!(s.new_rows, all.len());
        assert!(all.iter().any(|r| r.kind == RowKind::Event), "the sweep should reach the rupture");
        assert!(all.iter().any(|r| r.leg == Leg::Backward));
        // crash after k calls: on the out leg, inside the bisection, on the back leg
        for k in [0, 1, 5, 9, 12, 20, s.solver_calls - 1] {
            let path = dir.path().join(format!("cut-{format:?}-{k}"));
            let mut crash = Crashing { inner: AxisymSweep, calls: 0, limit: k };
            let err = sweep::run(&spec, &mut crash, &path).unwrap_err();
            assert!(err.to_string().contains("simulated crash"), "{err}");
            let kept = rows(&spec, &path);
            // every point finished before the crash is in the file, unchanged
            assert_eq!(kept[..], all[..kept.len()], "k = {k}");
            assert!(kept.len() <= k, "k = {k}: {} rows from {k} calls", kept.len());
            let again = sweep::run(&spec, &mut AxisymSweep, &path).unwrap();
            assert_eq!(again.resumed_rows, kept.len());
            assert_eq!(again.resumed_rows + again.new_rows, all.len());
            assert_eq!(std::fs::read(&path).unwrap(), reference, "k = {k}: the resumed file differs");
        }
        // a finished sweep rerun computes nothing
        let rerun = sweep::run(&spec, &mut AxisymSweep, &whole).unwrap();
        assert_eq!((rerun.new_rows, rerun.solver_calls), (0, 0));
        assert_eq!(std::fs::read(&whole).unwrap(), reference);
    }
}

#[test]
fn truncated_last_line_is_dropped_and_recomputed() {
    let dir = tmp();
    for format in [Format::Csv, Format::JsonLines] {
        let spec = SweepSpec { format, ..gap_spec(0.02, 10.0, 0.0, 0.4, 8, Direction::Forward) };
        let whole = dir.path().join("whole");
        let _ = std::fs::remove_file(&whole);
        sweep::run(&spec, &mut AxisymSweep, &whole).unwrap();
        let reference = std::fs::read(&whole).unwrap();
        let newlines: Vec<usize> = reference.iter().enumerate().filter(|(_, b)| **b == b'\n').map(|(i, _)| i).collect();
        // cut in the middle of every line, the header lines included
        for w in newlines.windows(2) {
            for cut in [w[0] + 1 + 1, (w[0] + w[1]) / 2, w[1]] {
                let path = dir.path().join("cut");
                std::fs::write(&path, &reference[..cut]).unwrap();
                let s = sweep::run(&spec, &mut AxisymSweep, &path).unwrap();
                assert_eq!(s.dropped_bytes, cut - (w[0] + 1), "cut at {cut}");
                assert_eq!(std::fs::read(&path).unwrap(), reference, "cut at byte {cut} ({format:?})");
            }
        }
        // a cut inside the very first line: the header is rewritten
        let path = dir.path().join("cut0");
        std::fs::write(&path, &reference[..10]).unwrap();
        sweep::run(&spec, &mut AxisymSweep, &path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), reference);
    }
}

#[test]
fn a_different_sweep_in_the_output_is_refused() {
    let dir = tmp();
    let path = dir.path().join("s.csv");
    let spec = gap_spec(0.05, 5.0, 0.0, 0.3, 3, Direction::Forward);
    sweep::run(&spec, &mut AxisymSweep, &path).unwrap();
    let before = std::fs::read(&path).unwrap();
    for other in [
        gap_spec(0.06, 5.0, 0.0, 0.3, 3, Direction::Forward),
        gap_spec(0.05, 5.0, 0.0, 0.3, 4, Direction::Forward),
        gap_spec(0.05, 5.0, 0.0, 0.3, 3, Direction::Both),
        SweepSpec { format: Format::JsonLines, ..spec.clone() },
    ] {
        let mut c = Counting::default();
        let err = sweep::run(&other, &mut c, &path).unwrap_err();
        assert!(err.to_string().contains("different sweep"), "{err}");
        assert_eq!(c.calls, 0);
        assert_eq!(std::fs::read(&path).unwrap(), before, "a refused sweep must not touch the file");
    }
    // a file that is not a sweep at all is refused too
    let foreign = dir.path().join("notes.txt");
    std::fs::write(&foreign, "my notes\nline two\n").unwrap();
    assert!(sweep::run(&spec, &mut AxisymSweep, &foreign).is_err());
    assert_eq!(std::fs::read_to_string(&foreign).unwrap(), "my notes\nline two\n");
}

fn the_event(all: &[Row]) -> &Row {
    let ev: Vec<&Row> = all.iter().filter(|r| r.kind == RowKind::Event).collect();
    assert_eq!(ev.len(), 1, "{all:?}");
    ev[0]
}

#[test]
fn gap_sweep_rupture_event_agrees_with_axisym_rupture() {
    let dir = tmp();
    for (v, theta) in [(0.05, 5.0), (0.01, 20.0), (0.002, 0.0)] {
        let r = axisym::rupture(v, f64::to_radians(theta)).unwrap();
        let spec = gap_spec(v, theta, 0.0, 2.0 * r.rupture_gap + 0.013, 9, Direction::Forward);
        let path = dir.path().join(format!("r{v}"));
        sweep::run(&spec, &mut AxisymSweep, &path).unwrap();
        let all = rows(&spec, &path);
        let ev = the_event(&all);
        assert_eq!(ev.decay, Some(DecayKind::Rupture));
        let (lo, hi) = (ev.refined_stable.unwrap(), ev.refined_failed.unwrap());
        assert!(hi - lo <= spec.bisect_tol, "bracket {lo}..{hi}");
        assert!(lo <= r.rupture_gap + 1e-12 && r.rupture_gap <= hi + 1e-12, "V {v}: rupture {} outside [{lo}, {hi}]", r.rupture_gap);
        // the grid bracket holds it, and every recorded point is before it
        assert!(ev.last_stable.unwrap() < r.rupture_gap && r.rupture_gap < ev.first_failed.unwrap());
        assert!(all.iter().filter(|r| r.kind == RowKind::Point).all(|p| p.param < r.rupture_gap));
        // the event carries the marginal bridge: its volume is V, its force the
        // rupture force (F ~ sqrt(distance to the fold): 1e-7 in s gives ~1e-3)
        assert!((ev.volume.unwrap() - v).abs() < 1e-9 * v);
        let f = ev.f12.unwrap();
        assert!((f - r.bridge.force).abs() < 5e-3 * r.bridge.force, "F at rupture {f} vs {}", r.bridge.force);
    }
}

#[test]
fn backward_sweep_reproduces_forward_points() {
    let dir = tmp();
    // within the bridge's range: no event either way, the same bridges
    let fwd = gap_spec(0.03, 15.0, 0.0, 0.25, 10, Direction::Forward);
    let bwd = SweepSpec { direction: Direction::Backward, ..fwd.clone() };
    let both = SweepSpec { direction: Direction::Both, ..fwd.clone() };
    let (pf, pb, p2) = (dir.path().join("f"), dir.path().join("b"), dir.path().join("2"));
    sweep::run(&fwd, &mut AxisymSweep, &pf).unwrap();
    sweep::run(&bwd, &mut AxisymSweep, &pb).unwrap();
    sweep::run(&both, &mut AxisymSweep, &p2).unwrap();
    let f = rows(&fwd, &pf);
    let mut b = rows(&bwd, &pb);
    assert_eq!(f.len(), 11);
    assert_eq!(b.len(), 11);
    assert!(b.windows(2).all(|w| w[1].param < w[0].param), "a backward sweep walks from to towards from");
    b.reverse();
    let close = |x: Option<f64>, y: Option<f64>| (x.unwrap() - y.unwrap()).abs() <= 1e-9 * (1.0 + x.unwrap().abs());
    for (x, y) in f.iter().zip(&b) {
        assert_eq!((x.step, x.kind), (y.step, y.kind));
        assert_eq!(x.param, y.param);
        assert!(close(x.f12, y.f12) && close(x.pressure, y.pressure) && close(x.energy, y.energy), "{x:?} vs {y:?}");
    }
    // out and back: the back leg retraces the out leg (turning at the last point)
    let t = rows(&both, &p2);
    let out: Vec<&Row> = t.iter().filter(|r| r.leg == Leg::Forward).collect();
    let back: Vec<&Row> = t.iter().filter(|r| r.leg == Leg::Backward).collect();
    assert_eq!((out.len(), back.len()), (11, 10));
    for y in &back {
        let x = out.iter().find(|x| x.step == y.step).unwrap();
        assert!(close(x.f12, y.f12) && close(x.pressure, y.pressure), "hysteresis at step {}: {x:?} vs {y:?}", y.step);
    }
    // the forward pull is the physics: F12 falls with the gap at fixed V
    assert!(f.windows(2).all(|w| w[1].f12.unwrap() < w[0].f12.unwrap()));
}

#[test]
fn pressure_sweep_of_a_bridge_ends_at_its_pressure_fold() {
    // at fixed gap the pressure-stable bridge exists down to a pressure fold;
    // walking P downwards the branch ends there (a rupture of the bridge)
    let dir = tmp();
    let spec = SweepSpec {
        param: Param::Pressure,
        control: None,
        gaps: vec![0.2],
        bisect_tol: 1e-10,
        ..gap_spec(0.0, 5.0, 0.5, -20.0, 25, Direction::Forward)
    };
    let path = dir.path().join("p");
    sweep::run(&spec, &mut AxisymSweep, &path).unwrap();
    let all = rows(&spec, &path);
    let ev = the_event(&all);
    assert_eq!(ev.decay, Some(DecayKind::Rupture));
    let (lo, hi) = (ev.refined_stable.unwrap(), ev.refined_failed.unwrap());
    // the exact engine agrees: a pressure-stable bridge on the stable side only
    let at = |p: f64| axisym::solve_bridge(0.2, 5f64.to_radians(), Control::Pressure(p), Branch::Stable);
    assert!(at(lo).is_ok());
    assert!(matches!(at(hi), Err(TrimerError::NoSolution(_))));
    // at the pressure fold the stiffness dP/dV of the bridge vanishes (dV/dP
    // changes sign through infinity there)
    let b = at(lo).unwrap();
    let far = at(0.5).unwrap();
    assert!(b.dpressure_dvolume().abs() < 1e-2 * far.dpressure_dvolume().abs(), "dP/dV {} at the fold vs {} at P = 0.5", b.dpressure_dvolume(), far.dpressure_dvolume());
}

#[test]
fn three_bridge_volume_sweep_finds_the_sucked_up_limit() {
    // beads 1, 2 apart (s12 = 0.05), both touching bead 3 and each other's
    // neighbours: draining liquid, the gap bridge is sucked up by the two
    // bridges at the contacts (paper section III.C.1)
    let dir = tmp();
    let gaps = [0.05, 0.0, 0.0];
    let spec = three_volume_spec(gaps, 0.1, 0.002, 14);
    let path = dir.path().join("drain");
    sweep::run(&spec, &mut AxisymSweep, &path).unwrap();
    let all = rows(&spec, &path);
    let ev = the_event(&all);
    assert_eq!(ev.decay, Some(DecayKind::VolumeExchange), "{}", ev.reason);
    assert!(ev.reason.contains("sucked up"));
    let (lo, hi) = (ev.refined_stable.unwrap(), ev.refined_failed.unwrap());
    assert!(lo - hi <= spec.bisect_tol && lo > hi);
    // bridges::solve's verdict on both sides of the refined limit
    let t = 5f64.to_radians();
    let stable = bridges::solve(gaps, t, Control::Volume(lo), Branch::Stable).unwrap();
    assert!(stable.verdict.stable, "{}", stable.verdict.reason);
    match bridges::solve(gaps, t, Control::Volume(hi), Branch::Stable) {
        Err(TrimerError::VolumeExchange { bridge: 0, with: ExchangeWith::Bridges, .. }) => {}
        other => panic!("expected the volume-exchange limit below {lo}: {other:?}"),
    }
    // the limit is the fold of the ensemble: dV/dP of the whole ensemble -> 0
    let start = bridges::solve(gaps, t, Control::Volume(0.1), Branch::Stable).unwrap();
    assert!(stable.dvolume_dpressure.abs() < 1e-2 * start.dvolume_dpressure.abs(), "dV/dP {} at the limit vs {} at V = 0.1", stable.dvolume_dpressure, start.dvolume_dpressure);
    // and the limit is between the paper-level checks of tests/axisym.rs
    assert!(0.003 < lo && lo < 0.0126, "{lo}");
}

#[test]
fn three_bridge_volume_sweep_finds_coalescence() {
    // filling up touching equilateral beads: the contact lines on each bead
    // touch when the filling angles reach half the 60 deg between the bridges
    let dir = tmp();
    let gaps = [0.0, 0.0, 0.0];
    let spec = three_volume_spec(gaps, 0.01, 0.5, 10);
    let path = dir.path().join("fill");
    sweep::run(&spec, &mut AxisymSweep, &path).unwrap();
    let all = rows(&spec, &path);
    let ev = the_event(&all);
    assert_eq!(ev.decay, Some(DecayKind::Coalescence), "{}", ev.reason);
    let (lo, hi) = (ev.refined_stable.unwrap(), ev.refined_failed.unwrap());
    let t = 5f64.to_radians();
    let below = bridges::solve(gaps, t, Control::Volume(lo), Branch::Stable).unwrap();
    let above = bridges::solve(gaps, t, Control::Volume(hi), Branch::Stable).unwrap();
    assert!(below.verdict.stable, "{}", below.verdict.reason);
    assert!(!above.verdict.stable && above.verdict.reason.contains("coalescence"));
    for b in below.bridges {
        assert!((b.filling_angle.to_degrees() - 30.0).abs() < 1e-4, "filling angle {} deg", b.filling_angle.to_degrees());
    }
    // each bridge then holds a third of the liquid
    assert!((below.bridges[0].volume - lo / 3.0).abs() < 1e-9);
}

#[test]
fn bad_specs_fail_before_any_point() {
    let dir = tmp();
    let path = dir.path().join("x.csv");
    let base = gap_spec(0.05, 5.0, 0.0, 0.3, 3, Direction::Forward);
    let cases: Vec<(SweepSpec, PathBuf, &str)> = vec![
        (SweepSpec { steps: 0, ..base.clone() }, path.clone(), "steps"),
        (SweepSpec { to: 0.0, ..base.clone() }, path.clone(), "must differ"),
        (SweepSpec { morphology: Morphology::Trimer, ..base.clone() }, path.clone(), "impossible morphology"),
        (SweepSpec { control: None, ..base.clone() }, path.clone(), "--volume or --pressure"),
        (SweepSpec { from: -0.1, ..base.clone() }, path.clone(), "overlapping"),
        (SweepSpec { bisect_tol: 0.0, ..base.clone() }, path.clone(), "bisect-tol"),
        (base.clone(), dir.path().join("missing").join("x.csv"), "does not exist"),
        (base.clone(), dir.path().to_path_buf(), "I/O error"),
    ];
    for (spec, out, needle) in cases {
        let mut c = Counting::default();
        let err = sweep::run(&spec, &mut c, &out).unwrap_err();
        assert!(err.to_string().contains(needle), "{needle:?} not in: {err}");
        assert_eq!(c.calls, 0, "{needle}: the solver ran");
    }
    assert!(!path.exists(), "a refused sweep created its output");
}

fn trimer(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_trimer")).args(args).output().expect("run trimer");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn cli_sweep_writes_resumes_and_refuses_bad_arguments() {
    let dir = tmp();
    let out = dir.path().join("cli.csv");
    let o = out.to_str().unwrap();
    let args = ["sweep", "--param", "gap", "--from", "0", "--to", "0.6", "--steps", "6", "--volume", "0.05", "--direction", "both", "--out", o];
    let (code, _, err) = trimer(&args);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("# trimer-sweep {"));
    assert!(text.contains(",rupture,"));
    // truncate mid-line and resume from the CLI
    let cut = text.len() - 7;
    std::fs::write(&out, &text[..cut]).unwrap();
    let (code, _, err) = trimer(&args);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("truncated last line"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), text);
    // another sweep into the same file
    let mut other = args.to_vec();
    other[10] = "0.06";
    let (code, _, err) = trimer(&other);
    assert_ne!(code, 0);
    assert!(err.contains("different sweep"), "{err}");
    let missing = dir.path().join("no/such/dir/x.csv");
    let m = missing.to_str().unwrap();
    let fresh = dir.path().join("fresh.csv");
    let f = fresh.to_str().unwrap();
    let bad: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--to", "0.3", "--steps", "0", "--out", f], "steps"),
        (vec!["--to", "0", "--steps", "3", "--out", f], "must differ"),
        (vec!["--to", "0.3", "--steps", "3", "--morphology", "trimer", "--out", f], "impossible morphology"),
        (vec!["--to", "0.3", "--steps", "3", "--morphology", "blob", "--out", f], "invalid value 'blob'"),
        (vec!["--to", "0.3", "--steps", "3", "--engine", "evolver", "--gaps", "0.1,0,0", "--morphology", "bridges", "--out", f], "three-bead evolver sweeps are not implemented"),
        (vec!["--to", "0.3", "--steps", "3", "--engine", "closed-form", "--out", f], "--engine axisym or --engine evolver"),
        (vec!["--to", "0.3", "--steps", "3", "--out", m], "does not exist"),
    ];
    for (extra, needle) in bad {
        let mut a = vec!["sweep", "--param", "gap", "--from", "0", "--volume", "0.05"];
        a.extend(extra);
        let (code, stdout, err) = trimer(&a);
        assert_ne!(code, 0, "{a:?}");
        assert!(stdout.is_empty());
        assert!(err.contains(needle), "{a:?}: {needle:?} not in {err}");
        assert!(!fresh.exists(), "{a:?} created the output");
    }
}

/// Three bridges that coalesce into a (mock) trimer, which de-coalesces back
/// into bridges only below V = 0.12: a stand-in for an engine that follows both
/// morphologies, to test continuation across a change of morphology.
struct Coalescing {
    trimer_template: Option<trimer::Solution>,
}

const DECOALESCE: f64 = 0.12;

impl SweepSolver for Coalescing {
    type Hint = AxisymHint;
    fn engine(&self) -> EngineKind {
        EngineKind::Axisym
    }
    fn supports(&self, m: Morphology) -> trimer::Result<()> {
        match m {
            Morphology::Bridges | Morphology::Trimer => Ok(()),
            m => AxisymSweep.supports(m),
        }
    }
    fn solve_point(&mut self, scene: &Scene, hint: Option<&AxisymHint>) -> Result<Converged<AxisymHint>, PointFailure> {
        let Control::Volume(v) = scene.control else { panic!("volume sweep") };
        match scene.morphology {
            Morphology::Trimer => {
                if v < DECOALESCE {
                    return Err(PointFailure::Decay { kind: DecayKind::DeCoalescence, reason: "throat empties".into(), new_morphology: Some(Morphology::Bridges), unstable: None });
                }
                let mut sol = self.trimer_template.clone().unwrap_or_else(|| {
                    let s = Scene { morphology: Morphology::Bridges, control: Control::Volume(0.05), ..scene.clone() };
                    trimer::engine::Axisym.solve(&trimer::engine::Request::new(s.clone())).unwrap()
                });
                self.trimer_template = Some(sol.clone());
                sol.morphology = Morphology::Trimer;
                sol.volume = v;
                sol.f12 = 1.0 + v;
                Ok(Converged { solution: sol, hint: AxisymHint { pressure: v } })
            }
            _ => match AxisymSweep.solve_point(scene, hint) {
                Err(PointFailure::Decay { kind: DecayKind::Coalescence, reason, .. }) => {
                    Err(PointFailure::Decay { kind: DecayKind::Coalescence, reason, new_morphology: Some(Morphology::Trimer), unstable: None })
                }
                other => other,
            },
        }
    }
    fn encode_hint(&self, h: &AxisymHint) -> String {
        AxisymSweep.encode_hint(h)
    }
    fn decode_hint(&self, t: &str) -> Option<AxisymHint> {
        AxisymSweep.decode_hint(t)
    }
}

#[test]
fn sweep_follows_a_new_morphology_and_shows_hysteresis() {
    let dir = tmp();
    let spec = SweepSpec { direction: Direction::Both, ..three_volume_spec([0.0, 0.0, 0.0], 0.01, 0.5, 10) };
    let whole = dir.path().join("whole");
    let s = sweep::run(&spec, &mut Coalescing { trimer_template: None }, &whole).unwrap();
    let all = rows(&spec, &whole);
    let events: Vec<&Row> = all.iter().filter(|r| r.kind == RowKind::Event).collect();
    assert_eq!(events.len(), 2, "{all:#?}");
    // out: bridges coalesce at the exact limit, then the trimer is followed to the end
    let (up, down) = (events[0], events[1]);
    assert_eq!((up.leg, up.decay, up.new_morphology), (Leg::Forward, Some(DecayKind::Coalescence), Some(Morphology::Trimer)));
    assert!((up.refined_stable.unwrap() - 0.187627).abs() < 1e-5, "{up:?}");
    // back: the trimer holds on to V = 0.12, well below where it formed
    assert_eq!((down.leg, down.decay, down.new_morphology), (Leg::Backward, Some(DecayKind::DeCoalescence), Some(Morphology::Bridges)));
    assert!(down.refined_failed.unwrap() < DECOALESCE && DECOALESCE <= down.refined_stable.unwrap());
    assert!(down.refined_stable.unwrap() - down.refined_failed.unwrap() <= spec.bisect_tol);
    // every grid point is solved once per leg, in the morphology of its side
    let pts = |leg: Leg| -> Vec<(usize, Morphology)> { all.iter().filter(|r| r.leg == leg && r.kind == RowKind::Point).map(|r| (r.step, r.morphology)).collect() };
    let out = pts(Leg::Forward);
    let back = pts(Leg::Backward);
    assert_eq!(out.iter().map(|p| p.0).collect::<Vec<_>>(), (0..=10).collect::<Vec<_>>());
    assert_eq!(back.iter().map(|p| p.0).collect::<Vec<_>>(), (0..10).rev().collect::<Vec<_>>());
    for (step, m) in &out {
        let expect = if spec.value(*step) < 0.187627 { Morphology::Bridges } else { Morphology::Trimer };
        assert_eq!(*m, expect, "way out, step {step}");
    }
    for (step, m) in &back {
        let expect = if spec.value(*step) < DECOALESCE { Morphology::Bridges } else { Morphology::Trimer };
        assert_eq!(*m, expect, "way back, step {step}");
    }
    // hysteresis: at V = 0.157 the way out has bridges, the way back a trimer
    assert!(out.contains(&(3, Morphology::Bridges)) && back.contains(&(3, Morphology::Trimer)));
    // and the whole thing resumes to the same bytes after a crash anywhere
    let reference = std::fs::read(&whole).unwrap();
    for k in 0..s.solver_calls {
        let path = dir.path().join(format!("cut{k}"));
        let mut crash = Crashing { inner: Coalescing { trimer_template: None }, calls: 0, limit: k };
        assert!(sweep::run(&spec, &mut crash, &path).is_err());
        sweep::run(&spec, &mut Coalescing { trimer_template: None }, &path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), reference, "crash after {k} calls");
    }
}

#[test]
fn a_solution_of_another_morphology_is_a_decay() {
    // a solver that silently returns another morphology: the sweep notices
    struct Liar;
    impl SweepSolver for Liar {
        type Hint = ();
        fn engine(&self) -> EngineKind {
            EngineKind::Axisym
        }
        fn supports(&self, m: Morphology) -> trimer::Result<()> {
            AxisymSweep.supports(m)
        }
        fn solve_point(&mut self, scene: &Scene, _: Option<&()>) -> Result<Converged<()>, PointFailure> {
            let mut solution = trimer::engine::Axisym.solve(&trimer::engine::Request::new(scene.clone()))?;
            if scene.control == Control::Volume(0.05) && scene.gap(0, 1) > 0.15 {
                solution.morphology = Morphology::Other;
            }
            Ok(Converged { solution, hint: () })
        }
    }
    let dir = tmp();
    let spec = gap_spec(0.05, 5.0, 0.0, 0.3, 6, Direction::Forward);
    let path = dir.path().join("liar");
    sweep::run(&spec, &mut Liar, &path).unwrap();
    let all = rows(&spec, &path);
    let ev = the_event(&all);
    assert_eq!(ev.decay, Some(DecayKind::MorphologyChanged));
    assert!((ev.refined_stable.unwrap() - 0.15).abs() <= spec.bisect_tol);
    // "other" is not a morphology this engine sweeps: the leg ends there
    assert_eq!(ev.new_morphology, None);
    assert!(ev.reason.contains("not followed"), "{}", ev.reason);
    assert_eq!(all.len(), 5);
}

#[test]
fn cli_sweep_killed_mid_run_resumes_to_the_same_file() {
    // a real SIGKILL of the process while it writes, then the same command again
    let dir = tmp();
    let (killed, whole) = (dir.path().join("killed.csv"), dir.path().join("whole.csv"));
    let args = |out: &Path| -> Vec<String> {
        ["sweep", "--param", "gap", "--from", "0", "--to", "0.5", "--steps", "800", "--volume", "0.05", "--direction", "both", "--out"]
            .iter()
            .map(|s| s.to_string())
            .chain([out.to_str().unwrap().to_string()])
            .collect()
    };
    let mut child = Command::new(env!("CARGO_BIN_EXE_trimer")).args(args(&killed)).stderr(std::process::Stdio::null()).spawn().unwrap();
    // kill once a few hundred rows are durable (polling, not timing)
    let t0 = std::time::Instant::now();
    loop {
        let n = std::fs::read(&killed).map(|b| b.iter().filter(|c| **c == b'\n').count()).unwrap_or(0);
        if n > 300 || t0.elapsed().as_secs() > 120 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    let (code, _, err) = trimer(&args(&whole).iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 0, "{err}");
    let reference = std::fs::read(&whole).unwrap();
    let partial = std::fs::read(&killed).unwrap();
    assert!(!status.success() && partial.len() < reference.len(), "the sweep finished before it was killed: the test did not test");
    // what was finished before the kill is already exactly the reference
    let complete = partial.iter().rposition(|c| *c == b'\n').map_or(0, |i| i + 1);
    assert_eq!(partial[..complete], reference[..complete]);
    let (code, _, err) = trimer(&args(&killed).iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read(&killed).unwrap(), reference, "resumed after SIGKILL, the file differs");
}

// ---------------------------------------------------------------------------
// Evolver sweeps of the two-bead bridge (warm restarts from the previous dump)


use trimer::evolver::EvolverOptions;
use trimer::evolver::runner::EvolverJob;
use trimer::sweep::evolver::{EvolverBridgeSweep, Start};
use trimer::sweep::HintStore;

fn sweep_recording() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/sweep_evolver/gap_v0.05_L2")
}

/// The recorded sweep: gap 0 -> 0.3 in 3 steps at V = 0.05, theta0 = 5 deg,
/// 1/8 model, tol 1e-2, levels 0-2 (`trimer sweep --engine evolver --param gap
/// --from 0 --to 0.3 --steps 3 --volume 0.05 --tol 1e-2 --max-refinements 2`).
fn recorded_opts() -> EvolverOptions {
    EvolverOptions { tol: 1e-2, max_refinements: 2, ..Default::default() }
}

fn evolver_solver(runner: ContentReplay) -> EvolverBridgeSweep<ContentReplay> {
    EvolverBridgeSweep::new(recorded_opts(), runner, true)
}

fn evolver_spec(solver: &EvolverBridgeSweep<ContentReplay>, bisect_tol: f64) -> SweepSpec {
    SweepSpec {
        engine: EngineKind::Evolver,
        bisect_tol,
        engine_settings: Some(solver.settings()),
        ..gap_spec(0.05, 5.0, 0.0, 0.3, 3, Direction::Forward)
    }
}

/// Each point after the first restarts evolver from the dump of the point
/// before (the file the sweep stored for that row), with the beads moved in
/// the script; the forces are those of the recorded CLI sweep and agree with
/// the exact engine within the claimed errors.
#[test]
#[ignore = "the recording predates the exact-bridge start surface (#13): its first job's datafile is not in it; re-record"]
fn evolver_sweep_restarts_each_point_from_the_previous_dump() {
    let dir = tmp();
    let out = dir.path().join("gap.csv");
    let mut solver = evolver_solver(ContentReplay::new(&sweep_recording()));
    let spec = evolver_spec(&solver, 3e-7);
    let s = sweep::run(&spec, &mut solver, &out).unwrap();
    assert_eq!((s.new_rows, s.solver_calls), (4, 4));
    let all = rows(&spec, &out);
    let jobs = solver.runner.issued();
    let names: Vec<&str> = jobs.iter().map(|j| j.name.as_str()).collect();
    // point 1 (touching beads pulled to s = 0.1) fails warm in the recording
    // (evolver exits with an internal error at level 1) and is solved cold
    assert_eq!(
        names,
        ["bridge", "bridge_probe_L2", "bridge_warm", "bridge", "bridge_probe_L2", "bridge_warm", "bridge_probe_L2", "bridge_warm", "bridge_probe_L2"]
    );
    assert_eq!(solver.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::WarmThenCold, Start::Warm, Start::Warm]);
    let warm_jobs: Vec<&EvolverJob> = jobs.iter().filter(|j| j.name == "bridge_warm").collect();
    let store = HintStore::new(&out, 0);
    for (p, row) in all.iter().enumerate() {
        assert_eq!(row.kind, RowKind::Point);
        assert!(row.warm.starts_with(&format!("dump={p}.dmp level=1 ")), "{}", row.warm);
        if p == 0 {
            continue;
        }
        // the warm job loads the previous row's stored dump and moves the beads by the step
        let warm_job = warm_jobs[p - 1];
        let stored = std::fs::read_to_string(store.dir().join(format!("{}.dmp", p - 1))).unwrap();
        assert_eq!(warm_job.datafile, stored, "point {p} does not start from row {}'s dump", p - 1);
        assert!(stored.contains("vertices") && stored.contains("bodies"));
        let ds = all[p].s12 - all[p - 1].s12;
        assert!(warm_job.script.contains(&format!("warm_ds := {}", trimer::evolver::template::fmt_num(ds))), "no move by {ds} in the script");
    }
    // the same rows as the CLI's recorded sweep (same bytes after the header)
    let cli = std::fs::read_to_string(sweep_recording().parent().unwrap().join("gap_v0.05_L2.csv")).unwrap();
    let mine = std::fs::read_to_string(&out).unwrap();
    assert_eq!(mine.lines().skip(1).collect::<Vec<_>>(), cli.lines().skip(1).collect::<Vec<_>>());
    // physics: each point against the exact bridge, within its claimed error
    for (row, rec) in all.iter().zip(&solver.log) {
        let ex = axisym::solve_bridge(row.s12, 5f64.to_radians(), Control::Volume(0.05), Branch::Stable).unwrap();
        let (f, claim) = (row.f12.unwrap(), rec.error_estimate.unwrap());
        assert!((f - ex.force).abs() <= claim * f.abs(), "s {}: F12 {f} vs exact {} (claimed {claim:.2e})", row.s12, ex.force);
        assert!(claim < 0.1, "{claim}");
    }
}

/// A sweep stopped after any job (a crash) and rerun resumes from the last
/// finished point's stored dump: every job of the resumed run is a recorded
/// one (the same inputs: the warm start reads back the very dump), and the
/// file ends up byte-identical to the uninterrupted sweep's.
#[test]
fn evolver_sweep_resumes_from_the_last_finished_points_dump() {
    let dir = tmp();
    let whole = dir.path().join("whole.csv");
    let mut solver = evolver_solver(ContentReplay::new(&sweep_recording()));
    let spec = evolver_spec(&solver, 3e-7);
    sweep::run(&spec, &mut solver, &whole).unwrap();
    let reference = std::fs::read(&whole).unwrap();
    let total_jobs = solver.runner.issued().len();
    for k in 1..total_jobs {
        let path = dir.path().join(format!("cut{k}.csv"));
        let mut crash = ContentReplay::new(&sweep_recording());
        crash.fail_after = Some(k);
        let mut first = evolver_solver(crash);
        let err = sweep::run(&spec, &mut first, &path).unwrap_err();
        assert!(err.to_string().contains("simulated crash"), "{err}");
        let kept = rows(&spec, &path).len();
        let mut again = evolver_solver(ContentReplay::new(&sweep_recording()));
        let s = sweep::run(&spec, &mut again, &path).unwrap();
        assert_eq!(s.resumed_rows, kept);
        assert_eq!(std::fs::read(&path).unwrap(), reference, "crash after {k} jobs: the resumed file differs");
        // the first point of the resumed run starts warm whenever a point was finished
        let starts: Vec<Start> = again.log.iter().map(|r| r.start).collect();
        assert_eq!(starts.first().map(|s| *s != Start::Cold), Some(kept > 0), "k = {k}: {starts:?}");
    }
}

/// Failed points become decay events: a point whose warm start fails (an
/// evolver failure) and whose cold retry fails too is a rupture, bisected
/// from the last stable point's dump; an unstable Hessian verdict is a decay too.
#[test]
#[ignore = "the recording predates the exact-bridge start surface (#13): its first job's datafile is not in it; re-record"]
fn evolver_sweep_records_failed_points_as_decays() {
    // the fourth point's warm job is not recorded: evolver "fails" for it and for the rest
    let dir = tmp();
    let runner = ContentReplay::new(&sweep_recording());
    let path = dir.path().join("fail.csv");
    let mut solver = evolver_solver(runner);
    let spec = evolver_spec(&solver, 0.06);
    solver.runner.jobs.retain(|j| !(j.name == "bridge_warm" && j.dir.ends_with("bridge_warm-3")));
    sweep::run(&spec, &mut solver, &path).unwrap();
    let all = rows(&spec, &path);
    let ev = the_event(&all);
    assert_eq!(ev.decay, Some(DecayKind::Rupture));
    assert!(ev.reason.contains("warm start: evolver run bridge_warm failed") && ev.reason.contains("cold start: evolver run bridge failed"), "{}", ev.reason);
    assert_eq!((ev.last_stable, ev.first_failed), (Some(spec.value(2)), Some(spec.value(3))));
    // one bisection step (bracket 0.1 > 0.06), warm-started from the stable side, fails too
    let (lo, hi) = (ev.refined_stable.unwrap(), ev.refined_failed.unwrap());
    assert_eq!(lo, spec.value(2));
    assert!((hi - 0.25).abs() < 1e-12, "{hi}");
    assert_eq!(solver.log.iter().map(|r| r.start).collect::<Vec<_>>(), [Start::Cold, Start::WarmThenCold, Start::Warm, Start::WarmThenCold, Start::WarmThenCold]);

    // an unstable verdict at the third point (its probe doctored to index 1)
    let mut runner = ContentReplay::new(&sweep_recording());
    let probes = std::sync::atomic::AtomicUsize::new(0);
    runner.edit = Box::new(move |_, name, log| {
        if name != "bridge_probe_L2" || probes.fetch_add(1, std::sync::atomic::Ordering::SeqCst) != 2 {
            return log;
        }
        log.lines()
            .map(|l| {
                let mut w = l.split_whitespace();
                match (w.next(), w.next()) {
                    (Some("TRIMER"), Some("hessian_index")) => "TRIMER hessian_index 1".to_string(),
                    (Some("TRIMER"), Some("ritz_shift")) => "TRIMER ritz_shift -1024".to_string(),
                    (Some("TRIMER"), Some("lowest_eigenvalue")) => format!("TRIMER lowest_eigenvalue -{}", w.next().unwrap()),
                    (Some("TRIMER"), Some("eigenvalues")) => {
                        let v: Vec<&str> = w.collect();
                        let low = v.iter().min_by(|a, b| a.parse::<f64>().unwrap().total_cmp(&b.parse::<f64>().unwrap())).unwrap();
                        format!("TRIMER eigenvalues {}", v.iter().map(|x| if x == low { format!("-{x}") } else { x.to_string() }).collect::<Vec<_>>().join(" "))
                    }
                    _ => l.to_string(),
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    });
    let path = dir.path().join("unstable.csv");
    let mut solver = evolver_solver(runner);
    // no bisection (its steps would overwrite the reason with their own)
    let spec = evolver_spec(&solver, 0.2);
    sweep::run(&spec, &mut solver, &path).unwrap();
    let all = rows(&spec, &path);
    let ev = the_event(&all);
    assert_eq!(ev.decay, Some(DecayKind::Rupture));
    assert!(ev.reason.starts_with("warm start: unstable at fixed V (Hessian index 1"), "{}", ev.reason);
    assert_eq!((ev.last_stable, ev.first_failed), (Some(spec.value(1)), Some(spec.value(2))));
    assert_eq!(all.iter().filter(|r| r.kind == RowKind::Point).count(), 2);
}

/// A real evolver gap sweep (4 points, V = 0.05, theta0 = 5 deg, tol 1e-2,
/// levels 0-3, about 20 s): every point after the first is warm-started and
/// converges; its F12 agrees with the exact engine's sweep at the same points
/// within the claimed error, and the sweep resumes (a rerun computes nothing).
#[test]
fn real_evolver_gap_sweep_agrees_with_the_exact_sweep() {
    let dir = tmp();
    let runner = trimer::evolver::runner::ProcessRunner::locate(None, trimer::evolver::runner::Precision::Double, None).expect("evolver is installed (apt-get install -y evolver-nox)");
    let opts = EvolverOptions { tol: 1e-2, max_refinements: 3, ..Default::default() };
    let mut solver = EvolverBridgeSweep::new(opts, runner, true);
    let spec = SweepSpec { engine: EngineKind::Evolver, engine_settings: Some(solver.settings()), ..gap_spec(0.05, 5.0, 0.0, 0.3, 3, Direction::Forward) };
    let (pe, pa) = (dir.path().join("evolver.csv"), dir.path().join("axisym.csv"));
    sweep::run(&spec, &mut solver, &pe).unwrap();
    let exact_spec = SweepSpec { engine: EngineKind::Axisym, engine_settings: None, ..spec.clone() };
    sweep::run(&exact_spec, &mut AxisymSweep, &pa).unwrap();
    let (ev, ax) = (rows(&spec, &pe), rows(&exact_spec, &pa));
    assert_eq!((ev.len(), ax.len()), (4, 4));
    for ((e, a), rec) in ev.iter().zip(&ax).zip(&solver.log) {
        let (f, fx, claim) = (e.f12.unwrap(), a.f12.unwrap(), rec.error_estimate.unwrap());
        eprintln!("s {:.3}: evolver F12 {f:.6} (claimed {claim:.2e}, {:?}, {:.1} s) exact {fx:.6} ({:.2e})", e.s12, rec.start, rec.wall_s, (f - fx).abs() / fx);
        assert_eq!(e.param, a.param);
        assert!((f - fx).abs() <= claim * f.abs(), "s {}: F12 {f} vs exact {fx} (claimed {claim:.2e})", e.s12);
        assert!(claim <= 1e-2);
    }
    // touching beads pulled to s = 0.1 may fail warm (then cold); the rest start warm
    let starts: Vec<Start> = solver.log.iter().map(|r| r.start).collect();
    assert!(starts[0] == Start::Cold && starts[1] != Start::Cold && starts[2..] == [Start::Warm, Start::Warm], "{starts:?}");
    let rerun = sweep::run(&spec, &mut solver, &pe).unwrap();
    assert_eq!((rerun.new_rows, rerun.solver_calls), (0, 0));
}

/// `trimer sweep --engine evolver` checks for evolver before it writes
/// anything: a missing binary is the install message, and no output appears.
#[test]
fn cli_evolver_sweep_without_evolver_fails_before_writing() {
    let dir = tmp();
    let out = dir.path().join("e.csv");
    let o = out.to_str().unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_trimer"))
        .args(["sweep", "--engine", "evolver", "--param", "gap", "--from", "0", "--to", "0.3", "--steps", "3", "--volume", "0.05", "--out", o])
        .env("TRIMER_EVOLVER", "/nonexistent/evolver")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(err.contains("apt-get install -y evolver-nox"), "{err}");
    assert!(!out.exists() && !HintStore::dir_for(&out).exists());
}

/// The progress a sweep reports (to a recording sink): its stage, then the
/// grid points done out of the total, one more per point; a leg that ends in
/// a decay drops its remaining points from the total, so the last event is
/// "all done". A resumed run starts from the rows it kept.
#[test]
fn a_sweep_reports_points_done_out_of_the_total() {
    use std::rc::Rc;
    use trimer::progress::{scoped, Event, Recording};
    let dir = tmp();
    let r = axisym::rupture(0.05, 5f64.to_radians()).unwrap();
    // 10 grid points, rupture after the fifth or so
    let spec = gap_spec(0.05, 5.0, 0.0, 2.0 * r.rupture_gap + 0.013, 9, Direction::Forward);
    let path = dir.path().join("p.csv");
    let rec = Rc::new(Recording::default());
    scoped(rec.clone(), || sweep::run(&spec, &mut AxisymSweep, &path)).unwrap();
    let points_rows = rows(&spec, &path).iter().filter(|r| r.kind == RowKind::Point).count();
    let ev = rec.events();
    assert!(matches!(&ev[0], Event::Stage(s) if s.contains("sweep gap")), "{ev:?}");
    let pts: Vec<(usize, usize)> = ev.iter().filter_map(|e| if let Event::Points { done, total, resumed: 0 } = e { Some((*done, *total)) } else { None }).collect();
    assert_eq!(pts.first(), Some(&(0, 10)), "{pts:?}");
    assert_eq!(pts.last(), Some(&(points_rows, points_rows)), "{pts:?}");
    assert!(pts.windows(2).all(|w| w[1].0 >= w[0].0 && w[1].0 <= w[0].0 + 1 && w[1].0 <= w[1].1), "{pts:?}");
    assert!((3..10).contains(&points_rows), "{points_rows}");
    // the rerun finds everything done: it starts and ends at the kept rows
    let again = Rc::new(Recording::default());
    scoped(again.clone(), || sweep::run(&spec, &mut AxisymSweep, &path)).unwrap();
    let last = again.events().into_iter().rev().find(|e| matches!(e, Event::Points { .. }));
    assert_eq!(last, Some(Event::Points { done: points_rows, total: points_rows, resumed: points_rows }));
}

/// `--export-mesh-dir`: each grid point's liquid surface goes to
/// DIR/point-NNNN.EXT (NNNN its row); event rows and bisection steps write
/// none; every liquid vertex is outside the beads, and the bridge spans them.
#[test]
fn a_sweep_writes_one_mesh_per_point_named_by_its_row() {
    use trimer::export::MeshFormat;
    use trimer::sweep::MeshDir;
    let dir = tmp();
    let r = axisym::rupture(0.05, 5f64.to_radians()).unwrap();
    let spec = gap_spec(0.05, 5.0, 0.0, 2.0 * r.rupture_gap + 0.013, 6, Direction::Forward);
    let out = dir.path().join("m.csv");
    let meshes = MeshDir::create(dir.path().join("meshes/obj"), MeshFormat::Obj).unwrap();
    sweep::run_exporting(&spec, &mut AxisymSweep, &out, false, Some(&meshes)).unwrap();
    let all = rows(&spec, &out);
    let mut written: Vec<String> = std::fs::read_dir(dir.path().join("meshes/obj")).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    written.sort();
    let points: Vec<&Row> = all.iter().filter(|r| r.kind == RowKind::Point).collect();
    assert!(all.iter().any(|r| r.kind == RowKind::Event) && points.len() >= 3, "{all:?}");
    assert_eq!(written, points.iter().map(|p| format!("point-{:04}.obj", p.row)).collect::<Vec<_>>());
    for p in &points {
        let text = std::fs::read_to_string(meshes.path_of(p.row)).unwrap();
        assert!(text.contains("o liquid") && text.contains("o bead1") && text.contains("o bead2"));
        // the liquid's vertices (before the first bead object): outside both beads, between them
        let liquid = text.split("o bead1").next().unwrap();
        let centre = 1.0 + p.s12 / 2.0;
        let vs: Vec<[f64; 3]> = liquid.lines().filter_map(|l| l.strip_prefix("v ")).map(|l| {
            let x: Vec<f64> = l.split_whitespace().map(|w| w.parse().unwrap()).collect();
            [x[0], x[1], x[2]]
        }).collect();
        assert!(vs.len() > 100, "{}", vs.len());
        for v in &vs {
            for c in [-centre, centre] {
                let d = ((v[0] - c).powi(2) + v[1].powi(2) + v[2].powi(2)).sqrt();
                assert!(d >= 1.0 - 1e-6, "row {}: vertex {v:?} inside a bead ({d})", p.row);
            }
        }
        let (lo, hi) = vs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v[0]), b.max(v[0])));
        assert!(lo < -p.s12 / 2.0 && hi > p.s12 / 2.0, "row {}: the bridge spans {lo}..{hi}", p.row);
    }
    // .vtu (the CLI's default format) is valid XML with the triangles in it
    let vtu = MeshDir::create(dir.path().join("vtu"), MeshFormat::Vtu).unwrap();
    let out2 = dir.path().join("m2.csv");
    sweep::run_exporting(&SweepSpec { steps: 1, to: 0.1, ..spec.clone() }, &mut AxisymSweep, &out2, false, Some(&vtu)).unwrap();
    let text = std::fs::read_to_string(vtu.path_of(1)).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    assert!(doc.descendants().any(|n| n.has_tag_name("Piece") && n.attribute("NumberOfCells").is_some_and(|c| c.parse::<usize>().unwrap() > 100)));
    assert!(vtu.path_of(1).with_file_name("point-0001.beads.vtu").exists());
}

/// A bad mesh directory, or a solver that hands out no surface, fails before
/// the first point (no sweep file is created).
#[test]
fn a_bad_mesh_dir_or_a_solver_without_surfaces_fails_before_any_point() {
    use trimer::export::MeshFormat;
    use trimer::sweep::MeshDir;
    let dir = tmp();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let e = MeshDir::create(&file, MeshFormat::Vtu).unwrap_err();
    assert!(e.to_string().contains("export-mesh-dir") && e.to_string().contains("is a file"), "{e}");
    assert!(MeshDir::create(file.join("sub"), MeshFormat::Vtu).is_err());
    let meshes = MeshDir::create(dir.path().join("m"), MeshFormat::Vtu).unwrap();
    let out = dir.path().join("never.csv");
    let mut solver = Counting::default();
    let e = sweep::run_exporting(&gap_spec(0.05, 5.0, 0.0, 0.2, 2, Direction::Forward), &mut solver, &out, false, Some(&meshes)).unwrap_err();
    assert!(matches!(&e, TrimerError::Unsupported { what, .. } if what == "--export-mesh-dir"), "{e}");
    assert_eq!(solver.calls, 0);
    assert!(!out.exists());
    // the CLI: a file as the directory is refused, the sweep never starts
    let o = dir.path().join("cli.csv");
    let (code, _, err) = trimer(&["sweep", "--param", "gap", "--from", "0", "--to", "0.2", "--steps", "2", "--volume", "0.05", "--out", o.to_str().unwrap(), "--export-mesh-dir", file.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(!o.exists());
}

/// The evolver bridge sweep (replayed from its recording) writes each
/// point's whole surface: the mirror images of the 1/8 model unfolded.
#[test]
#[ignore = "the recording predates the exact-profile start surface (#13): re-record (tests/data/README.md)"]
fn an_evolver_sweep_exports_each_points_whole_surface() {
    use trimer::export::MeshFormat;
    use trimer::sweep::MeshDir;
    let dir = tmp();
    let out = dir.path().join("gap.csv");
    let mut solver = evolver_solver(ContentReplay::new(&sweep_recording()));
    let spec = evolver_spec(&solver, 3e-7);
    let meshes = MeshDir::create(dir.path().join("m"), MeshFormat::Obj).unwrap();
    let s = sweep::run_exporting(&spec, &mut solver, &out, false, Some(&meshes)).unwrap();
    assert_eq!(s.new_rows, 4);
    for row in 0..4 {
        let text = std::fs::read_to_string(meshes.path_of(row)).unwrap();
        let liquid = text.split("o bead1").next().unwrap();
        let xs: Vec<f64> = liquid.lines().filter_map(|l| l.strip_prefix("v ")).map(|l| l.split_whitespace().next().unwrap().parse().unwrap()).collect();
        // whole: vertices on both sides of every mirror plane (x here)
        assert!(xs.iter().any(|x| *x < -0.1) && xs.iter().any(|x| *x > 0.1), "row {row}");
    }
    // the rows are those of the sweep without meshes
    let cli = std::fs::read_to_string(sweep_recording().parent().unwrap().join("gap_v0.05_L2.csv")).unwrap();
    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().skip(1).collect::<Vec<_>>(), cli.lines().skip(1).collect::<Vec<_>>());
}

/// A two-bead bridge of the exact engine that "decays" below the gap
/// `limit` (a synthetic branch end), counting its calls; past the end it
/// hands back the solution it rejected as `unstable` when `far` is set.
struct EndsBelow {
    limit: f64,
    calls: Vec<f64>,
    crash_after: Option<usize>,
    far: bool,
}

impl EndsBelow {
    fn new(limit: f64) -> Self {
        EndsBelow { limit, calls: Vec::new(), crash_after: None, far: false }
    }
}

impl SweepSolver for EndsBelow {
    type Hint = AxisymHint;
    fn engine(&self) -> EngineKind {
        EngineKind::Axisym
    }
    fn supports(&self, m: Morphology) -> trimer::Result<()> {
        AxisymSweep.supports(m)
    }
    fn solve_point(&mut self, scene: &Scene, hint: Option<&AxisymHint>) -> Result<Converged<AxisymHint>, PointFailure> {
        if self.crash_after.is_some_and(|n| self.calls.len() >= n) {
            return Err(PointFailure::Error(TrimerError::NotConverged { reason: "simulated crash".into() }));
        }
        let s = scene.gap(0, 1);
        self.calls.push(s);
        let c = AxisymSweep.solve_point(scene, hint)?;
        if s < self.limit {
            let unstable = self.far.then(|| Box::new(c.solution));
            return Err(PointFailure::Decay { kind: DecayKind::Rupture, reason: format!("below {}", self.limit), new_morphology: None, unstable });
        }
        Ok(c)
    }
    fn encode_hint(&self, h: &AxisymHint) -> String {
        AxisymSweep.encode_hint(h)
    }
    fn decode_hint(&self, t: &str) -> Option<AxisymHint> {
        AxisymSweep.decode_hint(t)
    }
    fn describe_unstable(&self, scene: &Scene, _: &trimer::solution::Solution) -> String {
        format!("#far-gap {}", scene.gap(0, 1))
    }
}

/// The dimer window's walk down in miniature: grid 0.14, 0.135, 0.13,
/// 0.125 with the branch ending below 0.1285 and a bisection tolerance of
/// 0.0025. The bracket (0.13, 0.125) is halved once, to (0.13, 0.1275),
/// whose width 0.0025000000000000022 equals the tolerance but for
/// rounding: the bisection stops there (session 9's run solved 0.12875
/// too, a cold dimer point for nothing).
#[test]
fn a_bracket_equal_to_the_tolerance_up_to_rounding_is_not_halved_again() {
    let dir = tmp();
    let spec = SweepSpec { bisect_tol: 0.0025, ..gap_spec(0.05, 5.0, 0.14, 0.125, 3, Direction::Forward) };
    let mut s = EndsBelow::new(0.1285);
    let path = dir.path().join("down.csv");
    let sum = sweep::run(&spec, &mut s, &path).unwrap();
    let ev = rows(&spec, &path).into_iter().find(|r| r.kind == RowKind::Event).unwrap();
    let (lo, hi) = (ev.refined_stable.unwrap(), ev.refined_failed.unwrap());
    assert!((lo - 0.13).abs() < 1e-15 && (hi - 0.1275).abs() < 1e-15, "{lo} {hi}");
    assert!(lo - hi > 0.0025, "the case of rounding: {}", lo - hi);
    assert_eq!(sum.solver_calls, 5, "4 grid points and one bisection step: {:?}", s.calls);
    assert!(sweep::within_tol(lo - hi, 0.0025) && !sweep::within_tol(0.0026, 0.0025));
}

/// A sweep killed after its stable points, resumed: the bracket's stable
/// end is not solved again (its physical columns come from its stored
/// row), and the file is byte for byte the uninterrupted one; the same in
/// `both` mode, whose way back starts from the out leg's stored turn.
#[test]
fn a_resumed_sweep_does_not_solve_its_stable_end_again() {
    let dir = tmp();
    for direction in [Direction::Forward, Direction::Both] {
        let spec = SweepSpec { bisect_tol: 0.0025, ..gap_spec(0.05, 5.0, 0.14, 0.125, 3, direction) };
        let whole = dir.path().join(format!("whole-{direction:?}.csv"));
        let mut s = EndsBelow::new(0.1285);
        sweep::run(&spec, &mut s, &whole).unwrap();
        // grid 0.14, 0.135, 0.13, 0.125, bisection 0.1275; back: 0.135, 0.14
        let expect = if direction == Direction::Both { 7 } else { 5 };
        assert_eq!(s.calls.len(), expect, "{direction:?}: {:?}", s.calls);
        let cut = dir.path().join(format!("cut-{direction:?}.csv"));
        let mut first = EndsBelow { crash_after: Some(3), ..EndsBelow::new(0.1285) };
        assert!(sweep::run(&spec, &mut first, &cut).is_err());
        assert_eq!(rows(&spec, &cut).len(), 3);
        let mut again = EndsBelow::new(0.1285);
        let sum = sweep::run(&spec, &mut again, &cut).unwrap();
        assert_eq!(sum.solver_calls, expect - 3, "{direction:?}: resumed calls {:?}", again.calls);
        assert!(again.calls.iter().all(|g| (g - 0.13).abs() > 1e-12), "the stable end 0.13 solved again: {:?}", again.calls);
        assert_eq!(std::fs::read(&cut).unwrap(), std::fs::read(&whole).unwrap(), "{direction:?}");
    }
}

/// A decay that hands back the unstable solution it rejected: the event
/// row's `warm` carries the solver's description of the one at the
/// bracket's final failed end (0.1275, not the grid's 0.125), after the
/// stable end's hint.
#[test]
fn the_event_row_describes_the_unstable_solution_at_the_failed_end() {
    let dir = tmp();
    let spec = SweepSpec { bisect_tol: 0.0025, ..gap_spec(0.05, 5.0, 0.14, 0.125, 3, Direction::Forward) };
    let path = dir.path().join("far.csv");
    sweep::run(&spec, &mut EndsBelow { far: true, ..EndsBelow::new(0.1285) }, &path).unwrap();
    let ev = rows(&spec, &path).into_iter().find(|r| r.kind == RowKind::Event).unwrap();
    let (hint, far) = ev.warm.split_once(" #far-gap ").unwrap_or_else(|| panic!("{}", ev.warm));
    assert!(hint.starts_with("P="), "{}", ev.warm);
    assert!((far.parse::<f64>().unwrap() - 0.1275).abs() < 1e-12, "{}", ev.warm);
    // without it, the stable end's hint alone
    let plain = dir.path().join("plain.csv");
    sweep::run(&spec, &mut EndsBelow::new(0.1285), &plain).unwrap();
    assert!(!rows(&spec, &plain).iter().any(|r| r.warm.contains("#far")));
}
