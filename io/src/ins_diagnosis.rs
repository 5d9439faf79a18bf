//! `orient ins --diagnose`: the IMU–GNSS time offset and the mounting yaw of a data set
//! ([`orient_ins::diagnose`]) as a document — JSON (`--json`) and the text rendered from it.

use std::fmt::Write as _;

use orient_ins::diagnose::{diagnose, DiagnoseOptions, Estimate};
use serde::Serialize;

use crate::ins_processing::InsInput;

/// One estimate with its σ in the document.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct EstimateJson {
    pub value: f64,
    pub sigma: f64,
    pub windows: usize,
}

/// The document of `orient ins --diagnose`.
#[derive(Debug, Clone, Serialize)]
pub struct DiagnosisJson {
    /// [`crate::JSON_SCHEMA_VERSION`].
    pub schema_version: u32,
    pub imu_file: String,
    pub gnss_file: String,
    /// GNSS time stamps late against the IMU (s; `null`: too little turning).
    pub gnss_late_s: Option<EstimateJson>,
    /// Yaw of the IMU axes from the vehicle's about down (deg; +90: IMU x to the right;
    /// `null`: too little climbing).
    pub mounting_yaw_deg: Option<EstimateJson>,
}

fn json(e: Option<Estimate>, scale: f64) -> Option<EstimateJson> {
    e.map(|e| EstimateJson {
        value: e.value * scale,
        sigma: e.sigma * scale,
        windows: e.windows,
    })
}

/// Diagnoses the IMU and GNSS of `input` (its configuration's window).
pub fn diagnose_input(input: &InsInput) -> DiagnosisJson {
    let d = diagnose(
        &input.integration.ellipsoid,
        &input.imu,
        &input.fixes(),
        &DiagnoseOptions::default(),
    );
    DiagnosisJson {
        schema_version: crate::JSON_SCHEMA_VERSION,
        imu_file: input.imu_path.display().to_string(),
        gnss_file: input.gnss_path.display().to_string(),
        gnss_late_s: json(d.gnss_late_s, 1.0),
        mounting_yaw_deg: json(d.mounting_yaw, 1f64.to_degrees()),
    }
}

impl DiagnosisJson {
    /// The text report, rendered from this document.
    pub fn text(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(
            t,
            "orient ins --diagnose: {} against {}",
            self.imu_file, self.gnss_file
        );
        match &self.gnss_late_s {
            Some(e) => {
                let _ = writeln!(
                    t,
                    "time offset: the GNSS time stamps are {:.3} ± {:.3} s late against the IMU (GNSS course changes against the z gyro over {} windows){}",
                    e.value,
                    e.sigma,
                    e.windows,
                    if e.value.abs() > 3.0 * e.sigma {
                        " — significant: shift the GNSS times by −offset"
                    } else {
                        ""
                    }
                );
            }
            None => {
                let _ = writeln!(t, "time offset: not determinable (too little turning)");
            }
        }
        match &self.mounting_yaw_deg {
            Some(e) => {
                let _ = writeln!(
                    t,
                    "mounting: the IMU x axis is at {:.1} ± {:.1}° from the vehicle's forward, about down (climb against accelerometer tilt over {} windows){}",
                    e.value,
                    e.sigma,
                    e.windows,
                    if e.value.abs() > 3.0 * e.sigma.max(1.0) {
                        " — the body axes are not the vehicle's: rotate the IMU data"
                    } else {
                        ""
                    }
                );
            }
            None => {
                let _ = writeln!(t, "mounting: not determinable (too little climbing)");
            }
        }
        t
    }
}
