//! The calibration matrices' raw results as a CSV table: what `trimer bench
//! calibrate --csv FILE` writes and `--replay FILE` reads back, and what
//! `docs/calibration/` keeps (README there).
//!
//! One row per level of one run (a scene, a control, an engine): the
//! engine (`rust`, `evolver`, `evolver-contact-line` for the bridge;
//! `rust-bridges`, `evolver-bridges` for three bridges), theta0 (deg), the
//! gaps (s12, and for three bridges s13, s23), V, the control (`V`: volume,
//! `P`: the exact pressure of V), the exact engine's F12 (F13, F23) and P,
//! the level's position in the run (0 the coarsest), the level's F12 (F13,
//! F23) and P, and whether the level converged (1/0). Two-bead rows leave
//! the three-bead columns empty. Numbers are written in the shortest form
//! that reads back to the same f64, so a replay of the table gives the same
//! tables as the run did. The rows are the `#raw` / `#raw3` lines of the
//! bench output ([`super::calibrate`], [`super::calibrate_bridges`]) in
//! another form; this module converts between the two. A file whose name
//! ends in `.gz` is gzip-compressed.

use std::fmt::Write as _;
use std::io::{Read, Write};
use std::path::Path;

use super::calibrate::Run;
use super::calibrate_bridges::Run3;
use crate::durable::AtomicFile;
use crate::error::{Result, TrimerError};

/// The header row.
pub(crate) const HEADER: &str = "engine,theta0_deg,s12,s13,s23,V,control,exact_F12,exact_F13,exact_F23,exact_P,level,F12,F13,F23,P,converged";

/// The runs of `#raw` and `#raw3` lines in `text` (each once).
fn runs_of(text: &str) -> (Vec<Run>, Vec<Run3>) {
    let (mut two, mut three): (Vec<Run>, Vec<Run3>) = (Vec::new(), Vec::new());
    for line in text.lines() {
        if let Some(r) = Run::parse(line) {
            if !two.contains(&r) {
                two.push(r);
            }
        } else if let Some(r) = Run3::parse(line).filter(|r| !three.contains(r)) {
            three.push(r);
        }
    }
    (two, three)
}

/// The CSV table of the `#raw` and `#raw3` lines in `text`.
pub(crate) fn to_csv(text: &str) -> String {
    let (two, three) = runs_of(text);
    let mut out = format!("{HEADER}\n");
    for r in &two {
        let ctl = if r.pressure_control { "P" } else { "V" };
        for (k, (f, p, c)) in r.levels.iter().enumerate() {
            let _ = writeln!(out, "{},{},{},,,{},{ctl},{:e},,,{:e},{k},{f:e},,,{p:e},{}", r.engine.name(), r.theta, r.gap, r.volume, r.exact.0, r.exact.1, u8::from(*c));
        }
    }
    for r in &three {
        let ctl = if r.pressure_control { "P" } else { "V" };
        let [e12, e13, e23, ep] = r.exact;
        for (k, ([f12, f13, f23, p], c)) in r.levels.iter().enumerate() {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{ctl},{e12:e},{e13:e},{e23:e},{ep:e},{k},{f12:e},{f13:e},{f23:e},{p:e},{}",
                r.engine.name(),
                r.theta,
                r.gaps[0],
                r.gaps[1],
                r.gaps[2],
                r.volume,
                u8::from(*c)
            );
        }
    }
    out
}

/// The `#raw` / `#raw3` lines of a CSV table (what [`to_csv`] wrote):
/// consecutive rows of one run become one line. A malformed row is an
/// error naming its line.
pub(crate) fn raw_lines(csv: &str) -> Result<String> {
    let bad = |line: usize, why: &str| TrimerError::invalid("replay", format!("line {line}"), format!("not a calibration row ({why}); expected the columns {HEADER}"));
    let mut out = String::new();
    // the run being read: its key (every column before `level`) and the line so far
    let mut current: Option<(String, String, usize)> = None;
    for (i, row) in csv.lines().enumerate().skip(1) {
        let line = i + 1;
        if row.trim().is_empty() {
            continue;
        }
        let t: Vec<&str> = row.split(',').collect();
        if t.len() != 17 {
            return Err(bad(line, &format!("{} columns", t.len())));
        }
        let level: usize = t[11].parse().map_err(|_| bad(line, "the level is not a whole number"))?;
        let three = !t[3].is_empty();
        let key = t[..11].join(",");
        let continues = current.as_ref().is_some_and(|(k, _, n)| *k == key && *n == level);
        if !continues {
            if let Some((_, l, _)) = current.take() {
                out.push_str(&l);
                out.push('\n');
            }
            if level != 0 {
                return Err(bad(line, "a run's first row is not level 0"));
            }
            let head = if three {
                format!("#raw3 {} {} {} {} {} {} {} {} {} {} {}", t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8], t[9], t[10])
            } else {
                format!("#raw {} {} {} {} {} {} {}", t[0], t[1], t[2], t[5], t[6], t[7], t[10])
            };
            current = Some((key, head, 0));
        }
        let (_, l, n) = current.as_mut().expect("a run");
        if three {
            let _ = write!(l, " {} {} {} {} {}", t[12], t[13], t[14], t[15], t[16]);
        } else {
            let _ = write!(l, " {} {} {}", t[12], t[15], t[16]);
        }
        *n += 1;
    }
    if let Some((_, l, _)) = current {
        out.push_str(&l);
        out.push('\n');
    }
    // every line must read back as a run
    for (k, l) in out.lines().enumerate() {
        if Run::parse(l).is_none() && Run3::parse(l).is_none() {
            return Err(TrimerError::invalid("replay", format!("run {}", k + 1), format!("its rows do not form a calibration run: {l}")));
        }
    }
    Ok(out)
}

/// Whether `text` is a CSV table of this module (by its header).
pub(crate) fn is_csv(text: &str) -> bool {
    text.lines().next().is_some_and(|h| h.trim() == HEADER)
}

/// Reads a file given to `--replay`: a CSV table (gzip when the name ends
/// in `.gz`) as its `#raw` lines, or a bench output as it is.
pub(crate) fn read(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| TrimerError::io(path, e))?;
    let text = if path.extension().is_some_and(|e| e == "gz") {
        let mut s = String::new();
        flate2::read::GzDecoder::new(&bytes[..]).read_to_string(&mut s).map_err(|e| TrimerError::io(path, e))?;
        s
    } else {
        String::from_utf8(bytes).map_err(|e| TrimerError::io(path, std::io::Error::new(std::io::ErrorKind::InvalidData, e)))?
    };
    if is_csv(&text) { raw_lines(&text) } else { Ok(text) }
}

/// An output file for `--csv`, opened before the runs (a bad directory
/// fails at once).
pub struct CsvFile(AtomicFile);

impl CsvFile {
    pub fn create(path: &Path) -> Result<CsvFile> {
        Ok(CsvFile(AtomicFile::create(path)?))
    }

    /// Writes the table of the `#raw` lines in `text` (gzip for `.gz`) and
    /// moves it over the target; returns the number of runs written.
    pub fn finish(mut self, text: &str) -> Result<usize> {
        let csv = to_csv(text);
        let runs = raw_lines(&csv)?.lines().count();
        let path = self.0.path().to_path_buf();
        let io = |e| TrimerError::io(&path, e);
        if path.extension().is_some_and(|e| e == "gz") {
            let mut gz = flate2::write::GzEncoder::new(self.0.writer(), flate2::Compression::best());
            gz.write_all(csv.as_bytes()).map_err(io)?;
            gz.finish().map_err(io)?;
        } else {
            self.0.writer().write_all(csv.as_bytes()).map_err(io)?;
        }
        self.0.commit()?;
        Ok(runs)
    }
}

#[cfg(test)]
mod tests {
    use super::super::calibrate::{calibrated, summaries, CalEngine, Set};
    use super::super::calibrate_bridges::{overall, Engine3};
    use super::*;

    /// The committed tables (`docs/calibration/`) replayed under the rule in
    /// force (a few ms): every reported quantity of the rust and evolver
    /// bridge, per matrix, set and control, is covered at 95% or more of
    /// its stopping points (groups of 10 or more) and claims at most 20x
    /// the actual error at the median (measured 7-16); the three bridges
    /// (every pair force and P together) likewise per engine and matrix
    /// (measured: 97.7-100% covered, median 8-14). A change of the rule
    /// or of an engine's priors that breaks the calibration fails here.
    #[test]
    fn the_committed_matrices_stay_calibrated_under_the_rule_in_force() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/calibration");
        for (file, sets) in [("training.csv.gz", &[Set::Fit, Set::HeldOut][..]), ("validation.csv.gz", &[Set::Validation][..])] {
            let text = read(&dir.join(file)).unwrap();
            let (two, three) = runs_of(&text);
            for engine in [CalEngine::Rust, CalEngine::Evolver] {
                let runs: Vec<&Run> = two.iter().filter(|r| r.engine == engine).collect();
                assert!(runs.iter().all(|r| sets.contains(&r.set())), "{file}: a run of another matrix");
                assert!(runs.len() >= 20, "{file}: {} {engine:?} runs", runs.len());
                for set in sets {
                    let part: Vec<&Run> = runs.iter().copied().filter(|r| r.set() == *set).collect();
                    for (ctl, q, s) in summaries(&part, calibrated, 3) {
                        if s.points < 10 {
                            continue;
                        }
                        let at = format!("{file} {engine:?} {set:?} ctl {ctl} {q}");
                        assert!(s.coverage() >= 0.95, "{at}: {s:?}");
                        assert!(s.median <= 20.0, "{at}: {s:?}");
                    }
                }
            }
            for engine in [Engine3::Rust, Engine3::Evolver] {
                let runs: Vec<Run3> = three.iter().filter(|r| r.engine == engine).cloned().collect();
                assert!(!runs.is_empty(), "{file}: no {engine:?} runs");
                assert!(runs.iter().all(|r| r.validation() == (file == "validation.csv.gz")), "{file}: a run of another matrix");
                let s = overall(&runs, engine.priors());
                assert!(s.coverage() >= 0.95 && s.median <= 20.0, "{file} {engine:?}: {s:?}");
            }
        }
    }

    #[test]
    fn a_table_reads_back_to_the_same_raw_lines() {
        let text = "\
#raw rust 45 0.15 0.05 P 3.1e0 -4.2e0 3e0 -4e0 1 3.05e0 -4.1e0 0 3.0812345678901234e0 -4.15e0 1
#raw3 evolver-bridges 30 0.1 0.05 0 0.1 V 3.1e0 3.2e0 3.3e0 -4.2e0 3e0 3.1e0 3.2e0 -4e0 1 3.05e0 3.15e0 3.25e0 -4.1e0 1
#raw rust 45 0.15 0.05 P 3.1e0 -4.2e0 3e0 -4e0 1 3.05e0 -4.1e0 0 3.0812345678901234e0 -4.15e0 1
";
        let csv = to_csv(text);
        assert!(is_csv(&csv));
        assert_eq!(csv.lines().count(), 1 + 3 + 2, "{csv}");
        let back = raw_lines(&csv).unwrap();
        let (a, b) = runs_of(text);
        assert_eq!(runs_of(&back), (a, b));
        // a row cut short names its line
        let cut = csv.replace(",3.05e0,,,-4.1e0,0", ",3.05e0");
        let e = raw_lines(&cut).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("columns"), "{e}");
    }
}
