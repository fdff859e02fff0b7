//! fe/ keeps the generated datafile and script of the paper's dimer reference
//! scene (V = 0.13, s12 = s13 = s23 = 0, theta0 = 5 deg, quarter model),
//! runnable by hand: `cd fe && evolver -x -f dimer_V0.13_s12_0.cmd
//! dimer_V0.13_s12_0.fe` (the continuation, the dimer's relaxation, its
//! `TRIMER ...` result lines and the stability probe). This test regenerates
//! them with the job `solve --morphology dimer` runs and asserts they are
//! byte-for-byte what is checked in. To regenerate after a deliberate change:
//! `TRIMER_WRITE_FE=1 cargo test --release --test fe_sync_dimer`.

use std::path::Path;

use trimer::driver::EvolverOptions;
use trimer::driver::dimer::{reference_scene, solve_job};

#[test]
fn dimer_fe_files_match_the_generator() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fe");
    let write = std::env::var("TRIMER_WRITE_FE").as_deref() == Ok("1");
    let (stem, scene) = reference_scene().unwrap();
    let opts = EvolverOptions::default();
    let (a, b) = (solve_job(&scene, &opts).unwrap(), solve_job(&scene, &opts).unwrap());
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
