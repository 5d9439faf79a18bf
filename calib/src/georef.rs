//! Direct georeferencing (seed eq. 7): an image point and the GPS/INS exterior orientation with
//! the boresight give a ground point, without tie or control points, with its propagated σ.
//!
//! ```text
//! point_in_map = pos_ins + R_mb · (s · R_bc · p_cam + offset_in_body),   p_cam = (x̄, ȳ, −c)
//! ```
//!
//! `x̄, ȳ` are the corrected (distortion-free) image coordinates in mm with the origin at the
//! principal point, y up (DESIGN.md §3), `c` the principal distance in mm, `s` the scale that
//! puts the point on the surface: a height (monoplotting on a plane) or a DEM. Several images
//! of one point: [`crate::intersect`] on their rays ([`GeorefPose::ray`]).
//!
//! Propagation: the covariance of the ground point from the covariances of the INS position
//! (map), INS attitude (about the body axes, right perturbation `R_mb·Exp(ε)`), boresight
//! angles (about the camera axes, `R_bc·Exp(δ)`) and boresight offset (body), all independent,
//! through the Jacobian of the monoplotting function (central differences).

use nalgebra::{Matrix3, Point3, SMatrix, Vector3};
use orient_ins::exp_so3;

use crate::CalibError;

/// The GPS/INS pose of one exposure and the boresight calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeorefPose {
    pub pos_ins_in_map: Point3<f64>,
    pub rot_map_from_body: Matrix3<f64>,
    pub rot_body_from_cam: Matrix3<f64>,
    pub offset_in_body: Vector3<f64>,
}

/// Standard deviations of the georeferencing inputs (per axis).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GeorefSigma {
    /// INS position, map axes (m).
    pub position: Vector3<f64>,
    /// INS attitude, about the body axes (rad).
    pub attitude: Vector3<f64>,
    /// Boresight angles, about the camera axes (rad).
    pub boresight: Vector3<f64>,
    /// Boresight offset, body axes (m).
    pub offset: Vector3<f64>,
}

impl GeorefPose {
    /// The projection centre `X0 = pos_ins + R_mb · offset`.
    pub fn projection_centre(&self) -> Point3<f64> {
        self.pos_ins_in_map + self.rot_map_from_body * self.offset_in_body
    }

    /// `R_mc = R_mb · R_bc`.
    pub fn rot_map_from_cam(&self) -> Matrix3<f64> {
        self.rot_map_from_body * self.rot_body_from_cam
    }

    /// The ray of a corrected image point `(x̄, ȳ)` (mm) with principal distance `c` (mm): the
    /// projection centre and the unit direction in map.
    pub fn ray(&self, image_mm: [f64; 2], c_mm: f64) -> (Point3<f64>, Vector3<f64>) {
        let p_cam = Vector3::new(image_mm[0], image_mm[1], -c_mm);
        (
            self.projection_centre(),
            (self.rot_map_from_cam() * p_cam).normalize(),
        )
    }

    /// The point of the ray at map height `z` (monoplotting on a horizontal plane).
    pub fn monoplot_height(
        &self,
        image_mm: [f64; 2],
        c_mm: f64,
        z: f64,
    ) -> Result<Point3<f64>, CalibError> {
        let (origin, dir) = self.ray(image_mm, c_mm);
        if dir.z.is_nan() || dir.z.abs() <= 1e-9 {
            return Err(CalibError::DegenerateRays);
        }
        let s = (z - origin.z) / dir.z;
        if !(s > 0.0 && s.is_finite()) {
            return Err(CalibError::BehindCamera { count: 1, total: 1 });
        }
        Ok(origin + dir * s)
    }

    /// The point of the ray on the surface `z = dem(x, y)` (fixed-point iteration from the
    /// plane through the nadir height; fails when it does not converge to 1 mm in 50 steps).
    pub fn monoplot_dem(
        &self,
        image_mm: [f64; 2],
        c_mm: f64,
        dem: &dyn Fn(f64, f64) -> f64,
    ) -> Result<Point3<f64>, CalibError> {
        let x0 = self.projection_centre();
        let mut p = self.monoplot_height(image_mm, c_mm, dem(x0.x, x0.y))?;
        for iterations in 0..50 {
            let next = self.monoplot_height(image_mm, c_mm, dem(p.x, p.y))?;
            let moved = (next - p).norm();
            p = next;
            if moved < 1e-3 {
                return Ok(p);
            }
            if iterations == 49 {
                return Err(CalibError::NotConverged {
                    iterations: 50,
                    rms: moved,
                });
            }
        }
        Ok(p)
    }

    /// The pose with the 12 input errors applied: position (3), attitude (3), boresight
    /// angles (3), offset (3).
    fn perturbed(&self, e: &SMatrix<f64, 12, 1>) -> GeorefPose {
        let v = |k: usize| Vector3::new(e[k], e[k + 1], e[k + 2]);
        GeorefPose {
            pos_ins_in_map: self.pos_ins_in_map + v(0),
            rot_map_from_body: self.rot_map_from_body * exp_so3(&v(3)),
            rot_body_from_cam: self.rot_body_from_cam * exp_so3(&v(6)),
            offset_in_body: self.offset_in_body + v(9),
        }
    }

    /// Seed eq. 7 with a known scale `s` (the object distance over `c`):
    /// `pos_ins + R_mb (s R_bc p_cam + offset)`.
    pub fn point_at_scale(&self, image_mm: [f64; 2], c_mm: f64, scale: f64) -> Point3<f64> {
        let p_cam = Vector3::new(image_mm[0], image_mm[1], -c_mm);
        self.pos_ins_in_map
            + self.rot_map_from_body
                * (self.rot_body_from_cam * p_cam * scale + self.offset_in_body)
    }

    /// The covariance (map, m²) of `georeference(pose)` propagated from `sigma` through the
    /// Jacobian by central differences (steps 1e-6 m, 1e-8 rad).
    pub fn covariance_of(
        &self,
        sigma: &GeorefSigma,
        georeference: impl Fn(&GeorefPose) -> Result<Point3<f64>, CalibError>,
    ) -> Result<Matrix3<f64>, CalibError> {
        let sig = [
            sigma.position,
            sigma.attitude,
            sigma.boresight,
            sigma.offset,
        ];
        let mut jac = SMatrix::<f64, 3, 12>::zeros();
        for k in 0..12 {
            let h = if (3..9).contains(&k) { 1e-8 } else { 1e-6 };
            let mut e = SMatrix::<f64, 12, 1>::zeros();
            e[k] = h;
            let plus = georeference(&self.perturbed(&e))?;
            e[k] = -h;
            let minus = georeference(&self.perturbed(&e))?;
            jac.set_column(k, &((plus - minus) / (2.0 * h)));
        }
        let mut input = SMatrix::<f64, 12, 12>::zeros();
        for (g, s) in sig.iter().enumerate() {
            for a in 0..3 {
                input[(3 * g + a, 3 * g + a)] = s[a] * s[a];
            }
        }
        Ok(jac * input * jac.transpose())
    }

    /// Monoplotting on height `z` with the covariance (map, m²) propagated from `sigma`.
    pub fn monoplot_height_with_covariance(
        &self,
        image_mm: [f64; 2],
        c_mm: f64,
        z: f64,
        sigma: &GeorefSigma,
    ) -> Result<(Point3<f64>, Matrix3<f64>), CalibError> {
        let point = self.monoplot_height(image_mm, c_mm, z)?;
        let cov = self.covariance_of(sigma, |p| p.monoplot_height(image_mm, c_mm, z))?;
        Ok((point, cov))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nadir(height: f64) -> GeorefPose {
        // Camera looking down (cam z up), body level, heading north: R_bc = diag(1, −1, −1)
        // maps cam to body FRD; map ENU from body FRD at heading 0: x_b → N, y_b → E, z_b → −U.
        let rot_map_from_body = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
        GeorefPose {
            pos_ins_in_map: Point3::new(100.0, 200.0, height),
            rot_map_from_body,
            rot_body_from_cam: Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)),
            offset_in_body: Vector3::new(0.0, 0.0, 0.5),
        }
    }

    #[test]
    fn nadir_image_centre_lands_below_the_camera() {
        let pose = nadir(300.0);
        let p = pose.monoplot_height([0.0, 0.0], 50.0, 0.0).unwrap();
        assert!((p - Point3::new(100.0, 200.0, 0.0)).norm() < 1e-9, "{p}");
        // 10 mm right in the image at scale 299.5 / 50 (the offset puts the centre 0.5 m lower).
        let q = pose.monoplot_height([10.0, 0.0], 50.0, 0.0).unwrap();
        let scale = 299.5 / 50.0;
        assert!((q - p).norm() - 10.0 * scale < 1e-9);
        // The DEM version on a flat DEM agrees; on a slope it lands on the slope.
        let flat = pose.monoplot_dem([10.0, 5.0], 50.0, &|_, _| 0.0).unwrap();
        let plane = pose.monoplot_height([10.0, 5.0], 50.0, 0.0).unwrap();
        assert!((flat - plane).norm() < 1e-9);
        let slope = |x: f64, _y: f64| 0.05 * (x - 100.0);
        let s = pose.monoplot_dem([10.0, 5.0], 50.0, &slope).unwrap();
        assert!((s.z - slope(s.x, s.y)).abs() < 1e-3, "{s}");
        assert!(
            pose.monoplot_height([0.0, 0.0], 50.0, 400.0).is_err(),
            "above the camera"
        );
    }

    #[test]
    fn propagated_sigma_is_the_lever_of_the_angles() {
        let pose = nadir(300.0);
        let arcsec = 1.0 / 206_264.806;
        let sigma = GeorefSigma {
            attitude: Vector3::repeat(10.0 * arcsec),
            ..GeorefSigma::default()
        };
        let (_, cov) = pose
            .monoplot_height_with_covariance([0.0, 0.0], 50.0, 0.0, &sigma)
            .unwrap();
        // At the nadir a roll or pitch of 10″ turns the INS, offset and ray together about the
        // INS centre: the point moves by 300 m × 10″ horizontally.
        let expected = 300.0 * 10.0 * arcsec;
        assert!((cov[(0, 0)].sqrt() - expected).abs() < 1e-6 * expected.max(1.0));
        assert!((cov[(1, 1)].sqrt() - expected).abs() < 1e-6 * expected.max(1.0));
        assert!(cov[(2, 2)].sqrt() < 1e-6);
        // An offset σ passes through one to one.
        let sigma = GeorefSigma {
            offset: Vector3::repeat(0.02),
            ..GeorefSigma::default()
        };
        let (_, cov) = pose
            .monoplot_height_with_covariance([0.0, 0.0], 50.0, 0.0, &sigma)
            .unwrap();
        assert!(
            (cov[(0, 0)].sqrt() - 0.02).abs() < 1e-6 && (cov[(1, 1)].sqrt() - 0.02).abs() < 1e-6
        );
        // Height from a vertical offset error does not move the point on a plane of given height.
        assert!(cov[(2, 2)].sqrt() < 1e-6);
    }
}
