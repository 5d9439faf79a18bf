//! `orient calibrate` end to end (issue 6): the 24-image convergent BigShot network of the
//! indoor range (`orient_testranges`) rendered to 8-bit TIFF and PNG files, calibrated from the
//! pixels alone, compared with the Table 6 truth; and bad input.
//!
//! Run: `cargo test --release --test calibrate_cli -- --nocapture` (prints the comparison).
//!
//! ## What σ0 to expect
//!
//! The rendered centres are measured to ≈ 0.01 px RMS (2-D; `testranges/tests/targets.rs`), so
//! per axis ≈ 0.007 px. The calibration assigns every centre σ = `SIGMA_PX` per axis, so the
//! expected a-posteriori σ0 is ≈ 0.007 / `SIGMA_PX` ≈ 0.35 at `SIGMA_PX` = 0.02 px, somewhat
//! above that where the fall-off dims the corner targets and oblique targets shrink (larger
//! centroid noise). Measured: the image-point σ0 is 0.39 (0.0078 px per axis, 0.011 px 2-D;
//! accepted 0.2 … 0.6); the overall σ0 0.48 includes the control group, whose σ0 ≈ 1 matches
//! the 0.1 mm perturbation of the range coordinates.
//!
//! ## Why σ(c) is far below Table 6's 0.008 mm
//!
//! Table 6 came from real images measured to ≈ 0.1–0.3 px; the rendered centres are good to
//! 0.01 px and the 24-image network has ≈ 3400 observations of 235 targets, so σ(c) is ≈ 50×
//! smaller (≈ 0.00014 mm). The test asserts σ(c) ≤ 0.008 mm and prints the value.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Instant;

use orient_ba::models::camera::io;
use orient_calib::targets::GreyImage;
use orient_testranges::render::{render_image, RenderOptions};
use orient_testranges::target_range::{RangeCamera, RangeNetwork, TargetRange};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A-priori σ of a centre given to `orient calibrate` (px, per axis).
const SIGMA_PX: f64 = 0.02;
/// σ (m) of the range coordinates in the range file; the coordinates are perturbed by it.
const RANGE_SIGMA_M: f64 = 1e-4;
/// Table 6's σ(c) (mm).
const TABLE6_SIGMA_C_MM: f64 = 0.008;

fn orient() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orient"))
}

/// A scratch directory of one test under cargo's `target/tmp` (the rendered images are
/// ~300 MB: reused by name, so runs do not pile them up in the system temp dir).
fn scratch(test: &str) -> PathBuf {
    let dir =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("orient-calibrate-cli-{test}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Seeded standard normal samples (the workspace's generator).
struct Normal(ChaCha8Rng);

impl Normal {
    fn new(seed: u64) -> Self {
        Self(ChaCha8Rng::seed_from_u64(seed))
    }
    fn sample(&mut self) -> f64 {
        StandardNormal.sample(&mut self.0)
    }
}

/// The range file of `range`: coordinates perturbed by `RANGE_SIGMA_M`, that σ, the normals
/// and the dot radius.
fn range_file_text(range: &TargetRange) -> String {
    let mut rng = Normal::new(2026);
    let mut s = String::from("# indoor range (orient-testranges), metres\n");
    s.push_str(&format!("radius {}\n", range.targets[0].radius));
    for t in &range.targets {
        let p = t.centre_in_map;
        let n = t.normal_in_map;
        s.push_str(&format!(
            "{} {:.7} {:.7} {:.7} {} {} {} {}\n",
            t.id,
            p.x + RANGE_SIGMA_M * rng.sample(),
            p.y + RANGE_SIGMA_M * rng.sample(),
            p.z + RANGE_SIGMA_M * rng.sample(),
            RANGE_SIGMA_M,
            n.x,
            n.y,
            n.z
        ));
    }
    s
}

/// The rendered network: range file and images (8-bit; TIFF, every fourth image PNG), made
/// once per test binary.
struct Rendered {
    dir: PathBuf,
    range_file: PathBuf,
    images: Vec<PathBuf>,
    net: RangeNetwork,
}

fn rendered() -> &'static Rendered {
    static CELL: OnceLock<Rendered> = OnceLock::new();
    CELL.get_or_init(|| {
        let dir = scratch("rendered");
        let range = TargetRange::indoor(7);
        let net = range.convergent_network(&RangeCamera::bigshot(), 11);
        let range_file = dir.join("range.txt");
        std::fs::write(&range_file, range_file_text(&range)).expect("range file");
        let t = Instant::now();
        let n = net.images.len();
        let paths: Vec<PathBuf> = (0..n)
            .map(|k| {
                let ext = if k % 4 == 3 { "png" } else { "tif" };
                dir.join(format!("{}.{ext}", net.images[k].name))
            })
            .collect();
        let threads = std::thread::available_parallelism().map_or(2, |n| n.get().min(4));
        std::thread::scope(|scope| {
            for w in 0..threads {
                let (range, net, paths) = (&range, &net, &paths);
                scope.spawn(move || {
                    for k in (w..n).step_by(threads) {
                        let options = RenderOptions {
                            seed: 100 + k as u64,
                            ..RenderOptions::default()
                        };
                        let r = render_image(range, net, k, &options);
                        match r.image {
                            GreyImage::Eight(img) => img.save(&paths[k]).expect("save"),
                            GreyImage::Sixteen(img) => img.save(&paths[k]).expect("save"),
                        }
                    }
                });
            }
        });
        eprintln!(
            "rendered {n} images of {} × {} px (8-bit) in {:.1} s",
            net.camera.image_size_px[0],
            net.camera.image_size_px[1],
            t.elapsed().as_secs_f64()
        );
        Rendered {
            dir,
            range_file,
            images: paths,
            net,
        }
    })
}

#[test]
fn calibrates_the_table6_camera_from_rendered_images() {
    let r = rendered();
    let out = scratch("table6");
    let report = out.join("report.txt");
    let yaml = out.join("camera.yaml");
    let t = Instant::now();
    let output = orient()
        .arg("calibrate")
        .arg("--range")
        .arg(&r.range_file)
        .args(&r.images)
        .args(["--pixel-mm", "0.015", "--focal-mm", "50", "--json"])
        .args(["--sigma-px", &SIGMA_PX.to_string()])
        .arg("--report")
        .arg(&report)
        .arg("--opencv-yaml")
        .arg(&yaml)
        .arg("--out")
        .arg(out.join("results"))
        .arg("--html")
        .arg(out.join("results").join("report.html"))
        .output()
        .expect("run orient");
    let seconds = t.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&output.stderr);
    eprintln!("{stderr}");
    assert!(output.status.success(), "orient calibrate failed: {stderr}");
    let v: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    assert_eq!(
        common::undocumented_keys(&v, "calibrate"),
        Vec::<String>::new()
    );
    let text = std::fs::read_to_string(&report).expect("report written");
    println!("{text}");
    assert!(yaml.is_file());
    assert!(stderr.contains("[24/24]"), "per-image progress lines");

    let truth = r.net.camera.iop;
    let cam = &v["cameras"][0];
    let sigma0 = v["sigma0"].as_f64().unwrap();
    let sigma0_image = v["sigma0_image"].as_f64().unwrap();
    println!("calibration of 24 rendered images: {seconds:.1} s (CLI)");
    println!(
        "{:<4} {:>14} {:>14} {:>11} {:>9}",
        "", "truth", "estimate", "σ", "Δ/σ"
    );
    let keys = &io::KEYS[..io::B1];
    for (k, key) in keys.iter().enumerate() {
        let est = cam[*key].as_f64().unwrap();
        let sig = cam["sigma"][*key].as_f64().unwrap();
        println!(
            "{:<4} {:>14.6e} {:>14.6e} {:>11.3e} {:>9.2}",
            io::NAMES[k],
            truth[k],
            est,
            sig,
            (est - truth[k]) / sig
        );
    }
    for (k, key) in [(io::C, "c_mm"), (io::XP, "xp_mm"), (io::YP, "yp_mm")] {
        let est = cam[key].as_f64().unwrap();
        let sig = cam["sigma"][key].as_f64().unwrap();
        assert!(
            (est - truth[k]).abs() <= 2.0 * sig,
            "{key}: {est} vs truth {} (σ {sig})",
            truth[k]
        );
    }
    let sigma_c = cam["sigma"]["c_mm"].as_f64().unwrap();
    println!(
        "σ(c) = {sigma_c:.5} mm (Table 6: {TABLE6_SIGMA_C_MM} mm); σ = {SIGMA_PX} px assigned: \
         σ0 {sigma0:.3} overall, image points {sigma0_image:.3} (expected ≈ 0.35: centres \
         ≈ 0.007 px per axis), control {}",
        v["sigma0_control"]
    );
    assert!(sigma_c <= TABLE6_SIGMA_C_MM, "σ(c) {sigma_c} mm");
    // σ0 consistent with the rendered noise: the centres are good to ≈ 0.01 px (2-D).
    assert!(
        (0.2..=0.6).contains(&sigma0_image),
        "image σ0 {sigma0_image}"
    );
    assert!((0.15..=1.0).contains(&sigma0), "σ0 {sigma0}");
    let images = v["images"].as_array().unwrap();
    assert_eq!(images.len(), 24);
    for im in images {
        assert!(im["observations"].as_u64().unwrap() > 60, "{im}");
        assert!(im["residual_rms_px"].as_f64().unwrap() < 0.05, "{im}");
    }
    // The OpenCV export reproduces the calibration to 0.01 px over the frame and reads back.
    let refit = v["opencv_refit_max_px"].as_f64().unwrap();
    println!(
        "OpenCV export: {} coefficients, refit RMS {:.2e} px, max {refit:.2e} px",
        v["opencv_coefficients"],
        v["opencv_refit_rms_px"].as_f64().unwrap_or(f64::NAN)
    );
    assert!(refit <= 0.01, "OpenCV refit max {refit} px");
    let cv = orient_io::interchange::opencv_yaml::read_opencv_yaml(&yaml).expect("YAML reads");
    assert_eq!(cv.image_size_px, [4096, 4096]);
    // --out: the orientations of the 24 images and the camera in the four formats.
    let results = out.join("results");
    let eo = orient_io::orientations_csv::read_orientations_csv(&results.join("orientations.csv"))
        .expect("orientations read back");
    assert_eq!(eo.len(), 24);
    let points = orient_io::points_csv::read_points_csv(&results.join("points.csv")).unwrap();
    assert_eq!(
        points.len(),
        orient_io::points_ply::read_points_ply(&results.join("points.ply"))
            .unwrap()
            .len()
    );
    let dbat = orient_io::dbat_camera::read_dbat_camera(&results.join("camera_dbat.xml")).unwrap();
    assert_eq!(dbat.iop[io::C], cam["c_mm"].as_f64().unwrap());
    for f in [
        "camera_opencv.yaml",
        "cameras.txt",
        "camera_metashape.xml",
        "residuals.csv",
    ] {
        assert!(results.join(f).is_file(), "{f}");
    }
    // --html: the calibration report with its figures (rendered in a browser by
    // tests/html_reports.rs).
    let html = std::fs::read_to_string(results.join("report.html")).expect("HTML report");
    for id in [
        "residuals-frame",
        "distortion-radial",
        "distortion-decentring",
        "io-correlation",
        "coverage",
        "residuals-image-23",
        "plan",
    ] {
        assert!(
            html.contains(&format!("<figure id=\"{id}\">")),
            "figure {id}"
        );
    }
    println!("CLI time {seconds:.1} s");
    let _ = std::fs::remove_dir_all(&out);
}

/// Runs `orient calibrate` expecting failure; returns stderr. Checks that neither the report
/// nor the YAML file was written.
fn fails(range: &Path, images: &[PathBuf], out: &Path) -> String {
    let report = out.join("report.txt");
    let yaml = out.join("camera.yaml");
    let output = orient()
        .arg("calibrate")
        .arg("--range")
        .arg(range)
        .args(images)
        .args(["--pixel-mm", "0.015", "--focal-mm", "50"])
        .arg("--report")
        .arg(&report)
        .arg("--opencv-yaml")
        .arg(&yaml)
        .output()
        .expect("run orient");
    assert!(!output.status.success());
    assert!(!report.exists() && !yaml.exists(), "nothing is written");
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn bad_input_is_a_clear_error_naming_the_file() {
    let r = rendered();
    let out = scratch("bad");
    let few: Vec<PathBuf> = r.images[..4].to_vec();

    // A truncated image.
    let truncated = out.join("truncated.tif");
    let bytes = std::fs::read(&r.images[0]).unwrap();
    std::fs::write(&truncated, &bytes[..bytes.len() / 3]).unwrap();
    let mut images = few.clone();
    images.push(truncated.clone());
    let e = fails(&r.range_file, &images, &out);
    assert!(e.contains(&truncated.display().to_string()), "{e}");

    // Not an image at all, and a missing file.
    let text = out.join("notes.png");
    std::fs::write(&text, "not an image").unwrap();
    let mut images = few.clone();
    images.push(text.clone());
    let e = fails(&r.range_file, &images, &out);
    assert!(e.contains(&text.display().to_string()), "{e}");
    let missing = out.join("missing.tif");
    let mut images = few.clone();
    images.push(missing.clone());
    let e = fails(&r.range_file, &images, &out);
    assert!(e.contains(&missing.display().to_string()), "{e}");

    // An image without targets (a flat grey frame with a little noise).
    let blank = out.join("blank.png");
    let mut rng = Normal::new(5);
    let samples: Vec<u8> = (0..512 * 512)
        .map(|_| (20.0 + 2.0 * rng.sample()).clamp(0.0, 255.0) as u8)
        .collect();
    match GreyImage::from_raw8(512, 512, samples, "blank").unwrap() {
        GreyImage::Eight(img) => img.save(&blank).unwrap(),
        GreyImage::Sixteen(_) => unreachable!(),
    }
    let mut images = few.clone();
    images.push(blank.clone());
    let e = fails(&r.range_file, &images, &out);
    assert!(
        e.contains(&blank.display().to_string()) && e.contains("no targets"),
        "{e}"
    );

    // A range file with a bad field: file, line and field named.
    let bad_range = out.join("range_bad.txt");
    let mut text = std::fs::read_to_string(&r.range_file).unwrap();
    text.push_str("99999 1.0 two 3.0\n");
    let line = text.lines().count();
    std::fs::write(&bad_range, text).unwrap();
    let e = fails(&bad_range, &few, &out);
    assert!(
        e.contains(&format!("{}:{line}", bad_range.display())) && e.contains("`y`"),
        "{e}"
    );
    eprintln!("errors read, e.g.: {}", e.trim());
    let _ = std::fs::remove_dir_all(&out);
    let _ = &r.dir;
}

/// `--datum free` (inner constraints on all targets) and no `--focal-mm` (the initial focal
/// length searched): the same camera within 2σ. (The free network's minimal datum was once
/// chosen among all points, and a poorly approximated extreme point made the solver diverge,
/// σ0 1675; it is now chosen among the points seen in at least the median number of images.)
#[test]
fn inner_constraints_and_a_searched_focal_length_give_the_same_camera() {
    let r = rendered();
    let output = orient()
        .arg("calibrate")
        .arg("--range")
        .arg(&r.range_file)
        .args(&r.images)
        .args(["--pixel-mm", "0.015", "--datum", "free", "--json"])
        .output()
        .expect("run orient");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    assert_eq!(v["datum"], "inner");
    let initial = v["initial_focal_mm"].as_f64().unwrap();
    let truth = r.net.camera.iop;
    println!(
        "searched initial c {initial:.3} mm (truth {:.3}); inner constraints: σ0 {:.3}",
        truth[io::C],
        v["sigma0"].as_f64().unwrap()
    );
    assert!((initial - truth[io::C]).abs() < 0.1 * truth[io::C]);
    let cam = &v["cameras"][0];
    for (k, key) in [(io::C, "c_mm"), (io::XP, "xp_mm"), (io::YP, "yp_mm")] {
        let est = cam[key].as_f64().unwrap();
        let sig = cam["sigma"][key].as_f64().unwrap();
        println!("  {key}: {est:.5} ± {sig:.5} (truth {:.5})", truth[k]);
        assert!((est - truth[k]).abs() <= 2.0 * sig, "{key}");
    }
}
