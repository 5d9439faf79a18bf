//! An IMU + GNSS data set with its truth and the filter start that goes with it: what a
//! simulation produces (`orient_testranges::ins_simulation`) and what
//! `orient_io::ins_data_set` writes as KF-GINS files for `orient ins`.

use nalgebra::Vector3;

use crate::integration::{InitialState, IntegrationError, IntegrationOptions, SensorEstimate};
use crate::sensors::{GnssFix, ImuGrade};
use crate::{ImuIncrement, InsError, NavState, ARCSEC};

/// A data set: increments (the first only holds the start time), fixes, the true trajectory at
/// the IMU epochs, and the filter's settings and initial state.
#[derive(Debug, Clone)]
pub struct InsDataSet {
    pub imu: Vec<ImuIncrement>,
    pub gnss: Vec<GnssFix>,
    /// The true state at every IMU epoch (`truth[k]` at `imu[k].time`).
    pub truth: Vec<NavState>,
    /// IMU rate (Hz).
    pub imu_rate_hz: f64,
    /// The filter settings of the IMU grade ([`IntegrationOptions::for_grade`]).
    pub options: IntegrationOptions,
    /// The filter start at the first written IMU epoch (`truth[1]`).
    pub initial: InitialState,
}

/// σ of the initial state a good in-air initialisation gives: position (m), velocity (m/s),
/// attitude about N, E, D (arcseconds).
pub const INITIAL_SIGMA_POS_M: f64 = 0.05;
pub const INITIAL_SIGMA_VEL_M_PER_S: f64 = 0.01;
pub const INITIAL_SIGMA_ATT_ARCSEC: [f64; 3] = [30.0, 30.0, 90.0];

impl InsDataSet {
    /// The data set of a simulation: the filter starts from the truth at the first written IMU
    /// epoch (`truth[1]`) with the σ of [`INITIAL_SIGMA_POS_M`] …, zero sensor estimates, the
    /// grade's noise and the antenna lever arm `lever_arm_in_body` (m, forward-right-down).
    /// Fewer than two IMU epochs or truth states is an error.
    pub fn from_truth(
        imu: Vec<ImuIncrement>,
        gnss: Vec<GnssFix>,
        truth: Vec<NavState>,
        imu_rate_hz: f64,
        grade: &ImuGrade,
        lever_arm_in_body: Vector3<f64>,
    ) -> Result<Self, InsError> {
        if imu.len() < 2 || truth.len() < 2 {
            return Err(InsError::from(IntegrationError::TooFewIncrements(
                imu.len().min(truth.len()),
            )));
        }
        let [a, b, c] = INITIAL_SIGMA_ATT_ARCSEC;
        let initial = InitialState {
            state: truth[1],
            sigma_pos_ned: Vector3::repeat(INITIAL_SIGMA_POS_M),
            sigma_vel_ned: Vector3::repeat(INITIAL_SIGMA_VEL_M_PER_S),
            sigma_att_ned: Vector3::new(a, b, c) / ARCSEC,
            sensors: SensorEstimate::zero(lever_arm_in_body),
        };
        Ok(Self {
            imu,
            gnss,
            truth,
            imu_rate_hz,
            options: IntegrationOptions::for_grade(grade, lever_arm_in_body),
            initial,
        })
    }
}
