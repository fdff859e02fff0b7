//! Stability of a converged evolver state: the lowest eigenvalues and the
//! index of the energy Hessian, in the volume ensemble (fixed V, the volume
//! constraint projected out by evolver) and the pressure ensemble (fixed P, no
//! constraint, energy E - P V). Owner: stability work.
//!
//! # How it works
//! [`script_fragment`] returns evolver commands to append to a command script
//! once the state has converged (or to run on a converged level dump). They
//! 1. switch on `hessian_normal` (one degree of freedom per vertex, along the
//!    surface normal or the datafile's `hessian_special_normal_vector`: the
//!    tangential slither modes are near-zero noise of either sign and must be
//!    left out) and `linear_metric` (the generalised problem H q = lambda M q with
//!    M the L2 metric of the surface, so eigenvalues converge with refinement
//!    to those of the smooth surface instead of shrinking 4x per level; the
//!    inertia, hence the index, does not depend on the metric);
//! 2. `eigenprobe 0`: the inertia of H, read from evolver's `eigenneg`,
//!    `eigenzero`, `eigenpos` (the Hessian index is `eigenneg`);
//! 3. find a shift c below every eigenvalue (`eigenprobe c` until `eigenneg`
//!    is 0, multiplying c by 4 from `initial_shift`), then `ritz(c, n)`: the n
//!    eigenvalues nearest c, i.e. the lowest n, read from evolver's
//!    `eigenvalues[]` array (evolver lists them in no particular order; the
//!    parser sorts them). Evolver's own `Iterations: k. Total eigenvalue changes
//!    in last iteration: x` line, printed between two markers, tells whether
//!    ritz converged;
//! 4. optionally, for a state converged at fixed volume: switch the body to a
//!    fixed pressure equal to its volume Lagrange multiplier (`unset
//!    body[b] target; set body[b] pressure p`; same surface, same equilibrium,
//!    the energy becomes E - P V) and probe again, which gives the pressure
//!    ensemble's stability of the same state with one more degree of freedom.
//!    The body is then switched back to its volume (`unset body[b] pressure;
//!    set body[b] target v`).
//!
//! Every probe prints `TRIMER <tag>hessian_index n`, `<tag>hessian_zero`,
//! `<tag>hessian_dof`, `<tag>ritz_shift`, `<tag>eigenvalues v1 v2 ...`,
//! `<tag>lowest_eigenvalue v`, `<tag>stability_ensemble k` (0 volume, 1
//! pressure). The tag is `{prefix}` for the state's own ensemble and
//! `{prefix}pressure_` for the switched probe. [`parse`] reads them back with
//! [`crate::evolver::dump::parse_results`] and fails with a `Parse` error quoting the log
//! tail when a line is missing (evolver did not get that far).
//!
//! # Physics of the two ensembles
//! Along the one-parameter family of equilibria at fixed geometry, the volume
//! ensemble's critical points have E'(V) = P; at fixed P0 the energy of the
//! family is Omega(V) = E(V) - P0 V, with Omega'' = dP/dV. By Haynsworth's
//! inertia additivity (the Schur complement of the constrained Hessian), the
//! pressure-ensemble index is the volume-ensemble index plus one when dP/dV < 0
//! along the family, plus zero when dP/dV > 0. So a bridge stable at fixed V is
//! stable at fixed P iff dP/dV > 0: for two beads at s = 0.1, theta0 = 5 deg the
//! exact engine puts the pressure fold (dP/dV = 0) at V = 0.0061 and the
//! volume fold (rupture) at V = 0.00093, so in between (e.g. V = 0.003) a
//! bridge is stable at fixed V and unstable at fixed P.
//!
//! # Caveat: mirror-reduced models
//! With mirror planes as constraints (the 1/8 bridge, the quarter trimer) the
//! Hessian only acts on perturbations that keep the mirror symmetry. A mode
//! that breaks it (liquid moving from one bridge to its mirror image, a bridge
//! drifting off the line of centres) is not in the model's configuration
//! space, so "stable" means "stable against symmetric perturbations". The
//! caller says which model it ran in [`Probe::symmetric_modes_only`], and the
//! result carries it: [`Stability::stable`] is then only a necessary condition
//! of stability. Run the full model (`--full`) to test every mode.

use std::fmt::Write as _;

use std::time::Duration;

use crate::axisym::AxisymBridge;
use crate::evolver::dump::{parse_results, Results};
use crate::error::{log_tail, Result, TrimerError};
use crate::evolver::runner::{EvolverJob, EvolverRunner};
use crate::scene::Control;

/// Which ensemble a Hessian was taken in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Ensemble {
    /// Fixed volume: perturbations keep V (the constraint is projected out).
    Volume,
    /// Fixed pressure: any perturbation; energy E - P V.
    Pressure,
}

impl Ensemble {
    /// The ensemble of a control.
    pub(crate) fn of(control: Control) -> Ensemble {
        match control {
            Control::Volume(_) => Ensemble::Volume,
            Control::Pressure(_) => Ensemble::Pressure,
        }
    }

    fn code(self) -> u8 {
        match self {
            Ensemble::Volume => 0,
            Ensemble::Pressure => 1,
        }
    }
}

impl std::fmt::Display for Ensemble {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Ensemble::Volume => "volume",
            Ensemble::Pressure => "pressure",
        })
    }
}

/// Which direction each vertex may move in under the Hessian.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalField {
    /// Evolver's surface normal (the volume gradient).
    Surface,
    /// The datafile's `hessian_special_normal_vector` (the bridge datafile has
    /// one: radial from the bead axis, so that contact-line vertices at small
    /// contact angles are not frozen).
    Special,
}

/// What to probe, and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    /// The ensemble the evolver state is in (the scene's control).
    pub(crate) ensemble: Ensemble,
    /// For a volume-ensemble state: also probe the same state at fixed
    /// pressure (its volume multiplier). Ignored for a pressure-ensemble state.
    pub also_pressure: bool,
    /// Number of lowest eigenvalues to compute (at least 1).
    pub count: usize,
    pub(crate) normal: NormalField,
    /// Use the L2 metric (mesh-independent eigenvalues). Off: plain Euclidean
    /// eigenvalues of H (same signs, values scale with the mesh).
    pub(crate) linear_metric: bool,
    /// Evolver body number (1-based) whose volume/pressure is switched.
    pub(crate) body: usize,
    /// Prefix of every result key (e.g. `L3_` to probe several levels in one log).
    pub prefix: String,
    /// First trial shift of ritz (negative; multiplied by 4 until it lies
    /// below every eigenvalue).
    pub(crate) initial_shift: f64,
    /// The model has mirror-plane constraints, so only symmetric modes are tested.
    pub(crate) symmetric_modes_only: bool,
}

impl Probe {
    /// Defaults: 5 eigenvalues, linear metric, body 1, no prefix, shift -1.
    pub fn new(control: Control, normal: NormalField, symmetric_modes_only: bool) -> Probe {
        Probe {
            ensemble: Ensemble::of(control),
            also_pressure: false,
            count: 5,
            normal,
            linear_metric: true,
            body: 1,
            prefix: String::new(),
            initial_shift: -1.0,
            symmetric_modes_only,
        }
    }

    /// The ensembles this probe reports, in order, with their key tags.
    pub fn blocks(&self) -> Vec<(Ensemble, String)> {
        let mut out = vec![(self.ensemble, self.prefix.clone())];
        if self.also_pressure && self.ensemble == Ensemble::Volume {
            out.push((Ensemble::Pressure, format!("{}pressure_", self.prefix)));
        }
        out
    }

    fn validate(&self) -> Result<()> {
        if self.count == 0 || self.count > 200 {
            return Err(TrimerError::invalid("stability eigenvalue count", self.count, "must be in 1..=200"));
        }
        if !(self.initial_shift.is_finite() && self.initial_shift < 0.0) {
            return Err(TrimerError::invalid("stability initial shift", self.initial_shift, "must be a finite negative number"));
        }
        if self.body == 0 {
            return Err(TrimerError::invalid("stability body", self.body, "evolver bodies are numbered from 1"));
        }
        if !self.prefix.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(TrimerError::invalid("stability key prefix", &self.prefix, "letters, digits and _ only"));
        }
        Ok(())
    }
}

/// Hessian eigen-analysis of one state in one ensemble.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Stability {
    /// The lowest eigenvalue found by ritz.
    pub lowest_eigenvalue: f64,
    /// The lowest `count` eigenvalues, ascending.
    pub eigenvalues: Vec<f64>,
    /// Number of negative eigenvalues (evolver's inertia count, exact from the
    /// LDL^T factorisation, not from ritz).
    pub index: usize,
    /// Number of exactly zero pivots.
    pub(crate) zero: usize,
    /// Degrees of freedom of the Hessian (negative + zero + positive).
    pub dof: usize,
    /// index == 0, no zero pivot, lowest eigenvalue > 0.
    pub stable: bool,
    pub ensemble: Ensemble,
    /// Only mirror-symmetric perturbations were in the model (then `stable`
    /// is necessary, not sufficient).
    pub symmetric_modes_only: bool,
    /// The ritz shift used (below every eigenvalue).
    pub shift: f64,
    /// Evolver's ritz iteration count and its last total eigenvalue change,
    /// if it printed them.
    pub ritz_iterations: Option<u64>,
    pub(crate) ritz_last_change: Option<f64>,
    /// Values are eigenvalues of H q = lambda M q with the L2 metric M.
    pub linear_metric: bool,
}

impl Stability {
    /// True when ritz ended by converging (its last total change below 1e-8),
    /// not at its iteration cap; unknown counts as not converged.
    pub fn ritz_converged(&self) -> bool {
        self.ritz_last_change.is_some_and(|c| c < 1e-8)
    }
}

/// Evolver commands that probe the stability of the current state (see the
/// module docs). Append them after convergence, before `quit 0`. They leave
/// the surface, the body's control and the toggles they touch
/// (`hessian_special_normal`, `linear_metric`) as they found them, except that
/// `hessian_normal` stays on (evolver's default).
pub fn script_fragment(p: &Probe) -> Result<String> {
    p.validate()?;
    let mut s = String::new();
    let b = p.body;
    let _ = writeln!(s, "// stability probe (generated by trimer)");
    let _ = writeln!(s, "hessian_normal on;");
    if p.normal == NormalField::Special {
        let _ = writeln!(s, "hessian_special_normal on;");
    }
    if p.linear_metric {
        let _ = writeln!(s, "linear_metric on;");
    }
    let blocks = p.blocks();
    for (k, (ens, tag)) in blocks.iter().enumerate() {
        if k == 1 {
            let _ = writeln!(s, "stab_v := body[{b}].volume;");
            let _ = writeln!(s, "stab_p := body[{b}].pressure;");
            let _ = writeln!(s, "unset body[{b}] target;");
            let _ = writeln!(s, "set body[{b}] pressure stab_p;");
            let _ = writeln!(s, "recalc;");
        }
        probe_block(&mut s, p, *ens, tag);
        if k == 1 {
            let _ = writeln!(s, "unset body[{b}] pressure;");
            let _ = writeln!(s, "set body[{b}] target stab_v;");
            let _ = writeln!(s, "recalc;");
        }
    }
    if p.linear_metric {
        let _ = writeln!(s, "linear_metric off;");
    }
    if p.normal == NormalField::Special {
        let _ = writeln!(s, "hessian_special_normal off;");
    }
    Ok(s)
}

fn probe_block(s: &mut String, p: &Probe, ens: Ensemble, tag: &str) {
    let n = p.count;
    let _ = writeln!(s, "eigenprobe 0;");
    let _ = writeln!(s, "stab_neg := eigenneg;");
    let _ = writeln!(s, "stab_zero := eigenzero;");
    let _ = writeln!(s, "stab_dof := eigenneg + eigenzero + eigenpos;");
    let _ = writeln!(s, "printf \"TRIMER {tag}stability_ensemble {}\\n\";", ens.code());
    let _ = writeln!(s, "printf \"TRIMER {tag}hessian_index %g\\n\", stab_neg;");
    let _ = writeln!(s, "printf \"TRIMER {tag}hessian_zero %g\\n\", stab_zero;");
    let _ = writeln!(s, "printf \"TRIMER {tag}hessian_dof %g\\n\", stab_dof;");
    // a shift below every eigenvalue, so H - cI is positive definite
    let _ = writeln!(s, "stab_c := {};", crate::evolver::template::fmt_num(p.initial_shift));
    let _ = writeln!(s, "stab_tries := 0;");
    let _ = writeln!(s, "eigenprobe stab_c;");
    let _ = writeln!(s, "while ((eigenneg > 0) or (eigenzero > 0)) and (stab_tries < 60) do {{ stab_c := 4*stab_c; eigenprobe stab_c; stab_tries := stab_tries + 1 }};");
    let _ = writeln!(s, "printf \"TRIMER {tag}ritz_shift %.17g\\n\", stab_c;");
    let _ = writeln!(s, "stab_n := minimum({n}, stab_dof);");
    let _ = writeln!(s, "printf \"TRIMER {tag}ritz_begin 1\\n\";");
    let _ = writeln!(s, "quiet off;");
    let _ = writeln!(s, "ritz(stab_c, stab_n);");
    let _ = writeln!(s, "quiet on;");
    let _ = writeln!(s, "printf \"TRIMER {tag}ritz_end 1\\n\";");
    let _ = writeln!(s, "printf \"TRIMER {tag}eigenvalues\";");
    let _ = writeln!(s, "stab_k := 1;");
    let _ = writeln!(s, "stab_low := eigenvalues[1];");
    let _ = writeln!(s, "while stab_k <= stab_n do {{ printf \" %.17g\", eigenvalues[stab_k]; if eigenvalues[stab_k] < stab_low then stab_low := eigenvalues[stab_k]; stab_k := stab_k + 1 }};");
    let _ = writeln!(s, "printf \"\\n\";");
    let _ = writeln!(s, "printf \"TRIMER {tag}lowest_eigenvalue %.17g\\n\", stab_low;");
}

/// The text between the lines `TRIMER {tag}ritz_begin 1` and `... ritz_end 1`.
fn ritz_segment<'a>(log: &'a str, tag: &str) -> Option<&'a str> {
    let begin = format!("TRIMER {tag}ritz_begin 1");
    let end = format!("TRIMER {tag}ritz_end 1");
    let a = log.rfind(&begin)? + begin.len();
    let b = log[a..].find(&end)? + a;
    Some(&log[a..b])
}

/// Evolver's `Iterations: k. Total eigenvalue changes in last iteration: x`.
fn ritz_report(seg: &str) -> (Option<u64>, Option<f64>) {
    for line in seg.lines() {
        if let Some(rest) = line.trim().strip_prefix("Iterations:") {
            let mut parts = rest.splitn(2, '.');
            let it = parts.next().and_then(|w| w.trim().parse().ok());
            let change = rest.rsplit(':').next().and_then(|w| w.trim().trim_end_matches('.').parse().ok());
            return (it, change);
        }
    }
    (None, None)
}

fn count(r: &Results, key: &str) -> Result<usize, String> {
    let x = r.get(key).map_err(|_| format!("no usable `TRIMER {key}` line (eigenprobe did not run or failed)"))?;
    if x < 0.0 || x.fract() != 0.0 {
        return Err(format!("`TRIMER {key}` = {x} is not a count"));
    }
    Ok(x as usize)
}

/// Reads one probe block (tag as in [`Probe::blocks`]) from a log.
pub(crate) fn parse_block(log: &str, tag: &str, ensemble: Ensemble, symmetric_modes_only: bool, linear_metric: bool) -> Result<Stability> {
    let r = parse_results(log)?;
    let bad = |what: String| TrimerError::Parse { what, log_tail: log_tail(log, 30) };
    let code = r.get(&format!("{tag}stability_ensemble")).map_err(|_| {
        bad(format!("no `TRIMER {tag}stability_ensemble` line: the stability probe did not run (was the fragment appended, and did evolver reach it?)"))
    })?;
    if code != ensemble.code() as f64 {
        return Err(bad(format!("the probe tagged `{tag}` ran in ensemble {code}, expected {ensemble}")));
    }
    let index = count(&r, &format!("{tag}hessian_index")).map_err(bad)?;
    let zero = count(&r, &format!("{tag}hessian_zero")).map_err(bad)?;
    let dof = count(&r, &format!("{tag}hessian_dof")).map_err(bad)?;
    let shift = r.get(&format!("{tag}ritz_shift")).map_err(|_| bad(format!("no usable `TRIMER {tag}ritz_shift` line (the shift search failed)")))?;
    let mut eigenvalues = r
        .get_all(&format!("{tag}eigenvalues"))
        .map_err(|_| bad(format!("no eigenvalues from ritz under `TRIMER {tag}eigenvalues` (ritz failed or did not run)")))?
        .to_vec();
    if eigenvalues.is_empty() {
        return Err(bad(format!("`TRIMER {tag}eigenvalues` lists no eigenvalues")));
    }
    eigenvalues.sort_by(f64::total_cmp);
    let lowest = eigenvalues[0];
    let printed_low = r.get(&format!("{tag}lowest_eigenvalue")).map_err(|_| bad(format!("no usable `TRIMER {tag}lowest_eigenvalue` line")))?;
    if (printed_low - lowest).abs() > 1e-12 * lowest.abs().max(1.0) {
        return Err(bad(format!("lowest eigenvalue {printed_low} does not match the listed ones {eigenvalues:?}")));
    }
    if lowest <= shift {
        return Err(bad(format!("ritz eigenvalue {lowest} lies below its shift {shift}: the shift search failed")));
    }
    // Inertia (exact) and ritz (iterative) must agree on the negative count
    // where ritz saw far enough.
    let ritz_neg = eigenvalues.iter().filter(|&&x| x < 0.0).count();
    if ritz_neg != index.min(eigenvalues.len()) && !(ritz_neg == eigenvalues.len() && index >= ritz_neg) {
        return Err(TrimerError::NotConverged {
            reason: format!(
                "stability ({ensemble}): eigenprobe counts {index} negative eigenvalues but ritz found {ritz_neg} among {eigenvalues:?}"
            ),
        });
    }
    let (ritz_iterations, ritz_last_change) = ritz_segment(log, tag).map(ritz_report).unwrap_or((None, None));
    Ok(Stability {
        lowest_eigenvalue: lowest,
        stable: index == 0 && zero == 0 && lowest > 0.0,
        eigenvalues,
        index,
        zero,
        dof,
        ensemble,
        symmetric_modes_only,
        shift,
        ritz_iterations,
        ritz_last_change,
        linear_metric,
    })
}

/// Reads every block a probe printed, in the order of [`Probe::blocks`].
pub fn parse(log: &str, p: &Probe) -> Result<Vec<Stability>> {
    p.blocks()
        .into_iter()
        .map(|(ens, tag)| parse_block(log, &tag, ens, p.symmetric_modes_only, p.linear_metric))
        .collect()
}

/// A job that loads a converged state (a level dump, which is a datafile) and
/// runs only the probe: the way to test stability without touching a driver's
/// own script.
pub fn probe_job(name: &str, dump: &str, p: &Probe, timeout: Duration) -> Result<EvolverJob> {
    Ok(EvolverJob {
        name: name.to_string(),
        datafile: dump.to_string(),
        script: format!("quiet on\nhessian_quiet on\n{}printf \"TRIMER probe_done 1\\n\";\nquit 0\n", script_fragment(p)?),
        outputs: vec![],
        timeout,
    })
}

/// Runs [`probe_job`] through `runner` and parses every block.
pub fn probe_dump(runner: &dyn EvolverRunner, name: &str, dump: &str, p: &Probe, timeout: Duration) -> Result<Vec<Stability>> {
    let run = runner.run(&probe_job(name, dump, p, timeout)?)?;
    parse(&run.log, p)
}

/// The Hessian indices the exact axisymmetric family predicts for a bridge,
/// for axisymmetric, mid-plane-symmetric perturbations (what the 1/8 model
/// sees; the exact engine knows nothing about other modes):
/// (volume ensemble, pressure ensemble).
///
/// At fixed gap the equilibria form a one-parameter family (neck radius r_n).
/// Volume ensemble: the family's volume has a single minimum (the fold, where
/// the symmetric mode's eigenvalue crosses zero); the large-neck side
/// (dV/dr_n > 0) has index 0, the small-neck side index 1. Pressure ensemble:
/// index = volume index + 1 if dP/dV < 0 along the family (the Schur
/// complement of the volume direction is d(E - P0 V)^2/dV^2 = dP/dV), else + 0.
pub fn axisym_predicted_index(b: &AxisymBridge) -> (usize, usize) {
    let v = usize::from(b.dvolume_dneck <= 0.0);
    let p = v + usize::from(b.dpressure_dvolume() < 0.0);
    (v, p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fragment_probes_both_ensembles_and_restores_the_volume() {
        let mut p = Probe::new(Control::Volume(0.1), NormalField::Special, true);
        p.also_pressure = true;
        p.prefix = "L3_".into();
        let s = script_fragment(&p).unwrap();
        for needle in [
            "eigenprobe 0;",
            "ritz(stab_c, stab_n);",
            "TRIMER L3_hessian_index",
            "TRIMER L3_pressure_lowest_eigenvalue",
            "unset body[1] target;",
            "set body[1] pressure stab_p;",
            "set body[1] target stab_v;",
            "hessian_special_normal off;",
            "linear_metric off;",
        ] {
            assert!(s.contains(needle), "missing `{needle}` in\n{s}");
        }
        // restore comes after the pressure probe
        assert!(s.find("TRIMER L3_pressure_lowest").unwrap() < s.find("set body[1] target stab_v").unwrap());
        // a pressure-controlled state is probed once, with no switching
        let q = Probe { also_pressure: true, ..Probe::new(Control::Pressure(-5.0), NormalField::Surface, false) };
        let s = script_fragment(&q).unwrap();
        assert!(!s.contains("unset body") && !s.contains("hessian_special_normal"));
        assert_eq!(q.blocks(), vec![(Ensemble::Pressure, String::new())]);
    }

    #[test]
    fn bad_probe_settings_are_rejected() {
        let p = Probe::new(Control::Volume(0.1), NormalField::Surface, true);
        assert!(script_fragment(&Probe { initial_shift: 0.0, ..p.clone() }).is_err());
        assert!(script_fragment(&Probe { body: 0, ..p.clone() }).is_err());
        assert!(script_fragment(&Probe { prefix: "a b".into(), ..p.clone() }).is_err());
        assert!(script_fragment(&Probe { count: 201, ..p }).is_err());
    }

    #[test]
    fn both_ensembles_land_in_the_json() {
        let log = include_str!("../../tests/data/stability/eighth_v0.003_L3/probe/probe.log");
        let mut p = Probe::new(Control::Volume(0.003), NormalField::Special, true);
        p.also_pressure = true;
        let st = parse(log, &p).unwrap();
        let d = crate::solution::details::StabilityDetails::from_blocks(&st);
        assert_eq!(d.stable(), Some(true));
        let j = serde_json::to_value(&d).unwrap();
        assert_eq!(j["stable"], serde_json::json!(true));
        assert_eq!(j["stability_ensemble"], serde_json::json!("volume"));
        assert_eq!(j["stability_symmetric_modes_only"], serde_json::json!(true));
        assert_eq!(j["other_ensemble"]["stable"], serde_json::json!(false));
        assert_eq!(j["other_ensemble"]["hessian_index"], serde_json::json!(1));
        assert_eq!(j["other_ensemble"]["stability_ensemble"], serde_json::json!("pressure"));
        assert!(j.get("stability_level").is_none() && j.get("stability_error").is_none());
        assert_eq!(serde_json::to_value(crate::solution::details::StabilityDetails::from_blocks(&[])).unwrap(), serde_json::json!({}));
    }

    #[test]
    fn ritz_report_line_is_read() {
        let seg = "\nIterations: 318. Total eigenvalue changes in last iteration: 2.1197454e-14\n";
        assert_eq!(ritz_report(seg), (Some(318), Some(2.1197454e-14)));
        assert_eq!(ritz_report("nothing"), (None, None));
        let log = "TRIMER x_ritz_begin 1\nIterations: 7. Total eigenvalue changes in last iteration: 1e-3\nTRIMER x_ritz_end 1\n";
        assert_eq!(ritz_segment(log, "x_").map(ritz_report), Some((Some(7), Some(1e-3))));
    }

    #[test]
    fn indices_follow_the_signs_along_the_family() {
        let b = crate::axisym::solve_bridge(0.1, 5f64.to_radians(), Control::Volume(0.05), crate::axisym::Branch::Stable).unwrap();
        let flip = |dv: f64, dp: f64| AxisymBridge { dvolume_dneck: dv, dpressure_dneck: dp, ..b };
        assert_eq!(axisym_predicted_index(&flip(1.0, 1.0)), (0, 0));
        assert_eq!(axisym_predicted_index(&flip(1.0, -1.0)), (0, 1));
        assert_eq!(axisym_predicted_index(&flip(-1.0, 1.0)), (1, 2));
        assert_eq!(axisym_predicted_index(&flip(-1.0, -1.0)), (1, 1));
    }
}
