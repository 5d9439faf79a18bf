//! Bad BAL input: `orient bal` exits non-zero with one line naming file, line and field, and
//! never panics.

mod common;

use std::process::Command;

/// A valid 2-camera, 2-point, 3-observation file, one value per line after the observations.
fn valid_text() -> String {
    let mut s = String::from("2 2 3\n0 0 1.5 -2.0\n1 0 0.5 1.0\n1 1 -3.0 2.5\n");
    for cam in [
        [0.01, 0.02, 0.03, 0.1, 0.2, -5.0, 500.0, 0.0, 0.0],
        [0.02, -0.01, 0.0, -0.3, 0.1, -6.0, 510.0, 0.0, 0.0],
    ] {
        for v in cam {
            s += &format!("{v}\n");
        }
    }
    for p in [[0.1, 0.2, 0.3], [-0.2, 0.1, 0.4]] {
        for v in p {
            s += &format!("{v}\n");
        }
    }
    s
}

/// Runs `orient bal` on `text`; returns (exit success, stderr).
fn run(test: &str, text: &str) -> (bool, String, String) {
    let dir = common::scratch_dir(test);
    let file = dir.join("input.bal");
    std::fs::write(&file, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_orient"))
        .arg("bal")
        .arg(&file)
        .arg("--max-iterations")
        .arg("3")
        .output()
        .expect("run orient");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    (out.status.success(), stderr, file.display().to_string())
}

/// Asserts failure with exactly one line `error: FILE:LINE: field `FIELD`: …`.
fn assert_error(test: &str, text: &str, line: usize, field: &str, message: &str) {
    let (ok, stderr, file) = run(test, text);
    assert!(!ok, "{test}: expected a failure");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{test}: one line expected, got {stderr:?}");
    let expected = format!("error: {file}:{line}: field `{field}`: ");
    assert!(
        lines[0].starts_with(&expected),
        "{test}: {:?} does not start with {expected:?}",
        lines[0]
    );
    assert!(
        lines[0].contains(message),
        "{test}: {:?} lacks {message:?}",
        lines[0]
    );
}

#[test]
fn valid_file_solves() {
    // Three iterations do not converge this problem: NO_CONVERGENCE (exit 3), not an input
    // error.
    let (ok, stderr, _) = run("valid", &valid_text());
    assert!(
        ok || stderr.contains("NO_CONVERGENCE") && !stderr.contains("input.bal"),
        "{stderr}"
    );
}

#[test]
fn truncated_file() {
    let text = valid_text();
    let cut: String = text.lines().take(20).map(|l| format!("{l}\n")).collect();
    assert_error(
        "truncated",
        &cut,
        21,
        "camera[1].k1",
        "unexpected end of file",
    );
}

#[test]
fn non_number() {
    let text = valid_text().replacen("500\n", "5O0\n", 1);
    assert_error(
        "non-number",
        &text,
        11,
        "camera[0].f",
        "expected a number, found `5O0`",
    );
}

#[test]
fn camera_index_out_of_range() {
    let text = valid_text().replacen("1 1 -3", "2 1 -3", 1);
    assert_error(
        "camera-index",
        &text,
        4,
        "observation[2].camera_index",
        "out of range",
    );
}

#[test]
fn point_index_out_of_range() {
    let text = valid_text().replacen("1 1 -3", "1 7 -3", 1);
    assert_error(
        "point-index",
        &text,
        4,
        "observation[2].point_index",
        "out of range",
    );
}

#[test]
fn nan_value() {
    let text = valid_text().replacen("0.5 1", "NaN 1", 1);
    assert_error("nan", &text, 3, "observation[1].x", "not a finite number");
}

#[test]
fn negative_count() {
    let text = valid_text().replacen("2 2 3", "2 -2 3", 1);
    assert_error(
        "negative",
        &text,
        1,
        "num_points",
        "expected a non-negative integer, found `-2`",
    );
}

#[test]
fn missing_file_is_named() {
    let out = Command::new(env!("CARGO_BIN_EXE_orient"))
        .args(["bal", "/nonexistent/problem.txt"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("/nonexistent/problem.txt"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
}
