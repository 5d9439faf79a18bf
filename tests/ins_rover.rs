//! Issue 15 must-show on real data: the UTIAS rover (`../shared/data/rover-utias`, SOURCE.md
//! there: 200 Hz MEMS IMU, 367 s, RTK-like fixes at 2.2 Hz with ~1 m jumps) processed as
//! `orient ins --config config.yaml` does it. With all fixes the forward filter and the smoother
//! follow them (antenna position at the fix times) to ≤ 0.25 m horizontal RMS, the smoother no
//! worse than the filter; roll and pitch within 3° RMS of `reference.txt`; no NaN in any
//! output. With three 25 s GNSS outages while the rover moves, the smoother is better than the
//! filter at the withheld fixes (the peer comparison with pyins is
//! `benches/peers/ins_rover_vs_pyins.sh`).

mod common;

use std::path::Path;

use orient_ins::motion_alignment::MotionAlignment;
use orient_ins::processing::{process, Processed, ProcessingOptions};
use orient_ins::sensors::GnssFix;
use orient_ins::smoother::{forward_solution, SolutionEpoch};
use orient_ins::withheld::{antenna_errors, horizontal_rms_max};
use orient_ins::{roll_pitch_heading_from_rot_nav_from_body, GpsTime};
use orient_io::ins_processing::{
    align_input_in_motion, read_input, write_solution, InsInput, InsPaths, InsSummary,
};

/// Outages (s from the first IMU epoch) while the rover moves at 0.3–0.4 m/s.
const OUTAGES: [(f64, f64); 3] = [(60.0, 85.0), (150.0, 175.0), (260.0, 285.0)];

fn input(config: &Path, out: &Path) -> InsInput {
    read_input(&InsPaths {
        config: config.to_path_buf(),
        imu: None,
        gnss: None,
        out: Some(out.to_path_buf()),
    })
    .expect("reads the rover data")
}

/// The repository's tuned configuration (`docs/examples/rover-utias.yaml`) on the shared files.
fn tuned_input(shared_config: &Path, out: &Path) -> InsInput {
    read_input(&InsPaths {
        config: Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/examples/rover-utias.yaml"),
        imu: Some(shared_config.with_file_name("imu.txt")),
        gnss: Some(shared_config.with_file_name("gnss_rtk.txt")),
        out: Some(out.to_path_buf()),
    })
    .expect("reads the rover data with the tuned configuration")
}

/// RMS of the heading difference (deg) of `epochs` to `reference`.
fn heading_rms(epochs: &[SolutionEpoch], reference: &[(GpsTime, [f64; 3])]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (t, rph) in reference {
        let k = epochs.partition_point(|e| e.state.time < *t);
        let Some(e) = epochs.get(k).filter(|e| (e.state.time - *t).abs() <= 0.01) else {
            continue;
        };
        let (_, _, h) = roll_pitch_heading_from_rot_nav_from_body(
            e.state.rot_nav_from_body.to_rotation_matrix().matrix(),
        );
        sum += ((h.to_degrees() - rph[2] + 180.0).rem_euclid(360.0) - 180.0).powi(2);
        n += 1;
    }
    (sum / n.max(1) as f64).sqrt()
}

fn run(input: &InsInput, outages: &[(f64, f64)]) -> Processed {
    let options = ProcessingOptions {
        smooth: true,
        gnss_outages: outages.to_vec(),
        ..ProcessingOptions::default()
    };
    process(
        &input.integration,
        &input.initial,
        &input.imu,
        &input.measurements,
        &options,
    )
    .expect("processes the rover data")
}

fn fixes(input: &InsInput) -> Vec<GnssFix> {
    input.fixes()
}

/// Horizontal RMS (m) of `epochs`' antenna at `fixes`.
fn rms_at(p: &Processed, epochs: &[SolutionEpoch], fixes: &[GnssFix]) -> f64 {
    let lever = p.pass.final_sensors.lever_arm_in_body;
    let errors = antenna_errors(&p.pass.ellipsoid, epochs, &lever, fixes);
    assert!(errors.len() + 20 >= fixes.len(), "fixes in the span");
    horizontal_rms_max(&errors).expect("errors").0
}

/// `reference.txt`: time, lat, lon, h, roll, pitch, heading (deg).
fn reference(path: &Path) -> Vec<(GpsTime, [f64; 3])> {
    std::fs::read_to_string(path)
        .expect("reference.txt")
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .map(|x| x.parse().expect("number"))
                .collect();
            (GpsTime(v[0]), [v[4], v[5], v[6]])
        })
        .collect()
}

/// RMS of the roll and pitch differences (deg) of `epochs` (the nearest epoch) to `reference`.
fn roll_pitch_rms(epochs: &[SolutionEpoch], reference: &[(GpsTime, [f64; 3])]) -> [f64; 2] {
    let (mut sum, mut n) = ([0.0; 2], 0usize);
    for (t, rph) in reference {
        let k = epochs.partition_point(|e| e.state.time < *t);
        let Some(e) = epochs.get(k) else { continue };
        if k == 0 || (e.state.time - *t).abs() > 0.01 {
            continue;
        }
        let (r, p, _) = roll_pitch_heading_from_rot_nav_from_body(
            e.state.rot_nav_from_body.to_rotation_matrix().matrix(),
        );
        let wrap = |d: f64| (d + 180.0).rem_euclid(360.0) - 180.0;
        sum[0] += wrap(r.to_degrees() - rph[0]).powi(2);
        sum[1] += wrap(p.to_degrees() - rph[1]).powi(2);
        n += 1;
    }
    assert!(n > 700, "{n} reference epochs compared");
    sum.map(|s| (s / n as f64).sqrt())
}

fn finite(e: &SolutionEpoch) -> bool {
    let s = &e.state;
    [s.position.lat, s.position.lon, s.position.height]
        .iter()
        .chain(s.vel_in_ned.iter())
        .chain(s.rot_nav_from_body.coords.iter())
        .chain(e.sigma.iter())
        .all(|v| v.is_finite())
}

fn contains_null(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Null => true,
        serde_json::Value::Array(a) => a.iter().any(contains_null),
        serde_json::Value::Object(o) => o.values().any(contains_null),
        _ => false,
    }
}

#[test]
fn the_rover_follows_its_fixes_and_the_reference_attitude() {
    let Some(config) = common::shared_data("rover-utias/config.yaml") else {
        return;
    };
    let dir = common::scratch_dir("ins-rover");
    let input = input(&config, &dir);
    let processed = run(&input, &[]);
    let pass = &processed.pass;
    let forward: Vec<SolutionEpoch> = forward_solution(pass).epochs(pass).collect();
    let smoothed = &processed.epochs;
    let fixes = fixes(&input);
    let (rms_forward, rms_smoothed) = (
        rms_at(&processed, &forward, &fixes),
        rms_at(&processed, smoothed, &fixes),
    );
    let reference = reference(&config.with_file_name("reference.txt"));
    let (att_forward, att_smoothed) = (
        roll_pitch_rms(&forward, &reference),
        roll_pitch_rms(smoothed, &reference),
    );
    println!(
        "rover: antenna at {} fixes, horizontal RMS forward {rms_forward:.3} m, smoothed \
         {rms_smoothed:.3} m; roll/pitch RMS vs reference forward {:.2}°/{:.2}°, smoothed \
         {:.2}°/{:.2}°; {} re-acquisitions",
        fixes.len(),
        att_forward[0],
        att_forward[1],
        att_smoothed[0],
        att_smoothed[1],
        pass.reacquisitions.len()
    );
    assert!(rms_forward <= 0.25, "forward {rms_forward} m");
    assert!(
        rms_smoothed <= rms_forward,
        "smoothed {rms_smoothed} m vs forward {rms_forward} m"
    );
    for a in att_forward.iter().chain(att_smoothed.iter()) {
        assert!(
            *a <= 3.0,
            "roll/pitch RMS {a}° (forward {att_forward:?}, smoothed {att_smoothed:?})"
        );
    }

    // No NaN anywhere: every epoch of both solutions, the written files and the summary.
    assert!(forward.iter().chain(smoothed.iter()).all(finite));
    let files = write_solution(&input, &processed, 0).expect("writes");
    let nav = std::fs::read_to_string(&files.nav).expect("navresult.nav");
    assert!(
        !nav.to_ascii_lowercase().contains("nan"),
        "NaN in navresult.nav"
    );
    let summary = InsSummary {
        input: &input,
        processed: &processed,
        files: &files,
        selection: ProcessingOptions::default().selection,
        zupt: false,
        nhc: false,
        output_interval_s: 0.0,
        gnss_outages: &[],
    };
    // serde_json writes a non-finite number as null; `withheld`, `nhc_mean_nis` and
    // `alignment` are null without outages, constraints and alignment.
    let mut json = serde_json::to_value(summary.json()).expect("JSON");
    for key in ["withheld", "nhc_mean_nis", "alignment"] {
        json.as_object_mut().expect("object").remove(key);
    }
    assert!(!contains_null(&json), "{json}");
    for path in [&files.sbet, &files.smrmsg] {
        let bytes = std::fs::read(path).expect("written");
        assert!(
            bytes
                .chunks_exact(8)
                .all(|c| f64::from_le_bytes(c.try_into().unwrap()).is_finite()),
            "{} holds a non-finite number",
            path.display()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn in_outages_the_smoother_beats_the_filter_at_the_withheld_fixes() {
    let Some(config) = common::shared_data("rover-utias/config.yaml") else {
        return;
    };
    let dir = common::scratch_dir("ins-rover-outages");
    let input = input(&config, &dir);
    let processed = run(&input, &OUTAGES);
    let (forward, _) = horizontal_rms_max(&processed.withheld_forward).expect("forward");
    let smoothed = processed.withheld_smoothed.as_deref().expect("smoothed");
    let (smoothed, smoothed_max) = horizontal_rms_max(smoothed).expect("smoothed");
    println!(
        "rover, outages {OUTAGES:?} s: {} fixes withheld; horizontal RMS at them forward \
         {forward:.3} m, smoothed {smoothed:.3} m (max {smoothed_max:.3} m)",
        processed.withheld.len()
    );
    assert!(processed.withheld.len() > 150);
    assert_eq!(processed.withheld_forward.len(), processed.withheld.len());
    assert!(
        forward.is_finite() && smoothed < forward,
        "{smoothed} vs {forward}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 15 item 3 on the rover: the tuned MEMS noise (`docs/examples/rover-utias.yaml`: VRW,
/// ARW and accelerometer bias from the data, non-holonomic constraints) makes the σ honest — the
/// mean NIS of the fixes within the gate near 3 instead of well above — and the heading better,
/// and bounds the error in the outages better than the shared configuration.
#[test]
fn tuned_mems_noise_gives_honest_nis_and_a_better_heading() {
    let Some(config) = common::shared_data("rover-utias/config.yaml") else {
        return;
    };
    let dir = common::scratch_dir("ins-rover-tuned");
    let reference = reference(&config.with_file_name("reference.txt"));
    let summary = |input: &InsInput, p: &Processed| {
        let stats = orient_ins::processing::update_stats(
            &p.pass,
            orient_ins::integration::MeasurementKind::Position,
        );
        let forward: Vec<SolutionEpoch> = forward_solution(&p.pass).epochs(&p.pass).collect();
        (
            stats.mean_nis_within_gate,
            heading_rms(&forward, &reference),
            rms_at(p, &forward, &fixes(input)),
        )
    };
    let (shared, tuned) = (input(&config, &dir), tuned_input(&config, &dir));
    assert!(
        tuned.integration.nhc.is_some(),
        "nhcstd turns the constraints on"
    );
    let (nis_shared, heading_shared, _) = summary(&shared, &run(&shared, &[]));
    let (nis, heading, rms) = summary(&tuned, &run(&tuned, &[]));
    let outages = run(&tuned, &OUTAGES);
    let shared_outages = run(&shared, &OUTAGES);
    let at_withheld = |p: &Processed| {
        let f = horizontal_rms_max(&p.withheld_forward).expect("forward").0;
        let s = horizontal_rms_max(p.withheld_smoothed.as_deref().expect("smoothed"))
            .expect("smoothed")
            .0;
        (f, s)
    };
    let ((forward, smoothed), (forward_shared, smoothed_shared)) =
        (at_withheld(&outages), at_withheld(&shared_outages));
    println!(
        "rover, mean NIS within the gate {nis_shared:.2} shared config -> {nis:.2} tuned; heading \
         RMS vs reference {heading_shared:.2}° -> {heading:.2}°; all fixes forward {rms:.3} m; \
         withheld forward {forward_shared:.2} -> {forward:.2} m, smoothed {smoothed_shared:.2} -> \
         {smoothed:.2} m"
    );
    assert!((2.0..=3.5).contains(&nis), "NIS {nis}");
    assert!(nis_shared > nis, "{nis_shared} vs {nis}");
    assert!(
        heading < 0.6 * heading_shared,
        "{heading}° vs {heading_shared}°"
    );
    assert!(rms <= 0.25, "{rms} m");
    assert!(forward < 0.5 * forward_shared && smoothed < forward);

    // In-motion alignment from a configured heading 180° off: the course and levelling replace
    // it, and the run is as good as from the right heading.
    let mut turned = tuned_input(&config, &dir);
    let q = &mut turned.initial.state.rot_nav_from_body;
    *q = nalgebra::UnitQuaternion::from_axis_angle(
        &nalgebra::Vector3::z_axis(),
        std::f64::consts::PI,
    ) * *q;
    align_input_in_motion(&mut turned, &MotionAlignment::default()).expect("aligns");
    let a = turned.alignment.expect("aligned");
    let (nis_aligned, heading_aligned, rms_aligned) = summary(&turned, &run(&turned, &[]));
    println!(
        "rover, configured heading 180° off, aligned in motion at {:.3} s ({:.2} m/s, heading \
         {:.1}°): NIS within the gate {nis_aligned:.2}, heading RMS {heading_aligned:.2}°, all \
         fixes {rms_aligned:.3} m",
        a.initial.state.time.seconds(),
        a.speed,
        a.heading.to_degrees()
    );
    assert!(
        a.initial.state.time.seconds() - input(&config, &dir).initial.state.time.seconds() < 10.0
    );
    assert!(heading_aligned < 1.2 * heading && rms_aligned <= 0.25 && nis_aligned <= 3.5);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 15 item 4: `orient ins --diagnose` on the raw variant (`scripts/rover-raw-variant`: IMU
/// axes as NaveGo ships them, x to the rover's right; positioning clock 4.8 s late) finds the
/// 90° mounting and the 4.8 s lag, and on the repaired files (almost) none.
#[test]
fn diagnose_finds_the_mounting_and_the_lag_of_the_raw_variant() {
    let Some(config) = common::shared_data("rover-utias/config.yaml") else {
        return;
    };
    let dir = common::scratch_dir("ins-rover-raw");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/rover-raw-variant");
    let made = std::process::Command::new("python3")
        .arg(&script)
        .arg(&dir)
        .arg("--data")
        .arg(config.parent().expect("folder"))
        .output()
        .expect("python3 runs the script");
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let diagnose = |config: &Path| -> serde_json::Value {
        let out = common::orient(&[
            "ins",
            "--config",
            config.to_str().expect("UTF-8"),
            "--diagnose",
            "--json",
            "-q",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).expect("JSON")
    };
    let get = |d: &serde_json::Value, key: &str| {
        let e = &d[key];
        (
            e["value"].as_f64().expect(key),
            e["sigma"].as_f64().expect(key),
        )
    };
    let (raw, repaired) = (diagnose(&dir.join("config.yaml")), diagnose(&config));
    let ((lag, lag_sigma), (yaw, yaw_sigma)) =
        (get(&raw, "gnss_late_s"), get(&raw, "mounting_yaw_deg"));
    let ((lag0, lag0_sigma), (yaw0, yaw0_sigma)) = (
        get(&repaired, "gnss_late_s"),
        get(&repaired, "mounting_yaw_deg"),
    );
    println!(
        "raw variant: GNSS late {lag:.3} ± {lag_sigma:.3} s, mounting yaw {yaw:.1} ± {yaw_sigma:.1}°; \
         repaired files: {lag0:.3} ± {lag0_sigma:.3} s, {yaw0:.1} ± {yaw0_sigma:.1}°"
    );
    // The raw variant: 90° and 4.8 s within 2σ (the lag: 4σ — the σ is statistical, the course
    // of a skid-steered rover lags its heading in turns by a few tenths of a second).
    assert!(
        (yaw - 90.0).abs() <= 2.0 * yaw_sigma,
        "{yaw} ± {yaw_sigma}°"
    );
    assert!(
        (lag - 4.8).abs() <= 4.0 * lag_sigma,
        "{lag} ± {lag_sigma} s"
    );
    // What the script changed is found exactly: raw − repaired.
    assert!((yaw - yaw0 - 90.0).abs() < 1.0, "{yaw} − {yaw0}");
    assert!((lag - lag0 - 4.8).abs() < 0.05, "{lag} − {lag0}");
    let _ = std::fs::remove_dir_all(&dir);
}
