//! The report of `orient ins`: the trajectory (plan view in a local ENU frame at the first
//! epoch, GNSS outages marked), σ of position and attitude over time (outages shaded), the
//! GNSS outages ([`orient_ins::processing::gnss_outages`]) and the final sensor estimates
//! with σ ([`orient_ins::processing::sensor_estimates`]) in display units.

use orient_ins::geodesy::LocalFrame;
use orient_ins::integration::MeasurementKind;
use orient_ins::processing::{gnss_outages, sensor_estimates, update_stats, Processed};
use orient_ins::ARCSEC;

use super::plot::{self, BarSeries, Bars, Curve, Curves, Marker, Plan, PlanLayer};
use super::{figure, with_sigma, Page, Section, Table};
use crate::ins_processing::{display_unit, InsInput};
use crate::IoError;

/// At most this many epochs are drawn (every n-th).
const MAX_PLOTTED: usize = 3000;

/// The shortest GNSS gap reported as an outage: this many times the median interval between
/// position measurements, and at least [`MIN_OUTAGE_S`].
const OUTAGE_FACTOR: f64 = 3.0;
const MIN_OUTAGE_S: f64 = 2.0;

/// The page of one `orient ins` run.
pub fn ins_page(title: &str, input: &InsInput, processed: &Processed) -> Result<Page, IoError> {
    let pass = &processed.pass;
    let epochs = &processed.epochs;
    let stride = epochs.len().div_ceil(MAX_PLOTTED).max(1);
    let drawn: Vec<_> = epochs.iter().step_by(stride).collect();
    let t0 = drawn.first().map_or(0.0, |e| e.state.time.seconds());
    let t: Vec<f64> = drawn.iter().map(|e| e.state.time.seconds() - t0).collect();
    // GNSS outages.
    let mut intervals: Vec<f64> = pass
        .updates
        .iter()
        .filter(|u| u.kind == MeasurementKind::Position)
        .map(|u| u.time.seconds())
        .collect::<Vec<f64>>()
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    intervals.sort_by(f64::total_cmp);
    let median = intervals.get(intervals.len() / 2).copied().unwrap_or(1.0);
    let min_gap = (OUTAGE_FACTOR * median).max(MIN_OUTAGE_S);
    let outages = gnss_outages(pass, min_gap);
    let shaded: Vec<(f64, f64)> = outages
        .iter()
        .map(|(a, b)| (a.seconds() - t0, b.seconds() - t0))
        .collect();
    let gnss = update_stats(pass, MeasurementKind::Position);
    let mut summary = vec![
        ("IMU file".to_string(), input.imu_path.display().to_string()),
        (
            "IMU increments, span (s)".into(),
            format!(
                "{}, {:.3} – {:.3}",
                input.imu.len(),
                input.imu.first().map_or(0.0, |i| i.time.seconds()),
                input.imu.last().map_or(0.0, |i| i.time.seconds())
            ),
        ),
        (
            "GNSS file, fixes".into(),
            format!("{}, {}", input.gnss_path.display(), input.gnss_in_file),
        ),
        (
            "GNSS position updates accepted / refused".into(),
            format!("{} / {}", gnss.accepted, gnss.refused),
        ),
        (
            "GNSS innovation RMS N, E, D (m)".into(),
            format!(
                "{:.3}, {:.3}, {:.3}",
                gnss.innovation_rms_ned[0], gnss.innovation_rms_ned[1], gnss.innovation_rms_ned[2]
            ),
        ),
        (
            "solution".into(),
            format!(
                "{} epochs, {}",
                epochs.len(),
                if processed.smoothed {
                    "RTS smoothed"
                } else {
                    "forward filter"
                }
            ),
        ),
        (
            format!("GNSS outages (gaps > {min_gap:.1} s)"),
            outages.len().to_string(),
        ),
    ];
    if let Some(last) = epochs.last() {
        let s = &last.sigma;
        let rph = last.sigma_roll_pitch_heading();
        summary.push((
            "final σ position N, E, D (m)".into(),
            format!("{:.3}, {:.3}, {:.3}", s[0], s[1], s[2]),
        ));
        summary.push((
            "final σ roll, pitch, heading (arcsec)".into(),
            format!(
                "{:.1}, {:.1}, {:.1}",
                rph[0] * ARCSEC,
                rph[1] * ARCSEC,
                rph[2] * ARCSEC
            ),
        ));
    }
    let mut figures = Vec::new();
    if let Some(first) = drawn.first() {
        let frame = LocalFrame::new(pass.ellipsoid, first.state.position);
        let track: Vec<[f64; 2]> = drawn
            .iter()
            .map(|e| {
                let p = frame.geodetic_to_enu(&e.state.position);
                [p.x, p.y]
            })
            .collect();
        let highlight: Vec<(usize, usize)> = shaded
            .iter()
            .map(|&(a, b)| {
                let start = t.partition_point(|&x| x < a);
                let end = t.partition_point(|&x| x <= b);
                (start, end)
            })
            .filter(|(a, b)| b > a)
            .collect();
        let none: Vec<Option<[f64; 2]>> = vec![None; track.len()];
        figures.push(figure(
            "trajectory",
            plot::plan(&Plan {
                title: "Trajectory",
                x_desc: "east (m)",
                y_desc: "north (m)",
                layers: &[PlanLayer {
                    label: "trajectory",
                    marker: Marker::Line,
                    points: &track,
                    sigma: &none,
                }],
                ellipse_scale: 1.0,
                highlight: &highlight,
                highlight_label: "GNSS outage",
                size: (1000, 700),
            }),
            format!(
                "The processed trajectory in plan (east, north in m of the local ENU frame at the first epoch, {:.6}°, {:.6}°; \
                 equal scales), one epoch in {stride} drawn; GNSS outages in red.",
                first.state.position.lat.to_degrees(),
                first.state.position.lon.to_degrees()
            ),
        )?);
    }
    let sigma_pos: Vec<Vec<f64>> = (0..3)
        .map(|k| drawn.iter().map(|e| e.sigma[k]).collect())
        .collect();
    let sigma_att: Vec<Vec<f64>> = (0..3)
        .map(|k| {
            drawn
                .iter()
                .map(|e| e.sigma_roll_pitch_heading()[k] * ARCSEC)
                .collect()
        })
        .collect();
    for (id, title, y_desc, values, labels, what) in [
        (
            "sigma-position",
            "Position σ over time",
            "σ (m)",
            &sigma_pos,
            ["north", "east", "down"],
            "σ of the position north, east, down (m)",
        ),
        (
            "sigma-attitude",
            "Attitude σ over time",
            "σ (arcsec)",
            &sigma_att,
            ["roll", "pitch", "heading"],
            "σ of roll, pitch, heading (arcsec)",
        ),
    ] {
        let curves: Vec<Curve<'_>> = values
            .iter()
            .zip(labels)
            .map(|(y, label)| Curve {
                label,
                x: &t,
                y,
                band: None,
            })
            .collect();
        figures.push(figure(
            id,
            plot::curves(&Curves {
                title,
                x_desc: "time since the first epoch (s)",
                y_desc,
                curves: &curves,
                shaded: &shaded,
                shaded_label: "GNSS outage",
                size: (1000, 360),
            }),
            format!(
                "{what} of the {} solution against time (s since {t0:.3} s GPS time); GNSS outages (gaps > {min_gap:.1} s \
                 between position measurements) shaded grey.",
                if processed.smoothed {
                    "smoothed"
                } else {
                    "forward"
                }
            ),
        )?);
    }
    let outage_table = Table {
        caption: format!("GNSS outages (gaps > {min_gap:.1} s between position measurements)"),
        header: ["start (s GPS)", "end (s GPS)", "length (s)"]
            .map(String::from)
            .to_vec(),
        rows: outages
            .iter()
            .map(|(a, b)| {
                vec![
                    format!("{:.3}", a.seconds()),
                    format!("{:.3}", b.seconds()),
                    format!("{:.1}", *b - *a),
                ]
            })
            .collect(),
    };
    // Sensor estimates: a table and one small chart per block.
    let estimates = sensor_estimates(pass);
    let mut sensor_rows = Vec::new();
    let mut sensor_figures = Vec::new();
    let axes: Vec<String> = ["x", "y", "z"].map(String::from).to_vec();
    for e in &estimates {
        let (unit, factor) = display_unit(e.block);
        let v: Vec<f64> = e.value.iter().map(|x| x * factor).collect();
        let s: Vec<f64> = e.sigma.iter().map(|x| x * factor).collect();
        sensor_rows.push(
            std::iter::once(format!("{} ({unit})", e.block.name()))
                .chain((0..3).map(|k| with_sigma(v[k], Some(s[k]), 3)))
                .collect(),
        );
        let title = format!("{} ({unit})", e.block.name());
        sensor_figures.push(figure(
            &format!("sensor-{}", e.block.name()),
            plot::bars(&Bars {
                title: &title,
                x_desc: "axis",
                y_desc: unit,
                categories: &axes,
                series: &[BarSeries {
                    label: "estimate ± σ",
                    values: &v,
                    sigma: Some(&s),
                }],
                size: (370, 280),
            }),
            format!(
                "final {} estimate per axis ({unit}) with ±σ bar",
                e.block.name()
            ),
        )?);
    }
    let sections = vec![
        Section {
            heading: "Trajectory and precision".into(),
            tables: vec![outage_table],
            figures,
            ..Section::default()
        },
        Section {
            heading: "Sensor estimates".into(),
            note: "Final estimates of the forward filter with σ (square root of the final covariance's diagonal); \
                   body axes x forward, y right, z down (gravity disturbance: N, E, D)."
                .into(),
            tables: vec![Table {
                caption: "Sensor estimates".into(),
                header: ["block", "x", "y", "z"].map(String::from).to_vec(),
                rows: sensor_rows,
            }],
            figures: sensor_figures,
            compact: true,
        },
    ];
    Ok(Page {
        title: title.to_string(),
        summary,
        sections,
    })
}
