//! Integrated sensor orientation in the block builder: the boresight calibration of a camera
//! on an INS (`rot_body_from_cam`, `offset_in_body`, time offset) as parameter blocks, the
//! GPS/INS exterior orientation of each image as an [`InsPose`] observation, and what the
//! adjustment says about them (estimates, σ, correlations, determinability warnings).
//!
//! Block tangent order of the boresight parameters in [`BoresightEstimate::correlation`]:
//! rotation `δ` (3, rad, right perturbation `R_bc·Exp(δ)`, i.e. about the camera axes), offset
//! (3, m, body axes), time offset (1, s).

use std::sync::Arc;

use nalgebra::{DMatrix, Matrix6, UnitQuaternion, Vector3};

use super::gnss_ins::{row_major, InsPose};
use crate::covariance::Covariance;
use crate::error::BaError;
use crate::manifold::{Euclidean, So3Quaternion};
use crate::problem::{BlockId, BlockState, GroupId, Problem, ResidualBlock};

/// The boresight calibration: values and which are estimated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Boresight {
    /// `R_C^BINS`.
    pub rot_body_from_cam: UnitQuaternion<f64>,
    /// The projection centre relative to the INS centre, body axes (m).
    pub offset_in_body: Vector3<f64>,
    /// `t_ins = t_camera + time_offset` (s).
    pub time_offset: f64,
    pub estimate_rotation: bool,
    pub estimate_offset: bool,
    pub estimate_time_offset: bool,
}

/// The GPS/INS exterior orientation of one image: the trajectory at the exposure's camera
/// time and its 6 × 6 covariance in the residual's order (position in map axes, attitude about
/// the body axes; see [`InsPose::covariance_in_residual_frame`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InsObservation {
    pub image: usize,
    pub pose: InsPose,
    pub covariance: Matrix6<f64>,
}

/// Where the boresight parameters sit in the problem.
#[derive(Debug, Clone, Copy)]
pub struct BoresightBlocks {
    pub rotation: BlockId,
    pub offset: BlockId,
    pub time_offset: BlockId,
    pub group: GroupId,
}

/// The adjusted boresight with its precision.
#[derive(Debug, Clone, PartialEq)]
pub struct BoresightEstimate {
    pub boresight: Boresight,
    /// σ of the rotation about the camera axes (rad), of the offset (m), of the time offset (s);
    /// `None` for a fixed block.
    pub sigma_rotation: Option<[f64; 3]>,
    pub sigma_offset: Option<[f64; 3]>,
    pub sigma_time_offset: Option<f64>,
    /// Correlations of the estimated boresight parameters, named in [`Self::names`].
    pub correlation: DMatrix<f64>,
    pub names: Vec<&'static str>,
    /// Pairs with |correlation| > 0.95, e.g. the offset against the time offset on lines flown
    /// in one direction: the geometry does not separate them.
    pub warnings: Vec<String>,
}

/// The correlation above which a pair is reported as not separable.
pub const HIGH_CORRELATION: f64 = 0.95;

const ROTATION_NAMES: [&str; 3] = [
    "boresight ω (about cam x)",
    "boresight φ (about cam y)",
    "boresight κ (about cam z)",
];
const OFFSET_NAMES: [&str; 3] = ["offset x", "offset y", "offset z"];
const TIME_NAME: &str = "time offset";

impl Boresight {
    /// Adds the three boresight blocks (fixed where not estimated) and the GPS/INS group.
    pub fn add_blocks(&self, problem: &mut Problem) -> Result<BoresightBlocks, BaError> {
        let q = self.rot_body_from_cam.into_inner();
        let rotation =
            problem.add_parameter_block_on(&[q.w, q.i, q.j, q.k], Arc::new(So3Quaternion))?;
        problem.set_block_name(rotation, "boresight rotation", &ROTATION_NAMES);
        let offset = problem
            .add_parameter_block_on(self.offset_in_body.as_slice(), Arc::new(Euclidean(3)))?;
        problem.set_block_name(offset, "boresight offset", &OFFSET_NAMES);
        let time_offset =
            problem.add_parameter_block_on(&[self.time_offset], Arc::new(Euclidean(1)))?;
        problem.set_block_name(time_offset, "camera–INS", &[TIME_NAME]);
        for (id, estimated) in [
            (rotation, self.estimate_rotation),
            (offset, self.estimate_offset),
            (time_offset, self.estimate_time_offset),
        ] {
            if !estimated {
                problem.set_block_state(id, BlockState::Fixed);
            }
        }
        let group = problem.add_group("GPS/INS");
        Ok(BoresightBlocks {
            rotation,
            offset,
            time_offset,
            group,
        })
    }

    /// Copies the adjusted values back.
    pub fn update_from(&mut self, problem: &Problem, blocks: &BoresightBlocks) {
        let q = problem.parameters(blocks.rotation);
        self.rot_body_from_cam =
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
        self.offset_in_body = Vector3::from_column_slice(problem.parameters(blocks.offset));
        self.time_offset = problem.parameters(blocks.time_offset)[0];
    }

    /// Precision, correlations and separability warnings from the cofactor matrix `q` scaled
    /// by `σ0²`.
    pub fn estimate(
        &self,
        blocks: &BoresightBlocks,
        q: &Covariance,
        sigma0_squared: f64,
    ) -> BoresightEstimate {
        let mut parts: Vec<(BlockId, Vec<&'static str>)> = Vec::new();
        if self.estimate_rotation {
            parts.push((blocks.rotation, ROTATION_NAMES.to_vec()));
        }
        if self.estimate_offset {
            parts.push((blocks.offset, OFFSET_NAMES.to_vec()));
        }
        if self.estimate_time_offset {
            parts.push((blocks.time_offset, vec![TIME_NAME]));
        }
        let names: Vec<&'static str> = parts.iter().flat_map(|(_, n)| n.clone()).collect();
        let n = names.len();
        let mut cov = DMatrix::zeros(n, n);
        let mut row = 0;
        for (a, (ia, na)) in parts.iter().enumerate() {
            let mut col = 0;
            for (b, (ib, nb)) in parts.iter().enumerate() {
                let block = if a == b {
                    q.block(*ia)
                } else {
                    q.cross(*ia, *ib)
                };
                if let Some(m) = block {
                    for r in 0..na.len().min(m.nrows()) {
                        for c in 0..nb.len().min(m.ncols()) {
                            cov[(row + r, col + c)] = m[(r, c)] * sigma0_squared;
                        }
                    }
                }
                col += nb.len();
            }
            row += na.len();
        }
        let sigma: Vec<f64> = (0..n).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
        let mut correlation = DMatrix::identity(n, n);
        let mut warnings = Vec::new();
        for i in 0..n {
            for j in 0..n {
                if i != j && sigma[i] > 0.0 && sigma[j] > 0.0 {
                    correlation[(i, j)] = cov[(i, j)] / (sigma[i] * sigma[j]);
                }
            }
            for j in 0..i {
                if correlation[(i, j)].abs() > HIGH_CORRELATION {
                    warnings.push(format!(
                        "{} and {} are correlated at {:+.3}: the geometry does not separate them",
                        names[j],
                        names[i],
                        correlation[(i, j)]
                    ));
                }
            }
        }
        let take = |name: &str| names.iter().position(|n| *n == name).map(|i| sigma[i]);
        let three = |set: &[&str; 3]| -> Option<[f64; 3]> {
            Some([take(set[0])?, take(set[1])?, take(set[2])?])
        };
        BoresightEstimate {
            boresight: *self,
            sigma_rotation: three(&ROTATION_NAMES),
            sigma_offset: three(&OFFSET_NAMES),
            sigma_time_offset: take(TIME_NAME),
            correlation,
            names,
            warnings,
        }
    }
}

/// Adds the [`InsPose`] residual of each observation, weighted by its covariance.
pub fn add_ins_observations(
    problem: &mut Problem,
    observations: &[InsObservation],
    rotations: &[BlockId],
    centres: &[BlockId],
    blocks: &BoresightBlocks,
) -> Result<(), BaError> {
    for (k, o) in observations.iter().enumerate() {
        let (Some(&rot), Some(&centre)) = (rotations.get(o.image), centres.get(o.image)) else {
            return Err(BaError::ResidualBlock {
                residual: k,
                message: format!(
                    "GPS/INS observation {k} refers to image {} that does not exist",
                    o.image
                ),
            });
        };
        let w = InsPose::sqrt_information(&o.covariance).map_err(|e| BaError::ResidualBlock {
            residual: k,
            message: format!("GPS/INS observation {k} (image {}): {e}", o.image),
        })?;
        problem.add_residual_block(
            ResidualBlock::new(
                o.pose,
                &[
                    rot,
                    centre,
                    blocks.rotation,
                    blocks.offset,
                    blocks.time_offset,
                ],
            )
            .with_sqrt_information(row_major(&w))
            .in_group(blocks.group),
        )?;
    }
    Ok(())
}
