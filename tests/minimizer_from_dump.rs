//! `trimer solve --engine rust --from-dump FILE`: a recorded evolver
//! level-0 trimer dump (tests/data/three/trimer_L1: s12 = 0.1, bead 3
//! touching, V = 0.2, quarter model, 1536 facets) relaxed in Rust through
//! the binary, the refusals before any work, and (ignored) the walk in V
//! from a level-1 dump towards the trimer's snap-in (issue #11).

use std::path::Path;
use std::time::Instant;

use trimer::evolver::dump::parse_dump;
use trimer::evolver::runner::read_recorded;
use trimer::evolver::stability::Ensemble;
use trimer::evolver::trimer::analyse_mesh;
use trimer::evolver::trimer::datafile::{volume_step_targets, ThreeModel};
use trimer::minimizer::stability::{stability, StabilityOptions};
use trimer::minimizer::start::groom_stage;
use trimer::minimizer::trimer::{minimizer_model, relax_normal, settings, without_guards, SQUEEZE_TOL_L0};
use trimer::mesh::Mesh;
use trimer::scene::Gaps3;
use trimer::{Control, Morphology, Scene};

const DUMP: &str = "tests/data/three/trimer_L1/three/three_L0.dmp";

fn trimer(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trimer"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        // no evolver may run: a bogus one
        .env("TRIMER_EVOLVER", "/nonexistent/evolver")
        .output()
        .expect("run trimer");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The recorded level-0 dump relaxed only (`--max-refinements 0`, no
/// evolver: a bogus binary is set): the energy goes down but by less than a
/// converge cycle (measured in tests/minimizer_trimer.rs: 3.9e-6), the
/// volume stays 0.2, a vertex moved (the dump is one cycle from converged)
/// but less than 1e-2 R, the forces move by less than evolver's claim
/// there (3.9e-3), and the relaxed dump is probed: stable at fixed V (index
/// 0, symmetric modes), its level 0. The text summary says the same.
#[test]
fn from_dump_relaxes_the_recorded_trimer_dump_without_evolver() {
    let args = ["solve", "--engine", "rust", "--from-dump", DUMP, "--gaps", "0.1,0,0", "--volume", "0.2", "--max-refinements", "0"];
    let (code, out, err) = trimer(&[&args[..], &["--json"]].concat());
    assert_eq!(code, 0, "{err}\n{out}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let s = &j["start_relaxation"];
    let (e0, e1) = (s["energy_start"].as_f64().unwrap(), s["energy_relaxed"].as_f64().unwrap());
    assert!(e1 < e0 && e0 - e1 < 1e-4, "E {e0} -> {e1}");
    let mv = s["max_vertex_move"].as_f64().expect("paired vertices");
    assert!(mv > 1e-6 && mv < 1e-2, "largest move {mv}");
    for f in ["F12", "F13", "F23"] {
        let d = (s[format!("{f}_start")].as_f64().unwrap() - s[format!("{f}_relaxed")].as_f64().unwrap()).abs();
        assert!(d < 3.9e-3, "{f} moved {d}");
    }
    let level = &j["levels"][0];
    assert!((level["volume"].as_f64().unwrap() - 0.2).abs() < 1e-10, "{level}");
    assert_eq!((j["refinements"].as_u64(), j["from_dump"].as_str()), (Some(0), Some(DUMP)));
    assert_eq!((j["stability_level"].as_u64(), j["hessian_index"].as_u64(), j["stable"].as_bool()), (Some(0), Some(0), Some(true)), "{j}");
    assert!(j["lowest_eigenvalue"].as_f64().unwrap() > 0.0);
    let (code, text, _) = trimer(&args);
    assert_eq!(code, 0);
    assert!(text.contains("relaxed   tests/data/three/trimer_L1/three/three_L0.dmp: E ") && text.contains("largest vertex move") && text.contains("; lowest eigenvalues ") && text.contains("stability stable (Hessian index 0 at fixed volume"), "{text}");
}

/// Refused before any work (exit 2, the field named): a quarter-model dump
/// for a half-model scene (s13 != s23), beads elsewhere (other gaps), a
/// volume beyond one volume step, another contact angle, a file that is
/// not a dump; the evolver engine refuses the option; a missing file is an
/// environment error (exit 6).
#[test]
fn from_dump_refuses_a_dump_that_is_not_the_scene() {
    let run = |gaps: &str, extra: &[&str]| trimer(&[&["solve", "--engine", "rust", "--from-dump", DUMP, "--gaps", gaps, "--max-refinements", "0"][..], extra].concat());
    for (gaps, extra, needle) in [
        ("0.1,0,0.02", &["--volume", "0.2"][..], "from-dump model"),
        ("0.15,0,0", &["--volume", "0.2"][..], "gaps"),
        ("0.1,0,0", &["--volume", "0.21"][..], "the dump's volume 0.2"),
        ("0.1,0,0", &["--volume", "0.2", "--theta", "10"][..], "theta"),
    ] {
        let (code, out, err) = run(gaps, extra);
        assert_eq!(code, 2, "{gaps} {extra:?}: {err}");
        assert!(out.trim().is_empty() && err.contains(needle), "{gaps} {extra:?}: {err}");
    }
    let not_a_dump = "tests/data/three/trimer_L1/three/three.status";
    let (code, _, err) = trimer(&["solve", "--engine", "rust", "--from-dump", not_a_dump, "--gaps", "0.1,0,0", "--volume", "0.2"]);
    assert!(code == 2 && err.contains("from-dump"), "{code} {err}");
    let (code, _, err) = trimer(&["solve", "--engine", "rust", "--from-dump", "tests/data/no_such.dmp", "--gaps", "0.1,0,0", "--volume", "0.2"]);
    assert!(code == 6 && err.contains("no_such.dmp"), "{code} {err}");
    let (code, _, err) = trimer(&["solve", "--from-dump", DUMP, "--gaps", "0.1,0,0", "--volume", "0.2"]);
    assert!(code == 2 && err.contains("--from-dump"), "{code} {err}");
}

/// The level of the walk's dumps (its squeeze tolerance).
const LEVEL: i32 = 1;

/// One step of the walk.
#[derive(Debug)]
struct WalkRow {
    volume: f64,
    lowest: f64,
    index: usize,
    d: Option<f64>,
    h: Option<f64>,
    energy: f64,
    pressure: f64,
    f12: f64,
    residual: f64,
    converged: bool,
    merges: usize,
    groomed: bool,
    morphology: String,
    relax_s: f64,
    wall_s: f64,
}

/// Relaxes `mesh` at total volume `v` (s12, 0, 0; theta0 5 deg; quarter
/// model; level `level`'s squeeze tolerance) and probes it at fixed V.
fn step(mesh: &Mesh, s12: f64, v: f64, level: i32) -> Option<(WalkRow, Mesh)> {
    let t = Instant::now();
    let scene = Scene::three_beads(Gaps3 { s12, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v), Morphology::Trimer).unwrap();
    let model = ThreeModel::for_scene(&scene, false).unwrap();
    let mm = minimizer_model(&scene, &model).unwrap();
    let tol = SQUEEZE_TOL_L0 / 4f64.powi(level);
    // Newton along the normals from the previous mesh; unconverged: the
    // rust trimer's volume step (a groomed stage, then Newton)
    let relax = |m: &Mesh| relax_normal(m, &mm, &settings(), tol, 0).ok().filter(|(o, _)| o.termination.converged() && o.relative_residual < 1e-6);
    let (out, merges, groomed) = match relax(mesh) {
        Some((o, k)) => (o, k, false),
        None => {
            let mut m = mesh.clone();
            if let Err(e) = groom_stage(&mut m, &mm, &model, tol, &format!("walk to V = {v}")) {
                eprintln!("WALK V {v}: grooming failed: {e}");
                return None;
            }
            match relax_normal(&m, &mm, &settings(), tol, 0) {
                Ok((o, k)) => (o, k, true),
                Err(e) => {
                    eprintln!("WALK V {v}: relaxation failed: {e}");
                    return None;
                }
            }
        }
    };
    let relax_s = t.elapsed().as_secs_f64();
    let converged = out.termination.converged() && out.relative_residual < 1e-6;
    let a = analyse_mesh(&model, scene.theta0(), out.pressure, out.mesh.clone()).unwrap();
    let st = stability(&out.mesh, &mm, Ensemble::Volume, &StabilityOptions::new(true));
    let (lowest, index) = match &st {
        Ok(s) => (s.lowest_eigenvalue, s.hessian_index),
        Err(e) => {
            eprintln!("WALK V {v}: stability failed: {e}");
            (f64::NAN, usize::MAX)
        }
    };
    let row = WalkRow {
        volume: 4.0 * out.volume,
        lowest,
        index,
        d: a.d,
        h: a.h,
        energy: 4.0 * out.energy,
        pressure: out.pressure,
        f12: a.vw_pairs.f12,
        residual: out.relative_residual,
        converged,
        merges,
        groomed,
        morphology: a.morphology.to_string(),
        relax_s,
        wall_s: t.elapsed().as_secs_f64(),
    };
    eprintln!("WALK s12 {s12} V {:.5} lowest {:.5} index {} d {:?} h {:?} E {:.9} P {:.6} F12 {:.6} res {:.1e} {:?} merges {} groomed {} {} relax {:.1}s step {:.1}s", row.volume, row.lowest, row.index, row.d, row.h, row.energy, row.pressure, row.f12, row.residual, out.termination, row.merges, row.groomed, row.morphology, row.relax_s, row.wall_s);
    Some((row, out.mesh))
}

/// Walks from `mesh` (level [`LEVEL`]) at `v0` down in V by the rust
/// trimer's volume steps ([`volume_step_targets`]) to `v_end`, each step
/// from the previous relaxed mesh; stops at an unconverged step or a
/// non-positive eigenvalue (then bisects `bisect` times between the last
/// good volume and it, from the last good mesh), or when the eigenvalue has
/// risen `rises` steps in a row after a minimum. Saves each relaxed mesh
/// as JSON in `out` when given.
fn walk(mut mesh: Mesh, s12: f64, v0: f64, v_end: f64, bisect: usize, rises: usize, out: Option<&Path>) -> Vec<WalkRow> {
    let mut rows: Vec<WalkRow> = Vec::new();
    let good = |r: &WalkRow| r.converged && r.lowest > 0.0;
    let save = |m: &Mesh, v: f64| {
        if let Some(dir) = out {
            std::fs::write(dir.join(format!("s{s12}_V{v:.5}.json")), serde_json::to_string(m).unwrap()).unwrap();
        }
    };
    let targets: Vec<f64> = std::iter::once(v0).chain(volume_step_targets(v0, v_end)).collect();
    let mut bad: Option<f64> = None;
    let mut up = 0;
    for v in targets {
        let Some((row, m)) = step(&mesh, s12, v, LEVEL) else {
            bad = Some(v);
            break;
        };
        let ok = good(&row);
        if let Some(prev) = rows.last() {
            up = if row.lowest > prev.lowest { up + 1 } else { 0 };
        }
        rows.push(row);
        if !ok {
            bad = Some(v);
            break;
        }
        save(&m, v);
        mesh = m;
        if up >= rises {
            eprintln!("WALK the lowest eigenvalue rose {rises} steps in a row: a minimum, no fold");
            break;
        }
    }
    if let Some(mut vb) = bad {
        let mut vg = rows.iter().rev().find(|r| good(r)).map_or(v0, |r| r.volume);
        for _ in 0..bisect {
            let vm = 0.5 * (vg + vb);
            match step(&mesh, s12, vm, LEVEL) {
                Some((row, m)) if good(&row) => {
                    rows.push(row);
                    save(&m, vm);
                    mesh = m;
                    vg = vm;
                }
                Some((row, _)) => {
                    rows.push(row);
                    vb = vm;
                }
                None => vb = vm,
            }
        }
        eprintln!("WALK bracket: good at V {vg:.5}, bad at V {vb:.5}");
    }
    rows
}

/// The walk of issue #11: `WALK_DUMP` (a level-1 quarter trimer dump, or
/// with `WALK_MESH` a saved relaxed mesh), `WALK_S12`, `WALK_V0`,
/// `WALK_VEND`, `WALK_OUT` (directory for the relaxed meshes). With the
/// dump, first evolver's probe along the surface normal on it (the Rust
/// probe's field) beside the Rust probe of the unrelaxed dump.
///
/// Measured (session 9, load 12-15 on 2 cores; dumps of the diagram run:
/// s12 = 0.25 at V = 0.33, /work/runs/cusp11/keep/three_L1_groomed-4,
/// evolver's lowest eigenvalue 3.7835 with the trimer's special normal
/// field; s12 = 0.2 at V = 0.245, /work/runs/v5/keep/three_L1_groomed-18,
/// evolver 3.6959; both level 1, 6080 / 6056 facets of the quarter model):
///
/// - Same mesh, same field, same ensemble (fixed V, symmetric modes, linear
///   metric): evolver's probe along the surface normal on the 0.33 dump
///   10.66437, 27.54871, 42.90571, 54.83077, 65.99400; Rust on the same
///   unrelaxed dump 10.67144, 27.55012, 42.90907, 54.82804, 65.98758
///   (lowest within 7e-4; evolver 11 s, the dense Rust probe of 3152 DOFs
///   81 s). So the Rust probe is evolver's `hessian_normal` along the
///   surface normal; the 3.78 of the diagram is the special normal field,
///   which frees contact-line vertices that the surface normal nearly
///   freezes at theta0 = 5 deg. The two fields' eigenvalues differ by 2.8x
///   here, so the Rust value cannot stand in for the diagram's.
/// - Relaxed in Rust at V = 0.33 (4.8 s, |r|/|g| 5e-11): E -2.1599494
///   (evolver -2.1599528), P -3.227413 (evolver -3.229862), lowest 10.5645,
///   index 0; classified dimer by the level analysis (the interface meets
///   the seam between the line of centres 1-2 and bead 3), d 0.6524.
///   s12 = 0.2 at V = 0.245: E -1.9332412 (evolver -1.9332440), P -4.323679
///   (evolver -4.323082), lowest 11.148 (trimer, d 0.6822).
/// - Steps in V, Newton along the normals from the previous relaxed mesh:
///   s12 = 0.2, 0.245 -> 0.2401 converged (|r|/|g| 1.8e-13, 462-722 s):
///   lowest 9.535, E -1.9119863, P -4.346758, F12 1.81342 (from 1.91056),
///   d 0.6613, 39 squeeze merges (the contact line receded), classified
///   dimer (trimer at 0.245); E agrees with E(0.245) + the integral of P dV
///   to 1.2e-5, so it is the same branch, continued to the lower end of
///   evolver's extrapolated fold 0.2425 +- 0.0025 (surface-normal field
///   positive there; that field is a restricted space, so this neither
///   proves the state stable nor places the fold); the next step to 0.23530 diverged (|r|/|g| 0.89, P +1.73,
///   index 9: not a state). s12 = 0.25: no step converged, not even the
///   smallest: 0.325 |r|/|g| 2.9e-2 (5 squeeze merges, 227 s), 0.3275
///   2.7e-3, 0.32875 7.5e-3, 0.329688 1.2e-3 (532 s), all `MaxIterations`.
///   With evolver's special-field eigenvalue falling 1.5 per 0.005 in V
///   at both families' last points and the surface-normal one falling at
///   the same rate at s12 = 0.2 (11.15 -> 9.54 over 0.0049), the Rust
///   walk says nothing yet about the fold: it ends typed (unconverged)
///   before either field's eigenvalue is near zero.
#[test]
#[ignore]
fn walk_in_volume_from_a_level1_dump() {
    use trimer::evolver::runner::{Precision, ProcessRunner};
    use trimer::evolver::stability::{probe_dump, NormalField, Probe};
    let env = |k: &str| std::env::var(k).unwrap_or_else(|_| panic!("set {k}"));
    let num = |k: &str| env(k).parse::<f64>().unwrap();
    let (s12, v0) = (num("WALK_S12"), num("WALK_V0"));
    let out = std::env::var("WALK_OUT").ok().map(std::path::PathBuf::from);
    let mesh = match std::env::var("WALK_MESH") {
        Ok(p) => serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap(),
        Err(_) => {
            let text = read_recorded(Path::new(&env("WALK_DUMP"))).unwrap();
            let mesh = without_guards(&parse_dump(&text).unwrap());
            let t = Instant::now();
            let runner = ProcessRunner::locate(None, Precision::Double, None).expect("evolver is installed");
            match probe_dump(&runner, "walk_probe", &text, &Probe::new(Control::Volume(v0), NormalField::Surface, true), std::time::Duration::from_secs(3000)) {
                Ok(ev) => eprintln!("WALK evolver surface-normal probe of the dump: index {} {:?} ({:.1}s)", ev[0].index, ev[0].eigenvalues, t.elapsed().as_secs_f64()),
                Err(e) => eprintln!("WALK evolver probe failed: {e}"),
            }
            let scene = Scene::three_beads(Gaps3 { s12, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(v0), Morphology::Trimer).unwrap();
            let mm = minimizer_model(&scene, &ThreeModel::for_scene(&scene, false).unwrap()).unwrap();
            let t = Instant::now();
            let st = stability(&mesh, &mm, Ensemble::Volume, &StabilityOptions::new(true)).unwrap();
            eprintln!("WALK rust probe of the unrelaxed dump: index {} {:?} ({:.1}s)", st.hessian_index, st.eigenvalues, t.elapsed().as_secs_f64());
            mesh
        }
    };
    let rows = walk(mesh, s12, v0, num("WALK_VEND"), 4, 3, out.as_deref());
    assert!(!rows.is_empty());
}
