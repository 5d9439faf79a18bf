//! A solve that gives no solution never looks like success (docs/exit-codes.md): FAILURE → exit
//! 4, NO_CONVERGENCE → exit 3, the report still printed with the reason, and no result file
//! unless `--write-anyway` (the exit code stays). Cases from the mutation campaign: a
//! BAL coordinate of 1e308 (5 invalid steps), a point at 1e20 (the parameter tolerance met at
//! iteration 1 with the cost unchanged: a false convergence), every point behind its camera
//! (every residual and Jacobian zeroed); a point behind all its cameras is named as a warning.

mod common;

use std::path::Path;
use std::process::Command;

/// `R(w) p` by Rodrigues' formula (BAL's angle-axis camera rotation).
fn rotate(w: [f64; 3], p: [f64; 3]) -> [f64; 3] {
    let theta = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let k = w.map(|v| v / theta);
    let (c, s) = (theta.cos(), theta.sin());
    let kxp = [
        k[1] * p[2] - k[2] * p[1],
        k[2] * p[0] - k[0] * p[2],
        k[0] * p[1] - k[1] * p[0],
    ];
    let kdp = k[0] * p[0] + k[1] * p[1] + k[2] * p[2];
    [0, 1, 2].map(|i| p[i] * c + kxp[i] * s + k[i] * kdp * (1.0 - c))
}

/// A BAL problem: 3 cameras (slightly rotated, f 500, no distortion) 10 m in front of 20
/// points, observations exact. `edit` changes the parameter lines (cameras then points, one value per
/// line) before they are written.
fn bal(edit: impl Fn(&mut Vec<f64>)) -> String {
    let cams: Vec<[f64; 9]> = (0..3)
        .map(|k| {
            let t = k as f64;
            [0.05, -0.03 * t, 0.02, 0.3 * t, -0.1, -10.0, 500.0, 0.0, 0.0]
        })
        .collect();
    let points: Vec<[f64; 3]> = (0..20)
        .map(|j| {
            let t = j as f64;
            [(t * 0.7).sin(), (t * 1.3).cos(), 0.5 * (t * 0.4).sin()]
        })
        .collect();
    let mut s = format!(
        "{} {} {}\n",
        cams.len(),
        points.len(),
        cams.len() * points.len()
    );
    for (i, c) in cams.iter().enumerate() {
        for (j, p) in points.iter().enumerate() {
            let r = rotate([c[0], c[1], c[2]], *p);
            let q = [r[0] + c[3], r[1] + c[4], r[2] + c[5]];
            let (u, v) = (-c[6] * q[0] / q[2], -c[6] * q[1] / q[2]);
            s += &format!("{i} {j} {u:.9} {v:.9}\n");
        }
    }
    let mut values: Vec<f64> = cams
        .iter()
        .flatten()
        .chain(points.iter().flatten())
        .copied()
        .collect();
    edit(&mut values);
    for v in values {
        s += &format!("{v:e}\n");
    }
    s
}

/// Index of coordinate `axis` of point `j` in the parameter lines.
fn point_value(j: usize, axis: usize) -> usize {
    27 + 3 * j + axis
}

/// Runs `orient bal FILE --output OUT ARGS`; returns (exit code, stdout, stderr, OUT written).
fn run(test: &str, text: &str, args: &[&str]) -> (i32, String, String, bool) {
    let dir = common::scratch_dir(test);
    let file = dir.join("input.bal");
    let out = dir.join("adjusted.bal");
    std::fs::write(&file, text).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_orient"))
        .arg("bal")
        .arg(&file)
        .arg("--output")
        .arg(&out)
        .args(args)
        .output()
        .expect("run orient");
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{test}: panic: {stderr}");
    (
        o.status.code().expect("exit code"),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr,
        Path::new(&out).exists(),
    )
}

#[test]
fn a_converged_solve_exits_0_and_writes() {
    let (code, stdout, stderr, written) = run("converged", &bal(|_| {}), &[]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("Termination: CONVERGENCE"), "{stdout}");
    assert!(written);
}

#[test]
fn a_coordinate_of_1e308_fails_and_nothing_is_written() {
    let text = bal(|v| v[point_value(3, 1)] = -1e308);
    let (code, stdout, stderr, written) = run("huge", &text, &[]);
    // Depending on the geometry the start cannot be evaluated (exit 1) or every step fails
    // (FAILURE, exit 4); never 0, never a file.
    assert!(code == 1 || code == 4, "{code}: {stdout}{stderr}");
    if code == 4 {
        assert!(stdout.contains("Termination: FAILURE"), "{stdout}");
        assert!(stderr.contains("no result file written"), "{stderr}");
    }
    assert!(
        !written,
        "a failed solve must not write the adjusted problem"
    );
}

#[test]
fn a_point_at_1e20_is_a_false_convergence() {
    // Far in front of the cameras: its rays are nearly parallel, the step that would move it is
    // negligible against |x| = 1e20 while the cost would drop.
    let text = bal(|v| v[point_value(5, 1)] = -1e20);
    let (code, stdout, stderr, written) = run("far", &text, &[]);
    assert_eq!(code, 4, "{stdout}{stderr}");
    assert!(stdout.contains("false convergence"), "{stdout}");
    assert!(!written);
}

#[test]
fn a_point_behind_every_camera_is_named_and_the_rest_stands() {
    // Rotated behind its cameras: its observations are zeroed (BAL's rule) and nothing
    // determines it; the rest converges (as Ceres does on problem-49, 10 such points).
    let text = bal(|v| v[point_value(5, 0)] = 1e20);
    let (code, stdout, stderr, written) = run("far-behind", &text, &[]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(
        stdout.contains("Warning: 3 estimated parameter(s) are not constrained")
            && stdout.contains("block 8[0]"),
        "{stdout}"
    );
    assert!(written);
}

#[test]
fn every_point_behind_its_camera_is_a_failure() {
    let text = bal(|v| {
        for k in 0..3 {
            v[9 * k + 5] = 10.0;
        }
    });
    let (code, stdout, stderr, written) = run("behind", &text, &[]);
    assert_eq!(code, 4, "{stdout}{stderr}");
    assert!(
        stdout.contains("no residual depends on the estimated parameters"),
        "{stdout}"
    );
    assert!(!written);
}

#[test]
fn no_convergence_exits_3_and_write_anyway_writes() {
    // One point pulled off: two iterations do not converge.
    let text = bal(|v| v[point_value(7, 0)] += 0.5);
    let (code, stdout, stderr, written) = run("limit", &text, &["--max-iterations", "1"]);
    assert_eq!(code, 3, "{stdout}{stderr}");
    assert!(stdout.contains("NO_CONVERGENCE"), "{stdout}");
    assert!(!written);
    let (code, _, stderr, written) = run(
        "limit-anyway",
        &text,
        &["--max-iterations", "1", "--write-anyway"],
    );
    assert_eq!(code, 3, "{stderr}");
    assert!(written, "--write-anyway writes the result");
    assert!(
        stderr.contains("written because of --write-anyway"),
        "{stderr}"
    );
}
