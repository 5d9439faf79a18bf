//! Simulated IMU + GNSS data sets with their truth, as `orient simulate` writes them: a flight
//! or drive plan ([`orient_ins::trajectory::Plan`]) → the truth and the increments that
//! reproduce it → IMU errors of a grade → 1 Hz GNSS antenna fixes (σ 2/2/3 cm, a lever arm,
//! optional outages) → an [`InsDataSet`] with the filter start from the truth. Seeded.

use nalgebra::Vector3;
use orient_ins::data_set::InsDataSet;
use orient_ins::progress::{ignore_progress, ProgressFn, StepCounter};
use orient_ins::sensors::{corrupt_imu, simulate_gnss, GnssSpec, ImuGrade};
use orient_ins::trajectory::{simulate_consistent, Plan};
use orient_ins::InsError;
use orient_ins::{Ellipsoid, Geodetic};

use crate::aims::{AimsMission, AimsSpec};

/// The kind of motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanKind {
    /// Lines, 180° turns, climbs at 70–75 m/s from 40° N, 83° W, 300 m
    /// ([`Plan::airborne_block`]).
    Airborne,
    /// A mobile-mapping van from 30.5° N, 114.4° E, 20 m: straights, 90° curves, 20 s stops,
    /// no banking ([`Plan::land_van`]).
    Land,
}

/// What to simulate. The defaults are those of `orient simulate`.
#[derive(Debug, Clone, PartialEq)]
pub struct InsSimulationSpec {
    pub plan: PlanKind,
    /// Length (minutes).
    pub minutes: f64,
    pub grade: ImuGrade,
    /// IMU rate (Hz).
    pub imu_rate_hz: f64,
    /// Seed of the IMU errors (the GNSS noise uses `seed + 1`).
    pub seed: u64,
    /// GNSS outages `[start, end)` (s from the start).
    pub gnss_outages: Vec<(f64, f64)>,
}

impl Default for InsSimulationSpec {
    fn default() -> Self {
        Self {
            plan: PlanKind::Airborne,
            minutes: 10.0,
            grade: ImuGrade::NAVIGATION,
            imu_rate_hz: 200.0,
            seed: 1,
            gnss_outages: Vec::new(),
        }
    }
}

/// The GNSS antenna of the simulated data sets: σ north, east, down (m).
pub const GNSS_SIGMA_NED_M: [f64; 3] = [0.02, 0.02, 0.03];
/// The GNSS antenna lever arm of the simulated data sets (m, forward-right-down).
pub const GNSS_LEVER_ARM_IN_BODY_M: [f64; 3] = [0.136, -0.301, -0.184];

/// A simulated data set and what its summary names.
#[derive(Debug, Clone)]
pub struct SimulatedIns {
    pub data: InsDataSet,
    /// The plan's length (s).
    pub duration_s: f64,
    /// Whether the plan flies coordinated turns (airborne) or drives (land vehicle).
    pub airborne: bool,
}

/// Simulates the data set of `spec` on WGS84.
pub fn simulate_ins(spec: &InsSimulationSpec) -> Result<SimulatedIns, InsError> {
    simulate_ins_with_progress(spec, &mut ignore_progress)
}

/// [`simulate_ins`], reporting the task `"simulating"` to `progress`: 0 to 4 stages done
/// (trajectory and exact increments, IMU errors, GNSS fixes, data set).
pub fn simulate_ins_with_progress(
    spec: &InsSimulationSpec,
    progress: &mut ProgressFn<'_>,
) -> Result<SimulatedIns, InsError> {
    let mut report = StepCounter::new("simulating", 4, "stages", progress);
    report.step();
    let e = Ellipsoid::WGS84;
    let plan = match spec.plan {
        PlanKind::Airborne => Plan::airborne_block(
            Geodetic::from_degrees(40.0, -83.0, 300.0),
            0.3,
            spec.minutes,
        ),
        PlanKind::Land => {
            Plan::land_van(Geodetic::from_degrees(30.5, 114.4, 20.0), 0.3, spec.minutes)
        }
    };
    let sim = simulate_consistent(&e, &plan, spec.imu_rate_hz);
    report.step();
    let (imu, _) = corrupt_imu(&sim.increments, &spec.grade, spec.seed);
    report.step();
    let gnss_spec = GnssSpec {
        interval: 1.0,
        sigma_ned: GNSS_SIGMA_NED_M,
        lever_arm_in_body: Vector3::from(GNSS_LEVER_ARM_IN_BODY_M),
        outages: spec.gnss_outages.clone(),
    };
    let gnss = simulate_gnss(&e, &sim.states, &gnss_spec, spec.seed.wrapping_add(1));
    report.step();
    let data = InsDataSet::from_truth(
        imu,
        gnss,
        sim.states,
        spec.imu_rate_hz,
        &spec.grade,
        gnss_spec.lever_arm_in_body,
    )?;
    report.step();
    Ok(SimulatedIns {
        data,
        duration_s: plan.duration(),
        airborne: plan.coordinated_turns,
    })
}

/// The INS data set of an AIMS mission simulated with `spec` (its IMU, GNSS, truth, rate,
/// grade and antenna lever arm).
pub fn aims_ins_data_set(mission: &AimsMission, spec: &AimsSpec) -> Result<InsDataSet, InsError> {
    InsDataSet::from_truth(
        mission.imu.clone(),
        mission.gnss.clone(),
        mission.truth.clone(),
        spec.imu_rate,
        &spec.imu_grade,
        spec.lever_arm_in_body,
    )
}
