//! The paper's force and curvature figures for `trimer reproduce`: the
//! forces of three pendular bridges against V and P (Fig. 7, and the matched
//! states of Fig. 9), the trimer's and dimer's forces along the diagram's
//! families (Fig. 8), and the mean curvature at the trimer's decay against
//! s12 (Fig. 6c). Figures numbered as in the paper's source
//! (`fig:two_decay_modes` is 6, `fig:forces_bridges` 7, `fig:forces_trimer`
//! 8, `fig:comparison` 9).
//!
//! Sources, nothing new run for the trimer here (Fig. 9's trimer at
//! s12 = 0 is solved by [`super::matched`] and handed in):
//! - three bridges: the exact engine ([`crate::axisym::bridges`],
//!   milliseconds a state) on a grid of s12 at fixed V and at fixed P
//!   (s13 = s23 = 0), each walk up in s12 to where the ensemble stops being
//!   stable (bisected to 1e-4): `forces_bridges.csv`;
//! - trimer and dimer: the stable points of the diagram's families
//!   (`curves.csv`: V, P, F12, F13 per point), written as `forces_trimer.csv`;
//! - Fig. 6c: the trimer's located line points (`lines.csv`), H = P / 2
//!   (the paper's Young-Laplace P = 2 H gamma, H the arithmetic mean of the
//!   principal curvatures as in its experiments section; its theory section
//!   calls H their sum, which would double |H|): `curvature.csv`.
//!
//! Each number the paper states in the text about these figures becomes a
//! [`Claim`]: the paper's printed value, the computed value with an
//! uncertainty (for "about 5, insensitive to V" claims: the mean and half the
//! range over the states the sentence is about), or why it was not computed.

use std::fmt::Write;
use std::path::Path;

use crate::axisym::{Branch, bridges};
use crate::error::Result;
use crate::scene::Control;

/// One number the paper states, and the computed one.
pub struct Claim {
    pub what: String,
    /// As printed (its last digit sets the rounding allowance).
    pub paper: String,
    pub computed: std::result::Result<(f64, f64), String>,
    /// What to know when reading the verdict (the formula behind a number, a
    /// likely cause of a difference).
    pub note: Option<String>,
}

/// A state of three bridges (s13 = s23 = 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BridgeState {
    pub s12: f64,
    pub volume: f64,
    pub pressure: f64,
    pub f12: f64,
    pub f13: f64,
}

/// The stable three-bridge state at (s12, control), or None when there is
/// none (no solution, or unstable: volume exchange, coalescence).
pub fn bridge_state(s12: f64, theta0_deg: f64, control: Control) -> Option<BridgeState> {
    let b = bridges::solve([s12, 0.0, 0.0], theta0_deg.to_radians(), control, Branch::Stable).ok()?;
    b.verdict.stable.then(|| BridgeState { s12, volume: b.volume, pressure: b.pressure, f12: b.bridges[0].force, f13: b.bridges[1].force })
}

/// The stable states from s12 = 0 upwards in steps of `step`, and the last
/// stable one before the limit, bisected to 1e-4 in s12 (None if the walk
/// never leaves the stable set below s12 = 1).
pub fn bridge_walk(theta0_deg: f64, control: Control, step: f64) -> (Vec<BridgeState>, Option<BridgeState>) {
    let mut states = Vec::new();
    let mut s = 0.0;
    while s <= 1.0 + 1e-12 {
        match bridge_state(s, theta0_deg, control) {
            Some(st) => states.push(st),
            None => {
                let Some(last) = states.last().copied() else { return (states, None) };
                let (mut lo, mut hi, mut best) = (last.s12, s, last);
                while hi - lo > 1e-4 {
                    let mid = 0.5 * (lo + hi);
                    match bridge_state(mid, theta0_deg, control) {
                        Some(st) => (lo, best) = (mid, st),
                        None => hi = mid,
                    }
                }
                return (states, Some(best));
            }
        }
        s = ((s + step) * 1e9).round() / 1e9;
    }
    (states, None)
}

/// The volumes and pressures of the bridge walks (Fig. 7 a-c at fixed V,
/// d-f at fixed P).
pub const BRIDGE_VOLUMES: [f64; 6] = [0.02, 0.05, 0.1, 0.116, 0.1644, 0.2];
pub const BRIDGE_PRESSURES: [f64; 5] = [-12.0, -8.0, -6.0, -4.5, -3.0];

/// (mean, half the range) of the values, or why there are none.
fn spread(xs: &[f64], why: &str) -> std::result::Result<(f64, f64), String> {
    let xs: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if xs.is_empty() {
        return Err(why.to_string());
    }
    let (lo, hi) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    Ok((xs.iter().sum::<f64>() / xs.len() as f64, 0.5 * (hi - lo)))
}

/// F12 of three bridges at s12 = 0 in the limit V -> 0: the exact states at
/// V = 1e-4, 1e-6, 1e-8 extrapolated linearly in sqrt(V) (the leading
/// correction) from the last two; the uncertainty is the change from the
/// extrapolation of the first two.
pub fn f12_at_zero_volume(theta0_deg: f64) -> std::result::Result<(f64, f64), String> {
    let f = |v: f64| bridge_state(0.0, theta0_deg, Control::Volume(v)).map(|s| s.f12).ok_or_else(|| format!("no exact bridge at V = {v}"));
    let (a, b, c) = (f(1e-4)?, f(1e-6)?, f(1e-8)?);
    // x = sqrt(V): 1e-2, 1e-3, 1e-4
    let lin = |(x0, y0): (f64, f64), (x1, y1): (f64, f64)| y1 - x1 * (y1 - y0) / (x1 - x0);
    let (coarse, fine) = (lin((1e-2, a), (1e-3, b)), lin((1e-3, b), (1e-4, c)));
    Ok((fine, (fine - coarse).abs()))
}

/// The volume of three bridges at s12 = 0 and pressure `p` (the exact
/// engine solves it directly; its error is the engine's, below 1e-8).
fn volume_at(theta0_deg: f64, p: f64) -> std::result::Result<(f64, f64), String> {
    bridge_state(0.0, theta0_deg, Control::Pressure(p)).map(|s| (s.volume, 1e-8)).ok_or_else(|| format!("no stable three-bridge state at s12 = 0, P = {p}"))
}

/// The contact angle the Fig. 9 volumes are also computed at: the paper's
/// experiments give a receding angle of up to 10 deg, and at 10 deg the
/// exact three bridges reproduce both of Fig. 9's volumes (0.116 at P = -6,
/// 0.1644 at P = -4.5) to the printed digits, where 5 deg gives 0.1213 and
/// 0.1720 (4.4 % more, at both).
pub const OTHER_THETA_DEG: f64 = 10.0;

/// One row of `curves.csv` as the figures read it.
#[derive(Clone, Debug, PartialEq)]
pub struct FamilyPoint {
    pub task: String,
    pub morphology: String,
    pub s12: f64,
    pub volume: f64,
    pub pressure: f64,
    pub f12: f64,
    pub f13: f64,
}

fn read_curves(dir: &Path) -> Vec<FamilyPoint> {
    let Ok(mut r) = csv::Reader::from_path(dir.join("curves.csv")) else { return Vec::new() };
    let Ok(h) = r.headers().cloned() else { return Vec::new() };
    let col = |name: &str| h.iter().position(|c| c == name);
    let (Some(t), Some(s), Some(v), Some(p), Some(f12), Some(f13)) = (col("task"), col("s12"), col("volume"), col("pressure"), col("F12"), col("F13")) else { return Vec::new() };
    let m = col("morphology");
    r.records()
        .filter_map(|x| x.ok())
        .filter_map(|x| {
            let n = |i: usize| x.get(i)?.parse::<f64>().ok();
            Some(FamilyPoint { task: x.get(t)?.to_string(), morphology: m.and_then(|i| x.get(i)).unwrap_or("trimer").to_string(), s12: n(s)?, volume: n(v)?, pressure: n(p)?, f12: n(f12)?, f13: n(f13)? })
        })
        .collect()
}

/// The trimer's F12 and F13 at pressure `p` on its families: on each family
/// whose stable points bracket P = p, both forces interpolated linearly in
/// P, with the exact single bridge's forces at the same P (F12 at the
/// family's s12, F13 at contact). Returns (s12, trimer F12 / bridge F12,
/// trimer F13 / bridge F13) per family.
fn ratios_at(points: &[FamilyPoint], theta0_deg: f64, p: f64) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    let mut tasks: Vec<&str> = points.iter().filter(|x| x.morphology == "trimer").map(|x| x.task.as_str()).collect();
    tasks.dedup();
    for task in tasks {
        let fam: Vec<&FamilyPoint> = points.iter().filter(|x| x.task == task).collect();
        for w in fam.windows(2) {
            let (a, b) = (w[0], w[1]);
            if (a.pressure - p) * (b.pressure - p) > 0.0 || a.pressure == b.pressure {
                continue;
            }
            let t = (p - a.pressure) / (b.pressure - a.pressure);
            let (f12, f13) = (a.f12 + t * (b.f12 - a.f12), a.f13 + t * (b.f13 - a.f13));
            let th = theta0_deg.to_radians();
            let single = |gap: f64| crate::axisym::solve_bridge(gap, th, Control::Pressure(p), Branch::Stable).ok().map(|b| b.force);
            if let (Some(b12), Some(b13)) = (single(a.s12), single(0.0)) {
                out.push((a.s12, f12 / b12, f13 / b13));
            }
            break;
        }
    }
    out
}

/// The figures' data written into `out` (`forces_bridges.csv`,
/// `forces_trimer.csv`, `curvature.csv`) and the paper's claims about them,
/// from the diagram in `diagram_dir` and the exact engine at `theta0_deg`;
/// `matched_trimer`: Fig. 9's trimer rows ([`super::matched::claims`]),
/// placed after its three-bridge rows.
pub fn compute(out: &Path, diagram_dir: &Path, theta0_deg: f64, matched_trimer: Vec<Claim>) -> Result<Vec<Claim>> {
    let mut claims = Vec::new();
    // Fig. 7: three bridges
    let mut csv = String::from("control,fixed,s12,volume,pressure,F12,F13,last_stable\n");
    let mut at_zero = Vec::new();
    let mut f13_all = Vec::new();
    let mut f12_limit = Vec::new();
    let walks = BRIDGE_VOLUMES.iter().map(|&v| ("volume", v, Control::Volume(v))).chain(BRIDGE_PRESSURES.iter().map(|&p| ("pressure", p, Control::Pressure(p))));
    {
        for (name, fixed, c) in walks {
            let (states, last) = bridge_walk(theta0_deg, c, 0.02);
            for (st, is_last) in states.iter().map(|s| (s, false)).chain(last.iter().map(|s| (s, true))) {
                let _ = writeln!(csv, "{name},{fixed},{},{},{},{},{},{is_last}", st.s12, st.volume, st.pressure, st.f12, st.f13);
            }
            if name == "volume" {
                if let Some(z) = states.first().filter(|s| s.s12 == 0.0 && (0.05..=0.2).contains(&fixed)) {
                    at_zero.push(z.f12);
                }
                if (0.05..=0.2).contains(&fixed) {
                    f13_all.extend(states.iter().map(|s| s.f13));
                }
                if let Some(l) = last {
                    f12_limit.push(l.f12);
                }
            }
        }
    }
    crate::diagram::output::write_atomic(&out.join("forces_bridges.csv"), &csv)?;
    claims.push(Claim {
        what: "Fig. 7a: three bridges, F12 at s12 = 0 (V 0.05-0.2; mean, half range)".into(),
        paper: "5".into(),
        computed: spread(&at_zero, "no stable state at s12 = 0"),
        note: None,
    });
    claims.push(Claim {
        what: "Fig. 7a: three bridges, F12 at the stability limit s12* (V 0.02-0.2; mean, half range)".into(),
        paper: "0".into(),
        computed: spread(&f12_limit, "no stability limit found below s12 = 1"),
        note: Some("the limit is where the exact ensemble stops being stable (volume exchange or coalescence), bisected to 1e-4 in s12; the gap bridge still pulls there (a bridge's force stays finite up to its folds), so F12 -> 0 cannot hold at this limit: the paper's 'about 0' reads as the lowest band of its colour map (0.8-1.3 here, rising with V)".into()),
    });
    let limit = 2.0 * std::f64::consts::PI * theta0_deg.to_radians().cos();
    claims.push(Claim {
        what: "Fig. 7a: F12 at s12 = 0 as V -> 0 (extrapolated linearly in sqrt(V) from V = 1e-6, 1e-8; uncertainty: the change from 1e-4, 1e-6)".into(),
        paper: "6.23".into(),
        computed: f12_at_zero_volume(theta0_deg),
        note: Some(format!(
            "the paper's own limit 2 pi cos(theta0) is {limit:.4} at theta0 = {theta0_deg} deg; its printed 6.23 is 2 pi cos(theta) at theta = {:.1} deg, so the printed number, not the limit, is off (a rounding or typing slip)",
            (6.23 / (2.0 * std::f64::consts::PI)).acos().to_degrees()
        )),
    });
    claims.push(Claim {
        what: "Fig. 7b: three bridges, F13 (V 0.05-0.2, all stable s12; mean, half range)".into(),
        paper: "5.5".into(),
        computed: spread(&f13_all, "no stable states"),
        note: Some("F13 rises as V falls (forces_bridges.csv: 5.60 at V = 0.02); the paper derives its 5.5 'from F12 at s12 = 0', which it gives as about 5 (the same bridge by symmetry; 5.26 here), so the two printed values differ by more than their own rounding".into()),
    });
    // pressure control, near coalescence: walk P up at s12 = 0 to the last stable state
    let coal = {
        let mut p = -12.0;
        let mut last = None;
        while p < 0.0 {
            match bridge_state(0.0, theta0_deg, Control::Pressure(p)) {
                Some(s) => last = Some(s),
                None if last.is_some() => break,
                None => {}
            }
            p += 0.01;
        }
        last
    };
    for (what, f) in [("F12", (|s: &BridgeState| s.f12) as fn(&BridgeState) -> f64), ("F13", |s: &BridgeState| s.f13)] {
        claims.push(Claim {
            what: format!("Fig. 7{}: three bridges at fixed P, {what} at s12 = 0 next to the coalescence line", if what == "F12" { "d" } else { "e" }),
            paper: "5".into(),
            computed: coal.map(|s| (f(&s), 0.0)).ok_or_else(|| "no stable state at s12 = 0 for P in [-12, 0)".to_string()),
            note: coal.map(|s| format!("the last stable P at s12 = 0 in steps of 0.01: {:.2} (V = {:.4})", s.pressure, s.volume)),
        });
    }
    // Fig. 9: the matched states
    for (p, v) in [(-6.0, "0.116"), (-4.5, "0.1644")] {
        // the likely cause of a difference: the contact angle (volume at fixed P depends on it)
        let other = volume_at(OTHER_THETA_DEG, p).ok().map(|(x, _)| format!("at theta0 = {OTHER_THETA_DEG} deg the exact engine gives V = {x:.4}: if that matches the paper's digits, Fig. 9's three-bridge curves were computed at {OTHER_THETA_DEG} deg, not {theta0_deg}"));
        claims.push(Claim { what: format!("Fig. 9: three bridges at s12 = 0 with P = {p}: V (chosen so that the V- and P-controlled curves meet at s12 = 0)"), paper: v.into(), computed: volume_at(theta0_deg, p), note: other });
    }
    claims.extend(matched_trimer);
    // Fig. 8: trimer and dimer forces along the diagram's families
    let pts = read_curves(diagram_dir);
    let mut t = String::from("task,morphology,s12,volume,pressure,F12,F13\n");
    for x in &pts {
        let _ = writeln!(t, "{},{},{},{},{},{},{}", x.task, x.morphology, x.s12, x.volume, x.pressure, x.f12, x.f13);
    }
    crate::diagram::output::write_atomic(&out.join("forces_trimer.csv"), &t)?;
    let of = |m: &str| -> Vec<&FamilyPoint> { pts.iter().filter(|x| x.morphology == m).collect() };
    claims.push(Claim {
        what: "Fig. 8b: trimer F13 ('around 6', hardly depending on V; all stable points; mean, half range)".into(),
        paper: "6".into(),
        computed: spread(&of("trimer").iter().map(|x| x.f13).collect::<Vec<_>>(), "no trimer points in curves.csv"),
        note: None,
    });
    claims.push(Claim {
        what: "Fig. 8b: dimer F13 (about 5, rather constant; the dimer window's points at s12 = 0; mean, half range)".into(),
        paper: "5".into(),
        computed: spread(&of("dimer").iter().map(|x| x.f13).collect::<Vec<_>>(), "no dimer points (the diagram was run without --dimer-window, or its dimer families found none)"),
        note: None,
    });
    let r = ratios_at(&pts, theta0_deg, -4.5);
    for (i, what) in ["F12 (at the family's s12)", "F13 (at contact)"].into_iter().enumerate() {
        let xs: Vec<f64> = r.iter().map(|x| if i == 0 { x.1 } else { x.2 }).collect();
        claims.push(Claim {
            what: format!("Fig. 8d-e: trimer {what} over the single bridge's at P = -4.5"),
            paper: "1.1".into(),
            computed: spread(&xs, "no trimer family's stable points bracket P = -4.5"),
            note: (!r.is_empty()).then(|| format!("families at s12 = {}", r.iter().map(|x| format!("{:.3}", x.0)).collect::<Vec<_>>().join(", "))),
        });
    }
    // Fig. 6c: mean curvature at the trimer's decay
    let mut c = String::from("s12,line,volume,pressure,H\n");
    let mut hs = Vec::new();
    if let Ok(mut rd) = csv::Reader::from_path(diagram_dir.join("lines.csv")) {
        for x in rd.records().filter_map(|x| x.ok()) {
            let (Some(line), Some(s12), Some(v), Some(p), Some(m)) = (x.get(0), x.get(1).and_then(|s| s.parse::<f64>().ok()), x.get(2).and_then(|s| s.parse::<f64>().ok()), x.get(3).and_then(|s| s.parse::<f64>().ok()), x.get(4)) else { continue };
            if m != "trimer" {
                continue;
            }
            let _ = writeln!(c, "{s12},{line},{v},{p},{}", p / 2.0);
            hs.push((s12, line.to_string(), p / 2.0));
        }
    }
    crate::diagram::output::write_atomic(&out.join("curvature.csv"), &c)?;
    claims.push(Claim {
        what: format!(
            "Fig. 6c: H = P/2 at the trimer's decay (no value stated; computed: {})",
            if hs.is_empty() { "none".to_string() } else { hs.iter().map(|(s, l, h)| format!("s12 {s:.3} {l} H {h:.3}")).collect::<Vec<_>>().join("; ") }
        ),
        paper: "-".into(),
        computed: Err("the paper states no curvature value, only the kink at s12 ~ 0.12 (the crossover row of the volume-plane table)".into()),
        note: None,
    });
    Ok(claims)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact three-bridge states behind Fig. 7: F12 at touching beads
    /// tends to 2 pi cos(theta0) as V -> 0; the state at fixed P and the one
    /// at its volume are the same state (P back to 1e-6); the walk at fixed
    /// V stops at a stability limit with F12 below its value at contact.
    #[test]
    fn three_bridge_states_meet_their_limits_and_both_controls_agree() {
        let limit = 2.0 * std::f64::consts::PI * 5f64.to_radians().cos();
        let tiny = bridge_state(0.0, 5.0, Control::Volume(1e-6)).unwrap();
        assert!(tiny.f12 < limit, "{tiny:?} vs {limit}");
        let (f0, u0) = f12_at_zero_volume(5.0).unwrap();
        assert!((f0 - limit).abs() <= u0 && u0 < 0.05, "{f0} +- {u0} vs {limit}");
        let (v, _) = volume_at(5.0, -6.0).unwrap();
        let back = bridge_state(0.0, 5.0, Control::Volume(v)).unwrap();
        assert!((back.pressure + 6.0).abs() < 1e-6, "{back:?}");
        // the Fig. 9 finding: at 10 deg both matched volumes are the paper's to its digits
        assert!((volume_at(OTHER_THETA_DEG, -6.0).unwrap().0 - 0.116).abs() < 5e-4 && (volume_at(OTHER_THETA_DEG, -4.5).unwrap().0 - 0.1644).abs() < 5e-5);
        assert!((volume_at(5.0, -6.0).unwrap().0 - 0.116).abs() > 5e-3, "and at 5 deg they are not");
        let (states, last) = bridge_walk(5.0, Control::Volume(0.1), 0.05);
        let last = last.expect("a stability limit below s12 = 1");
        assert!(states.len() >= 2 && last.s12 > states[0].s12 && last.f12 < states[0].f12, "{states:?} {last:?}");
        assert!(bridge_state(last.s12 + 1e-3, 5.0, Control::Volume(0.1)).is_none(), "just past the limit: no stable ensemble");
    }

    /// compute() on a diagram with one trimer family crossing P = -4.5 and
    /// one dimer point: the CSVs are written, the trimer/bridge ratio is read
    /// at the crossing, the dimer's F13 is its own, Fig. 6c lists H = P/2.
    #[test]
    fn the_figures_read_the_diagram_files() {
        let t = tempfile::tempdir().unwrap();
        let th = 5f64.to_radians();
        let b12 = crate::axisym::solve_bridge(0.05, th, Control::Pressure(-4.5), Branch::Stable).unwrap().force;
        let b13 = crate::axisym::solve_bridge(0.0, th, Control::Pressure(-4.5), Branch::Stable).unwrap().force;
        // F12, F13 exactly 1.1 x the single bridge's at P = -4.5, halfway between the points
        let c = format!(
            "task,s12,volume,pressure,d,h,lambda,F12,F13,morphology\nA,0.05,0.28,-4.0,,,,{a},{c},trimer\nA,0.05,0.26,-5.0,,,,{b},{d},trimer\nD,0.0,0.13,-4.1,,,,0.03,5.1,dimer\n",
            a = 1.1 * b12 - 0.1,
            b = 1.1 * b12 + 0.1,
            c = 1.1 * b13 + 0.2,
            d = 1.1 * b13 - 0.2
        );
        std::fs::write(t.path().join("curves.csv"), c).unwrap();
        std::fs::write(t.path().join("lines.csv"), "line,s12,volume,pressure,morphology_before\nburst,0.1,0.0936,-8.2,trimer\npop_out,0,0.15,-4,dimer\n").unwrap();
        let claims = compute(t.path(), t.path(), 5.0, Vec::new()).unwrap();
        for f in ["forces_bridges.csv", "forces_trimer.csv", "curvature.csv"] {
            assert!(t.path().join(f).is_file(), "{f}");
        }
        let get = |k: &str| claims.iter().find(|c| c.what.contains(k)).unwrap_or_else(|| panic!("{k}"));
        let (r12, u12) = get("trimer F12 (at the family's s12) over").computed.clone().unwrap();
        assert!((r12 - 1.1).abs() < 1e-9 && u12 == 0.0, "{r12}");
        assert!((get("trimer F13 (at contact) over").computed.clone().unwrap().0 - 1.1).abs() < 1e-9);
        assert_eq!(get("dimer F13").computed.clone().unwrap(), (5.1, 0.0));
        assert!(get("Fig. 6c").what.contains("s12 0.100 burst H -4.100"), "{}", get("Fig. 6c").what);
        assert!(std::fs::read_to_string(t.path().join("curvature.csv")).unwrap().lines().count() == 2, "the dimer's line is not a trimer decay");
        assert!(get("as V -> 0").note.as_ref().unwrap().contains("6.2593"));
    }
}
