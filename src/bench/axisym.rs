//! Benchmarks of the exact axisymmetric engine and the closed-form error table,
//! and the DEM look-up table writer they share (`trimer table`).

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use crate::axisym::{self, Branch};
use crate::closed_form::{self, Model, RuptureModel};
use crate::error::{Result, TrimerError};
use crate::scene::Control;

/// Parses a grid: a comma list of numbers, or `lo:hi:n` (n points, linear), or
/// `lo:hi:n:log` (n points, geometric).
pub fn parse_grid(field: &str, text: &str) -> Result<Vec<f64>> {
    let bad = |why: &str| TrimerError::invalid(field, text, why.to_string());
    let num = |t: &str| t.trim().parse::<f64>().map_err(|_| bad("numbers: a comma list, or lo:hi:n, or lo:hi:n:log"));
    let parts: Vec<&str> = text.split(':').collect();
    let v = match parts.as_slice() {
        [single] => single.split(',').map(num).collect::<Result<Vec<_>>>()?,
        [lo, hi, n] | [lo, hi, n, _] => {
            let (lo, hi) = (num(lo)?, num(hi)?);
            let n: usize = n.trim().parse().map_err(|_| bad("n in lo:hi:n must be a whole number >= 1"))?;
            let log = match parts.get(3) {
                None => false,
                Some(&"log") => true,
                Some(_) => return Err(bad("the fourth field of lo:hi:n:log can only be `log`")),
            };
            if n == 0 {
                return Err(bad("n in lo:hi:n must be >= 1"));
            }
            if log && !(lo > 0.0 && hi > 0.0) {
                return Err(bad("a log grid needs lo, hi > 0"));
            }
            (0..n)
                .map(|i| {
                    let t = if n == 1 { 0.0 } else { i as f64 / (n - 1) as f64 };
                    if log { lo * (hi / lo).powf(t) } else { lo + (hi - lo) * t }
                })
                .collect()
        }
        _ => return Err(bad("numbers: a comma list, or lo:hi:n, or lo:hi:n:log")),
    };
    if v.is_empty() || v.iter().any(|x| !x.is_finite()) {
        return Err(bad("finite numbers"));
    }
    Ok(v)
}

/// What `write_table` produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TableStats {
    pub rows: usize,
    pub solved: usize,
}

/// Checks every value of the table's grid before anything is solved: a
/// bad contact angle at the end of the grid must not cost the whole run.
pub fn check_table_grid(gaps: &[f64], volumes: &[f64], thetas: &[f64]) -> Result<()> {
    if let Some(s) = gaps.iter().find(|s| !(s.is_finite() && **s >= 0.0)) {
        return Err(TrimerError::invalid("gaps", s, "every gap must be a finite number >= 0 (units of R)"));
    }
    if let Some(v) = volumes.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        return Err(TrimerError::invalid("volumes", v, "every volume must be a finite number > 0 (units of R^3)"));
    }
    if let Some(th) = thetas.iter().find(|th| crate::scene::check_theta(**th).is_err()) {
        return Err(TrimerError::invalid("thetas", th, "every contact angle must be in [0, 90) degrees"));
    }
    Ok(())
}

/// Writes the DEM look-up table: one CSV row per (s, V, theta), stable bridges
/// in volume control. Columns: s, V, theta_deg, status (`ok` or
/// `no_stable_bridge`: beyond rupture), F12 (neck), F12_contact,
/// P, E, neck_radius, filling_angle_deg, dV_dP. Missing numbers are empty.
/// Gaps are visited in increasing order for each (V, theta): the smallest volume
/// of a bridge grows with the gap, so once a gap is beyond rupture every larger
/// gap is too, and those rows are written without solving.
///
/// The grid is checked ([`check_table_grid`]) and the output opened before
/// the first bridge; the table is written to a temporary file that replaces
/// `out` only once it is complete ([`crate::durable::AtomicFile`]), so a
/// failure leaves an older table as it was.
pub fn write_table(out: &Path, gaps: &[f64], volumes: &[f64], thetas: &[f64]) -> Result<TableStats> {
    check_table_grid(gaps, volumes, thetas)?;
    let mut file = crate::durable::AtomicFile::create(out)?;
    let stats = write_rows(&mut csv::Writer::from_writer(file.writer()), out, gaps, volumes, thetas)?;
    file.commit()?;
    Ok(stats)
}

fn write_rows(w: &mut csv::Writer<&mut dyn std::io::Write>, out: &Path, gaps: &[f64], volumes: &[f64], thetas: &[f64]) -> Result<TableStats> {
    let io = |e: csv::Error| TrimerError::io(out, std::io::Error::other(e));
    w.write_record(["s", "V", "theta_deg", "status", "F12", "F12_contact", "P", "E", "neck_radius", "filling_angle_deg", "dV_dP"]).map_err(io)?;
    let mut stats = TableStats { rows: 0, solved: 0 };
    for &th in thetas {
        let mut sorted = gaps.to_vec();
        sorted.sort_by(f64::total_cmp);
        for &v in volumes {
            let mut ruptured = false;
            for &s in &sorted {
                stats.rows += 1;
                let key = [format!("{s}"), format!("{v}"), format!("{th}")];
                let solved = if ruptured {
                    Err(TrimerError::NoSolution("beyond the rupture gap found at a smaller gap".into()))
                } else {
                    axisym::solve_bridge(s, th.to_radians(), Control::Volume(v), Branch::Stable)
                };
                if matches!(solved, Err(TrimerError::NoSolution(_))) {
                    ruptured = true;
                }
                match solved {
                    Ok(b) => {
                        stats.solved += 1;
                        let nums = [b.force, b.force_contact, b.pressure, b.energy, b.neck_radius, b.filling_angle.to_degrees(), b.dvolume_dpressure];
                        let mut rec: Vec<String> = key.to_vec();
                        rec.push("ok".into());
                        rec.extend(nums.iter().map(|x| format!("{x:.12e}")));
                        w.write_record(&rec).map_err(io)?;
                    }
                    Err(e) => {
                        let status = match e {
                            TrimerError::NoSolution(_) => "no_stable_bridge",
                            TrimerError::InvalidInput { .. } => "invalid",
                            _ => "error",
                        };
                        let mut rec: Vec<String> = key.to_vec();
                        rec.push(status.into());
                        rec.extend(std::iter::repeat_n(String::new(), 7));
                        w.write_record(&rec).map_err(io)?;
                    }
                }
            }
        }
    }
    w.flush().map_err(|e| TrimerError::io(out, e))?;
    Ok(stats)
}

/// Time per bridge and for a 10,000-bridge look-up table.
pub(crate) fn run() -> Result<String> {
    let mut out = String::new();
    let _ = writeln!(out, "trimer bench axisym: exact two-sphere bridges (release build recommended)");
    let _ = writeln!(out, "shots = profile integrations (DP5, rtol 1e-12, with P and beta sensitivities) per bridge");
    let _ = writeln!(out, "{:<34} {:>12} {:>14} {:>12} {:>8} {:>8}", "case", "F12", "|Fneck-Fcl|", "time/bridge", "shots", "repeats");
    let cases: [(&str, f64, f64, f64, Branch); 7] = [
        ("s=0     V=0.05  th=5  (ref 5.14645)", 0.0, 0.05, 5.0, Branch::Stable),
        ("s=0     V=1e-5  th=0", 0.0, 1e-5, 0.0, Branch::Stable),
        ("s=0.05  V=0.01  th=20", 0.05, 0.01, 20.0, Branch::Stable),
        ("s=0.1   V=0.1   th=40", 0.1, 0.1, 40.0, Branch::Stable),
        ("s=0.2   V=0.3   th=80", 0.2, 0.3, 80.0, Branch::Stable),
        ("s=0.3   V=0.05  th=5  near rupture", 0.3, 0.05, 5.0, Branch::Stable),
        ("s=0.3   V=0.05  th=5  unstable", 0.3, 0.05, 5.0, Branch::Unstable),
    ];
    for (name, s, v, th, br) in cases {
        use std::sync::atomic::Ordering;
        let shots0 = axisym::SHOTS.load(Ordering::Relaxed);
        let t0 = Instant::now();
        let mut n = 0;
        let mut last = None;
        while n < 5 || (t0.elapsed().as_secs_f64() < 0.3 && n < 2000) {
            last = Some(axisym::solve_bridge(s, th.to_radians(), Control::Volume(v), br));
            n += 1;
        }
        let dt = t0.elapsed().as_secs_f64() / n as f64;
        let shots = (axisym::SHOTS.load(Ordering::Relaxed) - shots0) as f64 / n as f64;
        match last.expect("ran at least once") {
            Ok(b) => {
                let _ = writeln!(out, "{name:<34} {:>12.8} {:>14.2e} {:>9.1} us {:>8.0} {:>8}", b.force, (b.force - b.force_contact).abs(), dt * 1e6, shots, n);
            }
            Err(e) => {
                let _ = writeln!(out, "{name:<34} {:>12} {e}", "-");
            }
        }
    }
    let t0 = Instant::now();
    let r = axisym::rupture(0.05, 5f64.to_radians())?;
    let _ = writeln!(out, "rupture V=0.05 th=5: s* = {:.8}, F12 = {:.8}, P = {:.6}  ({:.1} ms)", r.rupture_gap, r.bridge.force, r.bridge.pressure, t0.elapsed().as_secs_f64() * 1e3);
    // the default DEM look-up table: 25 gaps x 20 volumes x 20 angles = 10,000 bridges
    let gaps = parse_grid("gaps", "0:0.3:25")?;
    let vols = parse_grid("volumes", "1e-4:0.1:20:log")?;
    let ths = parse_grid("thetas", "0:40:20")?;
    let dir = tempfile::tempdir().map_err(|e| TrimerError::io("tempdir", e))?;
    let path = dir.path().join("table.csv");
    let t0 = Instant::now();
    let st = write_table(&path, &gaps, &vols, &ths)?;
    let dt = t0.elapsed().as_secs_f64();
    let _ = writeln!(
        out,
        "look-up table (trimer table defaults): {} bridges ({} stable, {} beyond rupture) in {:.2} s = {:.0} us per entry",
        st.rows,
        st.solved,
        st.rows - st.solved,
        dt,
        dt / st.rows as f64 * 1e6
    );
    Ok(out)
}

/// Error of each closed form against the exact engine over s, V, theta.
pub(crate) fn closed_form_errors() -> Result<String> {
    let mut out = String::new();
    let _ = writeln!(out, "trimer bench closed-form: relative error (F_model - F_exact)/F_exact of the closed forms DEM codes use");
    let _ = writeln!(out, "against the exact axisymmetric bridge (equal unit spheres, volume control, stable branch).");
    let _ = writeln!(out, "Columns per model: error at s = 0, at s = s*/2, and the largest |error| over s in [0, 0.9 s*] (s* the exact rupture gap).");
    let _ = writeln!(out, "Rupture: relative error of the Lian and Willett rupture distances against s*.");
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "{:>7} {:>4} {:>8} | {:>7} {:>7} {:>7} | {:>7} {:>7} {:>7} | {:>7} {:>7} {:>7} | {:>7} {:>7}",
        "V", "th", "s*", "W 0", "W s*/2", "W max", "Wf 0", "Wf s*/2", "Wf max", "Rb 0", "Rb s*/2", "Rb max", "Lian", "Willett"
    );
    let volumes = [1e-4, 1e-3, 1e-2, 0.05, 0.1];
    let thetas = [0.0, 10.0, 20.0, 40.0];
    for &v in &volumes {
        for &th in &thetas {
            let t = f64::to_radians(th);
            let srupt = axisym::rupture(v, t)?.rupture_gap;
            let mut at0 = [0.0; 3];
            let mut half = [0.0; 3];
            let mut worst = [0.0f64; 3];
            let n = 18;
            for i in 0..=n {
                // s = 0, 0.05 s*, ..., 0.9 s* (i = 10 is s*/2)
                let s = 0.05 * srupt * i as f64;
                let exact = axisym::solve_bridge(s, t, Control::Volume(v), Branch::Stable)?.force;
                for (k, m) in Model::ALL.iter().enumerate() {
                    let e = (closed_form::force(*m, s, v, t, 1.0)? - exact) / exact;
                    if i == 0 {
                        at0[k] = e;
                    }
                    if i == 10 {
                        half[k] = e;
                    }
                    if e.abs() > worst[k].abs() {
                        worst[k] = e;
                    }
                }
            }
            let lian = closed_form::rupture_distance(RuptureModel::Lian, v, t, 1.0)? / srupt - 1.0;
            let will = closed_form::rupture_distance(RuptureModel::Willett, v, t, 1.0)? / srupt - 1.0;
            let pct = |x: f64| format!("{:+.1}%", 100.0 * x);
            let _ = writeln!(
                out,
                "{:>7} {:>4} {:>8.5} | {:>7} {:>7} {:>7} | {:>7} {:>7} {:>7} | {:>7} {:>7} {:>7} | {:>7} {:>7}",
                format!("{v:e}"),
                th,
                srupt,
                pct(at0[0]),
                pct(half[0]),
                pct(worst[0]),
                pct(at0[1]),
                pct(half[1]),
                pct(worst[1]),
                pct(at0[2]),
                pct(half[2]),
                pct(worst[2]),
                pct(lian),
                pct(will)
            );
        }
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "W = willett (simplified), Wf = willett-full (fit valid for th < 50 deg, V < 0.1), Rb = rabinovich;");
    let _ = writeln!(out, "all with R = 2R1R2/(R1+R2) = 1, full gap s, S+ = (s/2) sqrt(R/V). The simplified Willett and Rabinovich forms");
    let _ = writeln!(out, "give 2 pi cos(th) = {:.4} (th = 0) at contact for every V, which the exact force reaches only as V -> 0.", 2.0 * PI);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_parse() {
        assert_eq!(parse_grid("g", "0,0.1,0.2").unwrap(), vec![0.0, 0.1, 0.2]);
        let g = parse_grid("g", "0:1:3").unwrap();
        assert_eq!(g, vec![0.0, 0.5, 1.0]);
        let g = parse_grid("g", "1e-3:1e-1:3:log").unwrap();
        assert!((g[1] - 1e-2).abs() < 1e-15);
        assert!(parse_grid("g", "0:1:x").is_err());
        assert!(parse_grid("g", "0:1:3:lin").is_err());
        assert!(parse_grid("g", "abc").is_err());
        assert!(parse_grid("g", "0:1:3:log").is_err());
    }
}
