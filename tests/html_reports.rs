//! The HTML reports of `--html FILE` opened in headless Chromium (installed by
//! `scripts/install-chromium`, which `.ci/run` calls): the camcal calibration
//! (`orient adjust camcaldemo.xml --out D --html D/report.html`), the AIMS adjustment with
//! GNSS/INS (`orient adjust … --sbet … --exposures … --html`) and the `orient ins` run that
//! feeds it. For each page: the screenshot is not blank (pixel variance), the page's own check
//! (`<pre id="render-check">`, `orient_io::html_report`) finds every figure's SVG laid out and
//! drawn and no script error, and the browser log has no console message.
//!
//! Without Chromium the test prints a skip line, or fails when `ORIENT_REQUIRE_CHROMIUM=1`
//! (set by `.ci/run`).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{ok, orient, scratch_dir, shared_data, simulate_aims};

/// The Chromium binary, or `None` after printing the skip line.
fn chromium() -> Option<PathBuf> {
    let candidates = ["/usr/bin/chromium", "/usr/bin/chromium-browser"];
    if let Some(p) = candidates.iter().map(PathBuf::from).find(|p| p.is_file()) {
        return Some(p);
    }
    if std::env::var("ORIENT_REQUIRE_CHROMIUM").as_deref() == Ok("1") {
        panic!("chromium not found and ORIENT_REQUIRE_CHROMIUM=1: run scripts/install-chromium");
    }
    eprintln!("skipped: chromium not found (scripts/install-chromium installs it)");
    None
}

/// What one headless load of a page gave.
struct Loaded {
    /// The text of `<pre id="render-check">` after `load`.
    check: String,
    /// Browser log lines of console messages (`CONSOLE`) or uncaught errors.
    console: Vec<String>,
    /// Standard deviation of the screenshot's luminance (0–255) and its share of non-white
    /// pixels.
    luminance_sd: f64,
    ink: f64,
}

/// Loads `page` once in headless Chromium with a fresh profile: DOM dump, screenshot, log.
fn load(chromium: &Path, page: &Path, dir: &Path) -> Loaded {
    let profile = dir.join(format!(
        "profile-{}",
        page.file_stem().unwrap().to_string_lossy()
    ));
    let png = dir.join(format!(
        "{}.png",
        page.file_stem().unwrap().to_string_lossy()
    ));
    let url = format!(
        "file://{}",
        page.canonicalize().expect("page path").display()
    );
    let out = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1200,2400",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", png.display()))
        .arg("--dump-dom")
        .arg(&url)
        .env("DBUS_SESSION_BUS_ADDRESS", "disabled:")
        .output()
        .expect("run chromium");
    let dom = String::from_utf8_lossy(&out.stdout);
    let log = String::from_utf8_lossy(&out.stderr);
    let check = dom
        .split("<pre id=\"render-check\">")
        .nth(1)
        .and_then(|s| s.split("</pre>").next())
        .unwrap_or("no render-check element in the DOM")
        .to_string();
    let console = log
        .lines()
        .filter(|l| l.contains("CONSOLE") || l.contains("Uncaught"))
        .map(String::from)
        .collect();
    let img = image::open(&png)
        .unwrap_or_else(|e| panic!("screenshot {}: {e}\n{log}", png.display()))
        .to_luma8();
    let n = (img.width() * img.height()) as f64;
    let mean = img.pixels().map(|p| p[0] as f64).sum::<f64>() / n;
    let var = img
        .pixels()
        .map(|p| (p[0] as f64 - mean).powi(2))
        .sum::<f64>()
        / n;
    let ink = img.pixels().filter(|p| p[0] < 250).count() as f64 / n;
    Loaded {
        check,
        console,
        luminance_sd: var.sqrt(),
        ink,
    }
}

/// `page` renders in the browser: every figure (as many as `<figure` in the file, at least
/// `min_figures`, including the ids `expected`) drawn, no script error, no console message,
/// a screenshot that is not blank.
fn assert_renders(chromium: &Path, page: &Path, dir: &Path, min_figures: usize, expected: &[&str]) {
    let html = std::fs::read_to_string(page).expect("read the report");
    let figures = html.matches("<figure").count();
    assert!(
        figures >= min_figures,
        "{}: {figures} figures, expected at least {min_figures}",
        page.display()
    );
    for id in expected {
        assert!(
            html.contains(&format!("<figure id=\"{id}\"")),
            "{}: no figure `{id}`",
            page.display()
        );
    }
    assert!(
        !html.contains("src=\"http") && !html.contains("href=\"http") && !html.contains("<link"),
        "{}: the report must not load anything",
        page.display()
    );
    let loaded = load(chromium, page, dir);
    println!(
        "{}: {} figures, {} kB, check `{}`, screenshot luminance σ {:.1}, {:.1} % ink",
        page.display(),
        figures,
        html.len() / 1000,
        loaded.check,
        loaded.luminance_sd,
        100.0 * loaded.ink
    );
    assert_eq!(
        loaded.check,
        format!("figures {figures} bad [] errors []"),
        "{}: the page's render check",
        page.display()
    );
    assert!(
        loaded.console.is_empty(),
        "{}: console messages:\n{}",
        page.display(),
        loaded.console.join("\n")
    );
    assert!(
        loaded.luminance_sd > 10.0 && loaded.ink > 0.02,
        "{}: the screenshot is blank (luminance σ {:.1}, {:.2} % ink)",
        page.display(),
        loaded.luminance_sd,
        100.0 * loaded.ink
    );
}

fn s(p: &Path) -> String {
    p.to_str().expect("UTF-8 path").to_owned()
}

#[test]
fn every_report_renders_in_headless_chromium() {
    let Some(chromium) = chromium() else {
        return;
    };
    let dir = scratch_dir("html-reports");

    // The checks fail on a page with a figure that is not drawn and a script error.
    let broken = dir.join("broken.html");
    let mut page = orient_io::html_report::Page {
        title: "broken".into(),
        ..Default::default()
    };
    page.sections.push(orient_io::html_report::Section {
        heading: "s".into(),
        figures: vec![orient_io::html_report::Figure {
            id: "empty".into(),
            svg: "<svg width=\"0\" height=\"0\"></svg><script>undefinedFunction();</script>".into(),
            caption: "an empty figure".into(),
        }],
        ..Default::default()
    });
    orient_io::html_report::write_page(&broken, &page).unwrap();
    let loaded = load(&chromium, &broken, &dir);
    assert!(
        loaded.check.contains("bad [empty]") && loaded.check.contains("undefinedFunction"),
        "the render check must see the broken figure and the error: `{}`",
        loaded.check
    );
    assert!(!loaded.console.is_empty(), "the uncaught error is logged");

    // Calibration: camcal, the command of the issue.
    if let Some(xml) = shared_data("dbat/script/camcaldemo/camcaldemo.xml") {
        let out = dir.join("camcal");
        let report = out.join("report.html");
        ok(&orient(&[
            "adjust",
            &s(&xml),
            "--out",
            &s(&out),
            "--html",
            &s(&report),
        ]));
        assert!(out.join("orientations.csv").is_file());
        assert_renders(
            &chromium,
            &report,
            &dir,
            8,
            &[
                "residuals-frame",
                "residuals-image-0",
                "distortion-radial",
                "distortion-decentring",
                "io-correlation",
                "coverage",
                "plan",
                "residuals-per-image",
                "residuals-per-group",
            ],
        );
    }

    // ins: a 5-minute land run with a GNSS outage.
    let land = dir.join("land");
    ok(&orient(&[
        "simulate",
        "--plan",
        "land",
        "--minutes",
        "5",
        "--gnss-outage",
        "100:160",
        "--out",
        &s(&land),
    ]));
    let ins_html = dir.join("ins.html");
    ok(&orient(&[
        "ins",
        "--config",
        &s(&land.join("config.yaml")),
        "--smooth",
        "--out",
        &s(&land.join("ins")),
        "--html",
        &s(&ins_html),
    ]));
    assert_renders(
        &chromium,
        &ins_html,
        &dir,
        5,
        &[
            "trajectory",
            "sigma-position",
            "sigma-attitude",
            "sensor-gyro_bias",
        ],
    );
    let html = std::fs::read_to_string(&ins_html).unwrap();
    assert!(
        html.contains("GNSS outages (gaps &gt; ") && html.matches("\nGNSS outage\n").count() >= 3,
        "the outage is in the table, the trajectory and both σ plots"
    );

    // GNSS/INS adjustment: the AIMS chain of the README.
    let aims = dir.join("aims");
    simulate_aims(&aims, "7");
    ok(&orient(&[
        "ins",
        "--config",
        &s(&aims.join("config.yaml")),
        "--smooth",
        "--out",
        &s(&aims.join("ins")),
    ]));
    let adjust_html = dir.join("adjustment.html");
    ok(&orient(&[
        "adjust",
        &s(&aims.join("project.xml")),
        "--sbet",
        &s(&aims.join("ins/sbet.out")),
        "--smrmsg",
        &s(&aims.join("ins/smrmsg.out")),
        "--exposures",
        &s(&aims.join("exposures.txt")),
        "--offset",
        "0.11,0.04,0.31",
        "--offset-prior-sigma",
        "0.01",
        "--html",
        &s(&adjust_html),
    ]));
    assert_renders(
        &chromium,
        &adjust_html,
        &dir,
        5,
        &[
            "plan",
            "residuals-per-image",
            "residuals-per-group",
            "gnss-ins-position",
            "gnss-ins-attitude",
        ],
    );

    // Real data: the rover's MEMS IMU and RTK positions, and the sxb aerial block.
    if let Some(config) = shared_data("rover-utias/config.yaml") {
        let rover_html = dir.join("rover.html");
        ok(&orient(&[
            "ins",
            "--config",
            &s(&config),
            "--smooth",
            "--out",
            &s(&dir.join("rover")),
            "--html",
            &s(&rover_html),
        ]));
        assert_renders(
            &chromium,
            &rover_html,
            &dir,
            5,
            &["trajectory", "sigma-position", "sigma-attitude"],
        );
    }
    if let Some(xml) = shared_data("dbat/script/sxb/sxb.xml") {
        let sxb_html = dir.join("sxb.html");
        ok(&orient(&["adjust", &s(&xml), "--html", &s(&sxb_html)]));
        assert_renders(
            &chromium,
            &sxb_html,
            &dir,
            3,
            &["plan", "residuals-per-image"],
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A failing adjustment writes no report: the page is rendered after the adjustment and
/// written atomically.
#[test]
fn a_failed_run_writes_no_report() {
    let dir = scratch_dir("html-reports-failed");
    let html = dir.join("report.html");
    let project = dir.join("missing.xml");
    let o = orient(&["adjust", &s(&project), "--html", &s(&html)]);
    assert!(!o.status.success());
    assert!(!html.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
