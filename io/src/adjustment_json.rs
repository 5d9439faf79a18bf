//! The system calibration of an adjustment's JSON document read back (`orient georef
//! --calibration`): the [`SystemCalibrationDocument`] keys of an `orient adjust --json` /
//! `adjustment.json` document and the first camera's IO, deserialised with the same structs
//! that wrote them ([`crate::adjustment_document`]).

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use orient_ba::models::camera::{io, InteriorOrientation};
use orient_ba::models::network::Camera;
use orient_ba::models::sensor_orientation::Mounting;
use orient_calib::georef::points::exposure_poses;
use orient_calib::georef::{GeorefPose, GeorefSigma};
use orient_ins::sampling::LocalNavSample;
use orient_ins::{exp_so3, ARCSEC};
use serde::Deserialize;

use crate::adjustment_document::SystemCalibrationDocument;
use crate::io_values::IoValues;
use crate::IoError;

/// A system calibration read back from an adjustment's JSON document.
#[derive(Debug, Clone, PartialEq)]
pub struct SystemCalibrationFile {
    pub rot_body_from_cam: Matrix3<f64>,
    pub offset_in_body: Vector3<f64>,
    /// `t_ins = t_camera + dt` (s).
    pub time_offset: f64,
    /// σ of the boresight angles (rad, cam axes) and of the offset (m, body); 0 when absent.
    pub sigma_boresight: Vector3<f64>,
    pub sigma_offset: Vector3<f64>,
    /// The adjusted camera's IO ([`io`] order, mm) and the σ of c, xp, yp (mm).
    pub io: Option<(InteriorOrientation, [f64; 3])>,
    /// The file's `mounting`, else the one the caller assumed.
    pub mounting: Mounting,
    /// One line for reports: the file, the boresight about the mounting, offset, time offset.
    pub description: String,
}

impl SystemCalibrationFile {
    /// The nominal calibration: `mounting`, zero offset and time offset with σ 0, no camera.
    pub fn nominal(mounting: Mounting) -> Self {
        Self {
            rot_body_from_cam: mounting.rot_body_from_cam(),
            offset_in_body: Vector3::zeros(),
            time_offset: 0.0,
            sigma_boresight: Vector3::zeros(),
            sigma_offset: Vector3::zeros(),
            io: None,
            mounting,
            description: format!(
                "nominal: mounting {}, offset 0, time offset 0 (σ 0), the project's camera",
                mounting.name()
            ),
        }
    }
}

impl SystemCalibrationFile {
    /// `camera` with the file's IO, and the σ of c, xp, yp (mm; 0 without the file's camera).
    pub fn camera(&self, camera: &Camera) -> (Camera, [f64; 3]) {
        let mut camera = camera.clone();
        match self.io {
            Some((iop, sigma)) => {
                camera.iop = iop;
                (camera, sigma)
            }
            None => (camera, [0.0; 3]),
        }
    }

    /// The georeferencing pose and σ of every exposure of `samples` with this calibration
    /// ([`orient_calib::georef::points::exposure_poses`]).
    pub fn exposure_poses(&self, samples: &[LocalNavSample]) -> Vec<(GeorefPose, GeorefSigma)> {
        exposure_poses(
            samples,
            &self.rot_body_from_cam,
            &self.offset_in_body,
            self.time_offset,
            &self.sigma_boresight,
            &self.sigma_offset,
        )
    }
}

/// What `orient georef` reads of an adjustment document: the schema version, the system
/// calibration and the cameras' IO with σ (the other keys are ignored).
#[derive(Deserialize)]
struct CalibrationSource {
    #[serde(default)]
    schema_version: Option<u32>,
    #[serde(flatten)]
    system: SystemCalibrationDocument,
    #[serde(default)]
    cameras: Vec<CameraIo>,
}

/// A camera's IO and σ of an adjustment document.
#[derive(Deserialize)]
struct CameraIo {
    #[serde(flatten)]
    io: IoValues<f64>,
    sigma: Option<IoValues<Option<f64>>>,
}

fn invalid(file: &Path, field: &str, message: impl Into<String>) -> IoError {
    IoError::Invalid {
        file: file.display().to_string(),
        field: field.to_string(),
        message: message.into(),
    }
}

/// Reads the system calibration of an `orient adjust --json` document (`adjustment.json` of
/// `--out`, or `--save-json`); `mounting` is the one assumed when the file names none. A
/// document without GNSS/INS, or of a later schema version, is refused.
///
/// # Errors
/// [`IoError`] naming the file and the key (with line and column for a JSON error): not JSON,
/// no `boresight_arcsec` or `lever_arm_m`, a value that is not finite, a matrix that is not a
/// rotation, an IO key missing from a camera.
pub fn read_system_calibration(
    path: &Path,
    mounting: Mounting,
) -> Result<SystemCalibrationFile, IoError> {
    let text = crate::text::read_text(path)?;
    let mut de = serde_json::Deserializer::from_str(&text);
    let source: CalibrationSource = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let field = match e.path().to_string() {
            p if p == "." => "(document)".to_string(),
            p => p,
        };
        let inner = e.into_inner();
        let message = if inner
            .to_string()
            .contains("missing field `boresight_arcsec`")
        {
            format!("{inner}: not an `orient adjust` JSON output with GNSS/INS")
        } else {
            inner.to_string()
        };
        invalid(path, &field, message)
    })?;
    if let Some(v) = source
        .schema_version
        .filter(|v| *v > crate::JSON_SCHEMA_VERSION)
    {
        return Err(invalid(
            path,
            "schema_version",
            format!(
                "schema version {v}, this orient reads up to {}",
                crate::JSON_SCHEMA_VERSION
            ),
        ));
    }
    let system = &source.system;
    let finite3 = |v: [f64; 3], key: &str| match v.iter().all(|x| x.is_finite()) {
        true => Ok(v),
        false => Err(invalid(path, key, "expected 3 finite numbers")),
    };
    let mounting = match &system.mounting {
        Some(name) => name
            .parse::<Mounting>()
            .map_err(|e| invalid(path, "mounting", e))?,
        None => mounting,
    };
    let rot = match system.rot_body_from_cam {
        Some(rows) => {
            let m = Matrix3::from_fn(|r, c| rows[r][c]);
            if !m.iter().all(|v| v.is_finite())
                || (m.transpose() * m - Matrix3::identity()).amax() > 1e-6
                || m.determinant() < 0.0
            {
                return Err(invalid(path, "rot_body_from_cam", "not a rotation matrix"));
            }
            m
        }
        None => {
            let delta = finite3(system.boresight_arcsec, "boresight_arcsec")?;
            mounting.rot_body_from_cam() * exp_so3(&(Vector3::from(delta) / ARCSEC))
        }
    };
    let offset = finite3(system.lever_arm_m, "lever_arm_m")?;
    let time_offset = system.time_offset_s;
    if !time_offset.is_finite() {
        return Err(invalid(path, "time_offset_s", "not a finite number"));
    }
    let sb = finite3(
        system.boresight_arcsec_sigma.unwrap_or([0.0; 3]),
        "boresight_arcsec_sigma",
    )?;
    let so = finite3(
        system.lever_arm_m_sigma.unwrap_or([0.0; 3]),
        "lever_arm_m_sigma",
    )?;
    let io = source.cameras.first().map(|cam| {
        let sigma = |i: usize| cam.sigma.and_then(|s| s.0[i]).unwrap_or(0.0);
        (
            InteriorOrientation::from(cam.io),
            [sigma(io::C), sigma(io::XP), sigma(io::YP)],
        )
    });
    let angles = mounting.angles_of(&rot);
    let description = format!(
        "{}: boresight {:+.1} {:+.1} {:+.1}″ about the cam axes of mounting {}, offset \
         {:+.4} {:+.4} {:+.4} m, time offset {:+.3} ms{}",
        path.display(),
        angles[0] * ARCSEC,
        angles[1] * ARCSEC,
        angles[2] * ARCSEC,
        mounting.name(),
        offset[0],
        offset[1],
        offset[2],
        time_offset * 1e3,
        if io.is_some() {
            ", the adjusted camera"
        } else {
            ""
        }
    );
    Ok(SystemCalibrationFile {
        rot_body_from_cam: rot,
        offset_in_body: Vector3::from(offset),
        time_offset,
        sigma_boresight: Vector3::from(sb) / ARCSEC,
        sigma_offset: Vector3::from(so),
        io,
        mounting,
        description,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(name: &str, text: &str) -> Result<SystemCalibrationFile, IoError> {
        let dir = std::env::temp_dir().join(format!("orient-io-adjustment-json-{name}"));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("adjustment.json");
        std::fs::write(&path, text).unwrap();
        read_system_calibration(&path, Mounting::default())
    }

    /// A version-1 document (IO keys `k1`…, no `mounting_source`) reads, its camera included.
    #[test]
    fn version_1_document_reads() {
        let text = r#"{"schema_version": 1, "sigma0": 1.0, "mounting": "nadir-y-forward",
            "boresight_arcsec": [10, -20, 30], "lever_arm_m": [0.1, 0.2, 0.3],
            "lever_arm_m_sigma": [0.01, 0.01, 0.02], "time_offset_s": 0.001,
            "cameras": [{"name": "c", "c_mm": 50, "xp_mm": 18, "yp_mm": 12, "k1": 1e-5,
              "k2": 0, "k3": 0, "p1": 0, "p2": 0, "b1": 0, "b2": 0,
              "sigma": {"c_mm": 0.002, "xp_mm": null, "yp_mm": 0.001, "k1": null, "k2": null,
              "k3": null, "p1": null, "p2": null, "b1": null, "b2": null}}]}"#;
        let cal = read("v1", text).unwrap();
        let (iop, sigma) = cal.io.unwrap();
        assert_eq!(iop[io::K1], 1e-5);
        assert_eq!(sigma, [0.002, 0.0, 0.001]);
        assert_eq!(cal.offset_in_body, Vector3::new(0.1, 0.2, 0.3));
        assert_eq!(cal.mounting.name(), "nadir-y-forward");
        let angles = cal.mounting.angles_of(&cal.rot_body_from_cam) * ARCSEC;
        assert!(
            (angles - Vector3::new(10.0, -20.0, 30.0)).amax() < 1e-9,
            "{angles}"
        );
    }

    #[test]
    fn errors_name_the_key() {
        let e = read("nolever", r#"{"boresight_arcsec": [0, 0, 0]}"#).unwrap_err();
        assert!(e.to_string().contains("lever_arm_m"), "{e}");
        let e = read("nobore", r#"{"sigma0": 1, "lever_arm_m": [0, 0, 0]}"#).unwrap_err();
        assert!(
            e.to_string()
                .contains("not an `orient adjust` JSON output with GNSS/INS"),
            "{e}"
        );
        let e = read(
            "badrot",
            r#"{"boresight_arcsec": [0, 0, 0], "lever_arm_m": [0, 0, 0],
                "rot_body_from_cam": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}"#,
        )
        .unwrap_err();
        assert!(e.to_string().contains("rot_body_from_cam"), "{e}");
        let e = read(
            "camkey",
            r#"{"boresight_arcsec": [0, 0, 0], "lever_arm_m": [0, 0, 0],
                "cameras": [{"c_mm": 50}]}"#,
        )
        .unwrap_err();
        assert!(e.to_string().contains("cameras[0]"), "{e}");
        assert!(e.to_string().contains("xp_mm"), "{e}");
        let e = read(
            "future",
            r#"{"schema_version": 99, "boresight_arcsec": [0, 0, 0], "lever_arm_m": [0, 0, 0]}"#,
        )
        .unwrap_err();
        assert!(e.to_string().contains("schema version 99"), "{e}");
    }
}
