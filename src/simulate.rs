//! `orient simulate`: plan → truth → IMU increments with sensor errors → GNSS fixes → files
//! (`orient_testranges::ins_simulation` simulates, `orient_io::ins_data_set` writes);
//! `--plan aims`: the AIMS mission of `orient_testranges` as a complete user data set
//! ([`aims`]).

use std::path::Path;

use anyhow::{Context, Result};
use clap::ValueEnum;
use orient_ins::sensors::ImuGrade;
use orient_ins::Progress;
use orient_io::ins_data_set::write_ins_data_set_with_progress;
use orient_io::output_folder::OutputFolder;
use orient_testranges::ins_simulation::{simulate_ins_with_progress, InsSimulationSpec, PlanKind};

use crate::progress::Reporter;

mod aims;

/// `--plan`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlanArg {
    Airborne,
    Land,
    Aims,
}

/// `--grade`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GradeArg {
    Navigation,
    Tactical,
    Mems,
}

impl GradeArg {
    fn grade(self) -> ImuGrade {
        match self {
            GradeArg::Navigation => ImuGrade::NAVIGATION,
            GradeArg::Tactical => ImuGrade::TACTICAL,
            GradeArg::Mems => ImuGrade::MEMS,
        }
    }

    fn name(self) -> &'static str {
        match self {
            GradeArg::Navigation => "navigation",
            GradeArg::Tactical => "tactical",
            GradeArg::Mems => "mems",
        }
    }
}

/// `--minutes` in (0, 1440].
pub fn minutes(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(m) if m > 0.0 && m <= 24.0 * 60.0 => Ok(m),
        _ => Err(format!("must lie in (0, 1440], got {text}")),
    }
}

/// `--rate` in [1, 2000] Hz.
pub fn rate(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(r) if (1.0..=2000.0).contains(&r) => Ok(r),
        _ => Err(format!("must lie in [1, 2000] Hz, got {text}")),
    }
}

/// Simulates `spec` (`plan` aims: the AIMS mission of `spec.seed`) and writes it into `out`
/// (refused if `out` is a non-empty folder and not `force`; see `orient_io::output_folder`).
pub fn run(
    out: &Path,
    force: bool,
    plan: PlanArg,
    grade: GradeArg,
    spec: InsSimulationSpec,
) -> Result<()> {
    let folder = OutputFolder::create(out, force)
        .context("orient simulate writes into a new or empty folder (--force overwrites)")?;
    let plan = match plan {
        PlanArg::Aims => return aims::run(folder, spec.seed),
        PlanArg::Airborne => PlanKind::Airborne,
        PlanArg::Land => PlanKind::Land,
    };
    let spec = InsSimulationSpec {
        plan,
        grade: grade.grade(),
        ..spec
    };
    let mut reporter = Reporter::new("simulate");
    let mut progress = |p: Progress<'_>| reporter.task(p);
    let sim = simulate_ins_with_progress(&spec, &mut progress).context("the simulation")?;
    write_ins_data_set_with_progress(folder.path(), &sim.data, &mut progress)?;
    folder.commit()?;
    drop(reporter);
    println!(
        "simulated {:.0} s of {} motion at {} Hz ({} IMU, seed {}): {} IMU \
         increments, {} GNSS fixes (σ 2/2/3 cm, lever arm 0.136/−0.301/−0.184 m), truth, \
         config.yaml → {}",
        sim.duration_s,
        if sim.airborne {
            "airborne"
        } else {
            "land-vehicle"
        },
        spec.imu_rate_hz,
        grade.name(),
        spec.seed,
        sim.data.imu.len() - 1,
        sim.data.gnss.len(),
        out.display()
    );
    Ok(())
}
