//! `orient adjust PROJECT --out DIR` on the DBAT camcal project: every file of the folder is
//! written and reads back — orientations, points (CSV and PLY), residuals, and the calibration
//! in the four formats, each equal to the camera it was made from (≤ 1e-6 px on a dense grid).

mod common;

use std::path::Path;

use orient_ba::models::camera::io;
use orient_calib::camera_export::{metashape_export, opencv_export};
use orient_calib::model_conversion::{compare, FrameCamera, PixelRayModel};

/// A written camera file reproduces the camera it was made from to this (px).
const FILE_ROUND_TRIP_PX: f64 = 1e-6;

fn max_px(a: &dyn PixelRayModel, b: &dyn PixelRayModel) -> f64 {
    compare(a, b, 50).expect("comparable cameras").max_px
}

/// The adjusted camera: the project's camera with the IO of `adjustment.json`.
fn adjusted_camera(xml: &Path, json: &serde_json::Value) -> FrameCamera {
    let script = orient_io::dbat::read_dbat_script(xml).unwrap();
    let dbat = script.to_network().unwrap();
    let mut camera = dbat.network.cameras[0].clone();
    for (k, key) in io::KEYS.iter().enumerate() {
        camera.iop[k] = json["cameras"][0][*key].as_f64().unwrap();
    }
    FrameCamera {
        camera,
        image_size_px: dbat.image_size_px,
    }
}

#[test]
fn camcal_out_writes_every_file_and_each_reads_back() {
    let Some(xml) = common::shared_data("dbat/script/camcaldemo/camcaldemo.xml") else {
        return;
    };
    let dir = common::scratch_dir("adjust-outputs").join("out");
    let out = common::orient(&[
        "adjust",
        xml.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    common::ok(&out);
    let text = std::fs::read_to_string(dir.join("adjustment.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let report = std::fs::read_to_string(dir.join("report.txt")).unwrap();
    assert!(report.contains("Exterior orientation"), "{report}");

    // Orientations: 21 images, proper rotations, positive σ.
    let eo =
        orient_io::orientations_csv::read_orientations_csv(&dir.join("orientations.csv")).unwrap();
    assert_eq!(eo.len(), 21);
    for o in &eo {
        let r = o.rot_map_from_cam;
        assert!((r.transpose() * r - nalgebra::Matrix3::identity()).amax() < 1e-12);
        assert!(
            o.sigma_centre_m.iter().all(|s| *s > 0.0 && *s < 0.01),
            "{o:?}"
        );
        assert!(
            o.roll_pitch_heading.is_none(),
            "no GNSS/INS: no body attitude"
        );
        assert!(report.contains(&o.image), "{} not in the report", o.image);
    }

    // Points: CSV and PLY the same points; the four control points held at their values.
    let csv = orient_io::points_csv::read_points_csv(&dir.join("points.csv")).unwrap();
    let ply = orient_io::points_ply::read_points_ply(&dir.join("points.ply")).unwrap();
    assert_eq!(csv.len(), ply.len());
    for (a, b) in csv.iter().zip(&ply) {
        assert_eq!((a.id, a.kind), (b.id, b.kind));
        assert!((a.position - b.position).norm() <= 1e-9);
        assert_eq!(a.sigma.is_some(), b.sigma.is_some());
    }
    let control: Vec<_> = csv.iter().filter(|p| p.kind == "control").collect();
    assert_eq!(control.len(), 4);
    assert!(csv
        .iter()
        .filter(|p| p.kind == "tie")
        .all(|p| p.sigma.is_some()));

    // Residuals: one per observation, their RMS the report's (per coordinate, mm).
    let res = orient_io::residuals_csv::read_residuals_csv(&dir.join("residuals.csv")).unwrap();
    assert_eq!(
        res.len() as u64,
        json["num_observations"].as_u64().unwrap() / 2
    );
    let sum2: f64 = res
        .iter()
        .map(|r| r.v_mm[0].powi(2) + r.v_mm[1].powi(2))
        .sum();
    let rms = (sum2 / (2.0 * res.len() as f64)).sqrt();
    let expected = json["image_rms_mm"].as_f64().unwrap();
    assert!(
        (rms - expected).abs() <= 1e-12 * expected,
        "{rms} vs {expected}"
    );

    // The calibration in the four formats, each against the camera it was made from.
    let frame = adjusted_camera(&xml, &json);
    let dbat = orient_io::dbat_camera::read_dbat_camera(&dir.join("camera_dbat.xml")).unwrap();
    let mut from_dbat = frame.clone();
    from_dbat.camera.iop = dbat.iop;
    from_dbat.camera.pixel_mm = dbat.pixel_mm;
    from_dbat.camera.affinity = dbat.affinity;
    assert_eq!(dbat.image_size_px, frame.image_size_px);
    assert!(
        frame.camera.iop[io::B1] != 0.0,
        "camcal estimates B1: the fold is exercised"
    );
    assert!(max_px(&frame, &from_dbat) <= FILE_ROUND_TRIP_PX);

    let opencv = opencv_export(&frame).unwrap().refit.camera;
    let yaml =
        orient_io::interchange::opencv_yaml::read_opencv_yaml(&dir.join("camera_opencv.yaml"))
            .unwrap();
    assert!(max_px(&opencv, &yaml) <= FILE_ROUND_TRIP_PX);
    let colmap =
        orient_io::interchange::colmap::read_colmap_cameras(&dir.join("cameras.txt")).unwrap();
    assert_eq!(colmap.len(), 1);
    assert!(max_px(&opencv, &colmap[0].to_opencv().unwrap()) <= FILE_ROUND_TRIP_PX);
    let metashape = metashape_export(&frame).unwrap().camera;
    let xml_cam = orient_io::interchange::metashape_xml::read_metashape_calibration(
        &dir.join("camera_metashape.xml"),
    )
    .unwrap();
    assert!(max_px(&metashape, &xml_cam) <= FILE_ROUND_TRIP_PX);
}

#[test]
fn a_calibration_format_list_limits_the_camera_files() {
    let Some(xml) = common::shared_data("dbat/script/camcaldemo/camcaldemo.xml") else {
        return;
    };
    let dir = common::scratch_dir("adjust-outputs-format").join("out");
    let out = common::orient(&[
        "adjust",
        xml.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--calibration-format",
        "dbat",
    ]);
    common::ok(&out);
    assert!(dir.join("camera_dbat.xml").is_file());
    for f in ["camera_opencv.yaml", "cameras.txt", "camera_metashape.xml"] {
        assert!(!dir.join(f).exists(), "{f} written though not asked for");
    }
}

/// A PhotoModeler export gives no image size, so none of the default calibration files can be
/// written (the refits and the DBAT camera need it): the adjustment's own files are written and
/// the four camera files are named as skipped, with why. Asked for by name, a camera format is
/// an error naming the file and the image size, and no folder is written.
#[test]
fn default_formats_skip_what_the_camera_cannot_be_written_in() {
    let dir = "dbat/prague2016/cam";
    let (Some(export), Some(control)) = (
        common::shared_data(&format!("{dir}/pmexports/fixed-with-orient-pmexport.txt")),
        common::shared_data(&format!("{dir}/ref/ctrlpts-fixed.txt")),
    ) else {
        return;
    };
    let scratch = common::scratch_dir("adjust-outputs-pm");
    let adjust = |out: &Path, formats: &[&str]| {
        let mut args = vec![
            "adjust",
            export.to_str().unwrap(),
            "--control",
            control.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(formats);
        common::orient(&args)
    };
    let out = scratch.join("default");
    let run = adjust(&out, &[]);
    common::ok(&run);
    let stderr = String::from_utf8_lossy(&run.stderr);
    for written in [
        "adjustment.json",
        "orientations.csv",
        "points.csv",
        "residuals.csv",
    ] {
        assert!(out.join(written).is_file(), "{written} missing: {stderr}");
    }
    for skipped in [
        "camera_opencv.yaml",
        "cameras.txt",
        "camera_metashape.xml",
        "camera_dbat.xml",
    ] {
        assert!(!out.join(skipped).exists(), "{skipped} written");
        let line = stderr
            .lines()
            .find(|l| l.starts_with(&format!("skipped {}", out.join(skipped).display())));
        assert!(
            line.is_some_and(|l| l.contains("image size")),
            "{skipped} not named as skipped with its reason: {stderr}"
        );
    }

    for format in ["opencv", "dbat"] {
        let out = scratch.join(format);
        let run = adjust(&out, &["--calibration-format", format]);
        assert!(
            !run.status.success(),
            "a named format that cannot be written must fail"
        );
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(
            stderr.contains("camera_") && stderr.contains("image size"),
            "{stderr}"
        );
        assert!(
            !out.exists(),
            "nothing may be written when a file cannot be rendered"
        );
    }
}
