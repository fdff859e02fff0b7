//! fe/ keeps the generated datafile and script of the paper's three-bridge
//! reference scene (V = 0.116, s12 = 0.1, s13 = s23 = 0, theta0 = 5 deg,
//! quarter model), runnable by hand:
//! `cd fe && evolver -x -f bridges_V0.116_s12_0.1.cmd bridges_V0.116_s12_0.1.fe`.
//! This test regenerates them and asserts they are byte-for-byte what is
//! checked in. To regenerate after a deliberate change:
//! `TRIMER_WRITE_FE=1 cargo test --release --test fe_sync_bridges`.

use std::path::Path;

use trimer::driver::three_bridges::{build_job, reference_scene};
use trimer::driver::EvolverOptions;

#[test]
fn bridges_fe_files_match_the_generator() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fe");
    let write = std::env::var_os("TRIMER_WRITE_FE").is_some();
    let (stem, scene) = reference_scene().unwrap();
    let opts = EvolverOptions::default();
    let (a, b) = (build_job(&scene, &opts).unwrap(), build_job(&scene, &opts).unwrap());
    assert_eq!(a.datafile, b.datafile, "generation of {stem}.fe is not deterministic");
    assert_eq!(a.script, b.script, "generation of {stem}.cmd is not deterministic");
    for (ext, text) in [("fe", &a.datafile), ("cmd", &a.script)] {
        let path = dir.join(format!("{stem}.{ext}"));
        if write {
            std::fs::write(&path, text).unwrap();
        }
        let on_disk = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e} (regenerate with TRIMER_WRITE_FE=1)", path.display()));
        assert!(on_disk == *text, "{} differs from the generator (regenerate with TRIMER_WRITE_FE=1 if intended)", path.display());
    }
}
