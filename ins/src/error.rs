//! The error type of `orient-ins`: one public enum, [`InsError`], returned by every public
//! function of the crate (docs/architecture.md, "Errors").
//!
//! A module with a family of failures of its own keeps them in a detail enum next to its code
//! ([`AlignmentError`], [`KalmanError`], [`IntegrationError`], [`CrsError`],
//! [`SamplingError`]); each is attached here by one `#[from]` variant that is
//! `#[error(transparent)]`, so the message (and its source chain) is the detail's, unchanged.
//! Callers match the crate variant, then the detail:
//!
//! ```
//! use orient_ins::{sampling::SamplingError, GpsTime, InsError, Trajectory};
//!
//! let empty = Trajectory::new(orient_ins::Ellipsoid::WGS84, Vec::new(), 1.0).unwrap();
//! match empty.sample_at(GpsTime(10.0)) {
//!     Err(InsError::Sampling(SamplingError::OutsideTrajectory { time, .. })) => {
//!         assert_eq!(time, GpsTime(10.0))
//!     }
//!     other => panic!("{other:?}"),
//! }
//! ```

use crate::time::GpsTime;
use thiserror::Error;

/// Why a computation of the navigation core failed: the detail enum of the module that
/// refused, with the values, limits, indices and times involved.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum InsError {
    /// Stationary coarse alignment or heading from velocity ([`crate::alignment`]).
    #[error(transparent)]
    Alignment(#[from] AlignmentError),
    /// A generic Kalman filter or RTS step ([`crate::kalman`], [`crate::smoother`]).
    #[error(transparent)]
    Kalman(#[from] KalmanError),
    /// The GNSS/INS forward filter's input or run ([`crate::integration`]).
    #[error(transparent)]
    Integration(#[from] IntegrationError),
    /// A CRS name or user coordinate ([`crate::crs`]).
    #[error(transparent)]
    Crs(#[from] CrsError),
    /// A trajectory's samples or a time to sample it at ([`crate::sampling`]).
    #[error(transparent)]
    Sampling(#[from] SamplingError),
}

/// Why an alignment is not possible (the detail of [`InsError::Alignment`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AlignmentError {
    #[error("no IMU increments to average")]
    NoData,
    /// The mean specific force `|f^b|` (m/s², the field) is more than 5 % from normal gravity.
    #[error("the mean specific force ({0:.3} m/s²) is far from gravity: the IMU is not at rest")]
    NotStationary(f64),
    /// The latitude (degrees, the field) is beyond ±89°.
    #[error("the Earth rate is nearly vertical here (latitude {0:.2}°): no gyrocompassing")]
    NearPole(f64),
    /// The horizontal speed (m/s) is below the caller's minimum (m/s).
    #[error("speed {speed:.2} m/s is below {min:.2} m/s: no heading from the velocity")]
    TooSlow { speed: f64, min: f64 },
    /// In-motion alignment: no two GNSS fixes `baseline` s apart (the field, s) show a speed of
    /// at least `min` m/s within the IMU data.
    #[error(
        "no GNSS fixes {baseline:.1} s apart show a speed of {min:.2} m/s or more within the IMU \
         data: no heading from the GNSS course"
    )]
    NoMotion { baseline: f64, min: f64 },
}

/// Why a filter step could not be done (the detail of [`InsError::Kalman`]). Shapes are
/// `(rows, columns)`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KalmanError {
    /// [`KalmanFilter::new`]: the covariance `P` is not `n × n` for a state `x` of `n`.
    #[error("dimension mismatch: state {state} but covariance {rows}×{cols}")]
    CovarianceDimension {
        state: usize,
        rows: usize,
        cols: usize,
    },
    /// [`KalmanFilter::predict`]: `Φ` or `Q` is not `n × n`.
    #[error("dimension mismatch: Φ {phi:?} and Q {q:?} for a state of {state}")]
    PredictDimension {
        phi: (usize, usize),
        q: (usize, usize),
        state: usize,
    },
    /// [`KalmanFilter::update`]: `H` is not `m × n` or `R` not `m × m` for `z` of `m`.
    #[error("dimension mismatch: z {z}, H {h:?}, R {r:?} for a state of {state}")]
    UpdateDimension {
        z: usize,
        h: (usize, usize),
        r: (usize, usize),
        state: usize,
    },
    #[error("the innovation covariance is singular")]
    SingularInnovation,
}

/// Why the filter cannot run (the detail of [`InsError::Integration`]). Times in s, indices
/// 0-based into the slices given to [`run_forward`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrationError {
    /// Fewer than two IMU increments (the field: how many).
    #[error("need at least two IMU increments, got {0}")]
    TooFewIncrements(usize),
    #[error("IMU increment {index} (t = {time:.6} s) does not advance time")]
    ImuTimeNotIncreasing { index: usize, time: GpsTime },
    #[error("measurement {index} (t = {time:.6} s) is earlier than the one before it")]
    MeasurementsNotSorted { index: usize, time: GpsTime },
    #[error("measurement {index} (t = {time:.6} s) has σ {sigma} ≤ 0 or not finite")]
    BadSigma {
        index: usize,
        time: GpsTime,
        sigma: f64,
    },
    #[error("the initial state is at t = {state:.6} s but the IMU data start at {imu:.6} s")]
    InitialTime { state: GpsTime, imu: GpsTime },
    #[error("non-finite value in {0}")]
    NotFinite(NotFiniteValue),
    /// [`crate::smoother::smooth`] on a pass run without
    /// [`IntegrationOptions::keep_for_smoother`](crate::integration::IntegrationOptions).
    #[error("the forward pass kept no transitions for the smoother (keep_for_smoother was off)")]
    NotKeptForSmoother,
    /// A Kalman step of the filter failed.
    #[error("filter: {0}")]
    Kalman(#[from] KalmanError),
}

/// Which value of [`IntegrationError::NotFinite`] is NaN or infinite.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum NotFiniteValue {
    /// An IMU increment's `dt`, `dtheta` or `dvel` (its index and time, s).
    #[error("IMU increment {index} (t = {time:.6} s)")]
    ImuIncrement { index: usize, time: GpsTime },
    /// The time of a measurement (its index).
    #[error("the time of measurement {index}")]
    MeasurementTime { index: usize },
    /// The error-state correction of an update at `time` (s).
    #[error("the correction at t = {time:.6} s")]
    Correction { time: GpsTime },
}

/// Why a CRS name or a coordinate cannot be converted (the detail of [`InsError::Crs`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CrsError {
    #[error("unknown coordinate system `{name}`: known are enu, geodetic, ecef, utm:ZONE[N|S] (e.g. utm:17N)")]
    UnknownName { name: String },
    #[error("UTM zone `{zone}` in `{name}`: the zone must be an integer 1–60 followed by N or S (e.g. utm:17N)")]
    BadZone { name: String, zone: String },
    #[error("coordinate {index} ({what}) is not finite: {value}")]
    NotFinite {
        index: usize,
        what: &'static str,
        value: f64,
    },
    #[error("latitude {lat_deg}° is outside [−90°, 90°]")]
    LatitudeOutOfRange { lat_deg: f64 },
    #[error("longitude {lon_deg}° is outside [−180°, 360°]")]
    LongitudeOutOfRange { lon_deg: f64 },
    #[error(
        "UTM easting {easting} m is more than {max} m from the zone's central meridian (500 000 m)"
    )]
    EastingOutOfRange { easting: f64, max: f64 },
}

/// Why a trajectory cannot be sampled at a time (the detail of [`InsError::Sampling`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SamplingError {
    #[error("time {time:.6} s is outside the trajectory [{start:.6}, {end:.6}] s")]
    OutsideTrajectory {
        time: GpsTime,
        start: GpsTime,
        end: GpsTime,
    },
    #[error("time {time:.6} s falls in a gap of {gap:.3} s (the largest allowed is {max:.3} s)")]
    Gap { time: GpsTime, gap: f64, max: f64 },
    #[error("the trajectory's samples are not in increasing time at sample {index}")]
    NotIncreasing { index: usize },
}
