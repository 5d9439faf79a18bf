//! The block builder: a photogrammetric network (cameras, images, object points, image
//! observations, control) turned into a [`Problem`], adjusted, and summarised with the
//! statistics a calibration or triangulation report needs.
//!
//! Parameter blocks: per camera its interior orientation ([`io`], a [`Subset`] manifold so
//! every parameter is individually free or fixed); per image `rot_cam_from_map` (unit
//! quaternion, [`So3Quaternion`]) and the projection centre `X0`; per object point `X`
//! (eliminated by the Schur complement). Observations: [`ImagePoint`] per measurement
//! (σ in mm), a [`Prior`] on the point for weighted control (σ per axis). Fixed control points
//! are fixed blocks; check points are never adjusted (they are intersected afterwards by
//! the caller from the adjusted orientations).
//!
//! σ0² = vᵀPv / r with the redundancy `r = #observations − #unknowns` (a datum by fixed
//! control; free networks are a later step).

use std::sync::Arc;

use nalgebra::{DMatrix, Point3, UnitQuaternion};

use super::camera::{io, Affinity, ImagePoint, InteriorOrientation};
use super::priors::{Distance, Prior};
use super::sensor_orientation::{
    add_ins_observations, common_attitude_covariance, Boresight, BoresightBlocks,
    BoresightEstimate, InsObservation,
};
use crate::covariance::{covariance_with_cross, Covariance};
use crate::error::BaError;
use crate::loss::RobustLoss;
use crate::manifold::{Euclidean, So3Quaternion, Subset};
use crate::options::Options;
use crate::problem::{BlockId, BlockState, GroupId, Problem, ResidualBlock};
use crate::solver::solve_with_callback;
use crate::summary::{IterationSummary, Summary};

/// A camera: interior orientation, which parameters are estimated, and the sensor geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub name: String,
    /// Interior orientation in [`io`] order.
    pub iop: InteriorOrientation,
    /// Which parameters are estimated, in [`io`] order.
    pub estimate: [bool; io::SIZE],
    /// Pixel pitch (mm) in x and y, to report residuals in pixels.
    pub pixel_mm: [f64; 2],
    /// How B1, B2 enter the model.
    pub affinity: Affinity,
}

impl Camera {
    /// The cam-frame ray `(x̄ + Δx, ȳ + Δy, −c)` (mm, not normalised) of a sensor-frame
    /// measurement (mm), with this camera's interior orientation and affinity
    /// ([`super::camera::ray_in_cam`], DESIGN.md §3).
    pub fn ray_in_cam(&self, sensor_mm: [f64; 2]) -> nalgebra::Vector3<f64> {
        self.iop.ray_in_cam(sensor_mm, self.affinity)
    }
}

/// An image: its camera and exterior orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub name: String,
    pub camera: usize,
    pub rot_cam_from_map: UnitQuaternion<f64>,
    pub centre_in_map: Point3<f64>,
}

/// How an object point enters the adjustment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointKind {
    /// Unknown (tie point).
    Tie,
    /// Control point held at its coordinates.
    ControlFixed,
    /// Control point observed with σ per axis (map units).
    ControlWeighted { sigma: [f64; 3] },
    /// A tie point some of whose coordinates are held at their current values to define the
    /// datum (minimal constraints; see [`Network::set_minimal_datum`]).
    Datum { fixed: [bool; 3] },
}

impl PointKind {
    /// A control point, fixed or weighted.
    pub fn is_control(&self) -> bool {
        matches!(
            self,
            PointKind::ControlFixed | PointKind::ControlWeighted { .. }
        )
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct ObjectPoint {
    pub id: u64,
    pub position: Point3<f64>,
    /// The observed (reference) coordinates of a control point; equal to the initial position
    /// unless the caller says otherwise.
    pub reference: Point3<f64>,
    pub kind: PointKind,
}

/// One measured image point: sensor-frame mm (see [`super::camera`]) and σ in mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    pub image: usize,
    pub point: usize,
    pub sensor_mm: [f64; 2],
    pub sigma_mm: f64,
}

/// The whole network.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Network {
    pub cameras: Vec<Camera>,
    pub images: Vec<Image>,
    pub points: Vec<ObjectPoint>,
    pub observations: Vec<Observation>,
    /// Measured distances between object points (scale bars).
    pub distances: Vec<DistanceObservation>,
    /// Priors on interior-orientation parameters (e.g. a lab calibration with σ).
    pub io_priors: Vec<IoPrior>,
    /// Priors on projection centres (e.g. GNSS camera positions), σ per axis.
    pub centre_priors: Vec<CentrePrior>,
    /// The camera's boresight calibration on the INS (needed by `ins_observations`).
    pub boresight: Option<Boresight>,
    /// GPS/INS exterior orientations of the images (integrated sensor orientation).
    pub ins_observations: Vec<InsObservation>,
    /// Robust loss of the image observations, on the squared normalised residual `|v/σ|²`
    /// (scales in σ units; default none: least squares).
    pub image_loss: RobustLoss,
}

/// A prior on an image's projection centre (map units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentrePrior {
    pub image: usize,
    pub centre: [f64; 3],
    pub sigma: [f64; 3],
}

/// A measured distance between two object points (indices into `points`), map units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DistanceObservation {
    pub a: usize,
    pub b: usize,
    pub distance: f64,
    pub sigma: f64,
}

/// A prior on a camera's interior orientation: `mean` in [`io`] order, σ per parameter
/// (`None`: no prior on that parameter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IoPrior {
    pub camera: usize,
    pub mean: InteriorOrientation,
    pub sigma: [Option<f64>; io::SIZE],
}

/// Where each part of the network sits in the [`Problem`].
#[derive(Debug, Clone)]
pub struct NetworkBlocks {
    pub cameras: Vec<BlockId>,
    pub rotations: Vec<BlockId>,
    pub centres: Vec<BlockId>,
    pub points: Vec<BlockId>,
    pub image_group: GroupId,
    pub control_group: GroupId,
    pub distance_group: GroupId,
    pub prior_group: GroupId,
    pub boresight: Option<BoresightBlocks>,
    /// What each residual block observes, by residual index.
    pub observed: Vec<Observed>,
}

/// What one residual block of the network's problem observes (indices into the network's
/// lists).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Observed {
    /// `observations[k]` (x, y).
    ImagePoint(usize),
    /// The weighted control point `points[k]` (X, Y, Z).
    Control(usize),
    /// `distances[k]`.
    Distance(usize),
    /// `centre_priors[k]` (X0, Y0, Z0).
    CentrePrior(usize),
    /// `ins_observations[k]` (the 6 components of the GPS/INS pose).
    Ins(usize),
    /// A prior on IO or on the system calibration (not tested).
    Prior,
}

/// The reliability of one observation component of the network ([`crate::reliability`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservationReliability {
    pub observed: Observed,
    pub figures: crate::reliability::ComponentReliability,
}

/// Standard deviations and statistics after an adjustment.
#[derive(Debug, Clone)]
pub struct AdjustmentResult {
    pub summary: Summary,
    /// Number of observation components (2 per image point, 3 per weighted control point).
    pub num_observations: usize,
    /// Number of estimated parameters (tangent dimension).
    pub num_unknowns: usize,
    pub redundancy: usize,
    /// A posteriori σ0 (unitless: residuals over their a priori σ).
    pub sigma0: f64,
    /// σ0 of the image observations and of the control observations.
    pub sigma0_image: f64,
    pub sigma0_control: Option<f64>,
    /// Per camera: σ of each [`io`] parameter (`None` when fixed) and the correlation matrix of
    /// the estimated ones (in the order of [`AdjustmentResult::estimated_io`]).
    pub camera_sigma: Vec<[Option<f64>; io::SIZE]>,
    pub camera_correlation: Vec<DMatrix<f64>>,
    pub estimated_io: Vec<Vec<usize>>,
    /// Per image: σ of the rotation (rad, about the cam axes of the right perturbation) and of
    /// the projection centre (map units).
    pub image_sigma: Vec<([f64; 3], [f64; 3])>,
    /// Per object point: σ of X, Y, Z (`None` for fixed control).
    pub point_sigma: Vec<Option<[f64; 3]>>,
    /// Per observation: residual (mm, image frame x right / y up).
    pub residuals_mm: Vec<[f64; 2]>,
    /// RMS of the image residuals in mm (per coordinate).
    pub image_rms_mm: f64,
    /// Per observation: the weight `ρ′(|v/σ|²)` of [`Network::image_loss`] at the solution
    /// (1 without a robust loss).
    pub image_weights: Vec<f64>,
    /// The boresight calibration with σ, correlations and warnings, when the network has one.
    pub boresight: Option<BoresightEstimate>,
    /// Redundancy number, normalised residual and MDB of every observation component, in
    /// residual order (MDB for [`RELIABILITY_DELTA0`]); empty when they could not be computed.
    pub reliability: Vec<ObservationReliability>,
}

/// The non-centrality of the MDBs in [`AdjustmentResult::reliability`]: α = 0.1 %, β = 80 %
/// (Baarda's δ0 = 4.13). MDBs for another δ0 scale linearly.
pub const RELIABILITY_DELTA0: (f64, f64) = (0.001, 0.80);

/// `v` is a finite number > 0 (a valid σ).
fn is_positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

impl Network {
    /// The number of distinct strips of the GPS/INS observations (one shift block each when
    /// [`Boresight::estimate_strip_shifts`]).
    pub fn num_strips(&self) -> usize {
        let mut strips: Vec<usize> = self
            .ins_observations
            .iter()
            .filter_map(|o| o.strip)
            .collect();
        strips.sort_unstable();
        strips.dedup();
        strips.len()
    }

    /// Builds the least-squares problem. Errors name the offending image, point or camera.
    pub fn build(&self) -> Result<(Problem, NetworkBlocks), BaError> {
        let mut problem = Problem::new();
        let image_group = problem.add_group("image points");
        let control_group = problem.add_group("control points");
        let distance_group = problem.add_group("distances");
        let prior_group = problem.add_group("priors");
        let mut observed = Vec::new();
        // Points of a distance share a residual, so they cannot both be eliminated: keep them
        // in the reduced system.
        let mut in_distance = vec![false; self.points.len()];
        for (k, d) in self.distances.iter().enumerate() {
            for i in [d.a, d.b] {
                match in_distance.get_mut(i) {
                    Some(f) => *f = true,
                    None => {
                        return Err(BaError::ResidualBlock {
                            residual: k,
                            message: format!(
                                "distance {k} refers to point index {i} that does not exist"
                            ),
                        })
                    }
                }
            }
            if !is_positive(d.sigma) || !is_positive(d.distance) || d.a == d.b {
                return Err(BaError::ResidualBlock {
                    residual: k,
                    message: format!(
                        "distance {k}: length and σ must be > 0 and the points distinct ({d:?})"
                    ),
                });
            }
        }
        let mut cameras = Vec::with_capacity(self.cameras.len());
        for cam in &self.cameras {
            let fixed: Vec<usize> = (0..io::SIZE).filter(|&i| !cam.estimate[i]).collect();
            let id = problem.add_parameter_block_on(
                cam.iop.as_slice(),
                Arc::new(Subset::new(io::SIZE, &fixed)),
            )?;
            if fixed.len() == io::SIZE {
                problem.set_block_state(id, BlockState::Fixed);
            }
            problem.set_block_name(id, format!("camera `{}`", cam.name), &io::NAMES);
            cameras.push(id);
        }
        let (mut rotations, mut centres) = (Vec::new(), Vec::new());
        for (i, im) in self.images.iter().enumerate() {
            if im.camera >= self.cameras.len() {
                return Err(BaError::ParameterBlock {
                    block: i,
                    message: format!(
                        "image `{}` refers to camera {} that does not exist",
                        im.name, im.camera
                    ),
                });
            }
            let q = im.rot_cam_from_map.into_inner();
            let rot =
                problem.add_parameter_block_on(&[q.w, q.i, q.j, q.k], Arc::new(So3Quaternion))?;
            problem.set_block_name(rot, format!("image `{}` rotation", im.name), &[]);
            let centre = problem.add_parameter_block_on(
                im.centre_in_map.coords.as_slice(),
                Arc::new(Euclidean(3)),
            )?;
            problem.set_block_name(centre, format!("image `{}`", im.name), &["X0", "Y0", "Z0"]);
            rotations.push(rot);
            centres.push(centre);
        }
        let mut points = Vec::with_capacity(self.points.len());
        for p in &self.points {
            let manifold: Arc<dyn crate::manifold::Manifold> = match p.kind {
                PointKind::Datum { fixed } if fixed.iter().any(|&f| f) => {
                    let idx: Vec<usize> = (0..3).filter(|&a| fixed[a]).collect();
                    Arc::new(Subset::new(3, &idx))
                }
                _ => Arc::new(Euclidean(3)),
            };
            let id = problem.add_parameter_block_on(p.position.coords.as_slice(), manifold)?;
            problem.set_block_name(id, format!("point {}", p.id), &["X", "Y", "Z"]);
            match p.kind {
                PointKind::ControlFixed => problem.set_block_state(id, BlockState::Fixed),
                PointKind::Tie => problem.set_block_state(id, BlockState::Eliminated),
                PointKind::Datum { fixed } => problem.set_block_state(
                    id,
                    if fixed == [true; 3] {
                        BlockState::Fixed
                    } else {
                        BlockState::Eliminated
                    },
                ),
                PointKind::ControlWeighted { sigma } => {
                    problem.set_block_state(id, BlockState::Eliminated);
                    if sigma.iter().any(|&s| !is_positive(s)) {
                        return Err(BaError::ParameterBlock {
                            block: points.len(),
                            message: format!(
                                "control point {}: σ must be > 0, got {sigma:?}",
                                p.id
                            ),
                        });
                    }
                    let w = vec![
                        1.0 / sigma[0],
                        0.0,
                        0.0,
                        0.0,
                        1.0 / sigma[1],
                        0.0,
                        0.0,
                        0.0,
                        1.0 / sigma[2],
                    ];
                    problem.add_residual_block(
                        ResidualBlock::new(Prior::new(p.reference.coords.as_slice()), &[id])
                            .with_sqrt_information(w)
                            .in_group(control_group),
                    )?;
                    observed.resize(problem.num_residual_blocks() - 1, Observed::Prior);
                    observed.push(Observed::Control(points.len()));
                }
            }
            points.push(id);
        }
        let mut rays = vec![0usize; self.points.len()];
        for o in &self.observations {
            if let Some(n) = rays.get_mut(o.point) {
                *n += 1;
            }
        }
        for (k, &id) in points.iter().enumerate() {
            if in_distance[k] && problem.block_state(id) == BlockState::Eliminated {
                problem.set_block_state(id, BlockState::Free);
            }
            // A tie point left without observations (all rejected): not part of the problem.
            if !in_distance[k] && rays[k] == 0 && self.points[k].kind == PointKind::Tie {
                problem.set_block_state(id, BlockState::Fixed);
            }
        }
        for (k, d) in self.distances.iter().enumerate() {
            observed.resize(problem.num_residual_blocks(), Observed::Prior);
            observed.push(Observed::Distance(k));
            problem.add_residual_block(
                ResidualBlock::new(
                    Distance {
                        distance: d.distance,
                    },
                    &[points[d.a], points[d.b]],
                )
                .with_sigma(d.sigma)
                .in_group(distance_group),
            )?;
        }
        for (k, pr) in self.centre_priors.iter().enumerate() {
            let Some(&centre) = centres.get(pr.image) else {
                return Err(BaError::ResidualBlock {
                    residual: k,
                    message: format!(
                        "centre prior {k} refers to image {} that does not exist",
                        pr.image
                    ),
                });
            };
            if pr.sigma.iter().any(|&v| !is_positive(v)) {
                return Err(BaError::ResidualBlock {
                    residual: k,
                    message: format!("centre prior {k}: σ must be > 0, got {:?}", pr.sigma),
                });
            }
            let mut w = vec![0.0; 9];
            for a in 0..3 {
                w[a * 4] = 1.0 / pr.sigma[a];
            }
            observed.resize(problem.num_residual_blocks(), Observed::Prior);
            observed.push(Observed::CentrePrior(k));
            problem.add_residual_block(
                ResidualBlock::new(Prior::new(&pr.centre), &[centre])
                    .with_sqrt_information(w)
                    .in_group(prior_group),
            )?;
        }
        for (k, pr) in self.io_priors.iter().enumerate() {
            let Some(&cam) = cameras.get(pr.camera) else {
                return Err(BaError::ResidualBlock {
                    residual: k,
                    message: format!(
                        "IO prior {k} refers to camera {} that does not exist",
                        pr.camera
                    ),
                });
            };
            let mut w = vec![0.0; io::SIZE * io::SIZE];
            for i in 0..io::SIZE {
                if let Some(sig) = pr.sigma[i] {
                    if !is_positive(sig) {
                        return Err(BaError::ResidualBlock {
                            residual: k,
                            message: format!(
                                "IO prior {k}: σ of {} must be > 0, got {sig}",
                                io::NAMES[i]
                            ),
                        });
                    }
                    w[i * io::SIZE + i] = 1.0 / sig;
                }
            }
            problem.add_residual_block(
                ResidualBlock::new(Prior::new(pr.mean.as_slice()), &[cam])
                    .with_sqrt_information(w)
                    .in_group(prior_group),
            )?;
        }
        for (k, o) in self.observations.iter().enumerate() {
            let (Some(im), Some(&pt)) = (self.images.get(o.image), points.get(o.point)) else {
                return Err(BaError::ResidualBlock {
                    residual: k,
                    message: format!(
                        "observation {k} refers to image {} / point {} that do not exist",
                        o.image, o.point
                    ),
                });
            };
            if !is_positive(o.sigma_mm) {
                return Err(BaError::ResidualBlock {
                    residual: k,
                    message: format!("observation {k}: σ must be > 0, got {}", o.sigma_mm),
                });
            }
            observed.resize(problem.num_residual_blocks(), Observed::Prior);
            observed.push(Observed::ImagePoint(k));
            problem.add_residual_block(
                ResidualBlock::new(
                    ImagePoint {
                        sensor_mm: o.sensor_mm,
                        affinity: self.cameras[im.camera].affinity,
                    },
                    &[cameras[im.camera], rotations[o.image], centres[o.image], pt],
                )
                .with_sigma(o.sigma_mm)
                .with_loss(self.image_loss)
                .in_group(image_group),
            )?;
        }
        let boresight = match (&self.boresight, self.ins_observations.is_empty()) {
            (Some(b), _) => {
                let mut blocks = b.add_blocks(&mut problem)?;
                observed.resize(problem.num_residual_blocks(), Observed::Prior);
                observed.extend((0..self.ins_observations.len()).map(Observed::Ins));
                add_ins_observations(
                    &mut problem,
                    &self.ins_observations,
                    &rotations,
                    &centres,
                    &mut blocks,
                    b.estimate_strip_shifts,
                )?;
                b.add_priors(&mut problem, &blocks, prior_group)?;
                Some(blocks)
            }
            (None, true) => None,
            (None, false) => {
                return Err(BaError::ResidualBlock {
                    residual: 0,
                    message: "GPS/INS observations need a boresight (`Network::boresight`)".into(),
                })
            }
        };
        observed.resize(problem.num_residual_blocks(), Observed::Prior);
        Ok((
            problem,
            NetworkBlocks {
                cameras,
                rotations,
                centres,
                points,
                image_group,
                control_group,
                distance_group,
                prior_group,
                boresight,
                observed,
            },
        ))
    }

    /// Copies the estimates of a solved problem into the network.
    pub fn update_from(&mut self, problem: &Problem, blocks: &NetworkBlocks) {
        for (cam, &id) in self.cameras.iter_mut().zip(&blocks.cameras) {
            cam.iop.0.copy_from_slice(problem.parameters(id));
        }
        for (k, im) in self.images.iter_mut().enumerate() {
            let q = problem.parameters(blocks.rotations[k]);
            im.rot_cam_from_map =
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
            let c = problem.parameters(blocks.centres[k]);
            im.centre_in_map = Point3::new(c[0], c[1], c[2]);
        }
        for (p, &id) in self.points.iter_mut().zip(&blocks.points) {
            let v = problem.parameters(id);
            p.position = Point3::new(v[0], v[1], v[2]);
        }
        if let (Some(b), Some(ids)) = (&mut self.boresight, &blocks.boresight) {
            b.update_from(problem, ids);
        }
    }

    /// A free network with the minimal datum of 7 coordinates: every control point becomes a
    /// tie point; point `a` is held in X, Y, Z (translation), point `b` in X, Y, Z (scale and
    /// two rotations), and point `c` in the one coordinate that the remaining rotation, about
    /// the line a–b, moves most. The datum fixes the current coordinates of those points.
    /// σ0 and every datum-invariant quantity (the interior orientation among them) do not
    /// depend on which points are chosen.
    pub fn set_minimal_datum(&mut self, a: usize, b: usize, c: usize) -> Result<(), BaError> {
        let n = self.points.len();
        if a >= n || b >= n || c >= n || a == b || b == c || a == c {
            return Err(BaError::ParameterBlock {
                block: a.max(b).max(c),
                message: format!(
                    "a minimal datum needs three distinct points of {n}, got {a}, {b}, {c}"
                ),
            });
        }
        let (pa, pb, pc) = (
            self.points[a].position,
            self.points[b].position,
            self.points[c].position,
        );
        let axis = (pb - pa).normalize();
        let motion = axis.cross(&(pc - pa));
        if motion.norm() < 1e-9 * (pc - pa).norm().max(1.0) {
            return Err(BaError::ParameterBlock {
                block: c,
                message: "the three datum points are collinear".into(),
            });
        }
        let k = (0..3)
            .max_by(|&i, &j| motion[i].abs().total_cmp(&motion[j].abs()))
            .unwrap_or(2);
        for p in &mut self.points {
            p.kind = PointKind::Tie;
        }
        self.points[a].kind = PointKind::Datum { fixed: [true; 3] };
        self.points[b].kind = PointKind::Datum { fixed: [true; 3] };
        let mut fixed = [false; 3];
        fixed[k] = true;
        self.points[c].kind = PointKind::Datum { fixed };
        Ok(())
    }

    /// A free network by inner constraints on all object points: the datum is the one for
    /// which the adjusted points deviate least (in the sum of squares) from their current
    /// coordinates, and the point covariance has the smallest trace of all datums.
    ///
    /// Computed as: adjustment with a minimal datum (three well-spread points), then the
    /// S-transformation — the similarity that best fits the estimated points onto the
    /// approximations, applied to points and cameras — and the inner-constraint cofactor
    /// `Q = (N + BᵀB)⁻¹ − G(BG)⁻¹(GᵀBᵀ)⁻¹Gᵀ` from the dense normal matrix (G: the 7 similarity
    /// directions; B: G's point rows). Control points serve as approximations only. σ0 and the
    /// interior orientation are those of any minimal datum. Dense: meant for calibration-size
    /// networks (a few thousand unknowns).
    pub fn adjust_free_network(&mut self, options: &Options) -> Result<AdjustmentResult, BaError> {
        self.adjust_free_network_with_callback(options, &mut |_| {})
    }

    /// [`Network::adjust_free_network`], calling `callback` after every solver iteration
    /// ([`solve_with_callback`]; it only observes).
    pub fn adjust_free_network_with_callback(
        &mut self,
        options: &Options,
        callback: &mut (dyn FnMut(&IterationSummary) + Send),
    ) -> Result<AdjustmentResult, BaError> {
        let approx: Vec<Point3<f64>> = self.points.iter().map(|p| p.position).collect();
        // The minimal datum holds its points at their approximations, and the rest of the
        // network must move to them: datum points with poor approximations (few rays) would
        // ask the solver for a large similarity motion. So they are chosen among the points seen
        // in at least the median number of images.
        let mut rays = vec![0usize; self.points.len()];
        for o in &self.observations {
            if let Some(r) = rays.get_mut(o.point) {
                *r += 1;
            }
        }
        let mut sorted = rays.clone();
        sorted.sort_unstable();
        let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0);
        let candidates: Vec<usize> = (0..approx.len()).filter(|&k| rays[k] >= median).collect();
        let candidate_points: Vec<Point3<f64>> = candidates.iter().map(|&k| approx[k]).collect();
        let (a, b, c) = spread_points(&candidate_points)
            .map(|(a, b, c)| (candidates[a], candidates[b], candidates[c]))
            .ok_or_else(|| BaError::ParameterBlock {
                block: 0,
                message: "a free network needs at least three object points not on a line".into(),
            })?;
        let mut net = self.clone();
        net.set_minimal_datum(a, b, c)?;
        let (mut problem, blocks) = net.build()?;
        let summary = solve_with_callback(&mut problem, options, callback)?;
        net.update_from(&problem, &blocks);

        // S-transformation onto the approximations.
        let est: Vec<Point3<f64>> = net.points.iter().map(|p| p.position).collect();
        let similarity =
            orient_ins::fit_similarity(&est, &approx).ok_or_else(|| BaError::ParameterBlock {
                block: 0,
                message: "the free network's points cannot be fitted onto their approximations \
                          (coincident or non-finite points)"
                    .into(),
            })?;
        for p in &mut net.points {
            p.position = similarity.apply(&p.position);
        }
        let rot_q = UnitQuaternion::from_matrix(&similarity.rot);
        for im in &mut net.images {
            im.centre_in_map = similarity.apply(&im.centre_in_map);
            im.rot_cam_from_map *= rot_q.inverse();
        }

        // Inner-constraint cofactor at the transformed solution.
        for p in &mut net.points {
            p.kind = PointKind::Tie;
        }
        let (problem, blocks) = net.build()?;
        let (normal, index) = crate::covariance::dense_normal_matrix(&problem)?;
        let n = normal.nrows();
        let mut g = DMatrix::zeros(n, 7);
        let mut b = DMatrix::zeros(7, n);
        let offset = |id: BlockId| index.iter().find(|e| e.0 == id).map(|e| e.1);
        let similarity_rows = |o: usize, x: &Point3<f64>, g: &mut DMatrix<f64>| {
            // d(X)/d(translation, rotation ω, scale) = [I, −[X]×, X].
            for k in 0..3 {
                g[(o + k, k)] = 1.0;
                g[(o + k, 6)] = x[k];
            }
            let sk = orient_ins::skew(&x.coords);
            for r in 0..3 {
                for cidx in 0..3 {
                    g[(o + r, 3 + cidx)] = -sk[(r, cidx)];
                }
            }
        };
        for (k, &id) in blocks.points.iter().enumerate() {
            if let Some(o) = offset(id) {
                similarity_rows(o, &net.points[k].position, &mut g);
                for r in 0..3 {
                    for cidx in 0..7 {
                        b[(cidx, o + r)] = g[(o + r, cidx)];
                    }
                }
            }
        }
        for (k, im) in net.images.iter().enumerate() {
            if let Some(o) = offset(blocks.centres[k]) {
                similarity_rows(o, &im.centre_in_map, &mut g);
            }
            if let Some(o) = offset(blocks.rotations[k]) {
                // rot_cam_from_map · Exp(δ) with δ = −ω.
                for r in 0..3 {
                    g[(o + r, 3 + r)] = -1.0;
                }
            }
        }
        let q = crate::covariance::constrained_cofactor(&normal, &g, &b)?;
        let cov = Covariance::from_dense(&q, &index);
        let result = net.statistics(&problem, &blocks, summary, &cov);
        for (dst, src) in self.points.iter_mut().zip(&net.points) {
            dst.position = src.position;
        }
        self.images = net.images;
        self.cameras = net.cameras;
        Ok(result)
    }

    /// Adjusts the network in place and returns its statistics.
    pub fn adjust(&mut self, options: &Options) -> Result<AdjustmentResult, BaError> {
        self.adjust_with_callback(options, &mut |_| {})
    }

    /// [`Network::adjust`], calling `callback` after every solver iteration
    /// ([`solve_with_callback`]; it only observes).
    pub fn adjust_with_callback(
        &mut self,
        options: &Options,
        callback: &mut (dyn FnMut(&IterationSummary) + Send),
    ) -> Result<AdjustmentResult, BaError> {
        let (mut problem, blocks) = self.build()?;
        let summary = solve_with_callback(&mut problem, options, callback)?;
        self.update_from(&problem, &blocks);
        let q = covariance_with_cross(&problem)?;
        Ok(self.statistics(&problem, &blocks, summary, &q))
    }

    fn statistics(
        &self,
        problem: &Problem,
        blocks: &NetworkBlocks,
        summary: Summary,
        q: &Covariance,
    ) -> AdjustmentResult {
        let group_cost = |g: GroupId| {
            summary
                .groups
                .iter()
                .find(|c| c.name == problem.group_name(g))
                .map(|c| (c.cost, c.num_residuals))
        };
        let (image_cost, image_n) = group_cost(blocks.image_group).unwrap_or((0.0, 0));
        let (control_cost, control_n) = group_cost(blocks.control_group).unwrap_or((0.0, 0));
        let (distance_cost, distance_n) = group_cost(blocks.distance_group).unwrap_or((0.0, 0));
        let (prior_cost, _) = group_cost(blocks.prior_group).unwrap_or((0.0, 0));
        let (ins_cost, ins_n) = blocks
            .boresight
            .as_ref()
            .and_then(|b| group_cost(b.group))
            .unwrap_or((0.0, 0));
        // A prior counts only the parameters it has a σ for.
        let prior_n: usize = self
            .io_priors
            .iter()
            .map(|p| p.sigma.iter().filter(|s| s.is_some()).count())
            .sum::<usize>()
            + 3 * self.centre_priors.len()
            + self
                .boresight
                .as_ref()
                .map_or(0, |b| b.num_prior_observations(self.num_strips()));
        let num_observations = image_n + control_n + distance_n + prior_n + ins_n;
        let num_unknowns = summary.num_effective_parameters;
        let redundancy = num_observations.saturating_sub(num_unknowns);
        let total = 2.0 * (image_cost + control_cost + distance_cost + prior_cost + ins_cost);
        let sigma0 = if redundancy > 0 {
            (total / redundancy as f64).sqrt()
        } else {
            f64::NAN
        };
        // Group σ0 as RMS of the normalised residuals (each group's share of vᵀPv over its count
        // scaled by the global redundancy ratio).
        let ratio = redundancy as f64 / num_observations.max(1) as f64;
        let sigma0_image = (2.0 * image_cost / (image_n as f64 * ratio)).sqrt();
        let sigma0_control =
            (control_n > 0).then(|| (2.0 * control_cost / (control_n as f64 * ratio)).sqrt());
        let s2 = sigma0 * sigma0;

        let mut camera_sigma = Vec::new();
        let mut camera_correlation = Vec::new();
        let mut estimated_io = Vec::new();
        for (cam, &id) in self.cameras.iter().zip(&blocks.cameras) {
            let free: Vec<usize> = (0..io::SIZE).filter(|&i| cam.estimate[i]).collect();
            let mut sig = [None; io::SIZE];
            let mut corr = DMatrix::zeros(free.len(), free.len());
            if let Some(c) = q.block(id) {
                for (a, &i) in free.iter().enumerate() {
                    sig[i] = Some((s2 * c[(a, a)]).sqrt());
                    for b in 0..free.len() {
                        corr[(a, b)] = c[(a, b)] / (c[(a, a)] * c[(b, b)]).sqrt();
                    }
                }
            }
            camera_sigma.push(sig);
            camera_correlation.push(corr);
            estimated_io.push(free);
        }
        let diag3 = |m: Option<DMatrix<f64>>| {
            m.map(|m| {
                [
                    (s2 * m[(0, 0)]).sqrt(),
                    (s2 * m[(1, 1)]).sqrt(),
                    (s2 * m[(2, 2)]).sqrt(),
                ]
            })
        };
        let image_sigma = (0..self.images.len())
            .map(|k| {
                (
                    diag3(q.block(blocks.rotations[k])).unwrap_or([0.0; 3]),
                    diag3(q.block(blocks.centres[k])).unwrap_or([0.0; 3]),
                )
            })
            .collect();
        let point_sigma = blocks
            .points
            .iter()
            .zip(&self.points)
            .map(|(&id, p)| {
                let c = q.block(id)?;
                let free: Vec<usize> = match p.kind {
                    PointKind::Datum { fixed } => (0..3).filter(|&a| !fixed[a]).collect(),
                    _ => vec![0, 1, 2],
                };
                let mut out = [0.0; 3];
                for (k, &axis) in free.iter().enumerate().take(c.nrows()) {
                    out[axis] = (s2 * c[(k, k)]).sqrt();
                }
                Some(out)
            })
            .collect();

        let mut residuals_mm = Vec::with_capacity(self.observations.len());
        let mut image_weights = Vec::with_capacity(self.observations.len());
        let mut sum2 = 0.0;
        for o in &self.observations {
            let im = &self.images[o.image];
            let res = ImagePoint {
                sensor_mm: o.sensor_mm,
                affinity: self.cameras[im.camera].affinity,
            };
            let qv = im.rot_cam_from_map.into_inner();
            let mut r = [0.0; 2];
            let ok = crate::residual::Residual::evaluate(
                &res,
                &[
                    self.cameras[im.camera].iop.as_slice(),
                    &[qv.w, qv.i, qv.j, qv.k],
                    im.centre_in_map.coords.as_slice(),
                    self.points[o.point].position.coords.as_slice(),
                ],
                &mut r,
                None,
            );
            if ok.is_err() {
                r = [f64::NAN; 2];
            }
            sum2 += r[0] * r[0] + r[1] * r[1];
            let s = (r[0] * r[0] + r[1] * r[1]) / (o.sigma_mm * o.sigma_mm);
            image_weights.push(self.image_loss.evaluate(s)[1]);
            residuals_mm.push(r);
        }
        let image_rms_mm = (sum2 / (2.0 * self.observations.len().max(1) as f64)).sqrt();
        AdjustmentResult {
            summary,
            num_observations,
            num_unknowns,
            redundancy,
            sigma0,
            sigma0_image,
            sigma0_control,
            camera_sigma,
            camera_correlation,
            estimated_io,
            image_sigma,
            point_sigma,
            residuals_mm,
            image_rms_mm,
            image_weights,
            boresight: self
                .boresight
                .as_ref()
                .zip(blocks.boresight.as_ref())
                .map(|(b, ids)| {
                    // The camera on the INS: the one of the first GPS/INS image.
                    let camera = self
                        .ins_observations
                        .first()
                        .and_then(|o| self.images.get(o.image))
                        .and_then(|im| {
                            Some((
                                *blocks.cameras.get(im.camera)?,
                                &self.cameras[im.camera].estimate,
                            ))
                        });
                    let mut est = b.estimate(problem, ids, q, s2, camera);
                    let common = common_attitude_covariance(
                        &self.ins_observations,
                        &est.boresight.rot_body_from_cam,
                    );
                    est.sigma_rotation_total = est
                        .sigma_rotation
                        .map(|s| [0, 1, 2].map(|k| (s[k] * s[k] + common[(k, k)]).sqrt()));
                    est
                }),
            reliability: observation_reliability(problem, blocks, q),
        }
    }
}

/// [`crate::reliability::reliability`] of every residual, labelled by what it observes; empty
/// when it cannot be computed (a cofactor without the cross blocks).
fn observation_reliability(
    problem: &Problem,
    blocks: &NetworkBlocks,
    q: &Covariance,
) -> Vec<ObservationReliability> {
    let (alpha, power) = RELIABILITY_DELTA0;
    let delta0 = crate::reliability::non_centrality(alpha, power);
    crate::reliability::reliability(problem, q, delta0)
        .map(|all| {
            all.into_iter()
                .map(|figures| ObservationReliability {
                    observed: blocks
                        .observed
                        .get(figures.residual.index())
                        .copied()
                        .unwrap_or(Observed::Prior),
                    figures,
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Three well-spread points for a minimal datum: the farthest from the centroid, the
/// farthest from that one, the farthest from the line through both.
fn spread_points(points: &[Point3<f64>]) -> Option<(usize, usize, usize)> {
    if points.len() < 3 {
        return None;
    }
    let centroid = points
        .iter()
        .fold(nalgebra::Vector3::zeros(), |s, p| s + p.coords)
        / points.len() as f64;
    let far = |from: &dyn Fn(&Point3<f64>) -> f64| {
        (0..points.len()).max_by(|&i, &j| from(&points[i]).total_cmp(&from(&points[j])))
    };
    let a = far(&|p| (p.coords - centroid).norm())?;
    let b = far(&|p| (p - points[a]).norm())?;
    let axis = (points[b] - points[a]).normalize();
    let c = far(&|p| axis.cross(&(p - points[a])).norm())?;
    (axis.cross(&(points[c] - points[a])).norm() > 0.0).then_some((a, b, c))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::camera::{io, sensor_point_from_ideal};
    use nalgebra::Vector3;

    /// A convergent network: 12 images on a ring (alternately rolled 90°) looking at a 3D field
    /// of 80 points; observations generated with the forward model and ±σ pseudo-noise.
    fn synthetic(sigma_mm: f64) -> (Network, Network) {
        let truth_iop = [8.0, 3.6, 2.7, 3e-3, -2e-5, 0.0, 1e-4, -5e-5, 0.0, 0.0];
        let mut truth = Network {
            cameras: vec![Camera {
                name: "test".into(),
                iop: truth_iop.into(),
                estimate: [
                    true, true, true, true, true, false, true, true, false, false,
                ],
                pixel_mm: [0.0032, 0.0032],
                affinity: Affinity::Additive,
            }],
            ..Network::default()
        };
        for k in 0..80u64 {
            let f = k as f64;
            let position = Point3::new((0.77 * f).sin(), (1.31 * f).cos(), 0.3 * (0.53 * f).sin());
            let kind = if k < 4 {
                PointKind::ControlFixed
            } else {
                PointKind::Tie
            };
            truth.points.push(ObjectPoint {
                id: k,
                position,
                reference: position,
                kind,
            });
        }
        for i in 0..12 {
            let a = i as f64 * std::f64::consts::TAU / 12.0;
            let centre = Vector3::new(3.0 * a.cos(), 3.0 * a.sin(), 2.0);
            let roll = if i % 2 == 1 {
                -std::f64::consts::FRAC_PI_2
            } else {
                0.0
            };
            let rot = orient_ins::rot_cam_from_map_looking_at(
                &centre,
                &Vector3::zeros(),
                &Vector3::z(),
                roll,
            )
            .unwrap();
            truth.images.push(Image {
                name: format!("im{i}"),
                camera: 0,
                rot_cam_from_map: UnitQuaternion::from_matrix(&rot),
                centre_in_map: Point3::from(centre),
            });
        }
        for (i, im) in truth.images.iter().enumerate() {
            for (j, p) in truth.points.iter().enumerate() {
                let pc = im.rot_cam_from_map * (p.position - im.centre_in_map);
                let ideal = [-truth_iop[0] * pc.x / pc.z, -truth_iop[0] * pc.y / pc.z];
                let exact = sensor_point_from_ideal(&truth_iop, ideal);
                let noise = sigma_mm * if (i * 7 + j * 3) % 2 == 0 { 1.0 } else { -1.0 };
                let sensor = [exact[0] + noise, exact[1] - noise];
                truth.observations.push(Observation {
                    image: i,
                    point: j,
                    sensor_mm: sensor,
                    sigma_mm,
                });
            }
        }
        let mut start = truth.clone();
        start.cameras[0].iop =
            InteriorOrientation([7.5, 3.5, 2.8, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        for (k, p) in start.points.iter_mut().enumerate() {
            if k >= 4 {
                p.position += Vector3::new(0.01, -0.01, 0.005);
            }
        }
        for im in &mut start.images {
            im.centre_in_map += Vector3::new(0.02, 0.01, -0.02);
            im.rot_cam_from_map =
                UnitQuaternion::from_scaled_axis(Vector3::new(0.005, -0.003, 0.004))
                    * im.rot_cam_from_map;
        }
        (truth, start)
    }

    #[test]
    fn self_calibration_recovers_the_camera_with_consistent_sigma() {
        let sigma = 0.0005;
        let (truth, mut net) = synthetic(sigma);
        let result = net
            .adjust(&Options {
                max_num_iterations: 100,
                ..Options::default()
            })
            .unwrap();
        assert!(
            result.summary.termination.is_converged(),
            "{}",
            result.summary.full_report()
        );
        assert_eq!(result.num_observations, 2 * 12 * 80);
        assert_eq!(result.num_unknowns, 7 + 12 * 6 + 76 * 3);
        // The ± pseudo-noise has RMS σ, so σ0 ≈ √(n/r).
        let expected = ((result.num_observations as f64) / result.redundancy as f64).sqrt();
        assert!(
            (result.sigma0 - expected).abs() < 0.15,
            "σ0 = {} (≈ {expected})",
            result.sigma0
        );
        for i in [io::C, io::XP, io::YP] {
            let err = (net.cameras[0].iop[i] - truth.cameras[0].iop[i]).abs();
            let s = result.camera_sigma[0][i].unwrap();
            assert!(
                err < 4.0 * s + 1e-9,
                "{}: error {err:.2e} σ {s:.2e}",
                io::NAMES[i]
            );
            assert!(s < 5e-3, "{}: σ {s}", io::NAMES[i]);
        }
        assert!(result.camera_sigma[0][io::K3].is_none(), "K3 fixed");
        let corr = &result.camera_correlation[0];
        for a in 0..corr.nrows() {
            assert!((corr[(a, a)] - 1.0).abs() < 1e-12);
        }
        assert!(result.point_sigma[0].is_none() && result.point_sigma[10].is_some());
        assert!(
            (result.image_rms_mm / sigma - (1.0 / expected)).abs() < 0.2 * expected,
            "{}",
            result.image_rms_mm
        );
    }

    #[test]
    fn parallel_images_over_a_plane_do_not_determine_the_focal_length() {
        let (_, mut net) = synthetic(0.0005);
        // Flatten the field and make every image a nadir view at one height.
        for p in &mut net.points {
            p.position.z = 0.0;
            p.reference = p.position;
        }
        for (i, im) in net.images.iter_mut().enumerate() {
            im.centre_in_map =
                Point3::new((i % 4) as f64 * 0.4 - 0.6, (i / 4) as f64 * 0.4 - 0.4, 3.0);
            im.rot_cam_from_map = UnitQuaternion::identity();
        }
        // Observations consistent with that geometry.
        let iop = net.cameras[0].iop;
        for o in &mut net.observations {
            let im = &net.images[o.image];
            let pc = im.rot_cam_from_map * (net.points[o.point].position - im.centre_in_map);
            let xy = [-iop[0] * pc.x / pc.z, -iop[0] * pc.y / pc.z];
            o.sensor_mm = [xy[0] + iop[io::XP], iop[io::YP] - xy[1]];
        }
        net.cameras[0].estimate = [
            true, false, false, true, true, true, false, false, false, false,
        ];
        let err = net.adjust(&Options::default()).unwrap_err().to_string();
        println!("{err}");
        assert!(err.contains("not determined"), "{err}");
        assert!(
            err.contains("camera `test` c"),
            "the focal length is named: {err}"
        );
    }

    #[test]
    fn sigma0_and_interior_orientation_do_not_depend_on_the_minimal_datum() {
        let (_, start) = synthetic(0.0005);
        let run = |a: usize, b: usize, c: usize| {
            let mut net = start.clone();
            net.set_minimal_datum(a, b, c).unwrap();
            let tight = Options {
                max_num_iterations: 200,
                function_tolerance: 1e-14,
                parameter_tolerance: 1e-14,
                ..Options::default()
            };
            let r = net.adjust(&tight).unwrap();
            (r, net.cameras[0].iop)
        };
        let (ra, ia) = run(0, 1, 2);
        let (rb, ib) = run(40, 55, 71);
        assert_eq!(ra.redundancy, rb.redundancy);
        assert_eq!(ra.num_unknowns, 7 + 12 * 6 + 80 * 3 - 7);
        assert!(
            (ra.sigma0 - rb.sigma0).abs() < 1e-9 * ra.sigma0,
            "{} vs {}",
            ra.sigma0,
            rb.sigma0
        );
        for i in 0..io::SIZE {
            assert!(
                (ia[i] - ib[i]).abs() <= 1e-8 * ia[i].abs().max(1e-6),
                "{}: {} vs {}",
                io::NAMES[i],
                ia[i],
                ib[i]
            );
            match (ra.camera_sigma[0][i], rb.camera_sigma[0][i]) {
                (Some(x), Some(y)) => {
                    assert!((x - y).abs() < 1e-6 * x, "σ {}: {x} vs {y}", io::NAMES[i])
                }
                (None, None) => {}
                other => panic!("{other:?}"),
            }
        }
        // Fully held datum points have no σ; the third reports σ 0 in its held coordinate.
        assert!(ra.point_sigma[0].is_none() && ra.point_sigma[1].is_none());
        let third = ra.point_sigma[2].unwrap();
        assert_eq!(third.iter().filter(|&&v| v == 0.0).count(), 1, "{third:?}");
    }

    #[test]
    fn a_scale_bar_sets_the_scale_and_a_prior_holds_its_parameter() {
        let (truth, mut net) = synthetic(0.0005);
        // Control with a wrong scale (× 1.5) and a loose σ: only the scale bar knows better.
        for p in net.points.iter_mut().take(4) {
            p.reference = Point3::from(p.reference.coords * 1.5);
            p.kind = PointKind::ControlWeighted { sigma: [0.05; 3] };
        }
        let (a, b) = (10, 60);
        let true_length = (truth.points[b].position - truth.points[a].position).norm();
        net.distances.push(DistanceObservation {
            a,
            b,
            distance: true_length,
            sigma: 1e-5,
        });
        let mut mean = truth.cameras[0].iop;
        mean[io::C] += 0.01;
        let mut sigma = [None; io::SIZE];
        sigma[io::C] = Some(1e-7);
        net.io_priors.push(IoPrior {
            camera: 0,
            mean,
            sigma,
        });
        let c0 = truth.images[3].centre_in_map;
        net.centre_priors.push(CentrePrior {
            image: 3,
            centre: [c0.x + 0.002, c0.y, c0.z],
            sigma: [1e-6; 3],
        });
        let r = net
            .adjust(&Options {
                max_num_iterations: 200,
                ..Options::default()
            })
            .unwrap();
        assert!(
            r.summary.termination.is_converged(),
            "{}",
            r.summary.termination
        );
        let (c, d) = (20, 70);
        let got = (net.points[d].position - net.points[c].position).norm();
        let want = (truth.points[d].position - truth.points[c].position).norm();
        assert!((got / want - 1.0).abs() < 1e-3, "scale {:.6}", got / want);
        assert!(
            (net.cameras[0].iop[io::C] - mean[io::C]).abs() < 1e-5,
            "c {}",
            net.cameras[0].iop[io::C]
        );
        assert_eq!(r.num_observations, 2 * 12 * 80 + 4 * 3 + 1 + 1 + 3);
        let held = net.images[3].centre_in_map;
        assert!(
            (held.x - (c0.x + 0.002)).abs() < 1e-5,
            "centre prior holds: {held}"
        );
        assert!(r.point_sigma[a].is_some(), "scale-bar points are estimated");
    }

    #[test]
    fn inner_constraints_keep_sigma0_and_io_and_minimise_the_point_trace() {
        let (_, start) = synthetic(0.0005);
        let tight = Options {
            max_num_iterations: 200,
            function_tolerance: 1e-14,
            parameter_tolerance: 1e-14,
            ..Options::default()
        };
        let mut minimal = start.clone();
        minimal.set_minimal_datum(40, 55, 71).unwrap();
        let rm = minimal.adjust(&tight).unwrap();
        let mut free = start.clone();
        let rf = free.adjust_free_network(&tight).unwrap();
        assert_eq!(rf.redundancy, rm.redundancy);
        assert!(
            (rf.sigma0 - rm.sigma0).abs() < 1e-9 * rm.sigma0,
            "{} vs {}",
            rf.sigma0,
            rm.sigma0
        );
        for i in 0..io::SIZE {
            let (a, b) = (free.cameras[0].iop[i], minimal.cameras[0].iop[i]);
            assert!(
                (a - b).abs() <= 1e-8 * a.abs().max(1e-6),
                "{}: {a} vs {b}",
                io::NAMES[i]
            );
            if let (Some(x), Some(y)) = (rf.camera_sigma[0][i], rm.camera_sigma[0][i]) {
                assert!((x - y).abs() < 1e-5 * x, "σ {}: {x} vs {y}", io::NAMES[i]);
            }
        }
        let trace = |r: &AdjustmentResult| -> f64 {
            r.point_sigma
                .iter()
                .flatten()
                .map(|s| s.iter().map(|v| v * v).sum::<f64>())
                .sum()
        };
        assert!(
            trace(&rf) < trace(&rm),
            "inner trace {} ≥ minimal {}",
            trace(&rf),
            trace(&rm)
        );
        // Inner constraints, translation part: the mean shift from the approximations vanishes.
        let shift = free
            .points
            .iter()
            .zip(&start.points)
            .fold(nalgebra::Vector3::zeros(), |s, (a, b)| {
                s + (a.position - b.position)
            })
            / free.points.len() as f64;
        assert!(shift.norm() < 1e-9, "mean shift {shift}");
    }
}
