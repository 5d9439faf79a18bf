//! `orient adjust`: the DBAT camcal project end to end through the binary (JSON and report
//! file), and bad project input named by file, line and field.

mod common;

use std::process::Command;

use orient_ba::models::camera::io;
use orient_io::adjustment_document::AdjustmentDocument;

fn orient(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_orient"))
        .args(args)
        .output()
        .expect("run orient")
}

#[test]
fn camcal_json_and_report() {
    let Some(xml) = common::shared_data("dbat/script/camcaldemo/camcaldemo.xml") else {
        return;
    };
    let dir = common::scratch_dir("adjust-cli");
    let report = dir.join("report.txt");
    let out = orient(&[
        "adjust",
        xml.to_str().unwrap(),
        "--json",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(
        common::undocumented_keys(&v, "adjust"),
        Vec::<String>::new()
    );
    assert_eq!(v["schema_version"], orient_io::JSON_SCHEMA_VERSION);
    let sigma0 = v["sigma0"].as_f64().unwrap();
    assert!((sigma0 - 1.6148).abs() < 1.6148 * 5e-4, "σ0 {sigma0}");
    assert_eq!(v["redundancy"], 3725);
    let cam = &v["cameras"][0];
    for key in io::KEYS {
        assert!(cam[key].is_number(), "{key} missing: {cam}");
        assert!(cam["sigma"].get(key).is_some(), "sigma.{key} missing");
    }
    assert_eq!(cam["high_correlations"][0]["a"], "K2");
    assert!(v["check_points"].is_array());
    let text = std::fs::read_to_string(&report).unwrap();
    assert!(text.contains("Sigma0                1.6148"), "{text}");
    assert!(text.contains("WARNING: K2–K3 correlation"), "{text}");
    // The report is rendered from the JSON document alone: read back, it renders the same.
    let document: AdjustmentDocument = serde_json::from_value(v.clone()).expect("the document");
    assert_eq!(document.text(), text);
    assert_eq!(v["orientations"].as_array().map(Vec::len), Some(21));
    assert_eq!(v["largest_residuals"].as_array().map(Vec::len), Some(10));
}

/// A copy of the camcal project with `edit` applied to one of its tables.
fn broken_copy(
    test: &str,
    table: &str,
    edit: impl Fn(&str) -> String,
) -> Option<std::path::PathBuf> {
    let xml = common::shared_data("dbat/script/camcaldemo/camcaldemo.xml")?;
    let src = xml.parent().unwrap();
    let dir = common::scratch_dir(test);
    for sub in ["reference", "images", "measurements"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    for f in [
        "camcaldemo.xml",
        "reference/camcal-fixed.txt",
        "images/images.txt",
        "measurements/markpts.txt",
    ] {
        let text = std::fs::read_to_string(src.join(f)).unwrap();
        let text = if f == table { edit(&text) } else { text };
        std::fs::write(dir.join(f), text).unwrap();
    }
    Some(dir.join("camcaldemo.xml"))
}

fn assert_fails_with(xml: &std::path::Path, expected: &[&str]) {
    let out = orient(&["adjust", xml.to_str().unwrap()]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    for e in expected {
        assert!(stderr.contains(e), "{e:?} not in {stderr}");
    }
}

#[test]
fn malformed_number_is_named() {
    let Some(xml) = broken_copy("adjust-bad-number", "measurements/markpts.txt", |t| {
        t.replacen("1429.1871", "1429.18x1", 1)
    }) else {
        return;
    };
    assert_fails_with(&xml, &["markpts.txt:3:", "field `x`", "1429.18x1"]);
}

#[test]
fn non_positive_sigma_is_named() {
    let Some(xml) = broken_copy("adjust-bad-sigma", "measurements/markpts.txt", |t| {
        t.replacen("1456.4278, 0.1", "1456.4278, 0", 1)
    }) else {
        return;
    };
    assert_fails_with(&xml, &["markpts.txt:3:", "sxy", "> 0"]);
}

#[test]
fn missing_table_is_named() {
    let Some(xml) = broken_copy("adjust-missing", "camcaldemo.xml", |t| {
        t.replace("reference/camcal-fixed.txt", "reference/nothere.txt")
    }) else {
        return;
    };
    assert_fails_with(&xml, &["camcaldemo.xml:", "nothere.txt"]);
}

#[test]
fn unknown_image_id_is_named() {
    let Some(xml) = broken_copy("adjust-unknown-image", "measurements/markpts.txt", |t| {
        t.replacen(" 1,    2, 1429.1871", " 99,    2, 1429.1871", 1)
    }) else {
        return;
    };
    assert_fails_with(&xml, &["99"]);
}

#[test]
fn sxb_check_points_in_json() {
    let Some(xml) = common::shared_data("dbat/script/sxb/sxb.xml") else {
        return;
    };
    for (flag, sigma0, dz_351) in [
        (None, 1.16520, -0.4653),
        (Some("--check-points-in-adjustment"), 1.1786, -0.459),
    ] {
        let mut args = vec!["adjust", xml.to_str().unwrap(), "--json"];
        args.extend(flag);
        let out = orient(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let s0 = v["sigma0"].as_f64().unwrap();
        assert!((s0 - sigma0).abs() < sigma0 * 5e-4, "{flag:?}: σ0 {s0}");
        let cps = v["check_points"].as_array().unwrap();
        assert_eq!(cps.len(), 2);
        let p351 = cps.iter().find(|c| c["id"] == 351).expect("point 351");
        let dz = p351["dz_m"].as_f64().unwrap();
        assert!((dz - dz_351).abs() < 1e-3, "{flag:?}: dz {dz}");
        for key in ["dx_m", "dy_m", "dz_m"] {
            assert!(p351[key].is_number());
        }
    }
}

/// An image point outside the camera's frame (a y of 4294967297 or −5000 px on a 2272 × 1704
/// camera) is refused at reading, naming the file, line and coordinate — not a numerical
/// error of the adjustment, not a silently worse σ0.
#[test]
fn an_image_point_outside_the_frame_names_its_line() {
    let Some(script) = common::shared_data("dbat/script/camcaldemo/camcaldemo.xml") else {
        return;
    };
    let src = script.parent().unwrap();
    for (name, y) in [("huge", "4294967297"), ("negative", "-5000")] {
        let dir = common::scratch_dir(&format!("frame-{name}"));
        for sub in ["", "measurements", "reference", "images"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
            for e in std::fs::read_dir(src.join(sub)).unwrap().flatten() {
                if e.path().is_file() {
                    std::fs::copy(e.path(), dir.join(sub).join(e.file_name())).unwrap();
                }
            }
        }
        let marks = dir.join("measurements/markpts.txt");
        let text = std::fs::read_to_string(&marks).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        // Line 5: ` 1,    4, 1638.5148, 1454.0811, 0.1`.
        let mut fields: Vec<String> = lines[4].split(',').map(str::to_string).collect();
        fields[3] = format!(" {y}");
        lines[4] = fields.join(",");
        std::fs::write(&marks, lines.join("\n") + "\n").unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_orient"))
            .arg("adjust")
            .arg(dir.join("camcaldemo.xml"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert!(
            stderr.contains("markpts.txt:5: field `y`")
                && stderr.contains("outside the 2272 × 1704 px frame"),
            "{name}: {stderr}"
        );
    }
}
