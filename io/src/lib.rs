//! # orient-io — file formats of orient
//!
//! This crate holds the readers and writers of every file format orient consumes or produces,
//! and nothing else (DESIGN.md §2): no numerics, no solver, no geometry. A reader turns a file
//! into the data types of the library crates (`orient-ba`, `orient-ins`, `orient-calib`); a
//! writer does the reverse. Units other than SI/radians (degrees, mm, pixels, …) may appear in
//! files and are converted here, at the edge.
//!
//! Conventions of every format in this crate:
//!
//! * **Errors name file, line and field.** All functions return [`IoError`]; a malformed input
//!   gives [`IoError::Parse`], whose message is one line, for example
//!
//!   ```text
//!   problem.txt:31845: field `camera[0].phi_x`: expected a number, found `abc`
//!   ```
//! * **No panic on user data**: truncated files, non-numbers, NaN/inf, out-of-range indices and
//!   hostile headers (huge counts) are errors, and nothing is allocated from a count before
//!   the file is known to contain that much data.
//! * **Writers are atomic**: they write a temporary file in the target's directory and rename
//!   it, so a failure never leaves a half-written file; floating-point values are written with
//!   17 significant digits and read back bit-exactly.
//!
//! Formats:
//!
//! * [`bal`] — "Bundle Adjustment in the Large" problem files
//!   ([`orient_ba::models::bal::BalProblem`]).
//! * [`dbat`] — DBAT script projects (XML + CSV tables: control/check points, images, image
//!   points, prior EO, cameras, operations), read into plain structs that mirror the files.
//! * [`photomodeler`] — PhotoModeler "Bundle Soln" text exports, PhotoModeler 2D/3D point
//!   tables, and the control-point files beside them.
//! * [`dbat_network`], [`pm_network`] — those projects as an adjustment `Network`.
//! * [`dbat_write`] — writing DBAT script projects (XML, camera document, tables) that
//!   [`dbat`] reads back; [`dbat_camera`] — one camera as a DBAT camera XML document.
//! * [`output_dir`] — the `--out DIR` folder of `orient adjust` / `orient calibrate`:
//!   [`orientations_csv`], [`points_csv`], [`points_ply`], [`residuals_csv`], the calibration
//!   in the [`interchange`] formats and DBAT's, the JSON document and the report.
//! * [`detections_csv`], [`detection_overlay`] — `orient detect --out DIR`: the detections of
//!   an image as CSV (pixel convention in its header) and as an overlay PNG.
//! * [`dem`] — digital elevation models as ESRI ASCII grids (`.asc`), with bilinear heights.
//! * [`kfgins`] — KF-GINS / i2Nav text files: IMU increments, GNSS fixes, the navigation
//!   output, and the YAML configuration.
//! * [`output_folder`] — an output folder written as a whole (staged, refused when not empty
//!   unless overwriting is asked for).
//! * [`sbet`] — Applanix SBET and SMRMSG binary trajectories (velocities stored in the
//!   wander frame, z up; `SbetRecord::vel_in_ned` rotates them by the wander angle).

pub mod adjustment_document;
pub mod adjustment_json;
mod adjustment_report;
pub mod bal;
pub mod bal_document;
pub mod calibration_json;
mod csv_table;
pub mod dbat;
pub mod dbat_camera;
pub mod dbat_network;
pub mod dbat_write;
pub mod dem;
pub mod detection_overlay;
pub mod detections_csv;
pub mod error;
pub mod exposures;
pub mod exposures_write;
pub mod georef_table;
pub mod html_report;
pub mod ins_data_set;
pub mod ins_diagnosis;
pub mod ins_poses;
pub mod ins_processing;
pub mod interchange;
pub mod io_values;
pub mod kfgins;
pub mod kfgins_filter;
pub mod orientations_csv;
pub mod output_dir;
pub mod output_folder;
pub mod photomodeler;
pub mod pm_network;
pub mod points_csv;
pub mod points_ply;
pub mod residuals_csv;
pub mod sbet;
pub mod target_range_file;
#[cfg(test)]
mod test_support;
mod text;
pub mod user_crs;
mod xml;

pub use error::IoError;

/// The version of the JSON documents of `--json` (the `schema_version` key of each), described
/// key by key in `docs/json-schema.md` (`orient schema`). Raised when a key changes meaning or
/// is removed.
pub const JSON_SCHEMA_VERSION: u32 = 2;

use std::ffi::OsString;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `contents` to `path` atomically: to a new temporary file in the same directory
/// (`.{name}.{pid}.{n}.tmp`), flushed to disk, then renamed over `path`. On any failure the
/// temporary file is removed and `path` is left as it was.
pub fn write_atomically(path: &Path, contents: &[u8]) -> Result<(), IoError> {
    let write_error = |source| IoError::Write {
        path: path.to_path_buf(),
        source,
    };
    let name = path.file_name().ok_or_else(|| {
        write_error(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the path does not end in a file name",
        ))
    })?;
    let dir = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };

    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let mut created = None;
    for _ in 0..100 {
        let mut tmp_name = OsString::from(".");
        tmp_name.push(name);
        tmp_name.push(format!(
            ".{}.{}.tmp",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let tmp_path = dir.join(tmp_name);
        match fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp_path)
        {
            Ok(file) => {
                created = Some((
                    TempFile {
                        path: tmp_path,
                        renamed: false,
                    },
                    file,
                ));
                break;
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(write_error(e)),
        }
    }
    let (mut guard, mut file) = created.ok_or_else(|| {
        write_error(std::io::Error::new(
            std::io::ErrorKind::AlreadyExists,
            "could not create a temporary file beside it",
        ))
    })?;
    file.write_all(contents)
        .and_then(|()| file.sync_all())
        .map_err(write_error)?;
    drop(file);
    fs::rename(&guard.path, path).map_err(write_error)?;
    guard.renamed = true;
    Ok(())
}

/// A temporary file that is removed when dropped, unless it has been renamed to its target.
struct TempFile {
    path: PathBuf,
    renamed: bool,
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.renamed {
            let _ = fs::remove_file(&self.path);
        }
    }
}
