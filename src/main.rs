//! `orient` — the command-line program. Parse → load (orient-io) → build → solve (orient-ba)
//! → report. Nothing numerical lives here.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use orient_ba::models::bal::BalProblem;
use orient_ba::{IterationSummary, LinearSolverType, Options, Summary};
use orient_ins::processing::ProcessingOptions;
use orient_io::ins_processing::InsPaths;
use orient_testranges::ins_simulation::InsSimulationSpec;

mod adjust;
mod calibrate;
mod demo;
mod detect;
mod georef;
mod gnss_ins_args;
mod ins;
mod outage_arg;
mod outcome;
mod output_args;
mod progress;
mod simulate;

#[derive(Parser)]
#[command(
    name = "orient",
    version,
    about = "Photogrammetric bundle adjustment with integrated GPS/INS",
    long_about = "Photogrammetric bundle adjustment with integrated GPS/INS.\n\n\
                  Conventions (frames, boresight and ω φ κ angles, mounting matrices, pixel \
                  origin, camera model, time offset sign, SBET/SMRMSG/EOP/KF-GINS fields, \
                  units): docs/conventions.md\n\n\
                  stdout carries only results (the report, or exactly one JSON document with \
                  --json); messages and progress go to stderr. Progress of long work: a bar \
                  on a terminal, otherwise lines `COMMAND: TASK P % (DONE of TOTAL UNIT)` at \
                  every 10 % (a solver: `COMMAND: iteration K, cost C` every 2 s); \
                  ORIENT_PROGRESS=lines forces the lines, ORIENT_PROGRESS=off (or -q) turns \
                  progress off (docs/progress.md)."
)]
struct Cli {
    /// No progress and no messages on stderr, only errors (exit code and stdout unchanged).
    #[arg(short, long, global = true)]
    quiet: bool,
    /// More messages on stderr: -v debug (e.g. the time of each task), -vv trace.
    #[arg(short, long, global = true, action = clap::ArgAction::Count, conflicts_with = "quiet")]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve the embedded synthetic problem (made by orient-testranges) and print the summary.
    /// The main job on embedded simulated data: a boresight calibration flight (LN-100-class
    /// IMU + GNSS through the filter and smoother, ISO with ≤ 10 tie points per image and 2
    /// GCPs: truth beside estimate with σ for IO, boresight, offset, time offset), then the
    /// seed's AIMS survey block: check points by direct georeferencing with the nominal and the
    /// recalibrated system, by ISO, and by a classical AT with 8 GCPs.
    Demo {
        /// Worker threads (0 = all cores). Results do not depend on it.
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Print one JSON object instead of the report.
        #[arg(long)]
        json: bool,
    },
    /// Print the schema of the `--json` documents of every command: each key with its unit
    /// and frame (docs/json-schema.md).
    Schema,
    /// Solve the embedded synthetic BAL-style scene (orient-testranges) and print the solver
    /// summary (the engine alone, Snavely cameras).
    DemoBal {
        #[command(flatten)]
        solver: SolverArgs,
    },
    /// Adjust a photogrammetric project — a DBAT script (`.xml`; initial values by resection
    /// and intersection, or with GNSS/INS input `--sbet … --exposures …` / `--eop … --angles …`
    /// by direct georeferencing, the GPS/INS orientations weighted in the adjustment with the
    /// boresight, offset and time offset estimated) or a PhotoModeler text export (with
    /// `--control`; its orientation as initial values, camera fixed) — and print the report.
    Adjust(Box<adjust::AdjustArgs>),
    /// Process IMU + GNSS data with the GNSS/INS filter (and RTS smoother): a KF-GINS YAML
    /// configuration (initial state and σ, IMU noise, lever arm, time window; relative paths
    /// from the configuration's folder) → `navresult.nav` (KF-GINS navigation result),
    /// `sbet.out`, `smrmsg.out` in the output folder, and a summary.
    Ins {
        /// The KF-GINS configuration (`.yaml`; keys and units: docs/conventions.md §KF-GINS).
        #[arg(long, value_name = "FILE")]
        config: PathBuf,
        /// IMU file instead of the configuration's `imupath` (increments in the body frame:
        /// docs/conventions.md §KF-GINS).
        #[arg(long, value_name = "FILE")]
        imu: Option<PathBuf>,
        /// GNSS file instead of the configuration's `gnsspath` (antenna positions:
        /// docs/conventions.md §KF-GINS).
        #[arg(long, value_name = "FILE")]
        gnss: Option<PathBuf>,
        /// Run the RTS smoother after the forward filter and write the smoothed trajectory.
        #[arg(long)]
        smooth: bool,
        /// Error state: `aims` (seed: navigation, accelerometer bias and scale, gyro drift,
        /// gravity disturbance — 21), `kf-gins` (biases and scale factors — 21), `full` (27,
        /// with gyro scale, gravity and lever arm).
        #[arg(long, value_enum, default_value_t = ins::States::Aims)]
        states: ins::States,
        /// Automatic zero-velocity updates whenever the IMU stands still (1 s of quiet
        /// specific force and rate, no horizontal acceleration, speed below 0.5 m/s; σ 2 mm/s).
        #[arg(long)]
        zupt: bool,
        /// Non-holonomic constraints of a wheeled vehicle: no lateral or vertical velocity in
        /// the body frame (σ 0.1 m/s each, every propagation step while moving faster than
        /// 0.1 m/s; the body axes must be the vehicle's: docs/conventions.md §KF-GINS).
        #[arg(long)]
        nhc: bool,
        /// In-motion alignment: start once the GNSS fixes show ≥ 0.2 m/s, with the heading
        /// from the GNSS course, roll and pitch by levelling against the GNSS acceleration —
        /// the configuration's initial state (its heading above all) is not used.
        #[arg(long)]
        align_in_motion: bool,
        /// Only diagnose the data, no filter: the IMU–GNSS time offset (GNSS course changes
        /// against the z gyro) and the yaw of the IMU axes against the vehicle's (climb
        /// against accelerometer tilt), each with σ (docs/conventions.md §KF-GINS).
        #[arg(long)]
        diagnose: bool,
        /// Output folder instead of the configuration's `outputpath` (`sbet.out`,
        /// `smrmsg.out` as written: docs/conventions.md §SBET, §SMRMSG).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Write an epoch every this many seconds (0: every IMU epoch).
        #[arg(long, default_value_t = ProcessingOptions::default().output_interval_s,
              value_parser = ins::output_interval)]
        output_interval: f64,
        /// GPS week written in the navigation result's first column (docs/conventions.md §Time).
        #[arg(long, default_value_t = 0)]
        week: u32,
        /// χ² probability of the GNSS gate, in (0, 1), instead of the configuration's
        /// `gateprobability` (default 0.999; the re-acquisition after refusals:
        /// docs/conventions.md §KF-GINS).
        #[arg(long, value_name = "P", value_parser = ins::gate_probability)]
        gate: Option<f64>,
        /// Withhold the GNSS measurements in `START:END`, seconds from the first IMU epoch
        /// processed (repeatable), and report the solution's antenna error at the withheld
        /// fixes, forward and (with `--smooth`) smoothed.
        #[arg(long = "gnss-outage", value_name = "START:END", value_parser = outage_arg::outage)]
        gnss_outages: Vec<(f64, f64)>,
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
        /// Write a self-contained HTML report (inline SVG figures: trajectory, σ over time,
        /// GNSS outages, sensor estimates; docs/outputs.md).
        #[arg(long, value_name = "FILE")]
        html: Option<PathBuf>,
    },
    /// Simulate an airborne or land-vehicle IMU + GNSS data set with its truth, in the KF-GINS text formats:
    /// `imu.txt` (increments with the errors of the IMU grade), `gnss.txt` (1 Hz antenna fixes,
    /// σ 2 cm, lever arm), `truth.nav` (the true trajectory at the IMU rate), `config.yaml`
    /// (a KF-GINS configuration for `orient ins`: initial state from the truth, the grade's noise).
    Simulate {
        /// Output folder (created if needed). An existing folder that is not empty is refused
        /// unless `--force`; the files are written into a staging folder beside it and moved in
        /// when all are written.
        #[arg(long)]
        out: PathBuf,
        /// Write into a non-empty `--out` folder, replacing files of the same name.
        #[arg(long)]
        force: bool,
        /// `airborne`: lines, 180° turns, climbs at 70–75 m/s; `land`: a mobile-mapping van
        /// (straights, 90° curves, 20 s stops, no banking); `aims`: the AIMS photogrammetric
        /// mission of orient-testranges (default spec, `--seed`; `--minutes`, `--grade`,
        /// `--rate`, `--gnss-outage` do not apply) with the INS data set, a DBAT project
        /// (`project.xml`, nominal camera, ≤ 10 tie points per image, 2 GCPs, check points),
        /// `exposures.txt`, `eop_rph.csv`, `dem.asc` and `truth.json`.
        #[arg(long, value_enum, default_value_t = simulate::PlanArg::Airborne)]
        plan: simulate::PlanArg,
        /// Length in minutes.
        #[arg(long, default_value_t = InsSimulationSpec::default().minutes,
              value_parser = simulate::minutes)]
        minutes: f64,
        /// IMU grade.
        #[arg(long, value_enum, default_value_t = simulate::GradeArg::Navigation)]
        grade: simulate::GradeArg,
        /// IMU rate (Hz).
        #[arg(long, default_value_t = InsSimulationSpec::default().imu_rate_hz,
              value_parser = simulate::rate)]
        rate: f64,
        /// Seed of the sensor errors.
        #[arg(long, default_value_t = InsSimulationSpec::default().seed)]
        seed: u64,
        /// GNSS outage `START:END` in seconds from the start (repeatable).
        #[arg(long = "gnss-outage", value_name = "START:END", value_parser = outage_arg::outage)]
        gnss_outages: Vec<(f64, f64)>,
    },
    /// Direct georeferencing (seed eq. 7) of a project's image points from GPS/INS
    /// orientations (`--sbet` + `--exposures`, or `--eop` + `--angles`) and a system
    /// calibration (`--calibration`: the `adjustment.json` of `orient adjust --out DIR`):
    /// multi-ray intersection for points seen in ≥ 2 images, monoplotting onto `--height` or `--dem`
    /// (ESRI ASCII grid) otherwise (or for every observation with `--monoplot`); ground
    /// coordinates with propagated σ, errors against σ for the check and control points.
    Georef(georef::GeorefArgs),
    /// Calibrate a camera from images of a target range: detect and identify the targets
    /// (coded ones by their code, plain ones by projection after a resection), self-calibrate
    /// (c, xp, yp, K1-K3, P1, P2; B1, B2 with --affinity), correct the perspective eccentricity,
    /// and print the report; optionally export an OpenCV YAML calibration.
    Calibrate(calibrate::CalibrateArgs),
    /// Detect the targets of a design in images and write them per image as CSV (id, centre
    /// in px with integers at pixel centres, σ, shape figures), with --overlay also as PNG.
    Detect(detect::DetectArgs),
    /// Solve a BAL ("Bundle Adjustment in the Large") problem with the Snavely camera model.
    Bal {
        /// The BAL text file.
        file: PathBuf,
        #[command(flatten)]
        solver: SolverArgs,
        /// Write the adjusted problem to this BAL file (only after a convergence, unless
        /// --write-anyway).
        #[arg(long, value_name = "FILE")]
        output: Option<PathBuf>,
        /// Write --output even when the solve ends in NO_CONVERGENCE or FAILURE (the exit
        /// code is still 3 or 4: docs/exit-codes.md).
        #[arg(long)]
        write_anyway: bool,
    },
}

#[derive(Args, Clone)]
struct SolverArgs {
    /// Worker threads (0 = all cores). Results do not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Solver of the reduced camera system.
    #[arg(long, value_enum, default_value_t = LinearSolverArg::Auto)]
    linear_solver: LinearSolverArg,
    /// Stop when |Δcost| ≤ tol · cost.
    #[arg(long, default_value_t = Options::default().function_tolerance)]
    function_tolerance: f64,
    /// Stop when max |x − (x ⊞ −g)| ≤ tol.
    #[arg(long, default_value_t = Options::default().gradient_tolerance)]
    gradient_tolerance: f64,
    /// Stop when |Δx| ≤ tol · (|x| + tol).
    #[arg(long, default_value_t = Options::default().parameter_tolerance)]
    parameter_tolerance: f64,
    /// Most iterations (accepted and rejected steps).
    #[arg(long, default_value_t = BAL_MAX_ITERATIONS)]
    max_iterations: usize,
    /// Print one JSON object instead of the iteration log and report.
    #[arg(long)]
    json: bool,
}

/// The iteration limit of `orient bal` and `orient demo-bal` (BAL problems from far-off starts
/// need more than `Options::default()`'s 50).
const BAL_MAX_ITERATIONS: usize = 100;

/// `--linear-solver`: [`LinearSolverType`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum LinearSolverArg {
    Auto,
    DenseSchur,
    SparseSchur,
}

impl From<LinearSolverArg> for LinearSolverType {
    fn from(a: LinearSolverArg) -> Self {
        match a {
            LinearSolverArg::Auto => LinearSolverType::Auto,
            LinearSolverArg::DenseSchur => LinearSolverType::DenseSchur,
            LinearSolverArg::SparseSchur => LinearSolverType::SparseSchur,
        }
    }
}

impl SolverArgs {
    fn options(&self) -> Result<Options> {
        let options = Options {
            num_threads: self.threads,
            linear_solver: self.linear_solver.into(),
            function_tolerance: self.function_tolerance,
            gradient_tolerance: self.gradient_tolerance,
            parameter_tolerance: self.parameter_tolerance,
            max_num_iterations: self.max_iterations,
            ..Options::default()
        };
        options.validate()?;
        Ok(options)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    progress::init(cli.quiet, cli.verbose);
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            outcome::exit_code(&e)
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    let start = Instant::now();
    match cli.command {
        Command::Schema => print!("{}", include_str!("../docs/json-schema.md")),
        Command::Demo { threads, json } => demo::run(threads, json)?,
        Command::DemoBal { solver } => {
            let scene = orient_testranges::bal_scene::BalSceneSpec::default().generate();
            if !solver.json {
                println!(
                    "orient demo: synthetic BAL-style scene from orient-testranges \
                     ({} cameras, {} points, {} observations, seed {}), cameras and points \
                     perturbed from the truth",
                    scene.problem.cameras.len(),
                    scene.problem.points.len(),
                    scene.problem.observations.len(),
                    scene.seed
                );
            }
            let mut problem = scene.problem.clone();
            let summary = solve_bal("demo-bal", &mut problem, &solver, start)?;
            if !solver.json {
                let rms = (2.0 * summary.final_cost / summary.num_residuals as f64).sqrt();
                println!(
                    "image residual RMS {rms:.4} px (simulated noise σ = {} px)",
                    scene.noise_px
                );
            }
            if let Some(u) = outcome::unusable(&summary.termination, false) {
                return Err(u.into());
            }
        }
        Command::Adjust(args) => adjust::run(&args, start)?,
        Command::Ins {
            config,
            imu,
            gnss,
            out,
            json,
            diagnose: true,
            ..
        } => ins::diagnose(
            &InsPaths {
                config,
                imu,
                gnss,
                out,
            },
            json,
        )?,
        Command::Ins {
            config,
            imu,
            gnss,
            smooth,
            states,
            zupt,
            nhc,
            align_in_motion,
            out,
            output_interval,
            week,
            gate,
            gnss_outages,
            json,
            html,
            ..
        } => ins::run(
            &InsPaths {
                config,
                imu,
                gnss,
                out,
            },
            &ProcessingOptions {
                selection: states.into(),
                smooth,
                zupt,
                nhc,
                output_interval_s: output_interval,
                gnss_outages,
            },
            week,
            gate,
            align_in_motion,
            json,
            html.as_deref(),
        )?,
        Command::Simulate {
            out,
            force,
            plan,
            minutes,
            grade,
            rate,
            seed,
            gnss_outages,
        } => simulate::run(
            &out,
            force,
            plan,
            grade,
            InsSimulationSpec {
                minutes,
                imu_rate_hz: rate,
                seed,
                gnss_outages,
                ..InsSimulationSpec::default()
            },
        )?,
        Command::Georef(args) => georef::run(&args)?,
        Command::Calibrate(args) => calibrate::run_args(&args, start)?,
        Command::Detect(args) => detect::run(&args)?,
        Command::Bal {
            file,
            solver,
            output,
            write_anyway,
        } => {
            let mut problem = orient_io::bal::read_bal(&file)?;
            let summary = solve_bal("bal", &mut problem, &solver, start)?;
            let unusable = outcome::unusable(&summary.termination, write_anyway);
            if let Some(out) = output.filter(|_| unusable.is_none() || write_anyway) {
                orient_io::bal::write_bal(&out, &problem)
                    .with_context(|| format!("writing {}", out.display()))?;
                if !solver.json {
                    println!("adjusted problem written to {}", out.display());
                }
            }
            if let Some(u) = unusable {
                return Err(u.into());
            }
        }
    }
    Ok(())
}

/// Builds, solves and reports a BAL problem; `problem` receives the estimates. With `--json`
/// the iterations are shown as progress of `command` on stderr.
fn solve_bal(
    command: &'static str,
    problem: &mut BalProblem,
    args: &SolverArgs,
    start: Instant,
) -> Result<Summary> {
    let options = args.options()?;
    let (mut ls, blocks) = problem.build_problem()?;
    let behind = problem.num_behind_camera();
    let json = args.json;
    let mut reporter = progress::Reporter::new(command);
    let mut print = |it: &IterationSummary| {
        if json {
            reporter.iteration(it);
        } else {
            if it.iteration == 0 {
                println!("{}", Summary::iteration_header());
            }
            println!("{}", Summary::iteration_line(it));
            let _ = std::io::stdout().flush();
        }
    };
    let solve_start = Instant::now();
    let summary = orient_ba::solve_with_callback(&mut ls, &options, &mut print)?;
    let solve_seconds = solve_start.elapsed().as_secs_f64();
    problem.update_from(&ls, &blocks);
    if json {
        let document = orient_io::bal_document::BalDocument::new(
            problem,
            &summary,
            behind,
            start.elapsed().as_secs_f64(),
            solve_seconds,
        );
        println!("{}", serde_json::to_string(&document)?);
    } else {
        println!();
        println!(
            "{} cameras, {} points, {} observations ({} with the point behind the camera: \
             residual zeroed)",
            problem.cameras.len(),
            problem.points.len(),
            problem.observations.len(),
            behind
        );
        print!("{}", summary.full_report());
        println!("{}", summary.brief_report());
        println!("wall time {:.3} s", start.elapsed().as_secs_f64());
    }
    Ok(summary)
}
