//! Test support shared by the sweep tests: a replay runner that serves
//! recorded evolver runs by their inputs.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use trimer::TrimerError;
use trimer::evolver::runner::{EvolverJob, EvolverRun, EvolverRunner};

pub fn fnv(text: &str) -> u64 {
    text.bytes().fold(0xcbf29ce484222325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100000001b3))
}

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
    pub edit: Box<dyn Fn(usize, &str, String) -> String>,
}


impl ContentReplay {
    pub fn new(dir: &Path) -> ContentReplay {
        let mut jobs = Vec::new();
        for entry in std::fs::read_dir(dir).unwrap() {
            let d = entry.unwrap().path();
            if !d.is_dir() {
                continue;
            }
            let dname = d.file_name().unwrap().to_str().unwrap().to_string();
            let name = match dname.rsplit_once('-') {
                Some((n, k)) if k.parse::<usize>().is_ok() => n.to_string(),
                _ => dname.clone(),
            };
            let read = |ext: &str| std::fs::read_to_string(d.join(format!("{name}.{ext}"))).ok();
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
        let k = {
            let mut issued = self.issued.lock().unwrap();
            issued.push(job.clone());
            issued.len() - 1
        };
        if self.fail_after.is_some_and(|n| k >= n) {
            return Err(TrimerError::EvolverTimeout { job: job.name.clone(), seconds: 0.0, log_tail: "simulated crash".into() });
        }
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
            return Err(TrimerError::EvolverFailed { job: job.name.clone(), reason: "the job is not in the recording".into(), last_progress: None, log_tail: "(replay)".into() });
        };
        let log = std::fs::read_to_string(r.dir.join(format!("{}.log", r.name))).unwrap();
        let log = (self.edit)(k, &job.name, log);
        // a recorded failure replays as one
        let status = std::fs::read_to_string(r.dir.join(format!("{}.status", r.name))).unwrap();
        let first = status.lines().next().unwrap_or("").to_string();
        if first != "exit 0" {
            return Err(TrimerError::EvolverFailed { job: job.name.clone(), reason: format!("recorded {first}"), last_progress: None, log_tail: String::new() });
        }
        let mut files = std::collections::BTreeMap::new();
        for o in &job.outputs {
            files.insert(o.clone(), std::fs::read_to_string(r.dir.join(o)).unwrap());
        }
        Ok(EvolverRun { log, files, wall: std::time::Duration::ZERO })
    }

    fn version(&self) -> Option<String> {
        Some("recorded".into())
    }
}
