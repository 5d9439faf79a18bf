//! The calibration part of a report (camera 0 of an adjusted network that estimates IO):
//! the IO with σ (summary), residual vectors over the frame for all images and per image,
//! radial and decentring distortion with their σ band
//! ([`orient_calib::distortion_curves`]), the IO correlation heat map, the image coverage.
//!
//! Figures of the frame are in the image frame: mm from the frame centre, x right, y up (the
//! sensor frame's `x − w/2`, `h/2 − y`); residuals are the backward image residuals of
//! [`orient_calib::adjustment_tables::image_residuals`] (x right, y up), drawn enlarged by a
//! stated factor with a scale arrow.

use orient_ba::models::camera::io;
use orient_ba::models::network::{AdjustmentResult, Network};
use orient_calib::distortion_curves::camera_distortion_curves;

use super::plot::{self, round_down_125, Curve, Curves, FrameVectors};
use super::{figure, with_sigma, Section};
use crate::adjustment_document::CameraDocument;
use crate::IoError;

/// `(quantity, value)` rows of a page's summary table.
pub type SummaryRows = Vec<(String, String)>;

/// At most this many per-image residual figures.
const MAX_IMAGE_FIGURES: usize = 36;

/// Whether camera 0 of the result has estimated IO (a calibration).
pub fn is_calibration(result: &AdjustmentResult) -> bool {
    result.estimated_io.first().is_some_and(|e| !e.is_empty())
}

/// The frame of camera 0 (mm): the image size times the pixel pitch, or without an image size
/// the extent of the measured points from the sensor origin.
fn frame_mm(net: &Network, image_size_px: Option<[u32; 2]>) -> [f64; 2] {
    let pitch = net.cameras.first().map_or([1.0; 2], |c| c.pixel_mm);
    match image_size_px {
        Some([w, h]) => [w as f64 * pitch[0], h as f64 * pitch[1]],
        None => {
            let max = |k: usize| {
                net.observations
                    .iter()
                    .map(|o| o.sensor_mm[k])
                    .fold(0.0, f64::max)
            };
            [max(0).max(1e-3), max(1).max(1e-3)]
        }
    }
}

/// The summary rows of a camera: each IO parameter estimated or non-zero, ± σ.
pub fn io_rows(camera: &CameraDocument) -> SummaryRows {
    let (value, sigma) = (camera.io.0, camera.sigma.0);
    (0..io::SIZE)
        .filter(|&p| sigma[p].is_some() || value[p] != 0.0)
        .map(|p| {
            let unit = match io::UNITS[p] {
                "" => String::new(),
                u => format!(" ({u})"),
            };
            (
                format!("camera `{}` {}{unit}", camera.name, io::NAMES[p]),
                match p {
                    io::C | io::XP | io::YP => with_sigma(value[p], sigma[p], 4),
                    _ => match sigma[p] {
                        Some(s) => format!("{:.4e} ± {s:.2e}", value[p]),
                        None => format!("{:.4e} (fixed)", value[p]),
                    },
                },
            )
        })
        .collect()
}

/// The calibration sections of camera 0.
pub fn calibration_sections(
    net: &Network,
    result: &AdjustmentResult,
    image_size_px: Option<[u32; 2]>,
) -> Result<Vec<Section>, IoError> {
    let Some(camera) = net.cameras.first() else {
        return Ok(Vec::new());
    };
    let frame = frame_mm(net, image_size_px);
    let [w, h] = frame;
    let pitch = camera.pixel_mm;
    let centred = |s: [f64; 2]| [s[0] - 0.5 * w, 0.5 * h - s[1]];
    let residuals = &result.residuals_mm;
    let vectors: Vec<([f64; 2], [f64; 2])> = net
        .observations
        .iter()
        .zip(residuals)
        .map(|(o, v)| (centred(o.sensor_mm), *v))
        .collect();
    // Scale: the 95th percentile of |v| drawn as 4 % of the frame width.
    let mut lengths: Vec<f64> = residuals.iter().map(|v| v[0].hypot(v[1])).collect();
    lengths.sort_by(f64::total_cmp);
    let p95 = lengths
        .get((lengths.len() as f64 * 0.95) as usize)
        .or(lengths.last())
        .copied()
        .filter(|v| *v > 0.0)
        .unwrap_or(pitch[0]);
    let scale = round_down_125(0.04 * w / p95);
    let arrow_px = round_down_125(p95 / pitch[0]);
    let arrow_mm = arrow_px * pitch[0];
    let arrow_label = format!("{arrow_px} px");
    let frame_caption = "image frame: mm from the frame centre, x right, y up";
    let mut figures = vec![figure(
        "residuals-frame",
        plot::frame_vectors(&FrameVectors {
            title: "Image residuals, all images",
            frame_mm: frame,
            vectors: &vectors,
            scale,
            arrow_mm,
            arrow_label: &arrow_label,
            size: (900, (900.0 * h / w).clamp(300.0, 900.0) as u32 + 60),
        }),
        format!(
            "Residual vectors of all {} image observations over the frame of camera `{}` ({frame_caption}; frame {w:.2} × {h:.2} mm). \
             Vectors are the backward image residuals (corrected measured − projected), drawn ×{scale}; the red arrow is {arrow_label} \
             ({arrow_mm:.4} mm). A systematic pattern points at an unmodelled distortion.",
            vectors.len(),
            camera.name
        ),
    )?];
    // Coverage: every measured point, one colour per image.
    let groups: Vec<Vec<[f64; 2]>> = (0..net.images.len())
        .map(|k| {
            net.observations
                .iter()
                .filter(|o| o.image == k)
                .map(|o| centred(o.sensor_mm))
                .collect()
        })
        .collect();
    figures.push(figure(
        "coverage",
        plot::frame_points(
            "Image coverage",
            frame,
            &groups,
            (900, (900.0 * h / w).clamp(300.0, 900.0) as u32 + 40),
        ),
        format!(
            "Image coverage: the measured points of all {} images over the frame ({frame_caption}), one colour per image. \
             The distortion is determined only where points were measured.",
            net.images.len()
        ),
    )?);
    // Distortion curves out to the frame corner.
    let r_max = 0.5 * w.hypot(h);
    if let Some(c) = camera_distortion_curves(net, result, 0, r_max, 101) {
        let um = |v: &[f64]| v.iter().map(|x| 1e3 * x).collect::<Vec<f64>>();
        let (radial, radial_s) = (um(&c.radial_mm), um(&c.radial_sigma_mm));
        let (dec, dec_s) = (um(&c.decentring_mm), um(&c.decentring_sigma_mm));
        for (id, title, y, band, label, caption) in [
            (
                "distortion-radial",
                "Radial distortion",
                &radial,
                &radial_s,
                "Δr = K1 r³ + K2 r⁵ + K3 r⁷",
                "Radial distortion Δr(r) (µm, along the radius) against the radial distance r from the principal point (mm) out to the frame corner",
            ),
            (
                "distortion-decentring",
                "Decentring distortion",
                &dec,
                &dec_s,
                "P = r² √(P1² + P2²)",
                "Decentring distortion profile P(r) = r²·√(P1² + P2²) (µm, the largest decentring displacement at radius r) against r (mm)",
            ),
        ] {
            figures.push(figure(
                id,
                plot::curves(&Curves {
                    title,
                    x_desc: "r (mm)",
                    y_desc: "µm",
                    curves: &[Curve {
                        label,
                        x: &c.r_mm,
                        y,
                        band: Some(band),
                    }],
                    shaded: &[],
                    shaded_label: "",
                    size: (760, 380),
                }),
                format!("{caption}; the shaded band is ±1σ propagated from the IO covariance (σ of the fit, not of the model)."),
            )?);
        }
    }
    // The IO correlation heat map.
    let estimated = result.estimated_io.first().cloned().unwrap_or_default();
    if let Some(corr) = result.camera_correlation.first() {
        let names: Vec<&str> = estimated.iter().map(|&p| io::NAMES[p]).collect();
        let matrix: Vec<Vec<f64>> = (0..estimated.len())
            .map(|i| (0..estimated.len()).map(|j| corr[(i, j)]).collect())
            .collect();
        figures.push(figure(
            "io-correlation",
            plot::heat_map("IO correlations", &names, &matrix),
            "Correlation coefficients of the estimated interior-orientation parameters of camera 0 (unitless, −1 … +1); \
             |ρ| > 0.95 means the network does not separate the pair.",
        )?);
    }
    let mut sections = vec![Section {
        heading: "Calibration".into(),
        note: format!(
            "Camera `{}`: pixel pitch {:.6} × {:.6} mm; IO in the sensor frame (mm from the top-left corner, y down), \
             distortion of docs/conventions.md §Camera.",
            camera.name, pitch[0], pitch[1]
        ),
        figures,
        ..Section::default()
    }];
    // Per image, at the common scale.
    let mut per_image = Vec::new();
    for (k, im) in net.images.iter().enumerate().take(MAX_IMAGE_FIGURES) {
        let v: Vec<([f64; 2], [f64; 2])> = net
            .observations
            .iter()
            .zip(residuals)
            .filter(|(o, _)| o.image == k)
            .map(|(o, v)| (centred(o.sensor_mm), *v))
            .collect();
        let rms_px = super::rms(
            v.iter()
                .flat_map(|(_, d)| [d[0] / pitch[0], d[1] / pitch[1]]),
        );
        let title = format!("{} ({} pts, RMS {rms_px:.2} px)", im.name, v.len());
        per_image.push(figure(
            &format!("residuals-image-{k}"),
            plot::frame_vectors(&FrameVectors {
                title: &title,
                frame_mm: frame,
                vectors: &v,
                scale,
                arrow_mm,
                arrow_label: &arrow_label,
                size: (280, (280.0 * h / w).clamp(160.0, 280.0) as u32 + 50),
            }),
            format!("image `{}`", im.name),
        )?);
    }
    let shown = per_image.len();
    sections.push(Section {
        heading: "Residuals per image".into(),
        note: format!(
            "Residual vectors per image, the scale of the all-images figure (×{scale}, arrow {arrow_label}; {frame_caption}){}.",
            if net.images.len() > shown {
                format!("; the first {shown} of {} images", net.images.len())
            } else {
                String::new()
            }
        ),
        figures: per_image,
        compact: true,
        ..Section::default()
    });
    Ok(sections)
}
