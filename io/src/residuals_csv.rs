//! `residuals.csv`: the residual of every image observation
//! ([`orient_calib::adjustment_tables::ImageResidual`]).
//!
//! Columns: `image`, `point` (id), `vx_px`, `vy_px` (px), `vx_mm`, `vy_mm` (mm), `v_over_sigma`
//! (`|v| / σ` with the observation's a-priori σ), then Baarda's figures per axis (empty where
//! not testable): `wx`, `wy` (normalised residuals `v / (σ √r)`), `rx`, `ry` (redundancy
//! numbers), `mdbx_px`, `mdby_px` (minimal detectable biases, α 0.1 %, β 80 %), `weight` (of
//! the robust loss at the solution, 1 without one); files without these columns read as empty
//! (weight 1). `v` is the backward image residual: the
//! corrected measured point minus the projected point, image frame x right, y up. A `csv_table`
//! document (`#` comments, header, records).

use std::path::Path;

use orient_calib::adjustment_tables::ImageResidual;

use crate::csv_table::{csv_document, number, read_csv_table};
use crate::{write_atomically, IoError};

/// The columns every file has.
pub const COLUMNS: [&str; 7] = [
    "image",
    "point",
    "vx_px",
    "vy_px",
    "vx_mm",
    "vy_mm",
    "v_over_sigma",
];

/// The robust-loss weight column, last.
pub const WEIGHT: &str = "weight";

/// The reliability columns after them (x and y pairs).
pub const RELIABILITY_COLUMNS: [[&str; 2]; 3] =
    [["wx", "wy"], ["rx", "ry"], ["mdbx_px", "mdby_px"]];

/// The document (module doc); `file` names it in errors.
///
/// # Errors
/// [`IoError::Invalid`] when a row cannot be written.
pub fn residuals_csv(rows: &[ImageResidual], file: &str) -> Result<Vec<u8>, IoError> {
    let comments = vec![
        "orient image residuals: corrected measured point - projected point, image frame x right, y up".to_string(),
        "v_over_sigma = |v| / a-priori sigma of the observation".to_string(),
        "wx wy = Baarda's normalised residuals v / (sigma sqrt(r)); rx ry = redundancy numbers; mdbx_px mdby_px = minimal detectable biases (alpha 0.1 %, power 80 %); weight = robust-loss weight".to_string(),
    ];
    let mut columns = COLUMNS.to_vec();
    columns.extend(RELIABILITY_COLUMNS.iter().flatten());
    columns.push(WEIGHT);
    let records: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut f = vec![r.image.clone(), r.point.to_string()];
            f.extend(r.v_px.map(|v| number(Some(v))));
            f.extend(r.v_mm.map(|v| number(Some(v))));
            f.push(number(Some(r.normalised)));
            for pair in [r.w, r.redundancy, r.mdb_px] {
                f.extend(pair.map(number));
            }
            f.push(number(Some(r.weight)));
            f
        })
        .collect();
    csv_document(file, &comments, &columns, &records)
}

/// Writes [`residuals_csv`] atomically to `path`.
///
/// # Errors
/// [`IoError`] naming `path`.
pub fn write_residuals_csv(path: &Path, rows: &[ImageResidual]) -> Result<(), IoError> {
    write_atomically(path, &residuals_csv(rows, &path.display().to_string())?)
}

/// Reads a `residuals.csv` back.
///
/// # Errors
/// [`IoError::Parse`] naming the file, line and column.
pub fn read_residuals_csv(path: &Path) -> Result<Vec<ImageResidual>, IoError> {
    let t = read_csv_table(path, &COLUMNS)?;
    let pair = |line: usize, row: &[String], names: [&str; 2]| -> Result<_, IoError> {
        let one = |name: &str| match t.header.iter().any(|h| h == name) {
            true => t.optional(line, row, name),
            false => Ok(None),
        };
        Ok([one(names[0])?, one(names[1])?])
    };
    let mut out = Vec::new();
    for (line, row) in &t.rows {
        let line = *line;
        let point = t.id(line, row, "point")?;
        out.push(ImageResidual {
            image: t.text(row, 0).to_string(),
            point,
            v_px: [t.number(line, row, "vx_px")?, t.number(line, row, "vy_px")?],
            v_mm: [t.number(line, row, "vx_mm")?, t.number(line, row, "vy_mm")?],
            normalised: t.number(line, row, "v_over_sigma")?,
            w: pair(line, row, RELIABILITY_COLUMNS[0])?,
            redundancy: pair(line, row, RELIABILITY_COLUMNS[1])?,
            mdb_px: pair(line, row, RELIABILITY_COLUMNS[2])?,
            weight: match t.header.iter().any(|h| h == WEIGHT) {
                true => t.optional(line, row, WEIGHT)?.unwrap_or(1.0),
                false => 1.0,
            },
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::temp_dir;

    fn rows() -> Vec<ImageResidual> {
        vec![ImageResidual {
            image: "IMG_0001.JPG".into(),
            point: 42,
            v_mm: [1.5e-4, -2.25e-4],
            v_px: [0.25, -0.375],
            normalised: 0.4507,
            w: [Some(0.52), None],
            redundancy: [Some(0.83), Some(0.0)],
            mdb_px: [Some(2.1), None],
            weight: 0.75,
        }]
    }

    #[test]
    fn residuals_read_back() {
        let dir = temp_dir("residuals_csv");
        let path = dir.join("residuals.csv");
        write_residuals_csv(&path, &rows()).unwrap();
        assert_eq!(read_residuals_csv(&path).unwrap(), rows());
    }

    #[test]
    fn a_bad_point_id_names_the_line() {
        let dir = temp_dir("residuals_csv_bad");
        let path = dir.join("r.csv");
        let text = String::from_utf8(residuals_csv(&rows(), "r.csv").unwrap()).unwrap();
        std::fs::write(&path, text.replace(",42,", ",x,")).unwrap();
        let e = read_residuals_csv(&path).unwrap_err().to_string();
        assert!(e.contains(":5: field `point`"), "{e}");
    }
}
