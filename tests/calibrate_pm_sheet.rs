//! `orient calibrate --target pm-sheet` on the 21 real photographs of the camcal network
//! (`../shared/data/dbat/images/cam`, Olympus C4040Z, 2272 × 1704 JPEG): the PhotoModeler-style
//! sheet found and oriented in every image, its dots identified as PhotoModeler marked them
//! (`dbat/pmexports/camcal-pmexport.txt`), and the camera calibrated from our own detections
//! within 3 combined σ of DBAT's model-1 result from PhotoModeler's marks.
//! The range file is written from the export's sheet coordinates (marks 1001–1004 fixed).

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use common::{orient, scratch_dir, shared_data};
use orient_calib::image_calibration::{RangeTarget, TargetRangeSpec};
use orient_calib::targets::{detect_pm_sheet, GreyImage, SheetOptions, SheetStatus};
use orient_io::photomodeler::read_pm_export;
use serde_json::Value;

/// DBAT's image: 5.43764 mm sensor height over 1704 px, square pixels.
const PIXEL_MM: f64 = 5.43764 / 1704.0;

struct Data {
    images: Vec<PathBuf>,
    range: TargetRangeSpec,
    range_text: String,
    /// (image index, id) → PhotoModeler's mark (px).
    marks: BTreeMap<(usize, u64), [f64; 2]>,
}

fn data() -> Option<Data> {
    let export = shared_data("dbat/dbat/pmexports/camcal-pmexport.txt")?;
    let pm = read_pm_export(&export).unwrap();
    let mut images = Vec::new();
    let mut photo_index = BTreeMap::new();
    for (k, im) in pm.images.iter().enumerate() {
        let file = im.name.rsplit('/').next().unwrap();
        images.push(shared_data(&format!("dbat/images/cam/{file}"))?);
        photo_index.insert(im.photo, k);
    }
    let mut range = TargetRangeSpec::default();
    let mut range_text = String::from("# camcal sheet: PhotoModeler's coordinates, marks fixed\n");
    let control: Vec<u64> = pm.control_points.iter().map(|p| p.id).collect();
    for p in pm.control_points.iter().chain(&pm.object_points) {
        if range.targets.iter().any(|t| t.id == p.id) {
            continue;
        }
        let fixed = control.contains(&p.id);
        range.targets.push(RangeTarget {
            id: p.id,
            position: p.pos.into(),
            sigma: fixed.then_some(0.0),
            normal: None,
        });
        let [x, y, z] = p.pos;
        range_text.push_str(&format!(
            "{} {x} {y} {z}{}\n",
            p.id,
            if fixed { " 0" } else { "" }
        ));
    }
    let marks = pm
        .marked_points
        .iter()
        .map(|m| ((photo_index[&m.photo], m.id), [m.x_px, m.y_px]))
        .collect();
    Some(Data {
        images,
        range,
        range_text,
        marks,
    })
}

#[test]
fn the_sheet_is_found_and_identified_as_photomodeler_marked_it() {
    let Some(d) = data() else {
        return;
    };
    assert_eq!(d.images.len(), 21);
    assert_eq!(d.marks.len(), 2074);
    let mut differences = Vec::new();
    let (mut wrong, mut extra) = (0, 0);
    for (k, path) in d.images.iter().enumerate() {
        let image = GreyImage::open(path).unwrap();
        let name = path.display().to_string();
        let found = detect_pm_sheet(&image, &name, &d.range, &SheetOptions::default()).unwrap();
        assert_eq!(found.status, SheetStatus::Oriented, "{name}");
        for p in &found.points {
            match d.marks.get(&(k, u64::from(p.id))) {
                Some(m) => {
                    let (dx, dy) = (p.px[0] - m[0], p.px[1] - m[1]);
                    if dx.hypot(dy) < 3.0 {
                        differences.push([dx, dy]);
                    } else {
                        wrong += 1;
                    }
                }
                None => extra += 1,
            }
        }
    }
    let n = differences.len() as f64;
    assert_eq!(
        wrong, 0,
        "dots identified as another id than PhotoModeler's"
    );
    assert!(
        n >= 0.98 * 2074.0,
        "{n} of 2074 marks detected and identified"
    );
    // A dot PhotoModeler did not mark may be identified; a handful at most.
    assert!(
        extra <= 5,
        "{extra} identified dots PhotoModeler did not mark"
    );
    // PhotoModeler counts pixels from the outer corner of the top-left pixel; we from its
    // centre: ours − PM ≈ −0.5 px on both axes.
    let mean = [0, 1].map(|a| differences.iter().map(|d| d[a]).sum::<f64>() / n);
    for m in mean {
        assert!((m + 0.5).abs() < 0.1, "offset ours − PM {mean:?}");
    }
    let rms = (differences
        .iter()
        .map(|d| (d[0] - mean[0]).powi(2) + (d[1] - mean[1]).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    assert!(rms <= 0.25, "centres vs PhotoModeler: {rms} px RMS (2-D)");
}

#[test]
fn calibration_from_the_photographs_matches_dbat_from_photomodelers_marks() {
    let Some(d) = data() else {
        return;
    };
    let dir = scratch_dir("pm-sheet");
    let range = dir.join("sheet.txt");
    std::fs::write(&range, &d.range_text).unwrap();
    let mut args = vec![
        "calibrate".to_string(),
        "--target".into(),
        "pm-sheet".into(),
        "--range".into(),
        range.display().to_string(),
        "--pixel-mm".into(),
        PIXEL_MM.to_string(),
        "--json".into(),
    ];
    args.extend(d.images.iter().map(|p| p.display().to_string()));
    // An image without the sheet (the same size, blank paper) is named and left out.
    let blank = dir.join("blank.png");
    image::GrayImage::from_pixel(2272, 1704, image::Luma([200]))
        .save(&blank)
        .unwrap();
    args.push(blank.display().to_string());
    let out = orient(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(common::undocumented_keys(&doc, "calibrate").is_empty());
    assert_eq!(doc["images"].as_array().unwrap().len(), 21);
    let excluded = doc["excluded_images"].as_array().unwrap();
    assert_eq!(excluded.len(), 1);
    assert!(excluded[0]["name"].as_str().unwrap().ends_with("blank.png"));
    assert!(excluded[0]["reason"].as_str().unwrap().contains("no dots"));
    let cam = &doc["cameras"][0];
    // dbat/dbatexports/camcal-dbatreport-model1.txt (from PhotoModeler's marks, σ 0.1 px).
    for (key, dbat, dbat_sigma) in [
        ("c_mm", 7.4574, 0.00109),
        ("xp_mm", 3.61589, 0.000858),
        ("yp_mm", 2.60842, 0.000988),
    ] {
        let (v, s) = (
            cam[key].as_f64().unwrap(),
            cam["sigma"][key].as_f64().unwrap(),
        );
        let combined = s.hypot(dbat_sigma);
        assert!(
            (v - dbat).abs() <= 3.0 * combined,
            "{key}: {v} ± {s} vs DBAT {dbat} ± {dbat_sigma}"
        );
        assert!(s <= 2.0 * dbat_sigma, "{key}: σ {s} vs DBAT's {dbat_sigma}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
