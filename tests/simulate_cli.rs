//! `orient simulate` writes a data set the KF-GINS readers read back.

mod common;

use std::process::Command;

#[test]
fn simulated_data_set_reads_back() {
    let dir = common::scratch_dir("simulate");
    let out = Command::new(env!("CARGO_BIN_EXE_orient"))
        .args([
            "simulate",
            "--out",
            dir.to_str().unwrap(),
            "--minutes",
            "1",
            "--grade",
            "tactical",
            "--rate",
            "100",
        ])
        .output()
        .expect("run orient simulate");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let imu = orient_io::kfgins::read_imu(&dir.join("imu.txt")).unwrap();
    let gnss = orient_io::kfgins::read_gnss(&dir.join("gnss.txt")).unwrap();
    let nav = orient_io::kfgins::read_nav(&dir.join("truth.nav")).unwrap();
    // One minute is the plan's first straight line alone (blocks of 300 s follow for longer).
    assert_eq!(imu.len(), 60 * 100);
    assert_eq!(gnss.len(), 61);
    assert_eq!(nav.len(), 60 * 100 + 1);
    assert!(imu.iter().all(|i| (i.dt - 0.01).abs() < 1e-12));
    let bad = Command::new(env!("CARGO_BIN_EXE_orient"))
        .args(["simulate", "--out", dir.to_str().unwrap(), "--minutes=-3"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--minutes"));
}
