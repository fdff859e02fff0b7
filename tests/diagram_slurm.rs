//! `examples/diagram.sbatch` on a real single-node SLURM started by the test
//! (Debian's slurm-wlm and munge; root, since the daemons run as root here):
//! a private munged, slurmctld and slurmd on their own ports and spool
//! directories in a temporary directory, an `sbatch --array=1-2 --wait` of
//! the bridge diagram, `trimer merge` of the two shards, and the merged files
//! against an unsharded run. Ignored: it needs the packages
//! (`apt-get install -y slurm-wlm`) and root. Measured: 11.6 s (most of
//! it slurmd registering and sbatch --wait polling).

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Daemons(Vec<Child>, Option<u32>);

impl Drop for Daemons {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
        if let Some(pid) = self.1 {
            // SAFETY: a signal to the munged this test started
            unsafe { libc::kill(pid as i32, libc::SIGTERM) };
        }
    }
}

fn found(name: &str) -> bool {
    Command::new("sh").args(["-c", &format!("command -v {name}")]).stdout(Stdio::null()).status().is_ok_and(|s| s.success())
}

#[test]
#[ignore = "needs slurm-wlm and munge installed, and root"]
fn the_sbatch_example_shards_and_merges_on_a_single_node_slurm() {
    if !["slurmctld", "slurmd", "sbatch", "sinfo", "munged"].iter().all(|n| found(n)) || unsafe { libc::geteuid() } != 0 {
        panic!("needs slurm-wlm, munge and root");
    }
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let host = String::from_utf8(Command::new("hostname").output().unwrap().stdout).unwrap().trim().to_string();
    for sub in ["state", "spool", "munge", "out"] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
    }
    std::fs::set_permissions(d.join("munge"), std::os::unix::fs::PermissionsExt::from_mode(0o700)).unwrap();
    let p = |s: &str| d.join(s).display().to_string();
    let status = Command::new("munged")
        .args(["--force", &format!("--socket={}", p("munge/sock")), "--key-file=/etc/munge/munge.key", &format!("--pid-file={}", p("munge/pid")), &format!("--log-file={}", p("munge/log")), &format!("--seed-file={}", p("munge/seed"))])
        .status()
        .unwrap();
    assert!(status.success(), "munged");
    let munge_pid = std::fs::read_to_string(d.join("munge/pid")).ok().and_then(|s| s.trim().parse().ok());
    let conf = format!(
        "ClusterName=trimertest\nSlurmctldHost={host}\nSlurmUser=root\nSlurmdUser=root\nAuthType=auth/munge\nAuthInfo=socket={sock}\n\
         StateSaveLocation={state}\nSlurmdSpoolDir={spool}\nSlurmctldPidFile={d}/ctld.pid\nSlurmdPidFile={d}/d.pid\n\
         SlurmctldLogFile={d}/ctld.log\nSlurmdLogFile={d}/d.log\nSlurmctldPort=16847\nSlurmdPort=16848\n\
         ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\nMpiDefault=none\n\
         ReturnToService=2\nJobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n\
         NodeName={host} CPUs=2 State=UNKNOWN\nPartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
        sock = p("munge/sock"),
        state = p("state"),
        spool = p("spool"),
        d = d.display()
    );
    let conf_path = d.join("slurm.conf");
    std::fs::write(&conf_path, conf).unwrap();
    let mut daemons = Daemons(Vec::new(), munge_pid);
    for bin in ["slurmctld", "slurmd"] {
        daemons.0.push(Command::new(bin).args(["-D", "-f"]).arg(&conf_path).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap());
    }
    let slurm = |bin: &str| {
        let mut c = Command::new(bin);
        c.env("SLURM_CONF", &conf_path);
        c
    };
    let t0 = Instant::now();
    loop {
        let out = slurm("sinfo").args(["-h", "-o", "%t"]).output().unwrap();
        if String::from_utf8_lossy(&out.stdout).trim() == "idle" {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "the node did not come up: {}", String::from_utf8_lossy(&out.stderr));
        std::thread::sleep(Duration::from_millis(500));
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/diagram.sbatch");
    let out = slurm("sbatch")
        .args(["--wait", "--array=1-2", "--time=5"])
        .arg(format!("--chdir={}", d.display()))
        .arg(&script)
        .env("TRIMER", env!("CARGO_BIN_EXE_trimer"))
        .env("OUT", p("out"))
        .env("DIAGRAM_ARGS", "--system bridge")
        .output()
        .unwrap();
    assert!(out.status.success(), "sbatch: {} {}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let trimer = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_trimer")).args(args).output().unwrap();
    let m = trimer(&["merge", &p("out/shard-1"), &p("out/shard-2"), "--out", &p("merged")]);
    assert!(m.status.success(), "{}", String::from_utf8_lossy(&m.stderr));
    let w = trimer(&["diagram", "--system", "bridge", "--out", &p("whole")]);
    assert!(w.status.success());
    for f in ["lines.csv", "landmarks.json", "curves.csv", "tasks.csv", "diagram.svg", "diagram.json"] {
        assert_eq!(std::fs::read(d.join("merged").join(f)).unwrap(), std::fs::read(d.join("whole").join(f)).unwrap(), "{f}");
    }
    eprintln!("slurm round trip: {:.1} s", t0.elapsed().as_secs_f64());
}
