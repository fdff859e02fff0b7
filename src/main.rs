//! The `trimer` command line: parses and validates arguments into library types
//! (a [`Request`] for `solve`), runs one engine through [`engine::solve`],
//! prints the result. All physics lives in the library.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, Parser, Subcommand};

use trimer::axisym::Branch;
use trimer::evolver::EvolverOptions;
use trimer::evolver::runner::{Precision, ProcessRunner};
use trimer::engine::{self, Options, Request, RunnerSource};
use trimer::export::{ExportOptions, MeshExport};
use trimer::solution::EngineKind;
use trimer::{Control, Gaps3, Morphology, Scene, TrimerError};

#[derive(Parser, Debug)]
#[command(
    name = "trimer",
    version,
    about = "Liquid morphologies and capillary forces between spherical beads (R = 1, gamma = 1)",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The exit codes, by failure class ([`trimer::error::FailureClass`]).
const EXIT_CODES: &str = "Exit codes: 0 success; 2 bad input (an option out of range, an impossible morphology, an option the engine \
cannot honour; also usage errors); 3 no such solution (beyond rupture, a burst trimer, a volume-exchange limit, a dimer that decays); 4 solver \
failure (evolver crashed or reported an error, a level did not converge or blew up); 5 an evolver run timed out and was \
killed; 6 environment (evolver not installed, a file that cannot be read or written, a sweep output another trimer is writing); \
7 check failed (solve --cross-check: evolver and rust differ by more than their combined error bars); 130 / 143 stopped by \
SIGINT / SIGTERM (evolver's process group killed, its run directory removed). With --json a failure prints \
{\"error\": {\"kind\", \"class\", \"exit_code\", \"message\", ...}} on stdout.";

#[derive(Subcommand, Debug)]
enum Command {
    /// Solve one scene: two beads (--gaps S) or three (--gaps s12,s13,s23).
    Solve(SolveArgs),
    /// Print a speed-against-error table for one engine.
    Bench(BenchArgs),
    /// Largest gap at which a pendular bridge of volume V exists (exact engine).
    Rupture(RuptureArgs),
    /// Closed-form bridge force (Willett, Rabinovich) and rupture distances.
    ClosedForm(ClosedFormArgs),
    /// Write a DEM look-up table of exact bridges over (s, V, theta) as CSV.
    Table(TableArgs),
    /// Sweep gap, volume or pressure with continuation; record decay events; resumable.
    Sweep(SweepArgs),
    /// Plot columns of a sweep, table or bench file as an SVG line plot
    /// (axes with units, a legend, a sweep's decay events marked).
    Plot(PlotArgs),
    /// Stability diagram: one resumable sweep per family, in parallel (--jobs) or sharded (--shard K/N).
    Diagram(DiagramArgs),
    /// Join the shard directories of one diagram into the files an unsharded run writes.
    Merge(MergeArgs),
    /// Recompute the paper's diagram (DIR/diagram) and write DIR/report.md: paper value, computed, difference, verdict.
    Reproduce(ReproduceArgs),
}

#[derive(Args, Debug)]
struct ReproduceArgs {
    /// coarse or paper resolution of the diagram.
    #[arg(long, value_enum, default_value_t = trimer::diagram::Resolution::Coarse)]
    resolution: trimer::diagram::Resolution,
    /// The diagram's s12 families instead of the resolution's.
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    values: Option<Vec<f64>>,
    /// Tasks run at once [default: the number of cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// The diagram's dimer window at s12 = 0: with (default), without, only.
    #[arg(long, value_enum, default_value_t = trimer::diagram::DimerWindow::With)]
    dimer_window: trimer::diagram::DimerWindow,
    /// Output directory (the same options resume).
    #[arg(long)]
    out: PathBuf,
    /// No progress on stderr (a bar on a terminal, else one line per point).
    #[arg(long)]
    quiet: bool,
    /// Write the report from DIR/diagram as it stands (e.g. a `merge
    /// --partial` snapshot), without running anything.
    #[arg(long)]
    no_run: bool,
    /// Report DIR/diagram as it stands (no diagram run or resume), but
    /// compute the report's own solves (Fig. 9's trimer at s12 = 0, cached
    /// in DIR/matched/).
    #[arg(long, conflicts_with = "no_run")]
    no_diagram_run: bool,
    #[command(flatten)]
    evolver: EvolverArgs,
}

#[derive(Args, Debug)]
struct DiagramArgs {
    /// The plane: volume (V, s12) or pressure (P, s12).
    #[arg(long, value_enum, default_value_t = trimer::diagram::Plane::Volume)]
    plane: trimer::diagram::Plane,
    /// Young's contact angle in degrees, in [0, 90).
    #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
    theta: f64,
    /// trimer (three beads, s13 = s23 = 0, evolver) or bridge (two beads, exact engine: its rupture line).
    #[arg(long, value_enum, default_value_t = trimer::diagram::System::Trimer)]
    system: trimer::diagram::System,
    /// coarse (a quick look) or paper (the paper's two digits).
    #[arg(long, value_enum, default_value_t = trimer::diagram::Resolution::Coarse)]
    resolution: trimer::diagram::Resolution,
    /// The families' fixed values instead of the resolution's (trimer: s12 values; bridge: V or P).
    #[arg(long, value_delimiter = ',', num_args = 1.., allow_negative_numbers = true)]
    values: Option<Vec<f64>>,
    /// Tasks run at once [default: the number of cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// The dimer window (trimer, volume plane): `with` adds the dimer's two
    /// families at s12 = 0 (from V = 0.13 up to its pop-out, down to its
    /// de-coalescence), `only` runs them alone.
    #[arg(long, value_enum, default_value_t = trimer::diagram::DimerWindow::Without)]
    dimer_window: trimer::diagram::DimerWindow,
    /// Compute only shard K of N (tasks i with i % N == K - 1); join the shards with `trimer merge`.
    #[arg(long)]
    shard: Option<trimer::diagram::Shard>,
    /// Output directory (created; the same options resume a run in it).
    #[arg(long)]
    out: PathBuf,
    /// Write each point's liquid surface (and the beads) to
    /// DIR/TASK/point-NNNN.EXT: TASK the task's sweep (tasks/TASK.csv), NNNN
    /// the point's row in it. Shards may share DIR. Made and checked before
    /// any work.
    #[arg(long, value_name = "DIR")]
    export_mesh_dir: Option<PathBuf>,
    /// Format of --export-mesh-dir's files.
    #[arg(long, value_parser = ["obj", "ply", "vtk", "vtu"], default_value = "vtu", requires = "export_mesh_dir")]
    mesh_format: String,
    /// No progress on stderr (a bar on a terminal, else one line per point).
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    evolver: EvolverArgs,
}

#[derive(Args, Debug)]
struct MergeArgs {
    /// The shard directories (all shards of one diagram).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output directory of the whole diagram.
    #[arg(long)]
    out: PathBuf,
    /// Allow unfinished or missing tasks: the outputs of the finished ones
    /// (a snapshot of a run still going; landmarks.json says "partial").
    #[arg(long)]
    partial: bool,
}

#[derive(Args, Debug)]
struct PlotArgs {
    /// The file: a sweep or table CSV, or the text `trimer bench` prints.
    csv: PathBuf,
    /// The column on the x axis.
    #[arg(long)]
    x: String,
    /// The column(s) on the y axis, comma separated.
    #[arg(long, value_delimiter = ',', num_args = 1.., required = true)]
    y: Vec<String>,
    /// The picture, .svg or .png by the extension. Checked before the file is read.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    out: PathBuf,
    /// Picture size in pixels, WIDTHxHEIGHT.
    #[arg(long, value_name = "WxH", default_value = "900x560", value_parser = parse_size)]
    size: (u32, u32),
    /// Logarithmic x axis.
    #[arg(long)]
    log_x: bool,
    /// Logarithmic y axis.
    #[arg(long)]
    log_y: bool,
    /// Title (default: "Y against X").
    #[arg(long)]
    title: Option<String>,
}

#[derive(Args, Debug)]
struct SweepArgs {
    /// The swept quantity.
    #[arg(long, value_enum)]
    param: trimer::sweep::Param,
    /// First value of the parameter.
    #[arg(long, allow_negative_numbers = true)]
    from: f64,
    /// Last value of the parameter.
    #[arg(long, allow_negative_numbers = true)]
    to: f64,
    /// Number of intervals (steps + 1 points, both ends included).
    #[arg(long)]
    steps: usize,
    /// forward (from -> to), backward (to -> from) or both (out and back: hysteresis).
    #[arg(long, value_enum, default_value_t = trimer::sweep::Direction::Forward)]
    direction: trimer::sweep::Direction,
    /// Fixed gaps: S (two beads) or s12,s13,s23 (three bridges); a gap sweep moves one of them.
    #[arg(long, value_delimiter = ',', num_args = 1.., allow_negative_numbers = true)]
    gaps: Vec<f64>,
    /// Which gap a three-bead gap sweep moves: 12, 13 or 23 [default: 12].
    #[arg(long)]
    pair: Option<u32>,
    /// Fixed liquid volume of a gap sweep.
    #[arg(long, allow_negative_numbers = true, conflicts_with = "pressure")]
    volume: Option<f64>,
    /// Fixed Laplace pressure of a gap sweep.
    #[arg(long, allow_negative_numbers = true)]
    pressure: Option<f64>,
    /// Young's contact angle in degrees, in [0, 90).
    #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
    theta: f64,
    /// bridge (two beads), bridges (three separate bridges) or trimer (--engine evolver).
    #[arg(long, value_enum, default_value_t = Morphology::Bridge)]
    morphology: Morphology,
    /// Engine: axisym (exact), or evolver (two-bead bridge or trimer; each
    /// point restarts from the previous point's converged surface).
    #[arg(long, value_enum, default_value_t = EngineKind::Axisym)]
    engine: EngineKind,
    /// Evolver: target relative accuracy of F12 per point [default: 1e-3].
    #[arg(long, allow_negative_numbers = true)]
    tol: Option<f64>,
    /// Evolver: start every point from the toroid instead of the previous
    /// point's surface (to measure what warm starts save).
    #[arg(long)]
    cold: bool,
    #[command(flatten)]
    evolver: EvolverArgs,
    /// Absolute tolerance of the bisection locating a decay (default 1e-6 of |to - from|).
    #[arg(long, allow_negative_numbers = true)]
    bisect_tol: Option<f64>,
    /// Output file; an existing file of the same sweep is resumed.
    #[arg(long)]
    out: PathBuf,
    /// Write JSON lines instead of CSV.
    #[arg(long)]
    json_lines: bool,
    /// Drop a corrupt last row of --out (a damaged final write) and compute
    /// that point again, instead of refusing the file.
    #[arg(long)]
    repair: bool,
    /// No progress display on stderr (it shows only when stderr is a terminal).
    #[arg(long)]
    quiet: bool,
    /// Write each grid point's liquid surface (and the beads) to
    /// DIR/point-NNNN.EXT, NNNN the point's row in --out. Made and checked
    /// before the first point.
    #[arg(long, value_name = "DIR")]
    export_mesh_dir: Option<PathBuf>,
    /// Format of --export-mesh-dir's files.
    #[arg(long, value_parser = ["obj", "ply", "vtk", "vtu"], default_value = "vtu", requires = "export_mesh_dir")]
    mesh_format: String,
}

#[derive(Args, Debug)]
struct RuptureArgs {
    /// Liquid volume of the bridge (units of R^3, > 0).
    #[arg(long, allow_negative_numbers = true)]
    volume: f64,
    /// Young's contact angle in degrees, in [0, 90).
    #[arg(long, allow_negative_numbers = true, default_value_t = 5.0)]
    theta: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct ClosedFormArgs {
    /// Closed-form model.
    #[arg(long, value_enum, default_value_t = trimer::closed_form::Model::Willett)]
    model: trimer::closed_form::Model,
    /// Full surface gap s (units of R, >= 0).
    #[arg(long, allow_negative_numbers = true, alias = "gaps")]
    gap: f64,
    /// Liquid volume of the bridge (units of R^3, > 0).
    #[arg(long, allow_negative_numbers = true)]
    volume: f64,
    /// Young's contact angle in degrees, in [0, 90).
    #[arg(long, allow_negative_numbers = true, default_value_t = 5.0)]
    theta: f64,
    /// Bead radii R1,R2 (the models use R = 2 R1 R2 / (R1 + R2)).
    #[arg(long, allow_negative_numbers = true, value_delimiter = ',', num_args = 2, default_values_t = [1.0, 1.0])]
    radii: Vec<f64>,
    /// Also solve the exact bridge (equal unit spheres only) and report the error.
    #[arg(long)]
    compare: bool,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct TableArgs {
    /// Output CSV file.
    #[arg(long)]
    out: PathBuf,
    /// Gaps: a comma list, or lo:hi:n (n points, linear).
    #[arg(long, default_value = "0:0.3:25")]
    gaps: String,
    /// Volumes: a comma list, or lo:hi:n (linear) or lo:hi:n:log.
    #[arg(long, default_value = "1e-4:0.1:20:log")]
    volumes: String,
    /// Contact angles in degrees: a comma list, or lo:hi:n.
    #[arg(long, default_value = "0:40:20")]
    thetas: String,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// What to benchmark.
    #[arg(value_enum)]
    target: trimer::bench::BenchTarget,
    /// Also draw the time-against-error table as a log-log plot, .svg or
    /// .png (bench bridge and minimizer). Checked before the benchmark runs.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    plot: Option<PathBuf>,
    /// bench calibrate: re-derive the tables under the current error rule
    /// from the `#raw` lines of an earlier run's output (no engine runs).
    #[arg(long, value_name = "FILE")]
    replay: Option<PathBuf>,
    /// bench calibrate: also write the runs' levels as a CSV table (gzip
    /// for FILE.csv.gz; with --replay, the replayed runs).
    #[arg(long, value_name = "FILE.csv|FILE.csv.gz")]
    csv: Option<PathBuf>,
    /// bench calibrate: the matrix to run (training: the grid the error
    /// rule was chosen on; validation: hidden-style points it never saw).
    #[arg(long, value_enum)]
    matrix: Option<trimer::bench::CalibrationMatrix>,
    /// bench diagram: the diagram directory (`trimer diagram --out`) whose
    /// recorded per-point times it reads (read only).
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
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
    /// Time limit of one evolver run, in seconds [default: 600; diagram and
    /// reproduce: 3000, their trimer points' cold starts take minutes].
    #[arg(long, allow_negative_numbers = true)]
    timeout: Option<f64>,
    /// Model the whole surface instead of using mirror planes.
    #[arg(long)]
    full: bool,
    /// Also compute F12 from the energy route (dE/ds at fixed V) and report it.
    #[arg(long)]
    check_energy: bool,
    /// Largest number of refinement levels [default: 5].
    #[arg(long)]
    max_refinements: Option<u32>,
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
    /// Engine: evolver (triangulated surface), axisym (exact, bridges only) or
    /// rust (the built-in minimizer; its trimer at fixed volume builds its own
    /// start, its dimer starts from evolver).
    #[arg(long, value_enum, default_value_t = EngineKind::Evolver)]
    engine: EngineKind,
    /// Which solution of an axisymmetric bridge (two exist below rupture).
    #[arg(long, value_enum, default_value_t = Branch::Stable)]
    branch: Branch,
    /// Target relative accuracy of the forces.
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    tol: f64,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
    /// After the summary, print the engine's raw details (every detail key,
    /// the per-level table).
    #[arg(long, conflicts_with = "json")]
    verbose: bool,
    /// No progress display on stderr (it shows only when stderr is a terminal).
    #[arg(long)]
    quiet: bool,
    /// Write the converged liquid surface, whole (mirror images unfolded), and
    /// the beads: .obj (beads as objects bead1, ...), .ply, .vtk or .vtu (beads
    /// in NAME.beads.EXT beside it). Checked before the solve.
    #[arg(long, value_name = "FILE")]
    export_mesh: Option<PathBuf>,
    /// Draw the solved scene (beads and liquid, from above and from the side)
    /// as a picture, .svg or .png by the extension. Checked before the solve.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    render: Option<PathBuf>,
    /// Solve with the evolver and the rust engine and compare F12, F13, F23,
    /// P and E: both values with their error bars, the difference, whether
    /// it lies within the combined error bars. Exit 0 when consistent, 7
    /// when not (with --json then an `error` object holding the report).
    #[arg(long, conflicts_with_all = ["engine", "export_mesh", "render"])]
    cross_check: bool,
    /// Start from this evolver dump (trimer or dimer; FILE or FILE.gz) and
    /// relax it in Rust (--engine rust): checked against the scene first
    /// (model, beads, theta, volume within one volume step); prints how far
    /// it moved and the Rust stability verdict of the relaxed dump. Then
    /// --max-refinements counts refinements above the dump (0: relax only).
    #[arg(long, value_name = "FILE", conflicts_with = "cross_check")]
    from_dump: Option<PathBuf>,
    #[command(flatten)]
    evolver: EvolverArgs,
}

/// `solve --cross-check`: both engines on one request, report, verdict.
fn run_cross_check(a: &SolveArgs, request: &Request) -> Result<(), TrimerError> {
    let source = || RunnerSource::Locate { binary: evolver_binary(&a.evolver), precision: a.evolver.precision, keep: a.evolver.keep.clone() };
    let evolver = engine::for_kind(EngineKind::Evolver, source())?;
    let rust = engine::for_kind(EngineKind::Rust, source())?;
    let check = trimer::check::run(request, evolver.as_ref(), rust.as_ref())?;
    if !a.json {
        print!("{}", check.text());
    } else if check.consistent {
        println!("{}", check.json());
    }
    check.verdict().map(|_| ())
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

/// The solve options as the user gave them (validated by the engine layer).
fn options(a: &EvolverArgs, tol: f64, branch: Branch, from_dump: Option<PathBuf>) -> Result<Options, TrimerError> {
    let timeout = match a.timeout {
        Some(t) if !(t.is_finite() && t > 0.0) => return Err(TrimerError::invalid("timeout", t, "must be a positive number of seconds")),
        t => t.map(Duration::from_secs_f64),
    };
    let o = Options {
        tol,
        max_refinements: a.max_refinements,
        branch,
        full: a.full,
        check_energy: a.check_energy,
        keep: a.keep.clone(),
        timeout,
        surface: false,
        from_dump,
    };
    o.validate()?;
    Ok(o)
}

/// The evolver options of the commands that drive evolver directly (sweeps, bench).
fn evolver_options(a: &EvolverArgs, tol: f64) -> Result<EvolverOptions, TrimerError> {
    let o = options(a, tol, Branch::Stable, None)?;
    Ok(EvolverOptions { evolver: evolver_binary(a), precision: a.precision, ..o.evolver() })
}

/// --evolver, else $TRIMER_EVOLVER, else None (found on PATH by precision).
fn evolver_binary(a: &EvolverArgs) -> Option<PathBuf> {
    a.evolver.clone().or_else(|| std::env::var_os("TRIMER_EVOLVER").map(PathBuf::from))
}

/// The evolver options that were given, by their flag (`--precision` counts
/// when it is not the default).
fn given_evolver_options(a: &EvolverArgs) -> Vec<&'static str> {
    [
        ("--evolver", a.evolver.is_some()),
        ("--precision", a.precision != Precision::Double),
        ("--keep", a.keep.is_some()),
        ("--timeout", a.timeout.is_some()),
        ("--full", a.full),
        ("--check-energy", a.check_energy),
        ("--max-refinements", a.max_refinements.is_some()),
    ]
    .into_iter()
    .filter_map(|(name, set)| set.then_some(name))
    .collect()
}

/// The first of `given` options, refused for `engine` in `command` with `reason`.
fn refuse_first(given: &[&str], engine: &str, command: &str, reason: &str) -> Result<(), TrimerError> {
    match given.first() {
        Some(name) => Err(TrimerError::Unsupported { engine: engine.into(), what: format!("{name} in `trimer {command}`"), reason: reason.into() }),
        None => Ok(()),
    }
}

/// A sweep's options that its engine and beads cannot honour, refused
/// before any work: `--pair` outside a three-bead gap sweep, the evolver's
/// options with the exact engine.
fn check_sweep_options(a: &SweepArgs) -> Result<(), TrimerError> {
    if let Some(p) = a.pair {
        if a.morphology == Morphology::Bridge || a.gaps.len() == 1 {
            return Err(TrimerError::invalid("pair", p, "only a three-bead gap sweep (--gaps s12,s13,s23) chooses the gap it moves; two beads have one gap"));
        }
        if a.param != trimer::sweep::Param::Gap {
            return Err(TrimerError::invalid("pair", p, format!("only a gap sweep (--param gap) chooses the gap it moves; this is a {} sweep", a.param)));
        }
    }
    if a.engine == EngineKind::Axisym {
        let mut given = given_evolver_options(&a.evolver);
        given.extend(a.cold.then_some("--cold"));
        given.extend(a.tol.is_some().then_some("--tol"));
        refuse_first(&given, "axisym", "sweep", "the exact engine solves every point to 1e-10 from scratch: no evolver run, mesh, refinement levels or warm start (use --engine evolver)")?;
    }
    Ok(())
}

/// The options each benchmark honours; any other given one is refused.
fn check_bench_options(a: &BenchArgs) -> Result<(), TrimerError> {
    use trimer::bench::BenchTarget;
    let given = given_evolver_options(&a.evolver);
    let command = format!("bench {}", clap::ValueEnum::to_possible_value(&a.target).map_or_else(String::new, |v| v.get_name().to_string()));
    let (engine, honoured, why): (&str, &[&str], &str) = match a.target {
        BenchTarget::Axisym => ("axisym", &[], "this benchmark runs the exact engine only, no evolver"),
        BenchTarget::ClosedForm => ("closed-form", &[], "this benchmark compares the closed forms with the exact engine, no evolver"),
        BenchTarget::Bridge => ("evolver", &["--evolver", "--precision", "--keep", "--timeout", "--full", "--max-refinements"], "this benchmark measures the contact-line and virtual-work forces, not the energy route"),
        BenchTarget::Trimer => ("evolver", &["--evolver", "--precision", "--keep", "--timeout", "--max-refinements"], "this benchmark runs the quarter-model trimer, without the energy route"),
        BenchTarget::Minimizer => ("rust", &["--evolver", "--precision", "--keep", "--timeout", "--max-refinements"], "this benchmark compares the 1/8 bridge models of both engines over a fixed set of levels"),
        BenchTarget::Calibrate => ("evolver", &["--evolver", "--precision", "--keep", "--timeout"], "this benchmark runs a fixed matrix and fixed levels"),
        BenchTarget::Diagram => ("none", &[], "this benchmark reads a diagram directory's recorded times, it runs nothing"),
    };
    let refused: Vec<&str> = given.into_iter().filter(|g| !honoured.contains(g)).collect();
    refuse_first(&refused, engine, &command, why)?;
    match (a.target, a.evolver.max_refinements) {
        (BenchTarget::Bridge, Some(m)) if m > 5 => Err(TrimerError::invalid("max-refinements", m, "bench bridge runs at most 5 levels")),
        (BenchTarget::Trimer, Some(m)) if !(2..=3).contains(&m) => Err(TrimerError::invalid("max-refinements", m, "bench trimer runs 2 or 3 levels")),
        (BenchTarget::Minimizer, Some(m)) if !(2..=3).contains(&m) => Err(TrimerError::invalid("max-refinements", m, "bench minimizer's trimer runs evolver levels 0..=2 or 0..=3 (default 3; the bridge part's levels are fixed)")),
        _ => Ok(()),
    }
}

/// Finds the evolver binary and makes the --keep directory.
fn process_runner(a: &EvolverArgs) -> Result<ProcessRunner, TrimerError> {
    if let Some(dir) = &a.keep {
        std::fs::create_dir_all(dir).map_err(|e| TrimerError::io(dir, e))?;
    }
    ProcessRunner::locate(evolver_binary(a), a.precision, a.keep.clone())
}

/// Parse -> validated request -> the engine's support check -> solve -> report.
fn run_solve(a: &SolveArgs) -> Result<(), TrimerError> {
    let scene = scene_from(&a.gaps, a.theta, a.control.control(), a.morphology)?;
    let surface = a.export_mesh.is_some() || a.render.is_some();
    let request = Request { scene, options: Options { surface, ..options(&a.evolver, a.tol, a.branch, a.from_dump.clone())? } };
    if a.cross_check {
        return run_cross_check(a, &request);
    }
    // The output files are opened first: a bad name or directory fails before any work.
    let export = a.export_mesh.as_ref().map(|p| MeshExport::create(p, ExportOptions::default())).transpose()?;
    let picture = a.render.as_ref().map(trimer::render::PictureFile::create).transpose()?;
    if !engine::runs_evolver(a.engine, &request.scene, request.options.full, request.options.from_dump.is_some()) && (a.evolver.evolver.is_some() || a.evolver.precision != Precision::Double) {
        return Err(TrimerError::Unsupported {
            engine: a.engine.to_string(),
            what: "--evolver/--precision".into(),
            reason: "they choose the evolver binary, and this engine runs no evolver".into(),
        });
    }
    let source = RunnerSource::Locate { binary: evolver_binary(&a.evolver), precision: a.evolver.precision, keep: a.evolver.keep.clone() };
    let engine = engine::for_kind(a.engine, source)?;
    let progress = trimer::progress::Terminal::for_stderr(a.quiet);
    let solved = trimer::progress::scoped(progress.clone(), || {
        trimer::progress::report(trimer::progress::Event::Stage(format!("solving the {} with {}", request.scene.morphology, a.engine)));
        engine::solve(engine.as_ref(), &request)
    });
    progress.finish();
    let mut sol = solved?;
    if surface {
        write_surface(&mut sol, &request.scene, export, picture)?;
    }
    // A result that did not converge is printed, then fails with exit 4
    // (with --json the error object carries the result as `solution`).
    let unconverged = sol.unconverged();
    if a.json {
        if unconverged.is_none() {
            println!("{}", trimer::report::json(&sol));
        }
    } else if a.verbose {
        print!("{}", trimer::report::verbose(&sol));
    } else {
        print!("{}", trimer::report::summary(&sol));
    }
    unconverged.map_or(Ok(()), Err)
}

/// Makes the solution's surface whole and writes the mesh and the picture
/// asked for, recording what was written in `sol.output`.
fn write_surface(sol: &mut trimer::Solution, scene: &Scene, export: Option<MeshExport>, picture: Option<trimer::render::PictureFile>) -> Result<(), TrimerError> {
    use trimer::solution::WrittenFile;
    let Some(surface) = sol.output.surface.as_ref() else {
        return Err(TrimerError::Unsupported {
            engine: sol.engine.to_string(),
            what: engine::SURFACE_OPTION.into(),
            reason: "the engine returned no surface".into(),
        });
    };
    if let Some(exp) = export {
        let w = exp.finish(&surface.whole()?, &scene.beads)?;
        sol.output.mesh_export = Some(WrittenFile {
            path: w.path.display().to_string(),
            beads_path: w.beads_path.map(|p| p.display().to_string()),
            vertices: w.vertices,
            triangles: w.triangles,
            polygons: None,
        });
    }
    if let Some(svg) = picture {
        let pic = trimer::render::render_scene(surface, &scene.beads, &trimer::render::RenderOptions::default())?;
        let polygons = pic.polygons.iter().map(|(l, b)| l + b).sum();
        let path = svg.finish(&pic)?;
        sol.output.render = Some(WrittenFile {
            path: path.display().to_string(),
            beads_path: None,
            vertices: pic.liquid_vertices,
            triangles: pic.liquid_triangles,
            polygons: Some(polygons),
        });
    }
    Ok(())
}

/// `900x560` -> (900, 560); each 16..=16384.
fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("{s:?} is not WIDTHxHEIGHT in pixels, each 16 to 16384 (e.g. 900x560)");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    if !(16..=16384).contains(&w) || !(16..=16384).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

fn run_plot(a: &PlotArgs) -> Result<(), TrimerError> {
    let file = trimer::plot::PlotFile::create(&a.out)?;
    let tables = trimer::plot::read_table(&a.csv)?;
    let spec = trimer::plot::PlotSpec { x: a.x.clone(), y: a.y.clone(), log_x: a.log_x, log_y: a.log_y, title: a.title.clone() };
    let image = trimer::plot::plot_image(&tables, &spec, file.format(), a.size)?;
    let path = file.finish(&image)?;
    eprintln!("trimer plot: {} against {} from {} -> {}", a.y.join(", "), a.x, a.csv.display(), path.display());
    Ok(())
}

fn run_bench(a: &BenchArgs) -> Result<(), TrimerError> {
    use trimer::bench::BenchTarget;
    check_bench_options(a)?;
    match (&a.dir, a.target) {
        (Some(dir), BenchTarget::Diagram) => {
            if a.plot.is_some() || a.replay.is_some() || a.csv.is_some() || a.matrix.is_some() {
                return Err(TrimerError::invalid("bench diagram", "--plot/--replay/--csv/--matrix", "bench diagram takes --dir DIR only"));
            }
            print!("{}", trimer::diagram::timing::bench_text(dir)?);
            return Ok(());
        }
        (None, BenchTarget::Diagram) => return Err(TrimerError::invalid("dir", "none", "bench diagram reads a diagram directory: --dir DIR")),
        (Some(dir), _) => return Err(TrimerError::invalid("dir", dir.display(), "only bench diagram reads a diagram directory")),
        (None, _) => {}
    }
    let plot = match (&a.plot, a.target) {
        (None, _) => None,
        (Some(p), BenchTarget::Bridge | BenchTarget::Minimizer) => Some(trimer::plot::PlotFile::create_as("plot", p)?),
        (Some(p), _) => return Err(TrimerError::invalid("plot", p.display(), "only bench bridge and bench minimizer print a time-against-error table to plot")),
    };
    if let (Some(m), true) = (a.matrix, a.target != BenchTarget::Calibrate) {
        return Err(TrimerError::invalid("matrix", m.name_for_cli(), "only bench calibrate runs a calibration matrix"));
    }
    if let (Some(m), Some(_)) = (a.matrix, &a.replay) {
        return Err(TrimerError::invalid("matrix", m.name_for_cli(), "--replay re-derives the tables of the runs in its file, whatever matrix they came from; give one of the two"));
    }
    if let (Some(f), true) = (&a.csv, a.target != BenchTarget::Calibrate) {
        return Err(TrimerError::invalid("csv", f.display(), "only bench calibrate writes its runs as a table"));
    }
    let csv = a.csv.as_deref().map(trimer::bench::calibration_records::CsvFile::create).transpose()?;
    let write_csv = |csv: Option<trimer::bench::calibration_records::CsvFile>, table: &str| -> Result<(), TrimerError> {
        if let Some(c) = csv {
            let runs = c.finish(table)?;
            eprintln!("trimer bench: {runs} calibration runs written to {}", a.csv.as_ref().map_or(String::new(), |p| p.display().to_string()));
        }
        Ok(())
    };
    if let Some(file) = &a.replay {
        if a.target != BenchTarget::Calibrate {
            return Err(TrimerError::invalid("replay", file.display(), "only bench calibrate replays an earlier run's #raw lines"));
        }
        let table = trimer::bench::replay_calibration(file)?;
        print!("{table}");
        return write_csv(csv, &table);
    }
    let opts = evolver_options(&a.evolver, 1e-3)?;
    let table = trimer::bench::run(a.target, &opts, a.matrix.unwrap_or_default())?;
    print!("{table}");
    write_csv(csv, &table)?;
    if let Some(file) = plot {
        let name = clap::ValueEnum::to_possible_value(&a.target).map_or_else(String::new, |v| v.get_name().to_string());
        let image = trimer::plot::bench_plot(&table, &format!("trimer bench {name}: error against time"), file.format())?;
        let path = file.finish(&image)?;
        eprintln!("trimer bench: plot written to {}", path.display());
    }
    Ok(())
}

fn run_rupture(a: &RuptureArgs) -> Result<(), TrimerError> {
    trimer::scene::check_theta(a.theta)?;
    let t0 = std::time::Instant::now();
    let r = trimer::axisym::rupture(a.volume, a.theta.to_radians())?;
    let b = &r.bridge;
    let wall = t0.elapsed().as_secs_f64();
    if a.json {
        let v = serde_json::json!({
            "engine": "axisym",
            "volume": b.volume,
            "theta0_deg": a.theta,
            "rupture_gap": r.rupture_gap,
            "rupture_kind": if r.at_fold { "fold" } else { "end_of_monotone_meridians" },
            "F12": b.force,
            "F12_contact": b.force_contact,
            "pressure": b.pressure,
            "energy": b.energy,
            "neck_radius": b.neck_radius,
            "filling_angle_deg": b.filling_angle.to_degrees(),
            "error_estimate": trimer::axisym::FORCE_ERROR,
            "wall_s": wall,
        });
        println!("{v}");
    } else {
        print!("{}", trimer::report::rupture_text(&r, a.theta, wall));
    }
    Ok(())
}

fn run_closed_form(a: &ClosedFormArgs) -> Result<(), TrimerError> {
    use trimer::closed_form;
    trimer::scene::check_theta(a.theta)?;
    for r in &a.radii {
        if !(r.is_finite() && *r > 0.0) {
            return Err(TrimerError::invalid("radii", r, "must be finite numbers > 0"));
        }
    }
    let radius = closed_form::effective_radius(a.radii[0], a.radii[1]);
    let cf = closed_form::evaluate(a.model, a.gap, a.volume, a.theta.to_radians(), radius)?;
    let exact = if a.compare {
        if a.radii != [1.0, 1.0] {
            return Err(TrimerError::invalid("radii", format!("{:?}", a.radii), "--compare needs equal unit spheres (1,1)"));
        }
        Some(trimer::axisym::solve_bridge(a.gap, a.theta.to_radians(), Control::Volume(a.volume), trimer::axisym::Branch::Stable).map(|b| b.force).map_err(|e| e.to_string()))
    } else {
        None
    };
    if a.json {
        let mut v = serde_json::to_value(&cf).expect("closed form serialises");
        match &exact {
            Some(Ok(f)) => {
                v["F12_exact"] = serde_json::json!(f);
                v["relative_error"] = serde_json::json!((cf.f12 - f) / f);
            }
            Some(Err(e)) => {
                v["F12_exact"] = serde_json::Value::Null;
                v["exact_note"] = serde_json::json!(e);
            }
            None => {}
        }
        println!("{v}");
    } else {
        print!("{}", trimer::report::closed_form_text(&cf, exact));
    }
    Ok(())
}

fn run_table(a: &TableArgs) -> Result<(), TrimerError> {
    let gaps = trimer::bench::axisym::parse_grid("gaps", &a.gaps)?;
    let volumes = trimer::bench::axisym::parse_grid("volumes", &a.volumes)?;
    let thetas = trimer::bench::axisym::parse_grid("thetas", &a.thetas)?;
    let t0 = std::time::Instant::now();
    let stats = trimer::bench::axisym::write_table(&a.out, &gaps, &volumes, &thetas)?;
    eprintln!(
        "trimer table: {} bridges ({} solved, {} without a stable bridge) written to {} in {:.2} s",
        stats.rows,
        stats.solved,
        stats.rows - stats.solved,
        a.out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `trimer sweep --engine evolver --morphology trimer`: prints one line per
/// solver call (start, wall time, F12, F13, d, h, P, stability, claimed error).
fn run_trimer_sweep(a: &SweepArgs, spec: trimer::sweep::SweepSpec, meshes: Option<&trimer::sweep::MeshDir>) -> Result<trimer::sweep::SweepSummary, TrimerError> {
    use trimer::sweep::trimer::TrimerSweep;
    use trimer::sweep::SweepSpec;
    let opts = evolver_options(&a.evolver, a.tol.unwrap_or(engine::DEFAULT_TOL))?;
    let runner = process_runner(&a.evolver)?;
    let mut solver = TrimerSweep::new(opts, runner, !a.cold);
    let spec = SweepSpec { engine_settings: Some(solver.settings()), ..spec };
    let result = trimer::sweep::run_exporting(&spec, &mut solver, &a.out, a.repair, meshes);
    trimer::progress::finish_current();
    let o = |x: Option<f64>| x.map_or("-".to_string(), |v| trimer::report::significant(v, 6));
    for r in &solver.log {
        eprintln!(
            "  s12 {} V {} {:?} {:.1} s{}: F12 {} F13 {} d {} h {} P {} stable {:?} (lowest {}) err {}{}",
            trimer::report::echo(r.gaps[0]),
            trimer::report::echo(r.volume),
            r.start,
            r.wall_s,
            r.warm_wall_s.map_or(String::new(), |w| format!(" (warm attempt {w:.1} s)")),
            o(r.f12),
            o(r.f13),
            o(r.d),
            o(r.h),
            o(r.pressure),
            r.stable,
            o(r.lowest_eigenvalue),
            r.error_estimate.map_or("-".to_string(), |e| format!("{e:.1e}")),
            if r.failure.is_empty() { String::new() } else { format!(" FAILED: {}", r.failure.chars().take(300).collect::<String>()) }
        );
    }
    result
}

fn run_sweep(a: &SweepArgs) -> Result<(), TrimerError> {
    use trimer::sweep::{Format, SweepSpec};
    check_sweep_options(a)?;
    let pair = match a.pair.unwrap_or(12) {
        12 => 0,
        13 => 1,
        23 => 2,
        p => return Err(TrimerError::invalid("pair", p, "must be 12, 13 or 23")),
    };
    let control = match (a.volume, a.pressure) {
        (Some(v), _) => Some(Control::Volume(v)),
        (_, Some(p)) => Some(Control::Pressure(p)),
        _ => None,
    };
    let spec = SweepSpec {
        param: a.param,
        from: a.from,
        to: a.to,
        steps: a.steps,
        direction: a.direction,
        morphology: a.morphology,
        gaps: a.gaps.clone(),
        pair,
        control,
        theta_deg: a.theta,
        engine: a.engine,
        bisect_tol: a.bisect_tol.unwrap_or_else(|| SweepSpec::default_tol(a.from, a.to)),
        format: if a.json_lines { Format::JsonLines } else { Format::Csv },
        engine_settings: None,
    }
    .validated()?;
    let meshes = match &a.export_mesh_dir {
        Some(dir) => {
            let format = trimer::export::MeshFormat::from_path(std::path::Path::new(&format!("point.{}", a.mesh_format)))?;
            Some(trimer::sweep::MeshDir::create(dir, format)?)
        }
        None => None,
    };
    let t0 = std::time::Instant::now();
    let progress = trimer::progress::Terminal::for_stderr(a.quiet);
    let summary = trimer::progress::scoped(progress.clone(), || sweep_with_engine(a, spec, meshes.as_ref()));
    progress.finish();
    let summary = summary?;
    eprintln!(
        "trimer sweep: {} rows kept from an earlier run{}{}, {} new rows, {} solver calls, {:.2} s -> {}",
        summary.resumed_rows,
        if summary.dropped_bytes > 0 { format!(" (a truncated last line of {} bytes dropped)", summary.dropped_bytes) } else { String::new() },
        summary.repaired_line.map_or(String::new(), |n| format!(" (--repair dropped the corrupt line {n})")),
        summary.new_rows,
        summary.solver_calls,
        t0.elapsed().as_secs_f64(),
        a.out.display()
    );
    Ok(())
}

/// Runs the validated sweep `spec` with the engine it names.
fn sweep_with_engine(a: &SweepArgs, spec: trimer::sweep::SweepSpec, meshes: Option<&trimer::sweep::MeshDir>) -> Result<trimer::sweep::SweepSummary, TrimerError> {
    use trimer::sweep::SweepSpec;
    let summary = match spec.engine {
        EngineKind::Axisym => trimer::sweep::run_exporting(&spec, &mut trimer::sweep::AxisymSweep, &a.out, a.repair, meshes)?,
        EngineKind::Evolver if spec.morphology == Morphology::Trimer => run_trimer_sweep(a, spec, meshes)?,
        EngineKind::Evolver => {
            use trimer::sweep::evolver::{supports_morphology, EvolverBridgeSweep, Start};
            supports_morphology(spec.morphology)?;
            let opts = evolver_options(&a.evolver, a.tol.unwrap_or(engine::DEFAULT_TOL))?;
            let runner = process_runner(&a.evolver)?;
            let mut solver = EvolverBridgeSweep::new(opts, runner, !a.cold);
            let spec = SweepSpec { engine_settings: Some(solver.settings()), ..spec };
            let summary = trimer::sweep::run_exporting(&spec, &mut solver, &a.out, a.repair, meshes)?;
            trimer::progress::finish_current();
            for start in [Start::Cold, Start::Warm, Start::WarmThenCold] {
                let w: Vec<f64> = solver.log.iter().filter(|r| r.start == start).map(|r| r.wall_s).collect();
                if !w.is_empty() {
                    eprintln!("  {start:?} starts: {} solver calls, {:.2} s each on average", w.len(), w.iter().sum::<f64>() / w.len() as f64);
                }
            }
            summary
        }
        e => {
            return Err(TrimerError::invalid("engine", e, "sweeps run with --engine axisym or --engine evolver"));
        }
    };
    Ok(summary)
}

fn run_reproduce(a: &ReproduceArgs) -> Result<(), TrimerError> {
    use trimer::diagram::{Plane, System};
    let d = DiagramArgs { plane: Plane::Volume, theta: 5.0, system: System::Trimer, resolution: a.resolution, values: a.values.clone(), jobs: a.jobs, dimer_window: a.dimer_window, shard: None, out: a.out.join("diagram"), export_mesh_dir: None, mesh_format: "vtu".into(), quiet: a.quiet, evolver: a.evolver.clone() };
    std::fs::create_dir_all(&a.out).map_err(|e| TrimerError::io(&a.out, e))?;
    let run = if a.no_run || a.no_diagram_run { Ok(()) } else { run_diagram(&d) };
    let why = run.as_ref().err().map(|e| format!("the diagram run stopped ({e}); rerun to resume"));
    // Fig. 9's trimer at s12 = 0: evolver solves of their own at the diagram's level cap and timeout, cached in OUT/matched/
    let mut opts = options(&a.evolver, engine::DEFAULT_TOL, Branch::Stable, None)?;
    opts.max_refinements = Some(a.evolver.max_refinements.unwrap_or_else(|| trimer::diagram::default_refinements(a.resolution)));
    opts.timeout = Some(opts.timeout.unwrap_or(trimer::diagram::DEFAULT_TIMEOUT));
    let solver = trimer::diagram::matched::EvolverSolver { options: opts, binary: evolver_binary(&a.evolver), precision: a.evolver.precision };
    let jobs = a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let matched = trimer::diagram::matched::claims(&a.out, d.theta, (!a.no_run).then_some(&solver as &dyn trimer::diagram::matched::Solver), jobs)?;
    let figures = trimer::diagram::figures::compute(&a.out, &d.out, d.theta, matched)?;
    let report = trimer::diagram::reproduce::report(&d.out, why.as_deref(), &figures);
    let path = a.out.join("report.md");
    std::fs::write(&path, report).map_err(|e| TrimerError::io(&path, e))?;
    eprintln!("trimer reproduce: -> {}", path.display());
    run
}

fn run_diagram(a: &DiagramArgs) -> Result<(), TrimerError> {
    use trimer::diagram::{self, DiagramSpec, Engines, RunOptions, Shard};
    let mut opts = evolver_options(&a.evolver, engine::DEFAULT_TOL)?;
    if a.evolver.max_refinements.is_none() {
        // the diagram's default levels: level 1 (coarse) or 2 (paper)
        opts.max_refinements = diagram::default_refinements(a.resolution);
    }
    if a.evolver.timeout.is_none() {
        opts.timeout = diagram::DEFAULT_TIMEOUT;
    }
    let spec = DiagramSpec { system: a.system, plane: a.plane, theta_deg: a.theta, resolution: a.resolution, values: a.values.clone(), engine_settings: None, dimer_window: a.dimer_window }.validated()?;
    let mut engines = Engines::for_system(spec.system, &opts)?;
    if let Some(dir) = &a.export_mesh_dir {
        engines = engines.exporting_meshes(dir, trimer::export::MeshFormat::from_path(std::path::Path::new(&format!("point.{}", a.mesh_format)))?)?;
    }
    let spec = DiagramSpec { engine_settings: engines.settings(spec.dimer_window), ..spec };
    let jobs = a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let t0 = std::time::Instant::now();
    let load0 = diagram::reproduce::loadavg();
    let progress = std::sync::Arc::new(diagram::progress::Display::for_stderr(a.quiet));
    let shard = a.shard.unwrap_or(Shard::WHOLE);
    let s = diagram::run(&spec, &a.out, RunOptions { jobs, shard }, &engines, progress.clone());
    progress.finish();
    if a.out.join("diagram.json").exists() && !matches!(s, Err(TrimerError::OutputLocked { .. })) {
        // the run's record (also of a stopped run): what `trimer reproduce` reports the timing from
        let rec = diagram::reproduce::RunRecord {
            jobs,
            shard: shard.to_string(),
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            wall_s: t0.elapsed().as_secs_f64(),
            loadavg_start: load0,
            loadavg_end: diagram::reproduce::loadavg(),
            tasks: progress.task_times().into_iter().map(|(task, wall_s, calls)| diagram::reproduce::TaskTime { task, wall_s, calls }).collect(),
            outcome: match &s {
                Ok(_) => "finished".into(),
                Err(e) => format!("stopped: {e}"),
            },
        };
        if let Err(e) = rec.append(&a.out) {
            eprintln!("trimer diagram: could not record the run's timing: {e}");
        }
    }
    let s = s?;
    eprintln!(
        "trimer diagram: {} of {} tasks, {} rows kept, {} new rows, {} solver calls, {:.1} s with {jobs} jobs -> {}{}",
        s.tasks_in_shard,
        s.tasks_total,
        s.resumed_rows,
        s.new_rows,
        s.solver_calls,
        t0.elapsed().as_secs_f64(),
        a.out.display(),
        if s.outputs_written { " (lines.csv, landmarks.json, diagram.svg, ...)" } else { " (a shard: join with trimer merge)" }
    );
    Ok(())
}

impl Command {
    /// Whether the command was asked for JSON output (then a failure is a
    /// JSON error object on stdout too).
    fn json(&self) -> bool {
        match self {
            Command::Solve(a) => a.json,
            Command::Rupture(a) => a.json,
            Command::ClosedForm(a) => a.json,
            Command::Bench(_) | Command::Table(_) | Command::Sweep(_) | Command::Plot(_) | Command::Diagram(_) | Command::Merge(_) | Command::Reproduce(_) => false,
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Solve(a) => run_solve(a),
        Command::Rupture(a) => run_rupture(a),
        Command::ClosedForm(a) => run_closed_form(a),
        Command::Table(a) => run_table(a),
        Command::Sweep(a) => run_sweep(a),
        Command::Bench(a) => run_bench(a),
        Command::Plot(a) => run_plot(a),
        Command::Diagram(a) => run_diagram(a),
        Command::Reproduce(a) => run_reproduce(a),
        Command::Merge(a) => trimer::diagram::merge_with(&a.dirs, &a.out, a.partial).map(|()| eprintln!("trimer merge: {} shards -> {}", a.dirs.len(), a.out.display())),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if cli.command.json() {
                println!("{}", e.to_json());
            }
            eprintln!("trimer: error: {e}");
            ExitCode::from(e.class().exit_code())
        }
    }
}
