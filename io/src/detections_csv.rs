//! `<image>.csv` of `orient detect --out DIR`: the detections of one image
//! ([`orient_calib::targets::DetectedImage`]).
//!
//! Columns: `id` (range id, corner number or ring code; empty when not identified), `x_px`,
//! `y_px` (the centre; **integers at pixel centres**, the centre of the top-left pixel is
//! (0, 0), x right, y down — PhotoModeler and DBAT count from the pixel's outer corner: their
//! x = ours + 0.5), `sigma_px` (σ of the centre per axis), `semi_major_px`, `semi_minor_px`
//! (the fitted ellipse; 0 for chessboard corners), `fit_rms_px` (edge-fit RMS; 0 for corners),
//! `contrast_dn`. A `csv_table` document: `#` comments (image, size, status, convention),
//! header, records.

use orient_calib::targets::DetectedImage;

use crate::csv_table::{csv_document, number};
use crate::IoError;

/// The columns.
pub const COLUMNS: [&str; 8] = [
    "id",
    "x_px",
    "y_px",
    "sigma_px",
    "semi_major_px",
    "semi_minor_px",
    "fit_rms_px",
    "contrast_dn",
];

/// The document (module doc); `file` names it in errors.
///
/// # Errors
/// [`IoError::Invalid`] when a row cannot be written.
pub fn detections_csv(d: &DetectedImage, file: &str) -> Result<Vec<u8>, IoError> {
    let comments = vec![
        format!("orient detect: {} ({} x {} px): {}", d.image, d.width, d.height, d.status),
        "pixels: integers at pixel centres, top-left pixel centre (0, 0), x right, y down (PhotoModeler/DBAT: +0.5)".to_string(),
    ];
    let rows: Vec<Vec<String>> = d
        .points
        .iter()
        .map(|p| {
            vec![
                p.id.map_or_else(String::new, |i| i.to_string()),
                number(Some(p.px[0])),
                number(Some(p.px[1])),
                number(Some(p.sigma_px)),
                number(Some(p.semi_axes_px[0])),
                number(Some(p.semi_axes_px[1])),
                number(Some(p.fit_rms_px)),
                number(Some(p.contrast)),
            ]
        })
        .collect();
    csv_document(file, &comments, &COLUMNS, &rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use orient_calib::targets::DetectedPoint;

    #[test]
    fn rows_and_the_convention_are_written() {
        let d = DetectedImage {
            image: "a.png".into(),
            width: 10,
            height: 8,
            status: "found".into(),
            points: vec![DetectedPoint {
                id: Some(7),
                px: [1.25, 2.5],
                sigma_px: 0.01,
                semi_axes_px: [3.0, 2.0],
                fit_rms_px: 0.05,
                contrast: 120.0,
            }],
        };
        let text = String::from_utf8(detections_csv(&d, "a.csv").unwrap()).unwrap();
        assert!(text.contains("pixel centres"), "{text}");
        assert!(text.contains("id,x_px,y_px,sigma_px"), "{text}");
        assert!(
            text.contains("7,1.25,2.5,0.01,3.0,2.0,0.05,120.0"),
            "{text}"
        );
    }
}
