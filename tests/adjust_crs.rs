//! `orient adjust --control-crs`: control and check points in UTM or geodetic coordinates give
//! the same adjustment as in the map frame (issue 5, item 1: "user coordinates come in
//! geodetic, ECEF or UTM (grid convergence and earth curvature handled)").
//!
//! `orient simulate --plan aims` (seed 20010461) writes the project's control (2 GCPs, σ 2 cm)
//! and check points (20) in the local ENU map frame at `<meta><map_origin>` 40° N, 83° W. The
//! test writes the same points in UTM zone 17N (easting, northing, ellipsoidal height; σ in
//! grid metres = map σ × the point scale k) and in geodetic coordinates (lat°, lon°, h; σ
//! north, east, up) with `orient_ins::crs`, runs `orient adjust … --eop eop_rph.csv --angles
//! rph --offset … --offset-prior-sigma 0.01` with each, and compares boresight, offset, c/xp/yp and the check-point RMS with the ENU
//! run (< 1 mm, < 0.01″), and the adjusted coordinates the report gives back in the user CRS
//! with the ENU run's converted (< 1 mm). Bad names (`wgs84`, `utm:61N`, `utm:17X`) and a
//! latitude out of range are refused with the option or the file, line and point named.

mod common;

use common::{ok, orient};

use std::path::{Path, PathBuf};

use orient_ins::crs::Crs;
use orient_ins::{Ellipsoid, Geodetic, LocalFrame, TransverseMercator};
use serde_json::Value;

const SEED: &str = "20010461";
/// A surveyed boresight offset (m, body; the truth + (1, −1, 1) cm) with a 1 cm prior, so
/// that the block determines the boresight and c (as in `tests/adjust_gnss_ins.rs`).
const SURVEYED_OFFSET: &str = "0.11,0.04,0.31";
/// Largest difference of a length (m) between the runs.
const TOL_M: f64 = 1e-3;
/// Largest difference of a boresight angle (″) between the runs: 1 mm at 20 km.
const TOL_ARCSEC: f64 = 0.01;
/// Largest difference of c, xp, yp (mm) between the runs.
const TOL_IO_MM: f64 = 1e-4;

fn s(p: &Path) -> String {
    p.to_str().expect("UTF-8 path").to_owned()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn arr(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().map(f).collect())
        .unwrap_or_default()
}

/// `(id, label, xyz, σ)` of a control/check file (`id, label, x, y, z[, sx, sy, sz]`).
type Record = (String, String, [f64; 3], Option<[f64; 3]>);

fn read_points(path: &Path) -> Vec<Record> {
    let text = std::fs::read_to_string(path).expect("read points");
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let v: Vec<&str> = l.split(',').map(str::trim).collect();
            let num = |k: usize| v[k].parse::<f64>().expect("number");
            let sigma = (v.len() >= 8).then(|| [num(5), num(6), num(7)]);
            (
                v[0].to_string(),
                v[1].to_string(),
                [num(2), num(3), num(4)],
                sigma,
            )
        })
        .collect()
}

/// Writes the points of `records` (map frame) in `crs`; the σ such that the map σ stays the
/// same per axis (UTM: grid σ = ground σ × k).
fn write_points(path: &Path, records: &[Record], crs: Crs, frame: &LocalFrame) {
    let mut text = String::from("# id, label, x, y, z[, sx, sy, sz] in ");
    text.push_str(&crs.to_string());
    text.push('\n');
    for (id, label, pos, sigma) in records {
        let c = crs.from_map(frame, &nalgebra::Point3::from(*pos));
        text.push_str(&format!(
            "{id}, {label}, {:.12}, {:.12}, {:.6}",
            c[0], c[1], c[2]
        ));
        if let Some(sg) = sigma {
            let k = match crs {
                Crs::Utm { zone, north } => {
                    let g = frame.enu_to_geodetic(&nalgebra::Point3::from(*pos));
                    TransverseMercator::utm(frame.ellipsoid, zone, north)
                        .forward(g.lat, g.lon)
                        .scale
                }
                _ => 1.0,
            };
            text.push_str(&format!(", {}, {}, {}", sg[0] * k, sg[1] * k, sg[2]));
        }
        text.push('\n');
    }
    std::fs::write(path, text).expect("write points");
}

/// A copy of the project reading `control_<tag>.txt` and `check_<tag>.txt`.
fn project_copy(dir: &Path, tag: &str) -> PathBuf {
    let xml = std::fs::read_to_string(dir.join("project.xml")).expect("project");
    let xml = xml
        .replace(">control.txt<", &format!(">control_{tag}.txt<"))
        .replace(">check.txt<", &format!(">check_{tag}.txt<"));
    let path = dir.join(format!("project_{tag}.xml"));
    std::fs::write(&path, xml).expect("write project");
    path
}

fn adjust(dir: &Path, project: &Path, crs: &str) -> Value {
    let out = ok(&orient(&[
        "adjust",
        &s(project),
        "--eop",
        &s(&dir.join("eop_rph.csv")),
        "--angles",
        "rph",
        "--offset",
        SURVEYED_OFFSET,
        "--offset-prior-sigma",
        "0.01",
        "--control-crs",
        crs,
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_str(out.trim()).expect("JSON");
    assert_eq!(
        common::undocumented_keys(&v, "adjust"),
        Vec::<String>::new()
    );
    v
}

/// The numbers compared between the runs: boresight (″), offset (m), c/xp/yp (mm), check
/// point RMS (m).
fn key_numbers(v: &Value) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let cam = &v["cameras"][0];
    (
        arr(&v["boresight_arcsec"]),
        arr(&v["lever_arm_m"]),
        vec![f(&cam["c_mm"]), f(&cam["xp_mm"]), f(&cam["yp_mm"])],
        arr(&v["check_point_rms_m"]),
    )
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "{a:?} vs {b:?}");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn control_in_utm_or_geodetic_gives_the_enu_adjustment() {
    let dir = common::scratch_dir("adjust-crs");
    common::simulate_aims(&dir, SEED);
    let frame = LocalFrame::new(Ellipsoid::WGS84, Geodetic::from_degrees(40.0, -83.0, 0.0));
    let control = read_points(&dir.join("control.txt"));
    let check = read_points(&dir.join("check.txt"));
    let utm = Crs::Utm {
        zone: 17,
        north: true,
    };
    for (tag, crs) in [
        ("utm", utm),
        ("geodetic", Crs::Geodetic),
        ("ecef", Crs::Ecef),
    ] {
        write_points(
            &dir.join(format!("control_{tag}.txt")),
            &control,
            crs,
            &frame,
        );
        write_points(&dir.join(format!("check_{tag}.txt")), &check, crs, &frame);
    }
    let enu = adjust(&dir, &dir.join("project.xml"), "enu");
    let base = key_numbers(&enu);
    println!(
        "enu:      boresight {:?}″ offset {:?} m c/xp/yp {:?} mm check RMS {:?} m",
        base.0, base.1, base.2, base.3
    );
    assert!(enu.get("points_in_crs").is_none());
    for (tag, crs) in [
        ("utm", utm),
        ("geodetic", Crs::Geodetic),
        ("ecef", Crs::Ecef),
    ] {
        let v = adjust(&dir, &project_copy(&dir, tag), &crs.to_string());
        let k = key_numbers(&v);
        let d = [
            max_diff(&k.0, &base.0),
            max_diff(&k.1, &base.1),
            max_diff(&k.2, &base.2),
            max_diff(&k.3, &base.3),
        ];
        println!(
            "{:<9} boresight Δ {:.2e}″, offset Δ {:.2e} m, c/xp/yp Δ {:.2e} mm, check RMS Δ {:.2e} m",
            format!("{crs}:"),
            d[0],
            d[1],
            d[2],
            d[3]
        );
        assert!(
            d[0] < TOL_ARCSEC,
            "{crs}: boresight {:?} vs {:?}",
            k.0,
            base.0
        );
        assert!(d[1] < TOL_M, "{crs}: offset {:?} vs {:?}", k.1, base.1);
        assert!(d[2] < TOL_IO_MM, "{crs}: IO {:?} vs {:?}", k.2, base.2);
        assert!(d[3] < TOL_M, "{crs}: check RMS {:?} vs {:?}", k.3, base.3);
        // The adjusted points come back in the user CRS: the same as converting the ENU run's.
        let pts = &v["points_in_crs"];
        assert_eq!(pts["crs"].as_str(), Some(crs.to_string().as_str()));
        let rows = pts["points"].as_array().expect("points");
        assert_eq!(rows.len(), control.len() + check.len(), "{pts}");
        let mut worst = 0.0f64;
        for r in rows {
            let map = arr(&r["map_m"]);
            let user = arr(&r["coordinates"]);
            let back = crs
                .to_map(&frame, [user[0], user[1], user[2]])
                .expect("to map");
            worst = worst.max((back - nalgebra::Point3::new(map[0], map[1], map[2])).norm());
            // The same point of the ENU run (control: adjusted; check: intersected).
            let id = r["id"].as_u64();
            let kind = r["kind"].as_str();
            let enu_delta = enu["check_points"]
                .as_array()
                .and_then(|a| a.iter().find(|c| c["id"].as_u64() == id));
            if kind == Some("check") {
                let e = enu_delta.expect("check point in the ENU run");
                let reference = check
                    .iter()
                    .find(|c| c.0.parse::<u64>().ok() == id)
                    .expect("check reference")
                    .2;
                let enu_point = [
                    reference[0] + f(&e["dx_m"]),
                    reference[1] + f(&e["dy_m"]),
                    reference[2] + f(&e["dz_m"]),
                ];
                let d = (nalgebra::Point3::from(enu_point)
                    - nalgebra::Point3::new(map[0], map[1], map[2]))
                .norm();
                assert!(
                    d < TOL_M,
                    "{crs}: check point {id:?} {d} m from the ENU run's"
                );
            }
        }
        assert!(worst < 1e-6, "{crs}: coordinates vs map {worst} m");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_control_crs_is_refused() {
    let dir = common::scratch_dir("adjust-crs-bad");
    common::simulate_aims(&dir, SEED);
    let project = s(&dir.join("project.xml"));
    for (name, expect) in [
        ("wgs84", "unknown coordinate system `wgs84`"),
        ("utm:61N", "1–60"),
        ("utm:0N", "1–60"),
        ("utm:17X", "1–60"),
    ] {
        let out = orient(&["adjust", &project, "--control-crs", name]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name} accepted");
        assert!(
            err.contains("--control-crs") && err.contains(expect),
            "{name}: {err}"
        );
    }
    // A latitude out of range names the file, the line and the point.
    let mut text = String::from("# id, label, lat, lon, h, sx, sy, sz\n");
    text.push_str("100001, GCP100001, 40.001, -83.01, 13.1, 0.02, 0.02, 0.02\n");
    text.push_str("100006, GCP100006, 95.0, -83.0, 11.2, 0.02, 0.02, 0.02\n");
    std::fs::write(dir.join("control_bad.txt"), text).expect("write");
    std::fs::copy(dir.join("check.txt"), dir.join("check_bad.txt")).expect("copy");
    let bad = project_copy(&dir, "bad");
    let out = orient(&["adjust", &s(&bad), "--control-crs", "geodetic"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("control_bad.txt:3")
            && err.contains("point 100006")
            && err.contains("latitude 95"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
