//! `points.csv`: the adjusted object points with σ
//! ([`orient_calib::adjustment_tables::AdjustedPoint`]).
//!
//! Columns: `id`, `kind` (`tie`, `control`, `check`), `x_m`, `y_m`, `z_m` (map frame, m),
//! `sigma_x_m`, `sigma_y_m`, `sigma_z_m` (σ per map axis, m; empty for a fixed point or a check
//! point intersected after the adjustment), then with a user CRS its three coordinates (e.g.
//! `lat_deg`, `lon_deg`, `h_m`). A `csv_table` document (`#` comments, header, records).

use std::path::Path;

use orient_calib::adjustment_tables::AdjustedPoint;

use crate::csv_table::{crs_columns, csv_document, number, read_csv_table};
use crate::text::parse_error;
use crate::user_crs::UserCrs;
use crate::{write_atomically, IoError};

/// The columns before the user CRS's.
pub const COLUMNS: [&str; 8] = [
    "id",
    "kind",
    "x_m",
    "y_m",
    "z_m",
    "sigma_x_m",
    "sigma_y_m",
    "sigma_z_m",
];

/// The document (module doc); `file` names it in errors.
///
/// # Errors
/// [`IoError::Invalid`] when a row cannot be written.
pub fn points_csv(
    points: &[AdjustedPoint],
    crs: Option<&UserCrs>,
    file: &str,
) -> Result<Vec<u8>, IoError> {
    let mut header: Vec<&str> = COLUMNS.to_vec();
    let extra = crs.and_then(|u| crs_columns(&u.crs).map(|c| (u, c)));
    if let Some((_, c)) = extra {
        header.extend(c);
    }
    let mut comments = vec![
        "orient adjusted object points; map frame metres (local ENU for GNSS/INS projects)"
            .to_string(),
        "sigma_*: per map axis; empty for a fixed point or a check point intersected after the adjustment".to_string(),
    ];
    if let Some(u) = crs {
        comments.push(format!(
            "last three columns: the point in {} ({:?})",
            u.crs,
            u.crs.axis_names()
        ));
    }
    let rows: Vec<Vec<String>> = points
        .iter()
        .map(|p| {
            let mut f = vec![p.id.to_string(), p.kind.to_string()];
            f.extend([p.position.x, p.position.y, p.position.z].map(|v| number(Some(v))));
            match p.sigma {
                Some(s) => f.extend(s.map(|v| number(Some(v)))),
                None => f.extend([String::new(), String::new(), String::new()]),
            }
            if let Some((u, _)) = extra {
                f.extend(
                    u.crs
                        .from_map(&u.frame, &p.position)
                        .map(|v| number(Some(v))),
                );
            }
            f
        })
        .collect();
    csv_document(file, &comments, &header, &rows)
}

/// Writes [`points_csv`] atomically to `path`.
///
/// # Errors
/// [`IoError`] naming `path`.
pub fn write_points_csv(
    path: &Path,
    points: &[AdjustedPoint],
    crs: Option<&UserCrs>,
) -> Result<(), IoError> {
    write_atomically(path, &points_csv(points, crs, &path.display().to_string())?)
}

/// The kind names of [`AdjustedPoint::kind`].
pub(crate) fn point_kind(file: &str, line: usize, text: &str) -> Result<&'static str, IoError> {
    ["tie", "control", "check"]
        .into_iter()
        .find(|k| *k == text)
        .ok_or_else(|| {
            parse_error(
                file,
                line,
                "kind",
                format!("`{text}`: expected tie, control or check"),
            )
        })
}

/// Reads a `points.csv` back.
///
/// # Errors
/// [`IoError::Parse`] naming the file, line and column.
pub fn read_points_csv(path: &Path) -> Result<Vec<AdjustedPoint>, IoError> {
    let t = read_csv_table(path, &COLUMNS)?;
    let mut out = Vec::new();
    for (line, row) in &t.rows {
        let line = *line;
        let id = t.id(line, row, "id")?;
        out.push(AdjustedPoint {
            id,
            kind: point_kind(&t.file, line, t.text(row, 1))?,
            position: t.number3(line, row, ["x_m", "y_m", "z_m"])?.into(),
            sigma: t.optional3(line, row, ["sigma_x_m", "sigma_y_m", "sigma_z_m"])?,
        });
    }
    Ok(out)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::test_support::temp_dir;
    use nalgebra::Point3;

    pub(crate) fn points() -> Vec<AdjustedPoint> {
        vec![
            AdjustedPoint {
                id: 7,
                kind: "control",
                position: Point3::new(0.1, -2.5, 1e-3),
                sigma: Some([1e-4, 2e-4, 3e-4]),
            },
            AdjustedPoint {
                id: 1001,
                kind: "check",
                position: Point3::new(12.0, 13.0, -14.0),
                sigma: None,
            },
        ]
    }

    #[test]
    fn points_read_back() {
        let dir = temp_dir("points_csv");
        let path = dir.join("points.csv");
        write_points_csv(&path, &points(), None).unwrap();
        assert_eq!(read_points_csv(&path).unwrap(), points());
    }

    #[test]
    fn bad_fields_name_the_line() {
        let dir = temp_dir("points_csv_bad");
        let path = dir.join("p.csv");
        let text = String::from_utf8(points_csv(&points(), None, "p.csv").unwrap()).unwrap();
        std::fs::write(&path, text.replace("control", "ctl")).unwrap();
        let e = read_points_csv(&path).unwrap_err().to_string();
        assert!(e.contains(":4: field `kind`"), "{e}");
        std::fs::write(&path, text.replace("0.0001,", ",")).unwrap();
        let e = read_points_csv(&path).unwrap_err().to_string();
        assert!(e.contains(":4: field `sigma_x_m`"), "{e}");
    }
}
