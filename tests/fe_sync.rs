//! fe/ holds the generated datafiles and scripts of the paper's reference
//! scenes (runnable by hand: `cd fe && evolver -x -f NAME.cmd NAME.fe`). This
//! test regenerates them and asserts they are byte-for-byte what is checked
//! in (generation is deterministic). To regenerate after a deliberate change:
//! `TRIMER_WRITE_FE=1 cargo test --release --test fe_sync`.

use std::path::Path;

use trimer::driver::EvolverOptions;
use trimer::driver::three::{ThreeSettings, build_job, reference_scenes};

#[test]
fn fe_files_match_the_generator() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fe");
    let write = std::env::var("TRIMER_WRITE_FE").as_deref() == Ok("1");
    if write {
        std::fs::create_dir_all(&dir).unwrap();
    }
    let opts = EvolverOptions::default();
    let set = ThreeSettings::default();
    for (stem, scene) in reference_scenes().unwrap() {
        let a = build_job(&scene, &opts, &set).unwrap();
        let b = build_job(&scene, &opts, &set).unwrap();
        assert_eq!(a.datafile, b.datafile, "generation of {stem}.fe is not deterministic");
        assert_eq!(a.script, b.script, "generation of {stem}.cmd is not deterministic");
        for (ext, text) in [("fe", &a.datafile), ("cmd", &a.script)] {
            let path = dir.join(format!("{stem}.{ext}"));
            if write {
                std::fs::write(&path, text).unwrap();
            }
            let on_disk = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e} (regenerate with TRIMER_WRITE_FE=1)", path.display()));
            assert!(on_disk == *text, "{} differs from the generator (regenerate with TRIMER_WRITE_FE=1 if intended)", path.display());
        }
    }
}
