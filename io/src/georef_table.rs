//! The results of `orient georef` as a CSV table and a JSON document.
//!
//! CSV: `id,kind,method,rays,image,x,y,z,sx,sy,sz,dx,dy,dz` (map m; `dx…` = estimate −
//! reference for control and check points, empty otherwise; `image` for a monoplotted
//! observation). JSON: [`GeorefDocument`] (keys in `docs/json-schema.md`).

use std::fmt::Write as _;

use orient_calib::georef::points::{GeorefErrorSummary, GeorefPoints, GeorefRow};
use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The image name of a monoplotted row.
fn image_of<'a>(r: &GeorefRow, image_names: &'a [String]) -> Option<&'a str> {
    r.image.and_then(|k| image_names.get(k)).map(String::as_str)
}

/// The CSV table of `rows` (see the module doc).
pub fn georef_csv(rows: &[GeorefRow], image_names: &[String]) -> String {
    let mut s = String::from("id,kind,method,rays,image,x,y,z,sx,sy,sz,dx,dy,dz\n");
    for r in rows {
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.id,
            r.kind,
            r.method,
            r.rays,
            image_of(r, image_names).unwrap_or(""),
            r.point.x,
            r.point.y,
            r.point.z,
            r.sigma[0],
            r.sigma[1],
            r.sigma[2]
        );
        match r.delta {
            Some(d) => {
                let _ = writeln!(s, ",{},{},{}", d.x, d.y, d.z);
            }
            None => s.push_str(",,,\n"),
        }
    }
    s
}

/// What was georeferenced with what, for the document's header.
#[derive(Debug, Clone, Copy)]
pub struct GeorefInputs<'a> {
    /// The project file.
    pub project: &'a str,
    pub orientations: &'a str,
    pub calibration: &'a str,
    pub surface: &'a str,
}

/// The result document of `orient georef` (`--json`, `georef.json`), the text report rendered
/// from it ([`GeorefDocument::text`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeorefDocument {
    /// [`crate::JSON_SCHEMA_VERSION`].
    pub schema_version: u32,
    pub project: String,
    /// What was read (text): orientations, calibration, surface.
    pub orientations: String,
    pub calibration: String,
    pub surface: String,
    pub num_results: usize,
    pub num_intersected: usize,
    pub num_monoplotted: usize,
    pub skipped_single_ray: usize,
    /// Per kind with references (`check`, `control`).
    pub summary: BTreeMap<String, ErrorSummaryDocument>,
    pub points: Vec<GeorefPointDocument>,
}

/// Errors against the references of one kind of point (map axes, m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorSummaryDocument {
    pub n: usize,
    pub rms_error_m: [f64; 3],
    pub rms_sigma_m: [f64; 3],
    pub rms_error_over_sigma: [f64; 3],
}

/// One georeferenced point (map, m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeorefPointDocument {
    pub id: u64,
    pub kind: String,
    /// `intersection` or `monoplot`.
    pub method: String,
    pub rays: usize,
    /// The image of a monoplotted observation.
    pub image: Option<String>,
    pub x_m: f64,
    pub y_m: f64,
    pub z_m: f64,
    pub sigma_m: [f64; 3],
    /// Estimate − reference (control and check points).
    pub delta_m: Option<[f64; 3]>,
}

impl GeorefDocument {
    /// The document of `points` with their error `summaries` ([`orient_calib::georef::points::error_summaries`]).
    pub fn new(
        inputs: &GeorefInputs<'_>,
        points: &GeorefPoints,
        summaries: &[(&str, GeorefErrorSummary)],
        image_names: &[String],
    ) -> Self {
        let rows = &points.rows;
        let num_intersected = rows.iter().filter(|r| r.method == "intersection").count();
        GeorefDocument {
            schema_version: crate::JSON_SCHEMA_VERSION,
            project: inputs.project.to_string(),
            orientations: inputs.orientations.to_string(),
            calibration: inputs.calibration.to_string(),
            surface: inputs.surface.to_string(),
            num_results: rows.len(),
            num_intersected,
            num_monoplotted: rows.len() - num_intersected,
            skipped_single_ray: points.skipped_single_ray,
            summary: summaries
                .iter()
                .map(|(kind, s)| {
                    (
                        kind.to_string(),
                        ErrorSummaryDocument {
                            n: s.n,
                            rms_error_m: s.rms_error,
                            rms_sigma_m: s.rms_sigma,
                            rms_error_over_sigma: s.rms_normalised,
                        },
                    )
                })
                .collect(),
            points: rows
                .iter()
                .map(|r| GeorefPointDocument {
                    id: r.id,
                    kind: r.kind.to_string(),
                    method: r.method.to_string(),
                    rays: r.rays,
                    image: image_of(r, image_names).map(str::to_string),
                    x_m: r.point.x,
                    y_m: r.point.y,
                    z_m: r.point.z,
                    sigma_m: r.sigma,
                    delta_m: r.delta.map(|d| d.into()),
                })
                .collect(),
        }
    }

    /// The text summary: inputs, counts, and per kind the RMS error, σ and error/σ.
    pub fn text(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(t, "orient georef: {}", self.project);
        let _ = writeln!(t, "orientations: {}", self.orientations);
        let _ = writeln!(t, "calibration: {}", self.calibration);
        let _ = writeln!(t, "surface: {}", self.surface);
        let skipped = self.skipped_single_ray;
        let _ = writeln!(
            t,
            "{} results: {} points intersected, {} observations monoplotted{}",
            self.num_results,
            self.num_intersected,
            self.num_monoplotted,
            if skipped > 0 {
                format!(", {skipped} single-ray points skipped (no surface)")
            } else {
                String::new()
            }
        );
        for (kind, s) in &self.summary {
            let [e, sg, q] = [s.rms_error_m, s.rms_sigma_m, s.rms_error_over_sigma];
            let _ = write!(
                t,
                "{kind} points ({} results)          E        N        H\n  RMS error (m)        {:8.4} {:8.4} {:8.4}\n  RMS σ (m)            {:8.4} {:8.4} {:8.4}\n  RMS error/σ          {:8.2} {:8.2} {:8.2}\n",
                s.n, e[0], e[1], e[2], sg[0], sg[1], sg[2], q[0], q[1], q[2]
            );
        }
        t
    }
}

/// The folder of `orient georef --out DIR`: `ground_points.csv` ([`georef_csv`]),
/// `georef.json` (the `--json` document) and `report.txt`, each written atomically after all
/// are rendered. Returns the paths written.
///
/// # Errors
/// [`IoError::Write`] naming the folder or the file.
pub fn write_georef_outputs(
    dir: &std::path::Path,
    table: &str,
    json: &str,
    report: &str,
) -> Result<Vec<std::path::PathBuf>, crate::IoError> {
    std::fs::create_dir_all(dir).map_err(|source| crate::IoError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let files = [
        ("ground_points.csv", table.to_string()),
        ("georef.json", format!("{json}\n")),
        ("report.txt", report.to_string()),
    ];
    let mut written = Vec::new();
    for (name, text) in files {
        let path = dir.join(name);
        crate::write_atomically(&path, text.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}
