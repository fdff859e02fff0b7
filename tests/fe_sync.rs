//! fe/ holds the generated datafiles and scripts of the paper's reference
//! scenes, each runnable by hand: `cd fe && evolver -x -f NAME.cmd NAME.fe`.
//! - `trimer_V0.2_s12_0.1`: the trimer (V = 0.2, s12 = 0.1, s13 = s23 = 0);
//! - `dimer_V0.13_s12_0`: the dimer (V = 0.13, all beads touching), the job
//!   `solve --morphology dimer` runs (continuation, two flow levels, probes);
//! - `bridges_V0.116_s12_0.1`: three separate bridges (V = 0.116, s12 = 0.1);
//! - `chimera_V0.23_s12_0.1`: the chimera (V = 0.23, s12 = 0.1), the job
//!   `solve --morphology chimera` runs (continuation, two flow levels, probes).
//!
//! All at theta0 = 5 deg, quarter model. These tests regenerate each file
//! twice (generation must be deterministic) and assert it is byte-for-byte
//! what is checked in. To regenerate after a deliberate change:
//! `TRIMER_WRITE_FE=1 cargo test --release --test fe_sync`.

use std::path::Path;

use trimer::evolver::EvolverOptions;

/// Checks (or, with TRIMER_WRITE_FE=1, writes) fe/{stem}.fe and .cmd against
/// the (datafile, script) that `make` generates.
fn check(stem: &str, make: impl Fn() -> (String, String)) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fe");
    let write = std::env::var("TRIMER_WRITE_FE").as_deref() == Ok("1");
    if write {
        std::fs::create_dir_all(&dir).unwrap();
    }
    let ((fe, cmd), again) = (make(), make());
    assert_eq!(fe, again.0, "generation of {stem}.fe is not deterministic");
    assert_eq!(cmd, again.1, "generation of {stem}.cmd is not deterministic");
    for (ext, text) in [("fe", &fe), ("cmd", &cmd)] {
        let path = dir.join(format!("{stem}.{ext}"));
        if write {
            std::fs::write(&path, text).unwrap();
        }
        let on_disk = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e} (regenerate with TRIMER_WRITE_FE=1)", path.display()));
        assert!(on_disk == *text, "{} differs from the generator (regenerate with TRIMER_WRITE_FE=1 if intended)", path.display());
    }
}

#[test]
fn trimer_fe_files_match_the_generator() {
    use trimer::evolver::trimer::{ThreeSettings, build_job, reference_scenes};
    let opts = EvolverOptions::default();
    let set = ThreeSettings::default();
    for (stem, scene) in reference_scenes().unwrap() {
        check(&stem, || {
            let j = build_job(&scene, &opts, &set).unwrap();
            (j.datafile, j.script)
        });
    }
}

#[test]
fn dimer_fe_files_match_the_generator() {
    let (stem, scene) = trimer::evolver::dimer::reference_scene().unwrap();
    check(&stem, || {
        let j = trimer::evolver::dimer::solve_job(&scene, &EvolverOptions::default()).unwrap();
        (j.datafile, j.script)
    });
}

#[test]
fn bridges_fe_files_match_the_generator() {
    let (stem, scene) = trimer::evolver::bridges::reference_scene().unwrap();
    check(&stem, || {
        let j = trimer::evolver::bridges::build_job(&scene, &EvolverOptions::default()).unwrap();
        (j.datafile, j.script)
    });
}

#[test]
fn chimera_fe_files_match_the_generator() {
    let (stem, scene) = trimer::evolver::chimera::reference_scene().unwrap();
    check(&stem, || {
        let j = trimer::evolver::chimera::solve_job(&scene, &EvolverOptions::default()).unwrap();
        (j.datafile, j.script)
    });
}
