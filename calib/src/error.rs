//! The error type of `orient-calib`: one public enum, [`CalibError`], returned by every public
//! function of the crate (docs/architecture.md, "Errors").
//!
//! The workflows with a family of failures of their own keep them in a detail enum next to
//! their code ([`ImageCalibrationError`], [`ConversionError`]), attached here by one `#[from]`
//! variant that is `#[error(transparent)]` (the message is the detail's, unchanged); the
//! failures of the other modules (resection, intersection, bootstrap, check points, target
//! images, DG) and the shared invalid option are variants of [`CalibError`] itself.

use orient_ba::BaError;
use thiserror::Error;

/// Smallest accepted side of the refit grid of `crate::model_conversion` (the bound of
/// [`ConversionError::GridTooSmall`]).
pub const MIN_GRID: usize = 5;

/// Why a computation of `orient-calib` failed.
///
/// Angles in the variants are in degrees (they are read by people); residuals of a resection
/// are the tangent-plane angular residuals of [`crate::resect`], in radians.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CalibError {
    // Workflows with a detail enum of their own.
    /// A calibration from target images ([`crate::image_calibration`]).
    #[error(transparent)]
    ImageCalibration(#[from] ImageCalibrationError),
    /// A conversion between camera models ([`crate::model_conversion`]).
    #[error(transparent)]
    Conversion(#[from] ConversionError),
    // Resection, intersection and the network bootstrap.
    #[error("{points} points but {directions} directions: one direction per point is needed")]
    LengthMismatch { points: usize, directions: usize },
    #[error("a resection needs at least {required} point correspondences, got {count}")]
    TooFewPoints { count: usize, required: usize },
    #[error("point {index} has a non-finite coordinate")]
    NonFinitePoint { index: usize },
    #[error(
        "direction {index} is zero or not finite (a point at the projection centre has no direction)"
    )]
    InvalidDirection { index: usize },
    #[error(
        "the points are collinear or coincide: a resection needs at least 3 points that are not on one line"
    )]
    CollinearPoints,
    #[error(
        "the rays are parallel or lie in one plane through the camera (image points on a line): \
         the pose is undetermined"
    )]
    DegenerateRays,
    #[error(
        "no closed-form pose: every triple of points is degenerate (collinear points, coincident rays, \
         or points and projection centre on the critical cylinder)"
    )]
    NoClosedFormSolution,
    #[error("{count} of {total} points lie behind the camera in every candidate pose")]
    BehindCamera { count: usize, total: usize },
    #[error(
        "the pose refinement did not converge in {iterations} iterations (RMS residual {rms:.3e} rad)"
    )]
    NotConverged { iterations: usize, rms: f64 },
    /// A `--target` design that is not one of [`crate::targets::design`]'s.
    #[error("target design `{design}`: {problem}")]
    TargetDesign {
        design: String,
        problem: DesignProblem,
    },
    #[error("{task}: {source}")]
    Solver {
        /// The sub-problem (`resection refinement`, `check point 351 refinement`).
        task: String,
        #[source]
        source: orient_ba::BaError,
    },
    #[error("an intersection needs at least 2 rays, got {count}")]
    TooFewRays { count: usize },
    #[error("ray {index} has a non-finite origin or a zero / non-finite direction")]
    InvalidRay { index: usize },
    #[error("the rays are parallel: their intersection is undetermined")]
    ParallelRays,
    #[error(
        "weak intersection: the largest angle between the rays is {max_angle_deg:.3}°, below {min_angle_deg:.3}°"
    )]
    WeakIntersection {
        max_angle_deg: f64,
        min_angle_deg: f64,
    },
    #[error("the intersected point lies behind {count} of its {total} rays")]
    BehindRays { count: usize, total: usize },
    #[error("only {known} of the observed points are known, a resection needs {required}")]
    TooFewKnownPoints { known: usize, required: usize },
    #[error("resection RMS residual {rms:.3e} rad exceeds the limit {limit:.3e} rad")]
    ResectionRmsTooLarge { rms: f64, limit: f64 },
    #[error("control point {id} has a non-finite coordinate")]
    InvalidControlPoint { id: String },
    #[error("image {image}, point {point}: the direction is zero or not finite")]
    InvalidObservation { image: String, point: String },
    #[error("image `{image}` could not be oriented: {reason}")]
    ImageNotOriented {
        image: String,
        reason: Box<CalibError>,
    },
    #[error("the ray meets the DEM surface outside the grid (no height at x {x:.3}, y {y:.3})")]
    OutsideDem { x: f64, y: f64 },
    #[error("point {point} could not be intersected: {reason}")]
    PointNotIntersected {
        point: String,
        reason: Box<CalibError>,
    },
    #[error(
        "an observation of point index {point} refers to image index {image} that does not exist"
    )]
    UnknownImage { image: usize, point: usize },
    #[error("invalid option `{name}` = {value}: {message}")]
    InvalidOption {
        name: &'static str,
        value: f64,
        message: &'static str,
    },
    // Check points (evaluated after an adjustment).
    #[error("no check points to evaluate")]
    NoCheckPoints,
    #[error("check point {id} has a non-finite reference coordinate")]
    InvalidCheckPointReference { id: u64 },
    #[error(
        "check observation {observation} refers to check point index {point}, but there are {count} check points"
    )]
    UnknownCheckPoint {
        observation: usize,
        point: usize,
        count: usize,
    },
    #[error(
        "check observation {observation} (check point {id}) refers to image index {image} that does not exist"
    )]
    CheckPointUnknownImage {
        observation: usize,
        id: u64,
        image: usize,
    },
    #[error("image `{image}` refers to camera {camera} that does not exist")]
    CheckPointUnknownCamera { image: String, camera: usize },
    #[error("check point {id}, image `{image}`: the observation has a σ ≤ 0 or not finite ({sigma_mm} mm)")]
    InvalidCheckPointSigma {
        id: u64,
        image: String,
        sigma_mm: f64,
    },
    #[error("check point {id} is seen by {rays} image(s): an intersection needs at least 2")]
    CheckPointTooFewRays { id: u64, rays: usize },
    #[error("check point {id} could not be intersected: {source}")]
    CheckPointIntersection {
        id: u64,
        #[source]
        source: Box<CalibError>,
    },
    #[error("check point {id} lies behind image(s) {images:?}")]
    CheckPointBehindCamera { id: u64, images: Vec<String> },
    // Target images (detection and sub-pixel centroiding, `crate::targets`).
    #[error("image `{image}` could not be read: {message}")]
    ImageUnreadable { image: String, message: String },
    #[error(
        "image `{image}` has {found} samples: target detection needs 8- or 16-bit integer samples \
         (grey, or colour converted to grey)"
    )]
    ImageBitDepth { image: String, found: String },
    #[error(
        "image `{image}`: {width} × {height} px with {samples} samples does not make an image"
    )]
    ImageShape {
        image: String,
        width: usize,
        height: usize,
        samples: usize,
    },
    #[error(
        "no targets found in image `{image}` (threshold {threshold:.1} DN: {candidates} blob(s), \
         {rejected} rejected)"
    )]
    NoTargets {
        image: String,
        threshold: f64,
        candidates: usize,
        rejected: usize,
    },
    // Workflows (`crate::sensor_orientation`, `crate::project`): the stage that failed, with
    // the cause as the error's source (printed as "stage: cause" by an error chain).
    #[error("initial values")]
    InitialValues(#[source] Box<CalibError>),
    #[error("adjustment")]
    Adjustment(#[source] orient_ba::BaError),
    #[error("check points")]
    CheckPoints(#[source] Box<CalibError>),
    #[error("DG check points")]
    DgCheckPoints(#[source] Box<CalibError>),
    #[error("tie points: intersection from the GPS/INS orientations")]
    TiePointsFromGnssIns(#[source] Box<CalibError>),
    /// A point behind a camera at the start of an adjustment with GPS/INS orientations whose
    /// nominal mounting was assumed (`assumed`), not given: the likely cause, and how to give
    /// it.
    #[error(
        "no camera mounting was given and `{assumed}` was assumed; a point behind a camera at \
         the start most likely means the camera is mounted otherwise: give the mounting with \
         --mounting NAME or <mounting>NAME</mounting> in the project's <meta> (NAME one of {})",
        orient_ba::models::sensor_orientation::Mounting::NAMES.join(", ")
    )]
    MountingAssumed {
        assumed: &'static str,
        #[source]
        source: Box<CalibError>,
    },
    #[error("check point {id} is seen by fewer than 2 images")]
    CheckPointNotAdjusted { id: u64 },
    #[error("{poses} GPS/INS poses for {images} images: one pose per image is needed")]
    PosesMismatch { poses: usize, images: usize },
    #[error(
        "the time offset needs a trajectory: poses without velocity and angular rate (an EOP \
         file) cannot determine it"
    )]
    TimeOffsetWithoutMotion,
    #[error("a free-network datum cannot be combined with GPS/INS observations")]
    FreeDatumWithGnssIns,
    #[error("{kind} point {id}")]
    GeorefPoint {
        kind: &'static str,
        id: u64,
        #[source]
        source: Box<CalibError>,
    },
}

/// Why a calibration from images failed (the detail of [`CalibError::ImageCalibration`]).
/// Every variant names the image or the input; an invalid option is the crate's
/// [`CalibError::InvalidOption`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ImageCalibrationError {
    /// The range has `targets` targets, fewer than the `required` coded targets of one image.
    #[error("the range has {targets} targets; a calibration needs many more")]
    RangeTooSmall { targets: usize, required: usize },
    #[error("a calibration needs at least {required} images, got {count}")]
    TooFewImages { count: usize, required: usize },
    #[error("image `{image}` is {width} × {height} px but `{first}` is {first_width} × {first_height} px: one camera, one image size")]
    ImageSize {
        image: String,
        width: usize,
        height: usize,
        first: String,
        first_width: usize,
        first_height: usize,
    },
    #[error("image `{image}`: {coded} coded target(s) of the range identified, at least {required} are needed to orient it")]
    TooFewCoded {
        image: String,
        coded: usize,
        required: usize,
    },
    #[error("image `{image}` could not be resected from its coded targets: {source}")]
    Resection {
        image: String,
        #[source]
        source: Box<CalibError>,
    },
    #[error("adjustment ({stage}): {source}")]
    Adjustment {
        stage: &'static str,
        #[source]
        source: BaError,
    },
}

/// Why a conversion failed (the detail of [`CalibError::Conversion`]).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConversionError {
    /// A parameter of a camera is out of range (non-finite, focal length ≤ 0, empty image…).
    #[error("invalid {model} camera: `{field}`: {problem}")]
    InvalidCamera {
        model: &'static str,
        field: &'static str,
        problem: CameraProblem,
    },
    /// The refit grid side (points) is below [`MIN_GRID`].
    #[error("a refit grid of {0} × {0} points is too small: at least {MIN_GRID} per side")]
    GridTooSmall(usize),
    /// The source model's distortion cannot be inverted at a grid pixel (a fold of the
    /// distortion inside the frame, or a ray behind the camera).
    #[error("the {model} camera maps pixel ({u:.1}, {v:.1}) px to no ray")]
    NoRay { model: &'static str, u: f64, v: f64 },
    /// The fitted target projects a grid ray nowhere (a fold or pole of its distortion).
    #[error("the refitted {model} camera does not project the ray of pixel ({u:.1}, {v:.1}) px")]
    NoProjection { model: &'static str, u: f64, v: f64 },
    #[error("refit: {0}")]
    Solver(#[from] BaError),
    /// The solver's [`TerminationReason::Failure`] message.
    #[error("refit failed: {0}")]
    Failed(String),
}

/// What is wrong with a target design's name ([`CalibError::TargetDesign`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum DesignProblem {
    #[error("unknown design (known: ring-coded, pm-sheet, chessboard:COLSxROWS[:SQUARE])")]
    Unknown,
    #[error("a chessboard needs its size, chessboard:COLSxROWS[:SQUARE]")]
    MissingSize,
    #[error("the size must be COLSxROWS inner corners, at least 3 each")]
    BadSize,
    #[error("the square must be a positive length")]
    BadSquare,
    #[error("too many fields")]
    TrailingFields,
}

/// What is wrong with the camera parameter of [`ConversionError::InvalidCamera`].
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum CameraProblem {
    /// A focal length or pixel pitch (the value) that is not finite or not > 0.
    #[error("must be finite and > 0, got {0}")]
    NotPositive(f64),
    /// A parameter (the value) that is not finite.
    #[error("must be finite, got {0}")]
    NotFinite(f64),
    /// An image of `width × height` px with no pixels.
    #[error("{width} × {height} px is empty")]
    EmptyImage { width: u32, height: u32 },
    /// An OpenCV `distCoeffs` vector of this many values (4, 5, 8, 12 or 14 are defined).
    #[error("{0} coefficients; OpenCV has 4, 5, 8, 12 or 14")]
    CoefficientCount(usize),
    /// Metashape's `f + b1` (px, the value), the focal length in x, is not > 0.
    #[error("f + b1 = {0} must be > 0")]
    FocalPlusB1NotPositive(f64),
    /// An image side (px, the value) that does not fit in 32 bits.
    #[error("{0} px does not fit in 32 bits")]
    SideTooLarge(usize),
}
