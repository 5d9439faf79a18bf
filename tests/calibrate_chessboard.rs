//! `orient calibrate --target chessboard:9x6:1` on OpenCV's real chessboard images
//! (`../shared/data/opencv-chess`, 13 views, 640 × 480): every board found, the camera
//! calibrated on the corners in pixel units with no focal length given; an image without the
//! full board is named and left out while the run goes on; a wrong design is a clear error.
//! The comparison with OpenCV itself is `benches/peers/chess_vs_opencv.sh`.

mod common;

use std::path::PathBuf;

use common::{orient, scratch_dir, shared_data};
use serde_json::Value;

const IMAGES: [&str; 13] = [
    "left01", "left02", "left03", "left04", "left05", "left06", "left07", "left08", "left09",
    "left11", "left12", "left13", "left14",
];

fn images() -> Option<Vec<PathBuf>> {
    IMAGES
        .iter()
        .map(|n| shared_data(&format!("opencv-chess/{n}.jpg")))
        .collect()
}

fn calibrate(images: &[PathBuf]) -> Value {
    let mut args: Vec<String> = vec![
        "calibrate".into(),
        "--target".into(),
        "chessboard:9x6:1".into(),
        "--json".into(),
    ];
    args.extend(images.iter().map(|p| p.display().to_string()));
    let out = orient(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

#[test]
fn calibrates_on_the_real_chessboard_images() {
    let Some(images) = images() else {
        return;
    };
    let doc = calibrate(&images);
    assert!(common::undocumented_keys(&doc, "calibrate").is_empty());
    assert_eq!(doc["images"].as_array().unwrap().len(), 13);
    assert!(doc["excluded_images"].as_array().unwrap().is_empty());
    for im in doc["images"].as_array().unwrap() {
        assert_eq!(im["observations"], 54, "{}", im["name"]);
        let rms = im["residual_rms_px"].as_f64().unwrap();
        assert!(rms < 0.25, "{}: {rms} px", im["name"]);
    }
    // Sub-pixel corners: a 2-D RMS reprojection error of a few tenths of a pixel at most
    // (the JPEGs are 8-bit with visible compression).
    let rms = doc["rms_px"].as_f64().unwrap();
    assert!(rms > 0.0 && rms < 0.25, "RMS {rms} px");
    assert_eq!(doc["rejected_observations"], 0);
    // Pixel units; the principal point near the frame centre (x_mm = x_px + 0.5) and the
    // focal length determined to better than 0.2 %.
    let cam = &doc["cameras"][0];
    let (c, xp, yp) = (
        cam["c_mm"].as_f64().unwrap(),
        cam["xp_mm"].as_f64().unwrap(),
        cam["yp_mm"].as_f64().unwrap(),
    );
    assert!(
        (xp - 320.5).abs() < 40.0 && (yp - 240.5).abs() < 30.0,
        "{xp} {yp}"
    );
    assert!(cam["sigma"]["c_mm"].as_f64().unwrap() < 0.002 * c);
    assert!(doc["initial_focal_mm"].as_f64().unwrap() > 0.0);
}

#[test]
fn an_image_without_the_full_board_is_left_out() {
    let Some(images) = images() else {
        return;
    };
    let dir = scratch_dir("chessboard-half");
    // The left half of left01 (the board cut through) and a blank image.
    let full = image::open(&images[0]).unwrap().to_luma8();
    let half = image::imageops::crop_imm(&full, 0, 0, 380, 480).to_image();
    let half_path = dir.join("half.png");
    half.save(&half_path).unwrap();
    let blank_path = dir.join("blank.png");
    image::GrayImage::from_pixel(640, 480, image::Luma([128]))
        .save(&blank_path)
        .unwrap();
    let mut with = images.clone();
    with.push(half_path);
    with.push(blank_path);
    let doc = calibrate(&with);
    let excluded: Vec<&str> = doc["excluded_images"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert_eq!(excluded.len(), 2, "{excluded:?}");
    assert!(excluded[0].ends_with("half.png") && excluded[1].ends_with("blank.png"));
    assert_eq!(doc["images"].as_array().unwrap().len(), 13);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_wrong_target_design_is_a_clear_error() {
    for (design, needle) in [
        ("dots:10x10", "unknown design"),
        ("chessboard:9x", "COLSxROWS"),
    ] {
        let out = orient(&["calibrate", "--target", design, "x.png"]);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(design) && err.contains(needle),
            "{design}: {err}"
        );
    }
    // Ring-coded targets need their range file.
    let out = orient(&["calibrate", "x.png"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--range"));
}
