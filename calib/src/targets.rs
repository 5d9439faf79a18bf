//! Retro-reflective and ring-coded targets in images: detection, sub-pixel centres and
//! identification, ready to become image observations of a
//! [`Network`](orient_ba::models::network::Network).
//!
//! * [`grey`]: 8- and 16-bit grey images from PNG / TIFF / JPEG files ([`GreyImage`]), the
//!   pixel convention (integers at pixel centres) and the pixel ↔ sensor-mm conversion.
//! * [`detect`]: the pipeline — threshold, connected components, per-blob measurement,
//!   rejection of partial and merged blobs, code reading — and [`Detections::observations`].
//! * [`centroid`]: the background plane, the intensity-weighted centroid and the half-level
//!   edge points of one blob.
//! * [`ellipse`]: the direct least-squares ellipse fit (Fitzgibbon / Halíř–Flusser).
//! * [`chessboard`]: chessboard inner corners — saddle response, sub-pixel saddle points, grid
//!   growth and numbering.
//! * [`design`]: the target designs by name (`ring-coded`, `chessboard:COLSxROWS:SQUARE`).
//! * [`pm_sheet`]: the PhotoModeler-style sheet — dark dots, the four arc-marked reference
//!   dots, identification by homography.
//! * [`detected_points`]: the detections of any design as rows (`orient detect`).
//! * [`codes`]: the 12-bit ring code (155 codes) and the reading of a ring.
//! * [`eccentricity`]: the perspective eccentricity of a circular target, to turn the measured
//!   image centre into the projected target centre.
//!
//! ```no_run
//! use orient_calib::targets::{detect_targets, CentreMethod, DetectOptions, GreyImage};
//! let image = GreyImage::open("range_01.tif")?;
//! let found = detect_targets(&image, "range_01.tif", &DetectOptions::default())?;
//! for (code, t) in found.coded() {
//!     println!("{code}: {:?} ± {:.3} px", t.centre_px(), t.sigma(CentreMethod::EllipseFit));
//! }
//! # Ok::<(), orient_calib::CalibError>(())
//! ```

pub mod centroid;
pub mod chessboard;
pub mod codes;
mod components;
pub mod design;
pub mod detect;
pub mod detected_points;
pub mod eccentricity;
pub mod ellipse;
pub mod grey;
pub mod pm_sheet;

pub use chessboard::{
    detect_chessboard, BoardStatus, Chessboard, ChessboardDetection, ChessboardOptions, Corner,
};
pub use codes::{code_number, code_table, pattern_of, RingGeometry, RING_BITS};
pub use design::TargetDesign;
pub use detect::{
    detect_targets, CentreMethod, DetectOptions, Detections, RejectReason, Rejection, RingStatus,
    Target, Threshold,
};
pub use detected_points::{detect_design, DetectedImage, DetectedPoint};
pub use eccentricity::eccentricity_mm;
pub use ellipse::{fit_ellipse, Conic, Ellipse, EllipseFit};
pub use grey::{pixel_to_sensor_mm, sensor_mm_to_pixel, Gray16Image, GreyImage};
pub use pm_sheet::{detect_pm_sheet, SheetDetection, SheetOptions, SheetPoint, SheetStatus};
