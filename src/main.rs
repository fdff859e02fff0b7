//! The `trimer` command line: parses and validates arguments into library types,
//! runs one engine, prints the result. All physics lives in the library.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, Parser, Subcommand};

use trimer::axisym::Branch;
use trimer::driver::EvolverOptions;
use trimer::runner::{Precision, ProcessRunner};
use trimer::solution::EngineKind;
use trimer::{Control, Gaps3, Morphology, Scene, TrimerError};

#[derive(Parser, Debug)]
#[command(name = "trimer", version, about = "Liquid morphologies and capillary forces between spherical beads (R = 1, gamma = 1)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Solve one scene: two beads (--gaps S) or three (--gaps s12,s13,s23).
    Solve(SolveArgs),
    /// Print a speed-against-error table for one engine.
    Bench(BenchArgs),
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// What to benchmark.
    #[arg(value_enum)]
    target: trimer::bench::BenchTarget,
    #[command(flatten)]
    evolver: EvolverArgs,
}

/// The liquid control: exactly one of --volume / --pressure.
#[derive(Args, Debug, Clone)]
#[group(required = true, multiple = false)]
struct ControlArgs {
    /// Liquid volume V (units of R^3, > 0).
    #[arg(long, allow_negative_numbers = true)]
    volume: Option<f64>,
    /// Laplace pressure P = p_liquid - p_vapour (units of gamma/R; negative for concave bridges).
    #[arg(long, allow_negative_numbers = true)]
    pressure: Option<f64>,
}

impl ControlArgs {
    fn control(&self) -> Control {
        match (self.volume, self.pressure) {
            (Some(v), _) => Control::Volume(v),
            (_, Some(p)) => Control::Pressure(p),
            _ => unreachable!("clap enforces exactly one of --volume/--pressure"),
        }
    }
}

/// Evolver-specific options shared by the commands that run it.
#[derive(Args, Debug, Clone)]
struct EvolverArgs {
    /// Path to the evolver binary (default: $TRIMER_EVOLVER, else found on PATH by --precision).
    #[arg(long)]
    evolver: Option<PathBuf>,
    /// Floating-point build: double, long or quad (evolver-nox-d / -ld / -q).
    #[arg(long, value_enum, default_value_t = Precision::Double)]
    precision: Precision,
    /// Keep the .fe, .cmd, log and dumps of every run in this directory.
    #[arg(long)]
    keep: Option<PathBuf>,
    /// Time limit of one evolver run, in seconds.
    #[arg(long, default_value_t = 600.0)]
    timeout: f64,
    /// Model the whole surface instead of using mirror planes.
    #[arg(long)]
    full: bool,
    /// Also compute F12 from the energy route (dE/ds at fixed V) and report it.
    #[arg(long)]
    check_energy: bool,
    /// Largest number of refinement levels.
    #[arg(long, default_value_t = 5)]
    max_refinements: u32,
}

#[derive(Args, Debug)]
struct SolveArgs {
    /// Surface gaps: S for two beads, or s12,s13,s23 for three (units of R, >= 0).
    #[arg(long, value_delimiter = ',', num_args = 1.., required = true, allow_negative_numbers = true)]
    gaps: Vec<f64>,
    #[command(flatten)]
    control: ControlArgs,
    /// Young's contact angle in degrees, in [0, 90).
    #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
    theta: f64,
    /// Morphology to compute (default: bridge for two beads, trimer for three).
    #[arg(long, value_enum)]
    morphology: Option<Morphology>,
    /// Engine: evolver (triangulated surface) or axisym (exact, bridges only).
    #[arg(long, value_enum, default_value_t = EngineKind::Evolver)]
    engine: EngineKind,
    /// Which solution of an axisymmetric bridge (two exist below rupture).
    #[arg(long, value_enum, default_value_t = Branch::Stable)]
    branch: Branch,
    /// Target relative accuracy of the forces.
    #[arg(long, default_value_t = 1e-3)]
    tol: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    evolver: EvolverArgs,
}

fn scene_from(gaps: &[f64], theta: f64, control: Control, morphology: Option<Morphology>) -> Result<Scene, TrimerError> {
    match gaps {
        [s] => {
            if let Some(m) = morphology.filter(|m| *m != Morphology::Bridge) {
                return Err(TrimerError::ImpossibleMorphology {
                    morphology: m.to_string(),
                    reason: "two beads (one gap) only hold a single pendular bridge (--morphology bridge)".into(),
                });
            }
            Scene::two_beads(*s, theta, control)
        }
        [s12, s13, s23] => Scene::three_beads(
            Gaps3 { s12: *s12, s13: *s13, s23: *s23 },
            theta,
            control,
            morphology.unwrap_or(Morphology::Trimer),
        ),
        _ => Err(TrimerError::invalid(
            "gaps",
            format!("{gaps:?}"),
            "give one gap (two beads) or three gaps s12,s13,s23 (three beads)",
        )),
    }
}

fn evolver_options(a: &EvolverArgs, tol: f64) -> Result<EvolverOptions, TrimerError> {
    if !(a.timeout.is_finite() && a.timeout > 0.0) {
        return Err(TrimerError::invalid("timeout", a.timeout, "must be a positive number of seconds"));
    }
    if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
        return Err(TrimerError::invalid("tol", tol, "must be in (0, 1) (relative accuracy)"));
    }
    let evolver = a.evolver.clone().or_else(|| std::env::var_os("TRIMER_EVOLVER").map(PathBuf::from));
    Ok(EvolverOptions {
        evolver,
        precision: a.precision,
        keep: a.keep.clone(),
        timeout: Duration::from_secs_f64(a.timeout),
        tol,
        full: a.full,
        check_energy: a.check_energy,
        max_refinements: a.max_refinements,
    })
}

fn run_solve(a: &SolveArgs) -> Result<(), TrimerError> {
    let scene = scene_from(&a.gaps, a.theta, a.control.control(), a.morphology)?;
    let sol = match a.engine {
        EngineKind::Axisym => trimer::axisym::solve_scene(&scene, a.branch)?,
        EngineKind::Evolver => {
            let opts = evolver_options(&a.evolver, a.tol)?;
            if let Some(dir) = &opts.keep {
                std::fs::create_dir_all(dir).map_err(|e| TrimerError::io(dir, e))?;
            }
            let runner = ProcessRunner::locate(opts.evolver.clone(), opts.precision, opts.keep.clone())?;
            trimer::driver::solve(&scene, &opts, &runner)?
        }
        EngineKind::ClosedForm => {
            return Err(TrimerError::invalid("engine", "closed-form", "use `trimer closed-form` for the closed-form models"));
        }
    };
    if a.json {
        println!("{}", trimer::report::json(&sol));
    } else {
        print!("{}", trimer::report::table(&sol));
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Solve(a) => run_solve(a),
        Command::Bench(a) => evolver_options(&a.evolver, 1e-3)
            .and_then(|opts| trimer::bench::run(a.target, &opts))
            .map(|table| print!("{table}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("trimer: error: {e}");
            ExitCode::FAILURE
        }
    }
}
