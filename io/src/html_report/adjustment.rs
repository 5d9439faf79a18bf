//! The report of an adjusted network (`orient adjust`, `orient calibrate`): the summary
//! (σ0, redundancy, residual RMS, IO and system calibration with σ), the calibration part
//! ([`super::calibration`]) when camera 0's IO is estimated, and the adjustment part: the plan
//! view of images, points and control with σ ellipses, residuals per image and per
//! observation group, GPS/INS residuals per strip
//! ([`orient_calib::adjustment_tables::ins_residuals`]), the largest residuals.
//!
//! Positions are in the map frame of the adjustment (m; x = X east, y = Y north for a local
//! ENU map); residuals in px (the camera's pixel pitch) and normalised by their a-priori σ.

use orient_calib::adjustment_tables::{image_residuals, ins_residuals, InsResidual};
use orient_ins::ARCSEC;

use super::calibration::{calibration_sections, io_rows, is_calibration};
use super::plot::{self, round_down_125, BarSeries, Bars, Marker, Plan, PlanLayer};
use super::{figure, rms, with_sigma, Page, Section, Table};
use crate::output_dir::AdjustmentOutputs;
use crate::IoError;

/// Rows of the largest-residuals table.
const LARGEST: usize = 15;

/// The page of the adjusted network of `out` (module doc).
pub fn network_page(title: &str, out: &AdjustmentOutputs<'_>) -> Result<Page, IoError> {
    let (net, result, d) = (out.network, out.result, out.document);
    let residuals = image_residuals(net, result);
    let mut summary = vec![
        ("σ0 (unitless)".to_string(), format!("{:.4}", d.sigma0)),
        (
            "σ0 of the image / control observations".into(),
            format!(
                "{:.4} / {}",
                d.sigma0_image,
                d.sigma0_control.map_or("–".into(), |s| format!("{s:.4}"))
            ),
        ),
        (
            "observations, unknowns, redundancy".into(),
            format!(
                "{}, {}, {}",
                d.num_observations, d.num_unknowns, d.redundancy
            ),
        ),
        (
            "images, object points, image observations".into(),
            format!(
                "{}, {}, {}",
                d.num_images, d.num_points, d.num_image_observations
            ),
        ),
        (
            "image residual RMS x / y (px)".into(),
            format!("{:.3} / {:.3}", d.image_rms_px[0], d.image_rms_px[1]),
        ),
        (
            "solver".into(),
            format!(
                "{} after {} iterations",
                d.termination_message, d.iterations
            ),
        ),
    ];
    let calibration = if is_calibration(result) {
        summary.extend(d.cameras.first().map(io_rows).unwrap_or_default());
        calibration_sections(net, result, out.image_size_px)?
    } else {
        Vec::new()
    };
    if let Some(system) = &d.system {
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            summary.push((
                format!("boresight about cam {axis} (arcsec, relative to the mounting)"),
                with_sigma(
                    system.boresight_arcsec[k],
                    system.boresight_arcsec_sigma.map(|s| s[k]),
                    1,
                ),
            ));
        }
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            summary.push((
                format!("offset in body {axis} (m)"),
                with_sigma(
                    system.lever_arm_m[k],
                    system.lever_arm_m_sigma.map(|s| s[k]),
                    4,
                ),
            ));
        }
        summary.push((
            "time offset t_ins − t_camera (ms)".into(),
            with_sigma(
                1e3 * system.time_offset_s,
                system.time_offset_s_sigma.map(|s| 1e3 * s),
                2,
            ),
        ));
    }
    // A calibration leads with its calibration figures, a GNSS/INS adjustment with the
    // adjustment and the GPS/INS residuals.
    let mut sections = Vec::new();
    if out.system.is_none() {
        sections.extend(calibration.iter().cloned());
    }
    sections.push(adjustment_section(out)?);
    let mut largest = largest_residuals(&residuals);
    if let Some(system) = out.system {
        let ins = ins_residuals(net, &system.estimate);
        sections.push(gnss_ins_section(&ins)?);
        largest.tables.push(largest_ins(&ins));
        sections.extend(calibration);
    }
    sections.push(largest);
    Ok(Page {
        title: title.to_string(),
        summary,
        sections,
    })
}

/// The plan view, residuals per image and per group.
fn adjustment_section(out: &AdjustmentOutputs<'_>) -> Result<Section, IoError> {
    let (net, result) = (out.network, out.result);
    let points = orient_calib::adjustment_tables::adjusted_points(net, result, out.labelled);
    let orientations = orient_calib::adjustment_tables::image_orientations(net, result, out.system);
    let xy = |p: &nalgebra::Point3<f64>| [p.x, p.y];
    let images: Vec<[f64; 2]> = orientations.iter().map(|o| xy(&o.centre_in_map)).collect();
    let image_sigma: Vec<Option<[f64; 2]>> = orientations
        .iter()
        .map(|o| Some([o.sigma_centre_m[0], o.sigma_centre_m[1]]))
        .collect();
    let layer = |kind: &str| -> (Vec<[f64; 2]>, Vec<Option<[f64; 2]>>) {
        points
            .iter()
            .filter(|p| p.kind == kind)
            .map(|p| (xy(&p.position), p.sigma.map(|s| [s[0], s[1]])))
            .unzip()
    };
    let (tie, tie_s) = layer("tie");
    let (control, control_s) = layer("control");
    let (check, check_s) = layer("check");
    // Ellipse scale: the median σ drawn as 1.5 % of the extent.
    let all: Vec<[f64; 2]> = images.iter().chain(&tie).chain(&control).copied().collect();
    let (x0, x1) = plot::span(all.iter().map(|p| p[0]), 0.0);
    let (y0, y1) = plot::span(all.iter().map(|p| p[1]), 0.0);
    let extent = (x1 - x0).max(y1 - y0);
    let mut sigmas: Vec<f64> = image_sigma
        .iter()
        .chain(&tie_s)
        .chain(&control_s)
        .filter_map(|s| *s)
        .flatten()
        .filter(|s| s.is_finite() && *s > 0.0)
        .collect();
    sigmas.sort_by(f64::total_cmp);
    let median = sigmas.get(sigmas.len() / 2).copied().unwrap_or(1.0);
    let k = round_down_125(0.015 * extent / median);
    let layers = [
        PlanLayer {
            label: "tie points",
            marker: Marker::Dot,
            points: &tie,
            sigma: &tie_s,
        },
        PlanLayer {
            label: "image centres",
            marker: Marker::Triangle,
            points: &images,
            sigma: &image_sigma,
        },
        PlanLayer {
            label: "control points",
            marker: Marker::Square,
            points: &control,
            sigma: &control_s,
        },
        PlanLayer {
            label: "check points",
            marker: Marker::Square,
            points: &check,
            sigma: &check_s,
        },
    ];
    let mut figures = vec![super::figure(
        "plan",
        plot::plan(&Plan {
            title: "Plan view",
            x_desc: "X (m)",
            y_desc: "Y (m)",
            layers: &layers,
            ellipse_scale: k,
            highlight: &[],
            highlight_label: "",
            size: (1000, 760),
        }),
        format!(
            "Plan view of the adjusted network in the map frame (X, Y in m; equal scales): {} image centres, {} tie, {} control \
             and {} check points. Each σ ellipse has the semi-axes σX, σY of its point ×{k} (median σ {:.2e} m; the XY \
             correlation is not drawn); fixed control and check points intersected afterwards have none.",
            images.len(),
            tie.len(),
            control.len(),
            check.len(),
            median
        ),
    )?];
    // Residuals per image.
    let pitch = |cam: usize| net.cameras.get(cam).map_or([1.0; 2], |c| c.pixel_mm);
    let (mut rx, mut ry) = (Vec::new(), Vec::new());
    let names: Vec<String> = net.images.iter().map(|im| im.name.clone()).collect();
    for (k, im) in net.images.iter().enumerate() {
        let p = pitch(im.camera);
        let v: Vec<&[f64; 2]> = net
            .observations
            .iter()
            .zip(&result.residuals_mm)
            .filter(|(o, _)| o.image == k)
            .map(|(_, v)| v)
            .collect();
        rx.push(rms(v.iter().map(|d| d[0] / p[0])));
        ry.push(rms(v.iter().map(|d| d[1] / p[1])));
    }
    figures.push(figure(
        "residuals-per-image",
        plot::bars(&Bars {
            title: "Image residual RMS per image",
            x_desc: "image",
            y_desc: "RMS (px)",
            categories: &names,
            series: &[
                BarSeries {
                    label: "x",
                    values: &rx,
                    sigma: None,
                },
                BarSeries {
                    label: "y",
                    values: &ry,
                    sigma: None,
                },
            ],
            size: (1000, 360),
        }),
        "RMS of the image residuals per image (px), x and y of the image frame; images in the order of orientations.csv \
         (the names are written under every few bars when they do not all fit).",
    )?);
    // Residuals per group: RMS of the weighted residuals, √(2·cost / n) (= σ0 of the group with
    // the trivial loss).
    let groups: Vec<(String, f64)> = result
        .summary
        .groups
        .iter()
        .filter(|g| g.num_residuals > 0)
        .map(|g| {
            (
                format!("{} ({})", g.name, g.num_residuals),
                (2.0 * g.cost / g.num_residuals as f64).sqrt(),
            )
        })
        .collect();
    let (group_names, group_rms): (Vec<String>, Vec<f64>) = groups.into_iter().unzip();
    figures.push(figure(
        "residuals-per-group",
        plot::bars(&Bars {
            title: "Weighted residual RMS per observation group",
            x_desc: "observation group (residual components)",
            y_desc: "RMS of v/σ (unitless)",
            categories: &group_names,
            series: &[BarSeries {
                label: "RMS",
                values: &group_rms,
                sigma: None,
            }],
            size: (760, 340),
        }),
        "RMS of the residuals divided by their a-priori σ per observation group, √(2·cost/n) at the solution (unitless; \
         ≈ 1 when the a-priori σ of the group fits).",
    )?);
    Ok(Section {
        heading: "Adjustment".into(),
        figures,
        ..Section::default()
    })
}

/// GPS/INS residual RMS per strip, position (cm, map E N U) and attitude (arcsec, body axes).
fn gnss_ins_section(ins: &[InsResidual]) -> Result<Section, IoError> {
    let mut strips: Vec<Option<usize>> = ins.iter().map(|r| r.strip).collect();
    strips.sort_unstable();
    strips.dedup();
    let names: Vec<String> = strips
        .iter()
        .map(|s| match s {
            Some(s) => format!("strip {s}"),
            None => "no strip".into(),
        })
        .collect();
    let per_strip = |f: &dyn Fn(&InsResidual) -> f64| -> Vec<f64> {
        strips
            .iter()
            .map(|s| rms(ins.iter().filter(|r| r.strip == *s).map(f)))
            .collect()
    };
    let pos: Vec<Vec<f64>> = (0..3)
        .map(|k| per_strip(&|r: &InsResidual| 100.0 * r.position_m[k]))
        .collect();
    let att: Vec<Vec<f64>> = (0..3)
        .map(|k| per_strip(&|r: &InsResidual| ARCSEC * r.attitude_rad[k]))
        .collect();
    let figures = vec![
        figure(
            "gnss-ins-position",
            plot::bars(&Bars {
                title: "GPS/INS position residual RMS per strip",
                x_desc: "strip",
                y_desc: "RMS (cm)",
                categories: &names,
                series: &xyz_series(&pos, ["X (E)", "Y (N)", "Z (U)"]),
                size: (760, 340),
            }),
            format!(
                "RMS per strip of the GPS/INS position residuals r_pos = X0 − (p(dt) + s + R_mb(dt)·o) (cm, map axes) of {} \
                 exposures, at the adjusted boresight, offset, time offset and strip shifts.",
                ins.len()
            ),
        )?,
        figure(
            "gnss-ins-attitude",
            plot::bars(&Bars {
                title: "GPS/INS attitude residual RMS per strip",
                x_desc: "strip",
                y_desc: "RMS (arcsec)",
                categories: &names,
                series: &xyz_series(&att, ["about body x", "about body y", "about body z"]),
                size: (760, 340),
            }),
            "RMS per strip of the GPS/INS attitude residuals r_att = Log(R_mb(dt)ᵀ R_mc R_bcᵀ) (arcsec, rotation vector about \
             the IMU body axes).",
        )?,
    ];
    Ok(Section {
        heading: "GPS/INS residuals".into(),
        figures,
        ..Section::default()
    })
}

/// One bar series per axis.
fn xyz_series<'a>(v: &'a [Vec<f64>], labels: [&'a str; 3]) -> Vec<BarSeries<'a>> {
    v.iter()
        .zip(labels)
        .map(|(values, label)| BarSeries {
            label,
            values,
            sigma: None,
        })
        .collect()
}

/// The largest image residuals by |v|/σ.
fn largest_residuals(residuals: &[orient_calib::adjustment_tables::ImageResidual]) -> Section {
    let mut order: Vec<usize> = (0..residuals.len()).collect();
    order.sort_by(|&a, &b| residuals[b].normalised.total_cmp(&residuals[a].normalised));
    let rows = order
        .iter()
        .take(LARGEST)
        .map(|&k| {
            let r = &residuals[k];
            vec![
                r.image.clone(),
                r.point.to_string(),
                format!("{:+.3}", r.v_px[0]),
                format!("{:+.3}", r.v_px[1]),
                format!("{:.2}", r.normalised),
            ]
        })
        .collect();
    Section {
        heading: "Largest residuals".into(),
        tables: vec![Table {
            caption: format!("The {LARGEST} largest image residuals (image frame x right, y up)"),
            header: ["image", "point", "vx (px)", "vy (px)", "|v|/σ"]
                .map(String::from)
                .to_vec(),
            rows,
        }],
        ..Section::default()
    }
}

/// The largest GPS/INS residuals by `|W r|`.
fn largest_ins(ins: &[InsResidual]) -> Table {
    let mut order: Vec<usize> = (0..ins.len()).collect();
    order.sort_by(|&a, &b| ins[b].normalised.total_cmp(&ins[a].normalised));
    Table {
        caption: "The largest GPS/INS residuals (position map axes, attitude about the body axes)"
            .into(),
        header: [
            "image",
            "strip",
            "X, Y, Z (cm)",
            "x, y, z (arcsec)",
            "|W r|",
        ]
        .map(String::from)
        .to_vec(),
        rows: order
            .iter()
            .take(LARGEST.min(8))
            .map(|&k| {
                let r = &ins[k];
                vec![
                    r.image.clone(),
                    r.strip.map_or("–".into(), |s| s.to_string()),
                    format!(
                        "{:+.2}, {:+.2}, {:+.2}",
                        100.0 * r.position_m[0],
                        100.0 * r.position_m[1],
                        100.0 * r.position_m[2]
                    ),
                    format!(
                        "{:+.1}, {:+.1}, {:+.1}",
                        ARCSEC * r.attitude_rad[0],
                        ARCSEC * r.attitude_rad[1],
                        ARCSEC * r.attitude_rad[2]
                    ),
                    format!("{:.2}", r.normalised),
                ]
            })
            .collect(),
    }
}
