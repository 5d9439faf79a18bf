//! `orient ins` end to end on a data set from `orient simulate`: the smoothed navigation result
//! against the truth, the SBET/SMRMSG files, the JSON summary, and bad input.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn orient(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_orient"))
        .args(args)
        .output()
        .expect("run orient")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn simulate(dir: &Path, minutes: &str) {
    ok(&orient(&[
        "simulate",
        "--out",
        dir.to_str().unwrap(),
        "--minutes",
        minutes,
        "--seed",
        "3",
    ]));
}

/// RMS of the horizontal and vertical position difference (m) and the largest attitude
/// difference (″) of `nav` against `truth` at common epochs.
fn compare(nav: &Path, truth: &Path) -> (f64, f64, f64, usize) {
    let e = orient_ins::Ellipsoid::WGS84;
    let nav = orient_io::kfgins::read_nav(nav).unwrap();
    let truth = orient_io::kfgins::read_nav(truth).unwrap();
    let dt = truth[1].state.time - truth[0].state.time;
    let (mut h, mut v, mut att, mut n) = (0.0, 0.0, 0.0f64, 0usize);
    for ep in &nav {
        let k = ((ep.state.time - truth[0].state.time) / dt).round() as usize;
        let Some(t) = truth.get(k) else { continue };
        if (t.state.time - ep.state.time).abs() > 1e-6 {
            continue;
        }
        let d = orient_ins::integration::ned_difference(&e, &ep.state.position, &t.state.position);
        h += d.x * d.x + d.y * d.y;
        v += d.z * d.z;
        let a = (ep.state.rot_nav_from_body.inverse() * t.state.rot_nav_from_body).angle();
        att = att.max(a * 206_264.806);
        n += 1;
    }
    ((h / n as f64).sqrt(), (v / n as f64).sqrt(), att, n)
}

#[test]
fn smoothed_solution_of_a_simulated_flight_matches_the_truth() {
    let dir = common::scratch_dir("ins-cli");
    simulate(&dir, "10");
    let out_dir = dir.join("out");
    let stdout = ok(&orient(&[
        "ins",
        "--config",
        dir.join("config.yaml").to_str().unwrap(),
        "--smooth",
        "--out",
        out_dir.to_str().unwrap(),
        "--json",
    ]));
    let summary: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON object");
    assert_eq!(summary["state_dimension"], 21);
    assert_eq!(summary["smoothed"], true);
    assert!(
        summary["gnss_accepted"].as_u64().unwrap() >= 650,
        "{summary}"
    );
    let (h, v, att, n) = compare(&out_dir.join("navresult.nav"), &dir.join("truth.nav"));
    println!("smoothed vs truth over {n} epochs: horizontal RMS {h:.4} m, vertical {v:.4} m, attitude max {att:.2}″");
    assert!(n > 130_000);
    assert!(h < 0.02 && v < 0.02, "{h} {v}");
    assert!(att < 20.0, "{att}″");
    // SBET and SMRMSG: one record per epoch written, finite, σ in arc-minutes.
    let sbet = orient_io::sbet::read_sbet(&out_dir.join("sbet.out")).unwrap();
    let rms = orient_io::sbet::read_smrmsg(&out_dir.join("smrmsg.out")).unwrap();
    assert_eq!(
        sbet.len(),
        summary["epochs_written"].as_u64().unwrap() as usize
    );
    assert_eq!(rms.len(), sbet.len());
    let mid = &rms[rms.len() / 2];
    assert!(
        mid.sigma_pos_ned_m.iter().all(|s| *s > 0.001 && *s < 0.05),
        "{mid:?}"
    );
    assert!(
        mid.sigma_roll_pitch_heading_arcmin
            .iter()
            .all(|s| *s > 0.0 && *s < 1.0),
        "{mid:?}"
    );

    // The forward solution at 1 Hz: fewer epochs, larger errors than the smoother's.
    let fwd_dir = dir.join("forward");
    ok(&orient(&[
        "ins",
        "--config",
        dir.join("config.yaml").to_str().unwrap(),
        "--out",
        fwd_dir.to_str().unwrap(),
        "--output-interval",
        "1",
    ]));
    let (hf, vf, _, nf) = compare(&fwd_dir.join("navresult.nav"), &dir.join("truth.nav"));
    println!("forward vs truth over {nf} epochs: horizontal RMS {hf:.4} m, vertical {vf:.4} m");
    assert!((655..=665).contains(&nf), "{nf}");
    assert!(hf > h, "forward {hf} vs smoothed {h}");
}

#[test]
fn bad_input_names_file_line_and_field() {
    let dir = common::scratch_dir("ins-cli-bad");
    simulate(&dir, "1");
    let config = dir.join("config.yaml");
    let text = std::fs::read_to_string(&config).unwrap();
    let run = |cfg: &Path, extra: &[&str]| {
        let mut args = vec!["ins", "--config", cfg.to_str().unwrap(), "--out"];
        let out = dir.join("out");
        let out = out.to_str().unwrap().to_string();
        args.push(&out);
        args.extend_from_slice(extra);
        let o = orient(&args);
        assert!(!o.status.success(), "accepted {extra:?}");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    // A configuration key of the wrong type.
    let bad = dir.join("bad.yaml");
    std::fs::write(
        &bad,
        text.replace("imudatarate: 200.0", "imudatarate: fast"),
    )
    .unwrap();
    let err = run(&bad, &[]);
    assert!(
        err.contains("bad.yaml:") && err.contains("imudatarate"),
        "{err}"
    );
    // A GNSS σ of zero, a NaN in the IMU, time going backwards.
    let gnss = std::fs::read_to_string(dir.join("gnss.txt")).unwrap();
    let mut lines: Vec<String> = gnss.lines().map(str::to_string).collect();
    let fields: Vec<&str> = lines[5].split_whitespace().collect();
    lines[5] = format!("{} 0.0 {} {}", fields[..4].join(" "), fields[5], fields[6]);
    std::fs::write(dir.join("gnss_bad.txt"), lines.join("\n")).unwrap();
    let err = run(
        &config,
        &["--gnss", dir.join("gnss_bad.txt").to_str().unwrap()],
    );
    assert!(
        err.contains("gnss_bad.txt:6") && err.contains("sigma_n_m"),
        "{err}"
    );
    let imu = std::fs::read_to_string(dir.join("imu.txt")).unwrap();
    let mut lines: Vec<String> = imu.lines().map(str::to_string).collect();
    let f: Vec<String> = lines[10].split_whitespace().map(str::to_string).collect();
    lines[10] = format!("{} NaN {}", f[0], f[2..].join(" "));
    std::fs::write(dir.join("imu_nan.txt"), lines.join("\n")).unwrap();
    let err = run(
        &config,
        &["--imu", dir.join("imu_nan.txt").to_str().unwrap()],
    );
    assert!(
        err.contains("imu_nan.txt:11") && err.contains("dtheta_x"),
        "{err}"
    );
    let mut lines: Vec<String> = imu.lines().map(str::to_string).collect();
    lines.swap(20, 21);
    std::fs::write(dir.join("imu_back.txt"), lines.join("\n")).unwrap();
    let err = run(
        &config,
        &["--imu", dir.join("imu_back.txt").to_str().unwrap()],
    );
    assert!(
        err.contains("imu_back.txt:22") && err.contains("time"),
        "{err}"
    );
    // A missing file and no output folder.
    let err = run(&config, &["--imu", dir.join("nope.txt").to_str().unwrap()]);
    assert!(err.contains("nope.txt"), "{err}");
    let o = orient(&["ins", "--config", config.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("outputpath"));
    // Nothing was written by the failed runs.
    assert!(!dir.join("out").join("navresult.nav").exists());
}

/// A land vehicle with a GNSS outage during its stop (it brakes over 160–165 s, stands until
/// 180 s): with `--zupt` the detector holds it, without it the tactical IMU drifts. The drift is
/// the largest change of the position error from its value at 167 s, up to 179 s.
#[test]
fn automatic_zupt_holds_a_stopped_van_through_an_outage() {
    let dir = common::scratch_dir("ins-cli-zupt");
    ok(&orient(&[
        "simulate",
        "--out",
        dir.to_str().unwrap(),
        "--plan",
        "land",
        "--minutes",
        "3",
        "--grade",
        "tactical",
        "--gnss-outage",
        "161:179",
    ]));
    let run = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let summary = ins_json(&dir.join("config.yaml"), &out, extra);
        let e = orient_ins::Ellipsoid::WGS84;
        let nav = orient_io::kfgins::read_nav(&out.join("navresult.nav")).unwrap();
        let truth = orient_io::kfgins::read_nav(&dir.join("truth.nav")).unwrap();
        let errors: Vec<_> = nav
            .iter()
            .filter(|n| (167.0..179.0).contains(&n.state.time.seconds()))
            .map(|n| {
                let k = (n.state.time.seconds() * 200.0).round() as usize;
                orient_ins::integration::ned_difference(
                    &e,
                    &n.state.position,
                    &truth[k].state.position,
                )
            })
            .collect();
        let worst = errors
            .iter()
            .map(|d| (d - errors[0]).norm())
            .fold(0.0f64, f64::max);
        (summary["zupt_accepted"].as_u64().unwrap(), worst)
    };
    let (n_without, without) = run("plain", &[]);
    let (n_with, with) = run("zupt", &["--zupt"]);
    println!("outage at a stop: drift {without:.4} m without ZUPT, {with:.4} m with {n_with} automatic ZUPTs");
    assert_eq!(n_without, 0);
    assert!(n_with >= 150, "{n_with} ZUPTs");
    assert!(with < 0.01 && with * 10.0 < without, "{with} vs {without}");
}

/// `orient ins --config config --out out --json extra…`: the JSON summary.
fn ins_json(config: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "ins",
        "--config",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    serde_json::from_str(ok(&orient(&args)).trim()).expect("one JSON object")
}

/// `simulate --plan land` for 2 min with `grade` (and GNSS outages `START:END`) into `dir`.
fn simulate_land(dir: &Path, grade: &str, outages: &[&str]) {
    let mut args = vec![
        "simulate",
        "--out",
        dir.to_str().unwrap(),
        "--plan",
        "land",
        "--grade",
        grade,
        "--minutes",
        "2",
        "--seed",
        "3",
    ];
    for o in outages {
        args.extend(["--gnss-outage", o]);
    }
    ok(&orient(&args));
}

/// Issue 15 item 4: without `--smooth` the SMRMSG file and the JSON `last_epoch` carry the
/// forward filter's σ — growing through a 30 s GNSS outage, not the initial σ repeated.
#[test]
fn forward_run_writes_the_filters_sigma() {
    let dir = common::scratch_dir("ins-cli-forward-sigma");
    simulate_land(&dir, "tactical", &["60:90"]);
    let out_dir = dir.join("out");
    let summary = ins_json(&dir.join("config.yaml"), &out_dir, &[]);
    let rms = orient_io::sbet::read_smrmsg(&out_dir.join("smrmsg.out")).unwrap();
    let horizontal = |t: f64| {
        let r = rms.iter().rev().find(|r| r.time.seconds() <= t).unwrap();
        r.sigma_pos_ned_m[0].hypot(r.sigma_pos_ned_m[1])
    };
    let (first, before, end) = (horizontal(0.01), horizontal(59.9), horizontal(89.9));
    println!("SMRMSG horizontal σ: first {first:.4} m, before the outage {before:.4} m, at its end {end:.4} m");
    assert!(end > 3.0 * before, "{before} → {end}");
    let last = summary["last_epoch"]["sigma_pos_ned_m"][0]
        .as_f64()
        .unwrap();
    assert!(
        (last - 0.05).abs() > 0.01,
        "last σ N {last} m: the initial 0.05 m"
    );
}

/// Issue 15 item 2: scale factors with zero σ (`gsstd`/`asstd` 0, no `initsgstd`/`initsastd`)
/// are fixed states: `--smooth` runs (it failed with "innovation covariance is singular") and
/// reports them with σ 0.
#[test]
fn zero_sigma_scale_factors_smooth() {
    let dir = common::scratch_dir("ins-cli-zero-sigma");
    simulate_land(&dir, "mems", &[]);
    let config = dir.join("config.yaml");
    let text: String = std::fs::read_to_string(&config)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("initsgstd") && !l.starts_with("initsastd"))
        .map(|l| match l.trim_start() {
            s if s.starts_with("gsstd:") => "  gsstd: [0, 0, 0]\n".to_string(),
            s if s.starts_with("asstd:") => "  asstd: [0, 0, 0]\n".to_string(),
            _ => format!("{l}\n"),
        })
        .collect();
    std::fs::write(&config, text).unwrap();
    let summary = ins_json(
        &config,
        &dir.join("out"),
        &["--states", "kf-gins", "--smooth"],
    );
    assert_eq!(summary["smoothed"], true);
    for block in ["gyro_scale", "accel_scale"] {
        let s = &summary["sensors"][block];
        assert_eq!(s["sigma"], serde_json::json!([0.0, 0.0, 0.0]), "{summary}");
        assert_eq!(s["value"], serde_json::json!([0.0, 0.0, 0.0]), "{summary}");
    }
    let (h, v, _, n) = compare(&dir.join("out/navresult.nav"), &dir.join("truth.nav"));
    println!("zero-σ scale factors, smoothed vs truth over {n} epochs: horizontal RMS {h:.4} m, vertical {v:.4} m");
    assert!(h.is_finite() && h < 0.1 && v < 0.1, "{h} {v}");
}

/// Issue 15 item 1: GNSS fixes stepping 1 m north 2 s into a MEMS land run are re-acquired,
/// and the JSON summary says when, with the mean NIS and the count over the gate; with
/// `gatereaction: off` in the configuration nothing is re-acquired; `--gate` sets the
/// probability.
#[test]
fn a_step_in_the_fixes_is_reacquired_and_reported() {
    let dir = common::scratch_dir("ins-cli-reacquire");
    simulate_land(&dir, "mems", &[]);
    let gnss = dir.join("gnss.txt");
    let text: String = std::fs::read_to_string(&gnss)
        .unwrap()
        .lines()
        .map(|l| {
            let mut f: Vec<String> = l.split_whitespace().map(str::to_owned).collect();
            if f.len() >= 7 && f[0].parse::<f64>().unwrap() >= 2.0 {
                let lat: f64 = f[1].parse().unwrap();
                f[1] = format!("{:.12}", lat + 1.0 / 110_850.0);
            }
            f.join(" ") + "\n"
        })
        .collect();
    std::fs::write(&gnss, text).unwrap();
    let config = dir.join("config.yaml");
    let run = |config: &Path, extra: &[&str]| ins_json(config, &dir.join("out"), extra);
    let summary = run(&config, &[]);
    let times: Vec<f64> = summary["reacquisitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["time_s"].as_f64().unwrap())
        .collect();
    println!(
        "re-acquired at {times:?} s; {} refused, mean NIS {}, {} over the gate",
        summary["gnss_refused"], summary["gnss_mean_nis"], summary["gnss_over_gate"]
    );
    assert!(
        !times.is_empty() && times[0] > 2.0 && times[0] <= 5.0,
        "{times:?}"
    );
    assert_eq!(summary["gate"]["reaction"], "inflate");
    assert!(summary["gnss_refused"].as_u64().unwrap() <= 5, "{summary}");
    assert!(
        summary["gnss_mean_nis"].as_f64().unwrap() < 20.0,
        "{summary}"
    );
    let off = dir.join("off.yaml");
    let text = std::fs::read_to_string(&config).unwrap() + "gatereaction: off\n";
    std::fs::write(&off, text).unwrap();
    let locked = run(&off, &["--gate", "0.99"]);
    assert_eq!(locked["gate"]["probability"], 0.99);
    assert_eq!(locked["reacquisitions"], serde_json::json!([]));
    println!(
        "gatereaction: off — {} of {} fixes refused",
        locked["gnss_refused"], locked["gnss_fixes"]
    );
    assert!(locked["gnss_refused"].as_u64().unwrap() > 50, "{locked}");
}

/// Issue 15 item 6: a 13-column GNSS file (KF-GINS's with the antenna velocity and its σ) gives
/// velocity updates besides the positions, reported in the summary; a record of 10 columns is
/// an error naming file, line and the missing column.
#[test]
fn gnss_velocity_columns_are_velocity_updates() {
    let dir = common::scratch_dir("ins-cli-gnss-velocity");
    simulate_land(&dir, "mems", &[]);
    let truth = orient_io::kfgins::read_nav(&dir.join("truth.nav")).unwrap();
    let t0 = truth[0].state.time;
    let dt = truth[1].state.time - t0;
    let gnss = dir.join("gnss.txt");
    let text: String = std::fs::read_to_string(&gnss)
        .unwrap()
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            let t: f64 = f[0].parse().unwrap();
            let k = ((t - t0.seconds()) / dt).round() as usize;
            let v = truth[k].state.vel_in_ned;
            format!(
                "{} {:.4} {:.4} {:.4} 0.05 0.05 0.05\n",
                f.join(" "),
                v.x,
                v.y,
                v.z
            )
        })
        .collect();
    std::fs::write(&gnss, &text).unwrap();
    let config = dir.join("config.yaml");
    let summary = ins_json(&config, &dir.join("out"), &[]);
    let (accepted, fixes) = (
        summary["gnss_velocity_accepted"].as_u64().unwrap(),
        summary["gnss_accepted"].as_u64().unwrap(),
    );
    let rms: Vec<f64> = summary["gnss_velocity_innovation_rms_ned_m_per_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    println!("{accepted} velocity updates beside {fixes} fixes, innovation RMS {rms:?} m/s");
    assert!(accepted + 2 >= fixes && fixes > 100, "{summary}");
    assert!(rms.iter().all(|r| *r > 0.0 && *r < 0.1), "{rms:?}");

    let short: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let f: Vec<&str> = l.split_whitespace().collect();
            let n = if i == 4 { 10 } else { f.len() };
            f[..n].join(" ") + "\n"
        })
        .collect();
    std::fs::write(&gnss, short).unwrap();
    let out = orient(&[
        "ins",
        "--config",
        config.to_str().unwrap(),
        "--out",
        dir.join("out2").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("gnss.txt:5: field `sigma_vel_n_m_per_s`: missing"),
        "{stderr}"
    );
}
