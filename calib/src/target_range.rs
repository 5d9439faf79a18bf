//! A user's target range: the targets (id, map position, optional σ and normal) and the radius
//! of their dots — what `orient_io::target_range_file` reads and the image calibration and the
//! sheet identification ([`crate::targets::pm_sheet`]) use.

use nalgebra::{Point3, Vector3};

/// One target of a range: id (a coded target's id is its code), map position, optional σ
/// (map units, all axes) and optional unit normal (towards the cameras).
#[derive(Debug, Clone, PartialEq)]
pub struct RangeTarget {
    pub id: u64,
    pub position: Point3<f64>,
    pub sigma: Option<f64>,
    pub normal: Option<Vector3<f64>>,
}

/// A user's target range (`orient_io::target_range_file`): targets and the radius of their
/// central dots (map units), for the eccentricity correction.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TargetRangeSpec {
    pub targets: Vec<RangeTarget>,
    pub radius: Option<f64>,
}
