//! Test support shared by the sweep tests: a replay runner that serves
//! recorded evolver runs by their inputs ([`ContentReplay`]), and a fake
//! evolver that answers each job as the test scripts it ([`FakeEvolver`]),
//! from the job directories of a small real recording. Files of a recording
//! may be stored gzip-compressed (`FILE.gz`, read by
//! [`trimer::evolver::runner::read_recorded`]).

#![allow(dead_code)] // each test crate uses its own part

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use trimer::TrimerError;
use trimer::evolver::runner::{EvolverJob, EvolverRun, EvolverRunner, read_recorded};

pub fn fnv(text: &str) -> u64 {
    text.bytes().fold(0xcbf29ce484222325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100000001b3))
}

/// The job name recorded in a job directory `NAME` or `NAME-k`.
fn recorded_name(dir: &Path) -> String {
    let dname = dir.file_name().unwrap().to_str().unwrap();
    match dname.rsplit_once('-') {
        Some((n, k)) if k.parse::<usize>().is_ok() => n.to_string(),
        _ => dname.to_string(),
    }
}

/// Answers `job` with what the recorded job directory `dir` holds: `log`
/// (the recorded log, possibly edited by the caller), a recorded failure as
/// an evolver failure, else the job's output files read from `dir`.
fn serve(dir: &Path, job: &EvolverJob, log: String) -> trimer::Result<EvolverRun> {
    let status = read_recorded(&dir.join(format!("{}.status", recorded_name(dir)))).unwrap();
    let first = status.lines().next().unwrap_or("").to_string();
    if first != "exit 0" {
        return Err(TrimerError::EvolverFailed { job: job.name.clone(), reason: format!("recorded {first}"), last_progress: None, log_tail: String::new(), fault: None });
    }
    let mut files = std::collections::BTreeMap::new();
    for o in &job.outputs {
        let text = read_recorded(&dir.join(o)).unwrap_or_else(|e| panic!("job {}: {}: {e}", job.name, dir.join(o).display()));
        files.insert(o.clone(), text);
    }
    Ok(EvolverRun { log, files, wall: std::time::Duration::ZERO })
}

fn recorded_log(dir: &Path) -> String {
    read_recorded(&dir.join(format!("{}.log", recorded_name(dir)))).unwrap()
}

/// Logs `job` as the k-th issued job and returns k, or the simulated crash
/// once `fail_after` jobs have run (shared by both test runners).
fn record(issued: &Mutex<Vec<EvolverJob>>, fail_after: Option<usize>, job: &EvolverJob) -> trimer::Result<usize> {
    let k = {
        let mut issued = issued.lock().unwrap();
        issued.push(job.clone());
        issued.len() - 1
    };
    if fail_after.is_some_and(|n| k >= n) {
        return Err(crash(job));
    }
    Ok(k)
}

/// The crash `fail_after` simulates: the run times out.
fn crash(job: &EvolverJob) -> TrimerError {
    TrimerError::EvolverTimeout { job: job.name.clone(), seconds: 0.0, log_tail: "simulated crash".into() }
}

/// A log edit: `(job index, job name, log) -> log`.
pub type LogEdit = Box<dyn Fn(usize, &str, String) -> String>;

/// A fake evolver's script: `(job index, job) -> reply`.
type Script = Box<dyn Fn(usize, &EvolverJob) -> Reply>;

/// One recorded evolver job: its inputs (the datafile, or its FNV-1a hash
/// where the recording keeps only that) and its directory.
pub struct RecordedJob {
    pub name: String,
    datafile: Option<String>,
    datafile_fnv: Option<u64>,
    script: String,
    pub dir: PathBuf,
}

/// Serves recorded evolver runs by their inputs (name, datafile, script), in
/// any order: a sweep that issues a job the recording does not hold (other
/// inputs: e.g. a warm start from a different dump) gets an evolver failure
/// saying so. Optionally fails with a timeout once `fail_after` jobs have
/// run (a crash of the sweep), and edits logs (`edit(job index, name, log)`).
pub struct ContentReplay {
    pub jobs: Vec<RecordedJob>,
    issued: Mutex<Vec<EvolverJob>>,
    pub fail_after: Option<usize>,
    pub edit: LogEdit,
}

impl ContentReplay {
    pub fn new(dir: &Path) -> ContentReplay {
        let mut jobs = Vec::new();
        for entry in std::fs::read_dir(dir).unwrap() {
            let d = entry.unwrap().path();
            if !d.is_dir() {
                continue;
            }
            let name = recorded_name(&d);
            let read = |ext: &str| read_recorded(&d.join(format!("{name}.{ext}"))).ok();
            jobs.push(RecordedJob {
                datafile: read("fe"),
                datafile_fnv: read("fe.fnv").map(|h| u64::from_str_radix(h.trim(), 16).unwrap()),
                script: read("cmd").expect("recorded script"),
                name,
                dir: d,
            });
        }
        ContentReplay { jobs, issued: Mutex::new(Vec::new()), fail_after: None, edit: Box::new(|_, _, log| log) }
    }

    pub fn issued(&self) -> Vec<EvolverJob> {
        self.issued.lock().unwrap().clone()
    }
}

impl EvolverRunner for ContentReplay {
    fn run(&self, job: &EvolverJob) -> trimer::Result<EvolverRun> {
        let k = record(&self.issued, self.fail_after, job)?;
        let found = self.jobs.iter().find(|r| {
            r.name == job.name
                && r.script == job.script
                && match (&r.datafile, r.datafile_fnv) {
                    (Some(fe), _) => *fe == job.datafile,
                    (None, Some(h)) => h == fnv(&job.datafile),
                    (None, None) => false,
                }
        });
        let Some(r) = found else {
            return Err(TrimerError::EvolverFailed { job: job.name.clone(), reason: "the job is not in the recording".into(), last_progress: None, log_tail: "(replay)".into(), fault: None });
        };
        let log = (self.edit)(k, &job.name, recorded_log(&r.dir));
        serve(&r.dir, job, log)
    }

    fn version(&self) -> Option<String> {
        Some("recorded".into())
    }
}

/// What the fake evolver answers to one job.
pub enum Reply {
    /// The answer recorded in this job directory of the recording (`NAME` or
    /// `NAME-k`): its log (after `edit`), its recorded exit status, and the
    /// job's output files as found there. The job's inputs are not looked at:
    /// the test says which real answer stands for which job.
    Recorded(&'static str),
    /// evolver fails on the job (an evolver failure quoting `(fake evolver)`
    /// as its log tail), with this reason.
    Failed(&'static str),
}

/// A fake evolver for orchestration tests: job `k` (counted from 0) is
/// answered with `script(k, job)`, so a test scripts a scene (which job
/// fails, which real answer each job gets) and asserts what the driver or
/// the sweep does with the answers. Like [`ContentReplay`] it records the
/// issued jobs, edits logs and simulates a crash after `fail_after` jobs.
pub struct FakeEvolver {
    pub dir: PathBuf,
    script: Script,
    pub edit: LogEdit,
    pub fail_after: Option<usize>,
    issued: Mutex<Vec<EvolverJob>>,
}

impl FakeEvolver {
    /// Answers from the job directories of the recording `dir`.
    pub fn new(dir: &Path, script: impl Fn(usize, &EvolverJob) -> Reply + 'static) -> FakeEvolver {
        FakeEvolver { dir: dir.to_path_buf(), script: Box::new(script), edit: Box::new(|_, _, log| log), fail_after: None, issued: Mutex::new(Vec::new()) }
    }

    pub fn issued(&self) -> Vec<EvolverJob> {
        self.issued.lock().unwrap().clone()
    }
}

impl EvolverRunner for FakeEvolver {
    fn run(&self, job: &EvolverJob) -> trimer::Result<EvolverRun> {
        let k = record(&self.issued, self.fail_after, job)?;
        match (self.script)(k, job) {
            Reply::Failed(reason) => Err(TrimerError::EvolverFailed { job: job.name.clone(), reason: reason.into(), last_progress: None, log_tail: "(fake evolver)".into(), fault: None }),
            Reply::Recorded(d) => {
                let dir = self.dir.join(d);
                let log = (self.edit)(k, &job.name, recorded_log(&dir));
                serve(&dir, job, log)
            }
        }
    }

    fn version(&self) -> Option<String> {
        Some("fake".into())
    }
}

/// Decodes an 8-bit RGB PNG: (width, height, pixels row by row).
pub fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<[u8; 3]>) {
    let mut r = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().expect("a PNG header");
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).expect("PNG image data");
    assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Rgb, png::BitDepth::Eight));
    (info.width, info.height, buf[..info.buffer_size()].chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// A fixed-seed perturbation in [-a, a] of every coordinate of the vertices
/// `which` selects (xorshift64, reproducible).
pub fn perturbed(mesh: &trimer::mesh::Mesh, a: f64, seed: u64, which: impl Fn(&trimer::mesh::Vertex) -> bool) -> trimer::mesh::Mesh {
    let mut x = seed;
    let mut out = mesh.clone();
    for v in out.vertices.iter_mut().filter(|v| which(v)) {
        for k in 0..3 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let u = (x >> 11) as f64 / (1u64 << 53) as f64;
            v.pos[k] += a * (2.0 * u - 1.0);
        }
    }
    out
}

/// Three separate bridges at gaps `g` = (s12, s13, s23), `theta` degrees.
pub fn bridges_scene(g: [f64; 3], theta: f64, c: trimer::scene::Control) -> trimer::scene::Scene {
    use trimer::scene::{Gaps3, Morphology, Scene};
    Scene::three_beads(Gaps3 { s12: g[0], s13: g[1], s23: g[2] }, theta, c, Morphology::Bridges).unwrap()
}

/// The exact engine's three bridges (stable branch) of `sc`.
pub fn exact_bridges(sc: &trimer::scene::Scene) -> trimer::solution::Solution {
    trimer::axisym::bridges::solve_scene(sc, trimer::axisym::Branch::Stable).unwrap()
}

/// |a - b| / |b|.
pub fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}
